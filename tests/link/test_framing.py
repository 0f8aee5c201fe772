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
