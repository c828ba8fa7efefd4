"""Sensor models of the thesis flight-control computer (Table 5.1) and the navigation estimate
that guidance and control consume.

Frames: GPS position/velocity in local NED at the scenario origin, rates and specific force in
body FRD, attitude as roll/pitch/heading (heading clockwise from north, wrapped to [-pi, pi)).
Units: SI, radians, pressures in Pa. Every sensor: sample rate, white noise, turn-on bias,
first-order lag and quantisation; GPS adds latency and a Gauss-Markov position error; the gyro and
the accelerometer add a bias random walk (in-run drift) on top of their turn-on bias.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from skyscout.gnc.jit import compile_laws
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
    x = 1.0 - ISA_LAPSE_K_PER_M * alt_msl_m / ISA_T0_K
    return ISA_P0_PA * (0.0 if 0.0 > x else x) ** _ISA_EXP  # max(x, 0.0) as CPython's max


def isa_altitude_m(pressure_pa: float) -> float:
    """ISA pressure altitude [m] above mean sea level for a static pressure [Pa] (>= 0)."""
    p = 0.0 if 0.0 > pressure_pa else pressure_pa  # max(pressure_pa, 0.0) as CPython's max
    return ISA_T0_K / ISA_LAPSE_K_PER_M * (1.0 - (p / ISA_P0_PA) ** (1.0 / _ISA_EXP))


def isa_density_kgpm3(alt_msl_m: float) -> float:
    """ISA air density [kg/m^3] at a height above mean sea level [m] (troposphere law)."""
    return isa_pressure_pa(alt_msl_m) / (R_AIR_J_PER_KGK * _max1(ISA_T0_K - ISA_LAPSE_K_PER_M * alt_msl_m))


def _max1(x: float) -> float:
    """max(x, 1.0) as CPython's max gives it (x unless 1.0 > x: NaN stays)."""
    return 1.0 if 1.0 > x else x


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
    ("_radps2_rthz", 0.01, "rad/s^2/sqrt(Hz)", "250 times a MEMS gyro's bias walk (2 deg/s in 10 min)"),
    ("_mps3_rthz", 1.0, "m/s^3/sqrt(Hz)", "150 times a MEMS accelerometer's bias walk"),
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
    so per-sample sigma = density sqrt(bandwidth); saturates at range_radps. bias_walk: the
    bias's random walk (rate random walk), its sigma after t seconds bias_walk sqrt(t) [rad/s]."""

    rate_hz: float | None = None
    noise_density_radps_rthz: float = 0.0
    bandwidth_hz: float = 20.0
    bias_sigma_radps: float = 0.0
    bias_walk_radps2_rthz: float = 0.0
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
                and self.bias_walk_radps2_rthz == 0.0
                and self.lag_s == 0.0 and self.quant_radps == 0.0 and self.range_radps == math.inf)


@dataclass(frozen=True, slots=True)
class AccelParams:
    """Accelerometer (MPU-9x50) on the specific force in FRD; as the gyro (bias walk in
    m/s^2/sqrt(s))."""

    rate_hz: float | None = None
    noise_density_mps2_rthz: float = 0.0
    bandwidth_hz: float = 20.0
    bias_sigma_mps2: float = 0.0
    bias_walk_mps3_rthz: float = 0.0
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
                and self.bias_walk_mps3_rthz == 0.0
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
        bias, 0.1 deg noise.

        Bias random walk (in-run drift): the MPU-9150's datasheet (InvenSense PS-MPU-9150A, rev
        4.3) states noise density and zero-rate offset over temperature but no in-run bias
        stability or rate random walk, so the walk is the one PX4's and RotorS's Gazebo IMU model
        flies, whose noise densities the figures above already are (twice the ADIS16448
        datasheet's): gyro 3.8785e-5 rad/s^2/rtHz (2 x 4 deg/h/rtHz, 0.13 deg/s in 1 h),
        accelerometer 6e-3 m/s^3/rtHz (0.36 m/s^2 = 37 mg in 1 h, the order of the MPU's
        zero-g offset drift over temperature)."""
        return cls(
            gps=GpsParams(rate_hz=5.0, latency_s=0.1, pos_sigma_m=2.5 / CEP_PER_SIGMA,
                          alt_sigma_m=3.5, pos_corr_time_s=60.0, vel_sigma_mps=0.05, quant_m=0.01),
            gyro=GyroParams(rate_hz=50.0, noise_density_radps_rthz=3.4e-4, bandwidth_hz=20.0,
                            bias_sigma_radps=0.3 * DEG, bias_walk_radps2_rthz=3.8785e-5, lag_s=0.0083,
                            quant_radps=1000.0 * DEG / 65536.0,
                            range_radps=500.0 * DEG),
            accel=AccelParams(rate_hz=50.0, noise_density_mps2_rthz=4e-3, bandwidth_hz=20.0,
                              bias_sigma_mps2=0.020 * 9.80665, bias_walk_mps3_rthz=6e-3, lag_s=0.0085,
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


# ----- the per-step law, in the numba subset (gnc.jit compiles it; uncompiled it is the oracle) -----
# A suite's constants as one float64 array (a lockstep batch stacks a row per suite, sim.loop.batch):
# the sample intervals [steps] of gps, gyro, accel, ahrs, baro, airspeed, vanes, the GPS latency
# [steps], the GPS and AHRS Gauss-Markov and noise terms, each sensor's noise, quantum and range,
# the turn-on biases, the origin's height [m], GPS extrapolation, and (flag, b, c) of each lag.
K_N = 0  # 0..6: sample intervals
K_N_LAT = 7
K_GPS = 8  # a, pos sigma, alt sigma, vel sigma, quantum
K_AHRS = 13  # a, roll/pitch sigma, heading sigma, noise, quantum
K_GYRO, K_ACC, K_BARO, K_AS, K_VANE = 18, 21, 24, 26, 29  # (sigma, quantum[, range]) of each
K_B_GYRO, K_B_ACC, K_B_AHRS, K_B_BARO, K_B_AS, K_B_VANE = 31, 34, 37, 40, 41, 42  # turn-on biases
K_H0, K_EXTRAPOLATE = 44, 45
K_LAG = 46  # (has a lag, b, c) per lag channel: p q r ax ay az roll pitch heading p_static q_dyn alpha beta
N_LAG_CHANNELS = 13
K_WALK = K_LAG + 3 * N_LAG_CHANNELS  # gyro, accel: the bias walk's step sigma per sample (walk sqrt(interval))
N_SCONST = K_WALK + 2
# ... and its state: the step, the read position in the block of normals, the lags' last inputs
# and outputs, the held outputs (gyro 3, accel 3, ahrs 3, baro, pitot, vanes 2, airspeed), the GPS
# and AHRS Gauss-Markov errors, the latest released fix (t, n, e, alt, vn, ve, vd), the gyro's and
# the accelerometer's walked biases (3 + 3, on top of the turn-on biases), and the queue
# of fixes not released yet (head, count; the queue itself is its own array, a row per fix:
# release step, then the fix).
T_K, T_I, T_HAS_LAG = 0, 1, 2
T_LAG_IN, T_LAG = 3, 16
T_OUT = 29  # 14
T_GM_GPS, T_GM_AHRS = 43, 46
T_FIX, T_HAS_FIX = 49, 56
T_Q_HEAD, T_Q_N = 57, 58
T_WALK_GYRO, T_WALK_ACC = 59, 62
N_SSTATE = 65
N_QUEUE_COLUMNS = 8
# what measure_law writes: the navigation estimate's pos, vel, euler, omega, accel (AircraftState's
# arrays in order), airspeed, alpha, beta; then for the readings the fix's time, position and
# altitude, the barometer's pressure and height, the differential pressure
R_NAV, R_AIRSPEED, R_ALPHA, R_BETA = 0, 15, 16, 17
R_FIX_T, R_FIX_N, R_FIX_E, R_FIX_ALT, R_BARO_PA, R_BARO_ALT, R_DIFF_PA = 18, 19, 20, 21, 22, 23, 24
N_RESULT = 25
NORMALS_PER_STEP = 28  # the most normals one step reads from the block
_floor = math.floor  # CPython's (an int); the compiled law uses np.floor (the same float once multiplied back)


def _quantise(x: float, q: float) -> float:
    """x to the nearest multiple of q [its unit] (half up)."""
    return _floor(x / q + 0.5) * q


def _clip(x: float, lim: float) -> float:
    return -lim if x < -lim else (lim if x > lim else x)


def _triad(st, c, buf, i, k, out, y0, y1, y2, kc, kb, kw, sw):
    """One sample of a three-axis inertial sensor (gyro or accelerometer) into st[out:out + 3]:
    clip(quantise(lagged truth y + turn-on bias c[kb:] + walked bias st[kw:] + noise)), with the
    noise sigma, quantum and limit at c[kc:]. The bias walks by sw a sample from the first sample's
    zero, its normals read only when it walks. Returns the next unread normal of buf."""
    s, qs, lim = c[kc], c[kc + 1], c[kc + 2]
    if sw > 0.0 and k > 0:
        st[kw] += sw * buf[i + 3]
        st[kw + 1] += sw * buf[i + 4]
        st[kw + 2] += sw * buf[i + 5]
    x0 = y0 + c[kb] + st[kw] + s * buf[i]
    x1 = y1 + c[kb + 1] + st[kw + 1] + s * buf[i + 1]
    x2 = y2 + c[kb + 2] + st[kw + 2] + s * buf[i + 2]
    if qs > 0.0:
        x0, x1, x2 = _quantise(x0, qs), _quantise(x1, qs), _quantise(x2, qs)
    st[out], st[out + 1], st[out + 2] = _clip(x0, lim), _clip(x1, lim), _clip(x2, lim)
    return i + (6 if sw > 0.0 else 3)


def measure_law(st, c, queue, buf, t, pn, pe, pd, vn, ve, vd, roll, pitch, heading, p, q, r, ax, ay, az, airspeed,
                alpha, beta, res) -> None:
    """One step of every sensor and the navigation estimate (SensorSuite.measure) into res (R_*).
    st, c, queue: the suite's state, constants and fix queue (T_*, K_*); buf: the block of
    normals (st[T_I] + NORMALS_PER_STEP <= len(buf): its caller draws the next block before);
    t [s] and the truth: NED position [m], velocity [m/s], roll, pitch, heading [rad], body rates
    [rad/s], specific force FRD [m/s^2], true airspeed [m/s], alpha, beta [rad]."""
    k = int(st[T_K])
    st[T_K] = k + 1
    i = int(st[T_I])
    h0 = c[K_H0]
    alt_msl = h0 - pd
    p_static = isa_pressure_pa(alt_msl)
    q_dyn = 0.5 * p_static / (R_AIR_J_PER_KGK * _max1(ISA_T0_K - ISA_LAPSE_K_PER_M * alt_msl)) * airspeed * airspeed
    u = (p, q, r, ax, ay, az, roll, pitch, heading, p_static, q_dyn, alpha, beta)
    # first-order lags on the channels that have one (heading through wrapped differences)
    y = np.empty(N_LAG_CHANNELS)
    for j in range(N_LAG_CHANNELS):
        y[j] = u[j]
        if st[T_HAS_LAG] != 0.0 and c[K_LAG + 3 * j] != 0.0:
            b, cc = c[K_LAG + 3 * j + 1], c[K_LAG + 3 * j + 2]
            py, pu = st[T_LAG + j], st[T_LAG_IN + j]
            if j == 8:
                y[j] = _wrap(py + b * _wrap(pu - py) + cc * _wrap(u[j] - pu))
            else:
                y[j] = py + b * (pu - py) + cc * (u[j] - pu)
    for j in range(N_LAG_CHANNELS):
        st[T_LAG_IN + j] = u[j]
        st[T_LAG + j] = y[j]
    st[T_HAS_LAG] = 1.0
    o = T_OUT
    # GPS: fix sampled now, released n_lat steps later
    if k % int(c[K_N]) == 0:
        a, sp, sa, sv, qm = c[K_GPS], c[K_GPS + 1], c[K_GPS + 2], c[K_GPS + 3], c[K_GPS + 4]
        g = T_GM_GPS
        if k > 0:
            st[g] = a * st[g] + sp * buf[i]
            st[g + 1] = a * st[g + 1] + sp * buf[i + 1]
            st[g + 2] = a * st[g + 2] + sa * buf[i + 2]
        x, e_, h = pn + st[g], pe + st[g + 1], -pd + st[g + 2]
        if qm > 0.0:
            x, e_, h = _quantise(x, qm), _quantise(e_, qm), _quantise(h, qm)
        slot = (int(st[T_Q_HEAD]) + int(st[T_Q_N])) % queue.shape[0]
        qr = queue[slot]
        qr[0], qr[1], qr[2], qr[3], qr[4] = k + c[K_N_LAT], t, x, e_, h
        qr[5], qr[6], qr[7] = vn + sv * buf[i + 3], ve + sv * buf[i + 4], vd + sv * buf[i + 5]
        st[T_Q_N] += 1.0
        i += 6
    # the fixes released by now; the first call takes the first fix (the receiver was already running)
    while st[T_Q_N] > 0.0 and (queue[int(st[T_Q_HEAD]), 0] <= k or st[T_HAS_FIX] == 0.0):
        head = int(st[T_Q_HEAD])
        for j in range(7):
            st[T_FIX + j] = queue[head, 1 + j]
        st[T_HAS_FIX] = 1.0
        st[T_Q_HEAD] = (head + 1) % queue.shape[0]
        st[T_Q_N] -= 1.0
    ft, fn, fe, falt = st[T_FIX], st[T_FIX + 1], st[T_FIX + 2], st[T_FIX + 3]
    fvn, fve, fvd = st[T_FIX + 4], st[T_FIX + 5], st[T_FIX + 6]
    # gyro, accelerometer: clip(quantise(lagged + turn-on bias + walked bias + noise)); the walk
    # steps once a sample from the first sample's zero (its normals only when it walks)
    if k % int(c[K_N + 1]) == 0:
        i = _triad(st, c, buf, i, k, o, y[0], y[1], y[2], K_GYRO, K_B_GYRO, T_WALK_GYRO, c[K_WALK])
    if k % int(c[K_N + 2]) == 0:
        i = _triad(st, c, buf, i, k, o + 3, y[3], y[4], y[5], K_ACC, K_B_ACC, T_WALK_ACC, c[K_WALK + 1])
    # AHRS: lagged truth + bias + Gauss-Markov wander + white noise, quantised
    if k % int(c[K_N + 3]) == 0:
        a, srp, shd, sn, qs = c[K_AHRS], c[K_AHRS + 1], c[K_AHRS + 2], c[K_AHRS + 3], c[K_AHRS + 4]
        g = T_GM_AHRS
        if k > 0:
            st[g] = a * st[g] + srp * buf[i]
            st[g + 1] = a * st[g + 1] + srp * buf[i + 1]
            st[g + 2] = a * st[g + 2] + shd * buf[i + 2]
        b = K_B_AHRS
        x0 = y[6] + c[b] + st[g] + sn * buf[i + 3]
        x1 = y[7] + c[b + 1] + st[g + 1] + sn * buf[i + 4]
        x2 = y[8] + c[b + 2] + st[g + 2] + sn * buf[i + 5]
        if qs > 0.0:
            x0, x1, x2 = _quantise(x0, qs), _quantise(x1, qs), _quantise(x2, qs)
        st[o + 6], st[o + 7], st[o + 8] = x0, x1, _wrap(x2)
        i += 6
    # barometer: static pressure + bias + noise, quantised, to height above the origin
    if k % int(c[K_N + 4]) == 0:
        s, qs = c[K_BARO], c[K_BARO + 1]
        x = y[9] + c[K_B_BARO] + s * buf[i]
        st[o + 9] = _quantise(x, qs) if qs > 0.0 else x
        i += 1
    baro_pa = st[o + 9]
    baro_alt = isa_altitude_m(baro_pa) - h0
    # pitot: dynamic pressure + bias + noise, clipped to the range, quantised
    if k % int(c[K_N + 5]) == 0:
        s, qs, lim = c[K_AS], c[K_AS + 1], c[K_AS + 2]
        x = _clip(y[10] + c[K_B_AS] + s * buf[i], lim)
        x = _quantise(x, qs) if qs > 0.0 else x
        st[o + 10] = x
        # density floor: a runaway state far above the troposphere must not divide by zero
        rho = isa_density_kgpm3(baro_alt + h0)
        st[o + 13] = math.sqrt(2.0 * (0.0 if 0.0 > x else x) / (1e-6 if 1e-6 > rho else rho))
        i += 1
    # vanes
    if k % int(c[K_N + 6]) == 0:
        s, qs = c[K_VANE], c[K_VANE + 1]
        b = K_B_VANE
        x0, x1 = y[11] + c[b] + s * buf[i], y[12] + c[b + 1] + s * buf[i + 1]
        if qs > 0.0:
            x0, x1 = _quantise(x0, qs), _quantise(x1, qs)
        st[o + 11], st[o + 12] = x0, x1
        i += 2
    st[T_I] = i
    if c[K_EXTRAPOLATE] != 0.0:
        tau = t - ft
        nn, ne = fn + fvn * tau, fe + fve * tau
    else:
        nn, ne = fn, fe
    res[0], res[1], res[2], res[3], res[4], res[5] = nn, ne, -baro_alt, fvn, fve, fvd
    for j in range(9):
        res[6 + j] = st[o + 6 + j] if j < 3 else st[o + j - 3]  # ahrs, then gyro and accel
    res[R_AIRSPEED], res[R_ALPHA], res[R_BETA] = st[o + 13], st[o + 11], st[o + 12]
    res[R_FIX_T], res[R_FIX_N], res[R_FIX_E], res[R_FIX_ALT] = ft, fn, fe, falt
    res[R_BARO_PA], res[R_BARO_ALT], res[R_DIFF_PA] = baro_pa, baro_alt, st[o + 10]


LAWS = compile_laws(globals(), ("isa_pressure_pa", "isa_altitude_m", "_max1", "isa_density_kgpm3", "_wrap",
                                "_quantise", "_clip", "_triad", "measure_law"), subset={"_floor": np.floor})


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
    _MAX_NORMALS_PER_STEP = NORMALS_PER_STEP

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
        self._c, self._st = np.zeros(N_SCONST), np.zeros(N_SSTATE)
        self._queue = np.zeros((1, N_QUEUE_COLUMNS))
        self._buf = np.zeros(0)
        self._law = LAWS.measure_law if LAWS is not None else None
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
        n = (every(g.rate_hz), every(gy.rate_hz), every(ac.rate_hz), every(ah.rate_hz),
             every(ba.rate_hz), every(asp.rate_hz), every(va.rate_hz))
        self.effective_rates_hz = tuple(1.0 / (m * dt) for m in n)
        n_lat = round(g.latency_s / dt)
        c = self._c
        c[K_N:K_N + 7], c[K_N_LAT] = n, n_lat
        gps_dt = n[0] * dt
        a = math.exp(-gps_dt / g.pos_corr_time_s)
        b = math.sqrt(-math.expm1(-2.0 * gps_dt / g.pos_corr_time_s))
        c[K_GPS:K_GPS + 5] = (a, b * g.pos_sigma_m, b * g.alt_sigma_m, g.vel_sigma_mps, g.quant_m)
        ahrs_dt = n[3] * dt
        a = math.exp(-ahrs_dt / ah.corr_time_s)
        b = math.sqrt(-math.expm1(-2.0 * ahrs_dt / ah.corr_time_s))
        c[K_AHRS:K_AHRS + 5] = (a, b * ah.roll_pitch_sigma_rad, b * ah.heading_sigma_rad, ah.noise_rad, ah.quant_rad)
        lag_s = (gy.lag_s,) * 3 + (ac.lag_s,) * 3 + (ah.lag_s,) * 3 + (ba.lag_s, asp.lag_s) + (va.lag_s,) * 2
        for j, x in enumerate(lag_s):
            if x > 0.0:
                c[K_LAG + 3 * j:K_LAG + 3 * j + 3] = (1.0, *_lag_coeffs(x, dt))
        c[K_GYRO:K_GYRO + 3] = (gy.noise_sigma_radps, gy.quant_radps, gy.range_radps)
        c[K_ACC:K_ACC + 3] = (ac.noise_sigma_mps2, ac.quant_mps2, ac.range_mps2)
        c[K_WALK:K_WALK + 2] = (gy.bias_walk_radps2_rthz * math.sqrt(n[1] * dt),
                                ac.bias_walk_mps3_rthz * math.sqrt(n[2] * dt))
        c[K_BARO:K_BARO + 2] = (ba.noise_pa, ba.quant_pa)
        c[K_AS:K_AS + 3] = (asp.noise_pa, asp.quant_pa, asp.range_pa)
        c[K_VANE:K_VANE + 2] = (va.noise_rad, va.quant_rad)
        z = rng.standard_normal(19).tolist()  # turn-on biases, then stationary GM starts
        c[K_B_GYRO:K_B_GYRO + 3] = (gy.bias_sigma_radps * z[0], gy.bias_sigma_radps * z[1], gy.bias_sigma_radps * z[2])
        c[K_B_ACC:K_B_ACC + 3] = (ac.bias_sigma_mps2 * z[3], ac.bias_sigma_mps2 * z[4], ac.bias_sigma_mps2 * z[5])
        c[K_B_AHRS:K_B_AHRS + 3] = (ah.roll_pitch_bias_sigma_rad * z[6], ah.roll_pitch_bias_sigma_rad * z[7],
                                    ah.heading_bias_sigma_rad * z[8])
        c[K_B_BARO] = ba.bias_sigma_pa * z[9]
        c[K_B_AS] = asp.bias_sigma_pa * z[10]
        c[K_B_VANE:K_B_VANE + 2] = (va.bias_sigma_rad * z[11], va.bias_sigma_rad * z[12])
        c[K_H0], c[K_EXTRAPOLATE] = self._h0, g.extrapolate
        st = self._st
        st[T_GM_GPS:T_GM_GPS + 3] = (g.pos_sigma_m * z[13], g.pos_sigma_m * z[14], g.alt_sigma_m * z[15])
        st[T_GM_AHRS:T_GM_AHRS + 3] = (ah.roll_pitch_sigma_rad * z[16], ah.roll_pitch_sigma_rad * z[17],
                                       ah.heading_sigma_rad * z[18])
        # fixes waiting for release: at most latency / interval + 1, and the one taken at the first step
        self._queue = np.zeros((n_lat // n[0] + 3, N_QUEUE_COLUMNS))
        if self._law is not None:
            _warm_up(self)

    def law_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(state, constants, fix queue, block of normals): the arrays measure_law advances for this
        suite, its own (a lockstep batch flies them; measure() then must not be called)."""
        return self._st, self._c, self._queue, self._buf

    def next_block(self) -> np.ndarray:
        """The next block of normals from the suite's generator (measure_law's buf), read from its start."""
        self._buf = self._rng.standard_normal(NORMALS_PER_STEP * self._BLOCK_STEPS)
        self._st[T_I] = 0.0
        return self._buf

    def measure(self, truth: AircraftState, air: AirSample, readings: bool = True
                ) -> tuple[AircraftState, SensorReadings | None]:
        """The navigation estimate and the raw readings at this step.

        truth: the plant's state (its airspeed, alpha and beta already include the air);
        air: the wind model's sample for this step (not used by the present sensor models,
        passed so a model of air-driven effects has it). Ideal sensors return `truth` itself.
        readings=False skips building the readings (None instead): the same estimate and the
        same random stream, for a caller that does not log them."""
        self._k += 1
        if self.ideal:
            return truth, (self._readings_of_truth(truth) if readings else None)
        if self._st[T_I] + NORMALS_PER_STEP > len(self._buf):
            self.next_block()
        t = truth.t_s
        args = (truth.pos_ned_m.tolist() + truth.vel_ned_mps.tolist() + truth.euler_rad.tolist()
                + truth.omega_frd_radps.tolist() + truth.accel_frd_mps2.tolist()
                + [truth.airspeed_mps, float(truth.alpha_rad), float(truth.beta_rad)])
        pn, pe, pd, vn, ve, vd, roll, pitch, hd, p, q, r, ax, ay, az, va, alpha, beta = args
        res = np.empty(N_RESULT)
        law = self._law
        # compiled for finite inputs; uncompiled (CPython's own NaN and error semantics) otherwise
        if law is None or not math.isfinite(t + sum(args)):
            law = measure_law
        law(self._st, self._c, self._queue, self._buf, t, pn, pe, pd, vn, ve, vd, roll, pitch, hd, p, q, r, ax, ay,
            az, va, alpha, beta, res)
        f = res.tolist()
        nav = _make_state(t, res[0:3], res[3:6], res[6:9], res[9:12], f[R_AIRSPEED], f[R_ALPHA], f[R_BETA],
                          res[12:15], tuple(f[:12]))
        if not readings:
            return nav, None
        rd = SensorReadings(t, f[R_FIX_N], f[R_FIX_E], f[R_FIX_ALT], f[3], f[4], f[5], f[R_FIX_T], f[9], f[10],
                            f[11], f[12], f[13], f[14], f[6], f[7], f[8], f[R_BARO_PA], f[R_BARO_ALT], f[R_DIFF_PA],
                            f[R_AIRSPEED], f[R_ALPHA], f[R_BETA])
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


_WARM = False


def _warm_up(suite: SensorSuite) -> None:
    """Once per process, from the first suite that flies the compiled law (before a flight's clock
    starts): load it from numba's cache with the argument types measure() calls it with."""
    global _WARM
    if _WARM:
        return
    suite._law(suite._st.copy(), suite._c, suite._queue.copy(), np.zeros(NORMALS_PER_STEP), 0.0, 0.0, 0.0, -100.0,
               13.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -9.8, 13.0, 0.0, 0.0, np.empty(N_RESULT))
    _WARM = True
