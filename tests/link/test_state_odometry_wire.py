"""The daemon's state tracker takes an ODOMETRY decoded by ``dialect.decode_frame``
(``ReceivedOdometry``) from its payload in one compiled call (``frames.odometry_state_of_payload``):
the same answer and the same state, to the bit, as from pymavlink's decoded message of the same
frame. Over a grid of attitudes and states with signed zeros, NaNs, infinities, the largest float32,
unnormalised quaternions, every frame and child frame, trimmed payloads and extension bytes."""

import math
import struct

import numpy as np

from offboard_vtol.link import frames
from offboard_vtol.link.dialect import ReceivedOdometry, decode_frame, mavlink
from offboard_vtol.link.state import StateTracker
from tests.conftest import attitude_grid

RNG = np.random.default_rng(5)
FRAMES = (mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_LOCAL_FRD, mavlink.MAV_FRAME_BODY_FRD, 0, 20)
ODD = [0.0, -0.0, math.nan, math.inf, -math.inf, 3.4028234663852886e38, 1e-45, -1e-45]


def _frame(mav, numbers, frame_id, child_frame_id, t_us, tail=(0, 0, 0)) -> bytes:
    """ODOMETRY as pymavlink packs it (trailing zeros trimmed); ``numbers``: x, y, z, q (4), velocity,
    rates, as float32."""
    x, y, z, qw, qx, qy, qz, vx, vy, vz, p, q, r = numbers
    nan21 = [math.nan] * 21
    msg = mavlink.MAVLink_odometry_message(
        t_us, frame_id, child_frame_id, x, y, z, [qw, qx, qy, qz], vx, vy, vz, p, q, r, nan21, nan21, *tail
    )
    return bytes(msg.pack(mav))


def _pymavlink(data: bytes):
    p = mavlink.MAVLink(None)
    p.robust_parsing = True
    (m,) = p.parse_buffer(data)
    return m


def _state_of(tracker: StateTracker, msg) -> tuple:
    ok = tracker.handle(msg, 1.0)
    if not ok:
        return (False,)
    out = [tracker.t_us]
    for a in (tracker.x, tracker.x_local, tracker.v, tracker.R.ravel(), tracker.omega):
        out.append([(v, math.copysign(1.0, v)) for v in a.tolist()])  # signed zeros apart
    return (True, *out)


def _numbers():
    for k, R in enumerate(attitude_grid(150, seed=8)):
        q = frames.q_ned_frd_from_R_enu_flu(R) * RNG.choice((-1.0, 1.0)) * RNG.uniform(0.6, 1.4)
        pos, vel, rates = (RNG.normal(size=3) * 10 ** RNG.uniform(-3, 4) for _ in range(3))
        numbers = [*pos, *q, *vel, *rates]
        if k % 5 == 0:  # an odd value somewhere
            numbers[int(RNG.integers(0, 13))] = ODD[k // 5 % len(ODD)]
        if k % 7 == 0:
            numbers = [0.0] * 3 + [1.0, 0.0, 0.0, 0.0] + [0.0] * 6  # level at the origin, still
        yield k, [float(np.float32(v)) for v in numbers]


def test_the_state_from_the_payload_is_the_state_from_the_message():
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    origin = np.array([0.5, -1.25, 0.0])
    n_ok = 0
    for k, numbers in _numbers():
        frame_id, child = FRAMES[k % len(FRAMES)], FRAMES[(k // 5) % len(FRAMES)]
        data = _frame(mav, numbers, frame_id, child, 1_000_000 + 4000 * k, tail=(k % 3, k % 7, -(k % 2)))
        fast_msg = decode_frame(mavlink.MAVLink(None), data)
        assert type(fast_msg) is ReceivedOdometry
        slow_msg = _pymavlink(data)
        fast, slow = StateTracker(), StateTracker()
        fast.set_origin(origin)
        slow.set_origin(origin)
        a, b = _state_of(fast, fast_msg), _state_of(slow, slow_msg)
        assert a == b, (k, numbers, frame_id, child)
        n_ok += a[0]
        assert fast_msg.x == slow_msg.x or math.isnan(slow_msg.x)  # and its fields read as pymavlink's
    assert 40 < n_ok < 150  # both answers, many times each


def test_a_short_payload_reads_its_trimmed_zeros():
    """An ODOMETRY whose covariances and tail are zero: MAVLink 2 trims the payload to its numbers."""
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    nums = [1.0, 2.0, -3.0, 1.0, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0]
    msg = mavlink.MAVLink_odometry_message(
        42, mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_BODY_FRD, *nums[:3], nums[3:7], *nums[7:], [0.0] * 21,
        [0.0] * 21, 0, 0, 0,
    )  # fmt: skip
    data = bytes(msg.pack(mav))
    assert len(data) < 12 + 233  # trimmed on the wire
    fast_msg = decode_frame(mavlink.MAVLink(None), data)
    assert type(fast_msg) is ReceivedOdometry and len(fast_msg.wire) == 233
    a, b = StateTracker(), StateTracker()
    assert _state_of(a, fast_msg) == _state_of(b, _pymavlink(data))
    assert a.t_us == 42 and np.allclose(a.v, [0.0, 0.5, 0.0], atol=1e-15)  # forward, north: ENU's y


def test_wire_offsets_are_odometrys():
    cls = mavlink.MAVLink_odometry_message
    fmt = cls.unpacker.format
    assert fmt.startswith("<Q") and struct.calcsize(fmt) == 233
    order = cls.ordered_fieldnames
    assert order[:2] == ["time_usec", "x"] and order[13:15] == ["frame_id", "child_frame_id"]
    assert frames.ODOM_WIRE_FLOATS == 8
    assert frames.ODOM_WIRE_FRAME_ID == struct.calcsize("<Q13f42f") == 228
    assert frames.ODOM_WIRE_CHILD_FRAME_ID == 229


def test_a_field_read_or_set_counts_over_the_payload():
    """Once a field of the decoded message is read or set, the tracker reads the fields (a set
    one included), as it does pymavlink's message."""
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    nums = [1.0, 2.0, -3.0, 1.0, 0.0, 0.0, 0.0, 0.5, 0.25, 0.0, 0.1, 0.0, 0.0]
    data = _frame(mav, nums, mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_BODY_FRD, 7000)
    for change in ("read", "set x", "set frame_id"):
        fast_msg, slow_msg = decode_frame(mavlink.MAVLink(None), data), _pymavlink(data)
        for m in (fast_msg, slow_msg):
            if change == "read":
                assert m.y == 2.0
            elif change == "set x":
                m.x = 40.0
            else:
                m.frame_id = mavlink.MAV_FRAME_BODY_FRD  # not a local frame: refused
        a, b = _state_of(StateTracker(), fast_msg), _state_of(StateTracker(), slow_msg)
        assert a == b, change
        assert a[0] is (change != "set frame_id")
        if change == "set x":
            assert a[1] == 7000 and a[2][1][0] == 40.0  # x north 40 m: ENU y


def test_the_daemons_link_reads_no_field_before_the_tracker():
    """decode_frame's message reaches the tracker through the daemon's link and its peer checks
    with no field read: the payload's way is the one taken in flight."""
    from offboard_vtol.link.dialect import parse_datagram
    from offboard_vtol.link.peers import PeerFilter

    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    data = _frame(mav, [0.0] * 3 + [1.0, 0.0, 0.0, 0.0] + [0.0] * 6, mavlink.MAV_FRAME_LOCAL_NED, 0, 1)
    (m,) = parse_datagram(mavlink.MAVLink(None), data, {})
    assert type(m) is ReceivedOdometry
    m.sender = ("127.0.0.1", 14540)  # what the UDP endpoint adds
    bytes(m.get_msgbuf())  # what it hands the tlog
    peers = PeerFilter(target_system=1)
    peers.target_system = 1  # pinned (by the autopilot's heartbeat)
    assert peers.accept(m) and m.get_type() == "ODOMETRY"
    assert not set(m.fieldnames) & set(vars(m))  # still only the payload
