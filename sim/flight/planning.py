"""`skyscout plan`: plan a scenario with the modified A* (or the standard baseline), report, draw."""

from __future__ import annotations

from skyscout.planner.standard import plan_standard
from skyscout.sim.config.scenario import Scenario
from skyscout.sim.config.yamlio import InputError


def plan_scenario(sc: Scenario, algorithm: str | None = None, heuristic: str | None = None):
    """Plan sc's start -> goal. Returns a planner.path.PlanResult."""

    algorithm = algorithm or sc.spec.planner.algorithm
    override = {} if heuristic is None else {"heuristic": heuristic}
    params = sc.planner_params(**override)
    goal = sc.goal_ne_m()
    if goal is None:
        raise InputError([sc.problem(("goal",), "planning needs a goal section")])
    if algorithm == "standard":
        return plan_standard(sc.world(), sc.start_pose(), goal, params)
    return sc.planner_fn()(sc.world(), sc.start_pose(), goal, sc.goal_heading_rad(), params)


def summary_line(name: str, result) -> str:
    if result.status == "ok":
        return (f"{name}: {result.planner} A* ok: length {result.length_m:.1f} m, cost {result.cost:.1f}, "
                f"{len(result.segments)} segments, {result.expansions} expansions, "
                f"{result.plan_time_s * 1e3:.1f} ms")
    return (f"{name}: {result.planner} A* no path: {result.reason} ({result.expansions} expansions, "
            f"{result.plan_time_s * 1e3:.1f} ms)")
