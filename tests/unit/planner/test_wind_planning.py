"""skyscout.planner.wind: ground radius at the highest ground speed, the bank a ground arc needs in wind,
trochoidal turns (constant bank in the air frame), and wind-aware plans that hold their bank."""

from __future__ import annotations

import math

import numpy as np
import pytest

import skyscout.planner.wind as pw
from skyscout.planner import geometry as geo
from skyscout.planner.map import CircleZone, Inflated, NoFlyMap, PolygonZone
from skyscout.planner.path import PlannerParams, Pose2D
from skyscout.planner.replan import segments_clear
from skyscout.planner.wind import (
    WindPlan,
    air_heading_rad,
    ground_turn_radius_m,
    plan_bank_profile,
    plan_in_wind,
    required_bank_rad,
    trochoid_turn,
    wind_from,
)

G = 9.80665
VA = 13.0


def _exact_trochoid_end(c0, c1, d, wind, bank):
    """End point [m] of a constant-bank air-frame turn from ground course c0 to c1 (closed form)."""
    om = G * math.tan(bank) / VA
    p0, p1 = air_heading_rad(c0, VA, wind), air_heading_rad(c1, VA, wind)
    dpsi = geo.mod2pi(d * (p1 - p0))
    t = dpsi / om
    return np.array([VA * (math.sin(p0 + d * dpsi) - math.sin(p0)) / (d * om) + wind[0] * t,
                     -VA * (math.cos(p0 + d * dpsi) - math.cos(p0)) / (d * om) + wind[1] * t])


def test_ground_radius_is_the_still_air_radius_scaled_by_the_top_ground_speed():
    bank = math.radians(20.0)
    r0 = ground_turn_radius_m(VA, 0.0, bank)
    assert r0 == pytest.approx(VA ** 2 / (G * math.tan(bank)), rel=1e-12)
    assert ground_turn_radius_m(VA, 8.0, bank) == pytest.approx(r0 * ((VA + 8.0) / VA) ** 2, rel=1e-12)


def test_required_bank_downwind_upwind_and_in_still_air():
    r = 100.0
    assert float(required_bank_rad(0.3, r, VA, (0.0, 0.0))) == pytest.approx(math.atan(VA ** 2 / (G * r)), abs=1e-12)
    w = wind_from(8.0, math.pi)  # from the south: the air moves north
    assert w[0] == pytest.approx(8.0) and w[1] == pytest.approx(0.0, abs=1e-12)
    down = float(required_bank_rad(0.0, r, VA, w))
    up = float(required_bank_rad(math.pi, r, VA, w))
    assert down == pytest.approx(math.atan((VA + 8) ** 2 / (G * r)), abs=1e-12)
    assert up == pytest.approx(math.atan((VA - 8) ** 2 / (G * r)), abs=1e-12)
    # crosswind: ground speed sqrt(Va^2 - W^2), lift tilted across the track by the crab
    cross = float(required_bank_rad(math.pi / 2, r, VA, w))
    vg = math.sqrt(VA ** 2 - 64.0)
    assert cross == pytest.approx(math.atan(vg ** 2 / (G * r * (vg / VA))), abs=1e-12)


def test_trochoid_turns_are_g1_end_on_the_course_and_never_need_more_bank_on_seeded_winds():
    rng = np.random.default_rng(7)
    bank = math.radians(20.0)
    for _ in range(200):
        w = wind_from(rng.uniform(0.0, 9.0), rng.uniform(-math.pi, math.pi))
        c0, c1 = rng.uniform(-math.pi, math.pi, 2)
        d = float(rng.choice([-1.0, 1.0]))
        segs = trochoid_turn(np.zeros(2), c0, c1, d, VA, w, bank)
        assert segs
        for a, b in zip(segs, segs[1:]):
            assert np.hypot(*(a.end_ne_m - b.start_ne_m)) < 1e-9
            assert abs(geo.wrap_angle(a.end_heading_rad - b.start_heading_rad)) < 1e-9
        assert abs(geo.wrap_angle(segs[-1].end_heading_rad - c1)) < 1e-9
        assert all(np.sign(s.radius_m) == d for s in segs)
        # 1e-3 rad: the radius is the widest of 5 courses per 15 deg piece, the bank is sampled finer
        assert plan_bank_profile(segs, VA, w, math.radians(0.05)).max() <= bank + 1e-3


def test_in_still_air_a_trochoid_turn_is_one_circle():
    bank = math.radians(25.0)
    segs = trochoid_turn(np.array([10.0, 20.0]), 0.2, 2.0, 1.0, VA, (0.0, 0.0), bank)
    r = VA ** 2 / (G * math.tan(bank))
    assert all(s.radius_m == pytest.approx(r, rel=1e-12) for s in segs)
    np.testing.assert_allclose([s.center_ne_m for s in segs], np.tile(segs[0].center_ne_m, (len(segs), 1)), atol=1e-9)
    assert sum(s.sweep_rad for s in segs) == pytest.approx(1.8, abs=1e-12)


def test_trochoid_arcs_converge_to_the_exact_trochoid_as_pieces_shrink(monkeypatch):
    """The arcs take the widest radius of each piece (first-order conservative): with 1 deg pieces
    the end point is within 1.5 m of the closed-form air-frame turn drifted by the wind."""
    monkeypatch.setattr(pw, "_PIECE_RAD", math.radians(1.0))
    rng = np.random.default_rng(11)
    bank = math.radians(20.0)
    for _ in range(40):
        w = wind_from(rng.uniform(0.0, 9.0), rng.uniform(-math.pi, math.pi))
        c0, c1 = rng.uniform(-math.pi, math.pi, 2)
        d = float(rng.choice([-1.0, 1.0]))
        segs = trochoid_turn(np.zeros(2), c0, c1, d, VA, w, bank)
        # 1.5 m: ~0.8 m per degree of piece measured at 15, 10 and 7.5 deg, linear in the piece
        assert np.hypot(*(segs[-1].end_ne_m - _exact_trochoid_end(c0, c1, d, w, bank))) < 1.5


@pytest.fixture(scope="module")
def map1():
    return NoFlyMap(np.array([[0.0, 0.0], [1000.0, 1000.0]]), (
        PolygonZone(np.array([[300.0, 200.0], [300.0, 400.0], [500.0, 400.0], [500.0, 200.0]])),
        CircleZone(np.array([700.0, 600.0]), 80.0),
        PolygonZone(np.array([[620.0, 80.0], [620.0, 260.0], [760.0, 260.0], [760.0, 80.0]])),
        PolygonZone(np.array([[250.0, 600.0], [150.0, 800.0], [400.0, 820.0]]))))


@pytest.mark.parametrize("from_deg", [180.0, 270.0])
def test_wind_aware_plans_hold_their_bank_where_the_wind_blind_one_exceeds_the_limit(map1, from_deg):
    params = PlannerParams()
    start, goal = Pose2D(np.array([100.0, 100.0]), 0.0), np.array([900.0, 900.0])
    # 9 m/s: the wind-blind plan's turns then need more than the guidance limit downwind from
    # either direction (at 8 m/s from 270 deg its sharpest turn needs 34.6-34.9 deg, measured)
    w = wind_from(9.0, math.radians(from_deg))
    bank = math.radians(20.0)
    blind = plan_in_wind(map1, start, goal, None, params, WindPlan(w, "none"))
    assert plan_bank_profile(blind.segments, VA, w).max() > math.radians(35.0)  # the guidance limit
    infl = Inflated.build(map1, params.margin_m - 1e-6)  # 1e-6 m: arcs planned to touch the margin
    for mode in ("radius", "trochoid"):
        res = plan_in_wind(map1, start, goal, None, params, WindPlan(w, mode, bank, 50.0))
        assert res.status == "ok", res.reason
        assert plan_bank_profile(res.segments, VA, w, math.radians(0.1)).max() <= bank + 1e-3  # 1e-3 rad: sampling
        assert segments_clear(infl, res.segments).all()
        segs = res.segments
        assert max(np.hypot(*(a.end_ne_m - b.start_ne_m)) for a, b in zip(segs, segs[1:])) < 1e-6
        np.testing.assert_allclose(segs[-1].end_ne_m, goal, atol=1e-6)
        # the lead-in: a straight from the start before the first turn
        assert segs[0].kind == "line" and segs[0].length_m >= 50.0 - 1e-9
        np.testing.assert_allclose(segs[0].start_ne_m, start.pos_ne_m, atol=0)


def test_wind_plan_rejects_a_wind_faster_than_the_aircraft(map1):
    res = plan_in_wind(map1, Pose2D(np.array([100.0, 100.0]), 0.0), np.array([900.0, 900.0]), None, PlannerParams(),
                       WindPlan((14.0, 0.0), "radius"))
    assert res.status == "no_path" and "below the airspeed" in res.reason


def test_scenario_wind_plan_uses_the_mean_wind_it_blows_from():
    from skyscout.sim.config.scenario import SCENARIO_DIR, load_scenario

    sc = load_scenario(SCENARIO_DIR / "map1-heading0.yaml").with_overrides(
        {"wind": {"speed_mps": 6.0, "from_deg": 90.0}, "planner": {"wind_aware": "trochoid"}})
    wp = sc.wind_plan()
    np.testing.assert_allclose(wp.wind_ne_mps, (0.0, -6.0), atol=1e-12)  # from the east: the air moves west
    assert wp.mode == "trochoid" and wp.bank_rad == pytest.approx(math.radians(20.0))
