"""dialect's short ways give what pymavlink gives: decode_frame (a datagram of one plain frame) its
parser's message, the packing of unsigned MAVLink 2 frames its bytes."""

from __future__ import annotations

import copy
import random
import struct

import pytest

from offboard_vtol.link import dialect
from offboard_vtol.link.dialect import decode_frame, mavlink, parse_datagram

COUNTERS = ("bad_frame", "bad_crc", "unknown_msg", "truncated")


def _parser():
    p = mavlink.MAVLink(None)
    p.robust_parsing = True
    return p


def _frame(msgtype, payload: bytes, seq=7, sysid=3, compid=1, compat=0) -> bytes:
    """A MAVLink 2 frame of ``payload`` (trailing zeros trimmed, as senders do) with its CRC."""
    while len(payload) > 1 and payload[-1] == 0:
        payload = payload[:-1]
    mid = msgtype.id
    head = struct.pack("<BBBBBBBHB", 0xFD, len(payload), 0, compat, seq, sysid, compid, mid & 0xFFFF, mid >> 16)
    crc = mavlink.x25crc(head[1:] + payload)
    crc.accumulate(bytes([msgtype.crc_extra]))
    return head + payload + struct.pack("<H", crc.crc)


def _slow(data: bytes) -> list:
    return _parser().parse_buffer(data) or []


def _same(a, b) -> None:
    # ODOMETRY: the lazy subclass, holding the whole payload (zeros restored) for the state tracker
    if type(a) is dialect.ReceivedOdometry:
        assert type(b) is mavlink.MAVLink_odometry_message
        body = bytes(b.get_msgbuf()[10:-2])
        assert a.wire == body + bytes(type(b).unpacker.size - len(body))
    else:
        assert type(a) is type(b)
    assert a.get_msgbuf() == b.get_msgbuf() and a.get_payload() == b.get_payload()
    assert a.get_crc() == b.get_crc() and a.get_signed() == b.get_signed()
    assert vars(a.get_header()) == vars(b.get_header())
    # the fields bit for bit (NaNs included): through their repr
    assert {k: repr(getattr(a, k)) for k in a.get_fieldnames()} == {k: repr(getattr(b, k)) for k in b.get_fieldnames()}
    wire = {"wire", "_raw"} if type(a) is dialect.ReceivedOdometry else set()  # its payload, besides the fields
    assert sorted(set(vars(a)) - wire) == sorted(vars(b))


@pytest.mark.parametrize("seed,fastcrc", [(1, True), (2, True), (3, False)])
def test_every_message_of_the_dialect_decodes_as_pymavlink_does(seed, fastcrc, monkeypatch):
    if not fastcrc:  # the CRC as pymavlink computes it without fastcrc
        monkeypatch.setattr(dialect, "_mcrf4xx", None)
    rng = random.Random(seed)
    for _, msgtype in sorted(mavlink.mavlink_map.items()):
        for _ in range(3):
            size = msgtype.unpacker.size
            payload = bytes(rng.randrange(256) for _ in range(rng.choice([size, max(1, size // 2)])))
            data = _frame(msgtype, payload, seq=rng.randrange(256), compat=rng.choice([0, 1]))
            slow = _slow(data)
            fast = decode_frame(_parser(), data)
            if len(slow) != 1 or slow[0].get_type() == "BAD_DATA":
                assert fast is None, msgtype.msgname
                continue
            assert fast is not None, msgtype.msgname
            _same(fast, slow[0])


def test_the_hot_messages_as_packed_by_pymavlink():
    tx = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    msgs = [
        mavlink.MAVLink_odometry_message(
            123456789, 1, 12, 1.5, -2.25, -3.0, [0.9, 0.1, -0.2, 0.3], 0.5, 0.0, -0.1, 0.01, -0.02, 0.03,
            [float("nan")] * 21, [float("nan")] * 21, 0, 3, 100,
        ),
        mavlink.MAVLink_set_attitude_target_message(1000, 1, 1, 35, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.2, 0.0,
                                                    (0.1, -0.2, -0.6)),
        mavlink.MAVLink_heartbeat_message(2, 12, 157, 393216, 4, 3),
        mavlink.MAVLink_statustext_message(4, b"Offboard setpoint rejected", 0, 0),
        mavlink.MAVLink_command_ack_message(511, 0, 0, 0, 255, 191),
    ]  # fmt: skip
    for msg in msgs:
        data = bytes(msg.pack(tx))
        fast = decode_frame(_parser(), data)
        assert fast is not None
        _same(fast, _slow(data)[0])


def test_anything_else_goes_the_long_way_and_is_counted():
    tx = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    good = bytes(mavlink.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3).pack(tx))
    bad_crc = good[:-1] + bytes([good[-1] ^ 0xFF])
    unknown = _frame(type("X", (), {"id": 60000, "crc_extra": 0}), b"\x01\x02")
    two = good + good
    cases = {
        bad_crc: "bad_crc",
        unknown: "unknown_msg",
        good[:-3]: "truncated",
        b"\x00\x01garbage": "bad_frame",
    }
    for data, counter in cases.items():
        assert decode_frame(_parser(), data) is None
        c = dict.fromkeys(COUNTERS, 0)
        assert parse_datagram(_parser(), data, c) == []
        assert c[counter] >= 1, (data, c)
    assert decode_frame(_parser(), two) is None  # two frames: pymavlink's parser splits them
    assert [m.get_type() for m in parse_datagram(_parser(), two, dict.fromkeys(COUNTERS, 0))] == ["HEARTBEAT"] * 2


def test_not_with_signing_or_a_partial_frame_buffered():
    tx = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    data = bytes(mavlink.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3).pack(tx))
    p = _parser()
    p.signing.secret_key = bytes(32)
    assert decode_frame(p, data) is None
    p = _parser()
    p.parse_char(data[:5])
    assert decode_frame(p, data) is None


@pytest.mark.parametrize("fastcrc", [True, False])
def test_packing_gives_pymavlink_s_bytes_and_state(fastcrc, monkeypatch):
    if not fastcrc:  # the CRC as pymavlink computes it without fastcrc
        monkeypatch.setattr(dialect, "_mcrf4xx", None)
    rng = random.Random(3)
    tx = mavlink.MAVLink(None, srcSystem=42, srcComponent=191)
    for _, msgtype in sorted(mavlink.mavlink_map.items()):
        size = msgtype.unpacker.size
        for payload in (bytes(rng.randrange(256) for _ in range(size)), bytes(size), bytes(size - 1) + b"\x05"):
            msgs = _slow(_frame(msgtype, payload))
            if len(msgs) != 1 or msgs[0].get_type() == "BAD_DATA":
                continue
            ours, theirs = msgs[0], copy.deepcopy(msgs[0])
            tx.seq = rng.randrange(256)
            a = ours.pack(tx)
            b = dialect._pymavlink_pack(theirs, tx, theirs.crc_extra, _payload_of(theirs))
            assert a == b, msgtype.msgname
            assert ours.get_msgbuf() == theirs.get_msgbuf() and ours.get_payload() == theirs.get_payload()
            assert ours.get_crc() == theirs.get_crc() and vars(ours.get_header()) == vars(theirs.get_header())


def _payload_of(msg) -> bytes:
    """The untrimmed payload the message's own ``pack`` hands to ``_pack``."""
    seen = {}

    def grab(self, mav, crc_extra, payload, force_mavlink1=False):
        seen["payload"] = payload
        return b""

    cls = type(msg)
    cls._pack = grab
    try:
        own = dialect._pymavlink_odometry_pack if cls is mavlink.MAVLink_odometry_message else cls.pack
        own(msg, mavlink.MAVLink(None))
    finally:
        del cls._pack
    return seen["payload"]


def test_signed_frames_are_pymavlink_s_own():
    tx = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    tx.signing.secret_key = bytes(range(32))
    tx.signing.sign_outgoing = True
    tx.signing.link_id, tx.signing.timestamp = 0, 1000
    buf = mavlink.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3).pack(tx)
    assert buf[2] & mavlink.MAVLINK_IFLAG_SIGNED and len(buf) == 12 + 9 + 13


def test_the_fast_packing_is_installed_over_this_pymavlink():
    # GIVEN the pymavlink this project runs on THEN its _pack has the signature the fast path replaces
    assert mavlink.MAVLink_message._pack is dialect._pack
    assert mavlink.MAVLink_odometry_message.pack is dialect._odometry_pack


def test_odometry_packs_as_pymavlink_packs_it():
    """ODOMETRY's own pack: pymavlink's bytes for every field value kind (NaN covariances, signed
    zeros, extremes), and pymavlink's errors: MAVLink 1 (no room for its id) and arrays of the wrong
    length."""
    rng = random.Random(9)
    M = mavlink.MAVLink_odometry_message
    nan21 = (float("nan"),) * 21
    for k in range(300):
        f = [rng.choice((0.0, -0.0, 1e-40, 3.4e38, rng.uniform(-1e3, 1e3))) for _ in range(13)]
        cov = nan21 if k % 2 else tuple(rng.uniform(-1, 1) for _ in range(21))
        args = (rng.randrange(2**64), rng.randrange(256), rng.randrange(256), *f[:3], f[3:7], *f[7:13], cov, list(cov))
        tail = (rng.randrange(256), rng.randrange(256), rng.randrange(-128, 128))
        a, b = M(*args, *tail), M(*args, *tail)
        tx_a = mavlink.MAVLink(None, srcSystem=3, srcComponent=1)
        tx_b = mavlink.MAVLink(None, srcSystem=3, srcComponent=1)
        tx_a.seq = tx_b.seq = k % 256
        assert a.pack(tx_a) == dialect._pymavlink_odometry_pack(b, tx_b)
        assert a.get_msgbuf() == b.get_msgbuf() and vars(a.get_header()) == vars(b.get_header())
        for pack in (M.pack, dialect._pymavlink_odometry_pack):
            with pytest.raises(struct.error):  # id 331 does not fit MAVLink 1
                pack(a, tx_a, force_mavlink1=True)
    bad = M(1, 1, 8, 0.0, 0.0, 0.0, [1.0, 0.0, 0.0], 0, 0, 0, 0, 0, 0, nan21, nan21, 0, 0, 0)
    with pytest.raises(IndexError):
        bad.pack(mavlink.MAVLink(None))


def test_set_attitude_target_payload_layout_is_where_pymavlink_packs_each_field():
    """dialect.SAT_*: the offsets the daemon's packing and the simulator's reading share, checked
    against pymavlink's own packing of a message whose every field is a different number."""
    d = dialect
    msg = d.MAVLink_set_attitude_target_message(
        123456, 7, 9, 0b10100101, [0.5, -0.25, 0.125, 2.0], 3.0, 4.0, 5.0, 0.75, (0.1, -0.2, 0.3)
    )
    mav = mavlink.MAVLink(None)
    frame = bytes(msg.pack(mav))
    p = frame[10:-2] + bytes(d.SAT_SIZE - (len(frame) - 12))
    assert len(p) == d.SAT_SIZE == 51
    f32 = lambda o: struct.unpack_from("<f", p, o)[0]
    assert struct.unpack_from("<I", p, d.SAT_TIME)[0] == 123456
    assert [f32(d.SAT_Q + 4 * i) for i in range(4)] == [0.5, -0.25, 0.125, 2.0]
    assert (f32(d.SAT_ROLL_RATE), f32(d.SAT_PITCH_RATE), f32(d.SAT_YAW_RATE), f32(d.SAT_THRUST)) == (3, 4, 5, 0.75)
    assert d.SAT_ROLL_RATE == d.SAT_Q + 16 and d.SAT_THRUST == d.SAT_Q + 28  # one run of eight float32
    assert (p[d.SAT_TARGET_SYSTEM], p[d.SAT_TARGET_COMPONENT], p[d.SAT_TYPE_MASK]) == (7, 9, 0b10100101)
    as_float32 = [struct.unpack("<f", struct.pack("<f", v))[0] for v in (0.1, -0.2, 0.3)]
    assert [f32(d.SAT_THRUST_BODY + 4 * i) for i in range(3)] == as_float32
