"""Offboard position, velocity and acceleration setpoints: SET_POSITION_TARGET_LOCAL_NED and
SET_POSITION_TARGET_GLOBAL_INT as PX4 v1.15 reads them.

``MavlinkReceiver::handle_message_set_position_target_local_ned`` / ``..._global_int``: each
``type_mask`` bit of an ignored component makes that component NaN (not controlled); the
result is a ``trajectory_setpoint`` (NED: position, velocity, acceleration, yaw, yaw rate)
for PX4's multicopter position controller, which controls each axis by what it was given
(:meth:`sim_bridge.px4_position.Px4PositionControl.control_ned`). Frames: LOCAL_NED; BODY_NED
(velocity rotated by the vehicle's yaw, acceleration by its attitude, no position); the
global frames GLOBAL_INT (altitude AMSL) and GLOBAL_RELATIVE_ALT_INT (above home). Refused
as PX4 refuses them: another frame, FORCE_SET with an acceleration, nothing to control. A
setpoint PX4's position controller would then find invalid (``_inputValid``: an axis with
nothing, x and y not in pairs) is refused here too (PX4 would accept it and fall into its
position-control failsafe; see the personality's deviations).

Pure: the message and the vehicle's attitude and frames in, the setpoint or the reason out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from offboard_vtol.link.dialect import mavlink

from ..px4_position import setpoint_valid

__all__ = ["TrajectorySetpoint", "decode_local_ned", "decode_global_int", "IGNORE_BITS"]

_X, _Y, _Z = 1, 2, 4
_VX, _VY, _VZ = 8, 16, 32
_AX, _AY, _AZ = 64, 128, 256
_FORCE, _YAW, _YAW_RATE = 512, 1024, 2048
IGNORE_BITS = (_X, _Y, _Z, _VX, _VY, _VZ, _AX, _AY, _AZ, _FORCE, _YAW, _YAW_RATE)  # POSITION_TARGET_TYPEMASK


@dataclass
class TrajectorySetpoint:
    """PX4's ``trajectory_setpoint``: NED [m, m/s, m/s^2], yaw [rad, NED], yaw rate [rad/s, FRD]; NaN = not given."""

    pos: np.ndarray = field(default_factory=lambda: np.full(3, math.nan))
    vel: np.ndarray = field(default_factory=lambda: np.full(3, math.nan))
    acc: np.ndarray = field(default_factory=lambda: np.full(3, math.nan))
    yaw: float = math.nan
    yawspeed: float = math.nan

    @property
    def controls(self) -> tuple[bool, bool, bool]:
        """``offboard_control_mode``'s (position, velocity, acceleration): some component given."""
        return (
            bool(np.isfinite(self.pos).any()),
            bool(np.isfinite(self.vel).any()),
            bool(np.isfinite(self.acc).any()),
        )


def _masked(values, mask: int, bits) -> np.ndarray:
    return np.array([math.nan if mask & b else float(v) for v, b in zip(values, bits)])


def _finish(ts: TrajectorySetpoint, msg, name: str) -> tuple[TrajectorySetpoint | None, str | None]:
    m = msg.type_mask
    ts.yaw = math.nan if m & _YAW else float(msg.yaw)
    ts.yawspeed = math.nan if m & _YAW_RATE else float(msg.yaw_rate)
    pos, vel, acc = ts.controls
    if acc and m & _FORCE:
        return None, f"{name} force not supported"
    if not (pos or vel or acc):
        return None, f"{name} invalid"
    if any(np.isinf(v).any() for v in (ts.pos, ts.vel, ts.acc)):
        return None, f"{name} not finite"
    if math.isinf(ts.yaw) or math.isinf(ts.yawspeed):  # a NaN is PX4's "not given"; infinity is refused
        return None, f"{name} yaw not finite"
    if not setpoint_valid(ts.pos, ts.vel, ts.acc):
        return None, f"{name}: every axis needs a setpoint, x and y in pairs"
    return ts, None


def decode_local_ned(msg, R_ned_frd: np.ndarray) -> tuple[TrajectorySetpoint | None, str | None]:
    """SET_POSITION_TARGET_LOCAL_NED; ``R_ned_frd`` the vehicle's attitude (for BODY_NED)."""
    m, name = msg.type_mask, "SET_POSITION_TARGET_LOCAL_NED"
    ts = TrajectorySetpoint()
    if msg.coordinate_frame == mavlink.MAV_FRAME_LOCAL_NED:
        ts.pos = _masked((msg.x, msg.y, msg.z), m, (_X, _Y, _Z))
        ts.vel = _masked((msg.vx, msg.vy, msg.vz), m, (_VX, _VY, _VZ))
        ts.acc = _masked((msg.afx, msg.afy, msg.afz), m, (_AX, _AY, _AZ))
    elif msg.coordinate_frame == mavlink.MAV_FRAME_BODY_NED:
        if not m & (_VX | _VY | _VZ):
            vb = np.array([msg.vx, msg.vy, msg.vz], dtype=float)
            yaw = math.atan2(R_ned_frd[1, 0], R_ned_frd[0, 0])
            c, s = math.cos(yaw), math.sin(yaw)
            ts.vel = np.array([c * vb[0] - s * vb[1], s * vb[0] + c * vb[1], vb[2]])
        # PX4: any velocity (acceleration) bit set ignores the whole body velocity (acceleration)
        if not m & (_AX | _AY | _AZ):
            ts.acc = R_ned_frd @ np.array([msg.afx, msg.afy, msg.afz], dtype=float)
    else:
        return None, f"{name} coordinate frame {msg.coordinate_frame} unsupported"
    return _finish(ts, msg, name)


def decode_global_int(msg, local_from_geodetic, home_alt: float) -> tuple[TrajectorySetpoint | None, str | None]:
    """SET_POSITION_TARGET_GLOBAL_INT. ``local_from_geodetic(lat, lon, alt_amsl)`` gives the local
    NED position; ``home_alt`` [m AMSL] places GLOBAL_RELATIVE_ALT_INT's altitude."""
    m, name = msg.type_mask, "SET_POSITION_TARGET_GLOBAL_INT"
    ts = TrajectorySetpoint()
    if not m & (_X | _Y | _Z):
        frame = msg.coordinate_frame
        if frame == mavlink.MAV_FRAME_GLOBAL_INT:
            alt = float(msg.alt)
        elif frame == mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT:
            alt = home_alt + float(msg.alt)
        else:
            return None, f"{name} invalid coordinate frame {frame}"
        if not math.isfinite(alt):
            return None, f"{name} altitude not finite"
        ts.pos = np.asarray(local_from_geodetic(msg.lat_int * 1e-7, msg.lon_int * 1e-7, alt), dtype=float)
    ts.vel = _masked((msg.vx, msg.vy, msg.vz), m, (_VX, _VY, _VZ))
    ts.acc = _masked((msg.afx, msg.afy, msg.afz), m, (_AX, _AY, _AZ))
    return _finish(ts, msg, name)
