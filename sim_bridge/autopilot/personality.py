"""What an autopilot looks like on the wire, as one object: PX4 or ArduCopter.

The commander flies :class:`~sim_bridge.autopilot.modes.Mode` behaviours; a
personality names and encodes them (HEARTBEAT ``custom_mode`` and ``base_mode``,
DO_SET_MODE parameters), says which MAV_RESULT a refusal gets, which streams run
before anyone asks, which parameters exist and how their values travel, how the
offboard setpoint is decoded and what happens when its stream stops.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

from .modes import Mode
from .params import ParamTable

__all__ = ["Personality"]


class Personality(ABC):
    name: str = ""
    autopilot: int = 0  # HEARTBEAT.autopilot (MAV_AUTOPILOT_*)
    mav_type: int = 13  # HEARTBEAT.type: hexarotor
    initial_mode: Mode = Mode.HOLD
    modes: tuple = ()  # the modes a mode request may select
    refused: int = 1  # MAV_RESULT of a refused command (mode, arming)
    force_arm: int = 21196  # param2 of ARM_DISARM that skips the arming checks
    force_disarm: int = 21196  # param2 of ARM_DISARM that disarms in flight
    bytewise_params: bool = True  # INT32 values travel bytewise (PX4) or as a C cast (ArduPilot)
    offboard_label: str = "OFFBOARD"
    offboard_entry_needs_signal = True  # OFFBOARD is refused without a live setpoint (PX4)
    offboard_loss: str = "fallback"  # setpoints stopped: "fallback" to another mode (PX4) or "hold" (ArduCopter)
    mode_after_disarm: Mode | None = Mode.HOLD
    mode_after_takeoff: Mode = Mode.HOLD
    onboard_rates: dict = {}  # Hz, the API link's streams before anyone asks
    normal_rates: dict = {}  # Hz, the GCS link's
    actuator_targets = False  # SET_ACTUATOR_CONTROL_TARGET accepted (PX4 <= 1.13)
    data_stream_groups: dict = {}  # REQUEST_DATA_STREAM id -> streams (ArduPilot; PX4 ignores it)
    firmware_version: int = 0  # AUTOPILOT_VERSION.flight_sw_version: major << 24 | minor << 16 | patch << 8 | type
    deviations: tuple = ()  # where the simulation departs from the real autopilot

    @abstractmethod
    def custom_mode(self, mode: Mode) -> int:
        """HEARTBEAT.custom_mode of a mode."""

    @abstractmethod
    def base_mode(self, mode: Mode, armed: bool) -> int:
        """HEARTBEAT.base_mode of a mode."""

    @abstractmethod
    def label(self, mode: Mode) -> str:
        """The mode's name as the autopilot's own tools print it."""

    @abstractmethod
    def requested_mode(self, base: float, p2: float, p3: float) -> Mode | None:
        """The mode DO_SET_MODE(base, p2, p3) asks for, or None if it is not one we fly."""

    @abstractmethod
    def set_mode_params(self, custom_mode: int, base_mode: int) -> tuple[float, float, float]:
        """SET_MODE (#11) as the DO_SET_MODE parameters it stands for."""

    @abstractmethod
    def params(self, vehicle, instance: int, geometry) -> ParamTable:
        """The parameter table of a vehicle instance."""

    @abstractmethod
    def offboard_timeout(self, params: ParamTable) -> float:
        """s: a setpoint older than this is no offboard signal (COM_OF_LOSS_T, GUID_TIMEOUT)."""

    @abstractmethod
    def speeds(self, params: ParamTable) -> tuple[float, float]:
        """m/s: (take-off climb, landing descent) of the onboard modes."""

    @abstractmethod
    def return_plan(self, params: ParamTable) -> tuple[float, float, float]:
        """Return mode: (return altitude, descend altitude) [m above home], cruise speed [m/s]."""

    @abstractmethod
    def auto_disarm(self, params: ParamTable) -> tuple[float, float]:
        """s: disarm after arming without a take-off, and after landing (<= 0: never)."""

    @abstractmethod
    def takeoff_altitude(self, p7: float, home_alt: float, params: ParamTable, here: float) -> float:
        """m above home of MAV_CMD_NAV_TAKEOFF with param7 ``p7``; ``here`` the vehicle's height above home."""

    @abstractmethod
    def decode_attitude_target(self, ap, msg) -> str | None:
        """Apply SET_ATTITUDE_TARGET to ``ap.sp`` by this autopilot's rules; the rejection reason or None."""

    def take_attitude_target_frame(self, ap, data: bytes) -> int:
        """Apply a SET_ATTITUDE_TARGET, given as its whole datagram, the way :meth:`decode_attitude_target`
        applies its message when that accepts it, where this autopilot can in a few steps (the frame's
        checks, its target, its stamp at or before ``ap.t_us``): the stamp [us] if done; -1, with
        nothing done, for the rest (then parse and decode it). None can by default."""
        return -1

    def decode_position_target(self, ap, msg) -> str | None:
        """Apply SET_POSITION_TARGET_LOCAL_NED / _GLOBAL_INT to ``ap.sp``; the rejection reason or
        None. By default they are ignored (not flown here)."""
        return None

    def sysid(self, instance: int) -> int:
        return 1 + instance
