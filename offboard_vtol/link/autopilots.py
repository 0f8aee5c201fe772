"""What differs between PX4 and ArduPilot on the wire (``docs/mavlink.md``).

* PX4: modes are ``custom_mode = main << 16 | sub << 24`` set with MAV_CMD_DO_SET_MODE
  (1, main, sub); offboard is main 6; the offboard setpoint may carry ``thrust_body``.
* ArduPilot Copter: ``custom_mode`` is the mode number (GUIDED 4, LOITER 5, LAND 9),
  set with DO_SET_MODE (1, mode); SET_ATTITUDE_TARGET's thrust is a climb rate unless
  GUID_OPTIONS bit 3 (value 8) is set; no ``thrust_body``; all or none of the rate bits.
"""

from __future__ import annotations

from dataclasses import dataclass

from .dialect import mavlink

__all__ = ["Autopilot", "PX4", "ARDUPILOT", "autopilot_for", "GUID_OPTIONS_THRUST"]

GUID_OPTIONS_THRUST = 8  # ArduPilot: "SetAttitudeTarget interprets Thrust As Thrust"


@dataclass(frozen=True)
class Autopilot:
    name: str
    offboard_label: str
    modes: dict  # name -> (param2, param3) of DO_SET_MODE
    thrust_body: bool  # can take SET_ATTITUDE_TARGET.thrust_body
    abort_mode: str  # what Ctrl-C commands: Hold (PX4) or Land (ArduPilot)
    px4_modes: bool  # custom_mode = main << 16 | sub << 24 (PX4) or the mode number (ArduPilot)
    state_streams: tuple  # the telemetry the state is assembled from, requested at the control rate
    quiet_streams: tuple  # high-rate streams the daemon does not read: stopped on its link while it flies
    arm_first: bool  # arm, then switch to offboard (PX4); or switch to GUIDED, then arm (ArduPilot)

    def custom_mode(self, name: str) -> int:
        a, b = self.modes[name]
        return (a << 16) | (b << 24) if self.px4_modes else a

    def mode_name(self, custom_mode: int) -> str:
        for n in self.modes:
            if self.custom_mode(n) == custom_mode:
                return n
        if self.px4_modes:
            return f"main {(custom_mode >> 16) & 0xFF} sub {(custom_mode >> 24) & 0xFF}"
        return f"mode {custom_mode}"

    def in_offboard(self, hb) -> bool:
        return hb.custom_mode == self.custom_mode("offboard")

    def set_mode_params(self, name: str, armed: bool) -> list:
        a, b = self.modes[name]
        base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (mavlink.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
        return [float(base), float(a), float(b), 0.0, 0.0, 0.0, 0.0]


PX4 = Autopilot(
    "px4",
    "OFFBOARD",
    {"offboard": (6, 0), "hold": (4, 3), "land": (4, 6), "position": (3, 0)},
    thrust_body=True,
    abort_mode="hold",
    px4_modes=True,
    state_streams=("ODOMETRY",),
    quiet_streams=(
        "ATTITUDE",
        "HIGHRES_IMU",
        "GLOBAL_POSITION_INT",
        "ATTITUDE_QUATERNION",
        "LOCAL_POSITION_NED",
        "GPS_RAW_INT",
    ),
    arm_first=True,
)
ARDUPILOT = Autopilot(
    "ardupilot",
    "GUIDED",
    {"offboard": (4, 0), "hold": (5, 0), "land": (9, 0), "position": (16, 0)},
    thrust_body=False,
    abort_mode="land",
    px4_modes=False,
    state_streams=("ATTITUDE_QUATERNION", "LOCAL_POSITION_NED"),
    quiet_streams=(),
    arm_first=False,
)


def autopilot_for(heartbeat_autopilot: int, choice: str = "auto") -> Autopilot:
    """The adapter for ``HEARTBEAT.autopilot`` (12 PX4, 3 ArduPilot) or the user's choice."""
    if choice == "px4":
        return PX4
    if choice == "ardupilot":
        return ARDUPILOT
    if heartbeat_autopilot == mavlink.MAV_AUTOPILOT_PX4:
        return PX4
    if heartbeat_autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA:
        return ARDUPILOT
    raise ValueError(
        f"autopilot type {heartbeat_autopilot} is neither PX4 (12) nor ArduPilot (3): use --autopilot px4|ardupilot"
    )
