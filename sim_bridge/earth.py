"""The Earth around the simulated vehicle: geodetic position, air pressure, magnetic field. No I/O.

- :func:`geodetic_from_ned`: latitude, longitude and altitude of a local NED position
  about the home point, by the azimuthal equidistant projection on a sphere of radius
  6 371 km (the inverse of the projection PX4 uses for its local frame, ``MapProjection``,
  so that the GPS fix and PX4's local position agree to the millimetre).
- :func:`isa`: pressure and temperature of the International Standard Atmosphere
  (troposphere) at an altitude above mean sea level.
- :class:`MagneticField`: the Earth's field at home from the World Magnetic Model
  (``pygeomag``, WMM2025 at a fixed epoch, so every run and every machine sees the same
  field), in NED and in gauss, with its declination, inclination and strength.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["R_EARTH", "geodetic_from_ned", "isa", "MagneticField", "WMM_EPOCH"]

R_EARTH = 6371000.0  # m, PX4's CONSTANTS_RADIUS_OF_EARTH
WMM_EPOCH = 2025.0  # decimal year of the field (fixed: the same field on every run)


def geodetic_from_ned(home, pos_ned) -> tuple[float, float, float]:
    """``(lat [deg], lon [deg], alt AMSL [m])`` of a NED position [m] about ``home = (lat, lon, alt)``.

    Azimuthal equidistant projection (Snyder, *Map Projections: A Working Manual*, eq. 25-2/25-3
    inverse) on the sphere of radius :data:`R_EARTH`.
    """
    lat0, lon0, alt0 = (math.radians(home[0]), math.radians(home[1]), float(home[2]))
    x, y = pos_ned[0] / R_EARTH, pos_ned[1] / R_EARTH
    c = math.hypot(x, y)
    if c < 1e-15:
        return math.degrees(lat0), math.degrees(lon0), alt0 - float(pos_ned[2])
    sin_c, cos_c = math.sin(c), math.cos(c)
    sin_lat0, cos_lat0 = math.sin(lat0), math.cos(lat0)
    lat = math.asin(cos_c * sin_lat0 + x * sin_c * cos_lat0 / c)
    lon = lon0 + math.atan2(y * sin_c, c * cos_lat0 * cos_c - x * sin_lat0 * sin_c)
    return math.degrees(lat), math.degrees(lon), alt0 - float(pos_ned[2])


def ned_from_geodetic(home, lat: float, lon: float, alt: float) -> np.ndarray:
    """The forward projection (for tests and logs): NED [m] of ``(lat, lon, alt)`` about ``home``."""
    lat0, lon0 = math.radians(home[0]), math.radians(home[1])
    la, lo = math.radians(lat), math.radians(lon)
    cos_c = math.sin(lat0) * math.sin(la) + math.cos(lat0) * math.cos(la) * math.cos(lo - lon0)
    c = math.acos(max(-1.0, min(1.0, cos_c)))
    k = c / math.sin(c) if c > 1e-12 else 1.0
    x = k * (math.cos(lat0) * math.sin(la) - math.sin(lat0) * math.cos(la) * math.cos(lo - lon0)) * R_EARTH
    y = k * math.cos(la) * math.sin(lo - lon0) * R_EARTH
    return np.array([x, y, float(home[2]) - alt])


def isa(alt_amsl: float) -> tuple[float, float]:
    """``(pressure [Pa], temperature [degC])`` of the standard atmosphere at ``alt_amsl`` [m] (< 11 km)."""
    T0, L, p0, g, M, R = 288.15, 0.0065, 101325.0, 9.80665, 0.0289644, 8.3144598
    T = T0 - L * alt_amsl
    return p0 * (T / T0) ** (g * M / (R * L)), T - 273.15


@dataclass(frozen=True)
class MagneticField:
    """The field at one place: NED components [gauss], declination and inclination [deg], strength [gauss]."""

    ned: tuple
    declination_deg: float
    inclination_deg: float
    strength: float

    @classmethod
    def at(cls, lat: float, lon: float, alt_amsl: float, epoch: float = WMM_EPOCH) -> MagneticField:
        """The World Magnetic Model's field at ``(lat, lon, alt)`` and decimal year ``epoch``."""
        from pygeomag import GeoMag

        r = GeoMag(base_year=int(epoch)).calculate(glat=lat, glon=lon, alt=alt_amsl / 1000.0, time=epoch)
        nt_to_gauss = 1e-5
        return cls((r.x * nt_to_gauss, r.y * nt_to_gauss, r.z * nt_to_gauss), float(r.d), float(r.i), r.f * nt_to_gauss)
