"""sim.core.plant: the flight envelope that ends a run, the stall included."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from skyscout.gnc.state import AircraftState, SurfaceCmd
from skyscout.sim.core.plant import STATUS_ENVELOPE, Envelope, InitialCondition, flight_envelope, step_fault

IC = InitialCondition(pos_ne_m=(0.0, 0.0), alt_m=100.0, heading_rad=0.0, airspeed_mps=13.0)
CMD = SurfaceCmd(0.0, 0.0, 0.0, 0.3)


def _state(airspeed_mps: float, alpha_deg: float) -> AircraftState:
    return AircraftState(0.0, np.array([0.0, 0.0, -100.0]), np.array([airspeed_mps, 0.0, 0.0]), np.zeros(3),
                         np.zeros(3), airspeed_mps, math.radians(alpha_deg))


def test_a_plant_without_a_stall_angle_stalls_below_its_stall_speed_alone():
    """The linear surrogate (stall_airspeed_mps, no stall_alpha_rad): below the speed, whatever alpha."""
    env = flight_envelope(SimpleNamespace(stall_airspeed_mps=7.66), Envelope())
    assert env.min_airspeed_mps == 7.66
    assert step_fault(CMD, _state(7.6, 2.0), IC, env) == STATUS_ENVELOPE
    assert step_fault(CMD, _state(7.7, 2.0), IC, env) is None


@pytest.mark.parametrize("airspeed_mps, alpha_deg, status", [
    (7.0, 3.0, None),  # a gust took the airspeed for a moment: the wing flies
    (7.0, 15.0, STATUS_ENVELOPE),  # slow and at the stall angle: stalled
    (7.0, 20.0, STATUS_ENVELOPE),
    (9.0, 16.0, None),  # above the stall speed (a vertical gust): not ended here
    (3.9, 3.0, STATUS_ENVELOPE),  # below the envelope's floor: ended whatever alpha
])
def test_a_plant_with_a_stall_angle_stalls_only_slow_and_past_it(airspeed_mps, alpha_deg, status):
    """JSBSim (stall_airspeed_mps and stall_alpha_rad): below the stall speed only with alpha at or past
    the wing's stall angle (a moderate-turbulence campaign run ended at its first step on the speed
    alone); the envelope's own floor still ends any run."""
    env = flight_envelope(SimpleNamespace(stall_airspeed_mps=7.66, stall_alpha_rad=math.radians(15.0)), Envelope())
    assert env.min_airspeed_mps == Envelope().min_airspeed_mps
    assert step_fault(CMD, _state(airspeed_mps, alpha_deg), IC, env) == status
