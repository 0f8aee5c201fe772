"""The project's command lines: thin argparse front ends over library functions."""

from __future__ import annotations

import logging
import sys


def setup_logging(verbose: bool, level: int = logging.WARNING) -> None:
    """Diagnostics to stderr through ``logging``; the noisy libraries stay at WARNING."""
    logging.basicConfig(
        level=logging.DEBUG if verbose else level, format="%(name)s: %(levelname)s: %(message)s", stream=sys.stderr
    )
    for noisy in ("numba", "matplotlib", "PIL"):
        logging.getLogger(noisy).setLevel(logging.WARNING)
