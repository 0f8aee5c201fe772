"""The daemon's flight against the simulated autopilot in one process, in lockstep: no sockets, no wall clock.

:class:`Lockstep` joins the daemon's :class:`~offboard_vtol.app.session.Session` and a
:class:`~sim_bridge.instance.SimInstance` with an in-memory MAVLink link: real
MAVLink 2 frames, packed and parsed on both sides (so the ``thrust_body`` extension,
the type masks and the frames conversions are all exercised), carried by two queues.
Simulated time is the only clock. It moves only when the daemon waits for a message
and none is queued: then the autopilot takes what the daemon sent, runs one control
period (RK4 over it) and emits the telemetry that is due. So the setpoint computed
from the state sample at ``t`` acts from ``t`` on, exactly one telemetry period per
setpoint, and a run gives the same numbers however busy the machine is.

Scheduled events (:meth:`Lockstep.at`) play the outside world at given simulated
times: a link cut, a pilot's mode change on the GCS link, Ctrl-C.
"""

from __future__ import annotations

import dataclasses
import heapq
import itertools
import math
from collections import deque
from dataclasses import dataclass
from pathlib import Path

from offboard_vtol.app.flight import preflight, run
from offboard_vtol.app.options import FlyOptions
from offboard_vtol.app.session import Session
from offboard_vtol.app.status import Abort, ExitStatus
from offboard_vtol.link.dialect import count_frame, decode_frame, mavlink, takes_plain
from offboard_vtol.link.endpoint import Endpoint
from offboard_vtol.logs.record import FlightLogger, FlightRecord, summarize, write_outputs

from .autopilot import Port
from .instance import SimInstance

__all__ = ["Lockstep", "LoopbackLink", "LockstepFlight", "fly"]


class _LoopbackPort(Port):
    """The autopilot's end of the in-memory link: what it sends goes to the daemon's inbox."""

    def __init__(self, harness: Lockstep, name: str, sysid: int, rates: dict, counters: dict, sink):
        super().__init__(name, sysid, 1, rates, counters)
        self.harness, self.sink = harness, sink

    def transmit(self, buf: bytes) -> bool:
        if self.harness.cut or self.sink is None:
            return False
        h = self.harness
        if h.link_delay_s > 0.0:
            h.to_daemon_delayed.append((h.now() + h.link_delay_s, bytes(buf)))
        else:
            self.sink.append(bytes(buf))
        return True


class LoopbackLink(Endpoint):
    """The daemon's end: the link interface of :class:`~offboard_vtol.app.session.Session`."""

    sends_frames = True  # the cycle's setpoint frame, delivered as it is

    def __init__(self, harness: Lockstep, source_system: int = 255, source_component: int = 191):
        self.harness = harness
        self.mav = mavlink.MAVLink(None, srcSystem=source_system, srcComponent=source_component)
        self.mav.robust_parsing = True
        self._parser = mavlink.MAVLink(None)
        self._parser.robust_parsing = True
        self.inbox: deque[bytes] = deque()
        self._ready: deque = deque()
        self.sent = 0

    def send(self, msg) -> None:
        self._put(bytes(msg.pack(self.mav)))

    def send_frame(self, buf: bytes) -> None:
        self._put(buf)

    def _put(self, buf: bytes) -> None:
        self.mav.seq = (self.mav.seq + 1) % 256
        self.sent += 1
        if not self.harness.cut:
            h = self.harness
            h.to_autopilot.append((h.now() + h.link_delay_s, buf))

    def recv(self, timeout: float):
        """The next message; simulated time advances (one control period at a time) while none is
        queued. None after ``timeout`` or once a datagram was taken whole (``take``)."""
        deadline = self.harness.now() + timeout
        while not self._ready:
            if self.inbox:
                data = self.inbox.popleft()
                p = self._parser
                take = self.take  # the session's common cycle, as over UDP
                if take is not None and len(p.buf) == p.buf_index and takes_plain(p) and take(data):
                    count_frame(p, len(data))  # decode_frame's
                    return None
                one = decode_frame(self._parser, data)  # the common case: one plain frame
                for m in [one] if one is not None else self._parser.parse_buffer(data) or []:
                    if m.get_type() != "BAD_DATA":
                        self._ready.append(m)
                continue
            if self.harness.now() >= deadline - 1e-12:
                return None
            self.harness.step()
        return self._ready.popleft()


class Lockstep:
    """One simulated vehicle and the daemon's link to it, stepped together.

    ``keep_rx``: keep ``(t, message)`` of everything the autopilot received on the API
    link in :attr:`autopilot_rx` (for tests that look at what was sent, as the
    simulator's own tlog would).
    """

    def __init__(self, vehicle, *, keep_rx: bool = False, mcap=None, link_delay_s: float = 0.0, **sim):
        """``sim``: the keyword arguments of :class:`~sim_bridge.instance.SimInstance` (personality, ...).

        ``link_delay_s``: each frame, either way, arrives that many simulated seconds after it was
        sent (a slow radio or a loaded companion computer); 0 delivers at once.
        """
        if not (link_delay_s >= 0.0 and math.isfinite(link_delay_s)):
            raise ValueError(f"link_delay_s must be finite and >= 0, not {link_delay_s!r}")
        self.link_delay_s = float(link_delay_s)
        self.to_daemon_delayed: deque[tuple[float, bytes]] = deque()
        self.core = SimInstance(vehicle, lockstep=True, **sim)
        self.ap = self.core.ap
        personality = self.ap.personality
        self.cut = False
        self.to_autopilot: deque[tuple[float, bytes]] = deque()  # (due time, frame)
        self.link = LoopbackLink(self)
        self.api = _LoopbackPort(
            self, "api", self.ap.sysid, personality.onboard_rates, self.ap.counters, self.link.inbox
        )
        self.gcs = _LoopbackPort(self, "gcs", self.ap.sysid, personality.normal_rates, self.ap.counters, None)
        self.core.add_port(self.api)
        self.core.add_port(self.gcs)
        self._gcs_mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
        self._events: list = []
        self._seq = itertools.count()
        self.keep_rx = keep_rx
        self.autopilot_rx: list = []
        self.mcap = mcap
        self.steps = 0
        self.session: Session | None = None

    def in_trajectory(self, after_s: float, action) -> None:
        """Run ``action(harness)`` ``after_s`` seconds into the trajectory phase of the flight."""

        def check(h):
            s = h.session
            if s is not None and s.t0 == s.t0 and h.now() >= s.t0 + after_s:  # t0 is NaN before
                action(h)
            else:
                h.at(h.now() + 0.01, check)

        self.at(0.0, check)

    def now(self) -> float:
        """Simulated time [s]: the clock of the whole run."""
        return self.core.t

    def at(self, t: float, action) -> None:
        """Run ``action(harness)`` at the first step at or after simulated time ``t`` [s]."""
        heapq.heappush(self._events, (t, next(self._seq), action))

    def gcs_send(self, msg) -> None:
        """A message from a ground station (system 255) on the GCS link, handled at once."""
        buf = msg.pack(self._gcs_mav)
        self._gcs_mav.seq = (self._gcs_mav.seq + 1) % 256
        self.core.deliver(self.gcs, bytes(buf))

    def step(self) -> None:
        """Deliver what the daemon sent, play due events, run one control period."""
        while self._events and self._events[0][0] <= self.core.t + 1e-12:
            _, _, action = heapq.heappop(self._events)
            action(self)
        t = self.core.t + 1e-12
        while self.to_daemon_delayed and self.to_daemon_delayed[0][0] <= t:
            self.link.inbox.append(self.to_daemon_delayed.popleft()[1])
        while self.to_autopilot and self.to_autopilot[0][0] <= t:
            data = self.to_autopilot.popleft()[1]
            if not self.keep_rx and self.core.take_setpoint(self.api, data):  # the common one, in a few steps
                continue
            msgs = self.api.parse(data)
            if self.keep_rx:
                self.autopilot_rx.extend((self.core.t, m) for m in msgs)
            self.core.handle(self.api, msgs)
        self.core.step(self.mcap)
        self.steps += 1


@dataclass
class LockstepFlight:
    """What a lockstep flight left: its exit status, reason, record, summary and printed lines."""

    status: ExitStatus
    reason: str
    record: FlightRecord | None
    summary: dict | None
    lines: list
    session: Session
    harness: Lockstep

    @property
    def output(self) -> str:
        return "\n".join(self.lines)


def fly(
    sc, harness: Lockstep, opts: FlyOptions | None = None, out_dir=None, figures: bool = False, echo: bool = False
) -> LockstepFlight:
    """Fly scenario ``sc`` through ``harness`` with the daemon's own flight script.

    ``out_dir`` (optional) receives ``timeseries.csv``, ``summary.json`` (and figures)
    as the daemon writes them.
    """
    # simulated time: the cycle latency (wall clock) says nothing of this flight and is not judged
    o = dataclasses.replace(opts or FlyOptions(connect="lockstep"), wall_clock=False)
    lines: list[str] = []

    def say(text: str) -> None:
        lines.append(text)
        if echo:
            print(text, flush=True)

    T = sc.duration if o.duration is None else float(o.duration)
    logger = FlightLogger(sc.build_trajectory(sc.fly.offset), sc.vehicle.rotors.count, T, sc.g)
    s = Session(sc, o, harness.link, harness.now, logger, say=say)
    harness.session = s  # for scheduled events (Ctrl-C, ...)
    try:
        preflight(s)
    except Abort as a:
        say(f"offboard-vtol: {a.reason}")
        return LockstepFlight(a.status, a.reason, None, None, lines, s, harness)
    s.warm_up()
    status, reason = run(s)
    rec = s.record(status, reason, 0.0)
    summary = None
    if rec is not None:
        if out_dir is not None:
            summary, _, _ = write_outputs(sc, rec, Path(out_dir), figures=figures)
        else:
            summary = summarize(sc, rec)
    return LockstepFlight(status, reason, rec, summary, lines, s, harness)
