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

from .jit import JIT
from .vec3 import arr3, t3

__all__ = ["smoothstep", "ramp", "band_f", "proj", "proj_dot", "proj3", "proj_dot3"]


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
def proj3(x, y, delta, eps, eta):
    """:func:`proj` on 3-tuples of floats (no allocation; the same operations)."""
    z = x[2]
    f = band_f(z, delta, eps)
    w, _ = smoothstep(f)
    if w == 0.0:
        return (y[0], y[1], y[2]), 0.0
    r = math.sqrt(max(1.0 - z * z, 1e-300))
    n = ((z * x[0]) / r, (z * x[1]) / r, (z * x[2]) / r - 1.0 / r)
    s = n[0] * y[0] + n[1] * y[1] + n[2] * y[2]
    h, _ = ramp(s, eta)
    k = w * h
    return (y[0] - k * n[0], y[1] - k * n[1], y[2] - k * n[2]), w


@njit(**JIT)
def proj_dot3(x, y, x_dot, y_dot, delta, eps, eta):
    """:func:`proj_dot` on 3-tuples of floats."""
    z = x[2]
    f = band_f(z, delta, eps)
    w, w1 = smoothstep(f)
    if w == 0.0 and w1 == 0.0:
        return (y_dot[0], y_dot[1], y_dot[2])
    z_dot = x_dot[2]
    r = math.sqrt(max(1.0 - z * z, 1e-300))
    r_dot = -z * z_dot / r
    n = ((z * x[0]) / r, (z * x[1]) / r, (z * x[2]) / r - 1.0 / r)
    q = r_dot / r
    n_dot = (
        (z_dot * x[0] + z * x_dot[0]) / r - n[0] * q,
        (z_dot * x[1] + z * x_dot[1]) / r - n[1] * q,
        (z_dot * x[2] + z * x_dot[2]) / r - n[2] * q,
    )
    f_dot = -2.0 * (1.0 + eps) * z * z_dot / (eps * delta * delta)
    s = n[0] * y[0] + n[1] * y[1] + n[2] * y[2]
    s_dot = (n_dot[0] * y[0] + n_dot[1] * y[1] + n_dot[2] * y[2]) + (
        n[0] * y_dot[0] + n[1] * y_dot[1] + n[2] * y_dot[2]
    )
    h, h1 = ramp(s, eta)
    a = w1 * f_dot * h + w * h1 * s_dot
    k = w * h
    return (
        y_dot[0] - a * n[0] - k * n_dot[0],
        y_dot[1] - a * n[1] - k * n_dot[1],
        y_dot[2] - a * n[2] - k * n_dot[2],
    )


@njit(**JIT)
def proj(x, y, delta, eps, eta):
    """``(Proj_G(x, y), w)``; ``w`` in [0, 1] tells how active the projection is."""
    P, w = proj3(t3(x), t3(y), delta, eps, eta)
    return arr3(P), w


@njit(**JIT)
def proj_dot(x, y, x_dot, y_dot, delta, eps, eta):
    """``d/dt Proj_G(x(t), y(t))`` given ``x_dot`` and ``y_dot`` (exact).

    ``P = y - w(f) h(s) n`` with ``s = n.y``:
    ``P_dot = y_dot - (w' f_dot h + w h' s_dot) n - w h n_dot``,
    ``f_dot = -2 (1+eps) z z_dot/(eps delta^2)``,
    ``n_dot = (z_dot x + z x_dot)/r - n r_dot/r``, ``r_dot = -z z_dot/r``,
    ``s_dot = n_dot.y + n.y_dot``.
    """
    return arr3(proj_dot3(t3(x), t3(y), t3(x_dot), t3(y_dot), delta, eps, eta))
