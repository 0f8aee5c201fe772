"""bench/period.py: its stamps find their places in the code, and its handover times are what it says."""

import math
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))

import period


@pytest.mark.parametrize("stamps", [period.STAMPS, period.STAMPS + period.FINE_STAMPS], ids=["stamps", "fine"])
def test_every_stamp_finds_exactly_one_line_of_its_file(tmp_path, stamps):
    period.instrumented_copy(tmp_path, stamps)  # raises SystemExit naming the stamp that is lost
    for rel in {rel for rel, *_ in stamps}:
        text = (tmp_path / rel).read_text()
        labels = [label for r, _t, label, _w in stamps if r == rel]
        assert sum(text.count(f"_period_stamp({label!r})") for label in labels) == len(labels)
        compile(text, rel, "exec")  # still Python


def test_a_stamp_that_lost_its_line_stops_the_copy(tmp_path):
    with pytest.raises(SystemExit, match="no_such_line"):
        period.instrumented_copy(tmp_path, [("offboard_vtol/link/udp.py", "no_such_line()", "x", "after")])


def _ev(*pairs):
    return [(int(t * 1000), label) for t, label in pairs]  # us -> ns


def test_the_handover_is_from_the_last_send_to_the_read():
    ev = _ev(
        (0, "simulator: sent"),  # another message of the step
        (10, "simulator: sent"),  # the sample, last
        (15, "daemon: datagram read"),  # 5 us
        (20, "daemon: datagram read"),  # a second read of the same: not counted
        (100, "simulator: sent"),
        (160, "daemon: datagram read"),  # 60 us: the daemon was busy
        (200, "simulator: sent"),
        (207, "daemon: datagram read"),  # 7 us
    )
    mean, median = period.handover_us(ev)
    assert mean == pytest.approx(24.0) and median == pytest.approx(7.0)


def test_no_handover_is_nan():
    assert all(math.isnan(v) for v in period.handover_us(_ev((0, "daemon: datagram read"))))
