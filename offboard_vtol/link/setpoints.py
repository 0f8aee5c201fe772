"""Setpoint encoders: the law's output as the MAVLink message one autopilot and mode expects.

Every encoder takes the law's output in the paper's frame (``R_p`` ENU/FLU, ``omega_p``
FLU [rad/s], ``f_c`` FLU [N]) and returns one message, converted through
:mod:`frames`. ``time_boot_ms`` is the autopilot time of the state sample the setpoint
answers (``t_us``, the sample's autopilot time [us], kept an integer), so a lockstep
simulator can match them.

* :func:`px4_attitude`: SET_ATTITUDE_TARGET with ``q = R_p``, the yaw rate of ``omega_p``
  as PX4's yaw feed-forward (unless ``rates=False``), the roll and pitch rates ignored, and
  the thrust: the scalar normalised thrust for a coplanar vehicle, ``thrust_body`` (bit
  ``THRUST_BODY_SET``) for a tilted one, newtons turned into PX4's normalised units with
  the per-axis map ``newtons_per_unit_frd``. PX4 v1.14/v1.15 given an attitude *and* roll
  and pitch rates publishes a second rate setpoint, with the scalar ``thrust`` only, beside
  its attitude controller's (``MavlinkReceiver::handle_message_set_attitude_target``): the
  two alternate, and with ``thrust_body`` every other control cycle has no thrust
  (measured on v1.15.2 with ``vtol-sim hil``). So the roll and pitch rates never go.
* :func:`ardupilot_attitude`: SET_ATTITUDE_TARGET with the scalar thrust as a fraction
  of ``thrust_max`` (ArduCopter with GUID_OPTIONS bit 3), the rates ignored.
* :func:`actuator_controls`: SET_ACTUATOR_CONTROL_TARGET group 0, relative rotor thrusts.
* :func:`px4_idle`: level attitude at the current heading, zero thrust (before arming).
* :func:`position_target`: SET_POSITION_TARGET_LOCAL_NED with the reference's position,
  velocity, acceleration, yaw and yaw rate (``--mode position``: the autopilot's own
  position controller flies the trajectory, the baseline the law is compared with).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..law.geometry import expm_so3, rot_z
from ..law.jit import JIT
from . import frames
from .dialect import (
    SAT_Q,
    SAT_SIZE,
    SAT_TARGET_COMPONENT,
    SAT_TARGET_SYSTEM,
    SAT_THRUST_BODY,
    SAT_TIME,
    SAT_TYPE_MASK,
    TYPEMASK_BODY_RATES_IGNORE,
    mavlink,
    plain_v2,
)
from .framing import V2_OVERHEAD, frame_v2

__all__ = [
    "px4_attitude",
    "px4_attitude_packed",
    "px4_attitude_mask",
    "px4_attitude_payload",
    "packed_attitude_target",
    "PackedAttitudeTarget",
    "ardupilot_attitude",
    "actuator_controls",
    "px4_idle",
    "position_target",
    "time_boot_ms",
]

_THRUST_BODY = mavlink.ATTITUDE_TARGET_TYPEMASK_THRUST_BODY_SET
_NO_THRUST_BODY = (0.0, 0.0, 0.0)
_ROLL_PITCH_IGNORE = (
    mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE | mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
)


def time_boot_ms(t_us: int) -> int:
    """Autopilot time [us] as MAVLink's uint32 milliseconds (the sample's own ``time_boot_ms``)."""
    return (int(t_us) // 1000) & 0xFFFFFFFF


def px4_attitude(
    t_us: int,
    target: int,
    R_p,
    omega_p,
    f_c_flu,
    newtons_per_unit_frd,
    coplanar: bool,
    rates: bool = True,
    thrust_gain: float = 1.0,
    lead_s=None,
):
    """PX4's SET_ATTITUDE_TARGET for the law's ``(R_p, omega_p, f_c)``.

    ``lead_s`` (body FLU, seconds per axis, or None): send ``R_p Exp(lead_s * omega_p)`` instead of
    ``R_p``. PX4's attitude controller is a P loop, ``rate_sp = K e`` with ``e`` the attitude error,
    and takes no roll/pitch rate feed-forward; an attitude advanced by ``omega_p / K`` makes it ask
    for ``omega_p`` when the vehicle is on ``R_p`` (``lead_s = (1/MC_ROLL_P, 1/MC_PITCH_P, 0)``).

    ``rates``: send ``omega_p``'s yaw rate (FRD) as PX4's yaw feed-forward (``yaw_sp_move_rate``);
    the roll and pitch rates are always ignored (type_mask bits 1 and 2, see the module's notes).
    ``thrust_gain`` is the hover-thrust estimate: the vehicle delivers ``thrust_gain``
    times the force the map assumes, so the normalised thrust is divided by it.
    """
    return px4_attitude_packed(
        t_us, target, R_p, omega_p, f_c_flu, newtons_per_unit_frd, coplanar, rates, thrust_gain, lead_s
    ).message()


_NO_LEAD = np.zeros(3)
_SAT = mavlink.MAVLink_set_attitude_target_message
_FLT_MAX = float(np.finfo(np.float32).max)
_FRAME = np.empty(SAT_SIZE + V2_OVERHEAD, np.uint8)
_SAT_FIELD = {name: i for i, name in enumerate(_SAT.fieldnames)}  # its constructor's order


class PackedAttitudeTarget:
    """PX4's SET_ATTITUDE_TARGET as :func:`px4_attitude_packed` made it: its payload packed in the
    same compiled call as its numbers, framed by :meth:`pack` in one more (``link/framing.frame_v2``)
    for an unsigned MAVLink 2 encoder; any other encoder packs :meth:`message`. The same bytes, either
    way, as :func:`px4_attitude`'s message packs (tests/link/test_setpoints.py)."""

    __slots__ = ("args", "payload")

    def __init__(self, args: tuple, payload):
        self.args, self.payload = args, payload  # the message's arguments; the payload, or None

    def get_type(self) -> str:
        return "SET_ATTITUDE_TARGET"

    def __getattr__(self, name: str):  # the message's fields, as px4_attitude's message holds them
        i = _SAT_FIELD.get(name)
        if i is None:
            raise AttributeError(name)
        return self.args[i]

    def message(self):
        """The pymavlink message, the same as :func:`px4_attitude`'s."""
        return _SAT(*self.args)

    def pack(self, mav, force_mavlink1: bool = False) -> bytes:
        if self.payload is None or force_mavlink1 or not plain_v2(mav):
            return self.message().pack(mav, force_mavlink1=force_mavlink1)
        out = _FRAME  # copied out at once: one buffer serves every frame
        n = frame_v2(self.payload, SAT_SIZE, mav.seq, mav.srcSystem, mav.srcComponent, _SAT.id, _SAT.crc_extra, out)
        return out[:n].tobytes()


def px4_attitude_packed(
    t_us: int,
    target: int,
    R_p,
    omega_p,
    f_c_flu,
    newtons_per_unit_frd,
    coplanar: bool,
    rates: bool = True,
    thrust_gain: float = 1.0,
    lead_s=None,
) -> PackedAttitudeTarget:
    """:func:`px4_attitude`'s message with its payload packed in the compiled call that computes its
    numbers (the daemon's 250 Hz setpoint): a :class:`PackedAttitudeTarget`, which any link sends as
    it sends a message. A number no float32 holds (a yaw rate beyond 3.4e38 rad/s) leaves the packing
    to pymavlink, which refuses it."""
    mask = px4_attitude_mask(coplanar, rates)
    ms = time_boot_ms(t_us)
    payload = np.empty(SAT_SIZE, np.uint8)
    *numbers, ok = _px4_attitude_payload(
        np.ascontiguousarray(R_p, dtype=float),
        np.asarray(omega_p, dtype=float),
        np.asarray(f_c_flu, dtype=float),
        _NO_LEAD if lead_s is None else np.asarray(lead_s, dtype=float),
        lead_s is not None,
        np.asarray(newtons_per_unit_frd, dtype=float),
        float(thrust_gain),
        bool(coplanar),
        bool(rates),
        ms,
        target,
        mask,
        payload,
    )
    return packed_attitude_target(ms, target, mask, coplanar, numbers, payload if ok else None)


def px4_attitude_mask(coplanar: bool, rates: bool = True) -> int:
    """:func:`px4_attitude`'s type_mask: roll and pitch rates ignored (all rates without ``rates``),
    ``thrust_body`` set for a tilted vehicle."""
    mask = _ROLL_PITCH_IGNORE if rates else TYPEMASK_BODY_RATES_IGNORE
    return mask if coplanar else mask | _THRUST_BODY


def packed_attitude_target(ms: int, target: int, mask: int, coplanar: bool, numbers, payload) -> PackedAttitudeTarget:
    """The :class:`PackedAttitudeTarget` of ``_px4_attitude_payload``'s ``numbers`` (``qw, qx, qy,
    qz, yaw_rate, thrust, t0, t1, t2``) and its ``payload`` (None: pymavlink packs the message)."""
    qw, qx, qy, qz, yaw_rate, thrust, t0, t1, t2 = numbers
    tb = _NO_THRUST_BODY if coplanar else (t0, t1, t2)
    args = (ms, target, 1, mask, [qw, qx, qy, qz], 0.0, 0.0, yaw_rate, thrust, tb)
    return PackedAttitudeTarget(args, payload)


@njit(**JIT)
def _px4_attitude_payload(
    R_p, omega_p_flu, f_c_flu, lead_s, use_lead, newtons_per_unit_frd, thrust_gain, coplanar, rates, ms, target, mask,
    out,
):  # fmt: skip
    """:func:`_px4_attitude_numbers` and, in ``out`` (uint8, ``SAT_SIZE``), the SET_ATTITUDE_TARGET payload
    pymavlink packs of them (fields by size, little-endian, each double rounded to float32 as
    ``struct`` rounds it); ``ok`` False when a number is finite but beyond float32 (``struct``
    refuses those: the payload is then not to be used)."""
    qw, qx, qy, qz, yaw_rate, thrust, t0, t1, t2 = _px4_attitude_numbers(
        R_p, omega_p_flu, f_c_flu, lead_s, use_lead, newtons_per_unit_frd, thrust_gain, coplanar, rates
    )
    if coplanar:
        b0, b1, b2 = 0.0, 0.0, 0.0
    else:
        b0, b1, b2 = t0, t1, t2
    vals = np.array([qw, qx, qy, qz, 0.0, 0.0, yaw_rate, thrust, b0, b1, b2])
    ok = 0 <= target <= 255
    for v in vals:
        if math.isfinite(v) and abs(v) > _FLT_MAX:
            ok = False
    bits = vals.astype(np.float32).view(np.uint32)
    for k in range(4):
        out[SAT_TIME + k] = (ms >> (8 * k)) & 0xFF
    for i in range(11):
        o = SAT_Q + 4 * i if i < 8 else SAT_THRUST_BODY + 4 * (i - 8)  # q, the rates, thrust; thrust_body
        b = int(bits[i])
        for k in range(4):
            out[o + k] = (b >> (8 * k)) & 0xFF
    out[SAT_TARGET_SYSTEM] = target & 0xFF
    out[SAT_TARGET_COMPONENT] = 1
    out[SAT_TYPE_MASK] = mask & 0xFF
    return qw, qx, qy, qz, yaw_rate, thrust, t0, t1, t2, ok


px4_attitude_payload = _px4_attitude_payload  # for compiled callers (the daemon's cycle, app/cycle.py)


@njit(**JIT)
def _px4_attitude_numbers(
    R_p, omega_p_flu, f_c_flu, lead_s, use_lead, newtons_per_unit_frd, thrust_gain, coplanar, rates
):
    """:func:`px4_attitude`'s numbers in one compiled call: ``q`` (w, x, y, z) FRD -> NED of ``R_p``
    (advanced by ``Exp(lead_s * omega_p_flu)`` when ``use_lead``), the yaw rate FRD (0 unless ``rates``),
    the scalar thrust (coplanar; else 0) and ``thrust_body`` (tilted; else zeros). The same numbers,
    to the bit, as numpy's ``R_p @ expm_so3(lead_s * omega_p)`` (here ``np.dot``, the same BLAS
    product), :func:`frames.attitude_target_ned_frd` and ``min(max(x, lo), hi)`` on Python floats
    (tests/link/test_setpoints.py)."""
    N = newtons_per_unit_frd
    if use_lead:
        R_p = np.dot(R_p, expm_so3(lead_s * omega_p_flu))  # the P loop's lead
    qw, qx, qy, qz, _, _, yaw_rate, fx, fy, fz = frames.attitude_target_ned_frd(R_p, omega_p_flu, f_c_flu)
    if not rates:
        yaw_rate = 0.0
    fx, fy, fz = fx / thrust_gain, fy / thrust_gain, fz / thrust_gain
    if coplanar:
        return qw, qx, qy, qz, yaw_rate, _clip(-fz / N[2], 0.0, 1.0), 0.0, 0.0, 0.0
    return (
        qw,
        qx,
        qy,
        qz,
        yaw_rate,
        0.0,
        _clip(fx / N[0], -1.0, 1.0),
        _clip(fy / N[1], -1.0, 1.0),
        _clip(fz / N[2], -1.0, 1.0),
    )


@njit(**JIT)
def _clip(x: float, lo: float, hi: float) -> float:
    """``min(max(x, lo), hi)`` of Python floats, which ``np.clip`` of one float gives too (NaN stays NaN)."""
    y = lo if lo > x else x  # max(x, lo): x unless lo is larger
    return hi if hi < y else y  # min(y, hi): y unless hi is smaller


def ardupilot_attitude(t_us: int, target: int, R_p, f_c_flu, thrust_max: float, thrust_gain: float = 1.0):
    """ArduCopter's SET_ATTITUDE_TARGET: the attitude and the thrust along body z as a fraction of
    ``thrust_max`` (rates ignored: ArduCopter takes all three or none)."""
    q = list(frames.q_ned_frd_from_R_enu_flu(R_p))
    thrust = float(np.clip(f_c_flu[2] / thrust_gain / thrust_max, 0.0, 1.0))
    return mavlink.MAVLink_set_attitude_target_message(
        time_boot_ms(t_us), target, 1, TYPEMASK_BODY_RATES_IGNORE, q, 0.0, 0.0, 0.0, thrust, _NO_THRUST_BODY
    )


def actuator_controls(t_us: int, target: int, u):
    """SET_ACTUATOR_CONTROL_TARGET group 0: ``u[i]`` the relative thrust of rotor i+1 in [0, 1]."""
    u = list(u)
    return mavlink.MAVLink_set_actuator_control_target_message(int(t_us), 0, target, 1, u + [0.0] * (8 - len(u)))


def px4_idle(t_us: int, target: int, yaw_enu: float, coplanar: bool):
    """Level attitude at heading ``yaw_enu`` [rad, ENU], zero thrust (the stream before arming)."""
    q = list(frames.q_ned_frd_from_R_enu_flu(rot_z(yaw_enu)))
    rates_ignored = TYPEMASK_BODY_RATES_IGNORE
    if coplanar:
        return mavlink.MAVLink_set_attitude_target_message(
            time_boot_ms(t_us), target, 1, rates_ignored, q, 0.0, 0.0, 0.0, 0.0, _NO_THRUST_BODY
        )
    return mavlink.MAVLink_set_attitude_target_message(
        time_boot_ms(t_us), target, 1, rates_ignored | _THRUST_BODY, q, 0.0, 0.0, 0.0, 0.0, _NO_THRUST_BODY
    )


def position_target(t_us: int, target: int, x_local_enu, v_enu, a_enu, psi: float, psi_dot: float):
    """SET_POSITION_TARGET_LOCAL_NED (MAV_FRAME_LOCAL_NED, nothing ignored: type_mask 0) for a
    reference position in the autopilot's local frame [m, ENU], its velocity [m/s] and
    acceleration [m/s^2] (ENU), and the heading ``psi`` [rad, ENU] and its rate [rad/s]."""
    p, v, a = frames.ned_from_enu(x_local_enu), frames.ned_from_enu(v_enu), frames.ned_from_enu(a_enu)
    return mavlink.MAVLink_set_position_target_local_ned_message(
        time_boot_ms(t_us),
        target,
        1,
        mavlink.MAV_FRAME_LOCAL_NED,
        0,
        *(float(c) for c in p),
        *(float(c) for c in v),
        *(float(c) for c in a),
        frames.yaw_ned_from_yaw_enu(psi),
        -float(psi_dot),  # ENU/FLU yaw rate about up -> NED about down
    )
