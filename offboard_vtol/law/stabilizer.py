"""Nested-saturation position stabilizer ``beta(e_x, e_v)`` (paper eq:betadef).

The printed formula lacks its minus sign (docs/law.md §2); the stabilizing
law, applied componentwise, is::

    beta = -lambda_2 sat( k_2/lambda_2 (e_v + lambda_1 sat(k_1/lambda_1 e_x)) )

The paper's proofs need ``beta`` differentiable (its gradient enters
``f_d_dot``, its Hessian ``f_d_ddot``), so ``sat`` here is the smooth
saturation ``sat(s) = tanh(s)``: C-infinity, odd, slope 1 at 0 (the same
linearisation as the hard saturation), ``|sat| < 1``. Hence
``|beta_i| < lambda_2`` and ``|beta| < sqrt(3) lambda_2``.

Its derivatives: ``sat' = 1 - sat^2``, ``sat'' = -2 sat sat'``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .jit import JIT
from .vec3 import arr3, t3

__all__ = [
    "sat",
    "sat_d1",
    "sat_d2",
    "beta",
    "beta_grad_hess",
    "beta_jet",
    "beta_jet3",
    "beta_sats3",
    "beta_jet_at3",
    "gain_condition",
]


@njit(**JIT)
def sat(s):
    """Smooth saturation ``tanh(s)``."""
    return math.tanh(s)


@njit(**JIT)
def sat_d1(s):
    """``d sat/ds``."""
    y = math.tanh(s)
    return 1.0 - y * y


@njit(**JIT)
def sat_d2(s):
    """``d^2 sat/ds^2``."""
    y = math.tanh(s)
    return -2.0 * y * (1.0 - y * y)


@njit(**JIT)
def beta(e_x, e_v, lambda_1, lambda_2, k_1, k_2):
    """``beta(e_x, e_v)`` [N], componentwise (eq:betadef, with the sign of docs/law.md §2)."""
    out = np.empty(3)
    for i in range(3):
        s = e_v[i] + lambda_1 * sat(k_1 / lambda_1 * e_x[i])
        out[i] = -lambda_2 * sat(k_2 / lambda_2 * s)
    return out


@njit(**JIT)
def beta_grad_hess(e_x_i, e_v_i, lambda_1, lambda_2, k_1, k_2):
    """Gradient and Hessian of one component ``beta_i(e_x_i, e_v_i)``.

    Returns ``(g, H)``: ``g = [d beta_i/d e_x_i, d beta_i/d e_v_i]``, ``H`` the
    2x2 Hessian in the same order. ``beta`` is componentwise, so the full
    gradients ``grad_ex(beta)``, ``grad_ev(beta)`` are diagonal with these entries.
    """
    u = k_1 / lambda_1 * e_x_i
    s = e_v_i + lambda_1 * sat(u)
    w = k_2 / lambda_2 * s
    s_x = k_1 * sat_d1(u)  # ds/de_x
    s_xx = k_1 * k_1 / lambda_1 * sat_d2(u)
    d1 = sat_d1(w)
    d2 = sat_d2(w)
    g = np.empty(2)
    H = np.empty((2, 2))
    g[0] = -k_2 * d1 * s_x
    g[1] = -k_2 * d1
    H[0, 0] = -k_2 * (k_2 / lambda_2 * d2 * s_x * s_x + d1 * s_xx)
    H[0, 1] = -k_2 * k_2 / lambda_2 * d2 * s_x
    H[1, 0] = H[0, 1]
    H[1, 1] = -k_2 * k_2 / lambda_2 * d2
    return g, H


@njit(**JIT)
def _sat1(e_x, e_v, lambda_1, lambda_2, k_1, k_2):
    """The two saturations of one component, ``(sat(u), sat(w))``: all the ``tanh`` a jet needs."""
    su = math.tanh(k_1 / lambda_1 * e_x)
    return su, math.tanh(k_2 / lambda_2 * (e_v + lambda_1 * su))


@njit(**JIT)
def beta_sats3(e_x, e_v, lambda_1, lambda_2, k_1, k_2):
    """``(sat(u_i), sat(w_i))`` for the three components: computed once, shared by the jets of
    :func:`beta_jet_at3` along one evaluation of the law (they depend on ``e_x``, ``e_v`` only)."""
    return (
        _sat1(e_x[0], e_v[0], lambda_1, lambda_2, k_1, k_2),
        _sat1(e_x[1], e_v[1], lambda_1, lambda_2, k_1, k_2),
        _sat1(e_x[2], e_v[2], lambda_1, lambda_2, k_1, k_2),
    )


@njit(**JIT)
def _beta_jet1(sats, e_v, e_v_dot, e_v_ddot, lambda_1, lambda_2, k_1, k_2):
    """One component of :func:`beta_jet` from its saturations (derivatives of ``tanh`` from its value)."""
    su, sw = sats
    u_dot = k_1 / lambda_1 * e_v
    u_ddot = k_1 / lambda_1 * e_v_dot
    su1 = 1.0 - su * su  # sat_d1
    su2 = -2.0 * su * (1.0 - su * su)  # sat_d2
    s_dot = e_v_dot + lambda_1 * su1 * u_dot
    s_ddot = e_v_ddot + lambda_1 * (su2 * u_dot * u_dot + su1 * u_ddot)
    w_dot = k_2 / lambda_2 * s_dot
    w_ddot = k_2 / lambda_2 * s_ddot
    sw1 = 1.0 - sw * sw
    sw2 = -2.0 * sw * (1.0 - sw * sw)
    return -lambda_2 * sw, -lambda_2 * sw1 * w_dot, -lambda_2 * (sw2 * w_dot * w_dot + sw1 * w_ddot)


@njit(**JIT)
def beta_jet_at3(sats, e_v, e_v_dot, e_v_ddot, lambda_1, lambda_2, k_1, k_2):
    """:func:`beta_jet3` given :func:`beta_sats3` of the same ``(e_x, e_v)``."""
    a = _beta_jet1(sats[0], e_v[0], e_v_dot[0], e_v_ddot[0], lambda_1, lambda_2, k_1, k_2)
    b = _beta_jet1(sats[1], e_v[1], e_v_dot[1], e_v_ddot[1], lambda_1, lambda_2, k_1, k_2)
    c = _beta_jet1(sats[2], e_v[2], e_v_dot[2], e_v_ddot[2], lambda_1, lambda_2, k_1, k_2)
    return (a[0], b[0], c[0]), (a[1], b[1], c[1]), (a[2], b[2], c[2])


@njit(**JIT)
def beta_jet3(e_x, e_v, e_v_dot, e_v_ddot, lambda_1, lambda_2, k_1, k_2):
    """:func:`beta_jet` on 3-tuples (:mod:`.vec3`): ``(beta, beta_dot, beta_ddot)``."""
    sats = beta_sats3(e_x, e_v, lambda_1, lambda_2, k_1, k_2)
    return beta_jet_at3(sats, e_v, e_v_dot, e_v_ddot, lambda_1, lambda_2, k_1, k_2)


@njit(**JIT)
def beta_jet(e_x, e_v, e_v_dot, e_v_ddot, lambda_1, lambda_2, k_1, k_2):
    """``(beta, beta_dot, beta_ddot)`` along a motion with ``e_x_dot = e_v``.

    Chain rule through the two saturations (pos_err_dyn1):
    ``u = k1/l1 e_x``, ``s = e_v + l1 sat(u)``, ``w = k2/l2 s``, ``beta = -l2 sat(w)``.
    """
    b0, b1, b2 = beta_jet3(t3(e_x), t3(e_v), t3(e_v_dot), t3(e_v_ddot), lambda_1, lambda_2, k_1, k_2)
    return arr3(b0), arr3(b1), arr3(b2)


def gain_condition(lambda_1: float, lambda_2: float, k_1: float, k_2: float) -> tuple[bool, float, float]:
    """The sufficient gain condition of the nested saturation (``docs/law.md`` §7).

    ``lambda_2 sat(2 k_2 lambda_1/lambda_2) > 4 k_1 lambda_1``.

    Returns ``(ok, lhs, rhs)``.
    """
    lhs = lambda_2 * math.tanh(2.0 * k_2 * lambda_1 / lambda_2)
    rhs = 4.0 * k_1 * lambda_1
    return lhs > rhs, lhs, rhs
