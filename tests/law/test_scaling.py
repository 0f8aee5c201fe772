"""scaling: c(R_e), its rate, and Property 2 (vanishing perturbation)."""

import numpy as np
from scipy.spatial.transform import Rotation

from offboard_vtol.law.geometry import expm_so3, psi_distance
from offboard_vtol.law.scaling import scaling, scaling_dot, varrho
from tests.conftest import attitude_grid
from tests.support.fd import central


def test_property2_bound_over_random_errors():
    ell = 2.1
    rho = varrho(ell)
    grid = attitude_grid(400, seed=7)
    for k, R_e in enumerate(grid):
        R_p = Rotation.random(random_state=k).as_matrix()
        R = R_e @ R_p
        c, theta_e = scaling(R, R_p, ell)
        assert 0 < c <= 1 + 1e-15
        dR = R_e * c - np.eye(3)  # eq:att_mismatch with Phi = c I
        assert np.linalg.norm(dR, 2) <= rho * psi_distance(R_e) + 1e-12


def test_scaling_value_and_rate():
    ell = 2.1
    R_p = Rotation.from_rotvec([0.2, 0.1, 0.3]).as_matrix()
    c, th = scaling(R_p, R_p, ell)
    assert c == 1.0 and th == 0.0
    rng = np.random.default_rng(3)
    w, w_p = rng.normal(size=3), rng.normal(size=3)
    R0, Rp0 = Rotation.random(2, random_state=1).as_matrix()

    def state(t):
        return R0 @ expm_so3(w * t), Rp0 @ expm_so3(w_p * t)

    for t in (0.0, 0.3, 1.1):
        R, Rp = state(t)
        fd = central(lambda s: np.array([scaling(*state(s), ell)[0]]), t, 1e-3)[0]
        assert abs(scaling_dot(R, w, Rp, w_p, ell) - fd) < 1e-9
        c, th = scaling(R, Rp, ell)
        assert abs(c - (ell - (1 - np.cos(th))) / ell) < 1e-15
