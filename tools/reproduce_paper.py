"""Reproduce the paper's Simulations A and B in process and write the README table.

Runs paper_sim_a and paper_sim_b (design-model e_v_dot, and measured acceleration),
writes each run's outputs under docs/reproduction/<run>/ and prints the table of the
paper's numbers beside ours (markdown), also written to docs/reproduction/table.md.
"""

from __future__ import annotations

import sys
from pathlib import Path

from offboard_vtol.config import load_scenario
from sim_bridge.runner import run_scenario, write_outputs
from sim_bridge.settings import sim_settings

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "docs" / "reproduction"


def main() -> int:
    runs = {}
    for name, scen, ev in (
        ("sim_a", "paper_sim_a", None),
        ("sim_b", "paper_sim_b", None),
        ("sim_b_measured", "paper_sim_b", "measured"),
    ):
        sc = load_scenario(ROOT / "configs" / "scenarios" / f"{scen}.yaml")
        res = run_scenario(sc, sim_settings(sc, e_v_dot=ev), progress=True)
        summary, written, _ = write_outputs(sc, res, OUT / name)
        (OUT / name / "timeseries.csv").unlink()  # large; regenerate with this script
        for p in written:
            if p.suffix != ".csv":
                print(f"wrote {p.relative_to(ROOT)}", file=sys.stderr)
        runs[name] = summary

    def f(v, nd=2):
        return "n/a" if v is None else f"{v:.{nd}f}"

    a, b, bm = runs["sim_a"], runs["sim_b"], runs["sim_b_measured"]
    w = b["infeasible_windows_s"][0] if b["infeasible_windows_s"] else [None, None]
    rows = [
        "| quantity | paper | ours (design-model `e_v_dot`) | ours (measured acceleration) | acceptable |",
        "|---|---|---|---|---|",
        f"| A: `theta_v(21 s)` | about 22 deg | {f(a['theta_v_at_21s_deg'])} deg | - | 18 to 24 deg |",
        f"| A: max `‖e_x‖` after 5 s | bounded, drag oscillations | {f(a['max_ex_after_5s_m'], 3)} m | - | |",
        f"| B: `theta_v(21 s)` | about 11.7 deg | {f(b['theta_v_at_21s_deg'])} deg | {f(bm['theta_v_at_21s_deg'])} deg | 10.5 to 13.5 deg |",
        f"| B: `theta_n(21 s)` | about 21 deg | {f(b['theta_n_at_21s_deg'], 3)} deg | {f(bm['theta_n_at_21s_deg'], 3)} deg | |",
        f"| B: max `theta_c` | <= 10 deg always | {f(b['max_theta_c_deg'], 3)} deg | {f(bm['max_theta_c_deg'], 3)} deg | <= 10.05 deg |",
        f"| B: mean `theta_v`, 30-40 s (feasible) | about 0.5 deg | {f(b['mean_theta_v_30_40s_deg'])} deg | {f(bm['mean_theta_v_30_40s_deg'])} deg | |",
        f"| B: infeasible window | [17, 26] s | [{f(w[0], 3)}, {f(w[1], 3)}] s | same | within 0.05 s |",
        f"| B: max `‖e_x‖` after 5 s | slightly smaller than A | {f(b['max_ex_after_5s_m'], 3)} m | {f(bm['max_ex_after_5s_m'], 3)} m | |",
        f"| B: rms `‖e_x‖` after 5 s (A: {f(a['rms_ex_after_5s_m'], 3)} m) | | {f(b['rms_ex_after_5s_m'], 3)} m | {f(bm['rms_ex_after_5s_m'], 3)} m | |",
        f"| rotor clips / projection clamps (B) | | {b['rotor_clip_steps']} / {b['projection_clamps']} | {bm['rotor_clip_steps']} / {bm['projection_clamps']} | |",
    ]
    table = "\n".join(rows)
    (OUT / "table.md").write_text(table + "\n")
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
