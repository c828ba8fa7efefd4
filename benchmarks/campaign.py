"""Campaign throughput against the physics (issue 15): prints one table, every ratio from one run.

  python benchmarks/campaign.py [--jsbsim-runs 60] [--linear-runs 300] [--linear-large-runs 2000] [--single-runs 100]
                                [--jsbsim-single-runs 60] [--batch N] [--scale 0] [--scale-flight-s 150]

Map I, 150 s mission-4 flights, mean wind dispersed (0..6.5 m/s, any direction), light
turbulence, 2 workers; both plants fly in lockstep batches of --batch runs (the campaign default when
not given). Targets: JSBSim campaign wall <= 2 x the bare-JSBSim ideal
(runs x 150 s / (workers x bare JSBSim's real-time factor)); the surrogate campaign >= 20 x the JSBSim campaign's
runs/s and >= 5 x the bare-JSBSim ideal's; per-run fixed cost (a run's wall in its worker less its
flight loop) <= 10 % of a JSBSim run; the first flight of a process >= 0.9 x the steady speed.
--linear-large-runs N (default 2000, the size of the surrogate campaign the issue measured) also
flies a larger surrogate campaign in this process, so the 20x ratio is given at both sizes. The first
flight's speed is the median of three fresh interpreters.
--single-runs N and --jsbsim-single-runs N also fly N runs of each plant one by one (--batch 1),
for comparison. --scale N
also flies an N-run surrogate campaign of --scale-flight-s flights (10,000 runs of 150 s: the
3-minute target) with the `skyscout campaign` command in its own process, and reports its wall
(report included) and the peak resident memory of that process and its workers together (the
2 GB target). The machine is shared: compare ratios, not seconds.
"""

from __future__ import annotations

import argparse
import io
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

# benchmarks/sim.py (another benchmark) would shadow the `sim` package for a script run from here
_HERE = str(Path(__file__).resolve().parent)
sys.path[:] = [p for p in sys.path if str(Path(p or ".").resolve()) != _HERE]

from skyscout.sim.campaign.runner import BATCH_SIZE, make_executor, run_campaign  # noqa: E402
from skyscout.sim.config.campaign_spec import load_campaign  # noqa: E402
from skyscout.sim.core import resources  # noqa: E402

WORKERS = 2
FLIGHT_S = 150.0
BASE = resources.scenario_dir() / "map1-heading0.yaml"
CAMPAIGN = """\
name: bench-{plant}
base: {base}
n_runs: {n}
master_seed: 15
wall_limit_s: 300
overrides: {{plant: {plant}, duration_s: {duration}, wind: {{turbulence: light}}}}
dispersions:
  wind:
    speed_mps: {{uniform: [0.0, 6.5]}}
    from_deg: {{uniform: [0, 360]}}
"""


def _campaign(folder: Path, plant: str, n: int, duration: float = FLIGHT_S):
    p = folder / f"{plant}-{n}.yaml"
    p.write_text(CAMPAIGN.format(plant=plant, base=BASE.as_posix(), n=n, duration=duration))
    return load_campaign(p)


def _run(folder: Path, plant: str, n: int, duration: float = FLIGHT_S, batch: int | None = None) -> dict:
    c = _campaign(folder, plant, n, duration)
    ex = make_executor(WORKERS, None, c.spec.wall_limit_s)
    t0, cpu0 = time.perf_counter(), time.process_time()
    result = run_campaign(c, folder / f"out-{plant}-{n}-{batch}", ex, progress_stream=io.StringIO(), batch_size=batch)
    # the campaign process's own CPU (dispatch, run files, the report), all its threads
    return _stats(result.records, n, time.perf_counter() - t0) | {"parent_cpu_s": time.process_time() - cpu0}


def _stats(recs: list[dict], n: int, wall: float) -> dict:
    m = [r["metrics"] for r in recs]
    loop = np.array([x["flight_time_s"] / x["realtime_factor"] for x in m if x.get("realtime_factor")])
    return {"n": n, "wall_s": wall, "runs_per_s": n / wall,
            "run_wall_s": float(np.median([r["wall_time_s"] for r in recs])),  # in its worker, files excluded
            "run_cpu_s": float(np.median([r["cpu_time_s"] for r in recs if r["cpu_time_s"] is not None])),
            "fly_s": float(np.median([x["wall_time_s"] for x in m])),  # fly_scenario: plan + set-up + loop + metrics
            "loop_s": float(np.median(loop)), "rtf": float(np.median([x["realtime_factor"] for x in m])),
            "statuses": sorted({r["status"] for r in recs})}


def _run_command(folder: Path, n: int, duration: float, batch: int | None) -> tuple[dict, float]:
    """A linear campaign of n runs flown by the command a user runs (`skyscout campaign FILE --workers 2`,
    its own fresh process): its statistics as _run's, and the peak RSS [MiB] of that process and its
    workers together (this benchmark's own memory, JSBSim and earlier campaigns in it, not counted)."""
    from skyscout.sim.campaign.runs import read_run

    c = _campaign(folder, "linear", n, duration)
    out = folder / f"out-cli-{n}"
    cmd = [sys.executable, "-m", "skyscout.sim.cli.main", "campaign", str(c.source), "--out", str(out),
           "--workers", str(WORKERS), "-q"] + ([] if batch is None else ["--batch", str(batch)])
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    with _TreeRss(proc.pid) as tree:
        _, err = proc.communicate()
    wall = time.perf_counter() - t0
    if proc.returncode not in (0, 1):  # 1: the campaign's criteria failed, which is no concern here
        raise RuntimeError(f"{' '.join(cmd)}: exit {proc.returncode}\n{err}")
    return _stats([read_run(out, i) for i in range(n)], n, wall), tree.peak_mib


def _bare_jsbsim_rtf(n: int = 3) -> float:
    """Real-time factor of JSBSim alone: reset, then 150 s of 50 Hz steps at the trim commands in
    calm air, no FCC, no wind model (the physics' own speed, in this warm process)."""
    from skyscout.sim.config.scenario import load_scenario
    from skyscout.sim.core.plant import AirSample
    from skyscout.sim.plants.jsbsim.plant import JsbsimPlant

    ic = load_scenario(BASE).initial_condition()
    air = AirSample(np.zeros(3), np.zeros(3))
    out, cpu = [], []
    for _ in range(n + 1):
        plant = JsbsimPlant()
        t0, c0 = time.perf_counter(), time.process_time()
        plant.reset(ic)
        cmd = plant.trim_cmd()
        for _ in range(int(FLIGHT_S / 0.02)):
            plant.step(cmd, air, 0.02)
        out.append(FLIGHT_S / (time.perf_counter() - t0))
        cpu.append(time.process_time() - c0)
    return float(np.median(out[1:])), float(np.median(cpu[1:]))  # the first loads the model files


def _bare_jsbsim_together(workers: int = 2) -> list[float]:
    """_bare_jsbsim_rtf in `workers` processes at once: the physics' own speed when the machine's cores
    run together, as a campaign's workers do (on a shared host two busy cores are slower than one)."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(workers, mp_context=mp.get_context("fork")) as ex:
        return [r for r, _ in ex.map(_bare_jsbsim_rtf, [3] * workers)]


FIRST_FLIGHT = """\
import json, sys
from skyscout.sim.config.scenario import load_scenario
from skyscout.sim.flight.fly import fly_scenario
sc = load_scenario(sys.argv[1]).with_overrides({"plant": sys.argv[2], "wind": {"speed_mps": 4.0, \
"turbulence": "light"}})
print(json.dumps([fly_scenario(sc, seed=k).metrics["realtime_factor"] for k in range(5)]))
"""


def _first_flight(plant: str, n: int = 3) -> tuple[float, float]:
    """(first flight's real-time factor, median of flights 2-5) in a fresh interpreter: `skyscout fly`'s case;
    of n fresh interpreters, the one with the median ratio (one interpreter's first flight on this shared machine
    ranged 0.70-1.0 x its steady speed with the same code)."""
    import json

    pairs = []
    for _ in range(n):
        out = subprocess.run(
            [sys.executable, "-c", FIRST_FLIGHT, str(BASE), plant], capture_output=True, text=True, check=True
        )
        rtf = json.loads(out.stdout.strip().splitlines()[-1])
        pairs.append((rtf[0], float(np.median(rtf[1:]))))
    return sorted(pairs, key=lambda p: p[0] / p[1])[n // 2]


class _TreeRss:
    """Peak resident memory [MiB] of process root (default this one) and all its descendants together
    (the campaign, the forkserver, the workers), sampled from /proc every 0.2 s while running (Linux)."""

    def __init__(self, root: int | None = None):
        self.root = os.getpid() if root is None else root
        self.peak_mib, self._stop = 0.0, threading.Event()
        self._thread = threading.Thread(target=self._sample, daemon=True)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()

    def _sample(self) -> None:
        me = self.root
        while not self._stop.wait(0.2):
            parent, rss = {}, {}
            for d in Path("/proc").iterdir():
                if not d.name.isdigit():
                    continue
                try:
                    stat = (d / "stat").read_text()
                    status = (d / "status").read_text()
                except OSError:
                    continue
                parent[int(d.name)] = int(stat.rsplit(")", 1)[1].split()[1])
                line = next((x for x in status.splitlines() if x.startswith("VmRSS:")), None)
                rss[int(d.name)] = int(line.split()[1]) / 1024.0 if line else 0.0

            def ours(pid: int) -> bool:
                while pid > 1:
                    if pid == me:
                        return True
                    pid = parent.get(pid, 0)
                return False

            self.peak_mib = max(self.peak_mib, sum(v for pid, v in rss.items() if ours(pid)))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jsbsim-runs", type=int, default=60)
    ap.add_argument("--linear-runs", type=int, default=300)
    ap.add_argument("--linear-large-runs", type=int, default=2000,
                    help="a larger surrogate campaign also flown (the issue measured one of 2000 runs; 0: none)")
    ap.add_argument("--single-runs", type=int, default=100, help="surrogate runs also flown one by one (--batch 1)")
    ap.add_argument("--jsbsim-single-runs", type=int, default=60, help="JSBSim runs also flown one by one (--batch 1)")
    ap.add_argument("--batch", type=int, default=None, help="runs per lockstep batch (default: the campaign's)")
    ap.add_argument("--scale", type=int, default=0,
                    help="also fly this many surrogate runs (10000: the 3-minute and 2 GB targets)")
    ap.add_argument("--scale-flight-s", type=float, default=FLIGHT_S, help="the --scale runs' flight length [s]")
    args = ap.parse_args()
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="skyscout-bench-") as tmp:
        tmp = Path(tmp)
        first = {p: _first_flight(p) for p in ("jsbsim", "linear")}
        bare, bare_cpu = _bare_jsbsim_rtf()
        jsb = _run(tmp, "jsbsim", args.jsbsim_runs, batch=args.batch)
        jsb_one = _run(tmp, "jsbsim", args.jsbsim_single_runs, batch=1) if args.jsbsim_single_runs else None
        lin = _run(tmp, "linear", args.linear_runs, batch=args.batch)
        large = _run(tmp, "linear", args.linear_large_runs, batch=args.batch) if args.linear_large_runs else None
        one = _run(tmp, "linear", args.single_runs, batch=1) if args.single_runs else None
        bare_after, bare_cpu_after = _bare_jsbsim_rtf()
        together = _bare_jsbsim_together(WORKERS)
        scale = None
        if args.scale:
            s, tree_mib = _run_command(tmp, args.scale, args.scale_flight_s, args.batch)
            scale = (s, s["wall_s"], tree_mib)
    bare_rtf = 0.5 * (bare + bare_after)  # before and after the campaigns: the load changes
    ideal_s = args.jsbsim_runs * FLIGHT_S / (WORKERS * bare_rtf)
    fixed_s = jsb["run_wall_s"] - jsb["loop_s"]

    print(
        f"campaign benchmark: map I, {FLIGHT_S:g} s flights, dispersed wind, light turbulence, {WORKERS} workers, "
        f"python {sys.version.split()[0]}; load average {load_before:.2f} before, {os.getloadavg()[0]:.2f} after"
    )
    print()
    print(
        "| case | runs | wall [s] | runs/s | median run in worker [s] | median run CPU [s] | median fly_scenario [s] "
        "| median flight loop [s] | median real-time factor | statuses |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    rows = [(f"JSBSim, lockstep batches of {args.batch or BATCH_SIZE}", jsb)]
    if jsb_one:
        rows.append(("JSBSim, one by one (--batch 1)", jsb_one))
    rows.append((f"linear, lockstep batches of {args.batch or BATCH_SIZE}", lin))
    if large:
        rows.append((f"linear, lockstep batches of {args.batch or BATCH_SIZE}", large))
    if one:
        rows.append(("linear, one by one (--batch 1)", one))
    if scale:
        rows.append((f"linear, {args.scale_flight_s:g} s flights, batches", scale[0]))
    for name, r in rows:
        print(
            f"| {name} | {r['n']} | {r['wall_s']:.1f} | {r['runs_per_s']:.2f} | {r['run_wall_s']:.3f} | "
            f"{r['run_cpu_s']:.3f} | {r['fly_s']:.3f} | {r['loop_s']:.3f} | {r['rtf']:.0f} | "
            f"{', '.join(r['statuses'])} |"
        )
    print()
    print(
        f"bare JSBSim (reset + 150 s of 50 Hz steps, no FCC): {bare:.0f}x before, {bare_after:.0f}x after the "
        f"campaigns; ideal wall of {args.jsbsim_runs} runs on {WORKERS} workers {ideal_s:.1f} s"
    )
    together_rtf = float(np.mean(together))
    print(
        f"bare JSBSim in {WORKERS} processes at once: {', '.join(f'{r:.0f}x' for r in together)}; the campaign's "
        f"wall against that ideal ({args.jsbsim_runs * FLIGHT_S / (WORKERS * together_rtf):.1f} s): "
        f"{jsb['wall_s'] / (args.jsbsim_runs * FLIGHT_S / (WORKERS * together_rtf)):.2f}x (for reading the target "
        "row: the target's ideal is the one-process speed on every worker)"
    )
    print()
    print("| target | measured | required | met |")
    print("|---|---|---|---|")
    ratio = jsb["wall_s"] / ideal_s
    print(f"| JSBSim campaign wall / bare-JSBSim ideal | {ratio:.2f}x | <= 2x | {'yes' if ratio <= 2 else 'NO'} |")
    # the same ratio in CPU time, which the other jobs on the machine change far less than the wall
    b_cpu = 0.5 * (bare_cpu + bare_cpu_after)
    per_run = jsb["parent_cpu_s"] / jsb["n"]
    print(f"| JSBSim CPU a run (median in its worker {jsb['run_cpu_s']:.3f} s + campaign process {per_run:.3f} s: "
          f"dispatch, files, report; the plot helper's figures not counted) / bare-JSBSim CPU a flight "
          f"({b_cpu:.3f} s) | "
          f"{(jsb['run_cpu_s'] + per_run) / b_cpu:.2f}x | (<= 2x on idle cores) | - |")
    if jsb_one:
        r1 = jsb_one["wall_s"] * args.jsbsim_runs / (jsb_one["n"] * ideal_s)
        print(f"| JSBSim campaign one by one (--batch 1) wall / bare-JSBSim ideal | {r1:.2f}x | - | - |")
    frac = fixed_s / jsb["run_wall_s"]
    print(
        f"| per-run fixed cost (run in worker less its flight loop) / JSBSim run | {fixed_s * 1e3:.0f} ms = "
        f"{frac * 100:.0f} % | <= 10 % | {'yes' if frac <= 0.10 else 'NO'} |"
    )
    for r in (lin, large) if large else (lin,):
        lin_ratio = r["runs_per_s"] / jsb["runs_per_s"]
        print(f"| surrogate (batched, {r['n']} runs) / JSBSim campaign runs/s | {r['runs_per_s']:.1f} / "
              f"{jsb['runs_per_s']:.2f} = {lin_ratio:.1f}x | >= 20x | {'yes' if lin_ratio >= 20 else 'NO'} |")
    ideal_rps = WORKERS * bare_rtf / FLIGHT_S
    for r in (lin, large) if large else (lin,):
        q = r["runs_per_s"] / ideal_rps
        print(f"| surrogate (batched, {r['n']} runs) runs/s / bare-JSBSim ideal runs/s | {r['runs_per_s']:.1f} / "
              f"{ideal_rps:.2f} = {q:.1f}x | >= 5x | {'yes' if q >= 5 else 'NO'} |")
    if one:
        print(f"| surrogate batched / one by one (runs/s) | {lin['runs_per_s'] / one['runs_per_s']:.1f}x | - | - |")
    lin_fixed = lin["run_wall_s"] - lin["loop_s"]
    print(f"| surrogate per-run fixed cost (run in worker less its flight loop) / JSBSim run | "
          f"{lin_fixed * 1e3:.0f} ms = {lin_fixed / jsb['run_wall_s'] * 100:.0f} % | <= 10 % | "
          f"{'yes' if lin_fixed <= 0.10 * jsb['run_wall_s'] else 'NO'} |")
    for plant, (f, steady) in first.items():
        q = f / steady
        print(
            f"| first {plant} flight of a process / steady (real-time factor) | {f:.0f}x / {steady:.0f}x = {q:.2f} "
            f"| >= 0.9 | {'yes' if q >= 0.9 else 'NO'} |"
        )
    if scale:
        s, wall, tree_mib = scale
        per_10k = wall * 10_000 / args.scale
        print(f"| 10,000 surrogate runs of {args.scale_flight_s:g} s: wall | {args.scale} runs in {wall:.0f} s "
              f"({s['runs_per_s']:.1f} runs/s; 10,000 in {per_10k:.0f} s) | <= 180 s | "
              f"{'yes' if per_10k <= 180 else 'NO'} |")
        print(f"| {args.scale} surrogate runs: peak RSS of the campaign command's processes together "
              f"| {tree_mib:.0f} MiB | <= 2048 MiB | {'yes' if tree_mib <= 2048 else 'NO'} |")
        # the same ratio once the campaign's fixed start-up and report (a few seconds each) are amortised
        r_scale = s["runs_per_s"] / jsb["runs_per_s"]
        print(f"| surrogate at scale ({args.scale} runs, the `skyscout campaign` command) / JSBSim campaign runs/s "
              f"| {s['runs_per_s']:.1f} / {jsb['runs_per_s']:.2f} = {r_scale:.1f}x | (>= 20x) | - |")
    print()
    print(
        "the campaign's parent writes each run's files and the report (metrics table, summary, plots, campaign.rrd): "
        f"JSBSim {jsb['wall_s'] - jsb['n'] * jsb['run_wall_s'] / WORKERS:.1f} s of its wall is outside the runs, "
        f"the surrogate's {lin['wall_s'] - lin['n'] * lin['run_wall_s'] / WORKERS:.1f} s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
