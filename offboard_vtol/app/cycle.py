"""The daemon's common cycle in one compiled call: a state sample's datagram to its setpoint's payload.

In an offboard flight almost every datagram is one plain MAVLink 2 ODOMETRY from the autopilot,
and almost every one is answered by an attitude setpoint for PX4. :func:`odometry_cycle` does in
one compiled call what the message's way does in many Python steps (``link.dialect.decode_frame``,
``link.state.StateTracker.handle``, ``Controller.update``, ``link.setpoints.px4_attitude_packed``):
it checks the frame (marker, length, unsigned, message id, CRC, the autopilot's system and
component), reads the state from the payload (``frames.odometry_state_of_payload``), runs the law
(``law.controller.update_kernel``) and writes the SET_ATTITUDE_TARGET payload
(``setpoints.px4_attitude_payload``), the same numbers to the bit.

Its rule: it takes a datagram only when the message's way would do exactly this with it, and
changes nothing when it does not (``status`` < 0; the caller then hands the datagram the message's
way, which judges and counts it as always): another message, a bad or signed frame, another
system, a frame other than a local one, a state that is not finite, a repeated or older sample.
:meth:`offboard_vtol.app.session.Session.take` decides when the cycle applies at all and does the
Python bookkeeping around it (tests/app/test_cycle.py flies the same flight both ways).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..law.controller import O_FC, O_RP, O_WP, W_CLAMPS, W_OUT, update_kernel
from ..law.jit import JIT
from ..link.dialect import SAT_SIZE, mavlink
from ..link.frames import (
    ODOM_OMEGA,
    ODOM_R,
    ODOM_V,
    ODOM_WIRE_CHILD_FRAME_ID,
    ODOM_WIRE_FRAME_ID,
    ODOM_X,
    odometry_state_of_payload,
)
from ..link.framing import V2_OVERHEAD, frame_v2, plain_payload
from ..link.setpoints import px4_attitude_payload

__all__ = [
    "odometry_cycle",
    "V2_OVERHEAD",
    "NOT_PLAIN",
    "NOT_OURS",
    "NOT_LOCAL",
    "NOT_FINITE",
    "NOT_NEWER",
    "TAKEN",
    "TAKEN_INVALID",
    "ODOMETRY_ID",
    "ODOMETRY_CRC_EXTRA",
    "FRAME_SIZE",
    "could_be_odometry",
]

ODOMETRY_ID = mavlink.MAVLINK_MSG_ID_ODOMETRY
ODOMETRY_CRC_EXTRA = mavlink.MAVLink_odometry_message.crc_extra
_ODOM_SIZE = mavlink.MAVLink_odometry_message.unpacker.size  # its whole payload (233 bytes)
_LOCAL_NED, _LOCAL_FRD = mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_LOCAL_FRD  # the tracker's frames
_BODY_FRD = mavlink.MAV_FRAME_BODY_FRD
_SAT_ID = mavlink.MAVLINK_MSG_ID_SET_ATTITUDE_TARGET
_SAT_CRC_EXTRA = mavlink.MAVLink_set_attitude_target_message.crc_extra
FRAME_SIZE = SAT_SIZE + V2_OVERHEAD  # the setpoint's whole frame, at most
_T_MAX = np.uint64(1 << 62)  # us: a larger time_usec goes the message's way (Python's integers, not int64's)

# status: < 0 not taken (nothing changed); >= 0 taken
NOT_PLAIN, NOT_OURS, NOT_LOCAL, NOT_FINITE, NOT_NEWER = -1, -2, -3, -4, -5
TAKEN, TAKEN_INVALID = 0, 1  # the law's output valid; invalid (the law's reason code returned)


_ODOMETRY_ID_BYTES = ODOMETRY_ID.to_bytes(3, "little")  # the id as a MAVLink 2 header holds it


def could_be_odometry(data) -> bool:
    """False for a datagram :func:`odometry_cycle` refuses at its first look (``NOT_PLAIN``): shorter than
    a MAVLink 2 frame, not one, or of another message. Cheaper than the call, for the messages that are
    not the state sample (``Session.take``'s first test)."""
    return len(data) >= V2_OVERHEAD and data[0] == 0xFD and data[7:10] == _ODOMETRY_ID_BYTES


@njit(**JIT)
def odometry_cycle(
    data, sysid, compid, origin_enu, t_last_us, t0_us, W, tp, code, newtons_per_unit_frd, thrust_gain, coplanar,
    rates, lead_s, use_lead, target, mask, payload, seq, src_sys, src_comp, frame,
):  # fmt: skip
    """One state sample's datagram ``data`` (bytes) to its setpoint.

    ``sysid``/``compid``: the autopilot's; ``origin_enu``: the state tracker's origin;
    ``t_last_us``: the last sample answered [us]; ``t0_us``: the flight clock's start (the
    trajectory's in the trajectory, else the tracker's); ``W``, ``tp``, ``code``: the controller's
    (``Controller._W``, ``_tp``, ``_code`` >= 0); then :func:`~offboard_vtol.link.setpoints.px4_attitude`'s
    arguments (``target`` the system the setpoint is for) and its ``mask``; ``payload`` (uint8,
    ``SAT_SIZE``): the setpoint's payload, written; ``frame`` (uint8, ``FRAME_SIZE``): the payload
    framed as the unsigned MAVLink 2 frame ``pack_frame`` sends with sequence number ``seq`` from
    ``src_sys``/``src_comp`` (``link/framing.frame_v2``), written when ``ok``.

    Returns ``(status, t_us, s, reason, ms, numbers, ok, n)``: ``s`` the state buffer
    (``frames.ODOM_*`` offsets) as the tracker keeps it, ``reason`` the law's reason code,
    ``ms`` the setpoint's ``time_boot_ms``, ``numbers`` ``(qw, qx, qy, qz, yaw_rate, thrust, t0,
    t1, t2)``, ``ok`` whether ``payload`` holds them (False: a number beyond float32), ``n`` the
    length of the frame in ``frame`` (0 when not ``ok``).
    """
    nothing = np.empty(0)
    zeros = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    p = plain_payload(data, ODOMETRY_ID, ODOMETRY_CRC_EXTRA, _ODOM_SIZE)  # decode_frame's checks and zeros
    if p.size == 0:
        return NOT_PLAIN, 0, nothing, 0, 0, zeros, False, 0
    if data[5] != sysid or data[6] != compid:  # peers.PeerFilter.accept's
        return NOT_OURS, 0, nothing, 0, 0, zeros, False, 0
    if p[ODOM_WIRE_FRAME_ID] != _LOCAL_NED and p[ODOM_WIRE_FRAME_ID] != _LOCAL_FRD:  # StateTracker.handle's
        return NOT_LOCAL, 0, nothing, 0, 0, zeros, False, 0
    ok, s = odometry_state_of_payload(p, p[ODOM_WIRE_CHILD_FRAME_ID] == _BODY_FRD, origin_enu)
    if not ok:
        return NOT_FINITE, 0, nothing, 0, 0, zeros, False, 0
    t = np.uint64(0)
    for k in range(8):
        t |= np.uint64(p[k]) << np.uint64(8 * k)
    if t >= _T_MAX:
        return NOT_NEWER, 0, nothing, 0, 0, zeros, False, 0
    t_us = np.int64(t)
    if t_us <= t_last_us:  # Session.on_state's: a repeated or reordered sample
        return NOT_NEWER, t_us, nothing, 0, 0, zeros, False, 0
    # Session.on_state's, in its order
    dt = min((t_us - t_last_us) * 1e-6, 0.1)
    tc = (t_us - t0_us) * 1e-6
    x, v, omega = s[ODOM_X : ODOM_X + 3], s[ODOM_V : ODOM_V + 3], s[ODOM_OMEGA : ODOM_OMEGA + 3]
    R = s[ODOM_R : ODOM_R + 9].reshape((3, 3))
    reason = update_kernel(tc, dt, 0, code, x, v, R, omega, W, tp)
    if reason != 0:
        return TAKEN_INVALID, t_us, s, reason, 0, zeros, False, 0
    out = W[W_OUT:W_CLAMPS]
    ms = (t_us // 1000) & 0xFFFFFFFF  # setpoints.time_boot_ms
    r = px4_attitude_payload(
        out[O_RP : O_RP + 9].reshape((3, 3)), out[O_WP : O_WP + 3], out[O_FC : O_FC + 3], lead_s, use_lead,
        newtons_per_unit_frd, thrust_gain, coplanar, rates, ms, target, mask, payload,
    )  # fmt: skip
    ok = r[9]
    n = frame_v2(payload, SAT_SIZE, seq, src_sys, src_comp, _SAT_ID, _SAT_CRC_EXTRA, frame) if ok else 0
    return TAKEN, t_us, s, reason, ms, (r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8]), ok, n
