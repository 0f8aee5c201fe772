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


# ---------------------------------------------------------------------- real PX4: its SIH quadrotor
SIH_SCENARIO = ROOT / "configs/scenarios/px4_sih_circle.yaml"
NO_RC = {"COM_RCL_EXCEPT": 4, "NAV_DLL_ACT": 0, "NAV_RCL_ACT": 0, "COM_OBL_RC_ACT": 5}  # offboard, no RC


def sih_airframe(etc: Path, params: dict) -> str:
    """PX4's own SIH quadrotor airframe (10040 sihsim_quadx) with ``params`` as defaults (the bench's
    conditions) and what it needs to fly offboard without RC."""
    text = (etc / "init.d-posix/airframes/10040_sihsim_quadx").read_text()
    return text + "\n" + "".join(f"param set-default {k} {v}\n" for k, v in {**NO_RC, **params}.items())


def sih_scenario(out: Path, terms: dict | None, controller: str = "px4_sih_quad.yaml", **keys) -> Path:
    """px4_sih_circle with the controller's ``terms`` replaced (None: none) and the scenario's ``keys`` set."""
    import yaml

    d = yaml.safe_load(SIH_SCENARIO.read_text())
    d.update(keys)
    c = yaml.safe_load((CTRL / controller).read_text())
    c.pop("terms", None)
    if terms:
        c["terms"] = terms
    d["controller"] = c
    d["vehicle"] = str((SIH_SCENARIO.parent / d["vehicle"]).resolve())
    p = out / "scenario.yaml"
    p.write_text(yaml.safe_dump(d))
    return p


def px4_sih_flight(px4, out: Path, params: dict, terms, fly_args=(), keys=None, controller="px4_sih_quad.yaml") -> dict:
    """One flight of the paper's circle 3 m up on real PX4 v1.15's SIH quadrotor (PX4 restarted for
    each, in real time: SIH is PX4's own physics); the daemon's summary."""
    import subprocess

    from sim_bridge.px4sitl import Px4Sitl

    binary, etc = px4
    out.mkdir(parents=True, exist_ok=True)
    sitl = Px4Sitl(binary, etc, out / "px4", sih_airframe(etc, params), instance=3, name="sih_bench",
                   airframe_id=22002, env={"PX4_SIMULATOR": "sihsim", "PX4_SIM_MODEL": "quadx"})  # fmt: skip
    sitl.start()
    try:
        scenario = sih_scenario(out, terms, controller, **(keys or {}))
        r = subprocess.run(
            [sys.executable, "-m", "offboard_vtol.cli.main", "fly", str(scenario),
             "--connect", "udpin:127.0.0.1:14543", "--log-dir", str(out / "flight"), "--no-figures", *fly_args],
            capture_output=True, text=True, timeout=600,
        )  # fmt: skip
    finally:
        sitl.stop()
    summary = out / "flight" / "summary.json"
    if r.returncode not in (0, 6) or not summary.exists():  # 6: degraded (a verdict limit), still measured
        last = [ln for ln in r.stdout.splitlines() if ln.startswith("offboard-vtol:")]
        print(r.stdout[-3000:], flush=True)
        return {"failed": last[0] if last else f"exit {r.returncode}"}
    import json

    return json.loads(summary.read_text())


SIH_TERMS = {"integral": {"rate": 1.0, "bound": [2.0, 2.0, 2.5]}, "drag_feedforward": True}
SIH_ROWS = [  # (label, the controller's terms, the daemon's options, scenario keys)
    ("PX4's own position controller (`--mode position`, MPC_* defaults)", SIH_TERMS, ("--mode", "position"), {}),
    ("law, tracking gains, no terms", None, (), {}),
    ("law, tracking gains + integral", {"integral": SIH_TERMS["integral"]}, (), {}),
    ("law, tracking gains + drag ff", {"drag_feedforward": True}, (), {}),
    ("law, tracking gains + integral + drag ff", SIH_TERMS, (), {}),
    ("law, tracking gains + both, e_v_dot measured", SIH_TERMS, (), {"e_v_dot": "measured"}),
]
SIH_CONDITIONS = [
    ("SIH's drag (SIH_KDV 1 N/(m/s))", {}),
    ("+10 % mass (SIH_MASS 1.1 kg, the law assumes 1.0)", {"SIH_MASS": 1.1}),
]


def px4_table(px4) -> list[str]:
    import tempfile

    tmp = Path(tempfile.mkdtemp(prefix="bench-sih-"))
    table = {}
    for ci, (cname, params) in enumerate(SIH_CONDITIONS):
        for ri, (name, terms, args, keys) in enumerate(SIH_ROWS):
            t0 = time.perf_counter()
            s = px4_sih_flight(px4, tmp / f"c{ci}r{ri}", params, terms, args, keys)
            table[name, cname] = s
            what = s.get("failed") or f"max {s['max_ex_after_5s_m']:.3f} rms {s['rms_ex_after_5s_m']:.3f}"
            print(f"PX4 SIH: {name} / {cname}: {what} ({time.perf_counter() - t0:.0f} s)", flush=True)
    base = SIH_ROWS[0][0]
    lines = [
        "### Real PX4 v1.15.2: its SIH quadrotor, its own position controller against the law",
        "",
        f"`{SIH_SCENARIO.relative_to(ROOT)}` (the paper's circle 3 m up, 40 s) flown by `offboard-vtol fly` "
        "against PX4 SITL with its built-in SIH physics (airframe 10040; PX4 restarted for each flight; "
        "real time, so the numbers vary a little run to run). Errors from PX4's own estimate, after 5 s of "
        "the trajectory; the first row hands the trajectory to PX4 (position, velocity and acceleration "
        "setpoints), the others fly the law. SIH has no wind and the daemon's link to PX4 adds no delay, "
        "so those two conditions of the in-process table are not flown here.",
        "",
        "Max / RMS of |x - x_d| after 5 s [m]; in brackets the RMS against PX4's own controller's.",
        "",
        "| controller | " + " | ".join(c[0] for c in SIH_CONDITIONS) + " |",
        "|---|" + "---|" * len(SIH_CONDITIONS),
    ]
    for name, *_ in SIH_ROWS:
        cells = []
        for cname, _ in SIH_CONDITIONS:
            s, b = table[name, cname], table[base, cname]
            if "failed" in s:
                cells.append(f"failed ({s['failed']})")
                continue
            ratio = f" ({s['rms_ex_after_5s_m'] / b['rms_ex_after_5s_m']:.2f}x)" if "failed" not in b else ""
            cells.append(f"{s['max_ex_after_5s_m']:.3f} / {s['rms_ex_after_5s_m']:.3f}{ratio}")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="only the 'all three' condition (default: every condition)")
    ap.add_argument(
        "--px4",
        action="store_true",
        help="only the table against real PX4 (its SIH quadrotor and its own position controller; needs "
        "PX4_SITL_BIN), written as section tracking_px4",
    )
    args = ap.parse_args()
    if args.px4:
        from sim_bridge.px4sitl import px4_from_env

        px4 = px4_from_env()
        if px4 is None:
            raise SystemExit("bench/tracking.py --px4: set PX4_SITL_BIN to a PX4 v1.15 SITL build's bin/px4")
        body = "\n".join(px4_table(px4))
        print(body)
        write_section("tracking_px4", body)
        return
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
