"""What a worker does: fly a chunk of a campaign's runs in the compiled loop, a row per run. No I/O."""

from __future__ import annotations

import time

from offboard_vtol.config import ConfigError

from ..closed_loop import run_metrics
from .spec import Campaign

__all__ = ["fly_chunk", "passed"]


def passed(m: dict, bounds: dict) -> bool:
    """A run passes when it completed and every bounded metric is at or below its bound."""
    if m.get("status") != "completed":
        return False
    for k, b in bounds.items():
        v = m.get(k)
        if v is None or v > b:
            return False
    return True


def fly_chunk(campaign: Campaign, runs: list[dict]) -> list[dict]:
    """The rows of ``runs`` (each ``{"run", "seed", path: value}``): the values, the metrics,
    ``passed`` and the run's own wall time. A run whose scenario is refused is a row with
    status ``refused`` and the reason; a run that diverges is a row with its reason."""
    out = []
    for values in runs:
        t0 = time.perf_counter()
        try:
            sc, st = campaign.scenario(values)
            m = run_metrics(sc, st, duration=campaign.duration, settle=campaign.settle)
        except ConfigError as e:
            m = {"status": "refused", "reason": str(e)}
        row = dict(values)
        row.update(m)
        row["passed"] = passed(m, campaign.passes)
        row["wall_s"] = time.perf_counter() - t0
        out.append(row)
    return out
