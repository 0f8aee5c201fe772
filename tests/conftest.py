"""Shared fixtures: paths, the paper's scenarios, random attitude grids."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = ROOT / "configs"
SCEN_A = CONFIGS / "scenarios" / "paper_sim_a.yaml"
SCEN_B = CONFIGS / "scenarios" / "paper_sim_b.yaml"


def attitude_grid(n_random: int = 64, seed: int = 0) -> np.ndarray:
    """Rotation matrices: identity, 180-degree turns about each axis, 90-degree
    grid turns and random ones (scipy), as an (N, 3, 3) array."""
    mats = [np.eye(3)]
    for ax in np.eye(3):
        for ang in (np.pi / 2, np.pi, -np.pi / 2, np.pi - 1e-7, 1e-8):
            mats.append(Rotation.from_rotvec(ax * ang).as_matrix())
    mats.extend(Rotation.random(n_random, random_state=seed).as_matrix())
    return np.array(mats)


def scenario_copy(tmp_path, src, old: str, new: str) -> Path:
    """A copy of scenario ``src`` with ``old`` replaced by ``new`` (once), in ``tmp_path/scenarios``
    beside links to the configs' vehicles and controllers, so its relative paths resolve."""
    for room in ("vehicles", "controllers"):
        if not (tmp_path / room).exists():
            (tmp_path / room).symlink_to(CONFIGS / room)
    (tmp_path / "scenarios").mkdir(exist_ok=True)
    text = Path(src).read_text()
    assert old in text, old
    p = tmp_path / "scenarios" / Path(src).name
    p.write_text(text.replace(old, new, 1))
    return p


@pytest.fixture(scope="session")
def grid():
    return attitude_grid()


# ---------------------------------------------------------------------------------------------- durations per file
_FILE_SECONDS: dict[str, float] = {}


def pytest_runtest_logreport(report):
    path = report.nodeid.split("::", 1)[0]
    _FILE_SECONDS[path] = _FILE_SECONDS.get(path, 0.0) + report.duration


def pytest_terminal_summary(terminalreporter):
    """Seconds spent in each test file (setup, call and teardown), the slowest first."""
    if not _FILE_SECONDS:
        return
    tr = terminalreporter
    tr.section("seconds per test file")
    for path, s in sorted(_FILE_SECONDS.items(), key=lambda kv: -kv[1]):
        tr.write_line(f"{s:7.1f}  {path}")
    tr.write_line(f"{sum(_FILE_SECONDS.values()):7.1f}  total")
