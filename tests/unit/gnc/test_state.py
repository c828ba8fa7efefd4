"""State types: the fast positional constructor and the plain-float cache of AircraftState."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from skyscout.gnc.state import AircraftState, SurfaceCmd, frozen_maker, state_floats


def _state(**kw) -> AircraftState:
    base = dict(t_s=1.5, pos_ned_m=np.array([10.0, -20.0, -100.0]), vel_ned_mps=np.array([13.0, 0.5, -0.1]),
                euler_rad=np.array([0.1, 0.05, -2.0]), omega_frd_radps=np.array([0.01, -0.02, 0.03]),
                airspeed_mps=13.2, alpha_rad=0.04, beta_rad=-0.01, accel_frd_mps2=np.array([0.1, 0.0, -9.8]))
    base.update(kw)
    return AircraftState(**base)


def test_frozen_maker_builds_the_same_objects_as_the_constructor():
    """GIVEN the positional makers WHEN called with every init field THEN the objects equal the
    dataclass constructor's, and the init=False cache defaults to None as in __init__."""
    make_cmd = frozen_maker(SurfaceCmd)
    assert make_cmd(0.1, -0.2, 0.3, 0.4) == SurfaceCmd(0.1, -0.2, 0.3, 0.4)
    s = _state()
    make = frozen_maker(AircraftState)
    m = make(s.t_s, s.pos_ned_m, s.vel_ned_mps, s.euler_rad, s.omega_frd_radps, s.airspeed_mps, s.alpha_rad,
             s.beta_rad, s.accel_frd_mps2)
    assert m == s and m.floats is None and s.floats is None
    f = state_floats(s)
    assert make(s.t_s, s.pos_ned_m, s.vel_ned_mps, s.euler_rad, s.omega_frd_radps, s.airspeed_mps, s.alpha_rad,
                s.beta_rad, s.accel_frd_mps2, f).floats == f


def test_state_floats_are_the_array_values_in_order():
    s = _state()
    f = state_floats(s)
    assert all(type(x) is float for x in f)
    assert f == tuple(np.concatenate([s.pos_ned_m, s.vel_ned_mps, s.euler_rad, s.omega_frd_radps]).tolist())


def test_replace_drops_the_cache_so_it_is_never_stale():
    """Regression guard: a copied cache would give the FCC the old position after
    dataclasses.replace(state, pos_ned_m=...)."""
    s = _state()
    cached = frozen_maker(AircraftState)(s.t_s, s.pos_ned_m, s.vel_ned_mps, s.euler_rad, s.omega_frd_radps,
                                         s.airspeed_mps, s.alpha_rad, s.beta_rad, s.accel_frd_mps2, state_floats(s))
    moved = dataclasses.replace(cached, pos_ned_m=np.array([0.0, 0.0, -50.0]))
    assert moved.floats is None
    assert state_floats(moved)[:3] == (0.0, 0.0, -50.0)


def test_is_finite_sees_a_nan_with_and_without_the_cache():
    bad = _state(euler_rad=np.array([0.0, math.nan, 0.0]))
    assert not bad.is_finite()
    cached = frozen_maker(AircraftState)(bad.t_s, bad.pos_ned_m, bad.vel_ned_mps, bad.euler_rad,
                                         bad.omega_frd_radps, bad.airspeed_mps, bad.alpha_rad, bad.beta_rad,
                                         bad.accel_frd_mps2, state_floats(bad))
    assert not cached.is_finite()
    assert not _state(airspeed_mps=math.inf).is_finite()
    assert _state().is_finite()
