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

from offboard_vtol.law.geometry import mv, project_to_so3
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
    "PLANT_PARAMS",
]

# state vector offsets
S_X, S_V, S_R, S_W, N_BASE = 0, 3, 6, 15, 18  # x (3), v (3), R row-major (9), omega (3); rotor speeds from N_BASE
# plant parameter vector
(PP_M, PP_G, PP_CD, PP_CI, PP_KF, PP_KT, PP_TAU) = range(7)
PLANT_PARAMS = 7


@njit(**JIT)
def _rigid_body(s, F_world, tau_body, J, Jinv, ds):
    """Kinematics and the rigid body: ``x_dot = v``, ``R_dot = R hat(omega)``,
    ``v_dot = F_world / m`` (gravity included by the caller), Euler's equation."""
    w0, w1, w2 = s[S_W], s[S_W + 1], s[S_W + 2]
    for i in range(3):
        ds[S_X + i] = s[S_V + i]
        ds[S_V + i] = F_world[i]
    for i in range(3):
        r0, r1, r2 = s[S_R + 3 * i], s[S_R + 3 * i + 1], s[S_R + 3 * i + 2]
        # row i of R hat(omega)
        ds[S_R + 3 * i] = r1 * w2 - r2 * w1
        ds[S_R + 3 * i + 1] = r2 * w0 - r0 * w2
        ds[S_R + 3 * i + 2] = r0 * w1 - r1 * w0
    Jw0 = J[0, 0] * w0 + J[0, 1] * w1 + J[0, 2] * w2
    Jw1 = J[1, 0] * w0 + J[1, 1] * w1 + J[1, 2] * w2
    Jw2 = J[2, 0] * w0 + J[2, 1] * w1 + J[2, 2] * w2
    m0 = tau_body[0] - (w1 * Jw2 - w2 * Jw1)
    m1 = tau_body[1] - (w2 * Jw0 - w0 * Jw2)
    m2 = tau_body[2] - (w0 * Jw1 - w1 * Jw0)
    for i in range(3):
        ds[S_W + i] = Jinv[i, 0] * m0 + Jinv[i, 1] * m1 + Jinv[i, 2] * m2


@njit(**JIT)
def deriv_full(s, w_cmd, prm, J, Jinv, D_a, p, u, spin, wind, f_ext, tau_ext, ds):
    """``ds = ds/dt`` of the full plant; returns nothing. ``p``, ``u`` (n, 3) in body axes."""
    n = p.shape[0]
    m, g = prm[PP_M], prm[PP_G]
    k_f, k_tau = prm[PP_KF], prm[PP_KT]
    c_d, c_I, tau_p = prm[PP_CD], prm[PP_CI], prm[PP_TAU]
    R = s[S_R : S_R + 9].reshape(3, 3)
    w = s[S_W : S_W + 3]
    F = np.zeros(3)
    tau = np.zeros(3)
    # air-relative velocity and body drag
    va = s[S_V : S_V + 3] - wind
    nva = math.sqrt(va[0] * va[0] + va[1] * va[1] + va[2] * va[2])
    f_drag = -c_d * nva * va
    for i in range(n):
        wi = s[N_BASE + i]
        if wi < 0.0:
            wi = 0.0
        T = k_f * wi * wi
        ui = u[i]
        pi = p[i]
        F += T * ui
        tau[0] += pi[1] * T * ui[2] - pi[2] * T * ui[1] + spin[i] * k_tau * wi * wi * ui[0]
        tau[1] += pi[2] * T * ui[0] - pi[0] * T * ui[2] + spin[i] * k_tau * wi * wi * ui[1]
        tau[2] += pi[0] * T * ui[1] - pi[1] * T * ui[0] + spin[i] * k_tau * wi * wi * ui[2]
        if c_I > 0.0 and T > 0.0:
            # hub velocity v_i = v_a + R (omega x p_i); rotor axis in the world R u_i
            wx = np.array([w[1] * pi[2] - w[2] * pi[1], w[2] * pi[0] - w[0] * pi[2], w[0] * pi[1] - w[1] * pi[0]])
            vi = va + mv(R, wx)
            uw = mv(R, ui)
            d = vi[0] * uw[0] + vi[1] * uw[1] + vi[2] * uw[2]
            f_drag -= c_I * math.sqrt(T) * (vi - d * uw)  # eq:drag
    for i in range(3):
        tau[i] += -D_a[i] * w[i] + tau_ext[i]
    F_world = (mv(R, F) + f_drag + f_ext) / m
    F_world[2] -= g
    _rigid_body(s, F_world, tau, J, Jinv, ds)
    for i in range(n):
        ds[N_BASE + i] = (w_cmd[i] - s[N_BASE + i]) / tau_p


@njit(**JIT)
def deriv_ideal(s, f_c, tau_c, m, g, J, Jinv, f_ext, tau_ext, ds):
    """The design model dyn4cont1-4 with the commanded wrench."""
    R = s[S_R : S_R + 9].reshape(3, 3)
    F_world = (mv(R, f_c) + f_ext) / m
    F_world[2] -= g
    tau = tau_c + tau_ext
    _rigid_body(s, F_world, tau, J, Jinv, ds)
    for i in range(N_BASE, s.shape[0]):
        ds[i] = 0.0


@njit(**JIT)
def _renormalize(s):
    R = project_to_so3(s[S_R : S_R + 9].reshape(3, 3).copy())
    for i in range(3):
        for j in range(3):
            s[S_R + 3 * i + j] = R[i, j]


@njit(**JIT)
def rk4_full(s, dt, w_cmd, prm, J, Jinv, D_a, p, u, spin, wind, f_ext, tau_ext):
    """One RK4 step of the full plant, in place."""
    k1 = np.empty_like(s)
    k2 = np.empty_like(s)
    k3 = np.empty_like(s)
    k4 = np.empty_like(s)
    deriv_full(s, w_cmd, prm, J, Jinv, D_a, p, u, spin, wind, f_ext, tau_ext, k1)
    deriv_full(s + 0.5 * dt * k1, w_cmd, prm, J, Jinv, D_a, p, u, spin, wind, f_ext, tau_ext, k2)
    deriv_full(s + 0.5 * dt * k2, w_cmd, prm, J, Jinv, D_a, p, u, spin, wind, f_ext, tau_ext, k3)
    deriv_full(s + dt * k3, w_cmd, prm, J, Jinv, D_a, p, u, spin, wind, f_ext, tau_ext, k4)
    s += (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    _renormalize(s)


@njit(**JIT)
def rk4_ideal(s, dt, f_c, tau_c, m, g, J, Jinv, f_ext, tau_ext):
    """One RK4 step of the design model, in place."""
    k1 = np.empty_like(s)
    k2 = np.empty_like(s)
    k3 = np.empty_like(s)
    k4 = np.empty_like(s)
    deriv_ideal(s, f_c, tau_c, m, g, J, Jinv, f_ext, tau_ext, k1)
    deriv_ideal(s + 0.5 * dt * k1, f_c, tau_c, m, g, J, Jinv, f_ext, tau_ext, k2)
    deriv_ideal(s + 0.5 * dt * k2, f_c, tau_c, m, g, J, Jinv, f_ext, tau_ext, k3)
    deriv_ideal(s + dt * k3, f_c, tau_c, m, g, J, Jinv, f_ext, tau_ext, k4)
    s += (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    _renormalize(s)


@njit(**JIT)
def advance_full(s, n_steps, dt, w_cmd, prm, J, Jinv, D_a, p, u, spin, wind, f_ext, tau_ext):
    """``n_steps`` RK4 steps with the rotor command held (zero-order hold)."""
    for _ in range(n_steps):
        rk4_full(s, dt, w_cmd, prm, J, Jinv, D_a, p, u, spin, wind, f_ext, tau_ext)


@njit(**JIT)
def advance_ideal(s, n_steps, dt, f_c, tau_c, m, g, J, Jinv, f_ext, tau_ext):
    for _ in range(n_steps):
        rk4_ideal(s, dt, f_c, tau_c, m, g, J, Jinv, f_ext, tau_ext)
