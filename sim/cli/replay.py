"""`skyscout replay DIR --run I`: re-fly run I of a campaign bit-identically, outputs as `fly`."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from skyscout.sim.campaign.runner import (
    TIMING_METRICS,
    flight_status,
    judge_run,
    manifest_spec,
    replay_task,
    run_scenario,
)
from skyscout.sim.campaign.runs import read_checked_run, read_manifest
from skyscout.sim.cli.fly import fly_trimmed, out_folder
from skyscout.sim.cli.main import announce_compile
from skyscout.sim.core.files import _jsonable
from skyscout.sim.flight.fly import summary, write_command_outputs
from skyscout.sim.viz.writer import report_failed_recording, writer_for


def run(args) -> int:
    """`skyscout replay DIR --run I [--rrd FILE] [--out DIR]`: outputs as `fly`; the run is judged
    by the campaign's run criteria (criteria.run, as the campaign judged it), not by the base
    scenario's expect bands: exit 0 when it passes them, 1 otherwise."""
    with writer_for(args.rrd) as writer:  # warms up while the run is flown
        task = replay_task(Path(args.dir), args.run)
        manifest = read_manifest(Path(args.dir))
        spec = manifest_spec(Path(args.dir), manifest)
        sc = run_scenario(task)
        out = Path(out_folder(args, Path(args.dir) / "replay" / f"run_{task.index:05d}", sc.name))
        announce_compile()
        result = fly_trimmed(sc, seed=task.seed)
        recording_error = write_command_outputs(result, out, args.rrd, writer)
    print(f"run {task.index} seed {task.seed}: " + summary(result))
    recorded, _ = read_checked_run(Path(args.dir), task.index, task.seed, manifest.get("runs_hash"))
    if recorded is not None and recorded["metrics"]:  # a foreign or corrupt run file is no record
        differ = [k for k, v in _jsonable(result.metrics).items()
                  if k not in TIMING_METRICS and not _same(recorded["metrics"].get(k), v)]
        print("  metrics match the campaign's record" if not differ else
              f"  metrics DIFFER from the campaign's record: {', '.join(differ)} (code or dependencies changed "
              f"since the campaign? compare manifest.json's git revision and versions)")
    status, _ = flight_status(_jsonable(result.metrics))
    failed = judge_run(spec, status, _jsonable(result.metrics))
    print("  campaign run criteria: " + ("pass" if not failed else "FAILED"))
    for line in failed:
        print(f"  FAILED {line}")
    if not spec.criteria.run.expectations_held:
        for line in result.failures:  # the base scenario's own bands: not what the campaign judged
            print(f"  note: the scenario's expectation {line} (not one of the campaign's run criteria)")
    print(f"  outputs: {out}" + (f"; recording: {args.rrd}" if args.rrd and recording_error is None else ""))
    if recording_error is not None:
        return report_failed_recording(args.rrd, recording_error)
    return 0 if not failed else 1


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    return a == b
