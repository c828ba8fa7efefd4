"""JSBSim plant cost report: bare stepping, plant.step, reset (trim), linearisation, fidelity.

    python benchmarks/jsbsim_plant.py [--repeat 5]

Prints a table (medians of --repeat) and writes benchmarks/results/jsbsim_plant.json. One core;
the machine's load average is printed because other processes on 2 cores move these numbers by
2x. Targets (issue 3): plant.step >= 0.5x the rate of bare JSBSim stepping at the same dt (the
closed-loop figures, GNC included, are in benchmarks/sim.py); fidelity run < ~30 s.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]

import numpy as np  # noqa: E402

from skyscout.sim.core.plant import CALM, AirSample, InitialCondition  # noqa: E402
from skyscout.sim.model_id import fidelity  # noqa: E402
from skyscout.sim.plants.jsbsim.linearize import linearize  # noqa: E402
from skyscout.sim.plants.jsbsim.plant import JsbsimPlant  # noqa: E402
from skyscout.sim.plants.jsbsim.trim import TrimTarget, trim_fdm  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
CONTROL_DT_S = 0.02
IC = InitialCondition(pos_ne_m=(0.0, 0.0), alt_m=100.0, heading_rad=0.0, airspeed_mps=13.0)


def _med(fn, repeat):
    return statistics.median(fn() for _ in range(repeat))


def bare_us_per_control_step(n: int = 2000) -> float:
    p = JsbsimPlant()
    p.reset(IC)
    run = p.fdm.run
    k = round(CONTROL_DT_S / p.dt_s)
    t0 = time.perf_counter()
    for _ in range(n * k):
        run()
    return (time.perf_counter() - t0) / n * 1e6


def step_us(air: AirSample, n: int = 2000) -> float:
    p = JsbsimPlant()
    p.reset(IC)
    c = p.trim_cmd()
    t0 = time.perf_counter()
    for _ in range(n):
        p.step(c, air, CONTROL_DT_S)
    return (time.perf_counter() - t0) / n * 1e6


def reset_ms() -> float:
    p = JsbsimPlant()
    t0 = time.perf_counter()
    p.reset(IC)
    return (time.perf_counter() - t0) * 1e3


def linearize_ms() -> float:
    p = JsbsimPlant()
    p.reset(IC)
    tp = trim_fdm(p.fdm, TrimTarget(13.0))
    t0 = time.perf_counter()
    linearize(p.fdm, tp)
    return (time.perf_counter() - t0) * 1e3


def fidelity_s() -> float:
    t0 = time.perf_counter()
    fidelity.run(None, None)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args()
    gusty = AirSample(np.array([1.0, -2.0, 0.3]), np.array([0.01, -0.02, 0.005]))
    bare = _med(bare_us_per_control_step, a.repeat)
    st = _med(lambda: step_us(CALM), a.repeat)
    stw = _med(lambda: step_us(gusty), a.repeat)
    res = {
        "load_avg_1min": os.getloadavg()[0],
        "bare_us_per_20ms": bare, "step_us_calm": st, "step_us_wind": stw,
        "step_over_bare": bare / st, "step_rtf": CONTROL_DT_S * 1e6 / st, "bare_rtf": CONTROL_DT_S * 1e6 / bare,
        "reset_ms": _med(reset_ms, a.repeat), "linearize_fd_ms": _med(linearize_ms, a.repeat),
        "fidelity_s": _med(fidelity_s, max(1, a.repeat // 2)),
    }
    rows = [
        ("bare JSBSim, 4 x fdm.run() per 20 ms", f"{bare:.1f} us ({res['bare_rtf']:.0f}x real time)", "-", ""),
        ("JsbsimPlant.step, calm", f"{st:.1f} us ({res['step_rtf']:.0f}x real time)", "-", ""),
        ("JsbsimPlant.step, wind + air rotation", f"{stw:.1f} us", "-", ""),
        ("plant.step rate / bare stepping", f"{bare / st:.2f}", ">= 0.50", "ok" if bare / st >= 0.5 else "SHORT"),
        ("reset (new FDM + least-squares trim)", f"{res['reset_ms']:.1f} ms", "-", ""),
        ("linearise, finite differences", f"{res['linearize_fd_ms']:.2f} ms", "-", ""),
        ("skyscout.sim.model_id.fidelity.run (no files)", f"{res['fidelity_s']:.1f} s", "< 30 s",
         "ok" if res["fidelity_s"] < 30 else "SHORT"),
    ]
    w = max(len(r[0]) for r in rows)
    print(
        f"JSBSim plant benchmark, median of {a.repeat}, load average {res['load_avg_1min']:.1f} on "
        f"{os.cpu_count()} cores"
    )
    print(f"| {'case':<{w}} | measured | target | |")
    print(f"|{'-' * (w + 2)}|---|---|---|")
    for r in rows:
        print(f"| {r[0]:<{w}} | {r[1]} | {r[2]} | {r[3]} |")
    out = ROOT / "benchmarks" / "results"
    out.mkdir(parents=True, exist_ok=True)
    (out / "jsbsim_plant.json").write_text(json.dumps(res, indent=2) + "\n")


if __name__ == "__main__":
    main()
