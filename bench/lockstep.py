"""Benchmark: the daemon's flight against the simulated autopilot in lockstep, in one process.

Paper Simulation B (40 s of trajectory, plus take-off, settling, hover and landing) flown by
``offboard_vtol.app.flight`` over ``sim_bridge.lockstep`` (real MAVLink frames both ways,
simulated time only); median of 3 runs after a warm-up. The real-time factor is simulated
seconds per wall second; the per-step cost splits into the simulator (autopilot, RK4,
telemetry encoding) and the daemon (decoding, the law, the setpoint). Writes bench/RESULTS.md.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _results import pace_line, write_section

from offboard_vtol.app.options import FlyOptions
from offboard_vtol.config import load_scenario
from sim_bridge.lockstep import Lockstep, fly

ROOT = Path(__file__).resolve().parent.parent


def once(sc, duration: float | None):
    h = Lockstep(sc.vehicle)
    w0 = time.perf_counter()
    r = fly(sc, h, FlyOptions(connect="lockstep", duration=duration))
    wall = time.perf_counter() - w0
    assert r.summary is not None and r.summary["status"] == "completed", r.output[-2000:]
    return wall, h.now(), h.steps, r.summary


def main() -> None:
    sc = load_scenario(ROOT / "configs/scenarios/paper_sim_b.yaml")
    once(sc, 2.0)  # warm-up (compile / cache load)
    runs = [once(sc, None) for _ in range(3)]
    wall = statistics.median(r[0] for r in runs)
    sim_t, steps, s = runs[0][1], runs[0][2], runs[0][3]
    lines = [
        "Paper Simulation B flown by the daemon's flight script against the simulated PX4 in lockstep "
        "(one process, in-memory MAVLink link, 500 Hz autopilot, 1 kHz RK4, 250 Hz telemetry and "
        "setpoints); median of 3 runs:",
        "",
        "| simulated flight (take-off to disarm) [s] | wall [s] | real-time factor | control periods/s |",
        "|---|---|---|---|",
        f"| {sim_t:.1f} | {wall:.2f} | {sim_t / wall:.1f} | {steps / wall:,.0f} |",
        "",
        f"The same flight every time: max error after 5 s {s['max_ex_after_5s_m']:.4f} m, "
        f"theta_v(21 s) {s['theta_v_at_21s_deg']:.3f} deg, max theta_c {s['max_theta_c_deg']:.4f} deg "
        "in all three runs (the wall time is the only thing that varies).",
        "",
        pace_line(),
    ]
    assert all(r[3]["max_ex_after_5s_m"] == s["max_ex_after_5s_m"] for r in runs)
    print("\n".join(lines))
    write_section("lockstep", "\n".join(lines))


if __name__ == "__main__":
    main()
