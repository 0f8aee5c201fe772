"""The simulated autopilot's behaviour, driven by a ground-station client in lockstep (simulated time only).

The same autopilot ``vtol-sim serve`` puts on UDP (tests/sitl checks that wiring); here
every wait is in simulated seconds, so rates, timeouts and failsafes are exact.
"""

import math

import numpy as np
import pytest

from offboard_vtol.config import load_vehicle
from offboard_vtol.link import frames
from offboard_vtol.link.dialect import mavlink as mv
from offboard_vtol.vehicle import RotorGeometry, px4_thrust_scale
from sim_bridge.autopilot import ARDUCOPTER
from sim_bridge.autopilot.params import encode_param
from sim_bridge.lockstep import Lockstep
from tests.support.gcs import AltitudeHold, Gcs, q_level
from tests.support.mav import TILT

HOLD, POSCTL, OFFBOARD, LAND, TAKEOFF = 50593792, 196608, 393216, 100925440, 33816576
VEH = load_vehicle(TILT)
N = px4_thrust_scale(RotorGeometry(VEH.rotors))  # N per unit normalised thrust, FRD


def px4():
    return Gcs(Lockstep(VEH))


def test_offboard_hover_step_and_stream_loss_fallback():
    g = px4()
    hb = g.recv("HEARTBEAT")
    assert (hb.type, hb.autopilot) == (mv.MAV_TYPE_HEXAROTOR, mv.MAV_AUTOPILOT_PX4)
    assert hb.custom_mode == HOLD and hb.base_mode & 1 and not hb.base_mode & 128
    client = AltitudeHold(g, N[2])
    # OFFBOARD is refused without a setpoint
    assert g.command(mv.MAV_CMD_DO_SET_MODE, 1, 6, 0) == mv.MAV_RESULT_TEMPORARILY_REJECTED
    assert g.saw_text("Offboard")
    assert g.command(mv.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mv.MAV_RESULT_ACCEPTED
    client.start()
    g.pump(1.2)  # > 1 s of setpoints
    assert g.command(mv.MAV_CMD_DO_SET_MODE, 1, 6, 0) == mv.MAV_RESULT_ACCEPTED
    hb = g.recv("HEARTBEAT", 2.0)
    assert hb.custom_mode == OFFBOARD and hb.base_mode & 128  # at the next heartbeat
    g.pump(12.0)  # hover at 1 m
    lp = g.latest("LOCAL_POSITION_NED")
    assert abs(-lp.z - 1.0) < 0.05 and math.hypot(lp.vx, lp.vy) < 0.05
    assert g.latest("EXTENDED_SYS_STATE").landed_state == mv.MAV_LANDED_STATE_IN_AIR
    # attitude step: roll 5 deg right (NED/FRD), nose east
    client.q = list(frames.quat_ned_frd_from_euler(math.radians(5), 0.0, math.pi / 2))
    g.pump(2.0)
    att = g.latest("ATTITUDE")
    assert abs(math.degrees(att.roll) - 5.0) < 0.5 and abs(math.degrees(att.yaw) - 90.0) < 1.0
    at = g.latest("ATTITUDE_TARGET")
    assert at.type_mask == 7 and abs(at.q[0] - client.q[0]) < 1e-6
    client.q = q_level()
    g.pump(2.0)
    # stop the stream: Position after COM_OF_LOSS_T (1 s), seen at the next heartbeat
    g.stop_periodic()
    t_stop = g.h.now()
    hb = g.recv("HEARTBEAT", 5.0, lambda h: h.custom_mode != OFFBOARD)
    assert hb is not None and hb.custom_mode == POSCTL and hb.system_status == mv.MAV_STATE_CRITICAL
    assert 1.0 < g.h.now() - t_stop <= 2.01
    assert g.saw_text("offboard signal lost")
    g.pump(3.0)  # Position holds the vehicle in the air
    assert -g.latest("LOCAL_POSITION_NED").z > 0.8


@pytest.mark.parametrize("action,mode", [(4, LAND), (5, HOLD), (0, POSCTL)])
def test_fallback_is_selectable(action, mode):
    g = px4()
    g.send(
        mv.MAVLink_param_set_message(
            1, 1, b"COM_OBL_RC_ACT", encode_param(action, mv.MAV_PARAM_TYPE_INT32), mv.MAV_PARAM_TYPE_INT32
        )
    )
    pv = g.recv("PARAM_VALUE", 2, lambda v: v.param_id == "COM_OBL_RC_ACT")
    assert pv.param_value == encode_param(action, mv.MAV_PARAM_TYPE_INT32)
    client = AltitudeHold(g, N[2]).start()
    assert g.command(mv.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    g.pump(1.2)
    assert g.command(mv.MAV_CMD_DO_SET_MODE, 1, 6, 0) == 0
    g.pump(3.0)
    g.stop_periodic()
    hb = g.recv("HEARTBEAT", 5, lambda h: h.custom_mode != OFFBOARD)
    assert hb.custom_mode == mode
    if mode == LAND:  # lands, then auto-disarms after COM_DISARM_LAND
        assert g.wait_for(lambda gg: not gg.messages["HEARTBEAT"].base_mode & 128, 15)
        assert g.latest("EXTENDED_SYS_STATE").landed_state == mv.MAV_LANDED_STATE_ON_GROUND
    del client


def test_parameters_list_read_set():
    g = px4()
    g.send(mv.MAVLink_param_request_list_message(1, 1))
    got = {}
    while True:
        v = g.recv("PARAM_VALUE", 0.5)
        if v is None:
            break
        got[v.param_id] = v
    for name in (
        "COM_OF_LOSS_T",
        "COM_OBL_RC_ACT",
        "MAV_TYPE",
        "MPC_THR_HOVER",
        "MIS_TAKEOFF_ALT",
        "CA_ROTOR_COUNT",
        "CA_ROTOR0_PX",
        "CA_ROTOR5_AZ",
        "CA_ROTOR3_KM",
    ):
        assert name in got, name
    n = next(iter(got.values())).param_count
    assert len(got) == n and sorted(v.param_index for v in got.values()) == list(range(n))
    assert got["MAV_TYPE"].param_value == encode_param(13, mv.MAV_PARAM_TYPE_INT32)  # bytewise
    assert got["MAV_TYPE"].param_type == mv.MAV_PARAM_TYPE_INT32
    assert got["COM_OF_LOSS_T"].param_value == pytest.approx(1.0)
    # rotor 1 (index 0) on +x, tilted: its axis has a y component (FRD: -y of FLU)
    assert got["CA_ROTOR0_PX"].param_value == pytest.approx(0.25)
    assert abs(got["CA_ROTOR0_AY"].param_value) == pytest.approx(math.sin(math.radians(20)), abs=1e-6)
    # read by name and by index, set a float
    g.send(mv.MAVLink_param_request_read_message(1, 1, b"MIS_TAKEOFF_ALT", -1))
    v = g.recv("PARAM_VALUE", 1, lambda v: v.param_id == "MIS_TAKEOFF_ALT")
    assert v.param_value == pytest.approx(2.5)
    g.send(mv.MAVLink_param_request_read_message(1, 1, b"", v.param_index))
    assert g.recv("PARAM_VALUE", 1, lambda w: w.param_index == v.param_index).param_id == "MIS_TAKEOFF_ALT"
    g.send(mv.MAVLink_param_set_message(1, 1, b"MIS_TAKEOFF_ALT", 3.5, mv.MAV_PARAM_TYPE_REAL32))
    assert g.recv("PARAM_VALUE", 1, lambda w: w.param_id == "MIS_TAKEOFF_ALT").param_value == pytest.approx(3.5)
    # out of range: rejected, the old value echoed, a STATUSTEXT
    g.send(mv.MAVLink_param_set_message(1, 1, b"COM_OF_LOSS_T", 100.0, mv.MAV_PARAM_TYPE_REAL32))
    assert g.recv("PARAM_VALUE", 1, lambda w: w.param_id == "COM_OF_LOSS_T").param_value == pytest.approx(1.0)
    assert g.saw_text("rejected")


def test_request_message_answers_and_unknown_commands():
    g = px4()
    for mid, name in (
        (mv.MAVLINK_MSG_ID_AUTOPILOT_VERSION, "AUTOPILOT_VERSION"),
        (mv.MAVLINK_MSG_ID_HOME_POSITION, "HOME_POSITION"),
        (300, "PROTOCOL_VERSION"),
    ):
        assert g.command(mv.MAV_CMD_REQUEST_MESSAGE, mid) == mv.MAV_RESULT_ACCEPTED
        assert name in g.messages, name  # sent before the ack
    av = g.messages["AUTOPILOT_VERSION"]
    assert av.capabilities & mv.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    assert av.capabilities & mv.MAV_PROTOCOL_CAPABILITY_MAVLINK2 and av.flight_sw_version >> 24 == 1
    hp = g.messages["HOME_POSITION"]
    assert hp.latitude == 473977420 and hp.altitude == 488000
    assert g.command(mv.MAV_CMD_REQUEST_MESSAGE, mv.MAVLINK_MSG_ID_VFR_HUD) == mv.MAV_RESULT_DENIED
    assert g.command(31000) == mv.MAV_RESULT_UNSUPPORTED
    assert g.saw_text("31000")
    for mt in (0, 1, 2):  # MISSION_COUNT 0 for each mission type
        g.send(mv.MAVLink_mission_request_list_message(1, 1, mt))
        mc = g.recv("MISSION_COUNT", 1, lambda c, mt=mt: c.mission_type == mt)
        assert mc is not None and mc.count == 0
    g.send(mv.MAVLink_timesync_message(0, 123456789))
    ts = g.recv("TIMESYNC", 1, lambda x: x.ts1 == 123456789)
    assert ts is not None and ts.tc1 == pytest.approx(g.h.now() * 1e9, abs=3e6)  # simulated time [ns]
    g.send(mv.MAVLink_ping_message(42, 7, 0, 0))
    pg = g.recv("PING", 1, lambda x: x.seq == 7)
    assert pg is not None and pg.target_system == 255 and pg.time_usec == 42


def test_telemetry_and_rates():
    g = px4()
    g.pump(0.5)
    g.counts.clear()
    t0 = g.h.now()
    g.pump(6.0)
    span = g.h.now() - t0
    names = [
        "ATTITUDE",
        "ATTITUDE_QUATERNION",
        "LOCAL_POSITION_NED",
        "ODOMETRY",
        "HIGHRES_IMU",
        "GLOBAL_POSITION_INT",
        "GPS_RAW_INT",
        "SYS_STATUS",
        "EXTENDED_SYS_STATE",
        "ATTITUDE_TARGET",
        "ACTUATOR_OUTPUT_STATUS",
        "BATTERY_STATUS",
        "SYSTEM_TIME",
        "HEARTBEAT",
        "TIMESYNC",
        "HOME_POSITION",
    ]
    assert all(g.counts.get(n, 0) > 0 for n in names), g.counts
    # PX4's onboard defaults, exactly in simulated time (one period of slack at the edges)
    for name, rate in (
        ("ATTITUDE", 100),
        ("ATTITUDE_QUATERNION", 50),
        ("LOCAL_POSITION_NED", 30),
        ("ODOMETRY", 30),
        ("HIGHRES_IMU", 50),
        ("HEARTBEAT", 1),
        ("SYS_STATUS", 5),
    ):
        assert abs(g.counts[name] - rate * span) <= 1.0, (name, g.counts[name], rate * span)
    att = g.messages["ATTITUDE"]  # on the ground, level, nose east: NED yaw 90 deg
    assert abs(att.roll) < 1e-6 and abs(math.degrees(att.yaw) - 90) < 1e-4
    ss = g.messages["SYS_STATUS"]
    for bit in (
        mv.MAV_SYS_STATUS_SENSOR_3D_GYRO,
        mv.MAV_SYS_STATUS_SENSOR_3D_ACCEL,
        mv.MAV_SYS_STATUS_SENSOR_GPS,
        mv.MAV_SYS_STATUS_PREARM_CHECK,
    ):
        assert ss.onboard_control_sensors_present & bit and ss.onboard_control_sensors_health & bit
    assert g.messages["HIGHRES_IMU"].zacc == pytest.approx(-9.81, abs=0.01)  # specific force at rest, FRD
    gp = g.messages["GLOBAL_POSITION_INT"]
    assert gp.lat == 473977420 and gp.relative_alt == 0
    assert g.messages["GPS_RAW_INT"].fix_type == 3
    assert g.messages["EXTENDED_SYS_STATE"].landed_state == mv.MAV_LANDED_STATE_ON_GROUND
    od = g.messages["ODOMETRY"]
    assert od.frame_id == mv.MAV_FRAME_LOCAL_NED and od.child_frame_id == mv.MAV_FRAME_BODY_FRD
    # SET_MESSAGE_INTERVAL: ATTITUDE at 10 Hz, stopped, back to its default; unknown streams FAILED
    assert g.command(mv.MAV_CMD_SET_MESSAGE_INTERVAL, mv.MAVLINK_MSG_ID_ATTITUDE, 100000) == 0
    g.counts.clear()
    g.pump(3.0)
    assert abs(g.counts["ATTITUDE"] - 30) <= 1
    assert g.command(mv.MAV_CMD_SET_MESSAGE_INTERVAL, mv.MAVLINK_MSG_ID_ATTITUDE, -1) == 0
    g.counts.clear()
    g.pump(1.0)
    assert g.counts.get("ATTITUDE", 0) == 0
    assert g.command(mv.MAV_CMD_SET_MESSAGE_INTERVAL, mv.MAVLINK_MSG_ID_ATTITUDE, 0) == 0
    g.counts.clear()
    g.pump(1.0)
    assert abs(g.counts["ATTITUDE"] - 100) <= 1
    assert g.command(mv.MAV_CMD_SET_MESSAGE_INTERVAL, 12345, 1000) == mv.MAV_RESULT_FAILED


def test_bad_setpoints_are_rejected_and_counted():
    g = px4()
    c = g.h.ap.counters
    before = c["bad_setpoint"]
    g.attitude([float("nan"), 0, 0, 0], 0.5)
    g.attitude([0.5, 0, 0, 0], 0.5)  # not unit
    g.attitude([1.0, 0, 0, 0], 1.5)  # thrust > 1
    g.attitude([1.0, 0, 0, 0], 0.0, mask=39, thrust_body=(0.0, 2.0, -0.5))
    g.send(mv.MAVLink_set_actuator_control_target_message(0, 0, 1, 1, [0.5, 0.5, 0.5, 1.5, 0.5, 0.5, 0, 0]))
    g.pump(0.1)
    assert c["bad_setpoint"] == before + 5
    # no proof of life from them: OFFBOARD still refused
    assert g.command(mv.MAV_CMD_DO_SET_MODE, 1, 6, 0) == mv.MAV_RESULT_TEMPORARILY_REJECTED


def test_arming_checks_takeoff_land_and_auto_disarm():
    g = px4()
    # auto-disarm COM_DISARM_PRFLT = 10 s after arming without a take-off
    assert g.command(mv.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    t_arm = g.h.now()
    assert g.saw_text("Auto-disarm", 12)
    assert 10.0 <= g.h.now() - t_arm <= 10.02
    assert g.wait_for(lambda gg: not gg.messages["HEARTBEAT"].base_mode & 128, 2)
    # arming in Land is refused
    assert g.command(mv.MAV_CMD_DO_SET_MODE, 1, 4, 6) == 0
    assert g.command(mv.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mv.MAV_RESULT_TEMPORARILY_REJECTED
    assert g.saw_text("Arming denied")
    assert g.command(mv.MAV_CMD_DO_SET_MODE, 1, 4, 3) == 0
    # takeoff to MIS_TAKEOFF_ALT, then Hold
    assert g.command(mv.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    nan = float("nan")
    assert g.command(mv.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, nan, nan, nan, nan) == 0
    assert g.wait_for(
        lambda gg: gg.messages["HEARTBEAT"].custom_mode == HOLD and -gg.messages["LOCAL_POSITION_NED"].z > 2.3, 20
    )
    assert abs(-g.latest("LOCAL_POSITION_NED").z - 2.5) < 0.15
    # disarm in the air is refused, unless forced
    assert g.command(mv.MAV_CMD_COMPONENT_ARM_DISARM, 0) == mv.MAV_RESULT_TEMPORARILY_REJECTED
    # Position holds; Land lands and auto-disarms
    assert g.command(mv.MAV_CMD_DO_SET_MODE, 1, 3, 0) == 0
    assert g.wait_for(lambda gg: gg.messages["HEARTBEAT"].custom_mode == POSCTL, 2)
    assert -g.latest("LOCAL_POSITION_NED").z > 2.3
    assert g.command(mv.MAV_CMD_NAV_LAND) == 0
    assert g.wait_for(lambda gg: not gg.messages["HEARTBEAT"].base_mode & 128, 20)
    assert g.latest("EXTENDED_SYS_STATE").landed_state == mv.MAV_LANDED_STATE_ON_GROUND
    # force-disarm in the air
    assert g.command(mv.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    assert g.command(mv.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 488.0 + 2.0) == 0  # param7 AMSL: 2 m up
    assert g.wait_for(lambda gg: -gg.messages["LOCAL_POSITION_NED"].z > 1.0, 20)
    assert g.command(mv.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196) == 0
    assert g.wait_for(lambda gg: not gg.messages["HEARTBEAT"].base_mode & 128, 2)


def test_thrust_body_and_actuator_control_in_offboard():
    g = px4()
    assert g.command(mv.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    client = AltitudeHold(g, N[2]).start()
    g.pump(1.2)
    assert g.command(mv.MAV_CMD_DO_SET_MODE, 1, 6, 0) == 0
    g.pump(4.0)
    g.stop_periodic()
    # mask 39: level attitude with a lateral thrust of 0.2 x N_x forward (FRD x)
    g.every(0.01, lambda gg: gg.attitude(client.q, 0.0, mask=39, thrust_body=(0.2, 0.0, -9.81 / N[2])))
    g.pump(1.0)
    assert abs(math.degrees(g.latest("ATTITUDE").pitch)) < 0.5  # the body stays level
    # the body force the rotors make, from the published relative thrusts and the geometry
    geo = RotorGeometry(VEH.rotors)
    u = np.array(g.latest("ACTUATOR_OUTPUT_STATUS").actuator[:6])
    F_flu = (geo.k_f * geo.omega_max**2 * u) @ geo.u
    assert F_flu[0] == pytest.approx(0.2 * N[0], rel=0.02)  # forward: FRD x = FLU x
    assert F_flu[2] == pytest.approx(9.81, rel=0.02)
    assert g.latest("HIGHRES_IMU").xacc > 0.2  # the vehicle accelerates forward
    assert g.latest("ATTITUDE_TARGET").type_mask == 39
    g.stop_periodic()
    # actuator level: every rotor at 1.1 x the hover relative thrust climbs, tilts nothing
    u_hover = (9.81 / 6 / math.cos(math.radians(20))) / (1e-5 * 700**2)
    z0 = -g.latest("LOCAL_POSITION_NED").z
    g.every(
        0.01,
        lambda gg: gg.send(mv.MAVLink_set_actuator_control_target_message(0, 0, 1, 1, [u_hover * 1.1] * 6 + [0, 0])),
    )
    g.pump(1.5)
    aos = g.latest("ACTUATOR_OUTPUT_STATUS")
    assert aos.active == 6 and all(abs(a - u_hover * 1.1) < 0.01 for a in aos.actuator[:6])
    assert -g.latest("LOCAL_POSITION_NED").z > z0 + 0.2


def test_attitude_with_roll_and_pitch_rates_brings_px4s_competing_rate_setpoint():
    """PX4 v1.15 given an attitude *and* roll/pitch rates also publishes a rate setpoint whose
    thrust is the scalar ``thrust`` field alone; with thrust_body (scalar 0) every other control
    cycle has no thrust. Measured on real PX4 v1.15.2 (vtol-sim hil: HIL_ACTUATOR_CONTROLS
    alternating between the allocation and zeros); the bundled autopilot does the same, so a
    client that sends both finds out here, not on the vehicle."""
    g = px4()
    assert g.command(mv.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    client = AltitudeHold(g, N[2]).start()
    g.pump(1.2)
    assert g.command(mv.MAV_CMD_DO_SET_MODE, 1, 6, 0) == 0
    g.pump(4.0)
    z0 = -g.latest("LOCAL_POSITION_NED").z
    g.stop_periodic()
    hover_tb = (0.0, 0.0, -9.81 / N[2])
    # mask 32 (rates not ignored) with the hover thrust in thrust_body and 0 in thrust: it sinks
    g.every(0.004, lambda gg: gg.attitude(client.q, 0.0, mask=32, thrust_body=hover_tb))
    g.pump(1.0)
    assert -g.latest("LOCAL_POSITION_NED").z < z0 - 0.5  # half the cycles without thrust: falling
    g.stop_periodic()
    # mask 35 (roll/pitch rates ignored, yaw rate as feed-forward): the same thrust holds height
    client.start()
    g.pump(3.0)
    z1 = -g.latest("LOCAL_POSITION_NED").z
    g.stop_periodic()
    g.every(0.004, lambda gg: gg.attitude(client.q, 0.0, mask=35, thrust_body=hover_tb))
    g.pump(1.0)
    assert abs(-g.latest("LOCAL_POSITION_NED").z - z1) < 0.1


# ---------------------------------------------------------------------------------------------- ArduCopter
def ardu():
    return Gcs(Lockstep(VEH, personality=ARDUCOPTER))


def test_arducopter_streams_only_on_request():
    g = ardu()
    g.pump(3.0)
    assert set(g.counts) == {"HEARTBEAT"}
    hb = g.messages["HEARTBEAT"]
    assert hb.autopilot == mv.MAV_AUTOPILOT_ARDUPILOTMEGA and hb.custom_mode == 0  # STABILIZE at boot
    assert g.command(mv.MAV_CMD_SET_MESSAGE_INTERVAL, mv.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 1e6 / 50) == 0
    g.send(mv.MAVLink_request_data_stream_message(1, 1, mv.MAV_DATA_STREAM_EXTRA1, 20, 1))  # ATTITUDE
    g.counts.clear()
    g.pump(2.0)
    assert abs(g.counts["LOCAL_POSITION_NED"] - 100) <= 1 and abs(g.counts["ATTITUDE"] - 40) <= 1
    assert "ODOMETRY" not in g.counts and "GLOBAL_POSITION_INT" not in g.counts
    g.send(mv.MAVLink_request_data_stream_message(1, 1, mv.MAV_DATA_STREAM_EXTRA1, 20, 0))  # stop it
    g.counts.clear()
    g.pump(1.0)
    assert "ATTITUDE" not in g.counts


def test_arducopter_guided_thrust_options_and_timeout():
    """GIVEN ArduCopter in GUIDED WHEN SET_ATTITUDE_TARGET comes with GUID_OPTIONS 0 THEN thrust is a
    climb rate (0.5 holds); with bit 3 THEN a thrust fraction; when the setpoints stop for GUID_TIMEOUT
    the vehicle holds where it is, still in GUIDED."""
    g = ardu()
    assert g.command(mv.MAV_CMD_SET_MESSAGE_INTERVAL, mv.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 1e6 / 50) == 0
    g.send(mv.MAVLink_param_request_read_message(1, 1, b"GUID_OPTIONS", -1))
    pv = g.recv("PARAM_VALUE", 1)
    assert pv.param_id == "GUID_OPTIONS" and pv.param_value == 0.0  # a plain float (C cast)
    assert g.command(mv.MAV_CMD_DO_SET_MODE, 1, 4) == 0  # GUIDED, no setpoint needed
    assert g.command(mv.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    # climb rate: 0.75 climbs at (0.75 - 0.5) * 2 * WPNAV_SPEED_UP = 1.25 m/s
    g.every(0.02, lambda gg: gg.attitude(q_level(), 0.75))
    g.pump(3.0)
    lp = g.latest("LOCAL_POSITION_NED")
    assert -lp.vz == pytest.approx(1.25, abs=0.05)
    g.stop_periodic()
    g.every(0.02, lambda gg: gg.attitude(q_level(), 0.5))  # 0.5 holds the height
    g.pump(2.0)
    assert abs(g.latest("LOCAL_POSITION_NED").vz) < 0.05
    g.stop_periodic()
    # thrust as thrust: GUID_OPTIONS 8 (a C-cast float on the wire)
    g.send(mv.MAVLink_param_set_message(1, 1, b"GUID_OPTIONS", 8.0, mv.MAV_PARAM_TYPE_INT32))
    assert g.recv("PARAM_VALUE", 1, lambda v: v.param_id == "GUID_OPTIONS").param_value == 8.0
    hover = VEH.mass * 9.81 / VEH.thrust_max
    client = AltitudeHold(g, N[2], thrust_max=VEH.thrust_max)
    client.z_target = -g.latest("LOCAL_POSITION_NED").z + 1.0
    client.start()
    g.pump(6.0)
    lp = g.latest("LOCAL_POSITION_NED")
    assert abs(-lp.z - client.z_target) < 0.1
    assert g.h.ap.sp.thrust == pytest.approx(hover, rel=0.05)
    # setpoints stop: GUID_TIMEOUT (3 s) later it holds, still in GUIDED, still in the air
    g.stop_periodic()
    z_stop = -lp.z
    g.pump(8.0)
    assert g.messages["HEARTBEAT"].custom_mode == 4 and g.messages["HEARTBEAT"].base_mode & 128
    assert abs(-g.latest("LOCAL_POSITION_NED").z - z_stop) < 0.5


def test_arducopter_refusals_and_set_mode():
    g = ardu()
    assert g.command(mv.MAV_CMD_DO_SET_MODE, 1, 3) == mv.MAV_RESULT_FAILED  # AUTO: not flown here
    g.send(mv.MAVLink_set_mode_message(1, 1, 5))  # SET_MODE LOITER
    assert g.recv("COMMAND_ACK", 1).result == 0
    assert g.recv("HEARTBEAT", 1.5).custom_mode == 5
    # arming in LAND is refused, acked FAILED
    assert g.command(mv.MAV_CMD_DO_SET_MODE, 1, 9) == 0
    assert g.command(mv.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mv.MAV_RESULT_FAILED
    # SET_ATTITUDE_TARGET outside GUIDED is ignored; in GUIDED a partial rate mask is rejected
    assert g.command(mv.MAV_CMD_DO_SET_MODE, 1, 4) == 0
    before = g.h.ap.counters["bad_setpoint"]
    g.attitude(q_level(), 0.5, mask=1)
    g.attitude(q_level(), 0.5, mask=64 | 7)  # throttle ignored
    g.pump(0.05)
    assert g.h.ap.counters["bad_setpoint"] == before + 2


def test_compiled_attitude_loop_is_the_torque_law_and_the_mixer_to_the_bit():
    """attitude_to_rotors (the offboard attitude path in one compiled call) gives the torque of
    eq:cont_torque and the rotor speeds and clip mask of the mixer exactly as torque() and
    Hexacopter.command_wrench() do, over a grid of attitudes, rates and setpoints, clipping included."""
    from offboard_vtol.law.attitude import torque
    from offboard_vtol.law.geometry import expm_so3
    from sim_bridge.autopilot.attitude_loop import attitude_to_rotors
    from sim_bridge.hexacopter import Hexacopter
    from tests.conftest import attitude_grid

    rng = np.random.default_rng(8)
    a, b = Hexacopter(VEH), Hexacopter(VEH)
    J, K_R, K_w = np.array(VEH.J), np.diag([3.0, 2.5, 1.0]), np.diag([0.4, 0.35, 0.2])
    masks = set()
    for k, R in enumerate(attitude_grid(120, seed=4)):
        big = 1.0 if k % 3 == 0 else 0.05  # every third one far off: clipped
        w, w_p, w_pd = rng.normal(size=3) * 3 * big, rng.normal(size=3) * big, rng.normal(size=3) * 5 * big
        R_p = np.ascontiguousarray(R @ expm_so3(rng.normal(size=3) * 0.7 * big))
        hover = VEH.mass * 9.81
        f = np.array([rng.normal() * big, rng.normal() * big, hover * rng.uniform(0.6, 1.4) * (4 * big + 0.8)])
        for h in (a, b):
            h.reset((0.0, 0.0, 5.0))
            h.s[6:15] = np.ascontiguousarray(R).ravel()
            h.s[15:18] = w
        tau, *_ = torque(np.ascontiguousarray(R), w, R_p, w_p, w_pd, J, K_R, K_w)
        want = a.command_wrench(f, tau)
        g = b.nominal
        got = attitude_to_rotors(b.s, R_p, w_p, w_pd, f, J, K_R, K_w, g.A, g.omega_max, b.f_c, b.tau_c, b.w_cmd)
        b.count_clips(got)
        assert got == want
        masks.add(got)
        for name in ("f_c", "tau_c", "w_cmd"):
            assert getattr(b, name).tolist() == getattr(a, name).tolist(), name
        assert (b.clip_steps, b.clip_count) == (a.clip_steps, a.clip_count)
    assert 0 in masks and len(masks) > 1  # clipped and unclipped allocations both swept


@pytest.mark.parametrize("mask", range(256))
def test_px4_attitude_target_decoder_every_type_mask(mask):
    """PX4's SET_ATTITUDE_TARGET decoder on every type_mask (the rate bits, thrust_body, throttle and
    attitude ignored): the attitude, unit quaternion, yaw feed-forward, body force and thrust it
    keeps are, to the bit, the separate conversions of the message's numbers by PX4's rules."""
    from offboard_vtol.link.dialect import MAVLink_set_attitude_target_message as SAT
    from sim_bridge.autopilot.offboard import Setpoint, decode_px4_attitude_target

    rng = np.random.default_rng(mask)
    lim = (220.0, 220.0, 200.0)  # deg/s
    for k in range(4):
        q = rng.normal(size=4)
        q = (q / np.linalg.norm(q) * (1 + rng.uniform(-5e-4, 5e-4))).astype(np.float32).astype(float)
        rates = rng.normal(size=3) * (1 if k < 2 else 6)  # the last two over MC_YAWRATE_MAX sometimes
        tb = rng.uniform(-1, 1, size=3).astype(np.float32).astype(float)
        thrust = float(np.float32(rng.uniform(0, 1)))
        msg = SAT(4321, 1, 1, mask, q.tolist(), *rates.astype(np.float32).astype(float).tolist(), thrust, tuple(tb))
        sp = Setpoint()
        why = decode_px4_attitude_target(sp, msg, 1.0, True, mv.MAV_TYPE_HEXAROTOR, N, lim)
        use_att, use_tb = not mask & 128, bool(mask & 32)
        if why is not None or not (use_att or not (mask & 1 or mask & 2)):
            continue
        f_scalar = (0.0, 0.0, 0.0) if mask & 64 else (0.0, 0.0, -N[2] * thrust)
        f = (N[0] * tb[0], N[1] * tb[1], N[2] * tb[2]) if (use_tb and use_att) else f_scalar
        assert sp.f_c.tolist() == frames.flu_from_frd(f).tolist()
        assert sp.thrust == math.sqrt(sum((a / n) ** 2 for a, n in zip(f, N)))
        if use_att:
            assert sp.R_p.tolist() == frames.R_enu_flu_from_q_ned_frd(q).tolist()
            assert sp.q_ned_frd.tolist() == (q / math.sqrt(q.dot(q))).tolist()
            yaw = 0.0 if mask & 4 else float(msg.body_yaw_rate)
            yaw = min(max(yaw, -math.radians(lim[2])), math.radians(lim[2]))
            got, want = sp.omega_p.tolist(), frames.flu_from_frd((0.0, 0.0, yaw)).tolist()
            assert [(a, math.copysign(1, a)) for a in got] == [(a, math.copysign(1, a)) for a in want]


def test_px4_attitude_target_decoder_refusals():
    """What PX4's decoder refuses, and why: a quaternion not finite or not unit (only when the attitude
    is used), rates not finite (only when used), thrust_body not finite or outside [-1, 1] (only with
    bit 32 and the attitude), a scalar thrust outside [0, 1] (unless ignored)."""
    from offboard_vtol.link.dialect import MAVLink_set_attitude_target_message as SAT
    from sim_bridge.autopilot.offboard import Setpoint, decode_px4_attitude_target

    nan, inf = math.nan, math.inf

    def why(mask, q=(1.0, 0.0, 0.0, 0.0), rates=(0.0, 0.0, 0.0), thrust=0.5, tb=(0.0, 0.0, -0.5)):
        sp = Setpoint()
        return decode_px4_attitude_target(sp, SAT(1, 1, 1, mask, list(q), *rates, thrust, tb), 1.0, True, 13, N)

    bad_q = "quaternion not finite or not unit"
    for q in ((nan, 0.0, 0.0, 0.0), (1.0, inf, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0), (1.002, 0.0, 0.0, 0.0)):
        assert why(7, q) == bad_q
        assert why(7 | 128, q) is None  # the attitude ignored: its quaternion is not read
    assert why(7, (0.9995, 0.0, 0.0, 0.0)) is None  # within 1e-3 of unit
    assert why(4, rates=(nan, 0.0, 0.0)) == "body rates not finite"
    assert why(7, rates=(nan, 0.0, 0.0)) is None  # the rates ignored
    for tb in ((nan, 0.0, 0.0), (0.0, 1.5, 0.0), (0.0, 0.0, -inf)):
        assert why(7 | 32, tb=tb) == "thrust_body not finite or outside [-1, 1]"
        assert why(7, tb=tb) is None  # without bit 32 thrust_body is not read
    for thrust in (nan, -0.1, 1.1):
        assert why(7, thrust=thrust) == "thrust not finite or outside [0, 1]"
        assert why(7 | 64, thrust=thrust) is None  # the throttle ignored
