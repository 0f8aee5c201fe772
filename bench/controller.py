"""Benchmark: one ``Controller.update`` call (dynamic planner, paper Simulation B).

Prints the median and p99 of single calls along a closed-loop trajectory of the
design model, and of the compiled law alone, and writes them to bench/RESULTS.md.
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


def main() -> None:
    c = Controller.from_config(ROOT / "configs/scenarios/paper_sim_b.yaml")
    m, J = c.vehicle.mass, np.array(c.vehicle.J)
    Jinv = np.linalg.inv(J)
    r = c.trajectory.sample(0.0)
    x, v, R, w = r.x_d.copy(), np.zeros(3), np.eye(3), np.zeros(3)
    dt = 1e-3
    c.update(0.0, x, v, R, w, dt)  # compile / load from cache
    ka, acc0 = c.kernel_arrays(), np.zeros(3)
    n = 30000  # 30 s of Simulation B: crosses the infeasible window
    t_update = np.empty(n)
    t_law = np.empty(n)
    clock = time.perf_counter_ns
    for k in range(n):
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
    us = 1e-3
    med_u, p99_u = np.median(t_update) * us, np.percentile(t_update, 99) * us
    med_l, p99_l = np.median(t_law) * us, np.percentile(t_law, 99) * us
    lines = [
        pace_line(),
        "",
        f"Controller.update, dynamic planner, {n} calls along paper Simulation B (design model):",
        "",
        "| what | median [us] | p99 [us] |",
        "|---|---|---|",
        f"| `Controller.update` (Python entry, reference, law, planner step) | {med_u:.2f} | {p99_u:.2f} |",
        f"| compiled law alone (`control_law`, no planner step) | {med_l:.2f} | {p99_l:.2f} |",
        "",
        f"Target of issue 2: median <= 100 us (ratio {100 / med_u:.1f}x under); project goal <= 10 us "
        f"({'met' if med_u <= 10 else 'not met'}: {med_u / 10:.2f}x the goal).",
    ]
    body = "\n".join(lines)
    print(body)
    write_section("controller", body)


if __name__ == "__main__":
    main()
