"""The daemon's MAVLink connection: a pymavlink ``mavutil`` connection behind the flight's link interface.

:class:`MavutilLink` is what :mod:`offboard_vtol.app.session` talks to on a real
vehicle: ``send(msg)`` packs a message with our ids, ``recv(timeout)`` returns the
next decoded message or None after ``timeout`` wall seconds. An optional
``recorder(bytes)`` sees every frame sent and received (the daemon's tlog).
"""

from __future__ import annotations

from collections.abc import Callable

from .dialect import mavutil
from .endpoint import Endpoint
from .urls import normalize_url

__all__ = ["MavutilLink", "open_connection"]


class MavutilLink(Endpoint):
    """A pymavlink connection with the interface of the flight's link."""

    def __init__(self, conn):
        self.conn = conn
        self.mav = conn.mav

    def send(self, msg) -> None:
        self.mav.send(msg)

    def recv(self, timeout: float):
        return self.conn.recv_match(blocking=True, timeout=timeout)

    def close(self) -> None:
        self.conn.close()


def open_connection(
    url: str,
    baud: int | None = None,
    source_system: int = 255,
    source_component: int = 191,
    recorder: Callable[[bytes], None] | None = None,
) -> MavutilLink:
    """A :class:`MavutilLink` for a URL in either form; ``recorder`` gets every frame sent and received."""
    dev, kw = normalize_url(url, baud)
    conn = mavutil.mavlink_connection(
        dev, source_system=source_system, source_component=source_component, dialect="common", autoreconnect=True, **kw
    )
    if recorder is not None:
        conn.message_hooks.append(lambda c, msg: msg.get_type() != "BAD_DATA" and recorder(msg.get_msgbuf()))
        conn.mav.set_send_callback(lambda msg: recorder(msg.get_msgbuf()))
    return MavutilLink(conn)
