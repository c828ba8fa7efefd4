"""Every shipped scenario, flown closed loop on JSBSim, holds the bands its `expect:` names.

The bands are the scenario's own (issue targets, e.g. mission 4: XTE RMS <= 2 m, max <= 5 m,
goal reached, no zone entered, altitude within 3 m); this test only flies and reports them.
"""

from __future__ import annotations

import pytest

from sim.fly import fly_scenario
from sim.scenario import load_scenario, shipped_scenarios

pytest.importorskip("jsbsim")


@pytest.mark.jsbsim
@pytest.mark.parametrize("path", shipped_scenarios(), ids=lambda p: p.stem)
def test_scenario_holds_its_bands(path):
    sc = load_scenario(path)
    result = fly_scenario(sc)
    assert sc.spec.expect, f"{path.name} has no expect: section: a scenario must say what it checks"
    assert result.metrics["status"] == "ok", result.metrics
    assert not result.failures, "\n".join(result.failures)
