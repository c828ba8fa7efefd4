"""Wind-blind against wind-aware plans, flown on JSBSim in an 8 m/s mean wind (no turbulence).

For maps I and II and winds from four directions, each planner.wind mode (none, radius,
trochoid; bank budget planner.wind_bank_deg) plans and flies the scenario closed loop. Prints the
bank the plan needs at its worst point in the wind (geometry), the flown bank_saturation_frac and
max |roll cmd| against the guidance bank limit, XTE max, clearance and goal; writes
benchmarks/results/wind_planning.json.

    python benchmarks/wind_planning.py [--wind-mps 8]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

# this folder holds benchmarks/planner.py, which would shadow the planner package
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]

import numpy as np  # noqa: E402

from skyscout.planner.wind import plan_bank_profile  # noqa: E402
from skyscout.sim.config.scenario import SCENARIO_DIR, load_scenario  # noqa: E402
from skyscout.sim.flight.fly import fly_scenario  # noqa: E402

MAPS = ("map1-heading0", "map2-heading30")
FROM_DEG = (0.0, 90.0, 180.0, 270.0)
MODES = ("none", "radius", "trochoid")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--wind-mps", type=float, default=8.0)
    args = ap.parse_args()
    rows = []
    for name in MAPS:
        base = load_scenario(SCENARIO_DIR / f"{name}.yaml")
        for frm in FROM_DEG:
            for mode in MODES:
                sc = base.with_overrides({"wind": {"speed_mps": args.wind_mps, "from_deg": frm, "turbulence": "none"},
                                          "planner": {"wind_aware": mode}, "duration_s": 220.0, "plant": "jsbsim"})
                r = fly_scenario(sc)
                m = r.metrics
                wp = sc.wind_plan()
                need = (float(np.degrees(plan_bank_profile(r.plan.segments, sc.spec.start.airspeed_mps, wp.wind_ne_mps,
                                                            math.radians(0.2)).max())) if r.plan is not None
                        and r.plan.status == "ok" else None)
                tr = r.trajectory
                roll = tr["roll_cmd_rad"] if len(tr) else np.zeros(1)
                # on the plan, not the goal loiter
                on = (tr["segment_index"] >= 0) if len(tr) else np.zeros(1, dtype=bool)
                lim = sc.guidance_params().bank_limit_rad
                sat_plan = float(np.mean(np.abs(roll[on]) >= lim * (1 - 1e-6))) if on.any() else None
                roll_plan = float(np.degrees(np.max(np.abs(roll[on])))) if on.any() else None
                rows.append({
                    "map": name, "wind_from_deg": frm, "mode": mode, "status": m["status"],
                    "reached_goal": m["reached_goal"], "plan_length_m": m.get("plan_length_m"),
                    "plan_bank_need_max_deg": need, "bank_saturation_frac": m["bank_saturation_frac"],
                    "roll_cmd_max_deg": float(np.degrees(np.nanmax(np.abs(roll)))),
                    "plan_bank_saturation_frac": sat_plan, "plan_roll_cmd_max_deg": roll_plan,
                    "xte_max_m": m["xte_max_m"], "min_clearance_m": m["min_clearance_m"],
                })
    limit = math.degrees(base.guidance_params().bank_limit_rad)
    print(f"{args.wind_mps:g} m/s mean wind, no turbulence, JSBSim; guidance bank limit {limit:.0f} deg; "
          f"wind-aware bank budget {base.spec.planner.wind_bank_deg:g} deg")
    print("on the plan = rows flying the plan; whole flight adds the goal loiter (mission 4's |R| 80 m circle,"
          " not wind-aware)")
    print("| map | wind from | mode | plan m | plan needs deg | on plan: bank sat frac | on plan: max roll cmd deg "
          "| whole flight: bank sat frac | whole: max roll cmd deg | XTE max m | clearance m | goal |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        f = lambda v, fmt: "n/a" if v is None else format(v, fmt)  # noqa: E731
        print(
            f"| {r['map']} | {r['wind_from_deg']:.0f} | {r['mode']} | {f(r['plan_length_m'], '.0f')} | "
            f"{f(r['plan_bank_need_max_deg'], '.1f')} | {f(r['plan_bank_saturation_frac'], '.3f')} | "
            f"{f(r['plan_roll_cmd_max_deg'], '.1f')} | {r['bank_saturation_frac']:.3f} | {r['roll_cmd_max_deg']:.1f} | "
            f"{f(r['xte_max_m'], '.1f')} | {f(r['min_clearance_m'], '.1f')} | {'yes' if r['reached_goal'] else 'NO'} |"
        )
    out = Path(__file__).resolve().parent / "results" / "wind_planning.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps({"wind_mps": args.wind_mps, "bank_limit_deg": limit, "rows": rows}, indent=2))


if __name__ == "__main__":
    main()
