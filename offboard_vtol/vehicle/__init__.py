"""The vehicle's rotors: geometry, the mixer ``M(alpha)`` and its allocation, PX4's thrust scale.

One job: turn a vehicle file's rotor description into the matrices that map
rotor speeds to a body wrench and back. Shared by the daemon (actuator mode,
thrust normalisation) and the simulator (the plant, the bundled autopilot).

May import: numpy, numba, ``offboard_vtol.law`` (geometry, the numba set-up).
"""

from .effectiveness import RotorParams, ca_rotor_params, effectiveness_frd, px4_thrust_scale
from .mixer import RotorGeometry, allocate, rotor_geometry

__all__ = [
    "RotorGeometry",
    "allocate",
    "rotor_geometry",
    "RotorParams",
    "ca_rotor_params",
    "effectiveness_frd",
    "px4_thrust_scale",
]
