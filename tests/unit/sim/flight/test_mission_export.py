"""The plan exported for other autopilots: MAVLink QGC WPL 110 read back by pymavlink's own
waypoint loader, and QGroundControl's .plan checked field by field; every waypoint lies on the
planned path, arcs are broken finely enough for an L1 controller, the mission ends in the goal
loiter of mission 4, and the zones become the geofence."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from skyscout.gnc.frames import ZeroLlh, llh_to_ned
from skyscout.planner.kernels import distance_to_path
from skyscout.sim.cli.main import main
from skyscout.sim.config.scenario import load_scenario
from skyscout.sim.core import resources
from skyscout.sim.flight import mission_export as mx
from skyscout.sim.flight.planning import plan_scenario

mavwp = pytest.importorskip("pymavlink.mavwp")


@pytest.fixture(scope="module")
def map2():
    sc = load_scenario(resources.scenario_dir() / "map2-heading30.yaml")
    return sc, plan_scenario(sc)


def _zero(sc) -> ZeroLlh:
    return ZeroLlh(sc.spec.origin.lat_deg, sc.spec.origin.lon_deg, sc.spec.origin.alt_m)


def test_wpl_reads_back_in_pymavlink_on_the_planned_path(map2, tmp_path):
    sc, plan = map2
    path = tmp_path / "m.waypoints"
    mx.write_wpl(path, sc, plan)
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(path)) == loader.count() == len(mx.mission_items(sc, plan)) + 1
    home = loader.wp(0)
    assert (home.x, home.y, home.z) == pytest.approx((sc.spec.origin.lat_deg, sc.spec.origin.lon_deg,
                                                       sc.spec.origin.alt_m))
    wps = [loader.wp(i) for i in range(1, loader.count())]
    assert all(w.frame == mx.MAV_FRAME_GLOBAL_RELATIVE_ALT for w in wps)
    assert [w.command for w in wps[:-1]] == [mx.MAV_CMD_NAV_WAYPOINT] * (len(wps) - 1)
    ne = np.array([llh_to_ned(w.x, w.y, 0.0, _zero(sc))[:2] for w in wps[:-1]])
    # 8 decimals of a degree are ~1 mm; the points themselves lie exactly on lines and arcs
    assert distance_to_path(plan.segments, ne).max() < 5e-3
    assert np.linalg.norm(ne[-1] - plan.segments[-1].end_ne_m) < 5e-3
    assert all(w.z == pytest.approx(sc.onboard_config().target_height_m) for w in wps)
    loiter = wps[-1]
    assert loiter.command == mx.MAV_CMD_NAV_LOITER_UNLIM
    assert abs(loiter.param3) == pytest.approx(abs(sc.onboard_config().loiter_r_m))


def test_arcs_are_broken_into_short_chords(map2):
    sc, plan = map2
    pts = [np.asarray(plan.segments[0].start_ne_m)] + [np.array(p) for p in mx._points_ne(plan.segments)]
    for sg in plan.segments:
        if sg.kind != "arc":
            continue
        r = abs(sg.radius_m)
        inside = [p for p in pts if abs(np.linalg.norm(p - sg.center_ne_m) - r) < 1e-6]
        gaps = [np.linalg.norm(b - a) for a, b in zip(inside, inside[1:])]
        # a chord of 15 deg of turn: 2 R sin(7.5 deg); its sagitta R (1 - cos 7.5 deg) is 0.5 m at 60 m
        assert max(gaps) <= 2 * r * math.sin(mx.ARC_STEP_RAD / 2) + 1e-6


def test_qgc_plan_has_the_fields_qgroundcontrol_reads(map2, tmp_path):
    sc, plan = map2
    path = tmp_path / "m.plan"
    mx.write_qgc_plan(path, sc, plan)
    doc = json.loads(path.read_text())
    assert doc["fileType"] == "Plan" and doc["version"] == 1
    mission = doc["mission"]
    assert mission["version"] == 2 and mission["vehicleType"] == mx.QGC_VEHICLE_FIXED_WING
    assert len(mission["plannedHomePosition"]) == 3 and mission["cruiseSpeed"] > 0
    for k, item in enumerate(mission["items"], start=1):
        assert item["type"] == "SimpleItem" and item["doJumpId"] == k and item["autoContinue"] is True
        assert item["frame"] == mx.MAV_FRAME_GLOBAL_RELATIVE_ALT and len(item["params"]) == 7
        assert item["params"][6] == item["Altitude"]
    fence = doc["geoFence"]
    assert fence["version"] == 2 and doc["rallyPoints"] == {"points": [], "version": 2}
    inclusion = [p for p in fence["polygons"] if p["inclusion"]]
    exclusion = [p for p in fence["polygons"] if not p["inclusion"]] + fence["circles"]
    assert len(inclusion) == 1 and len(inclusion[0]["polygon"]) == 4
    assert len(exclusion) == len(sc.world().zones)
    assert all(not c["inclusion"] and c["circle"]["radius"] > 0 for c in fence["circles"])


def test_plan_command_writes_both_and_nothing_without_a_path(tmp_path, capsys):
    assert main(["plan", "map2-heading30", "--qgc", str(tmp_path / "a.plan"), "--wpl", str(tmp_path / "a.wp")]) == 0
    assert (tmp_path / "a.plan").is_file() and (tmp_path / "a.wp").read_text().startswith("QGC WPL 110\n")
    no_path = type("NoPath", (), {"status": "no_path", "segments": ()})()
    with pytest.raises(ValueError, match="no plan to export"):
        mx.mission_items(load_scenario(resources.scenario_dir() / "map2-heading30.yaml"), no_path)


def test_plan_documents_give_every_waypoint_its_geography(tmp_path):
    # GIVEN map II with its origin 250 m above MSL and a target height of 80 m
    sc = load_scenario(resources.scenario_dir() / "map2-heading30.yaml").with_overrides(
        {"origin": {"alt_m": 250.0}, "mission": {"target_height_m": 80.0}})
    plan = plan_scenario(sc)
    doc = mx.plan_document(sc, plan)
    assert doc["segments"] == plan.to_document()["segments"] and len(doc["waypoints"]) == len(plan.waypoints)
    for wp, w in zip(doc["waypoints"], plan.waypoints):
        # THEN each converts back to its own north/east (the zero LLH of the scenario) at 250 + 80 m
        assert {"lat_deg", "lon_deg", "alt_msl_m"} <= set(wp) and wp["alt_msl_m"] == pytest.approx(330.0)
        n, e, d = llh_to_ned(wp["lat_deg"], wp["lon_deg"], wp["alt_msl_m"], _zero(sc))
        np.testing.assert_allclose((n, e, d), (*w.pos_ne_m, -80.0), atol=1e-6)
    # AND `plan --json` writes that document
    assert main(["plan", "map2-heading30", "--json", str(tmp_path / "p.json")]) == 0
    shipped = load_scenario(resources.scenario_dir() / "map2-heading30.yaml")
    want = json.loads(json.dumps(mx.plan_document(shipped, plan_scenario(shipped))["waypoints"]))
    assert json.loads((tmp_path / "p.json").read_text())["waypoints"] == want
