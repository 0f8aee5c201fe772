"""The pure core of vtol-sim hil: rotor commands from PX4's controls, the step, the outputs, the airframe."""

import re
import subprocess
import sys

import numpy as np
import pytest

from offboard_vtol.config import load_vehicle
from offboard_vtol.link import frames
from offboard_vtol.link.dialect import mavlink
from offboard_vtol.vehicle import RotorGeometry, ca_rotor_params, effectiveness_frd, px4_thrust_scale
from sim_bridge.hil import HilVehicle, px4_airframe, px4_params, representable
from sim_bridge.hil.airframe import rotor_problems
from tests.conftest import CONFIGS

TILT = CONFIGS / "vehicles" / "hexa_tilt20.yaml"
COPL = CONFIGS / "vehicles" / "hexa_coplanar.yaml"
HOME = (47.397742, 8.545594, 488.0)
ARMED = mavlink.MAV_MODE_FLAG_SAFETY_ARMED


@pytest.fixture(scope="module", params=[TILT, COPL], ids=["tilt20", "coplanar"])
def vehicle(request):
    return load_vehicle(request.param)


def px4_allocate(geo, thrust_frd_normalised, torque_frd=(0.0, 0.0, 0.0)):
    """PX4's pseudo-inverse allocation of a normalised thrust (the scale of offboard_vtol.vehicle)
    and a torque [N m]: relative rotor thrusts."""
    E = effectiveness_frd(geo)
    force = px4_thrust_scale(geo) * np.asarray(thrust_frd_normalised)  # N, FRD
    return np.linalg.pinv(E) @ np.concatenate([torque_frd, force])


def test_controls_are_relative_thrusts(vehicle):
    """u_i = 1 is CT newtons: omega_max; u_i = 1/4 is a quarter of it: omega_max / 2; disarmed is still."""
    h = HilVehicle(vehicle)
    n = vehicle.rotors.count
    h.apply_controls([0.25] * n + [0.0] * (16 - n), mode=ARMED)
    assert np.allclose(h.sim.w_cmd, vehicle.rotors.omega_max / 2)
    h.apply_controls([1.0] * 16, mode=ARMED)
    assert np.allclose(h.sim.w_cmd, vehicle.rotors.omega_max)
    h.apply_controls([1.0] * 16, mode=0)
    assert np.allclose(h.sim.w_cmd, 0.0) and not h.armed
    h.apply_controls([float("nan")] + [0.5] * 15, mode=ARMED)
    assert h.sim.w_cmd[0] == 0.0 and h.counters["bad_controls"] == 1
    h.apply_controls([2.0, -1.0] + [0.5] * 14, mode=ARMED)
    assert h.sim.w_cmd[0] == vehicle.rotors.omega_max and h.sim.w_cmd[1] == 0.0


def test_px4_allocation_of_a_normalised_thrust_makes_the_daemons_newtons(vehicle):
    """The agreement the daemon relies on, over a grid of feasible normalised thrusts: PX4's
    allocation (pseudo-inverse of the CA_ROTORn effectiveness) fed through the plant's rotors gives
    the force the daemon's normalisation promised, to 1e-9 N."""
    geo = RotorGeometry(vehicle.rotors)
    h = HilVehicle(vehicle)
    N = px4_thrust_scale(geo)
    for cz in (0.2, 0.35, 0.6):
        for cx in (-0.05, 0.0, 0.05):
            for cy in (-0.05, 0.0, 0.05):
                c = np.array([cx, cy, -cz]) if not vehicle.coplanar else np.array([0.0, 0.0, -cz])
                u = px4_allocate(geo, c)
                if u.min() < 0.0 or u.max() > 1.0:
                    continue
                h.apply_controls(list(u) + [0.0] * (16 - len(u)), mode=ARMED)
                h.sim.s[len(h.sim.s) - h.n :] = h.sim.w_cmd  # rotors at their command (no lag)
                f_flu = h.force_flu()
                assert np.allclose(frames.frd_from_flu(f_flu), N * c, atol=1e-9)


def test_hover_controls_hold_the_vehicle(vehicle):
    """The allocation of the hover thrust, applied for 2 s of steps, keeps the plant in place (a PX4
    with the generated airframe would hover where the daemon computes it would)."""
    geo = RotorGeometry(vehicle.rotors)
    h = HilVehicle(vehicle)
    h.sim.ground = False
    h.sim.reset((0.0, 0.0, 2.0))
    u = px4_allocate(geo, [0.0, 0.0, -vehicle.mass * 9.81 / px4_thrust_scale(geo)[2]])
    for _ in range(500):
        h.apply_controls(list(u), mode=ARMED)
        h.step()
    assert np.linalg.norm(h.sim.x - [0.0, 0.0, 2.0]) < 1e-3 and h.t == pytest.approx(2.004)


def test_outputs_order_rates_and_clock():
    """HIL_SENSOR every step and last; HIL_GPS at 10 Hz; ground truth only once PX4 asks; a whole
    number of microseconds per step."""
    h = HilVehicle(load_vehicle(TILT))
    kinds = []
    for _ in range(250):
        out = h.outputs()
        assert out[-1].get_type() == "HIL_SENSOR" and out[-1].time_usec == h.t_us
        kinds.extend(m.get_type() for m in out)
        h.step()
    assert kinds.count("HIL_SENSOR") == 250 and kinds.count("HIL_GPS") == 10 and "HIL_STATE_QUATERNION" not in kinds
    ask = mavlink.MAVLink_command_long_message(1, 1, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0, 115, 5000, 0, 0, 0, 0, 0)
    ask._header = mavlink.MAVLink_header(ask.id, srcSystem=1, srcComponent=1)
    ack = h.handle(ask)
    assert ack[0].get_type() == "COMMAND_ACK" and ack[0].result == mavlink.MAV_RESULT_ACCEPTED
    n_gt = 0
    for _ in range(250):
        n_gt += sum(m.get_type() == "HIL_STATE_QUATERNION" for m in h.outputs())
        h.step()
    assert n_gt == 200  # every 5 ms on a 4 ms clock: 200 per second
    assert h.t_us == 4000 * 501


def test_touchdown_shows_in_the_accelerometer():
    """The accelerometer reads the velocity change over its period: the ground's impulse at
    touchdown is there (PX4's estimator would otherwise believe the vehicle still falls)."""
    h = HilVehicle(load_vehicle(TILT))
    h.sim.reset((0.0, 0.0, 0.05))
    h.sim.s[len(h.sim.s) - h.n :] = 0.0
    h.sim.w_cmd[:] = 0.0
    zacc = []
    for _ in range(60):
        h.step()
        zacc.append(h.outputs()[-1].zacc)
    assert min(zacc) < -50.0  # the impulse (FRD: up is -z)
    assert zacc[-1] == pytest.approx(-9.81, abs=1e-6)  # at rest again


def test_airframe_holds_the_daemons_geometry(vehicle):
    """--print-params: every CA_ROTORn value of the effectiveness the daemon normalises with, the
    motors on outputs 1..n, the hover thrust, the declination of the served field."""
    text = px4_airframe(vehicle, HOME)
    sets = dict(re.findall(r"^param set-default (\S+) (\S+)$", text, re.M))
    assert sets["CA_ROTOR_COUNT"] == str(vehicle.rotors.count) and sets["CA_AIRFRAME"] == "0"
    for i, r in enumerate(ca_rotor_params(RotorGeometry(vehicle.rotors))):
        for k in ("PX", "PY", "PZ", "AX", "AY", "AZ", "CT", "KM"):
            assert float(sets[f"CA_ROTOR{i}_{k}"]) == pytest.approx(getattr(r, k), abs=1e-6)
        assert sets[f"PWM_MAIN_FUNC{i + 1}"] == str(101 + i)
    geo = RotorGeometry(vehicle.rotors)
    assert float(sets["MPC_THR_HOVER"]) == pytest.approx(vehicle.mass * 9.81 / px4_thrust_scale(geo)[2], abs=1e-4)
    assert sets["THR_MDL_FAC"] == "0" and sets["EKF2_DECL_TYPE"] == "0"
    assert text.startswith("#!/bin/sh") and ". ${R}etc/init.d/rc.mc_defaults" in text
    assert px4_params(vehicle, HOME)["COM_OBL_RC_ACT"] == 5


def test_what_px4_cannot_hold_is_refused(tmp_path):
    """More than 12 rotors, or an axis that is not a unit vector: refused with the reason. A vehicle
    file with 14 rotors is refused when it loads (rotors.count <= 12, PX4's limit too); one built
    in code is refused by the airframe's own check."""
    import dataclasses

    from offboard_vtol.config import ConfigError

    v14 = tmp_path / "v14.yaml"
    v14.write_text(TILT.read_text().replace("count: 6", "count: 14"))
    with pytest.raises(ConfigError, match=r"rotors\.count = 14: must be <= 12"):
        load_vehicle(v14)
    six = load_vehicle(TILT)
    r14 = dataclasses.replace(six.rotors, count=14, tilt=(six.rotors.tilt * 3)[:14], spin=(six.rotors.spin * 3)[:14])
    fourteen = dataclasses.replace(six, rotors=r14)
    assert "at most 12" in representable(fourteen)[0]
    rows = ca_rotor_params(RotorGeometry(load_vehicle(TILT).rotors))
    rows[2] = rows[2]._replace(AX=rows[2].AX * 2 + 0.1)
    assert any("rotor 2: thrust axis of norm" in p for p in rotor_problems(rows))
    assert rotor_problems(ca_rotor_params(RotorGeometry(load_vehicle(TILT).rotors))) == []
    with pytest.raises(ValueError, match="PX4 cannot represent"):
        px4_params(fourteen, HOME)


def test_cli_refuses_before_starting_px4(tmp_path):
    """vtol-sim hil with a 14-rotor file exits 2 naming the file and the limit, and never starts PX4
    (the binary given would fail loudly if it ran; its working directory stays empty)."""
    v14 = tmp_path / "v14.yaml"
    v14.write_text(TILT.read_text().replace("count: 6", "count: 14"))
    work = tmp_path / "px4"
    r = subprocess.run(
        [sys.executable, "-m", "sim_bridge.cli", "hil", "--vehicle", str(v14), "--px4", "/bin/false",
         "--px4-workdir", str(work)],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert r.returncode == 2 and str(v14) in r.stderr and "rotors.count = 14: must be <= 12" in r.stderr
    assert not work.exists()


def test_print_params_cli():
    r = subprocess.run(
        [sys.executable, "-m", "sim_bridge.cli", "hil", "--vehicle", str(TILT), "--print-params"],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert r.returncode == 0 and "param set-default CA_ROTOR5_KM" in r.stdout
