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
  the Euler singularity; the flight envelope (sim.plant.Envelope) ends a run at 80 deg.

  Navigation: ground velocity v_ned = ned_from_frd(phi, theta, psi) v_rel_frd + w with
  v_rel_frd = V (cos a cos b, sin b, sin a cos b), so the altitude rate is V sin(theta - alpha)
  when wings level (the flight-path angle) and the track is the heading plus the sideslip.
  Heading and position are integrated with the trapezoidal rule over each step (at most
  max_step_s, so the error is O(V omega^2 dt^3), below a micrometre per step at 50 Hz).

  Specific force (accelerometer) in FRD: f = d(v_rel_frd)/dt + omega x v_rel_frd - frd_from_ned g,
  with the derivatives from the continuous model at the end of the step.
"""

from __future__ import annotations

import math
import operator
from pathlib import Path

import numpy as np
import scipy.linalg
import yaml

from gnc.fcc import frozen_maker
from gnc.state import AircraftState, SurfaceCmd
from sim.plant import AirSample, InitialCondition

_IDENTIFIED_YAML = Path(__file__).resolve().parent.parent / "aircraft" / "skyscout" / "identified.yaml"
_G_MPS2 = 9.80665  # standard gravity; the identified X_theta = -9.7545 is the model's own value
_TWO_PI = 2.0 * math.pi
_make_state = frozen_maker(AircraftState)  # AircraftState(...) positionally, ~2.5x faster


def _zoh(a: np.ndarray, b: np.ndarray, dt_s: float) -> tuple[tuple[tuple[float, ...], ...], ...]:
    """Zero-order-hold discretisation as rows [Ad | Bd] of plain floats."""
    n, m = b.shape
    big = np.zeros((n + m, n + m))
    big[:n, :n] = a
    big[:n, n:] = b
    e = scipy.linalg.expm(big * dt_s)
    return tuple(tuple(float(v) for v in row) for row in np.hstack([e[:n, :n], e[:n, n:]]))


def _rows(a: np.ndarray, b: np.ndarray) -> tuple[tuple[float, ...], ...]:
    return tuple(tuple(float(v) for v in row) for row in np.hstack([a, b]))


def _affine(rows, z):
    """rows @ z for rows of 7 (long) or 8 (lat) floats, plain Python (no numpy per step)."""
    return [sum(map(operator.mul, r, z)) for r in rows]


class LinearPlant:
    """Identified linear Skyscout model with navigation kinematics; implements sim.plant.Plant.

    model_path: identified.yaml (default: aircraft/skyscout/identified.yaml of this repository).
    trim_alpha_rad: angle of attack of the trim [rad]; the identified model gives perturbations
      only, so the absolute alpha (and theta = alpha, level flight) is this value.
    trim_throttle_norm, trim_elevator_rad: the commands trim_cmd() reports; inputs are applied as
      perturbations about them.
    The defaults are the JSBSim Skyscout's trim at 13 m/s, 100 m as identified.yaml's jsbsim_trim
    records it, so both plants report the same absolute attitude and command levels.
    max_step_s [s]: longest internal step (the linear part is exact for any step; this bounds the
      navigation integration error)."""

    name = "linear"

    def __init__(self, model_path: str | Path | None = None, trim_alpha_rad: float | None = None,
                 trim_throttle_norm: float | None = None, trim_elevator_rad: float | None = None,
                 max_step_s: float = 0.02):
        path = Path(model_path) if model_path is not None else _IDENTIFIED_YAML
        with open(path, encoding="utf-8") as f:
            model = yaml.safe_load(f)
        # Trim levels default to the fitted JSBSim Skyscout's (identified.yaml jsbsim_trim, kept
        # current by `python -m sim.fit --write`), so both plants agree on absolute levels.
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
        self._cont_lon = _rows(a_lon, bl)
        self._cont_lat = _rows(a_lat, bt)
        self._zoh_cache: dict[float, tuple] = {}
        self._step_cache: dict[float, np.ndarray] = {}
        self.trim_alpha_rad = float(trim_alpha_rad)
        self.trim_throttle_norm = float(trim_throttle_norm)
        self.trim_elevator_rad = float(trim_elevator_rad)
        self.max_step_s = float(max_step_s)
        self._ready = False

    def discrete(self, dt_s: float) -> tuple:
        """(lon rows [Ad|Bd], lat rows [Ad|Bd]) for a step of dt_s [s], cached per dt."""
        d = self._zoh_cache.get(dt_s)
        if d is None:
            d = (_zoh(self.a_lon, self.b_lon, dt_s), _zoh(self.a_lat, self.b_lat, dt_s))
            self._zoh_cache[dt_s] = d
        return d

    def _step_matrix(self, dt_s: float) -> np.ndarray:
        """The one (11, 15) matrix of a sub-step: z = [x_lon, x_lat, u_lon, u_lat] (4+4+3+4) maps to
        [x_lon', x_lat', V_dot', alpha_dot', beta_dot'], the last three being the continuous
        derivatives at the END of the step: A x' + B u = (A Ad) x + (A Bd + B) u. One numpy product
        per sub-step is ~3x cheaper than the same 105 multiply-adds in Python."""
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

    def trim_cmd(self) -> SurfaceCmd:
        return SurfaceCmd(0.0, self.trim_elevator_rad, 0.0, self.trim_throttle_norm)

    def reset(self, ic: InitialCondition) -> AircraftState:
        """Trim wings-level at ic's airspeed, altitude and heading (ic.roll_rad is an initial bank,
        not a trim: the model needs aileron to hold it)."""
        if not (ic.airspeed_mps > 0.0 and math.isfinite(ic.airspeed_mps)):
            raise ValueError(f"airspeed_mps must be positive (got {ic.airspeed_mps!r})")
        self._v0 = float(ic.airspeed_mps)
        self._alpha0 = self.trim_alpha_rad
        self._theta0 = self.trim_alpha_rad  # level flight: gamma = 0
        self._xlon = [0.0, 0.0, 0.0, 0.0]
        self._xlat = [0.0, float(ic.roll_rad), 0.0, 0.0]
        self._psi = float(ic.heading_rad)
        self._n, self._e = float(ic.pos_ne_m[0]), float(ic.pos_ne_m[1])
        self._alt = float(ic.alt_m)
        self._t = 0.0
        self._w_prev = None
        self._ready = True
        self._refresh_kinematics((0.0, 0.0, 0.0))
        return self._state()

    def _refresh_kinematics(self, w_ned) -> None:
        """Recompute the rotation, air-relative body velocity, ground velocity and psi_dot."""
        dv, da, dth, q = self._xlon
        beta, phi, p, r = self._xlat
        v = self._v0 + dv
        alpha = self._alpha0 + da
        theta = self._theta0 + dth
        cf, sf = math.cos(phi), math.sin(phi)
        ct, st = math.cos(theta), math.sin(theta)
        cp, sp = math.cos(self._psi), math.sin(self._psi)
        rot = ((ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp),
               (ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp),
               (-st, sf * ct, cf * ct))
        cb = math.cos(beta)
        u_b = v * math.cos(alpha) * cb
        v_b = v * math.sin(beta)
        w_b = v * math.sin(alpha) * cb
        self._rot = rot
        self._vrel_frd = (u_b, v_b, w_b)
        self._vg = tuple(rot[i][0] * u_b + rot[i][1] * v_b + rot[i][2] * w_b + w_ned[i] for i in range(3))
        self._psi_dot = (r + q * sf) / (ct * cf)
        self._q_body = (q + r * sf) / cf

    def _inject_wind_change(self, dw) -> None:
        """Keep the inertial velocity continuous across a change dw [m/s, NED] of the air velocity."""
        rot = self._rot
        u_b, v_b, w_b = self._vrel_frd
        u_b -= rot[0][0] * dw[0] + rot[1][0] * dw[1] + rot[2][0] * dw[2]
        v_b -= rot[0][1] * dw[0] + rot[1][1] * dw[1] + rot[2][1] * dw[2]
        w_b -= rot[0][2] * dw[0] + rot[1][2] * dw[1] + rot[2][2] * dw[2]
        v = math.sqrt(u_b * u_b + v_b * v_b + w_b * w_b)
        self._xlon[0] = v - self._v0
        self._xlon[1] = math.atan2(w_b, u_b) - self._alpha0
        self._xlat[0] = math.asin(v_b / v) if v > 0.0 else 0.0
        self._vrel_frd = (u_b, v_b, w_b)

    def step(self, cmd: SurfaceCmd, air: AirSample, dt_s: float) -> AircraftState:
        """Advance by dt_s [s] holding cmd and air (in sub-steps of at most max_step_s).

        Written out in plain floats around one numpy product per sub-step (_step_matrix): it
        runs at 50 Hz in Monte-Carlo campaigns."""
        if not self._ready:
            raise RuntimeError("LinearPlant.step before reset")
        if not dt_s > 0.0:
            raise ValueError(f"dt_s must be positive (got {dt_s!r})")
        w = air.vel_ned_mps.tolist()
        if self._w_prev is None:
            self._w_prev = w
            self._refresh_kinematics(w)
        elif w != self._w_prev:
            wp = self._w_prev
            self._inject_wind_change((w[0] - wp[0], w[1] - wp[1], w[2] - wp[2]))
            self._w_prev = w
        wn, we, wd = w
        p_air, q_air, r_air = air.omega_frd_radps.tolist()
        # Throttle saturates physically at [0, 1]; the surfaces are taken as commanded.
        thr = cmd.throttle_norm
        thr = (0.0 if thr < 0.0 else (1.0 if thr > 1.0 else thr)) - self.trim_throttle_norm
        el = cmd.elevator_rad - self.trim_elevator_rad
        ai, ru = cmd.aileron_rad, cmd.rudder_rad
        n_sub = 1 if dt_s <= self.max_step_s else math.ceil(dt_s / self.max_step_s - 1e-9)
        h = dt_s / n_sub
        dot = self._step_matrix(h).dot
        x0, x1, x2, x3 = self._xlon
        y0, y1, y2, y3 = self._xlat
        v0, alpha0, theta0 = self._v0, self._alpha0, self._theta0
        psi, pn, pe, alt = self._psi, self._n, self._e, self._alt
        vg0n, vg0e, vg0d = self._vg
        psid0 = self._psi_dot
        half = 0.5 * h
        for _ in range(n_sub):
            x0, x1, x2, x3, y0, y1, y2, y3, vd, ad, bd = dot(np.array(
                (x0, x1, x2, x3, y0, y1, y2, y3, thr, el, q_air, ai, ru, p_air, r_air))).tolist()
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
            r00, r01, r02 = ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp
            r10, r11, r12 = ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp
            r20, r21, r22 = -st, sf * ct, cf * ct
            vg1n = r00 * u_b + r01 * v_b + r02 * w_b + wn
            vg1e = r10 * u_b + r11 * v_b + r12 * w_b + we
            vg1d = r20 * u_b + r21 * v_b + r22 * w_b + wd
            pn += half * (vg0n + vg1n)
            pe += half * (vg0e + vg1e)
            alt -= half * (vg0d + vg1d)
            vg0n, vg0e, vg0d, psid0 = vg1n, vg1e, vg1d, psid1
        self._xlon = [x0, x1, x2, x3]
        self._xlat = [y0, y1, y2, y3]
        self._psi, self._n, self._e, self._alt = psi, pn, pe, alt
        self._vg = (vg0n, vg0e, vg0d)
        self._psi_dot = psid0
        self._rot = ((r00, r01, r02), (r10, r11, r12), (r20, r21, r22))
        self._vrel_frd = (u_b, v_b, w_b)
        self._t += dt_s
        qb = (x3 + y3 * sf) / cf  # body pitch rate (module docstring: turn kinematics)
        self._q_body = qb
        # specific force from the continuous model at the end of the step (see module docstring)
        ca, sa, sb = math.cos(alpha), math.sin(alpha), math.sin(y0)
        fx = vd * ca * cb - v * sa * cb * ad - v * ca * sb * bd + qb * w_b - y3 * v_b - _G_MPS2 * r20
        fy = vd * sb + v * cb * bd + y3 * u_b - y2 * w_b - _G_MPS2 * r21
        fz = vd * sa * cb + v * ca * cb * ad - v * sa * sb * bd + y2 * v_b - qb * u_b - _G_MPS2 * r22
        wpsi = math.fmod(psi + math.pi, _TWO_PI)
        wpsi = (wpsi + _TWO_PI if wpsi < 0.0 else wpsi) - math.pi
        buf = np.array((pn, pe, -alt, vg0n, vg0e, vg0d, y1, theta, wpsi, y2, qb, y3, fx, fy, fz))
        return _make_state(self._t, buf[0:3], buf[3:6], buf[6:9], buf[9:12], v, alpha, y0, buf[12:15])

    def _specific_force(self) -> tuple[float, float, float]:
        dv, da, dth, q = self._xlon
        beta, phi, p, r = self._xlat
        u_lon = getattr(self, "_u_lon", (0.0, 0.0, 0.0))
        u_lat = getattr(self, "_u_lat", (0.0, 0.0, 0.0, 0.0))
        vd, ad, _, _ = _affine(self._cont_lon, (*self._xlon, *u_lon))
        bd = _affine(self._cont_lat[:1], (*self._xlat, *u_lat))[0]
        v = self._v0 + dv
        alpha = self._alpha0 + da
        ca, sa, cb, sb = math.cos(alpha), math.sin(alpha), math.cos(beta), math.sin(beta)
        u_b, v_b, w_b = self._vrel_frd
        q = self._q_body
        du = vd * ca * cb - v * sa * cb * ad - v * ca * sb * bd
        dvb = vd * sb + v * cb * bd
        dw = vd * sa * cb + v * ca * cb * ad - v * sa * sb * bd
        g = self._rot[2]
        return (du + q * w_b - r * v_b - _G_MPS2 * g[0],
                dvb + r * u_b - p * w_b - _G_MPS2 * g[1],
                dw + p * v_b - q * u_b - _G_MPS2 * g[2])

    def _state(self) -> AircraftState:
        dv, da, dth, q = self._xlon
        beta, phi, p, r = self._xlat
        psi = math.fmod(self._psi + math.pi, 2.0 * math.pi)
        psi = (psi + 2.0 * math.pi if psi < 0.0 else psi) - math.pi
        return AircraftState(
            t_s=self._t,
            pos_ned_m=np.array((self._n, self._e, -self._alt)),
            vel_ned_mps=np.array(self._vg),
            euler_rad=np.array((phi, self._theta0 + dth, psi)),
            omega_frd_radps=np.array((p, self._q_body, r)),
            airspeed_mps=self._v0 + dv,
            alpha_rad=self._alpha0 + da,
            beta_rad=beta,
            accel_frd_mps2=np.array(self._specific_force()),
        )
