"""How late a setpoint acts: the autopilot's clock through TIMESYNC, and the setpoints in flight.

:class:`LinkClock` runs MAVLink's TIMESYNC handshake: we send ``(tc1 = 0, ts1 = our ns)``,
the autopilot answers ``(tc1 = its ns, ts1 = ours)``. With the round trip ``rtt = now -
ts1`` the autopilot's clock at the answer's arrival is ``tc1 + rtt / 2``, so ``offset =
tc1 + rtt/2 - now``; the estimate of the exchange with the smallest round trip among the
last ``window`` is kept (the least queued one). It also answers the autopilot's own
requests (PX4 sends them), as a companion computer should.

A setpoint sent at our time ``s`` acts on the autopilot at about ``s + offset + rtt/2``.
For a state sample stamped ``t`` (autopilot time), the setpoint computed from it acts
``horizon = (now + offset - t) + rtt/2`` after ``t``: the sample's age plus the uplink.
:class:`InFlight` keeps the setpoints sent with the autopilot time each starts acting,
and gives the segments that act over ``[t, t + horizon]`` for
:func:`offboard_vtol.law.predict.predict_state`. Pure: the caller's clock is passed in.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from .dialect import mavlink

__all__ = ["LinkClock", "InFlight"]


class LinkClock:
    def __init__(self, window: int = 16):
        self._pending: deque[int] = deque(maxlen=8)  # ts1 of our requests not yet answered
        self._samples: deque[tuple[int, int]] = deque(maxlen=window)  # (rtt_ns, offset_ns)
        self.answered = 0  # the autopilot's requests we answered
        self.ignored = 0  # answers to no request of ours

    def request(self, now_ns: int):
        """Our TIMESYNC request, stamped ``now_ns`` (our clock)."""
        self._pending.append(int(now_ns))
        return mavlink.MAVLink_timesync_message(0, int(now_ns))

    def on_timesync(self, msg, now_ns: int):
        """Take a TIMESYNC; returns our answer to the autopilot's request (or None)."""
        now_ns = int(now_ns)
        if msg.tc1 == 0:
            self.answered += 1
            return mavlink.MAVLink_timesync_message(now_ns, msg.ts1)
        ts1 = int(msg.ts1)
        if ts1 not in self._pending:
            self.ignored += 1
            return None
        self._pending.remove(ts1)
        rtt = now_ns - ts1
        if rtt < 0:
            self.ignored += 1
            return None
        self._samples.append((rtt, int(msg.tc1) + rtt // 2 - now_ns))
        return None

    @property
    def valid(self) -> bool:
        return bool(self._samples)

    def _best(self) -> tuple[int, int]:
        return min(self._samples)

    @property
    def rtt_ns(self) -> int:
        return self._best()[0] if self._samples else 0

    @property
    def offset_ns(self) -> int:
        """Autopilot clock minus ours [ns] (0 before the first exchange)."""
        return self._best()[1] if self._samples else 0

    def horizon_us(self, now_ns: int, t_sample_us: int) -> int:
        """When, after the sample's time, a setpoint sent now acts [us] (>= 0)."""
        ap_now_us = (int(now_ns) + self.offset_ns) // 1000
        return max(0, ap_now_us - int(t_sample_us) + self.rtt_ns // 2000)

    def acts_at_us(self, now_ns: int) -> int:
        """The autopilot time at which a setpoint sent now starts acting [us]."""
        return (int(now_ns) + self.offset_ns + self.rtt_ns // 2) // 1000


class InFlight:
    """Setpoints sent, each with the autopilot time it starts acting (a bounded history)."""

    def __init__(self, maxlen: int = 512):
        self._q: deque[tuple[int, np.ndarray, np.ndarray, np.ndarray]] = deque(maxlen=maxlen)

    def add(self, acts_us: int, f_c, R_p, omega_p) -> None:
        self._q.append((int(acts_us), np.array(f_c, float), np.array(R_p, float), np.array(omega_p, float)))

    def segments(self, t_us: int, horizon_us: int):
        """``(R_p, omega_p, f_c, dts)`` acting over ``[t_us, t_us + horizon_us]``, oldest first."""
        end = t_us + horizon_us
        q = self._q
        if horizon_us <= 0 or not q:
            return np.zeros((0, 3, 3)), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0)
        while len(q) > 1 and q[1][0] <= t_us:  # superseded before t_us: samples only move forward
            q.popleft()
        Rs, ws, fs, dts = [], [], [], []
        for i in range(len(q)):
            a = max(q[i][0], t_us)
            b = min(q[i + 1][0], end) if i + 1 < len(q) else end
            if b <= a:
                continue
            fs.append(q[i][1])
            Rs.append(q[i][2])
            ws.append(q[i][3])
            dts.append((b - a) * 1e-6)
        if not dts:
            return np.zeros((0, 3, 3)), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0)
        return np.array(Rs), np.array(ws), np.array(fs), np.array(dts)
