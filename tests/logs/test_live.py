"""The live view: the recorder's topics over the Foxglove WebSocket protocol (foxglove-sdk's
server), read by a real WebSocket client (``websockets``) speaking the protocol
(``foxglove.sdk.v1``, as the app asks for it): it subscribes, and the channels and the decoded values are the MCAP's."""

import asyncio
import json
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("foxglove")
websockets = pytest.importorskip("websockets")

from offboard_vtol.logs import McapRecorder  # noqa: E402
from offboard_vtol.logs.live import LiveView  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


async def _client(url: str, want: set, n_each: int, timeout: float = 20.0):
    """Subscribe to the topics ``want``; return ({topic: channel}, {topic: [decoded message, ...]})."""
    async with websockets.connect(url, subprotocols=["foxglove.sdk.v1", "foxglove.websocket.v1"]) as ws:
        channels, got, subs = {}, {}, {}
        loop = asyncio.get_running_loop()
        end = loop.time() + timeout
        while loop.time() < end:
            try:
                raw = await asyncio.wait_for(ws.recv(), timeout=max(0.1, end - loop.time()))
            except asyncio.TimeoutError:
                break
            except websockets.exceptions.ConnectionClosed:  # the server is done (the run ended): what we have
                break
            if isinstance(raw, str):
                op = json.loads(raw)
                if op.get("op") == "advertise":
                    new = []
                    for ch in op["channels"]:
                        if ch["topic"] in want and ch["topic"] not in channels:
                            channels[ch["topic"]] = ch
                            sid = len(subs) + 1
                            subs[sid] = ch["topic"]
                            new.append({"id": sid, "channelId": ch["id"]})
                    if new:
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
                continue
            if raw[0] == 1:  # message data: opcode, subscription id u32, log time u64, payload
                sid, t_ns = struct.unpack_from("<IQ", raw, 1)
                topic = subs[sid]
                got.setdefault(topic, []).append((t_ns, json.loads(raw[13:])))
                if all(len(got.get(t, [])) >= n_each for t in want):
                    break
        return channels, got


def test_a_recorder_served_live_is_what_it_writes(tmp_path):
    live = LiveView(0)
    try:
        rec = McapRecorder(tmp_path / "a.mcap", source="test", live=live)
        url = live.url

        async def both():
            task = asyncio.create_task(_client(url, {"/tf", "/vehicle/pose"}, 20))
            await asyncio.sleep(0.5)  # the client connects and subscribes
            for k in range(400):
                rec.vehicle(k * 10_000_000, np.array([0.01 * k, 0.0, 2.0]), np.eye(3))
                await asyncio.sleep(0.002)
            return await task

        channels, got = asyncio.run(both())
        rec.close()
    finally:
        live.close()
    assert channels["/tf"]["schemaName"] == "foxglove.FrameTransform"
    assert channels["/vehicle/pose"]["schemaName"] == "foxglove.PoseInFrame"
    assert channels["/tf"]["encoding"] == "json" and json.loads(channels["/tf"]["schema"])["type"] == "object"
    t_ns, pose = got["/vehicle/pose"][-1]
    k = t_ns // 10_000_000
    assert pose["pose"]["position"]["x"] == pytest.approx(0.01 * k) and pose["pose"]["position"]["z"] == 2.0
    assert got["/tf"][-1][1]["child_frame_id"] == "base_link"


@pytest.mark.sitl  # a real process paced by the wall clock: with the other real processes, one at a time
def test_vtol_sim_run_live_serves_the_flight(tmp_path):
    """`vtol-sim run --live 0` prints its URL; a client sees the internals and the vehicle as flown."""
    from offboard_vtol.config import load_scenario
    from sim_bridge.runner import run_scenario

    # the compiled loop into the on-disk cache first: on a cold cache the process would compile it
    # (minutes on a slow, busy machine) while the client waits
    run_scenario(load_scenario(ROOT / "configs/scenarios/paper_sim_b.yaml"), duration=0.02)
    err_file = open(tmp_path / "stderr.txt", "w+")  # a file, not a pipe nobody drains during the run
    p = subprocess.Popen(
        [sys.executable, "-m", "sim_bridge.cli", "run", str(ROOT / "configs/scenarios/paper_sim_b.yaml"), "-o",
         str(tmp_path / "run"), "--duration", "4", "--no-progress", "--no-figures", "--live", "0"],
        stdout=subprocess.PIPE, stderr=err_file, text=True,
    )  # fmt: skip
    try:
        url = None
        for _ in range(50):
            line = p.stdout.readline()
            if line.startswith("live view: "):
                url = line.split()[2]
                break
        assert url and url.startswith("ws://127.0.0.1:"), line
        # a cold numba cache compiles the kernels first (a minute or more on a slow machine)
        channels, got = asyncio.run(_client(url, {"/control/internals", "/vehicle/pose"}, 30, timeout=300))
        p.communicate(timeout=300)
    finally:
        p.kill()
        err_file.seek(0)
        err = err_file.read()
        err_file.close()
    assert p.returncode == 0, err
    assert {"/control/internals", "/vehicle/pose"} <= set(got) and min(len(v) for v in got.values()) >= 10, (
        {k: len(v) for k, v in got.items()},
        sorted(channels),  # advertised and subscribed (once, in a clean clone under load: no pose received)
        err[-2000:],
    )
    assert channels["/control/internals"]["schemaName"] == "offboard_vtol.ControlInternals"
    o = got["/control/internals"][-1][1]
    assert set(("e_x", "theta_c", "omega_p")) <= set(o) and len(o["e_x"]) == 3
    ts = [t for t, _ in got["/vehicle/pose"]]
    assert ts == sorted(ts) and (ts[-1] - ts[0]) > 0.09e9  # in the flight's time, paced by the wall clock


def test_the_layout_file_is_the_generated_one():
    sys.path.insert(0, str(ROOT / "tools"))
    from foxglove_layout import layout_json

    text = (ROOT / "docs" / "foxglove-layout.json").read_text()
    assert text == layout_json()
    assert "/control/internals.theta_c" in text and "base_link" in text


def test_a_port_in_use_is_one_line(tmp_path):
    v = LiveView(0)
    try:
        r = subprocess.run(
            [sys.executable, "-m", "sim_bridge.cli", "run", str(ROOT / "configs/scenarios/paper_sim_b.yaml"), "-o",
             str(tmp_path / "r"), "--duration", "0.5", "--no-progress", "--no-figures", "--live", str(v.port)],
            capture_output=True, text=True, timeout=120,
        )  # fmt: skip
    finally:
        v.close()
    assert r.returncode == 2 and f"cannot serve on 127.0.0.1:{v.port}" in r.stderr + r.stdout, (r.stdout, r.stderr)
    assert "Traceback" not in r.stderr


@pytest.mark.sitl
def test_vtol_sim_serve_live_serves_the_ground_truth(tmp_path):
    """`vtol-sim serve --live 0` without --mcap: the ground truth live, no file."""
    p = subprocess.Popen(
        [sys.executable, "-m", "sim_bridge.cli", "serve", "--vehicle", str(ROOT / "configs/vehicles/hexa_tilt20.yaml"),
         "--instance", "39", "--duration", "20", "--live", "0"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        url = None
        for _ in range(20):
            line = p.stdout.readline()
            if line.startswith("live view: "):
                url = line.split()[2]
                break
        assert url, line
        channels, got = asyncio.run(_client(url, {"/vehicle/pose", "/tf"}, 20, timeout=30))
    finally:
        p.send_signal(2)
        out, _ = p.communicate(timeout=30)
    assert channels["/vehicle/pose"]["schemaName"] == "foxglove.PoseInFrame"
    assert got["/vehicle/pose"][-1][1]["pose"]["position"]["z"] == pytest.approx(0.0, abs=0.05)  # parked
    assert "live view: " in out and "messages served" in out
