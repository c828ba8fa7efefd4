"""`skyscout campaign --scheduler tcp://HOST:PORT` on a real Dask cluster: a `dask scheduler` and two
`dask worker` processes started here on 127.0.0.1 over TCP (random free ports, torn down whatever
happens), not a LocalCluster. The run files equal a local campaign's, timings aside."""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from skyscout.sim.campaign.executors import LocalExecutor, SchedulerError, probe_scheduler
from skyscout.sim.campaign.runner import TIMING_METRICS, run_campaign
from skyscout.sim.campaign.runs import read_manifest, read_run, read_track
from skyscout.sim.config.campaign_spec import load_campaign
from skyscout.sim.core import resources

BASE = (resources.scenario_dir() / "map1-heading0.yaml").as_posix()
START_S = 90.0  # for the scheduler to listen and the workers to join (a loaded machine)
CAMPAIGN = f"""\
name: on-dask
base: {BASE}
n_runs: 7
master_seed: 600
wall_limit_s: 120
overrides: {{plant: linear, duration_s: 12, sensors: {{profile: fcc}}}}
dispersions:
  plant: {{choice: [linear, jsbsim], weights: [0.7, 0.3]}}  # runs 3 and 5 JSBSim
  wind:
    speed_mps: {{uniform: [0, 6]}}
    from_deg: {{uniform: [0, 360]}}
    turbulence: {{choice: [light, moderate]}}
  start: {{north_offset_m: {{uniform: [-20, 20]}}, heading_offset_deg: {{uniform: [-30, 30]}}}}
criteria:
  run:
    reached_goal: false
    statuses: [ok, timeout]
  campaign: {{pass_rate_min: 0.0, bound: point}}
"""


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _dask_command() -> str:
    here = Path(sys.executable).with_name("dask")  # the dask of this interpreter's environment
    found = str(here) if here.exists() else shutil.which("dask")
    if found is None:
        pytest.skip("no `dask` command (the dask extra)")
    return found


def _start(argv: list[str], log: Path) -> subprocess.Popen:
    fh = open(log, "wb")  # noqa: SIM115 - the process writes it until it is stopped
    return subprocess.Popen(argv, stdout=fh, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, cwd=log.parent,
                            start_new_session=True)


def _stop(procs: list[subprocess.Popen]) -> None:
    """SIGTERM each process group (a dask worker's nanny and its worker), then SIGKILL what is left."""
    for p in procs:
        if p.poll() is None:
            try:
                os.killpg(p.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
    deadline = time.monotonic() + 15.0
    for p in procs:
        try:
            p.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            p.wait(timeout=10.0)


def _wait_for_workers(address: str, n: int, procs: list[subprocess.Popen], logs: list[Path]) -> None:
    from distributed import Client  # heavy (dask.distributed 0.54 s): imported only where it is used

    deadline = time.monotonic() + START_S
    while True:  # the scheduler answers a Dask handshake
        try:
            probe_scheduler(address, timeout_s=2.0)
            break
        except SchedulerError:
            if time.monotonic() > deadline or any(p.poll() is not None for p in procs):
                pytest.fail("the dask scheduler did not start:\n" + logs[0].read_text(errors="replace")[-3000:])
            time.sleep(0.2)
    with Client(address, timeout="20s") as client:
        while len(client.scheduler_info().get("workers", {})) < n:
            if time.monotonic() > deadline or any(p.poll() is not None for p in procs):
                text = "\n".join(f.read_text(errors="replace")[-2000:] for f in logs)
                pytest.fail(f"{n} dask workers did not join:\n{text}")
            time.sleep(0.2)


@pytest.mark.slow
def test_a_campaign_on_a_dask_scheduler_and_worker_processes_equals_the_local_one(tmp_path, capsys):
    """GIVEN `dask scheduler` and 2 `dask worker` processes on 127.0.0.1 over TCP WHEN a campaign
    of 7 runs (linear and JSBSim drawn per run, fcc sensors, turbulence; the linear ones in
    lockstep batches of 3) flies with --scheduler tcp://127.0.0.1:PORT THEN it exits as the local
    campaign does, names the cluster in its manifest, and every run file (status, metrics but the
    timings, track) equals the same campaign flown by local workers."""
    pytest.importorskip("distributed")
    pytest.importorskip("jsbsim")
    from skyscout.sim.cli.main import main

    dask = _dask_command()
    c = tmp_path / "c.yaml"
    c.write_text(CAMPAIGN)
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    logs = [tmp_path / "scheduler.log", tmp_path / "worker0.log", tmp_path / "worker1.log"]
    procs: list[subprocess.Popen] = []
    try:
        procs.append(_start([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                            logs[0]))
        for k in (1, 2):
            (tmp_path / f"w{k}").mkdir()
            procs.append(_start([dask, "worker", address, "--host", "127.0.0.1", "--nworkers", "1", "--nthreads", "1",
                                 "--no-dashboard", "--death-timeout", "60", "--local-directory",
                                 str(tmp_path / f"w{k}"), "--name", f"skyscout-test-{k}"], logs[k]))
        _wait_for_workers(address, 2, procs, logs)
        code = main(["campaign", str(c), "--out", str(tmp_path / "dask"), "--scheduler", address, "--batch", "3"])
    finally:
        _stop(procs)
    err = capsys.readouterr().err
    assert f"dask at {address}, 2 worker(s)" in err
    campaign = load_campaign(c)
    local = run_campaign(campaign, tmp_path / "local", LocalExecutor(workers=2, wall_limit_s=120.0), batch_size=3)
    assert code == (0 if local.summary["criteria_held"] else 1)
    assert read_manifest(tmp_path / "dask")["executor"].startswith(f"dask at {address}, 2 worker(s)")
    plants = set()
    for i in range(campaign.spec.n_runs):
        a, b = read_run(tmp_path / "local", i), read_run(tmp_path / "dask", i)
        plants.add(a["metrics"]["plant"])
        ma = {k: v for k, v in a["metrics"].items() if k not in TIMING_METRICS}
        mb = {k: v for k, v in b["metrics"].items() if k not in TIMING_METRICS}
        assert (a["seed"], a["status"], a["passed"], a["failed_checks"]) == \
               (b["seed"], b["status"], b["passed"], b["failed_checks"]), i
        assert json.dumps(ma, sort_keys=True) == json.dumps(mb, sort_keys=True), i
        for col, arr in read_track(tmp_path / "local", i).items():
            np.testing.assert_array_equal(read_track(tmp_path / "dask", i)[col], arr, err_msg=f"run {i} {col}")
    assert plants == {"linear", "jsbsim"}, "the seed should draw both plants"
    assert all(p.poll() is not None for p in procs)  # torn down
