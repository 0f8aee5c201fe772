"""The paper's figures (Section VI) from a table of time series.

:func:`paper_figures` takes columns by name (the ``timeseries.csv`` names of
``vtol-sim run``) and draws what it can; for each figure it cannot draw it says
which columns are missing. matplotlib is the optional extra ``[plot]``.

What each figure shows beyond the raw curves: the infeasible windows (``theta_n`` above
``theta_b``, Definition def:track_att_tilt) shaded where they are known; ``theta_M`` and
``theta_b`` as lines, and the cone margin ``theta_M - theta_c`` in a panel of its own (a curve
on the ``theta_M`` line cannot show whether it stays under it); ``|e_x|`` with its components;
the 3-D trajectory with equal axes (3 cm of height must not look like a helix); every y-axis
names its quantity.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["FIGURES", "paper_figures"]

# name -> (title, columns needed)
FIGURES = {
    "position_error": ("Position tracking error e_x and its norm", ["t", "e_x_x", "e_x_y", "e_x_z"]),
    "attitude": ("Attitude: inclination theta_v (top), yaw psi (bottom)", ["t", "theta_v_deg", "psi_deg"]),
    "trackability": ("Omega_d (top); theta_n and theta_c (middle)", ["t", "theta_n_deg", "theta_c_deg"]),
    "control_force": ("Control force f_c (body FLU)", ["t", "f_c_x", "f_c_y", "f_c_z"]),
    "planner_rates": ("Planner angular velocity omega_p (body FLU)", ["t", "omega_p_x", "omega_p_y", "omega_p_z"]),
    "rate_setpoint": ("The autopilot's rate setpoint (body FLU)", ["t", "rate_sp_x", "rate_sp_y", "rate_sp_z"]),
    "estimate_error": (
        "The autopilot's estimate against ground truth",
        ["t", "x", "y", "z", "x_true", "y_true", "z_true"],
    ),
    "trajectory_3d": ("Trajectory: vehicle and reference", ["x", "y", "z", "x_d", "y_d", "z_d"]),
}
_YLABEL = {
    "position_error": "e_x [m]",
    "control_force": "f_c [N]",
    "planner_rates": "omega_p [rad/s]",
    "rate_setpoint": "rate setpoint [rad/s]",
}


def _shade(ax, windows) -> None:
    for i, (a, b) in enumerate(windows or ()):
        ax.axvspan(a, b, color="0.85", zorder=0, label="theta_n > theta_b (infeasible)" if i == 0 else None)


def paper_figures(
    cols: dict,
    out_dir,
    theta_M_deg: float | None = None,
    title: str = "",
    windows=None,
    theta_b_deg: float | None = None,
):
    """Draw the paper's figures into ``out_dir``; returns ``(written, skipped)``.

    ``windows``: the infeasible intervals ``[[t0, t1], ...]`` on the time axis of ``cols["t"]``
    (shaded); ``theta_M_deg``, ``theta_b_deg``: the cone and its band edge (lines, and the cone
    margin panel). ``written`` lists the PNG paths, ``skipped`` pairs ``(figure, reason)``.
    """
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return [], [(name, "matplotlib is not installed (pip install 'offboard-vtol[plot]')") for name in FIGURES]
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written, skipped = [], []
    for name, (ftitle, need) in FIGURES.items():
        missing = [c for c in need if c not in cols or len(cols[c]) == 0]
        if missing:
            if name not in ("rate_setpoint", "estimate_error"):  # only some logs have them: not worth a line
                skipped.append((name, f"missing signals: {', '.join(missing)}"))
            continue
        t = np.asarray(cols.get("t", []), dtype=float)
        if name == "trajectory_3d":
            fig = plt.figure(figsize=(6, 5.5))
            ax = fig.add_subplot(projection="3d")
            ax.plot(cols["x_d"], cols["y_d"], cols["z_d"], "k--", lw=1, label="reference")
            ax.plot(cols["x"], cols["y"], cols["z"], lw=1.2, label="vehicle")
            pts = np.column_stack([np.concatenate([cols[a], cols[f"{a}_d"]]) for a in "xyz"])
            pts = pts[np.all(np.isfinite(pts), axis=1)]
            if len(pts):  # equal axes: one scale for x, y and z
                mid, half = (pts.max(0) + pts.min(0)) / 2, max(float((pts.max(0) - pts.min(0)).max()) / 2, 0.05)
                ax.set_xlim(mid[0] - half, mid[0] + half)
                ax.set_ylim(mid[1] - half, mid[1] + half)
                ax.set_zlim(mid[2] - half, mid[2] + half)
                ax.set_box_aspect((1, 1, 1))
            ax.set_xlabel("x east [m]")
            ax.set_ylabel("y north [m]")
            ax.set_zlabel("z up [m]")
            ax.legend()
        elif name == "attitude":
            fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
            _shade(a1, windows)
            _shade(a2, windows)
            a1.plot(t, cols["theta_v_deg"], label="theta_v")
            a1.set_ylabel("theta_v, inclination [deg]")
            if windows:
                a1.legend(loc="upper right")
            a2.plot(t, cols["psi_deg"])
            a2.set_ylabel("psi, yaw [deg]")
            a2.set_xlabel("t [s]")
        elif name == "trackability":
            margin = theta_M_deg is not None
            fig, axes = plt.subplots(3 if margin else 2, 1, figsize=(7, 7 if margin else 5), sharex=True)
            a1, a2 = axes[0], axes[1]
            for a in axes:
                _shade(a, windows)
            if "Omega_d" in cols:
                a1.plot(t, cols["Omega_d"])
                a1.set_ylabel("Omega_d [rad/s]")
            else:
                a1.text(0.5, 0.5, "Omega_d not in the log", ha="center", transform=a1.transAxes)
            if theta_M_deg is not None:
                a2.axhline(theta_M_deg, color="r", ls="--", lw=1, label="theta_M")
            if theta_b_deg is not None:
                a2.axhline(theta_b_deg, color="m", ls=":", lw=1, label="theta_b")
            a2.plot(t, cols["theta_n_deg"], label="theta_n (nominal tilt)")
            a2.plot(t, cols["theta_c_deg"], label="theta_c (force from body z)")
            a2.set_ylabel("angle [deg]")
            a2.legend(loc="upper right", fontsize=8)
            if margin:
                a3 = axes[2]
                a3.plot(t, theta_M_deg - np.asarray(cols["theta_c_deg"], dtype=float), color="C1")
                a3.axhline(0.0, color="r", ls="--", lw=1)
                a3.set_ylabel("theta_M - theta_c [deg]")
                a3.set_title("cone margin: >= 0 inside the cone", fontsize=8)
                ftitle = "Omega_d (top); theta_n, theta_c against theta_M (middle); the cone margin (bottom)"
            axes[-1].set_xlabel("t [s]")
        elif name == "estimate_error":
            fig, ax = plt.subplots(figsize=(7, 3.5))
            for a in "xyz":
                ax.plot(t, np.asarray(cols[a]) - np.asarray(cols[f"{a}_true"]), label=f"{a} - {a}_true")
            ax.set_xlabel("t [s]")
            ax.set_ylabel("position estimate error [m]")
            ax.legend()
            ax.grid(True, alpha=0.3)
        else:
            fig, ax = plt.subplots(figsize=(7, 3.5))
            _shade(ax, windows)
            for c, lab in zip(need[1:], ("x", "y", "z")):
                ax.plot(t, cols[c], label=lab)
            if name == "position_error":
                n = np.sqrt(sum(np.asarray(cols[c], dtype=float) ** 2 for c in need[1:]))
                ax.plot(t, n, "k", lw=1.4, label="|e_x|")
            ax.set_xlabel("t [s]")
            ax.set_ylabel(_YLABEL[name])
            ax.legend(fontsize=8)
            ax.grid(True, alpha=0.3)
        fig.suptitle(f"{title}  {ftitle}".strip(), fontsize=10)
        fig.tight_layout()
        path = out / f"{name}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written, skipped
