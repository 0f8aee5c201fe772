"""sim_bridge: the paper's hexacopter simulator (plant, mixer, in-process runs).

Frames inside: world ENU (z up), body FLU, SI units, as in :mod:`offboard_vtol`.
"""

from .hexacopter import Hexacopter
from .settings import Mismatch, Noise, SimSettings, sim_settings

__all__ = ["Hexacopter", "Mismatch", "Noise", "SimSettings", "sim_settings"]
