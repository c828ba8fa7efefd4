"""The JSBSim Skyscout as a Plant: trims at the initial condition, steps with commands and air.

Frames: local NED at the scenario origin (flat-earth map of geodetic latitude/longitude about
the origin), body FRD. SI units and radians outside this module; feet, knots and degrees are
converted here only, by the constants below. Every JSBSim property string is in PROPS.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import jsbsim
import numpy as np

from skyscout.gnc.frames import ned_from_frd
from skyscout.gnc.state import AircraftState, SurfaceCmd, frozen_maker
from skyscout.sim.core import resources
from skyscout.sim.core.plant import AirSample, InitialCondition
from skyscout.sim.plants.jsbsim.properties import DEG_RAD, FT_M, LBF_N, PROPS, SLUG_KG, WGS84_A_M, WGS84_E2, open_fdm
from skyscout.sim.plants.jsbsim.trim import TrimTarget, set_ic, stall_speed_1g, trim_fdm

_PI, _TWO_PI = math.pi, 2.0 * math.pi
_fromiter, _FLOAT = np.fromiter, np.float64
_POS, _VEL, _EUL, _OMG, _ACC = (slice(i, i + 3) for i in range(0, 15, 3))  # the state's views of one array
_make_state = frozen_maker(AircraftState)  # AircraftState(...) positionally, ~2.5x faster
_STALL_CACHE: dict[tuple[str, float], float] = {}  # 1 g stall speed by (aircraft root, IC height [ft])

def earth_radii_m(lat_rad: float) -> tuple[float, float]:
    """WGS84 meridian and prime-vertical radii of curvature [m] at geodetic latitude [rad]."""
    s2 = math.sin(lat_rad) ** 2
    den = 1.0 - WGS84_E2 * s2
    return WGS84_A_M * (1.0 - WGS84_E2) / den**1.5, WGS84_A_M / math.sqrt(den)


@dataclass(frozen=True, slots=True)
class LocalMap:
    """Flat-earth map between geodetic latitude/longitude and north/east about the origin.

    Linear in latitude and longitude with the radii at the origin: exact both ways (the plant
    writes and reads positions through the same map), within millimetres of the ellipsoid over
    the project's ~1 km sites."""

    lat0_rad: float
    lon0_rad: float
    m_per_rad_lat: float
    m_per_rad_lon: float

    @staticmethod
    def at(lat_deg: float, lon_deg: float, alt_sl_m: float) -> "LocalMap":
        lat0 = lat_deg * DEG_RAD
        rm, rn = earth_radii_m(lat0)
        return LocalMap(lat0, lon_deg * DEG_RAD, rm + alt_sl_m, (rn + alt_sl_m) * math.cos(lat0))

    def latlon_rad(self, north_m: float, east_m: float) -> tuple[float, float]:
        return self.lat0_rad + north_m / self.m_per_rad_lat, self.lon0_rad + east_m / self.m_per_rad_lon

    def north_east_m(self, lat_rad: float, lon_rad: float) -> tuple[float, float]:
        return (lat_rad - self.lat0_rad) * self.m_per_rad_lat, (lon_rad - self.lon0_rad) * self.m_per_rad_lon


@dataclass(frozen=True, slots=True)
class BuiltinTurbulence:
    """JSBSim's own Dryden turbulence (Milspec form, turb-type 3), for comparison with sim/environment/wind.py.

    Below 1000 ft AGL only w20_mps sets the intensity; severity >= 1 switches it on (it picks
    the high-altitude probability-of-exceedance curve). JSBSim evaluates the altitude above sea
    level, not above ground, so over raised terrain it is too strong (notes/jsbsim.md)."""

    w20_mps: float  # mean wind speed at 20 ft above ground
    severity: int = 3  # Milspec probability-of-exceedance index 1..7
    seed: int = 0  # JSBSim's simulation/randomseed


class JsbsimPlant:
    """The nonlinear Skyscout in JSBSim, behind the Plant protocol of sim/core/plant.py.

    reset() builds a fresh FGFDMExec (2-3 ms), so runs never share hidden state and the same
    initial condition, commands and air give bit-identical trajectories. Air rotation
    (AirSample.omega_frd_radps) acts through the rate derivatives: JSBSim does not let a user
    write its turbulence rates, so the XML subtracts skyscout/air/[pqr]-rad_sec from the body
    rates seen by the aerodynamics (see aircraft/skyscout/skyscout.xml).

    stall_airspeed_mps [m/s] (after reset): the 1 g stall speed at the start height
    (trim.stall_speed_1g), below which sim.core.plant.flight_envelope ends a flight, as it does the
    linear surrogate's: with the propeller the stalled airframe mushes down at ~6 m/s instead of
    departing, so its own attitude limits no longer end such a flight. stall_alpha_rad: the wing's
    stall angle; below the stall speed a flight ends only with alpha at or past it (a gust that
    drops the airspeed for a moment is no stall: a moderate-turbulence campaign run ended at its
    first step so)."""

    name = "jsbsim"

    def __init__(self, dt_s: float = 1.0 / 200.0, aircraft_root: Path | None = None,
                 builtin_turbulence: BuiltinTurbulence | None = None):
        if not (0.0 < dt_s <= 0.02):
            raise ValueError(f"dt_s must be in (0, 0.02] s (got {dt_s})")
        self.dt_s = float(dt_s)
        self.aircraft_root = Path(aircraft_root) if aircraft_root is not None else resources.aircraft_root()
        self.builtin_turbulence = builtin_turbulence
        self._fdm: jsbsim.FGFDMExec | None = None
        self._trim: SurfaceCmd | None = None
        self.stall_airspeed_mps = 0.0  # set by reset()
        self.stall_alpha_rad = math.inf  # set by reset(): the wing's stall angle (skyscout.xml alpha_stall_rad)
        self._state: AircraftState | None = None
        self._ic: InitialCondition | None = None
        self._last_dt_s = -1.0
        self._n_sub = 0

    # --- the Plant protocol -------------------------------------------------------------
    def reset(self, ic: InitialCondition) -> AircraftState:
        """Trim in straight (or, with ic.roll_rad, turning) level flight at ic; return the state."""

        fdm = open_fdm(self.dt_s, self.aircraft_root)
        self._fdm = fdm
        self._ic = ic
        self._map = LocalMap.at(ic.origin_lat_deg, ic.origin_lon_deg, ic.origin_alt_m)
        lat, lon = self._map.latlon_rad(ic.pos_ne_m[0], ic.pos_ne_m[1])
        fdm[PROPS["ic_lat_geod_deg"]] = lat / DEG_RAD
        fdm[PROPS["ic_lon_deg"]] = lon / DEG_RAD
        fdm[PROPS["ic_h_sl_ft"]] = (ic.origin_alt_m + ic.alt_m) / FT_M
        fdm[PROPS["ic_terrain_ft"]] = (ic.origin_alt_m + ic.terrain_alt_m) / FT_M
        if self.builtin_turbulence is not None:
            bt = self.builtin_turbulence
            fdm[PROPS["random_seed"]] = int(bt.seed)
        tp = trim_fdm(fdm, TrimTarget(airspeed_mps=ic.airspeed_mps, heading_rad=ic.heading_rad,
                                      roll_rad=ic.roll_rad))
        self._trim = tp.cmd
        self.stall_airspeed_mps = self._stall_speed_mps(fdm[PROPS["ic_h_sl_ft"]])
        self.stall_alpha_rad = float(fdm[PROPS["aero_coeff_prefix"] + "alpha_stall_rad"])
        fdm[PROPS["set_running"]] = -1
        # starting the engine (FGPropulsion::InitRunning) runs the propeller to its steady state at
        # full throttle: the trim's initial condition and rpm are set again
        set_ic(fdm, tp.state, tp.controls)
        if self.builtin_turbulence is not None:
            bt = self.builtin_turbulence
            fdm[PROPS["turb_type"]] = 3  # Milspec Dryden (the class docs' numbering is off by one)
            fdm[PROPS["turb_w20_fps"]] = bt.w20_mps / FT_M
            fdm[PROPS["turb_severity"]] = int(bt.severity)
        wind = ic.wind_ned_mps
        if any(wind):
            self._start_in_wind(np.asarray(wind, dtype=float))
        self._bind_nodes()
        self._mass_kg = fdm[PROPS["mass_slug"]] * SLUG_KG
        mp = self._map  # the per-step conversions of _read_state, as plain floats
        self._conv = (mp.lat0_rad, mp.m_per_rad_lat, mp.lon0_rad, mp.m_per_rad_lon, ic.origin_alt_m,
                      LBF_N / self._mass_kg)
        self._write_cmd(tp.cmd.aileron_rad, tp.cmd.elevator_rad, tp.cmd.rudder_rad, tp.cmd.throttle_norm)
        self._state = self._read_state()
        self._t_last_s = self._state.t_s  # the time of the last finite state [s] (a NaN state's is one step on)
        if any(wind):
            # vt/alpha/beta are JSBSim outputs of the next run(); until then report the trim's
            self._state = dataclasses.replace(self._state, airspeed_mps=tp.state.airspeed_mps,
                                              alpha_rad=tp.state.alpha_rad, beta_rad=tp.state.beta_rad)
        return self._state

    def _stall_speed_mps(self, h_sl_ft: float) -> float:
        """The 1 g stall speed [m/s] at this height, measured on a separate FDM (the flight's own
        FDM stays exactly as the trim left it, whether or not the value was cached)."""
        key = (str(self.aircraft_root), round(h_sl_ft, 1))
        if key not in _STALL_CACHE:
            f = open_fdm(self.dt_s, self.aircraft_root)
            f[PROPS["ic_h_sl_ft"]] = key[1]
            f[PROPS["ic_lat_geod_deg"]] = self._fdm[PROPS["ic_lat_geod_deg"]]
            _STALL_CACHE[key] = stall_speed_1g(f)[0]
        return _STALL_CACHE[key]

    def _start_in_wind(self, wind_ned_mps: np.ndarray) -> None:
        """Fly the still-air trim in a steady wind: same air-relative state, ground velocity + wind.

        JSBSim's ic/u,v,w-fps are ground-relative and run_ic() clears the atmosphere's wind, so
        the wind's body components are added to the trimmed body velocity, the IC is run again,
        and the wind is written after it (the aerodynamics see it from the first run() on)."""
        fdm = self._fdm
        phi, theta, psi = fdm[PROPS["ic_phi_rad"]], fdm[PROPS["ic_theta_rad"]], fdm[PROPS["ic_psi_rad"]]
        w_frd = ned_from_frd(phi, theta, psi).T @ wind_ned_mps
        for key, dw in zip(("ic_u_fps", "ic_v_fps", "ic_w_fps"), w_frd):
            fdm[PROPS[key]] = fdm[PROPS[key]] + dw / FT_M
        fdm.run_ic()  # the rpm stays the trim's: run_ic() does not step it
        for key, w in zip(("wind_n_fps", "wind_e_fps", "wind_d_fps"), wind_ned_mps):
            fdm[PROPS[key]] = w / FT_M

    def trim_cmd(self) -> SurfaceCmd:
        """The commands that hold the trim found by the last reset()."""
        if self._trim is None:
            raise RuntimeError("trim_cmd() before reset()")
        return self._trim

    def step(self, cmd: SurfaceCmd, air: AirSample, dt_s: float) -> AircraftState:
        """Hold cmd and air for dt_s [s] (a multiple of the plant step) and return the new state.

        air.vel_ned_mps is the total air velocity (toward-direction, NED); air.omega_frd_radps the
        air rotation in body axes. A non-finite command or air sample is never written to JSBSim:
        the step returns a NaN state so sim.core.plant.step_fault reports 'nonfinite' at once. A sample
        is a value (its arrays are not changed after it is made): handed again as the same object,
        as a calm field does every step, it is not written again."""
        if self._fdm is None:
            raise RuntimeError("step() before reset()")
        self._set_dt(dt_s)
        # a calm or steady wind field hands the same sample every step: written once
        air6 = None if air is self._air else (*air.vel_ned_mps.tolist(), *air.omega_frd_radps.tolist())
        v = self._step_floats(cmd.aileron_rad, cmd.elevator_rad, cmd.rudder_rad, cmd.throttle_norm, air6)
        if v is None:
            return self._nan_state(self._t_last_s + dt_s)
        self._air = air
        self._state = self._state_of(v)
        return self._state

    def _step_floats(self, a: float, e: float, r: float, t: float, air6: tuple | None) -> tuple | None:
        """One step (_set_dt's sub-steps) holding the commands (aileron, elevator, rudder [rad],
        throttle 0..1) and, unless None, writing the air first (velocity NED [m/s], rotation in body
        axes [rad/s]); the new state's floats (_state_floats). None, with nothing written to JSBSim,
        when a command or the air is not finite: the caller's state is then NaN at _t_last_s + dt."""
        # a NaN or inf anywhere makes the sum non-finite (inf - inf is NaN): one test per vector
        if not math.isfinite(a + e + r + t):
            return None
        if air6 is not None:
            wn, we, wd, op, oq, or_ = air6
            if not math.isfinite(wn + we + wd + op + oq + or_):
                return None
            self._write_air(wn, we, wd, op, oq, or_)
            self._air = None  # written as floats: no AirSample of the caller's is what JSBSim holds
        self._advance(a, e, r, t)
        v = self._state_floats()
        self._t_last_s = v[18]
        return v

    def _set_dt(self, dt_s: float) -> None:
        """Check dt_s [s] (a multiple of the plant step) and set the sub-steps a step runs."""
        if dt_s != self._last_dt_s:
            n = round(dt_s / self.dt_s)
            if n < 1 or abs(n * self.dt_s - dt_s) > 1e-9:  # 1 ns: float rounding of dt multiples
                raise ValueError(f"dt_s {dt_s} is not a multiple of the plant step {self.dt_s}")
            self._last_dt_s, self._n_sub = dt_s, n

    def _write_air(self, wn: float, we: float, wd: float, op: float, oq: float, or_: float) -> None:
        """The total air velocity NED [m/s] and the air rotation in body axes [rad/s], written to JSBSim."""
        sw = self._set_wind
        sw[0](wn / FT_M)
        sw[1](we / FT_M)
        sw[2](wd / FT_M)
        sw[3](op)
        sw[4](oq)
        sw[5](or_)

    def _advance(self, a: float, e: float, r: float, t: float) -> None:
        """Hold the commands (_write_cmd) for the sub-steps of one step (_set_dt)."""
        self._write_cmd(a, e, r, t)
        run = self._fdm.run
        for _ in range(self._n_sub):
            run()

    # --- extras -------------------------------------------------------------------------
    @property
    def fdm(self) -> jsbsim.FGFDMExec:
        """The underlying FGFDMExec (for trim, linearisation and diagnostics in sim/)."""
        if self._fdm is None:
            raise RuntimeError("no FDM before reset()")
        return self._fdm

    def total_wind_ned_mps(self) -> np.ndarray:
        """Air velocity JSBSim applies (steady + its own turbulence), NED [m/s]."""
        f = self.fdm
        return np.array([f[PROPS["total_wind_n_fps"]], f[PROPS["total_wind_e_fps"]],
                         f[PROPS["total_wind_d_fps"]]]) * FT_M

    # --- internals ----------------------------------------------------------------------
    def _bind_nodes(self) -> None:
        """Property nodes of everything step() writes and reads: a node's bound get/set method
        costs ~30 ns where fdm[name] parses the name each time (~0.1 us read, ~0.45 us write)."""
        pm = self._fdm.get_property_manager()
        node = pm.get_node
        self._set_cmd = tuple(node(PROPS[k]).set_double_value for k in
                              ("aileron_cmd_norm", "elevator_cmd_norm", "rudder_cmd_norm", "throttle_cmd_norm"))
        self._set_wind = tuple(node(PROPS[k]).set_double_value for k in
                               ("wind_n_fps", "wind_e_fps", "wind_d_fps", "air_p_radps", "air_q_radps", "air_r_radps"))
        self._air = None  # the AirSample last written (reset() wrote the start wind by name)
        names = ("t_s", "lat_geod_rad", "lon_rad", "h_sl_ft", "v_north_fps", "v_east_fps", "v_down_fps",
                 "phi_rad", "theta_rad", "psi_rad", "p_radps", "q_radps", "r_radps", "vt_fps",
                 "alpha_rad", "beta_rad", "fbx_lbf", "fby_lbf", "fbz_lbf")
        self._r = tuple(node(PROPS[k]).get_double_value for k in names)
        self._defl_rad = self._fdm[PROPS["max_deflection_rad"]]
        self._cmd_scale = 1.0 / self._defl_rad

    def _write_cmd(self, a: float, e: float, r: float, t: float) -> None:
        """The commands (aileron, elevator, rudder [rad], throttle 0..1, clipped) written to JSBSim."""
        k = self._cmd_scale
        sa, se, sr, st = self._set_cmd
        sa(a * k)
        se(e * k)
        sr(r * k)
        st(min(max(t, 0.0), 1.0))

    def _state_floats(self) -> tuple:
        """The state JSBSim holds now, local NED and SI: position, velocity, Euler angles (heading
        wrapped to [-pi, pi)), body rates, specific force (5 x 3), airspeed, alpha, beta, time, in
        the order of sim.core.plant.OUT_COLUMNS (a lockstep batch's state rows)."""
        (g_t, g_lat, g_lon, g_h, g_vn, g_ve, g_vd, g_phi, g_th, g_psi, g_p, g_q, g_r, g_vt, g_al, g_be,
         g_fx, g_fy, g_fz) = self._r
        lat0, m_lat, lon0, m_lon, alt0, f = self._conv
        return ((g_lat() - lat0) * m_lat, (g_lon() - lon0) * m_lon, alt0 - g_h() * FT_M,
                g_vn() * FT_M, g_ve() * FT_M, g_vd() * FT_M,
                g_phi(), g_th(), (g_psi() + _PI) % _TWO_PI - _PI, g_p(), g_q(), g_r(),
                g_fx() * f, g_fy() * f, g_fz() * f, g_vt() * FT_M, g_al(), g_be(), g_t())

    def _read_state(self) -> AircraftState:
        return self._state_of(self._state_floats())

    @staticmethod
    def _state_of(v: tuple) -> AircraftState:
        """The AircraftState of _state_floats' v."""
        # one allocation, five views: numpy calls dominate the cost of a plant step here
        a = _fromiter(v, _FLOAT, 15)
        return _make_state(v[18], a[_POS], a[_VEL], a[_EUL], a[_OMG], v[15], v[16], v[17], a[_ACC], v[:12])

    @staticmethod
    def _nan_state(t_s: float) -> AircraftState:
        nan3 = np.full(3, np.nan)
        return AircraftState(t_s=t_s, pos_ned_m=nan3, vel_ned_mps=nan3, euler_rad=nan3,
                             omega_frd_radps=nan3, airspeed_mps=float("nan"),
                             alpha_rad=float("nan"), beta_rad=float("nan"), accel_frd_mps2=nan3)
