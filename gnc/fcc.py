"""The flight control computer: the thesis's "Embedded GNC" block (Fig. 4.3) as one pure step.

Mission logic, guidance (eqs 2.1-2.4, 4.2.2) and autopilot (eqs 2.5-2.12) at 50 Hz. Inputs and
outputs in the local NED frame, SI, radians. All memory is explicit (FccMemory in, FccMemory out).
step() does the mission logic in Python and the per-step laws in one compiled call
(gnc.kernels.step_kernel); _step_python states the same laws in plain Python, with the math module,
and flies the steps the kernel hands back (non-finite values, the rare geometry that needs
math.hypot) or every step without numba. tests/unit/gnc/test_fcc_laws.py holds both to the public
functions of gnc.guidance and gnc.autopilot bit for bit. The results are built as a SurfaceCmd
(frozen_maker) and NamedTuples (tuple.__new__): the loop around JSBSim costs ~13 us per 20 ms
control step (benchmarks/sim.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import NamedTuple

import numpy as np

from skyscout.gnc import guidance, kernels
from skyscout.gnc.autopilot import AutopilotGains, PidState, _pi_channel
from skyscout.gnc.guidance import GuidanceParams, PathSeg
from skyscout.gnc.missions import (MISSION_BANK_HOLD, MISSION_LINE_NORTH, MISSION_LOITER, MISSION_MANUAL, OnboardConfig, goal_loiter_center, line_north)
from skyscout.gnc.state import AircraftState, SurfaceCmd, frozen_maker, state_floats

_NAN = math.nan
_sin, _cos, _tan, _atan, _sqrt = math.sin, math.cos, math.tan, math.atan, math.sqrt


@dataclass(frozen=True, slots=True)
class MissionContext:
    """The slowly changing part of the FCC memory: rebuilt on a mission, plan or loiter change.

    line: mission 2's line (fixed when the mission starts); circle: the loiter circle of mission 3
    or of mission 4 after the goal (guidance.make_circle), None otherwise; plan_ref/path: the plan
    object last given and its compiled form."""

    line: PathSeg | None = None
    circle: PathSeg | None = None
    plan_ref: object = None
    path: tuple = ()
    # line, circle and path as gnc.kernels segment rows, made once with the context
    line_rows: np.ndarray = field(init=False, repr=False, compare=False)
    circle_rows: np.ndarray = field(init=False, repr=False, compare=False)
    path_rows: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "line_rows", _segment_rows(() if self.line is None else (self.line,)))
        object.__setattr__(self, "circle_rows", _segment_rows(() if self.circle is None else (self.circle,)))
        object.__setattr__(self, "path_rows", _segment_rows(self.path))


def _segment_rows(segs) -> np.ndarray:
    """PathSegs as an (n, 14) float array of their fields in order (gnc.kernels.SEG_*)."""
    rows = [[float(getattr(sg, f.name)) for f in fields(PathSeg)] for sg in segs]
    return np.array(rows, dtype=np.float64).reshape(-1, len(fields(PathSeg)))


_NO_CONTEXT = MissionContext()


class FccMemory(NamedTuple):
    """Everything the FCC remembers between steps.

    mission: the mission flown at the last step (-1 before the first); seg_index: current plan
    segment; speed_int_m, pitch_int_rad_s, bank_int_rad_s: autopilot integrals (PidState);
    turn_eff: turn-efficiency estimate of the lateral guidance (guidance.turn_efficiency_update);
    in_loiter: loitering (mission 3, or mission 4 past the goal); ctx: MissionContext;
    gps_vn_mps, gps_ve_mps: the GPS velocity last seen (a change marks a new fix);
    air0_n_mps, air0_e_mps: the horizontal air-relative velocity at that fix's time of validity;
    dpos_n_m, dpos_e_m: position correction accumulated since then (see propagate_gps).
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


def propagate_gps(vn: float, ve: float, psi: float, psi_dot: float, airspeed: float, mem: FccMemory,
                  latency_s: float, dt_s: float) -> tuple[float, float, float, float, float, float, float, float]:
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
    psi [rad] heading, psi_dot [rad/s] its rate, airspeed [m/s]; latency_s, dt_s [s]."""
    c, s = math.cos(psi), math.sin(psi)
    if vn != mem.gps_vn_mps or ve != mem.gps_ve_mps:
        p0 = psi - psi_dot * latency_s
        a0n, a0e = airspeed * math.cos(p0), airspeed * math.sin(p0)
        dvn, dve = airspeed * c - a0n, airspeed * s - a0e
        half = 0.5 * latency_s
        return vn + dvn, ve + dve, half * dvn, half * dve, vn, ve, a0n, a0e
    a0n, a0e = mem.air0_n_mps, mem.air0_e_mps
    dvn, dve = airspeed * c - a0n, airspeed * s - a0e
    return (vn + dvn, ve + dve, mem.dpos_n_m + dvn * dt_s, mem.dpos_e_m + dve * dt_s, vn, ve, a0n, a0e)


def step(nav: AircraftState, cfg: OnboardConfig, plan_segments, mem: FccMemory, gains: AutopilotGains,
         params: GuidanceParams, trim: SurfaceCmd, dt_s: float) -> tuple[SurfaceCmd, FccMemory, FccOutput]:
    """One 50 Hz step of guidance and control.

    nav: the navigation solution (local NED, from the sensors); cfg: the onboard configuration
    (decoded uplink); plan_segments: the mission-4 plan (planner segments, compiled PathSegs, or
    None/empty), compiled once per distinct object; mem: the memory from the previous step
    (FccMemory.initial() at the start); gains, params: autopilot gains and guidance parameters
    (the uplink's speed gains, beta gain, rudder trim and L take precedence over the
    corresponding entries of gains); trim: the trim surface commands (Plant.trim_cmd()); dt_s [s].
    The uplinked L is scaled with the ground speed (guidance.scheduled_l1_m), and the GPS
    velocity and position are propagated from the latest fix (propagate_gps) when
    params.gps_propagate is set. Mission 0 (manual) holds trim and clears the integrators. Mission 4
    without a plan loiters about the origin as mission 3 does. A new mission starts from its
    beginning; the integrators carry over between automatic missions (bumpless)."""
    mission = cfg.mission
    ctx = mem.ctx
    if mission == MISSION_MANUAL:
        return _manual_step(mem, plan_segments, trim)
    K = _constants(cfg, gains, params, trim) if _kernel is not None else None
    if K is None:
        return _step_python(nav, cfg, plan_segments, mem, gains, params, trim, dt_s)
    # the mission logic of _step_python, then its laws in one compiled call
    pn, pe, pd, vn, ve, _, phi, theta, psi, p, q, r = nav.floats or state_floats(nav)
    seg_index, in_loiter, ctx = _mission_context(mission, plan_segments, mem, ctx)
    path = ctx.path
    follows_plan = False
    if mission == MISSION_BANK_HOLD:
        mode, rows, k_seg = kernels.MODE_BANK, ctx.path_rows, seg_index
    elif mission == MISSION_LINE_NORTH:
        if ctx.line is None:
            ctx = MissionContext(line_north(psi), ctx.circle, ctx.plan_ref, ctx.path)
        mode, rows, k_seg = kernels.MODE_PATH, ctx.line_rows, 0
    elif mission == MISSION_LOITER or not path:
        in_loiter = True
        c = ctx.circle
        if c is None or c.radius_m != cfg.loiter_r_m or c.center_n != 0.0 or c.center_e != 0.0:
            ctx = MissionContext(ctx.line, guidance.make_circle((0.0, 0.0), cfg.loiter_r_m), ctx.plan_ref, ctx.path)
        mode, rows, k_seg = kernels.MODE_LOITER, ctx.circle_rows, seg_index
    elif in_loiter:
        if ctx.circle is None or abs(ctx.circle.radius_m) != abs(cfg.loiter_r_m):  # new loiter R
            cn, ce, rho = goal_loiter_center(path, cfg.loiter_r_m)
            ctx = MissionContext(ctx.line, guidance.make_circle((cn, ce), rho), ctx.plan_ref, path)
        mode, rows, k_seg = kernels.MODE_LOITER, ctx.circle_rows, seg_index
    else:
        mode, rows, k_seg, follows_plan = kernels.MODE_PATH, ctx.path_rows, seg_index, True
    if mem.mission > MISSION_MANUAL:
        si, pi_, bi = mem.speed_int_m, mem.pitch_int_rad_s, mem.bank_int_rad_s
    else:
        si = pi_ = bi = 0.0  # integrators were not running in manual flight
    args = (pn, pe, pd, vn, ve, phi, theta, psi, p, q, r, nav.airspeed_mps, nav.alpha_rad, nav.beta_rad, si, pi_, bi,
            mem.turn_eff, mem.gps_vn_mps, mem.gps_ve_mps, mem.air0_n_mps, mem.air0_e_mps, mem.dpos_n_m, mem.dpos_e_m)
    res = _kernel(mode, *args, k_seg, K, rows, dt_s)
    if follows_plan:
        seg_index = res[22]
        if res[23] and res[0] == kernels.OK:  # past the plan's end: the goal loiter from this step on
            in_loiter = True
            cn, ce, rho = goal_loiter_center(path, cfg.loiter_r_m)
            ctx = MissionContext(ctx.line, guidance.make_circle((cn, ce), rho), ctx.plan_ref, path)
            res = _kernel(kernels.MODE_LOITER, *args, seg_index, K, ctx.circle_rows, dt_s)
    if res[0] != kernels.OK:
        return _step_python(nav, cfg, plan_segments, mem, gains, params, trim, dt_s)
    (_, ail, elev, rud, thr, si, pi_, bi, turn_eff, gvn, gve, a0n, a0e, dpn, dpe, roll_cmd, theta_cmd, gamma_cmd, accel,
     tn, te, xte, _, _) = res
    new_mem = _new_tuple(FccMemory, (mission, seg_index, si, pi_, bi, turn_eff, in_loiter, ctx, gvn, gve, a0n, a0e,
                                     dpn, dpe))
    out = _new_tuple(FccOutput, (mission, roll_cmd, theta_cmd, gamma_cmd, cfg.cruise_vel_mps, accel, tn, te, xte,
                                 seg_index, in_loiter))
    return _make_cmd(ail, elev, rud, thr), new_mem, out


_kernel = kernels.step_kernel if kernels.AVAILABLE else None  # None: numba missing, Python only
_K_MEMO: list = [None]  # (cfg, gains, params, trim, constants) of the last configuration flown


def _constants(cfg: OnboardConfig, gains: AutopilotGains, params: GuidanceParams, trim: SurfaceCmd):
    """The configuration as gnc.kernels' constants vector (K_* entries), or None when an entry is
    not finite (the Python statement then flies every step). Memoised on the objects' identity (a
    pure function of immutable inputs; the memo holds them, so an id is never reused)."""
    m = _K_MEMO[0]
    if m is not None and m[0] is cfg and m[1] is gains and m[2] is params and m[3] is trim:
        return m[4]
    k = np.empty(kernels.N_CONSTANTS)
    for i, v in ((kernels.K_L, cfg.guidance_l_m), (kernels.K_VCMD, cfg.cruise_vel_mps),
                 (kernels.K_HCMD, cfg.target_height_m), (kernels.K_PHI_T, cfg.target_phi_rad),
                 (kernels.K_VKP, cfg.vel_kp), (kernels.K_VKI, cfg.vel_ki), (kernels.K_BETA_K, cfg.beta_gain),
                 (kernels.K_RUD_TRIM, cfg.rudder_trim_rad), (kernels.K_PROPAGATE, bool(params.gps_propagate)),
                 (kernels.K_LATENCY, params.gps_latency_s), (kernels.K_SCHEDULE, bool(params.l1_speed_schedule)),
                 (kernels.K_RATIO_MIN, params.l1_speed_ratio_min), (kernels.K_RATIO_MAX, params.l1_speed_ratio_max),
                 (kernels.K_BANK_LIM, params.bank_limit_rad), (kernels.K_G, params.g_mps2),
                 (kernels.K_MIN_GS2, params.min_groundspeed_mps ** 2), (kernels.K_TA_FRAC, params.turn_adapt_frac),
                 (kernels.K_TA_BAND, params.turn_adapt_band_m), (kernels.K_TA_LIM, params.turn_adapt_limit),
                 (kernels.K_K_GAMMA, params.k_gamma_radpm), (kernels.K_GAMMA_LIM, params.gamma_limit_rad),
                 (kernels.K_SPEED_GS, bool(gains.speed_on_groundspeed)), (kernels.K_SI_LIM, gains.speed_int_limit_m),
                 (kernels.K_PKP, gains.pitch_kp), (kernels.K_PKI, gains.pitch_ki_1ps),
                 (kernels.K_PKD, gains.pitch_kd_s),
                 (kernels.K_E_LIM, gains.elevator_limit_rad), (kernels.K_PI_LIM, gains.pitch_int_limit_rad_s),
                 (kernels.K_BKP, gains.bank_kp), (kernels.K_BKI, gains.bank_ki_1ps), (kernels.K_BKD, gains.bank_kd_s),
                 (kernels.K_A_LIM, gains.aileron_limit_rad), (kernels.K_BI_LIM, gains.bank_int_limit_rad_s),
                 (kernels.K_B_BAND, gains.bank_int_band_rad), (kernels.K_R_LIM, gains.rudder_limit_rad),
                 (kernels.K_TRIM_A, trim.aileron_rad), (kernels.K_TRIM_E, trim.elevator_rad),
                 (kernels.K_TRIM_R, trim.rudder_rad), (kernels.K_TRIM_T, trim.throttle_norm)):
        k[i] = float(v)
    k = k if np.isfinite(k).all() else None
    _K_MEMO[0] = (cfg, gains, params, trim, k)
    return k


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


def _step_python(nav: AircraftState, cfg: OnboardConfig, plan_segments, mem: FccMemory, gains: AutopilotGains,
                 params: GuidanceParams, trim: SurfaceCmd, dt_s: float) -> tuple[SurfaceCmd, FccMemory, FccOutput]:
    """step() in Python: the statement of every law that gnc.kernels.step_kernel compiles, and the
    step for what the kernel hands back (non-finite values, the geometry that needs math.hypot)."""
    mission = cfg.mission
    ctx = mem.ctx
    if mission == MISSION_MANUAL:
        return _manual_step(mem, plan_segments, trim)

    pn, pe, pd, vn, ve, _, phi, theta, psi, p, q, r = nav.floats or state_floats(nav)
    airspeed = nav.airspeed_mps
    # The laws below are those of propagate_gps, gnc.guidance (scheduled_l1_m,
    # turn_efficiency_update, bank_from_accel, longitudinal_guidance) and gnc.autopilot's
    # sideslip_hold, written out in the same arithmetic (a call per law cost a fifth of the loop's
    # budget around JSBSim before the kernel flew the common steps); the PI channels call
    # gnc.autopilot's own. tests/unit/gnc/test_fcc_laws.py holds this step to the composition of those
    # functions bit for bit.
    if mem.mission > MISSION_MANUAL:
        si, pi_, bi = mem.speed_int_m, mem.pitch_int_rad_s, mem.bank_int_rad_s
    else:
        si = pi_ = bi = 0.0  # integrators were not running in manual flight
    turn_eff = mem.turn_eff
    gvn, gve = vn, ve
    if params.gps_propagate:  # propagate_gps
        psi_dot = (q * _sin(phi) + r * _cos(phi)) / _cos(theta)  # Euler kinematics
        c, s = _cos(psi), _sin(psi)
        if vn != mem.gps_vn_mps or ve != mem.gps_ve_mps:
            latency = params.gps_latency_s
            p0 = psi - psi_dot * latency
            a0n, a0e = airspeed * _cos(p0), airspeed * _sin(p0)
            dvn, dve = airspeed * c - a0n, airspeed * s - a0e
            half = 0.5 * latency
            dpn, dpe = half * dvn, half * dve
        else:
            a0n, a0e = mem.air0_n_mps, mem.air0_e_mps
            dvn, dve = airspeed * c - a0n, airspeed * s - a0e
            dpn, dpe = mem.dpos_n_m + dvn * dt_s, mem.dpos_e_m + dve * dt_s
        vn, ve = vn + dvn, ve + dve
        pn += dpn
        pe += dpe
    else:
        dpn = dpe = a0n = a0e = 0.0
    seg_index, in_loiter, ctx = _mission_context(mission, plan_segments, mem, ctx)
    path = ctx.path

    vg = _sqrt(vn * vn + ve * ve)
    v_cmd = cfg.cruise_vel_mps
    l1 = cfg.guidance_l_m
    if params.l1_speed_schedule and v_cmd > 0.0:  # scheduled_l1_m
        ratio = vg / v_cmd
        lo, hi = params.l1_speed_ratio_min, params.l1_speed_ratio_max
        l1 *= lo if ratio < lo else (hi if ratio > hi else ratio)
    if mission == MISSION_BANK_HOLD:
        lim = params.bank_limit_rad
        t = cfg.target_phi_rad
        roll_cmd = lim if t > lim else (-lim if t < -lim else t)
        accel = params.g_mps2 * _tan(roll_cmd)
        tn = te = xte = _NAN
    else:
        radius = _NAN  # the circle being flown, for the turn-efficiency estimate
        if mission == MISSION_LINE_NORTH:
            if ctx.line is None:
                ctx = MissionContext(line_north(psi), ctx.circle, ctx.plan_ref, ctx.path)
            a, tn, te, xte, _, _ = guidance.follow_path_core(pn, pe, vn, ve, (ctx.line,), 0, l1, params)
        elif mission == MISSION_LOITER or not path:
            in_loiter = True
            c = ctx.circle
            if c is None or c.radius_m != cfg.loiter_r_m or c.center_n != 0.0 or c.center_e != 0.0:
                ctx = MissionContext(ctx.line, guidance.make_circle((0.0, 0.0), cfg.loiter_r_m), ctx.plan_ref,
                                     ctx.path)
            a, tn, te, xte = guidance.loiter_core(pn, pe, vn, ve, ctx.circle, l1, params)
            radius = ctx.circle.radius_m
        else:  # MISSION_PLAN with a plan
            if not in_loiter:
                a, tn, te, xte, seg_index, done = guidance.follow_path_core(pn, pe, vn, ve, path, seg_index, l1,
                                                                            params)
                radius = path[seg_index].radius_m  # NaN on lines: no feedforward, no adaptation
                if done:
                    in_loiter = True
                    cn, ce, rho = goal_loiter_center(path, cfg.loiter_r_m)
                    ctx = MissionContext(ctx.line, guidance.make_circle((cn, ce), rho), ctx.plan_ref, path)
            if in_loiter:
                if ctx.circle is None or abs(ctx.circle.radius_m) != abs(cfg.loiter_r_m):  # new loiter R
                    cn, ce, rho = goal_loiter_center(path, cfg.loiter_r_m)
                    ctx = MissionContext(ctx.line, guidance.make_circle((cn, ce), rho), ctx.plan_ref, path)
                a, tn, te, xte = guidance.loiter_core(pn, pe, vn, ve, ctx.circle, l1, params)
                radius = ctx.circle.radius_m
        # turn_efficiency_update: no feedforward and no adaptation without a circle (NaN radius)
        if radius != radius or radius == 0.0 or not vg > 0.0:
            accel = a + 0.0
        else:
            d = 1.0 if radius > 0.0 else -1.0
            rr = abs(radius)
            k = params.turn_adapt_frac
            band = params.turn_adapt_band_m
            if k > 0.0 and -band < xte < band:
                turn_eff -= 4.0 * k * vg * rr / (l1 * l1 * l1) * d * xte * dt_s
                lim = params.turn_adapt_limit
                turn_eff = lim if turn_eff > lim else (-lim if turn_eff < -lim else turn_eff)
            accel = a + d * turn_eff * vg * vg / rr
        roll_cmd = _atan(accel / params.g_mps2)  # bank_from_accel
        lim = params.bank_limit_rad
        roll_cmd = lim if roll_cmd > lim else (-lim if roll_cmd < -lim else roll_cmd)

    gamma_cmd = -params.k_gamma_radpm * (-pd - cfg.target_height_m)  # longitudinal_guidance
    lim = params.gamma_limit_rad
    gamma_cmd = lim if gamma_cmd > lim else (-lim if gamma_cmd < -lim else gamma_cmd)
    theta_cmd = nav.alpha_rad + gamma_cmd
    speed = vg if gains.speed_on_groundspeed else airspeed

    # the autopilot's channels (gnc.autopilot speed_hold, pitch_hold, bank_hold): throttle in [0, 1]
    # from the uplinked speed gains; elevator; aileron, not integrating while |e| >= the band
    thr, si = _pi_channel(speed - v_cmd, si, cfg.vel_kp, cfg.vel_ki, 0.0, -1.0, trim.throttle_norm, 0.0, 1.0,
                          gains.speed_int_limit_m, dt_s)
    hi = gains.elevator_limit_rad
    elev, pi_ = _pi_channel(theta - theta_cmd, pi_, gains.pitch_kp, gains.pitch_ki_1ps, gains.pitch_kd_s * q, 1.0,
                            trim.elevator_rad, -hi, hi, gains.pitch_int_limit_rad_s, dt_s)
    hi = gains.aileron_limit_rad
    ail, bi = _pi_channel(phi - roll_cmd, bi, gains.bank_kp, gains.bank_ki_1ps, gains.bank_kd_s * p, -1.0,
                          trim.aileron_rad, -hi, hi, gains.bank_int_limit_rad_s, dt_s, gains.bank_int_band_rad)
    # sideslip_hold
    hi = gains.rudder_limit_rad
    rud = trim.rudder_rad + cfg.rudder_trim_rad - cfg.beta_gain * nav.beta_rad
    rud = -hi if rud < -hi else (hi if rud > hi else rud)
    new_mem = _new_tuple(FccMemory, (mission, seg_index, si, pi_, bi, turn_eff, in_loiter, ctx, gvn, gve, a0n, a0e,
                                     dpn, dpe))
    out = _new_tuple(FccOutput, (mission, roll_cmd, theta_cmd, gamma_cmd, v_cmd, accel, tn, te, xte, seg_index,
                                 in_loiter))
    return _make_cmd(ail, elev, rud, thr), new_mem, out
