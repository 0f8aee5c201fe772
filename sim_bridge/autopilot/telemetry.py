"""Telemetry: each stream's message built from the simulated vehicle, in NED/FRD through ``frames``.

:data:`ENCODERS` maps a stream name to a function of the :class:`~sim_bridge.autopilot.front.Autopilot`
returning the message. Latitude and longitude come from the home position by PX4's own
projection (:func:`sim_bridge.earth.geodetic_from_ned`, the one ``vtol-sim hil`` serves to real
PX4); the magnetometer sees a fixed field pointing north and down.
"""

from __future__ import annotations

import math
import sys

import numpy as np
from numba import njit

from offboard_vtol.law.jit import JIT
from offboard_vtol.link import frames
from offboard_vtol.link.dialect import mavlink, plain_v2
from offboard_vtol.link.framing import V2_OVERHEAD, frame_v2

from ..earth import geodetic_from_ned
from ..plant import S_R, S_V, S_W, S_X
from .modes import Mode

__all__ = ["ENCODERS", "PACKERS", "SENSORS", "heartbeat", "encode", "packed_odometry"]


# MAV_SYS_STATUS_SENSOR bits reported present, enabled and healthy
SENSORS = (
    mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | mavlink.MAV_SYS_STATUS_SENSOR_3D_MAG
    | mavlink.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | mavlink.MAV_SYS_STATUS_SENSOR_GPS
    | mavlink.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
    | mavlink.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
    | mavlink.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
    | mavlink.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
    | mavlink.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    | mavlink.MAV_SYS_STATUS_PREARM_CHECK
)
MAG_FIELD_ENU = np.array([0.0, 0.21, -0.43])  # gauss: north and down
_NO_COVARIANCE = (math.nan,) * 21  # ODOMETRY's covariances: unknown (a tuple: every message may share it)
# ODOMETRY's frame and child frame (PX4 sends the velocity in body FRD), and its fields after the
# numbers: both covariances, reset counter, estimator type, quality
_ODOM_FRAMES = (mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_BODY_FRD)
_ODOM_TAIL = (_NO_COVARIANCE, _NO_COVARIANCE, 0, mavlink.MAV_ESTIMATOR_TYPE_VIO, 100)


def _local_ned(ap):
    """Position and velocity in the local frame (NED from ``ap.local_origin_enu``, PX4's EKF origin)."""
    s = ap.sim
    return frames.ned_from_enu(s.x - ap.local_origin_enu), frames.ned_from_enu(s.v)


def heartbeat(ap):
    status = mavlink.MAV_STATE_STANDBY
    if ap.armed:
        status = mavlink.MAV_STATE_CRITICAL if ap.failsafe else mavlink.MAV_STATE_ACTIVE
    pers = ap.personality
    return mavlink.MAVLink_heartbeat_message(
        pers.mav_type, pers.autopilot, pers.base_mode(ap.mode, ap.armed), pers.custom_mode(ap.mode), status, 3
    )


def _attitude(ap):
    roll, pitch, yaw = frames.euler_ned_frd_from_R_enu_flu(ap.sim.R)
    w = frames.frd_from_flu(ap.sim.omega)
    return mavlink.MAVLink_attitude_message(ap.time_boot_ms, roll, pitch, yaw, w[0], w[1], w[2])


def _attitude_quaternion(ap):
    q = frames.q_ned_frd_from_R_enu_flu(ap.sim.R)
    w = frames.frd_from_flu(ap.sim.omega)
    return mavlink.MAVLink_attitude_quaternion_message(
        ap.time_boot_ms, q[0], q[1], q[2], q[3], w[0], w[1], w[2], [0.0, 0.0, 0.0, 0.0]
    )


def _local_position_ned(ap):
    p, v = _local_ned(ap)
    return mavlink.MAVLink_local_position_ned_message(ap.time_boot_ms, p[0], p[1], p[2], v[0], v[1], v[2])


def _odometry(ap):
    s = ap.sim
    if _ODOM_LITTLE_ENDIAN and _odometry_head(s.s, ap.local_origin_enu, ap.time_usec, _ODOM_PAYLOAD):
        return StateOdometry(_ODOM_PAYLOAD.tobytes())
    return _odometry_message(ap)  # a number no float32 holds: pymavlink's packing says so (and drops it)


def _odometry_message(ap):
    """ODOMETRY as pymavlink builds it, field by field (what :class:`StateOdometry` packs the same as)."""
    s = ap.sim
    x, y, z, qw, qx, qy, qz, vx, vy, vz, p, q, r = frames.odometry_ned_frd(s.x, s.v, s.R, s.omega, ap.local_origin_enu)
    return mavlink.MAVLink_odometry_message(
        ap.time_usec, *_ODOM_FRAMES, x, y, z, [qw, qx, qy, qz], vx, vy, vz, p, q, r, *_ODOM_TAIL
    )


# ODOMETRY's payload (233 bytes): time_usec (8), 13 float32 from x to yawspeed (52), the two covariances
# (42 float32) and frame_id, child_frame_id, reset_counter, estimator_type, quality (5); the simulator's
# are constant after the first 60 bytes: those are pymavlink's own packing of them, written once.
_ODOM_HEAD = 60
_ODOM_PAYLOAD = np.frombuffer(
    bytearray(
        mavlink.MAVLink_odometry_message.unpacker.pack(
            0, *([0.0] * 13), *_NO_COVARIANCE, *_NO_COVARIANCE, *_ODOM_FRAMES, *_ODOM_TAIL[2:]
        )
    ),
    dtype=np.uint8,
)  # fmt: skip
_ODOM_LITTLE_ENDIAN = sys.byteorder == "little"  # MAVLink's byte order is the machine's: the views below copy


@njit(**JIT)
def _odometry_head(s, origin_enu, time_usec, out):
    """ODOMETRY's first 60 payload bytes of the plant's state vector ``s`` into ``out`` in one compiled
    call: ``time_usec`` and :func:`frames.odometry_ned_frd`'s 13 numbers as float32, rounded to nearest
    as ``struct`` packs them. False (``out`` untouched) for a finite number that rounds to an
    infinite float32, which ``struct`` refuses to pack."""
    nums = frames.odometry_ned_frd(
        s[S_X : S_X + 3], s[S_V : S_V + 3], s[S_R : S_R + 9].reshape((3, 3)), s[S_W : S_W + 3], origin_enu
    )
    f = np.empty(13, np.float32)
    for i in range(13):
        f[i] = nums[i]
        if math.isinf(f[i]) and not math.isinf(nums[i]):
            return False
    t = np.empty(1, np.uint64)
    t[0] = time_usec
    out[0:8] = t.view(np.uint8)
    out[8:_ODOM_HEAD] = f.view(np.uint8)
    return True


_ODOM_ID, _ODOM_CRC_EXTRA = mavlink.MAVLINK_MSG_ID_ODOMETRY, mavlink.MAVLink_odometry_message.crc_extra
_ODOM_FRAME = np.zeros(len(_ODOM_PAYLOAD) + V2_OVERHEAD, dtype=np.uint8)


@njit(**JIT)
def _odometry_packed(s, origin_enu, time_usec, seq, sysid, compid, payload, out):
    """:func:`_odometry_head` and the frame (:func:`~offboard_vtol.link.framing.frame_v2`) in one
    compiled call: the frame's length in ``out``, or 0 (``out`` untouched) where the head refuses."""
    if not _odometry_head(s, origin_enu, time_usec, payload):
        return 0
    return frame_v2(payload, payload.shape[0], seq, sysid, compid, _ODOM_ID, _ODOM_CRC_EXTRA, out)


def packed_odometry(ap, mav) -> bytes | None:
    """ODOMETRY's MAVLink 2 frame (the wire's bytes: local NED, body FRD) as
    ``pack_frame(mav, encode("ODOMETRY", ap))`` packs it (``mav``'s ids and
    sequence number, which the caller then advances: ``Port.send_packed``), its payload and frame
    in one compiled call, without a message object. None where that way is the one: ``mav`` signs or
    writes MAVLink 1 (``plain_v2``), the machine is big-endian, a number no float32 holds."""
    if not (_ODOM_LITTLE_ENDIAN and plain_v2(mav)):
        return None
    s = ap.sim
    n = _odometry_packed(s.s, ap.local_origin_enu, ap.time_usec, mav.seq, mav.srcSystem, mav.srcComponent,
                        _ODOM_PAYLOAD, _ODOM_FRAME)  # fmt: skip
    return _ODOM_FRAME[:n].tobytes() if n else None


class StateOdometry(mavlink.MAVLink_odometry_message):
    """ODOMETRY holding its payload as packed from the plant's state (:func:`_odometry_head`): the same
    bytes as :func:`_odometry_message`'s packing, without its 62 fields on the way. The fields are
    there when read, decoded from the payload as a receiver decodes them."""

    def __init__(self, payload: bytes):
        mavlink.MAVLink_message.__init__(self, self.id, self.msgname)
        self._fieldnames = self.fieldnames
        self._instance_field = self.instance_field
        self._instance_offset = self.instance_offset
        self._wire_payload = payload

    def pack(self, mav, force_mavlink1: bool = False) -> bytes:
        return self._pack(mav, self.crc_extra, self._wire_payload, force_mavlink1=force_mavlink1)

    def __getattr__(self, name: str):
        if name not in self.fieldnames:
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        t = self.unpacker.unpack(self.__dict__["_wire_payload"])
        values = (t[0], t[56], t[57], *t[1:4], list(t[4:8]), *t[8:14], list(t[14:35]), list(t[35:56]), *t[58:61])
        for field, value in zip(self.fieldnames, values):
            self.__dict__[field] = value
        return self.__dict__[name]


def _highres_imu(ap):
    s = ap.sim
    a_world = s.acceleration() + np.array([0.0, 0.0, s.g])  # specific force, world ENU
    acc = frames.frd_from_flu(s.R.T @ a_world)
    sd = s.settings.mismatch.sensors.accel  # m/s^2, the accelerometer's noise (sim.mismatch.sensors)
    if sd:
        acc = acc + s.rng.normal(scale=sd, size=3)
    w = frames.frd_from_flu(s.omega)
    mag = frames.frd_from_flu(s.R.T @ MAG_FIELD_ENU)
    alt = ap.home[2] + s.x[2]
    pressure = 1013.25 * (1 - 2.25577e-5 * alt) ** 5.25588
    return mavlink.MAVLink_highres_imu_message(
        ap.time_usec,
        acc[0],
        acc[1],
        acc[2],
        w[0],
        w[1],
        w[2],
        mag[0],
        mag[1],
        mag[2],
        pressure,
        0.0,
        alt,
        25.0,
        0x1FFF,
        0,
    )


def _world_ned(ap):
    """Position (from home, the world's origin) and velocity, NED: what GPS and global positions are of."""
    s = ap.sim
    return frames.ned_from_enu(s.x), frames.ned_from_enu(s.v)


def _global_position_int(ap):
    p, v = _world_ned(ap)
    lat, lon, alt = geodetic_from_ned(ap.home, p)
    _, _, yaw = frames.euler_ned_frd_from_R_enu_flu(ap.sim.R)
    hdg = int(round(math.degrees(yaw) % 360.0 * 100)) % 36000
    return mavlink.MAVLink_global_position_int_message(
        ap.time_boot_ms,
        int(round(lat * 1e7)),
        int(round(lon * 1e7)),
        int(round(alt * 1000)),
        int(round(-p[2] * 1000)),
        int(round(v[0] * 100)),
        int(round(v[1] * 100)),
        int(round(v[2] * 100)),
        hdg,
    )


def _gps_raw_int(ap):
    p, v = _world_ned(ap)
    lat, lon, alt = geodetic_from_ned(ap.home, p)
    gs = math.hypot(v[0], v[1])
    cog = int(round(math.degrees(math.atan2(v[1], v[0])) % 360.0 * 100)) % 36000 if gs > 0.1 else 65535
    return mavlink.MAVLink_gps_raw_int_message(
        ap.time_usec,
        3,
        int(round(lat * 1e7)),
        int(round(lon * 1e7)),
        int(round(alt * 1000)),
        80,
        120,
        int(round(gs * 100)),
        cog,
        12,
    )


def _sys_status(ap):
    c = ap.counters
    health = SENSORS if ap.commander.ready else SENSORS & ~mavlink.MAV_SYS_STATUS_PREARM_CHECK
    health |= mavlink.MAV_SYS_STATUS_GEOFENCE  # no fence, so never breached (MAVProxy said "fence breach")
    return mavlink.MAVLink_sys_status_message(
        SENSORS, SENSORS, health, 200, 16200, 1000, 100, 0, c["bad_crc"] + c["bad_frame"], 0, 0, 0, 0
    )


def _extended_sys_state(ap):
    if ap.sim.on_ground:
        ls = mavlink.MAV_LANDED_STATE_ON_GROUND
    elif ap.mode is Mode.TAKEOFF:
        ls = mavlink.MAV_LANDED_STATE_TAKEOFF
    elif ap.mode is Mode.LAND:
        ls = mavlink.MAV_LANDED_STATE_LANDING
    else:
        ls = mavlink.MAV_LANDED_STATE_IN_AIR
    return mavlink.MAVLink_extended_sys_state_message(mavlink.MAV_VTOL_STATE_UNDEFINED, ls)


def _attitude_target(ap):
    sp = ap.sp
    w = frames.frd_from_flu(sp.omega_p)
    mask = sp.type_mask if sp.kind != "position" else 0  # ATTITUDE_TARGET's mask is 8 bits; PX4 sends 0
    return mavlink.MAVLink_attitude_target_message(
        ap.time_boot_ms, mask, list(sp.q_ned_frd), w[0], w[1], w[2], sp.thrust
    )


def _actuator_output_status(ap):
    s = ap.sim
    rel = (s.rotor_speeds / s.nominal.omega_max) ** 2  # relative thrust of each rotor
    return mavlink.MAVLink_actuator_output_status_message(ap.time_usec, s.n, list(rel) + [0.0] * (32 - s.n))


def _battery_status(ap):
    cells = [4050] * 4 + [65535] * 6
    return mavlink.MAVLink_battery_status_message(
        0, mavlink.MAV_BATTERY_FUNCTION_ALL, mavlink.MAV_BATTERY_TYPE_LIPO, 2500, cells, 1000, -1, -1, 100
    )


def _system_time(ap):
    return mavlink.MAVLink_system_time_message(int(ap.wall_epoch * 1e6) + ap.t_us, ap.time_boot_ms)


def _home_position(ap):
    """Home (the world's origin, where the vehicle boots) and its position in the local frame."""
    lat, lon, alt = ap.home
    x, y, z = frames.ned_from_enu(-ap.local_origin_enu)
    return mavlink.MAVLink_home_position_message(
        int(round(lat * 1e7)),
        int(round(lon * 1e7)),
        int(round(alt * 1000)),
        float(x),
        float(y),
        float(z),
        [1.0, 0.0, 0.0, 0.0],
        0.0,
        0.0,
        0.0,
        ap.time_usec,
    )


def _mission_current(ap):
    return ap.mission.current_message(ap.mode is Mode.MISSION)


def _timesync(ap):
    return mavlink.MAVLink_timesync_message(0, ap.t_us * 1000)


ENCODERS = {
    "HEARTBEAT": heartbeat,
    "ATTITUDE": _attitude,
    "ATTITUDE_QUATERNION": _attitude_quaternion,
    "LOCAL_POSITION_NED": _local_position_ned,
    "ODOMETRY": _odometry,
    "HIGHRES_IMU": _highres_imu,
    "GLOBAL_POSITION_INT": _global_position_int,
    "GPS_RAW_INT": _gps_raw_int,
    "SYS_STATUS": _sys_status,
    "EXTENDED_SYS_STATE": _extended_sys_state,
    "ATTITUDE_TARGET": _attitude_target,
    "ACTUATOR_OUTPUT_STATUS": _actuator_output_status,
    "BATTERY_STATUS": _battery_status,
    "SYSTEM_TIME": _system_time,
    "HOME_POSITION": _home_position,
    "TIMESYNC": _timesync,
    "MISSION_CURRENT": _mission_current,
}
"""Stream name -> encoder(autopilot) -> message."""

MSG_IDS = {name: getattr(mavlink, f"MAVLINK_MSG_ID_{name}") for name in ENCODERS}


def encode(name: str, ap):
    """Telemetry message ``name`` from the autopilot's current state."""
    return ENCODERS[name](ap)


PACKERS = {"ODOMETRY": packed_odometry}
"""Stream name -> packer(autopilot, mav) -> the frame :func:`encode`'s message packs to with
``mav``, or None (then that message is the way): the streams of every control period."""
