"""plant and vehicle: the full hexacopter, the design model, the mismatch knobs."""

import math

import numpy as np
import pytest
import yaml

from offboard_vtol.config import load_scenario, load_vehicle
from sim_bridge import Hexacopter, SimSettings
from sim_bridge.settings import Mismatch, Noise, sim_settings
from tests.conftest import CONFIGS, SCEN_B

TILT = load_vehicle(CONFIGS / "vehicles" / "hexa_tilt20.yaml")
COPL = load_vehicle(CONFIGS / "vehicles" / "hexa_coplanar.yaml")


@pytest.mark.parametrize("veh", [TILT, COPL], ids=["tilt20", "coplanar"])
def test_hover_is_an_equilibrium(veh):
    h = Hexacopter(veh)
    h.reset((1.0, 2.0, 3.0), psi=0.4)
    np.testing.assert_allclose(h.acceleration(), 0, atol=1e-12)
    h.advance(2.0, 1e-3)
    np.testing.assert_allclose(h.x, [1.0, 2.0, 3.0], atol=1e-9)
    np.testing.assert_allclose(h.omega, 0, atol=1e-10)
    assert abs(h.t - 2.0) < 1e-12


def test_rotor_first_order_lag():
    h = Hexacopter(TILT)
    h.reset()
    w0 = h.rotor_speeds.copy()
    h.command_rotors(w0 + 50.0)
    h.advance(0.05, 1e-4)  # one time constant
    np.testing.assert_allclose(h.rotor_speeds, w0 + 50.0 * (1 - math.exp(-1)), rtol=1e-9)


def test_free_rigid_body_conserves_momentum_and_energy():
    h = Hexacopter(TILT, SimSettings(plant="ideal"))
    h.reset()
    h.s[15:18] = [3.0, -1.0, 2.0]
    J = np.array(TILT.J) + np.diag([0.0, 0.001, 0.0])  # an asymmetric body
    h.J, h.Jinv = J, np.linalg.inv(J)
    h.f_c[:] = [0, 0, 9.81]

    def invariants():
        w = h.omega
        return h.R @ J @ w, 0.5 * w @ J @ w

    L0, E0 = invariants()
    h.advance(10.0, 1e-3)
    L1, E1 = invariants()
    np.testing.assert_allclose(L1, L0, rtol=1e-8)
    assert abs(E1 - E0) < 1e-9 * E0
    R = h.R
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-13)


def test_drag_opposes_the_motion():
    h = Hexacopter(TILT)
    h.reset()
    h.s[3:6] = [2.0, 0.0, 0.0]
    a = h.acceleration()
    assert a[0] < 0
    c_d, c_I = TILT.aero.c_d, TILT.aero.c_I
    # body drag c_d |v| v plus induced drag: sum over rotors of c_I sqrt(T_i) |v_perp|
    T = TILT.rotors.k_f * h.rotor_speeds**2
    u = h.true_geo.u
    induced = sum(c_I * math.sqrt(Ti) * (np.array([2.0, 0, 0]) - 2.0 * ui[0] * ui)[0] for Ti, ui in zip(T, u))
    assert abs(a[0] * TILT.mass + c_d * 4.0 + induced) < 1e-9


def test_ideal_plant_delivers_the_wrench_exactly():
    h = Hexacopter(TILT, SimSettings(plant="ideal"))
    h.reset()
    h.command_wrench(np.array([0.5, 0.0, 9.81]), np.array([0.0, 0.0, 0.016]))
    a = h.acceleration()
    np.testing.assert_allclose(a, [0.5, 0, 0], atol=1e-12)
    h.advance(1.0, 1e-3)
    np.testing.assert_allclose(h.omega, [0, 0, 1.0], atol=1e-9)  # tau/J_zz t


def test_mismatch_knobs_each_change_the_plant():
    base = Hexacopter(TILT)
    base.reset()
    a0 = base.acceleration()

    def accel(**kw):
        h = Hexacopter(TILT, SimSettings(mismatch=Mismatch(**kw)))
        h.reset()
        return h, h.acceleration()

    _, a = accel(mass_scale=1.1)
    assert a[2] < a0[2] - 0.5
    h, _ = accel(com_offset=(0.02, 0.0, 0.0))
    h.advance(0.2, 1e-3)
    assert abs(h.omega[1]) > 1e-3  # the thrust now pitches the body
    _, a = accel(wind=(3.0, 0.0, 0.0))
    assert a[0] > 0.05  # the wind pushes
    h, _ = accel(torque_disturbance=(0.0, 0.0, 0.01))
    h.advance(0.2, 1e-3)
    assert h.omega[2] > 0.05
    h, _ = accel(inertia_scale=2.0)
    h.s[15:18] = [1, 0, 0]
    assert abs(h.J[0, 0] - 2 * TILT.J[0, 0]) < 1e-15
    h, _ = accel(rotor_tau_scale=2.0)
    w0 = h.rotor_speeds.copy()
    h.command_rotors(w0 + 50.0)
    h.advance(0.1, 1e-4)
    np.testing.assert_allclose(h.rotor_speeds, w0 + 50.0 * (1 - math.exp(-1)), rtol=1e-9)
    h = Hexacopter(TILT, SimSettings(mismatch=Mismatch(noise=Noise(position=0.1, rate=0.1))))
    h.reset()
    x, v, R, w = h.measured()
    assert np.abs(x).max() > 1e-4 and np.abs(w).max() > 1e-4 and np.all(h.x == 0)
    h = Hexacopter(TILT, SimSettings(mismatch=Mismatch(gust_std=1.0, gust_tau=0.5), seed=3))
    h.reset()
    h.advance(0.5, 1e-3)
    assert np.abs(h.wind).max() > 1e-3


def test_sim_section_from_yaml(tmp_path):
    src = yaml.safe_load(SCEN_B.read_text())
    src["vehicle"] = str(CONFIGS / "vehicles" / "hexa_tilt20.yaml")
    src["controller"] = str(CONFIGS / "controllers" / "paper.yaml")
    src["sim"] = {
        "plant": "ideal",
        "physics_rate_hz": 2000,
        "controller_rate_hz": 400,
        "mismatch": {"mass_scale": 1.1, "noise": {"attitude": 0.01}},
    }
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(src))
    st = sim_settings(load_scenario(p))
    assert st.plant == "ideal" and st.substeps == 5 and st.mismatch.mass_scale == 1.1
    assert st.mismatch.noise.attitude == 0.01
    src["sim"]["mismatch"]["mass_scal"] = 1.0
    p.write_text(yaml.safe_dump(src))
    from offboard_vtol.config import ConfigError

    with pytest.raises(ConfigError, match="sim.mismatch.mass_scal"):
        sim_settings(load_scenario(p))
    src["sim"] = {"controller_rate_hz": 300}
    p.write_text(yaml.safe_dump(src))
    with pytest.raises(ConfigError, match="must divide"):
        sim_settings(load_scenario(p))
