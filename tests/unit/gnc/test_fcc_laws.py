"""skyscout.gnc.fcc.step flies each law of gnc.guidance and gnc.autopilot once, compiled where
numba imports (gnc.jit) and uncompiled as the fallback and oracle: the compiled step must give the
uncompiled numbers bit for bit, over flights that visit every mission and limiter branch and on
seeded random inputs; and the step must do what the laws say physically (thesis eqs 2.1-2.12)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from skyscout.gnc import fcc, guidance, jit
from skyscout.gnc.autopilot import AutopilotGains
from skyscout.gnc.fcc import FccMemory, FccOutput
from skyscout.gnc.guidance import GuidanceParams
from skyscout.gnc.missions import OnboardConfig
from skyscout.gnc.state import AircraftState, SurfaceCmd, frozen_maker, state_floats
from skyscout.planner.path import arc_segment, line_segment

DT = 0.02
TRIM = SurfaceCmd(0.001, -0.02, 0.0005, 0.35)
needs_numba = pytest.mark.skipif(not jit.AVAILABLE,
                                 reason="numba not importable or NUMBA_DISABLE_JIT: nothing compiled")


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


def _nav(k, floats, airspeed, alpha, beta, cached=True):
    arr = np.array(floats + (0.0, 0.0, -9.8))
    return _make_state(k * DT, arr[0:3], arr[3:6], arr[6:9], arr[9:12], airspeed, alpha, beta, arr[12:15],
                       floats if cached else None)


def _fly(cfgs, gains, params, n_steps, seed, cached_floats=True, wind_ne_mps=(2.0, -3.0), gps_every=10,
         nan_at=-1, oracle=None):
    """fcc.step on one kinematic aircraft (coordinated turns, first-order attitude and speed
    response, a steady wind, noisy held "GPS" velocity), and oracle (another step function) on
    the same inputs and memory: returns the steps where the two differ in any bit, and the outputs."""
    rng = np.random.default_rng(seed)
    plan = _plan()
    short = plan[:3]
    n, e, h, psi, phi, theta, v = -30.0, 10.0, 95.0, 0.3, 0.0, 0.05, 12.0
    mem = FccMemory.initial()
    diffs, outs = [], []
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
        nav = _nav(k, floats, v + rng.normal(0.0, 0.2), theta - 0.03, rng.normal(0.0, 0.01), cached_floats)
        plan_arg = plan if k < n_steps - 400 else short  # a plan switch late in the flight
        cmd, new_mem, out = fcc.step(nav, cfg, plan_arg, mem, gains, params, TRIM, DT)
        if oracle is not None:
            cb, mem_b, ob = oracle(nav, cfg, plan_arg, mem, gains, params, TRIM, DT)
            a = dataclasses.astuple(cmd) + tuple(out) + tuple(new_mem)
            b = dataclasses.astuple(cb) + tuple(ob) + tuple(mem_b)
            if not all(x == y or (x != x and y != y) for x, y in zip(a, b)):
                diffs.append(k)
        mem = new_mem
        outs.append((cmd, out))
        # the aircraft follows the commands
        if not math.isnan(out.roll_cmd_rad):
            phi += (out.roll_cmd_rad - phi) * DT / 0.3
            theta += (out.pitch_cmd_rad - theta) * DT / 0.5
            v += (out.airspeed_cmd_mps - v) * DT / 3.0
        psi = (psi + 9.80665 * math.tan(phi) / v * DT + math.pi) % (2.0 * math.pi) - math.pi
        n += vn * DT
        e += ve * DT
        h += v * math.sin(theta - 0.03) * DT
    return diffs, outs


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
        params = GuidanceParams(bank_limit_rad=0.2, gamma_limit_rad=0.02, descent_limit_rad=0.03,
                                turn_adapt_limit=0.01, turn_adapt_band_m=100.0)
    elif case == "groundspeed":
        gains = AutopilotGains(speed_on_groundspeed=True)
        kw = dict(wind_ne_mps=(9.0, 9.0))  # ground speed far from the air speed
    elif case == "no_floats":
        kw = dict(cached_floats=False)
    elif case == "nan_input":
        kw = dict(nan_at=1000)
    return gains, params, kw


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
        params = GuidanceParams(bank_limit_rad=0.2, gamma_limit_rad=0.02, descent_limit_rad=0.03,
                                turn_adapt_limit=0.01, turn_adapt_band_m=100.0)
    elif case == "groundspeed":
        gains = AutopilotGains(speed_on_groundspeed=True)
        kw = dict(wind_ne_mps=(9.0, 9.0))  # ground speed far from the air speed
    elif case == "no_floats":
        kw = dict(cached_floats=False)
    elif case == "nan_input":
        kw = dict(nan_at=1000)
    return gains, params, kw


def _uncompiled_step(*a):
    """fcc.step with the compiled call refusing every step: every law uncompiled."""
    fcc.warm_up()
    compiled = fcc._entry
    fcc._entry = lambda *_: (fcc.FALLBACK,)
    try:
        return fcc.step(*a)
    finally:
        fcc._entry = compiled


@needs_numba
@pytest.mark.parametrize("case", CASES)
def test_the_compiled_step_is_the_uncompiled_step_bit_for_bit(case):
    """Every output and memory entry of fcc.step, flown compiled where it can, equals the same step
    uncompiled, over missions 4 (plan, goal loiter, new loiter R, the PD loiter), 3, 2, 1, 0."""
    gains, params, kw = _case(case)
    diffs, _ = _fly(_missions, gains, params, 7600, seed=3, oracle=_uncompiled_step, **kw)
    assert diffs == [], f"{len(diffs)} steps differ, first at step {diffs[0]}"


def test_the_oracle_comparison_can_fail(monkeypatch):
    """The comparison above sees a one-ulp change: an oracle with the aileron one ulp off differs."""
    def off_by_one_ulp(*a):
        cmd, mem, out = fcc.step(*a)
        return dataclasses.replace(cmd, aileron_rad=math.nextafter(cmd.aileron_rad, math.inf)), mem, out

    diffs, _ = _fly(_missions, *_case("default")[:2], 50, seed=3, oracle=off_by_one_ulp)
    assert diffs == list(range(50))


@needs_numba
def test_the_compiled_laws_fly_the_common_steps(monkeypatch):
    """The compiled call flies lines, arcs, look-ahead targets on arcs (guidance.hypot compiled) and
    the L1 loiter itself; only non-finite inputs (the first step: no GPS fix in the memory yet) and
    the PD loiter (R < L/2, whose V**2 numba folds into a multiply) fly uncompiled."""
    fcc.warm_up()
    results = []
    entry = fcc._entry

    def counted(*a):
        res = entry(*a)
        results.append(res[0] == fcc.OK)
        return res

    monkeypatch.setattr(fcc, "_entry", counted)
    gains, params, _ = _case("default")
    _fly(_missions, gains, params, 4000, seed=3)  # mission 4: the plan, then the goal loiter (R 70 m > L/2)
    assert len(results) >= 4000 and results[0] is False and all(results[1:])
    results.clear()
    _fly(lambda k: OnboardConfig(mission=4, guidance_l_m=40.0, loiter_r_m=15.0), gains, params, 3000, seed=3)
    assert 0 < results.count(False) < len(results)  # the PD loiter at the goal, uncompiled


@needs_numba
@pytest.mark.parametrize("mode", [fcc.MODE_BANK, fcc.MODE_PATH, fcc.MODE_LOITER])
def test_compiled_step_laws_equal_the_uncompiled_ones_on_random_inputs(mode):
    """fcc.step_laws compiled against the same source uncompiled on seeded
    random states around the plan and a loiter circle, with random gains and parameters: every
    value bit for bit, and the compiled call flies all of them (finite inputs, R >= L/2)."""
    fcc.warm_up()  # the entry point warm_up keeps (whatever test ran first)
    rng = np.random.default_rng(11)
    plan = guidance.compile_path(_plan())
    circle = (guidance.make_circle((20.0, -40.0), -70.0),)
    segs = circle if mode == fcc.MODE_LOITER else plan
    rows = fcc.segment_rows(segs)
    for i in range(400):
        params = GuidanceParams(gps_latency_s=float(rng.uniform(0.0, 0.2)), gps_propagate=bool(i % 3),
                                min_groundspeed_mps=3.0 if i % 5 else 12.0)  # 12: the heading fallback
        gains = AutopilotGains(speed_on_groundspeed=bool(i % 2), longitudinal="tecs" if i % 4 < 2 else "thesis")
        cfg = OnboardConfig(mission=4, guidance_l_m=float(rng.uniform(15.0, 50.0)), vel_kp=float(rng.uniform(0, 0.3)),
                            target_phi_rad=float(rng.uniform(-1.0, 1.0)), beta_gain=float(rng.uniform(0.0, 2.0)))
        consts = fcc._constants(cfg, gains, params, TRIM)
        seg = int(rng.integers(0, len(segs)))
        anchor = segs[seg]
        pn, pe = anchor.start_n + rng.normal(0.0, 30.0), anchor.start_e + rng.normal(0.0, 30.0)
        x = (pn, pe, -rng.uniform(80, 120), *rng.normal(0.0, 10.0, 2), rng.normal(0.0, 1.0),
             *rng.uniform(-0.6, 0.6, 2), rng.uniform(-math.pi, math.pi), *rng.normal(0.0, 0.3, 3),
             rng.uniform(8.0, 18.0), *rng.normal(0.0, 0.05, 2), rng.normal(0.5, 1.0), rng.normal(-9.8, 1.0),
             rng.uniform(-20, 20), *rng.uniform(-0.5, 0.5, 2), rng.uniform(-0.4, 0.4),
             *rng.normal(0.0, 10.0, 4), *rng.normal(0.0, 2.0, 2), rng.normal(0.0, 1.0))
        x = tuple(float(v) for v in x)
        got = fcc._entry(mode, *x, seg, consts.record, rows, DT, True)
        want = fcc.step_laws(mode, *x, seg, consts.python, segs, DT, False)
        assert want[0] == got[0] == fcc.OK, f"sample {i}"
        assert all(a == b or (a != a and b != b) for a, b in zip(got, want)), f"sample {i}: {got} != {want}"
        assert len(got) == len(want) == len(fcc.StepLaws._fields)


def _line_state(k, heading, vg, phi=0.0, p=0.0):
    """On mission 2's line (east 0), flying heading with ground speed vg, at 100 m."""
    return _nav(k, (10.0 * k, 0.0, -100.0, vg * math.cos(heading), vg * math.sin(heading), 0.0, phi, 0.05, heading,
                    p, 0.0, 0.0), vg, 0.05, 0.0)


def test_no_wind_on_track_commands_zero_bank():
    """GIVEN the aircraft on mission 2's line, heading along it, no wind, wings level, at the
    target height WHEN the FCC steps THEN it commands zero bank and zero lateral acceleration."""
    cfg, mem = OnboardConfig(mission=2), FccMemory.initial()
    for k in range(20):
        nav = _line_state(k, 0.0, 13.0)
        cmd, mem, out = fcc.step(nav, cfg, None, mem, AutopilotGains(), GuidanceParams(), TRIM, DT)
        assert out.roll_cmd_rad == pytest.approx(0.0, abs=1e-9)
        assert out.accel_cmd_mps2 == pytest.approx(0.0, abs=1e-9)
        assert out.xte_m == pytest.approx(0.0, abs=1e-9)
    assert cmd.aileron_rad == pytest.approx(TRIM.aileron_rad, abs=1e-9)  # no bank error, no roll rate


@pytest.mark.parametrize("target_deg", [-80.0, -20.0, 0.0, 35.0, 80.0])
def test_mission1_commands_the_target_bank_within_the_limit(target_deg):
    """GIVEN mission 1 with a target bank WHEN the FCC steps THEN the bank command is the target
    held within +-bank_limit_rad, and the lateral acceleration its coordinated turn g tan(phi)."""
    params = GuidanceParams()
    cfg = OnboardConfig(mission=1, target_phi_rad=math.radians(target_deg))
    _, _, out = fcc.step(_line_state(0, 0.3, 13.0), cfg, None, FccMemory.initial(), AutopilotGains(), params, TRIM, DT)
    want = max(-params.bank_limit_rad, min(params.bank_limit_rad, math.radians(target_deg)))
    assert out.roll_cmd_rad == pytest.approx(want, abs=1e-12)
    assert out.accel_cmd_mps2 == pytest.approx(params.g_mps2 * math.tan(want), rel=1e-12)


def test_commands_stay_within_their_limits_over_a_flight():
    """GIVEN tight limits flown over every mission WHEN the FCC steps THEN bank, gamma, surfaces and
    throttle never leave their limits (NaN only for the failed input)."""
    gains, params, kw = _case("tight_limits")
    _, outs = _fly(_missions, gains, params, 7600, seed=5, **kw)
    for cmd, out in outs:
        if out.mission == 0:
            assert cmd == TRIM
            continue
        assert abs(out.roll_cmd_rad) <= params.bank_limit_rad
        assert -params.descent_limit_rad <= out.gamma_cmd_rad <= params.gamma_limit_rad
        assert abs(cmd.aileron_rad) <= gains.aileron_limit_rad
        assert abs(cmd.elevator_rad) <= gains.elevator_limit_rad
        assert abs(cmd.rudder_rad) <= gains.rudder_limit_rad
        assert 0.0 <= cmd.throttle_norm <= 1.0


def test_anti_windup_holds_the_bank_integral_while_the_aileron_is_saturated():
    """GIVEN mission 1 asking 30 deg right from wings level, the aileron limit small enough to
    saturate, the bank error within the integration band WHEN the FCC steps THEN the aileron sits at
    its limit and the bank integral does not move (conditional integration, eq 2.11)."""
    gains = AutopilotGains(aileron_limit_rad=0.01, bank_int_band_rad=1.0)
    cfg, mem = OnboardConfig(mission=1, target_phi_rad=math.radians(30.0)), FccMemory.initial()
    for k in range(50):
        cmd, mem, _ = fcc.step(_line_state(k, 0.0, 13.0), cfg, None, mem, gains, GuidanceParams(), TRIM, DT)
        assert cmd.aileron_rad == gains.aileron_limit_rad  # right roll wanted: positive aileron, clamped
        assert mem.bank_int_rad_s == 0.0
    small = OnboardConfig(mission=1, target_phi_rad=math.radians(5.0))  # unsaturated: the integral grows
    wide = dataclasses.replace(gains, aileron_limit_rad=0.35)
    _, mem, _ = fcc.step(_line_state(0, 0.0, 13.0), small, None, FccMemory.initial(), wide, GuidanceParams(), TRIM, DT)
    assert mem.bank_int_rad_s == pytest.approx(-math.radians(5.0) * DT, rel=1e-12)  # error phi - phi_cmd < 0


_STEADY = []  # whether each step of the last _steady_step flight was steady


def _steady_step(nav, cfg, plan, mem, gains, params, trim, dt_s):
    """fcc.step as a lockstep batch flies it (sim.loop.batch): where steady_mode gives a mode,
    step_laws alone (uncompiled) on the memory's entries, the memory's mission, loiter state and
    context kept, seg_index from step_laws only when following the plan; fcc.step itself where
    steady_mode gives None or the plan ends in the step."""
    sm = fcc.steady_mode(cfg, plan, mem)
    _STEADY.append(sm is not None)
    if sm is None:
        return fcc.step(nav, cfg, plan, mem, gains, params, trim, dt_s)
    f = nav.floats or state_floats(nav)
    k = fcc._constants(cfg, gains, params, trim).python
    ax, _, az = nav.accel_frd_mps2.tolist()
    res = fcc.step_laws(sm.mode, f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8], f[9], f[10], f[11],
                        nav.airspeed_mps, nav.alpha_rad, nav.beta_rad, ax, az, mem.speed_int_m, mem.pitch_int_rad_s,
                        mem.bank_int_rad_s,
                        mem.turn_eff, mem.gps_vn_mps, mem.gps_ve_mps, mem.air0_n_mps, mem.air0_e_mps, mem.dpos_n_m,
                        mem.dpos_e_m, mem.vdot_filt_mps2, mem.seg_index, k, sm.forms[0], dt_s, None)
    if sm.follows_plan and res[-1]:
        _STEADY[-1] = False
        return fcc.step(nav, cfg, plan, mem, gains, params, trim, dt_s)
    seg = res[23] if sm.follows_plan else mem.seg_index
    new_mem = FccMemory(cfg.mission, seg, *res[5:9], sm.in_loiter, mem.ctx, *res[9:16])
    out = FccOutput(cfg.mission, res[16], res[17], res[18], cfg.cruise_vel_mps, res[19], res[20], res[21], res[22],
                    seg, sm.in_loiter)
    return SurfaceCmd(*res[1:5]), new_mem, out


@pytest.mark.parametrize("case", ["default", "latency", "tight_limits"])
def test_a_steady_step_is_step_laws_on_the_memory_alone(case):
    """GIVEN a flight through missions 4 (plan, goal loiter, new loiter R), 3, 2, 1, 0 and a plan
    switch WHEN each step steady_mode calls steady is flown by step_laws on the memory's entries
    alone (how a lockstep batch flies it from arrays) THEN every output and memory entry is
    fcc.step's, bit for bit; most steps are steady, and none where the mission, plan or loiter
    circle changes."""
    gains, params, kw = _case(case)
    _STEADY.clear()
    diffs, _ = _fly(_missions, gains, params, 7600, seed=3, oracle=_steady_step, **kw)
    assert diffs == [], f"{len(diffs)} steps differ, first at step {diffs[0]}"
    steady = np.array(_STEADY)
    assert steady.mean() > 0.98
    for k in (0, 4000, 5000, 6000, 6600, 7200):  # mission starts, the plan switch
        assert not steady[k], k
    assert not steady[6500:6600].any()  # mission 0 holds trim: never the laws
    assert fcc.steady_mode(OnboardConfig(mission=4), None, FccMemory.initial()) is None
