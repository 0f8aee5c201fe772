"""Trust on the link, with real processes on loopback: signing, pinned peers, an attacker on the same host.

The attacker is a plain UDP socket on another port that sends well-formed, unsigned MAVLink
(valid CRCs, the right target ids): each attack of issue 12's list, against ``vtol-sim serve``
with ``--signing-key`` and against ``offboard-vtol fly``. The frame counters prove the drops.
"""

import json
import re
import socket
import time

import pytest
from pymavlink.dialects.v20 import common as mv

from tests.conftest import SCEN_B
from tests.sitl.test_udp_daemon import fly
from tests.support.mav import TILT, LineReader, api_port, drain, latest, mavutil, recv, simulator

pytestmark = pytest.mark.sitl

KEY_HEX = "5a" * 32
INST = 3  # API 14583 -> 14543, GCS 18573, sysid 4
SYSID = INST + 1


@pytest.fixture
def keyfile(tmp_path):
    p = tmp_path / "link.key"
    p.write_text(KEY_HEX + "\n")
    return p


KEY = bytes.fromhex(KEY_HEX)


def _signed_client(instance, key=KEY, link_id=7):
    m = mavutil.mavlink_connection(
        f"udpin:127.0.0.1:{api_port(instance)}", source_system=255, source_component=190, dialect="common"
    )
    m.setup_signing(key, sign_outgoing=True, link_id=link_id)
    return m


class Attacker:
    """Unsigned MAVLink from its own port, as system 255 component 190 (a GCS)."""

    def __init__(self, sysid=255, compid=190):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.mav = mv.MAVLink(None, sysid, compid)

    def send(self, msg, dest):
        self.sock.sendto(msg.pack(self.mav), dest)
        self.mav.seq = (self.mav.seq + 1) % 256

    def raw(self, data: bytes, dest):
        self.sock.sendto(data, dest)

    def received(self) -> int:
        """Datagrams that came back to the attacker (none, if nobody answers it)."""
        n = 0
        while True:
            try:
                self.sock.recvfrom(65535)
                n += 1
            except BlockingIOError:
                return n

    def close(self):
        self.sock.close()


def _attacks(a: Attacker, dest, sysid):
    """Every attack of the issue's list, once."""
    long_ = lambda cmd, *p: mv.MAVLink_command_long_message(sysid, 1, cmd, 0, *(list(p) + [0.0] * (7 - len(p))))
    a.send(long_(mv.MAV_CMD_DO_SET_MODE, 1, 3, 0), dest)  # Position mode
    a.send(long_(mv.MAV_CMD_SET_MESSAGE_INTERVAL, 0, -1), dest)  # stop the heartbeat
    a.send(long_(mv.MAV_CMD_SET_MESSAGE_INTERVAL, 331, -1), dest)  # stop ODOMETRY
    a.send(mv.MAVLink_param_set_message(sysid, 1, b"COM_OF_LOSS_T", 0.0, mv.MAV_PARAM_TYPE_REAL32), dest)
    a.send(long_(mv.MAV_CMD_COMPONENT_ARM_DISARM, 1, 0), dest)
    a.send(long_(mv.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196), dest)  # force disarm
    for k in range(20):
        a.send(mv.MAVLink_set_attitude_target_message(k, sysid, 1, 0, [1, 0, 0, 0], 0, 0, 0, 0.9), dest)
    a.send(mv.MAVLink_ping_message(1, 0, 0, 0), dest)
    a.send(mv.MAVLink_heartbeat_message(mv.MAV_TYPE_GCS, mv.MAV_AUTOPILOT_INVALID, 0, 0, 4, 3), dest)


def _param(m, name, sysid):
    drain(m)
    m.mav.param_request_read_send(sysid, 1, name.encode(), -1)
    return recv(m, "PARAM_VALUE", 5, lambda p: p.param_id == name)


def _signing_counts(text: str) -> dict:
    got = re.search(r"signing: ok (\d+) unsigned (\d+) bad (\d+) replayed (\d+)", text)
    assert got, text[-2000:]
    return dict(zip(("ok", "unsigned", "bad", "replayed"), map(int, got.groups())))


def test_a_signed_simulator_ignores_an_unsigned_attacker_and_replays(keyfile, tmp_path):
    """GIVEN vtol-sim serve --signing-key and a client signing with the same key WHEN an unsigned
    attacker on another port does each attack on the API and GCS links, a client with a wrong
    key asks for a parameter, and a signed frame is replayed THEN nothing changed (mode, streams,
    COM_OF_LOSS_T, disarmed), nobody but the client got an answer, and every drop is counted."""
    state = tmp_path / "sim-ts.json"
    extra = ("--signing-key", str(keyfile), "--signing-state", str(state))
    with simulator(INST, TILT, speed=2.0, extra=extra) as p:
        assert ", signed," in p.ports_line
        m = _signed_client(INST)
        hb0 = m.wait_heartbeat(timeout=20)
        assert hb0 is not None and hb0.get_srcSystem() == SYSID
        assert _param(m, "COM_OF_LOSS_T", SYSID).param_value == pytest.approx(1.0)
        a = Attacker()
        for dest in (("127.0.0.1", 14580 + INST), ("127.0.0.1", 18570 + INST)):
            _attacks(a, dest, SYSID)
        # a replay: a frame the client signed, sent again by the attacker (after the original)
        rep = mv.MAVLink(None, 255, 190)
        rep.signing.secret_key, rep.signing.sign_outgoing, rep.signing.link_id = KEY, True, 9
        rep.signing.timestamp = m.mav.signing.timestamp + 1000
        frame = mv.MAVLink_command_long_message(SYSID, 1, mv.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, 0, 0, 0, 0, 0, 0)
        captured = bytes(frame.pack(rep))
        m.write(captured)
        time.sleep(0.3)
        for _ in range(5):
            a.raw(captured, ("127.0.0.1", 14580 + INST))
        # a client with the wrong key
        wrong = mv.MAVLink(None, 250, 190)
        wrong.signing.secret_key, wrong.signing.sign_outgoing = bytes(32), True
        wrong.signing.timestamp = m.mav.signing.timestamp
        for _ in range(3):
            a.raw(bytes(mv.MAVLink_param_request_read_message(SYSID, 1, b"COM_OF_LOSS_T", -1).pack(wrong)),
                  ("127.0.0.1", 14580 + INST))  # fmt: skip
        time.sleep(1.5)
        hb = latest(m, "HEARTBEAT")
        assert hb is not None and hb.custom_mode == hb0.custom_mode and not hb.base_mode & 128
        assert recv(m, "ODOMETRY", 3) is not None  # the attacker did not stop it
        assert _param(m, "COM_OF_LOSS_T", SYSID).param_value == pytest.approx(1.0)
        assert a.received() == 0  # not adopted, not answered, on either link
        a.close()
        m.close()
    counts = _signing_counts(p.out)
    n_attack = 2 * (6 + 20 + 2)  # per link: 6 commands and PARAM_SET, 20 setpoints, PING, HEARTBEAT
    assert counts["unsigned"] >= n_attack, counts
    assert counts["replayed"] >= 5 and counts["bad"] >= 3 and counts["ok"] >= 3, counts
    d = json.loads(state.read_text())  # saved at the end: a restart signs after it and knows the client
    assert d["sent"] > 0 and any(row[0] == 7 and row[1] == 255 for row in d["streams"])


def test_the_daemon_pins_its_autopilot_and_ignores_spoofers(tmp_path):
    """GIVEN an unsigned simulator and daemon WHEN, during the flight, another port sends the daemon
    a spoofed HEARTBEAT of the autopilot's system in Position mode, PINGs and another vehicle's
    telemetry THEN the flight completes, the spoofer never hears from the daemon, and the summary
    counts the datagrams dropped from the foreign address."""
    with simulator(INST, TILT, speed=4.0):
        d = fly(SCEN_B, INST, tmp_path, "--duration", "4", wait=False)
        a = Attacker(sysid=SYSID, compid=1)
        other = Attacker(sysid=42, compid=1)
        dest = ("127.0.0.1", api_port(INST))
        output = LineReader(d)
        output.wait_for("link pinned there", timeout=120)  # attack once pinned (a cold start is slow)
        for _ in range(20):
            a.send(mv.MAVLink_heartbeat_message(mv.MAV_TYPE_HEXAROTOR, mv.MAV_AUTOPILOT_PX4, 1, 3 << 16, 4, 3), dest)
            a.send(mv.MAVLink_ping_message(1, 0, 0, 0), dest)
            other.send(
                mv.MAVLink_heartbeat_message(mv.MAV_TYPE_QUADROTOR, mv.MAV_AUTOPILOT_PX4, 129, 6 << 16, 4, 3), dest
            )
            time.sleep(0.05)
        d.wait(timeout=240)
        out = output.all(timeout=10)
        assert d.returncode == 0, out[-3000:]
        assert a.received() == 0 and other.received() == 0
        a.close()
        other.close()
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["status"] == "completed" and s["target"] == [SYSID, 1] and s["signed"] is False
    assert s["link_drops"]["foreign_address"] >= 60, s["link_drops"]
    assert "link pinned there" in out


def test_signed_daemon_and_simulator_fly_and_a_wrong_key_hears_nothing(keyfile, tmp_path):
    """GIVEN both signed with one key WHEN the daemon flies THEN it completes with no signing drops;
    GIVEN the daemon with another key THEN it never hears the autopilot (one line naming the key as
    the likely cause, exit 5) and, having heard no valid frame, never sends one."""
    extra = ("--signing-key", str(keyfile), "--signing-state", str(tmp_path / "sim.json"))
    with simulator(INST, TILT, speed=4.0, extra=extra) as p:
        r = fly(SCEN_B, INST, tmp_path / "ok", "--duration", "3", "--signing-key", str(keyfile),
                "--signing-state", str(tmp_path / "daemon.json"))  # fmt: skip
        assert r.returncode == 0, r.stdout[-3000:]
        s = json.loads((tmp_path / "ok" / "summary.json").read_text())
        assert s["signed"] is True and s["status"] == "completed"
        assert s["link_drops"]["unsigned"] == 0 and s["link_drops"]["bad_signature"] == 0
        other = tmp_path / "other.key"
        other.write_text("a different passphrase")
        r = fly(SCEN_B, INST, tmp_path / "bad", "--duration", "3", "--signing-key", str(other),
                "--heartbeat-timeout", "3")  # fmt: skip
        assert r.returncode == 5, r.stdout[-3000:]
        assert "waiting for a heartbeat from the autopilot" in r.stdout
        assert re.search(r"\d+ frames signed with another key \(is --signing-key the autopilot's\?\)", r.stdout)
        # it never answered: nothing it heard was valid, so it has nobody to send to
    assert _signing_counts(p.out)["bad"] == 0
    assert json.loads((tmp_path / "daemon.json").read_text())["sent"] > 0


def test_signing_arguments_are_checked(tmp_path):
    """A key file that cannot be used is one line and exit 2, for both programs."""
    import subprocess
    import sys

    bad = tmp_path / "k"
    bad.write_bytes(b"\xff\xfe")
    fly_ = ["-m", "offboard_vtol.cli.main", "fly", str(SCEN_B), "--connect", "udpin:127.0.0.1:14599"]
    for cmd in (
        ["-m", "sim_bridge.cli", "serve", "--vehicle", str(TILT), "--instance", "3", "--signing-key", str(bad)],
        [*fly_, "--signing-key", str(tmp_path / "missing")],
        [*fly_, "--accept-unsigned", "heartbeat"],
    ):
        r = subprocess.run([sys.executable, *cmd], capture_output=True, text=True, timeout=60)
        assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1, r.stderr
