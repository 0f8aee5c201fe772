"""Tracking comparisons in process: the law (with or without the terms of ``docs/law.md`` §9)
against the PX4-structure baseline (:mod:`sim_bridge.px4_position`), over the full plant,
with an optional command delay and the law's latency compensation.

Deterministic: simulated time only. The controller runs at its rate with a zero-order
hold and sends what an offboard controller sends an autopilot: an attitude setpoint
``(R_p, omega_p, omega_p_dot)`` and a body force ``f_c``. The vehicle's attitude loop
(the law's torque eq:cont_torque with the vehicle's ``K_R``, ``K_omega``, as the bundled
autopilot runs it) turns the active setpoint into a torque at every controller period
from the current state; so with no delay the law flies exactly as in ``vtol-sim run``. A
setpoint computed at ``t`` becomes active at ``t + delay`` (a FIFO of controller
periods). With ``predict`` the law is evaluated at the state predicted to ``t + delay``
over the setpoints in flight (:func:`offboard_vtol.law.predict.predict_state`) and at
the reference of that time.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, replace

import numpy as np

from offboard_vtol import Controller
from offboard_vtol.law.attitude import torque
from offboard_vtol.law.predict import predict_state

from .hexacopter import Hexacopter
from .plant import S_R
from .px4_position import Px4PositionControl
from .settings import SimSettings, sim_settings

__all__ = ["TrackingResult", "fly_tracking", "with_mismatch", "thrust_max_body_z"]


@dataclass(frozen=True)
class TrackingResult:
    name: str
    status: str  # completed | diverged
    reason: str
    max_ex_m: float  # after settle_s
    rms_ex_m: float
    max_theta_c_deg: float  # cone angle of the commanded body force
    clip_steps: int
    integral_held_steps: int
    zeta_final: tuple  # N, world


def with_mismatch(st: SimSettings, **kw) -> SimSettings:
    """``st`` with mismatch knobs replaced (``mass_scale``, ``wind``, ...)."""
    return replace(st, mismatch=replace(st.mismatch, **kw))


def thrust_max_body_z(vehicle) -> float:
    """Thrust along body z at full command of every rotor [N] (the baseline's ``thrust_max``)."""
    r = vehicle.rotors
    return float(sum(r.k_f * r.omega_max**2 * math.cos(a) for a in r.tilt))


def fly_tracking(
    sc,
    controller: str = "law",
    gains=None,
    settings: SimSettings | None = None,
    duration: float | None = None,
    delay_s: float = 0.0,
    predict: bool = False,
    e_v_dot: str = "model",
    settle_s: float = 5.0,
    disturbance=None,
    name: str = "",
) -> TrackingResult:
    """Fly ``sc`` with ``controller`` = ``"law"`` (``gains`` or the scenario's) or ``"px4"`` (the baseline).

    ``disturbance(t) -> (f_ext_world, omega_max_scale)`` optionally perturbs the plant.
    """
    st = settings or sim_settings(sc)
    T = sc.duration if duration is None else float(duration)
    traj = sc.build_trajectory()
    veh = Hexacopter(sc.vehicle, st, g=sc.g)
    r0 = traj.sample(0.0)
    veh.reset(r0.x_d, r0.psi_d)
    dt_c, dt_p = 1.0 / st.controller_rate_hz, 1.0 / st.physics_rate_hz
    n_ctrl = int(round(T / dt_c))
    n_delay = int(round(delay_s / dt_c))
    J = np.ascontiguousarray(np.array(sc.vehicle.J, dtype=float))
    eye = np.eye(3)
    zero3 = np.zeros(3)
    hover = (np.array([0.0, 0.0, sc.vehicle.mass * sc.g]), eye, zero3, zero3)
    queue: deque = deque([hover] * n_delay)
    ctrl = base = None
    if controller == "law":
        g_ = gains or sc.gains
        ctrl = Controller(sc.vehicle, g_, traj, planner=sc.planner, g=sc.g, e_v_dot=e_v_dot)
    elif controller == "px4":
        base = Px4PositionControl(sc.vehicle.mass, thrust_max_body_z(sc.vehicle), g=sc.g)
        g_ = sc.gains
    else:
        raise ValueError(f"controller must be 'law' or 'px4', not {controller!r}")
    K_R, K_w = np.ascontiguousarray(g_.K_R), np.ascontiguousarray(g_.K_omega)  # the vehicle's attitude loop
    om0 = veh.nominal.omega_max
    err2, n_err, e_max, th_max = 0.0, 0, 0.0, 0.0
    status, reason = "completed", ""
    mask = 0
    for k in range(n_ctrl + 1):
        t = k * dt_c
        if disturbance is not None:
            f_ext, scale = disturbance(t)
            veh.f_ext[:] = f_ext
            veh.nominal.omega_max = om0 * scale
        x, v, R, w = veh.measured()
        ref = traj.sample(t)
        e = float(np.linalg.norm(veh.x - ref.x_d))
        if t >= settle_s - 1e-9:
            err2 += e * e
            n_err += 1
            e_max = max(e_max, e)
        if ctrl is not None:
            t_c, xc, vc, Rc, wc = t, x, v, R, w
            acc = veh.acceleration() if e_v_dot == "measured" else None
            if predict and n_delay:
                b = ctrl.zeta + (ctrl._out.f_ff if k else zero3)
                xc, vc, Rc, wc = predict_state(
                    x,
                    v,
                    R,
                    w,
                    np.array([q[1] for q in queue]),
                    np.array([q[2] for q in queue]),
                    np.array([q[0] for q in queue]),
                    np.full(len(queue), dt_c),
                    sc.vehicle.mass,
                    sc.g,
                    b,
                    2,
                )
                t_c = t + n_delay * dt_c
            o = ctrl.update(t_c, xc, vc, Rc, wc, dt_c, acc, saturated=mask != 0)
            if not o.valid:
                status, reason = "diverged", f"controller output invalid at t = {t:.3f} s: {o.reason}"
                break
            queue.append((o.f_c.copy(), o.R_p.copy(), o.omega_p.copy(), o.omega_p_dot.copy()))
        else:
            assert base is not None
            T_n, R_sp = base.update(x, v, ref.x_d, ref.v_d, ref.a_d, ref.psi_d, dt_c)
            queue.append((np.array([0.0, 0.0, T_n]), R_sp, zero3, zero3))
        f_c, R_p, w_p, w_p_dot = queue.popleft()
        tau_c, _, _, _ = torque(R, w, R_p, w_p, w_p_dot, J, K_R, K_w)  # eq:cont_torque, on board
        th_max = max(th_max, math.degrees(math.atan2(math.hypot(f_c[0], f_c[1]), f_c[2])))
        mask = veh.command_wrench(f_c, tau_c)
        if k == n_ctrl:
            break
        veh.advance(dt_c, dt_p)
        if not np.all(np.isfinite(veh.s)) or veh.s[S_R + 8] < 0.0 or float(np.linalg.norm(veh.x - ref.x_d)) > 50:
            status, reason = "diverged", f"state lost at t = {t + dt_c:.3f} s"
            break
    return TrackingResult(
        name=name or controller,
        status=status,
        reason=reason,
        max_ex_m=e_max,
        rms_ex_m=math.sqrt(err2 / max(n_err, 1)),
        max_theta_c_deg=th_max,
        clip_steps=veh.clip_steps,
        integral_held_steps=ctrl.integral_held if ctrl is not None else 0,
        zeta_final=tuple(float(z) for z in ctrl.zeta) if ctrl is not None else (0.0, 0.0, 0.0),
    )
