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
nanoseconds. The writer is chunked (zstd) and flushed at least every ``flush_s`` seconds of wall
time, so a killed process loses at most that much; :meth:`McapRecorder.close` is idempotent. The
scenario's files are attachments, the versions and frames metadata.

Two writers, the same records: foxglove-sdk's compiled one (the default: a message costs about a
third of the other's), whose messages are published when logged; and the ``mcap`` library's, for
a recorder that gives messages a publish time of their own (``publish_times=True``: the tlog's
conversion, which keeps the autopilot's stamp). The ``mcap`` library reads both (:func:`read_mcap`).
"""

from __future__ import annotations

import functools
import json
import math
import operator
import os
import platform
import time
from collections.abc import Callable
from pathlib import Path

import foxglove
import numpy as np
import orjson
from foxglove.mcap import MCAPCompression, MCAPWriteOptions
from mcap.writer import CompressionType, Writer
from numba import njit

from ..law.controller import OFFSETS, OUT_SIZE, REASONS
from ..law.geometry import matrix_to_quat_wxyz
from ..law.jit import JIT
from ..law.reference import REF_RD, REF_SIZE, REF_X, X_D, R_d_of
from ..law.trackability import theta_n_of
from .record import theta_v_of
from .report import LogError, ReadReport, progress

__all__ = ["McapRecorder", "SCHEMAS", "quat_xyzw", "versions", "read_mcap", "warm_up"]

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


# one control step's MCAP sample (McapRecorder.control_step_parts): the numbers its messages are
# made of, computed in one compiled call at the step (the messages are built from them later)
SMP_X = 0  # position (3) [m, ENU]
SMP_Q = 3  # R_world_body's quaternion x, y, z, w (4)
SMP_X_D = 7  # x_d (3) [m]
SMP_Q_D = 10  # R_d's quaternion (4)
SMP_Q_P = 14  # R_p's quaternion (4), when the output is valid
SMP_THETA_N = 18  # theta_n [rad] (theta_n_of, in Python: its one implementation)
SMP_OUT = 19  # the law's output buffer (OUT_SIZE)
SMP_W = SMP_OUT + OUT_SIZE  # the rotor commands (n)
OFFSETS_R_P = OFFSETS["R_p"][0]
_VEC_FIELDS = ("e_x", "e_v", "f_d", "f_c", "tau_c")  # /control/internals' vectors before R_p
_I = {name: SMP_OUT + o for name, (o, _n) in OFFSETS.items()}  # a field's place in a sample


@njit(**JIT)
def _quat_into(R, dst, at):
    """``R``'s quaternion in ``dst[at : at + 4]`` as x, y, z, w (:func:`_quat_numbers`' order)."""
    q = matrix_to_quat_wxyz(R)
    dst[at], dst[at + 1], dst[at + 2], dst[at + 3] = q[1], q[2], q[3], q[0]


@njit(**JIT)
def _sample_numbers(x, R, ref, out, rotor_commands, valid, dst):
    """One MCAP sample's numbers in ``dst`` (``SMP_*``; theta_n is the caller's): what
    :meth:`McapRecorder.vehicle`, ``reference`` and ``internals`` compute of the same arrays, by the
    same function (:func:`matrix_to_quat_wxyz`: the same bits)."""
    for i in range(3):
        dst[SMP_X + i] = x[i]
        dst[SMP_X_D + i] = ref[REF_X + i]
    _quat_into(R, dst, SMP_Q)
    _quat_into(ref[REF_RD : REF_RD + 9].reshape((3, 3)), dst, SMP_Q_D)
    if valid:
        _quat_into(out[OFFSETS_R_P : OFFSETS_R_P + 9].reshape((3, 3)), dst, SMP_Q_P)
    else:
        dst[SMP_Q_P : SMP_Q_P + 4] = np.nan
    for i in range(OUT_SIZE):
        dst[SMP_OUT + i] = out[i]
    for i in range(rotor_commands.shape[0]):
        dst[SMP_W + i] = rotor_commands[i]


def warm_up(n_rotors: int) -> None:
    """Compile :func:`_sample_numbers` now, for the arrays a flight passes it (a first call in flight
    costs tens of milliseconds, seconds with no cache)."""
    w = np.zeros(n_rotors)
    _sample_numbers(np.zeros(3), np.eye(3), np.zeros(REF_SIZE), np.zeros(OUT_SIZE), w, True, np.empty(SMP_W + n_rotors))


def _quat_numbers(R) -> tuple:
    """``R``'s unit quaternion as Python floats (x, y, z, w): :func:`quat_xyzw`'s numbers."""
    qw, qx, qy, qz = matrix_to_quat_wxyz(np.ascontiguousarray(R, dtype=float)).tolist()
    return qx, qy, qz, qw


def quat_xyzw(R) -> dict:
    qx, qy, qz, qw = _quat_numbers(R)
    return {"x": qx, "y": qy, "z": qz, "w": qw}


# the standard topics' messages, built of their numbers (the per-method writes of McapRecorder and
# the templates of a control step's sample, _Templates: one structure, one text)
def _tf_msg(stamp: dict, position: dict, orientation: dict) -> dict:
    return {
        "timestamp": stamp,
        "parent_frame_id": "world",
        "child_frame_id": "base_link",
        "translation": position,
        "rotation": orientation,
    }


def _pose_msg(stamp: dict, pose: dict) -> dict:
    return {"timestamp": stamp, "frame_id": "world", "pose": pose}


def _arrow_numbers(f, scale: float = 0.05) -> tuple[dict, float]:
    """The /control/force arrow along ``f`` (N, FLU; an array): :func:`_arrow_of` its numbers."""
    return _arrow_of(float(f[0]), float(f[1]), float(f[2]), scale)


def _arrow_of(f0: float, f1: float, f2: float, scale: float = 0.05) -> tuple[dict, float]:
    """The /control/force arrow along ``(f0, f1, f2)`` [N, FLU]: its orientation, an arrow along +x of
    its pose turned onto the force, and its shaft length."""
    n = math.sqrt(f0 * f0 + f1 * f1 + f2 * f2)
    # an arrow along +x of its pose: rotate x onto f
    u0, u1, u2 = (f0 / n, f1 / n, f2 / n) if n > 1e-9 else (0.0, 0.0, 1.0)
    s, c = math.hypot(u1, u2), u0  # axis e1 x u = (0, -u2, u1), |axis| = s
    if s < 1e-9:
        q = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0} if c > 0 else {"x": 0.0, "y": 0.0, "z": 1.0, "w": 0.0}
    else:
        a = math.atan2(s, c)
        h = math.sin(a / 2)
        q = {"x": 0.0, "y": -u2 / s * h, "z": u1 / s * h, "w": math.cos(a / 2)}
    return q, max(n * scale, 1e-3)


def _force_msg(stamp: dict, q: dict, shaft_length: float) -> dict:
    arrow = {
        "pose": {"position": {"x": 0.0, "y": 0.0, "z": 0.0}, "orientation": q},
        "shaft_length": shaft_length,
        "shaft_diameter": 0.02,
        "head_length": 0.05,
        "head_diameter": 0.05,
        "color": {"r": 1.0, "g": 0.3, "b": 0.1, "a": 1.0},
    }
    entity = {
        "timestamp": stamp,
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
    return {"deletions": [], "entities": [entity]}


def _internals_msg(
    t, e_x, e_v, f_d, f_c, tau_c, R_p, omega_p, theta_e, c, theta_c, theta_n, theta_v, proj, rotor_commands, valid,
    reason,
) -> dict:  # fmt: skip
    return {
        "t": t,
        "e_x": e_x,
        "e_v": e_v,
        "f_d": f_d,
        "f_c": f_c,
        "tau_c": tau_c,
        "R_p": R_p,
        "omega_p": omega_p,
        "theta_e": theta_e,
        "c": c,
        "theta_c": theta_c,
        "theta_n": theta_n,
        "theta_v": theta_v,
        "projection_active": proj,
        "rotor_commands": rotor_commands,
        "valid": valid,
        "reason": reason,
    }


def _xyz(v) -> dict:
    return {"x": v[0], "y": v[1], "z": v[2]}


def _xyzw(v) -> dict:
    return {"x": v[0], "y": v[1], "z": v[2], "w": v[3]}


class _Templates:
    """The standard topics' templates for a sample with ``n`` rotor commands (``control_step_parts``)."""

    def __init__(self, n: int):
        def stamp(v):
            return {"sec": v[0], "nsec": v[1]}

        def pose(v):
            return {"position": _xyz(v[2:5]), "orientation": _xyzw(v[5:9])}

        self.tf = _Template(lambda v: _tf_msg(stamp(v), _xyz(v[2:5]), _xyzw(v[5:9])), 9)
        self.pose = _Template(lambda v: _pose_msg(stamp(v), pose(v)), 9)
        self.force = _Template(lambda v: _force_msg(stamp(v), _xyzw(v[2:6]), v[6]), 7)
        self.internals = _Template(
            lambda v: _internals_msg(
                v[0], v[1:4], v[4:7], v[7:10], v[10:13], v[13:16], _xyzw(v[16:20]), v[20:23], v[23], v[24],
                v[25], v[26], v[27], v[28], v[29 : 29 + n], v[29 + n], v[30 + n],
            ),
            31 + n,
        )  # fmt: skip


_templates = functools.cache(_Templates)  # by the number of rotor commands


@functools.cache
def _token_picks(n: int, ok: bool):
    """The values of a sample's tokens, in their order, picked from its numbers (``SMP_*``, ``n`` rotor
    commands) followed by the extras ``control_step_parts`` appends: the stamp's seconds and
    nanoseconds, ``t``, ``theta_v``, ``ok``, then (``ok``) the force arrow's x, y, z, w and shaft length.
    The order is the templates': the /tf and /vehicle/pose stamp and pose, the /reference/pose's,
    the /control/force's when valid, the /control/internals' numbers."""
    m = SMP_W + n
    sec, nsec, t, theta_v, valid, arrow = m, m + 1, m + 2, m + 3, m + 4, m + 5
    idx = [sec, nsec, *range(SMP_X, SMP_X + 7), sec, nsec, *range(SMP_X_D, SMP_X_D + 7)]  # SMP_Q follows SMP_X
    if ok:
        idx += [sec, nsec, *range(arrow, arrow + 5)]
    idx.append(t)
    for name in _VEC_FIELDS:
        idx += range(_I[name], _I[name] + 3)
    i = _I["omega_p"]
    idx += [*range(SMP_Q_P, SMP_Q_P + 4), *range(i, i + 3)]  # R_p: NaN when not valid, which orjson writes null
    idx += [_I["theta_e"], _I["c"], _I["theta_c"], SMP_THETA_N, theta_v, _I["proj_w"]]
    idx += [*range(SMP_W, m), valid]
    return operator.itemgetter(*idx)


_REASON_TEXT = {code: orjson.dumps(text) for code, text in REASONS.items()}  # as orjson writes each string


class _Template:
    """The JSON text orjson writes of ``build(values)`` for any ``values`` (a list of ``n`` numbers,
    booleans or strings in fixed places): the text between the values, found once by building the
    message of ``n`` marks (distinct floats, each written once), so that :meth:`text` only joins
    it with the values' own texts."""

    def __init__(self, build, n: int):
        marks = [float(f"1.{i + 1:05d}e300") for i in range(n)]
        text = orjson.dumps(build(marks))
        parts = []
        for m in marks:
            head, sep, text = text.partition(orjson.dumps(m))
            if not sep or orjson.dumps(m) in text:
                raise ValueError(f"a template's value {m!r} is not written exactly once")
            parts.append(head)
        parts.append(text)
        self._join: list = [None] * (2 * n + 1)
        self._join[0::2] = parts

    def text(self, tokens: list) -> bytes:
        """The message's text of its values' texts (``tokens``: bytes, in order)."""
        j = self._join
        j[1::2] = tokens
        return b"".join(j)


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
        "foxglove-sdk": v("foxglove-sdk"),
        "orjson": v("orjson"),
    }


CHUNK_SIZE = 256 * 1024  # bytes of messages per chunk, before compression


class _SdkSink:
    """foxglove-sdk's MCAP writer (compiled): each channel's messages logged with their log time,
    which is also their publish time."""

    publish_times = False

    def __init__(self, path: Path):
        self._ctx = foxglove.Context()  # its own: no other sink (a live view's server) sees these channels
        opts = MCAPWriteOptions(compression=MCAPCompression.Zstd, chunk_size=CHUNK_SIZE, profile="")
        self._w = foxglove.open_mcap(str(path), allow_overwrite=True, context=self._ctx, writer_options=opts)
        self._keep: list = []  # the channels

    def metadata(self, name: str, meta: dict) -> None:
        self._w.write_metadata(name, meta)

    def attach(self, **kw) -> None:
        self._w.attach(**kw)

    def channel(self, topic: str, schema_name: str, schema_data: bytes):
        """The channel's ``log(data, log_ns, publish_ns, sequence)``."""
        sch = foxglove.Schema(name=schema_name, encoding="jsonschema", data=schema_data)
        ch = foxglove.Channel(topic, schema=sch, message_encoding="json", context=self._ctx)
        self._keep.append(ch)  # the channel lives as long as the file
        # Channel.log's own call for bytes (its Python checks of the message's type aside: ours are bytes)
        log = ch.base.log
        return lambda data, log_ns, _publish_ns, _sequence: log(data, log_ns, None)

    def flush(self) -> None:
        self._w.flush()

    def close(self) -> None:
        self._w.close()


class _McapLibSink:
    """The ``mcap`` library's writer: a publish time of each message's own (``publish_times``)."""

    publish_times = True

    def __init__(self, path: Path):
        self._f = open(path, "wb")
        self._w = Writer(self._f, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD)
        self._w.start(profile="", library="offboard-vtol")
        self._schemas: dict[str, int] = {}

    def metadata(self, name: str, meta: dict) -> None:
        self._w.add_metadata(name, meta)

    def attach(self, **kw) -> None:
        self._w.add_attachment(**kw)

    def channel(self, topic: str, schema_name: str, schema_data: bytes):
        sid = self._schemas.get(schema_name)
        if sid is None:
            sid = self._schemas[schema_name] = self._w.register_schema(schema_name, "jsonschema", schema_data)
        cid = self._w.register_channel(topic=topic, message_encoding="json", schema_id=sid)
        add = self._w.add_message
        return lambda data, log_ns, publish_ns, sequence: add(
            channel_id=cid, log_time=log_ns, publish_time=publish_ns, data=data, sequence=sequence
        )

    def flush(self) -> None:
        self._w.flush()

    def close(self) -> None:
        self._w.finish()
        self._f.close()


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
        publish_times: bool = False,
    ):
        """``path`` None: no file, only the ``live`` view (a :class:`~offboard_vtol.logs.live.LiveView`).
        ``publish_times``: :meth:`write` takes a publish time apart from the log time (the ``mcap``
        library's writer; else foxglove-sdk's, whose messages are published when logged)."""
        self.live = live
        self._topic_schema: dict[str, tuple[str, dict]] = {}
        self.path = Path(path) if path is not None else None
        self._sink: _SdkSink | _McapLibSink | None = None
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            open(self.path, "wb").close()  # the file's own error (OSError) if it cannot be written
            self._sink = _McapLibSink(self.path) if publish_times else _SdkSink(self.path)
        self._open = True
        self._channels: dict[str, Callable[..., None] | None] = {}  # topic -> the sink's log (None: no file)
        self.flush_s = flush_s
        self._last_flush = time.monotonic()
        self.messages = 0
        meta = {
            "source": source,
            "frames": "world ENU (z up), body FLU; Foxglove's convention",
            "log_time": "vehicle time [ns]",
            **{k: str(v) for k, v in (extra_metadata or {}).items()},
        }
        sink = self._sink
        if sink is None:
            return
        sink.metadata("offboard_vtol.run", meta)
        sink.metadata("offboard_vtol.versions", {k: str(v) for k, v in versions().items()})
        for f in files or []:
            p = Path(f)
            try:
                sink.attach(
                    log_time=0,
                    create_time=int(time.time() * 1e9),
                    name=p.name,
                    media_type="application/yaml",
                    data=p.read_bytes(),
                )
            except OSError:
                pass

    def channel(self, topic: str, schema_name: str, schema: dict | None = None):
        """The topic's channel, registered on its first message: the sink's log function (None: no file)."""
        if topic in self._channels:
            return self._channels[topic]
        assert self._open, "the recorder is closed"
        sch = schema if schema is not None else SCHEMAS[schema_name]
        self._topic_schema[topic] = (schema_name, sch)
        log = self._sink.channel(topic, schema_name, json.dumps(sch).encode()) if self._sink is not None else None
        self._channels[topic] = log
        return log

    def write(
        self,
        topic: str,
        schema_name: str,
        log_time_ns: int,
        msg: dict,
        publish_time_ns: int | None = None,
        schema: dict | None = None,
    ) -> None:
        if not self._open:
            return
        self._emit(topic, schema_name, log_time_ns, _dumps(msg), publish_time_ns, schema)

    def _emit(
        self,
        topic: str,
        schema_name: str,
        log_time_ns: int,
        data: bytes,
        publish_time_ns: int | None = None,
        schema: dict | None = None,
    ) -> None:
        """A message's encoded ``data`` onto its topic (:meth:`write` without the encoding)."""
        log = self._channels[topic] if topic in self._channels else self.channel(topic, schema_name, schema)
        if log is not None:
            t = int(log_time_ns)
            if publish_time_ns is None:
                pub = t
            else:
                pub = int(publish_time_ns)
                if pub != t and not self._sink.publish_times:  # type: ignore[union-attr]
                    raise ValueError(f"{topic}: a publish time apart from the log time needs publish_times=True")
            log(data, t, pub, self.messages)
        self.messages += 1
        if self.live is not None:
            name, sch = self._topic_schema[topic]
            self.live.write(topic, name, sch, log_time_ns, data)
        now = time.monotonic()
        if now - self._last_flush >= self.flush_s:
            if self._sink is not None:
                self._sink.flush()
            self._last_flush = now

    # -- the project's standard topics
    def vehicle(self, t_ns: int, x, R) -> None:
        position, orientation = _vec(x), quat_xyzw(R)
        pose = {"position": position, "orientation": orientation}
        stamp = _time(t_ns)
        self.write("/tf", "foxglove.FrameTransform", t_ns, _tf_msg(stamp, position, orientation))
        self._pose_in_world("/vehicle/pose", t_ns, stamp, pose)  # the same pose, computed once

    def pose(self, topic: str, t_ns: int, x, R) -> None:
        """A ``foxglove.PoseInFrame`` in the world frame (ENU/FLU)."""
        self._pose_in_world(topic, t_ns, _time(t_ns), {"position": _vec(x), "orientation": quat_xyzw(R)})

    def _pose_in_world(self, topic: str, t_ns: int, stamp: dict, pose: dict) -> None:
        self.write(topic, "foxglove.PoseInFrame", t_ns, _pose_msg(stamp, pose))

    def reference(self, t_ns: int, x_d, R_d) -> None:
        pose = {"position": _vec(x_d), "orientation": quat_xyzw(R_d)}
        self.write("/reference/pose", "foxglove.PoseInFrame", t_ns, _pose_msg(_time(t_ns), pose))

    def reference_path(self, t_ns: int, positions, rotations) -> None:
        poses = [{"position": _vec(p), "orientation": quat_xyzw(R)} for p, R in zip(positions, rotations)]
        self.write(
            "/reference/path",
            "foxglove.PosesInFrame",
            t_ns,
            {"timestamp": _time(t_ns), "frame_id": "world", "poses": poses},
        )

    def force(self, t_ns: int, f_c_flu, scale: float = 0.05) -> None:
        q, shaft = _arrow_numbers(np.asarray(f_c_flu, dtype=float), scale)
        self.write("/control/force", "foxglove.SceneUpdate", t_ns, _force_msg(_time(t_ns), q, shaft))

    def internals(self, t_ns: int, t: float, o, theta_n: float, theta_v: float, rotor_commands) -> None:
        """The law's output ``o`` (a :class:`~offboard_vtol.law.controller.ControllerOutput`) at ``t``."""
        n = np.asarray(rotor_commands).size
        nums = np.empty(SMP_W + n)
        nums[SMP_OUT:SMP_W] = o.buffer
        nums[SMP_W:] = np.ravel(rotor_commands)
        if o.valid:
            _quat_into(np.ascontiguousarray(o.R_p, dtype=float), nums, SMP_Q_P)
        L = nums.tolist()  # a sample's numbers (SMP_*), as the templates of control_step_parts take them
        L[SMP_THETA_N] = theta_n
        ok = L[_I["valid"]] > 0.5
        R_p = dict(zip("xyzw", L[SMP_Q_P : SMP_Q_P + 4])) if ok else {"x": None, "y": None, "z": None, "w": None}
        e_x, e_v, f_d, f_c, tau_c = (L[_I[name] : _I[name] + 3] for name in _VEC_FIELDS)
        i = _I["omega_p"]
        reason = REASONS[int(L[_I["reason"]])]
        angles = L[_I["theta_e"]], L[_I["c"]], L[_I["theta_c"]], L[SMP_THETA_N], theta_v, L[_I["proj_w"]]
        msg = _internals_msg(t, e_x, e_v, f_d, f_c, tau_c, R_p, L[i : i + 3], *angles, L[SMP_W:], ok, reason)
        self.write("/control/internals", "offboard_vtol.ControlInternals", t_ns, msg)

    def control_step(self, t_ns: int, t: float, x, R, ref, o, g: float, rotor_commands) -> None:
        """Every standard topic at one controller step: vehicle, reference, force, internals."""
        for write in self.control_step_parts(t_ns, t, x, R, ref, o, g, rotor_commands):
            write()

    def control_step_parts(self, t_ns: int, t: float, x, R, ref, o, g: float, rotor_commands) -> list:
        """:meth:`control_step` as callables to run later, one a message, in order (vehicle, reference,
        force if valid, internals): a caller that runs them between other work is never held for
        more than one message. Its numbers are taken now, in one compiled call (:func:`_sample_numbers`:
        the caller's arrays may be rewritten by the next step); its messages are made of them when
        the parts run, by templates (:class:`_Template`: the text the per-method writes make of the
        same numbers, joined with the numbers' texts of one orjson call, which the first part makes)."""
        w = np.asarray(rotor_commands, dtype=float)
        nums = np.empty(SMP_W + w.shape[0])
        ok = o.valid
        _sample_numbers(
            np.asarray(x, dtype=float), np.ascontiguousarray(R, dtype=float), np.asarray(ref, dtype=float), o.buffer,
            w, ok, nums,
        )  # fmt: skip
        nums[SMP_THETA_N] = theta_n_of(ref, g)
        theta_v = theta_v_of(R)
        T = _templates(w.shape[0])
        valid = bool(nums[_I["valid"]] > 0.5)  # the sample's own flag: which messages, which tokens
        made: list = []  # the sample's tokens, once the first part made them

        def emit(topic: str, schema_name: str, template: _Template, lo: int, hi: int | None) -> None:
            if not self._open:
                return
            if not made:
                made.append(self._sample_tokens(t_ns, t, nums, theta_v, valid))
            tokens = made[0]
            self._emit(topic, schema_name, t_ns, template.text(tokens[lo:hi]))

        k = 25 if valid else 18  # where the internals' tokens start: after the force's, when valid
        parts = [
            lambda: emit("/tf", "foxglove.FrameTransform", T.tf, 0, 9),
            lambda: emit("/vehicle/pose", "foxglove.PoseInFrame", T.pose, 0, 9),
            lambda: emit("/reference/pose", "foxglove.PoseInFrame", T.pose, 9, 18),
        ]
        if valid:
            parts.append(lambda: emit("/control/force", "foxglove.SceneUpdate", T.force, 18, 25))
        parts.append(lambda: emit("/control/internals", "offboard_vtol.ControlInternals", T.internals, k, None))
        return parts

    @staticmethod
    def _sample_tokens(t_ns: int, t: float, nums, theta_v: float, ok: bool) -> list:
        """The texts of a control step's numbers (``SMP_*``; ``ok``: its output is valid) as its messages'
        templates take them, in one orjson call: the stamps, the poses, the force's arrow when valid,
        the internals (picked from the numbers and the extras :func:`_token_picks` appends, in one call)."""
        L = nums.tolist()
        L += [int(t_ns // 1_000_000_000), int(t_ns % 1_000_000_000), t, theta_v, ok]  # _token_picks' extras
        if ok:
            i = _I["f_c"]
            q, shaft = _arrow_of(L[i], L[i + 1], L[i + 2])
            L += [q["x"], q["y"], q["z"], q["w"], shaft]
        text = _dumps(_token_picks(len(nums) - SMP_W, ok)(L))
        tokens = text[1:-1].split(b",")  # numbers, null, true, false: no comma inside one
        tokens.append(_REASON_TEXT[int(L[_I["reason"]])])
        return tokens

    def trajectory_path(self, t_ns: int, traj, duration: float, dt: float = 0.1) -> None:
        S = traj.sample_many(np.arange(0.0, duration + 1e-9, dt))
        self.reference_path(t_ns, S[:, X_D], R_d_of(S))

    def close(self) -> None:
        if self._open:
            self._open = False
            if self._sink is not None:
                self._sink.close()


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
