"""skyscout.sim.loop.threats: when pop-up zones become known, where on-path zones are placed, what the monitor
hands the loop, the metrics it reports, and the scenario's threats section (bad-input corpus)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from skyscout.gnc.state import AircraftState
from skyscout.planner.astar import plan
from skyscout.planner.kernels import distance_to_path
from skyscout.planner.map import CircleZone, NoFlyMap, PolygonZone
from skyscout.planner.path import PlannerParams, Pose2D
from skyscout.planner.replan import ReplanParams, along_segment_m
from skyscout.sim.config.scenario import SCENARIO_DIR, load_scenario, scenario_from_dict
from skyscout.sim.config.yamlio import InputError
from skyscout.sim.loop.threats import OnPath, Threat, ThreatSetup

EXTENT = np.array([[0.0, 0.0], [1000.0, 1000.0]])
GOAL = np.array([900.0, 900.0])


@pytest.fixture(scope="module")
def base():
    world = NoFlyMap(EXTENT, (PolygonZone(np.array([[300.0, 200.0], [300.0, 400.0], [500.0, 400.0], [500.0, 200.0]])),))
    res = plan(world, Pose2D(np.array([100.0, 100.0]), 0.0), GOAL, None, PlannerParams())
    assert res.status == "ok"
    return world, res


def _nav(segs, s_m, t_s=0.0):
    """(seg_index, nav state) of an aircraft at s_m [m] along segs, flying along them at 13 m/s."""
    for k, sg in enumerate(segs):
        if s_m <= sg.length_m:
            p, h = sg.point_at(s_m)
            nav = AircraftState(t_s, np.array([p[0], p[1], -100.0]),
                                np.array([13 * math.cos(h), 13 * math.sin(h), 0.0]), np.array([0.0, 0.0, h]),
                                np.zeros(3), 13.0)
            return k, nav
        s_m -= sg.length_m
    raise ValueError


def _fly(monitor, segs, t0, t1, s0):
    """Step the monitor at 50 Hz while the aircraft moves along the plan it hands back."""
    events, s_along = [], s0
    for t in np.arange(t0, t1, 0.02):
        k, nav = _nav(segs, s_along, t)
        new = monitor.step(float(t), nav, k, segs, events)
        if new is not segs:
            # the new plan starts at the current segment's start: the along-track origin moves
            s_along = along_segment_m(new[0], nav.pos_ned_m[:2])
            segs = new
        s_along += 13.0 * 0.02
    return segs, events


def test_a_timed_zone_is_unknown_before_its_time_and_replanned_around_at_it(base):
    world, res = base
    th = Threat("sam", CircleZone(np.array([400.0, 600.0]), 40.0), None, appear_s=2.0)
    mon = ThreatSetup((th,), world, GOAL, None, PlannerParams(), ReplanParams(budget_s=2.0)).start(res.segments)
    segs, events = _fly(mon, res.segments, 0.0, 1.98, 200.0)
    assert segs is res.segments and not events and len(mon.known_world().zones) == 1
    segs, events = _fly(mon, segs, 2.0, 2.1, 200.0 + 13 * 2.0)
    assert [e.kind for e in events] == ["threat", "replan"]
    assert events[0].t_s == pytest.approx(2.0)
    assert len(mon.known_world().zones) == 2 and len(mon.decisions) == 1


def test_a_zone_with_a_detection_range_becomes_known_within_it(base):
    world, res = base
    # a zone on the plan, 400 m ahead of the aircraft
    k, nav = _nav(res.segments, 500.0)
    center = nav.pos_ned_m[:2].copy()
    th = Threat("uncertain", CircleZone(center, 30.0), None, detect_range_m=150.0)
    mon = ThreatSetup((th,), world, GOAL, None, PlannerParams(), ReplanParams(budget_s=2.0)).start(res.segments)
    segs, events = _fly(mon, res.segments, 0.0, 28.0, 100.0)
    learnt = [e for e in events if e.kind == "threat"]
    assert len(learnt) == 1
    t_known = mon.known[0][0]
    _, nav_then = _nav(res.segments, 100.0 + 13.0 * t_known)
    d = float(np.hypot(*(nav_then.pos_ned_m[:2] - center))) - 30.0
    # known within the range, at most one 10 Hz detection period (1.3 m) late
    assert 150.0 - 13.0 * 0.1 - 1e-6 <= d <= 150.0
    assert segs is not res.segments


def test_an_on_path_zone_is_centred_on_the_plan_ahead_of_the_aircraft(base):
    world, res = base
    th = Threat("popup", None, OnPath(ahead_m=250.0, radius_m=40.0, lateral_m=0.0), appear_s=1.0)
    mon = ThreatSetup((th,), world, GOAL, None, PlannerParams(), ReplanParams(budget_s=2.0)).start(res.segments)
    _fly(mon, res.segments, 0.0, 1.02, 150.0)
    zone = mon.known[0][2]
    assert distance_to_path(res.segments, zone.center_ne_m[None])[0] < 1e-6  # on the plan
    _, ahead = _nav(res.segments, 150.0 + 13.0 * 1.0 + 250.0)
    np.testing.assert_allclose(zone.center_ne_m, ahead.pos_ned_m[:2], atol=1e-6)


def test_an_on_path_zone_beyond_the_end_of_the_plan_is_not_placed(base):
    world, res = base
    th = Threat("late", None, OnPath(ahead_m=5000.0, radius_m=40.0), appear_s=0.0)
    mon = ThreatSetup((th,), world, GOAL, None, PlannerParams(), ReplanParams()).start(res.segments)
    segs, events = _fly(mon, res.segments, 0.0, 0.1, 100.0)
    assert segs is res.segments and not mon.known
    assert events and "not placed" in events[0].text


def test_a_failed_replan_is_retried_and_a_loiter_is_flown_meanwhile(base):
    world, res = base
    # the goal swallowed: no plan can exist, the monitor loiters and retries every retry_s
    th = Threat("goal-zone", CircleZone(GOAL - 30.0, 60.0), None, appear_s=0.5)
    rp = ReplanParams(budget_s=0.5, retry_s=1.0)
    mon = ThreatSetup((th,), world, GOAL, None, PlannerParams(), rp).start(res.segments)
    _fly(mon, res.segments, 0.0, 3.0, 200.0)
    acts = [d.action for _, d in mon.decisions]
    times = [t for t, _ in mon.decisions]
    assert acts[0] == "loiter" and len(acts) == 3
    np.testing.assert_allclose(np.diff(times), 1.0, atol=0.021)  # one 50 Hz step of rounding


# ---- scenario section ---------------------------------------------------------------------------
def _popup_data():
    from skyscout.sim.config.yamlio import load_yaml

    return load_yaml(SCENARIO_DIR / "map1-popup.yaml").data


def test_shipped_popup_scenario_builds_its_threat_setup():
    sc = load_scenario(SCENARIO_DIR / "map1-popup.yaml")
    ts = sc.threat_setup()
    assert len(ts.threats) == 1 and ts.threats[0].on_path.ahead_m == 250.0
    assert ts.replan_params.budget_s == 0.1


@pytest.mark.parametrize("zone, why", [
    ({"appear_s": 3}, "exactly one of"),
    ({"circle": {"center_ne_m": [500, 500], "radius_m": 30}, "on_path": {"ahead_m": 100, "radius_m": 20}},
     "exactly one of"),
    ({"on_path": {"ahead_m": -5, "radius_m": 20}}, "greater than 0"),
    ({"circle": {"center_ne_m": [500, 500], "radius_m": 30}, "appear_s": -1}, "greater than or equal to 0"),
    ({"circle": {"center_ne_m": [500, 500], "radius_m": 30}, "detect_range_m": 0}, "greater than 0"),
    ({"circle": {"center_ne_m": [500, 500], "radius_m": 30}, "apear_s": 3}, "unknown key"),
    ({"polygon_ne_m": [[0, 0], [100, 100], [0, 100], [100, 0]]}, "self-intersecting"),
    ({"circle": {"center_ne_m": [5000, 500], "radius_m": 30}}, "outside the map extent"),
])
def test_bad_threat_zones_are_reported_with_their_key_path(zone, why):
    data = _popup_data()
    data["threats"]["zones"] = [zone]
    with pytest.raises(InputError) as exc:
        scenario_from_dict(data, "popup.yaml")
    text = "\n".join(f"{p.path}: {p.reason}" for p in exc.value.problems)
    assert why in text and "threats.zones[0]" in text.replace(".zones.0", ".zones[0]"), text
