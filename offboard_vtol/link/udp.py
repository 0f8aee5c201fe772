"""The daemon's UDP link: one datagram parsed at a time, so every message's sender is known, and one peer.

pymavlink's ``udpin`` connection sends to every address it ever heard from, and its ``udp``
broadcast mode to the last sender: one PING from any local port made the daemon stream its
setpoints there too. :class:`UdpEndpoint` instead:

- ``udpin:HOST:PORT`` (listen): answers the sender of the last valid frame until
  :meth:`UdpEndpoint.pin` fixes the peer (the session pins the address the autopilot's first
  heartbeat came from); from then on it sends only there and drops, counted as
  ``foreign_address``, every datagram from anywhere else;
- ``udpout:HOST:PORT``: sends to that address from the start, and after :meth:`pin` drops
  datagrams from any other;
- decodes each datagram on its own (pymavlink's robust parser), drops and counts bad CRCs,
  unknown ids, garbage and, with :class:`~offboard_vtol.link.signing.Signing` attached,
  frames without a good signature and replays.

``counters`` holds the drops by reason; ``recorder(bytes, t_unix_s=None)`` sees every frame sent and
every valid frame received (the daemon's tlog). A received frame is handed to it with its arrival
time, later: before the next frame sent (after that datagram left), before :meth:`UdpEndpoint.recv`
waits, at :meth:`UdpEndpoint.close`, or once ``MAX_RX_LOG`` wait. So the tlog keeps its order and its
times, and writing it is not on the way from a state sample to its setpoint. The wall clock is the
socket's (``select`` timeouts) and ``time.time`` for the tlog.
"""

from __future__ import annotations

import errno
import logging
import select
import socket
import time
from collections import deque
from collections.abc import Callable

from .dialect import mavlink, pack_frame, parse_datagram, takes_plain, took_frame
from .endpoint import Endpoint

log = logging.getLogger("offboard-vtol")

__all__ = ["UdpEndpoint", "UDP_COUNTERS"]

UDP_COUNTERS = ("bad_crc", "bad_frame", "unknown_msg", "truncated", "foreign_address", "queue_overflow")
MAX_QUEUE = 4096  # decoded messages waiting for recv(): bounded whatever arrives
MAX_RX_LOG = 256  # received frames waiting for the recorder: written at once beyond this


class UdpEndpoint(Endpoint):
    offers_idle = True
    sends_frames = True

    def __init__(
        self,
        local: tuple[str, int] | None,
        remote: tuple[str, int] | None,
        source_system: int = 255,
        source_component: int = 191,
        recorder: Callable[..., None] | None = None,
        busy_poll_s: float = 0.0,
    ):
        """``local`` to bind (udpin) or None (udpout: an ephemeral port); ``remote`` to send to
        from the start (udpout) or None (udpin: the peer that talks first). ``busy_poll_s``: how
        long :meth:`recv` polls the socket without blocking before it sleeps in ``select`` (0, the
        default: at once; a spin keeps a core busy but answers a lockstep peer sooner)."""
        if not busy_poll_s >= 0.0:
            raise ValueError(f"busy poll must be >= 0 s, not {busy_poll_s!r}")
        self.busy_poll_s = float(busy_poll_s)
        self.mav = mavlink.MAVLink(None, srcSystem=source_system, srcComponent=source_component)
        self.mav.robust_parsing = True
        self._parser = mavlink.MAVLink(None)  # parsing state kept apart from the sender's
        self._parser.robust_parsing = True
        self._parser.signing = self.mav.signing  # one signing state for the link (timestamps, streams)
        self.recorder = recorder
        self.counters = dict.fromkeys(UDP_COUNTERS, 0)
        self.remote = remote
        self.listening = remote is None  # udpin: answer whoever talks until pinned
        self.pinned: tuple[str, int] | None = None
        self.signing = None
        self._queue: deque = deque()
        self._rx_log: list[tuple[bytes, float]] = []  # received frames and their arrival [UNIX s], not yet recorded
        self._taking: bytes | None = None  # the datagram take is handling, until counted and recorded
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.bind(local or ("0.0.0.0", 0))
        except OSError:
            self.sock.close()
            raise
        self.sock.setblocking(False)

    # ------------------------------------------------------------------ signing, peer
    def enable_signing(self, signing) -> None:
        """Sign every frame sent, drop every frame without a good signature."""
        signing.attach(self.mav)  # fills self.mav.signing, which the parser shares
        self._parser.check_signature = self.mav.check_signature
        self.signing = signing

    def pin(self, addr: tuple[str, int]) -> None:
        """Talk to ``addr`` only from now on (the autopilot's address)."""
        if self.pinned is None:
            log.info("link pinned to %s:%d", *addr)
        self.pinned = (addr[0], int(addr[1]))
        if self.listening:
            self.remote = self.pinned

    @property
    def drops(self) -> dict[str, int]:
        """Every frame dropped so far, by reason (signing's too)."""
        d = dict(self.counters)
        if self.signing is not None:
            for k in ("unsigned", "bad_signature", "replayed"):
                d[k] = self.signing.counters[k]
        return d

    # ------------------------------------------------------------------ the endpoint
    def send(self, msg) -> None:
        taking, self._taking = self._taking, None  # a datagram this answers (take): recorded before the answer
        self._out(pack_frame(self.mav, msg), taking)

    def send_frame(self, buf: bytes) -> None:
        taking, self._taking = self._taking, None
        mav = self.mav
        mav.seq = (mav.seq + 1) % 256  # pack_frame's
        self._out(buf, taking)

    def _out(self, buf: bytes | None, taking: bytes | None) -> None:
        """A packed frame onto the socket, then the datagram it answers and the frame recorded."""
        if buf is not None and self.remote is not None:  # else nobody has talked to us yet
            try:
                self.sock.sendto(buf, self.remote)
            except OSError as e:
                if e.errno not in (errno.ECONNREFUSED, errno.EAGAIN, errno.ENETUNREACH, errno.EHOSTUNREACH):
                    log.debug("send failed: %s", e)
        if taking is not None:  # counted and recorded once the answer is out: not on its way
            self._took(taking)
        if buf is None:
            return
        if self.recorder is not None:  # after the datagram left: the log is not on the way to the vehicle
            self.record_received()  # what came in before it, first
            self.recorder(buf)

    def recv(self, timeout: float):
        """The next valid message (its sender in ``msg.sender``), or None after ``timeout`` seconds
        or once a datagram was taken whole (``take``)."""
        if self.signing is not None:
            self.signing.autosave()
        if self._queue:
            return self._queue.popleft()
        if not self._read():
            self.record_received()  # nothing to answer: the link is idle
            idle = self.idle
            if idle is not None:  # the session's background work, a piece at a time, read between pieces
                while idle():
                    if self._read():
                        return self._queue.popleft() if self._queue else None  # None: taken whole
            if self.busy_poll_s > 0.0 and timeout > 0.0:
                end = time.monotonic() + min(timeout, self.busy_poll_s)
                while time.monotonic() < end:
                    if self._read():
                        return self._queue.popleft() if self._queue else None  # None: taken whole
                timeout -= self.busy_poll_s  # what is left of it, if anything
            try:
                r, _, _ = select.select([self.sock], [], [], max(0.0, timeout))
            except InterruptedError:
                r = []
            if r:
                self._read()
        return self._queue.popleft() if self._queue else None

    def record_received(self) -> None:
        """Hand the received frames not yet recorded to the recorder, oldest first, with their arrival times."""
        pending, rec = self._rx_log, self.recorder
        if pending and rec is not None:
            self._rx_log = []
            for buf, t in pending:
                rec(buf, t)

    def close(self) -> None:
        self.record_received()
        if self.signing is not None:
            self.signing.save()
        self.sock.close()

    # ------------------------------------------------------------------ datagrams
    def _read(self) -> bool:
        """Decode the datagrams waiting up to the first that holds a valid message; True if one was
        queued (the rest stay in the socket for the next call: one failing read fewer per message)."""
        while True:
            try:
                data, addr = self.sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                return False
            except OSError:  # ICMP port unreachable from an earlier send
                continue
            if self.pinned is not None and addr != self.pinned:
                self.counters["foreign_address"] += 1
                continue
            take = self.take
            if take is not None and self.pinned is not None and takes_plain(self._parser):
                self._taking = data  # recorded before any answer take sends (send), else after it
                try:
                    taken = take(data)
                finally:
                    pending, self._taking = self._taking, None
                if taken:
                    if pending is not None:
                        self._took(pending)
                    return True
            msgs = self._parse(data)
            if not msgs:
                continue
            if self.pinned is None and self.listening:
                self.remote = addr  # udpin before the pin: answer the last valid sender
            for m in msgs:
                m.sender = addr
                if len(self._queue) >= MAX_QUEUE:
                    self._queue.popleft()
                    self.counters["queue_overflow"] += 1
                self._queue.append(m)
            return True

    def _took(self, data: bytes) -> None:
        """A datagram taken whole: counted and recorded as :meth:`_parse` does its one frame."""
        took_frame(self._parser, len(data))
        if self.recorder is not None:
            pending = self._rx_log
            pending.append((bytes(data), time.time()))
            if len(pending) >= MAX_RX_LOG:
                self.record_received()

    def _parse(self, data: bytes) -> list:
        out = parse_datagram(self._parser, data, self.counters)
        if self.recorder is not None and out:
            t = time.time()
            pending = self._rx_log
            for m in out:
                pending.append((bytes(m.get_msgbuf()), t))
            if len(pending) >= MAX_RX_LOG:
                self.record_received()
        return out

    @classmethod
    def listen(cls, host: str, port: int, **kw) -> UdpEndpoint:
        """``udpin:HOST:PORT``."""
        return cls((host, port), None, **kw)

    @classmethod
    def to(cls, host: str, port: int, **kw) -> UdpEndpoint:
        """``udpout:HOST:PORT``."""
        return cls(None, (socket.gethostbyname(host), port), **kw)
