"""sim.loop.batch: N flights stepped in lockstep, each bit for bit the flight closed_loop.run flies
alone (trajectory, events, status, and the metrics fly_scenario makes of them), over seeded
dispersions, for batches of 1, 2 and 7, with runs that end early and leave the batch while the
others fly on; on the linear surrogate and on JSBSim (one FDM per aircraft)."""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest

from skyscout.gnc.state import SurfaceCmd
from skyscout.sim.config.scenario import load_scenario
from skyscout.sim.core import resources
from skyscout.sim.core.plant import Envelope, InitialCondition, stall_speed_mps, step_fault
from skyscout.sim.flight.fly import fly_scenario, fly_scenarios, prepare_flight
from skyscout.sim.flight.planning import plan_scenario
from skyscout.sim.loop import batch
from skyscout.sim.loop.batch import BatchFlight, batch_problem, run_batch
from skyscout.sim.plants.linear.plant import N_OUT, LinearPlantBatch

TIMINGS = ("wall_time_s", "realtime_factor", "plan_time_s", "replan_time_p50_s", "replan_time_max_s")
_MS = re.compile(r"\(\d+(\.\d+)? ms\)")  # a replan event's wall time
MAP1 = resources.scenario_dir() / "map1-heading0.yaml"
LINE = resources.scenario_dir() / "mission2-line-heading0.yaml"


def _assert_same_flight(alone, batched, what: str) -> None:
    """The batched flight is the single one: every trajectory column bit for bit, the events, and
    every metric but the timings (wall times, and a replan event's milliseconds)."""
    ta, tb = alone.trajectory, batched.trajectory
    assert list(ta.columns) == list(tb.columns), what
    assert len(ta) == len(tb), f"{what}: {len(ta)} rows alone, {len(tb)} in the batch"
    for c in ta.columns:
        diff = np.flatnonzero(ta[c].view(np.int64) != tb[c].view(np.int64))
        assert diff.size == 0, f"{what}: column {c} differs first at row {diff[:1]}"
    assert [(e.t_s, e.kind, _MS.sub("(ms)", e.text)) for e in ta.events] == \
           [(e.t_s, e.kind, _MS.sub("(ms)", e.text)) for e in tb.events], what
    ma = {k: v for k, v in alone.metrics.items() if k not in TIMINGS}
    mb = {k: v for k, v in batched.metrics.items() if k not in TIMINGS}
    assert repr(ma) == repr(mb), what


def _dispersed(n: int, seed: int, duration_s: float = 150.0) -> list[tuple]:
    """n runs of map I's mission 4 on the surrogate: mean wind 0..6.5 m/s from anywhere, light or
    moderate turbulence, a gust in some, fcc sensors in most, start offsets of +/-20 m and
    +/-30 deg; each (scenario, seed, plan) with its own plan."""
    rng = np.random.default_rng(seed)
    base = load_scenario(MAP1)
    out = []
    for k in range(n):
        gusts = [{"start_s": float(rng.uniform(5, 60)), "length_m": float(rng.uniform(20, 120)),
                  "amplitude_mps": float(rng.uniform(2, 5)), "from_deg": float(rng.uniform(0, 360))}] \
            if rng.random() < 0.4 else []
        sc = base.with_overrides({
            "plant": "linear", "duration_s": duration_s,
            "sensors": {"profile": "fcc" if rng.random() < 0.7 else "ideal"},
            "wind": {"speed_mps": float(rng.uniform(0.0, 6.5)), "from_deg": float(rng.uniform(0.0, 360.0)),
                     "turbulence": str(rng.choice(["light", "moderate"])), "gusts": gusts},
            "start": {"pos_ne_m": [100.0 + float(rng.uniform(-20, 20)), 100.0 + float(rng.uniform(-20, 20))],
                      "heading_deg": float(rng.uniform(-30, 30))}})
        out.append((sc, int(rng.integers(0, 2**31)), plan_scenario(sc)))
    return out


@pytest.mark.parametrize("n", [1, 2, 7])
def test_each_run_of_a_batch_is_its_single_flight_bit_for_bit(n):
    """GIVEN n seeded dispersed map-I runs (wind, turbulence, gusts, fcc or ideal sensors, start
    offsets) WHEN flown as one lockstep batch and each alone THEN every run is its single flight
    bit for bit: the plan's lines, arcs and the goal loiter, each step the compiled laws fly from
    arrays and each one gnc.fcc.step flies (the plan's end)."""
    runs = _dispersed(n, seed=100 + n)
    batched = fly_scenarios(runs, min_batch=1)
    for k, (sc, seed, plan) in enumerate(runs):
        _assert_same_flight(fly_scenario(sc, seed=seed, plan=plan), batched[k], f"run {k} of {n}")
    assert any(r.metrics["reached_goal"] for r in batched)  # the case flies the whole mission


def _early_exits() -> list[tuple]:
    """Flights that end early, each differently, and ones that fly on, for one batch:
    (scenario, seed, plan, the status it ends with)."""
    line = load_scenario(LINE).with_overrides({"plant": "linear", "sensors": {"profile": "fcc"},
                                               "wind": {"speed_mps": 3.0, "from_deg": 250, "turbulence": "light"}})
    map1 = load_scenario(MAP1).with_overrides({"plant": "linear", "wind": {"speed_mps": 4.0, "from_deg": 30}})
    cases = [
        # the line north runs into a circle zone: crash_obstacle at the first row inside
        (line.with_overrides({"map": {"no_fly": [{"circle": {"center_ne_m": [250, 0], "radius_m": 40}}]}}),
         "crash_obstacle"),
        # the line leaves the map by more than a loiter radius: left_extent
        (line.with_overrides({"map": {"extent_ne_m": [[-2000, -2000], [300, 2000]]}}), "left_extent"),
        # a 5 m/s cruise command, below the surrogate's stall speed: envelope
        (line.with_overrides({"mission": {"cruise_airspeed_mps": 5.0}}), "envelope"),
        # a long 9 m/s downdraft from 25 m up: crash_ground
        (line.with_overrides({"start": {"alt_m": 25}, "mission": {"target_height_m": 25},
                              "wind": {"turbulence": "none", "gusts": [{"start_s": 2, "length_m": 900,
                                                                         "amplitude_mps": 0.5,
                                                                         "vertical_mps": -9.0}]}}),
         "crash_ground"),
        # mission 4 with too little time to fly its plan: timeout
        (map1.with_overrides({"duration_s": 40}), "timeout"),
        # flies on: uplinks to loiter (mission 3), to manual (0) and to bank hold (1)
        (line.with_overrides({"duration_s": 60, "uplink": [{"t_s": 10.0, "fields": {"mission": 3, "loiter_r_m": 120}},
                                                            {"t_s": 30.0, "fields": {"mission": 0}},
                                                            {"t_s": 34.0, "fields": {"mission": 1}}]}), "ok"),
        (map1, "ok"),
    ]
    return [(sc, 7 + k, plan_scenario(sc) if sc.spec.goal is not None else None, status)
            for k, (sc, status) in enumerate(cases)]


def test_runs_that_end_early_leave_the_batch_and_the_others_fly_on_unchanged():
    """GIVEN one batch of flights ending crash_obstacle, left_extent, envelope, crash_ground and
    timeout at different times, beside flights that change mission by uplink (loiter, manual, bank
    hold) and one that flies its mission WHEN flown in lockstep THEN each ends as it does alone,
    bit for bit (cut at the same row, the same end event), and the flights still in the air after
    each exit are unchanged by it."""
    cases = _early_exits()
    batched = fly_scenarios([(sc, seed, plan) for sc, seed, plan, _ in cases], min_batch=1)
    for (sc, seed, plan, status), b in zip(cases, batched):
        alone = fly_scenario(sc, seed=seed, plan=plan)
        assert alone.metrics["status"] == status, f"the case meant to end {status} ended {alone.metrics['status']}"
        _assert_same_flight(alone, b, status)
    ends = [r.metrics["flight_time_s"] for r in batched if r.metrics["status"] not in ("ok", "timeout")]
    assert len(set(ends)) == len(ends) and max(ends) < 60.0  # four early ends, at four different times


def test_every_step_flown_by_the_fcc_step_itself_gives_the_same_flights(monkeypatch):
    """GIVEN no compiled laws for the batch (as without numba: gnc.fcc.step flies every step of
    every aircraft) WHEN dispersed runs fly in lockstep THEN each is still its single flight."""
    monkeypatch.setattr(batch, "_STEP_LAWS", None)
    runs = _dispersed(2, seed=5, duration_s=60.0)
    for (sc, seed, plan), b in zip(runs, fly_scenarios(runs, min_batch=1)):
        _assert_same_flight(fly_scenario(sc, seed=seed, plan=plan), b, "fcc.step only")


def test_the_compiled_runs_of_steps_fly_most_steps_and_change_no_bit(monkeypatch):
    """GIVEN the early-exit batch (zone entry, fence, stall, ground, timeout, uplinks, a plan and
    its goal loiter), dispersed runs, uplinks and ends between whole seconds WHEN flown with the
    surrogate's runs of plain steps in one compiled call (batch._plain_steps) THEN most steps fly
    there, and every flight is the one the step-by-step Python path flies (plain_stop made to
    stop at every step), bit for bit."""
    line = load_scenario(LINE).with_overrides({"plant": "linear"})
    odd = [line.with_overrides({"duration_s": 30, "uplink": [{"t_s": 12.37, "fields": {"mission": 3, "loiter_r_m": 90}},
                                                              {"t_s": 20.01, "fields": {"mission": 1}}]}),
           line.with_overrides({"duration_s": 30.1}), line.with_overrides({"duration_s": 17.33})]
    runs = [(sc, seed, plan) for sc, seed, plan, _ in _early_exits()] + _dispersed(3, seed=9, duration_s=60.0)
    runs += [(sc, 3, None) for sc in odd]  # uplinks and ends between the zone checks' whole seconds
    flown = []
    plain = batch._Batch.plain

    def counted(self, k, k_stop, act):
        out = plain(self, k, k_stop, act)
        flown.append(out[0] - k)
        return out

    monkeypatch.setattr(batch._Batch, "plain", counted)
    fused = fly_scenarios(runs, min_batch=1)
    steps = max(r.metrics["flight_time_s"] for r in fused) / 0.02
    assert sum(flown) > 0.9 * steps, (sum(flown), steps)
    monkeypatch.setattr(batch._Batch, "plain_stop", lambda self, k, act: k)
    for k, (a, b) in enumerate(zip(fly_scenarios(runs, min_batch=1), fused)):
        _assert_same_flight(a, b, f"run {k}")


def test_a_compiled_run_past_the_rows_kept_is_refused_not_flown(monkeypatch):
    """The compiled run checks no array bounds: a stop further than the rows the batch keeps
    between packings (a defect in plain_stop) raises before the kernel runs, instead of writing
    past them."""
    monkeypatch.setattr(batch._Batch, "plain_stop", lambda self, k, act: k + batch._CHUNK_ROWS)
    with pytest.raises(RuntimeError, match="would overrun"):
        fly_scenarios(_dispersed(2, seed=4, duration_s=10.0), min_batch=1)


def test_popup_threats_are_flown_alone():
    """GIVEN a surrogate flight with pop-up threats (its monitor replans in flight) THEN a batch
    refuses it with the reason, and fly_scenarios flies it alone, as fly_scenario does."""
    sc = load_scenario(resources.scenario_dir() / "map1-popup.yaml").with_overrides({"plant": "linear"})
    prep = prepare_flight(sc, seed=3)
    assert "pop-up threats" in batch_problem(prep.setup)
    with pytest.raises(ValueError, match="cannot batch this flight: pop-up threats"):
        run_batch(LinearPlantBatch(), [BatchFlight(prep.setup, prep.wind, prep.sensors)])
    runs = [(sc, 3, None)] + _dispersed(1, seed=9, duration_s=30.0)
    got = fly_scenarios(runs, min_batch=1)
    for (s, seed, plan), b in zip(runs, got):
        _assert_same_flight(fly_scenario(s, seed=seed, plan=plan), b, s.name)
    assert got[0].metrics["replan_count"] >= 1


def test_a_batch_needs_one_control_step():
    flights = []
    for dt in (0.02, 0.01):
        prep = prepare_flight(load_scenario(LINE).with_overrides({"plant": "linear", "duration_s": 1}), seed=1)
        flights.append(BatchFlight(dataclasses.replace(prep.setup, dt_s=dt), prep.wind, prep.sensors))
    with pytest.raises(ValueError, match="share one control step"):
        run_batch(LinearPlantBatch(), flights)
    assert run_batch(LinearPlantBatch(), []) == []


def test_the_fault_screen_flags_every_state_step_fault_would_end():
    """GIVEN seeded states and commands at and around every limit of step_fault (ground, roll,
    pitch, airspeed both ways, huge and non-finite values) WHEN screened THEN every one step_fault
    ends is flagged (the batch then asks step_fault itself): an unflagged aircraft is healthy."""
    rng = np.random.default_rng(11)
    env = Envelope(min_airspeed_mps=4.0, stall_airspeed_mps=7.6)
    ic = InitialCondition(pos_ne_m=(0.0, 0.0), alt_m=100.0, heading_rad=0.0, airspeed_mps=13.0, terrain_alt_m=4.0)
    n = 4000
    truth = np.zeros((n, N_OUT))
    truth[:, 2] = -rng.choice([100.0, 4.0, 4.0 + 1e-12, 3.9, 50.0], n)
    truth[:, 6] = rng.choice([0.1, env.max_roll_rad, np.nextafter(env.max_roll_rad, 9), -1.5, -env.max_roll_rad], n)
    truth[:, 7] = rng.choice([0.05, env.max_pitch_rad, np.nextafter(env.max_pitch_rad, 9), -1.2], n)
    v_bank = stall_speed_mps(7.6, 0.5)  # the stall speed in a 0.5 rad bank
    truth[:, 6] = np.where(rng.random(n) < 0.3, 0.5, truth[:, 6])
    truth[:, 15] = rng.choice([13.0, 7.6, np.nextafter(7.6, 0), 40.0, np.nextafter(40.0, 99), 3.0, 4.0,
                               np.nextafter(4.0, 0), v_bank, np.nextafter(v_bank, 0), 8.0], n)
    truth[:, 16:18] = rng.normal(0, 0.1, (n, 2))
    for col in rng.integers(0, 18, 200):
        truth[rng.integers(0, n), col] = rng.choice([np.nan, np.inf, -np.inf, 1e200, 1.7e308])
    cmd = rng.normal(0, 0.1, (n, 4))
    cmd[rng.integers(0, n, 50), rng.integers(0, 4, 50)] = np.nan
    flag = np.zeros(n, dtype=np.bool_)
    envelope = np.tile([env.max_roll_rad, env.max_pitch_rad, env.min_airspeed_mps, env.max_airspeed_mps,
                        env.stall_airspeed_mps], (n, 1))
    batch._suspects(np.arange(n, dtype=np.int64), truth, cmd, np.full(n, ic.terrain_alt_m), envelope, flag)
    ends = np.array([step_fault(SurfaceCmd(*cmd[i].tolist()), LinearPlantBatch.state(truth, i), ic, env) is not None
                     for i in range(n)])
    assert ends.any() and (~ends).any()
    assert not (ends & ~flag).any()


def test_tecs_runs_of_a_batch_are_their_single_flights_bit_for_bit():
    """GIVEN seeded dispersed map-I runs flown with the total-energy longitudinal law (autopilot.longitudinal
    tecs: its throttle and pitch laws read the climb rate and the accelerometer, which the batch hands the
    compiled laws from arrays) WHEN flown as one lockstep batch and each alone THEN every run is its single
    flight bit for bit (on the surrogate TECS is not the default, but a user may choose it)."""
    runs = [(sc.with_overrides({"autopilot": {"longitudinal": "tecs"}}), seed, plan)
            for sc, seed, plan in _dispersed(3, seed=316, duration_s=40.0)]
    batched = fly_scenarios(runs, min_batch=1)
    for k, (sc, seed, plan) in enumerate(runs):
        assert sc.spec.autopilot.longitudinal == "tecs"
        _assert_same_flight(fly_scenario(sc, seed=seed, plan=plan), batched[k], f"tecs run {k}")


# ----- the JSBSim plant in lockstep (sim.plants.jsbsim.batch) ----------------------------------------
@pytest.mark.jsbsim
def test_jsbsim_runs_of_a_batch_are_their_single_flights_bit_for_bit():
    """GIVEN seeded dispersed map-I runs on JSBSim (wind, light or moderate turbulence, gusts, fcc or
    ideal sensors, start offsets), one with JSBSim's own turbulence (wind.model jsbsim: its plant has
    its own seed), one in a steady wind, one a long 9 m/s downdraft puts on the ground and one that
    runs into a zone
    WHEN flown as one lockstep batch (one FDM each) and each alone THEN every run is its single flight
    bit for bit, the early ends included, and the others fly on unchanged."""
    runs = [(sc.with_overrides({"plant": "jsbsim"}), seed, plan)
            for sc, seed, plan in _dispersed(3, seed=412, duration_s=30.0)]
    builtin = runs[0][0].with_overrides({"wind": {"model": "jsbsim", "turbulence": "moderate"}})
    runs.append((builtin, 5, plan_scenario(builtin)))
    line = load_scenario(LINE).with_overrides({"plant": "jsbsim", "duration_s": 50.0, "sensors": {"profile": "fcc"},
                                               "wind": {"speed_mps": 3.0, "from_deg": 250, "turbulence": "light"}})
    gust = {"start_s": 2, "length_m": 900, "amplitude_mps": 0.5, "vertical_mps": -9.0}
    down = line.with_overrides({"start": {"alt_m": 25}, "mission": {"target_height_m": 25},
                                "wind": {"turbulence": "none", "gusts": [gust]}})
    zone = line.with_overrides({"map": {"no_fly": [{"circle": {"center_ne_m": [250, 0], "radius_m": 40}}]}})
    steady = line.with_overrides({"wind": {"turbulence": "none"}})  # alone, JSBSim is handed its wind once
    runs += [(steady, 8, None), (down, 6, None), (zone, 7, None)]
    batched = fly_scenarios(runs, min_batch=1)
    for k, (sc, seed, plan) in enumerate(runs):
        _assert_same_flight(fly_scenario(sc, seed=seed, plan=plan), batched[k], f"jsbsim run {k}")
    assert [r.metrics["status"] for r in batched[-2:]] == ["crash_ground", "crash_obstacle"]
    assert all(r.metrics["plant"] == "jsbsim" for r in batched)


@pytest.mark.jsbsim
@pytest.mark.parametrize("bad", ["command", "air"])
def test_a_jsbsim_batch_never_writes_a_non_finite_input_and_steps_the_others_as_alone(monkeypatch, bad):
    """GIVEN two JSBSim aircraft in a batch and the same second one alone WHEN the first is handed a NaN
    aileron command (or a NaN air sample) THEN nothing reaches its FDM, its row is NaN with the time
    one step on, bit for bit (JsbsimPlant.step's NaN state: step_fault ends the run nonfinite), and the
    other's row is its single plant's state bit for bit."""
    from skyscout.sim.core.plant import AirSample, state_row
    from skyscout.sim.plants.jsbsim.batch import JsbsimPlantBatch
    from skyscout.sim.plants.jsbsim.plant import JsbsimPlant

    ic = load_scenario(MAP1).initial_condition()
    pb = JsbsimPlantBatch([JsbsimPlant(), JsbsimPlant()])
    rows = pb.reset([ic, ic])
    alone = JsbsimPlant()
    assert np.array_equal(rows[1], state_row(alone.reset(ic)))
    trim = alone.trim_cmd()
    cmd = np.array([[trim.aileron_rad, trim.elevator_rad, trim.rudder_rad, trim.throttle_norm]] * 2)
    air, omega = np.array([[1.0, -2.0, 0.3], [1.0, -2.0, 0.3]]), np.zeros((2, 3))
    first = pb.aircraft(0)
    for k in range(21):
        c, a = cmd.copy(), air.copy()
        if k == 20:
            if bad == "command":
                c[0, 0] = np.nan
            else:
                a[0, 1] = np.nan
            writes = []
            monkeypatch.setattr(first, "_advance", lambda *x: writes.append(x))
            monkeypatch.setattr(first, "_write_air", lambda *x: writes.append(x))
        t_before = rows[0, -1]
        rows = pb.step(c, a, omega, 0.02, out=rows)
        s = alone.step(trim, AirSample(air[1].copy(), omega[1].copy()), 0.02)
        assert np.array_equal(rows[1], state_row(s))
        if k < 20:
            assert np.array_equal(rows[0], rows[1])  # the same trim, air and commands: the same FDM numbers
    assert writes == []
    assert np.isnan(rows[0, :-1]).all() and rows[0, -1] == t_before + 0.02
    assert step_fault(SurfaceCmd(*c[0]), pb.state(rows, 0), ic) == "nonfinite"
    with pytest.raises(ValueError, match="not a multiple"):
        pb.step(cmd, air, omega, 0.013, out=rows)
