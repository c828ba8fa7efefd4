"""The no-fly map: an extent plus polygon and circle zones, and exact collision checks.

Frame: local horizontal (north, east) [m]. Zones are stored un-inflated; `Inflated` is the map
grown by a margin (the Minkowski sum with a disc), against which whole lines and arcs are checked
exactly, not only at samples. Polygons may be given in either winding order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from skyscout.planner import geometry as geo


@dataclass(frozen=True, eq=False)
class PolygonZone:
    """A simple polygon no-fly zone; vertices (k, 2) in (north, east) [m], not repeated at the end."""

    vertices_ne_m: np.ndarray


@dataclass(frozen=True, eq=False)
class CircleZone:
    """A circular no-fly zone: centre (2,) in (north, east) [m] and radius [m]."""

    center_ne_m: np.ndarray
    radius_m: float


def _polygon_self_intersects(v: np.ndarray) -> bool:
    """Non-adjacent edges meet, or adjacent edges fold back onto each other. Short outlines: every
    pair (_small_polygon_self_intersects); longer ones: a sweep along north, where only edge pairs
    whose bounding boxes overlap get the exact test (orientation signs, and collinear touching), in
    blocks, so a 10,000-vertex outline takes milliseconds, not the O(n^2) Python pairs' 100 s."""
    v = np.asarray(v, dtype=float)
    if len(v) <= SMALL_POLYGON:
        return _small_polygon_self_intersects(v.tolist())
    return _sweep_self_intersects(v)


def _sweep_self_intersects(v: np.ndarray) -> bool:
    """_polygon_self_intersects by the sweep, for any number of vertices (the all-pairs test of
    _small_polygon_self_intersects is its oracle in the tests)."""
    k = len(v)
    a, b, p = v, np.roll(v, -1, axis=0), np.roll(v, 1, axis=0)
    cross = (a[:, 0] - p[:, 0]) * (b[:, 1] - a[:, 1]) - (a[:, 1] - p[:, 1]) * (b[:, 0] - a[:, 0])
    dot = (a[:, 0] - p[:, 0]) * (b[:, 0] - a[:, 0]) + (a[:, 1] - p[:, 1]) * (b[:, 1] - a[:, 1])
    if np.any((cross == 0) & (dot < 0)):
        return True
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    order = np.argsort(lo[:, 0], kind="stable")
    lo_sorted = lo[order, 0]
    # edge order[s] meets only edges order[s + 1 .. last[s] - 1] in north (sorted by lo_n)
    last = np.searchsorted(lo_sorted, hi[order, 0], side="right")
    count = np.maximum(last - np.arange(k) - 1, 0)
    bounds = np.concatenate(([0], np.cumsum(count)))
    block = 1 << 20  # pairs per vectorised block
    s0 = 0
    while s0 < k:
        s1 = int(np.searchsorted(bounds, bounds[s0] + block, side="right")) - 1
        s1 = min(max(s1, s0 + 1), k)
        n_pairs = int(bounds[s1] - bounds[s0])
        if n_pairs:
            si = np.repeat(np.arange(s0, s1), count[s0:s1])
            sj = si + 1 + np.arange(n_pairs) - np.repeat(bounds[s0:s1] - bounds[s0], count[s0:s1])
            i, j = order[si], order[sj]
            keep = (lo[j, 1] <= hi[i, 1]) & (lo[i, 1] <= hi[j, 1])  # east overlap
            d = np.abs(i - j)
            keep &= (d != 1) & (d != k - 1)  # neighbours share a vertex
            if keep.any() and _segments_cross_any(a[i[keep]], b[i[keep]], a[j[keep]], b[j[keep]]):
                return True
        s0 = s1
    return False


SMALL_POLYGON = 32  # vertices up to which the pairs are tested one by one in Python floats (no array set-up)


def _small_polygon_self_intersects(v: list) -> bool:
    """_polygon_self_intersects for a short outline v [[n, e], ...]: every pair of non-adjacent edges
    by the same predicates as _segments_cross_any, in Python floats (IEEE doubles, the same operations
    in the same order: the same verdicts), ~20 us for a rectangle against ~100 us of array set-up."""
    k = len(v)
    for i in range(k):
        (pn, pe), (an, ae), (bn, be) = v[i - 1], v[i], v[(i + 1) % k]
        if (an - pn) * (be - ae) - (ae - pe) * (bn - an) == 0 and (an - pn) * (bn - an) + (ae - pe) * (be - ae) < 0:
            return True
    for i in range(k):
        a, b = v[i], v[(i + 1) % k]
        for j in range(i + 2, k):
            if j == k - 1 and i == 0:
                continue  # neighbours share a vertex
            if _segments_meet(a, b, v[j], v[(j + 1) % k]):
                return True
    return False


def _segments_meet(a, b, c, d) -> bool:
    """One pair of _segments_cross_any, in Python floats."""
    def orient(p, q, r):
        return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])

    def on_seg(p, q, r):
        return min(p[0], q[0]) <= r[0] <= max(p[0], q[0]) and min(p[1], q[1]) <= r[1] <= max(p[1], q[1])

    o1, o2, o3, o4 = orient(a, b, c), orient(a, b, d), orient(c, d, a), orient(c, d, b)
    return ((o1 * o2 < 0 and o3 * o4 < 0) or (o1 == 0 and on_seg(a, b, c)) or (o2 == 0 and on_seg(a, b, d))
            or (o3 == 0 and on_seg(c, d, a)) or (o4 == 0 and on_seg(c, d, b)))


def _segments_cross_any(a, b, c, d) -> bool:
    """Any pair of segments a-b, c-d (M, 2) meets: proper crossings, and an end lying on the other
    segment (orientation 0 within its box)."""
    def orient(p, q, r):
        return (q[:, 0] - p[:, 0]) * (r[:, 1] - p[:, 1]) - (q[:, 1] - p[:, 1]) * (r[:, 0] - p[:, 0])

    def on_seg(p, q, r):
        return ((np.minimum(p[:, 0], q[:, 0]) <= r[:, 0]) & (r[:, 0] <= np.maximum(p[:, 0], q[:, 0]))
                & (np.minimum(p[:, 1], q[:, 1]) <= r[:, 1]) & (r[:, 1] <= np.maximum(p[:, 1], q[:, 1])))

    o1, o2, o3, o4 = orient(a, b, c), orient(a, b, d), orient(c, d, a), orient(c, d, b)
    hit = ((o1 * o2 < 0) & (o3 * o4 < 0)) | ((o1 == 0) & on_seg(a, b, c)) | ((o2 == 0) & on_seg(a, b, d)) \
        | ((o3 == 0) & on_seg(c, d, a)) | ((o4 == 0) & on_seg(c, d, b))
    return bool(hit.any())


@dataclass(frozen=True, eq=False)
class NoFlyMap:
    """Map extent and un-inflated no-fly zones.

    extent_ne_m: (2, 2) [[n_min, e_min], [n_max, e_max]] [m]; zones: PolygonZone | CircleZone."""

    extent_ne_m: np.ndarray
    zones: tuple

    def problems(self) -> list[tuple[str, str]]:
        """What is wrong with the map, as (key path, reason); empty when the map is usable."""
        out: list[tuple[str, str]] = []
        ext = np.asarray(self.extent_ne_m, dtype=float)
        ext_ok = ext.shape == (2, 2) and np.isfinite(ext).all()
        if not ext_ok:
            out.append(("map.extent_ne_m", "must be [[north_min, east_min], [north_max, east_max]] of finite numbers"))
        elif not (ext[1, 0] > ext[0, 0] and ext[1, 1] > ext[0, 1]):
            out.append(("map.extent_ne_m", "maximum must exceed minimum on both axes"))
            ext_ok = False
        for i, z in enumerate(self.zones):
            if isinstance(z, PolygonZone):
                key = f"no_fly[{i}].polygon_ne_m"
                v = np.asarray(z.vertices_ne_m, dtype=float)
                if v.ndim != 2 or v.shape[1] != 2:
                    out.append((key, "must be a list of [north, east] pairs"))
                    continue
                if not np.isfinite(v).all():
                    out.append((key, "vertices must be finite"))
                    continue
                if len(v) < 3:
                    out.append((key, f"needs at least 3 vertices, has {len(v)}"))
                    continue
                if np.any(np.all(v == np.roll(v, -1, axis=0), axis=1)):
                    out.append((key, "repeated consecutive vertex"))
                elif _polygon_self_intersects(v):
                    out.append((key, "self-intersecting polygon"))
                elif abs(_polygon_area(v)) == 0.0:
                    out.append((key, "zero area"))
                # a polygon may cross the map edge (an area larger than the operating box, a
                # wall running off the map), as a circle may: planning uses the part inside
                # the extent, clearance is measured to the whole zone
                if ext_ok and not (np.all(v.min(axis=0) <= ext[1]) and np.all(v.max(axis=0) >= ext[0])):
                    out.append((key, "polygon entirely outside the map extent"))
            elif isinstance(z, CircleZone):
                key = f"no_fly[{i}].circle"
                c = np.asarray(z.center_ne_m, dtype=float)
                r = float(z.radius_m)
                if c.shape != (2,) or not np.isfinite(c).all():
                    out.append((f"{key}.center_ne_m", "must be a finite [north, east] pair"))
                    continue
                if not math.isfinite(r) or r <= 0:
                    out.append((f"{key}.radius_m", "must be a finite number > 0"))
                    continue
                if ext_ok and not _inside_box(c, ext):
                    out.append((f"{key}.center_ne_m", "centre outside the map extent"))
            else:
                out.append((f"no_fly[{i}]", "must be a polygon or a circle zone"))
        return out

    def clearance_m(self, pts_ne_m) -> np.ndarray:
        """Signed distance [m] from points (N, 2) to the nearest un-inflated zone (negative inside).

        +inf when the map has no zones."""
        return Inflated.build(self, 0.0).signed_clearance(np.atleast_2d(np.asarray(pts_ne_m, dtype=float)))

    def inside_extent(self, pts_ne_m) -> np.ndarray:
        """True where points (N, 2) [m] lie inside the closed extent."""
        p = np.atleast_2d(np.asarray(pts_ne_m, dtype=float))
        ext = np.asarray(self.extent_ne_m, dtype=float)
        return (p[:, 0] >= ext[0, 0]) & (p[:, 0] <= ext[1, 0]) & (p[:, 1] >= ext[0, 1]) & (p[:, 1] <= ext[1, 1])


def _inside_box(p, ext) -> bool:
    return bool(ext[0, 0] <= p[0] <= ext[1, 0] and ext[0, 1] <= p[1] <= ext[1, 1])


def _polygon_area(v: np.ndarray) -> float:
    n, e = v[:, 0], v[:, 1]
    return 0.5 * float(np.dot(n, np.roll(e, -1)) - np.dot(e, np.roll(n, -1)))


class Zones(NamedTuple):
    """The inflated zones as every planner.kernels kernel takes them (Inflated.kernel_zones):
    positions (north, east) [m]. A polygon k owns edges poly_start[k] up to the next one's."""
    extent_ne_m: np.ndarray  # (2, 2) rows min, max
    margin_m: float  # clearance every path piece must keep from the raw zones
    edge_a_ne_m: np.ndarray  # (E, 2) polygon edge starts
    edge_b_ne_m: np.ndarray  # (E, 2) polygon edge ends
    poly_start: np.ndarray  # (P,) int64 first edge of each polygon
    poly_center_ne_m: np.ndarray  # (P, 2) centre of each polygon's bounding circle
    poly_radius_m: np.ndarray  # (P,) its radius
    circ_center_ne_m: np.ndarray  # (C, 2) circle zones
    circ_radius_m: np.ndarray  # (C,)


@dataclass(frozen=True, eq=False)
class Inflated:
    """A NoFlyMap compiled into flat arrays for exact checks against the zones grown by margin_m.

    A piece of path is clear when it stays inside the extent and its distance to every
    un-inflated zone is >= margin_m (touching the inflated boundary is allowed; a zero margin is
    checked as 1e-6 m so that crossing an edge, at distance 0, is never clear)."""

    extent_ne_m: np.ndarray  # (2, 2)
    margin_m: float
    edge_a: np.ndarray  # (E, 2) polygon edge starts
    edge_b: np.ndarray  # (E, 2) polygon edge ends
    edge_poly: np.ndarray  # (E,) polygon index of each edge
    poly_start: np.ndarray  # (P,) first edge index of each polygon
    poly_center: np.ndarray  # (P, 2) bounding-circle centre
    poly_radius: np.ndarray  # (P,) bounding-circle radius
    circ_center: np.ndarray  # (C, 2)
    circ_radius: np.ndarray  # (C,)

    MIN_MARGIN_M = 1e-6  # [m] smallest margin checked (see build)
    # [m] kept from a 1-Lipschitz bound on the signed clearance when points are skipped by it (the zone
    # checks, the least clearance): the round-off of a clearance on a map of kilometres is ~1e-11 m
    LIPSCHITZ_SLACK_M = 1e-6

    @staticmethod
    def build(world: NoFlyMap, margin_m: float) -> "Inflated":
        """Compile world for checks at margin_m [m] (0 gives the raw zones)."""
        ea, eb, ep, ps, pc, pr, cc, cr = [], [], [], [], [], [], [], []
        for z in world.zones:
            if isinstance(z, PolygonZone):
                v = np.asarray(z.vertices_ne_m, dtype=float)
                ps.append(len(ea))
                for i in range(len(v)):
                    ea.append(v[i])
                    eb.append(v[(i + 1) % len(v)])
                    ep.append(len(pc))
                ctr = 0.5 * (v.min(axis=0) + v.max(axis=0))
                pc.append(ctr)
                pr.append(float(np.max(np.hypot(*(v - ctr).T))))
            else:
                cc.append(np.asarray(z.center_ne_m, dtype=float))
                cr.append(float(z.radius_m))

        def arr(x, shape):
            return np.asarray(x, dtype=float).reshape(shape)

        return Inflated(
            extent_ne_m=np.asarray(world.extent_ne_m, dtype=float),
            # a piece crossing an edge has distance 0 to it: with no margin it would pass the
            # distance test, so the margin is never below a micrometre
            margin_m=max(float(margin_m), Inflated.MIN_MARGIN_M),
            edge_a=arr(ea, (-1, 2)),
            edge_b=arr(eb, (-1, 2)),
            edge_poly=np.asarray(ep, dtype=int),
            poly_start=np.asarray(ps, dtype=int),
            poly_center=arr(pc, (-1, 2)),
            poly_radius=arr(pr, (-1,)),
            circ_center=arr(cc, (-1, 2)),
            circ_radius=arr(cr, (-1,)),
        )

    def kernel_zones(self) -> Zones:
        """The inflated zones as planner.kernels takes them, contiguous float64 / int64."""
        f = lambda a: np.ascontiguousarray(a, dtype=float)  # noqa: E731
        return Zones(
            f(self.extent_ne_m),
            float(self.margin_m),
            f(self.edge_a.reshape(-1, 2)),
            f(self.edge_b.reshape(-1, 2)),
            np.ascontiguousarray(self.poly_start, dtype=np.int64),
            f(self.poly_center.reshape(-1, 2)),
            f(self.poly_radius),
            f(self.circ_center.reshape(-1, 2)),
            f(self.circ_radius),
        )

    # ---- points ------------------------------------------------------------------------
    def _inside_polygons(self, pts: np.ndarray, edges: np.ndarray | None = None) -> np.ndarray:
        """(N, P') even-odd inside test against the polygons owning `edges` (all when None)."""
        a, b = self.edge_a, self.edge_b
        if edges is not None:
            a, b = a[edges], b[edges]
        pn, pe = pts[:, None, 0], pts[:, None, 1]
        cond = (a[None, :, 1] > pe) != (b[None, :, 1] > pe)
        den = b[None, :, 1] - a[None, :, 1]
        xint = a[None, :, 0] + (pe - a[None, :, 1]) * (b[None, :, 0] - a[None, :, 0]) / np.where(den == 0, 1.0, den)
        cross = cond & (pn < xint)
        return cross

    def signed_clearance(self, pts: np.ndarray) -> np.ndarray:
        """Signed distance [m] from points (N, 2) to the union of raw zones (negative inside)."""
        n = pts.shape[0]
        out = np.full(n, np.inf)
        if len(self.edge_a):
            d = geo.point_segment_distance(pts[:, None, :], self.edge_a[None], self.edge_b[None])  # (N, E)
            cross = self._inside_polygons(pts)
            dmin = np.minimum.reduceat(d, self.poly_start, axis=1)
            odd = np.add.reduceat(cross.astype(np.int64), self.poly_start, axis=1) % 2 == 1
            out = np.minimum(out, np.min(np.where(odd, -dmin, dmin), axis=1))
        if len(self.circ_radius):
            dc = np.hypot(
                pts[:, None, 0] - self.circ_center[None, :, 0], pts[:, None, 1] - self.circ_center[None, :, 1]
            )
            out = np.minimum(out, np.min(dc - self.circ_radius[None], axis=1))
        return out

    def extent_distance(self, pts: np.ndarray) -> np.ndarray:
        """Signed distance [m] from points (N, 2) to the extent border (positive inside)."""
        ext = self.extent_ne_m
        return np.min(
            np.stack([pts[:, 0] - ext[0, 0], ext[1, 0] - pts[:, 0], pts[:, 1] - ext[0, 1], ext[1, 1] - pts[:, 1]]),
            axis=0,
        )

    def free_distance(self, pts: np.ndarray) -> np.ndarray:
        """min(clearance - margin, extent distance) [m]: >= 0 exactly where a point is free.

        1-Lipschitz in position, which lets the planner certify whole pieces from a few values."""
        return np.minimum(self.signed_clearance(pts) - self.margin_m, self.extent_distance(pts))

    def free_field(self, pts: np.ndarray, cap_m: float) -> np.ndarray:
        """min(free_distance, cap_m) of points (N, 2) [m], computed zone by zone on only the
        points within reach (a capped field keeps the lower bound free(p) - |q - p| valid and is
        exact wherever it is negative)."""
        out = np.minimum(self.extent_distance(pts), cap_m)
        reach = self.margin_m + cap_m
        for k, start in enumerate(self.poly_start.tolist()):
            stop = int(self.poly_start[k + 1]) if k + 1 < len(self.poly_start) else len(self.edge_a)
            near = np.nonzero(
                np.hypot(pts[:, 0] - self.poly_center[k, 0], pts[:, 1] - self.poly_center[k, 1])
                < self.poly_radius[k] + reach
            )[0]
            if len(near) == 0:
                continue
            q = pts[near]
            a, b = self.edge_a[start:stop], self.edge_b[start:stop]
            d = geo.point_segment_distance(q[:, None, :], a[None], b[None]).min(axis=1)
            pn, pe = q[:, None, 0], q[:, None, 1]
            cond = (a[None, :, 1] > pe) != (b[None, :, 1] > pe)
            den = b[None, :, 1] - a[None, :, 1]
            xint = a[None, :, 0] + (pe - a[None, :, 1]) * (b[None, :, 0] - a[None, :, 0]) / np.where(den == 0, 1.0, den)
            inside = np.count_nonzero(cond & (pn < xint), axis=1) % 2 == 1
            out[near] = np.minimum(out[near], np.where(inside, -d, d) - self.margin_m)
        if len(self.circ_radius):
            dc = np.hypot(
                pts[:, None, 0] - self.circ_center[None, :, 0], pts[:, None, 1] - self.circ_center[None, :, 1]
            )
            out = np.minimum(out, np.min(dc - self.circ_radius[None], axis=1) - self.margin_m)
        return out

    def free_distance_near(self, pts: np.ndarray, cap_m: float) -> np.ndarray:
        """free_distance of points (N, 2) [m], exact where it is < cap_m, else some value >= cap_m.

        Only zones within margin + cap_m of the points' bounding box are evaluated."""
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        edges, circs = self._near(lo, hi, cap_m)
        out = np.minimum(self.extent_distance(pts), cap_m)
        if edges is not None:
            d = geo.point_segment_distance(pts[:, None, :], self.edge_a[edges][None], self.edge_b[edges][None])
            starts = np.r_[0, np.nonzero(np.diff(self.edge_poly[edges]))[0] + 1]
            dmin = np.minimum.reduceat(d, starts, axis=1)
            cross = self._inside_polygons(pts, edges).astype(np.int64)
            odd = np.add.reduceat(cross, starts, axis=1) % 2 == 1
            out = np.minimum(out, np.min(np.where(odd, -dmin, dmin), axis=1) - self.margin_m)
        if circs is not None:
            dc = np.hypot(
                pts[:, None, 0] - self.circ_center[circs][None, :, 0],
                pts[:, None, 1] - self.circ_center[circs][None, :, 1],
            )
            out = np.minimum(out, np.min(dc - self.circ_radius[circs][None], axis=1) - self.margin_m)
        return out

    # ---- whole pieces --------------------------------------------------------------------
    def _near(self, lo: np.ndarray, hi: np.ndarray, extra_m: float = 0.0):
        """Polygon edges and circles whose bounds grown by margin + extra_m meet the box lo..hi."""
        reach = self.margin_m + extra_m
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        edges = None
        if len(self.poly_radius):
            gap = np.hypot(*np.maximum(np.abs(self.poly_center - mid) - half, 0.0).T) - self.poly_radius
            near = gap < reach
            if near.any():
                edges = np.nonzero(near[self.edge_poly])[0]
        circs = None
        if len(self.circ_radius):
            gap = np.hypot(*np.maximum(np.abs(self.circ_center - mid) - half, 0.0).T) - self.circ_radius
            c = np.nonzero(gap < reach)[0]
            if len(c):
                circs = c
        return edges, circs

    def _starts_inside(self, p0: np.ndarray, edges: np.ndarray) -> np.ndarray:
        cross = self._inside_polygons(p0, edges).astype(np.int64)
        polys = self.edge_poly[edges]
        starts = np.r_[0, np.nonzero(np.diff(polys))[0] + 1]
        odd = np.add.reduceat(cross, starts, axis=1) % 2 == 1
        return odd.any(axis=1)

    def lines_clear(self, p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
        """True where segments p0-p1 (M, 2) [m] are clear of the inflated zones and in the extent."""
        ext = self.extent_ne_m
        ok = np.ones(p0.shape[0], dtype=bool)
        for p in (p0, p1):
            ok &= (p[:, 0] >= ext[0, 0]) & (p[:, 0] <= ext[1, 0]) & (p[:, 1] >= ext[0, 1]) & (p[:, 1] <= ext[1, 1])
        if not ok.any():
            return ok
        lo = np.minimum(p0, p1).min(axis=0)
        hi = np.maximum(p0, p1).max(axis=0)
        edges, circs = self._near(lo, hi)
        if edges is not None:
            d = geo.segment_segment_distance(
                p0[:, None], p1[:, None], self.edge_a[edges][None], self.edge_b[edges][None]
            )
            ok &= d.min(axis=1) >= self.margin_m
            ok &= ~self._starts_inside(p0, edges)
        if circs is not None:
            d = (
                geo.point_segment_distance(self.circ_center[circs][None], p0[:, None], p1[:, None])
                - self.circ_radius[circs][None]
            )
            ok &= d.min(axis=1) >= self.margin_m
        return ok

    def arcs_clear(self, center: np.ndarray, r: np.ndarray, phi0: np.ndarray, dphi: np.ndarray) -> np.ndarray:
        """True where arcs (M,) are clear of the inflated zones and inside the extent.

        Arc: centre (M, 2) [m], radius r > 0 [m], start angle phi0 of the radius vector
        (point = C + r (cos phi, sin phi)), signed sweep dphi [rad]."""
        lo, hi = geo.arc_bbox(center, r, phi0, dphi)
        ext = self.extent_ne_m
        ok = (lo[:, 0] >= ext[0, 0]) & (lo[:, 1] >= ext[0, 1]) & (hi[:, 0] <= ext[1, 0]) & (hi[:, 1] <= ext[1, 1])
        if not ok.any():
            return ok
        edges, circs = self._near(lo.min(axis=0), hi.max(axis=0))
        if edges is not None:
            c3, r3, a3, d3 = center[:, None], r[:, None], phi0[:, None], dphi[:, None]
            d = geo.arc_segment_distance(c3, r3, a3, d3, self.edge_a[edges][None], self.edge_b[edges][None])
            ok &= d.min(axis=1) >= self.margin_m
            p0 = center + r[:, None] * np.stack([np.cos(phi0), np.sin(phi0)], axis=-1)
            ok &= ~self._starts_inside(p0, edges)
        if circs is not None:
            d = geo.point_arc_distance(
                self.circ_center[circs][None], center[:, None], r[:, None], phi0[:, None], dphi[:, None]
            )
            ok &= (d - self.circ_radius[circs][None]).min(axis=1) >= self.margin_m
        return ok


def random_map(
    rng: np.random.Generator, n_zones: int = 6, size_m: float = 1000.0, keep_free=(), keep_free_m: float = 0.0
) -> NoFlyMap:
    """A seeded random map for tests and benchmarks: size x size [m], n_zones convex polygons
    (rotated rectangles and triangles, 60-220 m) and circles (radius 40-110 m), none closer than
    keep_free_m [m] to the points keep_free ((2,) [m] each)."""
    zones = []
    keep = [np.asarray(p, dtype=float) for p in keep_free]
    tries = 0
    while len(zones) < n_zones and tries < 1000:
        tries += 1
        c = rng.uniform(0.15 * size_m, 0.85 * size_m, 2)
        kind = rng.integers(3)
        if kind == 0:
            z = CircleZone(c, float(rng.uniform(40.0, 110.0)))
            pts = None
        else:
            ang = rng.uniform(0, math.pi)
            rot = np.array([[math.cos(ang), -math.sin(ang)], [math.sin(ang), math.cos(ang)]])
            if kind == 1:
                hw = rng.uniform(30.0, 110.0, 2)
                local = np.array([[-hw[0], -hw[1]], [hw[0], -hw[1]], [hw[0], hw[1]], [-hw[0], hw[1]]])
            else:
                a = np.sort(rng.uniform(0, 2 * math.pi, 3))
                rr = rng.uniform(50.0, 120.0, 3)
                local = np.stack([rr * np.cos(a), rr * np.sin(a)], axis=1)
                if abs(_polygon_area(local)) < 1500.0:  # sliver triangles are not interesting
                    continue
            pts = c + local @ rot.T
            z = PolygonZone(pts)
        trial = NoFlyMap(np.array([[0.0, 0.0], [size_m, size_m]]), (z,))
        if trial.problems() or (pts is not None and not all(_inside_box(p, trial.extent_ne_m) for p in pts)):
            continue  # (these maps keep every zone inside the extent, as they always have)
        if keep and np.min(trial.clearance_m(np.array(keep))) < keep_free_m:
            continue
        zones.append(z)
    return NoFlyMap(np.array([[0.0, 0.0], [size_m, size_m]]), tuple(zones))
