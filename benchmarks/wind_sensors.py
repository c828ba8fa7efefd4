"""Per-step cost of WindField.sample() and SensorSuite.measure() at the 50 Hz control step.

Prints a table in microseconds per call (best of several repeats of CPU time, so other load on
the machine inflates it less) and the share of the 60 us control-step budget (>= 300x real time).
Run: python benchmarks/wind_sensors.py [--steps N]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from gnc.state import AircraftState
from sim.plant import CALM
from sim.sensors import SensorParams, SensorSuite
from sim.wind import GustParams, WindField, WindParams

DT_S = 0.02
BUDGET_US = 60.0  # whole control step incl. JSBSim for >= 300x real time (20 ms / 300 ~ 66 us)


def cruise_states(n: int) -> list[AircraftState]:
    """Truth states of a gentle right turn at 13 m/s, 100 m (precomputed: not timed)."""
    rng = np.random.default_rng(0)
    out = []
    for k in range(n):
        t = k * DT_S
        psi = 0.05 * t
        out.append(AircraftState(
            t, np.array([13.0 * t, 2.0 * np.sin(t), -100.0 - np.sin(0.1 * t)]),
            np.array([13.0 * np.cos(psi), 13.0 * np.sin(psi), 0.1 * np.cos(0.1 * t)]),
            np.array([0.15, 0.04, (psi + np.pi) % (2 * np.pi) - np.pi]),
            rng.normal(0.0, 0.05, 3), 13.0 + 0.3 * np.sin(t), 0.05, 0.002, np.array([0.1, 0.0, -9.9])))
    return out


def best_us(fn, n: int, repeats: int) -> tuple[float, float]:
    """(best CPU us per call, best wall us per call) over repeats of fn(n)."""
    cpu, wall = [], []
    for _ in range(repeats):
        c0, w0 = time.process_time(), time.perf_counter()
        fn(n)
        cpu.append((time.process_time() - c0) / n * 1e6)
        wall.append((time.perf_counter() - w0) / n * 1e6)
    return min(cpu), min(wall)


def wind_case(params: WindParams):
    def run(n: int) -> None:
        f = WindField(params, np.random.default_rng(1), DT_S)
        s = f.sample
        pos = np.array([0.0, 0.0, -100.0])
        for k in range(n):
            s(k * DT_S, pos, 100.0 - 0.001 * k % 5.0, 13.0)
    return run


def sensor_case(params: SensorParams, states: list[AircraftState]):
    def run(n: int) -> None:
        su = SensorSuite(params, np.random.default_rng(2), DT_S, origin_alt_m=20.0)
        m = su.measure
        for k in range(n):
            m(states[k], CALM)
    return run


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--steps", type=int, default=20_000)
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()
    n = a.steps
    states = cruise_states(n)
    gust = GustParams.from_deg(start_s=1.0, length_m=1e6, amplitude_mps=3.0, from_deg=180)
    cases = [
        ("wind: calm", wind_case(WindParams())),
        ("wind: 5 m/s log profile", wind_case(WindParams.from_deg(270, speed_mps=5.0, profile="log"))),
        ("wind: light Dryden + rotational", wind_case(WindParams.from_deg(270, speed_mps=5.0,
                                                                          turbulence="light"))),
        ("wind: moderate, log, 1 active gust", wind_case(WindParams.from_deg(
            270, speed_mps=5.0, profile="log", turbulence="moderate", gusts=(gust,)))),
        ("sensors: ideal (truth passthrough)", sensor_case(SensorParams.ideal(), states)),
        ("sensors: fcc", sensor_case(SensorParams.fcc(), states)),
    ]
    print(f"# {n} steps x {a.repeats} repeats, dt = {DT_S} s, load average {os.getloadavg()[0]:.2f}")
    print(f"| case | CPU us/step | wall us/step | share of {BUDGET_US:.0f} us budget |")
    print("|---|---:|---:|---:|")
    rows = {}
    for name, fn in cases:
        cpu, wall = best_us(fn, n, a.repeats)
        rows[name] = cpu
        print(f"| {name} | {cpu:.2f} | {wall:.2f} | {100 * cpu / BUDGET_US:.0f} % |")
    both = rows["wind: light Dryden + rotational"] + rows["sensors: fcc"]
    print(f"| light wind + fcc sensors (sum) | {both:.2f} | | {100 * both / BUDGET_US:.0f} % |")


if __name__ == "__main__":
    main()
