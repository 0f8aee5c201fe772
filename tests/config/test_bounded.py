"""Bad files and arguments: one line, exit 2, bounded memory (issue: trust on the link, bounded
inputs). Every command that reads a scenario reads it through ``config.schema.read_yaml``."""

import subprocess
import sys
from pathlib import Path

import pytest

from offboard_vtol.config import ConfigError, load_scenario
from offboard_vtol.config.schema import MAX_ALIASES, MAX_DEPTH, MAX_FILE_BYTES, read_yaml
from tests.conftest import CONFIGS, SCEN_B

BIN = Path(sys.executable).parent
LAUGHS = "\n".join(
    [
        'a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]',
        *(f"{n}: &{n} [{','.join(['*' + p] * 9)}]" for p, n in zip("abcdefgh", "bcdefghi", strict=True)),
    ]
)


def _scenario(tmp_path, **subs) -> Path:
    """Simulation B with absolute includes, text substitutions applied."""
    text = (
        SCEN_B.read_text()
        .replace("../vehicles/", f"{CONFIGS}/vehicles/")
        .replace("../controllers/", f"{CONFIGS}/controllers/")
    )
    for a, b in subs.items():
        text = text.replace(a, b)
    p = tmp_path / "s.yaml"
    p.write_text(text)
    return p


def _bad_files(tmp_path):
    d = tmp_path / "bad"
    d.mkdir()
    out = {}
    (d / "latin1.yaml").write_bytes(b"name: caf\xe9\nmass: 1.0\n")
    out["non-UTF-8"] = d / "latin1.yaml"
    (d / "deep.yaml").write_text("a: " + "[" * 5000 + "]" * 5000 + "\n")
    out["5000 nested brackets"] = d / "deep.yaml"
    (d / "laughs.yaml").write_text(LAUGHS + "\n")
    out["billion laughs"] = d / "laughs.yaml"
    (d / "big.yaml").write_bytes(b"# " + b"x" * (MAX_FILE_BYTES + 10) + b"\n")
    out["over 1 MiB"] = d / "big.yaml"
    v = (CONFIGS / "vehicles" / "hexa_tilt20.yaml").read_text().replace("count: 6", "count: 1000000000")
    (d / "v.yaml").write_text(v)
    s = SCEN_B.read_text().replace("../vehicles/hexa_tilt20.yaml", str(d / "v.yaml"))
    s = s.replace("../controllers/", f"{CONFIGS}/controllers/")
    (d / "rotors.yaml").write_text(s)
    out["rotors.count 1e9"] = d / "rotors.yaml"
    s = _scenario(tmp_path, **{"duration: 40.0": "duration: 1.0e+6"})
    (d / "duration.yaml").write_text(s.read_text())
    out["duration 1e6"] = d / "duration.yaml"
    return out


@pytest.mark.parametrize(
    "kind", ["non-UTF-8", "5000 nested brackets", "billion laughs", "over 1 MiB", "rotors.count 1e9", "duration 1e6"]
)
def test_bad_file_is_a_config_error(tmp_path, kind):
    path = _bad_files(tmp_path)[kind]
    with pytest.raises(ConfigError) as e:
        load_scenario(path)
    assert str(path.name) in str(e.value) or "v.yaml" in str(e.value)


def test_budgets():
    assert MAX_DEPTH >= 16 and MAX_ALIASES >= 4  # a real file's anchors and nesting still load
    sc = load_scenario(SCEN_B)
    assert sc.duration == 40.0


def test_aliases_within_budget_load(tmp_path):
    p = tmp_path / "ok.yaml"
    p.write_text("a: &x [1, 2]\nb: *x\nc: *x\n")
    assert read_yaml(p) == {"a": [1, 2], "b": [1, 2], "c": [1, 2]}


COMMANDS = {
    "vtol-check": lambda f: ["vtol-check", str(f)],
    "vtol-sim run": lambda f: ["vtol-sim", "run", str(f), "--no-figures", "--no-progress"],
    "offboard-vtol fly": lambda f: ["offboard-vtol", "fly", str(f), "--connect", "udpin:127.0.0.1:0"],
}


@pytest.mark.sitl
@pytest.mark.parametrize("cmd", list(COMMANDS))
def test_bad_files_one_line_exit_2_in_bounded_memory(tmp_path, cmd):
    """Each bad file, through each command, under ``prlimit --as=1G``: exit 2, one line, no traceback."""
    for kind, path in _bad_files(tmp_path).items():
        argv = COMMANDS[cmd](path)
        argv[0] = str(BIN / argv[0])
        p = subprocess.run(
            ["prlimit", "--as=1073741824", *argv], capture_output=True, text=True, timeout=120, cwd=tmp_path
        )
        err = p.stderr.strip().splitlines()
        assert p.returncode == 2, (kind, p.returncode, p.stderr[-800:])
        assert len(err) == 1 and "Traceback" not in p.stderr, (kind, p.stderr[-800:])


@pytest.mark.sitl
@pytest.mark.parametrize(
    "argv",
    [
        ["vtol-sim", "run", str(SCEN_B), "--duration", "-3"],
        ["vtol-sim", "run", str(SCEN_B), "--duration", "1e6"],
        ["vtol-sim", "run", str(SCEN_B), "--physics-rate", "nan"],
        ["vtol-sim", "serve", "--vehicle", str(CONFIGS / "vehicles" / "hexa_tilt20.yaml"), "--instance", "70000"],
        ["vtol-sim", "serve", "--vehicle", str(CONFIGS / "vehicles" / "hexa_tilt20.yaml"), "--instance", "-1"],
        ["vtol-sim", "hil", "--vehicle", str(CONFIGS / "vehicles" / "hexa_tilt20.yaml"), "--instance", "-1"],
        ["offboard-vtol", "fly", str(SCEN_B), "--duration", "-3"],
        ["offboard-vtol", "fly", str(SCEN_B), "--rate", "0"],
        ["offboard-vtol", "fly", str(SCEN_B), "--source-system", "300"],
        ["offboard-vtol", "fly", str(SCEN_B), "--busy-poll-us", "-1"],
        ["vtol-sim", "serve", "--vehicle", str(CONFIGS / "vehicles" / "hexa_tilt20.yaml"), "--busy-poll-us", "1e9"],
    ],
)
def test_bad_arguments_one_line_exit_2(argv):
    p = subprocess.run([str(BIN / argv[0]), *argv[1:]], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "Traceback" not in p.stderr, p.stderr[-800:]
    assert "error: argument" in p.stderr.strip().splitlines()[-1]
