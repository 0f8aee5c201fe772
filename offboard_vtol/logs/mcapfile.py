"""MCAP recording: Foxglove topics (JSON encoding, JSON schemas) and the project's own.

Everything is in the paper's frame, which is Foxglove's (ENU world, FLU body, z up):

* ``/tf`` ``foxglove.FrameTransform`` world -> base_link;
* ``/vehicle/pose``, ``/reference/pose`` ``foxglove.PoseInFrame``;
* ``/reference/path`` ``foxglove.PosesInFrame`` (the whole reference, once);
* ``/control/force`` ``foxglove.SceneUpdate`` with an arrow along ``f_c`` at base_link;
* ``/control/internals`` ``offboard_vtol.ControlInternals`` (errors, ``f_d``, ``R_p`` as a
  quaternion, ``omega_p``, ``theta_e``, ``c``, ``theta_c``, ``theta_n``, projection
  activity, rotor commands, validity).

Messages are compact JSON written by orjson (:func:`_dumps`): each float the shortest text that
reads back to its bits, NaN and infinities ``null``. ``log_time`` is vehicle time in
nanoseconds. The writer is chunked and flushed at least every ``flush_s`` seconds of wall time,
so a killed process loses at most that much; :meth:`McapRecorder.close` is idempotent. The
scenario's files are attachments, the versions and frames metadata.
"""

from __future__ import annotations

import io
import json
import math
import os
import platform
import time
from pathlib import Path

import numpy as np
import orjson
from mcap.writer import CompressionType, Writer

from ..law.geometry import matrix_to_quat_wxyz
from ..law.reference import X_D, R_d_of
from ..law.trackability import theta_n_of
from .record import theta_v_of
from .report import LogError, ReadReport, progress

__all__ = ["McapRecorder", "SCHEMAS", "quat_xyzw", "versions", "read_mcap"]

_VEC3 = {"type": "object", "properties": {k: {"type": "number"} for k in "xyz"}, "required": list("xyz")}
_QUAT = {"type": "object", "properties": {k: {"type": "number"} for k in "xyzw"}, "required": list("xyzw")}
_TIME = {
    "type": "object",
    "properties": {
        "sec": {"type": "integer", "minimum": 0},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999},
    },
    "required": ["sec", "nsec"],
}
_POSE = {
    "type": "object",
    "properties": {"position": _VEC3, "orientation": _QUAT},
    "required": ["position", "orientation"],
}
_COLOR = {"type": "object", "properties": {k: {"type": "number"} for k in "rgba"}}

# the subset of Foxglove's published JSON schemas (@foxglove/schemas) that the project writes
SCHEMAS = {
    "foxglove.FrameTransform": {
        "title": "foxglove.FrameTransform",
        "type": "object",
        "properties": {
            "timestamp": _TIME,
            "parent_frame_id": {"type": "string"},
            "child_frame_id": {"type": "string"},
            "translation": _VEC3,
            "rotation": _QUAT,
        },
    },
    "foxglove.PoseInFrame": {
        "title": "foxglove.PoseInFrame",
        "type": "object",
        "properties": {"timestamp": _TIME, "frame_id": {"type": "string"}, "pose": _POSE},
    },
    "foxglove.PosesInFrame": {
        "title": "foxglove.PosesInFrame",
        "type": "object",
        "properties": {"timestamp": _TIME, "frame_id": {"type": "string"}, "poses": {"type": "array", "items": _POSE}},
    },
    "foxglove.SceneUpdate": {
        "title": "foxglove.SceneUpdate",
        "type": "object",
        "properties": {
            "deletions": {"type": "array"},
            "entities": {
                "type": "array",
                "items": {
                    "type": "object",
                    "properties": {
                        "timestamp": _TIME,
                        "frame_id": {"type": "string"},
                        "id": {"type": "string"},
                        "lifetime": _TIME,
                        "frame_locked": {"type": "boolean"},
                        "arrows": {
                            "type": "array",
                            "items": {
                                "type": "object",
                                "properties": {
                                    "pose": _POSE,
                                    "shaft_length": {"type": "number"},
                                    "shaft_diameter": {"type": "number"},
                                    "head_length": {"type": "number"},
                                    "head_diameter": {"type": "number"},
                                    "color": _COLOR,
                                },
                            },
                        },
                    },
                },
            },
        },
    },
    "offboard_vtol.ControlInternals": {
        "title": "offboard_vtol.ControlInternals",
        "type": "object",
        "description": "The control law's internals at one step (paper frame: ENU/FLU, SI units, angles in rad)",
        "properties": {
            "t": {"type": "number", "description": "trajectory time [s]"},
            "e_x": {"type": "array", "items": {"type": "number"}},
            "e_v": {"type": "array", "items": {"type": "number"}},
            "f_d": {"type": "array", "items": {"type": "number"}},
            "f_c": {"type": "array", "items": {"type": "number"}},
            "tau_c": {"type": "array", "items": {"type": "number"}},
            "R_p": {
                "type": "object",
                "description": "planner attitude as a quaternion (x, y, z, w), body -> world",
                "properties": {k: {"type": "number"} for k in "xyzw"},
            },
            "omega_p": {"type": "array", "items": {"type": "number"}},
            "theta_e": {"type": "number"},
            "c": {"type": "number"},
            "theta_c": {"type": "number"},
            "theta_n": {"type": "number"},
            "theta_v": {"type": "number"},
            "projection_active": {"type": "number", "description": "w of Proj_G in [0, 1]"},
            "rotor_commands": {"type": "array", "items": {"type": "number"}},
            "valid": {"type": "boolean"},
            "reason": {"type": "string"},
        },
    },
}


def _quat_numbers(R) -> tuple:
    """``R``'s unit quaternion as Python floats (x, y, z, w): :func:`quat_xyzw`'s numbers."""
    qw, qx, qy, qz = matrix_to_quat_wxyz(np.ascontiguousarray(R, dtype=float)).tolist()
    return qx, qy, qz, qw


def quat_xyzw(R) -> dict:
    qx, qy, qz, qw = _quat_numbers(R)
    return {"x": qx, "y": qy, "z": qz, "w": qw}


def _time(ns: int) -> dict:
    return {"sec": int(ns // 1_000_000_000), "nsec": int(ns % 1_000_000_000)}


def _vec(v) -> dict:
    return {"x": float(v[0]), "y": float(v[1]), "z": float(v[2])}


def versions() -> dict:
    """The versions of the project, Python and the libraries a log depends on (from the installed metadata)."""
    from importlib.metadata import PackageNotFoundError, version

    def v(name: str) -> str:
        try:
            return version(name)
        except PackageNotFoundError:
            return "?"

    from .. import __version__

    return {
        "offboard_vtol": __version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": v("numba"),
        "pymavlink": v("pymavlink"),
        "mcap": v("mcap"),
        "orjson": v("orjson"),
    }


class McapRecorder:
    """A JSON-encoded MCAP file, chunked, flushed every ``flush_s`` wall seconds."""

    def __init__(
        self,
        path,
        source: str,
        files: list | None = None,
        flush_s: float = 0.5,
        extra_metadata: dict | None = None,
        live=None,
    ):
        """``path`` None: no file, only the ``live`` view (a :class:`~offboard_vtol.logs.live.LiveView`)."""
        self.live = live
        self._topic_schema: dict[str, tuple[str, dict]] = {}
        self.path = Path(path) if path is not None else None
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f = open(self.path, "wb") if self.path is not None else io.BytesIO()
        self._w: Writer | None = Writer(self._f, chunk_size=256 * 1024, compression=CompressionType.ZSTD)
        self._w.start(profile="", library="offboard-vtol")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self.flush_s = flush_s
        self._last_flush = time.monotonic()
        self.messages = 0
        meta = {
            "source": source,
            "frames": "world ENU (z up), body FLU; Foxglove's convention",
            "log_time": "vehicle time [ns]",
            **{k: str(v) for k, v in (extra_metadata or {}).items()},
        }
        self._w.add_metadata("offboard_vtol.run", meta)
        self._w.add_metadata("offboard_vtol.versions", {k: str(v) for k, v in versions().items()})
        for f in files or []:
            p = Path(f)
            try:
                self._w.add_attachment(
                    log_time=0,
                    create_time=int(time.time() * 1e9),
                    name=p.name,
                    media_type="application/yaml",
                    data=p.read_bytes(),
                )
            except OSError:
                pass

    def channel(self, topic: str, schema_name: str, schema: dict | None = None) -> int:
        cid = self._channels.get(topic)
        if cid is not None:
            return cid
        assert self._w is not None, "the recorder is closed"
        sid = self._schemas.get(schema_name)
        self._topic_schema[topic] = (schema_name, schema if schema is not None else SCHEMAS[schema_name])
        if sid is None:
            data = json.dumps(schema if schema is not None else SCHEMAS[schema_name]).encode()
            sid = self._w.register_schema(name=schema_name, encoding="jsonschema", data=data)
            self._schemas[schema_name] = sid
        cid = self._w.register_channel(topic=topic, message_encoding="json", schema_id=sid)
        self._channels[topic] = cid
        return cid

    def write(
        self,
        topic: str,
        schema_name: str,
        log_time_ns: int,
        msg: dict,
        publish_time_ns: int | None = None,
        schema: dict | None = None,
    ) -> None:
        if self._w is None:
            return
        cid = self.channel(topic, schema_name, schema)
        data = _dumps(msg)
        if self.path is not None:
            self._w.add_message(
                channel_id=cid,
                log_time=int(log_time_ns),
                publish_time=int(log_time_ns if publish_time_ns is None else publish_time_ns),
                data=data,
                sequence=self.messages,
            )
        self.messages += 1
        if self.live is not None:
            name, sch = self._topic_schema[topic]
            self.live.write(topic, name, sch, log_time_ns, data)
        now = time.monotonic()
        if now - self._last_flush >= self.flush_s:
            self._w.flush()
            self._last_flush = now

    # -- the project's standard topics
    def vehicle(self, t_ns: int, x, R) -> None:
        pose = {"position": _vec(x), "orientation": quat_xyzw(R)}
        stamp = _time(t_ns)
        self.write(
            "/tf",
            "foxglove.FrameTransform",
            t_ns,
            {
                "timestamp": stamp,
                "parent_frame_id": "world",
                "child_frame_id": "base_link",
                "translation": pose["position"],
                "rotation": pose["orientation"],
            },
        )
        self._pose_in_world("/vehicle/pose", t_ns, stamp, pose)  # the same pose, computed once

    def pose(self, topic: str, t_ns: int, x, R) -> None:
        """A ``foxglove.PoseInFrame`` in the world frame (ENU/FLU)."""
        self._pose_in_world(topic, t_ns, _time(t_ns), {"position": _vec(x), "orientation": quat_xyzw(R)})

    def _pose_in_world(self, topic: str, t_ns: int, stamp: dict, pose: dict) -> None:
        self.write(topic, "foxglove.PoseInFrame", t_ns, {"timestamp": stamp, "frame_id": "world", "pose": pose})

    def reference(self, t_ns: int, x_d, R_d) -> None:
        self.write(
            "/reference/pose",
            "foxglove.PoseInFrame",
            t_ns,
            {
                "timestamp": _time(t_ns),
                "frame_id": "world",
                "pose": {"position": _vec(x_d), "orientation": quat_xyzw(R_d)},
            },
        )

    def reference_path(self, t_ns: int, positions, rotations) -> None:
        poses = [{"position": _vec(p), "orientation": quat_xyzw(R)} for p, R in zip(positions, rotations)]
        self.write(
            "/reference/path",
            "foxglove.PosesInFrame",
            t_ns,
            {"timestamp": _time(t_ns), "frame_id": "world", "poses": poses},
        )

    def force(self, t_ns: int, f_c_flu, scale: float = 0.05) -> None:
        f = np.asarray(f_c_flu, dtype=float)
        n = math.sqrt(f.dot(f))  # np.linalg.norm's own sum: the same bits
        # an arrow along +x of its pose: rotate x onto f (on floats: the same bits as on arrays)
        u0, u1, u2 = (float(f[0]) / n, float(f[1]) / n, float(f[2]) / n) if n > 1e-9 else (0.0, 0.0, 1.0)
        s, c = math.hypot(u1, u2), u0  # axis e1 x u = (0, -u2, u1), |axis| = s
        if s < 1e-9:
            q = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0} if c > 0 else {"x": 0.0, "y": 0.0, "z": 1.0, "w": 0.0}
        else:
            a = math.atan2(s, c)
            h = math.sin(a / 2)
            q = {"x": 0.0, "y": -u2 / s * h, "z": u1 / s * h, "w": math.cos(a / 2)}
        arrow = {
            "pose": {"position": {"x": 0.0, "y": 0.0, "z": 0.0}, "orientation": q},
            "shaft_length": max(n * scale, 1e-3),
            "shaft_diameter": 0.02,
            "head_length": 0.05,
            "head_diameter": 0.05,
            "color": {"r": 1.0, "g": 0.3, "b": 0.1, "a": 1.0},
        }
        self.write(
            "/control/force",
            "foxglove.SceneUpdate",
            t_ns,
            {
                "deletions": [],
                "entities": [
                    {
                        "timestamp": _time(t_ns),
                        "frame_id": "base_link",
                        "id": "f_c",
                        "lifetime": {"sec": 0, "nsec": 0},
                        "frame_locked": True,
                        "metadata": [],
                        "arrows": [arrow],
                        "cubes": [],
                        "spheres": [],
                        "cylinders": [],
                        "lines": [],
                        "triangles": [],
                        "texts": [],
                        "models": [],
                    }
                ],
            },
        )

    def internals(self, t_ns: int, t: float, o, theta_n: float, theta_v: float, rotor_commands) -> None:
        def arr(a):  # NaN and infinities: null (_dumps)
            return np.asarray(a, dtype=float).ravel().tolist()

        num = float
        ok = o.valid
        self.write(
            "/control/internals",
            "offboard_vtol.ControlInternals",
            t_ns,
            {
                "t": t,
                "e_x": arr(o.e_x),
                "e_v": arr(o.e_v),
                "f_d": arr(o.f_d),
                "f_c": arr(o.f_c),
                "tau_c": arr(o.tau_c),
                "R_p": quat_xyzw(o.R_p) if ok else {"x": None, "y": None, "z": None, "w": None},
                "omega_p": arr(o.omega_p),
                "theta_e": num(o.theta_e),
                "c": num(o.c),
                "theta_c": num(o.theta_c),
                "theta_n": theta_n,
                "theta_v": theta_v,
                "projection_active": num(o.proj_w),
                "rotor_commands": arr(rotor_commands),
                "valid": bool(ok),
                "reason": o.reason,
            },
        )

    def control_step(self, t_ns: int, t: float, x, R, ref, o, g: float, rotor_commands) -> None:
        """Every standard topic at one controller step: vehicle, reference, force, internals."""
        for write in self.control_step_parts(t_ns, t, x, R, ref, o, g, rotor_commands, keep=False):
            write()

    def control_step_parts(self, t_ns: int, t: float, x, R, ref, o, g: float, rotor_commands, keep: bool = True):
        """:meth:`control_step` as its writes (vehicle, reference, force if valid, internals), each a
        callable to run later, in order. ``keep``: each works on its own copy of the arrays and of the
        controller's output ``o`` (the caller's are rewritten by the next step)."""
        if keep:
            x, R, ref = np.array(x, dtype=float), np.array(R, dtype=float), np.array(ref)
            o, rotor_commands = o.copy(), np.array(rotor_commands, dtype=float)
        parts = [lambda: self.vehicle(t_ns, x, R), lambda: self.reference(t_ns, ref[X_D], R_d_of(ref))]
        if o.valid:
            parts.append(lambda: self.force(t_ns, o.f_c))
        parts.append(lambda: self.internals(t_ns, t, o, theta_n_of(ref, g), theta_v_of(R), rotor_commands))
        return parts

    def trajectory_path(self, t_ns: int, traj, duration: float, dt: float = 0.1) -> None:
        S = traj.sample_many(np.arange(0.0, duration + 1e-9, dt))
        self.reference_path(t_ns, S[:, X_D], R_d_of(S))

    def close(self) -> None:
        if self._w is not None:
            self._w.finish()
            self._w = None
            self._f.close()


def _dumps(msg) -> bytes:
    """``msg`` as compact JSON in UTF-8, by orjson: a float as the shortest text that reads back to
    the same bits (Python's ``repr`` digits; ``1e-7`` where ``json`` writes ``1e-07``), NaN and
    infinities as ``null`` (JSON has no number for them), numpy scalars and arrays as the Python
    numbers of ``item()`` and ``tolist()`` (a float32 as the double it is), keys that are not strings
    as ``json`` writes them (``1`` as ``"1"``). An integer beyond 64 bits or a type not known here
    raises ``TypeError``."""
    try:
        return orjson.dumps(msg, default=_jsonable)
    except TypeError:  # a key that is not a string, say: the option's slower way (or the same error)
        return orjson.dumps(msg, default=_jsonable, option=orjson.OPT_NON_STR_KEYS)


def _jsonable(v):
    if isinstance(v, (np.floating, np.integer, np.bool_)):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, bytes):
        return v.decode(errors="replace")
    raise TypeError(f"not JSON serialisable: {type(v)}")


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
    bar = progress(size, Path(path).name)
    schemas: dict[int, str] = {}
    channels: dict[int, tuple] = {}
    try:
        it = iter(StreamReader(f, skip_magic=False).records)
        while True:
            try:
                r = next(it)
            except StopIteration:
                break
            except Exception as e:  # truncated or corrupt: stop here, keep what was read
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
