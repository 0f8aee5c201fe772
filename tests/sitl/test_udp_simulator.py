"""vtol-sim serve over real UDP on loopback: a pymavlink client flies it like PX4 SITL."""
import math
import random
from pathlib import Path
import socket
import struct
import time

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mv

from offboard_vtol.link import frames

from tests.support.mav import COPL, TILT, command, connect, drain, latest, recv, saw_text, simulator, wait_for

HOLD, POSCTL, OFFBOARD, LAND, TAKEOFF = 50593792, 196608, 393216, 100925440, 33816576
N_Z_TILT = 27.62696305          # N per unit normalised z thrust, hexa_tilt20 (px4_thrust_scale)


def q_level(yaw_enu=0.0):
    return list(frames.q_ned_frd_from_R_enu_flu(np.array([[math.cos(yaw_enu), -math.sin(yaw_enu), 0],
                                                          [math.sin(yaw_enu), math.cos(yaw_enu), 0], [0, 0, 1]])))


class AltitudeHold:
    """A minimal offboard client: level attitude, thrust from a PD loop on altitude."""

    def __init__(self, m, n_z=N_Z_TILT, mass=1.0):
        self.m, self.n_z, self.mass = m, n_z, mass
        self.z_target = 1.0
        self.q = q_level()
        self.mask = 7

    def send(self):
        lp = self.m.messages.get("LOCAL_POSITION_NED")
        z, vz = (-lp.z, -lp.vz) if lp is not None else (0.0, 0.0)
        f = self.mass * (9.81 + 3.0 * (self.z_target - z) - 2.5 * vz)
        self.m.mav.set_attitude_target_send(0, self.m.target_system, 1, self.mask, self.q, 0, 0, 0,
                                            float(np.clip(f / self.n_z, 0.0, 1.0)))

    def run(self, wall_s, dt=0.01):
        end = time.monotonic() + wall_s
        while time.monotonic() < end:
            drain(self.m)
            self.send()
            time.sleep(dt)


def sim_time(m):
    a = latest(m, "ATTITUDE")
    return a.time_boot_ms / 1000.0


@pytest.fixture(scope="module")
def idle_sim():
    """A simulator for the read-only tests (parameters, requests, telemetry, bad input)."""
    with simulator(5, speed=2.0) as p:
        m = connect(5)
        yield p, m
        m.close()


def test_offboard_hover_step_and_stream_loss_fallback():
    with simulator(3, speed=4.0) as p:
        m = connect(3)
        hb = m.messages["HEARTBEAT"]
        assert (hb.type, hb.autopilot) == (mv.MAV_TYPE_HEXAROTOR, mv.MAV_AUTOPILOT_PX4)
        assert hb.custom_mode == HOLD and hb.base_mode & 1 and not hb.base_mode & 128
        client = AltitudeHold(m)
        # OFFBOARD is refused without a setpoint
        assert command(m, mv.MAV_CMD_DO_SET_MODE, 1, 6, 0) == mv.MAV_RESULT_TEMPORARILY_REJECTED
        assert saw_text(m, "Offboard", 5)
        assert command(m, mv.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mv.MAV_RESULT_ACCEPTED
        client.run(0.4)                                     # > 1 s of simulated setpoints
        assert command(m, mv.MAV_CMD_DO_SET_MODE, 1, 6, 0) == mv.MAV_RESULT_ACCEPTED
        assert wait_for(m, lambda mm: mm.messages["HEARTBEAT"].custom_mode == OFFBOARD and
                        mm.messages["HEARTBEAT"].base_mode & 128, 5)
        client.run(3.0)                                     # 12 s of hover at 1 m
        lp = latest(m, "LOCAL_POSITION_NED")
        assert abs(-lp.z - 1.0) < 0.1 and math.hypot(lp.vx, lp.vy) < 0.2
        es = latest(m, "EXTENDED_SYS_STATE")
        assert es.landed_state == mv.MAV_LANDED_STATE_IN_AIR
        # attitude step: roll 5 deg right (NED/FRD)
        client.q = list(frames.quat_ned_frd_from_euler(math.radians(5), 0.0, math.pi / 2))
        client.run(0.5)
        att = latest(m, "ATTITUDE")
        assert abs(math.degrees(att.roll) - 5.0) < 0.5 and abs(math.degrees(att.yaw) - 90.0) < 1.0
        at = latest(m, "ATTITUDE_TARGET")
        assert at.type_mask == 7 and abs(at.q[0] - client.q[0]) < 1e-6
        client.q = q_level()
        client.run(0.5)
        # stop the stream: fallback to Position within COM_OF_LOSS_T + one heartbeat
        t_stop = sim_time(m)
        hb = recv(m, "HEARTBEAT", 10, lambda h: h.custom_mode != OFFBOARD)
        assert hb is not None and hb.custom_mode == POSCTL
        t_fb = m.messages["ATTITUDE"].time_boot_ms / 1000.0
        assert t_fb - t_stop <= 1.0 + 1.0 + 0.1
        assert saw_text(m, "offboard signal lost", 5)
        # Position holds the vehicle in the air
        time.sleep(1.0)
        lp = latest(m, "LOCAL_POSITION_NED")
        assert -lp.z > 0.5
        m.close()


@pytest.mark.parametrize("action,mode", [(4, LAND), (5, HOLD)])
def test_fallback_is_selectable(action, mode):
    inst = 6 if action == 4 else 7
    with simulator(inst, speed=4.0):
        m = connect(inst)
        m.mav.param_set_send(m.target_system, 1, b"COM_OBL_RC_ACT", struct.unpack("<f", struct.pack("<i", action))[0],
                             mv.MAV_PARAM_TYPE_INT32)
        pv = recv(m, "PARAM_VALUE", 5, lambda v: v.param_id == "COM_OBL_RC_ACT")
        assert struct.unpack("<i", struct.pack("<f", pv.param_value))[0] == action
        client = AltitudeHold(m)
        assert command(m, mv.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
        client.run(0.4)
        assert command(m, mv.MAV_CMD_DO_SET_MODE, 1, 6, 0) == 0
        client.run(1.5)
        hb = recv(m, "HEARTBEAT", 10, lambda h: h.custom_mode != OFFBOARD)
        assert hb.custom_mode == mode
        if mode == LAND:   # lands, then auto-disarms after COM_DISARM_LAND
            assert wait_for(m, lambda mm: not mm.messages["HEARTBEAT"].base_mode & 128, 15)
            assert latest(m, "EXTENDED_SYS_STATE").landed_state == mv.MAV_LANDED_STATE_ON_GROUND
        m.close()


def test_parameters_list_read_set(idle_sim):
    p, m = idle_sim
    m.mav.param_request_list_send(m.target_system, 1)
    got = {}
    end = time.monotonic() + 10
    while time.monotonic() < end:
        v = recv(m, "PARAM_VALUE", 2)
        if v is None:
            break
        got[v.param_id] = v
        if len(got) == v.param_count:
            break
    for name in ("COM_OF_LOSS_T", "COM_OBL_RC_ACT", "MAV_TYPE", "MPC_THR_HOVER", "MIS_TAKEOFF_ALT",
                 "CA_ROTOR_COUNT", "CA_ROTOR0_PX", "CA_ROTOR5_AZ", "CA_ROTOR3_KM"):
        assert name in got, name
    n = next(iter(got.values())).param_count
    assert len(got) == n and sorted(v.param_index for v in got.values()) == list(range(n))
    as_int = lambda v: struct.unpack("<i", struct.pack("<f", v.param_value))[0]  # noqa: E731
    assert as_int(got["MAV_TYPE"]) == 13 and got["MAV_TYPE"].param_type == mv.MAV_PARAM_TYPE_INT32
    assert as_int(got["CA_ROTOR_COUNT"]) == 6
    assert got["COM_OF_LOSS_T"].param_value == pytest.approx(1.0)
    # rotor 1 (index 0) on +x, tilted: its axis has a y component (FRD: -y of FLU)
    assert got["CA_ROTOR0_PX"].param_value == pytest.approx(0.25)
    assert abs(got["CA_ROTOR0_AY"].param_value) == pytest.approx(math.sin(math.radians(20)), abs=1e-6)
    # read by name and by index, set a float
    m.mav.param_request_read_send(m.target_system, 1, b"MIS_TAKEOFF_ALT", -1)
    v = recv(m, "PARAM_VALUE", 5, lambda v: v.param_id == "MIS_TAKEOFF_ALT")
    assert v.param_value == pytest.approx(2.5)
    m.mav.param_request_read_send(m.target_system, 1, b"", v.param_index)
    assert recv(m, "PARAM_VALUE", 5, lambda w: w.param_index == v.param_index).param_id == "MIS_TAKEOFF_ALT"
    m.mav.param_set_send(m.target_system, 1, b"MIS_TAKEOFF_ALT", 3.5, mv.MAV_PARAM_TYPE_REAL32)
    assert recv(m, "PARAM_VALUE", 5, lambda w: w.param_id == "MIS_TAKEOFF_ALT").param_value == pytest.approx(3.5)
    m.mav.param_set_send(m.target_system, 1, b"MIS_TAKEOFF_ALT", 2.5, mv.MAV_PARAM_TYPE_REAL32)
    # out of range: rejected, the old value echoed, a STATUSTEXT
    m.mav.param_set_send(m.target_system, 1, b"COM_OF_LOSS_T", 100.0, mv.MAV_PARAM_TYPE_REAL32)
    assert recv(m, "PARAM_VALUE", 5, lambda w: w.param_id == "COM_OF_LOSS_T").param_value == pytest.approx(1.0)
    assert saw_text(m, "rejected", 5)


def test_request_message_answers_and_unknown_commands(idle_sim):
    p, m = idle_sim
    for mid, name in ((mv.MAVLINK_MSG_ID_AUTOPILOT_VERSION, "AUTOPILOT_VERSION"),
                      (mv.MAVLINK_MSG_ID_HOME_POSITION, "HOME_POSITION"), (300, "PROTOCOL_VERSION")):
        drain(m)
        assert command(m, mv.MAV_CMD_REQUEST_MESSAGE, mid) == mv.MAV_RESULT_ACCEPTED
        assert m.messages.get(name) is not None or recv(m, name, 3) is not None, name
    av = m.messages["AUTOPILOT_VERSION"]
    assert av.capabilities & mv.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    assert av.capabilities & mv.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    hp = m.messages["HOME_POSITION"]
    assert hp.latitude == 473977420 and hp.altitude == 488000
    assert command(m, mv.MAV_CMD_REQUEST_MESSAGE, mv.MAVLINK_MSG_ID_VFR_HUD) == mv.MAV_RESULT_DENIED
    assert command(m, 31000) == mv.MAV_RESULT_UNSUPPORTED
    assert saw_text(m, "31000", 5)
    # MISSION_REQUEST_LIST -> MISSION_COUNT 0 for each mission type
    for mt in (0, 1, 2):
        m.mav.mission_request_list_send(m.target_system, 1, mt)
        mc = recv(m, "MISSION_COUNT", 5, lambda c: c.mission_type == mt)
        assert mc is not None and mc.count == 0
    # TIMESYNC and PING
    m.mav.timesync_send(0, 123456789)
    ts = recv(m, "TIMESYNC", 5, lambda x: x.ts1 == 123456789)
    assert ts is not None and ts.tc1 > 0
    m.mav.ping_send(42, 7, 0, 0)
    pg = recv(m, "PING", 5, lambda x: x.seq == 7)
    assert pg is not None and pg.target_system == 255 and pg.time_usec == 42


def test_telemetry_and_rates(idle_sim):
    p, m = idle_sim
    names = ["ATTITUDE", "ATTITUDE_QUATERNION", "LOCAL_POSITION_NED", "ODOMETRY", "HIGHRES_IMU",
             "GLOBAL_POSITION_INT", "GPS_RAW_INT", "SYS_STATUS", "EXTENDED_SYS_STATE", "ATTITUDE_TARGET",
             "ACTUATOR_OUTPUT_STATUS", "BATTERY_STATUS", "SYSTEM_TIME", "HEARTBEAT"]
    drain(m)
    counts = {n: 0 for n in names}
    first = last = None
    end = time.monotonic() + 3.0                     # 6 s of simulated time at x2
    while time.monotonic() < end:
        msg = m.recv_match(blocking=True, timeout=0.1)
        if msg is None:
            continue
        t = msg.get_type()
        if t in counts:
            counts[t] += 1
        if t == "ATTITUDE":
            first = first or msg.time_boot_ms
            last = msg.time_boot_ms
    assert all(c > 0 for c in counts.values()), counts
    span = (last - first) / 1000.0
    assert 100 * 0.9 < counts["ATTITUDE"] / span < 100 * 1.1          # PX4 onboard default
    assert 30 * 0.85 < counts["LOCAL_POSITION_NED"] / span < 30 * 1.15
    assert 0.8 < counts["HEARTBEAT"] / span < 1.25
    # on the ground, level, nose east: NED yaw 90 deg, z = 0
    att = m.messages["ATTITUDE"]
    assert abs(att.roll) < 1e-6 and abs(math.degrees(att.yaw) - 90) < 1e-4       # float32 on the wire
    ss = m.messages["SYS_STATUS"]
    for bit in (mv.MAV_SYS_STATUS_SENSOR_3D_GYRO, mv.MAV_SYS_STATUS_SENSOR_3D_ACCEL,
                mv.MAV_SYS_STATUS_SENSOR_GPS, mv.MAV_SYS_STATUS_PREARM_CHECK):
        assert ss.onboard_control_sensors_present & bit and ss.onboard_control_sensors_health & bit
    imu = m.messages["HIGHRES_IMU"]
    assert imu.zacc == pytest.approx(-9.81, abs=0.05)        # specific force at rest, FRD
    gp = m.messages["GLOBAL_POSITION_INT"]
    assert gp.lat == 473977420 and gp.relative_alt == 0
    assert m.messages["GPS_RAW_INT"].fix_type == 3
    assert m.messages["EXTENDED_SYS_STATE"].landed_state == mv.MAV_LANDED_STATE_ON_GROUND
    od = m.messages["ODOMETRY"]
    assert od.frame_id == mv.MAV_FRAME_LOCAL_NED and od.child_frame_id == mv.MAV_FRAME_BODY_FRD
    # SET_MESSAGE_INTERVAL: ATTITUDE at 10 Hz, then back to its default
    assert command(m, mv.MAV_CMD_SET_MESSAGE_INTERVAL, mv.MAVLINK_MSG_ID_ATTITUDE, 100000) == 0
    drain(m)
    a0 = recv(m, "ATTITUDE", 3).time_boot_ms
    n = 0
    end = time.monotonic() + 1.5
    while time.monotonic() < end:
        a = recv(m, "ATTITUDE", 0.5)
        if a is not None:
            n, a1 = n + 1, a.time_boot_ms
    assert 8 < n / ((a1 - a0) / 1000.0) < 12
    assert command(m, mv.MAV_CMD_SET_MESSAGE_INTERVAL, mv.MAVLINK_MSG_ID_ATTITUDE, 0) == 0
    assert command(m, mv.MAV_CMD_SET_MESSAGE_INTERVAL, 12345, 1000) == mv.MAV_RESULT_FAILED


def _counters(m):
    drain(m)
    m.statustexts.clear()
    assert command(m, mv.MAV_CMD_REQUEST_MESSAGE, mv.MAVLINK_MSG_ID_STATUSTEXT) == 0
    assert saw_text(m, "rx errors: target", 5)
    vals = {}
    for text in (t for t in m.statustexts if t.startswith("rx errors")):
        vals.update(zip(text.split()[2::2], map(int, text.split()[3::2])))
    return vals


def test_garbage_truncated_bad_crc_and_wrong_targets_are_counted(idle_sim):
    p, m = idle_sim
    before = _counters(m)
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    dest = ("127.0.0.1", 14585)
    rng = random.Random(0)
    mav = mv.MAVLink(None, 255, 190)
    good = mv.MAVLink_command_long_message(9, 1, mv.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0).pack(mav)
    for _ in range(50):
        s.sendto(bytes(rng.randrange(256) for _ in range(rng.randrange(1, 300))), dest)   # garbage
    for _ in range(20):
        s.sendto(good[:rng.randrange(3, len(good) - 1)], dest)                             # truncated
    for _ in range(20):
        bad = bytearray(good)
        bad[-1] ^= 0xFF
        s.sendto(bytes(bad), dest)                                                          # bad CRC
    for _ in range(10):
        s.sendto(good, dest)                                        # for system 9: not us (6)
    s.sendto(b"", dest)
    time.sleep(1.0)
    assert p.poll() is None                                         # still running
    after = _counters(m)
    assert after["crc"] >= before["crc"] + 20
    assert after["trunc"] >= before["trunc"] + 20
    assert after["frame"] + after["crc"] + after["unknown"] > before["frame"] + before["crc"] + 20
    assert after["target"] >= before["target"] + 10
    # still answering, and still disarmed (the arm commands were for another system)
    assert not latest(m, "HEARTBEAT").base_mode & 128
    assert command(m, mv.MAV_CMD_REQUEST_MESSAGE, mv.MAVLINK_MSG_ID_HOME_POSITION) == 0
    s.close()


def test_bad_setpoints_are_rejected_and_counted(idle_sim):
    p, m = idle_sim
    before = _counters(m)
    ts = m.target_system
    m.mav.set_attitude_target_send(0, ts, 1, 7, [float("nan"), 0, 0, 0], 0, 0, 0, 0.5)
    m.mav.set_attitude_target_send(0, ts, 1, 7, [0.5, 0, 0, 0], 0, 0, 0, 0.5)       # not unit
    m.mav.set_attitude_target_send(0, ts, 1, 7, [1.0, 0, 0, 0], 0, 0, 0, 1.5)       # thrust > 1
    m.mav.set_attitude_target_send(0, ts, 1, 39, [1.0, 0, 0, 0], 0, 0, 0, 0.0, [0.0, 2.0, -0.5])
    m.mav.set_actuator_control_target_send(0, 0, ts, 1, [0.5, 0.5, 0.5, 1.5, 0.5, 0.5, 0, 0])
    time.sleep(0.5)
    after = _counters(m)
    assert after["setpoint"] == before["setpoint"] + 5
    # no proof of life from them: OFFBOARD still refused
    assert command(m, mv.MAV_CMD_DO_SET_MODE, 1, 6, 0) == mv.MAV_RESULT_TEMPORARILY_REJECTED


def test_arming_checks_takeoff_land_and_auto_disarm():
    with simulator(8, speed=5.0):
        m = connect(8)
        # auto-disarm after 10 s armed on the ground
        assert command(m, mv.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
        t_arm = sim_time(m)
        assert saw_text(m, "Auto-disarm", 10)
        assert abs(sim_time(m) - t_arm - 10.0) < 1.0
        assert wait_for(m, lambda mm: not mm.messages["HEARTBEAT"].base_mode & 128, 3)
        # arming in Land is refused
        assert command(m, mv.MAV_CMD_DO_SET_MODE, 1, 4, 6) == 0
        assert command(m, mv.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mv.MAV_RESULT_TEMPORARILY_REJECTED
        assert saw_text(m, "Arming denied", 5)
        assert command(m, mv.MAV_CMD_DO_SET_MODE, 1, 4, 3) == 0
        # takeoff to MIS_TAKEOFF_ALT, then Hold
        assert command(m, mv.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
        assert command(m, mv.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, float("nan"), float("nan"), float("nan"),
                       float("nan")) == 0
        assert wait_for(m, lambda mm: mm.messages["HEARTBEAT"].custom_mode == HOLD and
                        -mm.messages["LOCAL_POSITION_NED"].z > 2.3, 20)
        lp = latest(m, "LOCAL_POSITION_NED")
        assert abs(-lp.z - 2.5) < 0.2
        # disarm in the air is refused, unless forced
        assert command(m, mv.MAV_CMD_COMPONENT_ARM_DISARM, 0) == mv.MAV_RESULT_TEMPORARILY_REJECTED
        # Position holds; Land lands and auto-disarms
        assert command(m, mv.MAV_CMD_DO_SET_MODE, 1, 3, 0) == 0
        assert wait_for(m, lambda mm: mm.messages["HEARTBEAT"].custom_mode == POSCTL, 3)
        assert -latest(m, "LOCAL_POSITION_NED").z > 2.0
        assert command(m, mv.MAV_CMD_NAV_LAND) == 0
        assert wait_for(m, lambda mm: not mm.messages["HEARTBEAT"].base_mode & 128, 20)
        assert latest(m, "EXTENDED_SYS_STATE").landed_state == mv.MAV_LANDED_STATE_ON_GROUND
        # force-disarm in the air
        assert command(m, mv.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
        assert command(m, mv.MAV_CMD_NAV_TAKEOFF) == 0
        assert wait_for(m, lambda mm: -mm.messages["LOCAL_POSITION_NED"].z > 1.0, 20)
        assert command(m, mv.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196) == 0
        assert wait_for(m, lambda mm: not mm.messages["HEARTBEAT"].base_mode & 128, 3)
        m.close()


def test_thrust_body_and_actuator_control_in_offboard():
    with simulator(9, speed=3.0):
        m = connect(9)
        ts = m.target_system
        assert command(m, mv.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
        client = AltitudeHold(m)
        client.run(0.5)
        assert command(m, mv.MAV_CMD_DO_SET_MODE, 1, 6, 0) == 0
        client.run(1.5)
        # mask 39: level attitude with a lateral thrust of 0.2 x N_x forward (FRD x)
        N_x = 5.8054834
        end = time.monotonic() + 1.0
        while time.monotonic() < end:
            drain(m)
            m.mav.set_attitude_target_send(0, ts, 1, 39, client.q, 0, 0, 0, 0.0, [0.2, 0.0, -9.81 / N_Z_TILT])
            time.sleep(0.01)
        att = latest(m, "ATTITUDE")
        assert abs(math.degrees(att.pitch)) < 1.0                     # the body stays level
        # the body force the rotors make, from the published relative thrusts and the geometry
        from offboard_vtol.config import load_vehicle
        from offboard_vtol.vehicle import RotorGeometry
        geo = RotorGeometry(load_vehicle(TILT).rotors)
        u = np.array(latest(m, "ACTUATOR_OUTPUT_STATUS").actuator[:6])
        F_flu = (geo.k_f * geo.omega_max ** 2 * u) @ geo.u
        assert F_flu[0] == pytest.approx(0.2 * N_x, rel=0.03)        # forward: FRD x = FLU x
        assert F_flu[2] == pytest.approx(9.81, rel=0.03)
        assert latest(m, "HIGHRES_IMU").xacc > 0.2                    # the vehicle accelerates forward
        assert latest(m, "ATTITUDE_TARGET").type_mask == 39
        # actuator level: every rotor at the hover relative thrust climbs slowly, tilts nothing
        u_hover = (9.81 / 6 / math.cos(math.radians(20))) / (1e-5 * 700 ** 2)
        z0 = -latest(m, "LOCAL_POSITION_NED").z
        end = time.monotonic() + 1.0
        while time.monotonic() < end:
            m.mav.set_actuator_control_target_send(0, 0, ts, 1, [u_hover * 1.1] * 6 + [0, 0])
            time.sleep(0.01)
        drain(m)
        aos = latest(m, "ACTUATOR_OUTPUT_STATUS")
        assert aos.active == 6 and all(abs(a - u_hover * 1.1) < 0.02 for a in aos.actuator[:6])
        assert -latest(m, "LOCAL_POSITION_NED").z > z0 + 0.2
        m.close()


def test_two_instances_side_by_side():
    with simulator(0, speed=3.0), simulator(1, speed=3.0):
        m0, m1 = connect(0), connect(1)
        assert m0.target_system == 1 and m1.target_system == 2
        assert command(m0, mv.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
        assert wait_for(m0, lambda mm: mm.messages["HEARTBEAT"].base_mode & 128, 5)
        time.sleep(0.3)
        drain(m1)
        hb1 = latest(m1, "HEARTBEAT")
        assert not hb1.base_mode & 128 and hb1.get_srcSystem() == 2
        # every heartbeat on instance 1's port comes from system 2, and it stays disarmed
        for _ in range(3):
            h = recv(m1, "HEARTBEAT", 3)
            assert h.get_srcSystem() == 2 and not h.base_mode & 128
        m0.close()
        m1.close()


def test_home_option_and_sigterm_stop_cleanly():
    import signal as sig
    import tempfile
    mcap_path = Path(tempfile.mkdtemp()) / "sim.mcap"
    with simulator(10, speed=1.0, extra=("--home", "45.5,9.25,120", "--mcap", str(mcap_path))) as p:
        assert "API udp 127.0.0.1:14590 -> 127.0.0.1:14549" in p.ports_line
        assert "GCS udp 127.0.0.1:18580 -> 127.0.0.1:14550" in p.ports_line
        m = connect(10)
        assert command(m, mv.MAV_CMD_REQUEST_MESSAGE, mv.MAVLINK_MSG_ID_HOME_POSITION) == 0
        hp = m.messages.get("HOME_POSITION") or recv(m, "HOME_POSITION", 3)
        assert (hp.latitude, hp.longitude, hp.altitude) == (455000000, 92500000, 120000)
        gp = latest(m, "GLOBAL_POSITION_INT")
        assert gp.lat == 455000000 and gp.alt == 120000
        time.sleep(1.0)                                # about a second of recording
        m.close()
        p.send_signal(sig.SIGTERM)
        assert p.wait(timeout=20) == 0
    assert "vtol-sim serve: stopped at t = " in p.out
    assert f"wrote {mcap_path}" in p.out
    from mcap.reader import make_reader
    with open(mcap_path, "rb") as f:                  # closed cleanly: the summary is there
        summ = make_reader(f).get_summary()
    assert summ is not None and summ.statistics.message_count > 60


def test_port_in_use_is_a_clear_error():
    blocker = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    blocker.bind(("127.0.0.1", 14591))
    try:
        import subprocess
        import sys
        r = subprocess.run([sys.executable, "-m", "sim_bridge.cli", "serve", "--vehicle", str(TILT),
                            "--instance", "11"], capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and "cannot start" in r.stderr and "in use" in r.stderr
    finally:
        blocker.close()
