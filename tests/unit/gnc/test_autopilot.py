"""skyscout.gnc.autopilot: channel signs against gnc/state.py conventions, limits, anti-windup."""

from __future__ import annotations

import math

import numpy as np
import pytest

from skyscout.gnc import autopilot as ap
from skyscout.gnc.autopilot import AttitudeCmd, AutopilotGains, PidState
from skyscout.gnc.state import AircraftState, SurfaceCmd

GAINS = AutopilotGains()
TRIM = SurfaceCmd(0.01, -0.02, 0.003, 0.3)
DT = 0.02


def _state(phi=0.0, theta=0.05, p=0.0, q=0.0, beta=0.0, airspeed=13.0, vel=(13.0, 0.0, 0.0), r=0.0):
    return AircraftState(t_s=0.0, pos_ned_m=np.array([0.0, 0.0, -100.0]), vel_ned_mps=np.array(vel),
                         euler_rad=np.array([phi, theta, 0.0]), omega_frd_radps=np.array([p, q, r]),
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


def test_small_errors_give_the_pid_law_exactly():
    """GIVEN small seeded errors, rates and prior integrals (no saturation, inside the bank band)
    THEN each channel is exactly its law, errors measured - commanded (gnc/autopilot.py):
    throttle = trim - (kp e_V + ki I_V'), elevator = trim + (kp e_th + ki I_th' + kd q),
    aileron = trim - (kp e_phi + ki I_phi' + kd p), rudder = trim - beta_kp (beta - beta_ref) +
    yaw_kp (r - r_ref) - rudder_ff r_ref / V with r_ref = g sin(phi) / V, beta_ref = -beta_ff
    r_ref / V, and I' = I + e dt. Gains are drawn too, so a gain used in the wrong channel or
    scaled shows."""
    rng = np.random.default_rng(5)
    for _ in range(200):
        g = AutopilotGains(speed_kp_norm_per_mps=rng.uniform(0.02, 0.2), speed_ki_norm_per_m=rng.uniform(0.01, 0.1),
                           pitch_kp=rng.uniform(0.3, 1.5), pitch_ki_1ps=rng.uniform(0.1, 1.0),
                           pitch_kd_s=rng.uniform(0.01, 0.2), bank_kp=rng.uniform(0.3, 1.5),
                           bank_ki_1ps=rng.uniform(0.1, 1.0), bank_kd_s=rng.uniform(0.01, 0.2),
                           beta_kp=rng.uniform(0.2, 2.0), yaw_kp_s=rng.uniform(0.0, 0.5),
                           rudder_ff_m=rng.uniform(0.0, 8.0), beta_ff_m=rng.uniform(0.0, 1.0),
                           elevator_ff_m=rng.uniform(0.0, 0.5))
        e_v, e_th, e_phi = rng.uniform(-0.5, 0.5), rng.uniform(-0.02, 0.02), rng.uniform(-0.05, 0.05)
        p, q, beta = rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2), rng.uniform(-0.05, 0.05)
        r = rng.uniform(-0.2, 0.2)
        pid = PidState(rng.uniform(-1, 1), rng.uniform(-0.02, 0.02), rng.uniform(-0.02, 0.02))
        cmd = AttitudeCmd(rng.uniform(-0.5, 0.5), rng.uniform(-0.1, 0.1), 13.0)
        st = _state(phi=cmd.roll_cmd_rad + e_phi, theta=cmd.pitch_cmd_rad + e_th, p=p, q=q, beta=beta,
                    airspeed=13.0 + e_v, r=r)
        out, new = ap.step(st, cmd, pid, g, TRIM, DT)
        # the errors as the autopilot forms them (theta - theta_cmd rounds differently from e_th)
        e_v, e_th, e_phi = (st.airspeed_mps - 13.0, st.euler_rad[1] - cmd.pitch_cmd_rad,
                            st.euler_rad[0] - cmd.roll_cmd_rad)
        i_v, i_th, i_phi = pid.speed_int_m + e_v * DT, pid.pitch_int_rad_s + e_th * DT, pid.bank_int_rad_s + e_phi * DT
        assert new.speed_int_m == pytest.approx(i_v, abs=1e-15)
        assert new.pitch_int_rad_s == pytest.approx(i_th, abs=1e-15)
        assert new.bank_int_rad_s == pytest.approx(i_phi, abs=1e-15)
        # 1e-14: float rounding of three products and sums of size < 1
        assert out.throttle_norm == pytest.approx(
            TRIM.throttle_norm - (g.speed_kp_norm_per_mps * e_v + g.speed_ki_norm_per_m * i_v), abs=1e-14)
        phi = st.euler_rad[0]
        q_ref = 9.80665 * math.sin(phi) / st.airspeed_mps * math.sin(phi) / math.cos(phi)
        assert out.elevator_rad == pytest.approx(
            TRIM.elevator_rad + (g.pitch_kp * e_th + g.pitch_ki_1ps * i_th + g.pitch_kd_s * (q - q_ref)
                                 - g.elevator_ff_m * q_ref / st.airspeed_mps), abs=1e-14)
        assert out.aileron_rad == pytest.approx(
            TRIM.aileron_rad - (g.bank_kp * e_phi + g.bank_ki_1ps * i_phi + g.bank_kd_s * p), abs=1e-14)
        va = st.airspeed_mps
        r_ref = 9.80665 * math.sin(st.euler_rad[0]) / va
        rudder = (TRIM.rudder_rad - g.beta_kp * (beta + g.beta_ff_m * r_ref / va) + g.yaw_kp_s * (r - r_ref)
                  - g.rudder_ff_m * r_ref / va)
        if abs(rudder) < g.rudder_limit_rad:
            assert out.rudder_rad == pytest.approx(rudder, abs=1e-14)
        assert 0.0 < out.throttle_norm < 1.0 and abs(out.aileron_rad) < g.aileron_limit_rad  # unsaturated
        assert abs(out.elevator_rad) < g.elevator_limit_rad


def test_default_gains_give_the_pid_law_exactly():
    """The same identities at the default gains (the tuned values AutopilotGains documents), one
    channel at a time, numbers written out: e_th = 0.01 rad, q = 0.1 rad/s ->
    elevator = trim + 1.6 * 0.01 + 0.6 * 0.01 * 0.02 + 0.8 * 0.1."""
    base = AttitudeCmd(0.0, 0.05, 13.0)
    cmd, _ = ap.step(_state(theta=0.06, q=0.1), base, PidState.zero(), GAINS, TRIM, DT)
    assert cmd.elevator_rad == pytest.approx(TRIM.elevator_rad + 1.6 * 0.01 + 0.6 * 0.01 * DT + 0.8 * 0.1, abs=1e-12)
    assert (cmd.aileron_rad, cmd.rudder_rad, cmd.throttle_norm) == (TRIM.aileron_rad, TRIM.rudder_rad,
                                                                    TRIM.throttle_norm)
    cmd, _ = ap.step(_state(phi=0.02, p=-0.1), base, PidState.zero(), GAINS, TRIM, DT)
    assert cmd.aileron_rad == pytest.approx(TRIM.aileron_rad - (1.0 * 0.02 + 0.25 * 0.02 * DT - 0.02 * 0.1), abs=1e-12)
    q_ref = 9.80665 * math.sin(0.02) * math.tan(0.02) / 13.0  # the bank's own pitch rate, damped and fed forward
    assert cmd.elevator_rad == pytest.approx(TRIM.elevator_rad - 0.8 * q_ref - 6.2 * q_ref / 13.0, abs=1e-15)
    cmd, _ = ap.step(_state(airspeed=12.5), base, PidState(speed_int_m=-2.0), GAINS, TRIM, DT)
    assert cmd.throttle_norm == pytest.approx(TRIM.throttle_norm + 0.08 * 0.5 + 0.03 * (2.0 + 0.5 * DT), abs=1e-12)
    cmd, _ = ap.step(_state(beta=0.05), base, PidState.zero(), GAINS, TRIM, DT)
    assert cmd.rudder_rad == pytest.approx(TRIM.rudder_rad - 1.0 * 0.05, abs=1e-12)
    # 8 deg of bank error: beyond the 5 deg integration band but not saturated (|aileron| < 20 deg),
    # so the integral is held by the band alone and the prior integral still acts
    e = math.radians(8.0)
    cmd, pid = ap.step(_state(phi=e), base, PidState(bank_int_rad_s=0.1), GAINS, TRIM, DT)
    assert pid.bank_int_rad_s == 0.1
    assert cmd.aileron_rad == pytest.approx(TRIM.aileron_rad - (1.0 * e + 0.25 * 0.1), abs=1e-12)
    assert abs(cmd.aileron_rad) < GAINS.aileron_limit_rad


def test_the_compiled_channels_are_the_uncompiled_ones_bit_for_bit():
    """gnc.jit compiles each hold law from its one statement: on seeded random inputs, saturated or
    not, inside the bank band or beyond it, the compiled speed_hold, pitch_hold, bank_hold and
    sideslip_hold give the uncompiled functions' numbers bit for bit."""
    if ap.LAWS is None:
        pytest.skip("numba not installed")
    rng = np.random.default_rng(8)
    gains = np.zeros(1, dtype=[(f, np.float64) for f in ("pitch_kp", "pitch_ki_1ps", "pitch_kd_s", "bank_kp",
                                                         "bank_ki_1ps", "bank_kd_s", "aileron_limit_rad",
                                                         "elevator_limit_rad", "pitch_int_limit_rad_s",
                                                         "bank_int_limit_rad_s", "bank_int_band_rad",
                                                         "elevator_ff_m")])
    for f in gains.dtype.names:
        gains[0][f] = getattr(GAINS, f)
    rec = gains[0]
    saturated = 0
    for _ in range(500):
        phi, theta, p, q, beta = rng.uniform(-1, 1), rng.uniform(-0.6, 0.6), rng.uniform(-3, 3), rng.uniform(-3, 3), \
            rng.uniform(-0.5, 0.5)
        speed, roll_c, pitch_c, speed_c = rng.uniform(5, 25), rng.uniform(-0.8, 0.8), rng.uniform(-0.3, 0.3), \
            rng.uniform(10, 16)
        si, pi_, bi = rng.uniform(-25, 25), rng.uniform(-0.6, 0.6), rng.uniform(-0.6, 0.6)
        trim = SurfaceCmd(*rng.uniform(-0.05, 0.05, 3), rng.uniform(0.1, 0.9))
        kp, ki, bk, rt = rng.uniform(0.0, 0.3), rng.uniform(0.0, 0.1), rng.uniform(0.0, 2.0), rng.uniform(-0.05, 0.05)
        r, r_ref, q_ref, yk = rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(0, 1)
        rf, bf = rng.uniform(0, 8), rng.uniform(0, 1)
        speed = speed if rng.random() < 0.9 else rng.uniform(0.0, 5.0)  # below the coordinated rate's floor too
        want = (ap.speed_hold(speed, speed_c, si, kp, ki, trim.throttle_norm, GAINS.speed_int_limit_m, DT),
                ap.pitch_hold(theta, pitch_c, q, q_ref, speed, pi_, GAINS, trim.elevator_rad, DT),
                ap.bank_hold(phi, roll_c, p, bi, GAINS, trim.aileron_rad, DT),
                ap.sideslip_hold(beta, r, r_ref, speed, bk, yk, rf, bf, rt, trim.rudder_rad, GAINS.rudder_limit_rad),
                ap.coordinated_yaw_rate(phi, speed, 9.80665), ap.coordinated_pitch_rate(phi, speed, 9.80665))
        got = (ap.LAWS.speed_hold(speed, speed_c, si, kp, ki, trim.throttle_norm, GAINS.speed_int_limit_m, DT),
               ap.LAWS.pitch_hold(theta, pitch_c, q, q_ref, speed, pi_, rec, trim.elevator_rad, DT),
               ap.LAWS.bank_hold(phi, roll_c, p, bi, rec, trim.aileron_rad, DT),
               ap.LAWS.sideslip_hold(beta, r, r_ref, speed, bk, yk, rf, bf, rt, trim.rudder_rad,
                                     GAINS.rudder_limit_rad),
               ap.LAWS.coordinated_yaw_rate(phi, speed, 9.80665), ap.LAWS.coordinated_pitch_rate(phi, speed, 9.80665))
        assert got == want
        saturated += abs(want[2][0]) == GAINS.aileron_limit_rad
    assert saturated > 50  # the limiter branches were visited


def test_rudder_flies_the_coordinated_turn_feed_forward_and_damps_yaw_rate():
    """GIVEN a 20 deg bank at 13 m/s WHEN the yaw rate is the coordinated g sin(phi) / V and beta
    its reference -beta_ff r_ref / V THEN the rudder is trim - rudder_ff r_ref / V (nose right for
    a right turn), the yaw damper acts only on the rate off that one (a faster yaw noses left), and
    with the three new gains 0 the rudder is eq 2.12's -beta_kp beta alone."""
    phi, va = math.radians(20.0), 13.0
    r_ref = ap.coordinated_yaw_rate(phi, va, 9.80665)
    assert r_ref == pytest.approx(9.80665 * math.sin(phi) / va)
    floor = ap.YAW_REF_MIN_AIRSPEED_MPS
    assert ap.coordinated_yaw_rate(phi, 1.0, 9.80665) == ap.coordinated_yaw_rate(phi, floor, 9.80665)
    beta_ref = -GAINS.beta_ff_m * r_ref / va
    cmd, _ = ap.step(_state(phi=phi, beta=beta_ref, r=r_ref), AttitudeCmd(phi, 0.05, 13.0), PidState.zero(), GAINS,
                     TRIM, DT)
    assert cmd.rudder_rad == pytest.approx(TRIM.rudder_rad - GAINS.rudder_ff_m * r_ref / va, abs=1e-15)
    assert cmd.rudder_rad < TRIM.rudder_rad - math.radians(5.0)  # ~5.6 deg of right rudder
    fast, _ = ap.step(_state(phi=phi, beta=beta_ref, r=r_ref + 0.1), AttitudeCmd(phi, 0.05, 13.0), PidState.zero(),
                      GAINS, TRIM, DT)
    assert fast.rudder_rad - cmd.rudder_rad == pytest.approx(GAINS.yaw_kp_s * 0.1, abs=1e-15)
    thesis = AutopilotGains(yaw_kp_s=0.0, rudder_ff_m=0.0, beta_ff_m=0.0)
    plain, _ = ap.step(_state(phi=phi, beta=0.03, r=0.4), AttitudeCmd(phi, 0.05, 13.0), PidState.zero(), thesis,
                       TRIM, DT)
    assert plain.rudder_rad == pytest.approx(TRIM.rudder_rad - thesis.beta_kp * 0.03, abs=1e-15)


def test_pitch_loop_flies_the_turns_pitch_rate_and_elevator():
    """GIVEN a 30 deg bank at 13 m/s at the pitch command WHEN q is the coordinated turn's own
    g sin(phi) tan(phi) / V THEN the damper adds nothing and the elevator is trim - elevator_ff
    q_ref / V (nose up: the turn's load factor); wings level the law is eq 2.9 unchanged."""
    phi, va = math.radians(30.0), 13.0
    q_ref = ap.coordinated_pitch_rate(phi, va, 9.80665)
    assert q_ref == pytest.approx(9.80665 * math.tan(phi) / va * math.sin(phi))
    assert ap.coordinated_pitch_rate(math.radians(89.0), va, 9.80665) < 9.80665 / va / ap.COS_80
    cmd, _ = ap.step(_state(phi=phi, q=q_ref), AttitudeCmd(phi, 0.05, 13.0), PidState.zero(), GAINS, TRIM, DT)
    assert cmd.elevator_rad == pytest.approx(TRIM.elevator_rad - GAINS.elevator_ff_m * q_ref / va, abs=1e-15)
    assert cmd.elevator_rad < TRIM.elevator_rad - math.radians(3.0)
    level, _ = ap.step(_state(q=0.1), AttitudeCmd(0.0, 0.05, 13.0), PidState.zero(), GAINS, TRIM, DT)
    assert level.elevator_rad == pytest.approx(TRIM.elevator_rad + GAINS.pitch_kd_s * 0.1, abs=1e-15)


def _tecs(h=100.0, h_cmd=100.0, hdot=0.0, v=13.0, v_cmd=13.0, vdot=0.0, alpha=0.05, integ=0.0, gains=GAINS,
          climb=0.25, descent=0.35):
    return ap.tecs_step(h, h_cmd, hdot, v, v_cmd, vdot, alpha, integ, gains, TRIM.throttle_norm, climb, descent,
                        9.80665, DT)


def test_tecs_trades_and_adds_energy_with_the_right_signs():
    """GIVEN the total-energy law WHEN on height and speed THEN trim throttle and theta = alpha;
    too low: more throttle and a climb; too slow at height: more throttle and pitch down (height
    traded for speed); too fast and too high at the same energy: throttle at trim, pitch up."""
    thr, i, gamma, theta = _tecs()
    assert (thr, i, gamma, theta) == (TRIM.throttle_norm, 0.0, 0.0, 0.05)
    thr, _, gamma, theta = _tecs(h=95.0)
    assert thr > TRIM.throttle_norm and gamma > 0.0 and theta == pytest.approx(0.05 + gamma)
    thr, _, gamma, _ = _tecs(v=12.0)
    assert thr > TRIM.throttle_norm and gamma < 0.0
    # faster by dv and lower by V dv / g * (k_V / k_h): no total energy rate demand
    dv = 0.2
    dh = (13.0 + dv) * GAINS.tecs_v_gain_1ps * dv / 9.80665 / GAINS.tecs_h_gain_1ps
    thr, _, gamma, _ = _tecs(v=13.0 + dv, h=100.0 - dh)
    assert thr == pytest.approx(TRIM.throttle_norm, abs=1e-12) and gamma > 0.0


def test_tecs_limits_and_anti_windup():
    """The flight-path demand stays within the limit however large the height error; a throttle
    saturated by an energy deficit does not integrate it deeper; an energy-rate error integrates
    at the gain's rate while unsaturated."""
    thr, i, gamma, _ = _tecs(h=0.0)
    assert gamma == 0.25 and thr == 1.0 and i == 0.0  # saturated: the integral is held
    _, i, _, _ = _tecs(hdot=-0.1, integ=0.5)
    assert i == pytest.approx(0.5 + 0.1 * DT)
    thr, _, gamma, _ = _tecs(h=400.0)
    assert thr == 0.0 and gamma == -0.35  # the descent limit, steeper than the climb's
    _, _, gamma, _ = _tecs(h=400.0, descent=0.25)
    assert gamma == -0.25
    assert ap.airspeed_rate(9.80665 * math.sin(0.05), -9.80665 * math.cos(0.05), 0.05, 0.05, 0.0, 9.80665) == \
        pytest.approx(0.0, abs=1e-12)  # level trim at alpha = theta: no acceleration
    # a 0.1 rad dive with the accelerometer reading 1 g along body z: gravity along the path
    assert ap.airspeed_rate(0.0, -9.80665, 0.0, -0.1, 0.0, 9.80665) == pytest.approx(9.80665 * math.sin(0.1))


def test_airspeed_rate_is_the_acceleration_along_the_air_velocity_in_any_attitude():
    """GIVEN seeded random attitudes (bank, pitch), vane alphas and accelerations a along the air
    velocity (sideslip 0) WHEN the accelerometer reads the specific force a u - g (body axes) THEN
    the airspeed rate is a, whatever the flight path. The attitude, not the climb rate, carries
    gravity: the same aircraft holding height in a downdraft (climbing through the air) reads 0."""
    g = 9.80665
    rng = np.random.default_rng(16)
    for _ in range(200):
        phi, theta, alpha = rng.uniform(-1.0, 1.0), rng.uniform(-0.6, 0.6), rng.uniform(-0.1, 0.25)
        a = rng.uniform(-3.0, 3.0)
        g_body = g * np.array([-math.sin(theta), math.sin(phi) * math.cos(theta), math.cos(phi) * math.cos(theta)])
        u_air = np.array([math.cos(alpha), 0.0, math.sin(alpha)])
        fx, _, fz = a * u_air - g_body
        assert ap.airspeed_rate(fx, fz, alpha, theta, phi, g) == pytest.approx(a, abs=1e-9)


def test_longitudinal_law_is_a_checked_scenario_choice():
    from pathlib import Path

    from skyscout.sim.config.scenario import load_scenario
    sc = load_scenario(Path(__file__).resolve().parents[3] / "scenarios" / "mission1-bank-hold.yaml")
    assert sc.with_overrides({"autopilot": {"longitudinal": "tecs"}}).autopilot_gains().longitudinal == "tecs"
    with pytest.raises(Exception, match="thesis.*tecs"):
        sc.with_overrides({"autopilot": {"longitudinal": "energy"}})


def test_low_pass_has_its_time_constant_and_passes_through_at_zero():
    """GIVEN a unit step into autopilot.low_pass WHEN stepped for one time constant THEN it holds
    1 - 1/e within the backward-Euler discretisation's error (dt / tau = 0.2: 0.598 against 0.632),
    never overshoots, and settles; tau 0 passes the input through in one step."""
    y, tau, out = 0.0, 0.1, []
    for _ in range(200):
        y = ap.low_pass(y, 1.0, tau, DT)
        out.append(y)
    assert out[round(tau / DT) - 1] == pytest.approx(1.0 - 1.0 / (1.0 + DT / tau) ** round(tau / DT), rel=1e-12)
    assert 0.55 < out[round(tau / DT) - 1] < 1.0 - math.exp(-1.0)
    assert all(a <= b <= 1.0 for a, b in zip(out, out[1:])) and out[-1] == pytest.approx(1.0, abs=1e-12)
    assert ap.low_pass(0.3, -2.0, 0.0, DT) == pytest.approx(-2.0, abs=1e-15)
