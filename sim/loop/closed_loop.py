"""The closed loop, thin enough to read in one breath: air -> sensors -> FCC -> plant, at 50 Hz.

Truth is kept for the metrics and recordings; the FCC consumes sensor outputs only. Every step
is checked (sim.core.plant.step_fault); the no-fly zones are checked every second on the positions
flown since, each against the zones known at its time, and against the map extent (with a tolerance
of one loiter radius, extent_fence_ne_m), and the run is cut at the first sample inside a zone
or beyond the extent. Local NED, SI, radians.
"""

from __future__ import annotations

import gc
import math
import time
from dataclasses import dataclass, field

import numpy as np

from skyscout.gnc import fcc, uplink
from skyscout.gnc.autopilot import AutopilotGains
from skyscout.gnc.guidance import GuidanceParams
from skyscout.gnc.missions import OnboardConfig
from skyscout.gnc.state import state_floats
from skyscout.planner import kernels, tables
from skyscout.planner.map import Inflated
from skyscout.sim.core.plant import (
    STATUS_CRASH_OBSTACLE,
    STATUS_LEFT_EXTENT,
    STATUS_OK,
    Envelope,
    InitialCondition,
    Plant,
    flight_envelope,
    step_fault,
)
from skyscout.sim.core.trajectory import Event, Trajectory, TrajectoryRow, new_row, pack_rows
from skyscout.sim.environment.sensors import SensorSuite
from skyscout.sim.environment.wind import WindField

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


_HEAP_SETTLED = False


def settle_heap() -> None:
    """One full garbage collection per process, before the first flight's clock starts. After the
    imports (numba, JSBSim, pydantic, the planner) the heap holds some hundred thousand objects, and
    the first full collection a flight's own allocations set off traversed them all inside its
    clock (46 ms of a 0.55 s JSBSim flight, measured with gc.callbacks); collected here, the next
    one is due only once a quarter as many new long-lived objects have been made."""
    global _HEAP_SETTLED
    if not _HEAP_SETTLED:
        gc.collect()
        _HEAP_SETTLED = True


def run(plant: Plant, setup: FlightSetup, wind: WindField, sensors: SensorSuite) -> LoopOutcome:
    """Fly setup on plant through wind, with the FCC fed by sensors. Returns the whole trajectory."""
    fcc.warm_up()  # once per process, before the clock: the FCC's compiled laws
    settle_heap()
    wall0 = time.perf_counter()
    ic, dt, gains, guidance = setup.ic, setup.dt_s, setup.gains, setup.guidance
    truth, trim = plant.reset(ic), plant.trim_cmd()
    envelope = flight_envelope(plant, setup.envelope)  # the plant's stall speed (JSBSim's is set by reset)
    cfg, mem = setup.onboard, fcc.FccMemory.initial()
    events = [Event(0.0, "mission", f"mission {cfg.mission} at take-off")]
    uplinks, plan = _Uplinks(setup.uplinks), _Plan(setup)
    log = _RowLog(setup, plan.monitor)
    ideal_sensors, terrain = sensors.ideal, ic.terrain_alt_m
    fcc_step, plant_step, sample, record = fcc.step, plant.step, wind.sample, log.rows.append  # per-step calls
    status, n_steps = STATUS_OK, int(round(setup.duration_s / dt))
    for k in range(n_steps + 1):
        t = k * dt
        if uplinks.next_t_s <= t + 1e-9:
            cfg = uplinks.apply(t, cfg, events)
        air = sample(t, truth.pos_ned_m, -(truth.floats or state_floats(truth))[2] - terrain, truth.airspeed_mps)
        # Ideal sensors return the truth itself; the loop logs the nav_* estimate, not the readings.
        nav = truth if ideal_sensors else sensors.measure(truth, air, readings=False)[0]
        if plan.monitor is not None:
            plan.follow_threats(t, nav, mem.seg_index, events)
        cmd, mem, out = fcc_step(nav, cfg, plan.segments, mem, gains, guidance, trim, dt)
        record(_row(t, truth, cmd, out, air, nav, cfg, plan.plan_id))
        if k == n_steps:
            break
        if k % _ZONE_CHECK_STEPS == 0 and k:
            fault = log.check_and_pack()
            if fault is not None:
                status = fault
                break
        truth = plant_step(cmd, air, dt)
        fault = step_fault(cmd, truth, ic, envelope)
        if fault is not None:
            status = fault
            break
    traj, status = log.finish(status, t, events)
    return LoopOutcome(traj, status, time.perf_counter() - wall0, plan.monitor)


class _Uplinks:
    """The uplink packets still to come, by time; next_t_s: when the next one is due [s] (inf: none)."""

    def __init__(self, uplinks: tuple[tuple[float, bytes], ...]):
        self._pending = sorted(uplinks, key=lambda u: u[0])
        self.next_t_s = self._pending[0][0] if self._pending else math.inf

    def apply(self, t: float, cfg: OnboardConfig, events: list[Event]) -> OnboardConfig:
        """cfg with every packet due by t applied in turn (a rejected one changes nothing), each
        logged as an event."""
        pending = self._pending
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
        self.next_t_s = pending[0][0] if pending else math.inf
        return cfg


class _Plan:
    """The plan flown: segments (None: no plan), plan_id (0 from the start, +1 at every in-flight
    switch) and the threat monitor that may switch it (None: the plan is fixed)."""

    def __init__(self, setup: FlightSetup):
        self.segments = setup.segments or None
        self.plan_id = 0
        self.monitor = setup.threats.start(setup.segments) if setup.threats is not None else None

    def follow_threats(self, t: float, nav, seg_index: int, events: list[Event]) -> None:
        """Let the monitor see this step; a new plan starts with the stretch being flown."""
        new_segments = self.monitor.step(t, nav, seg_index, self.segments, events) or None
        if new_segments is not self.segments:
            self.plan_id += 1
        self.segments = new_segments


def extent_fence_ne_m(setup: FlightSetup) -> tuple[float, float, float, float] | None:
    """(n_min, e_min, n_max, e_max) [m] the aircraft must stay within: the map extent grown by one
    loiter radius flown at take-off (the goal loiter of a goal on the extent's edge reaches that far
    beyond it; the shipped flights go 20-44 m beyond with 80 m loiters), or None without a map."""
    if setup.world is None:
        return None
    (n0, e0), (n1, e1) = np.asarray(setup.world.extent_ne_m, dtype=float).tolist()
    r = abs(float(setup.onboard.loiter_r_m))
    return (n0 - r, e0 - r, n1 + r, e1 + r)


class _RowLog:
    """The trajectory rows: those since the last check in rows, the checked ones packed into
    float64 bytes (blocks), so the 50 Hz rows die young instead of piling up for the garbage
    collector to traverse. The zones are checked only when the world has some or threats may pop
    up; the extent fence whenever there is a map."""

    def __init__(self, setup: FlightSetup, monitor):
        self.rows: list[TrajectoryRow] = []
        self._blocks: list[bytes] = []
        self._world, self._monitor = setup.world, monitor
        self._zones = monitor is not None or (setup.world is not None and bool(setup.world.zones))
        self._zone_check = _ZoneCheck()
        self._fence = extent_fence_ne_m(setup)

    def _first_outside(self) -> int | None:
        """Index of the first row beyond the extent fence, or None."""
        if self._fence is None:
            return None
        n0, e0, n1, e1 = self._fence
        return next((i for i, r in enumerate(self.rows)
                     if r.pos_n_m < n0 or r.pos_n_m > n1 or r.pos_e_m < e0 or r.pos_e_m > e1), None)

    def _fault(self) -> str | None:
        """Cut the rows after the first one inside a zone or beyond the fence, if any; its status."""
        if not self.rows:
            return None
        hit = self._zone_check.first_entry(self._world, self._monitor, self.rows) if self._zones else None
        out = self._first_outside()
        if hit is None and out is None:
            return None
        first = min(i for i in (hit, out) if i is not None)
        del self.rows[first + 1:]
        return STATUS_CRASH_OBSTACLE if first == hit else STATUS_LEFT_EXTENT

    def check_and_pack(self) -> str | None:
        """Check the rows since the last check and pack them; the status if one is inside a zone
        or beyond the fence (the rows then end with it, for finish), else None."""
        fault = self._fault()
        if fault is not None:
            return fault
        self._blocks.append(pack_rows(self.rows))
        self.rows.clear()
        return None

    def finish(self, status: str, t: float, events: list[Event]) -> tuple[Trajectory, str]:
        """The whole trajectory and the final status: a flight that ended well has its last rows
        checked too; an ended flight's last row is the first inside a zone or beyond the fence,
        or the step before a fault, and its end is an event."""
        if status == STATUS_OK:
            status = self._fault() or status
        self._blocks.append(pack_rows(self.rows))
        if status != STATUS_OK:
            events.append(Event(self.rows[-1].t_s if self.rows else t, "status", f"run ended: {status}"))
        return Trajectory.from_packed(b"".join(self._blocks), events), status


class _ZoneCheck:
    """First row inside a zone known at that row's time (a pop-up zone is tested only against the
    positions flown from when it became known, as the metrics count threats_entered); the compiled
    zones are rebuilt only when the known map changes (a pop-up threat), not at every check.

    The verdict is the planner's compiled law (planner.kernels.first_inside: a row is inside when
    its exact signed clearance is negative), which the lockstep batches judge their rows by too.
    The clearance is 1-Lipschitz in position, so rows nearer to the last exactly checked point
    than its clearance cannot be inside a zone: far from the zones a check costs a few distances
    instead of the exact clearance of every row."""

    def __init__(self):
        self._key, self._zones = None, None
        self._ref = np.zeros(4)  # (north, east, clearance, valid flag) of the last row checked exactly

    def first_entry(self, world, monitor, rows: list[TrajectoryRow]) -> int | None:
        if monitor is None:
            return self._first_entry_in(-1, world, rows)
        known, start = monitor.known, 0
        while start < len(rows):  # the rows in runs flown with the same zones known
            t = rows[start].t_s + 1e-9  # a zone learnt at step t is known to row t (the monitor runs first)
            n = sum(1 for tk, _, _ in known if tk <= t)
            end = len(rows)
            if n < len(known):
                t_next = known[n][0] - 1e-9
                end = next((i for i in range(start, len(rows)) if rows[i].t_s >= t_next), end)
            hit = self._first_entry_in(n, monitor.world_known(n) if n != self._key else None, rows[start:end])
            if hit is not None:
                return start + hit
            start = end
        return None

    def _first_entry_in(self, key: int, world, rows: list[TrajectoryRow]) -> int | None:
        """First row of rows inside world's zones (key names the zone set: world is read only when it changed)."""
        if key != self._key:
            self._zones = tables.inflated_map_zones(world, 0.0)
            self._key = key
            self._ref[:] = 0.0
        pn = np.array([r.pos_n_m for r in rows])
        pe = np.array([r.pos_e_m for r in rows])
        hit = kernels.first_inside(pn, pe, self._ref, Inflated.LIPSCHITZ_SLACK_M, self._zones)
        return None if hit < 0 else int(hit)


def _row(t, s, cmd, out, air, nav, cfg, plan_id: int) -> TrajectoryRow:
    """One TrajectoryRow, by position in its field order (tests/unit/sim/loop checks it by name), of
    plain floats (the states' cached floats where they have them: element indexing makes a numpy
    scalar per value)."""
    pn, pe, pd, vn, ve, vd, roll, pitch, yaw, p, q, r = s.floats or state_floats(s)
    wn, we, wd = air.vel_ned_mps.tolist()
    alt, va, alpha, beta = -pd, s.airspeed_mps, s.alpha_rad, s.beta_rad
    if nav is s:  # ideal sensors: the FCC used the truth
        nav_values = (pn, pe, alt, roll, pitch, yaw, va, alpha, beta, p, q, r)
    else:
        qn, qe, qd, _, _, _, qroll, qpitch, qyaw, qp, qq, qr = nav.floats or state_floats(nav)
        nav_values = (qn, qe, -qd, qroll, qpitch, qyaw, nav.airspeed_mps, nav.alpha_rad, nav.beta_rad, qp, qq, qr)
    seg = -1 if (out.loiter or out.mission != 4) else out.seg_index
    return new_row((t, pn, pe, alt, roll, pitch, yaw, va, vn, ve, vd, alpha, beta, p, q, r,
                    cmd.aileron_rad, cmd.elevator_rad, cmd.rudder_rad, cmd.throttle_norm,
                    out.roll_cmd_rad, out.pitch_cmd_rad, out.gamma_cmd_rad, out.airspeed_cmd_mps, cfg.target_height_m,
                    out.target_n_m, out.target_e_m, out.xte_m, seg, out.mission, plan_id,
                    wn, we, wd) + nav_values)
