"""Controller: every analytic derivative along a closed-loop trajectory; validity; R_r."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from offboard_vtol import Controller
from offboard_vtol.law.geometry import expm_so3, vee
from tests.conftest import SCEN_A, SCEN_B, attitude_grid
from tests.support.closed_loop import outputs_along, simulate, unpack, worst_derivative_errors


@pytest.fixture(scope="module")
def run_b():
    """Simulation B's law on the design model from t = 16 s, through the projection band."""
    c = Controller.from_config(SCEN_B)
    r = c.trajectory.sample(16.0)
    sol = simulate(c, 16.0, 21.6, r.x_d + [0.05, -0.03, 0.02], r.v_d)
    assert sol.success
    return c, sol


@pytest.fixture(scope="module")
def run_a():
    c = Controller.from_config(SCEN_A)
    r = c.trajectory.sample(0.0)
    sol = simulate(
        c, 0.0, 3.0, r.x_d + [0.2, 0.1, -0.1], r.v_d * 0.5, R0=Rotation.from_rotvec([0.2, -0.1, 0.3]).as_matrix()
    )
    assert sol.success
    return c, sol


def _check_run(c, sol, times, h=1e-4):
    return worst_derivative_errors(c, sol, times, h=h)


def test_derivatives_along_closed_loop_dynamic_planner(run_b):
    c, sol = run_b
    times = [16.3, 16.9, 17.6, 18.4, 19.3, 20.2, 21.1]
    w = [outputs_along(c, sol, t).proj_w for t in times]
    assert max(w) > 0.99 and min(w) == 0.0  # GIVEN both phases are covered
    worst = _check_run(c, sol, times)
    assert all(v <= 1e-5 for v in worst.values()), worst


def test_derivatives_along_closed_loop_static_planner(run_a):
    c, sol = run_a
    worst = _check_run(c, sol, [0.2, 0.7, 1.3, 2.1, 2.8])
    assert all(v <= 1e-5 for v in worst.values()), worst


def test_projection_inactive_gives_omega_d_minus_feedback(run_b):
    c, sol = run_b
    o = outputs_along(c, sol, 16.3)
    assert o.proj_w == 0.0
    ref = c.trajectory.sample(16.3)
    R_e_p = o.R_p @ ref.R_d.T
    e_R_p = c.gains.k_d * vee(R_e_p)
    np.testing.assert_allclose(o.omega_p, ref.omega_d - ref.R_d.T @ e_R_p, atol=1e-12)


def test_static_planner_force_is_along_body_z_exactly(run_a):
    c, sol = run_a
    for t in np.linspace(0.0, 3.0, 31):
        o = outputs_along(c, sol, t)
        assert o.f_c[0] == pytest.approx(0, abs=1e-13) and o.f_c[1] == pytest.approx(0, abs=1e-13)
        assert abs(o.f_c[2] - o.c * np.linalg.norm(o.f_d)) < 1e-12


def test_cone_holds_on_long_random_runs():
    """Dynamic planner, discrete update at 500 Hz on the design model with random gusts
    of reference tilt: theta_c <= theta_M always, no clamp."""
    c = Controller.from_config(SCEN_B)
    rng = np.random.default_rng(0)
    m, J = c.vehicle.mass, np.array(c.vehicle.J)
    worst = 0.0
    for _run in range(3):
        c.reset()
        t0 = rng.uniform(0, 30)
        r = c.trajectory.sample(t0)
        x, v = r.x_d + rng.normal(scale=0.5, size=3), r.v_d + rng.normal(scale=0.5, size=3)
        R, w = Rotation.from_rotvec(rng.normal(scale=0.3, size=3)).as_matrix(), rng.normal(scale=0.5, size=3)
        dt = 2e-3
        for k in range(int(10.0 / dt)):
            t = t0 + k * dt
            o = c.update(t, x, v, R, w, dt)
            assert o.valid
            worst = max(worst, o.theta_c)
            a = R @ o.f_c / m - [0, 0, c.g]
            x, v = x + v * dt + 0.5 * a * dt * dt, v + a * dt
            wd = np.linalg.solve(J, o.tau_c - np.cross(w, J @ w))
            R, w = R @ expm_so3(w * dt + 0.5 * wd * dt * dt), w + wd * dt
    assert worst <= c.vehicle.theta_M + 1e-9
    assert c.projection_clamps == 0


def test_measured_acceleration_equals_model_on_the_design_model(run_b):
    c, sol = run_b
    t = 18.0
    x, v, R, w, Rr = unpack(sol.sol(t))
    Rr = np.ascontiguousarray(Rr)
    o_model = c.evaluate(t, x, v, R, w, R_r=Rr)
    acc = R @ o_model.f_c / c.vehicle.mass - [0, 0, c.g]
    o_meas = c.evaluate(t, x, v, R, w, acc=acc, R_r=Rr)
    np.testing.assert_allclose(o_meas.f_d_dot, o_model.f_d_dot, atol=1e-12)
    # AND a different measured acceleration changes f_d_dot (the input is used)
    o_off = c.evaluate(t, x, v, R, w, acc=acc + [0.5, 0, 0], R_r=Rr)
    assert np.abs(o_off.f_d_dot - o_model.f_d_dot).max() > 1e-3


@pytest.mark.parametrize("R", attitude_grid(12, seed=3))
def test_attitude_grid_with_antipodal_quaternions(R):
    """The output depends on R alone: q and -q give the same command. And from every
    attitude of the grid inside the basin of Theorem thm:att_asympt, hovering converges
    while the quaternion is flipped to its antipode at every step (PX4's sweep)."""
    from offboard_vtol.config import load_scenario
    from offboard_vtol.law.attitude import navigation_psi
    from offboard_vtol.law.geometry import matrix_to_quat_wxyz, quat_wxyz_to_matrix
    from offboard_vtol.law.trajectories import Hover

    sc = load_scenario(SCEN_A)
    c = Controller(sc.vehicle, sc.gains, Hover((0.0, 0.0, 2.0), yaw_deg=30.0), planner="static")
    x, v, w = np.array([0.3, -0.2, 2.1]), np.zeros(3), np.zeros(3)
    q = matrix_to_quat_wxyz(R)
    o1 = c.evaluate(0.0, x, v, quat_wxyz_to_matrix(q), w).copy()
    o2 = c.evaluate(0.0, x, v, quat_wxyz_to_matrix(-q), w)
    np.testing.assert_array_equal(o1.buffer, o2.buffer)
    K_R = np.array(c.gains.K_R)
    ell_R = np.linalg.eigvalsh(np.trace(K_R) * np.eye(3) - K_R).min()  # eq:levelset_const
    in_basin = navigation_psi(R @ o1.R_p.T, K_R) < ell_R
    m, J = c.vehicle.mass, np.array(c.vehicle.J)
    Rk, dt = R.copy(), 2e-3
    for k in range(int(12.0 / dt)):
        Rk_flip = quat_wxyz_to_matrix(matrix_to_quat_wxyz(Rk) * (-1) ** k)
        o = c.update(k * dt, x, v, Rk_flip, w, dt)
        assert o.valid
        a = Rk @ o.f_c / m - [0, 0, c.g]
        x, v = x + v * dt + 0.5 * a * dt * dt, v + a * dt
        wd = np.linalg.solve(J, o.tau_c - np.cross(w, J @ w))
        Rk, w = Rk @ expm_so3(w * dt + 0.5 * wd * dt * dt), w + wd * dt
    err = math.degrees(np.arccos(np.clip((np.trace(Rk @ o.R_p.T) - 1) / 2, -1, 1)))
    if in_basin:
        assert err < 0.1 and np.linalg.norm(o.e_v) < 0.1  # the position loop is slow: k_1 = 0.06 1/s
        yaw = math.degrees(math.atan2(Rk[1, 0], Rk[0, 0]))
        assert abs(yaw - 30.0) < 0.5


def test_invalid_inputs_and_reasons():
    c = Controller.from_config(SCEN_B)
    x, v, R, w = np.array([1.0, 0, 0]), np.zeros(3), np.eye(3), np.zeros(3)
    o = c.update(0.0, x, v, R, w, 1e-3)
    assert o.valid and o.reason == "ok"
    for bad in ("x", "v", "R", "omega"):
        args = dict(x=x.copy(), v=v.copy(), R=R.copy(), omega=w.copy())
        args[bad].flat[0] = np.nan
        Rr = c.R_r
        o = c.update(0.0, args["x"], args["v"], args["R"], args["omega"], 1e-3)
        assert not o.valid and o.reason_code == 1 and "non-finite" in o.reason
        assert np.isnan(o.f_c).all() and np.isnan(o.tau_c).all()
        np.testing.assert_array_equal(c.R_r, Rr)  # the planner did not move
    o = c.update(0.0, x, v, R, w, 1e-3, acc=np.array([np.inf, 0, 0]))
    assert not o.valid and o.reason_code == 1
    # f_d near zero: free fall of the reference exactly cancelled by the feedback
    c2 = Controller.from_config(SCEN_A)
    o = c2.evaluate(0.0, np.array([1.0, 0, 1e4]), np.array([0, 0, 1e4]), R, w)
    assert o.valid  # lambda_2 < m g keeps f_d away from zero
    assert c.invalid_count == 5
    with pytest.raises(ValueError, match="shape"):
        c.update(0.0, [1.0, 0.0], v, R, w, 1e-3)


def test_R_r_get_set():
    c = Controller.from_config(SCEN_B)
    np.testing.assert_array_equal(c.R_r, np.eye(3))
    Rr = Rotation.from_rotvec([0.05, 0.02, 0.3]).as_matrix()
    c.R_r = Rr
    np.testing.assert_allclose(c.R_r, Rr)
    with pytest.raises(ValueError, match="cone"):
        c.R_r = Rotation.from_rotvec([0.5, 0, 0]).as_matrix()
    with pytest.raises(ValueError, match="rotation"):
        c.R_r = 2 * np.eye(3)
    # the output uses R_p = R_c R_r
    o = c.evaluate(1.0, np.array([1.0, 0.1, 0]), np.zeros(3), np.eye(3), np.zeros(3))
    np.testing.assert_allclose(o.R_p, o.R_c @ Rr, atol=1e-14)
    c.reset()
    np.testing.assert_array_equal(c.R_r, np.eye(3))


def test_output_fields_and_copy():
    c = Controller.from_config(SCEN_B)
    o = c.update(0.0, np.array([1.0, 0, 0]), np.zeros(3), np.eye(3), np.zeros(3), 1e-3)
    keep = o.copy()
    d = keep.as_dict()
    for k in (
        "f_c",
        "tau_c",
        "f_d",
        "R_p",
        "omega_p",
        "omega_p_dot",
        "R_c",
        "omega_c",
        "e_x",
        "e_v",
        "e_R",
        "e_omega",
        "theta_e",
        "c",
        "valid",
        "reason",
    ):
        assert k in d
    c.update(0.5, np.array([1.2, 0, 0]), np.zeros(3), np.eye(3), np.zeros(3), 1e-3)
    assert not np.array_equal(keep.f_d, o.f_d)  # o was rewritten, keep was not


def test_from_config_takes_the_e_v_dot_source():
    """Controller.from_config(path, e_v_dot="measured") requires the measured acceleration on every call."""
    c = Controller.from_config(SCEN_B, e_v_dot="measured")
    assert c.e_v_dot_source == "measured" and Controller.from_config(SCEN_B).e_v_dot_source == "model"
    r = c.trajectory.sample(0.0)
    with pytest.raises(ValueError, match="measured"):
        c.update(0.0, r.x_d, np.zeros(3), np.eye(3), np.zeros(3), 1e-3)
    assert c.update(0.0, r.x_d, np.zeros(3), np.eye(3), np.zeros(3), 1e-3, acc=np.zeros(3)).valid


def test_kernel_arrays_are_the_controllers_own_and_control_step_is_update():
    # GIVEN two controllers of Simulation B, one driven by update, one by control_step on its arrays
    a, b = Controller.from_config(SCEN_B), Controller.from_config(SCEN_B)
    ka = b.kernel_arrays()
    from offboard_vtol.law.controller import control_step

    x, v, R, w = (
        np.array([0.1, -0.2, 0.3]),
        np.array([0.5, 0.0, -0.1]),
        expm_so3(np.array([0.1, 0.2, 0.0])),
        np.zeros(3),
    )
    for k in range(50):
        t = 0.4 * k
        oa = a.update(t, x, v, R, w, 0.002)
        ka.traj_kernel(t, *ka.traj_args, ka.ref)
        control_step(t, x, v, R, w, np.zeros(3), False, ka.ref, ka.prm, ka.mats, ka.R_r, ka.zeta, False, 0.002, ka.out)
    # THEN the planner state and the output agree to the bit: the arrays are shared, not copied
    np.testing.assert_array_equal(a.R_r, b.R_r)
    np.testing.assert_array_equal(oa.buffer, ka.out)
    assert ka.measured_acc is False and ka.holds is False
    assert not np.array_equal(b.R_r, np.eye(3))  # the planner moved


def _as_kinds(a):
    """The same numbers as the array kinds a caller may pass: float64, a list, a strided view, Fortran order."""
    a = np.asarray(a, dtype=float)
    wide = np.zeros(a.shape[:-1] + (2 * a.shape[-1],))
    wide[..., ::2] = a
    return {"float64": a, "list": a.tolist(), "strided": wide[..., ::2], "fortran": np.asfortranarray(a)}


def test_update_takes_any_array_like_state_to_the_bit_and_compiles_nothing_new():
    """update's one compiled call has one signature: lists, strided views and Fortran-ordered
    matrices are converted first and give the same output, bit for bit, as float64 arrays."""
    from offboard_vtol.law.controller import update_step

    x, v = np.array([0.1, -0.2, 0.3]), np.array([0.5, 0.0, -0.1])
    R, w = expm_so3(np.array([0.1, 0.2, -0.3])), np.array([0.01, -0.02, 0.03])
    ref = Controller.from_config(SCEN_B)
    want = [ref.update(0.1 * k, x, v, R, w, 2e-3).buffer.copy() for k in range(3)]
    kinds = {n: (_as_kinds(x)[n], _as_kinds(v)[n], _as_kinds(R)[n], _as_kinds(w)[n]) for n in _as_kinds(x)}
    for name, (xs, vs, Rs, ws) in kinds.items():
        c = Controller.from_config(SCEN_B)
        for k in range(3):
            got = c.update(0.1 * k, xs, vs, Rs, ws, 2e-3).buffer
            np.testing.assert_array_equal(got, want[k], err_msg=name)
        np.testing.assert_array_equal(c.R_r, ref.R_r, err_msg=name)
    assert len(update_step.signatures) == 1
    c = Controller.from_config(SCEN_B)
    for bad, msg in (((x, v, np.eye(4), w), r"R must have shape \(3, 3\)"), ((x, v[:2], R, w), r"v must have shape")):
        with pytest.raises(ValueError, match=msg):
            c.update(0.0, *bad, 1e-3)
    assert c.invalid_count == 0 and np.array_equal(c.R_r, np.eye(3))  # nothing was evaluated


def test_a_trajectory_without_a_kind_code_is_sampled_by_its_own_kernel():
    """A user's trajectory (any kernel(t, *args, out)) flies the same law: its sample first, then
    the compiled update with the reference already in place."""
    from offboard_vtol.law.trajectories import Circle, Trajectory, kind_code

    circle = Circle()

    class Mine(Trajectory):
        kind = "mine"

        def __init__(self):
            self.kernel = lambda t, p, out: circle.kernel(t, p, out)  # a Python callable, no code
            self.args = circle.args

    mine = Mine()
    assert kind_code(mine) == -1
    c0 = Controller.from_config(SCEN_B)
    c1 = Controller(c0.vehicle, c0.gains, mine, planner="dynamic", g=c0.g)
    c2 = Controller(c0.vehicle, c0.gains, circle, planner="dynamic", g=c0.g)
    x, v, R, w = np.array([1.0, 0.1, 0.0]), np.zeros(3), np.eye(3), np.zeros(3)
    for k in range(20):
        a, b = c1.update(0.5 * k, x, v, R, w, 1e-2), c2.update(0.5 * k, x, v, R, w, 1e-2)
        np.testing.assert_array_equal(a.buffer, b.buffer)
    assert c1.projection_clamps == c2.projection_clamps


def test_the_law_runs_as_plain_python_with_numba_disabled():
    """NUMBA_DISABLE_JIT=1 (docs/architecture.md, debugging): Controller.update runs every kernel
    as plain Python, lists too, and gives the compiled law's output."""
    import json
    import subprocess
    import sys

    code = (
        "import json, numpy as np\n"
        "from offboard_vtol import Controller\n"
        f"c = Controller.from_config({str(SCEN_B)!r})\n"
        "o = [c.update(0.1 * k, [0.1, -0.2, 0.3], np.array([0.5, 0.0, -0.1]), np.eye(3), [0.0, 0.01, 0.0],"
        " 2e-3).buffer.tolist() for k in range(3)]\n"
        "print(json.dumps(o))\n"
    )
    env = {**__import__("os").environ, "NUMBA_DISABLE_JIT": "1"}
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    got = json.loads(r.stdout.strip().splitlines()[-1])
    c = Controller.from_config(SCEN_B)
    for k in range(3):
        want = c.update(0.1 * k, np.array([0.1, -0.2, 0.3]), np.array([0.5, 0.0, -0.1]), np.eye(3),
                        np.array([0.0, 0.01, 0.0]), 2e-3).buffer  # fmt: skip
        np.testing.assert_allclose(got[k], want, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("how", ["deepcopy", "pickle"])
def test_a_copied_controller_goes_on_as_the_original_on_its_own_arrays(how):
    """copy.deepcopy and pickle copy the controller's one buffer once and rebuild its views on it:
    the copy flies on exactly as the original would, and neither touches the other's state."""
    import copy
    import pickle

    c = Controller.from_config(SCEN_B)
    x, v, R, w = np.array([1.0, 0.1, 0.0]), np.zeros(3), np.eye(3), np.zeros(3)
    for k in range(5):
        c.update(0.5 * k, x, v, R, w, 0.01)
    d = copy.deepcopy(c) if how == "deepcopy" else pickle.loads(pickle.dumps(c))
    assert d.last_reference is not c.last_reference and not np.shares_memory(d._W, c._W)
    for name in ("_R_r", "_zeta", "_prm", "_ref"):
        assert np.shares_memory(getattr(d, name), d._W), name
    assert np.shares_memory(d._out.buffer, d._W) and d._out.t == c._out.t
    for k in range(5, 10):
        a = c.update(0.5 * k, x, v, R, w, 0.01).buffer.copy()
        b = d.update(0.5 * k, x, v, R, w, 0.01).buffer
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(c.R_r, d.R_r)
    assert not np.array_equal(d.R_r, np.eye(3))  # the copy's planner moved, on its own buffer
    assert (d.projection_clamps, d.invalid_count) == (c.projection_clamps, c.invalid_count)
    o = d.update(5.0, x, v, R, w, 0.01)
    assert o is d._out and not hasattr(o, "no_such_field")


def test_a_copy_of_the_output_has_every_field_of_its_own_made_when_read():
    """``ControllerOutput.copy`` makes its views when first read (the log keeps a copy a sample and
    reads a few fields): every field equal to the original's, in the copy's own buffer, the
    original's later rewrites not seen; the scalars, pickling and unknown names as before."""
    import pickle

    from offboard_vtol.law.controller import OFFSETS, ControllerOutput

    o = ControllerOutput()
    o.buffer[:] = np.linspace(-1.0, 1.0, o.buffer.size)
    o.buffer[OFFSETS["reason"][0]] = 0.0
    c = o.copy()
    o.buffer[:] += 5.0  # the original rewritten by the next step
    for name, (off, n) in OFFSETS.items():
        got = getattr(c, name)
        want = np.linspace(-1.0, 1.0, o.buffer.size)[off : off + n]
        if n == 1:
            continue
        assert np.shares_memory(got, c.buffer) and not np.shares_memory(got, o.buffer), name
        assert got.shape == ((3, 3) if n == 9 else (n,)) and np.array_equal(got.ravel(), want), name
        assert getattr(c, name) is got  # made once
    assert c.theta_c == c.buffer[OFFSETS["theta_c"][0]]  # a scalar: a property, from the copy's buffer
    back = pickle.loads(pickle.dumps(c))
    assert np.array_equal(back.buffer, c.buffer) and np.array_equal(back.R_p, c.R_p)
    with pytest.raises(AttributeError):
        c.not_a_field  # noqa: B018
