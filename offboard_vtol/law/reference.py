"""The reference sample: flat outputs up to snap, yaw, and ``(R_d, omega_d, omega_d_dot)``.

A trajectory writes one sample into a flat float64 buffer of length
:data:`REF_SIZE` (the hot path allocates nothing per call); the slices below
name its parts. All in the paper's world frame (ENU, z up) and SI units.

=============  =======  ==========================================
slice          unit     meaning (offset constant ``REF_*``)
=============  =======  ==========================================
``X_D``        m        ``x_d``
``V_D``        m/s      ``v_d = x_d'``
``A_D``        m/s^2    ``v_d_dot`` (acceleration)
``J_D``        m/s^3    ``v_d_ddot`` (jerk)
``S_D``        m/s^4    ``v_d_dddot`` (snap)
``PSI``        rad      ``psi_d, psi_d_dot, psi_d_ddot`` (heading, eq:bd)
``R_D``        -        ``R_d`` row-major (world <- desired body)
``W_D``        rad/s    ``omega_d`` (desired body rate)
``W_D_DOT``    rad/s^2  ``omega_d_dot``
=============  =======  ==========================================

The desired attitude is ``R_d = R_z(psi_d) R_0`` with a constant tilt
``R_0`` (identity: level flight, the paper's ``R_d = I``), so
``omega_d = psi_d_dot R_0^T e3`` and ``omega_d_dot = psi_d_ddot R_0^T e3``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from . import vec3
from .jit import JIT

# offsets of the parts (the kernels index with these: module constants are compile-time constants to numba)
REF_X = 0  # x_d (3)
REF_V = 3  # v_d (3)
REF_A = 6  # v_d_dot (3)
REF_J = 9  # v_d_ddot (3)
REF_S = 12  # v_d_dddot (3)
REF_PSI = 15  # psi_d, psi_d_dot, psi_d_ddot (3)
REF_RD = 18  # R_d, row-major (9)
REF_WD = 27  # omega_d (3)
REF_WD_DOT = 30  # omega_d_dot (3)
REF_SIZE = 33

# the same parts as slices, for Python callers
X_D = slice(REF_X, REF_X + 3)
V_D = slice(REF_V, REF_V + 3)
A_D = slice(REF_A, REF_A + 3)
J_D = slice(REF_J, REF_J + 3)
S_D = slice(REF_S, REF_S + 3)
PSI = slice(REF_PSI, REF_PSI + 3)
R_D = slice(REF_RD, REF_RD + 9)
W_D = slice(REF_WD, REF_WD + 3)
W_D_DOT = slice(REF_WD_DOT, REF_WD_DOT + 3)

__all__ = [
    "REF_SIZE",
    "REF_X",
    "REF_V",
    "REF_A",
    "REF_J",
    "REF_S",
    "REF_PSI",
    "REF_RD",
    "REF_WD",
    "REF_WD_DOT",
    "X_D",
    "V_D",
    "A_D",
    "J_D",
    "S_D",
    "PSI",
    "R_D",
    "W_D",
    "W_D_DOT",
    "ReferenceSample",
    "fill_attitude",
    "new_ref_buffer",
    "R_d_of",
]


def new_ref_buffer() -> np.ndarray:
    return np.zeros(REF_SIZE)


@njit(**JIT)
def fill_attitude(out, psi, psi_dot, psi_ddot, R_0):
    """Write ``psi``'s jet and ``R_d = R_z(psi) R_0``, ``omega_d``, ``omega_d_dot`` into ``out``.

    ``R_0``: the tuple of its rows (:func:`~offboard_vtol.law.vec3.m33`; no array is made here).
    """
    out[REF_PSI] = psi
    out[REF_PSI + 1] = psi_dot
    out[REF_PSI + 2] = psi_ddot
    c, s = math.cos(psi), math.sin(psi)
    R_d = vec3.mm(((c, -s, 0.0), (s, c, 0.0), (0.0, 0.0, 1.0)), R_0)  # R_z(psi) R_0 (geometry.rot_z)
    for i in range(3):
        r = R_d[i]
        out[REF_RD + 3 * i], out[REF_RD + 3 * i + 1], out[REF_RD + 3 * i + 2] = r[0], r[1], r[2]
    for i in range(3):  # R_0^T e3 is the third row of R_0
        out[REF_WD + i] = psi_dot * R_0[2][i]
        out[REF_WD_DOT + i] = psi_ddot * R_0[2][i]


@dataclass(frozen=True)
class ReferenceSample:
    """A reference sample with named fields (for people and tests; not the hot path)."""

    t: float  # s
    x_d: np.ndarray  # m, (3,)
    v_d: np.ndarray  # m/s
    a_d: np.ndarray  # m/s^2
    j_d: np.ndarray  # m/s^3
    s_d: np.ndarray  # m/s^4
    psi_d: float  # rad
    psi_d_dot: float  # rad/s
    psi_d_ddot: float  # rad/s^2
    R_d: np.ndarray  # (3, 3), world <- desired body
    omega_d: np.ndarray  # rad/s
    omega_d_dot: np.ndarray  # rad/s^2

    @classmethod
    def from_buffer(cls, t: float, b: np.ndarray) -> ReferenceSample:
        b = np.array(b, dtype=float)
        return cls(
            t,
            b[X_D],
            b[V_D],
            b[A_D],
            b[J_D],
            b[S_D],
            float(b[REF_PSI]),
            float(b[REF_PSI + 1]),
            float(b[REF_PSI + 2]),
            b[R_D].reshape(3, 3),
            b[W_D],
            b[W_D_DOT],
        )


def R_d_of(ref: np.ndarray) -> np.ndarray:
    """``R_d`` (3, 3) of one reference buffer, or (N, 3, 3) of an (N, REF_SIZE) array (views)."""
    return ref[..., R_D].reshape(ref.shape[:-1] + (3, 3))
