"""attitude: R_c and its exact derivatives; the torque law and its Lyapunov function."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from offboard_vtol.law.attitude import (
    attitude_error,
    cross_jet,
    navigation_psi,
    thrust_frame,
    thrust_frame_jet,
    torque,
    unit_jet,
)
from offboard_vtol.law.geometry import expm_so3, hat, vee
from tests.support.fd import central, rel_err

J = np.diag([0.008, 0.008, 0.016])
K_R = np.diag([0.6, 0.6, 1.4])
K_W = 0.2 * np.eye(3)


def f_d(t):
    return np.array([2 * np.sin(1.3 * t), 1.5 * np.cos(0.7 * t) + 0.3 * t, 9.81 + np.sin(2 * t)])


def f_d1(t):
    return np.array([2.6 * np.cos(1.3 * t), -1.05 * np.sin(0.7 * t) + 0.3, 2 * np.cos(2 * t)])


def f_d2(t):
    return np.array([-3.38 * np.sin(1.3 * t), -0.735 * np.cos(0.7 * t), -4 * np.sin(2 * t)])


def psi(t):
    return 0.4 * np.sin(0.9 * t) + 0.1 * t


def psi1(t):
    return 0.36 * np.cos(0.9 * t) + 0.1


def psi2(t):
    return -0.324 * np.sin(0.9 * t)


def test_unit_and_cross_jets():
    for t in np.linspace(0, 3, 7):
        u, u1, u2, n = unit_jet(f_d(t), f_d1(t), f_d2(t))
        assert abs(n - np.linalg.norm(f_d(t))) < 1e-12
        assert rel_err(u1, central(lambda s: f_d(s) / np.linalg.norm(f_d(s)), t, 1e-3)) <= 1e-5
        assert rel_err(u2, central(lambda s: unit_jet(f_d(s), f_d1(s), f_d2(s))[1], t, 1e-3)) <= 1e-5
        c0, c1, c2 = cross_jet(f_d(t), f_d1(t), f_d2(t), f_d1(t), f_d2(t), -f_d1(t))
        assert rel_err(c1, central(lambda s: np.cross(f_d(s), f_d1(s)), t, 1e-3)) <= 1e-5


def test_thrust_frame_and_its_rates_against_finite_differences():
    for t in np.linspace(0, 6, 13):
        R_c, w_c, w_c1, nk = thrust_frame_jet(f_d(t), f_d1(t), f_d2(t), psi(t), psi1(t), psi2(t))
        # GIVEN R_c THEN it is a rotation with b_c3 along f_d and b_c1 in the heading plane
        np.testing.assert_allclose(R_c.T @ R_c, np.eye(3), atol=1e-14)
        assert np.linalg.det(R_c) > 0
        np.testing.assert_allclose(R_c[:, 2], f_d(t) / np.linalg.norm(f_d(t)), atol=1e-15)
        bd = np.array([np.cos(psi(t)), np.sin(psi(t)), 0])
        assert abs(R_c[:, 1] @ bd) < 1e-14
        np.testing.assert_allclose(thrust_frame(f_d(t), psi(t))[0], R_c, atol=1e-15)
        # omega_c = (R_c^T R_c_dot)^vee  (eq:quad_ang_vel)
        Rdot = central(lambda s: thrust_frame(f_d(s), psi(s))[0], t, 1e-3)
        assert rel_err(w_c, vee(R_c.T @ Rdot)) <= 1e-5
        # omega_c_dot against the derivative of omega_c  (eq:quad_ang_acc)
        fd = central(lambda s: thrust_frame_jet(f_d(s), f_d1(s), f_d2(s), psi(s), psi1(s), psi2(s))[1], t, 1e-3)
        assert rel_err(w_c1, fd) <= 1e-5


@pytest.mark.parametrize("seed", range(20))
def test_lyapunov_derivative_identity(seed):
    """d/dt V_R = -e_omega^T K_omega e_omega under eq:cont_torque, any moving reference."""
    rng = np.random.default_rng(seed)
    R, R_p = Rotation.random(2, random_state=seed).as_matrix()
    w, w_p, w_p1 = rng.normal(scale=2.0, size=(3, 3))
    tau, R_e, e_R, e_w = torque(R, w, R_p, w_p, w_p1, J, K_R, K_W)
    w_dot = np.linalg.solve(J, tau - np.cross(w, J @ w))
    # R_e_dot = R hat(w) R_p^T + R (R_p hat(w_p))^T
    R_e_dot = R @ hat(w) @ R_p.T - R @ hat(w_p) @ R_p.T
    psi_dot = -0.5 * np.trace(K_R @ R_e_dot)
    assert abs(psi_dot - e_R @ R_p @ e_w) < 1e-12  # eq:e_R, as docs/law.md §1 reads it
    V_dot = e_w @ J @ (w_dot - w_p1) + psi_dot
    assert abs(V_dot + e_w @ K_W @ e_w) < 1e-12


def test_lyapunov_non_increasing_along_integrated_error():
    """V_R = e_w^T J e_w / 2 + Psi_KR(R_e) never increases, with a moving reference."""

    def ref(t):  # R_p(t) = exp(hat(a t + b sin t)) with its rates
        a, b = np.array([0.3, -0.2, 0.5]), np.array([0.4, 0.1, -0.2])
        phi = a * t + b * np.sin(t)
        return phi

    def Rp_of(t):
        return expm_so3(ref(t))

    def wp_of(t, h=1e-4):
        return vee(Rp_of(t).T @ central(Rp_of, t, h))

    def wp1_of(t, h=1e-3):
        return central(wp_of, t, h)

    def rhs(t, y):
        R, w = y[:9].reshape(3, 3), y[9:]
        tau, *_ = torque(R, w, Rp_of(t), wp_of(t), wp1_of(t), J, K_R, K_W)
        return np.concatenate([(R @ hat(w)).ravel(), np.linalg.solve(J, tau - np.cross(w, J @ w))])

    R0 = Rotation.from_rotvec([2.0, -0.5, 0.8]).as_matrix()
    sol = solve_ivp(
        rhs, (0, 8), np.concatenate([R0.ravel(), [1.0, -2.0, 0.5]]), rtol=1e-9, atol=1e-11, dense_output=True
    )
    V = []
    for t in np.linspace(0, 8, 161):
        y = sol.sol(t)
        R, w = y[:9].reshape(3, 3), y[9:]
        R_e, _ = attitude_error(R, Rp_of(t), K_R)
        e_w = w - wp_of(t)
        V.append(0.5 * e_w @ J @ e_w + navigation_psi(R_e, K_R))
    V = np.array(V)
    assert np.all(np.diff(V) <= 1e-7)  # non-increasing (up to the integration tolerance)
    assert V[-1] < 0.05 * V[0]
