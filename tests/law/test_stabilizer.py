"""stabilizer: the nested saturation beta, its gradient, Hessian and time derivatives."""

import numpy as np
import pytest

from offboard_vtol.law.stabilizer import beta, beta_grad_hess, beta_jet, gain_condition, sat, sat_d1, sat_d2
from tests.support.fd import central, rel_err

PAPER = dict(lambda_1=1.0, lambda_2=9.0, k_1=0.06, k_2=9.0)
ARGS = (PAPER["lambda_1"], PAPER["lambda_2"], PAPER["k_1"], PAPER["k_2"])


def test_saturation_derivatives():
    for s in np.linspace(-4, 4, 33):
        assert abs(central(lambda u: np.array([sat(u)]), s, 1e-3)[0] - sat_d1(s)) < 1e-9
        assert abs(central(lambda u: np.array([sat_d1(u)]), s, 1e-3)[0] - sat_d2(s)) < 1e-9
    assert sat(0.0) == 0.0 and sat_d1(0.0) == 1.0


@pytest.mark.parametrize("ex,ev", [(0.0, 0.0), (0.3, -0.2), (-5.0, 2.0), (20.0, 10.0), (-0.01, 3.0)])
def test_gradient_and_hessian_against_finite_differences(ex, ev):
    g, H = beta_grad_hess(ex, ev, *ARGS)
    h = 1e-4

    def b(x, v):
        return beta(np.array([x, 0.0, 0.0]), np.array([v, 0.0, 0.0]), *ARGS)[0]

    g_fd = [(b(ex + h, ev) - b(ex - h, ev)) / (2 * h), (b(ex, ev + h) - b(ex, ev - h)) / (2 * h)]
    assert rel_err(g, g_fd, 1e-6) <= 1e-5

    def grad(x, v):
        return beta_grad_hess(x, v, *ARGS)[0]

    H_fd = np.column_stack(
        [(grad(ex + h, ev) - grad(ex - h, ev)) / (2 * h), (grad(ex, ev + h) - grad(ex, ev - h)) / (2 * h)]
    )
    assert rel_err(H, H_fd, 1e-6) <= 1e-5
    np.testing.assert_allclose(H, H.T)


def test_jet_against_finite_differences_along_a_curve():
    # GIVEN a smooth error motion with e_x_dot = e_v
    def ex(t):
        return np.array([np.sin(t), 2 * np.cos(0.5 * t), 3 * t * t])

    def ev(t):
        return np.array([np.cos(t), -np.sin(0.5 * t), 6 * t])

    def ev1(t):
        return np.array([-np.sin(t), -0.5 * np.cos(0.5 * t), 6.0])

    def ev2(t):
        return np.array([-np.cos(t), 0.25 * np.sin(0.5 * t), 0.0])

    for t in np.linspace(-2, 2, 9):
        b0, b1, b2 = beta_jet(ex(t), ev(t), ev1(t), ev2(t), *ARGS)
        np.testing.assert_allclose(b0, beta(ex(t), ev(t), *ARGS))
        fd1 = central(lambda s: beta(ex(s), ev(s), *ARGS), t, 1e-3)
        fd2 = central(lambda s: beta_jet(ex(s), ev(s), ev1(s), ev2(s), *ARGS)[1], t, 1e-3)
        assert rel_err(b1, fd1, 1e-6) <= 1e-5
        assert rel_err(b2, fd2, 1e-6) <= 1e-5
        # AND beta_dot = grad_ex beta . e_v + grad_ev beta . e_v_dot (componentwise)
        for i in range(3):
            g, _ = beta_grad_hess(ex(t)[i], ev(t)[i], *ARGS)
            assert abs(b1[i] - (g[0] * ev(t)[i] + g[1] * ev1(t)[i])) < 1e-12


def test_bounds_and_sign():
    rng = np.random.default_rng(0)
    for _ in range(200):
        ex, ev = rng.normal(scale=50, size=3), rng.normal(scale=50, size=3)
        b = beta(ex, ev, *ARGS)
        assert np.all(np.abs(b) <= PAPER["lambda_2"]) and np.linalg.norm(b) <= np.sqrt(3) * PAPER["lambda_2"] * (
            1 + 1e-15
        )
    # the sign of docs/law.md §2: beta opposes the error
    assert beta(np.array([1.0, 0, 0]), np.zeros(3), *ARGS)[0] < 0
    assert beta(np.zeros(3), np.array([1.0, 0, 0]), *ARGS)[0] < 0


def test_double_integrator_converges_from_far():
    # GIVEN m e_v_dot = beta (the design model with R f_c = f_d) from 50 m away
    ex, ev, dt = np.array([50.0, -30.0, 10.0]), np.array([5.0, 0.0, -3.0]), 0.01
    for _ in range(int(400 / dt)):
        a = beta(ex, ev, *ARGS) / 1.0
        ex, ev = ex + ev * dt + 0.5 * a * dt * dt, ev + a * dt
    assert np.linalg.norm(ex) < 1e-3 and np.linalg.norm(ev) < 1e-3


def test_gain_condition():
    ok, lhs, rhs = gain_condition(**PAPER)
    assert ok and abs(lhs - 9 * np.tanh(2.0)) < 1e-12 and rhs == pytest.approx(0.24)
    assert not gain_condition(lambda_1=1.0, lambda_2=1.0, k_1=1.0, k_2=0.1)[0]
