"""Wind Monte-Carlo campaigns: the `campaign` and `replay` commands.

A run is "base scenario + overrides + seed": the overrides are drawn from the run's own seed
(sim/config/campaign_spec.py), the flight is sim.flight.fly.fly_scenario, so `replay DIR --run I` re-flies run I
bit-identically. Each run's result is written atomically as it finishes (DIR/runs/run_00012.json
plus a decimated track run_00012.parquet); DIR/manifest.json holds the master seed, per-run
seeds, config hash, runs hash, versions, git revision and platform; `--resume` runs exactly the
runs without this campaign's result (sim/campaign/runs.py says when a run file counts), and one
process at a time runs a folder (its lock). Units as the metric names say (metrics.json of
sim/flight/fly.py)."""

from __future__ import annotations

import dataclasses
import math
import os
import pickle
import sys
import time
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, NamedTuple

import numpy as np
from pydantic import ValidationError

from skyscout.gnc import fcc
from skyscout.planner import kernels as planner_kernels
from skyscout.sim.campaign.executors import (
    OUTCOME_CRASHED,
    OUTCOME_DONE,
    OUTCOME_ERROR,
    OUTCOME_WALL_TIMEOUT,
    DaskExecutor,
    LocalExecutor,
    Outcome,
    SchedulerError,
    parse_scheduler_address,
)
from skyscout.sim.campaign.report import ReportPreparation, write_report
from skyscout.sim.campaign.runs import (
    RunWriter,
    build_manifest,
    campaign_lock,
    log_path,
    read_checked_run,
    read_manifest,
    run_path,
    runs_hash,
)
from skyscout.sim.config.campaign_spec import Campaign, CampaignSpec, draw_overrides, run_seeds
from skyscout.sim.config.scenario import scenario_from_dict
from skyscout.sim.config.yamlio import InputError, Problem
from skyscout.sim.core.files import write_json_atomic
from skyscout.sim.flight.fly import MIN_BATCH, fly_scenario, fly_scenarios
from skyscout.sim.flight.planning import plan_scenario
from skyscout.sim.loop import batch as lockstep
from skyscout.sim.plants.jsbsim.properties import open_fdm

TRACK_EVERY = 5  # keep every 5th 50 Hz row (10 Hz) of a run's track for the plots and the recording
TRACK_COLUMNS = ("t_s", "pos_n_m", "pos_e_m", "alt_m", "xte_m")

# Statuses a run gets when the flight itself could not report one (metrics.json's are in sim/core/plant.py).
RUN_WORKER_CRASH = "worker_crash"  # the run's process died (segfault, abort, killed)
RUN_WALL_TIMEOUT = "wall_timeout"  # the run was killed after the campaign's wall_limit_s
RUN_ERROR = "error"  # the run raised an exception
RUN_BAD_INPUT = "bad_input"  # the dispersed scenario did not validate (e.g. start inside a zone)
RUN_NONFINITE = "nonfinite"
# Metrics that measure the computer, not the flight: they differ between identical runs.
TIMING_METRICS = ("wall_time_s", "realtime_factor", "plan_time_s")
# Metrics a flight that reports status ok must have finite (xte_* only when it had a plan to follow).
_MUST_BE_FINITE = ("alt_err_rms_m", "airspeed_err_rms_mps", "bank_saturation_frac", "flight_time_s")
_XTE_METRICS = ("xte_rms_m", "xte_max_m", "xte_p95_m")
_OUTCOME_STATUS = {OUTCOME_CRASHED: RUN_WORKER_CRASH, OUTCOME_WALL_TIMEOUT: RUN_WALL_TIMEOUT, OUTCOME_ERROR: RUN_ERROR}


# ----- one run ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class RunTask:
    """Everything a worker needs to fly run `index`: plain data, picklable, no file access."""

    index: int
    seed: int
    overrides: dict
    base_raw: dict
    base_source: str


def run_scenario(task: RunTask, base=None):
    """The run's scenario: the base data with the run's overrides, validated. Raises InputError.
    base: the base scenario already validated from task.base_raw (a batch validates it once)."""

    if base is None:
        base = scenario_from_dict(task.base_raw, task.base_source)
    return base.with_overrides(task.overrides, source=f"{task.base_source} (run {task.index})")


def fly_run(task: RunTask) -> dict:
    """Fly one campaign run in this process: {"metrics": ..., "track": {column: array}} or
    {"bad_input": [problem lines]}. This is the function the executors run in each worker; the
    take-off plan comes from this process's plan cache (the plan the run would compute itself)."""

    try:
        sc = run_scenario(task)
    except InputError as exc:
        return {"bad_input": [str(p) for p in exc.problems]}
    result = fly_scenario(sc, seed=task.seed, plan=PLANS.plan(sc))
    return {"metrics": dict(result.metrics), "track": decimated_track(result.trajectory)}


BATCH_SIZE = 64  # runs of one plant a worker flies in one lockstep batch (measured: benchmarks/campaign.py)


def fly_batch(tasks: tuple[RunTask, ...]) -> list[dict]:
    """fly_run for each of tasks in this process, flown in lockstep batches per plant
    (sim.flight.fly.fly_scenarios): each value is what fly_run returns for its task, timings aside."""
    values: list[dict | None] = [None] * len(tasks)
    flights, at = [], []
    bases: dict[tuple, object] = {}  # the base scenario of each (base data, source) in the batch, validated once
    for k, task in enumerate(tasks):
        try:
            key = (id(task.base_raw), task.base_source)
            if key not in bases:
                bases[key] = scenario_from_dict(task.base_raw, task.base_source)
            sc = run_scenario(task, bases[key])
        except InputError as exc:
            values[k] = {"bad_input": [str(p) for p in exc.problems]}
            continue
        flights.append((sc, task.seed, PLANS.plan(sc)))
        at.append(k)
    for k, result in zip(at, fly_scenarios(flights)):
        values[k] = {"metrics": dict(result.metrics), "track": decimated_track(result.trajectory)}
    return values


def fly_unit(arg):
    """What an executor runs per task when a campaign batches: fly_batch for a tuple of RunTasks
    (a lockstep batch), fly_run for one RunTask."""
    return fly_batch(arg) if isinstance(arg, tuple) else fly_run(arg)


def _plant(task: RunTask) -> str:
    """The run's plant: its overrides' plant, else the base scenario's (jsbsim by default)."""
    return task.overrides.get("plant", task.base_raw.get("plant", "jsbsim"))


def _batchable(task: RunTask) -> bool:
    """Whether the run can fly in a lockstep batch: not with pop-up threats (sim.loop.batch.batch_problem:
    such runs fly alone even inside a batch, so batching them would only cost their isolation)."""
    return not (task.overrides.get("threats") or task.base_raw.get("threats"))


def _flies_linear(task: RunTask) -> bool:
    """The run's plant is the surrogate."""
    return _plant(task) == "linear"


def plants_drawn(tasks: Iterable[RunTask]) -> tuple[str, ...]:
    """The plants the runs fly, of ("linear", "jsbsim") in that order (what their workers warm up)."""
    linear = [_flies_linear(t) for t in tasks]
    return tuple(p for p, drawn in (("linear", any(linear)), ("jsbsim", not all(linear))) if drawn)


def batch_units(tasks: Iterable[RunTask], batch_size: int,
                workers: int = 1) -> tuple[list[tuple], dict[int, list[int]]]:
    """The executor's tasks: the runs of each plant (the surrogate, JSBSim) in tuples of up to
    batch_size (in index order), one plant a tuple; runs with pop-up threats alone (_batchable).
    Returns the tasks, (index, run) for a run alone and (key, runs, n) for a batch of n runs (its
    wall-clock limit their n limits together: executors.task_parts), and {key: run indices} of the
    batches (keys < 0).

    Balanced for `workers` workers: each plant's runs fill rounds of `workers` batches of
    batch_size, and the rest is split evenly over the workers (batches one run apart at most, none
    below sim.flight.fly's MIN_BATCH where the rest allows), so the last round keeps every worker
    busy: 300 runs, batch_size 64, 2 workers give 64, 64, 64, 64, 22, 22 (not a last batch of 44
    that one worker flies while the other waits). A run's result does not depend on its batch
    (sim.loop.batch)."""
    tasks = list(tasks)
    workers = max(1, workers)
    batch_size = max(1, batch_size)  # 0 or 1: every run alone
    kinds = {t.index: _plant(t) for t in tasks if _batchable(t)} if batch_size > 1 else {}
    sizes: dict[str, list[int]] = {}
    for kind in ("linear", "jsbsim"):  # each plant's runs in batches of their own
        n = sum(1 for k in kinds.values() if k == kind)
        full = n // (workers * batch_size) * workers
        rest = n - full * batch_size
        k = max(1, min(workers, rest // MIN_BATCH), -(-rest // batch_size)) if rest else 0
        sizes[kind] = [batch_size] * full + [rest // k + (j < rest % k) for j in range(k)]
    units: list[tuple] = []
    members: dict[int, list[int]] = {}
    chunks: dict[str, list[RunTask]] = {kind: [] for kind in sizes}
    closed = dict.fromkeys(sizes, 0)

    for t in tasks:
        kind = kinds.get(t.index)
        if kind not in sizes:
            units.append((t.index, t))
            continue
        chunk = chunks[kind]
        chunk.append(t)
        if len(chunk) == sizes[kind][closed[kind]]:
            key = -1 - len(members)
            members[key] = [c.index for c in chunk]
            units.append((key, tuple(chunk), len(chunk)))
            chunk.clear()
            closed[kind] += 1
    return units, members


def split_outcome(outcome: Outcome, members: dict[int, list[int]]) -> list[Outcome]:
    """A run's outcome as it is; a batch's as one outcome per run (its wall and CPU time split
    evenly, its log with each), or [] when the batch failed (crashed, killed, raised): its runs are
    then flown again one by one."""
    if outcome.index >= 0:
        return [outcome]
    if outcome.status != OUTCOME_DONE:
        return []
    runs = members[outcome.index]
    n = len(runs)
    cpu = None if outcome.cpu_time_s is None else outcome.cpu_time_s / n
    return [Outcome(i, OUTCOME_DONE, value=v, wall_time_s=outcome.wall_time_s / n, log=outcome.log, cpu_time_s=cpu)
            for i, v in zip(runs, outcome.value)]


class PlanCache:
    """Take-off plans of this process by their planning inputs (the arguments plan_scenario hands
    the planner: algorithm, map, start pose, goal, goal heading, planner parameters, and the
    wind-aware planner with its known wind), so runs that differ only in what the planner does
    not read (turbulence, gusts, sensors, seeds, plant) share one plan.

    The take-off plan is limited by planner.time_limit_s, a wall-clock limit (max_expansions is
    unset), so only a plan whose whole computation took less than that limit is kept: no search
    inside it can have reached the limit (each started after the call began and was checked
    before it ended), so it is the deterministic plan of those inputs, the one the run computes
    itself. A plan that came near the limit is used by its own run only. Keys are pickles:
    equal bytes mean equal inputs (a -0.0 or a NaN can only cost a miss)."""

    def __init__(self, size: int = 64):
        self.size = size
        self._plans: OrderedDict[bytes, object] = OrderedDict()
        self.hits = self.misses = 0

    @staticmethod
    def key(sc) -> bytes:
        algorithm = sc.spec.planner.algorithm
        fn = None if algorithm == "standard" else sc.planner_fn()
        return pickle.dumps((algorithm, sc.world(), sc.start_pose(), sc.goal_ne_m(), sc.goal_heading_rad(),
                             sc.planner_params(), fn), protocol=pickle.HIGHEST_PROTOCOL)

    def plan(self, sc):
        """plan_scenario(sc), from the cache when its inputs were planned before; None without a goal."""
        if sc.spec.goal is None:
            return None
        key = self.key(sc)
        plan = self._plans.get(key)
        if plan is not None:
            self.hits += 1
            self._plans.move_to_end(key)
            return plan
        self.misses += 1
        planner_kernels.warm_up()  # the compiler must not count against the time below
        t0 = time.perf_counter()
        plan = plan_scenario(sc)
        if time.perf_counter() - t0 < sc.planner_params().time_limit_s:
            self._plans[key] = plan
            if len(self._plans) > self.size:
                self._plans.popitem(last=False)
        return plan


PLANS = PlanCache()  # one per worker process


class WarmUp(NamedTuple):
    """What warm_worker flies: the campaign's first run, on each plant its runs draw."""

    task: RunTask
    plants: tuple[str, ...] = ("linear", "jsbsim")


def warm_worker(warm: WarmUp | RunTask | None) -> None:
    """Once per worker, before its first run (LocalExecutor's warm): load the compiled planner, FCC
    and lockstep kernels (both plants fly in lockstep batches), the JSBSim model files when JSBSim
    is drawn, and fly the campaign's first run for one second on each plant drawn, so every lazy
    import, numba cache load and one-off table (the linear plant's discretisation) is paid here
    and no run's clock or wall-clock limit includes it (a plant no run draws is not loaded: a
    surrogate campaign's workers never load JSBSim). A bare RunTask warms both plants."""
    warm = WarmUp(warm) if isinstance(warm, RunTask) else warm
    plants = warm.plants if warm is not None else ("linear", "jsbsim")
    planner_kernels.warm_up()
    fcc.warm_up()
    lockstep.warm_up()
    if "jsbsim" in plants:
        open_fdm(1.0 / 200.0)
    if warm is None:
        return
    try:
        sc = run_scenario(warm.task)
    except InputError:
        return
    for plant in plants:
        fly_scenario(sc.with_overrides({"duration_s": 1.0}), plant=plant, seed=warm.task.seed)


def decimated_track(traj) -> dict[str, np.ndarray]:
    n = len(traj)
    keep = np.arange(0, n, TRACK_EVERY)
    if n and keep[-1] != n - 1:
        keep = np.append(keep, n - 1)  # always keep the last row: where the run ended
    return {c: np.asarray(traj[c], dtype=float)[keep] for c in TRACK_COLUMNS if c in traj.columns}


# ----- judging a run ----------------------------------------------------------------------------
def _finite_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def judge_run(spec: CampaignSpec, status: str, metrics: dict) -> list[str]:
    """Reasons run fails the per-run criteria (empty = pass)."""
    rc = spec.criteria.run
    out = []
    if status not in rc.statuses:
        out.append(f"status {status}")
    if status in (RUN_WORKER_CRASH, RUN_WALL_TIMEOUT, RUN_ERROR, RUN_BAD_INPUT):
        return out
    if rc.reached_goal and not metrics.get("reached_goal", False):
        out.append("goal not reached")
    if rc.expectations_held and not metrics.get("expectations_held", False):
        out.append("scenario expectations failed")
    for name, band in rc.bands.items():
        v = metrics.get(name)
        if not band.holds(v if _finite_number(v) else None):
            lim = " ".join(f"{k} {getattr(band, k):g}" for k in ("min", "max") if getattr(band, k) is not None)
            out.append(f"{name} {v if v is None else format(v, '.3g')} outside [{lim}]")
    return out


def flight_status(metrics: dict) -> tuple[str, str | None]:
    """A flown run's status as the campaign counts it, and why it is not the flight's own: a
    flight that reports ok (or timeout) with non-finite metrics did not fly a real path."""
    status = str(metrics.get("status", "ok"))
    names = _MUST_BE_FINITE + (_XTE_METRICS if metrics.get("plan_status", "ok") == "ok" else ())
    bad = [k for k in names if k in metrics and not _finite_number(metrics[k])]
    if status in ("ok", "timeout") and bad:
        return RUN_NONFINITE, f"non-finite metrics: {', '.join(bad)}"
    return status, None


def record_from_outcome(spec: CampaignSpec, task: RunTask, outcome: Outcome) -> tuple[dict, dict | None]:
    """The run file's content (and the track, when there is one) for an executor outcome."""
    rec: dict[str, Any] = {"index": task.index, "seed": task.seed, "overrides": task.overrides,
                           "outcome": outcome.status, "wall_time_s": outcome.wall_time_s,
                           "cpu_time_s": outcome.cpu_time_s, "error": outcome.error,
                           "log": log_path(Path("."), task.index).name if outcome.log.strip() else None}
    track = None
    metrics: dict = {}
    if outcome.status == OUTCOME_DONE and "bad_input" in outcome.value:
        status = RUN_BAD_INPUT
        rec["error"] = "\n".join(outcome.value["bad_input"])
    elif outcome.status == OUTCOME_DONE:
        metrics = dict(outcome.value["metrics"])
        track = outcome.value.get("track")
        status, error = flight_status(metrics)
        if error:
            rec["error"] = error
    else:
        status = _OUTCOME_STATUS[outcome.status]
        if rec["log"]:
            rec["error"] = f"{outcome.error} (its output and Python stack: runs/{rec['log']})"
    rec["status"] = status
    rec["metrics"] = metrics
    rec["failed_checks"] = judge_run(spec, status, metrics)
    rec["passed"] = not rec["failed_checks"]
    return rec, track


def tasks_for(campaign_spec: CampaignSpec, base_raw: dict, base_source: str, seeds: list[int],
              indices: Iterable[int]) -> list[RunTask]:
    return [RunTask(i, seeds[i], draw_overrides(campaign_spec, base_raw, seeds[i]), base_raw, base_source)
            for i in indices]


# ----- progress -----------------------------------------------------------------------------------
class Progress:
    """A bar redrawn in place on a terminal; one plain line per finished run otherwise. Both show
    the runs per second of this invocation and the time left at that rate."""

    def __init__(self, total: int, already: int, stream=None, clock=time.monotonic):
        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.total, self.done, self.failed = total, already, 0
        self.clock = clock
        self.start = clock()
        self.fresh = 0
        self._drawn = -1.0

    def update(self, rec: dict) -> None:
        self.done += 1
        self.fresh += 1
        self.failed += not rec["passed"]
        now = self.clock()
        elapsed = now - self.start
        left = self.total - self.done
        rate = self.fresh / elapsed if elapsed > 0 else 0.0
        eta = left / rate if rate > 0 else 0.0
        if self.tty:
            if left and now - self._drawn < 0.1:  # 10,000 fast runs: at most 10 redraws a second
                return
            self._drawn = now
            width = 30
            filled = int(width * self.done / max(1, self.total))
            self.stream.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} "
                              f"failed {self.failed}  {rate:6.2f} runs/s  eta {_clock(eta)} ")
            if left == 0:
                self.stream.write("\n")
        else:
            why = "" if rec["passed"] else f" ({'; '.join(rec['failed_checks'])})"
            if rec.get("error"):
                why += f": {str(rec['error']).strip().splitlines()[-1]}"
            self.stream.write(f"run {rec['index']} {'pass' if rec['passed'] else 'FAIL'} {rec['status']}"
                              f" {rec['wall_time_s']:.1f} s [{self.done}/{self.total}, {rate:.2f} runs/s, "
                              f"eta {_clock(eta)}]{why}\n")
        self.stream.flush()


def _clock(s: float) -> str:
    """[s] as h:mm:ss (or m:ss)."""
    s = int(round(s))
    h, m = divmod(s, 3600)
    m, sec = divmod(m, 60)
    return f"{h}:{m:02d}:{sec:02d}" if h else f"{m}:{sec:02d}"


# ----- the campaign -------------------------------------------------------------------------------
@dataclass
class CampaignResult:
    out_dir: Path
    records: list[dict]
    summary: dict
    executed: list[int] = field(default_factory=list)  # indices flown by this invocation


def run_campaign(campaign: Campaign, out_dir: Path, executor, resume: bool = False,
                 run_fn: Callable[[RunTask], dict] = fly_run, progress_stream=None,
                 stop_after: int | None = None, retry_crashed: bool = False,
                 on_ready: Callable[[], None] | None = None, batch_size: int | None = None,
                 batch_fn: Callable[[Any], Any] | None = None) -> CampaignResult:
    """Run (or resume) a campaign into out_dir and write its report.

    executor: LocalExecutor or DaskExecutor. run_fn: the module-level function each child runs
    (fly_run; tests pass their own to inject crashes). stop_after: run at most this many runs
    now (the rest stay for --resume). retry_crashed: also fly again the runs whose worker
    crashed or passed the wall-clock limit (implies resume). on_ready: called once the folder
    is locked and checked, before the first run (the command prints its banner there, so a
    refusal stays one line). batch_size: runs of one plant a worker flies in one lockstep batch
    (None: BATCH_SIZE; 1: each alone): the same results; a batch that fails (crash, wall limit,
    exception) has its runs flown again one by one with run_fn. batch_fn: what a worker runs on a
    batch (a tuple of RunTasks) or a run alone (default fly_unit; tests pass their own); without it
    only run_fn fly_run batches. The folder is locked (runs.campaign_lock) for the whole call.
    Raises InputError when out_dir holds another campaign, is being run by another process, or
    its manifest is corrupt."""
    out_dir = Path(out_dir)
    with campaign_lock(out_dir):
        return _run_locked(campaign, out_dir, executor, resume or retry_crashed, run_fn, progress_stream, stop_after,
                           retry_crashed, on_ready, BATCH_SIZE if batch_size is None else batch_size,
                           batch_fn if batch_fn is not None else (fly_unit if run_fn is fly_run else None))


RETRIED_STATUSES = (RUN_WORKER_CRASH, RUN_WALL_TIMEOUT)  # what --retry-crashed flies again


def _run_locked(campaign: Campaign, out_dir: Path, executor, resume: bool, run_fn, progress_stream,
                stop_after: int | None, retry_crashed: bool, on_ready, batch_size: int, batch_fn) -> CampaignResult:
    spec = campaign.spec
    seeds = run_seeds(spec.master_seed, spec.n_runs)
    rhash = runs_hash(spec, campaign.base_raw)
    base_raw = _open_manifest(campaign, out_dir, seeds, rhash, executor, resume)
    if on_ready is not None:
        on_ready()
    base_source = str(campaign.base_path)
    say = progress_stream or sys.stderr
    done: dict[int, dict] = {}
    refly: list[str] = []
    for i in range(spec.n_runs):
        rec, why = read_checked_run(out_dir, i, seeds[i], rhash)
        if why is not None:
            refly.append(f"{run_path(out_dir, i)}: {why}: flown again")
        elif rec is not None and retry_crashed and rec["status"] in RETRIED_STATUSES:
            refly.append(f"{run_path(out_dir, i)}: {rec['status']}: flown again (--retry-crashed)")
        elif rec is not None:
            done[i] = rec
    for line in refly[:10]:
        say.write(line + "\n")
    if len(refly) > 10:
        say.write(f"... and {len(refly) - 10} more run files flown again\n")
    todo = [i for i in range(spec.n_runs) if i not in done]
    if stop_after is not None:
        todo = todo[:stop_after]
    tasks = {t.index: t for t in tasks_for(spec, base_raw, base_source, seeds, todo)}
    progress = Progress(spec.n_runs, len(done), progress_stream)
    executed = []
    if isinstance(executor, LocalExecutor) and executor.warm is None and tasks:
        # each warm worker flies the first run briefly on each plant the runs draw, before its first run (warm_worker)
        executor = executor.with_warm((warm_worker, WarmUp(next(iter(tasks.values())), plants_drawn(tasks.values()))))
    units, members = batch_units(tasks.values(), batch_size if batch_fn is not None else 1,
                                 getattr(executor, "workers", 1))
    again: list[int] = []  # the runs of batches that failed, flown again one by one
    # the report's imports and base drawing, in a thread while the workers start and fly (report.ReportPreparation)
    # (and its plot helper process, which draws some of the figures beside this process: report.PlotHelper)
    prepared = ReportPreparation(spec, base_raw, base_source) if len(done) + len(tasks) == spec.n_runs else None
    try:
        try:
            with RunWriter(out_dir) as writer:  # the run files are written beside this loop (runs.RunWriter)
                for unit in executor.run(batch_fn if members else run_fn, units):
                    outcomes = split_outcome(unit, members)
                    if not outcomes:
                        again.extend(members[unit.index])
                    for outcome in outcomes:
                        _record_run(spec, tasks[outcome.index], outcome, rhash, writer, done, executed, progress)
                if again:
                    say.write(f"{len(again)} runs of lockstep batches that failed are flown again one by one\n")
                    for outcome in executor.run(run_fn, ((i, tasks[i]) for i in sorted(again))):
                        _record_run(spec, tasks[outcome.index], outcome, rhash, writer, done, executed, progress)
        except BaseException:
            if prepared is not None:  # a campaign that fails starts no plot helper (and its thread ends with it)
                prepared.close()
            raise
        if prepared is not None:  # its thread ends with this campaign, not in a later one; its error, if any,
            prepared.wait()  # is raised by write_report (a campaign without its report does not draw it)
        records = [done[i] for i in range(spec.n_runs) if i in done]
        summary = {}
        if len(records) == spec.n_runs:
            summary = write_report(out_dir, spec, records, base_raw, base_source, prepared)
    finally:
        if prepared is not None:
            prepared.close()  # the plot helper ends with its campaign, reported or not
    return CampaignResult(out_dir, records, summary, executed)


def _record_run(spec: CampaignSpec, task: RunTask, outcome: Outcome, rhash: str, writer: RunWriter, done: dict,
                executed: list, progress: Progress) -> None:
    """Hand a finished run's file (and track, log) to the writer and count it."""
    rec, track = record_from_outcome(spec, task, outcome)
    rec["runs_hash"] = rhash
    writer.put(rec, track, outcome.log)
    done[outcome.index] = rec
    executed.append(outcome.index)
    progress.update(rec)


def _open_manifest(campaign: Campaign, out_dir: Path, seeds: list[int], rhash: str, executor, resume: bool) -> dict:
    """The base scenario data the runs fly (as the manifest holds it): the manifest written for a
    new folder, or the folder's own checked against this campaign on resume (and rewritten when
    --runs changed the number of runs)."""
    spec = campaign.spec
    manifest_path = out_dir / "manifest.json"
    if not os.path.lexists(manifest_path):
        write_json_atomic(manifest_path, build_manifest(campaign, seeds, executor.describe()))
        return read_manifest(out_dir)["base_scenario"]  # exactly what replay will read back
    old = read_manifest(out_dir)
    if not resume:
        raise InputError([Problem(str(out_dir), None, "", "already holds a campaign: pass --resume to finish it, "
                                  "or choose another --out")])
    same = old["runs_hash"] == rhash if "runs_hash" in old else old["config_hash"] == campaign.config_hash()
    if not same:
        raise InputError([Problem(str(out_dir), None, "", "the campaign or its base scenario changed since this "
                                  "folder was started (config hash differs); use another --out")])
    if old["run_seeds"] != run_seeds(old["master_seed"], old["n_runs"]):
        raise InputError([Problem(str(manifest_path), None, "run_seeds",
                                  "do not follow from master_seed (edited manifest?)")])
    if old["n_runs"] != spec.n_runs:  # --runs: the same runs, more or fewer of them
        write_json_atomic(manifest_path, {**old, "n_runs": spec.n_runs, "run_seeds": seeds,
                                          "config_hash": campaign.config_hash(),
                                          "campaign": spec.model_dump(mode="json")})
    return old["base_scenario"]


def with_runs(campaign: Campaign, n_runs: int) -> Campaign:
    """The campaign with n_runs runs (`--runs`); InputError (one line) outside the schema's range."""
    limit = next(m.le for m in CampaignSpec.model_fields["n_runs"].metadata if getattr(m, "le", None) is not None)
    if not 1 <= n_runs <= limit:
        raise InputError([Problem("--runs", None, "", f"must be 1..{limit} (a campaign's n_runs)", n_runs, True)])
    return dataclasses.replace(campaign, spec=campaign.spec.model_copy(update={"n_runs": n_runs}))


def make_executor(workers: int | None, scheduler: str | None, wall_limit_s: float):
    if scheduler is not None:
        try:
            parse_scheduler_address(scheduler)  # the command line takes tcp://HOST:PORT only
            return DaskExecutor(scheduler, wall_limit_s=wall_limit_s)
        except SchedulerError as exc:
            raise InputError([Problem("--scheduler", None, "", str(exc), scheduler, True)]) from None
        except Exception as exc:  # noqa: BLE001 - whatever Dask raises past the probe: one line
            reason = " ".join(f"{type(exc).__name__}: {exc}".split())[:200]
            raise InputError([Problem("--scheduler", None, "", f"cannot use the Dask scheduler: {reason}", scheduler,
                                      True)]) from None
    # the forkserver imports these once; each worker is forked from it, warms up (warm_worker) and flies many runs
    return LocalExecutor(workers=workers, wall_limit_s=wall_limit_s, context="forkserver",
                         preload=("skyscout.sim.campaign.runner", "skyscout.sim.flight.fly"))


# ----- replay -------------------------------------------------------------------------------------
def replay_task(out_dir: Path, index: int) -> RunTask:
    """Run `index` of the campaign in out_dir, rebuilt from the manifest alone (seed, overrides,
    base scenario data), so it flies exactly as it did in the campaign."""
    m = read_manifest(out_dir)
    if not 0 <= index < m["n_runs"]:
        raise InputError([Problem("--run", None, "", f"the campaign has runs 0..{m['n_runs'] - 1}", index, True)])
    spec = manifest_spec(out_dir, m)
    seeds = m["run_seeds"]
    if seeds != run_seeds(spec.master_seed, spec.n_runs)[:len(seeds)]:
        raise InputError([Problem(str(out_dir / "manifest.json"), None, "run_seeds",
                                  "do not follow from master_seed (edited manifest?)")])
    return tasks_for(spec, m["base_scenario"], m["base_file"], seeds, [index])[0]


def manifest_spec(out_dir: Path, manifest: dict) -> CampaignSpec:
    """The campaign spec a manifest holds (its run criteria judge a replay); InputError (one
    line) when it does not validate (an edited or corrupt manifest)."""
    try:
        return CampaignSpec.model_validate(manifest["campaign"], strict=False)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(x) for x in err.get("loc", ()))
        raise InputError([Problem(str(out_dir / "manifest.json"), None, f"campaign.{where}".rstrip("."),
                                  f"{err.get('msg', 'invalid')} (corrupt manifest?)")]) from None
