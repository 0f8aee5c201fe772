"""The warm-ups compile every kernel a flight needs: after ``SimInstance.warm_up`` and
``Session.warm_up``, a lockstep flight of Simulation B, logged as the daemon logs (an MCAP, its
writes and rows deferred), gives no compiled function a new signature.

A kernel first met in flight compiles there, for seconds the first time (an empty numba cache:
a fresh install), and the simulator or the daemon stops answering meanwhile: a lockstep peer
declares the telemetry lost. Run in a fresh process, so nothing compiled before counts.
"""

import json
import subprocess
import sys

from tests.conftest import SCEN_B

SCRIPT = r"""
import gc, json, sys, tempfile
from pathlib import Path
from numba.core.dispatcher import Dispatcher
from offboard_vtol.app import session
from offboard_vtol.app.daemon import MCAP_DT
from offboard_vtol.app.options import FlyOptions
from offboard_vtol.config import load_scenario
from offboard_vtol.logs.mcapfile import McapRecorder
from offboard_vtol.logs.record import FlightLogger
from sim_bridge import lockstep
from sim_bridge.lockstep import Lockstep, fly

mcap = Path(tempfile.mkdtemp()) / "flight.mcap"
lockstep.FlightLogger = lambda *a, **kw: FlightLogger(  # the daemon's logger
    *a, mcap=McapRecorder(mcap, source="test"), mcap_dt=MCAP_DT, defer_mcap=True, defer_rows=True, **kw
)

sc = load_scenario(sys.argv[1])
h = Lockstep(sc.vehicle)
h.core.warm_up()
seen = {}
warm_up = session.Session.warm_up


def warm_up_then_count(self):
    warm_up(self)
    for d in gc.get_objects():
        if isinstance(d, Dispatcher):
            seen[id(d)] = (d, len(d.signatures))


session.Session.warm_up = warm_up_then_count
r = fly(sc, h, FlyOptions(connect="lockstep", duration=2.0))
assert r.summary is not None and r.summary["status"] == "completed", r.output[-2000:]
new = sorted(f"{d.py_func.__module__}.{d.py_func.__qualname__}" for d, n in seen.values() if len(d.signatures) != n)
print(json.dumps({"kernels": len(seen), "new": new, "mcap": mcap.stat().st_size}))
"""


def test_a_lockstep_flight_after_the_warm_ups_compiles_nothing():
    r = subprocess.run([sys.executable, "-c", SCRIPT, str(SCEN_B)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    got = json.loads(r.stdout.strip().splitlines()[-1])
    assert got["kernels"] > 20  # the kernels were found
    assert got["new"] == []
    assert got["mcap"] > 0
