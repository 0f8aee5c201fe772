"""One MAVLink link of the simulated autopilot, without its transport: framing, streams, peer.

A :class:`Port` packs outgoing messages with its own sequence numbers and hands the
bytes to :meth:`Port.transmit` (a UDP socket in :mod:`sim_bridge.net.udp`, a queue in
:mod:`sim_bridge.lockstep`); incoming bytes go through :meth:`Port.parse`, which
decodes each datagram on its own with pymavlink's robust parser and counts, never
raises, what it drops (bad CRCs, unknown ids, garbage, truncated frames; with signing on,
frames without a good signature and replays, counted by the link's
:class:`~offboard_vtol.link.signing.Signing`). Each port
has its own stream rates (``SET_MESSAGE_INTERVAL``) in :class:`Streams`. No sockets,
no clock: the time of a stream decision is passed in.
"""

from __future__ import annotations

import logging
import math

from offboard_vtol.link.dialect import mavlink, pack_frame, parse_datagram

log = logging.getLogger("vtol-sim")

__all__ = ["Port", "Streams"]


class Streams:
    """Telemetry streams of one link: rates [Hz] by message name and when each is next due."""

    def __init__(self, rates: dict):
        self.default_rates = dict(rates)
        self.rates = dict(rates)
        self.next_due = {n: 0.0 for n in rates}
        self._earliest = 0.0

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

    def rephase(self, t: float) -> None:
        """Restart every stream's schedule at time ``t`` [s]: each is next due one period after it."""
        for name, rate in self.rates.items():
            if rate > 0.0:
                self.next_due[name] = t + 1.0 / rate
        self._earliest = 0.0

    def due(self, t: float) -> list[str]:
        """The streams due at time ``t`` [s]; each one is then scheduled one period later."""
        if t < self._earliest - 1e-9:
            return []
        out = []
        next_due = self.next_due
        earliest = math.inf  # the next time any stream is due
        for name, rate in self.rates.items():
            if rate <= 0.0:
                continue
            nd = next_due.get(name, 0.0)
            if t >= nd - 1e-9:
                out.append(name)
                nd += 1.0 / rate
                if not nd > t:
                    nd = t + 1.0 / rate
                next_due[name] = nd
            if nd < earliest:
                earliest = nd
        self._earliest = earliest
        return out


class Port:
    """A link of the autopilot: ``mode`` names its stream set (``onboard`` API link, ``normal`` GCS link).

    Subclasses implement :meth:`transmit`. ``counters`` is the autopilot's shared
    error-counter dict; ``recorder(direction, bytes)`` sees every valid frame.
    """

    def __init__(self, name: str, sysid: int, compid: int, rates: dict, counters: dict, recorder=None, clock=None):
        self.name = name
        self.mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.mav.robust_parsing = True
        self.streams = Streams(rates)
        self.counters = counters
        self.recorder = recorder  # callable(direction, bytes) or None
        self.clock = clock  # callable() -> sim time [s]
        self.peer_heartbeat = -math.inf
        self.sent = 0
        self.received = 0
        self.sample_us: int | None = None  # us, autopilot time of the last state sample sent (see sample_name)
        # another port whose state sample this one's telemetry waits for: while set, this port sends
        # only at the steps that send that port's sample, after it (lockstep: while the client computes)
        self.with_sample: Port | None = None
        self.signing = None  # a Signing once enable_signing() was called

    def enable_signing(self, signing) -> None:
        """Sign every frame sent and drop every frame without a good signature
        (:class:`offboard_vtol.link.signing.Signing`, its counters the autopilot's)."""
        signing.attach(self.mav)
        self.signing = signing

    # the stream interface the autopilot uses
    @property
    def rates(self) -> dict:
        return self.streams.rates

    def set_interval(self, name: str, interval_us: float) -> None:
        self.streams.set_interval(name, interval_us)

    def due(self, t: float) -> list[str]:
        return self.streams.due(t)

    def sample_name(self) -> str:
        """The message that completes a client's state sample on this link: ODOMETRY while it
        streams, else ATTITUDE_QUATERNION (what the daemon's state tracker reads)."""
        return "ODOMETRY" if self.streams.rates.get("ODOMETRY", 0.0) > 0.0 else "ATTITUDE_QUATERNION"

    # -- sending
    def send(self, msg) -> None:
        buf = pack_frame(self.mav, msg)
        if buf is not None:
            self._put(buf)

    def send_packed(self, buf: bytes) -> None:
        """A frame packed with this port's ids and current sequence number (a ``PACKERS`` entry of
        :mod:`.telemetry`): the number advanced, the frame sent as :meth:`send` sends one."""
        self.mav.seq = (self.mav.seq + 1) % 256
        self._put(buf)

    def _put(self, buf: bytes) -> None:
        if self.transmit(buf):
            self.sent += 1
            if self.recorder is not None:
                self.recorder("tx", buf)

    def transmit(self, buf: bytes) -> bool:
        """Put one frame on the transport; True if it went out."""
        raise NotImplementedError

    # -- receiving
    def parse(self, data: bytes) -> list:
        """The valid messages of one datagram; bad frames are counted and dropped."""
        msgs = parse_datagram(self.mav, data, self.counters)
        self.received += len(msgs)
        if self.recorder is not None:
            for m in msgs:  # valid frames only: the tlog stays parseable
                self.recorder("rx", m.get_msgbuf())
        return msgs
