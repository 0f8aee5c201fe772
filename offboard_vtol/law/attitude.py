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

from numba import njit

from .jit import JIT
from .vec3 import add, arr3, arr33, cross, dot, m33, mm, mmt, mtv, mv, neg, sub, t3, vee

__all__ = [
    "unit_jet",
    "cross_jet",
    "thrust_frame",
    "thrust_frame3",
    "thrust_frame_jet",
    "thrust_frame_jet3",
    "attitude_error",
    "attitude_error3",
    "navigation_psi",
    "torque",
    "torque3",
]


@njit(**JIT)
def _unit_jet3(f, f1, f2):
    """:func:`unit_jet` on 3-tuples of floats: no allocation (the hot path), the same operations."""
    n = math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])
    u = (f[0] / n, f[1] / n, f[2] / n)
    n1 = u[0] * f1[0] + u[1] * f1[1] + u[2] * f1[2]
    n2 = ((f1[0] * f1[0] + f1[1] * f1[1] + f1[2] * f1[2]) + (f[0] * f2[0] + f[1] * f2[1] + f[2] * f2[2]) - n1 * n1) / n
    u1 = ((f1[0] - n1 * u[0]) / n, (f1[1] - n1 * u[1]) / n, (f1[2] - n1 * u[2]) / n)
    u2 = (
        (f2[0] - 2.0 * n1 * u1[0] - n2 * u[0]) / n,
        (f2[1] - 2.0 * n1 * u1[1] - n2 * u[1]) / n,
        (f2[2] - 2.0 * n1 * u1[2] - n2 * u[2]) / n,
    )
    return u, u1, u2, n


@njit(**JIT)
def _cross_jet3(a0, a1, a2, b0, b1, b2):
    """:func:`cross_jet` on 3-tuples of floats."""
    c0 = cross(a0, b0)
    x, y = cross(a1, b0), cross(a0, b1)
    c1 = (x[0] + y[0], x[1] + y[1], x[2] + y[2])
    x, y, z = cross(a2, b0), cross(a1, b1), cross(a0, b2)
    c2 = (x[0] + 2.0 * y[0] + z[0], x[1] + 2.0 * y[1] + z[1], x[2] + 2.0 * y[2] + z[2])
    return c0, c1, c2


@njit(**JIT)
def unit_jet(f0, f1, f2):
    """``(u, u_dot, u_ddot)`` of ``u = f/|f|`` given ``(f, f_dot, f_ddot)``.

    With ``n = |f|``: ``n_dot = u.f_dot``, ``n_ddot = (|f_dot|^2 + f.f_ddot - n_dot^2)/n``;
    from ``f = n u``: ``u_dot = (f_dot - n_dot u)/n``,
    ``u_ddot = (f_ddot - 2 n_dot u_dot - n_ddot u)/n``.
    Returns also ``n``.
    """
    u, u1, u2, n = _unit_jet3(t3(f0), t3(f1), t3(f2))
    return arr3(u), arr3(u1), arr3(u2), n


@njit(**JIT)
def cross_jet(a0, a1, a2, b0, b1, b2):
    """``(c, c_dot, c_ddot)`` of ``c = a x b``."""
    c0, c1, c2 = _cross_jet3(t3(a0), t3(a1), t3(a2), t3(b0), t3(b1), t3(b2))
    return arr3(c0), arr3(c1), arr3(c2)


@njit(**JIT)
def thrust_frame3(f_d, psi_d):
    """:func:`thrust_frame` on a 3-tuple; ``R_c`` as row tuples (:mod:`.vec3`)."""
    n = math.sqrt(dot(f_d, f_d))
    b3 = (f_d[0] / n, f_d[1] / n, f_d[2] / n)
    k = cross(b3, (math.cos(psi_d), math.sin(psi_d), 0.0))
    nk = math.sqrt(dot(k, k))
    b2 = (k[0] / nk, k[1] / nk, k[2] / nk)
    b1 = cross(b2, b3)
    return ((b1[0], b2[0], b3[0]), (b1[1], b2[1], b3[1]), (b1[2], b2[2], b3[2])), n, nk


@njit(**JIT)
def thrust_frame(f_d, psi_d):
    """``(R_c, |f_d|, |b_c3 x b_d|)``: the value of eq:quad_rot_mat-eq:bd alone."""
    R_c, n, nk = thrust_frame3(t3(f_d), psi_d)
    return arr33(R_c), n, nk


@njit(**JIT)
def thrust_frame_jet3(f_d, f_d_dot, f_d_ddot, psi_d, psi_d_dot, psi_d_ddot):
    """``R_c``, ``omega_c``, ``omega_c_dot`` and ``|b_c3 x b_d|``.

    ``b_c3 = f_d/|f_d|`` (eq:quad_rot_mat), ``b_c2 = b_c3 x b_d/|b_c3 x b_d|``,
    ``b_c1 = b_c2 x b_c3`` (eq:bc23), ``b_d = (cos psi_d, sin psi_d, 0)`` (eq:bd).
    The caller checks ``|f_d|`` and the returned ``|b_c3 x b_d|`` against zero
    (Proposition prop:goodR_c). Scalar code on tuples (no allocation but the three results),
    each sum in the order of the matrix form ``(R_c^T R_c_dot)^vee``,
    ``(R_c^T R_c_ddot - hat(omega_c)^2)^vee``.
    """
    b3, b3_1, b3_2, _ = _unit_jet3(f_d, f_d_dot, f_d_ddot)
    c, s = math.cos(psi_d), math.sin(psi_d)
    bd = (c, s, 0.0)
    bd_1 = (psi_d_dot * -s, psi_d_dot * c, psi_d_dot * 0.0)
    pp = psi_d_dot * psi_d_dot
    bd_2 = (psi_d_ddot * -s - pp * c, psi_d_ddot * c - pp * s, psi_d_ddot * 0.0 - pp * 0.0)
    k0, k1, k2 = _cross_jet3(b3, b3_1, b3_2, bd, bd_1, bd_2)
    b2, b2_1, b2_2, nk = _unit_jet3(k0, k1, k2)
    b1, b1_1, b1_2 = _cross_jet3(b2, b2_1, b2_2, b3, b3_1, b3_2)
    cols = (b1, b2, b3)  # the columns of R_c, R_c_dot, R_c_ddot
    cols1 = (b1_1, b2_1, b3_1)
    cols2 = (b1_2, b2_2, b3_2)

    def mtm_ij(A, B, i, j):  # (A^T B)[i, j] with A, B given by columns
        return A[i][0] * B[j][0] + A[i][1] * B[j][1] + A[i][2] * B[j][2]

    # eq:quad_ang_vel
    w0 = 0.5 * (mtm_ij(cols, cols1, 2, 1) - mtm_ij(cols, cols1, 1, 2))
    w1 = 0.5 * (mtm_ij(cols, cols1, 0, 2) - mtm_ij(cols, cols1, 2, 0))
    w2 = 0.5 * (mtm_ij(cols, cols1, 1, 0) - mtm_ij(cols, cols1, 0, 1))
    W = ((0.0, -w2, w1), (w2, 0.0, -w0), (-w1, w0, 0.0))  # hat(omega_c), by rows

    def mm_ij(i, j):  # (W W)[i, j]
        return W[i][0] * W[0][j] + W[i][1] * W[1][j] + W[i][2] * W[2][j]

    def t_ij(i, j):  # R_c^T R_c_ddot - W^2
        return mtm_ij(cols, cols2, i, j) - mm_ij(i, j)

    R_c = ((b1[0], b2[0], b3[0]), (b1[1], b2[1], b3[1]), (b1[2], b2[2], b3[2]))
    omega_c = (w0, w1, w2)
    omega_c_dot = (  # eq:quad_ang_acc
        0.5 * (t_ij(2, 1) - t_ij(1, 2)),
        0.5 * (t_ij(0, 2) - t_ij(2, 0)),
        0.5 * (t_ij(1, 0) - t_ij(0, 1)),
    )
    return R_c, omega_c, omega_c_dot, nk


@njit(**JIT)
def thrust_frame_jet(f_d, f_d_dot, f_d_ddot, psi_d, psi_d_dot, psi_d_ddot):
    """``R_c``, ``omega_c``, ``omega_c_dot`` and ``|b_c3 x b_d|`` (:func:`thrust_frame_jet3` on arrays).

    ``b_c3 = f_d/|f_d|`` (eq:quad_rot_mat), ``b_c2 = b_c3 x b_d/|b_c3 x b_d|``,
    ``b_c1 = b_c2 x b_c3`` (eq:bc23), ``b_d = (cos psi_d, sin psi_d, 0)`` (eq:bd).
    The caller checks ``|f_d|`` and the returned ``|b_c3 x b_d|`` against zero
    (Proposition prop:goodR_c).
    """
    R_c, w, w1, nk = thrust_frame_jet3(t3(f_d), t3(f_d_dot), t3(f_d_ddot), psi_d, psi_d_dot, psi_d_ddot)
    return arr33(R_c), arr3(w), arr3(w1), nk


@njit(**JIT)
def attitude_error3(R, R_p, K_R):
    """:func:`attitude_error` on row tuples (:mod:`.vec3`)."""
    R_e = mmt(R, R_p)  # eq:att_err
    return R_e, vee(mm(K_R, R_e))  # eq:e_R


@njit(**JIT)
def attitude_error(R, R_p, K_R):
    """Left error ``R_e = R R_p^T`` (eq:att_err) and ``e_R = skew(K_R R_e)^vee`` (eq:e_R)."""
    R_e, e_R = attitude_error3(m33(R), m33(R_p), m33(K_R))
    return arr33(R_e), arr3(e_R)


@njit(**JIT)
def navigation_psi(R_e, K_R):
    """``Psi_KR(R_e) = tr(K_R (I - R_e))/2`` (paper, Notation)."""
    KRe = mm(m33(K_R), m33(R_e))
    return 0.5 * (K_R[0, 0] + K_R[1, 1] + K_R[2, 2] - KRe[0][0] - KRe[1][1] - KRe[2][2])


@njit(**JIT)
def torque3(R, omega, R_p, omega_p, omega_p_dot, J, K_R, K_omega):
    """:func:`torque` on row tuples and 3-tuples (:mod:`.vec3`)."""
    R_e, e_R = attitude_error3(R, R_p, K_R)
    e_omega = sub(omega, omega_p)  # eq:ang_vel_err
    # -R_p^T e_R - K_omega e_omega + J omega_p_dot + omega_p x J omega, summed left to right
    tau_c = sub(neg(mtv(R_p, e_R)), mv(K_omega, e_omega))  # eq:cont_torque
    tau_c = add(add(tau_c, mv(J, omega_p_dot)), cross(omega_p, mv(J, omega)))
    return tau_c, R_e, e_R, e_omega


@njit(**JIT)
def torque(R, omega, R_p, omega_p, omega_p_dot, J, K_R, K_omega):
    """``tau_c`` [N m] of eq:cont_torque, with ``e_R`` and ``e_omega = omega - omega_p`` (eq:ang_vel_err)."""
    tau_c, R_e, e_R, e_omega = torque3(
        m33(R), t3(omega), m33(R_p), t3(omega_p), t3(omega_p_dot), m33(J), m33(K_R), m33(K_omega)
    )
    return arr3(tau_c), arr33(R_e), arr3(e_R), arr3(e_omega)
