"""Mission 1's steady 20 deg bank turn on both plants turns at g tan(phi) / V (issue 16, item 2):
the rudder's coordinated-turn terms (gnc.autopilot.sideslip_hold) against the thesis's beta loop
alone, which turns 15-16 % short at beta +2 to +3 deg."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("jsbsim")

from skyscout.sim.config.scenario import load_scenario  # noqa: E402
from skyscout.sim.flight.fly import fly_scenario  # noqa: E402

pytestmark = pytest.mark.jsbsim

SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "mission1-bank-hold.yaml"
THESIS_RUDDER = {"yaw_kp_s": 0.0, "rudder_ff_m": 0.0, "beta_ff_m": 0.0}


def turn_rate_ratio(plant: str, autopilot: dict | None = None) -> float:
    """Heading rate over the steady turn (t >= 15 s: 10 s after the roll-in's band) against
    g tan(phi) / V of the flown mean bank and airspeed."""
    sc = load_scenario(SCENARIO)
    if autopilot:
        sc = sc.with_overrides({"autopilot": autopilot})
    r = fly_scenario(sc, plant=plant)
    assert r.metrics["status"] == "ok"
    tr = r.trajectory
    m = tr["t_s"] >= 15.0
    rate = np.polyfit(tr["t_s"][m], np.unwrap(tr["heading_rad"][m]), 1)[0]
    return float(rate / (9.80665 * math.tan(np.mean(tr["roll_rad"][m])) / np.mean(tr["airspeed_mps"][m])))


@pytest.mark.parametrize("plant", ["jsbsim", "linear"])
def test_steady_bank_turns_at_the_coordinated_rate(plant):
    """GIVEN mission 1 (20 deg bank, 13 m/s, calm) WHEN flown with the default rudder law THEN
    the turn rate is within 3 % of g tan(phi) / V (JSBSim 98.8 %, surrogate 97.7 % when written);
    with the thesis's beta loop alone it is more than 10 % short (84.7 %, 84.0 %)."""
    assert abs(turn_rate_ratio(plant) - 1.0) <= 0.03
    assert turn_rate_ratio(plant, THESIS_RUDDER) < 0.90
