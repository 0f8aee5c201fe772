"""frames: every ENU/FLU <-> NED/FRD conversion round-trips, and agrees with the others."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from offboard_vtol.law.geometry import matrix_to_quat_wxyz, quat_wxyz_to_matrix
from offboard_vtol.link import frames as fr
from tests.conftest import attitude_grid


def test_world_and_body_vectors():
    v = np.array([1.0, 2.0, 3.0])  # east 1, north 2, up 3
    np.testing.assert_array_equal(fr.ned_from_enu(v), [2.0, 1.0, -3.0])
    np.testing.assert_array_equal(fr.enu_from_ned(fr.ned_from_enu(v)), v)
    np.testing.assert_array_equal(fr.frd_from_flu(v), [1.0, -2.0, -3.0])
    np.testing.assert_array_equal(fr.flu_from_frd(fr.frd_from_flu(v)), v)
    # gravity is -g e3 in ENU and +g e3 in NED
    np.testing.assert_array_equal(fr.ned_from_enu([0, 0, -9.81]), [0, 0, 9.81])
    # (N, 3) arrays
    V = np.random.default_rng(0).normal(size=(5, 3))
    np.testing.assert_array_equal(fr.enu_from_ned(fr.ned_from_enu(V)), V)


@pytest.mark.parametrize("R", attitude_grid(60, seed=11))
def test_attitude_round_trips_and_consistency(R):
    Rn = fr.R_ned_frd_from_R_enu_flu(R)
    np.testing.assert_allclose(fr.R_enu_flu_from_R_ned_frd(Rn), R, atol=1e-15)
    assert abs(np.linalg.det(Rn) - 1) < 1e-12
    q = matrix_to_quat_wxyz(R)
    for qq in (q, -q):  # antipodal quaternions
        qn = fr.q_ned_frd_from_q_enu_flu(qq)
        np.testing.assert_allclose(quat_wxyz_to_matrix(qn), Rn, atol=1e-12)
        back = fr.q_enu_flu_from_q_ned_frd(qn)
        assert min(np.abs(back - qq).max(), np.abs(back + qq).max()) < 1e-12
    np.testing.assert_allclose(fr.R_enu_flu_from_q_ned_frd(fr.q_ned_frd_from_R_enu_flu(R)), R, atol=1e-12)
    # a body vector mapped through either route agrees
    b = np.array([0.3, -0.2, 0.9])
    np.testing.assert_allclose(fr.ned_from_enu(R @ b), Rn @ fr.frd_from_flu(b), atol=1e-14)
    # Euler angles rebuild the same quaternion
    roll, pitch, yaw = fr.euler_ned_frd_from_R_enu_flu(R)
    if abs(abs(pitch) - math.pi / 2) > 1e-3:
        qe = fr.quat_ned_frd_from_euler(roll, pitch, yaw)
        np.testing.assert_allclose(quat_wxyz_to_matrix(qe), Rn, atol=1e-9)


def test_known_attitudes_and_yaw():
    # level, nose east (ENU yaw 0) is NED yaw +90 deg
    roll, pitch, yaw = fr.euler_ned_frd_from_R_enu_flu(np.eye(3))
    assert abs(roll) < 1e-15 and abs(pitch) < 1e-15 and abs(yaw - math.pi / 2) < 1e-15
    assert abs(fr.yaw_ned_from_yaw_enu(0.0) - math.pi / 2) < 1e-15
    for a in np.linspace(-3, 3, 13):
        assert abs(math.remainder(fr.yaw_enu_from_yaw_ned(fr.yaw_ned_from_yaw_enu(a)) - a, 2 * math.pi)) < 1e-12
        Rz = Rotation.from_rotvec([0, 0, a]).as_matrix()
        y = fr.euler_ned_frd_from_R_enu_flu(Rz)[2]
        assert abs(math.remainder(y - fr.yaw_ned_from_yaw_enu(a), 2 * math.pi)) < 1e-12
    # the NED identity quaternion is level, nose north: ENU yaw +90 deg
    R = fr.R_enu_flu_from_q_ned_frd([1, 0, 0, 0])
    np.testing.assert_allclose(R, Rotation.from_rotvec([0, 0, math.pi / 2]).as_matrix(), atol=1e-15)
    # upward thrust in FLU is thrust_body z < 0 in FRD
    assert fr.frd_from_flu([0, 0, 5.0])[2] == -5.0


def _bits(a) -> bytes:
    return np.ascontiguousarray(a, dtype=float).tobytes()


def test_the_written_out_maps_give_the_matrix_products_bits():
    """Signs and swaps on floats give the numbers of the products ``T v``, ``T R F`` (and of the
    array forms these functions had) to the last bit, zeros' signs included."""
    rng = np.random.default_rng(5)
    specials = np.array([0.0, -0.0, 1.0, -1.0, 1e-300, -1e-300])
    for k in range(3000):
        R = rng.normal(size=(3, 3))
        if k % 3 == 0:  # zeros of both signs and other specials in places
            mask = rng.random((3, 3)) < 0.4
            R[mask] = rng.choice(specials, size=mask.sum())
        assert _bits(fr.R_ned_frd_from_R_enu_flu(R)) == _bits(fr.T_NED_ENU @ R @ fr.F_FRD_FLU)
        v = R[0]
        assert _bits(fr.ned_from_enu(v)) == _bits(np.array([v[1], v[0], -v[2]]))
        assert _bits(fr.frd_from_flu(list(v))) == _bits(np.array([v[0], -v[1], -v[2]]))
        q = rng.normal(size=4) if k % 2 else R[1:].ravel()[:4]
        w, x, y, z = (float(c) for c in q)
        ref = np.array([w + z, x + y, x - y, w - z]) * math.sqrt(0.5)
        ref = -ref if ref[0] < 0 else ref
        assert _bits(fr.q_ned_frd_from_q_enu_flu(q)) == _bits(ref)
        if np.linalg.norm(q) > 0:
            old = quat_wxyz_to_matrix(fr.q_enu_flu_from_q_ned_frd(q / np.linalg.norm(q)))
            assert _bits(fr.R_enu_flu_from_q_ned_frd(q)) == _bits(old)


def test_odometry_kernel_equals_the_conversions_to_the_bit():
    """odometry_ned_frd (the simulator's ODOMETRY in one compiled call) gives the numbers the separate
    conversions give, bit for bit, on a grid of attitudes, signed zeros and states around the origin,
    on the views the plant's state vector hands it. The body velocity is summed in the kernel from
    +0.0, left to right: numpy's product with a transposed matrix on the OpenBLAS kernels seen here,
    within rounding of any other BLAS."""
    rng = np.random.default_rng(5)
    Rs = [*attitude_grid(300, seed=17), np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, -1.0, 1.0])]
    for k, R in enumerate(Rs):
        x, v, w, o = (rng.normal(size=3) * 10 ** rng.uniform(-3, 3) for _ in range(4))
        if k % 7 == 0:
            x, v, w = np.zeros(3), -np.zeros(3), np.array([0.0, -0.0, 0.0])  # signed zeros
        s = np.concatenate([x, v, np.ascontiguousarray(R).ravel(), w])
        views = (s[0:3], s[3:6], s[6:15].reshape(3, 3), s[15:18])
        got = fr.odometry_ned_frd(*views, o)
        p = fr.ned_from_enu(x - o).tolist()
        q = fr.q_ned_frd_from_R_enu_flu(R).tolist()
        vb = (fr.R_ned_frd_from_R_enu_flu(R).T @ fr.ned_from_enu(v)).tolist()
        rates = fr.frd_from_flu(w).tolist()
        want = (*p, *q, *rates)
        exact = got[:7] + got[10:]
        assert [(a, math.copysign(1, a)) for a in exact] == [(b, math.copysign(1, b)) for b in want]
        np.testing.assert_allclose(got[7:10], vb, rtol=0, atol=4 * np.spacing(max(np.abs(v).max(), 1e-300)))


def test_received_odometry_kernel_equals_the_conversions_to_the_bit():
    """odometry_enu_flu (the daemon's ODOMETRY in one compiled call) gives what the separate
    conversions give, to the bit, over a grid of attitudes with both signs of the quaternion and
    unnormalised ones; refuses every non-finite number and a quaternion of norm <= 0.5."""
    rng = np.random.default_rng(12)
    for k, R in enumerate(attitude_grid(200, seed=21)):
        q = fr.q_ned_frd_from_R_enu_flu(R) * rng.choice((-1.0, 1.0)) * rng.uniform(0.6, 1.4)
        pos, vel, rates = (rng.normal(size=3) * 10 ** rng.uniform(-2, 3) for _ in range(3))
        if k % 9 == 0:
            pos, rates = np.zeros(3), np.array([0.0, -0.0, 0.0])
        args = (*q.tolist(), *pos.tolist(), *vel.tolist(), *rates.tolist())
        ok, R_got, R_ned, x, w = fr.odometry_enu_flu(*args)
        assert ok
        R_want = fr.R_enu_flu_from_q_ned_frd(q)
        assert R_got.tolist() == R_want.tolist()
        assert R_ned.tolist() == fr.R_ned_frd_from_R_enu_flu(R_want).tolist()
        assert [(a, math.copysign(1, a)) for a in (*x, *w)] == [
            (a, math.copysign(1, a)) for a in (*fr.enu_from_ned(pos).tolist(), *fr.flu_from_frd(rates).tolist())
        ]
    good = (1.0, 0.0, 0.0, 0.0, *([0.5] * 9))
    for i in range(13):
        for bad in (math.nan, math.inf, -math.inf):
            assert not fr.odometry_enu_flu(*good[:i], bad, *good[i + 1 :])[0]
    assert not fr.odometry_enu_flu(0.3, 0.2, 0.2, 0.2, *good[4:])[0]  # norm 0.46
    assert fr.odometry_enu_flu(0.3, 0.3, 0.3, 0.2, *good[4:])[0]  # norm 0.56


def test_received_odometry_state_equals_the_conversions_and_numpys_product_to_the_bit():
    """odometry_state (the daemon's whole state of one ODOMETRY in one compiled call) gives what
    odometry_enu_flu, numpy's ``R_ned_frd @ v`` for a body velocity, enu_from_ned and the origin's
    subtraction give, to the bit (signed zeros included), over a grid of attitudes with both signs of
    the quaternion, velocities in body FRD and in NED; refuses what odometry_enu_flu refuses."""
    rng = np.random.default_rng(14)
    for k, R in enumerate(attitude_grid(300, seed=25)):
        q = fr.q_ned_frd_from_R_enu_flu(R) * rng.choice((-1.0, 1.0)) * rng.uniform(0.6, 1.4)
        pos, vel, rates, origin = (rng.normal(size=3) * 10 ** rng.uniform(-2, 3) for _ in range(4))
        if k % 9 == 0:
            pos, vel, rates, origin = np.zeros(3), -np.zeros(3), np.array([0.0, -0.0, 0.0]), np.zeros(3)
        args = (*q.tolist(), *pos.tolist(), *vel.tolist(), *rates.tolist())
        for body in (True, False):
            ok, s = fr.odometry_state(*args, body, origin)
            assert ok
            _, R_want, R_ned, x_local, w = fr.odometry_enu_flu(*args)
            v_ned = R_ned @ np.array(vel.tolist()) if body else vel.tolist()
            want = {
                "x_local": x_local,
                "x": x_local - origin,
                "v": fr.enu_from_ned(v_ned),
                "R": R_want.ravel(),
                "omega": w,
            }
            got = {
                "x_local": s[fr.ODOM_X_LOCAL : fr.ODOM_X_LOCAL + 3],
                "x": s[fr.ODOM_X : fr.ODOM_X + 3],
                "v": s[fr.ODOM_V : fr.ODOM_V + 3],
                "R": s[fr.ODOM_R : fr.ODOM_R + 9],
                "omega": s[fr.ODOM_OMEGA : fr.ODOM_OMEGA + 3],
            }
            for name in want:
                assert [(a, math.copysign(1, a)) for a in got[name].tolist()] == [
                    (a, math.copysign(1, a)) for a in np.asarray(want[name]).tolist()
                ], name
    good = (1.0, 0.0, 0.0, 0.0, *([0.5] * 9))
    for i in range(13):
        for bad in (math.nan, math.inf, -math.inf):
            assert not fr.odometry_state(*good[:i], bad, *good[i + 1 :], True, np.zeros(3))[0]
    assert not fr.odometry_state(0.3, 0.2, 0.2, 0.2, *good[4:], True, np.zeros(3))[0]  # norm 0.46


def test_attitude_target_buffer_holds_the_four_arrays_to_the_bit():
    """attitude_target_buffer (the simulator's received setpoint in one buffer) holds what
    attitude_target_enu_flu returns, bit for bit, signed zeros included."""
    rng = np.random.default_rng(15)
    for k, R in enumerate(attitude_grid(100, seed=27)):
        q = fr.q_ned_frd_from_R_enu_flu(R) * rng.choice((-1.0, 1.0)) * rng.uniform(0.9, 1.1)
        rest = [0.0, -0.0, 0.0, -0.0] if k % 5 == 0 else rng.normal(size=4).tolist()
        b = fr.attitude_target_buffer(*q.tolist(), *rest)
        want = np.concatenate([a.ravel() for a in fr.attitude_target_enu_flu(*q.tolist(), *rest)])
        assert b.shape == (fr.ATT_SIZE,)
        assert [(a, math.copysign(1, a)) for a in b.tolist()] == [(a, math.copysign(1, a)) for a in want.tolist()]


def test_attitude_target_kernel_equals_the_conversions_to_the_bit():
    """attitude_target_ned_frd (the daemon's SET_ATTITUDE_TARGET numbers in one compiled call) gives
    q_ned_frd_from_R_enu_flu and frd_from_flu to the bit, signed zeros included."""
    rng = np.random.default_rng(13)
    for k, R in enumerate(attitude_grid(200, seed=23)):
        w, f = rng.normal(size=3), rng.normal(size=3) * 20
        if k % 5 == 0:
            w, f = np.array([0.0, -0.0, 0.0]), np.array([-0.0, 0.0, -0.0])
        got = fr.attitude_target_ned_frd(np.ascontiguousarray(R), w, f)
        want = (*fr.q_ned_frd_from_R_enu_flu(R).tolist(), *fr.frd_from_flu(w).tolist(), *fr.frd_from_flu(f).tolist())
        assert [(a, math.copysign(1, a)) for a in got] == [(b, math.copysign(1, b)) for b in want]
