"""The in-process run as a per-step Python loop over the public objects: the oracle of the compiled loop.

This is ``sim_bridge.runner.run_scenario`` as it was before the loop moved into compiled code
(``Controller.update`` and ``Hexacopter`` called once per step); the tests fly both and compare
the records and summaries. Not used by the project itself.
"""

from __future__ import annotations

import time

import numpy as np

from offboard_vtol import Controller
from offboard_vtol.logs.record import FlightLogger, FlightRecord
from sim_bridge.hexacopter import Hexacopter
from sim_bridge.plant import S_R
from sim_bridge.settings import SimSettings, sim_settings


def python_loop(
    sc,
    settings: SimSettings | None = None,
    duration: float | None = None,
    progress: bool = False,
    recorder=None,
    should_stop=None,
    pace=None,
) -> FlightRecord:
    """Fly the scenario ``sc`` in process; see the module docstring.

    ``should_stop()`` (optional, asked once per controller step) ends the run at that step
    boundary with status ``interrupted`` and keeps what was flown (the caller's Ctrl-C).
    ``pace(t)`` (optional, called once per controller step with the simulated time) lets the
    caller hold the run to a clock (``vtol-sim run --live``); the numbers do not depend on it.
    """
    st = settings or sim_settings(sc)
    T = sc.duration if duration is None else float(duration)
    ctrl = Controller(
        sc.vehicle, sc.gains, sc.build_trajectory(), planner=sc.planner, g=sc.g, e_v_dot=st.e_v_dot or sc.e_v_dot
    )
    measured_acc = ctrl.e_v_dot_source == "measured"
    veh = Hexacopter(sc.vehicle, st, g=sc.g)
    ref0 = ctrl.trajectory.sample(0.0)
    veh.reset(ref0.x_d, ref0.psi_d)
    dt_c = 1.0 / st.controller_rate_hz
    dt_p = 1.0 / st.physics_rate_hz
    n_ctrl = int(round(T / dt_c))
    log = FlightLogger(ctrl.trajectory, veh.n, T, sc.g, mcap=recorder)
    status, reason = "completed", ""
    bar = None
    if progress:
        from tqdm import tqdm

        # physics steps, as the final line counts them
        bar = tqdm(total=n_ctrl * st.substeps, unit="step", desc=sc.name, leave=False, mininterval=0.5)
    if recorder is not None:
        recorder.trajectory_path(0, ctrl.trajectory, T)
    wall0 = time.perf_counter()
    k = 0
    t = 0.0
    mask = 0
    for k in range(n_ctrl + 1):
        t = k * dt_c
        if pace is not None:
            pace(t)
        if should_stop is not None and should_stop():
            status, reason = "interrupted", f"interrupted at t = {t:.3f} s: what was flown is written"
            break
        x, v, R, w = veh.measured()
        acc = veh.acceleration() if measured_acc else None
        o = ctrl.update(t, x, v, R, w, dt_c, acc, saturated=mask != 0)
        if not o.valid:
            status, reason = "diverged", f"controller output invalid at t = {t:.3f} s: {o.reason}"
            break
        mask = veh.command_wrench(o.f_c, o.tau_c)
        log.step(t, veh.x, veh.R, ctrl.last_reference, o, veh.rotor_speeds, mask, rotor_commands=veh.w_cmd)
        if k == n_ctrl:
            break
        veh.advance(dt_c, dt_p)
        if not np.all(np.isfinite(veh.s)):
            status, reason = "diverged", f"non-finite state at t = {t + dt_c:.3f} s"
            t += dt_c
            break
        if veh.s[S_R + 8] < 0.0:  # R[2, 2] = b3 . e3 < 0: attitude past 90 deg
            status, reason = "diverged", f"attitude past 90 deg at t = {t + dt_c:.3f} s"
            t += dt_c
            break
        if bar is not None and (k + 1) % 500 == 0:
            bar.update(500 * st.substeps)
    wall = time.perf_counter() - wall0
    if bar is not None:
        bar.update(k * st.substeps - bar.n)  # the last partial chunk: the bar ends on the record's count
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
