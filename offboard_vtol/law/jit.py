"""numba set-up shared by every compiled kernel of offboard_vtol and sim_bridge.

numba's on-disk cache checks only the source file of the cached function, so a
kernel that calls a changed kernel in another file would load stale machine
code. The cache directory is therefore keyed by a hash of every source file
that defines a kernel (a file containing ``@njit``) in both packages: editing
one of them gives a fresh cache, editing anything else (the daemon, the
command lines, the logs) reuses the compiled kernels.

Debugging: ``NUMBA_DISABLE_JIT=1`` runs every kernel as plain Python (slow, but
breakpoints and tracebacks work); ``NUMBA_CACHE_DIR`` moves the cache.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import TypedDict

import numba

__all__ = ["JIT", "kernel_sources", "cache_dir"]

_ROOT = Path(__file__).resolve().parents[2]
_PACKAGES = ("offboard_vtol", "sim_bridge")


def kernel_sources() -> list[Path]:
    """The source files that define compiled kernels, in a stable order."""
    out: list[Path] = []
    for pkg in _PACKAGES:
        d = _ROOT / pkg
        if d.is_dir():
            out.extend(f for f in sorted(d.rglob("*.py")) if b"@njit" in f.read_bytes())
    return out


def _source_hash() -> str:
    h = hashlib.sha1(numba.__version__.encode())
    for f in kernel_sources():
        h.update(f.relative_to(_ROOT).as_posix().encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def cache_dir() -> str:
    """``$NUMBA_CACHE_DIR`` or ``~/.cache/offboard-vtol/numba``, then the source hash."""
    base = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME", os.path.expanduser("~/.cache")), "offboard-vtol", "numba"
    )
    return os.path.join(base, _source_hash())


numba.config.CACHE_DIR = cache_dir()  # type: ignore[attr-defined]


class _JitOptions(TypedDict):
    cache: bool
    fastmath: bool
    nogil: bool


JIT: _JitOptions = {"cache": True, "fastmath": False, "nogil": True}
"""Options of every ``@njit``: cached on disk, IEEE arithmetic (bit-for-bit runs), GIL released."""
