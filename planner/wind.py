"""Wind-aware planning: turns whose ground track the aircraft can fly at its planned bank in a
known mean wind (a steady wind turns a constant-bank circle in the air into a trochoid over the
ground, tightest upwind and widest downwind).

Frame: local horizontal (north, east) [m], heading and course clockwise from north [rad], signed
radius and bank + = right turn; wind_ne_mps is the velocity of the air over the ground (the
direction it blows TO) [m/s]. Modes: "none" (wind-blind), "radius" (every turn at the ground
radius of the highest ground speed, (Va + W)^2 / (g tan phi)) and "trochoid" (the radius plan's
corners re-flown as constant-bank turns in the air frame, drawn on the ground as arcs whose radius
follows the course: the bank limit holds everywhere on the ground path, and turns are tighter).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from skyscout.planner import geometry as geo
from skyscout.planner import tables
from skyscout.planner.astar import plan as astar_plan
from skyscout.planner.map import Inflated, NoFlyMap
from skyscout.planner.path import PlannerParams, PlanResult, Pose2D, Segment, line_segment, path_cost
from skyscout.planner.replan import _flown_result, segments_clear

G_MPS2 = 9.80665
_PIECE_RAD = math.radians(15.0)  # air-heading change per ground arc of a trochoid turn
_SAMPLES = 5  # courses per piece at which the ground radius is taken (the largest is used)


@dataclass(frozen=True)
class WindPlan:
    """The known mean wind and how to plan for it.

    wind_ne_mps: air velocity over the ground (north, east) [m/s], |W| < airspeed; mode: none |
    radius | trochoid; bank_rad: the bank [rad] turns may need (None: that of the planner's R_m
    at its airspeed in still air, atan(Va^2 / (g R_m)), so R_m keeps its meaning); lead_in_m: a
    straight [m] flown from the start before the first turn when clear (guidance cannot step the
    bank from wings level: its look-ahead L is the distance it needs to settle), 0 for none."""

    wind_ne_mps: tuple = (0.0, 0.0)
    mode: str = "none"
    bank_rad: float | None = None
    lead_in_m: float = 0.0

    def problems(self, airspeed_mps: float) -> list[tuple[str, str]]:
        out = []
        w = np.asarray(self.wind_ne_mps, dtype=float)
        if w.shape != (2,) or not np.isfinite(w).all():
            out.append(("planner.wind_ne_mps", "must be a finite (north, east) pair"))
        elif float(np.hypot(*w)) >= airspeed_mps:
            out.append(("planner.wind_ne_mps", f"wind {float(np.hypot(*w)):.1f} m/s must be below the airspeed"))
        if self.mode not in ("none", "radius", "trochoid"):
            out.append(("planner.wind_aware", "must be none, radius or trochoid"))
        if self.bank_rad is not None and not (0.0 < self.bank_rad < math.pi / 2):
            out.append(("planner.wind_bank", "must be in (0, pi/2)"))
        return out


def wind_from(speed_mps: float, from_rad: float) -> tuple[float, float]:
    """Air velocity (north, east) [m/s] of a wind of speed_mps blowing FROM from_rad (clockwise from north)."""
    return (-speed_mps * math.cos(from_rad), -speed_mps * math.sin(from_rad))


def planned_bank_rad(params: PlannerParams) -> float:
    """The bank [rad] of a coordinated R_m turn at the planning airspeed in still air."""
    return math.atan(params.airspeed_mps ** 2 / (G_MPS2 * params.min_turn_radius_m))


def ground_turn_radius_m(airspeed_mps: float, wind_mps: float, bank_rad: float) -> float:
    """The smallest ground-track radius [m] flyable at bank_rad [rad] in every direction of a
    wind of wind_mps [m/s]: downwind, at the highest ground speed, (Va + W)^2 / (g tan phi)."""
    return (airspeed_mps + wind_mps) ** 2 / (G_MPS2 * math.tan(bank_rad))


def air_heading_rad(course_rad: float, airspeed_mps: float, wind_ne) -> float:
    """The heading [rad] that makes good course_rad [rad] over the ground (the crab)."""
    w_cross = -wind_ne[0] * math.sin(course_rad) + wind_ne[1] * math.cos(course_rad)
    return course_rad + math.asin(max(-1.0, min(1.0, -w_cross / airspeed_mps)))


def _ground(psi: float, va: float, wind_ne) -> tuple[float, float, float]:
    """Ground velocity (north, east) [m/s] and course [rad] when flying heading psi [rad]."""
    vn, ve = va * math.cos(psi) + wind_ne[0], va * math.sin(psi) + wind_ne[1]
    return vn, ve, math.atan2(ve, vn)


def required_bank_rad(course_rad, radius_m, airspeed_mps: float, wind_ne) -> np.ndarray:
    """Bank [rad] needed to fly a ground circle of radius_m [m] (unsigned) at ground course(s)
    course_rad [rad]: tan phi = Vg^2 / (g R cos(crab)) (the lift's component across the track)."""
    chi = np.asarray(course_rad, dtype=float)
    w_cross = -wind_ne[0] * np.sin(chi) + wind_ne[1] * np.cos(chi)
    w_along = wind_ne[0] * np.cos(chi) + wind_ne[1] * np.sin(chi)
    s = np.clip(-w_cross / airspeed_mps, -1.0, 1.0)
    cos_crab = np.sqrt(1.0 - s * s)
    vg = airspeed_mps * cos_crab + w_along
    return np.arctan(vg * vg / (G_MPS2 * np.abs(radius_m) * cos_crab))


def plan_bank_profile(segments, airspeed_mps: float, wind_ne, step_rad: float = math.radians(1.0)) -> np.ndarray:
    """Bank [rad] each arc of a plan needs in the wind, at courses every step_rad along it (lines
    need none): its maximum is what the plan asks of the bank limit."""
    out = [np.zeros(1)]
    for s in segments:
        if s.kind != "arc":
            continue
        n = max(2, int(math.ceil(abs(s.sweep_rad) / step_rad)) + 1)
        chi = s.start_heading_rad + np.linspace(0.0, s.sweep_rad, n)
        out.append(required_bank_rad(chi, s.radius_m, airspeed_mps, wind_ne))
    return np.concatenate(out)


# ---- trochoidal turns ---------------------------------------------------------------------------
def trochoid_turn(p0_ne_m, course0_rad: float, course1_rad: float, direction: float, airspeed_mps: float,
                  wind_ne, bank_rad: float, min_radius_m: float = 0.0) -> tuple:
    """A constant-bank turn in the air frame from ground course0 to course1 [rad] (direction +1
    right, -1 left) as G1 ground arcs from p0 (2,) [m]: each arc sweeps the exact course change of
    a <= 15 deg air-heading piece, at the largest ground radius the piece needs at bank_rad (and at
    least min_radius_m [m], the planner's R_m), so no point of it needs more bank. Returns the
    segments (roll_rad = the bank the widest point needs)."""
    va = airspeed_mps
    omega = G_MPS2 * math.tan(bank_rad) / va
    psi0 = air_heading_rad(course0_rad, va, wind_ne)
    psi1 = air_heading_rad(course1_rad, va, wind_ne)
    dpsi = geo.mod2pi(direction * (psi1 - psi0))
    if dpsi < 1e-9:
        return ()
    n = max(1, int(math.ceil(dpsi / _PIECE_RAD)))
    segs, p, chi = [], np.asarray(p0_ne_m, dtype=float), float(course0_rad)
    for k in range(n):
        pa = psi0 + direction * dpsi * k / n
        pb = psi0 + direction * dpsi * (k + 1) / n
        radius = min_radius_m
        for psi in np.linspace(pa, pb, _SAMPLES):
            vn, ve, _ = _ground(float(psi), va, wind_ne)
            vg = math.hypot(vn, ve)
            kappa = omega * va * (va + wind_ne[0] * math.cos(psi) + wind_ne[1] * math.sin(psi)) / vg ** 3
            radius = max(radius, 1.0 / kappa)
        chi_b = course1_rad if k == n - 1 else _ground(pb, va, wind_ne)[2]
        sweep = direction * geo.mod2pi(direction * (chi_b - chi))
        rho = direction * radius
        c = geo.turn_center(p, chi, rho)
        h1 = chi + sweep
        p1 = geo.arc_pose(c, rho, h1)
        segs.append(Segment("arc", p, p1, geo.wrap_angle(chi), geo.wrap_angle(h1), c, float(rho),
                            float(abs(rho * sweep)), direction * bank_rad))  # at most this bank
        p, chi = p1, h1
    return tuple(segs)


def _clear(infl: Inflated, segs) -> bool:

    return bool(segments_clear(infl, segs).all()) if segs else True


def trochoid_corners(segments, infl: Inflated, airspeed_mps: float, wind_ne, bank_rad: float,
                     min_radius_m: float = 0.0, shorter_only: bool = True, lead_in_m: float = 0.0) -> tuple:
    """The plan with each line - turn - line corner (turns of one direction) re-flown as a
    trochoid_turn that joins the same two lines, where that is clear of infl, keeps both lines'
    pieces of non-negative length and (shorter_only) is shorter; other corners are kept as they
    are. (A tighter turn is longer at a corner: it cuts less of it.) A first line from the start
    keeps at least lead_in_m [m] before its turn."""
    segs = list(segments)
    out: list = []
    i = 0
    pending = None  # the line being built: (start (2,), heading, original end (2,))
    while i < len(segs):
        s = segs[i]
        if s.kind == "line":
            if pending is None:
                pending = (np.asarray(s.start_ne_m, dtype=float), s.start_heading_rad,
                           np.asarray(s.end_ne_m, dtype=float))
            j = i + 1
            while j < len(segs) and segs[j].kind == "arc":
                j += 1
            arcs = segs[i + 1:j]
            same = arcs and all(math.copysign(1.0, a.radius_m) == math.copysign(1.0, arcs[0].radius_m) for a in arcs)
            if j < len(segs) and same and sum(abs(a.sweep_rad) for a in arcs) < geo.TWO_PI - 1e-6:
                line_b = segs[j]
                done = _try_corner(out, pending, arcs, line_b, infl, airspeed_mps, wind_ne, bank_rad, min_radius_m,
                                   shorter_only, lead_in_m if not out else 0.0)
                if done is not None:
                    pending = done
                    i = j
                    continue
            a0, h, a1 = pending
            out.append(line_segment(a0, h, float(np.hypot(*(a1 - a0))), end_ne_m=a1))
            out.extend(arcs)
            pending = None
            i = j
            continue
        if pending is not None:  # cannot happen: a pending line is always flushed above
            raise AssertionError("pending line before an arc")
        out.append(s)
        i += 1
    if pending is not None:
        a0, h, a1 = pending
        out.append(line_segment(a0, h, float(np.hypot(*(a1 - a0))), end_ne_m=a1))
    return tuple(out)


def _try_corner(out: list, pending, arcs, line_b: Segment, infl, va, wind_ne, bank_rad, min_radius_m, shorter_only,
                min_u_m=0.0):
    """Append line A's piece and a trochoid turn onto line B to out; return line B's new pending
    piece, or None (out untouched) when the corner cannot be re-flown."""
    a0, ha, _ = pending
    hb = line_b.start_heading_rad
    direction = math.copysign(1.0, arcs[0].radius_m)
    turn = trochoid_turn(np.zeros(2), ha, hb, direction, va, wind_ne, bank_rad, min_radius_m)
    if not turn:
        return None
    d = turn[-1].end_ne_m - turn[0].start_ne_m
    ta = np.array([math.cos(ha), math.sin(ha)])
    tb = np.array([math.cos(hb), math.sin(hb)])
    m = np.column_stack([ta, -tb])
    if abs(np.linalg.det(m)) < 1e-9:
        return None  # parallel lines: the join is not unique
    b0 = np.asarray(line_b.start_ne_m, dtype=float)
    u, v = np.linalg.solve(m, b0 - a0 - d)
    if u < min_u_m or v > line_b.length_m:
        return None  # the turn would start before line A or end beyond line B
    p_turn = a0 + u * ta
    turn = trochoid_turn(p_turn, ha, hb, direction, va, wind_ne, bank_rad, min_radius_m)
    piece = (line_segment(a0, ha, float(u)),) if u > 1e-9 else ()
    # line B now starts at the turn's end: before its old start (v < 0) that stretch is new
    back = (line_segment(turn[-1].end_ne_m, hb, float(-v)),) if v < -1e-9 else ()
    # only a shorter corner is taken: lengths [m] from a0 to the later of the two joins on line B
    old_len = float(np.dot(pending[2] - a0, ta))
    old_len += sum(a.length_m for a in arcs) + max(v, 0.0)
    new_len = u + sum(t.length_m for t in turn) + max(-v, 0.0)
    if (shorter_only and new_len >= old_len - 1e-6) or not _clear(infl, piece + turn + back):
        return None
    out.extend(piece + turn)
    return (np.asarray(turn[-1].end_ne_m, dtype=float), hb, np.asarray(line_b.end_ne_m, dtype=float))


# ---- the planner --------------------------------------------------------------------------------
def _plan_with_lead_in(world, start: Pose2D, goal_ne_m, goal_heading_rad, params: PlannerParams, lead_in_m: float,
                       planner) -> tuple[tuple, PlanResult]:
    """(lead-in segments, plan from their end): a straight lead_in_m [m] first when it is clear
    and a plan exists from its end, else no lead-in."""
    if lead_in_m > 0.0:

        line = line_segment(start.pos_ne_m, start.heading_rad, lead_in_m)
        if segments_clear(tables.inflated_map(world, params.margin_m), (line,)).all():
            res = planner(world, Pose2D(line.end_ne_m, start.heading_rad, 0.0), goal_ne_m, goal_heading_rad, params)
            if res.status == "ok":
                return (line,), res
    return (), planner(world, start, goal_ne_m, goal_heading_rad, params)


def plan_in_wind(world: NoFlyMap, start: Pose2D, goal_ne_m, goal_heading_rad: float | None, params: PlannerParams,
                 wind: WindPlan, planner=None) -> PlanResult:
    """skyscout.planner.astar.plan (or `planner`) made wind-aware as wind.mode says (see the module doc).

    "radius": R_m raised to ground_turn_radius_m(Va, |W|, bank) (and R_l by as much).
    "trochoid": the still-air plan (R_m) with every corner re-flown as a trochoid_turn, when all
    its corners can be (clear, and no arc left that needs more than the bank) and it is shorter
    than the radius plan; else the radius plan with its shorter trochoid corners. A turn in the
    still-air plan that trochoid_corners cannot re-fly (the first one from the start pose, S-bends)
    needs its own bank in the wind: the lead-in straight makes the first one a corner too.
    Same arguments and result as astar.plan; the arcs' roll_rad is the bank they need at most."""
    if planner is None:
        planner = astar_plan
    if wind.mode == "none":
        return planner(world, start, goal_ne_m, goal_heading_rad, params)
    probs = wind.problems(params.airspeed_mps)
    if probs:
        return PlanResult("no_path", "; ".join(f"{k}: {r}" for k, r in probs), "modified", 0.0, 0, 0.0, 0.0)
    w = tuple(float(x) for x in wind.wind_ne_mps)
    va = params.airspeed_mps
    bank = planned_bank_rad(params) if wind.bank_rad is None else wind.bank_rad
    infl = tables.inflated_map(world, params.margin_m)
    r_wind = max(params.min_turn_radius_m, ground_turn_radius_m(va, math.hypot(*w), bank))
    # successors reach R_l: it grows with the radius, or wide turns find no lattice points to reach
    scale = r_wind / params.min_turn_radius_m
    p_wind = dataclasses.replace(params, min_turn_radius_m=r_wind, search_radius_m=params.search_radius_m * scale)

    def banked(segs):
        return tuple(dataclasses.replace(s, roll_rad=math.copysign(bank, s.radius_m)) if s.kind == "arc" else s
                     for s in segs)

    lead, base = _plan_with_lead_in(world, start, goal_ne_m, goal_heading_rad, p_wind, wind.lead_in_m, planner)
    cands = []
    if base.status == "ok":
        segs = lead + banked(base.segments)
        if wind.mode == "trochoid":
            segs = trochoid_corners(segs, infl, va, w, bank, params.min_turn_radius_m,
                                    lead_in_m=wind.lead_in_m if lead else 0.0)
        cands.append((segs, base))
    if wind.mode == "trochoid":
        lead2, blind = _plan_with_lead_in(world, start, goal_ne_m, goal_heading_rad, params, wind.lead_in_m, planner)
        if blind.status == "ok":
            segs = trochoid_corners(lead2 + tuple(blind.segments), infl, va, w, bank, params.min_turn_radius_m,
                                    shorter_only=False, lead_in_m=wind.lead_in_m if lead2 else 0.0)
            if float(plan_bank_profile(segs, va, w).max()) <= bank + 1e-6:  # 1e-6 rad: rounding of the radii
                cands.append((segs, blind))
    if not cands:
        return base
    segs, src = min(cands, key=lambda c: sum(s.length_m for s in c[0]))

    res = _flown_result(segs, src, start.roll_rad, params, base.plan_time_s, src.planner)
    return dataclasses.replace(res, cost=path_cost(segs, start.roll_rad, params.k_phi_m_per_rad),
                               expanded_ne_m=src.expanded_ne_m)
