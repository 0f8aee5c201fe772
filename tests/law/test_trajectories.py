"""trajectories: derivatives up to snap, the paper's circle (docs/law.md), minimum snap."""

import math

import numpy as np
import pytest

from offboard_vtol.law.reference import A_D, J_D, S_D, V_D, X_D
from offboard_vtol.law.trackability import theta_n, windows_above
from offboard_vtol.law.trajectories import Circle, Hover, Lemniscate, MinSnap, phase_jet, smoothstep9
from tests.support.fd import central, rel_err

TRAJS = {
    "hover": Hover((1.0, 2.0, 3.0), yaw_deg=30),
    "circle_product": Circle(),
    "circle_integral": Circle(phase="integral", center=(0, 0, 2), radius=2.0),
    "lemniscate": Lemniscate(),
    "lemniscate_tilted": Lemniscate(size=2.0, roll_deg=5.0, pitch_deg=-3.0, yaw_deg=45.0),
    "minsnap": MinSnap([[0, 0, 1, 0], [2, 1, 1.5, 90], [3, -1, 1, 180], [0, 0, 1, 360]], [3.0, 2.5, 4.0]),
}
SLICES = [X_D, V_D, A_D, J_D, S_D]


@pytest.mark.parametrize("name", TRAJS)
def test_derivatives_up_to_snap(name):
    tr = TRAJS[name]
    buf = np.zeros(33)
    worst = 0.0
    for t in np.linspace(0.05, 30.0, 61):
        s = tr.sample_into(t, buf).copy()
        for k in range(4):
            fd = central(lambda u, k=k: tr.sample_into(u, buf)[SLICES[k]].copy(), t, 1e-3)
            worst = max(worst, rel_err(s[SLICES[k + 1]], fd, 1e-3))
        # heading and desired attitude: psi jet and omega_d = vee(R_d^T R_d_dot)
        fd_psi = central(lambda u: tr.sample_into(u, buf)[15:17].copy(), t, 1e-3)
        worst = max(worst, rel_err(s[16:18], fd_psi, 1e-3))
        R_d = s[18:27].reshape(3, 3)
        Rdot = central(lambda u: tr.sample_into(u, buf)[18:27].reshape(3, 3).copy(), t, 1e-3)
        W = R_d.T @ Rdot
        worst = max(worst, rel_err([W[2, 1], W[0, 2], W[1, 0]], s[27:30], 1e-3))
        fd_w = central(lambda u: tr.sample_into(u, buf)[27:30].copy(), t, 1e-3)
        worst = max(worst, rel_err(s[30:33], fd_w, 1e-3))
    assert worst <= 1e-5


def test_smoothstep9_is_c4_and_its_integral():
    vals = [smoothstep9(x) for x in (0.0, 1.0)]
    assert vals[0][:5] == (0.0,) * 5 and vals[1][:5] == (1.0, 0.0, 0.0, 0.0, 0.0)
    for x in np.linspace(0.01, 0.99, 15):
        S = smoothstep9(x)
        for k in range(4):
            assert abs(central(lambda u, k=k: np.array([smoothstep9(u)[k]]), x, 1e-4)[0] - S[k + 1]) < 1e-6 * max(
                1, abs(S[k + 1])
            )
        assert abs(central(lambda u: np.array([smoothstep9(u)[5]]), x, 1e-4)[0] - S[0]) < 1e-9
    assert abs(smoothstep9(1.0)[5] - 0.5) < 1e-15
    # derivatives 1..4 vanish at both ends: approach from inside
    for x in (1e-7, 1 - 1e-7):
        assert all(abs(v) < 1e-2 for v in smoothstep9(x)[1:5])


def test_paper_circle_starts_at_1_0_0_and_theta_n_window():
    c = Circle()
    s = c.sample(0.0)
    np.testing.assert_allclose(s.x_d, [1.0, 0.0, 0.0], atol=1e-15)
    # phi = Omega_d(t) t: phase as printed
    ph = phase_jet(30.0, 1.0740047, 1.2813876, 13.390116, 14.052452, False)
    assert abs(ph[0] - 1.2813876 * 30.0) < 1e-12
    theta_b = math.asin(math.sin(math.radians(10)) / math.sqrt(1.05))
    w = windows_above(c, theta_b, 40.0)
    assert len(w) == 1 and abs(w[0][0] - 17.0) < 1e-3 and abs(w[0][1] - 26.0) < 1e-3
    th = theta_n(c.sample_many([21.0]))[0]
    assert abs(math.degrees(th) - 21.0) < 1e-3


def test_minsnap_hits_waypoints_and_rests_at_the_ends():
    W = [[0, 0, 1, 0], [2, 1, 1.5, 90], [3, -1, 1, 180], [0, 0, 1, 350]]
    tr = MinSnap(W, [3.0, 2.5, 4.0], t0=1.0)
    for k, t in enumerate(tr.knots):
        s = tr.sample(t)
        np.testing.assert_allclose(s.x_d, W[k][:3], atol=1e-9)
        assert abs(math.degrees(s.psi_d) - W[k][3]) < 1e-7
    for t in (tr.knots[0], tr.knots[-1], 0.0, 100.0):
        s = tr.sample(t)
        for v in (s.v_d, s.a_d, s.j_d, s.s_d):
            assert np.abs(v).max() < 1e-8
    # continuity of derivatives up to snap across each interior knot
    buf = np.zeros(33)
    for t in tr.knots[1:-1]:
        a, b = tr.sample_into(t - 1e-9, buf).copy(), tr.sample_into(t + 1e-9, buf).copy()
        assert np.abs(a[:15] - b[:15]).max() < 1e-5


def test_minsnap_rejects_bad_input():
    with pytest.raises(ValueError, match="durations"):
        MinSnap([[0, 0, 0], [1, 0, 0]], [0.0])
    with pytest.raises(ValueError, match="waypoints"):
        MinSnap([[0, 0]], [])


@pytest.mark.parametrize("d", [0.0, 1e-4, 0.01, 0.05, 0.3, 1.0, 5.0, 50.0])
@pytest.mark.parametrize("speed", [0.5, 1.0, 3.0])
def test_a_transfer_keeps_its_speed_acceleration_jerk_and_snap_limits(d, speed):
    """Every move, however short, within its peak speed and Transfer's acceleration, jerk and snap
    limits (a 5 cm hover retarget at 1 m/s once took 0.12 s: a snap of 10^5 m/s^4 and a yaw
    feed-forward of 100 rad/s in the daemon's hover); the limit that binds is reached."""
    from offboard_vtol.law.trajectories import Transfer

    a = np.array([1.0, -2.0, 3.0])
    b = a + d * np.array([0.6, 0.0, 0.8])
    tr = Transfer(a, b, t0=2.0, speed=speed)
    T = tr.duration - 2.0
    s = tr.sample_many(np.linspace(2.0, tr.duration, 4001))
    peaks = [np.linalg.norm(s[:, sl], axis=1).max() for sl in (V_D, A_D, J_D, S_D)]
    limits = [speed, Transfer.ACC_MAX, Transfer.JERK_MAX, Transfer.SNAP_MAX]
    for k, (p, lim) in enumerate(zip(peaks, limits)):
        assert p <= lim * (1 + 1e-6), (k, p, lim)
    np.testing.assert_allclose(s[-1, X_D], b, atol=1e-12)
    if d > 0:
        assert max(p / lim for p, lim in zip(peaks, limits)) > 0.99  # the binding limit, met
    else:
        assert T == pytest.approx(1e-3)


def test_reference_kernel_by_kind_code_is_each_trajectorys_own_kernel():
    """reference_kernel(code, t, p, out), what the compiled callers use, gives every trajectory's
    samples to the bit, a minimum-snap tilted one and a retargeted transfer too."""
    from offboard_vtol.law.trajectories import KIND_CODES, Transfer, kind_code, reference_kernel

    trajs = dict(TRAJS)
    trajs["minsnap_tilted"] = MinSnap([[0, 0, 1], [1, 1, 2], [2, 0, 1]], [2.0, 3.0], t0=1.0, roll_deg=4, pitch_deg=-2)
    tr = Transfer((0.0, 0.0, 0.0), (1.0, 2.0, 3.0), t0=0.5, yaw_deg=20)
    trajs["transfer"] = tr
    assert sorted(KIND_CODES.values()) == list(range(5))
    for name, traj in trajs.items():
        code = kind_code(traj)
        assert code == KIND_CODES[traj.kernel] and len(traj.args) == 1, name
        for t in np.linspace(-1.0, 12.0, 53):
            a, b = traj.sample_into(t, np.zeros(33)), np.zeros(33)
            reference_kernel(code, t, traj.args[0], b)
            np.testing.assert_array_equal(a, b, err_msg=f"{name} at t={t}")
    tr.retarget(2.0, (-1.0, 0.0, 1.0), speed=0.5)  # the parameter vector is the trajectory's own
    b = np.zeros(33)
    reference_kernel(kind_code(tr), 3.0, tr.args[0], b)
    np.testing.assert_array_equal(tr.sample_into(3.0, np.zeros(33)), b)


def test_minsnap_knots_and_coefficients_are_views_of_its_one_parameter_vector():
    tr = TRAJS["minsnap"]
    (p,) = tr.args
    assert np.shares_memory(tr.knots, p) and np.shares_memory(tr.coeffs, p)
    assert tr.coeffs.shape == (3, 4, MinSnap.DEG + 1) and tr.knots.tolist() == [0.0, 3.0, 5.5, 9.5]
