"""geometry: hat/vee, exp/log on SO(3), quaternions (w, x, y, z), round trips."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from offboard_vtol.law import geometry as G
from tests.conftest import attitude_grid


def test_hat_vee_round_trip_and_cross():
    rng = np.random.default_rng(1)
    for _ in range(50):
        a, b = rng.normal(size=3), rng.normal(size=3)
        # GIVEN a vector WHEN hatted THEN it acts as the cross product and vee inverts it
        np.testing.assert_allclose(G.hat(a) @ b, np.cross(a, b), atol=1e-15)
        np.testing.assert_allclose(G.vee(G.hat(a)), a, atol=1e-15)
        np.testing.assert_allclose(G.cross(a, b), np.cross(a, b), atol=1e-15)
        A = rng.normal(size=(3, 3))
        np.testing.assert_allclose(G.hat(G.skew_vee(A)), 0.5 * (A - A.T), atol=1e-15)


def test_matrix_helpers_match_numpy():
    rng = np.random.default_rng(2)
    A, B, v = rng.normal(size=(3, 3)), rng.normal(size=(3, 3)), rng.normal(size=3)
    np.testing.assert_allclose(G.mm(A, B), A @ B, atol=1e-14)
    np.testing.assert_allclose(G.mtm(A, B), A.T @ B, atol=1e-14)
    np.testing.assert_allclose(G.mmt(A, B), A @ B.T, atol=1e-14)
    np.testing.assert_allclose(G.mv(A, v), A @ v, atol=1e-14)
    np.testing.assert_allclose(G.mtv(A, v), A.T @ v, atol=1e-14)


@pytest.mark.parametrize("R", attitude_grid())
def test_exp_log_round_trip(R):
    w = G.logm_so3(R)
    assert np.linalg.norm(w) <= np.pi + 1e-12
    np.testing.assert_allclose(G.expm_so3(w), R, atol=1e-9)
    np.testing.assert_allclose(Rotation.from_rotvec(w).as_matrix(), R, atol=1e-9)


def test_exp_matches_scipy_and_small_angles():
    rng = np.random.default_rng(3)
    for scale in (1e-9, 1e-7, 1e-5, 1e-3, 1.0, 3.0):
        w = rng.normal(size=3)
        w *= scale / np.linalg.norm(w)
        np.testing.assert_allclose(G.expm_so3(w), Rotation.from_rotvec(w).as_matrix(), atol=1e-15)
        np.testing.assert_allclose(G.logm_so3(G.expm_so3(w)), w, rtol=1e-7, atol=1e-15)


@pytest.mark.parametrize("R", attitude_grid())
def test_quaternion_round_trip_and_antipodes(R):
    q = G.matrix_to_quat_wxyz(R)
    assert q[0] >= 0 and abs(np.linalg.norm(q) - 1) < 1e-14
    # GIVEN q and its antipode -q WHEN converted THEN both give the same matrix
    np.testing.assert_allclose(G.quat_wxyz_to_matrix(q), R, atol=1e-12)
    np.testing.assert_allclose(G.quat_wxyz_to_matrix(-q), R, atol=1e-12)
    # AND the order is (w, x, y, z): scipy's is (x, y, z, w)
    q_sp = Rotation.from_matrix(R).as_quat()
    q_sp_wxyz = np.r_[q_sp[3], q_sp[:3]]
    assert min(np.abs(q - q_sp_wxyz).max(), np.abs(q + q_sp_wxyz).max()) < 1e-9


def test_rot_axes_and_angles():
    a = 0.3
    np.testing.assert_allclose(G.rot_x(a), Rotation.from_rotvec([a, 0, 0]).as_matrix(), atol=1e-15)
    np.testing.assert_allclose(G.rot_y(a), Rotation.from_rotvec([0, a, 0]).as_matrix(), atol=1e-15)
    np.testing.assert_allclose(G.rot_z(a), Rotation.from_rotvec([0, 0, a]).as_matrix(), atol=1e-15)
    assert abs(G.rotation_angle(G.rot_x(a)) - a) < 1e-15
    assert abs(G.angle_between(np.array([1.0, 0, 0]), np.array([-1.0, 1e-9, 0])) - (np.pi - 1e-9)) < 1e-15
    # Psi(R_u(theta)) = sqrt((1 - cos theta)/2) (paper, Notation)
    assert abs(G.psi_distance(G.rot_z(a)) - np.sqrt((1 - np.cos(a)) / 2)) < 1e-15


def test_project_to_so3_restores_orthogonality():
    rng = np.random.default_rng(4)
    R = Rotation.random(random_state=5).as_matrix() + 1e-6 * rng.normal(size=(3, 3))
    P = G.project_to_so3(R)
    assert np.abs(P.T @ P - np.eye(3)).max() < 1e-11
    assert np.abs(P - R).max() < 1e-5
