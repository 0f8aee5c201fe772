"""In-process scenario runs: :class:`offboard_vtol.Controller` over the plant.

The controller runs at its own rate with a zero-order hold; the plant steps with
RK4 at the physics rate. The vehicle starts hovering at the trajectory's start
(the paper's initial condition). A run that diverges (non-finite state,
attitude past 90 deg, invalid controller output) stops with the time and the
reason, and keeps what it has.
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from offboard_vtol import Controller
from offboard_vtol.trackability import windows_above, analyze

from .settings import SimSettings, sim_settings
from .vehicle import Hexacopter

__all__ = ["RunResult", "run_scenario", "write_outputs", "summarize", "COLUMNS"]

LOG_DT = 0.01  # s, one row of timeseries.csv per 10 ms


def columns(n_rotors: int) -> list[str]:
    return (["t", "x", "y", "z", "x_d", "y_d", "z_d", "e_x_x", "e_x_y", "e_x_z", "ex_norm",
             "theta_v_deg", "psi_deg", "theta_n_deg", "theta_c_deg", "Omega_d", "c",
             "f_c_x", "f_c_y", "f_c_z", "tau_c_x", "tau_c_y", "tau_c_z",
             "omega_p_x", "omega_p_y", "omega_p_z", "proj_w"]
            + [f"w_{i + 1}" for i in range(n_rotors)] + [f"clip_{i + 1}" for i in range(n_rotors)])


COLUMNS = columns(6)


@dataclass
class RunResult:
    status: str                  # completed | diverged
    reason: str
    t_end: float                 # s
    columns: list
    rows: np.ndarray             # (N, len(columns))
    max_theta_c: float           # rad, over every controller step
    physics_steps: int
    controller_steps: int
    clip_steps: int
    clip_count: int
    projection_clamps: int
    wall_s: float
    settings: SimSettings
    e_v_dot: str
    extra: dict = field(default_factory=dict)

    def col(self, name: str) -> np.ndarray:
        return self.rows[:, self.columns.index(name)]

    def as_columns(self) -> dict:
        return {c: self.rows[:, i] for i, c in enumerate(self.columns)}


def run_scenario(sc, settings: SimSettings | None = None, duration: float | None = None,
                 progress: bool = False) -> RunResult:
    """Fly the scenario ``sc`` in process; see the module docstring."""
    st = settings or sim_settings(sc)
    T = sc.duration if duration is None else float(duration)
    ctrl = Controller(sc.vehicle, sc.gains, sc.build_trajectory(), planner=sc.planner, g=sc.g,
                      e_v_dot=st.e_v_dot or sc.e_v_dot)
    measured_acc = ctrl.e_v_dot_source == "measured"
    veh = Hexacopter(sc.vehicle, st, g=sc.g)
    ref0 = ctrl.trajectory.sample(0.0)
    veh.reset(ref0.x_d, ref0.psi_d)
    dt_c = 1.0 / st.controller_rate_hz
    dt_p = 1.0 / st.physics_rate_hz
    n_ctrl = int(round(T / dt_c))
    cols = columns(veh.n)
    rows = np.full((int(T / LOG_DT) + 2, len(cols)), np.nan)
    nrow = 0
    next_log = 0.0
    m = sc.vehicle.mass
    has_Omega = hasattr(ctrl.trajectory, "Omega_d")
    max_theta_c = 0.0
    status, reason = "completed", ""
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n_ctrl, unit="step", desc=sc.name, leave=False, mininterval=0.5)
    wall0 = time.perf_counter()
    k = 0
    t = 0.0
    for k in range(n_ctrl + 1):
        t = k * dt_c
        x, v, R, w = veh.measured()
        acc = veh.acceleration() if measured_acc else None
        o = ctrl.update(t, x, v, R, w, dt_c, acc)
        if not o.valid:
            status, reason = "diverged", f"controller output invalid at t = {t:.3f} s: {o.reason}"
            break
        mask = veh.command_wrench(o.f_c, o.tau_c)
        if o.theta_c > max_theta_c:
            max_theta_c = o.theta_c
        if t >= next_log - 1e-9 and nrow < rows.shape[0]:
            ref = ctrl.last_reference
            Rt = veh.R
            f_ss = ref[18:27].reshape(3, 3).T @ (ref[6:9] + np.array([0.0, 0.0, sc.g]))
            r = rows[nrow]
            r[0] = t
            r[1:4] = veh.x
            r[4:7] = ref[0:3]
            r[7:10] = veh.x - ref[0:3]
            r[10] = math.sqrt(r[7] ** 2 + r[8] ** 2 + r[9] ** 2)
            r[11] = math.degrees(math.atan2(math.hypot(Rt[0, 2], Rt[1, 2]), Rt[2, 2]))
            r[12] = math.degrees(math.atan2(Rt[1, 0], Rt[0, 0]))
            r[13] = math.degrees(math.atan2(math.hypot(f_ss[0], f_ss[1]), f_ss[2]))
            r[14] = math.degrees(o.theta_c)
            r[15] = float(ctrl.trajectory.Omega_d(t)) if has_Omega else math.nan
            r[16] = o.c
            r[17:20] = o.f_c
            r[20:23] = o.tau_c
            r[23:26] = o.omega_p
            r[26] = o.proj_w
            n = veh.n
            r[27:27 + n] = veh.rotor_speeds
            r[27 + n:27 + 2 * n] = [(mask >> i) & 1 for i in range(n)]
            nrow += 1
            next_log += LOG_DT
        if k == n_ctrl:
            break
        veh.advance(dt_c, dt_p)
        s = veh.s
        if not np.all(np.isfinite(s)):
            status, reason = "diverged", f"non-finite state at t = {t + dt_c:.3f} s"
            t += dt_c
            break
        if s[14] < 0.0:   # R[2, 2] = b3 . e3 < 0: attitude past 90 deg
            status, reason = "diverged", f"attitude past 90 deg at t = {t + dt_c:.3f} s"
            t += dt_c
            break
        if bar is not None and k % 500 == 0:
            bar.update(500)
    wall = time.perf_counter() - wall0
    if bar is not None:
        bar.close()
    return RunResult(status=status, reason=reason, t_end=t, columns=cols, rows=rows[:nrow],
                     max_theta_c=max_theta_c, physics_steps=k * st.substeps, controller_steps=k,
                     clip_steps=veh.clip_steps, clip_count=veh.clip_count,
                     projection_clamps=ctrl.projection_clamps, wall_s=wall, settings=st,
                     e_v_dot=ctrl.e_v_dot_source)


def _interp(t, y, at):
    if len(t) == 0 or at < t[0] or at > t[-1]:
        return None
    return float(np.interp(at, t, y))


def _stat(mask, y, fn):
    return float(fn(y[mask])) if np.any(mask) else None


def summarize(sc, res: RunResult) -> dict:
    """The run's summary (``summary.json``)."""
    c = res.as_columns()
    t = c["t"]
    after5 = t >= 5.0
    late = (t >= 30.0) & (t <= 40.0)
    traj = sc.build_trajectory()
    windows = (windows_above(traj, analyze_level(sc), sc.vehicle.mass, max(res.t_end, 1e-3), sc.g)
               if res.t_end > 0 else [])
    return {
        "scenario": sc.name,
        "status": res.status,
        "reason": res.reason,
        "t_end_s": res.t_end,
        "plant": res.settings.plant,
        "planner": sc.planner,
        "e_v_dot": res.e_v_dot,
        "physics_rate_hz": res.settings.physics_rate_hz,
        "controller_rate_hz": res.settings.controller_rate_hz,
        "max_ex_after_5s_m": _stat(after5, c["ex_norm"], np.max),
        "rms_ex_after_5s_m": _stat(after5, c["ex_norm"], lambda a: np.sqrt(np.mean(a ** 2))),
        "theta_v_at_21s_deg": _interp(t, c["theta_v_deg"], 21.0),
        "theta_n_at_21s_deg": _interp(t, c["theta_n_deg"], 21.0),
        "peak_theta_v_after_5s_deg": _stat(after5, c["theta_v_deg"], np.max),
        "max_theta_c_deg": math.degrees(res.max_theta_c),
        "theta_M_deg": math.degrees(sc.vehicle.theta_M),
        "mean_theta_v_30_40s_deg": _stat(late, c["theta_v_deg"], np.mean),
        "infeasible_windows_s": windows,
        "rotor_clip_steps": res.clip_steps,
        "rotor_clip_count": res.clip_count,
        "projection_clamps": res.projection_clamps,
        "steps": res.physics_steps,
        "controller_steps": res.controller_steps,
        "wall_s": res.wall_s,
        "steps_per_s": res.physics_steps / res.wall_s if res.wall_s > 0 else None,
    }


def analyze_level(sc) -> float:
    """The level of ``theta_n`` above which the scenario's definition fails [rad]."""
    from offboard_vtol.planner import band_edge

    return band_edge(sc.vehicle.theta_M, sc.gains.eps) if sc.vehicle.theta_M > 0 else 1e-9


def write_outputs(sc, res: RunResult, out_dir, figures: bool = True) -> tuple[dict, list, list]:
    """Write ``timeseries.csv``, ``summary.json`` and ``figures/*.png``; returns
    ``(summary, written paths, skipped figures)``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    csv = out / "timeseries.csv"
    np.savetxt(csv, res.rows, delimiter=",", header=",".join(res.columns), comments="", fmt="%.9g")
    written.append(csv)
    summary = summarize(sc, res)
    skipped = []
    if figures:
        from offboard_vtol.figures import paper_figures

        figs, skipped = paper_figures(res.as_columns(), out / "figures",
                                      theta_M_deg=math.degrees(sc.vehicle.theta_M) if sc.vehicle.theta_M > 0 else None,
                                      title=sc.name)
        written.extend(figs)
        summary["figures_skipped"] = [f"{a}: {b}" for a, b in skipped]
    js = out / "summary.json"
    js.write_text(json.dumps(summary, indent=2) + "\n")
    written.append(js)
    return summary, written, skipped
