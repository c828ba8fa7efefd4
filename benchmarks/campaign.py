"""Campaign throughput on this machine: prints a table against the issue-7 targets.

  python benchmarks/campaign.py [--runs 200] [--subset 40]

Targets: 200 JSBSim runs of a 120 s mission-4 flight (campaigns/map1-wind.yaml) in <= 180 s on 2
cores; parallel speed-up >= 1.3x over one worker; the linear plant >= 10x the runs per second of
JSBSim. Every case is a full campaign (process per run, per-run files, report), timed end to end.
"""

from __future__ import annotations

import argparse
import io
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

# benchmarks/sim.py (another benchmark) would shadow the `sim` package for a script run from here
_HERE = str(Path(__file__).resolve().parent)
sys.path[:] = [p for p in sys.path if str(Path(p or ".").resolve()) != _HERE]

from skyscout.sim.campaign.runner import make_executor, run_campaign  # noqa: E402
from skyscout.sim.config.campaign_spec import Campaign, load_campaign  # noqa: E402
from skyscout.sim.campaign.executors import default_workers  # noqa: E402

CAMPAIGN = Path(__file__).resolve().parent.parent / "campaigns" / "map1-wind.yaml"


def _variant(base: Campaign, n_runs: int, plant: str) -> Campaign:
    overrides = dict(base.spec.overrides, plant=plant, duration_s=120.0)
    spec = base.spec.model_copy(update={"n_runs": n_runs, "overrides": overrides})
    return Campaign(spec, base.source, base.base_path, base.base_raw)


def _time(campaign: Campaign, workers: int, folder: Path) -> tuple[float, dict]:
    ex = make_executor(workers, None, campaign.spec.wall_limit_s)
    t0 = time.perf_counter()
    result = run_campaign(campaign, folder, ex, progress_stream=io.StringIO())
    wall = time.perf_counter() - t0
    s = dict(result.summary)
    # where a run's time goes: the flight itself (fly_scenario) against the whole run process
    s["flight_s"] = float(np.nanmedian([r["metrics"].get("wall_time_s", np.nan) for r in result.records]))
    s["process_s"] = float(np.median([r["wall_time_s"] for r in result.records]))
    cpu = np.array([np.nan if r.get("cpu_time_s") is None else r["cpu_time_s"] for r in result.records])
    s["cpu_s"] = float(np.nanmedian(cpu))
    s["cpu_total_s"] = float(np.nansum(cpu))
    s["errors"] = sorted({str(r["error"]).strip().splitlines()[-1] for r in result.records
                          if r["status"] in ("error", "worker_crash", "wall_timeout", "bad_input") and r.get("error")})
    return wall, s


def _time_report(campaign: Campaign, folder: Path) -> float:
    """Wall time of writing the report again for a finished campaign (part of every campaign's wall)."""
    from skyscout.sim.campaign.runs import read_manifest, read_run
    from skyscout.sim.campaign.report import write_report

    m = read_manifest(folder)
    records = [read_run(folder, i) for i in range(campaign.spec.n_runs)]
    t0 = time.perf_counter()
    write_report(folder, campaign.spec, records, m["base_scenario"], m["base_file"])
    return time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=200, help="runs in the full JSBSim campaign")
    ap.add_argument("--subset", type=int, default=20, help="runs in the speed-up and linear comparisons")
    ap.add_argument("--rounds", type=int, default=3,
                    help="the comparisons alternate this many times; the best of each is kept (a shared machine)")
    args = ap.parse_args()
    base = load_campaign(CAMPAIGN)
    cores = default_workers()
    load_before = os.getloadavg()
    rows = []
    with tempfile.TemporaryDirectory(prefix="skyscout-bench-") as tmp:
        tmp = Path(tmp)
        full_campaign = _variant(base, args.runs, "jsbsim")
        full_wall, full = _time(full_campaign, cores, tmp / "full")
        rows.append(("JSBSim, full campaign", args.runs, cores, full_wall, full))
        report_s = _time_report(full_campaign, tmp / "full")
        best: dict[str, tuple[float, dict]] = {}
        cases = (("one", "jsbsim", 1), ("par", "jsbsim", cores), ("lin", "linear", cores))
        for k in range(args.rounds):  # alternate the cases so a burst of load hits them alike
            for key, plant, workers in cases:
                wall, s = _time(_variant(base, args.subset, plant), workers, tmp / f"{key}{k}")
                if key not in best or wall < best[key][0]:
                    best[key] = (wall, s)
        (one_wall, one), (par_wall, par), (lin_wall, lin) = best["one"], best["par"], best["lin"]
        rows.append((f"JSBSim, 1 worker (best of {args.rounds})", args.subset, 1, one_wall, one))
        rows.append((f"JSBSim, {cores} workers (best of {args.rounds})", args.subset, cores, par_wall, par))
        rows.append((f"linear, {cores} workers (best of {args.rounds})", args.subset, cores, lin_wall, lin))

    print(f"campaign benchmark: {CAMPAIGN.name}, 120 s mission-4 flights, {cores} cores, python {sys.version.split()[0]}")
    # other processes on the machine take cores from the workers: say how busy it was
    print(f"load average (1 min) before {load_before[0]:.2f}, after {os.getloadavg()[0]:.2f}")
    print()
    print("| case | runs | workers | wall [s] | runs/s | median fly_scenario wall [s] | median run process wall [s] "
          "| median run CPU [s] | passed | statuses |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, n, w, wall, s in rows:
        st = ", ".join(f"{k} {v}" for k, v in s["statuses"].items())
        print(f"| {name} | {n} | {w} | {wall:.1f} | {n / wall:.2f} | {s['flight_s']:.2f} | {s['process_s']:.2f} | "
              f"{s['cpu_s']:.2f} | {s['n_passed']}/{s['n_runs']} | {st} |")
    for name, _, _, _, s in rows:
        for err in s["errors"]:
            print(f"  {name}: failed run: {err}")
    full_target = 180.0 * args.runs / 200.0
    speedup = one_wall / par_wall
    lin_ratio = (args.subset / lin_wall) / (args.subset / par_wall)
    print()
    print("| target | measured | required | met |")
    print("|---|---|---|---|")
    print(f"| {args.runs} JSBSim runs of 120 s | {full_wall:.1f} s | <= {full_target:.0f} s | "
          f"{'yes' if full_wall <= full_target else 'NO'} |")
    print(f"| parallel speed-up over 1 worker | {speedup:.2f}x | >= 1.3x | {'yes' if speedup >= 1.3 else 'NO'} |")
    print(f"| linear / JSBSim runs per second | {lin_ratio:.2f}x | >= 10x | {'yes' if lin_ratio >= 10 else 'NO'} |")
    # Wall time depends on what else the machine runs; CPU time per run much less so.
    print()
    print(f"report (metrics.csv/.parquet, summary.json, plots, campaign.rrd) of {args.runs} runs: {report_s:.1f} s")
    print(f"CPU per run (median): JSBSim {par['cpu_s']:.2f} s, linear {lin['cpu_s']:.2f} s "
          f"(linear/JSBSim CPU ratio {par['cpu_s'] / lin['cpu_s']:.2f}x); the full campaign used "
          f"{full['cpu_total_s']:.0f} CPU s, i.e. >= {full['cpu_total_s'] / cores:.0f} s of wall on {cores} idle cores")
    return 0


if __name__ == "__main__":
    sys.exit(main())
