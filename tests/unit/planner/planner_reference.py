"""The planner's searches as they were before they were compiled: numpy stages of the clearance
check, the scipy grid distance, the Python search loop (planner/astar.py at the commit before
planner/kernels.py) and the Python standard A* (planner/standard.py). Kept here as the oracle that tests/unit/planner/test_kernels.py holds the
compiled search equal to, step for step; not used by the package."""

from __future__ import annotations

import dataclasses
import heapq
import math
import time

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from skyscout.planner import geometry as geo
from skyscout.planner.astar import (
    G_MPS2,
    _feasible,
    _finish,
    _heuristic,
    _no_path,
    _pieces_to_segments,
    _Setup,
    _setup,
    _word_length,
    _shortest_words,
    _word_pieces,
    _word_cost,
    _corridor,
    shortcut,
    successor_offsets,
)
from skyscout.planner.map import Inflated, NoFlyMap
from skyscout.planner.standard import unflyable_corners
from skyscout.planner.astar import endpoint_problems, start_lattice
from skyscout.planner.path import PlannerParams, PlanResult, Pose2D, Waypoint, Segment, arc_segment, line_segment


class ReferenceChecker:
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


def grid_distance_reference(free: np.ndarray, origin, grid_m: float, goal) -> np.ndarray:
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


def plan_reference(world: NoFlyMap, start: Pose2D, goal_ne_m, goal_heading_rad: float | None, params: PlannerParams) -> PlanResult:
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
    first = _plan_once_reference(start, params, t0, su)
    if first.status != "ok" or not params.alternative_route or first.expansions <= 1:
        return first
    # no polish: it refines within one side, and the second search only has to show the other
    # side's route (measured: the same lengths on the benchmark, less time)
    p2 = dataclasses.replace(params, polish_expansions=0)
    if params.max_expansions is not None:  # the work limit holds for both searches together
        if first.expansions >= params.max_expansions:
            return first
        p2 = dataclasses.replace(p2, max_expansions=params.max_expansions - first.expansions)
    second = _plan_once_reference(start, p2, t0, su, avoid=first)
    best = second if second.status == "ok" and second.cost < first.cost - 1e-9 else first
    expanded = first.expanded_ne_m if second.expanded_ne_m is None else np.vstack([first.expanded_ne_m, second.expanded_ne_m])
    return dataclasses.replace(best, plan_time_s=time.perf_counter() - t0, expansions=first.expansions + second.expansions, expanded_ne_m=expanded)


def _plan_once_reference(start: Pose2D, params: PlannerParams, t0: float, su: _Setup, avoid: PlanResult | None = None) -> PlanResult:
    """One search (see plan). avoid: a plan whose corridor the grid distance closes; the search
    is then skipped (no_path) unless that grid distance at the start is below avoid's cost, and
    gets at most 1.5 times the expansions avoid's search took to its first path (measured on
    the benchmark: every cheaper other side was found within it; the searches that took longer
    found nothing cheaper)."""
    p_start, goal, gh, infl = su.p_start, su.goal, su.goal_heading, su.infl
    i_lo, j_lo, ni, nj, origin, free, checker = su.i_lo, su.j_lo, su.ni, su.nj, su.origin, su.free, ReferenceChecker(su.infl, su.origin, params.grid_m, su.ni, su.nj, su.free)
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
        gdist = grid_distance_reference(closed_field, origin, grid, goal)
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
            gdist = grid_distance_reference(free, origin, grid, goal)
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
        segs = shortcut(segs, start_pose, goal, gh, su.checker, params)  # the shortcut is tested on its own
    return dataclasses.replace(_finish(segs, start_pose, goal, gh, params, t0, len(expanded), expanded_arr, "modified"), first_path_expansions=first_found)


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


def _words_by_cost(p, h, goal, goal_heading, radius_m, roll_rad, params):
    """[(eq. 3.10 cost [m] from roll_rad, pieces)] of the analytic connections, cheapest first
    (stable: equal costs keep the shortest-first order)."""
    words = _shortest_words(p, h, goal, goal_heading, radius_m)
    out = [(_word_cost(w, roll_rad, None, params, radius_m), w) for w in words]
    out.sort(key=lambda cw: cw[0])
    return out


_MOVES = np.array([[1, 0], [1, 1], [0, 1], [-1, 1], [-1, 0], [-1, -1], [0, -1], [1, -1]], dtype=np.int64)


def plan_standard_reference(world: NoFlyMap, start: Pose2D, goal_ne_m, params: PlannerParams) -> PlanResult:
    """8-connected A* from the start position to the goal position (headings ignored).

    world: no-fly map (inflated by params.margin_m); start: pose [m, rad]; goal (2,) [m]. Moves
    cost their length; the heuristic is the straight-line distance. The goal joins from any
    lattice node within one diagonal cell by a clear straight leg. (The Python search.)"""
    t0 = time.perf_counter()

    def fail(reason, exp=0, expanded=None):
        return PlanResult("no_path", reason, "standard", time.perf_counter() - t0, exp, 0.0, 0.0, (), (), expanded)

    probs = [f"{k}: {r}" for k, r in params.problems() + world.problems()]
    p_start = np.asarray(start.pos_ne_m, dtype=float).reshape(2)
    goal = np.asarray(goal_ne_m, dtype=float).reshape(2)
    if not probs:
        probs = endpoint_problems(world, p_start, goal, params.margin_m)
    if probs:
        return fail("; ".join(probs))
    infl = Inflated.build(world, params.margin_m)
    grid = params.grid_m
    origin, i_lo, j_lo, ni, nj, cells = start_lattice(p_start, infl.extent_ne_m, grid)
    free = (infl.free_distance(cells) >= 0).reshape(ni, nj)

    goal_id = ni * nj
    s_id = (-i_lo) * nj + (-j_lo)
    gbest = {s_id: 0.0}
    parent = {s_id: -1}
    heap = [(float(np.hypot(*(goal - p_start))), 0.0, 0, s_id)]
    closed = set()
    expanded = []
    seq = 1
    found = False
    while heap:
        if time.perf_counter() - t0 > params.time_limit_s:
            return fail(f"time limit {params.time_limit_s:g} s reached after {len(expanded)} expansions", len(expanded), np.array(expanded).reshape(-1, 2))
        _, _, _, nid = heapq.heappop(heap)
        if nid in closed:
            continue
        closed.add(nid)
        if nid == goal_id:
            found = True
            break
        i, j = divmod(nid, nj)
        p0 = origin + grid * np.array([i, j], dtype=float)
        expanded.append(p0)
        g = gbest[nid]
        ii, jj = i + _MOVES[:, 0], j + _MOVES[:, 1]
        inb = (ii >= 0) & (ii < ni) & (jj >= 0) & (jj < nj)
        ii, jj = ii[inb], jj[inb]
        inb = free[ii, jj]
        ii, jj = ii[inb], jj[inb]
        ids = ii * nj + jj
        keep = np.array([x not in closed for x in ids.tolist()], dtype=bool)
        ii, jj, ids = ii[keep], jj[keep], ids[keep]
        p1 = origin + grid * np.stack([ii, jj], axis=1).astype(float)
        cand = [(ids, p1)]
        if np.hypot(*(goal - p0)) <= grid * math.sqrt(2.0) + 1e-9:
            cand.append((np.array([goal_id]), goal[None]))
        for cid, cp in cand:
            if len(cid) == 0:
                continue
            ok = infl.lines_clear(np.repeat(p0[None], len(cid), axis=0), cp)
            step = np.hypot(cp[:, 0] - p0[0], cp[:, 1] - p0[1])
            for m in np.nonzero(ok)[0].tolist():
                c = int(cid[m])
                gn = g + float(step[m])
                if gn >= gbest.get(c, math.inf):
                    continue
                gbest[c] = gn
                parent[c] = nid
                hn = float(np.hypot(*(goal - cp[m])))
                heapq.heappush(heap, (gn + hn, -gn, seq, c))
                seq += 1
    expanded_arr = np.array(expanded).reshape(-1, 2)
    if not found:
        return fail(f"no collision-free grid path: search exhausted after {len(expanded)} expansions", len(expanded), expanded_arr)

    chain = []
    nid = goal_id
    while nid >= 0:
        chain.append(nid)
        nid = parent[nid]
    pts = []
    for c in reversed(chain):
        if c == goal_id:
            pts.append(goal.copy())
        else:
            i, j = divmod(c, nj)
            pts.append(origin + grid * np.array([i, j], dtype=float))
    pts = np.array(pts)
    # merge collinear moves into legs
    keep = [0]
    for v in range(1, len(pts) - 1):
        a, b = pts[v] - pts[keep[-1]], pts[v + 1] - pts[v]
        if abs(a[0] * b[1] - a[1] * b[0]) > 1e-9 * max(1.0, np.hypot(*a) * np.hypot(*b)) or a @ b <= 0:
            keep.append(v)
    keep.append(len(pts) - 1)
    pts = pts[keep]
    segs = []
    for a, b in zip(pts[:-1], pts[1:]):
        d = b - a
        segs.append(line_segment(a, math.atan2(d[1], d[0]), float(np.hypot(*d)), end_ne_m=b))
    wps, g = [], 0.0
    total = float(sum(s.length_m for s in segs))
    wps.append(Waypoint(pts[0].copy(), geo.wrap_angle(start.heading_rad), 0.0, None, 0.0, float(np.hypot(*(goal - pts[0])))))
    for s in segs:
        g += s.length_m
        wps.append(Waypoint(s.end_ne_m.copy(), s.end_heading_rad, 0.0, None, g, float(np.hypot(*(goal - s.end_ne_m)))))
    bad = unflyable_corners(pts, geo.wrap_angle(start.heading_rad), params.min_turn_radius_m, infl)
    return PlanResult("ok", None, "standard", time.perf_counter() - t0, len(expanded), total, total, tuple(segs), tuple(wps), expanded_arr, bad)
