"""The examples in examples/ run as the README and docs/api.md show them."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


@pytest.mark.jsbsim
def test_fly_two_plants_flies_both_plants(capsys):
    spec = importlib.util.spec_from_file_location("fly_two_plants", EXAMPLES / "fly_two_plants.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    metrics = module.main("map1-heading0")
    assert set(metrics) == {"jsbsim", "linear"}
    assert all(m["status"] == "ok" and m["xte_max_m"] < 10.0 for m in metrics.values())
    out = capsys.readouterr().out
    assert "jsbsim: ok" in out and "linear: ok" in out
