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
    once or deferred; ``drain_every`` None: the deferred writes are never asked for until the end
    (the lockstep link has no idle time: the session asks for one piece of the deferred work a cycle)."""

    class Logger(FlightLogger):
        def __init__(self, *a, **kw):
            super().__init__(*a, mcap=McapRecorder(path, source="test"), mcap_dt=0.02, defer_mcap=defer, **kw)

        def background(self, pieces=1):  # the session's sample's pieces per cycle on a link without idle time
            self.most_waiting = max(getattr(self, "most_waiting", 0), len(self._mcap_parts))
            return super().background(pieces) if drain_every is not None else False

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
    assert 0 < logger.most_waiting <= FlightLogger.MAX_DEFERRED  # one part a message


def _flight_rows(monkeypatch, defer: bool, background: bool, duration: float = 1.5):
    """A lockstep flight of Simulation B whose logger keeps its rows' inputs as snapshots
    (``defer``), computed one per cycle (``background``) or only at the end; its record."""

    class Logger(FlightLogger):
        def __init__(self, *a, **kw):
            super().__init__(*a, defer_rows=defer, **kw)
            self.most_waiting = 0

        def background(self, pieces=1):
            self.most_waiting = max(self.most_waiting, self.nrow - self.filled)
            return super().background(pieces) if background else False

    made = []
    monkeypatch.setattr(lockstep, "FlightLogger", lambda *a, **kw: made.append(Logger(*a, **kw)) or made[-1])
    sc = load_scenario(SCEN_B)
    f = lockstep.fly(sc, lockstep.Lockstep(sc.vehicle), FlyOptions(connect="lockstep", duration=duration))
    assert f.status is ExitStatus.OK, f.output
    (logger,) = made
    return f.record, logger


@pytest.mark.parametrize("ring", [None, 64])
@pytest.mark.parametrize("background", [True, False])
def test_deferred_rows_are_the_same_rows(monkeypatch, background, ring):
    """GIVEN the daemon's logger keeping each row's inputs as a snapshot (defer_rows) WHEN the same
    lockstep flight is flown, its rows computed one per cycle or only when the record is made
    (the ring holding the flight's rows, or ROW_RING = 64 snapshots and full: the oldest computed at
    once) THEN the record's rows are the same to the bit as when every row is computed at its step,
    and never more than the ring waited."""
    if ring is not None:
        monkeypatch.setattr(FlightLogger, "ROW_RING", ring)
    now, _ = _flight_rows(monkeypatch, defer=False, background=True)
    later, logger = _flight_rows(monkeypatch, defer=True, background=background)
    assert now.rows.shape == later.rows.shape and now.rows.shape[0] > 140
    assert now.rows.tobytes() == later.rows.tobytes()
    assert now.max_theta_c == later.max_theta_c
    assert logger.filled == logger.nrow
    assert logger.row_ring == (ring or logger.rows.shape[0])  # the flight's rows, below the bound
    waited = logger.most_waiting
    if background:
        assert 0 < waited <= 2
    else:
        assert waited == (ring or logger.nrow)  # all of them until the record, or the ring's


def test_the_row_ring_is_bounded_whatever_the_flight():
    """A flight of the longest duration keeps at most ROW_RING snapshots (memory stays bounded)."""
    from offboard_vtol.config.limits import MAX_DURATION_S

    sc = load_scenario(SCEN_B)
    lg = FlightLogger(sc.build_trajectory(), 6, MAX_DURATION_S, defer_rows=True)
    assert lg.row_ring == FlightLogger.ROW_RING < lg.rows.shape[0]
    assert lg._snaps.nbytes <= 9 * 2**20


def _fill_in_python(logger, r, t, x, R, ref, o, rotor_speeds, clip_mask):
    """A row's columns as the logger computed them on arrays, one column at a time (the reference)."""
    import math

    import numpy as np

    from offboard_vtol.law.reference import X_D
    from offboard_vtol.law.trackability import theta_n_of
    from offboard_vtol.logs.record import theta_v_of

    L, n = logger.row, logger.row.n
    r[L.t] = t
    r[L.x : L.x + 3] = x
    r[L.x_d : L.x_d + 3] = ref[X_D]
    e = r[L.e_x : L.e_x + 3]
    e[:] = np.asarray(x) - ref[X_D]
    r[L.ex_norm] = math.sqrt(e[0] ** 2 + e[1] ** 2 + e[2] ** 2)
    r[L.theta_v] = math.degrees(theta_v_of(R))
    r[L.psi] = math.degrees(math.atan2(R[1, 0], R[0, 0]))
    r[L.theta_n] = math.degrees(theta_n_of(ref, logger.g))
    r[L.theta_c] = math.degrees(o.theta_c)
    r[L.Omega_d] = float(logger.traj.Omega_d(t))
    r[L.c] = o.c
    r[L.f_c : L.f_c + 3] = o.f_c
    r[L.tau_c : L.tau_c + 3] = o.tau_c
    r[L.omega_p : L.omega_p + 3] = o.omega_p
    r[L.proj_w] = o.proj_w
    r[L.w : L.w + n] = rotor_speeds
    r[L.clip : L.clip + n] = [(clip_mask >> i) & 1 for i in range(n)]


def test_a_rows_numbers_in_one_compiled_call_are_the_columns_computed_on_arrays():
    """``FlightLogger._fill`` (the numbers in ``_fill_numbers``, the angles in Python) against the
    column-at-a-time computation on arrays it replaced, over a grid of attitudes (each also turned
    half a turn about its z axis, and the identity and its negative), random states, references and
    law outputs (signed zeros, huge and tiny numbers, NaN), random clip masks: the same row to the
    bit."""
    import numpy as np

    from offboard_vtol.law.controller import OUT_SIZE, ControllerOutput
    from offboard_vtol.law.reference import REF_RD, REF_SIZE
    from tests.conftest import attitude_grid

    sc = load_scenario(SCEN_B)
    n = sc.vehicle.rotors.count
    logger = FlightLogger(sc.build_trajectory(sc.fly.offset), n, 10.0, sc.g)
    rng = np.random.default_rng(8)
    grid = attitude_grid(20, seed=4)
    for k, R in enumerate(list(grid) + [-np.eye(3), np.eye(3)]):
        for sign in (1.0, -1.0):  # R, and R turned half a turn about its z axis
            Rk = np.ascontiguousarray(R if sign > 0 else R @ np.diag([-1.0, -1.0, 1.0]))
            x = rng.normal(0, 3, 3) * (10.0 ** rng.integers(-8, 8))
            ref = rng.normal(0, 2, REF_SIZE)
            ref[REF_RD : REF_RD + 9] = attitude_grid(1, seed=k)[0].ravel()
            out = rng.normal(0, 5, OUT_SIZE)
            if k % 5 == 0:
                x[1], out[3] = -0.0, np.nan
            w = rng.uniform(0, 900, n)
            t = float(rng.uniform(0, 40))
            clip = int(rng.integers(0, 1 << n))
            a, b = np.full(logger.row.size, 7.0), np.full(logger.row.size, 7.0)
            o = ControllerOutput(out, lazy=True)
            logger._fill(a, t, x, Rk, ref, o, w, clip)
            _fill_in_python(logger, b, t, x, Rk, ref, ControllerOutput(out.copy()), w, clip)
            assert a.tobytes() == b.tobytes(), (k, sign)
