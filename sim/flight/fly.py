"""`skyscout fly`: plan (mission 4), fly closed loop on the chosen plant, measure, write outputs.

One scenario seed spawns every random component (numpy SeedSequence): wind, sensors and JSBSim's
own turbulence each get a child, so the same seed gives a bit-identical run.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from skyscout.gnc import guidance
from skyscout.gnc.missions import goal_loiter_center
from skyscout.sim.config.scenario import Scenario
from skyscout.sim.config.yamlio import InputError, Problem
from skyscout.sim.core.files import output_path_problem, write_json_atomic
from skyscout.sim.core.plant import STATUS_GOAL_MISSED, STATUS_NO_PATH, STATUS_OK, STATUS_TIMEOUT
from skyscout.sim.core.trajectory import Trajectory
from skyscout.sim.core.trajectory import Trajectory as T
from skyscout.sim.environment.sensors import SensorSuite
from skyscout.sim.environment.wind import WindField
from skyscout.sim.flight.mission_export import plan_document
from skyscout.sim.flight.planning import plan_scenario
from skyscout.sim.loop import metrics as M
from skyscout.sim.loop.batch import BatchFlight, batch_problem, run_batch
from skyscout.sim.loop.closed_loop import CONTROL_DT_S, FlightSetup, LoopOutcome, run
from skyscout.sim.plants.jsbsim.batch import JsbsimPlantBatch
from skyscout.sim.plants.jsbsim.plant import BuiltinTurbulence, JsbsimPlant
from skyscout.sim.plants.linear.plant import LinearPlant, LinearPlantBatch
from skyscout.sim.viz.flight_plot import draw_flight
from skyscout.sim.viz.recording import RecordingScene
from skyscout.sim.viz.writer import RecordingError, error_reason, run_in_process

SEED_STREAMS = ("wind", "sensors", "jsbsim_turbulence")


@dataclass(frozen=True)
class FlightResult:
    scenario: Scenario
    plant: str
    seed: int
    metrics: dict
    trajectory: Trajectory
    plan: object  # planner.path.PlanResult or None (missions 0-3)
    standard: object  # the standard A* plan for comparison, or None
    failures: tuple[str, ...]  # expectations that did not hold
    replans: tuple = ()  # (t_s, PlanResult) of every plan switched to in flight (sim.loop.threats)
    threats: tuple = ()  # (t_s, name, zone) of every pop-up zone, from when it became known

    @property
    def passed(self) -> bool:
        return not self.failures


def make_plant(name: str, sc: Scenario, turbulence_seed: int):
    """The plant a scenario asks for; JSBSim's built-in turbulence when wind.model is jsbsim."""
    if name == "linear":

        return LinearPlant(sideslip_row=sc.spec.linear_sideslip_row)

    w = sc.spec.wind
    builtin = None
    if w.model == "jsbsim" and sc.spec.wind.params().turbulence_w20_mps > 0:
        builtin = BuiltinTurbulence(w20_mps=sc.spec.wind.params().turbulence_w20_mps, seed=turbulence_seed)
    return JsbsimPlant(builtin_turbulence=builtin)


def seed_streams(seed: int) -> dict[str, np.random.SeedSequence]:
    children = np.random.SeedSequence(seed).spawn(len(SEED_STREAMS))
    return dict(zip(SEED_STREAMS, children))


def fly_scenario(sc: Scenario, plant: str | None = None, seed: int | None = None, plan=None) -> FlightResult:
    """Plan (mission 4) and fly sc. plant/seed override the scenario's own. plan: plan_scenario(sc)
    computed beforehand (a campaign's plan cache), or None to plan here."""

    prep = prepare_flight(sc, plant, seed, plan)
    if isinstance(prep, FlightResult):
        return prep
    the_plant = make_plant(prep.plant_name, sc, prep.turbulence_seed)
    outcome = run(the_plant, prep.setup, prep.wind, prep.sensors)
    return finish_flight(prep, outcome)


@dataclass(frozen=True)
class PreparedFlight:
    """A flight planned and set up, not flown yet (prepare_flight); finish_flight measures it."""

    scenario: Scenario
    plant_name: str
    seed: int
    streams: dict
    plan: object
    segments: tuple
    setup: FlightSetup
    wind: WindField
    sensors: SensorSuite
    turbulence_seed: int  # JSBSim's own turbulence (make_plant)
    wall0: float  # [s, perf_counter] when the preparation began


def prepare_flight(sc: Scenario, plant: str | None = None, seed: int | None = None,
                   plan=None) -> PreparedFlight | FlightResult:
    """fly_scenario up to the flight: the plan (or plan as given), the FlightSetup and the run's
    wind field and sensor suite from its seed; the finished no_path FlightResult when mission 4
    has no plan."""
    wall0 = time.perf_counter()
    spec = sc.spec
    plant_name = plant or spec.plant
    seed = spec.seed if seed is None else int(seed)
    streams = seed_streams(seed)
    given, plan = plan, None
    segments: tuple = ()
    if spec.goal is not None:
        plan = plan_scenario(sc) if given is None else given  # wind-aware when the scenario's planner section says so
        segments = tuple(plan.segments) if plan.status == "ok" else ()
    if spec.mission.number == 4 and (plan is None or plan.status != "ok"):
        return _no_path_result(sc, plant_name, seed, plan, time.perf_counter() - wall0)

    onboard = sc.onboard_config()
    if segments and abs(onboard.loiter_r_m) > abs(spec.mission.loiter_radius_m):
        onboard = _clear_goal_loiter(onboard, segments, sc.world(), spec.planner.margin_m,
                                     abs(spec.mission.loiter_radius_m))
    setup = FlightSetup(ic=sc.initial_condition(), onboard=onboard, gains=sc.autopilot_gains(),
                        guidance=sc.guidance_params(), segments=segments, duration_s=spec.duration_s,
                        uplinks=tuple(sc.uplink_packets()), world=sc.world(), threats=sc.threat_setup())
    turb_seed = int(streams["jsbsim_turbulence"].generate_state(1)[0] % 2**31)
    wind = WindField(spec.wind.params(), np.random.default_rng(streams["wind"]), CONTROL_DT_S)
    sensors = SensorSuite(spec.sensors.params(), np.random.default_rng(streams["sensors"]), CONTROL_DT_S,
                          origin_alt_m=spec.origin.alt_m)
    return PreparedFlight(sc, plant_name, seed, streams, plan, segments, setup, wind, sensors, turb_seed, wall0)


def finish_flight(prep: PreparedFlight, outcome: LoopOutcome, wall_time_s: float | None = None) -> FlightResult:
    """The FlightResult of a prepared flight flown to outcome: its metrics (metrics.json), the
    expectations. wall_time_s [s]: the flight's whole wall time for the metrics (None: since
    prep.wall0, as fly_scenario measures it; a lockstep batch gives each run its share)."""
    sc, setup, segments, plan = prep.scenario, prep.setup, prep.segments, prep.plan
    spec, gparams, streams = sc.spec, setup.guidance, prep.streams
    traj = outcome.trajectory
    status = outcome.status
    mission = traj["mission"]
    xte = M.cross_track_m(traj, mission, segments, abs(setup.onboard.loiter_r_m), _loiter_centers(traj, setup))
    monitor = outcome.monitor
    if monitor is not None:  # each row against the plan active then
        xte = monitor.cross_track_m(traj, setup.onboard.loiter_r_m)
    goal_radius_m = max(20.0, spec.planner.grid_m)
    if spec.mission.number == 4:
        path_mask = (mission == 4) & (traj["segment_index"] >= 0)
        if status == STATUS_OK and not (traj["segment_index"] < 0).any():
            status = STATUS_TIMEOUT  # the plan was not flown to its end within duration_s
        elif status == STATUS_OK and not M.reached_goal(traj, sc.goal_ne_m(), goal_radius_m):
            status = STATUS_GOAL_MISSED  # the plan's end (or another mission's loiter) far from the goal
    else:
        path_mask = np.isfinite(xte)
    extra = _mission_metrics(traj, setup, xte)
    extra["plant"] = prep.plant_name
    extra["seeds"] = {name: {"entropy": int(ss.entropy), "spawn_key": list(ss.spawn_key)}
                      for name, ss in streams.items()}
    if plan is not None:
        extra["plan_status"] = plan.status
        extra["plan_length_m"] = plan.length_m
        extra["plan_time_s"] = plan.plan_time_s
    wall = time.perf_counter() - prep.wall0 if wall_time_s is None else wall_time_s
    metrics = M.flight_metrics(traj, status=status, xte_m=xte, path_mask=path_mask, world=setup.world,
                               goal_ne_m=sc.goal_ne_m(), goal_radius_m=goal_radius_m,
                               bank_limit_rad=gparams.bank_limit_rad,
                               wall_time_s=wall, seed=prep.seed, extra=extra)
    metrics["realtime_factor"] = metrics["flight_time_s"] / outcome.wall_time_s if outcome.wall_time_s > 0 else math.inf
    if monitor is not None:  # replans, and clearance to each pop-up zone from when it was known
        metrics.update(monitor.metrics(traj))
        if metrics["threat_min_clearance_m"] is not None:
            metrics["min_clearance_m"] = min(metrics["min_clearance_m"], metrics["threat_min_clearance_m"])
    failures = tuple(M.check_expectations(sc.expectations(), metrics, traj, xte))
    metrics["expectations_held"] = not failures
    metrics["expectation_failures"] = list(failures)
    return FlightResult(sc, prep.plant_name, prep.seed, metrics, traj, plan, None, failures,
                        tuple(monitor.flown_plans()) if monitor is not None else (),
                        tuple(monitor.known) if monitor is not None else ())


MIN_BATCH = 4  # fewer flights of a plant than this fly one by one: a lockstep step costs ~25 us of Python


def fly_scenarios(flights: Sequence[tuple[Scenario, int, object]], plant: str | None = None,
                  min_batch: int = MIN_BATCH) -> list[FlightResult]:
    """fly_scenario(sc, plant, seed, plan) for each (sc, seed, plan) of flights, with the result of
    each exactly as fly_scenario's (timings aside): the flights that can (sim.loop.batch.batch_problem:
    no pop-up threats) fly in lockstep batches of at least min_batch flights, one per plant (the
    linear surrogate: per sideslip row; JSBSim: one FDM per flight), the others one by one. A batched
    flight's wall_time_s is its preparation plus its share of the batch's loop (realtime_factor: of
    that share)."""
    preps = [prepare_flight(sc, plant, seed, plan) for sc, seed, plan in flights]
    results: list[FlightResult | None] = [p if isinstance(p, FlightResult) else None for p in preps]
    groups: dict[tuple, list[int]] = {}
    for i, p in enumerate(preps):
        if results[i] is not None:
            continue
        if p.plant_name in ("linear", "jsbsim") and batch_problem(p.setup) is None:
            key = ("linear", p.scenario.spec.linear_sideslip_row) if p.plant_name == "linear" else ("jsbsim", None)
            groups.setdefault(key, []).append(i)
        else:
            outcome = run(make_plant(p.plant_name, p.scenario, p.turbulence_seed), p.setup, p.wind, p.sensors)
            results[i] = finish_flight(p, outcome)
    for (name, row), members in groups.items():
        if len(members) < min_batch:
            for i in members:
                p = preps[i]
                results[i] = finish_flight(p, run(make_plant(name, p.scenario, p.turbulence_seed), p.setup, p.wind,
                                                 p.sensors))
            continue
        prep_s = {i: time.perf_counter() - preps[i].wall0 for i in members}  # the later ones waited: an upper bound
        plant = (LinearPlantBatch(sideslip_row=row) if name == "linear" else
                 JsbsimPlantBatch([make_plant(name, preps[i].scenario, preps[i].turbulence_seed) for i in members]))
        outcomes = run_batch(plant, [BatchFlight(preps[i].setup, preps[i].wind, preps[i].sensors) for i in members])
        for i, outcome in zip(members, outcomes):
            results[i] = finish_flight(preps[i], outcome, wall_time_s=prep_s[i] + outcome.wall_time_s)
    return results


def _clear_goal_loiter(onboard, segments, world, margin_m: float, min_radius_m: float):
    """The largest goal-loiter radius, from the wind-aware one down to the scenario's own, whose
    circle keeps margin_m [m] from every zone (the circle grown for the wind must not reach a
    zone the plan avoided). The scenario's radius is kept when no larger one is clear."""


    path = guidance.compile_path(segments)
    ang = np.linspace(0.0, 2.0 * np.pi, 181)
    for r in np.linspace(abs(onboard.loiter_r_m), min_radius_m, 12):
        cn, ce, rho = goal_loiter_center(path, float(r))
        pts = np.column_stack([cn + abs(rho) * np.cos(ang), ce + abs(rho) * np.sin(ang)])
        if not world.zones or M.min_clearance_m(world, pts) >= margin_m:
            return dataclasses.replace(onboard, loiter_r_m=math.copysign(float(r), onboard.loiter_r_m))
    return dataclasses.replace(onboard, loiter_r_m=math.copysign(min_radius_m, onboard.loiter_r_m))


def _loiter_centers(traj: Trajectory, setup: FlightSetup) -> np.ndarray:
    """Per row, the centre of the circle being loitered: the origin (mission 3) or the goal
    loiter centre of mission 4 (where the plan ends)."""

    centers = np.zeros((len(traj), 2))
    if setup.segments:
        path = guidance.compile_path(setup.segments)
        cn, ce, _ = goal_loiter_center(path, setup.onboard.loiter_r_m)
        after = (traj["mission"] == 4) & (traj["segment_index"] < 0)
        centers[after] = (cn, ce)
    return centers


def _mission_metrics(traj: Trajectory, setup: FlightSetup, xte: np.ndarray) -> dict:
    out: dict = {}
    t, mission = traj["t_s"], traj["mission"]
    m1 = mission == 1
    if m1.any():
        t1 = t[m1][0]
        late = m1 & (t >= t1 + 5.0)
        if late.any():
            err = np.abs(traj["roll_rad"][late] - traj["roll_cmd_rad"][late])
            out["bank_err_after_5s_max_deg"] = float(np.degrees(err.max()))
    m3 = mission == 3
    if m3.any():
        r = xte[m3]
        out["radius_err_rms_m"] = float(np.sqrt(np.mean(r * r)))
    return out


def _no_path_result(sc: Scenario, plant_name: str, seed: int, plan, wall_s: float) -> FlightResult:

    traj = T.from_rows([])
    metrics = {"status": STATUS_NO_PATH, "reached_goal": False, "xte_rms_m": None, "xte_max_m": None,
               "xte_p95_m": None, "min_clearance_m": None, "alt_err_rms_m": None, "airspeed_err_rms_mps": None,
               "bank_saturation_frac": None, "flight_time_s": 0.0, "wall_time_s": wall_s, "realtime_factor": None,
               "seed": seed, "plant": plant_name,
               "plan_status": getattr(plan, "status", "no_path"), "plan_reason": getattr(plan, "reason", None)}
    failures = (f"plan: no path ({getattr(plan, 'reason', 'no goal')})",)
    metrics["expectations_held"] = False
    metrics["expectation_failures"] = list(failures)
    return FlightResult(sc, plant_name, seed, metrics, traj, plan, None, failures)


def write_flight_outputs(result: FlightResult, out_dir: str | Path, rrd: str | Path | None = None,
                         writer=None, png: str | Path | None = None) -> Path:
    """DIR/metrics.json (the metrics under the scenario's name), DIR/trajectory.csv and the same
    columns as DIR/trajectory.parquet, DIR/plan.json (removed when the flight has no plan), the
    recording rrd and the picture png (sim.viz.flight_plot), each atomically.

    writer: a sim.viz.writer.RecordingWriter started with the command, which writes the recording
    on another core while the files are written here (without one it is logged here). If the
    recording cannot be written, every other output is still written, metrics.json last, and
    then sim.viz.writer.RecordingError says why."""

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    job = error = None
    standard = _standard_plan(result) if (rrd is not None or png is not None) else None
    if rrd is not None:
        try:
            job = _recording_job(result, rrd, standard)
        except Exception as exc:  # noqa: BLE001 - reported as one line; the other outputs still come
            error = RecordingError(error_reason(exc))
        else:
            if writer is not None:
                writer.submit("log_flight_recording", **job)
    result.trajectory.write_csv(out / "trajectory.csv", zero=result.scenario.zero_llh())
    result.trajectory.write_parquet(out / "trajectory.parquet", zero=result.scenario.zero_llh())
    if result.plan is not None:
        write_json_atomic(out / "plan.json", plan_document(result.scenario, result.plan))
    else:  # an earlier flight's plan (another mission, or --force) must not pass for this one's
        (out / "plan.json").unlink(missing_ok=True)
    if png is not None:  # drawn while the writer writes the recording
        draw_flight_result(png, result, standard)
    if job is not None:
        try:
            if writer is not None:
                writer.wait()
            else:
                run_in_process("log_flight_recording", job)
        except RecordingError as exc:
            error = exc
    # last: its presence means the run is complete; "scenario" says whose folder this is (skyscout fly --out)
    write_json_atomic(out / "metrics.json", {"scenario": result.scenario.name, **result.metrics})
    if error is not None:
        raise error
    return out


def _standard_plan(result: FlightResult):
    """The standard A* plan drawn beside the flown one (None without a goal)."""
    if result.standard is None and result.scenario.spec.goal is not None:
        return plan_scenario(result.scenario, "standard")
    return result.standard


def draw_flight_result(png: str | Path, result: FlightResult, standard=None) -> Path:
    """The picture of a flight (sim.viz.flight_plot.draw_flight) at png; standard: the standard
    A* plan to draw beside the plan (None: planned here when the scenario has a goal)."""
    wind = result.scenario.spec.wind.params()
    m = result.metrics
    return draw_flight(png, result.trajectory, RecordingScene.of(result.scenario), plan=result.plan,
                       standard=standard if standard is not None else _standard_plan(result),
                       replans=result.replans, threats=result.threats, wind_speed_mps=wind.speed_mps,
                       wind_from_rad=wind.from_rad,
                       title=f"{result.scenario.name} [{result.plant}, seed {result.seed}]: {m['status']}"
                             + ("" if result.passed else f", {len(result.failures)} expectation(s) failed"))


def _recording_job(result: FlightResult, rrd: str | Path, standard=None) -> dict:
    """log_flight_recording's arguments for a flight (the standard A* path drawn beside the plan;
    None: planned here when the scenario has a goal)."""

    standard = standard if standard is not None else _standard_plan(result)
    return dict(path=Path(rrd), sc=RecordingScene.of(result.scenario), traj=result.trajectory, plan=result.plan,
                standard=standard, metrics=result.metrics,
                recording_id=f"{result.scenario.name}-{result.plant}-seed{result.seed}",
                extra_plans=list(result.replans), threats=list(result.threats))


def summary(result: FlightResult) -> str:
    m = result.metrics
    def f(key, unit="", fmt=".2f"):
        v = m.get(key)
        return "n/a" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:{fmt}}{unit}"
    goal = "" if result.scenario.spec.goal is None else (
        f"goal {'reached' if m['reached_goal'] else 'not reached'}, ")
    return (f"{result.scenario.name} [{result.plant}, seed {result.seed}]: {m['status']}, "
            f"{goal}XTE rms {f('xte_rms_m', ' m')} "
            f"max {f('xte_max_m', ' m')}, clearance {f('min_clearance_m', ' m', '.1f')}, "
            f"alt err rms {f('alt_err_rms_m', ' m')}, {f('flight_time_s', ' s', '.1f')} flown at "
            f"{f('realtime_factor', 'x', '.0f')} real time")


def default_output_folder(out: Path) -> Path:
    """out, once checked like an --out option (InputError, exit 2, if it cannot be written)."""

    reason = output_path_problem(out, is_dir=True)
    if reason is not None:
        raise InputError([Problem("--out", None, "", f"the default output folder {reason}; give --out",
                                  str(out), True)])
    return out


def write_command_outputs(result: FlightResult, out: Path, rrd, writer, png=None):
    """write_flight_outputs for a command: the RecordingError if the recording failed, else None."""

    try:
        write_flight_outputs(result, out, rrd=rrd, writer=writer, png=png)
    except RecordingError as exc:
        return exc
    return None
