"""The reference sample: flat outputs up to snap, yaw, and ``(R_d, omega_d, omega_d_dot)``.

A trajectory writes one sample into a flat float64 buffer of length
:data:`REF_SIZE` (the hot path allocates nothing per call); the slices below
name its parts. All in the paper's world frame (ENU, z up) and SI units.

=============  =======  ==========================================
slice          unit     meaning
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

from dataclasses import dataclass

import numpy as np
from numba import njit

from .geometry import _JIT, mm, rot_z

X_D = slice(0, 3)
V_D = slice(3, 6)
A_D = slice(6, 9)
J_D = slice(9, 12)
S_D = slice(12, 15)
PSI = slice(15, 18)
R_D = slice(18, 27)
W_D = slice(27, 30)
W_D_DOT = slice(30, 33)
REF_SIZE = 33

__all__ = ["REF_SIZE", "ReferenceSample", "fill_attitude", "new_ref_buffer"]


def new_ref_buffer() -> np.ndarray:
    return np.zeros(REF_SIZE)


@njit(**_JIT)
def fill_attitude(out, psi, psi_dot, psi_ddot, R_0):
    """Write ``psi``'s jet and ``R_d = R_z(psi) R_0``, ``omega_d``, ``omega_d_dot`` into ``out``."""
    out[15] = psi
    out[16] = psi_dot
    out[17] = psi_ddot
    R_d = mm(rot_z(psi), R_0)
    for i in range(3):
        for j in range(3):
            out[18 + 3 * i + j] = R_d[i, j]
        # R_0^T e3 is the third row of R_0
        out[27 + i] = psi_dot * R_0[2, i]
        out[30 + i] = psi_ddot * R_0[2, i]


@dataclass(frozen=True)
class ReferenceSample:
    """A reference sample with named fields (for people and tests; not the hot path)."""

    t: float            # s
    x_d: np.ndarray     # m, (3,)
    v_d: np.ndarray     # m/s
    a_d: np.ndarray     # m/s^2
    j_d: np.ndarray     # m/s^3
    s_d: np.ndarray     # m/s^4
    psi_d: float        # rad
    psi_d_dot: float    # rad/s
    psi_d_ddot: float   # rad/s^2
    R_d: np.ndarray     # (3, 3), world <- desired body
    omega_d: np.ndarray      # rad/s
    omega_d_dot: np.ndarray  # rad/s^2

    @classmethod
    def from_buffer(cls, t: float, b: np.ndarray) -> "ReferenceSample":
        b = np.array(b, dtype=float)
        return cls(t, b[X_D], b[V_D], b[A_D], b[J_D], b[S_D], float(b[15]), float(b[16]),
                   float(b[17]), b[R_D].reshape(3, 3), b[W_D], b[W_D_DOT])
