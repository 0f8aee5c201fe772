"""Force scaling ``c(R_e)`` (prop:scaling_funct) and its time derivative.

``c = (ell - (1 - cos theta_e))/ell`` where ``theta_e`` is the angle between
``b_p3 = R_p e3`` and ``b3 = R e3`` (eq:theta_e). With ``ell > 2``,
``0 < c <= 1`` and Property 2 (vanishing perturbation) holds with
``||Delta R|| <= varrho Psi(R_e)``, ``varrho = sqrt((12 + 8 ell^2)/ell^2)``
(appendix, proof of prop:scaling_funct, with ``psi_M = ell``).
"""

from __future__ import annotations

import math

from numba import njit

from .jit import JIT
from .vec3 import col, cross, dot, m33, scale, sub, t3

__all__ = ["scaling", "scaling_dot", "scaling3", "scaling_dot3", "varrho"]


@njit(**JIT)
def scaling3(b3, bp3, ell):
    """``(c, theta_e)`` from the thrust axes ``b3 = R e3``, ``b_p3 = R_p e3`` (3-tuples)."""
    cos_e = dot(bp3, b3)
    k = cross(bp3, b3)
    theta_e = math.atan2(math.sqrt(dot(k, k)), cos_e)  # eq:theta_e
    c = (ell - (1.0 - cos_e)) / ell  # prop:scaling_funct
    return c, theta_e


@njit(**JIT)
def scaling_dot3(R, omega, R_p, omega_p, ell):
    """:func:`scaling_dot` with the matrices as row tuples and the rates as 3-tuples (:mod:`.vec3`)."""
    b3, bp3 = col(R, 2), col(R_p, 2)
    # omega x e3 = (omega_2, -omega_1, 0)
    b3_dot = sub(scale(omega[1], col(R, 0)), scale(omega[0], col(R, 1)))
    bp3_dot = sub(scale(omega_p[1], col(R_p, 0)), scale(omega_p[0], col(R_p, 1)))
    return (dot(bp3_dot, b3) + dot(bp3, b3_dot)) / ell


@njit(**JIT)
def scaling(R, R_p, ell):
    """``(c, theta_e)`` with ``cos theta_e = b_p3 . b3`` (eq:theta_e, prop:scaling_funct)."""
    return scaling3(col(m33(R), 2), col(m33(R_p), 2), ell)


@njit(**JIT)
def scaling_dot(R, omega, R_p, omega_p, ell):
    """``c_dot = d/dt(cos theta_e)/ell`` with ``b3_dot = R (omega x e3)``, ``b_p3_dot = R_p (omega_p x e3)``."""
    return scaling_dot3(m33(R), t3(omega), m33(R_p), t3(omega_p), ell)


def varrho(ell: float) -> float:
    """The constant of Property 2: ``||Delta R|| <= varrho Psi(R_e)``."""
    return math.sqrt((12.0 + 8.0 * ell * ell) / (ell * ell))
