"""offboard-vtol fly as a real process against vtol-sim serve over UDP on loopback: wiring, not tracking.

Tracking, failsafes and the ArduPilot path are judged in lockstep (tests/app); these check that
the processes, sockets, signals and files work together.
"""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import SCEN_B, scenario_copy
from tests.support.mav import TILT, api_port, mavutil, simulator

pytestmark = pytest.mark.sitl


# the verdict's limits off: these flights check wiring, and a free-running simulator on a busy
# machine tracks as the machine allows (the verdict is judged in lockstep, tests/app/test_verdict.py,
# and on purpose under load, tests/sitl/test_verdict_udp.py)
NO_VERDICT = (
    "fly:\n  verdict: {max_error_m: null, min_processed: null, max_setpoint_gap_s: null, max_latency_p99_ms: null}\n "
)


def fly(scenario, instance, log_dir, *extra, connect_port=None, timeout=240, wait=True, judged=False):
    """``offboard-vtol fly`` as a process; ``judged=False``: the scenario with its verdict's limits off."""
    if not judged:
        where = Path(log_dir).parent / f"unjudged-{Path(log_dir).name}"
        where.mkdir(parents=True, exist_ok=True)
        scenario = scenario_copy(where, scenario, "fly:", NO_VERDICT)
    port = connect_port or api_port(instance)
    cmd = [
        sys.executable,
        "-m",
        "offboard_vtol.cli.main",
        "fly",
        str(scenario),
        "--connect",
        f"udpin:127.0.0.1:{port}",
        "--log-dir",
        str(log_dir),
        "--no-figures",
        *extra,
    ]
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


def test_flight_over_udp(tmp_path):
    """GIVEN the simulator process at 4x real time WHEN the daemon process flies 8 s of Simulation B
    THEN it completes, both tlogs hold the traffic (thrust_body setpoints, odometry, our heartbeat),
    and the vehicle ends landed and disarmed."""
    sim_tlog = tmp_path / "sim.tlog"
    with simulator(2, TILT, speed=4.0, extra=("--tlog", str(sim_tlog))):
        r = fly(SCEN_B, 2, tmp_path / "flight", "--duration", "8")
    assert r.returncode == 0, r.stdout[-3000:]
    assert "offboard-vtol fly: scenario=paper_sim_b" in r.stdout and "landed and disarmed" in r.stdout
    last = r.stdout.strip().splitlines()[-1]
    assert last.startswith("offboard-vtol: flight complete") and "figures" not in last  # --no-figures: none named
    s = json.loads((tmp_path / "flight" / "summary.json").read_text())
    assert s["status"] == "completed" and s["t_end_s"] == pytest.approx(8.0, abs=0.05)
    sets = [m for m in read_tlog(sim_tlog, ["SET_ATTITUDE_TARGET"]) if m.get_srcSystem() == 3]
    assert len(sets) > 1000 and any(m.type_mask & 32 and np.linalg.norm(m.thrust_body) > 0.1 for m in sets)
    hbs = [h for h in read_tlog(sim_tlog, ["HEARTBEAT"]) if h.get_srcSystem() == 3]
    assert any(h.base_mode & 128 for h in hbs) and not hbs[-1].base_mode & 128
    sent = read_tlog(tmp_path / "flight" / "flight.tlog", ["SET_ATTITUDE_TARGET", "HEARTBEAT", "ODOMETRY"])
    assert {m.get_type() for m in sent} == {"SET_ATTITUDE_TARGET", "HEARTBEAT", "ODOMETRY"}
    ours = [m for m in sent if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 191]
    assert ours and ours[0].type == 18  # MAV_TYPE_ONBOARD_CONTROLLER
    for name in ("flight.mcap", "timeseries.csv", "summary.json"):
        assert (tmp_path / "flight" / name).stat().st_size > 0
    # the reference path, written once the flight is over (not in flight: it held the stream back)
    from offboard_vtol.logs import read_mcap

    paths = [o for _, _, _, _, o in read_mcap(tmp_path / "flight" / "flight.mcap", topics=["/reference/path"])]
    assert len(paths) == 1 and len(paths[0]["poses"]) == 81  # 8 s at 0.1 s
    assert paths[0]["poses"][0]["position"]["x"] == pytest.approx(1.0) and paths[0]["poses"][0]["position"]["z"] == 2.0
    # the control topics, written one per control cycle after the setpoint (FlightLogger.defer_mcap):
    # every sample's writes are there, each topic in time order, the last ones too (flushed at the end)
    step_topics = ("/tf", "/reference/pose", "/control/internals")
    times: dict = {t: [] for t in step_topics}
    for topic, _, log_ns, _, _ in read_mcap(tmp_path / "flight" / "flight.mcap", topics=list(step_topics)):
        times[topic].append(log_ns)
    tf = times["/tf"]
    assert len(tf) > 300 and all(b > a for a, b in zip(tf, tf[1:]))
    assert all(times[t] == tf for t in step_topics)


def test_ctrl_c_commands_hold_and_exits_130(tmp_path):
    """A real SIGINT reaches the daemon's handler: Hold commanded and accepted, exit 130, closed logs."""
    sim_tlog = tmp_path / "sim.tlog"
    with simulator(7, TILT, speed=4.0, extra=("--tlog", str(sim_tlog))):
        d = fly(SCEN_B, 7, tmp_path / "flight", "--duration", "30", wait=False)
        end = time.monotonic() + 120
        while time.monotonic() < end:
            if "flying circle" in d.stdout.readline():
                break
        time.sleep(0.5)
        d.send_signal(signal.SIGINT)
        out = d.communicate(timeout=60)[0]
        time.sleep(1.0)
    assert d.returncode == 130, out[-2000:]
    assert "interrupted (Ctrl-C) in phase trajectory" in out and "hold accepted" in out
    hbs = [h for h in read_tlog(sim_tlog, ["HEARTBEAT"]) if h.get_srcSystem() == 8]
    assert hbs[-1].custom_mode == 50593792 and hbs[-1].base_mode & 128  # Hold, still flying
    s = json.loads((tmp_path / "flight" / "summary.json").read_text())
    assert s["status"] == "aborted" and s["exit_status"] == 130
    from mcap.reader import make_reader

    with open(tmp_path / "flight" / "flight.mcap", "rb") as f:  # closed cleanly: it has its summary
        assert make_reader(f).get_summary() is not None


def test_no_autopilot_is_a_clear_error(tmp_path):
    r = fly(SCEN_B, 9, tmp_path / "flight", "--heartbeat-timeout", "2", timeout=60)
    assert r.returncode == 5
    assert "waiting for a heartbeat from the autopilot" in r.stdout and "URL right" in r.stdout
    # nothing was heard: no empty logs left behind (the directory, made for them, is gone too)
    assert "no logs kept" in r.stdout and not (tmp_path / "flight").exists()
    assert "-- connect: waiting for the autopilot" in r.stdout  # no empty "[]" before the first sample


def test_refusals_and_bad_arguments(tmp_path):
    import yaml

    d = yaml.safe_load(SCEN_B.read_text())
    d["vehicle"] = str(TILT)
    d["controller"] = str(SCEN_B.parent.parent / "controllers" / "paper.yaml")
    d.pop("fly")
    p = tmp_path / "ground.yaml"
    p.write_text(yaml.safe_dump(d))
    r = fly(p, 9, tmp_path / "f1", timeout=60, judged=True)  # refused before any verdict
    assert r.returncode == 1 and "below fly.min_altitude" in r.stdout
    assert not (tmp_path / "f1").exists()  # refused before anything was written
    r = subprocess.run(
        [sys.executable, "-m", "offboard_vtol.cli.main", "fly", str(SCEN_B), "--connect", "carrier-pigeon"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2 and "not a connection URL" in r.stderr
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "offboard_vtol.cli.main",
            "fly",
            str(SCEN_B),
            "--connect",
            "serial:///dev/ttyNOPE0:57600",
            "--log-dir",
            str(tmp_path / "f2"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2 and "cannot open serial:///dev/ttyNOPE0:57600" in r.stdout
    assert "Traceback" not in r.stdout + r.stderr
