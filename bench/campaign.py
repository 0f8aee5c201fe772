"""Benchmark: the compiled closed loop (issue 14) and a small campaign on a LocalCluster.

1. ``run_metrics`` on paper Simulation B (40 s, full plant): vehicle-steps (physics steps) per
   second with the controller at 1 kHz and at 500 Hz, RK4 at 1 kHz; median of 3 after a warm-up.
   Target: >= 200 000 vehicle-steps/s per core at 1 kHz physics and controller (40 s in <= 0.2 s).
2. The same run through ``vtol-sim run``'s path (``run_scenario``: chunks, log rows, no MCAP).
3. A campaign of 40 runs of 10 s on a LocalCluster of one worker per core: the wall time, and the
   share of the workers' time spent flying (scheduling, start-up and the table cost the rest).
4. With ``--full`` (about 5 minutes, not part of ``make bench``): the 10 000-run campaign of the
   paper's robustness claims (``configs/campaigns/paper_robustness.yaml``, ``make campaign-demo``)
   on a LocalCluster of one worker per core, timed as the command line runs it. Issue 14's target:
   a few minutes on this machine's two cores.

Writes section ``campaign`` (and ``campaign_full`` with ``--full``) of bench/RESULTS.md with
BENCH_WRITE=1 (``make bench-results``).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _results import pace_line, write_section

from offboard_vtol.config import load_scenario
from sim_bridge.closed_loop import run_metrics
from sim_bridge.runner import run_scenario
from sim_bridge.settings import sim_settings

ROOT = Path(__file__).resolve().parent.parent


def loop_rate(sc, ctrl_hz: float, runs: int = 5):
    st = sim_settings(sc, physics_rate_hz=1000.0, controller_rate_hz=ctrl_hz)
    run_metrics(sc, st, duration=1.0)  # compile / cache load
    walls = []
    for _ in range(runs):
        t0 = time.perf_counter()
        m = run_metrics(sc, st)
        walls.append(time.perf_counter() - t0)
        assert m["status"] == "completed", m["reason"]
    wall = statistics.median(walls)
    return wall, m["steps"] / wall


def runner_rate(sc, runs: int = 3):
    st = sim_settings(sc)
    run_scenario(sc, st, duration=1.0)
    walls = [run_scenario(sc, st).wall_s for _ in range(runs)]
    return statistics.median(walls)


def campaign_cost():
    import yaml

    from sim_bridge.campaign.run import run_campaign
    from sim_bridge.campaign.spec import load_campaign

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "bench.yaml"
        p.write_text(
            yaml.safe_dump(
                {
                    "name": "bench",
                    "scenario": str(ROOT / "configs/scenarios/paper_sim_b.yaml"),
                    "duration": 10.0,
                    "runs": 40,
                    "chunk": 5,
                    "parameters": {"sim.mismatch.mass_scale": {"uniform": [0.9, 1.1]}},
                }
            )
        )
        res = run_campaign(load_campaign(p), Path(d) / "out", progress=False)
        return res


def full_campaign() -> None:
    """The 10 000-run robustness campaign, timed; section ``campaign_full``."""
    from sim_bridge.campaign.report import write_report
    from sim_bridge.campaign.run import run_campaign
    from sim_bridge.campaign.spec import load_campaign

    path = ROOT / "configs/campaigns/paper_robustness.yaml"
    c = load_campaign(path)
    pace = pace_line()
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        res = run_campaign(c, Path(d) / "out", progress=True)
        summary, _ = write_report(c, Path(d) / "out", res.table.to_pylist(), res)
        wall = time.perf_counter() - t0
    pace_after = pace_line()
    lines = [
        f"Before: {pace}",
        f"After: {pace_after}",
        "",
        f"`{path.relative_to(ROOT)}`: {c.total} runs of {c.duration:g} s (Simulation B, nine knobs drawn), "
        f"LocalCluster of {res.workers} worker processes on {os.cpu_count()} cores, {c.chunk} runs per task: "
        f"{wall:.0f} s ({wall / 60:.1f} min) from the call to the table and figures written, the cluster's "
        f"start included; {100 * (res.efficiency or 0):.0f} % of the workers' time spent flying; "
        f"{wall / c.total * 1000:.1f} ms per run on the wall clock; the command line "
        f"reports {res.wall_s:.0f} s (the cluster up to the last part); pass rate "
        f"{100 * summary['pass_rate']:.1f} %. Target (issue 14): a few minutes.",
    ]
    print("\n".join(lines))
    write_section("campaign_full", "\n".join(lines))


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__.splitlines()[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    ap.add_argument("--full", action="store_true", help="only the 10 000-run robustness campaign (about 5 min)")
    if ap.parse_args().full:
        full_campaign()
        return
    sc = load_scenario(ROOT / "configs/scenarios/paper_sim_b.yaml")
    pace = pace_line()
    lines = [
        pace,
        "",
        "Paper Simulation B, 40 s, full plant (rotors, drag), RK4 at 1 kHz, in the compiled loop "
        "(`sim_bridge.closed_loop.run_metrics`: one call per run, metrics on the fly, no log); median of 5:",
        "",
        "| controller rate | wall time of 40 s [s] | vehicle-steps/s | vs target 200 000/s |",
        "|---|---|---|---|",
    ]
    for hz in (1000.0, 500.0):
        wall, rate = loop_rate(sc, hz)
        lines.append(f"| {hz:g} Hz | {wall:.3f} | {rate:,.0f} | {rate / 200000:.2f}x |")
        print(lines[-1])
    w = runner_rate(sc)
    lines += [
        "",
        f"`vtol-sim run`'s path (`run_scenario`, 500 Hz controller: chunks of 0.25 s, the 10 ms log rows "
        f"written from the kernel's snapshots, no MCAP): {w:.3f} s for the 40 s.",
    ]
    res = campaign_cost()
    lines += [
        "",
        f"Campaign of 40 runs of 10 s (Simulation B, mass drawn), LocalCluster of {res.workers} worker "
        f"processes on {os.cpu_count()} cores, 5 runs per task: {res.wall_s:.1f} s wall including the "
        f"cluster's start; {100 * (res.efficiency or 0):.0f} % of the workers' time spent flying.",
    ]
    print("\n".join(lines[-3:]))
    write_section("campaign", "\n".join(lines))


if __name__ == "__main__":
    main()
