"""TIMESYNC and the setpoints in flight (link/latency.py)."""

import numpy as np

from offboard_vtol.link.dialect import mavlink
from offboard_vtol.link.latency import InFlight, LinkClock


def _answer(req, ap_ns):
    return mavlink.MAVLink_timesync_message(ap_ns, req.ts1)


def test_offset_and_round_trip_from_the_least_queued_exchange():
    """Autopilot clock = ours + 5 s; one-way delays 40/60 ms, then 10/10 ms: the 20 ms exchange wins."""
    c = LinkClock()
    assert not c.valid and c.offset_ns == 0 and c.rtt_ns == 0
    off = 5_000_000_000
    for t0, up, down in ((1_000_000_000, 40_000_000, 60_000_000), (2_000_000_000, 10_000_000, 10_000_000)):
        req = c.request(t0)
        assert req.tc1 == 0 and req.ts1 == t0
        assert c.on_timesync(_answer(req, t0 + up + off), t0 + up + down) is None
    assert c.valid and c.rtt_ns == 20_000_000 and c.offset_ns == off
    # a sample stamped at autopilot time T arriving 10 ms later: its setpoint acts 20 ms after T
    T_us = (3_000_000_000 + off) // 1000
    assert c.horizon_us(3_000_000_000 + 10_000_000, T_us) == 20_000
    assert c.acts_at_us(3_000_000_000) == T_us + 10_000


def test_answers_requests_and_ignores_strangers():
    c = LinkClock()
    reply = c.on_timesync(mavlink.MAVLink_timesync_message(0, 777), 123)
    assert reply.tc1 == 123 and reply.ts1 == 777 and c.answered == 1
    assert c.on_timesync(mavlink.MAVLink_timesync_message(99, 555), 1000) is None  # no such request
    req = c.request(1000)
    assert c.on_timesync(_answer(req, 5), 900) is None  # negative round trip
    assert c.ignored == 2 and not c.valid


def test_in_flight_segments():
    f = InFlight()
    for k in range(10):  # setpoint k acts from 1000 + 4000 k us
        f.add(1000 + 4000 * k, [0, 0, k], np.eye(3), [0, 0, k])
    R, w, fc, dts = f.segments(9000, 10_000)  # [9000, 19000]: setpoints 2 (from 9000), 3, 4 (to 19000)
    assert fc[:, 2].tolist() == [2.0, 3.0, 4.0]
    np.testing.assert_allclose(dts, [4e-3, 4e-3, 2e-3])
    assert R.shape == (3, 3, 3) and w.shape == (3, 3)
    R, w, fc, dts = f.segments(10_000, 0)
    assert len(dts) == 0
    R, w, fc, dts = f.segments(40_000, 5000)  # past the last: it keeps acting
    assert fc[:, 2].tolist() == [9.0] and dts.tolist() == [5e-3]
    bounded = InFlight(maxlen=4)
    for k in range(100):
        bounded.add(k, [0, 0, 0], np.eye(3), [0, 0, 0])
    assert len(bounded._q) == 4
