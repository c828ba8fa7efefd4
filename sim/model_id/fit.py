"""Fit of the Skyscout's aerodynamic coefficients and inertias to the identified linear model.

An analytic stability-derivative model (the same equations as aircraft/skyscout/skyscout.xml,
flat non-rotating earth, body FRD, SI) is trimmed and linearised in pure numpy; scipy's
least_squares moves the coefficients inside the physical bounds of BOUNDS to match the
identified modes, moment-row derivatives, frequency responses and 3-2-1-1 doublet responses.
`python -m skyscout.sim.model_id.refit` runs the fit and prints it;
`python -m skyscout.sim.model_id.refit --write` writes the result into the XML between its
FIT-BEGIN/FIT-END markers and refreshes what identified.yaml records of the fitted aircraft
(jsbsim_trim, physical_sideslip_row). sim/model_id/fidelity.py verifies it in JSBSim.
"""

from __future__ import annotations

import bisect
import functools
import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from scipy.optimize import least_squares

from skyscout.sim.core import resources
from skyscout.sim.core.files import write_text_atomic
from skyscout.sim.plants.jsbsim.properties import PROPS

# Physical bounds of every fitted parameter, with where they come from. Coefficients are per
# radian, rate derivatives per unit of the non-dimensional rate (q c/2V, p b/2V, r b/2V), about
# the CG, surfaces in the project's signs (gnc/state.py). "EasyStar" = Multiplex EasyStar in
# paparazzi (0.91 kg, S 0.212 m^2, b 1.37 m, Ixx/Iyy/Izz 0.080/0.033/0.107 kg m^2), "EPP-FPV"
# (2.0 kg, S 0.394 m^2, b 1.80 m), "Ranger" (Volantex Ranger 2400), DATCOM-style estimates for
# this geometry (S 0.30 m^2, b 1.70 m, c 0.176 m, horizontal tail volume ~0.6, vertical ~0.04).
BOUNDS: dict[str, tuple[float, float, str]] = {
    "CL0": (0.10, 0.50, "cambered low-Re airfoil plus wing incidence; EasyStar/EPP-FPV 0.2-0.4"),
    "CLa": (4.61, 5.62, "lifting line for AR 9.63 (Helmbold: 2 pi AR / (2 + sqrt(AR^2 + 4)) = 5.11/rad; Anderson, "
                        "Fundamentals of Aerodynamics, 5.3) +/- 10 %: low-Re airfoil slope loss, tail lift"),
    "CLq": (2.00, 10.0, "2 V_H a_t = 2*0.6*3.5 = 4.2; public small-UAV models 3.9-8"),
    "CLde": (0.10, 0.60, "tail lift per elevator: S_t/S tau a_t = 0.18*0.5*3.5 = 0.32"),
    "CD0": (0.030, 0.050, "component build-up (Raymer, Aircraft Design, 12.5) of a foam pod-and-boom at Re ~1.5e5 "
                          "with exposed motor, skids and gaps (Hoerner, Fluid-Dynamic Drag, ch. 3 and 13): 0.03-0.05"),
    "K": (0.0367, 0.0472, "1/(pi e AR) at AR 9.63 with Oswald e 0.7-0.9 (Raymer eq. 12.49 gives e 0.77 for AR 9.6; "
                          "Hoerner 7: 0.7-0.85 for a straight wing with fuselage)"),
    "Cm0": (-0.10, 0.20, "airfoil camber moment plus tail incidence: sets the trim elevator only"),
    "Cma": (-1.50, -0.10, "static margin 2-25 % of chord times CLa 4-6"),
    "Cmq": (-30.0, -4.0, "-2 eta V_H a_t l_t/c (1 + d eps/d alpha), alpha-dot lag included: -5 to -30"),
    "Cmde": (-1.50, -0.20, "-V_H tau a_t eta: 0.4*0.4*3 to 0.8*0.6*3.5"),
    "CYb": (-0.60, -0.10, "fuselage plus vertical tail side force; EasyStar/EPP-FPV -0.2 to -0.4"),
    "CYp": (-0.20, 0.20, "small; sign depends on fin height versus alpha"),
    "CYr": (0.00, 0.40, "2 V_v a_v: 0.1-0.3"),
    "CYdr": (0.05, 0.30, "fin area ratio times tau a_v: 0.1-0.2 (positive: TE-left rudder pushes the tail right)"),
    "Clb": (-0.25, -0.02, "polyhedral wing: -0.05 to -0.2 for 5-10 deg effective dihedral"),
    "Clp": (-0.70, -0.30, "strip theory -CLa (1+3 lambda)/(12 (1+lambda)): -0.4 to -0.6"),
    "Clr": (0.02, 0.30, "CL/4 plus fin: 0.1-0.25 at CL 0.4"),
    "Clda": (0.05, 0.30, "aileron chord 25 %, span 40 %: 0.1-0.25"),
    "Cldr": (-0.02, 0.05, "fin above the roll axis: small, positive"),
    "Cnb": (0.01, 0.15, "weathercock stability with V_v 0.03-0.05: 0.03-0.1"),
    "Cnp": (-0.15, 0.00, "-CL/8 plus fin: -0.03 to -0.1"),
    "Cnr": (-0.30, -0.02, "fin damping plus wing drag: -0.05 to -0.2"),
    "Cnda": (-0.05, 0.02, "adverse yaw -0.2 CL Clda; differential aileron may reach slightly proverse"),
    "Cndr": (-0.15, -0.02, "-V_v tau a_v: -0.03 to -0.1"),
    "Ixx": (0.10, 0.22, "EasyStar 0.080 scaled by m b^2 to 1.23 kg, 1.7 m: 0.17 +/- 30 %"),
    "Iyy": (0.05, 0.13, "EasyStar 0.033 scaled by m l^2 (length 0.87 -> 1.2 m): 0.085 +/- 50 %"),
    "Izz_frac": (0.85, 1.00, "Izz / (Ixx + Iyy): 1 for a flat plate; keeps the triangle inequality"),
    "zT": (0.00, 0.08, "thrust line height above the CG [m]: the pusher motor sits on the pod above the wing"),
    "Ixz": (-0.008, 0.008, "XML <ixz> (= -integral x z dm): motor high and aft, battery low and forward, "
                          "fin high on the boom sum to ~0.006; principal axes within ~10 deg of the body axes"),
}
NAMES = tuple(BOUNDS)

# The fit's fixed starting point, so that `python -m skyscout.sim.model_id.refit` gives the same
# result whatever the XML holds: the optimum this fit reached from the former start (first
# estimates from the identified moment rows with EasyStar-scaled inertias; CL0 0.30), rounded to 5
# digits (issue 14: propeller, physical polar bounds, trim authority).
START: dict[str, float] = {
    "CL0": 0.23353, "CLa": 4.61, "CLq": 2.0, "CLde": 0.37653, "CD0": 0.047588, "K": 0.0472, "Cm0": 0.013742,
    "Cma": -0.32276, "Cmq": -6.9364, "Cmde": -0.2, "CYb": -0.43115, "CYp": 0.2, "CYr": 1e-9, "CYdr": 0.05,
    "Clb": -0.1109, "Clp": -0.3, "Clr": 0.16023, "Clda": 0.099132, "Cldr": 0.023838, "Cnb": 0.029411,
    "Cnp": -0.15, "Cnr": -0.20031, "Cnda": 0.017489, "Cndr": -0.039616, "Ixx": 0.10351, "Iyy": 0.068018,
    "Izz_frac": 0.85, "zT": 0.06811, "Ixz": -0.008,
}
AERO_NAMES = tuple(n for n in NAMES if n not in ("Ixx", "Iyy", "Izz_frac", "Ixz", "zT"))


@dataclass(frozen=True, slots=True)
class Propeller:
    """The JSBSim propulsion as data (aircraft/skyscout/Engines): FGElectric shaft power at full
    throttle [W], FGPropeller diameter [m] and its C_T(J), C_P(J) tables (linear between rows,
    end values held beyond them, as JSBSim's FGTable)."""

    power_max_w: float
    diameter_m: float
    ixx_kgm2: float  # rotating inertia (JSBSim integrates the rpm with it)
    J: tuple[float, ...]
    CT: tuple[float, ...]
    CP: tuple[float, ...]


def _table(el) -> tuple[tuple[float, ...], tuple[float, ...]]:
    v = [float(t) for t in el.find("tableData").text.split()]
    return tuple(v[0::2]), tuple(v[1::2])


@functools.lru_cache(maxsize=4)
def load_propeller(aircraft_dir: Path | None = None) -> Propeller:
    """The engine and propeller files the aircraft names (Engines/skyscout_motor.xml, apc_10x7e.xml)."""
    d = Path(aircraft_dir) if aircraft_dir is not None else resources.aircraft_dir()
    ac = ET.parse(d / f"{resources.AIRCRAFT}.xml").getroot().find("propulsion/engine")
    motor = ET.parse(d / "Engines" / f"{ac.get('file')}.xml").getroot()
    prop = ET.parse(d / "Engines" / f"{ac.find('thruster').get('file')}.xml").getroot()
    pw = motor.find("power")
    assert pw.get("unit") == "WATTS", "motor power in WATTS"
    dia = prop.find("diameter")
    assert dia.get("unit") == "IN", "propeller diameter in IN"
    ixx = prop.find("ixx")
    assert ixx.get("unit") == "KG*M2", "propeller ixx in KG*M2"
    tabs = {t.get("name"): _table(t) for t in prop.findall("table")}
    J, CT = tabs["C_THRUST"]
    J2, CP = tabs["C_POWER"]
    assert J == J2, "C_THRUST and C_POWER on the same J rows"
    return Propeller(float(pw.text), float(dia.text) * 0.0254, float(ixx.text), J, CT, CP)


def _interp(x: float, xs: tuple[float, ...], ys: tuple[float, ...]) -> float:
    if x <= xs[0]:
        return ys[0]
    if x >= xs[-1]:
        return ys[-1]
    i = bisect.bisect_right(xs, x)
    w = (x - xs[i - 1]) / (xs[i] - xs[i - 1])
    return ys[i - 1] + w * (ys[i] - ys[i - 1])


def propeller_thrust(prop: Propeller, rho_kgpm3: float, u_mps: float, throttle_norm: float) -> tuple[float, float]:
    """Steady thrust [N] and rev/s of the propeller at axial airspeed u [m/s] with throttle *
    power_max on its shaft: n solves C_P(J) rho n^3 D^5 = P with J = u/(n D), then T = C_T(J) rho n^2 D^4
    (JSBSim's FGPropeller at its rpm equilibrium). No power, no thrust."""
    P = throttle_norm * prop.power_max_w
    if P <= 0.0:
        return 0.0, 0.0
    D = prop.diameter_m
    k = rho_kgpm3 * D**5

    def f(n):
        return _interp(u_mps / (n * D), prop.J, prop.CP) * k * n**3 - P

    lo, hi = 1e-3, 1.0
    while f(hi) < 0.0:
        lo, hi = hi, 2.0 * hi
    flo, fhi, side = f(lo), f(hi), 0
    n = hi
    for _ in range(200):  # Illinois regula falsi inside the bracket: f rises with n (C_P n^3 grows as J falls)
        n = hi - fhi * (hi - lo) / (fhi - flo)
        fn = f(n)
        if abs(fn) <= 1e-13 * P or hi - lo <= 1e-14 * hi:
            break
        if fn < 0.0:
            lo, flo = n, fn
            if side == -1:
                fhi *= 0.5
            side = -1
        else:
            hi, fhi = n, fn
            if side == 1:
                flo *= 0.5
            side = 1
    J = u_mps / (n * D)
    return _interp(J, prop.J, prop.CT) * rho_kgpm3 * n * n * D**4, n


def thrust_at_rps(prop: Propeller, rho_kgpm3: float, u_mps: float, n_rps: float) -> float:
    """Thrust [N] at axial airspeed u [m/s] with the propeller turning at n [rev/s] (any rpm, not
    only its equilibrium): C_T(J) rho n^2 D^4 with J = u/(n D), as JSBSim's FGPropeller."""
    D = prop.diameter_m
    return _interp(u_mps / (n_rps * D), prop.J, prop.CT) * rho_kgpm3 * n_rps * n_rps * D**4


def rps_rate(prop: Propeller, rho_kgpm3: float, u_mps: float, throttle_norm: float, n_rps: float) -> float:
    """d n/dt [rev/s^2] of JSBSim's FGPropeller rpm: I omega d(omega)/dt = P - P_req(n), omega = 2 pi n,
    with P = throttle * power_max on the shaft and P_req = C_P(J) rho n^3 D^5."""
    D = prop.diameter_m
    p_req = _interp(u_mps / (n_rps * D), prop.J, prop.CP) * rho_kgpm3 * n_rps**3 * D**5
    return (throttle_norm * prop.power_max_w - p_req) / (prop.ixx_kgm2 * 4.0 * math.pi**2 * n_rps)


def rpm_time_constant_s(prop: Propeller, rho_kgpm3: float, u_mps: float, throttle_norm: float) -> float:
    """Time constant [s] of the rpm at its equilibrium: JSBSim's FGPropeller integrates
    d(omega)/dt = (P - P_req(omega)) / (ixx omega), so tau = ixx omega / (d P_req / d omega)."""
    _, n = propeller_thrust(prop, rho_kgpm3, u_mps, throttle_norm)
    D = prop.diameter_m

    def p_req(nn):
        return _interp(u_mps / (nn * D), prop.J, prop.CP) * rho_kgpm3 * nn**3 * D**5

    h = 1e-4 * n
    dp_domega = (p_req(n + h) - p_req(n - h)) / (2 * h) / (2 * math.pi)
    return prop.ixx_kgm2 * 2 * math.pi * n / dp_domega


@dataclass(frozen=True, slots=True)
class Airframe:
    """The fixed part of the model: mass [kg], geometry [m, m^2], air and gravity at the trim
    condition, the propeller (aircraft/skyscout/Engines), stall blend and sideslip drag (XML constants)."""

    mass_kg: float = 1.23
    S_m2: float = 0.300
    b_m: float = 1.700
    c_m: float = 0.1765
    rho_kgpm3: float = 1.21329  # ISA at 100 m (JSBSim's standard atmosphere)
    g_mps2: float = 9.7989  # normal gravity at 37.2 N, 100 m (Somigliana, free-air corrected)
    prop: Propeller = field(default_factory=load_propeller)
    alpha_stall_rad: float = 0.2620
    stall_blend_per_rad: float = 100.0
    CDb: float = 0.10


def _stall_sigma(al: float, M: float, a0: float) -> float:
    e1 = math.exp(-M * (al - a0))
    e2 = math.exp(M * (al + a0))
    return (1 + e1 + e2) / ((1 + e1) * (1 + e2))


def derivative(p: dict[str, float], af: Airframe, x, u, n_rps: float | None = None) -> np.ndarray:
    """d/dt of x = [V, alpha, beta, phi, theta, p, q, r] [m/s, rad, rad/s] at u = [throttle_norm,
    elevator_rad, aileron_rad, rudder_rad]; the equations of skyscout.xml on a flat earth. The
    thrust is the propeller's at its rpm equilibrium (quasi-steady), or at n_rps [rev/s] if given."""
    V, al, be, ph, th, P, Q, R = x
    thr, de, da, dr = u
    ca, sa, cb, sb = math.cos(al), math.sin(al), math.cos(be), math.sin(be)
    qS = 0.5 * af.rho_kgpm3 * V * V * af.S_m2
    ph_, qh, rh = P * af.b_m / (2 * V), Q * af.c_m / (2 * V), R * af.b_m / (2 * V)
    cl_att = p["CL0"] + p["CLa"] * al
    sg = _stall_sigma(al, af.stall_blend_per_rad, af.alpha_stall_rad)
    cl = (1 - sg) * cl_att + sg * 2 * math.copysign(1.0, al) * sa * sa * ca + p["CLq"] * qh + p["CLde"] * de
    cd = p["CD0"] + p["K"] * cl_att * cl_att + af.CDb * be * be
    cy = p["CYb"] * be + p["CYp"] * ph_ + p["CYr"] * rh + p["CYdr"] * dr
    Cl = p["Clb"] * be + p["Clp"] * ph_ + p["Clr"] * rh + p["Clda"] * da + p["Cldr"] * dr
    Cm = p["Cm0"] + p["Cma"] * al + p["Cmq"] * qh + p["Cmde"] * de
    Cn = p["Cnb"] * be + p["Cnp"] * ph_ + p["Cnr"] * rh + p["Cnda"] * da + p["Cndr"] * dr
    L, D, Y = qS * cl, qS * cd, qS * cy
    T = (propeller_thrust(af.prop, af.rho_kgpm3, V * ca * cb, thr)[0] if n_rps is None
         else thrust_at_rps(af.prop, af.rho_kgpm3, V * ca * cb, n_rps))
    # wind -> body (JSBSim: F_wind = (-D, Y, -L), F_body = Tw2b F_wind)
    fx = -D * ca * cb - Y * ca * sb + L * sa + T
    fy = -D * sb + Y * cb
    fz = -D * sa * cb - Y * sa * sb - L * ca
    m, g = af.mass_kg, af.g_mps2
    uu, vv, ww = V * ca * cb, V * sb, V * sa * cb
    sph, cph, sth, cth = math.sin(ph), math.cos(ph), math.sin(th), math.cos(th)
    ud = R * vv - Q * ww + fx / m - g * sth
    vd = P * ww - R * uu + fy / m + g * sph * cth
    wd = Q * uu - P * vv + fz / m + g * cph * cth
    Ixx, Iyy, Ixz = p["Ixx"], p["Iyy"], p["Ixz"]
    Izz = p["Izz_frac"] * (Ixx + Iyy)
    # thrust along body x at zT above the CG: a nose-down moment
    Lm, Mm, Nm = qS * af.b_m * Cl, qS * af.c_m * Cm - p["zT"] * T, qS * af.b_m * Cn
    # J = [[Ixx, 0, ixz], [0, Iyy, 0], [ixz, 0, Izz]] with ixz the XML value: JSBSim's default
    # <ixz> is the negated product of inertia, -integral(x z dm) (checked against its
    # linearisation with ixz = 0.01)
    hx, hy, hz = Ixx * P + Ixz * R, Iyy * Q, Ixz * P + Izz * R
    rl = Lm - (Q * hz - R * hy)
    rm = Mm - (R * hx - P * hz)
    rn = Nm - (P * hy - Q * hx)
    det = Ixx * Izz - Ixz * Ixz
    pd = (Izz * rl - Ixz * rn) / det
    rd = (Ixx * rn - Ixz * rl) / det
    qd = rm / Iyy
    Vd = (uu * ud + vv * vd + ww * wd) / V
    ald = (uu * wd - ww * ud) / (uu * uu + ww * ww)
    bed = (vd * V - vv * Vd) / (V * math.sqrt(V * V - vv * vv))
    phd = P + math.tan(th) * (Q * sph + R * cph)
    thd = Q * cph - R * sph
    return np.array([Vd, ald, bed, phd, thd, pd, qd, rd])


@dataclass(frozen=True, slots=True)
class Trim:
    alpha_rad: float
    throttle_norm: float
    elevator_rad: float
    residual: float = 0.0  # largest |udot, V alphadot, qdot| left [m/s^2, rad/s^2]


def trim_level(p: dict[str, float], af: Airframe, V: float, start: Trim | None = None) -> Trim:
    """Wings-level, level-flight trim of the analytic model (Newton on udot, wdot, qdot)."""
    z = np.array([0.05, 0.3, 0.0] if start is None else [start.alpha_rad, start.throttle_norm, start.elevator_rad])

    def r(z):
        d = derivative(p, af, (V, z[0], 0.0, 0.0, z[0], 0.0, 0.0, 0.0), (z[1], z[2], 0.0, 0.0))
        return np.array([d[0], d[1] * V, d[6]])

    for _ in range(30):
        f = r(z)
        if np.max(np.abs(f)) < 1e-12:
            break
        J = np.empty((3, 3))
        for j in range(3):
            e = np.zeros(3)
            e[j] = 1e-6
            J[:, j] = (r(z + e) - f) / 1e-6
        try:
            z = z - np.linalg.solve(J, f)
        except np.linalg.LinAlgError:  # no thrust (throttle <= 0) or past the stall: no level trim
            return Trim(float(z[0]), float(z[1]), float(z[2]), math.inf)
    return Trim(float(z[0]), float(z[1]), float(z[2]), float(np.max(np.abs(r(z)))))


def stall_speed_1g(p: dict[str, float], af: Airframe) -> float:
    """1 g stall speed [m/s]: level flight at the largest lift coefficient the static lift curve
    (with its stall blend) reaches with the elevator that zeroes the pitching moment (no thrust moment)."""
    al = np.radians(np.arange(0.0, math.degrees(af.alpha_stall_rad) + 3.0, 0.02))
    M = af.stall_blend_per_rad
    e1, e2 = np.exp(-M * (al - af.alpha_stall_rad)), np.exp(M * (al + af.alpha_stall_rad))
    sg = (1 + e1 + e2) / ((1 + e1) * (1 + e2))
    de = -(p["Cm0"] + p["Cma"] * al) / p["Cmde"]
    cl = (1 - sg) * (p["CL0"] + p["CLa"] * al) + sg * 2 * np.sin(al) ** 2 * np.cos(al) + p["CLde"] * de
    return math.sqrt(2 * af.mass_kg * af.g_mps2 / (af.rho_kgpm3 * af.S_m2 * float(np.max(cl))))


def best_lift_to_drag(p: dict[str, float]) -> float:
    """Best L/D of the parabolic polar CD0 + K CL^2: 1 / (2 sqrt(CD0 K))."""
    return 1.0 / (2.0 * math.sqrt(p["CD0"] * p["K"]))


def linear_model(p: dict[str, float], af: Airframe, V: float):
    """Trim and central-difference linearisation: (A_long, B_long, A_lat, B_lat, trim) in the
    identified state order, project inputs (throttle_norm, elevator_rad | aileron_rad, rudder_rad)."""
    t = trim_level(p, af, V)
    x0 = np.array([V, t.alpha_rad, 0.0, 0.0, t.alpha_rad, 0.0, 0.0, 0.0])
    u0 = np.array([t.throttle_norm, t.elevator_rad, 0.0, 0.0])
    h = 1e-5
    A = np.empty((8, 8))
    B = np.empty((8, 4))
    for i in range(8):
        e = np.zeros(8)
        e[i] = h * (10 if i == 0 else 1)
        A[:, i] = (derivative(p, af, x0 + e, u0) - derivative(p, af, x0 - e, u0)) / (2 * e[i])
    for j in range(4):
        e = np.zeros(4)
        e[j] = h
        B[:, j] = (derivative(p, af, x0, u0 + e) - derivative(p, af, x0, u0 - e)) / (2 * h)
    il, it = [0, 1, 4, 6], [2, 3, 5, 7]
    return A[np.ix_(il, il)], B[np.ix_(il, [0, 1])], A[np.ix_(it, it)], B[np.ix_(it, [2, 3])], t


def longitudinal_model_with_rpm(p: dict[str, float], af: Airframe, V: float, t: Trim):
    """The longitudinal block with the propeller's rpm as a fifth state: (A (5, 5), B (5, 2)) over
    [V, alpha, theta, q, n] [m/s, rad, rad, rad/s, rev/s], project inputs (throttle_norm,
    elevator_rad), by central differences about the level trim t. JSBSim integrates the rpm
    (FGPropeller); with the inertia the aircraft's propeller file gives it
    (aircraft/skyscout/Engines, ixx) its time constant is ~0.8 s at cruise, slow enough beside the
    phugoid to change a 10 s doublet response: the quasi-steady model (linear_model) has the
    thrust at its equilibrium at once."""
    prop, rho = af.prop, af.rho_kgpm3
    n0 = propeller_thrust(prop, rho, V * math.cos(t.alpha_rad), t.throttle_norm)[1]
    x0 = np.array([V, t.alpha_rad, 0.0, 0.0, t.alpha_rad, 0.0, 0.0, 0.0, n0])
    u0 = np.array([t.throttle_norm, t.elevator_rad, 0.0, 0.0])

    def f(x, u):
        d = derivative(p, af, x[:8], u, n_rps=x[8])
        nd = rps_rate(prop, rho, x[0] * math.cos(x[1]) * math.cos(x[2]), u[0], x[8])
        return np.array([d[0], d[1], d[4], d[6], nd])

    il = [0, 1, 4, 6, 8]
    A = np.empty((5, 5))
    for c, i in enumerate(il):
        e = np.zeros(9)
        e[i] = 1e-5 * (10 if i in (0, 8) else 1)
        A[:, c] = (f(x0 + e, u0) - f(x0 - e, u0)) / (2 * e[i])
    B = np.empty((5, 2))
    for j in range(2):
        e = np.zeros(4)
        e[j] = 1e-5
        B[:, j] = (f(x0, u0 + e) - f(x0, u0 - e)) / (2e-5)
    return A, B


# --- the identified model and its modes ------------------------------------------------------

@dataclass(frozen=True)
class Identified:
    A_long: np.ndarray
    B_long: np.ndarray  # thesis inputs: throttle gf, elevator rad
    A_lat: np.ndarray
    B_lat: np.ndarray  # thesis inputs: aileron rad (thesis sign), rudder rad
    airspeed_mps: float
    alt_m: float
    throttle_gf_per_norm: float
    sign: dict


def load_identified(path: Path | None = None) -> Identified:
    """aircraft/skyscout/identified.yaml as arrays."""
    path = path or resources.identified_model_path()
    d = yaml.safe_load(Path(path).read_text())
    return Identified(np.array(d["longitudinal"]["A"], float), np.array(d["longitudinal"]["B"], float),
                      np.array(d["lateral"]["A"], float), np.array(d["lateral"]["B"], float),
                      float(d["trim"]["airspeed_mps"]), float(d["trim"]["alt_m"]),
                      float(d["throttle_gf_per_norm"]), dict(d["input_sign_to_project"]))


def to_thesis(Bl: np.ndarray, Bt: np.ndarray, idm: Identified) -> tuple[np.ndarray, np.ndarray]:
    """Project-input B matrices converted to the thesis's inputs (gf, thesis surface signs)."""
    s = idm.sign
    bl = Bl * np.array([s["throttle"] / idm.throttle_gf_per_norm, s["elevator"]])
    bt = Bt * np.array([s["aileron"], s["rudder"]])
    return bl, bt


@dataclass(frozen=True, slots=True)
class Modes:
    sp_wn: float
    sp_zeta: float
    ph_wn: float
    ph_zeta: float
    roll_inv_tau: float
    dr_wn: float
    dr_zeta: float
    spiral_inv_tau: float  # > 0 stable

    def as_dict(self) -> dict:
        return {"short_period": {"wn_radps": self.sp_wn, "zeta": self.sp_zeta},
                "phugoid": {"wn_radps": self.ph_wn, "zeta": self.ph_zeta},
                "roll_subsidence": {"inv_tau_1ps": self.roll_inv_tau},
                "dutch_roll": {"wn_radps": self.dr_wn, "zeta": self.dr_zeta},
                "spiral": {"inv_tau_1ps": self.spiral_inv_tau}}


def _pair(l1: complex, l2: complex) -> tuple[float, float]:
    """wn, zeta of the second-order factor with roots l1, l2 (complex pair or two reals)."""
    prod = (l1 * l2).real
    s = -(l1 + l2).real
    wn = math.sqrt(max(prod, 1e-12))
    return wn, s / (2 * wn)


def modes(A_long: np.ndarray, A_lat: np.ndarray) -> Modes:
    """Short period and phugoid from the two pairs of A_long (by frequency); roll and spiral
    as the fastest and slowest real roots of A_lat, Dutch roll the remaining pair. A_long may be
    longitudinal_model_with_rpm's 5 x 5: the propeller's rpm root (the real root nearest its own
    diagonal entry, -1/tau) is left out."""
    ev = list(np.linalg.eigvals(A_long))
    if len(ev) == 5:
        rpm = min((e for e in ev if abs(e.imag) <= 1e-9), key=lambda e: abs(e.real - A_long[4, 4]))
        ev.remove(rpm)
    el = sorted(ev, key=abs)
    ph_wn, ph_z = _pair(el[0], el[1])
    sp_wn, sp_z = _pair(el[2], el[3])
    et = list(np.linalg.eigvals(A_lat))
    cplx = [e for e in et if abs(e.imag) > 1e-9]
    if len(cplx) == 2:
        real = sorted((e.real for e in et if abs(e.imag) <= 1e-9), key=abs)
        dr_wn, dr_z = _pair(cplx[0], cplx[1])
        spiral, roll = real[0], real[-1]
    else:  # all real: roll = fastest, spiral = slowest, Dutch roll = the middle two
        r = sorted(et, key=lambda e: abs(e.real))
        spiral, roll = r[0].real, r[3].real
        dr_wn, dr_z = _pair(r[1], r[2])
    return Modes(sp_wn, sp_z, ph_wn, ph_z, -roll, dr_wn, dr_z, -spiral)


# --- 3-2-1-1 responses (thesis Table 4.1) --------------------------------------------------

DOUBLET_DT_S = 0.02  # 50 Hz, the flight-data rate of the identification
DOUBLET_T_S = 10.0
DOUBLET_START_S = 0.5


@dataclass(frozen=True, slots=True)
class Doublet:
    """One identification input: which input (thesis index in its block), pulse unit [s],
    amplitude [thesis units], shape '3211' or 'doublet'."""

    name: str
    block: str  # "long" | "lat"
    input_index: int
    unit_s: float
    amplitude: float
    shape: str
    outputs: tuple[str, ...]  # compared channels (judged for the NRMSE target)


DOUBLETS = (
    Doublet("elevator", "long", 1, 0.5, math.radians(5.0), "3211", ("q", "theta")),
    Doublet("aileron", "lat", 0, 0.25, math.radians(5.0), "3211", ("p", "phi", "r")),
    Doublet("rudder", "lat", 1, 0.25, math.radians(5.0), "3211", ("p", "phi", "r")),
    Doublet("throttle", "long", 0, 2.0, 300.0, "doublet", ("q", "theta")),
)
_OUT_INDEX = {"long": {"V": 0, "alpha": 1, "theta": 2, "q": 3}, "lat": {"beta": 0, "phi": 1, "p": 2, "r": 3}}


def doublet_input(d: Doublet, t: np.ndarray) -> np.ndarray:
    """The input time history [thesis units] at times t [s]."""
    pattern = (3, -2, 1, -1) if d.shape == "3211" else (1, -1)
    u = np.zeros_like(t)
    t0 = DOUBLET_START_S
    for k in pattern:
        n = abs(k)
        u[(t >= t0 - 1e-9) & (t < t0 + n * d.unit_s - 1e-9)] = d.amplitude * (1 if k > 0 else -1)
        t0 += n * d.unit_s
    return u


def expm_small(M: np.ndarray) -> np.ndarray:
    """Matrix exponential of a small matrix: scaling and squaring with a 12-term Taylor series
    (error < 1e-15 relative once scaled below 0.5; scipy's expm costs ~10 ms here)."""
    nrm = float(np.abs(M).sum(axis=0).max())
    k = max(0, int(math.ceil(math.log2(nrm / 0.5)))) if nrm > 0.5 else 0
    X = M / (2.0**k)
    E = np.eye(M.shape[0])
    term = np.eye(M.shape[0])
    for i in range(1, 13):
        term = term @ X / i
        E = E + term
    for _ in range(k):
        E = E @ E
    return E


def linear_response(A: np.ndarray, B: np.ndarray, d: Doublet) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold response of dx = A x + B u to the doublet: (t [s], x (N, 4)), the first
    four states (A may carry more: longitudinal_model_with_rpm's rpm)."""
    t = np.arange(0.0, DOUBLET_T_S + 1e-9, DOUBLET_DT_S)
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = A
    M[:n, n] = B[:, d.input_index]
    E = expm_small(M * DOUBLET_DT_S)
    Ad, bd = E[:n, :n], E[:n, n]
    u = doublet_input(d, t)
    x = np.zeros((len(t), n))
    for k in range(len(t) - 1):
        x[k + 1] = Ad @ x[k] + bd * u[k]
    return t, x[:, :4]


def nrmse(y: np.ndarray, y_ref: np.ndarray) -> float:
    """RMS error normalised by the reference's range (peak to peak)."""
    rng = float(np.ptp(y_ref))
    return float(np.sqrt(np.mean((y - y_ref) ** 2)) / rng) if rng > 0 else float("nan")


# --- the fit -----------------------------------------------------------------------------

# The moment-row derivatives the targets name: (block, row, column, matrix)
DERIVS = {
    "M_alpha": ("long", 3, 1, "A"), "M_q": ("long", 3, 3, "A"), "M_de": ("long", 3, 1, "B"),
    "L_beta": ("lat", 2, 0, "A"), "L_p": ("lat", 2, 2, "A"), "L_r": ("lat", 2, 3, "A"),
    "L_da": ("lat", 2, 0, "B"), "N_beta": ("lat", 3, 0, "A"), "N_r": ("lat", 3, 3, "A"),
    "N_da": ("lat", 3, 0, "B"), "N_dr": ("lat", 3, 1, "B"),
}


# Further derivatives reported, without a target. M_dt (q-dot per gf of thrust) is set by the
# thrust-line height above the CG; weighting it matched the throttle doublet (weight 0.2: analytic
# NRMSE q 12 %, theta 15 %, thrust line 4.4 cm) but lost the short period (wn -12 %) and M_alpha
# (-11 %); at 0.35, wn -14 % and M_alpha -13 %. The thrust-line height is also what gives the
# phugoid its frequency (M_V > 0, see fidelity.UNMATCHABLE), so it is left free.
EXTRA_DERIVS = {"M_dt": ("long", 3, 0, "B")}
DERIVS_ALL = {**DERIVS, **EXTRA_DERIVS}


def derivative_value(name: str, Al, Bl, At, Bt) -> float:
    blk, i, j, mat = DERIVS_ALL[name]
    M = {("long", "A"): Al, ("long", "B"): Bl, ("lat", "A"): At, ("lat", "B"): Bt}[(blk, mat)]
    return float(M[i, j])


@dataclass(frozen=True, slots=True)
class Weights:
    """Residual weights: each residual is (error / tolerance) * weight."""

    modes: float = 1.75
    derivs: float = 1.0
    doublets: float = 1.0
    freq: float = 0.15
    # derivatives given a lower weight, by factor: see CONFLICTS
    deriv_factor: tuple[tuple[str, float], ...] = (("M_q", 0.05), ("L_r", 0.2), ("M_dt", 0.0))
    # mode residuals in the order of _mode_residuals, by factor. The short-period damping is
    # held less tightly (0.6): with alpha-dot/q ~ 1, wn^2 ~ (Z_a/V) M_q - M_a while the trace
    # -(Z_a/V + M_q) = 2 zeta wn; CLa sits on its lower bound (4.61/rad, lifting line -10 %), which
    # keeps Z_a/V ~ -8.9 1/s, and then wn and M_alpha inside their 10 % bands need more damping:
    # zeta 0.83 (+0.067, outside +/-0.05; judged in fidelity.MODE_SHORT). Weighting it up trades
    # M_alpha: at 1.5, zeta 0.807 with M_alpha -24 %; at 4.0, 0.776 with -42 %. Minimised alone with
    # walls on every other band (mode_wall) it reached 0.827. With the former CLa >= 4.0: 0.80.
    # The phugoid damping is held at 1.4 (set when the fit took the quasi-steady phugoid, whose
    # damping the polar's bounds kept at ~0.07-0.11 while the thrust line above the CG, M_V > 0,
    # gave it its frequency: at 1.0, wn -6 % with zeta -0.059; at 1.6, wn -10.3 % with zeta -0.042).
    # With the rpm state (below) the phugoid JSBSim flies is inside both bands with room.
    mode_factor: tuple[float, ...] = (1.0, 0.6, 1.0, 1.4, 1.0, 1.0, 1.0, 1.0)
    # Walls: each mode's band (but those listed in unwalled, by index: the short-period damping,
    # which cannot be met) and each fully weighted derivative's 10 % band is also a residual that
    # is 0 inside 95 % of it and climbs steeply outside, so that the other residuals cannot push a
    # band that is met out of it (the short-period wn and M_alpha sit on their walls, -9.5 %).
    mode_wall: float = 1.0
    # a pull of the cruise trim elevator toward neutral (per TRIM_ELEVATOR_MAX_RAD): it sets nothing
    # the targets see but the trim (Cm0 is tail incidence and camber), so without it the fit left the
    # elevator on one wall of its +/-8 deg cruise band or the other
    trim_elevator: float = 1.0
    unwalled: tuple[int, ...] = (1,)
    # doublet channels ("input.output") weighted by factor (the throttle doublet: see DOUBLET_NOTES)
    doublet_factor: tuple[tuple[str, float], ...] = (("throttle.q", 0.5), ("throttle.theta", 0.5))
    # The fit flies its doublets and takes its short period and phugoid with the propeller's rpm as a
    # state (longitudinal_model_with_rpm), as JSBSim flies them: with the rpm lagging ~0.8 s the
    # quasi-steady linearisation is not the aircraft JSBSim flies (issue 14, measured on the former
    # fit: phugoid zeta 0.079 at the quasi-steady rpm, 0.187 with the rpm state; a 1 deg elevator
    # 3-2-1-1's theta 9.7 % NRMSE apart). Fitting the quasi-steady modes instead (and the elevator
    # theta at weight 4) gave JSBSim's elevator 3-2-1-1 q 11.6 %, theta 14.6 %; fitting the rpm-state
    # modes gives 7.4 / 8.4 % in the fit's model (JSBSim 8.2 / 9.9 %), with its phugoid wn +2.4 %,
    # zeta +0.015, and the quasi-steady phugoid zeta then 0.036 (skyscout fidelity shows it, not judged).


_FREQ_RADPS = np.logspace(-0.5, 1.5, 16)
_FREQ_CHANNELS = (("long", 1, "q"), ("long", 1, "theta"), ("lat", 0, "p"), ("lat", 0, "phi"),
                  ("lat", 0, "r"), ("lat", 1, "r"), ("lat", 1, "p"))


def _freq_resp(A, B, j, out, w):
    n = A.shape[0]
    return np.array([np.linalg.solve(1j * wk * np.eye(n) - A, B[:, j])[out] for wk in w])


def _mode_residuals(m: Modes, mi: Modes) -> list[float]:
    return [(m.sp_wn - mi.sp_wn) / (0.1 * mi.sp_wn), (m.sp_zeta - mi.sp_zeta) / 0.05,
            (m.ph_wn - mi.ph_wn) / (0.1 * mi.ph_wn), (m.ph_zeta - mi.ph_zeta) / 0.05,
            (m.roll_inv_tau - mi.roll_inv_tau) / (0.1 * mi.roll_inv_tau),
            (m.dr_wn - mi.dr_wn) / (0.1 * mi.dr_wn), (m.dr_zeta - mi.dr_zeta) / 0.05,
            (m.spiral_inv_tau - mi.spiral_inv_tau) / (0.1 * abs(mi.spiral_inv_tau))]


# Where the cruise trim must sit to leave control authority and match a small UAV's cruise:
# elevator within +/-8 deg, alpha 0-6 deg (cruise CL 0.39 on a cambered wing), throttle 0.15-0.8.
TRIM_ELEVATOR_MAX_RAD = math.radians(8.0)
TRIM_ALPHA_RANGE_RAD = (0.0, math.radians(6.0))
TRIM_THROTTLE_RANGE = (0.15, 0.8)
# Trim authority (issue 14): level trim from 1.15 x the 1 g stall speed (or 9 m/s if lower: plain
# JSBSim's do_simple_trim is tested there) to 20 m/s with >= 3 deg of the +/-25 deg elevator to
# spare; best L/D 7-12 (a 1.7 m foam trainer glides at 8-12).
ELEVATOR_LIMIT_RAD = math.radians(25.0)
ELEVATOR_SPARE_RAD = math.radians(3.0)
AUTHORITY_STALL_FACTOR = 1.15
AUTHORITY_MIN_SPEED_MPS = 9.0
AUTHORITY_MAX_SPEED_MPS = 20.0
BEST_LD_RANGE = (7.0, 12.0)


def _band(e: float) -> float:
    """Residual for an error e in units of its tolerance (|e| <= 1 meets the target).

    Linear: a hinge (stronger pull only outside the band) made the problem non-smooth, and
    least_squares then stalled at 400 evaluations without improving on the linear form."""
    return e


def _outside(v: float, lo: float, hi: float) -> float:
    return lo - v if v < lo else (v - hi if v > hi else 0.0)


class Problem:
    """The least-squares problem: parameters -> weighted residuals against the identified model."""

    def __init__(self, idm: Identified, af: Airframe, weights: Weights = Weights()):
        self.idm, self.af, self.w = idm, af, weights
        self.mi = modes(idm.A_long, idm.A_lat)
        self.ref_resp = {d.name: linear_response(*self._blk(idm.A_long, idm.B_long, idm.A_lat, idm.B_lat, d), d)[1]
                         for d in DOUBLETS}
        self.ref_freq = [_freq_resp(*self._fblk(idm, blk), j, _OUT_INDEX[blk][o], _FREQ_RADPS)
                         for blk, j, o in _FREQ_CHANNELS]

    @staticmethod
    def _blk(Al, Bl, At, Bt, d):
        return (Al, Bl) if d.block == "long" else (At, Bt)

    @staticmethod
    def _fblk(m, blk):
        return (m.A_long, m.B_long) if blk == "long" else (m.A_lat, m.B_lat)

    def model(self, p: dict[str, float]):
        Al, Bl, At, Bt, t = linear_model(p, self.af, self.idm.airspeed_mps)
        bl, bt = to_thesis(Bl, Bt, self.idm)
        return Al, bl, At, bt, t

    def doublet_model(self, p: dict[str, float], d: Doublet, lin):
        """(A, B) a doublet is flown with: the longitudinal block with the propeller's rpm state
        (longitudinal_model_with_rpm, thesis inputs), as JSBSim flies it; the lateral block as
        linearised. lin is model(p)."""
        Al, bl, At, bt, t = lin
        if d.block != "long":
            return At, bt
        A5, B5 = longitudinal_model_with_rpm(p, self.af, self.idm.airspeed_mps, t)
        return A5, to_thesis(B5, np.zeros((5, 2)), self.idm)[0]

    def _authority(self, p: dict[str, float], cruise: Trim) -> list[float]:
        """Residuals (0 inside) of the trim authority and best-L/D requirements (see ELEVATOR_SPARE_RAD)."""
        af = self.af
        v_low = AUTHORITY_STALL_FACTOR * stall_speed_1g(p, af)
        de_max = ELEVATOR_LIMIT_RAD - ELEVATOR_SPARE_RAD - math.radians(0.5)  # 0.5 deg for JSBSim's own air
        # 1.15 x the stall speed at or below the lowest speed plain JSBSim must trim at
        r = [_outside(v_low, 0.0, AUTHORITY_MIN_SPEED_MPS - 0.2) / 0.05]
        for v in (v_low, AUTHORITY_MAX_SPEED_MPS):
            t = trim_level(p, af, v, start=cruise)
            bad = min(1e3 * t.residual, 10.0) if math.isfinite(t.residual + t.elevator_rad) else 10.0
            r += [bad + _outside(t.elevator_rad, -de_max, de_max) / math.radians(0.5),
                  _outside(t.throttle_norm, 0.0, 0.95) / 0.02]
        lo, hi = BEST_LD_RANGE
        r.append(_outside(best_lift_to_drag(p), lo + 0.3, hi - 0.3) / 0.1)
        return r

    def residuals(self, xv: np.ndarray) -> np.ndarray:
        p = dict(zip(NAMES, xv))
        Al, Bl, At, Bt, t = self.model(p)
        r = [_outside(t.elevator_rad, -TRIM_ELEVATOR_MAX_RAD, TRIM_ELEVATOR_MAX_RAD) / math.radians(0.5),
             _outside(t.alpha_rad, *TRIM_ALPHA_RANGE_RAD) / math.radians(0.5),
             _outside(t.throttle_norm, *TRIM_THROTTLE_RANGE) / 0.02,
             self.w.trim_elevator * t.elevator_rad / TRIM_ELEVATOR_MAX_RAD]
        r += self._authority(p, t)
        lin = (Al, Bl, At, Bt, t)
        A5, b5 = self.doublet_model(p, DOUBLETS[0], lin)  # the longitudinal block with the rpm state
        mres = _mode_residuals(modes(A5, At), self.mi)
        r += [self.w.modes * f * _band(v) for f, v in zip(self.w.mode_factor, mres)]
        # each mode's band as a wall (0 inside 95 % of the tolerance): see Weights.mode_wall
        r += [self.w.mode_wall * _outside(v, -0.95, 0.95) / 0.02
              for k, v in enumerate(mres) if k not in self.w.unwalled]
        idm = self.idm
        for name in DERIVS_ALL:
            v, vi = (derivative_value(name, Al, Bl, At, Bt),
                     derivative_value(name, idm.A_long, idm.B_long, idm.A_lat, idm.B_lat))
            f = dict(self.w.deriv_factor).get(name, 1.0)
            r.append(self.w.derivs * f * _band((v - vi) / (0.1 * abs(vi))))
            if f >= 1.0:
                r.append(self.w.mode_wall * _outside((v - vi) / (0.1 * abs(vi)), -0.95, 0.95) / 0.02)
        for d in DOUBLETS:
            _, x = linear_response(*((A5, b5) if d.block == "long" else (At, Bt)), d)
            ref = self.ref_resp[d.name]
            for o in d.outputs:
                wd = dict(self.w.doublet_factor).get(f"{d.name}.{o}", 1.0)
                k = _OUT_INDEX[d.block][o]
                rng = np.ptp(ref[:, k])
                e = (x[::5, k] - ref[::5, k]) / rng / math.sqrt(len(ref[::5, k]))
                r.extend(self.w.doublets * wd * e / 0.15)
        for (blk, j, o), gref in zip(_FREQ_CHANNELS, self.ref_freq):
            A, B = (Al, Bl) if blk == "long" else (At, Bt)
            g = _freq_resp(A, B, j, _OUT_INDEX[blk][o], _FREQ_RADPS)
            r.extend(self.w.freq * np.log(np.abs(g) / np.abs(gref)))
            r.extend(self.w.freq * 0.5 * np.angle(g / gref))
        return np.array(r)


def read_xml_params(xml: Path | None = None) -> dict[str, float]:
    """The current coefficient and inertia values in skyscout.xml."""
    s = (xml or _xml_path()).read_text()
    pre = PROPS["aero_coeff_prefix"]
    p = {n: float(re.search(rf'<property value="([^"]+)">{pre}{n}</property>', s).group(1))
         for n in AERO_NAMES}
    inert = {k: float(re.search(rf"<{k} unit=\"KG\*M2\">\s*([-0-9.eE+]+)\s*</{k}>", s).group(1))
             for k in ("ixx", "iyy", "izz", "ixz")}
    p["Ixx"], p["Iyy"], p["Ixz"] = inert["ixx"], inert["iyy"], inert["ixz"]
    p["Izz_frac"] = inert["izz"] / (inert["ixx"] + inert["iyy"])
    m = re.search(r'<thruster file="[^"]+">\s*<location unit="M">.*?<z>\s*([-0-9.eE+]+)\s*</z>', s, re.S)
    p["zT"] = float(m.group(1))
    return p


def write_xml_params(p: dict[str, float], xml: Path | None = None) -> None:
    """Write coefficients and inertias into skyscout.xml (values only; the rest untouched)."""
    path = xml or _xml_path()
    s = path.read_text()
    for n in AERO_NAMES:
        pre = PROPS["aero_coeff_prefix"]
        s, k = re.subn(rf'<property value="[^"]+">{pre}{n}</property>',
                       f'<property value="{p[n]:.8g}">{pre}{n}</property>', s)
        assert k == 1, n
    izz = p["Izz_frac"] * (p["Ixx"] + p["Iyy"])
    for k, v in (("ixx", p["Ixx"]), ("iyy", p["Iyy"]), ("izz", izz), ("ixz", p["Ixz"])):
        s, c = re.subn(rf"<{k} unit=\"KG\*M2\">\s*[-0-9.eE+]+\s*</{k}>", f'<{k} unit="KG*M2"> {v:.8g} </{k}>', s)
        assert c == 1, k
    s, c = re.subn(r'(<thruster file="[^"]+">\s*<location unit="M">.*?<z>)\s*[-0-9.eE+]+\s*(</z>)',
                   lambda m: f"{m.group(1)} {p['zT']:.8g} {m.group(2)}", s, flags=re.S)
    assert c == 1, "thruster z"
    write_text_atomic(path, s)


def _xml_path() -> Path:
    return resources.aircraft_dir() / "skyscout.xml"


def fit(start: dict[str, float] | None = None, weights: Weights = Weights(), max_nfev: int = 400):
    """Run the bounded least squares from start (default START, clipped into the bounds).
    Returns (params, scipy result)."""
    idm = load_identified()
    prob = Problem(idm, Airframe(), weights)
    p0 = start or START
    lo = np.array([BOUNDS[n][0] for n in NAMES])
    hi = np.array([BOUNDS[n][1] for n in NAMES])
    x0 = np.clip(np.array([p0[n] for n in NAMES]), lo + 1e-6 * (hi - lo), hi - 1e-6 * (hi - lo))
    res = least_squares(prob.residuals, x0, bounds=(lo, hi), x_scale=hi - lo, max_nfev=max_nfev,
                        diff_step=1e-6)
    return dict(zip(NAMES, (float(v) for v in res.x))), res


def summary(p: dict[str, float]) -> str:
    """Modes, derivatives and doublet NRMSE of the analytic model against the identified one."""
    idm = load_identified()
    prob = Problem(idm, Airframe())
    Al, Bl, At, Bt, t = prob.model(p)
    A5, _ = prob.doublet_model(p, DOUBLETS[0], (Al, Bl, At, Bt, t))
    m, mi, mq = modes(A5, At), prob.mi, modes(Al, At)
    lines = [f"trim alpha {math.degrees(t.alpha_rad):.2f} deg, throttle {t.throttle_norm:.3f}, "
             f"elevator {math.degrees(t.elevator_rad):.2f} deg; modes with the propeller's rpm as a state"]
    for k, v in m.as_dict().items():
        vi = mi.as_dict()[k]
        lines.append(f"{k:16s} " + "  ".join(f"{q} {v[q]:7.3f} (id {vi[q]:7.3f})" for q in v))
    lines.append(f"at the quasi-steady rpm: short period {mq.sp_wn:.3f} / {mq.sp_zeta:.3f}, "
                 f"phugoid {mq.ph_wn:.3f} / {mq.ph_zeta:.3f}")
    for name in DERIVS_ALL:
        v = derivative_value(name, Al, Bl, At, Bt)
        vi = derivative_value(name, idm.A_long, idm.B_long, idm.A_lat, idm.B_lat)
        lines.append(f"{name:8s} {v:9.3f} id {vi:9.3f}  {100 * (v - vi) / abs(vi):+6.1f} %")
    for d in DOUBLETS:
        _, x = linear_response(*prob.doublet_model(p, d, (Al, Bl, At, Bt, t)), d)
        ref = prob.ref_resp[d.name]
        lines.append(f"{d.name:9s} " + "  ".join(
            f"{o} {100 * nrmse(x[:, _OUT_INDEX[d.block][o]], ref[:, _OUT_INDEX[d.block][o]]):5.1f}%"
            for o in d.outputs))
    af = Airframe()
    cl = af.mass_kg * af.g_mps2 / (0.5 * af.rho_kgpm3 * idm.airspeed_mps**2 * af.S_m2)
    izz = p["Izz_frac"] * (p["Ixx"] + p["Iyy"])
    lines.append(
        f"static margin {-p['Cma'] / p['CLa']:.3f} c, cruise CL {cl:.3f}, "
        f"L/D {cl / (p['CD0'] + p['K'] * cl * cl):.1f}, "
        f"CLmax ~{p['CL0'] + p['CLa'] * af.alpha_stall_rad:.2f}, 1 g stall {stall_speed_1g(p, af):.2f} m/s, "
        f"best L/D {best_lift_to_drag(p):.2f}, thrust line {100 * p['zT']:.1f} cm above the CG, "
        f"principal-axis tilt {math.degrees(0.5 * math.atan2(2 * abs(p['Ixz']), izz - p['Ixx'])):.1f} deg"
    )
    at = [n for n in NAMES if min(p[n] - BOUNDS[n][0], BOUNDS[n][1] - p[n]) < 1e-3 * (BOUNDS[n][1] - BOUNDS[n][0])]
    lines.append("on a bound: " + (", ".join(at) if at else "none"))
    lines.append("params: " + ", ".join(f"{n}={p[n]:.4g}" for n in NAMES))
    return "\n".join(lines)
