"""Counter-based random numbers for the compiled loop: a hash of (run key, instant, stream).

Every random draw inside the loop (packet loss, delay jitter, edge drop-outs, sensor noise) is a
pure function of four integers: the run's 64-bit ``key`` (drawn once from the scenario's
``numpy.random.Generator`` when the setup is built, ``docs/scenarios.md`` "Randomness"), the
control instant ``c`` (0, 1, 2, … at t = c × ``control_period_s``), a ``channel`` (what is
drawn: :data:`LOSS`, :data:`DELAY`, …) and an ``index`` within it (an edge, or an agent's state
component). Nothing is carried from one draw to the next, so a run is reproducible bit for bit,
and its numbers do not depend on where the loop returns to Python, on threads or on which other
features are on; no global random state (numba's ``np.random``) is touched.

The hash is SplitMix64's finalizer (Steele, Lea and Flood 2014, the seeding generator of
``java.util.SplittableRandom``), applied in a chain ``mix(key ^ mix(c ^ mix(stream)))`` with
``stream = channel · 2^40 + index``, so that neighbouring counters give unrelated outputs.
Uniforms take the top 53 bits; normals come from two uniforms by the Box-Muller transform.
"""

from __future__ import annotations

import math

import numpy as np
from numba.extending import overload

from ._jit import jit_inline

__all__ = ["DELAY", "DROPOUT", "GILBERT", "LOSS", "NOISE", "mix", "normal", "uniform"]

LOSS, GILBERT, DELAY, DROPOUT, NOISE = 1, 2, 3, 4, 5
"""Channels: Bernoulli loss, Gilbert-Elliott state, delay jitter, edge drop-out, sensor noise."""

_MASK = 0xFFFF_FFFF_FFFF_FFFF
_M1, _M2 = 0xBF58476D1CE4E5B9, 0x94D049BB133111EB
_TWO53 = 1.0 / 9007199254740992.0  # 2^-53


def _mul(a, b):
    """a · b mod 2^64 of two unsigned 64-bit integers (pure Python: exact, no overflow
    warning; compiled: the machine's wrapping multiply)."""
    return np.uint64((int(a) * int(b)) & _MASK)


@overload(_mul)
def _mul_compiled(a, b):
    return lambda a, b: a * b


@jit_inline
def mix(z):
    """SplitMix64's finalizer of an unsigned 64-bit integer (a bijection of 2^64)."""
    z = np.uint64(z)
    z = z ^ (z >> np.uint64(30))
    z = _mul(z, np.uint64(_M1))
    z = z ^ (z >> np.uint64(27))
    z = _mul(z, np.uint64(_M2))
    return z ^ (z >> np.uint64(31))


@jit_inline
def _bits(key, c, channel, index):
    stream = np.uint64(channel) * np.uint64(1 << 40) + np.uint64(index)
    return mix(np.uint64(key) ^ mix(np.uint64(c) ^ mix(stream)))


@jit_inline
def uniform(key, c, channel, index):
    """A uniform number in [0, 1) for (run key, control instant, channel, index)."""
    return float(_bits(key, c, channel, index) >> np.uint64(11)) * _TWO53


@jit_inline
def normal(key, c, channel, index):
    """A standard normal number for (run key, control instant, channel, index): Box-Muller on
    the uniforms of indices 2·index and 2·index + 1 of the channel."""
    u1 = 1.0 - uniform(key, c, channel, 2 * index)  # in (0, 1]: the logarithm is finite
    u2 = uniform(key, c, channel, 2 * index + 1)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)
