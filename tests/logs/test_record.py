"""The flight logger (offboard_vtol/logs/record.py): the daemon's deferred MCAP writes."""

import pytest

from offboard_vtol import logs as lt
from offboard_vtol.app.options import FlyOptions
from offboard_vtol.app.status import ExitStatus
from offboard_vtol.config import load_scenario
from offboard_vtol.logs.mcapfile import McapRecorder
from offboard_vtol.logs.record import FlightLogger
from sim_bridge import lockstep
from tests.conftest import SCEN_B


def _flight_mcap(monkeypatch, path, defer: bool, drain_every: int | None = 1) -> list:
    """A lockstep flight of Simulation B (1 s of trajectory) whose logger writes an MCAP, written at
    once or deferred; ``drain_every`` None: the deferred writes are never asked for until the end."""

    class Logger(FlightLogger):
        def __init__(self, *a, **kw):
            super().__init__(*a, mcap=McapRecorder(path, source="test"), mcap_dt=0.02, defer_mcap=defer, **kw)

        def write_deferred(self, n=None):
            if n is None or drain_every is not None:
                super().write_deferred(n)
            self.most_waiting = max(getattr(self, "most_waiting", 0), len(self._mcap_parts))

    made = []
    monkeypatch.setattr(lockstep, "FlightLogger", lambda *a, **kw: made.append(Logger(*a, **kw)) or made[-1])
    sc = load_scenario(SCEN_B)
    f = lockstep.fly(sc, lockstep.Lockstep(sc.vehicle), FlyOptions(connect="lockstep", duration=1.0))
    assert f.status is ExitStatus.OK, f.output
    (logger,) = made
    logger.write_deferred()  # as the daemon does before it closes the MCAP
    logger.mcap.close()
    return [(t, log_ns, obj) for t, _s, log_ns, _p, obj in lt.read_mcap(path)], logger


@pytest.mark.parametrize("drain_every", [1, None])
def test_deferred_mcap_writes_are_the_same_messages(monkeypatch, tmp_path, drain_every):
    """GIVEN the daemon's logger with its MCAP writes deferred (one per control cycle, after the
    setpoint; or never until the end) WHEN the same lockstep flight is flown THEN the MCAP holds
    the same messages, each topic in the same order, as when every write happens at once, though
    the controller rewrote its output and reference buffers meanwhile; and no more than
    MAX_DEFERRED writes ever waited."""
    now, _ = _flight_mcap(monkeypatch, tmp_path / "now.mcap", defer=False)
    later, logger = _flight_mcap(monkeypatch, tmp_path / "later.mcap", defer=True, drain_every=drain_every)
    topics = {t for t, _l, _o in now}
    assert {"/tf", "/vehicle/pose", "/reference/pose", "/control/force", "/control/internals"} <= topics
    for topic in topics:
        a = [(log_ns, obj) for t, log_ns, obj in now if t == topic]
        b = [(log_ns, obj) for t, log_ns, obj in later if t == topic]
        assert a == b and (len(a) > 40 or topic == "/reference/path"), topic
    assert 0 < logger.most_waiting <= FlightLogger.MAX_DEFERRED + 4
