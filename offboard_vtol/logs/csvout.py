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


MERGE_MAX_LIST = 32  # a message with a longer list, or a list of objects, is array-valued


def array_valued(obj) -> bool:
    """A message holding a list of objects (``/reference/path``'s poses) or of more than
    :data:`MERGE_MAX_LIST` values: one merged row of it would be thousands of columns."""
    if isinstance(obj, dict):
        return any(array_valued(v) for v in obj.values())
    if isinstance(obj, (list, tuple)):
        return len(obj) > MERGE_MAX_LIST or any(isinstance(v, (dict, list, tuple)) for v in obj)
    return False


class _CsvSink:
    """One CSV per stream, columns from the first row of each (files open one at a time per stream;
    rows are written as they come: memory by streams, not by the file)."""

    def __init__(self, out_dir, stem: str):
        self.dir = Path(out_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.stem = stem
        self.files: dict[str, list] = {}
        self.written: list[tuple[Path, int]] = []

    def add(self, stream: str, t: float, row: dict) -> None:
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
        return self.written


def _merge(rows, out_dir, stem: str, named) -> tuple[list, list]:
    """One table of every stream, forward-filled, in two passes over the log (``rows()`` yields
    ``(t, stream, obj)`` each time it is called), so memory holds the columns, not the rows.
    Array-valued streams are left out unless ``named``; returns ``(written, left_out)``."""
    cols: list[str] = []
    seen: set[str] = set()
    left_out: set[str] = set()
    for _t, stream, obj in rows():
        if stream in left_out:
            continue
        if (named is None or stream not in named) and array_valued(obj):
            left_out.add(stream)
            continue
        for c in flatten(obj):
            key = f"{stream}.{c}"
            if key not in seen:
                seen.add(key)
                cols.append(key)
    index = {c: i for i, c in enumerate(cols)}
    path = Path(out_dir) / f"{stem}_merged.csv"
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    n = 0
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["timestamp"] + cols)
        last: list = [None] * len(cols)
        for t, stream, obj in rows():
            if stream in left_out:
                continue
            for c, v in flatten(obj).items():
                i = index.get(f"{stream}.{c}")
                if i is not None:
                    last[i] = v
            w.writerow([f"{t:.8f}"] + [_cell(v) for v in last])
            n += 1
    return [(path, n)], sorted(left_out)


def _cell(v):
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    return v


def _to_csv(rows, rep: ReadReport, out_dir, stem: str, merge: bool, named) -> list:
    """Write ``rows(report)`` (``(t, stream, obj)``; the first pass fills ``rep``, a merge reads twice)
    as one CSV per stream, or one merged table."""
    if merge:
        passes = iter((rep, ReadReport(rep.path)))
        written, rep.left_out = _merge(lambda: rows(next(passes)), out_dir, stem, named)
        return written
    sink = _CsvSink(out_dir, stem)
    try:
        for t, stream, obj in rows(rep):
            sink.add(stream, t, flatten(obj))
    finally:
        written = sink.close()
    return written


def tlog2csv(src, out_dir, types=None, merge: bool = False) -> tuple[ReadReport, list]:
    rep = ReadReport(str(src))
    want = set(types) if types else None
    seen: set[str] = set()

    def rows(report):
        for t, msg in read_tlog(src, report):
            name = msg.get_type()
            if want is None or name in want:
                seen.add(name)
                yield t, name, msg_dict(msg)

    written = _to_csv(rows, rep, out_dir, Path(src).stem, merge, want)
    rep.unmatched = sorted(want - seen) if want is not None else []
    return rep, written


def mcap2csv(src, out_dir, topics=None, merge: bool = False) -> tuple[ReadReport, list]:
    rep = ReadReport(str(src))
    seen: set[str] = set()

    def rows(report):
        for topic, _s, log_ns, _p, obj in read_mcap(src, report, topics=topics):
            seen.add(topic)
            yield log_ns * 1e-9, topic, obj

    written = _to_csv(rows, rep, out_dir, Path(src).stem, merge, set(topics) if topics else None)
    rep.unmatched = sorted(set(topics) - seen) if topics else []
    return rep, written
