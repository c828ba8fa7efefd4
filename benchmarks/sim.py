"""Simulation speed report (issue 4 and 6 targets), all ratios measured in this one run.

    python benchmarks/sim.py [--scenario scenarios/map1-heading0.yaml] [--repeat 3]

Prints a table and writes benchmarks/results/sim.json. Measured on one core (the loop is single
threaded); the median of --repeat runs of each case. Targets:
  JSBSim closed loop >= 300x real time, and >= 0.5x the rate of bare JSBSim stepping at the same dt;
  the linear surrogate plant >= 20x faster than the JSBSim plant (plant step and closed loop shown;
  also the per-aircraft step of LinearPlantBatch, 1000 aircraft in lockstep, for Monte-Carlo);
  Rerun logging <= 5 % of a run's wall time: `skyscout fly --rrd` against `skyscout fly`, whole
  commands, where a writer process (sim.viz.writer) does the recording on the second core
  (--cli-pairs rounds of plain, rrd, rrd, plain); also logging in the command's own process.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

# This file is named sim.py (the name for it); keep its folder off the import path so
# `import sim` finds the package, not this script.
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]

import numpy as np  # noqa: E402

from skyscout.sim.config.scenario import load_scenario  # noqa: E402
from skyscout.sim.core.plant import CALM  # noqa: E402
from skyscout.sim.environment.sensors import SensorParams, SensorSuite  # noqa: E402
from skyscout.sim.environment.wind import WindField, WindParams  # noqa: E402
from skyscout.sim.flight.fly import fly_scenario  # noqa: E402
from skyscout.sim.flight.planning import plan_scenario  # noqa: E402
from skyscout.sim.loop.closed_loop import CONTROL_DT_S, FlightSetup, run  # noqa: E402
from skyscout.sim.plants.jsbsim.plant import JsbsimPlant  # noqa: E402
from skyscout.sim.plants.linear.plant import LinearPlant, LinearPlantBatch  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def _median(fn, repeat: int) -> float:
    return statistics.median(fn() for _ in range(repeat))


def bare_jsbsim_rtf(sc, sim_s: float) -> float:
    """Real-time factor of JSBSim alone: fdm.run() at the plant dt, no Python around it."""
    plant = JsbsimPlant()
    plant.reset(sc.initial_condition())
    run_fn = plant.fdm.run
    n = int(round(sim_s / plant.dt_s))
    t0 = time.perf_counter()
    for _ in range(n):
        run_fn()
    return sim_s / (time.perf_counter() - t0)


def plant_step_rate(plant, sc, n: int = 3000) -> float:
    """Control steps (20 ms) per second of wall time for plant.step alone (trim commands, calm)."""
    plant.reset(sc.initial_condition())
    cmd = plant.trim_cmd()
    t0 = time.perf_counter()
    for _ in range(n):
        plant.step(cmd, CALM, CONTROL_DT_S)
    return n / (time.perf_counter() - t0)


def batch_step_rate(sc, n_aircraft: int = 1000, n: int = 200) -> float:
    """Aircraft-steps (20 ms) per second of wall time for LinearPlantBatch.step over n_aircraft
    aircraft in lockstep (trim commands, calm): the per-aircraft cost of a Monte-Carlo batch."""
    batch = LinearPlantBatch()
    batch.reset([sc.initial_condition()] * n_aircraft)
    t = batch.aircraft(0).trim_cmd()
    cmd = np.tile([t.aileron_rad, t.elevator_rad, t.rudder_rad, t.throttle_norm], (n_aircraft, 1))
    batch.step(cmd, None, None, CONTROL_DT_S)  # compile or load the kernel outside the timing
    t0 = time.perf_counter()
    for _ in range(n):
        batch.step(cmd, None, None, CONTROL_DT_S)
    return n * n_aircraft / (time.perf_counter() - t0)


def closed_loop(plant, sc, segments) -> tuple[float, object]:
    """Real-time factor of the closed loop (calm air, ideal sensors) and its trajectory."""
    setup = FlightSetup(ic=sc.initial_condition(), onboard=sc.onboard_config(), gains=sc.autopilot_gains(),
                        guidance=sc.guidance_params(), segments=segments, duration_s=sc.spec.duration_s,
                        world=sc.world())
    wind = WindField(WindParams(), np.random.default_rng(0), CONTROL_DT_S)
    sensors = SensorSuite(SensorParams.ideal(), np.random.default_rng(1), CONTROL_DT_S)
    out = run(plant, setup, wind, sensors)
    t = out.trajectory["t_s"]
    return (t[-1] - t[0]) / out.wall_time_s, out


def _rerun_import_s() -> float:
    """Wall time [s] of `import rerun` in a fresh interpreter that has numpy already."""
    import subprocess

    code = ("import time, numpy; t = time.perf_counter(); import rerun, rerun.blueprint; "
            "print(time.perf_counter() - t)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(out.stdout.split()[-1])


def cli_fly_wall_s(scenario: Path, rrd: bool, out_dir: Path) -> float:
    """Wall time [s] of a whole `skyscout fly` command (interpreter start to exit), with or without --rrd."""
    import subprocess

    out = out_dir / ("rrd" if rrd else "plain")
    argv = [sys.executable, "-m", "skyscout.sim.cli.main", "fly", str(scenario), "--out", str(out)]
    if rrd:
        argv += ["--rrd", str(out / "flight.rrd")]
    t0 = time.perf_counter()
    proc = subprocess.run(argv, capture_output=True, text=True, cwd=ROOT)
    wall = time.perf_counter() - t0
    if proc.returncode not in (0, 1) or (rrd and not (out / "flight.rrd").exists()):
        raise RuntimeError(f"skyscout fly failed ({proc.returncode}): {proc.stderr.strip()}")
    return wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", type=Path, default=ROOT / "scenarios" / "map1-heading0.yaml")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--cli-pairs", type=int, default=8,
                    help="rounds of `fly`, `fly --rrd`, `fly --rrd`, `fly` commands (0: skip the whole-command rows)")
    ap.add_argument("--no-logging", action="store_true",
                    help="skip the Rerun logging rows (and the whole-command ones): the loop and plant rows only")
    args = ap.parse_args()
    sc = load_scenario(args.scenario)
    segments = tuple(plan_scenario(sc).segments)
    sim_s = sc.spec.duration_s

    rows = []
    bare = _median(lambda: bare_jsbsim_rtf(sc, sim_s), args.repeat)
    cl_j = _median(lambda: closed_loop(JsbsimPlant(), sc, segments)[0], args.repeat)
    cl_l = _median(lambda: closed_loop(LinearPlant(), sc, segments)[0], args.repeat)
    st_j = _median(lambda: plant_step_rate(JsbsimPlant(), sc), args.repeat)
    st_l = _median(lambda: plant_step_rate(LinearPlant(), sc), args.repeat)
    st_b = _median(lambda: batch_step_rate(sc), args.repeat)
    rows += [
        ("bare JSBSim stepping (dt 1/200 s)", f"{bare:.0f}x real time", "-", ""),
        ("JSBSim closed loop, 50 Hz GNC", f"{cl_j:.0f}x real time", ">= 300x", "ok" if cl_j >= 300 else "SHORT"),
        ("closed loop / bare JSBSim", f"{cl_j / bare:.2f}", ">= 0.50", "ok" if cl_j / bare >= 0.5 else "SHORT"),
        ("linear closed loop", f"{cl_l:.0f}x real time", "-", ""),
        ("linear / JSBSim closed loop", f"{cl_l / cl_j:.1f}x", "-", ""),
        ("plant.step, JSBSim (20 ms steps/s)", f"{st_j:.0f}", "-", ""),
        ("plant.step, linear (20 ms steps/s)", f"{st_l:.0f}", "-", ""),
        ("linear / JSBSim plant.step", f"{st_l / st_j:.1f}x", ">= 20x", "ok" if st_l / st_j >= 20 else "SHORT"),
        ("LinearPlantBatch.step, 1000 aircraft (aircraft-steps/s)", f"{st_b:.0f}", "-", ""),
        ("linear batch per aircraft / JSBSim plant.step", f"{st_b / st_j:.1f}x", ">= 20x",
         "ok" if st_b / st_j >= 20 else "SHORT"),
    ]
    result = {"scenario": str(args.scenario), "sim_s": sim_s, "bare_jsbsim_rtf": bare, "jsbsim_closed_loop_rtf": cl_j,
              "linear_closed_loop_rtf": cl_l, "jsbsim_step_rate": st_j, "linear_step_rate": st_l,
              "linear_batch_aircraft_step_rate": st_b}
    try:
        from skyscout.sim.viz.recording import log_flight_recording
    except ImportError:
        log_flight_recording = None
    if log_flight_recording is not None and not args.no_logging:
        from skyscout.sim.flight.fly import write_flight_outputs

        flights = [fly_scenario(sc, plant="jsbsim") for _ in range(args.repeat)]
        res = flights[-1]
        wall = statistics.median(f.metrics["wall_time_s"] for f in flights)  # plan and fly
        standard = plan_scenario(sc, "standard")  # `fly --rrd` draws it beside the flown plan
        with tempfile.TemporaryDirectory() as tmp:
            def log_once() -> tuple[float, float]:
                """Wall and CPU time [s] (CPU: every thread, Rerun encodes and writes in its own)."""
                t0, c0 = time.perf_counter(), time.process_time()
                log_flight_recording(Path(tmp) / "f.rrd", sc, res.trajectory, plan=res.plan, standard=standard,
                                     metrics=res.metrics, recording_id="bench")
                return time.perf_counter() - t0, time.process_time() - c0

            def timed(fn) -> float:
                t0 = time.perf_counter()
                fn()
                return time.perf_counter() - t0

            log_once()  # the first call imports Rerun (a once-per-process cost, shown on its own row)
            samples = [log_once() for _ in range(args.repeat)]
            log_s = statistics.median(w for w, _ in samples)
            log_cpu_s = statistics.median(c for _, c in samples)
            standard_s = _median(lambda: timed(lambda: plan_scenario(sc, "standard")), args.repeat)
            outputs_s = _median(lambda: timed(lambda: write_flight_outputs(res, Path(tmp) / "out")), args.repeat)
        import_s = _median(_rerun_import_s, args.repeat)
        frac = log_s / (wall + log_s)
        # the target: whole commands in rounds of plain, rrd, rrd, plain, so that drifts in machine
        # load hit both alike; the extra time is the median over rounds of (rrd - plain) per round
        rounds = []
        with tempfile.TemporaryDirectory() as tmp:
            if args.cli_pairs > 0:
                cli_fly_wall_s(args.scenario, True, Path(tmp))  # page caches and numba's cache warm
            for _ in range(args.cli_pairs):
                a = cli_fly_wall_s(args.scenario, False, Path(tmp))
                b = cli_fly_wall_s(args.scenario, True, Path(tmp))
                c = cli_fly_wall_s(args.scenario, True, Path(tmp))
                d = cli_fly_wall_s(args.scenario, False, Path(tmp))
                rounds.append(((a + d) / 2, (b + c) / 2))
        if rounds:  # none with --cli-pairs 0 (statistics.median of nothing raises)
            plain_s = statistics.median(p for p, _ in rounds)
            rrd_s = statistics.median(r for _, r in rounds)
            extras = sorted(r - p for p, r in rounds)
            extra_s = statistics.median(extras)
            q1, _, q3 = statistics.quantiles(extras, n=4) if len(extras) > 1 else (extra_s, 0, extra_s)
            cli_frac = extra_s / rrd_s
            rows.append(("`skyscout fly --rrd` over `skyscout fly`, whole command",
                         f"{100 * cli_frac:+.1f} % ({extra_s * 1e3:+.0f} ms of {rrd_s * 1e3:.0f} ms, quartiles "
                         f"{q1 * 1e3:+.0f} / {q3 * 1e3:+.0f} ms; without --rrd {plain_s * 1e3:.0f} ms; "
                         f"{len(rounds)} rounds of 4 commands)", "<= 5 %", "ok" if cli_frac <= 0.05 else "SHORT"))
        rows.append(("logging in the same process, share of plan + flight + logging",
                     f"{100 * frac:.1f} % ({log_s * 1e3:.0f} ms of {(wall + log_s) * 1e3:.0f} ms; "
                     f"CPU {log_cpu_s * 1e3:.0f} ms)", "-", ""))
        # the whole in-process `fly --rrd`: plan and fly, write the outputs, plan the standard A*
        # path the recording shows, log; --rrd costs the last two
        whole_s = wall + outputs_s + standard_s + log_s
        frac_whole = (standard_s + log_s) / whole_s
        rows.append(("same, of the in-process run with outputs and the standard A*",
                     f"{100 * frac_whole:.1f} % ({(standard_s + log_s) * 1e3:.0f} ms of {whole_s * 1e3:.0f} ms; "
                     f"standard A* {standard_s * 1e3:.0f} ms, outputs {outputs_s * 1e3:.0f} ms)", "-", ""))
        rows.append(("import rerun, once per process (in the writer: overlapped)", f"{import_s * 1e3:.0f} ms", "-", ""))
        result.update(logging_s=log_s, logging_cpu_s=log_cpu_s, fly_wall_s=wall, logging_frac=frac,
                      standard_plan_s=standard_s, outputs_s=outputs_s, whole_fly_run_s=whole_s,
                      rrd_frac_of_whole_run=frac_whole, rerun_import_s=import_s,
                      cli_rounds_s=rounds)
        if rounds:
            result.update(cli_fly_s=plain_s, cli_fly_rrd_s=rrd_s, cli_rrd_extra_s=extra_s, cli_rrd_frac=cli_frac)

    w = max(len(r[0]) for r in rows)
    print(f"skyscout sim benchmark: {args.scenario.name}, {sim_s:g} s flights, median of {args.repeat}")
    print(f"| {'case':<{w}} | measured | target | |")
    print(f"|{'-' * (w + 2)}|---|---|---|")
    for r in rows:
        print(f"| {r[0]:<{w}} | {r[1]} | {r[2]} | {r[3]} |")
    out = ROOT / "benchmarks" / "results"
    out.mkdir(parents=True, exist_ok=True)
    (out / "sim.json").write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
