"""pytest plugin (entry point `pytest11: skyscout`): scenario files with an `expect:` block are test items.

`pytest my_scenarios/ -n 2` collects every YAML file that is a scenario (a mapping with `start`
and `expect`), flies it on the plant it names with the seed it names, and fails the item with
the bands that did not hold (one line each, no traceback). Each flight's outputs
(metrics.json, trajectory.csv, plan.json) go to `--skyscout-out DIR/<file stem>/` (default:
pytest's temporary folder), with a Rerun recording when the flight failed (`--skyscout-record`).
Works with pytest-xdist: each worker collects and flies its share.

The plugin loads in every pytest session of an environment with skyscout installed, so it
imports the harness (JSBSim, numba) only when a scenario file is collected.
"""

from __future__ import annotations

import importlib
import tempfile
from pathlib import Path

import pytest
import yaml

_MAX_PROBE_BYTES = 1 << 20  # a YAML file larger than this is not a scenario the plugin flies


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("skyscout", "skyscout scenario files")
    group.addoption("--skyscout-out", metavar="DIR", default=None,
                    help="write each scenario's outputs under DIR/<file stem>/ (default: pytest's temporary folder)")
    group.addoption("--skyscout-record", choices=("failed", "all", "none"), default="failed",
                    help="write a Rerun recording (flight.rrd) beside the outputs: of failed flights (default), "
                         "of all, or of none")
    parser.addini("skyscout_scenarios", type="bool", default=True,
                  help="collect scenario YAML files that have an expect: block as test items (default true)")


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "skyscout_scenario: a scenario file flown by the skyscout plugin")


def is_scenario_file(path: Path) -> bool:
    """A YAML mapping with `start` and `expect` keys, read cheaply (anything unreadable is not one)."""
    if path.suffix not in (".yaml", ".yml"):
        return False
    try:
        if not path.is_file() or path.stat().st_size > _MAX_PROBE_BYTES:
            return False
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return False
    return isinstance(data, dict) and "expect" in data and "start" in data


def pytest_collect_file(file_path: Path, parent: pytest.Collector):
    if parent.config.getini("skyscout_scenarios") and is_scenario_file(file_path):
        return ScenarioFile.from_parent(parent, path=file_path)
    return None


class ScenarioFile(pytest.File):
    def collect(self):
        item = ScenarioItem.from_parent(self, name=self.path.stem)
        item.add_marker("skyscout_scenario")
        yield item


class ScenarioFailed(Exception):
    """The flight ended with a status other than ok, or some expect: bands did not hold."""

    def __init__(self, lines: list[str]):
        super().__init__("\n".join(lines))
        self.lines = lines


class ScenarioItem(pytest.Item):
    """One scenario file flown once, on the plant and with the seed it names."""

    def _out_dir(self) -> Path:
        base = self.config.getoption("skyscout_out")
        if base is not None:
            return Path(base) / self.path.stem
        factory = getattr(self.config, "_tmp_path_factory", None)
        if factory is not None:
            return factory.mktemp(self.path.stem, numbered=True)
        return Path(tempfile.mkdtemp(prefix=f"skyscout-{self.path.stem}-"))

    def runtest(self) -> None:
        # the harness is imported here, not at plugin load: it brings JSBSim and numba (~1 s)
        yamlio = importlib.import_module("skyscout.sim.config.yamlio")
        scenario = importlib.import_module("skyscout.sim.config.scenario")
        fly = importlib.import_module("skyscout.sim.flight.fly")
        recorder = importlib.import_module("skyscout.sim.viz.writer")
        try:
            sc = scenario.load_scenario(self.path)
        except yamlio.InputError as exc:
            raise ScenarioFailed([f"bad scenario: {p}" for p in exc.problems]) from None
        result = fly.fly_scenario(sc)
        failed = result.metrics["status"] != "ok" or not result.passed
        record = self.config.getoption("skyscout_record")
        out = self._out_dir()
        rrd = out / "flight.rrd" if record == "all" or (record == "failed" and failed) else None
        note = ""
        try:
            fly.write_flight_outputs(result, out, rrd=rrd)
        except recorder.RecordingError as exc:
            note, rrd = f" (recording not written: {exc})", None
        self.user_properties.append(("skyscout_outputs", str(out)))
        if not failed:
            return
        head = f"{sc.name} [{result.plant}, seed {result.seed}]: status {result.metrics['status']}"
        lines = [head, *(f"  band failed: {line}" for line in result.failures)]
        lines.append(f"  outputs: {out}" + (f", recording: {rrd}" if rrd else "") + note)
        raise ScenarioFailed(lines)

    def repr_failure(self, excinfo, style=None):
        if isinstance(excinfo.value, ScenarioFailed):
            return str(excinfo.value)
        return super().repr_failure(excinfo, style=style)

    def reportinfo(self):
        return self.path, None, f"scenario {self.name}"
