"""Regenerate the pinned reference traces (tests/reference/NAME.csv) and their bands (NAME.band.csv).

    python tests/reference/regenerate.py           # traces and bands
    python tests/reference/regenerate.py --bands   # the bands only (the traces stay as pinned)
    python tests/reference/regenerate.py --case map1_jsbsim_light_wind   # that trace (and band) only

Run it only when a change is meant to change the flown trajectories, and say why in the commit:
the traces pin the closed loop (plant, wind, sensors, FCC) against silent regressions.

Why bands: the same code on another CPU (another libm, another numba target) differs in the last
bits of some intermediate values, and a closed loop in turbulence carries such differences along
the flight. The band of each value is how far a 1-ulp change of the initial state drifts by then
(the running maximum over PERTURBATIONS of |perturbed - nominal|), times BAND_FACTOR, and never
below the rounding of the CSV's 12 significant digits. On one machine the trace is bit-identical
from run to run; test_reference_traces.py checks that separately.
"""

from __future__ import annotations

import copy
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != HERE]

import numpy as np  # noqa: E402

from skyscout.sim.config.scenario import load_scenario  # noqa: E402
from skyscout.sim.flight.fly import fly_scenario  # noqa: E402

CHANNELS = ("t_s", "pos_n_m", "pos_e_m", "alt_m", "roll_rad", "pitch_rad", "heading_rad", "airspeed_mps",
            "aileron_rad", "elevator_rad", "rudder_rad", "throttle_norm", "xte_m")
# (trace name, scenario, plant, overrides): short flights, every 10th row (5 Hz)
CASES = (
    ("map1_jsbsim_light_wind", "map1-heading0.yaml", "jsbsim",
     {"duration_s": 30.0, "wind": {"speed_mps": 5.0, "from_deg": 270, "turbulence": "light"},
      "sensors": {"profile": "fcc"}, "seed": 7}),
    ("mission3_linear", "mission3-loiter-r100.yaml", "linear", {"duration_s": 30.0}),
)


def trace(scenario: str, plant: str, overrides: dict) -> np.ndarray:
    sc = load_scenario(ROOT / "scenarios" / scenario).with_overrides(overrides)
    traj = fly_scenario(sc, plant=plant).trajectory
    return np.column_stack([traj[c] for c in CHANNELS])[::10]


# the start-state entries nudged by one ulp up and down: position (north, east), height, heading, airspeed
PERTURBATIONS = (("pos_ne_m", 0), ("pos_ne_m", 1), ("alt_m", None), ("heading_deg", None), ("airspeed_mps", None))
# a 1-ulp start perturbation is one sample of the last-bit differences another CPU makes at every
# step; 10x its drift covers the measured cross-host difference (an AMD EPYC against the machine
# that pinned map1_jsbsim_light_wind: 4.6e-9 rad of roll where the drift is 1.3e-8) with room
BAND_FACTOR = 10.0
CSV_RTOL, CSV_ATOL = 1e-11, 1e-12  # the CSV keeps 12 significant digits


def perturbed(scenario: str, overrides: dict) -> list[dict]:
    """The overrides of every 1-ulp perturbation of the scenario's start state."""
    start = load_scenario(ROOT / "scenarios" / scenario).spec.start
    out = []
    for key, index in PERTURBATIONS:
        for direction in (np.inf, -np.inf):
            o = copy.deepcopy(overrides)
            if index is None:
                o.setdefault("start", {})[key] = float(np.nextafter(getattr(start, key), direction))
            else:
                pos = [float(v) for v in start.pos_ne_m]
                pos[index] = float(np.nextafter(pos[index], direction))
                o.setdefault("start", {})[key] = pos
            out.append(o)
    return out


def band(scenario: str, plant: str, overrides: dict, nominal: np.ndarray) -> np.ndarray:
    """The allowed |value - reference| of every row and channel (see the module docstring)."""
    drift = np.zeros_like(nominal)
    for o in perturbed(scenario, overrides):
        drift = np.maximum(drift, np.abs(trace(scenario, plant, o) - nominal))
    drift = np.maximum.accumulate(drift, axis=0)
    return np.maximum(BAND_FACTOR * drift, CSV_RTOL * np.abs(nominal) + CSV_ATOL)


def _save(path: Path, data: np.ndarray) -> None:
    np.savetxt(path, data, delimiter=",", header=",".join(CHANNELS), comments="", fmt="%.12g")


def main(argv: list[str]) -> None:
    only = {argv[i + 1] for i, a in enumerate(argv[:-1]) if a == "--case"}
    unknown = only - {c[0] for c in CASES}
    if unknown:
        raise SystemExit(f"--case: no reference trace named {', '.join(sorted(unknown))} "
                         f"(the traces: {', '.join(c[0] for c in CASES)})")
    for name, scenario, plant, overrides in CASES:
        if only and name not in only:
            continue
        data = trace(scenario, plant, overrides)
        if "--bands" not in argv:
            _save(HERE / f"{name}.csv", data)
        _save(HERE / f"{name}.band.csv", band(scenario, plant, overrides, data))
        print(f"{name}: {len(data)} rows")


if __name__ == "__main__":
    main(sys.argv[1:])
