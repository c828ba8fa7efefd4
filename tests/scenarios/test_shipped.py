"""Shipped scenarios beyond their own bands.

Every shipped scenario is itself a test item: pyproject's testpaths include scenarios/, and the
skyscout pytest plugin (sim/testing/pytest_plugin.py) flies each on its plant and fails it with
the expect: bands that did not hold (issue targets, e.g. mission 4: XTE RMS <= 2 m, max <= 5 m,
goal reached, no zone entered, altitude within 3 m). This file checks what the bands do not say.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from skyscout.sim.config.scenario import load_scenario
from skyscout.sim.flight.fly import fly_scenario

pytest.importorskip("jsbsim")


@pytest.mark.jsbsim
def test_plan_id_counts_the_in_flight_plan_switches():
    """trajectory.csv's plan_id is 0 on the take-off plan and steps by one at every replan that
    switched the plan (it was a constant 0 column before)."""
    sc = load_scenario(Path(__file__).resolve().parents[2] / "scenarios" / "map1-popup.yaml")
    result = fly_scenario(sc)
    plan_id = result.trajectory["plan_id"]
    assert plan_id[0] == 0
    steps = np.diff(plan_id)
    assert set(np.unique(steps)) <= {0.0, 1.0}
    assert plan_id[-1] == len(result.replans) >= 1
