"""mixer: rotor geometry, M(alpha), allocation and clipping (paper Section VI, docs/law.md §4)."""

import math
from dataclasses import replace

import numpy as np

from offboard_vtol.config import load_vehicle
from offboard_vtol.vehicle import RotorGeometry, allocate
from tests.conftest import CONFIGS

TILT = load_vehicle(CONFIGS / "vehicles" / "hexa_tilt20.yaml")
COPL = load_vehicle(CONFIGS / "vehicles" / "hexa_coplanar.yaml")


def hover_u(geo, m=1.0, g=9.81):
    return geo.A @ np.array([0, 0, m * g, 0, 0, 0])


def test_geometry_of_the_paper():
    geo = RotorGeometry(TILT.rotors)
    # arm i along R_e3((i-1) pi/3) e1; axis R_e3((i-1) pi/3) R_e1(alpha_i) e3, alpha_i alternating
    for i in range(6):
        ang = i * math.pi / 3
        np.testing.assert_allclose(geo.p[i], 0.25 * np.array([math.cos(ang), math.sin(ang), 0]), atol=1e-15)
        a = math.radians(20) * (-1) ** i
        u_local = np.array([0, -math.sin(a), math.cos(a)])
        Rz = np.array([[math.cos(ang), -math.sin(ang), 0], [math.sin(ang), math.cos(ang), 0], [0, 0, 1]])
        np.testing.assert_allclose(geo.u[i], Rz @ u_local, atol=1e-15)
    assert list(geo.spin) == [1, -1, 1, -1, 1, -1]  # -(-1)^i, i = 1..6


def test_alternating_tilt_hovers_and_same_tilt_cannot():
    # docs/law.md §4: alternating: all six at 417 rad/s, condition number 13
    geo = RotorGeometry(TILT.rotors)
    u = hover_u(geo)
    assert geo.rank == 6 and np.all(u > 0)
    np.testing.assert_allclose(np.sqrt(u), 417.0, atol=0.5)
    assert 10 < geo.cond < 16
    np.testing.assert_allclose(geo.M @ geo.A, np.eye(6), atol=1e-9)
    # same tilt on every arm (as printed): three of six squared speeds negative, cond about 296
    same = RotorGeometry(replace(TILT.rotors, tilt=(math.radians(20),) * 6))
    u_same = hover_u(same)
    assert np.sum(u_same < 0) == 3 and 250 < same.cond < 350


def test_coplanar_rank4_solve():
    geo = RotorGeometry(COPL.rotors)
    assert geo.rank == 4
    rng = np.random.default_rng(0)
    for _ in range(20):
        w = np.r_[0.0, 0.0, rng.uniform(5, 15), rng.normal(scale=0.1, size=3)]
        np.testing.assert_allclose(geo.M @ (geo.A @ w), w, atol=1e-9)
    np.testing.assert_allclose(np.sqrt(hover_u(geo)), math.sqrt(9.81 / 6 / 1e-5), rtol=1e-12)


def test_allocate_clips_and_reports_each_rotor():
    geo = RotorGeometry(TILT.rotors)
    w = np.zeros(6)
    assert allocate(geo.A, np.array([0, 0, 9.81]), np.zeros(3), geo.omega_max, w) == 0
    mask = allocate(geo.A, np.array([0, 0, 40.0]), np.zeros(3), geo.omega_max, w)
    assert mask == 0b111111 and np.all(w == geo.omega_max)
    mask = allocate(geo.A, np.array([0, 0, 9.81]), np.array([2.0, 0, 0]), geo.omega_max, w)
    assert mask != 0 and np.all(w >= 0) and np.all(w <= geo.omega_max)
    mask = allocate(geo.A, np.array([np.nan, 0, 9.81]), np.zeros(3), geo.omega_max, w)
    assert mask == 0b111111 and np.all(w == 0)
