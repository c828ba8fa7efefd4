"""Compiled inner loops of the modified A* (numba): clearance of path pieces, Dubins words,
lattice successors and the Dubins heuristic, over plain float64 arrays.

Why compiled: the search expands a few hundred nodes of 6-9 successors and 6 analytic words
each; as numpy calls every step paid ~50 us of call overhead for a few microseconds of
arithmetic (profile flat at ~1.2 ms per expansion). These loops do the same arithmetic once per
element and stop at the first blocked sample.

Conventions as planner/geometry.py: (north, east) [m], heading clockwise from north [rad],
signed radius + = right turn. A prim is a row (n0, e0, h0, rho, L): start [m], heading [rad],
signed radius [m] (0 for a line), length [m]. Every function here has a plain numpy statement
(planner/geometry.py, planner/map.py, or tests/unit/planner/planner_reference.py: the search, the
clearance stages and the grid distance as they were before they were compiled), and
tests/unit/planner/test_kernels.py holds them equal on seeded random inputs.

The first call compiles (a few seconds, once per machine: cache=True keeps the machine code
beside this file); planner.kernels.warm_up() does it ahead of a timed run.
"""

from __future__ import annotations

import math

import numpy as np
import time

from numba import njit, objmode

TWO_PI = 2.0 * math.pi
STRAIGHT_REL = 1e-9  # as planner.geometry.STRAIGHT_REL

# prim status from check_prims
CLEAR, BLOCKED, UNDECIDED = 0, 1, 2
SPARSE = 4  # check_prims' first pass on long prims looks at every SPARSE-th stage-1 sample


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


@njit(cache=True, nogil=True)
def free_distance_point(qn, qe, cap_m, extent, margin_m, edge_a, edge_b, poly_start, poly_center, poly_radius,
                        circ_center, circ_radius):
    """min(clearance - margin, extent distance) [m] at q, exact where < cap_m, else >= cap_m
    (Inflated.free_distance_near for one point)."""
    f = min(qn - extent[0, 0], extent[1, 0] - qn, qe - extent[0, 1], extent[1, 1] - qe, cap_m)
    reach = margin_m + cap_m
    npoly = poly_start.shape[0]
    ne = edge_a.shape[0]
    for k in range(npoly):
        dc = math.hypot(qn - poly_center[k, 0], qe - poly_center[k, 1])
        if dc - poly_radius[k] >= reach:
            continue  # every edge is >= cap_m + margin away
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
        v = (-dmin if inside else dmin) - margin_m
        if v < f:
            f = v
    for k in range(circ_radius.shape[0]):
        v = math.hypot(qn - circ_center[k, 0], qe - circ_center[k, 1]) - circ_radius[k] - margin_m
        if v < f:
            f = v
    return f


@njit(cache=True, nogil=True)
def _sample(n0, e0, h0, inv_rho, u):
    """Point after arc length u along a prim: the chord u sinc(u k / 2) along h0 + u k / 2."""
    half = 0.5 * u * inv_rho
    chord = u if half == 0.0 else u * math.sin(half) / half
    ang = h0 + half
    return n0 + chord * math.cos(ang), e0 + chord * math.sin(ang)


@njit(cache=True, nogil=True)
def check_prims(P, group, origin, grid_m, free, fine_m, extent, margin_m, edge_a, edge_b, poly_start,
                poly_center, poly_radius, circ_center, circ_radius):
    """Status per prim (M,): CLEAR, BLOCKED or UNDECIDED (needs the analytic check).

    Stage 1: samples every <= grid/2 against the lattice free field (1-Lipschitz bounds); stage
    2, round the stage-1 samples it leaves open: samples every <= fine_m with the exact free
    distance. A sample with negative free distance proves a prim blocked; a sample whose free
    distance is >= half the sample spacing proves the stretch within half a spacing of it clear. group (M,): prims of one word share an id and are contiguous; once one of them is
    blocked all of them are (the caller asks whether the word is clear)."""
    m = P.shape[0]
    out = np.zeros(m, dtype=np.int8)
    ni, nj = free.shape
    ds = 0.5 * grid_m
    und = np.empty(max(1, int(math.ceil(P[:, 4].max() / ds)) + 1) if m else 1, dtype=np.int64)
    k = 0
    while k < m:
        # the contiguous run of this group
        g = group[k]
        stop = k + 1
        while stop < m and group[stop] == g:
            stop += 1
        blocked = False
        # a sparse pass over the whole group that can only find it blocked (most analytic
        # connections to the goal cross a zone somewhere: found at a quarter of the work)
        for q in range(k, stop):
            n0, e0, h0, rho, L = P[q, 0], P[q, 1], P[q, 2], P[q, 3], P[q, 4]
            ns = max(1, int(math.ceil(L / ds))) + 1
            if ns < 4 * SPARSE:
                continue
            inv = 0.0 if rho == 0.0 else 1.0 / rho
            step = L / (ns - 1)
            for s in range(SPARSE // 2, ns, SPARSE):
                qn, qe = _sample(n0, e0, h0, inv, s * step)
                ri = (qn - origin[0]) / grid_m
                rj = (qe - origin[1]) / grid_m
                ii = min(max(int(np.rint(ri)), 0), ni - 1)
                jj = min(max(int(np.rint(rj)), 0), nj - 1)
                if free[ii, jj] + grid_m * math.hypot(ri - ii, rj - jj) < 0.0:
                    blocked = True
                    break
            if blocked:
                break
        for q in range(k, stop):
            if blocked:
                break
            n0, e0, h0, rho, L = P[q, 0], P[q, 1], P[q, 2], P[q, 3], P[q, 4]
            inv = 0.0 if rho == 0.0 else 1.0 / rho
            ns = max(1, int(math.ceil(L / ds))) + 1
            step = L / (ns - 1)
            nu = 0  # stage-1 samples left undecided
            for s in range(ns):
                qn, qe = _sample(n0, e0, h0, inv, s * step)
                ri = (qn - origin[0]) / grid_m
                rj = (qe - origin[1]) / grid_m
                ii = min(max(int(np.rint(ri)), 0), ni - 1)
                jj = min(max(int(np.rint(rj)), 0), nj - 1)
                f = free[ii, jj]
                gap = grid_m * math.hypot(ri - ii, rj - jj)
                if f + gap < 0.0:
                    blocked = True
                    break
                if f - gap < 0.5 * step:
                    und[nu] = s
                    nu += 1
            if blocked:
                break
            # stage 1 proves clear the stretch within step / 2 of each decided sample; the
            # stretches round the undecided ones are sampled again every <= fine_m
            left = False
            for a in range(nu):
                u0 = max(0.0, (und[a] - 0.5) * step)
                u1 = min(L, (und[a] + 0.5) * step)
                nf = max(1, int(math.ceil((u1 - u0) / fine_m))) + 1
                fs = (u1 - u0) / (nf - 1)
                for t in range(nf):
                    qn, qe = _sample(n0, e0, h0, inv, u0 + t * fs)
                    f = free_distance_point(qn, qe, fine_m, extent, margin_m, edge_a, edge_b, poly_start,
                                            poly_center, poly_radius, circ_center, circ_radius)
                    if f < 0.0:
                        blocked = True
                        break
                    if f < 0.5 * fs:
                        left = True
                if blocked:
                    break
            if blocked:
                break
            if left:
                out[q] = UNDECIDED
        if blocked:
            for q in range(k, stop):
                out[q] = BLOCKED
        k = stop
    return out


@njit(cache=True, nogil=True)
def free_field(pts, cap_m, extent, margin_m, edge_a, edge_b, poly_start, poly_center, poly_radius, circ_center,
               circ_radius):
    """min(free distance, cap_m) [m] at points (N, 2) (Inflated.free_field)."""
    n = pts.shape[0]
    out = np.empty(n)
    for i in range(n):
        out[i] = free_distance_point(pts[i, 0], pts[i, 1], cap_m, extent, margin_m, edge_a, edge_b, poly_start,
                                     poly_center, poly_radius, circ_center, circ_radius)
    return out


# ------------------------------------------------------------------------------------------------
# Dubins paths
# ------------------------------------------------------------------------------------------------
_SIGNS = np.array([[1, 0, 1], [-1, 0, -1], [1, 0, -1], [-1, 0, 1], [1, -1, 1], [-1, 1, -1]], dtype=np.int64)


@njit(cache=True, nogil=True)
def dubins_tpq(alpha, beta, d, out):
    """Normalised pieces (t, p, q) of the six words (RSR, LSL, RSL, LSR, RLR, LRL) into out
    (6, 3); NaN rows where a word does not exist (planner.geometry._dubins_scalar)."""
    sa, ca, sb, cb = math.sin(alpha), math.cos(alpha), math.sin(beta), math.cos(beta)
    cab = math.cos(alpha - beta)
    d2 = d * d
    out[:, :] = np.nan
    p2 = 2.0 + d2 - 2.0 * cab + 2.0 * d * (sa - sb)
    if p2 >= 0:
        th = math.atan2(cb - ca, d + sa - sb)
        out[0, 0], out[0, 1], out[0, 2] = _mod2pi(th - alpha), math.sqrt(p2), _mod2pi(beta - th)
    p2 = 2.0 + d2 - 2.0 * cab + 2.0 * d * (sb - sa)
    if p2 >= 0:
        th = math.atan2(ca - cb, d - sa + sb)
        out[1, 0], out[1, 1], out[1, 2] = _mod2pi(alpha - th), math.sqrt(p2), _mod2pi(th - beta)
    p2 = -2.0 + d2 + 2.0 * cab + 2.0 * d * (sa + sb)
    if p2 >= 0:
        p = math.sqrt(p2)
        th = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        out[2, 0], out[2, 1], out[2, 2] = _mod2pi(th - alpha), p, _mod2pi(th - beta)
    p2 = d2 - 2.0 + 2.0 * cab - 2.0 * d * (sa + sb)
    if p2 >= 0:
        p = math.sqrt(p2)
        th = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        out[3, 0], out[3, 1], out[3, 2] = _mod2pi(alpha - th), p, _mod2pi(beta - th)
    tmp = (6.0 - d2 + 2.0 * cab + 2.0 * d * (sb - sa)) / 8.0
    if abs(tmp) <= 1.0:
        p = _mod2pi(TWO_PI - math.acos(tmp))
        t = _mod2pi(-alpha - math.atan2(ca - cb, d + sa - sb) + p / 2.0)
        out[4, 0], out[4, 1], out[4, 2] = t, p, _mod2pi(beta - alpha - t + p)
    tmp = (6.0 - d2 + 2.0 * cab + 2.0 * d * (sa - sb)) / 8.0
    if abs(tmp) <= 1.0:
        p = _mod2pi(TWO_PI - math.acos(tmp))
        t = _mod2pi(alpha - math.atan2(ca - cb, d - sa + sb) + p / 2.0)
        out[5, 0], out[5, 1], out[5, 2] = t, p, _mod2pi(alpha - beta - t + p)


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
def dubins_shortest(n0, e0, chi0, n1, e1, chi1, radius_m, tpq):
    """Shortest Dubins length [m] from pose 0 to pose 1 (tpq: a (6, 3) scratch array)."""
    dn, de = n1 - n0, e1 - e0
    theta = math.atan2(de, dn)
    dubins_tpq(_mod2pi(chi0 - theta), _mod2pi(chi1 - theta), math.hypot(dn, de) / radius_m, tpq)
    best = math.inf
    for w in range(6):
        t = tpq[w, 0] + tpq[w, 1] + tpq[w, 2]
        if t < best:  # NaN (no such word) compares False
            best = t
    return best * radius_m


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
        _turn_then_straight(pts[i, 0], pts[i, 1], chi[i], goal[0], goal[1], radius_m, tts)
        if np.isnan(tts[0, 0]) or np.isnan(tts[1, 0]):
            out[i] = math.hypot(goal[0] - pts[i, 0], goal[1] - pts[i, 1])
        else:
            out[i] = min(tts[0, 0] + tts[0, 1], tts[1, 0] + tts[1, 1])
    return out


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
def exact_prim(n0, e0, h0, rho, L, extent, margin_m, edge_a, edge_b, poly_start, poly_center, poly_radius,
               circ_center, circ_radius):
    """Analytic clearance of one prim against the inflated zones and the extent (stage 3)."""
    if rho == 0.0:
        return exact_line(n0, e0, n0 + L * math.cos(h0), e0 + L * math.sin(h0), extent, margin_m, edge_a, edge_b,
                          poly_start, poly_center, poly_radius, circ_center, circ_radius)
    return _exact_arc(n0, e0, h0, rho, L, extent, margin_m, edge_a, edge_b, poly_start, poly_center, poly_radius,
                      circ_center, circ_radius)


@njit(cache=True, nogil=True)
def exact_line(n0, e0, n1, e1, extent, margin_m, edge_a, edge_b, poly_start, poly_center, poly_radius, circ_center,
               circ_radius):
    """Analytic clearance of the segment (n0, e0)-(n1, e1) [m] (Inflated.lines_clear)."""
    for pn, pe in ((n0, e0), (n1, e1)):
        if not (pn >= extent[0, 0] and pn <= extent[1, 0] and pe >= extent[0, 1] and pe <= extent[1, 1]):
            return False
    return _exact_piece(n0, e0, n1, e1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, min(n0, n1), max(n0, n1), min(e0, e1),
                        max(e0, e1), margin_m, edge_a, edge_b, poly_start, poly_center, poly_radius, circ_center,
                        circ_radius)


@njit(cache=True, nogil=True)
def _exact_arc(n0, e0, h0, rho, L, extent, margin_m, edge_a, edge_b, poly_start, poly_center, poly_radius,
           circ_center, circ_radius):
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
    return _exact_piece(n0, e0, 0.0, 0.0, rho, cn, ce, r, phi0, dphi, lo_n, hi_n, lo_e, hi_e, margin_m, edge_a, edge_b,
                    poly_start, poly_center, poly_radius, circ_center, circ_radius)


@njit(cache=True, nogil=True)
def _exact_piece(n0, e0, n1, e1, rho, cn, ce, r, phi0, dphi, lo_n, hi_n, lo_e, hi_e, margin_m, edge_a, edge_b,
                 poly_start, poly_center, poly_radius, circ_center, circ_radius):
    """The zone part of the analytic check of a line (rho 0: n0, e0 to n1, e1) or an arc (centre,
    radius, start angle, sweep), with its bounding box lo..hi [m]."""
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
def exact_prims(P, extent, margin_m, edge_a, edge_b, poly_start, poly_center, poly_radius, circ_center, circ_radius):
    """Clear (M,) of prims (M, 5) by the analytic check alone."""
    out = np.empty(P.shape[0], dtype=np.bool_)
    for q in range(P.shape[0]):
        out[q] = exact_prim(P[q, 0], P[q, 1], P[q, 2], P[q, 3], P[q, 4], extent, margin_m, edge_a, edge_b, poly_start,
                            poly_center, poly_radius, circ_center, circ_radius)
    return out


# ------------------------------------------------------------------------------------------------
# Obstacle-aware grid distance (astar.grid_distance_to_goal)
# ------------------------------------------------------------------------------------------------
_MOVES = np.array([[1, 0], [0, 1], [1, 1], [1, -1], [2, 1], [1, 2], [2, -1], [1, -2],
                   [-1, 0], [0, -1], [-1, -1], [-1, 1], [-2, -1], [-1, -2], [-2, 1], [-1, 2]], dtype=np.int64)


@njit(cache=True, nogil=True)
def _push1(hk, hv, size, k, v):
    """Push k -> v onto a plain binary min-heap (hk keys, hv values); returns size + 1."""
    i = size
    while i > 0:
        par = (i - 1) >> 1
        if hk[par] <= k:
            break
        hk[i], hv[i] = hk[par], hv[par]
        i = par
    hk[i], hv[i] = k, v
    return size + 1


@njit(cache=True, nogil=True)
def _pop1(hk, hv, size):
    """Pop the smallest key: returns (value, size - 1)."""
    v = hv[0]
    size -= 1
    k, x = hk[size], hv[size]
    i = 0
    while True:
        c = 2 * i + 1
        if c >= size:
            break
        if c + 1 < size and hk[c + 1] < hk[c]:
            c += 1
        if k <= hk[c]:
            break
        hk[i], hv[i] = hk[c], hv[c]
        i = c
    if size > 0:
        hk[i], hv[i] = k, x
    return v, size


@njit(cache=True, nogil=True)
def grid_distance(free, origin, grid_m, goal):
    """16-connected shortest distance [m] from every lattice point to the goal through lattice
    points with free >= 0 (inf where cut off): the graph of astar.grid_distance_to_goal (the 8
    neighbours and the 8 knight moves, a knight move also needing the two cells its line passes
    between; the goal joined to the free points of the 4 x 4 cells around it)."""
    ni, nj = free.shape
    n = ni * nj
    ok = np.empty(n, dtype=np.bool_)
    for i in range(ni):
        for j in range(nj):
            ok[i * nj + j] = free[i, j] >= 0
    dist = np.full(n, np.inf)
    done = np.zeros(n, dtype=np.bool_)
    cap = 16 * n + 16
    hk = np.empty(cap)
    hv = np.empty(cap, dtype=np.int64)
    size = 0
    w = np.empty(16)
    for m in range(16):
        w[m] = grid_m * math.hypot(_MOVES[m, 0], _MOVES[m, 1])
    rel0, rel1 = (goal[0] - origin[0]) / grid_m, (goal[1] - origin[1]) / grid_m
    i0, j0 = int(math.floor(rel0)), int(math.floor(rel1))
    for i in range(i0 - 1, i0 + 3):
        for j in range(j0 - 1, j0 + 3):
            if 0 <= i < ni and 0 <= j < nj and ok[i * nj + j]:
                d = grid_m * math.hypot(rel0 - i, rel1 - j) + 1e-9
                if d < dist[i * nj + j]:
                    dist[i * nj + j] = d
                    size = _push1(hk, hv, size, d, i * nj + j)
    while size > 0:
        u, size = _pop1(hk, hv, size)
        if done[u]:
            continue  # a stale entry: u was settled at a smaller distance
        done[u] = True
        d = dist[u]
        ui, uj = u // nj, u % nj
        for m in range(16):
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
                size = _push1(hk, hv, size, nd, v)
    return dist.reshape(ni, nj)


# ------------------------------------------------------------------------------------------------
# The search (astar._plan_once)
# ------------------------------------------------------------------------------------------------
OK, EXHAUSTED, TIME_LIMIT, WORK_LIMIT, BUDGET = 0, 1, 2, 3, 4
HEUR_DUBINS, HEUR_EUCLIDEAN, HEUR_THESIS = 0, 1, 2
_G = 9.80665


@njit(cache=True, nogil=True)
def _heur(kind, pn, pe, chi, roll, goal, has_gh, gh, r_min, v_mps, kphi, tpq, tts):
    """Estimated remaining cost [m] from one pose (astar._heuristic)."""
    if kind == HEUR_EUCLIDEAN:
        return math.hypot(goal[0] - pn, goal[1] - pe)
    if kind == HEUR_DUBINS:
        if has_gh:
            return dubins_shortest(pn, pe, chi, goal[0], goal[1], gh, r_min, tpq)
        _turn_then_straight(pn, pe, chi, goal[0], goal[1], r_min, tts)
        if np.isnan(tts[0, 0]) or np.isnan(tts[1, 0]):
            return math.hypot(goal[0] - pn, goal[1] - pe)
        return min(tts[0, 0] + tts[0, 1], tts[1, 0] + tts[1, 1])
    # thesis eq. 3.13: one tangent arc to the goal plus the roll change onto it
    ct, st = math.cos(chi), math.sin(chi)
    dn, de = goal[0] - pn, goal[1] - pe
    a = dn * ct + de * st
    c = -dn * st + de * ct
    chord2 = a * a + c * c
    if abs(c) <= STRAIGHT_REL * math.sqrt(chord2):
        length = a if a >= 0 else 0.5 * math.pi * math.hypot(dn, de)
        phi = 0.0
    else:
        rho = chord2 / (2.0 * c)
        length = abs(rho * 2.0 * math.atan2(c, a))
        phi = math.atan(v_mps * v_mps / (_G * rho))
    return length + kphi * abs(phi - roll)


@njit(cache=True, nogil=True)
def _prim_clear(n0, e0, h0, rho, L, origin, grid_m, free, fine_m, extent, margin_m, edge_a, edge_b, poly_start,
                poly_center, poly_radius, circ_center, circ_radius, buf):
    buf[0, 0], buf[0, 1], buf[0, 2], buf[0, 3], buf[0, 4] = n0, e0, h0, rho, L
    st = check_prims(buf, np.zeros(1, dtype=np.int64), origin, grid_m, free, fine_m, extent, margin_m, edge_a, edge_b,
                     poly_start, poly_center, poly_radius, circ_center, circ_radius)[0]
    if st == CLEAR:
        return True
    if st == BLOCKED:
        return False
    return exact_prim(n0, e0, h0, rho, L, extent, margin_m, edge_a, edge_b, poly_start, poly_center, poly_radius,
                      circ_center, circ_radius)


@njit(cache=True, nogil=True)
def _less3(hk, hg, hq, a, b):
    return hk[a] < hk[b] or (hk[a] == hk[b] and (hg[a] < hg[b] or (hg[a] == hg[b] and hq[a] < hq[b])))


@njit(cache=True, nogil=True)
def _swap3(hk, hg, hq, hv, a, b):
    hk[a], hk[b] = hk[b], hk[a]
    hg[a], hg[b] = hg[b], hg[a]
    hq[a], hq[b] = hq[b], hq[a]
    hv[a], hv[b] = hv[b], hv[a]


@njit(cache=True, nogil=True)
def _hpush3(hk, hg, hq, hv, size, k, g, q, v):
    """Push (k, g, q) -> v onto the min-heap (lexicographic keys, as Python's heapq on tuples)."""
    i = size
    hk[i], hg[i], hq[i], hv[i] = k, g, q, v
    while i > 0:
        par = (i - 1) >> 1
        if not _less3(hk, hg, hq, i, par):
            break
        _swap3(hk, hg, hq, hv, i, par)
        i = par
    return size + 1


@njit(cache=True, nogil=True)
def _hpop3(hk, hg, hq, hv, size):
    """Pop the smallest entry: returns (node, size - 1)."""
    v = hv[0]
    size -= 1
    hk[0], hg[0], hq[0], hv[0] = hk[size], hg[size], hq[size], hv[size]
    i = 0
    while True:
        c = 2 * i + 1
        if c >= size:
            break
        if c + 1 < size and _less3(hk, hg, hq, c + 1, c):
            c += 1
        if not _less3(hk, hg, hq, c, i):
            break
        _swap3(hk, hg, hq, hv, i, c)
        i = c
    return v, size


@njit(cache=True, nogil=True)
def _word_scratch():
    """The scratch arrays _node_words fills: (tpq, tts, wsign, wlen, wcost, wlens, order)."""
    return (np.empty((6, 3)), np.empty((2, 3)), np.empty((6, 3), dtype=np.int64), np.empty((6, 3)), np.empty(6),
            np.empty(6), np.empty(6, dtype=np.int64))


@njit(cache=True, nogil=True)
def _node_words(pn, pe, h, roll, goal, has_gh, gh, r_min, phi_turn, kphi, tpq, tts, wsign, wlen, wcost, wlens, order,
                has_roll_out=False, roll_out=0.0):
    """The analytic connections from one pose into wsign/wlen (W, 3), cheapest first (ordered by
    length, then stably by eq. 3.10 cost from roll, plus the roll change onto roll_out when
    given: astar._words_by_cost, astar._word_cost); returns W."""
    nwords = 0
    if has_gh:
        dn, de = goal[0] - pn, goal[1] - pe
        theta = math.atan2(de, dn)
        dubins_tpq(_mod2pi(h - theta), _mod2pi(gh - theta), math.hypot(dn, de) / r_min, tpq)
        for w in range(6):
            if not np.isnan(tpq[w, 0]):
                order[nwords] = w
                nwords += 1
    else:
        _turn_then_straight(pn, pe, h, goal[0], goal[1], r_min, tts)
        for w in range(2):
            if not np.isnan(tts[w, 0]):
                order[nwords] = w
                nwords += 1
    for a in range(nwords):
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


@njit(cache=True, nogil=True)
def _word_clear(pn, pe, h, sign, lens, r_min, origin, grid_m, free, fine_m, extent, margin_m, edge_a, edge_b,
                poly_start, poly_center, poly_radius, circ_center, circ_radius, buf):
    """True when every piece (sign (3,), length (3,) [m]; pieces <= 1e-9 m skipped) of the word
    from pose (pn, pe, h) is clear; stops at the first blocked one."""
    n, e, hh = pn, pe, h
    for j in range(3):
        L = lens[j]
        if L <= 1e-9:
            continue
        rho = float(sign[j]) * r_min
        if not _prim_clear(n, e, hh, rho, L, origin, grid_m, free, fine_m, extent, margin_m, edge_a, edge_b,
                           poly_start, poly_center, poly_radius, circ_center, circ_radius, buf):
            return False
        if sign[j] == 0:
            n, e = n + L * math.cos(hh), e + L * math.sin(hh)
        else:
            cn, ce = n - rho * math.sin(hh), e + rho * math.cos(hh)
            hh = hh + L / rho
            n, e = cn + rho * math.sin(hh), ce - rho * math.cos(hh)
    return True


@njit(cache=True)
def cheaper_clear_word(pn, pe, h, roll_in, goal, has_gh, gh, has_roll_out, roll_out, max_cost, r_min, v_mps, kphi,
                       origin, grid_m, free, fine_m, extent, margin_m, edge_a, edge_b, poly_start, poly_center,
                       poly_radius, circ_center, circ_radius):
    """The cheapest clear analytic connection from pose (pn, pe, h) to goal (pose when has_gh)
    whose eq. 3.10 cost from roll_in (onto roll_out when given) is < max_cost - 1e-6 (the
    shortcut pass's test, astar.shortcut). Returns (n_candidates, found, sign (3,), len (3,) [m])."""
    phi_turn = math.atan(v_mps * v_mps / (_G * r_min))
    tpq, tts, wsign, wlen, wcost, wlens, order = _word_scratch()
    buf = np.empty((1, 5))
    nw = _node_words(pn, pe, h, roll_in, goal, has_gh, gh, r_min, phi_turn, kphi, tpq, tts, wsign, wlen, wcost, wlens,
                     order, has_roll_out, roll_out)
    ncand = 0
    for a in range(nw):
        if not wcost[a] < max_cost - 1e-6:
            continue
        ncand += 1
        npieces = 0
        for j in range(3):
            npieces += wlen[a, j] > 1e-9
        ok = _word_clear(pn, pe, h, wsign[a], wlen[a], r_min, origin, grid_m, free, fine_m, extent, margin_m, edge_a,
                         edge_b, poly_start, poly_center, poly_radius, circ_center, circ_radius, buf)
        if ok and npieces > 0:
            return ncand, True, wsign[a].copy(), wlen[a].copy()
    return ncand, False, np.zeros(3, dtype=np.int64), np.zeros(3)


@njit(cache=True, nogil=True)
def _grow(a, n):
    out = np.empty((n,) + a.shape[1:], dtype=a.dtype)
    out[:a.shape[0]] = a
    return out


@njit(cache=True)
def search(origin, grid_m, free, fine_m, extent, margin_m, edge_a, edge_b, poly_start, poly_center, poly_radius,
           circ_center, circ_radius, off, off_start, off_count, bins, i_start, j_start, h_start, roll_start, h_start_cost,
           goal, has_gh, gh, r_min, v_mps, kphi, max_sweep, heur_kind, heur_weight, gdist, gdist_mode,
           polish_expansions, batch_size, max_expansions, budget, shortest_from_start, t0, time_limit_s, fan_cells):
    """The modified A* search of astar._plan_once, step for step (same order, same ties).

    gdist (ni, nj) [m]: the obstacle-aware grid distance (non-finite values already replaced);
    gdist_mode 0 unused, 1 switched on at the first batch that reaches the heuristic (as the
    reference computes it lazily), 2 on from the start. max_expansions / budget < 0: none.
    t0 [s] is time.perf_counter() at the start of the plan; time_limit_s the hard limit.

    Returns (code, expansions, first_found, best_cost, sol_node, sol_sign (3,), sol_len (3,) [m],
    expanded (E, 2) [m], and the node store n_i, n_j, n_h, n_parent, n_straight, n_rho, n_sweep,
    n_len, n_line) with code OK when a path was found, else EXHAUSTED, TIME_LIMIT, WORK_LIMIT or
    BUDGET. fan_cells > 0 adds the start fan: from the start node, a minimum-radius turn then a
    straight line to every lattice point within fan_cells cells (n_line > 0: that straight [m]
    after a turn of n_sweep on radius n_rho); 0 is the reference search."""
    ni, nj = free.shape
    binw = TWO_PI / bins
    nkeys = ni * nj * bins
    closed = np.zeros(nkeys, dtype=np.bool_)
    best_g = np.full(nkeys, np.inf)
    cap = 1024
    n_i = np.empty(cap, dtype=np.int64)
    n_j = np.empty(cap, dtype=np.int64)
    n_h = np.empty(cap)
    n_roll = np.empty(cap)
    n_g = np.empty(cap)
    n_parent = np.empty(cap, dtype=np.int64)
    n_hv = np.empty(cap)
    n_dub = np.empty(cap)
    n_st = np.empty(cap, dtype=np.bool_)
    n_line = np.zeros(cap)  # > 0: a start-fan successor, turn of n_sweep then this much straight
    n_rho = np.empty(cap)
    n_sweep = np.empty(cap)
    n_len = np.empty(cap)
    hcap = 4096
    hk = np.empty(hcap)  # f
    hg = np.empty(hcap)  # -g: ties deeper first
    hq = np.empty(hcap)  # push order
    hv = np.empty(hcap, dtype=np.int64)  # node
    expanded = np.empty((1024, 2))
    n_exp = 0
    nn = 1
    n_i[0], n_j[0], n_h[0], n_roll[0], n_g[0], n_parent[0] = i_start, j_start, h_start, roll_start, 0.0, -1
    n_hv[0], n_dub[0] = h_start_cost, h_start_cost
    n_st[0], n_rho[0], n_sweep[0], n_len[0] = False, 0.0, 0.0, 0.0
    # heap entries keyed (f, -g, seq) -> node
    hsize = 1
    hk[0], hg[0], hq[0], hv[0] = h_start_cost, 0.0, 0.0, 0
    seq = 1
    best_g[(i_start * nj + j_start) * bins + int(_mod2pi(h_start) // binw) % bins] = 0.0
    best_cost = math.inf
    have_sol = False
    sol_node = -1
    sol_sign = np.zeros(3, dtype=np.int64)
    sol_len = np.zeros(3)
    first_found = 0
    polish_left = polish_expansions
    g_on = gdist_mode == 2
    phi_turn = math.atan(v_mps * v_mps / (_G * r_min))
    batch = np.empty(batch_size, dtype=np.int64)
    buf = np.empty((1, 5))
    tpq, tts, wsign, wlen, wcost, wlens, order = _word_scratch()
    ncand = off_count.max() + 2 * (2 * fan_cells + 1) ** 2
    c_i = np.empty(ncand, dtype=np.int64)
    c_j = np.empty(ncand, dtype=np.int64)
    c_rho = np.empty(ncand)
    c_sweep = np.empty(ncand)
    c_len = np.empty(ncand)
    c_st = np.empty(ncand, dtype=np.bool_)
    c_line = np.empty(ncand)
    code = EXHAUSTED
    while hsize > 0:
        if budget >= 0 and n_exp >= budget:
            code = BUDGET
            break
        with objmode(now="float64"):
            now = time.perf_counter()
        if now - t0 > time_limit_s:
            code = OK if have_sol else TIME_LIMIT
            break
        if max_expansions >= 0 and n_exp >= max_expansions:
            code = OK if have_sol else WORK_LIMIT
            break
        nb = 0
        while hsize > 0 and nb < batch_size:
            nid, hsize = _hpop3(hk, hg, hq, hv, hsize)
            if n_g[nid] + n_hv[nid] >= best_cost - 1e-9:
                continue
            key = (n_i[nid] * nj + n_j[nid]) * bins + int(_mod2pi(n_h[nid]) // binw) % bins
            if closed[key]:
                continue
            closed[key] = True
            batch[nb] = nid
            nb += 1
        if nb == 0:
            continue
        if n_exp + nb > expanded.shape[0]:
            expanded = _grow(expanded, 2 * expanded.shape[0] + nb)
        for q in range(nb):
            nid = batch[q]
            expanded[n_exp + q, 0] = origin[0] + grid_m * n_i[nid]
            expanded[n_exp + q, 1] = origin[1] + grid_m * n_j[nid]
        n_exp += nb
        bc0 = best_cost
        n_work = 0  # successor and word pieces looked at (the reference skips a batch without any)
        # analytic connections to the goal: each node's cheapest clear word
        for q in range(nb):
            nid = batch[q]
            pn, pe = origin[0] + grid_m * n_i[nid], origin[1] + grid_m * n_j[nid]
            if g_on and not gdist[n_i[nid], n_j[nid]] <= 1.0833 * n_dub[nid] + 2.0 * grid_m:
                continue
            nw = _node_words(pn, pe, n_h[nid], n_roll[nid], goal, has_gh, gh, r_min, phi_turn, kphi, tpq, tts,
                             wsign, wlen, wcost, wlens, order)
            found = False
            for a in range(nw):
                if not n_g[nid] + wcost[a] < bc0 - 1e-9:
                    continue
                npieces = 0
                for j in range(3):
                    if wlen[a, j] > 1e-9:
                        npieces += 1
                n_work += npieces
                if found or npieces == 0:
                    continue
                ok = _word_clear(pn, pe, n_h[nid], wsign[a], wlen[a], r_min, origin, grid_m, free, fine_m, extent,
                                 margin_m, edge_a, edge_b, poly_start, poly_center, poly_radius, circ_center,
                                 circ_radius, buf)
                if not ok:
                    continue
                found = True
                c = n_g[nid] + wcost[a]
                if c < best_cost - 1e-9:
                    if not have_sol:
                        first_found = n_exp
                    have_sol = True
                    best_cost = c
                    sol_node = nid
                    tot = 0.0
                    for j in range(3):
                        sol_sign[j] = wsign[a, j]
                        sol_len[j] = wlen[a, j]
                        tot += wlen[a, j]
                    if nid == 0 and tot <= shortest_from_start + 1e-9:
                        polish_left = 0
        # successors: feasible, not closed, clear
        ns = 0
        for q in range(nb):
            nid = batch[q]
            h0 = n_h[nid]
            ct, st = math.cos(h0), math.sin(h0)
            bi, bj = n_i[nid], n_j[nid]
            p0n, p0e = origin[0] + grid_m * bi, origin[1] + grid_m * bj
            kb = int(_mod2pi(h0) // binw) % bins
            nc = 0  # candidates (c_i, c_j, c_rho, c_sweep, c_len, c_st, c_line) of this node
            for o in range(off_start[kb], off_start[kb] + off_count[kb]):
                i1, j1 = bi + off[o, 0], bj + off[o, 1]
                if i1 < 0 or i1 >= ni or j1 < 0 or j1 >= nj:
                    continue
                dn = origin[0] + grid_m * i1 - p0n
                de = origin[1] + grid_m * j1 - p0e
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
                c_i[nc], c_j[nc], c_rho[nc], c_sweep[nc], c_len[nc], c_st[nc], c_line[nc] = i1, j1, rho, sweep, length, straight, 0.0
                nc += 1
            if nid == 0 and fan_cells > 0:
                # the start fan: a minimum-radius turn, then straight, to the lattice points around
                # the start (the tangent arcs cannot turn tightly; the start heading is arbitrary)
                for di in range(-fan_cells, fan_cells + 1):
                    for dj in range(-fan_cells, fan_cells + 1):
                        i1, j1 = bi + di, bj + dj
                        if i1 < 0 or i1 >= ni or j1 < 0 or j1 >= nj or (di == 0 and dj == 0):
                            continue
                        _turn_then_straight(p0n, p0e, h0, origin[0] + grid_m * i1, origin[1] + grid_m * j1, r_min, tts)
                        for w in range(2):
                            turn, tang = tts[w, 0], tts[w, 1]
                            if np.isnan(turn) or turn <= 1e-9 or tang <= 1e-9:
                                continue  # a plain arc or line: the lattice successors have it
                            sgn = 1.0 if w == 0 else -1.0
                            c_i[nc], c_j[nc], c_rho[nc], c_sweep[nc] = i1, j1, sgn * r_min, sgn * turn / r_min
                            c_len[nc], c_st[nc], c_line[nc] = turn + tang, False, tang
                            nc += 1
            for m in range(nc):
                i1, j1, rho, sweep, length, straight, line = c_i[m], c_j[m], c_rho[m], c_sweep[m], c_len[m], c_st[m], c_line[m]
                h1 = h0 + sweep
                key = (i1 * nj + j1) * bins + int(_mod2pi(h1) // binw) % bins
                if closed[key]:
                    continue
                ns += 1
                if line == 0.0:
                    if not _prim_clear(p0n, p0e, h0, rho, length, origin, grid_m, free, fine_m, extent, margin_m, edge_a,
                                       edge_b, poly_start, poly_center, poly_radius, circ_center, circ_radius, buf):
                        continue
                    roll1 = 0.0 if straight else math.atan(v_mps * v_mps / (_G * rho))
                    g1 = n_g[nid] + length + kphi * abs(roll1 - n_roll[nid])
                else:  # turn then straight: two pieces, level at the end
                    turn = length - line
                    if not _prim_clear(p0n, p0e, h0, rho, turn, origin, grid_m, free, fine_m, extent, margin_m, edge_a,
                                       edge_b, poly_start, poly_center, poly_radius, circ_center, circ_radius, buf):
                        continue
                    cn, ce = p0n - rho * st, p0e + rho * ct
                    if not _prim_clear(cn + rho * math.sin(h1), ce - rho * math.cos(h1), h1, 0.0, line, origin, grid_m,
                                       free, fine_m, extent, margin_m, edge_a, edge_b, poly_start, poly_center,
                                       poly_radius, circ_center, circ_radius, buf):
                        continue
                    phi = math.copysign(phi_turn, rho)
                    roll1 = 0.0
                    g1 = n_g[nid] + length + kphi * (abs(phi - n_roll[nid]) + abs(phi))
                # (the reference switches the grid distance on here, before any push)
                if gdist_mode == 1:
                    g_on = True
                pn1, pe1 = origin[0] + grid_m * i1, origin[1] + grid_m * j1
                hb = _heur(heur_kind, pn1, pe1, h1, roll1, goal, has_gh, gh, r_min, v_mps, kphi, tpq, tts)
                hh = max(hb, gdist[i1, j1]) if g_on else hb
                if g1 >= best_g[key] or g1 + hh >= best_cost - 1e-9:
                    continue
                best_g[key] = g1
                if nn == n_i.shape[0]:
                    m2 = 2 * nn
                    n_i, n_j, n_h, n_roll, n_g = _grow(n_i, m2), _grow(n_j, m2), _grow(n_h, m2), _grow(n_roll, m2), _grow(n_g, m2)
                    n_parent, n_hv, n_dub = _grow(n_parent, m2), _grow(n_hv, m2), _grow(n_dub, m2)
                    n_st, n_rho, n_sweep, n_len = _grow(n_st, m2), _grow(n_rho, m2), _grow(n_sweep, m2), _grow(n_len, m2)
                    n_line = _grow(n_line, m2)
                n_i[nn], n_j[nn], n_h[nn], n_roll[nn], n_g[nn], n_parent[nn] = i1, j1, h1, roll1, g1, nid
                n_hv[nn], n_dub[nn] = hh, hb
                n_st[nn], n_rho[nn], n_sweep[nn], n_len[nn], n_line[nn] = straight, rho, sweep, length, line
                if hsize == hk.shape[0]:
                    hk, hg, hq, hv = _grow(hk, 2 * hsize), _grow(hg, 2 * hsize), _grow(hq, 2 * hsize), _grow(hv, 2 * hsize)
                hsize = _hpush3(hk, hg, hq, hv, hsize, g1 + heur_weight * hh, -g1, float(seq), nn)
                seq += 1
                nn += 1
        n_work += ns
        if n_work == 0:
            continue
        if have_sol:
            polish_left -= nb
            if polish_left < 0:
                code = OK
                break
    if code == EXHAUSTED and have_sol:
        code = OK
    return (code, n_exp, first_found, best_cost, sol_node, sol_sign, sol_len, expanded[:n_exp], n_i[:nn], n_j[:nn],
            n_h[:nn], n_parent[:nn], n_st[:nn], n_rho[:nn], n_sweep[:nn], n_len[:nn], n_line[:nn])


# ------------------------------------------------------------------------------------------------
# The standard 8-connected grid A* (planner/standard.py)
# ------------------------------------------------------------------------------------------------
_MOVES8 = np.array([[1, 0], [1, 1], [0, 1], [-1, 1], [-1, 0], [-1, -1], [0, -1], [1, -1]], dtype=np.int64)


@njit(cache=True)
def grid_astar(origin, grid_m, ok, extent, margin_m, edge_a, edge_b, poly_start, poly_center, poly_radius,
               circ_center, circ_radius, i_start, j_start, goal, t0, time_limit_s):
    """8-connected A* over the lattice points ok (ni, nj) to the goal position (standard.py).

    Moves cost their length, each checked analytically; the heuristic is the straight-line
    distance; the goal joins from any node within one diagonal cell by a clear straight leg; ties
    deeper first, then first pushed. Returns (code OK / EXHAUSTED / TIME_LIMIT, parent (n + 1,)
    with the goal as node n, expanded (E, 2) [m])."""
    ni, nj = ok.shape
    n = ni * nj
    gbest = np.full(n + 1, np.inf)
    parent = np.full(n + 1, -1, dtype=np.int64)
    closed = np.zeros(n + 1, dtype=np.bool_)
    cap = 9 * (n + 1) + 9
    hk = np.empty(cap)
    hg = np.empty(cap)
    hq = np.empty(cap)
    hv = np.empty(cap, dtype=np.int64)
    expanded = np.empty((n, 2))
    n_exp = 0
    s_id = i_start * nj + j_start
    gbest[s_id] = 0.0
    p0n, p0e = origin[0] + grid_m * i_start, origin[1] + grid_m * j_start
    size = _hpush3(hk, hg, hq, hv, 0, math.hypot(goal[0] - p0n, goal[1] - p0e), 0.0, 0.0, s_id)
    seq = 1
    diag = grid_m * math.sqrt(2.0) + 1e-9
    while size > 0:
        with objmode(now="float64"):
            now = time.perf_counter()
        if now - t0 > time_limit_s:
            return TIME_LIMIT, parent, expanded[:n_exp]
        nid, size = _hpop3(hk, hg, hq, hv, size)
        if closed[nid]:
            continue
        closed[nid] = True
        if nid == n:
            return OK, parent, expanded[:n_exp]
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
            if not exact_line(p0n, p0e, p1n, p1e, extent, margin_m, edge_a, edge_b, poly_start, poly_center,
                              poly_radius, circ_center, circ_radius):
                continue
            gn = g + math.hypot(p1n - p0n, p1e - p0e)
            if gn >= gbest[c]:
                continue
            gbest[c] = gn
            parent[c] = nid
            size = _hpush3(hk, hg, hq, hv, size, gn + math.hypot(goal[0] - p1n, goal[1] - p1e), -gn, float(seq), c)
            seq += 1
    return EXHAUSTED, parent, expanded[:n_exp]


_WARM = False


def warm_up() -> None:
    """Compile (or load from the cache) every kernel once per process, so that the time limit
    and the plan time measure the search, not the compiler. Idempotent and cheap after the first
    call; the first ever call on a machine compiles for ~20 s, later processes load in ~0.1 s."""
    global _WARM
    if _WARM:
        return
    z2 = np.zeros((0, 2))
    zi = np.zeros(0, dtype=np.int64)
    zf = np.zeros(0)
    ext = np.array([[0.0, 0.0], [100.0, 100.0]])
    zones = (ext, 1.0, z2, z2, zi, z2, zf, z2, zf)
    P = np.array([[10.0, 10.0, 0.3, 60.0, 20.0], [10.0, 10.0, 0.3, 0.0, 20.0]])
    free = np.full((6, 6), 40.0)
    check_prims(P, np.array([0, 1], dtype=np.int64), np.zeros(2), 20.0, free, 2.0, *zones)
    exact_prims(P, *zones)
    free_field(np.ones((1, 2)), 40.0, *zones)
    pts, chi = np.zeros((1, 2)), np.zeros(1)
    goal = np.array([50.0, 50.0])
    dubins_lengths(pts, chi, goal, 0.0, 60.0)
    dubins_lengths_between(goal, 0.0, pts, chi, 60.0)
    cheaper_clear_word(0.0, 0.0, 0.0, 0.0, goal, True, 0.0, True, 0.0, math.inf, 60.0, 13.0, 50.0, np.zeros(2), 20.0, free,
                       2.0, *zones)
    point_lengths_lower_bound(pts, chi, goal, 60.0)
    gd = grid_distance(free, np.zeros(2), 20.0, goal)
    off = np.array([[1, 0]], dtype=np.int64)
    search(np.zeros(2), 20.0, free, 2.0, *zones, off, np.zeros(1, dtype=np.int64), np.ones(1, dtype=np.int64), 1, 0, 0,
           0.0, 0.0, 0.0, goal, True, 0.0, 60.0, 13.0, 50.0, 1.5, HEUR_DUBINS, 1.5, gd, 1, 0, 4, 10, -1, math.inf, 0.0,
           math.inf, 2)
    grid_astar(np.zeros(2), 20.0, free >= 0, *zones, 0, 0, goal, 0.0, math.inf)
    _WARM = True
