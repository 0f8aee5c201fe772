"""The Earth models of the simulator: the projection PX4's local frame inverts, the atmosphere, the field."""

import math

import numpy as np
import pytest

from sim_bridge.earth import R_EARTH, MagneticField, geodetic_from_ned, isa, ned_from_geodetic

HOMES = [(47.397742, 8.545594, 488.0), (0.0, 0.0, 0.0), (-33.87, 151.21, 20.0), (64.1, -21.9, 50.0)]
OFFSETS = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, -2.0), (-250.0, 130.0, 5.0), (3000.0, -4000.0, -100.0)]


@pytest.mark.parametrize("home", HOMES)
@pytest.mark.parametrize("ned", OFFSETS)
def test_projection_round_trip(home, ned):
    """Inverse then forward azimuthal equidistant projection returns the NED offset to 0.1 mm."""
    lat, lon, alt = geodetic_from_ned(home, ned)
    back = ned_from_geodetic(home, lat, lon, alt)
    assert np.allclose(back, ned, atol=1e-4)


def test_projection_is_equidistant_from_home():
    """The great-circle distance from home of a projected point is the offset's length."""
    home = HOMES[0]
    for ned in OFFSETS[1:]:
        lat, lon, _ = geodetic_from_ned(home, ned)
        la0, lo0, la, lo = map(math.radians, (home[0], home[1], lat, lon))
        h = math.sin((la - la0) / 2) ** 2 + math.cos(la0) * math.cos(la) * math.sin((lo - lo0) / 2) ** 2
        d = 2 * R_EARTH * math.asin(math.sqrt(h))  # haversine
        assert d == pytest.approx(math.hypot(ned[0], ned[1]), abs=1e-3)


def test_north_and_east_go_where_they_should():
    lat, lon, alt = geodetic_from_ned(HOMES[0], (100.0, 0.0, -10.0))
    assert lat > HOMES[0][0] and lon == pytest.approx(HOMES[0][1], abs=1e-12) and alt == pytest.approx(498.0)
    lat, lon, _ = geodetic_from_ned(HOMES[0], (0.0, 100.0, 0.0))
    assert lon > HOMES[0][1] and lat == pytest.approx(HOMES[0][0], abs=1e-6)


def test_standard_atmosphere():
    p, T = isa(0.0)
    assert p == pytest.approx(101325.0) and T == pytest.approx(15.0)
    p1, T1 = isa(1000.0)
    assert p1 == pytest.approx(89874.6, rel=1e-4) and T1 == pytest.approx(8.5)


@pytest.mark.parametrize("home", HOMES)
def test_magnetic_field_is_consistent(home):
    """Strength, declination and inclination are the NED vector's; the values are the WMM's, bounded."""
    f = MagneticField.at(*home)
    n, e, d = f.ned
    assert math.sqrt(n * n + e * e + d * d) == pytest.approx(f.strength, rel=1e-9)
    assert math.degrees(math.atan2(e, n)) == pytest.approx(f.declination_deg, abs=1e-9)
    assert math.degrees(math.atan2(d, math.hypot(n, e))) == pytest.approx(f.inclination_deg, abs=1e-9)
    assert 0.2 < f.strength < 0.7


def test_magnetic_field_at_zurich_is_wmm2025_at_its_epoch():
    """The field is WMM2025 at 2025.0, the same on every run: at PX4 SITL's home a declination of
    3.42 deg east, an inclination of 63.50 deg and 48 318 nT (pygeomag's evaluation, pinned here so a
    change of model or epoch shows)."""
    f = MagneticField.at(47.397742, 8.545594, 488.0)
    assert f.declination_deg == pytest.approx(3.42, abs=0.05)
    assert f.inclination_deg == pytest.approx(63.50, abs=0.05)
    assert f.strength == pytest.approx(0.48318, abs=0.0005)
