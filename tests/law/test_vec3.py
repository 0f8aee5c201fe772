"""vec3: the tuple algebra of the hot path gives the same bits as the array functions of geometry."""

import numpy as np
import pytest

from offboard_vtol.law import geometry as G
from offboard_vtol.law import vec3 as V
from tests.conftest import attitude_grid


def _bits(a):
    return np.asarray(a, dtype=float).view(np.uint64)


def _same(a, b):
    np.testing.assert_array_equal(_bits(a), _bits(b))


def _cases(n=200, seed=3):
    rng = np.random.default_rng(seed)
    for k in range(n):
        s = [1e-9, 1e-3, 1.0, 1e3][k % 4]
        yield rng.normal(0, s, (3, 3)), rng.normal(0, s, (3, 3)), rng.normal(0, s, 3), rng.normal(0, s, 3)


def test_products_and_maps_equal_geometry_bit_for_bit():
    for A, B, a, b in _cases():
        tA, tB, ta, tb = V.m33(A), V.m33(B), V.t3(a), V.t3(b)
        # GIVEN arrays and their tuples WHEN multiplied both ways THEN the bits agree
        _same(V.mm(tA, tB), G.mm(A, B))
        _same(V.mmt(tA, tB), G.mmt(A, B))
        _same(V.mtm(tA, tB), G.mtm(A, B))
        _same(V.mv(tA, ta), G.mv(A, a))
        _same(V.mtv(tA, ta), G.mtv(A, a))
        _same(V.cross(ta, tb), G.cross(a, b))
        _same(V.dot(ta, tb), G.dot(a, b))
        _same(V.norm(ta), G.norm(a))
        _same(V.vee(tA), G.vee(A))
        _same(V.hat(ta), G.hat(a))
        _same(V.col(tA, 1), A[:, 1])
        # elementwise as numpy forms them
        _same(V.add(ta, tb), a + b)
        _same(V.sub(ta, tb), a - b)
        _same(V.scale(2.5, ta), 2.5 * a)
        _same(V.div(ta, 3.0), a / 3.0)
        _same(V.neg(ta), -a)


@pytest.mark.parametrize("th", [0.0, 1e-9, 9.99e-7, 1e-6, 1.01e-6, 1e-3, 1.0, np.pi - 1e-6, np.pi, 4.0])
def test_expm_is_rodrigues_on_both_sides_of_its_taylor_switch(th):
    rng = np.random.default_rng(int(th * 1e6) % 1000)
    for _ in range(20):
        u = rng.normal(size=3)
        w = th * u / np.linalg.norm(u)
        # WHEN exponentiated THEN tuple and array agree to the bit and the result is a rotation
        E = np.array(V.expm(V.t3(w)))
        _same(E, G.expm_so3(w))
        np.testing.assert_allclose(E.T @ E, np.eye(3), atol=1e-14)


@pytest.mark.parametrize("R", attitude_grid())
def test_project_restores_so3_and_matches_geometry(R):
    rng = np.random.default_rng(5)
    Rn = R + rng.normal(0, 1e-6, (3, 3))
    P = np.array(V.project(V.m33(Rn)))
    _same(P, G.project_to_so3(Rn))
    assert np.abs(P.T @ P - np.eye(3)).max() < 1e-10
    _same(V.project(V.m33(R)), G.project_to_so3(R))


def test_buffers_round_trip():
    rng = np.random.default_rng(9)
    A, a = rng.normal(size=(3, 3)), rng.normal(size=3)
    buf = np.zeros(20)
    V.put33(buf, 4, V.m33(A))
    V.put3(buf, 15, V.t3(a))
    _same(V.m33_at(buf, 4), A)
    _same(buf[15:18], a)
    _same(V.arr33(V.m33(A)), A)
    _same(V.arr3(V.t3(a)), a)


def test_finiteness():
    assert V.finite3((1.0, 2.0, 3.0)) and V.finite33(V.m33(np.eye(3)))
    for bad in (np.nan, np.inf, -np.inf):
        assert not V.finite3((1.0, bad, 3.0))
        M = np.eye(3)
        M[2, 1] = bad
        assert not V.finite33(V.m33(M))
