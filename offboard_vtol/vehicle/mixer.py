"""Rotor geometry, the mixer ``M(alpha)`` and the allocation (paper Section VI).

Rotor ``i = 1..n`` sits on arm ``ell_a R_e3(phi_0 + (i-1) 2pi/n) e1`` with axis
``u_i = R_pi e3``, ``R_pi = R_e3(phi_0 + (i-1) 2pi/n) R_e1(alpha_i)`` (``phi_0`` the vehicle
file's ``rotors.phase_deg``, 0 for the paper's hexacopter); its thrust is
``k_f w_i^2 u_i`` and its drag torque ``s_i k_tau w_i^2 u_i`` with the spin sign
``s_i = -(-1)^i`` of the paper's ``-(-1)^i k_tau`` term. So the wrench in body
axes (FLU) is ``w_c = (f_c, tau_c) = M(alpha) u_bar`` with ``u_bar = (w_1^2 .. w_n^2)``:

    M[:3, i] = k_f u_i
    M[3:, i] = k_f (p_i - r_cm) x u_i + s_i k_tau u_i

Allocation: ``u_bar = M^-1 w_c`` when ``M`` has full rank (tilted rotors);
for coplanar rotors ``M`` has rank 4 and we solve the four independent rows
(total z force and the three torques) with the minimum-norm solution. The
result is clipped to ``[0, omega_max^2]``; every clip is counted by the caller.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..law.geometry import rot_x, rot_z
from ..law.jit import JIT

__all__ = ["RotorGeometry", "rotor_geometry", "allocate"]


class RotorGeometry:
    """Arms ``p`` (n, 3) [m], axes ``u`` (n, 3), mixer ``M`` (6, n), allocation ``A`` (n, 6)."""

    def __init__(self, rotors, com_offset=(0.0, 0.0, 0.0)):
        n = rotors.count
        r_cm = np.asarray(com_offset, dtype=float)
        self.n = n
        self.k_f, self.k_tau, self.omega_max = rotors.k_f, rotors.k_tau, rotors.omega_max
        self.spin = np.array(rotors.spin, dtype=float)
        self.p = np.zeros((n, 3))
        self.u = np.zeros((n, 3))
        for i in range(n):
            Rz = rot_z(getattr(rotors, "phase", 0.0) + 2.0 * math.pi * i / n)
            self.p[i] = rotors.arm_length * Rz[:, 0] - r_cm
            self.u[i] = (Rz @ rot_x(rotors.tilt[i]))[:, 2]
        self.M = np.zeros((6, n))
        for i in range(n):
            self.M[:3, i] = rotors.k_f * self.u[i]
            self.M[3:, i] = rotors.k_f * np.cross(self.p[i], self.u[i]) + self.spin[i] * rotors.k_tau * self.u[i]
        rank = np.linalg.matrix_rank(self.M, tol=1e-9 * np.abs(self.M).max())
        self.rank = int(rank)
        self.A = np.zeros((n, 6))
        if rank == 6 and n == 6:
            self.A = np.linalg.inv(self.M)
        else:
            rows = [2, 3, 4, 5]  # f_z and the three torques
            self.A[:, rows] = np.linalg.pinv(self.M[rows])
        self.A = np.ascontiguousarray(self.A)
        self.cond = float(np.linalg.cond(self.M if rank == 6 else self.M[[2, 3, 4, 5]]))


def rotor_geometry(vehicle, com_offset=(0.0, 0.0, 0.0)) -> RotorGeometry:
    return RotorGeometry(vehicle.rotors, com_offset)


@njit(**JIT)
def allocate(A, f_c, tau_c, omega_max, out_speed):
    """Rotor speed commands [rad/s] for the wrench ``(f_c, tau_c)``; returns a clip bitmask.

    ``u_bar = A w_c`` clipped to ``[0, omega_max^2]``, ``out_speed = sqrt(u_bar)``.
    Bit ``i`` of the result is set when rotor ``i`` was clipped.
    """
    n = A.shape[0]
    wmax2 = omega_max * omega_max
    mask = 0
    for i in range(n):
        s = (
            A[i, 0] * f_c[0]
            + A[i, 1] * f_c[1]
            + A[i, 2] * f_c[2]
            + A[i, 3] * tau_c[0]
            + A[i, 4] * tau_c[1]
            + A[i, 5] * tau_c[2]
        )
        if not (s >= 0.0):  # also catches NaN
            s = 0.0
            mask |= 1 << i
        elif s > wmax2:
            s = wmax2
            mask |= 1 << i
        out_speed[i] = math.sqrt(s)
    return mask
