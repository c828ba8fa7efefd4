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
from dataclasses import dataclass, field

import numpy as np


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
        total = (sum(self.pos_ned_m.tolist()) + sum(self.vel_ned_mps.tolist()) + sum(self.euler_rad.tolist())
                 + sum(self.omega_frd_radps.tolist()) + self.airspeed_mps + self.alpha_rad + self.beta_rad)
        return math.isfinite(total)


@dataclass(frozen=True, slots=True)
class SurfaceCmd:
    """Actuator commands; signs as in the module docstring."""

    aileron_rad: float = 0.0
    elevator_rad: float = 0.0
    rudder_rad: float = 0.0
    throttle_norm: float = 0.0

    def is_finite(self) -> bool:
        return math.isfinite(self.aileron_rad + self.elevator_rad + self.rudder_rad + self.throttle_norm)
