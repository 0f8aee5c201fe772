"""``vtol-log``: flight-log tools (tlog, MCAP, ULog, CSV).

  vtol-log tlog2mcap IN.tlog -o OUT.mcap
  vtol-log tlog2csv IN.tlog -o DIR [--types A,B] [--merge]
  vtol-log mcap2csv IN.mcap -o DIR [--topics T1,T2] [--merge]
  vtol-log ulog2mcap IN.ulg -o OUT.mcap
  vtol-log plot IN -o DIR [--theta-m-deg DEG]
  vtol-log info IN
  vtol-log dump IN.tlog [--types A,B] [--limit N]

One line per file written. Exit codes: 0 done; 1 the input is damaged (what was
readable is converted, and the message says where it stopped); 2 the input cannot
be read at all, or a usage error.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from .. import logs as lt
from ..config.limits import ranged
from . import setup_logging, verbose_parent

log = logging.getLogger("vtol-log")


def _list(text):
    return [t.strip() for t in text.split(",") if t.strip()] if text else None


def _report(rep) -> int:
    if rep.ok:
        print(rep.line(), file=sys.stderr)
        return 0
    print(f"vtol-log: {rep.line()}", file=sys.stderr)
    return 1


def _need(kind, path):
    k = lt.kind_of(path)
    if k != kind:
        raise lt.LogError(
            f"{path}: this command reads .{ {'tlog': 'tlog', 'mcap': 'mcap', 'ulog': 'ulg'}[kind] } files"
        )


def cmd_tlog2mcap(a) -> int:
    _need("tlog", a.input)
    rep = lt.tlog2mcap(a.input, a.output)
    derived = rep.written - rep.records
    print(
        f"wrote {a.output} ({rep.written} messages: the {rep.records} MAVLink ones read, "
        f"{derived} derived /tf and /vehicle/pose)"
    )
    return _report(rep)


def cmd_ulog2mcap(a) -> int:
    _need("ulog", a.input)
    rep = lt.ulog2mcap(a.input, a.output)
    print(f"wrote {a.output} ({rep.written} messages from the {rep.records} ULog records read)")
    return _report(rep)


def _csv_done(rep, written) -> int:
    for path, n in written:
        print(f"wrote {path} ({n} rows)")
    rc = _report(rep)
    for name in rep.left_out:
        print(f"left out of the merge: {name} (array-valued: name it in --types/--topics to keep it)")
    for name in rep.unmatched:  # a typo in --types/--topics is not a silent empty result
        print(f"vtol-log: warning: {name!r} matched nothing in {rep.path}", file=sys.stderr)
    return rc or (1 if rep.unmatched else 0)


def cmd_tlog2csv(a) -> int:
    _need("tlog", a.input)
    return _csv_done(*lt.tlog2csv(a.input, a.output, types=_list(a.types), merge=a.merge))


def cmd_mcap2csv(a) -> int:
    _need("mcap", a.input)
    return _csv_done(*lt.mcap2csv(a.input, a.output, topics=_list(a.topics), merge=a.merge))


def cmd_plot(a) -> int:
    from ..logs.figures import paper_figures

    cols, rep, note = lt.log_columns(a.input)
    if not cols:
        print(f"vtol-log: {a.input}: no time series to plot ({rep.line()})", file=sys.stderr)
        return 1 if lt.kind_of(a.input) else 2
    written, skipped = paper_figures(cols, a.output, theta_M_deg=a.theta_m_deg, title=Path(a.input).name)
    for p in written:
        print(f"wrote {p}")
    for name, why in skipped:
        print(f"not drawn: {name}: {why}")
    return _report(rep)


def cmd_info(a) -> int:
    text, rep = lt.info(a.input)
    print(text)
    return 0 if rep.ok else 1


def cmd_dump(a) -> int:
    """Each message of a tlog on a line, with the project's dialect (SET_ATTITUDE_TARGET's
    ``thrust_body``, which pymavlink's ``mavlogdump.py`` does not know)."""
    _need("tlog", a.input)
    want = set(_list(a.types) or ()) or None
    rep = lt.ReadReport(a.input)
    n, seen = 0, set()
    for t, msg in lt.read_tlog(a.input, rep):
        name = msg.get_type()
        if want is not None and name not in want:
            continue
        seen.add(name)
        d = lt.msg_dict(msg)
        fields = ", ".join(f"{k}: {v:.6g}" if isinstance(v, float) else f"{k}: {v}" for k, v in d.items())
        print(f"{t:.6f} {name} ({msg.get_srcSystem()}/{msg.get_srcComponent()}) {{{fields}}}")
        n += 1
        if a.limit and n >= a.limit:
            break
    rc = _report(rep)
    for name in sorted(want - seen) if want else ():
        print(f"vtol-log: warning: {name!r} matched nothing in {a.input}", file=sys.stderr)
        rc = rc or 1
    return rc


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="vtol-log",
        description="flight-log tools of offboard-vtol",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=__doc__,
    )
    ap.add_argument("-v", "--verbose", action="store_true", help="debug logging to stderr")
    sub = ap.add_subparsers(dest="cmd", required=True)

    def add(name, fn, inp, out=None, help=""):
        p = sub.add_parser(
            name, parents=[verbose_parent()], help=help, formatter_class=argparse.ArgumentDefaultsHelpFormatter
        )
        p.add_argument("input", metavar=inp)
        if out:
            p.add_argument("-o", "--output", required=True, metavar=out, help="where to write")
        p.set_defaults(fn=fn)
        return p

    add("tlog2mcap", cmd_tlog2mcap, "IN.tlog", "OUT.mcap", "MAVLink tlog to MCAP (/mavlink/<TYPE>, ENU /tf)")
    p = add("tlog2csv", cmd_tlog2csv, "IN.tlog", "DIR", "one CSV per message type")
    p.add_argument("--types", "-m", metavar="A,B", help="message types to keep")
    p.add_argument("--merge", action="store_true", help="one wide, forward-filled table")
    p = add("mcap2csv", cmd_mcap2csv, "IN.mcap", "DIR", "one CSV per topic")
    p.add_argument("--topics", "-m", metavar="T1,T2", help="topics to keep")
    p.add_argument("--merge", action="store_true", help="one wide, forward-filled table")
    add("ulog2mcap", cmd_ulog2mcap, "IN.ulg", "OUT.mcap", "PX4 ULog to MCAP (ENU)")
    p = add("plot", cmd_plot, "IN", "DIR", "the paper's figures from any log")
    p.add_argument(
        "--theta-m-deg",
        type=ranged(float, 0.0, 90.0, hi_open=True),
        help="draw the cone theta_M on the trackability figure",
    )
    add("info", cmd_info, "IN", help="topics or message types, counts, rates, duration")
    p = add("dump", cmd_dump, "IN.tlog", help="every message on a line, thrust_body included (mavlogdump-like)")
    p.add_argument("--types", "-m", metavar="A,B", help="message types to print")
    p.add_argument("--limit", type=ranged(int, 0, 10**9), default=0, help="stop after N messages (0: all)")
    a = ap.parse_args(argv)
    setup_logging(a.verbose)
    try:
        return a.fn(a)
    except lt.LogError as e:
        print(f"vtol-log: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"vtol-log: {e.filename or ''}: {e.strerror or e}", file=sys.stderr)
        return 2
    except Exception as e:  # a file no reader expected: one line, never a traceback
        log.debug("unexpected error", exc_info=True)
        print(f"vtol-log: {getattr(a, 'input', '')}: cannot read: {type(e).__name__}: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
