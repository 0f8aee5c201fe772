"""The simulated autopilot: a pure core that speaks MAVLink like PX4 or ArduCopter.

One job: be the vehicle's autopilot (modes, arming, failsafes, offboard setpoints,
telemetry, parameters, commands) for the simulated hexacopter, with no sockets
and no clock. Roles: :mod:`front` (:class:`Autopilot`, the one object the
transports talk to), :mod:`commander`, :mod:`commands`, :mod:`offboard`,
:mod:`telemetry`, :mod:`params`, :mod:`port` (framing and streams of one link),
and the personalities :mod:`px4` and :mod:`ardupilot`.

May import: numpy, the project's dialect (``offboard_vtol.link.dialect``, never
pymavlink directly), ``offboard_vtol`` (the law, the vehicle, frames), and
``sim_bridge``'s physics. Never sockets, ``select``, ``time`` or signals (checked
by ``make test``).
"""

from .ardupilot import ARDUCOPTER
from .front import Autopilot
from .modes import Mode
from .personality import Personality
from .port import Port, Streams
from .px4 import PX4

PERSONALITIES = {"px4": PX4, "ardupilot": ARDUCOPTER}

__all__ = ["Autopilot", "Mode", "Personality", "Port", "Streams", "PX4", "ARDUCOPTER", "PERSONALITIES"]
