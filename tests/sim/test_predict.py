"""Latency compensation: the predictor over the setpoints in flight (law/predict.py) against
the plant itself, and the 50 ms delay it brings back (docs/law.md §9)."""

import numpy as np

import sim_bridge.tracking as tracking
from offboard_vtol.config import load_scenario
from offboard_vtol.law.predict import predict_state
from sim_bridge.settings import sim_settings
from tests.conftest import SCEN_B


def test_empty_horizon_returns_the_state():
    x, v, w = np.array([1.0, 2, 3]), np.array([0.1, 0, 0]), np.array([0, 0, 0.2])
    R = np.eye(3)
    out = predict_state(
        x, v, R, w, np.zeros((0, 3, 3)), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), 1.0, 9.81, np.zeros(3), 2
    )
    for a, b in zip(out, (x, v, R, w), strict=True):
        np.testing.assert_array_equal(a, b)


def test_prediction_against_the_plant(monkeypatch):
    """Simulation B on the design-model plant with a 50 ms setpoint delay: the state predicted
    50 ms ahead is within 1 mm and 1 mm/s of where the vehicle then is (holding the sample
    instead is off by centimetres)."""
    sc = load_scenario(SCEN_B)
    rec = []
    orig = tracking.predict_state

    def spy(x, v, R, w, *a):
        out = orig(x, v, R, w, *a)
        rec.append((x.copy(), v.copy(), out[0].copy(), out[1].copy()))
        return out

    monkeypatch.setattr(tracking, "predict_state", spy)
    r = tracking.fly_tracking(sc, settings=sim_settings(sc, plant="ideal"), duration=8.0, delay_s=0.05, predict=True)
    assert r.status == "completed"
    n = 25  # 50 ms of 2 ms periods
    k = np.arange(1000, len(rec) - n)
    ex = max(np.linalg.norm(rec[i][2] - rec[i + n][0]) for i in k)
    ev = max(np.linalg.norm(rec[i][3] - rec[i + n][1]) for i in k)
    hold = np.mean([np.linalg.norm(rec[i][0] - rec[i + n][0]) for i in k])
    assert ex < 1e-3 and ev < 1e-3 and hold > 0.02, (ex, ev, hold)


def test_delay_brought_back_within_1_5x():
    """tracking_sim_b (drag, 10 % mass, 1 m/s wind), the full plant: with a 50 ms setpoint
    delay and the compensation the RMS error stays within 1.5x of the undelayed run."""
    sc = load_scenario(SCEN_B.parent / "tracking_sim_b.yaml")
    st = sim_settings(sc)
    r0 = tracking.fly_tracking(sc, settings=st)
    rp = tracking.fly_tracking(sc, settings=st, delay_s=0.05, predict=True)
    assert r0.status == rp.status == "completed"
    assert rp.rms_ex_m <= 1.5 * r0.rms_ex_m, (rp.rms_ex_m, r0.rms_ex_m)
