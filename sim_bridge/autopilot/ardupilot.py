"""The ArduCopter personality: mode numbers, GUIDED, GUID_OPTIONS, streams only on request.

What the daemon's ArduPilot adapter meets on a real ArduCopter 4.x (``docs/mavlink.md``):
HEARTBEAT autopilot 3 with ``custom_mode`` the Copter mode number (STABILIZE 0 at
boot, GUIDED 4, LOITER 5, LAND 9, POSHOLD 16); DO_SET_MODE (1, mode); refusals
acked FAILED; parameters sent as floats (a C cast); no telemetry until a link asks
for it (SET_MESSAGE_INTERVAL or REQUEST_DATA_STREAM); SET_ATTITUDE_TARGET only in
GUIDED, its thrust a climb rate unless ``GUID_OPTIONS`` bit 3 is set; when the
setpoints stop for ``GUID_TIMEOUT`` the vehicle holds, still in GUIDED.
"""

from __future__ import annotations

import math

from offboard_vtol.link.dialect import mavlink

from .modes import Mode
from .offboard import decode_ardupilot_attitude_target, rates_over_limit
from .params import (
    MAV_PARAM_TYPE_INT8,
    MAV_PARAM_TYPE_INT16,
    MAV_PARAM_TYPE_INT32,
    MAV_PARAM_TYPE_REAL32,
    Param,
    ParamTable,
)
from .personality import Personality

__all__ = ["ARDUCOPTER", "COPTER_MODES"]

COPTER_MODES = {
    Mode.STABILIZE: 0,
    Mode.MISSION: 3,
    Mode.OFFBOARD: 4,
    Mode.HOLD: 5,
    Mode.RTL: 6,
    Mode.LAND: 9,
    Mode.POSCTL: 16,
}
_LABELS = {
    Mode.STABILIZE: "STABILIZE",
    Mode.OFFBOARD: "GUIDED",
    Mode.HOLD: "LOITER",
    Mode.LAND: "LAND",
    Mode.RTL: "RTL",
    Mode.MISSION: "AUTO",
    Mode.POSCTL: "POSHOLD",
    Mode.TAKEOFF: "GUIDED",
}

# the streams a REQUEST_DATA_STREAM group turns on (ArduPilot's GCS_MAVLINK::stream_entries, the ones we have)
DATA_STREAM_GROUPS = {
    mavlink.MAV_DATA_STREAM_RAW_SENSORS: ("HIGHRES_IMU",),
    mavlink.MAV_DATA_STREAM_EXTENDED_STATUS: ("SYS_STATUS", "GPS_RAW_INT", "EXTENDED_SYS_STATE", "BATTERY_STATUS"),
    mavlink.MAV_DATA_STREAM_POSITION: ("GLOBAL_POSITION_INT", "LOCAL_POSITION_NED"),
    mavlink.MAV_DATA_STREAM_EXTRA1: ("ATTITUDE",),
    mavlink.MAV_DATA_STREAM_EXTRA2: ("ATTITUDE_QUATERNION",),
    mavlink.MAV_DATA_STREAM_EXTRA3: ("SYSTEM_TIME",),
}

ARDUPILOT_RATE_MAX_DEG_S = 720.0  # deg/s: twice ArduCopter's ACRO_RP_RATE; its ATC_RATE_*_MAX default is 0 (none)


class _ArduCopter(Personality):
    name = "ardupilot"
    autopilot = mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
    initial_mode = Mode.STABILIZE
    modes = tuple(COPTER_MODES)
    refused = mavlink.MAV_RESULT_FAILED
    force_arm = 2989
    force_disarm = 21196
    bytewise_params = False
    offboard_label = "GUIDED"
    offboard_entry_needs_signal = False
    offboard_loss = "hold"
    mode_after_disarm = None
    mode_after_takeoff = Mode.OFFBOARD  # NAV_TAKEOFF in GUIDED: climb, then hold in GUIDED
    onboard_rates = {"HEARTBEAT": 1.0}  # everything else only on request
    normal_rates = {"HEARTBEAT": 1.0}
    data_stream_groups = DATA_STREAM_GROUPS
    firmware_version = (4 << 24) | (6 << 16) | (2 << 8) | 255  # 4.6.2 "official"
    deviations = (
        "GUID_TIMEOUT: after the setpoints stop the vehicle holds its position (ArduCopter levels and "
        "holds its height, drifting horizontally).",
        "STABILIZE (the boot mode) holds like LOITER: there is no RC to fly it by hand.",
        "A thrust read as a climb rate is flown by a vertical-speed loop of the simulator, not by "
        "ArduCopter's position controller.",
    )

    def custom_mode(self, mode: Mode) -> int:
        return COPTER_MODES[Mode.OFFBOARD if mode is Mode.TAKEOFF else mode]

    def base_mode(self, mode: Mode, armed: bool) -> int:
        """ArduCopter: custom mode, stabilize and manual input always; guided in GUIDED; armed bit."""
        b = (
            mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            | mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED
            | mavlink.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
        )
        if mode in (Mode.OFFBOARD, Mode.TAKEOFF):
            b |= mavlink.MAV_MODE_FLAG_GUIDED_ENABLED
        if armed:
            b |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        return b

    def label(self, mode: Mode) -> str:
        return _LABELS[mode]

    def requested_mode(self, base: float, p2: float, p3: float) -> Mode | None:
        for m, n in COPTER_MODES.items():
            if n == int(p2):
                return m
        return None

    def set_mode_params(self, custom_mode: int, base_mode: int) -> tuple[float, float, float]:
        return float(base_mode), float(custom_mode), 0.0

    def params(self, vehicle, instance: int, geometry) -> ParamTable:
        I8, I16, I32, R = MAV_PARAM_TYPE_INT8, MAV_PARAM_TYPE_INT16, MAV_PARAM_TYPE_INT32, MAV_PARAM_TYPE_REAL32
        hover = vehicle.mass * 9.81 / vehicle.thrust_max
        return ParamTable(
            [
                Param("SYSID_THISMAV", self.sysid(instance), I16, 1, 255),
                Param("FRAME_CLASS", 2, I8, 0, 17),  # hexa
                Param("GUID_OPTIONS", 0, I32, 0, 1023),
                Param("GUID_TIMEOUT", 3.0, R, 0.1, 5.0),
                Param("MOT_THST_HOVER", round(hover, 4), R, 0.125, 0.6875),
                Param("WPNAV_SPEED_UP", 250.0, R, 10.0, 1000.0),  # cm/s
                Param("WPNAV_SPEED", 1000.0, R, 10.0, 2000.0),  # cm/s
                Param("RTL_ALT", 1500.0, R, 30.0, 300000.0),  # cm
                Param("WPNAV_SPEED_DN", 150.0, R, 10.0, 500.0),  # cm/s
                Param("LAND_SPEED", 50.0, R, 30.0, 200.0),  # cm/s
                Param("PILOT_TKOFF_ALT", 0.0, R, 0.0, 1000.0),
                Param("DISARM_DELAY", 10, I8, 0, 127),
                Param("ARMING_CHECK", 1, I32, 0, 0x7FFFFFFF),
            ]
        )

    def offboard_timeout(self, params: ParamTable) -> float:
        return float(params["GUID_TIMEOUT"])

    def decode_attitude_target(self, ap, msg) -> str | None:
        p = ap.params
        why = rates_over_limit(msg, (ARDUPILOT_RATE_MAX_DEG_S,) * 3)
        if why is not None:
            return why
        return decode_ardupilot_attitude_target(
            ap.sp,
            msg,
            ap.t,
            ap.mode is Mode.OFFBOARD,
            int(p["GUID_OPTIONS"]),
            ap.vehicle.thrust_max,
            float(p["WPNAV_SPEED_UP"]) / 100.0,
            float(p["WPNAV_SPEED_DN"]) / 100.0,
        )

    def speeds(self, params: ParamTable) -> tuple[float, float]:
        return float(params["WPNAV_SPEED_UP"]) / 100.0, float(params["LAND_SPEED"]) / 100.0

    def auto_disarm(self, params: ParamTable) -> tuple[float, float]:
        return float(params["DISARM_DELAY"]), 1.0

    def return_plan(self, params: ParamTable) -> tuple[float, float, float]:
        """RTL_ALT [cm] up and home, then straight down (RTL_ALT_FINAL 0); WPNAV_SPEED [cm/s]."""
        alt = float(params["RTL_ALT"]) / 100.0
        return alt, alt, float(params["WPNAV_SPEED"]) / 100.0

    def takeoff_altitude(self, p7: float, home_alt: float, params: ParamTable, here: float) -> float:
        """param7 is the altitude above home [m]."""
        return p7 if math.isfinite(p7) and p7 > 0.0 else 2.5


ARDUCOPTER = _ArduCopter()
