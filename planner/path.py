"""Plan data: poses, line and arc segments, waypoints (thesis Table 4.3), parameters and results.

Frame: local horizontal (north, east) [m]; heading clockwise from north [rad]; signed radius and
roll + = right turn. A path is a tuple of segments, each tangent to the next (G1).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from skyscout.planner import geometry as geo


@dataclass(frozen=True, eq=False)
class Pose2D:
    """Horizontal pose: position (2,) (north, east) [m], heading [rad], roll [rad] (+ right)."""

    pos_ne_m: np.ndarray
    heading_rad: float
    roll_rad: float = 0.0


@dataclass(frozen=True, eq=False)
class Segment:
    """A straight line or a circular arc of a planned path.

    radius_m is signed (+ right turn) and None for lines, as is center_ne_m. roll_rad is the bank
    of a coordinated turn at the planning airspeed (thesis eq. 3.12), 0 on lines."""

    kind: str  # "line" | "arc"
    start_ne_m: np.ndarray
    end_ne_m: np.ndarray
    start_heading_rad: float
    end_heading_rad: float
    center_ne_m: np.ndarray | None
    radius_m: float | None
    length_m: float
    roll_rad: float

    def point_at(self, s_m: float) -> tuple[np.ndarray, float]:
        """Position (2,) [m] and heading [rad] at arc length s_m [m] from the start (clamped)."""
        s = min(max(float(s_m), 0.0), self.length_m)
        if self.kind == "line":
            h = self.start_heading_rad
            return self.start_ne_m + s * np.array([math.cos(h), math.sin(h)]), h
        h = self.start_heading_rad + s / self.radius_m
        return geo.arc_pose(self.center_ne_m, self.radius_m, h), geo.wrap_angle(h)

    @property
    def sweep_rad(self) -> float:
        """Signed heading change along the segment [rad] (0 for lines)."""
        return 0.0 if self.kind == "line" else self.length_m / self.radius_m

    def to_document(self) -> dict:
        return {
            "kind": self.kind,
            "start_ne_m": [float(x) for x in self.start_ne_m],
            "end_ne_m": [float(x) for x in self.end_ne_m],
            "start_heading_rad": float(self.start_heading_rad),
            "end_heading_rad": float(self.end_heading_rad),
            "center_ne_m": None if self.center_ne_m is None else [float(x) for x in self.center_ne_m],
            "radius_m": None if self.radius_m is None else float(self.radius_m),
            "length_m": float(self.length_m),
            "roll_rad": float(self.roll_rad),
        }


def line_segment(start_ne_m, heading_rad: float, length_m: float, end_ne_m=None) -> Segment:
    """Straight segment from start along heading [rad] for length [m] (end may be given exactly)."""
    p0 = np.asarray(start_ne_m, dtype=float)
    h = geo.wrap_angle(heading_rad)
    p1 = p0 + length_m * np.array([math.cos(h), math.sin(h)]) if end_ne_m is None else np.asarray(end_ne_m, dtype=float)
    return Segment("line", p0, p1, h, h, None, None, float(length_m), 0.0)


def arc_segment(start_ne_m, heading_rad: float, radius_m: float, sweep_rad: float, airspeed_mps: float,
                end_ne_m=None) -> Segment:
    """Arc from a pose turning with signed radius [m] through a signed heading change [rad]."""
    if sweep_rad * radius_m < 0:
        raise ValueError("an arc's sweep carries its radius's sign (+ right turn)")
    p0 = np.asarray(start_ne_m, dtype=float)
    c = geo.turn_center(p0, heading_rad, radius_m)
    h1 = heading_rad + sweep_rad
    p1 = geo.arc_pose(c, radius_m, h1) if end_ne_m is None else np.asarray(end_ne_m, dtype=float)
    return Segment(
        "arc", p0, p1, geo.wrap_angle(heading_rad), geo.wrap_angle(h1), c, float(radius_m),
        float(abs(radius_m * sweep_rad)), geo.coordinated_roll_rad(radius_m, airspeed_mps),
    )


@dataclass(frozen=True, eq=False)
class Waypoint:
    """Thesis Table 4.3: arrival position [m], heading [rad], roll [rad], turn centre [m] of the
    segment that arrives here (None after a line or at the start), cost g and heuristic h [m]."""

    pos_ne_m: np.ndarray
    heading_rad: float
    roll_rad: float
    center_ne_m: np.ndarray | None
    g: float
    h: float

    def to_document(self) -> dict:
        return {
            "pos_ne_m": [float(x) for x in self.pos_ne_m],
            "heading_rad": float(self.heading_rad),
            "roll_rad": float(self.roll_rad),
            "center_ne_m": None if self.center_ne_m is None else [float(x) for x in self.center_ne_m],
            "g": float(self.g),
            "h": float(self.h),
        }


def sample_path(segments, ds_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Positions (N, 2) [m] and headings (N,) [rad] along the path at spacing <= ds_m [m].

    Includes the start and every segment end; joints appear once."""
    pts, hds = [], []
    for k, sg in enumerate(segments):
        n = max(1, int(math.ceil(sg.length_m / ds_m)))
        s = np.linspace(0.0, sg.length_m, n + 1)
        if k > 0:
            s = s[1:]
        if sg.kind == "line":
            h = np.full_like(s, sg.start_heading_rad)
            p = sg.start_ne_m + s[:, None] * np.array([math.cos(sg.start_heading_rad), math.sin(sg.start_heading_rad)])
        else:
            h = sg.start_heading_rad + s / sg.radius_m
            p = geo.arc_pose(sg.center_ne_m, sg.radius_m, h)
        pts.append(p)
        hds.append(geo.wrap_angles(h))
    if not pts:
        return np.zeros((0, 2)), np.zeros(0)
    return np.concatenate(pts), np.concatenate(hds)


def arc_angles(sg: Segment) -> tuple[float, float]:
    """(phi0, dphi): start angle of the radius vector and signed sweep [rad] of an arc segment."""
    phi0 = sg.start_heading_rad - math.copysign(math.pi / 2, sg.radius_m)
    return phi0, sg.length_m / sg.radius_m


MAX_HEADING_BINS = 360  # the finest heading lattice PlannerParams accepts


@dataclass(frozen=True)
class PlannerParams:
    """Modified A* settings (thesis section 3.2). Lengths [m], angles [rad], time [s], speed [m/s].

    grid_m D_g; search_radius_m R_l (successors within n = R_l / D_g cells); min_turn_radius_m
    R_m; heading_bins per turn; k_phi_m_per_rad weight of a roll change (eq. 3.10); margin_m the
    inflation of every zone; airspeed_mps V for the coordinated-turn roll (eq. 3.12); heuristic
    thesis (eq. 3.13) | euclidean | dubins; shortcut the straight/Dubins post pass;
    max_sweep_rad the largest heading change of one successor arc; goal_tolerance_m how far
    [m] the plan's end may lie from the goal (the analytic connection lands within ~1e-9 m, so
    this only matters as an acceptance bound, checked before returning); heuristic_weight w of
    weighted A* (f = g + w h: w > 1 trades optimality for far fewer expansions, the shortcut pass
    recovers most of the length; 1.5, chosen on the tuning half (even seeds 0-198) of
    benchmarks/planner.py --hard against 1.3, 1.4, 1.6 and 1.8: plan time p95 27.6 -> 18.6 ms
    on a loaded machine (the corridor maps flood less before their gap), length ratio against
    BIT* max 1.027 -> 1.024 and median 0.9996 -> 0.9999; on the even seeds 0-398 the expansions'
    p95 639 -> 375; 1.8 lost a map by 23 %);
    obstacle_aware takes the heuristic as the max with the 8-connected grid distance to the goal
    around the inflated zones (not a strict lower bound); polish_expansions how many more nodes
    are expanded after the first complete path, looking for a cheaper one (nodes that cannot
    beat it are pruned; the time limit also ends it; 100, chosen on the tuning half of
    benchmarks/planner.py --hard: the same lengths against BIT* as 200 (ratio mean 0.9962, max
    1.027) with 41 % fewer expansions at the median, 50 lost one map by 12 %);
    batch how many open nodes are expanded together in one vectorised pass (1 = plain A*);
    shortcut_tries how many of the farthest chains the shortcut pass tries from each pose;
    alternative_route a second search round the other side of the first route's corridor when
    the grid distance says it may be cheaper, and a plan still long after it more searches
    (astar.plan); the cheapest plan is kept;
    start_fan_m adds, from the start only, a minimum-radius turn then a straight line to every
    lattice point within that distance per axis [m] (0: off): the tangent-arc successors cannot
    turn tightly, and the start heading is whatever the aircraft has.
    max_expansions a work budget per plan (all its searches together): the plan is then the best found
    within it whatever the machine load, and time_limit_s is a hard wall-clock cap over the whole
    call, set-up included (past it the result is no_path, never a plan cut short by the clock);
    None: time_limit_s alone ends the search (anytime: the best plan found by then)."""

    grid_m: float = 20.0
    search_radius_m: float = 60.0
    min_turn_radius_m: float = 60.0
    heading_bins: int = 24
    k_phi_m_per_rad: float = 50.0
    margin_m: float = 15.0
    time_limit_s: float = 1.0
    airspeed_mps: float = 13.0
    heuristic: str = "dubins"
    shortcut: bool = True
    max_sweep_rad: float = math.pi / 2
    goal_tolerance_m: float = 1e-6
    heuristic_weight: float = 1.5
    obstacle_aware: bool = True
    shortcut_tries: int = 3
    polish_expansions: int = 100
    max_expansions: int | None = None  # deterministic work budget; time_limit_s is then a hard cap (simulation)
    batch: int = 4
    alternative_route: bool = True
    start_fan_m: float = 100.0

    def problems(self) -> list[tuple[str, str]]:
        """What is wrong with the parameters as (key path, reason); empty when usable."""
        out = []
        for name in ("grid_m", "search_radius_m", "min_turn_radius_m", "time_limit_s", "airspeed_mps", "max_sweep_rad",
                     "goal_tolerance_m"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                out.append((f"planner.{name}", "must be a finite number > 0"))
        for name in ("k_phi_m_per_rad", "margin_m", "start_fan_m"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                out.append((f"planner.{name}", "must be a finite number >= 0"))
        if not (isinstance(self.heading_bins, int) and 4 <= self.heading_bins <= MAX_HEADING_BINS):
            out.append(("planner.heading_bins", f"must be an integer in 4..{MAX_HEADING_BINS}"))
        if not (
            isinstance(self.heuristic_weight, (int, float))
            and math.isfinite(self.heuristic_weight)
            and self.heuristic_weight >= 1.0
        ):
            out.append(("planner.heuristic_weight", "must be a finite number >= 1"))
        for name, lo in (("polish_expansions", 0), ("batch", 1), ("shortcut_tries", 0)):
            v = getattr(self, name)
            if not (isinstance(v, int) and v >= lo):
                out.append((f"planner.{name}", f"must be an integer >= {lo}"))
        if self.heuristic not in ("thesis", "euclidean", "dubins"):
            out.append(("planner.heuristic", "must be thesis, euclidean or dubins"))
        if not out and self.grid_m >= self.search_radius_m:
            out.append(("planner.grid_m", "must be smaller than search_radius_m (thesis eq. 3.9: R_l > D_g)"))
        if not out and self.max_sweep_rad >= math.pi:
            out.append(("planner.max_sweep_rad", "must be < pi"))
        return out


@dataclass(frozen=True, eq=False)
class PlanResult:
    """Outcome of a planner run; to_document() gives the plan document of docs/interface.md."""

    status: str  # "ok" | "no_path"
    reason: str | None
    planner: str  # "modified" | "standard"
    plan_time_s: float
    expansions: int
    length_m: float
    cost: float
    segments: tuple = ()
    waypoints: tuple = ()
    expanded_ne_m: np.ndarray | None = None
    unflyable: tuple = ()  # standard A*: (index, pos_ne_m, reason) per corner R_min cannot fly
    first_path_expansions: int = 0  # modified A*: expansions when its first complete path was found (then polished)
    budget_expansions: int | None = None  # the work budget planned with (None: none)
    time_limit_s: float | None = None  # the wall-clock limit planned with [s] (a hard cap with a budget)
    bound_by: str | None = None  # which limit ended the search: "expansions", "time", or None (it ran its course)

    def to_document(self) -> dict:
        return {
            "status": self.status,
            "reason": self.reason,
            "planner": self.planner,
            "plan_time_s": float(self.plan_time_s),
            "expansions": int(self.expansions),
            "length_m": float(self.length_m),
            "cost": float(self.cost),
            "segments": [s.to_document() for s in self.segments],
            "waypoints": [w.to_document() for w in self.waypoints],
            "budget": {"expansions": self.budget_expansions, "time_limit_s": self.time_limit_s,
                       "bound_by": self.bound_by},
        }


def within_budget(res: PlanResult, params: PlannerParams, elapsed_s: float) -> PlanResult:
    """res with the budget it was planned with and the limit that bound it (budget_expansions,
    time_limit_s, bound_by), after elapsed_s [s] of wall time. With a work budget
    (params.max_expansions) the wall clock is a hard cap: past time_limit_s the result is no_path,
    whatever was found, since a search cut short by the clock depends on the machine's load."""
    cap, over = params.max_expansions, elapsed_s > params.time_limit_s
    if cap is not None and over and res.status == "ok":
        res = dataclasses.replace(res, status="no_path", reason=f"time limit {params.time_limit_s:g} s (the wall-clock "
                                  f"cap over a budget of {cap} expansions) reached after {res.expansions} expansions",
                                  plan_time_s=elapsed_s, length_m=0.0, cost=0.0, segments=(), waypoints=())
    bound = "time" if over else ("expansions" if cap is not None and res.expansions >= cap else None)
    return dataclasses.replace(res, budget_expansions=cap, time_limit_s=float(params.time_limit_s), bound_by=bound)


def path_cost(segments, start_roll_rad: float, k_phi_m_per_rad: float) -> float:
    """Thesis eq. 3.10 summed: length [m] + k_phi * sum |roll change| at every joint [m]."""
    cost, roll = 0.0, start_roll_rad
    for s in segments:
        cost += s.length_m + k_phi_m_per_rad * abs(s.roll_rad - roll)
        roll = s.roll_rad
    return cost
