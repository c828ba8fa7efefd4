"""Path data: segments, sampling, exact distance to a path, the plan document. Frame (n, e) [m]."""

import json
import math

import numpy as np
import pytest

from skyscout.planner.kernels import distance_to_path
from skyscout.planner.path import (
    PlannerParams,
    PlanResult,
    Pose2D,
    Waypoint,
    arc_segment,
    line_segment,
    path_cost,
    sample_path,
)

V = 13.0


def _quarter_right():
    # heading north at the origin, right turn of radius 100 about (0, 100) to (100, 100) heading east
    return arc_segment(np.zeros(2), 0.0, 100.0, math.pi / 2, V)


def test_arc_segment_hand_case():
    s = _quarter_right()
    np.testing.assert_allclose(s.center_ne_m, [0.0, 100.0], atol=1e-12)
    np.testing.assert_allclose(s.end_ne_m, [100.0, 100.0], atol=1e-9)
    assert s.end_heading_rad == pytest.approx(math.pi / 2)
    assert s.length_m == pytest.approx(50 * math.pi)
    assert s.roll_rad == pytest.approx(math.atan(V**2 / (9.80665 * 100.0)))
    p, h = s.point_at(25 * math.pi)  # halfway: 45 deg round the circle
    np.testing.assert_allclose(p, [100 * math.sin(math.pi / 4), 100 - 100 * math.cos(math.pi / 4)], atol=1e-9)
    assert h == pytest.approx(math.pi / 4)
    left = arc_segment(np.zeros(2), 0.0, -100.0, -math.pi / 2, V)
    np.testing.assert_allclose(left.end_ne_m, [100.0, -100.0], atol=1e-9)
    assert left.roll_rad < 0


def test_line_point_at_and_sampling_spacing():
    s = line_segment(np.array([10.0, 20.0]), math.pi / 2, 100.0)
    np.testing.assert_allclose(s.end_ne_m, [10.0, 120.0], atol=1e-12)
    np.testing.assert_allclose(s.point_at(40.0)[0], [10.0, 60.0], atol=1e-12)
    segs = [s, arc_segment(s.end_ne_m, s.end_heading_rad, 60.0, 2.0, V)]
    pts, hd = sample_path(segs, 0.5)
    step = np.hypot(*np.diff(pts, axis=0).T)
    assert step.max() <= 0.5 + 1e-9
    np.testing.assert_allclose(pts[0], s.start_ne_m)
    np.testing.assert_allclose(pts[-1], segs[-1].end_ne_m, atol=1e-9)
    assert np.all(hd >= -math.pi) and np.all(hd < math.pi)


def test_distance_to_path_hand_cases():
    segs = [line_segment(np.zeros(2), 0.0, 100.0)]
    d = distance_to_path(segs, np.array([[50.0, 10.0], [-10.0, 0.0], [100.0, -3.0]]))
    np.testing.assert_allclose(d, [10.0, 10.0, 3.0], atol=1e-12)
    arc = [_quarter_right()]
    d = distance_to_path(arc, np.array([[0.0, 100.0], [0.0, 200.0], [50.0, 100.0 - 100 * math.sqrt(0.75)]]))
    # centre: one radius; behind the arc's start: distance to its nearest end (100, 100)
    np.testing.assert_allclose(d[:2], [100.0, math.hypot(100.0, 100.0)], atol=1e-9)
    assert d[2] == pytest.approx(0.0, abs=1e-9)  # a point on the arc


def test_distance_to_path_matches_dense_sampling_on_many_points_and_segments():
    rng = np.random.default_rng(7)
    segs, p, h = [], np.zeros(2), 0.0
    for _ in range(100):
        turn = rng.choice([-1.0, 1.0])  # the sweep carries the radius's sign (+ right turn)
        s = (line_segment(p, h, rng.uniform(5, 50)) if rng.random() < 0.5
             else arc_segment(p, h, turn * rng.uniform(60, 200), turn * rng.uniform(0.1, 1.5), V))
        segs.append(s)
        p, h = s.end_ne_m, s.end_heading_rad
    pts = rng.uniform(-500, 500, (10_000, 2)) + p / 2
    d = distance_to_path(segs, pts)
    dense, _ = sample_path(segs, 0.05)
    ref = np.array([np.hypot(*(dense - q).T).min() for q in pts[:300]])
    assert np.all(d[:300] <= ref + 1e-9)
    assert np.all(d[:300] >= ref - 0.025 - 1e-9)  # 0.025 m: half the sampling step


def test_plan_document_keys_and_json():
    segs = (line_segment(np.zeros(2), 0.0, 10.0), arc_segment(np.array([10.0, 0.0]), 0.0, 60.0, 0.5, V))
    wps = (Waypoint(np.zeros(2), 0.0, 0.0, None, 0.0, 5.0),
           Waypoint(segs[1].end_ne_m, segs[1].end_heading_rad, segs[1].roll_rad, segs[1].center_ne_m, 40.0, 0.0))
    r = PlanResult("ok", None, "modified", 0.01, 3, 40.0, 50.0, segs, wps, None)
    doc = json.loads(json.dumps(r.to_document()))
    assert set(doc) == {"status", "reason", "planner", "plan_time_s", "expansions", "length_m", "cost", "segments",
                        "waypoints", "budget"}
    assert doc["budget"] == {"expansions": None, "time_limit_s": None, "bound_by": None}
    assert set(doc["segments"][0]) == {"kind", "start_ne_m", "end_ne_m", "start_heading_rad", "end_heading_rad",
                                       "center_ne_m", "radius_m", "length_m", "roll_rad"}
    assert doc["segments"][0]["center_ne_m"] is None and doc["segments"][0]["radius_m"] is None
    assert doc["segments"][1]["radius_m"] == pytest.approx(60.0)
    assert set(doc["waypoints"][0]) == {"pos_ne_m", "heading_rad", "roll_rad", "center_ne_m", "g", "h"}
    # and the values are the plan's own, in SI units (radians, metres): the document round-trips
    for d, sg in zip(doc["segments"], segs):
        assert d["kind"] == sg.kind and d["start_ne_m"] == list(sg.start_ne_m) and d["end_ne_m"] == list(sg.end_ne_m)
        assert (d["start_heading_rad"], d["end_heading_rad"]) == (sg.start_heading_rad, sg.end_heading_rad)
        assert d["length_m"] == sg.length_m and d["roll_rad"] == sg.roll_rad
    assert doc["segments"][1]["center_ne_m"] == list(segs[1].center_ne_m)
    assert doc["segments"][1]["end_heading_rad"] == pytest.approx(0.5, abs=1e-12)  # radians, not degrees
    assert doc["segments"][0]["end_ne_m"] == [10.0, 0.0] and doc["segments"][0]["length_m"] == 10.0
    assert sum(d["length_m"] for d in doc["segments"]) == pytest.approx(10.0 + 60.0 * 0.5, abs=1e-9)
    assert (doc["length_m"], doc["cost"], doc["expansions"], doc["status"]) == (40.0, 50.0, 3, "ok")
    for d, w in zip(doc["waypoints"], wps):
        assert d["pos_ne_m"] == list(w.pos_ne_m) and (d["heading_rad"], d["roll_rad"], d["g"], d["h"]) == (
            w.heading_rad, w.roll_rad, w.g, w.h)


def test_path_cost_counts_every_roll_change():
    segs = [arc_segment(np.zeros(2), 0.0, 60.0, 0.5, V)]
    segs.append(arc_segment(segs[0].end_ne_m, segs[0].end_heading_rad, -60.0, -0.5, V))
    phi = segs[0].roll_rad
    assert path_cost(segs, 0.0, 50.0) == pytest.approx(sum(s.length_m for s in segs) + 50.0 * (phi + 2 * phi))


@pytest.mark.parametrize("field, value", [("grid_m", 0.0), ("min_turn_radius_m", -1.0), ("grid_m", 60.0),
                                          ("heuristic", "astar"), ("heading_bins", 2), ("margin_m", math.nan),
                                          ("heuristic_weight", 0.5), ("batch", 0), ("polish_expansions", -1)])
def test_bad_params_are_listed(field, value):
    p = PlannerParams(**{field: value})
    # THEN the problem names the field at fault (grid_m 60 is too coarse for R_min 60 m)
    assert f"planner.{field}" in [k for k, _ in p.problems()], p.problems()


def test_default_params_are_fine():
    assert PlannerParams().problems() == []
    assert Pose2D(np.zeros(2), 0.0).roll_rad == 0.0
