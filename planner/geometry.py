"""Pure 2-D geometry for the planner: tangent circles, arcs, Dubins paths, distances.

Frame: local horizontal (north, east) [m]; heading chi clockwise from north [rad], so a unit
heading vector is (cos chi, sin chi). Signed radius / curvature: + = right turn (heading grows).
In the (n, e) plane read as (x, y), heading is the ordinary counter-clockwise angle from x, so a
right turn is counter-clockwise in the arithmetic below.
"""

from __future__ import annotations

import math

import numpy as np

TWO_PI = 2.0 * math.pi
# A cross-track offset below this fraction of the chord is treated as straight ahead: the
# circle would be ~1e9 chords wide and its centre would lose all precision.
STRAIGHT_REL = 1e-9


def wrap_angle(a: float) -> float:
    """Angle [rad] wrapped to [-pi, pi)."""
    w = (float(a) + math.pi) % TWO_PI - math.pi
    return w if w < math.pi else -math.pi


def wrap_angles(a: np.ndarray) -> np.ndarray:
    """Vectorised wrap_angle: array [rad] wrapped to [-pi, pi)."""
    return (np.asarray(a, dtype=float) + np.pi) % TWO_PI - np.pi


def mod2pi(a):
    """Angle [rad] mapped to [0, 2 pi) (scalars or arrays)."""
    return np.mod(a, TWO_PI)


def coordinated_roll_rad(radius_m, airspeed_mps: float, g_mps2: float = 9.80665):
    """Bank of a level coordinated turn, thesis eq. 3.12: phi = atan(V^2 / (g R)), signed like R.

    radius_m: signed turn radius [m] (inf for straight flight -> 0); airspeed [m/s]."""
    if isinstance(radius_m, float) and radius_m != 0.0 and isinstance(airspeed_mps, (int, float)):
        return math.atan(airspeed_mps * airspeed_mps / (g_mps2 * radius_m))  # one number: ~30x cheaper
    r = np.asarray(radius_m, dtype=float)
    with np.errstate(divide="ignore"):
        out = np.arctan(airspeed_mps**2 / (g_mps2 * r))
    return float(out) if out.ndim == 0 else out


# --------------------------------------------------------------------------------------------
# Circle tangent to the heading through the next point (replaces thesis eqs 3.1-3.8)
# --------------------------------------------------------------------------------------------
def tangent_arcs(p0_ne_m, chi_rad, p1_ne_m):
    """Circle through p0 tangent to heading chi that passes through p1 (vectorised over p1).

    Closed forms: with d = p1 - p0, a = d.t (along track), c = d.n (cross track, + right),
    rho = (a^2 + c^2) / (2c), centre = p0 + rho n, swept heading 2 atan2(c, a).
    p0_ne_m (2,) or (K,2) [m], chi_rad scalar or (K,) [rad], p1_ne_m (K,2) [m].
    Returns (rho_m, center_ne_m, sweep_rad, length_m, straight) as arrays over K; rho is inf on
    straight legs (where the centre is NaN). Points straight behind get straight=True with a
    negative along-track distance, i.e. length < 0: callers must reject them."""
    p0 = np.asarray(p0_ne_m, dtype=float)
    p1 = np.atleast_2d(np.asarray(p1_ne_m, dtype=float))
    chi = np.asarray(chi_rad, dtype=float)
    ct, st = np.cos(chi), np.sin(chi)
    d = p1 - p0
    a = d[..., 0] * ct + d[..., 1] * st
    c = -d[..., 0] * st + d[..., 1] * ct
    chord2 = a * a + c * c
    straight = np.abs(c) <= STRAIGHT_REL * np.sqrt(chord2)
    cs = np.where(straight, 1.0, c)
    rho = np.where(straight, np.inf, chord2 / (2.0 * cs))
    sweep = np.where(straight, 0.0, 2.0 * np.arctan2(c, a))
    length = np.where(straight, a, np.abs(np.where(straight, 0.0, rho) * sweep))
    rfin = np.where(straight, np.nan, rho)
    center = np.stack([p0[..., 0] - rfin * st, p0[..., 1] + rfin * ct], axis=-1)
    return rho, center, sweep, length, straight


def arc_pose(center_ne_m, rho_m, heading_rad):
    """Point on a turn circle where the heading is heading_rad: C + rho (sin h, -cos h) [m]."""
    if isinstance(heading_rad, float) and isinstance(rho_m, float) and np.ndim(center_ne_m) == 1:  # one pose
        cn, ce = center_ne_m[0], center_ne_m[1]
        return np.array([cn + rho_m * math.sin(heading_rad), ce - rho_m * math.cos(heading_rad)])
    h = np.asarray(heading_rad, dtype=float)
    c = np.asarray(center_ne_m, dtype=float)
    return np.stack([c[..., 0] + rho_m * np.sin(h), c[..., 1] - rho_m * np.cos(h)], axis=-1)


def turn_center(p_ne_m, heading_rad: float, rho_m: float) -> np.ndarray:
    """Centre of the turn circle of signed radius rho [m] tangent to heading at p [m]."""
    return np.array([p_ne_m[0] - rho_m * math.sin(heading_rad), p_ne_m[1] + rho_m * math.cos(heading_rad)])


# --------------------------------------------------------------------------------------------
# Dubins paths (all six words), signed curvature
# --------------------------------------------------------------------------------------------
# A word is three turn signs: +1 right, -1 left, 0 straight. Names use the pilot's letters.
DUBINS_WORDS = {
    "RSR": (1, 0, 1),
    "LSL": (-1, 0, -1),
    "RSL": (1, 0, -1),
    "LSR": (-1, 0, 1),
    "RLR": (1, -1, 1),
    "LRL": (-1, 1, -1),
}
_WORD_ORDER = ("RSR", "LSL", "RSL", "LSR", "RLR", "LRL")

# The Dubins law below is stated once, in the subset numba compiles: planner.kernels compiles
# dubins_mod2pi, dubins_tpq and dubins_shortest from this code, and these uncompiled functions
# are geometry's own (dubins_words, dubins_lengths) and the kernels' test oracle.
#
# Angles within DUBINS_SNAP_RAD of 0 or 2 pi are 0 (as OMPL's mod2pi, DubinsStateSpace.cpp, snaps
# within 1e-7 below 0 and 5e-7 below 2 pi): a piece of -1e-16 rad that wraps to 2 pi is a full
# loop that is not there, so a goal straight ahead on the same heading cost d + 2 pi R (issue 18:
# 797 of 20,000 random such pairs). 1e-9 rad is ~1e6 times the round-off of the angles here (a
# few ulp of 2 pi, ~1e-15 rad; ~1e-12 rad for the differences of 10 km coordinates) and 6e-8 m
# of arc at R = 60 m (2e-6 m at the 2 km the schema allows): nothing flown is lost by it. The same
# bound in radii (d = distance / R) makes two poses identical (OMPL's dubins() special case).
DUBINS_SNAP_RAD = 1e-9


def dubins_mod2pi(a: float) -> float:
    """Angle a [rad] in [0, 2 pi), within DUBINS_SNAP_RAD of 0 or 2 pi snapped to 0."""
    m = a % TWO_PI
    if m < DUBINS_SNAP_RAD or TWO_PI - m < DUBINS_SNAP_RAD:
        return 0.0
    return m


def dubins_tpq(alpha: float, beta: float, d: float, out, ccc: bool = True) -> None:
    """Normalised Dubins pieces (t, p, q) of the six words (order _WORD_ORDER) into out (6, 3).

    Arithmetic frame: start at the origin with angle alpha, goal at (d, 0) with angle beta, unit
    turn radius, counter-clockwise positive ('ccw' = heading grows = a right turn here); alpha,
    beta in [0, 2 pi) (dubins_mod2pi). NaN rows where a word does not exist; with ccc False the
    two turn-turn-turn words are left NaN (callers that only need the shortest may do so where
    d > 4: Shkel and Lumelsky's long-path case, where a CSC word is always shortest). Identical
    poses (d and beta - alpha within DUBINS_SNAP_RAD of 0) give the straight (0, d, 0) alone."""
    out[:, :] = np.nan
    if d < DUBINS_SNAP_RAD and dubins_mod2pi(beta - alpha) == 0.0:
        out[0, 0], out[0, 1], out[0, 2] = 0.0, d, 0.0
        return
    sa, ca, sb, cb = math.sin(alpha), math.cos(alpha), math.sin(beta), math.cos(beta)
    cab = math.cos(alpha - beta)
    d2 = d * d
    p2 = 2.0 + d2 - 2.0 * cab + 2.0 * d * (sa - sb)  # ccw-straight-ccw
    if p2 >= 0:
        th = math.atan2(cb - ca, d + sa - sb)
        out[0, 0], out[0, 1], out[0, 2] = dubins_mod2pi(th - alpha), math.sqrt(p2), dubins_mod2pi(beta - th)
    p2 = 2.0 + d2 - 2.0 * cab + 2.0 * d * (sb - sa)  # cw-straight-cw
    if p2 >= 0:
        th = math.atan2(ca - cb, d - sa + sb)
        out[1, 0], out[1, 1], out[1, 2] = dubins_mod2pi(alpha - th), math.sqrt(p2), dubins_mod2pi(th - beta)
    p2 = -2.0 + d2 + 2.0 * cab + 2.0 * d * (sa + sb)  # ccw-straight-cw
    if p2 >= 0:
        p = math.sqrt(p2)
        th = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        out[2, 0], out[2, 1], out[2, 2] = dubins_mod2pi(th - alpha), p, dubins_mod2pi(th - beta)
    p2 = d2 - 2.0 + 2.0 * cab - 2.0 * d * (sa + sb)  # cw-straight-ccw
    if p2 >= 0:
        p = math.sqrt(p2)
        th = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        out[3, 0], out[3, 1], out[3, 2] = dubins_mod2pi(alpha - th), p, dubins_mod2pi(beta - th)
    if not ccc:
        return
    tmp = (6.0 - d2 + 2.0 * cab + 2.0 * d * (sb - sa)) / 8.0  # ccw-cw-ccw
    if abs(tmp) <= 1.0:
        p = dubins_mod2pi(TWO_PI - math.acos(tmp))
        t = dubins_mod2pi(-alpha - math.atan2(ca - cb, d + sa - sb) + p / 2.0)
        out[4, 0], out[4, 1], out[4, 2] = t, p, dubins_mod2pi(beta - alpha - t + p)
    tmp = (6.0 - d2 + 2.0 * cab + 2.0 * d * (sa - sb)) / 8.0  # cw-ccw-cw
    if abs(tmp) <= 1.0:
        p = dubins_mod2pi(TWO_PI - math.acos(tmp))
        t = dubins_mod2pi(alpha - math.atan2(ca - cb, d - sa + sb) + p / 2.0)
        out[5, 0], out[5, 1], out[5, 2] = t, p, dubins_mod2pi(alpha - beta - t + p)


def dubins_setup(n0: float, e0: float, chi0: float, n1: float, e1: float, chi1: float,
                 radius_m: float) -> tuple[float, float, float]:
    """(alpha, beta, d) of dubins_tpq for pose 0 -> pose 1 ([m], [rad]) at radius_m [m]."""
    dn, de = n1 - n0, e1 - e0
    theta = math.atan2(de, dn)
    return dubins_mod2pi(chi0 - theta), dubins_mod2pi(chi1 - theta), math.hypot(dn, de) / radius_m


def dubins_shortest(n0: float, e0: float, chi0: float, n1: float, e1: float, chi1: float, radius_m: float,
                    tpq, skip_ccc_beyond_4r: bool = False) -> float:
    """Shortest Dubins length [m] from pose 0 to pose 1 (tpq: a (6, 3) scratch array);
    skip_ccc_beyond_4r: leave the turn-turn-turn words out where they cannot be shortest."""
    alpha, beta, d = dubins_setup(n0, e0, chi0, n1, e1, chi1, radius_m)
    dubins_tpq(alpha, beta, d, tpq, not (skip_ccc_beyond_4r and d > 4.0))
    best = math.inf
    for w in range(6):
        t = tpq[w, 0] + tpq[w, 1] + tpq[w, 2]
        if t < best:  # NaN (no such word) compares False
            best = t
    return best * radius_m


def dubins_lengths(p0_ne_m, chi0_rad, p1_ne_m, chi1_rad, radius_m: float) -> np.ndarray:
    """Length [m] of the shortest Dubins path from pose(s) 0 to pose(s) 1 (broadcast over poses).

    p0/p1 (2,) or (K,2) [m], headings [rad], radius_m > 0 the minimum turn radius [m]."""
    p0, p1 = np.asarray(p0_ne_m, dtype=float), np.asarray(p1_ne_m, dtype=float)
    n0, e0, n1, e1, c0, c1 = np.broadcast_arrays(p0[..., 0], p0[..., 1], p1[..., 0], p1[..., 1],
                                                 np.asarray(chi0_rad, dtype=float), np.asarray(chi1_rad, dtype=float))
    out, tpq = np.empty(n0.shape), np.empty((6, 3))
    for k in np.ndindex(n0.shape):
        out[k] = dubins_shortest(float(n0[k]), float(e0[k]), float(c0[k]), float(n1[k]), float(e1[k]),
                                 float(c1[k]), float(radius_m), tpq, True)
    return out


def dubins_words(p0_ne_m, chi0_rad: float, p1_ne_m, chi1_rad: float, radius_m: float):
    """All existing Dubins words from pose 0 to pose 1, shortest first.

    Returns a list of (name, ((turn_sign, length_m), (turn_sign, length_m), (turn_sign, length_m)))
    where turn_sign is +1 right / -1 left / 0 straight (pieces of zero length are kept)."""
    tpq = np.empty((6, 3))
    dubins_tpq(*dubins_setup(float(p0_ne_m[0]), float(p0_ne_m[1]), float(chi0_rad), float(p1_ne_m[0]),
                             float(p1_ne_m[1]), float(chi1_rad), float(radius_m)), tpq)
    out = []
    for k, name in enumerate(_WORD_ORDER):
        t, p, q = tpq[k].tolist()
        if math.isnan(t):
            continue
        signs = DUBINS_WORDS[name]
        out.append((name, tuple((s, v * radius_m) for s, v in zip(signs, (t, p, q)))))
    out.sort(key=lambda w: w[1][0][1] + w[1][1][1] + w[1][2][1])
    return out


def turn_then_straight(p0_ne_m, chi0_rad: float, p1_ne_m, radius_m: float):
    """Turn-then-straight paths from a pose to a point with free arrival heading, shortest first.

    For each turn direction s (+1 right, -1 left) whose minimum-turn circle does not contain p1:
    (s, turn_length_m, straight_length_m). Radius [m]."""
    p0 = np.asarray(p0_ne_m, dtype=float)
    out = []
    for s in (1, -1):
        rho = s * radius_m
        c = turn_center(p0, chi0_rad, rho)
        v = np.asarray(p1_ne_m, dtype=float) - c
        dist = math.hypot(v[0], v[1])
        if dist < radius_m:
            continue
        tang = math.sqrt(max(dist * dist - radius_m * radius_m, 0.0))
        h = math.atan2(v[1], v[0]) + math.atan2(rho, tang)
        turn = mod2pi(h - chi0_rad) if s > 0 else mod2pi(chi0_rad - h)
        if turn > TWO_PI - 1e-12:  # already aligned: no turn, not a full circle
            turn = 0.0
        out.append((s, float(turn) * radius_m, tang))
    out.sort(key=lambda w: w[1] + w[2])
    return out


def point_lengths_lower_bound(p0_ne_m, chi0_rad, p1_ne_m, radius_m: float) -> np.ndarray:
    """Admissible length [m] from pose(s) to a point with free arrival heading (vectorised).

    The shorter turn-then-straight path where p1 lies outside both minimum-turn circles (then it
    is the optimum), else the straight-line distance (a lower bound)."""
    p0 = np.atleast_2d(np.asarray(p0_ne_m, dtype=float))
    chi = np.asarray(chi0_rad, dtype=float)
    p1 = np.asarray(p1_ne_m, dtype=float)
    best = np.full(p0.shape[0], np.inf)
    inside_any = np.zeros(p0.shape[0], dtype=bool)
    st, ct = np.sin(chi), np.cos(chi)
    for s in (1.0, -1.0):
        rho = s * radius_m
        cn, ce = p0[:, 0] - rho * st, p0[:, 1] + rho * ct
        vn, ve = p1[0] - cn, p1[1] - ce
        dist = np.hypot(vn, ve)
        inside = dist < radius_m
        inside_any |= inside
        tang = np.sqrt(np.maximum(dist * dist - radius_m * radius_m, 0.0))
        h = np.arctan2(ve, vn) + np.arctan2(rho, tang)
        turn = mod2pi(s * (h - chi))
        turn = np.where(turn > TWO_PI - 1e-12, 0.0, turn)
        best = np.minimum(best, np.where(inside, np.inf, turn * radius_m + tang))
    euclid = np.hypot(p1[0] - p0[:, 0], p1[1] - p0[:, 1])
    return np.where(inside_any, euclid, best)


# --------------------------------------------------------------------------------------------
# Distances (vectorised). Arcs are given by centre, radius r > 0, start angle phi0 of the radius
# vector (point = C + r (cos phi, sin phi) in (n, e)) and signed swept angle dphi.
# --------------------------------------------------------------------------------------------
def in_arc_range(psi, phi0, dphi):
    """True where the radius-vector angle psi lies on the arc from phi0 sweeping dphi [rad]."""
    u = mod2pi((psi - phi0) * np.where(dphi >= 0, 1.0, -1.0))
    return u <= np.abs(dphi) + 1e-12


def point_segment_distance(pts, a, b) -> np.ndarray:
    """Distance [m] from points pts (...,2) to segments a-b (...,2), broadcasting."""
    ab = b - a
    ap = pts - a
    den = ab[..., 0] ** 2 + ab[..., 1] ** 2
    t = np.clip((ap[..., 0] * ab[..., 0] + ap[..., 1] * ab[..., 1]) / np.where(den > 0, den, 1.0), 0.0, 1.0)
    dn = ap[..., 0] - t * ab[..., 0]
    de = ap[..., 1] - t * ab[..., 1]
    return np.hypot(dn, de)


def point_arc_distance(pts, center, r, phi0, dphi) -> np.ndarray:
    """Distance [m] from points (...,2) to circular arcs, broadcasting; exact."""
    v = pts - center
    dc = np.hypot(v[..., 0], v[..., 1])
    psi = np.arctan2(v[..., 1], v[..., 0])
    on = in_arc_range(psi, phi0, dphi)
    e0 = center + r[..., None] * np.stack([np.cos(phi0), np.sin(phi0)], axis=-1)
    phi1 = phi0 + dphi
    e1 = center + r[..., None] * np.stack([np.cos(phi1), np.sin(phi1)], axis=-1)
    d0 = np.hypot(pts[..., 0] - e0[..., 0], pts[..., 1] - e0[..., 1])
    d1 = np.hypot(pts[..., 0] - e1[..., 0], pts[..., 1] - e1[..., 1])
    return np.where(on, np.abs(dc - r), np.minimum(d0, d1))


def segments_intersect(a, b, c, d) -> np.ndarray:
    """True where closed segments a-b and c-d intersect (broadcasting, (...,2) arrays)."""

    def orient(p, q, r):
        return (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1]) - (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0])

    o1, o2 = orient(a, b, c), orient(a, b, d)
    o3, o4 = orient(c, d, a), orient(c, d, b)
    proper = (o1 * o2 < 0) & (o3 * o4 < 0)

    def on_seg(p, q, r, o):  # r on segment p-q given orient == 0
        return (o == 0) & (np.minimum(p[..., 0], q[..., 0]) <= r[..., 0]) & (
            r[..., 0] <= np.maximum(p[..., 0], q[..., 0])) & (np.minimum(p[..., 1], q[..., 1]) <= r[..., 1]) & (
            r[..., 1] <= np.maximum(p[..., 1], q[..., 1]))

    return proper | on_seg(a, b, c, o1) | on_seg(a, b, d, o2) | on_seg(c, d, a, o3) | on_seg(c, d, b, o4)


def segment_segment_distance(a, b, c, d) -> np.ndarray:
    """Distance [m] between segments a-b and c-d (broadcasting); 0 where they intersect."""
    m = np.minimum(
        np.minimum(point_segment_distance(a, c, d), point_segment_distance(b, c, d)),
        np.minimum(point_segment_distance(c, a, b), point_segment_distance(d, a, b)),
    )
    return np.where(segments_intersect(a, b, c, d), 0.0, m)


def arc_segment_distance(center, r, phi0, dphi, a, b) -> np.ndarray:
    """Exact distance [m] between circular arcs and segments a-b (broadcasting).

    The minimum is at an intersection (0), at an end point of either curve, or at the arc point
    whose radius is perpendicular to the segment (the only interior-interior critical point)."""
    phi1 = phi0 + dphi
    ca = np.stack([np.cos(phi0), np.sin(phi0)], axis=-1)
    cb = np.stack([np.cos(phi1), np.sin(phi1)], axis=-1)
    rr = r[..., None]
    e0 = center + rr * ca
    e1 = center + rr * cb
    best = np.minimum(point_segment_distance(e0, a, b), point_segment_distance(e1, a, b))
    best = np.minimum(best, point_arc_distance(a, center, r, phi0, dphi))
    best = np.minimum(best, point_arc_distance(b, center, r, phi0, dphi))
    ab = b - a
    ln = np.hypot(ab[..., 0], ab[..., 1])
    lns = np.where(ln > 0, ln, 1.0)
    un, ue = ab[..., 0] / lns, ab[..., 1] / lns  # unit direction
    nn, ne = -ue, un  # unit normal
    # intersections of the full circle with the segment's line, kept if on both pieces
    fn, fe = a[..., 0] - center[..., 0], a[..., 1] - center[..., 1]
    bq = fn * un + fe * ue
    cq = fn * fn + fe * fe - r * r
    disc = bq * bq - cq
    sq = np.sqrt(np.maximum(disc, 0.0))
    for sgn in (-1.0, 1.0):
        t = -bq + sgn * sq  # distance along the segment [m]
        pn, pe = fn + t * un, fe + t * ue
        hit = (disc >= 0) & (t >= 0) & (t <= ln) & in_arc_range(np.arctan2(pe, pn), phi0, dphi)
        best = np.where(hit, 0.0, best)
        # perpendicular critical points C +- r n
        qn, qe = center[..., 0] + sgn * r * nn, center[..., 1] + sgn * r * ne
        ok = in_arc_range(np.arctan2(sgn * ne, sgn * nn), phi0, dphi)
        tq = (qn - a[..., 0]) * un + (qe - a[..., 1]) * ue
        ok &= (tq >= 0) & (tq <= ln)
        dq = np.abs((qn - a[..., 0]) * nn + (qe - a[..., 1]) * ne)
        best = np.where(ok, np.minimum(best, dq), best)
    return best


def arc_bbox(center, r, phi0, dphi):
    """Exact axis-aligned bounds ((n_min, e_min), (n_max, e_max)) of arcs, vectorised (M,)."""
    phi1 = phi0 + dphi
    pts_n = [center[:, 0] + r * np.cos(phi0), center[:, 0] + r * np.cos(phi1)]
    pts_e = [center[:, 1] + r * np.sin(phi0), center[:, 1] + r * np.sin(phi1)]
    nmin, nmax = np.minimum(*pts_n), np.maximum(*pts_n)
    emin, emax = np.minimum(*pts_e), np.maximum(*pts_e)
    for ang, axis, sgn in ((0.0, 0, 1), (math.pi, 0, -1), (math.pi / 2, 1, 1), (-math.pi / 2, 1, -1)):
        inside = in_arc_range(np.full_like(phi0, ang), phi0, dphi)
        val = center[:, axis] + sgn * r
        if axis == 0:
            nmax = np.where(inside & (sgn > 0), np.maximum(nmax, val), nmax)
            nmin = np.where(inside & (sgn < 0), np.minimum(nmin, val), nmin)
        else:
            emax = np.where(inside & (sgn > 0), np.maximum(emax, val), emax)
            emin = np.where(inside & (sgn < 0), np.minimum(emin, val), emin)
    return np.stack([nmin, emin], axis=-1), np.stack([nmax, emax], axis=-1)
