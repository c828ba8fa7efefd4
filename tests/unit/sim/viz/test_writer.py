"""The recording writer process behind `--rrd`: the same file as logging in-process, errors as
one line with every other output kept, and a fallback when the writer is gone."""

from __future__ import annotations

import json
import os
import pickle
import shutil
import signal
import subprocess
import sys
import time

import pytest

pytest.importorskip("rerun")
from rerun.chunk import RrdReader  # noqa: E402

from skyscout.sim.config.scenario import SCENARIO_DIR, load_scenario  # noqa: E402
from skyscout.sim.core.files import output_path_problem  # noqa: E402
from skyscout.sim.flight.fly import _recording_job, fly_scenario, write_flight_outputs  # noqa: E402
from skyscout.sim.viz import recording as viz  # noqa: E402
from skyscout.sim.viz.writer import RecordingError, RecordingWriter  # noqa: E402


def _rerun(*args: str) -> subprocess.CompletedProcess:
    exe = shutil.which("rerun")
    cmd = ([exe] if exe else [sys.executable, "-m", "rerun"]) + list(args)
    return subprocess.run(cmd, capture_output=True, text=True, timeout=60)


# tests of what the writer writes give it time on a machine loaded by other jobs (the short
# default answer time is its own test, test_the_wait_after_the_data_is_handed_over_is_short)
PATIENT_S = 120.0

@pytest.fixture(scope="module")
def flight():
    """A 12 s flight of map I on the linear plant."""
    sc = load_scenario(SCENARIO_DIR / "map1-heading0.yaml").with_overrides({"duration_s": 12.0, "plant": "linear"})
    return fly_scenario(sc)


def _job(flight, path) -> dict:
    return dict(path=path, sc=flight.scenario, traj=flight.trajectory, plan=flight.plan, metrics=flight.metrics,
                recording_id="recorder-test")


def test_writer_process_writes_what_logging_in_process_writes(tmp_path, flight):
    here = viz.log_flight_recording(**_job(flight, tmp_path / "here.rrd"))
    with RecordingWriter(reply_timeout_s=PATIENT_S) as writer:
        writer.submit("log_flight_recording", **_job(flight, tmp_path / "there.rrd"))
        there = writer.wait()
        assert not writer.in_process  # the writer process wrote it
    assert there == tmp_path / "there.rrd"
    # --unordered: the same data, whatever order the SDK's asynchronous pipeline flushed its chunks
    # in (on a loaded machine, the writer process's order differed from the in-process one's)
    proc = _rerun("rrd", "compare", "--unordered", str(here), str(there))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert len(RrdReader(there).blueprints()) == 1
    assert _rerun("rrd", "verify", str(there)).returncode == 0


def test_writer_reports_an_unwritable_path_in_one_line_and_keeps_going(tmp_path, flight):
    (tmp_path / "a_file").write_text("x")
    with RecordingWriter(reply_timeout_s=PATIENT_S) as writer:
        writer.submit("log_flight_recording", **_job(flight, tmp_path / "a_file" / "f.rrd"))
        with pytest.raises(RecordingError) as err:
            writer.wait()
        assert "\n" not in str(err.value) and "a_file" in str(err.value)  # the OS reason and the place
        assert not list(tmp_path.glob("**/*.rrd*"))  # nothing half-written
        writer.submit("log_flight_recording", **_job(flight, tmp_path / "ok.rrd"))
        assert writer.wait().exists() and not writer.in_process


def test_a_dead_writer_falls_back_to_logging_in_process(tmp_path, flight):
    with RecordingWriter() as writer:
        writer._proc.kill()
        writer._proc.wait()
        writer.submit("log_flight_recording", **_job(flight, tmp_path / "f.rrd"))
        path = writer.wait()
        assert writer.in_process
    assert _rerun("rrd", "verify", str(path)).returncode == 0


def test_writer_dying_mid_job_still_gives_the_recording(tmp_path, flight):
    with RecordingWriter() as writer:
        pid = writer._proc.pid
        writer.submit("log_flight_recording", **_job(flight, tmp_path / "f.rrd"))
        deadline = time.monotonic() + 30.0
        while not (tmp_path / f"f.rrd.{pid}.tmp").exists():  # killed while its file is open
            assert time.monotonic() < deadline, "the writer never started the file"
            time.sleep(0.001)
        writer._proc.kill()
        path = writer.wait()
        assert writer.in_process
    assert _rerun("rrd", "verify", str(path)).returncode == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.rrd"]  # the writer's temporary file removed


def test_the_real_payload_is_written_by_the_writer_without_pydantic(tmp_path, flight):
    # GIVEN what `fly --rrd` hands over (the scene, not the scenario) THEN the writer writes it
    # itself, and unpickling it needs nothing the writer has not imported (no pydantic, no numba)
    job = _recording_job(flight, tmp_path / "f.rrd")
    with RecordingWriter(reply_timeout_s=PATIENT_S) as writer:
        writer.submit("log_flight_recording", **job)
        assert writer.wait().exists() and not writer.in_process
    (tmp_path / "job.pkl").write_bytes(pickle.dumps(job, protocol=pickle.HIGHEST_PROTOCOL))
    code = ("import pickle, sys; import planner.map, planner.path, sim.core.trajectory, sim.viz.recording; "
            f"pickle.loads(open({str(tmp_path / 'job.pkl')!r}, 'rb').read()); "
            "print(sorted(m for m in ('pydantic', 'numba', 'jsbsim', 'skyscout.sim.config.scenario') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-P", "-c", code], capture_output=True, text=True, timeout=60,
                         env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_unpicklable_data_is_logged_here_and_the_writer_stays_usable(tmp_path, flight):
    with RecordingWriter(reply_timeout_s=PATIENT_S) as writer:
        job = _job(flight, tmp_path / "f.rrd")
        job["metrics"] = {**flight.metrics, "note": lambda: None}  # a lambda does not pickle
        writer.submit("log_flight_recording", **job)
        assert writer.wait().exists() and writer.in_process
        writer.submit("log_flight_recording", **_job(flight, tmp_path / "g.rrd"))
        assert writer.wait().exists() and not writer.in_process  # no half request left in the pipe


@pytest.mark.skipif(not hasattr(signal, "SIGSTOP"), reason="needs SIGSTOP")
def test_a_stuck_writer_is_stopped_after_its_timeout(tmp_path, flight):
    with RecordingWriter(timeout_s=1.0) as writer:
        proc = writer._proc
        os.kill(proc.pid, signal.SIGSTOP)
        t0 = time.monotonic()
        writer.submit("log_flight_recording", **_job(flight, tmp_path / "f.rrd"))
        path = writer.wait()
        assert writer.in_process and time.monotonic() - t0 < 20.0
        assert proc.poll() is not None  # killed
    assert _rerun("rrd", "verify", str(path)).returncode == 0


def test_stray_output_on_the_writers_stdout_is_not_taken_for_a_reply(tmp_path, flight, monkeypatch):
    # a sitecustomize that prints runs before the writer can guard its stdout
    site = tmp_path / "site"
    site.mkdir()
    (site / "sitecustomize.py").write_text("print('hello from sitecustomize')\n")
    monkeypatch.setenv("PYTHONPATH", str(site))
    out = tmp_path / "out"
    wait_s = 300.0
    with RecordingWriter(timeout_s=wait_s) as writer:
        writer.submit("log_flight_recording", **_job(flight, out / "f.rrd"))
        t0 = time.monotonic()
        path = writer.wait()
        assert writer.in_process  # the garbled reply stopped the writer
        # at once, not after waiting out timeout_s for a ready frame that cannot come (it did: 120 s)
        assert time.monotonic() - t0 < 0.5 * wait_s
    assert _rerun("rrd", "verify", str(path)).returncode == 0
    assert sorted(p.name for p in out.iterdir()) == ["f.rrd"]


def test_leaving_on_an_exception_stops_the_writer_and_leaves_no_temporary_file(tmp_path, flight):
    with pytest.raises(KeyboardInterrupt):
        with RecordingWriter() as writer:
            proc = writer._proc
            writer.submit("log_flight_recording", **_job(flight, tmp_path / "f.rrd"))
            time.sleep(0.05)
            raise KeyboardInterrupt
    assert proc.poll() is not None
    assert not list(tmp_path.glob("*.tmp"))


def test_writer_refuses_unknown_jobs_and_two_at_once(tmp_path, flight):
    with RecordingWriter() as writer:
        with pytest.raises(ValueError, match="unknown recording job"):
            writer.submit("os.remove", path="x")
        writer.submit("log_flight_recording", **_job(flight, tmp_path / "f.rrd"))
        with pytest.raises(RuntimeError):
            writer.submit("log_flight_recording", **_job(flight, tmp_path / "g.rrd"))
        writer.wait()


def test_a_failed_recording_keeps_every_other_output(tmp_path, flight):
    (tmp_path / "a_file").write_text("x")
    out = tmp_path / "out"
    with RecordingWriter() as writer, pytest.raises(RecordingError):
        write_flight_outputs(flight, out, rrd=tmp_path / "a_file" / "f.rrd", writer=writer)
    assert json.loads((out / "metrics.json").read_text())["status"] == flight.metrics["status"]
    assert (out / "trajectory.csv").stat().st_size > 0 and (out / "plan.json").exists()
    # the same without a writer (logged in this process)
    with pytest.raises(RecordingError):
        write_flight_outputs(flight, tmp_path / "out2", rrd=tmp_path / "a_file" / "g.rrd")
    assert (tmp_path / "out2" / "metrics.json").exists()


def test_output_path_problems(tmp_path):
    (tmp_path / "a_file").write_text("x")
    assert output_path_problem(tmp_path / "new" / "deeper" / "f.rrd") is None
    assert output_path_problem(tmp_path / "new" / "dir", is_dir=True) is None
    assert output_path_problem(tmp_path / "a_file") is None  # overwritten, like every output
    assert output_path_problem(tmp_path, is_dir=False) == "is a folder, not a file"
    assert output_path_problem(tmp_path / "a_file", is_dir=True) == "is a file, not a folder"
    assert output_path_problem(tmp_path / "a_file" / "f.rrd").endswith("a_file is a file, not a folder")
    assert output_path_problem(tmp_path / "a_file" / ".." / "f.rrd").endswith("a_file is a file, not a folder")
    assert "longer than the file system allows" in output_path_problem(tmp_path / ("x" * 250))
    assert output_path_problem(tmp_path / ("x" * 300) / "f.rrd").startswith("cannot be used")  # no traceback
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    assert output_path_problem(tmp_path / "dangling", is_dir=True) == "is a broken symbolic link"
    assert output_path_problem(tmp_path / "dangling" / "f.rrd").endswith("dangling is a broken symbolic link")
    if sys.platform.startswith("linux"):
        assert output_path_problem("/proc/skyscout/f.rrd").startswith("cannot write in /proc")
        assert output_path_problem("/dev/null") == "is not a regular file (a device or a pipe)"


SLOW_MODULE = '''import os, time


class Slow:
    """A metric value that takes an hour to print in any process but the one that made it."""

    def __init__(self):
        self.pid = os.getpid()

    def __format__(self, spec):
        if os.getpid() != self.pid:
            time.sleep(3600)
        return "slow"
'''


def _gone(pid: int) -> bool:
    """Whether pid has exited (a zombie no init reaps counts as exited)."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] in ("Z", "X")
    except FileNotFoundError:
        return True
    except OSError:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        return False


def test_the_wait_after_the_data_is_handed_over_is_short(tmp_path, flight, monkeypatch):
    """GIVEN a writer that has the data but does not answer (stuck in its recording, as on a full
    disk) WHEN the command waits THEN it stops the writer after reply_timeout_s (not the hand-over
    timeout), and logs the recording itself."""
    (tmp_path / "slowval.py").write_text(SLOW_MODULE)
    monkeypatch.syspath_prepend(str(tmp_path))
    import slowval

    out = tmp_path / "out"
    with RecordingWriter(timeout_s=600.0, reply_timeout_s=0.5) as writer:
        proc = writer._proc
        writer.submit("log_flight_recording", **{**_job(flight, out / "f.rrd"), "metrics": {"x": slowval.Slow()}})
        t0 = time.monotonic()
        path = writer.wait()
        assert writer.in_process and proc.poll() is not None
        assert time.monotonic() - t0 < 60.0  # the hour-long job was not waited for
    assert _rerun("rrd", "verify", str(path)).returncode == 0
    assert sorted(p.name for p in out.iterdir()) == ["f.rrd"]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_the_writer_dies_with_its_command_and_leaves_no_temporary_file(tmp_path):
    """GIVEN a command whose writer is in the middle of a recording WHEN the command is killed
    with SIGKILL THEN the writer goes away too and removes its temporary file."""
    (tmp_path / "slowval.py").write_text(SLOW_MODULE)
    out = tmp_path / "out"
    code = f"""
import sys
sys.path.insert(0, {str(tmp_path)!r})
import slowval
from skyscout.sim.config.scenario import SCENARIO_DIR, load_scenario
from skyscout.sim.flight.fly import fly_scenario
from skyscout.sim.viz.writer import RecordingWriter
sc = load_scenario(SCENARIO_DIR / "map1-heading0.yaml").with_overrides({{"duration_s": 5.0, "plant": "linear"}})
f = fly_scenario(sc)
w = RecordingWriter()
w.submit("log_flight_recording", path={str(out / 'f.rrd')!r}, sc=f.scenario, traj=f.trajectory, plan=f.plan,
         metrics={{"x": slowval.Slow()}})
print(w._proc.pid, flush=True)
w.wait()
"""
    command = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        writer_pid = int(command.stdout.readline())
        deadline = time.monotonic() + 120.0
        while not (out / f"f.rrd.{writer_pid}.tmp").exists():  # the writer is in the recording
            assert time.monotonic() < deadline, "the writer never started the file"
            time.sleep(0.01)
    finally:
        command.kill()
        command.wait()
    deadline = time.monotonic() + 60.0
    while not _gone(writer_pid):
        if time.monotonic() > deadline:
            os.kill(writer_pid, signal.SIGKILL)
            pytest.fail("the writer outlived its command")
        time.sleep(0.01)
    assert list(out.iterdir()) == []


def test_the_writer_runs_the_package_whatever_the_current_folder(tmp_path, flight, monkeypatch):
    """GIVEN a current folder away from the checkout, holding a planted `skyscout/` and `sim/`
    package THEN the writer process still imports the real package and writes the recording."""
    for pkg in ("skyscout", "sim"):
        (tmp_path / pkg).mkdir()
        (tmp_path / pkg / "__init__.py").write_text("raise SystemExit(7)\n")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "path", [""] + sys.path)
    with RecordingWriter() as writer:
        writer.submit("log_flight_recording", **_job(flight, tmp_path / "out" / "f.rrd"))
        assert writer.wait().exists() and not writer.in_process
