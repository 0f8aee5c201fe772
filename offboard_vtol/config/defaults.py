"""The configuration files that ship inside the package (``offboard_vtol/config/data``).

``configs/`` in a source checkout is a link to the same folder, so the README's
``configs/scenarios/paper_sim_b.yaml`` and an installed wheel read the same files.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["DATA", "ONBOARD_GAINS", "PAPER_GAINS", "packaged"]

DATA = Path(__file__).resolve().parent / "data"
ONBOARD_GAINS = DATA / "controllers" / "onboard.yaml"  # take-off, hold and landing gains (daemon, simulator)
PAPER_GAINS = DATA / "controllers" / "paper.yaml"


def packaged(kind: str, name: str) -> Path:
    """A packaged file by kind (``vehicles``, ``controllers``, ``scenarios``) and stem or name."""
    p = DATA / kind / name
    return p if p.suffix else p.with_suffix(".yaml")
