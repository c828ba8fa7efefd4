"""Modified A*: invariants of the planned path on seeded random maps, exact goal poses, time
limit, determinism and bad input. Frame (north, east) [m], heading clockwise from north [rad]."""

import dataclasses
import math
import time

import numpy as np
import pytest

from skyscout.planner import astar
from skyscout.planner import geometry as geo
from skyscout.planner.astar import plan, successor_offsets
from skyscout.planner.kernels import distance_to_path
from skyscout.planner.map import CircleZone, NoFlyMap, PolygonZone, random_map
from skyscout.planner.path import PlannerParams, Pose2D, sample_path

PARAMS = PlannerParams()
EXT = np.array([[0.0, 0.0], [1000.0, 1000.0]])


def _cases(n, with_heading=True):
    rng = np.random.default_rng(7)
    out = []
    for _ in range(n):
        start = rng.uniform(60.0, 240.0, 2)
        goal = rng.uniform(760.0, 940.0, 2)
        world = random_map(rng, n_zones=5, keep_free=(start, goal),
                           keep_free_m=PARAMS.margin_m + PARAMS.min_turn_radius_m)
        h0 = float(rng.uniform(-math.pi, math.pi))
        gh = float(rng.uniform(-math.pi, math.pi)) if with_heading else None
        out.append((world, Pose2D(start, h0), goal, gh))
    return out


CASES = _cases(5) + _cases(3, with_heading=False)


def _check_path(world, start, goal, gh, r, params=PARAMS):
    assert r.status == "ok", r.reason
    segs = r.segments
    # starts at the start pose
    np.testing.assert_allclose(segs[0].start_ne_m, start.pos_ne_m, atol=1e-9)
    assert abs(geo.wrap_angle(segs[0].start_heading_rad - start.heading_rad)) <= 1e-9
    # ends at the goal (pose when a heading is asked for)
    np.testing.assert_allclose(segs[-1].end_ne_m, goal, atol=1e-6)  # 1e-6 m: closed-form chain
    if gh is not None:
        assert abs(geo.wrap_angle(segs[-1].end_heading_rad - gh)) <= 1e-9
    for a, b in zip(segs[:-1], segs[1:]):
        assert np.hypot(*(a.end_ne_m - b.start_ne_m)) <= 1e-6
        assert abs(geo.wrap_angle(a.end_heading_rad - b.start_heading_rad)) <= 1e-9  # G1
    for s in segs:
        if s.kind == "arc":
            assert abs(s.radius_m) >= params.min_turn_radius_m * (1 - 1e-9)
            # the arc's own end agrees with its closed form (no hidden kink inside a segment)
            np.testing.assert_allclose(s.point_at(s.length_m)[0], s.end_ne_m, atol=1e-6)
            assert abs(geo.wrap_angle(s.point_at(s.length_m)[1] - s.end_heading_rad)) <= 1e-9
            assert s.roll_rad == pytest.approx(geo.coordinated_roll_rad(s.radius_m, params.airspeed_mps))
        else:
            assert s.roll_rad == 0.0 and s.radius_m is None
    pts, _ = sample_path(segs, 0.5)
    assert world.clearance_m(pts).min() >= params.margin_m - 1e-6  # 1e-6 m: float rounding
    assert world.inside_extent(pts).all()
    assert r.length_m >= np.hypot(*(goal - start.pos_ne_m)) - 1e-9
    assert r.length_m == pytest.approx(sum(s.length_m for s in segs))
    assert r.cost >= r.length_m - 1e-9
    # waypoints: the start plus one per segment end, cost accumulating to the plan's cost
    assert len(r.waypoints) == len(segs) + 1
    g = [w.g for w in r.waypoints]
    assert np.all(np.diff(g) >= 0) and g[-1] == pytest.approx(r.cost)
    assert r.waypoints[-1].h == 0.0


@pytest.mark.parametrize("k", range(len(CASES)))
def test_path_invariants_on_seeded_random_maps(k):
    world, start, goal, gh = CASES[k]
    _check_path(world, start, goal, gh, plan(world, start, goal, gh, PARAMS))


def test_zero_margin_never_crosses_a_zone():
    """Regression: with margin 0 a line crossing an edge has distance 0 >= 0 and passed."""
    p = dataclasses.replace(PARAMS, margin_m=0.0)
    for world, start, goal, gh in CASES[:4]:
        r = plan(world, start, goal, gh, p)
        _check_path(world, start, goal, gh, r, p)
        pts, _ = sample_path(r.segments, 0.5)
        assert world.clearance_m(pts).min() > 0.0


@pytest.mark.parametrize("heuristic", ["thesis", "euclidean"])
def test_other_heuristics_give_valid_paths(heuristic):
    world, start, goal, gh = CASES[0]
    p = dataclasses.replace(PARAMS, heuristic=heuristic)
    _check_path(world, start, goal, gh, plan(world, start, goal, gh, p), p)


def test_without_shortcut_the_lattice_path_is_still_valid():
    world, start, goal, gh = CASES[1]
    # plain A*; a generous limit: this search expands hundreds of nodes and the suite runs in parallel
    p = dataclasses.replace(PARAMS, shortcut=False, obstacle_aware=False, heuristic_weight=1.0, batch=1,
                            time_limit_s=30.0)
    _check_path(world, start, goal, gh, plan(world, start, goal, gh, p), p)


def test_same_input_same_output():
    world, start, goal, gh = CASES[2]
    a = plan(world, start, goal, gh, PARAMS).to_document()
    b = plan(world, start, goal, gh, PARAMS).to_document()
    a.pop("plan_time_s"), b.pop("plan_time_s")
    assert a == b


def test_free_space_plan_is_the_exact_dubins_path():
    # GIVEN no zones and k_phi = 0 (the cost is the length) THEN the plan is the shortest Dubins path
    rng = np.random.default_rng(7)
    empty = NoFlyMap(EXT, ())
    p = dataclasses.replace(PARAMS, k_phi_m_per_rad=0.0)
    for _ in range(10):
        s, g = rng.uniform(300, 700, 2), rng.uniform(300, 700, 2)
        h0, h1 = (float(x) for x in rng.uniform(-math.pi, math.pi, 2))
        r = plan(empty, Pose2D(s, h0), g, h1, p)
        assert r.expansions == 1
        assert r.length_m == pytest.approx(float(geo.dubins_lengths(s, h0, g, h1, p.min_turn_radius_m)), rel=1e-9)


def test_straight_ahead_is_one_line():
    r = plan(NoFlyMap(EXT, ()), Pose2D(np.array([100.0, 500.0]), 0.0), np.array([900.0, 500.0]), 0.0, PARAMS)
    assert [s.kind for s in r.segments] == ["line"]
    assert r.length_m == pytest.approx(800.0) and r.cost == pytest.approx(800.0)


def test_path_around_a_wall_hugs_it_no_closer_than_the_margin():
    wall = PolygonZone(np.array([[450.0, 0.0], [550.0, 0.0], [550.0, 800.0], [450.0, 800.0]]))
    world = NoFlyMap(EXT, (wall,))
    start, goal = Pose2D(np.array([100.0, 300.0]), 0.0), np.array([900.0, 300.0])
    r = plan(world, start, goal, 0.0, PARAMS)
    _check_path(world, start, goal, 0.0, r)
    # it must pass the wall's end at e >= 800 + margin, and not wander far beyond it
    pts, _ = sample_path(r.segments, 1.0)
    assert pts[:, 1].max() >= 815.0 - 1e-6
    assert r.length_m < 1.6 * (2 * math.hypot(400.0, 515.0))  # about the taut string around the wall
    assert distance_to_path(r.segments, goal[None])[0] == pytest.approx(0.0, abs=1e-6)


def test_unsolvable_map_reports_no_path_within_the_time_limit():
    # a wall right across the map: nothing gets through
    wall = PolygonZone(np.array([[480.0, 0.0], [520.0, 0.0], [520.0, 1000.0], [480.0, 1000.0]]))
    world = NoFlyMap(EXT, (wall,))
    p = dataclasses.replace(PARAMS, time_limit_s=0.3)
    r = plan(world, Pose2D(np.array([100.0, 500.0]), 0.0), np.array([900.0, 500.0]), None, p)
    assert r.status == "no_path" and r.reason
    assert r.plan_time_s <= 0.3 + 0.25  # 0.25 s: one expansion plus the result on a loaded machine
    assert r.to_document()["segments"] == []


def test_enclosed_goal_exhausts_the_search_quickly():
    # the goal sits in a small pocket the aircraft cannot enter: the reachable lattice is searched out
    ring = tuple(CircleZone(np.array([500.0 + 120 * math.cos(a), 500.0 + 120 * math.sin(a)]), 50.0)
                 for a in np.linspace(0, 2 * math.pi, 9)[:-1])
    world = NoFlyMap(np.array([[0.0, 0.0], [300.0, 300.0]]) + 350.0, ring)
    p = dataclasses.replace(PARAMS, time_limit_s=5.0)
    r = plan(world, Pose2D(np.array([365.0, 365.0]), 0.0), np.array([500.0, 500.0]), None, p)
    assert r.status == "no_path"
    assert "exhausted" in r.reason or "time limit" in r.reason


@pytest.mark.parametrize(
    "start, goal, words",
    [
        ((450.0, 450.0), (900.0, 900.0), "start is inside a no-fly zone"),
        ((390.0, 450.0), (900.0, 900.0), "start is within margin_m"),
        ((100.0, 100.0), (450.0, 450.0), "goal is inside a no-fly zone"),
        ((-5.0, 100.0), (900.0, 900.0), "start is outside the map extent"),
    ],
)
def test_bad_endpoints_give_no_path_with_a_reason(start, goal, words):
    world = NoFlyMap(EXT, (PolygonZone(np.array([[400.0, 400.0], [400.0, 500.0], [500.0, 500.0], [500.0, 400.0]])),))
    r = plan(world, Pose2D(np.array(start), 0.0), np.array(goal), None, PARAMS)
    assert r.status == "no_path" and words in r.reason


def test_bad_map_or_params_give_no_path_with_the_key():
    world = NoFlyMap(EXT, (PolygonZone(np.array([[400.0, 400.0], [500.0, 500.0]])),))
    r = plan(world, Pose2D(np.array([100.0, 100.0]), 0.0), np.array([900.0, 900.0]), None, PARAMS)
    assert r.status == "no_path" and "no_fly[0].polygon_ne_m" in r.reason
    r = plan(NoFlyMap(EXT, ()), Pose2D(np.array([100.0, 100.0]), 0.0), np.array([900.0, 900.0]), None,
             dataclasses.replace(PARAMS, min_turn_radius_m=0.0))
    assert r.status == "no_path" and "planner.min_turn_radius_m" in r.reason


def test_successor_offsets_rotate_with_the_heading_bin():
    # GIVEN grid 20 m, R 60 m, 24 bins: n = 3 cells; a quarter turn of heading (6 bins) rotates the
    # reachable offsets by 90 deg, (n, e) -> (-e, n)
    t = successor_offsets(20.0, 60.0, 60.0, 24, math.pi / 2)
    assert len(t) == 24
    for b in range(24):
        assert np.abs(t[b]).max() <= 3
        rot = {(-int(e), int(n)) for n, e in t[b]}
        assert rot == {(int(n), int(e)) for n, e in t[(b + 6) % 24]}
    # heading north (bin 0): straight ahead (1, 0) is reachable, straight behind is not
    s0 = {(int(n), int(e)) for n, e in t[0]}
    assert (1, 0) in s0 and (-1, 0) not in s0 and (0, 1) not in s0


def test_shortcut_never_costs_more_and_removes_weaving():
    # GIVEN the same search with and without the shortcut pass THEN the pass never raises the
    # cost, and on these maps it removes bank reversals of the lattice arcs somewhere. One search
    # only: which later searches run depends on the first plan's length, so a plan of several
    # searches may pick another route with or without the pass
    better = 0
    one = dataclasses.replace(PARAMS, alternative_route=False)
    for world, start, goal, gh in CASES[:5]:
        a = plan(world, start, goal, gh, one)
        b = plan(world, start, goal, gh, dataclasses.replace(one, shortcut=False))
        assert a.cost <= b.cost + 1e-9
        better += a.cost < b.cost - 1.0  # 1 m of cost: a real, not a rounding, improvement
    assert better >= 1


def test_grid_distance_follows_straight_lines_within_the_knight_move_bound():
    """16-connected: in open space the grid distance lies between the straight-line distance and
    3 % above it (8-connected moves give up to 8.2 %); cut-off points are inf."""
    from skyscout.planner.astar import grid_distance_to_goal

    free = np.ones((41, 41))
    free[:, 30] = -1.0  # a wall: everything beyond it is cut off
    goal = np.array([400.3, 200.7])
    d = grid_distance_to_goal(free, np.zeros(2), 20.0, goal)
    gi, gj = np.meshgrid(np.arange(41), np.arange(41), indexing="ij")
    e = np.hypot(20.0 * gi - goal[0], 20.0 * gj - goal[1])
    assert np.isinf(d[:, 30:]).all()
    near = d[:, :30]
    assert (near >= e[:, :30] - 1e-6).all()  # 1e-6 m: the goal's join weights carry 1e-9 m
    far = e[:, :30] > 100.0  # beyond the goal's own cell the move set sets the bound
    assert (near[far] <= 1.03 * e[:, :30][far]).all()
    assert (near[far] / e[:, :30][far]).max() > 1.01  # a lattice metric, not a copy of e


def _benchmark_case(seed):
    """A random map as benchmarks/planner.py draws it (seeds 0 and 9 there were the worst)."""
    rng = np.random.default_rng(seed)
    start = rng.uniform(60.0, 240.0, 2)
    goal = rng.uniform(760.0, 940.0, 2)
    world = random_map(rng, n_zones=6, keep_free=(start, goal), keep_free_m=PARAMS.margin_m + PARAMS.min_turn_radius_m)
    return world, Pose2D(start, float(rng.uniform(-math.pi, math.pi))), goal, float(rng.uniform(-math.pi, math.pi))


def test_alternative_route_never_costs_more_and_finds_the_other_side():
    """The second search round the first route's corridor is kept only when cheaper: never a
    worse cost, a valid path either way, and on maps where the first search took the wrong side
    of a zone a clearly cheaper plan (seed 9: 1472 -> 1279 m of cost, measured)."""
    one = dataclasses.replace(PARAMS, alternative_route=False, time_limit_s=20.0)
    two = dataclasses.replace(PARAMS, time_limit_s=20.0)  # generous: the suite runs on a loaded machine
    gains = []
    for seed in (0, 9, 11):
        world, start, goal, gh = _benchmark_case(seed)
        a, b = plan(world, start, goal, gh, one), plan(world, start, goal, gh, two)
        _check_path(world, start, goal, gh, b)
        assert b.cost <= a.cost + 1e-9
        assert b.expansions > a.expansions  # the second search ran (its count is included)
        assert 0 < a.first_path_expansions < a.expansions  # the rest polished the first path
        # the second search's budget: 1.5 x the first one's expansions to its first path, + a batch;
        # the narrow-gap search's: GAP_MAX_EXPANSIONS + a batch; the goal-side search's: GAP_MAX_EXPANSIONS
        # to its first path, then its polish, + a batch each
        alt = math.ceil(1.5 * a.first_path_expansions)
        extra = alt + 2 * astar.GAP_MAX_EXPANSIONS + PARAMS.polish_expansions + 4 * PARAMS.batch
        assert b.expansions - a.expansions <= extra
        gains.append(a.cost - b.cost)
    assert max(gains) > 0.05 * 1000.0  # > 50 m of cost on at least one 1 km map


def test_work_limit_bounds_both_searches_together():
    """max_expansions (the simulation's reproducible budget) caps the expansions of the first and
    the alternative search together, to within one batch; without a path it says so."""
    world, start, goal, gh = _benchmark_case(0)  # needs ~80 + ~60 expansions unlimited
    free = plan(world, start, goal, gh, dataclasses.replace(PARAMS, time_limit_s=20.0))
    assert free.status == "ok" and free.expansions > 100
    for cap in (100, 130):
        r = plan(world, start, goal, gh, dataclasses.replace(PARAMS, time_limit_s=20.0, max_expansions=cap))
        assert r.status == "ok"
        assert r.expansions <= cap + 2 * (PARAMS.batch - 1)  # each search may finish its batch
    r = plan(world, start, goal, gh, dataclasses.replace(PARAMS, max_expansions=4))
    assert r.status == "no_path" and r.reason.startswith("work limit 4 expansions")


def _doc_but_time(r):
    d = r.to_document()
    d.pop("plan_time_s")
    return d


def test_with_a_work_budget_the_plan_does_not_depend_on_the_wall_limit():
    """Issue 18: the take-off plan was cut by the wall clock, so the plan (and a replay) depended on
    the machine's load. GIVEN a work budget that binds (130 of the ~140 expansions the plan takes
    unlimited) WHEN the same plan is made under wall limits from 1e-9 s to 100 s THEN each result
    is the generous limit's plan exactly, or no_path by the documented wall-clock cap; the budget
    in the plan document says which limit bound it."""
    world, start, goal, gh = _benchmark_case(0)
    budget = dataclasses.replace(PARAMS, max_expansions=130)
    ref = plan(world, start, goal, gh, dataclasses.replace(budget, time_limit_s=100.0))
    assert ref.status == "ok" and ref.bound_by == "expansions"
    assert ref.to_document()["budget"] == {"expansions": 130, "time_limit_s": 100.0, "bound_by": "expansions"}
    for limit in (1e-9, 1e-4, 1e-3, 0.01, 0.1, 1.0, 100.0, 100.0):
        r = plan(world, start, goal, gh, dataclasses.replace(budget, time_limit_s=limit))
        if r.status == "ok":
            assert _doc_but_time(r) == dict(_doc_but_time(ref), budget=dict(ref.to_document()["budget"],
                                                                           time_limit_s=limit))
        else:
            assert r.reason.startswith(f"time limit {limit:g} s") and r.bound_by == "time" and not r.segments
    tiny = plan(world, start, goal, gh, dataclasses.replace(budget, time_limit_s=1e-9))
    assert tiny.status == "no_path" and tiny.to_document()["budget"]["bound_by"] == "time"
    free = plan(world, start, goal, gh, dataclasses.replace(PARAMS, time_limit_s=100.0))
    assert free.status == "ok" and free.bound_by is None and free.to_document()["budget"]["expansions"] is None


class _LateClock:
    """time as planner.astar sees it, from the second reading on late_s [s] later: the machine
    stalled after the compiled search (which reads the real clock) found its path."""

    def __init__(self, late_s: float):
        self._real, self._late_s, self.calls = time.perf_counter, late_s, 0

    def perf_counter(self) -> float:
        self.calls += 1
        return self._real() + (0.0 if self.calls == 1 else self._late_s)


def test_past_the_wall_cap_a_budgeted_plan_is_no_path_not_the_plan_found_by_then(monkeypatch):
    """With a work budget the wall clock is a hard cap over the whole call: a plan that overran
    it (here: the clock jumps 5 s after the search) is no_path, as a search the clock had cut
    would be; without a budget the plan found is kept (anytime) and says the clock bound it."""
    world, start, goal, gh = _benchmark_case(0)
    monkeypatch.setattr(astar, "time", _LateClock(5.0))
    r = plan(world, start, goal, gh, dataclasses.replace(PARAMS, max_expansions=10_000))
    assert r.status == "no_path" and r.reason.startswith("time limit 1 s (the wall-clock cap over a budget of 10000")
    assert r.bound_by == "time" and r.segments == () and r.expansions > 0
    monkeypatch.setattr(astar, "time", _LateClock(5.0))
    anytime = plan(world, start, goal, gh, PARAMS)
    assert anytime.status == "ok" and anytime.bound_by == "time"


def test_start_fan_turns_tightly_where_the_lattice_cannot(monkeypatch):
    """From the start, a minimum-radius turn then a straight line: on the benchmark maps where the
    start heading points away from the route BIT* takes (seeds 25 and 37, measured 1277 -> 1182 m
    and 1218 -> 1118 m), the plan is clearly shorter and cheaper with the fan than without, and a
    valid path either way, starting with a turn of exactly R_min and then a line. The fan alone: the
    goal-side search (which shortens map 25's plan without a fan to 1199 m) is left out."""
    monkeypatch.setattr(astar, "_goal_side_search", lambda *a: a[5])  # returns the best so far
    off = dataclasses.replace(PARAMS, start_fan_m=0.0, time_limit_s=20.0)
    on = dataclasses.replace(PARAMS, time_limit_s=20.0)
    for seed in (25, 37):
        world, start, goal, gh = _benchmark_case(seed)
        a, b = plan(world, start, goal, gh, off), plan(world, start, goal, gh, on)
        _check_path(world, start, goal, gh, a, off)
        _check_path(world, start, goal, gh, b, on)
        assert b.cost < a.cost - 30.0 and b.length_m < a.length_m - 30.0
        s0, s1 = b.segments[0], b.segments[1]
        assert s0.kind == "arc" and abs(abs(s0.radius_m) - PARAMS.min_turn_radius_m) < 1e-9 and s1.kind == "line"


def _hard_case(seed):
    """A map of benchmarks/planner.py's harder family (issue 19)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[3] / "benchmarks" / "planner.py"
    spec = importlib.util.spec_from_file_location("benchmark_planner", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.hard_case(seed, PlannerParams(max_expansions=10_000))


@pytest.mark.parametrize("seed, bitstar_m", [(134, 990.48), (100, 1195.07)])
def test_the_narrow_gap_search_flies_through_gaps_the_grid_shuts(seed, bitstar_m, monkeypatch):
    """GIVEN harder-benchmark maps whose shortest route passes a gap between zones that holds no free
    lattice point (OMPL BIT* given 5 s found bitstar_m at k_phi 0) WHEN planned THEN the plan is within
    3 % of BIT*'s length, valid, and without the narrow-gap search it goes round the other way, more
    than 5 % longer."""
    world, start, goal, gh, _ = _hard_case(seed)
    params = PlannerParams(max_expansions=10_000, k_phi_m_per_rad=0.0)
    r = plan(world, start, goal, gh, params)
    _check_path(world, start, goal, gh, r)
    assert r.length_m <= 1.03 * bitstar_m
    monkeypatch.setattr(astar, "GAP_TRIGGER", math.inf)
    blind = plan(world, start, goal, gh, params)
    assert blind.status == "ok" and blind.length_m > 1.05 * bitstar_m


def test_a_plan_shorter_than_the_grid_distance_gets_the_narrow_gap_search(monkeypatch):
    """GIVEN map 203 of the harder benchmark (free goal heading; OMPL BIT* given 5 s: 1082.92 m at k_phi 0),
    where the grid distance through free points, which prunes the first search's polish, is longer at the
    start than the plan found (no lower bound there), and the plan is within GAP_TRIGGER of its lower
    bound WHEN planned THEN the narrow-gap search runs and the plan is valid and within 3 % of BIT*'s
    length; without that trigger it stays more than 3 % longer."""
    world, start, goal, gh, _ = _hard_case(203)
    params = PlannerParams(max_expansions=10_000, k_phi_m_per_rad=0.0)
    r = plan(world, start, goal, gh, params)
    _check_path(world, start, goal, gh, r)
    assert r.length_m <= 1.03 * 1082.92
    monkeypatch.setattr(astar, "_grid_overestimates", lambda *a: False)
    assert plan(world, start, goal, gh, params).length_m > 1.03 * 1082.92


def test_a_plan_still_long_gets_a_search_with_finer_heading_bins(monkeypatch):
    """GIVEN map 401 of the harder benchmark (goal heading fixed; BIT* given 5 s: 1227.28 m at k_phi 0),
    whose route threads between two zones at one heading, which the closed set of 24 heading bins loses,
    so every search with them ends on the other side of a zone (5.2 % longer) WHEN planned THEN the
    search with FINE_BINS_FACTOR times the bins finds the route: valid and within 3 % of BIT*'s
    length, also with the default k_phi (valid, cheaper than without it); without it more than 3 % longer."""
    world, start, goal, gh, _ = _hard_case(401)
    params = PlannerParams(max_expansions=10_000, k_phi_m_per_rad=0.0)
    r = plan(world, start, goal, gh, params)
    _check_path(world, start, goal, gh, r)
    assert r.length_m <= 1.03 * 1227.28
    pk = PlannerParams(max_expansions=10_000)
    rk = plan(world, start, goal, gh, pk)
    _check_path(world, start, goal, gh, rk, pk)
    monkeypatch.setattr(astar, "_fine_heading_search", lambda *a: a[5])  # returns the best so far
    assert plan(world, start, goal, gh, params).length_m > 1.03 * 1227.28
    assert plan(world, start, goal, gh, pk).cost > rk.cost + 1.0


@pytest.mark.parametrize("seed, bitstar_m, without", [(281, 1307.29, 1.08), (592, 1252.13, 1.04),
                                                       (280, 1185.25, 1.10), (292, 1430.89, 1.03),
                                                       (548, 1110.29, 1.05), (224, 1229.99, 1.02)])
def test_a_doubtful_plan_is_searched_from_the_goal_side_too(seed, bitstar_m, without, monkeypatch):
    """GIVEN harder-benchmark maps with a fixed goal heading and a zone near the goal where every search
    from the start ends on a longer route (BIT* given 5 s: bitstar_m at k_phi 0; map 281: the first
    search's analytic word at its first expansion; map 280: a start heading away from a route that
    threads between zones; map 292: the longer side of one zone; maps 548 and 224: an arrival 2-6 %
    longer, within GAP_TRIGGER of the lower bound) WHEN planned THEN the plan, found by
    the search from the goal pose flown backwards and reversed, is valid and within 3 % of BIT*'s
    length (281 and 592: no longer than it); without that search it is `without` times BIT*'s or more."""
    world, start, goal, gh, _ = _hard_case(seed)
    params = PlannerParams(max_expansions=10_000, k_phi_m_per_rad=0.0)
    r = plan(world, start, goal, gh, params)
    _check_path(world, start, goal, gh, r)
    assert r.length_m <= (1.0 if seed in (281, 592) else 1.03) * bitstar_m
    monkeypatch.setattr(astar, "_goal_side_search", lambda *a: a[5])  # returns the best so far
    assert plan(world, start, goal, gh, params).length_m > without * bitstar_m


def test_the_goal_side_search_has_its_own_lower_trigger(monkeypatch):
    """GIVEN map 548 of the harder benchmark, whose first plan is 5.6 % longer than BIT*'s (1110.29 m at
    k_phi 0) but within GAP_TRIGGER of its lower bound WHEN the goal-side search had the narrow-gap
    search's trigger THEN it would not run and the plan stays that long; with its own
    (GOAL_SIDE_TRIGGER) the plan is within 1 % of BIT*."""
    world, start, goal, gh, _ = _hard_case(548)
    params = PlannerParams(max_expansions=10_000, k_phi_m_per_rad=0.0)
    assert astar.GOAL_SIDE_TRIGGER < astar.GAP_TRIGGER
    assert plan(world, start, goal, gh, params).length_m <= 1.01 * 1110.29
    monkeypatch.setattr(astar, "GOAL_SIDE_TRIGGER", astar.GAP_TRIGGER)
    assert plan(world, start, goal, gh, params).length_m > 1.05 * 1110.29


def test_a_path_reversed_is_the_same_path_flown_the_other_way():
    """reversed_segments: GIVEN a planned path with lines and both turn directions WHEN reversed THEN
    it starts where the path ends (heading + pi) and ends where it starts, is G1 (each segment starts
    where and as the one before ends), every point of it is a point of the path, the lengths and
    radii are the path's (turns the other way), and reversed twice it is the path again."""
    world, start, goal, gh = _benchmark_case(9)
    r = plan(world, start, goal, gh, dataclasses.replace(PARAMS, time_limit_s=20.0))
    segs = list(r.segments)
    assert {s.kind for s in segs} == {"line", "arc"} and len({np.sign(s.radius_m) for s in segs if s.radius_m}) == 2
    back = astar.reversed_segments(segs)
    assert np.allclose(back[0].start_ne_m, segs[-1].end_ne_m) and np.allclose(back[-1].end_ne_m, segs[0].start_ne_m)
    assert abs(geo.wrap_angle(back[0].start_heading_rad - segs[-1].end_heading_rad - math.pi)) < 1e-12
    for a, b in zip(back, back[1:]):
        assert np.allclose(a.end_ne_m, b.start_ne_m, atol=1e-9)
        assert abs(geo.wrap_angle(a.end_heading_rad - b.start_heading_rad)) < 1e-9
    fwd, _ = sample_path(segs, 2.0)
    rev, _ = sample_path(back, 2.0)
    d = np.min(np.hypot(*(rev[:, None, :] - fwd[None, :, :]).transpose(2, 0, 1)), axis=1)
    assert d.max() < 1.0  # samples 2 m apart: within a sample spacing of the path everywhere
    assert sorted(s.length_m for s in back) == sorted(s.length_m for s in segs)
    assert [s.radius_m for s in back] == [None if s.radius_m is None else -s.radius_m for s in reversed(segs)]
    twice = astar.reversed_segments(back)
    for a, b in zip(twice, segs):
        assert np.allclose(a.start_ne_m, b.start_ne_m) and np.allclose(a.end_ne_m, b.end_ne_m)
        assert abs(geo.wrap_angle(a.start_heading_rad - b.start_heading_rad)) < 1e-12
        assert a.radius_m == b.radius_m and a.roll_rad == b.roll_rad


@pytest.mark.parametrize("heuristic,obstacle_aware", [("thesis", False), ("dubins", False), ("euclidean", False)])
def test_the_goal_side_search_needs_the_obstacle_aware_heuristic(heuristic, obstacle_aware, monkeypatch):
    """As every alternative search, the goal-side search runs only with the obstacle-aware heuristic:
    without it (the thesis's and the ablations' settings) a plan is one search. GIVEN map 281 (whose
    plan the goal-side search shortens) WHEN planned so THEN every search starts at the start pose."""
    world, start, goal, gh, _ = _hard_case(281)
    params = PlannerParams(max_expansions=10_000, k_phi_m_per_rad=0.0, heuristic=heuristic,
                           obstacle_aware=obstacle_aware, time_limit_s=20.0)
    starts = []
    orig = astar._plan_once

    def spy(st, p, *a, **k):
        starts.append(tuple(st.pos_ne_m))
        return orig(st, p, *a, **k)
    monkeypatch.setattr(astar, "_plan_once", spy)
    plan(world, start, goal, gh, params)
    assert starts and set(starts) == {tuple(start.pos_ne_m)}


@pytest.mark.parametrize("seed", [0, 9, 11, 25])
def test_a_search_with_a_cost_bound_returns_only_cheaper_plans(seed):
    """The searches after a plan's first count only a plan cheaper than the best so far
    (cost_bound_m): GIVEN the first search's plan on a benchmark map WHEN the same search runs bounded
    just below its cost THEN it finds no plan or a cheaper one, and unbounded it finds that plan."""
    world, start, goal, gh = _benchmark_case(seed)
    params = dataclasses.replace(PARAMS, time_limit_s=20.0)
    t0 = time.perf_counter()
    su = astar._setup(world, start, goal, gh, params, t0)
    free = astar._plan_once(start, params, t0, su)
    assert free.status == "ok"
    bounded = astar._plan_once(start, params, t0, su, cost_bound_m=free.cost - 1e-3)
    assert bounded.status != "ok" or bounded.cost < free.cost - 1e-3
    again = astar._plan_once(start, params, t0, su, cost_bound_m=math.inf)
    assert again.status == "ok" and again.cost == free.cost


def test_a_budget_spent_without_a_path_is_rescued_through_the_narrow_gaps(monkeypatch):
    """GIVEN the harder-benchmark corridor map whose gaps hold circles (BIT* given 5 s: 1251.0 m) WHEN
    planned within the take-off budget (10,000 expansions) THEN the narrow-gap search finds a valid plan
    within 3 % of BIT*'s length with the half the first search left it, where the first search alone
    spends the whole budget without a path."""
    world, start, goal, gh, kind = _hard_case(192)
    assert kind == "corridor"
    params = PlannerParams(max_expansions=10_000, k_phi_m_per_rad=0.0)
    r = plan(world, start, goal, gh, params)
    _check_path(world, start, goal, gh, r)
    assert r.length_m <= 1.03 * 1251.0 and r.expansions <= 10_000 + 2 * params.batch
    monkeypatch.setattr(astar, "FIRST_SHARE", 1.0)
    monkeypatch.setattr(astar, "_gap_search_possible", lambda p: False)
    alone = plan(world, start, goal, gh, params)
    assert alone.status == "no_path" and alone.reason.startswith("work limit 10000 expansions")
