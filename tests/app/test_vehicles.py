"""Gains per vehicle: PX4's SIH quadrotor and ArduCopter's SITL hexa, flown by the daemon in
lockstep against the bundled simulator with that vehicle (the autopilot's onboard loops
with the vehicle's own gains), and their rotor layout."""

import math

import numpy as np
import pytest

from offboard_vtol.app.options import FlyOptions
from offboard_vtol.config import load_scenario
from offboard_vtol.law.trackability import analyze
from offboard_vtol.vehicle import RotorGeometry
from offboard_vtol.vehicle.effectiveness import ca_rotor_params
from sim_bridge.autopilot import ARDUCOPTER
from sim_bridge.lockstep import Lockstep, fly
from tests.conftest import CONFIGS

SCEN = CONFIGS / "scenarios"


def test_sih_quad_layout_is_px4s():
    """Rotors at (+-0.2, +-0.2) m (SIH_L_ROLL, SIH_L_PITCH), 5 N each, 0.1 N m of yaw moment."""
    sc = load_scenario(SCEN / "px4_sih_circle.yaml")
    geo = RotorGeometry(sc.vehicle.rotors)
    np.testing.assert_allclose(np.sort(np.abs(geo.p[:, :2]).ravel()), [0.2] * 8, atol=1e-7)
    rows = ca_rotor_params(geo)
    assert all(r.CT == pytest.approx(5.0, rel=1e-6) for r in rows)
    assert all(abs(r.CT * r.KM) == pytest.approx(0.1, rel=1e-3) for r in rows)
    assert sc.vehicle.thrust_max == pytest.approx(20.0, rel=1e-6)
    # ArduCopter's hexa: X layout, hovering at 0.39 of full thrust
    hexa = load_scenario(SCEN / "ardupilot_hexa_circle.yaml").vehicle
    assert math.degrees(math.atan2(*RotorGeometry(hexa.rotors).p[0, 1::-1])) == pytest.approx(30.0)
    assert hexa.mass * 9.81 / hexa.thrust_max == pytest.approx(0.39, abs=1e-3)


@pytest.mark.parametrize(
    "name, personality, max_err", [("px4_sih_circle", None, 0.1), ("ardupilot_hexa_circle", ARDUCOPTER, 0.5)]
)
def test_flown_in_lockstep(name, personality, max_err):
    sc = load_scenario(SCEN / f"{name}.yaml")
    rep = analyze(sc)
    assert rep.safe and rep.bandwidth_ok
    kw = {"onboard_gains": sc.gains}
    if personality is not None:
        kw["personality"] = personality
    h = Lockstep(sc.vehicle, **kw)
    if personality is not None:
        h.ap.params.set("GUID_OPTIONS", 8)
    r = fly(sc, h, FlyOptions(connect="lockstep", duration=25.0))  # through the Omega ramp
    s = r.summary
    assert s is not None and s["status"] == "completed", r.output[-1500:]
    assert s["max_ex_after_5s_m"] < max_err, s["max_ex_after_5s_m"]
