"""planner: the static and dynamic planners and the integration of R_r on SO(3)."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from offboard_vtol.law.geometry import rot_x, rot_y, vee
from offboard_vtol.law.planner import advance_relative, band_edge, dynamic_planner, static_planner

TH_M, EPS, ETA, K_D = math.radians(10.0), 0.05, 0.01, 2.0
DELTA = math.sin(TH_M)


def tilt(R):
    return math.degrees(math.atan2(math.hypot(R[0, 2], R[1, 2]), R[2, 2]))


def test_band_edge():
    assert math.degrees(band_edge(TH_M, EPS)) == pytest.approx(9.757, abs=1e-3)


def test_static_planner():
    R_c = Rotation.from_rotvec([0.1, -0.2, 0.3]).as_matrix()
    R_r = Rotation.from_rotvec([0.0, 0.0, 0.4]).as_matrix()
    w, w1 = np.array([0.1, 0.2, -0.3]), np.array([1.0, 0.0, 2.0])
    R_p, w_p, w_p1 = static_planner(R_c, w, w1, R_r)
    np.testing.assert_allclose(R_p, R_c @ R_r)
    np.testing.assert_allclose(w_p, R_r.T @ w)
    np.testing.assert_allclose(w_p1, R_r.T @ w1)


def run(R_d, R_c=None, steps=4000, dt=2e-3, R_r=None):
    R_c = np.eye(3) if R_c is None else R_c
    R_r = np.eye(3) if R_r is None else R_r
    clamps, worst = 0, 0.0
    for _ in range(steps):
        R_r, c, _ = advance_relative(R_r, R_c, np.zeros(3), R_d, np.zeros(3), K_D, TH_M, EPS, ETA, dt)
        clamps += c
        worst = max(worst, tilt(R_r))
    return R_r, clamps, worst


def test_target_inside_the_cone_is_tracked():
    # GIVEN a desired attitude tilted 5 deg (feasible) WHEN planning THEN R_p = R_c R_r -> R_d
    R_d = rot_x(math.radians(5.0)) @ rot_y(math.radians(-2.0))
    R_r, clamps, worst = run(R_d)
    np.testing.assert_allclose(R_r, R_d, atol=1e-6)
    assert clamps == 0 and worst <= 10.0


@pytest.mark.parametrize("deg", [12.0, 30.0, 80.0])
def test_target_outside_the_cone_gives_the_closest_feasible_attitude(deg):
    R_d = rot_x(math.radians(deg))
    R_r, clamps, worst = run(R_d)
    assert clamps == 0 and worst <= 10.0 + 1e-9
    # b_r3 rests on the cone, in the direction of the target
    assert 9.7 <= tilt(R_r) <= 10.0
    b = R_r[:, 2]
    assert b[1] < 0 and abs(b[0]) < 1e-6  # a roll about +x tilts b3 toward -y


def test_omega_p_matches_the_motion_of_R_p():
    """With R_c fixed and omega_c = 0, the planner's omega_p is R_p^T dR_p/dt of the integrated R_r."""
    R_c = Rotation.from_rotvec([0.05, 0.02, 0.7]).as_matrix()
    R_d = rot_x(math.radians(25.0))  # the projection is active on the way
    R_r = np.eye(3)
    dt = 1e-4
    for k in range(3000):
        R_p, w_p, _, _, wgt = dynamic_planner(
            R_c, np.zeros(3), np.zeros(3), R_d, np.zeros(3), np.zeros(3), R_r, K_D, DELTA, EPS, ETA
        )
        R_next, _, _ = advance_relative(R_r, R_c, np.zeros(3), R_d, np.zeros(3), K_D, TH_M, EPS, ETA, dt)
        if k % 500 == 250:
            R_prev, _, _ = advance_relative(R_r, R_c, np.zeros(3), R_d, np.zeros(3), K_D, TH_M, EPS, ETA, -dt)
            Rdot = (R_c @ R_next - R_c @ R_prev) / (2 * dt)
            np.testing.assert_allclose(vee(R_p.T @ Rdot), w_p, rtol=1e-4, atol=1e-7)
        R_r = R_next
