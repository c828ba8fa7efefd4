"""The bad-input corpus (issue 18): every case gives exactly one line (its regex), its exit code,
no traceback, within 2 s and 300 MB (tracemalloc peak, in-process; the hostile ones again in a
subprocess, read with os.wait4's ru_maxrss). The cases are the table in bad_input_cases.py."""

from __future__ import annotations

import importlib
import os
import re
import subprocess
import sys
import threading
import time
import tracemalloc
from pathlib import Path

import bad_input_cases as C  # the table beside this file (pytest puts this folder on sys.path)
import pytest

from skyscout.sim.cli.main import main

TIME_LIMIT_S = 2.0  # issue 18: each bad input is refused within 2 s
MEMORY_LIMIT_B = 300 * 2**20  # and within ~300 MB

# imported once, outside the timed calls: a command's first import (JSBSim, numba, Rerun) is
# start-up cost, not the cost of refusing an input
for _command in ("plan", "fly", "replay", "campaign", "uplink", "fidelity"):
    importlib.import_module(f"skyscout.sim.cli.{_command}")


def _folder(tmp: Path) -> Path:
    """The files the cases name: a valid scenario and campaign, a FIFO, binary junk, files over
    the size caps, a folder, a symbolic link to an output."""
    (tmp / "scenario.yaml").write_text(C.BASE)
    (tmp / "c.yaml").write_text(C.CAMPAIGN)
    os.mkfifo(tmp / "fifo")
    (tmp / "junk.bin").write_bytes(b"\x00\x01\xff\xfe\x80" * 100)
    (tmp / "huge.yaml").write_bytes(b"# padding\n" * (2 * 2**20 // 10 + 1))
    (tmp / "huge.json").write_bytes(b" " * (2 * 2**20))
    (tmp / "empty.json").write_text("")
    (tmp / "dup.json").write_text('{"mission": 3,\n "mission": 4}\n')
    (tmp / "sub").mkdir()
    (tmp / "x").mkdir()
    (tmp / "p.json").write_text("{}")
    (tmp / "link.json").symlink_to(tmp / "p.json")
    return tmp


def _fill(arg: str, tmp: Path) -> str:
    return arg.replace("{tmp}", str(tmp)).replace("{S}", str(tmp / "scenario.yaml"))


def _rss_kib(field: str) -> int | None:
    try:
        with open("/proc/self/status") as fh:
            return next(int(line.split()[1]) for line in fh if line.startswith(field + ":"))
    except (OSError, StopIteration, ValueError):
        return None


def _reset_peak_rss() -> bool:
    """Linux: reset the process's peak resident set (VmHWM), so a call's own peak can be read
    without tracemalloc's overhead (which would distort the 2 s limit)."""
    try:
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")
        return True
    except OSError:
        return False


def _run(argv: list[str], capsys) -> tuple[int, str, float, int]:
    """main(argv) in this process: (exit code, stderr, seconds, peak memory growth [bytes]: of
    the resident set where Linux lets it be reset, else of tracemalloc's traced blocks)."""
    capsys.readouterr()
    rss = _reset_peak_rss() and _rss_kib("VmRSS")
    if not rss:
        tracemalloc.start()
    t0 = time.perf_counter()
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's errors
        code = exc.code
    elapsed = time.perf_counter() - t0
    if rss:
        peak = (_rss_kib("VmHWM") - rss) * 1024
    else:
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    return code, capsys.readouterr().err, elapsed, peak


def _assert_one_line(err: str, pattern: str, code: int, want_code: int, elapsed: float, peak: int) -> None:
    assert "Traceback" not in err, err
    lines = [line for line in err.splitlines() if line.strip() and not line.startswith("skyscout: compiling")]
    assert len(lines) == 1, lines
    assert re.fullmatch(pattern, lines[0]), f"\n{lines[0]}\n  does not match\n{pattern}"
    assert code == want_code, (code, lines)
    assert elapsed < TIME_LIMIT_S, f"{elapsed:.2f} s"
    assert peak < MEMORY_LIMIT_B, f"{peak / 2**20:.0f} MB"


def _file_pattern(pattern: str, path: Path) -> str:
    return pattern.replace("{f}", re.escape(str(path)))


@pytest.mark.parametrize("case", C.SCENARIO, ids=[c[0] for c in C.SCENARIO])
def test_scenario_case(case, tmp_path, capsys):
    # GIVEN a scenario file with one problem WHEN it is planned THEN its one line, exit 2
    name, text, pattern = case
    path = _folder(tmp_path) / "case.yaml"
    path.write_text(text, encoding="utf-8")
    code, err, elapsed, peak = _run(["plan", str(path)], capsys)
    _assert_one_line(err, _file_pattern(pattern, path), code, 2, elapsed, peak)


@pytest.mark.parametrize("case", C.CAMPAIGN_CASES, ids=[c[0] for c in C.CAMPAIGN_CASES])
def test_campaign_case(case, tmp_path, capsys):
    # GIVEN a campaign file (or its base scenario) with one problem WHEN the campaign starts THEN
    # its one line, exit 2, and no campaign folder made
    name, text, pattern = case
    tmp = _folder(tmp_path)
    scenario_text, campaign_text = text if isinstance(text, tuple) else (C.BASE, text)
    (tmp / "scenario.yaml").write_text(scenario_text)
    path = tmp / "case.yaml"
    path.write_text(campaign_text)
    code, err, elapsed, peak = _run(["campaign", str(path), "--out", str(tmp / "camp-out")], capsys)
    _assert_one_line(err, _file_pattern(pattern, path), code, 2, elapsed, peak)
    assert not (tmp / "camp-out" / "manifest.json").exists()


@pytest.mark.parametrize("case", C.UPLINK, ids=[c[0] for c in C.UPLINK])
def test_uplink_case(case, tmp_path, capsys):
    name, argv, pattern = case
    tmp = _folder(tmp_path)
    code, err, elapsed, peak = _run(["uplink"] + [_fill(a, tmp) for a in argv], capsys)
    _assert_one_line(err, _fill(pattern, tmp), code, 2, elapsed, peak)


@pytest.mark.parametrize("case", C.CLI, ids=[c[0] for c in C.CLI])
def test_cli_case(case, tmp_path, capsys, monkeypatch):
    # GIVEN bad arguments WHEN the command starts THEN one line, the exit code, nothing written
    name, argv, pattern, want = case
    tmp = _folder(tmp_path)
    monkeypatch.chdir(tmp)
    before = {p for p in tmp.rglob("*")}
    code, err, elapsed, peak = _run([_fill(a, tmp) for a in argv], capsys)
    _assert_one_line(err, pattern, code, want, elapsed, peak)
    assert not {p for p in tmp.rglob("*")} - before, "a refused command wrote something"


def test_the_corpus_has_at_least_150_cases():
    assert len(C.SCENARIO) + len(C.CAMPAIGN_CASES) + len(C.UPLINK) + len(C.CLI) >= 150


def test_bad_input_keeps_the_results_already_written(tmp_path, capsys):
    """Regression (issue 18): a refused command must not touch an earlier command's outputs."""
    tmp = _folder(tmp_path)
    out = tmp / "o"
    out.mkdir()
    for name in C_FLIGHT_FILES:
        (out / name).write_text("earlier result")
    bad = tmp / "case.yaml"
    bad.write_text(C.BASE.replace("alt_m: 100", "alt_m: -1"))
    for argv in (["fly", str(bad), "--out", str(out)],
                 ["fly", str(tmp / "scenario.yaml"), "--out", str(out), "--rrd", str(out / "trajectory.csv")]):
        code, err, *_ = _run(argv, capsys)
        assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert all((out / name).read_text() == "earlier result" for name in C_FLIGHT_FILES)


C_FLIGHT_FILES = ("metrics.json", "trajectory.csv", "plan.json")

# the hostile inputs again in a fresh interpreter, whose whole resident memory is measured
HOSTILE = [
    ("alias-bomb", "scenario", "yaml-alias-bomb"),
    ("deep-flow", "scenario", "yaml-deep-flow"),
    ("huge-extent", "scenario", "extent-huge"),
    ("100k-digits", "scenario", "yaml-100k-digit-int"),
    ("fifo", "argv", ["plan", "{tmp}/fifo"]),
    ("dev-zero", "argv", ["plan", "/dev/zero"]),
    ("huge-file", "argv", ["plan", "{tmp}/huge.yaml"]),
    ("uplink-dev-zero", "argv", ["uplink", "encode", "@/dev/zero"]),
]
SUBPROCESS_LIMIT_S = 20.0  # includes the interpreter's start and skyscout's imports (~2-4 s)


@pytest.mark.parametrize("case", HOSTILE, ids=[c[0] for c in HOSTILE])
def test_hostile_input_in_a_fresh_process(case, tmp_path):
    name, kind, what = case
    tmp = _folder(tmp_path)
    if kind == "scenario":
        text = dict((c[0], c[1]) for c in C.SCENARIO)[what]
        (tmp / "case.yaml").write_text(text)
        argv = ["plan", str(tmp / "case.yaml")]
    else:
        argv = [_fill(a, tmp) for a in what]
    t0 = time.perf_counter()
    peak_file = tmp_path / "peak_kb"
    proc = subprocess.Popen([sys.executable, "-c", _PEAK_WRAPPER, str(peak_file), *argv], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, cwd=tmp)
    killer = threading.Timer(SUBPROCESS_LIMIT_S, proc.kill)
    killer.start()
    try:
        proc.wait()
    finally:
        killer.cancel()
    err = proc.stderr.read().decode()
    proc.stderr.close()
    assert time.perf_counter() - t0 < SUBPROCESS_LIMIT_S, f"{name}: killed after {SUBPROCESS_LIMIT_S} s"
    assert proc.returncode == 2 and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    peak_kb = int(peak_file.read_text())
    assert peak_kb * 1024 < MEMORY_LIMIT_B, f"{peak_kb / 1024:.0f} MB"


# The child's own peak: VmHWM of its address space, which exec starts afresh. (wait4's ru_maxrss
# is not that: Linux carries the parent's peak over fork and exec, so a large pytest worker's
# memory would be charged to the child.)
_PEAK_WRAPPER = """
import sys
from skyscout.sim.cli.main import main
peak_file, sys.argv = sys.argv[1], ["skyscout", *sys.argv[2:]]
try:
    code = main(sys.argv[1:])
finally:
    with open("/proc/self/status") as status:
        kb = next(line.split()[1] for line in status if line.startswith("VmHWM:"))
    with open(peak_file, "w") as out:
        out.write(kb)
sys.exit(code)
"""
