"""A campaign on a Dask cluster of real processes on loopback: a scheduler and two workers started here.

``vtol-sim campaign --scheduler tcp://127.0.0.1:PORT`` against ``dask scheduler`` and two ``dask
worker`` processes; one worker is killed (SIGKILL) once the first chunk is in: the scheduler
gives its tasks to the other, and the table equals the one a LocalCluster run writes.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest
import yaml

from tests.conftest import CONFIGS

pytestmark = pytest.mark.sitl

BIN = Path(sys.executable).parent


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _campaign(tmp_path) -> Path:
    p = tmp_path / "cluster.yaml"
    doc = {
        "name": "cluster",
        "scenario": str(CONFIGS / "scenarios" / "paper_sim_b.yaml"),
        "duration": 4.0,
        "settle_s": 1.0,
        "runs": 24,
        "seed": 5,
        "chunk": 2,
        "parameters": {"sim.mismatch.mass_scale": {"uniform": [0.9, 1.1]}, "sim.mismatch.wind[0]": {"uniform": [0, 2]}},
    }
    p.write_text(yaml.safe_dump(doc))
    return p


def _campaign_cli(*args):
    return [sys.executable, "-m", "sim_bridge.cli", "campaign", *map(str, args), "--no-figures", "--no-progress"]


def _table(out: Path):
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in pq.read_table(out / "runs.parquet").to_pylist()]


def test_a_cluster_of_a_scheduler_and_two_workers_with_one_killed_gives_the_local_table(tmp_path):
    spec = _campaign(tmp_path)
    port = _free_port()
    logs = [tempfile.TemporaryFile(mode="w+") for _ in range(3)]
    sched = subprocess.Popen(
        [str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
        stdout=logs[0], stderr=subprocess.STDOUT,
    )  # fmt: skip
    workers = [
        subprocess.Popen(
            [
                str(BIN / "dask"),
                "worker",
                f"tcp://127.0.0.1:{port}",
                "--no-nanny",
                "--nthreads",
                "1",
                "--no-dashboard",
                "--name",
                f"w{i}",
            ],
            stdout=logs[1 + i],
            stderr=subprocess.STDOUT,
        )  # fmt: skip
        for i in range(2)
    ]
    try:
        out = tmp_path / "cluster"
        camp = subprocess.Popen(
            _campaign_cli(spec, "--scheduler", f"tcp://127.0.0.1:{port}", "-o", out),
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        )  # fmt: skip
        end = time.monotonic() + 300
        while time.monotonic() < end and camp.poll() is None and not list((out / "parts").glob("part-*.parquet")):
            time.sleep(0.05)
        assert camp.poll() is None, "the campaign ended before a worker could be killed"
        os.kill(workers[0].pid, signal.SIGKILL)  # a worker dies mid-campaign
        text, _ = camp.communicate(timeout=300)
        assert camp.returncode == 0, text[-3000:]
        assert "campaign completed: 24 of 24 runs" in text, text[-2000:]
    finally:
        for p in (*workers, sched):
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
                try:
                    p.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
    logs[0].seek(0)
    assert "Remove worker" in logs[0].read()  # the scheduler saw it go
    local = tmp_path / "local"
    r = subprocess.run(_campaign_cli(spec, "--workers", "2", "-o", local), capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    t_cluster, t_local = _table(out), _table(local)
    assert len(t_cluster) == 24 and [row["run"] for row in t_cluster] == list(range(24))
    assert t_cluster == t_local


def test_ctrl_c_leaves_a_valid_table_and_resume_flies_the_rest(tmp_path):
    """GIVEN vtol-sim campaign on a LocalCluster WHEN it gets SIGINT after its first chunk THEN it exits
    130 with a valid runs.parquet of the finished runs; --resume completes it to the full table."""
    spec = _campaign(tmp_path)
    out = tmp_path / "out"
    camp = subprocess.Popen(_campaign_cli(spec, "--workers", "2", "-o", out), stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)  # fmt: skip
    end = time.monotonic() + 300
    while time.monotonic() < end and camp.poll() is None and not list((out / "parts").glob("part-*.parquet")):
        time.sleep(0.05)
    assert camp.poll() is None, "the campaign ended before it could be interrupted"
    camp.send_signal(signal.SIGINT)
    text, _ = camp.communicate(timeout=120)
    assert camp.returncode == 130, text[-3000:]
    assert "--resume flies the rest" in text and "Traceback" not in text, text[-3000:]
    kept = _table(out)
    assert 2 <= len(kept) < 24 and [r["run"] for r in kept] == sorted(r["run"] for r in kept)
    r = subprocess.run(_campaign_cli(spec, "--workers", "2", "-o", out, "--resume"), capture_output=True, text=True,
                       timeout=300)  # fmt: skip
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert f"({24 - len(kept)} now, {len(kept)} resumed)" in r.stdout
    full = _table(out)
    assert [row["run"] for row in full] == list(range(24))
    assert all(row in full for row in kept)
