"""A MAVLink 2 link over UDP, the way PX4 SITL runs one.

The socket is bound to a local port and sends to a default remote from the
start (PX4 ``Mavlink::init_udp``); the first peer that talks to it becomes the
remote (``MavlinkReceiver::run``). Each datagram is parsed on its own with
pymavlink's robust parser: bad CRCs, unknown message ids, garbage and
truncated frames are dropped and counted, never raised. Each link has its own
sequence numbers and its own stream rates (``SET_MESSAGE_INTERVAL``).
"""
from __future__ import annotations

import errno
import logging
import math
import socket

from pymavlink.dialects.v20 import common as mavlink

from offboard_vtol import mavlink_ext  # noqa: F401  (thrust_body, PROTOCOL_VERSION)

log = logging.getLogger("vtol-sim")

__all__ = ["UdpLink"]


class UdpLink:
    """One UDP MAVLink link. ``mode`` is ``onboard`` (the API link) or ``normal`` (the GCS link)."""

    def __init__(self, name: str, local: tuple[str, int], remote: tuple[str, int], sysid: int, compid: int,
                 rates: dict, counters: dict, recorder=None, clock=None):
        self.name = name
        self.local = local
        self.default_remote = remote
        self.remote = remote
        self.peer_adopted = False
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(local)
        self.sock.setblocking(False)
        self.mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.mav.robust_parsing = True
        self.default_rates = dict(rates)
        self.rates = dict(rates)
        self.next_due = {n: 0.0 for n in rates}
        self._earliest = 0.0
        self.counters = counters
        self.recorder = recorder          # callable(direction, bytes) or None
        self.clock = clock                # callable() -> sim time [s], for the recorder
        self.peer_heartbeat = -math.inf
        self.sent = 0
        self.received = 0

    def fileno(self) -> int:
        return self.sock.fileno()

    # -- sending
    def send(self, msg) -> None:
        try:
            buf = msg.pack(self.mav)
        except Exception as e:                       # a message we built wrongly: log, never crash
            log.error("%s: cannot pack %s: %s", self.name, msg.get_type(), e)
            return
        self.mav.seq = (self.mav.seq + 1) % 256
        self.send_bytes(buf)

    def send_bytes(self, buf: bytes) -> None:
        try:
            self.sock.sendto(buf, self.remote)
            self.sent += 1
        except OSError as e:
            if e.errno not in (errno.ECONNREFUSED, errno.EAGAIN, errno.ENETUNREACH, errno.EHOSTUNREACH):
                log.debug("%s: send failed: %s", self.name, e)
            return
        if self.recorder is not None:
            self.recorder("tx", buf)

    # -- receiving
    def receive(self) -> list:
        """Every message waiting on the socket, decoded; bad frames are counted and dropped."""
        out = []
        while True:
            try:
                data, addr = self.sock.recvfrom(65535)
            except BlockingIOError:
                break
            except OSError:                       # ICMP port unreachable from an earlier send, etc.
                continue
            msgs = self.parse(data)
            if msgs:
                self._adopt(addr)
                if self.recorder is not None:
                    for m in msgs:                    # valid frames only: the tlog stays parseable
                        self.recorder("rx", m.get_msgbuf())
            out.extend(msgs)
        return out

    def _adopt(self, addr) -> None:
        """The first peer that sends valid MAVLink becomes the remote; another one only
        takes over after the current one was silent for 3 s (a restarted client)."""
        now = self.clock() if self.clock else 0.0
        if addr == self.remote and self.peer_adopted:
            self._peer_seen = now
            return
        if not self.peer_adopted or now - getattr(self, "_peer_seen", -math.inf) > 3.0:
            self.remote = addr
            self.peer_adopted = True
            self._peer_seen = now
            log.info("%s link: peer %s:%d adopted", self.name, *addr)

    def parse(self, data: bytes) -> list:
        mav = self.mav
        mav.buf = bytearray()
        mav.buf_index = 0
        mav.expected_length = mavlink.HEADER_LEN_V1 + 2
        msgs = []
        try:
            got = mav.parse_buffer(data) or []
        except Exception:                           # nothing in a datagram may crash the process
            self.counters["bad_frame"] += 1
            return msgs
        for m in got:
            if m.get_type() == "BAD_DATA":
                reason = getattr(m, "reason", "") or ""
                if "CRC" in reason:
                    self.counters["bad_crc"] += 1
                elif "unknown MAVLink message ID" in reason:
                    self.counters["unknown_msg"] += 1
                else:
                    self.counters["bad_frame"] += 1
                continue
            msgs.append(m)
        if mav.buf_len() > 0:
            self.counters["truncated"] += 1
        self.received += len(msgs)
        return msgs

    # -- streams
    def set_interval(self, name: str, interval_us: float) -> None:
        """MAV_CMD_SET_MESSAGE_INTERVAL: ``-1`` stops the stream, ``0`` restores its default."""
        if interval_us < 0:
            self.rates[name] = 0.0
        elif interval_us == 0:
            self.rates[name] = self.default_rates.get(name, 0.0)
        else:
            self.rates[name] = 1e6 / interval_us
        self.next_due[name] = 0.0
        self._earliest = 0.0

    def due(self, t: float) -> list[str]:
        if t < self._earliest - 1e-9:
            return []
        out = []
        for name, rate in self.rates.items():
            if rate <= 0.0:
                continue
            if t >= self.next_due.get(name, 0.0) - 1e-9:
                out.append(name)
                nd = self.next_due.get(name, 0.0) + 1.0 / rate
                self.next_due[name] = nd if nd > t else t + 1.0 / rate
        live = [self.next_due[n] for n, r in self.rates.items() if r > 0.0]
        self._earliest = min(live) if live else float("inf")
        return out

    def close(self) -> None:
        self.sock.close()
