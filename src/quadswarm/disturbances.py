"""External disturbances acting in the simulation loop: gusts (eq 62) and wind drag (eq 64).

The turbulence itself (Dryden, MIL-F-8785C) is generated ahead of the run as a wind time series
by :mod:`quadswarm.wind`; this module evaluates, inside the loop, what the wind and the gusts do
to each agent. All disturbances are returned as accelerations [m/s², rad/s²], the units in
which the paper prints them.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import jit_inline
from .trajectory import SumOfSines, sum_of_sines

__all__ = ["no_gusts", "paper_gusts", "quadratic_drag", "wind_at"]


def paper_gusts() -> SumOfSines:
    """Scenario-1 gusts of eq 62, six axes (x, y, z [m/s²]; φ, θ, ψ [rad/s²]).

    dx = −1.6 sin 0.1t + 0.8 sin 0.44t + 0.16 sin 1.75t + 0.112 sin 0.28t,
    dy = sin 0.4t + cos 0.7t, dz = 0.8 cos 0.7t, dφ = dθ = dψ = 0.02 cos 0.7t.
    The expressions use the absolute time t; the switch-on instant is separate.
    """
    c = math.pi / 2  # cos(x) = sin(x + π/2)
    att = {"terms": [(0.02, 0.7, c)]}
    return SumOfSines.from_axes([
        {"terms": [(-1.6, 0.1, 0.0), (0.8, 0.44, 0.0), (0.16, 1.75, 0.0), (0.112, 0.28, 0.0)]},
        {"terms": [(1.0, 0.4, 0.0), (1.0, 0.7, c)]},
        {"terms": [(0.8, 0.7, c)]},
        att, att, att,
    ])


def no_gusts() -> SumOfSines:
    """Six zero axes."""
    return SumOfSines(np.zeros((6, 2)), np.zeros((6, 1, 3)))


@jit_inline
def gust_at(base, terms, active, t, scratch, out):
    """Gust accelerations (6,) at time ``t``, or zero when not ``active`` (eq 62 switched on:
    the loop decides once per step, so all RK4 stages of a step agree)."""
    if not active:
        for k in range(6):
            out[k] = 0.0
        return
    sum_of_sines(base, terms, t, scratch)
    for k in range(6):
        out[k] = scratch[0, k]


@jit_inline
def wind_at(wind, wind_dt, t, stream, out):
    """Total wind [m/s] of ``stream`` at time ``t``: linear interpolation of the series
    ``wind`` (n_samples, n_streams, 3) sampled every ``wind_dt`` seconds; held after its end."""
    n = wind.shape[0]
    pos = t / wind_dt
    k = int(math.floor(pos))
    if k >= n - 1:
        for a in range(3):
            out[a] = wind[n - 1, stream, a]
        return
    if k < 0:
        k = 0
    w = pos - k
    for a in range(3):
        out[a] = (1.0 - w) * wind[k, stream, a] + w * wind[k + 1, stream, a]


@jit_inline
def quadratic_drag(velocity, wind, kd, out):
    """Wind drag of eq 64 as accelerations [m/s²]: d = −K_d (ξ̇ − W)|ξ̇ − W| per axis.

    ``kd`` (3,) in 1/m; adds into ``out[0:3]``.
    """
    for a in range(3):
        rel = velocity[a] - wind[a]
        out[a] -= kd[a] * rel * abs(rel)
