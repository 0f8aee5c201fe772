"""The bundled plant as PX4's physics over PX4's simulator interface (``vtol-sim hil``). No I/O here.

:mod:`.sensors` turns the plant's state into HIL_SENSOR, HIL_GPS and HIL_STATE_QUATERNION;
:mod:`.vehicle` is the pure core (the plant, the rotor commands from HIL_ACTUATOR_CONTROLS,
the lockstep clock); :mod:`.airframe` writes the PX4 airframe file for a vehicle. The TCP
transport is :mod:`sim_bridge.net.hil_server`, the PX4 process :mod:`sim_bridge.px4sitl`.
"""

from .airframe import AIRFRAME_ID, px4_airframe, px4_params, representable
from .sensors import SensorModel
from .vehicle import HilVehicle

__all__ = ["AIRFRAME_ID", "HilVehicle", "SensorModel", "px4_airframe", "px4_params", "representable"]
