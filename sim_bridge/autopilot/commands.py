"""COMMAND_LONG / COMMAND_INT: the table of commands the simulated autopilot answers.

Each handler ``(ap, port, msg, p) -> result`` gets the seven parameters ``p`` and
returns the MAV_RESULT to acknowledge, or None for no acknowledgement (as PX4 with
an unsupported ARM_DISARM parameter). A command not in :data:`COMMANDS` is
UNSUPPORTED; every refusal also goes out as a STATUSTEXT.
"""

from __future__ import annotations

import math

from offboard_vtol.link.dialect import mavlink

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
    if mode is Mode.TAKEOFF:
        if not cmd.armed:
            ap.statustext("Takeoff denied: disarmed")
            return pers.refused
        cmd.takeoff_alt = pers.takeoff_altitude(math.nan, ap.home[2], ap.params)
    cmd.set_mode(mode, "commanded")
    return A


def _do_set_mode(ap, port, msg, p):
    return set_mode_request(ap, p[0], p[1], p[2])


def _takeoff(ap, port, msg, p):
    cmd = ap.commander
    if not cmd.armed:
        ap.statustext("Takeoff denied: disarmed")
        return ap.personality.refused
    cmd.takeoff_alt = ap.personality.takeoff_altitude(p[6], ap.home[2], ap.params)
    if cmd.mode is Mode.TAKEOFF:
        cmd.mode = Mode.HOLD  # a new take-off from where we are
    cmd.set_mode(Mode.TAKEOFF, "commanded")
    return A


def _land(ap, port, msg, p):
    ap.commander.set_mode(Mode.LAND, "commanded")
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


def _set_message_interval(ap, port, msg, p):
    mid = int(_finite(p[0]))
    name = next((n for n, i in MSG_IDS.items() if i == mid), None)
    if name is None:
        ap.statustext(f"SET_MESSAGE_INTERVAL {mid}: no such stream")
        return F
    port.set_interval(name, p[1])
    return A


COMMANDS = {
    mavlink.MAV_CMD_COMPONENT_ARM_DISARM: _arm_disarm,
    mavlink.MAV_CMD_DO_SET_MODE: _do_set_mode,
    mavlink.MAV_CMD_NAV_TAKEOFF: _takeoff,
    mavlink.MAV_CMD_NAV_LAND: _land,
    mavlink.MAV_CMD_NAV_LOITER_UNLIM: _loiter,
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
    if handler is None:
        ap.statustext(f"command {cmd} unsupported")
        result = U
    else:
        result = handler(ap, port, msg, p)
    if result is None:
        return
    if result != A:
        ap.counters["rejected_commands"] += 1
    port.send(mavlink.MAVLink_command_ack_message(cmd, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()))
