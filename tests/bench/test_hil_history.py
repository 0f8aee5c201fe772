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


def test_the_paired_interval_is_the_order_statistics_with_their_binomial_coverage():
    from scipy.stats import binom

    this = [21.3, 19.8, 20.5, 18.2, 17.9, 16.9, 21.3]
    other = [18.4, 17.7, 17.8, 19.6, 18.3, 19.9, 18.3]
    ratios = sorted(a / b for a, b in zip(this, other))
    med, lo, hi, cover = hil.paired_interval(this, other)
    assert med == ratios[3] and (lo, hi) == (ratios[0], ratios[6])  # 7 pairs: only the extremes reach 90 %
    assert cover == 1 - 2 * binom.cdf(0, 7, 0.5) and 0.98 < cover < 0.99
    # 20 pairs: k = 6 is the last with coverage >= 90 % (k = 7: 88.5 %)
    this, other = [1.0 + i / 100 for i in range(20)], [1.0] * 20
    med, lo, hi, cover = hil.paired_interval(this, other)
    assert (lo, hi) == (this[5], this[14]) and 0.9 <= cover == 1 - 2 * binom.cdf(5, 20, 0.5)
    assert 1 - 2 * binom.cdf(6, 20, 0.5) < 0.9
    # a narrower level takes more inner statistics; a wider one the extremes
    assert hil.paired_interval(this, other, level=0.5)[1] > lo and hil.paired_interval(this, other, 0.99999)[1] == 1.0


def test_the_paired_interval_is_kept_in_the_line():
    body = BODY.format(same="yes") + (
        "\nPaired (run i of each, one after the other): median ratio 1.11x, 98 % interval 0.94-1.21x "
        "(order statistics of the 7 ratios): not told apart from 1 at this noise.\n"
    )
    (line,) = hil.earlier_comparisons((MEASURED, body))
    assert line.endswith(
        "ratio 1.21x, all summaries identical; paired 1.11x, 98 % interval 0.94-1.21x, "
        "not told apart from 1 at this noise"
    )


# the hil section's part 1 as it was written before it had a code line and a runs column, then now
SERVE_OLD = """`vtol-sim serve --lockstep` and `offboard-vtol fly`, two processes, median of 3 runs each, alternated:

| both with `--busy-poll-us` | real-time factor over the trajectory | over the flight | wall [s] | latency [us] |
|---|---|---|---|---|
| 0 | 26.2 | 7.9 | 6.8 | 45 |
| 2000 | 31.9 | 8.4 | 6.4 | 36 |

Target 30x: reached. Machine pace: a 10M-iteration pure-Python loop took 0.44 s (0.7 s on a quiet day).

PX4 rows not run again (`PX4_SITL_BIN` not set): as measured ...
"""
SERVE_NEW = """`vtol-sim serve --lockstep` and `offboard-vtol fly`, two processes, median of 3 runs each, alternated:

Code: `adee656 MCAP sample tokens`

| both with `--busy-poll-us` | real-time factor over the trajectory | runs | over the flight | wall [s] | latency [us] |
|---|---|---|---|---|---|
| 0 | 23.8 | 23.1, 23.8, 24.0 | 6.8 | 7.9 | 50 |
| 2000 | 27.8 | 27.0, 27.8, 29.1 | 7.6 | 7.0 | 39 |

Target 30x: not reached in this run. Machine pace: a pure-Python loop took 0.62 and 0.75 s before and after.

Earlier runs of this table (newest first):

- 2026-12-24 07:57 UTC: 31.9x polling, 26.2x in select, reference loop 0.44 s
- older {i}

PX4 rows not run again (`PX4_SITL_BIN` not set): as measured ...
"""


def test_every_run_of_the_serve_table_stays_on_record_newest_first():
    """The part-1 table a new hil section replaces becomes one line (when, both factors, the code, the
    machine's pace), followed by the lines it kept, whatever the factor was; bounded."""
    (old,) = hil.earlier_serve_runs(("Measured 2026-12-24 07:57 UTC on AMD EPYC.", SERVE_OLD))
    assert old == "2026-12-24 07:57 UTC: 31.9x polling, 26.2x in select, reference loop 0.44 s"
    got = hil.earlier_serve_runs(("Measured 2026-12-24 08:13 UTC on AMD EPYC.", SERVE_NEW.format(i=1)))
    assert got == [
        "2026-12-24 08:13 UTC: 27.8x polling, 23.8x in select, code adee656, reference loop 0.62 and 0.75 s",
        old,
        "older 1",
    ]
    many = SERVE_NEW.replace("- older {i}\n", "".join(f"- older {i}\n" for i in range(40)))
    got = hil.earlier_serve_runs(("Measured 2026-12-24 08:13 UTC on AMD EPYC.", many))
    assert len(got) == hil.MAX_EARLIER and got[2:] == [f"older {i}" for i in range(hil.MAX_EARLIER - 2)]
    assert hil.earlier_serve_runs(None) == [] and hil.earlier_serve_runs(("Measured x", "another shape")) == []
