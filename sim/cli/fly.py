"""`skyscout fly SCENARIO`: plan (mission 4), fly closed loop, write metrics.json, trajectory.csv
and .parquet, plan.json and the recording and picture asked for; exit 0 when the scenario's
expectations held."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from skyscout.sim.cli.main import _OUTPUTS, FLIGHT_OUTPUT_FILES, announce_compile, bad_input, output_aliases
from skyscout.sim.config.scenario import Scenario, load_scenario
from skyscout.sim.config.yamlio import InputError
from skyscout.sim.core.files import InputFileError, read_input_bytes
from skyscout.sim.core.plant import STATUS_OK
from skyscout.sim.core.resources import find_input
from skyscout.sim.flight.fly import FlightResult, default_output_folder, fly_scenario, summary, write_command_outputs
from skyscout.sim.plants.jsbsim.trim import TrimError
from skyscout.sim.viz.writer import report_failed_recording, writer_for

# where the JSBSim Skyscout trims in straight and level calm flight near sea level (measured:
# 9.0 m/s does not converge, below stall; 25 m/s needs more than full throttle)
TRIM_RANGE_MPS = (9.5, 24.0)
METRICS_MAX_BYTES = 1 << 20  # a flight's metrics.json is ~1-3 kB; anything near this is not one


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


def out_folder(args, default: Path, scenario_name: str) -> Path:
    """--out, or the default folder once checked (writable, no output aliasing it), and in either
    case not a folder holding what a flight of scenario_name must not overwrite (unless --force)."""
    out = args.out
    if not out:
        out = default_output_folder(default)
        problems = output_aliases(args, out_dir=out)
        if problems:
            raise InputError(problems)
    reason = None if getattr(args, "force", False) else foreign_outputs(out, scenario_name, _own_files(args, out))
    if reason is not None:
        raise bad_input("--out", f"{reason}; give another --out, or --force to write over it" if args.out else
                        f"the default output folder {reason}; give --out, or --force to write over it", str(out))
    return out


def _own_files(args, out: Path) -> set[str]:
    """Names of the files this command's file outputs (--rrd, --png) write inside out."""
    def key(p) -> str:
        return os.path.normcase(os.path.realpath(p))
    return {Path(v).name for name, is_dir in _OUTPUTS.get(args.command, ()) if not is_dir
            and (v := getattr(args, name, None)) is not None and key(Path(v).parent) == key(out)}


def foreign_outputs(out: Path, scenario_name: str, own: set[str] = frozenset()) -> str | None:
    """Why a flight of scenario_name must not write into out, None when it may: out is new or
    empty, or its metrics.json names scenario_name (a re-run), or it holds only flight output
    files without a metrics.json (an interrupted run) and the files in own. A metrics.json that
    names no scenario (written before skyscout recorded it) counts as the folder's own name's."""
    if not out.is_dir():
        return None
    metrics = out / "metrics.json"
    if metrics.exists():
        try:
            doc = json.loads(read_input_bytes(metrics, METRICS_MAX_BYTES))
        except (InputFileError, ValueError):
            doc = None
        if not isinstance(doc, dict) or not {"status", "seed"} <= set(doc):
            return "holds a metrics.json that is not a skyscout flight's"
        if "scenario" not in doc:
            return None if out.resolve().name == scenario_name else (
                "holds a flight's outputs whose metrics.json names no scenario (an older skyscout's), in a folder "
                "not named after this one")
        if doc["scenario"] == scenario_name:
            return None
        return f"holds the outputs of another scenario, {doc['scenario']!r} (its metrics.json)"
    try:
        others = sorted(p.name for p in out.iterdir()
                        if p.name not in FLIGHT_OUTPUT_FILES and p.name not in own and not p.name.startswith("."))
    except OSError as exc:
        return f"cannot be listed ({exc.strerror or exc})"
    if not others:
        return None
    shown = ", ".join(repr(n) for n in others[:3]) + (f" and {len(others) - 3} more" if len(others) > 3 else "")
    return f"holds files that are not a flight's outputs ({shown})"


def run(args) -> int:
    # the writer starts first: Rerun's import and the blueprint overlap the load, plan and flight
    with writer_for(args.rrd) as writer:
        sc = load_scenario(find_input(str(args.scenario), "scenario"))
        out = out_folder(args, Path("out") / sc.name, sc.name)
        announce_compile()
        result = fly_trimmed(sc, plant=args.plant, seed=args.seed)
        recording_error = write_command_outputs(result, out, args.rrd, writer, png=args.png)
    print(summary(result))
    for line in result.failures:
        print(f"  FAILED {line}")
    print(f"  outputs: {out}/metrics.json, trajectory.csv, trajectory.parquet"
          + (", plan.json" if result.plan is not None else "")
          + (f"; picture: {args.png}" if args.png else "")
          + (f"; recording: {args.rrd}" if args.rrd and recording_error is None else ""))
    sys.stdout.flush()
    if recording_error is not None:
        return report_failed_recording(args.rrd, recording_error)
    return 0 if result.passed and result.metrics["status"] == STATUS_OK else 1
