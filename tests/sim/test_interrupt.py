"""Ctrl-C in ``vtol-sim run`` at random points: a clean stop at a step boundary, exit 130, and
files that stay whole (the CSV, the summary, an MCAP that mcap's indexed reader accepts, and
Foxglove's own TypeScript readers too: @mcap/core's indexed and streaming readers)."""

import json
import os
import random
import signal
import threading

import pytest
from mcap.reader import make_reader

from sim_bridge.cli import main
from tests.conftest import SCEN_B
from tests.support.mav import foxglove_read


@pytest.fixture(scope="module")
def interrupted_runs(tmp_path_factory):
    """The 20 tries (each checked as it ends); their directories, for the readers below."""
    tmp_path = tmp_path_factory.mktemp("interrupt")
    main(["run", str(SCEN_B), "-o", str(tmp_path / "warm"), "--no-figures", "--no-progress", "--duration", "0.5"])
    rng = random.Random(7)
    late = []  # a signal that came after main() returned lands here, not in the test

    def outside(signum, frame):
        late.append(signum)

    previous = signal.signal(signal.SIGINT, outside)
    try:
        _tries(tmp_path, rng, late, outside)
    finally:
        signal.signal(signal.SIGINT, previous)
    return [tmp_path / f"r{k}" for k in range(20)]


def test_sigint_at_random_points(interrupted_runs):
    """Each try: exit 0 or 130, the summary's status, a CSV, an MCAP mcap's indexed reader reads whole."""
    assert len(interrupted_runs) == 20


def test_foxglove_reads_every_interrupted_mcap(interrupted_runs):
    """Foxglove's @mcap/core (indexed and streaming readers, CRCs checked) accepts all 20 MCAPs."""
    for r in foxglove_read([d / "run.mcap" for d in interrupted_runs]):
        assert "error" not in r, r
        assert r["indexed_messages"] == r["statistics_messages"] == r["stream_messages"] > 0 and r["stream_done"], r


def _tries(tmp_path, rng, late, outside):
    stopped = 0
    for k in range(20):
        out = tmp_path / f"r{k}"
        delay = rng.uniform(0.0, 1.2)  # the 8 s run takes about 0.5-1 s here: before, during and after it
        timer = threading.Timer(delay, os.kill, (os.getpid(), signal.SIGINT))
        timer.start()
        try:
            rc = main(["run", str(SCEN_B), "-o", str(out), "--no-figures", "--no-progress", "--duration", "8"])
        finally:
            timer.join()
        assert rc in (0, 130), (k, rc)
        stopped += rc == 130
        summary = json.loads((out / "summary.json").read_text())
        assert summary["status"] == ("interrupted" if rc == 130 else "completed")
        assert (out / "timeseries.csv").read_text().startswith("t")
        with open(out / "run.mcap", "rb") as f:
            reader = make_reader(f)
            stats = reader.get_summary().statistics
            n = sum(1 for _ in reader.iter_messages())
        assert n == stats.message_count > 0
        assert signal.getsignal(signal.SIGINT) is outside  # main() gave the handler back
    assert stopped >= 5, stopped  # GIVEN most tries stopped a run
