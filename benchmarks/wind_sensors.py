"""Per-step cost of WindField.sample() and SensorSuite.measure() at the 50 Hz control step.

Prints a table in microseconds per call (best of several repeats of CPU time, so other load on
the machine inflates it less) and the share of the 60 us control-step budget (>= 300x real time).
With --jsbsim-compare S it also flies the JSBSim plant in a loiter at 100 m for S seconds with
JSBSim's own Milspec turbulence (light) and compares its statistics with sim/environment/wind.py's spec.
Run: python benchmarks/wind_sensors.py [--steps N] [--jsbsim-compare 3000]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

# Scripts in this folder are named like the packages (sim.py, gnc.py): keep the folder off the
# import path so `import gnc` / `import sim` find the packages.
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]

import numpy as np  # noqa: E402

from skyscout.gnc.state import AircraftState  # noqa: E402
from skyscout.sim.core.plant import CALM  # noqa: E402
from skyscout.sim.environment.sensors import SensorParams, SensorSuite  # noqa: E402
from skyscout.sim.environment.wind import GustParams, WindField, WindParams  # noqa: E402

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


def integral_scale_s(x: np.ndarray, dt_s: float) -> float:
    """Integral of the normalised autocorrelation up to its first zero crossing [s]."""
    x = x - x.mean()
    n = len(x)
    f = np.fft.rfft(x, 2 * n)
    m = min(n // 4, 20_000)
    r = np.fft.irfft(f * np.conj(f))[:m] / np.arange(n, n - m, -1)
    r = r / r[0]
    z = int(np.argmax(r < 0.0)) if (r < 0.0).any() else m
    return float(r[:z].sum() * dt_s)


def jsbsim_compare(duration_s: float) -> None:
    """JSBSim's Milspec turbulence (light, 100 m, 13 m/s loiter) against the MIL-F-8785C spec."""
    import skyscout.sim.flight.fly as fly
    from skyscout.sim.config.scenario import load_scenario
    from skyscout.sim.environment.wind import KT, dryden_low_altitude, sigma_p_radps
    from skyscout.sim.plants.jsbsim.plant import JsbsimPlant

    rows: list[tuple] = []

    class RecordingPlant(JsbsimPlant):
        def step(self, cmd, air, dt_s):
            s = super().step(cmd, air, dt_s)
            f = self.fdm
            rows.append((*self.total_wind_ned_mps(), f["atmosphere/p-turb-rad_sec"],
                         f["atmosphere/q-turb-rad_sec"], f["atmosphere/r-turb-rad_sec"], s.alt_m))
            return s

    root = Path(__file__).resolve().parents[1]
    sc = load_scenario(root / "scenarios" / "mission3-loiter-r100.yaml").with_overrides(
        {"duration_s": duration_s, "wind": {"turbulence": "light", "model": "jsbsim"}})
    make = fly.make_plant
    # the scenario's own plant, with its turbulence settings, recording JSBSim's total wind
    fly.make_plant = lambda name, scen, seed: RecordingPlant(
        builtin_turbulence=make(name, scen, seed).builtin_turbulence)
    try:
        fly.fly_scenario(sc, plant="jsbsim", seed=1)
    finally:
        fly.make_plant = make
    x = np.asarray(rows)
    s = dryden_low_altitude(100.0, 15 * KT)
    V = sc.spec.start.airspeed_mps
    # integral time scales of the Dryden forms: L_u / V (longitudinal), L / 2V (transverse)
    theory = ((s.sigma_u_mps, s.L_u_m / V), (s.sigma_v_mps, s.L_v_m / (2 * V)),
              (s.sigma_w_mps, s.L_w_m / (2 * V)))
    print(f"\n# JSBSim Milspec (light) vs MIL-F-8785C, {duration_s:.0f} s loiter at "
          f"{x[:, 6].min():.0f}..{x[:, 6].max():.0f} m, {V} m/s")
    print("| channel | spec sigma | JSBSim sigma | spec integral scale s | JSBSim integral scale s |")
    print("|---|---:|---:|---:|---:|")
    for j, (name, (sig, T)) in enumerate(zip(("north (u)", "east (v)", "down (w)"), theory)):
        T_jsb = integral_scale_s(x[:, j], DT_S)
        print(f"| {name} | {sig:.3f} | {x[:, j].std():.3f} | {T:.2f} | {T_jsb:.2f} |")
    sp = sigma_p_radps(s.sigma_w_mps, s.L_w_m, 1.7)
    pqr = ", ".join(f"{x[:, j].std():.3f}" for j in (3, 4, 5))
    print(f"| p, q, r [rad/s] | p {sp:.3f} | {pqr} | | |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--steps", type=int, default=20_000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--jsbsim-compare", type=float, default=0.0, metavar="SECONDS")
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
    if a.jsbsim_compare > 0:
        jsbsim_compare(a.jsbsim_compare)


if __name__ == "__main__":
    main()
