"""config: every validation error names the file, the key and the value."""

import shutil
from pathlib import Path

import pytest
import yaml

from offboard_vtol.config import ConfigError, load_gains, load_scenario, load_vehicle
from tests.conftest import CONFIGS, SCEN_A, SCEN_B


def test_paper_files_load():
    sb = load_scenario(SCEN_B)
    assert sb.planner == "dynamic" and abs(sb.vehicle.theta_M - 0.17453292519943295) < 1e-15
    assert sb.vehicle.rotors.tilt[:2] == pytest.approx((0.3490658503988659, -0.3490658503988659))
    sa = load_scenario(SCEN_A)
    assert sa.planner == "static" and sa.vehicle.coplanar
    assert sa.gains.K_R[2, 2] == 1.4 and sa.gains.K_omega[0, 0] == 0.2
    with pytest.raises(ValueError):
        sa.gains.K_R[0, 0] = 3.0  # frozen


@pytest.fixture
def tree(tmp_path):
    """A copy of configs/ to break file by file."""
    dst = tmp_path / "configs"
    shutil.copytree(CONFIGS, dst)
    return dst


def edit(path: Path, **changes):
    d = yaml.safe_load(path.read_text())
    for k, v in changes.items():
        keys = k.split("__")
        node = d
        for kk in keys[:-1]:
            node = node[kk]
        if v is DELETE:
            del node[keys[-1]]
        else:
            node[keys[-1]] = v
    path.write_text(yaml.safe_dump(d))


DELETE = object()

GAIN_CASES = [
    ("K_omega", [0.2, -0.1, 0.2], "positive definite"),
    ("K_omega", [[0.2, 0.1, 0], [0, 0.2, 0], [0, 0, 0.2]], "symmetric"),
    ("K_R", [1.0, -0.5, 0.2], "tr(K_R) I - K_R"),
    ("K_R", [1.0, 2.0], "3-list"),
    ("ell", 2.0, "> 2"),
    ("ell", "big", "finite number"),
    ("eps", 1.5, "< 1"),
    ("lambda_2", 9.9, "Prop 2 bound"),
    ("planner", "magic", "one of"),
    ("gain_typo", 1.0, "unknown key"),
    ("k_1", DELETE, "missing"),
]


@pytest.mark.parametrize("key,value,words", GAIN_CASES)
def test_gain_errors(tree, key, value, words):
    f = tree / "controllers" / "paper.yaml"
    edit(f, **{key: value})
    with pytest.raises(ConfigError) as ei:
        load_scenario(tree / "scenarios" / "paper_sim_b.yaml")
    e = ei.value
    assert e.file == str(f) and e.key == key and words in str(e)
    if value is not DELETE:
        assert e.value == value and repr(value) in str(e)


VEHICLE_CASES = [
    ("mass", -1.0, "mass", "> 0"),
    ("inertia", [0.008, 0.008], "inertia", "3-list"),
    ("theta_M_deg", 30.0, "theta_M_deg", "<= rotors.tilt_deg"),
    ("rotors__tilt_pattern", "zigzag", "rotors.tilt_pattern", "alternating"),
    ("rotors__k_f", 0, "rotors.k_f", "> 0"),
    ("rotors__propellers", 6, "rotors.propellers", "unknown key"),
    ("aero__c_d", -0.1, "aero.c_d", ">= 0"),
    ("colour", "red", "colour", "unknown key"),
]


@pytest.mark.parametrize("key,value,shown,words", VEHICLE_CASES)
def test_vehicle_errors(tree, key, value, shown, words):
    f = tree / "vehicles" / "hexa_tilt20.yaml"
    edit(f, **{key: value})
    with pytest.raises(ConfigError) as ei:
        load_vehicle(f)
    assert ei.value.file == str(f) and ei.value.key == shown and words in str(ei.value)


SCENARIO_CASES = [
    ("duration", 0, "duration", "> 0"),
    ("trajectory__type", "spiral", "trajectory.type", "one of"),
    ("trajectory__radius", -1.0, "trajectory.radius", "> 0"),
    ("trajectory__center", [0, 0], "trajectory.center", "3 finite numbers"),
    ("trajectory__wobble", 1, "trajectory.wobble", "unknown key"),
    ("trajectory__phase", "sum", "trajectory.phase", "one of"),
    ("e_v_dot", "guess", "e_v_dot", "one of"),
    ("vehicle", "../vehicles/nope.yaml", "<file>", "cannot read"),
]


@pytest.mark.parametrize("key,value,shown,words", SCENARIO_CASES)
def test_scenario_errors(tree, key, value, shown, words):
    f = tree / "scenarios" / "paper_sim_b.yaml"
    edit(f, **{key: value})
    with pytest.raises(ConfigError) as ei:
        load_scenario(f)
    assert ei.value.key == shown and words in str(ei.value)
    if shown != "<file>":
        assert ei.value.file == str(f)


def test_dynamic_planner_needs_a_cone(tree):
    edit(tree / "controllers" / "paper.yaml", planner="dynamic")
    with pytest.raises(ConfigError, match="needs a force cone"):
        load_scenario(tree / "scenarios" / "paper_sim_a.yaml")


def test_not_yaml_and_not_a_mapping(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("name: [unclosed\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_gains(p)
    p.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="expected a mapping"):
        load_gains(p)
