"""A streaming reader of PX4 ULog files: one message at a time, memory bounded whatever the file's size.

pyulog parses a whole file into arrays (a 1 GiB log is gigabytes in memory); the log tools
need one pass in time order. :func:`iter_ulog` follows the format of PX4's ULog specification
(``docs/en/dev_log/ulog_file_format.md``): the 16-byte header, then messages of
``uint16 size, uint8 type``: definitions (``B`` flag bits, ``F`` formats, ``I``/``M`` info,
``P``/``Q`` parameters), subscriptions (``A``, ``R``), data (``D``), logging (``L``, ``C``),
``S`` sync and ``O`` dropouts. Each format is compiled once into a ``struct`` with the flattened
field names pyulog uses (``q[0]``, nested ``a.b``, padding dropped). A malformed message (an
unknown type, a size past the end, a subscription to a format never defined) is counted and the
reader resynchronises on the next sync magic, as PX4's own tools do; a file that ends inside a
message stops there with the offset said.

Yields :class:`UlogRecord` s in file order (PX4 writes them in time order); ``topics`` limits
the data records decoded (the others are skipped unparsed).
"""

from __future__ import annotations

import struct
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["iter_ulog", "UlogRecord", "UlogStats", "ULOG_MAGIC"]

ULOG_MAGIC = b"ULog\x01\x12\x35"
SYNC_MAGIC = bytes([0x2F, 0x73, 0x13, 0x20, 0x25, 0x0C, 0xBB, 0x12])
_CHUNK = 1 << 16
_KINDS = frozenset("BFIMPQARDLCSO")  # the message types of the specification
_MAX_NESTING = 8

_BASIC = {
    "int8_t": "b",
    "uint8_t": "B",
    "int16_t": "h",
    "uint16_t": "H",
    "int32_t": "i",
    "uint32_t": "I",
    "int64_t": "q",
    "uint64_t": "Q",
    "float": "f",
    "double": "d",
    "bool": "?",
    "char": "b",  # as pyulog reads it: int8
}


@dataclass
class UlogRecord:
    """One record: ``kind`` is ``data`` (``topic``, ``multi_id``, ``fields``), ``info``/``param``
    (``key``, ``value``), ``log`` (``level``, ``text``, ``timestamp``) or ``dropout`` (``duration_ms``)."""

    kind: str
    topic: str = ""
    multi_id: int = 0
    timestamp: int = 0  # us, the record's own timestamp where it has one
    fields: dict = field(default_factory=dict)
    key: str = ""
    value: object = None
    level: int = 0
    text: str = ""
    duration_ms: int = 0


@dataclass
class UlogStats:
    """What one pass saw: counts by kind, the bad messages skipped, where and why it stopped."""

    version: int = 0
    start_us: int = 0
    data: dict = field(default_factory=dict)  # "topic[multi_id]" -> records
    bad: int = 0
    dropouts: int = 0
    stopped: str = ""
    offset: int = 0


class _Format:
    """A compiled message format: the struct and the flattened names of its fields."""

    def __init__(self, st: struct.Struct, names: list[str], keep: list[int], trailing_pad: int = 0):
        self.struct, self.names, self.keep = st, names, keep
        self.min_size = st.size - trailing_pad  # PX4 does not log a format's trailing padding

    def decode(self, payload: bytes) -> dict | None:
        if len(payload) < self.min_size:
            return None
        if len(payload) < self.struct.size:
            payload = payload + bytes(self.struct.size - len(payload))
        vals = self.struct.unpack_from(payload)
        return {self.names[i]: vals[k] for i, k in enumerate(self.keep)}


def _parse_format(text: str) -> tuple[str, list[tuple[str, int, str]]]:
    """``"name:type f;type[n] g;"`` -> ``(name, [(type, count, field), ...])``."""
    name, _, body = text.partition(":")
    out = []
    for part in body.split(";"):
        part = part.strip()
        if not part:
            continue
        typ, _, fname = part.rpartition(" ")
        n = 1
        if typ.endswith("]") and "[" in typ:
            typ, _, cnt = typ[:-1].partition("[")
            n = int(cnt)
        if not typ or not fname or n < 0:
            raise ValueError(f"bad field {part!r}")
        out.append((typ, n, fname))
    return name, out


def _compile(name: str, raw: dict, cache: dict, depth: int = 0) -> tuple[str, list[str], list[bool]]:
    """The struct codes, names and keep-flags of format ``name`` (nested formats inlined)."""
    if name in cache:
        return cache[name]
    if depth > _MAX_NESTING or name not in raw:
        raise ValueError(f"format {name!r} undefined or nested too deep")
    codes, names, keep = [], [], []
    for typ, n, fname in raw[name]:
        pad = fname.startswith("_padding")
        if typ in _BASIC:
            c = _BASIC[typ]
            codes.append(c * n)  # a char[n] is n int8 values, as pyulog reads it
            for k in range(n):
                names.append(fname if n == 1 else f"{fname}[{k}]")
                keep.append(not pad)
        else:
            sc, sn, sk = _compile(typ, raw, cache, depth + 1)
            for k in range(n):
                codes.append("".join(sc))
                pre = fname if n == 1 else f"{fname}[{k}]"
                names.extend(f"{pre}.{x}" for x in sn)
                keep.extend(sk)
    cache[name] = (codes, names, keep)
    return cache[name]


def _value(key: str, data: bytes):
    """An info/parameter value from its ``"type name"`` key."""
    typ, _, _ = key.partition(" ")
    if typ.startswith("char["):
        return data.decode("utf-8", "replace").rstrip("\0")
    c = _BASIC.get(typ)
    if c is None or len(data) < struct.calcsize("<" + c):
        return data
    return struct.unpack_from("<" + c, data)[0]


class _Reader:
    """Buffered sequential reads of a file, with the absolute offset known."""

    def __init__(self, f):
        self.f, self.buf, self.pos, self.base = f, b"", 0, 0

    def take(self, n: int) -> bytes | None:
        while len(self.buf) - self.pos < n:
            more = self.f.read(max(_CHUNK, n))
            if not more:
                return None
            self.buf = self.buf[self.pos :] + more
            self.base += self.pos
            self.pos = 0
        out = self.buf[self.pos : self.pos + n]
        self.pos += n
        return out

    @property
    def offset(self) -> int:
        return self.base + self.pos

    def goto(self, off: int) -> None:
        """Continue reading at absolute offset ``off``."""
        if self.base <= off <= self.base + len(self.buf):
            self.pos = off - self.base
        else:
            self.f.seek(off)
            self.buf, self.pos, self.base = b"", 0, off

    def resync(self) -> bool:
        """Skip to just after the next sync magic; False at the end of the file."""
        while True:
            i = self.buf.find(SYNC_MAGIC, self.pos)
            if i >= 0:
                self.pos = i + len(SYNC_MAGIC)
                return True
            keep = max(self.pos, len(self.buf) - len(SYNC_MAGIC) + 1)
            more = self.f.read(_CHUNK)
            if not more:
                self.pos = len(self.buf)
                return False
            self.base += keep
            self.buf, self.pos = self.buf[keep:] + more, 0


def iter_ulog(path, topics: Iterable[str] | None = None, stats: UlogStats | None = None) -> Iterator[UlogRecord]:
    """The records of the ULog at ``path``, one at a time (see the module docstring)."""
    st = stats if stats is not None else UlogStats()
    want = set(topics) if topics is not None else None
    raw_formats: dict[str, list] = {}
    compiled: dict[str, tuple] = {}
    subs: dict[int, tuple[str, int, _Format | None]] = {}
    with open(Path(path), "rb") as f:
        r = _Reader(f)
        head = r.take(16)
        if head is None or head[:7] != ULOG_MAGIC:
            st.stopped, st.offset = "not a ULog (no ULog magic at the start)", 0
            return
        st.version = head[7]
        st.start_us = struct.unpack_from("<Q", head, 8)[0]
        while True:
            at = r.offset
            h = r.take(3)
            if h is None:
                break
            size, kind = struct.unpack("<HB", h)
            if chr(kind) not in _KINDS:  # not a message: count it and find the next sync point
                st.bad += 1
                r.goto(at + 1)
                if not r.resync():
                    break
                continue
            body = r.take(size)
            if body is None:
                st.stopped, st.offset = f"the file ends inside a message (at byte {at})", at
                break
            try:
                rec = _handle(chr(kind), body, raw_formats, compiled, subs, want, st)
            except (ValueError, struct.error, UnicodeDecodeError):
                rec = False
            if rec is False:  # malformed: count it and find the next sync point after its first byte
                st.bad += 1
                r.goto(at + 1)
                if not r.resync():
                    break
                continue
            if rec is not None:
                yield rec


def _handle(kind, body, raw_formats, compiled, subs, want, st):
    """One message: a record to yield, None (nothing to yield), or False (malformed)."""
    if kind == "D":
        msg_id = struct.unpack_from("<H", body)[0]
        sub = subs.get(msg_id)
        if sub is None:
            return False
        topic, multi, fmt = sub
        if fmt is None:
            return None  # a topic not asked for: skipped unparsed
        fields = fmt.decode(body[2:])
        if fields is None:
            return False
        key = f"{topic}[{multi}]"
        st.data[key] = st.data.get(key, 0) + 1
        return UlogRecord("data", topic=topic, multi_id=multi, timestamp=int(fields.get("timestamp", 0)), fields=fields)
    if kind == "F":
        name, flds = _parse_format(body.decode("ascii", "replace"))
        raw_formats[name] = flds
        compiled.clear()  # a later format may complete an earlier one's nesting
        return None
    if kind == "A":
        multi, msg_id = struct.unpack_from("<BH", body)
        topic = body[3:].decode("ascii", "replace")
        fmt = None
        if want is None or topic in want:
            codes, names, keep = _compile(topic, raw_formats, compiled)
            st_ = struct.Struct("<" + "".join(codes))
            idx = [i for i, k in enumerate(keep) if k]
            pad = 0
            for typ, n, fname in reversed(raw_formats[topic]):
                if not (fname.startswith("_padding") and typ in _BASIC):
                    break
                pad += struct.calcsize("<" + _BASIC[typ]) * n
            fmt = _Format(st_, [names[i] for i in idx], idx, pad)
            if st_.size > 65535:
                return False
        subs[msg_id] = (topic, multi, fmt)
        return None
    if kind == "R":
        subs.pop(struct.unpack_from("<H", body)[0], None)
        return None
    if kind in ("I", "P"):
        n = body[0]
        key = body[1 : 1 + n].decode("ascii", "replace")
        return UlogRecord("info" if kind == "I" else "param", key=key, value=_value(key, body[1 + n :]))
    if kind == "M":
        n = body[1]
        key = body[2 : 2 + n].decode("ascii", "replace")
        return UlogRecord("info", key=key, value=_value(key, body[2 + n :]))
    if kind == "Q":
        return None  # parameter defaults: not needed by the tools
    if kind == "L":
        level, ts = struct.unpack_from("<BQ", body)
        return UlogRecord("log", level=level, timestamp=ts, text=body[9:].decode("utf-8", "replace"))
    if kind == "C":
        level, _tag, ts = struct.unpack_from("<BHQ", body)
        return UlogRecord("log", level=level, timestamp=ts, text=body[11:].decode("utf-8", "replace"))
    if kind == "O":
        st.dropouts += 1
        return UlogRecord("dropout", duration_ms=struct.unpack_from("<H", body)[0])
    if kind in ("B", "S"):
        return None
    return False
