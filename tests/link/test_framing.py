"""The compiled MAVLink 2 framing (``link.framing.frame_v2``) writes pymavlink's frame to the byte
(pymavlink's own ``_pack``, not the dialect's faster one): every message id of the dialect with its
CRC extra and payloads of its length, random or ending in zeros; payloads all zeros; sequence
numbers, ids and message ids at their ends."""

import numpy as np
import pytest

from offboard_vtol.link import dialect
from offboard_vtol.link.dialect import mavlink, plain_v2
from offboard_vtol.link.framing import V2_OVERHEAD, frame_v2

RNG = np.random.default_rng(11)


def _pymavlink_frame(payload: bytes, seq: int, sysid: int, compid: int, msgid: int, crc_extra: int) -> bytes:
    """pymavlink's own packing of ``payload`` (its ``MAVLink_message._pack``, kept by the dialect)."""
    mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    mav.seq = seq
    msg = mavlink.MAVLink_message(msgid, "ANY")
    return bytes(dialect._pymavlink_pack(msg, mav, crc_extra, payload))


def _framed(payload: bytes, seq: int, sysid: int, compid: int, msgid: int, crc_extra: int) -> bytes:
    buf = np.frombuffer(bytearray(payload), dtype=np.uint8)
    out = np.full(len(payload) + V2_OVERHEAD, 0xAA, dtype=np.uint8)  # not zeros: every byte written
    n = frame_v2(buf, len(payload), seq, sysid, compid, msgid, crc_extra, out)
    return out[:n].tobytes()


def test_every_message_of_the_dialect_frames_as_pymavlink_frames_it():
    """Each message's id and CRC extra, payloads of its full length, random and ending in zeros."""
    for msgid, cls in sorted(mavlink.mavlink_map.items()):
        size = cls.unpacker.size
        for zeros in (0, 1, size // 2, size - 1, size):
            payload = RNG.integers(1, 256, size=size).astype(np.uint8)
            payload[size - zeros :] = 0
            seq, sysid, compid = (int(v) for v in RNG.integers(0, 256, size=3))
            args = (payload.tobytes(), seq, sysid, compid, msgid, cls.crc_extra)
            assert _framed(*args) == _pymavlink_frame(*args), (cls.msgname, zeros)


@pytest.mark.parametrize("length", [1, 2, 9, 60, 233, 255])
def test_payload_edges(length):
    for payload in (
        bytes(length),
        bytes([7]) + bytes(length - 1),
        RNG.integers(0, 256, size=length).astype(np.uint8).tobytes(),
    ):
        for seq, sysid, compid, msgid, extra in ((0, 0, 0, 0, 0), (255, 255, 255, 2**24 - 1, 255), (17, 1, 1, 331, 91)):
            assert _framed(payload, seq, sysid, compid, msgid, extra) == _pymavlink_frame(
                payload, seq, sysid, compid, msgid, extra
            )


def test_plain_v2_is_false_when_signing():
    from offboard_vtol.link.signing import Signing

    mav = mavlink.MAVLink(None)
    assert plain_v2(mav)
    Signing(bytes(32)).attach(mav)
    assert not plain_v2(mav)


@pytest.mark.parametrize("msgid", [mavlink.MAVLINK_MSG_ID_ODOMETRY, mavlink.MAVLINK_MSG_ID_SET_ATTITUDE_TARGET, 0, 30])
def test_plain_payload_reads_what_plain_frame_payload_reads_and_refuses_what_it_refuses(msgid):
    """``framing.plain_payload`` (the compiled readers' first step) against ``dialect.plain_frame_payload``:
    the same payload, trimmed zeros put back, for frames of random and zero-ending payloads; nothing
    for a bad CRC, a signed or truncated frame, one byte more, two frames, another message id."""
    from offboard_vtol.link.framing import plain_payload

    cls = mavlink.mavlink_map[msgid]
    size = cls.unpacker.size
    parser = mavlink.MAVLink(None)
    for k in range(40):
        payload = bytearray(RNG.integers(0, 256, size, dtype=np.uint8).tobytes())
        if k % 3 == 0:
            payload[size // 2 :] = bytes(size - size // 2)  # trimmed on the wire
        frame = _pymavlink_frame(bytes(payload), k, 1, 1, msgid, cls.crc_extra)
        want = dialect.plain_frame_payload(parser, frame, msgid)
        assert want is not None and plain_payload(frame, msgid, cls.crc_extra, size).tobytes() == want
        bad_crc = frame[:-1] + bytes([frame[-1] ^ 0x40])
        signed = frame[:2] + b"\x01" + frame[3:]
        other = (msgid + 1) % 256
        for bad in (bad_crc, signed, frame[:-1], frame + b"\x00", frame + frame, frame[:9], b""):
            assert plain_payload(bad, msgid, cls.crc_extra, size).size == 0
            assert dialect.plain_frame_payload(parser, bad, msgid) is None
        assert plain_payload(frame, other, cls.crc_extra, size).size == 0
