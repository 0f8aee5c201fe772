"""Configuration: YAML files into frozen dataclasses, validated once.

One job: read vehicle, gains and scenario files (and the packaged defaults in
``data/``) and refuse anything wrong with a :class:`ConfigError` that names the file,
the key and the value. Units are SI; keys with a non-SI unit carry it as a suffix
(``tilt_deg``).

May import: numpy, pyyaml, ``offboard_vtol.law`` (to build and check trajectories).
"""

from .defaults import DATA, ONBOARD_GAINS, PAPER_GAINS, packaged
from .gains import Gains, load_gains
from .scenario import FlySettings, Scenario, TrajectorySpec, build_trajectory, load_scenario
from .schema import ConfigError, Section
from .vehicle import Aero, Rotors, Vehicle, load_vehicle

__all__ = [
    "ConfigError",
    "Section",
    "Gains",
    "Rotors",
    "Aero",
    "Vehicle",
    "TrajectorySpec",
    "FlySettings",
    "Scenario",
    "load_gains",
    "load_vehicle",
    "load_scenario",
    "build_trajectory",
    "DATA",
    "ONBOARD_GAINS",
    "PAPER_GAINS",
    "packaged",
]
