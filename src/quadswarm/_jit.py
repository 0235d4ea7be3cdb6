"""One place that decides how the numerical core is compiled.

Every hot function is a plain Python function on float arrays decorated with :func:`jit`.
With ``NUMBA_DISABLE_JIT=1`` in the environment the very same functions run as pure Python
(the debugging path); otherwise numba compiles them once and caches the machine code on disk
(``__pycache__``), so a second process does not compile again.
"""

from __future__ import annotations

import numba


def jit(fn):
    """Compile ``fn`` with numba in nopython mode, cached on disk.

    ``error_model="numpy"`` makes a division by zero give inf/NaN instead of raising, so a
    diverging simulation is detected by the loop's own checks and reported with its time.
    """
    return numba.njit(cache=True, error_model="numpy", nogil=True)(fn)


def jit_parallel(fn):
    """Like :func:`jit`, with ``numba.prange`` loops run on all cores."""
    return numba.njit(cache=True, error_model="numpy", nogil=True, parallel=True)(fn)
