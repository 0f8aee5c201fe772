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

from .geometry import cross, dot, expm_so3, mm, mmt, mtv, mv, norm, project_to_so3, vee
from .jit import JIT
from .projection import proj, proj_dot

__all__ = [
    "desired_relative_rate",
    "relative_rate",
    "dynamic_planner",
    "static_planner",
    "advance_relative",
    "band_edge",
]


@njit(**JIT)
def desired_relative_rate(R_r, R_c, omega_c, R_d, omega_d, k_d):
    """``(omega_r^d, R_p, e_R^p)`` (eq:omega_r_des, eq:planner_att_err)."""
    R_p = mm(R_c, R_r)  # eq:ref_att_decomp
    R_e_p = mmt(R_p, R_d)  # eq:planner_att_err
    e_R_p = k_d * vee(R_e_p)
    omega_rd = mv(R_r, omega_d) - omega_c - mv(R_r, mtv(R_d, e_R_p))  # eq:omega_r_des
    return omega_rd, R_p, e_R_p


@njit(**JIT)
def relative_rate(R_r, omega_rd, delta, eps, eta):
    """``(omega_r, b_r3, y, P, w)`` of eq:rel_ang_vel_tilt with ``y = omega_r^d x b_r3``."""
    b = R_r[:, 2].copy()
    y = cross(omega_rd, b)
    P, w = proj(b, y, delta, eps, eta)
    omega_r = cross(b, P) + dot(b, omega_rd) * b  # eq:rel_ang_vel_tilt
    return omega_r, b, y, P, w


@njit(**JIT)
def dynamic_planner(R_c, omega_c, omega_c_dot, R_d, omega_d, omega_d_dot, R_r, k_d, delta, eps, eta):
    """``(R_p, omega_p, omega_p_dot, omega_r, w)`` of the dynamic planner."""
    omega_rd, R_p, e_R_p = desired_relative_rate(R_r, R_c, omega_c, R_d, omega_d, k_d)
    omega_r, b, y, P, w = relative_rate(R_r, omega_rd, delta, eps, eta)
    omega_p = mtv(R_r, omega_c + omega_r)  # eq:planner_ang_vel
    # --- derivatives along the motion -------------------------------------
    # R_e^p_dot = R_p hat(omega_p - omega_d) R_d^T ; e_R^p_dot = k_d vee(.)
    dW = omega_p - omega_d
    Rpd = np.zeros((3, 3))
    Rpd[0, 1], Rpd[0, 2], Rpd[1, 2] = -dW[2], dW[1], -dW[0]
    Rpd[1, 0], Rpd[2, 0], Rpd[2, 1] = dW[2], -dW[1], dW[0]
    e_R_p_dot = k_d * vee(mmt(mm(R_p, Rpd), R_d))
    Rd_e = mtv(R_d, e_R_p)
    Rd_e_dot = -cross(omega_d, Rd_e) + mtv(R_d, e_R_p_dot)  # d/dt(R_d^T e_R^p)
    Rr_wd = mv(R_r, omega_d)
    Rr_Rd_e = mv(R_r, Rd_e)
    omega_rd_dot = (
        cross(omega_r, Rr_wd) + mv(R_r, omega_d_dot) - omega_c_dot - cross(omega_r, Rr_Rd_e) - mv(R_r, Rd_e_dot)
    )
    b_dot = cross(omega_r, b)
    y_dot = cross(omega_rd_dot, b) + cross(omega_rd, b_dot)
    P_dot = proj_dot(b, y, b_dot, y_dot, delta, eps, eta)
    s = dot(b, omega_rd)
    s_dot = dot(b_dot, omega_rd) + dot(b, omega_rd_dot)
    omega_r_dot = cross(b_dot, P) + cross(b, P_dot) + s_dot * b + s * b_dot
    omega_p_dot = mtv(R_r, omega_c_dot + omega_r_dot - cross(omega_r, omega_c))  # eq:planner_ang_acc
    return R_p, omega_p, omega_p_dot, omega_r, w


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
    omega_rd, _, _ = desired_relative_rate(R_r, R_c, omega_c, R_d, omega_d, k_d)
    omega_r, _, _, _, _ = relative_rate(R_r, omega_rd, delta, eps, eta)
    return omega_r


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
