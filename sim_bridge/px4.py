"""PX4 conventions on the wire: custom_mode encoding, base_mode, parameters.

Sources (``shared/reference/mavlink.md``): ``px4_custom_mode.h`` (custom_mode =
main << 16 | sub << 24), PX4 ``HEARTBEAT.hpp`` (base_mode), PX4
``mavlink_parameters.cpp`` (INT32 values travel bytewise in the float field).
"""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from enum import Enum

__all__ = ["Mode", "MAIN", "AUTO_SUB", "custom_mode", "decode_custom_mode", "base_mode",
           "ParamTable", "encode_param", "decode_param", "MAV_PARAM_TYPE_INT32", "MAV_PARAM_TYPE_REAL32"]

MAIN = {"MANUAL": 1, "ALTCTL": 2, "POSCTL": 3, "AUTO": 4, "ACRO": 5, "OFFBOARD": 6,
        "STABILIZED": 7, "RATTITUDE_LEGACY": 8, "SIMPLE": 9, "TERMINATION": 10, "ALTITUDE_CRUISE": 11}
AUTO_SUB = {"READY": 1, "TAKEOFF": 2, "LOITER": 3, "MISSION": 4, "RTL": 5, "LAND": 6,
            "FOLLOW_TARGET": 8, "PRECLAND": 9, "VTOL_TAKEOFF": 10}


class Mode(Enum):
    """The flight modes the simulator flies (PX4 names)."""

    HOLD = ("AUTO", "LOITER")
    LAND = ("AUTO", "LAND")
    TAKEOFF = ("AUTO", "TAKEOFF")
    POSCTL = ("POSCTL", None)
    OFFBOARD = ("OFFBOARD", None)

    @property
    def label(self) -> str:
        main, sub = self.value
        return f"{main}.{sub}" if sub else main


def custom_mode(mode: Mode) -> int:
    """HEARTBEAT.custom_mode of a mode: ``main << 16 | sub << 24``."""
    main, sub = mode.value
    return (MAIN[main] << 16) | ((AUTO_SUB[sub] if sub else 0) << 24)


def decode_custom_mode(main: int, sub: int) -> Mode | None:
    """The mode for (main, sub) of DO_SET_MODE / SET_MODE, or None if we do not fly it."""
    for m in Mode:
        mm, ss = m.value
        if MAIN[mm] == main and (ss is None or AUTO_SUB[ss] == sub):
            return m
    return None


# MAV_MODE_FLAG bits
CUSTOM_MODE_ENABLED, TEST_ENABLED, AUTO_ENABLED, GUIDED_ENABLED = 1, 2, 4, 8
STABILIZE_ENABLED, HIL_ENABLED, MANUAL_INPUT_ENABLED, SAFETY_ARMED = 16, 32, 64, 128


def base_mode(mode: Mode, armed: bool) -> int:
    """``1 | 128 armed | 16 attitude control | (4|8|16) auto``, as PX4's HEARTBEAT stream."""
    b = CUSTOM_MODE_ENABLED | (SAFETY_ARMED if armed else 0)
    if mode in (Mode.HOLD, Mode.LAND, Mode.TAKEOFF):
        b |= AUTO_ENABLED | GUIDED_ENABLED | STABILIZE_ENABLED
    elif mode is Mode.POSCTL:
        b |= MANUAL_INPUT_ENABLED | STABILIZE_ENABLED
    elif mode is Mode.OFFBOARD:
        b |= GUIDED_ENABLED | STABILIZE_ENABLED
    return b


MAV_PARAM_TYPE_INT32 = 6
MAV_PARAM_TYPE_REAL32 = 9


def encode_param(value, ptype: int) -> float:
    """The float field of PARAM_VALUE: INT32 bytewise (PX4), REAL32 as is."""
    if ptype == MAV_PARAM_TYPE_INT32:
        return struct.unpack("<f", struct.pack("<i", int(value)))[0]
    return float(value)


def decode_param(field: float, ptype: int):
    """Inverse of :func:`encode_param` (PARAM_SET's float field)."""
    if ptype == MAV_PARAM_TYPE_INT32:
        return struct.unpack("<i", struct.pack("<f", field))[0]
    return float(field)


@dataclass
class Param:
    name: str
    value: float | int
    ptype: int
    lo: float = -math.inf
    hi: float = math.inf


class ParamTable:
    """An ordered parameter table (PARAM_REQUEST_LIST indexes)."""

    def __init__(self, params: list[Param]):
        self._list = list(params)
        self._by_name = {p.name: p for p in self._list}

    def __len__(self) -> int:
        return len(self._list)

    def __getitem__(self, name: str):
        return self._by_name[name].value

    def get(self, key) -> tuple[int, Param] | None:
        """By name or index: ``(index, param)`` or None."""
        if isinstance(key, int):
            return (key, self._list[key]) if 0 <= key < len(self._list) else None
        p = self._by_name.get(key)
        return (self._list.index(p), p) if p else None

    def set(self, name: str, value) -> tuple[int, Param] | None:
        """Set within the parameter's range; returns ``(index, param)`` or None if unknown.

        Raises ``ValueError`` for a value out of range or not finite."""
        hit = self.get(name)
        if hit is None:
            return None
        _, p = hit
        v = float(value)
        if not math.isfinite(v) or not (p.lo <= v <= p.hi):
            raise ValueError(f"{name} = {value!r} outside [{p.lo:g}, {p.hi:g}]")
        p.value = int(round(v)) if p.ptype == MAV_PARAM_TYPE_INT32 else v
        return hit

    def __iter__(self):
        return iter(enumerate(self._list))


def default_params(vehicle, instance: int, geometry) -> ParamTable:
    """PX4's parameters the simulator honours or reports, with the vehicle's rotor geometry."""
    I, R = MAV_PARAM_TYPE_INT32, MAV_PARAM_TYPE_REAL32
    ps = [
        Param("MAV_SYS_ID", 1 + instance, I, 1, 255),
        Param("MAV_COMP_ID", 1, I, 1, 255),
        Param("MAV_TYPE", 13, I, 0, 50),
        Param("MAV_FWDEXTSP", 1, I, 0, 1),
        Param("COM_OF_LOSS_T", 1.0, R, 0.0, 60.0),
        Param("COM_OBL_RC_ACT", 0, I, 0, 7),
        Param("COM_DISARM_PRFLT", 10.0, R, -1.0, 20.0),
        Param("COM_DISARM_LAND", 2.0, R, -1.0, 20.0),
        Param("NAV_RCL_ACT", 2, I, 0, 6),
        Param("NAV_DLL_ACT", 0, I, 0, 6),
        Param("MPC_THR_HOVER", 0.5, R, 0.1, 0.8),
        Param("MIS_TAKEOFF_ALT", 2.5, R, 0.0, 100.0),
        Param("MPC_LAND_SPEED", 0.7, R, 0.2, 5.0),
        Param("MPC_TKO_SPEED", 1.5, R, 0.5, 5.0),
        Param("THR_MDL_FAC", 1.0, R, 0.0, 1.0),
        Param("SYS_AUTOSTART", 4001, I, 0, 9999999),
        Param("CA_ROTOR_COUNT", geometry.n, I, 0, 12),
    ]
    from offboard_vtol.frames import frd_from_flu

    for i in range(geometry.n):
        p, u = frd_from_flu(geometry.p[i]), frd_from_flu(geometry.u[i])   # PX4's parameters are FRD
        ps += [Param(f"CA_ROTOR{i}_PX", float(p[0]), R), Param(f"CA_ROTOR{i}_PY", float(p[1]), R),
               Param(f"CA_ROTOR{i}_PZ", float(p[2]), R),
               Param(f"CA_ROTOR{i}_AX", float(u[0]), R), Param(f"CA_ROTOR{i}_AY", float(u[1]), R),
               Param(f"CA_ROTOR{i}_AZ", float(u[2]), R),
               Param(f"CA_ROTOR{i}_CT", float(geometry.k_f * geometry.omega_max ** 2), R, 0.0, 100.0),
               Param(f"CA_ROTOR{i}_KM", float(geometry.spin[i] * geometry.k_tau / geometry.k_f * -1.0), R)]
    return ParamTable(ps)
