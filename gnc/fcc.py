"""The flight control computer: the thesis's "Embedded GNC" block (Fig. 4.3) as one pure step.

Mission logic, guidance (eqs 2.1-2.4, 4.2.2) and autopilot (eqs 2.5-2.12) at 50 Hz. Inputs and
outputs in the local NED frame, SI, radians. All memory is explicit (FccMemory in, FccMemory out).
The per-step path uses plain floats and the math module: the whole loop around JSBSim has about
60 us per control step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from gnc import autopilot, guidance
from gnc.autopilot import AutopilotGains, PidState
from gnc.guidance import GuidanceParams, PathSeg
from gnc.missions import (MISSION_BANK_HOLD, MISSION_LINE_NORTH, MISSION_LOITER, MISSION_MANUAL, MISSION_PLAN,
                          OnboardConfig, goal_loiter_center, line_north)
from gnc.state import AircraftState, SurfaceCmd

_NAN = math.nan


@dataclass(frozen=True, slots=True)
class FccMemory:
    """Everything the FCC remembers between steps.

    mission: the mission flown at the last step (-1 before the first); pid: autopilot
    integrators; seg_index: current plan segment; line: mission 2's line (fixed when the mission
    starts); in_loiter: mission 4 has passed the goal and loiters on (loiter_n_m, loiter_e_m,
    loiter_r_m); plan_ref/path: the plan object last given and its compiled form; turn_eff:
    the turn-efficiency estimate of the lateral guidance (guidance.turn_efficiency_update)."""

    mission: int = -1
    pid: PidState = PidState()
    seg_index: int = 0
    line: PathSeg | None = None
    in_loiter: bool = False
    loiter_n_m: float = _NAN
    loiter_e_m: float = _NAN
    loiter_r_m: float = _NAN
    plan_ref: object = None
    path: tuple = ()
    turn_eff: float = 0.0

    @staticmethod
    def initial() -> FccMemory:
        return FccMemory()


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


def step(nav: AircraftState, cfg: OnboardConfig, plan_segments, mem: FccMemory, gains: AutopilotGains,
         params: GuidanceParams, trim: SurfaceCmd, dt_s: float) -> tuple[SurfaceCmd, FccMemory, FccOutput]:
    """One 50 Hz step of guidance and control.

    nav: the navigation solution (local NED, from the sensors); cfg: the onboard configuration
    (decoded uplink); plan_segments: the mission-4 plan (planner segments, compiled PathSegs, or
    None/empty); mem: the memory from the previous step (FccMemory.initial() at the start);
    gains, params: autopilot gains and guidance parameters (the uplink's speed gains, beta gain,
    rudder trim and L take precedence over the corresponding entries of gains); trim: the trim
    surface commands (Plant.trim_cmd()); dt_s [s]: the step.
    Mission 0 (manual) holds trim and clears the integrators. Mission 4 without a plan loiters
    about the origin as mission 3 does."""
    mission = cfg.mission
    if mission == MISSION_MANUAL:
        out = FccOutput(mission, _NAN, _NAN, _NAN, _NAN, _NAN, _NAN, _NAN, _NAN, 0, False)
        if mem.mission == MISSION_MANUAL and mem.plan_ref is plan_segments:
            return trim, mem, out
        return trim, FccMemory(MISSION_MANUAL, PidState.zero(), 0, None, False, _NAN, _NAN, _NAN,
                               plan_segments, ()), out

    pn, pe, pd = nav.pos_ned_m.tolist()
    vn, ve, _ = nav.vel_ned_mps.tolist()
    phi, theta, psi = nav.euler_rad.tolist()
    p, q, _ = nav.omega_frd_radps.tolist()
    alpha = nav.alpha_rad

    # Mission entry: a new mission starts from its beginning; integrators carry over (bumpless)
    # except after manual flight, where they were not running.
    pid = mem.pid if mem.mission > MISSION_MANUAL else PidState.zero()
    seg_index, line, in_loiter = mem.seg_index, mem.line, mem.in_loiter
    lo_n, lo_e, lo_r = mem.loiter_n_m, mem.loiter_e_m, mem.loiter_r_m
    plan_ref, path = mem.plan_ref, mem.path
    turn_eff = mem.turn_eff
    if mission != mem.mission:
        seg_index, line, in_loiter, lo_n, lo_e, lo_r = 0, None, False, _NAN, _NAN, _NAN
    if plan_segments is not plan_ref:
        plan_ref = plan_segments
        path = guidance.compile_path(plan_segments) if plan_segments else ()
        seg_index, in_loiter, lo_n, lo_e, lo_r = 0, False, _NAN, _NAN, _NAN

    l1 = cfg.guidance_l_m
    if mission == MISSION_BANK_HOLD:
        lim = params.bank_limit_rad
        t = cfg.target_phi_rad
        roll_cmd = lim if t > lim else (-lim if t < -lim else t)
        lat = guidance.LateralCmd(roll_cmd, params.g_mps2 * math.tan(roll_cmd), _NAN, _NAN, _NAN, 0, False)
    elif mission == MISSION_LINE_NORTH:
        if line is None:
            line = line_north(psi)
        lat = guidance.follow_path(pn, pe, vn, ve, (line,), 0, l1, params)
    elif mission == MISSION_LOITER or not path:
        in_loiter = True
        lat = guidance.loiter(pn, pe, vn, ve, 0.0, 0.0, cfg.loiter_r_m, l1, params)
    else:  # MISSION_PLAN with a plan
        if not in_loiter:
            lat = guidance.follow_path(pn, pe, vn, ve, path, seg_index, l1, params)
            seg_index = lat.seg_index
            if lat.done:
                in_loiter = True
                lo_n, lo_e, lo_r = goal_loiter_center(path, cfg.loiter_r_m)
        if in_loiter:
            lat = guidance.loiter(pn, pe, vn, ve, lo_n, lo_e, lo_r, l1, params)
    if mission == MISSION_BANK_HOLD:
        accel, roll_cmd = lat.accel_cmd_mps2, lat.bank_cmd_rad
    else:
        if in_loiter:
            radius = lo_r if mission == MISSION_PLAN and path else cfg.loiter_r_m
        elif mission == MISSION_PLAN:
            radius = path[seg_index].radius_m  # NaN on lines: no feedforward, no adaptation
        else:
            radius = _NAN
        turn_eff, ff = guidance.turn_efficiency_update(lat.xte_m, radius, math.hypot(vn, ve), l1, turn_eff, params,
                                                       dt_s)
        accel = lat.accel_cmd_mps2 + ff
        roll_cmd = guidance.bank_from_accel(accel, params)
    gamma_cmd, theta_cmd = guidance.longitudinal_guidance(-pd, cfg.target_height_m, alpha, params)
    speed = math.hypot(vn, ve) if gains.speed_on_groundspeed else nav.airspeed_mps
    v_cmd = cfg.cruise_vel_mps
    cmd, pid = autopilot.control(phi, theta, p, q, nav.beta_rad, speed, roll_cmd, theta_cmd, v_cmd,
                                 pid, gains, trim, dt_s, cfg.vel_kp, cfg.vel_ki, cfg.beta_gain,
                                 cfg.rudder_trim_rad)
    new_mem = FccMemory(mission, pid, seg_index, line, in_loiter, lo_n, lo_e, lo_r, plan_ref, path, turn_eff)
    out = FccOutput(mission, roll_cmd, theta_cmd, gamma_cmd, v_cmd, accel, lat.target_n_m,
                    lat.target_e_m, lat.xte_m, seg_index, in_loiter)
    return cmd, new_mem, out
