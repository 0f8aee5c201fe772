"""The terms beyond the paper against the PX4-structure baseline, in process and in lockstep
(simulated time only), under drag, 10 % mass error and a 1 m/s wind (issue: track better
than the autopilot's own position controller)."""

import math

import numpy as np
import pytest

from offboard_vtol.app.options import FlyOptions
from offboard_vtol.config import load_scenario
from sim_bridge.lockstep import Lockstep, fly
from sim_bridge.px4_position import Px4PositionControl
from sim_bridge.settings import sim_settings
from sim_bridge.tracking import fly_tracking
from tests.conftest import CONFIGS, SCEN_A


@pytest.fixture(scope="module", params=["a", "b"])
def flights(request):
    sc = load_scenario(CONFIGS / "scenarios" / f"tracking_sim_{request.param}.yaml")
    st = sim_settings(sc)
    assert st.mismatch.mass_scale == 1.1 and st.mismatch.wind == (1.0, 0.0, 0.0)
    base = fly_tracking(sc, controller="px4", settings=st)
    law = fly_tracking(sc, settings=st)
    return sc, base, law


def test_in_process_rms_at_most_half_the_baseline(flights):
    sc, base, law = flights
    assert base.status == law.status == "completed"
    assert law.rms_ex_m <= 0.5 * base.rms_ex_m, (law.rms_ex_m, base.rms_ex_m)
    assert law.max_theta_c_deg <= math.degrees(sc.vehicle.theta_M) + 0.05 + (0 if sc.vehicle.theta_M else 1e-9)


def test_lockstep_daemon_rms_at_most_half_the_baseline(flights):
    sc, base, _ = flights
    h = Lockstep(sc.vehicle, settings=sim_settings(sc))
    r = fly(sc, h, FlyOptions(connect="lockstep"))
    s = r.summary
    assert s is not None and s["status"] == "completed", r.output[-1500:]
    assert s["rms_ex_after_5s_m"] <= 0.5 * base.rms_ex_m, (s["rms_ex_after_5s_m"], base.rms_ex_m)
    assert s["max_theta_c_deg"] <= math.degrees(sc.vehicle.theta_M) + 0.05 + (0 if sc.vehicle.theta_M else 1e-9)


def test_baseline_holds_a_point_within_its_limits():
    """The baseline reaches a point 2 m away (tilt within MPC_TILTMAX_AIR, thrust within its
    limits) and, with 10 % more mass than it knows, removes the offset with its integrator."""
    from offboard_vtol.law.trajectories import Hover

    sc = load_scenario(SCEN_A)
    ctl = Px4PositionControl(sc.vehicle.mass, 29.4)
    x, v = np.zeros(3), np.zeros(3)
    m_true, dt = 1.1 * sc.vehicle.mass, 0.002
    target = Hover((2.0, 0.0, 1.0)).sample(0.0)
    tilt_max = 0.0
    for _ in range(int(15.0 / dt)):
        T, R_sp = ctl.update(x, v, target.x_d, target.v_d, target.a_d, 0.0, dt)
        assert 0.12 * 29.4 - 1e-9 <= T <= 29.4 + 1e-9
        tilt_max = max(tilt_max, math.degrees(math.acos(R_sp[2, 2])))
        a = R_sp @ [0.0, 0.0, T] / m_true - [0.0, 0.0, 9.81]  # the attitude taken as set
        v = v + dt * a
        x = x + dt * v
    assert tilt_max <= 45.0 + 1e-9 and tilt_max > 5.0
    assert np.linalg.norm(x - target.x_d) < 0.02
