"""The daemon's MAVLink connection behind the flight's link interface.

UDP URLs get the project's :class:`~offboard_vtol.link.udp.UdpEndpoint` (one datagram at a
time, one pinned peer); TCP and serial a pymavlink ``mavutil`` connection in
:class:`MavutilLink` (one peer by construction). Either way ``send(msg)`` packs a message
with our ids and ``recv(timeout)`` returns the next decoded message or None after
``timeout`` wall seconds. An optional ``recorder(bytes)`` sees every frame sent and received
(the daemon's tlog); an optional :class:`~offboard_vtol.link.signing.Signing` signs the link.
"""

from __future__ import annotations

from collections.abc import Callable

from .dialect import mavutil
from .endpoint import Endpoint
from .udp import UdpEndpoint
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
        if self.signing is not None:
            self.signing.save()
        self.conn.close()

    signing = None


def open_connection(
    url: str,
    baud: int | None = None,
    source_system: int = 255,
    source_component: int = 191,
    recorder: Callable[[bytes], None] | None = None,
    signing=None,
    busy_poll_s: float = 0.0,
) -> Endpoint:
    """The link for a URL in either form; ``recorder`` gets every frame sent and received;
    ``busy_poll_s``: UDP only, :class:`~offboard_vtol.link.udp.UdpEndpoint`'s spin before each
    blocking wait (TCP and serial links ignore it)."""
    dev, kw = normalize_url(url, baud)
    scheme, _, rest = dev.partition(":")
    if scheme in ("udpin", "udpout", "udp"):
        host, _, port = rest.rpartition(":")
        ids = {
            "source_system": source_system,
            "source_component": source_component,
            "recorder": recorder,
            "busy_poll_s": busy_poll_s,
        }
        e = UdpEndpoint.to(host, int(port), **ids) if scheme == "udpout" else UdpEndpoint.listen(host, int(port), **ids)
        if signing is not None:
            e.enable_signing(signing)
        return e
    conn = mavutil.mavlink_connection(
        dev, source_system=source_system, source_component=source_component, dialect="common", autoreconnect=True, **kw
    )
    if recorder is not None:
        conn.message_hooks.append(lambda c, msg: msg.get_type() != "BAD_DATA" and recorder(msg.get_msgbuf()))
        conn.mav.set_send_callback(lambda msg: recorder(msg.get_msgbuf()))
    link = MavutilLink(conn)
    if signing is not None:
        signing.attach(conn.mav)
        link.signing = signing
    return link
