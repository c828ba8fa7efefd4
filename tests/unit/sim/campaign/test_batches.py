"""Campaigns flown in lockstep batches (runner.BATCH_SIZE, `campaign --batch N`), on the surrogate and
on JSBSim: the run files equal a campaign flown run by run (timings aside), `replay` of a batched
run agrees with its record, and a batch that crashes, hangs or raises loses only its own runs, which
are then flown again one by one. Failure injection: the tests' own module-level batch functions
(batch_fn)."""

from __future__ import annotations

import ctypes
import json
import time
from pathlib import Path

import numpy as np
import pytest

from skyscout.sim.campaign.executors import LocalExecutor, task_parts
from skyscout.sim.campaign.runner import (
    TIMING_METRICS,
    RunTask,
    batch_units,
    fly_unit,
    run_campaign,
)
from skyscout.sim.campaign.runs import read_run, read_track
from skyscout.sim.config.campaign_spec import load_campaign
from skyscout.sim.core import resources

BASE = (resources.scenario_dir() / "map1-heading0.yaml").as_posix()
PRELOAD = ("skyscout.sim.campaign.runner", "skyscout.sim.flight.fly", __name__)
CAMPAIGN = f"""\
name: batched
base: {BASE}
n_runs: {{n_runs}}
master_seed: 1515
wall_limit_s: {{wall_limit_s}}
overrides: {{{{plant: linear, duration_s: {{duration_s}}, sensors: {{{{profile: fcc}}}}}}}}
dispersions:
  wind:
    speed_mps: {{{{uniform: [0, 6]}}}}
    from_deg: {{{{uniform: [0, 360]}}}}
    turbulence: {{{{choice: [light, moderate]}}}}
  start: {{{{north_offset_m: {{{{uniform: [-20, 20]}}}}, heading_offset_deg: {{{{uniform: [-30, 30]}}}}}}}}
criteria:
  run:
    reached_goal: false
    statuses: [ok, timeout]
  campaign: {{{{pass_rate_min: 0.0, bound: point}}}}
"""


def _campaign(folder: Path, n_runs: int = 9, duration_s: float = 20.0, wall_limit_s: float = 60.0):
    p = folder / "c.yaml"
    p.write_text(CAMPAIGN.format(n_runs=n_runs, duration_s=duration_s, wall_limit_s=wall_limit_s))
    return load_campaign(p)


def _same_runs(a, b) -> None:
    """Two campaigns' run files are the same runs: status, every metric but the timings, tracks."""
    assert [r["index"] for r in a.records] == [r["index"] for r in b.records]
    for x, y in zip(a.records, b.records):
        mx = {k: v for k, v in x["metrics"].items() if k not in TIMING_METRICS}
        my = {k: v for k, v in y["metrics"].items() if k not in TIMING_METRICS}
        assert (x["seed"], x["status"], x["passed"]) == (y["seed"], y["status"], y["passed"])
        assert json.dumps(mx, sort_keys=True) == json.dumps(my, sort_keys=True), x["index"]
        for col, arr in read_track(a.out_dir, x["index"]).items():
            np.testing.assert_array_equal(read_track(b.out_dir, x["index"])[col], arr, err_msg=col)


@pytest.fixture(scope="module")
def alone(tmp_path_factory):
    """The 9-run surrogate campaign flown run by run (--batch 1)."""
    folder = tmp_path_factory.mktemp("alone")
    c = _campaign(folder)
    return c, run_campaign(c, folder / "out", LocalExecutor(workers=2, wall_limit_s=60.0, preload=PRELOAD),
                           batch_size=1)


def test_a_batched_campaign_writes_the_runs_a_run_by_run_one_writes(alone, tmp_path):
    """GIVEN 9 dispersed surrogate runs (fcc sensors, light or moderate turbulence, start offsets)
    WHEN flown in lockstep batches of 4 (two of 4, one of 1) on 2 workers THEN every run file is
    the run-by-run campaign's (status, metrics, track), and each run's wall and CPU time is its
    share of its batch's."""
    c, ref = alone
    got = run_campaign(c, tmp_path / "out", LocalExecutor(workers=2, wall_limit_s=60.0, preload=PRELOAD),
                       batch_size=4)
    _same_runs(ref, got)
    assert got.summary["n_runs"] == 9 and sorted(got.executed) == list(range(9))
    walls = [read_run(got.out_dir, i)["wall_time_s"] for i in range(4)]
    assert len(set(walls)) == 1 and walls[0] > 0  # runs 0..3: one batch, its wall split evenly


def test_replay_of_a_batched_run_agrees_with_its_record(alone, tmp_path, capsys):
    """GIVEN a campaign flown in batches of 9 WHEN `skyscout replay` re-flies a run alone THEN its
    metrics match the campaign's record."""
    from skyscout.sim.cli.main import main

    c, _ = alone
    out = tmp_path / "out"
    assert main(["campaign", c.source, "--out", str(out), "--workers", "1", "--batch", "9"]) in (0, 1)
    capsys.readouterr()
    assert main(["replay", str(out), "--run", "5", "--out", str(tmp_path / "r5")]) in (0, 1)
    assert "metrics match the campaign's record" in capsys.readouterr().out


# ----- batch functions that fail (module level: the workers import them) -------------------------
def _has(arg, index: int) -> bool:
    return isinstance(arg, tuple) and any(t.index == index for t in arg)


def crashing_batch(arg):
    """fly_unit, except the batch holding run 5 segfaults."""
    if _has(arg, 5):
        ctypes.string_at(0)
    return fly_unit(arg)


def hanging_batch(arg):
    """fly_unit, except the batch holding run 1 hangs past every wall limit."""
    if _has(arg, 1):
        time.sleep(120.0)
    return fly_unit(arg)


def raising_batch(arg):
    """fly_unit, except the batch holding run 8 raises."""
    if _has(arg, 8):
        raise RuntimeError("a batch failed")
    return fly_unit(arg)


@pytest.mark.parametrize("batch_fn, lost", [(crashing_batch, [4, 5, 6, 7]), (hanging_batch, [0, 1, 2, 3]),
                                             (raising_batch, [8])])
def test_a_failed_batch_loses_only_its_runs_which_are_flown_again_alone(alone, tmp_path, batch_fn, lost):
    """GIVEN batches of 4 WHEN the batch holding one run segfaults, hangs past the wall limit or
    raises THEN only that batch's runs are lost, they are flown again one by one (each under its
    own limit, the campaign says so), and every run file equals the run-by-run campaign's."""
    c, ref = alone
    said = _Stream()
    # a batch's limit is its runs' together (4 x 3 s): the hanging one is killed after 12 s
    got = run_campaign(c, tmp_path / "out", LocalExecutor(workers=2, wall_limit_s=3.0, preload=PRELOAD),
                       batch_size=4, batch_fn=batch_fn, progress_stream=said)
    _same_runs(ref, got)
    assert f"{len(lost)} runs of lockstep batches that failed are flown again one by one" in said.text
    assert sorted(got.executed[-len(lost):]) == lost  # flown again last, after the batches


class _Stream:
    def __init__(self):
        self.text = ""

    def write(self, s: str) -> None:
        self.text += s

    def flush(self) -> None:
        pass


@pytest.mark.jsbsim
def test_a_campaign_drawing_both_plants_flies_each_plants_batches_as_run_by_run(tmp_path, capsys):
    """GIVEN 8 runs drawing the plant (surrogate or JSBSim) per run, fcc sensors and turbulence WHEN
    flown in batches of 3 (each plant's runs apart) and run by run THEN every run file is the same
    (status, metrics, track), and `skyscout replay` of a batched JSBSim run agrees with its record."""
    from skyscout.sim.cli.main import main

    text = CAMPAIGN.format(n_runs=8, duration_s=8.0, wall_limit_s=60.0)
    text = text.replace("plant: linear, ", "")
    text = text.replace("dispersions:\n", "dispersions:\n  plant: {choice: [linear, jsbsim]}\n")
    (tmp_path / "c.yaml").write_text(text)
    c = load_campaign(tmp_path / "c.yaml")
    runs = {}
    for batch in (1, 3):
        runs[batch] = run_campaign(c, tmp_path / f"b{batch}", LocalExecutor(workers=2, wall_limit_s=60.0,
                                                                            preload=PRELOAD), batch_size=batch)
    _same_runs(runs[1], runs[3])
    plants = [r["metrics"]["plant"] for r in runs[3].records]
    assert {"linear", "jsbsim"} <= set(plants)
    k = plants.index("jsbsim")
    assert main(["replay", str(tmp_path / "b3"), "--run", str(k), "--out", str(tmp_path / "r")]) in (0, 1)
    assert "metrics match the campaign's record" in capsys.readouterr().out


def test_a_batch_has_its_runs_wall_clock_limits_together():
    """GIVEN 7 runs in batches of 3 (one worker), one of them with a pop-up threat THEN each batch's
    task asks for as many wall-clock limits as it has runs and the run flown alone for one, as the
    executors read them (task_parts; that they apply it: test_runner's share test)."""
    threats = {"zones": [{"appear_s": 10.0, "circle": {"center_ne_m": [0, 0], "radius_m": 50}}]}
    tasks = [RunTask(i, i, {}, {"threats": threats} if i == 4 else {}, "b.yaml") for i in range(7)]
    units, members = batch_units(tasks, 3, workers=1)
    shares = {task_parts(u)[0]: task_parts(u)[2] for u in units}
    assert sorted(members) == [-2, -1] and all(shares[k] == len(members[k]) for k in members)
    assert shares[4] == 1.0 and len(units[[task_parts(u)[0] for u in units].index(4)]) == 2


def test_runs_with_popup_threats_fly_alone_not_in_batches():
    """GIVEN runs whose base scenario or overrides have pop-up threats (they never fly in lockstep:
    sim.loop.batch.batch_problem) WHEN cut into batches THEN they stay alone (each its own limit and
    isolation); the others are batched."""
    threats = {"zones": [{"appear_s": 10.0, "circle": {"center_ne_m": [0, 0], "radius_m": 50}}]}
    tasks = [RunTask(i, i, {"plant": "linear"}, {"threats": threats} if i < 4 else {}, "b.yaml") for i in range(8)]
    tasks.append(RunTask(8, 8, {"plant": "linear", "threats": threats}, {}, "b.yaml"))
    units, members = batch_units(tasks, 4)
    assert [u[0] for u in units if u[0] >= 0] == [0, 1, 2, 3, 8]
    assert list(members.values()) == [[4, 5, 6, 7]]


def test_batch_units_batch_each_plants_runs_apart():
    base = {"plant": "jsbsim"}
    tasks = [RunTask(i, i, {"plant": "linear"} if i % 3 else {}, base, "b.yaml") for i in range(10)]
    units, members = batch_units(tasks, 3)
    assert [u[0] for u in units if u[0] >= 0] == []
    # the surrogate's runs 1 2 4 5 7 8 and JSBSim's 0 3 6 9, each plant's in batches of its own, closed in run order
    assert list(members.values()) == [[1, 2, 4], [0, 3, 6], [5, 7, 8], [9]]
    batches = [u for u in units if u[0] < 0]
    assert all(isinstance(a, tuple) and [t.index for t in a] == members[k] and n == len(a) for k, a, n in batches)
    for alone in (1, 0):  # a batch size of 0 (an API caller's) flies every run alone too
        units, members = batch_units(tasks, alone, workers=2)
        assert members == {} and [u[0] for u in units] == list(range(10))


@pytest.mark.parametrize("n, batch, workers, sizes", [
    (300, 64, 2, [64] * 4 + [22, 22]),  # not 64, 64, 64, 64, 44: the last round would leave a worker idle
    (100, 64, 2, [50, 50]),
    (10_000, 64, 2, [64] * 156 + [8, 8]),
    (9, 4, 2, [4, 4, 1]),
    (5, 64, 2, [5]),  # two batches would be below MIN_BATCH (4): flown one by one
    (9, 2, 2, [2, 2, 2, 2, 1]),
    (6, 3, 1, [3, 3]),
])
def test_batch_units_split_the_last_round_over_the_workers(n, batch, workers, sizes):
    # GIVEN n surrogate runs, batches of at most `batch` runs and `workers` workers
    tasks = [RunTask(i, i, {"plant": "linear"}, {}, "b.yaml") for i in range(n)]
    # WHEN they are cut into batches
    units, members = batch_units(tasks, batch, workers)
    # THEN full rounds of full batches, then the rest split evenly over the workers, every run once in index order
    assert [len(m) for m in members.values()] == sizes
    assert [i for m in members.values() for i in m] == list(range(n))


def test_batch_must_be_at_least_one(tmp_path, capsys):
    from skyscout.sim.cli.main import main

    c = _campaign(tmp_path, n_runs=1, duration_s=2.0)
    assert main(["campaign", c.source, "--out", str(tmp_path / "o"), "--batch", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["--batch: must be at least 1 (got 0)"]
    with pytest.raises(SystemExit) as exit_:
        main(["campaign", c.source, "--out", str(tmp_path / "o2"), "--batch", "5000"])
    assert exit_.value.code == 2
    assert capsys.readouterr().err.strip() == ("skyscout campaign: argument --batch: must be at most 4096 (runs in "
                                               "one lockstep batch) (got 5000)")
