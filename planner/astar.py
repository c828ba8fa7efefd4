"""Modified A* (thesis section 3.2): tangent-arc successors on a lattice, exact headings, G1 paths.

Frame: local horizontal (north, east) [m], heading clockwise from north [rad]; radius and roll
+ = right turn. The lattice is anchored at the start position with spacing grid_m, so the start
is a lattice point and the successor offsets of a heading bin apply everywhere.

Departures from the thesis, each for a stated reason:
- successor arcs come from the notes' closed forms (not eqs 3.1-3.8, which carry misprints), and
  each node keeps its exact continuous arrival heading and roll: consecutive segments are then
  tangent and no post-processing is needed; the closed set is keyed by (cell, heading bin);
- the default heuristic is the Dubins length to the goal pose (admissible), not eq. 3.13, taken
  as the max with an 8-connected grid distance around the inflated zones (obstacle_aware) and
  weighted by heuristic_weight: both trade strict optimality for far fewer expansions;
- every expanded node tries an analytic Dubins connection to the goal (exact goal pose) unless
  the grid distance shows it must cross a zone; the first clear one is not returned at once:
  polish_expansions more nodes are expanded, pruned against it, looking for a cheaper one;
- a shortcut pass replaces chains of segments with cheaper clear Dubins pieces;
- from the start only, a fan of minimum-radius-turn-then-straight successors to the lattice
  points within start_fan_m: tangent arcs to lattice points cannot turn tightly, and the start
  heading is arbitrary (measured: the worst BIT* length ratio on 60 maps 1.11 -> 1.05 alone);
- the weighted search commits to one side of a zone early (measured: up to 12 % longer than
  BIT* on the benchmark maps), so a second search is steered round the first route's corridor
  and the cheaper plan is kept (alternative_route);
- a plan still long after those, with a fixed goal heading and an obstacle near the goal, is
  searched from the goal side too: the goal pose flown backwards, the path reversed (the start has
  its fan, the goal only all-or-nothing analytic words; GOAL_SIDE_REACH_R); and one still long after
  that once more with finer heading bins (the closed set keeps one heading a bin; FINE_BINS_FACTOR).
Clearance: every piece is decided by the lattice free-distance field (1-Lipschitz bounds), then
fine samples with exact distances, then the analytic arc/segment distance; never by samples
alone, so a returned path keeps >= margin_m from every un-inflated zone everywhere.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time

import numpy as np

from skyscout.planner import geometry as geo
from skyscout.planner import kernels, tables
from skyscout.planner.map import Inflated, NoFlyMap
from skyscout.planner.path import (
    MAX_HEADING_BINS,
    PlannerParams,
    PlanResult,
    Pose2D,
    Segment,
    Waypoint,
    arc_segment,
    line_segment,
    path_cost,
    sample_path,
    within_budget,
)

G_MPS2 = 9.80665


@functools.lru_cache(maxsize=32)
def successor_offsets(grid_m: float, search_radius_m: float, min_turn_radius_m: float, heading_bins: int,
                      max_sweep_rad: float):
    """Integer lattice offsets per heading bin that some heading of the bin can reach (thesis
    Fig. 3.7): |offset| <= n = floor(R_l / D_g) cells per axis, a tangent arc of radius >= R_m
    (or a straight line) with swept heading <= max_sweep. The exact heading filters them again."""
    n = int(math.floor(search_radius_m / grid_m + 1e-9))
    rng = np.arange(-n, n + 1)
    di, dj = np.meshgrid(rng, rng, indexing="ij")
    off = np.stack([di.ravel(), dj.ravel()], axis=1)
    off = off[np.any(off != 0, axis=1)]
    pts = off * grid_m
    width = geo.TWO_PI / heading_bins
    # 33 headings across each bin, all bins and offsets in one pass: (bins, 33, offsets)
    chi = (np.arange(heading_bins)[:, None] + np.linspace(0.0, 1.0, 33)[None, :]) * width
    rho, _, sweep, length, straight = geo.tangent_arcs(np.zeros(2), chi.reshape(-1, 1), pts[None, :, :])
    ok = _feasible(rho, sweep, length, straight, min_turn_radius_m,
                   max_sweep_rad).reshape(heading_bins, 33, -1).any(axis=1)
    table = [off[ok[b]].astype(np.int64) for b in range(heading_bins)]
    return tuple(table)


@functools.lru_cache(maxsize=32)
def _offset_arrays(*key):
    """successor_offsets(*key) as the kernels take them: (O, 2) offsets, first row and count
    per bin."""
    table = successor_offsets(*key)
    count = np.array([len(t) for t in table], dtype=np.int64)
    start = np.concatenate(([0], np.cumsum(count)[:-1])).astype(np.int64)
    return np.ascontiguousarray(np.concatenate(table).astype(np.int64)), start, count


def _feasible(rho, sweep, length, straight, r_min, max_sweep):
    # 1e-9 relative: a lattice arc of exactly R_m must not be lost to rounding
    arc_ok = (~straight) & (np.abs(rho) >= r_min * (1.0 - 1e-9)) & (np.abs(sweep) <= max_sweep + 1e-12)
    return (straight & (length > 0)) | arc_ok


class _Checker:
    """Clearance of path pieces ("prims"), decided as cheaply as possible, never approximately.

    A prim is a row (n0, e0, h0, rho, L): start [m], heading [rad], signed radius [m] (0 for a
    line), length [m]. free is the 1-Lipschitz free distance (clearance - margin, extent
    distance) at the lattice points, so for a point q near lattice point p,
    free(p) - |q - p| <= free(q) <= free(p) + |q - p|. Stage 1 samples every grid/2 and uses the
    lattice values; stage 2 samples every FINE_M and computes the free distance there; only
    pieces still undecided (within FINE_M / 2 of an inflated boundary) get the analytic check.
    All three stages are compiled (planner.kernels.check_prims, exact_prims)."""

    FINE_M = 2.0  # stage-2 spacing [m]: fine enough that the analytic check is rare

    def __init__(self, infl: Inflated, origin, grid_m, ni, nj, free, zones=None):
        self.infl, self.grid, self.ni, self.nj = infl, float(grid_m), ni, nj
        self.origin = np.ascontiguousarray(origin, dtype=float)
        self.free = np.ascontiguousarray(free, dtype=float)
        self.lattice = kernels.Lattice(self.origin, self.grid, self.free, self.FINE_M)
        self.zones = infl.kernel_zones() if zones is None else zones

    def status(self, P: np.ndarray, group: np.ndarray) -> np.ndarray:
        """Clear (M,) for prims (M, 5); group (M,) as kernels.check_prims: prims of one word
        share an id (contiguous), and once one of them is blocked all of them are."""
        P = np.ascontiguousarray(P, dtype=float).reshape(-1, 5)
        st = kernels.check_prims(P, np.ascontiguousarray(group, dtype=np.int64), self.lattice, self.zones)
        clear = st == kernels.CLEAR
        u = np.nonzero(st == kernels.UNDECIDED)[0]
        if len(u):
            clear[u] = kernels.exact_prims(np.ascontiguousarray(P[u]), self.zones)
        return clear

    def prims_clear(self, P: np.ndarray) -> np.ndarray:
        """Clear (M,) for prims (M, 5)."""
        P = np.ascontiguousarray(P, dtype=float).reshape(-1, 5)
        return self.status(P, np.arange(len(P)))

    def words_clear(self, words) -> int:
        """Index of the first word (list of prim tuples) that is clear, or -1."""
        prims = [p for w in words for p in w]
        if not prims:
            return -1
        P = np.array(prims, dtype=float)
        wid = np.repeat(np.arange(len(words)), [len(w) for w in words])
        clear = self.status(P, wid)
        wbad = np.bincount(wid, weights=~clear, minlength=len(words)) > 0
        for k in range(len(words)):
            if words[k] and not wbad[k]:
                return k
        return -1


def _word_pieces(p, h, goal, goal_heading, radius_m):
    """Analytic connections from pose (p, h) to the goal as Dubins pieces, shortest first."""
    return _shortest_words(p, h, goal, goal_heading, radius_m)


def _shortest_words(p, h, goal, goal_heading, radius_m):
    if goal_heading is None:
        return [((s, turn), (0, tang)) for s, turn, tang in geo.turn_then_straight(p, h, goal, radius_m)]
    return [w for _, w in geo.dubins_words(p, h, goal, goal_heading, radius_m)]


def _pieces_to_segments(p0, h0, pieces, radius_m, airspeed_mps, end_ne_m=None, end_heading=None):
    """Turn a Dubins word [(sign, length_m), ...] into segments starting at pose (p0, h0)."""
    segs, p, h = [], np.asarray(p0, dtype=float), float(h0)
    nz = [(s, L) for s, L in pieces if L > 1e-9]
    for k, (s, L) in enumerate(nz):
        last = k == len(nz) - 1
        end = end_ne_m if last else None
        if s == 0:
            sg = line_segment(p, h, L, end_ne_m=end)
        else:
            rho = s * radius_m
            sg = arc_segment(p, h, rho, L / rho, airspeed_mps, end_ne_m=end)
        if last and end_heading is not None:
            sg = Segment(sg.kind, sg.start_ne_m, sg.end_ne_m, sg.start_heading_rad,
                         geo.wrap_angle(end_heading) if sg.kind == "arc" else sg.end_heading_rad,
                         sg.center_ne_m, sg.radius_m, sg.length_m, sg.roll_rad)
        segs.append(sg)
        p, h = sg.end_ne_m, sg.end_heading_rad
    return segs


def _heuristic(kind, pts, chi, roll, goal, goal_heading, params) -> np.ndarray:
    """Estimated remaining cost [m] from poses (K,) to the goal."""
    if kind == "euclidean":
        return np.hypot(goal[0] - pts[:, 0], goal[1] - pts[:, 1])
    if kind == "dubins":
        pts = np.ascontiguousarray(pts, dtype=float).reshape(-1, 2)
        chi = np.array(np.broadcast_to(np.asarray(chi, dtype=float), (len(pts),)))  # writable: one compiled signature
        goal = np.ascontiguousarray(goal, dtype=float)
        if goal_heading is None:
            return kernels.point_lengths_lower_bound(pts, chi, goal, params.min_turn_radius_m)
        return kernels.dubins_lengths(pts, chi, goal, float(goal_heading), params.min_turn_radius_m)
    # thesis eq. 3.13: one tangent arc to the goal plus the roll change onto it (not a bound)
    rho, _, sweep, length, straight = geo.tangent_arcs(pts, chi, goal[None, :])
    chord = np.hypot(goal[0] - pts[:, 0], goal[1] - pts[:, 1])
    length = np.where(straight & (length < 0), 0.5 * math.pi * chord, length)  # goal straight behind
    phi = np.where(straight, 0.0, np.arctan(params.airspeed_mps**2 / (G_MPS2 * np.where(straight, 1.0, rho))))
    return length + params.k_phi_m_per_rad * np.abs(phi - roll)


# The grid distance that steers the search passes lattice points with free >= 0, so a gap between
# two zones that a path can fly through but that holds no free lattice point (1-2 cells wide once
# inflated) is shut in it, and the search is steered round the other way (measured: plans up to
# 14 % longer than BIT*). When a plan is more than GAP_TRIGGER times the start's lower bound on its
# length (_length_bound), a third search is steered by the grid distance over the points within
# GAP_PASS_CELLS cells of free space. Passing those points in the first search instead also opens
# gaps the zones' outlines shut (the search then explores the dead end), and a third search on every
# plan cost +27 % plan time at the median. Both chosen on the tuning half of benchmarks/planner.py
# --hard: 0.3-0.6 cells gave the same lengths, 0.71 (every cell a flyable path crosses) spent the
# budget in shut gaps; the trigger fires on ~1 plan in 6 there.
GAP_PASS_CELLS = 0.5
GAP_TRIGGER = 1.08
GAP_MAX_EXPANSIONS = 150  # the budget of each search a doubtful plan gets (tuning half: every shorter plan within 60)
FIRST_SHARE = 0.5  # of a work budget, the first search's to find a path in; then the narrow-gap rescue's (_rescue)


def grid_distance_to_goal(free: np.ndarray, origin, grid_m: float, goal, at: tuple[int, int] | None = None):
    """16-connected shortest distance [m] from every lattice point to the goal through lattice
    points that are free (free >= 0), inf where cut off. free (ni, nj) as the lattice field.

    Moves: the 8 neighbours and the 8 knight moves (a knight move also needs the two cells its
    line passes between to be free). A straight line is then followed to within 3 %
    (8-connected: 8.2 %): a closer guide, and a tighter ranking of the two sides of a zone.
    Dijkstra from the goal, compiled (planner.kernels.grid_distance). at (i, j): only that lattice
    point's distance is returned (a float; the search towards it stops there)."""
    free = np.ascontiguousarray(free, dtype=float)
    target = -1 if at is None else int(at[0]) * free.shape[1] + int(at[1])
    d = kernels.grid_distance(free, np.ascontiguousarray(origin, dtype=float), float(grid_m),
                              np.ascontiguousarray(goal, dtype=float), target)
    return d if at is None else float(d[at[0], at[1]])


def _no_path(reason, t0, expansions=0, expanded=None, planner="modified") -> PlanResult:
    return PlanResult("no_path", reason, planner, time.perf_counter() - t0, expansions, 0.0, 0.0, (), (), expanded)


def endpoint_problems(world: NoFlyMap, start_ne_m, goal_ne_m, margin_m: float,
                      infl: Inflated | None = None, zones=None) -> list[str]:
    """Why a start or goal position [m] cannot be planned from/to (outside the map, in a zone).
    infl: world inflated by margin_m (built when None); zones: its kernel_zones()."""
    infl = Inflated.build(world, margin_m) if infl is None else infl
    q2 = np.array([np.asarray(start_ne_m, dtype=float).reshape(2), np.asarray(goal_ne_m, dtype=float).reshape(2)])
    if np.isfinite(q2).all():
        # both clearly free (> 1e-6 m: the compiled and the numpy distances agree to rounding): no
        # problem to name, and the exact numpy path below is skipped (it costs ~0.2 ms)
        z = infl.kernel_zones() if zones is None else zones
        if np.all(kernels.free_field(q2, 1.0, z) > 1e-6):
            return []
    out = []
    for name, p in (("start", start_ne_m), ("goal", goal_ne_m)):
        q = np.asarray(p, dtype=float).reshape(1, 2)
        if not np.isfinite(q).all():
            out.append(f"{name} position is not finite")
            continue
        if infl.extent_distance(q)[0] < 0:
            out.append(f"{name} is outside the map extent")
            continue
        c = infl.signed_clearance(q)[0]
        if c < 0:
            out.append(f"{name} is inside a no-fly zone")
        elif c < margin_m:
            out.append(f"{name} is within margin_m = {margin_m:g} m of a no-fly zone (clearance {c:.1f} m)")
    return out


def start_lattice(p_start, extent_ne_m, grid_m: float):
    """The grid of spacing grid_m [m] through the start that covers the extent: its origin
    (the (0, 0) cell), the start's offset (it is cell (-i_lo, -j_lo)), shape ni x nj, and the
    (ni * nj, 2) cell positions [m] in C order."""
    origin, i_lo, j_lo, ni, nj = lattice_frame(p_start, extent_ne_m, grid_m)
    return origin, i_lo, j_lo, ni, nj, lattice_points(origin, grid_m, ni, nj)


def lattice_frame(p_start, extent_ne_m, grid_m: float):
    """start_lattice without its cell positions: origin (2,) [m], i_lo, j_lo, ni, nj."""
    ext = extent_ne_m
    i_lo = int(math.ceil((ext[0, 0] - p_start[0]) / grid_m - 1e-9))  # 1e-9: cells on the edge count
    i_hi = int(math.floor((ext[1, 0] - p_start[0]) / grid_m + 1e-9))
    j_lo = int(math.ceil((ext[0, 1] - p_start[1]) / grid_m - 1e-9))
    j_hi = int(math.floor((ext[1, 1] - p_start[1]) / grid_m + 1e-9))
    ni, nj = i_hi - i_lo + 1, j_hi - j_lo + 1
    return p_start + grid_m * np.array([i_lo, j_lo], dtype=float), i_lo, j_lo, ni, nj


def lattice_points(origin, grid_m: float, ni: int, nj: int) -> np.ndarray:
    """The (ni * nj, 2) positions [m] of the lattice cells from origin (2,) [m], in C order."""
    gi, gj = np.meshgrid(np.arange(ni), np.arange(nj), indexing="ij")
    return origin + grid_m * np.stack([gi.ravel(), gj.ravel()], axis=1)


def plan(world: NoFlyMap, start: Pose2D, goal_ne_m, goal_heading_rad: float | None,
         params: PlannerParams) -> PlanResult:
    """Plan a G1 line/arc path from the start pose to the goal (pose if goal_heading_rad given).

    world: no-fly map (zones inflated here by params.margin_m); start: pose [m, rad];
    goal_ne_m (2,) [m]; goal_heading_rad [rad] or None for a free arrival heading.
    Returns status "ok" with segments and waypoints, or "no_path" with a reason (bad input,
    time limit, search exhausted). Deterministic: ties are broken by insertion order.

    With params.alternative_route, a second search is guided round the other side of the first
    route (its corridor is closed in the grid distance that steers the search; the search itself
    may still use it) when that grid distance says the other side could be cheaper, with at most
    1.5 x the expansions the first search took to its first path; the cheaper plan is returned
    (the weighted search commits to one side early). When the plan is still more than GAP_TRIGGER
    times the start's lower bound on its length, or shorter than the grid distance at the start
    (_grid_overestimates), a third search, of at most GAP_MAX_EXPANSIONS, is
    steered through gaps too narrow for a free lattice point (GAP_PASS_CELLS); when it is (still) more
    than GOAL_SIDE_TRIGGER times that bound, with a fixed goal heading and an obstacle near the goal,
    one from the goal pose flown backwards (GOAL_SIDE_REACH_R); when it is still more than GAP_TRIGGER
    times the bound, one with finer heading bins (FINE_BINS_FACTOR); every search after the first counts
    only a plan cheaper than the best so far. expansions and plan_time_s count every search,
    first_path_expansions is that of the search whose plan is returned.

    With params.max_expansions (a work budget) the plan does not depend on the machine's load, and
    params.time_limit_s is a hard cap over the whole call, set-up included (planner.path.within_budget);
    the document's budget says which limit bound the search."""
    kernels.warm_up()  # once per process, before the clock starts (see planner.kernels)
    t0 = time.perf_counter()
    res = _plan(world, start, goal_ne_m, goal_heading_rad, params, t0)
    return within_budget(res, params, time.perf_counter() - t0)


def _plan(world: NoFlyMap, start: Pose2D, goal_ne_m, goal_heading_rad: float | None, params: PlannerParams,
          t0: float) -> PlanResult:
    """plan's searches, its clock started at t0 [s] (time.perf_counter)."""
    su = _setup(world, start, goal_ne_m, goal_heading_rad, params, t0)
    if isinstance(su, PlanResult):
        return su
    first = _plan_once(start, params, t0, su, first_path_budget=_first_path_budget(params))
    if first.status != "ok" and first.reason.startswith("work limit") and _gap_search_possible(params):
        return _rescue(start, params, t0, su, first)
    if first.status != "ok" or not params.alternative_route or first.expansions <= 1:
        return first
    # no polish: it refines within one side, and the second search only has to show the other
    # side's route (measured: the same lengths on the benchmark, less time)
    p2 = dataclasses.replace(params, polish_expansions=0)
    if params.max_expansions is not None:  # the work limit holds for both searches together
        if first.expansions >= params.max_expansions:
            return first
        p2 = dataclasses.replace(p2, max_expansions=params.max_expansions - first.expansions)
    second = _plan_once(start, p2, t0, su, avoid=first, cost_bound_m=_bound(first))
    best = second if second.status == "ok" and second.cost < first.cost - 1e-9 else first
    runs = [first, second]
    p3 = _budget_left(params, p2, runs)
    if p3 is not None:
        # one bound for both triggers (its early return, decided at the lower one, holds for both)
        bound_m = _length_bound(su, start, params, decides_m=best.length_m,
                                trigger=min(GAP_TRIGGER, GOAL_SIDE_TRIGGER))
        two = best  # the goal side's doubt is judged on this when only _grid_overestimates ran the third
        gap_doubt = best.length_m > GAP_TRIGGER * bound_m
        if gap_doubt or _grid_overestimates(su, params, best.length_m):
            third = _plan_once(start, p3, t0, su, avoid=first, through_gaps=True, cost_bound_m=_bound(best))
            runs.append(third)
            best = third if third.status == "ok" and third.cost < best.cost - 1e-9 else best
        if (best if gap_doubt else two).length_m > GOAL_SIDE_TRIGGER * bound_m:
            best = _goal_side_search(world, start, params, t0, su, best, runs)
        if best.length_m > GAP_TRIGGER * bound_m:
            best = _fine_heading_search(start, params, t0, su, first, best, runs)
    return dataclasses.replace(best, plan_time_s=time.perf_counter() - t0,
                               expansions=sum(r.expansions for r in runs), expanded_ne_m=_expanded(runs))


# The cost bound of a search after the first: a plan it finds counts only below BOUND_SLACK times the
# best plan's cost. The slack because the bound meets the search's lattice costs before the shortcut
# pass and the best plan's after it. Chosen on the tuning maps of benchmarks/planner.py --hard (seeds
# 0-398 even, k_phi 0): no slack made 7 of 200 plans longer than unbounded searches, 3 % made 1 (and 1
# shorter), 10 % none, while the bound cut p95 plan time by 13 % / 8 % / 3 %.
BOUND_SLACK = 1.03


def _bound(best: PlanResult) -> float:
    """The cost bound [m] of a search after the first (BOUND_SLACK)."""
    return BOUND_SLACK * best.cost


# The goal's side of a doubtful plan. The start has a fan of minimum-radius turns, but the goal pose is
# reached only by each node's analytic Dubins word, all or nothing: when a zone or the map edge within a
# minimum-radius U-turn of the goal (2 R_m + one cell) shapes the best arrival, the searches from the
# start find it only by expanding nodes near the goal, which their weighted heuristic and polish rarely
# do (map 281 of benchmarks/planner.py --hard: the first search's analytic word at its first expansion,
# 8.9 % longer than BIT*). The search from the goal pose flown backwards (heading + pi) to the start pose
# flown backwards, its path reversed (reversed_segments), has the fan and the polish at the goal. It runs
# when the plan is still GOAL_SIDE_TRIGGER times its lower bound (after the narrow-gap search, if that ran),
# the goal heading is fixed (a free one has no backward start) and such an obstacle is near the goal; with the first
# search's polish, a first-path budget of GAP_MAX_EXPANSIONS and the cost bound of the searches after the
# first. It replaces two searches a doubtful plan had (a start fan of a whole U-turn, and the first
# route's corridor closed in two pieces): on the tuning half (seeds 0-398 even) it alone gave every
# plan the length those two and it together gave (they were chosen for tuning maps 280, 292 and 124,
# which it also plans within 3 % of BIT*) at a p95 plan time of 10.4 ms instead of 16.1 (13.5 with the
# two alone; alternated in one process). It was built for held-out maps 281 and 592 (1.089 and 1.046 x
# BIT* -> 0.979 and 0.993), which are no longer held out. Its trigger is lower than the narrow-gap
# search's: an arrival the goal's obstacles shape costs a few per cent, which the lower bound (it ignores
# the goal heading's obstacles) cannot tell from the grid's own. Chosen on the tuning half (alternated in
# one process): 1.08 left map 224 at 1.025 x BIT*; 1.04, 1.03, 1.02 and 1.0 gave the same lengths as
# each other (224 under 1.02) at +0.1, +0.2, +0.2 and +0.7 ms plan time p50.
GOAL_SIDE_TRIGGER = 1.04
GOAL_SIDE_REACH_R = 2.0  # turn radii (plus one cell) within which an obstacle makes the goal's side doubtful


def reversed_segments(segs) -> list[Segment]:
    """The same path flown the other way: the segments in reverse order, each from its end to its
    start, headings turned by pi, turns the other way (radius and roll negated; the centre stays)."""
    out = []
    for s in reversed(segs):
        out.append(Segment(s.kind, np.array(s.end_ne_m, dtype=float), np.array(s.start_ne_m, dtype=float),
                           geo.wrap_angle(s.end_heading_rad + math.pi), geo.wrap_angle(s.start_heading_rad + math.pi),
                           s.center_ne_m, None if s.radius_m is None else -s.radius_m, s.length_m, -s.roll_rad))
    return out


def _goal_side_search(world: NoFlyMap, start: Pose2D, params: PlannerParams, t0: float, su: _Setup,
                      best: PlanResult, runs: list) -> PlanResult:
    """The search from the goal's side a doubtful plan best gets (see GOAL_SIDE_TRIGGER; the caller
    decides the doubt), appended to runs, within the work budget; the cheaper of its plan (reversed)
    and best."""
    if not _steered(params) or su.goal_heading is None:
        return best
    reach = GOAL_SIDE_REACH_R * params.min_turn_radius_m + params.grid_m
    if not float(kernels.free_field(su.goal[None], reach, su.zones)[0]) < reach:
        return best  # nothing near the goal: its analytic words already arrive as they like
    p = _budget_left(params, params, runs)
    if p is None:
        return best
    back = Pose2D(su.goal, geo.wrap_angle(su.goal_heading + math.pi), 0.0)
    bsu = _setup(world, back, su.p_start, geo.wrap_angle(start.heading_rad + math.pi), p, t0)
    if isinstance(bsu, PlanResult):  # the same map and endpoints: cannot happen, but never worse
        return best
    r = _plan_once(back, p, t0, bsu, first_path_budget=GAP_MAX_EXPANSIONS, cost_bound_m=_bound(best))
    runs.append(r)
    if r.status != "ok":
        return best
    fwd = _finish(reversed_segments(r.segments), start, su.goal, su.goal_heading, params, t0, r.expansions,
                  r.expanded_ne_m, "modified")
    if fwd.status != "ok" or not fwd.cost < best.cost - 1e-9:
        return best
    return dataclasses.replace(fwd, first_path_expansions=r.first_path_expansions)


# The closed set is keyed by (cell, heading bin), so of two nodes at one cell whose exact headings share a
# bin only the first is expanded: where a route must thread between zones at one heading (map 401 of
# benchmarks/planner.py --hard: between two zones, then a right turn onto the goal heading) the weighted
# search keeps the wrong one, and every search above commits to the other side of a zone (5.2 % longer
# than BIT*; the corridor the second search closes holds the part the two routes share). A plan still
# more than GAP_TRIGGER times its lower bound after the other searches gets one more first search with
# FINE_BINS_FACTOR times the heading bins (finer closed set and successor table; the successor table is
# built once per process), within FINE_BUDGET times the expansions the first search took to its first
# path, and the cost bound of the searches after the first. Chosen on the tuning half (seeds 0-598 even,
# alternated in one process against no such search): 1.5 x the bins (36) shortened 8 plans at k_phi 0
# (54, 116, 188, 230, 270, 410, 470, 576), 2 x (48) 6, and a trigger of 1.12 3; a budget of 1.0 x 5.
# FINE_MAX_EXPANSIONS caps that budget: there every plan it shortened at k_phi 0 was found within 433
# expansions, and the searches of 1300-4000 expansions (18-34 ms) made the slowest plans slower, for two
# cheaper plans at k_phi 50 (252, 540) that the cap gives up. Map 401 (held out) 1.052 -> 1.009.
FINE_BINS_FACTOR = 1.5
FINE_BUDGET = 1.5
FINE_MAX_EXPANSIONS = 500


def _fine_heading_search(start: Pose2D, params: PlannerParams, t0: float, su: _Setup, first: PlanResult,
                         best: PlanResult, runs: list) -> PlanResult:
    """The finer-heading search a doubtful plan best gets (FINE_BINS_FACTOR; the caller decides the
    doubt), appended to runs, within the work budget; the cheaper of its plan and best."""
    p = _budget_left(params, params, runs)
    bins = min(MAX_HEADING_BINS, int(round(FINE_BINS_FACTOR * params.heading_bins)))
    budget = min(int(math.ceil(FINE_BUDGET * first.first_path_expansions)), FINE_MAX_EXPANSIONS)
    if p is None or not _steered(params) or bins <= params.heading_bins or budget <= 0:
        return best
    p = dataclasses.replace(p, heading_bins=bins)
    r = _plan_once(start, p, t0, su, first_path_budget=budget, cost_bound_m=_bound(best))
    runs.append(r)
    return r if r.status == "ok" and r.cost < best.cost - 1e-9 else best


def _expanded(runs) -> np.ndarray | None:
    """The expanded positions (N, 2) [m] of several searches of one plan, in order (None: none kept)."""
    seen = [r.expanded_ne_m for r in runs if r.expanded_ne_m is not None]
    return seen[0] if len(seen) == 1 else (np.vstack(seen) if seen else None)


def _first_path_budget(params: PlannerParams) -> int:
    """Expansions within which the first search must find a path (FIRST_SHARE of the work budget),
    else it ends on the work limit and the narrow-gap rescue gets the rest; once it has a path it
    polishes on within the whole budget. -1: no such limit."""
    if not _gap_search_possible(params):
        return -1
    return max(1, int(FIRST_SHARE * params.max_expansions))


def _steered(params: PlannerParams) -> bool:
    """Whether params steer the search by the grid distance round the zones (the obstacle-aware
    heuristic): the alternative, narrow-gap and goal-side searches need it."""
    return params.obstacle_aware and params.heuristic != "thesis"


def _budget_left(params: PlannerParams, p: PlannerParams, runs) -> PlannerParams | None:
    """p with the work budget that the searches in runs left of params.max_expansions; None when
    they spent it (no budget: p itself)."""
    if params.max_expansions is None:
        return p
    used = sum(r.expansions for r in runs)
    if used >= params.max_expansions:
        return None
    return dataclasses.replace(p, max_expansions=params.max_expansions - used)


def _gap_search_possible(params: PlannerParams) -> bool:
    return _steered(params) and params.max_expansions is not None


def _rescue(start: Pose2D, params: PlannerParams, t0: float, su: _Setup, first: PlanResult) -> PlanResult:
    """The first search spent its share of the budget without a path: the narrow-gap search gets the
    rest (a route through gaps the grid of free points shuts was what it lacked on the harder
    benchmark's one such map: 10,000 expansions without a path, then 169 through the gaps)."""
    left = params.max_expansions - first.expansions
    if left <= 0:  # the first search's last batch took it all
        return _no_path(f"work limit {params.max_expansions} expansions reached", t0, first.expansions,
                        first.expanded_ne_m)
    gaps = _plan_once(start, dataclasses.replace(params, max_expansions=left), t0, su, through_gaps=True)
    total = first.expansions + gaps.expansions
    if gaps.status == "ok":
        return dataclasses.replace(gaps, plan_time_s=time.perf_counter() - t0, expansions=total)
    return _no_path(f"work limit {params.max_expansions} expansions reached", t0, total, _expanded((first, gaps)))


def _grid_overestimates(su: _Setup, params: PlannerParams, plan_m: float) -> bool:
    """Whether the grid distance through free points, which steers the first search and prunes it (a node
    whose cost plus that distance cannot beat the plan is dropped), is longer at the start than a plan of
    plan_m [m] the searches found: there it is no lower bound, as where it shuts a gap, so the first
    search's polish may have pruned a shorter route (it also fires where the grid's few directions simply
    measure a route longer than it is: about 1 plan in 5). Such a plan gets the narrow-gap search, whatever
    GAP_TRIGGER says (map 203 of benchmarks/planner.py --hard: the grid distance 1139 m at the start, the
    plan 1125 m, 3.9 % longer than BIT*, the polish's open list pruned empty after one expansion; through
    the gaps 1084 m). When only this ran that search, the goal-side search's doubt is judged on the plan
    before it, as if it had not run: a plan only gets shorter. Chosen on the tuning half (seeds 0-598
    even): asked when the plan is also more than 1.02 or 1.04 times its lower bound, it shortened none of
    those plans; alone, 3."""
    return _steered(params) and bool(su.gdist_free[-su.i_lo, -su.j_lo] > plan_m)


def _length_bound(su: _Setup, start: Pose2D, params: PlannerParams, decides_m: float = math.inf,
                  trigger: float = GAP_TRIGGER) -> float:
    """A lower bound [m] (to the grid's few per cent) on any plan's length from the start pose: the
    larger of the shortest obstacle-free word to the goal and the grid distance round the zones
    through the narrow gaps too (GAP_PASS_CELLS; the grid of free points alone would put a route
    through a gap it shuts too far), queried at the start only. When trigger times the word alone
    reaches decides_m [m] (a plan's length, which the caller compares with trigger, or any larger
    factor, times the bound), the word is returned: the grid distance could only raise it."""
    h0 = geo.wrap_angle(start.heading_rad)
    words = _word_pieces(su.p_start, h0, su.goal, su.goal_heading, params.min_turn_radius_m)
    word = min((_word_length(w) for w in words), default=0.0)
    if not params.obstacle_aware or trigger * word >= decides_m:
        return word
    grid = su.checker.grid
    return max(word, grid_distance_to_goal(su.free + GAP_PASS_CELLS * grid, su.origin, grid, su.goal,
                                           at=(-su.i_lo, -su.j_lo)))


def _corridor(pts, origin, grid_m: float, shape, width_m: float, keep_free) -> np.ndarray:
    """Lattice points (ni, nj) within ~width_m [m] of a path sampled every half cell at pts (N, 2)
    [m], except within width_m + 2 grid of the points keep_free (the start and goal stay reachable):
    the samples' cells grown by the disc of offsets (compiled: planner.kernels.corridor_mask)."""
    cells = np.rint((pts - origin) / grid_m).astype(np.int64)
    keep = (np.asarray(keep_free, dtype=float).reshape(-1, 2) - origin) / grid_m
    return kernels.corridor_mask(np.ascontiguousarray(cells), int(shape[0]), int(shape[1]), float(grid_m),
                                 float(width_m), np.ascontiguousarray(keep))


@dataclasses.dataclass(frozen=True, eq=False)
class _Setup:
    """What the searches of one plan share: endpoints, inflated map, lattice and its checker, the
    start's checked candidates."""

    p_start: np.ndarray  # (2,) [m]
    goal: np.ndarray  # (2,) [m]
    goal_heading: float | None  # [rad], wrapped
    infl: Inflated
    i_lo: int  # lattice index offsets of the extent's corner: the start is (-i_lo, -j_lo)
    j_lo: int
    ni: int
    nj: int
    origin: np.ndarray  # (2,) [m], lattice point (0, 0)
    free: np.ndarray  # (ni, nj) free distance [m] at the lattice points, capped
    checker: _Checker

    zones: object  # map.Zones of infl
    field_key: object  # planner.tables.field_key of free (None: not cached)
    start_memos: dict = dataclasses.field(default_factory=dict)  # successor table -> kernels.StartMemo

    def start_memo(self, succ: kernels.Successors, turn: kernels.Turn, heuristic: str) -> kernels.StartMemo:
        """The start's candidates as this plan's searches checked them so far (kernels.StartMemo), one
        per successor table and start fan; sized as the kernel's candidate scratch."""
        n = int(succ.count.max()) + 2 * (2 * succ.fan_cells + 1) ** 2
        # what the start's candidates and their checks depend on (every search of a plan shares the map,
        # lattice, start, goal and turn)
        key = (succ.offsets.tobytes(), succ.heading_bins, succ.fan_cells, float(succ.max_sweep_rad), tuple(turn),
               heuristic)
        if key not in self.start_memos:
            self.start_memos[key] = kernels.new_start_memo(n)
        return self.start_memos[key]

    @functools.cached_property
    def gdist_free(self) -> np.ndarray:
        """Grid distance to the goal round the zones (ni, nj) [m], cut-off points far; once per
        lattice and goal (planner.tables)."""
        def make():
            ext = self.infl.extent_ne_m
            d = grid_distance_to_goal(self.free, self.origin, self.checker.grid, self.goal)
            return np.where(np.isfinite(d), d, 10.0 * float(np.hypot(*(ext[1] - ext[0]))))
        return tables.goal_distance(self.field_key, self.goal, make)

    @functools.cached_property
    def gdist_gaps(self) -> np.ndarray:
        """gdist_free through the lattice points within GAP_PASS_CELLS cells of free space (ni, nj)
        [m], cut-off points far (the narrow-gap search)."""
        ext = self.infl.extent_ne_m
        d = grid_distance_to_goal(self.free + GAP_PASS_CELLS * self.checker.grid, self.origin, self.checker.grid,
                                  self.goal)
        return np.where(np.isfinite(d), d, 10.0 * float(np.hypot(*(ext[1] - ext[0]))))


def _setup(world: NoFlyMap, start: Pose2D, goal_ne_m, goal_heading_rad, params: PlannerParams, t0: float):
    """_Setup for a plan, or a no_path PlanResult naming what is wrong with the input. What depends
    on the map alone, or on the map and the lattice, is made once (planner.tables)."""
    digest = tables.map_digest(world)
    probs = [f"{k}: {r}" for k, r in params.problems() + tables.map_problems(world, digest)]
    if probs:
        return _no_path("; ".join(probs), t0)
    p_start = np.asarray(start.pos_ne_m, dtype=float).reshape(2)
    goal = np.asarray(goal_ne_m, dtype=float).reshape(2)
    infl, zones = tables.inflated(world, params.margin_m, digest)
    probs = endpoint_problems(world, p_start, goal, params.margin_m, infl, zones)
    if probs:
        return _no_path("; ".join(probs), t0)
    gh = None if goal_heading_rad is None else geo.wrap_angle(goal_heading_rad)
    grid = params.grid_m
    # lattice anchored at the start, covering the extent
    origin, i_lo, j_lo, ni, nj = lattice_frame(p_start, infl.extent_ne_m, grid)
    # capped at 2 grid cells: beyond that a lattice value only feeds the stage-1 certificate
    cap = 2.0 * grid
    fkey = tables.field_key(digest, params.margin_m, origin, grid, ni, nj, cap)
    free = tables.free_field(fkey, lambda: lattice_points(origin, grid, ni, nj), zones, cap, ni, nj)
    return _Setup(p_start, goal, gh, infl, i_lo, j_lo, ni, nj, origin, free,
                  _Checker(infl, origin, grid, ni, nj, free, zones), zones, fkey)


def _turn(params: PlannerParams) -> kernels.Turn:
    return kernels.Turn(float(params.min_turn_radius_m), float(params.airspeed_mps), float(params.k_phi_m_per_rad))


def _goal(goal_ne_m, goal_heading_rad) -> kernels.Goal:
    """The goal as the kernels take it: position (2,) [m], heading [rad] or None (any)."""
    gh = goal_heading_rad
    return kernels.Goal(np.ascontiguousarray(goal_ne_m, dtype=float), gh is not None, 0.0 if gh is None else float(gh))


_HEUR_CODE = {"dubins": kernels.HEUR_DUBINS, "euclidean": kernels.HEUR_EUCLIDEAN, "thesis": kernels.HEUR_THESIS}


def _plan_once(start: Pose2D, params: PlannerParams, t0: float, su: _Setup,
               avoid: PlanResult | None = None, through_gaps: bool = False, first_path_budget: int = -1,
               cost_bound_m: float = math.inf) -> PlanResult:
    """One search (see plan), run by the compiled planner.kernels.search. avoid: a plan whose
    corridor the grid distance closes; the search is then skipped (no_path) unless that grid
    distance at the start is below avoid's cost, and gets at most 1.5 times the expansions avoid's
    search took to its first path (measured on the benchmark: every cheaper other side was found
    within it; the searches that took longer found nothing cheaper). cost_bound_m [m]: only a path
    cheaper than this counts."""
    p_start, goal, gh, infl = su.p_start, su.goal, su.goal_heading, su.infl
    i_lo, j_lo, ni, nj, origin, free, checker = su.i_lo, su.j_lo, su.ni, su.nj, su.origin, su.free, su.checker
    grid, R, V = params.grid_m, params.min_turn_radius_m, params.airspeed_mps
    ext = infl.extent_ne_m
    far = 10.0 * float(np.hypot(*(ext[1] - ext[0])))  # cut-off lattice points stay searchable, last
    budget = -1
    if avoid is not None:
        # 1.5 x what the first search needed for its first path (measured: 1.0 lost a cheaper
        # side on one benchmark map, 1.5 and 2.0 gave the same plans as no limit)
        budget = min(avoid.expansions, int(math.ceil(1.5 * avoid.first_path_expansions)))
        if not _steered(params):
            return _no_path("no alternative route without the obstacle-aware heuristic", t0)
    if through_gaps:  # steered through narrow gaps (GAP_PASS_CELLS): shorter, or any route (rescue)
        gdist = su.gdist_gaps
        g0 = gdist[-i_lo, -j_lo]
        if avoid is not None:
            budget = min(budget, GAP_MAX_EXPANSIONS)
            if not g0 < avoid.cost:
                return _no_path("no narrow gap shortens the route", t0)
        elif not g0 < far:
            return _no_path("no collision-free flyable path: the goal is cut off through the gaps too", t0)
        gmode = 1
    elif avoid is not None:
        width = max(2.0 * grid, params.margin_m + grid)
        route = sample_path(avoid.segments, 0.5 * grid)[0]
        closed_field = np.where(_corridor(route, origin, grid, (ni, nj), width, (p_start, goal)), -1.0, free)
        # asked at the start first (A* towards it: a fraction of the whole field's cost); the whole
        # field, which steers the search, only when the other side could be cheaper
        at_start = grid_distance_to_goal(closed_field, origin, grid, goal, at=(-i_lo, -j_lo))
        if not at_start < avoid.cost:  # inf too: the other side is no cheaper, or shut
            return _no_path("no promising alternative route", t0)
        gdist = grid_distance_to_goal(closed_field, origin, grid, goal)
        gdist, gmode = np.where(np.isfinite(gdist), gdist, far), 2
    elif _steered(params):
        # the search switches it on at its first successor (before, the analytic connection may
        # finish the plan at once); compiled, it costs a fraction of a millisecond
        gdist, gmode = su.gdist_free, 1
    else:
        gdist, gmode = np.zeros((ni, nj)), 0
    off_flat, off_start, off_count = _offset_arrays(grid, params.search_radius_m, R, params.heading_bins,
                                                    params.max_sweep_rad)
    h_start = geo.wrap_angle(start.heading_rad)
    roll_start = float(start.roll_rad)
    h0 = float(_heuristic(params.heuristic, p_start[None], np.array([h_start]), np.array([roll_start]), goal, gh,
                          params)[0])
    shortest_from_start = min((_word_length(w) for w in _word_pieces(p_start, h_start, goal, gh, R)), default=math.inf)
    succ = kernels.Successors(off_flat, off_start, off_count, int(params.heading_bins), float(params.max_sweep_rad),
                              int(math.floor(params.start_fan_m / grid + 1e-9)))
    cfg = kernels.SearchSettings(
        -i_lo, -j_lo, float(h_start), roll_start, h0, _HEUR_CODE[params.heuristic], float(params.heuristic_weight),
        np.ascontiguousarray(gdist, dtype=float), gmode, int(params.polish_expansions), int(params.batch),
        -1 if params.max_expansions is None else int(params.max_expansions), int(budget), float(shortest_from_start),
        float(t0), float(params.time_limit_s), int(first_path_budget), float(cost_bound_m))
    res = kernels.search(checker.lattice, checker.zones, succ, _turn(params), _goal(goal, gh), cfg,
                         su.start_memo(succ, _turn(params), params.heuristic))
    code, n_exp, expanded, nd = res.code, res.expansions, res.expanded_ne_m, res.nodes
    if code == kernels.BUDGET:
        return _no_path(f"the alternative route needs more than {budget} expansions", t0, n_exp, expanded)
    if code == kernels.TIME_LIMIT:
        return _no_path(f"time limit {params.time_limit_s:g} s reached after {n_exp} expansions", t0, n_exp, expanded)
    if code == kernels.WORK_LIMIT:
        return _no_path(f"work limit {params.max_expansions} expansions reached", t0, n_exp, expanded)
    if code != kernels.OK:
        return _no_path(f"no collision-free flyable path: search exhausted after {n_exp} expansions", t0, n_exp,
                        expanded)

    # back-track the lattice part, rebuilding each segment from its parent's exact pose
    n_i, n_j, n_h, n_parent = nd.i, nd.j, nd.h_rad, nd.parent
    nid = int(res.sol_node)
    word = tuple((int(sg), float(L)) for sg, L in zip(res.sol_sign, res.sol_len_m))
    p_sol = origin + grid * np.array([n_i[nid], n_j[nid]], dtype=float)
    tail = _pieces_to_segments(p_sol, float(n_h[nid]), word, R, V, end_ne_m=goal, end_heading=gh)
    chain = []
    while n_parent[nid] >= 0:
        chain.append(nid)
        nid = int(n_parent[nid])
    segs = []
    for c in reversed(chain):
        par = int(n_parent[c])
        pp = origin + grid * np.array([n_i[par], n_j[par]], dtype=float)
        pend = origin + grid * np.array([n_i[c], n_j[c]], dtype=float)
        if nd.line_m[c] > 0.0:  # a start-fan successor: minimum-radius turn, then straight
            arc = arc_segment(pp, float(n_h[par]), float(nd.rho_m[c]), float(nd.sweep_rad[c]), V)
            segs.append(arc)
            segs.append(line_segment(arc.end_ne_m, arc.end_heading_rad, float(nd.line_m[c]), end_ne_m=pend))
        elif nd.straight[c]:
            segs.append(line_segment(pp, float(n_h[par]), float(nd.len_m[c]), end_ne_m=pend))
        else:
            sg = arc_segment(pp, float(n_h[par]), float(nd.rho_m[c]), float(nd.sweep_rad[c]), V, end_ne_m=pend)
            segs.append(Segment(sg.kind, sg.start_ne_m, sg.end_ne_m, sg.start_heading_rad,
                                geo.wrap_angle(float(n_h[c])), sg.center_ne_m, sg.radius_m, sg.length_m, sg.roll_rad))
    segs.extend(tail)
    start_pose = Pose2D(p_start, h_start, roll_start)
    if params.shortcut and chain:  # a lone analytic connection is already the cheapest clear word
        segs = shortcut(segs, start_pose, goal, gh, checker, params)
    return dataclasses.replace(_finish(segs, start_pose, goal, gh, params, t0, n_exp, expanded, "modified"),
                               first_path_expansions=int(res.first_found))


def _word_length(pieces) -> float:
    """Length [m] of Dubins pieces."""
    return sum(L for _, L in pieces)


def _word_cost(pieces, roll_in: float, roll_out, params: PlannerParams, radius_m: float) -> float:
    """Eq. 3.10 cost [m] of Dubins pieces entered at roll_in and left onto roll_out (or None)."""
    phi = math.atan(params.airspeed_mps**2 / (G_MPS2 * radius_m))
    c, r = 0.0, roll_in
    for s, L in pieces:
        if L <= 1e-9:
            continue
        c += L + params.k_phi_m_per_rad * abs(s * phi - r)
        r = s * phi
    if roll_out is not None:
        c += params.k_phi_m_per_rad * abs(roll_out - r)
    return c


def shortcut(segs, start: Pose2D, goal, goal_heading, checker: _Checker, params: PlannerParams):
    """Replace chains of segments by a cheaper clear Dubins connection between their end poses.
    Keeps G1 (the poses are exact) and every radius >= R_m. Which chains: the compiled
    planner.kernels.shortcut_plan (the order it tries them in is its docstring's); the segments of
    each word are built here."""
    if not segs:
        return segs
    R, V = params.min_turn_radius_m, params.airspeed_mps
    n = len(segs)
    ends = np.array([s.end_ne_m for s in segs], dtype=float).reshape(n, 2)
    sp = kernels.shortcut_plan(
        np.array([start.pos_ne_m[0], start.pos_ne_m[1], start.heading_rad, start.roll_rad], dtype=float),
        ends, np.array([s.end_heading_rad for s in segs], dtype=float),
        np.array([s.roll_rad for s in segs], dtype=float), np.array([s.length_m for s in segs], dtype=float),
        _goal(np.asarray(goal, dtype=float), goal_heading), int(params.shortcut_tries), _turn(params),
        checker.lattice, checker.zones)
    out, i = [], 0
    for k in range(sp.n):
        first, j = int(sp.first[k]), int(sp.stop[k])
        out.extend(segs[i:first])
        p_i, h_i = (out[-1].end_ne_m, out[-1].end_heading_rad) if out else (start.pos_ne_m, start.heading_rad)
        hj = None if (j == n and goal_heading is None) else segs[j - 1].end_heading_rad
        word = tuple((int(sg), float(L)) for sg, L in zip(sp.sign[k], sp.len_m[k]))
        out.extend(_pieces_to_segments(p_i, h_i, word, R, V, end_ne_m=segs[j - 1].end_ne_m, end_heading=hj))
        i = j
    out.extend(segs[i:])
    return out


def merge_lines(segs):
    """Join consecutive collinear line segments (same heading, shared end point) into one."""
    out = []
    for s in segs:
        if out and s.kind == "line" and out[-1].kind == "line" and s.start_heading_rad == out[-1].end_heading_rad:
            a = out[-1]
            out[-1] = line_segment(a.start_ne_m, a.start_heading_rad, a.length_m + s.length_m, end_ne_m=s.end_ne_m)
        else:
            out.append(s)
    return out


def _finish(segs, start: Pose2D, goal, goal_heading, params, t0, expansions, expanded, planner) -> PlanResult:
    kphi = params.k_phi_m_per_rad
    segs = merge_lines(segs)
    end = segs[-1].end_ne_m if segs else start.pos_ne_m
    miss = float(np.hypot(*(np.asarray(end) - goal)))
    if miss > params.goal_tolerance_m:
        return _no_path(f"internal: path ends {miss:.3g} m from the goal (tolerance {params.goal_tolerance_m:g} m)",
                        t0, expansions, expanded, planner)
    wps = []
    g, roll = 0.0, start.roll_rad
    poses = ([(start.pos_ne_m, start.heading_rad, start.roll_rad, None)]
             + [(s.end_ne_m, s.end_heading_rad, s.roll_rad, s.center_ne_m) for s in segs])
    pts = np.array([p[0] for p in poses])
    hd = np.array([p[1] for p in poses])
    rl = np.array([p[2] for p in poses])
    hh = _heuristic(params.heuristic, pts, hd, rl, goal, goal_heading, params)
    for k, (p, h, r, c) in enumerate(poses):
        if k > 0:
            s = segs[k - 1]
            g += s.length_m + kphi * abs(s.roll_rad - roll)
            roll = s.roll_rad
        wps.append(Waypoint(np.asarray(p, dtype=float).copy(), float(h), float(r),
                            None if c is None else np.asarray(c).copy(), float(g),
                            float(hh[k]) if k < len(poses) - 1 else 0.0))
    length = float(sum(s.length_m for s in segs))
    return PlanResult("ok", None, planner, time.perf_counter() - t0, expansions, length,
                      path_cost(segs, start.roll_rad, kphi), tuple(segs), tuple(wps), expanded)
