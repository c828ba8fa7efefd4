"""Standard 8-connected grid A* (thesis section 3.2.1, Fig. 3.3): the baseline the modified A*
improves on, with a report of the corners an aircraft with a minimum turn radius cannot fly.

Frame: local horizontal (north, east) [m], heading clockwise from north [rad]. The grid is the
same lattice as the modified A* (anchored at the start, spacing grid_m); every move is checked
exactly against the inflated zones. The path is straight legs with heading jumps at corners.
"""

from __future__ import annotations

import math
import time

import numpy as np

from skyscout.planner import geometry as geo
from skyscout.planner import kernels, tables
from skyscout.planner.astar import endpoint_problems, lattice_frame, lattice_points
from skyscout.planner.map import Inflated, NoFlyMap
from skyscout.planner.path import PlannerParams, PlanResult, Pose2D, Waypoint, line_segment


def unflyable_corners(points: np.ndarray, start_heading_rad: float, radius_m: float,
                      infl: Inflated | None = None) -> tuple:
    """Corners of a polyline (K, 2) [m] that no aircraft with turn radius radius_m [m] can fly.

    A corner turning by D is flown as a tangent fillet of radius R: it needs R tan(|D|/2) [m] of
    straight leg on each side (shared with the corner at the leg's other end), and, when infl is
    given, the fillet arc must be clear of the inflated zones. The start counts as a corner
    when the first leg leaves in another direction than start_heading_rad (no leg before it).
    Returns ((index, pos_ne_m, reason), ...)."""
    out = []
    k = len(points)
    if k < 2:
        return ()
    legs = np.diff(points, axis=0)
    lens = np.hypot(legs[:, 0], legs[:, 1])
    heads = np.arctan2(legs[:, 1], legs[:, 0])
    turns = np.zeros(k)  # heading change at each vertex
    turns[0] = geo.wrap_angle(heads[0] - start_heading_rad)
    for v in range(1, k - 1):
        turns[v] = geo.wrap_angle(heads[v] - heads[v - 1])
    turning = np.abs(turns) > 1e-9
    if turning[0]:
        out.append((0, points[0].copy(),
                    f"start heading differs from the first leg by {math.degrees(abs(turns[0])):.0f} deg: "
                    "no leg before the start to turn on"))
    for v in range(1, k - 1):
        if not turning[v]:
            continue
        d = abs(turns[v])
        need = radius_m * math.tan(min(d, math.pi - 1e-9) / 2.0)
        a = lens[v - 1] / (2.0 if turning[v - 1] else 1.0)
        b = lens[v] / (2.0 if v + 1 < k - 1 and turning[v + 1] else 1.0)
        avail = min(a, b)
        if need > avail + 1e-9:
            out.append((v, points[v].copy(), f"turn of {math.degrees(d):.0f} deg needs {need:.1f} m of straight leg "
                                             f"each side for R = {radius_m:g} m, has {avail:.1f} m"))
            continue
        if infl is not None:
            rho = math.copysign(radius_m, turns[v])
            t0 = points[v] - need * np.array([math.cos(heads[v - 1]), math.sin(heads[v - 1])])
            c = geo.turn_center(t0, float(heads[v - 1]), rho)
            phi0 = float(heads[v - 1]) - math.copysign(math.pi / 2, rho)
            if not infl.arcs_clear(c[None], np.array([radius_m]), np.array([phi0]), np.array([turns[v]]))[0]:
                out.append((v, points[v].copy(), f"the R = {radius_m:g} m fillet of this {math.degrees(d):.0f} deg "
                                                 "turn enters an inflated no-fly zone"))
    return tuple(out)


def plan_standard(world: NoFlyMap, start: Pose2D, goal_ne_m, params: PlannerParams) -> PlanResult:
    """8-connected A* from the start position to the goal position (headings ignored).

    world: no-fly map (inflated by params.margin_m); start: pose [m, rad]; goal (2,) [m]. Moves
    cost their length; the heuristic is the straight-line distance. The goal joins from any
    lattice node within one diagonal cell by a clear straight leg. The search is compiled
    (planner.kernels.grid_astar)."""
    kernels.warm_up()  # once per process, before the clock starts
    t0 = time.perf_counter()

    def fail(reason, exp=0, expanded=None):
        return PlanResult("no_path", reason, "standard", time.perf_counter() - t0, exp, 0.0, 0.0, (), (), expanded)

    digest = tables.map_digest(world)  # the map's tables are shared with the modified A* (planner.tables)
    probs = [f"{k}: {r}" for k, r in params.problems() + tables.map_problems(world, digest)]
    p_start = np.asarray(start.pos_ne_m, dtype=float).reshape(2)
    goal = np.asarray(goal_ne_m, dtype=float).reshape(2)
    if not probs:
        infl, zones = tables.inflated(world, params.margin_m, digest)
        probs = endpoint_problems(world, p_start, goal, params.margin_m, infl, zones)
    if probs:
        return fail("; ".join(probs))
    grid = params.grid_m
    origin, i_lo, j_lo, ni, nj = lattice_frame(p_start, infl.extent_ne_m, grid)
    # the cap only bounds positive values: the sign, all the search needs, is exact
    fkey = tables.field_key(digest, params.margin_m, origin, grid, ni, nj, grid)
    free = tables.free_field(fkey, lambda: lattice_points(origin, grid, ni, nj), zones, grid, ni, nj) >= 0
    goal_id = ni * nj
    code, parent, expanded_arr = kernels.grid_astar(np.ascontiguousarray(origin, dtype=float), float(grid), free, zones,
                                                    -i_lo, -j_lo, goal, t0, float(params.time_limit_s))
    if code == kernels.TIME_LIMIT:
        return fail(f"time limit {params.time_limit_s:g} s reached after {len(expanded_arr)} expansions",
                    len(expanded_arr), expanded_arr)
    if code != kernels.OK:
        return fail(f"no collision-free grid path: search exhausted after {len(expanded_arr)} expansions",
                    len(expanded_arr), expanded_arr)
    expanded = expanded_arr

    chain = []
    nid = goal_id
    while nid >= 0:
        chain.append(nid)
        nid = int(parent[nid])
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
    wps.append(Waypoint(pts[0].copy(), geo.wrap_angle(start.heading_rad), 0.0, None, 0.0,
                        float(np.hypot(*(goal - pts[0])))))
    for s in segs:
        g += s.length_m
        wps.append(Waypoint(s.end_ne_m.copy(), s.end_heading_rad, 0.0, None, g, float(np.hypot(*(goal - s.end_ne_m)))))
    bad = unflyable_corners(pts, geo.wrap_angle(start.heading_rad), params.min_turn_radius_m, infl)
    return PlanResult("ok", None, "standard", time.perf_counter() - t0, len(expanded), total, total, tuple(segs),
                      tuple(wps), expanded_arr, bad)
