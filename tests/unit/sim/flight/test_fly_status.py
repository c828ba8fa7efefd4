"""Flight statuses that say what happened (issue 18): a flight beyond the map extent by more than a
loiter radius ends left_extent, and a mission-4 flight whose aircraft never came near its goal does
not end ok with reached_goal false. Linear plant (the loop and statuses are the plant's same)."""

from __future__ import annotations

import numpy as np

from skyscout.sim.config.campaign_spec import FLIGHT_STATUSES
from skyscout.sim.config.scenario import flight_statuses, load_scenario
from skyscout.sim.core import resources
from skyscout.sim.core.plant import STATUS_GOAL_MISSED, STATUS_LEFT_EXTENT
from skyscout.sim.flight.fly import fly_scenario

DIVERT = {"uplink": [{"t_s": 5.0, "fields": {"mission": 3}}], "duration_s": 60.0}  # loiter about the origin


def _map1():
    return load_scenario(resources.scenario_dir() / "map1-heading0.yaml")


def test_a_mission4_flight_diverted_far_from_its_goal_ends_goal_missed():
    """GIVEN map1 on a wider map (the origin loiter stays within it) and an uplink at 5 s that
    switches to mission 3 (loiter about the origin, ~1.2 km from the goal) THEN the flight ends
    goal_missed, not ok, with reached_goal false; the status and goal expectations fail."""
    sc = _map1().with_overrides(dict(DIVERT, map={"extent_ne_m": [[-500, -500], [1000, 1000]]}))
    r = fly_scenario(sc, plant="linear")
    assert r.metrics["status"] == STATUS_GOAL_MISSED and r.metrics["reached_goal"] is False
    assert "expect.status: wanted 'ok' (got 'goal_missed')" in r.failures and not r.passed


def test_a_flight_that_leaves_the_map_ends_left_extent_where_it_left():
    """GIVEN the same diversion on map1's own extent [0, 1000] m, whose origin loiter (R 80 m) the
    aircraft overshoots beyond the south-west corner THEN the flight ends left_extent at the first row
    more than one loiter radius (80 m) outside the extent, and the end is an event."""
    r = fly_scenario(_map1().with_overrides(DIVERT), plant="linear")
    traj = r.trajectory
    n, e = traj["pos_n_m"], traj["pos_e_m"]
    beyond_m = np.maximum.reduce([-n, -e, n - 1000.0, e - 1000.0])  # outside the extent
    assert r.metrics["status"] == STATUS_LEFT_EXTENT
    assert beyond_m[-1] > 80.0 and beyond_m[:-1].max() <= 80.0
    assert traj.events[-1].kind == "status" and traj["t_s"][-1] < 60.0


def test_the_new_statuses_are_flight_statuses_expect_and_campaign_criteria_may_name():
    assert {STATUS_LEFT_EXTENT, STATUS_GOAL_MISSED} <= set(flight_statuses())
    assert FLIGHT_STATUSES == flight_statuses()

