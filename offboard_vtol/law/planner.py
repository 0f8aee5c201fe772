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

from numba import njit

from .jit import JIT
from .projection import proj3, proj_dot3
from .vec3 import add, arr3, arr33, col, cross, dot, expm, hat, m33, mm, mmt, mtv, mv, norm, project, scale, t3, vee

__all__ = [
    "desired_relative_rate",
    "relative_rate",
    "dynamic_planner",
    "static_planner",
    "advance_relative",
    "band_edge",
]


# The kernels on tuples (:mod:`.vec3`; matrices as row tuples) allocate nothing; each sum in
# the order of the vector form. The array functions below wrap them.


@njit(**JIT)
def _vee_abt(A, B, k):
    """``k vee(A B^T)`` (as ``k * vee(mmt(A, B))``)."""
    return scale(k, vee(mmt(A, B)))


@njit(**JIT)
def desired_relative_rate3(R_r, R_c, omega_c, R_d, omega_d, k_d):
    """``(omega_r^d, R_p, e_R^p)`` (eq:omega_r_des, eq:planner_att_err) on tuples."""
    R_p = mm(R_c, R_r)  # eq:ref_att_decomp
    e_R_p = _vee_abt(R_p, R_d, k_d)  # eq:planner_att_err
    a = mv(R_r, omega_d)
    b = mv(R_r, mtv(R_d, e_R_p))
    omega_rd = (a[0] - omega_c[0] - b[0], a[1] - omega_c[1] - b[1], a[2] - omega_c[2] - b[2])  # eq:omega_r_des
    return omega_rd, R_p, e_R_p


@njit(**JIT)
def relative_rate3(R_r, omega_rd, delta, eps, eta):
    """``(omega_r, b_r3, y, P, w)`` of eq:rel_ang_vel_tilt on tuples."""
    b = col(R_r, 2)
    y = cross(omega_rd, b)
    P, w = proj3(b, y, delta, eps, eta)
    c = cross(b, P)
    d = dot(b, omega_rd)
    omega_r = (c[0] + d * b[0], c[1] + d * b[1], c[2] + d * b[2])  # eq:rel_ang_vel_tilt
    return omega_r, b, y, P, w


@njit(**JIT)
def desired_relative_rate(R_r, R_c, omega_c, R_d, omega_d, k_d):
    """``(omega_r^d, R_p, e_R^p)`` (eq:omega_r_des, eq:planner_att_err)."""
    omega_rd, R_p, e_R_p = desired_relative_rate3(m33(R_r), m33(R_c), t3(omega_c), m33(R_d), t3(omega_d), k_d)
    return arr3(omega_rd), arr33(R_p), arr3(e_R_p)


@njit(**JIT)
def relative_rate(R_r, omega_rd, delta, eps, eta):
    """``(omega_r, b_r3, y, P, w)`` of eq:rel_ang_vel_tilt with ``y = omega_r^d x b_r3``."""
    omega_r, b, y, P, w = relative_rate3(m33(R_r), t3(omega_rd), delta, eps, eta)
    return arr3(omega_r), arr3(b), arr3(y), arr3(P), w


@njit(**JIT)
def planner_rates3(R_r, R_c, omega_c, R_d, omega_d, k_d, delta, eps, eta):
    """The dynamic planner's rates: ``(omega_r^d, R_p, e_R^p, omega_r, b_r3, y, P, w, omega_p)``
    (eq:omega_r_des, eq:rel_ang_vel_tilt, eq:planner_ang_vel). They need ``omega_c`` and not
    ``omega_c_dot``, so the law computes them once, before ``f_d_ddot``."""
    omega_rd, R_p, e_R_p = desired_relative_rate3(R_r, R_c, omega_c, R_d, omega_d, k_d)
    omega_r, b, y, P, w = relative_rate3(R_r, omega_rd, delta, eps, eta)
    omega_p = mtv(R_r, add(omega_c, omega_r))  # eq:planner_ang_vel
    return omega_rd, R_p, e_R_p, omega_r, b, y, P, w, omega_p


@njit(**JIT)
def dynamic_planner3(R_c, omega_c, omega_c_dot, R_d, omega_d, omega_d_dot, R_r, k_d, delta, eps, eta):
    """:func:`dynamic_planner` on tuples."""
    rates = planner_rates3(R_r, R_c, omega_c, R_d, omega_d, k_d, delta, eps, eta)
    return planner_accelerations3(rates, omega_c, omega_c_dot, R_d, omega_d, omega_d_dot, R_r, k_d, delta, eps, eta)


@njit(**JIT)
def planner_accelerations3(rates, omega_c, omega_c_dot, R_d, omega_d, omega_d_dot, R_r, k_d, delta, eps, eta):
    """``(R_p, omega_p, omega_p_dot, omega_r, w)`` from :func:`planner_rates3` (eq:planner_ang_acc)."""
    w_c, w_c1, w_d, w_d1 = omega_c, omega_c_dot, omega_d, omega_d_dot
    omega_rd, R_p, e_R_p, omega_r, b, y, P, w, omega_p = rates
    # --- derivatives along the motion -------------------------------------
    # R_e^p_dot = R_p hat(omega_p - omega_d) R_d^T ; e_R^p_dot = k_d vee(.)
    dW = (omega_p[0] - w_d[0], omega_p[1] - w_d[1], omega_p[2] - w_d[2])
    e_R_p_dot = _vee_abt(mm(R_p, hat(dW)), R_d, k_d)
    Rd_e = mtv(R_d, e_R_p)
    c = cross(w_d, Rd_e)
    m = mtv(R_d, e_R_p_dot)
    Rd_e_dot = (-c[0] + m[0], -c[1] + m[1], -c[2] + m[2])  # d/dt(R_d^T e_R^p)
    Rr_wd = mv(R_r, w_d)
    Rr_Rd_e = mv(R_r, Rd_e)
    A = cross(omega_r, Rr_wd)
    B = mv(R_r, w_d1)
    D = cross(omega_r, Rr_Rd_e)
    E = mv(R_r, Rd_e_dot)
    omega_rd_dot = (
        A[0] + B[0] - w_c1[0] - D[0] - E[0],
        A[1] + B[1] - w_c1[1] - D[1] - E[1],
        A[2] + B[2] - w_c1[2] - D[2] - E[2],
    )
    b_dot = cross(omega_r, b)
    y1, y2 = cross(omega_rd_dot, b), cross(omega_rd, b_dot)
    y_dot = (y1[0] + y2[0], y1[1] + y2[1], y1[2] + y2[2])
    P_dot = proj_dot3(b, y, b_dot, y_dot, delta, eps, eta)
    s = dot(b, omega_rd)
    s_dot = dot(b_dot, omega_rd) + dot(b, omega_rd_dot)
    F, G = cross(b_dot, P), cross(b, P_dot)
    omega_r_dot = (
        F[0] + G[0] + s_dot * b[0] + s * b_dot[0],
        F[1] + G[1] + s_dot * b[1] + s * b_dot[1],
        F[2] + G[2] + s_dot * b[2] + s * b_dot[2],
    )
    H = cross(omega_r, w_c)
    v = (w_c1[0] + omega_r_dot[0] - H[0], w_c1[1] + omega_r_dot[1] - H[1], w_c1[2] + omega_r_dot[2] - H[2])
    omega_p_dot = mtv(R_r, v)  # eq:planner_ang_acc
    return R_p, omega_p, omega_p_dot, omega_r, w


@njit(**JIT)
def dynamic_planner(R_c, omega_c, omega_c_dot, R_d, omega_d, omega_d_dot, R_r, k_d, delta, eps, eta):
    """``(R_p, omega_p, omega_p_dot, omega_r, w)`` of the dynamic planner."""
    R_p, omega_p, omega_p_dot, omega_r, w = dynamic_planner3(
        m33(R_c), t3(omega_c), t3(omega_c_dot), m33(R_d), t3(omega_d), t3(omega_d_dot), m33(R_r), k_d, delta, eps, eta
    )
    return arr33(R_p), arr3(omega_p), arr3(omega_p_dot), arr3(omega_r), w


@njit(**JIT)
def static_planner3(R_c, omega_c, omega_c_dot, R_r):
    """:func:`static_planner` on tuples."""
    return mm(R_c, R_r), mtv(R_r, omega_c), mtv(R_r, omega_c_dot)


@njit(**JIT)
def static_planner(R_c, omega_c, omega_c_dot, R_r):
    """``(R_p, omega_p, omega_p_dot)`` with ``omega_r = 0`` (static planning)."""
    R_p, omega_p, omega_p_dot = static_planner3(m33(R_c), t3(omega_c), t3(omega_c_dot), m33(R_r))
    return arr33(R_p), arr3(omega_p), arr3(omega_p_dot)


@njit(**JIT)
def band_edge(theta_M, eps):
    """``theta_b = asin(sin(theta_M)/sqrt(1+eps))`` (Definition def:track_att_tilt) [rad]."""
    return math.asin(math.sin(theta_M) / math.sqrt(1.0 + eps))


@njit(**JIT)
def _omega_r(R_r, R_c, omega_c, R_d, omega_d, k_d, delta, eps, eta):
    omega_rd, _, _ = desired_relative_rate3(R_r, R_c, omega_c, R_d, omega_d, k_d)
    omega_r, _, _, _, _ = relative_rate3(R_r, omega_rd, delta, eps, eta)
    return omega_r


@njit(**JIT)
def advance_relative3(omega_r, R_r, R_c, omega_c, R_d, omega_d, k_d, theta_M, eps, eta, dt):
    """:func:`advance_relative` on tuples, given ``omega_r`` at ``R_r`` (the law has it)."""
    delta = math.sin(theta_M)
    step_angle = (theta_M - band_edge(theta_M, eps)) / 8.0
    n_sub = int(math.ceil(norm(omega_r) * dt / step_angle))
    if n_sub < 1:
        n_sub = 1
    if n_sub > 256:
        n_sub = 256
    h = dt / n_sub
    R = R_r
    for k in range(n_sub):
        if k > 0:
            omega_r = _omega_r(R, R_c, omega_c, R_d, omega_d, k_d, delta, eps, eta)
        R_mid = mm(expm(scale(0.5 * h, omega_r)), R)
        omega_mid = _omega_r(R_mid, R_c, omega_c, R_d, omega_d, k_d, delta, eps, eta)
        R = mm(expm(scale(h, omega_mid)), R)
    R = project(R)
    clamped = 0
    b = col(R, 2)
    a = (b[1], -b[0], 0.0)  # b x e3
    na = norm(a)
    th = math.atan2(na, b[2])
    if th > theta_M + 1e-12:
        # rotate b toward e3 about a/|a| by (theta - theta_M)
        R = mm(expm(scale((th - theta_M) / na, a)), R)
        clamped = 1
    return R, clamped, n_sub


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
    R_r, R_c, omega_c, R_d, omega_d = m33(R_r), m33(R_c), t3(omega_c), m33(R_d), t3(omega_d)
    omega_r = _omega_r(R_r, R_c, omega_c, R_d, omega_d, k_d, math.sin(theta_M), eps, eta)
    R, clamped, n_sub = advance_relative3(omega_r, R_r, R_c, omega_c, R_d, omega_d, k_d, theta_M, eps, eta, dt)
    return arr33(R), clamped, n_sub
