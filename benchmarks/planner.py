"""Planner benchmark: plan time, expansions and length of the modified A* on seeded random maps
(and the shipped scenarios), against the exact Dubins length in free space and OMPL BIT*.

Run: python benchmarks/planner.py [--maps 50] [--bit-maps 60] [--bit-time 5] (BIT* takes ~6 min)
     python benchmarks/planner.py --profile 40   (where the time of small plans goes, phase by phase)
Prints a table and saves it to benchmarks/results/planner.json and planner.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np
from numba import njit

# this file is named like the package it measures: drop its own folder from the import path
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]

from skyscout.planner import geometry as geo  # noqa: E402
from skyscout.planner import kernels  # noqa: E402
from skyscout.planner.astar import plan  # noqa: E402
from skyscout.planner.map import CircleZone, Inflated, NoFlyMap, PolygonZone, random_map  # noqa: E402
from skyscout.planner.path import PlannerParams, Pose2D, sample_path  # noqa: E402
from skyscout.planner.standard import plan_standard  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"


def random_case(seed: int, params: PlannerParams, n_zones: int = 6):
    """(world, start, goal, goal_heading) for one seeded random 1 km x 1 km map."""
    rng = np.random.default_rng(seed)
    start = rng.uniform(60.0, 240.0, 2)
    goal = rng.uniform(760.0, 940.0, 2)
    world = random_map(rng, n_zones=n_zones, keep_free=(start, goal),
                       keep_free_m=params.margin_m + params.min_turn_radius_m)
    h0 = float(rng.uniform(-math.pi, math.pi))
    gh = float(rng.uniform(-math.pi, math.pi))
    return world, Pose2D(start, h0), goal, gh


def _wall_pieces(c, theta, gap_at_m, gap_m, thick_m, reach_m):
    """A straight wall through c (2,) [m] at angle theta [rad] (from north), reach_m each way (beyond the
    map edge), thick_m thick, with one gap of gap_m [m] centred gap_at_m along it from c: two polygons."""
    u = np.array([math.cos(theta), math.sin(theta)])
    n = np.array([-u[1], u[0]]) * (0.5 * thick_m)
    out = []
    for a, b in ((-reach_m, gap_at_m - 0.5 * gap_m), (gap_at_m + 0.5 * gap_m, reach_m)):
        p, q = c + a * u, c + b * u
        out.append(PolygonZone(np.array([p - n, q - n, q + n, p + n])))
    return out


def corridor_map(rng, start, goal, params: PlannerParams, size_m: float = 1000.0) -> NoFlyMap | None:
    """One or two walls across the map from edge to edge (crossing it), each with one gap of 1-3 turn
    radii (the raw opening; the inflated one is 2 margins narrower) at a random place inside the map,
    at random angles at least 30 deg off the start-goal line, between start and goal; and 0-2 small
    scattered zones. None when a wall comes within margin + R of the start or goal."""
    ext = np.array([[0.0, 0.0], [size_m, size_m]])
    keep = params.margin_m + params.min_turn_radius_m
    d = goal - start
    along = math.atan2(d[1], d[0])
    n_walls = int(rng.integers(1, 3))
    zones, lines = [], []
    for k in range(n_walls):
        c = start + d * (k + 1) / (n_walls + 1) + rng.uniform(-60.0, 60.0, 2)
        theta = along + rng.choice([-1.0, 1.0]) * rng.uniform(math.radians(30.0), math.radians(150.0))
        u = np.array([math.cos(theta), math.sin(theta)])
        for c0, u0 in lines:  # two walls do not cross within 150 m of the map (one region between them)
            den = u0[0] * u[1] - u0[1] * u[0]
            if abs(den) > 1e-9:
                t = ((c[0] - c0[0]) * u[1] - (c[1] - c0[1]) * u[0]) / den
                x = c0 + t * u0
                if np.all(x >= ext[0] - 150.0) and np.all(x <= ext[1] + 150.0):
                    return None
        lines.append((c, u))
        # the gap somewhere on the wall inside the map, 80 m or more from the edge
        ts = np.linspace(-1.5 * size_m, 1.5 * size_m, 601)
        pts = c + ts[:, None] * u
        inside = np.all((pts >= ext[0] + 80.0) & (pts <= ext[1] - 80.0), axis=1)
        if not inside.any():
            return None
        gap_at = float(rng.choice(ts[inside]))
        gap = float(rng.uniform(1.0, 3.0)) * params.min_turn_radius_m
        zones += _wall_pieces(c, theta, gap_at, gap, float(rng.uniform(20.0, 40.0)), 2.0 * size_m)
    for _ in range(int(rng.integers(0, 3))):
        zones.append(CircleZone(rng.uniform(0.15 * size_m, 0.85 * size_m, 2), float(rng.uniform(30.0, 70.0))))
    world = NoFlyMap(ext, tuple(zones))
    if world.problems() or np.min(world.clearance_m(np.array([start, goal]))) < keep:
        return None
    return world


def hard_case(seed: int, params: PlannerParams, size_m: float = 1000.0):
    """(world, start, goal, goal_heading or None, kind) of the harder family (issue 19): seed % 3 == 0 a
    corridor map (corridor_map), else 5-7 scattered zones (random_map); a goal heading when seed % 4 < 2;
    start and goal in opposite corners (which pair: random), the start heading uniform, drawn apart from
    the route."""
    rng = np.random.default_rng([19, seed])
    kind = "corridor" if seed % 3 == 0 else "scattered"
    flip = rng.integers(0, 2, 2)
    for _ in range(200):
        a, b = rng.uniform(60.0, 240.0, 2), rng.uniform(size_m - 240.0, size_m - 60.0, 2)
        start, goal = np.where(flip, size_m - a, a), np.where(flip, size_m - b, b)
        if kind == "corridor":
            world = corridor_map(rng, start, goal, params, size_m)
            if world is None:
                continue
        else:
            world = random_map(rng, n_zones=int(rng.integers(5, 8)), size_m=size_m, keep_free=(start, goal),
                               keep_free_m=params.margin_m + params.min_turn_radius_m)
        break
    h0 = float(rng.uniform(-math.pi, math.pi))
    gh = float(rng.uniform(-math.pi, math.pi)) if seed % 4 < 2 else None
    return world, Pose2D(start, h0), goal, gh, kind


def scenario_cases():
    """Shipped scenarios as (name, world, start, goal, goal_heading, params), when loadable."""
    out = []
    root = Path(__file__).resolve().parents[1] / "scenarios"
    try:
        from skyscout.sim.config.scenario import load_scenario  # the lead's loader, once it exists
    except Exception:
        return out
    for path in sorted(root.glob("*.yaml")):
        try:
            sc = load_scenario(path)
            if sc.goal_ne_m() is None:
                continue  # a mission without a planned path (bank hold, line, loiter)
            out.append((path.stem, sc.world(), sc.start_pose(), sc.goal_ne_m(), sc.goal_heading_rad(),
                        sc.planner_params()))
        except Exception as exc:  # a scenario without a plannable map is reported, not fatal
            print(f"skip {path.name}: {exc}", file=sys.stderr)
    return out


@njit(cache=False)  # not cached: this file also runs as a module of another name (runpy), and a cache
# entry written under one name does not load under the other
def _point_free(n_m, e_m, zones) -> bool:
    """The state validity BIT* gets: the point (north, east) [m] is clear of the inflated zones and inside
    the extent (the planner's own compiled free distance, ~9 us a call from Python: 25 x the numpy one, so
    BIT* samples ~25 x more in its time)."""
    return kernels.free_distance_point(n_m, e_m, 1.0, zones) >= 0.0


GOAL_HEADINGS_FREE = 72  # a free goal heading is given to BIT* as this many goal states (5 deg apart)


def bitstar_length(world: NoFlyMap, start: Pose2D, goal, goal_heading, params: PlannerParams, time_s: float, seed: int):
    """Length [m] of OMPL BIT*'s path on the same inflated zones after time_s [s] of its thread's CPU time
    (nan: none found), or None when ompl is missing. goal_heading None: the best of GOAL_HEADINGS_FREE goal
    states."""
    try:
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou
    except Exception:
        return None
    try:
        ou.setLogLevel(ou.LogLevel.LOG_WARN)
    except Exception:
        pass
    if not getattr(bitstar_length, "_seeded", False):  # OMPL accepts one seed per process
        try:
            ou.RNG.setSeed(seed)
        except Exception:
            pass
        bitstar_length._seeded = True
    zones = Inflated.build(world, params.margin_m).kernel_zones()
    space = ob.DubinsStateSpace(params.min_turn_radius_m, False)
    b = ob.RealVectorBounds(2)
    ext = world.extent_ne_m
    b.setLow(0, float(ext[0, 0]))
    b.setHigh(0, float(ext[1, 0]))
    b.setLow(1, float(ext[0, 1]))
    b.setHigh(1, float(ext[1, 1]))
    space.setBounds(b)
    ss = og.SimpleSetup(space)
    # OMPL SE2 (x, y, yaw) read as (north, east, heading): both are counter-clockwise from x.
    ss.setStateValidityChecker(lambda s: bool(_point_free(s.getX(), s.getY(), zones)))
    si = ss.getSpaceInformation()
    si.setStateValidityCheckingResolution(0.001)  # ~1.4 m on a 1 km map: BIT* may still graze
    st = space.allocState()
    st.setX(float(start.pos_ne_m[0]))
    st.setY(float(start.pos_ne_m[1]))
    st.setYaw(float(start.heading_rad))
    headings = [float(goal_heading)] if goal_heading is not None else [
        2.0 * math.pi * k / GOAL_HEADINGS_FREE - math.pi for k in range(GOAL_HEADINGS_FREE)]
    goals = ob.GoalStates(si)
    for h in headings:
        gl = space.allocState()
        gl.setX(float(goal[0]))
        gl.setY(float(goal[1]))
        gl.setYaw(h)
        goals.addState(gl)
    ss.setStartState(st)
    ss.setGoal(goals)
    ss.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
    ss.setPlanner(og.BITstar(si))
    # time_s of this thread's CPU, not of the wall: on a shared machine BIT* gets the same work done
    # whatever the load (BIT* runs in the calling thread)
    c0 = time.thread_time()
    ss.solve(ob.PlannerTerminationCondition(lambda: time.thread_time() - c0 > time_s))
    if not ss.haveExactSolutionPath():
        return float("nan")
    return float(ss.getSolutionPath().length())


class _PhaseTimer:
    """Exclusive thread-CPU time [s] per phase of a plan: named planner functions are wrapped for the
    duration (with), a phase's time excludes the wrapped phases it calls, and calls made inside an
    absorbing phase (endpoint_problems' own compiled free-distance call) are its own."""

    def __init__(self):
        self.acc, self._stack, self._undo = {}, [], []

    def wrap(self, owner, name, label, absorb=False, static=False):
        if not hasattr(owner, name):
            return  # a planner without this function (an older one): not timed apart
        f = owner.__dict__[name] if isinstance(owner, type) else getattr(owner, name)
        inner = f.__func__ if static else f

        def timed(*a, **k):
            if self._stack and self._stack[-1][2]:
                return inner(*a, **k)  # inside an absorbing phase
            frame = [time.thread_time(), 0.0, absorb]
            self._stack.append(frame)
            try:
                return inner(*a, **k)
            finally:
                self._stack.pop()
                incl = time.thread_time() - frame[0]
                self.acc[label] = self.acc.get(label, 0.0) + incl - frame[1]
                if self._stack:
                    self._stack[-1][1] += incl
        setattr(owner, name, staticmethod(timed) if static else timed)
        self._undo.append((owner, name, f))

    def __enter__(self):
        from skyscout.planner import astar, path
        from skyscout.planner import map as pmap
        self.wrap(astar, "_setup", "set-up: the rest (lattice frame, checker)")
        self.wrap(pmap.NoFlyMap, "problems", "set-up: map validation")
        self.wrap(path.PlannerParams, "problems", "set-up: map validation")
        self.wrap(astar, "endpoint_problems", "set-up: start and goal checks", absorb=True)
        self.wrap(pmap.Inflated, "build", "set-up: map inflation", static=True)
        self.wrap(pmap.Inflated, "kernel_zones", "set-up: map inflation")
        self.wrap(astar, "start_lattice", "set-up: lattice free field")
        self.wrap(astar, "lattice_points", "set-up: lattice free field")
        self.wrap(kernels, "free_field", "set-up: lattice free field")
        self.wrap(astar, "grid_distance_to_goal", "grid distance to the goal (both searches)")
        self.wrap(astar, "_offset_arrays", "successor tables")
        self.wrap(astar, "_heuristic", "start heuristic, start words, waypoint h")
        self.wrap(astar, "_word_pieces", "start heuristic, start words, waypoint h")
        self.wrap(kernels, "search", "search kernels (both searches, dispatch included)")
        self.wrap(astar, "_corridor", "second search: corridor of the first route")
        self.wrap(astar, "shortcut", "shortcut pass")
        self.wrap(astar, "_finish", "waypoints and result (_finish)")
        return self

    def __exit__(self, *exc):
        for owner, name, f in reversed(self._undo):
            setattr(owner, name, f)
        return False


def fixed_cost_profile(runs: int) -> str:
    """Where the time of small plans goes: thread-CPU medians per phase over `runs` plans of each case,
    with the plan document's wall plan_time_s, from a parsed scenario to the plan document."""
    from skyscout.sim.config.scenario import load_scenario
    from skyscout.sim.flight.mission_export import plan_document
    from skyscout.sim.flight.planning import plan_scenario
    root = Path(__file__).resolve().parents[1] / "scenarios"
    near = NoFlyMap(np.array([[0.0, 0.0], [1000.0, 1000.0]]), (CircleZone(np.array([500.0, 150.0]), 50.0),))
    p_near = PlannerParams(max_expansions=10_000)
    cases = [("near-empty map, direct Dubins", None,
              lambda: plan(near, Pose2D(np.array([100.0, 100.0]), 0.5), np.array([900.0, 900.0]), 0.0, p_near))]
    for name in ("map1-heading0", "map2-heading30"):
        sc = load_scenario(root / f"{name}.yaml")
        cases.append((f"{name} (plan_scenario)", sc, lambda sc=sc: plan_scenario(sc)))
        one = sc.planner_params(max_expansions=10_000, polish_expansions=0, alternative_route=False)
        cases.append((f"{name}, first path only", None, lambda sc=sc, one=one: plan(
            sc.world(), sc.start_pose(), sc.goal_ne_m(), sc.goal_heading_rad(), one)))
        rng = np.random.default_rng(3)
        dp = sc.planner_params(max_expansions=10_000)
        cases.append((f"{name}, a new start each plan", None, lambda sc=sc, rng=rng, dp=dp: plan(
            sc.world(), Pose2D(sc.start_pose().pos_ne_m + rng.uniform(-30.0, 30.0, 2), sc.start_pose().heading_rad),
            sc.goal_ne_m(), sc.goal_heading_rad(), dp)))
    cols, out = [], {}
    for label, sc, f in cases:
        f()  # the first plan of a map fills its tables
        per, wall, cpu = {}, [], []
        for _ in range(runs):
            with _PhaseTimer() as pt:
                c0 = time.thread_time()
                r = f()
                if sc is not None:
                    t = time.thread_time()
                    plan_document(sc, r)
                    pt.acc["plan document (sim.flight.mission_export)"] = time.thread_time() - t
                c = time.thread_time() - c0
            cpu.append(c)
            wall.append(r.plan_time_s)
            for k, v in pt.acc.items():
                per.setdefault(k, []).append(v)
            per.setdefault("not in a phase (Python glue: segments, results)", []).append(c - sum(pt.acc.values()))
        cols.append(label)
        out[label] = dict(exp=r.expansions, first=r.first_path_expansions, wall=float(np.median(wall)),
                          cpu=float(np.median(cpu)), **{k: float(np.median(v)) for k, v in per.items()})
    phases = sorted({k for c in cols for k in out[c] if k not in ("exp", "first", "wall", "cpu")})
    lines = [f"Fixed cost: median thread-CPU ms per phase over {runs} plans (1-min load average "
             f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs)", "",
             "| phase | " + " | ".join(cols) + " |", "|---" * (len(cols) + 1) + "|",
             "| expansions (first path) | " + " | ".join(f"{out[c]['exp']} ({out[c]['first']})" for c in cols) + " |",
             "| plan_time_s, wall (plan document) | " + " | ".join(f"{1e3 * out[c]['wall']:.2f}" for c in cols) + " |",
             "| whole call, CPU | " + " | ".join(f"{1e3 * out[c]['cpu']:.2f}" for c in cols) + " |"]
    for k in phases:
        lines.append(f"| {k} | " + " | ".join(f"{1e3 * out[c].get(k, 0.0):.3f}" for c in cols) + " |")
    return "\n".join(lines)


def _bitstar_cached(cache: dict, seed: int, world, start, goal, gh, params, time_s: float):
    """bitstar_length, kept in cache (results/planner_bitstar.json) per map, start, goal and BIT* time:
    later runs on the same maps do not pay BIT*'s 5 s a map again (--bit-fresh recomputes)."""
    from skyscout.planner import tables
    key = (f"{time_s:g}|{tables.map_digest(world).hex()}|{start.pos_ne_m.tolist()}|{start.heading_rad!r}|"
           f"{goal.tolist()}|{gh!r}|{params.min_turn_radius_m!r}|{params.margin_m!r}")
    if key not in cache:
        L = bitstar_length(world, start, goal, gh, params, time_s, seed + 1)
        if L is None:
            return None
        cache[key] = L
    return cache[key]


BIT_CACHE = RESULTS / "planner_bitstar.json"


def _bit_cache(args) -> dict:
    return {} if args.bit_fresh or not BIT_CACHE.exists() else json.loads(BIT_CACHE.read_text())


def _save_bit_cache(cache: dict) -> None:
    RESULTS.mkdir(parents=True, exist_ok=True)
    tmp = RESULTS / f".planner_bitstar.json.tmp-{os.getpid()}"
    tmp.write_text(json.dumps(cache))
    os.replace(tmp, BIT_CACHE)


def hard_rows(seeds, params: PlannerParams, repeats: int = 3, bit_seeds=(), bit_time: float = 5.0,
              cache: dict | None = None) -> list[dict]:
    """One row per hard_case seed: the plan with params and the k_phi 0 plan, each timed cold (the map's
    tables dropped first, as the first `skyscout plan` of a map) as the plan document reports it and in
    thread CPU, and the params plan again warm (tables kept: replans, campaign runs on one map); medians
    over `repeats` rounds, the kinds alternated in each; BIT*'s length at bit_time [s] for bit_seeds."""
    from skyscout.planner import tables
    p0 = dataclasses.replace(params, k_phi_m_per_rad=0.0)
    rows = []
    for seed in seeds:
        world, start, goal, gh, kind = hard_case(seed, params)
        t = {k: [] for k in ("wall", "cpu", "warm", "wall0", "cpu0")}
        for _ in range(repeats):
            for p, w, c in ((params, "wall", "cpu"), (params, "warm", None), (p0, "wall0", "cpu0")):
                if c is not None:
                    tables.clear()
                c0 = time.thread_time()
                r = plan(world, start, goal, gh, p)
                if c is not None:
                    t[c].append(1e3 * (time.thread_time() - c0))
                t[w].append(1e3 * r.plan_time_s)
                if p is params:
                    res = r
                else:
                    res0 = r
        med = {k: float(np.median(v)) for k, v in t.items()}
        row = dict(seed=seed, kind=kind, goal_heading=gh is not None, status=res.status,
                   time_ms=med["wall"], cpu_ms=med["cpu"], time_ms_warm=med["warm"], expansions=res.expansions,
                   length_m=res.length_m, status_kphi0=res0.status, time_ms_kphi0=med["wall0"],
                   cpu_ms_kphi0=med["cpu0"], expansions_kphi0=res0.expansions,
                   length_m_kphi0=res0.length_m, bitstar_m=None, ratio_kphi0=float("nan"))
        if seed in bit_seeds:
            L = _bitstar_cached({} if cache is None else cache, seed, world, start, goal, gh, params, bit_time)
            row["bitstar_m"] = L
            if L is not None and res0.status == "ok" and np.isfinite(L):
                row["ratio_kphi0"] = res0.length_m / L
        rows.append(row)
    return rows


def hard_summary(rows: list[dict]) -> dict:
    """The targets' numbers over rows (one half)."""
    t = [x["time_ms"] for x in rows]
    ratios = [x["ratio_kphi0"] for x in rows if np.isfinite(x["ratio_kphi0"])]
    bit = [x for x in rows if x["bitstar_m"] is not None]
    return {
        "maps": len(rows), "corridor_maps": sum(x["kind"] == "corridor" for x in rows),
        "goal_heading_maps": sum(x["goal_heading"] for x in rows),
        "solved": sum(x["status"] == "ok" for x in rows), "solved_kphi0": sum(x["status_kphi0"] == "ok" for x in rows),
        "time_ms_p50": pct(t, 50), "time_ms_p95": pct(t, 95), "time_ms_max": max(t) if t else float("nan"),
        "cpu_ms_p50": pct([x["cpu_ms"] for x in rows], 50), "cpu_ms_p95": pct([x["cpu_ms"] for x in rows], 95),
        "time_ms_warm_p50": pct([x["time_ms_warm"] for x in rows], 50),
        "time_ms_warm_p95": pct([x["time_ms_warm"] for x in rows], 95),
        "time_ms_kphi0_p50": pct([x["time_ms_kphi0"] for x in rows], 50),
        "time_ms_kphi0_p95": pct([x["time_ms_kphi0"] for x in rows], 95),
        "expansions_p50": pct([x["expansions"] for x in rows], 50),
        "expansions_p95": pct([x["expansions"] for x in rows], 95),
        "expansions_max": max((x["expansions"] for x in rows), default=0),
        "bitstar_maps": len(bit), "bitstar_solved": sum(np.isfinite(x["bitstar_m"]) for x in bit),
        "astar_solved_bitstar_not": sum(x["status_kphi0"] == "ok" and not np.isfinite(x["bitstar_m"]) for x in bit),
        "bitstar_solved_astar_not": sum(x["status_kphi0"] != "ok" and np.isfinite(x["bitstar_m"]) for x in bit),
        "ratio_kphi0_p50": pct(ratios, 50), "ratio_kphi0_max": max(ratios) if ratios else float("nan"),
        "maps_over_1.03": sum(r > 1.03 for r in ratios), "maps_over_1.00": sum(r > 1.0 + 1e-9 for r in ratios),
    }


HARD_TARGETS = {"time_ms_p50": "<= 5 (a map's first plan)", "time_ms_p95": "<= 20", "ratio_kphi0_max": "<= 1.03",
                "ratio_kphi0_p50": "<= 1.00", "maps_over_1.03": "0", "cpu_ms_p50": "(thread CPU)",
                "time_ms_warm_p50": "(the map's tables kept)", "time_ms_kphi0_p50": "(k_phi 0 plans)"}


def hard_benchmark(args, params: PlannerParams) -> int:
    """--hard: the harder family (hard_case) on 2 x args.hard_maps seeds, the tuning half (even seeds) and
    the held-out half (odd seeds) reported apart; BIT* on args.bit_maps maps of each half (all: None)."""
    n, s0 = args.hard_maps, 2 * (args.hard_first_seed // 2)
    halves = {"tuning": list(range(s0, s0 + 2 * n, 2)), "held-out": list(range(s0 + 1, s0 + 2 * n, 2))}
    nb = n if args.bit_maps is None else min(args.bit_maps, n)
    cache = _bit_cache(args)
    load0 = os.getloadavg()[0]
    rows = {}
    for name, seeds in halves.items():
        rows[name] = hard_rows(seeds, params, args.repeats, set(seeds[:nb]) if nb else set(), args.bit_time, cache)
        _save_bit_cache(cache)
    summ = {name: hard_summary(r) for name, r in rows.items()}
    load1 = os.getloadavg()[0]
    lines = [f"Harder maps (issue 19): {n} + {n} seeded 1 km maps (seeds {s0}-{s0 + 2 * n - 1}), a third corridor "
             f"maps (walls with one gap of 1-3 turn radii), goal headings on half; plan time as the plan "
             f"document reports it, a map's first plan (its tables dropped before), median of {args.repeats} "
             f"rounds alternated with the k_phi 0 plan; budget {params.max_expansions} expansions; length at "
             f"k_phi 0 against BIT* given {args.bit_time:g} s of CPU. 1-min load average {load0:.1f} -> "
             f"{load1:.1f} on {os.cpu_count()} CPUs.", "",
             "| metric | tuning half (even seeds) | held-out half (odd seeds) | target |", "|---|---|---|---|"]
    for k in summ["tuning"]:
        a, b = summ["tuning"][k], summ["held-out"][k]
        f = (lambda v: f"{v:.4g}") if isinstance(a, float) else str
        lines.append(f"| {k} | {f(a)} | {f(b)} | {HARD_TARGETS.get(k, '')} |")
    worst = [x for r in rows.values() for x in r if x["status_kphi0"] != "ok" or x["status"] != "ok"
             or x["ratio_kphi0"] > 1.0 + 1e-9]
    worst = sorted(worst, key=lambda x: -np.nan_to_num(x["ratio_kphi0"], nan=9.0))[:20]
    if worst:
        lines += ["", "| seed | half | kind | goal heading | k_phi 0 A* m | BIT* m | ratio | time ms | expansions |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for x in worst:
            half = "tuning" if x["seed"] % 2 == 0 else "held-out"
            bit = "-" if x["bitstar_m"] is None else f"{x['bitstar_m']:.1f}"
            lines.append(f"| {x['seed']} | {half} | {x['kind']} | {x['goal_heading']} | {x['length_m_kphi0']:.1f} | "
                         f"{bit} | {x['ratio_kphi0']:.4f} | {x['time_ms']:.1f} | {x['expansions']} |")
    text = "\n".join(lines)
    print(text)
    (RESULTS / "planner_hard.md").write_text(text + "\n")
    (RESULTS / "planner_hard.json").write_text(json.dumps({"summary": summ, "rows": rows,
                                                           "params": dataclasses.asdict(params),
                                                           "load_average_1min": [load0, load1]}, indent=1,
                                                          default=lambda o: o.item() if hasattr(o, "item") else str(o)))
    return 0


def pct(a, q):
    return float(np.percentile(a, q)) if len(a) else float("nan")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", type=int, default=50)
    ap.add_argument("--bit-maps", type=int, default=None,
                    help="maps compared with BIT* (default 60; with --hard: per half, default all)")
    ap.add_argument("--bit-time", type=float, default=5.0)
    ap.add_argument("--free", type=int, default=50, help="free-space cases against the exact Dubins length")
    ap.add_argument("--profile", type=int, default=0, metavar="RUNS",
                    help="only the fixed-cost profile: phases of small plans, medians over RUNS plans each")
    ap.add_argument("--hard", action="store_true",
                    help="only the harder family: corridor and scattered maps, tuning and held-out halves")
    ap.add_argument("--hard-maps", type=int, default=100, help="maps per half of the harder family")
    ap.add_argument("--hard-first-seed", type=int, default=0,
                    help="first seed of the harder family (even; e.g. 200: a fresh set of both halves)")
    ap.add_argument("--repeats", type=int, default=3, help="plans per map whose median time is reported (--hard)")
    ap.add_argument("--bit-fresh", action="store_true",
                    help="recompute BIT* (kept per map in results/planner_bitstar.json)")
    args = ap.parse_args(argv)
    if args.hard:
        kernels.warm_up()
        hard_benchmark(args, PlannerParams(max_expansions=10_000))
        sys.stdout.flush()
        os._exit(0)  # as below: the ompl bindings report reference leaks at teardown
    if args.bit_maps is None:
        args.bit_maps = 60
    if args.profile:
        kernels.warm_up()
        print(fixed_cost_profile(args.profile))
        return 0
    params = PlannerParams()
    load_start = os.getloadavg()[0]
    # the compiled kernels load (or compile, the first time on a machine) once per process:
    # plan() does it before its clock starts; shown here apart
    t_load = time.perf_counter()
    kernels.warm_up()
    kernel_load_s = time.perf_counter() - t_load
    plan(random_map(np.random.default_rng(0), 0), Pose2D(np.array([100.0, 100.0]), 0.0), np.array([900.0, 900.0]), 0.0,
         params)  # warm the successor table

    rows = []
    for seed in range(args.maps):
        world, start, goal, gh = random_case(seed, params)
        c0 = time.thread_time()
        r = plan(world, start, goal, gh, params)
        cpu_ms = 1e3 * (time.thread_time() - c0)  # less sensitive than wall time to other load
        rs = plan_standard(world, start, goal, params)
        clear = float("nan")
        if r.status == "ok":
            pts, _ = sample_path(r.segments, 0.5)
            clear = float(world.clearance_m(pts).min())
        rows.append(dict(case=f"random{seed}", status=r.status, time_ms=1e3 * r.plan_time_s, cpu_ms=cpu_ms,
                         expansions=r.expansions, length_m=r.length_m, clearance_m=clear,
                         standard_ms=1e3 * rs.plan_time_s, standard_len_m=rs.length_m, unflyable=len(rs.unflyable)))
    for name, world, start, goal, gh, sp in scenario_cases():
        c0 = time.thread_time()
        r = plan(world, start, goal, gh, sp)
        rows.append(dict(case=name, status=r.status, time_ms=1e3 * r.plan_time_s,
                         cpu_ms=1e3 * (time.thread_time() - c0), expansions=r.expansions, length_m=r.length_m))

    # free space: equal to the exact Dubins length
    free_ratio, free_ratio_k = [], []
    free_params = dataclasses.replace(params, k_phi_m_per_rad=0.0)
    rng = np.random.default_rng(11)
    empty = NoFlyMap(np.array([[0.0, 0.0], [1000.0, 1000.0]]), ())
    for _ in range(args.free):
        s, g = rng.uniform(250.0, 750.0, 2), rng.uniform(250.0, 750.0, 2)
        h0, h1 = rng.uniform(-math.pi, math.pi, 2)
        d = float(geo.dubins_lengths(s, h0, g, h1, params.min_turn_radius_m))
        # k_phi = 0: the cost is the length, so the plan must be the shortest Dubins path; with
        # k_phi > 0 a word with fewer bank reversals may be cheaper yet longer (reported apart)
        r = plan(empty, Pose2D(s, float(h0)), g, float(h1), free_params)
        free_ratio.append(r.length_m / d)
        r = plan(empty, Pose2D(s, float(h0)), g, float(h1), params)
        free_ratio_k.append(r.length_m / d)

    bit = []
    cache = _bit_cache(args)
    for seed in range(args.bit_maps):
        world, start, goal, gh = random_case(seed, params)
        r = plan(world, start, goal, gh, params)
        L = _bitstar_cached(cache, seed, world, start, goal, gh, params, args.bit_time)
        if L is None:
            break
        # BIT* minimises length; the planner length + k_phi |roll change|: with k_phi 0 both minimise length
        r0 = plan(world, start, goal, gh, dataclasses.replace(params, k_phi_m_per_rad=0.0))
        bit.append(dict(case=f"random{seed}", astar_m=r.length_m, bitstar_m=L,
                        ratio=r.length_m / L if r.status == "ok" else float("nan"),
                        astar_kphi0_m=r0.length_m, ratio_kphi0=r0.length_m / L if r0.status == "ok" else float("nan")))

    # the same maps without the second search round the other side (alternative_route=False)
    one = dataclasses.replace(params, alternative_route=False)
    ab_cpu, ab_wall, ab_len = [], [], []
    for seed in range(args.maps):
        world, start, goal, gh = random_case(seed, params)
        c0 = time.thread_time()
        r = plan(world, start, goal, gh, one)
        ab_cpu.append(1e3 * (time.thread_time() - c0))
        ab_wall.append(1e3 * r.plan_time_s)
        ab_len.append(r.length_m)
    ab_ratio = [ab_len[int(b["case"][6:])] / b["bitstar_m"] for b in bit if int(b["case"][6:]) < len(ab_len)]
    _save_bit_cache(cache)

    ok = [x for x in rows if x["status"] == "ok" and x["case"].startswith("random")]
    t = np.array([x["time_ms"] for x in rows if x["case"].startswith("random")])
    summary = {
        "params": {k: getattr(params, k) for k in params.__dataclass_fields__},
        "load_average_1min_start": load_start,  # other work on the machine inflates every time
        "load_average_1min": os.getloadavg()[0],
        "cpu_count": os.cpu_count(),
        "kernel_load_s": kernel_load_s,
        "random_maps": args.maps,
        "solved": len(ok),
        "time_ms_p50": pct(t, 50), "time_ms_p95": pct(t, 95), "time_ms_max": float(t.max()) if len(t) else float("nan"),
        "cpu_ms_p50": pct([x["cpu_ms"] for x in rows[:args.maps]], 50),
        "cpu_ms_p95": pct([x["cpu_ms"] for x in rows[:args.maps]], 95),
        "expansions_p50": pct([x["expansions"] for x in rows[:args.maps]], 50),
        "expansions_p95": pct([x["expansions"] for x in rows[:args.maps]], 95),
        "length_m_p50": pct([x["length_m"] for x in ok], 50),
        "min_clearance_m": float(np.nanmin([x["clearance_m"] for x in ok])) if ok else float("nan"),
        "standard_ms_p50": pct([x["standard_ms"] for x in rows[:args.maps]], 50),
        "standard_unflyable_total": int(sum(x.get("unflyable", 0) for x in rows[:args.maps])),
        "free_space_ratio_max": float(np.max(free_ratio)) if free_ratio else float("nan"),
        "free_space_ratio_min": float(np.min(free_ratio)) if free_ratio else float("nan"),
        "free_space_ratio_max_default_kphi": float(np.max(free_ratio_k)) if free_ratio_k else float("nan"),
        "bitstar_maps": len(bit), "bitstar_time_s": args.bit_time,
        "bitstar_ratio_p50": pct([b["ratio"] for b in bit], 50),
        "bitstar_ratio_max": float(np.nanmax([b["ratio"] for b in bit])) if bit else float("nan"),
        "bitstar_maps_over_1.01": int(sum(b["ratio"] > 1.01 for b in bit)),
        "bitstar_ratio_kphi0_p50": pct([b["ratio_kphi0"] for b in bit], 50),
        "bitstar_ratio_kphi0_max": float(np.nanmax([b["ratio_kphi0"] for b in bit])) if bit else float("nan"),
        "no_alternative_time_ms_p50": pct(ab_wall, 50), "no_alternative_time_ms_p95": pct(ab_wall, 95),
        "no_alternative_cpu_ms_p50": pct(ab_cpu, 50), "no_alternative_cpu_ms_p95": pct(ab_cpu, 95),
        "no_alternative_length_m_p50": pct(ab_len, 50),
        "no_alternative_bitstar_ratio_max": float(np.nanmax(ab_ratio)) if ab_ratio else float("nan"),
    }
    lines = ["| metric | value | target |", "|---|---|---|"]
    targets = {"kernel_load_s": "(once per process, outside plan time)", "cpu_ms_p50": "(thread CPU time)",
               "free_space_ratio_max_default_kphi": "(cost, not length, is minimised)", "time_ms_p50": "<= 10",
               "time_ms_p95": "<= 50", "bitstar_ratio_max": "<= 1.01",
               "bitstar_ratio_kphi0_max": "(k_phi 0: both minimise length)", "free_space_ratio_max": "<= 1.001",
               "free_space_ratio_min": ">= 0.999", "no_alternative_time_ms_p50": "(alternative_route=False)"}
    for k, v in summary.items():
        if k == "params":
            continue
        lines.append(f"| {k} | {v:.4g} | {targets.get(k, '')} |" if isinstance(v, float)
                     else f"| {k} | {v} | {targets.get(k, '')} |")
    lines += ["", "| case | status | time ms | cpu ms | expansions | length m |", "|---|---|---|---|---|---|"]
    for x in rows:
        lines.append(
            f"| {x['case']} | {x['status']} | {x['time_ms']:.1f} | {x.get('cpu_ms', float('nan')):.1f} | "
            f"{x['expansions']} | {x['length_m']:.1f} |"
        )
    if bit:
        lines += [
            "",
            f"| case | modified A* m | BIT* {args.bit_time:g} s m | ratio | k_phi 0: A* m | ratio |",
            "|---|---|---|---|---|---|",
        ]
        for b in bit:
            lines.append(
                f"| {b['case']} | {b['astar_m']:.1f} | {b['bitstar_m']:.1f} | {b['ratio']:.4f} | "
                f"{b['astar_kphi0_m']:.1f} | {b['ratio_kphi0']:.4f} |"
            )
    text = "\n".join(lines)
    print(text)
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "planner.md").write_text(text + "\n")
    (RESULTS / "planner.json").write_text(
        json.dumps({"summary": summary, "cases": rows, "bitstar": bit, "free_space_ratio": free_ratio}, indent=1)
    )
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)  # skip interpreter teardown: the ompl bindings report reference leaks there


if __name__ == "__main__":
    raise SystemExit(main())
