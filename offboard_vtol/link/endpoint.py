"""The flight's end of a MAVLink link: what :class:`~offboard_vtol.app.session.Session` needs of one.

An endpoint has a pymavlink encoder ``mav`` (our system and component ids, the sequence
numbers), ``send(msg)``, ``recv(timeout)`` (the next decoded message, or None after
``timeout`` seconds of the link's clock) and ``close()``. A link that reads datagrams offers each
one from its peer to ``take`` (when set, and the datagram could be one plain frame) before it
parses it: ``take(data)`` True means the datagram was handled whole (the session's common cycle,
``app/cycle.py``), and the link counts and records it as the frame it would have parsed; its
``recv`` then returns None for it. ``take`` may send its answer at once (before it returns): the
link records the datagram first. It sends nothing when it returns False. A link that
``offers_idle`` runs ``idle()`` while it waits for a datagram: one short piece of the session's
background work per call (the log's deferred writes), True while there was one, the socket read
between pieces; the session runs that work itself on a link that does not. A link that
``sends_frames`` takes a frame the caller packed (``send_frame``: the daemon's setpoint framed in its
compiled cycle) and sends it as ``send`` sends a message's. Subclasses: the pymavlink
connection of a real vehicle (:class:`~offboard_vtol.link.connection.MavutilLink`) and the
in-memory link of the lockstep simulator (:class:`sim_bridge.lockstep.LoopbackLink`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

__all__ = ["Endpoint"]


class Endpoint:
    """Base of the flight's links; ``mav`` is a pymavlink ``MAVLink`` encoder."""

    mav: Any
    take: Callable[[bytes], bool] | None = None
    offers_idle = False  # runs ``idle`` while it waits for a datagram
    idle: Callable[[], bool] | None = None
    sends_frames = False  # takes send_frame

    def send_frame(self, buf: bytes) -> None:
        """An unsigned MAVLink 2 frame the caller packed with this link's ``mav`` (its ids and its next
        sequence number, ``mav.seq``), sent as :meth:`send` sends a message's, the number advanced.
        Only on a link that ``sends_frames``, while ``mav`` packs plain frames (``dialect.plain_v2``)."""
        raise NotImplementedError

    @property
    def src_system(self) -> int:
        """Our system id in what we send (the daemon takes the autopilot's once it is known)."""
        return int(self.mav.srcSystem)

    @src_system.setter
    def src_system(self, sysid: int) -> None:
        self.mav.srcSystem = sysid

    def send(self, msg) -> None:
        raise NotImplementedError

    def recv(self, timeout: float):
        raise NotImplementedError

    def close(self) -> None:
        """Nothing to release by default."""

    def record_received(self) -> None:
        """Hand the received frames the link holds back to its recorder now (a UDP link records them
        after its next send); links that record at once ignore it."""

    def pin(self, addr) -> None:
        """Talk only to ``addr`` from now on (a UDP link); links with one peer ignore it."""

    @property
    def drops(self) -> dict[str, int]:
        """Frames the transport dropped, by reason (none known by default)."""
        return {}
