"""A PX4-like autopilot around the simulated vehicle: modes, arming, offboard, failsafe.

Pure logic: messages come in through :meth:`Autopilot.handle` (decoded
pymavlink messages, with the link they came from), time moves through
:meth:`Autopilot.tick`, replies and telemetry go out through ``link.send``.
No sockets and no clock here (see :mod:`sim_bridge.server`). PX4's behaviour is
taken from ``shared/reference/mavlink.md``; the deviations are listed in
:data:`DEVIATIONS`.

Onboard control
---------------
Hold, Position, Takeoff and Land fly the project's own
:class:`offboard_vtol.Controller` (static planner, the gains of
``configs/controllers/onboard.yaml``) on a smooth
:class:`~offboard_vtol.trajectories.Transfer` reference. Offboard attitude
setpoints (q, body rates, thrust) are tracked with the paper's torque law
eq:cont_torque, ``R_p`` = the setpoint attitude, ``omega_p`` = the setpoint
rates (zero when ignored), and ``omega_p_dot`` = the backward difference of
successive rate setpoints (zero when the rates are ignored), then allocated to
the rotors with the vehicle's mixer.
"""
from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from offboard_vtol import Controller, frames
from offboard_vtol import mavlink_ext  # noqa: F401  (thrust_body, PROTOCOL_VERSION)
from offboard_vtol.attitude import torque
from offboard_vtol.mixer import px4_thrust_scale
from offboard_vtol.trajectories import Transfer

from . import px4
from .px4 import Mode

log = logging.getLogger("vtol-sim")

__all__ = ["Autopilot", "DEVIATIONS", "ONBOARD_RATES", "NORMAL_RATES"]

DEVIATIONS = [
    "COM_OBL_RC_ACT is applied as is (0 Position, 4 Land, 5 Hold; others fall back to Hold): "
    "there is no RC, so PX4's NAV_RCL_ACT (Return) substitution is not modelled and Return mode is not flown.",
    "SET_ATTITUDE_TARGET with attitude and rates: the rates are a full feed-forward omega_p of "
    "eq:cont_torque (PX4 uses only the yaw rate).",
    "SET_ACTUATOR_CONTROL_TARGET (group 0) is accepted as in PX4 <= 1.13, with controls[i] the "
    "relative thrust of rotor i+1 in [0, 1] (PX4 mixed group 0 as roll/pitch/yaw/thrust).",
    "Out-of-range or non-unit setpoints are rejected and counted (PX4 copies them unchecked).",
]

# PX4 default stream rates [Hz] (Mavlink::configure_streams_to_default); onboard = the API link
ONBOARD_RATES = {"HEARTBEAT": 1.0, "ATTITUDE": 100.0, "ATTITUDE_QUATERNION": 50.0,
                 "LOCAL_POSITION_NED": 30.0, "ODOMETRY": 30.0, "HIGHRES_IMU": 50.0,
                 "GLOBAL_POSITION_INT": 50.0, "GPS_RAW_INT": 10.0, "SYS_STATUS": 5.0,
                 "EXTENDED_SYS_STATE": 5.0, "ATTITUDE_TARGET": 10.0, "ACTUATOR_OUTPUT_STATUS": 10.0,
                 "BATTERY_STATUS": 0.5, "SYSTEM_TIME": 1.0, "HOME_POSITION": 0.5, "TIMESYNC": 10.0}
NORMAL_RATES = {"HEARTBEAT": 1.0, "ATTITUDE": 15.0, "ATTITUDE_QUATERNION": 10.0,
                "LOCAL_POSITION_NED": 1.0, "GLOBAL_POSITION_INT": 5.0, "GPS_RAW_INT": 5.0,
                "SYS_STATUS": 1.0, "EXTENDED_SYS_STATE": 1.0, "ATTITUDE_TARGET": 2.0,
                "ACTUATOR_OUTPUT_STATUS": 1.0, "BATTERY_STATUS": 0.5, "HOME_POSITION": 0.5}
MSG_IDS = {name: getattr(mavlink, f"MAVLINK_MSG_ID_{name}") for name in ONBOARD_RATES}

R_EARTH = 6378137.0   # m, flat-earth map around home (equirectangular)
MULTIROTOR_TYPES = {2, 3, 4, 13, 14, 15}   # MAV_TYPE values whose thrust is -z (fill_thrust)

# MAV_SYS_STATUS_SENSOR bits
SENSORS = (mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO | mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL
           | mavlink.MAV_SYS_STATUS_SENSOR_3D_MAG | mavlink.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
           | mavlink.MAV_SYS_STATUS_SENSOR_GPS | mavlink.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
           | mavlink.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
           | mavlink.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
           | mavlink.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL | mavlink.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
           | mavlink.MAV_SYS_STATUS_PREARM_CHECK)


@dataclass
class Setpoint:
    """The last offboard setpoint, in the paper's frame."""

    kind: str = ""                       # "" | attitude | rates | actuator
    t: float = -math.inf                 # s, sim time of arrival (proof of life)
    R_p: np.ndarray = field(default_factory=lambda: np.eye(3))
    omega_p: np.ndarray = field(default_factory=lambda: np.zeros(3))       # rad/s, FLU
    omega_p_dot: np.ndarray = field(default_factory=lambda: np.zeros(3))   # rad/s^2, FLU
    f_c: np.ndarray = field(default_factory=lambda: np.zeros(3))           # N, FLU
    u: np.ndarray = field(default_factory=lambda: np.zeros(6))             # relative rotor thrust
    rates_t: float = -math.inf
    type_mask: int = 0
    q_ned_frd: np.ndarray = field(default_factory=lambda: np.array([1.0, 0, 0, 0]))
    thrust: float = 0.0


class Autopilot:
    """The PX4 personality of the simulator for one vehicle instance."""

    def __init__(self, vehicle_sim, onboard_gains, instance: int = 0, home=(47.397742, 8.545594, 488.0),
                 wall_epoch: float | None = None):
        self.sim = vehicle_sim
        self.vehicle = vehicle_sim.vehicle
        self.instance = instance
        self.sysid = 1 + instance
        self.compid = 1
        self.home = tuple(float(h) for h in home)
        self.params = px4.default_params(self.vehicle, instance, vehicle_sim.nominal)
        self.newtons_per_unit_frd = px4_thrust_scale(vehicle_sim.nominal)   # N per unit normalised thrust, FRD x, y, z
        self.gains = onboard_gains
        self.ref = Transfer((0.0, 0.0, 0.0))
        self.ctrl = Controller(self.vehicle, onboard_gains, self.ref, planner="static", g=vehicle_sim.g)
        self.J = np.array(self.vehicle.J)
        self.K_R = np.array(onboard_gains.K_R)
        self.K_omega = np.array(onboard_gains.K_omega)
        self.mode = Mode.HOLD
        self.armed = False
        self.t = 0.0                       # s, simulated time since boot
        self.wall_epoch = time.time() if wall_epoch is None else wall_epoch
        self.armed_since = 0.0
        self.landed_since = 0.0
        self.took_off = False
        self.sp = Setpoint()
        self.failsafe = False
        self.counters = {"bad_crc": 0, "bad_frame": 0, "truncated": 0, "unknown_msg": 0,
                         "wrong_target": 0, "bad_setpoint": 0, "rejected_commands": 0}
        self._last_bad_sp_text = -math.inf
        self.links = []
        self.statustexts: list[str] = []    # the last ones, for logs and tests
        self.idle_speed = self.sim.nominal.omega_max * math.sqrt(0.05)   # rotor idle when landed, armed
        self._last_cmd: dict = {}
        self.sim.ground = True

    # ------------------------------------------------------------------ helpers
    @property
    def time_boot_ms(self) -> int:
        return int(self.t * 1000.0) & 0xFFFFFFFF

    @property
    def time_usec(self) -> int:
        return int(self.t * 1e6)

    @property
    def landed(self) -> bool:
        return self.sim.on_ground

    def add_link(self, link) -> None:
        self.links.append(link)

    def broadcast(self, msg) -> None:
        for link in self.links:
            link.send(msg)

    def statustext(self, text: str, severity: int = mavlink.MAV_SEVERITY_WARNING) -> None:
        log.info("STATUSTEXT %s", text)
        self.statustexts = (self.statustexts + [text])[-50:]
        self.broadcast(mavlink.MAVLink_statustext_message(severity, text[:50].encode(), 0, 0))

    def _ack(self, link, msg, command: int, result: int) -> None:
        if result != mavlink.MAV_RESULT_ACCEPTED:
            self.counters["rejected_commands"] += 1
        link.send(mavlink.MAVLink_command_ack_message(command, result, 0, 0, msg.get_srcSystem(),
                                                      msg.get_srcComponent()))

    def _target_ok(self, msg) -> bool:
        ts = getattr(msg, "target_system", 0)
        tc = getattr(msg, "target_component", 0)
        if ts not in (0, self.sysid) or tc not in (0, self.compid):
            self.counters["wrong_target"] += 1
            log.debug("%s for %d/%d dropped (we are %d/%d)", msg.get_type(), ts, tc, self.sysid, self.compid)
            return False
        return True

    def counters_text(self) -> str:
        c = self.counters
        return ("rx errors: crc %d frame %d trunc %d unknown %d target %d setpoint %d rejected %d"
                % (c["bad_crc"], c["bad_frame"], c["truncated"], c["unknown_msg"], c["wrong_target"],
                   c["bad_setpoint"], c["rejected_commands"]))

    # ------------------------------------------------------------------ state in MAVLink terms
    def state_ned(self):
        """``(pos_ned, vel_ned, q_ned_frd, omega_frd)`` of the true state."""
        s = self.sim
        return (frames.ned_from_enu(s.x), frames.ned_from_enu(s.v),
                frames.q_ned_frd_from_R_enu_flu(s.R), frames.frd_from_flu(s.omega))

    def geodetic(self, pos_ned):
        lat0, lon0, alt0 = self.home
        lat = lat0 + math.degrees(pos_ned[0] / R_EARTH)
        lon = lon0 + math.degrees(pos_ned[1] / (R_EARTH * math.cos(math.radians(lat0))))
        return lat, lon, alt0 - pos_ned[2]

    # ------------------------------------------------------------------ modes
    def _hold_here(self) -> None:
        yaw = math.atan2(self.sim.R[1, 0], self.sim.R[0, 0])
        self.ref.retarget(self.t, self.sim.x.copy(), 1.0, start=self.sim.x.copy(), yaw=yaw)
        self.ctrl.reset()

    def set_mode(self, mode: Mode, reason: str = "") -> None:
        if mode is self.mode:
            return
        prev, self.mode = self.mode, mode
        log.info("mode %s -> %s%s", prev.label, mode.label, f" ({reason})" if reason else "")
        if mode in (Mode.HOLD, Mode.POSCTL):
            self._hold_here()
        elif mode is Mode.TAKEOFF:
            self._hold_here()
            target = self.sim.x.copy()
            target[2] = self._takeoff_alt
            self.ref.retarget(self.t, target, float(self.params["MPC_TKO_SPEED"]), start=self.sim.x.copy())
        elif mode is Mode.LAND:
            self._hold_here()
            target = self.sim.x.copy()
            target[2] = -1.0     # through the ground: the contact stops the descent
            self.ref.retarget(self.t, target, float(self.params["MPC_LAND_SPEED"]), start=self.sim.x.copy())
        if mode is not Mode.OFFBOARD:
            self.failsafe = self.failsafe and mode is not prev

    _takeoff_alt = 2.5

    def offboard_signal(self) -> bool:
        return self.t - self.sp.t < float(self.params["COM_OF_LOSS_T"])

    def arm(self, force: bool = False) -> str | None:
        """Arm; returns the reason for a refusal or None."""
        if self.armed:
            return None
        if not self.landed:
            return "Arming denied: vehicle not landed"
        if self.mode is Mode.LAND:
            return "Arming denied: not in a mode that allows arming (Land)"
        if self.mode is Mode.OFFBOARD and not self.offboard_signal():
            return "Arming denied: no offboard signal"
        self.armed = True
        self.armed_since = self.t
        self.took_off = False
        self.failsafe = False
        if self.mode in (Mode.HOLD, Mode.POSCTL):
            self._hold_here()
        log.info("armed at t = %.3f s", self.t)
        return None

    def disarm(self, force: bool = False, reason: str = "") -> str | None:
        if not self.armed:
            return None
        if not self.landed and not force:
            return "Disarming denied: not landed"
        self.armed = False
        self.sim.command_rotors(np.zeros(self.sim.n))
        log.info("disarmed at t = %.3f s%s", self.t, f" ({reason})" if reason else "")
        if self.mode is not Mode.HOLD:
            self.set_mode(Mode.HOLD, "disarmed")
        return None

    # ------------------------------------------------------------------ incoming messages
    def handle(self, msg, link) -> None:
        name = msg.get_type()
        fn = getattr(self, f"_on_{name}", None)
        if fn is not None:
            fn(msg, link)

    def _on_HEARTBEAT(self, msg, link) -> None:
        link.peer_heartbeat = self.t

    def _on_COMMAND_LONG(self, msg, link) -> None:
        if not self._target_ok(msg):
            return
        self._command(msg, link, msg.command, [msg.param1, msg.param2, msg.param3, msg.param4,
                                               msg.param5, msg.param6, msg.param7])

    def _on_COMMAND_INT(self, msg, link) -> None:
        if not self._target_ok(msg):
            return
        self._command(msg, link, msg.command, [msg.param1, msg.param2, msg.param3, msg.param4,
                                               float(msg.x), float(msg.y), msg.z])

    def _command(self, msg, link, cmd: int, p: list) -> None:
        A, T, D, U = (mavlink.MAV_RESULT_ACCEPTED, mavlink.MAV_RESULT_TEMPORARILY_REJECTED,
                      mavlink.MAV_RESULT_DENIED, mavlink.MAV_RESULT_UNSUPPORTED)
        if cmd == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
            a = round(p[0]) if math.isfinite(p[0]) else -1
            force = round(p[1]) == 21196 if math.isfinite(p[1]) else False
            if a == 1:
                why = self.arm(force)
            elif a == 0:
                why = self.disarm(force, "commanded")
            else:
                self.statustext("Unsupported ARM_DISARM param")
                self.counters["rejected_commands"] += 1
                return
            if why:
                self.statustext(why)
            self._ack(link, msg, cmd, T if why else A)
        elif cmd == mavlink.MAV_CMD_DO_SET_MODE:
            self._set_mode_request(msg, link, cmd, p[0], p[1], p[2])
        elif cmd == mavlink.MAV_CMD_NAV_TAKEOFF:
            if not self.armed:
                self.statustext("Takeoff denied: disarmed")
                self._ack(link, msg, cmd, T)
                return
            # param7 is AMSL; NaN (MAVSDK) or a value below home (pymavlink's 0) means MIS_TAKEOFF_ALT
            alt = p[6] - self.home[2] if math.isfinite(p[6]) else -1.0
            self._takeoff_alt = alt if alt > 0.5 else float(self.params["MIS_TAKEOFF_ALT"])
            self.mode = Mode.HOLD if self.mode is Mode.TAKEOFF else self.mode
            self.set_mode(Mode.TAKEOFF, "commanded")
            self._ack(link, msg, cmd, A)
        elif cmd == mavlink.MAV_CMD_NAV_LAND:
            self.set_mode(Mode.LAND, "commanded")
            self._ack(link, msg, cmd, A)
        elif cmd in (mavlink.MAV_CMD_NAV_LOITER_UNLIM,):
            self.set_mode(Mode.HOLD, "commanded")
            self._ack(link, msg, cmd, A)
        elif cmd == mavlink.MAV_CMD_REQUEST_MESSAGE:
            mid = int(p[0]) if math.isfinite(p[0]) else -1
            out = self._requested(mid)
            if out is None:
                self.statustext(f"REQUEST_MESSAGE {mid}: denied")
                self._ack(link, msg, cmd, D)
            else:
                link.send(out)
                self._ack(link, msg, cmd, A)
        elif cmd == mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            link.send(self._requested(mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION))
            self._ack(link, msg, cmd, A)
        elif cmd == mavlink.MAV_CMD_REQUEST_PROTOCOL_VERSION:
            link.send(self._requested(mavlink.MAVLINK_MSG_ID_PROTOCOL_VERSION))
            self._ack(link, msg, cmd, A)
        elif cmd == mavlink.MAV_CMD_GET_HOME_POSITION:
            link.send(self._requested(mavlink.MAVLINK_MSG_ID_HOME_POSITION))
            self._ack(link, msg, cmd, A)
        elif cmd == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
            mid = int(p[0]) if math.isfinite(p[0]) else -1
            name = next((n for n, i in MSG_IDS.items() if i == mid), None)
            if name is None:
                self.statustext(f"SET_MESSAGE_INTERVAL {mid}: no such stream")
                self._ack(link, msg, cmd, mavlink.MAV_RESULT_FAILED)
                return
            link.set_interval(name, p[1])
            self._ack(link, msg, cmd, A)
        else:
            self.statustext(f"command {cmd} unsupported")
            self._ack(link, msg, cmd, U)

    def _on_SET_MODE(self, msg, link) -> None:
        if msg.target_system not in (0, self.sysid):
            self.counters["wrong_target"] += 1
            return
        cm = msg.custom_mode
        self._set_mode_request(msg, link, mavlink.MAV_CMD_DO_SET_MODE, msg.base_mode,
                               (cm >> 16) & 0xFF, (cm >> 24) & 0xFF)

    def _set_mode_request(self, msg, link, cmd, base, main, sub) -> None:
        A, T = mavlink.MAV_RESULT_ACCEPTED, mavlink.MAV_RESULT_TEMPORARILY_REJECTED
        if not (math.isfinite(base) and int(base) & px4.CUSTOM_MODE_ENABLED):
            self.statustext("Unsupported mode request (custom mode flag not set)")
            self._ack(link, msg, cmd, T)
            return
        mode = px4.decode_custom_mode(int(main), int(sub)) if math.isfinite(main) and math.isfinite(sub) else None
        if mode is None:
            self.statustext(f"Unsupported main mode {main:g} sub {sub:g}")
            self._ack(link, msg, cmd, T)
            return
        if mode is Mode.OFFBOARD and not self.offboard_signal():
            self.statustext("Switching to Offboard is currently not available: no offboard signal")
            self._ack(link, msg, cmd, T)
            return
        if mode is Mode.TAKEOFF:
            if not self.armed:
                self.statustext("Takeoff denied: disarmed")
                self._ack(link, msg, cmd, T)
                return
            self._takeoff_alt = float(self.params["MIS_TAKEOFF_ALT"])
        self.set_mode(mode, "commanded")
        self._ack(link, msg, cmd, A)

    # -- offboard setpoints
    def _bad_setpoint(self, why: str) -> None:
        self.counters["bad_setpoint"] += 1
        if self.t - self._last_bad_sp_text >= 1.0:     # one STATUSTEXT per second at most
            self._last_bad_sp_text = self.t
            self.statustext(f"Offboard setpoint rejected: {why}")

    def _on_SET_ATTITUDE_TARGET(self, msg, link) -> None:
        if not self._target_ok(msg) or int(self.params["MAV_FWDEXTSP"]) != 1:
            return
        m = msg.type_mask
        use_att = not (m & 128)
        use_rates = not (m & 1) and not (m & 2)
        use_tb = bool(m & 32)
        q = np.array(msg.q, dtype=float)
        if use_att:
            if not np.all(np.isfinite(q)) or abs(np.linalg.norm(q) - 1.0) > 1e-3:
                return self._bad_setpoint("quaternion not finite or not unit")
        rates = np.array([msg.body_roll_rate, msg.body_pitch_rate, msg.body_yaw_rate], dtype=float)
        if use_rates and not np.all(np.isfinite(rates[:2])):
            return self._bad_setpoint("body rates not finite")
        tb = np.array(getattr(msg, "thrust_body", [0.0, 0.0, 0.0]), dtype=float)
        if use_tb and use_att:
            if not np.all(np.isfinite(tb)) or np.abs(tb).max() > 1.0:
                return self._bad_setpoint("thrust_body not finite or outside [-1, 1]")
        elif not (m & 64):
            if not math.isfinite(msg.thrust) or not (0.0 <= msg.thrust <= 1.0):
                return self._bad_setpoint("thrust not finite or outside [0, 1]")
        if not (use_att or use_rates):
            return
        self.sp.t = self.t                                # proof of life, in every mode
        if self.mode is not Mode.OFFBOARD:
            return
        sp = self.sp
        sp.type_mask = m
        sp.kind = "attitude" if use_att else "rates"
        if use_att:
            sp.R_p = frames.R_enu_flu_from_q_ned_frd(q)
            sp.q_ned_frd = q / np.linalg.norm(q)
        if use_rates:
            r = rates.copy()
            if m & 4 or not math.isfinite(r[2]):
                r[2] = 0.0
            w = frames.flu_from_frd(r)
            dt = self.t - sp.rates_t
            sp.omega_p_dot = np.clip((w - sp.omega_p) / dt, -50.0, 50.0) if 0 < dt < 0.5 else np.zeros(3)
            sp.omega_p = w
            sp.rates_t = self.t
        else:
            sp.omega_p = np.zeros(3)
            sp.omega_p_dot = np.zeros(3)
            sp.rates_t = -math.inf
        # thrust (FRD, normalised) -> newtons (FLU)
        N = self.newtons_per_unit_frd
        if use_tb and use_att:
            f_frd = N * tb
        elif not (m & 64) and int(self.params["MAV_TYPE"]) in MULTIROTOR_TYPES:
            f_frd = np.array([0.0, 0.0, -N[2] * msg.thrust])   # fill_thrust: thrust_body[2] = -thrust
        else:
            f_frd = np.zeros(3)                                # ignored throttle or GENERIC: zero thrust
        sp.f_c = frames.flu_from_frd(f_frd)
        sp.thrust = float(np.linalg.norm(f_frd / N))

    def _on_SET_ACTUATOR_CONTROL_TARGET(self, msg, link) -> None:
        if not self._target_ok(msg):
            return
        if msg.group_mlx != 0:
            return self._bad_setpoint(f"actuator group {msg.group_mlx} unsupported (only 0)")
        u = np.array(msg.controls[:self.sim.n], dtype=float)
        if not np.all(np.isfinite(u)) or u.min() < 0.0 or u.max() > 1.0:
            return self._bad_setpoint("actuator controls not finite or outside [0, 1]")
        self.sp.t = self.t
        if self.mode is not Mode.OFFBOARD:
            return
        self.sp.kind = "actuator"
        self.sp.u = u

    def _on_PARAM_REQUEST_LIST(self, msg, link) -> None:
        if not self._target_ok(msg):
            return
        for i, p in self.params:
            link.send(self._param_msg(i, p))

    def _on_PARAM_REQUEST_READ(self, msg, link) -> None:
        if not self._target_ok(msg):
            return
        key = msg.param_index if msg.param_index >= 0 else _pid(msg.param_id)
        hit = self.params.get(key)
        if hit is None:
            self.statustext(f"param {key} unknown")
            return
        link.send(self._param_msg(*hit))

    def _on_PARAM_SET(self, msg, link) -> None:
        if not self._target_ok(msg):
            return
        name = _pid(msg.param_id)
        hit = self.params.get(name)
        if hit is None:
            self.statustext(f"param {name} unknown")
            return
        try:
            value = px4.decode_param(msg.param_value, hit[1].ptype)
            hit = self.params.set(name, value)
        except ValueError as e:
            self.statustext(f"param set rejected: {e}")
        link.send(self._param_msg(*hit))

    def _param_msg(self, index, p):
        return mavlink.MAVLink_param_value_message(p.name.encode(), px4.encode_param(p.value, p.ptype),
                                                   p.ptype, len(self.params), index)

    def _on_MISSION_REQUEST_LIST(self, msg, link) -> None:
        if not self._target_ok(msg):
            return
        link.send(mavlink.MAVLink_mission_count_message(msg.get_srcSystem(), msg.get_srcComponent(), 0,
                                                        getattr(msg, "mission_type", 0)))

    def _on_TIMESYNC(self, msg, link) -> None:
        if msg.tc1 == 0:
            link.send(mavlink.MAVLink_timesync_message(int(self.t * 1e9), msg.ts1))

    def _on_PING(self, msg, link) -> None:
        if msg.target_system == 0:
            link.send(mavlink.MAVLink_ping_message(msg.time_usec, msg.seq, msg.get_srcSystem(),
                                                   msg.get_srcComponent()))

    # ------------------------------------------------------------------ requested messages
    def _requested(self, mid: int):
        if mid == mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            caps = (mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
                    | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                    | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
                    | mavlink.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
                    | mavlink.MAV_PROTOCOL_CAPABILITY_FLIGHT_TERMINATION | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2)
            ver = (1 << 24) | (14 << 16) | (0 << 8) | 255     # 1.14.0 "official"
            return mavlink.MAVLink_autopilot_version_message(caps, ver, 0, 0, 0, b"\0" * 8, b"\0" * 8,
                                                             b"\0" * 8, 0, 0, 1000 + self.sysid - 1)
        if mid == mavlink.MAVLINK_MSG_ID_PROTOCOL_VERSION:
            return mavlink.MAVLink_protocol_version_message(200, 100, 200, b"\0" * 8, b"\0" * 8)
        if mid == mavlink.MAVLINK_MSG_ID_HOME_POSITION:
            return self._msg_HOME_POSITION()
        if mid == mavlink.MAVLINK_MSG_ID_STATUSTEXT:
            # the counters, in two texts of at most 50 characters (sent first, then this one)
            c = self.counters
            first = "rx errors: crc %d frame %d trunc %d unknown %d" % (
                c["bad_crc"], c["bad_frame"], c["truncated"], c["unknown_msg"])
            self.broadcast(mavlink.MAVLink_statustext_message(mavlink.MAV_SEVERITY_INFO, first.encode(), 0, 0))
            second = "rx errors: target %d setpoint %d rejected %d" % (
                c["wrong_target"], c["bad_setpoint"], c["rejected_commands"])
            return mavlink.MAVLink_statustext_message(mavlink.MAV_SEVERITY_INFO, second.encode(), 0, 0)
        return None

    # ------------------------------------------------------------------ time
    def tick(self, dt: float) -> None:
        """One control period: failsafes, auto-disarm, mode logic, the control output."""
        s = self.sim
        # landed state bookkeeping
        if not s.on_ground:
            if self.armed:
                self.took_off = True
            self.landed_since = self.t
        # offboard loss failsafe
        if self.mode is Mode.OFFBOARD and not self.offboard_signal():
            act = int(self.params["COM_OBL_RC_ACT"])
            fb = {0: Mode.POSCTL, 4: Mode.LAND, 5: Mode.HOLD}.get(act, Mode.HOLD)
            self.statustext(f"Failsafe: offboard signal lost, switching to {fb.label}",
                            mavlink.MAV_SEVERITY_CRITICAL)
            self.set_mode(fb, "offboard loss")
            self.failsafe = True
        # auto-disarm
        if self.armed and s.on_ground:
            prflt = float(self.params["COM_DISARM_PRFLT"])
            land = float(self.params["COM_DISARM_LAND"])
            if not self.took_off and prflt > 0 and self.t - self.armed_since > prflt and self.mode is not Mode.OFFBOARD:
                self.statustext("Auto-disarm: no takeoff")
                self.disarm(True, "no takeoff")
            elif self.took_off and land > 0 and self.t - self.landed_since > land and self.mode is not Mode.OFFBOARD:
                self.statustext("Auto-disarm: landed")
                self.disarm(True, "landed")
            elif self.took_off and land > 0 and self.t - self.landed_since > land and self.mode is Mode.OFFBOARD \
                    and self.sp.f_c[2] < 0.2 * self.vehicle.mass * s.g and self.sp.kind == "attitude":
                self.disarm(True, "landed in offboard")
        # takeoff complete -> Hold
        if self.mode is Mode.TAKEOFF and self.t >= self.ref.duration and abs(s.x[2] - self._takeoff_alt) < 0.15:
            self.set_mode(Mode.HOLD, "takeoff complete")
        self._control(dt)

    def _control(self, dt: float) -> None:
        s = self.sim
        if not self.armed:
            s.command_rotors(np.zeros(s.n))
            return
        if self.mode is Mode.OFFBOARD:
            sp = self.sp
            if sp.kind == "actuator":
                s.command_rotors(s.nominal.omega_max * np.sqrt(sp.u[:s.n]))
                return
            if sp.kind == "attitude":
                tau, *_ = torque(s.R.copy(), s.omega.copy(), sp.R_p, sp.omega_p, sp.omega_p_dot, self.J,
                                 self.K_R, self.K_omega)                                      # eq:cont_torque
            elif sp.kind == "rates":
                w = s.omega.copy()
                tau = -self.K_omega @ (w - sp.omega_p) + np.cross(sp.omega_p, self.J @ w) + self.J @ sp.omega_p_dot
            else:
                s.command_rotors(np.full(s.n, self.idle_speed))
                return
            s.command_wrench(sp.f_c, tau)
            return
        if s.on_ground and self.mode is not Mode.TAKEOFF:
            s.command_rotors(np.full(s.n, self.idle_speed))      # landed: spinning at idle
            return
        o = self.ctrl.update(self.t, s.x.copy(), s.v.copy(), s.R.copy(), s.omega.copy(), dt)
        if o.valid:
            s.command_wrench(o.f_c, o.tau_c)

    # ------------------------------------------------------------------ telemetry
    def heartbeat(self):
        status = mavlink.MAV_STATE_STANDBY
        if self.armed:
            status = mavlink.MAV_STATE_CRITICAL if self.failsafe else mavlink.MAV_STATE_ACTIVE
        return mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_HEXAROTOR, mavlink.MAV_AUTOPILOT_PX4,
                                                 px4.base_mode(self.mode, self.armed),
                                                 px4.custom_mode(self.mode), status, 3)

    def message(self, name: str):
        """Build telemetry message ``name`` from the current state."""
        return getattr(self, f"_msg_{name}")()

    def _msg_HEARTBEAT(self):
        return self.heartbeat()

    def _msg_ATTITUDE(self):
        roll, pitch, yaw = frames.euler_ned_frd_from_R_enu_flu(self.sim.R)
        w = frames.frd_from_flu(self.sim.omega)
        return mavlink.MAVLink_attitude_message(self.time_boot_ms, roll, pitch, yaw, w[0], w[1], w[2])

    def _msg_ATTITUDE_QUATERNION(self):
        q = frames.q_ned_frd_from_R_enu_flu(self.sim.R)
        w = frames.frd_from_flu(self.sim.omega)
        return mavlink.MAVLink_attitude_quaternion_message(self.time_boot_ms, q[0], q[1], q[2], q[3],
                                                           w[0], w[1], w[2], [0.0, 0.0, 0.0, 0.0])

    def _msg_LOCAL_POSITION_NED(self):
        p, v = frames.ned_from_enu(self.sim.x), frames.ned_from_enu(self.sim.v)
        return mavlink.MAVLink_local_position_ned_message(self.time_boot_ms, p[0], p[1], p[2], v[0], v[1], v[2])

    def _msg_ODOMETRY(self):
        p, v_ned, q, w = self.state_ned()
        R = frames.R_ned_frd_from_R_enu_flu(self.sim.R)
        v_body = R.T @ v_ned                          # PX4 sends the velocity in the child frame (body FRD)
        nan = [math.nan] * 21
        return mavlink.MAVLink_odometry_message(self.time_usec, mavlink.MAV_FRAME_LOCAL_NED,
                                                mavlink.MAV_FRAME_BODY_FRD, p[0], p[1], p[2], list(q),
                                                v_body[0], v_body[1], v_body[2], w[0], w[1], w[2], nan, nan,
                                                0, mavlink.MAV_ESTIMATOR_TYPE_VIO, 100)

    def _msg_HIGHRES_IMU(self):
        s = self.sim
        a_world = s.acceleration() + np.array([0.0, 0.0, s.g])      # specific force, world ENU
        f_flu = s.R.T @ a_world
        acc = frames.frd_from_flu(f_flu)
        w = frames.frd_from_flu(s.omega)
        mag = frames.frd_from_flu(s.R.T @ np.array([0.0, 0.21, -0.43]))  # a field pointing north and down
        alt = self.home[2] + s.x[2]
        pressure = 1013.25 * (1 - 2.25577e-5 * alt) ** 5.25588
        return mavlink.MAVLink_highres_imu_message(self.time_usec, acc[0], acc[1], acc[2], w[0], w[1], w[2],
                                                   mag[0], mag[1], mag[2], pressure, 0.0, alt, 25.0, 0x1FFF, 0)

    def _msg_GLOBAL_POSITION_INT(self):
        p, v, _, _ = self.state_ned()
        lat, lon, alt = self.geodetic(p)
        _, _, yaw = frames.euler_ned_frd_from_R_enu_flu(self.sim.R)
        hdg = int(round(math.degrees(yaw) % 360.0 * 100)) % 36000
        return mavlink.MAVLink_global_position_int_message(self.time_boot_ms, int(round(lat * 1e7)),
                                                           int(round(lon * 1e7)), int(round(alt * 1000)),
                                                           int(round(-p[2] * 1000)), int(round(v[0] * 100)),
                                                           int(round(v[1] * 100)), int(round(v[2] * 100)), hdg)

    def _msg_GPS_RAW_INT(self):
        p, v, _, _ = self.state_ned()
        lat, lon, alt = self.geodetic(p)
        gs = math.hypot(v[0], v[1])
        cog = int(round(math.degrees(math.atan2(v[1], v[0])) % 360.0 * 100)) % 36000 if gs > 0.1 else 65535
        return mavlink.MAVLink_gps_raw_int_message(self.time_usec, 3, int(round(lat * 1e7)), int(round(lon * 1e7)),
                                                   int(round(alt * 1000)), 80, 120, int(round(gs * 100)), cog, 12)

    def _msg_SYS_STATUS(self):
        return mavlink.MAVLink_sys_status_message(SENSORS, SENSORS, SENSORS, 200, 16200, 1000, 100, 0,
                                                  self.counters["bad_crc"] + self.counters["bad_frame"],
                                                  0, 0, 0, 0)

    def _msg_EXTENDED_SYS_STATE(self):
        if self.sim.on_ground:
            ls = mavlink.MAV_LANDED_STATE_ON_GROUND
        elif self.mode is Mode.TAKEOFF:
            ls = mavlink.MAV_LANDED_STATE_TAKEOFF
        elif self.mode is Mode.LAND:
            ls = mavlink.MAV_LANDED_STATE_LANDING
        else:
            ls = mavlink.MAV_LANDED_STATE_IN_AIR
        return mavlink.MAVLink_extended_sys_state_message(mavlink.MAV_VTOL_STATE_UNDEFINED, ls)

    def _msg_ATTITUDE_TARGET(self):
        sp = self.sp
        w = frames.frd_from_flu(sp.omega_p)
        return mavlink.MAVLink_attitude_target_message(self.time_boot_ms, sp.type_mask, list(sp.q_ned_frd),
                                                       w[0], w[1], w[2], sp.thrust)

    def _msg_ACTUATOR_OUTPUT_STATUS(self):
        s = self.sim
        rel = (s.rotor_speeds / s.nominal.omega_max) ** 2          # relative thrust of each rotor
        acts = list(rel) + [0.0] * (32 - s.n)
        return mavlink.MAVLink_actuator_output_status_message(self.time_usec, s.n, acts)

    def _msg_BATTERY_STATUS(self):
        cells = [4050] * 4 + [65535] * 6
        return mavlink.MAVLink_battery_status_message(0, mavlink.MAV_BATTERY_FUNCTION_ALL,
                                                      mavlink.MAV_BATTERY_TYPE_LIPO, 2500, cells, 1000, -1, -1, 100)

    def _msg_SYSTEM_TIME(self):
        return mavlink.MAVLink_system_time_message(int((self.wall_epoch + self.t) * 1e6), self.time_boot_ms)

    def _msg_HOME_POSITION(self):
        lat, lon, alt = self.home
        return mavlink.MAVLink_home_position_message(int(round(lat * 1e7)), int(round(lon * 1e7)),
                                                     int(round(alt * 1000)), 0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0],
                                                     0.0, 0.0, 0.0, self.time_usec)

    def _msg_TIMESYNC(self):
        return mavlink.MAVLink_timesync_message(0, int(self.t * 1e9))


def _pid(param_id) -> str:
    if isinstance(param_id, bytes):
        param_id = param_id.decode(errors="replace")
    return param_id.split("\0", 1)[0]
