"""The command line as users and scripts see it: exit codes, outputs, one line per bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from skyscout.sim.cli.main import main

ROOT = Path(__file__).resolve().parents[4]
MAP1 = ROOT / "scenarios" / "map1-heading0.yaml"


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "skyscout.sim.cli.main", *args], capture_output=True, text=True,
                          cwd=ROOT, timeout=120)


def test_plan_writes_the_plan_document(tmp_path, capsys):
    out = tmp_path / "plan.json"
    assert main(["plan", str(MAP1), "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["status"] == "ok" and doc["planner"] == "modified"
    assert {"plan_time_s", "expansions", "length_m", "cost", "segments", "waypoints"} <= set(doc)
    seg = doc["segments"][0]
    assert {"kind", "start_ne_m", "end_ne_m", "start_heading_rad", "end_heading_rad", "center_ne_m", "radius_m",
            "length_m", "roll_rad"} <= set(seg)
    assert doc["segments"][0]["start_ne_m"] == pytest.approx([100.0, 100.0], abs=1e-9)
    assert "ok: length" in capsys.readouterr().out


def test_standard_planner_reports_unflyable_corners(tmp_path, capsys):
    assert main(["plan", str(MAP1), "--planner", "standard", "--json", str(tmp_path / "p.json")]) == 0
    doc = json.loads((tmp_path / "p.json").read_text())
    assert doc["planner"] == "standard"
    assert all(s["kind"] == "line" for s in doc["segments"])
    # the 8-connected path turns 45 or 90 deg at its corners: R_min cannot fly some, and it says so
    from skyscout.sim.config.scenario import load_scenario
    from skyscout.sim.flight.planning import plan_scenario

    n = len(plan_scenario(load_scenario(MAP1), "standard").unflyable)
    assert n > 0
    assert f"  {n} corner(s) of this path cannot be flown with R_min" in capsys.readouterr().out


def test_no_path_exits_3(tmp_path):
    text = MAP1.read_text().replace("no_fly:\n", "no_fly:\n    - {name: wall, polygon_ne_m: [[500, 0], [500, 1000], "
                                    "[560, 1000], [560, 0]]}\n", 1)
    (tmp_path / "walled.yaml").write_text(text)
    assert main(["plan", str(tmp_path / "walled.yaml")]) == 3


def test_bad_scenario_one_line_per_problem_no_traceback(tmp_path):
    text = MAP1.read_text().replace("grid_m: 20", "grid_m: -20").replace("heading_deg: 0", "heading_deg: north")
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    proc = _cli("plan", str(bad))
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 2, lines
    assert all(line.startswith(f"{bad}:") for line in lines), lines
    assert any("planner.grid_m" in line and "(got -20)" in line for line in lines)


@pytest.mark.parametrize("argv", [["fly"], ["plan", "x.yaml", "--planner", "dijkstra"],
                                  ["fly", "x.yaml", "--seed", "-3"], ["bogus"]])
def test_bad_arguments_exit_2_in_one_line(argv):
    proc = _cli(*argv)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr


@pytest.mark.parametrize("command", ["fly", "plan", "replay"])
def test_unwritable_outputs_are_bad_input_before_any_work(tmp_path, command):
    # GIVEN an --rrd under a file and an --out that is a file WHEN the command starts THEN one
    # line per option, exit 2, no traceback, and nothing flown or written
    (tmp_path / "a_file").write_text("x")
    rrd = tmp_path / "a_file" / "f.rrd"
    argv = {"fly": ["fly", str(MAP1), "--out", str(tmp_path / "a_file"), "--rrd", str(rrd)],
            "plan": ["plan", str(MAP1), "--rrd", str(rrd), "--json", str(tmp_path)],
            "replay": ["replay", str(tmp_path / "no_campaign"), "--run", "0", "--out", str(tmp_path / "a_file"),
                       "--rrd", str(rrd)]}[command]
    proc = _cli(*argv)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 2, lines
    assert any(line.startswith("--rrd: ") and f"a_file is a file, not a folder (got '{rrd}')" in line
               for line in lines), lines
    assert any(line.startswith(("--out: ", "--json: ")) for line in lines), lines
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]


def test_missing_file_is_bad_input(tmp_path):
    proc = _cli("fly", str(tmp_path / "nope.yaml"))
    assert proc.returncode == 2 and "cannot read file" in proc.stderr and "Traceback" not in proc.stderr


def test_uplink_round_trip_and_rejection(capsys):
    assert main(["uplink", "encode", json.dumps({"mission": 3, "loiter_r_m": 120, "target_phi_deg": -15})]) == 0
    hexed = capsys.readouterr().out.strip()
    assert len(bytes.fromhex(hexed)) == 120
    assert main(["uplink", "decode", hexed]) == 0
    fields = json.loads(capsys.readouterr().out)
    assert fields["mission"] == 3 and fields["loiter_r_m"] == pytest.approx(120.0)
    assert fields["target_phi_deg"] == pytest.approx(-15.0, abs=1e-5)  # float32 packet
    bad = bytearray(bytes.fromhex(hexed))
    bad[0] = 0  # header no longer 1000
    assert main(["uplink", "decode", bad.hex()]) == 2
    assert "header" in capsys.readouterr().err


def test_fly_linear_writes_outputs_and_exit_reflects_expectations(tmp_path):
    out = tmp_path / "run"
    code = main(["fly", str(ROOT / "scenarios" / "mission3-loiter-r100.yaml"), "--plant", "linear", "--out", str(out)])
    metrics = json.loads((out / "metrics.json").read_text())
    # the shipped loiter holds its bands on the surrogate: a clean flight of the whole duration
    assert code == 0 and metrics["expectations_held"] is True and metrics["status"] == "ok"
    assert metrics["flight_time_s"] == pytest.approx(yaml.safe_load(
        (ROOT / "scenarios" / "mission3-loiter-r100.yaml").read_text())["duration_s"], abs=0.021)
    assert 0.0 <= metrics["radius_err_rms_m"] <= 2.0 and metrics["alt_err_rms_m"] < 1.0
    lines = (out / "trajectory.csv").read_text().splitlines()
    assert len(lines) - 1 == round(metrics["flight_time_s"] / 0.02) + 1  # a row per 50 Hz step, both ends
    header = lines[0].split(",")
    assert header[:8] == ["t_s", "pos_n_m", "pos_e_m", "alt_m", "roll_rad", "pitch_rad", "heading_rad", "airspeed_mps"]
    for key in ("status", "reached_goal", "xte_rms_m", "xte_max_m", "xte_p95_m", "min_clearance_m", "alt_err_rms_m",
                "airspeed_err_rms_mps", "bank_saturation_frac", "flight_time_s", "wall_time_s", "realtime_factor",
                "seed"):
        assert key in metrics


def test_version_prints_the_installed_version():
    from importlib.metadata import version

    res = _cli("--version")
    assert res.returncode == 0 and res.stdout.strip() == f"skyscout {version('skyscout')}"


def test_scenarios_lists_every_shipped_file_with_its_description(capsys):
    from skyscout.sim.core.resources import shipped_campaigns, shipped_scenarios

    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    for path in [*shipped_scenarios(), *shipped_campaigns()]:
        line = next(ln for ln in out.splitlines() if ln.split()[:1] == [path.stem])
        description = yaml.safe_load(path.read_text())["description"]
        assert description.split()[0] in line, path.stem


def test_a_shipped_scenario_is_named_without_a_path(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)  # far from the checkout: the name must resolve through the package
    assert main(["plan", "map1-heading0", "--json", "plan.json"]) == 0
    assert json.loads((tmp_path / "plan.json").read_text())["status"] == "ok"
    assert main(["plan", "no-such-scenario"]) == 2
    assert "no-such-scenario: cannot read file" in capsys.readouterr().err


def _subparsers(parser):
    import argparse

    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            yield from action.choices.items()


def test_every_option_of_every_command_explains_itself():
    """Regression: 12 of 19 options had no help text, and exit codes lived only in the README."""
    from skyscout.sim.cli.main import _EXIT_CODES, _build_parser

    parser = _build_parser()
    commands = dict(_subparsers(parser))
    assert set(commands) == set(_EXIT_CODES)
    for name, sub in commands.items():
        for action in sub._actions:
            assert action.help, f"{name} {action.option_strings or action.dest}: no help"
        assert "examples:" in sub.epilog and f"skyscout {name}" in sub.epilog, name
        assert "exit codes: 0" in sub.epilog, name
    for name, sub in dict(_subparsers(commands["uplink"])).items():
        assert all(a.help for a in sub._actions), name


def test_quiet_prints_nothing_on_stdout_and_verbose_says_where_the_input_was(tmp_path):
    res = _cli("plan", "map1-heading0", "-q", "--json", str(tmp_path / "p.json"))
    assert res.returncode == 0 and res.stdout == "" and (tmp_path / "p.json").is_file()
    res = _cli("-v", "plan", "map1-heading0")
    assert res.returncode == 0 and "map1-heading0: modified A* ok" in res.stdout
    assert "scenarios/map1-heading0.yaml" in res.stderr and "skyscout plan: exit 0 after" in res.stderr


def test_a_closed_output_pipe_ends_quietly():
    """Regression: `skyscout uplink decode ... | head` ended in a BrokenPipeError traceback."""
    packet = _cli("uplink", "encode", '{"mission": 3}').stdout.strip()
    proc = subprocess.Popen([sys.executable, "-m", "skyscout", "uplink", "decode", packet], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, cwd=ROOT)
    proc.stdout.read(1)
    proc.stdout.close()  # the reader goes away after one byte, as `head -c1` would
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) in (0, 141) and "Traceback" not in err and "BrokenPipe" not in err


def test_first_run_compile_notice_only_without_a_kernel_cache(tmp_path, monkeypatch):
    import importlib.util
    import os
    import types

    from skyscout.sim.cli import main as cli_main

    src = tmp_path / "kernels.py"
    src.write_text("")
    monkeypatch.setattr(importlib.util, "find_spec", lambda name: types.SimpleNamespace(origin=str(src)))
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    assert "compiling" in cli_main._compile_notice("plan")
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    index = cache / "kernels.search-10.py311.nbi"
    index.write_text("")
    os.utime(index, (src.stat().st_mtime + 1, src.stat().st_mtime + 1))
    assert cli_main._compile_notice("plan") is None
    os.utime(index, (src.stat().st_mtime - 10, src.stat().st_mtime - 10))  # older than the source: stale
    assert "compiling" in cli_main._compile_notice("plan")
    assert cli_main._compile_notice("scenarios") is None


def test_the_compile_notice_waits_until_the_inputs_are_good(tmp_path, monkeypatch, capsys):
    """Regression: on a cold kernel cache a refused scenario printed the compile notice and then
    its problem: two lines where bad input promises one."""
    from skyscout.sim.cli import main as cli_main

    monkeypatch.setattr(cli_main, "_compile_notice", lambda command: "skyscout: compiling (test)")
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nmission: 9\n")
    assert main(["plan", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err and not any("compiling" in line for line in err), err
    assert main(["plan", "map1-heading0"]) == 0
    assert capsys.readouterr().err.strip().splitlines() == ["skyscout: compiling (test)"]
