"""LinearPlant: trim, exact discretisation, project signs, wind through the relative velocity, turn
kinematics, the selectable sideslip equation; LinearPlantBatch against single plants; the kernel
without numba."""

from __future__ import annotations

import ast
import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import yaml

from skyscout.gnc.state import SurfaceCmd
from skyscout.sim.core.plant import CALM, AirSample, InitialCondition
from skyscout.sim.plants.linear.plant import (
    _AIRCRAFT_XML,
    _IDENTIFIED_YAML,
    PHYSICAL_SIDESLIP_KEY,
    LinearPlant,
    LinearPlantBatch,
    _aero_properties,
    one_g_stall_airspeed_mps,
    surrogate_matrices,
)

DT_S = 0.02


def _ic(heading_rad=0.0, airspeed_mps=13.0):
    return InitialCondition(pos_ne_m=(10.0, -20.0), alt_m=100.0, heading_rad=heading_rad,
                            airspeed_mps=airspeed_mps)


def _fly(plant, cmd, n, air=CALM):
    s = None
    for _ in range(n):
        s = plant.step(cmd, air, DT_S)
    return s


def test_trim_holds_without_input_or_wind():
    # GIVEN a plant trimmed at 13 m/s heading 30 deg WHEN the trim commands are held for 10 s
    plant = LinearPlant()
    s0 = plant.reset(_ic(math.radians(30.0)))
    s = _fly(plant, plant.trim_cmd(), 500)
    # THEN attitude, rates and airspeed stay constant (1e-9: rounding only, nothing is excited)
    np.testing.assert_allclose(s.euler_rad, s0.euler_rad, atol=1e-9)
    np.testing.assert_allclose(s.omega_frd_radps, 0.0, atol=1e-9)
    assert s.airspeed_mps == pytest.approx(13.0, abs=1e-9)
    assert s.alt_m == pytest.approx(100.0, abs=1e-9)
    # and it flew 130 m level along the heading, theta = alpha (1e-6 m: sum of 500 trapezoid steps)
    d = s.pos_ned_m[:2] - s0.pos_ned_m[:2]
    np.testing.assert_allclose(d, 130.0 * np.array([math.cos(math.radians(30)), math.sin(math.radians(30))]), atol=1e-6)
    assert s.t_s == pytest.approx(10.0, abs=1e-9)


def _model() -> dict:
    with open(_IDENTIFIED_YAML, encoding="utf-8") as f:
        return yaml.safe_load(f)


@pytest.mark.parametrize("sideslip_row", ["physical", "identified"])
def test_discrete_eigenvalues_match_identified_continuous_ones(sideslip_row):
    # GIVEN the identified A matrices (lateral row 0 the physical one, or the identified one)
    # WHEN discretised for 20 ms
    plant = LinearPlant(sideslip_row=sideslip_row)
    model = _model()
    if sideslip_row == "physical":
        model["lateral"]["A"][0] = model[PHYSICAL_SIDESLIP_KEY]["A"]
    lon, lat = plant.discrete(DT_S)
    for rows, key in ((lon, "longitudinal"), (lat, "lateral")):
        ad = np.array(rows)[:, :4]
        cont = np.linalg.eigvals(np.array(model[key]["A"]))
        disc = np.linalg.eigvals(ad)
        # THEN exp(lambda dt) are the discrete eigenvalues (1e-10: expm round-off)
        np.testing.assert_allclose(np.sort_complex(disc), np.sort_complex(np.exp(cont * DT_S)), atol=1e-10)


def test_positive_aileron_rolls_right_and_turns_right():
    # GIVEN trim WHEN aileron_rad > 0 (project sign: rolls right) is held for 0.3 s
    plant = LinearPlant()
    plant.reset(_ic())
    trim = plant.trim_cmd()
    s = _fly(plant, SurfaceCmd(0.02, trim.elevator_rad, 0.0, trim.throttle_norm), 15)
    # THEN roll rate and bank are positive (right wing down) and the heading swings right
    assert s.omega_frd_radps[0] > 0.0 and s.roll_rad > 0.0
    s = _fly(plant, SurfaceCmd(0.0, trim.elevator_rad, 0.0, trim.throttle_norm), 50)
    assert s.heading_rad > 0.0


def test_positive_elevator_pitches_nose_down():
    # GIVEN trim WHEN elevator_rad > 0 (trailing edge down) THEN the pitch rate goes negative
    plant = LinearPlant()
    plant.reset(_ic())
    trim = plant.trim_cmd()
    s = _fly(plant, SurfaceCmd(0.0, trim.elevator_rad + 0.02, 0.0, trim.throttle_norm), 10)
    assert s.omega_frd_radps[1] < 0.0 and s.pitch_rad < plant.trim_alpha_rad


def test_mean_wind_drifts_without_perturbing_the_air_relative_state():
    # GIVEN a steady 5 m/s wind toward the east from the first step on
    plant = LinearPlant()
    s0 = plant.reset(_ic())
    air = AirSample(vel_ned_mps=np.array([0.0, 5.0, 0.0]))
    s = _fly(plant, plant.trim_cmd(), 500, air)
    # THEN airspeed, alpha and beta are untouched (1e-9: no perturbation at all) and the aircraft
    # drifted 50 m east over the 10 s (1e-6 m: trapezoid sums)
    assert s.airspeed_mps == pytest.approx(13.0, abs=1e-9)
    assert s.beta_rad == pytest.approx(0.0, abs=1e-9)
    assert s.pos_ned_m[1] - s0.pos_ned_m[1] == pytest.approx(50.0, abs=1e-6)
    assert s.vel_ned_mps[1] == pytest.approx(5.0, abs=1e-9)


def test_headwind_gust_raises_airspeed_and_crosswind_gust_gives_sideslip():
    # GIVEN level flight north in calm air WHEN the air suddenly moves 2 m/s toward the south
    plant = LinearPlant()
    plant.reset(_ic())
    plant.step(plant.trim_cmd(), CALM, DT_S)
    s = plant.step(plant.trim_cmd(), AirSample(vel_ned_mps=np.array([-2.0, 0.0, 0.0])), DT_S)
    # THEN the airspeed rises by about 2 m/s at once (0.1 m/s: one 20 ms step of the response)
    assert s.airspeed_mps == pytest.approx(15.0, abs=0.1)
    # WHEN instead an eastward gust hits: the air comes from the left, beta = -atan(2/13) < 0
    plant.reset(_ic())
    plant.step(plant.trim_cmd(), CALM, DT_S)
    s = plant.step(plant.trim_cmd(), AirSample(vel_ned_mps=np.array([0.0, 2.0, 0.0])), DT_S)
    assert s.beta_rad == pytest.approx(-math.atan2(2.0, 13.0), abs=0.02)  # 0.02 rad: one step of the response


def test_updraft_raises_the_angle_of_attack():
    # GIVEN level flight in calm air WHEN the air starts rising at 2 m/s (vel_ned down = -2)
    plant = LinearPlant()
    s0 = plant.reset(_ic())
    plant.step(plant.trim_cmd(), CALM, DT_S)
    s = plant.step(plant.trim_cmd(), AirSample(vel_ned_mps=np.array([0.0, 0.0, -2.0])), 0.002)
    # THEN alpha jumps by atan(2/13), less what the short period removes in the 2 ms step
    # (alpha decays at ~12 1/s in the identified model: 3 % allowed)
    jump = math.atan2(2.0, 13.0)
    assert 0.97 * jump < s.alpha_rad - s0.alpha_rad <= jump
    # and the inertial velocity did not jump (the air moved, not the aircraft; 0.05 m/s: one step)
    assert s.vel_ned_mps[2] == pytest.approx(0.0, abs=0.05)


def test_specific_force_in_trim_is_minus_gravity_in_body_axes():
    # GIVEN trim (unaccelerated) THEN the accelerometer reads -g rotated into FRD (1e-9 m/s^2)
    plant = LinearPlant()
    s = plant.reset(_ic())
    th = s.pitch_rad
    np.testing.assert_allclose(s.accel_frd_mps2, [9.80665 * math.sin(th), 0.0, -9.80665 * math.cos(th)], atol=1e-9)


def test_steady_turn_ground_track_is_a_circle_of_radius_v_over_turn_rate():
    # GIVEN aileron and rudder that hold a steady ~17 deg bank with little sideslip (the steady
    # solution of the identified lateral model) WHEN settled for 30 s
    plant = LinearPlant()
    plant.reset(_ic())
    trim = plant.trim_cmd()
    cmd = SurfaceCmd(-0.0234, trim.elevator_rad, -0.0965, trim.throttle_norm)
    s = _fly(plant, cmd, 1500)
    assert s.roll_rad > 0.2  # right turn with the project sign
    phi, theta, _ = s.euler_rad
    _, q, r = s.omega_frd_radps
    psi_dot = (q * math.sin(phi) + r * math.cos(phi)) / math.cos(theta)  # Euler kinematics, body rates
    # WHEN a quarter turn more is flown THEN the positions lie on a circle of radius V/psi_dot
    # (1e-3 relative: the slow spiral mode, tau 2.7 s, has decayed to ~1e-5 but alpha/theta keep V
    # slightly off the horizontal through the bank)
    pts = [s.pos_ned_m[:2].copy()]
    for _ in range(4):
        s = _fly(plant, cmd, int(0.25 * math.pi / psi_dot / DT_S))
        pts.append(s.pos_ned_m[:2].copy())
    pts = np.array(pts)
    # centre on the right of the velocity, at V/psi_dot
    v = s.vel_ned_mps[:2]
    radius = np.hypot(*v) / psi_dot
    centre = s.pos_ned_m[:2] + radius * np.array([-v[1], v[0]]) / np.hypot(*v)
    np.testing.assert_allclose(np.hypot(*(pts - centre).T), radius, rtol=1e-3)


def _zero_sideslip_turn_surfaces(plant: LinearPlant, phi_rad: float) -> tuple[float, float]:
    """Aileron and rudder [rad, project signs] that hold bank phi_rad at beta = 0: the steady
    solution of the plant's lateral model (beta-dot = phi-dot = p-dot = r-dot = 0)."""
    a, b = plant.a_lat, plant.b_lat  # b columns: aileron, rudder [rad, project signs], air rates
    p, r, ail, rud = np.linalg.solve(np.column_stack([a[:, 2], a[:, 3], b[:, 0], b[:, 1]]), -a[:, 1] * phi_rad)
    return float(ail), float(rud)


@pytest.mark.parametrize("bank_deg", [-20.0, 10.0, 20.0, 30.0])
@pytest.mark.parametrize("sideslip_row,band", [("identified", (0.93, 0.99)), ("physical", (0.96, 1.03))])
def test_zero_sideslip_steady_turn_is_near_the_coordinated_rate(bank_deg, sideslip_row, band):
    """Regression: the heading used to turn at r cos(phi)/cos(theta) (the longitudinal rate state,
    0 in a steady turn, was taken as the body pitch rate), 12 % short of r/(cos phi cos theta) at
    20 deg bank (3 % at 10 deg). GIVEN the surfaces that hold the bank at zero sideslip WHEN settled
    for 30 s THEN the heading turns near g tan(phi)/V, the rate of a rigid body at beta = 0 without
    side force. The identified beta row (gravity term 0.7231 = 0.96 g cos(theta0)/V, and the
    side-force entries Y_r, Y_da, Y_dr of fidelity.UNMATCHABLE) makes it 0.94-0.98 of it; the
    physical row 0.975-1.016: its rudder side force (Y_dr 0.096 with the rudder that balances the
    yaw) takes ~4 % off, the linear gravity term (g/V) phi instead of sin phi adds phi/sin(phi) - 1
    (2 % at 20 deg, 5 % at 30 deg)."""
    plant = LinearPlant(sideslip_row=sideslip_row)
    plant.reset(_ic())
    trim = plant.trim_cmd()
    ail, rud = _zero_sideslip_turn_surfaces(plant, math.radians(bank_deg))
    cmd = SurfaceCmd(ail, trim.elevator_rad, rud, trim.throttle_norm)
    s = _fly(plant, cmd, 1500)
    psi0 = s.heading_rad
    s = _fly(plant, cmd, 100)
    psi_dot = math.remainder(s.heading_rad - psi0, 2.0 * math.pi) / (100 * DT_S)
    assert s.roll_rad == pytest.approx(math.radians(bank_deg), abs=1e-3)  # the steady solution holds
    assert s.beta_rad == pytest.approx(0.0, abs=1e-4)
    ratio = psi_dot / (9.80665 * math.tan(s.roll_rad) / s.airspeed_mps)
    assert band[0] <= ratio <= band[1]


def test_reported_body_rates_satisfy_the_euler_kinematics_in_a_bank():
    # GIVEN a steady 25 deg bank and a pitch and roll manoeuvre on top of it
    plant = LinearPlant()
    plant.reset(_ic())
    trim = plant.trim_cmd()
    ail, rud = _zero_sideslip_turn_surfaces(plant, math.radians(25.0))
    _fly(plant, SurfaceCmd(ail, trim.elevator_rad, rud, trim.throttle_norm), 500)
    states = [plant.step(SurfaceCmd(ail + 0.01 * math.sin(0.2 * k), trim.elevator_rad - 0.02 * math.cos(0.15 * k),
                                    rud, trim.throttle_norm), CALM, DT_S) for k in range(100)]
    assert min(abs(s.roll_rad) for s in states) > math.radians(15)
    # THEN the attitude changes between steps match the body rates the plant reports through
    # theta-dot = q cos phi - r sin phi and psi-dot = (q sin phi + r cos phi)/cos theta (central
    # difference of 20 ms steps: the residual is O(dt^2 * rate''), below 2e-3 rad/s here)
    for a, b, c in zip(states, states[1:], states[2:]):
        phi, theta, _ = b.euler_rad
        _, q, r = b.omega_frd_radps
        theta_dot = (c.pitch_rad - a.pitch_rad) / (2 * DT_S)
        psi_dot = math.remainder(c.heading_rad - a.heading_rad, 2 * math.pi) / (2 * DT_S)
        assert theta_dot == pytest.approx(q * math.cos(phi) - r * math.sin(phi), abs=2e-3)
        assert psi_dot == pytest.approx((q * math.sin(phi) + r * math.cos(phi)) / math.cos(theta), abs=2e-3)


def test_identified_sideslip_row_is_the_thesis_row_bit_for_bit():
    # GIVEN identified.yaml WHEN the plant is built with sideslip_row="identified"
    model = _model()
    sign = model["input_sign_to_project"]
    plant = LinearPlant(sideslip_row="identified")
    # THEN its lateral A and B (project signs) are the thesis's numbers exactly, every row
    np.testing.assert_array_equal(plant.a_lat, np.array(model["lateral"]["A"]))
    np.testing.assert_array_equal(plant.b_lat[:, :2],
                                  np.array(model["lateral"]["B"]) * [sign["aileron"], sign["rudder"]])
    np.testing.assert_array_equal(plant.a_lon, np.array(model["longitudinal"]["A"]))
    assert plant.sideslip_row == "identified"


def test_physical_sideslip_row_replaces_only_the_beta_equation():
    # GIVEN the default plant and the identified one
    model = _model()
    sign = model["input_sign_to_project"]
    phys, ident = LinearPlant(), LinearPlant(sideslip_row="identified")
    assert phys.sideslip_row == "physical"
    # THEN row 0 (beta_dot) is identified.yaml's physical_sideslip_row, exactly as stored
    row = model[PHYSICAL_SIDESLIP_KEY]
    np.testing.assert_array_equal(phys.a_lat[0], row["A"])
    np.testing.assert_array_equal(phys.b_lat[0, :2], np.array(row["B"]) * [sign["aileron"], sign["rudder"]])
    # and every other number is the identified one: the phi, p, r rows, the air-rate columns of
    # the moment rows and the whole longitudinal model
    np.testing.assert_array_equal(phys.a_lat[1:], ident.a_lat[1:])
    np.testing.assert_array_equal(phys.b_lat[1:], ident.b_lat[1:])
    np.testing.assert_array_equal(phys.a_lon, ident.a_lon)
    np.testing.assert_array_equal(phys.b_lon, ident.b_lon)
    # the physical row is a rigid body's: side force opposes sideslip, beta_dot/r ~ -cos(alpha0),
    # no aileron side force, a rudder side force of the right sign (TE-left pushes the tail right)
    assert row["A"][0] < 0.0
    assert row["A"][3] == pytest.approx(-math.cos(model["jsbsim_trim"]["alpha_rad"]), abs=0.05)
    assert row["B"][0] == pytest.approx(0.0, abs=1e-6) and row["B"][1] > 0.0
    assert not np.array_equal(phys.a_lat[0], ident.a_lat[0])


def test_aileron_roll_in_makes_no_sudden_sideslip_with_the_physical_row():
    """The identified beta row's aileron side force (-1.41, fidelity.UNMATCHABLE) slews the sideslip
    at the first instant of a roll-in. GIVEN trim WHEN a 5 deg aileron step is held for 0.1 s THEN
    with the physical row |beta| < 0.1 deg and the lateral specific force < 0.15 m/s^2 (JSBSim:
    0.04 deg, 0.08 m/s^2; beta builds only through the roll rate and bank), where the identified
    row gives 0.41 deg and 0.53 m/s^2."""
    got = {}
    for row in ("physical", "identified"):
        plant = LinearPlant(sideslip_row=row)
        plant.reset(_ic())
        t = plant.trim_cmd()
        s = _fly(plant, SurfaceCmd(math.radians(5.0), t.elevator_rad, 0.0, t.throttle_norm), 5)
        got[row] = (abs(math.degrees(s.beta_rad)), abs(s.accel_frd_mps2[1]))
        assert s.roll_rad > 0.0
    assert got["physical"][0] < 0.1 and got["physical"][1] < 0.15
    assert got["identified"][0] > 0.3 and got["identified"][1] > 0.4


def test_missing_physical_section_is_a_clear_error(tmp_path):
    # GIVEN an identified.yaml without the physical_sideslip_row section
    model = _model()
    del model[PHYSICAL_SIDESLIP_KEY]
    path = tmp_path / "identified.yaml"
    path.write_text(yaml.safe_dump(model))
    # WHEN the default plant (or batch) is built THEN the error names the file and the command
    for make in (LinearPlant, LinearPlantBatch):
        with pytest.raises(ValueError, match=r"identified\.yaml.*physical_sideslip_row.*"
                                             r"python -m skyscout\.sim\.model_id\.refit --write"):
            make(path)
    # and the identified row needs no such section
    assert LinearPlant(path, sideslip_row="identified").sideslip_row == "identified"
    bad = dict(model, **{PHYSICAL_SIDESLIP_KEY: {"A": [1.0, 2.0], "B": [0.0, 0.1]}})
    path.write_text(yaml.safe_dump(bad))
    with pytest.raises(ValueError, match="A: 4 and B: 2"):
        LinearPlant(path)
    with pytest.raises(ValueError, match="sideslip_row must be one of physical, identified"):
        LinearPlant(sideslip_row="jsbsim")


def test_step_rejects_bad_dt_and_use_before_reset():
    plant = LinearPlant()
    with pytest.raises(RuntimeError, match="LinearPlant.step before reset"):
        plant.step(SurfaceCmd(), CALM, DT_S)
    plant.reset(_ic())
    with pytest.raises(ValueError, match=r"dt_s must be positive \(got 0\.0\)"):
        plant.step(plant.trim_cmd(), CALM, 0.0)


def test_long_step_equals_many_short_ones():
    # GIVEN the same input WHEN stepped once by 0.2 s or ten times by 0.02 s
    a, b = LinearPlant(), LinearPlant()
    a.reset(_ic())
    b.reset(_ic())
    cmd = SurfaceCmd(0.01, 0.01, 0.0, 0.3)
    sa = a.step(cmd, CALM, 0.2)
    sb = _fly(b, cmd, 10)
    # THEN the states agree (1e-9: the linear part is exact, sub-steps are the same 20 ms)
    np.testing.assert_allclose(sa.euler_rad, sb.euler_rad, atol=1e-9)
    np.testing.assert_allclose(sa.pos_ned_m, sb.pos_ned_m, atol=1e-9)


def _batch_case(n: int):
    """n different aircraft: initial conditions, seeded command sequences and air (calm, mean
    wind, gusting wind with air rates) per aircraft."""
    rng = np.random.default_rng(7)
    ics = [InitialCondition(pos_ne_m=(10.0 * i, -5.0 * i), alt_m=100.0 + i, heading_rad=-3.0 + 1.3 * i,
                            airspeed_mps=11.0 + 0.7 * i, roll_rad=0.05 * (i - 2)) for i in range(n)]
    cmds = rng.normal(0.0, 0.02, (300, n, 4))
    air_vel = np.zeros((300, n, 3))
    air_vel[:, 1] = [3.0, -2.0, 0.0]  # a mean wind
    air_vel[:, 2:] = rng.normal(0.0, 1.0, (300, max(n - 2, 0), 3))  # gusts every step
    air_omega = np.zeros((300, n, 3))
    air_omega[:, 2:] = rng.normal(0.0, 0.05, (300, max(n - 2, 0), 3))
    return ics, cmds, air_vel, air_omega


def _as_vector(s) -> np.ndarray:
    return np.concatenate([s.pos_ned_m, s.vel_ned_mps, s.euler_rad, s.omega_frd_radps, s.accel_frd_mps2,
                           [s.airspeed_mps, s.alpha_rad, s.beta_rad, s.t_s]])


@pytest.mark.parametrize("sideslip_row", ["physical", "identified"])
def test_batch_matches_single_plants(sideslip_row):
    # GIVEN 5 aircraft with different initial conditions, commands and air (a step of 50 ms with
    # sub-steps among the 20 ms ones) WHEN flown by one LinearPlantBatch and by 5 LinearPlants
    # with the same sideslip row
    n = 5
    ics, cmds, air_vel, air_omega = _batch_case(n)
    batch = LinearPlantBatch(sideslip_row=sideslip_row)
    assert batch.sideslip_row == sideslip_row
    singles = [LinearPlant(sideslip_row=sideslip_row) for _ in range(n)]
    out = batch.reset(ics)
    for i, (p, ic) in enumerate(zip(singles, ics)):
        np.testing.assert_allclose(out[i], _as_vector(p.reset(ic)), rtol=0, atol=1e-12)
    trim = singles[0].trim_cmd()
    trim_v = np.array([trim.aileron_rad, trim.elevator_rad, trim.rudder_rad, trim.throttle_norm])
    for k in range(300):
        dt = 0.05 if k == 150 else DT_S
        u = trim_v + cmds[k]
        out = batch.step(u, air_vel[k], air_omega[k], dt)
        for i, p in enumerate(singles):
            s = p.step(SurfaceCmd(*u[i]), AirSample(air_vel[k, i].copy(), air_omega[k, i].copy()), dt)
            # THEN every output of every aircraft agrees (1e-12: the same kernel, the same arithmetic)
            np.testing.assert_allclose(out[i], _as_vector(s), rtol=0, atol=1e-12)
            if k == 299:
                b = LinearPlantBatch.state(out, i)
                assert b.floats == s.floats and b.t_s == s.t_s and b.airspeed_mps == s.airspeed_mps
    assert np.ptp(out[:, 0]) > 100.0  # the aircraft did fly apart (the case is not degenerate)


def test_batch_trim_holds():
    # GIVEN 4 aircraft trimmed at different airspeeds and headings WHEN the trim is held for 10 s
    ics = [InitialCondition(pos_ne_m=(0.0, 0.0), alt_m=100.0, heading_rad=h, airspeed_mps=v)
           for h, v in ((0.0, 13.0), (1.0, 11.0), (-2.5, 15.0), (3.1, 13.0))]
    batch = LinearPlantBatch()
    out0 = batch.reset(ics)
    t = batch.aircraft(0).trim_cmd()  # one LinearPlant stands for every aircraft
    u = np.tile([t.aileron_rad, t.elevator_rad, t.rudder_rad, t.throttle_norm], (4, 1))
    for _ in range(500):
        out = batch.step(u, None, None, DT_S)
    # THEN attitude, rates, airspeed and altitude stay put (1e-9: rounding) and each flew V*10 s
    np.testing.assert_allclose(out[:, 6:12], out0[:, 6:12], atol=1e-9)
    np.testing.assert_allclose(out[:, 15], [13.0, 11.0, 15.0, 13.0], atol=1e-9)
    np.testing.assert_allclose(out[:, 2], -100.0, atol=1e-9)
    np.testing.assert_allclose(np.hypot(out[:, 0], out[:, 1]), 10.0 * out[:, 15], rtol=1e-9)


def test_batch_rejects_bad_shapes_and_use_before_reset():
    batch = LinearPlantBatch()
    with pytest.raises(RuntimeError, match="LinearPlantBatch.step before reset"):
        batch.step(np.zeros((1, 4)), None, None, DT_S)
    batch.reset([_ic(), _ic()])
    # one bad argument at a time, each named with the shape it needs
    with pytest.raises(ValueError, match=r"cmd must be \(2, 4\) \(got \(3, 4\)\)"):
        batch.step(np.zeros((3, 4)), None, None, DT_S)
    with pytest.raises(ValueError, match=r"cmd must be \(2, 4\) \(got \(2, 3\)\)"):
        batch.step(np.zeros((2, 3)), None, None, DT_S)
    with pytest.raises(ValueError, match=r"air arrays must be \(2, 3\)"):
        batch.step(np.zeros((2, 4)), np.zeros((2, 2)), None, DT_S)
    with pytest.raises(ValueError, match=r"air arrays must be \(2, 3\)"):
        batch.step(np.zeros((2, 4)), None, np.zeros((3, 3)), DT_S)
    with pytest.raises(ValueError, match=r"dt_s must be positive \(got -0\.02\)"):
        batch.step(np.zeros((2, 4)), None, None, -DT_S)


def test_plain_python_kernel_gives_the_compiled_numbers():
    """The kernel without numba (NUMBA_DISABLE_JIT=1: what a machine without numba runs) gives the
    numbers of the compiled one (1e-10: libm and LLVM may round sin/cos differently in the last ulp)."""
    code = textwrap.dedent("""
        import numpy as np
        from skyscout.gnc.state import SurfaceCmd
        from skyscout.sim.plants.linear.plant import LinearPlant
        from skyscout.sim.core.plant import AirSample, InitialCondition
        p = LinearPlant()
        p.reset(InitialCondition(pos_ne_m=(1.0, 2.0), alt_m=100.0, heading_rad=0.4, airspeed_mps=13.0))
        t = p.trim_cmd()
        rows = []
        for k in range(200):
            air = AirSample(np.array([0.5 * np.sin(0.1 * k), 1.0, 0.1]), np.array([0.01, -0.01, 0.0]))
            s = p.step(SurfaceCmd(0.02 * np.sin(0.05 * k), t.elevator_rad, 0.01, t.throttle_norm), air, 0.02)
            rows.append([*s.pos_ned_m, *s.vel_ned_mps, *s.euler_rad, *s.omega_frd_radps, *s.accel_frd_mps2,
                         s.airspeed_mps, s.alpha_rad, s.beta_rad])
        print(repr(np.array(rows).tolist()))
    """)
    root = Path(__file__).resolve().parents[5]
    runs = []
    for disable in ("1", "0"):
        env = dict(os.environ, NUMBA_DISABLE_JIT=disable, PYTHONPATH=str(root))
        res = subprocess.run([sys.executable, "-c", code], env=env, cwd=root, capture_output=True, text=True,
                             timeout=300)
        assert res.returncode == 0, res.stderr
        runs.append(np.array(ast.literal_eval(res.stdout.strip())))
    np.testing.assert_allclose(runs[0], runs[1], rtol=0, atol=1e-10)


def test_the_stall_speed_is_the_fitted_aircrafts_measured_one():
    """The surrogate's stall speed comes from data, not a new number: the fitted JSBSim aircraft's 1 g
    stall as its own aerodynamics give it (identified.yaml jsbsim_trim.stall_airspeed_mps, written by
    sim.model_id.refit from JsbsimPlant.stall_airspeed_mps), so both plants end `envelope` at the same
    speed; a model without it falls back to the fitted trim on skyscout.xml's attached lift line,
    V_s = V_trim sqrt(CL_trim / CL_stall)."""
    model = yaml.safe_load(_IDENTIFIED_YAML.read_text())
    aero = _aero_properties(_AIRCRAFT_XML)
    v_s = one_g_stall_airspeed_mps(model, aero)
    assert v_s == model["jsbsim_trim"]["stall_airspeed_mps"] and 7.0 < v_s < 8.5
    assert LinearPlant().stall_airspeed_mps == v_s and LinearPlantBatch().stall_airspeed_mps == v_s
    assert LinearPlant(stall_airspeed_mps=0.0).stall_airspeed_mps == 0.0
    bare = {**model, "jsbsim_trim": {k: v for k, v in model["jsbsim_trim"].items() if k != "stall_airspeed_mps"}}
    de, a = bare["jsbsim_trim"]["elevator_rad"], bare["jsbsim_trim"]["alpha_rad"]

    def cl(alpha):
        return aero["CL0"] + aero["CLa"] * alpha + aero["CLde"] * de

    v_line = one_g_stall_airspeed_mps(bare, aero)
    assert cl(a) * 13.0**2 == pytest.approx(cl(aero["alpha_stall_rad"]) * v_line**2)  # the same lift


@pytest.mark.jsbsim
def test_the_written_stall_speed_is_jsbsims():
    """identified.yaml's stall speed is what JsbsimPlant measures on the shipped aircraft now (a refit
    that changed the airframe without `refit --write` fails here)."""
    pytest.importorskip("jsbsim")
    from skyscout.sim.core.plant import InitialCondition
    from skyscout.sim.plants.jsbsim.plant import JsbsimPlant

    model = yaml.safe_load(_IDENTIFIED_YAML.read_text())
    plant = JsbsimPlant()
    plant.reset(InitialCondition(pos_ne_m=(0.0, 0.0), alt_m=100.0, heading_rad=0.0, airspeed_mps=13.0))
    assert plant.stall_airspeed_mps == pytest.approx(model["jsbsim_trim"]["stall_airspeed_mps"], abs=1e-4)


def test_batch_steps_only_the_rows_given_and_leaves_the_others():
    """GIVEN 5 aircraft WHEN rows 0, 2, 3 are stepped (into a given out array) for 200 steps,
    then row 2 drops out THEN the stepped rows match the full batch's flights of theirs bit for
    bit (the same kernel), the rows left out keep their state and out rows, and a row stepped
    again after a pause continues from where it stopped."""
    n = 5
    ics, cmds, air_vel, air_omega = _batch_case(n)
    full, part = LinearPlantBatch(), LinearPlantBatch()
    out_full = full.reset(ics)
    out = part.reset(ics)
    trim = full.aircraft(0).trim_cmd()
    trim_v = np.array([trim.aileron_rad, trim.elevator_rad, trim.rudder_rad, trim.throttle_norm])
    frozen = out[[1, 4]].copy()
    for k in range(200):
        u = trim_v + cmds[k]
        out_full = full.step(u, air_vel[k], air_omega[k], DT_S)
        rows = [0, 2, 3] if k < 150 else [0, 3]
        assert part.step(u, air_vel[k], air_omega[k], DT_S, rows=rows, out=out) is out
        if k == 149:
            row2 = out[2].copy()
    assert out[[0, 3]].tobytes() == out_full[[0, 3]].tobytes()
    assert out[[1, 4]].tobytes() == frozen.tobytes() and out[2].tobytes() == row2.tobytes()
    with pytest.raises(ValueError, match=r"rows must be in 0\.\.4"):
        part.step(np.zeros((n, 4)), None, None, DT_S, rows=[5])
    with pytest.raises(ValueError, match=r"out must be a C-contiguous float64 \(5, 19\) array"):
        part.step(np.zeros((n, 4)), None, None, DT_S, out=np.zeros((4, 19)))


@pytest.mark.parametrize("sideslip_row", ["physical", "identified"])
def test_surrogate_matrices_are_the_ones_the_plant_flies(sideslip_row):
    # GIVEN a plant and the public surrogate_matrices() for the same sideslip row
    plant = LinearPlant(sideslip_row=sideslip_row)
    m = surrogate_matrices(sideslip_row)
    sign = _model()["input_sign_to_project"]
    # THEN its A matrices are the plant's exactly, its B the plant's in thesis signs and units
    np.testing.assert_array_equal(m["A_long"], plant.a_lon)
    np.testing.assert_array_equal(m["A_lat"], plant.a_lat)
    np.testing.assert_array_equal(m["B_lat"] * [sign["aileron"], sign["rudder"]], plant.b_lat[:, :2])
    np.testing.assert_array_equal(m["B_long"][:, 1] * sign["elevator"], plant.b_lon[:, 1])
    assert m["sideslip_row"] == sideslip_row
    with pytest.raises(ValueError, match="sideslip_row must be one of"):
        surrogate_matrices("thesis")
