"""The campaign's table on disk: a Parquet part per finished chunk, then one ``runs.parquet``.

A part is written to a temporary name and renamed, so a stopped campaign (Ctrl-C, a killed
process, a lost cluster) leaves only whole parts; ``--resume`` reads them and flies the rest.
``campaign.json`` records which campaign the folder holds (a digest of its runs), so a resume
of another campaign is refused rather than mixed in.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from .spec import METRICS, Campaign

__all__ = ["Table", "schema", "digest"]

_INTS = {
    "rotor_clip_steps",
    "rotor_clip_count",
    "projection_clamps",
    "integral_held_steps",
    "controller_steps",
    "steps",
}


def schema(c: Campaign) -> pa.Schema:
    fields = [pa.field("run", pa.int64()), pa.field("seed", pa.int64())]
    fields += [pa.field(p.path, pa.float64()) for p in c.parameters]
    fields += [pa.field("status", pa.string()), pa.field("reason", pa.string()), pa.field("passed", pa.bool_())]
    for m in (*METRICS, "controller_steps", "steps"):
        fields.append(pa.field(m, pa.int64() if m in _INTS else pa.float64()))
    fields += [pa.field("settle_s", pa.float64()), pa.field("wall_s", pa.float64())]
    return pa.schema(fields)


def digest(c: Campaign, runs: list[dict]) -> str:
    """What identifies a campaign's results: its base scenario, duration, settle time and every run's values."""
    h = hashlib.sha256()
    h.update(json.dumps([c.base, c.duration, c.settle], sort_keys=True, default=str).encode())
    h.update(json.dumps(runs, sort_keys=True).encode())
    return h.hexdigest()[:16]


class Table:
    """The folder ``out/`` of one campaign: ``campaign.json``, ``parts/``, ``runs.parquet``."""

    def __init__(self, out: Path, c: Campaign, runs: list[dict]):
        self.out, self.c = Path(out), c
        self.parts = self.out / "parts"
        self.path = self.out / "runs.parquet"
        self.schema = schema(c)
        self.id = digest(c, runs)

    # -- the folder ------------------------------------------------------------------
    def finished(self) -> set[int]:
        """The runs already in the folder's parts (a part is whole or absent)."""
        done: set[int] = set()
        if self.parts.is_dir():
            for f in sorted(self.parts.glob("part-*.parquet")):
                done.update(pq.read_table(f, columns=["run"]).column("run").to_pylist())
        return done

    def open(self, resume: bool) -> set[int]:
        """Check the folder and return the runs to skip: none unless ``resume`` (refused when the
        folder holds another campaign's or, without ``resume``, this one's finished runs)."""
        meta = self.out / "campaign.json"
        done = self.finished()
        if meta.exists():
            old = json.loads(meta.read_text())
            if old.get("id") != self.id and (done or resume):
                raise FileExistsError(
                    f"{self.out} holds the results of another campaign ({old.get('name')}, id {old.get('id')}): "
                    "give another -o"
                )
        if done and not resume:
            raise FileExistsError(
                f"{self.out} holds {len(done)} finished runs of this campaign: --resume to fly the rest"
            )
        self.parts.mkdir(parents=True, exist_ok=True)
        meta.write_text(json.dumps({"name": self.c.name, "id": self.id, "campaign": self.c.source}, indent=1) + "\n")
        return done if resume else set()

    def write_part(self, rows: list[dict]) -> Path:
        """One finished chunk as a whole part (temporary name, then renamed)."""
        cols = {f.name: [r.get(f.name) for r in rows] for f in self.schema}
        t = pa.table(cols, schema=self.schema)
        first = min(r["run"] for r in rows)
        dest = self.parts / f"part-{first:07d}.parquet"
        tmp = dest.with_suffix(".tmp")
        pq.write_table(t, tmp)
        os.replace(tmp, dest)
        return dest

    def consolidate(self) -> pa.Table:
        """Every finished run in run order, written as ``runs.parquet`` (also after a stop)."""
        files = sorted(self.parts.glob("part-*.parquet")) if self.parts.is_dir() else []
        tables = [pq.read_table(f, schema=self.schema) for f in files]
        t = pa.concat_tables(tables) if tables else self.schema.empty_table()
        t = t.sort_by("run")
        tmp = self.path.with_suffix(".tmp")
        pq.write_table(t, tmp)
        os.replace(tmp, self.path)
        return t
