"""Pop-up threats: no-fly zones that appear at a time or become known within a detection range,
and the ThreatMonitor the closed loop calls every step to replan when the known map changes.

Frame: local NED, positions (north, east) [m]; times [s] of simulated flight. The monitor works
on the navigation solution (what the aircraft knows), the metrics on truth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from skyscout.gnc import guidance
from skyscout.gnc.missions import goal_loiter_center
from skyscout.planner.kernels import distance_to_path
from skyscout.planner.map import CircleZone, NoFlyMap, PolygonZone
from skyscout.planner.path import PlannerParams
from skyscout.planner.replan import ReplanDecision, ReplanParams, commit_point, replan
from skyscout.sim.core.trajectory import Event, Trajectory
from skyscout.sim.loop.metrics import min_clearance_m

_DETECT_CHECK_S = 0.1  # detection ranges are tested at 10 Hz: 1.3 m of flight at 13 m/s


@dataclass(frozen=True, eq=False)
class OnPath:
    """A circle placed on the plan being flown when the threat appears: its centre ahead_m [m]
    along the plan from the aircraft, offset lateral_m [m] to the right of the plan's heading."""

    ahead_m: float
    radius_m: float
    lateral_m: float = 0.0


@dataclass(frozen=True, eq=False)
class Threat:
    """A pop-up no-fly zone: `zone` (fixed) or `on_path` (placed when it appears); it exists from
    appear_s [s] and becomes known then, or, with detect_range_m [m], once the aircraft is that
    close to its boundary."""

    name: str
    zone: PolygonZone | CircleZone | None
    on_path: OnPath | None
    appear_s: float = 0.0
    detect_range_m: float | None = None


@dataclass(frozen=True, eq=False)
class ThreatSetup:
    """Everything the monitor needs, validated (see sim.config.scenario): the threats, the static map,
    the goal (2,) [m] and arrival heading [rad] or None, planner and replanning settings, and the
    planner to call (planner.astar.plan when None)."""

    threats: tuple
    world: NoFlyMap
    goal_ne_m: np.ndarray
    goal_heading_rad: float | None
    planner_params: PlannerParams
    replan_params: ReplanParams = field(default_factory=ReplanParams)
    planner: object = None

    def start(self, segments) -> "ThreatMonitor":
        return ThreatMonitor(self, tuple(segments))


def _zone_distance_m(zone, pos_ne_m: np.ndarray) -> float:
    """Distance [m] from a point to a zone's boundary (negative inside)."""
    return min_clearance_m(NoFlyMap(np.array([[-1e9, -1e9], [1e9, 1e9]]), (zone,)), pos_ne_m[None])


class ThreatMonitor:
    """Per-flight state: which threats are known, the plan being flown and every replan made.

    timeline: [(t_s, segments)] the plans flown and when each became active (the first at 0);
    decisions: [(t_s, ReplanDecision)]; known: [(t_s, name, zone)] zones in the order learnt."""

    def __init__(self, setup: ThreatSetup, segments: tuple):
        self.setup = setup
        self.timeline: list[tuple[float, tuple]] = [(0.0, segments)]
        self.decisions: list[tuple[float, ReplanDecision]] = []
        self.known: list[tuple[float, str, object]] = []
        self._pending = list(range(len(setup.threats)))
        self._placed: dict[int, object] = {}
        self._world = setup.world
        self._retry_at = math.inf
        self._next_detect = 0.0

    def known_world(self) -> NoFlyMap:
        """The static zones plus every threat known so far."""
        return self._world

    def world_known(self, n: int) -> NoFlyMap:
        """The static zones plus the first n threats learnt (known[:n]): the map known from known[n-1]'s time."""
        static = self.setup.world
        return NoFlyMap(static.extent_ne_m, static.zones + tuple(zone for _, _, zone in self.known[:n]))

    def step(self, t_s: float, nav, seg_index: int, segments, events: list) -> tuple:
        """Learn threats due at t_s [s], replan if the known map changed (or a retry is due), and
        return the plan to fly (the object given when nothing changed). Appends Events."""
        learnt = False
        if self._pending and t_s + 1e-9 >= self._next_detect:
            self._next_detect = t_s + _DETECT_CHECK_S
            pos = np.array([float(nav.pos_ned_m[0]), float(nav.pos_ned_m[1])])
            for i in list(self._pending):
                th = self.setup.threats[i]
                if t_s + 1e-9 < th.appear_s:
                    continue
                zone = self._placed.get(i)
                if zone is None:
                    zone = th.zone if th.zone is not None else self._place(th.on_path, segments, seg_index, pos)
                    if zone is None:
                        self._pending.remove(i)
                        events.append(Event(t_s, "threat", f"{th.name}: not placed (the plan ends within "
                                                           f"{th.on_path.ahead_m:g} m)"))
                        continue
                    self._placed[i] = zone
                if th.detect_range_m is not None and _zone_distance_m(zone, pos) > th.detect_range_m:
                    continue
                self._pending.remove(i)
                self.known.append((t_s, th.name, zone))
                self._world = NoFlyMap(self._world.extent_ne_m, self._world.zones + (zone,))
                events.append(Event(t_s, "threat", f"{th.name}: known at {_zone_text(zone)}"))
                learnt = True
        if not learnt and t_s + 1e-9 < self._retry_at:
            return segments
        pos = (float(nav.pos_ned_m[0]), float(nav.pos_ned_m[1]))
        speed = math.hypot(float(nav.vel_ned_mps[0]), float(nav.vel_ned_mps[1]))
        s = self.setup
        d = replan(self._world, segments, seg_index, pos, speed, s.goal_ne_m, s.goal_heading_rad, s.planner_params,
                   s.replan_params, planner=s.planner)
        self.decisions.append((t_s, d))
        self._retry_at = t_s + s.replan_params.retry_s if d.action in ("loiter", "none") else math.inf
        events.append(Event(t_s, "replan", f"{d.action}: {d.reason} ({d.elapsed_s * 1e3:.1f} ms"
                                           + (f", margin {d.margin_m:.1f} m"
                                              if d.margin_m < s.planner_params.margin_m else "")
                                           + ")"))
        if d.action in ("switch", "loiter"):
            self.timeline.append((t_s, d.segments))
            return d.segments
        return segments

    @staticmethod
    def _place(on_path: OnPath, segments, seg_index: int, pos: np.ndarray):
        if not segments:
            return None
        c = commit_point(segments, seg_index, pos, on_path.ahead_m)
        if c.at_end:
            return None
        h = c.pose.heading_rad
        center = c.pose.pos_ne_m + on_path.lateral_m * np.array([-math.sin(h), math.cos(h)])
        return CircleZone(center, float(on_path.radius_m))

    # ---- after the flight -------------------------------------------------------------------
    def flown_plans(self) -> list:
        """(t_s, PlanResult) of every plan switched to, for the recording."""
        return [(t, d.flown) for t, d in self.decisions if d.flown is not None]

    def cross_track_m(self, traj: Trajectory, loiter_r_m: float) -> np.ndarray:
        """Truth cross-track error per row [m] against the plan active at that row (mission 4),
        or the goal loiter circle of the last plan; NaN elsewhere."""

        t, seg, mission = traj["t_s"], traj["segment_index"], traj["mission"]
        pos = traj.pos_ne_m()
        xte = np.full(len(traj), np.nan)
        starts = [tk for tk, _ in self.timeline] + [math.inf]
        for k, (tk, segs) in enumerate(self.timeline):
            rows = (mission == 4) & (seg >= 0) & (t >= tk - 1e-9) & (t < starts[k + 1] - 1e-9)
            if segs and rows.any():
                xte[rows] = distance_to_path(segs, pos[rows])
        last = self.timeline[-1][1]
        circle = (mission == 4) & (seg < 0)
        if last and circle.any():
            cn, ce, _ = goal_loiter_center(guidance.compile_path(last), loiter_r_m)
            xte[circle] = np.abs(np.hypot(pos[circle, 0] - cn, pos[circle, 1] - ce) - abs(loiter_r_m))
        return xte

    def metrics(self, traj: Trajectory) -> dict:
        """Replan count and times, and clearance to each threat from the time it became known."""
        times = np.array([d.elapsed_s for _, d in self.decisions], dtype=float)
        acts = [d.action for _, d in self.decisions]
        out = {
            "replan_count": len(self.decisions),
            "replan_switch_count": acts.count("switch"),
            "replan_loiter_count": acts.count("loiter"),
            "replan_fail_count": acts.count("none"),
            "replan_time_p50_s": float(np.percentile(times, 50)) if times.size else None,
            "replan_time_max_s": float(times.max()) if times.size else None,
            "threats_known": len(self.known),
            "threat_min_clearance_m": None,
            "threats_entered": 0,
        }
        if self.known and len(traj):
            t, pos = traj["t_s"], traj.pos_ne_m()
            cmin, entered = math.inf, 0
            for tk, _, zone in self.known:
                rows = t >= tk - 1e-9
                if rows.any():
                    # the zone checks' law (metrics.min_clearance_m), so a run ended inside a threat counts it
                    c = min_clearance_m(NoFlyMap(self.setup.world.extent_ne_m, (zone,)), pos[rows])
                    cmin = min(cmin, c)
                    entered += int(c < 0.0)
            out["threat_min_clearance_m"] = cmin
            out["threats_entered"] = entered
        return out


def _zone_text(zone) -> str:
    if isinstance(zone, CircleZone):
        return f"circle centre ({zone.center_ne_m[0]:.0f}, {zone.center_ne_m[1]:.0f}) m, radius {zone.radius_m:.0f} m"
    v = np.asarray(zone.vertices_ne_m)
    return f"polygon of {len(v)} vertices about ({v[:, 0].mean():.0f}, {v[:, 1].mean():.0f}) m"
