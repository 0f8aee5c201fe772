"""The thrust-aligned frame ``R_c`` and the geometric attitude torque.

* ``R_c(f_d, psi_d)`` (eq:quad_rot_mat, eq:bc23, eq:bd) with its angular
  velocity ``omega_c = (R_c^T R_c_dot)^vee`` (eq:quad_ang_vel) and
  acceleration ``omega_c_dot = (R_c^T R_c_ddot - hat(omega_c)^2)^vee``
  (eq:quad_ang_acc), computed exactly from ``(f_d, f_d_dot, f_d_ddot)`` and
  ``(psi_d, psi_d_dot, psi_d_ddot)`` by carrying (value, first, second
  derivative) through every normalisation and cross product.
* The torque ``tau_c = -R_p^T e_R - K_omega e_omega + J omega_p_dot +
  hat(omega_p) J omega`` (eq:cont_torque) with the left error ``R_e = R R_p^T``
  (eq:att_err) and ``e_R = skew(K_R R_e)^vee`` (eq:e_R).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .geometry import cross, dot, hat, mm, mmt, mtm, mtv, mv, vee
from .jit import JIT

__all__ = ["unit_jet", "cross_jet", "thrust_frame", "thrust_frame_jet", "attitude_error", "navigation_psi", "torque"]


@njit(**JIT)
def unit_jet(f0, f1, f2):
    """``(u, u_dot, u_ddot)`` of ``u = f/|f|`` given ``(f, f_dot, f_ddot)``.

    With ``n = |f|``: ``n_dot = u.f_dot``, ``n_ddot = (|f_dot|^2 + f.f_ddot - n_dot^2)/n``;
    from ``f = n u``: ``u_dot = (f_dot - n_dot u)/n``,
    ``u_ddot = (f_ddot - 2 n_dot u_dot - n_ddot u)/n``.
    Returns also ``n``.
    """
    n = math.sqrt(dot(f0, f0))
    u = f0 / n
    n1 = dot(u, f1)
    n2 = (dot(f1, f1) + dot(f0, f2) - n1 * n1) / n
    u1 = (f1 - n1 * u) / n
    u2 = (f2 - 2.0 * n1 * u1 - n2 * u) / n
    return u, u1, u2, n


@njit(**JIT)
def cross_jet(a0, a1, a2, b0, b1, b2):
    """``(c, c_dot, c_ddot)`` of ``c = a x b``."""
    c0 = cross(a0, b0)
    c1 = cross(a1, b0) + cross(a0, b1)
    c2 = cross(a2, b0) + 2.0 * cross(a1, b1) + cross(a0, b2)
    return c0, c1, c2


@njit(**JIT)
def thrust_frame(f_d, psi_d):
    """``(R_c, |f_d|, |b_c3 x b_d|)``: the value of eq:quad_rot_mat-eq:bd alone."""
    n = math.sqrt(dot(f_d, f_d))
    b3 = f_d / n
    k = cross(b3, np.array([math.cos(psi_d), math.sin(psi_d), 0.0]))
    nk = math.sqrt(dot(k, k))
    b2 = k / nk
    b1 = cross(b2, b3)
    R_c = np.empty((3, 3))
    for i in range(3):
        R_c[i, 0], R_c[i, 1], R_c[i, 2] = b1[i], b2[i], b3[i]
    return R_c, n, nk


@njit(**JIT)
def thrust_frame_jet(f_d, f_d_dot, f_d_ddot, psi_d, psi_d_dot, psi_d_ddot):
    """``R_c``, ``omega_c``, ``omega_c_dot`` and ``|b_c3 x b_d|``.

    ``b_c3 = f_d/|f_d|`` (eq:quad_rot_mat), ``b_c2 = b_c3 x b_d/|b_c3 x b_d|``,
    ``b_c1 = b_c2 x b_c3`` (eq:bc23), ``b_d = (cos psi_d, sin psi_d, 0)`` (eq:bd).
    The caller checks ``|f_d|`` and the returned ``|b_c3 x b_d|`` against zero
    (Proposition prop:goodR_c).
    """
    b3, b3_1, b3_2, _ = unit_jet(f_d, f_d_dot, f_d_ddot)
    c, s = math.cos(psi_d), math.sin(psi_d)
    bd = np.array([c, s, 0.0])
    bd_1 = psi_d_dot * np.array([-s, c, 0.0])
    bd_2 = psi_d_ddot * np.array([-s, c, 0.0]) - psi_d_dot * psi_d_dot * bd
    k0, k1, k2 = cross_jet(b3, b3_1, b3_2, bd, bd_1, bd_2)
    b2, b2_1, b2_2, nk = unit_jet(k0, k1, k2)
    b1, b1_1, b1_2 = cross_jet(b2, b2_1, b2_2, b3, b3_1, b3_2)
    R_c = np.empty((3, 3))
    R_c_dot = np.empty((3, 3))
    R_c_ddot = np.empty((3, 3))
    for i in range(3):
        R_c[i, 0], R_c[i, 1], R_c[i, 2] = b1[i], b2[i], b3[i]
        R_c_dot[i, 0], R_c_dot[i, 1], R_c_dot[i, 2] = b1_1[i], b2_1[i], b3_1[i]
        R_c_ddot[i, 0], R_c_ddot[i, 1], R_c_ddot[i, 2] = b1_2[i], b2_2[i], b3_2[i]
    omega_c = vee(mtm(R_c, R_c_dot))  # eq:quad_ang_vel
    W = hat(omega_c)
    omega_c_dot = vee(mtm(R_c, R_c_ddot) - mm(W, W))  # eq:quad_ang_acc
    return R_c, omega_c, omega_c_dot, nk


@njit(**JIT)
def attitude_error(R, R_p, K_R):
    """Left error ``R_e = R R_p^T`` (eq:att_err) and ``e_R = skew(K_R R_e)^vee`` (eq:e_R)."""
    R_e = mmt(R, R_p)
    e_R = vee(mm(K_R, R_e))
    return R_e, e_R


@njit(**JIT)
def navigation_psi(R_e, K_R):
    """``Psi_KR(R_e) = tr(K_R (I - R_e))/2`` (paper, Notation)."""
    KRe = mm(K_R, R_e)
    return 0.5 * (K_R[0, 0] + K_R[1, 1] + K_R[2, 2] - KRe[0, 0] - KRe[1, 1] - KRe[2, 2])


@njit(**JIT)
def torque(R, omega, R_p, omega_p, omega_p_dot, J, K_R, K_omega):
    """``tau_c`` [N m] of eq:cont_torque, with ``e_R`` and ``e_omega = omega - omega_p`` (eq:ang_vel_err)."""
    R_e, e_R = attitude_error(R, R_p, K_R)
    e_omega = omega - omega_p
    tau_c = -mtv(R_p, e_R) - mv(K_omega, e_omega) + mv(J, omega_p_dot) + cross(omega_p, mv(J, omega))  # eq:cont_torque
    return tau_c, R_e, e_R, e_omega
