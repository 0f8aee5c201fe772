"""Drive a campaign on Dask: a ``LocalCluster`` on this machine's cores, or an existing scheduler.

The runs are split in chunks (``chunk`` runs per task, so the scheduler's overhead per run is
small); each finished chunk is a Parquet part at once. A worker that dies is the scheduler's
business: its tasks go to another worker and are flown again (``distributed`` allows a task
three worker deaths before it gives up; the campaign then ends with the runs it has). Ctrl-C
cancels what is queued, keeps every finished part and writes ``runs.parquet`` from them.
"""

from __future__ import annotations

import logging
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from .spec import Campaign
from .table import Table
from .work import fly_chunk

if TYPE_CHECKING:
    import pyarrow as pa

__all__ = ["CampaignResult", "run_campaign"]

log = logging.getLogger("vtol-sim.campaign")


@dataclass
class CampaignResult:
    status: str  # completed | interrupted | failed
    table: pa.Table  # every finished run
    flown: int  # runs flown by this invocation
    skipped: int  # runs found finished (--resume)
    wall_s: float
    busy_s: float  # the runs' own wall time, summed over workers
    workers: int
    reason: str = ""

    @property
    def efficiency(self) -> float | None:
        """busy time / (workers x wall): 1 means no scheduling, start-up or idle cost at all."""
        return self.busy_s / (self.workers * self.wall_s) if self.wall_s > 0 and self.flown else None


class InterruptedSyncFilter(logging.Filter):
    """Drops the one traceback Ctrl-C leaves behind: ``distributed``'s ``sync()``, interrupted, has
    a callback fail in its own ``cancel`` (``NameError`` on the free variable ``future``), which
    tornado logs. Harmless once interrupted; every other record passes."""

    def filter(self, record: logging.LogRecord) -> bool:
        ei = record.exc_info
        if not ei or not isinstance(ei[1], NameError):
            return True
        tb = ei[2]
        while tb is not None and tb.tb_next is not None:
            tb = tb.tb_next
        code = tb.tb_frame.f_code if tb is not None else None
        return not (code is not None and code.co_name == "cancel" and "distributed" in code.co_filename)


def _client(scheduler: str | None, workers: int | None):
    from dask.distributed import Client, LocalCluster

    if not log.isEnabledFor(logging.DEBUG):  # the cluster's own chatter only with -v
        logging.getLogger("distributed").setLevel(logging.WARNING)
    tornado_log = logging.getLogger("tornado.application")
    if not any(isinstance(f, InterruptedSyncFilter) for f in tornado_log.filters):
        tornado_log.addFilter(InterruptedSyncFilter())

    if scheduler:
        return Client(scheduler, timeout="30s"), None
    n = workers or os.cpu_count() or 1
    cluster = LocalCluster(
        n_workers=n,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        silence_logs=logging.ERROR,
    )
    return Client(cluster), cluster


def run_campaign(
    c: Campaign,
    out: Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    resume: bool = False,
    progress: bool = True,
    on_part=None,
) -> CampaignResult:
    """Fly every run of ``c`` not already finished in ``out``; see the module docstring.

    ``on_part(n_finished)`` (optional) is called after each part is written (tests use it to
    interrupt or kill a worker at a known point)."""
    runs = c.table()
    table = Table(out, c, runs)
    done = table.open(resume)
    todo = [r for r in runs if r["run"] not in done]
    chunks = [todo[i : i + c.chunk] for i in range(0, len(todo), c.chunk)]
    status, reason = "completed", ""
    flown, busy = 0, 0.0
    t0 = time.perf_counter()
    n_workers = 0
    bar = None
    if chunks:
        from dask.distributed import as_completed

        client, cluster = _client(scheduler, workers)
        try:
            n_workers = len(client.scheduler_info(n_workers=-1).get("workers", {})) or (workers or 1)
            if progress:
                from tqdm import tqdm

                bar = tqdm(total=len(runs), initial=len(done), unit="run", desc=c.name, mininterval=0.5)
            cref = client.scatter(c, broadcast=True)
            futures = client.map(fly_chunk, [cref] * len(chunks), chunks, pure=False)
            try:
                for fut in as_completed(futures):
                    try:
                        rows = fut.result()
                    except Exception as e:  # the scheduler gave up on a chunk (workers kept dying)
                        status, reason = "failed", f"a chunk failed: {type(e).__name__}: {e}"
                        log.error("campaign: %s", reason)
                        continue
                    table.write_part(rows)
                    flown += len(rows)
                    busy += sum(r["wall_s"] for r in rows)
                    if bar is not None:
                        bar.update(len(rows))
                    if on_part is not None:
                        on_part(flown)
            except KeyboardInterrupt:
                status, reason = "interrupted", f"interrupted after {flown} runs: the finished runs are written"
                client.cancel(futures)
        finally:
            if bar is not None:
                bar.close()
            client.close()
            if cluster is not None:
                cluster.close()
    wall = time.perf_counter() - t0
    t = table.consolidate()
    return CampaignResult(status, t, flown, len(done), wall, busy, max(n_workers, 1), reason)
