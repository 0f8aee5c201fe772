"""The closed loop in compiled code: the law at its rate over the plant in RK4, one vehicle per call.

:func:`fly_steps` flies controller steps ``k0 .. k1`` of a run and returns; everything a
run carries between steps (plant state, planner and integral state, the held command,
the gust, the counters and the metrics) lives in the :class:`LoopState` arrays, so a
caller may fly a run in one call (a campaign) or in chunks (``vtol-sim run``: Ctrl-C,
pacing, the progress bar and the MCAP between chunks). The order of one step is the
in-process runner's, one implementation of each equation: the sensed state (with the
noise knobs), the trajectory kernel, :func:`offboard_vtol.law.controller.control_step`,
the allocation :func:`offboard_vtol.vehicle.mixer.allocate`, the log row every
``LOG_DT``, the gust, :func:`sim_bridge.plant.advance_full` (or ``advance_ideal``), the
divergence checks.

Metrics accumulate on the fly at the log rows (the instants ``summary.json`` reads):
the largest and the RMS position error and the largest inclination after a settle time,
the largest cone angle of the force (every step), clip and clamp counts, how the run
ended and when. With a snapshot buffer the kernel also keeps, at every log row, what a
log needs (state, reference, the law's output, rotor speeds and commands, clip bits).

No clock, no I/O. Named offsets for every vector at this boundary (``C_*``, ``M_*``,
``SN_*``, whose head is the flight record's row snapshot); the NamedTuples below carry the arrays.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from numba import njit

from offboard_vtol.law import vec3
from offboard_vtol.law.controller import O_FC, O_TAU, O_THC, OUT_SIZE, control_step
from offboard_vtol.law.jit import JIT
from offboard_vtol.law.reference import REF_SIZE, REF_X
from offboard_vtol.law.trajectories import reference_kernel
from offboard_vtol.logs.record import SNAP_OUT, SNAP_R, SNAP_REF, SNAP_T, SNAP_W, SNAP_X
from offboard_vtol.vehicle.mixer import allocate

from .plant import (
    N_BASE,
    S_R,
    S_V,
    S_W,
    S_X,
    advance_ideal,
    advance_rows,
    constants3,
    deriv_ideal,
    deriv_rows,
    load_commands,
    rk4_scratch,
)

__all__ = [
    "LawPack",
    "PlantPack",
    "LoopState",
    "fly_steps",
    "snapshot_size",
    "pack_law",
    "pack_plant",
    "loop_state",
    "run_metrics",
    "Run",
    "setup",
    "metrics_of",
    "end_reason",
    "ST_RUNNING",
    "ST_COMPLETED",
    "ST_INVALID",
    "ST_NONFINITE",
    "ST_INVERTED",
]

# how a run stands (C_STATUS)
ST_RUNNING, ST_COMPLETED, ST_INVALID, ST_NONFINITE, ST_INVERTED = range(5)

# integer counters (LoopState.ci)
C_K = 0  # the next controller step to fly
C_STATUS = 1  # ST_*
C_REASON = 2  # the law's reason code when ST_INVALID
C_MASK = 3  # clip bits of the last allocation
C_CLIP_STEPS = 4  # allocations with a rotor clipped (not on the design model)
C_CLIP_COUNT = 5  # rotor clips, summed
C_CLAMPS = 6  # projection clamps
C_HELD = 7  # controller steps with the integral held (a rotor saturated)
C_NROW = 8  # log rows so far
C_NSNAP = 9  # snapshots in the buffer (the caller empties it between chunks)
C_NSETTLED = 10  # log rows at or after the settle time
C_SIZE = 11

# float metrics (LoopState.cf)
M_T_END = 0  # s, the time the run has reached (ended at, when it has)
M_NEXT_ROW = 1  # s, the time of the next log row
M_MAX_THC = 2  # rad, largest cone angle of f_c (every step)
M_MAX_EX = 3  # m, largest |e_x| at a row after the settle time
M_SUM_EX2 = 4  # m^2, sum of |e_x|^2 over those rows
M_PEAK_THV = 5  # rad, largest inclination theta_v at those rows
M_SIZE = 6

# a snapshot (one per log row): t, x, R, reference, the law's output (the flight record's row
# snapshot, FlightLogger defer_rows), then rotor speeds (n), commands (n), clip bits
SN_T, SN_X, SN_R, SN_REF, SN_OUT, SN_W = SNAP_T, SNAP_X, SNAP_R, SNAP_REF, SNAP_OUT, SNAP_W


def snapshot_size(n_rotors: int) -> int:
    return SN_W + 2 * n_rotors + 1


class LawPack(NamedTuple):
    """The law as the kernels take it (see :class:`offboard_vtol.Controller`)."""

    prm: np.ndarray  # (P_SIZE,)
    mats: np.ndarray  # (3, 3, 3): J, K_R, K_omega
    traj_kind: int  # offboard_vtol.law.trajectories.KIND_CODES
    tp: np.ndarray  # the trajectory's parameter vector (its own: a retarget is seen)
    has_integral: bool
    hold_on_saturation: bool
    measured_acc: bool  # e_v_dot from the plant's true acceleration


class PlantPack(NamedTuple):
    """The true vehicle and the sensing (see :class:`sim_bridge.hexacopter.Hexacopter`)."""

    ideal: bool  # the design model: the commanded wrench acts exactly
    prm: np.ndarray  # (PLANT_PARAMS,)
    J: np.ndarray
    Jinv: np.ndarray
    D_a: np.ndarray
    p: np.ndarray  # (n, 3) true rotor positions (body)
    u: np.ndarray  # (n, 3) rotor axes (body)
    spin: np.ndarray  # (n,)
    wind_const: np.ndarray  # m/s, world
    f_ext: np.ndarray
    tau_ext: np.ndarray
    A: np.ndarray  # (n, 6) the nominal allocation
    omega_max: float  # rad/s
    mass: float  # kg, true
    g: float
    noise: np.ndarray  # (4,) std of position, velocity, attitude, rate
    gust_std: float  # m/s
    gust_tau: float  # s


class LoopState(NamedTuple):
    """Everything a run carries from one controller step to the next."""

    s: np.ndarray  # plant state (N_BASE + n)
    w_cmd: np.ndarray  # rotor commands held [rad/s]
    f_c: np.ndarray  # commanded force held [N, body]
    tau_c: np.ndarray  # commanded torque held [N m, body]
    R_r: np.ndarray  # planner state
    zeta: np.ndarray  # integral state [N]
    wind: np.ndarray  # m/s, constant plus gust
    gust: np.ndarray  # m/s
    ref: np.ndarray  # (REF_SIZE,) scratch
    out: np.ndarray  # (OUT_SIZE,) the law's last output
    ds: np.ndarray  # scratch for the true acceleration
    ci: np.ndarray  # (C_SIZE,) int64
    cf: np.ndarray  # (M_SIZE,) float64


@njit(**JIT)
def _popcount(m):
    n = 0
    while m:
        n += m & 1
        m >>= 1
    return n


@njit(**JIT)
def fly_steps(k0, k1, n_ctrl, dt_c, dt_p, log_dt, max_rows, settle, law, plant, st, rng, snaps):
    """Fly controller steps ``k0 <= k < k1`` (step ``k`` at ``t = k dt_c``, the last at ``n_ctrl``);
    returns the status (``ST_RUNNING``: step ``k1`` is next, in ``st.ci[C_K]``).

    Stops early when the run ends (completed at step ``n_ctrl``, or diverged). ``snaps``
    (``(m, snapshot_size(n))``, or ``m = 0``) receives a snapshot at every log row while it
    has room; ``st.ci[C_NSNAP]`` counts them.
    """
    s, ci, cf = st.s, st.ci, st.cf
    # every array out of its NamedTuple once: a field read in the loop costs a reference count
    # (an atomic increment and decrement) every step
    ref, out, R_r, zeta, ds = st.ref, st.out, st.R_r, st.zeta, st.ds
    f_c, tau_c, w_cmd, wind, gust = st.f_c, st.tau_c, st.w_cmd, st.wind, st.gust
    l_prm, mats, tp = law.prm, law.mats, law.tp
    p_prm, J, Jinv, D_a, p, u, spin = plant.prm, plant.J, plant.Jinv, plant.D_a, plant.p, plant.u, plant.spin
    f_ext, tau_ext, wind_const, A = plant.f_ext, plant.tau_ext, plant.wind_const, plant.A
    # the RK4 scratch with the rotor rows and the plant's constants, made once a chunk: the
    # plant's hot calls take one array (each array argument costs a reference count per call)
    W = rk4_scratch(s.shape[0], w_cmd, p, u, spin)
    consts = constants3(p_prm, J, Jinv, D_a, f_ext, tau_ext)
    n = w_cmd.shape[0]
    sub = max(1, int(round(dt_c / dt_p)))
    nz_x, nz_v, nz_a, nz_w = plant.noise[0], plant.noise[1], plant.noise[2], plant.noise[3]
    noisy = nz_x > 0.0 or nz_v > 0.0 or nz_a > 0.0 or nz_w > 0.0
    x = np.empty(3)
    v = np.empty(3)
    R = np.empty((3, 3))
    w = np.empty(3)
    acc = np.zeros(3)
    for k in range(k0, min(k1, n_ctrl + 1)):
        t = k * dt_c
        ci[C_K] = k
        cf[M_T_END] = t
        # the state as a sensor sees it (Hexacopter.measured)
        for i in range(3):
            x[i] = s[S_X + i]
            v[i] = s[S_V + i]
            w[i] = s[S_W + i]
        for i in range(3):
            for j in range(3):
                R[i, j] = s[S_R + 3 * i + j]
        if noisy:  # scalar draws, in the order of the (3,)-draws of Hexacopter.measured: the same numbers
            if nz_x > 0.0:
                for i in range(3):
                    x[i] += rng.normal(0.0, nz_x)
            if nz_v > 0.0:
                for i in range(3):
                    v[i] += rng.normal(0.0, nz_v)
            if nz_a > 0.0:
                d0 = rng.normal(0.0, nz_a)
                d1 = rng.normal(0.0, nz_a)
                d2 = rng.normal(0.0, nz_a)
                Rn = vec3.mm(vec3.m33(R), vec3.expm((d0, d1, d2)))
                for i in range(3):
                    R[i, 0], R[i, 1], R[i, 2] = Rn[i][0], Rn[i][1], Rn[i][2]
            if nz_w > 0.0:
                for i in range(3):
                    w[i] += rng.normal(0.0, nz_w)
        if law.measured_acc and plant.ideal:  # the true acceleration at the state and the command held
            deriv_ideal(s, f_c, tau_c, plant.mass, plant.g, J, Jinv, f_ext, tau_ext, ds)
            for i in range(3):
                acc[i] = ds[S_V + i]
        elif law.measured_acc:  # (deriv_full on the chunk's scratch: into its row 0)
            deriv_rows(s, W, (wind[0], wind[1], wind[2]), consts)
            for i in range(3):
                acc[i] = W[0, S_V + i]
        hold = ci[C_MASK] != 0 and law.has_integral and law.hold_on_saturation
        if hold:
            ci[C_HELD] += 1
        reference_kernel(law.traj_kind, t, tp, ref)
        reason, clamped = control_step(
            t, x, v, R, w, acc, law.measured_acc, ref, l_prm, mats, R_r, zeta, hold, dt_c, out
        )
        ci[C_CLAMPS] += clamped
        if reason != 0:
            ci[C_STATUS] = ST_INVALID
            ci[C_REASON] = reason
            return ST_INVALID
        # the command (Hexacopter.command_wrench)
        for i in range(3):
            f_c[i] = out[O_FC + i]
            tau_c[i] = out[O_TAU + i]
        mask = allocate(A, f_c, tau_c, plant.omega_max, w_cmd)
        load_commands(W, w_cmd)
        ci[C_MASK] = mask
        if mask != 0 and not plant.ideal:
            ci[C_CLIP_STEPS] += 1
            ci[C_CLIP_COUNT] += _popcount(mask)
        # the log (FlightLogger.step)
        th_c = out[O_THC]
        if th_c > cf[M_MAX_THC]:
            cf[M_MAX_THC] = th_c
        if t >= cf[M_NEXT_ROW] - 1e-9 and ci[C_NROW] < max_rows:
            e0 = s[S_X] - ref[REF_X]
            e1 = s[S_X + 1] - ref[REF_X + 1]
            e2 = s[S_X + 2] - ref[REF_X + 2]
            ex = math.sqrt(e0**2 + e1**2 + e2**2)
            if t >= settle:
                th_v = math.atan2(math.hypot(s[S_R + 2], s[S_R + 5]), s[S_R + 8])
                ci[C_NSETTLED] += 1
                cf[M_SUM_EX2] += ex * ex
                if ex > cf[M_MAX_EX]:
                    cf[M_MAX_EX] = ex
                if th_v > cf[M_PEAK_THV]:
                    cf[M_PEAK_THV] = th_v
            m_snap = ci[C_NSNAP]
            if m_snap < snaps.shape[0]:
                row = snaps[m_snap]
                row[SN_T] = t
                for i in range(3):
                    row[SN_X + i] = s[S_X + i]
                for i in range(9):
                    row[SN_R + i] = s[S_R + i]
                for i in range(REF_SIZE):
                    row[SN_REF + i] = ref[i]
                for i in range(OUT_SIZE):
                    row[SN_OUT + i] = out[i]
                for i in range(n):
                    row[SN_W + i] = s[N_BASE + i]
                    row[SN_W + n + i] = w_cmd[i]
                row[SN_W + 2 * n] = mask
                ci[C_NSNAP] = m_snap + 1
            ci[C_NROW] += 1
            cf[M_NEXT_ROW] += log_dt
        if k == n_ctrl:
            ci[C_K] = k
            ci[C_STATUS] = ST_COMPLETED
            return ST_COMPLETED
        # time (Hexacopter.advance)
        if plant.gust_std > 0.0:  # first-order Gauss-Markov gust, exact over the hold
            a = math.exp(-sub * dt_p / plant.gust_tau)
            c = math.sqrt(1.0 - a * a) * plant.gust_std
            for i in range(3):
                gust[i] = a * gust[i] + c * rng.normal(0.0, 1.0)
                wind[i] = wind_const[i] + gust[i]
        if plant.ideal:
            advance_ideal(s, sub, dt_p, f_c, tau_c, plant.mass, plant.g, J, Jinv, f_ext, tau_ext)
        else:
            advance_rows(s, sub, dt_p, W, (wind[0], wind[1], wind[2]), consts)  # advance_full
        finite = True
        for i in range(s.shape[0]):
            if not math.isfinite(s[i]):
                finite = False
                break
        if not finite:
            cf[M_T_END] = t + dt_c
            ci[C_STATUS] = ST_NONFINITE
            return ST_NONFINITE
        if s[S_R + 8] < 0.0:  # R[2, 2] = b3 . e3 < 0: attitude past 90 deg
            cf[M_T_END] = t + dt_c
            ci[C_STATUS] = ST_INVERTED
            return ST_INVERTED
        ci[C_K] = k + 1
    return ST_RUNNING


# ----------------------------------------------------------------------------- packing (Python)
def pack_law(ctrl) -> LawPack:
    """The arrays of a :class:`offboard_vtol.Controller` (shared, not copied: the kernel advances
    the controller's own planner and integral state)."""
    ka = ctrl.kernel_arrays()
    if ka.traj_code < 0:
        raise ValueError(f"the compiled loop does not know the trajectory kernel {ka.traj_kernel!r}")
    integral = ctrl.terms.integral if ctrl.terms is not None else None
    tp = ka.traj_args[0]
    return LawPack(ka.prm, ka.mats, ka.traj_code, tp, integral is not None, ka.holds, ka.measured_acc)


def pack_plant(veh) -> PlantPack:
    """The arrays of a :class:`sim_bridge.hexacopter.Hexacopter` (its true parameters and sensing)."""
    mm_ = veh.settings.mismatch
    nz = mm_.noise
    return PlantPack(
        veh.ideal,
        veh.prm,
        veh.J,
        veh.Jinv,
        veh.D_a,
        veh.p,
        veh.u,
        veh.spin,
        veh.wind_const,
        veh.f_ext,
        veh.tau_ext,
        np.ascontiguousarray(veh.nominal.A),
        float(veh.nominal.omega_max),
        float(veh.mass),
        float(veh.g),
        np.array([nz.position, nz.velocity, nz.attitude, nz.rate], dtype=float),
        float(mm_.gust_std),
        float(mm_.gust_tau),
    )


def loop_state(veh, ctrl) -> LoopState:
    """The state a run starts from: the vehicle's and the controller's own arrays (shared)."""
    ka = ctrl.kernel_arrays()
    return LoopState(
        veh.s,
        veh.w_cmd,
        veh.f_c,
        veh.tau_c,
        ka.R_r,
        ka.zeta,
        veh.wind,
        veh.gust,
        ka.ref,
        ka.out,
        veh._ds,
        np.zeros(C_SIZE, dtype=np.int64),
        np.zeros(M_SIZE),
    )


_STATUS = {ST_COMPLETED: "completed", ST_INVALID: "diverged", ST_NONFINITE: "diverged", ST_INVERTED: "diverged"}


def end_reason(code: int, ci, cf) -> str:
    """The record's ``reason`` for a run that ended with status ``code`` ("" when completed)."""
    from offboard_vtol.law.controller import REASONS

    t = float(cf[M_T_END])
    if code == ST_INVALID:
        return f"controller output invalid at t = {t:.3f} s: {REASONS[int(ci[C_REASON])]}"
    if code == ST_NONFINITE:
        return f"non-finite state at t = {t:.3f} s"
    if code == ST_INVERTED:
        return f"attitude past 90 deg at t = {t:.3f} s"
    return ""


def metrics_of(code: int, ci, cf, substeps: int, settle: float) -> dict:
    """The metrics of a run from the kernel's counters (the keys a campaign's table has)."""
    n = int(ci[C_NSETTLED])
    return {
        "status": _STATUS.get(code, "running"),
        "reason": end_reason(code, ci, cf),
        "t_end_s": float(cf[M_T_END]),
        "settle_s": float(settle),
        "max_ex_m": float(cf[M_MAX_EX]) if n else None,
        "rms_ex_m": math.sqrt(cf[M_SUM_EX2] / n) if n else None,
        "peak_theta_v_deg": math.degrees(cf[M_PEAK_THV]) if n else None,
        "max_theta_c_deg": math.degrees(cf[M_MAX_THC]),
        "rotor_clip_steps": int(ci[C_CLIP_STEPS]),
        "rotor_clip_count": int(ci[C_CLIP_COUNT]),
        "projection_clamps": int(ci[C_CLAMPS]),
        "integral_held_steps": int(ci[C_HELD]),
        "controller_steps": int(ci[C_K]),
        "steps": int(ci[C_K]) * substeps,
    }


_NO_SNAPS = np.zeros((0, 1))


class Run(NamedTuple):
    """One run set up: the controller and the vehicle at the trajectory's start, and what
    :func:`fly_steps` takes for them (shared arrays)."""

    settings: Any  # sim_bridge.settings.SimSettings
    duration: float  # s
    ctrl: Any  # offboard_vtol.Controller
    veh: Any  # sim_bridge.hexacopter.Hexacopter
    dt_c: float  # s, controller period
    dt_p: float  # s, physics step
    n_ctrl: int  # controller steps (the last at t = duration)
    law: LawPack
    plant: PlantPack
    state: LoopState


def setup(sc, settings=None, duration: float | None = None) -> Run:
    """Build the run of ``sc`` (with ``settings``, default its ``sim:`` section): the one set-up of
    :func:`run_metrics` and :func:`sim_bridge.runner.run_scenario`."""
    from offboard_vtol import Controller

    from .hexacopter import Hexacopter
    from .settings import sim_settings

    st = settings or sim_settings(sc)
    T = sc.duration if duration is None else float(duration)
    ctrl = Controller(
        sc.vehicle, sc.gains, sc.build_trajectory(), planner=sc.planner, g=sc.g, e_v_dot=st.e_v_dot or sc.e_v_dot
    )
    veh = Hexacopter(sc.vehicle, st, g=sc.g)
    ref0 = ctrl.trajectory.sample(0.0)
    veh.reset(ref0.x_d, ref0.psi_d)
    dt_c = 1.0 / st.controller_rate_hz
    n_ctrl = int(round(T / dt_c))
    return Run(
        st, T, ctrl, veh, dt_c, 1.0 / st.physics_rate_hz, n_ctrl, pack_law(ctrl), pack_plant(veh), loop_state(veh, ctrl)
    )


def run_metrics(sc, settings=None, duration: float | None = None, settle: float = 5.0) -> dict:
    """Fly ``sc`` (with ``settings``, default its ``sim:`` section) in one compiled call; its metrics.

    The same run as :func:`sim_bridge.runner.run_scenario`, without the log: the metrics are
    accumulated at the log rows the record would keep (every ``LOG_DT`` from 0).
    """
    from offboard_vtol.logs.record import LOG_DT

    r = setup(sc, settings, duration)
    T, n_ctrl = r.duration, r.n_ctrl
    code = fly_steps(
        0, n_ctrl + 1, n_ctrl, r.dt_c, r.dt_p, LOG_DT, int(T / LOG_DT) + 2, float(settle), r.law, r.plant, r.state,
        r.veh.rng, _NO_SNAPS,
    )  # fmt: skip
    return metrics_of(code, r.state.ci, r.state.cf, r.settings.substeps, settle)
