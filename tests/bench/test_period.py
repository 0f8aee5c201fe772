"""bench/period.py: its stamps find their places in the code, and its lateness sums what it says."""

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


def test_late_counts_the_sample_that_came_while_the_daemon_was_logging():
    ev = _ev(
        (0, "daemon: logging"),
        (10, "daemon: reading"),  # ready before the sample: no wait
        (50, "simulator: sent"),
        (60, "daemon: logging"),
        (100, "simulator: sent"),  # the sample came while the daemon logged ...
        (130, "daemon: reading"),  # ... and waited 30 us
        (140, "daemon: reading"),  # another read of the same cycle: not counted again
    )
    late, share = period.late_us(ev, periods=2)
    assert late == pytest.approx(15.0) and share == pytest.approx(0.5)


def test_late_is_zero_when_the_daemon_is_always_ready():
    ev = _ev((0, "daemon: logging"), (5, "daemon: reading"), (50, "simulator: sent"), (60, "daemon: datagram read"))
    assert period.late_us(ev, periods=1) == (0.0, 0.0)
