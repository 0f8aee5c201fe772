"""fly.offset is measured from home, not from the autopilot's local origin (issue 13): PX4's EKF
origin sat 1.5 m below the ground in v1.15.2 SITL, and the circle flew 1.5 m too high. Lockstep,
against the bundled autopilot with its local origin moved the same way."""

import numpy as np
import pytest

from offboard_vtol.app.options import FlyOptions
from offboard_vtol.config import load_scenario
from sim_bridge.lockstep import Lockstep, fly
from tests.conftest import SCEN_B

ORIGIN = np.array([0.3, -0.2, -1.5])  # m, ENU: the local frame's origin in the world (home at 0)


def _fly(origin):
    sc = load_scenario(SCEN_B)
    h = Lockstep(sc.vehicle)
    h.ap.local_origin_enu = np.asarray(origin, dtype=float)
    r = fly(sc, h, FlyOptions(connect="lockstep", duration=3.0))
    assert r.summary is not None and r.summary["status"] == "completed", r.output[-1500:]
    return r


def test_the_trajectory_is_placed_from_home_wherever_the_local_origin_is():
    base, moved = _fly(np.zeros(3)), _fly(ORIGIN)
    o = moved.summary["origin"]
    assert o["source"] == "HOME_POSITION" and o["local_enu_m"] == pytest.approx(list(-ORIGIN))
    assert "trajectory placed from HOME_POSITION (local ENU [-0.3, 0.2, 1.5] m)" in moved.output
    # the same flight in the world: the take-off line, the tracking and where it landed
    assert "taking off from [0.0, 0.0, 0.0]" in moved.output
    for k in ("max_theta_c_deg", "t_end_s"):
        assert moved.summary[k] == pytest.approx(base.summary[k], rel=1e-6, abs=1e-9), k
    np.testing.assert_allclose(moved.record.rows, base.record.rows, atol=1e-4)  # every logged column, to rounding
    np.testing.assert_allclose(moved.harness.core.sim.x, base.harness.core.sim.x, atol=1e-6)
    np.testing.assert_allclose(moved.session.state.x, moved.harness.core.sim.x, atol=0.02)  # flight frame = world
