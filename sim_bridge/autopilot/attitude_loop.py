"""The simulated autopilot's attitude loop on an offboard attitude setpoint, in one compiled call.

Every control period of an offboard flight the commander turns the setpoint ``(R_p, omega_p,
omega_p_dot, f_c)`` into rotor speeds: the torque law eq:cont_torque on the plant's true
attitude and rates, then the vehicle's mixer. :func:`attitude_to_rotors` does both on the plant's
state vector and the :class:`~sim_bridge.hexacopter.Hexacopter`'s own command arrays, so the
lockstep servers pay one compiled call for it instead of two with their copies and returns. The
same kernels as :func:`offboard_vtol.law.attitude.torque` and
:func:`offboard_vtol.vehicle.allocate`: the same bits (tests/sim/test_autopilot.py).
"""

from __future__ import annotations

from numba import njit

from offboard_vtol.law.attitude import torque3
from offboard_vtol.law.jit import JIT
from offboard_vtol.law.vec3 import m33, m33_at, t3
from offboard_vtol.vehicle.mixer import allocate

from ..plant import S_R, S_W

__all__ = ["attitude_to_rotors"]


@njit(**JIT)
def attitude_to_rotors(s, R_p, omega_p, omega_p_dot, f_sp, J, K_R, K_omega, A, omega_max, f_c, tau_c, w_cmd):
    """``tau_c`` of eq:cont_torque for the plant state ``s`` (attitude and rates of
    :mod:`sim_bridge.plant`'s layout) and the setpoint; ``f_c = f_sp``; both allocated into
    ``w_cmd`` [rad/s]. Returns the mixer's clip bitmask."""
    R = m33_at(s, S_R)
    w = (s[S_W], s[S_W + 1], s[S_W + 2])
    tau, _, _, _ = torque3(R, w, m33(R_p), t3(omega_p), t3(omega_p_dot), m33(J), m33(K_R), m33(K_omega))
    f_c[0], f_c[1], f_c[2] = f_sp[0], f_sp[1], f_sp[2]
    tau_c[0], tau_c[1], tau_c[2] = tau[0], tau[1], tau[2]
    return allocate(A, f_c, tau_c, omega_max, w_cmd)
