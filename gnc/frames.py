"""Angle wrapping, geodetic <-> local NED about the "zero LLH", and the body-to-NED rotation.

Local NED: x north, y east, z down, metres, about the origin the uplink calls zero LLH (thesis
4.2.1). Body frame FRD. Angles in radians; latitude and longitude in degrees (their GPS unit).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

TWO_PI = 2.0 * math.pi
DEG_PER_RAD = 180.0 / math.pi  # what math.degrees multiplies by, so arrays convert to the same bits

# WGS-84 ellipsoid: these are the definition of the datum, not tunables.
WGS84_A_M = 6378137.0
WGS84_F = 1.0 / 298.257223563
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)


def wrap_angle(angle_rad: float) -> float:
    """Wrap an angle [rad] to [-pi, pi)."""
    w = math.fmod(angle_rad + math.pi, TWO_PI)
    if w < 0.0:
        w += TWO_PI
    w -= math.pi
    # fmod can return exactly TWO_PI - tiny after the shift: keep the half-open interval
    return -math.pi if w >= math.pi else w


def angle_diff(a_rad: float, b_rad: float) -> float:
    """Wrapped difference a - b [rad], in [-pi, pi)."""
    return wrap_angle(a_rad - b_rad)


@dataclass(frozen=True, slots=True)
class ZeroLlh:
    """The origin of the local frame: geodetic latitude/longitude [deg], height above MSL [m].

    Holds the WGS-84 radii of curvature at the origin so conversions are a multiply each."""

    lat_deg: float
    lon_deg: float
    alt_m: float

    @property
    def meridian_radius_m(self) -> float:
        """North-south radius of curvature R_N at the origin latitude [m]."""
        s = math.sin(math.radians(self.lat_deg))
        return WGS84_A_M * (1.0 - WGS84_E2) / (1.0 - WGS84_E2 * s * s) ** 1.5

    @property
    def prime_vertical_radius_m(self) -> float:
        """East-west (prime vertical) radius of curvature R_E at the origin latitude [m]."""
        s = math.sin(math.radians(self.lat_deg))
        return WGS84_A_M / math.sqrt(1.0 - WGS84_E2 * s * s)


def llh_to_ned(lat_deg: float, lon_deg: float, alt_m: float, zero: ZeroLlh) -> tuple[float, float, float]:
    """Geodetic position to local NED [m] about `zero`, flat-earth tangent plane at the origin.

    north = dlat * (R_N + h0), east = dlon * (R_E + h0) * cos(lat0), down = -(h - h0), with the
    WGS-84 radii at the origin. Good to ~1e-4 relative within a few km, the thesis's site size.
    lat_deg, lon_deg [deg]; alt_m [m] above MSL."""
    dlat = math.radians(lat_deg - zero.lat_deg)
    dlon = math.radians(_wrap_deg(lon_deg - zero.lon_deg))
    north = dlat * (zero.meridian_radius_m + zero.alt_m)
    east = dlon * (zero.prime_vertical_radius_m + zero.alt_m) * math.cos(math.radians(zero.lat_deg))
    return north, east, -(alt_m - zero.alt_m)


def ned_to_llh(north_m: float, east_m: float, down_m: float, zero: ZeroLlh) -> tuple[float, float, float]:
    """Inverse of llh_to_ned: local NED [m] to latitude [deg], longitude [deg], height [m] MSL.

    Numbers or numpy arrays (whole trajectory columns, element for element the same values)."""
    lat = zero.lat_deg + north_m / (zero.meridian_radius_m + zero.alt_m) * DEG_PER_RAD
    east_scale = (zero.prime_vertical_radius_m + zero.alt_m) * math.cos(math.radians(zero.lat_deg))
    lon = _wrap_deg(zero.lon_deg + east_m / east_scale * DEG_PER_RAD)
    return lat, lon, zero.alt_m - down_m


def _wrap_deg(x_deg: float) -> float:
    return (x_deg + 180.0) % 360.0 - 180.0


def ned_from_frd(roll_rad: float, pitch_rad: float, yaw_rad: float) -> np.ndarray:
    """Rotation matrix (3, 3) taking FRD body vectors to NED: v_ned = ned_from_frd @ v_frd.

    Z-Y-X (yaw, pitch, roll) Euler sequence; yaw = heading clockwise from north."""
    return np.array(ned_from_frd_rows(roll_rad, pitch_rad, yaw_rad))


def ned_from_frd_rows(roll_rad: float, pitch_rad: float, yaw_rad: float) -> tuple[tuple[float, float, float], ...]:
    """ned_from_frd as nested tuples of floats, for per-step code that avoids numpy allocations."""
    cf, sf = math.cos(roll_rad), math.sin(roll_rad)
    ct, st = math.cos(pitch_rad), math.sin(pitch_rad)
    cp, sp = math.cos(yaw_rad), math.sin(yaw_rad)
    return (
        (ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp),
        (ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp),
        (-st, sf * ct, cf * ct),
    )
