"""Stock clients fly the simulator without changes: MAVSDK (the native 4.x binding) and MAVProxy."""

import math
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mv

from tests.support.mav import LineReader, command, connect, simulator

pytestmark = pytest.mark.sitl


def test_mavsdk_connects_reads_arms_takes_off_and_starts_offboard():
    pytest.importorskip("mavsdk", minversion="4.0")
    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.action import Action
    from mavsdk.plugins.offboard import Attitude, Offboard
    from mavsdk.plugins.telemetry import FlightMode, Telemetry

    with simulator(2, speed=2.0) as p:
        sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        try:
            assert int(sdk.add_any_connection("udpin://127.0.0.1:14542")) == 0  # SUCCESS
            system = sdk.first_autopilot(30.0)
            assert system is not None
            tel, act, off = Telemetry(system), Action(system), Offboard(system)
            end = time.monotonic() + 15
            while time.monotonic() < end:
                h = tel.health()
                if h.is_global_position_ok and h.is_home_position_ok and h.is_armable:
                    break
                time.sleep(0.1)
            assert h.is_global_position_ok and h.is_home_position_ok and h.is_armable
            pos = tel.position()
            assert abs(pos.latitude_deg - 47.397742) < 1e-6 and abs(pos.relative_altitude_m) < 0.01
            att = tel.attitude_euler()
            assert abs(att.roll_deg) < 1e-3 and abs(att.yaw_deg - 90.0) < 1e-3  # level, nose east
            assert tel.flight_mode() == FlightMode.HOLD and not tel.armed()
            act.arm()
            assert tel.armed() or wait_armed(tel)
            act.takeoff()
            end = time.monotonic() + 15
            while time.monotonic() < end and tel.position().relative_altitude_m < 2.2:
                time.sleep(0.1)
            assert tel.position().relative_altitude_m > 2.2 and tel.in_air()
            off.set_attitude(Attitude(0.0, 0.0, 0.0, 9.81 / 27.627))  # hover thrust, level, north
            off.start()
            end = time.monotonic() + 5
            while time.monotonic() < end and tel.flight_mode() != FlightMode.OFFBOARD:
                time.sleep(0.05)
            assert tel.flight_mode() == FlightMode.OFFBOARD
            time.sleep(1.0)
            assert tel.flight_mode() == FlightMode.OFFBOARD  # its watchdog is satisfied
            att = tel.attitude_euler()
            assert abs(att.roll_deg) < 1.0 and abs(att.pitch_deg) < 1.0 and abs(att.yaw_deg) < 2.0
            off.stop()
        finally:
            sdk.destroy()
    assert "OFFBOARD (commanded)" in p.err


def wait_armed(tel, timeout=5.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if tel.armed():
            return True
        time.sleep(0.05)
    return False


def test_mavproxy_reports_mode_and_arming(tmp_path):
    mavproxy = Path(sys.executable).parent / "mavproxy.py"
    if not mavproxy.exists():
        pytest.skip("MAVProxy is not installed (make test installs it)")
    with simulator(4, speed=2.0):
        out = open(tmp_path / "mavproxy.out", "w+")
        mp = subprocess.Popen(
            [
                sys.executable,
                str(mavproxy),
                "--master=udpin:127.0.0.1:14550",
                "--daemon",
                "--non-interactive",
                "--no-state",
                f"--logfile={tmp_path / 'mp.tlog'}",
            ],
            cwd=tmp_path,
            stdout=out,
            stderr=subprocess.STDOUT,
            text=True,
        )
        try:

            def seen(words, timeout=20.0):
                end = time.monotonic() + timeout
                while time.monotonic() < end:
                    out.seek(0)
                    if words in out.read():
                        return True
                    time.sleep(0.2)
                return False

            assert seen("Detected vehicle 5:1")
            assert seen("Mode LOITER")  # Hold, decoded by PX4's table
            m = connect(4)
            assert command(m, mv.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
            assert seen("ARMED")
            assert command(m, mv.MAV_CMD_DO_SET_MODE, 1, 3, 0) == 0
            assert seen("Mode POSCTL")
            assert command(m, mv.MAV_CMD_COMPONENT_ARM_DISARM, 0) == 0
            assert seen("DISARMED")
            assert seen("Received") and seen("parameters")
            m.close()
        finally:
            mp.terminate()
            try:
                mp.wait(timeout=10)
            except subprocess.TimeoutExpired:
                mp.kill()
            out.close()


def test_mavproxy_commands_arm_modes_and_ftp_get_answers(tmp_path):
    """MAVProxy driven as a user types: `arm throttle`, a PX4 mode by DO_SET_MODE (its `mode NAME`
    fails on any PX4 with pymavlink 2.4.50: it hands PX4's (base, main, sub) tuple to set_mode as
    one number, "required argument is not a float", not our heartbeat's doing), `disarm`; its FTP
    request is NAKed at once (no time-outs), the parameters come, and no fence is said breached."""
    mavproxy = Path(sys.executable).parent / "mavproxy.py"
    if not mavproxy.exists():
        pytest.skip("MAVProxy is not installed (make test installs it)")
    with simulator(12, speed=1.0):
        mp = subprocess.Popen(
            [sys.executable, str(mavproxy), "--master=udpin:127.0.0.1:14550", "--no-state",
             f"--logfile={tmp_path / 'mp.tlog'}"],
            cwd=tmp_path, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        )  # fmt: skip
        output = LineReader(mp)
        try:
            output.wait_for("parameters", timeout=120)  # detected, parameters fetched ("Received N parameters")
            for line, answer in (("arm throttle", "ARMED"), ("long DO_SET_MODE 1 3 0", "Mode POSCTL"),
                                 ("disarm", "DISARMED")):  # fmt: skip
                mp.stdin.write(line + "\n")
                mp.stdin.flush()
                output.wait_for(answer, timeout=30)
            mp.stdin.write("exit\n")
            mp.stdin.close()  # MAVProxy ends at the end of its input
            mp.wait(timeout=30)
        finally:
            if mp.poll() is None:
                mp.kill()
        out = output.all(timeout=10)
    assert "Detected vehicle 13:1" in out and re.search(r"Received \d+ parameters", out), out[-2000:]
    assert "COMPONENT_ARM_DISARM: ACCEPTED" in out and "ARMED" in out and "DISARMED" in out
    assert "DO_SET_MODE: ACCEPTED" in out and "Mode POSCTL" in out
    assert "FTP: request timed out" not in out and "fence breach" not in out


def _wait(pred, timeout: float, step: float = 0.05) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(step)
    return bool(pred())


def test_mavsdk_offboard_velocity_position_goto_mission_and_return():
    """MAVSDK's offboard velocity and position setpoints, goto_location, a 4-point mission uploaded and
    flown by its mission plugin, and return_to_launch, against the bundled PX4 over UDP (wiring)."""
    pytest.importorskip("mavsdk", minversion="4.0")
    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.action import Action
    from mavsdk.plugins.mission import Mission, MissionItem, MissionPlan
    from mavsdk.plugins.offboard import Offboard, PositionNedYaw, VelocityNedYaw
    from mavsdk.plugins.telemetry import FlightMode, Telemetry

    with simulator(4, speed=2.0) as p:
        sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        try:
            assert int(sdk.add_any_connection("udpin://127.0.0.1:14544")) == 0
            system = sdk.first_autopilot(30.0)
            assert system is not None
            tel, act, off, mis = Telemetry(system), Action(system), Offboard(system), Mission(system)
            assert _wait(lambda: tel.health().is_armable and tel.health().is_home_position_ok, 15)
            home = tel.home()
            act.arm()
            assert _wait(tel.armed, 5)
            # offboard from the ground: a position 3 m up (MAVSDK's set_position_ned), then a velocity
            off.set_position_ned(PositionNedYaw(0.0, 0.0, -3.0, 0.0))
            off.start()
            assert _wait(lambda: tel.flight_mode() == FlightMode.OFFBOARD, 5)
            assert _wait(lambda: abs(tel.position_velocity_ned().position.down_m + 3.0) < 0.1, 20)
            off.set_velocity_ned(VelocityNedYaw(1.0, 0.0, 0.0, 0.0))
            assert _wait(lambda: abs(tel.position_velocity_ned().velocity.north_m_s - 1.0) < 0.1, 10)
            off.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 0.0, 0.0))
            time.sleep(1.0)
            # goto_location (DO_REPOSITION): Hold and fly there
            off.stop()
            act.goto_location(home.latitude_deg + 5e-5, home.longitude_deg, home.absolute_altitude_m + 4.0, 0.0)
            assert _wait(lambda: tel.flight_mode() == FlightMode.HOLD, 5)
            assert _wait(lambda: abs(tel.position_velocity_ned().position.north_m - 5.56) < 0.3, 20)
            # a 4-point mission
            dlat, dlon = 5e-5, 7e-5  # about 5.6 m north, 5.3 m east

            def wp(lat, lon, alt):
                nan = math.nan
                none_cam, none_veh = MissionItem.CameraAction.NONE, MissionItem.VehicleAction.NONE
                return MissionItem(lat, lon, alt, 3.0, True, nan, nan, none_cam, nan, nan, nan, nan, nan, none_veh)

            plan = MissionPlan([
                wp(home.latitude_deg, home.longitude_deg, 4.0),
                wp(home.latitude_deg + dlat, home.longitude_deg, 4.0),
                wp(home.latitude_deg + dlat, home.longitude_deg + dlon, 5.0),
                wp(home.latitude_deg, home.longitude_deg + dlon, 4.0),
            ])  # fmt: skip
            mis.upload_mission(plan)
            mis.start_mission()
            assert _wait(lambda: tel.flight_mode() == FlightMode.MISSION, 5)
            assert _wait(mis.is_mission_finished, 60, 0.2)
            prog = mis.mission_progress()
            assert prog.current == prog.total == 4
            # return: home, land, disarm
            act.set_return_to_launch_altitude(6.0)
            act.return_to_launch()
            assert _wait(lambda: tel.flight_mode() == FlightMode.RETURN_TO_LAUNCH, 5)
            assert _wait(lambda: not tel.armed(), 90, 0.2)
            pv = tel.position_velocity_ned().position
            assert math.hypot(pv.north_m, pv.east_m) < 0.5
        finally:
            sdk.destroy()
    assert "AUTO.MISSION" in p.err and "AUTO.RTL" in p.err
