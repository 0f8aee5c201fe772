"""The terms beyond the paper (docs/law.md §9): bounded integral action and drag feed-forward.

Every new derivative against finite differences along a closed loop of the design model
with the estimated force (eq:int_model), the leak's slope, the box's invariance, Prop 2
with the integral at its bound, the configuration checks, and the paper's law unchanged
with the terms off.
"""

import dataclasses
import math

import numpy as np
import pytest

from offboard_vtol import Controller
from offboard_vtol.config import ConfigError, load_scenario
from offboard_vtol.config.gains import IntegralTerm, Terms
from offboard_vtol.config.scenario import integral_rate_condition
from offboard_vtol.law.drag import drag_jet, hover_induced_coefficient
from offboard_vtol.law.integral import integral_jet, integral_rate, leak
from tests.conftest import CONFIGS, SCEN_A, SCEN_B
from tests.support.closed_loop import CHECKS, outputs_along, simulate, worst_derivative_errors, zeta_of
from tests.support.fd import central, rel_err

TERMS = Terms(integral=IntegralTerm(rate=0.8, bound=(1.5, 1.5, 0.7), leak_from=0.8), drag_feedforward=True)


def _ctrl(scen, terms=TERMS):
    sc = load_scenario(scen)
    gains = dataclasses.replace(sc.gains, terms=terms)
    return Controller(sc.vehicle, gains, sc.build_trajectory(), planner=sc.planner, g=sc.g)


@pytest.fixture(scope="module")
def run_b_terms():
    """Simulation B's law with both terms, from t = 16 s through the projection band; the
    integral starts inside its leak zone on z (0.6 > 0.8 * 0.7 N)."""
    c = _ctrl(SCEN_B)
    r = c.trajectory.sample(16.0)
    sol = simulate(c, 16.0, 21.6, r.x_d + [0.05, -0.03, 0.02], r.v_d, zeta0=np.array([0.4, -0.3, 0.66]))
    assert sol.success
    return c, sol


@pytest.fixture(scope="module")
def run_a_terms():
    from scipy.spatial.transform import Rotation

    c = _ctrl(SCEN_A)
    r = c.trajectory.sample(0.0)
    R0 = Rotation.from_rotvec([0.2, -0.1, 0.3]).as_matrix()
    sol = simulate(c, 0.0, 3.0, r.x_d + [0.2, 0.1, -0.1], r.v_d * 0.5, R0=R0, zeta0=np.array([-1.3, 0.2, -0.65]))
    assert sol.success
    return c, sol


CHECKS_TERMS = [*CHECKS, ("zeta", "zeta_dot")]


def _worst(c, sol, times, h=1e-4):
    return worst_derivative_errors(c, sol, times, CHECKS_TERMS, h)


def test_derivatives_with_terms_dynamic_planner(run_b_terms):
    c, sol = run_b_terms
    times = [16.01, 16.3, 16.9, 17.6, 18.4, 19.3, 20.2, 21.1]
    outs = [outputs_along(c, sol, t) for t in times]
    assert max(o.proj_w for o in outs) > 0.99 and min(o.proj_w for o in outs) == 0.0  # both phases
    assert max(abs(zeta_of(sol.sol(t))[2]) for t in times) > 0.8 * 0.7  # GIVEN the leak acts
    assert min(np.linalg.norm(o.f_ff) for o in outs) > 0.1  # GIVEN the feed-forward acts
    worst = _worst(c, sol, times)
    assert all(v <= 1e-5 for v in worst.values()), worst


def test_derivatives_with_terms_static_planner(run_a_terms):
    c, sol = run_a_terms
    worst = _worst(c, sol, [0.2, 0.7, 1.3, 2.1, 2.8])
    assert all(v <= 1e-5 for v in worst.values()), worst


def test_held_integral_has_zero_rate_and_exact_derivatives(run_b_terms):
    c, sol = run_b_terms
    t = 16.05
    y = sol.sol(t)
    free = outputs_along(c, sol, t)
    from tests.support.closed_loop import unpack

    x, v, R, w, Rr = unpack(y)
    held = c.evaluate(t, x, v, R, w, R_r=np.ascontiguousarray(Rr), zeta=zeta_of(y).copy(), hold=True)
    assert np.all(held.zeta_dot == 0.0) and np.abs(free.zeta_dot).max() > 1e-3
    np.testing.assert_array_equal(held.f_d, free.f_d)  # the force keeps the held estimate
    assert np.abs(held.f_d_dot - free.f_d_dot).max() > 1e-4  # and its derivative loses the rate


@pytest.mark.parametrize("D", [0.3, 1.0, 2.5])
def test_leak_slope_and_continuity(D):
    rho, l2 = 0.8, 6.0
    zs = np.linspace(-1.2 * D, 1.2 * D, 241)
    for z in zs:
        s, sp = leak(z, D, rho, l2)
        h = 1e-6 * D
        if abs(abs(z) - rho * D) < 10 * h:
            continue  # sigma' is continuous there but a central difference straddles the kink of sigma''
        fd = (leak(z + h, D, rho, l2)[0] - leak(z - h, D, rho, l2)[0]) / (2 * h)
        assert abs(sp - fd) <= 1e-5 * max(1.0, abs(fd)), (z, sp, fd)
        if abs(z) <= rho * D:
            assert s == 0.0 and sp == 0.0
    assert leak(D, D, rho, l2)[0] == pytest.approx(l2)  # at the bound the leak equals lambda_2
    assert leak(-D, D, rho, l2)[0] == pytest.approx(-l2)


def test_box_is_invariant_under_the_worst_stabilizer_output():
    """|beta_i| < lambda_2 and c <= 1: zeta_dot points inward on the box, so pushed for 100 s
    with beta = +-lambda_2 (c = 1) the integral stays inside D and settles where the leak
    balances it."""
    D = np.array([1.5, 1.5, 0.7])
    l2, kappa, rho = 9.0, 5.0, 0.8
    for sgn in (1.0, -1.0):
        z = np.zeros(3)
        beta = np.full(3, sgn * l2 * (1 - 1e-12))
        for _ in range(100_000):
            zd, _ = integral_rate(z, beta, 1.0, kappa, D, rho, l2, False)
            z = z + 1e-3 * zd
            assert np.all(np.abs(z) <= D)
        assert np.all(np.abs(np.abs(z) - D) < 1e-3 * D)


def test_integral_jet_against_finite_differences():
    rng = np.random.default_rng(4)
    D, rho, l2, kappa = np.array([1.0, 2.0, 0.7]), 0.8, 6.0, 1.3
    for _ in range(50):
        z0 = rng.uniform(-1, 1, 3) * D
        b0, b1 = rng.uniform(-5, 5, 3), rng.normal(size=3)
        c0, c1 = rng.uniform(0.2, 1.0), rng.normal()
        zd0, _ = integral_rate(z0, b0, c0, kappa, D, rho, l2, False)

        def rate(s, z0=z0, zd0=zd0, b0=b0, b1=b1, c0=c0, c1=c1):
            # zeta_dot along a path with zeta moving at its own rate, beta and c at theirs
            return integral_rate(z0 + s * zd0, b0 + s * b1, c0 + s * c1, kappa, D, rho, l2, False)[0]

        _, zdd = integral_jet(z0, b0, b1, c0, c1, kappa, D, rho, l2, False)
        assert rel_err(zdd, central(rate, 0.0, 1e-5), 1e-6) <= 1e-5


def test_drag_jet_against_finite_differences():
    c = _ctrl(SCEN_B)
    veh = c.vehicle
    c_h = hover_induced_coefficient(veh.aero.c_I, veh.rotors.count, veh.mass, 9.81)
    assert c_h == pytest.approx(veh.aero.c_I * 6 * math.sqrt(9.81 / 6))

    def f(t, k):
        r = c.trajectory.sample(t)
        return drag_jet(r.v_d, r.a_d, r.j_d, veh.aero.c_d, c_h)[k]

    for t in (0.5, 7.0, 15.0, 22.0, 33.0):
        for k in (0, 1):
            assert rel_err(f(t, k + 1), central(lambda s, k=k: f(s, k), t, 1e-4), 1e-6) <= 1e-5
    # at rest (v = 0) the smoothed |v| keeps the jet finite
    z = np.zeros(3)
    f0, f1, f2 = drag_jet(z, np.array([1.0, 0, 0]), z, 0.01, 0.4)
    assert np.all(np.isfinite(f2)) and f0.tolist() == [0.0, 0.0, 0.0]


def test_prop2_with_the_integral_at_its_bound():
    """f_d_3 > 0 in the worst case (beta_3 = -lambda_2, zeta_3 = -D_3) along the whole of each
    scenario's reference, with the bound the configuration accepts; and refused beyond it."""
    for scen in (SCEN_A, SCEN_B):
        c = _ctrl(scen)
        D_z, l2, m = c.integral_bound[2], c.gains.lambda_2, c.vehicle.mass
        worst = math.inf
        for t in np.linspace(0.0, 40.0, 801):
            r = c.trajectory.sample(t)
            x = r.x_d + [0.0, 0.0, 50.0]  # far above: beta_3 -> -lambda_2
            o = c.evaluate(t, x, r.v_d + [0.0, 0.0, 50.0], r.R_d, np.zeros(3), zeta=np.array([0.0, 0.0, -D_z]))
            assert o.valid
            worst = min(worst, o.f_d[2])
        assert worst > 0.0 and worst == pytest.approx(m * 9.81 - l2 - D_z, abs=1e-6)


def test_configuration_checks(tmp_path):
    text = (CONFIGS / "controllers" / "paper_terms.yaml").read_text()
    bad = tmp_path / "ctrl.yaml"
    bad.write_text(text.replace("bound: [2.0, 2.0, 0.75]", "bound: [2.0, 2.0, 0.9]"))
    scen = tmp_path / "s.yaml"
    scen.write_text(
        SCEN_B.read_text()
        .replace("../controllers/paper.yaml", str(bad))
        .replace("../vehicles/", str(CONFIGS / "vehicles") + "/")
    )
    with pytest.raises(ConfigError) as e:
        load_scenario(scen)
    assert e.value.key == "terms.integral.bound" and str(bad) in str(e.value) and "Prop 2" in str(e.value)
    bad.write_text(text.replace("rate: 1.0", "rate: -1.0"))
    with pytest.raises(ConfigError, match=r"terms\.integral\.rate"):
        load_scenario(scen)
    bad.write_text(text.replace("drag_feedforward: true", "drag_feedforward: true\n  windup: 3"))
    with pytest.raises(ConfigError, match=r"terms\.windup"):
        load_scenario(scen)
    # Routh-Hurwitz of the linearisation
    assert integral_rate_condition(1.0, 0.06, 9.0, 100.0) == (True, math.inf)
    ok, lim = integral_rate_condition(10.0, 1.0, 4.0, 1.0)
    assert lim == pytest.approx(4.0 / 6.0) and not ok
    A = np.array([10.0, 4.0, 4.0 * (1.0 + 0.6), 0.6 * 4.0 * 1.0])
    assert np.all(np.roots(A).real < 0)  # kappa = 0.6 < 2/3: stable
    A = np.array([10.0, 4.0, 4.0 * (1.0 + 0.7), 0.7 * 4.0 * 1.0])
    assert np.any(np.roots(A).real > 0)  # kappa = 0.7 > 2/3: unstable


def test_terms_off_is_the_paper_law_bit_for_bit():
    """With no terms the outputs equal those of the paper's law (the buffers to the bit),
    whatever zeta is passed (it is not read)."""
    for scen in (SCEN_A, SCEN_B):
        sc = load_scenario(scen)
        assert not sc.gains.terms.any
        c = Controller.from_scenario(sc)
        rng = np.random.default_rng(1)
        for t in (1.0, 18.0, 30.0):
            r = c.trajectory.sample(t)
            x, v = r.x_d + rng.normal(scale=0.2, size=3), r.v_d + rng.normal(scale=0.2, size=3)
            a = c.evaluate(t, x, v, r.R_d, np.zeros(3))
            b = c.evaluate(t, x, v, r.R_d, np.zeros(3), zeta=np.array([5.0, -5.0, 5.0]), hold=True)
            np.testing.assert_array_equal(a.buffer, b.buffer)
            assert np.all(a.zeta == 0.0) and np.all(a.f_ff == 0.0)
