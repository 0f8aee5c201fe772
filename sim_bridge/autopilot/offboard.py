"""Offboard setpoints: what SET_ATTITUDE_TARGET and SET_ACTUATOR_CONTROL_TARGET ask for, decoded.

Each decoder applies one autopilot's rules to one message and updates the
:class:`Setpoint` in the paper's frame (FLU rates, a body force in newtons), or
returns why it rejected the message. PX4's rules: the proof of life is refreshed in
every mode, the setpoint applies only in OFFBOARD, ``thrust_body`` only with bit 32
and the attitude, the scalar thrust by ``MAV_TYPE``, ignored throttle = zero thrust.
ArduCopter's: used only in GUIDED; rejected with the throttle ignored, a non-unit
quaternion or some but not all rate bits; the thrust is a climb-rate demand unless
``GUID_OPTIONS`` bit 3 makes it a thrust fraction; no ``thrust_body``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from offboard_vtol.law.jit import JIT
from offboard_vtol.link import frames
from offboard_vtol.link.dialect import (
    SAT_Q,
    SAT_SIZE,
    SAT_TARGET_COMPONENT,
    SAT_TARGET_SYSTEM,
    SAT_THRUST_BODY,
    SAT_TIME,
    SAT_TYPE_MASK,
    TYPEMASK_BODY_RATES_IGNORE,
    mavlink,
)
from offboard_vtol.link.framing import plain_payload

__all__ = [
    "rates_over_limit",
    "Setpoint",
    "decode_px4_attitude_target",
    "take_px4_attitude_frame",
    "decode_ardupilot_attitude_target",
    "decode_actuator_target",
    "MULTIROTOR_TYPES",
    "OMEGA_P_DOT_MAX",
]

MULTIROTOR_TYPES = {2, 3, 4, 13, 14, 15}  # MAV_TYPE values whose scalar thrust is -z (PX4's fill_thrust)
OMEGA_P_DOT_MAX = 50.0  # rad/s^2, clamp of the backward difference of rate setpoints
_ATT_IGNORE = mavlink.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE
_THR_IGNORE = mavlink.ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE
_THRUST_BODY = mavlink.ATTITUDE_TARGET_TYPEMASK_THRUST_BODY_SET
_ROLL_IGN = mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
_PITCH_IGN = mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
_YAW_IGN = mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE
_SAT_ID = mavlink.MAVLINK_MSG_ID_SET_ATTITUDE_TARGET
_SAT_CRC_EXTRA = mavlink.MAVLink_set_attitude_target_message.crc_extra
_B_R, _B_Q, _B_W, _B_F = frames.ATT_R_P, frames.ATT_Q, frames.ATT_OMEGA_P, frames.ATT_F_C  # attitude_target_buffer


@dataclass
class Setpoint:
    """The last offboard setpoint, in the paper's frame."""

    kind: str = ""  # "" | attitude | rates | actuator | position
    t: float = -math.inf  # s, sim time of arrival (proof of life)
    R_p: np.ndarray = field(default_factory=lambda: np.eye(3))
    omega_p: np.ndarray = field(default_factory=lambda: np.zeros(3))  # rad/s, FLU
    omega_p_dot: np.ndarray = field(default_factory=lambda: np.zeros(3))  # rad/s^2, FLU
    f_c: np.ndarray = field(default_factory=lambda: np.zeros(3))  # N, FLU
    u: np.ndarray = field(default_factory=lambda: np.zeros(6))  # relative rotor thrust
    rates_t: float = -math.inf
    type_mask: int = 0
    q_ned_frd: np.ndarray = field(default_factory=lambda: np.array([1.0, 0, 0, 0]))
    thrust: float = 0.0  # the normalised thrust as ATTITUDE_TARGET echoes it
    # PX4 given an attitude *and* roll/pitch rates also publishes a rate setpoint with the scalar
    # thrust only; the next control cycle flies it instead of the attitude (then the attitude again)
    competing_rates: bool = False
    competing_omega: np.ndarray = field(default_factory=lambda: np.zeros(3))  # rad/s, FLU
    competing_f_c: np.ndarray = field(default_factory=lambda: np.zeros(3))  # N, FLU
    climb_rate: float | None = None  # m/s: ArduCopter without GUID_OPTIONS bit 3 (thrust is a climb rate)
    traj: object = None  # position_target.TrajectorySetpoint of kind "position"


def _quat(msg) -> np.ndarray:
    return np.array(msg.q, dtype=float)


def _rates(sp: Setpoint, msg, t: float, yaw_ignored: bool) -> None:
    """Body rates (FRD) into ``omega_p`` (FLU) and the backward difference into ``omega_p_dot``."""
    r = np.array([msg.body_roll_rate, msg.body_pitch_rate, msg.body_yaw_rate], dtype=float)
    if yaw_ignored or not math.isfinite(r[2]):
        r[2] = 0.0
    w = frames.flu_from_frd(r)
    dt = t - sp.rates_t
    sp.omega_p_dot = np.clip((w - sp.omega_p) / dt, -OMEGA_P_DOT_MAX, OMEGA_P_DOT_MAX) if 0 < dt < 0.5 else np.zeros(3)
    sp.omega_p = w
    sp.rates_t = t


def _no_rates(sp: Setpoint) -> None:
    sp.omega_p = np.zeros(3)
    sp.omega_p_dot = np.zeros(3)
    sp.rates_t = -math.inf


def rates_over_limit(msg, limits_deg_s) -> str | None:
    """The reason to reject a rate setpoint (SET_ATTITUDE_TARGET with the attitude ignored) whose
    body rates in use (finite, not masked out) exceed the vehicle's limits ``(roll, pitch, yaw)``
    [deg/s], or None. With an attitude the rates are a feed-forward, which PX4's rate controller
    clamps to the same limits (see ``rate_max_deg_s`` of :func:`decode_px4_attitude_target`)."""
    m = msg.type_mask
    if not (m & _ATT_IGNORE):
        return None
    rates = (msg.body_roll_rate, msg.body_pitch_rate, msg.body_yaw_rate)
    ignored = (m & _ROLL_IGN, m & _PITCH_IGN, m & _YAW_IGN)
    for axis, r, ign, lim in zip(("roll", "pitch", "yaw"), rates, ignored, limits_deg_s):
        if not ign and math.isfinite(r) and abs(r) > math.radians(lim):
            return f"{axis} rate > {math.radians(lim):.3g} rad/s"  # fits a STATUSTEXT after its prefix
    return None


def decode_px4_attitude_target(
    sp: Setpoint,
    msg,
    t: float,
    in_offboard: bool,
    mav_type: int,
    newtons_per_unit_frd: np.ndarray,
    rate_max_deg_s=(math.inf, math.inf, math.inf),
) -> str | None:
    """PX4's SET_ATTITUDE_TARGET (``MavlinkReceiver::handle_message_set_attitude_target``).

    Returns the reason for a rejection (counted by the caller) or None.
    """
    m = msg.type_mask
    use_att = not (m & _ATT_IGNORE)
    use_rates = not (m & _ROLL_IGN) and not (m & _PITCH_IGN)
    use_tb = bool(m & _THRUST_BODY)
    # on floats where the arithmetic is exact or elementwise; the norm summed as numpy's dot sums four
    if use_att:
        qw, qx, qy, qz = map(float, msg.q)
        q_norm = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        finite = math.isfinite(qw) and math.isfinite(qx) and math.isfinite(qy) and math.isfinite(qz)
        if not finite or abs(q_norm - 1.0) > 1e-3:
            return "quaternion not finite or not unit"
    if use_rates and not (math.isfinite(msg.body_roll_rate) and math.isfinite(msg.body_pitch_rate)):
        return "body rates not finite"
    tb0, tb1, tb2 = map(float, getattr(msg, "thrust_body", (0.0, 0.0, 0.0)))
    if use_tb and use_att:
        if not (math.isfinite(tb0) and math.isfinite(tb1) and math.isfinite(tb2)) or (
            abs(tb0) > 1.0 or abs(tb1) > 1.0 or abs(tb2) > 1.0
        ):
            return "thrust_body not finite or outside [-1, 1]"
    elif not (m & _THR_IGNORE):
        if not math.isfinite(msg.thrust) or not (0.0 <= msg.thrust <= 1.0):
            return "thrust not finite or outside [0, 1]"
    if not (use_att or use_rates):
        return None
    sp.t = t  # proof of life, in every mode
    if not in_offboard:
        return None
    sp.type_mask = m
    sp.kind = "attitude" if use_att else "rates"
    sp.climb_rate = None
    N = np.asarray(newtons_per_unit_frd, dtype=float).tolist()
    if not (m & _THR_IGNORE) and mav_type in MULTIROTOR_TYPES:
        f_scalar = (0.0, 0.0, -N[2] * msg.thrust)  # fill_thrust: thrust_body[2] = -thrust
    else:
        f_scalar = (0.0, 0.0, 0.0)  # ignored throttle or GENERIC: zero thrust
    # thrust_body copied as sent, per-axis scale
    f0, f1, f2 = (N[0] * tb0, N[1] * tb1, N[2] * tb2) if (use_tb and use_att) else f_scalar
    if use_att:
        # mc_att_control: the attitude with the yaw rate as feed-forward (yaw_sp_move_rate), no more
        yaw_ff = 0.0 if (m & _YAW_IGN) or not math.isfinite(msg.body_yaw_rate) else float(msg.body_yaw_rate)
        lim_yaw = math.radians(float(rate_max_deg_s[2]))  # MC_YAWRATE_MAX: the rate controller's clamp
        yaw_ff = min(max(yaw_ff, -lim_yaw), lim_yaw)
        # R_p, the unit quaternion, omega_p and f_c (FLU) in one compiled call
        b = frames.attitude_target_buffer(qw, qx, qy, qz, yaw_ff, f0, f1, f2)  # views of one new buffer
        sp.R_p = b[_B_R : _B_R + 9].reshape(3, 3)
        sp.q_ned_frd, sp.omega_p, sp.f_c = b[_B_Q : _B_Q + 4], b[_B_W : _B_W + 3], b[_B_F : _B_F + 3]
        sp.omega_p_dot = np.zeros(3)
        sp.rates_t = -math.inf
        sp.competing_rates = use_rates
        if use_rates:
            lim = np.radians(np.asarray(rate_max_deg_s, dtype=float))
            r = [msg.body_roll_rate, msg.body_pitch_rate, 0.0 if m & _YAW_IGN else msg.body_yaw_rate]
            sp.competing_omega = frames.flu_from_frd(np.clip(np.array(r, dtype=float), -lim, lim))
            sp.competing_f_c = frames.flu_from_frd(f_scalar)
    elif use_rates:
        sp.competing_rates = False
        _rates(sp, msg, t, bool(m & _YAW_IGN))
    else:
        _no_rates(sp)
    if not use_att:
        sp.f_c = frames.flu_from_frd((f0, f1, f2))
    u0, u1, u2 = f0 / N[0], f1 / N[1], f2 / N[2]
    sp.thrust = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)  # numpy's dot of three: left to right
    return None


@njit(**JIT)
def _px4_attitude_of_payload(p, N, lim_yaw, multirotor):
    """:func:`decode_px4_attitude_target`'s numbers for an attitude setpoint with the roll and pitch
    rates ignored (the daemon's), taken in OFFBOARD, from its payload ``p`` (uint8, ``dialect.SAT_SIZE``):
    ``(True, b, thrust)`` with ``b`` :func:`frames.attitude_target_buffer`'s and ``thrust`` the
    normalised thrust. ``(False, ...)`` for any other setpoint and any it refuses (the decoder then
    decides and says why). Each float32 read as the double it is: the same arithmetic, in the same
    order, as the decoder's on the message's fields."""
    bits = np.empty(11, np.uint32)  # q, the three rates and thrust (one run of float32), thrust_body
    for i in range(11):
        o = SAT_Q + 4 * i if i < 8 else SAT_THRUST_BODY + 4 * (i - 8)
        bits[i] = p[o] | (p[o + 1] << 8) | (p[o + 2] << 16) | (p[o + 3] << 24)
    f = bits.view(np.float32)  # the IEEE bits, whatever the machine's byte order
    m = p[SAT_TYPE_MASK]
    if m & _ATT_IGNORE or not (m & _ROLL_IGN or m & _PITCH_IGN):
        return False, np.empty(0), 0.0
    qw, qx, qy, qz = np.float64(f[0]), np.float64(f[1]), np.float64(f[2]), np.float64(f[3])
    q_norm = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    finite = math.isfinite(qw) and math.isfinite(qx) and math.isfinite(qy) and math.isfinite(qz)
    if not finite or abs(q_norm - 1.0) > 1e-3:
        return False, np.empty(0), 0.0
    yaw, thrust = np.float64(f[6]), np.float64(f[7])
    tb0, tb1, tb2 = np.float64(f[8]), np.float64(f[9]), np.float64(f[10])
    use_tb = (m & _THRUST_BODY) != 0
    if use_tb:
        if not (math.isfinite(tb0) and math.isfinite(tb1) and math.isfinite(tb2)) or (
            abs(tb0) > 1.0 or abs(tb1) > 1.0 or abs(tb2) > 1.0
        ):
            return False, np.empty(0), 0.0
    elif not (m & _THR_IGNORE):
        if not math.isfinite(thrust) or not (0.0 <= thrust <= 1.0):
            return False, np.empty(0), 0.0
    fz_scalar = -N[2] * thrust if (not (m & _THR_IGNORE) and multirotor) else 0.0
    if use_tb:
        f0, f1, f2 = N[0] * tb0, N[1] * tb1, N[2] * tb2
    else:
        f0, f1, f2 = 0.0, 0.0, fz_scalar
    yaw_ff = 0.0 if (m & _YAW_IGN) or not math.isfinite(yaw) else yaw
    yaw_ff = -lim_yaw if -lim_yaw > yaw_ff else yaw_ff  # max(yaw_ff, -lim_yaw)
    yaw_ff = lim_yaw if lim_yaw < yaw_ff else yaw_ff  # min(yaw_ff, lim_yaw)
    b = frames.attitude_target_buffer(qw, qx, qy, qz, yaw_ff, f0, f1, f2)
    u0, u1, u2 = f0 / N[0], f1 / N[1], f2 / N[2]
    return True, b, math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)


@njit(**JIT)
def _px4_attitude_of_frame(data, sysid, compid, t_us, N, lim_yaw, multirotor):
    """:func:`_px4_attitude_of_payload` of a datagram ``data`` (bytes) that is one plain MAVLink 2
    SET_ATTITUDE_TARGET (``framing.plain_payload``'s checks: marker, length, unsigned, message id,
    CRC) for system ``sysid`` (or 0) and component ``compid`` (or 0), stamped at or before
    ``t_us``: ``(True, stamp_us, type_mask, b, thrust)``; ``(False, ...)`` for anything else."""
    no = (False, 0, 0, np.empty(0), 0.0)
    p = plain_payload(data, _SAT_ID, _SAT_CRC_EXTRA, SAT_SIZE)  # the checks, the trimmed zeros put back
    if p.size == 0:
        return no
    stamp = np.int64(0)
    for k in range(4):
        stamp |= np.int64(p[SAT_TIME + k]) << (8 * k)
    stamp *= 1000  # time_boot_ms, in us
    ts, tc = p[SAT_TARGET_SYSTEM], p[SAT_TARGET_COMPONENT]
    if (ts != 0 and ts != sysid) or (tc != 0 and tc != compid) or stamp > t_us:
        return no
    ok, b, thrust = _px4_attitude_of_payload(p, N, lim_yaw, multirotor)
    if not ok:
        return no
    return True, stamp, p[SAT_TYPE_MASK], b, thrust


def take_px4_attitude_frame(
    sp: Setpoint, data: bytes, sysid: int, compid: int, t_us: int, t: float, newtons_per_unit_frd: np.ndarray,
    lim_yaw_rad: float, multirotor: bool,
) -> int:  # fmt: skip
    """The daemon's kind of SET_ATTITUDE_TARGET (the attitude, the roll and pitch rates ignored) in
    OFFBOARD, from its whole datagram in one compiled call (``_px4_attitude_of_frame``: the frame's
    checks, the target's and the stamp's): the setpoint's stamp [us] when taken, ``sp`` then as
    :func:`decode_px4_attitude_target` leaves it for that message (to the bit; ``lim_yaw_rad`` is
    its ``MC_YAWRATE_MAX`` in rad/s, ``multirotor`` its ``MAV_TYPE`` in ``MULTIROTOR_TYPES``); -1,
    ``sp`` untouched, for anything else (the decoder's then)."""
    ok, stamp, mask, b, thrust = _px4_attitude_of_frame(
        data, sysid, compid, t_us, newtons_per_unit_frd, lim_yaw_rad, multirotor
    )
    if not ok:
        return -1
    _take(sp, t, mask, b, thrust)
    return stamp


def _take(sp: Setpoint, t: float, mask: int, b: np.ndarray, thrust: float) -> None:
    """``sp`` as :func:`decode_px4_attitude_target` leaves it for the daemon's kind of setpoint."""
    sp.t = t
    sp.type_mask = mask
    sp.kind = "attitude"
    sp.climb_rate = None
    sp.R_p = b[_B_R : _B_R + 9].reshape(3, 3)
    sp.q_ned_frd, sp.omega_p, sp.f_c = b[_B_Q : _B_Q + 4], b[_B_W : _B_W + 3], b[_B_F : _B_F + 3]
    sp.omega_p_dot = np.zeros(3)
    sp.rates_t = -math.inf
    sp.competing_rates = False
    sp.thrust = thrust


def decode_ardupilot_attitude_target(
    sp: Setpoint,
    msg,
    t: float,
    in_guided: bool,
    guid_options: int,
    thrust_max: float,
    climb_up: float,
    climb_down: float,
) -> str | None:
    """ArduCopter's SET_ATTITUDE_TARGET (``GCS_MAVLINK_Copter::handle_message_set_attitude_target``).

    ``thrust_max`` [N] is the thrust of a full throttle along body z; ``climb_up``,
    ``climb_down`` [m/s] the climb-rate range of a thrust read as a climb rate.
    """
    if not in_guided:
        return None  # ArduCopter uses it only in guided modes
    m = msg.type_mask
    if m & _THR_IGNORE:
        return "throttle ignored (ArduCopter needs a thrust or climb rate)"
    rate_bits = m & TYPEMASK_BODY_RATES_IGNORE
    if rate_bits not in (0, TYPEMASK_BODY_RATES_IGNORE):
        return "some but not all body rates ignored"
    use_att = not (m & _ATT_IGNORE)
    q = _quat(msg)
    if use_att and (not np.all(np.isfinite(q)) or abs(np.linalg.norm(q) - 1.0) > 1e-3):
        return "quaternion not finite or not unit"
    if not math.isfinite(msg.thrust):
        return "thrust not finite"
    sp.t = t
    sp.type_mask = m
    sp.kind = "attitude" if use_att else "rates"
    if use_att:
        sp.R_p = frames.R_enu_flu_from_q_ned_frd(q)
        sp.q_ned_frd = q / np.linalg.norm(q)
    if rate_bits == 0:
        _rates(sp, msg, t, False)
    else:
        _no_rates(sp)
    if guid_options & 8:  # "SetAttitudeTarget interprets Thrust As Thrust"
        th = float(np.clip(msg.thrust, -1.0, 1.0))
        sp.f_c = np.array([0.0, 0.0, th * thrust_max])
        sp.climb_rate = None
        sp.thrust = th
    else:  # a climb-rate demand: 0.5 holds the height
        th = float(np.clip(msg.thrust, 0.0, 1.0))
        sp.climb_rate = (th - 0.5) * 2.0 * (climb_up if th >= 0.5 else climb_down)
        sp.thrust = th
    return None


def decode_actuator_target(sp: Setpoint, msg, t: float, in_offboard: bool, n_rotors: int) -> str | None:
    """SET_ACTUATOR_CONTROL_TARGET group 0 as PX4 up to 1.13 took it; ``controls[i]`` = relative thrust of rotor i+1."""
    if msg.group_mlx != 0:
        return f"actuator group {msg.group_mlx} unsupported (only 0)"
    u = np.array(msg.controls[:n_rotors], dtype=float)
    if not np.all(np.isfinite(u)) or u.min() < 0.0 or u.max() > 1.0:
        return "actuator controls not finite or outside [0, 1]"
    sp.t = t
    if in_offboard:
        sp.kind = "actuator"
        sp.u = u
    return None
