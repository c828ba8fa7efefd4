"""Pinned closed-loop traces: a JSBSim flight in light turbulence with fcc sensors, and a linear
loiter. Across machines each value must stay within its band (NAME.band.csv: how far a 1-ulp
change of the start state drifts by then, x10; see regenerate.py); on one machine the trace is
bit-identical from process to process. A failure prints channel, time, reference, value, delta and
band; if the change was meant to alter trajectories, regenerate with tests/reference/regenerate.py
and say why in the commit."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
_spec = importlib.util.spec_from_file_location("reference_regenerate", HERE / "regenerate.py")
regen = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(regen)
IDS = [c[0] for c in regen.CASES]


def _load(path: Path) -> np.ndarray:
    return np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


@pytest.mark.jsbsim
@pytest.mark.parametrize("case", regen.CASES, ids=IDS)
def test_trace_stays_within_its_band_of_the_pinned_reference(case):
    name, scenario, plant, overrides = case
    ref, band = _load(HERE / f"{name}.csv"), _load(HERE / f"{name}.band.csv")
    got = regen.trace(scenario, plant, overrides)
    assert got.shape == ref.shape == band.shape, f"{name}: {got.shape[0]} rows, reference has {ref.shape[0]}"
    bad = ~(np.abs(got - ref) <= band)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        pytest.fail(f"{name}: channel {regen.CHANNELS[j]} at t={ref[i, 0]:.2f} s: reference {ref[i, j]:.12g}, "
                    f"value {got[i, j]:.12g}, delta {got[i, j] - ref[i, j]:.3g} > band {band[i, j]:.3g} "
                    f"({int(bad.sum())} values outside)")


def test_bands_are_tight_enough_to_catch_a_behaviour_change():
    """The bands stay far below what a real change moves: 1 mm of position and 1e-4 rad of attitude
    over the 30 s flights (a gain change moves them by metres and degrees). A 1-ulp start
    difference that takes a clamp or anti-windup branch a step earlier can widen a band past
    these (a trial pin of map1_jsbsim_light_wind reached 2 mm): find that branch before loosening."""
    for name in IDS:
        band = _load(HERE / f"{name}.band.csv")
        cols = {c: band[:, k] for k, c in enumerate(regen.CHANNELS)}
        assert max(cols["pos_n_m"].max(), cols["pos_e_m"].max(), cols["alt_m"].max()) < 1e-3, name
        assert max(cols["roll_rad"].max(), cols["pitch_rad"].max(), cols["heading_rad"].max()) < 1e-4, name


@pytest.mark.jsbsim
def test_a_small_behaviour_change_leaves_the_band():
    """The band catches a small real change: the light-wind flight with the descent limited as the
    climb (14.3 deg, the limit before descent_limit_deg: the flight descends beyond it for 0.04 s)
    leaves it."""
    name, scenario, plant, overrides = regen.CASES[0]
    ref, band = _load(HERE / f"{name}.csv"), _load(HERE / f"{name}.band.csv")
    changed = regen.trace(scenario, plant, {**overrides, "guidance": {"descent_limit_deg": 14.3239}})
    assert (np.abs(changed - ref) > band).any(), f"{name}: a changed descent limit stays within the band"


@pytest.mark.jsbsim
@pytest.mark.parametrize("case", regen.CASES, ids=IDS)
def test_trace_is_bit_identical_from_process_to_process(case):
    """Same machine, same inputs: the trace of a fresh interpreter equals this one's bit for bit."""
    name, scenario, plant, overrides = case
    here = regen.trace(scenario, plant, overrides)
    code = (f"import importlib.util, json, sys\n"
            f"s = importlib.util.spec_from_file_location('r', {str(HERE / 'regenerate.py')!r})\n"
            f"m = importlib.util.module_from_spec(s); s.loader.exec_module(m)\n"
            f"t = m.trace({scenario!r}, {plant!r}, json.loads({json.dumps(overrides)!r}))\n"
            f"sys.stdout.write(t.tobytes().hex())\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    there = np.frombuffer(bytes.fromhex(res.stdout), dtype=here.dtype).reshape(here.shape)
    assert there.tobytes() == here.tobytes(), f"{name}: differs between processes on one machine"
