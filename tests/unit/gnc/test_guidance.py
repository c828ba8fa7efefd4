"""skyscout.gnc.guidance: eq 2.1/2.7 longitudinal commands, L1 target points on lines and arcs, segment
switching, loiter, and the physical identities of the L1 law."""

from __future__ import annotations

import math

import numpy as np
import pytest

from skyscout.gnc import guidance as gd
from skyscout.gnc.guidance import GuidanceParams, make_arc, make_line
from skyscout.planner.path import arc_segment, line_segment

P = GuidanceParams()
G = P.g_mps2
V = 13.0


def _plan():
    """Line north 200 m, right quarter turn R 60 m, line east 200 m (planner Segments)."""
    l1 = line_segment((0.0, 0.0), 0.0, 200.0)
    a = arc_segment(l1.end_ne_m, 0.0, 60.0, math.pi / 2, V)
    l2 = line_segment(a.end_ne_m, math.pi / 2, 200.0)
    return gd.compile_path((l1, a, l2))


def test_no_wind_on_track_commands_zero_bank():
    # GIVEN an aircraft on a line, flying along it in calm air
    path = gd.compile_path((line_segment((0.0, 0.0), math.radians(30.0), 500.0),))
    h = math.radians(30.0)
    for s in (0.0, 37.0, 250.0):
        pn, pe = s * math.cos(h), s * math.sin(h)
        cmd = gd.follow_path(pn, pe, V * math.cos(h), V * math.sin(h), path, 0, 50.0, P)
        # THEN no bank at all (1e-9 rad: rounding of the target point only)
        assert cmd.bank_cmd_rad == pytest.approx(0.0, abs=1e-9)
        assert cmd.xte_m == pytest.approx(0.0, abs=1e-9)


def test_on_an_arc_the_command_is_the_coordinated_turn_of_that_radius():
    # GIVEN an aircraft on a circle of radius R with the tangent velocity, for random R and L < 2R
    rng = np.random.default_rng(7)
    for _ in range(200):
        r = rng.uniform(30.0, 300.0) * rng.choice([-1.0, 1.0])
        l1 = rng.uniform(5.0, 1.9 * abs(r))
        h = rng.uniform(-math.pi, math.pi)
        seg = make_arc((0.0, 0.0), r, h - math.copysign(1.0, r), 2.0)  # aircraft mid-arc at heading h
        pn, pe = gd.arc_point(0.0, 0.0, r, h)
        cmd = gd.follow_path(pn, pe, V * math.cos(h), V * math.sin(h), (seg,), 0, l1, P)
        # THEN a = V^2/R exactly (L1 is the circle tangent to v through the target; 1e-9 relative)
        assert cmd.accel_cmd_mps2 == pytest.approx(V * V / r, rel=1e-9)


def test_target_point_lies_on_the_path_at_distance_l_ahead():
    rng = np.random.default_rng(7)
    line = make_line((0.0, 0.0), (1000.0, 400.0))
    arc = make_arc((100.0, 50.0), -120.0, 0.3, 4.0)
    for _ in range(300):
        l1 = rng.uniform(10.0, 80.0)
        # GIVEN a position within L of the line
        s, c = rng.uniform(0.0, 900.0), rng.uniform(-0.99, 0.99) * l1
        pn = line.start_n + s * line.t_n - c * line.t_e
        pe = line.start_e + s * line.t_e + c * line.t_n
        cmd = gd.follow_path(pn, pe, 13.0, 0.0, (line,), 0, l1, P)
        # THEN the target is at distance L, on the line, and ahead of the projection (1e-9 m)
        assert math.hypot(cmd.target_n_m - pn, cmd.target_e_m - pe) == pytest.approx(l1, rel=1e-9)
        assert gd.cross_track(line, cmd.target_n_m, cmd.target_e_m) == pytest.approx(0.0, abs=1e-9)
        assert gd.along_track(line, cmd.target_n_m, cmd.target_e_m) > s
        assert cmd.xte_m == pytest.approx(c, abs=1e-9)
        # GIVEN a position near the arc (within L/2 of the circle)
        hh = 0.3 - rng.uniform(0.5, 3.0)  # heading along the (left-turning) arc
        rad = 120.0 + rng.uniform(-0.4, 0.4) * l1
        pn, pe = 100.0 + rad * math.sin(hh) * -1.0, 50.0 - rad * math.cos(hh) * -1.0
        t = gd._target_on(arc, pn, pe, l1, -math.inf, math.inf)
        assert t is not None
        # THEN the target is on the circle at distance L (1e-9 m), further along than the aircraft
        assert math.hypot(t[1] - pn, t[2] - pe) == pytest.approx(l1, rel=1e-9)
        assert math.hypot(t[1] - 100.0, t[2] - 50.0) == pytest.approx(120.0, rel=1e-9)
        assert t[0] > gd.along_track(arc, pn, pe)
        # and the closed-form forward intersection picks the same point (1e-9 m)
        assert gd.forward_intersection(arc, pn, pe, l1) == pytest.approx(t, abs=1e-9)


def test_far_from_the_line_the_target_is_the_nearest_point_and_the_turn_is_toward_it():
    # GIVEN an aircraft 200 m east of a northbound line (L = 50 m: no intersection), heading north
    line = make_line((0.0, 0.0), (1000.0, 0.0))
    cmd = gd.follow_path(100.0, 200.0, V, 0.0, (line,), 0, 50.0, P)
    # THEN the target is the foot of the perpendicular and the command is a full left turn
    assert (cmd.target_n_m, cmd.target_e_m) == pytest.approx((100.0, 0.0), abs=1e-9)
    assert cmd.accel_cmd_mps2 == pytest.approx(-2.0 * V * V / 50.0, rel=1e-12)
    assert cmd.bank_cmd_rad == pytest.approx(-math.atan(2.0 * V * V / 50.0 / G))
    assert cmd.xte_m == pytest.approx(200.0)  # right of the path: positive


def test_target_behind_commands_the_full_turn_toward_it():
    # GIVEN an aircraft on the line but flying the wrong way (south on a northbound line)
    line = make_line((0.0, 0.0), (1000.0, 0.0))
    cmd = gd.follow_path(100.0, 1.0, -V, 0.0, (line,), 0, 50.0, P)
    # THEN it turns at the L1 maximum, toward the side where the target is (here: the target is
    # north-west of a southbound aircraft, i.e. to its right)
    assert cmd.accel_cmd_mps2 == pytest.approx(2.0 * V * V / 50.0, rel=1e-12)


def test_segment_switching_advances_past_segment_ends_and_flags_the_end():
    path = _plan()
    # GIVEN the aircraft still on the first line: index 0
    assert gd.follow_path(150.0, 0.0, V, 0.0, path, 0, 50.0, P).seg_index == 0
    # WHEN it has passed the first line's end THEN the arc is current
    assert gd.follow_path(201.0, 0.5, V, 0.0, path, 0, 50.0, P).seg_index == 1
    # WHEN it has passed the arc's end (heading east past (260, 60)) THEN the last line
    cmd = gd.follow_path(259.0, 61.0, 0.0, V, path, 1, 50.0, P)
    assert cmd.seg_index == 2 and not cmd.done
    # WHEN past the last line's end THEN done, and the target continues beyond the plan's end
    cmd = gd.follow_path(260.0, 270.0, 0.0, V, path, 2, 50.0, P)
    assert cmd.done and cmd.target_e_m == pytest.approx(320.0, abs=1e-9)
    # the index never moves backward
    assert gd.follow_path(0.0, 0.0, V, 0.0, path, 2, 50.0, P).seg_index == 2


def test_before_a_turn_the_target_moves_onto_the_next_segment():
    # GIVEN 20 m before the end of the first line, L = 50 m
    path = _plan()
    cmd = gd.follow_path(180.0, 0.0, V, 0.0, path, 0, 50.0, P)
    # THEN the target lies on the arc (distance 60 m from its centre), and the turn is to the right
    assert math.hypot(cmd.target_n_m - 200.0, cmd.target_e_m - 60.0) == pytest.approx(60.0, rel=1e-9)
    assert math.hypot(cmd.target_n_m - 180.0, cmd.target_e_m) == pytest.approx(50.0, rel=1e-9)
    assert cmd.bank_cmd_rad > 0.0


def test_loiter_small_radius_uses_the_centripetal_form():
    # GIVEN a loiter of R = 20 m < L/2 (no intersection ahead exists) and the aircraft on it,
    # tangent, flying clockwise
    r, l1 = 20.0, 50.0
    for h in np.linspace(-3.0, 3.0, 7):
        pn, pe = gd.arc_point(5.0, -7.0, r, h)
        cmd = gd.loiter(pn, pe, V * math.cos(h), V * math.sin(h), 5.0, -7.0, r, l1, P)
        # THEN the command is the centripetal V^2/R (1e-9 relative), before the bank limit
        assert cmd.accel_cmd_mps2 == pytest.approx(V * V / r, rel=1e-9)


def _kinematic_loiter(radius_m, l1_m, pn, pe, heading, t_s=120.0, dt_s=0.02):
    """Coordinated-turn point mass at V with the bank reached at once: radius history [m] and
    the sign of the final angular rate about the centre (+ = clockwise seen from above)."""
    out = []
    for _ in range(int(t_s / dt_s)):
        vn, ve = V * math.cos(heading), V * math.sin(heading)
        cmd = gd.loiter(pn, pe, vn, ve, 0.0, 0.0, radius_m, l1_m, P)
        heading += G * math.tan(cmd.bank_cmd_rad) / V * dt_s
        pn, pe = pn + vn * dt_s, pe + ve * dt_s
        out.append(math.hypot(pn, pe))
    return np.array(out), math.copysign(1.0, pn * ve - pe * vn)


@pytest.mark.parametrize("radius_m,l1_m", [(30.0, 80.0), (-30.0, 80.0), (100.0, 50.0), (-100.0, 50.0)])
def test_loiter_captures_the_circle_from_outside_in_both_directions(radius_m, l1_m):
    # GIVEN a point-mass aircraft 150 m from the centre heading away (worst case) WHEN it loiters
    # (R = 30 m < L/2 uses the PD form, R = 100 m the L1 form) for 120 s
    rad, turn = _kinematic_loiter(radius_m, l1_m, 0.0, 150.0, math.radians(80.0))
    # THEN the last 40 s stay on the circle (0.5 m: the point mass has no roll lag; what is left
    # is the 20 ms Euler step of this test)
    assert np.max(np.abs(rad[-2000:] - abs(radius_m))) < 0.5
    # and it goes round in the direction the radius sign asks for
    assert turn == math.copysign(1.0, radius_m)


def test_loiter_large_radius_is_l1_on_the_circle():
    # GIVEN R = 100 m >= L/2, on the circle, tangent, clockwise THEN a = V^2/R (1e-9 relative)
    pn, pe = gd.arc_point(0.0, 0.0, 100.0, 1.0)
    cmd = gd.loiter(pn, pe, V * math.cos(1.0), V * math.sin(1.0), 0.0, 0.0, 100.0, 50.0, P)
    assert cmd.accel_cmd_mps2 == pytest.approx(V * V / 100.0, rel=1e-9)
    assert cmd.xte_m == pytest.approx(0.0, abs=1e-9)
    # 10 m outside a clockwise circle the aircraft is left of its path: xte = -10
    cmd = gd.loiter(110.0, 0.0, 0.0, V, 0.0, 0.0, 100.0, 50.0, P)
    assert cmd.xte_m == pytest.approx(-10.0)


def test_l1_accel_magnitude_identity_on_random_geometry():
    # GIVEN random positions, velocities and targets in front (|eta| < 90 deg)
    rng = np.random.default_rng(7)
    for _ in range(500):
        pn, pe, vn, ve = rng.normal(0, 100, 4)
        eta = rng.uniform(-1.5, 1.5)
        chi = math.atan2(ve, vn)
        l1 = rng.uniform(10, 100)
        tn, te = pn + l1 * math.cos(chi + eta), pe + l1 * math.sin(chi + eta)
        # THEN a = 2 V^2 / L sin(eta) (eq 2.2), positive when the target is to the right
        a = gd.l1_accel(pn, pe, vn, ve, tn, te, l1)
        assert a == pytest.approx(2 * (vn * vn + ve * ve) / l1 * math.sin(eta), rel=1e-9, abs=1e-12)


def test_longitudinal_guidance_climbs_below_target_and_limits():
    # GIVEN 2 m below the target height THEN a positive (climbing) flight-path command k*2
    g, th = gd.longitudinal_guidance(98.0, 100.0, 0.05, P)
    assert 0.0 < g < P.gamma_limit_rad and g == pytest.approx(P.k_gamma_radpm * 2.0)
    # and the pitch command is alpha + gamma (corrected eq 2.7)
    assert th == pytest.approx(0.05 + g)
    # far above: the descent limit, which may differ from the climb's; far below: the climb limit
    assert P.descent_limit_rad != P.gamma_limit_rad
    assert gd.longitudinal_guidance(400.0, 100.0, 0.05, P)[0] == -P.descent_limit_rad
    assert gd.longitudinal_guidance(-200.0, 100.0, 0.05, P)[0] == P.gamma_limit_rad
    thesis = gd.GuidanceParams(descent_limit_rad=P.gamma_limit_rad)  # the thesis's symmetric limit
    assert gd.longitudinal_guidance(400.0, 100.0, 0.05, thesis)[0] == -P.gamma_limit_rad
    assert gd.longitudinal_guidance(100.0, 100.0, 0.0, P)[0] == 0.0


def test_bank_from_accel_is_coordinated_turn_and_limited():
    assert gd.bank_from_accel(G * math.tan(0.2), P) == pytest.approx(0.2, abs=1e-12)
    assert gd.bank_from_accel(-1e3, P) == -P.bank_limit_rad


def test_turn_efficiency_estimate_grows_when_outside_a_circle_and_is_off_on_lines():
    # GIVEN 2 m outside a right-hand circle (xte = -2) THEN the estimate grows and adds right accel
    est, ff = gd.turn_efficiency_update(-2.0, 100.0, V, 50.0, 0.0, P, 1.0)
    assert est > 0.0 and ff > 0.0
    # on a left-hand circle the same outward error (xte = +2) adds left accel
    est, ff = gd.turn_efficiency_update(2.0, -100.0, V, 50.0, 0.0, P, 1.0)
    assert est > 0.0 and ff < 0.0
    # no radius (a line): no change, no feedforward
    assert gd.turn_efficiency_update(2.0, math.nan, V, 50.0, 0.1, P, 1.0) == (0.1, 0.0)
    # beyond the band: held
    assert gd.turn_efficiency_update(50.0, 100.0, V, 50.0, 0.1, P, 1.0)[0] == 0.1


def test_compile_path_keeps_the_planner_geometry():
    path = _plan()
    # THEN each compiled segment starts where the previous ends (1e-9 m) and the arc's end heading
    # is east
    for a, b in zip(path, path[1:]):
        assert (a.end_n, a.end_e) == pytest.approx((b.start_n, b.start_e), abs=1e-9)
    assert path[1].is_arc and path[1].end_heading_rad == pytest.approx(math.pi / 2)
    assert path[1].length_m == pytest.approx(60.0 * math.pi / 2)
    with pytest.raises(ValueError):
        make_line((0.0, 0.0), (0.0, 0.0))


def test_scheduled_l1_keeps_the_linearised_l1_frequency_over_ground_speed():
    # GIVEN L = 30 m tuned at the 13 m/s cruise airspeed
    l_cfg, v_cruise = 30.0, 13.0
    # WHEN the ground speed is the cruise speed THEN L is the configured one
    assert gd.scheduled_l1_m(l_cfg, v_cruise, v_cruise, P) == pytest.approx(l_cfg, rel=1e-12)
    # WHEN a 5 m/s head- or tailwind changes the ground speed THEN wn = sqrt(2) Vg / L (Park, Deyst &
    # How 2004) equals its calm-air value (1e-12: rounding only)
    wn_calm = math.sqrt(2.0) * v_cruise / l_cfg
    for vg in (8.0, 13.0, 18.0, 21.5):
        l1 = gd.scheduled_l1_m(l_cfg, vg, v_cruise, P)
        assert math.sqrt(2.0) * vg / l1 == pytest.approx(wn_calm, rel=1e-12)
    # THEN the ratio is clamped at both ends, and the schedule can be switched off
    assert gd.scheduled_l1_m(l_cfg, 1.0, v_cruise, P) == pytest.approx(l_cfg * P.l1_speed_ratio_min)
    assert gd.scheduled_l1_m(l_cfg, 60.0, v_cruise, P) == pytest.approx(l_cfg * P.l1_speed_ratio_max)
    off = GuidanceParams(l1_speed_schedule=False)
    assert gd.scheduled_l1_m(l_cfg, 18.0, v_cruise, off) == l_cfg
    # THEN a NaN ground speed gives a NaN L (a failed navigation input is not hidden)
    assert math.isnan(gd.scheduled_l1_m(l_cfg, math.nan, v_cruise, P))


def test_path_and_loiter_cores_fly_the_l1_law_of_their_own_target_bit_for_bit():
    """follow_path_core and loiter_core write l1_accel and the loiter's forward intersection out
    for speed: GIVEN random positions and velocities around a plan and a circle THEN their
    command is exactly l1_accel toward the target they return, and the loiter's target is
    forward_intersection's (or the nearest point when the L1 circle misses the loiter circle)."""
    rng = np.random.default_rng(5)
    path = gd.compile_path(_plan())
    circle = gd.make_circle((50.0, -30.0), -80.0)
    for _ in range(2000):
        pn, pe = rng.uniform(-150.0, 450.0, 2)
        vn, ve = rng.normal(0.0, 8.0, 2)
        l1 = rng.uniform(20.0, 70.0)
        i = int(rng.integers(0, len(path)))
        a, tn, te, _, _, _ = gd.follow_path_core(pn, pe, vn, ve, path, i, l1, P)
        if vn * vn + ve * ve >= P.min_groundspeed_mps ** 2:
            assert a == gd.l1_accel(pn, pe, vn, ve, tn, te, l1)
        a, tn, te, _ = gd.loiter_core(pn, pe, vn, ve, circle, l1, P)
        t = gd.forward_intersection(circle, pn, pe, l1, False)
        want = (t[1], t[2]) if t is not None else gd._nearest_point(circle, pn, pe)
        assert (tn, te) == want
        if vn * vn + ve * ve >= P.min_groundspeed_mps ** 2:
            assert a == gd.l1_accel(pn, pe, vn, ve, tn, te, l1)
