"""A plan as a mission for other autopilots: QGroundControl's .plan JSON and MAVLink's QGC WPL 110;
and the plan document with the geography of its waypoints.

The same flight as skyscout's mission 4, for ArduPilot or PX4 SITL and QGroundControl: a waypoint
at every joint of the plan, arcs broken into waypoints at most ARC_STEP_RAD of turn apart (a
fixed-wing L1 controller flies the polygon as the arc within a few metres), then an unlimited
loiter at the goal on mission 4's loiter circle. No-fly zones go into the .plan's geofence as
exclusion polygons and circles, the map extent as the inclusion polygon. Positions convert from
local NED through the scenario's zero LLH (gnc.frames); altitudes are relative to home (the
origin), MAVLink frame 3 (MAV_FRAME_GLOBAL_RELATIVE_ALT); loiter radius + = clockwise.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

from skyscout.gnc.frames import ZeroLlh, ned_to_llh
from skyscout.gnc.guidance import compile_path
from skyscout.gnc.missions import goal_loiter_center
from skyscout.planner.map import CircleZone
from skyscout.planner.path import arc_angles
from skyscout.sim.config.scenario import Scenario
from skyscout.sim.core.files import write_text_atomic

ARC_STEP_RAD = math.radians(15.0)  # most turn between two waypoints of an arc
MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_LOITER_UNLIM = 17
MAV_FRAME_GLOBAL = 0
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
QGC_VEHICLE_FIXED_WING = 1  # MAV_TYPE_FIXED_WING
QGC_FIRMWARE_GENERIC = 0  # MAV_AUTOPILOT_GENERIC: QGroundControl asks nothing firmware-specific
_CIRCLE_VERTICES = 36  # a circular zone where a polygon is needed (never for the geofence itself)


@dataclass(frozen=True)
class MissionItem:
    """One MAVLink mission item: command, its four parameters, position [deg, deg, m above home]."""

    command: int
    lat_deg: float
    lon_deg: float
    alt_rel_m: float
    params: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)


def _zero(sc: Scenario) -> ZeroLlh:
    o = sc.spec.origin
    return ZeroLlh(o.lat_deg, o.lon_deg, o.alt_m)


def _points_ne(segments) -> list[tuple[float, float]]:
    """The joints of the plan, and points on each arc at most ARC_STEP_RAD apart (start excluded)."""
    out = []
    for sg in segments:
        if sg.kind == "arc":
            phi0, dphi = arc_angles(sg)
            n = max(1, math.ceil(abs(dphi) / ARC_STEP_RAD))
            r = abs(sg.radius_m)
            c = sg.center_ne_m
            for k in range(1, n):
                a = phi0 + dphi * k / n
                out.append((float(c[0] + r * math.cos(a)), float(c[1] + r * math.sin(a))))
        out.append((float(sg.end_ne_m[0]), float(sg.end_ne_m[1])))
    return out


def mission_items(sc: Scenario, plan) -> list[MissionItem]:
    """The plan as mission items after home: waypoints along it, then the loiter at the goal."""
    if plan is None or plan.status != "ok" or not plan.segments:
        raise ValueError("no plan to export (the planner found no path)")
    zero, cfg = _zero(sc), sc.onboard_config()
    alt = float(cfg.target_height_m)
    items = []
    for n, e in _points_ne(plan.segments):
        lat, lon, _ = ned_to_llh(n, e, 0.0, zero)
        items.append(MissionItem(MAV_CMD_NAV_WAYPOINT, lat, lon, alt))
    cn, ce, rho = goal_loiter_center(compile_path(plan.segments), cfg.loiter_r_m)
    lat, lon, _ = ned_to_llh(cn, ce, 0.0, zero)
    items.append(MissionItem(MAV_CMD_NAV_LOITER_UNLIM, lat, lon, alt, (0.0, 0.0, float(rho), 0.0)))
    return items


def _zone_fence(zone, zero: ZeroLlh) -> tuple[str, dict]:
    if isinstance(zone, CircleZone):
        lat, lon, _ = ned_to_llh(float(zone.center_ne_m[0]), float(zone.center_ne_m[1]), 0.0, zero)
        return "circles", {"circle": {"center": [lat, lon], "radius": float(zone.radius_m)}, "inclusion": False,
                           "version": 1}
    ring = [list(ned_to_llh(float(n), float(e), 0.0, zero)[:2]) for n, e in zone.vertices_ne_m]
    return "polygons", {"polygon": ring, "inclusion": False, "version": 1}


def qgc_plan(sc: Scenario, plan) -> dict:
    """The QGroundControl .plan document (fileType Plan, version 1; mission, geoFence, rallyPoints)."""
    zero, cfg = _zero(sc), sc.onboard_config()
    items = []
    for k, it in enumerate(mission_items(sc, plan), start=1):
        items.append({"type": "SimpleItem", "autoContinue": True, "command": it.command, "doJumpId": k,
                      "frame": MAV_FRAME_GLOBAL_RELATIVE_ALT,
                      "params": [*it.params, it.lat_deg, it.lon_deg, it.alt_rel_m], "Altitude": it.alt_rel_m,
                      "AltitudeMode": 1, "AMSLAltAboveTerrain": None})
    fence = {"circles": [], "polygons": [], "version": 2}
    (n0, e0), (n1, e1) = sc.spec.map.extent_ne_m
    box = [(n0, e0), (n0, e1), (n1, e1), (n1, e0)]
    fence["polygons"].append({"polygon": [list(ned_to_llh(n, e, 0.0, zero)[:2]) for n, e in box], "inclusion": True,
                              "version": 1})
    for zone in sc.world().zones:
        kind, entry = _zone_fence(zone, zero)
        fence[kind].append(entry)
    return {
        "fileType": "Plan", "version": 1, "groundStation": "skyscout",
        "mission": {"version": 2, "firmwareType": QGC_FIRMWARE_GENERIC, "vehicleType": QGC_VEHICLE_FIXED_WING,
                    "cruiseSpeed": float(cfg.cruise_vel_mps), "hoverSpeed": 0.0, "globalPlanAltitudeMode": 1,
                    "plannedHomePosition": [zero.lat_deg, zero.lon_deg, zero.alt_m], "items": items},
        "geoFence": fence,
        "rallyPoints": {"points": [], "version": 2},
    }


def wpl_text(sc: Scenario, plan) -> str:
    """MAVLink's QGC WPL 110 text: home (item 0, absolute MSL), then the mission items."""
    zero = _zero(sc)
    rows = [f"0\t1\t{MAV_FRAME_GLOBAL}\t{MAV_CMD_NAV_WAYPOINT}\t0\t0\t0\t0\t{zero.lat_deg:.8f}\t{zero.lon_deg:.8f}\t"
            f"{zero.alt_m:.3f}\t1"]
    for k, it in enumerate(mission_items(sc, plan), start=1):
        p = "\t".join(f"{v:g}" for v in it.params)
        rows.append(f"{k}\t0\t{MAV_FRAME_GLOBAL_RELATIVE_ALT}\t{it.command}\t{p}\t{it.lat_deg:.8f}\t{it.lon_deg:.8f}\t"
                    f"{it.alt_rel_m:.3f}\t1")
    return "QGC WPL 110\n" + "\n".join(rows) + "\n"


def plan_document(sc: Scenario, plan) -> dict:
    """The plan document (plan --json, plan.json): plan.to_document() with every waypoint's
    geography, `lat_deg`, `lon_deg` [deg] and `alt_msl_m` [m above mean sea level] at the
    mission's target height, through the scenario's zero LLH."""
    doc = plan.to_document()
    zero, alt_m = sc.zero_llh(), float(sc.onboard_config().target_height_m)
    for wp in doc["waypoints"]:
        lat, lon, alt_msl = ned_to_llh(wp["pos_ne_m"][0], wp["pos_ne_m"][1], -alt_m, zero)
        wp.update(lat_deg=lat, lon_deg=lon, alt_msl_m=alt_msl)
    return doc


def write_qgc_plan(path, sc: Scenario, plan) -> None:
    write_text_atomic(path, json.dumps(qgc_plan(sc, plan), indent=2) + "\n")


def write_wpl(path, sc: Scenario, plan) -> None:
    write_text_atomic(path, wpl_text(sc, plan))
