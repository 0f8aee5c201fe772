"""The design model (dyn4cont1-4) in continuous time with the law evaluated at every
instant, for derivative checks along a closed-loop trajectory.

State ``y = [x, v, R (9), omega, R_r (9), zeta]``; ``R_r_dot = hat(omega_r) R_r``
(eq:rel_att_dyn), ``zeta_dot`` the law's (eq:int_dyn). With the terms of ``docs/law.md``
§9 the plant is the design model with the estimated force: ``m v_dot = R f_c - m g e3 -
f_ff - zeta`` (eq:int_model), the model the law's derivatives are exact for.
"""

import numpy as np
from scipy.integrate import solve_ivp

from offboard_vtol.law.geometry import hat, vee

from .fd import central, rel_err


def unpack(y):
    return y[0:3], y[3:6], y[6:15].reshape(3, 3), y[15:18], y[18:27].reshape(3, 3)


def zeta_of(y):
    return y[27:30]


def simulate(ctrl, t0, t1, x0, v0, R0=None, w0=None, Rr0=None, zeta0=None, rtol=1e-11, atol=1e-12):
    m, g = ctrl.vehicle.mass, ctrl.g
    J = np.array(ctrl.vehicle.J)
    Jinv = np.linalg.inv(J)
    dyn = ctrl.planner == "dynamic"

    def rhs(t, y):
        x, v, R, w, Rr = unpack(y)
        o = ctrl.evaluate(t, x, v, R, w, R_r=np.ascontiguousarray(Rr), zeta=zeta_of(y))
        dy = np.empty(30)
        dy[0:3] = v
        dy[3:6] = (R @ o.f_c - o.f_ff - o.zeta) / m - np.array([0.0, 0.0, g])  # dyn4cont3, eq:int_model
        dy[27:30] = o.zeta_dot
        dy[6:15] = (R @ hat(w)).ravel()  # dyn4cont2
        dy[15:18] = Jinv @ (o.tau_c - np.cross(w, J @ w))  # dyn4cont4
        dy[18:27] = (hat(o.omega_r) @ Rr).ravel() if dyn else 0.0
        return dy

    y0 = np.concatenate(
        [
            x0,
            v0,
            (np.eye(3) if R0 is None else R0).ravel(),
            np.zeros(3) if w0 is None else w0,
            (np.eye(3) if Rr0 is None else Rr0).ravel(),
            np.zeros(3) if zeta0 is None else zeta0,
        ]
    )
    return solve_ivp(rhs, (t0, t1), y0, method="DOP853", rtol=rtol, atol=atol, dense_output=True)


def outputs_along(ctrl, sol, t):
    y = sol.sol(t)
    x, v, R, w, Rr = unpack(y)
    return ctrl.evaluate(t, x, v, R, w, R_r=np.ascontiguousarray(Rr), zeta=zeta_of(y).copy())


CHECKS = [("f_d", "f_d_dot"), ("f_d_dot", "f_d_ddot"), ("omega_c", "omega_c_dot"), ("omega_p", "omega_p_dot")]


def worst_derivative_errors(ctrl, sol, times, checks=CHECKS, h=1e-4):
    """The worst relative error of each analytic derivative against a central difference along
    ``sol`` (``(field, its derivative)`` pairs), and of ``omega_c``, ``omega_p`` against
    ``(R^T R_dot)^vee`` of ``R_c``, ``R_p``."""
    worst = {}
    for t in times:
        o = outputs_along(ctrl, sol, t)
        assert o.valid
        for f, df in checks:
            fd = central(lambda s, f=f: getattr(outputs_along(ctrl, sol, s), f).copy(), t, h)
            worst[df] = max(worst.get(df, 0.0), rel_err(getattr(o, df), fd, 1e-6))
        for R, w in (("R_c", "omega_c"), ("R_p", "omega_p")):
            Rdot = central(lambda s, R=R: getattr(outputs_along(ctrl, sol, s), R).copy(), t, h)
            worst[w] = max(worst.get(w, 0.0), rel_err(getattr(o, w), vee(getattr(o, R).T @ Rdot), 1e-6))
    return worst
