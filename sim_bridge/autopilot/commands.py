"""COMMAND_LONG / COMMAND_INT: the table of commands the simulated autopilot answers.

Each handler ``(ap, port, msg, p) -> result`` gets the seven parameters ``p`` and
returns the MAV_RESULT to acknowledge, or None for no acknowledgement (as PX4 with
an unsupported ARM_DISARM parameter). A command not in :data:`COMMANDS` is
UNSUPPORTED; every refusal also goes out as a STATUSTEXT.
"""

from __future__ import annotations

import math

from offboard_vtol.link import frames
from offboard_vtol.link.dialect import mavlink

from ..earth import geodetic_from_ned, ned_from_geodetic
from .modes import Mode
from .telemetry import MSG_IDS, encode

__all__ = ["COMMANDS", "handle_command", "requested_message", "set_mode_request"]

A = mavlink.MAV_RESULT_ACCEPTED
D = mavlink.MAV_RESULT_DENIED
U = mavlink.MAV_RESULT_UNSUPPORTED
F = mavlink.MAV_RESULT_FAILED


def _finite(v: float, default: float = -1.0) -> float:
    return v if math.isfinite(v) else default


def _arm_disarm(ap, port, msg, p):
    a = round(_finite(p[0]))
    magic = round(_finite(p[1], 0.0))
    if a == 1:
        why = ap.commander.arm(force=magic == ap.personality.force_arm)
    elif a == 0:
        why = ap.commander.disarm(force=magic == ap.personality.force_disarm, reason="commanded")
    else:
        ap.statustext("Unsupported ARM_DISARM param")
        ap.counters["rejected_commands"] += 1
        return None
    if why:
        ap.statustext(why)
        return ap.personality.refused
    return A


def set_mode_request(ap, base: float, p2: float, p3: float) -> int:
    """A mode change (DO_SET_MODE or SET_MODE): the result to acknowledge."""
    pers, cmd = ap.personality, ap.commander
    if not (math.isfinite(base) and int(base) & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED):
        ap.statustext("Unsupported mode request (custom mode flag not set)")
        return pers.refused
    mode = pers.requested_mode(base, p2, p3) if math.isfinite(p2) and math.isfinite(p3) else None
    if mode is None:
        ap.statustext(f"Unsupported mode {_finite(p2):g} {_finite(p3):g}")
        return pers.refused
    if mode is Mode.OFFBOARD and pers.offboard_entry_needs_signal and not cmd.offboard_signal():
        ap.statustext("Switching to Offboard is currently not available: no offboard signal")
        return pers.refused
    if mode is Mode.MISSION and not ap.mission.items:
        ap.statustext("Mode not available: no mission uploaded")
        return pers.refused
    if mode is Mode.TAKEOFF:
        if not cmd.armed:
            ap.statustext("Takeoff denied: disarmed")
            return pers.refused
        cmd.takeoff_alt = pers.takeoff_altitude(math.nan, ap.home[2], ap.params, float(ap.sim.x[2]))
    cmd.set_mode(mode, "commanded")
    return A


def _do_set_mode(ap, port, msg, p):
    return set_mode_request(ap, p[0], p[1], p[2])


MAX_TAKEOFF_ABOVE_HOME = 1000.0  # m: a take-off altitude above this is DENIED (PX4 would fly to it)


def _takeoff(ap, port, msg, p):
    cmd = ap.commander
    here = float(ap.sim.x[2])
    alt = ap.personality.takeoff_altitude(p[6], ap.home[2], ap.params, here)
    if not (math.isfinite(alt) and alt <= MAX_TAKEOFF_ABOVE_HOME):
        ap.statustext(f"Takeoff denied: altitude {_finite(p[6], math.nan):g} out of range")
        return D
    if not cmd.armed:
        ap.statustext("Takeoff denied: disarmed")
        return ap.personality.refused
    if not math.isfinite(p[6]):
        ap.statustext(f"Using default takeoff altitude: {alt - here:.1f} m", mavlink.MAV_SEVERITY_INFO)
    if alt < here:  # PX4: "let's not go down"
        ap.statustext("Already higher than takeoff altitude")
        alt = here
    cmd.takeoff_alt = alt
    if cmd.mode is Mode.TAKEOFF:
        cmd.mode = Mode.HOLD  # a new take-off from where we are
    cmd.set_mode(Mode.TAKEOFF, "commanded")
    return A


def _land(ap, port, msg, p):
    ap.commander.set_mode(Mode.LAND, "commanded")
    return A


def _return(ap, port, msg, p):
    ap.commander.set_mode(Mode.RTL, "commanded")
    return A


def _reposition(ap, port, msg, p):
    """MAV_CMD_DO_REPOSITION (MAVSDK's goto_location): fly to (lat, lon, alt) and hold there; param1
    the speed (<= 0 or NaN: the cruise speed), param2 bit 0 switch to Hold, param4 the yaw [rad,
    NED; NaN keeps the heading]. COMMAND_INT carries lat/lon as degrees x 1e7 and its frame says
    whether the altitude is AMSL (GLOBAL) or above home (RELATIVE_ALT); COMMAND_LONG's is AMSL."""
    cmd, s = ap.commander, ap.sim
    if not cmd.armed or s.on_ground:
        ap.statustext("Reposition denied: not flying")
        return D
    if not (int(_finite(p[1], 0.0)) & 1) and cmd.mode is not Mode.HOLD:
        ap.statustext("Reposition denied: not in Hold (param2 bit 0 switches)")
        return D
    home = ap.home
    here = frames.ned_from_enu(s.x)
    lat0, lon0, alt0 = geodetic_from_ned(home, here)
    if msg.get_type() == "COMMAND_INT":
        lat, lon = (msg.x * 1e-7, msg.y * 1e-7) if msg.x or msg.y else (lat0, lon0)
        relative = msg.frame in (mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
    else:
        lat, lon = (p[4], p[5]) if math.isfinite(p[4]) and math.isfinite(p[5]) else (lat0, lon0)
        relative = False
    alt = p[6] + home[2] if relative and math.isfinite(p[6]) else (p[6] if math.isfinite(p[6]) else alt0)
    if not (abs(lat) <= 90.0 and abs(lon) <= 180.0) or alt - home[2] > MAX_TAKEOFF_ABOVE_HOME or alt < home[2] - 100:
        ap.statustext("Reposition denied: position out of range")
        return D
    target = frames.enu_from_ned(ned_from_geodetic(home, lat, lon, alt))
    speed = p[0] if math.isfinite(p[0]) and p[0] > 0 else ap.personality.return_plan(ap.params)[2]
    yaw = frames.yaw_enu_from_yaw_ned(p[3]) if math.isfinite(p[3]) else None
    cmd.set_mode(Mode.HOLD, "reposition")
    cmd.go_to(target, speed, yaw)
    return A


def _set_mission_current(ap, port, msg, p):
    if not ap.mission.set_current(int(_finite(p[0]))):
        ap.statustext(f"mission item {_finite(p[0]):g} does not exist")
        return D
    return A


def _loiter(ap, port, msg, p):
    ap.commander.set_mode(Mode.HOLD, "commanded")
    return A


def requested_message(ap, mid: int):
    """The message MAV_CMD_REQUEST_MESSAGE asks for, or None if we do not produce it."""
    if mid == mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
        caps = (
            mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
            | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
            | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
            | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
            | mavlink.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
            | mavlink.MAV_PROTOCOL_CAPABILITY_FLIGHT_TERMINATION
            | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
        )
        if ap.personality.bytewise_params:
            caps |= mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
        else:
            caps |= mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST
        ver = ap.personality.firmware_version
        return mavlink.MAVLink_autopilot_version_message(
            caps, ver, 0, 0, 0, b"\0" * 8, b"\0" * 8, b"\0" * 8, 0, 0, 1000 + ap.sysid - 1
        )
    if mid == mavlink.MAVLINK_MSG_ID_PROTOCOL_VERSION:
        return mavlink.MAVLink_protocol_version_message(200, 100, 200, b"\0" * 8, b"\0" * 8)
    if mid == mavlink.MAVLINK_MSG_ID_HOME_POSITION:
        return encode("HOME_POSITION", ap)
    if mid == mavlink.MAVLINK_MSG_ID_STATUSTEXT:
        # the counters, in two texts of at most 50 characters (sent first, then this one)
        first, second = ap.counters_texts()
        ap.broadcast(mavlink.MAVLink_statustext_message(mavlink.MAV_SEVERITY_INFO, first.encode(), 0, 0))
        return mavlink.MAVLink_statustext_message(mavlink.MAV_SEVERITY_INFO, second.encode(), 0, 0)
    return None


def _request_message(ap, port, msg, p):
    mid = int(_finite(p[0]))
    out = requested_message(ap, mid)
    if out is None:
        ap.statustext(f"REQUEST_MESSAGE {mid}: denied")
        return D
    port.send(out)
    return A


def _answer(mid: int):
    def handler(ap, port, msg, p):
        port.send(requested_message(ap, mid))
        return A

    return handler


HEARTBEAT_MAX_INTERVAL_US = 1_000_000  # us: the heartbeat is never slower than 1 Hz, never stopped
SLOW_STREAMS = frozenset(("SYS_STATUS", "EXTENDED_SYS_STATE", "HOME_POSITION", "BATTERY_STATUS", "GPS_RAW_INT"))
SLOW_MIN_INTERVAL_US = 20_000  # us: the status streams at 50 Hz at most


def min_interval_us(ap, name: str) -> int:
    """The shortest interval a stream may be set to: one control period (the loop cannot send
    faster), 20 ms for the status streams."""
    base = int(getattr(ap, "min_interval_us", 1000))
    return max(base, SLOW_MIN_INTERVAL_US) if name in SLOW_STREAMS else base


def _set_message_interval(ap, port, msg, p):
    """MAV_CMD_SET_MESSAGE_INTERVAL: param2 -1 stops, 0 restores the default, > 0 is the interval
    [us]. Refused (DENIED, with a STATUSTEXT): a non-finite or other negative interval, one below
    the stream's minimum, and any that would stop or slow the HEARTBEAT below 1 Hz."""
    mid = int(_finite(p[0]))
    name = next((n for n, i in MSG_IDS.items() if i == mid), None)
    if name is None:
        ap.statustext(f"SET_MESSAGE_INTERVAL {mid}: no such stream")
        return F
    iv = p[1]
    why = None
    if not math.isfinite(iv) or (iv < 0 and iv != -1):
        why = f"interval {iv:g} us is not -1, 0 or > 0"
    elif name == "HEARTBEAT" and (iv == -1 or iv > HEARTBEAT_MAX_INTERVAL_US):
        why = "the heartbeat cannot be stopped or slowed below 1 Hz"
    elif iv > 0 and iv < min_interval_us(ap, name):
        why = f"interval {iv:g} us below the minimum {min_interval_us(ap, name)} us"
    if why is not None:
        ap.statustext(f"SET_MESSAGE_INTERVAL {name}: {why}")
        return D
    port.set_interval(name, iv)
    return A


COMMANDS = {
    mavlink.MAV_CMD_COMPONENT_ARM_DISARM: _arm_disarm,
    mavlink.MAV_CMD_DO_SET_MODE: _do_set_mode,
    mavlink.MAV_CMD_NAV_TAKEOFF: _takeoff,
    mavlink.MAV_CMD_NAV_LAND: _land,
    mavlink.MAV_CMD_NAV_LOITER_UNLIM: _loiter,
    mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH: _return,
    mavlink.MAV_CMD_DO_REPOSITION: _reposition,
    mavlink.MAV_CMD_DO_SET_MISSION_CURRENT: _set_mission_current,
    mavlink.MAV_CMD_REQUEST_MESSAGE: _request_message,
    mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: _answer(mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION),
    mavlink.MAV_CMD_REQUEST_PROTOCOL_VERSION: _answer(mavlink.MAVLINK_MSG_ID_PROTOCOL_VERSION),
    mavlink.MAV_CMD_GET_HOME_POSITION: _answer(mavlink.MAVLINK_MSG_ID_HOME_POSITION),
    mavlink.MAV_CMD_SET_MESSAGE_INTERVAL: _set_message_interval,
}
"""MAV_CMD -> handler(ap, port, msg, params) -> MAV_RESULT or None."""


def handle_command(ap, port, msg, cmd: int, p: list) -> None:
    """Run the command's handler and acknowledge its result to the sender."""
    handler = COMMANDS.get(cmd)
    bad = next((i for i, v in enumerate(p) if math.isinf(v)), None)  # NaN means "default" in MAVLink; inf never
    if handler is None:
        ap.statustext(f"command {cmd} unsupported")
        result = U
    elif bad is not None:
        ap.statustext(f"command {cmd} denied: param{bad + 1} is infinite")
        result = D
    else:
        result = handler(ap, port, msg, p)
    if result is None:
        return
    if result != A:
        ap.counters["rejected_commands"] += 1
    port.send(mavlink.MAVLink_command_ack_message(cmd, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()))
