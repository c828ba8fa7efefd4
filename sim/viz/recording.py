"""Rerun recordings of a plan, a flight and a campaign, logged in bulk after the run.

World: local NED logged as `rr.ViewCoordinates.FRD` on "world" (x north, y east, z down; Rerun's
RIGHT_HAND_Z_DOWN is right-back-down, not NED), so z = -alt_m. Body shapes are in FRD. Time
series use the timeline "sim_time" (duration, seconds) and whole-column `send_columns`; angles are
shown in degrees, and every series entity carries its unit in its name. The same track, map and
plans are also logged on "geo" as latitude/longitude (EPSG:4326, through the scenario's zero LLH)
for the map view. Entity tree: docs/recordings.md.
"""

from __future__ import annotations

import math
import os
import tempfile
import uuid
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from skyscout.gnc.frames import ZeroLlh, ned_to_llh
from skyscout.planner.map import CircleZone
from skyscout.planner.path import sample_path
from skyscout.sim.core.trajectory import Event, Trajectory

RAD_TO_DEG = 180.0 / math.pi
APPLICATION_ID = "skyscout"
TIMELINE = "sim_time"

# Display colours (RGBA); styling only, nothing in the simulation depends on them.
_GROUND = (150, 150, 150, 255)
_ZONE = (220, 40, 40, 255)
_ZONE_INFLATED = (255, 150, 40, 255)
_PLAN = (40, 200, 80, 255)
_STANDARD = (200, 120, 255, 255)
_TRACK = (60, 140, 255, 255)
_SHADOW = (60, 140, 255, 90)
_AIRCRAFT = (250, 250, 250, 255)
_AIRCRAFT_ON_MAP = (20, 20, 20, 255)  # dark: map tiles are light
_TARGET = (255, 230, 0, 255)
_WIND = (120, 220, 255, 255)
_PASS = (60, 200, 90, 200)
_FAIL = (230, 50, 50, 255)
_WORST = (255, 0, 200, 255)


# --------------------------------------------------------------------------------------------
# Geometry helpers (pure, vectorised)
# --------------------------------------------------------------------------------------------
def ned_points(ne_m: np.ndarray, alt_m) -> np.ndarray:
    """(K,2) [north, east] [m] at altitude alt_m [m, up] (scalar or (K,)) -> (K,3) NED [m]."""
    ne = np.asarray(ne_m, dtype=float).reshape(-1, 2)
    down = -np.broadcast_to(np.asarray(alt_m, dtype=float), (len(ne),))
    return np.column_stack([ne, down])


def quat_xyzw_ned_from_frd(roll_rad: np.ndarray, pitch_rad: np.ndarray, yaw_rad: np.ndarray) -> np.ndarray:
    """Unit quaternions (N,4) in Rerun's (x, y, z, w) order rotating FRD body vectors into NED.

    Z-Y-X Euler sequence (yaw, then pitch, then roll), the same rotation as gnc.frames.ned_from_frd."""
    hr, hp, hy = 0.5 * np.asarray(roll_rad), 0.5 * np.asarray(pitch_rad), 0.5 * np.asarray(yaw_rad)
    cr, sr, cp, sp, cy, sy = np.cos(hr), np.sin(hr), np.cos(hp), np.sin(hp), np.cos(hy), np.sin(hy)
    return np.column_stack([
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    ])


def circle_ring_ne(center_ne_m, radius_m: float, n_points: int = 72) -> np.ndarray:
    """Closed ring (n_points+1, 2) [m] around a circle: first point repeated at the end."""
    a = np.linspace(0.0, 2.0 * math.pi, n_points + 1)
    c = np.asarray(center_ne_m, dtype=float)
    return np.column_stack([c[0] + radius_m * np.cos(a), c[1] + radius_m * np.sin(a)])


def polygon_ring_ne(vertices_ne_m) -> np.ndarray:
    """Closed ring (K+1, 2) [m] through a polygon's vertices."""
    v = np.asarray(vertices_ne_m, dtype=float)
    return np.vstack([v, v[:1]])


def inflated_polygon_ring_ne(vertices_ne_m, margin_m: float, max_step_rad: float = math.pi / 18) -> np.ndarray:
    """Closed outline (M,2) [m] of a simple polygon grown by margin_m [m] (Minkowski sum with a disc).

    Edges move out by margin_m; convex corners become arcs of radius margin_m about the vertex
    (sampled at most max_step_rad apart) and reflex corners the meet of the two offset edges.
    Display geometry: it follows the planner's inflation (distance <= margin_m is blocked)."""
    v = np.asarray(vertices_ne_m, dtype=float)
    if margin_m <= 0.0:
        return polygon_ring_ne(v)
    x, y = v[:, 0], v[:, 1]
    area2 = float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))
    if area2 < 0.0:  # make the arithmetic (n, e) orientation counter-clockwise
        v = v[::-1]
    edge = np.roll(v, -1, axis=0) - v
    edge /= np.linalg.norm(edge, axis=1, keepdims=True)
    normal = np.column_stack([edge[:, 1], -edge[:, 0]])  # outward for a counter-clockwise ring
    out: list[np.ndarray] = []
    k = len(v)
    for i in range(k):
        n_in, n_out = normal[i - 1], normal[i]
        turn = float(edge[i - 1, 0] * edge[i, 1] - edge[i - 1, 1] * edge[i, 0])
        if turn >= 0.0:  # convex corner (or straight): arc about the vertex
            a0 = math.atan2(n_in[1], n_in[0])
            da = (math.atan2(n_out[1], n_out[0]) - a0) % (2.0 * math.pi)
            steps = max(1, int(math.ceil(da / max_step_rad)))
            ang = a0 + da * np.linspace(0.0, 1.0, steps + 1)
            out.append(v[i] + margin_m * np.column_stack([np.cos(ang), np.sin(ang)]))
        else:  # reflex corner: the two offset edges meet on the bisector
            bis = n_in + n_out
            out.append((v[i] + margin_m * bis / (1.0 + float(n_in @ n_out)))[None, :])
    ring = np.vstack(out)
    return np.vstack([ring, ring[:1]])


def zone_ring_ne(zone, margin_m: float = 0.0) -> np.ndarray:
    """Closed outline (K,2) [m] of a planner.map CircleZone or PolygonZone grown by margin_m [m]."""

    if isinstance(zone, CircleZone):
        return circle_ring_ne(zone.center_ne_m, float(zone.radius_m) + margin_m)
    return inflated_polygon_ring_ne(zone.vertices_ne_m, margin_m)


def zone_rings_ne(world, margin_m: float = 0.0) -> list[np.ndarray]:
    """Closed outlines (K_i, 2) [m] of every no-fly zone of a planner.map.NoFlyMap, grown by margin_m."""
    return [zone_ring_ne(z, margin_m) for z in world.zones]


def _prism_strips(ring_ne: np.ndarray, ground_alt_m: float, top_alt_m: float, n_posts: int = 8) -> list[np.ndarray]:
    """A closed ring as two NED strips [m]: on the ground, and at top_alt_m with vertical posts
    drawn as down-and-up excursions (at every vertex of a polygon, n_posts around a sampled ring)."""
    k = len(ring_ne) - 1
    step = max(1, k // n_posts) if k > 12 else 1
    posts = np.zeros(k + 1, dtype=bool)
    posts[:k:step] = True
    # top ring with, at each post, the ground point and the top point again
    reps = np.where(posts, 3, 1)
    idx = np.repeat(np.arange(k + 1), reps)
    alt = np.full(len(idx), top_alt_m)
    starts = np.cumsum(reps) - reps
    alt[starts[posts] + 1] = ground_alt_m
    return [ned_points(ring_ne, ground_alt_m), ned_points(ring_ne[idx], alt)]


def extent_ring_ne(extent_ne_m) -> np.ndarray:
    (n0, e0), (n1, e1) = np.asarray(extent_ne_m, dtype=float)
    return np.array([[n0, e0], [n0, e1], [n1, e1], [n1, e0], [n0, e0]])


def body_outline_frd(scale: float) -> list[np.ndarray]:
    """A Skyscout-sized outline (span 1.4 m, length 1.0 m) in the FRD body frame, scaled [m]."""
    s = float(scale)
    fuselage = np.array([[0.45, 0, 0], [-0.55, 0, 0]])
    wing = np.array([[0.12, -0.70, 0], [0.12, 0.70, 0], [-0.08, 0.70, 0], [-0.08, -0.70, 0], [0.12, -0.70, 0]])
    tail = np.array([[-0.45, -0.25, 0], [-0.45, 0.25, 0], [-0.55, 0.25, 0], [-0.55, -0.25, 0], [-0.45, -0.25, 0]])
    fin = np.array([[-0.42, 0, 0], [-0.55, 0, -0.22], [-0.55, 0, 0]])  # up is -z in FRD
    return [p * s for p in (fuselage, wing, tail, fin)]


def _drawing_scale(extent_ne_m) -> float:
    """Body outline magnification: the 1.4 m span drawn ~1.5 % of the map diagonal, at least 1x."""
    ext = np.asarray(extent_ne_m, dtype=float)
    diag_m = float(np.hypot(*(ext[1] - ext[0])))
    return max(1.0, round(0.015 * diag_m / 1.4))


def plan_polyline_ne(segments, ds_m: float = 2.0) -> np.ndarray:
    """The plan as (K,2) [north, east] [m] points, arcs sampled every ds_m [m] (planner.path.sample_path)."""
    if not segments:
        return np.zeros((0, 2))

    pts, _headings = sample_path(segments, ds_m)
    return pts


# --------------------------------------------------------------------------------------------
# Recording plumbing
# --------------------------------------------------------------------------------------------
def temporary_path(path: Path, pid: int) -> Path:
    """Where process pid writes the recording path until it is complete (then renamed into place)."""
    return path.with_name(f"{path.name}.{pid}.tmp")


class _Recording:
    """A RecordingStream saved to a temporary file, renamed into place once complete."""

    def __init__(self, path, recording_id: str | None, blueprint: "_Blueprint", name: str):
        import rerun as rr  # heavy (rerun 0.49 s): imported only where it is used

        self.rr = rr
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._tmp = temporary_path(self.path, os.getpid())
        self.rec = rr.RecordingStream(APPLICATION_ID, recording_id=recording_id or str(uuid.uuid4()))
        _save_with_default_blueprint(rr, self.rec, self._tmp, blueprint)
        self.rec.set_log_time_enabled(False)
        self.rec.send_recording_name(name)

    def static(self, entity: str, *archetypes) -> None:
        self.rec.log(entity, *archetypes, static=True)

    def time_column(self, t_s: np.ndarray):
        """sim_time index column for times t_s [s] (build once, reuse across sends)."""
        return self.rr.TimeColumn(TIMELINE, duration=t_s)

    def columns(self, entity: str, t_s, columns) -> None:
        """Whole columns at times t_s [s] (an array or a time_column())."""
        index = t_s if isinstance(t_s, self.rr.TimeColumn) else self.time_column(t_s)
        self.rec.send_columns(entity, indexes=[index], columns=columns)

    def close(self) -> Path:
        """Finish the file and move it into place."""
        self.rec.flush()
        self.rec.disconnect()
        os.replace(self._tmp, self.path)
        return self.path

    def __enter__(self) -> "_Recording":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is not None:  # a failed recording leaves no partial file behind
            self.rec.disconnect()
            self._tmp.unlink(missing_ok=True)
        self.rec = None
        _free_dropped_streams(self.rr)


def _save_with_default_blueprint(rr, rec, path: Path, blueprint) -> None:
    """rec.save(path, default_blueprint=...) for blueprint, a _Blueprint, through a stream closed after.

    Rerun 0.41 turns a blueprint into data through a stream of its own whose memory sink keeps
    that stream alive, so rec.save(..., default_blueprint=...) leaves it behind for good (with
    the data stream it pins: 4 threads and ~5 MB per recording). Closing it once the file sink
    has taken its content lets _free_dropped_streams release both. The blueprint's chunks are
    built once per process (_blueprint_chunks) and re-sent to each recording: building them is
    ~4 ms of Python per recording. Falls back to the plain call if the SDK's internals are not
    the ones of 0.41."""
    try:
        from rerun_bindings import save  # heavy (rerun 0.49 s): imported only where it is used

        chunks = _blueprint_chunks(rr, blueprint)
        stream = _new_blueprint_stream(rr)
        storage = stream.memory_recording().storage
        rr.send_chunks(chunks, recording=stream)
    except (ImportError, AttributeError, TypeError, ValueError, OSError):
        rec.save(path, default_blueprint=blueprint.make())
        return
    save(path=str(path), default_blueprint=storage, recording=rec.to_native())
    stream.disconnect()


@dataclass(frozen=True)
class _Blueprint:
    """A default blueprint by name and arguments (the cache key) and the function that builds it."""

    key: tuple
    factory: object  # callable(*args) -> rerun.blueprint.Blueprint

    def make(self):
        return self.factory(*self.key[1:])


_BLUEPRINT_CHUNKS: dict[tuple, list] = {}


def _new_blueprint_stream(rr):
    from rerun_bindings import new_blueprint  # heavy (rerun 0.49 s): imported only where it is used

    return rr.RecordingStream._from_native(new_blueprint(
        application_id=APPLICATION_ID, make_default=False, make_thread_default=False, default_enabled=True))


def _blueprint_chunks(rr, blueprint: _Blueprint) -> list:
    """The chunks (rerun.chunk.Chunk) of a blueprint, built once per process and key: logged to a
    blueprint stream in memory, written out and read back (Rerun 0.41 has no in-memory reader)."""
    chunks = _BLUEPRINT_CHUNKS.get(blueprint.key)
    if chunks is not None:
        return chunks

    from rerun.chunk import RrdReader  # heavy (rerun 0.49 s): imported only where it is used

    stream = _new_blueprint_stream(rr)
    stream.set_time("blueprint", sequence=0)
    blueprint.make().to_blueprint()._log_to_stream(stream)
    data = stream.memory_recording().storage.concat_as_bytes()  # (no disconnect: it would leave data behind)
    with tempfile.TemporaryDirectory(prefix="skyscout-blueprint-") as tmp:
        f = Path(tmp) / "blueprint.rbl"
        f.write_bytes(data)
        reader = RrdReader(f)
        (store,) = reader.blueprints()
        chunks = reader.stream(store=store).to_chunks()
    if len(_BLUEPRINT_CHUNKS) >= 16:  # campaign blueprints vary with their plots: keep a few
        _BLUEPRINT_CHUNKS.pop(next(iter(_BLUEPRINT_CHUNKS)))
    _BLUEPRINT_CHUNKS[blueprint.key] = chunks
    return chunks


def _free_dropped_streams(rr) -> None:
    """Release recording streams no longer referenced from Python (Rerun keeps every stream until
    it sweeps them, which only rr.init() does), keeping the caller's global recording if any."""
    try:
        from rerun_bindings import flush_and_cleanup_orphaned_recordings  # heavy (rerun 0.49 s): only here
    except ImportError:
        return
    current = rr.get_global_data_recording()
    flush_and_cleanup_orphaned_recordings()  # it also unsets the global recording
    if current is not None:
        rr.set_global_data_recording(current)


def _log_world(r: _Recording, world, margin_m: float, top_alt_m: float, ground_alt_m: float = 0.0,
               zone_names: list[str] | None = None) -> None:
    """Coordinates, map extent and the no-fly zones raw and inflated (static)."""
    rr = r.rr
    r.static("world", rr.ViewCoordinates.FRD)  # x north, y east, z down: read FRD as N-E-D
    r.static("world/map/extent", rr.LineStrips3D([ned_points(extent_ring_ne(world.extent_ne_m), ground_alt_m)],
                                                 colors=[_GROUND], radii=[0.5], labels=["map extent"]))
    if not world.zones:
        return
    names = list(zone_names or [])
    names += [f"zone {i}" for i in range(len(names), len(world.zones))]
    for entity, arch in _zone_archetypes(rr, "world/map/no_fly", world.zones, names, margin_m, ground_alt_m, top_alt_m):
        r.static(entity, arch)


def _zone_archetypes(rr, prefix: str, zones, names: list[str], margin_m: float, ground_alt_m: float,
                     top_alt_m: float) -> list[tuple[str, object]]:
    """(entity, LineStrips3D) for zones raw (prefix) and inflated (prefix + "_inflated") as prisms."""
    out = []
    for entity, margin, color, suffix in ((prefix, 0.0, _ZONE, ""),
                                          (prefix + "_inflated", margin_m, _ZONE_INFLATED, f" +{margin_m:g} m")):
        strips, labels = [], []
        for name, zone in zip(names, zones):
            strips += _prism_strips(zone_ring_ne(zone, margin), ground_alt_m, top_alt_m)
            labels += ["", name + suffix]
        out.append((entity, rr.LineStrips3D(strips, colors=[color] * len(strips), radii=[0.6] * len(strips),
                                            labels=labels, show_labels=False)))
    return out


def _log_plan(r: _Recording, prefix: str, result, alt_m: float, color, t_s: float | None = None,
              search_tree: bool = False, name: str = "plan") -> None:
    """A planner.path.PlanResult under prefix: sampled path, waypoints, turn centres, unflyable corners.

    Static when t_s is None, else logged at sim_time t_s [s] (when it became the active plan):
    then every part is logged, empty where the plan has none, so it replaces the previous plan
    whole. A timed plan without a path is not drawn (the aircraft keeps flying the old one)."""
    rr = r.rr
    timed = t_s is not None
    result = _as_plan(result)
    if timed and result.status != "ok":
        return
    parts: list[tuple[str, object]] = []
    pts = plan_polyline_ne(result.segments)
    label = f"{name}: {result.planner} A* {result.status}" + (f", {result.length_m:.0f} m" if len(pts) else "")
    if len(pts) or timed:
        parts.append(("path", rr.LineStrips3D([ned_points(pts, alt_m)] if len(pts) else [], colors=[color],
                                              radii=[1.0], labels=[label])))
    wps = tuple(result.waypoints)
    if wps or timed:
        wp_ne = np.array([w.pos_ne_m for w in wps], dtype=float).reshape(-1, 2)
        wp_labels = [f"wp{i} roll {math.degrees(w.roll_rad):+.0f} deg" for i, w in enumerate(wps)]
        parts.append(("waypoints", rr.Points3D(ned_points(wp_ne, alt_m), colors=[color], radii=[2.5],
                                               labels=wp_labels, show_labels=False)))
    centres = np.array([s.center_ne_m for s in result.segments if s.kind == "arc"], dtype=float).reshape(-1, 2)
    if len(centres) or timed:
        parts.append(("turn_centres", rr.Points3D(ned_points(centres, alt_m), colors=[color], radii=[1.5])))
    corners, reasons = _unflyable_ne(result)
    if len(corners) or timed:
        parts.append(("unflyable", rr.Points3D(ned_points(corners, alt_m), colors=[_FAIL], radii=[4.0],
                                               labels=reasons, show_labels=False)))
    tree = np.zeros((0, 2)) if result.expanded_ne_m is None else np.asarray(result.expanded_ne_m, dtype=float)
    if search_tree and len(tree):
        order = np.linspace(0.0, 1.0, len(tree))  # early expansions dark, late ones bright
        colors = np.column_stack([60 + 195 * order, 60 + 120 * order, 255 - 155 * order,
                                  np.full(len(tree), 200)]).astype(np.uint8)
        parts.append(("search_tree", rr.Points3D(ned_points(tree, alt_m), colors=colors, radii=[0.8])))
    if timed:
        r.rec.set_time(TIMELINE, duration=float(t_s))
    for part, arch in parts:
        r.rec.log(f"{prefix}/{part}", arch, static=not timed)
    if timed:
        r.rec.reset_time()


@dataclass(frozen=True)
class _SegmentsPlan:
    """A bare segment sequence (e.g. a ThreatMonitor timeline entry) seen as a PlanResult."""

    segments: tuple
    planner: str = "replan"
    status: str = "ok"
    waypoints: tuple = ()
    unflyable: tuple = ()
    expanded_ne_m: np.ndarray | None = None

    @property
    def length_m(self) -> float:
        return float(sum(s.length_m for s in self.segments))


def _as_plan(plan):
    """A planner.path.PlanResult as is; a sequence of planner.path.Segment wrapped as a plan."""
    if isinstance(plan, (tuple, list)):
        return _SegmentsPlan(tuple(plan))
    return plan


def _unflyable_ne(result) -> tuple[np.ndarray, list[str]]:
    """Positions (K,2) [m] and reasons of the corners R_min cannot fly (result.unflyable holds
    (waypoint index, pos_ne_m, reason) per corner)."""
    items = tuple(result.unflyable)
    pts = np.array([np.asarray(u[1], dtype=float).reshape(2) for u in items]).reshape(-1, 2)
    return pts, [f"unflyable corner {u[0]}: {u[2]}" for u in items]


@dataclass(frozen=True)
class RecordingScene:
    """What a recording draws of a scenario, without the scenario's validation machinery (pydantic),
    so that the writer process (sim.viz.writer) need not import it.

    world: planner.map.NoFlyMap; start_ne_m / goal_ne_m: [north, east] [m] (goal None without
    one); start_alt_m, terrain_alt_m: [m] up; margin_m: the planner's zone inflation [m];
    origin_llh: the zero LLH of the local frame (None: no geographic entities)."""

    name: str
    world: object
    margin_m: float
    start_ne_m: tuple[float, float]
    start_alt_m: float
    goal_ne_m: tuple[float, float] | None
    terrain_alt_m: float
    zone_names: tuple[str, ...]
    origin_llh: tuple[float, float, float] | None = None  # zero LLH: lat [deg], lon [deg], alt [m MSL]

    @classmethod
    def of(cls, sc) -> "RecordingScene":
        """The scene of a sim.config.scenario.Scenario (a RecordingScene is returned as it is)."""
        if isinstance(sc, cls):
            return sc
        goal, o = sc.goal_ne_m(), sc.spec.origin
        return cls(name=sc.name, world=sc.world(), margin_m=float(sc.spec.planner.margin_m),
                   start_ne_m=tuple(float(v) for v in sc.spec.start.pos_ne_m), start_alt_m=float(sc.spec.start.alt_m),
                   goal_ne_m=None if goal is None else tuple(float(v) for v in np.asarray(goal).reshape(2)),
                   terrain_alt_m=float(sc.spec.map.terrain_alt_m),
                   zone_names=tuple(z.name or f"zone {i}" for i, z in enumerate(sc.spec.map.no_fly)),
                   origin_llh=(float(o.lat_deg), float(o.lon_deg), float(o.alt_m)))


def _log_start_goal(r: _Recording, scene: RecordingScene, alt_m: float) -> None:
    rr = r.rr
    pts = [ned_points(np.asarray(scene.start_ne_m, dtype=float), alt_m)[0]]
    labels = ["start"]
    goal = scene.goal_ne_m
    if goal is not None:
        pts.append(ned_points(goal, alt_m)[0])
        labels.append("goal")
    r.static("world/plan/start_goal", rr.Points3D(np.array(pts), colors=[_PLAN], radii=[5.0], labels=labels))


# --------------------------------------------------------------------------------------------
# Time series (thesis-figure panels) and blueprints
# --------------------------------------------------------------------------------------------
# (entity under "series/", factor to display units, lines as (name, trajectory column or
# function of the columns)). Degrees for display; the unit is in the entity name.
def _gamma_rad(c: dict) -> np.ndarray:
    vh = np.hypot(c["vel_n_mps"], c["vel_e_mps"])
    return np.arctan2(-c["vel_d_mps"], vh)


def _course_rad(c: dict) -> np.ndarray:
    return np.arctan2(c["vel_e_mps"], c["vel_n_mps"])


def _nav_error(key: str, truth: str):
    return lambda c: c[key] - c[truth]


_SERIES = (
    ("roll_deg", RAD_TO_DEG, (("roll_cmd", "roll_cmd_rad"), ("roll", "roll_rad"), ("nav_roll", "nav_roll_rad"))),
    ("pitch_deg", RAD_TO_DEG, (("pitch_cmd", "pitch_cmd_rad"), ("pitch", "pitch_rad"), ("nav_pitch", "nav_pitch_rad"),
                               ("gamma_cmd", "gamma_cmd_rad"), ("gamma", _gamma_rad))),
    ("alt_m", 1.0, (("alt_cmd", "alt_cmd_m"), ("alt", "alt_m"), ("nav_alt", "nav_alt_m"))),
    ("airspeed_mps", 1.0, (("airspeed_cmd", "airspeed_cmd_mps"), ("airspeed", "airspeed_mps"),
                           ("nav_airspeed", "nav_airspeed_mps"))),
    ("heading_deg", RAD_TO_DEG, (("heading", "heading_rad"), ("nav_heading", "nav_heading_rad"),
                                 ("course", _course_rad))),
    ("xte_m", 1.0, (("xte", "xte_m"),)),
    ("surfaces_deg", RAD_TO_DEG, (("aileron", "aileron_rad"), ("elevator", "elevator_rad"), ("rudder", "rudder_rad"))),
    ("throttle_norm", 1.0, (("throttle", "throttle_norm"),)),
    ("rates_degps", RAD_TO_DEG, (("p", "p_radps"), ("q", "q_radps"), ("r", "r_radps"),
                                 ("nav_p", "nav_p_radps"), ("nav_q", "nav_q_radps"), ("nav_r", "nav_r_radps"))),
    ("aero_deg", RAD_TO_DEG, (("alpha", "alpha_rad"), ("beta", "beta_rad"), ("nav_alpha", "nav_alpha_rad"),
                              ("nav_beta", "nav_beta_rad"))),
    ("nav_error_m", 1.0, (("north", _nav_error("nav_pos_n_m", "pos_n_m")),
                          ("east", _nav_error("nav_pos_e_m", "pos_e_m")), ("alt", _nav_error("nav_alt_m", "alt_m")))),
    ("wind_mps", 1.0, (("north", "wind_n_mps"), ("east", "wind_e_mps"), ("down", "wind_d_mps"))),
    ("guidance_state", 1.0, (("mission", "mission"), ("segment_index", "segment_index"), ("plan_id", "plan_id"))),
)


def series_values(columns: dict, scale: float, lines) -> tuple[np.ndarray, list[str]]:
    """One panel's values (N,K) in display units and the names of its lines (an entry of _SERIES).

    A line identical to an earlier one over the whole flight (a reading equal to the truth) is
    dropped and named with it, as merge_equal_columns does."""
    cols = [np.asarray(columns[src] if isinstance(src, str) else src(columns), dtype=float) for _, src in lines]
    kept, labels = _merge_equal(cols, [name for name, _ in lines])
    values = np.empty((len(cols[0]), len(kept)))
    for j, i in enumerate(kept):
        if scale == 1.0:
            values[:, j] = cols[i]
        else:
            np.multiply(cols[i], scale, out=values[:, j])
    return values, labels


SERIES_ENTITIES = tuple(f"series/{e}" for e, _, _ in _SERIES)
_TABS = (
    ("guidance & control", ("roll_deg", "pitch_deg", "alt_m", "airspeed_mps", "xte_m", "heading_deg")),
    ("actuators & rates", ("surfaces_deg", "throttle_norm", "rates_degps", "aero_deg")),
    ("sensors & wind", ("nav_error_m", "wind_mps", "guidance_state")),
)


def flight_blueprint():
    """3D view (with the map view and the event log under it) beside tabs of time-series panels."""
    import rerun.blueprint as rrb  # heavy (rerun 0.49 s): imported only where it is used

    tabs = [rrb.Grid(*[rrb.TimeSeriesView(origin=f"series/{e}", name=e) for e in ents], name=title)
            for title, ents in _TABS]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(rrb.Spatial3DView(origin="world", name="world (N-E-D)"),
                         rrb.Horizontal(rrb.MapView(origin="geo", name="map (lat/lon)"),
                                        rrb.Tabs(rrb.TextLogView(origin="events", name="events"),
                                                 rrb.TextDocumentView(origin="summary", name="metrics"))),
                         row_shares=[3, 2]),
            rrb.Tabs(*tabs),
            column_shares=[1, 1],
        ),
        rrb.TimePanel(timeline=TIMELINE),
        collapse_panels=False,
    )


def _plan_blueprint():
    """The 3D plan beside its summary text."""
    import rerun.blueprint as rrb  # heavy (rerun 0.49 s): imported only where it is used

    return rrb.Blueprint(rrb.Horizontal(rrb.Spatial3DView(origin="world", name="plan (N-E-D)"),
                                        rrb.TextDocumentView(origin="summary", name="summary"), column_shares=[3, 1]))


# --------------------------------------------------------------------------------------------
# Public API
# --------------------------------------------------------------------------------------------
def log_plan_recording(path, sc, result, search_tree: bool = False, standard=None) -> Path:
    """Write a recording of a plan alone (static): map, zones raw and inflated, the plan, the standard
    A* path when given, and optionally the search tree (expanded nodes, thesis Fig. 3.10).

    path: .rrd file; sc: sim.config.scenario.Scenario or its RecordingScene; result/standard:
    planner.path.PlanResult."""
    scene = RecordingScene.of(sc)
    alt_m = scene.start_alt_m
    with _Recording(path, None, _Blueprint(("plan",), _plan_blueprint), f"{scene.name} plan") as r:
        rr = r.rr
        _log_world(r, scene.world, scene.margin_m, alt_m, zone_names=list(scene.zone_names))
        _log_start_goal(r, scene, alt_m)
        prefix = "world/standard" if result.planner == "standard" else "world/plan"
        _log_plan(r, prefix, result, alt_m, _PLAN if prefix == "world/plan" else _STANDARD, search_tree=search_tree,
                  name=result.planner)
        lines = [f"# {scene.name}", "", _plan_line(result)]
        if standard is not None:
            _log_plan(r, "world/standard", standard, alt_m, _STANDARD, name="standard")
            lines.append(_plan_line(standard))
        r.static("summary", rr.TextDocument("\n\n".join(lines), media_type=rr.MediaType.MARKDOWN))
        return r.close()


def warm_up() -> None:
    """Import Rerun and build the flight and plan blueprints, so that the first recording of a
    process costs what later ones do (the writer process of sim.viz.writer calls it at start-up)."""
    import rerun as rr  # heavy (rerun 0.49 s): imported only where it is used
    import rerun.blueprint  # noqa: F401 - imported by every blueprint

    _blueprint_chunks(rr, _Blueprint(("flight",), flight_blueprint))
    _blueprint_chunks(rr, _Blueprint(("plan",), _plan_blueprint))


def _plan_line(result) -> str:
    s = f"**{result.planner} A\\***: {result.status}"
    if result.status == "ok":
        s += f", length {result.length_m:.1f} m, cost {result.cost:.1f}, {len(result.segments)} segments"
    else:
        s += f" ({result.reason})"
    return s + f", {result.expansions} expansions, {result.plan_time_s * 1e3:.1f} ms"


_EVENT_LEVEL = {"mission": "INFO", "uplink": "DEBUG", "uplink_rejected": "WARN", "status": "WARN",
                "replan": "INFO", "threat": "WARN", "goal": "INFO"}


def log_flight_recording(path, sc, traj: Trajectory, plan=None, standard=None, metrics: dict | None = None,
                         recording_id: str | None = None, extra_plans: list = (), threats: list = ()) -> Path:
    """Write the recording of one flight and return its path.

    path: .rrd file (parent created); sc: Scenario (or its RecordingScene); traj: the flown Trajectory (50 Hz rows);
    plan/standard: PlanResult or None; metrics: metrics.json content shown as text;
    recording_id: unique id (a fresh UUID when None); extra_plans: (t_s [s], PlanResult or
    segments) replans, logged at the sim_time they became active (ThreatMonitor.timeline[1:]);
    threats: (t_s [s], name, zone) pop-up zones as they became known (ThreatMonitor.known),
    drawn raw and inflated from that time on. Time series are logged in whole columns."""
    scene = RecordingScene.of(sc)
    with _Recording(path, recording_id, _Blueprint(("flight",), flight_blueprint), f"{scene.name} flight") as r:
        rr = r.rr
        c = traj.columns
        n = len(traj)
        plan_alt_m = scene.start_alt_m
        world = scene.world
        _log_world(r, world, scene.margin_m, plan_alt_m, scene.terrain_alt_m, list(scene.zone_names))
        _log_start_goal(r, scene, plan_alt_m)
        t0_s = float(c["t_s"][0]) if n else 0.0
        if plan is not None:
            _log_plan(r, "world/plan", plan, plan_alt_m, _PLAN, t_s=t0_s, name="plan 0")
        for k, (t_s, p) in enumerate(extra_plans, start=1):
            _log_plan(r, "world/plan", p, plan_alt_m, _PLAN, t_s=float(t_s), name=f"plan {k}")
        if standard is not None:
            _log_plan(r, "world/standard", standard, plan_alt_m, _STANDARD, name="standard")
        _log_threats(r, threats, scene.margin_m, scene.terrain_alt_m, plan_alt_m)
        if n:
            _log_flight_columns(r, traj, _drawing_scale(world.extent_ne_m), scene.terrain_alt_m)
        if scene.origin_llh is not None:
            plans = ([(t0_s, plan)] if plan is not None else []) + list(extra_plans)
            _log_geo(r, scene, traj, plans, standard, threats)
        _log_events(r, traj.events)
        r.static("summary", rr.TextDocument(_metrics_markdown(scene.name, metrics, plan),
                                            media_type=rr.MediaType.MARKDOWN))
        return r.close()


def lat_lon_deg(ne_m, zero: ZeroLlh) -> np.ndarray:
    """(K,2) [north, east] [m] -> (K,2) [latitude, longitude] [deg] (EPSG:4326) about zero
    (gnc.frames.ned_to_llh, the conversion of trajectory.csv's lat_deg/lon_deg)."""
    ne = np.asarray(ne_m, dtype=float).reshape(-1, 2)
    lat, lon, _ = ned_to_llh(ne[:, 0], ne[:, 1], 0.0, zero)
    return np.column_stack([lat, lon])


def _log_geo(r: _Recording, scene: RecordingScene, traj: Trajectory, plans, standard, threats) -> None:
    """The flight on "geo" for the map view, as latitude/longitude: map extent, zones raw and
    inflated, pop-up zones from when known, start and goal, each plan from when it became active
    (plans: (t_s [s], PlanResult or segments)), the standard path, the track, the aircraft."""
    rr = r.rr
    zero = ZeroLlh(*scene.origin_llh)
    ui = rr.components.Radius.ui_points

    def strings(rings, color, width: float):
        return rr.GeoLineStrings(lat_lon=[lat_lon_deg(g, zero) for g in rings], colors=[color] * len(rings),
                                 radii=ui([width] * len(rings)))

    r.static("geo/map/extent", strings([extent_ring_ne(scene.world.extent_ne_m)], _GROUND, 1.0))
    zones = list(scene.world.zones)
    for entity, margin, color in (("geo/map/no_fly", 0.0, _ZONE), ("geo/map/no_fly_inflated", scene.margin_m,
                                                                    _ZONE_INFLATED)):
        if zones:
            r.static(entity, strings([zone_ring_ne(z, margin) for z in zones], color, 1.5))
    known = []
    for t_s, _name, zone in sorted(threats, key=lambda k: k[0]):
        known.append(zone)
        r.rec.set_time(TIMELINE, duration=float(t_s))
        r.rec.log("geo/map/threats", strings([zone_ring_ne(z) for z in known], _ZONE, 1.5))
        r.rec.log("geo/map/threats_inflated", strings([zone_ring_ne(z, scene.margin_m) for z in known],
                                                      _ZONE_INFLATED, 1.5))
    ends = [scene.start_ne_m] + ([scene.goal_ne_m] if scene.goal_ne_m is not None else [])
    r.static("geo/plan/start_goal", rr.GeoPoints(lat_lon=lat_lon_deg(ends, zero), colors=[_PLAN], radii=ui(5.0)))
    for t_s, p in plans:
        p = _as_plan(p)
        if p.status == "ok" and p.segments:
            r.rec.set_time(TIMELINE, duration=float(t_s))
            r.rec.log("geo/plan/path", strings([plan_polyline_ne(p.segments)], _PLAN, 2.0))
    r.rec.reset_time()
    if standard is not None and standard.status == "ok" and standard.segments:
        r.static("geo/standard/path", strings([plan_polyline_ne(standard.segments)], _STANDARD, 1.5))
    if len(traj):
        track = lat_lon_deg(traj.pos_ne_m(), zero)
        r.static("geo/trajectory", rr.GeoLineStrings(lat_lon=[track], colors=[_TRACK], radii=ui(2.0)))
        r.static("geo/aircraft", rr.GeoPoints.from_fields(colors=[_AIRCRAFT_ON_MAP], radii=ui(6.0)))
        r.columns("geo/aircraft", traj["t_s"], rr.GeoPoints.columns(positions=track))


def _log_threats(r: _Recording, threats, margin_m: float, ground_alt_m: float, top_alt_m: float) -> None:
    """Pop-up zones on world/map/threats(_inflated): at each t_s, every zone known by then."""
    known_names, known_zones = [], []
    for t_s, name, zone in sorted(threats, key=lambda k: k[0]):
        known_names.append(str(name))
        known_zones.append(zone)
        r.rec.set_time(TIMELINE, duration=float(t_s))
        for entity, arch in _zone_archetypes(r.rr, "world/map/threats", known_zones, known_names, margin_m,
                                             ground_alt_m, top_alt_m):
            r.rec.log(entity, arch)
    r.rec.reset_time()


def _log_flight_columns(r: _Recording, traj: Trajectory, body_scale: float, ground_alt_m: float,
                        wind_arrow_every: int = 5) -> None:
    """Track, pose, target point, wind arrows and the time series, each entity in one send.

    wind_arrow_every: draw the wind arrow on every n-th row (10 Hz at 50 Hz rows); the wind time
    series keeps every row."""
    rr = r.rr
    c = traj.columns
    t = c["t_s"]
    t_all = r.time_column(t)
    pos = np.column_stack([c["pos_n_m"], c["pos_e_m"], -c["alt_m"]])
    shadow = pos.copy()
    shadow[:, 2] = -ground_alt_m
    r.static("world/trajectory", rr.LineStrips3D([pos, shadow], colors=[_TRACK, _SHADOW], radii=[0.8, 0.4],
                                                 labels=["flown", "ground track"], show_labels=False))
    quat = quat_xyzw_ned_from_frd(c["roll_rad"], c["pitch_rad"], c["heading_rad"])
    r.columns("world/aircraft", t_all, rr.Transform3D.columns(translation=pos, quaternion=quat))
    outline = body_outline_frd(body_scale)
    r.static("world/aircraft/body",
             rr.LineStrips3D(outline, colors=[_AIRCRAFT] * len(outline), radii=[0.15 * body_scale],
                             labels=[f"aircraft (drawn {body_scale:g}x)"] + [""] * (len(outline) - 1),
                             show_labels=False))
    target = np.column_stack([c["target_n_m"], c["target_e_m"], -c["alt_m"]])
    r.static("world/guidance/target", rr.Points3D.from_fields(colors=[_TARGET], radii=[2.0], labels=["x target"]))
    # no target point (bank-hold mission): an empty row, so the last target does not linger
    has_target = np.isfinite(target).all(axis=1)
    target_cols = rr.Points3D.columns(positions=target[has_target])
    if not has_target.all():
        target_cols = target_cols.partition(has_target.astype(np.int64))
    r.columns("world/guidance/target", t_all, target_cols)
    # Wind drawn as the drift of 10 s: an arrow from the aircraft of length 10 s * |wind| [m].
    wind = np.column_stack([c["wind_n_mps"], c["wind_e_mps"], c["wind_d_mps"]]) * 10.0
    r.static("world/wind", rr.Arrows3D.from_fields(colors=[_WIND], radii=[0.4], labels=["wind x 10 s"]))
    k = slice(None, None, max(1, int(wind_arrow_every)))
    r.columns("world/wind", t[k], rr.Arrows3D.columns(vectors=wind[k], origins=pos[k]))
    for entity, scale, lines in _SERIES:
        values, names = series_values(c, scale, lines)
        keep = run_endpoints(values)
        e = f"series/{entity}"
        r.static(e, rr.SeriesLines(names=names))  # the viewer picks distinct colours
        if keep.all():
            r.columns(e, t_all, [_scalars_column(rr, values)])
        else:
            r.columns(e, t[keep], [_scalars_column(rr, values[keep])])


def _scalars_column(rr, values: np.ndarray):
    """Scalars column of values (M,K): row i is the K instances at the i-th time. Built from the
    array without copies (rr.Scalars.columns copies and converts every value)."""
    import pyarrow as pa  # heavy (pyarrow 0.14 s): imported only where it is used

    m, k = values.shape
    flat = pa.array(np.ascontiguousarray(values).reshape(-1))
    return rr.ComponentColumn(rr.Scalars.descriptor_scalars(), rr.components.ScalarBatch(flat),
                              offsets=np.arange(0, m * k + 1, k, dtype=np.int32))


def merge_equal_columns(values: np.ndarray, names) -> tuple[np.ndarray, list[str]]:
    """Drop columns of values (N,K) identical to an earlier one, naming the kept one for both
    ("roll = nav_roll"): with ideal sensors every reading equals the truth, and one line says so."""
    kept, labels = _merge_equal([values[:, j] for j in range(values.shape[1])], names)
    return (values if len(kept) == values.shape[1] else values[:, kept]), labels


def _merge_equal(cols: list[np.ndarray], names) -> tuple[list[int], list[str]]:
    """Indices of the columns (each (N,)) not identical to an earlier one, and their names with
    the names of their copies ("roll = nav_roll"). NaN equals NaN."""
    kept: list[int] = []
    labels: list[str] = []
    # first values as Python floats: most pairs differ there, so few need the whole-column compare
    head = [float(col[0]) if len(col) else 0.0 for col in cols]
    for j, col in enumerate(cols):
        for k, i in enumerate(kept):
            a, b = head[i], head[j]
            if (a == b or (a != a and b != b)) and _same_column(cols[i], col):
                labels[k] += f" = {names[j]}"
                break
        else:
            kept.append(j)
            labels.append(names[j])
    return kept, labels


def _same_column(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two columns are identical, NaN equal to NaN."""
    eq = a == b
    return bool(eq.all() or (eq | (np.isnan(a) & np.isnan(b))).all())


def run_endpoints(values: np.ndarray) -> np.ndarray:
    """Row mask (N,) keeping the first and last row of every run of identical rows of values (N,K).

    Lossless for a line plot: the dropped rows lie on the flat segment between the kept ones.
    Piecewise-constant series (mission, segment index, calm wind) shrink to their changes."""
    n = len(values)
    keep = np.ones(n, dtype=bool)
    if n <= 2:
        return keep
    same = np.ones(n - 1, dtype=bool)  # row i+1 equals row i (NaN never equal)
    for k in range(values.shape[1]):
        same &= values[1:, k] == values[:-1, k]
        if not same.any():  # a noisy column: no row repeats, nothing to drop
            return keep
    keep[1:-1] = ~(same[:-1] & same[1:])
    return keep


def _log_events(r: _Recording, events: tuple[Event, ...]) -> None:
    if not events:
        return
    rr = r.rr
    t = np.array([e.t_s for e in events], dtype=float)
    text = [f"[{e.kind}] {e.text}" for e in events]
    level = [_EVENT_LEVEL.get(e.kind, "INFO") for e in events]
    r.columns("events", t, rr.TextLog.columns(text=text, level=level))


def _metrics_markdown(title: str, metrics: dict | None, plan=None) -> str:
    lines = [f"# {title}", ""]
    if plan is not None:
        lines += [_plan_line(plan), ""]
    if metrics:
        lines += ["| metric | value |", "|---|---|"]
        for k, v in metrics.items():
            lines.append(f"| {k} | {v:.4g} |" if isinstance(v, float) else f"| {k} | {v} |")
    return "\n".join(lines)


@dataclass(frozen=True)
class CampaignRunView:
    """One campaign run as the summary recording draws it."""

    run_index: int
    seed: int
    passed: bool
    pos_ne_m: np.ndarray  # (N,2) [north, east] [m]
    alt_m: np.ndarray  # (N,) [m] up
    label: str  # e.g. "ok xte_max 7.3 m"
    worst_rank: int | None = None  # 1 = worst; None when not among the worst runs


def log_campaign_recording(path, world, margin_m: float, runs: list[CampaignRunView], title: str,
                           plots: tuple = ()) -> Path:
    """Write a campaign summary: the map and zones, every trajectory coloured pass (green) / fail
    (red) in one entity (world/runs), the worst runs highlighted and named (world/worst), and the
    campaign's PNG plots (histograms, ECDFs, ...) as images under plots/<name>.

    world: planner.map.NoFlyMap; margin_m: inflation [m]; runs: one CampaignRunView per run;
    plots: paths of PNG files to embed."""
    plots = [Path(p) for p in plots]
    with _Recording(path, None, _Blueprint(("campaign", tuple(p.stem for p in plots)), _campaign_blueprint),
                    title) as r:
        rr = r.rr
        alts = [float(np.median(v.alt_m)) for v in runs if len(v.alt_m)]
        top_alt_m = float(np.median(alts)) if alts else 100.0
        _log_world(r, world, margin_m, top_alt_m)
        drawn = [v for v in runs if len(v.pos_ne_m)]
        if drawn:
            # float32 as Rerun stores them (the same numbers): half the memory of 10,000 float64 strips, and
            # none of them kept once Rerun has its copy
            r.static("world/runs", rr.LineStrips3D(
                [ned_points(v.pos_ne_m, v.alt_m).astype(np.float32) for v in drawn],
                colors=[_PASS if v.passed else _FAIL for v in drawn], radii=[0.5] * len(drawn),
                labels=[f"run {v.run_index} seed {v.seed}: {v.label}" for v in drawn], show_labels=False))
            # where each run ended (a crash shows as a red dot on the zone or the ground)
            ends = np.array([ned_points(v.pos_ne_m[-1], v.alt_m[-1])[0] for v in drawn])
            r.static("world/run_ends", rr.Points3D(ends, colors=[_PASS if v.passed else _FAIL for v in drawn],
                                                   radii=[2.0], labels=[f"run {v.run_index}: {v.label}" for v in drawn],
                                                   show_labels=False))
        worst = sorted((v for v in drawn if v.worst_rank is not None), key=lambda v: v.worst_rank)
        if worst:
            r.static("world/worst", rr.LineStrips3D(
                [ned_points(v.pos_ne_m, v.alt_m) for v in worst], colors=[_WORST] * len(worst),
                radii=[1.2] * len(worst),
                labels=[f"#{v.worst_rank} run {v.run_index} seed {v.seed}: {v.label}" for v in worst],
                show_labels=True))
        n_pass = sum(v.passed for v in runs)
        lines = [f"# {title}", "", f"{n_pass} of {len(runs)} runs passed", ""]
        if worst:
            lines += ["| rank | run | seed | result |", "|---|---|---|---|"]
            lines += [f"| {v.worst_rank} | {v.run_index} | {v.seed} | {v.label} |" for v in worst]
        lines += ["", "Re-fly one run with its full recording: `skyscout replay DIR --run I --rrd FILE`."]
        r.static("summary", rr.TextDocument("\n".join(lines), media_type=rr.MediaType.MARKDOWN))
        for p in plots:
            r.static(f"plots/{p.stem}", rr.EncodedImage(path=p, media_type="image/png"))
        return r.close()


def _campaign_blueprint(plot_names: list[str]):
    """3D overlay and the summary beside tabs of the campaign's plots."""
    import rerun.blueprint as rrb  # heavy (rerun 0.49 s): imported only where it is used

    left = rrb.Vertical(
        rrb.Spatial3DView(origin="world", name="runs (N-E-D)"),
        rrb.TextDocumentView(origin="summary", name="summary"),
        row_shares=[3, 1],
    )
    if not plot_names:
        return rrb.Blueprint(left)
    tabs = rrb.Tabs(*[rrb.Spatial2DView(origin=f"plots/{n}", name=n) for n in plot_names])
    return rrb.Blueprint(rrb.Horizontal(left, tabs, column_shares=[1, 1]))
