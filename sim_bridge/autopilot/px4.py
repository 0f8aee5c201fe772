"""The PX4 personality: custom_mode encoding, base_mode, default streams and parameters.

``custom_mode = main << 16 | sub << 24`` (``px4_custom_mode.h``); ``base_mode`` as
PX4's HEARTBEAT stream builds it; INT32 parameters travel bytewise; stream rates
of ``Mavlink::configure_streams_to_default`` (``docs/mavlink.md`` has the tables).
"""

from __future__ import annotations

import math

from offboard_vtol.link import frames
from offboard_vtol.link.dialect import mavlink
from offboard_vtol.vehicle import ca_rotor_params

from .modes import Mode
from .offboard import (
    MULTIROTOR_TYPES,
    decode_px4_attitude_target,
    rates_over_limit,
    take_px4_attitude_frame,
)
from .params import MAV_PARAM_TYPE_INT32, MAV_PARAM_TYPE_REAL32, Param, ParamTable
from .personality import Personality
from .position_target import decode_global_int, decode_local_ned

__all__ = ["PX4", "MAIN", "AUTO_SUB", "custom_mode", "decode_custom_mode", "base_mode", "ONBOARD_RATES", "NORMAL_RATES"]

MAIN = {
    "MANUAL": 1,
    "ALTCTL": 2,
    "POSCTL": 3,
    "AUTO": 4,
    "ACRO": 5,
    "OFFBOARD": 6,
    "STABILIZED": 7,
    "RATTITUDE_LEGACY": 8,
    "SIMPLE": 9,
    "TERMINATION": 10,
    "ALTITUDE_CRUISE": 11,
}
AUTO_SUB = {
    "READY": 1,
    "TAKEOFF": 2,
    "LOITER": 3,
    "MISSION": 4,
    "RTL": 5,
    "LAND": 6,
    "FOLLOW_TARGET": 8,
    "PRECLAND": 9,
    "VTOL_TAKEOFF": 10,
}
_NAMES = {
    Mode.HOLD: ("AUTO", "LOITER"),
    Mode.LAND: ("AUTO", "LAND"),
    Mode.TAKEOFF: ("AUTO", "TAKEOFF"),
    Mode.RTL: ("AUTO", "RTL"),
    Mode.MISSION: ("AUTO", "MISSION"),
    Mode.POSCTL: ("POSCTL", None),
    Mode.OFFBOARD: ("OFFBOARD", None),
}

# MAV_MODE_FLAG bits
CUSTOM_MODE_ENABLED, TEST_ENABLED, AUTO_ENABLED, GUIDED_ENABLED = 1, 2, 4, 8
STABILIZE_ENABLED, HIL_ENABLED, MANUAL_INPUT_ENABLED, SAFETY_ARMED = 16, 32, 64, 128

# PX4 default stream rates [Hz] (Mavlink::configure_streams_to_default); onboard = the API link
ONBOARD_RATES = {
    "HEARTBEAT": 1.0,
    "ATTITUDE": 100.0,
    "ATTITUDE_QUATERNION": 50.0,
    "LOCAL_POSITION_NED": 30.0,
    "ODOMETRY": 30.0,
    "HIGHRES_IMU": 50.0,
    "GLOBAL_POSITION_INT": 50.0,
    "GPS_RAW_INT": 10.0,
    "SYS_STATUS": 5.0,
    "EXTENDED_SYS_STATE": 5.0,
    "ATTITUDE_TARGET": 10.0,
    "ACTUATOR_OUTPUT_STATUS": 10.0,
    "BATTERY_STATUS": 0.5,
    "SYSTEM_TIME": 1.0,
    "HOME_POSITION": 0.5,
    "TIMESYNC": 10.0,
    "MISSION_CURRENT": 1.0,
}
NORMAL_RATES = {
    "HEARTBEAT": 1.0,
    "ATTITUDE": 15.0,
    "ATTITUDE_QUATERNION": 10.0,
    "LOCAL_POSITION_NED": 1.0,
    "GLOBAL_POSITION_INT": 5.0,
    "GPS_RAW_INT": 5.0,
    "SYS_STATUS": 1.0,
    "EXTENDED_SYS_STATE": 1.0,
    "ATTITUDE_TARGET": 2.0,
    "ACTUATOR_OUTPUT_STATUS": 1.0,
    "BATTERY_STATUS": 0.5,
    "HOME_POSITION": 0.5,
    "MISSION_CURRENT": 1.0,
}


def custom_mode(mode: Mode) -> int:
    """HEARTBEAT.custom_mode of a mode: ``main << 16 | sub << 24``."""
    main, sub = _NAMES[mode]
    return (MAIN[main] << 16) | ((AUTO_SUB[sub] if sub else 0) << 24)


def decode_custom_mode(main: int, sub: int) -> Mode | None:
    """The mode for (main, sub) of DO_SET_MODE / SET_MODE, or None if we do not fly it."""
    for m, (mm, ss) in _NAMES.items():
        if MAIN[mm] == main and (ss is None or AUTO_SUB[ss] == sub):
            return m
    return None


def base_mode(mode: Mode, armed: bool) -> int:
    """``1 | 128 armed | 16 attitude control | (4|8|16) auto``, as PX4's HEARTBEAT stream."""
    b = CUSTOM_MODE_ENABLED | (SAFETY_ARMED if armed else 0)
    if mode in (Mode.HOLD, Mode.LAND, Mode.TAKEOFF, Mode.RTL, Mode.MISSION):
        b |= AUTO_ENABLED | GUIDED_ENABLED | STABILIZE_ENABLED
    elif mode is Mode.POSCTL:
        b |= MANUAL_INPUT_ENABLED | STABILIZE_ENABLED
    elif mode is Mode.OFFBOARD:
        b |= GUIDED_ENABLED | STABILIZE_ENABLED
    return b


class _PX4(Personality):
    name = "px4"
    autopilot = mavlink.MAV_AUTOPILOT_PX4
    initial_mode = Mode.HOLD
    modes = tuple(_NAMES)
    refused = mavlink.MAV_RESULT_TEMPORARILY_REJECTED
    force_arm = 21196
    force_disarm = 21196
    bytewise_params = True
    offboard_label = "OFFBOARD"
    onboard_rates = ONBOARD_RATES
    normal_rates = NORMAL_RATES
    actuator_targets = True
    firmware_version = (1 << 24) | (14 << 16) | (0 << 8) | 255  # 1.14.0 "official"
    deviations = (
        "COM_OBL_RC_ACT is applied as is (0 Position, 4 Land, 5 Hold; others fall back to Hold): "
        "there is no RC, so PX4's NAV_RCL_ACT (Return) substitution is not modelled.",
        "Return (AUTO.RTL) is RTL_TYPE 0 without rally points or RTL_LAND_DELAY: climb to RTL_RETURN_ALT, "
        "fly home at MPC_XY_CRUISE, descend to RTL_DESCEND_ALT, land.",
        "SET_ATTITUDE_TARGET with attitude and rates: the rates are a full feed-forward omega_p of "
        "eq:cont_torque (PX4 uses only the yaw rate).",
        "SET_ACTUATOR_CONTROL_TARGET (group 0) is accepted as in PX4 <= 1.13, with controls[i] the "
        "relative thrust of rotor i+1 in [0, 1] (PX4 mixed group 0 as roll/pitch/yaw/thrust).",
        "Out-of-range or non-unit setpoints are rejected and counted (PX4 copies them unchecked).",
        "SET_POSITION_TARGET_* that PX4's position controller would find invalid (an axis with nothing to "
        "control, x and y not in pairs) are rejected and counted; PX4 accepts them and then falls into its "
        "position-control failsafe.",
        "SET_POSITION_TARGET_GLOBAL_INT with GLOBAL_RELATIVE_ALT_INT: the altitude is home's plus the one "
        "sent; PX4 v1.15 computes home_alt - alt - ref_alt, which agrees only while home and the EKF origin "
        "are at the same altitude.",
        "Position setpoints are flown by PX4's position-control structure (sim_bridge/px4_position.py, PX4's "
        "MPC_* defaults) with the hover thrust of the nominal vehicle (PX4's estimator converged).",
    )

    def custom_mode(self, mode: Mode) -> int:
        return custom_mode(mode)

    def base_mode(self, mode: Mode, armed: bool) -> int:
        return base_mode(mode, armed)

    def label(self, mode: Mode) -> str:
        main, sub = _NAMES[mode]
        return f"{main}.{sub}" if sub else main

    def requested_mode(self, base: float, p2: float, p3: float) -> Mode | None:
        return decode_custom_mode(int(p2), int(p3))

    def set_mode_params(self, custom_mode: int, base_mode: int) -> tuple[float, float, float]:
        return float(base_mode), float((custom_mode >> 16) & 0xFF), float((custom_mode >> 24) & 0xFF)

    def params(self, vehicle, instance: int, geometry) -> ParamTable:
        """PX4's parameters the simulator honours or reports, with the vehicle's rotor geometry."""
        I, R = MAV_PARAM_TYPE_INT32, MAV_PARAM_TYPE_REAL32
        ps = [
            Param("MAV_SYS_ID", self.sysid(instance), I, 1, 250),  # PX4's range
            Param("MAV_COMP_ID", 1, I, 1, 250),
            Param("MAV_TYPE", 13, I, 0, 22),  # PX4's values: generic .. VTOL, hexarotor 13
            Param("MAV_FWDEXTSP", 1, I, 0, 1),
            Param("COM_OF_LOSS_T", 1.0, R, 0.0, 60.0),
            Param("COM_OBL_RC_ACT", 0, I, 0, 7),
            Param("COM_DISARM_PRFLT", 10.0, R, -1.0, 20.0),
            Param("COM_DISARM_LAND", 2.0, R, -1.0, 20.0),
            Param("NAV_RCL_ACT", 2, I, 0, 6),
            Param("NAV_DLL_ACT", 0, I, 0, 6),
            Param("MPC_THR_HOVER", 0.5, R, 0.1, 0.8),
            Param("MIS_TAKEOFF_ALT", 2.5, R, 0.0, 100.0),
            Param("MPC_LAND_SPEED", 0.7, R, 0.2, 5.0),
            Param("MPC_TKO_SPEED", 1.5, R, 0.5, 5.0),
            Param("MPC_XY_CRUISE", 5.0, R, 3.0, 20.0),
            Param("RTL_RETURN_ALT", 60.0, R, 0.0, 150.0),
            Param("RTL_DESCEND_ALT", 30.0, R, 2.0, 100.0),
            Param("THR_MDL_FAC", 1.0, R, 0.0, 1.0),
            # the attitude P gains [1/s]: the autopilot sets them to K_R / K_omega of its torque law
            Param("MC_ROLL_P", 6.5, R, 0.0, 12.0),
            Param("MC_PITCH_P", 6.5, R, 0.0, 12.0),
            # the body-rate limits [deg/s]: offboard rate setpoints above them are rejected
            Param("MC_ROLLRATE_MAX", 220.0, R, 0.0, 1800.0),
            Param("MC_PITCHRATE_MAX", 220.0, R, 0.0, 1800.0),
            Param("MC_YAWRATE_MAX", 200.0, R, 0.0, 1800.0),
            Param("SYS_AUTOSTART", 4001, I, 0, 9999999),
            Param("CA_ROTOR_COUNT", geometry.n, I, 0, 12, readonly=True),
        ]
        # the rotor geometry is the vehicle file's (the plant's truth): read-only here
        for i, r in enumerate(ca_rotor_params(geometry)):  # FRD, as PX4's parameters are
            ps += [
                Param(f"CA_ROTOR{i}_PX", r.PX, R, readonly=True),
                Param(f"CA_ROTOR{i}_PY", r.PY, R, readonly=True),
                Param(f"CA_ROTOR{i}_PZ", r.PZ, R, readonly=True),
                Param(f"CA_ROTOR{i}_AX", r.AX, R, readonly=True),
                Param(f"CA_ROTOR{i}_AY", r.AY, R, readonly=True),
                Param(f"CA_ROTOR{i}_AZ", r.AZ, R, readonly=True),
                Param(f"CA_ROTOR{i}_CT", r.CT, R, 0.0, 100.0, readonly=True),
                Param(f"CA_ROTOR{i}_KM", r.KM, R, readonly=True),
            ]
        return ParamTable(ps)

    def offboard_timeout(self, params: ParamTable) -> float:
        return float(params["COM_OF_LOSS_T"])

    def decode_attitude_target(self, ap, msg) -> str | None:
        if int(ap.params["MAV_FWDEXTSP"]) != 1:
            return None
        p = ap.params
        limits = (p["MC_ROLLRATE_MAX"], p["MC_PITCHRATE_MAX"], p["MC_YAWRATE_MAX"])
        why = rates_over_limit(msg, limits)
        if why is not None:
            return why
        return decode_px4_attitude_target(
            ap.sp, msg, ap.t, ap.mode is Mode.OFFBOARD, int(p["MAV_TYPE"]), ap.newtons_per_unit_frd, limits
        )

    def take_attitude_target_frame(self, ap, data: bytes) -> int:
        """The daemon's setpoint (the attitude, the roll and pitch rates ignored) in OFFBOARD with
        MAV_FWDEXTSP on: :func:`~.offboard.take_px4_attitude_frame` (what :meth:`decode_attitude_target`
        does with it, in one compiled call)."""
        p = ap.params
        if ap.mode is not Mode.OFFBOARD or int(p["MAV_FWDEXTSP"]) != 1:
            return -1
        lim_yaw = math.radians(float(p["MC_YAWRATE_MAX"]))
        multirotor = int(p["MAV_TYPE"]) in MULTIROTOR_TYPES
        return take_px4_attitude_frame(
            ap.sp, data, ap.sysid, ap.compid, ap.t_us, ap.t, ap.newtons_per_unit_frd, lim_yaw, multirotor
        )

    def decode_position_target(self, ap, msg) -> str | None:
        """PX4's SET_POSITION_TARGET_LOCAL_NED / _GLOBAL_INT: the proof of life in every mode, the
        setpoint flown by the position controller in OFFBOARD (``position_target``)."""
        if int(ap.params["MAV_FWDEXTSP"]) != 1:
            return None
        if msg.get_type() == "SET_POSITION_TARGET_LOCAL_NED":
            ts, why = decode_local_ned(msg, frames.R_ned_frd_from_R_enu_flu(ap.sim.R))
        else:
            ts, why = decode_global_int(msg, ap.local_ned_from_geodetic, ap.home[2])
        if ts is None:
            return why
        sp = ap.sp
        sp.t = ap.t  # offboard_control_mode: published in every mode
        if ap.mode is Mode.OFFBOARD:
            if sp.kind != "position":
                ap.commander.pos_ctrl.reset()
            sp.kind, sp.traj, sp.type_mask, sp.climb_rate = "position", ts, msg.type_mask, None
        return None

    def speeds(self, params: ParamTable) -> tuple[float, float]:
        return float(params["MPC_TKO_SPEED"]), float(params["MPC_LAND_SPEED"])

    def return_plan(self, params: ParamTable) -> tuple[float, float, float]:
        return float(params["RTL_RETURN_ALT"]), float(params["RTL_DESCEND_ALT"]), float(params["MPC_XY_CRUISE"])

    def auto_disarm(self, params: ParamTable) -> tuple[float, float]:
        return float(params["COM_DISARM_PRFLT"]), float(params["COM_DISARM_LAND"])

    def takeoff_altitude(self, p7: float, home_alt: float, params: ParamTable, here: float) -> float:
        """param7 is AMSL (navigator's ``Takeoff::set_takeoff_position``); NaN (MAVSDK) means
        MIS_TAKEOFF_ALT above where the vehicle is. Below the vehicle: the caller keeps it where it is."""
        if math.isfinite(p7):
            return p7 - home_alt
        return here + float(params["MIS_TAKEOFF_ALT"])


PX4 = _PX4()
