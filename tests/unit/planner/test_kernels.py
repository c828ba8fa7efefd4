"""The compiled planner (planner/kernels.py) against its plain numpy statement
(tests/unit/planner/planner_reference.py, planner/geometry.py, planner/map.py) on seeded random inputs:
the same clearance verdicts, distances, Dubins lengths and, step for step, the same searches."""

import dataclasses
import math

import numpy as np
import pytest

from skyscout.planner import geometry as geo
from skyscout.planner import kernels
from skyscout.planner.astar import _Checker, plan, start_lattice
from skyscout.planner.map import Inflated, random_map
from skyscout.planner.path import PlannerParams, Pose2D, arc_segment, distance_to_path, line_segment
from skyscout.planner.standard import plan_standard
from planner_reference import ReferenceChecker, grid_distance_reference, plan_reference, plan_standard_reference

# the reference is the search without the start fan; the suite runs on a loaded machine
PARAMS = dataclasses.replace(PlannerParams(), time_limit_s=30.0, start_fan_m=0.0)


def _case(seed, with_heading=True):
    rng = np.random.default_rng(seed)
    start = rng.uniform(60.0, 240.0, 2)
    goal = rng.uniform(760.0, 940.0, 2)
    world = random_map(rng, n_zones=6, keep_free=(start, goal), keep_free_m=PARAMS.margin_m + PARAMS.min_turn_radius_m)
    h0 = float(rng.uniform(-math.pi, math.pi))
    gh = float(rng.uniform(-math.pi, math.pi))
    return world, Pose2D(start, h0), goal, gh if with_heading else None


def _random_prims(rng, n):
    """Seeded arcs and lines over a 1 km map: (n, 5) rows (n0, e0, h0, rho, L)."""
    line = rng.random(n) < 0.3
    rho = np.where(line, 0.0, rng.choice([-1.0, 1.0], n) * rng.uniform(60.0, 400.0, n))
    return np.column_stack([rng.uniform(0, 1000, n), rng.uniform(0, 1000, n), rng.uniform(-4, 4, n), rho,
                            rng.uniform(1.0, 500.0, n)])


def _checkers(world, grid=20.0, margin=15.0):
    infl = Inflated.build(world, margin)
    origin, _, _, ni, nj, lat = start_lattice(np.array([3.0, 7.0]), infl.extent_ne_m, grid)
    free = infl.free_field(lat, 2.0 * grid).reshape(ni, nj)
    return infl, _Checker(infl, origin, grid, ni, nj, free), ReferenceChecker(infl, origin, grid, ni, nj, free), lat


@pytest.mark.parametrize("seed", range(6))
def test_clearance_verdicts_equal_the_analytic_check(seed):
    """Stages 1-3 compiled give exactly the numpy analytic verdict on 400 seeded prims per map,
    and the compiled analytic check alone does too."""
    rng = np.random.default_rng(100 + seed)
    infl, fast, ref, _ = _checkers(random_map(rng, n_zones=6))
    P = _random_prims(rng, 400)
    truth = ref.exact(P)
    assert 0.2 < truth.mean() < 0.8  # both verdicts are common: the corpus exercises the check
    np.testing.assert_array_equal(fast.prims_clear(P), truth)
    np.testing.assert_array_equal(kernels.exact_prims(np.ascontiguousarray(P), *infl.kernel_args()), truth)


def test_check_prims_is_sound_per_stage_and_per_group():
    """CLEAR only where the analytic check clears, BLOCKED groups hold an analytically blocked
    prim, and UNDECIDED is rare (the fine stage decides most pieces near a boundary)."""
    rng = np.random.default_rng(5)
    infl, fast, ref, _ = _checkers(random_map(rng, n_zones=6))
    P = _random_prims(rng, 600)
    group = np.repeat(np.arange(200), 3)
    st = kernels.check_prims(P, group, fast.origin, fast.grid, fast.free, fast.FINE_M, *fast.kargs)
    truth = ref.exact(P)
    assert truth[st == kernels.CLEAR].all()
    blocked_groups = np.unique(group[st == kernels.BLOCKED])
    assert len(blocked_groups) > 10
    assert (np.bincount(group, weights=~truth, minlength=200)[blocked_groups] > 0).all()
    assert np.mean(st == kernels.UNDECIDED) < 0.05


def test_free_field_equals_numpy():
    rng = np.random.default_rng(3)
    infl, _, _, lat = _checkers(random_map(rng, n_zones=7))
    got = kernels.free_field(np.ascontiguousarray(lat), 40.0, *infl.kernel_args())
    np.testing.assert_allclose(got, infl.free_field(lat, 40.0), atol=1e-9, rtol=0)
    q = rng.uniform(-50.0, 1050.0, (500, 2))
    near = kernels.free_field(q, 8.0, *infl.kernel_args())
    full = infl.free_distance(q)
    exact = full < 8.0  # exact where below the cap, else >= the cap
    np.testing.assert_allclose(near[exact], full[exact], atol=1e-9, rtol=0)
    assert (near[~exact] >= 8.0 - 1e-12).all()


@pytest.mark.parametrize("seed", range(4))
def test_grid_distance_equals_scipy_dijkstra(seed):
    rng = np.random.default_rng(seed)
    infl, fast, _, lat = _checkers(random_map(rng, n_zones=8))
    ok = np.nonzero(fast.free.ravel() >= 20.0)[0]
    goal = lat[rng.choice(ok)] + rng.uniform(-9.0, 9.0, 2)  # off the lattice, in free space
    want = grid_distance_reference(fast.free, fast.origin, fast.grid, goal)
    got = kernels.grid_distance(fast.free, fast.origin, fast.grid, goal)
    np.testing.assert_array_equal(np.isfinite(got), np.isfinite(want))
    fin = np.isfinite(want)
    assert fin.mean() > 0.5
    np.testing.assert_allclose(got[fin], want[fin], rtol=1e-12, atol=1e-9)


def test_dubins_lengths_equal_geometry():
    rng = np.random.default_rng(11)
    pts = rng.uniform(0.0, 400.0, (300, 2))
    chi = rng.uniform(-math.pi, math.pi, 300)
    goal = np.array([200.0, 210.0])  # many poses within 4 R: the CCC words matter
    for gh in (0.3, -2.9):
        np.testing.assert_allclose(kernels.dubins_lengths(pts, chi, goal, gh, 60.0),
                                   geo.dubins_lengths(pts, chi, goal, gh, 60.0), rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(kernels.point_lengths_lower_bound(pts, chi, goal, 60.0),
                               geo.point_lengths_lower_bound(pts, chi, goal, 60.0), rtol=1e-12, atol=1e-9)
    p0 = np.array([10.0, -20.0])
    ends_h = rng.uniform(-math.pi, math.pi, 300)
    np.testing.assert_allclose(kernels.dubins_lengths_between(p0, 0.7, pts, ends_h, 60.0),
                               geo.dubins_lengths(np.broadcast_to(p0, pts.shape), np.full(300, 0.7), pts, ends_h, 60.0),
                               rtol=1e-12, atol=1e-9)


def test_samples_lie_on_their_prims_and_cover_them():
    """The kernels' sample point after arc length u lies on the piece (1e-9 m) and is its end
    point at u = L: one chord formula for arcs and lines."""
    rng = np.random.default_rng(2)
    for _ in range(40):
        p, h, L = rng.uniform(0.0, 1000.0, 2), rng.uniform(-math.pi, math.pi), rng.uniform(1.0, 600.0)
        if rng.random() < 0.3:
            rho, sg = 0.0, line_segment(p, h, L)
        else:
            rho = rng.choice([-1.0, 1.0]) * rng.uniform(60.0, 3000.0)
            L = min(L, 1.9 * math.pi * abs(rho))
            sg = arc_segment(p, h, rho, L / rho, 13.0)
        inv = 0.0 if rho == 0.0 else 1.0 / rho
        q = np.array([kernels._sample(p[0], p[1], h, inv, u) for u in np.linspace(0.0, L, 17)])
        assert distance_to_path((sg,), q).max() < 1e-9
        np.testing.assert_allclose(q[-1], sg.end_ne_m, atol=1e-6)  # 1e-6 m: arc end from the sweep


def _same_plan(a, b):
    assert a.status == b.status, (a.reason, b.reason)
    assert a.expansions == b.expansions
    assert a.first_path_expansions == b.first_path_expansions
    if a.status != "ok":
        return
    assert a.cost == pytest.approx(b.cost, rel=1e-12)
    assert len(a.segments) == len(b.segments)
    for s, t in zip(a.segments, b.segments):
        np.testing.assert_allclose(s.end_ne_m, t.end_ne_m, atol=1e-9)
        assert s.kind == t.kind


@pytest.mark.parametrize("seed", [0, 2, 9, 11])
def test_compiled_search_takes_the_reference_steps(seed):
    """Same expansions, same first path, same plan as the Python search, with the alternative
    route (seeds 0, 9, 11 are where it matters) and a free arrival heading."""
    world, start, goal, gh = _case(seed)
    _same_plan(plan(world, start, goal, gh, PARAMS), plan_reference(world, start, goal, gh, PARAMS))
    world, start, goal, _ = _case(seed + 50, with_heading=False)
    _same_plan(plan(world, start, goal, None, PARAMS), plan_reference(world, start, goal, None, PARAMS))


@pytest.mark.parametrize("heuristic,obstacle_aware", [("euclidean", True), ("thesis", False), ("dubins", False)])
def test_compiled_search_takes_the_reference_steps_with_other_heuristics(heuristic, obstacle_aware):
    p = dataclasses.replace(PARAMS, heuristic=heuristic, obstacle_aware=obstacle_aware, max_expansions=3000)
    for seed in (4, 7):
        world, start, goal, gh = _case(seed)
        _same_plan(plan(world, start, goal, gh, p), plan_reference(world, start, goal, gh, p))


def test_work_limit_matches_the_reference():
    p = dataclasses.replace(PARAMS, max_expansions=12, polish_expansions=0, alternative_route=False)
    world, start, goal, gh = _case(9)
    a, b = plan(world, start, goal, gh, p), plan_reference(world, start, goal, gh, p)
    _same_plan(a, b)
    assert a.expansions <= 12 + p.batch


@pytest.mark.parametrize("seed", [0, 3, 8])
def test_compiled_standard_astar_takes_the_reference_steps(seed):
    """The 8-connected baseline: same expansions, same legs, same unflyable corners."""
    world, start, goal, _ = _case(seed)
    a, b = plan_standard(world, start, goal, PARAMS), plan_standard_reference(world, start, goal, PARAMS)
    assert a.status == b.status == "ok"
    assert a.expansions == b.expansions
    assert a.length_m == pytest.approx(b.length_m, rel=1e-12)
    np.testing.assert_allclose([s.end_ne_m for s in a.segments], [s.end_ne_m for s in b.segments], atol=1e-9)
    assert [u[0] for u in a.unflyable] == [u[0] for u in b.unflyable]
