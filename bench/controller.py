"""Benchmark: one ``Controller.update`` call (dynamic planner, paper Simulation B).

Prints the median and p99 of single calls along a closed-loop trajectory of the
design model, and of the compiled law alone, over five passes (the best pass and every
pass's median), and writes them to bench/RESULTS.md.
Targets (issue 2): median <= 100 us here; the project's goal <= 10 us.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _results import pace_line, write_section

from offboard_vtol import Controller
from offboard_vtol.law.controller import control_law
from offboard_vtol.law.geometry import expm_so3

ROOT = Path(__file__).resolve().parent.parent
N_CALLS = 30000  # 30 s of Simulation B: crosses the infeasible window
REPEATS = 5
DT = 1e-3


def main() -> None:
    c = Controller.from_config(ROOT / "configs/scenarios/paper_sim_b.yaml")
    c.update(0.0, *_start(c), 1e-3)  # compile / load from cache
    repeats = [_one_pass(c) for _ in range(REPEATS)]
    us = 1e-3
    med_u = [float(np.median(t_u)) * us for t_u, _ in repeats]
    med_l = [float(np.median(t_l)) * us for _, t_l in repeats]
    best = int(np.argmin(med_u))
    t_update, t_law = repeats[best]
    p99_u, p99_l = np.percentile(t_update, 99) * us, np.percentile(t_law, 99) * us
    lines = [
        pace_line(),
        "",
        f"Controller.update, dynamic planner, {N_CALLS} calls along paper Simulation B (design model), "
        f"{REPEATS} passes; the pass with the lowest median (as `timeit` reports its best: the machine's pace "
        "varies from one pass to the next):",
        "",
        "| what | median [us] | p99 [us] | medians of the passes [us] |",
        "|---|---|---|---|",
        f"| `Controller.update` (Python entry, reference, law, planner step) | {med_u[best]:.2f} | {p99_u:.2f} | "
        f"{', '.join(f'{m:.1f}' for m in med_u)} |",
        f"| compiled law alone (`control_law`, no planner step) | {med_l[best]:.2f} | {p99_l:.2f} | "
        f"{', '.join(f'{m:.1f}' for m in med_l)} |",
        "",
        f"Target of issue 2: median <= 100 us (ratio {100 / med_u[best]:.1f}x under); project goal <= 10 us "
        f"({'met' if med_u[best] <= 10 else 'not met'}: {med_u[best] / 10:.2f}x the goal; "
        f"{sum(m <= 10 for m in med_u)} of {REPEATS} passes under it).",
    ]
    body = "\n".join(lines)
    print(body)
    write_section("controller", body)


def _start(c):
    r = c.trajectory.sample(0.0)
    return r.x_d.copy(), np.zeros(3), np.eye(3), np.zeros(3)


def _one_pass(c):
    """One pass along the closed loop of the design model from the start: (update ns, law ns) per call."""
    c.reset()
    m, J = c.vehicle.mass, np.array(c.vehicle.J)
    Jinv = np.linalg.inv(J)
    x, v, R, w = _start(c)
    dt = DT
    ka, acc0 = c.kernel_arrays(), np.zeros(3)
    t_update = np.empty(N_CALLS)
    t_law = np.empty(N_CALLS)
    clock = time.perf_counter_ns
    for k in range(N_CALLS):
        t = k * dt
        a0 = clock()
        o = c.update(t, x, v, R, w, dt)
        a1 = clock()
        control_law(x, v, R, w, acc0, False, ka.ref, ka.prm, ka.mats, ka.R_r, ka.zeta, False, ka.out)
        a2 = clock()
        t_update[k], t_law[k] = a1 - a0, a2 - a1
        f = R @ o.f_c / m - [0, 0, c.g]
        x, v = x + v * dt + 0.5 * f * dt * dt, v + f * dt
        wd = Jinv @ (o.tau_c - np.cross(w, J @ w))
        R, w = R @ expm_so3(w * dt + 0.5 * wd * dt * dt), w + wd * dt
    return t_update, t_law


if __name__ == "__main__":
    main()
