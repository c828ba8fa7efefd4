"""The one plant interface that both the JSBSim model and the identified linear surrogate implement.

Frames and units as gnc/state.py: local NED at the scenario origin, SI units, radians.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from skyscout.gnc.state import AircraftState, SurfaceCmd, frozen_maker


@dataclass(frozen=True, slots=True)
class InitialCondition:
    """Where and how a flight starts. Ground is flat at the origin height unless terrain_alt_m says."""

    pos_ne_m: tuple[float, float]
    alt_m: float  # above the origin (positive up)
    heading_rad: float  # clockwise from north
    airspeed_mps: float  # true airspeed
    origin_lat_deg: float = 37.20
    origin_lon_deg: float = 126.83
    origin_alt_m: float = 0.0  # height of the origin above mean sea level
    terrain_alt_m: float = 0.0  # ground height above the origin (for AGL and ground impact)
    roll_rad: float = 0.0
    # Mean wind at the start (the velocity of the air mass, NED, toward-direction): both plants
    # start trimmed in it, so a flight in wind does not begin with a wind step.
    wind_ned_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True, slots=True)
class AirSample:
    """The air the aircraft flies through over one plant step, as the wind model produced it.

    vel_ned_mps is the velocity of the air mass (the direction it blows toward), mean plus
    turbulence plus gusts. omega_frd_radps is the rotational turbulence (p, q, r of the air)."""

    vel_ned_mps: np.ndarray = field(default_factory=lambda: np.zeros(3))
    omega_frd_radps: np.ndarray = field(default_factory=lambda: np.zeros(3))


CALM = AirSample()

# A lockstep batch's state rows (float64), the AircraftState fields in order: what
# LinearPlantBatch and JsbsimPlantBatch step and sim.loop.batch reads.
OUT_COLUMNS = ("pos_n_m", "pos_e_m", "pos_d_m", "vel_n_mps", "vel_e_mps", "vel_d_mps",
               "roll_rad", "pitch_rad", "heading_rad", "p_radps", "q_radps", "r_radps",
               "accel_x_mps2", "accel_y_mps2", "accel_z_mps2", "airspeed_mps", "alpha_rad", "beta_rad", "t_s")
N_OUT = len(OUT_COLUMNS)
_make_state = frozen_maker(AircraftState)  # AircraftState(...) positionally, ~2.5x faster


def state_row(s: AircraftState) -> tuple:
    """The floats of state s as one batch state row (OUT_COLUMNS): row_state's inverse."""
    return (*s.pos_ned_m.tolist(), *s.vel_ned_mps.tolist(), *s.euler_rad.tolist(), *s.omega_frd_radps.tolist(),
            *s.accel_frd_mps2.tolist(), s.airspeed_mps, s.alpha_rad, s.beta_rad, s.t_s)


def row_state(out: np.ndarray, i: int) -> AircraftState:
    """Aircraft i's AircraftState from a batch's state rows out (N, N_OUT) (a copy of its row)."""
    o = np.array(out[i], dtype=float)
    f = o.tolist()
    return _make_state(f[18], o[0:3], o[3:6], o[6:9], o[9:12], f[15], f[16], f[17], o[12:15], tuple(f[:12]))


class Plant(Protocol):
    """A simulated aircraft. `JsbsimPlant` and `LinearPlant` are the implementations.

    A plant may also have stall_airspeed_mps [m/s], the 1 g stall speed of the aircraft (the linear
    surrogate's from data; JSBSim's measured on its model at reset(), since the stalled propeller
    airframe mushes rather than departs): flight_envelope ends its flights below it."""

    name: str

    def reset(self, ic: InitialCondition) -> AircraftState:
        """Trim at the initial condition and return the initial state."""
        ...

    def step(self, cmd: SurfaceCmd, air: AirSample, dt_s: float) -> AircraftState:
        """Advance by dt_s [s] (a multiple of the plant's own step) holding cmd and air."""
        ...

    def trim_cmd(self) -> SurfaceCmd:
        """The actuator commands that hold the trim found by reset()."""
        ...


# Flight statuses, as metrics.json reports them (docs/interface.md).
STATUS_OK = "ok"
STATUS_NO_PATH = "no_path"
STATUS_CRASH_GROUND = "crash_ground"
STATUS_CRASH_OBSTACLE = "crash_obstacle"
STATUS_NONFINITE = "nonfinite"
STATUS_TIMEOUT = "timeout"
STATUS_ENVELOPE = "envelope"  # attitude or airspeed outside the flight envelope
STATUS_LEFT_EXTENT = "left_extent"  # beyond the map extent by more than a loiter radius (sim.loop.closed_loop)
STATUS_GOAL_MISSED = "goal_missed"  # mission 4 flew its plan to the end but never came within the goal radius


@dataclass(frozen=True, slots=True)
class Envelope:
    """Limits beyond which a run is ended: JSBSim keeps integrating garbage otherwise."""

    max_roll_rad: float = np.radians(80.0)
    max_pitch_rad: float = np.radians(60.0)
    min_airspeed_mps: float = 4.0
    max_airspeed_mps: float = 40.0
    # stalled: below this 1 g stall speed, raised by the bank's load factor (stall_speed_mps), with
    # alpha at or past stall_alpha_rad (-inf: whatever alpha)
    stall_airspeed_mps: float = 0.0
    stall_alpha_rad: float = -math.inf


def stall_speed_mps(stall_1g_mps: float, roll_rad: float) -> float:
    """The stall speed [m/s] in a level coordinated turn at bank roll_rad: the wing carries the
    load factor n = 1 / cos(roll), and at the stall angle lift grows as V^2, so V_s sqrt(n)
    (e.g. Anderson, Introduction to Flight, the turning-flight load factor). The flight envelope
    limits the bank to well short of 90 deg."""
    return stall_1g_mps / math.sqrt(abs(math.cos(roll_rad)))


def flight_envelope(plant, envelope: Envelope) -> Envelope:
    """envelope with the plant's own stall (its 1 g stall_airspeed_mps, if it has one above
    envelope.min_airspeed_mps): a flight ends below that speed raised by the bank's load factor
    (stall_speed_mps; measured: JSBSim broke in mission 1's 22 deg bank at 7.68 m/s, above the 1 g
    7.66, and dived into the ground). A plant that also has a stall_alpha_rad (JSBSim: its wing's
    stall angle) is stalled below that speed only with alpha at or past that angle: a gust that
    drops the airspeed for a moment (moderate turbulence, with the aircraft's attitude unchanged)
    does not stall the wing. A plant without one (the linear surrogate, whose alpha far from trim
    means little) ends below the speed alone."""
    v = getattr(plant, "stall_airspeed_mps", None)
    if v is None or not v > envelope.min_airspeed_mps:
        return envelope
    a = getattr(plant, "stall_alpha_rad", None)
    return dataclasses.replace(envelope, stall_airspeed_mps=float(v),
                               stall_alpha_rad=-math.inf if a is None else float(a))


def step_fault(cmd: SurfaceCmd, state: AircraftState, ic: InitialCondition,
               envelope: Envelope = Envelope()) -> str | None:
    """The status that ends the run after this step, or None while the flight is healthy.

    Called by the loop after every plant step, for both plants, so a NaN command or a ground
    impact is caught within one step instead of surfacing seconds later as NaN."""
    if not cmd.is_finite() or not state.is_finite():
        return STATUS_NONFINITE
    if -float(state.pos_ned_m[2]) - ic.terrain_alt_m <= 0.0:
        return STATUS_CRASH_GROUND
    roll, pitch, _ = state.euler_rad.tolist()
    if abs(roll) > envelope.max_roll_rad or abs(pitch) > envelope.max_pitch_rad:
        return STATUS_ENVELOPE
    if not (envelope.min_airspeed_mps <= state.airspeed_mps <= envelope.max_airspeed_mps):
        return STATUS_ENVELOPE
    if (state.airspeed_mps < stall_speed_mps(envelope.stall_airspeed_mps, roll)
            and state.alpha_rad >= envelope.stall_alpha_rad):
        return STATUS_ENVELOPE
    return None
