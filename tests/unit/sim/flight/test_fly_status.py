"""Flight statuses that say what happened (issue 18): a flight beyond the map extent by more than a
loiter radius ends left_extent, and a mission-4 flight whose aircraft never came near its goal does
not end ok with reached_goal false. Linear plant (the loop and statuses are the plant's same)."""

from __future__ import annotations

import numpy as np
import pytest

from skyscout.sim.config.campaign_spec import FLIGHT_STATUSES
from skyscout.sim.config.scenario import flight_statuses, load_scenario
from skyscout.sim.core import resources
from skyscout.sim.core.plant import STATUS_ENVELOPE, STATUS_GOAL_MISSED, STATUS_LEFT_EXTENT, stall_speed_mps
from skyscout.sim.flight.fly import fly_scenario
from skyscout.sim.plants.linear.plant import LinearPlant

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


def _bank_hold(cruise_mps: float):
    return load_scenario(resources.scenario_dir() / "mission1-bank-hold.yaml").with_overrides(
        {"mission": {"cruise_airspeed_mps": cruise_mps}})


@pytest.mark.parametrize("plant", [pytest.param("jsbsim", marks=pytest.mark.jsbsim), "linear"])
def test_a_5_mps_cruise_command_stalls_both_plants_into_envelope(plant):
    """Regression (issue 18): the linear surrogate could not stall, and at a 5 m/s cruise command
    flew "ok" where JSBSim stalls (~8.5 m/s) and departs. GIVEN mission 1 (20 deg bank) commanded
    to 5 m/s THEN both plants end envelope, the surrogate when it slows through the stall speed of
    the aircraft it stands for."""
    if plant == "jsbsim":
        pytest.importorskip("jsbsim")
    r = fly_scenario(_bank_hold(5.0), plant=plant)
    assert r.metrics["status"] == STATUS_ENVELOPE and r.trajectory["t_s"][-1] < 15.0
    if plant == "linear":
        v, roll = r.trajectory["airspeed_mps"], r.trajectory["roll_rad"]
        stall = np.array([stall_speed_mps(LinearPlant().stall_airspeed_mps, x) for x in roll])
        # ended when it went below the stall speed in its bank (the 1 g one would be 0.3 m/s lower)
        assert (v >= stall).all() and v[-1] < stall[-1] + 0.05 and v[-1] > LinearPlant().stall_airspeed_mps + 0.2


@pytest.mark.parametrize("cruise_mps, status", [(7.8, STATUS_ENVELOPE), (9.0, "ok"), (13.0, "ok")])
def test_the_surrogate_stalls_where_jsbsim_does_on_mission_1(cruise_mps, status):
    """Measured with JSBSim on mission 1 (issue 14's propeller airframe, issue 16's coordinated
    turn): envelope at a cruise command of 7.8 and 8.0 m/s, ok at 8.5 and 9 m/s. Both plants end
    envelope below the same 1 g stall speed (identified.yaml jsbsim_trim.stall_airspeed_mps); 8.0
    m/s lies within the ~0.1 m/s by which the two plants' lowest airspeed entering the 20 deg bank
    differs (JSBSim 7.72, surrogate 7.81 m/s: the surrogate flies it ok), so there they may differ."""
    assert fly_scenario(_bank_hold(cruise_mps), plant="linear").metrics["status"] == status
