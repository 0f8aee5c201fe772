"""The MAVLink edge: ENU/FLU (inside) <-> NED/FRD (MAVLink, PX4, ArduPilot). The only such module.

Inside the project everything is in the paper's frame: world ENU (x east,
y north, z up), body FLU (x forward, y left, z up, along the thrust). MAVLink
speaks NED (x north, y east, z down) and FRD (x forward, y right, z down).
The maps:

* ``T = [[0,1,0],[1,0,0],[0,0,-1]]`` for world vectors: ``p_ned = T p_enu``;
* ``F = diag(1,-1,-1)`` for body vectors: ``w_frd = F w_flu``;
* ``R_ned_frd = T R_enu_flu F``;
* Hamilton quaternions, scalar first: ``q_ned_frd = q_T * q_enu_flu * q_F``, in
  closed form ``sqrt(1/2) (w+z, x+y, x-y, w-z)`` (up to sign).

Every map is its own inverse (``T`` and ``F`` are involutions), so each pair of
functions below shares one implementation; the names say the direction and each
has its own docstring.

The maps of single vectors, quaternions and matrices are written out on Python floats (they
run several times per control period on each side of the link): signs and swaps only, so
they give the numbers the matrix products ``T v``, ``T R F`` give, to the last bit.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..law.geometry import matrix_to_quat_wxyz, quat_wxyz_to_matrix
from ..law.jit import JIT

__all__ = [
    "T_NED_ENU",
    "F_FRD_FLU",
    "ned_from_enu",
    "enu_from_geodetic",
    "enu_from_ned",
    "frd_from_flu",
    "flu_from_frd",
    "R_ned_frd_from_R_enu_flu",
    "R_enu_flu_from_R_ned_frd",
    "q_ned_frd_from_q_enu_flu",
    "q_enu_flu_from_q_ned_frd",
    "q_ned_frd_from_R_enu_flu",
    "R_enu_flu_from_q_ned_frd",
    "euler_ned_frd_from_R_enu_flu",
    "yaw_ned_from_yaw_enu",
    "yaw_enu_from_yaw_ned",
    "quat_ned_frd_from_euler",
    "odometry_ned_frd",
    "odometry_enu_flu",
    "odometry_state",
    "attitude_target_ned_frd",
    "attitude_target_enu_flu",
    "attitude_target_buffer",
]

T_NED_ENU = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
F_FRD_FLU = np.diag([1.0, -1.0, -1.0])
_S = math.sqrt(0.5)


def _floats(v) -> list:
    """The components of a vector (list, tuple or array) as Python floats."""
    return np.asarray(v, dtype=float).tolist()


def ned_from_enu(v_enu) -> np.ndarray:
    """World vector ENU -> NED: ``(n, e, d) = (y, x, -z)``; also (N, 3) arrays."""
    v = np.asarray(v_enu, dtype=float)
    if v.ndim == 1:  # the common case, on floats, without np.stack's cost
        c = v.tolist()
        return np.array((c[1], c[0], -c[2]))
    return np.stack([v[..., 1], v[..., 0], -v[..., 2]], axis=-1)


def enu_from_ned(v_ned) -> np.ndarray:
    """World vector NED -> ENU: ``(e, n, u) = (y, x, -z)`` (``T`` is its own inverse)."""
    return ned_from_enu(v_ned)


def frd_from_flu(v_flu) -> np.ndarray:
    """Body vector FLU -> FRD: ``(x, -y, -z)``; also (N, 3) arrays."""
    v = np.asarray(v_flu, dtype=float)
    if v.ndim == 1:
        c = v.tolist()
        return np.array((c[0], -c[1], -c[2]))
    return np.stack([v[..., 0], -v[..., 1], -v[..., 2]], axis=-1)


def flu_from_frd(v_frd) -> np.ndarray:
    """Body vector FRD -> FLU: ``(x, -y, -z)`` (``F`` is its own inverse)."""
    return frd_from_flu(v_frd)


def R_ned_frd_from_R_enu_flu(R_enu_flu) -> np.ndarray:
    """Attitude matrix (body -> world): ``R_ned_frd = T R_enu_flu F``: rows 0 and 1 swapped, row 2
    and columns 1, 2 negated. (``+ 0.0``: a zero comes out +0.0, as from the matrix product.)"""
    return np.array(_R_ned_frd_rows(np.ascontiguousarray(R_enu_flu, dtype=float)))


def R_enu_flu_from_R_ned_frd(R_ned_frd) -> np.ndarray:
    """Attitude matrix (body -> world): ``R_enu_flu = T R_ned_frd F``."""
    return R_ned_frd_from_R_enu_flu(R_ned_frd)


def q_ned_frd_from_q_enu_flu(q_enu_flu_wxyz) -> np.ndarray:
    """Quaternion (w, x, y, z), body -> world: ``sqrt(1/2) (w+z, x+y, x-y, w-z)``, returned with w >= 0."""
    return _q_map(*_floats(q_enu_flu_wxyz))


@njit(**JIT)
def _q_map_c(w: float, x: float, y: float, z: float) -> tuple[float, float, float, float]:
    """``sqrt(1/2) (w+z, x+y, x-y, w-z)`` with ``w >= 0``: the quaternion map both ways."""
    a, b, c, d = (w + z) * _S, (x + y) * _S, (x - y) * _S, (w - z) * _S
    if a < 0:
        return -a, -b, -c, -d
    return a, b, c, d


def _q_map(w: float, x: float, y: float, z: float) -> np.ndarray:
    return np.array(_q_map_c(w, x, y, z))


@njit(**JIT)
def _R_ned_frd_rows(R):
    """``T R F`` of a 3x3 array, as row tuples: rows 0 and 1 swapped, row 2 and columns 1, 2 negated
    (``+ 0.0``: a zero comes out +0.0, as from the matrix product; :func:`R_ned_frd_from_R_enu_flu`)."""
    return (
        (R[1, 0] + 0.0, -R[1, 1] + 0.0, -R[1, 2] + 0.0),
        (R[0, 0] + 0.0, -R[0, 1] + 0.0, -R[0, 2] + 0.0),
        (-R[2, 0] + 0.0, R[2, 1] + 0.0, R[2, 2] + 0.0),
    )


@njit(**JIT)
def _R_enu_flu_of_unit_q(w, x, y, z):
    """``R_enu_flu`` of a unit quaternion FRD -> NED (:func:`R_enu_flu_from_q_ned_frd` after its norm)."""
    qa = np.empty(4)
    qa[0], qa[1], qa[2], qa[3] = _q_map_c(w, x, y, z)
    return quat_wxyz_to_matrix(qa)


@njit(**JIT)
def odometry_ned_frd(x_enu, v_enu, R_enu_flu, omega_flu, origin_enu):
    """ODOMETRY's numbers of an internal state, in one compiled call (the simulator sends it at 250 Hz):
    ``(x, y, z)`` [m] NED from ``origin_enu``, ``q`` (w, x, y, z) FRD -> NED, the velocity [m/s] in body
    FRD (as PX4 sends it), the rates [rad/s] FRD; 13 floats. The same numbers, to the bit, as
    ``ned_from_enu(x_enu - origin_enu)``, :func:`q_ned_frd_from_R_enu_flu` and :func:`frd_from_flu`; the
    body velocity ``R_ned_frd_from_R_enu_flu(R).T @ ned_from_enu(v_enu)`` summed as numpy's BLAS sums
    a product with a transposed matrix here (from +0.0, left to right), to rounding on any other
    (tests/link/test_frames.py)."""
    e, n, u = x_enu[0] - origin_enu[0], x_enu[1] - origin_enu[1], x_enu[2] - origin_enu[2]
    qe = matrix_to_quat_wxyz(R_enu_flu)
    qw, qx, qy, qz = _q_map_c(qe[0], qe[1], qe[2], qe[3])
    r0, r1, r2 = _R_ned_frd_rows(R_enu_flu)
    vn, ve, vd = v_enu[1], v_enu[0], -v_enu[2]
    # R_ned_frd^T v_ned as numpy's product with the transposed matrix sums it: from +0.0, left to right
    bx = 0.0 + r0[0] * vn + r1[0] * ve + r2[0] * vd
    by = 0.0 + r0[1] * vn + r1[1] * ve + r2[1] * vd
    bz = 0.0 + r0[2] * vn + r1[2] * ve + r2[2] * vd
    return n, e, -u, qw, qx, qy, qz, bx, by, bz, omega_flu[0], -omega_flu[1], -omega_flu[2]


@njit(**JIT)
def odometry_enu_flu(qw, qx, qy, qz, x_ned, y_ned, z_ned, vx, vy, vz, wx_frd, wy_frd, wz_frd):
    """The internal state of a received ODOMETRY's numbers (q FRD -> NED, position NED, velocity as
    sent, rates FRD), in one compiled call: ``(ok, R_enu_flu, R_ned_frd, x_enu, omega_flu)``; ``ok`` is
    False for a non-finite number or a quaternion of norm <= 0.5 (then the rest is unset). The same
    numbers, to the bit, as :func:`R_enu_flu_from_q_ned_frd`, :func:`R_ned_frd_from_R_enu_flu`,
    :func:`enu_from_ned` and :func:`flu_from_frd` (tests/link/test_frames.py). The velocity is left
    to the caller: in body FRD it needs ``R_ned_frd @ v``, numpy's product."""
    R_ned = np.empty((3, 3))
    x_enu = np.empty(3)
    w_flu = np.empty(3)
    n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)  # numpy's dot of four: left to right
    finite = (
        math.isfinite(qw) and math.isfinite(qx) and math.isfinite(qy) and math.isfinite(qz)
        and math.isfinite(x_ned) and math.isfinite(y_ned) and math.isfinite(z_ned)
        and math.isfinite(vx) and math.isfinite(vy) and math.isfinite(vz)
        and math.isfinite(wx_frd) and math.isfinite(wy_frd) and math.isfinite(wz_frd)
    )  # fmt: skip
    if not (finite and n > 0.5):
        return False, np.empty((3, 3)), R_ned, x_enu, w_flu
    R = _R_enu_flu_of_unit_q(qw / n, qx / n, qy / n, qz / n)
    rows = _R_ned_frd_rows(R)
    for i in range(3):
        R_ned[i, 0], R_ned[i, 1], R_ned[i, 2] = rows[i]
    x_enu[0], x_enu[1], x_enu[2] = y_ned, x_ned, -z_ned
    w_flu[0], w_flu[1], w_flu[2] = wx_frd, -wy_frd, -wz_frd
    return True, R, R_ned, x_enu, w_flu


# the state buffer odometry_state fills: offsets of its parts (ENU/FLU, SI)
ODOM_X_LOCAL, ODOM_X, ODOM_V, ODOM_R, ODOM_OMEGA, ODOM_SIZE = 0, 3, 6, 9, 18, 21


@njit(**JIT)
def odometry_state(qw, qx, qy, qz, x_ned, y_ned, z_ned, vx, vy, vz, wx_frd, wy_frd, wz_frd, body_velocity, origin_enu):
    """A received ODOMETRY's numbers as the daemon's state in one compiled call: ``(ok, s)``, ``s``
    (``ODOM_SIZE``,) a new buffer holding the position ENU in the local frame (``ODOM_X_LOCAL``) and
    from ``origin_enu`` (``ODOM_X``), the velocity ENU (``ODOM_V``; sent in body FRD when
    ``body_velocity``, else NED), ``R_enu_flu`` row by row (``ODOM_R``) and the rates FLU
    (``ODOM_OMEGA``). ``ok`` as :func:`odometry_enu_flu`'s (then ``s`` is unset). The same numbers, to
    the bit, as :func:`odometry_enu_flu` followed by numpy's ``R_ned_frd @ v`` (here ``np.dot``, the
    same BLAS product), :func:`enu_from_ned` and the subtraction of the origin
    (tests/link/test_frames.py)."""
    s = np.empty(ODOM_SIZE)
    ok, R, R_ned, x_enu, w_flu = odometry_enu_flu(
        qw, qx, qy, qz, x_ned, y_ned, z_ned, vx, vy, vz, wx_frd, wy_frd, wz_frd
    )
    if not ok:
        return False, s
    v = np.empty(3)
    v[0], v[1], v[2] = vx, vy, vz
    v_ned = np.dot(R_ned, v) if body_velocity else v
    s[ODOM_V], s[ODOM_V + 1], s[ODOM_V + 2] = v_ned[1], v_ned[0], -v_ned[2]
    for i in range(3):
        s[ODOM_X_LOCAL + i] = x_enu[i]
        s[ODOM_X + i] = x_enu[i] - origin_enu[i]
        s[ODOM_OMEGA + i] = w_flu[i]
        for j in range(3):
            s[ODOM_R + 3 * i + j] = R[i, j]
    return True, s


# ODOMETRY's payload as MAVLink 2 sends it (fields by size): time_usec, then x, y, z, q (4), vx, vy,
# vz and the three rates as float32 from byte 8, the covariances, then frame_id and child_frame_id
ODOM_WIRE_FLOATS, ODOM_WIRE_FRAME_ID, ODOM_WIRE_CHILD_FRAME_ID = 8, 228, 229


@njit(**JIT)
def odometry_state_of_payload(payload, body_velocity, origin_enu):
    """:func:`odometry_state` of an ODOMETRY payload (uint8, as on the wire, at least 60 bytes: its
    13 numbers from x to yawspeed as little-endian float32 from ``ODOM_WIRE_FLOATS``) in one compiled
    call: each float32 read as the double it is, so the same ``(ok, s)`` to the bit as the decoded
    message's fields handed to :func:`odometry_state`."""
    bits = np.empty(13, np.uint32)
    for i in range(13):
        o = ODOM_WIRE_FLOATS + 4 * i
        bits[i] = payload[o] | (payload[o + 1] << 8) | (payload[o + 2] << 16) | (payload[o + 3] << 24)
    f = bits.view(np.float32)  # the IEEE bits, whatever the machine's byte order
    x, y, z, qw, qx, qy, qz = f[0], f[1], f[2], f[3], f[4], f[5], f[6]
    vx, vy, vz, wx, wy, wz = f[7], f[8], f[9], f[10], f[11], f[12]
    return odometry_state(
        np.float64(qw), np.float64(qx), np.float64(qy), np.float64(qz), np.float64(x), np.float64(y),
        np.float64(z), np.float64(vx), np.float64(vy), np.float64(vz), np.float64(wx), np.float64(wy),
        np.float64(wz), body_velocity, origin_enu,
    )  # fmt: skip


@njit(**JIT)
def attitude_target_ned_frd(R_p, omega_p_flu, f_c_flu):
    """An attitude setpoint's numbers for SET_ATTITUDE_TARGET in one compiled call: ``q`` (w, x, y,
    z) FRD -> NED of ``R_p`` (ENU/FLU), the body rates [rad/s] and the body force [N] in FRD; 10
    floats. The same numbers, to the bit, as :func:`q_ned_frd_from_R_enu_flu` and :func:`frd_from_flu`."""
    qe = matrix_to_quat_wxyz(R_p)
    qw, qx, qy, qz = _q_map_c(qe[0], qe[1], qe[2], qe[3])
    w, f = omega_p_flu, f_c_flu
    return qw, qx, qy, qz, w[0], -w[1], -w[2], f[0], -f[1], -f[2]


@njit(**JIT)
def attitude_target_enu_flu(qw, qx, qy, qz, yaw_rate_frd, fx_frd, fy_frd, fz_frd):
    """A received SET_ATTITUDE_TARGET's numbers inside, in one compiled call: ``(R_p, q_unit,
    omega_p, f_c)``, the attitude ``R_enu_flu`` of the quaternion (FRD -> NED, normalised first),
    the unit quaternion itself (NED/FRD), the yaw rate about body z as ``omega_p`` [rad/s, FLU] and
    the body force [N, FRD] in FLU. The same numbers, to the bit, as :func:`R_enu_flu_from_q_ned_frd`,
    ``q / |q|`` and :func:`flu_from_frd`."""
    n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)  # numpy's dot of four: left to right
    q_unit = np.empty(4)
    q_unit[0], q_unit[1], q_unit[2], q_unit[3] = qw / n, qx / n, qy / n, qz / n
    R_p = _R_enu_flu_of_unit_q(q_unit[0], q_unit[1], q_unit[2], q_unit[3])
    omega_p = np.empty(3)
    omega_p[0], omega_p[1], omega_p[2] = 0.0, -0.0, -yaw_rate_frd
    f_c = np.empty(3)
    f_c[0], f_c[1], f_c[2] = fx_frd, -fy_frd, -fz_frd
    return R_p, q_unit, omega_p, f_c


# the buffer attitude_target_buffer fills: offsets of its parts
ATT_R_P, ATT_Q, ATT_OMEGA_P, ATT_F_C, ATT_SIZE = 0, 9, 13, 16, 19


@njit(**JIT)
def attitude_target_buffer(qw, qx, qy, qz, yaw_rate_frd, fx_frd, fy_frd, fz_frd):
    """:func:`attitude_target_enu_flu`'s four arrays in one new buffer (``ATT_SIZE``,): ``R_p`` row by
    row (``ATT_R_P``), the unit quaternion (``ATT_Q``), ``omega_p`` (``ATT_OMEGA_P``), ``f_c``
    (``ATT_F_C``); the same numbers (one array to hand back instead of four)."""
    R_p, q_unit, omega_p, f_c = attitude_target_enu_flu(qw, qx, qy, qz, yaw_rate_frd, fx_frd, fy_frd, fz_frd)
    b = np.empty(ATT_SIZE)
    for i in range(3):
        for j in range(3):
            b[ATT_R_P + 3 * i + j] = R_p[i, j]
        b[ATT_OMEGA_P + i] = omega_p[i]
        b[ATT_F_C + i] = f_c[i]
    for i in range(4):
        b[ATT_Q + i] = q_unit[i]
    return b


def q_enu_flu_from_q_ned_frd(q_ned_frd_wxyz) -> np.ndarray:
    """Quaternion (w, x, y, z), body -> world, NED/FRD -> ENU/FLU (the same closed form), w >= 0."""
    return q_ned_frd_from_q_enu_flu(q_ned_frd_wxyz)


def q_ned_frd_from_R_enu_flu(R_enu_flu) -> np.ndarray:
    """The MAVLink quaternion (w, x, y, z), FRD -> NED, of an internal attitude."""
    return _q_map(*matrix_to_quat_wxyz(np.ascontiguousarray(R_enu_flu, dtype=float)).tolist())


def R_enu_flu_from_q_ned_frd(q_ned_frd_wxyz) -> np.ndarray:
    """The internal attitude ``R_enu_flu`` of a MAVLink quaternion (normalised first)."""
    q = np.asarray(q_ned_frd_wxyz, dtype=float)
    n = math.sqrt(q.dot(q))  # np.linalg.norm's own sum (a BLAS dot): the same bits
    w, x, y, z = q.tolist()
    return _R_enu_flu_of_unit_q(w / n, x / n, y / n, z / n)


def euler_ned_frd_from_R_enu_flu(R_enu_flu) -> tuple[float, float, float]:
    """``(roll, pitch, yaw)`` [rad] of the NED/FRD attitude, ZYX (aerospace) convention (for MAVLink ATTITUDE)."""
    R = R_ned_frd_from_R_enu_flu(R_enu_flu)
    roll = math.atan2(R[2, 1], R[2, 2])
    pitch = -math.asin(max(-1.0, min(1.0, R[2, 0])))
    yaw = math.atan2(R[1, 0], R[0, 0])
    return roll, pitch, yaw


def quat_ned_frd_from_euler(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Quaternion (w, x, y, z) FRD -> NED from ZYX Euler angles [rad] (as MAVSDK builds it)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )


def yaw_ned_from_yaw_enu(yaw_enu: float) -> float:
    """Heading of a level vehicle: ``psi_ned = pi/2 - psi_enu``, wrapped to (-pi, pi]."""
    a = math.pi / 2 - yaw_enu
    return math.atan2(math.sin(a), math.cos(a))


def yaw_enu_from_yaw_ned(yaw_ned: float) -> float:
    """Heading of a level vehicle: ``psi_enu = pi/2 - psi_ned``, wrapped to (-pi, pi]."""
    return yaw_ned_from_yaw_enu(yaw_ned)


def enu_from_geodetic(origin, lat: float, lon: float, alt: float) -> np.ndarray:
    """ENU [m] of (lat, lon, alt AMSL) around ``origin`` = (lat, lon, alt): a local tangent plane
    (equirectangular, the WGS-84 radii at the origin; metres of error within a kilometre)."""
    a, e2 = 6378137.0, 6.69437999014e-3
    phi = math.radians(origin[0])
    s2 = math.sin(phi) ** 2
    r_n = a / math.sqrt(1 - e2 * s2)  # prime vertical
    r_m = a * (1 - e2) / (1 - e2 * s2) ** 1.5  # meridian
    return np.array([
        math.radians(lon - origin[1]) * r_n * math.cos(phi),
        math.radians(lat - origin[0]) * r_m,
        alt - origin[2],
    ])  # fmt: skip
