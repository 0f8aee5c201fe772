"""The simulated autopilot of one vehicle: what comes in, what goes out, in one object.

:class:`Autopilot` is the front of the pure core: decoded messages come in through
:meth:`Autopilot.handle` with the :class:`~sim_bridge.autopilot.port.Port` they
arrived on, time moves through :meth:`Autopilot.tick`, replies and telemetry go out
through the ports. No sockets and no clock here: :mod:`sim_bridge.net` and
:mod:`sim_bridge.lockstep` bring those. The roles live next door: the personality
(PX4 or ArduCopter on the wire), the :mod:`commander` (modes, arming, failsafes,
the rotor command), the :mod:`commands` table, the :mod:`offboard` setpoint
decoders, the :mod:`telemetry` encoders and the :mod:`params` table.
"""

from __future__ import annotations

import logging
import math

import numpy as np

from offboard_vtol.link import frames
from offboard_vtol.link.dialect import mavlink
from offboard_vtol.link.statustext import split_text
from offboard_vtol.vehicle import px4_thrust_scale

from ..earth import ned_from_geodetic
from .commander import Commander
from .commands import handle_command, set_mode_request
from .mission import MissionStore
from .modes import Mode
from .offboard import Setpoint, decode_actuator_target
from .params import decode_param, encode_param
from .personality import Personality
from .px4 import PX4
from .telemetry import encode

log = logging.getLogger("vtol-sim")

__all__ = ["Autopilot", "COUNTERS"]

COUNTERS = ("bad_crc", "bad_frame", "truncated", "unknown_msg", "wrong_target", "bad_setpoint", "rejected_commands")
COUNTER_NAMES = ("crc", "frame", "trunc", "unknown", "target", "setpoint", "rejected")  # as the STATUSTEXTs say
DEFAULT_HOME = (47.397742, 8.545594, 488.0)  # deg, deg, m AMSL (PX4 SITL's default home)


class Autopilot:
    """The autopilot personality of the simulator for one vehicle instance."""

    def __init__(
        self,
        vehicle_sim,
        onboard_gains,
        instance: int = 0,
        home=DEFAULT_HOME,
        wall_epoch: float = 0.0,
        personality: Personality = PX4,
    ):
        self.sim = vehicle_sim
        self.vehicle = vehicle_sim.vehicle
        self.personality = personality
        self.instance = instance
        self.sysid = personality.sysid(instance)
        self.compid = 1
        self.home = tuple(float(h) for h in home)
        self.params = personality.params(self.vehicle, instance, vehicle_sim.nominal)
        self.newtons_per_unit_frd = px4_thrust_scale(vehicle_sim.nominal)  # N per unit normalised thrust, FRD
        self.t_us = 0  # us, simulated time since boot: an integer, so every stamp is exact
        self.wall_epoch = wall_epoch  # s, UNIX time of boot (SYSTEM_TIME)
        self.sp = Setpoint()
        self.mission = MissionStore()
        self.mission_port = None  # the link an upload came on (its items are asked for there)
        self.counters = dict.fromkeys(COUNTERS, 0)
        self._last_bad_sp_text = -math.inf
        self.links: list = []
        self.statustexts: list[str] = []  # the last ones, for logs and tests
        self.sim.ground = True
        self.commander = Commander(self, onboard_gains)
        self.min_interval_us = 1000  # us, the shortest stream interval (the host sets its control period)
        # m, ENU: the local frame's origin in the world (home is the world's origin); PX4's EKF origin
        # is not home: its local z on the ground read -1.4 to -1.6 m in v1.15.2 SITL
        self.local_origin_enu = np.zeros(3)
        self._text_id = 0  # the id of the last chunked STATUSTEXT

    # ------------------------------------------------------------------ views
    @property
    def mode(self) -> Mode:
        return self.commander.mode

    @property
    def armed(self) -> bool:
        return self.commander.armed

    @property
    def failsafe(self) -> bool:
        return self.commander.failsafe

    @property
    def t(self) -> float:
        """Simulated time since boot [s]."""
        return self.t_us * 1e-6

    @property
    def time_boot_ms(self) -> int:
        return (self.t_us // 1000) & 0xFFFFFFFF

    @property
    def time_usec(self) -> int:
        return self.t_us

    @property
    def landed(self) -> bool:
        return self.sim.on_ground

    def mode_label(self) -> str:
        return self.personality.label(self.mode)

    # ------------------------------------------------------------------ output
    def add_link(self, port) -> None:
        self.links.append(port)

    def broadcast(self, msg) -> None:
        for port in self.links:
            port.send(msg)

    def statustext(self, text: str, severity: int = mavlink.MAV_SEVERITY_WARNING) -> None:
        log.info("STATUSTEXT %s", text)
        self.statustexts = (self.statustexts + [text])[-50:]
        self._text_id = self._text_id % 65535 + 1
        for chunk, text_id, seq in split_text(text, self._text_id):  # long texts in MAVLink 2 chunks
            self.broadcast(mavlink.MAVLink_statustext_message(severity, chunk, text_id, seq))

    def message(self, name: str):
        """Telemetry message ``name`` from the current state."""
        return encode(name, self)

    def counters_text(self) -> str:
        c = self.counters
        text = "rx errors: " + " ".join(f"{k} {c[n]}" for k, n in zip(COUNTER_NAMES, COUNTERS))
        if "signed_ok" in c:  # signing on (offboard_vtol.link.signing)
            text += f"; signing: ok {c['signed_ok']} unsigned {c['unsigned']} bad {c['bad_signature']} "
            text += f"replayed {c['replayed']}"
        return text

    def counters_texts(self) -> tuple[str, str]:
        """The counters in two STATUSTEXTs of at most 50 characters."""
        words = [f"{k} {self.counters[n]}" for k, n in zip(COUNTER_NAMES, COUNTERS)]
        return "rx errors: " + " ".join(words[:4]), "rx errors: " + " ".join(words[4:])

    # ------------------------------------------------------------------ time
    def tick(self, dt: float) -> None:
        """One control period: failsafes, auto-disarm, mode logic, the rotor command; a mission
        upload's items asked for again."""
        self.commander.tick(dt)
        if self.mission_port is not None:
            for m in self.mission.tick(self.t):
                self.mission_port.send(m)

    # ------------------------------------------------------------------ input
    def handle(self, msg, port) -> None:
        fn = _HANDLERS.get(msg.get_type())
        if fn is not None:
            fn(self, msg, port)

    def target_ok(self, msg) -> bool:
        ts = getattr(msg, "target_system", 0)
        tc = getattr(msg, "target_component", 0)
        if ts not in (0, self.sysid) or tc not in (0, self.compid):
            self.counters["wrong_target"] += 1
            log.debug("%s for %d/%d dropped (we are %d/%d)", msg.get_type(), ts, tc, self.sysid, self.compid)
            return False
        return True

    def local_ned_from_geodetic(self, lat: float, lon: float, alt_amsl: float) -> np.ndarray:
        """The local NED position [m] (from the local origin, PX4's EKF origin) of a geodetic one."""
        return ned_from_geodetic(self.home, lat, lon, alt_amsl) - frames.ned_from_enu(self.local_origin_enu)

    def bad_setpoint(self, why: str) -> None:
        self.counters["bad_setpoint"] += 1
        if self.t - self._last_bad_sp_text >= 1.0:  # one STATUSTEXT per second at most
            self._last_bad_sp_text = self.t
            self.statustext(f"Offboard setpoint rejected: {why}")

    def param_msg(self, index: int, p):
        return mavlink.MAVLink_param_value_message(
            p.name.encode(),
            encode_param(p.value, p.ptype, self.personality.bytewise_params),
            p.ptype,
            len(self.params),
            index,
        )


# ---------------------------------------------------------------------- message handlers
def _heartbeat(ap, msg, port) -> None:
    port.peer_heartbeat = ap.t


def _command_long(ap, msg, port) -> None:
    if ap.target_ok(msg):
        handle_command(
            ap,
            port,
            msg,
            msg.command,
            [msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7],
        )


def _command_int(ap, msg, port) -> None:
    if ap.target_ok(msg):
        handle_command(
            ap,
            port,
            msg,
            msg.command,
            [msg.param1, msg.param2, msg.param3, msg.param4, float(msg.x), float(msg.y), msg.z],
        )


def _set_mode(ap, msg, port) -> None:
    if msg.target_system not in (0, ap.sysid):
        ap.counters["wrong_target"] += 1
        return
    result = set_mode_request(ap, *ap.personality.set_mode_params(msg.custom_mode, msg.base_mode))
    if result != mavlink.MAV_RESULT_ACCEPTED:
        ap.counters["rejected_commands"] += 1
    port.send(
        mavlink.MAVLink_command_ack_message(
            mavlink.MAV_CMD_DO_SET_MODE, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()
        )
    )


def _set_attitude_target(ap, msg, port) -> None:
    if not ap.target_ok(msg):
        return
    why = ap.personality.decode_attitude_target(ap, msg)
    if why:
        ap.bad_setpoint(why)
    elif ap.mode is Mode.OFFBOARD:
        ap.commander.setpoint_arrived()


def _set_position_target(ap, msg, port) -> None:
    if not ap.target_ok(msg):
        return
    why = ap.personality.decode_position_target(ap, msg)
    if why:
        ap.bad_setpoint(why)
    elif ap.mode is Mode.OFFBOARD:
        ap.commander.setpoint_arrived()


def _set_actuator_control_target(ap, msg, port) -> None:
    if not ap.target_ok(msg) or not ap.personality.actuator_targets:
        return
    why = decode_actuator_target(ap.sp, msg, ap.t, ap.mode is Mode.OFFBOARD, ap.sim.n)
    if why:
        ap.bad_setpoint(why)


def _pid(param_id) -> str:
    if isinstance(param_id, bytes):
        param_id = param_id.decode(errors="replace")
    return param_id.split("\0", 1)[0]


def _param_request_list(ap, msg, port) -> None:
    if ap.target_ok(msg):
        for i, p in ap.params:
            port.send(ap.param_msg(i, p))


def _param_request_read(ap, msg, port) -> None:
    if not ap.target_ok(msg):
        return
    key = msg.param_index if msg.param_index >= 0 else _pid(msg.param_id)
    hit = ap.params.get(key)
    if hit is None:
        ap.statustext(f"param {key} unknown")
        return
    port.send(ap.param_msg(*hit))


def _param_set(ap, msg, port) -> None:
    """PARAM_SET as PX4 checks it: an unknown name, a read-only parameter, the wrong type (PX4's
    values travel bytewise, so a type mismatch would store a bit pattern) and a value outside the
    parameter's range are refused with PARAM_ERROR and a STATUSTEXT; the current value is echoed."""
    if not ap.target_ok(msg):
        return
    name = _pid(msg.param_id)
    hit = ap.params.get(name)
    err = None
    if hit is None:
        ap.statustext(f"param {name} unknown")
        err, index = mavlink.MAV_PARAM_ERROR_DOES_NOT_EXIST, -1
    else:
        index, p = hit
        try:
            if ap.personality.bytewise_params and msg.param_type != p.ptype:
                raise TypeError(
                    f"{name} is {_PTYPE.get(p.ptype, p.ptype)}, not {_PTYPE.get(msg.param_type, msg.param_type)}"
                )
            value = decode_param(msg.param_value, p.ptype, ap.personality.bytewise_params)
            ap.params.set(name, value)
        except PermissionError as e:
            err = mavlink.MAV_PARAM_ERROR_READ_ONLY
            ap.statustext(f"param set rejected: {e}")
        except (TypeError, ValueError) as e:
            err = mavlink.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE
            ap.statustext(f"param set rejected: {e}")
    if err is not None:
        ap.counters["rejected_commands"] += 1
        port.send(
            mavlink.MAVLink_param_error_message(
                msg.get_srcSystem(), msg.get_srcComponent(), name.encode()[:16], index, err
            )
        )
    if hit is not None:
        port.send(ap.param_msg(*ap.params.get(name)))


_PTYPE = {2: "INT8", 4: "INT16", 6: "INT32", 9: "REAL32"}


def _mission(handler):
    """A mission-protocol message for us: the store's answers go back on the link it came on."""

    def fn(ap, msg, port) -> None:
        if not ap.target_ok(msg):
            return
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        for out in handler(ap, msg, src):
            port.send(out)
        if msg.get_type() == "MISSION_COUNT":
            ap.mission_port = port

    return fn


def _mission_set_current(ap, msg, src) -> list:
    if ap.mission.set_current(msg.seq):
        return [ap.mission.current_message(ap.mode is Mode.MISSION)]
    ap.statustext(f"mission item {msg.seq} does not exist")
    return []


def _timesync(ap, msg, port) -> None:
    if msg.tc1 == 0:
        port.send(mavlink.MAVLink_timesync_message(ap.t_us * 1000, msg.ts1))


FTP_NAK, FTP_OPEN_FILE_RO = 129, 4
FTP_ERR_UNKNOWN_COMMAND, FTP_ERR_FILE_NOT_FOUND = 7, 10


def _file_transfer(ap, msg, port) -> None:
    """MAVLink FTP: no file system here, so every request is NAKed at once (a file opened: not
    found; anything else: unknown command), and MAVProxy and QGroundControl stop retrying."""
    if msg.target_system not in (0, ap.sysid):
        ap.counters["wrong_target"] += 1
        return
    p = bytes(msg.payload)
    if len(p) < 12:
        ap.counters["bad_frame"] += 1
        return
    seq, session, opcode = int.from_bytes(p[0:2], "little"), p[2], p[3]
    err = FTP_ERR_FILE_NOT_FOUND if opcode == FTP_OPEN_FILE_RO else FTP_ERR_UNKNOWN_COMMAND
    header = ((seq + 1) % 65536).to_bytes(2, "little") + bytes([session, FTP_NAK, 1, opcode, 0, 0]) + bytes(4)
    payload = list(header + bytes([err]) + bytes(251 - 13))
    port.send(mavlink.MAVLink_file_transfer_protocol_message(0, msg.get_srcSystem(), msg.get_srcComponent(), payload))


def _ping(ap, msg, port) -> None:
    if msg.target_system == 0:
        port.send(mavlink.MAVLink_ping_message(msg.time_usec, msg.seq, msg.get_srcSystem(), msg.get_srcComponent()))


def _request_data_stream(ap, msg, port) -> None:
    """ArduPilot's legacy stream request (PX4 ignores it, as the real one does)."""
    groups_of = ap.personality.data_stream_groups
    if not groups_of or not ap.target_ok(msg):
        return
    groups = (
        groups_of
        if msg.req_stream_id == mavlink.MAV_DATA_STREAM_ALL
        else {msg.req_stream_id: groups_of.get(msg.req_stream_id, ())}
    )
    for names in groups.values():
        for name in names:
            port.set_interval(name, 1e6 / msg.req_message_rate if msg.start_stop and msg.req_message_rate > 0 else -1)


_HANDLERS = {
    "HEARTBEAT": _heartbeat,
    "COMMAND_LONG": _command_long,
    "COMMAND_INT": _command_int,
    "SET_MODE": _set_mode,
    "SET_ATTITUDE_TARGET": _set_attitude_target,
    "SET_ACTUATOR_CONTROL_TARGET": _set_actuator_control_target,
    "SET_POSITION_TARGET_LOCAL_NED": _set_position_target,
    "SET_POSITION_TARGET_GLOBAL_INT": _set_position_target,
    "PARAM_REQUEST_LIST": _param_request_list,
    "PARAM_REQUEST_READ": _param_request_read,
    "PARAM_SET": _param_set,
    "MISSION_COUNT": _mission(lambda ap, m, src: ap.mission.on_count(m, ap.t, src)),
    "MISSION_ITEM_INT": _mission(lambda ap, m, src: ap.mission.on_item(m, ap.t, src)),
    "MISSION_ITEM": _mission(lambda ap, m, src: ap.mission.on_item(m, ap.t, src)),
    "MISSION_REQUEST_LIST": _mission(lambda ap, m, src: ap.mission.on_request_list(m, src)),
    "MISSION_REQUEST_INT": _mission(lambda ap, m, src: ap.mission.on_request(m, src)),
    "MISSION_REQUEST": _mission(lambda ap, m, src: ap.mission.on_request(m, src)),
    "MISSION_CLEAR_ALL": _mission(lambda ap, m, src: ap.mission.on_clear(m, src)),
    "MISSION_SET_CURRENT": _mission(_mission_set_current),
    "TIMESYNC": _timesync,
    "PING": _ping,
    "FILE_TRANSFER_PROTOCOL": _file_transfer,
    "REQUEST_DATA_STREAM": _request_data_stream,
}
"""Message type -> handler(autopilot, message, port)."""
