"""Closed-loop checks of issue 8 on JSBSim: a plan switch in flight has no bank-command transient,
and in an 8 m/s wind the wind-aware plan holds the bank limit where the wind-blind one saturates."""

from __future__ import annotations

import math

import numpy as np
import pytest

from skyscout.sim.config.scenario import SCENARIO_DIR, load_scenario
from skyscout.sim.flight.fly import fly_scenario

pytest.importorskip("jsbsim")


@pytest.mark.jsbsim
def test_the_popup_switch_leaves_the_bank_command_smooth():
    sc = load_scenario(SCENARIO_DIR / "map1-popup.yaml")
    r = fly_scenario(sc)
    assert r.metrics["status"] == "ok" and r.metrics["replan_switch_count"] >= 1
    t, roll = r.trajectory["t_s"], r.trajectory["roll_cmd_rad"]
    t_switch = r.replans[0][0]
    k = int(np.searchsorted(t, t_switch))
    jump = abs(roll[k] - roll[k - 1])
    # 0.2 deg per 20 ms step: a new path rooted elsewhere would step the L1 command by degrees
    assert jump < math.radians(0.2), math.degrees(jump)
    # and the seconds around it stay as smooth as steady flight (10 deg/s is the autopilot's pace)
    window = (t >= t_switch - 1.0) & (t <= t_switch + 1.0)
    assert np.max(np.abs(np.diff(roll[window]))) < math.radians(0.2)


def _on_plan_bank(r, sc):
    tr = r.trajectory
    on = tr["segment_index"] >= 0  # flying the plan (not the goal loiter)
    roll = np.abs(tr["roll_cmd_rad"][on])
    lim = sc.guidance_params().bank_limit_rad
    return float(np.mean(roll >= lim * (1 - 1e-6))), float(roll.max()), lim


@pytest.mark.jsbsim
def test_in_8_mps_wind_the_wind_aware_plan_holds_the_bank_limit_where_the_blind_one_saturates():
    base = load_scenario(SCENARIO_DIR / "map1-heading0.yaml")
    out = {}
    for mode in ("none", "radius"):
        sc = base.with_overrides({"wind": {"speed_mps": 8.0, "from_deg": 180.0}, "planner": {"wind_aware": mode},
                                  "duration_s": 200.0})
        r = fly_scenario(sc)
        assert r.metrics["status"] == "ok" and r.metrics["reached_goal"]
        out[mode] = _on_plan_bank(r, sc) + (r.metrics["xte_max_m"],)
    sat_blind, _, lim, xte_blind = out["none"]
    sat_aware, roll_aware, _, xte_aware = out["radius"]
    assert sat_blind > 0.01  # the 60 m downwind turns need 37 deg at 21 m/s over the ground
    assert sat_aware == 0.0 and roll_aware < lim - math.radians(5.0)  # 5 deg: room left by the 20 deg budget
    assert xte_aware < xte_blind
