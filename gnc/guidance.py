"""Guidance laws: flight-path command from height error, L1 lateral guidance on lines and arcs.

Horizontal frame: local NED (north, east) [m]; headings clockwise from north [rad]; signed
radius, lateral acceleration and bank share one sign: positive = right turn (right wing down).
Cross-track error is positive when the aircraft is to the right of the path's direction.
Each per-step law is stated once, in the subset numba compiles (gnc.jit): gnc.fcc flies the compiled
form, the functions here are the same laws uncompiled; paths are pre-converted with compile_path().
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from skyscout.gnc.jit import compile_laws

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True, slots=True)
class GuidanceParams:
    """Guidance gains and limits that the uplink does not carry (L does: OnboardConfig).

    k_gamma_radpm: eq 2.1 gain [rad of flight-path angle per m of height error] (0.005..0.1).
    gamma_limit_rad: |gamma_cmd| limit [rad] (0..0.35). 0.25 rad (14 deg): gamma_cmd is flown
      relative to the air (theta_cmd = alpha + gamma_cmd), so holding height in a vertical gust
      w needs |gamma| = w / V: 13 deg for a 2-sigma moderate-turbulence updraft (3 m/s at 13 m/s);
      with 0.15 rad the height error reached 36 m in moderate turbulence (19 m with 0.25). It
      limits the climb: beyond ~0.3 rad at 13 m/s the airframe's full-throttle climb rate runs out
      and the command only bleeds speed.
    descent_limit_rad: -gamma_cmd limit [rad] (0..0.52), the descent side of gamma_limit_rad,
      as ArduPilot's TECS_SINK_MAX beside TECS_CLMB_MAX. A descent is not limited by the energy
      the motor has but by overspeed, so it may be steeper than the climb: 0.35 rad (20 deg, 4.5
      m/s of sink at 13 m/s) holds height in a 5 m/s moderate-turbulence updraft. Measured on
      JSBSim in moderate turbulence (benchmarks/wind_flights.py, seeds 0-3): worst height error
      5.7 m, against 8.7-10.4 m with the descent limited as the climb (a symmetric 0.35 rad,
      climbing as steeply, bled speed into the low-speed protection in the downdrafts).
    bank_limit_rad: |phi_cmd| limit [rad] (0..1.05). 40 deg: a wind-blind R = 60 m corner flown
      at 18 m/s ground speed (5 m/s tailwind) needs 29 deg steady, and turbulence and the roll-in
      need the rest (35 deg saturated there, 5 % of the flight); a steady 45 deg bank on JSBSim
      costs 8.5 m of height at 13 m/s where 35 deg costs 1.3 m.
    g_mps2: gravity in eqs 2.3-2.4 [m/s^2].
    min_groundspeed_mps: below this ground speed the L1 law uses a velocity of this magnitude
      along the ground track (toward the target if the track is undefined), since the angle eta
      is undefined for a zero ground velocity [m/s].
    loiter_damping: damping ratio of the PD + centripetal loiter used for R < L/2 (0.5..1).
    turn_adapt_frac: speed of the turn-efficiency estimate (0 = off), see turn_efficiency_update:
      the fraction of the Routh stability bound 2 zeta wn^3 (wn = sqrt(2) V / L, zeta = 0.707,
      the linearised L1 loop) used as the estimate's cross-track integral gain, so the same value
      is safe for any radius, speed and L (0..0.5).
    turn_adapt_band_m: adapt only while |xte| is below this [m] (no wind-up during capture).
    turn_adapt_limit: |estimate| limit (dimensionless fraction of V^2/R) (0..0.5).
    l1_speed_schedule: scale L with the ground speed, L = L_cfg Vg / V_cruise (see
      scheduled_l1_m), so the L1 loop keeps the period it was tuned with in calm air.
    l1_speed_ratio_min, l1_speed_ratio_max: limits of Vg / V_cruise in that scaling.
    gps_latency_s: the GPS receiver's latency [s] (fix released this long after its time of
      validity), for the FCC's propagation of the held GPS velocity (gnc.fcc.propagate_gps);
      0 with ideal sensors, 0.1 for the fcc profile's receiver (0..1).
    gps_propagate: propagate the GPS velocity and position between fixes with the air-relative
      velocity change (gnc.fcc.propagate_gps); False uses the navigation solution as given.
    """

    k_gamma_radpm: float = 0.05
    gamma_limit_rad: float = 0.25
    descent_limit_rad: float = 0.35
    bank_limit_rad: float = math.radians(40.0)
    g_mps2: float = 9.80665
    min_groundspeed_mps: float = 3.0
    loiter_damping: float = 0.75
    turn_adapt_frac: float = 0.3
    turn_adapt_band_m: float = 10.0
    turn_adapt_limit: float = 0.4
    l1_speed_schedule: bool = True
    l1_speed_ratio_min: float = 0.5
    l1_speed_ratio_max: float = 2.0
    gps_latency_s: float = 0.0
    gps_propagate: bool = True


@dataclass(frozen=True, slots=True)
class PathSeg:
    """One line or arc of a plan, as plain floats for the per-step code (see compile_path).

    Lines: start/end [m], unit tangent (t_n, t_e), length [m].
    Arcs: centre [m], signed radius [m] (+ = right turn), start heading [rad], swept angle
    sweep_rad = length / |radius| > 0, length [m]."""

    is_arc: bool
    start_n: float
    start_e: float
    end_n: float
    end_e: float
    t_n: float
    t_e: float
    center_n: float
    center_e: float
    radius_m: float
    start_heading_rad: float
    end_heading_rad: float
    sweep_rad: float
    length_m: float


@dataclass(frozen=True, slots=True)
class LateralCmd:
    """Output of the lateral guidance, for the autopilot and for logging.

    bank_cmd_rad (limited), accel_cmd_mps2 (eq 2.2, before the bank limit), target point [m],
    xte_m (signed, + = right of the path), seg_index (current segment), done (passed the end)."""

    bank_cmd_rad: float
    accel_cmd_mps2: float
    target_n_m: float
    target_e_m: float
    xte_m: float
    seg_index: int
    done: bool


def make_line(start_ne_m, end_ne_m) -> PathSeg:
    """A straight PathSeg from start to end [m] (north, east)."""
    n0, e0 = float(start_ne_m[0]), float(start_ne_m[1])
    n1, e1 = float(end_ne_m[0]), float(end_ne_m[1])
    length = math.hypot(n1 - n0, e1 - e0)
    if not length > 0.0:
        raise ValueError("line segment of zero length")
    tn, te = (n1 - n0) / length, (e1 - e0) / length
    chi = math.atan2(te, tn)
    return PathSeg(False, n0, e0, n1, e1, tn, te, math.nan, math.nan, math.nan, chi, chi, 0.0, length)


def make_arc(center_ne_m, radius_m: float, start_heading_rad: float, sweep_rad: float) -> PathSeg:
    """An arc PathSeg about center [m], signed radius [m] (+ right), flown from start heading
    [rad] through sweep_rad > 0 [rad] (the turn direction is the radius sign)."""
    cn, ce = float(center_ne_m[0]), float(center_ne_m[1])
    rho = float(radius_m)
    if not (abs(rho) > 0.0 and sweep_rad > 0.0):
        raise ValueError("arc needs a nonzero radius and a positive sweep")
    h0 = float(start_heading_rad)
    h1 = h0 + math.copysign(sweep_rad, rho)
    n0, e0 = arc_point(cn, ce, rho, h0)
    n1, e1 = arc_point(cn, ce, rho, h1)
    return PathSeg(True, n0, e0, n1, e1, math.nan, math.nan, cn, ce, rho, h0, _wrap(h1), float(sweep_rad),
                   abs(rho) * float(sweep_rad))


def arc_point(cn: float, ce: float, rho: float, heading_rad: float) -> tuple[float, float]:
    """Point of the circle (centre, signed radius rho [m]) where the tangent heading is heading_rad:
    centre + rho (sin h, -cos h) in (north, east)."""
    return cn + rho * math.sin(heading_rad), ce - rho * math.cos(heading_rad)


def compile_path(segments) -> tuple[PathSeg, ...]:
    """Convert planner segments (duck-typed planner.path.Segment: kind, start_ne_m, end_ne_m,
    start_heading_rad, end_heading_rad, center_ne_m, radius_m, length_m) to PathSeg, once per plan."""
    out = []
    for s in segments:
        if isinstance(s, PathSeg):
            out.append(s)
        elif s.kind == "line":
            out.append(make_line(s.start_ne_m, s.end_ne_m))
        elif s.kind == "arc":
            rho = float(s.radius_m)
            out.append(make_arc(s.center_ne_m, rho, float(s.start_heading_rad), float(s.length_m) / abs(rho)))
        else:
            raise ValueError(f"unknown segment kind {s.kind!r}")
    return tuple(out)


def _wrap(a: float) -> float:
    w = math.fmod(a + math.pi, TWO_PI)
    if w < 0.0:
        w += TWO_PI
    return w - math.pi if w < TWO_PI else -math.pi


def longitudinal_guidance(alt_m: float, alt_cmd_m: float, alpha_rad: float,
                          params: GuidanceParams) -> tuple[float, float]:
    """Flight-path and pitch commands (gamma_cmd, theta_cmd) [rad] holding the target height.

    Thesis eq 2.1: gamma_cmd = -k_gamma (h - h_cmd), limited to [-descent_limit_rad,
    gamma_limit_rad] (the thesis's limit is symmetric: set the two equal to fly it). The pitch
    command replaces eq 2.7 (theta_cmd = theta - (alpha + gamma_cmd), which is not a pitch
    attitude): with theta = alpha + gamma (wings level), theta_cmd = alpha + gamma_cmd.
    alt_m, alt_cmd_m [m] positive up; alpha_rad [rad] (vane)."""
    g = -params.k_gamma_radpm * (alt_m - alt_cmd_m)
    up, down = params.gamma_limit_rad, params.descent_limit_rad
    g = up if g > up else (-down if g < -down else g)
    return g, alpha_rad + g


def l1_accel(pn: float, pe: float, vn: float, ve: float, tn: float, te: float, l1_m: float) -> float:
    """Lateral acceleration command [m/s^2] (+ right) toward the target point (tn, te) [m].

    Thesis eq 2.2 / Park, Deyst & How, AIAA-2004-4900, eq (1): a = 2 V^2 / L sin(eta), eta the
    angle from the ground velocity (vn, ve) [m/s] to the line of sight. L is the guidance distance
    l1_m (the line of sight has that length whenever the target is an intersection). A target
    behind the aircraft (|eta| > 90 deg) commands the full 2 V^2 / L toward it."""
    ln, le = tn - pn, te - pe
    v2 = vn * vn + ve * ve
    los = math.sqrt(ln * ln + le * le)
    if los == 0.0 or v2 == 0.0:
        return 0.0 if los == los and v2 == v2 else math.nan
    cross = vn * le - ve * ln  # z of v x los in NED: + when the target is to the right
    dot = vn * ln + ve * le
    norm = math.sqrt(v2) * los
    if dot >= 0.0:
        s = cross / norm
    elif dot < 0.0:
        s = 1.0 if cross >= 0.0 else -1.0
    else:  # NaN geometry (a failed navigation input): propagate it so the run's fault check sees it
        return math.nan
    return 2.0 * v2 / l1_m * s


def turn_efficiency_update(xte_m: float, radius_m: float, speed_mps: float, l1_m: float, estimate: float,
                           params: GuidanceParams, dt_s: float) -> tuple[float, float]:
    """Updated turn-efficiency estimate and its lateral-acceleration feedforward [m/s^2] (+ right).

    On a circle of signed radius radius_m [m] the L1 law demands V^2/R; an aircraft that turns
    less per bank than a coordinated turn (the identified model: ~5-15 % less) settles outside
    the circle. The estimate eta (a fraction of V^2/R) integrates the outward error and adds
    eta V^2/R sign(R) to the command: a cross-track integrator of gain k_i = eta_rate V^2/R
    [m/s^2 per m s], with k_i = turn_adapt_frac 2 zeta wn^3 (wn = sqrt(2) V / L, zeta = 0.707:
    the Routh bound of s^3 + 2 zeta wn s^2 + wn^2 s + k_i). It is a property of the aircraft, so it
    carries over between arcs of either direction, and is not applied on lines. It plays the role
    of the small cross-track integrator of the ArduPilot L1 controller, scaled by the curvature.
    speed_mps: ground speed [m/s]; l1_m: L [m]; a NaN radius or xte (no circle) leaves it as is."""
    if radius_m != radius_m or radius_m == 0.0 or not speed_mps > 0.0:
        return estimate, 0.0
    d = 1.0 if radius_m > 0.0 else -1.0
    r = abs(radius_m)
    c = params.turn_adapt_frac
    if c > 0.0 and -params.turn_adapt_band_m < xte_m < params.turn_adapt_band_m:
        # k_i = c * sqrt(2) * (sqrt(2) V / L)^3 = 4 c V^3 / L^3; eta_rate = k_i R / V^2
        rate = 4.0 * c * speed_mps * r / (l1_m * l1_m * l1_m)
        estimate -= rate * d * xte_m * dt_s
        lim = params.turn_adapt_limit
        estimate = lim if estimate > lim else (-lim if estimate < -lim else estimate)
    return estimate, d * estimate * speed_mps * speed_mps / r


def scheduled_l1_m(l1_cfg_m: float, groundspeed_mps: float, cruise_airspeed_mps: float,
                   params: GuidanceParams) -> float:
    """Guidance distance L [m] for the current ground speed [m/s].

    Linearised on a line the L1 law has wn = sqrt(2) V / L and zeta = 0.707 (Park, Deyst & How,
    AIAA-2004-4900, sec. 2.2): a fixed L makes the loop faster in a tailwind (V = Va + W) and
    slower in a headwind, and the bank loop's lag then leaves a tailwind loop underdamped.
    ArduPilot's L1 controller keeps the period instead, L1 = zeta T Vg / pi. Here the uplinked L
    is the distance at the cruise airspeed (where it was tuned, calm air: Vg = Va), so
    L = L_cfg Vg / V_cruise with Vg / V_cruise held within [ratio_min, ratio_max]; the period
    T = pi L_cfg / (zeta V_cruise) then holds in any steady wind."""
    if not params.l1_speed_schedule or not cruise_airspeed_mps > 0.0:
        return l1_cfg_m
    r = groundspeed_mps / cruise_airspeed_mps
    lo, hi = params.l1_speed_ratio_min, params.l1_speed_ratio_max
    # a NaN speed stays NaN: the command then is NaN and the fault check sees it
    r = lo if r < lo else (hi if r > hi else r)
    return l1_cfg_m * r


def bank_from_accel(accel_mps2: float, params: GuidanceParams) -> float:
    """Coordinated-turn bank [rad] for a lateral acceleration [m/s^2], limited (thesis eqs 2.3-2.4)."""
    phi = math.atan(accel_mps2 / params.g_mps2)
    lim = params.bank_limit_rad
    return lim if phi > lim else (-lim if phi < -lim else phi)


# ---- segment geometry and the L1 laws on lines and arcs: the numba subset, each law once ----
# A law's `seg`/`path` is a PathSeg (a tuple of them) uncompiled, a gnc.fcc segment record (array)
# compiled: both read the PathSeg field names. `compiled` tells a law which it is: the few steps whose
# uncompiled arithmetic numba would not reproduce bit for bit return FALLBACK compiled (the caller
# then flies the step uncompiled).
OK, FALLBACK = 0, 1  # status of a law that may refuse a step compiled

def _fmod(x: float, y: float) -> float:
    """math.fmod uncompiled; numba, which lacks math.fmod, compiles np.fmod in its place (see LAWS):
    fmod is exact, so both give the same bits, signed zeros included."""
    return math.fmod(x, y)


_SPLIT = 134217729.0  # 2**27 + 1: Veltkamp's split of a float64 into two halves of 26 bits


def _two_product(a: float, b: float) -> tuple[float, float]:
    """(a b rounded, its rounding error) by Dekker's product (exact without underflow)."""
    p = a * b
    c = _SPLIT * a
    ah = c - (c - a)
    al = a - ah
    c = _SPLIT * b
    bh = c - (c - b)
    bl = b - bh
    return p, ((ah * bh - p) + ah * bl + al * bh) + al * bl


def hypot(x: float, y: float) -> float:
    """sqrt(x^2 + y^2) by the algorithm of CPython 3.12's math.hypot (vector_norm), in the numba
    subset, so that the laws give the same bits compiled and uncompiled (libm's hypot differs in
    the last bit) on any interpreter. Both coordinates are scaled by the power of two that brings
    the larger into [0.5, 1); their squares are summed as an exact sum (Dekker's products, the
    fast two-sum against a leading 1.0) whose lossy parts are kept apart; the square root of the
    sum is then corrected once by the residual of its own square (Newton's step in that exact
    arithmetic), and scaled back. Infinite beats NaN, as in CPython. Correctly rounded but for
    rare cases, within one ulp always; CPython 3.10-3.11 use an older algorithm that differs at
    exact ties and below 2**-1022 (tests/unit/gnc/test_hypot.py: exact arithmetic the oracle)."""
    ax, ay = abs(x), abs(y)
    if math.isinf(ax) or math.isinf(ay):
        return math.inf
    if math.isnan(ax) or math.isnan(ay):
        return math.nan
    big = ax if ax > ay else ay
    if big == 0.0:
        return big
    tiny = 1.0
    if big < 2.2250738585072014e-308:  # subnormal: the scale 2**-e would overflow; CPython divides by DBL_MIN
        tiny = 2.2250738585072014e-308
        ax, ay, big = ax / tiny, ay / tiny, big / tiny
    scale = math.ldexp(1.0, -math.frexp(big)[1])
    csum, frac1, frac2 = 1.0, 0.0, 0.0
    for v in (ax * scale, ay * scale):
        hi, lo = _two_product(v, v)
        s = csum + hi
        frac2 += (csum - s) + hi
        csum = s
        frac1 += lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2))
    hi, lo = _two_product(-h, h)
    s = csum + hi
    frac2 += (csum - s) + hi
    csum = s
    frac1 += lo
    h += (csum - 1.0 + (frac1 + frac2)) / (2.0 * h)
    return tiny * (h / scale)


def _line_geometry(seg: PathSeg, pn: float, pe: float) -> tuple[float, float]:
    """Along-track distance from the start [m] and signed cross-track [m] (+ right) on a line."""
    dn, de = pn - seg.start_n, pe - seg.start_e
    return dn * seg.t_n + de * seg.t_e, -dn * seg.t_e + de * seg.t_n


def _arc_progress(seg: PathSeg, n: float, e: float) -> float:
    """Along-arc distance [m] of the projection of (n, e) onto the arc, measured from its start.

    The part of the circle outside the arc is split evenly between "before the start" and
    "after the end", so the result lies in [-(gap/2), length + gap/2)."""
    rho = seg.radius_m
    radial = math.atan2(e - seg.center_e, n - seg.center_n)
    heading = radial + (0.5 * math.pi if rho > 0.0 else -0.5 * math.pi)
    ang = (heading - seg.start_heading_rad) * (1.0 if rho > 0.0 else -1.0)
    margin = 0.5 * (TWO_PI - seg.sweep_rad) if seg.sweep_rad < TWO_PI else 0.0
    ang = _fmod(ang + margin, TWO_PI)
    if ang < 0.0:
        ang += TWO_PI
    return (ang - margin) * abs(rho)


def along_track(seg: PathSeg, pn: float, pe: float) -> float:
    """Along-track position [m] of the aircraft's projection on the segment, from its start."""
    if seg.is_arc:
        return _arc_progress(seg, pn, pe)
    return _line_geometry(seg, pn, pe)[0]


def cross_track(seg: PathSeg, pn: float, pe: float) -> float:
    """Signed cross-track error [m] (+ = right of the direction of travel) to the segment's line
    or circle (the full line / circle, not clipped to the segment)."""
    if seg.is_arc:
        d = math.hypot(pn - seg.center_n, pe - seg.center_e)
        rho = seg.radius_m
        return (abs(rho) - d) if rho > 0.0 else (d - abs(rho))
    return _line_geometry(seg, pn, pe)[1]


def _geometry(seg: PathSeg, pn: float, pe: float) -> tuple[float, float]:
    """(along_track, cross_track) of the segment in one pass [m]."""
    if seg.is_arc:
        rho = seg.radius_m
        dn, de = pn - seg.center_n, pe - seg.center_e
        d = math.sqrt(dn * dn + de * de)
        return _arc_progress(seg, pn, pe), (abs(rho) - d) if rho > 0.0 else (d + rho)
    return _line_geometry(seg, pn, pe)


def _intersections(seg: PathSeg, pn: float, pe: float, l1_m: float):
    """circle_intersections as (count 0 or 2, s0, n0, e0, s1, n1, e1)."""
    if not seg.is_arc:
        a, c = _line_geometry(seg, pn, pe)
        disc = l1_m * l1_m - c * c
        if disc < 0.0:
            return 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        h = math.sqrt(disc)
        s0, s1 = a + h, a - h
        return (2, s0, seg.start_n + s0 * seg.t_n, seg.start_e + s0 * seg.t_e,
                s1, seg.start_n + s1 * seg.t_n, seg.start_e + s1 * seg.t_e)
    r = abs(seg.radius_m)
    dn, de = seg.center_n - pn, seg.center_e - pe
    d = hypot(dn, de)
    if d == 0.0 or d > r + l1_m or d < abs(r - l1_m):
        return 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    x = (d * d + l1_m * l1_m - r * r) / (2.0 * d)
    h = math.sqrt(max(l1_m * l1_m - x * x, 0.0))
    un, ue = dn / d, de / d
    fn, fe = pn + x * un, pe + x * ue
    n0, e0 = fn - 1.0 * h * ue, fe + 1.0 * h * un
    n1, e1 = fn - -1.0 * h * ue, fe + -1.0 * h * un
    return 2, _arc_progress(seg, n0, e0), n0, e0, _arc_progress(seg, n1, e1), n1, e1


def circle_intersections(seg: PathSeg, pn: float, pe: float, l1_m: float):
    """Intersections of the circle of radius l1_m about (pn, pe) with the segment's full line or
    circle, as a list of (along-track distance [m], north [m], east [m]), possibly empty.

    Line: points start + s t with s = a +- sqrt(L^2 - c^2) (a along, c cross-track), replacing
    thesis eqs 4.9-4.13 (cases swapped and misprinted there). Arc: the two-circle intersection,
    replacing eqs 4.14-4.21: with D the distance to the centre, the chord foot lies at
    x = (D^2 + L^2 - R^2) / (2D) from the aircraft toward the centre, half-chord sqrt(L^2 - x^2)."""
    count, s0, n0, e0, s1, n1, e1 = _intersections(seg, pn, pe, l1_m)
    return [(s0, n0, e0), (s1, n1, e1)] if count else []


def _forward(seg: PathSeg, pn: float, pe: float, l1_m: float, with_along: bool):
    """forward_intersection as (found, along-track [m], north, east)."""
    if not seg.is_arc:
        a, c = _line_geometry(seg, pn, pe)
        disc = l1_m * l1_m - c * c
        if disc < 0.0:
            return False, 0.0, 0.0, 0.0
        s = a + math.sqrt(disc)
        return True, s, seg.start_n + s * seg.t_n, seg.start_e + s * seg.t_e
    rho = seg.radius_m
    r = abs(rho)
    dn, de = seg.center_n - pn, seg.center_e - pe
    d = math.sqrt(dn * dn + de * de)
    if d == 0.0 or d > r + l1_m or d < abs(r - l1_m):
        return False, 0.0, 0.0, 0.0
    x = (d * d + l1_m * l1_m - r * r) / (2.0 * d)
    hh = l1_m * l1_m - x * x
    h = math.sqrt(hh) if hh > 0.0 else 0.0
    un, ue = dn / d, de / d
    sgn = h if rho > 0.0 else -h
    qn, qe = pn + x * un + sgn * ue, pe + x * ue - sgn * un
    return True, (_arc_progress(seg, qn, qe) if with_along else math.nan), qn, qe


def forward_intersection(seg: PathSeg, pn: float, pe: float, l1_m: float, with_along: bool = True):
    """The intersection of the L1 circle with the segment's full line or circle that lies ahead
    in the segment's direction of travel, as (along-track [m], north, east), or None.

    Line: s = a + sqrt(L^2 - c^2). Circle: of the two intersections, symmetric about the line
    from the aircraft to the centre (unit u), the one ahead for a turn of sign d is
    f - d h perp(u), perp(u) = (-u_e, u_n), f the chord foot (see circle_intersections).
    with_along=False skips the along-track of an arc point (NaN; a loiter does not need it)."""
    found, s, n, e = _forward(seg, pn, pe, l1_m, with_along)
    return (s, n, e) if found else None


def _nearest(seg: PathSeg, pn: float, pe: float):
    """Nearest point of the full line / circle, (north, east) [m]: the fallback target when the
    L1 circle misses the segment."""
    if seg.is_arc:
        dn, de = pn - seg.center_n, pe - seg.center_e
        d = hypot(dn, de)
        r = abs(seg.radius_m)
        if d == 0.0:
            return seg.start_n, seg.start_e
        return seg.center_n + r * dn / d, seg.center_e + r * de / d
    a, _ = _line_geometry(seg, pn, pe)
    return seg.start_n + a * seg.t_n, seg.start_e + a * seg.t_e


def _nearest_point(seg: PathSeg, pn: float, pe: float) -> tuple[float, float]:
    """Nearest point [m] of the full line / circle (see _nearest)."""
    return _nearest(seg, pn, pe)


def _target(seg: PathSeg, pn: float, pe: float, l1_m: float, s_min: float, s_max: float):
    """The intersection furthest along the segment with along-track in [s_min, s_max], as
    (found, s, north, east)."""
    count, s0, n0, e0, s1, n1, e1 = _intersections(seg, pn, pe, l1_m)
    found, bs, bn, be = False, 0.0, 0.0, 0.0
    if count and s_min <= s0 <= s_max:
        found, bs, bn, be = True, s0, n0, e0
    if count and s_min <= s1 <= s_max and (not found or s1 > bs):
        found, bs, bn, be = True, s1, n1, e1
    return found, bs, bn, be


def _target_on(seg: PathSeg, pn: float, pe: float, l1_m: float, s_min: float, s_max: float):
    """(s, north, east) of _target, or None."""
    found, s, n, e = _target(seg, pn, pe, l1_m, s_min, s_max)
    return (s, n, e) if found else None


def _heading_fallback(vn: float, ve: float, ln: float, le: float, speed: float):
    """(vn, ve): a velocity of the minimum speed along the current one, or toward the target
    (ln, le) if it is zero."""
    v = hypot(vn, ve)
    if v > 0.0:
        return vn / v * speed, ve / v * speed
    los = hypot(ln, le)
    if los == 0.0:
        los = 1.0
    return ln / los * speed, le / los * speed


def follow_path_law(pn: float, pe: float, vn: float, ve: float, path, seg_index: int, l1_m: float, params,
                    lookahead_segments: int):
    """L1 path following along a plan of lines and arcs (thesis 4.2.2, eqs 2.2-2.4; Park, Deyst &
    How, AIAA-2004-4900, eq (1)): (accel [m/s^2], target n, e [m], xte [m], seg_index, done). See
    follow_path."""
    last = len(path) - 1
    i = seg_index
    seg = path[i]
    s_al, xte = _geometry(seg, pn, pe)
    while i < last and s_al >= seg.length_m:  # segment switching
        i += 1
        seg = path[i]
        s_al, xte = _geometry(seg, pn, pe)
    done = i == last and s_al >= seg.length_m
    found, ts, tn, te = _forward(seg, pn, pe, l1_m, True)
    if found and i < last and ts > seg.length_m:
        found = False  # the circle leaves the current segment past its end: the target is further on
        for j in range(i + 1, min(last, i + lookahead_segments) + 1):
            s_max = path[j].length_m if j < last else math.inf
            found, ts, tn, te = _target(path[j], pn, pe, l1_m, 0.0, s_max)
            if found:
                break
        if not found:  # short segments all inside the circle
            ts, tn, te, found = seg.length_m, seg.end_n, seg.end_e, True
    if not found:
        tn, te = _nearest(seg, pn, pe)
    if vn * vn + ve * ve < params.min_groundspeed_mps ** 2:
        vn, ve = _heading_fallback(vn, ve, tn - pn, te - pe, params.min_groundspeed_mps)
    return l1_accel(pn, pe, vn, ve, tn, te, l1_m), tn, te, xte, i, done


def follow_path(pn: float, pe: float, vn: float, ve: float, path: tuple[PathSeg, ...], seg_index: int,
                l1_m: float, params: GuidanceParams, lookahead_segments: int = 4) -> LateralCmd:
    """L1 path following along a plan of lines and arcs (thesis 4.2.2, eqs 2.2-2.4).

    pn, pe [m] position; vn, ve [m/s] ground velocity (L1 acts on ground velocity, so a steady
    wind becomes a crab); path from compile_path; seg_index the current segment (memory of the
    caller); l1_m the guidance distance L [m].
    Segment switching: advance while the along-track position passes the current segment's end.
    Target: the intersection of the circle of radius L about the aircraft with the current
    segment that lies furthest ahead; if that is past the segment end, the furthest intersection
    within one of the next segments; past the end of the plan, the last segment's continuation
    (line extended, arc continued); with no intersection at all, the nearest point of the current
    segment (continuous with the intersection as the circle becomes tangent)."""
    a, tn, te, xte, i, done = follow_path_core(pn, pe, vn, ve, path, seg_index, l1_m, params, lookahead_segments)
    return LateralCmd(bank_from_accel(a, params), a, tn, te, xte, i, done)


def follow_path_core(pn: float, pe: float, vn: float, ve: float, path: tuple[PathSeg, ...], seg_index: int,
                     l1_m: float, params: GuidanceParams, lookahead_segments: int = 4):
    """follow_path as a plain tuple (accel [m/s^2], target n, e [m], xte [m], seg_index, done):
    follow_path_law uncompiled."""
    a, tn, te, xte, i, done = follow_path_law(pn, pe, vn, ve, path, seg_index, l1_m, params, lookahead_segments)
    return a, tn, te, xte, i, done


def loiter(pn: float, pe: float, vn: float, ve: float, center_n: float, center_e: float, radius_m: float,
           l1_m: float, params: GuidanceParams) -> LateralCmd:
    """Loiter on the circle about (center_n, center_e) [m] of signed radius radius_m [m]
    (+ = clockwise seen from above = right turns).

    |R| >= L/2: L1 on the circle (target = intersection ahead; a = 2V^2/L sin(eta) equals V^2/R on
    the circle, so it flies the circle with zero steady error; Park, Deyst & How 2004).
    |R| < L/2 (no intersection ahead exists on the circle): PD on the radial error plus the
    centripetal term, a = dir (V_t^2 / R + K_x e + K_v e_dot), with wn = sqrt(2) V / L (the L1
    law's own linearised bandwidth), K_x = wn^2, K_v = 2 zeta wn; more than R outside the circle
    the L1 capture toward the nearest point is used when it turns less hard (as ArduPilot does)."""
    a, tn, te, xte = loiter_core(pn, pe, vn, ve, make_circle((center_n, center_e), radius_m), l1_m, params)
    return LateralCmd(bank_from_accel(a, params), a, tn, te, xte, 0, False)


def make_circle(center_ne_m, radius_m: float) -> PathSeg:
    """A full loiter circle as a PathSeg (centre [m], signed radius [m], + = clockwise)."""
    r = float(radius_m)
    if not abs(r) > 0.0:
        raise ValueError("loiter circle needs a nonzero radius")
    cn, ce = float(center_ne_m[0]), float(center_ne_m[1])
    n0, e0 = arc_point(cn, ce, r, 0.0)
    return PathSeg(True, n0, e0, n0, e0, math.nan, math.nan, cn, ce, r, 0.0, 0.0, TWO_PI, TWO_PI * abs(r))


def loiter_law(pn: float, pe: float, vn: float, ve: float, circle, l1_m: float, params, compiled: bool):
    """The loiter (see loiter; Park, Deyst & How, AIAA-2004-4900) on a make_circle circle:
    (status, accel [m/s^2], target n, e [m], xte [m]); the PD form for |R| < L/2 is uncompiled only
    (FALLBACK compiled)."""
    center_n, center_e, radius_m = circle.center_n, circle.center_e, circle.radius_m
    if vn * vn + ve * ve < params.min_groundspeed_mps ** 2:
        vn, ve = _heading_fallback(vn, ve, center_n - pn, center_e - pe, params.min_groundspeed_mps)
    r = abs(radius_m)
    dn, de = pn - center_n, pe - center_e
    d = math.sqrt(dn * dn + de * de)
    xte = (r - d) if radius_m > 0.0 else (d - r)
    direction = 1.0 if radius_m > 0.0 else -1.0
    if r >= 0.5 * l1_m:
        found, _, tn, te = _forward(circle, pn, pe, l1_m, False)
        if not found:
            tn, te = _nearest(circle, pn, pe)
        return OK, l1_accel(pn, pe, vn, ve, tn, te, l1_m), tn, te, xte
    if compiled:  # numba folds its V_t**2 into a multiply, CPython calls libm's pow
        return FALLBACK, 0.0, 0.0, 0.0, 0.0
    if d == 0.0:
        dn, de, d = 1.0, 0.0, 1.0
    un, ue = dn / d, de / d
    e_rad = d - r
    e_dot = vn * un + ve * ue
    vt = direction * (-vn * ue + ve * un)  # speed along the circle in its direction of travel
    v = hypot(vn, ve)
    wn = math.sqrt(2.0) * v / l1_m
    a_circ = direction * (max(vt, 0.0) ** 2 / r + wn * wn * e_rad + 2.0 * params.loiter_damping * wn * e_dot)
    tn, te = _nearest(circle, pn, pe)
    a = a_circ
    if e_rad > r:  # well outside: near the circle the nearest point is too close to aim at
        a_cap = l1_accel(pn, pe, vn, ve, tn, te, l1_m)
        if direction * a_cap < direction * a_circ:
            a = a_cap
    return OK, a, tn, te, xte


def loiter_core(pn: float, pe: float, vn: float, ve: float, circle: PathSeg, l1_m: float, params: GuidanceParams):
    """loiter as a plain tuple (accel [m/s^2], target n, e [m], xte [m]) on a make_circle circle:
    loiter_law uncompiled."""
    _, a, tn, te, xte = loiter_law(pn, pe, vn, ve, circle, l1_m, params, False)
    return a, tn, te, xte


# compiled in one namespace (gnc.jit): gnc.fcc's step calls these
LAWS = compile_laws(globals(), (
    "longitudinal_guidance", "l1_accel", "turn_efficiency_update", "scheduled_l1_m", "bank_from_accel",
    "_two_product", "hypot", "_line_geometry", "_arc_progress", "_geometry", "_intersections", "_forward",
    "_nearest", "_target", "_heading_fallback", "follow_path_law", "loiter_law"), subset={"_fmod": np.fmod})
