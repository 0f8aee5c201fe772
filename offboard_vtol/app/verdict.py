"""The flight judges itself: limits on tracking, on the state stream and on latency, live and at the end.

:class:`FlightJudge` is fed every state sample the law ran on during the trajectory
(:meth:`FlightJudge.step`: the autopilot's stamp, the trajectory time, ``|e_x|``) and the cycle
latencies; it keeps

- the largest ``|e_x|`` from 5 s into the trajectory (the summary's ``max_ex_after_5s_m``),
  judged against ``error_ratio`` x the expected maximum when one is known, else ``max_error_m``;
- the fraction of the state stream processed: the samples the law ran on over those the stream
  carried, the missed ones counted from the gaps between stamps (a gap of ``k`` nominal periods
  hides ``k - 1`` samples; the nominal period is the median of the gaps seen), so it holds for
  whatever rate the autopilot really streams at;
- the largest gap between two setpoints in autopilot time (each processed sample is answered
  with one);
- the cycle latency's 99th percentile (wall clock; not judged where the clock is simulated).

:meth:`FlightJudge.breach` says, during the flight, the first limit already broken (what
``--abort-on-degraded`` acts on); :meth:`FlightJudge.verdict` the final word. Pure: no I/O, no clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from ..config.scenario import VerdictLimits
from ..law.jit import JIT

__all__ = ["FlightJudge", "Verdict", "JUDGE_AFTER_S", "warm_up"]

JUDGE_AFTER_S = 5.0  # s into the trajectory: the error is judged from here (as the summary's metric)
GAP_WINDOW = 512  # state samples whose gaps give the nominal period
_MIN_STREAM_S = 1.0  # s of trajectory before the stream's fraction is judged live

# the judge's numbers, one float64 array (the compiled step's): counts and stamps are integers, held
# exactly (below 2**53: 285 years in microseconds); J_LAST_US is NaN before the first sample
(
    J_PROCESSED,  # samples the law ran on
    J_MISSED,  # samples the gaps say the stream carried and the law never saw
    J_MAX_ERROR,  # m, the largest |e_x| from JUDGE_AFTER_S
    J_ERROR,  # m, the latest |e_x|
    J_MAX_GAP_S,  # s, the largest gap between two samples (two setpoints)
    J_T_TRAJ,  # s, the trajectory time of the latest sample
    J_LAST_US,  # us, the autopilot stamp of the latest sample
    J_SEEN,  # gaps ever written into the ring (it holds the last GAP_WINDOW)
    J_CHANGED,  # 1: the ring's gaps changed since the median was last taken
    J_PERIOD_US,  # us, the nominal period: the median of the ring's gaps (0 before the first)
    J_SIZE,
) = range(11)


@njit(**JIT)
def _step(st, ring, t_us, t_traj, e_x):
    """:meth:`FlightJudge.step` on the judge's numbers ``st`` (``J_*``) and its ring of gaps ``ring``
    (int64, ``GAP_WINDOW``): a sample of autopilot stamp ``t_us`` [us] at trajectory time ``t_traj``
    [s] with ``|e_x|`` = ``e_x`` [m]."""
    st[J_PROCESSED] += 1.0
    st[J_T_TRAJ] = t_traj
    st[J_ERROR] = e_x
    if t_traj >= JUDGE_AFTER_S and e_x > st[J_MAX_ERROR]:
        st[J_MAX_ERROR] = e_x
    if not math.isnan(st[J_LAST_US]):
        gap = t_us - np.int64(st[J_LAST_US])
        if gap > 0:
            gap_s = gap * 1e-6
            if gap_s > st[J_MAX_GAP_S]:
                st[J_MAX_GAP_S] = gap_s
            seen = np.int64(st[J_SEEN])
            i = seen % GAP_WINDOW
            if seen < GAP_WINDOW or ring[i] != gap:  # the ring's gaps are others now
                st[J_CHANGED] = 1.0
            ring[i] = gap
            seen += 1
            st[J_SEEN] = seen
            # every 16th gap, for ever; a ring whose gaps are those of the last median has that median
            if (seen % 16 == 1 or st[J_PERIOD_US] == 0.0) and st[J_CHANGED] != 0.0:
                st[J_PERIOD_US] = np.median(ring[: min(seen, GAP_WINDOW)])
                st[J_CHANGED] = 0.0
            period = st[J_PERIOD_US]
            if period > 0.0:
                k = np.rint(gap / period)  # round half to even, as Python's round
                if k > 1.0:  # a gap of k nominal periods hides k - 1 samples
                    st[J_MISSED] += k - 1.0
    st[J_LAST_US] = t_us


@njit(**JIT)
def _step_at(st, ring, t_us, t_traj, x, x_d):
    """:func:`_step` with ``|e_x|`` of the position ``x`` and the reference's ``x_d`` (ENU, m): the
    square root of the plain sum of the squares, as the CSV rows' ``|e_x|`` column is computed
    (``record._fill_numbers``)."""
    e0, e1, e2 = x[0] - x_d[0], x[1] - x_d[1], x[2] - x_d[2]
    _step(st, ring, t_us, t_traj, math.sqrt(e0 * e0 + e1 * e1 + e2 * e2))


def warm_up() -> None:
    """Compile the judge's step now (the daemon's first sample in flight would wait for it)."""
    j = FlightJudge(VerdictLimits())
    j.step_at(0, 0.0, np.zeros(3), np.zeros(3))


def _number(i: int, cast):
    """A read-only attribute of :class:`FlightJudge`: its number ``J_*`` = ``i``, as ``cast`` makes it."""
    return property(lambda self: cast(self._st[i]))


@dataclass
class Verdict:
    ok: bool
    reasons: list[str] = field(default_factory=list)
    measured: dict = field(default_factory=dict)
    limits: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        return {"ok": self.ok, "reasons": self.reasons, "measured": self.measured, "limits": self.limits}


class FlightJudge:
    def __init__(self, limits: VerdictLimits, expected_max_error_m: float | None = None, judge_latency: bool = True):
        self.limits = limits
        self.expected = expected_max_error_m if expected_max_error_m is not None else limits.expected_max_error_m
        self.judge_latency = judge_latency
        self._st = np.zeros(J_SIZE)  # the compiled step's numbers (J_*)
        self._st[J_LAST_US] = self._st[J_ERROR] = math.nan
        self._gaps_us = np.zeros(GAP_WINDOW, dtype=np.int64)  # recent gaps, a ring: the nominal period is their median

    # the judge's numbers (the J_* offsets' comments), read from the compiled step's array
    processed = _number(J_PROCESSED, int)
    missed = _number(J_MISSED, int)
    max_error = _number(J_MAX_ERROR, float)  # m, from JUDGE_AFTER_S into the trajectory (0 before)
    error = _number(J_ERROR, float)  # m, the latest (NaN before the first sample)
    max_gap_s = _number(J_MAX_GAP_S, float)
    t_traj = _number(J_T_TRAJ, float)
    _period_us = _number(J_PERIOD_US, float)

    @property
    def _last_us(self) -> int | None:
        t = self._st[J_LAST_US]
        return None if math.isnan(t) else int(t)

    # ------------------------------------------------------------------ limits
    @property
    def error_limit_m(self) -> float | None:
        if self.expected is not None:
            return self.limits.error_ratio * self.expected
        return self.limits.max_error_m

    # ------------------------------------------------------------------ feeding
    def step(self, t_us: int, t_traj: float, e_x: float) -> None:
        """One state sample the law ran on during the trajectory: its autopilot stamp [us], its
        trajectory time [s] and ``|e_x|`` [m] (one compiled call)."""
        _step(self._st, self._gaps_us, int(t_us), float(t_traj), float(e_x))

    def step_at(self, t_us: int, t_traj: float, x, x_d) -> None:
        """:meth:`step` with ``|e_x|`` of the position ``x`` and the reference's ``x_d`` [m, ENU]
        (float64 arrays), computed in the same call."""
        _step_at(self._st, self._gaps_us, int(t_us), float(t_traj), x, x_d)

    @property
    def processed_fraction(self) -> float:
        n = self.processed + self.missed
        return self.processed / n if n else 1.0

    # ------------------------------------------------------------------ judging
    def _reasons(self, latency_p99_ms: float | None, live: bool) -> list[str]:
        L, out = self.limits, []
        lim = self.error_limit_m
        if lim is not None and self.max_error > lim:
            ref = (
                f"{L.error_ratio:g} x the expected {self.expected:.3g} m" if self.expected is not None else "the bound"
            )
            out.append(f"max position error {self.max_error:.3g} m after {JUDGE_AFTER_S:g} s above {lim:.3g} m ({ref})")
        stream_judged = not live or self.t_traj >= _MIN_STREAM_S
        if L.min_processed is not None and stream_judged and self.processed_fraction < L.min_processed:
            out.append(
                f"{100 * self.processed_fraction:.1f} % of the state stream processed "
                f"(at least {100 * L.min_processed:g} %): {self.missed} samples never reached the law"
            )
        if L.max_setpoint_gap_s is not None and self.max_gap_s > L.max_setpoint_gap_s:
            out.append(f"setpoint gap {1e3 * self.max_gap_s:.0f} ms (at most {1e3 * L.max_setpoint_gap_s:.0f} ms)")
        if (
            self.judge_latency
            and L.max_latency_p99_ms is not None
            and latency_p99_ms is not None
            and latency_p99_ms > L.max_latency_p99_ms
        ):
            out.append(f"cycle latency p99 {latency_p99_ms:.1f} ms (at most {L.max_latency_p99_ms:g} ms)")
        return out

    def breach(self, latency_p99_ms: float | None = None) -> str | None:
        """The limits already broken during the flight, in one line, or None."""
        r = self._reasons(latency_p99_ms, live=True)
        return "; ".join(r) if r else None

    def verdict(self, latency_us=()) -> Verdict:
        lat = np.asarray(latency_us, dtype=float)
        p99 = float(np.percentile(lat, 99)) * 1e-3 if lat.size else None
        reasons = self._reasons(p99, live=False)
        measured = {
            "max_error_after_5s_m": self.max_error if self.t_traj >= JUDGE_AFTER_S else None,
            "error_limit_m": self.error_limit_m,
            "processed_fraction": self.processed_fraction,
            "samples_processed": self.processed,
            "samples_missed": self.missed,
            "max_setpoint_gap_s": self.max_gap_s,
            "latency_p99_ms": p99,
            "latency_judged": self.judge_latency,
        }
        return Verdict(not reasons, reasons, measured, self.limits.describe() | {"expected_max_error_m": self.expected})

    def progress_text(self, latency_p99_ms: float | None) -> str:
        """The live line: where the trajectory is, the error now and at worst, latency, the stream."""
        lat = f", latency p99 {latency_p99_ms:.1f} ms" if latency_p99_ms is not None else ""
        return (
            f"t = {self.t_traj:5.1f} s: |e_x| {self.error:.3f} m (max {self.max_error:.3f} after {JUDGE_AFTER_S:g} s)"
            f"{lat}, stream {100 * self.processed_fraction:.1f} %"
        )
