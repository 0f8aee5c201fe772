"""MAVLink 2 framing in compiled code: a payload into one whole unsigned frame.

:func:`frame_v2` writes what :func:`offboard_vtol.link.dialect.pack_frame` sends for an unsigned
MAVLink 2 message: the 10-byte header, the payload without its trailing zeros (at least one byte
kept), and the CRC-16/MCRF4XX of the header's last nine bytes, the payload and the message's CRC
extra. A numba kernel that builds a message's payload can frame it in the same call (the
simulator's 250 Hz ODOMETRY: ``sim_bridge.autopilot.telemetry.packed_odometry``), without a
pymavlink message object on the way. Signed and MAVLink 1 frames are not written here
(:func:`offboard_vtol.link.dialect.plain_v2` says when this framing is the one to use).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..law.jit import JIT

__all__ = ["frame_v2", "frame_crc", "plain_payload", "V2_OVERHEAD"]

V2_OVERHEAD = 12  # the header (10 bytes) and the CRC (2) of an unsigned MAVLink 2 frame
_STX_V2 = 0xFD


@njit(**JIT)
def _crc_byte(crc: int, b: int) -> int:
    """One byte into CRC-16/MCRF4XX (pymavlink's ``x25crc.accumulate``)."""
    tmp = (b ^ (crc & 0xFF)) & 0xFF
    tmp = (tmp ^ (tmp << 4)) & 0xFF
    return ((crc >> 8) ^ (tmp << 8) ^ (tmp << 3) ^ (tmp >> 4)) & 0xFFFF


@njit(**JIT)
def frame_v2(payload, n_payload: int, seq: int, sysid: int, compid: int, msgid: int, crc_extra: int, out) -> int:
    """The first ``n_payload`` bytes of ``payload`` (uint8) framed into ``out`` (uint8, at least
    ``n_payload + V2_OVERHEAD`` long) as an unsigned MAVLink 2 frame with sequence number ``seq``,
    from ``sysid``/``compid``, of message ``msgid`` with CRC extra ``crc_extra``; the frame's length."""
    n = n_payload
    while n > 1 and payload[n - 1] == 0:  # MAVLink 2 trims trailing zeros, keeps one byte
        n -= 1
    out[0] = _STX_V2
    out[1] = n
    out[2] = 0  # incompat_flags: unsigned
    out[3] = 0  # compat_flags
    out[4] = seq & 0xFF
    out[5] = sysid & 0xFF
    out[6] = compid & 0xFF
    out[7] = msgid & 0xFF
    out[8] = (msgid >> 8) & 0xFF
    out[9] = (msgid >> 16) & 0xFF
    crc = 0xFFFF
    for i in range(1, 10):
        crc = _crc_byte(crc, out[i])
    for i in range(n):
        b = payload[i]
        out[10 + i] = b
        crc = _crc_byte(crc, b)
    crc = _crc_byte(crc, crc_extra)
    out[10 + n] = crc & 0xFF
    out[11 + n] = crc >> 8
    return n + V2_OVERHEAD


@njit(**JIT)
def frame_crc(frame, n: int, crc_extra: int) -> int:
    """The CRC-16/MCRF4XX a MAVLink 2 frame of ``n`` bytes (uint8 or bytes, unsigned) must end with:
    of its header's last nine bytes, its payload, and its message's CRC extra (what :func:`frame_v2`
    writes; pymavlink's ``x25crc`` of the same bytes)."""
    crc = 0xFFFF
    for i in range(1, n - 2):
        crc = _crc_byte(crc, frame[i])
    return _crc_byte(crc, crc_extra)


@njit(**JIT)
def plain_payload(data, msgid: int, crc_extra: int, size: int):
    """The payload of ``data`` (bytes or uint8) as ``size`` bytes (uint8; MAVLink 2's trimmed zeros
    put back, bytes beyond ``size`` not read) when it is one whole unsigned MAVLink 2 frame of message
    ``msgid`` with a good CRC (``dialect._plain_frame_id``'s checks of a frame); else an empty array.
    What the compiled readers of one datagram start with (the daemon's cycle, the simulated PX4's
    setpoint)."""
    n = len(data)
    if (
        n < V2_OVERHEAD
        or data[0] != _STX_V2
        or data[2] != 0  # incompat_flags: signed (or invalid) frames go the long way
        or n != data[1] + V2_OVERHEAD
        or (data[7] | (data[8] << 8) | (data[9] << 16)) != msgid
        or (data[n - 2] | (data[n - 1] << 8)) != frame_crc(data, n, crc_extra)
    ):
        return np.empty(0, np.uint8)
    p = np.zeros(size, np.uint8)
    for i in range(min(n - V2_OVERHEAD, size)):
        p[i] = data[10 + i]
    return p
