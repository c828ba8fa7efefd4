"""`skyscout fly SCENARIO`: plan (mission 4), fly closed loop, write metrics.json, trajectory.csv,
plan.json and the recording asked for; exit 0 when the scenario's expectations held."""

from __future__ import annotations

import sys
from pathlib import Path

from skyscout.sim.config.scenario import load_scenario
from skyscout.sim.core.plant import STATUS_OK
from skyscout.sim.core.resources import find_input
from skyscout.sim.flight.fly import default_output_folder, fly_scenario, summary, write_command_outputs
from skyscout.sim.viz.writer import report_failed_recording, writer_for


def run(args) -> int:
    # the writer starts first: Rerun's import and the blueprint overlap the load, plan and flight
    with writer_for(args.rrd) as writer:
        sc = load_scenario(find_input(str(args.scenario), "scenario"))
        result = fly_scenario(sc, plant=args.plant, seed=args.seed)
        out = args.out or default_output_folder(Path("out") / sc.name)
        recording_error = write_command_outputs(result, out, args.rrd, writer)
    print(summary(result))
    for line in result.failures:
        print(f"  FAILED {line}")
    print(f"  outputs: {out}/metrics.json, trajectory.csv" + (", plan.json" if result.plan is not None else "")
          + (f"; recording: {args.rrd}" if args.rrd and recording_error is None else ""))
    sys.stdout.flush()
    if recording_error is not None:
        return report_failed_recording(args.rrd, recording_error)
    return 0 if result.passed and result.metrics["status"] == STATUS_OK else 1
