"""The control topics' JSON as text templates: the bytes ``json`` writes for their dicts, faster.

:class:`~offboard_vtol.logs.mcapfile.McapRecorder` writes ``/tf``, ``/vehicle/pose``,
``/reference/pose``, ``/control/force`` and ``/control/internals`` at every logged control step
(the daemon 50 times a second). Filling a fixed template with ``%`` instead of building each
message's dict and encoding it with ``json`` takes one such sample from 137 to 113 us as a
microbenchmark (the internals' floats cost the same either way: ``float.__repr__`` is most of
them), and the lockstep pair with the daemon 1.03x faster (bench/hil.py --against). The text is
the same to the byte as the recorder's encoder writes for the dict (compact separators, ASCII, keys
in the dict's order): a float as ``float.__repr__`` (what ``json`` writes), an integer as
``int``'s, a string escaped by ``json``'s own ASCII escaper.

The encoder refuses NaN and infinities (``allow_nan=False``), and arrays of internals write them as
``null``. So each function here returns None when a number that ``json`` would refuse is there, or
when a value is of a type the template does not know: the caller then takes the dict's way, which
judges it as before (tests/logs/test_jsontext.py compares both over grids of values).
"""

from __future__ import annotations

import math
from json.encoder import encode_basestring_ascii

import numpy as np

__all__ = ["tf_json", "pose_json", "force_json", "internals_json", "array_json", "stamp"]

_finite = math.isfinite
_FLOAT_TYPES = (float, np.float64)  # what json writes as float.__repr__ (np.float64 is a float)

_STAMP = '{"timestamp":{"sec":%d,"nsec":%d},'
_POSE = '{"position":{"x":%r,"y":%r,"z":%r},"orientation":{"x":%r,"y":%r,"z":%r,"w":%r}}'
_TF = (
    _STAMP + '"parent_frame_id":"world","child_frame_id":"base_link",'
    '"translation":{"x":%r,"y":%r,"z":%r},"rotation":{"x":%r,"y":%r,"z":%r,"w":%r}}'
)
_POSE_IN_WORLD = _STAMP + '"frame_id":"world","pose":' + _POSE + "}"
_FORCE = (
    '{"deletions":[],"entities":[' + _STAMP + '"frame_id":"base_link","id":"f_c",'
    '"lifetime":{"sec":0,"nsec":0},"frame_locked":true,"metadata":[],"arrows":[{"pose":{"position":'
    '{"x":0.0,"y":0.0,"z":0.0},"orientation":{"x":%r,"y":%r,"z":%r,"w":%r}},"shaft_length":%r,'
    '"shaft_diameter":0.02,"head_length":0.05,"head_diameter":0.05,"color":{"r":1.0,"g":0.3,"b":0.1,"a":1.0}}],'
    '"cubes":[],"spheres":[],"cylinders":[],"lines":[],"triangles":[],"texts":[],"models":[]}]}'
)
_INTERNALS = (
    '{"t":%r,"e_x":%s,"e_v":%s,"f_d":%s,"f_c":%s,"tau_c":%s,"R_p":%s,"omega_p":%s,"theta_e":%s,"c":%s,'
    '"theta_c":%s,"theta_n":%r,"theta_v":%r,"projection_active":%s,"rotor_commands":%s,"valid":%s,"reason":%s}'
)
_NULL_QUAT = '{"x":null,"y":null,"z":null,"w":null}'
_QUAT = '{"x":%r,"y":%r,"z":%r,"w":%r}'


def stamp(t_ns: int) -> tuple[int, int]:
    """A time [ns] as Foxglove's ``(sec, nsec)``: the one split, for the templates and the dicts."""
    return int(t_ns // 1_000_000_000), int(t_ns % 1_000_000_000)


def tf_json(t_ns: int, pose: tuple) -> str | None:
    """``foxglove.FrameTransform`` world -> base_link; ``pose``: x, y, z, then the quaternion's x, y, z, w."""
    if not all(map(_finite, pose)):
        return None
    return _TF % (*stamp(t_ns), *pose)


def pose_json(t_ns: int, pose: tuple) -> str | None:
    """``foxglove.PoseInFrame`` in the world frame; ``pose`` as for :func:`tf_json`."""
    if not all(map(_finite, pose)):
        return None
    return _POSE_IN_WORLD % (*stamp(t_ns), *pose)


def force_json(t_ns: int, q_xyzw: tuple, shaft_length: float) -> str | None:
    """``foxglove.SceneUpdate`` with the force's arrow (orientation ``q_xyzw``, length ``shaft_length``)."""
    if not (all(map(_finite, q_xyzw)) and _finite(shaft_length)):
        return None
    return _FORCE % (*stamp(t_ns), *q_xyzw, shaft_length)


def array_json(values: list) -> str:
    """A list of floats with NaN and infinities as ``null`` (``McapRecorder.internals``' ``arr``)."""
    return "[" + ",".join([repr(v) if _finite(v) else "null" for v in values]) + "]"


def _num(v: float) -> str:
    return repr(v) if _finite(v) else "null"


def internals_json(t_ns: int, t, o, theta_n, theta_v, rotor_commands, q_xyzw: tuple | None) -> str | None:
    """``offboard_vtol.ControlInternals`` of the controller output ``o``; ``q_xyzw``: ``R_p``'s
    quaternion (None: the output is invalid, all null). None where ``json`` would judge differently:
    ``t``, ``theta_n`` or ``theta_v`` not a finite float, a reason that is not a string."""
    if not (type(t) in _FLOAT_TYPES and type(theta_n) in _FLOAT_TYPES and type(theta_v) in _FLOAT_TYPES):
        return None
    if not (_finite(t) and _finite(theta_n) and _finite(theta_v)) or type(o.reason) is not str:
        return None
    if q_xyzw is not None and not all(map(_finite, q_xyzw)):
        return None

    def arr(a) -> str:
        return array_json(np.asarray(a, dtype=float).ravel().tolist())

    return _INTERNALS % (
        float(t),
        arr(o.e_x),
        arr(o.e_v),
        arr(o.f_d),
        arr(o.f_c),
        arr(o.tau_c),
        _NULL_QUAT if q_xyzw is None else _QUAT % q_xyzw,
        arr(o.omega_p),
        _num(float(o.theta_e)),
        _num(float(o.c)),
        _num(float(o.theta_c)),
        float(theta_n),
        float(theta_v),
        _num(float(o.proj_w)),
        arr(rotor_commands),
        "true" if o.valid else "false",
        encode_basestring_ascii(o.reason),
    )
