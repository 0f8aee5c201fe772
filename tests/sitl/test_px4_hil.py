"""Real PX4 firmware flying the paper's vehicles through ``vtol-sim hil`` (PX4 SITL, lockstep over TCP).

PX4 is not part of this project: set ``PX4_SITL_BIN`` (the ``px4`` binary of a v1.14/v1.15
``px4_sitl_default`` build) and ``PX4_SITL_ETC`` (its ROMFS ``etc/``; default ``BIN/../../etc``).
PX4's own estimator, commander, controllers and allocator fly; the plant and its sensors are ours.
"""

import json
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from offboard_vtol.config import load_scenario, load_vehicle
from offboard_vtol.logs.record import summarize
from sim_bridge.hil import px4_airframe
from sim_bridge.hilreport import compare, read_ground_truth
from sim_bridge.px4sitl import Px4Sitl, px4_from_env
from sim_bridge.runner import run_scenario
from tests.conftest import SCEN_A, SCEN_B
from tests.support.mav import COPL, TILT, mavutil

pytestmark = pytest.mark.sitl

PX4 = px4_from_env()
if PX4 is None:
    pytest.skip(
        "set PX4_SITL_BIN (and PX4_SITL_ETC) to a PX4 v1.15 SITL build to fly real PX4", allow_module_level=True
    )
BIN, ETC = PX4
HOME = (47.397742, 8.545594, 488.0)


def hil(instance, tmp_path, vehicle, *extra):
    """vtol-sim hil --lockstep starting PX4 itself; returns the process after its first line."""
    cmd = [sys.executable, "-m", "sim_bridge.cli", "hil", "--vehicle", str(vehicle), "--instance", str(instance),
           "--lockstep", "--px4", str(BIN), "--px4-etc", str(ETC), "--px4-workdir", str(tmp_path / "px4"),
           "--mcap", str(tmp_path / "gt.mcap"), "--connect-timeout", "60", *extra]  # fmt: skip
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    assert "waiting for PX4" in p.stdout.readline()
    return p


def stop(p):
    p.send_signal(2)
    out, _ = p.communicate(timeout=60)
    return out


def fly(scenario, instance, out_dir, duration):
    cmd = [sys.executable, "-m", "offboard_vtol.cli.main", "fly", str(scenario), "--connect",
           f"udpin:127.0.0.1:{14540 + instance}", "--duration", str(duration), "--log-dir", str(out_dir),
           "--no-figures"]  # fmt: skip
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600)


def in_process(scenario, duration):
    sc = load_scenario(scenario)
    return summarize(sc, run_scenario(sc, duration=duration))


def test_position_mode_takeoff_and_hold(tmp_path):
    """GIVEN PX4 with the generated airframe of the tilted hexacopter WHEN a MAVLink joystick arms
    it in Position mode, climbs and centres the sticks THEN it lifts off, holds its position
    within 0.15 m for 8 s of PX4 time and lands (ground truth from the simulator's MCAP)."""
    p = hil(3, tmp_path, TILT)
    m = mavutil.mavlink_connection("udpin:127.0.0.1:14543", source_system=255, source_component=190)
    try:
        assert m.wait_heartbeat(timeout=60)
        sysid = m.target_system

        def pump(seconds_px4, z):
            t_end = None
            while True:
                m.mav.manual_control_send(sysid, 0, 0, z, 0, 0)
                msg = m.recv_match(type="LOCAL_POSITION_NED", blocking=True, timeout=1.0)
                if msg is None:
                    continue
                t_end = t_end or msg.time_boot_ms + seconds_px4 * 1000
                if msg.time_boot_ms >= t_end:
                    return msg

        pump(5.0, 500)
        armed = False
        for _ in range(60):  # PX4 is ready to arm some seconds after boot
            m.mav.command_long_send(sysid, 1, 176, 0, 1, 3, 0, 0, 0, 0, 0)  # POSCTL
            m.mav.command_long_send(sysid, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
            pump(1.5, 500)  # one heartbeat at least
            hb = m.messages.get("HEARTBEAT")
            if hb is not None and hb.base_mode & 128 and hb.custom_mode == 196608:
                armed = True
                break
        assert armed, "PX4 did not arm in Position mode"
        pump(6.0, 800)  # climb
        lp0 = pump(3.0, 500)  # settle
        t_hold0 = lp0.time_boot_ms * 1e-3
        pump(8.0, 500)  # hold
        m.mav.command_long_send(sysid, 1, 21, 0, 0, 0, 0, 0, 0, 0, 0)  # land
        pump(8.0, 500)
    finally:
        m.close()
        out = stop(p)
    gt = read_ground_truth(tmp_path / "gt.mcap")
    hold = (gt["t"] >= t_hold0) & (gt["t"] <= t_hold0 + 8.0)
    pos = gt["position_enu"][hold]
    assert hold.sum() > 500, out[-2000:]
    assert pos[:, 2].min() > 0.5  # in the air
    assert np.linalg.norm(pos[:, :2] - pos[0, :2], axis=1).max() < 0.15
    assert abs(pos[:, 2] - pos[0, 2]).max() < 0.15
    assert "0 timeouts" in out.strip().splitlines()[-1]


@pytest.mark.parametrize(
    "scenario,vehicle,instance", [(SCEN_B, TILT, 4), (SCEN_A, COPL, 5)], ids=["B-tilted-dynamic", "A-coplanar-static"]
)
def test_daemon_flies_the_paper_through_px4(scenario, vehicle, instance, tmp_path):
    """GIVEN PX4 flying the paper's vehicle through vtol-sim hil WHEN offboard-vtol fly flies 8 s of
    the scenario (thrust_body for the tilted one) THEN it completes, the force the plant produced
    stays in the cone (<= theta_M + 0.5 deg), agrees with the daemon's f_c after the rotor lag
    (95 % within 0.3 N), and the position error is within 1.5x of the in-process run's.

    The daemon is not inside PX4's lockstep (it talks to PX4 over UDP, in wall time), so the run is
    capped at 2x real time: at 8x a 10 ms pause of the daemon is 80 ms of PX4 time without setpoints."""
    p = hil(instance, tmp_path, vehicle, "--speed-factor", "2")
    try:
        r = fly(scenario, instance, tmp_path / "flight", 8.0)
    finally:
        out = stop(p)
    assert r.returncode == 0, r.stdout[-3000:] + out[-2000:]
    s = json.loads((tmp_path / "flight" / "summary.json").read_text())
    veh = load_vehicle(vehicle)
    c = compare(tmp_path / "gt.mcap", tmp_path / "flight" / "flight.mcap", 8.0, veh.rotors.time_constant)
    assert c.max_cone_deg <= np.degrees(veh.theta_M) + 0.5 if not veh.coplanar else c.max_cone_deg < 0.01
    assert c.lag_p95_n < 0.3, c.line()
    ref = in_process(scenario, 8.0)
    assert s["max_ex_after_5s_m"] <= 1.5 * ref["max_ex_after_5s_m"], (s, ref)


def test_px4_dying_mid_run_leaves_one_line_and_a_complete_mcap(tmp_path):
    """PX4 killed (SIGKILL) while flying: vtol-sim hil ends with one line naming the disconnect,
    exit 1, and a readable ground-truth MCAP up to the end."""
    work = tmp_path / "px4"
    px4 = Px4Sitl(BIN, ETC, work, px4_airframe(load_vehicle(TILT), HOME), instance=6, name="vtol_test")
    cmd = [sys.executable, "-m", "sim_bridge.cli", "hil", "--vehicle", str(TILT), "--instance", "6", "--lockstep",
           "--mcap", str(tmp_path / "gt.mcap")]  # fmt: skip
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    assert "waiting for PX4" in p.stdout.readline()
    px4.start()
    try:
        time.sleep(4.0)  # boot and some lockstep seconds
        px4.kill()
        out, _ = p.communicate(timeout=60)
    finally:
        px4.stop()
        if p.poll() is None:
            p.kill()
    lines = out.strip().splitlines()
    assert p.returncode == 1 and lines[-1].startswith("vtol-sim hil: PX4 disconnected at t = "), out[-2000:]
    gt = read_ground_truth(tmp_path / "gt.mcap")
    assert len(gt["t"]) > 100 and gt["t"][-1] > 2.0
    assert os.path.exists(px4.log_path)
