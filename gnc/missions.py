"""The onboard configuration the uplink sets (thesis Table 4.2) and the missions of thesis 4.2.3.

Missions: 0 manual (hold trim), 1 bank hold at target phi, 2 line north through the origin
(flown north or south as the aircraft heads when the mission starts), 3 loiter about the origin
with radius loiter R, 4 follow the planned path, then loiter at the goal.
Local NED [m], radians inside; the uplink's degrees are converted in gnc/uplink.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from skyscout.gnc.autopilot import AutopilotGains
from skyscout.gnc.frames import ZeroLlh
from skyscout.gnc.guidance import PathSeg, make_line

MISSION_MANUAL = 0
MISSION_BANK_HOLD = 1
MISSION_LINE_NORTH = 2
MISSION_LOITER = 3
MISSION_PLAN = 4
MISSIONS = (MISSION_MANUAL, MISSION_BANK_HOLD, MISSION_LINE_NORTH, MISSION_LOITER, MISSION_PLAN)

# Half-length of the mission-2 line [m]: "infinite" for any flight on a 1-10 km site.
_LINE_HALF_LENGTH_M = 1.0e6


@dataclass(frozen=True, slots=True)
class OnboardConfig:
    """The decoded uplink fields (thesis Table 4.2), SI and radians.

    mission: 0..4 (see module docstring).
    guidance_l_m: L1 guidance distance L [m]. The thesis fixed 50 m from its flight tests; on
      this project's plants 30 m holds the path targets (XTE max 3.4 m on R = 60 m arcs on the
      linear plant, 1.2 m on JSBSim, against 9.7 m and 4.8 m at 50 m), hence the default. It is
      the distance at the cruise airspeed: the FCC flies L Vg / V_cruise (constant L1 period,
      gnc.guidance.scheduled_l1_m) unless GuidanceParams.l1_speed_schedule is off.
    rudder_trim_rad: added to the rudder command [rad].
    target_height_m: height held in automatic missions [m] above the zero-LLH height.
    target_phi_rad: bank held in mission 1 [rad] (+ = right).
    loiter_r_m: loiter radius [m], signed: + = clockwise seen from above (right turns), - = left.
    zero_lat_deg, zero_lon_deg, zero_alt_m: origin of the local frame (the "zero LLH").
    beta_gain: sideslip-to-rudder gain of eq 2.12 [rad/rad] (flown as AutopilotGains.beta_kp).
    cruise_vel_mps: speed command [m/s] (thesis: 13).
    vel_kp [throttle per m/s], vel_ki [throttle per m]: speed-hold gains of eq 2.6 (flown as
      AutopilotGains.speed_kp_norm_per_mps and speed_ki_norm_per_m; see flown_gains).
    formation_k: carried for the packet, unused (formation flight is not part of the thesis)."""

    mission: int = MISSION_MANUAL
    guidance_l_m: float = 30.0
    rudder_trim_rad: float = 0.0
    target_height_m: float = 100.0
    target_phi_rad: float = math.radians(20.0)
    loiter_r_m: float = 100.0
    zero_lat_deg: float = 37.20
    zero_lon_deg: float = 126.83
    zero_alt_m: float = 0.0
    beta_gain: float = 1.0
    cruise_vel_mps: float = 13.0
    vel_kp: float = 0.08
    vel_ki: float = 0.03
    formation_k: float = 0.0

    @property
    def zero_llh(self) -> ZeroLlh:
        return ZeroLlh(self.zero_lat_deg, self.zero_lon_deg, self.zero_alt_m)


# The uplink's gains and the AutopilotGains fields they set: the one place where the packet's names
# (Table 4.2) meet the autopilot's. In the air the uplinked value is the one flown.
UPLINK_GAINS = (("vel_kp", "speed_kp_norm_per_mps"), ("vel_ki", "speed_ki_norm_per_m"), ("beta_gain", "beta_kp"))


def flown_gains(cfg: OnboardConfig, gains: AutopilotGains) -> AutopilotGains:
    """The autopilot gains the FCC flies: gains with the uplinked ones of cfg (UPLINK_GAINS) in
    place. The uplink's rudder trim is not a gain: it stays cfg.rudder_trim_rad."""
    return replace(gains, **{gain: getattr(cfg, field) for field, gain in UPLINK_GAINS})


@dataclass(frozen=True, slots=True)
class FieldSpec:
    """How one OnboardConfig field travels: its packet/JSON name and unit, the scale from the
    packet unit to the internal one, and the valid range in packet units (inclusive)."""

    attr: str
    key: str  # JSON key, with the human-facing unit
    to_internal: float
    lo: float
    hi: float
    is_int: bool = False


# The packet's field order after the header (Table 4.2) and the valid ranges: these define the
# protocol, they are not tunables. Ranges in packet units (degrees, metres, m/s).
FIELDS = (
    FieldSpec("mission", "mission", 1.0, 0, 4, True),
    FieldSpec("guidance_l_m", "guidance_l_m", 1.0, 5.0, 500.0),
    FieldSpec("rudder_trim_rad", "rudder_trim_deg", math.pi / 180.0, -15.0, 15.0),
    FieldSpec("target_height_m", "target_height_m", 1.0, 10.0, 3000.0),
    FieldSpec("target_phi_rad", "target_phi_deg", math.pi / 180.0, -60.0, 60.0),
    FieldSpec("loiter_r_m", "loiter_r_m", 1.0, -5000.0, 5000.0),
    FieldSpec("zero_lat_deg", "zero_lat_deg", 1.0, -90.0, 90.0),
    FieldSpec("zero_lon_deg", "zero_lon_deg", 1.0, -180.0, 180.0),
    FieldSpec("zero_alt_m", "zero_alt_m", 1.0, -500.0, 9000.0),
    FieldSpec("beta_gain", "beta_gain", 1.0, 0.0, 10.0),
    FieldSpec("cruise_vel_mps", "cruise_vel_mps", 1.0, 5.0, 40.0),
    FieldSpec("vel_kp", "vel_kp", 1.0, 0.0, 2.0),
    FieldSpec("vel_ki", "vel_ki", 1.0, 0.0, 2.0),
    FieldSpec("formation_k", "formation_k", 1.0, -1000.0, 1000.0),
)
MIN_LOITER_RADIUS_M = 10.0  # |loiter R| below this is rejected: tighter than any bank limit allows


def check_value(spec: FieldSpec, value) -> str | None:
    """The problem with one field's value in packet units, or None: `key: reason (got value)`."""
    if spec.is_int:
        if isinstance(value, bool) or not isinstance(value, int):
            return f"{spec.key}: must be an integer (got {value!r})"
        if spec.attr == "mission" and value not in MISSIONS:
            return f"{spec.key}: unknown mission, expected one of 0..4 (got {value!r})"
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return f"{spec.key}: must be a number (got {value!r})"
    v = float(value)
    if not math.isfinite(v):
        return f"{spec.key}: must be finite (got {value!r})"
    tol = 1e-9 * max(1.0, abs(spec.lo), abs(spec.hi))  # degree/radian round trips land 1 ulp outside
    if not (spec.lo - tol <= v <= spec.hi + tol):
        return f"{spec.key}: out of range [{spec.lo:g}, {spec.hi:g}] (got {value!r})"
    if spec.attr == "loiter_r_m" and abs(v) < MIN_LOITER_RADIUS_M:
        return f"{spec.key}: |radius| must be at least {MIN_LOITER_RADIUS_M:g} m, sign = direction (got {value!r})"
    return None


def line_north(heading_rad: float) -> PathSeg:
    """Mission 2's path: the north-south line through the origin, flown north when the aircraft
    heads north-ish (|heading| <= 90 deg) when the mission starts, else south."""
    sign = 1.0 if math.cos(heading_rad) >= 0.0 else -1.0
    return make_line((-sign * _LINE_HALF_LENGTH_M, 0.0), (sign * _LINE_HALF_LENGTH_M, 0.0))


def goal_loiter_center(path: tuple[PathSeg, ...], loiter_r_m: float) -> tuple[float, float, float]:
    """Mission 4's loiter circle at the goal: (centre north, centre east, signed radius) [m].

    The circle passes through the goal tangent to the arrival heading, so the aircraft rolls into
    it without a capture; its direction is that of the plan's last turn (right if it has none) and
    its radius |loiter R|."""
    last = path[-1]
    direction = 1.0
    for seg in reversed(path):
        if seg.is_arc:
            direction = 1.0 if seg.radius_m > 0.0 else -1.0
            break
    rho = direction * abs(loiter_r_m)
    h = last.end_heading_rad
    # centre = goal + rho * (right normal of the heading) = goal + rho (-sin h, cos h)
    return last.end_n - rho * math.sin(h), last.end_e + rho * math.cos(h), rho
