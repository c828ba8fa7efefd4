"""`skyscout plan`: plan a scenario with the modified A* (or the standard baseline), report, draw."""

from __future__ import annotations

import sys

from skyscout.sim.core.files import write_json_atomic
from skyscout.sim.config.scenario import Scenario, load_scenario
from skyscout.sim.config.yamlio import InputError


def plan_scenario(sc: Scenario, algorithm: str | None = None, heuristic: str | None = None):
    """Plan sc's start -> goal. Returns a planner.path.PlanResult."""
    from skyscout.planner.standard import plan_standard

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


def run_plan_command(args) -> int:
    from skyscout.sim.viz.writer import RecordingError, report_failed_recording, writer_for

    # the recording writer starts first: Rerun's import overlaps the load and the plan
    with writer_for(args.rrd) as writer:
        sc = load_scenario(args.scenario)
        result = plan_scenario(sc, args.planner, args.heuristic)
        standard = None
        if args.png or args.rrd:
            standard = result if result.planner == "standard" else plan_scenario(sc, "standard", args.heuristic)
        if args.rrd:  # written while the document and the picture are
            from skyscout.sim.viz.recording import RecordingScene

            writer.submit("log_plan_recording", path=args.rrd, sc=RecordingScene.of(sc), result=result,
                          search_tree=args.search_tree, standard=standard)
        print(summary_line(sc.name, result))
        if getattr(result, "unflyable", ()):
            print(f"  {len(result.unflyable)} corner(s) of this path cannot be flown with R_min "
                  f"{sc.spec.planner.min_turn_radius_m:g} m")
        if args.json:
            write_json_atomic(args.json, result.to_document())
            print(f"  plan document: {args.json}")
        if args.png:
            from skyscout.sim.viz.plan_plot import draw_plan

            draw_plan(args.png, sc.world(), sc.planner_params(), result if result.planner == "modified" else None,
                      standard=standard, title=sc.name)
            print(f"  picture: {args.png}")
        if args.rrd:
            try:
                writer.wait()
            except RecordingError as exc:
                return report_failed_recording(args.rrd, exc)
            print(f"  recording: {args.rrd}")
    sys.stdout.flush()
    return 0 if result.status == "ok" else 3
