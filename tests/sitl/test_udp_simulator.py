"""vtol-sim serve as a real process over UDP on loopback: sockets, ports, peers, signals (wiring).

The autopilot's behaviour (modes, failsafes, rates, setpoints) is judged in lockstep in
tests/sim/test_autopilot.py; here a pymavlink client checks that the process puts it on
the wire as PX4 SITL does.
"""

import random
import socket
import time
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mv

from tests.support.mav import TILT, command, connect, drain, latest, recv, saw_text, simulator, wait_for

pytestmark = pytest.mark.sitl


@pytest.fixture(scope="module")
def idle_sim():
    with simulator(5, speed=2.0) as p:
        m = connect(5)
        yield p, m
        m.close()


def test_api_link_streams_and_answers(idle_sim):
    """The API link sends to 14540+N from the start, adopts our port, streams telemetry, answers commands."""
    p, m = idle_sim
    assert "API udp 127.0.0.1:14585 -> 127.0.0.1:14545" in p.ports_line and "autopilot px4" in p.ports_line
    hb = latest(m, "HEARTBEAT")
    assert (hb.type, hb.autopilot, hb.get_srcSystem()) == (mv.MAV_TYPE_HEXAROTOR, mv.MAV_AUTOPILOT_PX4, 6)
    for name in ("ATTITUDE", "ODOMETRY", "LOCAL_POSITION_NED", "SYS_STATUS"):
        assert recv(m, name, 5) is not None, name
    assert command(m, mv.MAV_CMD_REQUEST_MESSAGE, mv.MAVLINK_MSG_ID_AUTOPILOT_VERSION) == mv.MAV_RESULT_ACCEPTED


def test_gcs_link_and_the_ardupilot_personality():
    """--autopilot ardupilot: heartbeat autopilot 3 on both links, nothing else until asked."""
    with simulator(4, TILT, speed=2.0, extra=("--autopilot", "ardupilot")) as p:
        assert "autopilot ardupilot" in p.ports_line
        from pymavlink import mavutil

        gcs = mavutil.mavlink_connection("udpin:127.0.0.1:14550", source_system=255, dialect="common")
        ours = lambda m: m.get_srcSystem() == 5
        hb = recv(gcs, "HEARTBEAT", 10, ours)
        assert hb is not None and hb.autopilot == mv.MAV_AUTOPILOT_ARDUPILOTMEGA
        assert recv(gcs, "ATTITUDE", 2, ours) is None  # streams only on request
        gcs.mav.request_data_stream_send(5, 1, mv.MAV_DATA_STREAM_EXTRA1, 10, 1)
        assert recv(gcs, "ATTITUDE", 5, ours) is not None
        gcs.close()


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
        s.sendto(bytes(rng.randrange(256) for _ in range(rng.randrange(1, 300))), dest)  # garbage
    for _ in range(20):
        s.sendto(good[: rng.randrange(3, len(good) - 1)], dest)  # truncated
    for _ in range(20):
        bad = bytearray(good)
        bad[-1] ^= 0xFF
        s.sendto(bytes(bad), dest)  # bad CRC
    for _ in range(10):
        s.sendto(good, dest)  # for system 9: not us (6)
    s.sendto(b"", dest)
    time.sleep(1.0)
    assert p.poll() is None  # still running
    after = _counters(m)
    assert after["crc"] >= before["crc"] + 20
    assert after["trunc"] >= before["trunc"] + 20
    assert after["frame"] + after["crc"] + after["unknown"] > before["frame"] + before["crc"] + 20
    assert after["target"] >= before["target"] + 10
    # still answering, and still disarmed (the arm commands were for another system)
    assert not latest(m, "HEARTBEAT").base_mode & 128
    assert command(m, mv.MAV_CMD_REQUEST_MESSAGE, mv.MAVLINK_MSG_ID_HOME_POSITION) == 0
    s.close()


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
        time.sleep(1.0)  # about a second of recording
        m.close()
        p.send_signal(sig.SIGTERM)
        assert p.wait(timeout=20) == 0
    assert "vtol-sim serve: stopped at t = " in p.out
    assert f"wrote {mcap_path}" in p.out
    from mcap.reader import make_reader

    with open(mcap_path, "rb") as f:  # closed cleanly: the summary is there
        summ = make_reader(f).get_summary()
    assert summ is not None and summ.statistics.message_count > 60


def test_port_in_use_is_a_clear_error():
    blocker = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    blocker.bind(("127.0.0.1", 14591))
    try:
        import subprocess
        import sys

        r = subprocess.run(
            [sys.executable, "-m", "sim_bridge.cli", "serve", "--vehicle", str(TILT), "--instance", "11"],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert r.returncode == 2 and "cannot start" in r.stderr and "in use" in r.stderr
        assert "api link: udp 127.0.0.1:14591" in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    finally:
        blocker.close()


def test_remote_ports_are_options_and_the_demo_reads_them(tmp_path):
    """Instances above 9 all send to 14549 (as PX4 does); --api-remote-port gives one its own port,
    --gcs-remote-port moves the GCS link, and tools/demo.sh connects where the simulator's start-up
    line says (INSTANCE=31 make demo used to time out on 14571)."""
    import os
    import subprocess

    from pymavlink import mavutil

    with simulator(30, speed=2.0, extra=("--api-remote-port", "15030", "--gcs-remote-port", "15031")) as p:
        assert "-> 127.0.0.1:15030," in p.ports_line and "-> 127.0.0.1:15031," in p.ports_line
        for port in (15030, 15031):
            m = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255, dialect="common")
            hb = m.wait_heartbeat(timeout=10)
            assert hb is not None and hb.get_srcSystem() == 31
            m.close()
    root = Path(__file__).resolve().parents[2]
    env = {**os.environ, "INSTANCE": "31", "DURATION": "2", "OUT": str(tmp_path / "demo"), "SPEED": "8"}
    r = subprocess.run(
        [str(root / "tools" / "demo.sh")], cwd=root, env=env, capture_output=True, text=True, timeout=300
    )
    assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
    assert "-> 127.0.0.1:14549," in r.stdout and "flight complete" in r.stdout
