"""The streaming ULog reader (logs/ulogstream.py) against pyulog, on a real PX4 log and on files
built from the format spec: every field equal, nested formats, trailing padding, corruption and
resynchronisation, a file cut mid-message, memory flat in the file's size."""

import math
import struct
import subprocess
import sys
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from pyulog import ULog

from offboard_vtol.logs import read_mcap
from offboard_vtol.logs.ulogstream import SYNC_MAGIC, UlogStats, iter_ulog

REAL = Path(__file__).parent / "data" / "px4-1.15.2-sih-offboard-head.ulg"  # the first 400 kB of a real log


def _by_topic(path, **kw):
    st = UlogStats()
    got: dict = {}
    for r in iter_ulog(path, stats=st, **kw):
        if r.kind == "data":
            got.setdefault(f"{r.topic}[{r.multi_id}]", []).append(r.fields)
    return got, st


def _same_as_pyulog(path):
    ref = {f"{d.name}[{d.multi_id}]": d for d in ULog(str(path)).data_list}
    got, st = _by_topic(path)
    assert set(got) == set(ref)
    for k, d in ref.items():
        rows = got[k]
        assert len(rows) == len(d.data["timestamp"]), k
        for name, arr in d.data.items():
            if "_padding" in name:
                continue  # pyulog keeps a nested format's padding; we drop every padding field
            vals = np.array([r[name] for r in rows]).astype(arr.dtype)
            assert np.array_equal(vals, arr, equal_nan=True), (k, name)
    return got, st


def test_a_real_px4_log_reads_as_pyulog_reads_it_and_its_cut_is_said():
    """PX4 v1.15.2 SITL (SIH) flown by offboard-vtol: 65 topics, every field of every record equal
    to pyulog's; the file was cut inside a message, which is said with the byte."""
    got, st = _same_as_pyulog(REAL)
    assert len(got) >= 60 and sum(len(v) for v in got.values()) > 1000
    assert st.stopped.startswith("the file ends inside a message") and 0 < st.offset < REAL.stat().st_size
    assert st.bad == 0 and st.version == 1
    params = [r for r in iter_ulog(REAL) if r.kind == "param"]
    info = {r.key: r.value for r in iter_ulog(REAL) if r.kind == "info"}
    assert len(params) > 800 and any(k.endswith("sys_name") and v == "PX4" for k, v in info.items())


def _msg(kind, payload):
    return struct.pack("<HB", len(payload), ord(kind)) + payload


def _spec_ulog(n=50, garbage_every=0, nested=True):
    """A ULog with a nested format, an array of nested formats, a char array and trailing padding
    (which PX4 does not log)."""
    out = bytearray(b"ULog\x01\x12\x35" + bytes([1]) + struct.pack("<Q", 7))
    out += _msg("B", bytes(16) + struct.pack("<QQQ", 0, 0, 0))
    out += _msg("I", bytes([len("char[3] sys_name")]) + b"char[3] sys_namePX4")
    out += _msg("P", bytes([len("float MPC_XY_P")]) + b"float MPC_XY_P" + struct.pack("<f", 0.95))
    out += _msg("F", b"pair:float a;int16_t b;uint8_t[2] _padding0;")
    body = b"thing:uint64_t timestamp;pair p;pair[2] ps;char[4] tag;bool ok;uint8_t[3] _padding0;"
    out += _msg("F", body if nested else b"thing:uint64_t timestamp;bool ok;uint8_t[3] _padding0;")
    out += _msg("A", struct.pack("<BH", 0, 5) + b"thing")
    for k in range(n):
        if nested:
            # the format's trailing padding (3 bytes) is never logged: the record ends at the bool
            data = struct.pack("<Qfhxxfhxxfhxx4s?", 1000 * k, 0.5 * k, -k, 1.0, 2, 3.0, 4, b"ab\0\0", k % 2 == 0)
        else:
            data = struct.pack("<Q?", 1000 * k, True)
        out += _msg("D", struct.pack("<H", 5) + data)
        if garbage_every and k % garbage_every == garbage_every - 1:
            out += b"\xff\xfe\x00garbage" + _msg("S", SYNC_MAGIC)
    out += _msg("L", struct.pack("<BQ", 6, 123) + b"landed")
    out += _msg("O", struct.pack("<H", 40))
    return bytes(out)


def test_nested_formats_arrays_chars_and_trailing_padding(tmp_path):
    p = tmp_path / "spec.ulg"
    p.write_bytes(_spec_ulog())
    got, st = _same_as_pyulog(p)
    rows = got["thing[0]"]
    assert len(rows) == 50 and st.bad == 0 and st.dropouts == 1 and not st.stopped
    r = rows[7]
    assert r["p.a"] == 3.5 and r["p.b"] == -7 and r["ps[1].a"] == 3.0 and r["ps[0].b"] == 2
    assert [r[f"tag[{i}]"] for i in range(4)] == [97, 98, 0, 0] and r["ok"] is False  # char[4]: int8, as pyulog
    assert "_padding0" not in r and "p._padding0" not in r
    logs = [x for x in iter_ulog(p) if x.kind == "log"]
    assert logs[0].text == "landed" and logs[0].timestamp == 123
    assert [x.value for x in iter_ulog(p) if x.kind == "param"] == [pytest.approx(0.95)]


def test_garbage_is_counted_and_the_reader_resyncs(tmp_path):
    p = tmp_path / "bad.ulg"
    p.write_bytes(_spec_ulog(n=50, garbage_every=10))
    got, st = _by_topic(p)
    assert st.bad == 5 and not st.stopped
    # each piece of garbage costs at most the records up to the next sync point: here none
    assert len(got["thing[0]"]) == 50


def test_topics_filter_and_not_a_ulog(tmp_path):
    got, _ = _by_topic(REAL, topics=["vehicle_attitude"])
    assert list(got) == ["vehicle_attitude[0]"] and math.isfinite(got["vehicle_attitude[0]"][0]["q[0]"])
    p = tmp_path / "x.ulg"
    p.write_bytes(b"not a ulog at all")
    st = UlogStats()
    assert list(iter_ulog(p, stats=st)) == [] and "not a ULog" in st.stopped


def test_memory_is_flat_in_the_file_size(tmp_path):
    """A ULog ten times larger takes no more memory to read through (the tools stream it)."""
    peaks, sizes = [], []
    for n in (20_000, 200_000):
        p = tmp_path / f"{n}.ulg"
        p.write_bytes(_spec_ulog(n=n, nested=False))
        sizes.append(p.stat().st_size)
        tracemalloc.start()
        count = sum(1 for r in iter_ulog(p) if r.kind == "data")
        peaks.append(tracemalloc.get_traced_memory()[1])
        tracemalloc.stop()
        assert count == n
    assert peaks[1] < peaks[0] + 100_000 and peaks[1] < 0.2 * sizes[1], (peaks, sizes)


def test_vtol_log_converts_and_describes_the_real_log(tmp_path):
    out = tmp_path / "u.mcap"
    r = subprocess.run([sys.executable, "-m", "offboard_vtol.cli.log", "ulog2mcap", str(REAL), "-o", str(out)],
                       capture_output=True, text=True, timeout=120)  # fmt: skip
    assert r.returncode == 1 and "stopped at byte" in r.stderr + r.stdout  # the cut, said; what came before converted
    rows = list(read_mcap(out))
    topics = {t for t, *_ in rows}
    assert {"/vehicle/pose", "/px4/local_position_enu", "/px4/attitude_setpoint"} <= topics
    # SIH logs carry the simulator's truth; thrust and torque setpoints; every actuator_outputs instance
    assert {"/px4/groundtruth/pose", "/px4/groundtruth/local_position_enu", "/px4/thrust_setpoint",
            "/px4/torque_setpoint", "/px4/actuator_outputs"} <= topics  # fmt: skip
    ref = {f"{d.name}[{d.multi_id}]": d for d in ULog(str(REAL)).data_list}
    n = {t: sum(1 for r in rows if r[0] == t) for t in topics}
    assert n["/px4/thrust_setpoint"] == len(ref["vehicle_thrust_setpoint[0]"].data["timestamp"])
    g = ref["vehicle_local_position_groundtruth[0]"].data
    assert n["/px4/groundtruth/local_position_enu"] == len(g["timestamp"])
    thrust = [o for t, _s, _l, _p, o in rows if t == "/px4/thrust_setpoint"]
    d = ref["vehicle_thrust_setpoint[0]"].data
    assert thrust[-1]["thrust_flu"][2] == pytest.approx(-float(d["xyz[2]"][-1]), rel=1e-6)  # FRD z down -> FLU z up
    gt = [o for t, _s, _l, _p, o in rows if t == "/px4/groundtruth/local_position_enu"]
    assert gt[-1]["position"] == pytest.approx([float(g["y"][-1]), float(g["x"][-1]), -float(g["z"][-1])], rel=1e-6)
    r = subprocess.run([sys.executable, "-m", "offboard_vtol.cli.log", "info", str(REAL)],
                       capture_output=True, text=True, timeout=120)  # fmt: skip
    assert "vehicle_attitude[0]" in r.stdout and "streams" in r.stdout
