"""The closed loop, thin enough to read in one breath: air -> sensors -> FCC -> plant, at 50 Hz.

Truth is kept for the metrics and recordings; the FCC consumes sensor outputs only. Every step
is checked (sim.core.plant.step_fault); the no-fly zones are checked every second on the positions
flown since, and the run is cut at the first sample inside a zone. Local NED, SI, radians.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from skyscout.gnc import fcc, uplink
from skyscout.gnc.autopilot import AutopilotGains
from skyscout.gnc.guidance import GuidanceParams
from skyscout.gnc.missions import OnboardConfig
from skyscout.gnc.state import state_floats
from skyscout.sim.core.plant import (STATUS_CRASH_OBSTACLE, STATUS_OK, Envelope, InitialCondition, Plant,
                       step_fault)
from skyscout.sim.environment.sensors import SensorSuite
from skyscout.sim.core.trajectory import Event, Trajectory, pack_rows
from skyscout.sim.environment.wind import WindField
from skyscout.planner.map import Inflated

CONTROL_DT_S = 0.02  # thesis FCC: guidance and control at 50 Hz
_ZONE_CHECK_STEPS = 50


@dataclass(frozen=True)
class FlightSetup:
    """Everything one flight needs, already validated and converted (see sim.flight.fly)."""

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
    threats: object = None  # sim.loop.threats.ThreatSetup: pop-up zones and in-flight replanning, or None


@dataclass(frozen=True)
class LoopOutcome:
    trajectory: Trajectory
    status: str
    wall_time_s: float
    monitor: object = None  # the sim.loop.threats.ThreatMonitor of the flight (replans, known zones), or None


def run(plant: Plant, setup: FlightSetup, wind: WindField, sensors: SensorSuite) -> LoopOutcome:
    """Fly setup on plant through wind, with the FCC fed by sensors. Returns the whole trajectory."""
    fcc.warm_up()  # once per process, before the clock: the FCC's compiled laws
    wall0 = time.perf_counter()
    ic, dt = setup.ic, setup.dt_s
    truth = plant.reset(ic)
    trim = plant.trim_cmd()
    cfg, mem = setup.onboard, fcc.FccMemory.initial()
    segments = setup.segments or None
    pending = sorted(setup.uplinks, key=lambda u: u[0])
    events = [Event(0.0, "mission", f"mission {cfg.mission} at take-off")]
    # rows since the last zone check; the checked ones are packed into float64 bytes (blocks), so
    # the 50 Hz row tuples die young instead of piling up for the garbage collector to traverse
    rows: list[tuple] = []
    blocks: list[bytes] = []
    status = STATUS_OK
    n_steps = int(round(setup.duration_s / dt))
    terrain = ic.terrain_alt_m
    monitor = setup.threats.start(setup.segments) if setup.threats is not None else None
    zones = monitor is not None or (setup.world is not None and bool(setup.world.zones))
    ideal_sensors = sensors.ideal
    plan_id = 0  # 0: the plan flown from the start; +1 at every in-flight plan switch
    zone_check = _ZoneCheck()
    gains, guidance, envelope = setup.gains, setup.guidance, setup.envelope
    fcc_step, plant_step, sample, append = fcc.step, plant.step, wind.sample, rows.append  # per-step calls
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
        pd = (truth.floats or state_floats(truth))[2]
        air = sample(t, truth.pos_ned_m, -pd - terrain, truth.airspeed_mps)
        # Ideal sensors return the truth itself; the loop logs the nav_* estimate, not the readings.
        nav = truth if ideal_sensors else sensors.measure(truth, air, readings=False)[0]
        if monitor is not None:  # may switch the plan: the new one starts with the stretch being flown
            new_segments = monitor.step(t, nav, mem.seg_index, segments, events) or None
            if new_segments is not segments:
                plan_id += 1
            segments = new_segments
        cmd, mem, out = fcc_step(nav, cfg, segments, mem, gains, guidance, trim, dt)
        append(_row(t, truth, cmd, out, air, nav, cfg, plan_id))
        if k == n_steps:
            break
        if k % _ZONE_CHECK_STEPS == 0 and k:
            if zones:
                hit = zone_check.first_entry(setup.world, monitor, rows)
                if hit is not None:
                    del rows[hit + 1:]
                    status = STATUS_CRASH_OBSTACLE
                    break
            blocks.append(pack_rows(rows))
            rows.clear()
        truth = plant_step(cmd, air, dt)
        fault = step_fault(cmd, truth, ic, envelope)
        if fault is not None:
            status = fault
            break
    if status == STATUS_OK and zones and rows:  # the rows since the last check
        hit = zone_check.first_entry(setup.world, monitor, rows)
        if hit is not None:
            del rows[hit + 1:]
            status = STATUS_CRASH_OBSTACLE
    blocks.append(pack_rows(rows))
    if status != STATUS_OK:  # the last row kept: the first inside a zone, or the step before a fault
        t_end = rows[-1][0] if rows else t
        events.append(Event(t_end, "status", f"run ended: {status}"))
    traj = Trajectory.from_packed(b"".join(blocks), events)
    return LoopOutcome(traj, status, time.perf_counter() - wall0, monitor)


class _ZoneCheck:
    """First row inside a zone known at check time; the compiled zones are rebuilt only when the
    known map changes (a pop-up threat), not at every check.

    The signed clearance is 1-Lipschitz in position, so rows that all lie closer to the last
    exactly checked point than its clearance cannot be inside a zone: far from the zones a check
    costs a few distances instead of the exact clearance of every row."""

    _SLACK_M = 1e-3  # [m] kept from the bound: round-off of the clearance is ~1e-12 m

    def __init__(self):
        self._key, self._inflated = None, None
        self._ref = None  # (north, east, clearance) of the last row checked exactly, or None

    def first_entry(self, world, monitor, rows: list[tuple]) -> int | None:

        key = -1 if monitor is None else len(monitor.known)
        if key != self._key:
            self._inflated = Inflated.build(world if monitor is None else monitor.known_world(), 0.0)
            self._key, self._ref = key, None
        if self._ref is not None:
            n0, e0, c0 = self._ref
            reach = c0 - self._SLACK_M
            hypot = math.hypot
            # a NaN distance fails the test and falls through to the exact check
            if all(hypot(r[1] - n0, r[2] - e0) < reach for r in rows):
                return None
        pts = np.array([(r[1], r[2]) for r in rows])
        clearance = self._inflated.signed_clearance(pts)
        inside = clearance < 0.0
        if inside.any():
            return int(np.argmax(inside))
        self._ref = (float(pts[-1, 0]), float(pts[-1, 1]), float(clearance[-1]))
        return None


def _row(t, s, cmd, out, air, nav, cfg, plan_id: int) -> tuple:
    """One trajectory row in sim.core.trajectory.COLUMNS order, of plain floats (the states' cached
    floats where they have them: element indexing makes a numpy scalar per value)."""
    pn, pe, pd, vn, ve, vd, roll, pitch, yaw, p, q, r = s.floats or state_floats(s)
    wn, we, wd = air.vel_ned_mps.tolist()
    alt, va, alpha, beta = -pd, s.airspeed_mps, s.alpha_rad, s.beta_rad
    seg = -1 if (out.loiter or out.mission != 4) else out.seg_index
    if nav is s:  # ideal sensors: the FCC used the truth
        return (t, pn, pe, alt, roll, pitch, yaw, va, vn, ve, vd, alpha, beta, p, q, r,
                cmd.aileron_rad, cmd.elevator_rad, cmd.rudder_rad, cmd.throttle_norm,
                out.roll_cmd_rad, out.pitch_cmd_rad, out.gamma_cmd_rad, out.airspeed_cmd_mps, cfg.target_height_m,
                out.target_n_m, out.target_e_m, out.xte_m, seg, out.mission, plan_id,
                wn, we, wd, pn, pe, alt, roll, pitch, yaw, va, alpha, beta, p, q, r)
    qn, qe, qd, _, _, _, qroll, qpitch, qyaw, qp, qq, qr = nav.floats or state_floats(nav)
    return (t, pn, pe, alt, roll, pitch, yaw, va, vn, ve, vd, alpha, beta, p, q, r,
            cmd.aileron_rad, cmd.elevator_rad, cmd.rudder_rad, cmd.throttle_norm,
            out.roll_cmd_rad, out.pitch_cmd_rad, out.gamma_cmd_rad, out.airspeed_cmd_mps, cfg.target_height_m,
            out.target_n_m, out.target_e_m, out.xte_m, seg, out.mission, plan_id,
            wn, we, wd, qn, qe, -qd, qroll, qpitch, qyaw, nav.airspeed_mps, nav.alpha_rad, nav.beta_rad, qp, qq, qr)
