"""Which system the daemon talks to: one autopilot, pinned at its first heartbeat; everyone else ignored.

:class:`PeerFilter` sees every message the link decoded. Until the target is known it lets
through only an autopilot's HEARTBEAT (component ``target_component``, not a GCS, an onboard
computer or another non-vehicle type; system ``target_system`` when one was given) and pins
that system and component: the session then pins the link to the address it came from
(:meth:`~offboard_vtol.link.endpoint.Endpoint.pin`). From then on only that system and component
get through; everything else is dropped and counted by reason (``before_target``,
``other_system``, ``other_component``). No I/O, no clock.
"""

from __future__ import annotations

from .dialect import mavlink

__all__ = ["PeerFilter", "NOT_AUTOPILOT_TYPES", "PEER_COUNTERS"]

PEER_COUNTERS = ("before_target", "other_system", "other_component")

NOT_AUTOPILOT_TYPES = frozenset(
    (
        mavlink.MAV_TYPE_GCS,
        mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
        mavlink.MAV_TYPE_GIMBAL,
        mavlink.MAV_TYPE_ADSB,
        mavlink.MAV_TYPE_CAMERA,
        mavlink.MAV_TYPE_CHARGING_STATION,
        mavlink.MAV_TYPE_FLARM,
        mavlink.MAV_TYPE_SERVO,
        mavlink.MAV_TYPE_ODID,
    )
)
"""HEARTBEAT types that are not a vehicle's autopilot (MAV_TYPE)."""


class PeerFilter:
    """``target_system`` 0: the first autopilot heartbeat's system."""

    def __init__(self, target_system: int = 0, target_component: int = 1):
        self.want_system = int(target_system)
        self.target_component = int(target_component)
        self.target_system: int | None = None
        self.counters = dict.fromkeys(PEER_COUNTERS, 0)

    @property
    def pinned(self) -> bool:
        return self.target_system is not None

    def is_autopilot_heartbeat(self, msg) -> bool:
        return (
            msg.get_type() == "HEARTBEAT"
            and msg.get_srcComponent() == self.target_component
            and msg.type not in NOT_AUTOPILOT_TYPES
            and msg.autopilot != mavlink.MAV_AUTOPILOT_INVALID
            and (self.want_system == 0 or msg.get_srcSystem() == self.want_system)
        )

    def accept(self, msg) -> bool:
        """True if ``msg`` is the target's (the first autopilot heartbeat pins the target)."""
        if self.target_system is None:
            if self.is_autopilot_heartbeat(msg):
                self.target_system = msg.get_srcSystem()
                return True
            self.counters["before_target"] += 1
            return False
        if msg.get_srcSystem() != self.target_system:
            self.counters["other_system"] += 1
            return False
        if msg.get_srcComponent() != self.target_component:
            self.counters["other_component"] += 1
            return False
        return True
