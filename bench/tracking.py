"""Benchmark: tracking error of the law, with and without the terms beyond the paper,
against PX4's multicopter position-control structure (a baseline written here from
PX4's documented behaviour: ``sim_bridge/px4_position.py``).

The paper's circle (Simulations A and B: coplanar hexacopter with the static planner,
tilted hexacopter with the dynamic planner), full plant (rotor lag, drag, damping), in
process and in lockstep (simulated time only: the numbers do not depend on the
machine's load). Error ``|x - x_d|`` after 5 s. Conditions: the plant's drag only;
with 10 % more mass than the law knows; with a 1 m/s wind; all three; all three with
a 50 ms command delay. Writes bench/RESULTS.md (section ``tracking``).

    python bench/tracking.py [--quick]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _results import write_section

from offboard_vtol.app.options import FlyOptions
from offboard_vtol.config import load_scenario
from offboard_vtol.config.gains import Terms, load_gains
from sim_bridge.lockstep import Lockstep, fly
from sim_bridge.settings import sim_settings
from sim_bridge.tracking import fly_tracking, with_mismatch

ROOT = Path(__file__).resolve().parent.parent
CTRL = ROOT / "configs" / "controllers"

CONDITIONS = [
    ("drag", {}, 0.0),
    ("+10 % mass", {"mass_scale": 1.1}, 0.0),
    ("+1 m/s wind", {"wind": (1.0, 0.0, 0.0)}, 0.0),
    ("all three", {"mass_scale": 1.1, "wind": (1.0, 0.0, 0.0)}, 0.0),
    ("all three, 50 ms delay", {"mass_scale": 1.1, "wind": (1.0, 0.0, 0.0)}, 0.05),
]


def rows(sc):
    paper = sc.gains
    pt = load_gains(CTRL / "paper_terms.yaml")
    tr = load_gains(CTRL / "tracking.yaml")
    tr0 = dataclasses.replace(tr, terms=Terms())
    tr_i = dataclasses.replace(tr, terms=dataclasses.replace(tr.terms, drag_feedforward=False))
    tr_d = dataclasses.replace(tr, terms=dataclasses.replace(tr.terms, integral=None))
    return [
        ("PX4-structure baseline (MPC_* defaults)", dict(controller="px4")),
        ("law, paper gains, paper terms only", dict(gains=paper)),
        ("law, paper gains + integral + drag ff", dict(gains=pt)),
        ("law, tracking gains, no terms", dict(gains=tr0)),
        ("law, tracking gains + integral", dict(gains=tr_i)),
        ("law, tracking gains + drag ff", dict(gains=tr_d)),
        ("law, tracking gains + integral + drag ff", dict(gains=tr)),
        ("law, tracking gains + both, e_v_dot measured", dict(gains=tr, e_v_dot="measured")),
        ("law, tracking gains + both + latency compensation", dict(gains=tr, predict=True)),
    ]


def lockstep_run(path: Path, delay: float = 0.0, **opts):
    sc = load_scenario(path)
    h = Lockstep(sc.vehicle, settings=sim_settings(sc), link_delay_s=delay)
    r = fly(sc, h, FlyOptions(connect="lockstep", telemetry_timeout=2.0, **opts))
    assert r.summary is not None, r.output[-2000:]
    return r.summary


def lockstep_measured(path: Path):
    """The same scenario with ``e_v_dot: measured`` (a copy of the file with that key)."""
    import tempfile

    import yaml

    d = yaml.safe_load(path.read_text())
    d["vehicle"] = str((path.parent / d["vehicle"]).resolve())
    d["controller"] = str((path.parent / d["controller"]).resolve())
    d["e_v_dot"] = "measured"
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / path.name
        p.write_text(yaml.safe_dump(d))
        return lockstep_run(p)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="only the 'all three' condition (default: every condition)")
    args = ap.parse_args()
    conds = [c for c in CONDITIONS if not args.quick or c[0].startswith("all three")]
    lines = []
    for key in ("a", "b"):
        sc = load_scenario(ROOT / f"configs/scenarios/paper_sim_{key}.yaml")
        st0 = sim_settings(sc)
        table = {}
        for name, kw in rows(sc):
            for cname, mm, delay in conds:
                if kw.get("predict") and delay == 0.0:
                    continue
                t0 = time.perf_counter()
                r = fly_tracking(sc, settings=with_mismatch(st0, **mm), delay_s=delay, **kw)
                table[name, cname] = r
                print(
                    f"sim {key}: {name} / {cname}: {r.status} max {r.max_ex_m:.3f} rms {r.rms_ex_m:.3f} "
                    f"theta_c {r.max_theta_c_deg:.3f} ({time.perf_counter() - t0:.1f} s)",
                    flush=True,
                )
        base = {c[0]: table["PX4-structure baseline (MPC_* defaults)", c[0]] for c in conds}
        lines += [
            f"### Simulation {key.upper()} ({sc.vehicle.name}, {sc.planner} planner), in process",
            "",
            "Max / RMS of |x - x_d| after 5 s [m]; in brackets the RMS against the baseline's.",
            "",
            "| controller | " + " | ".join(c[0] for c in conds) + " |",
            "|---|" + "---|" * len(conds),
        ]
        for name, _ in rows(sc):
            cells = []
            for cname, _, _ in conds:
                r = table.get((name, cname))
                if r is None:
                    cells.append("-")
                elif r.status != "completed":
                    cells.append(f"diverged ({r.reason})")
                else:
                    cells.append(f"{r.max_ex_m:.3f} / {r.rms_ex_m:.3f} ({r.rms_ex_m / base[cname].rms_ex_m:.2f}x)")
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
        worst_cone = max(r.max_theta_c_deg for (n, _), r in table.items() if n.startswith("law"))
        lines += [
            "",
            f"Largest cone angle of the law's commanded force: {worst_cone:.4f} deg "
            f"(theta_M = {math.degrees(sc.vehicle.theta_M):g} deg).",
            "",
        ]
        # the daemon's own flight in lockstep (take-off, trajectory, landing over MAVLink)
        path = ROOT / f"configs/scenarios/tracking_sim_{key}.yaml"
        r_all = base.get("all three")
        lines += [
            f"`configs/scenarios/tracking_sim_{key}.yaml` (all three) flown by the daemon in lockstep against the "
            "bundled autopilot (real MAVLink frames; the link delayed both ways where said):",
            "",
            "| daemon | max [m] | RMS [m] | RMS vs the in-process baseline | max theta_c [deg] |",
            "|---|---|---|---|---|",
        ]
        for label, delay, opts in (
            ("as is", 0.0, {}),
            ("e_v_dot measured (HIGHRES_IMU)", 0.0, {"e_v_dot_measured": True}),
            ("50 ms each way", 0.05, {}),
            ("50 ms each way, --compensate-latency", 0.05, {"compensate_latency": True}),
        ):
            o = dict(opts)
            if o.pop("e_v_dot_measured", False):
                s = lockstep_measured(path)
            else:
                s = lockstep_run(path, delay, **o)
            ratio = f"{s['rms_ex_after_5s_m'] / r_all.rms_ex_m:.2f}x" if r_all else "-"
            lines.append(
                f"| {label} | {s['max_ex_after_5s_m']:.3f} | {s['rms_ex_after_5s_m']:.3f} | {ratio} | "
                f"{s.get('max_theta_c_deg', float('nan')):.4f} |"
            )
            print(lines[-1], flush=True)
        lines.append("")
    lines += [
        "In process the controller sends what an offboard controller sends an autopilot (an attitude "
        "setpoint and a force); the vehicle's attitude loop is the law's torque eq:cont_torque with the "
        "paper's K_R, K_omega for every row, the baseline's included (its thrust along body z, its attitude "
        "from body_z and the yaw); the delay column delays those setpoints, the attitude loop acts at once. "
        "The baseline is PX4's structure written here (`sim_bridge/px4_position.py`), not PX4. "
        "Not measured here: the same table against real PX4 (its SIH quadrotor and its own position "
        "controller), which needs a PX4 SITL build (`PX4_SITL_BIN`).",
    ]
    body = "\n".join(lines)
    print(body)
    write_section("tracking", body)


if __name__ == "__main__":
    main()
