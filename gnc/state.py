"""State and command types shared by the plants, the sensors, guidance and the autopilot.

Frames: world = local NED at the scenario origin (north, east, down); body = FRD.
Heading/yaw is clockwise from north, wrapped to [-pi, pi). Positive bank = right wing down.
Surface sign conventions (stated once, here):
  aileron_rad  > 0 rolls right (positive rolling moment, right wing down)
  elevator_rad > 0 is trailing edge down: nose-down pitching moment (M_de < 0)
  rudder_rad   > 0 is trailing edge left: nose-left yawing moment (N_dr < 0)
  throttle_norm in [0, 1]
"""

from __future__ import annotations

import math
from dataclasses import MISSING, dataclass, field, fields

import numpy as np


def frozen_maker(cls):
    """A positional constructor for a frozen slots dataclass that sets the slots directly.

    Same object as cls(*values) for a class whose __init__ only assigns (no __post_init__, every
    init field given), about 2.5x faster: the FCC, the plants and the sensors build their states
    and commands with it every 20 ms step. Fields with init=False and a plain default come last,
    as optional parameters (AircraftState.floats)."""
    init = [f.name for f in fields(cls) if f.init]
    extra = [f for f in fields(cls) if not f.init]
    if any(f.default is MISSING for f in extra):
        raise TypeError(f"{cls.__name__}: an init=False field without a plain default")
    ns = {"_new": object.__new__, "_cls": cls}
    params = init + [f"{f.name}=_default_{f.name}" for f in extra]
    body = [f"def make({', '.join(params)}):", "    o = _new(_cls)"]
    for f in extra:
        ns[f"_default_{f.name}"] = f.default
    for n in init + [f.name for f in extra]:
        ns[f"_set_{n}"] = cls.__dict__[n].__set__
        body.append(f"    _set_{n}(o, {n})")
    body.append("    return o")
    exec("\n".join(body), ns)  # noqa: S102 - generated from the dataclass's own field names
    return ns["make"]


def _vec3(x) -> np.ndarray:
    a = np.asarray(x, dtype=float).reshape(3)
    return a


@dataclass(frozen=True, slots=True)
class AircraftState:
    """Rigid-body state of the aircraft (truth from a plant, or an estimate from the sensors)."""

    t_s: float
    pos_ned_m: np.ndarray  # (3,) position in local NED; alt_m = -pos_ned_m[2]
    vel_ned_mps: np.ndarray  # (3,) inertial (ground) velocity in NED
    euler_rad: np.ndarray  # (3,) roll, pitch, yaw (yaw = heading, clockwise from north)
    omega_frd_radps: np.ndarray  # (3,) body rates p, q, r
    airspeed_mps: float  # true airspeed
    alpha_rad: float = 0.0  # angle of attack
    beta_rad: float = 0.0  # sideslip, positive = air from the right
    accel_frd_mps2: np.ndarray = field(default_factory=lambda: np.zeros(3))  # specific force
    # The twelve values of pos_ned_m, vel_ned_mps, euler_rad, omega_frd_radps as Python floats, in
    # that order, when whoever built the state had them (the plants, the sensors), else None; the
    # per-step consumers read them instead of converting the arrays again (state_floats). Not an
    # __init__ argument, so dataclasses.replace() drops it instead of copying stale values.
    floats: tuple | None = field(default=None, init=False, repr=False, compare=False)

    @property
    def alt_m(self) -> float:
        return float(-self.pos_ned_m[2])

    @property
    def roll_rad(self) -> float:
        return float(self.euler_rad[0])

    @property
    def pitch_rad(self) -> float:
        return float(self.euler_rad[1])

    @property
    def heading_rad(self) -> float:
        return float(self.euler_rad[2])

    @property
    def groundspeed_mps(self) -> float:
        return float(np.hypot(self.vel_ned_mps[0], self.vel_ned_mps[1]))

    @property
    def course_rad(self) -> float:
        """Ground-track course, clockwise from north."""
        return float(np.arctan2(self.vel_ned_mps[1], self.vel_ned_mps[0]))

    def is_finite(self) -> bool:
        # One sum is non-finite iff some term is (NaN or inf propagate); this runs every step, and
        # plain float sums cost a tenth of per-array np.isfinite(...).all() calls.
        f = self.floats
        if f is None:
            f = (self.pos_ned_m.tolist() + self.vel_ned_mps.tolist() + self.euler_rad.tolist()
                 + self.omega_frd_radps.tolist())
        return math.isfinite(sum(f) + self.airspeed_mps + self.alpha_rad + self.beta_rad)


def state_floats(s: AircraftState) -> tuple:
    """(pn, pe, pd, vn, ve, vd, roll, pitch, yaw, p, q, r) of s as Python floats: its cached
    AircraftState.floats, or converted from the arrays."""
    f = s.floats
    if f is None:
        f = tuple(s.pos_ned_m.tolist() + s.vel_ned_mps.tolist() + s.euler_rad.tolist() + s.omega_frd_radps.tolist())
    return f


@dataclass(frozen=True, slots=True)
class SurfaceCmd:
    """Actuator commands; signs as in the module docstring."""

    aileron_rad: float = 0.0
    elevator_rad: float = 0.0
    rudder_rad: float = 0.0
    throttle_norm: float = 0.0

    def is_finite(self) -> bool:
        return math.isfinite(self.aileron_rad + self.elevator_rad + self.rudder_rad + self.throttle_norm)
