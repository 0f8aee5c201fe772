"""The control law of Invernizzi, Lovera, Zaccarian as one object: :class:`Controller`.

State, reference and time go in; a command and a validity flag come out.
No I/O, no clock. The order of computation (``docs/law.md``):

1. ``e_x = x - x_d``, ``e_v = v - v_d`` (eq:pos_err);
2. ``beta(e_x, e_v)`` (eq:betadef) and ``f_d = beta + m (v_d_dot + g e3)`` (eq:des_force);
3. ``R_c(f_d, psi_d)`` (eq:quad_rot_mat), ``R_p = R_c R_r`` (eq:ref_att_decomp);
4. ``c(R_e)`` (prop:scaling_funct) and ``f_c = c R_p^T f_d`` (eq:cont_force);
5. ``e_v_dot``: from the design model ``m e_v_dot = R f_c - m (v_d_dot + g e3)``
   (pos_err_dyn2_1) or from a measured acceleration; ``f_d_dot``;
6. ``omega_c`` (eq:quad_ang_vel) and the planner's ``omega_p`` (eq:planner_ang_vel);
7. ``c_dot``, ``f_c_dot``, ``m e_v_ddot = R (omega x f_c + f_c_dot) - m v_d_ddot``
   (always the design model: no jerk is measured), ``f_d_ddot = beta_ddot + m v_d_dddot``;
8. ``omega_c_dot`` (eq:quad_ang_acc), ``omega_p_dot`` (eq:planner_ang_acc);
9. ``tau_c`` (eq:cont_torque).

The jerk of the reference is ``v_d_ddot``; ``v_d_dddot``, the snap, enters only
``f_d_ddot`` (``docs/law.md`` explains the slip this avoids). The finite-difference
tests pin this down.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from numba import njit

from .attitude import thrust_frame3, thrust_frame_jet3, torque3
from .drag import drag_jet3, hover_induced_coefficient
from .integral import integral_jet3, integral_rate3
from .jit import JIT
from .planner import advance_relative3, planner_accelerations3, planner_rates3, static_planner3
from .reference import REF_A, REF_J, REF_PSI, REF_RD, REF_S, REF_SIZE, REF_V, REF_WD, REF_WD_DOT, REF_X
from .scaling import scaling3, scaling_dot3
from .stabilizer import beta_jet_at3, beta_sats3
from .trajectories import kind_code, reference_kernel
from .vec3 import add, col, cross, div, m33, m33_at, mm, mtv, mv, norm, put3, put33, scale, sub, t3

__all__ = ["Controller", "ControllerOutput", "KernelArrays", "REASONS", "control_law", "control_step", "update_step"]

# ----------------------------------------------------------------------------- layouts
# parameter vector (packed once from the frozen dataclasses)
P_M, P_G, P_ELL, P_KD, P_L1, P_L2, P_K1, P_K2, P_EPS, P_THM, P_ETA, P_DYN, P_FMIN = range(13)
# terms beyond the paper (docs/law.md §9): P_INT, P_DRAG switch them on (0: the paper's law)
P_INT, P_KI, P_DX, P_DY, P_DZ, P_RHO, P_DRAG, P_CD, P_CH = range(13, 22)
P_SIZE = 22

# output buffer: name -> (offset, shape)
_LAYOUT = [
    ("f_c", 3),
    ("tau_c", 3),
    ("f_d", 3),
    ("f_d_dot", 3),
    ("f_d_ddot", 3),
    ("R_p", 9),
    ("omega_p", 3),
    ("omega_p_dot", 3),
    ("R_c", 9),
    ("omega_c", 3),
    ("omega_c_dot", 3),
    ("e_x", 3),
    ("e_v", 3),
    ("e_v_dot", 3),
    ("e_R", 3),
    ("e_omega", 3),
    ("omega_r", 3),
    ("theta_e", 1),
    ("c", 1),
    ("c_dot", 1),
    ("theta_c", 1),
    ("proj_w", 1),
    ("zeta", 3),
    ("zeta_dot", 3),
    ("f_ff", 3),
    ("valid", 1),
    ("reason", 1),
]
OFFSETS: dict[str, tuple[int, int]] = {}
_o = 0
for _name, _n in _LAYOUT:
    OFFSETS[_name] = (_o, _n)
    _o += _n
OUT_SIZE = _o
(
    O_FC,
    O_TAU,
    O_FD,
    O_FD1,
    O_FD2,
    O_RP,
    O_WP,
    O_WP1,
    O_RC,
    O_WC,
    O_WC1,
    O_EX,
    O_EV,
    O_EV1,
    O_ER,
    O_EW,
    O_WR,
    O_THE,
    O_C,
    O_C1,
    O_THC,
    O_PW,
    O_ZETA,
    O_ZETA1,
    O_FFF,
    O_VALID,
    O_REASON,
) = (OFFSETS[n][0] for n, _ in _LAYOUT)

# a controller's arrays in one buffer, so that Controller.update hands the compiled law one
# array for all of them (numba unboxes each array argument, about 0.3 us apiece): name -> offset
W_PRM = 0  # (P_SIZE,) parameters
W_MATS = W_PRM + P_SIZE  # (3, 3, 3) J, K_R, K_omega
W_RR = W_MATS + 27  # (3, 3) the planner state R_r
W_ZETA = W_RR + 9  # (3,) the integral state zeta [N]
W_ACC = W_ZETA + 3  # (3,) the measured acceleration of this call [m/s^2, world]
W_REF = W_ACC + 3  # (REF_SIZE,) the reference
W_OUT = W_REF + REF_SIZE  # (OUT_SIZE,) the output
W_CLAMPS = W_OUT + OUT_SIZE  # count of projection clamps (b_r3 put back on the cone)
W_INVALID = W_CLAMPS + 1  # count of invalid outputs
W_SIZE = W_INVALID + 1
# update_step's flags
F_ACC = 1  # e_v_dot from the measured acceleration in W_ACC
F_HOLD = 2  # a saturated rotor holds the integral

REASONS = {
    0: "ok",
    1: "non-finite input (state or reference)",
    2: "|f_d| below f_min: the desired force is near zero (prop:goodR_c)",
    3: "b_c3 parallel to the heading b_d: R_c undefined (prop:goodR_c)",
    4: "non-finite output",
}


@njit(**JIT)
def _finite(a):
    for v in a.flat:
        if not math.isfinite(v):
            return False
    return True


@njit(**JIT)
def _finite_head(out, n):
    for k in range(n):
        if not math.isfinite(out[k]):
            return False
    return True


@njit(**JIT)
def _at3(buf, o):
    return (buf[o], buf[o + 1], buf[o + 2])


@njit(**JIT)
def _mat_k(mats, k):
    """``mats[k]`` (a (3, 3, 3) stack) as row tuples."""
    return (
        (mats[k, 0, 0], mats[k, 0, 1], mats[k, 0, 2]),
        (mats[k, 1, 0], mats[k, 1, 1], mats[k, 1, 2]),
        (mats[k, 2, 0], mats[k, 2, 1], mats[k, 2, 2]),
    )


@njit(inline="always", **JIT)  # inlined: its 11 arrays cost no reference counts per call
def control_law(x_in, v_in, R_in, omega_in, acc, has_acc, ref, prm, mats, R_r_in, zeta, hold, out):
    """Evaluate the law at one instant; writes :data:`OFFSETS` fields into ``out``.

    ``mats = [J, K_R, K_omega]`` (3, 3, 3). ``R_r`` and the integral state ``zeta``
    [N, world] are read, not changed; ``hold`` freezes the integral (``zeta_dot = 0``).
    Returns the reason code (0 when valid). The arithmetic runs on tuples (:mod:`.vec3`):
    nothing is allocated between reading the inputs and writing ``out``.
    """
    out[O_VALID] = 0.0
    if not (
        _finite(x_in)
        and _finite(v_in)
        and _finite(R_in)
        and _finite(omega_in)
        and _finite(ref)
        and _finite(R_r_in)
        and _finite(zeta)
        and (not has_acc or _finite(acc))
    ):
        for k in range(O_VALID):
            out[k] = np.nan
        out[O_REASON] = 1.0
        return 1
    m, g = prm[P_M], prm[P_G]
    J, K_R, K_omega = _mat_k(mats, 0), _mat_k(mats, 1), _mat_k(mats, 2)
    x, v, omega, R, R_r = t3(x_in), t3(v_in), t3(omega_in), m33(R_in), m33(R_r_in)
    x_d, v_d, a_d = _at3(ref, REF_X), _at3(ref, REF_V), _at3(ref, REF_A)
    j_d, s_d = _at3(ref, REF_J), _at3(ref, REF_S)
    psi, psi_dot, psi_ddot = ref[REF_PSI], ref[REF_PSI + 1], ref[REF_PSI + 2]
    R_d = m33_at(ref, REF_RD)
    omega_d, omega_d_dot = _at3(ref, REF_WD), _at3(ref, REF_WD_DOT)
    l1, l2, k1, k2 = prm[P_L1], prm[P_L2], prm[P_K1], prm[P_K2]
    dynamic = prm[P_DYN] > 0.5
    use_int = prm[P_INT] > 0.5
    use_drag = prm[P_DRAG] > 0.5
    terms = use_int or use_drag
    zero3 = (0.0, 0.0, 0.0)
    # the terms beyond the paper (docs/law.md §9): f_ff(t) and zeta, and their jets
    f_ff, f_ff_dot, f_ff_ddot = zero3, zero3, zero3
    if use_drag:
        f_ff, f_ff_dot, f_ff_ddot = drag_jet3(v_d, a_d, j_d, prm[P_CD], prm[P_CH])  # eq:drag_ff
    z = t3(zeta) if use_int else zero3
    D = (prm[P_DX], prm[P_DY], prm[P_DZ])

    e_x = sub(x, x_d)  # eq:pos_err
    e_v = sub(v, v_d)
    sats = beta_sats3(e_x, e_v, l1, l2, k1, k2)  # the saturations of eq:betadef, shared by the jets below
    beta0, beta1, _ = beta_jet_at3(sats, e_v, zero3, zero3, l1, l2, k1, k2)
    g_e3 = (0.0, 0.0, g)
    f_d = add(beta0, scale(m, add(a_d, g_e3)))  # eq:des_force
    if terms:
        f_d = add(add(f_d, f_ff), z)  # eq:int_force
    put3(out, O_FD, f_d)
    put3(out, O_EX, e_x)
    put3(out, O_EV, e_v)
    R_c, n_fd, n_k = thrust_frame3(f_d, psi)
    if n_fd < prm[P_FMIN]:
        out[O_REASON] = 2.0
        return 2
    if n_k < 1e-6:
        out[O_REASON] = 3.0
        return 3
    R_p = mm(R_c, R_r)  # eq:ref_att_decomp
    c, theta_e = scaling3(col(R, 2), col(R_p, 2), prm[P_ELL])  # prop:scaling_funct
    Rp_fd = mtv(R_p, f_d)
    f_c = scale(c, Rp_fd)  # eq:cont_force
    z_dot = zero3
    if use_int:
        z_dot, _ = integral_rate3(z, beta0, c, prm[P_KI], D, prm[P_RHO], l2, hold)  # eq:int_dyn
    if has_acc:
        e_v_dot = sub(t3(acc), a_d)
    else:
        e_v_dot = sub(sub(div(mv(R, f_c), m), g_e3), a_d)  # pos_err_dyn2_1
        if terms:
            e_v_dot = sub(e_v_dot, div(add(f_ff, z), m))  # eq:int_model
    beta0, beta1, _ = beta_jet_at3(sats, e_v, e_v_dot, zero3, l1, l2, k1, k2)
    f_d_dot = add(beta1, scale(m, j_d))
    if terms:
        f_d_dot = add(add(f_d_dot, f_ff_dot), z_dot)
    # first pass: omega_c (needs f_d_dot only), then omega_p; R_c and omega_c are the second
    # pass's too (the jet's value and first derivative do not read f_d_ddot), so are the planner's rates
    _, omega_c, _, _ = thrust_frame_jet3(f_d, f_d_dot, zero3, psi, psi_dot, psi_ddot)
    delta = math.sin(prm[P_THM])
    if dynamic:
        rates = planner_rates3(R_r, R_c, omega_c, R_d, omega_d, prm[P_KD], delta, prm[P_EPS], prm[P_ETA])
        omega_p = rates[8]  # eq:planner_ang_vel
    else:
        rates = (zero3, (zero3, zero3, zero3), zero3, zero3, zero3, zero3, zero3, 0.0, zero3)  # unused
        omega_p = mtv(R_r, omega_c)
    c_dot = scaling_dot3(R, omega, R_p, omega_p, prm[P_ELL])
    f_c_dot = add(sub(scale(c_dot, Rp_fd), scale(c, cross(omega_p, Rp_fd))), scale(c, mtv(R_p, f_d_dot)))
    e_v_ddot = sub(div(mv(R, add(cross(omega, f_c), f_c_dot)), m), j_d)
    if terms:
        e_v_ddot = sub(e_v_ddot, div(add(f_ff_dot, z_dot), m))  # eq:int_model
    _, _, beta2 = beta_jet_at3(sats, e_v, e_v_dot, e_v_ddot, l1, l2, k1, k2)
    f_d_ddot = add(beta2, scale(m, s_d))
    if terms:
        z_ddot = zero3
        if use_int:
            _, z_ddot = integral_jet3(z, beta0, beta1, c, c_dot, prm[P_KI], D, prm[P_RHO], l2, hold)  # eq:int_dyn2
        f_d_ddot = add(add(f_d_ddot, f_ff_ddot), z_ddot)
    R_c, omega_c, omega_c_dot, _ = thrust_frame_jet3(f_d, f_d_dot, f_d_ddot, psi, psi_dot, psi_ddot)
    if dynamic:
        R_p, omega_p, omega_p_dot, omega_r, w = planner_accelerations3(
            rates, omega_c, omega_c_dot, R_d, omega_d, omega_d_dot, R_r, prm[P_KD], delta, prm[P_EPS], prm[P_ETA]
        )
    else:
        R_p, omega_p, omega_p_dot = static_planner3(R_c, omega_c, omega_c_dot, R_r)
        omega_r = zero3
        w = 0.0
    tau_c, R_e, e_R, e_omega = torque3(R, omega, R_p, omega_p, omega_p_dot, J, K_R, K_omega)
    nf = norm(f_c)
    theta_c = math.atan2(math.sqrt(f_c[0] * f_c[0] + f_c[1] * f_c[1]), f_c[2])
    put3(out, O_FC, f_c)
    put3(out, O_TAU, tau_c)
    put3(out, O_FD1, f_d_dot)
    put3(out, O_FD2, f_d_ddot)
    put33(out, O_RP, R_p)
    put3(out, O_WP, omega_p)
    put3(out, O_WP1, omega_p_dot)
    put33(out, O_RC, R_c)
    put3(out, O_WC, omega_c)
    put3(out, O_WC1, omega_c_dot)
    put3(out, O_EV1, e_v_dot)
    put3(out, O_ER, e_R)
    put3(out, O_EW, e_omega)
    put3(out, O_WR, omega_r)
    put3(out, O_ZETA, z)
    put3(out, O_ZETA1, z_dot)
    put3(out, O_FFF, f_ff)
    out[O_THE] = theta_e
    out[O_C] = c
    out[O_C1] = c_dot
    out[O_THC] = theta_c
    out[O_PW] = w
    if not (_finite_head(out, O_VALID) and nf > 0.0):
        out[O_REASON] = 4.0
        return 4
    out[O_VALID] = 1.0
    out[O_REASON] = 0.0
    return 0


@njit(inline="always", **JIT)  # (inlined, as control_law)
def control_step(t, x, v, R, omega, acc, has_acc, traj_ref, prm, mats, R_r, zeta, hold, dt, out):
    """:func:`control_law` at the current ``R_r`` and ``zeta``, then both advanced by ``dt`` in place.

    Returns ``(reason, clamped)``. Neither the planner nor the integral moves on an invalid output.
    """
    reason = control_law(x, v, R, omega, acc, has_acc, traj_ref, prm, mats, R_r, zeta, hold, out)
    clamped = 0
    if reason == 0 and dt > 0.0 and prm[P_INT] > 0.5:
        for i in range(3):  # explicit Euler of eq:int_dyn, kept inside its box
            D_i = prm[P_DX + i]
            zeta[i] = min(D_i, max(-D_i, zeta[i] + dt * out[O_ZETA1 + i]))
    if reason == 0 and prm[P_DYN] > 0.5 and dt > 0.0:
        R_next, clamped, _ = advance_relative3(
            _at3(out, O_WR),  # omega_r at R_r: the law's own (the same inputs)
            m33(R_r),
            m33_at(out, O_RC),
            _at3(out, O_WC),
            m33_at(traj_ref, REF_RD),
            _at3(traj_ref, REF_WD),
            prm[P_KD],
            prm[P_THM],
            prm[P_EPS],
            prm[P_ETA],
            dt,
        )
        for i in range(3):
            r = R_next[i]
            R_r[i, 0], R_r[i, 1], R_r[i, 2] = r[0], r[1], r[2]
    return reason, clamped


UPDATE_STEP_SIGNATURE = (
    "int64(float64, float64, int64, int64, float64[::1], float64[::1], float64[:, ::1], "
    "float64[::1], float64[::1], float64[::1])"
)


@njit(**JIT)
def update_step(t, dt, flags, code, x, v, R, omega, W, tp):
    """:meth:`Controller.update` in one compiled call: the reference of the trajectory of kind
    ``code`` (``trajectories.KIND_CODES``; -1: already in ``W``'s reference) with parameters
    ``tp``, then :func:`control_step` on the controller's arrays in ``W`` (``W_*``).

    Its one signature (:data:`UPDATE_STEP_SIGNATURE`, C-contiguous float64 arrays) is compiled
    by the first :class:`Controller` (:func:`_ready_update_step`), not at import; other arrays
    then raise ``TypeError`` and compile nothing. Returns the reason code (0: valid; -1: a state
    array of the wrong shape, nothing evaluated) and counts clamps and invalid outputs in ``W``.
    """
    return update_kernel(t, dt, flags, code, x, v, R, omega, W, tp)


@njit(**JIT)
def update_kernel(t, dt, flags, code, x, v, R, omega, W, tp):
    """:func:`update_step`'s body, for other compiled code to call on its own arrays (the daemon's
    whole cycle, ``app/cycle.py``): the same numbers, compiled for whatever array kinds it gets."""
    if x.shape[0] != 3 or v.shape[0] != 3 or omega.shape[0] != 3 or R.shape[0] != 3 or R.shape[1] != 3:
        return -1
    ref = W[W_REF:W_OUT]
    if code >= 0:
        reference_kernel(code, t, tp, ref)
    reason, clamped = control_step(
        t,
        x,
        v,
        R,
        omega,
        W[W_ACC:W_REF],
        (flags & F_ACC) != 0,
        ref,
        W[W_PRM:W_MATS],
        W[W_MATS:W_RR].reshape((3, 3, 3)),
        W[W_RR:W_ZETA].reshape((3, 3)),
        W[W_ZETA:W_ACC],
        (flags & F_HOLD) != 0,
        dt,
        W[W_OUT:W_CLAMPS],
    )
    W[W_CLAMPS] += clamped
    if reason != 0:
        W[W_INVALID] += 1.0
    return reason


def _ready_update_step() -> None:
    """Compile (or load from the cache) :func:`update_step`'s one signature, then allow no other.
    Nothing to do with ``NUMBA_DISABLE_JIT=1`` (every kernel plain Python)."""
    if hasattr(update_step, "disable_compile") and not update_step.signatures:
        update_step.compile(UPDATE_STEP_SIGNATURE)
        update_step.disable_compile()


# ----------------------------------------------------------------------------- python API
class ControllerOutput:
    """The law's output at one instant; every field a view into one buffer.

    The same object is rewritten by the next ``update``; call :meth:`copy` to keep one.
    Frames: ``f_c``, ``tau_c``, ``omega_*``, ``e_omega`` in body (FLU) or the
    planner frame; ``f_d``, ``e_x``, ``e_v``, ``e_v_dot`` in the world (ENU).
    Units: N, N m, rad, rad/s, rad/s^2, m, m/s.
    """

    __slots__ = tuple(name for name, (_o, n) in OFFSETS.items() if n > 1) + ("buffer", "t")

    def __init__(self, buffer: np.ndarray | None = None, t: float = math.nan, lazy: bool = False):
        """``lazy``: each field's view made when first read (:meth:`copy`'s, most of whose fields
        are never read), else all of them now."""
        self.buffer = np.zeros(OUT_SIZE) if buffer is None else buffer
        self.t = t
        if lazy:
            return
        for name, (o, n) in OFFSETS.items():
            if n == 1:
                continue
            view = self.buffer[o : o + n]
            object.__setattr__(self, name, view.reshape(3, 3) if n == 9 else view)

    def __getattr__(self, name: str) -> Any:  # a field not made yet (lazy): its view, kept
        on = OFFSETS.get(name)
        if on is None or on[1] == 1:  # not a field (the scalars are properties on the class)
            raise AttributeError(name)
        o, n = on
        view = self.buffer[o : o + n]
        if n == 9:
            view = view.reshape(3, 3)
        object.__setattr__(self, name, view)
        return view

    def __reduce__(self):  # the views are rebuilt on the copied buffer, not copied one by one
        return (ControllerOutput, (self.buffer, self.t))

    @property
    def reason_code(self) -> int:
        return int(self.buffer[OFFSETS["reason"][0]])

    def copy(self) -> ControllerOutput:
        return ControllerOutput(self.buffer.copy(), self.t, lazy=True)

    def as_dict(self) -> dict:
        d: dict = {"t": self.t}
        for name in OFFSETS:
            val = getattr(self, name)
            d[name] = val.copy() if isinstance(val, np.ndarray) else val
        return d


def _scalar(name: str, o: int) -> property:
    """A scalar field of :class:`ControllerOutput`, read live from its buffer (a property: one lookup
    on the class, where an unset slot and ``__getattr__`` cost an exception each read)."""
    if name == "valid":
        return property(lambda self: bool(self.buffer[o] > 0.5), doc="the law's output is usable")
    if name == "reason":
        return property(lambda self: REASONS[int(self.buffer[o])], doc="why it is not (REASONS)")
    return property(lambda self: float(self.buffer[o]), doc=f"{name} (buffer[{o}])")


for _name, (_o, _n) in OFFSETS.items():
    if _n == 1:
        setattr(ControllerOutput, _name, _scalar(_name, _o))


class KernelArrays(NamedTuple):
    """What :func:`control_step` works on for one :class:`Controller`: its own arrays, shared
    (not copied), so a compiled caller (``sim_bridge.closed_loop``) advances the controller's
    planner and integral state as ``update`` would."""

    prm: np.ndarray  # (P_SIZE,) parameters
    mats: np.ndarray  # (3, 3, 3): J, K_R, K_omega
    R_r: np.ndarray  # (3, 3) planner state
    zeta: np.ndarray  # (3,) integral state [N]
    ref: np.ndarray  # (REF_SIZE,) the reference buffer
    out: np.ndarray  # (OUT_SIZE,) the output buffer (:class:`ControllerOutput`'s)
    traj_kernel: Any  # the trajectory's compiled kernel, called as kernel(t, *traj_args, ref)
    traj_args: tuple
    traj_code: int  # its code for trajectories.reference_kernel(code, t, traj_args[0], ref); -1: none
    holds: bool  # a saturated rotor holds the integral
    measured_acc: bool  # e_v_dot from a measured acceleration


_NO_PARAMS = np.zeros(0)  # update_step's trajectory parameters when the reference is sampled first


def _as3(a, name):
    a = np.ascontiguousarray(a, dtype=float)
    if a.shape != (3,):
        raise ValueError(f"{name} must have shape (3,), got {a.shape}")
    return a


class _BufferCount:
    """An integer counter of a :class:`Controller` kept in its buffer at ``offset`` (``W_*``),
    where :func:`update_step` counts it; settable (the compiled loop adds its own counts)."""

    def __init__(self, offset: int, doc: str):
        self.offset, self.__doc__ = offset, doc

    def __get__(self, obj, owner=None):
        return self if obj is None else int(obj._W[self.offset])

    def __set__(self, obj, n: int) -> None:
        obj._W[self.offset] = n


class Controller:
    """Priority-oriented trajectory tracking (Invernizzi, Lovera, Zaccarian).

    Parameters
    ----------
    vehicle : offboard_vtol.config.Vehicle
        mass, inertia and force cone ``theta_M`` (0: coplanar rotors).
    gains : offboard_vtol.config.Gains
    trajectory : offboard_vtol.trajectories.Trajectory
    planner : {"static", "dynamic"}
        static for coplanar rotors, dynamic (with ``Proj_G``) for a force cone.
    g : float
        gravity [m/s^2].
    e_v_dot : {"model", "measured"}
        the source of ``e_v_dot`` in ``f_d_dot``: ``"model"`` takes it from the design
        model unless a measured ``acc`` is passed; ``"measured"`` requires ``acc`` on
        every call (a ``ValueError`` otherwise: a measured-acceleration controller never
        falls back to the model silently).

    Notes
    -----
    ``update(t, x, v, R, omega, dt, acc=None)`` evaluates the law at time ``t``
    with the planner state ``R_r`` held, then advances ``R_r`` by ``dt``.
    State in the paper's frame (world ENU, body FLU, ``R = R_world_body``).
    ``acc`` is the measured world acceleration ``v_dot`` [m/s^2]; without it
    ``e_v_dot`` comes from the design model (``docs/law.md``, "Order of computation").
    """

    def __init__(self, vehicle, gains, trajectory, planner: str = "static", g: float = 9.81, e_v_dot: str = "model"):
        if planner not in ("static", "dynamic"):
            raise ValueError(f"planner must be 'static' or 'dynamic', not {planner!r}")
        if planner == "dynamic" and vehicle.theta_M <= 0:
            raise ValueError("the dynamic planner needs a vehicle with theta_M > 0")
        if e_v_dot not in ("model", "measured"):
            raise ValueError(f"e_v_dot must be 'model' or 'measured', not {e_v_dot!r}")
        self.vehicle, self.gains, self.trajectory = vehicle, gains, trajectory
        self.planner, self.g, self.e_v_dot_source = planner, g, e_v_dot
        # every array the law works on, as views of one buffer (W_*): update_step takes it whole
        self._W = np.zeros(W_SIZE)
        self._bind_views()
        prm = self._prm
        prm[P_M], prm[P_G], prm[P_ELL], prm[P_KD] = vehicle.mass, g, gains.ell, gains.k_d
        prm[P_L1], prm[P_L2], prm[P_K1], prm[P_K2] = gains.lambda_1, gains.lambda_2, gains.k_1, gains.k_2
        prm[P_EPS], prm[P_THM], prm[P_ETA] = gains.eps, vehicle.theta_M, gains.eta
        prm[P_DYN], prm[P_FMIN] = (1.0 if planner == "dynamic" else 0.0), gains.f_min
        terms = getattr(gains, "terms", None)
        self.terms = terms
        if terms is not None and terms.integral is not None:
            prm[P_INT], prm[P_KI], prm[P_RHO] = 1.0, terms.integral.rate, terms.integral.leak_from
            prm[P_DX], prm[P_DY], prm[P_DZ] = terms.integral.bound
        if terms is not None and terms.drag_feedforward:
            aero = vehicle.aero
            prm[P_DRAG], prm[P_CD] = 1.0, aero.c_d
            prm[P_CH] = hover_induced_coefficient(aero.c_I, vehicle.rotors.count, vehicle.mass, g)
        # a saturated rotor holds the integral (eq:int_dyn) when the integral says so
        self._holds = terms is not None and terms.integral is not None and bool(terms.integral.hold_on_saturation)
        self.integral_held = 0  # controller steps with the integral held (a rotor saturated)
        self._mats[:] = np.stack([vehicle.J, gains.K_R, gains.K_omega])
        self._R_r[:] = np.eye(3)
        self._acc0 = np.zeros(3)
        self._measured = e_v_dot == "measured"
        self._traj_kernel, self._traj_args = trajectory.kernel, trajectory.args
        self._code = kind_code(trajectory)
        _ready_update_step()
        self._tp = trajectory.args[0] if self._code >= 0 else _NO_PARAMS

    _VIEWS = ("_prm", "_mats", "_R_r", "_zeta", "_acc", "_ref", "_out")

    def _bind_views(self) -> None:
        """The named views of the buffer ``_W`` (``W_*``)."""
        W = self._W
        self._prm = W[W_PRM:W_MATS]
        self._mats = W[W_MATS:W_RR].reshape(3, 3, 3)
        self._R_r = W[W_RR:W_ZETA].reshape(3, 3)
        self._zeta = W[W_ZETA:W_ACC]
        self._acc = W[W_ACC:W_REF]
        self._ref = W[W_REF:W_OUT]
        self._out = ControllerOutput(W[W_OUT:W_CLAMPS])

    def __getstate__(self) -> dict:  # copy and pickle the buffer once; the views are rebuilt on it
        state = {k: v for k, v in self.__dict__.items() if k not in self._VIEWS}
        state["_out_t"] = self._out.t
        return state

    def __setstate__(self, state: dict) -> None:
        state = dict(state)
        t = state.pop("_out_t")
        self.__dict__.update(state)
        self._bind_views()
        self._out.t = t
        _ready_update_step()

    def kernel_arrays(self) -> KernelArrays:
        """The arrays the compiled law works on (shared with this controller; see :class:`KernelArrays`)."""
        return KernelArrays(
            self._prm,
            self._mats,
            self._R_r,
            self._zeta,
            self._ref,
            self._out.buffer,
            self._traj_kernel,
            self._traj_args,
            self._code,
            self._holds,
            self._measured,
        )

    # -- planner state -------------------------------------------------------------
    @property
    def R_r(self) -> np.ndarray:
        """The planner's relative attitude ``R_r`` (a copy)."""
        return self._R_r.copy()

    @R_r.setter
    def R_r(self, value) -> None:
        R = np.array(value, dtype=float)
        if R.shape != (3, 3) or not np.all(np.isfinite(R)):
            raise ValueError("R_r must be a finite 3x3 matrix")
        if np.abs(R.T @ R - np.eye(3)).max() > 1e-6 or np.linalg.det(R) < 0:
            raise ValueError("R_r must be a rotation matrix")
        if self.planner == "dynamic" and R[2, 2] < math.cos(self.vehicle.theta_M) - 1e-9:
            raise ValueError("R_r e3 must lie in the force cone (e3 . R_r e3 >= cos theta_M)")
        self._R_r[:, :] = R

    @property
    def zeta(self) -> np.ndarray:
        """The integral state ``zeta`` [N, world ENU] (a copy; zero unless ``terms.integral``)."""
        return self._zeta.copy()

    @zeta.setter
    def zeta(self, value) -> None:
        z = _as3(value, "zeta")
        if not np.all(np.isfinite(z)):
            raise ValueError("zeta must be finite")
        D = self._prm[P_DX : P_DZ + 1]
        if self._prm[P_INT] > 0.5 and np.any(np.abs(z) > D):
            raise ValueError(f"zeta must lie in its box |zeta_i| <= {D.tolist()} N")
        self._zeta[:] = z

    @property
    def integral_bound(self) -> np.ndarray:
        """``D`` [N] of the integral's box (zeros when the integral is off)."""
        return self._prm[P_DX : P_DZ + 1].copy()

    # -- counters (kept in the buffer, so the compiled update counts them) -----------------------
    projection_clamps = _BufferCount(W_CLAMPS, "Times the planner put ``b_r3`` back on the cone.")
    invalid_count = _BufferCount(W_INVALID, "Calls of :meth:`update` whose output was invalid.")

    def reset(self) -> None:
        self._R_r[:, :] = np.eye(3)
        self._zeta[:] = 0.0
        self.integral_held = 0
        self.projection_clamps = 0
        self.invalid_count = 0

    # -- the law -------------------------------------------------------------------
    @property
    def last_reference(self) -> np.ndarray:
        """The reference buffer of the last ``update`` (see :mod:`offboard_vtol.reference`)."""
        return self._ref

    def reference(self, t: float, out: np.ndarray | None = None) -> np.ndarray:
        """The reference buffer at ``t`` (see :mod:`offboard_vtol.reference`), in ``out`` if given
        (else in the controller's own buffer, :attr:`last_reference`)."""
        buf = self._ref if out is None else out
        self._traj_kernel(float(t), *self._traj_args, buf)
        return buf

    def _check_acc(self, acc) -> bool:
        if acc is None and self._measured:
            raise ValueError("this controller's e_v_dot is 'measured': pass the measured world acceleration acc")
        return acc is not None

    def _inputs(self, x, v, R, omega, acc) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool]:
        """The state as the kernels take it: contiguous float64, shapes checked, ``(.., acc, has_acc)``."""
        has_acc = self._check_acc(acc)
        return (
            _as3(x, "x"),
            _as3(v, "v"),
            np.ascontiguousarray(R, dtype=float),
            _as3(omega, "omega"),
            _as3(acc, "acc") if has_acc else self._acc0,
            has_acc,
        )

    def update(self, t, x, v, R, omega, dt, acc=None, saturated: bool = False) -> ControllerOutput:
        """Evaluate at ``t`` and advance the planner (and the integral) by ``dt`` [s]; returns the output.

        ``saturated``: a rotor was saturated at the last command; with the integral's
        ``hold_on_saturation`` it is held for this step (eq:int_dyn, no windup).
        One compiled call (:func:`update_step`) when the state arrives as float64 arrays;
        anything else array-like is converted and checked first.
        """
        flags = 0
        if acc is not None:
            self._acc[:] = _as3(acc, "acc")
            flags = F_ACC
        elif self._measured:
            self._check_acc(acc)
        if saturated and self._holds:
            flags |= F_HOLD
            self.integral_held += 1
        t = float(t)
        if self._code < 0:  # a trajectory kernel not known by code: its sample first
            self._traj_kernel(t, *self._traj_args, self._ref)
        try:
            reason = update_step(t, float(dt), flags, self._code, x, v, R, omega, self._W, self._tp)
        except (TypeError, AttributeError):  # not C-contiguous float64 arrays (lists, views, integers;
            # AttributeError: a list has no shape when NUMBA_DISABLE_JIT=1): convert once
            x, v, R, omega, _, _ = self._inputs(x, v, R, omega, self._acc)
            reason = update_step(t, float(dt), flags, self._code, x, v, R, omega, self._W, self._tp)
        if reason < 0:
            self._inputs(x, v, R, omega, self._acc)  # raises, naming the array
            raise ValueError(f"R must have shape (3, 3), got {np.shape(R)}")
        self._out.t = t
        return self._out

    def evaluate(self, t, x, v, R, omega, acc=None, R_r=None, zeta=None, hold: bool = False) -> ControllerOutput:
        """Evaluate the law without advancing the planner or the integral (a new output object)."""
        x, v, R, omega, acc, has_acc = self._inputs(x, v, R, omega, acc)
        ref = np.zeros(REF_SIZE)
        self._traj_kernel(float(t), *self._traj_args, ref)
        out = ControllerOutput(t=t)
        Rr = self._R_r if R_r is None else np.ascontiguousarray(R_r, dtype=float)
        z = self._zeta if zeta is None else _as3(zeta, "zeta")
        control_law(x, v, R, omega, acc, has_acc, ref, self._prm, self._mats, Rr, z, bool(hold), out.buffer)
        return out

    def summary(self) -> str:
        g = self.gains
        return (
            f"vehicle={self.vehicle.name} m={self.vehicle.mass:g}kg "
            f"theta_M={math.degrees(self.vehicle.theta_M):g}deg planner={self.planner} "
            f"trajectory={self.trajectory.kind} lambda=({g.lambda_1:g},{g.lambda_2:g}) "
            f"k=({g.k_1:g},{g.k_2:g}) ell={g.ell:g} k_d={g.k_d:g} e_v_dot={self.e_v_dot_source}"
            + (f" terms={self.terms.describe()}" if self.terms is not None and self.terms.any else "")
        )
