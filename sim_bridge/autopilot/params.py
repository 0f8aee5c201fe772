"""The autopilot's parameter table and the two ways a parameter's value travels in PARAM_VALUE/PARAM_SET.

PX4 puts an INT32 parameter's bytes in the float field (``bytewise``); ArduPilot
sends every value as a float (a C cast). Which one a personality uses is its
``param_encoding``.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

__all__ = [
    "Param",
    "ParamTable",
    "encode_param",
    "decode_param",
    "MAV_PARAM_TYPE_INT32",
    "MAV_PARAM_TYPE_REAL32",
    "MAV_PARAM_TYPE_INT8",
    "MAV_PARAM_TYPE_INT16",
]

MAV_PARAM_TYPE_INT8 = 2
MAV_PARAM_TYPE_INT16 = 4
MAV_PARAM_TYPE_INT32 = 6
MAV_PARAM_TYPE_REAL32 = 9
_INTEGER = (MAV_PARAM_TYPE_INT8, MAV_PARAM_TYPE_INT16, MAV_PARAM_TYPE_INT32)


def encode_param(value, ptype: int, bytewise: bool = True) -> float:
    """The float field of PARAM_VALUE: INT32 bytewise (PX4) or a C cast (ArduPilot); REAL32 as is."""
    if bytewise and ptype == MAV_PARAM_TYPE_INT32:
        return struct.unpack("<f", struct.pack("<i", int(value)))[0]
    return float(value)


def decode_param(field: float, ptype: int, bytewise: bool = True):
    """Inverse of :func:`encode_param` (PARAM_SET's float field)."""
    if bytewise and ptype == MAV_PARAM_TYPE_INT32:
        return struct.unpack("<i", struct.pack("<f", field))[0]
    return float(field)


@dataclass
class Param:
    name: str
    value: float | int
    ptype: int
    lo: float = -math.inf
    hi: float = math.inf
    readonly: bool = False  # the simulator's truth (the airframe's geometry): PARAM_SET refused


class ParamTable:
    """An ordered parameter table (PARAM_REQUEST_LIST indexes)."""

    def __init__(self, params: list[Param]):
        self._list = list(params)
        self._by_name = {p.name: p for p in self._list}

    def __len__(self) -> int:
        return len(self._list)

    def __getitem__(self, name: str):
        return self._by_name[name].value

    def __contains__(self, name: str) -> bool:
        return name in self._by_name

    def get(self, key) -> tuple[int, Param] | None:
        """By name or index: ``(index, param)`` or None."""
        if isinstance(key, int):
            return (key, self._list[key]) if 0 <= key < len(self._list) else None
        p = self._by_name.get(key)
        return (self._list.index(p), p) if p else None

    def set(self, name: str, value) -> tuple[int, Param] | None:
        """Set within the parameter's range; returns ``(index, param)`` or None if unknown.

        Raises ``ValueError`` for a value out of range or not finite, ``PermissionError`` for a
        read-only parameter."""
        hit = self.get(name)
        if hit is None:
            return None
        _, p = hit
        if p.readonly:
            raise PermissionError(f"{name} is read-only")
        v = float(value)
        if not math.isfinite(v) or not (p.lo <= v <= p.hi):
            raise ValueError(f"{name} = {value!r} outside [{p.lo:g}, {p.hi:g}]")
        p.value = int(round(v)) if p.ptype in _INTEGER else v
        return hit

    def __iter__(self):
        return iter(enumerate(self._list))
