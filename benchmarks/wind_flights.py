"""Path following in wind, turbulence and sensor noise (issue 5) and the linear surrogate against
JSBSim in calm air (issue 4): flies the shipped scenarios and prints the two tables.

Issue 5: maps I and II (mission 4) x 8 mean-wind directions (5 m/s, from 0, 45, ... 315 deg) x
{light, moderate} Dryden turbulence, fcc sensors, JSBSim plant, duration 200 s, seeds as given,
with the FCC told the fcc GPS latency (guidance.gps_latency_s 0.1 s, the receiver's figure).
Targets (light): XTE RMS <= 3 m, max <= 8 m, no zone entered, goal reached. The column "max
t>=10 s" leaves out the start, where JSBSim meets the mean wind as a step (it is trimmed in still
air; the linear plant starts trimmed in the wind).
Issue 4: the calm shipped scenarios of missions 1-4 on both plants; the linear surrogate's figures
should be within 20 % of JSBSim's: mission 1 bank error 5 s after the step, mission 2 XTE after
capture (t >= 45 s, as its scenario bands), mission 3 radius error, mission 4 XTE RMS / max; the
surrogate flies its default physical sideslip row, with the thesis's identified row beside it.
Run: python benchmarks/wind_flights.py [--seeds 0 1 2] [--workers 2] [--only wind|surrogate]
"""

from __future__ import annotations

import argparse
import math
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

# keep this folder off the import path (benchmarks/gnc.py, sim.py shadow the packages)
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]

ROOT = Path(__file__).resolve().parent.parent
MAPS = (("I", "map1-heading0.yaml"), ("II", "map2-heading30.yaml"))
DIRECTIONS_DEG = (0, 45, 90, 135, 180, 225, 270, 315)
WIND_MPS = 5.0
DURATION_S = 200.0
GPS_LATENCY_S = 0.1  # sim.environment.sensors.SensorParams.fcc(): the GPS fix arrives 0.1 s after its time of validity
CAPTURE_S = 45.0  # mission 2: "after capture", as the mission-2 scenarios' bands
SURROGATE = ("mission1-bank-hold.yaml", "mission2-line-heading0.yaml", "mission2-line-heading90.yaml",
             "mission2-line-heading225.yaml", "mission3-loiter-r100.yaml", "map1-heading0.yaml", "map1-heading45.yaml",
             "map1-heading90.yaml", "map2-heading30.yaml")


def wind_case(args: tuple) -> dict:
    map_file, from_deg, turbulence, seed, extra = args
    from skyscout.sim.config.scenario import load_scenario
    from skyscout.sim.flight.fly import fly_scenario

    sc = load_scenario(ROOT / "scenarios" / map_file).with_overrides({
        "wind": {"speed_mps": WIND_MPS, "from_deg": from_deg, "turbulence": turbulence},
        "sensors": {"profile": "fcc"}, "guidance": {"gps_latency_s": GPS_LATENCY_S}, "duration_s": DURATION_S,
        **extra})
    r = fly_scenario(sc, plant="jsbsim", seed=seed)
    m = dict(r.metrics)
    tr = r.trajectory
    late = (tr["t_s"] >= 10.0) & (tr["segment_index"] >= 0)
    m["xte_max_after_10s_m"] = _path_xte_max(r, late)
    return m


def _path_xte_max(r, mask) -> float | None:
    """Largest |truth cross-track| [m] against the plan's segment being flown, over mask."""
    import numpy as np

    from skyscout.gnc import guidance

    if r.plan is None or not mask.any():
        return None
    path = guidance.compile_path(r.plan.segments)
    tr = r.trajectory
    seg = tr["segment_index"][mask].astype(int)
    pn, pe = tr["pos_n_m"][mask], tr["pos_e_m"][mask]
    return float(np.max([abs(guidance.cross_track(path[i], a, b)) for i, a, b in zip(seg, pn, pe)]))


def surrogate_case(args: tuple) -> tuple[tuple, tuple, tuple]:
    """Figures of JSBSim, the default surrogate (physical sideslip row) and the surrogate with the
    thesis's identified sideslip row (sim/plants/linear/plant.py docstring), for one calm flight."""
    from skyscout.sim.config.scenario import load_scenario
    from skyscout.sim.flight import fly
    from skyscout.sim.plants.linear.plant import LinearPlant

    (name,) = args
    sc = load_scenario(ROOT / "scenarios" / name)
    figs = [_figures(fly.fly_scenario(sc, plant=p)) for p in ("jsbsim", "linear")]
    make = fly.make_plant
    fly.make_plant = lambda *_: LinearPlant(sideslip_row="identified")  # this worker process only
    try:
        figs.append(_figures(fly.fly_scenario(sc, plant="linear")))
    finally:
        fly.make_plant = make
    return tuple(figs)


def _figures(r) -> tuple[str, float, float | None]:
    """(what, figure 1, figure 2) compared between the plants for one calm flight."""
    import numpy as np

    m, tr = r.metrics, r.trajectory
    mission = r.scenario.spec.mission.number
    if mission == 1:
        return "bank err 5 s after, deg", m["bank_err_after_5s_max_deg"], None
    if mission == 2:  # ideal sensors in calm air: the FCC's xte is the truth
        x = tr["xte_m"]
        after = x[tr["t_s"] >= CAPTURE_S]
        return "XTE rms (capture incl.) / max after capture, m", float(np.sqrt(np.mean(x * x))), float(
            np.max(np.abs(after)))
    if mission == 3:
        return "radius err rms, m", m["radius_err_rms_m"], None
    return "XTE rms / max, m", m["xte_rms_m"], m["xte_max_m"]


def _f(v, fmt=".2f") -> str:
    return "n/a" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:{fmt}}"


def wind_table(seeds, workers: int, extra: dict) -> bool:
    cases = [(f, d, t, s, extra) for t in ("light", "moderate") for _, f in MAPS for d in DIRECTIONS_DEG for s in seeds]
    names = dict((f, n) for n, f in MAPS)
    with ProcessPoolExecutor(workers) as ex:
        results = list(ex.map(wind_case, cases))
    print(f"Issue 5: mission 4, JSBSim, fcc sensors, {WIND_MPS:g} m/s mean wind, {DURATION_S:g} s")
    print("| map | from deg | turbulence | seed | XTE RMS m | XTE max m | max t>=10 s m | min clearance m | goal "
          "| status | target |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    ok_light = True
    worst = {}
    for (f, d, t, s, _), m in zip(cases, results):
        held = (m["status"] == "ok" and m["reached_goal"] and m["xte_rms_m"] is not None and m["xte_rms_m"] <= 3.0
                and m["xte_max_m"] <= 8.0 and m["min_clearance_m"] >= 0.0)
        if t == "light":
            ok_light &= held
        w = worst.setdefault(t, [0.0, 0.0, 0, 0])
        w[0] = max(w[0], m["xte_rms_m"] or math.inf)
        w[1] = max(w[1], m["xte_max_m"] or math.inf)
        w[2] += held
        w[3] += 1
        print(f"| {names[f]} | {d} | {t} | {s} | {_f(m['xte_rms_m'])} | {_f(m['xte_max_m'])} | "
              f"{_f(m['xte_max_after_10s_m'])} | "
              f"{_f(m['min_clearance_m'], '.1f')} | {'yes' if m['reached_goal'] else 'no'} | {m['status']} | "
              f"{'held' if held else 'MISSED'} |")
    for t, (r, x, n_ok, n) in worst.items():
        print(f"{t}: worst XTE RMS {r:.2f} m, worst max {x:.2f} m, target held in {n_ok}/{n} runs")
    return ok_light


def surrogate_table(workers: int) -> None:
    with ProcessPoolExecutor(workers) as ex:
        results = list(ex.map(surrogate_case, [(n,) for n in SURROGATE]))
    print("Issue 4: calm shipped scenarios, linear surrogate against JSBSim (linear: the default physical "
          "sideslip row; identified: the thesis's row)")
    print("| scenario | figure | JSBSim | linear | ratio | within 20 % | linear identified | ratio identified |")
    print("|---|---|---|---|---|---|---|---|")

    def vals(f):
        return " / ".join(_f(v, ".3f") for v in f[1:] if v is not None)

    def ratios(fj, fl):
        return [b / a if a else math.nan for a, b in zip(fj[1:], fl[1:]) if a is not None]

    for name, (fj, fl, fi) in zip(SURROGATE, results):
        r, ri = ratios(fj, fl), ratios(fj, fi)
        ok = all(abs(x - 1.0) <= 0.2 for x in r)
        print(f"| {name[:-5]} | {fj[0]} | {vals(fj)} | {vals(fl)} | {' / '.join(_f(x) for x in r)} | "
              f"{'yes' if ok else 'no'} | {vals(fi)} | {' / '.join(_f(x) for x in ri)} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--only", choices=("wind", "surrogate"))
    args = ap.parse_args()
    if args.only != "surrogate":
        wind_table(args.seeds, args.workers, {})
    if args.only != "wind":
        surrogate_table(args.workers)


if __name__ == "__main__":
    main()
