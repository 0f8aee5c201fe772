"""Bounded integral action ``zeta`` in the position stabilizer (ours, ``docs/law.md`` §9).

``zeta`` [N, world ENU] estimates minus the unmodelled force ``d`` of
``m v_dot = R f - m g e3 + d`` and enters the desired force additively
(``f_d = beta + m (v_d_dot + g e3) + f_ff + zeta``, eq:int_force). It integrates
the stabilizer's own output, scaled by the force scaling ``c(R_e)`` so that it
pauses while the attitude is far from ``R_p`` (the force then is not produced),
and leaks back smoothly once it passes ``rho D``::

    zeta_dot_i = kappa (c beta_i - sigma_i(zeta_i))                 # eq:int_dyn
    sigma_i(z) = lambda_2 sign(z) (max(0, |z| - rho D_i) / ((1 - rho) D_i))^2

Since ``c <= 1`` and ``|beta_i| < lambda_2``, ``zeta_dot_i`` points inward on
``|zeta_i| = D_i``: the box ``|zeta_i| <= D_i`` is invariant (no windup past
``D``), and with ``D_3 < m inf(g + v_d_dot_3) - lambda_2`` Prop 2 holds with the
integral at its bound. ``sigma`` is C^1, so ``zeta_ddot`` exists everywhere::

    zeta_ddot_i = kappa (c_dot beta_i + c beta_dot_i - sigma_i'(zeta_i) zeta_dot_i)   # eq:int_dyn2

A held integrator (a rotor saturated: the force asked for is not the force
produced) has ``zeta_dot = zeta_ddot = 0``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .jit import JIT

__all__ = ["leak", "integral_rate", "integral_jet"]


@njit(**JIT)
def leak(z, D, rho, lambda_2):
    """``(sigma(z), sigma'(z))`` of eq:int_dyn for one component with bound ``D``."""
    a = abs(z) - rho * D
    if a <= 0.0:
        return 0.0, 0.0
    w = (1.0 - rho) * D
    u = a / w
    s = lambda_2 * u * u
    return (s if z > 0.0 else -s), 2.0 * lambda_2 * u / w


@njit(**JIT)
def integral_rate(zeta, beta, c, kappa, D, rho, lambda_2, hold):
    """``zeta_dot`` (eq:int_dyn) and the leak slopes ``sigma'`` per component."""
    zd = np.zeros(3)
    sp = np.zeros(3)
    if hold:
        return zd, sp
    for i in range(3):
        s, sp[i] = leak(zeta[i], D[i], rho, lambda_2)
        zd[i] = kappa * (c * beta[i] - s)
    return zd, sp


@njit(**JIT)
def integral_jet(zeta, beta, beta_dot, c, c_dot, kappa, D, rho, lambda_2, hold):
    """``(zeta_dot, zeta_ddot)`` of eq:int_dyn and eq:int_dyn2."""
    zd, sp = integral_rate(zeta, beta, c, kappa, D, rho, lambda_2, hold)
    zdd = np.zeros(3)
    if hold:
        return zd, zdd
    for i in range(3):
        zdd[i] = kappa * (c_dot * beta[i] + c * beta_dot[i] - sp[i] * zd[i])
    return zd, zdd
