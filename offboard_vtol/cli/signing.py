"""The signing options every MAVLink command line shares (``offboard-vtol fly``, ``vtol-sim serve``)."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path

from ..link.signing import UNSIGNED_CHOICES, Signing, SigningKeyError, TimestampStore, load_key

__all__ = ["add_signing_arguments", "signing_factory", "SigningKeyError"]


def add_signing_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("MAVLink 2 signing")
    g.add_argument(
        "--signing-key",
        metavar="FILE",
        help="sign every frame sent and drop every frame without a good signature; FILE holds the 32-byte "
        "secret as 64 hex digits, or a passphrase (SHA-256, as MAVProxy and QGroundControl hash it)",
    )
    g.add_argument(
        "--signing-state",
        metavar="FILE",
        help="where the signing timestamps are kept across restarts (default: next to the key, "
        "KEY.<role>-timestamps.json)",
    )
    g.add_argument(
        "--accept-unsigned",
        action="append",
        choices=sorted(UNSIGNED_CHOICES),
        default=[],
        metavar="MSG",
        help=f"let this message through unsigned (repeatable; {', '.join(sorted(UNSIGNED_CHOICES))}); "
        "every other unsigned frame is dropped and counted",
    )


def signing_factory(args, role: str) -> Callable[[int, dict], Signing] | None:
    """``make(link_id, counters) -> Signing`` for the key given on the command line, or None (no key).
    Raises :class:`SigningKeyError` (one line naming the file) for a key that cannot be used."""
    if not getattr(args, "signing_key", None):
        if getattr(args, "accept_unsigned", None) or getattr(args, "signing_state", None):
            raise SigningKeyError("--accept-unsigned and --signing-state need --signing-key")
        return None
    key = load_key(args.signing_key)
    state = Path(args.signing_state) if args.signing_state else Path(f"{args.signing_key}.{role}-timestamps.json")
    allowed = [UNSIGNED_CHOICES[n] for n in args.accept_unsigned]

    def make(link_id: int, counters: dict) -> Signing:
        path = state if link_id == 0 else state.with_name(f"{state.stem}.link{link_id}{state.suffix}")
        return Signing(key, link_id, TimestampStore(path), allowed, counters=counters)

    return make
