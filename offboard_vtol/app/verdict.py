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

from ..config.scenario import VerdictLimits

__all__ = ["FlightJudge", "Verdict", "JUDGE_AFTER_S"]

JUDGE_AFTER_S = 5.0  # s into the trajectory: the error is judged from here (as the summary's metric)
GAP_WINDOW = 512  # state samples whose gaps give the nominal period
_MIN_STREAM_S = 1.0  # s of trajectory before the stream's fraction is judged live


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
        self.max_error = 0.0  # m, after JUDGE_AFTER_S
        self.error = math.nan  # m, the latest
        self.processed = 0
        self.missed = 0
        self.max_gap_s = 0.0
        self.t_traj = 0.0
        self._last_us: int | None = None
        self._gaps_us = np.zeros(GAP_WINDOW, dtype=np.int64)  # recent gaps, a ring: the nominal period is their median
        self._gaps_seen = 0  # gaps ever written (the ring holds the last GAP_WINDOW)
        self._changed = False  # the ring's gaps changed since the median was last taken
        self._period_us = 0.0

    # ------------------------------------------------------------------ limits
    @property
    def error_limit_m(self) -> float | None:
        if self.expected is not None:
            return self.limits.error_ratio * self.expected
        return self.limits.max_error_m

    # ------------------------------------------------------------------ feeding
    def step(self, t_us: int, t_traj: float, e_x: float) -> None:
        """One state sample the law ran on during the trajectory."""
        self.processed += 1
        self.t_traj = t_traj
        self.error = float(e_x)
        if t_traj >= JUDGE_AFTER_S and e_x > self.max_error:
            self.max_error = float(e_x)
        if self._last_us is not None:
            gap = t_us - self._last_us
            if gap > 0:
                self.max_gap_s = max(self.max_gap_s, gap * 1e-6)
                ring, i = self._gaps_us, self._gaps_seen % GAP_WINDOW
                if self._gaps_seen < GAP_WINDOW or ring[i] != gap:  # the ring's gaps are others now
                    self._changed = True
                ring[i] = gap
                self._gaps_seen += 1
                # every 16th gap, for ever; a ring whose gaps are those of the last median has that median
                if (self._gaps_seen % 16 == 1 or not self._period_us) and self._changed:
                    self._period_us = float(np.median(ring[: min(self._gaps_seen, GAP_WINDOW)]))
                    self._changed = False
                if self._period_us > 0:
                    self.missed += max(0, int(round(gap / self._period_us)) - 1)
        self._last_us = t_us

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
