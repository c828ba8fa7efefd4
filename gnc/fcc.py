"""The flight control computer: the thesis's "Embedded GNC" block (Fig. 4.3) as one pure step.

Mission logic, guidance (eqs 2.1-2.4, 4.2.2) and autopilot (eqs 2.5-2.12) at 50 Hz. Inputs and
outputs in the local NED frame, SI, radians. All memory is explicit (FccMemory in, FccMemory out).
step() does the mission logic in Python and the per-step laws in one call of step_laws, stated
once in the numba subset over the laws of gnc.guidance and gnc.autopilot: compiled (gnc.jit) for
every step with finite inputs (its hypot is CPython 3.12's algorithm in the subset: guidance.hypot),
and the same source uncompiled for the rest and for every step without numba.
tests/unit/gnc/test_fcc_laws.py holds both bit for bit.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass, field, fields
from typing import NamedTuple

import numpy as np

from skyscout.gnc import autopilot, guidance, jit
from skyscout.gnc.autopilot import (
    AutopilotGains,
    PidState,
    airspeed_rate,
    bank_hold,
    coordinated_pitch_rate,
    coordinated_yaw_rate,
    low_pass,
    pitch_hold,
    sideslip_hold,
    speed_hold,
    tecs_step,
)
from skyscout.gnc.guidance import (
    FALLBACK,
    OK,
    GuidanceParams,
    PathSeg,
    bank_from_accel,
    follow_path_law,
    loiter_law,
    longitudinal_guidance,
    scheduled_l1_m,
    turn_efficiency_update,
)
from skyscout.gnc.missions import (
    MISSION_BANK_HOLD,
    MISSION_LINE_NORTH,
    MISSION_LOITER,
    MISSION_MANUAL,
    OnboardConfig,
    flown_gains,
    goal_loiter_center,
    line_north,
)
from skyscout.gnc.state import AircraftState, SurfaceCmd, frozen_maker, state_floats

_NAN = math.nan
LOOKAHEAD_SEGMENTS = 4  # segments past the current one searched for the L1 target (follow_path's default)
MODE_BANK, MODE_PATH, MODE_LOITER = 1, 2, 3  # what step_laws flies: mission 1, a path, a loiter circle
_LINE, _CIRCLE, _PATH = 0, 1, 2  # MissionContext.forms entries

# A PathSeg as a numpy record (its field names): the compiled laws read seg.radius_m as the
# uncompiled ones read it from the PathSeg itself.
SEG_DTYPE = np.dtype([(f.name, np.bool_ if f.name == "is_arc" else np.float64) for f in fields(PathSeg)])


def segment_rows(segs) -> np.ndarray:
    """PathSegs as a record array of SEG_DTYPE, for the compiled laws."""
    return np.array([tuple(getattr(sg, f) for f in SEG_DTYPE.names) for sg in segs], dtype=SEG_DTYPE)


@dataclass(frozen=True, slots=True)
class MissionContext:
    """The slowly changing part of the FCC memory: rebuilt on a mission, plan or loiter change.

    line: mission 2's line (fixed when the mission starts); circle: the loiter circle of mission 3
    or of mission 4 after the goal (guidance.make_circle), None otherwise; plan_ref/path: the plan
    object last given and its compiled form; forms: (line, circle, path) each as (PathSegs, their
    records), what step_laws reads uncompiled and compiled, made once with the context."""

    line: PathSeg | None = None
    circle: PathSeg | None = None
    plan_ref: object = None
    path: tuple = ()
    forms: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        line = () if self.line is None else (self.line,)
        circle = () if self.circle is None else (self.circle,)
        object.__setattr__(self, "forms", tuple((segs, segment_rows(segs)) for segs in (line, circle, self.path)))


_NO_CONTEXT = MissionContext()


class FccMemory(NamedTuple):
    """Everything the FCC remembers between steps.

    mission: the mission flown at the last step (-1 before the first); seg_index: current plan
    segment; speed_int_m, pitch_int_rad_s, bank_int_rad_s: autopilot integrals (PidState);
    turn_eff: turn-efficiency estimate of the lateral guidance (guidance.turn_efficiency_update);
    in_loiter: loitering (mission 3, or mission 4 past the goal); ctx: MissionContext;
    gps_vn_mps, gps_ve_mps: the GPS velocity last seen (a change marks a new fix);
    air0_n_mps, air0_e_mps: the horizontal air-relative velocity at that fix's time of validity;
    dpos_n_m, dpos_e_m: position correction accumulated since then (see propagate_gps);
    vdot_filt_mps2: the total-energy law's airspeed rate, low-passed (autopilot.low_pass; 0 and
    unchanged under the thesis's loops).
    An immutable NamedTuple, like FccOutput, rather than a frozen dataclass: a new one is made
    every 20 ms step, in ~0.1 us against ~0.75 us for the 14-field dataclass (sim.environment.sensors'
    SensorReadings for the same reason); change fields with mem._replace(...)."""

    mission: int = -1
    seg_index: int = 0
    speed_int_m: float = 0.0
    pitch_int_rad_s: float = 0.0
    bank_int_rad_s: float = 0.0
    turn_eff: float = 0.0
    in_loiter: bool = False
    ctx: MissionContext = _NO_CONTEXT
    gps_vn_mps: float = _NAN
    gps_ve_mps: float = _NAN
    air0_n_mps: float = 0.0
    air0_e_mps: float = 0.0
    dpos_n_m: float = 0.0
    dpos_e_m: float = 0.0
    vdot_filt_mps2: float = 0.0

    @staticmethod
    def initial() -> FccMemory:
        return FccMemory()

    @property
    def pid(self) -> PidState:
        return PidState(self.speed_int_m, self.pitch_int_rad_s, self.bank_int_rad_s)

    @property
    def line(self) -> PathSeg | None:
        return self.ctx.line

    @property
    def path(self) -> tuple:
        return self.ctx.path

    @property
    def loiter_n_m(self) -> float:
        return self.ctx.circle.center_n if self.ctx.circle is not None else _NAN

    @property
    def loiter_e_m(self) -> float:
        return self.ctx.circle.center_e if self.ctx.circle is not None else _NAN

    @property
    def loiter_r_m(self) -> float:
        return self.ctx.circle.radius_m if self.ctx.circle is not None else _NAN


class FccOutput(NamedTuple):
    """What the FCC decided this step, for logging: commands [rad, m/s], lateral acceleration
    command [m/s^2], target point [m] (NaN without one), cross-track error [m] (+ right of the
    path, NaN without a path), current segment, and whether it is loitering. A NamedTuple for
    the per-step cost (see FccMemory)."""

    mission: int
    roll_cmd_rad: float
    pitch_cmd_rad: float
    gamma_cmd_rad: float
    airspeed_cmd_mps: float
    accel_cmd_mps2: float
    target_n_m: float
    target_e_m: float
    xte_m: float
    seg_index: int
    loiter: bool


_new_tuple = tuple.__new__  # FccMemory/FccOutput from a tuple of every field, skipping the generated __new__
_make_cmd = frozen_maker(SurfaceCmd)
_MANUAL_OUT = FccOutput(MISSION_MANUAL, _NAN, _NAN, _NAN, _NAN, _NAN, _NAN, _NAN, _NAN, 0, False)


def propagate_gps(vn: float, ve: float, psi: float, psi_dot: float, airspeed: float, gps_vn: float, gps_ve: float,
                  air0_n: float, air0_e: float, dpos_n: float, dpos_e: float, latency_s: float, dt_s: float):
    """Ground velocity [m/s] and position correction [m] (north, east) brought from the latest GPS
    fix to now, and the new memory entries (gps_vn, gps_ve, air0_n, air0_e, dpos_n, dpos_e).

    A GPS velocity is held between fixes (5 Hz) and is latency_s old when it arrives, so in a turn
    its direction lags the aircraft's by psi_dot (latency + hold), up to ~5 deg at 0.3 rad/s: the
    L1 angle eta (thesis eq 2.2) sees that lag directly. In a steady wind the ground velocity
    changes only by its air-relative part, so v_now = v_fix + Va (u(psi_now) - u(psi_fix)), with
    u(psi) = (cos psi, sin psi), the fix's heading psi_fix = psi - psi_dot latency when it
    arrives (the remembered air velocity from then on; AHRS heading bias cancels in the
    difference). The navigation position is extrapolated with the fix velocity (sim.environment.sensors), so
    the position is corrected by the integral of v_now - v_fix since the time of validity:
    0.5 latency (v_now - v_fix) at arrival (a linear growth), then (v_now - v_fix) dt each step.
    A new fix is recognised by a changed velocity (the receiver's noise makes each fix differ).
    psi [rad] heading, psi_dot [rad/s] its rate, airspeed [m/s]; gps_vn .. dpos_e: the memory
    (FccMemory's fields of those names) [m/s, m]; latency_s, dt_s [s]."""
    c, s = math.cos(psi), math.sin(psi)
    if vn != gps_vn or ve != gps_ve:
        p0 = psi - psi_dot * latency_s
        a0n, a0e = airspeed * math.cos(p0), airspeed * math.sin(p0)
        dvn, dve = airspeed * c - a0n, airspeed * s - a0e
        half = 0.5 * latency_s
        return vn + dvn, ve + dve, half * dvn, half * dve, vn, ve, a0n, a0e
    a0n, a0e = air0_n, air0_e
    dvn, dve = airspeed * c - a0n, airspeed * s - a0e
    return vn + dvn, ve + dve, dpos_n + dvn * dt_s, dpos_e + dve * dt_s, vn, ve, a0n, a0e


def _const_name(name: str) -> str:
    """A gains field's name among the constants: the longitudinal law's name becomes a switch."""
    return "longitudinal_tecs" if name == "longitudinal" else name


def _const_value(gains: AutopilotGains, name: str):
    return gains.longitudinal == "tecs" if name == "longitudinal" else getattr(gains, name)


# The configuration as step_laws reads it: the onboard configuration's commands, the guidance
# parameters and the flown autopilot gains under their own field names, and the trim.
FccConstants = NamedTuple("FccConstants", [
    ("guidance_l_m", float), ("cruise_vel_mps", float), ("target_height_m", float), ("target_phi_rad", float),
    ("rudder_trim_rad", float),
    *((f.name, bool if f.type == "bool" else float) for f in fields(GuidanceParams)),
    *((_const_name(f.name), bool if f.type in ("bool", "str") else float) for f in fields(AutopilotGains)),
    ("trim_aileron_rad", float), ("trim_elevator_rad", float), ("trim_rudder_rad", float),
    ("trim_throttle_norm", float)])
# ... and as one numpy record (a 1-row array: numba unboxes it in ~0.1 us, a 40-field tuple in ~2 us)
CONSTANTS_DTYPE = np.dtype([(n, np.bool_ if t is bool else np.float64)
                            for n, t in FccConstants.__annotations__.items()])


class StepLaws(NamedTuple):
    """What step_laws returns: status (OK, or FALLBACK: the compiled call has a non-finite input
    or flies the loiter's PD form, the rest then undefined), surface commands [rad, throttle 0..1], the
    new memory entries (FccMemory's names), the guidance commands and internals (FccOutput's
    names), the segment and whether the path's end is passed (mission 4 then flies the goal loiter
    this same step). The law returns a plain tuple in this order; step() unpacks it by position."""

    status: int
    aileron_rad: float
    elevator_rad: float
    rudder_rad: float
    throttle_norm: float
    speed_int_m: float
    pitch_int_rad_s: float
    bank_int_rad_s: float
    turn_eff: float
    gps_vn_mps: float
    gps_ve_mps: float
    air0_n_mps: float
    air0_e_mps: float
    dpos_n_m: float
    dpos_e_m: float
    vdot_filt_mps2: float
    roll_cmd_rad: float
    pitch_cmd_rad: float
    gamma_cmd_rad: float
    accel_cmd_mps2: float
    target_n_m: float
    target_e_m: float
    xte_m: float
    seg_index: int
    done: bool


def step_laws(mode, pn, pe, pd, vn, ve, vd, phi, theta, psi, p, q, r, airspeed, alpha, beta, ax, az, si, pi_, bi,
              turn_eff, gps_vn, gps_ve, air0_n, air0_e, dpos_n, dpos_e, vdot_f, seg_index, consts, path, dt_s,
              compiled):
    """The per-step laws of one automatic-mission step, in the numba subset: GPS propagation
    (propagate_gps), the L1 distance (guidance.scheduled_l1_m), the lateral law of the mode
    (MODE_BANK: the target bank, mission 1; MODE_PATH: guidance.follow_path_law on path from
    seg_index; MODE_LOITER: guidance.loiter_law on path[0]), the turn-efficiency feedforward and
    the bank limit (eqs 2.2-2.4), the flight-path command (eq 2.1) and the four autopilot channels
    (eqs 2.5-2.12). NED position [m], velocity [m/s], Euler angles [rad], body rates [rad/s], air
    data [m/s, rad]; si .. vdot_f: FccMemory's entries; consts: a 1-sequence of FccConstants (or
    its record); path: PathSegs (or their records); dt_s [s]. Returns a StepLaws tuple (a plain
    tuple in StepLaws' order). compiled: this is the compiled law, which returns FALLBACK for
    non-finite inputs (uncompiled, they propagate as Python does) and for the loiter's PD form."""
    nan = math.nan
    k = consts[0]
    if compiled:
        total = (pn + pe + pd + vn + ve + vd + phi + theta + psi + p + q + r + airspeed + alpha + beta + ax + az + si
                 + pi_ + bi
                 + turn_eff + gps_vn + gps_ve + air0_n + air0_e + dpos_n + dpos_e + vdot_f)
        if not total - total == 0.0:  # a NaN or inf anywhere: uncompiled, it propagates as Python does
            return (FALLBACK, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan,
                    nan, nan, nan, nan, seg_index, False)
    gvn, gve = vn, ve
    if k.gps_propagate:
        psi_dot = (q * math.sin(phi) + r * math.cos(phi)) / math.cos(theta)  # Euler kinematics
        vn, ve, dpn, dpe, gvn, gve, a0n, a0e = propagate_gps(vn, ve, psi, psi_dot, airspeed, gps_vn, gps_ve, air0_n,
                                                             air0_e, dpos_n, dpos_e, k.gps_latency_s, dt_s)
        pn += dpn
        pe += dpe
    else:
        dpn = dpe = a0n = a0e = 0.0
    vg = math.sqrt(vn * vn + ve * ve)
    l1 = scheduled_l1_m(k.guidance_l_m, vg, k.cruise_vel_mps, k)
    done = False
    if mode == MODE_BANK:
        lim = k.bank_limit_rad
        t = k.target_phi_rad
        roll_cmd = lim if t > lim else (-lim if t < -lim else t)
        accel = k.g_mps2 * math.tan(roll_cmd)
        tn = te = xte = nan
    else:
        if mode == MODE_LOITER:
            st, a, tn, te, xte = loiter_law(pn, pe, vn, ve, path[0], l1, k, compiled)
            if st != OK:  # the PD loiter, compiled
                return (FALLBACK, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan,
                        nan, nan, nan, nan, nan, seg_index, False)
            radius = path[0].radius_m
        else:
            a, tn, te, xte, seg_index, done = follow_path_law(pn, pe, vn, ve, path, seg_index, l1, k,
                                                              LOOKAHEAD_SEGMENTS)
            radius = path[seg_index].radius_m  # NaN on lines: no feedforward, no adaptation
        turn_eff, ff = turn_efficiency_update(xte, radius, vg, l1, turn_eff, k, dt_s)
        accel = a + ff
        roll_cmd = bank_from_accel(accel, k)
    if k.longitudinal_tecs:  # total energy: si holds the throttle's integral of the energy-rate error [m]
        vdot_f = low_pass(vdot_f, airspeed_rate(ax, az, alpha, theta, phi, k.g_mps2), k.tecs_vdot_tau_s, dt_s)
        thr, si, gamma_cmd, theta_cmd = tecs_step(-pd, k.target_height_m, -vd, airspeed, k.cruise_vel_mps, vdot_f,
                                                  alpha, si, k, k.trim_throttle_norm, k.gamma_limit_rad,
                                                  k.descent_limit_rad, k.g_mps2, dt_s)
    else:
        gamma_cmd, theta_cmd = longitudinal_guidance(-pd, k.target_height_m, alpha, k)
        speed = vg if k.speed_on_groundspeed else airspeed
        thr, si = speed_hold(speed, k.cruise_vel_mps, si, k.speed_kp_norm_per_mps, k.speed_ki_norm_per_m,
                             k.trim_throttle_norm, k.speed_int_limit_m, dt_s)
    elev, pi_ = pitch_hold(theta, theta_cmd, q, coordinated_pitch_rate(phi, airspeed, k.g_mps2), airspeed, pi_, k,
                           k.trim_elevator_rad, dt_s)
    ail, bi = bank_hold(phi, roll_cmd, p, bi, k, k.trim_aileron_rad, dt_s)
    rud = sideslip_hold(beta, r, coordinated_yaw_rate(phi, airspeed, k.g_mps2), airspeed, k.beta_kp, k.yaw_kp_s,
                        k.rudder_ff_m, k.beta_ff_m, k.rudder_trim_rad, k.trim_rudder_rad, k.rudder_limit_rad)
    return (OK, ail, elev, rud, thr, si, pi_, bi, turn_eff, gvn, gve, a0n, a0e, dpn, dpe, vdot_f, roll_cmd, theta_cmd,
            gamma_cmd, accel, tn, te, xte, seg_index, done)


LAWS = jit.compile_laws(globals(), ("propagate_gps", "step_laws"), guidance.LAWS, autopilot.LAWS)


def step(nav: AircraftState, cfg: OnboardConfig, plan_segments, mem: FccMemory, gains: AutopilotGains,
         params: GuidanceParams, trim: SurfaceCmd, dt_s: float) -> tuple[SurfaceCmd, FccMemory, FccOutput]:
    """One 50 Hz step of guidance and control.

    nav: the navigation solution (local NED, from the sensors); cfg: the onboard configuration
    (decoded uplink); plan_segments: the mission-4 plan (planner segments, compiled PathSegs, or
    None/empty), compiled once per distinct object; mem: the memory from the previous step
    (FccMemory.initial() at the start); gains, params: autopilot gains and guidance parameters
    (the gains flown are missions.flown_gains(cfg, gains): the uplink's speed and beta gains);
    trim: the trim surface commands (Plant.trim_cmd()); dt_s [s].
    The uplinked L is scaled with the ground speed (guidance.scheduled_l1_m), and the GPS
    velocity and position are propagated from the latest fix (propagate_gps) when
    params.gps_propagate is set. Mission 0 (manual) holds trim and clears the integrators. Mission 4
    without a plan loiters about the origin as mission 3 does. A new mission starts from its
    beginning; the integrators carry over between automatic missions (bumpless)."""
    mission = cfg.mission
    if mission == MISSION_MANUAL:
        return _manual_step(mem, plan_segments, trim)
    pn, pe, pd, vn, ve, vd, phi, theta, psi, p, q, r = nav.floats or state_floats(nav)
    ax, _, az = nav.accel_frd_mps2.tolist()
    mode, which, k_seg, follows_plan, seg_index, in_loiter, ctx = _dispatch(cfg, plan_segments, mem, psi)
    if mem.mission > MISSION_MANUAL:
        si, pi_, bi, vdot_f = mem.speed_int_m, mem.pitch_int_rad_s, mem.bank_int_rad_s, mem.vdot_filt_mps2
    else:
        si = pi_ = bi = vdot_f = 0.0  # integrators and filters were not running in manual flight
    args = (pn, pe, pd, vn, ve, vd, phi, theta, psi, p, q, r, nav.airspeed_mps, nav.alpha_rad, nav.beta_rad, ax, az,
            si, pi_, bi,
            mem.turn_eff, mem.gps_vn_mps, mem.gps_ve_mps, mem.air0_n_mps, mem.air0_e_mps, mem.dpos_n_m, mem.dpos_e_m,
            vdot_f)
    consts = _constants(cfg, gains, params, trim)
    res = _step_laws(mode, args, k_seg, consts, ctx.forms[which], dt_s)
    if follows_plan:
        seg_index = res[_SEG]
        if res[_DONE]:  # past the plan's end: the goal loiter from this step on
            in_loiter = True
            ctx = _goal_loiter(ctx, cfg)
            res = _step_laws(MODE_LOITER, args, seg_index, consts, ctx.forms[_CIRCLE], dt_s)
    (_, ail, elev, rud, thr, si, pi_, bi, turn_eff, gvn, gve, a0n, a0e, dpn, dpe, vdot_f, roll_cmd, theta_cmd,
     gamma_cmd, accel, tn, te, xte, _, _) = res  # StepLaws' fields, unpacked by position (no object per step)
    new_mem = _new_tuple(FccMemory, (mission, seg_index, si, pi_, bi, turn_eff, in_loiter, ctx, gvn, gve, a0n, a0e,
                                     dpn, dpe, vdot_f))
    out = _new_tuple(FccOutput, (mission, roll_cmd, theta_cmd, gamma_cmd, cfg.cruise_vel_mps, accel, tn, te, xte,
                                 seg_index, in_loiter))
    return _make_cmd(ail, elev, rud, thr), new_mem, out


def _dispatch(cfg: OnboardConfig, plan_segments, mem: FccMemory, psi: float) -> tuple:
    """What an automatic-mission step flies: (mode, form (_LINE, _CIRCLE or _PATH), the segment
    step_laws starts from, whether it follows the plan, seg_index, in_loiter, context), the context
    rebuilt when the mission, the plan or the loiter circle changed. psi [rad]: the heading, which
    fixes mission 2's line when that mission starts."""
    mission = cfg.mission
    seg_index, in_loiter, ctx = _mission_context(mission, plan_segments, mem, mem.ctx)
    follows_plan = False
    k_seg = seg_index
    if mission == MISSION_BANK_HOLD:
        mode, which = MODE_BANK, _PATH
    elif mission == MISSION_LINE_NORTH:
        if ctx.line is None:
            ctx = MissionContext(line_north(psi), ctx.circle, ctx.plan_ref, ctx.path)
        mode, which, k_seg = MODE_PATH, _LINE, 0
    elif mission == MISSION_LOITER or not ctx.path:
        in_loiter = True
        c = ctx.circle
        if c is None or c.radius_m != cfg.loiter_r_m or c.center_n != 0.0 or c.center_e != 0.0:
            ctx = MissionContext(ctx.line, guidance.make_circle((0.0, 0.0), cfg.loiter_r_m), ctx.plan_ref, ctx.path)
        mode, which = MODE_LOITER, _CIRCLE
    elif in_loiter:
        if ctx.circle is None or abs(ctx.circle.radius_m) != abs(cfg.loiter_r_m):  # new loiter R
            ctx = _goal_loiter(ctx, cfg)
        mode, which = MODE_LOITER, _CIRCLE
    else:
        mode, which, follows_plan = MODE_PATH, _PATH, True
    return mode, which, k_seg, follows_plan, seg_index, in_loiter, ctx


class SteadyMode(NamedTuple):
    """What steady_mode returns: step_laws' mode, the mission form it reads (PathSegs, their
    records), whether the step follows the plan (seg_index then comes from step_laws, and a step
    whose plan ended is no longer steady), and the memory's in_loiter."""

    mode: int
    forms: tuple
    follows_plan: bool
    in_loiter: bool


def steady_mode(cfg: OnboardConfig, plan_segments, mem: FccMemory) -> SteadyMode | None:
    """The mode step() flies from mem when that step changes nothing but the laws' numbers: an
    automatic mission already running (mem.mission), its context kept (the same plan, line and
    loiter circle), starting from mem.seg_index, in mem's loiter state. Then step() is exactly
    step_laws(mode, nav, mem's entries, mem.seg_index, constants, forms) with the memory's
    floats and, when following the plan, seg_index from step_laws (its path not done); and so
    is every later step while cfg, plan_segments and mem's mission, in_loiter and ctx stay the
    same objects (a lockstep batch flies those steps from arrays, sim.loop.batch). None otherwise
    (mission 0, a mission or plan change, a new loiter circle): fly that step with step()."""
    if cfg.mission == MISSION_MANUAL or cfg.mission != mem.mission:
        return None
    mode, which, k_seg, follows_plan, seg_index, in_loiter, ctx = _dispatch(cfg, plan_segments, mem, _NAN)
    if ctx is not mem.ctx or k_seg != mem.seg_index or seg_index != mem.seg_index or in_loiter != mem.in_loiter:
        return None
    return SteadyMode(mode, ctx.forms[which], follows_plan, in_loiter)


_SEG, _DONE = StepLaws._fields.index("seg_index"), StepLaws._fields.index("done")
# the compiled step_laws for the one signature step() calls it with: numba's dispatcher would
# type all 30 arguments on every call (~1 us, a third of the step); set by warm_up()
_entry = None


def _step_laws(mode: int, args: tuple, seg_index: int, consts, forms: tuple, dt_s: float) -> tuple:
    """step_laws on one mission form (PathSegs, their records): compiled, else (the compiled law
    refused the step, or no numba) uncompiled."""
    if consts.record is not None:
        if _entry is None:
            warm_up()
        res = _entry(mode, *args, seg_index, consts.record, forms[1], dt_s, True)
        if res[0] == OK:
            return res
    return step_laws(mode, *args, seg_index, consts.python, forms[0], dt_s, False)


def _goal_loiter(ctx: MissionContext, cfg: OnboardConfig) -> MissionContext:
    """The context with mission 4's loiter circle at the goal (missions.goal_loiter_center)."""
    cn, ce, rho = goal_loiter_center(ctx.path, cfg.loiter_r_m)
    return MissionContext(ctx.line, guidance.make_circle((cn, ce), rho), ctx.plan_ref, ctx.path)


class _Constants(NamedTuple):
    python: tuple  # (FccConstants,): what step_laws reads uncompiled
    record: np.ndarray | None  # the same as a 1-row CONSTANTS_DTYPE array; None without numba or if not finite


_K_MEMO: list = [None]  # (cfg, gains, params, trim, constants) of the last configuration flown
# ... and of the last _K_MEMO_SIZE ones, by the objects' ids (a lockstep batch flies many configurations)
_K_RECENT: OrderedDict[tuple, tuple] = OrderedDict()
_K_MEMO_SIZE = 512


def _constants(cfg: OnboardConfig, gains: AutopilotGains, params: GuidanceParams, trim: SurfaceCmd) -> _Constants:
    """The configuration as step_laws reads it. Memoised on the objects' identity (a pure
    function of immutable inputs; the memo holds them, so an id is never reused)."""
    m = _K_MEMO[0]
    if m is not None and m[0] is cfg and m[1] is gains and m[2] is params and m[3] is trim:
        return m[4]
    key = (id(cfg), id(gains), id(params), id(trim))
    m = _K_RECENT.get(key)
    if m is not None:
        _K_MEMO[0] = m
        return m[4]
    flown = flown_gains(cfg, gains)
    k = FccConstants(cfg.guidance_l_m, cfg.cruise_vel_mps, cfg.target_height_m, cfg.target_phi_rad, cfg.rudder_trim_rad,
                     *(getattr(params, f.name) for f in fields(GuidanceParams)),
                     *(_const_value(flown, f.name) for f in fields(AutopilotGains)),
                     trim.aileron_rad, trim.elevator_rad, trim.rudder_rad, trim.throttle_norm)
    finite = all(math.isfinite(v) for v in k)
    record = np.array([tuple(k)], dtype=CONSTANTS_DTYPE) if finite and LAWS is not None else None
    consts = _Constants((k,), record)
    _K_MEMO[0] = _K_RECENT[key] = (cfg, gains, params, trim, consts)
    if len(_K_RECENT) > _K_MEMO_SIZE:
        _K_RECENT.popitem(last=False)
    return consts


def _mission_context(mission: int, plan_segments, mem: FccMemory, ctx: MissionContext):
    """(seg_index, in_loiter, ctx) for this step: the memory's, restarted at the first segment
    when the mission changed or a new plan arrived (whose compiled path the context then holds)."""
    seg_index, in_loiter = mem.seg_index, mem.in_loiter
    if mission != mem.mission:
        seg_index, in_loiter = 0, False
        ctx = MissionContext(plan_ref=ctx.plan_ref, path=ctx.path)
    if plan_segments is not ctx.plan_ref:
        path = guidance.compile_path(plan_segments) if plan_segments else ()
        seg_index, in_loiter = 0, False
        ctx = MissionContext(ctx.line, None, plan_segments, path)
    return seg_index, in_loiter, ctx


def _manual_step(mem: FccMemory, plan_segments, trim: SurfaceCmd) -> tuple[SurfaceCmd, FccMemory, FccOutput]:
    """Mission 0: hold trim, integrators cleared (the memory kept while nothing changes)."""
    if mem.mission == MISSION_MANUAL and mem.ctx.plan_ref is plan_segments:
        return trim, mem, _MANUAL_OUT
    return trim, FccMemory(MISSION_MANUAL, ctx=MissionContext(plan_ref=plan_segments)), _MANUAL_OUT




def warm_up() -> None:
    """Compile (or load from the cache) the compiled step_laws once per process, so that a flight's
    wall time measures the flight, not the compiler, and keep its entry point for step(). Idempotent;
    the first call on a machine compiles for some seconds, later processes load it from the cache
    beside the sources."""
    global _entry
    if _entry is not None or LAWS is None:
        return
    law = LAWS.step_laws
    k = np.zeros(1, dtype=CONSTANTS_DTYPE)
    k[0]["guidance_l_m"] = k[0]["cruise_vel_mps"] = k[0]["g_mps2"] = 1.0
    circle = segment_rows((guidance.make_circle((0.0, 0.0), 1.0),))
    for mode in (MODE_BANK, MODE_PATH, MODE_LOITER):
        law(mode, *([0.0] * 28), 0, k, circle, 0.02, True)
    (sig,) = law.signatures  # one: step() calls it with these types only
    _entry = law.get_overload(sig)
