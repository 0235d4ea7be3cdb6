"""One place that decides how the numerical core is compiled.

Every hot function is a plain Python function on float arrays decorated with :func:`jit`.
With ``NUMBA_DISABLE_JIT=1`` in the environment the very same functions run as pure Python
(the debugging path); otherwise numba compiles them once and caches the machine code on disk,
so a second process does not compile again.

numba's cache of a function is invalidated only when *its own* source file changes, not when a
function it calls (in another module) does. The cache therefore lives in a directory keyed by a
hash of every compiled module of the package: any change to the numerical core gets a fresh
cache. The directory is ``$QUADSWARM_CACHE_DIR`` or ``$XDG_CACHE_HOME/quadswarm`` (default
``~/.cache/quadswarm``), with one ``numba-<hash>`` folder per version of the core.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numba

_PACKAGE = Path(__file__).resolve().parent


def _core_hash() -> str:
    digest = hashlib.sha256(numba.__version__.encode())
    for path in sorted(_PACKAGE.rglob("*.py")):
        text = path.read_bytes()
        if b"@jit" in text:
            digest.update(path.relative_to(_PACKAGE).as_posix().encode() + text)
    return digest.hexdigest()[:16]


def cache_dir() -> Path:
    """Directory of the on-disk compilation cache for the current core."""
    base = os.environ.get("QUADSWARM_CACHE_DIR") or Path(
        os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "quadswarm"
    return Path(base) / f"numba-{_core_hash()}"


numba.config.CACHE_DIR = str(cache_dir())


def jit(fn):
    """Compile ``fn`` with numba in nopython mode, cached on disk.

    ``error_model="numpy"`` makes a division by zero give inf/NaN instead of raising, so a
    diverging simulation is detected by the loop's own checks and reported with its time.
    """
    return numba.njit(cache=True, error_model="numpy", nogil=True)(fn)


def jit_inline(fn):
    """Like :func:`jit`, inlined into its callers by numba (small hot helpers)."""
    return numba.njit(cache=True, error_model="numpy", nogil=True, inline="always")(fn)


def jit_parallel(fn):
    """Like :func:`jit`, with ``numba.prange`` loops run on all cores."""
    return numba.njit(cache=True, error_model="numpy", nogil=True, parallel=True)(fn)
