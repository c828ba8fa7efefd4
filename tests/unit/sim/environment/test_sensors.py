"""Sensor suite: ideal = truth, noise / bias / correlation statistics against their parameters,
rates, latency, quantisation, lags, the barometric and pitot conversions, determinism, bad input."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from skyscout.gnc.state import AircraftState
from skyscout.sim.core.plant import CALM
from skyscout.sim.environment import sensors as sensors_module
from skyscout.sim.environment.sensors import (
    CEP_PER_SIGMA,
    AccelParams,
    AhrsParams,
    AirspeedParams,
    BaroParams,
    GpsParams,
    GyroParams,
    SensorParams,
    SensorReadings,
    SensorSuite,
    VaneParams,
    isa_altitude_m,
    isa_density_kgpm3,
    isa_pressure_pa,
)

DT = 0.02  # the 50 Hz control step
IDEAL = SensorParams.ideal()


def cruise(t_s: float, north_m: float = 0.0, alt_m: float = 100.0, heading_rad: float = 0.3,
           airspeed_mps: float = 13.0) -> AircraftState:
    """Straight level flight north at 13 m/s (ground speed = airspeed)."""
    return AircraftState(t_s, np.array([north_m, 5.0, -alt_m]), np.array([13.0, 0.0, 0.0]),
                         np.array([0.02, 0.05, heading_rad]), np.array([0.01, -0.02, 0.03]),
                         airspeed_mps, 0.06, -0.01, np.array([0.1, 0.0, -9.8]))


def run(params: SensorParams, n: int, seed: int = 0, origin_alt_m: float = 0.0, **kw) -> np.ndarray:
    """(n, 23) readings over n steps of cruise."""
    s = SensorSuite(params, np.random.default_rng(seed), DT, origin_alt_m=origin_alt_m)
    return np.asarray([s.measure(cruise(k * DT, north_m=13.0 * k * DT, **kw), CALM)[1]
                       for k in range(n)])


COL = {name: i for i, name in enumerate(SensorReadings._fields)}


def only(**subs) -> SensorParams:
    """Ideal sensors except the ones given."""
    return dataclasses.replace(IDEAL, **subs)


# ---- ideal -----------------------------------------------------------------------------------

def test_ideal_profile_returns_the_truth_itself():
    s = SensorSuite(IDEAL, np.random.default_rng(0), DT, origin_alt_m=350.0)
    for k in range(5):
        truth = cruise(k * DT, alt_m=80.0 + k)
        nav, rd = s.measure(truth, CALM)
        assert nav is truth
        assert rd.gps_pos_n_m == truth.pos_ned_m[0] and rd.baro_alt_m == truth.alt_m
        assert rd.gyro_q_radps == truth.omega_frd_radps[1] and rd.airspeed_mps == truth.airspeed_mps
        assert rd.ahrs_heading_rad == truth.heading_rad and rd.alpha_vane_rad == truth.alpha_rad
        # the FCC's own conversions invert exactly: pressure -> height, q -> airspeed
        # 1e-6 m: ISA pow round trip
        assert isa_altitude_m(rd.baro_pa) - 350.0 == pytest.approx(truth.alt_m, abs=1e-6)
        assert math.sqrt(2 * rd.diff_pressure_pa / isa_density_kgpm3(350.0 + truth.alt_m)) == \
            pytest.approx(13.0, rel=1e-12)
    assert SensorParams.from_profile("ideal").is_ideal and not SensorParams.fcc().is_ideal


# ---- GPS -------------------------------------------------------------------------------------

def test_gps_rate_and_latency():
    # GIVEN a noiseless 5 Hz GPS with 0.1 s latency and no extrapolation
    p = only(gps=GpsParams(rate_hz=5.0, latency_s=0.1, extrapolate=False))
    s = SensorSuite(p, np.random.default_rng(0), DT)
    fix_t, nav_n = [], []
    for k in range(100):
        nav, rd = s.measure(cruise(k * DT, north_m=13.0 * k * DT), CALM)
        fix_t.append(rd.gps_fix_t_s)
        nav_n.append(nav.pos_ned_m[0])
    fix_t, t = np.array(fix_t), np.arange(100) * DT
    # THEN after the primed first fix, each fix arrives 0.1 s after its time of validity,
    # a new one every 0.2 s, and the position is the truth at the fix time
    assert np.all(fix_t[:5] == 0.0)
    new = np.flatnonzero(np.diff(fix_t) > 0) + 1  # steps at which a new fix is released
    np.testing.assert_allclose(np.diff(t[new]), 0.2, atol=1e-9)  # 1e-9 s: rounding of k * dt
    np.testing.assert_allclose(t[new] - fix_t[new], 0.1, atol=1e-9)  # released 0.1 s late
    np.testing.assert_allclose(nav_n, 13.0 * fix_t, atol=1e-9)  # 1e-9 m: rounding
    age = (t - fix_t)[5:]
    # 1e-9 s: rounding
    assert age.min() == pytest.approx(0.1, abs=1e-9) and age.max() == pytest.approx(0.28, abs=1e-9)


def test_gps_extrapolation_cancels_hold_and_latency_in_straight_flight():
    p = only(gps=GpsParams(rate_hz=5.0, latency_s=0.1))
    s = SensorSuite(p, np.random.default_rng(0), DT)
    for k in range(60):
        truth = cruise(k * DT, north_m=13.0 * k * DT)
        nav, _ = s.measure(truth, CALM)
        assert nav.pos_ned_m[0] == pytest.approx(truth.pos_ned_m[0], abs=1e-9)  # 1e-9 m: rounding


def test_gps_position_error_is_gauss_markov_with_its_sigma_and_correlation_time():
    # a 1 s correlation time (same code path as the 60 s default) so 2000 s hold ~2000 of them
    p = only(gps=GpsParams(rate_hz=5.0, pos_sigma_m=2.0, alt_sigma_m=3.0, pos_corr_time_s=1.0,
                           extrapolate=False))
    n = 100_000
    x = run(p, n, seed=3)
    fix_t = x[:, COL["gps_fix_t_s"]]
    _, first = np.unique(fix_t, return_index=True)
    err_n = (x[first, COL["gps_pos_n_m"]] - 13.0 * fix_t[first])
    err_h = x[first, COL["gps_alt_m"]] - 100.0
    assert np.std(err_n) == pytest.approx(2.0, rel=0.05)  # 5 %: ~2000 correlation times
    assert np.std(err_h) == pytest.approx(3.0, rel=0.05)  # 5 %: ~2000 correlation times
    lag = 5  # fixes: 1 s = one correlation time
    r = np.corrcoef(err_n[:-lag], err_n[lag:])[0, 1]
    # 0.06: 3.5 sigma of a lag-5 autocorrelation estimate from 1e4 fixes (sigma ~0.017); a
    # correlation time off by 2x moves r by > 0.2
    assert r == pytest.approx(math.exp(-1.0), abs=0.06)


def test_fcc_gps_figures():
    g = SensorParams.fcc().gps
    assert g.pos_sigma_m * CEP_PER_SIGMA == pytest.approx(2.5)  # 2.5 m CEP
    assert (g.rate_hz, g.latency_s, g.pos_corr_time_s, g.vel_sigma_mps) == (5.0, 0.1, 60.0, 0.05)


# ---- IMU, AHRS -------------------------------------------------------------------------------

def test_gyro_white_noise_sigma_from_density_and_bandwidth():
    p = only(gyro=GyroParams(noise_density_radps_rthz=3.4e-4, bandwidth_hz=20.0))
    x = run(p, 20_000)
    err = x[:, COL["gyro_p_radps"]] - 0.01
    assert np.std(err) == pytest.approx(3.4e-4 * math.sqrt(20.0), rel=0.03)  # 3 %: 2e4 samples
    assert abs(np.corrcoef(err[:-1], err[1:])[0, 1]) < 0.03  # white from sample to sample


def test_turn_on_biases_are_constant_in_a_run_and_spread_over_seeds():
    p = only(gyro=GyroParams(bias_sigma_radps=0.005), baro=BaroParams(bias_sigma_pa=6.0),
             vanes=VaneParams(bias_sigma_rad=0.02))
    per_seed = np.array([run(p, 3, seed=s)[:, [COL["gyro_r_radps"], COL["baro_pa"],
                                               COL["alpha_vane_rad"]]] for s in range(600)])
    assert np.all(np.ptp(per_seed, axis=1) == 0.0)  # constant within a run
    b = per_seed[:, 0, :] - [0.03, isa_pressure_pa(100.0), 0.06]
    np.testing.assert_allclose(np.std(b, axis=0), [0.005, 6.0, 0.02], rtol=0.09)  # 9 %: 600 seeds


def test_gyro_and_accel_bias_walks_grow_as_sigma_squared_t_over_seeds():
    """GIVEN a gyro and an accelerometer whose only error is a bias random walk (sigma 1e-3 rad/s
    /rtS, 2e-2 m/s^2/rtS) WHEN 400 seeded runs cruise for 8 s THEN the bias's variance across
    seeds at 2, 4 and 8 s is sigma^2 t within 20 % (the estimate's own scatter is sqrt(2/400) =
    7 %), it starts at zero, and increments over disjoint intervals are uncorrelated."""
    p = only(gyro=GyroParams(rate_hz=50.0, bias_walk_radps2_rthz=1e-3),
             accel=AccelParams(rate_hz=25.0, bias_walk_mps3_rthz=2e-2))
    steps = (100, 200, 400)
    x = np.array([run(p, 401, seed=s)[:, [COL["gyro_q_radps"], COL["accel_z_mps2"]]] for s in range(400)])
    b = x - [-0.02, -9.8]
    assert np.all(b[:, 0, :] == 0.0)  # the walk starts at the turn-on bias (zero here)
    for k in steps:
        t = k * DT
        np.testing.assert_allclose(np.var(b[:, k, :], axis=0), [1e-3 ** 2 * t, 2e-2 ** 2 * t], rtol=0.20)
    d1, d2 = b[:, 200, 0] - b[:, 0, 0], b[:, 400, 0] - b[:, 200, 0]
    assert abs(np.corrcoef(d1, d2)[0, 1]) < 0.15  # independent increments (0.05 sigma at 400 seeds)


def test_bias_walk_off_keeps_the_bias_constant_and_is_reproducible_by_seed():
    walk = only(gyro=GyroParams(bias_sigma_radps=0.005, bias_walk_radps2_rthz=1e-3))
    still = only(gyro=GyroParams(bias_sigma_radps=0.005))
    assert not walk.is_ideal and not dataclasses.replace(walk.gyro, bias_sigma_radps=0.0).is_ideal
    a, b, c, off = run(walk, 300, seed=3), run(walk, 300, seed=3), run(walk, 300, seed=4), run(still, 300, seed=3)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert np.ptp(off[:, COL["gyro_r_radps"]]) == 0.0  # disabled: the turn-on bias alone, constant
    assert np.ptp(a[:, COL["gyro_r_radps"]]) > 1e-3  # enabled: it wanders (sigma ~6e-3 rad/s over 6 s)
    assert off[0, COL["gyro_r_radps"]] == a[0, COL["gyro_r_radps"]]  # the same turn-on bias from the seed
    fcc = SensorParams.fcc()
    assert fcc.gyro.bias_walk_radps2_rthz == pytest.approx(3.8785e-5) and fcc.accel.bias_walk_mps3_rthz == 6e-3


def test_ahrs_wander_sigma_and_correlation_time_and_heading_wraps():
    p = only(ahrs=AhrsParams(roll_pitch_sigma_rad=0.02, heading_sigma_rad=0.04, corr_time_s=0.5))
    n = 60_000
    x = run(p, n, heading_rad=math.pi - 0.01)  # truth heading next to the wrap
    e_roll = x[:, COL["ahrs_roll_rad"]] - 0.02
    hd = x[:, COL["ahrs_heading_rad"]]
    assert np.all((hd >= -math.pi) & (hd < math.pi))
    e_hd = (hd - (math.pi - 0.01) + math.pi) % (2 * math.pi) - math.pi
    assert np.std(e_roll) == pytest.approx(0.02, rel=0.05)  # 5 %: 2400 correlation times
    assert np.std(e_hd) == pytest.approx(0.04, rel=0.05)  # 5 %: 2400 correlation times
    lag = 25  # 0.5 s
    # 0.055: 3.5 sigma of the lag-one-correlation-time estimate from 2400 correlation times
    assert np.corrcoef(e_roll[:-lag], e_roll[lag:])[0, 1] == pytest.approx(math.exp(-1), abs=0.055)


def test_sample_rate_holds_between_samples():
    p = only(gyro=GyroParams(rate_hz=10.0, noise_density_radps_rthz=1e-3))
    x = run(p, 100)[:, COL["gyro_p_radps"]]
    blocks = x.reshape(20, 5)  # 10 Hz at 50 Hz: new value every 5 steps
    assert np.all(np.ptp(blocks, axis=1) == 0.0)
    assert np.all(np.diff(blocks[:, 0]) != 0.0)


def test_quantisation_steps():
    fcc = SensorParams.fcc()
    x = run(fcc, 500)
    for col, step in (("baro_pa", fcc.baro.quant_pa), ("gyro_q_radps", fcc.gyro.quant_radps),
                      ("accel_z_mps2", fcc.accel.quant_mps2), ("diff_pressure_pa", fcc.airspeed.quant_pa),
                      ("beta_vane_rad", fcc.vanes.quant_rad), ("gps_pos_e_m", fcc.gps.quant_m)):
        k = x[:, COL[col]] / step
        np.testing.assert_allclose(k, np.round(k), atol=1e-6, err_msg=col)  # integer counts


def test_saturation_at_the_range():
    p = only(gyro=GyroParams(range_radps=0.015), airspeed=AirspeedParams(range_pa=50.0))
    x = run(p, 3)
    assert x[0, COL["gyro_p_radps"]] == 0.01 and x[0, COL["gyro_r_radps"]] == 0.015
    assert x[0, COL["diff_pressure_pa"]] == 50.0


# ---- baro and pitot --------------------------------------------------------------------------

def test_baro_noise_in_height_and_origin_reference():
    # MS5611 1.2 Pa RMS is ~0.1 m at 100 m above a 500 m origin
    p = only(baro=BaroParams(noise_pa=1.2))
    x = run(p, 20_000, origin_alt_m=500.0)
    h = x[:, COL["baro_alt_m"]]
    assert np.mean(h) == pytest.approx(100.0, abs=0.01)  # 0.01 m: 3 sigma of the mean
    dh_dp = 1.0 / (isa_pressure_pa(600.0) - isa_pressure_pa(601.0))
    assert np.std(h) == pytest.approx(1.2 * dh_dp, rel=0.03)  # 3 %: 2e4 white samples
    assert 0.09 < 1.2 * dh_dp < 0.12  # the datasheet's ~0.1 m


def test_pitot_airspeed_noise_from_dynamic_pressure_noise():
    p = only(airspeed=AirspeedParams(noise_pa=5.0))
    x = run(p, 20_000)
    v = x[:, COL["airspeed_mps"]]
    rho = isa_density_kgpm3(100.0)
    assert np.std(v) == pytest.approx(5.0 / (rho * 13.0), rel=0.04)  # dV = dq / (rho V)
    assert np.mean(v) == pytest.approx(13.0, abs=0.01)  # 0.01 m/s: noise bias ~ s^2/(2V^3 rho^2)


@pytest.mark.parametrize("lag_s", [0.0083, 0.05, 0.3])
def test_vane_lag_delays_a_ramp_by_exactly_the_lag(lag_s):
    # GIVEN a first-order lag WHEN alpha ramps THEN the output settles to the ramp, lag_s late
    # (shorter or longer than the 20 ms step alike: the truth is linear between samples)
    p = only(vanes=VaneParams(lag_s=lag_s))
    s = SensorSuite(p, np.random.default_rng(0), DT)
    rate = 0.1  # rad/s
    out = []
    for k in range(200):
        truth = dataclasses.replace(cruise(k * DT), alpha_rad=rate * k * DT)
        out.append(s.measure(truth, CALM)[1].alpha_vane_rad)
    t_end = 199 * DT
    # 1e-7 rad: what is left of the start-up transient, 0.1 lag_s e^(-4 s / lag_s)
    assert out[-1] == pytest.approx(rate * (t_end - lag_s), abs=1e-7)
    # and a step is smoothed, not passed: the first output after it is below the new value
    s = SensorSuite(p, np.random.default_rng(0), DT)
    s.measure(cruise(0.0), CALM)
    first = s.measure(dataclasses.replace(cruise(DT), alpha_rad=0.16), CALM)[1].alpha_vane_rad
    assert 0.06 < first < 0.16


def test_fcc_airspeed_scatter_is_the_in_flight_order():
    # notes: 0.5-1 m/s in-flight airspeed scatter at low speed (noise + residual offset)
    rows = np.array([run(SensorParams.fcc(), 50, seed=s)[:, COL["airspeed_mps"]] for s in range(200)])
    rms = np.sqrt(np.mean((rows[:, 10:] - 13.0) ** 2))
    assert 0.3 < rms < 1.0


# ---- determinism, overrides, bad input -------------------------------------------------------

def test_same_seed_bit_identical_different_seed_different():
    a, b, c = (run(SensorParams.fcc(), 400, seed=s) for s in (7, 7, 8))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_nav_estimate_is_built_from_the_readings():
    s = SensorSuite(SensorParams.fcc(), np.random.default_rng(2), DT)
    for k in range(30):
        nav, rd = s.measure(cruise(k * DT, north_m=13.0 * k * DT), CALM)
    assert nav.alt_m == rd.baro_alt_m and nav.airspeed_mps == rd.airspeed_mps
    assert tuple(nav.euler_rad) == (rd.ahrs_roll_rad, rd.ahrs_pitch_rad, rd.ahrs_heading_rad)
    assert tuple(nav.omega_frd_radps) == (rd.gyro_p_radps, rd.gyro_q_radps, rd.gyro_r_radps)
    assert nav.pos_ned_m[0] == pytest.approx(rd.gps_pos_n_m + rd.gps_vel_n_mps * (nav.t_s - rd.gps_fix_t_s))
    assert nav.is_finite()


def test_without_readings_the_estimate_and_the_stream_are_the_same():
    """measure(..., readings=False) (what the loop calls) gives the same navigation states, with
    their cached floats, as the full call, step after step."""
    a = SensorSuite(SensorParams.fcc(), np.random.default_rng(4), DT)
    b = SensorSuite(SensorParams.fcc(), np.random.default_rng(4), DT)
    for k in range(300):
        truth = cruise(k * DT, north_m=13.0 * k * DT)
        na, rd = a.measure(truth, CALM)
        nb, none = b.measure(truth, CALM, readings=False)
        assert none is None and rd is not None
        for f in ("pos_ned_m", "vel_ned_mps", "euler_rad", "omega_frd_radps", "accel_frd_mps2"):
            np.testing.assert_array_equal(getattr(na, f), getattr(nb, f))
        assert (na.t_s, na.airspeed_mps, na.alpha_rad, na.beta_rad) == (nb.t_s, nb.airspeed_mps, nb.alpha_rad,
                                                                         nb.beta_rad)
        assert na.floats == nb.floats == tuple(np.concatenate([nb.pos_ned_m, nb.vel_ned_mps, nb.euler_rad,
                                                               nb.omega_frd_radps]).tolist())


def test_profile_overrides():
    p = SensorParams.from_profile("fcc", {"gps": {"rate_hz": 10.0}, "baro": {"noise_pa": 0.0}})
    assert p.gps.rate_hz == 10.0 and p.gps.latency_s == 0.1 and p.baro.noise_pa == 0.0
    assert p.gyro == SensorParams.fcc().gyro
    for bad, match in (({"lidar": {}}, r"sensors\.lidar: unknown sensor \(known: \['gps'"),
                       ({"gps": {"rate": 5}}, r"sensors\.gps: unknown keys \['rate'\] \(known: .*'rate_hz'")):
        with pytest.raises(ValueError, match=match):
            SensorParams.from_profile("fcc", bad)
    with pytest.raises(ValueError, match=r"sensors\.profile must be ideal or fcc \(got 'perfect'\)"):
        SensorParams.from_profile("perfect")


@pytest.mark.parametrize("alt_m", [-500.0, 0.0, 12_000.0, 60_000.0])
def test_any_finite_state_gives_finite_readings(alt_m):
    # a diverging plant state is caught by the loop's fault check after the step; until then
    # the sensors must neither raise nor invent NaN (ISA beyond its range is clamped)
    s = SensorSuite(SensorParams.fcc(), np.random.default_rng(0), DT)
    for k in range(3):
        nav, rd = s.measure(cruise(k * DT, alt_m=alt_m, airspeed_mps=60.0), CALM)
        assert nav.is_finite() and np.isfinite(rd).all()


@pytest.mark.parametrize("make,match", [
    (lambda: GpsParams(pos_sigma_m=-1.0), r"sensors\.gps\.pos_sigma_m must be finite and >= 0 \(got -1\.0\)"),
    (lambda: GpsParams(rate_hz=0.0), r"sensors\.gps\.rate_hz must be > 0 Hz or None \(got 0\.0\)"),
    (lambda: GpsParams(pos_corr_time_s=0.0), r"sensors\.gps\.pos_corr_time_s must be > 0 s \(got 0\.0\)"),
    (lambda: GyroParams(noise_density_radps_rthz=float("nan")),
     r"sensors\.gyro\.noise_density_radps_rthz must be finite and >= 0 \(got nan\)"),
    (lambda: GyroParams(range_radps=0.0), r"sensors\.gyro\.range_radps must be > 0 \(got 0\.0\)"),
    (lambda: GyroParams(bias_walk_radps2_rthz=0.5),
     r"sensors\.gyro\.bias_walk_radps2_rthz must be at most 0\.01 rad/s\^2/sqrt\(Hz\).*\(got 0\.5\)"),
    (lambda: AccelParams(bias_walk_mps3_rthz=-1.0),
     r"sensors\.accel\.bias_walk_mps3_rthz must be finite and >= 0 \(got -1\.0\)"),
    (lambda: BaroParams(noise_pa=float("inf")), r"sensors\.baro\.noise_pa must be finite and >= 0 \(got inf\)"),
    (lambda: AhrsParams(corr_time_s=0.0), r"sensors\.ahrs\.corr_time_s must be > 0 s \(got 0\.0\)"),
    (lambda: VaneParams(lag_s=-0.1), r"sensors\.vanes\.lag_s must be finite and >= 0 \(got -0\.1\)"),
    (lambda: SensorSuite(only(gyro=GyroParams(rate_hz=100.0)), np.random.default_rng(0), DT),
     r"sensor rate 100\.0 Hz exceeds the control rate 50 Hz"),
    (lambda: SensorSuite(IDEAL, np.random.default_rng(0), float("nan")), r"dt_s must be > 0 s \(got nan\)"),
], ids=["gps.pos_sigma_m", "gps.rate_hz", "gps.pos_corr_time_s", "gyro.noise_density", "gyro.range",
        "gyro.bias_walk", "accel.bias_walk", "baro.noise_pa",
        "ahrs.corr_time_s", "vanes.lag_s", "rate_above_control_rate", "suite_dt_nan"])
def test_bad_sensor_params_are_rejected(make, match):
    with pytest.raises(ValueError, match=match):
        make()


needs_numba = pytest.mark.skipif(sensors_module.LAWS is None, reason="numba not importable or NUMBA_DISABLE_JIT")


def _random_params(rng) -> SensorParams:
    """The fcc sensors (or ideal ones) with seeded random rates, latencies, lags, ranges and quanta."""
    base = SensorParams.fcc() if rng.random() < 0.8 else IDEAL
    ch = {}
    if rng.random() < 0.5:
        ch["gps"] = dataclasses.replace(base.gps, rate_hz=float(rng.choice([1.0, 5.0, 10.0, 50.0])),
                                        latency_s=float(rng.choice([0.0, 0.1, 0.25, 1.0])),
                                        extrapolate=bool(rng.random() < 0.7), quant_m=float(rng.choice([0.0, 0.01])))
    if rng.random() < 0.5:
        ch["gyro"] = dataclasses.replace(base.gyro, rate_hz=float(rng.choice([25.0, 50.0])),
                                         lag_s=float(rng.choice([0.0, 0.01])),
                                         range_radps=float(rng.choice([math.inf, 0.5])))
    if rng.random() < 0.5:
        ch["ahrs"] = dataclasses.replace(base.ahrs, lag_s=float(rng.choice([0.0, 0.05])),
                                         quant_rad=float(rng.choice([0.0, 1e-4])))
    if rng.random() < 0.5:
        ch["airspeed"] = dataclasses.replace(base.airspeed, range_pa=float(rng.choice([math.inf, 50.0])),
                                             lag_s=float(rng.choice([0.0, 0.05])))
    if rng.random() < 0.3:
        ch["baro"] = dataclasses.replace(base.baro, quant_pa=float(rng.choice([0.0, 1.0])),
                                         rate_hz=float(rng.choice([10.0, 50.0])))
    return dataclasses.replace(base, **ch)


def _as_vector(s: AircraftState) -> bytes:
    return np.concatenate([s.pos_ned_m, s.vel_ned_mps, s.euler_rad, s.omega_frd_radps, s.accel_frd_mps2,
                           [s.airspeed_mps, s.alpha_rad, s.beta_rad, s.t_s]]).tobytes()


@needs_numba
def test_the_compiled_sensor_law_is_the_uncompiled_one_bit_for_bit():
    """GIVEN seeded random sensor suites (rates, GPS latency and extrapolation, lags, ranges,
    quanta, origin heights) measuring a wandering truth (headings through +-pi, airspeeds 0 and
    negative, saturating rates) WHEN measured by the compiled law and by the uncompiled one (the
    oracle; the single source of both) THEN estimates and readings agree in every bit, over block
    refills of the normals and the GPS fix queue."""
    rng = np.random.default_rng(8)
    for _ in range(60):
        params, seed, h0 = _random_params(rng), int(rng.integers(1 << 30)), float(rng.uniform(-50, 800))
        a = SensorSuite(params, np.random.default_rng(seed), DT, origin_alt_m=h0)
        b = SensorSuite(params, np.random.default_rng(seed), DT, origin_alt_m=h0)
        b._law = None
        x = rng.normal(0, 1, 18)
        x[2], x[15] = -100.0, 13.0
        for k in range(int(rng.integers(20, 1500))):
            x += rng.normal(0, 0.05, 18)
            x[8] = (x[8] + 3.3) % 6.6 - 3.3
            if rng.random() < 0.01:
                x[8] = rng.choice([math.pi - 1e-9, -math.pi])
            if rng.random() < 0.005:
                x[15] = rng.choice([0.0, -1.0, 60.0])
            v = np.array(x[0:15])
            truth = AircraftState(k * DT, v[0:3], v[3:6], v[6:9], v[9:12], float(x[15]), float(x[16]), float(x[17]),
                                  v[12:15])
            (na, ra), (nb, rb) = a.measure(truth, CALM), b.measure(truth, CALM)
            assert _as_vector(na) == _as_vector(nb) and na.floats == nb.floats and ra == rb, (k, params)


def test_non_finite_truth_is_measured_by_the_uncompiled_sensor_law():
    """A NaN in the truth reaches the uncompiled law, which fails as CPython fails on it (the
    vane's NaN quantised), rather than whatever the compiled code would make of it."""
    s = SensorSuite(SensorParams.fcc(), np.random.default_rng(0), DT)
    s.measure(cruise(0.0), CALM)
    with pytest.raises(ValueError, match="cannot convert float NaN to integer"):
        s.measure(dataclasses.replace(cruise(DT), alpha_rad=math.nan), CALM)
