"""`skyscout plan`: plan a scenario with the modified A* (or the standard baseline), report, draw."""

from __future__ import annotations

import time

from skyscout.planner import kernels
from skyscout.planner.path import within_budget
from skyscout.planner.standard import plan_standard
from skyscout.sim.config.scenario import Scenario
from skyscout.sim.config.yamlio import InputError

# The take-off search is limited by work, so a flight's plan and its replay's are the same on a
# loaded machine. Long searches run ~20,000-25,000 expansions/s on this class of CPU (3 km maps,
# measured): 10,000 take about half the default 1 s planner.time_limit_s, so that cap is reached only
# on a machine about twice as slow or loaded. The shipped scenarios' plans need 217-266.
BUDGET_EXPANSIONS = 10_000


def plan_scenario(sc: Scenario, algorithm: str | None = None, heuristic: str | None = None):
    """Plan sc's start -> goal. Returns a planner.path.PlanResult.

    The search is budgeted in expansions (BUDGET_EXPANSIONS per planner call; a wind-aware plan
    makes up to four), so the plan of a flight and of its replay does not depend on the machine's
    load; planner.time_limit_s is a hard wall-clock cap over the whole planning, set-up included:
    past it the result is no_path ("time limit ..."), never a plan cut short by the clock. The plan
    document's budget says which limit bound it."""

    algorithm = algorithm or sc.spec.planner.algorithm
    override = {"max_expansions": BUDGET_EXPANSIONS} | ({} if heuristic is None else {"heuristic": heuristic})
    params = sc.planner_params(**override)
    goal = sc.goal_ne_m()
    if goal is None:
        raise InputError([sc.problem(("goal",), "planning needs a goal section")])
    kernels.warm_up()  # the compiled planner loads once per process, outside the cap
    t0 = time.perf_counter()
    if algorithm == "standard":
        res = plan_standard(sc.world(), sc.start_pose(), goal, params)
    else:
        res = sc.planner_fn()(sc.world(), sc.start_pose(), goal, sc.goal_heading_rad(), params)
    return within_budget(res, params, time.perf_counter() - t0)


def summary_line(name: str, result) -> str:
    if result.status == "ok":
        return (f"{name}: {result.planner} A* ok: length {result.length_m:.1f} m, cost {result.cost:.1f}, "
                f"{len(result.segments)} segments, {result.expansions} expansions, "
                f"{result.plan_time_s * 1e3:.1f} ms")
    return (f"{name}: {result.planner} A* no path: {result.reason} ({result.expansions} expansions, "
            f"{result.plan_time_s * 1e3:.1f} ms)")
