"""Latency compensation flown by the daemon in lockstep (``--compensate-latency``): 50 ms each
way on the link, TIMESYNC and the predictor (docs/law.md §9.5)."""

from offboard_vtol.app.options import FlyOptions
from offboard_vtol.config import load_scenario
from sim_bridge.lockstep import Lockstep, fly
from sim_bridge.settings import sim_settings
from tests.conftest import CONFIGS


def _fly(sc, delay, comp):
    h = Lockstep(sc.vehicle, settings=sim_settings(sc), link_delay_s=delay)
    r = fly(sc, h, FlyOptions(connect="lockstep", telemetry_timeout=2.0, compensate_latency=comp))
    assert r.summary is not None and r.summary["status"] == "completed", r.output[-1500:]
    return r.summary


def test_fifty_ms_each_way_brought_back_within_1_5x():
    """tracking_sim_b: undelayed max 0.082 m; 50 ms each way 0.225 m (2.7x); compensated 0.104 m
    (1.26x), the horizon measured as the 102 ms it is (two ways and one control period)."""
    sc = load_scenario(CONFIGS / "scenarios" / "tracking_sim_b.yaml")
    s0 = _fly(sc, 0.0, False)
    sd = _fly(sc, 0.05, False)
    sc_ = _fly(sc, 0.05, True)
    assert sd["max_ex_after_5s_m"] > 2.0 * s0["max_ex_after_5s_m"]  # GIVEN the delay hurts
    assert sc_["max_ex_after_5s_m"] <= 1.5 * s0["max_ex_after_5s_m"]
    assert sc_["rms_ex_after_5s_m"] <= 1.5 * s0["rms_ex_after_5s_m"]
    assert abs(sc_["timesync_rtt_ms"] - 102.0) < 1.0 and abs(sc_["horizon_median_ms"] - 102.0) < 1.0
    assert sc_["latency_compensation"] is True and s0["latency_compensation"] is False


def test_compensation_without_delay_changes_nothing():
    sc = load_scenario(CONFIGS / "scenarios" / "tracking_sim_a.yaml")
    a = _fly(sc, 0.0, False)
    b = _fly(sc, 0.0, True)
    for k in ("max_ex_after_5s_m", "rms_ex_after_5s_m", "max_theta_c_deg"):
        assert a[k] == b[k], k
    assert b["horizon_median_ms"] == 0.0
