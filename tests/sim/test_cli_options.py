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
