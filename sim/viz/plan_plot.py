"""Picture of a plan (matplotlib): map, raw and inflated zones, the path with its arcs sampled,
arc centres, waypoints, the standard A* path beside it and the corners it cannot fly.

Axes: east (x) and north (y) [m], equal aspect, as a map is read.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from skyscout.planner.map import CircleZone, NoFlyMap
from skyscout.planner.path import PlannerParams, PlanResult, sample_path
from skyscout.sim.core.files import save_figure_atomic


def _inflated_outline(z, margin_m: float, n: int = 24) -> np.ndarray:
    """Outline (K, 2) (north, east) [m] of a zone grown by margin_m (round corners)."""
    if isinstance(z, CircleZone):
        a = np.linspace(0, 2 * math.pi, 4 * n + 1)
        return np.asarray(z.center_ne_m) + (z.radius_m + margin_m) * np.stack([np.cos(a), np.sin(a)], axis=1)
    v = np.asarray(z.vertices_ne_m, dtype=float)
    area = 0.5 * float(np.dot(v[:, 0], np.roll(v[:, 1], -1)) - np.dot(v[:, 1], np.roll(v[:, 0], -1)))
    sgn = 1.0 if area > 0 else -1.0  # outward normal side depends on the winding
    pts = []
    k = len(v)
    for i in range(k):
        a, b, c = v[i - 1], v[i], v[(i + 1) % k]
        d0, d1 = b - a, c - b
        a0 = math.atan2(-sgn * d0[0], sgn * d0[1])  # outward normal angle of the edge into b
        a1 = math.atan2(-sgn * d1[0], sgn * d1[1])
        da = (a1 - a0 + math.pi) % (2 * math.pi) - math.pi
        for t in np.linspace(0.0, 1.0, max(2, int(abs(da) / (math.pi / n)) + 2)):
            ang = a0 + t * da
            pts.append(b + margin_m * np.array([math.cos(ang), math.sin(ang)]))
    pts.append(pts[0])
    return np.array(pts)


def _zone_outline(z) -> np.ndarray:
    if isinstance(z, CircleZone):
        a = np.linspace(0, 2 * math.pi, 97)
        return np.asarray(z.center_ne_m) + z.radius_m * np.stack([np.cos(a), np.sin(a)], axis=1)
    v = np.asarray(z.vertices_ne_m, dtype=float)
    return np.vstack([v, v[:1]])


def draw_plan(path_png, world: NoFlyMap, params: PlannerParams, result: PlanResult | None,
              standard: PlanResult | None = None, title: str = "") -> None:
    """Write a PNG of the plan to path_png (directories must exist).

    world: the map; params: planner settings (margin); result: the modified A* plan (None to
    draw the standard one alone); standard: the 8-connected A* plan drawn beside it, with its
    unflyable corners."""
    import matplotlib  # heavy (matplotlib 0.55 s): imported only where it is used

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # heavy (matplotlib 0.55 s): imported only where it is used

    fig, ax = plt.subplots(figsize=(8, 8))
    shown = plot_plan(ax, world, params.margin_m, result, standard)
    if shown is not None:
        status = "" if shown.status == "ok" else f" ({shown.status}: {shown.reason})"
        ax.set_title(
            (title + " " if title else "")
            + f"{shown.planner} A*, {1e3 * shown.plan_time_s:.1f} ms, {shown.expansions} expansions{status}",
            fontsize=9,
        )
    else:
        ax.set_title(title, fontsize=9)
    ax.legend(loc="upper left", fontsize=7, framealpha=0.8)
    fig.tight_layout()
    try:
        save_figure_atomic(fig, Path(path_png), dpi=110)
    finally:
        plt.close(fig)


def plot_plan(ax, world: NoFlyMap, margin_m: float, result: PlanResult | None,
              standard: PlanResult | None = None) -> PlanResult | None:
    """Draw the plan picture's map on a matplotlib Axes (east x, north y [m], equal aspect): the
    extent, the zones raw and inflated by margin_m [m], the expanded nodes, the standard path
    with its unflyable corners, the modified path with arc centres and waypoints, start and goal.
    The plan whose search is shown (result, else standard), for the caller's title."""
    ext = np.asarray(world.extent_ne_m, dtype=float)
    ax.plot([ext[0, 1], ext[1, 1], ext[1, 1], ext[0, 1], ext[0, 1]],
            [ext[0, 0], ext[0, 0], ext[1, 0], ext[1, 0], ext[0, 0]], color="0.3", lw=1)
    for k, z in enumerate(world.zones):
        raw = _zone_outline(z)
        ax.fill(raw[:, 1], raw[:, 0], color="tab:red", alpha=0.35, lw=0, label="no-fly zone" if k == 0 else None)
        inf = _inflated_outline(z, margin_m)
        ax.plot(inf[:, 1], inf[:, 0], color="tab:red", lw=0.8, ls="--",
                label=f"inflated by {margin_m:g} m" if k == 0 else None)
    shown = result if result is not None else standard
    if shown is not None and shown.expanded_ne_m is not None and len(shown.expanded_ne_m):
        e = shown.expanded_ne_m
        ax.plot(e[:, 1], e[:, 0], ".", color="0.6", ms=2, label=f"expanded ({len(e)})")
    if standard is not None and standard.status == "ok":
        pts = np.array([standard.segments[0].start_ne_m] + [s.end_ne_m for s in standard.segments])
        ax.plot(pts[:, 1], pts[:, 0], color="tab:orange", lw=1.2, label=f"standard A* {standard.length_m:.0f} m")
        for k, (_, pos, _) in enumerate(standard.unflyable):
            ax.plot(pos[1], pos[0], "x", color="tab:orange", ms=8, mew=2,
                    label=f"unflyable corner ({len(standard.unflyable)})" if k == 0 else None)
    if standard is not None and standard.status == "ok" and standard.segments:
        s0 = standard.segments[0]
        ax.plot(s0.start_ne_m[1], s0.start_ne_m[0], "ks", ms=6, label="start" if result is None else None)
        ax.plot(standard.segments[-1].end_ne_m[1], standard.segments[-1].end_ne_m[0], "k*", ms=10,
                label="goal" if result is None else None)
    if result is not None and result.status == "ok" and result.segments:
        p, _ = sample_path(result.segments, 1.0)
        ax.plot(p[:, 1], p[:, 0], color="tab:blue", lw=2, label=f"modified A* {result.length_m:.0f} m")
        c = np.array([s.center_ne_m for s in result.segments if s.kind == "arc"]).reshape(-1, 2)
        if len(c):
            ax.plot(c[:, 1], c[:, 0], "+", color="tab:purple", ms=6, label="arc centres")
        w = np.array([wp.pos_ne_m for wp in result.waypoints]).reshape(-1, 2)
        ax.plot(w[:, 1], w[:, 0], "o", color="tab:blue", ms=3, label="waypoints")
        s0 = result.segments[0]
        ax.annotate("", xy=(s0.start_ne_m[1] + 40 * math.sin(s0.start_heading_rad),
                            s0.start_ne_m[0] + 40 * math.cos(s0.start_heading_rad)),
                    xytext=(s0.start_ne_m[1], s0.start_ne_m[0]), arrowprops=dict(arrowstyle="->", color="k"))
        ax.plot(s0.start_ne_m[1], s0.start_ne_m[0], "ks", ms=6, label="start")
        ax.plot(result.segments[-1].end_ne_m[1], result.segments[-1].end_ne_m[0], "k*", ms=10, label="goal")
    pad = 0.05 * float(np.max(ext[1] - ext[0]))
    ax.set_xlim(ext[0, 1] - pad, ext[1, 1] + pad)  # far centres of near-straight arcs stay off-frame
    ax.set_ylim(ext[0, 0] - pad, ext[1, 0] + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.grid(True, lw=0.3)
    return shown
