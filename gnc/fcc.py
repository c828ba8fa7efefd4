"""The flight control computer: the thesis's "Embedded GNC" block (Fig. 4.3) as one pure step.

Mission logic, guidance (eqs 2.1-2.4, 4.2.2) and autopilot (eqs 2.5-2.12) at 50 Hz. Inputs and
outputs in the local NED frame, SI, radians. All memory is explicit (FccMemory in, FccMemory out).
The per-step path uses plain floats and the math module, and builds its three result objects
with frozen_maker (the generated __init__ of a frozen dataclass costs ~0.3 us per field): the whole
loop around JSBSim has about 60 us per control step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from gnc import guidance
from gnc.autopilot import AutopilotGains, PidState, control_core
from gnc.guidance import GuidanceParams, PathSeg
from gnc.missions import (MISSION_BANK_HOLD, MISSION_LINE_NORTH, MISSION_LOITER, MISSION_MANUAL, MISSION_PLAN,
                          OnboardConfig, goal_loiter_center, line_north)
from gnc.state import AircraftState, SurfaceCmd

_NAN = math.nan


def frozen_maker(cls):
    """A positional constructor for a frozen slots dataclass that sets the slots directly.

    Same object as cls(*values) (the dataclass __init__ of these classes only assigns), about 2.5x
    faster, which matters for the three objects built every 20 ms step."""
    names = [f.name for f in fields(cls)]
    ns = {"_new": object.__new__, "_cls": cls}
    body = [f"def make({', '.join(names)}):", "    o = _new(_cls)"]
    for n in names:
        ns[f"_set_{n}"] = cls.__dict__[n].__set__
        body.append(f"    _set_{n}(o, {n})")
    body.append("    return o")
    exec("\n".join(body), ns)  # noqa: S102 - generated from the dataclass's own field names
    return ns["make"]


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


_NO_CONTEXT = MissionContext()


@dataclass(frozen=True, slots=True)
class FccMemory:
    """Everything the FCC remembers between steps.

    mission: the mission flown at the last step (-1 before the first); seg_index: current plan
    segment; speed_int_m, pitch_int_rad_s, bank_int_rad_s: autopilot integrals (PidState);
    turn_eff: turn-efficiency estimate of the lateral guidance (guidance.turn_efficiency_update);
    in_loiter: loitering (mission 3, or mission 4 past the goal); ctx: MissionContext."""

    mission: int = -1
    seg_index: int = 0
    speed_int_m: float = 0.0
    pitch_int_rad_s: float = 0.0
    bank_int_rad_s: float = 0.0
    turn_eff: float = 0.0
    in_loiter: bool = False
    ctx: MissionContext = _NO_CONTEXT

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


@dataclass(frozen=True, slots=True)
class FccOutput:
    """What the FCC decided this step, for logging: commands [rad, m/s], lateral acceleration
    command [m/s^2], target point [m] (NaN without one), cross-track error [m] (+ right of the
    path, NaN without a path), current segment, and whether it is loitering."""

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


_make_memory = frozen_maker(FccMemory)
_make_output = frozen_maker(FccOutput)
_make_cmd = frozen_maker(SurfaceCmd)
_MANUAL_OUT = FccOutput(MISSION_MANUAL, _NAN, _NAN, _NAN, _NAN, _NAN, _NAN, _NAN, _NAN, 0, False)


def step(nav: AircraftState, cfg: OnboardConfig, plan_segments, mem: FccMemory, gains: AutopilotGains,
         params: GuidanceParams, trim: SurfaceCmd, dt_s: float) -> tuple[SurfaceCmd, FccMemory, FccOutput]:
    """One 50 Hz step of guidance and control.

    nav: the navigation solution (local NED, from the sensors); cfg: the onboard configuration
    (decoded uplink); plan_segments: the mission-4 plan (planner segments, compiled PathSegs, or
    None/empty), compiled once per distinct object; mem: the memory from the previous step
    (FccMemory.initial() at the start); gains, params: autopilot gains and guidance parameters
    (the uplink's speed gains, beta gain, rudder trim and L take precedence over the
    corresponding entries of gains); trim: the trim surface commands (Plant.trim_cmd()); dt_s [s].
    Mission 0 (manual) holds trim and clears the integrators. Mission 4 without a plan loiters
    about the origin as mission 3 does. A new mission starts from its beginning; the integrators
    carry over between automatic missions (bumpless)."""
    mission = cfg.mission
    ctx = mem.ctx
    if mission == MISSION_MANUAL:
        if mem.mission == MISSION_MANUAL and ctx.plan_ref is plan_segments:
            return trim, mem, _MANUAL_OUT
        return trim, FccMemory(MISSION_MANUAL, ctx=MissionContext(plan_ref=plan_segments)), _MANUAL_OUT

    pn, pe, pd = nav.pos_ned_m.tolist()
    vn, ve, _ = nav.vel_ned_mps.tolist()
    phi, theta, psi = nav.euler_rad.tolist()
    p, q, _ = nav.omega_frd_radps.tolist()

    if mem.mission > MISSION_MANUAL:
        si, pi_, bi = mem.speed_int_m, mem.pitch_int_rad_s, mem.bank_int_rad_s
    else:
        si = pi_ = bi = 0.0  # integrators were not running in manual flight
    seg_index, in_loiter, turn_eff = mem.seg_index, mem.in_loiter, mem.turn_eff
    if mission != mem.mission:
        seg_index, in_loiter = 0, False
        ctx = MissionContext(plan_ref=ctx.plan_ref, path=ctx.path)
    if plan_segments is not ctx.plan_ref:
        path = guidance.compile_path(plan_segments) if plan_segments else ()
        seg_index, in_loiter = 0, False
        ctx = MissionContext(ctx.line, None, plan_segments, path)
    path = ctx.path

    l1 = cfg.guidance_l_m
    radius = _NAN  # the circle being flown, for the turn-efficiency estimate
    if mission == MISSION_BANK_HOLD:
        lim = params.bank_limit_rad
        t = cfg.target_phi_rad
        roll_cmd = lim if t > lim else (-lim if t < -lim else t)
        accel = params.g_mps2 * math.tan(roll_cmd)
        tn = te = xte = _NAN
    else:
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
        turn_eff, ff = guidance.turn_efficiency_update(xte, radius, math.sqrt(vn * vn + ve * ve), l1, turn_eff,
                                                       params, dt_s)
        accel = a + ff
        roll_cmd = guidance.bank_from_accel(accel, params)

    gamma_cmd, theta_cmd = guidance.longitudinal_guidance(-pd, cfg.target_height_m, nav.alpha_rad, params)
    speed = math.sqrt(vn * vn + ve * ve) if gains.speed_on_groundspeed else nav.airspeed_mps
    v_cmd = cfg.cruise_vel_mps
    ail, elev, rud, thr, si, pi_, bi = control_core(
        phi, theta, p, q, nav.beta_rad, speed, roll_cmd, theta_cmd, v_cmd, si, pi_, bi, gains, trim, dt_s,
        cfg.vel_kp, cfg.vel_ki, cfg.beta_gain, cfg.rudder_trim_rad)
    new_mem = _make_memory(mission, seg_index, si, pi_, bi, turn_eff, in_loiter, ctx)
    out = _make_output(mission, roll_cmd, theta_cmd, gamma_cmd, v_cmd, accel, tn, te, xte, seg_index, in_loiter)
    return _make_cmd(ail, elev, rud, thr), new_mem, out
