"""The daemon's common cycle (``app/cycle.py``, ``Session.take``): a state sample's datagram to its
setpoint in one compiled call, the same as the message's way to the bit.

- The kernel against the message's way (``decode_frame``, ``StateTracker.handle``,
  ``Controller.update``, ``px4_attitude_packed``) over a grid of attitudes with antipodal
  quaternions, both vehicles and planners, rates and lead on and off, trimmed payloads, several
  steps in a row: the same state, the same controller buffer, the same frame.
- Every datagram it must refuse changes nothing: another message, bad CRC, signed, wrong length,
  another system or component, a frame other than a local one, a state that is not finite, a
  repeated, older or huge time.
- Flights in lockstep both ways: the same CSV and summary, with the cycle answering every sample;
  the options it does not cover go the message's way.
- The UDP link offers datagrams to ``take`` from the pinned peer only, unsigned only, and counts
  and records a taken one as the frame it parsed, before the answer take sends.
"""

import dataclasses
import filecmp
import math
import socket

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from offboard_vtol import Controller
from offboard_vtol.app import cycle
from offboard_vtol.app.options import FlyOptions
from offboard_vtol.config import load_scenario
from offboard_vtol.link import setpoints
from offboard_vtol.link.dialect import SAT_SIZE, decode_frame, mavlink
from offboard_vtol.link.signing import Signing
from offboard_vtol.link.state import StateTracker
from offboard_vtol.link.udp import UdpEndpoint
from offboard_vtol.vehicle import RotorGeometry, px4_thrust_scale
from sim_bridge.lockstep import Lockstep, LoopbackLink, fly
from tests.conftest import CONFIGS, attitude_grid

SCEN = {"A": CONFIGS / "scenarios" / "paper_sim_a.yaml", "B": CONFIGS / "scenarios" / "paper_sim_b.yaml"}
SYS, COMP = 8, 1
WALL = {"wall_s", "steps_per_s", "trajectory_wall_s", "cycle_latency_median_us", "cycle_latency_p99_us"}


def _odometry(t_us, x, q_wxyz, v, w, frame_id=mavlink.MAV_FRAME_LOCAL_NED, child=mavlink.MAV_FRAME_BODY_FRD, seq=0):
    mav = mavlink.MAVLink(None, srcSystem=SYS, srcComponent=COMP)
    mav.seq = seq
    nan21 = [math.nan] * 21
    msg = mavlink.MAVLink_odometry_message(t_us, frame_id, child, *x, list(q_wxyz), *v, *w, nan21, nan21, 0, 0, 0)
    return bytes(msg.pack(mav))


def _controllers(key):
    sc = load_scenario(SCEN[key])

    def mk():
        return Controller(sc.vehicle, sc.gains, sc.build_trajectory(sc.fly.offset), planner=sc.planner, g=sc.g)

    return sc, mk(), mk(), px4_thrust_scale(RotorGeometry(sc.vehicle.rotors))


def _message_way(c, tracker, data, t_last, t0, N, coplanar, rates, lead, seq=0):
    """What Session.handle and on_state do with the datagram (the reference)."""
    p = mavlink.MAVLink(None)
    p.robust_parsing = True
    msg = decode_frame(p, data)
    if msg is None or msg.get_srcSystem() != SYS or msg.get_srcComponent() != COMP:
        return None
    if not tracker.handle(msg, 0.0) or tracker.t_us <= t_last:
        return None
    dt = min((tracker.t_us - t_last) * 1e-6, 0.1)
    o = c.update((tracker.t_us - t0) * 1e-6, tracker.x, tracker.v, tracker.R, tracker.omega, dt)
    if not o.valid:
        return "invalid"
    sp = setpoints.px4_attitude_packed(tracker.t_us, SYS, o.R_p, o.omega_p, o.f_c, N, coplanar, rates, 1.0, lead)
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=191)
    mav.seq = seq
    return sp.message().pack(mav)  # pymavlink's own packing of the message


def _cycle(c, data, t_last, t0, N, coplanar, rates, lead, seq=0):
    """The cycle's answer: the frame it wrote, which must be what its numbers and payload pack to."""
    payload = np.empty(SAT_SIZE, np.uint8)
    frame = np.full(cycle.FRAME_SIZE, 7, np.uint8)
    mask = setpoints.px4_attitude_mask(coplanar, rates)
    r = cycle.odometry_cycle(
        data, SYS, COMP, np.zeros(3), t_last, t0, c._W, c._tp, c._code, N, 1.0, coplanar, rates,
        np.zeros(3) if lead is None else lead, lead is not None, SYS, mask, payload, seq, 1, 191, frame,
    )  # fmt: skip
    status, t_us, s, reason, ms, numbers, ok, n = r
    if status < 0:
        assert n == 0 and (frame == 7).all()
        return status, None, None
    if status == cycle.TAKEN_INVALID:
        assert n == 0 and (frame == 7).all()
        return status, s, "invalid"
    sp = setpoints.packed_attitude_target(ms, SYS, mask, coplanar, numbers, payload if ok else None)
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=191)
    mav.seq = seq
    packed = sp.pack(mav)
    assert ok and frame[:n].tobytes() == packed  # the frame take sends is the one the link would pack
    return status, s, packed


def _quats():
    for R in attitude_grid(24, seed=3):
        q = Rotation.from_matrix(R).as_quat()  # x, y, z, w
        yield [q[3], q[0], q[1], q[2]]
        yield [-q[3], -q[0], -q[1], -q[2]]  # the antipode: the same attitude


@pytest.mark.parametrize("key", ["A", "B"])
@pytest.mark.parametrize("rates, lead", [(True, None), (False, None), (True, np.array([0.02, 0.03, 0.0]))])
def test_the_cycle_is_the_message_way_to_the_bit(key, rates, lead):
    sc, c1, c2, N = _controllers(key)
    coplanar = sc.vehicle.coplanar
    tracker = StateTracker()
    rng = np.random.default_rng(11)
    t_us, t0 = 5_000_000, 4_000_000
    for k, q in enumerate(_quats()):
        t_last = t_us
        t_us += 4000 if k % 7 else 4000 + int(rng.integers(1, 200_000))  # now and then a gap beyond dt's cap
        x = rng.normal(0, 2, 3).tolist()
        v = [0.0, -0.0, 0.0] if k % 5 == 0 else rng.normal(0, 1, 3).tolist()  # trimmed and signed zeros too
        w = rng.normal(0, 0.5, 3).tolist()
        data = _odometry(t_us, x, q, v, w, frame_id=(mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_LOCAL_FRD)[k % 2])
        seq = (37 * k) % 256
        ref = _message_way(c1, tracker, data, t_last, t0, N, coplanar, rates, lead, seq)
        status, s, frame = _cycle(c2, data, t_last, t0, N, coplanar, rates, lead, seq)
        assert status >= 0 and ref is not None
        assert frame == ref, k
        kept = np.concatenate([tracker.x_local, tracker.x, tracker.v, tracker.R.ravel(), tracker.omega])
        assert s.tobytes() == kept.tobytes()
        assert c1._W.tobytes() == c2._W.tobytes(), k  # the planner, the integral, the output: the same bits


def _refusals(good: bytes):
    """Datagrams the cycle must leave alone, each named."""
    bad_crc = bytearray(good)
    bad_crc[-1] ^= 1
    signed = bytearray(good)
    signed[2] = 1
    q, x, v, w = [1.0, 0.0, 0.0, 0.0], [0.1, 0.2, -1.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
    hb = mavlink.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3).pack(mavlink.MAVLink(None, srcSystem=SYS))
    other_sys = mavlink.MAVLink(None, srcSystem=SYS + 1, srcComponent=COMP)
    other_comp = mavlink.MAVLink(None, srcSystem=SYS, srcComponent=COMP + 1)
    nan21 = [math.nan] * 21
    m = mavlink.MAVLink_odometry_message(5_004_000, 1, 12, *x, q, *v, *w, nan21, nan21, 0, 0, 0)
    return {
        "empty": b"",
        "header only": good[:10],
        "truncated": good[:-3],
        "one byte more": good + b"\x00",
        "two frames": good + good,
        "bad CRC": bytes(bad_crc),
        "signed": bytes(signed),
        "another message": bytes(hb),
        "another system": bytes(m.pack(other_sys)),
        "another component": bytes(m.pack(other_comp)),
        "global frame": _odometry(5_004_000, x, q, v, w, frame_id=mavlink.MAV_FRAME_GLOBAL),
        "body frame": _odometry(5_004_000, x, q, v, w, frame_id=mavlink.MAV_FRAME_BODY_FRD),
        "NaN position": _odometry(5_004_000, [math.nan, 0, 0], q, v, w),
        "infinite rate": _odometry(5_004_000, x, q, v, [0, math.inf, 0]),
        "quaternion near zero": _odometry(5_004_000, x, [0.3, 0.0, 0.0, 0.0], v, w),
        "the same time": _odometry(5_000_000, x, q, v, w),
        "older": _odometry(4_999_000, x, q, v, w),
        "beyond 2^62 us": _odometry(1 << 62, x, q, v, w),
    }


@pytest.mark.parametrize("key", ["A", "B"])
def test_what_the_cycle_refuses_it_leaves_as_it_was(key):
    sc, c1, c2, N = _controllers(key)
    good = _odometry(5_004_000, [0.1, 0.2, -1.0], [1.0, 0.0, 0.0, 0.0], [0.0] * 3, [0.0] * 3)
    assert _cycle(c2, good, 5_000_000, 0, N, sc.vehicle.coplanar, True, None)[0] == cycle.TAKEN  # it takes this one
    for name, data in _refusals(good).items():
        W = c2._W.copy()
        payload = np.full(SAT_SIZE, 7, np.uint8)
        frame = np.full(cycle.FRAME_SIZE, 7, np.uint8)
        r = cycle.odometry_cycle(
            data, SYS, COMP, np.zeros(3), 5_000_000, 0, c2._W, c2._tp, c2._code, N, 1.0, sc.vehicle.coplanar,
            True, np.zeros(3), False, SYS, 0, payload, 0, 1, 191, frame,
        )  # fmt: skip
        assert r[0] < 0 and r[-1] == 0, name
        assert c2._W.tobytes() == W.tobytes(), name
        assert (payload == 7).all() and (frame == 7).all(), name


def test_what_the_first_look_refuses_the_cycle_refuses_too():
    """``cycle.could_be_odometry`` (take's first test, in Python) refuses only datagrams the kernel
    refuses as not plain: the named refusals, other messages, MAVLink 1 frames, every prefix of a
    good frame; and lets the good one through."""
    sc, _c1, c2, N = _controllers("B")
    good = _odometry(5_004_000, [0.1, 0.2, -1.0], [1.0, 0.0, 0.0, 0.0], [0.0] * 3, [0.0] * 3)
    assert cycle.could_be_odometry(good)
    v1 = mavlink.MAVLink(None, srcSystem=SYS, srcComponent=COMP)
    v1.WIRE_PROTOCOL_VERSION = "1.0"
    others = {
        "timesync": mavlink.MAVLink_timesync_message(0, 5).pack(mavlink.MAVLink(None, srcSystem=SYS)),
        "extended sys state": mavlink.MAVLink_extended_sys_state_message(0, 2).pack(mavlink.MAVLink(None)),
        "heartbeat, MAVLink 1": mavlink.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3).pack(v1, force_mavlink1=True),
        **{f"prefix {k}": good[:k] for k in range(len(good))},
        **_refusals(good),
    }
    refused = 0
    for name, data in others.items():
        if cycle.could_be_odometry(data):
            continue
        refused += 1
        payload, frame = np.empty(SAT_SIZE, np.uint8), np.empty(cycle.FRAME_SIZE, np.uint8)
        r = cycle.odometry_cycle(
            bytes(data), SYS, COMP, np.zeros(3), 5_000_000, 0, c2._W, c2._tp, c2._code, N, 1.0,
            sc.vehicle.coplanar, True, np.zeros(3), False, SYS, 0, payload, 0, 1, 191, frame,
        )  # fmt: skip
        assert r[0] == cycle.NOT_PLAIN, name
    assert refused >= 16


def _strip(summary):
    s = {k: v for k, v in summary.items() if k not in WALL}
    measured = {k: v for k, v in s["verdict"]["measured"].items() if k != "latency_p99_ms"}
    s["verdict"] = dict(s["verdict"], measured=measured)
    return s


@pytest.mark.parametrize("key", ["A", "B"])
def test_a_flight_both_ways_leaves_the_same_files(key, tmp_path, monkeypatch):
    sc = load_scenario(SCEN[key])
    flights = {}
    whole = []  # the frames the cycle framed and the link sent as they were
    send_frame = LoopbackLink.send_frame
    monkeypatch.setattr(LoopbackLink, "send_frame", lambda self, buf: whole.append(buf) or send_frame(self, buf))
    for fast in (True, False):
        out = tmp_path / str(fast)
        ls = Lockstep(sc.vehicle, keep_rx=True)
        r = fly(sc, ls, FlyOptions(connect="lockstep", duration=6.0, fast_cycle=fast), out_dir=out)
        assert r.summary is not None and r.summary["status"] == "completed", r.output[-1500:]
        flights[fast] = r, [(t, bytes(m.get_msgbuf())) for t, m in ls.autopilot_rx]
    (fast, fast_rx), (slow, slow_rx) = flights[True], flights[False]
    assert fast.session.taken == fast.session.steps > 1000  # every sample the law answered, the cycle did
    assert slow.session.taken == 0
    assert _strip(fast.summary) == _strip(slow.summary)
    assert filecmp.cmp(tmp_path / "True" / "timeseries.csv", tmp_path / "False" / "timeseries.csv", shallow=False)

    # what the autopilot received: the same messages at the same times (within one instant the cycle's
    # setpoint may leave before a command the phase script starts after it), and every frame the cycle
    # framed is the one pymavlink packs of its message, sequence number and CRC included
    def content(rx):
        return sorted((t, f[7:10], f[10:-2]) for t, f in rx)

    assert len(fast_rx) > 1000 and content(fast_rx) == content(slow_rx)
    # all but the setpoints held behind a heartbeat (1 Hz) or a command, which go packed by the link
    assert fast.session.taken - 30 <= len(whole) < fast.session.taken
    for _, f in fast_rx:
        msg = decode_frame(mavlink.MAVLink(None), f)
        assert msg is not None
        mav = mavlink.MAVLink(None, srcSystem=f[5], srcComponent=f[6])
        mav.seq = f[4]
        assert bytes(msg.pack(mav)) == f


@pytest.mark.parametrize(
    "change", [{"estimate_hover_thrust": True}, {"mode": "position"}, {"compensate_latency": True}]
)
def test_options_beyond_the_state_sample_go_the_message_way(change):
    sc = load_scenario(SCEN["B"])
    r = fly(sc, Lockstep(sc.vehicle), dataclasses.replace(FlyOptions(connect="lockstep", duration=2.0), **change))
    assert r.summary is not None and r.summary["status"] == "completed", r.output[-1500:]
    assert r.session.taken == 0 and r.session.steps > 100


def _udp_pair():
    ep = UdpEndpoint(("127.0.0.1", 0), None, recorder=None)
    peer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    peer.bind(("127.0.0.1", 0))
    return ep, peer, ep.sock.getsockname()


def test_the_udp_link_offers_the_pinned_peers_unsigned_datagrams_and_records_what_is_taken():
    ep, peer, addr = _udp_pair()
    stranger = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    recorded, offered = [], []
    ep.recorder = lambda buf, t=None: recorded.append(bytes(buf))
    answer = [True]
    ep.take = lambda data: offered.append(data) or answer[0]
    frame = _odometry(5_004_000, [0.1, 0.2, -1.0], [1.0, 0.0, 0.0, 0.0], [0.0] * 3, [0.0] * 3)
    try:
        peer.sendto(frame, addr)
        msg = ep.recv(1.0)  # not pinned yet: parsed, never offered
        assert msg is not None and msg.get_type() == "ODOMETRY" and offered == []
        ep.pin(peer.getsockname())
        n0 = ep._parser.total_packets_received
        peer.sendto(frame, addr)
        assert ep.recv(1.0) is None and offered == [frame]  # taken whole: nothing to hand out
        assert ep._parser.total_packets_received == n0 + 1
        stranger.sendto(frame, addr)
        assert ep.recv(0.2) is None and len(offered) == 1 and ep.counters["foreign_address"] == 1
        answer[0] = False
        peer.sendto(frame, addr)
        msg = ep.recv(1.0)  # refused: the message's way
        assert msg is not None and msg.get_type() == "ODOMETRY" and len(offered) == 2
        ep.record_received()
        assert recorded == [frame, frame, frame]  # the first, the taken and the refused one
        # an answer sent from take: the datagram recorded first, then the answer, both once
        hb = mavlink.MAVLink_heartbeat_message(18, 8, 0, 0, 4, 3)
        ep.take = lambda data: ep.send(hb) or True
        recorded.clear()
        peer.sendto(frame, addr)
        assert ep.recv(1.0) is None
        answer_frame, _ = peer.recvfrom(1024)
        ep.record_received()
        assert recorded == [frame, answer_frame] and ep._parser.total_packets_received == n0 + 3
        ep.take = lambda data: offered.append(data) or answer[0]
        ep.enable_signing(Signing(bytes(range(32))))
        answer[0] = True
        peer.sendto(frame, addr)
        assert ep.recv(0.2) is None and len(offered) == 2  # a signed link never offers (unsigned: dropped)
    finally:
        ep.close()
        peer.close()
        stranger.close()


def test_a_frame_sent_whole_is_what_send_sends_on_the_wire_and_in_the_record():
    """``UdpEndpoint.send_frame`` (take's setpoint, framed in the cycle with the link's next number)
    against ``send`` of the same message: the same datagram, the same record, the number advanced,
    a taken datagram recorded before its answer."""
    ep, peer, addr = _udp_pair()
    recorded = []
    ep.recorder = lambda buf, t=None: recorded.append(bytes(buf))
    sp = setpoints.px4_attitude_packed(5_004_000, 1, np.eye(3), np.zeros(3), np.array([1.0, 0.5, 20.0]),
                                       np.array([10.0, 10.0, 60.0]), False)  # fmt: skip
    odo = _odometry(5_004_000, [0.1, 0.2, -1.0], [1.0, 0.0, 0.0, 0.0], [0.0] * 3, [0.0] * 3)
    try:
        peer.sendto(b"\x00", addr)
        ep.recv(1.0)  # garbage: dropped, but the listener now answers this peer
        ep.pin(peer.getsockname())
        for way in ("send", "send_frame", "send", "send_frame"):
            seq = ep.mav.seq
            peer.sendto(odo, addr)
            recorded.clear()

            def take(data, way=way):
                if way == "send":
                    ep.send(sp)
                else:
                    mav = mavlink.MAVLink(None, srcSystem=ep.mav.srcSystem, srcComponent=ep.mav.srcComponent)
                    mav.seq = ep.mav.seq
                    ep.send_frame(bytes(sp.pack(mav)))
                return True

            ep.take = take
            assert ep.recv(1.0) is None
            wire, _ = peer.recvfrom(1024)
            ep.record_received()
            assert ep.mav.seq == (seq + 1) % 256, way
            assert wire[4] == seq and recorded == [odo, wire], way
            msg = decode_frame(mavlink.MAVLink(None), wire)
            assert (
                msg is not None
                and msg.get_type() == "SET_ATTITUDE_TARGET"
                and list(msg.thrust_body) == pytest.approx(list(sp.thrust_body), abs=1e-6)
            )
    finally:
        ep.close()
        peer.close()
