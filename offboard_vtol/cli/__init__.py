"""The project's command lines: thin argparse front ends over library functions."""

from __future__ import annotations

import argparse
import logging
import sys


def verbose_parent() -> argparse.ArgumentParser:
    """``-v`` for a subcommand's parser (``parents=[...]``): ``prog -v cmd`` and ``prog cmd -v`` alike."""
    p = argparse.ArgumentParser(add_help=False)
    p.add_argument("-v", "--verbose", action="store_true", default=argparse.SUPPRESS, help="debug logging to stderr")
    return p


def setup_logging(verbose: bool, level: int = logging.WARNING) -> None:
    """Diagnostics to stderr through ``logging``; the noisy libraries stay at WARNING."""
    logging.basicConfig(
        level=logging.DEBUG if verbose else level, format="%(name)s: %(levelname)s: %(message)s", stream=sys.stderr
    )
    for noisy in ("numba", "matplotlib", "PIL"):
        logging.getLogger(noisy).setLevel(logging.WARNING)
