"""Raw MAVLink logs in the ``.tlog`` format: each record an 8-byte big-endian
timestamp [us since the UNIX epoch] then the packet, as pymavlink writes and
``mavlogdump.py`` reads them.

The writer flushes at least every ``flush_s`` seconds, so a killed process loses
at most that much; :meth:`TlogWriter.close` is idempotent.
"""

from __future__ import annotations

import math
import os
import struct
import time
from pathlib import Path
from typing import BinaryIO

import numpy as np

from ..link import frames
from ..link.dialect import mavlink
from .report import LogError, ReadReport, progress

__all__ = ["TlogWriter", "read_tlog", "tlog2mcap", "msg_dict", "mavlink_schema"]

_HDR = struct.Struct(">Q")


class TlogWriter:
    def __init__(self, path, flush_s: float = 0.5):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f: BinaryIO | None = open(self.path, "wb")
        self.flush_s = flush_s
        self._last_flush = time.monotonic()
        self.records = 0

    def write(self, packet: bytes, t_unix_s: float | None = None) -> None:
        if self._f is None or not packet:
            return
        usec = int((time.time() if t_unix_s is None else t_unix_s) * 1e6) & ~3  # low bits: link id 0
        self._f.write(_HDR.pack(usec) + bytes(packet))
        self.records += 1
        now = time.monotonic()
        if now - self._last_flush >= self.flush_s:
            self._f.flush()
            self._last_flush = now

    def close(self) -> None:
        if self._f is not None:
            self._f.flush()
            self._f.close()
            self._f = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def read_tlog(path, report: ReadReport | None = None):
    """Yield ``(t_unix_s, msg)`` for every decodable record; fill ``report``.

    A record is an 8-byte big-endian timestamp [us] then one MAVLink v1 or v2 frame
    (its length from its header). A bad CRC or an unknown id drops that record only;
    a record that does not start with a MAVLink marker or ends past the end of the
    file stops the reading there.
    """
    rep = report if report is not None else ReadReport(str(path))
    try:
        f = open(path, "rb", buffering=1 << 16)  # streamed: memory stays bounded whatever the size
        n = os.fstat(f.fileno()).st_size
    except OSError as e:
        raise LogError(f"{path}: cannot read: {e.strerror or e}") from None
    mav = mavlink.MAVLink(None)
    mav.robust_parsing = True
    o = 0
    bar = progress(n, Path(path).name)
    try:
        while True:
            head = f.read(11)  # timestamp, and enough of a frame's header for its length
            if not head:
                break
            if len(head) < 9:
                rep.stopped, rep.offset = "truncated record header", o
                break
            (usec,) = struct.unpack_from(">Q", head, 0)
            magic = head[8]
            if magic == 0xFD:
                if len(head) < 11:
                    rep.stopped, rep.offset = "truncated MAVLink 2 header", o
                    break
                ln = 10 + head[9] + 2 + (13 if head[10] & 1 else 0)
            elif magic == 0xFE:
                if len(head) < 10:
                    rep.stopped, rep.offset = "truncated MAVLink 1 header", o
                    break
                ln = 6 + head[9] + 2
            else:
                rep.stopped, rep.offset = f"no MAVLink frame (byte 0x{magic:02x}): not a tlog, or corrupt", o
                break
            rest = f.read(max(0, 8 + ln - len(head)))
            frame = bytearray(head[8:] + rest)[:ln]
            if len(frame) < ln:
                rep.stopped, rep.offset = "truncated frame at the end of the file", o
                break
            if len(head) > 8 + ln:  # a short MAVLink 1 frame: the extra bytes belong to the next record
                f.seek(o + 8 + ln)
            o += 8 + ln
            bar.update(8 + ln)
            try:
                msg = mav.decode(frame)
            except Exception:
                rep.bad += 1
                continue
            rep.records += 1
            t = msg.get_type()
            rep.counts[t] = rep.counts.get(t, 0) + 1
            yield usec * 1e-6, msg
    finally:
        f.close()
        bar.close()


def msg_dict(msg) -> dict:
    d = msg.to_dict()
    d.pop("mavpackettype", None)
    for k, v in list(d.items()):
        if isinstance(v, (bytes, bytearray)):
            d[k] = v.decode(errors="replace").rstrip("\0")
        elif isinstance(v, float) and not math.isfinite(v):
            d[k] = None
        elif isinstance(v, list):
            d[k] = [None if isinstance(x, float) and not math.isfinite(x) else x for x in v]
    return d


def _json_type(t: str) -> dict:
    base = t.split("[")[0]
    j: dict
    if base in ("float", "double"):
        j = {"type": ["number", "null"]}
    elif base == "char":
        return {"type": "string"}
    else:
        j = {"type": "integer"}
    return {"type": "array", "items": j} if "[" in t else j


def mavlink_schema(msg) -> dict:
    """A JSON schema for a MAVLink message type, from pymavlink's field names and types."""
    props = {
        name: _json_type(t + (f"[{n}]" if n else ""))
        for name, t, n in zip(
            msg.fieldnames, msg.fieldtypes, [msg.array_lengths[msg.ordered_fieldnames.index(f)] for f in msg.fieldnames]
        )
    }
    props["_sysid"] = {"type": "integer"}
    props["_compid"] = {"type": "integer"}
    return {"title": f"mavlink.{msg.get_type()}", "type": "object", "properties": props}


def _publish_ns(msg, log_ns: int) -> int:
    if hasattr(msg, "time_usec") and isinstance(msg.time_usec, int) and msg.time_usec > 0:
        return msg.time_usec * 1000
    if hasattr(msg, "time_boot_ms") and isinstance(msg.time_boot_ms, int) and msg.time_boot_ms > 0:
        return msg.time_boot_ms * 1_000_000
    return log_ns


def tlog2mcap(src, dst) -> ReadReport:
    """Every message as ``/mavlink/<TYPE>`` (JSON), plus ENU ``/tf`` and ``/vehicle/pose`` per system:
    the attitude from ODOMETRY or ATTITUDE_QUATERNION (ATTITUDE's Euler angles for a system that sends
    no quaternion, as ArduPilot by default), the position from ODOMETRY or LOCAL_POSITION_NED
    (GLOBAL_POSITION_INT around its first fix for a system with no local position)."""
    from .mcapfile import McapRecorder

    rep = ReadReport(str(src))
    rec = McapRecorder(
        dst,
        source=f"vtol-log tlog2mcap {Path(src).name}",
        extra_metadata={
            "log_time": "the tlog record's time (UNIX epoch) [ns]",
            "publish_time": "the message's time_usec or time_boot_ms (autopilot boot time) when it has one, "
            "else log_time",
        },
        publish_times=True,
    )
    lpos: dict[int, np.ndarray] = {}
    quat: set[int] = set()  # systems that send a quaternion (else ATTITUDE's Euler angles are used)
    local: set[int] = set()  # systems with a local position (else GLOBAL_POSITION_INT around its first fix)
    origin: dict[int, tuple] = {}
    try:
        for t, msg in read_tlog(src, rep):
            log_ns = int(round(t * 1e9))
            name = msg.get_type()
            d = msg_dict(msg)
            d["_sysid"], d["_compid"] = msg.get_srcSystem(), msg.get_srcComponent()
            rec.write(
                f"/mavlink/{name}", f"mavlink.{name}", log_ns, d, _publish_ns(msg, log_ns), schema=mavlink_schema(msg)
            )
            sysid = msg.get_srcSystem()
            if name == "LOCAL_POSITION_NED":
                local.add(sysid)
                lpos[sysid] = frames.enu_from_ned([msg.x, msg.y, msg.z])
            elif name == "GLOBAL_POSITION_INT" and sysid not in local:
                here = (msg.lat * 1e-7, msg.lon * 1e-7, msg.alt * 1e-3)
                lpos[sysid] = frames.enu_from_geodetic(origin.setdefault(sysid, here), *here)
            elif name in ("ATTITUDE_QUATERNION", "ODOMETRY") or (name == "ATTITUDE" and sysid not in quat):
                if name == "ATTITUDE":
                    q = list(frames.quat_ned_frd_from_euler(msg.roll, msg.pitch, msg.yaw))
                else:
                    q = [msg.q1, msg.q2, msg.q3, msg.q4] if name == "ATTITUDE_QUATERNION" else list(msg.q)
                if not all(math.isfinite(a) for a in q) or np.linalg.norm(q) < 0.5:
                    continue
                if name != "ATTITUDE":
                    quat.add(sysid)
                if name == "ODOMETRY":
                    local.add(sysid)
                    lpos[sysid] = frames.enu_from_ned([msg.x, msg.y, msg.z])
                if sysid in lpos:
                    rec.vehicle(log_ns, lpos[sysid], frames.R_enu_flu_from_q_ned_frd(q))
    finally:
        rec.close()
        rep.written = rec.messages
    return rep
