"""Flight-log readers and converters: tlog, MCAP, ULog, CSV (the library behind ``vtol-log``).

Every reader keeps going as far as the file is readable and reports where and why it
stopped (:class:`ReadReport`); a converter writes what was read and returns the report,
so the command line can exit non-zero on a damaged file without losing anything.
Frames: MAVLink and ULog are NED/FRD; everything derived here is ENU/FLU
(:mod:`offboard_vtol.frames`), as Foxglove's 3D panel expects.
"""
from __future__ import annotations

import csv
import json
import math
import os
import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import frames
from .mavconn import mavutil  # noqa: F401  (MAVLINK20 set, dialect common)
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

__all__ = ["ReadReport", "LogError", "read_tlog", "read_mcap", "tlog2mcap", "tlog2csv", "mcap2csv", "ulog2mcap",
           "log_columns", "info", "kind_of"]


class LogError(Exception):
    """A file that cannot be opened or has an unknown type: one line for the user."""


@dataclass
class ReadReport:
    path: str
    records: int = 0
    bad: int = 0                       # records dropped (bad CRC, unknown id, undecodable)
    stopped: str = ""                  # why reading stopped early ("" = read to the end)
    offset: int | None = None          # byte offset where it stopped
    counts: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return not self.stopped

    def line(self) -> str:
        if self.ok:
            return f"{self.path}: read {self.records} records" + (f", dropped {self.bad} bad ones" if self.bad else "")
        return (f"{self.path}: stopped at byte {self.offset}: {self.stopped}; converted the {self.records} "
                f"records before it" + (f" (dropped {self.bad} bad ones)" if self.bad else ""))


def kind_of(path) -> str:
    p = Path(path)
    ext = p.suffix.lower()
    kinds = {".tlog": "tlog", ".mcap": "mcap", ".ulg": "ulog", ".csv": "csv"}
    if ext not in kinds:
        raise LogError(f"{p}: unknown log type {ext or '(none)'}: expected .tlog, .mcap, .ulg or .csv")
    if not p.is_file():
        raise LogError(f"{p}: no such file")
    if not os.access(p, os.R_OK):
        raise LogError(f"{p}: not readable")
    return kinds[ext]


def _progress(total: int, desc: str):
    from tqdm import tqdm

    return tqdm(total=total, unit="B", unit_scale=True, desc=desc, leave=False, disable=None if total > 8e6 else True)


# ---------------------------------------------------------------------------------- tlog
def read_tlog(path, report: ReadReport | None = None):
    """Yield ``(t_unix_s, msg)`` for every decodable record; fill ``report``.

    A record is an 8-byte big-endian timestamp [us] then one MAVLink v1 or v2 frame
    (its length from its header). A bad CRC or an unknown id drops that record only;
    a record that does not start with a MAVLink marker or ends past the end of the
    file stops the reading there.
    """
    rep = report if report is not None else ReadReport(str(path))
    try:
        data = Path(path).read_bytes()
    except OSError as e:
        raise LogError(f"{path}: cannot read: {e.strerror or e}") from None
    mav = mavlink.MAVLink(None)
    mav.robust_parsing = True
    n = len(data)
    o = 0
    bar = _progress(n, Path(path).name)
    while o < n:
        if o + 9 > n:
            rep.stopped, rep.offset = "truncated record header", o
            break
        (usec,) = struct.unpack_from(">Q", data, o)
        magic = data[o + 8]
        if magic == 0xFD:
            if o + 11 > n:
                rep.stopped, rep.offset = "truncated MAVLink 2 header", o
                break
            ln = 10 + data[o + 9] + 2 + (13 if data[o + 10] & 1 else 0)
        elif magic == 0xFE:
            ln = 6 + data[o + 9] + 2 if o + 10 <= n else 0
            if not ln:
                rep.stopped, rep.offset = "truncated MAVLink 1 header", o
                break
        else:
            rep.stopped, rep.offset = f"no MAVLink frame (byte 0x{magic:02x}): not a tlog, or corrupt", o
            break
        if o + 8 + ln > n:
            rep.stopped, rep.offset = "truncated frame at the end of the file", o
            break
        frame = bytearray(data[o + 8:o + 8 + ln])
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
    bar.close()


def _msg_dict(msg) -> dict:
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
    if base in ("float", "double"):
        j = {"type": ["number", "null"]}
    elif base == "char":
        return {"type": "string"}
    else:
        j = {"type": "integer"}
    return {"type": "array", "items": j} if "[" in t else j


def mavlink_schema(msg) -> dict:
    """A JSON schema for a MAVLink message type, from pymavlink's field names and types."""
    props = {name: _json_type(t + (f"[{n}]" if n else ""))
             for name, t, n in zip(msg.fieldnames, msg.fieldtypes,
                                   [msg.array_lengths[msg.ordered_fieldnames.index(f)] for f in msg.fieldnames])}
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
    """Every message as ``/mavlink/<TYPE>`` (JSON), plus ENU ``/tf`` and ``/vehicle/pose`` per system."""
    from .mcaplog import McapRecorder

    rep = ReadReport(str(src))
    rec = McapRecorder(dst, source=f"vtol-log tlog2mcap {Path(src).name}", extra_metadata={
        "log_time": "the tlog record's time (UNIX epoch) [ns]",
        "publish_time": "the message's time_usec or time_boot_ms (autopilot boot time) when it has one, else log_time"})
    lpos: dict[int, np.ndarray] = {}
    try:
        for t, msg in read_tlog(src, rep):
            log_ns = int(round(t * 1e9))
            name = msg.get_type()
            d = _msg_dict(msg)
            d["_sysid"], d["_compid"] = msg.get_srcSystem(), msg.get_srcComponent()
            rec.write(f"/mavlink/{name}", f"mavlink.{name}", log_ns, d, _publish_ns(msg, log_ns),
                      schema=mavlink_schema(msg))
            sysid = msg.get_srcSystem()
            if name == "LOCAL_POSITION_NED":
                lpos[sysid] = frames.enu_from_ned([msg.x, msg.y, msg.z])
            elif name in ("ATTITUDE_QUATERNION", "ODOMETRY"):
                q = [msg.q1, msg.q2, msg.q3, msg.q4] if name == "ATTITUDE_QUATERNION" else list(msg.q)
                if not all(math.isfinite(a) for a in q) or np.linalg.norm(q) < 0.5:
                    continue
                if name == "ODOMETRY":
                    lpos[sysid] = frames.enu_from_ned([msg.x, msg.y, msg.z])
                if sysid in lpos:
                    rec.vehicle(log_ns, lpos[sysid], frames.R_enu_flu_from_q_ned_frd(q))
    finally:
        rec.close()
    return rep


# ---------------------------------------------------------------------------------- MCAP
def read_mcap(path, report: ReadReport | None = None, topics=None):
    """Yield ``(topic, schema_name, log_time_ns, publish_time_ns, obj)`` of every JSON message, in file order.

    Reads the records as a stream (no summary needed), so a file cut short by a crash
    yields everything up to its last complete chunk.
    """
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    rep = report if report is not None else ReadReport(str(path))
    try:
        f = open(path, "rb")
    except OSError as e:
        raise LogError(f"{path}: cannot read: {e.strerror or e}") from None
    want = set(topics) if topics else None
    size = os.path.getsize(path)
    bar = _progress(size, Path(path).name)
    schemas: dict[int, str] = {}
    channels: dict[int, tuple] = {}
    try:
        it = iter(StreamReader(f, skip_magic=False).records)
        while True:
            try:
                r = next(it)
            except StopIteration:
                break
            except Exception as e:                   # truncated or corrupt: stop here, keep what was read
                name = type(e).__name__
                rep.stopped = f"{name}: {e}" if str(e) else name
                rep.offset = f.tell()
                break
            pos = f.tell()
            if pos > bar.n:
                bar.update(pos - bar.n)
            if isinstance(r, Schema):
                schemas[r.id] = r.name
            elif isinstance(r, Channel):
                channels[r.id] = (r.topic, r.message_encoding, r.schema_id)
            elif isinstance(r, Message):
                ch = channels.get(r.channel_id)
                if ch is None:
                    rep.bad += 1
                    continue
                topic, enc, sid = ch
                if want is not None and topic not in want:
                    continue
                if enc != "json":
                    rep.bad += 1
                    continue
                try:
                    obj = json.loads(r.data)
                except ValueError:
                    rep.bad += 1
                    continue
                rep.records += 1
                rep.counts[topic] = rep.counts.get(topic, 0) + 1
                yield topic, schemas.get(sid, ""), r.log_time, r.publish_time, obj
    finally:
        bar.close()
        f.close()


# ---------------------------------------------------------------------------------- CSV
def _flatten(obj, prefix="", out=None) -> dict:
    out = {} if out is None else out
    if isinstance(obj, dict):
        for k, v in obj.items():
            _flatten(v, f"{prefix}.{k}" if prefix else str(k), out)
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            _flatten(v, f"{prefix}_{i}", out)
    else:
        out[prefix] = obj
    return out


class _CsvSink:
    """One CSV per stream, columns from the first row of each, plus an optional merged table."""

    def __init__(self, out_dir, stem: str, merge: bool):
        self.dir = Path(out_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.stem, self.merge = stem, merge
        self.files: dict[str, tuple] = {}
        self.rows: list[tuple] = []
        self.written: list[tuple[Path, int]] = []

    def add(self, stream: str, t: float, row: dict) -> None:
        if self.merge:
            self.rows.append((t, stream, row))
            return
        ent = self.files.get(stream)
        if ent is None:
            safe = stream.strip("/").replace("/", "_") or "root"
            path = self.dir / f"{self.stem}_{safe}.csv"
            fh = open(path, "w", newline="")
            w = csv.writer(fh)
            cols = list(row)
            w.writerow(["timestamp"] + cols)
            ent = self.files[stream] = [path, fh, w, cols, 0]
        path, fh, w, cols, n = ent
        w.writerow([f"{t:.8f}"] + [_cell(row.get(c)) for c in cols])
        ent[4] += 1

    def close(self) -> list[tuple[Path, int]]:
        for path, fh, _w, _c, n in self.files.values():
            fh.close()
            self.written.append((path, n))
        if self.merge:
            cols: list[str] = []
            seen = set()
            for _t, s, row in self.rows:
                for c in row:
                    key = f"{s}.{c}"
                    if key not in seen:
                        seen.add(key)
                        cols.append(key)
            path = self.dir / f"{self.stem}_merged.csv"
            with open(path, "w", newline="") as fh:
                w = csv.writer(fh)
                w.writerow(["timestamp"] + cols)
                last: dict[str, object] = {}
                for t, s, row in self.rows:                 # forward-filled
                    for c, v in row.items():
                        last[f"{s}.{c}"] = v
                    w.writerow([f"{t:.8f}"] + [_cell(last.get(c)) for c in cols])
            self.written.append((path, len(self.rows)))
        return self.written


def _cell(v):
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    return v


def tlog2csv(src, out_dir, types=None, merge: bool = False) -> tuple[ReadReport, list]:
    rep = ReadReport(str(src))
    sink = _CsvSink(out_dir, Path(src).stem, merge)
    want = set(types) if types else None
    try:
        for t, msg in read_tlog(src, rep):
            name = msg.get_type()
            if want is not None and name not in want:
                continue
            sink.add(name, t, _flatten(_msg_dict(msg)))
    finally:
        written = sink.close()
    return rep, written


def mcap2csv(src, out_dir, topics=None, merge: bool = False) -> tuple[ReadReport, list]:
    rep = ReadReport(str(src))
    sink = _CsvSink(out_dir, Path(src).stem, merge)
    try:
        for topic, _s, log_ns, _p, obj in read_mcap(src, rep, topics=topics):
            sink.add(topic, log_ns * 1e-9, _flatten(obj))
    finally:
        written = sink.close()
    return rep, written


# ---------------------------------------------------------------------------------- ULog
def _open_ulog(path, rep: ReadReport):
    try:
        from pyulog import ULog
    except ImportError:
        raise LogError("pyulog is not installed (pip install pyulog)") from None
    try:
        return ULog(str(path))
    except Exception as e:
        rep.stopped, rep.offset = f"not a readable ULog: {type(e).__name__}: {e}", 0
        return None


def ulog2mcap(src, dst) -> ReadReport:
    """PX4's attitude, local position, setpoints and actuator outputs as ENU topics."""
    from .mcaplog import McapRecorder

    rep = ReadReport(str(src))
    ulog = _open_ulog(src, rep)
    rec = McapRecorder(dst, source=f"vtol-log ulog2mcap {Path(src).name}",
                       extra_metadata={"log_time": "the ULog timestamp (PX4 boot time) [ns]"})
    try:
        if ulog is None:
            return rep
        if ulog.dropouts:
            rep.bad += len(ulog.dropouts)
        ds = {d.name: d for d in ulog.data_list if d.multi_id == 0}
        att, lpos = ds.get("vehicle_attitude"), ds.get("vehicle_local_position")
        if att is not None:
            pos_t = lpos.data["timestamp"] if lpos is not None else None
            for i, t_us in enumerate(att.data["timestamp"]):
                q = [att.data[f"q[{k}]"][i] for k in range(4)]
                if not np.all(np.isfinite(q)) or np.linalg.norm(q) < 0.5:
                    continue
                R = frames.R_enu_flu_from_q_ned_frd(q)
                if pos_t is not None and len(pos_t):
                    j = min(max(int(np.searchsorted(pos_t, t_us)), 0), len(pos_t) - 1)
                    x = frames.enu_from_ned([lpos.data["x"][j], lpos.data["y"][j], lpos.data["z"][j]])
                else:
                    x = np.zeros(3)
                rec.vehicle(int(t_us) * 1000, x, R)
                rep.records += 1
        if lpos is not None:
            for i, t_us in enumerate(lpos.data["timestamp"]):
                p = frames.enu_from_ned([lpos.data["x"][i], lpos.data["y"][i], lpos.data["z"][i]])
                v = frames.enu_from_ned([lpos.data["vx"][i], lpos.data["vy"][i], lpos.data["vz"][i]])
                rec.write("/px4/local_position_enu", "offboard_vtol.PositionVelocity", int(t_us) * 1000,
                          {"position": [float(a) for a in p], "velocity": [float(a) for a in v]},
                          schema=_PV_SCHEMA)
                rep.records += 1
        sp = ds.get("vehicle_attitude_setpoint")
        if sp is not None:
            for i, t_us in enumerate(sp.data["timestamp"]):
                q = [sp.data[f"q_d[{k}]"][i] for k in range(4)] if "q_d[0]" in sp.data else None
                tb = [sp.data.get(f"thrust_body[{k}]", np.zeros(len(sp.data["timestamp"])))[i] for k in range(3)]
                obj = {"thrust_body_flu": [float(a) for a in frames.flu_from_frd(tb)]}
                if q is not None and np.all(np.isfinite(q)) and np.linalg.norm(q) > 0.5:
                    from .mcaplog import quat_xyzw
                    obj["q_enu_flu"] = quat_xyzw(frames.R_enu_flu_from_q_ned_frd(q))
                rec.write("/px4/attitude_setpoint", "offboard_vtol.AttitudeSetpoint", int(t_us) * 1000, obj,
                          schema=_SP_SCHEMA)
                rep.records += 1
        rs = ds.get("vehicle_rates_setpoint")
        if rs is not None:
            for i, t_us in enumerate(rs.data["timestamp"]):
                w = frames.flu_from_frd([rs.data["roll"][i], rs.data["pitch"][i], rs.data["yaw"][i]])
                rec.write("/px4/rates_setpoint", "offboard_vtol.RatesSetpoint", int(t_us) * 1000,
                          {"omega_flu": [float(a) if math.isfinite(a) else None for a in w]}, schema=_RS_SCHEMA)
                rep.records += 1
        ao = ds.get("actuator_outputs")
        if ao is not None:
            n = int(np.max(ao.data["noutputs"])) if "noutputs" in ao.data else 16
            for i, t_us in enumerate(ao.data["timestamp"]):
                rec.write("/px4/actuator_outputs", "offboard_vtol.ActuatorOutputs", int(t_us) * 1000,
                          {"output": [float(ao.data[f"output[{k}]"][i]) for k in range(n) if f"output[{k}]" in ao.data]},
                          schema=_AO_SCHEMA)
                rep.records += 1
    finally:
        rec.close()
    return rep


_PV_SCHEMA = {"title": "offboard_vtol.PositionVelocity", "type": "object",
              "properties": {"position": {"type": "array"}, "velocity": {"type": "array"}}}
_SP_SCHEMA = {"title": "offboard_vtol.AttitudeSetpoint", "type": "object",
              "properties": {"q_enu_flu": {"type": "object"}, "thrust_body_flu": {"type": "array"}}}
_RS_SCHEMA = {"title": "offboard_vtol.RatesSetpoint", "type": "object", "properties": {"omega_flu": {"type": "array"}}}
_AO_SCHEMA = {"title": "offboard_vtol.ActuatorOutputs", "type": "object", "properties": {"output": {"type": "array"}}}


# ---------------------------------------------------------------------------------- columns for plots
def _angles(R) -> tuple[float, float]:
    return (math.degrees(math.atan2(math.hypot(R[0, 2], R[1, 2]), R[2, 2])),
            math.degrees(math.atan2(R[1, 0], R[0, 0])))


def _quat_R(q):
    from .geometry import quat_wxyz_to_matrix

    return quat_wxyz_to_matrix(np.array([q["w"], q["x"], q["y"], q["z"]], dtype=float))


def log_columns(path) -> tuple[dict, ReadReport, str]:
    """Time series by the names of ``timeseries.csv`` from any log; returns ``(columns, report, note)``."""
    kind = kind_of(path)
    rep = ReadReport(str(path))
    if kind == "csv":
        try:
            Path(path).read_text()
        except UnicodeDecodeError:
            rep.stopped, rep.offset = "not a text file", 0
            return {}, rep, ""
        with open(path, newline="") as fh:
            r = csv.reader(fh)
            try:
                header = next(r)
            except StopIteration:
                rep.stopped, rep.offset = "empty file", 0
                return {}, rep, ""
            rows = []
            for row in r:
                try:
                    rows.append([float(x) if x != "" else math.nan for x in row])
                except ValueError:
                    rep.stopped, rep.offset = f"not a number in row {len(rows) + 2}", None
                    break
        a = np.array(rows) if rows else np.zeros((0, len(header)))
        rep.records = len(rows)
        if a.ndim != 2 or a.shape[1] != len(header):
            rep.stopped = "rows of unequal length"
            return {}, rep, ""
        return {h: a[:, i] for i, h in enumerate(header)}, rep, "timeseries"
    cols: dict[str, list] = {}

    def put(name, t, v):
        cols.setdefault(name, []).append((t, v))

    note = ""
    if kind == "mcap":
        for topic, _s, log_ns, _p, o in read_mcap(path, rep):
            t = log_ns * 1e-9
            if topic == "/control/internals":
                t = o.get("t", t)
                for k, key in (("e_x", "e_x"), ("f_c", "f_c"), ("omega_p", "omega_p")):
                    for i, ax in enumerate("xyz"):
                        if o.get(key) and o[key][i] is not None:
                            put(f"{k}_{ax}", t, o[key][i])
                for k in ("theta_c", "theta_n"):
                    if o.get(k) is not None:
                        put(f"{k}_deg", t, math.degrees(o[k]))
                put("t_internals", t, t)
            elif topic == "/vehicle/pose":
                p, q = o["pose"]["position"], o["pose"]["orientation"]
                th, psi = _angles(_quat_R(q))
                put("x", t, p["x"]); put("y", t, p["y"]); put("z", t, p["z"])    # noqa: E702
                put("theta_v_deg", t, th); put("psi_deg", t, psi)                 # noqa: E702
            elif topic == "/reference/pose":
                p = o["pose"]["position"]
                put("x_d", t, p["x"]); put("y_d", t, p["y"]); put("z_d", t, p["z"])  # noqa: E702
        note = "mcap"
    elif kind == "tlog":
        for t, msg in read_tlog(path, rep):
            name = msg.get_type()
            if name == "LOCAL_POSITION_NED":
                p = frames.enu_from_ned([msg.x, msg.y, msg.z])
                put("x", t, p[0]); put("y", t, p[1]); put("z", t, p[2])          # noqa: E702
            elif name == "ATTITUDE_QUATERNION":
                th, psi = _angles(frames.R_enu_flu_from_q_ned_frd([msg.q1, msg.q2, msg.q3, msg.q4]))
                put("theta_v_deg", t, th); put("psi_deg", t, psi)                 # noqa: E702
            elif name == "SET_ATTITUDE_TARGET" and not msg.type_mask & 1:
                w = frames.flu_from_frd([msg.body_roll_rate, msg.body_pitch_rate, msg.body_yaw_rate])
                put("omega_p_x", t, w[0]); put("omega_p_y", t, w[1]); put("omega_p_z", t, w[2])  # noqa: E702
        note = "tlog"
    elif kind == "ulog":
        ulog = _open_ulog(path, rep)
        if ulog is not None:
            for d in ulog.data_list:
                if d.multi_id != 0:
                    continue
                ts = d.data["timestamp"] * 1e-6
                if d.name == "vehicle_local_position":
                    for i, t in enumerate(ts):
                        p = frames.enu_from_ned([d.data["x"][i], d.data["y"][i], d.data["z"][i]])
                        put("x", t, p[0]); put("y", t, p[1]); put("z", t, p[2])  # noqa: E702
                elif d.name == "vehicle_attitude":
                    for i, t in enumerate(ts):
                        th, psi = _angles(frames.R_enu_flu_from_q_ned_frd([d.data[f"q[{k}]"][i] for k in range(4)]))
                        put("theta_v_deg", t, th); put("psi_deg", t, psi)       # noqa: E702
                elif d.name == "vehicle_rates_setpoint":
                    for i, t in enumerate(ts):
                        w = frames.flu_from_frd([d.data["roll"][i], d.data["pitch"][i], d.data["yaw"][i]])
                        put("omega_p_x", t, w[0]); put("omega_p_y", t, w[1]); put("omega_p_z", t, w[2])  # noqa: E702
                rep.records += len(ts)
        note = "ulog"
    # resample every series onto the time base of the first attitude or position series
    base_name = next((n for n in ("t_internals", "theta_v_deg", "x") if n in cols), None)
    if base_name is None:
        return {}, rep, note
    t = np.array([a for a, _ in cols[base_name]])
    out = {"t": t - (0.0 if base_name == "t_internals" else t[0])}
    for name, series in cols.items():
        if name == "t_internals":
            continue
        ts = np.array([a for a, _ in series])
        vs = np.array([np.nan if b is None else b for _, b in series], dtype=float)
        order = np.argsort(ts, kind="stable")
        out[name] = np.interp(t, ts[order], vs[order]) if len(ts) > 1 else np.full(len(t), vs[0] if len(vs) else np.nan)
    if all(k in out for k in ("x", "x_d")) and "e_x_x" not in out:
        for ax in "xyz":
            out[f"e_x_{ax}"] = out[ax] - out[f"{ax}_d"]
    return out, rep, note


# ---------------------------------------------------------------------------------- info
def info(path) -> tuple[str, ReadReport]:
    kind = kind_of(path)
    rep = ReadReport(str(path))
    lines = [f"{path}: {kind}"]
    times: dict[str, list] = {}
    if kind == "tlog":
        for t, msg in read_tlog(path, rep):
            times.setdefault(msg.get_type(), []).append(t)
    elif kind == "mcap":
        for topic, schema, log_ns, _p, _o in read_mcap(path, rep):
            times.setdefault(f"{topic} [{schema}]", []).append(log_ns * 1e-9)
        try:
            from mcap.reader import make_reader
            with open(path, "rb") as f:
                r = make_reader(f)
                meta = [m.name for m in r.iter_metadata()]
                att = [a.name for a in r.iter_attachments()]
            lines.append(f"  metadata: {', '.join(meta) or 'none'}; attachments: {', '.join(att) or 'none'}")
        except Exception:
            lines.append("  metadata: unreadable (no summary: truncated?)")
    elif kind == "ulog":
        ulog = _open_ulog(path, rep)
        if ulog is not None:
            for d in ulog.data_list:
                times[f"{d.name}[{d.multi_id}]"] = list(d.data["timestamp"] * 1e-6)
                rep.records += len(d.data["timestamp"])
    else:
        cols, rep, _ = log_columns(path)
        if cols:
            t = cols.get("t", next(iter(cols.values())))
            lines.append(f"  {len(cols)} columns, {len(t)} rows, {t[-1] - t[0]:.3f} s" if len(t) else "  no rows")
        return "\n".join(lines + ([f"  {rep.line()}"] if not rep.ok else [])), rep
    allt = [x for v in times.values() for x in v]
    if allt:
        dur = max(allt) - min(allt)
        lines.append(f"  duration {dur:.3f} s, {sum(len(v) for v in times.values())} messages, {len(times)} streams")
        w = max(len(k) for k in times)
        for k in sorted(times):
            v = times[k]
            span = max(v) - min(v)
            rate = (len(v) - 1) / span if span > 0 else 0.0
            lines.append(f"  {k:<{w}}  {len(v):8d}  {rate:9.2f} Hz")
    else:
        lines.append("  no messages")
    if not rep.ok:
        lines.append(f"  {rep.line()}")
    return "\n".join(lines), rep
