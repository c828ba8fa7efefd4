"""Trim of the JSBSim Skyscout: a project-side least-squares trim, and JSBSim's own FGTrim.

Body FRD, SI units and radians. The least-squares trim sets the JSBSim initial condition
(attitude, body velocity and rates, commands), calls run_ic(), brings the propeller to its rpm
equilibrium at that condition (settle_propeller) and drives the six body accelerations and the
climb rate to zero; it handles level steady turns too. The model has no alpha-dot terms, so
run_ic() gives exact accelerations (no previous-frame alpha-dot), and with the rpm settled they
are those of the quasi-steady propeller (the rpm is a fast state: sim/plants/jsbsim/linearize).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import jsbsim
import numpy as np
from scipy.optimize import least_squares

from skyscout.gnc.state import SurfaceCmd
from skyscout.sim.plants.jsbsim.properties import FT_M, FTLBFPS_W, HP_W, PROPS

G0_MPS2 = 9.80665  # standard gravity, for the turn-rate guess only (the residuals use JSBSim's)


class TrimError(RuntimeError):
    """No trim inside the control limits at the requested condition."""


@dataclass(frozen=True, slots=True)
class TrimTarget:
    """What to trim for: true airspeed [m/s], heading [rad, clockwise from north], bank [rad]
    (steady level turn when nonzero, positive = right), flight-path angle [rad]."""

    airspeed_mps: float
    heading_rad: float = 0.0
    roll_rad: float = 0.0
    gamma_rad: float = 0.0


@dataclass(frozen=True, slots=True)
class BodyState:
    """The trimmable rigid-body state: airspeed [m/s], alpha, beta, Euler angles [rad], body
    rates [rad/s] (relative to the earth)."""

    airspeed_mps: float
    alpha_rad: float
    beta_rad: float
    roll_rad: float
    pitch_rad: float
    heading_rad: float
    p_radps: float = 0.0
    q_radps: float = 0.0
    r_radps: float = 0.0


@dataclass(frozen=True, slots=True)
class Controls:
    """Actuator commands in JSBSim's normalised units (sign = project sign, gnc/state.py)."""

    throttle_norm: float
    elevator_norm: float
    aileron_norm: float = 0.0
    rudder_norm: float = 0.0


@dataclass(frozen=True, slots=True)
class TrimPoint:
    """A trimmed flight condition and how well it is trimmed."""

    state: BodyState
    controls: Controls
    cmd: SurfaceCmd  # the same controls in the project's units (radians)
    residual: np.ndarray  # (7,) udot, vdot, wdot [m/s^2], pdot, qdot, rdot [rad/s^2], climb err [m/s]


def set_ic(fdm: jsbsim.FGFDMExec, s: BodyState, c: Controls) -> None:
    """Write a body state and controls as JSBSim's initial condition (position is left alone)
    and run_ic(); the accelerations/* properties then hold the state derivatives."""
    ca, sa, cb, sb = math.cos(s.alpha_rad), math.sin(s.alpha_rad), math.cos(s.beta_rad), math.sin(s.beta_rad)
    v_fps = s.airspeed_mps / FT_M
    fdm[PROPS["ic_phi_rad"]] = s.roll_rad
    fdm[PROPS["ic_theta_rad"]] = s.pitch_rad
    fdm[PROPS["ic_psi_rad"]] = s.heading_rad
    fdm[PROPS["ic_u_fps"]] = v_fps * ca * cb
    fdm[PROPS["ic_v_fps"]] = v_fps * sb
    fdm[PROPS["ic_w_fps"]] = v_fps * sa * cb
    fdm[PROPS["ic_p_radps"]] = s.p_radps
    fdm[PROPS["ic_q_radps"]] = s.q_radps
    fdm[PROPS["ic_r_radps"]] = s.r_radps
    fdm[PROPS["throttle_cmd_norm"]] = c.throttle_norm
    fdm[PROPS["elevator_cmd_norm"]] = c.elevator_norm
    fdm[PROPS["aileron_cmd_norm"]] = c.aileron_norm
    fdm[PROPS["rudder_cmd_norm"]] = c.rudder_norm
    fdm[PROPS["pitch_trim_norm"]] = 0.0
    fdm[PROPS["roll_trim_norm"]] = 0.0
    fdm[PROPS["yaw_trim_norm"]] = 0.0
    fdm.run_ic()
    settle_propeller(fdm)


_SETTLE_REL = 1e-6  # power balance left after the steady state, relative to the engine power (~1e-7 seen)


def _power_mismatch(fdm: jsbsim.FGFDMExec) -> float:
    """|engine shaft power - propeller absorbed power| / engine power (0 with no power)."""
    pe = fdm[PROPS["engine_power_hp"]] * HP_W
    pp = fdm[PROPS["prop_power_ftlbfps"]] * FTLBFPS_W
    return abs(pe - pp) / pe if pe > 0.0 else 0.0


def settle_propeller(fdm: jsbsim.FGFDMExec) -> None:
    """Bring the propeller rpm to its equilibrium at the initial condition just run, then run_ic()
    again so that the accelerations/* properties hold the forces at that rpm.

    JSBSim keeps the rpm across run_ic() (it integrates it only with a time step). Its
    FGPropulsion::GetSteadyState steps the rpm with dt = 0.5 s, which converges from near the
    equilibrium (aircraft/skyscout/Engines/apc_10x7e.xml, ixx) but overshoots from rest: a propeller
    at rest (or left slow by a trial at throttle 0) is first spun up by run() steps of the plant's
    own dt, as a plain JSBSim script does before FGTrim. The aircraft's state after those steps is
    discarded by the final run_ic()."""
    if fdm[PROPS["engine_power_hp"]] <= 0.0:
        return
    prop = fdm.get_propulsion()
    for attempt in range(4):
        if attempt or fdm[PROPS["prop_rpm"]] < 1000.0:
            dt, t_s = fdm.get_delta_t(), fdm.get_sim_time()
            fdm.set_dt(dt / 2**attempt)
            for _ in range(2**attempt):
                fdm.run()
            fdm.set_dt(dt)
            fdm.set_sim_time(t_s)
            fdm.run_ic()  # back at the initial condition (the steady state reads the air it last saw)
        for _ in range(30):  # each call stops once the thrust changes < 1e-4 lbf a step for 120 steps
            prop.get_steady_state()
            if _power_mismatch(fdm) < _SETTLE_REL:
                break
        fdm.run_ic()
        if _power_mismatch(fdm) < _SETTLE_REL:
            return
    raise TrimError(f"propeller rpm did not settle (power mismatch {_power_mismatch(fdm):.1e})")


def body_accels(fdm: jsbsim.FGFDMExec) -> np.ndarray:
    """udot, vdot, wdot [m/s^2] and pdot, qdot, rdot [rad/s^2] after run_ic() or run()."""
    return np.array([fdm[PROPS["udot_fps2"]] * FT_M, fdm[PROPS["vdot_fps2"]] * FT_M,
                     fdm[PROPS["wdot_fps2"]] * FT_M, fdm[PROPS["pdot_radps2"]],
                     fdm[PROPS["qdot_radps2"]], fdm[PROPS["rdot_radps2"]]])


def climb_rate_mps(s: BodyState) -> float:
    """Rate of climb [m/s] of the air-relative velocity in calm air (positive up)."""
    ca, sa, cb, sb = math.cos(s.alpha_rad), math.sin(s.alpha_rad), math.cos(s.beta_rad), math.sin(s.beta_rad)
    u, v, w = ca * cb, sb, sa * cb
    sph, cph, sth, cth = math.sin(s.roll_rad), math.cos(s.roll_rad), math.sin(s.pitch_rad), math.cos(s.pitch_rad)
    return s.airspeed_mps * (u * sth - (v * sph + w * cph) * cth)


def turn_rates(target: TrimTarget, pitch_rad: float) -> tuple[float, float, float]:
    """Body rates [rad/s] of a coordinated level turn at the target bank (zero when wings level)."""
    psidot = G0_MPS2 * math.tan(target.roll_rad) / target.airspeed_mps
    sph, cph = math.sin(target.roll_rad), math.cos(target.roll_rad)
    return -psidot * math.sin(pitch_rad), psidot * sph * math.cos(pitch_rad), psidot * cph * math.cos(pitch_rad)


def _unpack(x: np.ndarray, target: TrimTarget) -> tuple[BodyState, Controls]:
    alpha, beta, theta, thr, de, da, dr = (float(v) for v in x)
    p, q, r = turn_rates(target, theta)
    s = BodyState(target.airspeed_mps, alpha, beta, target.roll_rad, theta, target.heading_rad, p, q, r)
    return s, Controls(thr, de, da, dr)


def _trim_starts(target: TrimTarget) -> tuple[np.ndarray, ...]:
    """Starting points of the least-squares trim [alpha, beta, pitch, throttle, elevator, aileron,
    rudder] (rad, normalised commands): the cruise guess, then, if the solver ends short of a trim
    from there (it can, from a propeller rpm left by an earlier trim of the same FDM), a guess for
    the speed: alpha grows as 1/V^2 from 0.05 rad at 13 m/s (capped at 0.2) and the elevator
    trails it at -3 per rad (the fitted Skyscout's trims: -8 deg at 3.2 deg alpha, -20 deg at 9 deg)."""
    g = target.gamma_rad
    a = min(0.2, 0.05 * (13.0 / max(target.airspeed_mps, 1.0)) ** 2)
    return (np.array([0.05, 0.0, 0.05 + g, 0.3, 0.0, 0.0, 0.0]),
            np.array([a, 0.0, a + g, 0.3, -3.0 * a, 0.0, 0.0]))


def trim_fdm(fdm: jsbsim.FGFDMExec, target: TrimTarget, tol: float = 1e-7) -> TrimPoint:
    """Least-squares trim at the FDM's current initial-condition position.

    Unknowns: alpha, beta, pitch, throttle, elevator, aileron, rudder. Residuals: the six body
    accelerations and the climb-rate error. tol [m/s^2, rad/s^2, m/s]: largest accepted residual.
    Leaves the FDM initialised at the trim. Raises TrimError outside the control limits."""

    def resid(x: np.ndarray) -> np.ndarray:
        s, c = _unpack(x, target)
        set_ic(fdm, s, c)
        climb_err = climb_rate_mps(s) - target.airspeed_mps * math.sin(target.gamma_rad)
        return np.append(body_accels(fdm), climb_err)

    for x0 in _trim_starts(target):
        sol = least_squares(resid, x0, method="lm", xtol=1e-14, ftol=1e-14, gtol=1e-14, max_nfev=400)
        r = resid(sol.x)
        if np.all(np.abs(r) < tol):
            break
    s, c = _unpack(sol.x, target)
    if not np.all(np.abs(r) < tol):
        raise TrimError(f"trim at {target} did not converge: residual {r}")
    if not (0.0 <= c.throttle_norm <= 1.0) or max(abs(c.elevator_norm), abs(c.aileron_norm), abs(c.rudder_norm)) > 1.0:
        raise TrimError(f"trim at {target} needs controls beyond their limits: {c}")
    k = fdm[PROPS["max_deflection_rad"]]
    cmd = SurfaceCmd(aileron_rad=c.aileron_norm * k, elevator_rad=c.elevator_norm * k,
                     rudder_rad=c.rudder_norm * k, throttle_norm=c.throttle_norm)
    return TrimPoint(s, c, cmd, r)


def stall_speed_1g(fdm: jsbsim.FGFDMExec, probe_mps: float = 13.0) -> tuple[float, float]:
    """1 g stall speed [m/s] and the trimmed CLmax at the FDM's initial-condition position: the
    largest lift coefficient JSBSim's aerodynamics give over the angle of attack (0.1 deg steps to
    3 deg past the stall angle) with the elevator that zeroes the aerodynamic pitching moment, power
    off; V_s = sqrt(2 m g / (rho S CLmax)). Leaves the FDM initialised at the last probe."""
    pre = PROPS["aero_coeff_prefix"]
    cm0, cma, cmde = fdm[pre + "Cm0"], fdm[pre + "Cma"], fdm[pre + "Cmde"]
    k = fdm[PROPS["max_deflection_rad"]]
    clmax, qbar_s = 0.0, 1.0
    for a in np.radians(np.arange(0.0, math.degrees(fdm[pre + "alpha_stall_rad"]) + 3.0, 0.1)):
        a = float(a)
        set_ic(fdm, BodyState(probe_mps, a, 0.0, 0.0, a, 0.0), Controls(0.0, -(cm0 + cma * a) / cmde / k))
        qbar_s = fdm[PROPS["qbar_psf"]] * fdm[PROPS["wing_area_ft2"]]  # lbf
        clmax = max(clmax, fdm[PROPS["lift_lbf"]] / qbar_s)
    weight_lbf = fdm[PROPS["mass_slug"]] * fdm[PROPS["gravity_fps2"]]
    return probe_mps * math.sqrt(weight_lbf / (qbar_s * clmax)), clmax


def jsbsim_trim(fdm: jsbsim.FGFDMExec, airspeed_mps: float, mode: int = 1) -> np.ndarray:
    """JSBSim's own trim, as any plain-JSBSim script would run it; returns the body accelerations.

    Sets ic/vt-fps, runs the IC, starts the engine, then simulation/do_simple_trim = mode
    (0 longitudinal, 1 full, 5 turn). Raises jsbsim.TrimFailureError when FGTrim fails."""
    fdm[PROPS["ic_vt_fps"]] = airspeed_mps / FT_M
    fdm.run_ic()
    fdm[PROPS["set_running"]] = -1
    fdm[PROPS["throttle_cmd_norm"]] = 0.3
    fdm.run()
    fdm[PROPS["do_simple_trim"]] = mode
    return body_accels(fdm)
