"""Smooth geometric projection ``Proj_G`` on the sphere (docs/law.md §3).

The paper only describes the operator (eq:rel_ang_vel_tilt and its footnote).
Ours keeps the horizontal part of ``x = b_r3`` within radius
``delta = sin(theta_M)`` and acts only in the band
``(delta/sqrt(1+eps), delta]``:

* ``z = e3.x``, ``r = sqrt(1 - z^2)``;
* ``f(x) = ((1+eps) r^2 - delta^2)/(eps delta^2)``: ``f <= 0`` inside the
  inner cone, ``f = 1`` on the cone ``r = delta``;
* ``n(x) = (z x - e3)/r``, the unit tangent toward more tilt;
* ``Proj_G(x, y) = y - w(f) h(n.y) n`` with ``w`` the C2 smoothstep
  ``10f^3 - 15f^4 + 6f^5`` clamped to [0, 1] and ``h`` the C1 ramp
  ``0`` (s <= -eta), ``(s+eta)^2/(4 eta)`` (|s| < eta), ``s`` (s >= eta).

``h(s) >= max(s, 0)``, so on the cone (``w = 1``) ``n.Proj_G(x, y) =
n.y - h(n.y) <= 0``: the cone is invariant in continuous time. ``Proj_G`` is
C1 in ``(x, y)``; :func:`proj_dot` gives its exact derivative along a motion
``(x_dot, y_dot)``, which the planner needs for ``omega_r_dot``.
"""

from __future__ import annotations

import math

from numba import njit

from .geometry import dot
from .jit import JIT

__all__ = ["smoothstep", "ramp", "band_f", "proj", "proj_dot"]


@njit(**JIT)
def smoothstep(f):
    """``(w, dw/df)``: the C2 smoothstep, 0 for f <= 0 and 1 for f >= 1."""
    if f <= 0.0:
        return 0.0, 0.0
    if f >= 1.0:
        return 1.0, 0.0
    f2 = f * f
    return f2 * f * (10.0 - 15.0 * f + 6.0 * f2), 30.0 * f2 * (1.0 - f) * (1.0 - f)


@njit(**JIT)
def ramp(s, eta):
    """``(h, dh/ds)``: the smooth ramp with ``h(s) >= max(s, 0)``."""
    if s <= -eta:
        return 0.0, 0.0
    if s >= eta:
        return s, 1.0
    return (s + eta) * (s + eta) / (4.0 * eta), (s + eta) / (2.0 * eta)


@njit(**JIT)
def band_f(z, delta, eps):
    """``f`` as a function of ``z = e3.x``: <= 0 inside the inner cone, 1 on the cone."""
    return ((1.0 + eps) * (1.0 - z * z) - delta * delta) / (eps * delta * delta)


@njit(**JIT)
def proj(x, y, delta, eps, eta):
    """``(Proj_G(x, y), w)``; ``w`` in [0, 1] tells how active the projection is."""
    z = x[2]
    f = band_f(z, delta, eps)
    w, _ = smoothstep(f)
    if w == 0.0:
        return y.copy(), 0.0
    r = math.sqrt(max(1.0 - z * z, 1e-300))
    n = (z * x) / r
    n[2] -= 1.0 / r
    s = dot(n, y)
    h, _ = ramp(s, eta)
    return y - (w * h) * n, w


@njit(**JIT)
def proj_dot(x, y, x_dot, y_dot, delta, eps, eta):
    """``d/dt Proj_G(x(t), y(t))`` given ``x_dot`` and ``y_dot`` (exact).

    ``P = y - w(f) h(s) n`` with ``s = n.y``:
    ``P_dot = y_dot - (w' f_dot h + w h' s_dot) n - w h n_dot``,
    ``f_dot = -2 (1+eps) z z_dot/(eps delta^2)``,
    ``n_dot = (z_dot x + z x_dot)/r - n r_dot/r``, ``r_dot = -z z_dot/r``,
    ``s_dot = n_dot.y + n.y_dot``.
    """
    z = x[2]
    f = band_f(z, delta, eps)
    w, w1 = smoothstep(f)
    if w == 0.0 and w1 == 0.0:
        return y_dot.copy()
    z_dot = x_dot[2]
    r = math.sqrt(max(1.0 - z * z, 1e-300))
    r_dot = -z * z_dot / r
    n = (z * x) / r
    n[2] -= 1.0 / r
    n_dot = (z_dot * x + z * x_dot) / r - n * (r_dot / r)
    f_dot = -2.0 * (1.0 + eps) * z * z_dot / (eps * delta * delta)
    s = dot(n, y)
    s_dot = dot(n_dot, y) + dot(n, y_dot)
    h, h1 = ramp(s, eta)
    return y_dot - (w1 * f_dot * h + w * h1 * s_dot) * n - (w * h) * n_dot
