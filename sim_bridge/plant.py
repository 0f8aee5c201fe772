"""The paper's hexacopter (Section VI) and the design model, integrated with RK4.

State ``s = [x (3), v (3), R (9, row-major), omega (3), w_rotor (n)]`` in the
paper's frame (world ENU, body FLU, ``R = R_world_body``), SI units.

Full plant (``plant: full``, :func:`deriv_full`):

* rotors: first-order lag ``w_dot = (w_cmd - w)/tau_p``, thrust ``T_i = k_f w_i^2``
  along ``u_i``, drag torque ``s_i k_tau w_i^2 u_i`` (see :mod:`offboard_vtol.vehicle.mixer`);
* ``m v_dot = -m g e3 + R F + f_drag + f_ext``,
  ``f_drag = -c_d |v_a| v_a - sum_i c_I sqrt(T_i) (v_i - (v_i . u_i) u_i)`` (eq:drag;
  the paper's ``f_d`` there, ``f_drag`` here), ``v_a = v - v_wind`` and the hub
  velocities ``v_i = v_a + R (omega x p_i)``, ``u_i`` in the world;
* ``J omega_dot = -omega x J omega + tau - D_a omega + tau_ext``.

Design model (``plant: ideal``, :func:`deriv_ideal`, dyn4cont1-4): the commanded wrench
``(f_c, tau_c)`` acts exactly; no rotors, no drag, no damping.

Fixed-step RK4; ``R`` is put back on SO(3) after every step.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from offboard_vtol.law import vec3
from offboard_vtol.law.jit import JIT

__all__ = [
    "S_X",
    "S_V",
    "S_R",
    "S_W",
    "N_BASE",
    "deriv_full",
    "deriv_ideal",
    "rk4_full",
    "rk4_ideal",
    "advance_full",
    "advance_ideal",
    "advance_rows",
    "deriv_rows",
    "rk4_rows",
    "rk4_scratch",
    "load_rotors",
    "load_commands",
    "constants3",
    "K_ROWS",
    "PLANT_PARAMS",
    "state_finite",
]

# state vector offsets
S_X, S_V, S_R, S_W, N_BASE = 0, 3, 6, 15, 18  # x (3), v (3), R row-major (9), omega (3); rotor speeds from N_BASE
# plant parameter vector
(PP_M, PP_G, PP_CD, PP_CI, PP_KF, PP_KT, PP_TAU) = range(7)
PLANT_PARAMS = 7


@njit(**JIT)
def _rigid_body(X, xr, F0, F1, F2, t0, t1, t2, J, Jinv, D, dr):
    """Kinematics and the rigid body: ``x_dot = v``, ``R_dot = R hat(omega)``,
    ``v_dot = F_world / m`` (``F / m`` given, gravity included by the caller), Euler's equation.
    The state is row ``xr`` of ``X``, its derivative goes to row ``dr`` of ``D`` (2-D arrays: the
    RK4 stages are rows of one scratch array, passed once). ``J``, ``Jinv``: 3-tuples of rows."""
    w0, w1, w2 = X[xr, S_W], X[xr, S_W + 1], X[xr, S_W + 2]
    for i in range(3):
        D[dr, S_X + i] = X[xr, S_V + i]
    D[dr, S_V], D[dr, S_V + 1], D[dr, S_V + 2] = F0, F1, F2
    for i in range(3):
        r0, r1, r2 = X[xr, S_R + 3 * i], X[xr, S_R + 3 * i + 1], X[xr, S_R + 3 * i + 2]
        # row i of R hat(omega)
        D[dr, S_R + 3 * i] = r1 * w2 - r2 * w1
        D[dr, S_R + 3 * i + 1] = r2 * w0 - r0 * w2
        D[dr, S_R + 3 * i + 2] = r0 * w1 - r1 * w0
    Jw0 = J[0][0] * w0 + J[0][1] * w1 + J[0][2] * w2
    Jw1 = J[1][0] * w0 + J[1][1] * w1 + J[1][2] * w2
    Jw2 = J[2][0] * w0 + J[2][1] * w1 + J[2][2] * w2
    m0 = t0 - (w1 * Jw2 - w2 * Jw1)
    m1 = t1 - (w2 * Jw0 - w0 * Jw2)
    m2 = t2 - (w0 * Jw1 - w1 * Jw0)
    for i in range(3):
        D[dr, S_W + i] = Jinv[i][0] * m0 + Jinv[i][1] * m1 + Jinv[i][2] * m2


@njit(**JIT)
def deriv_full(s, w_cmd, prm, J, Jinv, D_a, p, u, spin, wind, f_ext, tau_ext, ds):
    """``ds = ds/dt`` of the full plant; returns nothing. ``p``, ``u`` (n, 3) in body axes."""
    W = rk4_scratch(s.shape[0], w_cmd, p, u, spin)
    deriv_rows(s, W, vec3.t3(wind), constants3(prm, J, Jinv, D_a, f_ext, tau_ext))
    for i in range(s.shape[0]):
        ds[i] = W[0, i]


@njit(**JIT)
def deriv_rows(s, W, wind, c):
    """:func:`deriv_full` on a filled scratch ``W`` (:func:`rk4_scratch`): ``ds/dt`` into row 0."""
    _rk4_start(s, W)
    _deriv_full3(W, K_START, 0, wind, c)


@njit(**JIT)
def constants3(prm, J, Jinv, D_a, f_ext, tau_ext):
    """What :func:`_deriv_full3` reads besides the state, the rotors and the wind, as floats and
    tuples: read once per run or chunk (passing an array to a compiled call costs a reference
    count, an atomic increment and decrement, on every call)."""
    return (
        prm[PP_M],
        prm[PP_G],
        prm[PP_KF],
        prm[PP_KT],
        prm[PP_CD],
        prm[PP_CI],
        prm[PP_TAU],
        vec3.m33(J),
        vec3.m33(Jinv),
        vec3.t3(D_a),
        vec3.t3(f_ext),
        vec3.t3(tau_ext),
    )


@njit(**JIT)
def _deriv_full3(W, xr, dr, wind, c):
    """:func:`deriv_full` of the state in row ``xr`` of ``W`` into row ``dr`` (the RK4 scratch,
    :func:`rk4_scratch`: the rotor commands and geometry are rows of it too), the wind a 3-tuple,
    the other constants ``c`` as floats and tuples (:func:`constants3`).

    Scalar code, no allocation, one array (the hot path of every run): each sum is formed in the
    order the vector form ``F += T u_i``, ``v_i = v_a + R (omega x p_i)`` writes it.
    """
    m, g, k_f, k_tau, c_d, c_I, tau_p, J, Jinv, D_a, f_ext, tau_ext = c
    n = W.shape[1] - N_BASE
    R00, R01, R02 = W[xr, S_R], W[xr, S_R + 1], W[xr, S_R + 2]
    R10, R11, R12 = W[xr, S_R + 3], W[xr, S_R + 4], W[xr, S_R + 5]
    R20, R21, R22 = W[xr, S_R + 6], W[xr, S_R + 7], W[xr, S_R + 8]
    w0, w1, w2 = W[xr, S_W], W[xr, S_W + 1], W[xr, S_W + 2]
    F0 = F1 = F2 = 0.0
    t0 = t1 = t2 = 0.0
    # air-relative velocity and body drag
    va0, va1, va2 = W[xr, S_V] - wind[0], W[xr, S_V + 1] - wind[1], W[xr, S_V + 2] - wind[2]
    nva = math.sqrt(va0 * va0 + va1 * va1 + va2 * va2)
    kd = -c_d * nva
    fd0, fd1, fd2 = kd * va0, kd * va1, kd * va2
    for i in range(n):
        wi = W[xr, N_BASE + i]
        if wi < 0.0:
            wi = 0.0
        T = k_f * wi * wi
        u0, u1, u2 = W[K_U, i], W[K_U + 1, i], W[K_U + 2, i]
        p0, p1, p2 = W[K_P, i], W[K_P + 1, i], W[K_P + 2, i]
        si = W[K_SPIN, i]
        F0 += T * u0
        F1 += T * u1
        F2 += T * u2
        t0 += p1 * T * u2 - p2 * T * u1 + si * k_tau * wi * wi * u0
        t1 += p2 * T * u0 - p0 * T * u2 + si * k_tau * wi * wi * u1
        t2 += p0 * T * u1 - p1 * T * u0 + si * k_tau * wi * wi * u2
        if c_I > 0.0 and T > 0.0:
            # hub velocity v_i = v_a + R (omega x p_i); rotor axis in the world R u_i
            x0, x1, x2 = w1 * p2 - w2 * p1, w2 * p0 - w0 * p2, w0 * p1 - w1 * p0
            vi0 = va0 + (R00 * x0 + R01 * x1 + R02 * x2)
            vi1 = va1 + (R10 * x0 + R11 * x1 + R12 * x2)
            vi2 = va2 + (R20 * x0 + R21 * x1 + R22 * x2)
            uw0 = R00 * u0 + R01 * u1 + R02 * u2
            uw1 = R10 * u0 + R11 * u1 + R12 * u2
            uw2 = R20 * u0 + R21 * u1 + R22 * u2
            d = vi0 * uw0 + vi1 * uw1 + vi2 * uw2
            ki = c_I * math.sqrt(T)
            fd0 -= ki * (vi0 - d * uw0)  # eq:drag
            fd1 -= ki * (vi1 - d * uw1)
            fd2 -= ki * (vi2 - d * uw2)
    t0 += -D_a[0] * w0 + tau_ext[0]
    t1 += -D_a[1] * w1 + tau_ext[1]
    t2 += -D_a[2] * w2 + tau_ext[2]
    Fw0 = ((R00 * F0 + R01 * F1 + R02 * F2) + fd0 + f_ext[0]) / m
    Fw1 = ((R10 * F0 + R11 * F1 + R12 * F2) + fd1 + f_ext[1]) / m
    Fw2 = ((R20 * F0 + R21 * F1 + R22 * F2) + fd2 + f_ext[2]) / m
    Fw2 -= g
    _rigid_body(W, xr, Fw0, Fw1, Fw2, t0, t1, t2, J, Jinv, W, dr)
    for i in range(n):
        W[dr, N_BASE + i] = (W[K_WCMD, i] - W[xr, N_BASE + i]) / tau_p


@njit(**JIT)
def deriv_ideal(s, f_c, tau_c, m, g, J, Jinv, f_ext, tau_ext, ds):
    """The design model dyn4cont1-4 with the commanded wrench."""
    R = s[S_R : S_R + 9]
    Fw0 = ((R[0] * f_c[0] + R[1] * f_c[1] + R[2] * f_c[2]) + f_ext[0]) / m
    Fw1 = ((R[3] * f_c[0] + R[4] * f_c[1] + R[5] * f_c[2]) + f_ext[1]) / m
    Fw2 = ((R[6] * f_c[0] + R[7] * f_c[1] + R[8] * f_c[2]) + f_ext[2]) / m
    Fw2 -= g
    t0, t1, t2 = tau_c[0] + tau_ext[0], tau_c[1] + tau_ext[1], tau_c[2] + tau_ext[2]
    n = s.shape[0]
    _rigid_body(s.reshape((1, n)), 0, Fw0, Fw1, Fw2, t0, t1, t2, vec3.m33(J), vec3.m33(Jinv), ds.reshape((1, n)), 0)
    for i in range(N_BASE, s.shape[0]):
        ds[i] = 0.0


@njit(**JIT)
def state_finite(s) -> bool:
    """Every entry of the state vector finite (no NaN, no infinity)."""
    for i in range(s.shape[0]):
        if not math.isfinite(s[i]):
            return False
    return True


@njit(**JIT)
def _renormalize(s):
    """``R <- R (3 I - R^T R) / 2`` in place (:func:`offboard_vtol.law.vec3.project`, on tuples)."""
    o = S_R
    Q = vec3.project(vec3.m33_at(s, o))
    for i in range(3):
        r = Q[i]
        s[o + 3 * i], s[o + 3 * i + 1], s[o + 3 * i + 2] = r[0], r[1], r[2]


# RK4 on the rows of one scratch W (K_ROWS, len(s)): k1..k4 in rows 0-3, the stage in row 4, the
# state at the start of the step in row 5; then what the full plant's derivative reads besides the
# state, a column per rotor: the commands held, the spin directions, the positions and the axes
# (body; rows K_P + j and K_U + j hold component j). Every array argument of a compiled call costs
# a reference count (an atomic increment and decrement), so the hot calls take this one array.
K_STAGE, K_START, K_WCMD, K_SPIN, K_P, K_U = 4, 5, 6, 7, 8, 11
K_ROWS = 14


@njit(**JIT)
def rk4_scratch(n_state, w_cmd, p, u, spin):
    """The RK4 scratch of a plant with ``n_state`` states, its rotor rows filled."""
    W = np.zeros((K_ROWS, n_state))
    load_rotors(W, w_cmd, p, u, spin)
    return W


@njit(**JIT)
def load_rotors(W, w_cmd, p, u, spin):
    """The rotor commands held and the rotor geometry into their rows of ``W``."""
    for i in range(p.shape[0]):
        W[K_WCMD, i] = w_cmd[i]
        W[K_SPIN, i] = spin[i]
        for j in range(3):
            W[K_P + j, i] = p[i, j]
            W[K_U + j, i] = u[i, j]


@njit(**JIT)
def load_commands(W, w_cmd):
    """A new rotor command held into its row of ``W``."""
    for i in range(w_cmd.shape[0]):
        W[K_WCMD, i] = w_cmd[i]


@njit(**JIT)
def _rk4_start(s, W):
    for i in range(s.shape[0]):
        W[K_START, i] = s[i]


@njit(**JIT)
def _rk4_stage(W, h, k):
    """The stage ``s + h k_k`` into row ``K_STAGE``."""
    for i in range(W.shape[1]):
        W[K_STAGE, i] = W[K_START, i] + h * W[k, i]


@njit(**JIT)
def _rk4_finish(s, dt, W):
    """``s += dt/6 (k1 + 2 k2 + 2 k3 + k4)``, then back on SO(3)."""
    c = dt / 6.0
    for i in range(s.shape[0]):
        s[i] += c * (W[0, i] + 2.0 * W[1, i] + 2.0 * W[2, i] + W[3, i])
    _renormalize(s)


@njit(**JIT)
def rk4_full(s, dt, w_cmd, prm, J, Jinv, D_a, p, u, spin, wind, f_ext, tau_ext, work=None):
    """One RK4 step of the full plant, in place (``work``: a scratch of :func:`rk4_scratch`'s
    shape, filled here; else allocated)."""
    if work is None:
        work = np.zeros((K_ROWS, s.shape[0]))
    load_rotors(work, w_cmd, p, u, spin)
    rk4_rows(s, dt, work, vec3.t3(wind), constants3(prm, J, Jinv, D_a, f_ext, tau_ext))


@njit(**JIT)
def rk4_rows(s, dt, W, wind, c):
    """:func:`rk4_full` on the rows of ``W`` (``K_*``, the rotor rows filled), the wind a 3-tuple and
    the plant's other constants ``c`` (:func:`constants3`) read once."""
    _rk4_start(s, W)
    _deriv_full3(W, K_START, 0, wind, c)
    _rk4_stage(W, 0.5 * dt, 0)
    _deriv_full3(W, K_STAGE, 1, wind, c)
    _rk4_stage(W, 0.5 * dt, 1)
    _deriv_full3(W, K_STAGE, 2, wind, c)
    _rk4_stage(W, dt, 2)
    _deriv_full3(W, K_STAGE, 3, wind, c)
    _rk4_finish(s, dt, W)


@njit(**JIT)
def rk4_ideal(s, dt, f_c, tau_c, m, g, J, Jinv, f_ext, tau_ext, work=None):
    """One RK4 step of the design model, in place (``work``: a (6, len(s)) scratch, else allocated)."""
    if work is None:
        work = np.empty((6, s.shape[0]))
    _rk4_start(s, work)
    deriv_ideal(work[K_START], f_c, tau_c, m, g, J, Jinv, f_ext, tau_ext, work[0])
    _rk4_stage(work, 0.5 * dt, 0)
    deriv_ideal(work[K_STAGE], f_c, tau_c, m, g, J, Jinv, f_ext, tau_ext, work[1])
    _rk4_stage(work, 0.5 * dt, 1)
    deriv_ideal(work[K_STAGE], f_c, tau_c, m, g, J, Jinv, f_ext, tau_ext, work[2])
    _rk4_stage(work, dt, 2)
    deriv_ideal(work[K_STAGE], f_c, tau_c, m, g, J, Jinv, f_ext, tau_ext, work[3])
    _rk4_finish(s, dt, work)


@njit(**JIT)
def advance_full(s, n_steps, dt, w_cmd, prm, J, Jinv, D_a, p, u, spin, wind, f_ext, tau_ext, work=None):
    """``n_steps`` RK4 steps with the rotor command held (zero-order hold); ``work``: rk4_full's
    scratch, made here if not given."""
    if work is None:
        work = np.zeros((K_ROWS, s.shape[0]))
    load_rotors(work, w_cmd, p, u, spin)
    advance_rows(s, n_steps, dt, work, vec3.t3(wind), constants3(prm, J, Jinv, D_a, f_ext, tau_ext))


@njit(**JIT)
def advance_rows(s, n_steps, dt, W, wind, c):
    """:func:`advance_full` on a filled scratch ``W`` (the compiled loop keeps one per chunk)."""
    for _ in range(n_steps):
        rk4_rows(s, dt, W, wind, c)


@njit(**JIT)
def advance_ideal(s, n_steps, dt, f_c, tau_c, m, g, J, Jinv, f_ext, tau_ext):
    work = np.empty((6, s.shape[0]))
    for _ in range(n_steps):
        rk4_ideal(s, dt, f_c, tau_c, m, g, J, Jinv, f_ext, tau_ext, work)
