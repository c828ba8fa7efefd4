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
- the weighted search commits to one side of a zone early (measured: up to 12 % longer than
  BIT* on the benchmark maps), so a second search is steered round the first route's corridor
  and the cheaper plan is kept (alternative_route).
Clearance: every piece is decided by the lattice free-distance field (1-Lipschitz bounds), then
fine samples with exact distances, then the analytic arc/segment distance; never by samples
alone, so a returned path keeps >= margin_m from every un-inflated zone everywhere.
"""

from __future__ import annotations

import dataclasses
import functools
import heapq
import math
import time

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from planner import geometry as geo
from planner.map import Inflated, NoFlyMap
from planner.path import (
    PlannerParams,
    PlanResult,
    Pose2D,
    Segment,
    Waypoint,
    arc_segment,
    line_segment,
    path_cost,
    sample_path,
)

G_MPS2 = 9.80665


@functools.lru_cache(maxsize=32)
def successor_offsets(grid_m: float, search_radius_m: float, min_turn_radius_m: float, heading_bins: int, max_sweep_rad: float):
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
    table = []
    for b in range(heading_bins):
        ok = np.zeros(len(off), dtype=bool)
        for chi in np.linspace(b * width, (b + 1) * width, 33):
            rho, _, sweep, length, straight = geo.tangent_arcs(np.zeros(2), chi, pts)
            ok |= _feasible(rho, sweep, length, straight, min_turn_radius_m, max_sweep_rad)
        table.append(off[ok].astype(np.int64))
    return tuple(table)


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
    pieces still undecided (within FINE_M / 2 of an inflated boundary) get the analytic check."""

    FINE_M = 2.0  # stage-2 spacing [m]: fine enough that the analytic check is rare

    def __init__(self, infl: Inflated, origin, grid_m, ni, nj, free):
        self.infl, self.origin, self.grid, self.ni, self.nj, self.free = infl, origin, grid_m, ni, nj, free
        self.ds = 0.5 * grid_m

    @staticmethod
    def samples(P: np.ndarray, ds: float):
        """Points (N, 2) [m] every <= ds [m] along each prim, and the prim index of each.

        One formula for arcs and lines: after arc length u the chord is u sinc(u k / 2) along
        heading h0 + u k / 2, with curvature k = 1 / rho (0 on a line)."""
        n0, e0, h0, rho, L = P.T
        ks = np.maximum(1, np.ceil(L / ds)).astype(np.int64) + 1
        idx = np.repeat(np.arange(len(P)), ks)
        first = np.cumsum(ks) - ks
        u = (np.arange(int(ks.sum())) - first[idx]) * (L / (ks - 1))[idx]
        half = u * (0.5 / np.where(rho != 0.0, rho, np.inf))[idx]
        chord = u * np.sinc(half * (1.0 / math.pi))
        ang = h0[idx] + half
        return n0[idx] + chord * np.cos(ang), e0[idx] + chord * np.sin(ang), idx

    SPARSE = 4  # the blocked-only first pass samples every SPARSE * ds

    def _coarse_pass(self, P: np.ndarray, ds: float):
        qn, qe, idx = self.samples(P, ds)
        ri = (qn - self.origin[0]) / self.grid
        rj = (qe - self.origin[1]) / self.grid
        ii = np.clip(np.rint(ri), 0, self.ni - 1).astype(np.int64)
        jj = np.clip(np.rint(rj), 0, self.nj - 1).astype(np.int64)
        f = self.free[ii, jj]
        gap = self.grid * np.hypot(ri - ii, rj - jj)
        m = len(P)
        bad = np.bincount(idx, weights=f + gap < 0, minlength=m) > 0
        # every path point is within ds/2 (along the path) of a sample
        und = np.bincount(idx, weights=f - gap < 0.5 * ds, minlength=m) > 0
        return bad, und & ~bad

    def coarse(self, P: np.ndarray, group: np.ndarray | None = None):
        """Stage 1: (certainly blocked, undecided) per prim from the lattice field.

        group (M,) int: prims of one word share a group id; once any prim of a group is
        certainly blocked, all of them are returned as blocked without the full pass (the
        caller only asks whether the word is clear). Long prims get a sparse pass first that
        can only find blocked ones (most analytic connections to the goal cross a zone)."""
        m = len(P)
        bad = np.zeros(m, dtype=bool)
        und = np.zeros(m, dtype=bool)
        sparse = self.SPARSE * self.ds
        lng = np.nonzero(P[:, 4] > 2.0 * sparse)[0]
        if len(lng) > 4:  # not worth a pass for a handful
            bad[lng] = self._coarse_pass(P[lng], sparse)[0]
            if group is not None and bad.any():
                bad |= (np.bincount(group[bad], minlength=int(group.max()) + 1) > 0)[group]
        rest = np.nonzero(~bad)[0]
        if len(rest) == m:
            return self._coarse_pass(P, self.ds)
        if len(rest):
            bad[rest], und[rest] = self._coarse_pass(P[rest], self.ds)
        return bad, und

    def fine(self, P: np.ndarray):
        """Stage 2: (certainly blocked, undecided) per prim from the free distance every FINE_M."""
        qn, qe, idx = self.samples(P, self.FINE_M)
        q = np.stack([qn, qe], axis=1)
        f = self.infl.free_distance_near(q, self.FINE_M)
        m = len(P)
        bad = np.bincount(idx, weights=f < 0, minlength=m) > 0
        und = np.bincount(idx, weights=f < 0.5 * self.FINE_M, minlength=m) > 0
        return bad, und & ~bad

    def exact(self, P: np.ndarray) -> np.ndarray:
        """Stage 3: analytic clearance of each prim against the inflated zones and the extent."""
        ok = np.ones(len(P), dtype=bool)
        line = P[:, 3] == 0.0
        if line.any():
            A = P[line]
            p0 = A[:, :2]
            p1 = p0 + A[:, 4:5] * np.stack([np.cos(A[:, 2]), np.sin(A[:, 2])], axis=1)
            ok[line] = self.infl.lines_clear(p0, p1)
        if (~line).any():
            A = P[~line]
            rho = A[:, 3]
            c = np.stack([A[:, 0] - rho * np.sin(A[:, 2]), A[:, 1] + rho * np.cos(A[:, 2])], axis=1)
            phi0 = A[:, 2] - np.sign(rho) * (math.pi / 2)
            ok[~line] = self.infl.arcs_clear(c, np.abs(rho), phi0, A[:, 4] / rho)
        return ok

    def refine(self, P: np.ndarray) -> np.ndarray:
        """Stages 2 and 3 for prims stage 1 left undecided: clear (M,). Lines go straight to
        the analytic check (cheaper than sampling a long line); arcs are sampled first."""
        ok = np.ones(len(P), dtype=bool)
        line = P[:, 3] == 0.0
        if line.any():
            ok[line] = self.exact(P[line])
        arc = np.nonzero(~line)[0]
        if len(arc):
            bad, und = self.fine(P[arc])
            ok[arc] = ~bad
            if und.any():
                k = arc[und]
                ok[k] = self.exact(P[k])
        return ok

    def prims_clear(self, P: np.ndarray) -> np.ndarray:
        """Clear (M,) for prims (M, 5)."""
        bad, und = self.coarse(P)
        ok = ~bad
        if und.any():
            k = np.nonzero(und)[0]
            ok[k] = self.refine(P[k])
        return ok

    def words_clear(self, words) -> int:
        """Index of the first word (list of prim tuples) that is clear, or -1."""
        prims = [p for w in words for p in w]
        if not prims:
            return -1
        P = np.array(prims, dtype=float)
        wid = np.repeat(np.arange(len(words)), [len(w) for w in words])
        bad, und = self.coarse(P, wid)
        wbad = np.bincount(wid, weights=bad, minlength=len(words)) > 0
        for k in range(len(words)):
            if wbad[k] or not words[k]:
                continue
            sel = np.nonzero((wid == k) & und)[0]
            if len(sel) == 0 or self.refine(P[sel]).all():
                return k
        return -1


def _word_prims(p0, h0: float, pieces, radius_m: float):
    """Prims (n0, e0, h0, rho, L) of a Dubins word [(sign, length_m), ...] from pose (p0, h0)."""
    n, e, h = float(p0[0]), float(p0[1]), float(h0)
    out = []
    for s, L in pieces:
        if L <= 1e-9:
            continue
        if s == 0:
            out.append((n, e, h, 0.0, L))
            n, e = n + L * math.cos(h), e + L * math.sin(h)
        else:
            rho = s * radius_m
            out.append((n, e, h, rho, L))
            cn, ce = n - rho * math.sin(h), e + rho * math.cos(h)
            h = h + L / rho
            n, e = cn + rho * math.sin(h), ce - rho * math.cos(h)
    return out


def _word_pieces(p, h, goal, goal_heading, radius_m, roll_rad=0.0, params=None):
    """Analytic connections from pose (p, h) to the goal as Dubins pieces, cheapest first.

    Cost as the search (thesis eq. 3.10): length + k_phi * sum |roll change| from roll_rad;
    without params, shortest first."""
    if params is None or params.k_phi_m_per_rad == 0:
        return _shortest_words(p, h, goal, goal_heading, radius_m)
    return [w for _, w in _words_by_cost(p, h, goal, goal_heading, radius_m, roll_rad, params)]


def _shortest_words(p, h, goal, goal_heading, radius_m):
    if goal_heading is None:
        return [((s, turn), (0, tang)) for s, turn, tang in geo.turn_then_straight(p, h, goal, radius_m)]
    return [w for _, w in geo.dubins_words(p, h, goal, goal_heading, radius_m)]


def _words_by_cost(p, h, goal, goal_heading, radius_m, roll_rad, params):
    """[(eq. 3.10 cost [m] from roll_rad, pieces)] of the analytic connections, cheapest first
    (stable: equal costs keep the shortest-first order)."""
    words = _shortest_words(p, h, goal, goal_heading, radius_m)
    out = [(_word_cost(w, roll_rad, None, params, radius_m), w) for w in words]
    out.sort(key=lambda cw: cw[0])
    return out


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
            sg = Segment(sg.kind, sg.start_ne_m, sg.end_ne_m, sg.start_heading_rad, geo.wrap_angle(end_heading) if sg.kind == "arc" else sg.end_heading_rad,
                         sg.center_ne_m, sg.radius_m, sg.length_m, sg.roll_rad)
        segs.append(sg)
        p, h = sg.end_ne_m, sg.end_heading_rad
    return segs


def _heuristic(kind, pts, chi, roll, goal, goal_heading, params) -> np.ndarray:
    """Estimated remaining cost [m] from poses (K,) to the goal."""
    if kind == "euclidean":
        return np.hypot(goal[0] - pts[:, 0], goal[1] - pts[:, 1])
    if kind == "dubins":
        if goal_heading is None:
            return geo.point_lengths_lower_bound(pts, chi, goal, params.min_turn_radius_m)
        return geo.dubins_lengths(pts, chi, goal, goal_heading, params.min_turn_radius_m)
    # thesis eq. 3.13: one tangent arc to the goal plus the roll change onto it (not a bound)
    rho, _, sweep, length, straight = geo.tangent_arcs(pts, chi, goal[None, :])
    chord = np.hypot(goal[0] - pts[:, 0], goal[1] - pts[:, 1])
    length = np.where(straight & (length < 0), 0.5 * math.pi * chord, length)  # goal straight behind
    phi = np.where(straight, 0.0, np.arctan(params.airspeed_mps**2 / (G_MPS2 * np.where(straight, 1.0, rho))))
    return length + params.k_phi_m_per_rad * np.abs(phi - roll)


def grid_distance_to_goal(free: np.ndarray, origin, grid_m: float, goal) -> np.ndarray:
    """16-connected shortest distance [m] from every lattice point to the goal through lattice
    points that are free (free >= 0), inf where cut off. free (ni, nj) as the lattice field.

    Moves: the 8 neighbours and the 8 knight moves (a knight move also needs the two cells its
    line passes between to be free). A straight line is then followed to within 3 %
    (8-connected: 8.2 %): a closer guide, and a tighter ranking of the two sides of a zone."""
    ni, nj = free.shape
    ok = free >= 0
    ids = np.arange(ni * nj).reshape(ni, nj)
    rows, cols, w = [], [], []
    for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1), (2, 1), (1, 2), (2, -1), (1, -2)):
        i0, i1 = 0, ni - di  # di >= 1 always
        j0, j1 = max(0, -dj), nj - max(0, dj)
        if i1 <= i0 or j1 <= j0:
            continue
        m = ok[i0:i1, j0:j1] & ok[i0 + di:i1 + di, j0 + dj:j1 + dj]
        if abs(di) + abs(dj) == 3:
            for si, sj in ((di // 2, dj // 2), (-(-di // 2), -(-dj // 2))):  # floor and ceil of the midpoint
                m &= ok[i0 + si:i1 + si, j0 + sj:j1 + sj]
        rows.append(ids[i0:i1, j0:j1][m])
        cols.append(ids[i0 + di:i1 + di, j0 + dj:j1 + dj][m])
        w.append(np.full(int(m.sum()), grid_m * math.hypot(di, dj)))
    # the goal joins the free lattice points around it
    rel = (np.asarray(goal, dtype=float) - origin) / grid_m
    i0, j0 = int(math.floor(rel[0])), int(math.floor(rel[1]))
    gi, gj = [], []
    for i in range(i0 - 1, i0 + 3):
        for j in range(j0 - 1, j0 + 3):
            if 0 <= i < ni and 0 <= j < nj and ok[i, j]:
                gi.append(ids[i, j])
                gj.append(grid_m * math.hypot(rel[0] - i, rel[1] - j))
    n = ni * nj
    rows.append(np.array(gi, dtype=np.int64))
    cols.append(np.full(len(gi), n, dtype=np.int64))
    w.append(np.array(gj, dtype=float) + 1e-9)  # explicit zeros would drop out of the sparse graph
    g = coo_matrix((np.concatenate(w), (np.concatenate(rows), np.concatenate(cols))), shape=(n + 1, n + 1)).tocsr()
    d = dijkstra(g, directed=False, indices=n)
    return d[:n].reshape(ni, nj)


def _no_path(reason, t0, expansions=0, expanded=None, planner="modified") -> PlanResult:
    return PlanResult("no_path", reason, planner, time.perf_counter() - t0, expansions, 0.0, 0.0, (), (), expanded)


def endpoint_problems(world: NoFlyMap, start_ne_m, goal_ne_m, margin_m: float, infl: Inflated | None = None) -> list[str]:
    """Why a start or goal position [m] cannot be planned from/to (outside the map, in a zone)."""
    infl = Inflated.build(world, margin_m) if infl is None else infl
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
    ext = extent_ne_m
    i_lo = int(math.ceil((ext[0, 0] - p_start[0]) / grid_m - 1e-9))  # 1e-9: cells on the edge count
    i_hi = int(math.floor((ext[1, 0] - p_start[0]) / grid_m + 1e-9))
    j_lo = int(math.ceil((ext[0, 1] - p_start[1]) / grid_m - 1e-9))
    j_hi = int(math.floor((ext[1, 1] - p_start[1]) / grid_m + 1e-9))
    ni, nj = i_hi - i_lo + 1, j_hi - j_lo + 1
    origin = p_start + grid_m * np.array([i_lo, j_lo], dtype=float)
    gi, gj = np.meshgrid(np.arange(ni), np.arange(nj), indexing="ij")
    return origin, i_lo, j_lo, ni, nj, origin + grid_m * np.stack([gi.ravel(), gj.ravel()], axis=1)


def plan(world: NoFlyMap, start: Pose2D, goal_ne_m, goal_heading_rad: float | None, params: PlannerParams) -> PlanResult:
    """Plan a G1 line/arc path from the start pose to the goal (pose if goal_heading_rad given).

    world: no-fly map (zones inflated here by params.margin_m); start: pose [m, rad];
    goal_ne_m (2,) [m]; goal_heading_rad [rad] or None for a free arrival heading.
    Returns status "ok" with segments and waypoints, or "no_path" with a reason (bad input,
    time limit, search exhausted). Deterministic: ties are broken by insertion order.

    With params.alternative_route, a second search is guided round the other side of the first
    route (its corridor is closed in the grid distance that steers the search; the search itself
    may still use it) when that grid distance says the other side could be cheaper, with at most
    1.5 x the expansions the first search took to its first path; the cheaper plan is returned
    (the weighted search commits to one side early). expansions and plan_time_s count both
    searches, first_path_expansions is that of the search whose plan is returned."""
    t0 = time.perf_counter()
    su = _setup(world, start, goal_ne_m, goal_heading_rad, params, t0)
    if isinstance(su, PlanResult):
        return su
    first = _plan_once(start, params, t0, su)
    if first.status != "ok" or not params.alternative_route or first.expansions <= 1:
        return first
    # no polish: it refines within one side, and the second search only has to show the other
    # side's route (measured: the same lengths on the benchmark, less time)
    p2 = dataclasses.replace(params, polish_expansions=0)
    if params.max_expansions is not None:  # the work limit holds for both searches together
        if first.expansions >= params.max_expansions:
            return first
        p2 = dataclasses.replace(p2, max_expansions=params.max_expansions - first.expansions)
    second = _plan_once(start, p2, t0, su, avoid=first)
    best = second if second.status == "ok" and second.cost < first.cost - 1e-9 else first
    expanded = first.expanded_ne_m if second.expanded_ne_m is None else np.vstack([first.expanded_ne_m, second.expanded_ne_m])
    return dataclasses.replace(best, plan_time_s=time.perf_counter() - t0, expansions=first.expansions + second.expansions, expanded_ne_m=expanded)


def _corridor(segs, origin, grid_m: float, shape, width_m: float, keep_free) -> np.ndarray:
    """Lattice points (ni, nj) within ~width_m [m] of a path, except within width_m + 2 grid of the
    points keep_free (the start and goal stay reachable)."""
    pts, _ = sample_path(segs, 0.5 * grid_m)
    ni, nj = shape
    mask = np.zeros(shape, dtype=bool)
    k = int(math.ceil(width_m / grid_m))
    rel = np.rint((pts - origin) / grid_m).astype(np.int64)
    for di in range(-k, k + 1):
        for dj in range(-k, k + 1):
            if math.hypot(di, dj) * grid_m > width_m + 1e-9:
                continue
            ii, jj = rel[:, 0] + di, rel[:, 1] + dj
            m = (ii >= 0) & (ii < ni) & (jj >= 0) & (jj < nj)
            mask[ii[m], jj[m]] = True
    gi, gj = np.meshgrid(np.arange(ni), np.arange(nj), indexing="ij")
    for p in keep_free:
        q = (np.asarray(p, dtype=float) - origin) / grid_m
        mask &= np.hypot(gi - q[0], gj - q[1]) * grid_m > width_m + 2.0 * grid_m
    return mask


@dataclasses.dataclass(frozen=True, eq=False)
class _Setup:
    """What both searches of one plan share: endpoints, inflated map, lattice and its checker."""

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


def _setup(world: NoFlyMap, start: Pose2D, goal_ne_m, goal_heading_rad, params: PlannerParams, t0: float):
    """_Setup for a plan, or a no_path PlanResult naming what is wrong with the input."""
    probs = [f"{k}: {r}" for k, r in params.problems() + world.problems()]
    if probs:
        return _no_path("; ".join(probs), t0)
    p_start = np.asarray(start.pos_ne_m, dtype=float).reshape(2)
    goal = np.asarray(goal_ne_m, dtype=float).reshape(2)
    infl = Inflated.build(world, params.margin_m)
    probs = endpoint_problems(world, p_start, goal, params.margin_m, infl)
    if probs:
        return _no_path("; ".join(probs), t0)
    gh = None if goal_heading_rad is None else geo.wrap_angle(goal_heading_rad)
    grid = params.grid_m
    # lattice anchored at the start, covering the extent
    origin, i_lo, j_lo, ni, nj, lat_pts = start_lattice(p_start, infl.extent_ne_m, grid)
    # capped at 2 grid cells: beyond that a lattice value only feeds the stage-1 certificate
    free = infl.free_field(lat_pts, 2.0 * grid).reshape(ni, nj)
    return _Setup(p_start, goal, gh, infl, i_lo, j_lo, ni, nj, origin, free, _Checker(infl, origin, grid, ni, nj, free))


def _plan_once(start: Pose2D, params: PlannerParams, t0: float, su: _Setup, avoid: PlanResult | None = None) -> PlanResult:
    """One search (see plan). avoid: a plan whose corridor the grid distance closes; the search
    is then skipped (no_path) unless that grid distance at the start is below avoid's cost, and
    gets at most 1.5 times the expansions avoid's search took to its first path (measured on
    the benchmark: every cheaper other side was found within it; the searches that took longer
    found nothing cheaper)."""
    p_start, goal, gh, infl = su.p_start, su.goal, su.goal_heading, su.infl
    i_lo, j_lo, ni, nj, origin, free, checker = su.i_lo, su.j_lo, su.ni, su.nj, su.origin, su.free, su.checker
    grid, R, V, kphi = params.grid_m, params.min_turn_radius_m, params.airspeed_mps, params.k_phi_m_per_rad
    bins = params.heading_bins
    binw = geo.TWO_PI / bins
    ext = infl.extent_ne_m
    gdist = None  # computed on the first expansion the analytic connection does not finish
    first_found = 0
    if avoid is not None:
        # 1.5 x what the first search needed for its first path (measured: 1.0 lost a cheaper
        # side on one benchmark map, 1.5 and 2.0 gave the same plans as no limit)
        budget = min(avoid.expansions, int(math.ceil(1.5 * avoid.first_path_expansions)))
        if not params.obstacle_aware or params.heuristic == "thesis":
            return _no_path("no alternative route without the obstacle-aware heuristic", t0)
        width = max(2.0 * grid, params.margin_m + grid)
        closed_field = np.where(_corridor(avoid.segments, origin, grid, (ni, nj), width, (p_start, goal)), -1.0, free)
        gdist = grid_distance_to_goal(closed_field, origin, grid, goal)
        if not gdist[-i_lo, -j_lo] < avoid.cost:  # inf too: the other side is no cheaper, or shut
            return _no_path("no promising alternative route", t0)
        gdist = np.where(np.isfinite(gdist), gdist, 10.0 * float(np.hypot(*(ext[1] - ext[0]))))
    offsets = successor_offsets(grid, params.search_radius_m, R, bins, params.max_sweep_rad)

    # node store (parallel lists); node 0 is the start
    n_i, n_j, n_h, n_roll, n_g, n_parent, n_seg = [-i_lo], [-j_lo], [geo.wrap_angle(start.heading_rad)], [float(start.roll_rad)], [0.0], [-1], [None]

    def bin_of(h):
        return int(geo.mod2pi(h) // binw) % bins

    def key_of(i, j, h):
        return (i * nj + j) * bins + bin_of(h)

    n_hv, n_dub = [], []  # heuristic used, and its obstacle-blind part [m]
    h0 = float(_heuristic(params.heuristic, p_start[None], np.array([n_h[0]]), np.array([n_roll[0]]), goal, gh, params)[0])
    n_hv.append(h0)
    n_dub.append(h0)
    heap = [(h0, 0.0, 0, 0)]
    best_g = {key_of(n_i[0], n_j[0], n_h[0]): 0.0}
    closed = set()
    expanded = []
    seq = 1
    solution = None
    best_cost, solution, polish_left = math.inf, None, params.polish_expansions
    shortest_from_start = min((_word_length(w) for w in _word_pieces(p_start, n_h[0], goal, gh, R)), default=math.inf)
    while heap:
        if avoid is not None and len(expanded) >= budget:
            return _no_path(f"the alternative route needs more than {budget} expansions", t0, len(expanded), np.array(expanded).reshape(-1, 2))
        if time.perf_counter() - t0 > params.time_limit_s:
            if solution is not None:
                break  # the hard limit ends the polish: return the best path found so far
            return _no_path(f"time limit {params.time_limit_s:g} s reached after {len(expanded)} expansions", t0, len(expanded), np.array(expanded).reshape(-1, 2))
        if params.max_expansions is not None and len(expanded) >= params.max_expansions:
            if solution is not None:
                break
            return _no_path(f"work limit {params.max_expansions} expansions reached", t0, len(expanded), np.array(expanded).reshape(-1, 2))
        # pop the best `batch` open nodes and expand them together (one vectorised pass)
        batch = []
        while heap and len(batch) < params.batch:
            _, _, _, nid = heapq.heappop(heap)
            if n_g[nid] + n_hv[nid] >= best_cost - 1e-9:
                continue  # cannot beat the incumbent
            k = key_of(n_i[nid], n_j[nid], n_h[nid])
            if k in closed:
                continue
            closed.add(k)
            batch.append(nid)
        if not batch:
            continue
        nb = len(batch)
        bi = np.array([n_i[x] for x in batch], dtype=np.int64)
        bj = np.array([n_j[x] for x in batch], dtype=np.int64)
        bh = np.array([n_h[x] for x in batch])
        bp = origin + grid * np.stack([bi, bj], axis=1).astype(float)
        expanded.extend(bp)

        # analytic connections; skipped where the grid distance around the zones is clearly
        # longer than the connection itself, so it must cross a zone (the grid distance exceeds
        # the true detour by at most 3 % plus a cell or two; 8.3 % is kept, the 8-connected bound:
        # a tighter one gave no speed and a longer path on one benchmark map)
        words_b, wprims, costs_b = [], [], []
        for q, nid in enumerate(batch):
            g, roll, h = n_g[nid], n_roll[nid], n_h[nid]
            if gdist is not None and gdist[n_i[nid], n_j[nid]] > 1.0833 * n_dub[nid] + 2.0 * grid:
                ws = []
            else:
                ws = [(c, w) for c, w in _words_by_cost(bp[q], h, goal, gh, R, roll, params) if g + c < best_cost - 1e-9]
            costs_b.append([c for c, _ in ws])
            ws = [w for _, w in ws]
            words_b.append(ws)
            wprims.append([_word_prims(bp[q], h, w, R) for w in ws])

        # successors of every node of the batch
        offs = [offsets[bin_of(n_h[x])] for x in batch]
        owner = np.repeat(np.arange(nb), [len(o) for o in offs])
        off = np.concatenate(offs)
        ii, jj = bi[owner] + off[:, 0], bj[owner] + off[:, 1]
        inb = (ii >= 0) & (ii < ni) & (jj >= 0) & (jj < nj)
        ii, jj, owner = ii[inb], jj[inb], owner[inb]
        p1 = origin + grid * np.stack([ii, jj], axis=1).astype(float)
        h0 = bh[owner]
        rho, _, sweep, length, straight = geo.tangent_arcs(bp[owner], h0, p1)
        ok = _feasible(rho, sweep, length, straight, R, params.max_sweep_rad)
        h1 = h0 + sweep
        b1 = (geo.mod2pi(h1) // binw).astype(np.int64) % bins
        keys = ((ii * nj + jj) * bins + b1).tolist()
        ok &= np.fromiter((kk not in closed for kk in keys), dtype=bool, count=len(keys))
        idx = np.nonzero(ok)[0]
        # one stage-1 pass over all successor arcs and all analytic connections
        S = np.stack([bp[owner[idx], 0], bp[owner[idx], 1], h0[idx],
                      np.where(straight[idx], 0.0, rho[idx]), length[idx]], axis=1)
        flat = [p for wp in wprims for w in wp for p in w]
        P = np.vstack([S, np.array(flat, dtype=float).reshape(-1, 5)])
        if len(P) == 0:
            continue
        ns = len(idx)
        wlen = [len(w) for wp in wprims for w in wp]
        group = np.concatenate([np.arange(ns), ns + np.repeat(np.arange(len(wlen)), wlen)]).astype(np.int64)
        bad, und = checker.coarse(P, group)
        # one refine for everything stage 1 left open (words past a node's first clear one are
        # checked along: the same plans, simpler; measured no faster or slower)
        clear = ~bad
        u = np.nonzero(und)[0]
        if len(u):
            clear[u] = checker.refine(P[u])
        start_k = ns
        for q, nid in enumerate(batch):
            found = False
            for k, w in enumerate(wprims[q]):
                sl = slice(start_k, start_k + len(w))
                start_k += len(w)
                if found or not w:
                    continue
                if clear[sl].all():
                    c = n_g[nid] + costs_b[q][k]
                    if c < best_cost - 1e-9:
                        if solution is None:
                            first_found = len(expanded)
                        best_cost, solution = c, (nid, words_b[q][k])
                        if nid == 0 and _word_length(words_b[q][k]) <= shortest_from_start + 1e-9:
                            # the shortest path of all is clear: nothing is shorter, and a
                            # cheaper one could only save bank changes, so it is not polished
                            polish_left = 0
                    found = True
        if solution is not None:
            polish_left -= nb
            if polish_left < 0:
                break
        if ns == 0:
            continue
        ok[idx] = clear[:ns]
        if not ok.any():
            continue
        sel = np.nonzero(ok)[0]
        own = owner[sel]
        roll0 = np.array([n_roll[x] for x in batch])[own]
        g0 = np.array([n_g[x] for x in batch])[own]
        roll1 = np.where(straight[sel], 0.0, np.arctan(V * V / (G_MPS2 * np.where(straight[sel], 1.0, rho[sel]))))
        g1 = g0 + length[sel] + kphi * np.abs(roll1 - roll0)
        hh = _heuristic(params.heuristic, p1[sel], h1[sel], roll1, goal, gh, params)
        hblind = hh
        if gdist is None and params.obstacle_aware and params.heuristic != "thesis":
            gdist = grid_distance_to_goal(free, origin, grid, goal)
            # cut-off lattice points stay searchable (the grid is coarser than the real gaps), last
            gdist = np.where(np.isfinite(gdist), gdist, 10.0 * float(np.hypot(*(ext[1] - ext[0]))))
        if gdist is not None:
            hh = np.maximum(hh, gdist[ii[sel], jj[sel]])
        f1 = (g1 + params.heuristic_weight * hh).tolist()
        g1l, hhl, hbl, r1l = g1.tolist(), hh.tolist(), hblind.tolist(), roll1.tolist()
        iil, jjl, h1l = ii[sel].tolist(), jj[sel].tolist(), h1[sel].tolist()
        stl, rhol, swl, lnl = straight[sel].tolist(), rho[sel].tolist(), sweep[sel].tolist(), length[sel].tolist()
        parl = [batch[q] for q in own.tolist()]
        for m, s_ in enumerate(sel.tolist()):
            kk = keys[s_]
            gm = g1l[m]
            if gm >= best_g.get(kk, math.inf) or gm + hhl[m] >= best_cost - 1e-9:
                continue
            best_g[kk] = gm
            n_i.append(iil[m])
            n_j.append(jjl[m])
            n_h.append(h1l[m])
            n_roll.append(r1l[m])
            n_g.append(gm)
            n_parent.append(parl[m])
            n_hv.append(hhl[m])
            n_dub.append(hbl[m])
            n_seg.append((stl[m], rhol[m], swl[m], lnl[m]))
            heapq.heappush(heap, (f1[m], -gm, seq, len(n_i) - 1))  # ties: deeper first
            seq += 1

    expanded_arr = np.array(expanded).reshape(-1, 2)
    if solution is None:
        return _no_path(f"no collision-free flyable path: search exhausted after {len(expanded)} expansions", t0, len(expanded), expanded_arr)

    # back-track the lattice part, rebuilding each segment from its parent's exact pose
    nid, word = solution
    p_sol = origin + grid * np.array([n_i[nid], n_j[nid]], dtype=float)
    tail = _pieces_to_segments(p_sol, n_h[nid], word, R, V, end_ne_m=goal, end_heading=gh)
    chain = []
    while n_parent[nid] >= 0:
        chain.append(nid)
        nid = n_parent[nid]
    segs = []
    for c in reversed(chain):
        par = n_parent[c]
        pp = origin + grid * np.array([n_i[par], n_j[par]], dtype=float)
        st, rho, sweep, length = n_seg[c]
        pend = origin + grid * np.array([n_i[c], n_j[c]], dtype=float)
        if st:
            segs.append(line_segment(pp, n_h[par], length, end_ne_m=pend))
        else:
            sg = arc_segment(pp, n_h[par], rho, sweep, V, end_ne_m=pend)
            segs.append(Segment(sg.kind, sg.start_ne_m, sg.end_ne_m, sg.start_heading_rad, geo.wrap_angle(n_h[c]), sg.center_ne_m, sg.radius_m, sg.length_m, sg.roll_rad))
    segs.extend(tail)
    start_pose = Pose2D(p_start, geo.wrap_angle(start.heading_rad), float(start.roll_rad))
    if params.shortcut and chain:  # a lone analytic connection is already the cheapest clear word
        segs = shortcut(segs, start_pose, goal, gh, checker, params)
    return dataclasses.replace(_finish(segs, start_pose, goal, gh, params, t0, len(expanded), expanded_arr, "modified"), first_path_expansions=first_found)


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
    Keeps G1 (the poses are exact) and every radius >= R_m.

    From each pose: first the farthest chains (up to shortcut_tries of them, down to the goal),
    then, if none was clear, chains growing from the next-but-one pose until two in a row fail
    (the weaving of lattice arcs is local); the longest clear and cheaper one is taken."""
    R, V, kphi = params.min_turn_radius_m, params.airspeed_mps, params.k_phi_m_per_rad
    out = []
    i, n = 0, len(segs)
    while i < n:
        if out:
            p_i, h_i, r_in = out[-1].end_ne_m, out[-1].end_heading_rad, out[-1].roll_rad
        else:
            p_i, h_i, r_in = start.pos_ne_m, start.heading_rad, start.roll_rad
        js = np.arange(n, i + 1, -1)  # replace segs[i:j], at least two of them
        lb = {}
        if len(js):
            ends = np.array([segs[j - 1].end_ne_m for j in js])
            ehead = np.array([segs[j - 1].end_heading_rad for j in js])
            lbs = geo.dubins_lengths(np.broadcast_to(p_i, ends.shape), np.full(len(js), h_i), ends, ehead, R)
            if goal_heading is None:
                lbs[0] = geo.point_lengths_lower_bound(p_i[None], np.array([h_i]), goal, R)[0]
            lb = dict(zip(js.tolist(), lbs.tolist()))

        def attempt(j):
            """(tried, replacement segments or None) for the chain segs[i:j]."""
            chain = segs[i:j]
            r_out = segs[j].roll_rad if j < n else None
            c_chain = path_cost(chain, r_in, kphi) + (kphi * abs(r_out - chain[-1].roll_rad) if r_out is not None else 0.0)
            if lb[j] >= c_chain - 1e-6:
                return False, None
            pj = segs[j - 1].end_ne_m
            hj = None if (j == n and goal_heading is None) else segs[j - 1].end_heading_rad
            cands = []
            for w in _word_pieces(p_i, h_i, pj, hj, R):
                c_new = _word_cost(w, r_in, r_out, params, R)
                if c_new < c_chain - 1e-6:
                    cands.append((c_new, len(cands), w))
            if not cands:
                return False, None
            cands.sort()
            k_ok = checker.words_clear([_word_prims(p_i, h_i, c[2], R) for c in cands])
            if k_ok < 0:
                return True, None
            return True, _pieces_to_segments(p_i, h_i, cands[k_ok][2], R, V, end_ne_m=pj, end_heading=hj)

        best = None
        tries = 0
        for j in js.tolist():
            tried, rep = attempt(j)
            tries += tried
            if rep is not None:
                best = (j, rep)
                break
            if tries >= params.shortcut_tries:
                break
        if best is None and len(js):
            misses = 0
            for j in range(i + 2, int(js[0]) + 1):
                tried, rep = attempt(j)
                if rep is not None:
                    best, misses = (j, rep), 0
                elif tried:
                    misses += 1
                    if misses >= 2:
                        break
        if best is not None:
            out.extend(best[1])
            i = best[0]
        else:
            out.append(segs[i])
            i += 1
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
        return _no_path(f"internal: path ends {miss:.3g} m from the goal (tolerance {params.goal_tolerance_m:g} m)", t0, expansions, expanded, planner)
    wps = []
    g, roll = 0.0, start.roll_rad
    poses = [(start.pos_ne_m, start.heading_rad, start.roll_rad, None)] + [(s.end_ne_m, s.end_heading_rad, s.roll_rad, s.center_ne_m) for s in segs]
    pts = np.array([p[0] for p in poses])
    hd = np.array([p[1] for p in poses])
    rl = np.array([p[2] for p in poses])
    hh = _heuristic(params.heuristic, pts, hd, rl, goal, goal_heading, params)
    for k, (p, h, r, c) in enumerate(poses):
        if k > 0:
            s = segs[k - 1]
            g += s.length_m + kphi * abs(s.roll_rad - roll)
            roll = s.roll_rad
        wps.append(Waypoint(np.asarray(p, dtype=float).copy(), float(h), float(r), None if c is None else np.asarray(c).copy(), float(g), float(hh[k]) if k < len(poses) - 1 else 0.0))
    length = float(sum(s.length_m for s in segs))
    return PlanResult("ok", None, planner, time.perf_counter() - t0, expansions, length, path_cost(segs, start.roll_rad, kphi), tuple(segs), tuple(wps), expanded)
