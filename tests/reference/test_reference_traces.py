"""Pinned closed-loop traces: a JSBSim flight in light turbulence with fcc sensors, and a linear
loiter. A failure prints channel, time, reference, value and delta; if the change was meant to
alter trajectories, regenerate with tests/reference/regenerate.py and say why in the commit."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
_spec = importlib.util.spec_from_file_location("reference_regenerate", HERE / "regenerate.py")
regen = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(regen)

# 1e-6 relative + 1e-9 absolute: the CSV keeps 12 significant digits and the runs are
# deterministic (same seed, same call sequence), so anything larger is a behaviour change.
RTOL, ATOL = 1e-6, 1e-9


@pytest.mark.jsbsim
@pytest.mark.parametrize("case", regen.CASES, ids=[c[0] for c in regen.CASES])
def test_trace_matches_the_pinned_reference(case):
    name, scenario, plant, overrides = case
    ref = np.loadtxt(HERE / f"{name}.csv", delimiter=",", skiprows=1, ndmin=2)
    got = regen.trace(scenario, plant, overrides)
    assert got.shape == ref.shape, f"{name}: {got.shape[0]} rows, reference has {ref.shape[0]}"
    bad = ~np.isclose(got, ref, rtol=RTOL, atol=ATOL)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        pytest.fail(f"{name}: channel {regen.CHANNELS[j]} at t={ref[i, 0]:.2f} s: reference {ref[i, j]:.9g}, "
                    f"value {got[i, j]:.9g}, delta {got[i, j] - ref[i, j]:.3g} ({int(bad.sum())} values differ)")
