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
Issue 16: the same wind table with the altitude error after capture (|h - target| from t >= 10 s)
and issue 16's targets (moderate turbulence too: |h err| <= 8 m, XTE RMS <= 3 m, max <= 8 m, no
zone, goal); "nav err RMS" is the navigation estimate's horizontal error from the truth (the GPS's
2.5 m CEP Gauss-Markov error, 60 s correlation): the XTE columns are the truth's, so a seed whose
GPS error alone is above 3 m RMS misses the XTE target whatever the autopilot does ("FCC XTE
RMS" is the cross-track error against the FCC's own estimate, what the autopilot controls, and the
summary counts the flights that hold every target but the truth's XTE RMS); plus 16
seeded random maps (planner.map.random_map, 6 zones; wind direction drawn per map) in moderate
turbulence (--random-maps N); the turns table: mission 1's turn rate against g tan(phi)/V and
mission 3's radius error RMS, on both plants (--only turns).
--override JSON deep-merges into every scenario (e.g. '{"autopilot": {"longitudinal": "thesis"}}');
--before flies issue 16's baseline: the thesis's rudder and pitch laws (the coordinated-turn
terms 0) and no IMU bias walk.
Run: python benchmarks/wind_flights.py [--seeds 0 1 2] [--workers 2] [--only wind|surrogate|turns|random]
     [--random-maps 16] [--before] [--override JSON]
"""

from __future__ import annotations

import argparse
import json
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
ALT_CAPTURE_S = 10.0  # mission 4 starts at the target height: its error counts after the start transient
BEFORE = {"autopilot": {"yaw_kp_s": 0.0, "rudder_ff_m": 0.0, "beta_ff_m": 0.0, "elevator_ff_m": 0.0},
          "sensors": {"gyro": {"bias_walk_radps2_rthz": 0.0}, "accel": {"bias_walk_mps3_rthz": 0.0}}}
RANDOM_MAP_FIRST_SEED = 1600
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
    return _wind_metrics(fly_scenario(sc, plant="jsbsim", seed=seed))


def _wind_metrics(r) -> dict:
    import numpy as np

    m = dict(r.metrics)
    tr = r.trajectory
    late = (tr["t_s"] >= 10.0) & (tr["segment_index"] >= 0)
    m["xte_max_after_10s_m"] = _path_xte_max(r, late)
    after = tr["t_s"] >= ALT_CAPTURE_S
    m["alt_err_max_m"] = float(np.max(np.abs(tr["alt_m"][after] - tr["alt_cmd_m"][after]))) if after.any() else None
    # the navigation estimate's horizontal error: the FCC can follow the path only as well as it knows where it is
    nav_err_m = np.hypot(tr["nav_pos_n_m"] - tr["pos_n_m"], tr["nav_pos_e_m"] - tr["pos_e_m"])
    m["nav_err_rms_m"] = float(np.sqrt(np.mean(nav_err_m ** 2)))
    # the cross-track error as the FCC sees it (against its own navigation estimate): what the
    # guidance and autopilot control, apart from the sensor's error
    on_path = tr["segment_index"] >= 0
    fcc_xte = tr["xte_m"][on_path]
    m["fcc_xte_rms_m"] = float(np.sqrt(np.nanmean(fcc_xte ** 2))) if on_path.any() else None
    return m


def random_map_case(args: tuple) -> dict:
    """Mission 4 on a seeded random map (6 zones, start and goal kept 150 m clear), moderate
    turbulence, wind direction drawn from the same seed."""
    import numpy as np

    from skyscout.planner.map import CircleZone, random_map
    from skyscout.sim.config.scenario import load_scenario, scenario_from_dict
    from skyscout.sim.flight.fly import fly_scenario

    map_seed, seed, extra = args
    rng = np.random.default_rng(map_seed)
    world = random_map(rng, n_zones=6, size_m=1000.0, keep_free=((100.0, 100.0), (900.0, 900.0)), keep_free_m=150.0)
    zones = []
    for i, z in enumerate(world.zones):
        if isinstance(z, CircleZone):
            zones.append({"name": f"z{i}", "circle": {"center_ne_m": [float(x) for x in z.center_ne_m],
                                                      "radius_m": float(z.radius_m)}})
        else:
            zones.append({"name": f"z{i}", "polygon_ne_m": [[float(a), float(b)] for a, b in z.vertices_ne_m]})
    from_deg = float(rng.uniform(0.0, 360.0))
    sc = load_scenario(ROOT / "scenarios" / "map1-heading0.yaml")
    raw = sc.raw()
    raw["map"]["no_fly"] = zones
    sc = scenario_from_dict(raw, f"random map {map_seed}")
    sc = sc.with_overrides({
        "wind": {"speed_mps": WIND_MPS, "from_deg": from_deg, "turbulence": "moderate"},
        "sensors": {"profile": "fcc"}, "guidance": {"gps_latency_s": GPS_LATENCY_S}, "duration_s": DURATION_S,
        **extra})
    m = _wind_metrics(fly_scenario(sc, plant="jsbsim", seed=seed))
    m["from_deg"] = from_deg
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


def _held(m: dict) -> bool:
    """Issue 16's targets for one flight (issue 5's for light turbulence, plus the altitude)."""
    return bool(m["status"] == "ok" and m["reached_goal"] and m["xte_rms_m"] is not None and m["xte_rms_m"] <= 3.0
                and m["xte_max_m"] <= 8.0 and m["min_clearance_m"] >= 0.0 and m["alt_err_max_m"] is not None
                and m["alt_err_max_m"] <= 8.0)


def _held_but_xte_rms(m: dict) -> bool:
    """Issue 16's targets with the truth's XTE RMS left out: what holds where the GPS's error alone
    is above the 3 m RMS target (the XTE max, altitude, zones and goal still count)."""
    return _held({**m, "xte_rms_m": 0.0}) if m["xte_rms_m"] is not None else False


def _row_and_tally(label: str, t: str, m: dict, worst: dict) -> str:
    held = _held(m)
    w = worst.setdefault(t, [0.0, 0.0, 0.0, 0, 0, 0.0, 0])
    w[0] = max(w[0], m["xte_rms_m"] or math.inf)
    w[1] = max(w[1], m["xte_max_m"] or math.inf)
    w[2] = max(w[2], m["alt_err_max_m"] if m["alt_err_max_m"] is not None else math.inf)
    w[3] += held
    w[4] += 1
    w[5] = max(w[5], m["fcc_xte_rms_m"] if m["fcc_xte_rms_m"] is not None else math.inf)
    w[6] += _held_but_xte_rms(m)
    return (f"| {label} | {t} | {_f(m['xte_rms_m'])} | {_f(m['xte_max_m'])} | {_f(m['xte_max_after_10s_m'])} | "
            f"{_f(m['alt_err_max_m'], '.1f')} | {_f(m['nav_err_rms_m'])} | {_f(m['fcc_xte_rms_m'])} | "
            f"{_f(m['min_clearance_m'], '.1f')} | "
            f"{'yes' if m['reached_goal'] else 'no'} | {m['status']} | {'held' if held else 'MISSED'} |")


_HEADER = ("| map / from deg / seed | turbulence | XTE RMS m | XTE max m | max t>=10 s m | alt err max m | "
           "nav err RMS m | FCC XTE RMS m | min clearance m | goal | status | target |\n"
           "|---|---|---|---|---|---|---|---|---|---|---|---|")


def _summary(worst: dict) -> None:
    for t, (r, x, a, n_ok, n, fr, n_ok_but_rms) in worst.items():
        print(f"{t}: worst XTE RMS {r:.2f} m, worst max {x:.2f} m, worst alt err {a:.1f} m, "
              f"targets held in {n_ok}/{n} runs; worst FCC XTE RMS {fr:.2f} m, "
              f"all but the truth's XTE RMS held in {n_ok_but_rms}/{n}")


def wind_table(seeds, workers: int, extra: dict) -> bool:
    cases = [(f, d, t, s, extra) for t in ("light", "moderate") for _, f in MAPS for d in DIRECTIONS_DEG for s in seeds]
    names = dict((f, n) for n, f in MAPS)
    with ProcessPoolExecutor(workers) as ex:
        results = list(ex.map(wind_case, cases))
    print(f"Issues 5 and 16: mission 4, JSBSim, fcc sensors, {WIND_MPS:g} m/s mean wind, {DURATION_S:g} s")
    print(_HEADER)
    ok_light = True
    worst = {}
    for (f, d, t, s, _), m in zip(cases, results):
        if t == "light":
            ok_light &= _held(m)
        print(_row_and_tally(f"{names[f]} / {d} / {s}", t, m, worst))
    _summary(worst)
    return ok_light


def random_table(n_maps: int, seeds, workers: int, extra: dict) -> None:
    cases = [(RANDOM_MAP_FIRST_SEED + i, s, extra) for i in range(n_maps) for s in seeds]
    with ProcessPoolExecutor(workers) as ex:
        results = list(ex.map(random_map_case, cases))
    print(f"Issue 16: mission 4 on {n_maps} seeded random maps (seeds {RANDOM_MAP_FIRST_SEED}..), JSBSim, fcc "
          f"sensors, {WIND_MPS:g} m/s mean wind, moderate turbulence")
    print(_HEADER)
    worst = {}
    for (ms, s, _), m in zip(cases, results):
        print(_row_and_tally(f"random {ms} / {m['from_deg']:.0f} / {s}", "moderate", m, worst))
    _summary(worst)


def turn_case(args: tuple) -> tuple:
    import numpy as np

    from skyscout.sim.config.scenario import load_scenario
    from skyscout.sim.flight.fly import fly_scenario

    name, plant, extra = args
    sc = load_scenario(ROOT / "scenarios" / name)
    if extra:
        sc = sc.with_overrides(extra)
    r = fly_scenario(sc, plant=plant)
    tr = r.trajectory
    if r.scenario.spec.mission.number == 1:
        m = tr["t_s"] >= 15.0
        rate = float(np.polyfit(tr["t_s"][m], np.unwrap(tr["heading_rad"][m]), 1)[0])
        ref = 9.80665 * math.tan(float(np.mean(tr["roll_rad"][m]))) / float(np.mean(tr["airspeed_mps"][m]))
        return math.degrees(rate), math.degrees(ref), float(np.degrees(np.mean(tr["beta_rad"][m])))
    return (r.metrics["radius_err_rms_m"],)


def turns_table(workers: int, extra: dict) -> None:
    names = ("mission1-bank-hold.yaml", "mission3-loiter-r100.yaml")
    cases = [(n, p, extra) for n in names for p in ("jsbsim", "linear")]
    with ProcessPoolExecutor(workers) as ex:
        results = list(ex.map(turn_case, cases))
    print("Issue 16: mission 1 turn rate against g tan(phi)/V (t >= 15 s; target within 3 %), mission 3 radius "
          "error RMS (target <= 1 m), calm, ideal sensors")
    print("| scenario | plant | figure | value | target |")
    print("|---|---|---|---|---|")
    for (n, p, _), res in zip(cases, results):
        if len(res) == 3:
            rate, ref, beta = res
            print(f"| {n[:-5]} | {p} | turn rate deg/s (g tan(phi)/V; beta deg) | {rate:.2f} ({ref:.2f}; "
                  f"{beta:+.2f}) = {100 * rate / ref:.1f} % | {'held' if abs(rate / ref - 1) <= 0.03 else 'MISSED'} |")
        else:
            print(f"| {n[:-5]} | {p} | radius err RMS m | {res[0]:.2f} | {'held' if res[0] <= 1.0 else 'MISSED'} |")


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
    ap.add_argument("--only", choices=("wind", "surrogate", "turns", "random"))
    ap.add_argument("--random-maps", type=int, default=16)
    ap.add_argument("--before", action="store_true", help="issue 16's baseline: thesis rudder/pitch laws, no bias walk")
    ap.add_argument("--override", type=json.loads, default={}, help="JSON deep-merged into every scenario")
    args = ap.parse_args()
    from skyscout.sim.config.scenario import deep_merge

    extra = deep_merge(BEFORE, args.override) if args.before else args.override
    if args.only in (None, "turns"):
        turns_table(args.workers, extra)
    if args.only in (None, "wind"):
        wind_table(args.seeds, args.workers, extra)
    if args.only in (None, "random"):
        random_table(args.random_maps, args.seeds, args.workers, extra)
    if args.only in (None, "surrogate"):
        surrogate_table(args.workers)


if __name__ == "__main__":
    main()
