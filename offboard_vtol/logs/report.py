"""What a log reader found: :class:`ReadReport`, and the one-line errors of unreadable files."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["ReadReport", "LogError", "kind_of", "progress"]


class LogError(Exception):
    """A file that cannot be opened or has an unknown type: one line for the user."""


@dataclass
class ReadReport:
    path: str
    records: int = 0
    bad: int = 0  # records dropped (bad CRC, unknown id, undecodable)
    stopped: str = ""  # why reading stopped early ("" = read to the end)
    offset: int | None = None  # byte offset where it stopped
    counts: dict = field(default_factory=dict)
    unmatched: list = field(default_factory=list)  # names asked for (--types, --topics) that matched nothing
    left_out: list = field(default_factory=list)  # streams a merge left out (array-valued, not named)
    written: int = 0  # messages written by a converter (every one read, or those it converts, and derived ones)

    @property
    def ok(self) -> bool:
        return not self.stopped

    def line(self) -> str:
        if self.ok:
            return f"{self.path}: read {self.records} records" + (f", dropped {self.bad} bad ones" if self.bad else "")
        return (
            f"{self.path}: stopped at byte {self.offset}: {self.stopped}; converted the {self.records} "
            f"records before it" + (f" (dropped {self.bad} bad ones)" if self.bad else "")
        )


def kind_of(path) -> str:
    p = Path(path)
    ext = p.suffix.lower()
    kinds = {".tlog": "tlog", ".mcap": "mcap", ".ulg": "ulog", ".csv": "csv"}
    if ext not in kinds:
        raise LogError(f"{p}: unknown log type {ext or '(none)'}: expected .tlog, .mcap, .ulg or .csv")
    if not p.is_file():
        raise LogError(f"{p}: no such file")
    if not os.access(p, os.R_OK):
        raise LogError(f"{p}: not readable")
    return kinds[ext]


def progress(total: int, desc: str):
    from tqdm import tqdm

    return tqdm(total=total, unit="B", unit_scale=True, desc=desc, leave=False, disable=None if total > 8e6 else True)
