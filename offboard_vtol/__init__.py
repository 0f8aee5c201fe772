"""offboard-vtol: priority-oriented trajectory tracking for VTOL UAVs.

The control law of "Dynamic attitude planning for trajectory tracking in
underactuated VTOL UAVs" (D. Invernizzi, M. Lovera, L. Zaccarian) as pure,
compiled Python objects: :class:`Controller` (nested-saturation position
stabilizer, force scaling, geometric attitude torque, static and dynamic
attitude planners), reference trajectories and the trackability analysis.

Frames: world ENU (z up), body FLU (z along the thrust), SI units.

The package's rooms (``docs/architecture.md``): ``law`` (the equations),
``vehicle`` (rotors and allocation), ``config`` (YAML), ``link`` (MAVLink),
``logs`` (records, MCAP, tlog, ULog), ``app`` (the offboard daemon), ``cli``.
"""

from .config import ConfigError, load_gains, load_scenario, load_vehicle
from .law.controller import Controller as _LawController
from .law.controller import ControllerOutput

__version__ = "0.1.0"
__all__ = [
    "Controller",
    "ControllerOutput",
    "ConfigError",
    "load_scenario",
    "load_vehicle",
    "load_gains",
    "__version__",
]


class Controller(_LawController):
    """The law's :class:`~offboard_vtol.law.controller.Controller`, with constructors from YAML files."""

    @classmethod
    def from_config(cls, path, *, e_v_dot: str | None = None) -> "Controller":
        """Build from a scenario file (vehicle, gains, trajectory); ``e_v_dot`` overrides its ``e_v_dot``."""
        return cls.from_scenario(load_scenario(path), e_v_dot=e_v_dot)

    @classmethod
    def from_scenario(cls, sc, *, e_v_dot: str | None = None) -> "Controller":
        c = cls(sc.vehicle, sc.gains, sc.build_trajectory(), planner=sc.planner, g=sc.g, e_v_dot=e_v_dot or sc.e_v_dot)
        c.scenario = sc
        return c

    scenario = None  # the Scenario it was built from (from_config, from_scenario)
