"""Regenerate the pinned reference traces (tests/reference/*.csv).

    python tests/reference/regenerate.py

Run it only when a change is meant to change the flown trajectories, and say why in the commit:
the traces pin the closed loop (plant, wind, sensors, FCC) against silent regressions.
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != HERE]

import numpy as np  # noqa: E402

from skyscout.sim.flight.fly import fly_scenario  # noqa: E402
from skyscout.sim.config.scenario import load_scenario  # noqa: E402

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


def main() -> None:
    for name, scenario, plant, overrides in CASES:
        data = trace(scenario, plant, overrides)
        np.savetxt(HERE / f"{name}.csv", data, delimiter=",", header=",".join(CHANNELS), comments="", fmt="%.12g")
        print(f"{name}: {len(data)} rows")


if __name__ == "__main__":
    main()
