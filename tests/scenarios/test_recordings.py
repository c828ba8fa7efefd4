"""End to end: `skyscout fly --rrd` and `skyscout plan --rrd` write recordings whose content
matches the run's own outputs (trajectory.csv, the plan), and `rerun rrd verify` accepts them."""

from __future__ import annotations

import shutil
import subprocess
import sys

import numpy as np
import pytest
import yaml

pytest.importorskip("rerun")
from rerun.chunk import RrdReader  # noqa: E402

from skyscout.planner.kernels import distance_to_path  # noqa: E402
from skyscout.sim.cli.main import main  # noqa: E402
from skyscout.sim.config.scenario import SCENARIO_DIR, load_scenario  # noqa: E402
from skyscout.sim.core.trajectory import Trajectory  # noqa: E402
from skyscout.sim.flight.planning import plan_scenario  # noqa: E402

NS = 1e-9  # sim_time durations are stored in nanoseconds
CSV_REL = 1e-8  # trajectory.csv keeps 9 significant digits
F32_POS_M = 1e-3  # Rerun stores positions as float32: ~6e-5 m at 1 km


def _timed(path, entity: str, component: str):
    t, v = [], []
    for c in RrdReader(path).stream().filter(content=entity, components=component).to_chunks():
        if c.is_empty:
            continue
        rb = c.to_record_batch()
        t.append(rb.column("sim_time").cast("int64").to_numpy() * NS)
        v += rb.column(component).to_pylist()
    t = np.concatenate(t)
    order = np.argsort(t, kind="stable")
    return t[order], [v[i] for i in order]


@pytest.fixture(scope="module")
def short_map1(tmp_path_factory):
    """Map I (thesis Fig. 3.11) cut to 20 s of flight on the linear plant."""
    data = yaml.safe_load((SCENARIO_DIR / "map1-heading0.yaml").read_text())
    data["duration_s"] = 20.0
    data["plant"] = "linear"
    data.pop("expect", None)
    path = tmp_path_factory.mktemp("rec") / "map1-short.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.fixture
def writer_waits(monkeypatch):
    """in_process of every RecordingWriter.wait() (False: the writer process wrote the file)."""
    from skyscout.sim.viz.writer import RecordingWriter

    seen, wait = [], RecordingWriter.wait

    def spy(self):
        path = wait(self)
        seen.append(self.in_process)
        return path

    monkeypatch.setattr(RecordingWriter, "wait", spy)
    return seen


def test_fly_recording_matches_trajectory_csv_and_verifies(tmp_path, short_map1, writer_waits):
    out, rrd = tmp_path / "out", tmp_path / "out" / "flight.rrd"
    code = main(["fly", str(short_map1), "--out", str(out), "--rrd", str(rrd)])
    assert code in (0, 1)
    assert writer_waits == [False]  # written by the writer process, not the fallback
    traj = Trajectory.read_csv(out / "trajectory.csv")
    t, roll = _timed(rrd, "/series/roll_deg", "Scalars:scalars")
    np.testing.assert_allclose(t, traj["t_s"], rtol=CSV_REL, atol=1e-9)
    roll = np.array(roll)
    np.testing.assert_allclose(roll[:, 0], np.degrees(traj["roll_cmd_rad"]), rtol=CSV_REL, atol=1e-12)
    np.testing.assert_allclose(roll[:, 1], np.degrees(traj["roll_rad"]), rtol=CSV_REL, atol=1e-12)
    _, alt = _timed(rrd, "/series/alt_m", "Scalars:scalars")
    np.testing.assert_allclose(np.array(alt)[:, 1], traj["alt_m"], rtol=CSV_REL)
    _, xte = _timed(rrd, "/series/xte_m", "Scalars:scalars")
    np.testing.assert_allclose(np.array(xte)[:, 0], traj["xte_m"], rtol=CSV_REL, atol=1e-9)
    _, trans = _timed(rrd, "/world/aircraft", "Transform3D:translation")
    trans = np.array(trans).reshape(-1, 3)
    np.testing.assert_allclose(trans[:, :2], traj.pos_ne_m(), atol=F32_POS_M)

    sc = load_scenario(short_map1)
    plan = plan_scenario(sc)
    _, strips = _timed(rrd, "/world/plan/path", "LineStrips3D:strips")
    pts = np.array(strips[0][0])
    assert distance_to_path(plan.segments, pts[:, :2]).max() < F32_POS_M
    (rec,) = RrdReader(rrd).recordings()
    assert rec.recording_id == f"{sc.name}-linear-seed{sc.spec.seed}"
    _verify(rrd)


def test_popup_threat_replan_shows_in_the_recording_when_it_happened(tmp_path):
    # GIVEN map I with a zone popping up on the path at 20 s (thesis ch. 6) WHEN flown 40 s
    # THEN the recording switches the drawn plan at the replan's time and logs the events
    data = yaml.safe_load((SCENARIO_DIR / "map1-popup.yaml").read_text())
    data.update(duration_s=40.0, plant="linear")
    data.pop("expect", None)
    scenario = tmp_path / "popup.yaml"
    scenario.write_text(yaml.safe_dump(data))
    rrd = tmp_path / "out" / "popup.rrd"
    assert main(["fly", str(scenario), "--out", str(tmp_path / "out"), "--rrd", str(rrd)]) in (0, 1)
    t_plan, strips = _timed(rrd, "/world/plan/path", "LineStrips3D:strips")
    t_ev, text = _timed(rrd, "/events", "TextLog:text")
    switches = [t for t, x in zip(t_ev, text) if x[0].startswith("[replan] switch")]
    assert switches and t_plan[0] == 0.0
    np.testing.assert_allclose(t_plan[1:], switches, atol=1e-9)
    assert any(x[0].startswith("[threat]") for x in text)
    assert not np.array_equal(np.array(strips[0][0]), np.array(strips[1][0]))  # a different route
    _verify(rrd)


def test_plan_recording_with_search_tree_verifies(tmp_path, short_map1, writer_waits):
    rrd = tmp_path / "plan.rrd"
    assert main(["plan", str(short_map1), "--rrd", str(rrd), "--search-tree"]) == 0
    assert writer_waits == [False]
    summary = RrdReader(rrd).store().summary()
    for entity in ("/world/plan/path", "/world/plan/search_tree", "/world/map/no_fly_inflated"):
        assert entity in summary
    _verify(rrd)


def _verify(path) -> None:
    exe = shutil.which("rerun")
    cmd = ([exe] if exe else [sys.executable, "-m", "rerun"]) + ["rrd", "verify", str(path)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_a_recording_failing_after_the_flight_is_one_line_and_exit_1(tmp_path, short_map1, monkeypatch, capsys):
    # GIVEN a disk that fills up while the recording is written WHEN `fly --rrd` THEN the flight's
    # outputs are all there, one `--rrd:` line says why, exit 1, no traceback
    from skyscout.sim.viz.writer import RecordingError, RecordingWriter

    def full_disk(self):
        RecordingWriter._stop(self, self._job)
        self._job = None
        raise RecordingError("No space left on device")

    monkeypatch.setattr(RecordingWriter, "wait", full_disk)
    out = tmp_path / "out"
    assert main(["fly", str(short_map1), "--out", str(out), "--rrd", str(out / "f.rrd")]) == 1
    err = [line for line in capsys.readouterr().err.strip().splitlines() if "compiling" not in line]
    assert err == [f"--rrd: could not write the recording: No space left on device (got '{out / 'f.rrd'}')"]
    assert {p.name for p in out.iterdir()} == {"metrics.json", "trajectory.csv", "trajectory.parquet", "plan.json"}
