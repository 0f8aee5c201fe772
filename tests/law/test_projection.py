"""projection: Proj_G of docs/law.md §3."""

import math

import numpy as np

from offboard_vtol.law.projection import band_f, proj, proj_dot, ramp, smoothstep
from tests.support.fd import central, rel_err

THETA_M = math.radians(10.0)
DELTA = math.sin(THETA_M)
EPS, ETA = 0.05, 0.01
THETA_B = math.asin(DELTA / math.sqrt(1 + EPS))


def on_sphere(theta, az):
    return np.array([math.sin(theta) * math.cos(az), math.sin(theta) * math.sin(az), math.cos(theta)])


def tangent(x, rng, scale=1.0):
    y = rng.normal(scale=scale, size=3)
    return y - (y @ x) * x


def n_of(x):
    r = math.sqrt(1 - x[2] ** 2)
    return (x[2] * x - np.array([0, 0, 1.0])) / r


def test_band_levels():
    assert abs(band_f(math.cos(THETA_M), DELTA, EPS) - 1.0) < 1e-12
    assert abs(band_f(math.cos(THETA_B), DELTA, EPS)) < 1e-12
    assert smoothstep(0.0) == (0.0, 0.0) and smoothstep(1.0) == (1.0, 0.0)
    for s in np.linspace(-0.05, 0.05, 41):
        assert ramp(s, ETA)[0] >= max(s, 0.0) - 1e-18


def test_identity_inside_inner_cone_and_tangent_output():
    rng = np.random.default_rng(0)
    for _k in range(300):
        th = rng.uniform(0, THETA_B * 0.999)
        x = on_sphere(th, rng.uniform(0, 2 * math.pi))
        y = tangent(x, rng)
        P, w = proj(x, y, DELTA, EPS, ETA)
        assert w == 0.0 and np.array_equal(P, y)
    for _k in range(300):
        th = rng.uniform(THETA_B, THETA_M * 1.01)
        x = on_sphere(th, rng.uniform(0, 2 * math.pi))
        y = tangent(x, rng)
        P, w = proj(x, y, DELTA, EPS, ETA)
        assert abs(P @ x) < 1e-14  # tangent to the sphere


def test_cone_is_invariant_on_its_edge():
    rng = np.random.default_rng(1)
    for _k in range(500):
        x = on_sphere(THETA_M, rng.uniform(0, 2 * math.pi))
        y = tangent(x, rng, scale=rng.choice([1e-3, 1.0, 10.0]))
        P, w = proj(x, y, DELTA, EPS, ETA)
        assert w > 1 - 1e-12
        assert n_of(x) @ P <= 1e-13 * np.linalg.norm(y)  # never toward more tilt (round-off)


def test_jacobian_continuous_across_band_edges():
    # GIVEN points just inside and just outside each band edge WHEN Proj_G is
    # differentiated numerically THEN the Jacobians agree (C1)
    rng = np.random.default_rng(2)
    for edge in (THETA_B, THETA_M):
        az = rng.uniform(0, 2 * math.pi)
        for y0 in (np.array([0.3, -0.2, 0.0]), np.array([-1.0, 0.5, 0.0])):
            jac = []
            for th in (edge - 1e-7, edge + 1e-7):
                x = on_sphere(th, az)
                y = y0 - (y0 @ x) * x
                h = 1e-9
                J = np.column_stack(
                    [
                        (proj(x + h * e, y, DELTA, EPS, ETA)[0] - proj(x - h * e, y, DELTA, EPS, ETA)[0]) / (2 * h)
                        for e in np.eye(3)
                    ]
                )
                jac.append(J)
            assert np.abs(jac[0] - jac[1]).max() < 1e-3 * max(1.0, np.abs(jac[0]).max())


def test_never_moves_away_from_a_target_inside():
    # GIVEN b on or in the band and a target b* inside the inner cone, with the
    # unprojected motion toward it WHEN projected THEN the distance still does not grow
    rng = np.random.default_rng(3)
    for _k in range(500):
        x = on_sphere(rng.uniform(THETA_B, THETA_M), rng.uniform(0, 2 * math.pi))
        target = on_sphere(rng.uniform(0, THETA_B * 0.99), rng.uniform(0, 2 * math.pi))
        y = target - (target @ x) * x  # gradient of x.target on the sphere
        y *= rng.uniform(0.01, 5.0)
        P, _ = proj(x, y, DELTA, EPS, ETA)
        assert P @ target >= -1e-15  # d/dt (x . target) >= 0


def _proj_dot_error(th0, az0, dth, daz, a, b) -> float:
    """Relative error of proj_dot along x(t) on the sphere with the tangent y(t), at t = 0."""

    def x(t):
        return on_sphere(th0 + dth * t, az0 + daz * t)

    def y(t):
        xx = x(t)
        v = a + b * t
        return v - (v @ xx) * xx

    t = 0.0
    P_dot = proj_dot(x(t), y(t), central(x, t, 1e-4), central(y, t, 1e-4), DELTA, EPS, ETA)
    fd = central(lambda s: proj(x(s), y(s), DELTA, EPS, ETA)[0], t, 1e-5)
    return rel_err(P_dot, fd, 1e-6)


def test_proj_dot_against_finite_differences():
    rng = np.random.default_rng(4)
    for _k in range(40):
        th0 = rng.uniform(THETA_B - 0.01, THETA_M + 0.005)
        az0 = rng.uniform(0, 2 * math.pi)
        dth, daz = rng.normal(scale=0.01), rng.normal()
        a, b = rng.normal(size=3), rng.normal(size=3)
        assert _proj_dot_error(th0, az0, dth, daz, a, b) <= 1e-4
