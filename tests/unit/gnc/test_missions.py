"""skyscout.gnc.fcc and gnc.missions: the Embedded GNC block flying missions 0-4, on the linear plant for
the closed-loop bands (thesis 4.2.3), plus mission logic and uplink switching in flight."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from skyscout.gnc import fcc, uplink
from skyscout.gnc.autopilot import AutopilotGains
from skyscout.gnc.fcc import FccMemory
from skyscout.gnc.guidance import GuidanceParams, compile_path
from skyscout.gnc.missions import OnboardConfig, goal_loiter_center, line_north
from skyscout.planner.kernels import distance_to_path
from skyscout.planner.path import arc_segment, line_segment
from skyscout.sim.core.plant import CALM, InitialCondition
from skyscout.sim.plants.linear.plant import LinearPlant

DT = 0.02
GAINS = AutopilotGains()
PARAMS = GuidanceParams()


def _fly(cfg, t_s, ic, plan=None, uplinks=()):
    """Closed loop FCC + LinearPlant at 50 Hz; uplinks: (time [s], packet bytes) applied in flight.
    Returns arrays of (t, n, e, alt, roll, roll_cmd, xte, loiter, mission) and the last memory."""
    plant = LinearPlant()
    s = plant.reset(ic)
    trim = plant.trim_cmd()
    mem = FccMemory.initial()
    rows, pending = [], list(uplinks)
    for k in range(int(round(t_s / DT))):
        while pending and pending[0][0] <= k * DT:
            cfg, _ = uplink.apply(cfg, pending.pop(0)[1])
        cmd, mem, out = fcc.step(s, cfg, plan, mem, GAINS, PARAMS, trim, DT)
        s = plant.step(cmd, CALM, DT)
        rows.append((s.t_s, s.pos_ned_m[0], s.pos_ned_m[1], s.alt_m, s.roll_rad, out.roll_cmd_rad, out.xte_m,
                     float(out.loiter), out.mission))
    return np.array(rows), mem


def _ic(n=0.0, e=0.0, heading_deg=0.0):
    return InitialCondition(pos_ne_m=(n, e), alt_m=100.0, heading_rad=math.radians(heading_deg), airspeed_mps=13.0)


def test_manual_mission_holds_trim_and_clears_integrators():
    plant = LinearPlant()
    s = plant.reset(_ic())
    mem = FccMemory.initial()._replace(mission=1)
    cmd, mem, out = fcc.step(s, OnboardConfig(mission=0), None, mem, GAINS, PARAMS, plant.trim_cmd(), DT)
    assert cmd == plant.trim_cmd() and mem.mission == 0 and mem.pid.bank_int_rad_s == 0.0
    assert math.isnan(out.roll_cmd_rad)


def test_mission1_bank_error_within_1_deg_5_s_after_the_step():
    # GIVEN wings-level trim WHEN mission 1 commands 20 deg right bank (thesis Fig. 4.5)
    r, _ = _fly(OnboardConfig(mission=1, target_phi_rad=math.radians(20.0)), 15.0, _ic())
    # THEN the FCC commands the uplinked bank itself (within the 30 deg limit) and, 5 s after the
    # command, the aircraft's bank stays within 1 deg of the target (the target): right
    # wing down, positive
    np.testing.assert_allclose(np.degrees(r[:, 5]), 20.0, atol=1e-9)
    assert np.max(np.abs(np.degrees(r[r[:, 0] >= 5.0, 4]) - 20.0)) <= 1.0
    # and the altitude is held within 3 m in the turn
    assert np.max(np.abs(r[:, 3] - 100.0)) < 3.0


@pytest.mark.parametrize("heading_deg", [60.0, -120.0])
def test_mission2_captures_the_north_line_to_within_1_m(heading_deg):
    # GIVEN 150 m east of the origin heading 60 deg (away) or -120 deg (toward, southward)
    r, mem = _fly(OnboardConfig(mission=2), 90.0, _ic(0.0, 150.0, heading_deg))
    # THEN the line is flown north for a north-ish start and south otherwise (thesis 4.2.3)
    assert mem.line.t_n == (1.0 if math.cos(math.radians(heading_deg)) >= 0 else -1.0)
    # and after capture (by 50 s) the cross-track error stays within 1 m
    assert np.max(np.abs(r[r[:, 0] >= 50.0, 6])) <= 1.0
    assert np.max(np.abs(r[r[:, 0] >= 50.0, 2])) <= 1.0  # the line is east = 0


def test_mission3_loiter_radius_error_rms_within_2_m():
    # GIVEN the aircraft at the origin (the loiter centre) WHEN mission 3 with R = 100 m
    r, _ = _fly(OnboardConfig(mission=3, loiter_r_m=100.0), 120.0, _ic())
    rad = np.hypot(r[:, 1], r[:, 2])
    settled = r[:, 0] >= 60.0
    # THEN after capture the radius error RMS is within 2 m (issue target) and it turns right
    assert np.sqrt(np.mean((rad[settled] - 100.0) ** 2)) <= 2.0
    assert np.all(r[settled, 4] > 0.0)


def _plan():
    """Line, right 90 deg R 60, line, left 90 deg R 80, line: G1 planner Segments."""
    l1 = line_segment((0.0, 0.0), 0.0, 150.0)
    a1 = arc_segment(l1.end_ne_m, 0.0, 60.0, math.pi / 2, 13.0)
    l2 = line_segment(a1.end_ne_m, math.pi / 2, 150.0)
    a2 = arc_segment(l2.end_ne_m, math.pi / 2, -80.0, -math.pi / 2, 13.0)
    l3 = line_segment(a2.end_ne_m, 0.0, 150.0)
    return (l1, a1, l2, a2, l3)


def test_mission4_follows_the_plan_then_loiters_at_the_goal():
    plan = _plan()
    length = sum(sg.length_m for sg in plan)
    r, mem = _fly(OnboardConfig(mission=4, loiter_r_m=70.0), length / 13.0 + 60.0, _ic(), plan)
    on_plan = r[:, 7] == 0.0
    # THEN the truth position keeps to the planned path (not the FCC's own cross-track figure)
    # within the bands (RMS 2 m, max 5 m on arcs of R >= 60 m), and the FCC's figure agrees
    dist = distance_to_path(plan, r[on_plan][:, 1:3])
    assert np.sqrt(np.mean(dist ** 2)) <= 2.0 and np.max(dist) <= 5.0
    # (to 0.2 m: at a segment change the FCC measures from the active segment, not the nearest)
    np.testing.assert_allclose(np.abs(r[on_plan, 6]), dist, atol=0.2)
    # and the goal is reached, after which it loiters on the circle tangent at the goal, turning
    # left like the plan's last turn
    assert mem.in_loiter and r[-1, 7] == 1.0
    cn, ce, rho = goal_loiter_center(compile_path(plan), 70.0)
    assert rho == -70.0 and (mem.loiter_n_m, mem.loiter_e_m) == (cn, ce)
    last = r[r[:, 0] >= r[-1, 0] - 20.0]
    assert np.max(np.abs(np.hypot(last[:, 1] - cn, last[:, 2] - ce) - 70.0)) < 5.0
    assert np.all(np.abs(r[:, 3] - 100.0) < 3.0)


def test_goal_loiter_circle_is_tangent_to_the_arrival_heading():
    path = compile_path(_plan())
    cn, ce, rho = goal_loiter_center(path, 50.0)
    g = path[-1]
    # the centre is |R| from the goal, perpendicular to the arrival heading (north), on the left
    assert math.hypot(cn - g.end_n, ce - g.end_e) == pytest.approx(50.0)
    assert (cn, ce) == pytest.approx((g.end_n, g.end_e - 50.0))


def test_mission2_line_direction_follows_the_heading_at_mission_start():
    assert line_north(math.radians(80.0)).t_n == 1.0
    assert line_north(math.radians(100.0)).t_n == -1.0


def test_uplink_switches_missions_in_flight_and_a_bad_packet_changes_nothing():
    # GIVEN mission 1 WHEN at 10 s a valid packet selects mission 3 and at 20 s a corrupted
    # packet (mission 9) arrives
    good = uplink.encode(OnboardConfig(mission=3, loiter_r_m=100.0))
    bad = bytearray(good)
    bad[4] = 9
    r, mem = _fly(OnboardConfig(mission=1), 30.0, _ic(), uplinks=((10.0, good), (20.0, bytes(bad))))
    # THEN mission 1 until 10 s, mission 3 afterwards, also after the bad packet
    assert set(r[r[:, 0] < 10.0 - DT, 8]) == {1.0}
    assert set(r[r[:, 0] > 10.0 + DT, 8]) == {3.0}
    assert mem.mission == 3


def test_the_plan_is_compiled_once_and_recompiled_when_replaced():
    plant = LinearPlant()
    s = plant.reset(_ic())
    plan = _plan()
    cfg = OnboardConfig(mission=4)
    _, mem, _ = fcc.step(s, cfg, plan, FccMemory.initial(), GAINS, PARAMS, plant.trim_cmd(), DT)
    compiled = mem.path
    _, mem, _ = fcc.step(s, cfg, plan, mem, GAINS, PARAMS, plant.trim_cmd(), DT)
    assert mem.path is compiled
    _, mem, _ = fcc.step(s, cfg, plan[2:], mem, GAINS, PARAMS, plant.trim_cmd(), DT)
    assert mem.path is not compiled and len(mem.path) == 3 and mem.seg_index == 0


@pytest.mark.jsbsim
def test_same_gains_hold_mission1_and_mission3_on_jsbsim():
    jsbsim_plant = pytest.importorskip("skyscout.sim.plants.jsbsim.plant")
    # GIVEN the JSBSim Skyscout and the very gains tuned on the linear plant
    for cfg, t_s in ((OnboardConfig(mission=1, target_phi_rad=math.radians(20.0)), 12.0),
                     (OnboardConfig(mission=3, loiter_r_m=100.0), 90.0)):
        plant = jsbsim_plant.JsbsimPlant()
        s = plant.reset(_ic())
        trim = plant.trim_cmd()
        mem = FccMemory.initial()
        rows = []
        for _ in range(int(round(t_s / DT))):
            cmd, mem, out = fcc.step(s, cfg, None, mem, GAINS, PARAMS, trim, DT)
            s = plant.step(cmd, CALM, DT)
            rows.append((s.t_s, s.roll_rad, out.roll_cmd_rad, math.hypot(s.pos_ned_m[0], s.pos_ned_m[1])))
        r = np.array(rows)
        if cfg.mission == 1:
            # THEN 5 s after the step the bank is within 1 deg of the uplinked target (issue target)
            np.testing.assert_allclose(np.degrees(r[:, 2]), 20.0, atol=1e-9)
            assert np.max(np.abs(np.degrees(r[r[:, 0] >= 5.0, 1]) - 20.0)) <= 1.0
        else:
            # THEN the loiter radius error RMS after capture is within 2 m (issue target)
            assert np.sqrt(np.mean((r[r[:, 0] >= 50.0, 3] - 100.0) ** 2)) <= 2.0


def test_integrators_carry_over_between_automatic_missions_but_not_from_manual():
    plant = LinearPlant()
    s = plant.reset(_ic())
    trim = plant.trim_cmd()
    mem = FccMemory.initial()
    for _ in range(100):  # 2 s of mission 1: the bank integral builds up
        cmd, mem, _ = fcc.step(s, OnboardConfig(mission=1), None, mem, GAINS, PARAMS, trim, DT)
        s = plant.step(cmd, CALM, DT)
    before = mem.pid
    assert before.bank_int_rad_s != 0.0
    # WHEN switching to mission 3 THEN the integrals continue from where they were (bumpless)
    _, mem3, _ = fcc.step(s, OnboardConfig(mission=3), None, mem, GAINS, PARAMS, trim, DT)
    assert abs(mem3.pid.bank_int_rad_s - before.bank_int_rad_s) <= abs(math.radians(5.0)) * DT
    # WHEN going through manual THEN they restart from zero
    _, mem0, _ = fcc.step(s, OnboardConfig(mission=0), None, mem, GAINS, PARAMS, trim, DT)
    _, mem1, _ = fcc.step(s, OnboardConfig(mission=1), None, mem0, GAINS, PARAMS, trim, DT)
    assert abs(mem1.pid.bank_int_rad_s) <= math.radians(5.0) * DT


def test_a_stationary_nav_solution_still_gives_finite_commands():
    # GIVEN zero ground velocity (e.g. a headwind equal to the airspeed) THEN the L1 law falls back
    # to the heading and every command stays finite
    plant = LinearPlant()
    s = plant.reset(_ic())
    s = replace(s, vel_ned_mps=np.zeros(3))
    for mission in (2, 3, 4):
        cmd, _, out = fcc.step(s, OnboardConfig(mission=mission), _plan(), FccMemory.initial(), GAINS, PARAMS,
                               plant.trim_cmd(), DT)
        assert cmd.is_finite() and math.isfinite(out.roll_cmd_rad)


def test_a_new_loiter_radius_applies_to_the_goal_loiter():
    plan = _plan()
    plant = LinearPlant()
    s = plant.reset(_ic())
    # GIVEN mission 4 already loitering at the goal with R = 70 m
    ctx_path = compile_path(plan)
    mem = FccMemory.initial()._replace(mission=4, in_loiter=True, seg_index=len(plan) - 1,
                                       ctx=fcc.MissionContext(None, None, plan, ctx_path))
    _, mem, _ = fcc.step(s, OnboardConfig(mission=4, loiter_r_m=70.0), plan, mem, GAINS, PARAMS, plant.trim_cmd(), DT)
    assert mem.loiter_r_m == -70.0
    # WHEN the uplink changes loiter R to 120 m THEN the circle is rebuilt, tangent at the goal
    _, mem, _ = fcc.step(s, OnboardConfig(mission=4, loiter_r_m=120.0), plan, mem, GAINS, PARAMS, plant.trim_cmd(), DT)
    assert mem.loiter_r_m == -120.0
    assert (mem.loiter_n_m, mem.loiter_e_m) == pytest.approx(goal_loiter_center(ctx_path, 120.0)[:2])


def test_commands_stay_finite_and_within_limits_for_random_states():
    # GIVEN seeded random navigation states over the site (any attitude, rates, speeds, memory
    # carried along) for every mission
    rng = np.random.default_rng(7)
    plant = LinearPlant()
    base = plant.reset(_ic())
    trim = plant.trim_cmd()
    plan = _plan()
    for mission in (1, 2, 3, 4):
        mem = FccMemory.initial()
        cfg = OnboardConfig(mission=mission, loiter_r_m=float(rng.choice([-1, 1]) * rng.uniform(10, 300)))
        for _ in range(300):
            nav = replace(base, pos_ned_m=rng.uniform([-1500, -1500, -300], [1500, 1500, -5]),
                          vel_ned_mps=rng.uniform(-25, 25, 3), euler_rad=rng.uniform([-1, -0.8, -3.14], [1, 0.8, 3.14]),
                          omega_frd_radps=rng.uniform(-2, 2, 3), airspeed_mps=float(rng.uniform(4, 35)),
                          alpha_rad=float(rng.uniform(-0.3, 0.4)), beta_rad=float(rng.uniform(-0.3, 0.3)))
            cmd, mem, out = fcc.step(nav, cfg, plan, mem, GAINS, PARAMS, trim, DT)
            # THEN every command is finite and inside its limit, the bank command within the bank limit
            assert cmd.is_finite()
            assert abs(cmd.aileron_rad) <= GAINS.aileron_limit_rad and abs(cmd.elevator_rad) <= GAINS.elevator_limit_rad
            assert abs(cmd.rudder_rad) <= GAINS.rudder_limit_rad and 0.0 <= cmd.throttle_norm <= 1.0
            assert abs(out.roll_cmd_rad) <= PARAMS.bank_limit_rad
            assert 0 <= mem.seg_index < len(plan)


def test_a_non_finite_nav_solution_gives_non_finite_commands_without_raising():
    # GIVEN a NaN position (a failed sensor) THEN no exception, and the command is non-finite so
    # that sim.core.plant.step_fault ends the run as 'nonfinite' within the step
    plant = LinearPlant()
    s = replace(plant.reset(_ic()), pos_ned_m=np.array([np.nan, 0.0, -100.0]))
    for mission in (2, 3, 4):
        cmd, _, _ = fcc.step(s, OnboardConfig(mission=mission), _plan(), FccMemory.initial(), GAINS, PARAMS,
                             plant.trim_cmd(), DT)
        assert not cmd.is_finite()


def _turn_in_wind(t_s, va, psi0, psi_dot, wind_ne):
    """Heading, ground velocity and position of a steady turn in a steady wind (closed form)."""
    psi = psi0 + psi_dot * t_s
    vn, ve = va * math.cos(psi) + wind_ne[0], va * math.sin(psi) + wind_ne[1]
    pn = va / psi_dot * (math.sin(psi) - math.sin(psi0)) + wind_ne[0] * t_s
    pe = -va / psi_dot * (math.cos(psi) - math.cos(psi0)) + wind_ne[1] * t_s
    return psi, vn, ve, pn, pe


@pytest.mark.parametrize("wind_ne", [(0.0, 0.0), (5.0, 0.0), (-3.5, 3.5)])
def test_gps_propagation_removes_the_fix_hold_and_latency_in_a_turn(wind_ne):
    # GIVEN a 0.3 rad/s turn at 13 m/s airspeed in a steady wind, seen through a 5 Hz GPS whose fixes
    # arrive 0.1 s after their time of validity, the position extrapolated with the fix velocity
    # (as sim.environment.sensors does), and a true heading and airspeed
    va, psi_dot, lat, dt = 13.0, 0.3, 0.1, 0.02
    mem = FccMemory.initial()
    raw_err, est_err, raw_pos, est_pos = [], [], [], []
    for k in range(25, 500):
        t = k * dt
        t_fix = math.floor(round((t - lat) / 0.2, 9)) * 0.2  # newest fix released by t
        _, fvn, fve, fpn, fpe = _turn_in_wind(t_fix, va, 0.2, psi_dot, wind_ne)
        psi, vn, ve, pn, pe = _turn_in_wind(t, va, 0.2, psi_dot, wind_ne)
        nav_pn, nav_pe = fpn + fvn * (t - t_fix), fpe + fve * (t - t_fix)
        # WHEN the FCC propagates the held fix with the heading change
        evn, eve, dpn, dpe, *rest = fcc.propagate_gps(fvn, fve, psi, psi_dot, va, *_gps_memory(mem), lat, dt)
        mem = mem._replace(gps_vn_mps=rest[0], gps_ve_mps=rest[1], air0_n_mps=rest[2], air0_e_mps=rest[3],
                           dpos_n_m=dpn, dpos_e_m=dpe)
        raw_err.append(math.hypot(fvn - vn, fve - ve))
        est_err.append(math.hypot(evn - vn, eve - ve))
        raw_pos.append(math.hypot(nav_pn - pn, nav_pe - pe))
        est_pos.append(math.hypot(nav_pn + dpn - pn, nav_pe + dpe - pe))
    # THEN the velocity is the current one (1e-9 m/s: exact for a steady turn, rounding only)
    # where the held fix was up to Va psi_dot 0.3 s = 1.2 m/s off
    assert max(raw_err) > 0.9
    assert max(est_err) < 1e-9
    # THEN the straight-line extrapolation's position error (0.5 a tau^2: 0.15 m here) is cut to
    # the residual of integrating the correction in 20 ms steps (7 mm measured; 0.01 m bound)
    assert max(raw_pos) > 0.12
    assert max(est_pos) < 0.01


def test_gps_propagation_with_a_new_fix_every_step_and_no_latency_is_the_identity():
    # GIVEN ideal sensors: the velocity changes every step and has no latency
    mem = FccMemory.initial()
    rng = np.random.default_rng(3)
    for _ in range(50):
        vn, ve = rng.normal(0.0, 10.0, 2)
        psi, psi_dot = rng.uniform(-math.pi, math.pi), rng.normal(0.0, 0.3)
        evn, eve, dpn, dpe, *rest = fcc.propagate_gps(vn, ve, psi, psi_dot, 13.0, *_gps_memory(mem), 0.0, DT)
        mem = mem._replace(gps_vn_mps=rest[0], gps_ve_mps=rest[1], air0_n_mps=rest[2], air0_e_mps=rest[3],
                           dpos_n_m=dpn, dpos_e_m=dpe)
        # THEN the navigation solution is used as given (1e-12 m/s: the heading's cos/sin round trip)
        assert (evn, eve) == pytest.approx((vn, ve), abs=1e-12)
        assert (dpn, dpe) == (0.0, 0.0)


def _gps_memory(mem):
    """FccMemory's propagation entries, as propagate_gps takes them."""
    return mem.gps_vn_mps, mem.gps_ve_mps, mem.air0_n_mps, mem.air0_e_mps, mem.dpos_n_m, mem.dpos_e_m
