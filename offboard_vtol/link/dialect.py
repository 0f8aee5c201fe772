"""The project's MAVLink: MAVLink 2, the ``common`` dialect, and two messages pymavlink lacks.

Every module that speaks MAVLink imports it from here (``from offboard_vtol.link.dialect
import mavlink``); only ``offboard_vtol.link`` and ``sim_bridge.net`` import pymavlink
itself. Importing this module

* sets ``MAVLINK20=1`` before pymavlink's ``mavutil`` is loaded, so every connection
  speaks MAVLink 2 (``mavutil`` reads the variable once, at import);
* replaces ``SET_ATTITUDE_TARGET`` (#82) with a class that carries its MAVLink 2
  extension ``thrust_body[3]`` ("3D thrust setpoint in the body NED frame, normalized
  to -1..1", common.xml). pymavlink 2.4.x generates #82 without it; the CRC extra
  (49) is the same, since extensions do not enter it, so frames stay compatible both
  ways: a peer without the extension reads the first 39 bytes;
* adds ``PROTOCOL_VERSION`` (#300), answered to MAV_CMD_REQUEST_MESSAGE as PX4 does, and
  the type_mask bit ``ATTITUDE_TARGET_TYPEMASK_THRUST_BODY_SET`` (32).

The encode/send methods of ``MAVLink`` gain a ``thrust_body`` argument, and the
``common`` dialect's ``mavlink_map`` decodes both messages in every parser of the process.
"""

from __future__ import annotations

import inspect
import logging
import operator
import os
import re
import struct

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink

__all__ = [
    "mavlink",
    "mavutil",
    "MAVLink_set_attitude_target_message",
    "MAVLink_protocol_version_message",
    "MAVLINK_MSG_ID_PROTOCOL_VERSION",
    "TYPEMASK_BODY_RATES_IGNORE",
    "MAV_RESULT_NAMES",
    "drop_reason",
    "decode_frame",
    "parse_datagram",
    "pack_frame",
    "plain_v2",
    "plain_frame_payload",
    "count_frame",
    "ReceivedOdometry",
    "SAT_TIME",
    "SAT_Q",
    "SAT_ROLL_RATE",
    "SAT_PITCH_RATE",
    "SAT_YAW_RATE",
    "SAT_THRUST",
    "SAT_TARGET_SYSTEM",
    "SAT_TARGET_COMPONENT",
    "SAT_TYPE_MASK",
    "SAT_THRUST_BODY",
    "SAT_SIZE",
]

MAVLINK_MSG_ID_PROTOCOL_VERSION = 300


class MAVLink_set_attitude_target_message(mavlink.MAVLink_message):
    """SET_ATTITUDE_TARGET with ``thrust_body`` (FRD, normalised)."""

    id = mavlink.MAVLINK_MSG_ID_SET_ATTITUDE_TARGET
    msgname = "SET_ATTITUDE_TARGET"
    fieldnames = [
        "time_boot_ms",
        "target_system",
        "target_component",
        "type_mask",
        "q",
        "body_roll_rate",
        "body_pitch_rate",
        "body_yaw_rate",
        "thrust",
        "thrust_body",
    ]
    ordered_fieldnames = [
        "time_boot_ms",
        "q",
        "body_roll_rate",
        "body_pitch_rate",
        "body_yaw_rate",
        "thrust",
        "target_system",
        "target_component",
        "type_mask",
        "thrust_body",
    ]
    fieldtypes = ["uint32_t", "uint8_t", "uint8_t", "uint8_t", "float", "float", "float", "float", "float", "float"]
    fielddisplays_by_name = {"type_mask": "bitmask"}
    fieldenums_by_name = {"type_mask": "ATTITUDE_TARGET_TYPEMASK"}
    fieldunits_by_name = {
        "time_boot_ms": "ms",
        "body_roll_rate": "rad/s",
        "body_pitch_rate": "rad/s",
        "body_yaw_rate": "rad/s",
    }
    native_format = bytearray(b"<IfffffBBBf")
    orders = [0, 6, 7, 8, 1, 2, 3, 4, 5, 9]
    lengths = [1, 4, 1, 1, 1, 1, 1, 1, 1, 3]
    array_lengths = [0, 4, 0, 0, 0, 0, 0, 0, 0, 3]
    crc_extra = 49
    unpacker = struct.Struct("<I4fffffBBB3f")
    instance_field = None
    instance_offset = -1

    def __init__(
        self,
        time_boot_ms,
        target_system,
        target_component,
        type_mask,
        q,
        body_roll_rate,
        body_pitch_rate,
        body_yaw_rate,
        thrust,
        thrust_body=(0.0, 0.0, 0.0),
    ):
        mavlink.MAVLink_message.__init__(self, self.id, self.msgname)
        self._fieldnames = self.fieldnames
        self._instance_field = self.instance_field
        self._instance_offset = self.instance_offset
        self.time_boot_ms = time_boot_ms
        self.target_system = target_system
        self.target_component = target_component
        self.type_mask = type_mask
        self.q = q
        self.body_roll_rate = body_roll_rate
        self.body_pitch_rate = body_pitch_rate
        self.body_yaw_rate = body_yaw_rate
        self.thrust = thrust
        self.thrust_body = thrust_body

    def pack(self, mav, force_mavlink1: bool = False) -> bytes:
        q, tb = self.q, self.thrust_body
        return self._pack(
            mav,
            self.crc_extra,
            self.unpacker.pack(
                self.time_boot_ms,
                q[0],
                q[1],
                q[2],
                q[3],
                self.body_roll_rate,
                self.body_pitch_rate,
                self.body_yaw_rate,
                self.thrust,
                self.target_system,
                self.target_component,
                self.type_mask,
                tb[0],
                tb[1],
                tb[2],
            ),
            force_mavlink1=force_mavlink1,
        )


def _offsets(fmt: str) -> list[int]:
    """The byte offset of each item of a little-endian ``struct`` format without padding."""
    items = re.findall(r"(\d*)([a-zA-Z])", fmt.lstrip("<"))
    out, o = [], 0
    for count, code in items:
        for _ in range(int(count or 1)):
            out.append(o)
            o += struct.calcsize("<" + code)
    return out


# SET_ATTITUDE_TARGET's payload as MAVLink 2 packs it (its fields by size): the byte offsets of
# time_boot_ms (uint32), q (4 float32), the body roll, pitch and yaw rates, thrust (float32),
# target system, component, type_mask (uint8), thrust_body (3 float32, an extension), and its size;
# from the message's own format, which its packing and the simulator's reading share
_SAT_AT = _offsets(MAVLink_set_attitude_target_message.unpacker.format)
SAT_TIME, SAT_Q, SAT_ROLL_RATE, SAT_PITCH_RATE, SAT_YAW_RATE, SAT_THRUST = (_SAT_AT[i] for i in (0, 1, 5, 6, 7, 8))
SAT_TARGET_SYSTEM, SAT_TARGET_COMPONENT, SAT_TYPE_MASK, SAT_THRUST_BODY = (_SAT_AT[i] for i in (9, 10, 11, 12))
SAT_SIZE = MAVLink_set_attitude_target_message.unpacker.size


class MAVLink_protocol_version_message(mavlink.MAVLink_message):
    """PROTOCOL_VERSION (#300): version, min_version, max_version (100 x major + minor), hashes."""

    id = MAVLINK_MSG_ID_PROTOCOL_VERSION
    msgname = "PROTOCOL_VERSION"
    fieldnames = ["version", "min_version", "max_version", "spec_version_hash", "library_version_hash"]
    ordered_fieldnames = fieldnames
    fieldtypes = ["uint16_t", "uint16_t", "uint16_t", "uint8_t", "uint8_t"]
    fielddisplays_by_name: dict[str, str] = {}
    fieldenums_by_name: dict[str, str] = {}
    fieldunits_by_name: dict[str, str] = {}
    native_format = bytearray(b"<HHHBB")
    orders = [0, 1, 2, 3, 4]
    lengths = [1, 1, 1, 8, 8]
    array_lengths = [0, 0, 0, 8, 8]
    crc_extra = 217
    unpacker = struct.Struct("<HHH8B8B")
    instance_field = None
    instance_offset = -1

    def __init__(self, version, min_version, max_version, spec_version_hash, library_version_hash):
        mavlink.MAVLink_message.__init__(self, self.id, self.msgname)
        self._fieldnames = self.fieldnames
        self._instance_field = self.instance_field
        self._instance_offset = self.instance_offset
        self.version = version
        self.min_version = min_version
        self.max_version = max_version
        self.spec_version_hash = spec_version_hash
        self.library_version_hash = library_version_hash

    def pack(self, mav, force_mavlink1: bool = False) -> bytes:
        return self._pack(
            mav,
            self.crc_extra,
            self.unpacker.pack(
                self.version,
                self.min_version,
                self.max_version,
                *bytes(self.spec_version_hash),
                *bytes(self.library_version_hash),
            ),
            force_mavlink1=force_mavlink1,
        )


mavlink.mavlink_map[MAVLink_set_attitude_target_message.id] = MAVLink_set_attitude_target_message
mavlink.mavlink_map[MAVLINK_MSG_ID_PROTOCOL_VERSION] = MAVLink_protocol_version_message
mavlink.MAVLink_set_attitude_target_message = MAVLink_set_attitude_target_message
mavlink.MAVLink_protocol_version_message = MAVLink_protocol_version_message
mavlink.MAVLINK_MSG_ID_PROTOCOL_VERSION = MAVLINK_MSG_ID_PROTOCOL_VERSION


def _set_attitude_target_encode(
    self,
    time_boot_ms,
    target_system,
    target_component,
    type_mask,
    q,
    body_roll_rate,
    body_pitch_rate,
    body_yaw_rate,
    thrust,
    thrust_body=(0.0, 0.0, 0.0),
):
    return MAVLink_set_attitude_target_message(
        time_boot_ms,
        target_system,
        target_component,
        type_mask,
        q,
        body_roll_rate,
        body_pitch_rate,
        body_yaw_rate,
        thrust,
        thrust_body,
    )


def _set_attitude_target_send(
    self,
    time_boot_ms,
    target_system,
    target_component,
    type_mask,
    q,
    body_roll_rate,
    body_pitch_rate,
    body_yaw_rate,
    thrust,
    thrust_body=(0.0, 0.0, 0.0),
    force_mavlink1=False,
):
    return self.send(
        _set_attitude_target_encode(
            self,
            time_boot_ms,
            target_system,
            target_component,
            type_mask,
            q,
            body_roll_rate,
            body_pitch_rate,
            body_yaw_rate,
            thrust,
            thrust_body,
        ),
        force_mavlink1=force_mavlink1,
    )


mavlink.MAVLink.set_attitude_target_encode = _set_attitude_target_encode
mavlink.MAVLink.set_attitude_target_send = _set_attitude_target_send

# common.xml's "Use 3D body thrust setpoint instead of throttle", which pymavlink 2.4.x lacks
if not hasattr(mavlink, "ATTITUDE_TARGET_TYPEMASK_THRUST_BODY_SET"):
    mavlink.ATTITUDE_TARGET_TYPEMASK_THRUST_BODY_SET = 32
    mavlink.enums["ATTITUDE_TARGET_TYPEMASK"][32] = mavlink.EnumEntry(
        "ATTITUDE_TARGET_TYPEMASK_THRUST_BODY_SET", "Use 3D body thrust setpoint instead of throttle"
    )

TYPEMASK_BODY_RATES_IGNORE = (
    mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
    | mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
    | mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE
)
"""The three body-rate bits of SET_ATTITUDE_TARGET's type_mask (7)."""

MAV_RESULT_NAMES = {k: e.name for k, e in mavlink.enums["MAV_RESULT"].items()}


_pymavlink_pack = mavlink.MAVLink_message._pack
_mcrf4xx = getattr(mavlink, "mcrf4xx", None)  # fastcrc's, as pymavlink's x25crc uses it when installed
_WIRE_V2 = float(mavlink.WIRE_PROTOCOL_VERSION) == 2.0
_V2_HEADER = struct.Struct("<BBBBBBBHB")


def _frame_crc(frame: bytes, extra: bytes) -> int:
    """MAVLink's CRC (CRC-16/MCRF4XX) of a frame's header and payload and its message's CRC extra:
    one fastcrc call when fastcrc is installed, else pymavlink's ``x25crc``."""
    if _mcrf4xx is not None:
        return _mcrf4xx(frame + extra, 0xFFFF)
    x25 = mavlink.x25crc(frame)
    x25.accumulate(extra)
    return x25.crc


_CRC = struct.Struct("<H")
_EXTRA = [bytes((i,)) for i in range(256)]  # a CRC extra as the byte the CRC goes on over
_MARKER_V2 = mavlink.PROTOCOL_MARKER_V2


def plain_v2(mav) -> bool:
    """``mav`` packs unsigned MAVLink 2 frames (the ones :func:`_pack` and
    :func:`offboard_vtol.link.framing.frame_v2` write); else pymavlink's own packing is the one."""
    return _WIRE_V2 and not mav.signing.sign_outgoing


def _pack(self, mav, crc_extra: int, payload: bytes, force_mavlink1: bool = False) -> bytes:
    """pymavlink's ``MAVLink_message._pack`` for an unsigned MAVLink 2 frame in fewer steps: the
    same bytes and the same state left on the message (header, payload, CRC, buffer). Signed
    and MAVLink 1 frames are pymavlink's own."""
    if force_mavlink1 or not plain_v2(mav):
        return _pymavlink_pack(self, mav, crc_extra, payload, force_mavlink1)
    body = payload.rstrip(b"\x00") or payload[:1]  # MAVLink 2 trims trailing zeros, keeps one byte
    msgid = self._header.msgId
    seq, sysid, compid, n = mav.seq, mav.srcSystem, mav.srcComponent, len(body)
    head = _V2_HEADER.pack(_MARKER_V2, n, 0, 0, seq, sysid, compid, msgid & 0xFFFF, msgid >> 16)
    crc = _frame_crc(head[1:] + body, _EXTRA[crc_extra])
    frame = head + body + _CRC.pack(crc)
    self._payload, self._crc, self._msgbuf = body, crc, bytearray(frame)
    self._header = mavlink.MAVLink_header(msgid, 0, 0, n, seq, sysid, compid)
    return frame


# installed only over the signature it was checked against (tests/link/test_dialect_fast.py); another
# pymavlink keeps its own packing
if list(inspect.signature(_pymavlink_pack).parameters) == ["self", "mav", "crc_extra", "payload", "force_mavlink1"]:
    mavlink.MAVLink_message._pack = _pack

_pymavlink_odometry_pack = mavlink.MAVLink_odometry_message.pack


def _odometry_pack(self, mav, force_mavlink1: bool = False) -> bytes:
    """ODOMETRY (the simulator's 250 Hz state sample) packed with its arrays unpacked in one step
    each; pymavlink's own indexes their 46 elements one by one. The same payload; arrays of other
    lengths go to pymavlink's."""
    q, pc, vc = self.q, self.pose_covariance, self.velocity_covariance
    if len(q) != 4 or len(pc) != 21 or len(vc) != 21:
        return _pymavlink_odometry_pack(self, mav, force_mavlink1)
    payload = self.unpacker.pack(
        self.time_usec, self.x, self.y, self.z, *q, self.vx, self.vy, self.vz,
        self.rollspeed, self.pitchspeed, self.yawspeed, *pc, *vc,
        self.frame_id, self.child_frame_id, self.reset_counter, self.estimator_type, self.quality,
    )  # fmt: skip
    return self._pack(mav, self.crc_extra, payload, force_mavlink1=force_mavlink1)


if mavlink.MAVLink_odometry_message.ordered_fieldnames == [
    "time_usec", "x", "y", "z", "q", "vx", "vy", "vz", "rollspeed", "pitchspeed", "yawspeed",
    "pose_covariance", "velocity_covariance", "frame_id", "child_frame_id", "reset_counter",
    "estimator_type", "quality",
]:  # fmt: skip
    mavlink.MAVLink_odometry_message.pack = _odometry_pack


def drop_reason(msg) -> str | None:
    """None for a message to act on; else the counter its drop belongs to: ``unknown_msg`` (an id
    outside the dialect, whose CRC could not be checked), ``bad_crc``, ``bad_frame``, or ``""`` for a
    frame without a good signature (counted by the link's :class:`~offboard_vtol.link.signing.Signing`)."""
    if isinstance(msg, mavlink.MAVLink_unknown):
        return "unknown_msg"
    if msg.get_type() != "BAD_DATA":
        return None
    reason = getattr(msg, "reason", "") or ""
    if reason == "Invalid signature":
        return ""
    return "bad_crc" if "CRC" in reason else "unknown_msg" if "unknown" in reason else "bad_frame"


_V2_OVERHEAD = 12  # MAVLink 2 header (10 bytes) and CRC (2), unsigned
_plans: dict[int, tuple] = {}  # message id -> (class, CRC extra as bytes, unpacker, fields, arrays, text)


def _plan(msgid: int) -> tuple | None:
    """How pymavlink's ``MAVLink.decode`` turns a payload of message ``msgid`` into the arguments
    of its class (the same field order, arrays as lists), worked out once per id: ``fields`` picks
    them from the unpacked tuple in one call (an item, or a slice for an array), ``arrays`` are the
    arguments that are arrays (tuples there, made lists), ``has_text`` says there are char arrays
    (one bytes item each, trimmed of their zeros)."""
    plan = _plans.get(msgid)
    if plan is None:
        msgtype = mavlink.mavlink_map.get(msgid)
        if msgtype is None:
            return None
        len_map, order_map = msgtype.lengths, msgtype.orders
        picks = []
        for o in order_map:
            tip, count = sum(len_map[:o]), len_map[o]  # (first item, count)
            picks.append(tip if count == 1 else slice(tip, tip + count))
        arrays = tuple(i for i, pick in enumerate(picks) if isinstance(pick, slice))
        fields = operator.itemgetter(*picks) if len(picks) > 1 else (lambda t, _p=picks[0]: (t[_p],))
        has_text = "s" in msgtype.unpacker.format  # char arrays: bytes to trim of their zeros
        plan = (msgtype, bytes([msgtype.crc_extra]), msgtype.unpacker, fields, arrays, has_text)
        _plans[msgid] = plan
    return plan


class ReceivedOdometry(mavlink.MAVLink_odometry_message):
    """An ODOMETRY :func:`decode_frame` decoded (the daemon's 250 Hz state sample) holding its
    payload as it came, zeros restored (``wire``, 233 bytes): the daemon's state tracker reads its
    numbers from there in one compiled call (``frames.odometry_state_of_payload``). Its fields are
    unpacked when first read, the values pymavlink's decoding gives (arrays as lists). Setting a
    field sets ``wire`` to None: from then on the fields are what counts (the tracker reads them)."""

    def __init__(self, wire: bytes):
        mavlink.MAVLink_message.__init__(self, self.id, self.msgname)
        self._fieldnames = self.fieldnames
        self._instance_field = self.instance_field
        self._instance_offset = self.instance_offset
        self._raw = self.wire = wire

    def _unpack(self) -> None:
        plan = _plan(self.id)
        assert plan is not None
        _, _, unpacker, fields, arrays, _ = plan
        args = list(fields(unpacker.unpack(self._raw)))
        for i in arrays:
            args[i] = list(args[i])
        d = self.__dict__
        for field, value in zip(self.fieldnames, args):  # the class's argument order
            d.setdefault(field, value)  # a field set before keeps its value


def _lazy_field(name: str) -> property:
    """A field of :class:`ReceivedOdometry`: unpacked on the first read, kept in the instance's dict."""

    def get(self):
        d = self.__dict__
        if name not in d:
            self._unpack()
        return d[name]

    def set_(self, value) -> None:
        self.__dict__[name] = value
        self.wire = None  # the payload no longer says what the message holds

    return property(get, set_)


for _field in ReceivedOdometry.fieldnames:
    setattr(ReceivedOdometry, _field, _lazy_field(_field))


_ODOMETRY_ID = mavlink.MAVLINK_MSG_ID_ODOMETRY


def decode_frame(parser, data) -> mavlink.MAVLink_message | None:
    """``data`` decoded exactly as ``parser`` (a robust pymavlink ``MAVLink``) would decode it, when
    it is one whole unsigned MAVLink 2 frame of a message the dialect knows, with a good CRC, and
    ``parser`` has no signing and nothing buffered: the common datagram, without pymavlink's
    byte-by-byte framing. None for anything else, which then goes through pymavlink's parser (so
    bad CRCs, unknown ids, signed, truncated and malformed frames are judged and counted there)."""
    msgid = _plain_frame_id(parser, data)
    if msgid < 0:
        return None
    plan = _plans[msgid]
    n = len(data)
    msgtype, extra, unpacker, fields, arrays, has_text = plan
    crc = data[n - 2] | (data[n - 1] << 8)
    msgbuf = bytearray(data)
    csize = unpacker.size
    try:
        if msgid == _ODOMETRY_ID:  # the state sample: its numbers read from the payload when needed
            body = bytes(data[10 : n - 2])
            m = ReceivedOdometry(body[:csize] if len(body) >= csize else body + bytes(csize - len(body)))
        else:
            if n - _V2_OVERHEAD >= csize:  # the whole payload (or more: what we do not know is not read)
                t = unpacker.unpack_from(msgbuf, 10)
            else:  # MAVLink 2 trims trailing zeros
                t = unpacker.unpack(msgbuf[10 : n - 2] + bytes(csize - (n - _V2_OVERHEAD)))
            args = list(fields(t))
            for i in arrays:
                args[i] = list(args[i])
            if has_text:
                for i, a in enumerate(args):
                    if isinstance(a, bytes):
                        args[i] = a.rstrip(b"\x00")
            m = msgtype(*args)
    except Exception:  # pymavlink's parser says what is wrong with it
        return None
    m._signed = False
    m._msgbuf = msgbuf
    m._payload = msgbuf[6 : n - 2]  # as pymavlink's decode keeps it
    m._crc = crc
    m._header = mavlink.MAVLink_header(msgid, 0, data[3], data[1], data[4], data[5], data[6])
    count_frame(parser, n)
    return m


def _plain_frame_id(parser, data) -> int:
    """The message id of ``data`` when it is one whole unsigned MAVLink 2 frame of a message the
    dialect knows, with a good CRC, and ``parser`` has no signing and nothing buffered; else -1."""
    n = len(data)
    if (
        n < _V2_OVERHEAD
        or data[0] != mavlink.PROTOCOL_MARKER_V2
        or data[2] != 0  # incompat_flags: signed (or invalid) frames go the long way
        or n != data[1] + _V2_OVERHEAD
        or parser.signing.secret_key is not None
        or len(parser.buf) != parser.buf_index
    ):
        return -1
    msgid = data[7] | (data[8] << 8) | (data[9] << 16)
    plan = _plan(msgid)
    if plan is None:
        return -1
    crc = data[n - 2] | (data[n - 1] << 8)
    if crc != _frame_crc(bytes(data[1 : n - 2]), plan[1]) and not mavlink.MAVLINK_IGNORE_CRC:
        return -1
    return msgid


def count_frame(parser, n: int) -> None:
    """``parser``'s state and counts after it decoded a whole frame of ``n`` bytes (as pymavlink's own)."""
    parser.total_packets_received += 1
    parser.total_bytes_received += n
    parser.expected_length = mavlink.HEADER_LEN_V2 + 2  # the parser's state after a frame
    parser.have_prefix_error = False


def takes_plain(parser) -> bool:
    """Could ``parser`` decode a datagram of one plain frame without its own framing (no signing,
    CRCs checked): a consumer may then take such a datagram whole (``Endpoint.take``)."""
    return parser.signing.secret_key is None and not mavlink.MAVLINK_IGNORE_CRC


def took_frame(parser, n: int) -> None:
    """``parser``'s state and counts after :func:`parse_datagram` decoded a datagram of one plain
    frame of ``n`` bytes: what a link leaves when a consumer took such a datagram whole."""
    parser.buf, parser.buf_index = bytearray(), 0
    count_frame(parser, n)


def plain_frame_payload(parser, data, msgid: int) -> bytes | None:
    """The payload of ``data``, the whole of it (MAVLink 2's trimmed zeros put back), when
    :func:`decode_frame` would decode ``data`` as one message ``msgid``; else None. Nothing is
    counted (:func:`count_frame` does it, once the payload is used)."""
    if len(data) < 10 or data[7] != (msgid & 0xFF) or _plain_frame_id(parser, data) != msgid:
        return None
    size = _plans[msgid][2].size
    body = bytes(data[10 : len(data) - 2])
    return body[:size] if len(body) >= size else body + bytes(size - len(body))


def parse_datagram(parser, data: bytes, counters: dict) -> list:
    """The messages to act on in one datagram, parsed on its own by ``parser`` (a robust
    ``MAVLink``); every drop counted in ``counters`` (``bad_frame``, ``bad_crc``, ``unknown_msg``,
    ``truncated``). Never raises. A datagram of one plain frame is decoded by :func:`decode_frame`."""
    parser.buf, parser.buf_index = bytearray(), 0
    parser.expected_length = mavlink.HEADER_LEN_V1 + 2
    m = decode_frame(parser, data)
    if m is not None:
        return [m]
    try:
        got = parser.parse_buffer(data) or []
    except Exception:  # nothing in a datagram may crash the process
        counters["bad_frame"] += 1
        return []
    out = []
    for m in got:
        why = drop_reason(m)
        if why is None:
            out.append(m)
        elif why:
            counters[why] += 1
    if parser.buf_len() > 0:
        counters["truncated"] += 1
    return out


def pack_frame(mav, msg) -> bytes | None:
    """``msg`` packed by ``mav`` (our ids, its signing) with the next sequence number; None, logged,
    for a message we built wrongly (a sender never crashes on its own bug)."""
    try:
        buf = msg.pack(mav)
    except Exception as e:
        logging.getLogger("offboard-vtol").error("cannot pack %s: %s", msg.get_type(), e)
        return None
    mav.seq = (mav.seq + 1) % 256
    return bytes(buf)
