"""sim.core.plant: the flight envelope that ends a run, the stall included."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from skyscout.gnc.state import AircraftState, SurfaceCmd
from skyscout.sim.core.plant import (
    STATUS_ENVELOPE,
    Envelope,
    InitialCondition,
    flight_envelope,
    stall_speed_mps,
    step_fault,
)

IC = InitialCondition(pos_ne_m=(0.0, 0.0), alt_m=100.0, heading_rad=0.0, airspeed_mps=13.0)
CMD = SurfaceCmd(0.0, 0.0, 0.0, 0.3)


def _state(airspeed_mps: float, alpha_deg: float, roll_deg: float = 0.0) -> AircraftState:
    return AircraftState(0.0, np.array([0.0, 0.0, -100.0]), np.array([airspeed_mps, 0.0, 0.0]),
                         np.array([math.radians(roll_deg), 0.0, 0.0]), np.zeros(3), airspeed_mps,
                         math.radians(alpha_deg))


def test_a_plant_without_a_stall_angle_stalls_below_its_stall_speed_alone():
    """The linear surrogate (stall_airspeed_mps, no stall_alpha_rad): below the speed, whatever alpha."""
    env = flight_envelope(SimpleNamespace(stall_airspeed_mps=7.66), Envelope())
    assert env.stall_airspeed_mps == 7.66 and env.min_airspeed_mps == Envelope().min_airspeed_mps
    assert step_fault(CMD, _state(7.6, 2.0), IC, env) == STATUS_ENVELOPE
    assert step_fault(CMD, _state(7.7, 2.0), IC, env) is None


@pytest.mark.parametrize("plant", [SimpleNamespace(stall_airspeed_mps=7.66),
                                   SimpleNamespace(stall_airspeed_mps=7.66, stall_alpha_rad=math.radians(15.0))])
def test_the_stall_speed_grows_with_the_bank_s_load_factor(plant):
    """GIVEN either plant's stall WHEN banked THEN the flight ends below V_s sqrt(1 / cos(bank)): 7.95 m/s
    at 22 deg, 10.83 m/s at 60 deg (JSBSim broke in mission 1's 22 deg bank at 7.68 m/s, above the 1 g
    stall speed, and dived into the ground), not above it, and wings level at the 1 g speed."""
    env = flight_envelope(plant, Envelope())
    assert stall_speed_mps(7.66, math.radians(22.0)) == pytest.approx(7.955, abs=1e-3)
    assert stall_speed_mps(7.66, math.radians(-60.0)) == pytest.approx(7.66 * math.sqrt(2.0), rel=1e-12)
    for roll_deg, v_mps, status in ((22.0, 7.9, STATUS_ENVELOPE), (-22.0, 7.9, STATUS_ENVELOPE), (22.0, 8.0, None),
                                    (60.0, 10.8, STATUS_ENVELOPE), (60.0, 10.9, None), (0.0, 7.7, None)):
        assert step_fault(CMD, _state(v_mps, 16.0, roll_deg), IC, env) == status, (roll_deg, v_mps)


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
