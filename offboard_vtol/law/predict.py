"""State prediction over a known delay (ours, ``docs/law.md`` §9.5, latency compensation).

A setpoint computed at ``t`` acts at ``t + delay``; the ones sent before it are still in
flight and act in between. The law is evaluated at the state predicted to ``t + delay``
from the model and those setpoints, each held for its period (zero-order hold, as the
vehicle applies them), with the vehicle's attitude loop taken to keep the attitude error
it has now (``R_e = R R_p0^T`` and ``omega - omega_p0`` held)::

    R(s) = R_e R_p(s),  m v_dot = R(s) f_c(s) - m g e3 - b,  x_dot = v
    R(t + delay) = R_e R_p(last),  omega(t + delay) = omega_p(last) + (omega - omega_p0)

``b`` is the force the law already models (``f_ff + zeta``, world; eq:int_model).
Semi-implicit Euler in ``n_sub`` sub-steps per setpoint period.
"""

from __future__ import annotations

from numba import njit

from .geometry import mm, mmt, mv
from .jit import JIT

__all__ = ["predict_state"]


@njit(**JIT)
def predict_state(x, v, R, omega, R_p, omega_p, f_c, dts, m, g, b, n_sub):
    """Predict ``(x, v, R, omega)`` over the setpoints in flight, oldest (acting now) first.

    ``R_p`` (n, 3, 3), ``omega_p`` (n, 3), ``f_c`` (n, 3) body FLU, setpoint ``k`` held
    ``dts[k]`` [s]; the horizon is ``sum(dts)``. With ``n = 0`` the state is returned unchanged.
    """
    n = f_c.shape[0]
    if n == 0:
        return x.copy(), v.copy(), R.copy(), omega.copy()
    R_e = mmt(R, R_p[0])
    x1, v1 = x.copy(), v.copy()
    for k in range(n):
        h = dts[k] / n_sub
        Rk = mm(R_e, R_p[k])
        a = (mv(Rk, f_c[k]) - b) / m  # eq:predict
        a[2] -= g
        for _ in range(n_sub):
            v1 = v1 + h * a
            x1 = x1 + h * v1
    R1 = mm(R_e, R_p[n - 1])
    w1 = omega_p[n - 1] + (omega - omega_p[0])
    return x1, v1, R1, w1
