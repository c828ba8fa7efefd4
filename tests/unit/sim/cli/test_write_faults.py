"""Fault tests (issue 18): a disk that fills and a file system that turns read-only while `fly` or
a campaign writes, two campaigns on one folder, each one line (exit 1 during the work, 2 when
refused before it), no traceback, the results written before kept, and `--resume` recovers.

Real faults need a small tmpfs (`mount -t tmpfs`, root with CAP_SYS_ADMIN, as CI runs); where it
cannot be mounted those tests skip, and the same faults are also simulated in-process (os.replace
raising ENOSPC / EROFS), which runs everywhere. Root ignores a chmod'ed folder, so the read-only
refusal uses a read-only mount as root and a chmod'ed folder otherwise."""

from __future__ import annotations

import contextlib
import errno
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from skyscout.sim.campaign.runs import read_checked_run, read_manifest, run_path
from skyscout.sim.cli.main import main
from skyscout.sim.config.campaign_spec import run_seeds
from skyscout.sim.core import files, resources

BASE = (resources.scenario_dir() / "map1-heading0.yaml").as_posix()
CAMPAIGN = f"""\
name: faults
base: {BASE}
n_runs: {{n_runs}}
master_seed: 99
wall_limit_s: 120
overrides: {{{{plant: linear, duration_s: 8}}}}
dispersions:
  wind: {{{{speed_mps: {{{{uniform: [0, 4]}}}}, from_deg: {{{{uniform: [0, 360]}}}}}}}}
criteria:
  run: {{{{reached_goal: false, statuses: [ok, timeout]}}}}
  campaign: {{{{pass_rate_min: 0.0, bound: point}}}}
"""
TEMP = re.compile(r"^\..+\.tmp-[0-9]+-[0-9a-z]{8}$")


def _campaign(folder: Path, n_runs: int = 4) -> Path:
    p = folder / "c.yaml"
    p.write_text(CAMPAIGN.format(n_runs=n_runs))
    return p


def _scenario(folder: Path) -> Path:
    text = Path(BASE).read_text()
    p = folder / "s.yaml"
    p.write_text(text.replace("duration_s: 150", "duration_s: 20") + "plant: linear\n")
    return p


def _problem_lines(err: str) -> list[str]:
    """stderr without the first-run compile notice, the campaign's banner and progress lines."""
    return [ln for ln in err.splitlines() if ln.strip() and not ln.startswith(("skyscout: compiling", "campaign ",
                                                                               "run "))]


def _temps(folder: Path) -> list[Path]:
    return [p for p in folder.rglob("*") if TEMP.match(p.name)]


@contextlib.contextmanager
def _tmpfs(where: Path, size: str):
    """A tmpfs of size mounted at where (skip the test when this machine does not allow it)."""
    where.mkdir(parents=True, exist_ok=True)
    if os.name != "posix" or os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root (simulated in-process instead: the *_simulated tests)")
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)], capture_output=True,
                       text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({r.stderr.strip()}); simulated in-process instead")
    try:
        yield where
    finally:
        subprocess.run(["umount", "-l", str(where)], capture_output=True)


def _remount(where: Path, options: str) -> None:
    """Remount where with options. A read-only remount is refused (busy) while a file in it is open for
    writing, and the campaign's writer thread writes its run files in bursts: retried until it lands."""
    deadline = time.monotonic() + 60.0
    while True:
        r = subprocess.run(["mount", "-o", f"remount,{options}", str(where)], capture_output=True, text=True)
        if r.returncode == 0:
            return
        assert time.monotonic() < deadline, f"cannot remount {where} {options}: {r.stderr.strip()}"
        time.sleep(0.002)


def _fill(fh) -> None:
    """Fill the file system of the open file fh to the last byte. The file is opened before the
    campaign starts: opening it once the campaign is writing could itself fail with ENOSPC (it did in
    one CI run in three), which is the fault under test, not a step of the test."""
    try:
        while True:
            fh.write(b"\0" * (1 << 16))
            fh.flush()
    except OSError as exc:
        assert exc.errno == errno.ENOSPC


def _campaign_process(c: Path, out: Path) -> subprocess.Popen:
    # --batch 1: the runs are flown and written one by one (in lockstep batches a batch's run files come
    # in one burst), so the fault lands between runs
    return subprocess.Popen([sys.executable, "-m", "skyscout.sim.cli.main", "campaign", str(c), "--out", str(out),
                             "--workers", "1", "--batch", "1"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def _wait_for(path: Path, proc: subprocess.Popen) -> None:
    deadline = time.monotonic() + 300.0
    while not path.exists():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, f"{path} never appeared"
        time.sleep(0.005)


def _check_resumed(out: Path, c: Path, capsys, n_runs: int = 4) -> None:
    """--resume finishes the campaign: every run is this campaign's, the report is written."""
    capsys.readouterr()
    assert main(["campaign", str(c), "--out", str(out), "--resume", "--workers", "1"]) == 0
    seeds = run_seeds(99, n_runs)
    assert all(read_checked_run(out, i, seeds[i], read_manifest(out)["runs_hash"])[0] for i in range(n_runs))
    assert json.loads((out / "summary.json").read_text())["n_runs"] == n_runs
    assert not _temps(out)


# ----- fly -----------------------------------------------------------------------------------------
def test_fly_on_a_full_disk_is_one_line_and_flying_again_recovers(tmp_path, capsys):
    s = _scenario(tmp_path)
    with _tmpfs(tmp_path / "mnt", "64k") as mnt:
        capsys.readouterr()
        assert main(["fly", str(s), "--out", str(mnt / "o")]) == 1
        (line,) = _problem_lines(capsys.readouterr().err)
        assert re.fullmatch(r"skyscout fly: cannot write: No space left on device: .*\(the files written before are "
                            r"kept; run the command again\)", line), line
        assert not _temps(mnt) and not (mnt / "o" / "metrics.json").exists()
        _remount(mnt, "size=32m")
        assert main(["fly", str(s), "--out", str(mnt / "o")]) in (0, 1)
        assert json.loads((mnt / "o" / "metrics.json").read_text())["status"] in ("ok", "timeout")


def test_fly_on_a_full_disk_simulated(tmp_path, capsys, monkeypatch):
    """The same fault without a tmpfs: os.replace raising ENOSPC for plan.json (simulated)."""
    s = _scenario(tmp_path)
    real = os.replace

    def full(src, dst, *a, **kw):
        if str(dst).endswith("plan.json"):
            raise OSError(errno.ENOSPC, "No space left on device", str(dst))
        return real(src, dst, *a, **kw)

    monkeypatch.setattr(files.os, "replace", full)
    capsys.readouterr()
    assert main(["fly", str(s), "--out", str(tmp_path / "o")]) == 1
    (line,) = _problem_lines(capsys.readouterr().err)
    assert line.startswith("skyscout fly: cannot write: No space left on device: ") and "plan.json" in line
    assert (tmp_path / "o" / "trajectory.csv").stat().st_size > 0 and not _temps(tmp_path)  # written before: kept
    assert not (tmp_path / "o" / "metrics.json").exists()  # written last: the flight is not complete
    monkeypatch.setattr(files.os, "replace", real)
    assert main(["fly", str(s), "--out", str(tmp_path / "o")]) in (0, 1)
    assert (tmp_path / "o" / "metrics.json").exists()


# ----- campaigns -----------------------------------------------------------------------------------
@pytest.mark.parametrize("fault", ["full", "read-only"])
def test_a_campaign_whose_disk_fills_or_turns_read_only_stops_in_one_line_and_resumes(tmp_path, capsys, fault):
    """GIVEN a campaign writing to a tmpfs WHEN, after its first run, the disk fills (or the file
    system is remounted read-only) THEN the campaign ends with one line, exit 1, every run file
    written before intact; WHEN space is back (read-write again) THEN --resume finishes it.
    A file system with a file open for writing cannot be remounted read-only, so there the tmpfs
    is the runs/ folder (the campaign folder holds the open lock file). 40 runs: the run files are
    written beside the dispatch loop, so 4 short runs could all be written before the fault lands."""
    c = _campaign(tmp_path, n_runs=40)
    out = tmp_path / "mnt" / "out" if fault == "full" else tmp_path / "out"
    with _tmpfs(tmp_path / "mnt" if fault == "full" else out / "runs", "32m") as mnt:
        filler = mnt / "filler"
        fh = open(filler, "wb") if fault == "full" else None  # noqa: SIM115 - closed in the finally
        proc = _campaign_process(c, out)
        try:
            _wait_for(run_path(out, 0), proc)
            _fill(fh) if fault == "full" else _remount(mnt, "ro")
            _, err = proc.communicate(timeout=300)
        finally:
            if proc.poll() is None:
                proc.kill()
            if fh is not None:
                try:
                    fh.close()
                except OSError:
                    pass  # its last buffered bytes found no room: the file is what was written
        assert proc.returncode == 1, err
        assert "Traceback" not in err
        (line,) = _problem_lines(err)
        why = "No space left on device" if fault == "full" else "Read-only file system"
        assert line.startswith(f"skyscout campaign: cannot write: {why}") and line.endswith(
            "(the files written before are kept; --resume continues the campaign)"), line
        assert json.loads(run_path(out, 0).read_text())["index"] == 0
        if fault == "full":
            filler.unlink()
        else:
            _remount(mnt, "rw")
        _check_resumed(out, c, capsys, n_runs=40)


def test_a_campaign_on_a_full_disk_simulated(tmp_path, capsys, disk_full_at):
    """The same without a tmpfs (simulated): os.replace raises ENOSPC for run 2's file."""
    c = _campaign(tmp_path)
    free_disk = disk_full_at("run_00002.json")
    capsys.readouterr()
    out = tmp_path / "out"
    assert main(["campaign", str(c), "--out", str(out), "--workers", "1"]) == 1
    (line,) = _problem_lines(capsys.readouterr().err)
    assert line.startswith("skyscout campaign: cannot write: No space left on device: ") and "run_00002" in line
    assert run_path(out, 0).exists() and not run_path(out, 2).exists() and not _temps(out)
    free_disk()
    _check_resumed(out, c, capsys)


def test_a_read_only_out_folder_is_refused_before_any_work(tmp_path, capsys):
    """Root ignores permission bits, so as root the folder is a read-only mount; as another user
    it is a chmod'ed folder."""
    c = _campaign(tmp_path)
    if os.geteuid() == 0:
        ctx = _tmpfs(tmp_path / "ro", "1m")
    else:
        ctx = contextlib.nullcontext((tmp_path / "ro"))
        (tmp_path / "ro").mkdir()
    with ctx as ro:
        if os.geteuid() == 0:
            _remount(ro, "ro")
        else:
            os.chmod(ro, 0o555)
        try:
            capsys.readouterr()
            assert main(["campaign", str(c), "--out", str(ro / "out")]) == 2
            (line,) = _problem_lines(capsys.readouterr().err)
            assert re.fullmatch(r"--out: cannot write in .*ro \((Read-only file system|Permission denied)\).*", line)
        finally:
            if os.geteuid() != 0:
                os.chmod(ro, 0o755)


def test_two_campaigns_on_one_folder_the_second_is_refused_while_the_first_runs(tmp_path, capsys):
    """GIVEN a campaign running in a process of its own WHEN a second starts on its --out THEN the
    second refuses at once in one line naming the first's pid (exit 2), and the first finishes
    with all its own runs (none of the second's)."""
    c = _campaign(tmp_path)
    out = tmp_path / "out"
    proc = _campaign_process(c, out)
    try:
        _wait_for(out / "manifest.json", proc)
        capsys.readouterr()
        assert main(["campaign", str(c), "--out", str(out), "--resume"]) == 2
        (line,) = _problem_lines(capsys.readouterr().err)
        assert line == (f"{out}: another campaign is running in this folder (pid {proc.pid}): wait for it to end, or "
                        "choose another --out")
        _, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    seeds = run_seeds(99, 4)
    assert all(read_checked_run(out, i, seeds[i], read_manifest(out)["runs_hash"])[0] for i in range(4))
