"""Benchmark: an accelerated SITL flight (vtol-sim serve + offboard-vtol fly over UDP).

1. Real-time factor: paper Simulation B (40 s) with 250 Hz setpoints, the simulator
   at speed factors 20, 25, 30 until a flight fails: simulated seconds of the
   trajectory per wall second. Target (issue 5) >= 20.
2. The daemon's cycle latency, from a telemetry message received to its setpoint
   sent, median and p99, with 500 Hz telemetry at 4x real time. Target p99 <= 2 ms.
Writes bench/RESULTS.md.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _results import write_section

ROOT = Path(__file__).resolve().parent.parent
PY = sys.executable


def flight(speed: float, rate: float, instance: int, duration: float | None = None) -> dict:
    with tempfile.TemporaryDirectory() as d:
        sim = subprocess.Popen(
            [
                PY,
                "-m",
                "sim_bridge.cli",
                "serve",
                "--vehicle",
                str(ROOT / "configs/vehicles/hexa_tilt20.yaml"),
                "--instance",
                str(instance),
                "--speed-factor",
                str(speed),
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
        )
        try:
            assert "vtol-sim serve:" in sim.stdout.readline()
            cmd = [
                PY,
                "-m",
                "offboard_vtol.cli.main",
                "fly",
                str(ROOT / "configs/scenarios/paper_sim_b.yaml"),
                "--connect",
                f"udpin:127.0.0.1:{14540 + instance}",
                "--rate",
                str(rate),
                "--log-dir",
                d,
                "--no-figures",
            ]
            if duration:
                cmd += ["--duration", str(duration)]
            r = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
            if r.returncode != 0:
                raise RuntimeError(r.stdout[-2000:])
            return json.loads((Path(d) / "summary.json").read_text())
        finally:
            sim.send_signal(signal.SIGINT)
            sim.wait(timeout=30)


def main() -> None:
    flight(4.0, 250.0, 3, duration=2.0)  # warm the numba caches
    rows = [
        "| run | trajectory [s] | wall [s] | real-time factor | daemon latency median / p99 [us] |",
        "|---|---|---|---|---|",
    ]
    for speed in (20.0, 25.0, 30.0):
        try:
            s = flight(speed, 250.0, 3)
        except RuntimeError as e:
            last = [ln for ln in str(e).splitlines() if ln.startswith("offboard-vtol:")][:1]
            rows.append(f"| 250 Hz setpoints, speed factor {speed:g} | - | - | failed: {last[0] if last else e} | - |")
            print(rows[-1])
            break
        rtf = s["t_end_s"] / s["trajectory_wall_s"]
        rows.append(
            f"| 250 Hz setpoints, speed factor {speed:g} | {s['t_end_s']:.1f} | {s['trajectory_wall_s']:.2f} | "
            f"{rtf:.1f} (target 20: {rtf / 20:.2f}x) | {s['cycle_latency_median_us']:.0f} / "
            f"{s['cycle_latency_p99_us']:.0f} |"
        )
        print(rows[-1])
    s2 = flight(4.0, 500.0, 4, duration=20.0)
    rows.append(
        f"| 500 Hz telemetry and setpoints, 4x real time | {s2['t_end_s']:.1f} | {s2['trajectory_wall_s']:.2f} | "
        f"{s2['t_end_s'] / s2['trajectory_wall_s']:.1f} | {s2['cycle_latency_median_us']:.0f} / "
        f"{s2['cycle_latency_p99_us']:.0f} (target p99 2000: {2000 / s2['cycle_latency_p99_us']:.1f}x under) |"
    )
    print(rows[-1])
    body = "\n".join(
        [
            "Paper Simulation B over MAVLink/UDP on loopback, `vtol-sim serve` (tilted hexacopter, "
            "RK4 1 kHz, control 500 Hz) and `offboard-vtol fly` (attitude mode) as two processes "
            "on the two cores:",
            "",
        ]
        + rows
        + [
            "",
            "Latency: wall time from the return of the telemetry read to the return of the setpoint "
            "send, per state sample (state conversion, the law, the encoding and the send).",
        ]
    )
    write_section("sitl", body)


if __name__ == "__main__":
    main()
