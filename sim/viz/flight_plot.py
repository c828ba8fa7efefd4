"""Picture of a flight (matplotlib): the flown track over the plan picture's map (zones raw and
inflated, the plan flown, the standard A* path, start, goal, pop-up zones, replans, mean wind),
beside time histories as the thesis plots them (Figs 4.5-4.12): bank command and response,
altitude and its target, airspeed and its command, cross-track error, surfaces and throttle.

Map axes: east (x) and north (y) [m], equal aspect. Time axes: seconds; angles drawn in degrees.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from skyscout.planner.map import CircleZone
from skyscout.planner.path import sample_path
from skyscout.sim.core.files import save_figure_atomic
from skyscout.sim.core.trajectory import Trajectory
from skyscout.sim.viz.plan_plot import _zone_outline, plot_plan

RAD_TO_DEG = 180.0 / math.pi
WIND_ARROW_PT = 22.0  # half the wind arrow's length [points]
# the time-history panels, top to bottom: (y label, [(column, label, scale, style)])
PANELS = (
    ("bank angle [deg]", (("roll_cmd_rad", "command", RAD_TO_DEG, "--"), ("roll_rad", "response", RAD_TO_DEG, "-"))),
    ("altitude [m]", (("alt_cmd_m", "target", 1.0, "--"), ("alt_m", "flown", 1.0, "-"))),
    ("airspeed [m/s]", (("airspeed_cmd_mps", "command", 1.0, "--"), ("airspeed_mps", "true airspeed", 1.0, "-"))),
    ("cross-track error [m]", (("xte_m", "guidance's (+ right of the path)", 1.0, "-"),)),
    ("surface deflection [deg]", (("aileron_rad", "aileron", RAD_TO_DEG, "-"), ("elevator_rad", "elevator",
                                                                                RAD_TO_DEG, "-"),
                                  ("rudder_rad", "rudder", RAD_TO_DEG, "-"))),
)
THROTTLE_LABEL = "throttle [%]"


def draw_flight(path_png, traj: Trajectory, scene, plan=None, standard=None, replans=(), threats=(),
                wind_speed_mps: float = 0.0, wind_from_rad: float = 0.0, title: str = "") -> Path:
    """Write the picture of a flight to path_png atomically (a temporary file in its folder,
    renamed into place); the format is path_png's suffix (PNG when it names none).

    scene: sim.viz.recording.RecordingScene (map, margin, start, goal); plan: the take-off
    PlanResult or None (missions 0-3); standard: the standard A* plan drawn beside it, or None;
    replans: (t_s [s], PlanResult) of each plan switched to in flight; threats: (t_s [s], name,
    zone) of each pop-up zone, from when it became known; wind_speed_mps [m/s],
    wind_from_rad [rad] (where it blows from, clockwise from north): the mean wind, drawn as an
    arrow when its speed is not 0."""
    import matplotlib  # heavy (matplotlib 0.55 s): imported only where it is used

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # heavy (matplotlib 0.55 s): imported only where it is used

    fig = plt.figure(figsize=(15, 9.5))
    grid = fig.add_gridspec(len(PANELS), 2, width_ratios=(1.15, 1.0), wspace=0.16, hspace=0.12)
    ax_map = fig.add_subplot(grid[:, 0])
    _draw_map(ax_map, traj, scene, plan, standard, replans, threats, wind_speed_mps, wind_from_rad)
    first = None
    for k, (ylabel, series) in enumerate(PANELS):
        ax = fig.add_subplot(grid[k, 1], sharex=first)
        first = first or ax
        _draw_panel(ax, traj, ylabel, series)
        if k < len(PANELS) - 1:
            ax.tick_params(labelbottom=False)
    ax.set_xlabel("time [s]")
    twin = ax.twinx()
    twin.plot(traj["t_s"], 100.0 * traj["throttle_norm"], color="0.35", lw=0.9, ls=":", label="throttle")
    twin.set_ylabel(THROTTLE_LABEL, fontsize=8)
    twin.set_ylim(-5.0, 105.0)
    twin.tick_params(labelsize=7)
    lines = ax.get_lines() + twin.get_lines()
    ax.legend(lines, [ln.get_label() for ln in lines], loc="upper right", fontsize=6, ncol=4, framealpha=0.8)
    if len(traj):
        first.set_xlim(float(traj["t_s"][0]), float(traj["t_s"][-1]))
    fig.suptitle(title, fontsize=10)
    fig.subplots_adjust(left=0.05, right=0.95, top=0.94, bottom=0.06)
    try:
        return save_figure_atomic(fig, Path(path_png), dpi=100)
    finally:
        plt.close(fig)


def _draw_panel(ax, traj: Trajectory, ylabel: str, series) -> None:
    t = traj["t_s"]
    for column, label, scale, style in series:
        ax.plot(t, scale * traj[column], ls=style, lw=1.0, label=label)
    ax.set_ylabel(ylabel, fontsize=8)
    ax.tick_params(labelsize=7)
    ax.grid(True, lw=0.3)
    if ylabel != PANELS[-1][0]:  # the surfaces' legend also holds the throttle, drawn by the caller
        ax.legend(loc="upper right", fontsize=6, ncol=len(series), framealpha=0.8)


def _draw_map(ax, traj: Trajectory, scene, plan, standard, replans, threats, wind_speed_mps: float,
              wind_from_rad: float) -> None:
    """The plan picture's map with the flight on it; the view holds the map extent (with a plan)
    and the whole track."""
    modified = plan if plan is None or plan.planner == "modified" else None
    if plan is not None and plan.planner != "modified":
        standard = plan  # the scenario flew the standard planner's path: drawn as the plan picture draws it
    plot_plan(ax, scene.world, scene.margin_m, modified, standard)
    flew_plan = plan is not None and plan.status == "ok"
    for k, (t_s, name, zone) in enumerate(sorted(threats, key=lambda th: th[0])):
        raw = _zone_outline(zone)
        ax.fill(raw[:, 1], raw[:, 0], color="tab:purple", alpha=0.3, lw=0,
                label="pop-up zone" if k == 0 else None)
        c = np.asarray(zone.center_ne_m) if isinstance(zone, CircleZone) else raw[:-1].mean(axis=0)
        ax.annotate(f"{name}, known at {t_s:.0f} s", (c[1], c[0]), fontsize=6, ha="center", color="tab:purple",
                    bbox=dict(fc="white", alpha=0.7, lw=0, pad=1))
    for k, (t_s, p) in enumerate(replans):
        if p is not None and getattr(p, "status", "") == "ok" and p.segments:
            pts, _ = sample_path(p.segments, 1.0)
            ax.plot(pts[:, 1], pts[:, 0], color="tab:cyan", lw=1.2, ls="-.",
                    label="replanned in flight" if k == 0 else None)
    if not flew_plan:
        ax.plot(scene.start_ne_m[1], scene.start_ne_m[0], "ks", ms=6, label="start")
        if scene.goal_ne_m is not None:
            ax.plot(scene.goal_ne_m[1], scene.goal_ne_m[0], "k*", ms=10, label="goal")
    if len(traj):
        n, e = traj["pos_n_m"], traj["pos_e_m"]
        ax.plot(e, n, color="k", lw=1.1, label="flown track")
        ax.plot(e[-1], n[-1], "o", color="k", ms=4, label="end")
        _view(ax, np.column_stack([n, e]), scene.world.extent_ne_m if flew_plan else None)
    if wind_speed_mps > 0.0:
        _wind_arrow(ax, wind_speed_mps, wind_from_rad)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.07), ncol=4, fontsize=7, framealpha=0.8)  # off the map


def _view(ax, pts_ne_m: np.ndarray, extent_ne_m) -> None:
    """Axis limits holding pts_ne_m [m] (and extent_ne_m, when given), padded."""
    pts = pts_ne_m[np.all(np.isfinite(pts_ne_m), axis=1)]
    if extent_ne_m is not None:
        pts = np.vstack([pts, np.asarray(extent_ne_m, dtype=float)])
    if not len(pts):
        return
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = max(0.05 * float(np.max(hi - lo)), 30.0)
    ax.set_xlim(lo[1] - pad, hi[1] + pad)
    ax.set_ylim(lo[0] - pad, hi[0] + pad)


def _wind_arrow(ax, speed_mps: float, from_rad: float) -> None:
    """An arrow in the map's upper right corner pointing where the mean wind blows to (gid
    "wind"), with its speed and where it blows from."""
    from matplotlib.transforms import offset_copy  # heavy (matplotlib 0.55 s): imported only where it is used

    to_rad = from_rad + math.pi
    dx, dy = math.sin(to_rad), math.cos(to_rad)  # east, north: the map's x and y
    head = offset_copy(ax.transAxes, fig=ax.figure, x=WIND_ARROW_PT * dx, y=WIND_ARROW_PT * dy, units="points")
    arrow = ax.annotate("", xy=(0.9, 0.88), xycoords=head, xytext=(-2 * WIND_ARROW_PT * dx, -2 * WIND_ARROW_PT * dy),
                        textcoords="offset points", arrowprops=dict(arrowstyle="-|>", color="tab:blue", lw=2))
    arrow.set_gid("wind")
    ax.text(0.9, 0.88 - 0.07, f"wind {speed_mps:.1f} m/s\nfrom {math.degrees(from_rad) % 360:.0f} deg",
            transform=ax.transAxes, ha="center", va="top", fontsize=7, color="tab:blue",
            bbox=dict(fc="white", alpha=0.8, lw=0, pad=1))
