"""Drag feed-forward ``f_ff`` from the vehicle's drag model (ours, ``docs/law.md`` §9).

The plant's drag (eq:drag) is ``-c_d |v_a| v_a`` on the body plus, per rotor,
``-c_I sqrt(T_i)`` times the air velocity across its axis. Along the reference,
with the rotors near hover (``T_i = m g / n``) and their axes near ``e3``, it is
opposed by::

    f_ff = c_d s(v_d) v_d + c_h P v_d,   s(v) = sqrt(|v|^2 + v_0^2),   # eq:drag_ff
    c_h = c_I n sqrt(m g / n),  P = diag(1, 1, 0)

a function of time only (the reference's ``v_d``, ``v_d_dot``, ``v_d_ddot``), so its
derivatives are exact. ``v_0`` (1 cm/s) makes ``s`` smooth at rest, where ``|v| v``
has no second derivative. What it does not know (wind, the tilt of the rotor
axes, the rotor speeds' spread) the integral action takes.
"""

from __future__ import annotations

import math

from numba import njit

from .jit import JIT
from .vec3 import arr3, t3

__all__ = ["V0", "drag_jet", "drag_jet3", "hover_induced_coefficient"]

V0 = 0.01  # m/s, smoothing of |v| at rest


def hover_induced_coefficient(c_I: float, n: int, mass: float, g: float) -> float:
    """``c_h = c_I n sqrt(m g / n)`` [N/(m/s)]: the rotors' induced drag at hover."""
    return c_I * n * math.sqrt(mass * g / n)


@njit(**JIT)
def drag_jet3(v, a, j, c_d, c_h):
    """:func:`drag_jet` on 3-tuples (:mod:`.vec3`)."""
    vv = v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
    va = v[0] * a[0] + v[1] * a[1] + v[2] * a[2]
    aa = a[0] * a[0] + a[1] * a[1] + a[2] * a[2]
    vj = v[0] * j[0] + v[1] * j[1] + v[2] * j[2]
    s = math.sqrt(vv + V0 * V0)
    s1 = va / s
    s2 = (aa + vj - s1 * s1) / s

    def f0(i, h):
        return c_d * s * v[i] + h * v[i]

    def f1(i, h):
        return c_d * (s1 * v[i] + s * a[i]) + h * a[i]

    def f2(i, h):
        return c_d * (s2 * v[i] + 2.0 * s1 * a[i] + s * j[i]) + h * j[i]

    return (
        (f0(0, c_h), f0(1, c_h), f0(2, 0.0)),  # eq:drag_ff: P = diag(1, 1, 0)
        (f1(0, c_h), f1(1, c_h), f1(2, 0.0)),
        (f2(0, c_h), f2(1, c_h), f2(2, 0.0)),
    )


@njit(**JIT)
def drag_jet(v, a, j, c_d, c_h):
    """``(f_ff, f_ff_dot, f_ff_ddot)`` of eq:drag_ff along ``v_d, v_d_dot, v_d_ddot``."""
    f0, f1, f2 = drag_jet3(t3(v), t3(a), t3(j), c_d, c_h)
    return arr3(f0), arr3(f1), arr3(f2)
