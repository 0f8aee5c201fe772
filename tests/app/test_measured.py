"""``e_v_dot: measured`` flown by the daemon (HIGHRES_IMU, link/imu.py), in lockstep.

The paper's Simulation B on its design-model e_v_dot keeps a tilt in the feasible phase
(30-40 s: 3.65 deg in process, 1.98 deg through the daemon in lockstep) that the measured
acceleration removes (in process 0.007 deg; through the daemon, the bundled autopilot's
HIGHRES_IMU and the complementary estimate, 0.06 deg).
"""

import yaml

from offboard_vtol.app.options import FlyOptions
from offboard_vtol.config import load_scenario
from offboard_vtol.link.dialect import mavlink
from sim_bridge.lockstep import Lockstep, fly
from sim_bridge.settings import sim_settings
from tests.conftest import CONFIGS, SCEN_B


def _scenario(tmp_path, e_v_dot, accel_noise=0.0):
    d = yaml.safe_load(SCEN_B.read_text())
    d["vehicle"] = str(CONFIGS / "vehicles" / "hexa_tilt20.yaml")
    d["controller"] = str(CONFIGS / "controllers" / "paper.yaml")
    d["e_v_dot"] = e_v_dot
    if accel_noise:
        d["sim"] = {"mismatch": {"sensors": {"accel": accel_noise}}}
    p = tmp_path / f"{e_v_dot}_{accel_noise}.yaml"
    p.write_text(yaml.safe_dump(d))
    return load_scenario(p)


def test_measured_acceleration_removes_the_design_model_tilt(tmp_path):
    sc = _scenario(tmp_path, "measured")
    h = Lockstep(sc.vehicle, settings=sim_settings(sc), keep_rx=True)
    r = fly(sc, h, FlyOptions(connect="lockstep", duration=40.0))
    s = r.summary
    assert s is not None and s["status"] == "completed", r.output[-1500:]
    assert s["e_v_dot"] == "measured" and s["imu_missing_steps"] == 0 and s["imu_samples"] > 9000
    assert s["mean_theta_v_30_40s_deg"] < 0.1, s["mean_theta_v_30_40s_deg"]
    # HIGHRES_IMU asked for at the control rate, and not stopped with the quiet streams
    asks = [
        m
        for _, m in h.autopilot_rx
        if m.get_type() == "COMMAND_LONG"
        and m.command == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL
        and int(m.param1) == mavlink.MAVLINK_MSG_ID_HIGHRES_IMU
    ]
    assert asks and asks[0].param2 == 4000.0 and all(a.param2 != -1.0 for a in asks)
    # against the same flight on the design model
    sc_m = _scenario(tmp_path, "model")
    s_m = fly(sc_m, Lockstep(sc_m.vehicle), FlyOptions(connect="lockstep", duration=40.0)).summary
    assert s_m is not None and s_m["mean_theta_v_30_40s_deg"] > 1.5
    assert s_m["imu_samples"] is None


def test_noisy_accelerometer(tmp_path):
    """1 m/s^2 of accelerometer noise: the flight completes, the tilt bias stays well below the
    model's, and the error within 1.2x of the noise-free flight's."""
    sc = _scenario(tmp_path, "measured", accel_noise=1.0)
    s = fly(sc, Lockstep(sc.vehicle, settings=sim_settings(sc)), FlyOptions(connect="lockstep", duration=40.0)).summary
    assert s is not None and s["status"] == "completed"
    assert s["mean_theta_v_30_40s_deg"] < 1.0
    assert s["max_ex_after_5s_m"] < 1.2 * 0.31
