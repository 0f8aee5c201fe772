"""bench/hil.py --against keeps the comparisons it replaces: one line each, newest first, bounded."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))

import hil

BODY = """`vtol-sim serve --lockstep` and `offboard-vtol fly`, Simulation B, alternated, 7 runs each:

| code | commit | real-time factor over the trajectory, median | runs |
|---|---|---|---|
| this checkout | `33986ac vtol-sim: a received attitude setpoint's R_p` | 16.5 | 17.5, 15.6 |
| other | `9ba9426 Review: the simulated autopilot's warm-up` | 13.6 | 14.1, 14.1 |

Ratio: 1.21x. All 14 summaries identical (wall-clock fields aside): {same}. Machine pace: ...
"""
MEASURED = "Measured 2026-12-22 00:11 UTC on AMD EPYC, 2 cores, Python 3.11.7, Linux."


def test_the_replaced_comparison_becomes_one_line_and_its_own_list_follows():
    older = (
        "\n\nEarlier comparisons (newest first):\n\n"
        "- 2026-12-21 21:53 UTC, 7 runs each: a 1 against b 2, ratio 0.50x, all summaries identical\n"
    )
    got = hil.earlier_comparisons((MEASURED, BODY.format(same="yes") + older))
    assert got == [
        "2026-12-22 00:11 UTC, 7 runs each: 33986ac 16.5 against 9ba9426 13.6, ratio 1.21x, all summaries identical",
        "2026-12-21 21:53 UTC, 7 runs each: a 1 against b 2, ratio 0.50x, all summaries identical",
    ]


def test_differing_summaries_are_said_and_the_list_is_bounded():
    older = "\n\nEarlier comparisons (newest first):\n\n" + "".join(f"- entry {i}\n" for i in range(40))
    got = hil.earlier_comparisons((MEASURED, BODY.format(same="NO") + older))
    assert got[0].endswith("summaries NOT identical") and len(got) == hil.MAX_EARLIER
    assert got[1:] == [f"entry {i}" for i in range(hil.MAX_EARLIER - 1)]


def test_nothing_recorded_or_unreadable_keeps_nothing():
    assert hil.earlier_comparisons(None) == []
    assert hil.earlier_comparisons((MEASURED, "a table of another shape")) == []
