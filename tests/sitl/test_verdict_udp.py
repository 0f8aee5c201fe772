"""A flight outside its limits judges itself degraded; a flight on a busy machine is judged all the same.

Real processes over UDP, no lockstep: this checks wiring, so each outcome judged here is one the
machine cannot change.

- A limit no cycle can meet (a cycle latency p99 of at most 5 us: the law alone takes tens of
  microseconds of CPython) must not end in success: exit 6, ``status: degraded``, the reason in
  the summary, a warning line, and the live progress line that showed it as it happened.
- Under load (three processes keeping both cores busy, the simulator free at 2x real time, the
  daemon polling its socket so that the load preempts it), the flight still completes and its
  exit code is its verdict's: 0 when the verdict is ok, 6 when not. Whether the load breaks a
  limit is the scheduler's choice, not the test's: a limit of 0.5 ms on the p99 latency was broken
  in every run on one machine (1.0-1.5 ms) and met in one CI run, once the cycle had got
  shorter (the latency runs from reading the sample to sending the setpoint, so only a
  preemption inside that stretch counts). At 6x, at half this machine's pace, the daemon's stalls
  (0.2-0.4 s) were sometimes past the simulator's offboard-loss failsafe (1 s of its time), which
  ends the flight with exit 4: the load here is kept below that.
"""

import json
import subprocess
import sys

import pytest

from tests.conftest import SCEN_B, scenario_copy
from tests.sitl.test_udp_daemon import fly
from tests.support.mav import TILT, simulator

pytestmark = pytest.mark.sitl


def test_a_flight_outside_its_limits_ends_degraded(tmp_path):
    scen = scenario_copy(tmp_path, SCEN_B, "fly:", "fly:\n  verdict:\n    max_latency_p99_ms: 0.005\n ")
    with simulator(8, TILT, speed=4.0):
        r = fly(scen, 8, tmp_path, "--duration", "7", "--telemetry-timeout", "5", judged=True)
    assert (tmp_path / "summary.json").exists() and r.returncode == 6, (r.returncode, r.stdout[-3000:])
    s = json.loads((tmp_path / "summary.json").read_text())
    v = s["verdict"]
    assert s["status"] == "degraded" and v["ok"] is False, v
    assert v["measured"]["latency_p99_ms"] > 0.005 and v["measured"]["latency_judged"] is True, v
    assert any(r_.startswith("cycle latency p99") for r_ in v["reasons"]), v["reasons"]
    assert "completed outside its limits" in r.stdout and "DEGRADED (exit 6" in r.stdout
    assert "|e_x|" in r.stdout and "stream" in r.stdout  # the live line


def test_a_loaded_machine_flight_completes_and_exits_with_its_verdict(tmp_path):
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(3)]
    try:
        with simulator(9, TILT, speed=2.0):
            poll = ("--busy-poll-us", "20000")
            r = fly(SCEN_B, 9, tmp_path, "--duration", "10", "--telemetry-timeout", "5", *poll, judged=True)
    finally:
        for h in hogs:
            h.kill()
            h.wait()
    assert (tmp_path / "summary.json").exists() and r.returncode in (0, 6), (r.returncode, r.stdout[-3000:])
    s = json.loads((tmp_path / "summary.json").read_text())
    v = s["verdict"]
    assert v["measured"]["samples_processed"] > 0 and v["measured"]["latency_p99_ms"] > 0, v
    assert (r.returncode == 0) == v["ok"] == (s["status"] == "completed"), (r.returncode, s["status"], v)
    assert (s["status"] == "degraded") == ("DEGRADED (exit 6" in r.stdout)
