"""Raw MAVLink logs in the ``.tlog`` format: each record an 8-byte big-endian
timestamp [us since the UNIX epoch] then the packet, as pymavlink writes and
``mavlogdump.py`` reads them (ecosystem reference, section B2).

The writer flushes at least every ``flush_s`` seconds, so a killed process loses
at most that much; :meth:`TlogWriter.close` is idempotent.
"""
from __future__ import annotations

import struct
import time
from pathlib import Path

__all__ = ["TlogWriter"]

_HDR = struct.Struct(">Q")


class TlogWriter:
    def __init__(self, path, flush_s: float = 0.5):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f = open(self.path, "wb")
        self.flush_s = flush_s
        self._last_flush = time.monotonic()
        self.records = 0

    def write(self, packet: bytes, t_unix_s: float | None = None) -> None:
        if self._f is None or not packet:
            return
        usec = int((time.time() if t_unix_s is None else t_unix_s) * 1e6) & ~3   # low bits: link id 0
        self._f.write(_HDR.pack(usec) + bytes(packet))
        self.records += 1
        now = time.monotonic()
        if now - self._last_flush >= self.flush_s:
            self._f.flush()
            self._last_flush = now

    def close(self) -> None:
        if self._f is not None:
            self._f.flush()
            self._f.close()
            self._f = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
