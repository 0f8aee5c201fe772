"""Command-line conventions every program keeps: ``-v`` before or after the subcommand."""

import pytest

from offboard_vtol.cli.log import main as vtol_log
from offboard_vtol.cli.main import main as offboard_vtol
from sim_bridge.cli import main as vtol_sim
from tests.conftest import SCEN_B


@pytest.mark.parametrize("where", ["before", "after"])
def test_verbose_before_or_after_the_subcommand(tmp_path, where):
    run = ["run", str(SCEN_B), "-o", str(tmp_path), "--duration", "0.05", "--no-figures", "--no-progress"]
    argv = ["-v", *run] if where == "before" else [*run, "-v"]
    assert vtol_sim(argv) == 0
    missing = str(tmp_path / "none.tlog")
    assert vtol_log(["-v", "info", missing] if where == "before" else ["info", missing, "-v"]) == 2
    # parsed (the bad URL is the program's own exit 2, returned; argparse's would be a SystemExit)
    fly = ["fly", str(SCEN_B), "--connect", "not-a-url"]
    assert offboard_vtol(["-v", *fly] if where == "before" else [*fly, "-v"]) == 2


def test_the_run_bar_and_the_final_line_count_the_same_steps(tmp_path):
    import re
    import subprocess
    import sys

    r = subprocess.run(
        [sys.executable, "-m", "sim_bridge.cli", "run", str(SCEN_B), "-o", str(tmp_path), "--duration", "1.3",
         "--no-figures"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    final = int(re.search(r"\((\d+) steps, ", r.stdout).group(1))
    bars = re.findall(r"(\d+)/(\d+) \[", r.stderr)
    assert bars, r.stderr
    done, total = map(int, bars[-1])
    assert done == final == total  # 1.3 s at 1 kHz: the bar ends where the final line says


def test_serve_refuses_a_busy_poll_longer_than_the_lockstep_timeout(capsys):
    """The spin before each blocking wait for a setpoint must fit in the wait: refused before any socket."""
    from tests.support.mav import TILT

    rc = vtol_sim(["serve", "--vehicle", str(TILT), "--instance", "31", "--lockstep", "--lockstep-timeout", "0.01",
                   "--busy-poll-us", "50000"])  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "busy poll" in err[0], err
