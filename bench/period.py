"""Benchmark: where the time of one lockstep period goes, measured inside a flight.

``vtol-sim serve --lockstep`` and ``offboard-vtol fly`` (both ``--busy-poll-us 2000``) fly
Simulation B from a copy of this checkout with ``time.perf_counter_ns()`` stamps inserted at
named places of both processes (``STAMPS``; the copy lives in a temporary directory, the
checkout is not touched). ``perf_counter_ns`` is CLOCK_MONOTONIC on Linux, one clock for both
processes, so their stamps merge into one timeline. Over the middle of the trajectory (45 % to
85 % of its setpoints), each stretch between two consecutive stamps is one row: its mean time per
period, its median and how often it happens per period. The rows of a period add up to the period:
each 4 ms period is a strict alternation of the two processes.

The stamps cost about 0.2 us each, a few us per period: the flight runs a little slower than
without them (its real-time factor is printed). A stamp whose place is not found once in the
source stops the script with its file and text: update ``STAMPS`` after moving that code.

``--fine`` adds ``FINE_STAMPS``, the daemon's path from the datagram to the setpoint in smaller
stretches. Whatever the stamps, the script also says how long a datagram of the simulator takes to
be read by the daemon, on average and its median: more than the wire and the waking when the
daemon is still busy with its previous cycle (its log).

Writes the ``period`` section of bench/RESULTS.md (with ``BENCH_WRITE=1``).
"""

from __future__ import annotations

import argparse
import collections
import json
import math
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _results import pace_line, write_section

ROOT = Path(__file__).resolve().parent.parent
PY = sys.executable

# (file, the line's text, label, "before" or "after" it): each text must occur exactly once in its file
STAMPS = [
    ("offboard_vtol/link/udp.py", "data, addr = self.sock.recvfrom(65535)", "daemon: datagram read", "after"),
    ("offboard_vtol/link/udp.py", "msgs = self._parse(data)", "daemon: decoded", "after"),
    ("offboard_vtol/link/udp.py", "self.sock.sendto(buf, self.remote)", "daemon: sent", "after"),
    ("offboard_vtol/link/udp.py", "if self._queue:", "daemon: reading", "before"),
    (
        "offboard_vtol/app/session.py",
        "sampled = self.state.handle(msg, self.clock())",
        "daemon: to the state",
        "before",
    ),
    ("offboard_vtol/app/session.py", "o = c.update(t_eval, x, v, R, w, dt, acc)", "daemon: the law", "before"),
    ("offboard_vtol/app/session.py", "o = c.update(t_eval, x, v, R, w, dt, acc)", "daemon: law done", "after"),
    ("offboard_vtol/app/session.py", "self._send(o, ref if in_traj else None)", "daemon: setpoint built", "after"),
    ("offboard_vtol/app/session.py", "self.link.send(self._setpoint)", "daemon: sending the setpoint", "before"),
    ("offboard_vtol/app/session.py", "self.logger.step(*step_args, **step_kw)", "daemon: logging", "before"),
    # the common cycle (Session.take): the datagram to the setpoint in one compiled call
    ("offboard_vtol/link/udp.py", "self._took(taking)", "daemon: taken", "after"),
    ("offboard_vtol/app/session.py", "coplanar, rates, mask = self.sc.vehicle.coplanar", "daemon: the cycle", "before"),
    ("offboard_vtol/app/session.py", "if status < 0:", "daemon: cycle done", "before"),
    ("offboard_vtol/app/session.py", "# on_state's", "daemon: state kept", "before"),
    ("offboard_vtol/app/session.py", "link.send_frame(self._frame[:n].tobytes())", "daemon: sending at once", "before"),
    ("sim_bridge/net/udp.py", "return got", "simulator: datagram read", "before"),
    ("sim_bridge/net/udp.py", "self.sock.sendto(buf, self.remote)", "simulator: sent", "after"),
    ("sim_bridge/net/server.py", "taken = self.core.take_setpoint(link, data)", "simulator: setpoint taken?", "after"),
    ("sim_bridge/net/server.py", "msgs = link.parse(data)", "simulator: decoded", "after"),
    ("sim_bridge/net/server.py", "self.core.handle(link, msgs)", "simulator: handled", "after"),
    ("sim_bridge/net/server.py", "self.waits += 1", "simulator: waiting", "before"),
    ("sim_bridge/instance.py", "ap.tick(self.dt_c)", "simulator: control step", "before"),
    ("sim_bridge/instance.py", "self.sim.advance(self.dt_c, self.dt_p)", "simulator: RK4", "before"),
    ("sim_bridge/instance.py", "self.sim.advance(self.dt_c, self.dt_p)", "simulator: RK4 done", "after"),
    ("sim_bridge/instance.py", "packer = PACKERS.get(name)", "simulator: encoding a message", "before"),
]
# the stamps of a setpoint leaving (one per period): held for service, or sent at once by the common cycle
SETPOINT_SENDS = ("daemon: sending the setpoint", "daemon: sending at once")
# --fine: the daemon's path from the datagram to the setpoint in smaller stretches
FINE_STAMPS = [
    ("offboard_vtol/link/udp.py", "if self.pinned is not None and addr != self.pinned:", "daemon: pin check", "before"),
    ("offboard_vtol/link/udp.py", "for m in msgs:", "daemon: queueing", "before"),
    ("offboard_vtol/link/udp.py", "if buf is not None and self.remote is not None:", "daemon: packed", "before"),
    ("offboard_vtol/app/session.py", "self.handle(msg)", "daemon: got a message", "before"),
    ("offboard_vtol/app/session.py", "kind = msg.get_type()", "daemon: handle", "before"),
    ("offboard_vtol/app/session.py", "st = self.state", "daemon: on_state", "before"),
    ("offboard_vtol/app/session.py", "x, v, R, w, t_eval = st.x, st.v", "daemon: before the law", "before"),
    ("offboard_vtol/app/session.py", "ref = c.last_reference if t_eval == tc", "daemon: reference", "before"),
    ("offboard_vtol/app/session.py", "self._send(o, ref if in_traj else None)", "daemon: _send", "before"),
    ("offboard_vtol/app/session.py", "self._pending_judge = judged", "daemon: held for the log", "before"),
    ("offboard_vtol/app/session.py", "self.steps += 1", "daemon: on_state done", "after"),
    ("offboard_vtol/app/session.py", "self.cmds.tick(now)", "daemon: commands", "before"),
]
STAMP_MODULE = """import atexit, json, os, time
T = []
def s(label, clock=time.perf_counter_ns):
    T.append((label, clock()))
atexit.register(lambda: T and open(os.environ["PERIOD_STAMPS"], "w").write(json.dumps(T[-400000:])))
"""


def instrumented_copy(dst: Path, stamps: list) -> None:
    """This checkout's packages and configs in ``dst`` with ``stamps`` in place."""
    for d in ("offboard_vtol", "sim_bridge", "configs"):
        shutil.copytree(ROOT / d, dst / d, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    (dst / "offboard_vtol" / "_period_stamps.py").write_text(STAMP_MODULE)
    by_file: dict[str, list] = collections.defaultdict(list)
    for rel, text, label, where in stamps:
        by_file[rel].append((text, label, where))
    for rel, stamps in by_file.items():
        path = dst / rel
        lines = path.read_text().split("\n")
        for text, label, where in stamps:
            hits = [i for i, line in enumerate(lines) if line.strip().startswith(text)]
            if len(hits) != 1:
                raise SystemExit(f"bench/period.py: {rel}: {len(hits)} lines start with {text!r} (want 1)")
            i = hits[0]
            indent = re.match(r"\s*", lines[i]).group(0)  # type: ignore[union-attr]
            lines.insert(i + 1 if where == "after" else i, f"{indent}_period_stamp({label!r})")
        text = "\n".join(lines)
        future = "from __future__ import annotations\n"
        if text.count(future) != 1:
            raise SystemExit(f"bench/period.py: {rel}: no {future.strip()!r} line to put the stamps' import after")
        path.write_text(text.replace(future, future + "from offboard_vtol._period_stamps import s as _period_stamp\n"))


def fly(tree: Path, out: Path, instance: int = 7) -> tuple[list, float]:
    """One flight of Simulation B from ``tree``: the merged stamps and the real-time factor."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    sim = subprocess.Popen(
        [PY, "-m", "sim_bridge.cli", "serve", "--vehicle", "configs/vehicles/hexa_tilt20.yaml", "--instance",
         str(instance), "--lockstep", "--speed-factor", "4", "--busy-poll-us", "2000"],
        cwd=tree, env={**env, "PERIOD_STAMPS": str(out / "sim.json")},
        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
    )  # fmt: skip
    assert sim.stdout is not None and "vtol-sim serve:" in sim.stdout.readline()
    r = subprocess.run(
        [PY, "-m", "offboard_vtol.cli.main", "fly", "configs/scenarios/paper_sim_b.yaml", "--connect",
         f"udpin:127.0.0.1:{14540 + instance}", "--log-dir", str(out / "flight"), "--no-figures",
         "--busy-poll-us", "2000"],
        cwd=tree, env={**env, "PERIOD_STAMPS": str(out / "fly.json")}, capture_output=True, text=True,
    )  # fmt: skip
    sim.send_signal(2)
    sim.communicate(timeout=30)
    assert r.returncode == 0, r.stdout[-2000:]
    summary = json.loads((out / "flight" / "summary.json").read_text())
    stamps = sorted((t, label) for label, t in json.loads((out / "sim.json").read_text()))
    stamps += [(t, label) for label, t in json.loads((out / "fly.json").read_text())]
    return sorted(stamps), 40.0 / summary["trajectory_wall_s"]


def busy_us(ev: list, side: str, wait: str, periods: int) -> float:
    """Mean time per period that ``side`` ("daemon", "simulator") is not waiting for its next
    datagram: the period less its stretches from ``wait`` to its next stamp when that is a read."""
    mine = [e for e in ev if e[1].startswith(side + ":")]
    idle = sum(t1 - t0 for (t0, a), (t1, b) in zip(mine, mine[1:]) if a == wait and b == f"{side}: datagram read")
    return ((ev[-1][0] - ev[0][0]) - idle) / 1e3 / periods


def handover_us(ev: list) -> tuple[float, float]:
    """The mean and the median time from the simulator's last send before the daemon reads a
    datagram to that read: the wire and the waking when the daemon is waiting for it; more when the
    sample comes while the daemon is still busy with its previous cycle (its log)."""
    waits, sim_sent = [], None
    for t, label in ev:
        if label == "simulator: sent":
            sim_sent = t
        elif label == "daemon: datagram read" and sim_sent is not None:
            waits.append((t - sim_sent) / 1e3)
            sim_sent = None
    if not waits:
        return math.nan, math.nan
    return sum(waits) / len(waits), statistics.median(waits)


def rows_of(ev: list, periods: int) -> list:
    """(from -> to, us per period, median us, times per period) of each stretch between consecutive
    stamps of ``ev``, the largest first."""
    seg: dict[str, list] = collections.defaultdict(list)
    for (t0, a), (t1, b) in zip(ev, ev[1:]):
        seg[f"{a} -> {b}"].append((t1 - t0) / 1e3)
    rows = [(k, sum(v) / periods, statistics.median(v), len(v) / periods) for k, v in seg.items()]
    rows.sort(key=lambda r: -r[1])
    return rows


def stretches(stamps: list) -> tuple[int, float, list, dict, tuple[float, float]]:
    """The periods counted, the mean period [us], the rows (label, us per period, median us,
    times per period), the largest first, each side's busy time per period [us] and
    :func:`handover_us`, over the middle of the trajectory."""
    sent = [t for t, label in stamps if label in SETPOINT_SENDS]
    lo, hi = sent[len(sent) * 45 // 100], sent[len(sent) * 85 // 100]
    ev = [e for e in stamps if lo <= e[0] <= hi]
    periods = sum(1 for _t, label in ev if label in SETPOINT_SENDS)
    busy = {
        side: (busy_us(ev, side, wait, periods), rows_of([e for e in ev if e[1].startswith(side + ":")], periods))
        for side, wait in (("daemon", "daemon: reading"), ("simulator", "simulator: waiting"))
    }
    return periods, (ev[-1][0] - ev[0][0]) / 1e3 / periods, rows_of(ev, periods), busy, handover_us(ev)


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__.splitlines()[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    ap.add_argument("--rows", type=int, default=24, help="stretches shown, the largest first")
    ap.add_argument(
        "--fine", action="store_true", help=f"also the {len(FINE_STAMPS)} stamps of FINE_STAMPS (the daemon's path)"
    )
    args = ap.parse_args()
    stamps = STAMPS + (FINE_STAMPS if args.fine else [])
    with tempfile.TemporaryDirectory(prefix="bench-period-") as tmp:
        tree, out = Path(tmp) / "tree", Path(tmp) / "out"
        out.mkdir()
        instrumented_copy(tree, stamps)
        print(f"instrumented copy: {tree} ({len(stamps)} stamps); flying Simulation B twice (the first compiles)")
        fly(tree, out)  # numba compiles the copy's kernels into its own cache
        merged, rtf = fly(tree, out)
    periods, period_us, rows, busy, (hand_mean, hand_median) = stretches(merged)
    shown = rows[: args.rows]
    lines = [
        "`vtol-sim serve --lockstep` and `offboard-vtol fly` (both `--busy-poll-us 2000`), Simulation B, "
        f"with {len(stamps)} stamps (`bench/period.py{' --fine' if args.fine else ''}`): "
        f"{periods} periods of the trajectory's middle, "
        f"{period_us:.1f} us a period on average (real-time factor {4000 / period_us:.1f}; "
        f"{rtf:.1f} over the whole trajectory).",
        "",
        "| from -> to | us per period | median [us] | per period |",
        "|---|---|---|---|",
        *(f"| {k} | {per:.1f} | {med:.1f} | {n:.2f} |" for k, per, med, n in shown),
        "",
        f"The {len(shown)} rows shown: {sum(r[1] for r in shown):.1f} us of the {period_us:.1f} us period.",
        "",
        f"Busy per period (not waiting for its next datagram; its logging after the setpoint included): "
        f"the daemon {busy['daemon'][0]:.1f} us, the simulator {busy['simulator'][0]:.1f} us. A lockstep in "
        "which both ran at once could not be faster than the busier of the two. From the simulator's last "
        f"send to the daemon's read: {hand_mean:.1f} us on average, median {hand_median:.1f} (the wire and "
        "the waking; more when the daemon is still busy with its previous cycle). Each side's own stretches "
        "(between its own consecutive stamps, the other's work and the wire inside them), the largest:",
        "",
        "| side | from -> to | us per period | median [us] | per period |",
        "|---|---|---|---|---|",
        *(
            f"| {side} | {k} | {per:.1f} | {med:.1f} | {n:.2f} |"
            for side in ("daemon", "simulator")
            for k, per, med, n in busy[side][1][:8]
        ),
        "",
        pace_line(),
    ]
    body = "\n".join(lines)
    print(body)
    write_section("period", body)


if __name__ == "__main__":
    main()
