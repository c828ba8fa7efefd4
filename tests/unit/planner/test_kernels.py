"""The compiled planner (planner/kernels.py) against its own uncompiled form (kernel.py_func: the
same source run by Python) on seeded random inputs, bit for bit; against the numpy statements of
planner/map.py and planner/geometry.py where one exists; and the plans' invariants.

Frame (north, east) [m], heading [rad]. The compare tests skip under NUMBA_DISABLE_JIT=1 (there is
no compiled form then); the invariant tests run either way."""

import dataclasses
import math

import numba
import numpy as np
import pytest

from skyscout.planner import geometry as geo
from skyscout.planner import kernels
from skyscout.planner.astar import _Checker, plan, start_lattice
from skyscout.planner.kernels import distance_to_path
from skyscout.planner.map import Inflated, random_map
from skyscout.planner.path import PlannerParams, Pose2D, arc_segment, line_segment, sample_path
from skyscout.planner.standard import plan_standard

# the suite runs on a loaded machine, and the uncompiled search is slow: a generous time limit
PARAMS = dataclasses.replace(PlannerParams(), time_limit_s=600.0)  # the uncompiled search on a loaded machine
JIT = not numba.config.DISABLE_JIT
compiled_only = pytest.mark.skipif(not JIT, reason="NUMBA_DISABLE_JIT: no compiled form to compare with")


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


def _checker(world, grid=20.0, margin=15.0):
    infl = Inflated.build(world, margin)
    origin, _, _, ni, nj, lat = start_lattice(np.array([3.0, 7.0]), infl.extent_ne_m, grid)
    free = infl.free_field(lat, 2.0 * grid).reshape(ni, nj)
    return infl, _Checker(infl, origin, grid, ni, nj, free), lat


def _analytic(infl, P):
    """The numpy analytic verdict of planner/map.py (Inflated.lines_clear, arcs_clear) per prim."""
    ok = np.ones(len(P), dtype=bool)
    line = P[:, 3] == 0.0
    A = P[line]
    ok[line] = infl.lines_clear(A[:, :2], A[:, :2] + A[:, 4:5] * np.stack([np.cos(A[:, 2]), np.sin(A[:, 2])], axis=1))
    A = P[~line]
    rho = A[:, 3]
    c = np.stack([A[:, 0] - rho * np.sin(A[:, 2]), A[:, 1] + rho * np.cos(A[:, 2])], axis=1)
    ok[~line] = infl.arcs_clear(c, np.abs(rho), A[:, 2] - np.sign(rho) * (math.pi / 2), A[:, 4] / rho)
    return ok


@pytest.mark.parametrize("seed", range(6))
def test_clearance_verdicts_equal_the_analytic_check(seed):
    """Stages 1-3 compiled give exactly the numpy analytic verdict on 400 seeded prims per map,
    and the compiled analytic check alone does too."""
    rng = np.random.default_rng(100 + seed)
    infl, fast, _ = _checker(random_map(rng, n_zones=6))
    P = _random_prims(rng, 400)
    truth = _analytic(infl, P)
    assert 0.2 < truth.mean() < 0.8  # both verdicts are common: the corpus exercises the check
    np.testing.assert_array_equal(fast.prims_clear(P), truth)
    np.testing.assert_array_equal(kernels.exact_prims(np.ascontiguousarray(P), infl.kernel_zones()), truth)


def test_check_prims_is_sound_per_stage_and_per_group():
    """CLEAR only where the analytic check clears, BLOCKED groups hold an analytically blocked
    prim, and UNDECIDED is rare (the fine stage decides most pieces near a boundary)."""
    rng = np.random.default_rng(5)
    infl, fast, _ = _checker(random_map(rng, n_zones=6))
    P = _random_prims(rng, 600)
    group = np.repeat(np.arange(200), 3)
    st = kernels.check_prims(P, group, fast.lattice, fast.zones)
    truth = _analytic(infl, P)
    assert truth[st == kernels.CLEAR].all()
    blocked_groups = np.unique(group[st == kernels.BLOCKED])
    assert len(blocked_groups) > 10
    assert (np.bincount(group, weights=~truth, minlength=200)[blocked_groups] > 0).all()
    assert np.mean(st == kernels.UNDECIDED) < 0.05


def test_free_field_equals_numpy():
    rng = np.random.default_rng(3)
    infl, _, lat = _checker(random_map(rng, n_zones=7))
    zones = infl.kernel_zones()
    got = kernels.free_field(np.ascontiguousarray(lat), 40.0, zones)
    np.testing.assert_allclose(got, infl.free_field(lat, 40.0), atol=1e-9, rtol=0)
    q = rng.uniform(-50.0, 1050.0, (500, 2))
    near = kernels.free_field(q, 8.0, zones)
    full = infl.free_distance(q)
    exact = full < 8.0  # exact where below the cap, else >= the cap
    np.testing.assert_allclose(near[exact], full[exact], atol=1e-9, rtol=0)
    assert (near[~exact] >= 8.0 - 1e-12).all()


@pytest.mark.parametrize("seed", range(3))
def test_the_compiled_clearance_is_the_numpy_one_and_first_inside_is_its_first_negative(seed):
    """GIVEN seeded maps of polygons and circles, points all over them and on their edges and
    vertices, and wandering tracks in 50-point blocks WHEN the compiled clearance and first_inside
    are asked THEN the clearance is Inflated.signed_clearance's within 1e-9 m with its sign beyond
    that (exact below a reach, at least the reach above it), and first_inside answers each
    block's first negative numpy clearance while evaluating only a few of the points far from the
    zones (the Lipschitz skip)."""
    rng = np.random.default_rng(40 + seed)
    world = random_map(rng, n_zones=7)
    infl = Inflated.build(world, 0.0)
    zones = infl.kernel_zones()
    edges = rng.integers(len(infl.edge_a), size=300)
    u = rng.random((300, 1))
    on_edges = infl.edge_a[edges] + u * (infl.edge_b[edges] - infl.edge_a[edges])
    q = np.concatenate([rng.uniform(-50.0, 1050.0, (2000, 2)), on_edges, infl.edge_a])
    want = infl.signed_clearance(q)
    got = np.array([kernels.clearance_point(a, b, math.inf, zones) for a, b in q.tolist()])
    np.testing.assert_allclose(got, want, atol=1e-9, rtol=0)
    assert ((got < 0.0) == (want < 0.0))[np.abs(want) > 1e-9].all()
    assert (got[want == 0.0] == 0.0).all()  # a vertex outside the other zones is on a boundary: not inside
    near = np.array([kernels.clearance_point(a, b, 30.0, zones) for a, b in q.tolist()])
    assert (near[want < 30.0] == got[want < 30.0]).all() and (near[want >= 30.0] >= 30.0).all()
    far = far_skipped = hits = 0
    for _ in range(8):
        ref = np.zeros(4)
        pos, heading = rng.uniform(0.0, 1000.0, 2), rng.uniform(-math.pi, math.pi)
        for _ in range(20):
            heading = heading + np.cumsum(rng.normal(0.0, 0.05, 50))
            pts = pos + np.cumsum(0.26 * np.column_stack([np.cos(heading), np.sin(heading)]), axis=0)
            pos, heading = pts[-1], heading[-1]
            clearance = infl.signed_clearance(pts)
            inside = clearance < 0.0
            before = ref.copy()
            hit = kernels.first_inside(pts[:, 0].copy(), pts[:, 1].copy(), ref, Inflated.LIPSCHITZ_SLACK_M, zones)
            assert hit == (int(np.argmax(inside)) if inside.any() else -1)
            if hit >= 0:  # the track flies on from outside the zones (the loops end a run at its entry)
                ref[:] = 0.0
            hits += hit >= 0
            if before[3] and clearance.min() > 20.0:  # a block 20 m or more from every zone, after a first check
                far += 1
                far_skipped += np.array_equal(ref, before)
    assert hits > 0 and far > 20  # tracks do enter zones, and fly far from them
    assert far_skipped > far // 2, (far_skipped, far)  # where most blocks are not evaluated at all
    outside = q[want > 1.0][0]  # a finite point outside, then points with a NaN coordinate: none is inside
    pn, pe = np.array([outside[0], np.nan, 500.0]), np.array([outside[1], 20.0, np.nan])
    assert kernels.first_inside(pn, pe, np.zeros(4), Inflated.LIPSCHITZ_SLACK_M, zones) == -1


@pytest.mark.parametrize("seed", range(4))
def test_grid_distance_is_the_shortest_lattice_distance(seed):
    """Bellman optimality on the 16-connected graph: no allowed move shortens any distance, every
    reached point other than the goal's ring is reached through one of its moves, and every
    distance is at least the straight line to the goal."""
    rng = np.random.default_rng(seed)
    _, fast, lat = _checker(random_map(rng, n_zones=8))
    free, grid = fast.free, fast.grid
    ok_pts = np.nonzero(free.ravel() >= 20.0)[0]
    goal = lat[rng.choice(ok_pts)] + rng.uniform(-9.0, 9.0, 2)  # off the lattice, in free space
    d = kernels.grid_distance(free, fast.origin, grid, goal)
    ni, nj = free.shape
    fin = np.isfinite(d)
    assert fin.mean() > 0.5
    assert not fin[free < 0].any()  # blocked points are never reached
    pos = fast.origin + grid * np.stack(np.meshgrid(np.arange(ni), np.arange(nj), indexing="ij"), axis=-1)
    assert (d[fin] >= np.hypot(*(pos[fin] - goal).T) - 1e-9).all()
    best_via = np.full((ni, nj), np.inf)
    for di, dj in kernels._MOVES:
        w = grid * math.hypot(di, dj)
        for i in range(ni):
            for j in range(nj):
                vi, vj = i + di, j + dj
                if not (0 <= vi < ni and 0 <= vj < nj) or free[vi, vj] < 0 or free[i, j] < 0:
                    continue
                if abs(di) + abs(dj) == 3:  # a knight move: the two cells its line passes between
                    si, sj, ai, aj = (i, j, di, dj) if di > 0 else (vi, vj, -di, -dj)
                    if free[si + ai // 2, sj + aj // 2] < 0 or free[si - (-ai // 2), sj - (-aj // 2)] < 0:
                        continue
                assert d[i, j] <= d[vi, vj] + w + 1e-9
                best_via[i, j] = min(best_via[i, j], d[vi, vj] + w)
    rel = (goal - fast.origin) / grid
    ring = np.zeros((ni, nj), dtype=bool)
    i0, j0 = int(math.floor(rel[0])), int(math.floor(rel[1]))
    ring[max(i0 - 1, 0):i0 + 3, max(j0 - 1, 0):j0 + 3] = True
    inner = fin & ~ring
    np.testing.assert_allclose(d[inner], best_via[inner], rtol=1e-12, atol=1e-9)


def _lazy_heap_grid_distance(free, origin, grid, goal):
    """The grid distance as it was first computed: Dijkstra with heapq and stale entries (the
    reference the compiled one, on its ring of buckets, must equal bit for bit)."""
    import heapq
    ni, nj = free.shape
    ok = free >= 0
    dist = np.full((ni, nj), np.inf)
    done = np.zeros((ni, nj), dtype=bool)
    heap = []
    rel = (goal - origin) / grid
    i0, j0 = int(math.floor(rel[0])), int(math.floor(rel[1]))
    for i in range(i0 - 1, i0 + 3):
        for j in range(j0 - 1, j0 + 3):
            if 0 <= i < ni and 0 <= j < nj and ok[i, j]:
                d = grid * float(np.hypot(rel[0] - i, rel[1] - j)) + 1e-9  # np.hypot: C's, as compiled
                if d < dist[i, j]:
                    dist[i, j] = d
                    heapq.heappush(heap, (d, i, j))
    w = [grid * float(np.hypot(di, dj)) for di, dj in kernels._MOVES]
    while heap:
        d, i, j = heapq.heappop(heap)
        if done[i, j]:
            continue
        done[i, j] = True
        d = dist[i, j]
        for m, (di, dj) in enumerate(kernels._MOVES):
            vi, vj = i + di, j + dj
            if not (0 <= vi < ni and 0 <= vj < nj) or done[vi, vj] or not ok[vi, vj]:
                continue
            if m % 8 >= 4:
                si, sj, ai, aj = (i, j, di, dj) if di > 0 else (vi, vj, -di, -dj)
                if not (ok[si + ai // 2, sj + aj // 2] and ok[si - (-ai // 2), sj - (-aj // 2)]):
                    continue
            nd = d + w[m]
            if nd < dist[vi, vj]:
                dist[vi, vj] = nd
                heapq.heappush(heap, (nd, vi, vj))
    return dist


@pytest.mark.parametrize("seed", range(3))
def test_grid_distance_equals_the_lazy_heap_dijkstra_bit_for_bit(seed):
    """The ring of buckets settles the points of a bucket in another order; every distance is still
    the least of its settled neighbours' plus the move, so the field is the same to the last bit
    (plans unchanged)."""
    rng = np.random.default_rng(40 + seed)
    _, fast, lat = _checker(random_map(rng, n_zones=8))
    ok_pts = np.nonzero(fast.free.ravel() >= 20.0)[0]
    for goal in (lat[rng.choice(ok_pts)] + rng.uniform(-9.0, 9.0, 2), lat[rng.choice(ok_pts)]):
        got = kernels.grid_distance(fast.free, fast.origin, fast.grid, goal)
        np.testing.assert_array_equal(got, _lazy_heap_grid_distance(fast.free, fast.origin, fast.grid, goal))


@pytest.mark.parametrize("seed", range(3))
def test_grid_distance_at_one_point_equals_the_whole_field(seed):
    """GIVEN seeded maps, goals and 40 lattice points each (reached and cut off) WHEN only one point's
    distance is asked (A* towards it, stopped there) THEN it equals the whole field's entry there."""
    rng = np.random.default_rng(70 + seed)
    _, fast, lat = _checker(random_map(rng, n_zones=8))
    ni, nj = fast.free.shape
    goal = lat[rng.choice(np.nonzero(fast.free.ravel() >= 20.0)[0])] + rng.uniform(-9.0, 9.0, 2)
    field = kernels.grid_distance(fast.free, fast.origin, fast.grid, goal, -1)
    seen = set()
    for t in rng.choice(ni * nj, 40, replace=False):
        one = kernels.grid_distance(fast.free, fast.origin, fast.grid, goal, int(t))
        want = field.ravel()[t]
        got = one.ravel()[t]
        assert got == want or abs(got - want) <= 1e-9 * want, (t, got, want)
        seen.add(bool(np.isfinite(want)))
    assert seen == {True, False}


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


# ---- compiled == uncompiled, bit for bit ------------------------------------------------------
@compiled_only
@pytest.mark.parametrize("seed", range(3))
def test_clearance_kernels_equal_their_uncompiled_form(seed):
    rng = np.random.default_rng(200 + seed)
    infl, fast, lat = _checker(random_map(rng, n_zones=6))
    P = _random_prims(rng, 150)
    group = np.repeat(np.arange(50), 3)
    zones = fast.zones
    np.testing.assert_array_equal(kernels.check_prims(P, group, fast.lattice, zones),
                                  kernels.check_prims.py_func(P, group, fast.lattice, zones))
    np.testing.assert_array_equal(kernels.exact_prims(P, zones), kernels.exact_prims.py_func(P, zones))
    q = np.ascontiguousarray(lat[::7])
    np.testing.assert_array_equal(kernels.free_field(q, 40.0, zones), kernels.free_field.py_func(q, 40.0, zones))
    goal = lat[rng.integers(len(lat))] + rng.uniform(-9.0, 9.0, 2)
    np.testing.assert_array_equal(kernels.grid_distance(fast.free, fast.origin, fast.grid, goal),
                                  kernels.grid_distance.py_func(fast.free, fast.origin, fast.grid, goal))


@compiled_only
def test_dubins_kernels_equal_their_uncompiled_form():
    """math.hypot may round differently compiled (libm) and in CPython: 1 ulp-level tolerance."""
    rng = np.random.default_rng(12)
    pts, chi = rng.uniform(0.0, 400.0, (200, 2)), rng.uniform(-math.pi, math.pi, 200)
    goal = np.array([200.0, 210.0])
    for f, args in ((kernels.dubins_lengths, (pts, chi, goal, 0.3, 60.0)),
                    (kernels.point_lengths_lower_bound, (pts, chi, goal, 60.0)),
                    (kernels.dubins_lengths_between, (goal, 0.7, pts, chi, 60.0))):
        np.testing.assert_allclose(f(*args), f.py_func(*args), rtol=4e-16, atol=1e-12)


def test_shortest_words_are_geometrys_shortest_dubins_words():
    """kernels.shortest_words (the replan repair's words) picks the word geometry.dubins_words sorts
    first, pieces within 1e-9 m, on 300 seeded random pose pairs, near and far (the turn-turn-turn
    words are shortest only within 4 R); a Dubins word always exists, and it says so."""
    rng = np.random.default_rng(31)
    p0, p1 = rng.uniform(0.0, 400.0, (300, 2)), rng.uniform(0.0, 400.0, (300, 2))
    p1[:100] = p0[:100] + rng.uniform(-90.0, 90.0, (100, 2))
    h0, h1 = rng.uniform(-math.pi, math.pi, 300), rng.uniform(-math.pi, math.pi, 300)
    sign, lens, ok = kernels.shortest_words(p0, h0, p1, h1, 60.0)
    for k in range(300):
        words = geo.dubins_words(p0[k], h0[k], p1[k], h1[k], 60.0)
        assert ok[k] and words
        best = words[0][1]
        assert tuple(sign[k]) == tuple(s for s, _ in best), k
        np.testing.assert_allclose(lens[k], [L for _, L in best], atol=1e-9)


def _same_plan(a, b):
    """Two plans step for step the same: status, expansions, every segment bit for bit."""
    assert (a.status, a.reason) == (b.status, b.reason)
    assert (a.expansions, a.first_path_expansions) == (b.expansions, b.first_path_expansions)
    assert a.length_m == b.length_m and a.cost == b.cost
    assert len(a.segments) == len(b.segments)
    for s, t in zip(a.segments, b.segments):
        assert s.kind == t.kind
        np.testing.assert_array_equal(s.end_ne_m, t.end_ne_m)
        assert s.end_heading_rad == t.end_heading_rad
    if a.expanded_ne_m is not None:
        np.testing.assert_array_equal(a.expanded_ne_m, b.expanded_ne_m)


def _uncompiled(monkeypatch, *names):
    for n in names:
        monkeypatch.setattr(kernels, n, getattr(kernels, n).py_func)


@compiled_only
@pytest.mark.parametrize("seed", [0, 9, 11])
def test_compiled_search_takes_the_uncompiled_steps(seed, monkeypatch):
    """The same expansions, first path and plan with search and cheaper_clear_word uncompiled:
    with the alternative route (seeds 0, 9, 11 are where it matters), the start fan, and a free
    arrival heading."""
    cases = [_case(seed), _case(seed + 50, with_heading=False)]
    want = [plan(w, s, g, gh, PARAMS) for w, s, g, gh in cases]
    assert all(r.status == "ok" for r in want)
    _uncompiled(monkeypatch, "search", "cheaper_clear_word")
    for (w, s, g, gh), r in zip(cases, want):
        _same_plan(plan(w, s, g, gh, PARAMS), r)


@compiled_only
@pytest.mark.parametrize("seed", [1, 7, 13])
def test_compiled_shortcut_pass_takes_the_uncompiled_steps(seed, monkeypatch):
    """The shortcut pass (shortcut_plan, _shortcut_attempt) uncompiled replaces the same chains by
    the same words: with a goal heading, with a free arrival heading (the last chain ends on the
    point lower bound), and with roll changes priced and free."""
    cases = [(_case(seed), PARAMS), (_case(seed + 50, with_heading=False), PARAMS),
             (_case(seed + 20), dataclasses.replace(PARAMS, k_phi_m_per_rad=0.0))]
    want = [plan(w, s, g, gh, p) for (w, s, g, gh), p in cases]
    assert all(r.status == "ok" for r in want)
    _uncompiled(monkeypatch, "shortcut_plan", "_shortcut_attempt")
    for ((w, s, g, gh), p), r in zip(cases, want):
        _same_plan(plan(w, s, g, gh, p), r)


@compiled_only
@pytest.mark.parametrize("heuristic,obstacle_aware", [("euclidean", True), ("thesis", False), ("dubins", False)])
def test_compiled_search_takes_the_uncompiled_steps_with_other_heuristics(heuristic, obstacle_aware, monkeypatch):
    p = dataclasses.replace(PARAMS, heuristic=heuristic, obstacle_aware=obstacle_aware, max_expansions=1500)
    world, start, goal, gh = _case(4)
    want = plan(world, start, goal, gh, p)
    _uncompiled(monkeypatch, "search", "cheaper_clear_word")
    _same_plan(plan(world, start, goal, gh, p), want)


@compiled_only
def test_work_limit_matches_the_uncompiled_search(monkeypatch):
    p = dataclasses.replace(PARAMS, max_expansions=12, polish_expansions=0, alternative_route=False)
    world, start, goal, gh = _case(9)
    a = plan(world, start, goal, gh, p)
    assert a.expansions <= 12 + p.batch
    _uncompiled(monkeypatch, "search")
    _same_plan(plan(world, start, goal, gh, p), a)


@compiled_only
@pytest.mark.parametrize("seed", [0, 3])
def test_compiled_standard_astar_takes_the_uncompiled_steps(seed, monkeypatch):
    """The 8-connected baseline: same expansions, same legs, same unflyable corners."""
    world, start, goal, _ = _case(seed)
    a = plan_standard(world, start, goal, PARAMS)
    _uncompiled(monkeypatch, "grid_astar")
    b = plan_standard(world, start, goal, PARAMS)
    assert a.status == b.status == "ok"
    _same_plan(a, b)
    assert [u[0] for u in a.unflyable] == [u[0] for u in b.unflyable]


# ---- invariants of the public calls on seeded random maps -------------------------------------
def _assert_valid_plan(r, world, start, goal, gh, p):
    """Starts at the start pose, ends at the goal (pose), G1 throughout, radius >= R_m, never
    inside the margin of a zone, and no shorter than the exact Dubins length in free space."""
    assert r.status == "ok", r.reason
    segs = r.segments
    np.testing.assert_allclose(segs[0].start_ne_m, start.pos_ne_m, atol=1e-9)
    assert abs(geo.wrap_angle(segs[0].start_heading_rad - start.heading_rad)) < 1e-9
    assert np.hypot(*(segs[-1].end_ne_m - goal)) <= p.goal_tolerance_m
    if gh is not None:
        assert abs(geo.wrap_angle(segs[-1].end_heading_rad - gh)) < 1e-6  # 1e-6 rad: arc end from its sweep
    for a, b in zip(segs[:-1], segs[1:]):
        np.testing.assert_allclose(b.start_ne_m, a.end_ne_m, atol=1e-6)  # 1e-6 m: as above
        assert abs(geo.wrap_angle(b.start_heading_rad - a.end_heading_rad)) < 1e-6
    assert all(s.kind == "line" or abs(s.radius_m) >= p.min_turn_radius_m * (1 - 1e-9) for s in segs)  # signed: + right
    pts, _ = sample_path(segs, 0.5)
    assert world.clearance_m(pts).min() >= p.margin_m - 1e-6
    lb = (geo.dubins_lengths(start.pos_ne_m, start.heading_rad, goal, gh, p.min_turn_radius_m) if gh is not None
          else geo.point_lengths_lower_bound(start.pos_ne_m[None], np.array([start.heading_rad]), goal,
                                             p.min_turn_radius_m))
    assert r.length_m >= float(np.ravel(lb)[0]) - 1e-6
    assert r.length_m >= np.hypot(*(goal - start.pos_ne_m)) - 1e-9
    assert r.cost >= r.length_m - 1e-9  # the roll term is never negative


@pytest.mark.parametrize("seed", [1, 5, 13])
def test_plans_on_random_maps_hold_the_invariants(seed):
    world, start, goal, gh = _case(seed)
    _assert_valid_plan(plan(world, start, goal, gh, PARAMS), world, start, goal, gh, PARAMS)
    world, start, goal, _ = _case(seed + 50, with_heading=False)
    _assert_valid_plan(plan(world, start, goal, None, PARAMS), world, start, goal, None, PARAMS)


@pytest.mark.parametrize("seed", [0, 3])
def test_standard_plans_start_at_start_end_at_goal_and_stay_clear(seed):
    world, start, goal, _ = _case(seed)
    r = plan_standard(world, start, goal, PARAMS)
    assert r.status == "ok"
    np.testing.assert_allclose(r.segments[0].start_ne_m, start.pos_ne_m, atol=1e-9)
    np.testing.assert_allclose(r.segments[-1].end_ne_m, goal, atol=1e-9)
    pts, _ = sample_path(r.segments, 0.5)
    assert world.clearance_m(pts).min() >= PARAMS.margin_m - 1e-6
    assert r.length_m >= np.hypot(*(goal - start.pos_ne_m)) - 1e-9
    assert r.expansions == len(r.expanded_ne_m) > 0


@pytest.mark.parametrize("seed", range(3))
def test_corridor_mask_is_the_points_near_the_samples_away_from_the_kept_points(seed):
    """GIVEN seeded sample cells (some beyond the lattice's edge) and two kept points WHEN the
    corridor is marked THEN a point is in it exactly when some sample cell is within width_m of it
    and no kept point within width_m + 2 grid (the brute-force definition), compiled or not."""
    rng = np.random.default_rng(90 + seed)
    ni, nj, grid, width = 23, 31, 20.0, rng.choice([40.0, 50.0, 65.0])
    cells = rng.integers(-6, 36, (40, 2))
    keep = rng.uniform(0.0, 22.0, (2, 2))
    got = kernels.corridor_mask(cells, ni, nj, grid, width, keep)
    gi, gj = np.meshgrid(np.arange(ni), np.arange(nj), indexing="ij")
    near = np.zeros((ni, nj), dtype=bool)
    for c in cells:
        near |= np.hypot(gi - c[0], gj - c[1]) * grid <= width + 1e-9
    for q in keep:
        near &= np.hypot(gi - q[0], gj - q[1]) * grid > width + 2.0 * grid
    assert near.any() and not near.all()
    np.testing.assert_array_equal(got, near)
    np.testing.assert_array_equal(got, kernels.corridor_mask.py_func(cells, ni, nj, grid, width, keep))
