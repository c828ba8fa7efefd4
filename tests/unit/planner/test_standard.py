"""Standard 8-connected A* (thesis Fig. 3.3) and its report of corners R_min cannot fly.
Frame (north, east) [m], heading clockwise from north [rad]."""

import dataclasses
import math

import numpy as np
import pytest

from skyscout.planner.map import NoFlyMap, PolygonZone
from skyscout.planner.path import PlannerParams, Pose2D, sample_path
from skyscout.planner.standard import plan_standard, unflyable_corners

PARAMS = PlannerParams()
EXT = np.array([[0.0, 0.0], [1000.0, 1000.0]])
# an L-shaped corridor 30 m wide after the 15 m margin: east along the south edge, then north
CORRIDOR = NoFlyMap(EXT, (PolygonZone(np.array([[45.0, 0.0], [1000.0, 0.0], [1000.0, 955.0], [45.0, 955.0]])),))


def test_corridor_turn_is_found_and_its_corners_reported_unflyable():
    # GIVEN a corridor that forces a 90 deg turn WHEN planned on the 8-connected grid
    r = plan_standard(CORRIDOR, Pose2D(np.array([15.0, 15.0]), math.pi / 2), np.array([985.0, 985.0]), PARAMS)
    assert r.status == "ok" and r.planner == "standard"
    pts, _ = sample_path(r.segments, 0.5)
    assert CORRIDOR.clearance_m(pts).min() >= PARAMS.margin_m - 1e-6
    np.testing.assert_allclose(r.segments[-1].end_ne_m, [985.0, 985.0], atol=1e-9)
    # THEN the turn it takes at the corner is one an aircraft with R_min = 60 m cannot fly
    assert len(r.unflyable) >= 1
    for idx, pos, reason in r.unflyable:
        assert 0 < idx < len(r.segments)
        assert pos[1] > 900.0  # the corner of the L
        assert "R = 60 m" in reason
    # the legs are straight lines with heading jumps only where they meet
    assert all(s.kind == "line" for s in r.segments)
    assert r.cost == pytest.approx(r.length_m)


def test_long_legs_make_a_corner_flyable_short_ones_do_not():
    # 90 deg corner between 500 m legs: the 60 m fillet fits; between 40 m legs it does not
    long_l = np.array([[0.0, 0.0], [500.0, 0.0], [500.0, 500.0]])
    assert unflyable_corners(long_l, 0.0, 60.0) == ()
    short = np.array([[0.0, 0.0], [40.0, 0.0], [40.0, 40.0]])
    bad = unflyable_corners(short, 0.0, 60.0)
    assert [b[0] for b in bad] == [1] and "90 deg" in bad[0][2]
    # leaving the start in another direction than the start heading is a corner too
    assert unflyable_corners(long_l, math.pi / 2, 60.0)[0][0] == 0


def test_free_map_path_is_grid_optimal_octile_length():
    r = plan_standard(NoFlyMap(EXT, ()), Pose2D(np.array([100.0, 100.0]), 0.0), np.array([700.0, 300.0]), PARAMS)
    # 10 diagonal and 20 straight moves of the 20 m grid
    assert r.length_m == pytest.approx(10 * 20 * math.sqrt(2) + 20 * 20)


def test_no_path_through_a_closed_wall_and_bad_input():
    wall = NoFlyMap(EXT, (PolygonZone(np.array([[480.0, 0.0], [520.0, 0.0], [520.0, 1000.0], [480.0, 1000.0]])),))
    # searching out the whole grid takes a while on a loaded machine: a limit that never decides it
    slow = dataclasses.replace(PARAMS, time_limit_s=60.0)
    r = plan_standard(wall, Pose2D(np.array([100.0, 500.0]), 0.0), np.array([900.0, 500.0]), slow)
    assert r.status == "no_path" and "exhausted" in r.reason
    r = plan_standard(wall, Pose2D(np.array([500.0, 500.0]), 0.0), np.array([900.0, 500.0]), PARAMS)
    assert r.status == "no_path" and "start is inside a no-fly zone" in r.reason
