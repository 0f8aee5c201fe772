"""``vtol-log info``: what a log holds (types or topics, counts, rates, duration)."""

from __future__ import annotations

from .columns import log_columns
from .mcapfile import read_mcap
from .report import ReadReport, kind_of
from .tlog import read_tlog
from .ulog import open_ulog

__all__ = ["info"]


def info(path) -> tuple[str, ReadReport]:
    kind = kind_of(path)
    rep = ReadReport(str(path))
    lines = [f"{path}: {kind}"]
    times: dict[str, list] = {}
    if kind == "tlog":
        for t, msg in read_tlog(path, rep):
            times.setdefault(msg.get_type(), []).append(t)
    elif kind == "mcap":
        for topic, schema, log_ns, _p, _o in read_mcap(path, rep):
            times.setdefault(f"{topic} [{schema}]", []).append(log_ns * 1e-9)
        try:
            from mcap.reader import make_reader

            with open(path, "rb") as f:
                r = make_reader(f)
                meta = [m.name for m in r.iter_metadata()]
                att = [a.name for a in r.iter_attachments()]
            lines.append(f"  metadata: {', '.join(meta) or 'none'}; attachments: {', '.join(att) or 'none'}")
        except Exception:
            lines.append("  metadata: unreadable (no summary: truncated?)")
    elif kind == "ulog":
        ulog = open_ulog(path, rep)
        if ulog is not None:
            for d in ulog.data_list:
                times[f"{d.name}[{d.multi_id}]"] = list(d.data["timestamp"] * 1e-6)
                rep.records += len(d.data["timestamp"])
    else:
        cols, rep, _ = log_columns(path)
        if cols:
            t = cols.get("t", next(iter(cols.values())))
            lines.append(f"  {len(cols)} columns, {len(t)} rows, {t[-1] - t[0]:.3f} s" if len(t) else "  no rows")
        return "\n".join(lines + ([f"  {rep.line()}"] if not rep.ok else [])), rep
    allt = [x for v in times.values() for x in v]
    if allt:
        dur = max(allt) - min(allt)
        lines.append(f"  duration {dur:.3f} s, {sum(len(v) for v in times.values())} messages, {len(times)} streams")
        w = max(len(k) for k in times)
        for k in sorted(times):
            v = times[k]
            span = max(v) - min(v)
            rate = (len(v) - 1) / span if span > 0 else 0.0
            lines.append(f"  {k:<{w}}  {len(v):8d}  {rate:9.2f} Hz")
    else:
        lines.append("  no messages")
    if not rep.ok:
        lines.append(f"  {rep.line()}")
    return "\n".join(lines), rep
