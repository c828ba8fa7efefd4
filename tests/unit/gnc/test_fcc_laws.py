"""skyscout.gnc.fcc.step inlines the per-step laws for speed (thesis eqs 2.1-2.12, 4.2.2): it must equal,
bit for bit, the same step composed from the public functions of gnc.guidance, gnc.autopilot
and gnc.fcc.propagate_gps, over flights that visit every mission and limiter branch."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from skyscout.gnc import autopilot as ap
from skyscout.gnc import fcc, guidance
from skyscout.gnc.autopilot import AutopilotGains
from skyscout.gnc.fcc import FccMemory, MissionContext
from skyscout.gnc.guidance import GuidanceParams
from skyscout.gnc.missions import (MISSION_BANK_HOLD, MISSION_LINE_NORTH, MISSION_LOITER, MISSION_MANUAL, OnboardConfig,
                          goal_loiter_center, line_north)
from skyscout.gnc.state import AircraftState, SurfaceCmd, frozen_maker, state_floats
from skyscout.planner.path import arc_segment, line_segment

DT = 0.02
TRIM = SurfaceCmd(0.001, -0.02, 0.0005, 0.35)


def reference_step(nav, cfg, plan_segments, mem, gains, params, trim, dt_s):
    """fcc.step written with one call per law: the guidance functions, propagate_gps and the four
    autopilot channels (speed_hold, pitch_hold, bank_hold, sideslip_hold)."""
    mission = cfg.mission
    ctx = mem.ctx
    if mission == MISSION_MANUAL:
        if mem.mission == MISSION_MANUAL and ctx.plan_ref is plan_segments:
            return trim, mem, fcc._MANUAL_OUT
        return trim, FccMemory(MISSION_MANUAL, ctx=MissionContext(plan_ref=plan_segments)), fcc._MANUAL_OUT
    pn, pe, pd, vn, ve, _, phi, theta, psi, p, q, r = state_floats(nav)
    if mem.mission > MISSION_MANUAL:
        si, pi_, bi = mem.speed_int_m, mem.pitch_int_rad_s, mem.bank_int_rad_s
    else:
        si = pi_ = bi = 0.0
    seg_index, in_loiter, turn_eff = mem.seg_index, mem.in_loiter, mem.turn_eff
    if params.gps_propagate:
        psi_dot = (q * math.sin(phi) + r * math.cos(phi)) / math.cos(theta)
        vn, ve, dpn, dpe, gvn, gve, a0n, a0e = fcc.propagate_gps(
            vn, ve, psi, psi_dot, nav.airspeed_mps, mem.gps_vn_mps, mem.gps_ve_mps, mem.air0_n_mps, mem.air0_e_mps,
            mem.dpos_n_m, mem.dpos_e_m, params.gps_latency_s, dt_s)
        pn += dpn
        pe += dpe
    else:
        dpn = dpe = a0n = a0e = 0.0
        gvn, gve = vn, ve
    if mission != mem.mission:
        seg_index, in_loiter = 0, False
        ctx = MissionContext(plan_ref=ctx.plan_ref, path=ctx.path)
    if plan_segments is not ctx.plan_ref:
        path = guidance.compile_path(plan_segments) if plan_segments else ()
        seg_index, in_loiter = 0, False
        ctx = MissionContext(ctx.line, None, plan_segments, path)
    path = ctx.path
    vg = math.sqrt(vn * vn + ve * ve)
    l1 = guidance.scheduled_l1_m(cfg.guidance_l_m, vg, cfg.cruise_vel_mps, params)
    radius = math.nan
    if mission == MISSION_BANK_HOLD:
        lim = params.bank_limit_rad
        t = cfg.target_phi_rad
        roll_cmd = lim if t > lim else (-lim if t < -lim else t)
        accel = params.g_mps2 * math.tan(roll_cmd)
        tn = te = xte = math.nan
    else:
        if mission == MISSION_LINE_NORTH:
            if ctx.line is None:
                ctx = MissionContext(line_north(psi), ctx.circle, ctx.plan_ref, ctx.path)
            a, tn, te, xte, _, _ = guidance.follow_path_core(pn, pe, vn, ve, (ctx.line,), 0, l1, params)
        elif mission == MISSION_LOITER or not path:
            in_loiter = True
            c = ctx.circle
            if c is None or c.radius_m != cfg.loiter_r_m or c.center_n != 0.0 or c.center_e != 0.0:
                ctx = MissionContext(ctx.line, guidance.make_circle((0.0, 0.0), cfg.loiter_r_m), ctx.plan_ref,
                                     ctx.path)
            a, tn, te, xte = guidance.loiter_core(pn, pe, vn, ve, ctx.circle, l1, params)
            radius = ctx.circle.radius_m
        else:
            if not in_loiter:
                a, tn, te, xte, seg_index, done = guidance.follow_path_core(pn, pe, vn, ve, path, seg_index, l1,
                                                                            params)
                radius = path[seg_index].radius_m
                if done:
                    in_loiter = True
                    cn, ce, rho = goal_loiter_center(path, cfg.loiter_r_m)
                    ctx = MissionContext(ctx.line, guidance.make_circle((cn, ce), rho), ctx.plan_ref, path)
            if in_loiter:
                if ctx.circle is None or abs(ctx.circle.radius_m) != abs(cfg.loiter_r_m):
                    cn, ce, rho = goal_loiter_center(path, cfg.loiter_r_m)
                    ctx = MissionContext(ctx.line, guidance.make_circle((cn, ce), rho), ctx.plan_ref, path)
                a, tn, te, xte = guidance.loiter_core(pn, pe, vn, ve, ctx.circle, l1, params)
                radius = ctx.circle.radius_m
        turn_eff, ff = guidance.turn_efficiency_update(xte, radius, vg, l1, turn_eff, params, dt_s)
        accel = a + ff
        roll_cmd = guidance.bank_from_accel(accel, params)
    gamma_cmd, theta_cmd = guidance.longitudinal_guidance(-pd, cfg.target_height_m, nav.alpha_rad, params)
    speed = math.sqrt(vn * vn + ve * ve) if gains.speed_on_groundspeed else nav.airspeed_mps
    v_cmd = cfg.cruise_vel_mps
    thr, si = ap.speed_hold(speed, v_cmd, si, cfg.vel_kp, cfg.vel_ki, trim.throttle_norm, gains.speed_int_limit_m,
                            dt_s)
    elev, pi_ = ap.pitch_hold(theta, theta_cmd, q, pi_, gains, trim.elevator_rad, dt_s)
    ail, bi = ap.bank_hold(phi, roll_cmd, p, bi, gains, trim.aileron_rad, dt_s)
    rud = ap.sideslip_hold(nav.beta_rad, cfg.beta_gain, cfg.rudder_trim_rad, trim.rudder_rad, gains.rudder_limit_rad)
    cmd = SurfaceCmd(ail, elev, rud, thr)
    new_mem = FccMemory(mission, seg_index, si, pi_, bi, turn_eff, in_loiter, ctx, gvn, gve, a0n, a0e, dpn, dpe)
    out = fcc.FccOutput(mission, roll_cmd, theta_cmd, gamma_cmd, v_cmd, accel, tn, te, xte, seg_index, in_loiter)
    return cmd, new_mem, out


def _plan():
    """Line, right turn, a line split into pieces shorter than L (the L1 circle spans several),
    a left U-turn, a line."""
    l1 = line_segment((0.0, 0.0), 0.0, 150.0)
    a1 = arc_segment(l1.end_ne_m, 0.0, 60.0, math.pi / 2, 13.0)
    pieces = [line_segment(a1.end_ne_m, math.pi / 2, 40.0)]
    for _ in range(6):
        pieces.append(line_segment(pieces[-1].end_ne_m, math.pi / 2, 2.0))
    pieces.append(line_segment(pieces[-1].end_ne_m, math.pi / 2, 8.0))
    a2 = arc_segment(pieces[-1].end_ne_m, math.pi / 2, -40.0, -math.pi, 13.0)
    l3 = line_segment(a2.end_ne_m, -math.pi / 2, 100.0)
    return (l1, a1, *pieces, a2, l3)


_make_state = frozen_maker(AircraftState)


def _fly(cfgs, gains, params, n_steps, seed, cached_floats=True, wind_ne_mps=(2.0, -3.0), gps_every=10,
         nan_at=-1, step=fcc.step):
    """Both FCCs on one kinematic aircraft (coordinated turns, first-order attitude and speed
    response, a steady wind, noisy held "GPS" velocity): returns the steps where they differ."""
    rng = np.random.default_rng(seed)
    plan = _plan()
    short = plan[:3]
    n, e, h, psi, phi, theta, v = -30.0, 10.0, 95.0, 0.3, 0.0, 0.05, 12.0
    mem_a = mem_b = FccMemory.initial()
    diffs = []
    gvn = gve = 0.0
    for k in range(n_steps):
        cfg = cfgs(k)
        vn = v * math.cos(psi) + wind_ne_mps[0]
        ve = v * math.sin(psi) + wind_ne_mps[1]
        if k % gps_every == 0:
            gvn, gve = vn + rng.normal(0.0, 0.1), ve + rng.normal(0.0, 0.1)
        floats = (n, e, -h, gvn, gve, 0.1, phi + rng.normal(0.0, 0.002), theta, psi,
                  rng.normal(0.0, 0.05), rng.normal(0.0, 0.05), rng.normal(0.0, 0.05))
        if k == nan_at:  # a failed navigation input: NaN must come out, not an exception
            floats = (math.nan,) + floats[1:]
        arr = np.array(floats + (0.0, 0.0, -9.8))
        nav = _make_state(k * DT, arr[0:3], arr[3:6], arr[6:9], arr[9:12], v + rng.normal(0.0, 0.2),
                          theta - 0.03, rng.normal(0.0, 0.01), arr[12:15], floats if cached_floats else None)
        plan_arg = plan if k < n_steps - 400 else short  # a plan switch late in the flight
        ca, mem_a, oa = step(nav, cfg, plan_arg, mem_a, gains, params, TRIM, DT)
        cb, mem_b, ob = reference_step(nav, cfg, plan_arg, mem_b, gains, params, TRIM, DT)
        a = dataclasses.astuple(ca) + tuple(oa) + tuple(mem_a)
        b = dataclasses.astuple(cb) + tuple(ob) + tuple(mem_b)
        same = type(oa) is type(ob) and type(mem_a) is type(mem_b) and all(
            x == y or (x != x and y != y) for x, y in zip(a, b))
        if not same:
            diffs.append(k)
            mem_b = mem_a  # keep the chains together to count every differing step once
        # the aircraft follows the commands of the FCC under test
        if not math.isnan(oa.roll_cmd_rad):
            phi += (oa.roll_cmd_rad - phi) * DT / 0.3
            theta += (oa.pitch_cmd_rad - theta) * DT / 0.5
            v += (oa.airspeed_cmd_mps - v) * DT / 3.0
        psi = (psi + 9.80665 * math.tan(phi) / v * DT + math.pi) % (2.0 * math.pi) - math.pi
        n += vn * DT
        e += ve * DT
        h += v * math.sin(theta - 0.03) * DT
    return diffs


def _missions(k):
    """Mission 4 with the goal loiter, then 3, 2, 1, manual and 4 again (by time), with uplinked
    L, speed gains, rudder trim and loiter R."""
    if k < 4000:  # the goal loiter's R changes once it is being flown
        return OnboardConfig(mission=4, guidance_l_m=30.0, loiter_r_m=70.0 if k < 3500 else 85.0,
                             target_height_m=100.0)
    if k < 5000:
        return OnboardConfig(mission=3, loiter_r_m=-90.0, target_height_m=120.0, rudder_trim_rad=0.01)
    if k < 6000:  # the line far outside the L1 circle when it starts
        return OnboardConfig(mission=2, guidance_l_m=15.0, vel_kp=0.2, vel_ki=0.1)
    if k < 6500:
        return OnboardConfig(mission=1, target_phi_rad=math.radians(30.0), beta_gain=0.5)
    if k < 6600:
        return OnboardConfig(mission=0)
    return OnboardConfig(mission=4, guidance_l_m=40.0, loiter_r_m=15.0)  # R < L/2: the PD loiter


CASES = ["default", "latency", "no_propagation", "tight_limits", "groundspeed", "no_floats", "nan_input"]


def _case(case):
    gains, params = AutopilotGains(), GuidanceParams()
    kw = {}
    if case == "latency":
        params = GuidanceParams(gps_latency_s=0.1)
    elif case == "no_propagation":
        params = GuidanceParams(gps_propagate=False, l1_speed_schedule=False, turn_adapt_frac=0.0)
    elif case == "tight_limits":  # saturating surfaces and integrators: every anti-windup branch
        gains = AutopilotGains(aileron_limit_rad=0.02, elevator_limit_rad=0.01, rudder_limit_rad=0.001,
                               speed_int_limit_m=0.5, pitch_int_limit_rad_s=0.01, bank_int_limit_rad_s=0.01,
                               bank_int_band_rad=0.5)
        params = GuidanceParams(bank_limit_rad=0.2, gamma_limit_rad=0.02, turn_adapt_limit=0.01,
                                turn_adapt_band_m=100.0)
    elif case == "groundspeed":
        gains = AutopilotGains(speed_on_groundspeed=True)
        kw = dict(wind_ne_mps=(9.0, 9.0))  # ground speed far from the air speed
    elif case == "no_floats":
        kw = dict(cached_floats=False)
    elif case == "nan_input":
        kw = dict(nan_at=1000)
    return gains, params, kw


@pytest.mark.parametrize("case", CASES)
def test_step_equals_the_composition_of_the_public_laws(case):
    """fcc.step: the compiled laws (gnc.kernels) with the Python statement for what they hand back."""
    gains, params, kw = _case(case)
    diffs = _fly(_missions, gains, params, 7600, seed=3, **kw)
    assert diffs == [], f"{len(diffs)} steps differ, first at step {diffs[0]}"


def _uncompiled_step(*a):
    """fcc.step with every step flown by step_laws uncompiled (as without numba)."""
    compiled = fcc._compiled_step
    fcc._compiled_step = None
    try:
        return fcc.step(*a)
    finally:
        fcc._compiled_step = compiled


@pytest.mark.parametrize("case", ["default", "tight_limits", "nan_input"])
def test_the_uncompiled_laws_alone_equal_the_composition_too(case):
    """step_laws uncompiled: what flies every step without numba, and the compiled call's fallback."""
    gains, params, kw = _case(case)
    diffs = _fly(_missions, gains, params, 7600, seed=3, step=_uncompiled_step, **kw)
    assert diffs == [], f"{len(diffs)} steps differ, first at step {diffs[0]}"


def test_the_compiled_laws_fly_the_common_steps(monkeypatch):
    """The compiled laws must carry lines, arcs and the L1 loiter themselves (else the step is only
    as fast as the uncompiled one): over mission 4 (the plan, then the goal loiter) few steps
    fall back, which still include the first step (no GPS fix yet) and look-ahead targets on arcs."""
    if fcc._compiled_step is None:
        pytest.skip("numba not installed")
    calls = []
    fly = fcc._fly

    def counted(compiled, *a):
        calls.append(compiled)
        return fly(compiled, *a)

    monkeypatch.setattr(fcc, "_fly", counted)
    gains, params, _ = _case("default")
    assert _fly(_missions, gains, params, 4000, seed=3) == []
    n_fallback = calls.count(False)
    assert 1 <= n_fallback < 0.1 * 4000 and calls.count(True) > 0.9 * 4000


@pytest.mark.parametrize("mode", [fcc.MODE_BANK, fcc.MODE_PATH, fcc.MODE_LOITER])
def test_compiled_step_laws_equal_the_uncompiled_ones_bit_for_bit(mode):
    """fcc.step_laws compiled (exact_hypot False) against the same source uncompiled (True) on
    seeded random states around the plan and a loiter circle: every step the compiled call flies
    (status OK) gives the uncompiled numbers bit for bit, and it flies most of them."""
    if fcc._compiled_step is None:
        pytest.skip("numba not installed")
    rng = np.random.default_rng(11)
    plan = guidance.compile_path(_plan())
    circle = (guidance.make_circle((20.0, -40.0), -70.0),)
    segs = circle if mode == fcc.MODE_LOITER else plan
    rows = fcc.segment_rows(segs)
    flown = 0
    for i in range(400):
        params = GuidanceParams(gps_latency_s=float(rng.uniform(0.0, 0.2)), gps_propagate=bool(i % 3))
        gains = AutopilotGains(speed_on_groundspeed=bool(i % 2))
        cfg = OnboardConfig(mission=4, guidance_l_m=float(rng.uniform(15.0, 50.0)), vel_kp=float(rng.uniform(0, 0.3)),
                            target_phi_rad=float(rng.uniform(-1.0, 1.0)), beta_gain=float(rng.uniform(0.0, 2.0)))
        consts = fcc._constants(cfg, gains, params, TRIM)
        seg = int(rng.integers(0, len(segs)))
        anchor = segs[seg]
        pn, pe = anchor.start_n + rng.normal(0.0, 30.0), anchor.start_e + rng.normal(0.0, 30.0)
        x = (pn, pe, -rng.uniform(80, 120), *rng.normal(0.0, 10.0, 2), *rng.uniform(-0.6, 0.6, 2),
             rng.uniform(-math.pi, math.pi), *rng.normal(0.0, 0.3, 3), rng.uniform(8.0, 18.0),
             *rng.normal(0.0, 0.05, 2), rng.uniform(-20, 20), *rng.uniform(-0.5, 0.5, 2), rng.uniform(-0.4, 0.4),
             *rng.normal(0.0, 10.0, 4), *rng.normal(0.0, 2.0, 2))
        x = tuple(float(v) for v in x)
        got = fcc._compiled_step(mode, *x, seg, consts.record, rows, DT, False)
        want = fcc.step_laws(mode, *x, seg, consts.python, segs, DT, True)
        assert want[0] == fcc.OK
        if got[0] == fcc.OK:
            flown += 1
            assert all(a == b or (a != a and b != b) for a, b in zip(got, want)), f"sample {i}: {got} != {want}"
    assert flown > 0.6 * 400
