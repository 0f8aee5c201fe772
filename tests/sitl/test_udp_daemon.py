"""offboard-vtol fly against the real simulator process over UDP on loopback."""
import json
import math
import os
import signal
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from offboard_vtol.link.autopilots import ARDUPILOT, PX4, autopilot_for
from offboard_vtol.config import load_scenario
from offboard_vtol.link.urls import UrlError, normalize_url
from sim_bridge.runner import run_scenario, summarize
from sim_bridge.settings import sim_settings

from tests.conftest import SCEN_A, SCEN_B
from tests.support.mav import COPL, TILT, api_port, mavutil, simulator

SPEED = 8.0


def fly(scenario, instance, log_dir, *extra, connect_port=None, timeout=240, wait=True):
    port = connect_port or api_port(instance)
    cmd = [sys.executable, "-m", "offboard_vtol.cli.main", "fly", str(scenario), "--connect",
           f"udpin:127.0.0.1:{port}", "--log-dir", str(log_dir), "--no-figures", *extra]
    if not wait:
        return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)


def read_tlog(path, types):
    m = mavutil.mavlink_connection(str(path), dialect="common")
    out = []
    while True:
        msg = m.recv_match(type=types, blocking=False)
        if msg is None:
            break
        out.append(msg)
    return out


def received_theta_c_deg(sim_tlog, sysid, N):
    """The angle of the thrust the simulator received from body z, per SET_ATTITUDE_TARGET."""
    th = []
    for m in read_tlog(sim_tlog, ["SET_ATTITUDE_TARGET"]):
        if m.get_srcSystem() != sysid or not m.type_mask & 32:
            continue
        f = np.asarray(m.thrust_body) * N
        if np.linalg.norm(f) > 1e-9:
            th.append(math.degrees(math.atan2(math.hypot(f[0], f[1]), -f[2])))
    return np.array(th)


@pytest.fixture(scope="module")
def in_process_b():
    sc = load_scenario(SCEN_B)
    return summarize(sc, run_scenario(sc, sim_settings(sc), duration=22.0))


def test_scenario_b_attitude_mode_over_udp(tmp_path, in_process_b):
    sim_tlog = tmp_path / "sim.tlog"
    with simulator(2, TILT, speed=SPEED, extra=("--tlog", str(sim_tlog))) as p:
        r = fly(SCEN_B, 2, tmp_path / "flight", "--duration", "22")
    assert r.returncode == 0, r.stdout[-3000:]
    out = r.stdout
    for step in ("arming", "switching to OFFBOARD", "taking off", "settling", "flying circle", "hovering",
                 "landing", "landed and disarmed"):
        assert step in out, step
    assert "offboard-vtol fly: scenario=paper_sim_b" in out and "autopilot=px4" in out
    s = json.loads((tmp_path / "flight" / "summary.json").read_text())
    assert s["status"] == "completed" and s["t_end_s"] == pytest.approx(22.0, abs=0.05)
    # the cone, in what the simulator received
    th = received_theta_c_deg(sim_tlog, 3, np.array([5.8054834, 7.54154416, 27.62696305]))
    assert len(th) > 3000 and th.max() <= 10.0 + 0.1
    # tracking within 1.5 x the in-process run of the same scenario
    assert s["max_ex_after_5s_m"] <= 1.5 * in_process_b["max_ex_after_5s_m"]
    assert s["rms_ex_after_5s_m"] <= 1.5 * in_process_b["rms_ex_after_5s_m"]
    assert 10.5 <= s["theta_v_at_21s_deg"] <= 13.5
    # landed and disarmed, from the simulator's own log
    hbs = [h for h in read_tlog(sim_tlog, ["HEARTBEAT"]) if h.get_srcSystem() == 3]
    ess = [e for e in read_tlog(sim_tlog, ["EXTENDED_SYS_STATE"]) if e.get_srcSystem() == 3]
    assert not hbs[-1].base_mode & 128 and ess[-1].landed_state == 1
    assert any(h.base_mode & 128 for h in hbs)
    # the daemon's own tlog holds what it sent and received
    sent = read_tlog(tmp_path / "flight" / "flight.tlog", ["SET_ATTITUDE_TARGET", "HEARTBEAT", "ODOMETRY"])
    kinds = {m.get_type() for m in sent}
    assert kinds == {"SET_ATTITUDE_TARGET", "HEARTBEAT", "ODOMETRY"}
    ours = [m for m in sent if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 191]
    assert ours and ours[0].type == 18                           # MAV_TYPE_ONBOARD_CONTROLLER


def test_scenario_a_coplanar_attitude_mode(tmp_path):
    sim_tlog = tmp_path / "sim.tlog"
    with simulator(3, COPL, speed=SPEED, extra=("--tlog", str(sim_tlog))):
        r = fly(SCEN_A, 3, tmp_path / "flight", "--duration", "22")
    assert r.returncode == 0, r.stdout[-3000:]
    s = json.loads((tmp_path / "flight" / "summary.json").read_text())
    assert 18.0 <= s["theta_v_at_21s_deg"] <= 24.0
    # scalar thrust (type_mask 0: attitude, rates, thrust), never thrust_body
    masks = {m.type_mask for m in read_tlog(sim_tlog, ["SET_ATTITUDE_TARGET"]) if m.get_srcSystem() == 4}
    assert 0 in masks and not any(mk & 32 for mk in masks)


def test_actuator_mode(tmp_path):
    sim_tlog = tmp_path / "sim.tlog"
    # the attitude loop closes over the link here: a slower speed factor keeps its delay small
    with simulator(4, TILT, speed=3.0, extra=("--tlog", str(sim_tlog))):
        r = fly(SCEN_B, 4, tmp_path / "flight", "--duration", "12", "--mode", "actuator")
    assert r.returncode == 0, r.stdout[-3000:]
    s = json.loads((tmp_path / "flight" / "summary.json").read_text())
    assert s["mode"] == "actuator" and s["max_ex_after_5s_m"] < 0.5, s
    acts = [m for m in read_tlog(sim_tlog, ["SET_ACTUATOR_CONTROL_TARGET"]) if m.get_srcSystem() == 5]
    assert len(acts) > 1000
    u = np.array([m.controls[:6] for m in acts])
    assert u.min() >= 0 and u.max() <= 1 and u.max() > 0.2


class Relay:
    """A UDP relay between the simulator's API link and the daemon, that can be cut."""

    def __init__(self, sim_port_out, daemon_port):
        self.a = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)   # what the sim sends to (its 14540+N)
        self.a.bind(("127.0.0.1", sim_port_out))
        self.b = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)   # talks to the daemon
        self.b.bind(("127.0.0.1", 0))
        self.daemon = ("127.0.0.1", daemon_port)
        self.sim_addr = None
        self.cut = False
        self.stop = False
        for s in (self.a, self.b):
            s.setblocking(False)
        self.thread = threading.Thread(target=self.run, daemon=True)
        self.thread.start()

    def run(self):
        import select
        while not self.stop:
            r, _, _ = select.select([self.a, self.b], [], [], 0.05)
            for src in r:
                while True:
                    try:
                        data, addr = src.recvfrom(65535)
                    except (BlockingIOError, OSError):
                        break
                    if self.cut:
                        continue
                    if src is self.a:
                        self.sim_addr = addr
                        self.b.sendto(data, self.daemon)
                    elif self.sim_addr:
                        self.a.sendto(data, self.sim_addr)

    def close(self):
        self.stop = True
        self.thread.join(2)
        self.a.close()
        self.b.close()


def test_link_lost_halfway(tmp_path):
    sim_tlog = tmp_path / "sim.tlog"
    with simulator(6, TILT, speed=4.0, extra=("--tlog", str(sim_tlog))):
        relay = Relay(14546, 14600)
        try:
            d = fly(SCEN_B, 6, tmp_path / "flight", "--duration", "30", connect_port=14600, wait=False)
            seen = []
            end = time.monotonic() + 120
            while time.monotonic() < end:
                line = d.stdout.readline()
                seen.append(line)
                if "flying circle" in line or not line:
                    break
            assert "flying circle" in "".join(seen), "".join(seen)
            time.sleep(1.5)                         # 6 s into the trajectory
            relay.cut = True
            out = d.communicate(timeout=60)[0]
        finally:
            relay.close()
        time.sleep(0.5)
    assert d.returncode == 3, out[-2000:]
    assert "telemetry lost in phase trajectory" in out
    # the simulator fell back to Position when the stream stopped, and kept flying
    hbs = [h for h in read_tlog(sim_tlog, ["HEARTBEAT"]) if h.get_srcSystem() == 7]
    modes = [h.custom_mode for h in hbs]
    i_off = modes.index(393216)
    assert 196608 in modes[i_off:] and hbs[-1].base_mode & 128
    # what was flown is kept
    s = json.loads((tmp_path / "flight" / "summary.json").read_text())
    assert s["status"] == "aborted" and 3.0 < s["t_end_s"] < 30.0 and s["exit_status"] == 3


def test_ctrl_c_commands_hold_and_exits_130(tmp_path):
    sim_tlog = tmp_path / "sim.tlog"
    with simulator(7, TILT, speed=4.0, extra=("--tlog", str(sim_tlog))):
        d = fly(SCEN_B, 7, tmp_path / "flight", "--duration", "30", wait=False)
        end = time.monotonic() + 120
        while time.monotonic() < end:
            if "flying circle" in d.stdout.readline():
                break
        time.sleep(1.0)
        d.send_signal(signal.SIGINT)
        out = d.communicate(timeout=60)[0]
        time.sleep(1.0)
    assert d.returncode == 130, out[-2000:]
    assert "interrupted (Ctrl-C) in phase trajectory" in out and "commanding hold" in out
    assert "hold accepted" in out
    hbs = [h for h in read_tlog(sim_tlog, ["HEARTBEAT"]) if h.get_srcSystem() == 8]
    assert hbs[-1].custom_mode == 50593792 and hbs[-1].base_mode & 128      # Hold, still flying
    s = json.loads((tmp_path / "flight" / "summary.json").read_text())
    assert s["status"] == "aborted" and s["exit_status"] == 130
    # the MCAP was closed cleanly: it has its summary, and reads to the end
    from mcap.reader import make_reader
    from offboard_vtol import logs as lt
    with open(tmp_path / "flight" / "flight.mcap", "rb") as f:
        assert make_reader(f).get_summary() is not None
    rep = lt.ReadReport("flight.mcap")
    n = sum(1 for _ in lt.read_mcap(tmp_path / "flight" / "flight.mcap", rep))
    assert rep.ok and n > 500 and rep.counts["/control/internals"] > 100


def test_autopilot_leaving_offboard_is_noticed(tmp_path):
    from pymavlink.dialects.v20 import common as mv
    with simulator(8, TILT, speed=4.0):
        d = fly(SCEN_B, 8, tmp_path / "flight", "--duration", "30", wait=False)
        end = time.monotonic() + 120
        while time.monotonic() < end:
            if "flying circle" in d.stdout.readline():
                break
        # a "pilot" on the GCS link switches to Position
        gcs = mavutil.mavlink_connection("udpin:127.0.0.1:14550", source_system=255, source_component=190,
                                         dialect="common")
        assert gcs.wait_heartbeat(timeout=10) is not None
        gcs.mav.command_long_send(9, 1, mv.MAV_CMD_DO_SET_MODE, 0, 1, 3, 0, 0, 0, 0, 0)
        out = d.communicate(timeout=60)[0]
        gcs.close()
    assert d.returncode == 4, out[-2000:]
    assert "px4 left OFFBOARD by itself in phase trajectory: now position" in out
    assert "commanding hold" not in out                 # the pilot's choice stands


def test_no_autopilot_is_a_clear_error(tmp_path):
    r = fly(SCEN_B, 9, tmp_path / "flight", "--heartbeat-timeout", "2", timeout=60)
    assert r.returncode == 5
    assert "waiting for a heartbeat from the autopilot" in r.stdout and "URL right" in r.stdout


def test_refusals_and_bad_arguments(tmp_path):
    # a scenario flown at z = 0 (no offset) is refused before connecting
    import yaml
    d = yaml.safe_load(SCEN_B.read_text())
    d["vehicle"] = str(TILT)
    d["controller"] = str(SCEN_B.parent.parent / "controllers" / "paper.yaml")
    d.pop("fly")
    p = tmp_path / "ground.yaml"
    p.write_text(yaml.safe_dump(d))
    r = fly(p, 9, tmp_path / "f1", timeout=60)
    assert r.returncode == 1 and "below fly.min_altitude" in r.stdout
    r = subprocess.run([sys.executable, "-m", "offboard_vtol.cli.main", "fly", str(SCEN_B), "--connect",
                        "carrier-pigeon"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "not a connection URL" in r.stderr
    r = subprocess.run([sys.executable, "-m", "offboard_vtol.cli.main", "fly", str(SCEN_B), "--connect",
                        "serial:///dev/ttyNOPE0:57600", "--log-dir", str(tmp_path / "f2")], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 2 and "cannot open serial:///dev/ttyNOPE0:57600" in r.stdout
    assert "Traceback" not in r.stdout + r.stderr


@pytest.mark.parametrize("url,dev,kw", [
    ("udpin:0.0.0.0:14540", "udpin:0.0.0.0:14540", {}),
    ("udpin://:14540", "udpin:0.0.0.0:14540", {}),
    ("udpin://127.0.0.1:14541", "udpin:127.0.0.1:14541", {}),
    ("udpout://10.0.0.2:14550", "udpout:10.0.0.2:14550", {}),
    ("udp://:14540", "udpin:0.0.0.0:14540", {}),
    ("tcp:localhost:5760", "tcp:localhost:5760", {}),
    ("tcpout://localhost:5760", "tcp:localhost:5760", {}),
    ("tcpin://:5760", "tcpin:0.0.0.0:5760", {}),
    ("serial:///dev/ttyACM0:57600", "/dev/ttyACM0", {"baud": 57600}),
    ("serial:///dev/ttyUSB0", "/dev/ttyUSB0", {"baud": 57600}),
    ("/dev/ttyACM0", "/dev/ttyACM0", {"baud": 115200}),
])
def test_url_forms(url, dev, kw):
    assert normalize_url(url) == (dev, kw)


def test_bad_urls():
    for bad in ("udpout://:14550", "http://x", "14540", ""):
        with pytest.raises(UrlError):
            normalize_url(bad)


def test_autopilot_adapters():
    assert autopilot_for(12) is PX4 and autopilot_for(3) is ARDUPILOT and autopilot_for(0, "px4") is PX4
    with pytest.raises(ValueError, match="neither PX4"):
        autopilot_for(8)
    assert PX4.custom_mode("offboard") == 393216 and PX4.custom_mode("hold") == 50593792
    assert PX4.set_mode_params("offboard", True)[:3] == [129.0, 6.0, 0.0]
    assert ARDUPILOT.custom_mode("offboard") == 4 and ARDUPILOT.custom_mode("land") == 9
    assert ARDUPILOT.set_mode_params("offboard", False)[:2] == [1.0, 4.0]
    assert PX4.mode_name(196608) == "position" and ARDUPILOT.mode_name(9) == "land"
    assert PX4.abort_mode == "hold" and ARDUPILOT.abort_mode == "land" and not ARDUPILOT.thrust_body


def test_hover_thrust_estimate_corrects_a_wrong_thrust_map(tmp_path):
    """The daemon's vehicle file claims 15 % more thrust per rotor than the simulated vehicle
    has: the estimate from the settling hover finds the vehicle delivers about 1/1.15."""
    import re
    import shutil
    import yaml
    cfg = tmp_path / "configs"
    shutil.copytree(SCEN_B.parent.parent, cfg)
    v = cfg / "vehicles" / "hexa_tilt20.yaml"
    d = yaml.safe_load(v.read_text())
    d["rotors"]["k_f"] = 1.15e-5
    v.write_text(yaml.safe_dump(d))
    with simulator(2, TILT, speed=SPEED):
        r = fly(cfg / "scenarios" / "paper_sim_b.yaml", 2, tmp_path / "flight", "--duration", "3",
                "--estimate-hover-thrust")
    assert r.returncode == 0, r.stdout[-3000:]
    m = re.search(r"the vehicle delivers ([0-9.]+) x the nominal thrust map", r.stdout)
    assert m is not None and float(m.group(1)) == pytest.approx(1 / 1.15, rel=0.03)
