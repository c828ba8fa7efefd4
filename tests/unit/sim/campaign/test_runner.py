"""Campaign execution: crash/hang isolation, atomic per-run results, kill + resume, replay
bit-identical, Dask and local identical, exit codes.

Failure injection is done by the tests' own module-level run functions handed to the executor
API (the product has no switch for it). Flights are short linear-plant runs to stay fast."""

from __future__ import annotations

import ctypes
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from skyscout.sim.campaign.executors import (
    OUTCOME_CRASHED,
    OUTCOME_DONE,
    OUTCOME_ERROR,
    OUTCOME_WALL_TIMEOUT,
    LocalExecutor,
    run_isolated,
)
from skyscout.sim.campaign.runner import (
    RUN_NONFINITE,
    RUN_WALL_TIMEOUT,
    RUN_WORKER_CRASH,
    TIMING_METRICS,
    fly_run,
    replay_task,
    run_campaign,
)
from skyscout.sim.campaign.runs import read_manifest, read_run, read_track, run_path
from skyscout.sim.config.campaign_spec import load_campaign, run_seeds
from skyscout.sim.core import resources

BASE = (resources.scenario_dir() / "map1-heading0.yaml").as_posix()
HANG_S = 120.0  # a "hang": far beyond every wall limit used here
# What the forkserver imports once (it is started by the first executor of the session), so a
# child's wall-clock limit is not spent importing this module and the flight code.
PRELOAD = ("skyscout.sim.campaign.runner", "skyscout.sim.flight.fly", __name__)


# ----- tasks the executor tests run (module level, so a child process can import them) ----------
def fault_task(i: int) -> dict:
    print(f"pid={os.getpid()}", flush=True)  # which worker ran it, read back from the task's log
    if i == 1:
        ctypes.string_at(0)  # null-pointer read: SIGSEGV
    if i == 2:
        os.abort()  # SIGABRT, as a failed C++ assertion in JSBSim would
    if i == 3:
        time.sleep(HANG_S)
    if i == 4:
        raise ValueError("bad run")
    if i == 5:
        os._exit(3)
    return {"square": float(i * i), "pid": os.getpid()}


def test_local_executor_isolates_every_kind_of_failure():
    """GIVEN 10 tasks of which one segfaults, one aborts, one hangs, one raises and one exits,
    WHEN they run 2 at a time with a 2 s wall limit, THEN each failure has its own status and
    all 5 other results are kept."""
    # the forkserver imports this module once, so the limit is not spent importing it per child
    ex = LocalExecutor(workers=2, wall_limit_s=2.0, preload=PRELOAD)
    t0 = time.monotonic()
    order = list(ex.run(fault_task, [(i, i) for i in range(10)]))  # completion order
    wall = time.monotonic() - t0
    out = {o.index: o for o in order}
    assert sorted(out) == list(range(10))
    assert out[1].status == OUTCOME_CRASHED and "SIGSEGV" in out[1].error
    assert out[2].status == OUTCOME_CRASHED and "SIGABRT" in out[2].error
    assert "fault_task" in out[1].log and "Segmentation fault" in out[1].log  # faulthandler's stack
    assert out[3].status == OUTCOME_WALL_TIMEOUT and out[3].wall_time_s >= 2.0
    assert "fault_task" in out[3].log  # where the hung task was stuck when it was killed
    assert out[4].status == OUTCOME_ERROR and "ValueError: bad run" in out[4].error
    assert out[5].status == OUTCOME_CRASHED and "code 3" in out[5].error
    good = [0, 6, 7, 8, 9]
    assert all(out[i].status == OUTCOME_DONE and out[i].value["square"] == i * i for i in good)
    assert wall < HANG_S / 4  # the hang was killed, not waited for
    # warm workers: several tasks per process, each with its own log, and no task in a process
    # after a failure in it (the worker is replaced)
    pid = {o.index: int(o.log.split("pid=")[1].split()[0]) for o in order}
    assert all(o.log.count("pid=") == 1 for o in order)
    assert all(out[i].value["pid"] == pid[i] for i in good)
    assert len({pid[i] for i in good}) < len(good)
    for k, o in enumerate(order):
        if o.status != OUTCOME_DONE:
            assert all(pid[later.index] != pid[o.index] for later in order[k + 1:]), o.index


def test_a_process_per_task_when_asked():
    """max_tasks_per_worker=1: every task in a fresh process (the isolation of issue 7)."""
    ex = LocalExecutor(workers=2, wall_limit_s=10.0, preload=PRELOAD, max_tasks_per_worker=1)
    out = list(ex.run(fault_task, [(i, i) for i in (0, 6, 7, 8)]))
    assert len({o.value["pid"] for o in out}) == 4


def slow_warm(seconds: float) -> None:
    time.sleep(seconds)


def failing_warm(_) -> None:
    raise RuntimeError("no model here")


def test_warm_up_is_not_charged_to_the_wall_limit():
    """GIVEN a 1.5 s warm-up and a 1 s wall limit, THEN the tasks still finish: the limit starts when
    a task is handed to a warm worker, and each worker warms up once, not per task."""
    ex = LocalExecutor(workers=2, wall_limit_s=1.0, preload=PRELOAD, warm=(slow_warm, 1.5))
    t0 = time.monotonic()
    out = list(ex.run(fault_task, [(i, i) for i in (0, 6, 7, 8, 9, 10)]))
    assert all(o.status == OUTCOME_DONE for o in out) and len(out) == 6
    assert time.monotonic() - t0 < 6 * 1.5  # not a warm-up per task
    assert max(o.wall_time_s for o in out) < 1.0


def test_a_task_gets_its_share_of_the_wall_limit():
    """GIVEN two tasks that each take 2 s under a 1 s wall limit WHEN one is given as (index, arg,
    share 4), as a lockstep batch of 4 runs is (executors.task_parts), THEN it finishes within its
    4 s and the other, with the default share of 1, is killed at 1 s."""
    ex = LocalExecutor(workers=2, wall_limit_s=1.0, preload=PRELOAD)
    out = {o.index: o for o in ex.run(slow_warm, [(0, 2.0), (1, 2.0, 4)])}
    assert out[0].status == OUTCOME_WALL_TIMEOUT and 1.0 <= out[0].wall_time_s < 2.0
    assert out[1].status == OUTCOME_DONE and out[1].wall_time_s >= 2.0


def test_a_warm_up_that_always_fails_stops_the_run():
    from skyscout.sim.campaign.executors import WorkerStartError

    ex = LocalExecutor(workers=1, wall_limit_s=10.0, preload=PRELOAD, warm=(failing_warm, None))
    with pytest.raises(WorkerStartError, match="no model here"):
        list(ex.run(fault_task, [(0, 0)]))


def test_run_isolated_gives_the_same_statuses():
    """The subprocess path (what each Dask task runs) classifies failures like the local pool."""
    assert run_isolated(fault_task, 1, 1, 10.0).status == OUTCOME_CRASHED
    hung = run_isolated(fault_task, 3, 3, 1.0)
    assert hung.status == OUTCOME_WALL_TIMEOUT and hung.wall_time_s < 10.0
    assert "ValueError" in run_isolated(fault_task, 4, 4, 10.0).error
    ok = run_isolated(fault_task, 7, 7, 10.0)
    assert ok.status == OUTCOME_DONE and ok.value["square"] == 49.0



def test_run_isolated_is_not_shadowed_by_a_package_in_the_current_folder(tmp_path, monkeypatch):
    """GIVEN a worker whose current folder holds a planted `skyscout/` and `sim/` package, and
    whose path starts with that folder (as a Dask worker's may) WHEN a task runs isolated THEN
    the child imports the real package: the task's result comes back, the planted code never ran."""
    marker = tmp_path / "planted-ran"
    for pkg in ("skyscout", "sim"):
        (tmp_path / pkg / "sim" / "campaign").mkdir(parents=True)
        for init in ("__init__.py", "sim/__init__.py", "sim/campaign/__init__.py"):
            (tmp_path / pkg / init).write_text(f"open({str(marker)!r}, 'a').write('{pkg} ')\nraise SystemExit(7)\n")
        (tmp_path / pkg / "sim" / "campaign" / "executors.py").write_text(
            f"open({str(marker)!r}, 'a').write('{pkg}.executors ')\nraise SystemExit(7)\n")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "path", ["", str(tmp_path)] + sys.path)
    ok = run_isolated(fault_task, 7, 7, 30.0)
    assert ok.status == OUTCOME_DONE and ok.value["square"] == 49.0, ok.log
    assert not marker.exists()

# ----- campaigns -----------------------------------------------------------------------------------
CAMPAIGN = f"""\
name: small
base: {BASE}
n_runs: {{n_runs}}
master_seed: 4242
wall_limit_s: {{wall_limit_s}}
overrides: {{{{plant: linear, duration_s: {{duration_s}}}}}}
dispersions:
  wind:
    speed_mps: {{{{uniform: [0, 5]}}}}
    from_deg: {{{{uniform: [0, 360]}}}}
    turbulence: {{{{choice: [none, light]}}}}
  start: {{{{north_offset_m: {{{{uniform: [-20, 20]}}}}, heading_offset_deg: {{{{uniform: [-30, 30]}}}}}}}}
criteria:
  run:
    reached_goal: false
    statuses: [ok, timeout]
  campaign: {{{{pass_rate_min: {{pass_rate_min}}, bound: point}}}}
"""


def write_campaign(folder: Path, n_runs=4, duration_s=15.0, wall_limit_s=60.0, pass_rate_min=0.0) -> Path:
    p = folder / "c.yaml"
    p.write_text(CAMPAIGN.format(n_runs=n_runs, duration_s=duration_s, wall_limit_s=wall_limit_s,
                                 pass_rate_min=pass_rate_min))
    return p


def faulty_fly(task) -> dict:
    """The real flight, except run 1 segfaults, run 2 hangs and run 3 reports NaN metrics."""
    if task.index == 1:
        ctypes.string_at(0)
    if task.index == 2:
        time.sleep(HANG_S)
    out = fly_run(task)
    if task.index == 3:
        out["metrics"]["xte_rms_m"] = math.nan
    return out


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    """One small campaign flown with the real fly_run (run by several tests)."""
    pytest.importorskip("skyscout.sim.flight.fly")
    folder = tmp_path_factory.mktemp("campaign")
    c = load_campaign(write_campaign(folder, n_runs=3, duration_s=10.0))
    result = run_campaign(c, folder / "out", LocalExecutor(workers=2, wall_limit_s=60.0, preload=PRELOAD))
    return c, result


def test_campaign_writes_every_output(flown):
    c, result = flown
    out = result.out_dir
    m = read_manifest(out)
    assert m["run_seeds"] == run_seeds(4242, 3) and m["config_hash"] == c.config_hash()
    assert m["versions"]["numpy"] and "revision" in m["git"] and m["platform"]["machine"]
    for i in range(3):
        rec = read_run(out, i)
        assert rec["seed"] == m["run_seeds"][i] and rec["status"] in ("ok", "timeout")
        assert read_track(out, i)["pos_n_m"].size > 10
    rows = (out / "metrics.csv").read_text().strip().splitlines()
    assert len(rows) == 1 + 3
    s = json.loads((out / "summary.json").read_text())
    assert s["n_runs"] == 3 and "p95" in s["percentiles"]["xte_max_m"] and len(s["worst_runs"]) == 3
    assert (out / "plots" / "trajectories.png").is_file()
    assert s["recording"] == "campaign.rrd" and (out / "campaign.rrd").stat().st_size > 1000
    assert not list(out.glob("runs/.*"))  # no temp files left behind by the atomic writes


def test_replay_is_bit_identical(flown, tmp_path):
    """Replay of run 1 in this process equals what the campaign's child process flew: every
    metric and the recorded track, exactly (float64 through JSON and .npz round-trip exactly)."""
    from skyscout.sim.campaign.runner import run_scenario
    from skyscout.sim.flight.fly import fly_scenario

    _, result = flown
    task = replay_task(result.out_dir, 1)
    again = fly_scenario(run_scenario(task), seed=task.seed)
    rec = read_run(result.out_dir, 1)
    for k, v in rec["metrics"].items():
        if k in TIMING_METRICS:
            continue
        assert again.metrics[k] == v or (v is None and not math.isfinite(again.metrics[k])), k
    stored = read_track(result.out_dir, 1)
    from skyscout.sim.campaign.runner import decimated_track

    now = decimated_track(again.trajectory)
    for col, arr in stored.items():
        np.testing.assert_array_equal(now[col], arr, err_msg=col)  # bit-identical, no tolerance


def test_replay_command_writes_flight_outputs(flown, tmp_path):
    from skyscout.sim.cli.main import main

    _, result = flown
    code = main(["replay", str(result.out_dir), "--run", "0", "--out", str(tmp_path / "r0")])
    assert code in (0, 1)
    m = json.loads((tmp_path / "r0" / "metrics.json").read_text())
    assert m["seed"] == read_run(result.out_dir, 0)["seed"]
    assert (tmp_path / "r0" / "trajectory.csv").is_file()
    assert main(["replay", str(result.out_dir), "--run", "3"]) == 2  # only runs 0..2 exist


def test_failures_in_a_campaign_are_recorded_and_the_rest_kept(tmp_path):
    pytest.importorskip("skyscout.sim.flight.fly")
    c = load_campaign(write_campaign(tmp_path, n_runs=5, duration_s=4.0, wall_limit_s=5.0))
    result = run_campaign(c, tmp_path / "out",
                          LocalExecutor(workers=2, wall_limit_s=c.spec.wall_limit_s, preload=PRELOAD),
                          run_fn=faulty_fly)
    status = {r["index"]: r["status"] for r in result.records}
    assert status[1] == RUN_WORKER_CRASH and status[2] == RUN_WALL_TIMEOUT and status[3] == RUN_NONFINITE
    assert status[0] in ("ok", "timeout") and status[4] in ("ok", "timeout")
    assert not any(read_run(result.out_dir, i)["passed"] for i in (1, 2, 3))
    assert "faulty_fly" in (result.out_dir / "runs" / "run_00001.log").read_text()  # the segfault's stack
    assert "run_00001.log" in read_run(result.out_dir, 1)["error"]
    assert result.summary["statuses"][RUN_WORKER_CRASH] == 1
    worst = [w["index"] for w in result.summary["worst_runs"][:3]]
    assert sorted(worst) == [1, 2, 3]


def test_kill_then_resume_neither_repeats_nor_skips(tmp_path):
    """GIVEN the campaign process killed (SIGKILL) after its first run finished, WHEN resumed,
    THEN it flies exactly the runs without a result, leaves the finished run files untouched, and
    the result equals the same campaign flown without interruption.

    Eight runs, not the `flown` fixture's three: the run writer writes whatever runs finished
    while it wrote the last group, so with three short runs the other two could be written within
    the few milliseconds between run 0's file appearing and the kill (one clean-clone CI run in
    several). Seven more runs of flight are far longer than that window."""
    pytest.importorskip("skyscout.sim.flight.fly")
    c = load_campaign(write_campaign(tmp_path, n_runs=8, duration_s=10.0))
    n = c.spec.n_runs
    clean = run_campaign(c, tmp_path / "clean", LocalExecutor(workers=2, wall_limit_s=60.0, preload=PRELOAD))
    out = tmp_path / "out"
    # --batch 1: the runs are written one by one (a lockstep batch writes its run files in one burst)
    proc = subprocess.Popen([sys.executable, "-m", "skyscout.sim.cli.main", "campaign", c.source, "--out", str(out),
                             "--workers", "1", "--batch", "1"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and not run_path(out, 0).exists():
            time.sleep(0.005)
        os.killpg(proc.pid, signal.SIGKILL)  # the campaign and its run processes, at once
    finally:
        proc.wait(timeout=30)
    done_before = {i for i in range(n) if read_run(out, i) is not None}
    assert 1 <= len(done_before) < n, "the kill came too late to test resume"
    stamps = {i: run_path(out, i).stat().st_mtime_ns for i in done_before}
    result = run_campaign(c, out, LocalExecutor(workers=2, preload=PRELOAD), resume=True)
    assert sorted(result.executed) == sorted(set(range(n)) - done_before)
    assert {i: run_path(out, i).stat().st_mtime_ns for i in done_before} == stamps
    assert [r["index"] for r in result.records] == list(range(n))
    for a, b in zip(result.records, clean.records):
        ma = {k: v for k, v in a["metrics"].items() if k not in TIMING_METRICS}
        mb = {k: v for k, v in b["metrics"].items() if k not in TIMING_METRICS}
        assert (a["index"], a["seed"], a["overrides"], ma) == (b["index"], b["seed"], b["overrides"], mb)


def _processes_with(mark: str) -> list[int]:
    """The live (not zombie) processes whose environment holds mark (Linux /proc)."""
    found = []
    for d in Path("/proc").iterdir():  # a process may end while it is read: OSError
        try:
            if d.name.isdigit() and mark.encode() in (d / "environ").read_bytes() \
                    and (d / "stat").read_text().rsplit(")", 1)[1].split()[0] != "Z":
                found.append(int(d.name))
        except OSError:
            continue
    return found


@pytest.mark.skipif(not Path("/proc/self/environ").exists(), reason="finds the processes through /proc")
def test_a_killed_campaign_process_leaves_no_process_behind(tmp_path):
    """GIVEN `skyscout campaign` flying, with its forkserver, warm workers and the report's plot
    helper, WHEN only the campaign process is killed (SIGKILL, as `kill -9 PID` does) THEN within
    10 s none of the processes it started is left (each notices its end of a pipe close)."""
    c = load_campaign(write_campaign(tmp_path, n_runs=60, duration_s=150.0))
    mark = f"SKYSCOUT_TEST_MARK={os.getpid()}-{time.monotonic_ns()}"
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "skyscout.sim.cli.main", "campaign", c.source, "--out", str(out),
                             "--workers", "2", "--batch", "1"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env={**os.environ, mark.split("=")[0]: mark.split("=")[1]}, start_new_session=True)
    try:
        # the campaign, multiprocessing's resource tracker, the forkserver, two workers, the plot helper
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and len(started := _processes_with(mark)) < 6:
            time.sleep(0.05)
        assert len(started) == 6 and proc.poll() is None, started  # else the campaign ended before the kill
        proc.kill()
        proc.wait(timeout=30)
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline and _processes_with(mark):
            time.sleep(0.05)
        assert _processes_with(mark) == []
    finally:
        for pid in _processes_with(mark):
            os.kill(pid, signal.SIGKILL)


def test_dask_and_local_give_the_same_results(flown, tmp_path):
    distributed = pytest.importorskip("distributed")
    c, local = flown
    from skyscout.sim.campaign.runner import make_executor

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl:
        ex = make_executor(None, cl.scheduler_address, 60.0)
        try:
            dask = run_campaign(c, tmp_path / "dask", ex)
        finally:
            ex.close()
    for a, b in zip(local.records, dask.records):
        ma = {k: v for k, v in a["metrics"].items() if k not in TIMING_METRICS}
        mb = {k: v for k, v in b["metrics"].items() if k not in TIMING_METRICS}
        assert (a["index"], a["seed"], a["status"], ma) == (b["index"], b["seed"], b["status"], mb)
    for i in range(c.spec.n_runs):
        for col, arr in read_track(local.out_dir, i).items():
            np.testing.assert_array_equal(read_track(dask.out_dir, i)[col], arr)


def test_exit_codes(tmp_path):
    """0 when the criteria hold, 1 when they fail, 2 for a bad campaign or a used folder."""
    pytest.importorskip("skyscout.sim.flight.fly")
    from skyscout.sim.cli.main import main

    ok = write_campaign(tmp_path, n_runs=1, duration_s=3.0)
    assert main(["campaign", str(ok), "--out", str(tmp_path / "a"), "--workers", "2"]) == 0
    assert main(["campaign", str(ok), "--out", str(tmp_path / "a")]) == 2  # holds a campaign, no --resume
    assert main(["campaign", str(ok), "--out", str(tmp_path / "a"), "--resume"]) == 0  # nothing left to fly
    (tmp_path / "strict").mkdir()
    # 1 pass of 1: the Wilson 95 % lower bound is 0.21, below a required rate of 1.0
    strict = write_campaign(tmp_path / "strict", n_runs=1, duration_s=3.0, pass_rate_min=1.0)
    strict.write_text(strict.read_text().replace("bound: point", "bound: wilson_lower"))
    assert main(["campaign", str(strict), "--out", str(tmp_path / "b")]) == 1
    bad = tmp_path / "bad.yaml"
    bad.write_text(ok.read_text().replace("n_runs: 1", "n_runs: zero"))
    assert main(["campaign", str(bad)]) == 2


class _Stream:
    def __init__(self, tty: bool):
        self.tty, self.text = tty, ""

    def isatty(self) -> bool:
        return self.tty

    def write(self, s: str) -> None:
        self.text += s

    def flush(self) -> None:
        pass


def test_progress_is_a_bar_on_a_terminal_and_lines_otherwise():
    """Both show runs/s of this invocation and the time left at that rate (2 s per run here)."""
    from skyscout.sim.campaign.runner import Progress

    recs = [{"index": i, "passed": i != 1, "status": "ok" if i != 1 else "worker_crash", "wall_time_s": 1.0,
             "failed_checks": [] if i != 1 else ["status worker_crash"], "error": None} for i in range(3)]
    tty, plain = _Stream(True), _Stream(False)
    for stream in (tty, plain):
        ticks = iter([0.0, 2.0, 4.0, 6.0])
        p = Progress(5, 1, stream, clock=lambda: next(ticks))  # one run already done (a resume)
        for r in recs:
            p.update(r)
    assert tty.text.count("\r") == 3 and "4/5" in tty.text and "failed 1" in tty.text
    assert "0.50 runs/s" in tty.text and "eta 0:02" in tty.text  # 1 run left at 0.5 runs/s
    lines = plain.text.splitlines()
    assert len(lines) == 3 and "\r" not in plain.text
    assert lines[1].startswith("run 1 FAIL worker_crash") and "[3/5, 0.50 runs/s, eta 0:04]" in lines[1]


def test_progress_bar_redraws_at_most_ten_times_a_second():
    """10,000 fast runs must not spend their time redrawing: updates within 0.1 s are folded,
    and the last one is always drawn."""
    from skyscout.sim.campaign.runner import Progress

    rec = {"index": 0, "passed": True, "status": "ok", "wall_time_s": 0.01, "failed_checks": [], "error": None}
    tty = _Stream(True)
    ticks = iter([0.0] + [0.01 * k for k in range(1, 101)])
    p = Progress(100, 0, tty, clock=lambda: next(ticks))
    for _ in range(100):
        p.update(rec)
    assert 9 <= tty.text.count("\r") <= 12 and "100/100" in tty.text and tty.text.endswith("\n")


# ----- warm workers fly as fresh processes do ---------------------------------------------------
MIXED = f"""\
name: mixed
base: {BASE}
n_runs: 6
master_seed: 777
overrides: {{duration_s: 20, sensors: {{profile: fcc}}}}
dispersions:
  plant: {{choice: [linear, jsbsim]}}
  wind:
    speed_mps: {{uniform: [0, 6]}}
    from_deg: {{uniform: [0, 360]}}
    turbulence: {{choice: [none, light]}}
"""


def fly_whole(task) -> dict:
    """fly_run's flight (plan cache included), returning the whole 50 Hz trajectory."""
    from skyscout.sim.campaign.runner import PLANS, run_scenario
    from skyscout.sim.flight.fly import fly_scenario

    sc = run_scenario(task)
    r = fly_scenario(sc, seed=task.seed, plan=PLANS.plan(sc))
    return {"metrics": r.metrics, "traj": {c: np.asarray(r.trajectory[c]) for c in r.trajectory.columns},
            "pid": os.getpid(), "plan_hits": PLANS.hits}


def _flight_equal(a: dict, b: dict) -> None:
    ma = {k: v for k, v in a["metrics"].items() if k not in TIMING_METRICS}
    mb = {k: v for k, v in b["metrics"].items() if k not in TIMING_METRICS}
    assert json.dumps(ma, sort_keys=True) == json.dumps(mb, sort_keys=True)  # NaN-safe, exact floats
    assert a["traj"].keys() == b["traj"].keys()
    for col, arr in a["traj"].items():
        np.testing.assert_array_equal(arr, b["traj"][col], err_msg=col)  # bit-identical, no tolerance


@pytest.mark.jsbsim
def test_runs_in_a_warm_worker_equal_runs_in_fresh_processes(tmp_path):
    """GIVEN 6 runs (JSBSim and linear, dispersed wind and turbulence, noisy FCC sensors), WHEN one
    warm worker flies them one after another (after its warm-up flight, each after the others,
    with the take-off plan from its cache) and each is flown again alone in a fresh interpreter
    (run_isolated: what replay does), THEN metrics and every 50 Hz trajectory column are equal."""
    pytest.importorskip("jsbsim")
    from skyscout.sim.campaign.runner import tasks_for, warm_worker
    from skyscout.sim.core.files import _jsonable

    p = tmp_path / "mixed.yaml"
    p.write_text(MIXED)
    c = load_campaign(p)
    tasks = tasks_for(c.spec, _jsonable(c.base_raw), str(c.base_path), run_seeds(777, 6), range(6))
    plants = {t.overrides["plant"] for t in tasks}
    assert plants == {"linear", "jsbsim"}, "the seed should disperse both plants"
    ex = LocalExecutor(workers=1, wall_limit_s=120.0, preload=PRELOAD, warm=(warm_worker, tasks[-1]))
    warm = {o.index: o for o in ex.run(fly_whole, [(t.index, t) for t in tasks])}
    assert all(o.status == OUTCOME_DONE for o in warm.values()), [o.error for o in warm.values()]
    assert len({o.value["pid"] for o in warm.values()}) == 1  # one process flew them all
    assert max(o.value["plan_hits"] for o in warm.values()) == 5  # planned once, 5 runs from the cache
    for t in tasks:
        fresh = run_isolated(fly_whole, t, t.index, 120.0)
        assert fresh.status == OUTCOME_DONE, fresh.error
        assert fresh.value["plan_hits"] == 0
        _flight_equal(warm[t.index].value, fresh.value)


# ----- the plan cache ------------------------------------------------------------------------------
def _plan_doc(plan) -> str:
    doc = plan.to_document()
    doc.pop("plan_time_s")  # measures the computer (TIMING_METRICS)
    return json.dumps(doc)


def test_plan_cache_gives_the_plan_a_run_computes_itself():
    """Runs that differ in what the planner does not read share a plan, equal to the one planned
    afresh; a start pose or a wind-aware planner's wind that differs is another plan."""
    from skyscout.sim.campaign.runner import PlanCache
    from skyscout.sim.config.scenario import load_scenario
    from skyscout.sim.flight.planning import plan_scenario

    base = load_scenario(BASE)
    cache = PlanCache()
    a = cache.plan(base.with_overrides({"wind": {"speed_mps": 3.0, "from_deg": 90, "turbulence": "light"}}))
    b = cache.plan(base.with_overrides({"wind": {"speed_mps": 5.0, "from_deg": 10}, "plant": "linear"}))
    assert (cache.hits, cache.misses) == (1, 1) and b is a
    assert _plan_doc(a) == _plan_doc(plan_scenario(base))
    moved = base.with_overrides({"start": {"pos_ne_m": [110, 100]}})
    assert cache.plan(moved).segments != a.segments and cache.misses == 2
    windy = {"planner": {"wind_aware": "radius"}}
    w1 = cache.plan(base.with_overrides({**windy, "wind": {"speed_mps": 4.0, "from_deg": 90}}))
    w2 = cache.plan(base.with_overrides({**windy, "wind": {"speed_mps": 4.0, "from_deg": 180}}))
    assert cache.misses == 4 and w1 is not w2  # the known wind is a planning input here
    again = base.with_overrides({**windy, "wind": {"speed_mps": 4.0, "from_deg": 180}})
    assert _plan_doc(cache.plan(again)) == _plan_doc(plan_scenario(again))
    assert cache.hits == 2


def test_plan_cache_keeps_no_plan_that_came_near_its_wall_clock_limit():
    """The take-off plan is limited in wall-clock time: a plan whose computation reached the limit
    depends on the machine's load, so it is not shared with other runs."""
    from skyscout.sim.campaign.runner import PlanCache
    from skyscout.sim.config.scenario import load_scenario

    tight = load_scenario(BASE).with_overrides({"planner": {"time_limit_s": 1e-4}})
    cache = PlanCache()
    first = cache.plan(tight)
    second = cache.plan(tight)
    assert cache.hits == 0 and cache.misses == 2 and second is not first


# ----- issue 18: the folder's lock, checked run files, --runs, --retry-crashed, replay's verdict ----
def _copy_campaign(src: Path, dst: Path) -> Path:
    import shutil

    shutil.copytree(src, dst, ignore=shutil.ignore_patterns(".lock"))
    return dst


def _one_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def test_a_second_campaign_on_the_same_folder_is_refused_at_once(flown, tmp_path, capsys):
    """GIVEN a campaign running in DIR (it holds DIR/.lock) WHEN another starts on DIR (with or
    without --resume) THEN it refuses in one line, exit 2, and touches nothing."""
    from skyscout.sim.campaign.runs import campaign_lock
    from skyscout.sim.cli.main import main

    c, result = flown
    out = _copy_campaign(result.out_dir, tmp_path / "out")
    with campaign_lock(out):
        before = {p: p.stat().st_mtime_ns for p in out.rglob("*")}
        for extra in ([], ["--resume"]):
            capsys.readouterr()
            assert main(["campaign", c.source, "--out", str(out), *extra]) == 2
            line = _one_line(capsys.readouterr().err)
            assert line.startswith(f"{out}: another campaign is running in this folder (pid {os.getpid()})")
        assert {p: p.stat().st_mtime_ns for p in out.rglob("*")} == before


def test_resume_flies_again_corrupt_and_foreign_run_files(flown, tmp_path):
    """GIVEN a finished campaign folder in which run 0's file is truncated, run 1's has another
    seed and run 2's is another campaign's (runs_hash) WHEN resumed THEN those three are flown
    again (said on the progress stream, not fatal), and the results equal the clean campaign's."""
    import io

    c, clean = flown
    out = _copy_campaign(clean.out_dir, tmp_path / "out")
    text = run_path(out, 0).read_text()
    run_path(out, 0).write_text(text[: len(text) // 2])
    rec1 = json.loads(run_path(out, 1).read_text())
    run_path(out, 1).write_text(json.dumps({**rec1, "seed": rec1["seed"] + 1}))
    rec2 = json.loads(run_path(out, 2).read_text())
    run_path(out, 2).write_text(json.dumps({**rec2, "runs_hash": "0" * 64}))
    stream = io.StringIO()
    result = run_campaign(c, out, LocalExecutor(workers=2, preload=PRELOAD), resume=True, progress_stream=stream)
    assert sorted(result.executed) == [0, 1, 2]
    said = stream.getvalue()
    assert "run_00000.json: not valid JSON" in said and "flown with another seed" in said
    assert "another campaign's run (runs_hash differs)" in said
    for a, b in zip(result.records, clean.records):
        ma = {k: v for k, v in a["metrics"].items() if k not in TIMING_METRICS}
        mb = {k: v for k, v in b["metrics"].items() if k not in TIMING_METRICS}
        assert (a["index"], a["seed"], ma) == (b["index"], b["seed"], mb)
    assert read_run(out, 1)["seed"] == rec1["seed"]


def test_a_corrupt_manifest_is_one_line_and_exit_2(flown, tmp_path, capsys):
    from skyscout.sim.cli.main import main

    c, clean = flown
    for i, corrupt in enumerate(('{"format": "skyscout-campaign/1", "n_r', "[]", '{"format": "skyscout-campaign/1"}')):
        out = _copy_campaign(clean.out_dir, tmp_path / f"out{i}")
        (out / "manifest.json").write_text(corrupt)
        capsys.readouterr()
        assert main(["campaign", c.source, "--out", str(out), "--resume"]) == 2
        assert _one_line(capsys.readouterr().err).startswith(str(out / "manifest.json"))
        assert main(["replay", str(out), "--run", "0"]) == 2
        assert _one_line(capsys.readouterr().err).startswith(str(out / "manifest.json"))


def test_runs_overrides_n_runs_and_extends_a_campaign_on_resume(flown, tmp_path, capsys):
    """--runs 2 flies runs 0 and 1 of the 3-run campaign; --resume --runs 3 then flies run 2
    alone; every run equals the campaign flown whole. Out of range: one line, exit 2."""
    from skyscout.sim.cli.main import main

    c, clean = flown
    out = tmp_path / "out"
    assert main(["campaign", c.source, "--out", str(out), "--runs", "2", "--workers", "1"]) == 0
    assert read_manifest(out)["n_runs"] == 2 and not run_path(out, 2).exists()
    stamps = {i: run_path(out, i).stat().st_mtime_ns for i in (0, 1)}
    assert main(["campaign", c.source, "--out", str(out), "--runs", "3", "--resume", "--workers", "1"]) == 0
    assert {i: run_path(out, i).stat().st_mtime_ns for i in (0, 1)} == stamps
    m = read_manifest(out)
    assert m["n_runs"] == 3 and m["run_seeds"] == read_manifest(clean.out_dir)["run_seeds"]
    for i in range(3):
        a, b = read_run(out, i), read_run(clean.out_dir, i)
        ma = {k: v for k, v in a["metrics"].items() if k not in TIMING_METRICS}
        mb = {k: v for k, v in b["metrics"].items() if k not in TIMING_METRICS}
        assert (a["seed"], ma) == (b["seed"], mb)
    assert json.loads((out / "summary.json").read_text())["n_runs"] == 3
    capsys.readouterr()
    assert main(["campaign", c.source, "--out", str(tmp_path / "x"), "--runs", "0"]) == 2
    assert _one_line(capsys.readouterr().err) == "--runs: must be 1..1000000 (a campaign's n_runs) (got 0)"
    assert not (tmp_path / "x").exists()


def crash_run_1(task) -> dict:
    """The real flight, except run 1's process dies (SIGSEGV)."""
    if task.index == 1:
        ctypes.string_at(0)
    return fly_run(task)


def test_retry_crashed_flies_again_the_runs_lost_to_a_worker(tmp_path):
    """GIVEN a campaign in which run 1's worker crashed and run 2 passed the wall-clock limit
    WHEN resumed THEN nothing is flown; WHEN resumed with --retry-crashed THEN exactly runs 1 and
    2 are flown again, and they now have their flights' statuses."""
    pytest.importorskip("skyscout.sim.flight.fly")
    c = load_campaign(write_campaign(tmp_path, n_runs=3, duration_s=4.0))
    out = tmp_path / "out"
    ex = LocalExecutor(workers=1, wall_limit_s=60.0, preload=PRELOAD)
    first = run_campaign(c, out, ex, run_fn=crash_run_1)
    assert read_run(out, 1)["status"] == RUN_WORKER_CRASH and sorted(first.executed) == [0, 1, 2]
    rec2 = read_run(out, 2)
    run_path(out, 2).write_text(json.dumps({**rec2, "status": RUN_WALL_TIMEOUT, "passed": False,
                                            "failed_checks": ["status wall_timeout"]}))
    assert run_campaign(c, out, ex, resume=True).executed == []
    again = run_campaign(c, out, ex, retry_crashed=True)
    assert sorted(again.executed) == [1, 2]
    assert {r["index"]: r["status"] for r in again.records}[1] in ("ok", "timeout")
    assert read_run(out, 2)["status"] == rec2["status"]


def test_replay_judges_by_the_campaigns_run_criteria(flown, tmp_path, capsys):
    """The campaign passed run 0 (its criteria accept timeout and do not ask for the goal) while
    the base scenario's expect bands (reached_goal, status ok) fail on a 10 s flight: replay says
    pass, exit 0, no FAILED. With the manifest's criteria made impossible it says FAILED, exit 1."""
    from skyscout.sim.cli.main import main

    _, result = flown
    assert read_run(result.out_dir, 0)["passed"]
    capsys.readouterr()
    assert main(["replay", str(result.out_dir), "--run", "0", "--out", str(tmp_path / "r0")]) == 0
    out = capsys.readouterr().out
    assert "campaign run criteria: pass" in out and "FAILED" not in out
    assert "note: the scenario's expectation" in out  # its own bands, shown for what they are
    strict = _copy_campaign(result.out_dir, tmp_path / "strict")
    m = json.loads((strict / "manifest.json").read_text())
    m["campaign"]["criteria"]["run"]["bands"] = {"xte_max_m": {"max": 0.0}}
    (strict / "manifest.json").write_text(json.dumps(m))
    assert main(["replay", str(strict), "--run", "0", "--out", str(tmp_path / "r1")]) == 1
    out = capsys.readouterr().out
    assert "campaign run criteria: FAILED" in out and "FAILED xte_max_m" in out


def test_replay_of_what_is_not_a_campaign_folder_is_one_line(tmp_path, capsys):
    from skyscout.sim.cli.main import main

    (tmp_path / "f.json").write_text("{}")
    (tmp_path / "empty").mkdir()
    for target, why in ((tmp_path / "f.json", "is a file, not a campaign folder"),
                        (tmp_path / "empty", "not a campaign folder (no manifest.json)")):
        capsys.readouterr()
        assert main(["replay", str(target), "--run", "0"]) == 2
        assert _one_line(capsys.readouterr().err) == f"{target}: {why}"


@pytest.fixture
def odd_server():
    """A plain TCP server on localhost: `answer` is what it sends each connection (None: nothing)."""
    import socket
    import threading

    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen()
    state = {"answer": None, "conns": []}

    def serve():
        while True:
            try:
                conn, _ = srv.accept()
            except OSError:
                return
            state["conns"].append(conn)
            if state["answer"] is not None:
                try:
                    conn.sendall(state["answer"])
                except OSError:
                    pass

    threading.Thread(target=serve, daemon=True).start()
    yield srv.getsockname()[1], state
    srv.close()
    for conn in state["conns"]:
        conn.close()


@pytest.mark.parametrize("answer, why", [
    (b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n", "is not a Dask scheduler (it answered b'HTTP/1.1')"),
    (b"\xff" * 64, r"is not a Dask scheduler (it answered b'\xff\xff\xff\xff\xff\xff\xff\xff')"),
    ((40).to_bytes(8, "little") + b"x" * 40, "is not a Dask scheduler (its first answer is not a Dask handshake)"),
    (None, "no Dask scheduler answered at 127.0.0.1:{port} within 0.5 s"),
])
def test_a_scheduler_that_is_not_dask_is_one_line(flown, odd_server, monkeypatch, capsys, tmp_path, answer, why):
    """GIVEN --scheduler naming a service that answers garbage (or nothing) WHEN the campaign
    starts THEN one line, exit 2, before any folder is made: no EiB allocation, no traceback."""
    from skyscout.sim.campaign import executors
    from skyscout.sim.cli.main import main

    port, state = odd_server
    state["answer"] = answer
    monkeypatch.setattr(executors, "SCHEDULER_TIMEOUT_S", 0.5)
    c, _ = flown
    capsys.readouterr()
    addr = f"tcp://127.0.0.1:{port}"
    assert main(["campaign", c.source, "--out", str(tmp_path / "o"), "--scheduler", addr]) == 2
    line = _one_line(capsys.readouterr().err)
    reason = why.format(port=port) if "within" in why else f"the service at 127.0.0.1:{port} {why}"
    assert line == f"--scheduler: {reason} (got '{addr}')"
    assert not (tmp_path / "o").exists()



@pytest.mark.parametrize("plants", [("jsbsim",), ("linear",), ("linear", "jsbsim")])
def test_a_worker_warms_up_only_the_plants_the_runs_draw(monkeypatch, plants):
    """GIVEN a campaign whose runs draw these plants WHEN a worker warms up THEN it loads the lockstep
    kernels (both plants fly in lockstep batches), the JSBSim model only for JSBSim, and flies its
    warm-up flight on those plants alone."""
    from skyscout.sim.campaign import runner

    calls = []
    for name in ("planner_kernels", "fcc", "lockstep"):
        monkeypatch.setattr(getattr(runner, name), "warm_up", lambda name=name: calls.append(name))
    monkeypatch.setattr(runner, "open_fdm", lambda dt_s: calls.append("jsbsim model"))
    monkeypatch.setattr(runner, "run_scenario", lambda task: _Scenario())
    monkeypatch.setattr(runner, "fly_scenario", lambda sc, plant, seed: calls.append(f"fly {plant}"))
    runner.warm_worker(runner.WarmUp(runner.RunTask(0, 1, {}, {}, BASE), plants))
    assert "lockstep" in calls
    assert ("jsbsim model" in calls) == ("jsbsim" in plants)
    assert [c for c in calls if c.startswith("fly")] == [f"fly {p}" for p in plants]


def test_the_plants_drawn_are_those_of_the_runs_overrides_else_the_base_scenario():
    from skyscout.sim.campaign.runner import RunTask, plants_drawn

    def task(overrides: dict, base: dict) -> RunTask:
        return RunTask(0, 1, overrides, base, BASE)

    assert plants_drawn([task({}, {})]) == ("jsbsim",)  # the scenario default
    assert plants_drawn([task({}, {"plant": "linear"})]) == ("linear",)
    assert plants_drawn([task({"plant": "linear"}, {}), task({}, {})]) == ("linear", "jsbsim")
    assert plants_drawn([task({"plant": "jsbsim"}, {"plant": "linear"})]) == ("jsbsim",)


class _Scenario:
    def with_overrides(self, overrides):
        return self
