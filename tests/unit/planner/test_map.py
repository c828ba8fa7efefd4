"""No-fly map: problems of bad maps, signed clearance, and the exact inflated-zone checks of whole
lines and arcs against dense sampling. Frame (north, east) [m]."""

import math

import numpy as np
import pytest

from skyscout.planner.map import CircleZone, Inflated, NoFlyMap, PolygonZone, random_map

EXT = np.array([[0.0, 0.0], [1000.0, 1000.0]])
SQUARE = PolygonZone(np.array([[0.0, 0.0], [0.0, 100.0], [100.0, 100.0], [100.0, 0.0]]) + 400.0)


def _problems(*zones):
    return NoFlyMap(EXT, tuple(zones)).problems()


def test_valid_map_has_no_problems():
    assert _problems(SQUARE, CircleZone(np.array([700.0, 600.0]), 80.0)) == []


@pytest.mark.parametrize(
    "zone, key, words",
    [
        (PolygonZone(np.array([[0.0, 0.0], [10.0, 10.0]]) + 300), "no_fly[1].polygon_ne_m", "at least 3"),
        (
            PolygonZone(np.array([[0.0, 0.0], [100.0, 100.0], [100.0, 0.0], [0.0, 100.0]]) + 300),
            "no_fly[1].polygon_ne_m",
            "self-intersecting",
        ),
        (
            PolygonZone(np.array([[0.0, 0.0], [50.0, 0.0], [100.0, 0.0]]) + 300),
            "no_fly[1].polygon_ne_m",
            "self-intersecting",
        ),  # collinear: folds back on itself
        (
            PolygonZone(np.array([[0.0, 0.0], [0.0, 0.0], [100.0, 0.0], [0.0, 100.0]]) + 300),
            "no_fly[1].polygon_ne_m",
            "repeated",
        ),
        (
            PolygonZone(np.array([[1100.0, 900.0], [1100.0, 1100.0], [1150.0, 950.0]])),
            "no_fly[1].polygon_ne_m",
            "entirely outside",
        ),
        (PolygonZone(np.array([[0.0, 0.0], [np.nan, 1.0], [1.0, 0.0]]) + 300), "no_fly[1].polygon_ne_m", "finite"),
        (CircleZone(np.array([500.0, 500.0]), 0.0), "no_fly[1].circle.radius_m", "> 0"),
        (CircleZone(np.array([500.0, 500.0]), -5.0), "no_fly[1].circle.radius_m", "> 0"),
        (CircleZone(np.array([500.0, 1500.0]), 5.0), "no_fly[1].circle.center_ne_m", "outside"),
    ],
)
def test_bad_zones_are_listed_with_their_key_path(zone, key, words):
    probs = _problems(SQUARE, zone)
    assert any(k == key and words in reason for k, reason in probs), probs


def test_concave_polygon_is_fine_and_a_pentagram_is_not():
    ell = PolygonZone(
        np.array([[0.0, 0.0], [0.0, 200.0], [60.0, 200.0], [60.0, 60.0], [200.0, 60.0], [200.0, 0.0]]) + 300
    )
    assert _problems(ell) == []
    a = np.pi / 2 + np.arange(5) * 4 * np.pi / 5  # every second vertex of a pentagon
    star = PolygonZone(500 + 100 * np.stack([np.cos(a), np.sin(a)], axis=1))
    assert _problems(star) == [("no_fly[0].polygon_ne_m", "self-intersecting polygon")]


def test_self_intersection_sweep_equals_the_all_pairs_oracle():
    """GIVEN random polygons (star-shaped, some perturbed into self-intersection, some on a
    coarse integer grid so that collinear touching occurs) WHEN tested THEN the sweep agrees
    with the all-pairs test on every one, and both kinds occur."""
    from skyscout.planner.map import _polygon_self_intersects, _small_polygon_self_intersects, _sweep_self_intersects

    rng = np.random.default_rng(7)
    seen = set()
    for t in range(400):
        k = int(rng.integers(3, 14))
        ang = np.sort(rng.uniform(0, 2 * np.pi, k))
        v = 300 + rng.uniform(20, 100, k)[:, None] * np.stack([np.cos(ang), np.sin(ang)], axis=1)
        if t % 2:
            v = v[rng.permutation(k)]  # mostly self-intersecting
        if t % 3 == 0:
            v = np.round(v / 40.0) * 40.0  # collinear and touching cases
        if np.any(np.all(v == np.roll(v, -1, axis=0), axis=1)):
            continue
        want = _small_polygon_self_intersects([tuple(map(float, p)) for p in v])  # every pair
        assert _sweep_self_intersects(v) == want, v
        assert _polygon_self_intersects(v) == want, v
        seen.add(want)
    assert seen == {True, False}


def test_self_intersection_of_10000_vertices_within_a_second():
    """Regression (issue 18): the O(n^2) Python test took 100 s on a 10,000-vertex outline."""
    import time

    from skyscout.planner.map import _polygon_self_intersects

    a = np.linspace(0, 2 * np.pi, 10_000, endpoint=False)
    r = 400 + 30 * np.sin(37 * a)
    v = 500 + r[:, None] * np.stack([np.cos(a), np.sin(a)], axis=1)
    t0 = time.perf_counter()
    assert _polygon_self_intersects(v) is False
    bad = v.copy()
    bad[[2000, 7000]] = bad[[7000, 2000]]  # two far vertices swapped: crossing edges
    assert _polygon_self_intersects(bad) is True
    assert time.perf_counter() - t0 < 1.0  # 1 s: the bound, for both calls


def test_polygon_crossing_the_map_edge_is_accepted_and_clearance_uses_the_whole_zone():
    """Regression (issue 18): a polygon crossing the map edge was rejected ("vertex outside the
    map extent") while a circle crossing it was accepted. GIVEN a wall from beyond the west edge
    into the map WHEN checked THEN no problem, and the clearance of a point in the map is
    measured to the whole polygon (its part outside the extent included)."""
    wall = PolygonZone(np.array([[400.0, -200.0], [400.0, 300.0], [450.0, 300.0], [450.0, -200.0]]))
    circle = CircleZone(np.array([800.0, 990.0]), 60.0)
    world = NoFlyMap(EXT, (wall, circle))
    assert world.problems() == []
    # (300, 0) is 100 m south of the south face; (425, 20) is inside the wall
    assert float(world.clearance_m(np.array([[300.0, 0.0]]))[0]) == pytest.approx(100.0, abs=1e-9)
    # outside the extent the zone still counts: from (300, -100) the face is 100 m away too
    assert float(world.clearance_m(np.array([[300.0, -100.0]]))[0]) == pytest.approx(100.0, abs=1e-9)
    assert float(world.clearance_m(np.array([[425.0, 20.0]]))[0]) < 0


def test_bad_extent_is_listed():
    assert NoFlyMap(np.array([[0.0, 0.0], [0.0, 1000.0]]), ()).problems()[0][0] == "map.extent_ne_m"


def test_clearance_signed_hand_cases():
    world = NoFlyMap(EXT, (SQUARE, CircleZone(np.array([800.0, 800.0]), 50.0)))
    pts = np.array([[450.0, 450.0], [550.0, 450.0], [550.0, 550.0], [800.0, 800.0], [800.0, 900.0]])
    np.testing.assert_allclose(world.clearance_m(pts), [-50.0, 50.0, 50.0 * math.sqrt(2), -50.0, 50.0], atol=1e-9)
    assert np.all(NoFlyMap(EXT, ()).clearance_m(pts) == np.inf)
    np.testing.assert_array_equal(
        world.inside_extent(np.array([[0.0, 0.0], [1000.0, 500.0], [-1e-9, 5.0]])), [True, True, False]
    )


def test_clearance_does_not_depend_on_winding():
    cw = NoFlyMap(EXT, (SQUARE,))
    ccw = NoFlyMap(EXT, (PolygonZone(SQUARE.vertices_ne_m[::-1].copy()),))
    pts = np.random.default_rng(7).uniform(0, 1000, (500, 2))
    np.testing.assert_allclose(cw.clearance_m(pts), ccw.clearance_m(pts), atol=1e-12)


def test_capped_field_equals_the_full_free_distance_below_the_cap():
    rng = np.random.default_rng(7)
    world = random_map(rng, n_zones=8)
    infl = Inflated.build(world, 15.0)
    pts = rng.uniform(0, 1000, (3000, 2))
    full = infl.free_distance(pts)
    np.testing.assert_allclose(infl.free_field(pts, 40.0), np.minimum(full, 40.0), atol=1e-9)
    near = infl.free_distance_near(pts[:50], 5.0)
    np.testing.assert_allclose(np.minimum(near, 5.0), np.minimum(full[:50], 5.0), atol=1e-9)


def _free_samples(infl, q):
    return infl.free_distance(q)


def test_exact_line_and_arc_checks_agree_with_dense_sampling():
    # GIVEN seeded random maps and random pieces WHEN checked exactly against the inflated zones
    # THEN "clear" pieces have every dense sample free, and "blocked" ones have a sample within
    # the sampling error of the inflated boundary or beyond it
    rng = np.random.default_rng(7)
    n_clear = n_blocked = 0
    for _ in range(6):
        world = random_map(rng, n_zones=6)
        infl = Inflated.build(world, 15.0)
        p0 = rng.uniform(0, 1000, (60, 2))
        p1 = p0 + rng.uniform(-150, 150, (60, 2))
        clear = infl.lines_clear(p0, p1)
        for k in range(60):
            t = np.linspace(0, 1, 2001)[:, None]
            q = p0[k] + t * (p1[k] - p0[k])
            f = _free_samples(infl, q)
            step = np.hypot(*(p1[k] - p0[k])) / 2000
            if clear[k]:
                assert f.min() >= -1e-9
                n_clear += 1
            else:
                assert f.min() < step + 1e-9
                n_blocked += 1
        c = rng.uniform(0, 1000, (60, 2))
        r = rng.uniform(30, 150, 60)
        phi0 = rng.uniform(-math.pi, math.pi, 60)
        dphi = rng.uniform(-3.0, 3.0, 60)
        clear = infl.arcs_clear(c, r, phi0, dphi)
        for k in range(60):
            t = np.linspace(0, 1, 2001)
            q = c[k] + r[k] * np.stack([np.cos(phi0[k] + t * dphi[k]), np.sin(phi0[k] + t * dphi[k])], axis=1)
            f = _free_samples(infl, q)
            step = r[k] * abs(dphi[k]) / 2000
            if clear[k]:
                assert f.min() >= -1e-9
                n_clear += 1
            else:
                assert f.min() < step + 1e-9
                n_blocked += 1
    assert n_clear > 50 and n_blocked > 50  # both outcomes were exercised


def test_zero_margin_crossing_is_blocked_and_touching_free_space_is_not():
    world = NoFlyMap(EXT, (SQUARE,))
    infl = Inflated.build(world, 0.0)
    assert not infl.lines_clear(np.array([[300.0, 450.0]]), np.array([[600.0, 450.0]]))[0]  # straight through
    # an arc that enters the square and leaves it again
    assert not infl.arcs_clear(np.array([[450.0, 300.0]]), np.array([150.0]), np.array([0.8]), np.array([1.8]))[0]
    assert infl.lines_clear(np.array([[300.0, 300.0]]), np.array([[600.0, 300.0]]))[0]  # 100 m clear of it


def test_piece_deep_inside_a_zone_is_blocked():
    # a short line entirely inside a big polygon touches no edge: only the inside test sees it
    world = NoFlyMap(EXT, (PolygonZone(np.array([[100.0, 100.0], [100.0, 900.0], [900.0, 900.0], [900.0, 100.0]])),))
    infl = Inflated.build(world, 15.0)
    assert not infl.lines_clear(np.array([[500.0, 500.0]]), np.array([[510.0, 500.0]]))[0]
    assert not infl.arcs_clear(np.array([[500.0, 500.0]]), np.array([10.0]), np.array([0.0]), np.array([1.0]))[0]
    # an arc bulging out of the extent is blocked even though its end points are inside
    empty = Inflated.build(NoFlyMap(EXT, ()), 15.0)
    assert not empty.arcs_clear(
        np.array([[500.0, 960.0]]), np.array([60.0]), np.array([-math.pi / 2]), np.array([math.pi])
    )[0]
    assert empty.arcs_clear(
        np.array([[500.0, 500.0]]), np.array([60.0]), np.array([-math.pi / 2]), np.array([math.pi])
    )[0]


def test_random_map_respects_keep_free():
    rng = np.random.default_rng(7)
    keep = [np.array([100.0, 100.0]), np.array([900.0, 900.0])]
    for _ in range(5):
        world = random_map(rng, n_zones=6, keep_free=keep, keep_free_m=75.0)
        assert world.problems() == []
        assert world.clearance_m(np.array(keep)).min() >= 75.0
