"""In-process scenario runs: :class:`offboard_vtol.Controller` over the plant.

The controller runs at its own rate with a zero-order hold; the plant steps with
RK4 at the physics rate, both in compiled code (:mod:`sim_bridge.closed_loop`): the
run flies in chunks, and between chunks Python writes the log rows, the MCAP and the
progress bar from the snapshots the kernel kept, asks ``should_stop`` and paces.
The vehicle starts hovering at the trajectory's start (the paper's initial
condition). A run that diverges (non-finite state, attitude past 90 deg, invalid
controller output) stops with the time and the reason, and keeps what it has.
"""

from __future__ import annotations

import time

import numpy as np

from offboard_vtol.law.controller import OUT_SIZE, ControllerOutput
from offboard_vtol.law.reference import REF_SIZE
from offboard_vtol.logs.record import LOG_DT, FlightLogger, FlightRecord, summarize, write_outputs

from . import closed_loop as cl
from .settings import SimSettings

__all__ = ["run_scenario", "write_outputs", "summarize"]


def run_scenario(
    sc,
    settings: SimSettings | None = None,
    duration: float | None = None,
    progress: bool = False,
    recorder=None,
    should_stop=None,
    pace=None,
) -> FlightRecord:
    """Fly the scenario ``sc`` in process; see the module docstring.

    ``should_stop()`` (optional, asked between chunks of at most 0.25 s of flight) ends the
    run at that step boundary with status ``interrupted`` and keeps what was flown (the
    caller's Ctrl-C). ``pace(t)`` (optional, called every log row, 10 ms of simulated time)
    lets the caller hold the run to a clock (``vtol-sim run --live``); the numbers depend on
    neither.
    """
    run = cl.setup(sc, settings, duration)
    st, T, ctrl, veh = run.settings, run.duration, run.ctrl, run.veh
    dt_c, dt_p, n_ctrl = run.dt_c, run.dt_p, run.n_ctrl
    log = FlightLogger(ctrl.trajectory, veh.n, T, sc.g, mcap=recorder)
    law, plant, state = run.law, run.plant, run.state
    per_row = max(1, int(round(LOG_DT / dt_c)))
    chunk = per_row if pace is not None else max(per_row, int(round(0.25 / dt_c)))
    snaps = np.zeros((chunk // per_row + 2, cl.snapshot_size(veh.n)))
    ci, cf = state.ci, state.cf
    status, reason = "completed", ""
    bar = None
    if progress:
        from tqdm import tqdm

        # physics steps, as the final line counts them
        bar = tqdm(total=n_ctrl * st.substeps, unit="step", desc=sc.name, leave=False, mininterval=0.5)
    if recorder is not None:
        recorder.trajectory_path(0, ctrl.trajectory, T)
    wall0 = time.perf_counter()
    code = cl.ST_RUNNING
    while code == cl.ST_RUNNING:
        k0 = int(ci[cl.C_K])
        if pace is not None:
            pace(k0 * dt_c)
        if should_stop is not None and should_stop():
            status, reason = "interrupted", f"interrupted at t = {k0 * dt_c:.3f} s: what was flown is written"
            cf[cl.M_T_END] = k0 * dt_c
            break
        ci[cl.C_NSNAP] = 0
        code = cl.fly_steps(k0, k0 + chunk, n_ctrl, dt_c, dt_p, LOG_DT, log.rows.shape[0], 5.0, law, plant, state,
                            veh.rng, snaps)  # fmt: skip
        _replay(log, snaps[: ci[cl.C_NSNAP]], veh.n)
        if bar is not None:
            bar.update(int(ci[cl.C_K]) * st.substeps - bar.n)
    wall = time.perf_counter() - wall0
    k = int(ci[cl.C_K])
    t = float(cf[cl.M_T_END])
    if code != cl.ST_RUNNING and code != cl.ST_COMPLETED:
        status, reason = "diverged", cl.end_reason(code, ci, cf)
    log.max_theta_c = float(cf[cl.M_MAX_THC])  # every step, not only the rows
    veh.t = k * dt_c
    veh.clip_mask, veh.clip_steps = int(ci[cl.C_MASK]), int(ci[cl.C_CLIP_STEPS])
    veh.clip_count = int(ci[cl.C_CLIP_COUNT])
    ctrl.projection_clamps += int(ci[cl.C_CLAMPS])
    ctrl.integral_held += int(ci[cl.C_HELD])
    if bar is not None:
        bar.update(k * st.substeps - bar.n)  # the bar ends on the record's count
        bar.refresh()  # shown, whatever its refresh interval
        bar.close()
    return log.record(
        status,
        reason,
        t,
        steps=k * st.substeps,
        controller_steps=k,
        clip_steps=veh.clip_steps,
        clip_count=veh.clip_count,
        projection_clamps=ctrl.projection_clamps,
        wall_s=wall,
        meta={
            "plant": st.plant,
            "e_v_dot": ctrl.e_v_dot_source,
            "terms": ctrl.terms.describe() if ctrl.terms is not None else "none",
            "physics_rate_hz": st.physics_rate_hz,
            "controller_rate_hz": st.controller_rate_hz,
        },
    )


def _replay(log: FlightLogger, snaps: np.ndarray, n: int) -> None:
    """The log rows (and MCAP samples) of the kernel's snapshots, as the per-step logger writes them."""
    o = ControllerOutput()  # one output, its buffer refilled per row (the logger copies what it keeps)
    for row in snaps:
        o.buffer[:] = row[cl.SN_OUT : cl.SN_OUT + OUT_SIZE]
        w = row[cl.SN_W : cl.SN_W + 2 * n]
        log.step(
            float(row[cl.SN_T]),
            row[cl.SN_X : cl.SN_X + 3],
            row[cl.SN_R : cl.SN_R + 9].reshape(3, 3),
            row[cl.SN_REF : cl.SN_REF + REF_SIZE],
            o,
            w[:n],
            int(row[cl.SN_W + 2 * n]),
            rotor_commands=w[n:],
        )
