"""Compiled inner loops of the modified A* (numba): clearance of path pieces, Dubins words,
lattice successors, the Dubins heuristic, the search itself and the 8-connected baseline.

Conventions as planner/geometry.py: (north, east) [m], heading clockwise from north [rad], signed
radius + = right turn. A prim is a row (n0, e0, h0, rho, L): start [m], heading [rad], signed radius
[m] (0 for a line), length [m]. The map travels as one map.Zones, the lattice field as one Lattice;
the search takes its settings and returns its result as the named tuples below.

Why compiled: the search expands a few hundred nodes of 6-9 successors and 6 analytic words
each; as numpy calls every step paid ~50 us of call overhead for a few microseconds of
arithmetic. These loops do the same arithmetic once per element and stop at the first blocked
sample. Each kernel is its own oracle: its uncompiled form (kernel.py_func, the same source run
by Python) is what tests/unit/planner/test_kernels.py holds it equal to, bit for bit.

The first call compiles (once per machine: cache=True keeps the machine code beside this file);
planner.kernels.warm_up() does it ahead of a timed run. inline="always" is numba's inlining of its
own IR: each call site of an inlined function is a whole copy of it in its caller, compiled again.
So the clearance check has one call site in the search loop and one in a candidate's check (a loop
over its pieces), not three each: nine copies made the compile 3.3 minutes.
"""

from __future__ import annotations

import math
import time
from types import FunctionType
from typing import NamedTuple

import numpy as np
from numba import njit, objmode

from skyscout.planner import geometry as geo
from skyscout.planner.map import Zones
from skyscout.planner.path import arc_angles

__all__ = ["Zones", "Lattice", "Turn", "Goal", "Successors", "SearchSettings", "Nodes", "SearchResult", "WordResult",
           "GridResult", "clearance_point", "first_inside", "least_clearance", "check_prims", "exact_prims",
           "free_field", "dubins_lengths", "dubins_lengths_between", "point_lengths_lower_bound", "shortest_words",
           "grid_distance", "corridor_mask", "cheaper_clear_word", "ShortcutPlan", "shortcut_plan", "StartMemo",
           "new_start_memo", "search", "grid_astar", "warm_up"]

TWO_PI = 2.0 * math.pi
STRAIGHT_REL = 1e-9  # as planner.geometry.STRAIGHT_REL

# prim status from check_prims
CLEAR, BLOCKED, UNDECIDED = 0, 1, 2
SPARSE = 4  # check_prims' first pass on long prims looks at every SPARSE-th stage-1 sample


class Lattice(NamedTuple):
    """The lattice and its free-distance field, as the clearance stages 1 and 2 read it."""
    origin_ne_m: np.ndarray  # (2,) position of cell (0, 0)
    grid_m: float  # spacing
    free_m: np.ndarray  # (ni, nj) min(clearance - margin, extent distance), capped (astar._setup)
    fine_m: float  # stage-2 sample spacing


@njit(cache=True, nogil=True)
def _mod2pi(a):
    return a % TWO_PI


@njit(cache=True, nogil=True)
def _seg_dist(pn, pe, an, ae, bn, be):
    """Distance [m] from point p to segment a-b."""
    abn, abe = bn - an, be - ae
    den = abn * abn + abe * abe
    t = 0.0
    if den > 0.0:
        t = ((pn - an) * abn + (pe - ae) * abe) / den
        if t < 0.0:
            t = 0.0
        elif t > 1.0:
            t = 1.0
    dn, de = pn - an - t * abn, pe - ae - t * abe
    return math.sqrt(dn * dn + de * de)


@njit(cache=True, nogil=True, inline="always")
def clearance_point(qn, qe, reach_m, zones):
    """Signed distance [m] from q to the union of the raw zones (negative inside; the zones'
    margin is not applied), exact where < reach_m: a polygon whose bounding circle lies reach_m
    or more away is not evaluated (+inf when no zone is evaluated). Inflated.signed_clearance for
    one point; with reach_m = inf, every zone."""
    _, _, edge_a, edge_b, poly_start, poly_center, poly_radius, circ_center, circ_radius = zones
    c = math.inf
    npoly = poly_start.shape[0]
    ne = edge_a.shape[0]
    for k in range(npoly):
        dc = math.hypot(qn - poly_center[k, 0], qe - poly_center[k, 1])
        if dc - poly_radius[k] >= reach_m:
            continue  # every edge is >= reach_m away
        s = poly_start[k]
        e = poly_start[k + 1] if k + 1 < npoly else ne
        dmin = math.inf
        inside = False
        for i in range(s, e):
            an, ae, bn, be = edge_a[i, 0], edge_a[i, 1], edge_b[i, 0], edge_b[i, 1]
            d = _seg_dist(qn, qe, an, ae, bn, be)
            if d < dmin:
                dmin = d
            if (ae > qe) != (be > qe):  # even-odd crossing (as Inflated._inside_polygons)
                den = be - ae
                xint = an + (qe - ae) * (bn - an) / (den if den != 0.0 else 1.0)
                if qn < xint:
                    inside = not inside
        v = -dmin if inside else dmin
        if v < c:
            c = v
    for k in range(circ_radius.shape[0]):
        v = math.hypot(qn - circ_center[k, 0], qe - circ_center[k, 1]) - circ_radius[k]
        if v < c:
            c = v
    return c


@njit(cache=True, nogil=True, inline="always")
def free_distance_point(qn, qe, cap_m, zones):
    """min(clearance - margin, extent distance) [m] at q, exact where < cap_m, else >= cap_m
    (Inflated.free_distance_near for one point). The margin comes off the least clearance, which
    rounds as taking it off each zone's (rounding is monotone)."""
    extent, margin_m = zones[0], zones[1]
    f = min(qn - extent[0, 0], extent[1, 0] - qn, qe - extent[0, 1], extent[1, 1] - qe, cap_m)
    v = clearance_point(qn, qe, margin_m + cap_m, zones) - margin_m
    return v if v < f else f


@njit(cache=True, nogil=True)
def first_inside(pn, pe, ref, slack_m, zones):
    """Index of the first point (pn[i], pe[i]) [m] inside a raw zone (clearance_point < 0), or -1.
    ref (north, east, clearance, valid flag) is the last point evaluated, read and updated: the
    clearance is 1-Lipschitz in position, so a point nearer to it than its clearance less slack_m
    is outside every zone and is not evaluated (a NaN distance fails that test and is evaluated)."""
    for i in range(pn.shape[0]):
        qn, qe = pn[i], pe[i]
        if ref[3] != 0.0 and math.hypot(qn - ref[0], qe - ref[1]) < ref[2] - slack_m:
            continue
        c = clearance_point(qn, qe, math.inf, zones)
        if c < 0.0:
            return i
        ref[0], ref[1], ref[2], ref[3] = qn, qe, c, 1.0
    return -1


@njit(cache=True, nogil=True)
def least_clearance(pn, pe, slack_m, zones):
    """min over the points (pn[i], pe[i]) [m] of clearance_point (+inf for none; NaN when a point
    is not finite), evaluating only the points that may hold it: the clearance is 1-Lipschitz, so
    a point whose bound from the last point evaluated (its clearance less their distance) exceeds
    the least found by more than slack_m is skipped."""
    best = math.inf
    rn = re = rc = 0.0
    have = False
    for i in range(pn.shape[0]):
        qn, qe = pn[i], pe[i]
        if not (math.isfinite(qn) and math.isfinite(qe)):
            return math.nan
        if have and rc - math.hypot(qn - rn, qe - re) > best + slack_m:
            continue
        c = clearance_point(qn, qe, math.inf, zones)
        if c < best:
            best = c
        rn, re, rc, have = qn, qe, c, True
    return best


@njit(cache=True, nogil=True)
def _sample(n0, e0, h0, inv_rho, u):
    """Point after arc length u along a prim: the chord u sinc(u k / 2) along h0 + u k / 2."""
    half = 0.5 * u * inv_rho
    chord = u if half == 0.0 else u * math.sin(half) / half
    ang = h0 + half
    return n0 + chord * math.cos(ang), e0 + chord * math.sin(ang)


@njit(cache=True, nogil=True, inline="always")
def _sample_on(n0, e0, h0, ch, sh, inv_rho, u):
    """_sample, with cos and sin of h0 (ch, sh) given: on a line (inv_rho 0) the same numbers
    without the trigonometry of every sample (the chord is u along h0 + 0)."""
    if inv_rho == 0.0:
        return n0 + u * ch, e0 + u * sh
    return _sample(n0, e0, h0, inv_rho, u)


TIE_M = 1e-9  # [m] a lattice bound within this of its threshold is recomputed with hypot


@njit(cache=True, nogil=True, inline="always")
def _gap(grid_m, dx, dy):
    """grid_m * |(dx, dy)| [m] by a square root (hypot's careful scaling is not needed for
    offsets below a few cells; the callers redo near ties with hypot, so every verdict is
    hypot's)."""
    return grid_m * math.sqrt(dx * dx + dy * dy)


@njit(cache=True, nogil=True, inline="always")
def _sparse_blocked(n0, e0, h0, rho, L, origin, grid_m, free):
    """check_prims' first pass on one prim: every SPARSE-th stage-1 sample of a long prim
    (>= 4 SPARSE samples); True when one proves it blocked."""
    ni, nj = free.shape
    ds = 0.5 * grid_m
    ns = max(1, int(math.ceil(L / ds))) + 1
    if ns < 4 * SPARSE:
        return False
    inv = 0.0 if rho == 0.0 else 1.0 / rho
    ch, sh = math.cos(h0), math.sin(h0)
    step = L / (ns - 1)
    for s in range(SPARSE // 2, ns, SPARSE):
        qn, qe = _sample_on(n0, e0, h0, ch, sh, inv, s * step)
        ri = (qn - origin[0]) / grid_m
        rj = (qe - origin[1]) / grid_m
        ii = min(max(int(np.rint(ri)), 0), ni - 1)
        jj = min(max(int(np.rint(rj)), 0), nj - 1)
        b = free[ii, jj] + _gap(grid_m, ri - ii, rj - jj)
        if abs(b) < TIE_M:
            b = free[ii, jj] + grid_m * math.hypot(ri - ii, rj - jj)
        if b < 0.0:
            return True
    return False


@njit(cache=True, nogil=True, inline="always")
def _staged_status(n0, e0, h0, rho, L, origin, grid_m, free, fine_m, zones, und):
    """CLEAR, BLOCKED or UNDECIDED for one prim by stages 1 and 2 (check_prims); und: scratch
    for the undecided stage-1 samples (replaced by a larger one when too short)."""
    ni, nj = free.shape
    ds = 0.5 * grid_m
    inv = 0.0 if rho == 0.0 else 1.0 / rho
    ch, sh = math.cos(h0), math.sin(h0)
    ns = max(1, int(math.ceil(L / ds))) + 1
    step = L / (ns - 1)
    if und.shape[0] < ns:
        und = np.empty(ns, dtype=np.int64)
    nu = 0  # stage-1 samples left undecided
    for s in range(ns):
        qn, qe = _sample_on(n0, e0, h0, ch, sh, inv, s * step)
        ri = (qn - origin[0]) / grid_m
        rj = (qe - origin[1]) / grid_m
        ii = min(max(int(np.rint(ri)), 0), ni - 1)
        jj = min(max(int(np.rint(rj)), 0), nj - 1)
        f = free[ii, jj]
        gap = _gap(grid_m, ri - ii, rj - jj)
        if abs(f + gap) < TIE_M or abs(f - gap - 0.5 * step) < TIE_M:
            gap = grid_m * math.hypot(ri - ii, rj - jj)
        if f + gap < 0.0:
            return BLOCKED
        if f - gap < 0.5 * step:
            und[nu] = s
            nu += 1
    # stage 1 proves clear the stretch within step / 2 of each decided sample; the stretches
    # round the undecided ones are sampled again every <= fine_m
    left = False
    for a in range(nu):
        u0 = max(0.0, (und[a] - 0.5) * step)
        u1 = min(L, (und[a] + 0.5) * step)
        nf = max(1, int(math.ceil((u1 - u0) / fine_m))) + 1
        fs = (u1 - u0) / (nf - 1)
        for t in range(nf):
            qn, qe = _sample_on(n0, e0, h0, ch, sh, inv, u0 + t * fs)
            f = free_distance_point(qn, qe, fine_m, zones)
            if f < 0.0:
                return BLOCKED
            if f < 0.5 * fs:
                left = True
    return UNDECIDED if left else CLEAR


@njit(cache=True, nogil=True)
def check_prims(P, group, lat, zones):
    """Status per prim (M,): CLEAR, BLOCKED or UNDECIDED (needs the analytic check).

    Stage 1: samples every <= grid/2 against the lattice free field (1-Lipschitz bounds); stage
    2, round the stage-1 samples it leaves open: samples every <= fine_m with the exact free
    distance. A sample with negative free distance proves a prim blocked; a sample whose free
    distance is >= half the sample spacing proves the stretch within half a spacing of it clear.
    group (M,): prims of one word share an id and are contiguous; once one of them is blocked
    all of them are (the caller asks whether the word is clear). First a sparse pass over the
    whole group that can only find it blocked (most analytic connections to the goal cross a
    zone somewhere: found at a quarter of the work), then each prim in full."""
    origin, grid_m, free, fine_m = lat
    m = P.shape[0]
    out = np.zeros(m, dtype=np.int8)
    und = np.empty(max(1, int(math.ceil(P[:, 4].max() / (0.5 * grid_m))) + 1) if m else 1, dtype=np.int64)
    k = 0
    while k < m:
        g = group[k]
        stop = k + 1
        while stop < m and group[stop] == g:
            stop += 1
        blocked = False
        for q in range(k, stop):
            if _sparse_blocked(P[q, 0], P[q, 1], P[q, 2], P[q, 3], P[q, 4], origin, grid_m, free):
                blocked = True
                break
        for q in range(k, stop):
            if blocked:
                break
            st = _staged_status(P[q, 0], P[q, 1], P[q, 2], P[q, 3], P[q, 4], origin, grid_m, free, fine_m, zones, und)
            if st == BLOCKED:
                blocked = True
            elif st == UNDECIDED:
                out[q] = UNDECIDED
        if blocked:
            for q in range(k, stop):
                out[q] = BLOCKED
        k = stop
    return out


@njit(cache=True, nogil=True)
def free_field(pts, cap_m, zones):
    """min(free distance, cap_m) [m] at points (N, 2) (Inflated.free_field)."""
    n = pts.shape[0]
    out = np.empty(n)
    for i in range(n):
        out[i] = free_distance_point(pts[i, 0], pts[i, 1], cap_m, zones)
    return out


# ------------------------------------------------------------------------------------------------
# Dubins paths
# ------------------------------------------------------------------------------------------------
_SIGNS = np.array([[1, 0, 1], [-1, 0, -1], [1, 0, -1], [-1, 0, 1], [1, -1, 1], [-1, 1, -1]], dtype=np.int64)


def _compiled_law(fn, **callees):
    """A law of planner.geometry, written there once in the numba subset, compiled: fn's own code
    over geometry's globals with the laws it calls (callees, by name) replaced by their compiled
    forms, so compiled calls compiled; geometry's fn itself stays uncompiled (its own use, the
    oracle). Cached beside geometry.py."""
    scope = dict(fn.__globals__)
    scope.update(callees)
    copy = FunctionType(fn.__code__, scope, fn.__name__, fn.__defaults__, fn.__closure__)
    copy.__qualname__ = fn.__qualname__
    return njit(cache=True, nogil=True)(copy)


# The Dubins law (planner.geometry.dubins_mod2pi, dubins_tpq, dubins_setup, dubins_shortest): the
# six words' pieces (t, p, q) into a (6, 3) array, NaN rows where a word does not exist.
_dubins_mod2pi = _compiled_law(geo.dubins_mod2pi)
dubins_tpq = _compiled_law(geo.dubins_tpq, dubins_mod2pi=_dubins_mod2pi)
_dubins_setup = _compiled_law(geo.dubins_setup, dubins_mod2pi=_dubins_mod2pi)
dubins_shortest = _compiled_law(geo.dubins_shortest, dubins_setup=_dubins_setup, dubins_tpq=dubins_tpq)


@njit(cache=True, nogil=True)
def shortest_words(p0, chi0, p1, chi1, radius_m):
    """The shortest Dubins word from each pose p0 (K, 2) [m], chi0 (K,) [rad] to pose p1 (K, 2),
    chi1 (K,) at radius_m [m]: turn signs (K, 3) int64 (+1 right, -1 left, 0 straight), piece lengths
    (K, 3) [m] (zero-length pieces kept) and whether a word exists (K,) bool. Of words equally long
    (their pieces' lengths in metres summed in order) the first of geometry's order, as
    geometry.dubins_words sorts them."""
    k = p0.shape[0]
    sign = np.zeros((k, 3), dtype=np.int64)
    lens = np.zeros((k, 3))
    ok = np.zeros(k, dtype=np.bool_)
    tpq = np.empty((6, 3))
    for i in range(k):
        alpha, beta, d = _dubins_setup(p0[i, 0], p0[i, 1], chi0[i], p1[i, 0], p1[i, 1], chi1[i], radius_m)
        dubins_tpq(alpha, beta, d, tpq)
        best, best_m = -1, math.inf
        for w in range(6):
            if np.isnan(tpq[w, 0]):
                continue
            total = tpq[w, 0] * radius_m + tpq[w, 1] * radius_m + tpq[w, 2] * radius_m
            if best < 0 or total < best_m:
                best, best_m = w, total
        if best >= 0:
            ok[i] = True
            for j in range(3):
                sign[i, j] = _SIGNS[best, j]
                lens[i, j] = tpq[best, j] * radius_m
    return sign, lens, ok


@njit(cache=True, nogil=True)
def _turn_then_straight(pn, pe, chi, gn, ge, radius_m, out):
    """Turn-then-straight pieces (geometry.turn_then_straight) into out (2, 3) as lengths
    [turn, straight, 0] for right then left; NaN rows where the goal is inside the circle."""
    out[:, :] = np.nan
    for w in range(2):
        s = 1.0 if w == 0 else -1.0
        rho = s * radius_m
        cn, ce = pn - rho * math.sin(chi), pe + rho * math.cos(chi)
        vn, ve = gn - cn, ge - ce
        dist = math.hypot(vn, ve)
        if dist < radius_m:
            continue
        tang = math.sqrt(max(dist * dist - radius_m * radius_m, 0.0))
        h = math.atan2(ve, vn) + math.atan2(rho, tang)
        turn = _mod2pi(h - chi) if s > 0 else _mod2pi(chi - h)
        if turn > TWO_PI - 1e-12:
            turn = 0.0
        out[w, 0], out[w, 1], out[w, 2] = turn * radius_m, tang, 0.0


@njit(cache=True, nogil=True)
def dubins_lengths(pts, chi, goal, goal_heading, radius_m):
    """Shortest Dubins length [m] from poses (K,) to the goal pose (geometry.dubins_lengths)."""
    out = np.empty(pts.shape[0])
    tpq = np.empty((6, 3))
    for i in range(pts.shape[0]):
        out[i] = dubins_shortest(pts[i, 0], pts[i, 1], chi[i], goal[0], goal[1], goal_heading, radius_m, tpq)
    return out


@njit(cache=True, nogil=True)
def dubins_lengths_between(p0, chi0, p1, chi1, radius_m):
    """Shortest Dubins length [m] from pose p0 (2,), chi0 to each pose p1 (K, 2), chi1 (K,)."""
    out = np.empty(p1.shape[0])
    tpq = np.empty((6, 3))
    for i in range(p1.shape[0]):
        out[i] = dubins_shortest(p0[0], p0[1], chi0, p1[i, 0], p1[i, 1], chi1[i], radius_m, tpq)
    return out


@njit(cache=True, nogil=True)
def point_lengths_lower_bound(pts, chi, goal, radius_m):
    """Admissible length [m] from poses (K,) to a point (geometry.point_lengths_lower_bound)."""
    k = pts.shape[0]
    out = np.empty(k)
    tts = np.empty((2, 3))
    for i in range(k):
        out[i] = _point_length_lower_bound(pts[i, 0], pts[i, 1], chi[i], goal[0], goal[1], radius_m, tts)
    return out


@njit(cache=True, nogil=True, inline="always")
def _point_length_lower_bound(pn, pe, chi, gn, ge, radius_m, tts):
    """point_lengths_lower_bound for one pose; tts (2, 3) scratch."""
    _turn_then_straight(pn, pe, chi, gn, ge, radius_m, tts)
    if np.isnan(tts[0, 0]) or np.isnan(tts[1, 0]):
        return math.hypot(gn - pn, ge - pe)
    return min(tts[0, 0] + tts[0, 1], tts[1, 0] + tts[1, 1])


# ------------------------------------------------------------------------------------------------
# Analytic clearance (stage 3): Inflated.lines_clear / arcs_clear for one piece
# ------------------------------------------------------------------------------------------------
@njit(cache=True, nogil=True)
def _in_arc(psi, phi0, dphi):
    """True where the radius-vector angle psi lies on the arc from phi0 sweeping dphi [rad]."""
    sgn = 1.0 if dphi >= 0 else -1.0
    return ((psi - phi0) * sgn) % TWO_PI <= abs(dphi) + 1e-12


@njit(cache=True, nogil=True)
def _point_arc_dist(pn, pe, cn, ce, r, phi0, dphi):
    vn, ve = pn - cn, pe - ce
    if _in_arc(math.atan2(ve, vn), phi0, dphi):
        return abs(math.hypot(vn, ve) - r)
    phi1 = phi0 + dphi
    d0 = math.hypot(pn - (cn + r * math.cos(phi0)), pe - (ce + r * math.sin(phi0)))
    d1 = math.hypot(pn - (cn + r * math.cos(phi1)), pe - (ce + r * math.sin(phi1)))
    return min(d0, d1)


@njit(cache=True, nogil=True)
def path_distances(pts, la, lb, ac, ar, ang, out):
    """out[k]: the distance [m] from point pts[k] (north, east) to the nearest of the lines la-lb
    and of the arcs (centre ac, radius ar > 0, start angle and signed sweep ang of the radius
    vector); NaN for a point with a NaN coordinate (distance_to_path's law)."""
    for k in range(pts.shape[0]):
        pn, pe = pts[k, 0], pts[k, 1]
        if math.isnan(pn) or math.isnan(pe):
            out[k] = math.nan
            continue
        best = math.inf
        for s in range(la.shape[0]):
            d = _seg_dist(pn, pe, la[s, 0], la[s, 1], lb[s, 0], lb[s, 1])
            if d < best:
                best = d
        for s in range(ac.shape[0]):
            d = _point_arc_dist(pn, pe, ac[s, 0], ac[s, 1], ar[s], ang[s, 0], ang[s, 1])
            if d < best:
                best = d
        out[k] = best


def distance_to_path(segments, pts_ne_m) -> np.ndarray:
    """Unsigned distance [m] from points (N, 2) to the nearest point of any segment; arcs exact
    (path_distances, compiled: a flight's cross-track error over every row)."""
    pts = np.ascontiguousarray(np.atleast_2d(np.asarray(pts_ne_m, dtype=float)))
    lines = [s for s in segments if s.kind == "line"]
    arcs = [s for s in segments if s.kind == "arc"]
    la = np.array([s.start_ne_m for s in lines], dtype=float).reshape(-1, 2)
    lb = np.array([s.end_ne_m for s in lines], dtype=float).reshape(-1, 2)
    ac = np.array([s.center_ne_m for s in arcs], dtype=float).reshape(-1, 2)
    ar = np.array([abs(s.radius_m) for s in arcs], dtype=float)
    ang = np.array([arc_angles(s) for s in arcs], dtype=float).reshape(-1, 2)
    out = np.empty(pts.shape[0])
    path_distances(pts, la, lb, ac, ar, ang, out)
    return out


@njit(cache=True, nogil=True)
def _orient(pn, pe, qn, qe, rn, re):
    return (qn - pn) * (re - pe) - (qe - pe) * (rn - pn)


@njit(cache=True, nogil=True)
def _on_seg(pn, pe, qn, qe, rn, re, o):
    return o == 0 and min(pn, qn) <= rn <= max(pn, qn) and min(pe, qe) <= re <= max(pe, qe)


@njit(cache=True, nogil=True)
def _seg_seg_dist(an, ae, bn, be, cn, ce, dn, de):
    """Distance [m] between segments a-b and c-d; 0 where they intersect."""
    o1, o2 = _orient(an, ae, bn, be, cn, ce), _orient(an, ae, bn, be, dn, de)
    o3, o4 = _orient(cn, ce, dn, de, an, ae), _orient(cn, ce, dn, de, bn, be)
    if (o1 * o2 < 0 and o3 * o4 < 0) or _on_seg(an, ae, bn, be, cn, ce, o1) or _on_seg(an, ae, bn, be, dn, de, o2) \
            or _on_seg(cn, ce, dn, de, an, ae, o3) or _on_seg(cn, ce, dn, de, bn, be, o4):
        return 0.0
    return min(min(_seg_dist(an, ae, cn, ce, dn, de), _seg_dist(bn, be, cn, ce, dn, de)),
               min(_seg_dist(cn, ce, an, ae, bn, be), _seg_dist(dn, de, an, ae, bn, be)))


@njit(cache=True, nogil=True)
def _arc_seg_dist(cn, ce, r, phi0, dphi, an, ae, bn, be):
    """Exact distance [m] between an arc and segment a-b (geometry.arc_segment_distance)."""
    phi1 = phi0 + dphi
    e0n, e0e = cn + r * math.cos(phi0), ce + r * math.sin(phi0)
    e1n, e1e = cn + r * math.cos(phi1), ce + r * math.sin(phi1)
    best = min(_seg_dist(e0n, e0e, an, ae, bn, be), _seg_dist(e1n, e1e, an, ae, bn, be))
    best = min(best, _point_arc_dist(an, ae, cn, ce, r, phi0, dphi))
    best = min(best, _point_arc_dist(bn, be, cn, ce, r, phi0, dphi))
    abn, abe = bn - an, be - ae
    ln = math.hypot(abn, abe)
    lns = ln if ln > 0 else 1.0
    un, ue = abn / lns, abe / lns
    nn, ne = -ue, un
    fn, fe = an - cn, ae - ce
    bq = fn * un + fe * ue
    cq = fn * fn + fe * fe - r * r
    disc = bq * bq - cq
    sq = math.sqrt(max(disc, 0.0))
    for k in range(2):
        sgn = -1.0 if k == 0 else 1.0
        t = -bq + sgn * sq
        pn, pe = fn + t * un, fe + t * ue
        if disc >= 0 and t >= 0 and t <= ln and _in_arc(math.atan2(pe, pn), phi0, dphi):
            best = 0.0
        qn, qe = cn + sgn * r * nn, ce + sgn * r * ne
        if _in_arc(math.atan2(sgn * ne, sgn * nn), phi0, dphi):
            tq = (qn - an) * un + (qe - ae) * ue
            if tq >= 0 and tq <= ln:
                best = min(best, abs((qn - an) * nn + (qe - ae) * ne))
    return best


@njit(cache=True, nogil=True)
def _inside_poly(qn, qe, edge_a, edge_b, s, e):
    inside = False
    for i in range(s, e):
        an, ae, bn, be = edge_a[i, 0], edge_a[i, 1], edge_b[i, 0], edge_b[i, 1]
        if (ae > qe) != (be > qe):
            den = be - ae
            xint = an + (qe - ae) * (bn - an) / (den if den != 0.0 else 1.0)
            if qn < xint:
                inside = not inside
    return inside


@njit(cache=True, nogil=True)
def exact_prim(n0, e0, h0, rho, L, zones):
    """Analytic clearance of one prim against the inflated zones and the extent (stage 3)."""
    if rho == 0.0:
        return exact_line(n0, e0, n0 + L * math.cos(h0), e0 + L * math.sin(h0), zones)
    return _exact_arc(n0, e0, h0, rho, L, zones)


@njit(cache=True, nogil=True)
def exact_line(n0, e0, n1, e1, zones):
    """Analytic clearance of the segment (n0, e0)-(n1, e1) [m] (Inflated.lines_clear)."""
    extent = zones.extent_ne_m
    for pn, pe in ((n0, e0), (n1, e1)):
        if not (pn >= extent[0, 0] and pn <= extent[1, 0] and pe >= extent[0, 1] and pe <= extent[1, 1]):
            return False
    return _exact_piece(n0, e0, n1, e1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, min(n0, n1), max(n0, n1), min(e0, e1),
                        max(e0, e1), zones)


@njit(cache=True, nogil=True)
def _exact_arc(n0, e0, h0, rho, L, zones):
    extent = zones.extent_ne_m
    cn, ce = n0 - rho * math.sin(h0), e0 + rho * math.cos(h0)
    r = abs(rho)
    phi0 = h0 - (1.0 if rho > 0 else -1.0) * (math.pi / 2)
    dphi = L / rho
    phi1 = phi0 + dphi
    an, bn = cn + r * math.cos(phi0), cn + r * math.cos(phi1)
    ae, be = ce + r * math.sin(phi0), ce + r * math.sin(phi1)
    lo_n, hi_n, lo_e, hi_e = min(an, bn), max(an, bn), min(ae, be), max(ae, be)
    if _in_arc(0.0, phi0, dphi):
        hi_n = max(hi_n, cn + r)
    if _in_arc(math.pi, phi0, dphi):
        lo_n = min(lo_n, cn - r)
    if _in_arc(math.pi / 2, phi0, dphi):
        hi_e = max(hi_e, ce + r)
    if _in_arc(-math.pi / 2, phi0, dphi):
        lo_e = min(lo_e, ce - r)
    if not (lo_n >= extent[0, 0] and lo_e >= extent[0, 1] and hi_n <= extent[1, 0] and hi_e <= extent[1, 1]):
        return False
    return _exact_piece(n0, e0, 0.0, 0.0, rho, cn, ce, r, phi0, dphi, lo_n, hi_n, lo_e, hi_e, zones)


@njit(cache=True, nogil=True)
def _exact_piece(n0, e0, n1, e1, rho, cn, ce, r, phi0, dphi, lo_n, hi_n, lo_e, hi_e, zones):
    """The zone part of the analytic check of a line (rho 0: n0, e0 to n1, e1) or an arc (centre,
    radius, start angle, sweep), with its bounding box lo..hi [m]."""
    extent, margin_m, edge_a, edge_b, poly_start, poly_center, poly_radius, circ_center, circ_radius = zones
    npoly = poly_start.shape[0]
    ne = edge_a.shape[0]
    mid_n, mid_e = 0.5 * (lo_n + hi_n), 0.5 * (lo_e + hi_e)
    half_n, half_e = 0.5 * (hi_n - lo_n), 0.5 * (hi_e - lo_e)
    for k in range(npoly):
        gap = math.hypot(max(abs(poly_center[k, 0] - mid_n) - half_n, 0.0),
                         max(abs(poly_center[k, 1] - mid_e) - half_e, 0.0)) - poly_radius[k]
        if not gap < margin_m:
            continue  # too far to matter
        s = poly_start[k]
        e = poly_start[k + 1] if k + 1 < npoly else ne
        for i in range(s, e):
            if rho == 0.0:
                d = _seg_seg_dist(n0, e0, n1, e1, edge_a[i, 0], edge_a[i, 1], edge_b[i, 0], edge_b[i, 1])
            else:
                d = _arc_seg_dist(cn, ce, r, phi0, dphi, edge_a[i, 0], edge_a[i, 1], edge_b[i, 0], edge_b[i, 1])
            if not d >= margin_m:
                return False
        if _inside_poly(n0, e0, edge_a, edge_b, s, e):
            return False
    for k in range(circ_radius.shape[0]):
        gap = math.hypot(max(abs(circ_center[k, 0] - mid_n) - half_n, 0.0),
                         max(abs(circ_center[k, 1] - mid_e) - half_e, 0.0)) - circ_radius[k]
        if not gap < margin_m:
            continue
        if rho == 0.0:
            d = _seg_dist(circ_center[k, 0], circ_center[k, 1], n0, e0, n1, e1)
        else:
            d = _point_arc_dist(circ_center[k, 0], circ_center[k, 1], cn, ce, r, phi0, dphi)
        if not d - circ_radius[k] >= margin_m:
            return False
    return True


@njit(cache=True, nogil=True)
def exact_prims(P, zones):
    """Clear (M,) of prims (M, 5) by the analytic check alone."""
    out = np.empty(P.shape[0], dtype=np.bool_)
    for q in range(P.shape[0]):
        out[q] = exact_prim(P[q, 0], P[q, 1], P[q, 2], P[q, 3], P[q, 4], zones)
    return out


# ------------------------------------------------------------------------------------------------
# Obstacle-aware grid distance (astar.grid_distance_to_goal)
# ------------------------------------------------------------------------------------------------
_MOVES = np.array([[1, 0], [0, 1], [1, 1], [1, -1], [2, 1], [1, 2], [2, -1], [1, -2],
                   [-1, 0], [0, -1], [-1, -1], [-1, 1], [-2, -1], [-1, -2], [-2, 1], [-1, 2]], dtype=np.int64)


@njit(cache=True, nogil=True)
def _sift_up(heap, pos, dist, i):
    """Move heap entry i (a node; its key is dist[node]) up to its place; pos[node]: its slot."""
    v = heap[i]
    k = dist[v]
    while i > 0:
        par = (i - 1) >> 1
        u = heap[par]
        if dist[u] <= k:
            break
        heap[i] = u
        pos[u] = i
        i = par
    heap[i] = v
    pos[v] = i


@njit(cache=True, nogil=True)
def _pop_min(heap, pos, dist, size):
    """Pop the node of the smallest dist from an indexed binary heap: returns (node, size - 1)."""
    v = heap[0]
    pos[v] = -1
    size -= 1
    if size == 0:
        return v, size
    x = heap[size]
    k = dist[x]
    i = 0
    while True:
        c = 2 * i + 1
        if c >= size:
            break
        if c + 1 < size and dist[heap[c + 1]] < dist[heap[c]]:
            c += 1
        if k <= dist[heap[c]]:
            break
        heap[i] = heap[c]
        pos[heap[i]] = i
        i = c
    heap[i] = x
    pos[x] = i
    return v, size


@njit(cache=True, nogil=True)
def grid_distance(free, origin, grid_m, goal, target=-1):
    """16-connected shortest distance [m] from every lattice point to the goal through lattice
    points with free >= 0 (inf where cut off): the graph of astar.grid_distance_to_goal (the 8
    neighbours and the 8 knight moves, a knight move also needing the two cells its line passes
    between; the goal joined to the free points of the 4 x 4 cells around it).

    Dijkstra. The whole field (target < 0) pops its points from buckets one grid_m wide (Dial's
    queue, a ring of them): no move is shorter than grid_m, so no point of a bucket can lower
    another's distance, and each distance is the least of its neighbours' settled distances plus
    the move, as with a heap (the reference: a heap of stale entries), in O(1) a point.

    target >= 0 (a flat lattice index i * nj + j): only that point's distance is wanted; the search
    is then A* towards it on an indexed heap (keys plus the straight distance to it, a lower bound:
    no move is shorter than its displacement) and stops when it is settled; the other entries are
    upper bounds."""
    ni, nj = free.shape
    n = ni * nj
    ok = np.empty(n, dtype=np.bool_)
    for i in range(ni):
        for j in range(nj):
            ok[i * nj + j] = free[i, j] >= 0
    dist = np.full(n, np.inf)
    done = np.zeros(n, dtype=np.bool_)
    w = np.empty(16)
    for m in range(16):
        w[m] = grid_m * math.hypot(_MOVES[m, 0], _MOVES[m, 1])
    buckets = target < 0
    # the heap (A* towards target)
    key = np.full(n if not buckets else 0, np.inf)
    heap = np.empty(n if not buckets else 0, dtype=np.int64)
    pos = np.full(n if not buckets else 0, -1, dtype=np.int64)
    ti, tj = (target // nj, target % nj) if target >= 0 else (0, 0)
    # the buckets: a ring of ring_n stacks (linked entries); a move reaches at most the bucket
    # floor(w_max / grid_m) + 1 ahead of the one being emptied
    ring_n = int(math.floor(w[4] / grid_m)) + 2
    head = np.full(ring_n, -1, dtype=np.int64)
    e_node = np.empty(16 * n + 16 if buckets else 0, dtype=np.int64)
    e_next = np.empty(16 * n + 16 if buckets else 0, dtype=np.int64)
    n_entries, pending, size = 0, 0, 0
    # the goal joined to the free points of the 4 x 4 cells round it: the first points relaxed
    rel0, rel1 = (goal[0] - origin[0]) / grid_m, (goal[1] - origin[1]) / grid_m
    i0, j0 = int(math.floor(rel0)), int(math.floor(rel1))
    ring_v, ring_d, n_ring = np.empty(16, dtype=np.int64), np.empty(16), 0
    for i in range(i0 - 1, i0 + 3):
        for j in range(j0 - 1, j0 + 3):
            if 0 <= i < ni and 0 <= j < nj and ok[i * nj + j]:
                ring_v[n_ring], ring_d[n_ring] = i * nj + j, grid_m * math.hypot(rel0 - i, rel1 - j) + 1e-9
                n_ring += 1
    cur = 0  # the bucket being emptied (buckets)
    u, d, ui, uj = -1, 0.0, 0, 0  # u < 0: the goal itself, whose moves are the ring
    while True:
        if u >= 0:
            done[u] = True
            if u == target:
                break
            d = dist[u]
            ui, uj = u // nj, u % nj
        for m in range(n_ring if u < 0 else 16):
            if u < 0:
                v, nd = ring_v[m], ring_d[m]
                vi, vj = v // nj, v % nj
            else:
                di, dj = _MOVES[m, 0], _MOVES[m, 1]
                vi, vj = ui + di, uj + dj
                if vi < 0 or vi >= ni or vj < 0 or vj >= nj:
                    continue
                v = vi * nj + vj
                if done[v] or not ok[v]:
                    continue
                if m % 8 >= 4:  # knight: the two cells its line passes between
                    if di > 0:
                        si, sj, ai, aj = ui, uj, di, dj
                    else:
                        si, sj, ai, aj = vi, vj, -di, -dj
                    if not (ok[(si + ai // 2) * nj + sj + aj // 2] and ok[(si - (-ai // 2)) * nj + sj - (-aj // 2)]):
                        continue
                nd = d + w[m]
            if nd < dist[v]:
                dist[v] = nd
                if buckets:
                    r = int(nd / grid_m) % ring_n
                    e_node[n_entries], e_next[n_entries], head[r] = v, head[r], n_entries
                    n_entries += 1
                    pending += 1
                else:
                    key[v] = nd + grid_m * math.hypot(vi - ti, vj - tj)
                    if pos[v] < 0:
                        heap[size] = v
                        pos[v] = size
                        size += 1
                    _sift_up(heap, pos, key, pos[v])
        # the next point to settle
        u = -1
        if buckets:
            while pending > 0:
                r = cur % ring_n
                if head[r] < 0:
                    cur += 1
                    continue
                e = head[r]
                head[r] = e_next[e]
                pending -= 1
                if not done[e_node[e]]:  # else a stale entry: settled from a lower bucket
                    u = e_node[e]
                    break
        elif size > 0:
            u, size = _pop_min(heap, pos, key, size)
        if u < 0:
            break
    return dist.reshape(ni, nj)


@njit(cache=True, nogil=True)
def corridor_mask(cells, ni, nj, grid_m, width_m, keep_rel):
    """The lattice points (ni, nj) within width_m [m] of the sample cells (S, 2) int64 of a path
    (astar._corridor): each cell marks the disc of offsets of length <= width_m round it; then the
    points within width_m + 2 grid of the points keep_rel (K, 2) [cells, fractional] are unmarked."""
    k = int(math.ceil(width_m / grid_m))
    mask = np.zeros((ni, nj), dtype=np.bool_)
    for s in range(cells.shape[0]):
        ci, cj = cells[s, 0], cells[s, 1]
        if ci < -k or ci >= ni + k or cj < -k or cj >= nj + k:
            continue
        for di in range(-k, k + 1):
            i = ci + di
            if i < 0 or i >= ni:
                continue
            for dj in range(-k, k + 1):
                j = cj + dj
                if 0 <= j < nj and not mask[i, j] and math.hypot(di, dj) * grid_m <= width_m + 1e-9:
                    mask[i, j] = True
    keep_m = width_m + 2.0 * grid_m
    for m in range(keep_rel.shape[0]):
        q0, q1 = keep_rel[m, 0], keep_rel[m, 1]
        for i in range(ni):
            for j in range(nj):
                if mask[i, j] and not math.hypot(i - q0, j - q1) * grid_m > keep_m:
                    mask[i, j] = False
    return mask


# ------------------------------------------------------------------------------------------------
# The search (astar._plan_once)
# ------------------------------------------------------------------------------------------------
OK, EXHAUSTED, TIME_LIMIT, WORK_LIMIT, BUDGET = 0, 1, 2, 3, 4
_GO = -1  # _stop_code: no limit reached, expand on
HEUR_DUBINS, HEUR_EUCLIDEAN, HEUR_THESIS = 0, 1, 2
_G = 9.80665


class Turn(NamedTuple):
    """How the aircraft turns, and what rolling costs (thesis eq. 3.10)."""
    r_min_m: float  # minimum turn radius
    airspeed_mps: float
    k_phi_m_per_rad: float  # cost of a roll change


class Goal(NamedTuple):
    """Where the path must end."""
    ne_m: np.ndarray  # (2,) position
    has_heading: bool  # False: any arrival heading
    heading_rad: float  # the arrival heading when has_heading (else unused, 0.0)


class Successors(NamedTuple):
    """The lattice successors per heading bin (astar.successor_offsets) and the start fan."""
    offsets: np.ndarray  # (O, 2) int64 cell offsets of every bin, bin after bin
    first: np.ndarray  # (bins,) int64 first row of each bin in offsets
    count: np.ndarray  # (bins,) int64 rows of each bin
    heading_bins: int
    max_sweep_rad: float  # the largest heading change of one successor arc
    fan_cells: int  # > 0: turn-then-straight successors of the start to cells within this many; 0 none


class SearchSettings(NamedTuple):
    """The start node and the knobs of one search (astar._plan_once; see PlannerParams)."""
    i_start: int  # start cell
    j_start: int
    h_start_rad: float
    roll_start_rad: float
    h_start_m: float  # the start's heuristic
    heuristic: int  # HEUR_DUBINS, HEUR_EUCLIDEAN or HEUR_THESIS
    heuristic_weight: float
    gdist_m: np.ndarray  # (ni, nj) obstacle-aware grid distance to the goal, finite
    gdist_mode: int  # 0 unused; 1 on from the first successor the search reaches; 2 on from the start
    polish_expansions: int  # expansions after the first path, looking for a cheaper one
    batch: int  # nodes popped per expansion step
    max_expansions: int  # work limit (< 0: none); returns the best path so far
    budget: int  # expansions after which the search gives up, path or not (< 0: none)
    shortest_from_start_m: float  # shortest analytic word from the start: polish stops on reaching it
    t0_s: float  # time.perf_counter() at the start of the plan
    time_limit_s: float
    first_path_budget: int  # expansions after which a search without a path yet ends WORK_LIMIT (< 0: none)
    cost_bound_m: float  # only a path cheaper than this counts (an alternative search's: the plan's best so far)


class Nodes(NamedTuple):
    """The search's node store, one row per node (the start is node 0). A node's segment from
    its parent: a line (straight) or an arc of radius rho_m sweeping sweep_rad, length len_m; a
    start-fan node (line_m > 0) is a turn of rho_m, sweep_rad, then line_m straight."""
    i: np.ndarray  # int64 cell
    j: np.ndarray
    h_rad: np.ndarray  # exact arrival heading
    roll_rad: np.ndarray
    g_m: np.ndarray  # cost from the start (eq. 3.10)
    parent: np.ndarray  # int64, -1 for the start
    h_m: np.ndarray  # heuristic the node was pushed with
    h_analytic_m: np.ndarray  # its analytic part (Dubins or other, without the grid distance)
    straight: np.ndarray  # bool
    rho_m: np.ndarray
    sweep_rad: np.ndarray
    len_m: np.ndarray
    line_m: np.ndarray


class SearchResult(NamedTuple):
    """What search found: code OK when a path was found, else EXHAUSTED, TIME_LIMIT, WORK_LIMIT
    or BUDGET; the path is node sol_node's chain of parents, then the word sol_sign, sol_len_m."""
    code: int
    expansions: int
    first_found: int  # expansions when the first path was found
    best_cost_m: float
    sol_node: int
    sol_sign: np.ndarray  # (3,) int64 +1 right turn, -1 left, 0 straight
    sol_len_m: np.ndarray  # (3,) piece lengths, <= 1e-9: no piece
    expanded_ne_m: np.ndarray  # (E, 2) expanded cells in order
    nodes: Nodes  # trimmed to the nodes made


class WordResult(NamedTuple):
    """cheaper_clear_word's answer."""
    n_candidates: int  # words cheap enough to be tried
    found: bool
    sign: np.ndarray  # (3,) int64 of the word found (zeros if none)
    len_m: np.ndarray  # (3,)


class Heap(NamedTuple):
    """Binary min-heap of nodes keyed (key, -g, push order): lexicographic, as heapq on tuples."""
    key: np.ndarray
    neg_g: np.ndarray  # ties deeper first
    seq: np.ndarray  # then first pushed
    node: np.ndarray  # int64


class _Words(NamedTuple):
    """Scratch of _node_words: the analytic words from one pose to the goal, cheapest first."""
    tpq: np.ndarray  # (6, 3) normalised Dubins pieces
    tts: np.ndarray  # (2, 3) turn-then-straight pieces
    sign: np.ndarray  # (6, 3) int64
    len_m: np.ndarray  # (6, 3)
    cost_m: np.ndarray  # (6,)
    total_m: np.ndarray  # (6,) length
    order: np.ndarray  # (6,) int64


class _Candidates(NamedTuple):
    """Scratch of one node's successor candidates (lattice arcs and lines, then the start fan)."""
    i: np.ndarray  # int64
    j: np.ndarray  # int64
    rho_m: np.ndarray
    sweep_rad: np.ndarray
    len_m: np.ndarray
    straight: np.ndarray  # bool
    line_m: np.ndarray  # > 0: fan, turn then this much straight


@njit(cache=True, nogil=True, inline="always")
def _heur(kind, pn, pe, chi, roll, goal, turn, tpq, tts):
    """Estimated remaining cost [m] from one pose (astar._heuristic)."""
    gn, ge, gh = goal.ne_m[0], goal.ne_m[1], goal.heading_rad
    if kind == HEUR_EUCLIDEAN:
        return math.hypot(gn - pn, ge - pe)
    if kind == HEUR_DUBINS:
        if goal.has_heading:
            return dubins_shortest(pn, pe, chi, gn, ge, gh, turn.r_min_m, tpq)
        _turn_then_straight(pn, pe, chi, gn, ge, turn.r_min_m, tts)
        if np.isnan(tts[0, 0]) or np.isnan(tts[1, 0]):
            return math.hypot(gn - pn, ge - pe)
        return min(tts[0, 0] + tts[0, 1], tts[1, 0] + tts[1, 1])
    # thesis eq. 3.13: one tangent arc to the goal plus the roll change onto it
    ct, st = math.cos(chi), math.sin(chi)
    dn, de = gn - pn, ge - pe
    a = dn * ct + de * st
    c = -dn * st + de * ct
    chord2 = a * a + c * c
    if abs(c) <= STRAIGHT_REL * math.sqrt(chord2):
        length = a if a >= 0 else 0.5 * math.pi * math.hypot(dn, de)
        phi = 0.0
    else:
        rho = chord2 / (2.0 * c)
        length = abs(rho * 2.0 * math.atan2(c, a))
        phi = math.atan(turn.airspeed_mps * turn.airspeed_mps / (_G * rho))
    return length + turn.k_phi_m_per_rad * abs(phi - roll)


@njit(cache=True, nogil=True, inline="always")
def _prim_clear(n0, e0, h0, rho, L, lat, zones, und):
    """Clearance of one prim by all three stages, as check_prims then exact_prims decide it
    (und: an int64 scratch row, as _staged_status)."""
    origin, grid_m, free = lat.origin_ne_m, lat.grid_m, lat.free_m
    if _sparse_blocked(n0, e0, h0, rho, L, origin, grid_m, free):
        return False
    st = _staged_status(n0, e0, h0, rho, L, origin, grid_m, free, lat.fine_m, zones, und)
    if st == CLEAR:
        return True
    if st == BLOCKED:
        return False
    return exact_prim(n0, e0, h0, rho, L, zones)


@njit(cache=True, nogil=True, inline="always")
def _less3(hp, a, b):
    k, g, q = hp.key, hp.neg_g, hp.seq
    return k[a] < k[b] or (k[a] == k[b] and (g[a] < g[b] or (g[a] == g[b] and q[a] < q[b])))


@njit(cache=True, nogil=True, inline="always")
def _swap3(hp, a, b):
    hp.key[a], hp.key[b] = hp.key[b], hp.key[a]
    hp.neg_g[a], hp.neg_g[b] = hp.neg_g[b], hp.neg_g[a]
    hp.seq[a], hp.seq[b] = hp.seq[b], hp.seq[a]
    hp.node[a], hp.node[b] = hp.node[b], hp.node[a]


@njit(cache=True, nogil=True)
def _new_heap(cap):
    return Heap(np.empty(cap), np.empty(cap), np.empty(cap), np.empty(cap, dtype=np.int64))


@njit(cache=True, nogil=True, inline="always")
def _hpush3(hp, size, k, g, q, v):
    """Push (k, g, q) -> v onto the heap of size entries (room for one more); returns size + 1."""
    i = size
    hp.key[i], hp.neg_g[i], hp.seq[i], hp.node[i] = k, g, q, v
    while i > 0:
        par = (i - 1) >> 1
        if not _less3(hp, i, par):
            break
        _swap3(hp, i, par)
        i = par
    return size + 1


@njit(cache=True, nogil=True, inline="always")
def _hpop3(hp, size):
    """Pop the smallest entry: returns (node, size - 1)."""
    v = hp.node[0]
    size -= 1
    hp.key[0], hp.neg_g[0], hp.seq[0], hp.node[0] = hp.key[size], hp.neg_g[size], hp.seq[size], hp.node[size]
    i = 0
    while True:
        c = 2 * i + 1
        if c >= size:
            break
        if c + 1 < size and _less3(hp, c + 1, c):
            c += 1
        if not _less3(hp, c, i):
            break
        _swap3(hp, i, c)
        i = c
    return v, size


@njit(cache=True, nogil=True)
def _word_scratch():
    return _Words(np.empty((6, 3)), np.empty((2, 3)), np.empty((6, 3), dtype=np.int64), np.empty((6, 3)), np.empty(6),
                  np.empty(6), np.empty(6, dtype=np.int64))


@njit(cache=True, nogil=True)
def _node_words(pn, pe, h, roll, goal, turn, phi_turn, ws, has_roll_out, roll_out):
    """The analytic connections from one pose into ws.sign / ws.len_m (W, 3), cheapest first
    (ordered by length, then stably by eq. 3.10 cost from roll [rad], plus the roll change onto
    roll_out when has_roll_out: astar._words_by_cost, astar._word_cost); returns W. One function,
    not three: split, it ran 50 % slower (measured)."""
    r_min, kphi, has_gh, gh = turn.r_min_m, turn.k_phi_m_per_rad, goal.has_heading, goal.heading_rad
    gn, ge = goal.ne_m[0], goal.ne_m[1]
    tpq, tts, wsign, wlen, wcost, wlens, order = ws
    nwords = 0  # the words that exist: Dubins to the goal pose, or turn-then-straight to its point
    if has_gh:
        alpha, beta, d = _dubins_setup(pn, pe, h, gn, ge, gh, r_min)
        dubins_tpq(alpha, beta, d, tpq)
        for w in range(6):
            if not np.isnan(tpq[w, 0]):
                order[nwords] = w
                nwords += 1
    else:
        _turn_then_straight(pn, pe, h, gn, ge, r_min, tts)
        for w in range(2):
            if not np.isnan(tts[w, 0]):
                order[nwords] = w
                nwords += 1
    for a in range(nwords):  # their pieces, lengths and costs
        w = order[a]
        c = 0.0
        r = roll
        tot = 0.0
        for j in range(3):
            if has_gh:
                sg = _SIGNS[w, j]
                L = tpq[w, j] * r_min
            else:
                sg = (1 if w == 0 else -1) if j == 0 else 0
                L = tts[w, j]
            wsign[a, j] = sg
            wlen[a, j] = L
            tot += L
            if L <= 1e-9:
                continue
            c += L + kphi * abs(sg * phi_turn - r)
            r = sg * phi_turn
        if has_roll_out:
            c += kphi * abs(roll_out - r)
        wlens[a] = tot
        wcost[a] = c
    for key in range(2):  # stable insertion sorts: by length, then by cost
        for a in range(1, nwords):
            j = a
            while j > 0 and ((wlens[j - 1] > wlens[j]) if key == 0 else (wcost[j - 1] > wcost[j])):
                wlens[j - 1], wlens[j] = wlens[j], wlens[j - 1]
                wcost[j - 1], wcost[j] = wcost[j], wcost[j - 1]
                for m in range(3):
                    wsign[j - 1, m], wsign[j, m] = wsign[j, m], wsign[j - 1, m]
                    wlen[j - 1, m], wlen[j, m] = wlen[j, m], wlen[j - 1, m]
                j -= 1
    return nwords


@njit(cache=True, nogil=True, inline="always")
def _word_clear(pn, pe, h, sign, lens, r_min, lat, zones, buf):
    """True when every piece (sign (3,), length (3,) [m]; pieces <= 1e-9 m skipped) of the word
    from pose (pn, pe, h) is clear; stops at the first blocked one."""
    n, e, hh = pn, pe, h
    for j in range(3):
        L = lens[j]
        if L <= 1e-9:
            continue
        rho = float(sign[j]) * r_min
        if not _prim_clear(n, e, hh, rho, L, lat, zones, buf):
            return False
        if sign[j] == 0:
            n, e = n + L * math.cos(hh), e + L * math.sin(hh)
        else:
            cn, ce = n - rho * math.sin(hh), e + rho * math.cos(hh)
            hh = hh + L / rho
            n, e = cn + rho * math.sin(hh), ce - rho * math.cos(hh)
    return True


@njit(cache=True, nogil=True, inline="always")
def _n_pieces(lens):
    """Pieces longer than 1e-9 m of a word (3,)."""
    n = 0
    for j in range(3):
        if lens[j] > 1e-9:
            n += 1
    return n


@njit(cache=True)
def cheaper_clear_word(pn, pe, h, roll_in, goal, has_roll_out, roll_out, max_cost, turn, lat, zones):
    """The cheapest clear analytic connection from pose (pn, pe [m], h [rad]) to goal whose eq.
    3.10 cost from roll_in [rad] (onto roll_out when has_roll_out) is < max_cost - 1e-6 [m] (the
    shortcut pass's test, astar.shortcut). Returns a WordResult."""
    phi_turn = math.atan(turn.airspeed_mps * turn.airspeed_mps / (_G * turn.r_min_m))
    ws = _word_scratch()
    buf = np.empty(1024, dtype=np.int64)
    nw = _node_words(pn, pe, h, roll_in, goal, turn, phi_turn, ws, has_roll_out, roll_out)
    ncand = 0
    for a in range(nw):
        if not ws.cost_m[a] < max_cost - 1e-6:
            continue
        ncand += 1
        ok = _word_clear(pn, pe, h, ws.sign[a], ws.len_m[a], turn.r_min_m, lat, zones, buf)
        if ok and _n_pieces(ws.len_m[a]) > 0:
            return WordResult(ncand, True, ws.sign[a].copy(), ws.len_m[a].copy())
    return WordResult(ncand, False, np.zeros(3, dtype=np.int64), np.zeros(3))


class ShortcutPlan(NamedTuple):
    """shortcut_plan's answer: the chains of segments it replaces, in path order."""
    n: int  # replacements
    first: np.ndarray  # (n,) int64: word k replaces segments first[k] .. stop[k] - 1
    stop: np.ndarray  # (n,) int64
    sign: np.ndarray  # (n, 3) int64 word k's turn signs (+1 right, -1 left, 0 straight)
    len_m: np.ndarray  # (n, 3) word k's piece lengths [m], <= 1e-9: no piece


_wrap_angle = _compiled_law(geo.wrap_angle)


@njit(cache=True, nogil=True)
def shortcut_plan(start, end_ne_m, end_h_rad, roll_rad, length_m, goal, tries, turn, lat, zones):
    """The shortcut pass (astar.shortcut): which chains of a path's segments a cheaper clear Dubins
    word replaces. The path: n segments from the start pose start (4,) = (north, east [m], heading,
    roll [rad]), segment m ending at end_ne_m[m] (n, 2) [m] with heading end_h_rad[m] [rad], flown at
    roll_rad[m] [rad] for length_m[m] [m], the last at goal (a Goal). A chain ends on a segment's end
    pose and roll change (the last chain: on the goal pose, any heading without one); its eq. 3.10
    cost from the roll it is entered at must beat the word's by 1e-6 m.

    From each pose: first the farthest chains, down to the goal (up to `tries` of them whose lower
    bound does not already rule them out), then, if none was clear, chains growing from the
    next-but-one pose until two in a row fail (the weaving of lattice arcs is local); the longest
    clear one is taken and the pass goes on from its end, where the word's last piece sets the heading
    and roll as astar._pieces_to_segments builds them."""
    n = end_ne_m.shape[0]
    r_min, kphi = turn.r_min_m, turn.k_phi_m_per_rad
    phi_turn = math.atan(turn.airspeed_mps * turn.airspeed_mps / (_G * r_min))
    first = np.empty(n, dtype=np.int64)
    stop = np.empty(n, dtype=np.int64)
    signs = np.zeros((n, 3), dtype=np.int64)
    lens = np.zeros((n, 3))
    lb = np.empty(n + 1)
    tpq = np.empty((6, 3))
    tts = np.empty((2, 3))
    k = 0
    pn, pe, h, r_in = start[0], start[1], start[2], start[3]
    i = 0
    while i < n:
        for j in range(i + 2, n + 1):  # replace segments i .. j - 1, at least two of them
            if j == n and not goal.has_heading:
                lb[j] = _point_length_lower_bound(pn, pe, h, goal.ne_m[0], goal.ne_m[1], r_min, tts)
            else:
                lb[j] = dubins_shortest(pn, pe, h, end_ne_m[j - 1, 0], end_ne_m[j - 1, 1], end_h_rad[j - 1], r_min, tpq)
        best_j = -1
        best_sign = np.zeros(3, dtype=np.int64)
        best_len = np.zeros(3)
        tried = 0
        for j in range(n, i + 1, -1):
            t, res = _shortcut_attempt(i, j, n, pn, pe, h, r_in, lb[j], end_ne_m, end_h_rad, roll_rad, length_m, goal,
                                       kphi, turn, lat, zones)
            tried += t
            if res.found:
                best_j, best_sign, best_len = j, res.sign, res.len_m
                break
            if tried >= tries:
                break
        if best_j < 0:
            misses = 0
            for j in range(i + 2, n + 1):
                t, res = _shortcut_attempt(i, j, n, pn, pe, h, r_in, lb[j], end_ne_m, end_h_rad, roll_rad, length_m,
                                           goal, kphi, turn, lat, zones)
                if res.found:
                    best_j, best_sign, best_len, misses = j, res.sign, res.len_m, 0
                elif t:
                    misses += 1
                    if misses >= 2:
                        break
        if best_j < 0:
            pn, pe, h, r_in = end_ne_m[i, 0], end_ne_m[i, 1], end_h_rad[i], roll_rad[i]
            i += 1
            continue
        first[k], stop[k], signs[k], lens[k] = i, best_j, best_sign, best_len
        k += 1
        # the pose the word ends in, as astar._pieces_to_segments builds it: the end position and
        # (after an arc, when the chain ends on a heading) heading snapped to the chain's end
        last = -1
        for m in range(3):
            if best_len[m] > 1e-9:
                last = m
        for m in range(3):
            if best_len[m] <= 1e-9:
                continue
            if best_sign[m] == 0:
                h = _wrap_angle(h)
            else:
                h = _wrap_angle(h + best_len[m] / (float(best_sign[m]) * r_min))
        if best_sign[last] != 0 and (best_j < n or goal.has_heading):
            h = _wrap_angle(end_h_rad[best_j - 1])
        pn, pe = end_ne_m[best_j - 1, 0], end_ne_m[best_j - 1, 1]
        r_in = float(best_sign[last]) * phi_turn
        i = best_j
    return ShortcutPlan(k, first[:k].copy(), stop[:k].copy(), signs[:k].copy(), lens[:k].copy())


@njit(cache=True, nogil=True)
def _shortcut_attempt(i, j, n, pn, pe, h, r_in, lb, end_ne_m, end_h_rad, roll_rad, length_m, goal, kphi, turn, lat,
                      zones):
    """shortcut_plan's try of the chain of segments i .. j - 1 from pose (pn, pe, h) entered at roll
    r_in: (tried, WordResult); not tried when the lower bound lb [m] rules it out or no word is cheap
    enough to check."""
    cost, r = 0.0, r_in
    for m in range(i, j):
        cost += length_m[m] + kphi * abs(roll_rad[m] - r)
        r = roll_rad[m]
    has_out = j < n
    roll_out = roll_rad[j] if has_out else 0.0
    if has_out:
        cost += kphi * abs(roll_out - roll_rad[j - 1])
    none = WordResult(0, False, np.zeros(3, dtype=np.int64), np.zeros(3))
    if lb >= cost - 1e-6:
        return 0, none
    has_h = has_out or goal.has_heading
    end = Goal(end_ne_m[j - 1].copy(), has_h, end_h_rad[j - 1] if has_h else 0.0)
    res = cheaper_clear_word(pn, pe, h, r_in, end, has_out, roll_out, cost, turn, lat, zones)
    return (1 if res.n_candidates > 0 else 0), res


@njit(cache=True, nogil=True)
def _grow(a, n):
    out = np.empty((n,) + a.shape[1:], dtype=a.dtype)
    out[:a.shape[0]] = a
    return out


@njit(cache=True, nogil=True)
def _new_nodes(cap):
    return Nodes(
        np.empty(cap, dtype=np.int64),
        np.empty(cap, dtype=np.int64),
        np.empty(cap),
        np.empty(cap),
        np.empty(cap),
        np.empty(cap, dtype=np.int64),
        np.empty(cap),
        np.empty(cap),
        np.empty(cap, dtype=np.bool_),
        np.empty(cap),
        np.empty(cap),
        np.empty(cap),
        np.zeros(cap),
    )


@njit(cache=True, nogil=True)
def _resize_nodes(nd, n):
    """The node store with room for n rows (n >= its size: grown; smaller: trimmed copies)."""
    if n <= nd.i.shape[0]:
        return Nodes(
            nd.i[:n],
            nd.j[:n],
            nd.h_rad[:n],
            nd.roll_rad[:n],
            nd.g_m[:n],
            nd.parent[:n],
            nd.h_m[:n],
            nd.h_analytic_m[:n],
            nd.straight[:n],
            nd.rho_m[:n],
            nd.sweep_rad[:n],
            nd.len_m[:n],
            nd.line_m[:n],
        )
    return Nodes(
        _grow(nd.i, n),
        _grow(nd.j, n),
        _grow(nd.h_rad, n),
        _grow(nd.roll_rad, n),
        _grow(nd.g_m, n),
        _grow(nd.parent, n),
        _grow(nd.h_m, n),
        _grow(nd.h_analytic_m, n),
        _grow(nd.straight, n),
        _grow(nd.rho_m, n),
        _grow(nd.sweep_rad, n),
        _grow(nd.len_m, n),
        _grow(nd.line_m, n),
    )


@njit(cache=True, nogil=True, inline="always")
def _store_node(nd, k, cand, m, h1, roll1, g1, parent, hh, hb):
    """Row k of the node store: candidate m of cand reached at heading h1, roll1, cost g1."""
    nd.i[k], nd.j[k], nd.h_rad[k], nd.roll_rad[k], nd.g_m[k], nd.parent[k] = cand.i[m], cand.j[m], h1, roll1, g1, parent
    nd.h_m[k], nd.h_analytic_m[k] = hh, hb
    nd.straight[k], nd.rho_m[k], nd.sweep_rad[k] = cand.straight[m], cand.rho_m[m], cand.sweep_rad[m]
    nd.len_m[k], nd.line_m[k] = cand.len_m[m], cand.line_m[m]


@njit(cache=True, nogil=True, inline="always")
def _key(i, j, h, nj, bins):
    """Closed-set key of cell (i, j) at heading h [rad]: (cell, heading bin)."""
    return (i * nj + j) * bins + int(_mod2pi(h) // (TWO_PI / bins)) % bins


@njit(cache=True)
def _stop_code(cfg, n_exp, have_sol):
    """The code to stop the search with when a limit is reached after n_exp expansions, else _GO."""
    if cfg.budget >= 0 and n_exp >= cfg.budget:
        return BUDGET
    if cfg.first_path_budget >= 0 and not have_sol and n_exp >= cfg.first_path_budget:
        return WORK_LIMIT
    with objmode(now="float64"):
        now = time.perf_counter()
    if now - cfg.t0_s > cfg.time_limit_s:
        return OK if have_sol else TIME_LIMIT
    if cfg.max_expansions >= 0 and n_exp >= cfg.max_expansions:
        return OK if have_sol else WORK_LIMIT
    return _GO


@njit(cache=True, nogil=True)
def _pop_batch(hp, size, nd, closed, best_cost, nj, bins, batch):
    """Pop up to batch.size nodes into batch that are not closed and could still beat best_cost
    [m], closing them; returns (count, heap size)."""
    nb = 0
    while size > 0 and nb < batch.shape[0]:
        nid, size = _hpop3(hp, size)
        if nd.g_m[nid] + nd.h_m[nid] >= best_cost - 1e-9:
            continue
        key = _key(nd.i[nid], nd.j[nid], nd.h_rad[nid], nj, bins)
        if closed[key]:
            continue
        closed[key] = True
        batch[nb] = nid
        nb += 1
    return nb, size


@njit(cache=True, nogil=True)
def _record_expanded(expanded, n_exp, batch, nb, nd, lat):
    """expanded (E, 2) [m] with the batch's cells appended at row n_exp (grown when full)."""
    if n_exp + nb > expanded.shape[0]:
        expanded = _grow(expanded, 2 * expanded.shape[0] + nb)
    for q in range(nb):
        nid = batch[q]
        expanded[n_exp + q, 0] = lat.origin_ne_m[0] + lat.grid_m * nd.i[nid]
        expanded[n_exp + q, 1] = lat.origin_ne_m[1] + lat.grid_m * nd.j[nid]
    return expanded


@njit(cache=True, nogil=True, inline="always")
def _first_clear_word(nid, nd, bc0, g_on, gdist, lat, zones, turn, goal, phi_turn, ws, buf):
    """The analytic connection of node nid to the goal: (index into ws of its cheapest clear word
    cheaper than bc0 [m] in total, or -1; pieces looked at). Skipped where the grid distance
    shows the words must cross a zone."""
    grid = lat.grid_m
    if g_on and not gdist[nd.i[nid], nd.j[nid]] <= 1.0833 * nd.h_analytic_m[nid] + 2.0 * grid:
        return -1, 0
    pn, pe = lat.origin_ne_m[0] + grid * nd.i[nid], lat.origin_ne_m[1] + grid * nd.j[nid]
    nw = _node_words(pn, pe, nd.h_rad[nid], nd.roll_rad[nid], goal, turn, phi_turn, ws, False, 0.0)
    found = -1
    work = 0
    for a in range(nw):
        if not nd.g_m[nid] + ws.cost_m[a] < bc0 - 1e-9:
            continue
        npieces = _n_pieces(ws.len_m[a])
        work += npieces  # every cheap word counts, found or not (the reference's work count)
        if found >= 0 or npieces == 0:
            continue
        if _word_clear(pn, pe, nd.h_rad[nid], ws.sign[a], ws.len_m[a], turn.r_min_m, lat, zones, buf):
            found = a
    return found, work


@njit(cache=True, nogil=True)
def _new_candidates(n):
    return _Candidates(
        np.empty(n, dtype=np.int64),
        np.empty(n, dtype=np.int64),
        np.empty(n),
        np.empty(n),
        np.empty(n),
        np.empty(n, dtype=np.bool_),
        np.empty(n),
    )


@njit(cache=True, nogil=True, inline="always")
def _lattice_candidates(nid, nd, lat, succ, r_min, cand):
    """Tangent arcs and lines from node nid to the successor offsets of its heading bin that
    the exact heading can fly (radius >= r_min [m], sweep <= max): into cand; returns how many."""
    ni, nj = lat.free_m.shape
    grid, o_n, o_e = lat.grid_m, lat.origin_ne_m[0], lat.origin_ne_m[1]
    h0 = nd.h_rad[nid]
    ct, st = math.cos(h0), math.sin(h0)
    bi, bj = nd.i[nid], nd.j[nid]
    p0n, p0e = o_n + grid * bi, o_e + grid * bj
    kb = int(_mod2pi(h0) // (TWO_PI / succ.heading_bins)) % succ.heading_bins
    off, max_sweep = succ.offsets, succ.max_sweep_rad
    c_i, c_j, c_rho, c_sweep, c_len, c_st, c_line = cand
    nc = 0
    for o in range(succ.first[kb], succ.first[kb] + succ.count[kb]):
        i1, j1 = bi + off[o, 0], bj + off[o, 1]
        if i1 < 0 or i1 >= ni or j1 < 0 or j1 >= nj:
            continue
        dn = o_n + grid * i1 - p0n
        de = o_e + grid * j1 - p0e
        a = dn * ct + de * st
        c = -dn * st + de * ct
        chord2 = a * a + c * c
        straight = abs(c) <= STRAIGHT_REL * math.sqrt(chord2)
        if straight:
            if not a > 0:
                continue
            rho, sweep, length = 0.0, 0.0, a
        else:
            rho = chord2 / (2.0 * c)
            sweep = 2.0 * math.atan2(c, a)
            length = abs(rho * sweep)
            if not (abs(rho) >= r_min * (1.0 - 1e-9) and abs(sweep) <= max_sweep + 1e-12):
                continue
        c_i[nc], c_j[nc], c_rho[nc], c_sweep[nc] = i1, j1, rho, sweep
        c_len[nc], c_st[nc], c_line[nc] = length, straight, 0.0
        nc += 1
    return nc


@njit(cache=True, nogil=True)
def _fan_candidates(nid, nd, lat, succ, r_min, cand, nc, tts):
    """The start fan from node nid (the start): a minimum-radius turn, then straight, to the
    lattice points within fan_cells (the tangent arcs cannot turn tightly; the start heading is
    arbitrary), appended to cand after nc; returns the new count."""
    ni, nj = lat.free_m.shape
    grid, o_n, o_e = lat.grid_m, lat.origin_ne_m[0], lat.origin_ne_m[1]
    bi, bj, h0 = nd.i[nid], nd.j[nid], nd.h_rad[nid]
    p0n, p0e = o_n + grid * bi, o_e + grid * bj
    fan = succ.fan_cells
    for di in range(-fan, fan + 1):
        for dj in range(-fan, fan + 1):
            i1, j1 = bi + di, bj + dj
            if i1 < 0 or i1 >= ni or j1 < 0 or j1 >= nj or (di == 0 and dj == 0):
                continue
            _turn_then_straight(p0n, p0e, h0, o_n + grid * i1, o_e + grid * j1, r_min, tts)
            for w in range(2):
                turn, tang = tts[w, 0], tts[w, 1]
                if np.isnan(turn) or turn <= 1e-9 or tang <= 1e-9:
                    continue  # a plain arc or line: the lattice successors have it
                sgn = 1.0 if w == 0 else -1.0
                cand.i[nc], cand.j[nc], cand.rho_m[nc], cand.sweep_rad[nc] = i1, j1, sgn * r_min, sgn * turn / r_min
                cand.len_m[nc], cand.straight[nc], cand.line_m[nc] = turn + tang, False, tang
                nc += 1
    return nc


@njit(cache=True, nogil=True, inline="always")
def _candidate_cost(nid, nd, cand, m, turn, phi_turn):
    """(cost g1 [m], roll1 [rad]) of candidate m from node nid on arrival: eq. 3.10 (a fan
    candidate is level at its end)."""
    kphi, rho = turn.k_phi_m_per_rad, cand.rho_m[m]
    if cand.line_m[m] == 0.0:
        v = turn.airspeed_mps
        roll1 = 0.0 if cand.straight[m] else math.atan(v * v / (_G * rho))
        return nd.g_m[nid] + cand.len_m[m] + kphi * abs(roll1 - nd.roll_rad[nid]), roll1
    phi = math.copysign(phi_turn, rho)
    return nd.g_m[nid] + cand.len_m[m] + kphi * (abs(phi - nd.roll_rad[nid]) + abs(phi)), 0.0


@njit(cache=True, nogil=True, inline="always")
def _candidate_clear(nid, nd, cand, m, lat, zones, buf):
    """Clearance of candidate m's pieces from node nid (a fan candidate: its turn, then its line)."""
    h0 = nd.h_rad[nid]
    p0n, p0e = lat.origin_ne_m[0] + lat.grid_m * nd.i[nid], lat.origin_ne_m[1] + lat.grid_m * nd.j[nid]
    rho, length, line = cand.rho_m[m], cand.len_m[m], cand.line_m[m]
    # one call site of the inlined check, in a loop over the (one or two) pieces: each site is a whole
    # copy of the check in the search kernel, whose compile time grows with them
    n0, e0, h, r, L = p0n, p0e, h0, rho, length - line  # the turn (line 0: the whole prim)
    for piece in range(1 if line == 0.0 else 2):
        if piece == 1:  # the fan candidate's line, from its turn's end
            h = h0 + cand.sweep_rad[m]
            cn, ce = p0n - rho * math.sin(h0), p0e + rho * math.cos(h0)
            n0, e0, r, L = cn + rho * math.sin(h), ce - rho * math.cos(h), 0.0, line
        if not _prim_clear(n0, e0, h, r, L, lat, zones, buf):
            return False
    return True


@njit(cache=True, nogil=True)
def _start_search(cfg, nj, bins, best_g):
    """The node store, the heap and best_g with the start node alone in them."""
    nd = _new_nodes(1024)
    nd.i[0], nd.j[0], nd.h_rad[0], nd.roll_rad[0], nd.g_m[0] = (
        cfg.i_start,
        cfg.j_start,
        cfg.h_start_rad,
        cfg.roll_start_rad,
        0.0,
    )
    nd.parent[0], nd.h_m[0], nd.h_analytic_m[0] = -1, cfg.h_start_m, cfg.h_start_m
    nd.straight[0], nd.rho_m[0], nd.sweep_rad[0], nd.len_m[0] = False, 0.0, 0.0, 0.0
    hp = _new_heap(4096)
    hp.key[0], hp.neg_g[0], hp.seq[0], hp.node[0] = cfg.h_start_m, 0.0, 0.0, 0
    best_g[_key(cfg.i_start, cfg.j_start, cfg.h_start_rad, nj, bins)] = 0.0
    return nd, hp


class StartMemo(NamedTuple):
    """The start node's successor candidates as checked by the searches of one plan so far (they all
    start there, and with the start fan the start's candidates are a good part of a short search's
    work): row m is the start's m-th candidate, in the order _lattice_candidates then _fan_candidates
    make them (the same in every search of a plan: one start pose, one successor table)."""
    clear: np.ndarray  # (C,) int8: -1 not checked yet, 0 blocked, 1 clear
    h_m: np.ndarray  # (C,) the analytic heuristic (_heur) at the candidate's end [m]; nan: not yet


def new_start_memo(n: int) -> StartMemo:
    """A StartMemo of n rows, nothing checked yet (n 0: no memo; the search checks every time)."""
    return StartMemo(np.full(n, -1, dtype=np.int8), np.full(n, np.nan))


@njit(cache=True, nogil=True, inline="always")
def _start_clear(use, memo, nid, nd, cand, m, lat, zones, buf):
    """_candidate_clear, through the memo when use (node nid is the start)."""
    if use and memo.clear[m] >= 0:
        return memo.clear[m] == 1
    ok = _candidate_clear(nid, nd, cand, m, lat, zones, buf)
    if use:
        memo.clear[m] = 1 if ok else 0
    return ok


@njit(cache=True, nogil=True, inline="always")
def _start_heur(use, memo, m, kind, pn, pe, chi, roll, goal, turn, tpq, tts):
    """_heur, through the memo when use (the candidate is the start's m-th); one call of it, as
    _start_clear."""
    if use and not np.isnan(memo.h_m[m]):
        return memo.h_m[m]
    h = _heur(kind, pn, pe, chi, roll, goal, turn, tpq, tts)
    if use:
        memo.h_m[m] = h
    return h


@njit(cache=True)
def search(lat, zones, succ, turn, goal, cfg, memo):
    """The modified A* search (astar._plan_once) over the lattice lat and zones: the successors
    succ, turn and cost, to goal, with cfg (SearchSettings); memo: the start's candidates as far as
    the plan's searches checked them (StartMemo, filled in here). Each step pops a batch of nodes, tries
    every node's analytic connection to the goal, then expands their clear successors; after the
    first path, polish_expansions more, pruned against it. Ties as heapq. Returns a SearchResult."""
    ni, nj = lat.free_m.shape
    bins = succ.heading_bins
    closed = np.zeros(ni * nj * bins, dtype=np.bool_)
    best_g = np.full(ni * nj * bins, np.inf)
    nd, hp = _start_search(cfg, nj, bins, best_g)
    hsize, nn, seq, n_exp = 1, 1, 1, 0
    expanded = np.empty((1024, 2))
    best_cost, have_sol, sol_node, first_found, polish_left = cfg.cost_bound_m, False, -1, 0, cfg.polish_expansions
    sol_sign, sol_len = np.zeros(3, dtype=np.int64), np.zeros(3)
    g_on = cfg.gdist_mode == 2
    phi_turn = math.atan(turn.airspeed_mps * turn.airspeed_mps / (_G * turn.r_min_m))
    batch, buf, ws = np.empty(cfg.batch, dtype=np.int64), np.empty(1024, dtype=np.int64), _word_scratch()
    cand = _new_candidates(succ.count.max() + 2 * (2 * succ.fan_cells + 1) ** 2)
    c_i, c_j, c_sweep = cand.i, cand.j, cand.sweep_rad  # hoisted: tuple fields read in loops cost
    gdist, gmode, hkind, hweight = cfg.gdist_m, cfg.gdist_mode, cfg.heuristic, cfg.heuristic_weight
    o_n, o_e, grid = lat.origin_ne_m[0], lat.origin_ne_m[1], lat.grid_m
    code = EXHAUSTED
    while hsize > 0:
        stop = _stop_code(cfg, n_exp, have_sol)
        if stop != _GO:
            code = stop
            break
        nb, hsize = _pop_batch(hp, hsize, nd, closed, best_cost, nj, bins, batch)
        if nb == 0:
            continue
        expanded = _record_expanded(expanded, n_exp, batch, nb, nd, lat)
        n_exp += nb
        bc0 = best_cost
        n_work = 0  # successor and word pieces looked at (a batch without any does not count)
        for q in range(nb):  # analytic connections to the goal: each node's cheapest clear word
            nid = batch[q]
            a, work = _first_clear_word(nid, nd, bc0, g_on, gdist, lat, zones, turn, goal, phi_turn, ws, buf)
            n_work += work
            if a < 0 or not nd.g_m[nid] + ws.cost_m[a] < best_cost - 1e-9:
                continue
            first_found = first_found if have_sol else n_exp
            have_sol, best_cost, sol_node = True, nd.g_m[nid] + ws.cost_m[a], nid
            sol_sign[:], sol_len[:] = ws.sign[a], ws.len_m[a]
            if nid == 0 and ws.len_m[a, 0] + ws.len_m[a, 1] + ws.len_m[a, 2] <= cfg.shortest_from_start_m + 1e-9:
                polish_left = 0
        if have_sol and n_work > 0 and polish_left - nb < 0:
            code = OK  # the polish ends with this batch: its successors would never be expanded
            break
        # room for every successor of the batch, made here: a node store or heap reassigned inside
        # the loops below would cost reference counting on every access to it there (measured:
        # about 40 % of the search)
        room = nb * cand.i.shape[0]
        if nn + room > nd.i.shape[0]:
            nd = _resize_nodes(nd, max(2 * nd.i.shape[0], nn + room))
        if hsize + room > hp.key.shape[0]:
            cap = max(2 * hp.key.shape[0], hsize + room)
            hp = Heap(_grow(hp.key, cap), _grow(hp.neg_g, cap), _grow(hp.seq, cap), _grow(hp.node, cap))
        for q in range(nb):  # successors: feasible, not closed, clear, promising
            nid = batch[q]
            nc = _lattice_candidates(nid, nd, lat, succ, turn.r_min_m, cand)
            if nid == 0 and succ.fan_cells > 0:
                nc = _fan_candidates(nid, nd, lat, succ, turn.r_min_m, cand, nc, ws.tts)
            h0 = nd.h_rad[nid]
            use = nid == 0 and memo.clear.shape[0] >= nc  # the start's candidates: checked once a plan
            for m in range(nc):
                i1, j1 = c_i[m], c_j[m]
                h1 = h0 + c_sweep[m]
                key = _key(i1, j1, h1, nj, bins)
                if closed[key]:
                    continue
                n_work += 1
                g1, roll1 = _candidate_cost(nid, nd, cand, m, turn, phi_turn)
                # Once the heuristic no longer depends on which candidates are clear (gate), the cheap
                # tests go first (the same candidates pass): best_g, then with a path found the cost
                # bound (most polish candidates cannot beat it), then the clearance; before, the first
                # clear successor switches the grid distance on (gdist_mode 1). The clearance has one
                # call site: each site of an inlined check is a copy the compile pays for.
                gate = g_on or gmode != 1
                if gate and g1 >= best_g[key]:
                    continue
                early = gate and have_sol
                hb = hh = 0.0
                if early:
                    hb = _start_heur(use, memo, m, hkind, o_n + grid * i1, o_e + grid * j1, h1, roll1, goal, turn,
                                     ws.tpq, ws.tts)
                    hh = max(hb, gdist[i1, j1]) if g_on else hb
                    if g1 + hh >= best_cost - 1e-9:
                        continue
                if not _start_clear(use, memo, nid, nd, cand, m, lat, zones, buf):
                    continue
                if not early:
                    if not gate:
                        g_on = True
                    hb = _start_heur(use, memo, m, hkind, o_n + grid * i1, o_e + grid * j1, h1, roll1, goal, turn,
                                     ws.tpq, ws.tts)
                    hh = max(hb, gdist[i1, j1]) if g_on else hb
                    if (not gate and g1 >= best_g[key]) or g1 + hh >= best_cost - 1e-9:
                        continue
                best_g[key] = g1
                _store_node(nd, nn, cand, m, h1, roll1, g1, nid, hh, hb)
                hsize = _hpush3(hp, hsize, g1 + hweight * hh, -g1, float(seq), nn)
                seq += 1
                nn += 1
        if n_work == 0:
            continue
        if have_sol:
            polish_left -= nb
            if polish_left < 0:
                code = OK
                break
    if code == EXHAUSTED and have_sol:
        code = OK
    return SearchResult(
        code, n_exp, first_found, best_cost, sol_node, sol_sign, sol_len, expanded[:n_exp], _resize_nodes(nd, nn)
    )


# ------------------------------------------------------------------------------------------------
# The standard 8-connected grid A* (planner/standard.py)
# ------------------------------------------------------------------------------------------------
_MOVES8 = np.array([[1, 0], [1, 1], [0, 1], [-1, 1], [-1, 0], [-1, -1], [0, -1], [1, -1]], dtype=np.int64)


class GridResult(NamedTuple):
    """grid_astar's answer: code OK / EXHAUSTED / TIME_LIMIT, each node's parent (-1: none) with
    the goal as node ni * nj, and the expanded cells in order."""

    code: int
    parent: np.ndarray  # (ni * nj + 1,) int64
    expanded_ne_m: np.ndarray  # (E, 2)


@njit(cache=True)
def grid_astar(origin, grid_m, ok, zones, i_start, j_start, goal, t0, time_limit_s):
    """8-connected A* over the lattice points ok (ni, nj) (origin (2,) [m], spacing grid_m [m])
    from cell (i_start, j_start) to the goal position (2,) [m] (standard.py).

    Moves cost their length, each checked analytically; the heuristic is the straight-line
    distance; the goal joins from any node within one diagonal cell by a clear straight leg; ties
    deeper first, then first pushed. t0 [s]: time.perf_counter() at the start of the plan.
    Returns a GridResult."""
    ni, nj = ok.shape
    n = ni * nj
    gbest = np.full(n + 1, np.inf)
    parent = np.full(n + 1, -1, dtype=np.int64)
    closed = np.zeros(n + 1, dtype=np.bool_)
    hp = _new_heap(9 * (n + 1) + 9)
    expanded = np.empty((n, 2))
    n_exp = 0
    s_id = i_start * nj + j_start
    gbest[s_id] = 0.0
    p0n, p0e = origin[0] + grid_m * i_start, origin[1] + grid_m * j_start
    size = _hpush3(hp, 0, math.hypot(goal[0] - p0n, goal[1] - p0e), 0.0, 0.0, s_id)
    seq = 1
    diag = grid_m * math.sqrt(2.0) + 1e-9
    while size > 0:
        with objmode(now="float64"):
            now = time.perf_counter()
        if now - t0 > time_limit_s:
            return GridResult(TIME_LIMIT, parent, expanded[:n_exp])
        nid, size = _hpop3(hp, size)
        if closed[nid]:
            continue
        closed[nid] = True
        if nid == n:
            return GridResult(OK, parent, expanded[:n_exp])
        i, j = nid // nj, nid % nj
        p0n, p0e = origin[0] + grid_m * i, origin[1] + grid_m * j
        expanded[n_exp, 0], expanded[n_exp, 1] = p0n, p0e
        n_exp += 1
        g = gbest[nid]
        for m in range(9):
            if m < 8:
                i1, j1 = i + _MOVES8[m, 0], j + _MOVES8[m, 1]
                if i1 < 0 or i1 >= ni or j1 < 0 or j1 >= nj or not ok[i1, j1]:
                    continue
                c = i1 * nj + j1
                if closed[c]:
                    continue
                p1n, p1e = origin[0] + grid_m * i1, origin[1] + grid_m * j1
            else:
                if not math.hypot(goal[0] - p0n, goal[1] - p0e) <= diag:
                    continue
                c = n
                p1n, p1e = goal[0], goal[1]
            if not exact_line(p0n, p0e, p1n, p1e, zones):
                continue
            gn = g + math.hypot(p1n - p0n, p1e - p0e)
            if gn >= gbest[c]:
                continue
            gbest[c] = gn
            parent[c] = nid
            size = _hpush3(hp, size, gn + math.hypot(goal[0] - p1n, goal[1] - p1e), -gn, float(seq), c)
            seq += 1
    return GridResult(EXHAUSTED, parent, expanded[:n_exp])


_WARM = False


def warm_up() -> None:
    """Compile (or load from the cache) every kernel once per process, so that the time limit
    and the plan time measure the search, not the compiler. Idempotent and cheap after the first
    call; the first ever call on a machine compiles for ~1.5 minutes, later processes load in ~0.1 s."""
    global _WARM
    if _WARM:
        return
    z2 = np.zeros((0, 2))
    zi = np.zeros(0, dtype=np.int64)
    zf = np.zeros(0)
    zones = Zones(np.array([[0.0, 0.0], [100.0, 100.0]]), 1.0, z2, z2, zi, z2, zf, z2, zf)
    P = np.array([[10.0, 10.0, 0.3, 60.0, 20.0], [10.0, 10.0, 0.3, 0.0, 20.0]])
    free = np.full((6, 6), 40.0)
    lat = Lattice(np.zeros(2), 20.0, free, 2.0)
    check_prims(P, np.array([0, 1], dtype=np.int64), lat, zones)
    exact_prims(P, zones)
    free_field(np.ones((1, 2)), 40.0, zones)
    first_inside(zf, zf, np.zeros(4), 1e-3, zones)
    least_clearance(zf, zf, 1e-6, zones)
    pts, chi = np.zeros((1, 2)), np.zeros(1)
    goal = np.array([50.0, 50.0])
    dubins_lengths(pts, chi, goal, 0.0, 60.0)
    dubins_lengths_between(goal, 0.0, pts, chi, 60.0)
    shortest_words(pts, chi, pts + 100.0, chi, 60.0)
    turn = Turn(60.0, 13.0, 50.0)
    gl = Goal(goal, True, 0.0)
    cheaper_clear_word(0.0, 0.0, 0.0, 0.0, gl, True, 0.0, math.inf, turn, lat, zones)
    shortcut_plan(np.zeros(4), np.array([[20.0, 0.0], [40.0, 0.0], [50.0, 50.0]]), np.zeros(3), np.zeros(3),
                  np.full(3, 20.0), gl, 3, turn, lat, zones)
    point_lengths_lower_bound(pts, chi, goal, 60.0)
    gd = grid_distance(free, np.zeros(2), 20.0, goal, -1)
    corridor_mask(np.zeros((1, 2), dtype=np.int64), 6, 6, 20.0, 40.0, np.zeros((1, 2)))
    succ = Successors(
        np.array([[1, 0]], dtype=np.int64), np.zeros(1, dtype=np.int64), np.ones(1, dtype=np.int64), 1, 1.5, 2
    )
    search(
        lat,
        zones,
        succ,
        turn,
        gl,
        SearchSettings(0, 0, 0.0, 0.0, 0.0, HEUR_DUBINS, 1.5, gd, 1, 0, 4, 10, -1, math.inf, 0.0, math.inf, -1,
                       math.inf),
        new_start_memo(0),
    )
    grid_astar(np.zeros(2), 20.0, free >= 0, zones, 0, 0, goal, 0.0, math.inf)
    _WARM = True
