"""A flight on a machine too busy for it judges itself degraded (real processes over UDP, no lockstep).

The simulator runs free at 2x real time while three processes keep both cores busy: the daemon
answers late (and, on a slower machine, misses samples and tracks worse). At 6x, on this machine
at half its pace, the daemon's stalls (0.2-0.4 s) were sometimes past the simulator's
offboard-loss failsafe (1 s of its time, 0.17 s of wall time), which ends the flight with exit 4
instead: a different outcome of the same load, not the one judged here. The daemon polls its
socket (``--busy-poll-us``), so it competes for the cores like the load and is preempted by it:
its p99 latency was 1.0-1.3 ms in every run here, 0.18 ms without the load. A daemon that
sleeps in ``select`` is woken ahead of the load, and its p99 then depends on how the scheduler
spreads the load (0.2 ms with four processes, 5 ms with three, once within 2 ms). With a limit
of 0.5 ms (an eighth of a period) it must not report success: exit 6, ``status: degraded``, the
reasons in the summary, a warning line, and the live progress line that showed it as it happened.
(How far tracking suffers depends on the machine: one run here had a 5.1 m error and a 148 ms
setpoint gap, another 0.33 m.)"""

import json
import subprocess
import sys

import pytest

from tests.conftest import SCEN_B, scenario_copy
from tests.sitl.test_udp_daemon import fly
from tests.support.mav import TILT, simulator

pytestmark = pytest.mark.sitl


def test_a_loaded_machine_flight_ends_degraded(tmp_path):
    scen = scenario_copy(tmp_path, SCEN_B, "fly:", "fly:\n  verdict:\n    max_latency_p99_ms: 0.5\n ")
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(3)]
    try:
        with simulator(8, TILT, speed=2.0):
            poll = ("--busy-poll-us", "20000")
            r = fly(scen, 8, tmp_path, "--duration", "12", "--telemetry-timeout", "5", *poll, judged=True)
    finally:
        for h in hogs:
            h.kill()
            h.wait()
    assert (tmp_path / "summary.json").exists() and r.returncode == 6, (r.returncode, r.stdout[-3000:])
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["status"] == "degraded" and s["verdict"]["ok"] is False and s["verdict"]["reasons"], s["verdict"]
    assert "completed outside its limits" in r.stdout and "DEGRADED (exit 6" in r.stdout
    assert "|e_x|" in r.stdout and "stream" in r.stdout  # the live line
