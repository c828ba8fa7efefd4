"""In-flight replanning when the known no-fly map changes (thesis chapter 6, pop-up threats).

Frame: local horizontal (north, east) [m], heading clockwise from north [rad], signed radius and
roll + = right turn. The new plan is rooted at a committed point ahead on the current plan, whose
position, heading and bank are exact, so the flown path stays G1 across the switch: the path given
to guidance is the committed stretch of the old plan followed by the new plan from that point.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np

from skyscout.planner import geometry as geo
from skyscout.planner import kernels, tables
from skyscout.planner.astar import plan as astar_plan
from skyscout.planner.map import Inflated, NoFlyMap
from skyscout.planner.path import (
    PlannerParams,
    PlanResult,
    Pose2D,
    Segment,
    Waypoint,
    arc_angles,
    arc_segment,
    line_segment,
    path_cost,
    sample_path,
)

_EPS_M = 1e-6  # pieces shorter than this [m] are dropped when a segment is split


@dataclass(frozen=True)
class ReplanParams:
    """Replanning settings. Time [s], lengths [m].

    budget_s: hard wall-time budget of one replan (the planner gets what is left of it);
    commit_margin_m, lookahead_m: the committed point lies speed * budget_s + lookahead_m +
      commit_margin_m ahead: the aircraft flies on while the planner runs, and guidance's target
      point (lookahead_m = its L ahead) must still lie on the common stretch when the plan
      switches, or the switch moves it (a bank-command step); min_commit_m: the shortest lead
      (speed * budget_s + min_commit_m) tried when the longer committed stretch is blocked;
    min_gain_m, min_gain_frac: hysteresis: a clear current plan is replaced only by one cheaper
      by more than max(min_gain_m, min_gain_frac * current cost) (no flipping between routes);
    loiter_radius_m: radius of the fallback loiter circle (None: the planner's R_m);
    loiter_loops: full circles in one loiter plan (re-issued before they run out);
    retry_s: how often a failed replan (loitering, or no fallback) is retried [s];
    repair: try a local detour around the blocked stretch (planner.replan.repair) before a
      search (its turns of repair_radius_m, None: the planner's R_m; in wind, the ground radius
      the wind-aware planner uses); search_share: the fraction of the remaining budget given to the search as its
      time limit (its final shortcut pass runs past the limit);
      budget_expansions: when set, the budget is this many search expansions instead of wall
      time, so a simulated flight replans identically however loaded the machine is (its wall
      time is still measured and reported against budget_s)."""

    budget_s: float = 0.1
    commit_margin_m: float = 10.0
    lookahead_m: float = 0.0
    min_commit_m: float = 5.0
    min_gain_m: float = 20.0
    min_gain_frac: float = 0.05
    loiter_radius_m: float | None = None
    loiter_loops: int = 3
    retry_s: float = 1.0
    repair: bool = True
    repair_radius_m: float | None = None
    search_share: float = 0.6
    budget_expansions: int | None = None

    def problems(self) -> list[tuple[str, str]]:
        out = []
        for name in ("budget_s", "retry_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                out.append((f"replan.{name}", "must be a finite number > 0"))
        for name in ("commit_margin_m", "lookahead_m", "min_commit_m", "min_gain_m", "min_gain_frac"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                out.append((f"replan.{name}", "must be a finite number >= 0"))
        if self.loiter_radius_m is not None and not (math.isfinite(self.loiter_radius_m) and self.loiter_radius_m > 0):
            out.append(("replan.loiter_radius_m", "must be a finite number > 0"))
        if not (isinstance(self.loiter_loops, int) and self.loiter_loops >= 1):
            out.append(("replan.loiter_loops", "must be an integer >= 1"))
        return out


# ---- positions on a plan ----------------------------------------------------------------------
def along_segment_m(seg: Segment, pos_ne_m) -> float:
    """Distance [m] along seg from its start to the foot of pos_ne_m (2,) [m], clamped to [0, L]."""
    p = np.asarray(pos_ne_m, dtype=float)
    if seg.kind == "line":
        h = seg.start_heading_rad
        s = float((p[0] - seg.start_ne_m[0]) * math.cos(h) + (p[1] - seg.start_ne_m[1]) * math.sin(h))
        return min(max(s, 0.0), seg.length_m)
    phi0, dphi = arc_angles(seg)
    phi = math.atan2(p[1] - seg.center_ne_m[1], p[0] - seg.center_ne_m[0])
    prog = geo.mod2pi(math.copysign(1.0, dphi) * (phi - phi0))  # [0, 2 pi) in the turn direction
    sweep = abs(dphi)
    if prog > sweep:  # beyond the end: clamp to whichever end is nearer in angle
        prog = sweep if prog - sweep < geo.TWO_PI - prog else 0.0
    return prog * abs(seg.radius_m)


def split_segment(seg: Segment, s_m: float) -> tuple[Segment | None, Segment | None]:
    """seg cut at s_m [m] from its start: (first, second), None for a piece shorter than 1e-6 m.

    Both pieces keep seg's line or circle exactly (same centre, radius and roll)."""
    s = min(max(float(s_m), 0.0), seg.length_m)
    if s <= _EPS_M:
        return None, seg
    if seg.length_m - s <= _EPS_M:
        return seg, None
    p, h = seg.point_at(s)
    if seg.kind == "line":
        return (line_segment(seg.start_ne_m, seg.start_heading_rad, s, end_ne_m=p),
                line_segment(p, seg.start_heading_rad, seg.length_m - s, end_ne_m=seg.end_ne_m))
    first = Segment("arc", seg.start_ne_m, p, seg.start_heading_rad, h, seg.center_ne_m, seg.radius_m, s, seg.roll_rad)
    second = Segment("arc", p, seg.end_ne_m, h, seg.end_heading_rad, seg.center_ne_m, seg.radius_m,
                     seg.length_m - s, seg.roll_rad)
    return first, second


@dataclass(frozen=True, eq=False)
class Commit:
    """The committed point on the current plan and the plan cut there.

    pose: exact position [m], heading [rad] and bank [rad] (that of the segment holding it);
    committed: the current segment (whole, from its start: guidance keeps its along-track
    position) up to the committed point; ahead: the same stretch from the aircraft's foot point
    on (what must be clear); rest: the current plan after the committed point; lead_m: distance
    [m] from the aircraft to the committed point along the plan; at_end: the plan ends first."""

    pose: Pose2D
    committed: tuple
    ahead: tuple
    rest: tuple
    lead_m: float
    at_end: bool


def commit_point(segments, seg_index: int, pos_ne_m, lead_m: float) -> Commit:
    """The point lead_m [m] ahead of the aircraft at pos_ne_m (2,) [m] along segments, from the
    current segment seg_index on (the aircraft's foot point on it is the along-track origin)."""
    segs = tuple(segments)
    i = min(max(int(seg_index), 0), len(segs) - 1)
    s0 = along_segment_m(segs[i], pos_ne_m)
    _, here = split_segment(segs[i], s0)
    s = s0 + float(lead_m)
    j = i
    while j < len(segs) and s > segs[j].length_m:
        s -= segs[j].length_m
        j += 1
    if j == len(segs):
        last = segs[-1]
        pose = Pose2D(np.asarray(last.end_ne_m, dtype=float), last.end_heading_rad, last.roll_rad)
        ahead = ((here,) if here is not None else ()) + segs[i + 1:]
        return Commit(pose, segs[i:], ahead, (), float(lead_m), True)
    first, second = split_segment(segs[j], s)
    committed = segs[i:j] + ((first,) if first is not None else ())
    rest = ((second,) if second is not None else ()) + segs[j + 1:]
    end_seg = first if first is not None else (segs[j - 1] if j > i else segs[j])
    if first is None and j == i:
        end_pos, end_h = segs[j].start_ne_m, segs[j].start_heading_rad
    else:
        end_pos, end_h = end_seg.end_ne_m, end_seg.end_heading_rad
    pose = Pose2D(np.asarray(end_pos, dtype=float).copy(), float(end_h), float(segs[j].roll_rad))
    # the stretch from the aircraft to the committed point
    if j == i:
        _, tail = split_segment(first, s0) if first is not None else (None, None)
        ahead = (tail,) if tail is not None else ()
    else:
        ahead = ((here,) if here is not None else ()) + segs[i + 1:j] + ((first,) if first is not None else ())
    return Commit(pose, committed, ahead, rest, float(lead_m), False)


# ---- checks -----------------------------------------------------------------------------------
def segments_clear(infl: Inflated, segments) -> np.ndarray:
    """Exact clearance (M,) of each segment against infl (the zones grown by infl.margin_m)."""
    segs = tuple(segments)
    ok = np.ones(len(segs), dtype=bool)
    li = [k for k, s in enumerate(segs) if s.kind == "line"]
    ai = [k for k, s in enumerate(segs) if s.kind == "arc"]
    if li:
        p0 = np.array([segs[k].start_ne_m for k in li], dtype=float)
        p1 = np.array([segs[k].end_ne_m for k in li], dtype=float)
        ok[li] = infl.lines_clear(p0, p1)
    if ai:
        c = np.array([segs[k].center_ne_m for k in ai], dtype=float)
        r = np.array([abs(segs[k].radius_m) for k in ai], dtype=float)
        ang = np.array([arc_angles(segs[k]) for k in ai], dtype=float)
        ok[ai] = infl.arcs_clear(c, r, ang[:, 0], ang[:, 1])
    return ok


def min_clearance_m(world: NoFlyMap, segments, ds_m: float = 1.0) -> float:
    """Smallest distance [m] from points every ds_m [m] along segments to the raw zones."""
    if not segments or not world.zones:
        return math.inf
    pts, _ = sample_path(segments, ds_m)
    return float(np.min(world.clearance_m(pts)))


def ends_at(segments, goal_ne_m) -> bool:
    """Whether the plan ends at goal_ne_m (2,) [m] (within 1e-6 m)."""
    if not segments:
        return False
    return float(np.hypot(*(np.asarray(segments[-1].end_ne_m) - np.asarray(goal_ne_m, dtype=float)))) <= 1e-6


def loiter_segments(infl: Inflated, pose: Pose2D, radius_m: float, loops: int, airspeed_mps: float) -> tuple:
    """A loiter of `loops` circles of radius_m [m] tangent to pose, clear of infl; () if neither
    direction is clear. The side the aircraft already banks to is tried first (no reversal)."""
    first = 1.0 if pose.roll_rad >= 0.0 else -1.0
    for direction in (first, -first):
        rho = direction * radius_m
        c = geo.turn_center(pose.pos_ne_m, pose.heading_rad, rho)
        phi0 = pose.heading_rad - direction * (math.pi / 2)
        halves = np.array([[phi0, direction * math.pi], [phi0 + direction * math.pi, direction * math.pi]])
        if not infl.arcs_clear(np.array([c, c]), np.array([radius_m, radius_m]), halves[:, 0], halves[:, 1]).all():
            continue
        segs, p, h = [], np.asarray(pose.pos_ne_m, dtype=float), pose.heading_rad
        for _ in range(2 * loops):
            sg = arc_segment(p, h, rho, direction * math.pi, airspeed_mps)
            segs.append(sg)
            p, h = sg.end_ne_m, sg.end_heading_rad
        return tuple(segs)
    return ()


# ---- local repair -----------------------------------------------------------------------------
def word_segments(p0_ne_m, h0_rad: float, pieces, radius_m: float, airspeed_mps: float) -> tuple:
    """Segments of a Dubins word [(turn sign, length_m), ...] flown from pose (p0 [m], h0 [rad])."""
    segs, p, h = [], np.asarray(p0_ne_m, dtype=float), float(h0_rad)
    for sign, length in pieces:
        if length <= 1e-9:
            continue
        sg = (line_segment(p, h, length) if sign == 0
              else arc_segment(p, h, sign * radius_m, length / (sign * radius_m), airspeed_mps))
        segs.append(sg)
        p, h = sg.end_ne_m, sg.end_heading_rad
    return tuple(segs)


def _cut(segments: tuple, s_m: float) -> tuple[Pose2D, tuple]:
    """Pose [m, rad, rad] at s_m [m] along segments and the segments after it."""
    s = s_m
    for j, sg in enumerate(segments):
        if s <= sg.length_m:
            _, second = split_segment(sg, s)
            p, h = sg.point_at(s)
            return Pose2D(p, h, sg.roll_rad), ((second,) if second is not None else ()) + segments[j + 1:]
        s -= sg.length_m
    last = segments[-1]
    return Pose2D(np.asarray(last.end_ne_m, dtype=float), last.end_heading_rad, last.roll_rad), ()


def _free_distance(infl: Inflated, pts: np.ndarray) -> np.ndarray:
    """infl.free_distance(pts) [m] by the planner's compiled point law (kernels.free_distance_point):
    the same quantity, equal to rounding (~1e-13 m), ~20 x faster on a replan's few hundred samples."""
    return kernels.free_field(np.ascontiguousarray(pts, dtype=float), math.inf, infl.kernel_zones())


def _certain(infl: Inflated, segs: tuple, ds_m: float = 2.0) -> int:
    """Sampled verdict on segments: -1 certainly blocked, 1 certainly clear, 0 undecided.

    free_distance is 1-Lipschitz and every path point lies within ds_m / 2 of a sample."""
    pts, _ = sample_path(segs, ds_m)
    f = _free_distance(infl, pts)
    if (f < -1e-6).any():  # 1e-6 m: rounding on a boundary the piece was planned to touch
        return -1
    return 1 if f.min() >= 0.5 * ds_m else 0


def repair(infl: Inflated, start: Pose2D, rest: tuple, params: PlannerParams, max_checks: int = 10,
           radius_m: float | None = None) -> tuple | None:
    """A detour around the blocked part of `rest` (the plan after the committed point `start`):
    Dubins pieces of radius R_m to a via pose beside the blocked stretch (offset along its normal,
    plan heading) and on to a rejoin pose on the plan beyond it, shortest first, the first clear
    one. Returns the segments from start to the goal, or None. Keeps the route of the plan
    (consistent replans), at a few clearance checks instead of a search."""
    if not rest:
        return None
    pts, _ = sample_path(rest, 2.0)
    free = _free_distance(infl, pts)
    bad = np.nonzero(free < -1e-6)[0]  # 1e-6 m: the plan may touch the inflated boundary it was planned on
    if len(bad) == 0:
        return None
    total = float(sum(sg.length_m for sg in rest))
    s_pts = np.interp(np.arange(len(pts)), [0, len(pts) - 1], [0.0, total])  # near enough: ranks only
    s_a, s_b = float(s_pts[bad[0]]), float(s_pts[bad[-1]])
    R, V = (params.min_turn_radius_m if radius_m is None else radius_m), params.airspeed_mps
    width = max(s_b - s_a, 2.0)
    mid_pose, _ = _cut(rest, 0.5 * (s_a + s_b))
    n = np.array([-math.sin(mid_pose.heading_rad), math.cos(mid_pose.heading_rad)])
    joins = [(s_b + extra, *_cut(rest, s_b + extra)) for extra in (1.5 * R, 3.0 * R, 6.0 * R) if s_b + extra < total]
    # the shortest word to each via pose, and on from it to each rejoin pose (compiled, all at once)
    vias = np.array([mid_pose.pos_ne_m + side * (d * width + infl.margin_m) * n
                     for d in (0.5, 0.8, 1.2, 1.7, 2.4) for side in (1.0, -1.0)]).reshape(-1, 2)
    h_via = float(mid_pose.heading_rad)
    nv, nj = len(vias), len(joins)
    s1, l1, ok1 = kernels.shortest_words(np.tile(np.asarray(start.pos_ne_m, dtype=float), (nv, 1)),
                                         np.full(nv, float(start.heading_rad)), vias, np.full(nv, h_via), R)
    ends = np.array([join.pos_ne_m for _, join, _ in joins], dtype=float).reshape(-1, 2)
    h_join = np.array([join.heading_rad for _, join, _ in joins], dtype=float)
    s2, l2, ok2 = kernels.shortest_words(np.repeat(vias, nj, axis=0), np.full(nv * nj, h_via), np.tile(ends, (nv, 1)),
                                         np.tile(h_join, nv), R)
    cands = []
    for v in range(nv):
        if not ok1[v]:
            continue
        w1 = tuple(zip(s1[v].tolist(), l1[v].tolist()))
        len1 = sum(L for _, L in w1)
        for m, (s_j, _, after) in enumerate(joins):
            q = v * nj + m
            if ok2[q]:
                w2 = tuple(zip(s2[q].tolist(), l2[q].tolist()))
                cands.append((len1 + sum(L for _, L in w2) + total - s_j, len(cands), vias[v], w1, w2, after))
    cands.sort(key=lambda c: (c[0], c[1]))
    for _, _, via, p1, p2, after in cands[:max_checks]:
        segs = word_segments(start.pos_ne_m, start.heading_rad, p1, R, V)
        segs += word_segments(via, mid_pose.heading_rad, p2, R, V)
        if not segs:
            continue
        # `after` (beyond the blocked stretch) had every 2 m sample free: by the 1-Lipschitz free
        # distance it keeps >= margin - 1 m from every zone; the old plan was exact-checked there
        if _clear(infl, segs):
            return segs + after
    return None


def _clear(infl: Inflated, segs: tuple) -> bool:
    verdict = _certain(infl, segs) if segs else 1
    return verdict == 1 or (verdict == 0 and bool(segments_clear(infl, segs).all()))


# ---- the decision -----------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class ReplanDecision:
    """What one replan decided.

    action: "keep" (current plan stays: still clear and no clearly better one, or nothing left
    to change), "switch" (segments = committed stretch + new plan), "loiter" (no plan in time and
    the current one is blocked: segments = committed stretch + a clear loiter) or "none" (no plan
    and no clear loiter: the current plan stays, retry); segments: the plan to fly from now on
    (the very object given when kept); plan: the new plan from the committed point (None when
    none was found); flown: a PlanResult of the whole plan to fly (for recordings), None on keep;
    commit: the committed point; margin_m: the margin planned with [m] (smaller than the
    planner's only when the new zone came too close for it); reason; elapsed_s: wall time [s]."""

    action: str
    segments: tuple
    plan: PlanResult | None
    flown: PlanResult | None
    commit: Commit | None
    margin_m: float
    reason: str
    elapsed_s: float


def _flown_result(segments: tuple, new: PlanResult | None, start_roll_rad: float, params: PlannerParams,
                  elapsed_s: float, planner_name: str) -> PlanResult:
    """The whole plan to fly as a PlanResult (waypoints at every segment end)."""
    wps, g, roll = [], 0.0, start_roll_rad
    s0 = segments[0]
    wps.append(Waypoint(np.asarray(s0.start_ne_m, dtype=float).copy(), s0.start_heading_rad, start_roll_rad,
                        None, 0.0, 0.0))
    for s in segments:
        g += s.length_m + params.k_phi_m_per_rad * abs(s.roll_rad - roll)
        roll = s.roll_rad
        wps.append(Waypoint(np.asarray(s.end_ne_m, dtype=float).copy(), s.end_heading_rad, s.roll_rad,
                            None if s.center_ne_m is None else np.asarray(s.center_ne_m).copy(), g, 0.0))
    return PlanResult("ok", None, planner_name, elapsed_s, 0 if new is None else new.expansions,
                      float(sum(s.length_m for s in segments)),
                      path_cost(segments, start_roll_rad, params.k_phi_m_per_rad), tuple(segments), tuple(wps))


def replan(world: NoFlyMap, segments, seg_index: int, pos_ne_m, speed_mps: float, goal_ne_m,
           goal_heading_rad: float | None, params: PlannerParams, rp: ReplanParams, planner=None) -> ReplanDecision:
    """Decide the plan to fly after the known map changed to `world` (or to retry a failed replan).

    segments: the plan being flown; seg_index: its current segment (guidance memory); pos_ne_m
    (2,) [m] the aircraft's position; speed_mps [m/s] its ground speed (how far it flies while the
    planner runs); goal_ne_m (2,) [m], goal_heading_rad [rad] or None; params: planner settings
    (margin_m, R_m, k_phi ...); rp: replanning settings; planner: plan(world, start, goal, heading,
    params) -> PlanResult (default planner.astar.plan; the wind-aware one can be given).
    Deterministic except where the time budget cuts the search."""

    kernels.warm_up()  # the compiled planner loads once per process, outside the budget
    t0 = time.perf_counter()
    if planner is None:
        planner = astar_plan
    segs = tuple(segments or ())  # None: no plan flown (missions 0-3 whose take-off plan failed)
    if not segs:
        return ReplanDecision("none", segs, None, None, None, params.margin_m, "no current plan",
                              time.perf_counter() - t0)
    goal = np.asarray(goal_ne_m, dtype=float)
    infl = tables.inflated_map(world, params.margin_m)
    margin = params.margin_m
    commit = None
    fly_m = max(0.0, speed_mps) * rp.budget_s
    for lead in (fly_m + rp.lookahead_m + rp.commit_margin_m, fly_m + rp.min_commit_m):
        commit = commit_point(segs, seg_index, pos_ne_m, lead)
        if segments_clear(infl, commit.ahead).all():
            break
    else:
        c = min_clearance_m(world, commit.ahead)
        if c <= 0.0:
            return ReplanDecision("none", segs, None, None, commit, margin,
                                  f"the committed stretch ({commit.lead_m:.0f} m) crosses a zone",
                                  time.perf_counter() - t0)
        margin = 0.5 * c  # the aircraft will pass this close anyway: plan away with what is left
        infl = tables.inflated_map(world, margin)
    to_goal = ends_at(segs, goal)
    rest_clear = to_goal and bool(segments_clear(infl, commit.rest).all())
    if commit.at_end:
        act = "keep" if to_goal and segments_clear(infl, commit.ahead).all() else "none"
        return ReplanDecision(act, segs, None, None, commit, margin, "the plan ends within the committed stretch",
                              time.perf_counter() - t0)
    if not rest_clear and to_goal and rp.repair:
        fixed = repair(infl, commit.pose, commit.rest, params, radius_m=rp.repair_radius_m)
        if fixed is not None:
            full = commit.committed + fixed
            elapsed = time.perf_counter() - t0
            flown = _flown_result(full, None, full[0].roll_rad, params, elapsed, "repair")
            return ReplanDecision("switch", full, None, flown, commit, margin, "current plan blocked: local detour",
                                  elapsed)
    new = None
    # A zone close ahead of the committed point can leave no way round at the full margin: the
    # search is then exhausted at once, and is repeated with half the margin, then none.
    for m in (margin, 0.5 * margin, 0.0) if rest_clear is False else (margin,):
        if rp.budget_expansions is None:
            left = rp.budget_s - (time.perf_counter() - t0)
            if left <= 0.0:
                break
            # the search's limit is checked per expansion; its last steps (shortcut pass) run past it
            over = {"margin_m": m, "time_limit_s": rp.search_share * left, "max_expansions": None}
        else:  # deterministic work budget; the wall limit is only a safety net far above it
            over = {"margin_m": m, "max_expansions": rp.budget_expansions,
                    "time_limit_s": max(1.0, 20.0 * rp.budget_s)}
        if hasattr(params, "polish_expansions"):  # in flight the first plan found is taken: half the time
            over["polish_expansions"] = 0
        new = planner(world, commit.pose, goal, goal_heading_rad, dataclasses.replace(params, **over))
        if new.status == "ok" or (new.reason or "").startswith("time limit"):
            margin = m if new.status == "ok" else margin
            break
        if m == 0.0:
            break
    found = new is not None and new.status == "ok"
    elapsed = time.perf_counter() - t0
    if found and elapsed > rp.budget_s and rp.budget_expansions is None:
        found = False  # the planner's own limit is checked per expansion; the budget is hard
    if found:
        full = commit.committed + tuple(new.segments)
        if rest_clear:
            old_cost = path_cost(commit.rest, commit.pose.roll_rad, params.k_phi_m_per_rad)
            need = max(rp.min_gain_m, rp.min_gain_frac * old_cost)
            if new.cost >= old_cost - need:
                return ReplanDecision("keep", segs, new, None, commit, margin,
                                      f"current plan still clear; new plan {new.cost:.0f} not better than "
                                      f"{old_cost:.0f} by {need:.0f}", time.perf_counter() - t0)
        flown = _flown_result(full, new, full[0].roll_rad, params, elapsed, new.planner)
        why = "cheaper plan" if rest_clear else "current plan blocked"
        return ReplanDecision("switch", full, new, flown, commit, margin, why, time.perf_counter() - t0)
    if rest_clear:
        return ReplanDecision("keep", segs, new, None, commit, margin, "current plan still clear; no new plan in time",
                              time.perf_counter() - t0)
    radius = rp.loiter_radius_m if rp.loiter_radius_m is not None else params.min_turn_radius_m
    why = "no plan in time" if new is None or new.status == "ok" else f"no plan: {new.reason}"
    for m in (margin, 0.5 * margin, 0.0):  # a zone close ahead may leave only a tighter circle clear
        loiter = loiter_segments(infl if m == margin else tables.inflated_map(world, m), commit.pose, radius,
                                 rp.loiter_loops, params.airspeed_mps)
        if loiter:
            margin = m
            break
    if loiter:
        full = commit.committed + loiter
        flown = _flown_result(full, None, full[0].roll_rad, params, time.perf_counter() - t0, "loiter")
        return ReplanDecision("loiter", full, new, flown, commit, margin, why, time.perf_counter() - t0)
    return ReplanDecision("none", segs, new, None, commit, margin, why + "; no clear loiter", time.perf_counter() - t0)
