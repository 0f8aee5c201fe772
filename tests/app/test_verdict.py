"""The flight judges itself (app/verdict.py, fly.verdict): the judge on synthetic streams, then the
daemon's own flights in lockstep: nominal (completed), 50 ms each way against the prediction
(degraded, exit 6, reasons), and --abort-on-degraded (Hold in flight)."""

import dataclasses

import pytest

from offboard_vtol.app.options import FlyOptions
from offboard_vtol.app.status import ExitStatus
from offboard_vtol.app.verdict import JUDGE_AFTER_S, FlightJudge
from offboard_vtol.config import ConfigError, load_scenario
from offboard_vtol.config.scenario import VerdictLimits
from sim_bridge.lockstep import Lockstep, fly
from sim_bridge.settings import sim_settings
from tests.conftest import CONFIGS, scenario_copy

SCEN = CONFIGS / "scenarios" / "tracking_sim_b.yaml"


def _feed(j, n, period_us=4000, drop_every=0, e=0.01, t0_us=1_000_000):
    t_us, k = t0_us, 0
    for i in range(n):
        t_us += period_us
        if drop_every and i % drop_every == 0:
            continue  # a sample that never reached the law
        j.step(t_us, (t_us - t0_us) * 1e-6, e)
        k += 1
    return k


def test_the_stream_fraction_is_counted_from_the_gaps_at_any_rate():
    for period in (2000, 4000, 10000):  # 500, 250, 100 Hz: the nominal period is the stream's own
        j = FlightJudge(VerdictLimits())
        _feed(j, 2000, period)
        assert j.processed_fraction == 1.0 and j.missed == 0
        j = FlightJudge(VerdictLimits())
        got = _feed(j, 2000, period, drop_every=5)  # one in five lost
        assert j.processed == got and j.processed_fraction == pytest.approx(0.8, abs=0.01)
        v = j.verdict()
        assert not v.ok and "state stream processed" in v.reasons[0]


def test_the_nominal_period_follows_the_stream_after_the_first_512_gaps():
    # 4 s at 500 Hz, then the stream halves its rate for good: the samples not sent at 500 Hz count as
    # missed only until the recent gaps' median is the new period, not for the rest of the flight
    j = FlightJudge(VerdictLimits())
    _feed(j, 2000, 2000)
    assert j.missed == 0
    t0 = j._last_us
    _feed(j, 1000, 4000, t0_us=t0)
    missed = j.missed
    assert 0 < missed <= 300  # the median turns after about 256 of the 512 recent gaps
    _feed(j, 1000, 4000, t0_us=j._last_us)
    assert j.missed == missed


def test_the_median_is_taken_again_only_when_the_gaps_changed_and_counts_as_every_16th_did():
    """The nominal period is the median of the last 512 gaps taken every 16th gap; the judge skips
    that median when the ring holds the gaps of the last one (a steady stream): the same period
    and the same missed count at every step as the median taken every 16th gap, for ever, over
    streams that are steady, jittered, dropping samples and changing rate."""
    import numpy as np

    from offboard_vtol.app.verdict import GAP_WINDOW

    rng = np.random.default_rng(5)
    gaps = np.concatenate([
        np.full(700, 4000), rng.choice([4000, 8000], 900, p=[0.9, 0.1]), np.full(600, 2000),
        4000 + rng.integers(-30, 31, 800), np.full(1200, 4000), rng.choice([4000, 12000], 400),
    ])  # fmt: skip
    j = FlightJudge(VerdictLimits())
    ring, seen, period, missed, t_us = np.zeros(GAP_WINDOW, np.int64), 0, 0.0, 0, 1_000_000
    j.step(t_us, 0.0, 0.01)
    medians = 0
    for k, gap in enumerate(gaps):
        t_us += int(gap)
        j.step(t_us, k * 4e-3, 0.01)
        ring[seen % GAP_WINDOW] = gap  # the median of every 16th gap, as it always was
        seen += 1
        if seen % 16 == 1 or not period:
            period = float(np.median(ring[: min(seen, GAP_WINDOW)]))
            medians += 1
        missed += max(0, int(round(gap / period)) - 1)
        assert (j._period_us, j.missed) == (period, missed), k
    assert missed > 100 and medians > 250


def test_error_is_judged_after_5_s_against_the_bound_or_the_prediction():
    j = FlightJudge(VerdictLimits(max_error_m=0.5))
    j.step(1000, 1.0, 3.0)  # a large error before 5 s: not judged (the settling of the summary's metric)
    j.step(5000, JUDGE_AFTER_S, 0.4)
    assert j.verdict().ok and j.max_error == 0.4
    j = FlightJudge(VerdictLimits(max_error_m=0.5), expected_max_error_m=0.1)  # 2 x 0.1 = 0.2 m
    j.step(5000, JUDGE_AFTER_S, 0.3)
    v = j.verdict()
    assert not v.ok and "2 x the expected 0.1 m" in v.reasons[0] and v.measured["error_limit_m"] == pytest.approx(0.2)
    assert j.breach() is not None


def test_gaps_latency_and_nulls():
    j = FlightJudge(VerdictLimits(max_setpoint_gap_s=0.05))
    j.step(0, 0.0, 0.0)
    j.step(200_000, 0.2, 0.0)  # 200 ms without a setpoint
    assert any("setpoint gap 200 ms" in r for r in j.verdict().reasons)
    j = FlightJudge(VerdictLimits(max_latency_p99_ms=5.0))
    assert "cycle latency p99 10.0 ms" in j.verdict([10_000.0] * 100).reasons[0]
    assert FlightJudge(VerdictLimits(max_latency_p99_ms=5.0), judge_latency=False).verdict([10_000.0] * 100).ok
    off = VerdictLimits(max_error_m=None, min_processed=None, max_setpoint_gap_s=None, max_latency_p99_ms=None)
    j = FlightJudge(off)
    _feed(j, 100, drop_every=2, e=100.0)
    assert j.verdict([1e9]).ok


def _with_verdict(tmp_path, line):
    return scenario_copy(tmp_path, SCEN, "fly:", f"fly:\n  verdict:\n    {line}\n ")


def test_the_verdict_section_is_validated(tmp_path):
    for bad, key in (
        ("min_processed: 1.5", "fly.verdict.min_processed"),
        ("error_ratio: 0.5", "fly.verdict.error_ratio"),
        ("max_errr_m: 1", "fly.verdict.max_errr_m"),
        ("max_error_m: -1", "fly.verdict.max_error_m"),
    ):
        p = _with_verdict(tmp_path, bad)
        with pytest.raises(ConfigError) as e:
            load_scenario(p)
        assert key in str(e.value) and str(p) in str(e.value)
    assert load_scenario(_with_verdict(tmp_path, "max_error_m: null")).fly.verdict.max_error_m is None
    assert load_scenario(SCEN).fly.verdict == VerdictLimits()


def _fly(sc, delay=0.0, duration=12.0, **opts):
    h = Lockstep(sc.vehicle, settings=sim_settings(sc), link_delay_s=delay)
    return fly(sc, h, FlyOptions(connect="lockstep", telemetry_timeout=2.0, duration=duration, **opts))


def test_a_nominal_flight_completes_and_a_delayed_one_is_degraded_against_its_prediction():
    """GIVEN tracking_sim_b flown in lockstep WHEN undelayed THEN completed with a verdict that holds;
    WHEN 50 ms each way, judged against the undelayed flight's max error THEN it ends degraded
    (exit 6) with the error named, though without the prediction its 1 m bound would pass it."""
    sc = load_scenario(SCEN)
    r0 = _fly(sc, duration=None)  # the scenario's 40 s: the delay's cost grows over the circle
    assert r0.status is ExitStatus.OK and r0.summary["status"] == "completed", r0.output[-1500:]
    v0 = r0.summary["verdict"]
    assert v0["ok"] and v0["measured"]["processed_fraction"] == 1.0 and v0["measured"]["latency_judged"] is False
    expected = r0.summary["max_ex_after_5s_m"]
    # the same metric as the summary's (the summary's is computed from the logged rows)
    assert v0["measured"]["max_error_after_5s_m"] == pytest.approx(expected, rel=1e-4)
    rd = _fly(sc, 0.05, duration=None, expected_max_error_m=expected)
    assert rd.status is ExitStatus.DEGRADED and rd.summary["status"] == "degraded", rd.output[-1500:]
    assert "max position error" in rd.reason and "2 x the expected" in rd.reason
    assert rd.summary["verdict"]["ok"] is False and rd.summary["verdict"]["reasons"]
    assert "completed outside its limits" in rd.output and "landed and disarmed" in rd.output
    assert rd.summary["max_ex_after_5s_m"] < 1.0  # the absolute bound alone would have passed it
    lines = [ln for ln in rd.output.splitlines() if "trajectory: t = " in ln and "|e_x|" in ln]
    assert len(lines) >= 2 and "stream 100.0 %" in lines[-1]  # the live line, every 5 s


def test_abort_on_degraded_holds_in_flight():
    sc = load_scenario(SCEN)
    tight = dataclasses.replace(sc, fly=dataclasses.replace(sc.fly, verdict=VerdictLimits(max_error_m=1e-4)))
    r = _fly(tight, abort_on_degraded=True)
    assert r.status is ExitStatus.DEGRADED and "--abort-on-degraded: holding" in r.reason, r.output[-1500:]
    assert "commanding hold" in r.output and r.summary["status"] == "aborted"
    assert r.summary["t_end_s"] < 6.0  # it stopped as soon as the error was judged (5 s in)


def test_the_error_of_a_position_and_its_reference_is_the_rows_norm_to_the_bit():
    """``FlightJudge.step_at`` (|e_x| in the compiled step) against ``step`` fed the rows' norm (the
    square root of the plain sum of squares, as the CSV's column) over random positions and
    references of every scale, signed zeros and equal pairs: the same latest and largest error at
    every step."""
    import math

    import numpy as np

    rng = np.random.default_rng(11)
    a, b = FlightJudge(VerdictLimits()), FlightJudge(VerdictLimits())
    t_us = 1_000_000
    for k in range(4000):
        scale = 10.0 ** rng.uniform(-8, 4)
        x = rng.normal(0.0, scale, 3)
        x_d = x + rng.normal(0.0, scale * 10.0 ** rng.uniform(-6, 1), 3) if k % 3 else rng.normal(0.0, scale, 3)
        if k % 97 == 0:
            x_d = x.copy()  # no error at all
        if k % 89 == 0:
            x, x_d = np.array([-0.0, 0.0, -0.0]), np.zeros(3)
        t_us += 4000
        tt = JUDGE_AFTER_S + k * 4e-3
        e = (x - x_d).tolist()
        a.step(t_us, tt, math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]))
        b.step_at(t_us, tt, x, x_d)
        assert (a.error, a.max_error) == (b.error, b.max_error), k
    assert a.processed == b.processed == 4000 and a.max_error > 0.0
