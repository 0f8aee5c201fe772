"""``vtol-sim hil`` as a real process, with the test on PX4's side of the simulator interface (TCP).

The test plays PX4's ``simulator_mavlink`` exactly as the real one behaves (measured on v1.15.2:
it connects to 4560+N, sends a HEARTBEAT and SET_MESSAGE_INTERVAL(HIL_STATE_QUATERNION, 5 ms), and
answers each HIL_SENSOR with one HIL_ACTUATOR_CONTROLS stamped with its time), with a scripted
allocation instead of PX4's controllers. Real PX4 is flown in tests/sitl/test_px4_hil.py.
"""

import json
import re
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

from offboard_vtol.config import load_vehicle
from offboard_vtol.link import frames
from offboard_vtol.link.dialect import mavlink
from offboard_vtol.vehicle import RotorGeometry, effectiveness_frd, px4_thrust_scale
from tests.support.mav import TILT

pytestmark = pytest.mark.sitl

VEH = load_vehicle(TILT)
ARMED = mavlink.MAV_MODE_FLAG_SAFETY_ARMED | mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED


def start_hil(instance, tmp_path, *extra):
    cmd = [sys.executable, "-m", "sim_bridge.cli", "hil", "--vehicle", str(TILT), "--instance", str(instance),
           "--mcap", str(tmp_path / "gt.mcap"), *extra]  # fmt: skip
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    line = p.stdout.readline()
    assert "waiting for PX4 on tcp 127.0.0.1:" in line, line
    return p


class FakePx4:
    """PX4's simulator_mavlink on the wire: TCP client, lockstep answers."""

    def __init__(self, instance):
        self.sock = socket.create_connection(("127.0.0.1", 4560 + instance), timeout=10)
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        self.parser = mavlink.MAVLink(None)
        self.parser.robust_parsing = True
        self.inbox = []
        self.send(mavlink.MAVLink_heartbeat_message(0, 12, 0, 0, 0, 3))
        self.send(mavlink.MAVLink_command_long_message(0, 0, 511, 0, 115, 5000, 0, 0, 0, 0, 0))

    def send(self, msg):
        self.sock.sendall(msg.pack(self.mav))
        self.mav.seq = (self.mav.seq + 1) % 256

    def next(self, kind):
        while True:
            for i, m in enumerate(self.inbox):
                if m.get_type() == kind:
                    return self.inbox.pop(i)
            data = self.sock.recv(65536)
            assert data, "the simulator closed the connection"
            self.inbox.extend(m for m in self.parser.parse_buffer(data) or [] if m.get_type() != "BAD_DATA")

    def answer(self, sensor, controls, armed=True):
        c = list(controls) + [0.0] * (16 - len(controls))
        self.send(mavlink.MAVLink_hil_actuator_controls_message(sensor.time_usec, c, ARMED if armed else 0, 1))


def hover_controls():
    geo = RotorGeometry(VEH.rotors)
    f = np.array([0.0, 0.0, -VEH.mass * 9.81 / px4_thrust_scale(geo)[2]]) * px4_thrust_scale(geo)
    return np.linalg.pinv(effectiveness_frd(geo)) @ np.concatenate([np.zeros(3), f])


def fly_scripted(px4, steps):
    """Disarmed for 0.4 s, then armed at 1.3 x hover for the rest: lift-off. Returns the sensor stamps."""
    u = hover_controls()
    stamps = []
    for k in range(steps):
        s = px4.next("HIL_SENSOR")
        stamps.append(s.time_usec)
        px4.answer(s, u * 1.3 if k >= 100 else np.zeros(6), armed=k >= 100)
    return stamps


def ground_truth(path):
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        return [json.loads(m.data) for _, _, m in make_reader(f).iter_messages(topics=["/hil/state"])]


def test_lockstep_protocol_disconnect_and_a_complete_ground_truth(tmp_path):
    """GIVEN vtol-sim hil --lockstep WHEN the PX4 side connects, answers 500 sensor samples in
    lockstep, sends garbage and drops the connection THEN the stamps advance by exactly 4 ms, the
    ground truth requested arrives, the vehicle climbs at 1.3 x hover, the garbage is counted,
    the process ends with one line naming the disconnect (exit 1) and its MCAP is complete."""
    p = start_hil(7, tmp_path, "--lockstep")
    px4 = FakePx4(7)
    stamps = fly_scripted(px4, 500)
    assert np.all(np.diff(stamps) == 4000)
    gt = px4.next("HIL_STATE_QUATERNION")
    assert np.allclose(gt.attitude_quaternion, frames.q_ned_frd_from_R_enu_flu(np.eye(3)), atol=1e-6)  # facing east
    px4.sock.sendall(b"\xfd\x09garbage\x00\x01\x02" * 20)
    time.sleep(0.2)
    px4.sock.close()
    out, _ = p.communicate(timeout=30)
    last = out.strip().splitlines()[-1]
    assert p.returncode == 1, out
    assert last.startswith("vtol-sim hil: PX4 disconnected at t = "), last
    assert "real-time factor" in last and " 0 timeouts" in last
    errors = [int(x) for x in re.findall(r"(?:crc|frame|unknown) (\d+)", last.split("rx errors:")[1])]
    assert sum(errors) > 0, last  # the garbage, counted
    assert "wrote " in out and "gt.mcap" in out
    rows = ground_truth(tmp_path / "gt.mcap")
    assert len(rows) >= 500 // 3 - 2
    assert rows[-1]["t"] >= 1.9 and rows[-1]["armed"] and rows[-1]["position"][2] > 0.1  # it lifted off
    assert not rows[0]["armed"] and rows[0]["position"][2] == 0.0


def test_two_lockstep_runs_are_the_same_to_the_last_bit(tmp_path):
    """The plant moves only on the PX4 side's answers: the same answers give the same ground truth,
    however long each answer took. The second run answers every sample later than its 4 ms
    period (a loaded machine), so the server must lock on PX4's first answer, not on one in time."""
    runs = []
    for i, delay in enumerate((0.0, 0.006)):
        d = tmp_path / f"run{i}"
        d.mkdir()
        p = start_hil(8, d, "--lockstep")
        px4 = FakePx4(8)
        u = hover_controls()
        for k in range(300):
            s = px4.next("HIL_SENSOR")
            if delay:
                time.sleep(delay)
            px4.answer(s, u * 1.3 if k >= 50 else np.zeros(6), armed=k >= 50)
        px4.sock.close()
        p.communicate(timeout=30)
        runs.append([(r["t"], r["position"], r["rotor_speeds"]) for r in ground_truth(d / "gt.mcap")])
    assert runs[0] == runs[1] and len(runs[0]) > 90


def test_sigint_ends_cleanly_with_the_mcap(tmp_path):
    p = start_hil(9, tmp_path, "--lockstep")
    px4 = FakePx4(9)
    fly_scripted(px4, 150)
    p.send_signal(2)
    out, _ = p.communicate(timeout=30)
    px4.sock.close()
    assert p.returncode == 0 and "vtol-sim hil: stopped (signal)" in out, out
    assert len(ground_truth(tmp_path / "gt.mcap")) > 40
