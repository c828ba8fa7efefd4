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


def _dubins_normalised(alpha, beta, d, ccc: bool = True):
    """Normalised Dubins pieces (t, p, q) of the six words (order _WORD_ORDER), vectorised.

    Arithmetic frame: start at the origin with angle alpha, goal at (d, 0) with angle beta, unit
    turn radius, counter-clockwise positive ('ccw' below = heading grows = a right turn here).
    Returns an array (6, 3, ...) with NaN where a word does not exist; with ccc=False the two
    turn-turn-turn words are left NaN (callers that only need the shortest may do so where
    d > 4: Shkel and Lumelsky's long-path case, where a CSC word is always shortest)."""
    sa, ca, sb, cb = np.sin(alpha), np.cos(alpha), np.sin(beta), np.cos(beta)
    cab = np.cos(alpha - beta)
    d2 = d * d
    out = []
    with np.errstate(invalid="ignore"):
        # ccw-straight-ccw
        p2 = 2.0 + d2 - 2.0 * cab + 2.0 * d * (sa - sb)
        th = np.arctan2(cb - ca, d + sa - sb)
        out.append((mod2pi(th - alpha), np.sqrt(p2), mod2pi(beta - th)))
        # cw-straight-cw
        p2 = 2.0 + d2 - 2.0 * cab + 2.0 * d * (sb - sa)
        th = np.arctan2(ca - cb, d - sa + sb)
        out.append((mod2pi(alpha - th), np.sqrt(p2), mod2pi(th - beta)))
        # ccw-straight-cw
        p2 = -2.0 + d2 + 2.0 * cab + 2.0 * d * (sa + sb)
        p = np.sqrt(p2)
        th = np.arctan2(-ca - cb, d + sa + sb) - np.arctan2(-2.0, p)
        out.append((mod2pi(th - alpha), p, mod2pi(th - beta)))
        # cw-straight-ccw
        p2 = d2 - 2.0 + 2.0 * cab - 2.0 * d * (sa + sb)
        p = np.sqrt(p2)
        th = np.arctan2(ca + cb, d - sa - sb) - np.arctan2(2.0, p)
        out.append((mod2pi(alpha - th), p, mod2pi(beta - th)))
        if not ccc:
            nan = np.full(np.shape(p), np.nan)
            return np.array(out + [(nan, nan, nan)] * 2)
        # ccw-cw-ccw
        tmp = (6.0 - d2 + 2.0 * cab + 2.0 * d * (sb - sa)) / 8.0
        p = mod2pi(TWO_PI - np.arccos(tmp))
        t = mod2pi(-alpha - np.arctan2(ca - cb, d + sa - sb) + p / 2.0)
        out.append((t, p, mod2pi(beta - alpha - t + p)))
        # cw-ccw-cw
        tmp = (6.0 - d2 + 2.0 * cab + 2.0 * d * (sa - sb)) / 8.0
        p = mod2pi(TWO_PI - np.arccos(tmp))
        t = mod2pi(alpha - np.arctan2(ca - cb, d - sa + sb) + p / 2.0)
        out.append((t, p, mod2pi(alpha - beta - t + p)))
    return np.array(out)


def _dubins_setup(p0, chi0, p1, chi1, radius_m):
    d = np.asarray(p1, dtype=float) - np.asarray(p0, dtype=float)
    dist = np.hypot(d[..., 0], d[..., 1]) / radius_m
    theta = np.arctan2(d[..., 1], d[..., 0])
    alpha = mod2pi(np.asarray(chi0, dtype=float) - theta)
    beta = mod2pi(np.asarray(chi1, dtype=float) - theta)
    return alpha, beta, dist


def dubins_lengths(p0_ne_m, chi0_rad, p1_ne_m, chi1_rad, radius_m: float) -> np.ndarray:
    """Length [m] of the shortest Dubins path from pose(s) 0 to pose(s) 1 (vectorised).

    p0/p1 (2,) or (K,2) [m], headings [rad], radius_m > 0 the minimum turn radius [m]."""
    alpha, beta, d = _dubins_setup(p0_ne_m, chi0_rad, p1_ne_m, chi1_rad, radius_m)
    tpq = _dubins_normalised(alpha, beta, d, ccc=bool(np.any(d <= 4.0)))  # see _dubins_normalised
    tot = tpq.sum(axis=1)
    return np.nanmin(tot, axis=0) * radius_m


def _dubins_scalar(alpha: float, beta: float, d: float):
    """Scalar _dubins_normalised in plain floats (faster than numpy for one pose pair)."""
    sa, ca, sb, cb = math.sin(alpha), math.cos(alpha), math.sin(beta), math.cos(beta)
    cab = math.cos(alpha - beta)
    d2 = d * d
    m = lambda x: x % TWO_PI  # noqa: E731
    out = []
    p2 = 2.0 + d2 - 2.0 * cab + 2.0 * d * (sa - sb)
    th = math.atan2(cb - ca, d + sa - sb)
    out.append((m(th - alpha), math.sqrt(p2), m(beta - th)) if p2 >= 0 else None)
    p2 = 2.0 + d2 - 2.0 * cab + 2.0 * d * (sb - sa)
    th = math.atan2(ca - cb, d - sa + sb)
    out.append((m(alpha - th), math.sqrt(p2), m(th - beta)) if p2 >= 0 else None)
    p2 = -2.0 + d2 + 2.0 * cab + 2.0 * d * (sa + sb)
    if p2 >= 0:
        p = math.sqrt(p2)
        th = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        out.append((m(th - alpha), p, m(th - beta)))
    else:
        out.append(None)
    p2 = d2 - 2.0 + 2.0 * cab - 2.0 * d * (sa + sb)
    if p2 >= 0:
        p = math.sqrt(p2)
        th = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        out.append((m(alpha - th), p, m(beta - th)))
    else:
        out.append(None)
    tmp = (6.0 - d2 + 2.0 * cab + 2.0 * d * (sb - sa)) / 8.0
    if abs(tmp) <= 1.0:
        p = m(TWO_PI - math.acos(tmp))
        t = m(-alpha - math.atan2(ca - cb, d + sa - sb) + p / 2.0)
        out.append((t, p, m(beta - alpha - t + p)))
    else:
        out.append(None)
    tmp = (6.0 - d2 + 2.0 * cab + 2.0 * d * (sa - sb)) / 8.0
    if abs(tmp) <= 1.0:
        p = m(TWO_PI - math.acos(tmp))
        t = m(alpha - math.atan2(ca - cb, d - sa + sb) + p / 2.0)
        out.append((t, p, m(alpha - beta - t + p)))
    else:
        out.append(None)
    return out


def dubins_words(p0_ne_m, chi0_rad: float, p1_ne_m, chi1_rad: float, radius_m: float):
    """All existing Dubins words from pose 0 to pose 1, shortest first.

    Returns a list of (name, ((turn_sign, length_m), (turn_sign, length_m), (turn_sign, length_m)))
    where turn_sign is +1 right / -1 left / 0 straight (pieces of zero length are kept)."""
    dn, de = float(p1_ne_m[0]) - float(p0_ne_m[0]), float(p1_ne_m[1]) - float(p0_ne_m[1])
    theta = math.atan2(de, dn)
    tpq = _dubins_scalar((chi0_rad - theta) % TWO_PI, (chi1_rad - theta) % TWO_PI, math.hypot(dn, de) / radius_m)
    out = []
    for k, name in enumerate(_WORD_ORDER):
        if tpq[k] is None:
            continue
        signs = DUBINS_WORDS[name]
        out.append((name, tuple((s, v * radius_m) for s, v in zip(signs, tpq[k]))))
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
