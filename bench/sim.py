"""Benchmark: closed-loop simulation speed (paper Simulation B, in process).

Controller and RK4 plant both at 1 kHz (and the default 500 Hz controller),
full 40 s scenario; median of 5 runs after one warm-up. Writes bench/RESULTS.md.
Target (issue 3): >= 20 000 steps/s on one core, the 40 s scenario in <= 2 s.
"""

from __future__ import annotations

import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _results import write_section

from offboard_vtol.config import load_scenario
from sim_bridge.runner import run_scenario
from sim_bridge.settings import sim_settings

ROOT = Path(__file__).resolve().parent.parent


def measure(sc, ctrl_hz: float, runs: int = 5):
    st = sim_settings(sc, physics_rate_hz=1000.0, controller_rate_hz=ctrl_hz)
    run_scenario(sc, st, duration=2.0)  # warm-up (compile / cache load)
    walls, rates = [], []
    for _ in range(runs):
        r = run_scenario(sc, st)
        assert r.status == "completed", r.reason
        walls.append(r.wall_s)
        rates.append(r.steps / r.wall_s)
    return statistics.median(walls), statistics.median(rates), r.steps


def main() -> None:
    sc = load_scenario(ROOT / "configs/scenarios/paper_sim_b.yaml")
    lines = [
        "Paper Simulation B, 40 s, full plant (rotors, drag), RK4 at 1 kHz; median of 5 runs:",
        "",
        "| controller rate | wall time of 40 s [s] | physics steps/s | vs target 20 000/s |",
        "|---|---|---|---|",
    ]
    for hz in (1000.0, 500.0):
        wall, rate, steps = measure(sc, hz)
        lines.append(f"| {hz:g} Hz | {wall:.3f} | {rate:,.0f} | {rate / 20000:.2f}x |")
        print(lines[-1])
    lines += [
        "",
        "`run_scenario` (`vtol-sim run`): the closed loop in one numba kernel "
        "(`sim_bridge.closed_loop.fly_steps`) in chunks of 0.25 s; between chunks Python writes the "
        "10 ms log rows from the kernel's snapshots (no MCAP here).",
    ]
    body = "\n".join(lines)
    print(body)
    write_section("sim", body)


if __name__ == "__main__":
    main()
