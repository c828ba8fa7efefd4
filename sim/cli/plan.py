"""`skyscout plan SCENARIO`: plan start -> goal, print the result, write the plan document, picture
and recording asked for."""

from __future__ import annotations

import sys

from skyscout.sim.cli.main import announce_compile
from skyscout.sim.config.scenario import load_scenario
from skyscout.sim.core.files import write_json_atomic
from skyscout.sim.core.resources import find_input
from skyscout.sim.flight.mission_export import plan_document, write_qgc_plan, write_wpl
from skyscout.sim.flight.planning import plan_scenario, summary_line
from skyscout.sim.viz.plan_plot import draw_plan
from skyscout.sim.viz.recording import RecordingScene
from skyscout.sim.viz.writer import RecordingError, report_failed_recording, writer_for


def run(args) -> int:
    # the recording writer starts first: Rerun's import overlaps the load and the plan
    with writer_for(args.rrd) as writer:
        sc = load_scenario(find_input(str(args.scenario), "scenario"))
        announce_compile()
        result = plan_scenario(sc, args.planner, args.heuristic)
        standard = None
        if args.png or args.rrd:
            standard = result if result.planner == "standard" else plan_scenario(sc, "standard", args.heuristic)
        if args.rrd:  # written while the document and the picture are
            writer.submit("log_plan_recording", path=args.rrd, sc=RecordingScene.of(sc), result=result,
                          search_tree=args.search_tree, standard=standard)
        print(summary_line(sc.name, result))
        if getattr(result, "unflyable", ()):
            print(f"  {len(result.unflyable)} corner(s) of this path cannot be flown with R_min "
                  f"{sc.spec.planner.min_turn_radius_m:g} m")
        if args.json:
            write_json_atomic(args.json, plan_document(sc, result))
            print(f"  plan document: {args.json}")
        if result.status == "ok" and args.qgc:
            write_qgc_plan(args.qgc, sc, result)
            print(f"  QGroundControl plan: {args.qgc}")
        if result.status == "ok" and args.wpl:
            write_wpl(args.wpl, sc, result)
            print(f"  MAVLink waypoints (QGC WPL 110): {args.wpl}")
        if args.png:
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
