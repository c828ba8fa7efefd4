"""Sensor models of the thesis flight-control computer (Table 5.1) and the navigation estimate
that guidance and control consume.

Frames: GPS position/velocity in local NED at the scenario origin, rates and specific force in
body FRD, attitude as roll/pitch/heading (heading clockwise from north, wrapped to [-pi, pi)).
Units: SI, radians, pressures in Pa. Every sensor: sample rate, white noise, turn-on bias,
first-order lag and quantisation; GPS adds latency and a Gauss-Markov position error.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from skyscout.gnc.state import AircraftState, frozen_maker
from skyscout.sim.core.plant import AirSample

# ISA troposphere (ICAO Doc 7488), for the barometer and the pitot's density.
ISA_P0_PA = 101325.0
ISA_T0_K = 288.15
ISA_LAPSE_K_PER_M = 0.0065
R_AIR_J_PER_KGK = 287.05287
_ISA_EXP = 9.80665 / (R_AIR_J_PER_KGK * ISA_LAPSE_K_PER_M)  # 5.2559

# Circular error probable -> per-axis sigma of a circular Gaussian: CEP = sqrt(2 ln 2) sigma.
CEP_PER_SIGMA = math.sqrt(2.0 * math.log(2.0))
DEG = math.pi / 180.0
_make_state = frozen_maker(AircraftState)  # AircraftState(...) positionally, ~2.5x faster


def isa_pressure_pa(alt_msl_m: float) -> float:
    """ISA static pressure [Pa] at a height above mean sea level [m] (troposphere law, 0 Pa
    from 44.3 km up so a runaway state never raises)."""
    return ISA_P0_PA * max(1.0 - ISA_LAPSE_K_PER_M * alt_msl_m / ISA_T0_K, 0.0) ** _ISA_EXP


def isa_altitude_m(pressure_pa: float) -> float:
    """ISA pressure altitude [m] above mean sea level for a static pressure [Pa] (>= 0)."""
    return ISA_T0_K / ISA_LAPSE_K_PER_M * (1.0 - (max(pressure_pa, 0.0) / ISA_P0_PA) ** (1.0 / _ISA_EXP))


def isa_density_kgpm3(alt_msl_m: float) -> float:
    """ISA air density [kg/m^3] at a height above mean sea level [m] (troposphere law)."""
    return isa_pressure_pa(alt_msl_m) / (R_AIR_J_PER_KGK * max(ISA_T0_K - ISA_LAPSE_K_PER_M * alt_msl_m, 1.0))


# Physical upper bounds of the sensor fields, by name or by unit suffix: (max, unit, why).
# Beyond these a value describes no sensor this aircraft could carry (gps.latency_s 1e6 would
# hold every fix for 11 days). ranges_* are saturation limits: any value > 0, inf = none.
_MAX_BY_NAME = {
    "rate_hz": (1000.0, "Hz", "faster than any part of this class outputs"),
    "bandwidth_hz": (1000.0, "Hz", "a MEMS low-pass is at most a few hundred Hz"),
    "latency_s": (2.0, "s", "a GPS fix released more than 2 s late is no fix"),
    "lag_s": (2.0, "s", "a sensor lagging by seconds is a broken sensor"),
    "corr_time_s": (3600.0, "s", "an error correlated over more than an hour is a bias (bias_sigma)"),
    "pos_corr_time_s": (3600.0, "s", "an error correlated over more than an hour is a bias"),
    "vel_sigma_mps": (10.0, "m/s", "worse than any GPS velocity"),
}
_MAX_BY_SUFFIX = (
    ("_radps_rthz", 1.0, "rad/s/sqrt(Hz)", "a thousand times a MEMS gyro's noise"),
    ("_mps2_rthz", 1.0, "m/s^2/sqrt(Hz)", "hundreds of times a MEMS accelerometer's noise"),
    ("_radps", 1.0, "rad/s", "57 deg/s of bias or step is not a rate gyro"),
    ("_mps2", 10.0, "m/s^2", "1 g of bias or step is not an accelerometer"),
    ("_rad", math.pi / 2, "rad", "an angle error beyond 90 deg is not a measurement"),
    ("_pa", 1000.0, "Pa", "10 mbar: the whole dynamic pressure at 40 m/s"),
    ("_m", 100.0, "m", "worse than an unaided GPS fix"),
)


def _upper(name: str) -> tuple[float, str, str] | None:
    if name in _MAX_BY_NAME:
        return _MAX_BY_NAME[name]
    for suffix, hi, unit, why in _MAX_BY_SUFFIX:
        if name.endswith(suffix):
            return hi, unit, why
    return None


def _check(prefix: str, obj) -> None:
    """Every numeric field a finite number in [0, its physical maximum] (rates may be None =
    every control step; ranges may be inf = no saturation, and must be > 0); true/false only
    where the field is a switch."""
    for f in dataclasses.fields(obj):
        x = getattr(obj, f.name)
        if isinstance(f.default, bool):
            if not isinstance(x, bool):
                raise ValueError(f"{prefix}.{f.name} must be true or false (got {x!r})")
            continue
        if x is None:
            continue
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            raise ValueError(f"{prefix}.{f.name} must be a number (got {x!r})")
        if f.name.startswith("range_"):
            if not (x > 0.0):  # also rejects NaN
                raise ValueError(f"{prefix}.{f.name} must be > 0 (got {x!r})")
            continue
        if not (math.isfinite(x) and x >= 0.0):
            raise ValueError(f"{prefix}.{f.name} must be finite and >= 0 (got {x!r})")
        upper = _upper(f.name)
        if upper is not None and x > upper[0]:
            hi, unit, why = upper
            raise ValueError(f"{prefix}.{f.name} must be at most {hi:g} {unit}: {why} (got {x!r})")
    rate = getattr(obj, "rate_hz", None)
    if rate is not None and rate <= 0.0:
        raise ValueError(f"{prefix}.rate_hz must be > 0 Hz or None (got {rate!r})")


# Per-sensor parameters. Defaults are the ideal sensor; SensorParams.fcc() holds the thesis parts.
# rate_hz None = sampled every control step; lag_s = first-order lag time constant (0 = none);
# quant_* = quantisation step (0 = none); bias_sigma_* = sigma of the turn-on bias drawn per run.

@dataclass(frozen=True, slots=True)
class GpsParams:
    """GPS receiver: fixes at rate_hz, released latency_s after their time of validity.

    pos_sigma_m is per horizontal axis (CEP = 1.177 sigma), alt_sigma_m vertical; the position
    error is first-order Gauss-Markov with pos_corr_time_s. extrapolate: the navigation estimate
    propagates the latest fix with its velocity to the current time (cancels hold and latency
    for straight flight); False holds the raw fix."""

    rate_hz: float | None = None
    latency_s: float = 0.0
    pos_sigma_m: float = 0.0
    alt_sigma_m: float = 0.0
    pos_corr_time_s: float = 60.0
    vel_sigma_mps: float = 0.0
    quant_m: float = 0.0
    extrapolate: bool = True

    def __post_init__(self) -> None:
        _check("sensors.gps", self)
        if self.pos_corr_time_s <= 0.0:
            raise ValueError(f"sensors.gps.pos_corr_time_s must be > 0 s (got {self.pos_corr_time_s})")

    @property
    def is_ideal(self) -> bool:
        return (self.rate_hz is None
                and self.latency_s == 0.0 and self.pos_sigma_m == 0.0 and self.alt_sigma_m == 0.0
                and self.vel_sigma_mps == 0.0 and self.quant_m == 0.0)


@dataclass(frozen=True, slots=True)
class GyroParams:
    """Rate gyro (MPU-9x50): white noise of noise_density over bandwidth_hz (the chip's DLPF),
    so per-sample sigma = density sqrt(bandwidth); saturates at range_radps."""

    rate_hz: float | None = None
    noise_density_radps_rthz: float = 0.0
    bandwidth_hz: float = 20.0
    bias_sigma_radps: float = 0.0
    lag_s: float = 0.0
    quant_radps: float = 0.0
    range_radps: float = math.inf

    def __post_init__(self) -> None:
        _check("sensors.gyro", self)

    @property
    def noise_sigma_radps(self) -> float:
        return self.noise_density_radps_rthz * math.sqrt(self.bandwidth_hz)

    @property
    def is_ideal(self) -> bool:
        return (self.rate_hz is None
                and self.noise_density_radps_rthz == 0.0 and self.bias_sigma_radps == 0.0
                and self.lag_s == 0.0 and self.quant_radps == 0.0 and self.range_radps == math.inf)


@dataclass(frozen=True, slots=True)
class AccelParams:
    """Accelerometer (MPU-9x50) on the specific force in FRD; as the gyro."""

    rate_hz: float | None = None
    noise_density_mps2_rthz: float = 0.0
    bandwidth_hz: float = 20.0
    bias_sigma_mps2: float = 0.0
    lag_s: float = 0.0
    quant_mps2: float = 0.0
    range_mps2: float = math.inf

    def __post_init__(self) -> None:
        _check("sensors.accel", self)

    @property
    def noise_sigma_mps2(self) -> float:
        return self.noise_density_mps2_rthz * math.sqrt(self.bandwidth_hz)

    @property
    def is_ideal(self) -> bool:
        return (self.rate_hz is None
                and self.noise_density_mps2_rthz == 0.0 and self.bias_sigma_mps2 == 0.0
                and self.lag_s == 0.0 and self.quant_mps2 == 0.0 and self.range_mps2 == math.inf)


@dataclass(frozen=True, slots=True)
class AhrsParams:
    """Attitude from the FCC's attitude filter: truth through lag_s, plus a turn-on bias, a
    Gauss-Markov error (sigma roll_pitch_sigma_rad / heading_sigma_rad, corr_time_s: the slow
    wander of a complementary filter in manoeuvres) and white noise_rad, quantised."""

    rate_hz: float | None = None
    roll_pitch_sigma_rad: float = 0.0
    heading_sigma_rad: float = 0.0
    corr_time_s: float = 5.0
    roll_pitch_bias_sigma_rad: float = 0.0
    heading_bias_sigma_rad: float = 0.0
    noise_rad: float = 0.0
    lag_s: float = 0.0
    quant_rad: float = 0.0

    def __post_init__(self) -> None:
        _check("sensors.ahrs", self)
        if self.corr_time_s <= 0.0:
            raise ValueError(f"sensors.ahrs.corr_time_s must be > 0 s (got {self.corr_time_s})")

    @property
    def is_ideal(self) -> bool:
        return (self.rate_hz is None
                and self.roll_pitch_sigma_rad == 0.0 and self.heading_sigma_rad == 0.0
                and self.roll_pitch_bias_sigma_rad == 0.0 and self.heading_bias_sigma_rad == 0.0
                and self.noise_rad == 0.0 and self.lag_s == 0.0 and self.quant_rad == 0.0)


@dataclass(frozen=True, slots=True)
class BaroParams:
    """MS5611 barometer, modelled on static pressure: ISA pressure of the true height, + bias +
    noise, quantised to quant_pa (the 0.01 mbar output LSB), converted back to height above
    the origin with the ISA (the FCC zeroes it at the origin)."""

    rate_hz: float | None = None
    noise_pa: float = 0.0
    bias_sigma_pa: float = 0.0
    lag_s: float = 0.0
    quant_pa: float = 0.0

    def __post_init__(self) -> None:
        _check("sensors.baro", self)

    @property
    def is_ideal(self) -> bool:
        return (self.rate_hz is None
                and self.noise_pa == 0.0 and self.bias_sigma_pa == 0.0 and self.lag_s == 0.0
                and self.quant_pa == 0.0)


@dataclass(frozen=True, slots=True)
class AirspeedParams:
    """MPXV7002 differential pressure: true dynamic pressure through lag_s (tubing), + residual
    bias after ground zeroing + noise, clipped to +/- range_pa, quantised (ADC LSB); airspeed
    = sqrt(2 max(q, 0) / rho) with the ISA density at the baro height (true airspeed)."""

    rate_hz: float | None = None
    noise_pa: float = 0.0
    bias_sigma_pa: float = 0.0
    lag_s: float = 0.0
    quant_pa: float = 0.0
    range_pa: float = math.inf

    def __post_init__(self) -> None:
        _check("sensors.airspeed", self)

    @property
    def is_ideal(self) -> bool:
        return (self.rate_hz is None
                and self.noise_pa == 0.0 and self.bias_sigma_pa == 0.0 and self.lag_s == 0.0
                and self.quant_pa == 0.0 and self.range_pa == math.inf)


@dataclass(frozen=True, slots=True)
class VaneParams:
    """Angle-of-attack and sideslip vanes (potentiometers): lag_s of the vane, + mounting bias +
    noise, quantised (12-bit over 360 deg for fcc)."""

    rate_hz: float | None = None
    noise_rad: float = 0.0
    bias_sigma_rad: float = 0.0
    lag_s: float = 0.0
    quant_rad: float = 0.0

    def __post_init__(self) -> None:
        _check("sensors.vanes", self)

    @property
    def is_ideal(self) -> bool:
        return (self.rate_hz is None
                and self.noise_rad == 0.0 and self.bias_sigma_rad == 0.0 and self.lag_s == 0.0
                and self.quant_rad == 0.0)


_SUBSENSORS = {"gps": GpsParams, "gyro": GyroParams, "accel": AccelParams, "ahrs": AhrsParams,
               "baro": BaroParams, "airspeed": AirspeedParams, "vanes": VaneParams}


@dataclass(frozen=True, slots=True)
class SensorParams:
    """All sensors (the YAML `sensors:` section). `ideal()` = truth; `fcc()` = thesis hardware."""

    gps: GpsParams = GpsParams()
    gyro: GyroParams = GyroParams()
    accel: AccelParams = AccelParams()
    ahrs: AhrsParams = AhrsParams()
    baro: BaroParams = BaroParams()
    airspeed: AirspeedParams = AirspeedParams()
    vanes: VaneParams = VaneParams()

    @property
    def is_ideal(self) -> bool:
        return all(getattr(self, name).is_ideal for name in _SUBSENSORS)

    @classmethod
    def ideal(cls) -> SensorParams:
        """Perfect sensors: the navigation estimate is the truth, bit for bit."""
        return cls()

    @classmethod
    def fcc(cls) -> SensorParams:
        """The thesis FCC (Table 5.1: MPXV7002, MS5611, MPU-9x50, GPS, vanes) from datasheets.

        GPS 2.5 m CEP, 0.05 m/s, 5 Hz, 0.1 s latency, 60 s correlation; gyro 3.4e-4 rad/s/rtHz,
        0.3 deg/s residual bias after power-on calibration, +/-500 deg/s 16-bit; accel 4e-3
        m/s^2/rtHz, 20 mg bias, +/-4 g 16-bit; both behind the chip's 20 Hz low-pass
        (DLPF_CFG 4: 8.3 / 8.5 ms delay, modelled as a first-order lag), which the AHRS,
        integrating the gyro, inherits; MS5611 1.2 Pa RMS (0.012 mbar, OSR 4096,
        ~0.1 m), 0.01 mbar LSB, 6 Pa (~0.5 m) reference drift; MPXV7002 +/-2 kPa, 5 Pa noise and
        5 Pa residual offset (~0.3 m/s each at 13 m/s, in-flight scatter 0.5-1 m/s), 1 V/kPa
        read by the STM32's 12-bit ADC through a 5 V -> 3.3 V divider (LSB 5 V / 4096 = 1.22 Pa),
        0.05 s tubing lag; vanes 1.2 deg noise + 1 deg bias (1.5-2 deg RMS
        agreement), 12-bit; AHRS 1 deg roll/pitch and 2 deg heading wander over 5 s, 0.5 / 2 deg
        bias, 0.1 deg noise."""
        return cls(
            gps=GpsParams(rate_hz=5.0, latency_s=0.1, pos_sigma_m=2.5 / CEP_PER_SIGMA,
                          alt_sigma_m=3.5, pos_corr_time_s=60.0, vel_sigma_mps=0.05, quant_m=0.01),
            gyro=GyroParams(rate_hz=50.0, noise_density_radps_rthz=3.4e-4, bandwidth_hz=20.0,
                            bias_sigma_radps=0.3 * DEG, lag_s=0.0083, quant_radps=1000.0 * DEG / 65536.0,
                            range_radps=500.0 * DEG),
            accel=AccelParams(rate_hz=50.0, noise_density_mps2_rthz=4e-3, bandwidth_hz=20.0,
                              bias_sigma_mps2=0.020 * 9.80665, lag_s=0.0085,
                              quant_mps2=8.0 * 9.80665 / 65536.0, range_mps2=4.0 * 9.80665),
            ahrs=AhrsParams(rate_hz=50.0, roll_pitch_sigma_rad=1.0 * DEG, heading_sigma_rad=2.0 * DEG,
                            corr_time_s=5.0, roll_pitch_bias_sigma_rad=0.5 * DEG,
                            heading_bias_sigma_rad=2.0 * DEG, noise_rad=0.1 * DEG, lag_s=0.0083,
                            quant_rad=0.01 * DEG),
            baro=BaroParams(rate_hz=50.0, noise_pa=1.2, bias_sigma_pa=6.0, quant_pa=1.0),
            airspeed=AirspeedParams(rate_hz=50.0, noise_pa=5.0, bias_sigma_pa=5.0, lag_s=0.05,
                                    quant_pa=5.0 / 4096.0 * 1000.0, range_pa=2000.0),
            vanes=VaneParams(rate_hz=50.0, noise_rad=1.2 * DEG, bias_sigma_rad=1.0 * DEG,
                             lag_s=0.05, quant_rad=2.0 * math.pi / 4096.0),
        )

    @classmethod
    def from_profile(cls, profile: str, overrides: dict | None = None) -> SensorParams:
        """A profile ('ideal' | 'fcc') with per-sensor overrides on top, e.g.
        {'gps': {'rate_hz': 10}}; unknown sensors or fields raise ValueError."""
        if profile not in ("ideal", "fcc"):
            raise ValueError(f"sensors.profile must be ideal or fcc (got {profile!r})")
        base = cls.ideal() if profile == "ideal" else cls.fcc()
        changes = {}
        for name, fields in (overrides or {}).items():
            if name not in _SUBSENSORS:
                raise ValueError(f"sensors.{name}: unknown sensor (known: {list(_SUBSENSORS)})")
            sub = getattr(base, name)
            known = {f.name for f in dataclasses.fields(sub)}
            bad = set(fields) - known
            if bad:
                raise ValueError(f"sensors.{name}: unknown keys {sorted(bad)} (known: {sorted(known)})")
            changes[name] = dataclasses.replace(sub, **fields)
        return dataclasses.replace(base, **changes)


class SensorReadings(NamedTuple):
    """What each sensor output at one control step (held between its samples), for logging.

    GPS fields are the latest released fix (valid at gps_fix_t_s); baro_alt_m and
    airspeed_mps are the FCC's conversions of baro_pa and diff_pressure_pa.
    An immutable NamedTuple of floats rather than a frozen dataclass: it is built at 50 Hz and a
    23-field frozen dataclass costs ~3 us to construct (5 % of the whole control step) against
    ~0.3 us; it also stacks straight into a (n_steps, 23) array for logging
    (np.asarray(list_of_readings), column names SensorReadings._fields)."""

    t_s: float
    gps_pos_n_m: float
    gps_pos_e_m: float
    gps_alt_m: float
    gps_vel_n_mps: float
    gps_vel_e_mps: float
    gps_vel_d_mps: float
    gps_fix_t_s: float
    gyro_p_radps: float
    gyro_q_radps: float
    gyro_r_radps: float
    accel_x_mps2: float
    accel_y_mps2: float
    accel_z_mps2: float
    ahrs_roll_rad: float
    ahrs_pitch_rad: float
    ahrs_heading_rad: float
    baro_pa: float
    baro_alt_m: float
    diff_pressure_pa: float
    airspeed_mps: float
    alpha_vane_rad: float
    beta_vane_rad: float


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def _lag_coeffs(lag_s: float, dt_s: float) -> tuple[float, float]:
    """(b, c) of the exact first-order lag for an input linear between samples (first-order
    hold: the truth is a smooth signal sampled each step, not a staircase):
    y_k = y_{k-1} + b (u_{k-1} - y_{k-1}) + c (u_k - u_{k-1}), b = 1 - e^(-dt/tau),
    c = 1 - (tau/dt) b. A ramp comes out exactly lag_s late; lag_s -> 0 gives y = u."""
    b = -math.expm1(-dt_s / lag_s)
    return b, 1.0 - lag_s / dt_s * b


class SensorSuite:
    """Seeded sensor models; call measure() once per control step in time order.

    Each sensor is sampled every round(1 / (rate_hz dt_s)) steps (rate None = every step) and
    held in between; lags run every step (physical, before sampling; exact for the truth
    linear between steps, see _lag_coeffs); turn-on biases and the Gauss-Markov errors' stationary starts are drawn at
    construction. Per sample: value = quantise(clip(lagged truth + bias + noise)). The first
    call primes the GPS with a fix at that time (the receiver ran before the flight).
    Navigation estimate: horizontal position and velocity from GPS, altitude from the baro,
    attitude from the AHRS, rates from the gyro, airspeed from the pitot, alpha/beta from the
    vanes, specific force from the accelerometer."""

    _BLOCK_STEPS = 1000  # normals are drawn 1000 steps at a time (speed)
    _MAX_NORMALS_PER_STEP = 22

    def __init__(self, params: SensorParams, rng: np.random.Generator, dt_s: float,
                 origin_alt_m: float = 0.0) -> None:
        """params: the sensors; rng: this suite's own generator; dt_s: control step [s];
        origin_alt_m: height of the scenario origin above mean sea level [m] (baro reference)."""
        if not (math.isfinite(dt_s) and dt_s > 0.0):
            raise ValueError(f"dt_s must be > 0 s (got {dt_s})")
        if not math.isfinite(origin_alt_m):
            raise ValueError(f"origin_alt_m must be finite (got {origin_alt_m})")
        self.params = params
        self.dt_s = dt = float(dt_s)
        self.ideal = params.is_ideal
        self._rng = rng
        self._h0 = float(origin_alt_m)
        self._k = 0
        self._buf: list[float] = []
        self._i = 0
        if self.ideal:
            return
        P = params

        def every(rate_hz: float | None) -> int:
            if rate_hz is None:
                return 1
            n = round(1.0 / (rate_hz * dt))
            if n < 1:
                raise ValueError(f"sensor rate {rate_hz} Hz exceeds the control rate {1 / dt:g} Hz")
            return n

        g, gy, ac, ah, ba, asp, va = P.gps, P.gyro, P.accel, P.ahrs, P.baro, P.airspeed, P.vanes
        self._n = (every(g.rate_hz), every(gy.rate_hz), every(ac.rate_hz), every(ah.rate_hz),
                   every(ba.rate_hz), every(asp.rate_hz), every(va.rate_hz))
        self.effective_rates_hz = tuple(1.0 / (n * dt) for n in self._n)
        self._n_gps_lat = round(g.latency_s / dt)
        gps_dt = self._n[0] * dt
        a = math.exp(-gps_dt / g.pos_corr_time_s)
        b = math.sqrt(-math.expm1(-2.0 * gps_dt / g.pos_corr_time_s))
        self._gps_c = (a, b * g.pos_sigma_m, b * g.alt_sigma_m, g.vel_sigma_mps, g.quant_m)
        ahrs_dt = self._n[3] * dt
        a = math.exp(-ahrs_dt / ah.corr_time_s)
        b = math.sqrt(-math.expm1(-2.0 * ahrs_dt / ah.corr_time_s))
        self._ahrs_c = (a, b * ah.roll_pitch_sigma_rad, b * ah.heading_sigma_rad, ah.noise_rad, ah.quant_rad)
        lag_s = (gy.lag_s,) * 3 + (ac.lag_s,) * 3 + (ah.lag_s,) * 3 + (ba.lag_s, asp.lag_s) + (va.lag_s,) * 2
        self._lagged = tuple((j, *_lag_coeffs(x, dt)) for j, x in enumerate(lag_s) if x > 0.0)
        self._gyro_c = (gy.noise_sigma_radps, gy.quant_radps, gy.range_radps)
        self._acc_c = (ac.noise_sigma_mps2, ac.quant_mps2, ac.range_mps2)
        self._baro_c = (ba.noise_pa, ba.quant_pa)
        self._as_c = (asp.noise_pa, asp.quant_pa, asp.range_pa)
        self._vane_c = (va.noise_rad, va.quant_rad)
        z = rng.standard_normal(19).tolist()  # turn-on biases, then stationary GM starts
        self._b_gyro = (gy.bias_sigma_radps * z[0], gy.bias_sigma_radps * z[1], gy.bias_sigma_radps * z[2])
        self._b_acc = (ac.bias_sigma_mps2 * z[3], ac.bias_sigma_mps2 * z[4], ac.bias_sigma_mps2 * z[5])
        self._b_ahrs = (ah.roll_pitch_bias_sigma_rad * z[6], ah.roll_pitch_bias_sigma_rad * z[7],
                        ah.heading_bias_sigma_rad * z[8])
        self._b_baro = ba.bias_sigma_pa * z[9]
        self._b_as = asp.bias_sigma_pa * z[10]
        self._b_vane = (va.bias_sigma_rad * z[11], va.bias_sigma_rad * z[12])
        self._gm_gps = [g.pos_sigma_m * z[13], g.pos_sigma_m * z[14], g.alt_sigma_m * z[15]]
        self._gm_ahrs = [ah.roll_pitch_sigma_rad * z[16], ah.roll_pitch_sigma_rad * z[17],
                         ah.heading_sigma_rad * z[18]]
        self._extrapolate = g.extrapolate
        self._fixes: deque = deque()
        self._fix: tuple | None = None  # latest released fix: (t, n, e, alt, vn, ve, vd)
        # lag inputs and outputs: p q r ax ay az roll pitch heading p_static q_dyn alpha beta
        self._lag_in: list[float] | None = None
        self._lag: list[float] | None = None
        self._out: list[float] = [0.0] * 14  # held outputs, same order + airspeed

    def measure(self, truth: AircraftState, air: AirSample, readings: bool = True
                ) -> tuple[AircraftState, SensorReadings | None]:
        """The navigation estimate and the raw readings at this step.

        truth: the plant's state (its airspeed, alpha and beta already include the air);
        air: the wind model's sample for this step (not used by the present sensor models,
        passed so a model of air-driven effects has it). Ideal sensors return `truth` itself.
        readings=False skips building the readings (None instead): the same estimate and the
        same random stream, for a caller that does not log them."""
        k = self._k
        self._k = k + 1
        if self.ideal:
            return truth, (self._readings_of_truth(truth) if readings else None)
        floor = math.floor
        t = truth.t_s
        buf, i = self._buf, self._i
        if i + self._MAX_NORMALS_PER_STEP > len(buf):
            n = self._MAX_NORMALS_PER_STEP * self._BLOCK_STEPS
            buf = self._buf = self._rng.standard_normal(n).tolist()
            i = 0
        n_gps, n_gyro, n_acc, n_ahrs, n_baro, n_as, n_vane = self._n
        # truth, as plain floats
        pos = truth.pos_ned_m.tolist()  # one call instead of three numpy scalar reads
        alt_msl = self._h0 - pos[2]
        p_static = isa_pressure_pa(alt_msl)
        V = truth.airspeed_mps
        q_dyn = 0.5 * p_static / (R_AIR_J_PER_KGK * max(ISA_T0_K - ISA_LAPSE_K_PER_M * alt_msl, 1.0)) * V * V
        u = (truth.omega_frd_radps.tolist() + truth.accel_frd_mps2.tolist() + truth.euler_rad.tolist()
             + [p_static, q_dyn, float(truth.alpha_rad), float(truth.beta_rad)])
        # first-order lags on the channels that have one (heading through wrapped differences)
        py, pu = self._lag, self._lag_in
        self._lag_in = u
        if py is None:
            y = u
        else:
            y = u[:]
            for j, b, c in self._lagged:
                if j == 8:
                    y[8] = _wrap(py[8] + b * _wrap(pu[8] - py[8]) + c * _wrap(u[8] - pu[8]))
                else:
                    y[j] = py[j] + b * (pu[j] - py[j]) + c * (u[j] - pu[j])
        self._lag = y
        out = self._out
        # GPS: fix sampled now, released n_lat steps later
        if k % n_gps == 0:
            a, sp, sa, sv, qm = self._gps_c
            gm = self._gm_gps
            if k > 0:
                gm[0] = a * gm[0] + sp * buf[i]
                gm[1] = a * gm[1] + sp * buf[i + 1]
                gm[2] = a * gm[2] + sa * buf[i + 2]
            vn, ve, vd = truth.vel_ned_mps.tolist()
            x, e_, h = pos[0] + gm[0], pos[1] + gm[1], -pos[2] + gm[2]
            if qm > 0.0:
                x, e_, h = floor(x / qm + 0.5) * qm, floor(e_ / qm + 0.5) * qm, floor(h / qm + 0.5) * qm
            self._fixes.append((k + self._n_gps_lat, (t, x, e_, h, vn + sv * buf[i + 3],
                                                      ve + sv * buf[i + 4], vd + sv * buf[i + 5])))
            i += 6
        fixes = self._fixes
        while fixes and fixes[0][0] <= k:
            self._fix = fixes.popleft()[1]
        if self._fix is None:  # first call: the receiver was already running
            self._fix = fixes.popleft()[1]
        ft, fn, fe, falt, fvn, fve, fvd = self._fix
        # gyro, accelerometer: clip(quantise(lagged + bias + noise)), unrolled (per-step path)
        if k % n_gyro == 0:
            s, qs, lim = self._gyro_c
            b0, b1, b2 = self._b_gyro
            x0, x1, x2 = y[0] + b0 + s * buf[i], y[1] + b1 + s * buf[i + 1], y[2] + b2 + s * buf[i + 2]
            if qs > 0.0:
                x0, x1, x2 = floor(x0 / qs + 0.5) * qs, floor(x1 / qs + 0.5) * qs, floor(x2 / qs + 0.5) * qs
            out[0] = -lim if x0 < -lim else (lim if x0 > lim else x0)
            out[1] = -lim if x1 < -lim else (lim if x1 > lim else x1)
            out[2] = -lim if x2 < -lim else (lim if x2 > lim else x2)
            i += 3
        if k % n_acc == 0:
            s, qs, lim = self._acc_c
            b0, b1, b2 = self._b_acc
            x0, x1, x2 = y[3] + b0 + s * buf[i], y[4] + b1 + s * buf[i + 1], y[5] + b2 + s * buf[i + 2]
            if qs > 0.0:
                x0, x1, x2 = floor(x0 / qs + 0.5) * qs, floor(x1 / qs + 0.5) * qs, floor(x2 / qs + 0.5) * qs
            out[3] = -lim if x0 < -lim else (lim if x0 > lim else x0)
            out[4] = -lim if x1 < -lim else (lim if x1 > lim else x1)
            out[5] = -lim if x2 < -lim else (lim if x2 > lim else x2)
            i += 3
        # AHRS: lagged truth + bias + Gauss-Markov wander + white noise, quantised
        if k % n_ahrs == 0:
            a, srp, shd, sn, qs = self._ahrs_c
            gm = self._gm_ahrs
            if k > 0:
                gm[0] = a * gm[0] + srp * buf[i]
                gm[1] = a * gm[1] + srp * buf[i + 1]
                gm[2] = a * gm[2] + shd * buf[i + 2]
            b0, b1, b2 = self._b_ahrs
            x0 = y[6] + b0 + gm[0] + sn * buf[i + 3]
            x1 = y[7] + b1 + gm[1] + sn * buf[i + 4]
            x2 = y[8] + b2 + gm[2] + sn * buf[i + 5]
            if qs > 0.0:
                x0, x1, x2 = floor(x0 / qs + 0.5) * qs, floor(x1 / qs + 0.5) * qs, floor(x2 / qs + 0.5) * qs
            out[6], out[7], out[8] = x0, x1, _wrap(x2)
            i += 6
        # barometer: static pressure + bias + noise, quantised, to height above the origin
        if k % n_baro == 0:
            s, qs = self._baro_c
            x = y[9] + self._b_baro + s * buf[i]
            out[9] = floor(x / qs + 0.5) * qs if qs > 0.0 else x
            i += 1
        baro_pa = out[9]
        baro_alt = isa_altitude_m(baro_pa) - self._h0
        # pitot: dynamic pressure + bias + noise, clipped to the range, quantised
        if k % n_as == 0:
            s, qs, lim = self._as_c
            x = y[10] + self._b_as + s * buf[i]
            x = -lim if x < -lim else (lim if x > lim else x)
            out[10] = x = floor(x / qs + 0.5) * qs if qs > 0.0 else x
            # density floor: a runaway state far above the troposphere must not divide by zero
            out[13] = math.sqrt(2.0 * max(x, 0.0) / max(isa_density_kgpm3(baro_alt + self._h0), 1e-6))
            i += 1
        # vanes
        if k % n_vane == 0:
            s, qs = self._vane_c
            b0, b1 = self._b_vane
            x0, x1 = y[11] + b0 + s * buf[i], y[12] + b1 + s * buf[i + 1]
            if qs > 0.0:
                x0, x1 = floor(x0 / qs + 0.5) * qs, floor(x1 / qs + 0.5) * qs
            out[11], out[12] = x0, x1
            i += 2
        self._i = i
        if self._extrapolate:
            tau = t - ft
            nn, ne = fn + fvn * tau, fe + fve * tau
        else:
            nn, ne = fn, fe
        # one array, five non-overlapping views: a third of the cost of five small arrays
        vals = [nn, ne, -baro_alt, fvn, fve, fvd] + out[6:9] + out[0:6]
        v = np.array(vals)
        nav = _make_state(t, v[0:3], v[3:6], v[6:9], v[9:12], out[13], out[11], out[12], v[12:15], tuple(vals[:12]))
        if not readings:
            return nav, None
        rd = SensorReadings(t, fn, fe, falt, fvn, fve, fvd, ft, out[0], out[1], out[2], out[3], out[4],
                            out[5], out[6], out[7], out[8], baro_pa, baro_alt, out[10], out[13],
                            out[11], out[12])
        return nav, rd

    def _readings_of_truth(self, s: AircraftState) -> SensorReadings:
        n, e, d = s.pos_ned_m.tolist()
        vn, ve, vd = s.vel_ned_mps.tolist()
        p, q, r = s.omega_frd_radps.tolist()
        ax, ay, az = s.accel_frd_mps2.tolist()
        ro, pi_, hd = s.euler_rad.tolist()
        h = self._h0 - d
        ps = isa_pressure_pa(h)
        V = float(s.airspeed_mps)
        qd = 0.5 * ps / (R_AIR_J_PER_KGK * max(ISA_T0_K - ISA_LAPSE_K_PER_M * h, 1.0)) * V * V
        return SensorReadings(s.t_s, n, e, -d, vn, ve, vd, s.t_s, p, q, r, ax, ay, az, ro, pi_, hd,
                              ps, -d, qd, V, float(s.alpha_rad), float(s.beta_rad))
