"""The paper's figures (Section VI) from a table of time series.

:func:`paper_figures` takes columns by name (the ``timeseries.csv`` names of
``vtol-sim run``) and draws what it can; for each figure it cannot draw it says
which columns are missing. matplotlib is the optional extra ``[plot]``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["FIGURES", "paper_figures"]

# name -> (title, columns needed)
FIGURES = {
    "position_error": ("Position tracking error e_x", ["t", "e_x_x", "e_x_y", "e_x_z"]),
    "attitude": ("Attitude: inclination theta_v (top), yaw psi (bottom)", ["t", "theta_v_deg", "psi_deg"]),
    "trackability": ("Omega_d (top); theta_M, theta_n, theta_c (bottom)", ["t", "theta_n_deg", "theta_c_deg"]),
    "control_force": ("Control force f_c (body)", ["t", "f_c_x", "f_c_y", "f_c_z"]),
    "planner_rates": ("Planner angular velocity omega_p", ["t", "omega_p_x", "omega_p_y", "omega_p_z"]),
    "trajectory_3d": ("Trajectory: vehicle and reference", ["x", "y", "z", "x_d", "y_d", "z_d"]),
}


def paper_figures(cols: dict, out_dir, theta_M_deg: float | None = None, title: str = ""):
    """Draw the paper's figures into ``out_dir``; returns ``(written, skipped)``.

    ``written`` lists the PNG paths, ``skipped`` pairs ``(figure, reason)``.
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
            skipped.append((name, f"missing signals: {', '.join(missing)}"))
            continue
        t = np.asarray(cols.get("t", []), dtype=float)
        if name == "trajectory_3d":
            fig = plt.figure(figsize=(6, 5))
            ax = fig.add_subplot(projection="3d")
            ax.plot(cols["x_d"], cols["y_d"], cols["z_d"], "k--", lw=1, label="reference")
            ax.plot(cols["x"], cols["y"], cols["z"], lw=1.2, label="vehicle")
            ax.set_xlabel("x east [m]")
            ax.set_ylabel("y north [m]")
            ax.set_zlabel("z up [m]")
            ax.legend()
        elif name in ("attitude", "trackability"):
            fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
            if name == "attitude":
                a1.plot(t, cols["theta_v_deg"])
                a1.set_ylabel("theta_v [deg]")
                a2.plot(t, cols["psi_deg"])
                a2.set_ylabel("psi [deg]")
            else:
                if "Omega_d" in cols:
                    a1.plot(t, cols["Omega_d"])
                    a1.set_ylabel("Omega_d [rad/s]")
                else:
                    a1.text(0.5, 0.5, "Omega_d not in the log", ha="center", transform=a1.transAxes)
                if theta_M_deg is not None:
                    a2.axhline(theta_M_deg, color="r", ls="--", lw=1, label="theta_M")
                a2.plot(t, cols["theta_n_deg"], label="theta_n")
                a2.plot(t, cols["theta_c_deg"], label="theta_c")
                a2.set_ylabel("[deg]")
                a2.legend()
            a2.set_xlabel("t [s]")
        else:
            fig, ax = plt.subplots(figsize=(7, 3.5))
            for c, lab in zip(need[1:], ("x", "y", "z")):
                ax.plot(t, cols[c], label=lab)
            ax.set_xlabel("t [s]")
            ax.set_ylabel({"position_error": "[m]", "control_force": "[N]", "planner_rates": "[rad/s]"}[name])
            ax.legend()
            ax.grid(True, alpha=0.3)
        fig.suptitle(f"{title}  {ftitle}".strip(), fontsize=10)
        fig.tight_layout()
        path = out / f"{name}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written, skipped
