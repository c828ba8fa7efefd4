"""The closed loop's no-fly zone check: every row is checked, the run ends at the first row inside a
zone, and the Lipschitz shortcut finds exactly what the exact check finds."""

from __future__ import annotations

import numpy as np
import pytest

from skyscout.gnc.autopilot import AutopilotGains
from skyscout.gnc.fcc import FccOutput
from skyscout.gnc.guidance import GuidanceParams
from skyscout.gnc.missions import OnboardConfig
from skyscout.gnc.state import AircraftState, SurfaceCmd
from skyscout.planner.map import CircleZone, Inflated, NoFlyMap, PolygonZone
from skyscout.planner.path import PlannerParams
from skyscout.sim.core.plant import STATUS_CRASH_OBSTACLE, STATUS_LEFT_EXTENT, STATUS_OK, AirSample, InitialCondition
from skyscout.sim.core.trajectory import COLUMNS, TrajectoryRow
from skyscout.sim.environment.sensors import SensorParams, SensorSuite
from skyscout.sim.environment.wind import WindField, WindParams
from skyscout.sim.loop.closed_loop import CONTROL_DT_S, FlightSetup, _row, _ZoneCheck, run
from skyscout.sim.loop.threats import Threat, ThreatSetup


def _world() -> NoFlyMap:
    square = PolygonZone(np.array([[200.0, 200.0], [200.0, 300.0], [300.0, 300.0], [300.0, 200.0]]))
    return NoFlyMap(np.array([[-1000.0, -1000.0], [1000.0, 1000.0]]),
                    (square, CircleZone(np.array([-250.0, 100.0]), 60.0)))


_REST = TrajectoryRow(*([0.0] * len(COLUMNS)))


def _state(seed: float) -> AircraftState:
    """A state whose every value is distinct (seed + a different offset each)."""
    v = [seed + 0.01 * i for i in range(12)]
    return AircraftState(seed, np.array(v[0:3]), np.array(v[3:6]), np.array(v[6:9]), np.array(v[9:12]),
                         seed + 0.5, seed + 0.6, seed + 0.7)


@pytest.mark.parametrize("ideal", [True, False])
def test_a_trajectory_row_holds_each_value_under_its_column_name(ideal):
    """GIVEN a truth state, a navigation estimate (the truth itself with ideal sensors), commands,
    FCC outputs and air that all differ WHEN the loop makes a row THEN each column holds its own
    value: the row is filled by position, this checks the positions by name."""
    truth, nav = _state(1.0), _state(2.0)
    nav = truth if ideal else nav
    cmd = SurfaceCmd(0.11, 0.12, 0.13, 0.14)
    out = FccOutput(4, 0.21, 0.22, 0.23, 13.5, 0.25, 31.0, 32.0, 0.33, 7, False)
    air = AirSample(np.array([4.1, 4.2, 4.3]))
    row = _row(0.5, truth, cmd, out, air, nav, OnboardConfig(target_height_m=123.0), 3)
    assert type(row) is TrajectoryRow and row._fields == COLUMNS
    tp, tv, te, tw = truth.pos_ned_m, truth.vel_ned_mps, truth.euler_rad, truth.omega_frd_radps
    want = dict(t_s=0.5, pos_n_m=tp[0], pos_e_m=tp[1], alt_m=-tp[2], roll_rad=te[0], pitch_rad=te[1], heading_rad=te[2],
                airspeed_mps=truth.airspeed_mps, vel_n_mps=tv[0], vel_e_mps=tv[1], vel_d_mps=tv[2],
                alpha_rad=truth.alpha_rad, beta_rad=truth.beta_rad, p_radps=tw[0], q_radps=tw[1], r_radps=tw[2],
                aileron_rad=0.11, elevator_rad=0.12, rudder_rad=0.13, throttle_norm=0.14, roll_cmd_rad=0.21,
                pitch_cmd_rad=0.22, gamma_cmd_rad=0.23, airspeed_cmd_mps=13.5, alt_cmd_m=123.0, target_n_m=31.0,
                target_e_m=32.0, xte_m=0.33, segment_index=7, mission=4, plan_id=3, wind_n_mps=4.1, wind_e_mps=4.2,
                wind_d_mps=4.3)
    np_, ne, nw = nav.pos_ned_m, nav.euler_rad, nav.omega_frd_radps
    want.update(nav_pos_n_m=np_[0], nav_pos_e_m=np_[1], nav_alt_m=-np_[2], nav_roll_rad=ne[0], nav_pitch_rad=ne[1],
                nav_heading_rad=ne[2], nav_airspeed_mps=nav.airspeed_mps, nav_alpha_rad=nav.alpha_rad,
                nav_beta_rad=nav.beta_rad, nav_p_radps=nw[0], nav_q_radps=nw[1], nav_r_radps=nw[2])
    assert set(want) == set(COLUMNS)
    for name, value in want.items():
        assert getattr(row, name) == value, name
    assert _row(0.5, truth, cmd, out._replace(loiter=True), air, nav, OnboardConfig(), 0).segment_index == -1


def test_zone_check_finds_the_first_entry_of_every_block_as_the_exact_check_does():
    """GIVEN seeded wandering 13 m/s tracks in 50-row blocks, some crossing the square or the
    circle WHEN each block is checked THEN the first row inside equals the exact clearance's
    answer block by block, and the shortcut skipped most blocks far from the zones."""
    world = _world()
    exact = Inflated.build(world, 0.0)
    rng = np.random.default_rng(7)
    skipped = blocks = hits = 0
    for _ in range(20):
        zc = _ZoneCheck()
        pos = rng.uniform(-600.0, 600.0, 2)
        heading = rng.uniform(-np.pi, np.pi)
        for _ in range(30):
            rows = []
            for _ in range(50):
                heading += rng.normal(0.0, 0.05)
                pos = pos + 0.26 * np.array([np.cos(heading), np.sin(heading)])  # 13 m/s x 20 ms
                rows.append(_REST._replace(pos_n_m=float(pos[0]), pos_e_m=float(pos[1])))
            inside = exact.signed_clearance(np.array([(r.pos_n_m, r.pos_e_m) for r in rows])) < 0.0
            want = int(np.argmax(inside)) if inside.any() else None
            ref_before = zc._ref.copy()
            got = zc.first_entry(world, None, rows)
            assert got == want
            blocks += 1
            hits += want is not None
            skipped += got is None and ref_before[3] != 0.0 and np.array_equal(zc._ref, ref_before)
    assert hits > 0  # the tracks do enter zones
    assert skipped > blocks // 2  # and the shortcut is taken far from them


class _StraightNorth:
    """A stand-in plant: flies north at 13 m/s at 100 m whatever it is commanded."""

    name = "straight"

    def reset(self, ic: InitialCondition) -> AircraftState:
        self._t = 0.0
        return self._state()

    def trim_cmd(self) -> SurfaceCmd:
        return SurfaceCmd(0.0, 0.0, 0.0, 0.5)

    def step(self, cmd, air, dt_s: float) -> AircraftState:
        self._t += dt_s
        return self._state()

    def _state(self) -> AircraftState:
        t = self._t
        return AircraftState(t, np.array([13.0 * t, 0.0, -100.0]), np.array([13.0, 0.0, 0.0]), np.zeros(3),
                             np.zeros(3), 13.0)


def _strip_world(n0_m: float, n1_m: float) -> NoFlyMap:
    strip = PolygonZone(np.array([[n0_m, -50.0], [n0_m, 50.0], [n1_m, 50.0], [n1_m, -50.0]]))
    return NoFlyMap(np.array([[-1000.0, -1000.0], [1000.0, 1000.0]]), (strip,))


@pytest.mark.parametrize("n0_m", [20.0, 50.0, 123.0, 128.0])
def test_a_zone_crossed_anywhere_in_the_flight_ends_it_at_the_first_row_inside(n0_m):
    """Regression: rows after the last whole second were not checked (the tail check covered
    len(rows) % 50 rows, one when the flight is a whole number of seconds), so a zone crossed in
    the last second went unseen. GIVEN a 10 s flight north at 13 m/s through a 2 m strip
    starting at n0_m THEN the run ends crash_obstacle at the first row inside it."""
    setup = FlightSetup(ic=InitialCondition((0.0, 0.0), 100.0, 0.0, 13.0), onboard=OnboardConfig(mission=0),
                        gains=AutopilotGains(), guidance=GuidanceParams(), segments=(), duration_s=10.0,
                        world=_strip_world(n0_m, n0_m + 2.0))
    out = run(_StraightNorth(), setup, WindField(WindParams(), np.random.default_rng(0), CONTROL_DT_S),
              SensorSuite(SensorParams.ideal(), np.random.default_rng(1), CONTROL_DT_S))
    n = out.trajectory["pos_n_m"]
    assert out.status == STATUS_CRASH_OBSTACLE
    assert n[-1] > n0_m and n[-2] <= n0_m  # cut at the first row inside, nothing after it
    assert out.trajectory.events[-1].kind == "status"


def test_a_clear_flight_keeps_every_row():
    setup = FlightSetup(ic=InitialCondition((0.0, 0.0), 100.0, 0.0, 13.0), onboard=OnboardConfig(mission=0),
                        gains=AutopilotGains(), guidance=GuidanceParams(), segments=(), duration_s=10.0,
                        world=_strip_world(500.0, 502.0))
    out = run(_StraightNorth(), setup, WindField(WindParams(), np.random.default_rng(0), CONTROL_DT_S),
              SensorSuite(SensorParams.ideal(), np.random.default_rng(1), CONTROL_DT_S))
    assert out.status == STATUS_OK and len(out.trajectory) == 501
    np.testing.assert_array_equal(out.trajectory["t_s"], np.arange(501) * CONTROL_DT_S)


def _popup_flight(strips: list[tuple[float, float]], appear_s: float):
    """A 15 s flight north at 13 m/s over no static zones, with each strip (n0, n1) [m] popping up at appear_s."""
    empty = NoFlyMap(np.array([[-1000.0, -1000.0], [1000.0, 1000.0]]), ())
    threats = tuple(Threat(f"strip{i}", _strip_world(n0, n1).zones[0], None, appear_s=appear_s)
                    for i, (n0, n1) in enumerate(strips))
    setup = FlightSetup(ic=InitialCondition((0.0, 0.0), 100.0, 0.0, 13.0), onboard=OnboardConfig(mission=0),
                        gains=AutopilotGains(), guidance=GuidanceParams(), segments=(), duration_s=15.0,
                        world=empty, threats=ThreatSetup(threats, empty, np.array([900.0, 0.0]), None,
                                                         PlannerParams()))
    out = run(_StraightNorth(), setup, WindField(WindParams(), np.random.default_rng(0), CONTROL_DT_S),
              SensorSuite(SensorParams.ideal(), np.random.default_rng(1), CONTROL_DT_S))
    return out, out.monitor.metrics(out.trajectory)


def test_a_zone_popping_up_behind_the_aircraft_is_not_a_crash():
    """Regression (issue 18): the rows since the last whole second were all tested against the zones
    known at the check, so a zone appearing at 9.9 s over positions flown at 9.08-9.69 s ended the
    flight crash_obstacle at 9.08 s with threats_entered 0. GIVEN a strip the aircraft left before
    it appeared THEN the flight ends ok, every row kept, and no threat was entered."""
    out, m = _popup_flight([(118.0, 126.0)], appear_s=9.9)
    assert out.monitor.known and out.monitor.known[0][0] == pytest.approx(9.9)
    assert out.status == STATUS_OK and len(out.trajectory) == 751
    assert m["threats_entered"] == 0 and m["threat_min_clearance_m"] > 0.0


def test_a_popped_up_zone_entered_after_it_appeared_is_still_a_crash():
    """GIVEN the strip behind the aircraft and a second one ahead of it, both appearing at 9.9 s
    THEN the flight ends crash_obstacle at the first row inside the one ahead (entered at 10.77 s,
    n = 140 m), and the metrics agree: one threat entered."""
    out, m = _popup_flight([(118.0, 126.0), (140.0, 142.0)], appear_s=9.9)
    n = out.trajectory["pos_n_m"]
    assert out.status == STATUS_CRASH_OBSTACLE
    assert n[-1] > 140.0 and n[-2] <= 140.0
    assert m["threats_entered"] == 1 and m["threat_min_clearance_m"] < 0.0


@pytest.mark.parametrize("loiter_r_m", [80.0, -150.0])
def test_leaving_the_extent_by_more_than_a_loiter_radius_ends_the_flight_left_extent(loiter_r_m):
    """Issue 18: a flight that left the map by kilometres ended ok. GIVEN a 20 s flight north at
    13 m/s on a map whose extent ends at n = 100 m THEN the run ends left_extent at the first row
    more than one loiter radius beyond it (n > 100 + |R|), every row before it kept, and the end
    is an event; within that tolerance the flight goes on."""
    setup = FlightSetup(ic=InitialCondition((0.0, 0.0), 100.0, 0.0, 13.0),
                        onboard=OnboardConfig(mission=0, loiter_r_m=loiter_r_m), gains=AutopilotGains(),
                        guidance=GuidanceParams(), segments=(), duration_s=20.0,
                        world=NoFlyMap(np.array([[-1000.0, -1000.0], [100.0, 1000.0]]), ()))
    out = run(_StraightNorth(), setup, WindField(WindParams(), np.random.default_rng(0), CONTROL_DT_S),
              SensorSuite(SensorParams.ideal(), np.random.default_rng(1), CONTROL_DT_S))
    n = out.trajectory["pos_n_m"]
    assert out.status == STATUS_LEFT_EXTENT
    assert n[-1] > 100.0 + abs(loiter_r_m) and n[-2] <= 100.0 + abs(loiter_r_m)
    np.testing.assert_array_equal(out.trajectory["t_s"], np.arange(len(n)) * CONTROL_DT_S)
    assert out.trajectory.events[-1].kind == "status" and "left_extent" in out.trajectory.events[-1].text


@pytest.mark.parametrize("strip_n0_m, loiter_r_m, status", [(152.5, 5.0, STATUS_CRASH_OBSTACLE),
                                                             (153.0, 2.0, STATUS_LEFT_EXTENT)])
def test_a_zone_and_the_extent_in_one_block_end_the_flight_at_whichever_comes_first(strip_n0_m, loiter_r_m, status):
    """A 2 m strip from strip_n0_m and the extent (n <= 150 m) fence at 150 + |R|, both crossed within
    the same one-second check block (11-12 s): the flight ends at the first of the two, with its status."""
    setup = FlightSetup(ic=InitialCondition((0.0, 0.0), 100.0, 0.0, 13.0),
                        onboard=OnboardConfig(mission=0, loiter_r_m=loiter_r_m), gains=AutopilotGains(),
                        guidance=GuidanceParams(), segments=(), duration_s=20.0,
                        world=NoFlyMap(np.array([[-1000.0, -1000.0], [150.0, 1000.0]]),
                                       _strip_world(strip_n0_m, strip_n0_m + 2.0).zones))
    out = run(_StraightNorth(), setup, WindField(WindParams(), np.random.default_rng(0), CONTROL_DT_S),
              SensorSuite(SensorParams.ideal(), np.random.default_rng(1), CONTROL_DT_S))
    first_n_m = min(strip_n0_m, 150.0 + loiter_r_m)
    n = out.trajectory["pos_n_m"]
    assert out.status == status and n[-1] > first_n_m and n[-2] <= first_n_m


_FIRST_FLIGHT_GC = """
import gc, sys, time
from skyscout.sim.config.scenario import load_scenario
from skyscout.sim.flight import fly
from skyscout.sim.loop import closed_loop
if sys.argv[2] == "unsettled":
    closed_loop.settle_heap = lambda: None  # the defect: no collection before the clock
full, window = [], []
gc.callbacks.append(lambda phase, info: full.append(time.perf_counter())
                    if phase == "start" and info["generation"] == 2 else None)
finish = closed_loop._RowLog.finish
def timed_finish(self, *a, **k):
    window.append(time.perf_counter())
    return finish(self, *a, **k)
closed_loop._RowLog.finish = timed_finish
sc = load_scenario(sys.argv[1]).with_overrides({"plant": "jsbsim", "duration_s": 60.0})
r = fly.fly_scenario(sc, seed=0)
start = window[0] - r.metrics["flight_time_s"] / r.metrics["realtime_factor"]  # the clock started by then
print(sum(start <= t <= window[0] for t in full))
"""


@pytest.mark.jsbsim
@pytest.mark.parametrize("heap, want", [("settled", 0), ("unsettled", None)])
def test_no_full_garbage_collection_runs_inside_a_first_flights_clock(heap, want):
    """GIVEN a fresh interpreter that imported everything a JSBSim flight needs WHEN its first flight
    flies THEN no full (generation 2) garbage collection starts inside the flight's clock (after the
    imports the first one traversed every imported object: 46 ms of a 0.55 s JSBSim flight); without
    the collection before the clock (settle_heap), one does."""
    import subprocess

    from skyscout.sim.core.processes import python_child_argv
    from skyscout.sim.core.resources import shipped_scenarios

    path = next(p for p in shipped_scenarios() if p.name == "map1-heading0.yaml")
    out = subprocess.run(python_child_argv(_FIRST_FLIGHT_GC, str(path), heap), capture_output=True, text=True,
                         check=True)
    n = int(out.stdout.strip().splitlines()[-1])
    assert n == want if want is not None else n >= 1, out.stdout
