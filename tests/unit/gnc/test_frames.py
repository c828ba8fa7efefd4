"""skyscout.gnc.frames: angle wrapping, zero-LLH <-> local NED, body-to-NED rotation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from skyscout.gnc.frames import ZeroLlh, angle_diff, llh_to_ned, ned_from_frd, ned_to_llh, wrap_angle

ZERO = ZeroLlh(37.20, 126.83, 12.0)


def test_wrap_angle_lands_in_half_open_interval_and_keeps_the_direction():
    # GIVEN seeded random angles over many turns
    rng = np.random.default_rng(7)
    for a in rng.uniform(-50.0, 50.0, 2000):
        w = wrap_angle(float(a))
        # THEN the result is in [-pi, pi) and differs by a whole number of turns (1e-9 rad: fmod)
        assert -math.pi <= w < math.pi
        turns = (a - w) / (2.0 * math.pi)
        assert turns == pytest.approx(round(turns), abs=1e-9)
    assert wrap_angle(math.pi) == -math.pi
    assert wrap_angle(-math.pi) == -math.pi
    assert angle_diff(math.radians(-179.0), math.radians(179.0)) == pytest.approx(math.radians(2.0), abs=1e-12)


def test_llh_round_trip_within_the_site():
    # GIVEN random local points within 5 km and 500 m of height
    rng = np.random.default_rng(7)
    for n, e, d in rng.uniform([-5000, -5000, -500], [5000, 5000, 100], (200, 3)):
        lat, lon, h = ned_to_llh(n, e, d, ZERO)
        # THEN converting back gives the point again (1e-6 m: double rounding of degrees)
        np.testing.assert_allclose(llh_to_ned(lat, lon, h, ZERO), (n, e, d), atol=1e-6)


def test_one_millidegree_has_the_wgs84_lengths_at_37_deg():
    # GIVEN the origin at 37.2 N WHEN moving 0.001 deg north / east
    n, _, _ = llh_to_ned(ZERO.lat_deg + 0.001, ZERO.lon_deg, ZERO.alt_m, ZERO)
    _, e, _ = llh_to_ned(ZERO.lat_deg, ZERO.lon_deg + 0.001, ZERO.alt_m, ZERO)
    # THEN the distances are those of the WGS-84 series for a degree at 37.2 deg
    # (110981.4 m and 88774.6 m per degree; 2 mm: the series' own truncation plus 12 m of height)
    phi = math.radians(37.2)
    per_deg_lat = 111132.92 - 559.82 * math.cos(2 * phi) + 1.175 * math.cos(4 * phi)
    per_deg_lon = 111412.84 * math.cos(phi) - 93.5 * math.cos(3 * phi) + 0.118 * math.cos(5 * phi)
    assert n == pytest.approx(per_deg_lat * 0.001, abs=2e-3)
    assert e == pytest.approx(per_deg_lon * 0.001, abs=2e-3)
    # and height above the origin is minus down
    assert llh_to_ned(ZERO.lat_deg, ZERO.lon_deg, ZERO.alt_m + 30.0, ZERO)[2] == pytest.approx(-30.0)


def test_ned_from_frd_is_a_rotation_with_the_project_signs():
    rng = np.random.default_rng(7)
    for r, p, y in rng.uniform([-math.pi, -1.5, -math.pi], [math.pi, 1.5, math.pi], (50, 3)):
        m = ned_from_frd(r, p, y)
        # THEN orthonormal with det +1 (1e-12: rounding)
        np.testing.assert_allclose(m @ m.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(m) == pytest.approx(1.0, abs=1e-12)
    # heading 90 deg: body forward points east
    np.testing.assert_allclose(ned_from_frd(0.0, 0.0, math.pi / 2) @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    # positive bank = right wing down: the body y axis gains a downward component
    assert (ned_from_frd(0.3, 0.0, 0.0) @ [0, 1, 0])[2] > 0.0
    # positive pitch = nose up: the body x axis points up (negative down)
    assert (ned_from_frd(0.0, 0.2, 0.0) @ [1, 0, 0])[2] < 0.0


def _ecef_m(lat_deg: float, lon_deg: float, h_m: float) -> np.ndarray:
    """WGS-84 geodetic to Earth-centred Earth-fixed [m] (the textbook formulae, written out here)."""
    a, f = 6378137.0, 1.0 / 298.257223563
    e2 = f * (2.0 - f)
    lat, lon = math.radians(lat_deg), math.radians(lon_deg)
    n = a / math.sqrt(1.0 - e2 * math.sin(lat) ** 2)
    return np.array([(n + h_m) * math.cos(lat) * math.cos(lon), (n + h_m) * math.cos(lat) * math.sin(lon),
                     (n * (1.0 - e2) + h_m) * math.sin(lat)])


def _ned_by_ecef_m(lat_deg: float, lon_deg: float, h_m: float, zero: ZeroLlh) -> np.ndarray:
    """North, east, down [m] of a point about zero, by the exact ECEF difference rotated to NED."""
    d = _ecef_m(lat_deg, lon_deg, h_m) - _ecef_m(zero.lat_deg, zero.lon_deg, zero.alt_m)
    la, lo = math.radians(zero.lat_deg), math.radians(zero.lon_deg)
    ned_from_ecef = np.array([[-math.sin(la) * math.cos(lo), -math.sin(la) * math.sin(lo), math.cos(la)],
                              [-math.sin(lo), math.cos(lo), 0.0],
                              [-math.cos(la) * math.cos(lo), -math.cos(la) * math.sin(lo), -math.sin(la)]])
    return ned_from_ecef @ d


def test_metres_north_and_east_are_the_wgs84_degrees_at_the_site():
    # GIVEN the thesis's site at 37.20 N, 12 m above MSL, and points a few metres away
    for n, e, d in [(5.0, 0.0, 0.0), (0.0, 5.0, 0.0), (-3.0, 4.0, -2.0), (10.0, -10.0, 2.0)]:
        lat, lon, h = ned_to_llh(n, e, d, ZERO)
        # THEN the exact ECEF geometry puts them where they were (2e-5 m: the tangent plane drops
        # below the ellipsoid by r^2 / 2R = 1.6e-5 m at r = 14 m, and its radii are the origin's)
        np.testing.assert_allclose(_ned_by_ecef_m(lat, lon, h, ZERO), (n, e, d), atol=2e-5)
    # AND 1 m north / east is 1 / (R_N + h0) and 1 / ((R_E + h0) cos lat) rad, the WGS-84 radii
    s2 = math.sin(math.radians(37.20)) ** 2
    e2 = (1.0 / 298.257223563) * (2.0 - 1.0 / 298.257223563)
    r_n, r_e = 6378137.0 * (1 - e2) / (1 - e2 * s2) ** 1.5, 6378137.0 / math.sqrt(1 - e2 * s2)
    lat, lon, _ = ned_to_llh(1.0, 1.0, 0.0, ZERO)
    assert lat - ZERO.lat_deg == pytest.approx(math.degrees(1.0 / (r_n + 12.0)), rel=1e-9)
    assert lon - ZERO.lon_deg == pytest.approx(math.degrees(1.0 / ((r_e + 12.0) * math.cos(math.radians(37.2)))),
                                               rel=1e-9)


def test_whole_columns_convert_to_the_same_bits_as_one_number_at_a_time():
    """trajectory.csv's lat_deg/lon_deg/alt_msl_m convert whole columns; each value must be what
    the per-number conversion (the mission exports') gives, bit for bit, and come back."""
    rng = np.random.default_rng(3)
    n, e, d = rng.normal(0.0, 2000.0, (3, 500))
    for zero in (ZERO, ZeroLlh(-33.9, 179.99, 0.0)):  # and across the antimeridian
        lat, lon, h = ned_to_llh(n, e, d, zero)
        one = np.array([ned_to_llh(float(a), float(b), float(c), zero) for a, b, c in zip(n, e, d)])
        np.testing.assert_array_equal(np.column_stack([lat, lon, h]), one)
        back = np.array([llh_to_ned(float(a), float(b), float(c), zero) for a, b, c in zip(lat, lon, h)])
        np.testing.assert_allclose(back, np.column_stack([n, e, d]), atol=1e-6)
