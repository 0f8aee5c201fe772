"""Upper bounds on what a configuration or a command line may ask for, checked before anything
is allocated, and the argparse types that check command-line numbers against them."""

from __future__ import annotations

import argparse
import math

__all__ = [
    "MAX_DURATION_S",
    "MAX_RATE_HZ",
    "MAX_ROTORS",
    "MIN_ROTORS",
    "MAX_INSTANCE",
    "MAX_TIMEOUT_S",
    "MAX_BUSY_POLL_US",
    "ranged",
]

MAX_DURATION_S = 3600.0  # s, a scenario, a flight or a simulation
MAX_RATE_HZ = 10_000.0  # Hz, physics, controller, telemetry
MIN_ROTORS, MAX_ROTORS = 4, 12  # the allocation needs rank 4; PX4 allocates at most 12 rotors
MAX_INSTANCE = 254  # sysid 1 + N <= 255
MAX_TIMEOUT_S = 3600.0  # s
MAX_BUSY_POLL_US = 100_000  # us: --busy-poll-us, the longest spin before a blocking wait


def ranged(kind=float, lo=None, hi=None, *, lo_open: bool = False, hi_open: bool = False):
    """An argparse ``type``: parse with ``kind`` and require ``lo <(=) value <(=) hi``; the error
    names the range, so argparse prints one line and exits 2."""

    def parse(text: str):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {'an integer' if kind is int else 'a number'}") from None
        if isinstance(v, float) and not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"{text!r} is not finite")
        low_bad = lo is not None and (v <= lo if lo_open else v < lo)
        high_bad = hi is not None and (v >= hi if hi_open else v > hi)
        if low_bad or high_bad:
            left = "-inf" if lo is None else f"{lo:g}"
            right = "inf" if hi is None else f"{hi:g}"
            interval = f"{'(' if lo_open or lo is None else '['}{left}, {right}{')' if hi_open or hi is None else ']'}"
            raise argparse.ArgumentTypeError(f"{text} is outside {interval}")
        return v

    parse.__name__ = kind.__name__  # argparse names the type in its messages
    return parse
