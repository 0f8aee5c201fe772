"""The daemon's in-flight hover thrust estimate (``--estimate-hover-thrust``), in lockstep:
a payload of 10 % of the mass is picked up 8 s into the trajectory."""

import pytest

from offboard_vtol.app.options import FlyOptions
from offboard_vtol.config import load_scenario
from sim_bridge.lockstep import Lockstep, fly
from sim_bridge.plant import PP_M
from tests.conftest import CONFIGS


def test_payload_picked_up_in_flight():
    sc = load_scenario(CONFIGS / "scenarios" / "paper_sim_b.yaml")
    h = Lockstep(sc.vehicle)
    seen = {}

    def pick_up(h):
        seen["before"] = h.session.thrust_gain
        veh = h.core.sim
        veh.mass *= 1.1
        veh.prm[PP_M] = veh.mass

    h.in_trajectory(8.0, pick_up)
    r = fly(sc, h, FlyOptions(connect="lockstep", duration=30.0, estimate_hover_thrust=True))
    s = r.summary
    assert s is not None and s["status"] == "completed", r.output[-1500:]
    assert seen["before"] == pytest.approx(1.0, abs=0.02)  # the nominal vehicle, learnt as such
    assert s["hover_thrust_gain"] == pytest.approx(1 / 1.1, abs=0.015)  # and the payload, in flight
    assert s["hover_thrust_updates"] > 5000 and s["hover_thrust_sigma"] < 0.01
    assert "hover thrust estimate" in r.output
