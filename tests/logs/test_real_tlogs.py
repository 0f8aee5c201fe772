"""The log tools on the daemon's own tlogs from real firmware (heads of the PX4 v1.15.2 SIH and
ArduCopter 4.6.2 SITL flights, ``tests/logs/data/``), and on logs made from them the way other
setups write them (ArduPilot's ATTITUDE without a quaternion, a global position only)."""

import csv
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from offboard_vtol import logs as lt
from offboard_vtol.link import frames
from offboard_vtol.link.dialect import mavlink as mv
from offboard_vtol.logs import TlogWriter

DATA = Path(__file__).parent / "data"
PX4_TLOG = DATA / "px4-1.15.2-sih-quad-offboard-head.tlog"
AP_TLOG = DATA / "ardupilot-4.6.2-sitl-hexa-offboard-head.tlog"


def vtol_log(*args):
    return subprocess.run([sys.executable, "-m", "offboard_vtol.cli.log", *map(str, args)],
                          capture_output=True, text=True, timeout=300)  # fmt: skip


def rewrite(src, dst, fn):
    """A tlog of ``fn(msg)``'s messages (None drops one): the originals byte for byte, new ones
    packed for their sender."""
    mavs = {}
    with TlogWriter(dst) as w:
        for t, msg in lt.read_tlog(src):
            for m in fn(msg) or ():
                if m is msg:
                    w.write(bytes(m.get_msgbuf()), t_unix_s=t)
                    continue
                key = (m.get_srcSystem(), m.get_srcComponent())
                mav = mavs.setdefault(key, mv.MAVLink(None, *key))
                w.write(m.pack(mav), t_unix_s=t)
                mav.seq = (mav.seq + 1) % 256


def test_plot_columns_of_the_daemons_px4_tlog_are_one_vehicle_on_its_clock():
    cols, rep, note = lt.log_columns(PX4_TLOG)
    assert rep.ok and note == "tlog"
    t = cols["t"]
    assert np.all(np.diff(t) >= 0) and 10.0 < t[-1] < 16.0  # the vehicle's seconds, not wall time
    # the attitude from ODOMETRY (PX4's state stream here), not flat
    odo = [m for _, m in lt.read_tlog(PX4_TLOG) if m.get_type() == "ODOMETRY"]
    th = [math.degrees(math.acos(max(-1, min(1, 1 - 2 * (m.q[1] ** 2 + m.q[2] ** 2))))) for m in odo]
    assert np.ptp(cols["theta_v_deg"]) > 0.5 and np.nanmax(cols["theta_v_deg"]) == pytest.approx(max(th), abs=0.05)
    # the setpoints' rates where the type_mask uses them: this flight (the daemon of 2026-12-15) sent
    # all three to PX4 (mask 0) once flying; to ArduPilot none (mask 7)
    sent = [m for _, m in lt.read_tlog(PX4_TLOG) if m.get_type() == "SET_ATTITUDE_TARGET" and m.type_mask == 0]
    assert "omega_p_x" in cols and np.nanmax(np.abs(cols["omega_p_x"])) == pytest.approx(
        max(abs(m.body_roll_rate) for m in sent), rel=1e-6
    )
    ap, _, _ = lt.log_columns(AP_TLOG)
    assert not any(k.startswith("omega_p") for k in ap) and np.ptp(ap["theta_v_deg"]) > 0.1


def test_an_ardupilot_tlog_without_quaternions_gets_tf_and_pose(tmp_path):
    """ArduPilot streams ATTITUDE (Euler) unless asked for ATTITUDE_QUATERNION: derive the pose from it."""
    src = tmp_path / "ap_euler.tlog"

    def to_euler(m):
        if m.get_type() != "ATTITUDE_QUATERNION":
            return [m]
        roll, pitch, yaw = frames.euler_ned_frd_from_R_enu_flu(
            frames.R_enu_flu_from_q_ned_frd([m.q1, m.q2, m.q3, m.q4])
        )
        a = mv.MAVLink_attitude_message(m.time_boot_ms, roll, pitch, yaw, m.rollspeed, m.pitchspeed, m.yawspeed)
        a._header.srcSystem, a._header.srcComponent = m.get_srcSystem(), m.get_srcComponent()
        return [a]

    rewrite(AP_TLOG, src, to_euler)
    counts = lt.ReadReport(str(src))
    list(lt.read_tlog(src, counts))
    assert "ATTITUDE_QUATERNION" not in counts.counts and counts.counts["ATTITUDE"] > 3000
    r = vtol_log("tlog2mcap", src, "-o", tmp_path / "ap.mcap")
    assert r.returncode == 0, r.stderr
    poses = [o for _, _, _, _, o in lt.read_mcap(tmp_path / "ap.mcap", topics=["/vehicle/pose"])]
    tfs = list(lt.read_mcap(tmp_path / "ap.mcap", topics=["/tf"]))
    assert len(poses) > 3000 and len(tfs) == len(poses)
    # the same attitudes as the original's quaternions
    orig = [o for _, _, _, _, o in lt.read_mcap(_mcap_of(AP_TLOG, tmp_path), topics=["/vehicle/pose"])]
    for a, b in zip(poses[::300], orig[::300]):
        qa, qb = a["pose"]["orientation"], b["pose"]["orientation"]
        dot = abs(sum(qa[k] * qb[k] for k in "xyzw"))
        assert dot > 1 - 1e-9
    cols, rep, _ = lt.log_columns(src)
    assert np.ptp(cols["psi_deg"]) > 0.0 and len(cols["theta_v_deg"]) > 3000


def _mcap_of(tlog, tmp_path):
    out = tmp_path / f"{tlog.stem}.mcap"
    lt.tlog2mcap(tlog, out)
    return out


def test_a_global_position_only_tlog_gets_a_local_pose(tmp_path):
    """A vehicle that sends its position only as GLOBAL_POSITION_INT (and its attitude as
    ATTITUDE_QUATERNION): the PX4 flight with each ODOMETRY turned into those two."""
    from sim_bridge.earth import geodetic_from_ned

    home = (47.397742, 8.545594, 488.0)
    src = tmp_path / "global.tlog"

    def to_global(m):
        if m.get_type() in ("LOCAL_POSITION_NED", "GLOBAL_POSITION_INT", "ATTITUDE_QUATERNION", "ATTITUDE"):
            return None
        if m.get_type() != "ODOMETRY":
            return [m]
        lat, lon, alt = geodetic_from_ned(home, [m.x, m.y, m.z])
        ms = m.time_usec // 1000
        lat_i, lon_i = int(round(lat * 1e7)), int(round(lon * 1e7))
        g = mv.MAVLink_global_position_int_message(
            ms, lat_i, lon_i, int(round(alt * 1e3)), int(round(-m.z * 1e3)), 0, 0, 0, 0
        )
        q = mv.MAVLink_attitude_quaternion_message(ms, *m.q, 0.0, 0.0, 0.0, [0.0, 0.0, 0.0, 0.0])
        for x in (g, q):
            x._header.srcSystem, x._header.srcComponent = m.get_srcSystem(), m.get_srcComponent()
        return [g, q]

    rewrite(PX4_TLOG, src, to_global)
    rep = lt.tlog2mcap(src, tmp_path / "g.mcap")
    poses = [o["pose"]["position"] for _, _, _, _, o in lt.read_mcap(tmp_path / "g.mcap", topics=["/vehicle/pose"])]
    odo = [m for _, m in lt.read_tlog(PX4_TLOG) if m.get_type() == "ODOMETRY"]
    assert rep.ok and len(poses) == len(odo)
    for p, m in zip(poses[::100], odo[::100]):  # ENU around the first fix = the local track from its start
        e = frames.enu_from_ned([m.x - odo[0].x, m.y - odo[0].y, m.z - odo[0].z])
        assert [p["x"], p["y"], p["z"]] == pytest.approx(list(e), abs=0.01)
    assert poses[-1]["z"] > 3.0  # it took off
    cols, _, _ = lt.log_columns(src)
    assert cols["z"][-1] == pytest.approx(poses[-1]["z"], abs=0.01)


def test_counts_agree_between_tools(tmp_path):
    r = vtol_log("tlog2mcap", PX4_TLOG, "-o", tmp_path / "p.mcap")
    assert r.returncode == 0, r.stderr
    rep = lt.ReadReport(str(PX4_TLOG))
    n = sum(1 for _ in lt.read_tlog(PX4_TLOG, rep))
    from mcap.reader import make_reader

    with open(tmp_path / "p.mcap", "rb") as f:
        stats = make_reader(f).get_summary().statistics
    derived = stats.message_count - n
    assert (
        f"wrote {tmp_path / 'p.mcap'} ({stats.message_count} messages: the {n} MAVLink ones read, {derived} derived"
        in r.stdout
    )
    info = vtol_log("info", PX4_TLOG)
    assert f"{n} messages" in info.stdout
    info = vtol_log("info", tmp_path / "p.mcap")
    assert f"{stats.message_count} messages" in info.stdout


def test_info_rates_are_on_the_vehicles_clock():
    r = vtol_log("info", PX4_TLOG)
    assert r.returncode == 0, r.stderr
    line = next(ln for ln in r.stdout.splitlines() if ln.strip().startswith("ODOMETRY (1/1)"))
    rate = float(line.split()[-2])
    odo = [m.time_usec for _, m in lt.read_tlog(PX4_TLOG) if m.get_type() == "ODOMETRY"]
    assert rate == pytest.approx((len(odo) - 1) / ((odo[-1] - odo[0]) * 1e-6), rel=1e-3)


def test_dump_shows_thrust_body(tmp_path):
    r = vtol_log("dump", PX4_TLOG, "--types", "SET_ATTITUDE_TARGET", "--limit", "3")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.strip().splitlines()
    assert len(lines) == 3 and all("SET_ATTITUDE_TARGET (1/191)" in ln and "thrust_body: [" in ln for ln in lines)
    r = vtol_log("dump", PX4_TLOG, "--types", "SET_ATTITUDE_TARGT", "--limit", "3")
    assert r.returncode == 1 and "matched nothing" in r.stderr


def test_merge_leaves_array_valued_topics_out_unless_named(tmp_path):
    from offboard_vtol.logs import McapRecorder

    p = tmp_path / "f.mcap"
    rec = McapRecorder(p, source="test")
    path = [np.array([math.cos(a), math.sin(a), 2.0]) for a in np.linspace(0, 6, 400)]
    rec.reference_path(0, path, [np.eye(3)] * len(path))
    for k in range(50):
        rec.vehicle(k * 10_000_000, np.array([0.01 * k, 0.0, 2.0]), np.eye(3))
    rec.close()
    r = vtol_log("mcap2csv", p, "-o", tmp_path / "m", "--merge")
    assert r.returncode == 0, r.stderr
    assert "left out of the merge: /reference/path" in r.stdout
    header = next(csv.reader(open(tmp_path / "m" / "f_merged.csv")))
    assert len(header) < 40 and not any(h.startswith("/reference/path") for h in header)
    r = vtol_log("mcap2csv", p, "-o", tmp_path / "n", "--merge", "--topics", "/reference/path,/tf")
    header = next(csv.reader(open(tmp_path / "n" / "f_merged.csv")))
    assert r.returncode == 0 and any(h.startswith("/reference/path") for h in header) and len(header) > 1000
