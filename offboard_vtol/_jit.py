"""numba set-up shared by every compiled kernel of offboard_vtol and sim_bridge.

numba's on-disk cache checks only the source file of the cached function, so
a kernel that calls a changed function in another file would load stale
machine code. We key the cache directory by a hash of every source file of
both packages instead: any edit gives a fresh cache.
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numba

_ROOT = Path(__file__).resolve().parent.parent


def _source_hash() -> str:
    h = hashlib.sha1(numba.__version__.encode())
    for pkg in ("offboard_vtol", "sim_bridge"):
        d = _ROOT / pkg
        if d.is_dir():
            for f in sorted(d.rglob("*.py")):
                h.update(f.relative_to(_ROOT).as_posix().encode())
                h.update(f.read_bytes())
    return h.hexdigest()[:16]


def _cache_dir() -> str:
    base = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME", os.path.expanduser("~/.cache")), "offboard-vtol", "numba")
    return os.path.join(base, _source_hash())


numba.config.CACHE_DIR = _cache_dir()

JIT = dict(cache=True, fastmath=False, nogil=True)
