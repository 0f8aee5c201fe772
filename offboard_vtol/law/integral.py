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

from numba import njit

from .jit import JIT
from .vec3 import arr3, t3

__all__ = ["leak", "integral_rate", "integral_jet", "integral_rate3", "integral_jet3"]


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
def integral_rate3(zeta, beta, c, kappa, D, rho, lambda_2, hold):
    """:func:`integral_rate` on 3-tuples (:mod:`.vec3`)."""
    if hold:
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    s0, p0 = leak(zeta[0], D[0], rho, lambda_2)
    s1, p1 = leak(zeta[1], D[1], rho, lambda_2)
    s2, p2 = leak(zeta[2], D[2], rho, lambda_2)
    zd = (kappa * (c * beta[0] - s0), kappa * (c * beta[1] - s1), kappa * (c * beta[2] - s2))  # eq:int_dyn
    return zd, (p0, p1, p2)


@njit(**JIT)
def integral_jet3(zeta, beta, beta_dot, c, c_dot, kappa, D, rho, lambda_2, hold):
    """:func:`integral_jet` on 3-tuples (:mod:`.vec3`)."""
    zd, sp = integral_rate3(zeta, beta, c, kappa, D, rho, lambda_2, hold)
    if hold:
        return zd, (0.0, 0.0, 0.0)

    def dd(i):
        return kappa * (c_dot * beta[i] + c * beta_dot[i] - sp[i] * zd[i])  # eq:int_dyn2

    return zd, (dd(0), dd(1), dd(2))


@njit(**JIT)
def integral_rate(zeta, beta, c, kappa, D, rho, lambda_2, hold):
    """``zeta_dot`` (eq:int_dyn) and the leak slopes ``sigma'`` per component."""
    zd, sp = integral_rate3(t3(zeta), t3(beta), c, kappa, t3(D), rho, lambda_2, hold)
    return arr3(zd), arr3(sp)


@njit(**JIT)
def integral_jet(zeta, beta, beta_dot, c, c_dot, kappa, D, rho, lambda_2, hold):
    """``(zeta_dot, zeta_ddot)`` of eq:int_dyn and eq:int_dyn2."""
    zd, zdd = integral_jet3(t3(zeta), t3(beta), t3(beta_dot), c, c_dot, kappa, t3(D), rho, lambda_2, hold)
    return arr3(zd), arr3(zdd)
