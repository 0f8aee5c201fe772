"""In-process runs: the paper's Simulations A and B reproduced; vtol-sim run end to end."""

import json
import math
import shutil
import subprocess
import sys

import numpy as np
import pytest
import yaml

from offboard_vtol.config import load_scenario
from sim_bridge.runner import run_scenario, summarize
from sim_bridge.settings import Mismatch, Noise, SimSettings, sim_settings
from tests.conftest import CONFIGS, SCEN_A, SCEN_B


@pytest.fixture(scope="module")
def sim_b():
    sc = load_scenario(SCEN_B)
    res = run_scenario(sc, sim_settings(sc))
    return sc, res, summarize(sc, res)


@pytest.fixture(scope="module")
def sim_a():
    sc = load_scenario(SCEN_A)
    res = run_scenario(sc, sim_settings(sc))
    return sc, res, summarize(sc, res)


def test_simulation_a(sim_a):
    sc, res, s = sim_a
    assert res.status == "completed" and res.t_end == pytest.approx(40.0)
    assert 18.0 <= s["theta_v_at_21s_deg"] <= 24.0  # paper: about 22 deg
    assert s["max_theta_c_deg"] < 1e-9  # the force is along b3 exactly
    assert abs(np.degrees(np.arctan2(np.sin(np.radians(res.col("psi_deg"))), 1))).max() < 5.0
    assert s["max_ex_after_5s_m"] < 0.5


def test_simulation_b(sim_b, sim_a):
    sc, res, s = sim_b
    assert res.status == "completed"
    assert 10.5 <= s["theta_v_at_21s_deg"] <= 13.5  # paper: about 11.7 deg
    assert abs(s["theta_n_at_21s_deg"] - 21.0) < 0.05  # paper: theta_n about 21 deg
    assert s["max_theta_c_deg"] <= 10.0 + 0.05  # the cone, at every controller step
    ((a, b),) = s["infeasible_windows_s"]
    assert abs(a - 17.0) <= 0.05 and abs(b - 26.0) <= 0.05
    assert s["projection_clamps"] == 0
    # position errors slightly smaller than in A (paper)
    assert s["rms_ex_after_5s_m"] < sim_a[2]["rms_ex_after_5s_m"]
    # one row per 10 ms
    t = res.col("t")
    assert len(t) == 4001 and np.allclose(np.diff(t), 0.01)


def test_measured_acceleration_settles_level():
    """docs/law.md §2: with the vehicle's true acceleration the feasible phase is flown level
    (paper: about 0.5 deg); the design model leaves a drag bias of a few degrees."""
    sc = load_scenario(SCEN_B)
    res_m = run_scenario(sc, sim_settings(sc, e_v_dot="measured"), duration=32.0)
    s_m = summarize(sc, res_m)
    late = res_m.col("t") >= 30.0
    assert np.mean(res_m.col("theta_v_deg")[late]) < 1.0
    assert 10.5 <= s_m["theta_v_at_21s_deg"] <= 13.5
    assert s_m["e_v_dot"] == "measured"


def test_design_model_bias(sim_b):
    sc, res, s = sim_b
    assert 2.0 < s["mean_theta_v_30_40s_deg"] < 6.0


def test_robust_to_every_mismatch_at_once():
    """Moderate errors of every kind together: the run completes, the cone holds and the
    error stays bounded. (The law has no integral action and k_1 = 0.06 1/s: a steady
    force bias F costs about atanh(F/lambda_2)/k_1 metres, 1.8 m for a 10 % mass error.)"""
    sc = load_scenario(SCEN_B)
    mm = Mismatch(
        mass_scale=1.02,
        inertia_scale=1.2,
        com_offset=(0.003, -0.002, 0.01),
        wind=(0.3, 0.2, 0.0),
        gust_std=0.3,
        gust_tau=1.0,
        torque_disturbance=(0.002, -0.002, 0.001),
        rotor_tau_scale=1.5,
        noise=Noise(position=0.005, velocity=0.01, attitude=0.002, rate=0.01),
    )
    res = run_scenario(sc, SimSettings(mismatch=mm, seed=1), duration=30.0)
    s = summarize(sc, res)
    assert res.status == "completed"
    assert s["max_theta_c_deg"] <= 10.0 + 0.05
    assert s["max_ex_after_5s_m"] < 1.0


def test_steady_force_bias_gives_the_predicted_offset():
    """A 10 % mass error on the hover: the nested saturation balances it at
    e_z = -(lambda_1/k_1) atanh(lambda_1^-1 (lambda_2/k_2) atanh(0.1 m g/lambda_2))."""
    from offboard_vtol.config import load_scenario as ls

    sc = ls(SCEN_B)
    import dataclasses

    from offboard_vtol.config import TrajectorySpec

    sc = dataclasses.replace(sc, trajectory=TrajectorySpec("hover", {"position": (0.0, 0.0, 1.0)}))
    res = run_scenario(sc, SimSettings(mismatch=Mismatch(mass_scale=1.1)), duration=150.0)
    g = sc.gains
    s_in = (g.lambda_2 / g.k_2) * math.atanh(0.1 * sc.vehicle.mass * sc.g / g.lambda_2)
    e_pred = -(g.lambda_1 / g.k_1) * math.atanh(s_in / g.lambda_1)
    assert abs(res.col("e_x_z")[-1] - e_pred) < 0.05 * abs(e_pred)


def test_ideal_plant_tracks_closely():
    sc = load_scenario(SCEN_B)
    res = run_scenario(sc, SimSettings(plant="ideal"), duration=20.0)
    s = summarize(sc, res)
    assert res.status == "completed" and s["rotor_clip_steps"] == 0
    assert s["max_theta_c_deg"] <= 10.0 + 1e-6


def vtol_sim(*args):
    return subprocess.run(
        [sys.executable, "-m", "sim_bridge.cli", "run", *map(str, args), "--no-progress"],
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_cli_writes_csv_summary_and_figures(tmp_path):
    out = tmp_path / "run"
    r = vtol_sim(SCEN_B, "-o", out, "--duration", "3")
    assert r.returncode == 0, r.stderr
    assert "vtol-sim run: scenario=paper_sim_b" in r.stdout.splitlines()[0]
    for p in ("timeseries.csv", "summary.json"):
        assert f"wrote {out / p}" in r.stdout
    figs = sorted(p.name for p in (out / "figures").glob("*.png"))
    assert figs == sorted(
        f"{n}.png"
        for n in ("position_error", "attitude", "trackability", "control_force", "planner_rates", "trajectory_3d")
    )
    s = json.loads((out / "summary.json").read_text())
    for k in (
        "max_ex_after_5s_m",
        "rms_ex_after_5s_m",
        "theta_v_at_21s_deg",
        "peak_theta_v_after_5s_deg",
        "max_theta_c_deg",
        "mean_theta_v_30_40s_deg",
        "infeasible_windows_s",
        "rotor_clip_steps",
        "projection_clamps",
        "steps",
        "wall_s",
    ):
        assert k in s
    assert s["steps"] == 3000 and s["theta_v_at_21s_deg"] is None
    head = (out / "timeseries.csv").read_text().splitlines()
    cols = head[0].split(",")
    for c in (
        "t",
        "x",
        "x_d",
        "ex_norm",
        "theta_v_deg",
        "psi_deg",
        "theta_n_deg",
        "theta_c_deg",
        "c",
        "f_c_x",
        "tau_c_z",
        "omega_p_y",
        "w_6",
        "clip_6",
    ):
        assert c in cols
    assert len(head) == 302


@pytest.fixture
def tree(tmp_path):
    dst = tmp_path / "configs"
    shutil.copytree(CONFIGS, dst)
    return dst


def test_cli_refuses_unsafe_scenario_without_force(tree, tmp_path):
    f = tree / "vehicles" / "hexa_tilt20.yaml"
    d = yaml.safe_load(f.read_text())
    d["rotors"]["omega_max"] = 420.0
    f.write_text(yaml.safe_dump(d))
    scen = tree / "scenarios" / "paper_sim_b.yaml"
    r = vtol_sim(scen, "-o", tmp_path / "o1", "--duration", "1")
    assert r.returncode == 1 and "refused by the trackability check" in r.stderr and "--force" in r.stderr
    assert not (tmp_path / "o1").exists()
    r = vtol_sim(scen, "-o", tmp_path / "o2", "--duration", "1", "--force")
    assert (tmp_path / "o2" / "summary.json").exists()


def test_cli_diverging_run_stops_with_time_and_reason(tree, tmp_path):
    scen = tree / "scenarios" / "paper_sim_b.yaml"
    d = yaml.safe_load(scen.read_text())
    d["sim"] = {"mismatch": {"torque_disturbance": [3.0, 0.0, 0.0]}}  # beyond the rotors' authority
    scen.write_text(yaml.safe_dump(d))
    out = tmp_path / "div"
    r = vtol_sim(scen, "-o", out, "--duration", "10")
    assert r.returncode == 1
    assert "run stopped: attitude past 90 deg at t = " in r.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "diverged" and 0 < s["t_end_s"] < 10
    rows = (out / "timeseries.csv").read_text().splitlines()
    assert len(rows) > 2  # what it had is kept


def test_cli_config_error_exit_2(tree):
    scen = tree / "scenarios" / "paper_sim_b.yaml"
    d = yaml.safe_load(scen.read_text())
    d["sim"] = {"plant": "wooden"}
    scen.write_text(yaml.safe_dump(d))
    r = vtol_sim(scen)
    assert r.returncode == 2 and "sim.plant" in r.stderr and "wooden" in r.stderr
