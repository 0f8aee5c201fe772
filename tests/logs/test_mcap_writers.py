"""The MCAP's two writers (offboard_vtol/logs/mcapfile.py): foxglove-sdk's compiled one, the
default, and the ``mcap`` library's, for a recorder whose messages carry a publish time of their own
(the tlog's conversion). The same calls give the same records, read back by the ``mcap`` library."""

import math

import numpy as np
import pytest
from mcap.reader import make_reader

from offboard_vtol.law.geometry import expm_so3
from offboard_vtol.logs.mcapfile import McapRecorder


def _record(path, publish_times: bool, attachment) -> int:
    rec = McapRecorder(path, source="test", files=[attachment], extra_metadata={"k": 1}, publish_times=publish_times)
    rng = np.random.default_rng(5)
    for k in range(400):
        t_ns = 4_000_000 * k
        rec.vehicle(t_ns, rng.normal(size=3), expm_so3(rng.normal(size=3)))
        if k % 3 == 0:
            rec.write("/odd", "test.Odd", t_ns, {"nan": math.nan, "big": 1e308, "k": k}, schema={"type": "object"})
        if k % 50 == 0:
            rec.force(t_ns, rng.normal(size=3) * 10)
        if k == 200:
            rec.flush_s = 0.0  # a flush in the middle: a chunk ends there
    n = rec.messages
    rec.close()
    rec.close()  # idempotent
    return n


def _read(path):
    with open(path, "rb") as f:
        r = make_reader(f)
        msgs = [(c.topic, c.message_encoding, s.name, s.encoding, s.data, m.log_time, m.publish_time, m.data)
                for s, c, m in r.iter_messages()]  # fmt: skip
        meta = [(m.name, m.metadata) for m in r.iter_metadata()]
        att = [(a.name, a.media_type, a.data) for a in r.iter_attachments()]
    return msgs, meta, att


def test_both_writers_write_the_same_records(tmp_path):
    yaml = tmp_path / "scenario.yaml"
    yaml.write_text("name: x\n")
    n_sdk = _record(tmp_path / "sdk.mcap", False, yaml)
    n_lib = _record(tmp_path / "lib.mcap", True, yaml)
    sdk, lib = _read(tmp_path / "sdk.mcap"), _read(tmp_path / "lib.mcap")
    assert n_sdk == n_lib == len(sdk[0]) == 400 * 2 + 134 + 8
    assert sdk[0] == lib[0]  # topic, encodings, schema, times, bytes: message for message, in order
    assert sdk[1] == lib[1] and [m[0] for m in sdk[1]] == ["offboard_vtol.run", "offboard_vtol.versions"]
    assert sdk[1][0][1]["k"] == "1" and "foxglove-sdk" in sdk[1][1][1]
    assert sdk[2] == lib[2] == [("scenario.yaml", "application/yaml", b"name: x\n")]


def test_a_publish_time_of_its_own_needs_the_library_writer(tmp_path):
    rec = McapRecorder(tmp_path / "a.mcap", source="test")
    rec.write("/a", "test.A", 10, {"x": 1}, publish_time_ns=10, schema={"type": "object"})  # the same: fine
    with pytest.raises(ValueError, match="publish_times=True"):
        rec.write("/a", "test.A", 20, {"x": 2}, publish_time_ns=5, schema={"type": "object"})
    rec.write("/a", "test.A", 30, {"x": 3}, schema={"type": "object"})
    rec.close()
    msgs, _, _ = _read(tmp_path / "a.mcap")
    assert [(m[5], m[6], m[7]) for m in msgs] == [(10, 10, b'{"x":1}'), (30, 30, b'{"x":3}')]
    lib = McapRecorder(tmp_path / "b.mcap", source="test", publish_times=True)
    lib.write("/a", "test.A", 20, {"x": 2}, publish_time_ns=5, schema={"type": "object"})
    lib.close()
    assert [(m[5], m[6]) for m in _read(tmp_path / "b.mcap")[0]] == [(20, 5)]


@pytest.mark.parametrize("publish_times", [False, True])
def test_a_path_that_cannot_be_written_is_the_os_error(tmp_path, publish_times):
    (tmp_path / "dir.mcap").mkdir()
    with pytest.raises(OSError):
        McapRecorder(tmp_path / "dir.mcap", source="test", publish_times=publish_times)
