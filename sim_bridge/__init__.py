"""sim_bridge: the paper's hexacopter simulator (plant, mixer, in-process runs).

Frames inside: world ENU (z up), body FLU, SI units, as in :mod:`offboard_vtol`.
"""
from .settings import Mismatch, Noise, SimSettings, sim_settings
from .hexacopter import Hexacopter

__all__ = ["Hexacopter", "Mismatch", "Noise", "SimSettings", "sim_settings"]
