"""The closed loop, thin enough to read in one breath: air -> sensors -> FCC -> plant, at 50 Hz.

Truth is kept for the metrics and recordings; the FCC consumes sensor outputs only. Every step
is checked (sim.plant.step_fault); the no-fly zones are checked every second on the positions
flown since, and the run is cut at the first sample inside a zone. Local NED, SI, radians.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from gnc import fcc, uplink
from gnc.autopilot import AutopilotGains
from gnc.guidance import GuidanceParams
from gnc.missions import OnboardConfig
from sim.plant import (STATUS_CRASH_OBSTACLE, STATUS_OK, Envelope, InitialCondition, Plant,
                       step_fault)
from sim.sensors import SensorSuite
from sim.trajectory import Event, Trajectory
from sim.wind import WindField

CONTROL_DT_S = 0.02  # thesis FCC: guidance and control at 50 Hz
_ZONE_CHECK_STEPS = 50


@dataclass(frozen=True)
class FlightSetup:
    """Everything one flight needs, already validated and converted (see sim.fly)."""

    ic: InitialCondition
    onboard: OnboardConfig
    gains: AutopilotGains
    guidance: GuidanceParams
    segments: tuple  # the plan's planner.path.Segment tuple (mission 4), or ()
    duration_s: float
    uplinks: tuple[tuple[float, bytes], ...] = ()
    world: object = None  # planner.map.NoFlyMap, for the zone check (un-inflated zones)
    envelope: Envelope = field(default_factory=Envelope)
    dt_s: float = CONTROL_DT_S
    threats: object = None  # sim.threats.ThreatSetup: pop-up zones and in-flight replanning, or None


@dataclass(frozen=True)
class LoopOutcome:
    trajectory: Trajectory
    status: str
    wall_time_s: float
    monitor: object = None  # the sim.threats.ThreatMonitor of the flight (replans, known zones), or None


def run(plant: Plant, setup: FlightSetup, wind: WindField, sensors: SensorSuite) -> LoopOutcome:
    """Fly setup on plant through wind, with the FCC fed by sensors. Returns the whole trajectory."""
    wall0 = time.perf_counter()
    ic, dt = setup.ic, setup.dt_s
    truth = plant.reset(ic)
    trim = plant.trim_cmd()
    cfg, mem = setup.onboard, fcc.FccMemory.initial()
    segments = setup.segments or None
    pending = sorted(setup.uplinks, key=lambda u: u[0])
    events = [Event(0.0, "mission", f"mission {cfg.mission} at take-off")]
    rows: list[tuple] = []
    status = STATUS_OK
    n_steps = int(round(setup.duration_s / dt))
    terrain = ic.terrain_alt_m
    monitor = setup.threats.start(setup.segments) if setup.threats is not None else None
    zones = monitor is not None or (setup.world is not None and bool(setup.world.zones))
    for k in range(n_steps + 1):
        t = k * dt
        while pending and pending[0][0] <= t + 1e-9:
            _, packet = pending.pop(0)
            new_cfg, problems = uplink.apply(cfg, packet)
            if problems:
                events.append(Event(t, "uplink_rejected", "; ".join(problems)))
            else:
                if new_cfg.mission != cfg.mission:
                    events.append(Event(t, "mission", f"mission {cfg.mission} -> {new_cfg.mission}"))
                events.append(Event(t, "uplink", f"packet accepted: {uplink.to_json(new_cfg)}"))
                cfg = new_cfg
        pos = truth.pos_ned_m
        air = wind.sample(t, pos, -pos[2] - terrain, truth.airspeed_mps)
        nav, _readings = sensors.measure(truth, air)
        if monitor is not None:  # may switch the plan: the new one starts with the stretch being flown
            segments = monitor.step(t, nav, mem.seg_index, segments, events) or None
        cmd, mem, out = fcc.step(nav, cfg, segments, mem, setup.gains, setup.guidance, trim, dt)
        rows.append(_row(t, truth, cmd, out, air, nav, cfg))
        if k == n_steps:
            break
        if zones and k % _ZONE_CHECK_STEPS == 0 and k:
            hit = _first_zone_entry(setup.world if monitor is None else monitor.known_world(), rows[-_ZONE_CHECK_STEPS:])
            if hit is not None:
                del rows[len(rows) - _ZONE_CHECK_STEPS + hit + 1:]
                status = STATUS_CRASH_OBSTACLE
                break
        truth = plant.step(cmd, air, dt)
        fault = step_fault(cmd, truth, ic, setup.envelope)
        if fault is not None:
            status = fault
            break
    if status == STATUS_OK and zones:
        tail = len(rows) % _ZONE_CHECK_STEPS or _ZONE_CHECK_STEPS
        hit = _first_zone_entry(setup.world if monitor is None else monitor.known_world(), rows[-tail:])
        if hit is not None:
            del rows[len(rows) - tail + hit + 1:]
            status = STATUS_CRASH_OBSTACLE
    t_end = rows[-1][0] if rows else 0.0
    if status != STATUS_OK:
        events.append(Event(t_end, "status", f"run ended: {status}"))
    traj = Trajectory.from_rows(rows, events)
    return LoopOutcome(traj, status, time.perf_counter() - wall0, monitor)


def _first_zone_entry(world, rows: list[tuple]) -> int | None:
    pts = np.array([(r[1], r[2]) for r in rows])
    inside = world.clearance_m(pts) < 0.0
    return int(np.argmax(inside)) if inside.any() else None


def _row(t, s, cmd, out, air, nav, cfg) -> tuple:
    """One trajectory row in sim.trajectory.COLUMNS order."""
    p, v, e, w = s.pos_ned_m, s.vel_ned_mps, s.euler_rad, s.omega_frd_radps
    np_, ne, nw = nav.pos_ned_m, nav.euler_rad, nav.omega_frd_radps
    a = air.vel_ned_mps
    seg = -1 if (out.loiter or out.mission != 4) else out.seg_index
    return (t, p[0], p[1], -p[2], e[0], e[1], e[2], s.airspeed_mps,
            v[0], v[1], v[2], s.alpha_rad, s.beta_rad, w[0], w[1], w[2],
            cmd.aileron_rad, cmd.elevator_rad, cmd.rudder_rad, cmd.throttle_norm,
            out.roll_cmd_rad, out.pitch_cmd_rad, out.gamma_cmd_rad, out.airspeed_cmd_mps, cfg.target_height_m,
            out.target_n_m, out.target_e_m, out.xte_m, seg, out.mission, 0,
            a[0], a[1], a[2],
            np_[0], np_[1], -np_[2], ne[0], ne[1], ne[2], nav.airspeed_mps, nav.alpha_rad, nav.beta_rad,
            nw[0], nw[1], nw[2])
