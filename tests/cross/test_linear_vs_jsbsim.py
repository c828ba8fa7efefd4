"""LinearPlant (identified model) against JsbsimPlant (fitted nonlinear model) near trim, with
small 3-2-1-1 doublets through the same Plant interface and project sign conventions; the
surrogate's formulation flown with JSBSim's own linear model; the default surrogate (physical
sideslip row, sim/plants/linear/plant.py docstring) on missions 1, 3 and 4 against JSBSim."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("jsbsim")
linear_plant = pytest.importorskip("skyscout.sim.plants.linear.plant")

from skyscout.gnc.state import SurfaceCmd  # noqa: E402
from skyscout.sim.core.plant import CALM, InitialCondition  # noqa: E402
from skyscout.sim.model_id.fit import nrmse  # noqa: E402
from skyscout.sim.plants.jsbsim.plant import JsbsimPlant  # noqa: E402

pytestmark = pytest.mark.jsbsim

ROOT = Path(__file__).resolve().parents[2]
DT = 0.02  # s
AMP = math.radians(1.0)  # small: both models near their linear range


def _3211(t: float, unit_s: float) -> float:
    k = (t - 0.5) / unit_s
    if k < 0:
        return 0.0
    for lim, v in ((3, 1.0), (5, -1.0), (6, 1.0), (7, -1.0)):
        if k < lim:
            return v
    return 0.0


def _fly(plant, surface: str, unit_s: float, n: int):
    ic = InitialCondition(pos_ne_m=(0.0, 0.0), alt_m=100.0, heading_rad=0.3, airspeed_mps=13.0)
    s0 = plant.reset(ic)
    c0 = plant.trim_cmd()
    out = [np.zeros(6)]
    for k in range(n):
        u = AMP * _3211(k * DT, unit_s)
        cmd = SurfaceCmd(c0.aileron_rad + (u if surface == "aileron" else 0.0),
                         c0.elevator_rad + (u if surface == "elevator" else 0.0),
                         c0.rudder_rad + (u if surface == "rudder" else 0.0), c0.throttle_norm)
        s = plant.step(cmd, CALM, DT)
        out.append(np.array([*(s.omega_frd_radps - s0.omega_frd_radps), s.roll_rad - s0.roll_rad,
                             s.pitch_rad - s0.pitch_rad, s.alt_m - s0.alt_m]))
    return np.array(out)


@pytest.mark.parametrize("sideslip_row,min_corr", [("identified", 0.9), ("physical", 0.85)])
@pytest.mark.parametrize("surface,unit_s,channels", [
    ("elevator", 0.5, {"q": 1, "theta": 4}),
    ("aileron", 0.25, {"p": 0, "phi": 3, "r": 2}),
    ("rudder", 0.25, {"p": 0, "phi": 3, "r": 2}),
])
def test_small_doublet_responses_agree(surface, unit_s, channels, sideslip_row, min_corr):
    """GIVEN both plants trimmed at 13 m/s WHEN the same 1 deg 3-2-1-1 is applied about each
    one's trim THEN rates and attitudes agree to NRMSE <= 15 % over 10 s (the fidelity target),
    with the same signs (correlation > min_corr). The JSBSim moments were fitted to the identified
    model's doublet responses, its sideslip row included, so the surrogate with the identified row
    is closest here (NRMSE <= 7 %, correlation >= 0.94); with the physical row the rudder 3-2-1-1's
    roll rate drifts most (NRMSE 7 %, correlation 0.895; every other channel >= 0.96): 0.85
    still fails a response of the wrong sign or shape. The elevator's theta was 16.7 % (a strict
    xfail of issue 14) before the re-fit took the short period, phugoid and doublets with the
    propeller's rpm as a state."""
    lin = _fly(linear_plant.LinearPlant(sideslip_row=sideslip_row), surface, unit_s, 500)
    nl = _fly(JsbsimPlant(), surface, unit_s, 500)
    for name, k in channels.items():
        assert nrmse(nl[:, k], lin[:, k]) <= 0.15, name
        assert np.corrcoef(nl[:, k], lin[:, k])[0, 1] > min_corr, name


def test_altitude_stays_together_after_an_elevator_doublet():
    """The climb after a 1 deg elevator 3-2-1-1 agrees within 1 m over 5 s (the phugoid of the
    two models differs by ~4 % in frequency and 0.03 in damping)."""
    lin = _fly(linear_plant.LinearPlant(), "elevator", 0.5, 250)
    nl = _fly(JsbsimPlant(), "elevator", 0.5, 250)
    np.testing.assert_allclose(nl[:, 5], lin[:, 5], atol=1.0)  # 1 m: linearisation over 5 s


def _fly_shipped(monkeypatch, name: str, plant: str, model: dict | None = None):
    from skyscout.sim.config.scenario import load_scenario
    from skyscout.sim.flight import fly

    if model is not None:
        monkeypatch.setattr(fly, "make_plant", lambda *_: linear_plant.LinearPlant(model=model))
    return fly.fly_scenario(load_scenario(ROOT / "scenarios" / name), plant=plant).metrics


@pytest.mark.parametrize("name", ["map1-heading0.yaml", "map2-heading30.yaml"])
def test_surrogate_formulation_flies_jsbsims_linear_model_like_jsbsim(monkeypatch, name):
    """Regression for the turn kinematics (sim/plants/linear/plant.py docstring): the surrogate flown with
    JSBSim's OWN linearisation must fly mission 4 like JSBSim. GIVEN the shipped map flight (calm,
    ideal sensors) WHEN flown by JSBSim and by LinearPlant(model=JSBSim's linear model) THEN XTE
    RMS and max agree within 20 % (the issue-4 band; measured 0.92-1.02; the old kinematics gave
    1.47-1.54 on map I). What is left between the identified surrogate and JSBSim is then the
    difference of the two aircraft (identified vs fitted matrices), not the surrogate's formulation."""
    from skyscout.sim.model_id.fidelity import jsbsim_linearised_model

    js = _fly_shipped(monkeypatch, name, "jsbsim")
    lin = _fly_shipped(monkeypatch, name, "linear", jsbsim_linearised_model())
    assert js["status"] == lin["status"] == "ok"
    for k in ("xte_rms_m", "xte_max_m"):
        assert 0.8 <= lin[k] / js[k] <= 1.2, (k, lin[k], js[k])


_SHORT_OF_ISSUE_4 = ("issue 14: the surrogate's lateral channel. Since total-energy control is the default "
                     "(issue 16, pitch_kd_s 0.8) JSBSim's mission 1 bank error 5 s after the command fell "
                     "from 0.501 to 0.455 deg while the surrogate's went 0.579 -> 0.683 deg (ratio 1.50): "
                     "its steady 20 deg turn needs 0.026 rad of aileron against JSBSim's 0.004, which the "
                     "bank integrator (ki/kp 0.25 1/s) winds up slowly. Mission 3: 0.073 m against 0.093 "
                     "(0.79; the surrogate flies the circle better)")


@pytest.mark.parametrize("name,figure", [
    pytest.param("mission1-bank-hold.yaml", "bank_err_after_5s_max_deg",
                 marks=pytest.mark.xfail(strict=True, reason=_SHORT_OF_ISSUE_4)),
    pytest.param("mission3-loiter-r100.yaml", "radius_err_rms_m",
                 marks=pytest.mark.xfail(strict=True, reason=_SHORT_OF_ISSUE_4))])
def test_surrogate_flies_missions_1_and_3_within_20_percent_of_jsbsim(monkeypatch, name, figure):
    """Issue 4: the default surrogate's (physical sideslip row) mission 1 bank error and mission 3
    radius error are within 20 % of JSBSim's: measured 1.16 (0.579 deg against 0.501) and 0.81
    (0.074 m against 0.091) with the thesis's longitudinal loops, since issue 14's re-fit with the
    propeller's rpm as a state; with total-energy control, 1.50 and 0.79 (_SHORT_OF_ISSUE_4)."""
    js = _fly_shipped(monkeypatch, name, "jsbsim")
    lin = _fly_shipped(monkeypatch, name, "linear")
    assert 0.8 <= lin[figure] / js[figure] <= 1.2, (lin[figure], js[figure])


@pytest.mark.parametrize("name", ["map1-heading0.yaml", "map2-heading30.yaml"])
def test_surrogate_flies_mission_4_within_20_percent_of_jsbsim(monkeypatch, name):
    """Issue 4: the default surrogate (physical sideslip row, sim/plants/linear/plant.py docstring) flies
    the planned path of map I (heading 0) and map II (heading 30) within 20 % of JSBSim's XTE RMS
    and max (measured on the propeller airframe with issue 16's coordinated turns: 1.15 / 1.05 and
    1.13 / 1.12; map II's max was 1.30 with the thesis's rudder law, a strict xfail of issue 14 item
    5). Regression for the identified sideslip row as
    the default: it gives 1.57 / 1.32 and 1.87 / 1.92 (its aileron and rudder side forces make
    sideslip, and so track, that no rigid aircraft makes)."""
    js = _fly_shipped(monkeypatch, name, "jsbsim")
    lin = _fly_shipped(monkeypatch, name, "linear")
    assert js["status"] == lin["status"] == "ok" and js["reached_goal"] and lin["reached_goal"]
    for k in ("xte_rms_m", "xte_max_m"):
        assert 0.8 <= lin[k] / js[k] <= 1.2, (k, lin[k], js[k])
