"""Replanning time with a pop-up zone on the path, on the shipped maps I and II.

For aircraft positions every 40 m along the planned path (from 40 m to 320 m short of the goal), a
50 m circle appears on the plan 250 m ahead (the on_path threat of scenarios/map1-popup.yaml) and
planner.replan.replan decides, with the scenario's planner settings and the default budget.
Prints a table (p50 / p95 / max replan wall time, actions) and writes benchmarks/results/replan.json.

    python benchmarks/replan.py [--repeats N]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

# this folder holds benchmarks/planner.py, which would shadow the planner package
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]

import numpy as np  # noqa: E402

from skyscout.planner.map import CircleZone, NoFlyMap  # noqa: E402
from skyscout.planner.path import sample_path  # noqa: E402
from skyscout.planner.replan import ReplanParams, commit_point, replan  # noqa: E402
from skyscout.sim.config.scenario import SCENARIO_DIR, load_scenario  # noqa: E402
from skyscout.sim.flight.planning import plan_scenario  # noqa: E402

MAPS = ("map1-heading0", "map2-heading30")
STEP_M = 40.0
AHEAD_M = 250.0
RADIUS_M = 50.0


def cases(name: str):
    """(scenario, plan, [(seg_index, pos_ne_m, world with the pop-up zone)])."""
    sc = load_scenario(SCENARIO_DIR / f"{name}.yaml")
    base = plan_scenario(sc)
    world = sc.world()
    cum = np.cumsum([s.length_m for s in base.segments])
    pts, _ = sample_path(base.segments, 1.0)
    out = []
    for s in np.arange(STEP_M, base.length_m - 320.0, STEP_M):
        k = int(np.searchsorted(cum, s))
        pos = pts[int(round(s))]
        c = commit_point(base.segments, k, pos, AHEAD_M)
        zone = CircleZone(c.pose.pos_ne_m.copy(), RADIUS_M)
        out.append((k, pos, NoFlyMap(world.extent_ne_m, world.zones + (zone,))))
    return sc, base, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    rp = ReplanParams()
    rows, doc = [], {"machine": platform.processor() or platform.machine(), "budget_s": rp.budget_s, "maps": {}}
    all_t, all_u = [], []
    for name in MAPS:
        sc, base, cs = cases(name)
        params = sc.planner_params()
        times, cpu, acts = [], [], {}
        for _ in range(args.repeats):
            for k, pos, world in cs:
                c0 = time.process_time()
                d = replan(world, base.segments, k, pos, sc.spec.start.airspeed_mps, sc.goal_ne_m(),
                           sc.goal_heading_rad(), params, rp)
                cpu.append(time.process_time() - c0)
                times.append(d.elapsed_s)
                acts[d.action] = acts.get(d.action, 0) + 1
        t, u = np.array(times), np.array(cpu)
        all_t.extend(times)
        all_u.extend(cpu)
        doc["maps"][name] = {"cases": len(cs), "repeats": args.repeats, "p50_s": float(np.percentile(t, 50)),
                             "p95_s": float(np.percentile(t, 95)), "max_s": float(t.max()), "actions": acts,
                             "cpu_p50_s": float(np.percentile(u, 50)), "cpu_max_s": float(u.max())}
        rows.append((name, len(cs) * args.repeats, np.percentile(t, 50), np.percentile(t, 95), t.max(), acts,
                     np.percentile(u, 50), u.max()))
    t, u = np.array(all_t), np.array(all_u)
    doc["all"] = {"p50_s": float(np.percentile(t, 50)), "max_s": float(t.max()),
                  "cpu_p50_s": float(np.percentile(u, 50)), "cpu_max_s": float(u.max())}
    doc["load_avg_1min"] = os.getloadavg()[0]
    print(f"replan with a {RADIUS_M:g} m pop-up zone {AHEAD_M:g} m ahead on the path; budget {rp.budget_s * 1e3:g} ms")
    print(f"wall time (what the budget limits) and this process's CPU time; 1-min load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs (a load above the CPU count stretches wall time)")
    print("| map | replans | wall p50 ms | wall p95 ms | wall max ms | CPU p50 ms | CPU max ms | actions |")
    print("|---|---|---|---|---|---|---|---|")
    for name, n, p50, p95, mx, acts, c50, cmx in rows:
        print(
            f"| {name} | {n} | {p50 * 1e3:.1f} | {p95 * 1e3:.1f} | {mx * 1e3:.1f} | {c50 * 1e3:.1f} | "
            f"{cmx * 1e3:.1f} | "
            + ", ".join(f"{a} {c}" for a, c in sorted(acts.items()))
            + " |"
        )
    print(
        f"| all | {len(t)} | {np.percentile(t, 50) * 1e3:.1f} | {np.percentile(t, 95) * 1e3:.1f} | {t.max() * 1e3:.1f} "
        f"| {np.percentile(u, 50) * 1e3:.1f} | {u.max() * 1e3:.1f} | |"
    )
    print("targets (issue 19): p50 <= 5 ms, max <= 50 ms (issue 8: p50 <= 20 ms, max <= 100 ms)")
    out = Path(__file__).resolve().parent / "results" / "replan.json"
    out.parent.mkdir(exist_ok=True)
    doc["written_at_unix_s"] = time.time()
    out.write_text(json.dumps(doc, indent=2))


if __name__ == "__main__":
    main()
