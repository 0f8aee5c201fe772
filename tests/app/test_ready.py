"""Waiting for the autopilot's estimate (issue 13): ArduCopter streams no LOCAL_POSITION_NED for
about 27 s after boot (no EKF origin). The daemon waits under --ready-timeout, saying every 5 s
what is missing; lockstep, simulated seconds."""

from offboard_vtol.app.options import FlyOptions
from offboard_vtol.app.status import ExitStatus
from offboard_vtol.config import load_scenario
from sim_bridge.autopilot import ARDUCOPTER
from sim_bridge.lockstep import Lockstep, fly
from tests.conftest import SCEN_A


def _fly(**opts):
    sc = load_scenario(SCEN_A)
    h = Lockstep(sc.vehicle, personality=ARDUCOPTER, position_after_s=27.0)
    h.ap.params.set("GUID_OPTIONS", 8)
    return fly(sc, h, FlyOptions(connect="lockstep", duration=2.0, **opts))


def test_the_daemon_waits_for_the_estimate_and_says_what_is_missing():
    r = _fly()
    assert r.status is ExitStatus.OK, r.output[-2000:]
    waits = [ln for ln in r.output.splitlines() if "waiting for the autopilot's estimate" in ln]
    assert len(waits) >= 4 and "no LOCAL_POSITION_NED yet" in waits[0], waits
    assert "state from attitude+local_position at t = 27." in r.output


def test_not_ready_within_the_ready_timeout_is_one_clear_line():
    r = _fly(ready_timeout=10.0)
    assert r.status is ExitStatus.PHASE_FAILED
    assert "not ready after 10 s (--ready-timeout): no LOCAL_POSITION_NED yet" in r.reason, r.reason
