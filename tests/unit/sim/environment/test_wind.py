"""Wind field: mean wind direction and profile, MIL-F-8785C Dryden statistics over long seeded
runs, rotational turbulence, 1-cos gusts, determinism, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.linalg import expm

from skyscout.sim.environment import wind as wind_module
from skyscout.sim.environment.wind import (
    DRYDEN_MAX_AGL_M,
    DRYDEN_MIN_AGL_M,
    FT,
    KT,
    GustParams,
    WindField,
    WindParams,
    dryden_low_altitude,
    second_order_step,
    sigma_p_radps,
)

DT = 0.02  # the 50 Hz control step


def fly(params: WindParams, n: int, alt_agl_m: float = 100.0, airspeed_mps: float = 13.0,
        seed: int = 1, down_m: float | None = None) -> np.ndarray:
    """(n, 6) columns vel_n, vel_e, vel_d, p, q, r from n calls of sample() in level flight."""
    f = WindField(params, np.random.default_rng(seed), DT)
    pos = np.array([0.0, 0.0, -alt_agl_m if down_m is None else down_m])
    out = np.empty((n, 6))
    for k in range(n):
        a = f.sample(k * DT, pos, alt_agl_m, airspeed_mps)
        out[k, :3] = a.vel_ned_mps
        out[k, 3:] = a.omega_frd_radps
    return out


def autocorr(x: np.ndarray, max_lag: int) -> np.ndarray:
    """Normalised sample autocorrelation for lags 0..max_lag (FFT, zero-padded)."""
    x = x - x.mean()
    n = len(x)
    f = np.fft.rfft(x, 2 * n)
    r = np.fft.irfft(f * np.conj(f))[: max_lag + 1] / np.arange(n, n - max_lag - 1, -1)
    return r / r[0]


# ---- mean wind -------------------------------------------------------------------------------

@pytest.mark.parametrize("from_deg", [0, 45, 90, 135, 180, 225, 270, 315])
def test_mean_wind_blows_away_from_its_from_direction(from_deg):
    # GIVEN 5 m/s of calm mean wind from from_deg WHEN sampled THEN the air moves toward from+180
    v = fly(WindParams.from_deg(from_deg=from_deg, speed_mps=5.0), 3)[-1]
    f = math.radians(from_deg)
    # 1e-12 m/s: rounding of cos/sin
    np.testing.assert_allclose(v[:3], [-5.0 * math.cos(f), -5.0 * math.sin(f), 0.0], atol=1e-12)
    np.testing.assert_array_equal(v[3:], 0.0)


def test_wind_from_270_pushes_east():
    v = fly(WindParams.from_deg(from_deg=270, speed_mps=5.0), 1)[0]
    assert v[1] == pytest.approx(5.0, abs=1e-12)  # east
    assert v[0] == pytest.approx(0.0, abs=1e-12)  # 1e-12 m/s: rounding


def _wind_seen_by(plant, wind: WindParams, seconds: float = 4.0) -> np.ndarray:
    """(n, 3) ground velocity minus air-relative velocity [m/s, NED] along a trim flight north
    through the wind field: the wind the plant actually applied, step by step."""
    from skyscout.gnc.frames import ned_from_frd
    from skyscout.sim.core.plant import InitialCondition

    ic = InitialCondition(pos_ne_m=(0.0, 0.0), alt_m=100.0, heading_rad=0.0, airspeed_mps=13.0)
    s = plant.reset(ic)
    cmd = plant.trim_cmd()
    f = WindField(wind, np.random.default_rng(0), DT)
    out = []
    for k in range(int(seconds / DT)):
        s = plant.step(cmd, f.sample(k * DT, s.pos_ned_m, s.alt_m, s.airspeed_mps), DT)
        a, b, V = s.alpha_rad, s.beta_rad, s.airspeed_mps
        v_rel_frd = V * np.array([math.cos(a) * math.cos(b), math.sin(b), math.sin(a) * math.cos(b)])
        out.append(s.vel_ned_mps - ned_from_frd(*s.euler_rad) @ v_rel_frd)
    return np.array(out)


def test_wind_from_270_pushes_the_linear_plant_east():
    from skyscout.sim.plants.linear.plant import LinearPlant

    w = _wind_seen_by(LinearPlant(), WindParams.from_deg(from_deg=270, speed_mps=5.0))
    np.testing.assert_allclose(w, np.tile([0.0, 5.0, 0.0], (len(w), 1)), atol=1e-9)  # 1e-9 m/s: rounding


@pytest.mark.jsbsim
def test_wind_from_270_pushes_the_jsbsim_plant_east():
    pytest.importorskip("jsbsim")
    from skyscout.sim.plants.jsbsim.plant import JsbsimPlant

    w = _wind_seen_by(JsbsimPlant(), WindParams.from_deg(from_deg=270, speed_mps=5.0))
    # 1e-9 m/s: rounding of JSBSim's ft/s state read back in one frame
    np.testing.assert_allclose(w, np.tile([0.0, 5.0, 0.0], (len(w), 1)), atol=1e-9)


def test_calm_field_hands_one_read_only_sample_while_the_mean_wind_holds():
    """GIVEN no turbulence and no gusts THEN a constant profile returns the same read-only sample
    every step (the JSBSim plant then skips rewriting it), and a log profile a new one when the
    height changes the mean wind, with the values of a fresh computation."""
    f = WindField(WindParams.from_deg(from_deg=270.0, speed_mps=5.0), np.random.default_rng(0), DT)
    pos = np.array([0.0, 0.0, -100.0])
    a = f.sample(0.0, pos, 100.0, 13.0)
    b = f.sample(DT, pos, 80.0, 13.0)
    assert a is b
    assert not a.vel_ned_mps.flags.writeable and not a.omega_frd_radps.flags.writeable
    np.testing.assert_allclose(a.vel_ned_mps, [0.0, 5.0, 0.0], atol=1e-12)
    g = WindField(WindParams.from_deg(from_deg=270.0, speed_mps=5.0, profile="log"), np.random.default_rng(0), DT)
    c, d, e = g.sample(0.0, pos, 100.0, 13.0), g.sample(DT, pos, 100.0, 13.0), g.sample(2 * DT, pos, 50.0, 13.0)
    assert c is d and d is not e
    assert e.vel_ned_mps[1] == pytest.approx(g.mean_speed_mps(50.0), rel=1e-12)
    assert e.vel_ned_mps[1] < c.vel_ned_mps[1]


def test_log_profile_follows_the_log_law():
    p = WindParams(speed_mps=5.0, profile="log", ref_height_m=6.096, roughness_m=0.03)
    f = WindField(p, np.random.default_rng(0), DT)
    assert f.mean_speed_mps(6.096) == pytest.approx(5.0, rel=1e-12)  # rel 1e-12: rounding of the logs
    # u(h1)/u(h2) = ln(h1/z0)/ln(h2/z0), independent of the reference
    assert f.mean_speed_mps(100.0) / f.mean_speed_mps(50.0) == pytest.approx(
        math.log(100 / 0.03) / math.log(50 / 0.03), rel=1e-12)  # rel 1e-12: rounding
    hs = np.linspace(0.05, 300.0, 200)
    us = [f.mean_speed_mps(h) for h in hs]
    assert np.all(np.diff(us) > 0.0)  # stronger with height
    assert f.mean_speed_mps(0.02) == 0.0  # below the roughness length: no wind
    # and sample() uses it at the height AGL
    v = fly(p, 1, alt_agl_m=100.0)[0]
    assert np.hypot(v[0], v[1]) == pytest.approx(f.mean_speed_mps(100.0), rel=1e-12)  # rel 1e-12: rounding


# ---- Dryden scales and statistics ------------------------------------------------------------

def test_dryden_scales_match_mil_f_8785c_at_100_m():
    # notes: at 100 m AGL L_u ~ 263 m, L_w = 100 m, sigma_u ~ 1.06 / 2.13 / 3.19 m/s
    for w20_kt, sigma_u in ((15, 1.06), (30, 2.13), (45, 3.19)):
        s = dryden_low_altitude(100.0, w20_kt * KT)
        assert s.sigma_u_mps == pytest.approx(sigma_u, abs=0.01)  # 0.01 m/s: notes' rounding
        assert s.sigma_v_mps == s.sigma_u_mps
        assert s.sigma_w_mps == pytest.approx(0.1 * w20_kt * KT, rel=1e-12)  # rel 1e-12: rounding
        assert s.L_u_m == pytest.approx(263.0, abs=1.0)  # 1 m: notes' rounding
        assert s.L_w_m == 100.0
    # outside 10..1000 ft the edge values hold
    assert dryden_low_altitude(1.0, 7.7) == dryden_low_altitude(10 * FT, 7.7)
    assert dryden_low_altitude(900.0, 7.7) == dryden_low_altitude(1000 * FT, 7.7)


def test_second_order_step_is_the_exact_discretisation():
    # Phi = expm(A d), Q = integral of Phi B B^T Phi^T (Van Loan), against the closed form
    A = np.array([[0.0, 1.0], [-1.0, -2.0]])
    G = np.array([[0.0], [2.0]])
    for d in (1e-4, 2.6e-3, 0.05, 0.7, 3.0):
        M = expm(np.block([[-A, G @ G.T], [np.zeros((2, 2)), A.T]]) * d)
        Phi = M[2:, 2:].T
        Q = Phi @ M[:2, 2:]
        e, l11, l21, l22 = second_order_step(d)
        # 1e-10: expm rounding
        np.testing.assert_allclose(e * np.array([[1 + d, d], [-d, 1 - d]]), Phi, rtol=1e-10, atol=1e-14)
        L = np.array([[l11, 0.0], [l21, l22]])
        np.testing.assert_allclose(L @ L.T, Q, rtol=1e-6, atol=1e-15)  # 1e-6: expm's rounding at d^3
        np.testing.assert_allclose(Phi @ Phi.T + Q, np.eye(2), atol=1e-12)  # stationary P = I


# long runs shared by the statistics tests: (alt AGL, airspeed, steps) -> (n, 6)
RUNS = {"100m": (100.0, 13.0, 600_000), "50m": (50.0, 20.0, 300_000)}


@pytest.fixture(scope="module")
def light_runs():
    p = WindParams(turbulence="light")
    return {k: fly(p, n, alt_agl_m=h, airspeed_mps=V, seed=11) for k, (h, V, n) in RUNS.items()}


@pytest.mark.parametrize("run", list(RUNS))
def test_dryden_sigmas_within_10_percent_of_the_spec(light_runs, run):
    # GIVEN light turbulence at a height AGL WHEN flown for ~600 longitudinal correlation
    # lengths THEN each linear sigma is within 10 % of MIL-F-8785C (statistical spread ~3 %)
    h, V, n = RUNS[run]
    s = dryden_low_altitude(h, 15 * KT)
    x = light_runs[run]
    # no mean wind: from_rad = 0, so u points south (toward), v west, w down
    assert np.std(x[:, 0]) == pytest.approx(s.sigma_u_mps, rel=0.10)
    assert np.std(x[:, 1]) == pytest.approx(s.sigma_v_mps, rel=0.10)  # 10 %: the spec band
    assert np.std(x[:, 2]) == pytest.approx(s.sigma_w_mps, rel=0.10)  # 10 %: the spec band
    assert abs(np.mean(x[:, 2])) < 0.1 * s.sigma_w_mps  # zero-mean turbulence


@pytest.mark.parametrize("run", list(RUNS))
def test_dryden_autocorrelation_matches_theory(light_runs, run):
    # longitudinal R_u = exp(-x/L_u); transverse R_w = (1 - x/(2 L_w)) exp(-x/L_w), x = V tau
    h, V, n = RUNS[run]
    s = dryden_low_altitude(h, 15 * KT)
    x = light_runs[run]
    lags = np.arange(0, int(2.5 * s.L_w_m / (V * DT)), 25)
    r_u = autocorr(x[:, 0], lags[-1])[lags]
    r_w = autocorr(x[:, 2], lags[-1])[lags]
    xi = V * DT * lags
    # 0.1: 3 sigma (Bartlett) of a sample autocorrelation at lags ~L_u over ~600 L_u; an L off
    # by 2x, or MIL-HDBK-1797's halved L_w, moves the curves by > 0.18
    np.testing.assert_allclose(r_u, np.exp(-xi / s.L_u_m), atol=0.1)
    np.testing.assert_allclose(r_w, (1 - xi / (2 * s.L_w_m)) * np.exp(-xi / s.L_w_m), atol=0.1)
    # the transverse form crosses zero at x = 2 L_w, a longitudinal one never does
    k2 = np.argmin(np.abs(xi - 2 * s.L_w_m))
    assert abs(r_w[k2]) < 0.1


def test_rotational_turbulence_rms_matches_mil_f_8785c(light_runs):
    h, V, _ = RUNS["100m"]
    s = dryden_low_altitude(h, 15 * KT)
    b = 1.7
    x = light_runs["100m"]
    L, sw, sv = s.L_w_m, s.sigma_w_mps, s.sigma_v_mps

    def phi_t(w, sig, Ls):  # one-sided Dryden transverse spectrum [(m/s)^2 / (rad/s)]
        z = Ls * w / V
        return sig**2 * Ls / (math.pi * V) * (1 + 3 * z * z) / (1 + z * z) ** 2

    sq = math.sqrt(quad(lambda w: (w / V) ** 2 / (1 + (4 * b * w / (math.pi * V)) ** 2)
                        * phi_t(w, sw, L), 0, np.inf, limit=400)[0])
    sr = math.sqrt(quad(lambda w: (w / V) ** 2 / (1 + (3 * b * w / (math.pi * V)) ** 2)
                        * phi_t(w, sv, s.L_v_m), 0, np.inf, limit=400)[0])
    assert np.std(x[:, 3]) == pytest.approx(sigma_p_radps(sw, L, b), rel=0.10)  # 10 %: the spec band
    assert np.std(x[:, 4]) == pytest.approx(sq, rel=0.10)  # 10 %: against the numeric integral
    assert np.std(x[:, 5]) == pytest.approx(sr, rel=0.10)  # of the MIL-F-8785C r spectrum
    # roll-rate turbulence is a first-order process with time constant 4b / (pi V)
    lag = round(4 * b / (math.pi * V) / DT)
    assert autocorr(x[:, 3], lag)[lag] == pytest.approx(math.exp(-lag * DT * math.pi * V / (4 * b)),
                                                        abs=0.03)  # 0.03: ~10^5 time constants


def test_rotational_turbulence_signs_follow_the_plants_convention(light_runs):
    # the plants' aerodynamics see body rates minus air rates, so a downward gust growing along
    # the path is a nose-down air rotation, q_air = -dw/dx, and a gust to the right of the
    # turbulence u axis growing along the path is r_air = +dv/dx
    x = light_runs["100m"]
    dw = np.diff(x[:, 2])
    dv = np.diff(x[:, 1] * -1.0)  # from_rad = 0: u points south, so v (its right) points west
    assert np.corrcoef(x[1:, 4], -dw)[0, 1] > 0.3
    assert np.corrcoef(x[1:, 5], dv)[0, 1] > 0.3
    assert abs(np.corrcoef(x[1:, 3], dw)[0, 1]) < 0.02  # p independent of w


def test_height_above_ground_not_above_origin_sets_the_turbulence():
    # GIVEN raised terrain: 100 m AGL but 500 m above the origin WHEN sampled THEN the air is
    # bit-identical to 100 m AGL over the origin, and differs from 500 m AGL
    p = WindParams(turbulence="moderate", speed_mps=5.0, profile="log")
    over_flat = fly(p, 2000, alt_agl_m=100.0, seed=5)
    over_hill = fly(p, 2000, alt_agl_m=100.0, seed=5, down_m=-500.0)
    high = fly(p, 2000, alt_agl_m=500.0, seed=5, down_m=-500.0)
    np.testing.assert_array_equal(over_flat, over_hill)
    assert not np.array_equal(over_flat, high)


def test_turbulence_is_frozen_in_space():
    # standing still in the air (airspeed 0) the field does not evolve
    x = fly(WindParams(turbulence="light"), 200, airspeed_mps=0.0)
    assert np.ptp(x[:, :3], axis=0).max() == 0.0
    assert np.all(np.std(fly(WindParams(turbulence="light"), 200)[:, :3], axis=0) > 0.0)


def test_jsbsim_model_leaves_only_mean_and_gusts():
    p = WindParams.from_deg(from_deg=90, speed_mps=4.0, turbulence="severe", model="jsbsim")
    assert p.turbulence_w20_mps == pytest.approx(45 * KT)  # what the plant is given
    x = fly(p, 500)
    # 1e-12 m/s: rounding
    np.testing.assert_allclose(x, np.tile([0.0, -4.0, 0.0, 0, 0, 0], (500, 1)), atol=1e-12)
    assert WindParams(turbulence="light", w20_mps=3.0).turbulence_w20_mps == 3.0


# ---- gusts -----------------------------------------------------------------------------------

def test_one_minus_cosine_gust_shape():
    # GIVEN a 3 m/s gust from the south (pushes north) with a 2 m/s updraft, over 60 m from t = 1 s
    g = GustParams.from_deg(start_s=1.0, length_m=60.0, amplitude_mps=3.0, from_deg=180,
                            vertical_mps=2.0)
    V = 13.0
    x = fly(WindParams(gusts=(g,)), 600, airspeed_mps=V)
    t = np.arange(600) * DT
    s = V * (t - 1.0)  # distance flown into the gust
    inside = (s >= 0) & (s < 60.0)
    expect = np.where(inside, 0.5 * (1 - np.cos(2 * np.pi * s / 60.0)), 0.0)
    np.testing.assert_allclose(x[:, 0], 3.0 * expect, atol=1e-9)  # 1e-9 m/s: distance summed
    np.testing.assert_allclose(x[:, 2], -2.0 * expect, atol=1e-9)  # updraft = negative down
    np.testing.assert_allclose(x[:, 1], 0.0, atol=1e-12)  # 1e-12 m/s: rounding
    # the peak is the amplitude (to the sampling of the shape, 1e-3 m/s) and it lasts 60 m / V
    assert x[:, 0].max() == pytest.approx(3.0, abs=1e-3)
    active = t[x[:, 0] > 0]
    assert active[-1] - active[0] == pytest.approx(60.0 / V, abs=2 * DT)  # first/last samples
    assert np.all(x[t < 1.0, :3] == 0.0) and np.all(x[t > 1.0 + 60.0 / V + DT, :3] == 0.0)


def test_gust_adds_to_mean_wind_and_turbulence_stream_unchanged():
    g = GustParams(start_s=0.5, length_m=30.0, amplitude_mps=2.0)
    base = WindParams(turbulence="light", speed_mps=3.0)
    a = fly(base, 300, seed=4)
    b = fly(WindParams(turbulence="light", speed_mps=3.0, gusts=(g,)), 300, seed=4)
    d = b[:, 0] - a[:, 0]
    assert d.min() == pytest.approx(-2.0, abs=1e-3)  # from north: pushes south
    np.testing.assert_array_equal(a[:, 3:], b[:, 3:])


# ---- determinism and bad input ---------------------------------------------------------------

def test_same_seed_bit_identical_different_seed_different():
    p = WindParams.from_deg(from_deg=30, speed_mps=5.0, turbulence="moderate",
                            gusts=[{"start_s": 2.0, "length_m": 40.0, "amplitude_mps": 3.0}])
    a, b, c = fly(p, 3000, seed=9), fly(p, 3000, seed=9), fly(p, 3000, seed=10)
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - c).max() > 0.1


@pytest.mark.parametrize("kw,match", [
    ({"speed_mps": -1.0}, r"wind\.speed_mps must be >= 0 m/s \(got -1\.0\)"),
    ({"speed_mps": float("nan")}, r"wind\.speed_mps must be finite \(got nan\)"),
    ({"from_rad": float("inf")}, r"wind\.from_rad must be finite \(got inf\)"),
    ({"profile": "power"}, r"wind\.profile must be constant or log \(got 'power'\)"),
    ({"turbulence": "extreme"}, r"wind\.turbulence must be one of .*'severe'.* \(got 'extreme'\)"),
    ({"model": "dryden"}, r"wind\.model must be project or jsbsim \(got 'dryden'\)"),
    ({"roughness_m": 0.0}, r"wind\.roughness_m must be > 0 m \(got 0\.0\)"),
    ({"ref_height_m": 0.01}, r"wind\.ref_height_m must exceed roughness_m \(got 0\.01\)"),
    ({"w20_mps": -2.0}, r"wind\.w20_mps must be >= 0 m/s \(got -2\.0\)"),
    ({"w20_mps": float("nan")}, r"wind\.w20_mps must be finite \(got nan\)"),
    ({"wingspan_m": 0.0}, r"wind\.wingspan_m must be > 0 m \(got 0\.0\)"),
    # the gusts check has two halves: the container must be a tuple, and each item a GustParams
    pytest.param({"gusts": [GustParams(1.0, 10.0, 1.0)]}, r"wind\.gusts must be a tuple of GustParams",
                 id="gusts-as-a-list"),
    pytest.param({"gusts": ({"start_s": 1.0, "length_m": 10.0, "amplitude_mps": 1.0},)},
                 r"wind\.gusts must be a tuple of GustParams", id="gusts-tuple-holding-a-dict"),
])
def test_bad_wind_params_are_rejected(kw, match):
    with pytest.raises(ValueError, match=match):
        WindParams(**kw)


@pytest.mark.parametrize("kw,match", [
    ({"length_m": 0.0}, r"gust\.length_m must be > 0 m \(got 0\.0\)"),
    ({"start_s": -1.0}, r"gust\.start_s must be >= 0 s \(got -1\.0\)"),
    ({"amplitude_mps": float("nan")}, r"gust\.amplitude_mps must be finite \(got nan\)"),
    ({"from_rad": float("inf")}, r"gust\.from_rad must be finite \(got inf\)"),
])
def test_bad_gusts_are_rejected(kw, match):
    base = dict(start_s=1.0, length_m=10.0, amplitude_mps=1.0)
    with pytest.raises(ValueError, match=match):
        GustParams(**(base | kw))



def test_a_bad_gust_in_yaml_form_is_rejected_by_the_gust_check():
    # WindParams.from_deg builds the GustParams from the YAML dicts, so their own check names the field
    with pytest.raises(ValueError, match=r"gust\.length_m must be > 0 m \(got -5\.0\)"):
        WindParams.from_deg(gusts=[{"start_s": 1.0, "length_m": -5.0, "amplitude_mps": 1.0}])

def test_bad_dt_is_rejected():
    with pytest.raises(ValueError, match=r"dt_s must be > 0 s \(got 0\.0\)"):
        WindField(WindParams(), np.random.default_rng(0), 0.0)


needs_numba = pytest.mark.skipif(wind_module.LAWS is None, reason="numba not importable or NUMBA_DISABLE_JIT")


def _random_field_pair(rng) -> tuple[WindField, WindField]:
    """One seeded random wind (profile, mean wind, turbulence level or W20, rotational or not,
    gusts) as two fields on the same seed: the second flies its law uncompiled."""
    kw = dict(speed_mps=float(rng.choice([0.0, rng.uniform(0, 12)])), from_deg=float(rng.uniform(-360, 720)),
              profile=str(rng.choice(["constant", "log"])),
              turbulence=str(rng.choice(["none", "light", "moderate", "severe"])),
              rotational=bool(rng.random() < 0.8), model=str(rng.choice(["project", "project", "jsbsim"])))
    if rng.random() < 0.2:
        kw["w20_mps"] = float(rng.uniform(0, 20))
    gusts = [dict(start_s=float(rng.uniform(0, 20)), length_m=float(rng.uniform(1, 120)),
                  amplitude_mps=float(rng.uniform(-5, 5)), from_deg=float(rng.uniform(0, 360)),
                  vertical_mps=float(rng.uniform(-2, 2))) for _ in range(int(rng.integers(0, 3)))]
    params = WindParams.from_deg(gusts=gusts, **kw)
    seed = int(rng.integers(1 << 30))
    compiled = WindField(params, np.random.default_rng(seed), DT)
    oracle = WindField(params, np.random.default_rng(seed), DT)
    oracle._law = None
    return compiled, oracle


@needs_numba
def test_the_compiled_wind_law_is_the_uncompiled_one_bit_for_bit():
    """GIVEN seeded random winds (both profiles, every turbulence level, rotational or not,
    gusts) flown through random heights (through the Dryden band's edges and below the log
    profile's roughness) and airspeeds (zero and negative too) WHEN sampled with the compiled law
    and with the uncompiled one (the oracle; the single source of both) THEN every sample agrees
    in every bit, over block refills of the normals."""
    rng = np.random.default_rng(42)
    for _ in range(60):
        a, b = _random_field_pair(rng)
        alt, va = float(rng.uniform(-5, 400)), float(rng.uniform(-1, 20))
        for k in range(int(rng.integers(50, 1500))):
            alt += float(rng.normal(0, 0.5))
            va = max(-1.0, va + float(rng.normal(0, 0.1)))
            if rng.random() < 0.01:
                va = 0.0
            if rng.random() < 0.01:
                alt = float(rng.choice([0.0, 0.03, DRYDEN_MIN_AGL_M, DRYDEN_MAX_AGL_M, -0.0]))
            x, y = a.sample(k * DT, None, alt, va), b.sample(k * DT, None, alt, va)
            assert x.vel_ned_mps.tobytes() + x.omega_frd_radps.tobytes() == \
                y.vel_ned_mps.tobytes() + y.omega_frd_radps.tobytes(), (k, a.params)


def test_non_finite_inputs_fly_the_uncompiled_wind_law():
    """A NaN height or airspeed gives what the uncompiled law gives (NaN air), not whatever the
    compiled code makes of NaN."""
    f = WindField(WindParams.from_deg(speed_mps=4.0, turbulence="light"), np.random.default_rng(3), DT)
    f.sample(0.0, None, 100.0, 13.0)
    air = f.sample(DT, None, math.nan, 13.0)
    assert np.isnan(air.vel_ned_mps).all()


def test_law_arrays_are_the_fields_own_and_next_block_reads_from_the_start():
    f = WindField(WindParams.from_deg(speed_mps=4.0, turbulence="light"), np.random.default_rng(3), DT)
    st, c, gusts, buf = f.law_arrays()
    assert st.shape == (wind_module.N_WSTATE,) and c.shape == (wind_module.N_WCONST,) and gusts.shape == (0, 7)
    block = f.next_block()
    assert block.shape == (wind_module.NORMALS_PER_STEP * WindField._BLOCK_STEPS,) and st[wind_module.W_I] == 0.0
    assert f.law_arrays()[3] is block


def test_every_sample_is_read_only_so_the_plants_kernels_see_one_array_type():
    """A turbulent or gusty sample's arrays are read-only as a calm one's: the linear plant's
    kernel, loaded once for read-only air (LinearPlant's warm-up), is not loaded again for
    writable arrays inside a flight's clock."""
    for params in (WindParams(speed_mps=3.0), WindParams.from_deg(speed_mps=3.0, turbulence="light"),
                   WindParams.from_deg(gusts=[{"start_s": 0.0, "length_m": 30.0, "amplitude_mps": 2.0}])):
        air = WindField(params, np.random.default_rng(1), DT).sample(0.0, None, 100.0, 13.0)
        assert not air.vel_ned_mps.flags.writeable and not air.omega_frd_radps.flags.writeable, params


@needs_numba
def test_a_field_that_flies_the_compiled_law_loads_it_when_made():
    """Before a flight's clock starts (the field is made before the loop): the first turbulent
    field of a process loads the compiled law."""
    WindField(WindParams.from_deg(speed_mps=3.0, turbulence="light"), np.random.default_rng(1), DT)
    assert wind_module._WARM and wind_module.LAWS.air_step.signatures
