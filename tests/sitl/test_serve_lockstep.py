"""``vtol-sim serve --lockstep`` with the daemon, both real processes over UDP on loopback.

The simulator waits after each state sample for the setpoint stamped with its time, so the
flight over sockets is the flight of the in-process lockstep harness (sim_bridge.lockstep):
the same summary to the last digit, on an idle machine and on one whose cores are busy.
Only the wall-clock fields (and the count of messages dropped before the first heartbeat) differ.
"""

import json
import subprocess
import sys

import pytest

from offboard_vtol.app.options import FlyOptions
from offboard_vtol.config import load_scenario
from sim_bridge.lockstep import Lockstep, fly
from tests.conftest import SCEN_A, SCEN_B
from tests.sitl.test_udp_daemon import fly as fly_process
from tests.support.mav import COPL, TILT, simulator

pytestmark = pytest.mark.sitl

# the wall clock's fields, what the transport dropped before the autopilot's first heartbeat (how
# many telemetry messages arrive before it depends on when each process started), and the
# autopilot's system id (the instance's)
WALL = {
    "wall_s",
    "steps_per_s",
    "trajectory_wall_s",
    "cycle_latency_median_us",
    "cycle_latency_p99_us",
    "link_drops",
    "target",
}
DURATION = 4.0


def judged(summary: dict) -> dict:
    out = {k: v for k, v in summary.items() if k not in WALL}
    if "verdict" in out:  # the verdict's latency is the wall clock's, judged over UDP only
        m = {k: v for k, v in out["verdict"]["measured"].items() if k not in ("latency_p99_ms", "latency_judged")}
        out["verdict"] = {**out["verdict"], "measured": m}
    return out


def in_process(scenario) -> dict:
    sc = load_scenario(scenario)
    r = fly(sc, Lockstep(sc.vehicle), FlyOptions(connect="lockstep", duration=DURATION))
    assert r.summary is not None and r.summary["status"] == "completed", r.output[-2000:]
    return r.summary


def over_udp(tmp_path, scenario, vehicle, instance: int, burners: int = 0, sim_busy_us=None, daemon_busy_us=None):
    """The flight over UDP; ``*_busy_us``: each process's ``--busy-poll-us`` (None: its default,
    2000 us for the simulator, 0 for the daemon)."""
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(burners)]
    sim_extra = ("--lockstep",) + (("--busy-poll-us", str(sim_busy_us)) if sim_busy_us is not None else ())
    fly_extra = ("--busy-poll-us", str(daemon_busy_us)) if daemon_busy_us is not None else ()
    try:
        with simulator(instance, vehicle, speed=4.0, extra=sim_extra) as sim:
            r = fly_process(scenario, instance, tmp_path, "--duration", str(DURATION), *fly_extra, judged=True)
    finally:
        for h in hogs:
            h.kill()
            h.wait()
    assert r.returncode == 0, r.stdout[-3000:]
    return json.loads((tmp_path / "summary.json").read_text()), sim


def test_lockstep_over_udp_is_the_in_process_flight_idle_and_loaded(tmp_path):
    """GIVEN vtol-sim serve --lockstep and the daemon as processes WHEN Simulation B flies 4 s of its
    trajectory, once on an idle machine and once with both cores busy THEN both summaries equal the
    in-process lockstep flight's in every field but the wall-clock ones, and the simulator waited for
    every setpoint it needed with one timeout at most (the end of the stream)."""
    want = judged(in_process(SCEN_B))
    idle, sim = over_udp(tmp_path / "idle", SCEN_B, TILT, 4)
    assert judged(idle) == want
    assert "lockstep: setpoints stream" in sim.err
    last = sim.out.strip().splitlines()[-1]
    waited = int(last.split("lockstep: ")[1].split(" samples")[0])
    assert waited > 250 * (DURATION + 10) and last.endswith("1 timeouts"), last
    loaded, _ = over_udp(tmp_path / "loaded", SCEN_B, TILT, 4, burners=2)
    assert judged(loaded) == want
    assert loaded["wall_s"] != idle["wall_s"]  # the wall clock did change


def test_lockstep_over_udp_coplanar_static_planner(tmp_path):
    """Simulation A (coplanar hexacopter, static planner): the same equality with the in-process flight,
    whichever process polls before it sleeps (the simulator by default; here the daemon and not the
    simulator: --busy-poll-us changes when a message is read, never which)."""
    want = judged(in_process(SCEN_A))
    got, _ = over_udp(tmp_path / "sim", SCEN_A, COPL, 5)
    assert judged(got) == want
    got, _ = over_udp(tmp_path / "daemon", SCEN_A, COPL, 5, sim_busy_us=0, daemon_busy_us=2000)
    assert judged(got) == want


def test_without_lockstep_the_flight_still_completes_but_is_paced(tmp_path):
    """Without --lockstep the simulator free-runs at its speed factor and never waits (no lockstep line).

    At 2x, not 4x: the offboard-loss failsafe (1 s of simulated time) is then 0.5 s of wall time, more
    than the daemon's longest stalls seen on a loaded machine (0.25-0.4 s)."""
    with simulator(6, TILT, speed=2.0) as sim:
        r = fly_process(SCEN_B, 6, tmp_path, "--duration", "2")
    assert r.returncode == 0, r.stdout[-3000:]
    assert "lockstep" not in sim.err and "lockstep" not in sim.out
