"""What a ``vtol-sim hil`` flight did, from its files: the force the plant made against the force the daemon asked.

Both logs are stamped in PX4's time (the HIL clock is PX4's clock in lockstep, and the
daemon stamps its records with the autopilot time of the sample they answer), so they
line up without any offset. :func:`compare` reads the simulator's ground-truth MCAP
(``/hil/state``: the rotors' force in FLU, its cone angle) and the daemon's flight MCAP
(``/control/internals``: ``f_c`` in FLU), and reports over the trajectory:

- the cone angle of the force the plant actually produced (``max_cone_deg``), to compare with
  ``theta_M``;
- the agreement in newtons between the commanded and the produced force, raw and after
  passing the command through the rotors' first-order lag (what a perfect allocation would
  give): median, 95th percentile and maximum of the norm of the difference.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["HilComparison", "compare", "read_ground_truth", "read_commanded_force"]


def _messages(path, topic):
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        for _, _ch, msg in make_reader(f).iter_messages(topics=[topic]):
            yield msg.log_time, json.loads(msg.data)


def read_ground_truth(path) -> dict:
    """``t`` [s, PX4 time], ``force_flu`` [N], ``cone_deg``, ``armed``, ``position_enu`` [m] from ``/hil/state``."""
    rows = [(t * 1e-9, d) for t, d in _messages(path, "/hil/state")]
    return {
        "t": np.array([t for t, _ in rows]),
        "force_flu": np.array([d["force_flu"] for _, d in rows]).reshape(-1, 3),
        "cone_deg": np.array([d["force_cone_deg"] for _, d in rows]),
        "armed": np.array([d["armed"] for _, d in rows], dtype=bool),
        "position_enu": np.array([d["position"] for _, d in rows]).reshape(-1, 3),
    }


def read_commanded_force(path) -> dict:
    """``t`` [s, autopilot time] and ``f_c_flu`` [N] from ``/control/internals``; ``t0``, the autopilot
    time the trajectory started (the stamp of ``/reference/path``, NaN if the flight never got there)."""
    rows = [(t * 1e-9, d) for t, d in _messages(path, "/control/internals")]
    starts = [t * 1e-9 for t, _ in _messages(path, "/reference/path")]
    return {
        "t": np.array([t for t, _ in rows]),
        "f_c_flu": np.array([d["f_c"] for _, d in rows]).reshape(-1, 3),
        "t0": starts[0] if starts else math.nan,
    }


@dataclass(frozen=True)
class HilComparison:
    samples: int
    max_cone_deg: float  # of the produced force, over the trajectory
    raw_median_n: float  # |f_produced - f_c|
    raw_p95_n: float
    raw_max_n: float
    lag_median_n: float  # |f_produced - lag(f_c)|, the rotors' first-order lag applied to f_c
    lag_p95_n: float
    lag_max_n: float

    def line(self) -> str:
        return (
            f"produced force: cone <= {self.max_cone_deg:.3f} deg; |f - f_c| median {self.raw_median_n:.3f} N, "
            f"p95 {self.raw_p95_n:.3f} N, max {self.raw_max_n:.3f} N; after the rotor lag median "
            f"{self.lag_median_n:.3f} N, p95 {self.lag_p95_n:.3f} N, max {self.lag_max_n:.3f} N "
            f"({self.samples} samples)"
        )


def compare(ground_truth_mcap, flight_mcap, trajectory_s: float, rotor_tau: float) -> HilComparison:
    """Compare over the trajectory phase (``trajectory_s`` seconds from its start)."""
    gt = read_ground_truth(Path(ground_truth_mcap))
    cmd = read_commanded_force(Path(flight_mcap))
    if len(cmd["t"]) < 2 or len(gt["t"]) < 2 or not math.isfinite(cmd["t0"]):
        raise ValueError("not enough samples to compare (did the trajectory start?)")
    # the command as the rotors would deliver it: first-order lag, exact for a command held between samples
    lagged = np.zeros_like(cmd["f_c_flu"])
    y = cmd["f_c_flu"][0].copy()
    for i in range(len(cmd["t"])):
        if i > 0:
            a = math.exp(-(cmd["t"][i] - cmd["t"][i - 1]) / rotor_tau)
            y = a * y + (1.0 - a) * cmd["f_c_flu"][i - 1]
        lagged[i] = y
    in_traj = (cmd["t"] >= cmd["t0"]) & (cmd["t"] <= cmd["t0"] + trajectory_s)
    idx = np.searchsorted(gt["t"], cmd["t"][in_traj])
    ok = idx < len(gt["t"])
    idx = idx[ok]
    f = gt["force_flu"][idx]
    raw = np.linalg.norm(f - cmd["f_c_flu"][in_traj][ok], axis=1)
    lag = np.linalg.norm(f - lagged[in_traj][ok], axis=1)
    t0, t1 = cmd["t"][in_traj][0], cmd["t"][in_traj][-1]
    window = (gt["t"] >= t0) & (gt["t"] <= t1)
    return HilComparison(
        int(ok.sum()),
        float(gt["cone_deg"][window].max()),
        float(np.median(raw)),
        float(np.percentile(raw, 95)),
        float(raw.max()),
        float(np.median(lag)),
        float(np.percentile(lag, 95)),
        float(lag.max()),
    )
