"""Rerun recordings read back (rerun.chunk.RrdReader): entities, the sim_time timeline, values
equal to the trajectory, plan geometry on the plan, the campaign overlay, and `rerun rrd verify`."""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("rerun")
from rerun.chunk import RrdReader  # noqa: E402

from skyscout.gnc.frames import ned_from_frd  # noqa: E402
from skyscout.planner.kernels import distance_to_path  # noqa: E402
from skyscout.planner.map import CircleZone, NoFlyMap, PolygonZone  # noqa: E402
from skyscout.sim.config.scenario import SCENARIO_DIR, load_scenario  # noqa: E402
from skyscout.sim.core.trajectory import Event, Trajectory  # noqa: E402
from skyscout.sim.viz import recording as viz  # noqa: E402

NS = 1e-9  # sim_time is stored as a duration in nanoseconds
# Rerun stores positions as float32: 1000 m coordinates keep ~6e-5 m; 1 mm is a safe bound.
F32_POS_M = 1e-3


def _rgba_u32(c) -> int:
    r, g, b, a = c
    return (r << 24) | (g << 16) | (b << 8) | a


def _batches(path, entity: str, component: str):
    chunks = RrdReader(path).stream().filter(content=entity, components=component).to_chunks()
    return [c.to_record_batch() for c in chunks if not c.is_empty]


def _timed(path, entity: str, component: str) -> tuple[np.ndarray, list]:
    """(times [s], values) of a temporal component, rows in time order."""
    t, v = [], []
    for rb in _batches(path, entity, component):
        t.append(rb.column("sim_time").cast("int64").to_numpy() * NS)
        v += rb.column(component).to_pylist()
    t = np.concatenate(t) if t else np.zeros(0)
    order = np.argsort(t, kind="stable")
    return t[order], [v[i] for i in order]


def _static(path, entity: str, component: str) -> list:
    rbs = _batches(path, entity, component)
    assert rbs, f"{entity}:{component} not in the recording"
    return rbs[-1].column(component).to_pylist()[-1]


def _rerun_cli() -> list[str]:
    exe = shutil.which("rerun")
    return [exe] if exe else [sys.executable, "-m", "rerun"]


@pytest.fixture(scope="module")
def map1():
    return load_scenario(SCENARIO_DIR / "map1-heading0.yaml")


@pytest.fixture(scope="module")
def map1_plan(map1):
    from skyscout.planner.astar import plan

    res = plan(map1.world(), map1.start_pose(), map1.goal_ne_m(), map1.goal_heading_rad(), map1.planner_params())
    assert res.status == "ok"
    return res


@pytest.fixture(scope="module")
def flight(tmp_path_factory, map1, map1_plan):
    """20 s of map I flown closed loop on the linear plant with the thesis FCC's sensors (1001 rows
    at 50 Hz), recorded once,
    with an uplink and a replan event added, replans at 7.5 s (the standard A* plan) and 12 s (the
    first plan's bare segments), and pop-up zones known at 7.5 s and 15 s."""
    from skyscout.sim.flight.fly import fly_scenario

    result = fly_scenario(map1.with_overrides({"duration_s": 20.0, "sensors": {"profile": "fcc"}}), plant="linear")
    traj = result.trajectory
    events = traj.events + (Event(5.0, "uplink", "packet 3 accepted"), Event(7.5, "replan", "plan 1 active"),
                            Event(float(traj["t_s"][-1]), "status", result.metrics["status"]))
    traj = Trajectory(traj.columns, tuple(sorted(events, key=lambda e: e.t_s)))
    path = tmp_path_factory.mktemp("viz") / "sub" / "flight.rrd"
    out = viz.log_flight_recording(path, map1, traj, plan=result.plan, metrics=result.metrics,
                                   recording_id="flight-test-1",
                                   extra_plans=[(7.5, _standard(map1)), (12.0, tuple(map1_plan.segments))],
                                   threats=[(7.5, "popup", POPUP), (15.0, "popup-2", POPUP_2)])
    return out, traj


POPUP = CircleZone(np.array([600.0, 300.0]), 40.0)
POPUP_2 = PolygonZone(np.array([[800.0, 400.0], [800.0, 450.0], [850.0, 450.0]]))


def _standard(sc):
    from skyscout.sim.flight.planning import plan_scenario

    return plan_scenario(sc, "standard")


def test_flight_recording_has_entities_timeline_id_and_blueprint(flight):
    # GIVEN a flight recorded in bulk WHEN read back THEN the promised entity tree is there
    path, traj = flight
    assert path.exists() and not list(path.parent.glob("*.tmp"))
    reader = RrdReader(path)
    (rec,) = reader.recordings()
    assert rec.recording_id == "flight-test-1" and rec.application_id == "skyscout"
    assert len(reader.blueprints()) == 1
    summary = reader.store().summary()
    for entity in ("/world ", "/world/map/extent", "/world/map/no_fly ", "/world/map/no_fly_inflated",
                   "/world/plan/path", "/world/plan/waypoints", "/world/plan/turn_centres", "/world/plan/start_goal",
                   "/world/trajectory ", "/world/aircraft ", "/world/aircraft/body", "/world/guidance/target",
                   "/world/wind", "/events", "/summary", *(f"/{e} " for e in viz.SERIES_ENTITIES)):
        assert entity in summary + " ", entity
    # no wall clock: sim_time is the only timeline
    schema = str(reader.store().schema())
    assert "Index(timeline:sim_time)" in schema and "log_time" not in schema


def test_default_blueprint_has_the_3d_view_beside_every_series_panel(flight):
    reader = RrdReader(flight[0])
    (bp,) = reader.blueprints()
    views = {}
    for chunk in reader.stream(store=bp).to_chunks():
        rb = chunk.to_record_batch()
        if "ViewBlueprint:space_origin" in rb.schema.names:
            kind = rb.column("ViewBlueprint:class_identifier").to_pylist()[0][0]
            views.setdefault(kind, set()).add(rb.column("ViewBlueprint:space_origin").to_pylist()[0][0])
    assert views["3D"] == {"world"}
    assert views["TimeSeries"] == {e for e in viz.SERIES_ENTITIES}
    assert views["TextLog"] == {"events"} and views["TextDocument"] == {"summary"}


def test_world_is_frd_read_as_ned(flight):
    assert _static(flight[0], "/world", "ViewCoordinates:xyz") == [[5, 3, 2]]  # Forward, Right, Down


def test_timeline_spans_trajectory_and_values_equal_columns(flight):
    # GIVEN the recorded series WHEN read back THEN times are t_s and values are the columns
    path, traj = flight
    t, roll = _timed(path, "/series/roll_deg", "Scalars:scalars")
    np.testing.assert_allclose(t, traj["t_s"], atol=1e-9)  # 1 ns: duration storage resolution
    roll = np.array(roll)
    np.testing.assert_allclose(roll[:, 0], np.degrees(traj["roll_cmd_rad"]), rtol=1e-12)
    np.testing.assert_allclose(roll[:, 1], np.degrees(traj["roll_rad"]), rtol=1e-12)
    np.testing.assert_allclose(roll[:, 2], np.degrees(traj["nav_roll_rad"]), rtol=1e-12)
    _, alt = _timed(path, "/series/alt_m", "Scalars:scalars")
    np.testing.assert_allclose(np.array(alt)[:, 1], traj["alt_m"], rtol=1e-12)
    _, xte = _timed(path, "/series/xte_m", "Scalars:scalars")
    np.testing.assert_allclose(np.array(xte)[:, 0], traj["xte_m"], atol=1e-12)
    names = _static(path, "/series/roll_deg", "SeriesLines:names")
    assert names == ["roll_cmd", "roll", "nav_roll"]  # noisy sensors: the reading is its own line


def _expected_series(c: dict) -> dict[str, dict[str, np.ndarray]]:
    """Every panel's lines in display units, written out here independently of sim.viz.recording."""
    deg = np.degrees
    return {
        "roll_deg": {"roll_cmd": deg(c["roll_cmd_rad"]), "roll": deg(c["roll_rad"]),
                     "nav_roll": deg(c["nav_roll_rad"])},
        "pitch_deg": {"pitch_cmd": deg(c["pitch_cmd_rad"]), "pitch": deg(c["pitch_rad"]),
                      "nav_pitch": deg(c["nav_pitch_rad"]), "gamma_cmd": deg(c["gamma_cmd_rad"]),
                      "gamma": deg(np.arctan2(-c["vel_d_mps"], np.hypot(c["vel_n_mps"], c["vel_e_mps"])))},
        "alt_m": {"alt_cmd": c["alt_cmd_m"], "alt": c["alt_m"], "nav_alt": c["nav_alt_m"]},
        "airspeed_mps": {"airspeed_cmd": c["airspeed_cmd_mps"], "airspeed": c["airspeed_mps"],
                         "nav_airspeed": c["nav_airspeed_mps"]},
        "heading_deg": {"heading": deg(c["heading_rad"]), "nav_heading": deg(c["nav_heading_rad"]),
                        "course": deg(np.arctan2(c["vel_e_mps"], c["vel_n_mps"]))},
        "xte_m": {"xte": c["xte_m"]},
        "surfaces_deg": {"aileron": deg(c["aileron_rad"]), "elevator": deg(c["elevator_rad"]),
                         "rudder": deg(c["rudder_rad"])},
        "throttle_norm": {"throttle": c["throttle_norm"]},
        "rates_degps": {k: deg(c[f"{k}_radps"]) for k in ("p", "q", "r", "nav_p", "nav_q", "nav_r")},
        "aero_deg": {k: deg(c[f"{k}_rad"]) for k in ("alpha", "beta", "nav_alpha", "nav_beta")},
        "nav_error_m": {"north": c["nav_pos_n_m"] - c["pos_n_m"], "east": c["nav_pos_e_m"] - c["pos_e_m"],
                        "alt": c["nav_alt_m"] - c["alt_m"]},
        "wind_mps": {"north": c["wind_n_mps"], "east": c["wind_e_mps"], "down": c["wind_d_mps"]},
        "guidance_state": {"mission": c["mission"], "segment_index": c["segment_index"], "plan_id": c["plan_id"]},
    }


def test_every_series_line_reads_back_as_its_trajectory_columns(flight):
    # GIVEN the fcc-sensor flight in calm air WHEN each panel is read back THEN its lines carry
    # every expected name in order, and every name's column is its line at every row (a line
    # named "a = b" stands for identical columns; constant runs rebuilt from their logged ends)
    path, traj = flight
    expected = _expected_series(traj.columns)
    assert set(expected) == {e.removeprefix("series/") for e in viz.SERIES_ENTITIES}
    rows_all = np.arange(len(traj))
    merged = 0
    for entity, lines in expected.items():
        labels = _static(path, f"/series/{entity}", "SeriesLines:names")
        assert [n for label in labels for n in label.split(" = ")] == list(lines), entity
        t, values = _timed(path, f"/series/{entity}", "Scalars:scalars")
        values = np.array(values, dtype=float)
        rows = np.searchsorted(traj["t_s"], t - 1e-7)  # logged times back to row numbers (1 ns storage)
        np.testing.assert_allclose(traj["t_s"][rows], t, atol=1e-8)
        assert values.shape == (len(t), len(labels)), entity
        for k, label in enumerate(labels):
            got = np.interp(rows_all, rows, values[:, k]) if len(t) < len(traj) else values[:, k]
            for name in label.split(" = "):
                np.testing.assert_allclose(got, lines[name], rtol=1e-12, atol=1e-12, err_msg=f"{entity}:{name}")
            merged += label.count(" = ")
    assert merged <= 2  # calm air: only the wind components are equal (all zero)


def test_ideal_sensor_readings_share_the_truth_line(tmp_path, map1):
    # GIVEN ideal sensors (readings equal truth) WHEN recorded THEN one line carries both names
    from skyscout.sim.flight.fly import fly_scenario

    result = fly_scenario(map1.with_overrides({"duration_s": 4.0, "sensors": {"profile": "ideal"}}), plant="linear")
    traj = result.trajectory
    np.testing.assert_array_equal(traj["nav_roll_rad"], traj["roll_rad"])
    path = viz.log_flight_recording(tmp_path / "ideal.rrd", map1, traj, plan=result.plan)
    assert _static(path, "/series/roll_deg", "SeriesLines:names") == ["roll_cmd", "roll = nav_roll"]
    _, roll = _timed(path, "/series/roll_deg", "Scalars:scalars")
    np.testing.assert_allclose(np.array(roll)[:, 1], np.degrees(traj["roll_rad"]), rtol=1e-12)
    values, names = viz.merge_equal_columns(np.array([[1.0, 1.0, np.nan, 2.0], [3.0, 3.0, np.nan, np.nan]]),
                                            ["a", "b", "c", "d"])
    assert names == ["a = b", "c", "d"] and values.shape == (2, 3)


def test_piecewise_constant_series_keep_their_steps(flight):
    # GIVEN mission / segment index / plan id, constant between changes WHEN only run endpoints
    # are logged THEN a line through the logged points reproduces every row exactly
    path, traj = flight
    t, state = _timed(path, "/series/guidance_state", "Scalars:scalars")
    state = np.array(state)
    assert len(t) < len(traj) / 10  # a 20 s flight has a handful of segment changes, not 1001 rows
    want = np.column_stack([traj["mission"], traj["segment_index"], traj["plan_id"]])
    rows = np.searchsorted(traj["t_s"], t - 1e-7)  # logged times back to row numbers (1 ns storage)
    np.testing.assert_allclose(traj["t_s"][rows], t, atol=1e-8)
    for k in range(3):
        np.testing.assert_array_equal(np.interp(np.arange(len(traj)), rows, state[:, k]), want[:, k])


def test_run_endpoints_on_seeded_random_step_signals():
    rng = np.random.default_rng(11)
    for _ in range(50):
        n = int(rng.integers(0, 300))
        steps = np.cumsum(rng.random((n, 2)) < 0.05, axis=0).astype(float)  # sparse changes
        steps[rng.random(n) < 0.02, 1] = np.nan  # NaN rows must survive
        keep = viz.run_endpoints(steps)
        if n:
            assert keep[0] and keep[-1]
        assert np.array_equal(np.isnan(steps).any(axis=1) & ~keep, np.zeros(n, dtype=bool))
        idx = np.flatnonzero(keep)
        finite = ~np.isnan(steps).any(axis=1)
        for k in range(2):
            rebuilt = np.interp(np.arange(n), idx, steps[idx, k]) if n else np.zeros(0)
            np.testing.assert_array_equal(rebuilt[finite], steps[finite, k])


def test_aircraft_pose_is_truth_position_and_attitude(flight):
    path, traj = flight
    t, trans = _timed(path, "/world/aircraft", "Transform3D:translation")
    assert len(t) == len(traj)
    trans = np.array(trans).reshape(-1, 3)
    np.testing.assert_allclose(trans[:, 0], traj["pos_n_m"], atol=F32_POS_M)
    np.testing.assert_allclose(trans[:, 1], traj["pos_e_m"], atol=F32_POS_M)
    np.testing.assert_allclose(trans[:, 2], -traj["alt_m"], atol=F32_POS_M)  # z is down
    _, quat = _timed(path, "/world/aircraft", "Transform3D:quaternion")
    q = np.array(quat).reshape(-1, 4)
    np.testing.assert_allclose(q, viz.quat_xyzw_ned_from_frd(traj["roll_rad"], traj["pitch_rad"], traj["heading_rad"]),
                               atol=1e-6)  # float32 storage of unit quaternions
    _, target = _timed(path, "/world/guidance/target", "Points3D:positions")
    target = np.array(target).reshape(-1, 3)
    np.testing.assert_allclose(target[:, :2], np.column_stack([traj["target_n_m"], traj["target_e_m"]]), atol=F32_POS_M)


def test_target_point_is_cleared_where_guidance_has_none(tmp_path, map1, flight):
    # GIVEN a flight whose guidance target disappears at 10 s (e.g. an uplink switching to the
    # bank-hold mission, which has none) THEN those rows log no point instead of a stale one
    _, traj = flight
    cols = dict(traj.columns)
    gone = traj["t_s"] >= 10.0
    for k in ("target_n_m", "target_e_m"):
        cols[k] = np.where(gone, np.nan, traj[k])
    path = viz.log_flight_recording(tmp_path / "t.rrd", map1, Trajectory(cols, traj.events))
    t, pts = _timed(path, "/world/guidance/target", "Points3D:positions")
    assert len(t) == len(traj)
    assert all(p == [] for p, g in zip(pts, gone) if g)
    kept = np.array([p[0] for p, g in zip(pts, gone) if not g])
    np.testing.assert_allclose(kept[:, 0], traj["target_n_m"][~gone], atol=F32_POS_M)


def _quat_to_matrix(q):
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def test_quaternion_is_the_ned_from_frd_rotation_on_random_attitudes():
    # GIVEN seeded random attitudes THEN the logged quaternion rotates FRD into NED like gnc.frames
    rng = np.random.default_rng(7)
    roll = rng.uniform(-math.pi, math.pi, 200)
    pitch = rng.uniform(-1.5, 1.5, 200)
    yaw = rng.uniform(-math.pi, math.pi, 200)
    q = viz.quat_xyzw_ned_from_frd(roll, pitch, yaw)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
    for i in range(len(q)):
        np.testing.assert_allclose(_quat_to_matrix(q[i]), ned_from_frd(roll[i], pitch[i], yaw[i]), atol=1e-12)
    # heading east, level: the nose (FRD +x) points east in NED
    q_east = viz.quat_xyzw_ned_from_frd(np.zeros(1), np.zeros(1), np.full(1, math.pi / 2))[0]
    np.testing.assert_allclose(_quat_to_matrix(q_east) @ [1, 0, 0], [0, 1, 0], atol=1e-12)


def test_plan_path_lies_on_plan_from_start_to_goal(flight, map1, map1_plan):
    path, _ = flight
    t, strips = _timed(path, "/world/plan/path", "LineStrips3D:strips")
    # the first plan at the first row, each replan when it became active
    np.testing.assert_allclose(t, [0.0, 7.5, 12.0], atol=1e-9)
    pts = np.array(strips[0][0])
    assert len(pts) > len(map1_plan.segments) * 3  # arcs are sampled, not drawn as chords
    assert distance_to_path(map1_plan.segments, pts[:, :2]).max() < F32_POS_M
    np.testing.assert_allclose(pts[0, :2], map1.spec.start.pos_ne_m, atol=F32_POS_M)
    np.testing.assert_allclose(pts[-1, :2], map1.spec.goal.pos_ne_m, atol=F32_POS_M)
    np.testing.assert_allclose(pts[:, 2], -map1.spec.start.alt_m, atol=F32_POS_M)
    replan = _standard(map1)
    assert distance_to_path(replan.segments, np.array(strips[1][0])[:, :2]).max() < F32_POS_M
    t, centres = _timed(path, "/world/plan/turn_centres", "Points3D:positions")
    want = [s.center_ne_m for s in map1_plan.segments if s.kind == "arc"]
    np.testing.assert_allclose(np.array(centres[0])[:, :2], want, atol=F32_POS_M)
    # the standard replan has no arcs: its (empty) centres replace the old ones at 7.5 s; the
    # third plan (bare segments, as the threat monitor keeps them) brings them back at 12 s
    np.testing.assert_allclose(t, [0.0, 7.5, 12.0], atol=1e-9)
    assert centres[1] == []
    np.testing.assert_allclose(np.array(centres[2])[:, :2], want, atol=F32_POS_M)
    assert distance_to_path(map1_plan.segments, np.array(strips[2][0])[:, :2]).max() < F32_POS_M


def test_popup_zones_appear_when_known_raw_and_inflated(flight, map1):
    path, _ = flight
    margin = map1.spec.planner.margin_m
    for entity, want_m in (("/world/map/threats", 0.0), ("/world/map/threats_inflated", margin)):
        t, strips = _timed(path, entity, "LineStrips3D:strips")
        np.testing.assert_allclose(t, [7.5, 15.0], atol=1e-9)
        assert [len(s) for s in strips] == [2, 4]  # two strips (ground, top) per known zone
        for k, zone in enumerate((POPUP, POPUP_2)):
            ring = np.array(strips[1][2 * k])[:, :2]  # the ground ring at 15 s
            world = NoFlyMap(map1.world().extent_ne_m, (zone,))
            np.testing.assert_allclose(world.clearance_m(ring), want_m, atol=F32_POS_M)


def test_events_are_a_text_log_at_their_times(flight):
    path, traj = flight
    t, text = _timed(path, "/events", "TextLog:text")
    np.testing.assert_allclose(t, [e.t_s for e in traj.events], atol=1e-9)
    assert [x[0] for x in text] == [f"[{e.kind}] {e.text}" for e in traj.events]
    _, level = _timed(path, "/events", "TextLog:level")
    assert [x[0] for x in level] == ["INFO", "DEBUG", "INFO", "WARN"]


def test_zone_outlines_raw_and_inflated_lie_at_their_distance(map1):
    # GIVEN map I WHEN zones are drawn THEN raw outlines are on the zones and the inflated ones at
    # exactly margin_m from them (the planner blocks clearance <= margin_m)
    world, margin = map1.world(), map1.spec.planner.margin_m
    raw = np.vstack(viz.zone_rings_ne(world))
    np.testing.assert_allclose(world.clearance_m(raw), 0.0, atol=1e-9)
    grown = np.vstack(viz.zone_rings_ne(world, margin))
    np.testing.assert_allclose(world.clearance_m(grown), margin, atol=1e-9)


def test_inflated_non_convex_polygon_outline_keeps_the_margin_at_reflex_corners():
    # an L-shaped zone (one reflex corner) given clockwise; both orientations must grow outward
    ell = np.array([[0, 0], [0, 300], [100, 300], [100, 100], [300, 100], [300, 0]], dtype=float)
    world = NoFlyMap(np.array([[-500.0, -500.0], [800.0, 800.0]]), (PolygonZone(ell),))
    for verts in (ell, ell[::-1]):
        ring = viz.inflated_polygon_ring_ne(verts, 25.0)
        np.testing.assert_allclose(world.clearance_m(ring), 25.0, atol=1e-9)
        # the offset edges meet at (125, 125), not at a rounded corner
        assert np.linalg.norm(ring - [125.0, 125.0], axis=1).min() < 1e-9
        assert world.inside_extent(ring).all() and (ring.min(axis=0) >= -25.0 - 1e-9).all()


def test_plan_recording_draws_search_tree_only_on_request(tmp_path, map1, map1_plan):
    with_tree = viz.log_plan_recording(tmp_path / "tree.rrd", map1, map1_plan, search_tree=True)
    without = viz.log_plan_recording(tmp_path / "plain.rrd", map1, map1_plan)
    tree = np.array(_static(with_tree, "/world/plan/search_tree", "Points3D:positions"))
    np.testing.assert_allclose(tree[:, :2], map1_plan.expanded_ne_m, atol=F32_POS_M)
    assert "search_tree" not in RrdReader(without).store().summary()
    pts = np.array(_static(without, "/world/plan/path", "LineStrips3D:strips")[0])
    assert distance_to_path(map1_plan.segments, pts[:, :2]).max() < F32_POS_M
    assert RrdReader(with_tree).recordings()[0].recording_id != RrdReader(without).recordings()[0].recording_id


def _runs(n: int) -> list[viz.CampaignRunView]:
    """n loiter tracks of 200 points around (400, 500) m, every third one failed."""
    rng = np.random.default_rng(3)
    out = []
    for i in range(n):
        a = np.linspace(0.0, 2.0 * math.pi, 200)
        radius_m = 80.0 + 10 * i
        pos = np.column_stack([400.0 + rng.normal(0, 5) + radius_m * np.sin(a), 500.0 - radius_m * np.cos(a)])
        passed = i % 3 != 0
        out.append(viz.CampaignRunView(run_index=i, seed=1000 + i, passed=passed, pos_ne_m=pos,
                                       alt_m=np.full(200, 100.0 + i),
                                       label=("ok" if passed else "crash_obstacle") + f" xte {i:.1f} m",
                                       worst_rank=(i // 3 + 1) if not passed else None))
    return out


def test_campaign_overlay_has_one_strip_per_run_coloured_pass_fail(tmp_path, map1):
    runs = _runs(7)
    path = viz.log_campaign_recording(tmp_path / "campaign.rrd", map1.world(), 15.0, runs, "test campaign")
    strips = _static(path, "/world/runs", "LineStrips3D:strips")
    assert len(strips) == len(runs)
    for s, v in zip(strips, runs):
        s = np.array(s)
        np.testing.assert_allclose(s[:, :2], v.pos_ne_m, atol=F32_POS_M)
        np.testing.assert_allclose(s[:, 2], -v.alt_m, atol=F32_POS_M)
    colors = _static(path, "/world/runs", "LineStrips3D:colors")
    assert colors == [_rgba_u32(viz._PASS if v.passed else viz._FAIL) for v in runs]
    ends = np.array(_static(path, "/world/run_ends", "Points3D:positions"))
    np.testing.assert_allclose(ends[:, :2], [v.pos_ne_m[-1] for v in runs], atol=F32_POS_M)
    assert _static(path, "/world/run_ends", "Points3D:colors") == colors
    worst = _static(path, "/world/worst", "LineStrips3D:labels")
    assert worst == ["#1 run 0 seed 1000: crash_obstacle xte 0.0 m", "#2 run 3 seed 1003: crash_obstacle xte 3.0 m",
                     "#3 run 6 seed 1006: crash_obstacle xte 6.0 m"]
    assert "4 of 7 runs passed" in _static(path, "/summary", "TextDocument:text")[0]


def test_campaign_recording_embeds_its_plots(tmp_path, map1):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(2, 2))
    ax.hist([1.0, 2.0, 2.5])
    png = tmp_path / "xte_max_m.png"
    fig.savefig(png)
    plt.close(fig)
    path = viz.log_campaign_recording(tmp_path / "c.rrd", map1.world(), 15.0, _runs(2), "c", plots=[png])
    blob = _static(path, "/plots/xte_max_m", "EncodedImage:blob")
    assert bytes(blob[0]) == png.read_bytes()
    proc = subprocess.run(_rerun_cli() + ["rrd", "verify", str(path)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_plan_recording_draws_standard_path_and_its_unflyable_corners(tmp_path, map1, map1_plan):
    from skyscout.sim.flight.planning import plan_scenario

    std = plan_scenario(map1, "standard")
    assert std.unflyable  # map I's 8-connected path has corners R_min cannot fly
    path = viz.log_plan_recording(tmp_path / "std.rrd", map1, map1_plan, standard=std)
    pts = np.array(_static(path, "/world/standard/path", "LineStrips3D:strips")[0])
    assert distance_to_path(std.segments, pts[:, :2]).max() < F32_POS_M
    corners = np.array(_static(path, "/world/standard/unflyable", "Points3D:positions"))
    np.testing.assert_allclose(corners[:, :2], [u[1] for u in std.unflyable], atol=F32_POS_M)
    text = _static(path, "/summary", "TextDocument:text")[0]
    assert "modified A" in text and "standard A" in text


def test_no_path_flight_writes_a_valid_recording_with_the_reason(tmp_path, map1):
    # GIVEN a plan that ran out of time and a flight of zero rows (what `fly` makes of no_path)
    from skyscout.planner.astar import plan

    failed = plan(map1.world(), map1.start_pose(), map1.goal_ne_m(), map1.goal_heading_rad(),
                  map1.planner_params(time_limit_s=1e-6))
    assert failed.status == "no_path"
    path = viz.log_flight_recording(tmp_path / "empty.rrd", map1, Trajectory.from_rows([]), plan=failed,
                                    metrics={"status": "no_path", "xte_rms_m": None})
    summary = RrdReader(path).store().summary() + " "
    assert "/world/map/no_fly " in summary and "/world/plan/path" not in summary and "/series/" not in summary
    assert "no_path (time limit" in _static(path, "/summary", "TextDocument:text")[0]
    plan_only = viz.log_plan_recording(tmp_path / "failed_plan.rrd", map1, failed, search_tree=True)
    assert "no_path (time limit" in _static(plan_only, "/summary", "TextDocument:text")[0]
    assert "/world/plan/start_goal" in RrdReader(plan_only).store().summary()


@pytest.mark.skipif(not os.path.isdir("/proc/self/task"), reason="counts threads through /proc (Linux)")
def test_recordings_release_their_streams_and_keep_the_global_recording(tmp_path, map1, flight):
    """Regression: every recording left its stream and its blueprint's stream alive (Rerun 0.41
    keeps streams until rr.init() sweeps them, and never frees a blueprint's stream): 4 threads
    and ~5 MB per flight, without bound in a long process (tests, notebooks, benchmark loops)."""
    import rerun as rr

    _, traj = flight
    user = rr.RecordingStream("someone_else", recording_id="user")
    previous = rr.get_global_data_recording()
    rr.set_global_data_recording(user)
    try:
        viz.log_flight_recording(tmp_path / "warm.rrd", map1, traj)  # Rerun starts its shared threads
        threads = len(os.listdir("/proc/self/task"))
        for i in range(5):
            viz.log_flight_recording(tmp_path / f"f{i}.rrd", map1, traj)
        assert len(os.listdir("/proc/self/task")) - threads <= 1  # was +20
        assert rr.get_global_data_recording().get_recording_id() == "user"  # the sweep unsets it
    finally:
        rr.set_global_data_recording(previous)
    assert len(RrdReader(tmp_path / "f4.rrd").blueprints()) == 1


def test_a_failed_recording_leaves_no_file(tmp_path, map1, flight):
    # GIVEN a trajectory without its guidance columns (an old CSV, say) WHEN recording fails
    # THEN neither the recording nor its temporary file is left behind
    _, traj = flight
    cols = {k: v for k, v in traj.columns.items() if k not in ("target_n_m", "target_e_m")}
    with pytest.raises(KeyError):
        viz.log_flight_recording(tmp_path / "bad.rrd", map1, Trajectory(cols, ()))
    assert list(tmp_path.iterdir()) == []


def test_rerun_rrd_verify_accepts_every_recording(tmp_path, flight, map1, map1_plan):
    files = [flight[0], viz.log_plan_recording(tmp_path / "p.rrd", map1, map1_plan, search_tree=True),
             viz.log_campaign_recording(tmp_path / "c.rrd", map1.world(), 15.0, _runs(3), "c")]
    proc = subprocess.run(_rerun_cli() + ["rrd", "verify", *map(str, files)], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def _ne_of(lat_lon, zero) -> np.ndarray:
    """[lat, lon] [deg] points back to [north, east] [m] (gnc.frames.llh_to_ned)."""
    from skyscout.gnc.frames import llh_to_ned

    return np.array([llh_to_ned(la, lo, zero.alt_m, zero)[:2] for la, lo in lat_lon])


def test_the_map_view_has_the_track_map_and_plans_in_latitude_longitude(flight, map1, map1_plan):
    # GIVEN the flight recorded WHEN its geo entities are read back
    from skyscout.gnc.frames import ned_to_llh

    path, traj = flight
    zero = map1.zero_llh()
    # THEN the track is every truth position, as trajectory.csv's lat_deg/lon_deg (float64, exact)
    (track,) = _static(path, "/geo/trajectory", "GeoLineStrings:line_strings")
    lat, lon, _ = ned_to_llh(traj["pos_n_m"], traj["pos_e_m"], 0.0, zero)
    np.testing.assert_array_equal(np.array(track), np.column_stack([lat, lon]))
    np.testing.assert_allclose(_ne_of(track[::50], zero), traj.pos_ne_m()[::50], atol=1e-6)
    # AND the aircraft is a point per row at its sim_time
    t, pts = _timed(path, "/geo/aircraft", "GeoPoints:positions")
    np.testing.assert_allclose(t, traj["t_s"], atol=1e-9)
    np.testing.assert_array_equal(np.array([p[0] for p in pts]), np.column_stack([lat, lon]))
    # AND the zones (raw and inflated) and the extent lie where the 3D ones do
    margin = map1.spec.planner.margin_m
    for entity, want_m in (("/geo/map/no_fly", 0.0), ("/geo/map/no_fly_inflated", margin)):
        rings = _static(path, entity, "GeoLineStrings:line_strings")
        assert len(rings) == len(map1.world().zones)
        for ring, zone in zip(rings, map1.world().zones):
            one = NoFlyMap(map1.world().extent_ne_m, (zone,))
            np.testing.assert_allclose(one.clearance_m(_ne_of(ring, zero)), want_m, atol=1e-5)
    (extent,) = _static(path, "/geo/map/extent", "GeoLineStrings:line_strings")
    np.testing.assert_allclose(_ne_of(extent, zero), viz.extent_ring_ne(map1.world().extent_ne_m), atol=1e-6)
    start_goal = _static(path, "/geo/plan/start_goal", "GeoPoints:positions")
    np.testing.assert_allclose(_ne_of(start_goal, zero), [map1.spec.start.pos_ne_m, map1.spec.goal.pos_ne_m],
                               atol=1e-6)
    # AND each plan from the time it became active (the take-off plan, then the two replans)
    t, paths = _timed(path, "/geo/plan/path", "GeoLineStrings:line_strings")
    np.testing.assert_allclose(t, [0.0, 7.5, 12.0], atol=1e-9)
    d = distance_to_path(map1_plan.segments, _ne_of(paths[0][0], zero))
    assert d.max() < 1e-5
    # AND pop-up zones from when they became known
    t, known = _timed(path, "/geo/map/threats", "GeoLineStrings:line_strings")
    np.testing.assert_allclose(t, [7.5, 15.0], atol=1e-9)
    assert [len(k) for k in known] == [1, 2]


def test_the_default_blueprint_has_a_map_view_of_geo(flight):
    reader = RrdReader(flight[0])
    (bp,) = reader.blueprints()
    views = {}
    for chunk in reader.stream(store=bp).to_chunks():
        rb = chunk.to_record_batch()
        if "ViewBlueprint:space_origin" in rb.schema.names:
            kind = rb.column("ViewBlueprint:class_identifier").to_pylist()[0][0]
            views.setdefault(kind, set()).add(rb.column("ViewBlueprint:space_origin").to_pylist()[0][0])
    assert views["Map"] == {"geo"} and views["3D"] == {"world"}
