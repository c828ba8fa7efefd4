"""Flight metrics (metrics.json) and the scenario's `expect:` bands, computed from truth.

Cross-track error is measured against the planned path including its arcs (mission 4), the line
north through the origin (mission 2) or the loiter circle (mission 3); clearance is to the
un-inflated no-fly zones. Units as the names say; angles in radians except `_deg` expect keys.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from skyscout.planner import tables
from skyscout.planner.kernels import distance_to_path, least_clearance
from skyscout.planner.map import Inflated
from skyscout.sim.core.trajectory import Trajectory

RAD = 180.0 / math.pi


@dataclass(frozen=True)
class Band:
    """An expected window: min <= value <= max, over [after_s, until_s] for a time series."""

    min: float | None = None
    max: float | None = None
    after_s: float = 0.0
    until_s: float | None = None


def cross_track_m(traj: Trajectory, mission: np.ndarray, segments, loiter_radius_m: float,
                  loiter_center_ne_m=(0.0, 0.0)) -> np.ndarray:
    """Truth cross-track error per row [m]; NaN where no path is defined (mission 0 and 1)."""

    pos = traj.pos_ne_m()
    xte = np.full(len(traj), np.nan)
    seg_idx = traj["segment_index"]
    on_plan = (mission == 4) & (seg_idx >= 0)
    if segments and on_plan.any():
        xte[on_plan] = distance_to_path(segments, pos[on_plan])
    line = mission == 2
    xte[line] = np.abs(pos[line, 1])
    circle = (mission == 3) | ((mission == 4) & (seg_idx < 0))
    if circle.any():
        c = np.asarray(loiter_center_ne_m, dtype=float).reshape(-1, 2)
        c = np.broadcast_to(c, (len(traj), 2))[circle]
        xte[circle] = np.abs(np.hypot(pos[circle, 0] - c[:, 0], pos[circle, 1] - c[:, 1]) - loiter_radius_m)
    return xte


def _rms(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(x * x))) if x.size else float("nan")


def _max(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    return float(np.max(x)) if x.size else float("nan")


def _p95(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    return float(np.percentile(x, 95)) if x.size else float("nan")


def reached_goal(traj: Trajectory, goal_ne_m, goal_radius_m: float) -> bool:
    """Whether the truth track came within goal_radius_m [m] of goal_ne_m (2,) [m] (False without a goal)."""
    if goal_ne_m is None or not len(traj):
        return False
    pos = traj.pos_ne_m()
    return bool(np.min(np.hypot(pos[:, 0] - goal_ne_m[0], pos[:, 1] - goal_ne_m[1])) <= goal_radius_m)


def min_clearance_m(world, pos_ne_m: np.ndarray) -> float:
    """The least signed clearance [m] of the points (N, 2) to world's zones (NaN when one is not
    finite), by the planner's compiled point law (planner.kernels.least_clearance, which skips the
    points the 1-Lipschitz bound shows cannot hold the minimum): the zone checks' law, so a track
    judged inside a zone has a negative least clearance (unless a row before it is not finite)."""
    pos = np.atleast_2d(np.asarray(pos_ne_m, dtype=float))
    zones = tables.inflated_map_zones(world, 0.0)
    return float(least_clearance(np.ascontiguousarray(pos[:, 0]), np.ascontiguousarray(pos[:, 1]),
                                 Inflated.LIPSCHITZ_SLACK_M, zones))


def flight_metrics(traj: Trajectory, *, status: str, xte_m: np.ndarray, path_mask: np.ndarray,
                   world, goal_ne_m, goal_radius_m: float, bank_limit_rad: float,
                   wall_time_s: float, seed: int, extra: dict | None = None) -> dict:
    """metrics.json as docs/interface.md; XTE statistics over rows where path_mask holds."""
    n = len(traj)
    pos = traj.pos_ne_m()
    t = traj["t_s"]
    flight_time_s = float(t[-1] - t[0]) if n > 1 else 0.0
    xte_path = xte_m[path_mask] if n else np.zeros(0)
    reached = reached_goal(traj, goal_ne_m, goal_radius_m)
    clearance = min_clearance_m(world, pos) if (world is not None and world.zones and n) else math.inf
    alt_err = traj["alt_m"] - traj["alt_cmd_m"]
    spd_err = traj["airspeed_mps"] - traj["airspeed_cmd_mps"]
    roll_cmd = traj["roll_cmd_rad"]
    sat = float(np.mean(np.abs(roll_cmd) >= bank_limit_rad * (1.0 - 1e-6))) if n else 0.0
    m = {
        "status": status,
        "reached_goal": reached,
        "xte_rms_m": _rms(xte_path),
        "xte_max_m": _max(xte_path),
        "xte_p95_m": _p95(xte_path),
        "min_clearance_m": clearance,
        "alt_err_rms_m": _rms(alt_err),
        "alt_err_max_m": _max(np.abs(alt_err)),
        "airspeed_err_rms_mps": _rms(spd_err),
        "bank_saturation_frac": sat,
        "flight_time_s": flight_time_s,
        "wall_time_s": float(wall_time_s),
        "realtime_factor": float(flight_time_s / wall_time_s) if wall_time_s > 0 else float("inf"),
        "seed": int(seed),
    }
    if extra:
        m.update(extra)
    return m


def series(traj: Trajectory, xte_m: np.ndarray, name: str) -> np.ndarray:
    """A time series an expect band may name: a trajectory column, xte_m, or a derived error."""
    base, scale = (name[:-4] + "_rad", RAD) if name.endswith("_deg") else (name, 1.0)
    if base == "xte_m":
        return xte_m
    if base == "alt_err_m":
        return traj["alt_m"] - traj["alt_cmd_m"]
    if base == "airspeed_err_mps":
        return traj["airspeed_mps"] - traj["airspeed_cmd_mps"]
    if base == "roll_err_rad":
        return (traj["roll_rad"] - traj["roll_cmd_rad"]) * scale
    if base == "loiter_radius_m":
        return np.hypot(traj["pos_n_m"], traj["pos_e_m"])
    if base in traj.columns:
        return traj[base] * scale
    raise KeyError(name)


SERIES_NAMES = ("xte_m", "alt_err_m", "airspeed_err_mps", "roll_err_rad", "roll_err_deg", "loiter_radius_m")


def check_expectations(expect: dict, metrics: dict, traj: Trajectory, xte_m: np.ndarray) -> list[str]:
    """Every failed expectation as one readable line; empty when all held."""
    failures: list[str] = []
    t = traj["t_s"] if len(traj) else np.zeros(0)
    for key, want in expect.items():
        if isinstance(want, (bool, str)):
            got = metrics.get(key)
            if got != want:
                failures.append(f"expect.{key}: wanted {want!r} (got {got!r})")
            continue
        band: Band = want
        if key in metrics:
            values, times = np.array([metrics[key]], dtype=float), None
        else:
            values = series(traj, xte_m, key)
            window = t >= band.after_s
            if band.until_s is not None:
                window &= t <= band.until_s
            values, times = values[window], t[window]
            if values.size == 0:
                failures.append(f"expect.{key}: no samples after {band.after_s:g} s (flight ended at "
                                f"{t[-1] if t.size else 0:.1f} s)")
                continue
        finite = np.isfinite(values)
        if not finite.all():
            failures.append(f"expect.{key}: {int((~finite).sum())} non-finite value(s)")
            continue
        if band.max is not None and np.max(values) > band.max:
            i = int(np.argmax(values))
            at = f" at t={times[i]:.2f} s" if times is not None else ""
            failures.append(f"expect.{key}: above max {band.max:g}{at} (got {values[i]:.4g})")
        if band.min is not None and np.min(values) < band.min:
            i = int(np.argmin(values))
            at = f" at t={times[i]:.2f} s" if times is not None else ""
            failures.append(f"expect.{key}: below min {band.min:g}{at} (got {values[i]:.4g})")
    return failures
