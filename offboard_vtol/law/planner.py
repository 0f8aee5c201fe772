"""The attitude planner: ``R_p = R_c R_r`` with static or dynamic ``R_r``.

* Static planner (coplanar rotors, Corollary cor:vectored-thrust):
  ``omega_r = 0`` and ``R_r`` constant (the identity unless set), so
  ``R_p = R_c R_r``, ``omega_p = R_r^T omega_c``, ``omega_p_dot = R_r^T omega_c_dot``.
* Dynamic planner (tilted rotors, force in a cone of half-angle ``theta_M``):
  ``omega_r = b_r3 x Proj_G(omega_r^d x b_r3) + (b_r3.omega_r^d) b_r3``
  (eq:rel_ang_vel_tilt) with ``omega_r^d = R_r omega_d - omega_c - R_r R_d^T e_R^p``
  (eq:omega_r_des), ``e_R^p = k_d skew(R_e^p)^vee``, ``R_e^p = R_p R_d^T``
  (eq:planner_att_err). ``R_r_dot = hat(omega_r) R_r`` (eq:rel_att_dyn, left
  product: ``omega_r`` is in the frame of ``R_c``).

In both: ``omega_p = R_r^T (omega_c + omega_r)`` (eq:planner_ang_vel) and
``omega_p_dot = R_r^T (omega_c_dot + omega_r_dot - omega_r x omega_c)``
(eq:planner_ang_acc). ``omega_r_dot`` is exact: the derivative of
``omega_r^d`` is taken along the motion and ``Proj_G`` is differentiated
analytically (:func:`offboard_vtol.projection.proj_dot`).

``R_r`` is integrated on SO(3) with the exponential map, in sub-steps small
enough that one step moves ``b_r3`` by at most an eighth of the projection
band; after a step ``b_r3`` is clamped onto the cone if it left it (counted;
zero clamps in a healthy run).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .geometry import expm_so3, mm, mtv, norm, project_to_so3
from .jit import JIT
from .projection import proj3, proj_dot3

__all__ = [
    "desired_relative_rate",
    "relative_rate",
    "dynamic_planner",
    "static_planner",
    "advance_relative",
    "band_edge",
]


# 3-tuples of floats: the hot path allocates nothing; each sum in the order of the vector form
@njit(**JIT)
def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(**JIT)
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(**JIT)
def _mv(A, v):  # A @ v
    return (
        A[0, 0] * v[0] + A[0, 1] * v[1] + A[0, 2] * v[2],
        A[1, 0] * v[0] + A[1, 1] * v[1] + A[1, 2] * v[2],
        A[2, 0] * v[0] + A[2, 1] * v[1] + A[2, 2] * v[2],
    )


@njit(**JIT)
def _mtv(A, v):  # A.T @ v
    return (
        A[0, 0] * v[0] + A[1, 0] * v[1] + A[2, 0] * v[2],
        A[0, 1] * v[0] + A[1, 1] * v[1] + A[2, 1] * v[2],
        A[0, 2] * v[0] + A[1, 2] * v[1] + A[2, 2] * v[2],
    )


@njit(**JIT)
def _t(a):
    return (a[0], a[1], a[2])


@njit(**JIT)
def _arr(t):
    out = np.empty(3)
    out[0], out[1], out[2] = t[0], t[1], t[2]
    return out


@njit(**JIT)
def _vee_abt(A, B, k):
    """``k vee(A B^T)`` (as ``k * vee(mmt(A, B))``)."""

    def ab(i, j):
        return A[i, 0] * B[j, 0] + A[i, 1] * B[j, 1] + A[i, 2] * B[j, 2]

    return (k * (0.5 * (ab(2, 1) - ab(1, 2))), k * (0.5 * (ab(0, 2) - ab(2, 0))), k * (0.5 * (ab(1, 0) - ab(0, 1))))


@njit(**JIT)
def _desired3(R_r, R_c, omega_c, R_d, omega_d, k_d):
    """``(omega_r^d, R_p, e_R^p)`` with ``omega_r^d``, ``e_R^p`` as tuples."""
    R_p = mm(R_c, R_r)  # eq:ref_att_decomp
    e_R_p = _vee_abt(R_p, R_d, k_d)  # eq:planner_att_err
    a = _mv(R_r, omega_d)
    b = _mv(R_r, _mtv(R_d, e_R_p))
    omega_rd = (a[0] - omega_c[0] - b[0], a[1] - omega_c[1] - b[1], a[2] - omega_c[2] - b[2])  # eq:omega_r_des
    return omega_rd, R_p, e_R_p


@njit(**JIT)
def _relative3(R_r, omega_rd, delta, eps, eta):
    """``(omega_r, b_r3, y, P, w)`` of eq:rel_ang_vel_tilt as tuples."""
    b = (R_r[0, 2], R_r[1, 2], R_r[2, 2])
    y = _cross(omega_rd, b)
    P, w = proj3(b, y, delta, eps, eta)
    c = _cross(b, P)
    d = _dot(b, omega_rd)
    omega_r = (c[0] + d * b[0], c[1] + d * b[1], c[2] + d * b[2])  # eq:rel_ang_vel_tilt
    return omega_r, b, y, P, w


@njit(**JIT)
def desired_relative_rate(R_r, R_c, omega_c, R_d, omega_d, k_d):
    """``(omega_r^d, R_p, e_R^p)`` (eq:omega_r_des, eq:planner_att_err)."""
    omega_rd, R_p, e_R_p = _desired3(R_r, R_c, _t(omega_c), R_d, _t(omega_d), k_d)
    return _arr(omega_rd), R_p, _arr(e_R_p)


@njit(**JIT)
def relative_rate(R_r, omega_rd, delta, eps, eta):
    """``(omega_r, b_r3, y, P, w)`` of eq:rel_ang_vel_tilt with ``y = omega_r^d x b_r3``."""
    omega_r, b, y, P, w = _relative3(R_r, _t(omega_rd), delta, eps, eta)
    return _arr(omega_r), _arr(b), _arr(y), _arr(P), w


@njit(**JIT)
def dynamic_planner(R_c, omega_c, omega_c_dot, R_d, omega_d, omega_d_dot, R_r, k_d, delta, eps, eta):
    """``(R_p, omega_p, omega_p_dot, omega_r, w)`` of the dynamic planner."""
    w_c, w_c1, w_d, w_d1 = _t(omega_c), _t(omega_c_dot), _t(omega_d), _t(omega_d_dot)
    omega_rd, R_p, e_R_p = _desired3(R_r, R_c, w_c, R_d, w_d, k_d)
    omega_r, b, y, P, w = _relative3(R_r, omega_rd, delta, eps, eta)
    omega_p = _mtv(R_r, (w_c[0] + omega_r[0], w_c[1] + omega_r[1], w_c[2] + omega_r[2]))  # eq:planner_ang_vel
    # --- derivatives along the motion -------------------------------------
    # R_e^p_dot = R_p hat(omega_p - omega_d) R_d^T ; e_R^p_dot = k_d vee(.)
    dW = (omega_p[0] - w_d[0], omega_p[1] - w_d[1], omega_p[2] - w_d[2])
    Rpd = np.zeros((3, 3))
    Rpd[0, 1], Rpd[0, 2], Rpd[1, 2] = -dW[2], dW[1], -dW[0]
    Rpd[1, 0], Rpd[2, 0], Rpd[2, 1] = dW[2], -dW[1], dW[0]
    e_R_p_dot = _vee_abt(mm(R_p, Rpd), R_d, k_d)
    Rd_e = _mtv(R_d, e_R_p)
    c = _cross(w_d, Rd_e)
    m = _mtv(R_d, e_R_p_dot)
    Rd_e_dot = (-c[0] + m[0], -c[1] + m[1], -c[2] + m[2])  # d/dt(R_d^T e_R^p)
    Rr_wd = _mv(R_r, w_d)
    Rr_Rd_e = _mv(R_r, Rd_e)
    A = _cross(omega_r, Rr_wd)
    B = _mv(R_r, w_d1)
    D = _cross(omega_r, Rr_Rd_e)
    E = _mv(R_r, Rd_e_dot)
    omega_rd_dot = (
        A[0] + B[0] - w_c1[0] - D[0] - E[0],
        A[1] + B[1] - w_c1[1] - D[1] - E[1],
        A[2] + B[2] - w_c1[2] - D[2] - E[2],
    )
    b_dot = _cross(omega_r, b)
    y1, y2 = _cross(omega_rd_dot, b), _cross(omega_rd, b_dot)
    y_dot = (y1[0] + y2[0], y1[1] + y2[1], y1[2] + y2[2])
    P_dot = proj_dot3(b, y, b_dot, y_dot, delta, eps, eta)
    s = _dot(b, omega_rd)
    s_dot = _dot(b_dot, omega_rd) + _dot(b, omega_rd_dot)
    F, G = _cross(b_dot, P), _cross(b, P_dot)
    omega_r_dot = (
        F[0] + G[0] + s_dot * b[0] + s * b_dot[0],
        F[1] + G[1] + s_dot * b[1] + s * b_dot[1],
        F[2] + G[2] + s_dot * b[2] + s * b_dot[2],
    )
    H = _cross(omega_r, w_c)
    v = (w_c1[0] + omega_r_dot[0] - H[0], w_c1[1] + omega_r_dot[1] - H[1], w_c1[2] + omega_r_dot[2] - H[2])
    omega_p_dot = _mtv(R_r, v)  # eq:planner_ang_acc
    return R_p, _arr(omega_p), _arr(omega_p_dot), _arr(omega_r), w


@njit(**JIT)
def static_planner(R_c, omega_c, omega_c_dot, R_r):
    """``(R_p, omega_p, omega_p_dot)`` with ``omega_r = 0`` (static planning)."""
    return mm(R_c, R_r), mtv(R_r, omega_c), mtv(R_r, omega_c_dot)


@njit(**JIT)
def band_edge(theta_M, eps):
    """``theta_b = asin(sin(theta_M)/sqrt(1+eps))`` (Definition def:track_att_tilt) [rad]."""
    return math.asin(math.sin(theta_M) / math.sqrt(1.0 + eps))


@njit(**JIT)
def _omega_r(R_r, R_c, omega_c, R_d, omega_d, k_d, delta, eps, eta):
    omega_rd, _, _ = _desired3(R_r, R_c, _t(omega_c), R_d, _t(omega_d), k_d)
    omega_r, _, _, _, _ = _relative3(R_r, omega_rd, delta, eps, eta)
    return _arr(omega_r)


@njit(**JIT)
def advance_relative(R_r, R_c, omega_c, R_d, omega_d, k_d, theta_M, eps, eta, dt):
    """Integrate ``R_r_dot = hat(omega_r) R_r`` over ``dt`` with ``R_c``, ``omega_c``,
    ``R_d``, ``omega_d`` held (zero-order hold of the controller's inputs).

    Explicit midpoint rule on SO(3) (second order, exponential map), in
    sub-steps that move ``b_r3`` by at most an eighth of the projection band.
    A first-order step would drift out of the cone: a step tangent to the
    cone's edge leaves it at second order (the edge is a small circle).
    Returns ``(R_r_next, clamped, n_sub)``; ``clamped`` is 1 when ``b_r3`` had
    left the cone ``e3.b_r3 >= cos(theta_M)`` by more than 1e-12 rad and was
    put back on it.
    """
    delta = math.sin(theta_M)
    step_angle = (theta_M - band_edge(theta_M, eps)) / 8.0
    omega_r = _omega_r(R_r, R_c, omega_c, R_d, omega_d, k_d, delta, eps, eta)
    n_sub = int(math.ceil(norm(omega_r) * dt / step_angle))
    if n_sub < 1:
        n_sub = 1
    if n_sub > 256:
        n_sub = 256
    h = dt / n_sub
    R = R_r.copy()
    for k in range(n_sub):
        if k > 0:
            omega_r = _omega_r(R, R_c, omega_c, R_d, omega_d, k_d, delta, eps, eta)
        R_mid = mm(expm_so3(omega_r * (0.5 * h)), R)
        omega_mid = _omega_r(R_mid, R_c, omega_c, R_d, omega_d, k_d, delta, eps, eta)
        R = mm(expm_so3(omega_mid * h), R)
    R = project_to_so3(R)
    clamped = 0
    b = R[:, 2].copy()
    a = np.array([b[1], -b[0], 0.0])  # b x e3
    na = norm(a)
    th = math.atan2(na, b[2])
    if th > theta_M + 1e-12:
        # rotate b toward e3 about a/|a| by (theta - theta_M)
        R = mm(expm_so3(a * ((th - theta_M) / na)), R)
        clamped = 1
    return R, clamped, n_sub
