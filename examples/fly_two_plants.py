"""Fly thesis map II on both plants and compare them: the Python API in a few lines.

    python examples/fly_two_plants.py [SCENARIO]   (default map2-heading30, a shipped scenario)

Plans the scenario once, flies it on the JSBSim Skyscout and on the identified linear surrogate
with the same seed, and prints the cross-track error and clearance of each.
"""

from __future__ import annotations

import sys

import skyscout


def main(name: str = "map2-heading30") -> dict[str, dict]:
    sc = skyscout.load_scenario(name, overrides={"wind": {"speed_mps": 4.0, "from_deg": 225, "turbulence": "light"}})
    plan = skyscout.plan(sc)
    print(f"{sc.name}: plan {plan.status}, {plan.length_m:.0f} m in {len(plan.segments)} segments")
    metrics = {}
    for plant in ("jsbsim", "linear"):
        result = skyscout.fly(sc, plant=plant, seed=1)
        m = metrics[plant] = result.metrics
        print(f"  {plant:6s}: {m['status']}, XTE rms {m['xte_rms_m']:.2f} m, max {m['xte_max_m']:.2f} m, "
              f"clearance {m['min_clearance_m']:.1f} m, {m['flight_time_s']:.0f} s flown at "
              f"{m['realtime_factor']:.0f}x real time, bands {'held' if result.passed else 'FAILED'}")
        for line in result.failures:  # the scenario's expect: bands were written for calm air
            print(f"          {line}")
    return metrics


if __name__ == "__main__":
    main(*sys.argv[1:2])
