"""planner.tables: what depends on the map alone, or the map and the lattice, is made once per map
value and reused, never stale, and a plan from the tables is the plan made without them, bit for
bit. Frame (north, east) [m], heading clockwise from north [rad]."""

import math

import numpy as np
import pytest

from skyscout.planner import tables
from skyscout.planner.astar import plan
from skyscout.planner.map import CircleZone, NoFlyMap, PolygonZone, random_map
from skyscout.planner.path import PlannerParams, Pose2D, sample_path
from skyscout.planner.replan import ReplanParams, replan
from skyscout.planner.standard import plan_standard

PARAMS = PlannerParams(max_expansions=10_000, time_limit_s=60.0)  # a work budget: the plan does not depend on load
EXT = np.array([[0.0, 0.0], [1000.0, 1000.0]])


def _map(dn=0.0):
    return NoFlyMap(EXT.copy(), (PolygonZone(np.array([[300.0, 200.0], [300.0, 400.0], [500.0, 400.0],
                                                       [500.0, 200.0]]) + dn),
                                 CircleZone(np.array([700.0, 600.0]), 80.0)))


def _same_plan(a, b):
    assert a.status == b.status and a.reason == b.reason
    assert (a.expansions, a.first_path_expansions, a.length_m, a.cost) == (b.expansions, b.first_path_expansions,
                                                                           b.length_m, b.cost)
    for s, t in zip(a.segments, b.segments, strict=True):
        assert s.kind == t.kind and s.length_m == t.length_m and s.roll_rad == t.roll_rad
        np.testing.assert_array_equal(s.start_ne_m, t.start_ne_m)
        np.testing.assert_array_equal(s.end_ne_m, t.end_ne_m)
        assert (s.start_heading_rad, s.end_heading_rad, s.radius_m) == (t.start_heading_rad, t.end_heading_rad,
                                                                        t.radius_m)
    for w, v in zip(a.waypoints, b.waypoints, strict=True):
        np.testing.assert_array_equal(w.pos_ne_m, v.pos_ne_m)
        assert (w.heading_rad, w.roll_rad, w.g, w.h) == (v.heading_rad, v.roll_rad, v.g, v.h)


def test_map_digest_is_the_maps_value():
    """Equal maps (other objects, int or float numbers) share a digest; any change of a number,
    of the zone order or of a zone's kind gives another."""
    a = tables.map_digest(_map())
    assert a == tables.map_digest(_map())
    ints = NoFlyMap(np.array([[0, 0], [1000, 1000]]), (PolygonZone(np.array([[300, 200], [300, 400], [500, 400],
                                                                             [500, 200]])),
                                                      CircleZone(np.array([700, 600]), 80)))
    assert tables.map_digest(ints) == a
    assert tables.map_digest(_map(dn=1e-9)) != a
    w = _map()
    assert tables.map_digest(NoFlyMap(w.extent_ne_m, w.zones[::-1])) != a
    assert tables.map_digest(NoFlyMap(w.extent_ne_m, w.zones + (CircleZone(np.array([900.0, 100.0]), 10.0),))) != a
    assert tables.map_digest(NoFlyMap(w.extent_ne_m, ("not a zone",))) is None  # nothing cached for it


def test_plans_from_the_tables_equal_plans_made_without_them():
    """The second plan on an equal map (a new object, as every scenario.world() call makes) takes
    the map's validation, inflation, free field and grid distance from the tables, and is the
    first plan bit for bit; so is a plan after the tables are dropped."""
    start, goal = Pose2D(np.array([100.0, 100.0]), 0.0), np.array([900.0, 900.0])
    tables.clear()
    cold = plan(_map(), start, goal, 0.5, PARAMS)
    before = tables.stats()
    warm = plan(_map(), start, goal, 0.5, PARAMS)
    after = tables.stats()
    for name in ("problems", "inflated", "free_field", "goal_distance"):
        assert after[name]["hits"] == before[name]["hits"] + 1, name
        assert after[name]["misses"] == before[name]["misses"], name
    _same_plan(cold, warm)
    tables.clear()
    _same_plan(cold, plan(_map(), start, goal, 0.5, PARAMS))


def test_a_new_start_reuses_the_map_not_the_lattice():
    """The lattice is anchored at the start: another start makes its own free field (the map's
    inflation is reused), and plans as it would with nothing cached."""
    goal = np.array([900.0, 900.0])
    tables.clear()
    plan(_map(), Pose2D(np.array([100.0, 100.0]), 0.0), goal, None, PARAMS)
    before = tables.stats()
    other = Pose2D(np.array([113.0, 96.0]), 1.0)
    got = plan(_map(), other, goal, None, PARAMS)
    after = tables.stats()
    assert after["inflated"]["hits"] == before["inflated"]["hits"] + 1
    assert after["free_field"]["misses"] == before["free_field"]["misses"] + 1
    tables.clear()
    _same_plan(got, plan(_map(), other, goal, None, PARAMS))


def test_a_map_changed_in_place_is_planned_as_changed():
    """NoFlyMap is frozen but its arrays are not: a zone moved in place onto the old route after a
    plan is planned round, exactly as on a new map (the tables are keyed by value, never stale)."""
    start, goal = Pose2D(np.array([100.0, 100.0]), 0.8), np.array([900.0, 900.0])
    w = NoFlyMap(EXT.copy(), (CircleZone(np.array([500.0, 150.0]), 50.0),))
    first = plan(w, start, goal, None, PARAMS)
    pts, _ = sample_path(first.segments, 5.0)
    on_route = pts[len(pts) // 2]
    w.zones[0].center_ne_m[:] = on_route  # in place: same objects
    again = plan(w, start, goal, None, PARAMS)
    assert again.status == "ok"
    pts2, _ = sample_path(again.segments, 0.5)
    assert w.clearance_m(pts2).min() >= PARAMS.margin_m - 1e-6  # 1e-6 m: float rounding
    _same_plan(again, plan(NoFlyMap(EXT.copy(), (CircleZone(on_route.copy(), 50.0),)), start, goal, None, PARAMS))


def test_bad_maps_are_still_refused_with_their_key():
    """A cached map's problems are the map's: a bad polygon is refused every time, and a good map
    planned in between does not hide it."""
    bad = NoFlyMap(EXT.copy(), (PolygonZone(np.array([[100.0, 100.0], [200.0, 200.0], [100.0, 200.0],
                                                      [200.0, 100.0]])),))
    start, goal = Pose2D(np.array([50.0, 50.0]), 0.0), np.array([900.0, 900.0])
    for _ in range(2):
        r = plan(bad, start, goal, None, PARAMS)
        assert r.status == "no_path" and "no_fly[0].polygon_ne_m: self-intersecting polygon" in r.reason
        assert plan(_map(), start, goal, None, PARAMS).status == "ok"


def test_the_standard_planner_and_replans_share_the_tables_and_are_unchanged():
    """plan_standard and replan take the map's tables too; each result equals a cold one."""
    rng = np.random.default_rng(5)
    world = random_map(rng, 5, keep_free=(np.array([100.0, 100.0]), np.array([900.0, 900.0])), keep_free_m=80.0)
    start, goal = Pose2D(np.array([100.0, 100.0]), 0.3), np.array([900.0, 900.0])
    tables.clear()
    s1 = plan_standard(world, start, goal, PARAMS)
    base = plan(world, start, goal, None, PARAMS)
    s2 = plan_standard(world, start, goal, PARAMS)
    assert (s1.length_m, s1.expansions) == (s2.length_m, s2.expansions)
    pts, _ = sample_path(base.segments, 1.0)
    popup = NoFlyMap(world.extent_ne_m, world.zones + (CircleZone(pts[len(pts) // 2].copy(), 40.0),))
    rp = ReplanParams(budget_expansions=3000)
    args = (base.segments, 0, start.pos_ne_m, 13.0, goal, None, PARAMS, rp)
    d1 = replan(popup, *args)
    d2 = replan(popup, *args)
    tables.clear()
    d3 = replan(popup, *args)
    assert d1.action == d2.action == d3.action
    for d in (d2, d3):
        assert [(s.kind, s.length_m, tuple(s.end_ne_m)) for s in d.segments] == \
            [(s.kind, s.length_m, tuple(s.end_ne_m)) for s in d1.segments]


def test_the_tables_stay_bounded():
    """Many maps and starts never hold more than the tables' bounds."""
    tables.clear()
    goal = np.array([900.0, 900.0])
    for k in range(70):
        w = NoFlyMap(EXT.copy(), (CircleZone(np.array([500.0, 300.0 + k]), 40.0),))
        plan(w, Pose2D(np.array([100.0 + 0.5 * k, 100.0]), 0.0), goal, math.pi / 4,
             PlannerParams(max_expansions=50, polish_expansions=0, alternative_route=False))
    st = tables.stats()
    assert all(v["entries"] <= 64 for v in st.values()), st


@pytest.fixture(autouse=True)
def _fresh_tables():
    yield
    tables.clear()
