"""A MAVLink 2 link over UDP, the way PX4 SITL runs one.

The socket is bound to a local port and sends to a default remote from the
start (PX4 ``Mavlink::init_udp``); the first peer that talks to it becomes the
remote (``MavlinkReceiver::run``). Framing, streams and the error counters are
:class:`~sim_bridge.autopilot.port.Port`'s; this class adds the socket.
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
        self._peer_seen = -math.inf
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(local)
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

    def datagrams(self):
        """Yield every datagram waiting on the socket (the peer of each valid one is adopted)."""
        while True:
            try:
                data, addr = self.sock.recvfrom(65535)
            except BlockingIOError:
                return
            except OSError:  # ICMP port unreachable from an earlier send, etc.
                continue
            yield data, addr

    def adopt(self, addr) -> None:
        """The first peer that sends valid MAVLink becomes the remote; another one only
        takes over after the current one was silent for 3 s (a restarted client)."""
        now = self.clock() if self.clock else 0.0
        if addr == self.remote and self.peer_adopted:
            self._peer_seen = now
            return
        if not self.peer_adopted or now - self._peer_seen > 3.0:
            self.remote = addr
            self.peer_adopted = True
            self._peer_seen = now
            log.info("%s link: peer %s:%d adopted", self.name, *addr)

    def close(self) -> None:
        self.sock.close()
