"""The vehicle state in the paper's frame, from MAVLink telemetry (through :mod:`offboard_vtol.link.frames`).

ODOMETRY (PX4: frame LOCAL_NED, child BODY_FRD, velocity in the child frame) gives a
full sample; otherwise ATTITUDE_QUATERNION with the latest LOCAL_POSITION_NED does
(ArduPilot streams no ODOMETRY by default). Time is the autopilot's: ``time_usec``
or ``time_boot_ms``, in seconds, so an accelerated simulation runs the law in its
own time. Every input's age is kept: autopilot time and the caller's clock at its
arrival (``now``, injected: wall time on a real link, simulated time in lockstep).
"""

from __future__ import annotations

import math
import struct

import numpy as np

from . import frames
from .dialect import ReceivedOdometry, mavlink

__all__ = ["StateTracker"]

_X_LOCAL, _X, _V, _R, _OMEGA = frames.ODOM_X_LOCAL, frames.ODOM_X, frames.ODOM_V, frames.ODOM_R, frames.ODOM_OMEGA
_LOCAL_FRAMES = (mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_LOCAL_FRD)  # ODOMETRY's frames we take
_BODY_FRD = mavlink.MAV_FRAME_BODY_FRD  # its child frame with the velocity in the body
_FRAME_ID, _CHILD_FRAME_ID = frames.ODOM_WIRE_FRAME_ID, frames.ODOM_WIRE_CHILD_FRAME_ID
_TIME_USEC = struct.Struct("<Q")  # the payload's first field


class StateTracker:
    """Feed it messages; :meth:`handle` says when a new sample ``(t, x, v, R, omega)`` is there.

    Time comes as integers (``time_usec``, ``time_boot_ms``) and stays one: ``t_us`` is the
    sample's autopilot time [us]; ``t`` [s] is the flight clock, the time since the first
    sample (or since :meth:`rebase`), computed from the integer difference, so that every
    interval the flight measures is the same to the last bit whatever the autopilot's clock
    read when the flight began;
    ``t_autopilot`` [s] is the autopilot's own time (for logs).
    """

    def __init__(self, source: str = "auto"):
        if source not in ("auto", "odometry", "attitude"):
            raise ValueError(f"state source must be auto, odometry or attitude, not {source!r}")
        self.source = source
        self.t = math.nan  # s, since the first sample (the flight clock)
        self.t_us = 0  # us, autopilot time of the sample
        self.t0_us: int | None = None  # us, autopilot time of the first sample
        self.x = np.zeros(3)  # m, ENU from the flight's origin (``origin`` in the local frame; zero until set)
        self.x_local = np.zeros(3)  # m, ENU from the autopilot's local origin (its EKF origin)
        self.origin = np.zeros(3)  # m, ENU: where the flight's frame starts in the local frame (home)
        self.v = np.zeros(3)  # m/s, ENU
        self.R = np.eye(3)  # R_enu_flu
        self.omega = np.zeros(3)  # rad/s, FLU
        self.samples = 0
        self.used = ""  # the source of the last sample
        self.arrived: dict[str, tuple[float, float]] = {}  # type -> (autopilot t, clock t of arrival)
        self._lpos = None
        self._odometry_seen = False

    def age(self, name: str, now: float) -> float:
        """Clock seconds since the last ``name`` message arrived (inf if never)."""
        a = self.arrived.get(name)
        return math.inf if a is None else now - a[1]

    def sample_age(self, now: float) -> float:
        """Clock seconds since the message that completes a state sample last arrived (inf if never)."""
        return self.age("ODOMETRY" if self.used == "odometry" else "ATTITUDE_QUATERNION", now)

    def handle(self, msg, now: float) -> bool:
        """Update from one message arriving at clock time ``now``; True when it completed a new state sample."""
        kind = msg.get_type()
        if kind == "ODOMETRY" and self.source in ("auto", "odometry"):
            w = msg.wire if type(msg) is ReceivedOdometry else None  # decode_frame's: its payload
            if w is not None:
                if w[_FRAME_ID] not in _LOCAL_FRAMES:
                    return False
                ok, s = frames.odometry_state_of_payload(w, w[_CHILD_FRAME_ID] == _BODY_FRD, self.origin)
                t_us = _TIME_USEC.unpack_from(w)[0]
            else:
                if msg.frame_id not in _LOCAL_FRAMES:
                    return False
                qw, qx, qy, qz = msg.q
                ok, s = frames.odometry_state(
                    qw, qx, qy, qz, msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz, msg.rollspeed, msg.pitchspeed,
                    msg.yawspeed, msg.child_frame_id == _BODY_FRD, self.origin,
                )  # fmt: skip  # finite, |q| > 0.5; the whole state in one compiled call
                t_us = int(msg.time_usec)
            if not ok:
                return False
            self.keep_odometry(t_us, s, now)
            return True
        if kind == "LOCAL_POSITION_NED":
            self.arrived[kind] = (msg.time_boot_ms * 1e-3, now)
            self._lpos = msg
            return False
        if kind == "ATTITUDE_QUATERNION":
            self.arrived[kind] = (msg.time_boot_ms * 1e-3, now)
            if self.source == "odometry" or (self.source == "auto" and self._odometry_seen):
                return False
            if self._lpos is None:
                return False
            q = np.array([msg.q1, msg.q2, msg.q3, msg.q4], dtype=float)
            if not np.all(np.isfinite(q)) or np.linalg.norm(q) < 0.5:
                return False
            lp = self._lpos
            self._set(
                int(msg.time_boot_ms) * 1000,
                frames.enu_from_ned([lp.x, lp.y, lp.z]),
                frames.enu_from_ned([lp.vx, lp.vy, lp.vz]),
                frames.R_enu_flu_from_q_ned_frd(q),
                frames.flu_from_frd([msg.rollspeed, msg.pitchspeed, msg.yawspeed]),
                "attitude+local_position",
            )
            return True
        return False

    def keep_odometry(self, t_us: int, s, now: float) -> None:
        """A new sample from ODOMETRY of autopilot time ``t_us`` [us], arrived at clock time ``now``:
        ``s`` the state buffer of ``frames.odometry_state`` (``frames.ODOM_*`` offsets, ENU/FLU), kept
        as views (what :meth:`_set` keeps, without a copy each)."""
        self.arrived["ODOMETRY"] = (t_us * 1e-6, now)
        self._odometry_seen = True
        self.x_local = s[_X_LOCAL : _X_LOCAL + 3]
        self.x = s[_X : _X + 3]
        self.v = s[_V : _V + 3]
        self.R = s[_R : _R + 9].reshape(3, 3)
        self.omega = s[_OMEGA : _OMEGA + 3]
        self._stamp(t_us, "odometry")

    def set_origin(self, origin_enu) -> None:
        """Positions from ``origin_enu`` (m, ENU in the local frame: home) from now on, the last one too."""
        self.origin = np.asarray(origin_enu, dtype=float).copy()
        self.x = self.x_local - self.origin

    def rebase(self) -> None:
        """Start the flight clock at the last sample (``t = 0`` there)."""
        if self.t0_us is not None:
            self.t0_us = self.t_us
            self.t = 0.0

    @property
    def t_autopilot(self) -> float:
        """The autopilot's time of the last sample [s] (NaN before the first)."""
        return self.t_us * 1e-6 if self.t0_us is not None else math.nan

    def _set(self, t_us: int, x, v, R, w, used):
        self.x_local = np.asarray(x, dtype=float)  # m, ENU from the autopilot's local origin
        self.x = self.x_local - self.origin  # m, ENU from the flight's origin (home)
        self.v = np.asarray(v, dtype=float)
        self.R = np.ascontiguousarray(R)
        self.omega = np.asarray(w, dtype=float)
        self._stamp(t_us, used)

    def _stamp(self, t_us: int, used: str) -> None:
        """A new sample of autopilot time ``t_us`` from ``used`` (its arrays already kept)."""
        if self.t0_us is None:
            self.t0_us = t_us
        self.t_us = t_us
        self.t = (t_us - self.t0_us) * 1e-6
        self.samples += 1
        self.used = used
