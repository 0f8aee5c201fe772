"""trackability and vtol-check: the paper's windows, bounds, exit codes."""

import json
import math
import shutil
import subprocess
import sys

import numpy as np
import pytest
import yaml

from offboard_vtol.config import load_scenario
from offboard_vtol.law.trackability import analyze
from tests.conftest import CONFIGS, SCEN_A, SCEN_B


def run_check(*args):
    return subprocess.run(
        [sys.executable, "-m", "offboard_vtol.cli.check", *map(str, args)], capture_output=True, text=True, timeout=120
    )


def test_scenario_b_window_and_numbers():
    rep = analyze(load_scenario(SCEN_B))
    assert rep.definition == 2
    ((a, b),) = rep.infeasible_windows_s
    assert abs(a - 17.0) <= 0.05 and abs(b - 26.0) <= 0.05
    assert abs(rep.theta_b_deg - 9.757) < 1e-3
    assert abs(rep.theta_n_max_deg - 21.0) < 1e-3 and abs(rep.t_theta_n_max_s - 21.0) < 0.01
    assert rep.lambda2_bound == pytest.approx(9.81) and rep.prop2_ok and rep.gain_condition_ok
    assert rep.safe and rep.peak_thrust_n < rep.thrust_max_n


def test_scenario_a_never_compatible():
    rep = analyze(load_scenario(SCEN_A))
    assert rep.definition == 1 and rep.infeasible_windows_s == [[0.0, 40.0]]


def test_cli_json_and_table():
    r = run_check(SCEN_B, "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    for k in ("theta_b_deg", "infeasible_windows_s", "lambda2_bound", "gain_condition_ok", "peak_thrust_n"):
        assert k in d
    assert abs(d["infeasible_windows_s"][0][0] - 17.0) <= 0.05
    r = run_check(SCEN_B)
    assert r.returncode == 0 and "[17.000, 26.000]" in r.stdout and "can be flown" in r.stdout


@pytest.fixture
def tree(tmp_path):
    dst = tmp_path / "configs"
    shutil.copytree(CONFIGS, dst)
    return dst


def test_cli_exit_1_when_prop2_broken(tree):
    f = tree / "controllers" / "paper.yaml"
    d = yaml.safe_load(f.read_text())
    d["lambda_2"] = 10.0
    f.write_text(yaml.safe_dump(d))
    r = run_check(tree / "scenarios" / "paper_sim_b.yaml", "--json")
    assert r.returncode == 1
    d = json.loads(r.stdout)
    assert not d["prop2_ok"] and not d["safe"]


def test_cli_exit_1_when_thrust_too_high(tree):
    f = tree / "vehicles" / "hexa_tilt20.yaml"
    d = yaml.safe_load(f.read_text())
    d["rotors"]["omega_max"] = 300.0  # 6 x 0.9 N x cos 20deg < 10.5 N needed
    f.write_text(yaml.safe_dump(d))
    r = run_check(tree / "scenarios" / "paper_sim_b.yaml")
    assert r.returncode == 1 and "exceeds" in r.stdout


def test_cli_exit_2_on_config_error(tree):
    f = tree / "scenarios" / "paper_sim_b.yaml"
    f.write_text(f.read_text().replace("duration: 40.0", "duration: -1"))
    r = run_check(f)
    assert r.returncode == 2 and "duration" in r.stderr and str(f) in r.stderr


def test_trajectory_frequency_and_bandwidth():
    """A circle at a constant 1.2 rad/s has its acceleration's median frequency there; the
    linearised loop's numbers against numpy; the paper's gains SLOW on its circle, the
    tracking gains ok, and the integral's loop leaves no steady error."""
    import dataclasses as dc

    from offboard_vtol.config.gains import IntegralTerm, Terms, load_gains
    from offboard_vtol.law.trackability import position_bandwidth, trajectory_omega
    from offboard_vtol.law.trajectories import Circle

    tr = Circle(radius=1.0, omega_1=1.2, omega_2=1.2, t_s=100.0, T_r=1.0)
    t = np.arange(0.0, 60.0, 1e-3)
    assert trajectory_omega(tr.sample_many(t), 1e-3) == pytest.approx(1.2, abs=2 * math.pi / 60.0)
    from offboard_vtol.law.trajectories import Hover

    assert trajectory_omega(Hover((0, 0, 1)).sample_many(t[:1000]), 1e-3) == 0.0
    paper = load_gains(CONFIGS / "controllers" / "paper.yaml")
    slow, steady, at, ok = position_bandwidth(paper, 1.0, 1.2)
    assert slow == pytest.approx(min(abs(np.roots([1.0, 9.0, 0.54]).real)))
    assert steady == pytest.approx(1 / 0.54) and not ok
    assert at == pytest.approx(abs(1 / (-(1.2**2) + 9.0 * 1.2j + 0.54)))
    tracking = load_gains(CONFIGS / "controllers" / "tracking.yaml")
    slow, steady, _, ok = position_bandwidth(tracking, 1.0, 1.2)
    assert ok and steady == 0.0
    no_int = dc.replace(tracking, terms=Terms())
    assert position_bandwidth(no_int, 1.0, 1.2)[1] == pytest.approx(1 / 3.2)
    with_int = dc.replace(paper, terms=Terms(integral=IntegralTerm(rate=1.0, bound=(1.0, 1.0, 0.5))))
    assert position_bandwidth(with_int, 1.0, 1.2)[1] == 0.0
    rep = analyze(load_scenario(SCEN_B))
    assert not rep.bandwidth_ok and "SLOW" in rep.table() and rep.trajectory_omega > 1.0
    rep = analyze(load_scenario(CONFIGS / "scenarios" / "tracking_sim_b.yaml"))
    assert rep.bandwidth_ok and rep.safe  # reported, never a problem
