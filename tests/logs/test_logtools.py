"""Flight logs: recording, conversion, round trips, damaged files, Foxglove schemas."""

import csv
import json
import math
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mv

from offboard_vtol import logs as lt
from offboard_vtol.logs.tlog import TlogWriter
from tests.conftest import ROOT, SCEN_B
from tests.support.mav import TILT, connect, latest, mavutil, simulator

SCHEMA_DIR = ROOT / ".venv" / "share" / "foxglove-schemas"


def vtol_log(*args, timeout=120):
    return subprocess.run(
        [sys.executable, "-m", "offboard_vtol.cli.log", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def sample_messages(n=50):
    """A mix of message types as the project and PX4 send them (with thrust_body)."""
    out = []
    for k in range(n):
        out.append(mv.MAVLink_heartbeat_message(13, 12, 157, 393216, 4, 3))
        out.append(
            mv.MAVLink_attitude_quaternion_message(
                k * 10, 0.70710677, 0.0, 0.0, 0.70710677, 0.01 * k, 0, 0, [0, 0, 0, 0]
            )
        )
        out.append(mv.MAVLink_local_position_ned_message(k * 10, 0.1 * k, -0.2 * k, -2.0, 1.0, 0.0, 0.0))
        out.append(
            mv.MAVLink_set_attitude_target_message(
                k * 10, 1, 1, 32, [1.0, 0, 0, 0], 0.1, -0.2, 0.3, 0.0, [0.05, -0.02, -0.4]
            )
        )
        if k % 10 == 0:
            out.append(mv.MAVLink_statustext_message(4, f"hello {k}".encode(), 0, 0))
    return out


def write_project_tlog(path, msgs):
    mav = mv.MAVLink(None, 1, 1)
    with TlogWriter(path) as w:
        for i, m in enumerate(msgs):
            w.write(m.pack(mav), t_unix_s=1.7e9 + 0.01 * i)
            mav.seq = (mav.seq + 1) % 256


@pytest.fixture(scope="module")
def run_mcap(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "sim_bridge.cli",
            "run",
            str(SCEN_B),
            "-o",
            str(out),
            "--duration",
            "6",
            "--no-progress",
            "--no-figures",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    return out / "run.mcap"


def test_project_tlog_to_mcap_keeps_every_message(tmp_path):
    msgs = sample_messages()
    src = tmp_path / "p.tlog"
    write_project_tlog(src, msgs)
    r = vtol_log("tlog2mcap", src, "-o", tmp_path / "p.mcap")
    assert r.returncode == 0, r.stderr
    counts, got = {}, {}
    for topic, _schema, log_ns, pub_ns, obj in lt.read_mcap(tmp_path / "p.mcap"):
        counts[topic] = counts.get(topic, 0) + 1
        got.setdefault(topic, []).append((log_ns, pub_ns, obj))
    derived = counts["/tf"] + counts["/vehicle/pose"]
    assert r.stdout.strip() == (
        f"wrote {tmp_path / 'p.mcap'} ({len(msgs) + derived} messages: the {len(msgs)} MAVLink ones read, "
        f"{derived} derived /tf and /vehicle/pose)"
    )
    want = {}
    for m in msgs:
        want[f"/mavlink/{m.get_type()}"] = want.get(f"/mavlink/{m.get_type()}", 0) + 1
    for k, v in want.items():
        assert counts[k] == v
    # values survive, thrust_body included; publish_time is the autopilot's time
    sat = got["/mavlink/SET_ATTITUDE_TARGET"][3]
    assert sat[2]["thrust_body"] == pytest.approx([0.05, -0.02, -0.4], abs=1e-7) and sat[1] == 30 * 1_000_000
    lp = got["/mavlink/LOCAL_POSITION_NED"][7][2]
    assert lp["x"] == pytest.approx(0.7) and lp["_sysid"] == 1
    # derived ENU pose: NED (0.7, -1.4, -2) is ENU (-1.4, 0.7, 2); the NED yaw 90 deg is ENU yaw 0
    pose = got["/vehicle/pose"][7][2]["pose"]
    assert (pose["position"]["x"], pose["position"]["y"], pose["position"]["z"]) == pytest.approx((-1.4, 0.7, 2.0))
    assert pose["orientation"]["w"] == pytest.approx(1.0, abs=1e-6)
    assert counts["/tf"] == counts["/vehicle/pose"] == 49  # the first attitude precedes any position


def test_pymavlink_written_tlog_and_mavlogdump(tmp_path):
    """A tlog written by pymavlink's own logging reads back; mavlogdump reads ours."""
    # pymavlink logs what it receives on stream links (its UDP class does not log): TCP
    rx = mavutil.mavlink_connection("tcpin:127.0.0.1:14890", dialect="common")
    tx = mavutil.mavlink_connection("tcp:127.0.0.1:14890", source_system=7, source_component=1, dialect="common")
    path = tmp_path / "pym.tlog"
    rx.setup_logfile(str(path), mode="wb")
    sent = 0
    for k in range(30):
        tx.mav.attitude_send(k, 0.1 * k, -0.05 * k, 1.0, 0, 0, 0)
        tx.mav.heartbeat_send(2, 12, 0, 0, 3)
        sent += 2
    got = 0
    end = time.monotonic() + 5
    while got < sent and time.monotonic() < end:
        if rx.recv_match(blocking=True, timeout=0.2) is not None:
            got += 1
    rx.logfile.close()  # pymavlink buffers its log file
    rx.close()
    tx.close()
    assert got == sent
    rep = lt.ReadReport(str(path))
    msgs = list(lt.read_tlog(path, rep))
    assert rep.ok and rep.counts == {"ATTITUDE": 30, "HEARTBEAT": 30}
    att = [m for _, m in msgs if m.get_type() == "ATTITUDE"]
    assert att[5].roll == pytest.approx(0.5) and att[5].get_srcSystem() == 7
    # and mavlogdump.py reads a tlog the project wrote
    ours = tmp_path / "ours.tlog"
    write_project_tlog(ours, sample_messages(20))
    dump = Path(sys.executable).parent / "mavlogdump.py"
    r = subprocess.run(
        [sys.executable, str(dump), "--types", "LOCAL_POSITION_NED", str(ours)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 0 and r.stdout.count("LOCAL_POSITION_NED") == 20


def test_tlog2csv_round_trip_and_merge(tmp_path):
    msgs = sample_messages(30)
    src = tmp_path / "r.tlog"
    write_project_tlog(src, msgs)
    r = vtol_log("tlog2csv", src, "-o", tmp_path / "csv", "--types", "LOCAL_POSITION_NED,SET_ATTITUDE_TARGET")
    assert r.returncode == 0, r.stderr
    assert f"wrote {tmp_path / 'csv' / 'r_LOCAL_POSITION_NED.csv'} (30 rows)" in r.stdout
    rows = list(csv.DictReader(open(tmp_path / "csv" / "r_LOCAL_POSITION_NED.csv")))
    src_lp = [m for m in msgs if m.get_type() == "LOCAL_POSITION_NED"]
    for row, m in zip(rows, src_lp):
        assert float(row["x"]) == pytest.approx(m.x, rel=1e-6) and float(row["y"]) == pytest.approx(m.y, rel=1e-6)
        assert int(row["time_boot_ms"]) == m.time_boot_ms
    sat = list(csv.DictReader(open(tmp_path / "csv" / "r_SET_ATTITUDE_TARGET.csv")))
    assert float(sat[0]["thrust_body_2"]) == pytest.approx(-0.4) and float(sat[0]["q_0"]) == 1.0
    assert not (tmp_path / "csv" / "r_HEARTBEAT.csv").exists()
    r = vtol_log("tlog2csv", src, "-o", tmp_path / "m", "--merge")
    assert r.returncode == 0
    merged = list(csv.DictReader(open(tmp_path / "m" / "r_merged.csv")))
    assert len(merged) == len(msgs)
    # forward-filled: the last row still carries the last STATUSTEXT and every position field
    assert merged[-1]["STATUSTEXT.text"] == "hello 20" and merged[-1]["LOCAL_POSITION_NED.x"] != ""
    # a name that matches nothing (a typo) is a warning and exit 1, not a silent empty result
    r = vtol_log("tlog2csv", src, "-o", tmp_path / "typo", "--types", "LOCAL_POSITION_NED,LOCAL_POSTION_NED")
    assert r.returncode == 1 and "'LOCAL_POSTION_NED' matched nothing" in r.stderr, r.stderr
    assert (tmp_path / "typo" / "r_LOCAL_POSITION_NED.csv").exists()  # what did match is still written


def test_mcap2csv_round_trip(tmp_path, run_mcap):
    r = vtol_log("mcap2csv", run_mcap, "-o", tmp_path, "--topics", "/control/internals,/tf")
    assert r.returncode == 0, r.stderr
    r = vtol_log("mcap2csv", run_mcap, "-o", tmp_path / "typo", "--topics", "/control/internals,/tff")
    assert r.returncode == 1 and "'/tff' matched nothing" in r.stderr, r.stderr
    rows = list(csv.DictReader(open(tmp_path / "run_control_internals.csv")))
    src = [o for topic, _s, _l, _p, o in lt.read_mcap(run_mcap, topics=["/control/internals"])]
    assert len(rows) == len(src) == 601
    for row, o in zip(rows[::50], src[::50]):
        assert float(row["theta_c"]) == pytest.approx(o["theta_c"], rel=1e-12)
        assert float(row["R_p.w"]) == pytest.approx(o["R_p"]["w"], rel=1e-12)
        assert float(row["f_c_2"]) == pytest.approx(o["f_c"][2], rel=1e-12)
    tf = list(csv.DictReader(open(tmp_path / "run_tf.csv")))
    assert tf[0]["child_frame_id"] == "base_link" and float(tf[0]["translation.x"]) == pytest.approx(1.0)


def test_run_mcap_metadata_attachments_and_time(run_mcap):
    from mcap.reader import make_reader

    with open(run_mcap, "rb") as f:
        r = make_reader(f)
        meta = {m.name: m.metadata for m in r.iter_metadata()}
        att = {a.name: a.data for a in r.iter_attachments()}
    assert "offboard_vtol.versions" in meta and meta["offboard_vtol.run"]["log_time"] == "vehicle time [ns]"
    assert set(att) == {"paper_sim_b.yaml", "hexa_tilt20.yaml", "paper.yaml"}
    assert att["paper_sim_b.yaml"] == SCEN_B.read_bytes()
    times = [l for topic, _s, l, _p, _o in lt.read_mcap(run_mcap, topics=["/tf"])]
    assert times[0] == 0 and times[-1] == 6_000_000_000 and np.all(np.diff(times) == 10_000_000)


def _published(name):
    p = SCHEMA_DIR / f"{name}.json"
    if not p.exists():
        pytest.skip(f"Foxglove's published schemas are not in {SCHEMA_DIR} (make test fetches them with npm)")
    return json.loads(p.read_text())


def test_foxglove_topics_validate_against_published_schemas(run_mcap):
    import jsonschema

    validators = {
        n: jsonschema.Draft7Validator(_published(n.split(".")[1]))
        for n in ("foxglove.FrameTransform", "foxglove.PoseInFrame", "foxglove.PosesInFrame", "foxglove.SceneUpdate")
    }
    seen = set()
    for topic, schema, _l, _p, obj in lt.read_mcap(run_mcap):
        if schema in validators:
            errors = list(validators[schema].iter_errors(obj))
            assert not errors, (topic, errors[0].message)
            seen.add(schema)
    assert seen == set(validators)


def _validate_embedded(path) -> dict:
    """Validate every message of an MCAP file against the schema its channel carries; counts by schema."""
    import jsonschema
    from mcap.reader import make_reader

    validators, counts = {}, {}
    with open(path, "rb") as f:
        for schema, _channel, m in make_reader(f).iter_messages():
            v = validators.get(schema.id)
            if v is None:
                v = validators[schema.id] = jsonschema.Draft7Validator(json.loads(schema.data))
            errors = list(v.iter_errors(json.loads(m.data)))
            assert not errors, (schema.name, errors[0].message)
            counts[schema.name] = counts.get(schema.name, 0) + 1
    return counts


def test_every_message_validates_against_its_embedded_schema(run_mcap, tmp_path):
    counts = _validate_embedded(run_mcap)
    assert set(counts) == {
        "foxglove.FrameTransform",
        "foxglove.PoseInFrame",
        "foxglove.PosesInFrame",
        "foxglove.SceneUpdate",
        "offboard_vtol.ControlInternals",
    }
    assert counts["offboard_vtol.ControlInternals"] == 601 and counts["foxglove.PoseInFrame"] == 2 * 601
    # also a tlog converted to MCAP: one /mavlink/<TYPE> schema per type, plus the derived poses
    src = tmp_path / "x.tlog"
    msgs = sample_messages(5)
    write_project_tlog(src, msgs)
    lt.tlog2mcap(src, tmp_path / "x.mcap")
    counts = _validate_embedded(tmp_path / "x.mcap")
    assert sum(v for k, v in counts.items() if k.startswith("mavlink.")) == len(msgs)
    assert counts["foxglove.PoseInFrame"] == 4


def build_ulog(path, n=20):
    """A minimal ULog from the format spec: header, flag bits, two formats, subscriptions, data."""

    def msg(t, payload):
        return struct.pack("<HB", len(payload), ord(t)) + payload

    out = bytearray(b"ULog\x01\x12\x35" + bytes([1]) + struct.pack("<Q", 1000))
    out += msg("B", bytes(8) + bytes(8) + struct.pack("<QQQ", 0, 0, 0))
    fmt_lp = b"vehicle_local_position:uint64_t timestamp;float x;float y;float z;float vx;float vy;float vz;"
    fmt_att = b"vehicle_attitude:uint64_t timestamp;float[4] q;"
    out += msg("F", fmt_lp) + msg("F", fmt_att)
    out += msg("A", struct.pack("<BH", 0, 0) + b"vehicle_local_position")
    out += msg("A", struct.pack("<BH", 0, 1) + b"vehicle_attitude")
    for k in range(n):
        t = 1000 + k * 10000
        out += msg("D", struct.pack("<HQffffff", 0, t, 1.0 * k, 2.0, -3.0, 0.5, 0.0, -0.1))
        out += msg("D", struct.pack("<HQ4f", 1, t, math.sqrt(0.5), 0.0, 0.0, math.sqrt(0.5)))
    Path(path).write_bytes(bytes(out))


def test_ulog2mcap_from_a_ulog_built_from_the_spec(tmp_path):
    src = tmp_path / "tiny.ulg"
    build_ulog(src)
    r = vtol_log("ulog2mcap", src, "-o", tmp_path / "u.mcap")
    assert r.returncode == 0, r.stderr
    poses = [o for t, _s, _l, _p, o in lt.read_mcap(tmp_path / "u.mcap", topics=["/vehicle/pose"])]
    lpos = [o for t, _s, _l, _p, o in lt.read_mcap(tmp_path / "u.mcap", topics=["/px4/local_position_enu"])]
    assert len(poses) == 20 and len(lpos) == 20
    # NED (k, 2, -3) -> ENU (2, k, 3); NED yaw 90 deg (nose east) -> ENU identity
    p = poses[5]["pose"]
    assert (p["position"]["x"], p["position"]["y"], p["position"]["z"]) == pytest.approx((2.0, 5.0, 3.0))
    assert p["orientation"]["w"] == pytest.approx(1.0, abs=1e-6)
    assert lpos[5]["velocity"] == pytest.approx([0.0, 0.5, 0.1])
    r = vtol_log("info", src)
    assert r.returncode == 0 and "vehicle_local_position[0]" in r.stdout and "20" in r.stdout


@pytest.mark.sitl
def test_sigkill_of_a_recorder_leaves_a_readable_mcap(tmp_path):
    path = tmp_path / "live.mcap"
    with simulator(5, TILT, speed=1.0, extra=("--mcap", str(path))) as p:
        m = connect(5)
        time.sleep(3.0)
        t_kill = latest(m, "ATTITUDE").time_boot_ms / 1000.0
        p.kill()  # SIGKILL: no chance to close the file
        p.wait(timeout=10)
        m.close()
    rep = lt.ReadReport(str(path))
    times = [l * 1e-9 for topic, _s, l, _p, _o in lt.read_mcap(path, rep, topics=["/tf"])]
    assert len(times) > 100
    assert times[-1] >= t_kill - 1.0  # at most the last second is lost
    assert not rep.ok and "stopped at byte" in rep.line()


def test_plot_and_info_from_each_kind_of_log(tmp_path, run_mcap):
    r = vtol_log("plot", run_mcap, "-o", tmp_path / "f1", "--theta-m-deg", "10")
    assert r.returncode == 0, r.stderr
    assert len(list((tmp_path / "f1").glob("*.png"))) == 6
    src = tmp_path / "x.tlog"
    write_project_tlog(src, sample_messages(30))
    r = vtol_log("plot", src, "-o", tmp_path / "f2")
    assert r.returncode == 0
    assert "wrote" in r.stdout and "not drawn: trackability: missing signals" in r.stdout
    csvp = run_mcap.parent / "timeseries.csv"
    r = vtol_log("plot", csvp, "-o", tmp_path / "f3")
    assert r.returncode == 0 and len(list((tmp_path / "f3").glob("*.png"))) >= 5
    r = vtol_log("info", run_mcap)
    assert r.returncode == 0 and "/control/internals [offboard_vtol.ControlInternals]" in r.stdout
    assert "100.00 Hz" in r.stdout and "duration 6.000 s" in r.stdout
    r = vtol_log("info", src)
    assert r.returncode == 0 and "SET_ATTITUDE_TARGET" in r.stdout


BAD = {
    "empty": b"",
    "garbage": bytes(range(256)) * 7,
}


@pytest.mark.parametrize(
    "cmd,ext",
    [
        ("tlog2mcap", ".tlog"),
        ("tlog2csv", ".tlog"),
        ("mcap2csv", ".mcap"),
        ("ulog2mcap", ".ulg"),
        ("plot", ".mcap"),
        ("plot", ".tlog"),
        ("info", ".mcap"),
        ("info", ".tlog"),
        ("info", ".ulg"),
        ("plot", ".ulg"),
        ("plot", ".csv"),
    ],
)
@pytest.mark.parametrize("what", ["empty", "garbage", "truncated"])
def test_every_tool_on_empty_garbage_and_truncated_files(tmp_path, run_mcap, cmd, ext, what, capsys):
    """GIVEN an empty, garbage or truncated file WHEN each tool reads it (its main(), in process: 33 cases)
    THEN no exception escapes, a truncated tlog or MCAP is converted as far as it reads (exit 1, the byte),
    and any other failure is a one-line message."""
    p = tmp_path / f"bad{ext}"
    if what == "truncated":
        if ext == ".tlog":
            good = tmp_path / "g.tlog"
            write_project_tlog(good, sample_messages(20))
            data = good.read_bytes()
        elif ext == ".mcap":
            data = run_mcap.read_bytes()
        elif ext == ".ulg":
            build_ulog(tmp_path / "g.ulg")
            data = (tmp_path / "g.ulg").read_bytes()
        else:
            data = (run_mcap.parent / "timeseries.csv").read_bytes()
        p.write_bytes(data[: len(data) // 2 + 3])
    else:
        p.write_bytes(BAD[what])
    from offboard_vtol.cli.log import main

    args = [cmd, p] + (["-o", tmp_path / ("o.mcap" if cmd.endswith("mcap") else "out")] if cmd != "info" else [])
    rc = main([str(a) for a in args])
    out = capsys.readouterr()
    if what == "truncated" and ext in (".tlog", ".mcap"):
        assert rc == 1 and "stopped at byte" in out.err + out.out  # converted what was readable
    else:
        assert rc in (0, 1, 2)
        if rc:
            assert (out.err + out.out).strip()


def test_unreadable_path_and_unknown_extension(tmp_path):
    r = vtol_log("info", tmp_path / "nope.tlog")
    assert r.returncode == 2 and r.stderr.strip() == f"vtol-log: {tmp_path / 'nope.tlog'}: no such file"
    (tmp_path / "a.bin").write_bytes(b"x")
    r = vtol_log("info", tmp_path / "a.bin")
    assert r.returncode == 2 and "unknown log type .bin" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    r = vtol_log("tlog2mcap", tmp_path / "a.bin", "-o", tmp_path / "x.mcap")
    assert r.returncode == 2


def test_read_tlog_streams_with_bounded_memory(tmp_path):
    """Reading a tlog five times larger takes no more memory (streamed, not read whole: the peak
    of Python allocations is flat in the file's size, so a 1 GiB file stays bounded the same way)."""
    import tracemalloc

    from offboard_vtol.link.dialect import mavlink as mav
    from offboard_vtol.logs.tlog import TlogWriter, read_tlog

    m = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    frame = bytes(mav.MAVLink_attitude_message(1, 0.1, 0.2, 0.3, 0, 0, 0).pack(m))
    peaks, sizes = [], []
    for size in (200_000, 1_000_000):
        path = tmp_path / f"{size}.tlog"
        with TlogWriter(path) as w:
            for k in range(size // (8 + len(frame))):
                w.write(frame, 1.7e9 + k * 1e-3)
        sum(1 for _ in read_tlog(path))  # warm: pymavlink's first-decode caches
        tracemalloc.start()
        n = sum(1 for _ in read_tlog(path))
        peaks.append(tracemalloc.get_traced_memory()[1])
        tracemalloc.stop()
        sizes.append(path.stat().st_size)
        assert n == sizes[-1] // (8 + len(frame))
    assert peaks[1] < peaks[0] + 50_000 and peaks[1] < 0.5 * sizes[1], (peaks, sizes)
