"""offboard-vtol: priority-oriented trajectory tracking for VTOL UAVs.

The control law of "Dynamic attitude planning for trajectory tracking in
underactuated VTOL UAVs" (D. Invernizzi, M. Lovera, L. Zaccarian) as pure,
compiled Python objects: :class:`Controller` (nested-saturation position
stabilizer, force scaling, geometric attitude torque, static and dynamic
attitude planners), reference trajectories and the trackability analysis.

Frames: world ENU (z up), body FLU (z along the thrust), SI units.
"""
from .config import ConfigError, load_scenario, load_vehicle, load_gains
from .controller import Controller, ControllerOutput

__version__ = "0.1.0"
__all__ = ["Controller", "ControllerOutput", "ConfigError", "load_scenario", "load_vehicle",
           "load_gains", "__version__"]
