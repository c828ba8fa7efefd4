"""`skyscout fly SCENARIO`: plan (mission 4), fly closed loop, write metrics.json, trajectory.csv,
plan.json and the recording asked for; exit 0 when the scenario's expectations held."""

from __future__ import annotations

import sys
from pathlib import Path

from skyscout.sim.cli.main import announce_compile, output_aliases
from skyscout.sim.config.scenario import Scenario, load_scenario
from skyscout.sim.config.yamlio import InputError
from skyscout.sim.core.plant import STATUS_OK
from skyscout.sim.core.resources import find_input
from skyscout.sim.flight.fly import FlightResult, default_output_folder, fly_scenario, summary, write_command_outputs
from skyscout.sim.plants.jsbsim.trim import TrimError
from skyscout.sim.viz.writer import report_failed_recording, writer_for

# where the JSBSim Skyscout trims in straight and level calm flight near sea level (measured:
# 9.0 m/s does not converge, below stall; 25 m/s needs more than full throttle)
TRIM_RANGE_MPS = (9.5, 24.0)


def fly_trimmed(sc: Scenario, **kw) -> FlightResult:
    """fly_scenario, with a start the aircraft cannot trim at reported as bad input
    (start.airspeed_mps, one line, exit 2) instead of a traceback."""
    try:
        return fly_scenario(sc, **kw)
    except TrimError as exc:
        v = sc.spec.start.airspeed_mps
        why = ("it needs more than full throttle" if "beyond their limits" in str(exc) else
               "the trim does not converge (too slow: near or below the stall)")
        lo, hi = TRIM_RANGE_MPS
        raise InputError([sc.problem(("start", "airspeed_mps"), f"the JSBSim aircraft cannot fly level at this "
                                     f"speed: {why}; it trims at about {lo:g}-{hi:g} m/s in calm air near sea level "
                                     "(it shifts with height and wind)", v, True)]) from None


def out_folder(args, default: Path) -> Path:
    """--out, or the default folder once checked (writable, no output aliasing it)."""
    if args.out:
        return args.out
    out = default_output_folder(default)
    problems = output_aliases(args, out_dir=out)
    if problems:
        raise InputError(problems)
    return out


def run(args) -> int:
    # the writer starts first: Rerun's import and the blueprint overlap the load, plan and flight
    with writer_for(args.rrd) as writer:
        sc = load_scenario(find_input(str(args.scenario), "scenario"))
        out = out_folder(args, Path("out") / sc.name)
        announce_compile()
        result = fly_trimmed(sc, plant=args.plant, seed=args.seed)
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
