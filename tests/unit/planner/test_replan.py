"""skyscout.planner.replan: committed point, exact splits, detours and searches around a pop-up zone,
hysteresis, loiter fallback, the hard budget, and a switch guidance flies without a transient."""

from __future__ import annotations

import math

import numpy as np
import pytest

from skyscout.gnc import guidance
from skyscout.gnc.guidance import GuidanceParams
from skyscout.planner import geometry as geo
from skyscout.planner.astar import plan
from skyscout.planner.kernels import distance_to_path
from skyscout.planner.map import CircleZone, Inflated, NoFlyMap, PolygonZone
from skyscout.planner.path import PlannerParams, Pose2D, arc_segment, line_segment, sample_path
from skyscout.planner.replan import (
    ReplanParams,
    along_segment_m,
    commit_point,
    loiter_segments,
    replan,
    segments_clear,
    split_segment,
)

EXTENT = np.array([[0.0, 0.0], [1000.0, 1000.0]])
PARAMS = PlannerParams()


def _g1_gaps(segs) -> tuple[float, float]:
    """Largest position [m] and heading [rad] jump between consecutive segments."""
    dp = max((float(np.hypot(*(a.end_ne_m - b.start_ne_m))) for a, b in zip(segs, segs[1:])), default=0.0)
    dh = max((abs(geo.wrap_angle(a.end_heading_rad - b.start_heading_rad)) for a, b in zip(segs, segs[1:])),
             default=0.0)
    return dp, dh


@pytest.fixture(scope="module")
def map_plan():
    world = NoFlyMap(EXTENT, (PolygonZone(np.array([[300.0, 200.0], [300.0, 400.0], [500.0, 400.0], [500.0, 200.0]])),
                              CircleZone(np.array([700.0, 600.0]), 80.0)))
    start = Pose2D(np.array([100.0, 100.0]), 0.0)
    goal = np.array([900.0, 900.0])
    res = plan(world, start, goal, None, PARAMS)
    assert res.status == "ok"
    return world, goal, res


def _aircraft_at(segs, s_m):
    """(seg_index, pos) of the point s_m [m] along segs."""
    for k, sg in enumerate(segs):
        if s_m <= sg.length_m:
            return k, sg.point_at(s_m)[0]
        s_m -= sg.length_m
    raise ValueError


def _random_segment(rng):
    p = rng.uniform(0, 500, 2)
    h = rng.uniform(-math.pi, math.pi)
    if rng.random() < 0.5:
        return line_segment(p, h, rng.uniform(10, 300))
    r = rng.choice([-1, 1]) * rng.uniform(40, 300)
    return arc_segment(p, h, r, math.copysign(rng.uniform(0.1, 3.0), r), 13.0)


def test_split_keeps_the_segment_exactly_on_seeded_random_segments():
    rng = np.random.default_rng(7)
    for _ in range(200):
        sg = _random_segment(rng)
        s = rng.uniform(0.01, 0.99) * sg.length_m
        a, b = split_segment(sg, s)
        assert a.length_m + b.length_m == pytest.approx(sg.length_m, abs=1e-9)  # 1e-9 m: float sums
        np.testing.assert_allclose(a.end_ne_m, b.start_ne_m, atol=1e-9)
        np.testing.assert_allclose(a.end_ne_m, sg.point_at(s)[0], atol=1e-9)
        assert abs(geo.wrap_angle(a.end_heading_rad - b.start_heading_rad)) < 1e-12
        np.testing.assert_allclose(b.end_ne_m, sg.end_ne_m, atol=0)
        # every sample of the pieces lies on the original line or circle
        pts, _ = sample_path((a, b), 1.0)
        assert distance_to_path((sg,), pts).max() < 1e-7  # 1e-7 m: trig round-off over 300 m
        assert a.roll_rad == sg.roll_rad == b.roll_rad


def test_along_segment_inverts_point_at_on_seeded_random_segments():
    rng = np.random.default_rng(8)
    for _ in range(200):
        sg = _random_segment(rng)
        s = rng.uniform(0, 1) * sg.length_m
        p, h = sg.point_at(s)
        off = rng.uniform(-5, 5) * np.array([-math.sin(h), math.cos(h)])  # off the path, on the normal
        assert along_segment_m(sg, p + off) == pytest.approx(s, abs=1e-6)  # 1e-6 m: atan2 round-off


def test_committed_point_lies_lead_ahead_and_the_cut_rebuilds_the_plan(map_plan):
    _, _, res = map_plan
    segs = res.segments
    for s_air in (10.0, 150.0, 420.0, 700.0):
        k, pos = _aircraft_at(segs, s_air)
        c = commit_point(segs, k, pos, 80.0)
        assert not c.at_end
        assert sum(x.length_m for x in c.ahead) == pytest.approx(80.0, abs=1e-6)
        k2, pos2 = _aircraft_at(segs, s_air + 80.0)
        np.testing.assert_allclose(c.pose.pos_ne_m, pos2, atol=1e-6)
        assert c.pose.roll_rad == segs[k2].roll_rad
        # the committed stretch starts with the current segment (guidance keeps its along-track)
        np.testing.assert_allclose(c.committed[0].start_ne_m, segs[k].start_ne_m, atol=0)
        whole = c.committed + c.rest
        assert _g1_gaps(whole)[0] < 1e-9 and _g1_gaps(whole)[1] < 1e-9
        assert sum(x.length_m for x in whole) == pytest.approx(sum(x.length_m for x in segs[k:]), abs=1e-6)


def test_commit_beyond_the_end_keeps_the_plan(map_plan):
    _, _, res = map_plan
    k, pos = _aircraft_at(res.segments, res.length_m - 20.0)
    c = commit_point(res.segments, k, pos, 80.0)
    assert c.at_end and c.rest == ()


def _popup(world, segs, k, pos, ahead_m=250.0, radius_m=50.0, left_m=0.0):
    c = commit_point(segs, k, pos, ahead_m)
    h = c.pose.heading_rad
    center = c.pose.pos_ne_m - left_m * np.array([-math.sin(h), math.cos(h)])
    return NoFlyMap(world.extent_ne_m, world.zones + (CircleZone(center, radius_m),))


@pytest.mark.parametrize("s_air", [60.0, 400.0, 650.0])
def test_zone_on_the_path_switches_to_a_clear_g1_plan_that_keeps_the_committed_stretch(map_plan, s_air):
    world, goal, res = map_plan
    k, pos = _aircraft_at(res.segments, s_air)
    w2 = _popup(world, res.segments, k, pos)
    d = replan(w2, res.segments, k, pos, 13.0, goal, None, PARAMS, ReplanParams(budget_s=2.0))
    assert d.action == "switch", d.reason
    segs = d.segments
    dp, dh = _g1_gaps(segs)
    assert dp < 1e-6 and dh < 1e-6  # 1e-6 m / rad: Dubins end poses are computed, not copied
    np.testing.assert_allclose(segs[-1].end_ne_m, goal, atol=1e-6)
    # from the aircraft on, clear of every zone (old and new) grown by the margin
    infl = Inflated.build(w2, PARAMS.margin_m - 1.0)  # 1 m: the rejoined old plan is certified by 2 m samples
    assert segments_clear(infl, d.commit.ahead).all()
    assert segments_clear(infl, segs[len(d.commit.committed):]).all()
    # up to the committed point the new plan is the old one
    pts, _ = sample_path(d.commit.ahead, 1.0)
    assert distance_to_path(res.segments, pts).max() < 1e-6
    assert d.commit.lead_m >= 13.0 * 2.0 + ReplanParams().commit_margin_m - 1e-9


def test_zone_off_the_path_keeps_the_very_same_plan(map_plan):
    world, goal, res = map_plan
    k, pos = _aircraft_at(res.segments, 200.0)
    w2 = NoFlyMap(world.extent_ne_m, world.zones + (CircleZone(np.array([150.0, 850.0]), 40.0),))
    d = replan(w2, res.segments, k, pos, 13.0, goal, None, PARAMS, ReplanParams(budget_s=2.0))
    assert d.action == "keep", d.reason
    assert d.segments is res.segments or d.segments == tuple(res.segments)


def test_a_second_replan_on_the_same_map_does_not_flip(map_plan):
    """Hysteresis: once switched, replanning again a little later on the same map keeps the route."""
    world, goal, res = map_plan
    k, pos = _aircraft_at(res.segments, 300.0)
    w2 = _popup(world, res.segments, k, pos)
    rp = ReplanParams(budget_s=2.0)
    d1 = replan(w2, res.segments, k, pos, 13.0, goal, None, PARAMS, rp)
    assert d1.action == "switch"
    for ahead in (5.0, 15.0, 25.0):
        k2, pos2 = _aircraft_at(d1.segments, along_segment_m(d1.segments[0], pos) + ahead)
        d2 = replan(w2, d1.segments, k2, pos2, 13.0, goal, None, PARAMS, rp)
        assert d2.action == "keep", d2.reason


def test_goal_swallowed_by_a_zone_gives_a_clear_loiter(map_plan):
    world, goal, res = map_plan
    k, pos = _aircraft_at(res.segments, 300.0)
    w2 = NoFlyMap(world.extent_ne_m, world.zones + (CircleZone(goal + np.array([-30.0, -30.0]), 60.0),))
    d = replan(w2, res.segments, k, pos, 13.0, goal, None, PARAMS, ReplanParams(budget_s=2.0))
    assert d.action == "loiter", d.reason
    loiter = d.segments[len(d.commit.committed):]
    assert len(loiter) == 2 * ReplanParams().loiter_loops
    assert all(s.kind == "arc" and abs(s.radius_m) == pytest.approx(PARAMS.min_turn_radius_m) for s in loiter)
    assert segments_clear(Inflated.build(w2, PARAMS.margin_m), loiter).all()
    dp, dh = _g1_gaps(d.segments)
    assert dp < 1e-6 and dh < 1e-6
    # one loop returns to the committed point: the loiter closes on itself
    np.testing.assert_allclose(loiter[1].end_ne_m, loiter[0].start_ne_m, atol=1e-6)


def test_loiter_beside_a_zone_turns_away_from_it():
    """The circle on the zone's side is not clear: the other direction is taken."""
    world = NoFlyMap(EXTENT, (CircleZone(np.array([500.0, 600.0]), 50.0),))
    pose = Pose2D(np.array([500.0, 500.0]), 0.0, 0.1)  # heading north, the zone 100 m to the right
    segs = loiter_segments(Inflated.build(world, 15.0), pose, 60.0, 1, 13.0)
    assert segs and segs[0].radius_m < 0  # left


def test_tiny_budget_never_returns_a_late_plan(map_plan):
    world, goal, res = map_plan
    k, pos = _aircraft_at(res.segments, 60.0)
    w2 = _popup(world, res.segments, k, pos)
    d = replan(w2, res.segments, k, pos, 13.0, goal, None, PARAMS, ReplanParams(budget_s=1e-5, repair=False))
    # THEN no plan comes back from a search cut at 10 us (a late plan would be a plan found after
    # its budget), and with the current plan blocked the aircraft is sent to a clear loiter that
    # starts with the committed stretch of the current plan
    assert d.plan is None and d.action == "loiter" and d.reason == "no plan in time"
    assert d.segments is not res.segments and d.segments[0] is res.segments[k]
    assert any(sg.kind == "arc" for sg in d.segments[1:])


def test_zone_over_the_committed_stretch_shortens_the_commitment(map_plan):
    world, goal, res = map_plan
    k, pos = _aircraft_at(res.segments, 100.0)
    # 30 m left of the plan (a straight line here), 70 m ahead: the 20 m zone's 15 m margin
    # crosses the plan 52 m ahead, inside the 86 m lead (budget 2 s, L 50 m) but beyond the shortest
    assert res.segments[k].kind == "line"
    w2 = _popup(world, res.segments, k, pos, ahead_m=70.0, radius_m=20.0, left_m=30.0)
    d = replan(w2, res.segments, k, pos, 13.0, goal, None, PARAMS, ReplanParams(budget_s=2.0, lookahead_m=50.0))
    assert d.commit.lead_m == pytest.approx(13.0 * 2.0 + 5.0)
    assert d.action == "switch", d.reason
    pts, _ = sample_path(d.segments[len(d.commit.committed):], 1.0)
    assert w2.clearance_m(pts).min() > 0.0


def test_switch_has_no_guidance_transient(map_plan):
    """Guidance on the new plan (from segment 0) gives the same command as on the old one at the
    switch: the new plan starts with the old plan's current segment, and the committed point lies
    beyond guidance's look-ahead L. Regression: with a lead shorter than L (31 m against 50 m) the
    target point jumped onto the new part and the bank command stepped by 0.9 deg in flight."""
    world, goal, res = map_plan
    params = GuidanceParams()
    old_path = guidance.compile_path(res.segments)
    rng = np.random.default_rng(3)
    for s_air in (60.0, 400.0, 650.0):
        k, pos = _aircraft_at(res.segments, s_air)
        d = replan(_popup(world, res.segments, k, pos), res.segments, k, pos, 13.0, goal, None, PARAMS,
                   ReplanParams(budget_s=2.0, lookahead_m=50.0))  # 2 s: no load-dependent timeout
        assert d.action == "switch"
        new_path = guidance.compile_path(d.segments)
        for _ in range(5):  # off the path by a few metres, any velocity close to the path's heading
            h = res.segments[k].point_at(along_segment_m(res.segments[k], pos))[1] + rng.uniform(-0.3, 0.3)
            p = pos + rng.uniform(-4, 4, 2)
            vn, ve = 13.0 * math.cos(h), 13.0 * math.sin(h)
            a = guidance.follow_path(p[0], p[1], vn, ve, old_path, k, 50.0, params)
            b = guidance.follow_path(p[0], p[1], vn, ve, new_path, 0, 50.0, params)
            assert b.bank_cmd_rad == pytest.approx(a.bank_cmd_rad, abs=1e-9)  # 1e-9 rad: same geometry
