"""``vtol-log info``: what a log holds (types or topics, counts, rates, duration)."""

from __future__ import annotations

from .columns import log_columns, message_time
from .mcapfile import read_mcap
from .report import ReadReport, kind_of
from .tlog import read_tlog
from .ulog import ulog_records

__all__ = ["info"]


def info(path) -> tuple[str, ReadReport]:
    kind = kind_of(path)
    rep = ReadReport(str(path))
    lines = [f"{path}: {kind}"]
    times: dict[str, list] = {}  # stream -> [count, first t, last t]: memory by streams, not by the file
    clocks: dict[
        str, list
    ] = {}  # the same on the message's own clock (tlog: time_usec/time_boot_ms; MCAP: publish time)

    def seen(key: str, t: float, table: dict = times) -> None:
        s = table.get(key)
        if s is None:
            table[key] = [1, t, t]
        else:
            s[0] += 1
            s[1], s[2] = min(s[1], t), max(s[2], t)

    if kind == "tlog":
        for t, msg in read_tlog(path, rep):
            key = f"{msg.get_type()} ({msg.get_srcSystem()}/{msg.get_srcComponent()})"
            seen(key, t)
            if hasattr(msg, "time_usec") or hasattr(msg, "time_boot_ms"):
                seen(key, message_time(msg, t), clocks)
    elif kind == "mcap":
        for topic, schema, log_ns, pub_ns, _o in read_mcap(path, rep):
            key = f"{topic} [{schema}]"
            seen(key, log_ns * 1e-9)
            seen(
                key, pub_ns * 1e-9, clocks
            )  # equal to the log time in our own files; a tlog's message time after tlog2mcap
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
        for rec in ulog_records(path, rep):
            seen(f"{rec.topic}[{rec.multi_id}]", rec.timestamp * 1e-6)
    else:
        cols, rep, _ = log_columns(path)
        if cols:
            t = cols.get("t", next(iter(cols.values())))
            lines.append(f"  {len(cols)} columns, {len(t)} rows, {t[-1] - t[0]:.3f} s" if len(t) else "  no rows")
        return "\n".join(lines + ([f"  {rep.line()}"] if not rep.ok else [])), rep
    if times:
        dur = max(v[2] for v in times.values()) - min(v[1] for v in times.values())
        own = max((v[2] - v[1] for v in clocks.values()), default=dur)  # the longest stream on its own clock
        span = f"duration {dur:.3f} s" + (
            f" recorded, {own:.3f} s on the messages' own clock" if abs(own - dur) > 1e-3 else ""
        )
        lines.append(f"  {span}, {sum(v[0] for v in times.values())} messages, {len(times)} streams")
        if kind in ("tlog", "mcap"):
            lines.append("  (stream, count, rate on the message's own clock where it has one)")
        w = max(len(k) for k in times)
        for k in sorted(times):
            n, t0, t1 = clocks.get(k, times[k])  # the vehicle's time stamps, not the recorder's
            span = t1 - t0
            rate = (n - 1) / span if span > 0 else 0.0
            lines.append(f"  {k:<{w}}  {times[k][0]:8d}  {rate:9.2f} Hz")
    else:
        lines.append("  no messages")
    if not rep.ok:
        lines.append(f"  {rep.line()}")
    return "\n".join(lines), rep
