"""Atomic outputs (sim/core/files.py): the old file or the new one, never half of one; temporary
files a killed writer leaves are recognisable and cleaned by the next write into their folder;
an output's mode is what a plain open() would give under the umask."""

from __future__ import annotations

import errno
import os
import signal
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from skyscout.sim.core import files
from skyscout.sim.core.files import clean_stale_temps, open_atomic, temp_path_for, write_bytes_atomic


@pytest.fixture
def umask():
    """Set the umask for the test (restored after)."""
    old = os.umask(0o022)
    os.umask(old)
    yield os.umask
    os.umask(old)


def _mode(p: Path) -> int:
    return stat.S_IMODE(os.stat(p).st_mode)


def _temps(folder: Path) -> list[Path]:
    return [p for p in folder.iterdir() if files._TEMP_RE.match(p.name)]


def _dead_pid() -> int:
    """The pid of a process that has exited (and been reaped)."""
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


@pytest.mark.parametrize("mask, expected", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_a_new_output_gets_the_mode_a_plain_open_gives(tmp_path, umask, mask, expected):
    umask(mask)
    p = write_bytes_atomic(tmp_path / "out.json", b"{}")
    with open(tmp_path / "plain", "w"):
        pass
    assert _mode(p) == expected == _mode(tmp_path / "plain")


def test_a_replaced_output_keeps_its_own_mode(tmp_path, umask):
    umask(0o077)
    p = tmp_path / "identified.yaml"
    p.write_bytes(b"old")
    os.chmod(p, 0o664)
    write_bytes_atomic(p, b"new")
    assert p.read_bytes() == b"new" and _mode(p) == 0o664


def test_temporary_names_are_recognisable_and_unique(tmp_path):
    a, b = temp_path_for(tmp_path / "m.csv"), temp_path_for(tmp_path / "m.csv")
    assert a != b and a.parent == tmp_path
    m = files._TEMP_RE.match(a.name)
    assert m and m["name"] == "m.csv" and int(m["pid"]) == os.getpid()
    assert a.name.startswith(".m.csv.tmp-")


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    p = tmp_path / "metrics.json"
    p.write_bytes(b"old")

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(files.os, "fsync", full)
    with pytest.raises(OSError, match="No space"):
        write_bytes_atomic(p, b"new")
    assert p.read_bytes() == b"old" and _temps(tmp_path) == []


def test_kill_during_a_write_leaves_the_old_file_and_the_next_write_cleans_up(tmp_path, monkeypatch):
    """GIVEN a process killed (SIGKILL) half way through an atomic write THEN the old file is
    intact and its temporary file is there, named for its pid; WHEN another process next writes
    into that folder THEN the stale temporary is removed (a live writer's is not)."""
    p = tmp_path / "plan.png"
    p.write_bytes(b"old picture")
    code = ("import sys, time; from skyscout.sim.core.files import open_atomic\n"
            f"with open_atomic({str(p)!r}) as fh:\n"
            "    fh.write(b'half a pict'); fh.flush(); print('ready', flush=True); time.sleep(60)\n")
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "ready"
        (live,) = _temps(tmp_path)
        monkeypatch.setattr(files, "_swept", set())
        write_bytes_atomic(tmp_path / "other.json", b"{}")  # the writer is alive: its file stays
        assert live.exists()
    finally:
        os.kill(child.pid, signal.SIGKILL)
        child.wait()
    assert p.read_bytes() == b"old picture"
    (stale,) = _temps(tmp_path)
    assert files._TEMP_RE.match(stale.name)["pid"] == str(child.pid)
    monkeypatch.setattr(files, "_swept", set())  # as in the next process
    write_bytes_atomic(tmp_path / "other.json", b"{}")
    assert _temps(tmp_path) == [] and p.read_bytes() == b"old picture"


def test_clean_stale_temps_removes_only_dead_writers_files(tmp_path):
    dead = _dead_pid()
    stale = tmp_path / f".a.csv.tmp-{dead}-abcdefgh"
    mine = tmp_path / f".a.csv.tmp-{os.getpid()}-abcdefgh"
    parent = tmp_path / f".a.csv.tmp-{os.getppid()}-abcdefgh"
    other = tmp_path / f".a.csv.{dead}.tmp"  # not our pattern (a recording's): left alone
    for f in (stale, mine, parent, other):
        f.write_bytes(b"x")
    assert clean_stale_temps(tmp_path) == [stale]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(f.name for f in (mine, parent, other))


def test_open_atomic_writes_nothing_when_the_block_raises(tmp_path):
    p = tmp_path / "f.bin"
    with pytest.raises(RuntimeError):
        with open_atomic(p) as fh:
            fh.write(b"partial")
            raise RuntimeError("boom")
    assert not p.exists() and _temps(tmp_path) == []
