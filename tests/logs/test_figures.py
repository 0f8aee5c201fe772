"""The figures show what a reader needs: the infeasible window shaded, the cone margin, |e_x|,
equal 3-D axes, and say which figures a log cannot give."""

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from offboard_vtol.logs.figures import paper_figures

SHADE = np.array([217, 217, 217]) / 255.0  # the window's grey (0.85)


def cols(n=400):
    t = np.linspace(0.0, 40.0, n)
    th_n = 5.0 + 16.0 * np.exp(-(((t - 21.0) / 4.0) ** 2))
    return {
        "t": t,
        "e_x_x": 0.1 * np.sin(t), "e_x_y": 0.1 * np.cos(t), "e_x_z": 0.01 * t / 40.0,
        "theta_v_deg": np.minimum(th_n, 10.0), "psi_deg": np.zeros(n),
        "theta_n_deg": th_n, "theta_c_deg": np.minimum(th_n, 9.99),
        "f_c_x": np.zeros(n), "f_c_y": np.zeros(n), "f_c_z": np.full(n, 14.7),
        "omega_p_x": np.zeros(n), "omega_p_y": np.zeros(n), "omega_p_z": np.zeros(n),
        "x": np.cos(t), "y": np.sin(t), "z": 2.0 + 0.01 * np.sin(t),
        "x_d": np.cos(t), "y_d": np.sin(t), "z_d": np.full(n, 2.0),
    }  # fmt: skip


def shaded_fraction(png) -> float:
    import matplotlib.image as mpimg

    img = mpimg.imread(png)[..., :3]
    return float(np.mean(np.all(np.abs(img - SHADE) < 0.01, axis=-1)))


def test_the_window_is_shaded_and_the_cone_margin_drawn(tmp_path):
    with_w, skipped = paper_figures(cols(), tmp_path / "w", theta_M_deg=10.0, windows=[[17.0, 26.0]], theta_b_deg=9.757)
    without, _ = paper_figures(cols(), tmp_path / "n", theta_M_deg=10.0)
    names = {p.stem for p in with_w}
    assert {"position_error", "attitude", "trackability", "trajectory_3d"} <= names and not skipped
    for name in ("attitude", "trackability", "position_error"):
        a = shaded_fraction(tmp_path / "w" / f"{name}.png")
        b = shaded_fraction(tmp_path / "n" / f"{name}.png")
        assert a > 0.03 and b < 0.005, (name, a, b)  # the window's 9 of 40 s, shaded; none without it
    # three panels (Omega_d, the angles, the margin) with a cone; two without
    import matplotlib.image as mpimg

    h3 = mpimg.imread(tmp_path / "w" / "trackability.png").shape[0]
    paper_figures(cols(), tmp_path / "a", theta_M_deg=None)
    h2 = mpimg.imread(tmp_path / "a" / "trackability.png").shape[0]
    assert h3 > 1.3 * h2


def test_missing_signals_are_named():
    c = cols()
    del c["theta_n_deg"]
    _, skipped = paper_figures(c, "/tmp/fig-missing", theta_M_deg=10.0)
    assert ("trackability", "missing signals: theta_n_deg") in skipped
