"""gnc.autopilot: channel signs against gnc/state.py conventions, limits, anti-windup."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gnc import autopilot as ap
from gnc.autopilot import AttitudeCmd, AutopilotGains, PidState
from gnc.state import AircraftState, SurfaceCmd

GAINS = AutopilotGains()
TRIM = SurfaceCmd(0.01, -0.02, 0.003, 0.3)
DT = 0.02


def _state(phi=0.0, theta=0.05, p=0.0, q=0.0, beta=0.0, airspeed=13.0, vel=(13.0, 0.0, 0.0)):
    return AircraftState(t_s=0.0, pos_ned_m=np.array([0.0, 0.0, -100.0]), vel_ned_mps=np.array(vel),
                         euler_rad=np.array([phi, theta, 0.0]), omega_frd_radps=np.array([p, q, 0.0]),
                         airspeed_mps=airspeed, alpha_rad=0.05, beta_rad=beta)


def test_zero_errors_command_exactly_trim():
    cmd, pid = ap.step(_state(), AttitudeCmd(0.0, 0.05, 13.0), PidState.zero(), GAINS, TRIM, DT)
    assert cmd == TRIM and pid == PidState.zero()


def test_channel_signs_follow_the_project_conventions():
    base = AttitudeCmd(0.0, 0.05, 13.0)
    # bank below a right-bank command -> aileron > trim (rolls right)
    cmd, _ = ap.step(_state(), AttitudeCmd(0.3, 0.05, 13.0), PidState.zero(), GAINS, TRIM, DT)
    assert cmd.aileron_rad > TRIM.aileron_rad
    # pitch above the command -> elevator > trim (trailing edge down, nose down)
    cmd, _ = ap.step(_state(theta=0.15), base, PidState.zero(), GAINS, TRIM, DT)
    assert cmd.elevator_rad > TRIM.elevator_rad
    # nose-up pitch rate is damped by nose-down elevator; right roll rate by left aileron
    cmd, _ = ap.step(_state(q=0.5, p=0.5), base, PidState.zero(), GAINS, TRIM, DT)
    assert cmd.elevator_rad > TRIM.elevator_rad and cmd.aileron_rad < TRIM.aileron_rad
    # too slow -> more throttle (eq 2.6 with its sign corrected)
    cmd, _ = ap.step(_state(airspeed=11.0), base, PidState.zero(), GAINS, TRIM, DT)
    assert cmd.throttle_norm > TRIM.throttle_norm
    # air from the right (beta > 0) -> rudder < trim (trailing edge right, nose right)
    cmd, _ = ap.step(_state(beta=0.05), base, PidState.zero(), GAINS, TRIM, DT)
    assert cmd.rudder_rad == pytest.approx(TRIM.rudder_rad - GAINS.beta_kp * 0.05)


def test_speed_source_is_a_parameter():
    # GIVEN airspeed 13 but ground speed 8 (a headwind) WHEN holding ground speed THEN more throttle
    st = _state(airspeed=13.0, vel=(8.0, 0.0, 0.0))
    gs = AutopilotGains(speed_on_groundspeed=True)
    cmd_g, _ = ap.step(st, AttitudeCmd(0.0, 0.05, 13.0), PidState.zero(), gs, TRIM, DT)
    cmd_a, _ = ap.step(st, AttitudeCmd(0.0, 0.05, 13.0), PidState.zero(), GAINS, TRIM, DT)
    assert cmd_g.throttle_norm > TRIM.throttle_norm and cmd_a.throttle_norm == TRIM.throttle_norm


def test_outputs_stay_within_limits_for_random_large_errors():
    rng = np.random.default_rng(7)
    pid = PidState.zero()
    for _ in range(500):
        st = _state(phi=rng.uniform(-1, 1), theta=rng.uniform(-1, 1), p=rng.uniform(-5, 5), q=rng.uniform(-5, 5),
                    beta=rng.uniform(-1, 1), airspeed=rng.uniform(5, 30))
        cmd, pid = ap.step(st, AttitudeCmd(rng.uniform(-1, 1), rng.uniform(-1, 1), 13.0), pid, GAINS, TRIM, DT)
        assert abs(cmd.aileron_rad) <= GAINS.aileron_limit_rad
        assert abs(cmd.elevator_rad) <= GAINS.elevator_limit_rad
        assert abs(cmd.rudder_rad) <= GAINS.rudder_limit_rad
        assert 0.0 <= cmd.throttle_norm <= 1.0
        assert abs(pid.speed_int_m) <= GAINS.speed_int_limit_m
        assert abs(pid.pitch_int_rad_s) <= GAINS.pitch_int_limit_rad_s
        assert abs(pid.bank_int_rad_s) <= GAINS.bank_int_limit_rad_s


def test_anti_windup_holds_the_integrator_while_saturated_and_unwinds_at_once():
    # GIVEN a large speed deficit that saturates the throttle at 1 for 10 s
    pid = PidState.zero()
    slow = _state(airspeed=3.0)
    for _ in range(500):
        cmd, pid = ap.step(slow, AttitudeCmd(0.0, 0.05, 13.0), pid, GAINS, TRIM, DT)
        assert cmd.throttle_norm == 1.0
    # THEN the integral did not grow while saturated (only the first steps before saturation)
    assert abs(pid.speed_int_m) < 1e-12
    # WHEN the error reverses THEN the throttle leaves saturation within one step
    cmd, pid = ap.step(_state(airspeed=13.5), AttitudeCmd(0.0, 0.05, 13.0), pid, GAINS, TRIM, DT)
    assert cmd.throttle_norm < TRIM.throttle_norm


def test_integrator_accumulates_when_unsaturated():
    # GIVEN a small constant pitch error of 0.01 rad for 1 s THEN the integral is 0.01 rad s (1e-12)
    pid = PidState.zero()
    for _ in range(50):
        _, pid = ap.step(_state(theta=0.06), AttitudeCmd(0.0, 0.05, 13.0), pid, GAINS, TRIM, DT)
    assert pid.pitch_int_rad_s == pytest.approx(0.01, abs=1e-12)


def test_bank_integral_waits_for_the_roll_in():
    # GIVEN a 20 deg bank error (beyond the integration band) THEN the bank integral stays zero
    _, pid = ap.step(_state(), AttitudeCmd(math.radians(20), 0.05, 13.0), PidState.zero(), GAINS, TRIM, DT)
    assert pid.bank_int_rad_s == 0.0
    _, pid = ap.step(_state(), AttitudeCmd(math.radians(2), 0.05, 13.0), PidState.zero(), GAINS, TRIM, DT)
    assert pid.bank_int_rad_s == pytest.approx(-math.radians(2) * DT)
