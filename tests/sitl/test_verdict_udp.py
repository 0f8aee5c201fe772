"""A flight on a machine too busy for it judges itself degraded (real processes over UDP, no lockstep).

The simulator runs free at 6x real time while two processes keep both cores busy: the daemon
misses state samples and answers late. It must not report success: exit 6, ``status:
degraded``, the reasons in the summary, a warning line, and the live progress line that showed
it as it happened."""

import json
import subprocess
import sys

import pytest

from tests.conftest import SCEN_B
from tests.sitl.test_udp_daemon import fly
from tests.support.mav import TILT, simulator

pytestmark = pytest.mark.sitl


def test_a_loaded_machine_flight_ends_degraded(tmp_path):
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(3)]
    try:
        with simulator(8, TILT, speed=6.0):
            r = fly(SCEN_B, 8, tmp_path, "--duration", "12", "--telemetry-timeout", "5")
    finally:
        for h in hogs:
            h.kill()
            h.wait()
    s = json.loads((tmp_path / "summary.json").read_text())
    assert r.returncode == 6, r.stdout[-3000:]
    assert s["status"] == "degraded" and s["verdict"]["ok"] is False and s["verdict"]["reasons"], s["verdict"]
    assert "completed outside its limits" in r.stdout and "DEGRADED (exit 6" in r.stdout
    assert "|e_x|" in r.stdout and "stream" in r.stdout  # the live line
