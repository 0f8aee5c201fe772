"""Helpers for the MAVLink tests: start the real simulator process, talk to it with pymavlink."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from contextlib import contextmanager
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil

from offboard_vtol.link import dialect  # noqa: F401
from tests.conftest import CONFIGS

TILT = CONFIGS / "vehicles" / "hexa_tilt20.yaml"
COPL = CONFIGS / "vehicles" / "hexa_coplanar.yaml"


class LineReader:
    """A process's output read line by line on a thread, so a test can wait for a line (bounded in time)
    instead of sleeping for a guessed start-up time."""

    def __init__(self, proc):
        self.lines: list[str] = []
        self._next = 0
        self._seen = threading.Condition()
        self._thread = threading.Thread(target=self._read, args=(proc,), daemon=True)
        self._thread.start()

    def _read(self, proc):
        for line in proc.stdout:
            with self._seen:
                self.lines.append(line)
                self._seen.notify_all()
        with self._seen:
            self.lines.append("")  # end of output
            self._seen.notify_all()

    def wait_for(self, text: str, timeout: float) -> str:
        """The first line containing ``text`` after the last line a wait matched."""

        def match():
            return next((k for k in range(self._next, len(self.lines)) if text in self.lines[k]), None)

        with self._seen:
            self._seen.wait_for(lambda: match() is not None or "" in self.lines, timeout)
            k = match()
            if k is None:
                raise AssertionError(f"no line with {text!r} within {timeout} s:\n" + "".join(self.lines)[-3000:])
            self._next = k + 1
            return self.lines[k]

    def all(self, timeout: float) -> str:
        self._thread.join(timeout)
        return "".join(self.lines)


@contextmanager
def simulator(instance: int, vehicle=TILT, speed: float = 4.0, extra=()):
    """``vtol-sim serve`` as a subprocess; yields the Popen; stopped with SIGINT."""
    cmd = [
        sys.executable,
        "-m",
        "sim_bridge.cli",
        *(["-v"] if os.environ.get("VTOL_SIM_DEBUG") else []),
        "serve",
        "--vehicle",
        str(vehicle),
        "--instance",
        str(instance),
        "--speed-factor",
        str(speed),
        *extra,
    ]
    err = tempfile.TemporaryFile(mode="w+")  # a file, not a pipe: a chatty child never blocks
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=err, text=True)
    try:
        line = p.stdout.readline()
        if "vtol-sim serve:" not in line:
            err.seek(0)
            raise AssertionError(f"simulator did not start: {line!r} {err.read()[-2000:]}")
        p.ports_line = line
        yield p
    finally:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        err.seek(0)
        p.out, p.err = p.stdout.read(), err.read()
        err.close()


def api_port(instance: int) -> int:
    """Where PX4 SITL instance N sends its API link: 14540 + N, 14549 above 9."""
    return 14540 + instance if instance <= 9 else 14549


def connect(instance: int, timeout: float = 60.0):
    """A pymavlink client on the API port of ``instance``, after the first heartbeat."""
    m = mavutil.mavlink_connection(
        f"udpin:127.0.0.1:{api_port(instance)}", source_system=255, source_component=190, dialect="common"
    )
    m.statustexts = []
    m.message_hooks.append(lambda mm, msg: msg.get_type() == "STATUSTEXT" and mm.statustexts.append(msg.text))
    hb = m.wait_heartbeat(timeout=timeout)
    assert hb is not None, "no heartbeat"
    return m


def saw_text(m, words: str, timeout: float = 5.0) -> bool:
    """True once a STATUSTEXT containing ``words`` has been received (any time since connecting)."""
    end = time.monotonic() + timeout
    while True:
        if any(words in t for t in m.statustexts):
            return True
        if time.monotonic() > end:
            return False
        m.recv_match(blocking=True, timeout=0.05)


def recv(m, type_, timeout=10.0, cond=None):
    """The next message of ``type_`` (optionally satisfying ``cond``) within ``timeout`` wall seconds."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        msg = m.recv_match(type=type_, blocking=True, timeout=max(0.01, end - time.monotonic()))
        if msg is not None and (cond is None or cond(msg)):
            return msg
    return None


def command(m, cmd, *params, timeout=5.0):
    """COMMAND_LONG to the autopilot; returns the ack's result. Drains first: a full socket
    buffer would drop the ack."""
    drain(m)
    p = list(params) + [0.0] * (7 - len(params))
    m.mav.command_long_send(m.target_system, 1, cmd, 0, *p)
    ack = recv(m, "COMMAND_ACK", timeout, lambda a: a.command == cmd)
    assert ack is not None, f"no ack for {cmd}"
    return ack.result


def mode_of(hb):
    return hb.custom_mode


def drain(m):
    """Read everything waiting; ``m.messages`` then holds the newest of each type."""
    while m.recv_match(blocking=False) is not None:
        pass


def latest(m, type_, timeout=5.0):
    """The newest ``type_`` message after draining the socket (waits for one if none yet)."""
    drain(m)
    msg = m.messages.get(type_)
    return msg if msg is not None else recv(m, type_, timeout)


def wait_for(m, pred, timeout=20.0, step=0.05):
    """Poll ``pred(m)`` (after draining) until true or ``timeout`` wall seconds; returns the last value."""
    end = time.monotonic() + timeout
    v = None
    while time.monotonic() < end:
        drain(m)
        v = pred(m)
        if v:
            return v
        time.sleep(step)
    return v


MCAP_JS = Path(__file__).resolve().parents[2] / ".venv" / "share" / "mcap-js"
MCAP_JS_CHECK = Path(__file__).resolve().parent / "mcap_js_check.cjs"


def foxglove_read(paths) -> list[dict]:
    """Foxglove's @mcap/core readers (indexed and streaming) over ``paths``: a dict per file
    (message counts, or ``error``). Skips the test when `make test` has not installed them."""
    import json
    import shutil

    import pytest

    node = shutil.which("node")
    if node is None or not (MCAP_JS / "node_modules" / "@mcap" / "core").is_dir():
        pytest.skip(f"Foxglove's @mcap/core is not in {MCAP_JS} (make test installs it with npm)")
    env = {**os.environ, "NODE_PATH": str(MCAP_JS / "node_modules")}
    r = subprocess.run([node, str(MCAP_JS_CHECK), *map(str, paths)], capture_output=True, text=True, env=env,
                       timeout=120)  # fmt: skip
    assert r.returncode == 0, r.stderr[-2000:]
    return [json.loads(line) for line in r.stdout.splitlines()]
