"""PID autopilot (thesis eqs 2.5-2.12): speed on throttle, pitch on elevator, bank on aileron,
sideslip on rudder, with anti-windup and output limits, commanding around the trim SurfaceCmd.

Angles [rad], rates [rad/s], speeds [m/s]; surface signs as gnc/state.py (aileron_rad > 0 rolls
right, elevator_rad > 0 noses down, rudder_rad > 0 yaws nose left). Pure: the integrators live in
PidState and are passed in and returned. Each channel is stated once, in the numba subset: gnc.fcc
flies it compiled (LAWS, gnc.jit), the functions here are the same laws uncompiled.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from skyscout.gnc.jit import compile_laws
from skyscout.gnc.state import AircraftState, SurfaceCmd


@dataclass(frozen=True, slots=True)
class AutopilotGains:
    """Gains and limits, units in the names. Errors are measured minus commanded (thesis).

    Speed (eq 2.6, thesis sign corrected, see speed_hold): speed_kp_norm_per_mps,
    speed_ki_norm_per_m (throttle per integrated m/s error), speed_on_groundspeed: the thesis
    holds the GPS ground speed (eq 2.5); False holds the airspeed.
    Pitch (eq 2.9): pitch_kp (rad elevator per rad), pitch_ki_1ps, pitch_kd_s (per rad/s of q).
    Bank (eq 2.11): bank_kp, bank_ki_1ps, bank_kd_s (per rad/s of p).
    Sideslip (eq 2.12): beta_kp (rad rudder per rad beta), with the coordinated-turn terms
    (sideslip_hold): yaw_kp_s (rad rudder per rad/s of yaw rate off the coordinated rate, the yaw
    damper), rudder_ff_m and beta_ff_m (the steady turn's rudder and sideslip, rad x m/s per
    rad/s of that rate). All three 0 fly eq 2.12 alone: a 20 deg bank then turns 15 % short of
    g tan(phi)/V at beta +2.2 deg on JSBSim (-16 % on the surrogate). The feed-forwards are the
    JSBSim linearisation's steady turn without side force at 10/13/16 m/s (V x rudder per yaw rate
    4.99-5.02 m, V x beta 0.49-0.52 m); yaw_kp_s 0.2 raises the closed loop's Dutch-roll damping
    ratio from 0.32-0.33 to 0.45-0.51 there and keeps the rudder loop's gain below 1 (no
    crossover: gyro noise stays off the rudder). Mission 1 then turns at 98.8 % of g tan(phi)/V
    on JSBSim, 97.7 % on the surrogate (benchmarks/autopilot_gains.py, benchmarks/wind_flights.py).
    The FCC flies the uplink's vel_kp, vel_ki and beta_gain as speed_kp_norm_per_mps,
    speed_ki_norm_per_m and beta_kp: gnc.missions.flown_gains is that one mapping.
    Longitudinal law: longitudinal "thesis" (eqs 2.1, 2.5-2.9: speed on throttle, height through
    the flight-path command on pitch) or "tecs" (tecs_step: total energy on throttle, its
    balance on pitch), the default: in moderate turbulence (5 m/s wind, mission 4, maps I and II
    x 8 directions, JSBSim, fcc sensors, seed 0) it holds the altitude within 5.6 m in 16 of 16
    flights, the thesis's loops with the same pitch gains within 14.8 m in 6 (README,
    "Autopilot: coordinated turns and the longitudinal law"). tecs_thr_ff_per_mps = g / (V
    X_throttle) of the JSBSim linearisation (X_throttle V = 59-65 m^2/s^3 at 10-16 m/s: 0.16
    throttle per m/s of energy rate). The airspeed rate is the accelerometer's (airspeed_rate),
    low-passed with tecs_vdot_tau_s: unfiltered, the identified model's direct throttle and
    elevator terms in V_dot close a loop of gain > 1 per 20 ms step. The feedback gains
    (tecs_h_gain_1ps, tecs_seb_kp, tecs_v_gain_1ps, tecs_thr_kp_per_mps, tecs_vdot_tau_s) and
    the pitch loop's pitch_kp 1.6 and pitch_kd_s 0.8 (the thesis's 0.8 and 0.06 leave its
    elevator loop 14-34 deg of phase margin) are the search of benchmarks/autopilot_gains.py
    --search: the loop sampled at 50 Hz with the accelerometer one step old, on the JSBSim
    linearisation at 10, 13 and 16 m/s and the identified model; of the sets with both laws
    stable and every elevator and throttle loop at >= 45 deg phase and >= 6 dB gain margin
    (MIL-F-9490D), the largest height gain, then the least pitch damping and gain. Elevator loop
    54-101 deg at 3.2-17.2 rad/s on JSBSim, 62 deg at 41.6 rad/s on the identified model;
    throttle loop 89-111 deg, >= 8.8 dB. The model has no actuator or sensor lag beyond the 20
    ms sample (JSBSim's servo is a rate limit).
    Limits: surfaces +-*_limit_rad about zero, throttle [0, 1]; |integral| of each error is held
    within *_int_limit (units of error x s), and an integral is frozen while its output saturates
    in the direction the error would push it (conditional integration). The bank integral also
    stops while |bank error| >= bank_int_band_rad: integrating a whole roll-in overshoots.

    The defaults were tuned on the linear plant and checked unchanged on JSBSim (L = 30 m, beta
    gain 1.0, 13 m/s). bank_kp 1.0 (was 0.45): the bank loop's lag is what leaves the L1 loop
    underdamped in a tailwind and lets roll turbulence through; on JSBSim with fcc sensors, 5 m/s
    wind from 8 directions, mission 4 on maps I and II, seed 0, bank limit 40 deg, the worst XTE
    max is 9.7 / 7.4 / 6.7 m in light turbulence and 16.6 / 10.0 / 9.0 m in moderate for bank_kp
    0.45 / 0.7 / 1.0 (benchmarks/wind_flights.py); a 35 deg bank step overshoots 0.01 deg and is within 0.5 deg 5 s
    after it on both plants."""

    speed_kp_norm_per_mps: float = 0.08
    speed_ki_norm_per_m: float = 0.03
    speed_on_groundspeed: bool = False
    pitch_kp: float = 1.6
    pitch_ki_1ps: float = 0.6
    pitch_kd_s: float = 0.8
    bank_kp: float = 1.0
    bank_ki_1ps: float = 0.25
    bank_kd_s: float = 0.02
    beta_kp: float = 1.0
    yaw_kp_s: float = 0.2
    rudder_ff_m: float = 5.0
    beta_ff_m: float = 0.51
    elevator_ff_m: float = 6.2
    longitudinal: str = "tecs"
    tecs_h_gain_1ps: float = 1.5
    tecs_v_gain_1ps: float = 0.25
    tecs_vdot_limit_mps2: float = 1.5
    tecs_thr_ff_per_mps: float = 0.16
    tecs_thr_kp_per_mps: float = 0.1
    tecs_thr_ki_per_m: float = 0.1
    tecs_int_limit_m: float = 10.0
    tecs_seb_kp: float = 0.5
    tecs_vdot_tau_s: float = 0.05
    aileron_limit_rad: float = math.radians(20.0)
    elevator_limit_rad: float = math.radians(20.0)
    rudder_limit_rad: float = math.radians(20.0)
    speed_int_limit_m: float = 20.0
    pitch_int_limit_rad_s: float = 0.5
    bank_int_limit_rad_s: float = 0.5
    bank_int_band_rad: float = math.radians(5.0)


@dataclass(frozen=True, slots=True)
class PidState:
    """Integrals of the errors (measured - commanded): speed [m], pitch [rad s], bank [rad s]."""

    speed_int_m: float = 0.0
    pitch_int_rad_s: float = 0.0
    bank_int_rad_s: float = 0.0

    @staticmethod
    def zero() -> PidState:
        return _ZERO


_ZERO = PidState()


@dataclass(frozen=True, slots=True)
class AttitudeCmd:
    """What the guidance asks of the autopilot: bank [rad], pitch [rad], speed [m/s]."""

    roll_cmd_rad: float
    pitch_cmd_rad: float
    speed_cmd_mps: float


def _clamp(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else (hi if x > hi else x)


def _pi_channel(err: float, integ: float, kp: float, ki: float, extra: float, sign: float, trim: float,
                lo: float, hi: float, int_limit: float, dt_s: float, band: float) -> tuple[float, float]:
    """One PI(D) channel u = trim + sign (kp e + ki I + extra), clamped to [lo, hi], with the
    integral I frozen while u saturates in the direction that integrating e would push it, and
    while |e| >= band (a large step is the proportional path's job; integrating it overshoots;
    band = inf for a channel that always integrates, and a non-finite e never does)."""
    cand = _clamp(integ + err * dt_s, -int_limit, int_limit) if -band < err < band else integ
    u = trim + sign * (kp * err + ki * cand + extra)
    if u > hi or u < lo:
        # integrating would deepen the saturation when the step in I moves u the same way
        push = sign * ki * (cand - integ)
        if (u > hi and push > 0.0) or (u < lo and push < 0.0):
            cand = integ
            u = trim + sign * (kp * err + ki * cand + extra)
        u = _clamp(u, lo, hi)
    return u, cand


def speed_hold(speed_mps: float, speed_cmd_mps: float, integ_m: float, kp: float, ki: float,
               trim_throttle_norm: float, int_limit_m: float, dt_s: float) -> tuple[float, float]:
    """Throttle [0, 1] and the new integral [m] (thesis eqs 2.5-2.6).

    Eq 2.6 writes delta_t = +kP e_v + kI int(e_v) with e_v = v - v_cmd and kP, kI > 0, which
    opens the throttle when too fast; the physical law is delta_t = trim - (kP e_v + kI int e_v)."""
    e = speed_mps - speed_cmd_mps
    return _pi_channel(e, integ_m, kp, ki, 0.0, -1.0, trim_throttle_norm, 0.0, 1.0, int_limit_m, dt_s, math.inf)


def pitch_hold(theta_rad: float, theta_cmd_rad: float, q_radps: float, q_ref_radps: float, airspeed_mps: float,
               integ: float, gains: AutopilotGains, trim_elevator_rad: float, dt_s: float) -> tuple[float, float]:
    """Elevator [rad] and new integral (thesis eqs 2.8-2.9): de = kP e + kI int e + kD (q - q_ref),
    e = theta - theta_cmd; elevator > 0 noses down, so a pitch above the command pushes down.
    q_ref: the pitch rate the turn itself needs (coordinated_pitch_rate; 0 wings level), which the
    thesis's damper on q alone opposes (1.4 deg of nose-down elevator at 40 deg of bank).
    gains: AutopilotGains, or any record with its field names (gnc.fcc's compiled constants)."""
    e = theta_rad - theta_cmd_rad
    lim = gains.elevator_limit_rad
    v = YAW_REF_MIN_AIRSPEED_MPS if airspeed_mps < YAW_REF_MIN_AIRSPEED_MPS else airspeed_mps
    extra = gains.pitch_kd_s * (q_radps - q_ref_radps) - gains.elevator_ff_m * q_ref_radps / v
    return _pi_channel(e, integ, gains.pitch_kp, gains.pitch_ki_1ps, extra, 1.0,
                       trim_elevator_rad, -lim, lim, gains.pitch_int_limit_rad_s, dt_s, math.inf)


def bank_hold(phi_rad: float, phi_cmd_rad: float, p_radps: float, integ: float, gains: AutopilotGains,
              trim_aileron_rad: float, dt_s: float) -> tuple[float, float]:
    """Aileron [rad] and new integral (thesis eqs 2.10-2.11). The thesis aileron rolls left when
    positive (L_da < 0); the project's rolls right, so aileron_rad = -(kP e + kI int e + kD p)."""
    e = phi_rad - phi_cmd_rad
    lim = gains.aileron_limit_rad
    return _pi_channel(e, integ, gains.bank_kp, gains.bank_ki_1ps, gains.bank_kd_s * p_radps, -1.0,
                       trim_aileron_rad, -lim, lim, gains.bank_int_limit_rad_s, dt_s, gains.bank_int_band_rad)


LONGITUDINAL_LAWS = ("thesis", "tecs")  # AutopilotGains.longitudinal
G_MPS2 = 9.80665  # standard gravity, for the coordinated yaw rate
YAW_REF_MIN_AIRSPEED_MPS = 5.0  # floor of the airspeed in the coordinated rate (below any flyable speed)


def energy_rates(hdot_mps: float, v_mps: float, vdot_mps2: float, g_mps2: float) -> tuple[float, float]:
    """(total, balance) specific energy rates over g [m/s]: hdot + V Vdot / g, hdot - V Vdot / g."""
    k = v_mps * vdot_mps2 / g_mps2
    return hdot_mps + k, hdot_mps - k


def tecs_step(h_m: float, h_cmd_m: float, hdot_mps: float, v_mps: float, v_cmd_mps: float, vdot_mps2: float,
              alpha_rad: float, integ_m: float, gains: AutopilotGains, trim_throttle_norm: float,
              gamma_limit_rad: float, descent_limit_rad: float, g_mps2: float,
              dt_s: float) -> tuple[float, float, float, float]:
    """Total-energy control: (throttle [0, 1], new integral [m], gamma_cmd, theta_cmd [rad]).

    After Lambregts's total energy control system as ArduPilot's AP_TECS and PX4's TECS fly it
    (our own statement of it): height and speed errors become rate demands, hdot_dem = k_h (h_cmd
    - h) within the flight-path limits (-descent_limit V, +gamma_limit V) and Vdot_dem = k_V (V_cmd - V) within
    +-tecs_vdot_limit; the throttle flies the specific total energy rate (energy_rates), fed
    forward by tecs_thr_ff (throttle per m/s of it: g / (V X_throttle) of the linearisation) plus
    PI on its error with the conditional anti-windup of _pi_channel; the pitch flies the energy
    balance rate, its demand fed forward and its error damped by tecs_seb_kp, as a flight-path
    command (balance rate / V, within the same limits) over the vane's alpha (theta_cmd = alpha +
    gamma_cmd, as longitudinal_guidance). Where the throttle saturates the pitch still shares the
    energy between height and speed. h [m] up, hdot [m/s], V [m/s] airspeed, Vdot [m/s^2]."""
    v = YAW_REF_MIN_AIRSPEED_MPS if v_mps < YAW_REF_MIN_AIRSPEED_MPS else v_mps
    hdot_dem = _clamp(gains.tecs_h_gain_1ps * (h_cmd_m - h_m), -descent_limit_rad * v, gamma_limit_rad * v)
    lim = gains.tecs_vdot_limit_mps2
    vdot_dem = _clamp(gains.tecs_v_gain_1ps * (v_cmd_mps - v_mps), -lim, lim)
    ste_dem, seb_dem = energy_rates(hdot_dem, v, vdot_dem, g_mps2)
    ste, seb = energy_rates(hdot_mps, v, vdot_mps2, g_mps2)
    thr, integ = _pi_channel(ste_dem - ste, integ_m, gains.tecs_thr_kp_per_mps, gains.tecs_thr_ki_per_m,
                             gains.tecs_thr_ff_per_mps * ste_dem, 1.0, trim_throttle_norm, 0.0, 1.0,
                             gains.tecs_int_limit_m, dt_s, math.inf)
    gamma_cmd = _clamp((seb_dem + gains.tecs_seb_kp * (seb_dem - seb)) / v, -descent_limit_rad, gamma_limit_rad)
    return thr, integ, gamma_cmd, alpha_rad + gamma_cmd


def low_pass(y_prev: float, x: float, tau_s: float, dt_s: float) -> float:
    """One step of the first-order low-pass y' = (x - y) / tau, backward Euler (stable for every
    tau >= 0; tau 0 passes x through): y = y_prev + (x - y_prev) dt / (tau + dt)."""
    return y_prev + (x - y_prev) * (dt_s / (tau_s + dt_s))


def airspeed_rate(ax_mps2: float, az_mps2: float, alpha_rad: float, theta_rad: float, phi_rad: float,
                  g_mps2: float) -> float:
    """dV/dt [m/s^2] from the accelerometer: the specific force (body x and z [m/s^2]) and gravity,
    both along the air velocity (body x and z at alpha, sideslip neglected). Gravity's component
    is -g sin(gamma_a), gamma_a the air-relative flight path from the attitude and the vane:
    sin(gamma_a) = sin(theta) cos(alpha) - cos(theta) cos(phi) sin(alpha). Not from the inertial
    climb rate (g hdot / V): that reads a vertical gust as an acceleration (holding height in a
    3.6 m/s downdraft at 13 m/s, +2.7 m/s^2 of airspeed rate that is not there), and the
    total-energy law then cut the throttle in downdrafts and opened it in updrafts."""
    ca, sa = math.cos(alpha_rad), math.sin(alpha_rad)
    sin_gamma_a = math.sin(theta_rad) * ca - math.cos(theta_rad) * math.cos(phi_rad) * sa
    return ax_mps2 * ca + az_mps2 * sa - g_mps2 * sin_gamma_a


def coordinated_yaw_rate(phi_rad: float, airspeed_mps: float, g_mps2: float) -> float:
    """Body yaw rate r [rad/s] of a level turn at bank phi without side force: the turn rate
    g tan(phi) / V seen about the body z axis (x cos phi), g sin(phi) / V."""
    v = YAW_REF_MIN_AIRSPEED_MPS if airspeed_mps < YAW_REF_MIN_AIRSPEED_MPS else airspeed_mps
    return g_mps2 * math.sin(phi_rad) / v


def coordinated_pitch_rate(phi_rad: float, airspeed_mps: float, g_mps2: float) -> float:
    """Body pitch rate q [rad/s] of a level coordinated turn at bank phi: the turn rate
    g tan(phi) / V about the body y axis (x sin phi); |cos phi| floored at cos 80 deg."""
    c = math.cos(phi_rad)
    c = COS_80 if c < COS_80 else c
    return coordinated_yaw_rate(phi_rad, airspeed_mps, g_mps2) * math.sin(phi_rad) / c


COS_80 = math.cos(math.radians(80.0))


def sideslip_hold(beta_rad: float, r_radps: float, r_ref_radps: float, airspeed_mps: float, beta_kp: float,
                  yaw_kp_s: float, rudder_ff_m: float, beta_ff_m: float, rudder_trim_rad: float,
                  trim_rudder_rad: float, limit_rad: float) -> float:
    """Rudder [rad] for a coordinated turn: thesis eq 2.12 (dr = -k beta + rudder trim) plus a yaw
    damper on the yaw rate off the coordinated one, r - r_ref (coordinated_yaw_rate), and the
    rudder a steady coordinated turn needs, -rudder_ff_m r_ref / V, about the sideslip it flies
    at, beta_ref = -beta_ff_m r_ref / V: the steady turn without side force is not beta = 0 when
    the rudder itself makes side force (Y_beta beta + Y_dr dr = 0, with the roll and yaw moments
    balanced by aileron and rudder; both scale as 1/V, the gains are derived from the JSBSim
    linearisation by benchmarks/autopilot_gains.py). beta > 0 (air from the right) and a yaw rate
    short of the turn's need nose right, i.e. rudder < 0 in the project sign."""
    v = YAW_REF_MIN_AIRSPEED_MPS if airspeed_mps < YAW_REF_MIN_AIRSPEED_MPS else airspeed_mps
    beta_ref = -beta_ff_m * r_ref_radps / v
    dr = -beta_kp * (beta_rad - beta_ref) + yaw_kp_s * (r_radps - r_ref_radps) - rudder_ff_m * r_ref_radps / v
    return _clamp(trim_rudder_rad + rudder_trim_rad + dr, -limit_rad, limit_rad)


def control(phi: float, theta: float, p: float, q: float, beta: float, speed_mps: float,
            roll_cmd_rad: float, pitch_cmd_rad: float, speed_cmd_mps: float, pid: PidState,
            gains: AutopilotGains, trim: SurfaceCmd, dt_s: float,
            rudder_trim_rad: float = 0.0, r: float = 0.0, airspeed_mps: float | None = None,
            g_mps2: float = G_MPS2) -> tuple[SurfaceCmd, PidState]:
    """All four channels (speed_hold, pitch_hold, bank_hold, sideslip_hold) from plain floats;
    angles [rad], rates [rad/s], speeds [m/s] (airspeed_mps for the coordinated yaw rate: None =
    speed_mps). The FCC flies the uplink's speed and sideslip gains by handing in the gains they
    map onto (gnc.missions.flown_gains)."""
    thr, si = speed_hold(speed_mps, speed_cmd_mps, pid.speed_int_m, gains.speed_kp_norm_per_mps,
                         gains.speed_ki_norm_per_m, trim.throttle_norm, gains.speed_int_limit_m, dt_s)
    va = speed_mps if airspeed_mps is None else airspeed_mps
    elev, pi_ = pitch_hold(theta, pitch_cmd_rad, q, coordinated_pitch_rate(phi, va, g_mps2), va, pid.pitch_int_rad_s,
                           gains, trim.elevator_rad, dt_s)
    ail, bi = bank_hold(phi, roll_cmd_rad, p, pid.bank_int_rad_s, gains, trim.aileron_rad, dt_s)
    rud = sideslip_hold(beta, r, coordinated_yaw_rate(phi, va, g_mps2), va, gains.beta_kp, gains.yaw_kp_s,
                        gains.rudder_ff_m, gains.beta_ff_m, rudder_trim_rad, trim.rudder_rad, gains.rudder_limit_rad)
    return SurfaceCmd(ail, elev, rud, thr), PidState(si, pi_, bi)


def step(state: AircraftState, cmd: AttitudeCmd, pid: PidState, gains: AutopilotGains, trim: SurfaceCmd,
         dt_s: float, rudder_trim_rad: float = 0.0) -> tuple[SurfaceCmd, PidState]:
    """Autopilot step from an AircraftState (measured or true) with the gains' own speed and
    sideslip gains. Returns the surface commands and the new integrators."""
    phi, theta, _ = state.euler_rad.tolist()
    p, q, r = state.omega_frd_radps.tolist()
    speed = state.groundspeed_mps if gains.speed_on_groundspeed else state.airspeed_mps
    return control(phi, theta, p, q, state.beta_rad, speed, cmd.roll_cmd_rad, cmd.pitch_cmd_rad,
                   cmd.speed_cmd_mps, pid, gains, trim, dt_s, rudder_trim_rad, r, state.airspeed_mps)


# compiled in one namespace (gnc.jit): gnc.fcc's step calls these
LAWS = compile_laws(globals(), ("_clamp", "_pi_channel", "speed_hold", "pitch_hold", "bank_hold",
                                  "coordinated_yaw_rate", "coordinated_pitch_rate", "sideslip_hold", "energy_rates",
                                  "tecs_step", "low_pass", "airspeed_rate"))
