"""Write one benchmark's section into bench/RESULTS.md (between its markers)."""

from __future__ import annotations

import datetime
import os
import platform
import re
import time
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "RESULTS.md"


def python_loop_s() -> float:
    """The machine's pace: a 10M-iteration pure-Python loop [s] (this machine's days differ up to 5x)."""
    t0 = time.perf_counter()
    s = 0
    for i in range(10_000_000):
        s += i
    return time.perf_counter() - t0


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, {platform.system()}"


def pace_line() -> str:
    """The machine's pace and load as the table was measured: the reference loop and the load average."""
    return (
        f"Machine pace: a 10M-iteration pure-Python loop took {python_loop_s():.2f} s (0.7 s on a quiet day); "
        f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores."
    )


def read_section(name: str) -> tuple[str, str] | None:
    """The recorded section ``name``: its "Measured ..." line and its body, or None."""
    text = RESULTS.read_text() if RESULTS.exists() else ""
    n = re.escape(name)
    m = re.search(rf"<!-- {n}:begin -->\n## {n}\n\n(Measured [^\n]*)\n\n(.*?)\n<!-- {n}:end -->", text, re.S)
    return (m.group(1), m.group(2)) if m else None


def write_section(name: str, body: str) -> None:
    """Rewrite the section only when asked (``BENCH_WRITE=1``, as ``make bench-results`` sets it):
    a benchmark run on a busy or different machine must not silently replace the recorded numbers."""
    if os.environ.get("BENCH_WRITE") != "1":
        print(f"not written: {RESULTS.name} (section {name}) is rewritten with BENCH_WRITE=1 (make bench-results)")
        return
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    block = (
        f"<!-- {name}:begin -->\n## {name}\n\nMeasured {stamp} on {machine()}.\n\n{body.rstrip()}\n<!-- {name}:end -->"
    )
    text = (
        RESULTS.read_text()
        if RESULTS.exists()
        else "# Benchmark results\n\nWritten by the scripts in `bench/`; rerun them to refresh a section.\n"
    )
    pat = re.compile(rf"<!-- {re.escape(name)}:begin -->.*?<!-- {re.escape(name)}:end -->", re.S)
    text = pat.sub(block, text) if pat.search(text) else text.rstrip() + "\n\n" + block + "\n"
    RESULTS.write_text(text)
    print(f"wrote {RESULTS} (section {name})")
