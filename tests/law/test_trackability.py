"""trackability and vtol-check: the paper's windows, bounds, exit codes."""

import json
import shutil
import subprocess
import sys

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
