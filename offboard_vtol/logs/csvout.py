"""CSV out of tlog and MCAP: a file per message type or topic, flattened fields, or one merged table."""

from __future__ import annotations

import csv
from pathlib import Path

from .mcapfile import read_mcap
from .report import ReadReport
from .tlog import msg_dict, read_tlog

__all__ = ["tlog2csv", "mcap2csv", "flatten"]


def flatten(obj, prefix="", out=None) -> dict:
    out = {} if out is None else out
    if isinstance(obj, dict):
        for k, v in obj.items():
            flatten(v, f"{prefix}.{k}" if prefix else str(k), out)
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            flatten(v, f"{prefix}_{i}", out)
    else:
        out[prefix] = obj
    return out


class _CsvSink:
    """One CSV per stream, columns from the first row of each, plus an optional merged table."""

    def __init__(self, out_dir, stem: str, merge: bool):
        self.dir = Path(out_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.stem, self.merge = stem, merge
        self.files: dict[str, list] = {}
        self.rows: list[tuple] = []
        self.written: list[tuple[Path, int]] = []

    def add(self, stream: str, t: float, row: dict) -> None:
        if self.merge:
            self.rows.append((t, stream, row))
            return
        ent = self.files.get(stream)
        if ent is None:
            safe = stream.strip("/").replace("/", "_") or "root"
            path = self.dir / f"{self.stem}_{safe}.csv"
            fh = open(path, "w", newline="")
            w = csv.writer(fh)
            cols = list(row)
            w.writerow(["timestamp"] + cols)
            ent = self.files[stream] = [path, fh, w, cols, 0]
        path, fh, w, cols, n = ent
        w.writerow([f"{t:.8f}"] + [_cell(row.get(c)) for c in cols])
        ent[4] += 1

    def close(self) -> list[tuple[Path, int]]:
        for path, fh, _w, _c, n in self.files.values():
            fh.close()
            self.written.append((path, n))
        if self.merge:
            cols: list[str] = []
            seen = set()
            for _t, s, row in self.rows:
                for c in row:
                    key = f"{s}.{c}"
                    if key not in seen:
                        seen.add(key)
                        cols.append(key)
            path = self.dir / f"{self.stem}_merged.csv"
            with open(path, "w", newline="") as fh:
                w = csv.writer(fh)
                w.writerow(["timestamp"] + cols)
                last: dict[str, object] = {}
                for t, s, row in self.rows:  # forward-filled
                    for c, v in row.items():
                        last[f"{s}.{c}"] = v
                    w.writerow([f"{t:.8f}"] + [_cell(last.get(c)) for c in cols])
            self.written.append((path, len(self.rows)))
        return self.written


def _cell(v):
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    return v


def tlog2csv(src, out_dir, types=None, merge: bool = False) -> tuple[ReadReport, list]:
    rep = ReadReport(str(src))
    sink = _CsvSink(out_dir, Path(src).stem, merge)
    want = set(types) if types else None
    seen: set[str] = set()
    try:
        for t, msg in read_tlog(src, rep):
            name = msg.get_type()
            if want is not None and name not in want:
                continue
            seen.add(name)
            sink.add(name, t, flatten(msg_dict(msg)))
    finally:
        written = sink.close()
    rep.unmatched = sorted(want - seen) if want is not None else []
    return rep, written


def mcap2csv(src, out_dir, topics=None, merge: bool = False) -> tuple[ReadReport, list]:
    rep = ReadReport(str(src))
    sink = _CsvSink(out_dir, Path(src).stem, merge)
    seen: set[str] = set()
    try:
        for topic, _s, log_ns, _p, obj in read_mcap(src, rep, topics=topics):
            seen.add(topic)
            sink.add(topic, log_ns * 1e-9, flatten(obj))
    finally:
        written = sink.close()
    rep.unmatched = sorted(set(topics) - seen) if topics else []
    return rep, written
