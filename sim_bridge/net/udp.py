"""A MAVLink 2 link over UDP, the way PX4 SITL runs one.

The socket is bound to a local port and sends to a default remote from the start (PX4
``Mavlink::init_udp``); the first peer that sends it a valid frame of a known message becomes
the remote (``MavlinkReceiver::run``), and stays the remote while it is alive: any valid frame
of its own (heartbeats, setpoints, commands) within :attr:`UdpLink.peer_timeout` seconds (a
callable: the server makes it ``max(3 s, COM_OF_LOSS_T)``). Another sender is answered only
once the adopted peer has gone quiet; frames of unknown ids, bad CRCs or bad signatures never
move the link (they are dropped before :meth:`UdpLink.adopt`). Framing, streams and the error
counters are :class:`~sim_bridge.autopilot.port.Port`'s; this class adds the socket.
"""

from __future__ import annotations

import errno
import logging
import math
import socket

from ..autopilot.port import Port

log = logging.getLogger("vtol-sim")

__all__ = ["UdpLink"]


class UdpLink(Port):
    """One UDP MAVLink link bound to ``local``, sending to ``remote`` until a peer talks to it."""

    def __init__(
        self,
        name: str,
        local: tuple[str, int],
        remote: tuple[str, int],
        sysid: int,
        compid: int,
        rates: dict,
        counters: dict,
        recorder=None,
        clock=None,
    ):
        super().__init__(name, sysid, compid, rates, counters, recorder, clock)
        self.local = local
        self.default_remote = remote
        self.remote = remote
        self.peer_adopted = False
        self._peer_seen = -math.inf  # sim time of the adopted peer's last valid frame
        self.peer_timeout = lambda: 3.0  # s the adopted peer stays while quiet
        self.peer_changes = 0
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.bind(local)
        except OSError as e:
            self.sock.close()
            raise OSError(e.errno, f"{name} link: udp {local[0]}:{local[1]}: {e.strerror}") from None
        self.sock.setblocking(False)

    def fileno(self) -> int:
        return self.sock.fileno()

    def transmit(self, buf: bytes) -> bool:
        try:
            self.sock.sendto(buf, self.remote)
            return True
        except OSError as e:
            if e.errno not in (errno.ECONNREFUSED, errno.EAGAIN, errno.ENETUNREACH, errno.EHOSTUNREACH):
                log.debug("%s: send failed: %s", self.name, e)
            return False

    def read(self):
        """The next datagram waiting on the socket and its sender, ``(data, addr)``, or None (none waits)."""
        while True:
            try:
                got = self.sock.recvfrom(65535)
            except BlockingIOError:
                return None
            except OSError:  # ICMP port unreachable from an earlier send, an interrupted call
                continue
            return got

    def datagrams(self):
        """Yield every datagram waiting on the socket, with its sender (:meth:`read` until none waits)."""
        while (got := self.read()) is not None:
            yield got

    def adopt(self, addr) -> None:
        """Valid frames (known ids, good CRC, signed where signing is on) came from ``addr``: the
        first such peer becomes the remote; another one only takes over after the current one sent no
        valid frame for :attr:`peer_timeout` seconds (a restarted client)."""
        now = self.clock() if self.clock else 0.0
        if addr == self.remote and self.peer_adopted:
            self._peer_seen = now
            return
        if not self.peer_adopted or now - self._peer_seen > self.peer_timeout():
            if self.peer_adopted:
                self.peer_changes += 1
            self.remote = addr
            self.peer_adopted = True
            self._peer_seen = now
            log.info("%s link: peer %s:%d adopted", self.name, *addr)

    def close(self) -> None:
        self.sock.close()
