"""The pytest plugin: users' scenario files with an expect: block become test items that fly on
their plant, fail with the bands that did not hold, write their outputs where asked, and run
under pytest-xdist."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from skyscout.sim.core import resources
from skyscout.sim.testing.pytest_plugin import is_scenario_file

SHORT = {"plant": "linear", "duration_s": 12.0}


def _scenario(folder: Path, name: str, expect: dict, **over) -> Path:
    data = yaml.safe_load((resources.scenario_dir() / "mission3-loiter-r100.yaml").read_text())
    data.update(SHORT, name=name, expect=expect, **over)
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_every_shipped_scenario_is_a_plugin_item_with_bands():
    for path in resources.shipped_scenarios():
        assert is_scenario_file(path), f"{path.name}: a shipped scenario must say what it checks (expect:)"
    for path in resources.shipped_campaigns():
        assert not is_scenario_file(path), path.name


def test_files_that_are_not_scenarios_are_left_alone(tmp_path):
    (tmp_path / "ci.yaml").write_text("jobs: {test: {runs-on: linux}}\n")
    (tmp_path / "broken.yaml").write_text("a: [1,\n")
    (tmp_path / "list.yml").write_text("- start\n- expect\n")
    (tmp_path / "notes.txt").write_text("start: 1\nexpect: 2\n")
    assert not any(is_scenario_file(p) for p in tmp_path.iterdir())


def test_a_passing_and_a_failing_scenario(pytester: pytest.Pytester, tmp_path):
    folder = pytester.mkdir("my_scenarios")
    _scenario(folder, "holds", {"status": "ok", "xte_max_m": {"max": 50.0}})
    _scenario(
        folder, "too-tight", {"status": "ok", "xte_max_m": {"max": 1e-6}, "alt_err_m": {"min": -1e-9, "max": 1e-9}}
    )
    out = tmp_path / "outs"
    res = pytester.runpytest_subprocess("my_scenarios", "--skyscout-out", str(out), "-p", "no:cacheprovider")
    res.assert_outcomes(passed=1, failed=1)
    text = res.stdout.str()
    assert "too-tight [linear, seed 0]: status ok" in text and "band failed: expect.xte_max_m: above max 1e-06" in text
    assert "Traceback" not in text
    assert json.loads((out / "holds" / "metrics.json").read_text())["status"] == "ok"
    assert (out / "too-tight" / "trajectory.csv").is_file()
    assert (out / "too-tight" / "flight.rrd").is_file() and not (out / "holds" / "flight.rrd").exists()


def test_a_bad_scenario_fails_with_its_one_line_problems(pytester: pytest.Pytester):
    folder = pytester.mkdir("bad")
    _scenario(folder, "typo", {"status": "ok"}, duration_sec=3)
    res = pytester.runpytest_subprocess("bad", "-p", "no:cacheprovider")
    res.assert_outcomes(failed=1)
    assert "bad scenario:" in res.stdout.str() and "duration_sec: unknown key" in res.stdout.str()


def test_runs_under_xdist(pytester: pytest.Pytester, tmp_path):
    folder = pytester.mkdir("many")
    for k in range(3):
        _scenario(folder, f"s{k}", {"status": "ok"}, seed=k)
    res = pytester.runpytest_subprocess(
        "many", "-n", "2", "--skyscout-out", str(tmp_path / "o"), "-p", "no:cacheprovider"
    )
    res.assert_outcomes(passed=3)
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == ["s0", "s1", "s2"]


def test_can_be_switched_off_by_ini(pytester: pytest.Pytester):
    _scenario(pytester.mkdir("off"), "x", {"status": "ok"})
    pytester.makeini("[pytest]\nskyscout_scenarios = false\n")
    res = pytester.runpytest_subprocess("off", "-p", "no:cacheprovider")
    assert res.ret == pytest.ExitCode.NO_TESTS_COLLECTED
