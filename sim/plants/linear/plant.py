"""The fast surrogate plant: the thesis's identified linear model (eqs 4.5-4.8) plus navigation.

Frames and units as gnc/state.py: local NED, FRD body, SI, radians. The A/B matrices come from
aircraft/skyscout/identified.yaml; they are perturbations about a wings-level trim and are only
valid near the identified 13 m/s, but reset() trims at any airspeed/altitude/heading by using the
same perturbation model about the requested airspeed.

Formulation (exact over one step for the linear part, trapezoidal for the navigation part):

  x_lon = [V - V0, alpha - alpha0, theta - theta0, q], u_lon = [throttle gf, elevator rad, q_air]
  x_lat = [beta, phi, p, r],                           u_lat = [aileron, rudder, p_air, r_air]
  x_{k+1} = Ad x_k + Bd u_k, (Ad, Bd) = zero-order hold of (A, B) from one expm per distinct dt.

  Inputs in thesis units: thesis = input_sign_to_project * project command, throttle in gf =
  (throttle_norm - trim) * throttle_gf_per_norm. The rotational air turbulence (p, q, r of the air)
  enters only the moment rows, through the rate-damping columns: L_p (p - p_air) etc.

  Wind: V, alpha, beta are relative to the air mass and the model assumes still air. The inertial
  velocity cannot jump, so when the air velocity w (AirSample.vel_ned_mps) changes by dw between
  steps, the body-axis air-relative velocity v_rel_frd is replaced by v_rel_frd - frd_from_ned dw
  and V, alpha, beta are recomputed from it (a mean wind therefore gives no perturbation, only
  drift; a gust gives airspeed/alpha/beta perturbations). The air velocity seen at the first step
  after reset() is taken as the air the aircraft was trimmed in.

  Body rates and heading (the turn kinematics). The longitudinal model's rate state is the pitch
  attitude rate: its theta row is theta_dot = q, which is the body pitch rate only wings level,
  where it was identified. In a bank the body rates follow from the Euler kinematics,
      theta_dot = q_b cos phi - r sin phi,   psi_dot = (q_b sin phi + r cos phi) / cos theta,
  with r the lateral model's body yaw rate, so
      psi_dot = (r + theta_dot sin phi) / (cos phi cos theta),
      q_b     = theta_dot / cos phi + r tan phi          (the pitch rate the gyro sees in a turn),
  and (p, q_b, r) is what the plant reports. An earlier version used the longitudinal state as
  q_b in psi_dot = (q sin phi + r cos phi) / cos theta; in a steady turn that state is 0, so the
  heading turned at r cos phi / cos theta instead of r / (cos phi cos theta), short by cos^2 phi
  (12 % at 20 deg bank): at mission 1's 20 deg the surrogate turned at 0.75 of g tan(phi) / V
  while its own yaw rate r (0.214 rad/s) was within 5 % of JSBSim's (0.224), and JSBSim turned at
  0.88. The identified numbers are untouched; the longitudinal model still knows nothing of the
  bank (no load factor: a turn needs no extra alpha or elevator here), and the phi row is used as
  identified (0.9957 p - 0.0942 r) rather than the Euler phi_dot. cos phi -> 0 at 90 deg bank is
  the Euler singularity; the flight envelope (sim.core.plant.Envelope) ends a run at 80 deg.

  Stall. A linear model cannot stall: at a 5 m/s cruise command it flew level at 5 m/s where the
  JSBSim Skyscout stalls at ~8.5 m/s and departs (status envelope). The surrogate therefore
  reports the 1 g stall speed of the aircraft it stands for (stall_airspeed_mps: below it the
  loop ends the run envelope, sim.core.plant.flight_envelope), from data only: level flight needs
  CL = CL_trim (V_trim / V)^2, so the stall comes at V_s = V_trim sqrt(CL_trim / CL_stall), with
  CL = CL0 + CLa alpha + CLde elevator the attached lift line of skyscout.xml, CL_trim at the fitted
  trim (identified.yaml trim.airspeed_mps and jsbsim_trim alpha_rad, elevator_rad) and CL_stall at
  skyscout.xml's alpha_stall_rad with the trim elevator's down-load: 7.6 m/s (at the trim height;
  the model has no air density). Measured on mission 1 (20 deg bank): JSBSim ends envelope at
  cruise commands of 5, 7, 8 and 8.5 m/s and flies 9 m/s; so does the surrogate with this floor.
  Not the angle of attack: in gusts the surrogate's alpha passes the stall angle for a moment
  where the aircraft stalls only as long (JSBSim keeps flying), so an alpha limit would end
  flights JSBSim completes.

  Navigation: ground velocity v_ned = ned_from_frd(phi, theta, psi) v_rel_frd + w with
  v_rel_frd = V (cos a cos b, sin b, sin a cos b), so the altitude rate is V sin(theta - alpha)
  when wings level (the flight-path angle) and the track is the heading plus the sideslip.
  Heading and position are integrated with the trapezoidal rule over each step (at most
  max_step_s, so the error is O(V omega^2 dt^3), below a micrometre per step at 50 Hz).

  Specific force (accelerometer) in FRD: f = d(v_rel_frd)/dt + omega x v_rel_frd - frd_from_ned g,
  with the derivatives from the continuous model at the end of the step.

  Sideslip equation (sideslip_row). The identified beta_dot row (lateral A row 0 and B row 0,
  the side-force equation) is one no rigid aircraft has (sim.model_id.fidelity.UNMATCHABLE): no side force
  from sideslip (Y_beta = 0), -1.63 on r where a rigid body gives ~ -cos(alpha0), an aileron side
  force (-1.41) and a rudder side force of the wrong sign (-1.71). In a roll-in the aileron alone
  slews the sideslip: 0.41 deg and 0.53 m/s^2 of lateral specific force within 0.1 s of a 5 deg
  step (~1.6 deg, ~2 m/s^2 at the autopilot's 20 deg limit) with hardly any yaw, where JSBSim
  makes 0.04 deg and 0.08 m/s^2. The track (heading plus sideslip) the surrogate integrates from
  it is not one an aircraft flies: on mission 4 (maps I and II) it gave 1.48-1.87x JSBSim's XTE
  RMS, while the surrogate flown with JSBSim's own linear model matches JSBSim (0.92-1.02x). The
  default "physical" therefore takes the beta_dot row from the fitted rigid-body model, the
  JSBSim Skyscout linearised at the identified trim, stored in identified.yaml
  physical_sideslip_row (written by `python -m skyscout.sim.model_id.refit --write`; nothing runs JSBSim here): XTE
  RMS 1.01-1.11x, max 0.84-1.12x. The moment rows (p_dot, r_dot), the phi row and the whole
  longitudinal model stay as identified. "identified" flies the thesis's row exactly. (The JSBSim
  moments were fitted to the identified model's doublet responses, sideslip row included, so the
  small-doublet responses are closer with "identified": rudder 3-2-1-1 roll rate NRMSE 1 % vs 7 %.)

  Modes against cross-track error (issue 14; benchmarks/surrogate.py measures both). The identified
  lateral modes (roll 10.63 1/s, Dutch roll 6.10 rad/s / 0.36, spiral 0.38 1/s) belong to its
  sideslip row: the characteristic polynomial is affine in row 0, so with the identified moment
  rows only that row (Y_beta = 0, -1.63 on r) gives them. With Y_beta = 0 a steady turn
  (beta_dot = 0, p ~ 0) is held at r = 0.7231 / 1.6319 phi = 0.44 phi, 59 % of a coordinated turn's
  g cos(theta0) phi / (V0 cos(alpha0)) = 0.75 phi, and the guidance banks further to turn: 1.4-1.9x
  JSBSim's XTE on the shipped maps. The physical row flies within ~13 % RMS of JSBSim but its
  hybrid's modes are roll 7.81 (-27 %), Dutch roll 6.53 / 0.60, spiral 0.46 (+22 %). Correcting only
  the kinematic terms (g cos(theta0) / V0, p sin(alpha0) - r cos(alpha0), the Euler phi row
  phi_dot = p + tan(theta0) r) holds neither target (roll -26..-30 %, Dutch-roll damping +0.24..+0.27;
  the identified row's aerodynamic side force on r is what its modes need): "physical" stays the
  default, chosen for the closed loop a campaign judges.

Implementation: one compiled kernel (_advance, numba @njit) advances one aircraft's state vector
(layout S_*) by a step; LinearPlant calls it for one aircraft and LinearPlantBatch for N aircraft in
lockstep (Monte-Carlo), so both run the same arithmetic. Without numba the kernel runs as plain
Python with the same results, ~25x slower (~50 us per 20 ms step here).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import scipy.linalg
import yaml

from skyscout.gnc.state import AircraftState, SurfaceCmd, frozen_maker
from skyscout.sim.core import resources
from skyscout.sim.core.plant import N_OUT, AirSample, InitialCondition, row_state

try:
    from numba import njit
except ImportError:  # the same kernel as plain Python: the same numbers, ~25x slower per step
    def njit(*args, **kwargs):
        return args[0] if args and callable(args[0]) else (lambda f: f)

_IDENTIFIED_YAML = resources.identified_model_path()
SIDESLIP_ROWS = ("physical", "identified")  # LinearPlant(sideslip_row=...): module docstring
PHYSICAL_SIDESLIP_KEY = "physical_sideslip_row"  # the identified.yaml section of the physical row
REGENERATE_CMD = "python -m skyscout.sim.model_id.refit --write"  # writes that section (and jsbsim_trim)
_G_MPS2 = 9.80665  # standard gravity; the identified X_theta = -9.7545 is the model's own value
_TWO_PI = 2.0 * math.pi
_make_state = frozen_maker(AircraftState)  # AircraftState(...) positionally, ~2.5x faster
_AIRCRAFT_XML = resources.aircraft_dir() / "skyscout.xml"  # the aircraft's lift line and stall angle

# State vector of one aircraft (float64): the linear states, navigation, the air seen last, the
# trim it flies about. Kept in one array so the kernel and the batch share one layout.
S_XLON = 0  # 0..3: V - V0 [m/s], alpha - alpha0 [rad], theta - theta0 [rad], theta_dot [rad/s]
S_XLAT = 4  # 4..7: beta [rad], phi [rad], p [rad/s], r [rad/s]
S_PSI, S_N, S_E, S_ALT, S_T = 8, 9, 10, 11, 12  # heading (unwrapped) [rad], north, east, alt [m], t [s]
S_VG = 13  # 13..15: ground velocity NED at the end of the last step [m/s]
S_PSID = 16  # heading rate at the end of the last step [rad/s]
S_W = 17  # 17..19: air velocity NED seen at the last step [m/s]
S_WSEEN = 20  # 1.0 once a step has seen the air (the first air is the trim air)
S_V0, S_ALPHA0, S_THETA0, S_THR0, S_EL0 = 21, 22, 23, 24, 25  # trim: V0, alpha0, theta0, throttle, elevator
N_S = 26
# Outputs of a step: a batch's state rows (sim.core.plant.OUT_COLUMNS, N_OUT).


# Per process, so that every plant of a campaign worker or a test session shares them: the
# parsed model file (by path, size and mtime) and the discretisations (by matrices and dt). A
# scipy expm pair costs ~1-20 ms (a few thousand 20 ms steps) on a loaded machine.
_MODEL_CACHE: dict[tuple, dict] = {}
_ZOH_CACHE: dict[tuple, tuple] = {}


def _load_model(path: Path) -> dict:
    st = path.stat()
    key = (str(path.resolve()), st.st_size, st.st_mtime_ns)
    model = _MODEL_CACHE.get(key)
    if model is None:
        with open(path, encoding="utf-8") as f:
            model = yaml.safe_load(f)
        _MODEL_CACHE[key] = model
    return model


def _aero_properties(path: Path) -> dict[str, float]:
    """The skyscout/aero/* constants of an aircraft file (<property value="v">skyscout/aero/NAME</property>)."""
    key = ("aero", str(path.resolve()), path.stat().st_mtime_ns)
    props = _MODEL_CACHE.get(key)
    if props is None:
        root = ElementTree.parse(path).getroot()
        props = {el.text.strip().rsplit("/", 1)[1]: float(el.get("value")) for el in root.iter("property")
                 if el.get("value") is not None and (el.text or "").strip().startswith("skyscout/aero/")}
        _MODEL_CACHE[key] = props
    return props


def one_g_stall_airspeed_mps(model: dict, aero: dict[str, float]) -> float:
    """1 g stall speed [m/s] of the aircraft the surrogate stands for (module docstring, Stall): the
    fitted JSBSim aircraft's measured one (identified.yaml jsbsim_trim.stall_airspeed_mps, written by
    sim.model_id.refit), or for a model without it the fitted trim of model (trim.airspeed_mps,
    jsbsim_trim alpha_rad and elevator_rad) on the attached lift line of aero (skyscout.xml: CL0, CLa,
    CLde, alpha_stall_rad)."""
    jt = model["jsbsim_trim"]
    if "stall_airspeed_mps" in jt:
        return float(jt["stall_airspeed_mps"])
    v_trim, de = float(model["trim"]["airspeed_mps"]), float(jt["elevator_rad"])
    cl_trim = aero["CL0"] + aero["CLa"] * float(jt["alpha_rad"]) + aero["CLde"] * de
    cl_stall = aero["CL0"] + aero["CLa"] * aero["alpha_stall_rad"] + aero["CLde"] * de
    return v_trim * math.sqrt(cl_trim / cl_stall)


def sideslip_equation(model: dict, sideslip_row: str, source: str | Path = "model") -> tuple[np.ndarray, np.ndarray]:
    """The beta_dot row the surrogate flies: (A row over [beta, phi, p, r] [1/s], B row over
    [aileron (thesis sign), rudder] [1/s per rad]), thesis input units as the lateral B.

    sideslip_row: "physical" (model's physical_sideslip_row section) or "identified" (row 0 of the
    model's lateral A and B). source names the model in error messages."""
    if sideslip_row == "identified":
        return (np.array(model["lateral"]["A"][0], dtype=float), np.array(model["lateral"]["B"][0], dtype=float))
    if sideslip_row != "physical":
        raise ValueError(f"sideslip_row must be one of {', '.join(SIDESLIP_ROWS)} (got {sideslip_row!r})")
    sec = model.get(PHYSICAL_SIDESLIP_KEY)
    if not isinstance(sec, dict) or "A" not in sec or "B" not in sec:
        raise ValueError(f"{source}: no {PHYSICAL_SIDESLIP_KEY} section (the beta_dot row of the fitted JSBSim "
                         f"Skyscout's linearisation, which LinearPlant flies by default); regenerate it with "
                         f"`{REGENERATE_CMD}`, or pass sideslip_row='identified'")
    a, b = np.array(sec["A"], dtype=float), np.array(sec["B"], dtype=float)
    if a.shape != (4,) or b.shape != (2,) or not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise ValueError(f"{source}: {PHYSICAL_SIDESLIP_KEY} needs A: 4 and B: 2 finite numbers "
                         f"(got A {sec['A']!r}, B {sec['B']!r}); regenerate it with `{REGENERATE_CMD}`")
    return a, b


def surrogate_matrices(sideslip_row: str = "physical", model_path: str | Path | None = None,
                       model: dict | None = None) -> dict:
    """The continuous linear model LinearPlant(model_path/model, sideslip_row=...) flies, in the
    identified model's states and thesis input units: {"A_long": (4, 4) over [V, alpha, theta, q],
    "B_long": (4, 2) per [throttle gf, elevator rad], "A_lat": (4, 4) over [beta, phi, p, r],
    "B_lat": (4, 2) per [aileron (thesis sign), rudder] rad, "sideslip_row": ...}. Its modes are
    sim.model_id.fit.modes(A_long, A_lat) (benchmarks/surrogate.py prints them against the
    identified model's). Raises ValueError as LinearPlant does."""
    source: str | Path = "model"
    if model is None:
        source = Path(model_path) if model_path is not None else _IDENTIFIED_YAML
        model = _load_model(Path(source))
    a_lat = np.array(model["lateral"]["A"], dtype=float)
    b_lat = np.array(model["lateral"]["B"], dtype=float)
    a_lat[0], b_lat[0] = sideslip_equation(model, sideslip_row, source)
    return {"A_long": np.array(model["longitudinal"]["A"], dtype=float),
            "B_long": np.array(model["longitudinal"]["B"], dtype=float),
            "A_lat": a_lat, "B_lat": b_lat, "sideslip_row": sideslip_row}


def _zoh(a: np.ndarray, b: np.ndarray, dt_s: float) -> tuple[tuple[float, ...], ...]:
    """Zero-order-hold discretisation as rows [Ad | Bd] of plain floats."""
    n, m = b.shape
    big = np.zeros((n + m, n + m))
    big[:n, :n] = a
    big[:n, n:] = b
    e = scipy.linalg.expm(big * dt_s)
    return tuple(tuple(float(v) for v in row) for row in np.hstack([e[:n, :n], e[:n, n:]]))


@njit(cache=True)
def _outputs(s, vd, ad, bd, out):
    """Write the AircraftState values of state s into out (OUT_COLUMNS), with the continuous
    derivatives V_dot, alpha_dot, beta_dot for the specific force. Also stores the ground velocity
    (air seen last included) and the heading rate of s."""
    x0, x1, x2, x3 = s[0], s[1], s[2], s[3]
    y0, y1, y2, y3 = s[4], s[5], s[6], s[7]
    v = s[S_V0] + x0
    alpha = s[S_ALPHA0] + x1
    theta = s[S_THETA0] + x2
    psi = s[S_PSI]
    cf, sf = math.cos(y1), math.sin(y1)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    ca, sa = math.cos(alpha), math.sin(alpha)
    cb, sb = math.cos(y0), math.sin(y0)
    u_b = v * ca * cb
    v_b = v * sb
    w_b = v * sa * cb
    r00, r01, r02 = ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp
    r10, r11, r12 = ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp
    r20, r21, r22 = -st, sf * ct, cf * ct
    vgn = r00 * u_b + r01 * v_b + r02 * w_b + s[S_W]
    vge = r10 * u_b + r11 * v_b + r12 * w_b + s[S_W + 1]
    vgd = r20 * u_b + r21 * v_b + r22 * w_b + s[S_W + 2]
    s[S_VG], s[S_VG + 1], s[S_VG + 2] = vgn, vge, vgd
    s[S_PSID] = (y3 + x3 * sf) / (ct * cf)
    qb = (x3 + y3 * sf) / cf  # body pitch rate (module docstring: turn kinematics)
    wpsi = np.fmod(psi + math.pi, _TWO_PI)  # C fmod, as math.fmod (which numba lacks)
    if wpsi < 0.0:
        wpsi += _TWO_PI
    out[0], out[1], out[2] = s[S_N], s[S_E], -s[S_ALT]
    out[3], out[4], out[5] = vgn, vge, vgd
    out[6], out[7], out[8] = y1, theta, wpsi - math.pi
    out[9], out[10], out[11] = y2, qb, y3
    out[12] = vd * ca * cb - v * sa * cb * ad - v * ca * sb * bd + qb * w_b - y3 * v_b - _G_MPS2 * r20
    out[13] = vd * sb + v * cb * bd + y3 * u_b - y2 * w_b - _G_MPS2 * r21
    out[14] = vd * sa * cb + v * ca * cb * ad - v * sa * sb * bd + y2 * v_b - qb * u_b - _G_MPS2 * r22
    out[15], out[16], out[17], out[18] = v, alpha, y0, s[S_T]
    # the twelve AircraftState.floats, then t_s, airspeed, alpha, beta
    return (out[0], out[1], out[2], vgn, vge, vgd, y1, theta, out[8], y2, qb, y3, s[S_T], v, alpha, y0)


@njit(cache=True)
def _observe(s, c, out):
    """Outputs of s at rest (inputs at trim, no air rates): c holds the continuous V, alpha, beta
    rows over z = [x_lon, x_lat] (3 x 8)."""
    d = np.zeros(3)
    for j in range(3):
        acc = 0.0
        for i in range(8):
            acc += c[j, i] * s[i]
        d[j] = acc
    return _outputs(s, d[0], d[1], d[2], out)


@njit(cache=True)
def _inject_wind_change(s, dwn, dwe, dwd):
    """Keep the inertial velocity continuous across a change of the air velocity by dw [m/s, NED]:
    v_rel_frd -= frd_from_ned dw, then V, alpha, beta from it (module docstring: wind)."""
    v = s[S_V0] + s[0]
    alpha = s[S_ALPHA0] + s[1]
    theta = s[S_THETA0] + s[2]
    beta, phi, psi = s[4], s[5], s[S_PSI]
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    cb = math.cos(beta)
    u_b = v * math.cos(alpha) * cb
    v_b = v * math.sin(beta)
    w_b = v * math.sin(alpha) * cb
    u_b -= ct * cp * dwn + ct * sp * dwe - st * dwd
    v_b -= (sf * st * cp - cf * sp) * dwn + (sf * st * sp + cf * cp) * dwe + sf * ct * dwd
    w_b -= (cf * st * cp + sf * sp) * dwn + (cf * st * sp - sf * cp) * dwe + cf * ct * dwd
    v = math.sqrt(u_b * u_b + v_b * v_b + w_b * w_b)
    s[0] = v - s[S_V0]
    s[1] = math.atan2(w_b, u_b) - s[S_ALPHA0]
    s[4] = math.asin(v_b / v) if v > 0.0 else 0.0


@njit(cache=True)
def _advance(s, m, thr, el, ai, ru, w, o, n_sub, h, out):
    """Advance one aircraft's state s (S_*) by n_sub sub-steps of h [s] holding the commands
    (project units: throttle_norm, elevator, aileron, rudder [rad]) and the air (w: velocity NED
    [m/s], o: body rates [rad/s]); m is the (11, 15) sub-step matrix (LinearPlant._step_matrix).
    Writes the state's outputs into out (OUT_COLUMNS; out[0:11] is scratch until then) and returns
    them as floats: the twelve of AircraftState.floats, then t_s, airspeed_mps, alpha_rad, beta_rad."""
    wn, we, wd = w[0], w[1], w[2]
    pa, qa, ra = o[0], o[1], o[2]
    if s[S_WSEEN] == 0.0:  # the first air seen is the trim air: drift, no perturbation
        s[S_W], s[S_W + 1], s[S_W + 2], s[S_WSEEN] = wn, we, wd, 1.0
        s[S_VG] += wn
        s[S_VG + 1] += we
        s[S_VG + 2] += wd
    elif wn != s[S_W] or we != s[S_W + 1] or wd != s[S_W + 2]:
        _inject_wind_change(s, wn - s[S_W], we - s[S_W + 1], wd - s[S_W + 2])
        s[S_W], s[S_W + 1], s[S_W + 2] = wn, we, wd
    # Throttle saturates physically at [0, 1]; the surfaces are taken as commanded.
    thr = (0.0 if thr < 0.0 else (1.0 if thr > 1.0 else thr)) - s[S_THR0]
    el = el - s[S_EL0]
    x0, x1, x2, x3 = s[0], s[1], s[2], s[3]
    y0, y1, y2, y3 = s[4], s[5], s[6], s[7]
    v0, alpha0, theta0 = s[S_V0], s[S_ALPHA0], s[S_THETA0]
    psi, pn, pe, alt = s[S_PSI], s[S_N], s[S_E], s[S_ALT]
    vg0n, vg0e, vg0d, psid0 = s[S_VG], s[S_VG + 1], s[S_VG + 2], s[S_PSID]
    half = 0.5 * h
    vd = ad = bd = 0.0
    for _ in range(n_sub):
        for j in range(11):
            out[j] = (m[j, 0] * x0 + m[j, 1] * x1 + m[j, 2] * x2 + m[j, 3] * x3
                      + m[j, 4] * y0 + m[j, 5] * y1 + m[j, 6] * y2 + m[j, 7] * y3
                      + m[j, 8] * thr + m[j, 9] * el + m[j, 10] * qa
                      + m[j, 11] * ai + m[j, 12] * ru + m[j, 13] * pa + m[j, 14] * ra)
        x0, x1, x2, x3 = out[0], out[1], out[2], out[3]
        y0, y1, y2, y3 = out[4], out[5], out[6], out[7]
        vd, ad, bd = out[8], out[9], out[10]
        # kinematics at the end of the sub-step (psi_dot needs no psi, so the trapezoid closes)
        v = v0 + x0
        alpha = alpha0 + x1
        theta = theta0 + x2
        cf, sf = math.cos(y1), math.sin(y1)
        ct, st = math.cos(theta), math.sin(theta)
        psid1 = (y3 + x3 * sf) / (ct * cf)
        psi += half * (psid0 + psid1)
        cp, sp = math.cos(psi), math.sin(psi)
        cb = math.cos(y0)
        u_b = v * math.cos(alpha) * cb
        v_b = v * math.sin(y0)
        w_b = v * math.sin(alpha) * cb
        vg1n = ct * cp * u_b + (sf * st * cp - cf * sp) * v_b + (cf * st * cp + sf * sp) * w_b + wn
        vg1e = ct * sp * u_b + (sf * st * sp + cf * cp) * v_b + (cf * st * sp - sf * cp) * w_b + we
        vg1d = -st * u_b + sf * ct * v_b + cf * ct * w_b + wd
        pn += half * (vg0n + vg1n)
        pe += half * (vg0e + vg1e)
        alt -= half * (vg0d + vg1d)
        vg0n, vg0e, vg0d, psid0 = vg1n, vg1e, vg1d, psid1
    s[0], s[1], s[2], s[3] = x0, x1, x2, x3
    s[4], s[5], s[6], s[7] = y0, y1, y2, y3
    s[S_PSI], s[S_N], s[S_E], s[S_ALT] = psi, pn, pe, alt
    s[S_T] += n_sub * h
    return _outputs(s, vd, ad, bd, out)


@njit(cache=True)
def _advance_batch(s, m, cmd, air_vel, air_omega, n_sub, h, out):
    """_advance for every row: s (N, N_S), cmd (N, 4) [aileron, elevator, rudder, throttle] as
    SurfaceCmd, air_vel/air_omega (N, 3), out (N, N_OUT)."""
    for i in range(s.shape[0]):
        _advance(s[i], m, cmd[i, 3], cmd[i, 1], cmd[i, 0], cmd[i, 2], air_vel[i], air_omega[i], n_sub, h, out[i])


@njit(cache=True)
def _advance_rows(s, rows, m, cmd, air_vel, air_omega, n_sub, h, out):
    """_advance_batch for the rows listed in rows (int64) only; the others are left as they are."""
    for j in range(rows.shape[0]):
        i = rows[j]
        _advance(s[i], m, cmd[i, 3], cmd[i, 1], cmd[i, 0], cmd[i, 2], air_vel[i], air_omega[i], n_sub, h, out[i])


class LinearPlant:
    """Identified linear Skyscout model with navigation kinematics; implements sim.core.plant.Plant.

    model_path: identified.yaml (default: aircraft/skyscout/identified.yaml of this repository);
      or model: the same document as a dict (e.g. sim.model_id.fidelity.jsbsim_linearised_model()).
    sideslip_row: "physical" (default: the beta_dot row of the fitted rigid-body model, the
      model's physical_sideslip_row) or "identified" (the thesis's row exactly); module docstring.
    trim_alpha_rad: angle of attack of the trim [rad]; the identified model gives perturbations
      only, so the absolute alpha (and theta = alpha, level flight) is this value.
    trim_throttle_norm, trim_elevator_rad: the commands trim_cmd() reports; inputs are applied as
      perturbations about them.
    The defaults are the JSBSim Skyscout's trim at 13 m/s, 100 m as identified.yaml's jsbsim_trim
    records it, so both plants report the same absolute attitude and command levels.
    max_step_s [s]: longest internal step (the linear part is exact for any step; this bounds the
      navigation integration error).
    stall_airspeed_mps [m/s]: the airspeed below which the flight ends envelope (the loop reads
      it); default the 1 g stall speed of the JSBSim Skyscout (module
      docstring: one_g_stall_airspeed_mps), or 0 (no stall) for a model without a fitted trim."""

    name = "linear"

    def __init__(self, model_path: str | Path | None = None, trim_alpha_rad: float | None = None,
                 trim_throttle_norm: float | None = None, trim_elevator_rad: float | None = None,
                 max_step_s: float = 0.02, model: dict | None = None, sideslip_row: str = "physical",
                 stall_airspeed_mps: float | None = None):
        path = Path(model_path) if model_path is not None else _IDENTIFIED_YAML
        if model is None:
            model = _load_model(path)  # read only: shared by the plants of this process
        else:
            path = "model"
        # Trim levels default to the fitted JSBSim Skyscout's (identified.yaml jsbsim_trim, kept
        # current by `python -m skyscout.sim.model_id.refit --write`), so both plants agree on absolute levels.
        jt = model.get("jsbsim_trim", {})
        trim_alpha_rad = float(jt.get("alpha_rad", 0.0)) if trim_alpha_rad is None else trim_alpha_rad
        trim_throttle_norm = float(jt.get("throttle_norm", 0.4)) if trim_throttle_norm is None else trim_throttle_norm
        trim_elevator_rad = float(jt.get("elevator_rad", 0.0)) if trim_elevator_rad is None else trim_elevator_rad
        sign = model["input_sign_to_project"]
        gf_per_norm = float(model["throttle_gf_per_norm"])
        a_lon = np.array(model["longitudinal"]["A"], dtype=float)
        b_lon = np.array(model["longitudinal"]["B"], dtype=float)
        a_lat = np.array(model["lateral"]["A"], dtype=float)
        b_lat = np.array(model["lateral"]["B"], dtype=float)
        if a_lon.shape != (4, 4) or b_lon.shape != (4, 2) or a_lat.shape != (4, 4) or b_lat.shape != (4, 2):
            raise ValueError(f"{path}: expected 4x4 A and 4x2 B matrices")
        a_lat[0], b_lat[0] = sideslip_equation(model, sideslip_row, path)
        self.sideslip_row = sideslip_row
        # Inputs in project units: throttle_norm perturbation, elevator, aileron, rudder [rad],
        # then the air's body rates [rad/s] through the damping columns of the moment rows.
        bl = np.zeros((4, 3))
        bl[:, 0] = b_lon[:, 0] * float(sign["throttle"]) * gf_per_norm
        bl[:, 1] = b_lon[:, 1] * float(sign["elevator"])
        bl[3, 2] = -a_lon[3, 3]
        bt = np.zeros((4, 4))
        bt[:, 0] = b_lat[:, 0] * float(sign["aileron"])
        bt[:, 1] = b_lat[:, 1] * float(sign["rudder"])
        bt[2:, 2] = -a_lat[2:, 2]
        bt[2:, 3] = -a_lat[2:, 3]
        self.a_lon, self.b_lon, self.a_lat, self.b_lat = a_lon, bl, a_lat, bt
        # continuous V, alpha, beta rows over [x_lon, x_lat] (the specific force at rest)
        self._cont = np.zeros((3, 8))
        self._cont[0:2, 0:4] = a_lon[0:2]
        self._cont[2, 4:8] = a_lat[0]
        self._zoh_cache: dict[float, tuple] = {}
        self._step_cache: dict[float, np.ndarray] = {}
        self.trim_alpha_rad = float(trim_alpha_rad)
        self.trim_throttle_norm = float(trim_throttle_norm)
        self.trim_elevator_rad = float(trim_elevator_rad)
        self.max_step_s = float(max_step_s)
        if stall_airspeed_mps is None:
            stall_airspeed_mps = (one_g_stall_airspeed_mps(model, _aero_properties(_AIRCRAFT_XML))
                                  if "jsbsim_trim" in model else 0.0)
        self.stall_airspeed_mps = float(stall_airspeed_mps)
        self._dt_s = None  # the dt of the last step and its (matrix, sub-steps, sub-step)
        self._s = None
        _warm_up(self)


    def discrete(self, dt_s: float) -> tuple:
        """(lon rows [Ad|Bd], lat rows [Ad|Bd]) for a step of dt_s [s], cached per dt."""
        d = self._zoh_cache.get(dt_s)
        if d is None:
            key = (self.a_lon.tobytes(), self.b_lon.tobytes(), self.a_lat.tobytes(), self.b_lat.tobytes(), dt_s)
            d = _ZOH_CACHE.get(key)
            if d is None:
                d = (_zoh(self.a_lon, self.b_lon, dt_s), _zoh(self.a_lat, self.b_lat, dt_s))
                _ZOH_CACHE[key] = d
            self._zoh_cache[dt_s] = d
        return d

    def _step_matrix(self, dt_s: float) -> np.ndarray:
        """The one (11, 15) matrix of a sub-step: z = [x_lon, x_lat, u_lon, u_lat] (4+4+3+4) maps to
        [x_lon', x_lat', V_dot', alpha_dot', beta_dot'], the last three being the continuous
        derivatives at the END of the step: A x' + B u = (A Ad) x + (A Bd + B) u."""
        m = self._step_cache.get(dt_s)
        if m is None:
            lon, lat = (np.array(r) for r in self.discrete(dt_s))
            m = np.zeros((11, 15))
            m[0:4, 0:4], m[0:4, 8:11] = lon[:, :4], lon[:, 4:]
            m[4:8, 4:8], m[4:8, 11:15] = lat[:, :4], lat[:, 4:]
            m[8:10, 0:4] = self.a_lon[0:2] @ lon[:, :4]
            m[8:10, 8:11] = self.a_lon[0:2] @ lon[:, 4:] + self.b_lon[0:2]
            m[10, 4:8] = self.a_lat[0] @ lat[:, :4]
            m[10, 11:15] = self.a_lat[0] @ lat[:, 4:] + self.b_lat[0]
            self._step_cache[dt_s] = m
        return m

    def _plan_step(self, dt_s: float) -> tuple:
        """(sub-step matrix, number of sub-steps, sub-step [s]) for a step of dt_s [s]."""
        if not dt_s > 0.0:
            raise ValueError(f"dt_s must be positive (got {dt_s!r})")
        n_sub = 1 if dt_s <= self.max_step_s else math.ceil(dt_s / self.max_step_s - 1e-9)
        h = dt_s / n_sub
        return self._step_matrix(h), n_sub, h

    def trim_cmd(self) -> SurfaceCmd:
        return SurfaceCmd(0.0, self.trim_elevator_rad, 0.0, self.trim_throttle_norm)

    def _initial_vector(self, ic: InitialCondition) -> np.ndarray:
        if not (ic.airspeed_mps > 0.0 and math.isfinite(ic.airspeed_mps)):
            raise ValueError(f"airspeed_mps must be positive (got {ic.airspeed_mps!r})")
        s = np.zeros(N_S)
        s[S_XLAT + 1] = float(ic.roll_rad)
        s[S_PSI] = float(ic.heading_rad)
        s[S_N], s[S_E] = float(ic.pos_ne_m[0]), float(ic.pos_ne_m[1])
        s[S_ALT] = float(ic.alt_m)
        s[S_V0] = float(ic.airspeed_mps)
        s[S_ALPHA0] = s[S_THETA0] = self.trim_alpha_rad  # level flight: gamma = 0
        s[S_THR0], s[S_EL0] = self.trim_throttle_norm, self.trim_elevator_rad
        return s

    def reset(self, ic: InitialCondition) -> AircraftState:
        """Trim wings-level at ic's airspeed, altitude and heading (ic.roll_rad is an initial bank,
        not a trim: the model needs aileron to hold it)."""
        s = self._initial_vector(ic)
        out = np.empty(N_OUT)
        r = _observe(s, self._cont, out)
        self._s = s
        return _make_state(r[12], out[0:3], out[3:6], out[6:9], out[9:12], r[13], r[14], r[15], out[12:15], r[:12])

    def step(self, cmd: SurfaceCmd, air: AirSample, dt_s: float) -> AircraftState:
        """Advance by dt_s [s] holding cmd and air (in sub-steps of at most max_step_s)."""
        if dt_s != self._dt_s:
            self._plan = self._plan_step(dt_s)
            self._dt_s = dt_s
        if self._s is None:
            raise RuntimeError("LinearPlant.step before reset")
        m, n_sub, h = self._plan
        out = np.empty(N_OUT)
        r = _advance(self._s, m, cmd.throttle_norm, cmd.elevator_rad, cmd.aileron_rad, cmd.rudder_rad,
                     air.vel_ned_mps, air.omega_frd_radps, n_sub, h, out)
        # the state's arrays are views of this step's own out
        return _make_state(r[12], out[0:3], out[3:6], out[6:9], out[9:12], r[13], r[14], r[15], out[12:15], r[:12])


_WARM = False


def _warm_up(plant: LinearPlant) -> None:
    """Once per process, from the constructor (before a flight's clock starts): load the compiled
    kernels from numba's cache and discretise the model for the full step (scipy's first expm),
    so the first reset() and step() of a process cost what later ones do."""
    global _WARM
    m = plant._step_matrix(plant.max_step_s)  # per plant, from the per-process _ZOH_CACHE after the first
    if _WARM:
        return
    s = np.zeros(N_S)
    s[S_V0] = 13.0
    out = np.empty(N_OUT)
    _observe(s, plant._cont, out)
    air = np.zeros(3)
    air.flags.writeable = False  # as an AirSample's arrays are: the signature flights call
    _advance(s, m, 0.0, 0.0, 0.0, 0.0, air, air, 1, plant.max_step_s, out)
    _WARM = True


class LinearPlantBatch:
    """N identified-model aircraft stepped in lockstep (Monte-Carlo), each exactly as one
    LinearPlant with the same arguments (sideslip_row included): the same kernel (_advance) runs
    over the rows.

    reset(ics) trims one aircraft per InitialCondition; step(cmd, air_vel_ned_mps,
    air_omega_frd_radps, dt_s) takes (N, 4) commands [aileron_rad, elevator_rad, rudder_rad,
    throttle_norm] (SurfaceCmd order) and the (N, 3) air velocity NED [m/s] and body rates [rad/s]
    (None: calm), and returns a new (N, N_OUT) array of OUT_COLUMNS; state(out, i) is aircraft i's
    AircraftState. step(..., rows=r, out=o) steps only the aircraft r (an int sequence; the others
    keep their state: flights that ended leave a lockstep batch so) and writes their rows of o."""

    name = "linear-batch"

    def __init__(self, model_path: str | Path | None = None, sideslip_row: str = "physical", **kwargs):
        self._one = LinearPlant(model_path, sideslip_row=sideslip_row, **kwargs)
        self.sideslip_row = sideslip_row
        self.stall_airspeed_mps = self._one.stall_airspeed_mps  # every aircraft's (aircraft(i) is the loop's source)
        self._dt_s = None
        self._s = None

    def aircraft(self, i: int) -> LinearPlant:
        """Aircraft i's plant for its trim and stall speed: one LinearPlant stands for all of them."""
        return self._one

    @property
    def n(self) -> int:
        return 0 if self._s is None else self._s.shape[0]

    def reset(self, ics: Sequence[InitialCondition]) -> np.ndarray:
        s = np.array([self._one._initial_vector(ic) for ic in ics], dtype=float).reshape(-1, N_S)
        out = np.empty((s.shape[0], N_OUT))
        for i in range(s.shape[0]):
            _observe(s[i], self._one._cont, out[i])
        self._s = s
        return out

    def step(self, cmd: np.ndarray, air_vel_ned_mps: np.ndarray | None, air_omega_frd_radps: np.ndarray | None,
             dt_s: float, rows: Sequence[int] | np.ndarray | None = None, out: np.ndarray | None = None) -> np.ndarray:
        if self._s is None:
            raise RuntimeError("LinearPlantBatch.step before reset")
        _, m, n_sub, h = self.step_arrays(dt_s)
        n = self._s.shape[0]
        shape = (n, 3)
        cmd = np.ascontiguousarray(cmd, dtype=float)
        if cmd.shape != (n, 4):
            raise ValueError(f"cmd must be ({n}, 4) (got {cmd.shape})")
        air_vel = np.zeros(shape) if air_vel_ned_mps is None else np.ascontiguousarray(air_vel_ned_mps, dtype=float)
        air_omega = (np.zeros(shape) if air_omega_frd_radps is None
                     else np.ascontiguousarray(air_omega_frd_radps, dtype=float))
        if air_vel.shape != shape or air_omega.shape != shape:
            raise ValueError(f"air arrays must be ({n}, 3)")
        if out is None:
            out = np.empty((n, N_OUT))
        elif out.shape != (n, N_OUT) or out.dtype != np.float64 or not out.flags.c_contiguous:
            raise ValueError(f"out must be a C-contiguous float64 ({n}, {N_OUT}) array")
        if rows is None:
            _advance_batch(self._s, m, cmd, air_vel, air_omega, n_sub, h, out)
        else:
            rows = np.asarray(rows, dtype=np.int64)
            if rows.size and not (0 <= rows.min() and rows.max() < n):
                raise ValueError(f"rows must be in 0..{n - 1}")
            _advance_rows(self._s, rows, m, cmd, air_vel, air_omega, n_sub, h, out)
        return out

    def step_arrays(self, dt_s: float) -> tuple:
        """What step(..., rows=r, out=o) hands _advance_rows for dt_s, for a caller that runs that
        kernel in its own compiled loop: (the state array, the step matrix, sub-steps, sub-step [s])."""
        if self._s is None:
            raise RuntimeError("LinearPlantBatch.step_arrays before reset")
        if dt_s != self._dt_s:
            self._plan = self._one._plan_step(dt_s)
            self._dt_s = dt_s
        m, n_sub, h = self._plan
        return self._s, m, n_sub, h

    state = staticmethod(row_state)  # aircraft i's AircraftState from a step's (or reset's) rows
