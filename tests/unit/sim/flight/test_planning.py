"""The take-off plan of a scenario: budgeted in search expansions so that a flight's plan and its
replay's do not depend on the machine's load, with planner.time_limit_s a hard wall-clock cap over
the whole planning (issue 18)."""

from __future__ import annotations

import pytest

from skyscout.sim.config.scenario import load_scenario
from skyscout.sim.core import resources
from skyscout.sim.flight import planning
from skyscout.sim.flight.planning import plan_scenario


def _doc_but_time(res) -> dict:
    d = res.to_document()
    d.pop("plan_time_s")
    d["budget"].pop("time_limit_s")
    return d


@pytest.mark.parametrize("name", ["map1-heading0", "wind-map1-from270-light"])
def test_the_take_off_plan_is_the_same_under_any_wall_limit_or_the_cap_status(name, monkeypatch):
    """Regression (issue 18: at a tight wall limit one of six plans of map1 was 1167.6 m, the others
    1164.3 m). GIVEN a budget that binds (100 expansions, less than the plan takes unlimited) WHEN
    the scenario is planned under wall limits from 1e-9 s to 120 s THEN every plan is the generous
    one exactly, or no_path by the wall-clock cap, which 1e-9 s always is; the plan document says
    which limit bound it."""
    sc = load_scenario(resources.scenario_dir() / f"{name}.yaml")
    monkeypatch.setattr(planning, "BUDGET_EXPANSIONS", 100)
    ref = plan_scenario(sc.with_overrides({"planner": {"time_limit_s": 120.0}}))
    assert ref.status == "ok" and ref.to_document()["budget"] == {"expansions": 100, "time_limit_s": 120.0,
                                                                  "bound_by": "expansions"}
    for limit in (1e-9, 1e-3, 0.01, 0.1, 1.0, 120.0, 120.0):
        res = plan_scenario(sc.with_overrides({"planner": {"time_limit_s": limit}}))
        if res.status == "ok":
            assert _doc_but_time(res) == _doc_but_time(ref)
        else:
            assert res.reason.startswith(f"time limit {limit:g} s") and res.bound_by == "time"
    tiny = plan_scenario(sc.with_overrides({"planner": {"time_limit_s": 1e-9}}))
    assert tiny.status == "no_path" and tiny.to_document()["budget"]["bound_by"] == "time"


def test_a_shipped_plan_runs_its_course_within_the_default_budget():
    """The shipped plans need ~250 expansions: the budget does not bind, and the document says so."""
    res = plan_scenario(load_scenario(resources.scenario_dir() / "map1-heading0.yaml"))
    assert res.status == "ok" and res.expansions < planning.BUDGET_EXPANSIONS
    assert res.to_document()["budget"] == {"expansions": planning.BUDGET_EXPANSIONS, "time_limit_s": 1.0,
                                           "bound_by": None}
