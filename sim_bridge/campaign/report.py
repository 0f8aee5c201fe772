"""A campaign's summary, the replay files of its worst runs, and its figures."""

from __future__ import annotations

import json
import math
from pathlib import Path

import yaml

from .spec import Campaign

__all__ = ["summarize_campaign", "write_report"]

WORST = 5  # worst runs kept with a replay file


def summarize_campaign(c: Campaign, rows: list[dict], result) -> dict:
    n = len(rows)
    by_status: dict[str, int] = {}
    for r in rows:
        by_status[r["status"]] = by_status.get(r["status"], 0) + 1
    passed = sum(1 for r in rows if r["passed"])
    done = [r for r in rows if r["status"] == "completed" and r["max_ex_m"] is not None]
    worst = sorted([r for r in rows if r["status"] != "completed"], key=lambda r: r["run"])[:WORST]
    worst += sorted(done, key=lambda r: -r["max_ex_m"])[: max(0, WORST - len(worst))]

    def stats(key):
        vals = sorted(r[key] for r in done if r[key] is not None)
        if not vals:
            return None
        q = lambda p: vals[min(len(vals) - 1, int(p * (len(vals) - 1) + 0.5))]
        return {"median": q(0.5), "p95": q(0.95), "max": vals[-1]}

    return {
        "campaign": c.name,
        "file": c.source,
        "scenario": c.scenario_path,
        "status": result.status,
        "reason": result.reason,
        "runs": c.total,
        "finished": n,
        "flown_now": result.flown,
        "resumed_from": result.skipped,
        "by_status": by_status,
        "passed": passed,
        "pass_rate": passed / n if n else None,
        "pass_criteria": dict(c.passes),
        "parameters": {p.path: {"kind": p.kind, "args": list(p.args)} for p in c.parameters},
        "max_ex_m": stats("max_ex_m"),
        "rms_ex_m": stats("rms_ex_m"),
        "max_theta_c_deg": stats("max_theta_c_deg"),
        "worst": [
            {
                "run": r["run"],
                "status": r["status"],
                "reason": r["reason"],
                "max_ex_m": r["max_ex_m"],
                "values": {p.path: r[p.path] for p in c.parameters},
                "replay": f"vtol-sim run replay/run-{r['run']:07d}.yaml",
            }
            for r in worst
        ],
        "wall_s": result.wall_s,
        "workers": result.workers,
        "run_wall_s_sum": result.busy_s,
        "efficiency": result.efficiency,
    }


def _replay_file(c: Campaign, r: dict, path: Path) -> None:
    values = {"seed": r["seed"], **{p.path: r[p.path] for p in c.parameters}}
    doc = c.document(values)
    doc["name"] = f"{c.name}-run-{r['run']:07d}"
    doc["description"] = f"run {r['run']} of campaign {c.name} ({c.source}): {values}"
    path.write_text(
        f"# run {r['run']} of campaign {c.name}: vtol-sim run {path.name} flies it again\n"
        + yaml.safe_dump(doc, sort_keys=False)
    )


def write_report(c: Campaign, out: Path, rows: list[dict], result, figures: bool = True) -> tuple[dict, list[Path]]:
    """``summary.json``, ``replay/run-*.yaml`` of the worst runs, ``figures/*.png``; returns the summary
    and the files written."""
    out = Path(out)
    s = summarize_campaign(c, rows, result)
    written = []
    rdir = out / "replay"
    rdir.mkdir(parents=True, exist_ok=True)
    for w in s["worst"]:
        r = next(x for x in rows if x["run"] == w["run"])
        p = rdir / f"run-{r['run']:07d}.yaml"
        _replay_file(c, r, p)
        w["replay"] = f"vtol-sim run {p}"
        written.append(p)
    sp = out / "summary.json"
    sp.write_text(json.dumps(s, indent=1, default=float) + "\n")
    written.insert(0, sp)
    if figures and rows:
        written += _figures(c, out / "figures", rows)
    return s, written


def _figures(c: Campaign, fdir: Path, rows: list[dict]) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fdir.mkdir(parents=True, exist_ok=True)
    out = []
    ok = np.array([r["passed"] for r in rows])
    ex = np.array([r["max_ex_m"] if r["max_ex_m"] is not None else math.nan for r in rows], dtype=float)
    bound = c.passes.get("max_ex_m")
    # the metric against each parameter
    P = list(c.parameters)
    cols = min(3, len(P))
    nrow = math.ceil(len(P) / cols)
    fig, axes = plt.subplots(nrow, cols, figsize=(4.2 * cols, 3.2 * nrow), squeeze=False)
    for ax, p in zip(axes.ravel(), P):
        x = np.array([r[p.path] for r in rows], dtype=float)
        ax.scatter(x[ok], ex[ok], s=4, c="tab:blue", label="pass", alpha=0.5)
        ax.scatter(x[~ok], ex[~ok], s=6, c="tab:red", label="fail", alpha=0.7)
        if bound is not None:
            ax.axhline(bound, color="k", lw=0.8, ls="--", label=f"bound {bound:g} m")
        ax.set_xlabel(p.path)
        ax.set_ylabel(f"max |e_x| after {c.settle:g} s [m]")
        ax.grid(alpha=0.3)
    for ax in axes.ravel()[len(P) :]:
        ax.set_visible(False)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(f"{c.name}: tracking error against each parameter ({len(rows)} runs)")
    fig.tight_layout()
    out.append(fdir / "metric_vs_parameters.png")
    fig.savefig(out[-1], dpi=110)
    plt.close(fig)
    # pass/fail over two parameters: the first two grids, else the two the error follows most
    if len(P) >= 2:
        px, py = _map_axes(P, rows, ex)
        fig, ax = plt.subplots(figsize=(6.0, 4.8))
        x = np.array([r[px.path] for r in rows], dtype=float)
        y = np.array([r[py.path] for r in rows], dtype=float)
        sc = ax.scatter(x, y, s=10, c=ex, cmap="viridis", alpha=0.85)
        fig.colorbar(sc, ax=ax, label=f"max |e_x| after {c.settle:g} s [m]")
        ax.scatter(x[ok], y[ok], s=40, facecolors="none", edgecolors="k", lw=0.8, label="pass")
        bad = np.array([r["status"] != "completed" for r in rows])
        if bad.any():
            ax.scatter(x[bad], y[bad], s=30, marker="x", c="tab:red", label="diverged / refused")
        ax.set_xlabel(px.path)
        ax.set_ylabel(py.path)
        ax.legend(fontsize=8, loc="best")
        ax.set_title(f"{c.name}: {ok.sum()} of {len(rows)} pass")
        ax.grid(alpha=0.3)
        fig.tight_layout()
        out.append(fdir / "pass_fail_map.png")
        fig.savefig(out[-1], dpi=110)
        plt.close(fig)
    # CDFs of the errors
    fig, ax = plt.subplots(figsize=(5.5, 4.0))
    for key, label in (("max_ex_m", "max |e_x|"), ("rms_ex_m", "RMS |e_x|")):
        v = np.sort([r[key] for r in rows if r["status"] == "completed" and r[key] is not None])
        if v.size:
            ax.step(v, np.arange(1, v.size + 1) / v.size, where="post", label=label)
    if bound is not None:
        ax.axvline(bound, color="k", lw=0.8, ls="--", label=f"bound {bound:g} m")
    ax.set_xlabel(f"position error after {c.settle:g} s [m]")
    ax.set_ylabel("fraction of completed runs")
    ax.set_title(f"{c.name}: error CDF")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    out.append(fdir / "error_cdf.png")
    fig.savefig(out[-1], dpi=110)
    plt.close(fig)
    return out


def _map_axes(P, rows, ex):
    """The two parameters of the map: the first two grids, else the two with the largest |correlation|
    with the error (over the completed runs)."""
    import numpy as np

    grids = [p for p in P if p.is_grid]
    if len(grids) >= 2:
        return grids[0], grids[1]
    good = np.isfinite(ex)
    score = []
    for p in P:
        x = np.array([r[p.path] for r in rows], dtype=float)[good]
        r = np.corrcoef(x, ex[good])[0, 1] if good.sum() > 2 and np.std(x) > 0 and np.std(ex[good]) > 0 else 0.0
        score.append(abs(r) if np.isfinite(r) else 0.0)
    order = sorted(range(len(P)), key=lambda i: -score[i])
    return P[order[0]], P[order[1]]
