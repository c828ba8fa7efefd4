"""Total-energy control (gnc.autopilot.tecs_step, issue 16 item 1) flown closed loop on both
plants: mission 1's steady 20 deg bank holds its speed and height without a limit cycle.

The identified model (the surrogate) makes the airspeed rate jump with the throttle and the
elevator themselves (X_throttle 6.4 m/s^2 per full throttle, X_elevator 10 m/s^2 per rad), so an
unfiltered accelerometer airspeed rate closes a loop of gain above 1 within one 20 ms step: the
throttle banged 0 <-> 1 and the speed ran to 18 m/s. With too much energy-balance damping the
flight-path command banged between its limits at ~5 rad/s on JSBSim too."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("jsbsim")

from skyscout.sim.config.scenario import load_scenario  # noqa: E402
from skyscout.sim.flight.fly import fly_scenario  # noqa: E402

pytestmark = pytest.mark.jsbsim

SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "mission1-bank-hold.yaml"


@pytest.mark.parametrize("plant", ["jsbsim", "linear"])
def test_energy_control_holds_speed_and_height_in_a_steady_turn(plant):
    """GIVEN mission 1 (20 deg bank, 13 m/s, 100 m, calm) flown with longitudinal tecs WHEN the
    turn is established (t >= 10 s) THEN the airspeed stays within 1 m/s of 13 and the height
    within 3 m of 100, the flight-path command is off its 0.25 rad limit nearly always and the
    throttle is not banging between its stops."""
    sc = load_scenario(SCENARIO).with_overrides({"autopilot": {"longitudinal": "tecs"}})
    r = fly_scenario(sc, plant=plant)
    assert r.metrics["status"] == "ok"
    tr = r.trajectory
    m = tr["t_s"] >= 10.0
    assert np.max(np.abs(tr["airspeed_mps"][m] - 13.0)) <= 1.0
    assert np.max(np.abs(tr["alt_m"][m] - 100.0)) <= 3.0
    assert np.mean(np.abs(tr["gamma_cmd_rad"][m]) >= 0.25 - 1e-9) <= 0.02
    thr = tr["throttle_norm"][m]
    assert np.mean((thr <= 0.0) | (thr >= 1.0)) <= 0.02
    assert np.std(np.diff(thr)) <= 0.01  # step to step: a bang-bang throttle moves ~0.5 a step


LINE = Path(__file__).resolve().parents[2] / "scenarios" / "mission2-line-heading0.yaml"


@pytest.mark.parametrize("plant, alt_band_m", [("jsbsim", 3.5), ("linear", 2.5)])
def test_energy_control_opens_the_throttle_in_a_downdraft_and_closes_it_in_an_updraft(plant, alt_band_m):
    """GIVEN level flight on a line (calm, ideal sensors) WHEN a 1-cos vertical gust of 4 m/s peak
    over 100 m of air path passes at t = 30 s THEN in the downdraft the throttle reaches full and
    the height stays within the band (3.5 m JSBSim, 2.5 m surrogate), and in the updraft the
    throttle closes and the height stays within 3.5 m. The airspeed rate read with gravity from
    the inertial climb rate instead of the attitude (the law before) saw the downdraft as an
    acceleration: the throttle peaked at 0.92 / 0.83 and the height fell 4.1 / 3.2 m."""
    for vertical_mps in (-4.0, 4.0):
        sc = load_scenario(LINE).with_overrides({"duration_s": 60.0, "wind": {"gusts": [
            {"start_s": 30.0, "length_m": 100.0, "amplitude_mps": 0.0, "vertical_mps": vertical_mps}]}})
        r = fly_scenario(sc, plant=plant)
        assert r.metrics["status"] == "ok"
        tr = r.trajectory
        t = tr["t_s"]
        gust, after = (t >= 30.0) & (t < 40.0), t >= 30.0
        assert np.max(np.abs(tr["wind_d_mps"][gust])) == pytest.approx(4.0, abs=0.01)
        err_m = np.max(np.abs(tr["alt_m"][after] - tr["alt_cmd_m"][after]))
        thr = tr["throttle_norm"][gust]
        if vertical_mps < 0.0:
            assert thr.max() >= 0.99 and err_m <= alt_band_m, (thr.max(), err_m)
        else:
            assert thr.min() == 0.0 and err_m <= 3.5, (thr.min(), err_m)
