"""Planner geometry: hand-checked closed forms and properties on seeded random inputs.

Frame: (north, east) [m], heading clockwise from north, + radius = right turn."""

import math

import numpy as np
import pytest

from skyscout.planner import geometry as geo
from skyscout.planner import kernels

R = 60.0


def _fly(p, h, pieces, radius=R):
    """Integrate Dubins pieces by the arc formulas: end position and heading."""
    p = np.asarray(p, dtype=float)
    for s, L in pieces:
        if s == 0:
            p = p + L * np.array([math.cos(h), math.sin(h)])
        else:
            rho = s * radius
            c = geo.turn_center(p, h, rho)
            h = h + L / rho
            p = geo.arc_pose(c, rho, h)
    return p, h


def test_wrap_angle_range_and_edges():
    # GIVEN angles over many turns WHEN wrapped THEN all lie in [-pi, pi) and keep their direction
    a = np.random.default_rng(7).uniform(-50, 50, 2000)
    w = np.array([geo.wrap_angle(x) for x in a])
    assert np.all(w >= -math.pi) and np.all(w < math.pi)
    np.testing.assert_allclose(np.cos(w), np.cos(a), atol=1e-12)  # 1e-12: float rounding of 50 rad
    np.testing.assert_allclose(np.sin(w), np.sin(a), atol=1e-12)
    assert geo.wrap_angle(math.pi) == -math.pi
    assert geo.wrap_angle(-math.pi) == -math.pi
    assert geo.wrap_angle(0.0) == 0.0


def test_tangent_arc_north_to_100_100_is_right_turn_radius_100():
    # GIVEN heading north at the origin WHEN aiming at (n 100, e 100)
    rho, c, sweep, length, straight = geo.tangent_arcs(np.zeros(2), 0.0, np.array([[100.0, 100.0]]))
    # THEN a right turn of radius +100 about (0, 100), a quarter circle, arriving heading east
    assert not straight[0]
    assert rho[0] == pytest.approx(100.0, abs=1e-9)
    np.testing.assert_allclose(c[0], [0.0, 100.0], atol=1e-9)
    assert sweep[0] == pytest.approx(math.pi / 2, abs=1e-12)
    assert length[0] == pytest.approx(50.0 * math.pi, abs=1e-9)


def test_tangent_arc_mirror_is_left_turn_and_straight_cases():
    rho, c, sweep, length, straight = geo.tangent_arcs(np.zeros(2), 0.0,
                                                       np.array([[100.0, -100.0], [100.0, 0.0], [-100.0, 0.0]]))
    assert rho[0] == pytest.approx(-100.0, abs=1e-9)
    np.testing.assert_allclose(c[0], [0.0, -100.0], atol=1e-9)
    assert sweep[0] == pytest.approx(-math.pi / 2, abs=1e-12)
    # straight ahead: a line of the chord's length; straight behind: flagged by a negative length
    assert straight[1] and length[1] == pytest.approx(100.0)
    assert straight[2] and length[2] < 0


def test_tangent_arcs_random_both_points_on_circle_and_flight_lands_on_target():
    # GIVEN random poses and targets WHEN the tangent circle is built THEN both points lie on it,
    # it is tangent to the heading, and flying the arc lands on the target with the stated heading
    rng = np.random.default_rng(7)
    for _ in range(300):
        p0 = rng.uniform(-500, 500, 2)
        chi = rng.uniform(-math.pi, math.pi)
        p1 = rng.uniform(-500, 500, (1, 2))
        rho, c, sweep, length, straight = geo.tangent_arcs(p0, chi, p1)
        if straight[0]:
            continue
        assert np.hypot(*(p0 - c[0])) == pytest.approx(abs(rho[0]), abs=1e-8)  # 1e-8 m: rounding at 1e3 m scale
        assert np.hypot(*(p1[0] - c[0])) == pytest.approx(abs(rho[0]), abs=1e-8)
        np.testing.assert_allclose(geo.turn_center(p0, chi, rho[0]), c[0], atol=1e-8)
        end = geo.arc_pose(c[0], rho[0], chi + sweep[0])
        np.testing.assert_allclose(end, p1[0], atol=1e-7)
        assert length[0] == pytest.approx(abs(rho[0] * sweep[0]))


def test_arc_pose_sign_convention():
    # right turn of radius 100 from the origin heading north: centre (0, 100)
    c = np.array([0.0, 100.0])
    np.testing.assert_allclose(geo.arc_pose(c, 100.0, 0.0), [0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(geo.arc_pose(c, 100.0, math.pi / 2), [100.0, 100.0], atol=1e-12)


def test_coordinated_roll_signed_like_radius():
    phi = geo.coordinated_roll_rad(60.0, 13.0)
    assert phi == pytest.approx(math.atan(13.0**2 / (9.80665 * 60.0)))
    assert geo.coordinated_roll_rad(-60.0, 13.0) == pytest.approx(-phi)
    assert geo.coordinated_roll_rad(math.inf, 13.0) == 0.0


def test_dubins_hand_cases():
    # straight ahead
    assert float(geo.dubins_lengths(np.zeros(2), 0.0, np.array([100.0, 0.0]), 0.0, R)) == pytest.approx(100.0)
    # U-turn to the right onto the parallel track 2R to the east: a half circle
    assert float(geo.dubins_lengths(np.zeros(2), 0.0, np.array([0.0, 2 * R]), math.pi, R)) == pytest.approx(math.pi * R)
    words = geo.dubins_words(np.zeros(2), 0.0, np.array([0.0, 2 * R]), math.pi, R)
    assert words[0][0] in ("RSR", "RLR")  # straight piece of length 0 either way
    assert sum(x[1] for x in words[0][1]) == pytest.approx(math.pi * R)


def test_dubins_every_word_reaches_the_goal_pose_and_vectorised_matches():
    rng = np.random.default_rng(7)
    for _ in range(300):
        p0, p1 = rng.uniform(-400, 400, 2), rng.uniform(-400, 400, 2)
        h0, h1 = rng.uniform(-math.pi, math.pi, 2)
        words = geo.dubins_words(p0, h0, p1, h1, R)
        assert words
        for name, pieces in words:
            end, hend = _fly(p0, h0, pieces)
            np.testing.assert_allclose(end, p1, atol=1e-6)  # 1e-6 m: three chained closed forms
            assert abs(geo.wrap_angle(hend - h1)) < 1e-9
            assert all(L >= 0 for _, L in pieces)
        shortest = sum(x[1] for x in words[0][1])
        assert float(geo.dubins_lengths(p0[None], np.array([h0]), p1, h1, R)[0]) == pytest.approx(shortest, rel=1e-12)
        assert shortest >= np.hypot(*(p1 - p0)) - 1e-9


def test_dubins_length_equals_ompl():
    ob = pytest.importorskip("ompl.base")
    space = ob.DubinsStateSpace(R, False)
    a, b = space.allocState(), space.allocState()
    rng = np.random.default_rng(7)
    for _ in range(200):
        p0, p1 = rng.uniform(-400, 400, 2), rng.uniform(-400, 400, 2)
        h0, h1 = rng.uniform(-math.pi, math.pi, 2)
        # OMPL's (x, y, yaw) is counter-clockwise from x; (north, east, heading) is the same form
        a.setX(p0[0])
        a.setY(p0[1])
        a.setYaw(h0)
        b.setX(p1[0])
        b.setY(p1[1])
        b.setYaw(h1)
        assert float(geo.dubins_lengths(p0, h0, p1, h1, R)) == pytest.approx(space.distance(a, b), abs=1e-6)


def _straight_ahead(rng, n):
    """n seeded poses, each with a goal d [m] straight ahead on the same heading (the map's range
    of positions, d from 0.1 m to 500 m)."""
    p0 = rng.uniform(-5000.0, 5000.0, (n, 2))
    chi = rng.uniform(-math.pi, math.pi, n)
    d = np.exp(rng.uniform(math.log(0.1), math.log(500.0), n))
    return p0, chi, p0 + d[:, None] * np.stack([np.cos(chi), np.sin(chi)], axis=1), d


def test_a_goal_straight_ahead_on_the_same_heading_is_its_distance_away():
    """Regression (issue 18): mod2pi of -1e-16 wrapped to 2 pi, so a goal straight ahead on the
    same heading was d + 2 pi R away in ~4 % of random pairs (and the goal connection, replanning
    and the heuristic's bounds saw the loop). GIVEN 20,000 seeded straight-ahead pairs THEN the
    shortest Dubins length is d within 1e-9 m: vectorised, the shortest word, and compiled."""
    p0, chi, p1, d = _straight_ahead(np.random.default_rng(18), 20_000)
    np.testing.assert_allclose(geo.dubins_lengths(p0, chi, p1, chi, R), d, rtol=0, atol=1e-9)
    words = np.array([sum(L for _, L in geo.dubins_words(p0[k], chi[k], p1[k], chi[k], R)[0][1])
                      for k in range(len(d))])
    np.testing.assert_allclose(words, d, rtol=0, atol=1e-9)
    compiled = np.array([kernels.dubins_lengths(p0[k:k + 1], chi[k:k + 1], p1[k], chi[k], R)[0] for k in range(len(d))])
    np.testing.assert_allclose(compiled, d, rtol=0, atol=1e-9)


def test_identical_poses_are_zero_apart():
    """Regression (issue 18): two identical poses with a heading were 2 pi R (377 m) apart. GIVEN
    20,000 seeded poses THEN each is 0 m from itself (vectorised, words, compiled), and the one
    word is the empty straight."""
    rng = np.random.default_rng(19)
    p = rng.uniform(-5000.0, 5000.0, (20_000, 2))
    chi = rng.uniform(-math.pi, math.pi, 20_000)
    np.testing.assert_allclose(geo.dubins_lengths(p, chi, p, chi, R), 0.0, rtol=0, atol=1e-9)
    np.testing.assert_allclose(kernels.dubins_lengths_between(p[0], chi[0], p[:1], chi[:1], R), 0.0, atol=1e-9)
    for k in range(20_000):
        assert geo.dubins_words(p[k], chi[k], p[k], chi[k], R) == [("RSR", ((1, 0.0), (0, 0.0), (1, 0.0)))]
        assert kernels.dubins_lengths(p[k:k + 1], chi[k:k + 1], p[k], chi[k], R)[0] <= 1e-9


def test_the_snap_takes_only_angles_within_1e_9_rad_of_a_whole_turn():
    """dubins_mod2pi: [0, 2 pi), and 0 within DUBINS_SNAP_RAD (1e-9 rad) of 0 or 2 pi, no further."""
    snap = geo.DUBINS_SNAP_RAD
    assert snap == 1e-9
    two_pi = 2 * math.pi
    for a in (0.0, -1e-16, 1e-16, -0.9e-9, 0.9e-9, two_pi, two_pi - 0.9e-9, -two_pi + 1e-12, 2 * two_pi):
        assert geo.dubins_mod2pi(a) == 0.0, a
    for a in (2e-9, -2e-9, 1.0, -1.0, two_pi - 2e-9):
        assert geo.dubins_mod2pi(a) == pytest.approx(a % two_pi, rel=0, abs=1e-15), a


def test_the_dubins_law_is_stated_once_and_compiled_from_geometry():
    """planner.kernels compiles geometry's own code (no second copy to drift): the same code
    objects, and the compiled pieces equal the uncompiled ones on seeded pose pairs."""
    for name in ("dubins_tpq", "dubins_shortest"):
        assert getattr(kernels, name).py_func.__code__ is getattr(geo, name).__code__
    assert kernels._dubins_mod2pi.py_func.__code__ is geo.dubins_mod2pi.__code__
    rng = np.random.default_rng(5)
    a, b = np.empty((6, 3)), np.empty((6, 3))
    for _ in range(2000):
        alpha, beta = rng.uniform(0.0, 2 * math.pi, 2)
        d = rng.choice([0.0, 1e-12, rng.uniform(0.0, 8.0)])
        geo.dubins_tpq(alpha, beta, d, a)
        kernels.dubins_tpq(alpha, beta, d, b)
        np.testing.assert_allclose(a, b, rtol=1e-14, atol=1e-14)  # compiled libm trig: ulp-level


def test_straight_ahead_and_identical_poses_equal_ompl():
    """The OMPL oracle on the two families the snap is for (OMPL snaps within 1e-7 .. 5e-7 rad)."""
    ob = pytest.importorskip("ompl.base")
    space = ob.DubinsStateSpace(R, False)
    a, b = space.allocState(), space.allocState()
    p0, chi, p1, d = _straight_ahead(np.random.default_rng(20), 2000)
    for k in range(2000):
        for (q0, q1), want in (((p0[k], p1[k]), d[k]), ((p0[k], p0[k]), 0.0)):
            a.setX(q0[0])
            a.setY(q0[1])
            a.setYaw(chi[k])
            b.setX(q1[0])
            b.setY(q1[1])
            b.setYaw(chi[k])
            assert space.distance(a, b) == pytest.approx(want, abs=1e-6)
            assert float(geo.dubins_lengths(q0, chi[k], q1, chi[k], R)) == pytest.approx(space.distance(a, b), abs=1e-6)


def test_turn_then_straight_hand_case_and_lower_bound_is_admissible():
    # heading north, point on the right minimum-turn circle a quarter turn away
    paths = geo.turn_then_straight(np.zeros(2), 0.0, np.array([R, R]), R)
    assert (paths[0][0] == 1 and paths[0][1] == pytest.approx(math.pi / 2 * R)
            and paths[0][2] == pytest.approx(0.0, abs=1e-6))
    # the free-heading bound never exceeds the Dubins length for any arrival heading
    rng = np.random.default_rng(7)
    p0 = rng.uniform(-300, 300, (200, 2))
    h0 = rng.uniform(-math.pi, math.pi, 200)
    goal = np.array([10.0, -20.0])
    lb = geo.point_lengths_lower_bound(p0, h0, goal, R)
    for h1 in np.linspace(-math.pi, math.pi, 13):
        assert np.all(lb <= geo.dubins_lengths(p0, h0, goal, h1, R) + 1e-9)
    assert np.all(lb >= np.hypot(*(goal - p0).T) - 1e-9)


def _arc_samples(c, r, phi0, dphi, n=4001):
    t = np.linspace(0, 1, n)
    return c + r * np.stack([np.cos(phi0 + t * dphi), np.sin(phi0 + t * dphi)], axis=1)


def test_distances_hand_cases():
    assert float(
        geo.point_segment_distance(np.array([50.0, 10.0]), np.zeros(2), np.array([100.0, 0.0]))
    ) == pytest.approx(10.0)
    assert float(
        geo.point_segment_distance(np.array([-10.0, 0.0]), np.zeros(2), np.array([100.0, 0.0]))
    ) == pytest.approx(10.0)
    # crossing segments touch; parallel ones are their offset apart
    assert float(
        geo.segment_segment_distance(np.array([0.0, -1]), np.array([0.0, 1]), np.array([-1.0, 0]), np.array([1.0, 0]))
    ) == 0.0
    assert float(
        geo.segment_segment_distance(np.zeros(2), np.array([10.0, 0]), np.array([0.0, 3]), np.array([10.0, 3]))
    ) == pytest.approx(3.0)
    # point at the centre of an arc is one radius away; beyond the arc's ends it is the end distance
    c = np.array([0.0, 100.0])
    assert float(
        geo.point_arc_distance(c, c, np.array(100.0), np.array(-math.pi / 2), np.array(math.pi / 2))
    ) == pytest.approx(100.0)
    d = float(
        geo.point_arc_distance(
            np.array([0.0, 200.0]), c, np.array(100.0), np.array(-math.pi / 2), np.array(math.pi / 2)
        )
    )
    assert d == pytest.approx(math.hypot(100.0, 100.0))


def test_arc_segment_distance_matches_dense_sampling():
    # GIVEN random arcs and segments WHEN the exact distance is compared with a dense sampling
    # THEN it is never above the sampled minimum and below it by at most the sampling error
    rng = np.random.default_rng(7)
    for _ in range(300):
        c = rng.uniform(-100, 100, 2)
        r = rng.uniform(20, 150)
        phi0 = rng.uniform(-math.pi, math.pi)
        dphi = rng.uniform(-1.9 * math.pi, 1.9 * math.pi)
        a, b = rng.uniform(-250, 250, 2), rng.uniform(-250, 250, 2)
        exact = float(geo.arc_segment_distance(c, np.array(r), np.array(phi0), np.array(dphi), a, b))
        q = _arc_samples(c, r, phi0, dphi)
        sampled = float(geo.point_segment_distance(q, a, b).min())
        step = r * abs(dphi) / 4000
        assert exact <= sampled + 1e-9
        assert exact >= sampled - step  # the sampled minimum is at most one step off the true one


def test_arc_bbox_contains_and_touches_the_arc():
    rng = np.random.default_rng(7)
    c = rng.uniform(-100, 100, (200, 2))
    r = rng.uniform(10, 100, 200)
    phi0 = rng.uniform(-math.pi, math.pi, 200)
    dphi = rng.uniform(-2 * math.pi, 2 * math.pi, 200)
    lo, hi = geo.arc_bbox(c, r, phi0, dphi)
    for k in range(200):
        q = _arc_samples(c[k], r[k], phi0[k], dphi[k])
        np.testing.assert_allclose(q.min(axis=0), lo[k], atol=r[k] * 2e-6)  # sampling of the extreme points
        np.testing.assert_allclose(q.max(axis=0), hi[k], atol=r[k] * 2e-6)


def test_dubins_lengths_skip_turn_turn_turn_words_only_where_they_cannot_be_shortest():
    """Beyond 4 R a CSC word is always shortest (Shkel and Lumelsky's long-path case), so the
    vectorised length leaves the CCC words out there; batches just beyond 4 R, where CCC words
    still exist, and batches inside it, where they win, match the min over every word."""
    rng = np.random.default_rng(3)
    for lo, hi in ((4.0001, 4.6), (2.0, 4.0)):
        d = R * rng.uniform(lo, hi, 400)
        ang = rng.uniform(-math.pi, math.pi, 400)
        p0 = rng.uniform(-400, 400, (400, 2))
        p1 = p0 + d[:, None] * np.stack([np.cos(ang), np.sin(ang)], axis=1)
        h0, h1 = rng.uniform(-math.pi, math.pi, (2, 400))
        got = geo.dubins_lengths(p0, h0, p1, h1, R)
        every = [geo.dubins_words(p0[k], h0[k], p1[k], h1[k], R) for k in range(400)]
        want = np.array([sum(L for _, L in w[0][1]) for w in every])
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-9)
        ccc_exists = sum(any(n in ("RLR", "LRL") for n, _ in w) for w in every)
        assert ccc_exists > 50  # the corpus does hold CCC words (so leaving them out is tested)
