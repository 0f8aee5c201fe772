"""The daemon's flight script against the simulated autopilot, in lockstep: deterministic, load-independent.

Every flight here runs ``offboard_vtol.app.flight`` unchanged over an in-memory MAVLink
link (real frames, both directions) to ``sim_bridge``'s pure autopilot; simulated time is
the only clock, so what the tests judge (tracking, the cone, timeouts, failsafes) cannot
depend on how busy the machine is.
"""

import math
import re
import subprocess
import sys

import numpy as np
import pytest
import yaml

from offboard_vtol.app.options import FlyOptions
from offboard_vtol.app.status import ExitStatus
from offboard_vtol.config import load_scenario
from offboard_vtol.link.dialect import decode_frame, mavlink
from sim_bridge.autopilot import ARDUCOPTER
from sim_bridge.autopilot.modes import Mode
from sim_bridge.lockstep import Lockstep, fly
from sim_bridge.runner import run_scenario, summarize
from sim_bridge.settings import sim_settings
from tests.conftest import CONFIGS, SCEN_A, SCEN_B

TILT_N = np.array([5.8054834, 7.54154416, 27.62696305])  # N per unit normalised thrust, hexa_tilt20, FRD


def opts(**kw):
    return FlyOptions(connect="lockstep", **kw)


def thrust_body_cone_deg(harness, N=TILT_N):
    """The angle from body z of every thrust_body the autopilot received."""
    th = []
    for _, m in harness.autopilot_rx:
        if m.get_type() == "SET_ATTITUDE_TARGET" and m.type_mask & mavlink.ATTITUDE_TARGET_TYPEMASK_THRUST_BODY_SET:
            f = np.asarray(m.thrust_body) * N
            if np.linalg.norm(f) > 1e-9:
                th.append(math.degrees(math.atan2(math.hypot(f[0], f[1]), -f[2])))
    return np.array(th)


@pytest.fixture(scope="module")
def in_process_b():
    sc = load_scenario(SCEN_B)
    return summarize(sc, run_scenario(sc, sim_settings(sc), duration=22.0))


@pytest.fixture(scope="module")
def flight_b():
    sc = load_scenario(SCEN_B)
    h = Lockstep(sc.vehicle, keep_rx=True)
    return fly(sc, h, opts(duration=22.0)), h


def test_scenario_b_attitude_mode(flight_b, in_process_b):
    """GIVEN Simulation B shortened to 22 s WHEN the daemon flies it through the PX4-like autopilot
    THEN every phase runs, the cone holds in what the autopilot received, tracking stays within
    1.5x of the in-process run, and the vehicle lands and disarms."""
    r, h = flight_b
    assert r.status is ExitStatus.OK, r.output[-3000:]
    for step in (
        "arming",
        "switching to OFFBOARD",
        "taking off",
        "settling",
        "flying circle",
        "hovering",
        "landing",
        "landed and disarmed",
    ):
        assert step in r.output, step
    assert "offboard-vtol fly: scenario=paper_sim_b" in r.output and "autopilot=px4" in r.output
    s = r.summary
    assert s["status"] == "completed" and s["t_end_s"] == pytest.approx(22.0, abs=0.01)
    th = thrust_body_cone_deg(h)
    assert len(th) > 5000 and th.max() <= 10.0 + 0.05
    assert s["max_ex_after_5s_m"] <= 1.5 * in_process_b["max_ex_after_5s_m"]
    assert s["rms_ex_after_5s_m"] <= 1.5 * in_process_b["rms_ex_after_5s_m"]
    # the paper's band: PX4 (and so its bundled likeness) takes no roll/pitch rate feed-forward, and
    # the attitude lead (R_p advanced by omega_p / MC_ROLL_P) gives it back (18.2 deg without it)
    assert 10.5 <= s["theta_v_at_21s_deg"] <= 13.5
    assert s["attitude_lead_s"] == pytest.approx([1 / 3.0, 1 / 3.0, 0.0])
    assert not h.ap.armed and h.ap.landed
    kinds = {m.get_type() for _, m in h.autopilot_rx}
    assert {"SET_ATTITUDE_TARGET", "HEARTBEAT", "COMMAND_LONG"} <= kinds
    ours = [m for _, m in h.autopilot_rx if m.get_type() == "HEARTBEAT"]
    assert ours[0].type == mavlink.MAV_TYPE_ONBOARD_CONTROLLER and ours[0].get_srcComponent() == 191


def test_without_the_attitude_lead_the_vehicle_lags_the_planner():
    """--no-attitude-lead: R_p as it is; with no rate feed-forward the vehicle tilts well beyond the
    paper's 11.7 deg at 21 s (the lag of a P attitude loop on a turning attitude)."""
    sc = load_scenario(SCEN_B)
    r = fly(sc, Lockstep(sc.vehicle), opts(duration=22.0, attitude_lead=False))
    assert r.status is ExitStatus.OK and r.summary["attitude_lead_s"] is None
    assert r.summary["theta_v_at_21s_deg"] > 16.0


def test_setpoints_answer_the_sample_they_were_computed_from(flight_b):
    """Every setpoint is stamped with the autopilot time of the state it answers, and arrives
    before the physics moves on: one setpoint per telemetry period."""
    _, h = flight_b
    sp = [(round(t * 1000.0), m.time_boot_ms) for t, m in h.autopilot_rx if m.get_type() == "SET_ATTITUDE_TARGET"]
    assert len(sp) > 5000 and all(arrived == stamp for arrived, stamp in sp)


def test_the_same_flight_gives_the_same_numbers_on_a_loaded_machine():
    """GIVEN a short flight flown once on an idle machine WHEN it is flown again while two processes
    burn both cores THEN every logged number is the same to the last bit."""
    sc = load_scenario(SCEN_B)

    def once():
        return fly(sc, Lockstep(sc.vehicle), opts(duration=2.0)).record.rows

    idle = once()
    burners = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    try:
        loaded = once()
    finally:
        for b in burners:
            b.kill()
            b.wait()
    assert idle.shape == loaded.shape and idle.shape[0] > 150
    assert np.array_equal(idle, loaded, equal_nan=True)


def test_scenario_a_coplanar_attitude_mode():
    sc = load_scenario(SCEN_A)
    h = Lockstep(sc.vehicle, keep_rx=True)
    r = fly(sc, h, opts(duration=22.0))
    assert r.status is ExitStatus.OK, r.output[-3000:]
    assert 18.0 <= r.summary["theta_v_at_21s_deg"] <= 24.0
    # scalar thrust (type_mask 3: attitude, the yaw rate as feed-forward, thrust), never thrust_body,
    # never roll and pitch rates (PX4 would fly them against its attitude controller)
    masks = {m.type_mask for _, m in h.autopilot_rx if m.get_type() == "SET_ATTITUDE_TARGET"}
    assert 3 in masks and not any(mk & mavlink.ATTITUDE_TARGET_TYPEMASK_THRUST_BODY_SET for mk in masks)
    assert all(mk & 3 == 3 for mk in masks)


def test_actuator_mode():
    sc = load_scenario(SCEN_B)
    h = Lockstep(sc.vehicle, keep_rx=True)
    r = fly(sc, h, opts(duration=12.0, mode="actuator"))
    assert r.status is ExitStatus.OK, r.output[-3000:]
    assert r.summary["mode"] == "actuator" and r.summary["max_ex_after_5s_m"] < 0.5, r.summary
    acts = [m for _, m in h.autopilot_rx if m.get_type() == "SET_ACTUATOR_CONTROL_TARGET"]
    assert len(acts) > 3000
    u = np.array([m.controls[:6] for m in acts])
    assert u.min() >= 0 and u.max() <= 1 and u.max() > 0.2


def test_hover_thrust_estimate_corrects_a_wrong_thrust_map(tmp_path):
    """The daemon's vehicle file claims 15 % more thrust per rotor than the simulated vehicle has:
    the estimate from the settling hover finds the vehicle delivers about 1/1.15."""
    sc_true = load_scenario(SCEN_B)
    d = yaml.safe_load((CONFIGS / "vehicles" / "hexa_tilt20.yaml").read_text())
    d["rotors"]["k_f"] = 1.15e-5
    (tmp_path / "v.yaml").write_text(yaml.safe_dump(d))
    s = yaml.safe_load(SCEN_B.read_text())
    s["vehicle"], s["controller"] = str(tmp_path / "v.yaml"), str(CONFIGS / "controllers" / "paper.yaml")
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(s))
    sc = load_scenario(tmp_path / "s.yaml")
    r = fly(sc, Lockstep(sc_true.vehicle), opts(duration=3.0, estimate_hover_thrust=True))
    assert r.status is ExitStatus.OK, r.output[-3000:]
    assert r.session.thrust_gain == pytest.approx(1 / 1.15, rel=0.02)
    assert "the vehicle delivers" in r.output and r.summary["hover_thrust_gain"] == r.session.thrust_gain


def test_ctrl_c_commands_hold_and_exits_130():
    sc = load_scenario(SCEN_B)
    h = Lockstep(sc.vehicle)
    h.in_trajectory(4.0, lambda hh: setattr(hh.session, "interrupted", True))
    r = fly(sc, h, opts(duration=30.0))
    assert r.status is ExitStatus.INTERRUPTED, r.output[-2000:]
    assert "interrupted (Ctrl-C) in phase trajectory" in r.output and "commanding hold" in r.output
    assert "hold accepted" in r.output
    assert h.ap.mode is Mode.HOLD and h.ap.armed and not h.ap.landed  # Hold, still flying
    assert r.summary["status"] == "aborted" and r.summary["exit_status"] == 130
    assert 3.9 < r.summary["t_end_s"] < 4.1


def test_telemetry_lost_halfway():
    """GIVEN the link cut 6 s into the trajectory THEN the autopilot falls back to Position when its
    setpoints stop (COM_OF_LOSS_T) and keeps flying, and the daemon exits 3 after its telemetry
    timeout, keeping what it flew."""
    sc = load_scenario(SCEN_B)
    h = Lockstep(sc.vehicle)
    h.in_trajectory(6.0, lambda hh: setattr(hh, "cut", True))
    r = fly(sc, h, opts(duration=30.0))
    assert r.status is ExitStatus.TELEMETRY_LOST, r.output[-2000:]
    assert "telemetry lost in phase trajectory" in r.output
    for _ in range(1000):  # the autopilot keeps flying: 2 s more of simulated time
        h.step()
    assert h.ap.mode is Mode.POSCTL and h.ap.armed and h.ap.failsafe and not h.ap.landed
    assert "Failsafe: offboard signal lost" in " ".join(h.ap.statustexts)
    s = r.summary
    assert s["status"] == "aborted" and s["exit_status"] == 3 and 5.9 < s["t_end_s"] < 6.1


def test_autopilot_leaving_offboard_is_noticed():
    """GIVEN a pilot switching to Position on the GCS link THEN the daemon stops commanding at the next
    heartbeat (exit 4) and leaves the pilot's choice alone."""
    sc = load_scenario(SCEN_B)
    h = Lockstep(sc.vehicle)
    pilot = mavlink.MAVLink_command_long_message(1, 1, mavlink.MAV_CMD_DO_SET_MODE, 0, 1, 3, 0, 0, 0, 0, 0)
    h.in_trajectory(2.0, lambda hh: hh.gcs_send(pilot))
    r = fly(sc, h, opts(duration=30.0))
    assert r.status is ExitStatus.LEFT_OFFBOARD, r.output[-2000:]
    assert "px4 left OFFBOARD by itself in phase trajectory: now position" in r.output
    assert "commanding hold" not in r.output  # the pilot's choice stands
    assert h.ap.mode is Mode.POSCTL and h.ap.armed


def test_an_autopilot_not_ready_to_arm_is_asked_again_until_it_is():
    """GIVEN an autopilot whose pre-arm checks fail for its first 20 s (a PX4 just booted) WHEN the
    daemon arms at about 1.2 s THEN it is refused, says so once, asks again every second and flies
    once the checks pass; with a shorter --arm-timeout it gives up with the reason and the wait."""
    sc = load_scenario(SCEN_B)
    h = Lockstep(sc.vehicle, ready_after_s=20.0)
    r = fly(sc, h, opts(duration=2.0))
    assert r.status is ExitStatus.OK, r.output[-2000:]
    assert r.output.count("not ready to arm (MAV_RESULT_TEMPORARILY_REJECTED): asking again for up to 60 s") == 1
    assert r.output.count("autopilot says: Arming denied: estimator not ready") == 1  # repeats counted
    assert "(and 18 more times)" in r.output or "(and 19 more times)" in r.output
    assert h.ap.commander.armed_since >= 20.0 or not h.ap.armed
    h = Lockstep(sc.vehicle, ready_after_s=20.0)
    r = fly(sc, h, opts(duration=2.0, arm_timeout=5.0))
    assert r.status is ExitStatus.PHASE_FAILED
    assert re.search(r"arming MAV_RESULT_TEMPORARILY_REJECTED for [56] s: check the autopilot's pre-arm", r.output)


def test_no_autopilot_is_a_clear_error():
    """A link nobody answers: the heartbeat wait times out in simulated seconds."""
    sc = load_scenario(SCEN_B)
    h = Lockstep(sc.vehicle)
    h.cut = True
    r = fly(sc, h, opts(heartbeat_timeout=2.0))
    assert r.status is ExitStatus.PHASE_FAILED
    assert "waiting for a heartbeat from the autopilot" in r.output and "URL right" in r.output
    assert 2.0 <= h.now() <= 2.2


# ---------------------------------------------------------------------------------------------- ArduPilot
def test_ardupilot_flies_the_coplanar_scenario_in_guided():
    """GIVEN the ArduCopter personality (mode numbers, GUIDED, streams only on request) with
    GUID_OPTIONS bit 3 set WHEN the daemon flies Simulation A THEN it switches to GUIDED before
    arming, sends scalar thrust fractions, tracks, lands in LAND and disarms."""
    sc = load_scenario(SCEN_A)
    h = Lockstep(sc.vehicle, personality=ARDUCOPTER, keep_rx=True)
    h.ap.params.set("GUID_OPTIONS", 8)
    r = fly(sc, h, opts(duration=12.0))
    assert r.status is ExitStatus.OK, r.output[-3000:]
    assert "autopilot=ardupilot" in r.output and "switching to GUIDED" in r.output
    assert r.output.index("switching to GUIDED") < r.output.index("arming")
    assert r.summary["state_source"] == "attitude+local_position"
    assert r.summary["max_ex_after_5s_m"] < 0.6, r.summary
    sets = [m for _, m in h.autopilot_rx if m.get_type() == "SET_ATTITUDE_TARGET"]
    assert {m.type_mask for m in sets} == {7}  # attitude + thrust, all rates ignored
    assert max(m.thrust for m in sets) <= 1.0 and min(m.thrust for m in sets) >= 0.0
    modes = [
        m.param2
        for _, m in h.autopilot_rx
        if m.get_type() == "COMMAND_LONG" and m.command == mavlink.MAV_CMD_DO_SET_MODE
    ]
    assert modes[0] == 4 and modes[-1] == 9  # GUIDED first, LAND last
    assert not h.ap.armed and h.ap.landed


def test_ardupilot_without_guid_options_is_refused_with_the_fix():
    sc = load_scenario(SCEN_A)
    h = Lockstep(sc.vehicle, personality=ARDUCOPTER)
    r = fly(sc, h, opts(duration=5.0))
    assert r.status is ExitStatus.REFUSED
    assert "GUID_OPTIONS bit 3" in r.output and "param set GUID_OPTIONS 8" in r.output
    assert not h.ap.armed


def test_ardupilot_refuses_the_dynamic_planner():
    sc = load_scenario(SCEN_B)
    h = Lockstep(sc.vehicle, personality=ARDUCOPTER)
    r = fly(sc, h, opts(duration=5.0))
    assert r.status is ExitStatus.REFUSED and "ArduPilot takes no thrust_body" in r.output


def test_ardupilot_ctrl_c_commands_land():
    sc = load_scenario(SCEN_A)
    h = Lockstep(sc.vehicle, personality=ARDUCOPTER)
    h.ap.params.set("GUID_OPTIONS", 8)
    h.in_trajectory(3.0, lambda hh: setattr(hh.session, "interrupted", True))
    r = fly(sc, h, opts(duration=20.0))
    assert r.status is ExitStatus.INTERRUPTED and "commanding land" in r.output and "land accepted" in r.output
    assert h.ap.mode is Mode.LAND


# ---------------------------------------------------------------------------------------------- refusals
def test_refusals_before_connecting(tmp_path):
    d = yaml.safe_load(SCEN_B.read_text())
    d["vehicle"] = str(CONFIGS / "vehicles" / "hexa_tilt20.yaml")
    d["controller"] = str(CONFIGS / "controllers" / "paper.yaml")
    d.pop("fly")
    (tmp_path / "ground.yaml").write_text(yaml.safe_dump(d))
    sc = load_scenario(tmp_path / "ground.yaml")
    h = Lockstep(sc.vehicle)
    r = fly(sc, h, opts())
    assert r.status is ExitStatus.REFUSED and "below fly.min_altitude" in r.output and h.steps == 0


def test_ardupilot_set_guid_options_for_the_flight_and_restore_it():
    """--set-guid-options: bit 3 set before arming (echoed by ArduPilot), the flight flown, and the
    old value put back after landing."""
    sc = load_scenario(SCEN_A)
    h = Lockstep(sc.vehicle, personality=ARDUCOPTER)
    h.ap.params.set("GUID_OPTIONS", 2)
    r = fly(sc, h, opts(duration=6.0, set_guid_options=True))
    assert r.status is ExitStatus.OK, r.output[-3000:]
    assert "GUID_OPTIONS 2 -> 10 for the flight" in r.output and "GUID_OPTIONS restored to 2" in r.output
    assert r.output.index("GUID_OPTIONS 2 -> 10") < r.output.index("arming")
    assert h.ap.params["GUID_OPTIONS"] == 2 and not h.ap.armed


def test_position_mode_hands_the_trajectory_to_the_autopilots_own_controller():
    """--mode position: the trajectory phase streams SET_POSITION_TARGET_LOCAL_NED (position,
    velocity, acceleration, yaw, yaw rate of the reference, in the autopilot's local frame); the
    bundled PX4 flies it with PX4's position-control structure."""
    sc = load_scenario(SCEN_B)
    h = Lockstep(sc.vehicle, keep_rx=True)
    r = fly(sc, h, opts(duration=12.0, mode="position"))
    assert r.status is ExitStatus.OK, r.output[-3000:]
    assert r.summary["mode"] == "position"
    pts = [m for _, m in h.autopilot_rx if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED"]
    assert len(pts) > 2500  # 12 s at 250 Hz, the trajectory only
    assert {(m.coordinate_frame, m.type_mask) for m in pts} == {(mavlink.MAV_FRAME_LOCAL_NED, 0)}
    traj = sc.build_trajectory(sc.fly.offset)
    t0_ms = r.session.t0_us / 1000  # the trajectory's start, autopilot time
    for m in pts[:: len(pts) // 20]:
        ref = traj.sample((m.time_boot_ms - t0_ms) * 1e-3)
        np.testing.assert_allclose([m.y, m.x, -m.z], ref.x_d, atol=1e-6)  # NED -> ENU, the origin is home
        np.testing.assert_allclose([m.vy, m.vx, -m.vz], ref.v_d, atol=1e-6)
    # PX4's structure with its default gains tracks the circle (bench/tracking.py compares it with the law)
    assert r.summary["max_ex_after_5s_m"] < 0.5, r.summary
    assert h.ap.counters["bad_setpoint"] == 0


def test_each_setpoint_leaves_before_its_step_is_logged(monkeypatch):
    """The setpoint of a state sample is sent before the CSV row and the MCAP topics of that step
    are written (a lockstep simulator steps meanwhile), and every step of the trajectory is logged
    with what it had at its own time: the record ends at the trajectory's last sample."""
    from offboard_vtol.logs.record import FlightLogger

    events: list[tuple[str, int]] = []
    rows: list[bool] = []
    step = FlightLogger.step

    def spy_step(self, t, x, R, ref, o, *a, **kw):
        events.append(("log", kw["t_ns"] // 1_000_000))
        rows.append(kw["keep_row"])
        return step(self, t, x, R, ref, o, *a, **kw)

    monkeypatch.setattr(FlightLogger, "step", spy_step)
    sc = load_scenario(SCEN_B)
    h = Lockstep(sc.vehicle)
    send = h.link.send

    def spy_send(msg):
        if msg.get_type() == "SET_ATTITUDE_TARGET":
            events.append(("sp", int(msg.time_boot_ms)))
        send(msg)

    send_frame = h.link.send_frame

    def spy_send_frame(buf):  # the cycle's setpoint, framed in its compiled call
        msg = decode_frame(mavlink.MAVLink(None), buf)
        assert msg is not None and msg.get_type() == "SET_ATTITUDE_TARGET"
        events.append(("sp", int(msg.time_boot_ms)))
        send_frame(buf)

    h.link.send = spy_send
    h.link.send_frame = spy_send_frame
    f = fly(sc, h, opts(duration=1.0))
    assert f.status is ExitStatus.OK, f.output
    logs = [i for i, e in enumerate(events) if e[0] == "log"]
    assert len(logs) > 400  # take-off, settle, 1 s of trajectory, hover
    for i in logs:  # the sample's own setpoint is the message just before its log step
        assert events[i - 1] == ("sp", events[i][1]), events[i - 3 : i + 2]
    assert sum(rows) == f.session.traj_steps == 250  # every trajectory step, the last one too
    assert f.record.t_end == pytest.approx(1.0)
