"""Flight records: the time series of a flight and its summary, from any source.

One row per 10 ms (``LOG_DT``) with the columns of :func:`columns`; the summary and
the paper's figures are computed from the rows. The in-process runner
(:mod:`sim_bridge.runner`) and the offboard daemon (:mod:`offboard_vtol.daemon`)
both write their flights through :func:`write_outputs`.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .planner import band_edge
from .trackability import windows_above

__all__ = ["LOG_DT", "columns", "fill_row", "theta_n_of", "theta_v_of", "FlightRecord", "summarize", "write_outputs", "analyze_level"]

LOG_DT = 0.01  # s, one row of timeseries.csv per 10 ms


def columns(n_rotors: int) -> list[str]:
    return (["t", "x", "y", "z", "x_d", "y_d", "z_d", "e_x_x", "e_x_y", "e_x_z", "ex_norm",
             "theta_v_deg", "psi_deg", "theta_n_deg", "theta_c_deg", "Omega_d", "c",
             "f_c_x", "f_c_y", "f_c_z", "tau_c_x", "tau_c_y", "tau_c_z",
             "omega_p_x", "omega_p_y", "omega_p_z", "proj_w"]
            + [f"w_{i + 1}" for i in range(n_rotors)] + [f"clip_{i + 1}" for i in range(n_rotors)])


def theta_n_of(ref, g: float) -> float:
    """``theta_n`` [rad] of a reference buffer: the angle of ``f_ss/m = R_d^T (v_d_dot + g e3)`` from e3 (eq:feed_force)."""
    f = ref[18:27].reshape(3, 3).T @ (ref[6:9] + np.array([0.0, 0.0, g]))
    return math.atan2(math.hypot(f[0], f[1]), f[2])


def theta_v_of(R) -> float:
    """Inclination ``theta_v = angle(b3, e3)`` [rad] of ``R_world_body``."""
    return math.atan2(math.hypot(R[0, 2], R[1, 2]), R[2, 2])


def fill_row(r, t, x, R, ref, o, g, Omega_d, rotor_speeds, clip_mask) -> None:
    """Fill one row of :func:`columns`: the state ``(x, R)`` [world ENU, R_world_body], the
    reference buffer ``ref`` and the controller output ``o`` at time ``t`` [s]."""
    n = len(rotor_speeds)
    r[0] = t
    r[1:4] = x
    r[4:7] = ref[0:3]
    r[7:10] = x - ref[0:3]
    r[10] = math.sqrt(r[7] ** 2 + r[8] ** 2 + r[9] ** 2)
    r[11] = math.degrees(theta_v_of(R))
    r[12] = math.degrees(math.atan2(R[1, 0], R[0, 0]))                          # psi
    r[13] = math.degrees(theta_n_of(ref, g))
    r[14] = math.degrees(o.theta_c)
    r[15] = Omega_d
    r[16] = o.c
    r[17:20] = o.f_c
    r[20:23] = o.tau_c
    r[23:26] = o.omega_p
    r[26] = o.proj_w
    r[27:27 + n] = rotor_speeds
    r[27 + n:27 + 2 * n] = [(clip_mask >> i) & 1 for i in range(n)]


@dataclass
class FlightRecord:
    """A flight: rows of :func:`columns` and the counters the summary reports."""

    status: str                  # completed | diverged | aborted
    reason: str
    t_end: float                 # s, trajectory time reached
    columns: list
    rows: np.ndarray             # (N, len(columns))
    max_theta_c: float           # rad, over every controller step
    steps: int                   # physics steps (in process) or controller steps (daemon)
    controller_steps: int
    clip_steps: int
    clip_count: int
    projection_clamps: int
    wall_s: float
    meta: dict = field(default_factory=dict)   # merged into the summary (plant, rates, e_v_dot, ...)

    def col(self, name: str) -> np.ndarray:
        return self.rows[:, self.columns.index(name)]

    def as_columns(self) -> dict:
        return {c: self.rows[:, i] for i, c in enumerate(self.columns)}


def _interp(t, y, at):
    if len(t) == 0 or at < t[0] or at > t[-1]:
        return None
    return float(np.interp(at, t, y))


def _stat(mask, y, fn):
    return float(fn(y[mask])) if np.any(mask) else None


def analyze_level(sc) -> float:
    """The level of ``theta_n`` above which the scenario's definition fails [rad]."""
    return band_edge(sc.vehicle.theta_M, sc.gains.eps) if sc.vehicle.theta_M > 0 else 1e-9


def summarize(sc, rec: FlightRecord) -> dict:
    """The flight's summary (``summary.json``)."""
    c = rec.as_columns()
    t = c["t"]
    after5 = t >= 5.0
    late = (t >= 30.0) & (t <= 40.0)
    traj = sc.build_trajectory()
    windows = (windows_above(traj, analyze_level(sc), sc.vehicle.mass, max(rec.t_end, 1e-3), sc.g)
               if rec.t_end > 0 else [])
    out = {"scenario": sc.name, "status": rec.status, "reason": rec.reason, "t_end_s": rec.t_end,
           "planner": sc.planner}
    out.update(rec.meta)
    out.update({
        "max_ex_after_5s_m": _stat(after5, c["ex_norm"], np.max),
        "rms_ex_after_5s_m": _stat(after5, c["ex_norm"], lambda a: np.sqrt(np.mean(a ** 2))),
        "theta_v_at_21s_deg": _interp(t, c["theta_v_deg"], 21.0),
        "theta_n_at_21s_deg": _interp(t, c["theta_n_deg"], 21.0),
        "peak_theta_v_after_5s_deg": _stat(after5, c["theta_v_deg"], np.max),
        "max_theta_c_deg": math.degrees(rec.max_theta_c),
        "theta_M_deg": math.degrees(sc.vehicle.theta_M),
        "mean_theta_v_30_40s_deg": _stat(late, c["theta_v_deg"], np.mean),
        "infeasible_windows_s": windows,
        "rotor_clip_steps": rec.clip_steps,
        "rotor_clip_count": rec.clip_count,
        "projection_clamps": rec.projection_clamps,
        "steps": rec.steps,
        "controller_steps": rec.controller_steps,
        "wall_s": rec.wall_s,
        "steps_per_s": rec.steps / rec.wall_s if rec.wall_s > 0 else None,
    })
    return out


def write_outputs(sc, rec: FlightRecord, out_dir, figures: bool = True) -> tuple[dict, list, list]:
    """Write ``timeseries.csv``, ``summary.json`` and ``figures/*.png``; returns
    ``(summary, written paths, skipped figures)``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    csv = out / "timeseries.csv"
    np.savetxt(csv, rec.rows, delimiter=",", header=",".join(rec.columns), comments="", fmt="%.9g")
    written.append(csv)
    summary = summarize(sc, rec)
    skipped = []
    if figures:
        from .figures import paper_figures

        figs, skipped = paper_figures(rec.as_columns(), out / "figures",
                                      theta_M_deg=math.degrees(sc.vehicle.theta_M) if sc.vehicle.theta_M > 0 else None,
                                      title=sc.name)
        written.extend(figs)
        summary["figures_skipped"] = [f"{a}: {b}" for a, b in skipped]
    js = out / "summary.json"
    js.write_text(json.dumps(summary, indent=2) + "\n")
    written.append(js)
    return summary, written, skipped
