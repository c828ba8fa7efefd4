"""Per-step cost of the flight control computer (gnc.fcc.step) and of the linear plant.

Prints a table: microseconds per call for fcc.step in each mission (states from a closed-loop
flight on the linear plant, so the branch mix is realistic), LinearPlant.step, JsbsimPlant.step at
the 50 Hz control period, and the linear/JSBSim speed ratio. Usage: python benchmarks/gnc.py
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

# This file is named gnc.py (the task's name for it); keep its folder off the import path so
# `import gnc` finds the package, not this script.
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]

from skyscout.gnc import fcc  # noqa: E402
from skyscout.gnc.autopilot import AutopilotGains  # noqa: E402
from skyscout.gnc.guidance import GuidanceParams  # noqa: E402
from skyscout.gnc.missions import OnboardConfig  # noqa: E402
from skyscout.planner.path import arc_segment, line_segment  # noqa: E402
from skyscout.sim.core.plant import CALM, InitialCondition  # noqa: E402
from skyscout.sim.plants.linear.plant import LinearPlant  # noqa: E402

DT_S = 0.02
IC = InitialCondition(pos_ne_m=(0.0, 0.0), alt_m=100.0, heading_rad=0.0, airspeed_mps=13.0)


def _plan():
    segs = [line_segment((0.0, 0.0), 0.0, 150.0)]
    heading = 0.0
    for k in range(12):  # alternating 90 deg turns of R 60 m with 100 m legs
        r = 60.0 if k % 2 == 0 else -60.0
        sweep = math.copysign(math.pi / 2, r)
        a = arc_segment(segs[-1].end_ne_m, heading, r, sweep, 13.0)
        heading += sweep
        segs += [a, line_segment(a.end_ne_m, heading, 100.0)]
    return tuple(segs)


def _states(mission: int, n: int, plan):
    """n navigation states of a closed-loop flight, and the memory at each."""
    plant = LinearPlant()
    s = plant.reset(IC)
    cfg = OnboardConfig(mission=mission)
    mem = fcc.FccMemory.initial()
    gains, params, trim = AutopilotGains(), GuidanceParams(), plant.trim_cmd()
    out = []
    for _ in range(n):
        out.append((s, mem))
        cmd, mem, _ = fcc.step(s, cfg, plan, mem, gains, params, trim, DT_S)
        s = plant.step(cmd, CALM, DT_S)
    return out, cfg, trim


def _time_fcc(mission: int, n: int, plan) -> float:
    states, cfg, trim = _states(mission, n, plan)
    gains, params = AutopilotGains(), GuidanceParams()
    step = fcc.step
    best = math.inf
    for _ in range(5):
        t0 = time.perf_counter()
        for s, mem in states:
            step(s, cfg, plan, mem, gains, params, trim, DT_S)
        best = min(best, (time.perf_counter() - t0) / n)
    return best * 1e6


def _time_plant(plant, n: int) -> float:
    plant.reset(IC)
    cmd = plant.trim_cmd()
    best = math.inf
    for _ in range(5):
        plant.reset(IC)
        t0 = time.perf_counter()
        for _ in range(n):
            plant.step(cmd, CALM, DT_S)
        best = min(best, (time.perf_counter() - t0) / n)
    return best * 1e6


def main() -> None:
    n = 5000  # 100 s of flight per mission
    plan = _plan()
    rows = [(f"fcc.step mission {m}", _time_fcc(m, n, plan if m == 4 else None)) for m in (0, 1, 2, 3, 4)]
    lin = _time_plant(LinearPlant(), n)
    rows.append(("LinearPlant.step (20 ms)", lin))
    try:
        from skyscout.sim.plants.jsbsim.plant import JsbsimPlant
        jsb = _time_plant(JsbsimPlant(), n)
        rows.append(("JsbsimPlant.step (20 ms = 4 x 5 ms)", jsb))
    except ImportError:
        jsb = None
    print(f"{'what':40s} {'us/call':>10s} {'x real time':>12s}")
    for name, us in rows:
        print(f"{name:40s} {us:10.1f} {DT_S * 1e6 / us:12.0f}")
    if jsb is not None:
        print(f"{'JSBSim / linear plant step time':40s} {jsb / lin:10.1f}")


if __name__ == "__main__":
    main()
