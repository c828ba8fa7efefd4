"""Linearisation of the JSBSim Skyscout about a trim, in SI and the identified state order.

States: longitudinal [V m/s, alpha rad, theta rad, q rad/s], lateral [beta rad, phi rad,
p rad/s, r rad/s] (aircraft/skyscout/identified.yaml). Inputs in project units and signs
(throttle_norm, elevator_rad | aileron_rad, rudder_rad), or in the thesis's (throttle gf,
thesis aileron sign) through to_thesis_inputs(). Finite differences of run_ic() accelerations
(exact for this model, which has no alpha-dot terms), with the propeller rpm at its equilibrium at
every evaluated state (sim.plants.jsbsim.trim.settle_propeller): the quasi-steady-rpm model.

JSBSim's FGLinearization is not used: with the propeller's rpm state (FGPropeller) it did not
return within 120 s on this model (JSBSim 1.3.3), where it took ~10 ms with the former direct
thruster; the cause was not pinned down.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import jsbsim
import numpy as np

from skyscout.sim.plants.jsbsim.properties import PROPS
from skyscout.sim.plants.jsbsim.trim import BodyState, Controls, TrimPoint, body_accels, set_ic

LONG_STATES = ("V", "alpha", "theta", "q")
LAT_STATES = ("beta", "phi", "p", "r")
LONG_UNITS = ("m/s", "rad", "rad", "rad/s")
LAT_UNITS = ("rad", "rad", "rad/s", "rad/s")


@dataclass(frozen=True)
class LinearModel:
    """Decoupled longitudinal and lateral state-space models about one trim."""

    A_long: np.ndarray  # (4, 4) in LONG_STATES order
    B_long: np.ndarray  # (4, 2) columns: throttle, elevator
    A_lat: np.ndarray  # (4, 4) in LAT_STATES order
    B_lat: np.ndarray  # (4, 2) columns: aileron, rudder
    long_inputs: tuple[str, str] = ("throttle_norm", "elevator_rad")
    lat_inputs: tuple[str, str] = ("aileron_rad", "rudder_rad")


def to_thesis_inputs(lm: LinearModel, throttle_gf_per_norm: float, sign: dict[str, float]) -> LinearModel:
    """The same model with the thesis's inputs: throttle in gf, surfaces in the thesis signs.

    sign: identified.yaml input_sign_to_project (thesis input = sign * project input)."""
    bl = lm.B_long.copy()
    bl[:, 0] = bl[:, 0] / throttle_gf_per_norm * sign["throttle"]
    bl[:, 1] = bl[:, 1] * sign["elevator"]
    bt = lm.B_lat.copy()
    bt[:, 0] = bt[:, 0] * sign["aileron"]
    bt[:, 1] = bt[:, 1] * sign["rudder"]
    return replace(lm, B_long=bl, B_lat=bt, long_inputs=("throttle_gf", "elevator_rad_thesis"),
                   lat_inputs=("aileron_rad_thesis", "rudder_rad_thesis"))


# full state used for the differences: V, alpha, beta, phi, theta, p, q, r
_LONG_IDX = (0, 1, 4, 6)
_LAT_IDX = (2, 3, 5, 7)


def state_derivative(fdm: jsbsim.FGFDMExec, x: np.ndarray, u: np.ndarray, heading_rad: float) -> np.ndarray:
    """d/dt of x = [V, alpha, beta, phi, theta, p, q, r] at controls u = [throttle_norm,
    elevator_norm, aileron_norm, rudder_norm], from JSBSim's accelerations after run_ic()."""
    V, al, be, ph, th, p, q, r = (float(v) for v in x)
    set_ic(fdm, BodyState(V, al, be, ph, th, heading_rad, p, q, r), Controls(*(float(v) for v in u)))
    ud, vd, wd, pd, qd, rd = body_accels(fdm)
    ca, sa, cb, sb = math.cos(al), math.sin(al), math.cos(be), math.sin(be)
    uu, vv, ww = V * ca * cb, V * sb, V * sa * cb
    Vd = (uu * ud + vv * vd + ww * wd) / V
    ald = (uu * wd - ww * ud) / (uu * uu + ww * ww)
    bed = (vd * V - vv * Vd) / (V * math.sqrt(V * V - vv * vv))
    phd = p + math.tan(th) * (q * math.sin(ph) + r * math.cos(ph))
    thd = q * math.cos(ph) - r * math.sin(ph)
    return np.array([Vd, ald, bed, phd, thd, pd, qd, rd])


def full_jacobians(f, x0: np.ndarray, u0: np.ndarray, dx: np.ndarray, du: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Central-difference Jacobians of f(x, u) (8 states, 4 inputs)."""
    A = np.zeros((8, 8))
    B = np.zeros((8, 4))
    for i in range(8):
        e = np.zeros(8)
        e[i] = dx[i]
        A[:, i] = (f(x0 + e, u0) - f(x0 - e, u0)) / (2 * dx[i])
    for j in range(4):
        e = np.zeros(4)
        e[j] = du[j]
        B[:, j] = (f(x0, u0 + e) - f(x0, u0 - e)) / (2 * du[j])
    return A, B


# 1e-4 in every state and control: O(h^2) truncation < 1e-8 relative for these smooth
# aerodynamics, rounding ~1e-12 / 1e-4 = 1e-8
_DX = np.array([1e-3, 1e-4, 1e-4, 1e-4, 1e-4, 1e-4, 1e-4, 1e-4])
_DU = np.array([1e-4, 1e-4, 1e-4, 1e-4])


def split(A: np.ndarray, B: np.ndarray, defl_rad: float) -> LinearModel:
    """Decoupled blocks of full Jacobians, inputs converted from norm to radians (throttle stays norm)."""
    Bn = B.copy()
    Bn[:, 1:] /= defl_rad
    il, it = np.array(_LONG_IDX), np.array(_LAT_IDX)
    return LinearModel(A_long=A[np.ix_(il, il)], B_long=Bn[np.ix_(il, [0, 1])],
                       A_lat=A[np.ix_(it, it)], B_lat=Bn[np.ix_(it, [2, 3])])


def linearize(fdm: jsbsim.FGFDMExec, tp: TrimPoint) -> LinearModel:
    """Finite-difference linearisation of the FDM about the trim tp (project inputs, SI).

    Leaves the FDM initialised back at the trim, with its time step untouched."""
    s, c = tp.state, tp.controls
    x0 = np.array([s.airspeed_mps, s.alpha_rad, s.beta_rad, s.roll_rad, s.pitch_rad, s.p_radps, s.q_radps, s.r_radps])
    u0 = np.array([c.throttle_norm, c.elevator_norm, c.aileron_norm, c.rudder_norm])
    A, B = full_jacobians(lambda x, u: state_derivative(fdm, x, u, s.heading_rad), x0, u0, _DX, _DU)
    set_ic(fdm, s, c)
    return split(A, B, fdm[PROPS["max_deflection_rad"]])
