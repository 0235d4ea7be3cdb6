"""External disturbances acting in the simulation loop: the one compiled seam.

Every external force and torque on an agent, as accelerations [m/s², rad/s²] (the units in
which the paper prints them), is evaluated in one place per RK4 stage:

1. :func:`shared_disturbances`, once per distinct stage time for all agents: the parts that
   depend on time only — the sum-of-sines gusts of eq 62 (between their switch-on and
   switch-off times, decided once per step so that the four RK4 stages agree) and the
   1-cosine discrete gusts (MIL-F-8785C), as accelerations and as a wind velocity;
2. :func:`agent_disturbance`, per agent and stage: the eq 62 gusts scaled by the agent's
   gain, the direct accelerations, plus the wind drag of eq 64 with the wind at that agent
   (its turbulence stream plus the discrete gusts' wind).

A new disturbance is one compiled function called from one of these two (compiled without
reference counting, ``_jit.jit_borrowing``: it must not allocate nor return an array), one
field in the :class:`Disturbances` bundle, and its scenario fields (``docs/extending.md``).
The turbulence itself (Dryden, MIL-F-8785C) is generated ahead of the run as a wind series by
:mod:`quadswarm.wind` and interpolated here.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from . import elementary
from ._jit import jit_borrowing, jit_inline
from .trajectory import SumOfSines
from .vehicle import VEL

__all__ = [
    "DiscreteGusts",
    "Disturbances",
    "Gusts",
    "Wind",
    "agent_disturbance",
    "no_gusts",
    "one_minus_cosine",
    "paper_gusts",
    "quadratic_drag",
    "SHARED_WIDTH",
    "gust_accelerations",
    "gust_scratch_size",
    "shared_disturbances",
    "wind_at",
]


class Gusts(NamedTuple):
    """Sum-of-sines gust accelerations (eq 62), six axes x, y, z [m/s²], φ, θ, ψ [rad/s²]."""

    base: np.ndarray
    """(6, 2) offset and rate of each axis (:class:`~quadswarm.trajectory.SumOfSines`)."""
    terms: np.ndarray
    """(6, K, 3) sine terms (amplitude, ω [rad/s], phase [rad])."""
    on_s: float
    """Switch-on time [s]: acting from the first step that starts at or after it."""
    off_s: float
    """Switch-off time [s] (+inf: never): acting up to the last step that starts before it."""
    gain: np.ndarray
    """(N, 6) per-agent factor on each axis (ones: accelerations; 1/m, 1/J: the paper's values
    read as forces and torques)."""


class DiscreteGusts(NamedTuple):
    """1-cosine discrete gusts (MIL-F-8785C): ``(1 − cos(2π (t − t_on)/T)) / 2`` times the
    peak, between t_on and t_on + T, zero elsewhere (continuous with its slope)."""

    on_s: np.ndarray
    """(G,) start times t_on [s]."""
    length_s: np.ndarray
    """(G,) durations T [s] (the peak is at t_on + T/2)."""
    wind_mps: np.ndarray
    """(G, 3) peak wind velocity [m/s] (acts through the drag of eq 64, the standard's sense)."""
    accel: np.ndarray
    """(G, 6) peak acceleration [m/s², rad/s²] added directly to the agents' dynamics."""


class Wind(NamedTuple):
    """Wind series and its drag (eq 64)."""

    series: np.ndarray
    """(n_w, n_streams, 3) total wind [m/s] sampled every ``dt_s`` (mean + turbulence)."""
    dt_s: float
    """Sample period of the series [s]."""
    stream: np.ndarray
    """(N,) the series stream each agent flies in."""
    drag_per_m: np.ndarray
    """(3,) K_d of eq 64 per axis [1/m]."""


class Disturbances(NamedTuple):
    """Everything external that acts on the agents in one run."""

    gusts: Gusts
    discrete: DiscreteGusts
    wind: Wind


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


def no_discrete_gusts() -> DiscreteGusts:
    """An empty set of discrete gusts."""
    return DiscreteGusts(np.zeros(0), np.ones(0), np.zeros((0, 3)), np.zeros((0, 6)))


@jit_inline
def one_minus_cosine(t, on, length):
    """The 1-cosine gust profile (MIL-F-8785C discrete gust) in [0, 1] at time ``t`` [s]:
    ``(1 − cos(2π (t − on) / length)) / 2`` for on ≤ t ≤ on + length, else 0."""
    s = (t - on) / length
    if s <= 0.0 or s >= 1.0:
        return 0.0
    return 0.5 * (1.0 - math.cos(2.0 * math.pi * s))


SHARED_WIDTH = 15
"""Width of the shared (time-only) disturbance vector: eq 62 gusts (6), direct accelerations
(6), wind (3)."""


@jit_inline
def gust_accelerations(gusts, t, sines, out):
    """The eq 62 gust accelerations at ``t`` into ``out`` (n_axes,): the value of the sum of
    sines (:func:`~quadswarm.trajectory.sum_of_sines`, the same terms and summation order),
    the sines of its nonzero terms taken first in one loop (``sines``, scratch of at least
    n_axes × n_terms; :func:`quadswarm.elementary.sin`, vectorized when compiled)."""
    terms = gusts.terms
    m = 0
    for a in range(terms.shape[0]):
        for k in range(terms.shape[1]):
            if terms[a, k, 0] != 0.0:  # zero padding has no sine
                sines[m] = terms[a, k, 1] * t + terms[a, k, 2]
                m += 1
    for j in range(m):  # one contiguous array: LLVM vectorizes this loop
        sines[j] = elementary.sin(sines[j])
    j = 0
    for a in range(terms.shape[0]):
        p = gusts.base[a, 0] + gusts.base[a, 1] * t
        for k in range(terms.shape[1]):
            amp = terms[a, k, 0]
            if amp != 0.0:
                p += amp * sines[j]
                j += 1
        out[a] = p


@jit_borrowing
def shared_disturbances(t, gusts_active, gusts, discrete, sines, out):
    """The time-only disturbances at ``t``, the same for every agent, into ``out``
    (:data:`SHARED_WIDTH`,): ``[0:6]`` the gust accelerations of eq 62 (``gusts``, when
    ``gusts_active``; scaled per agent by the gust gain), ``[6:12]`` the discrete gusts'
    accelerations, ``[12:15]`` the discrete gusts' wind [m/s] (``discrete``). ``sines`` is
    scratch of :func:`gust_scratch_size` floats. It takes the two bundles it reads, not the
    run's :class:`Disturbances` (numba passes each array as 7 to 11 machine arguments)."""
    for k in range(SHARED_WIDTH):
        out[k] = 0.0
    if gusts_active:
        gust_accelerations(gusts, t, sines, out[:6])
    d = discrete
    for j in range(d.on_s.shape[0]):
        f = one_minus_cosine(t, d.on_s[j], d.length_s[j])
        if f != 0.0:
            for k in range(6):
                out[6 + k] += f * d.accel[j, k]
            for a in range(3):
                out[12 + a] += f * d.wind_mps[j, a]


@jit_inline
def gust_scratch_size(dist):
    """Floats of scratch :func:`shared_disturbances` needs: one per gust term slot."""
    return dist.gusts.terms.shape[0] * dist.gusts.terms.shape[1]


@jit_inline
def agent_disturbance(t, i, xi, dist, shared, wind_out, out):
    """External accelerations (6,) on agent ``i`` with state ``xi`` at time ``t``: the eq 62
    gusts scaled by the agent's gust gain, the direct accelerations, and the wind drag of
    eq 64 with the total wind at the agent (written to ``wind_out`` (3,)); ``shared`` is the
    time-only part (:func:`shared_disturbances`)."""
    gain = dist.gusts.gain
    for k in range(6):
        out[k] = shared[k] * gain[i, k] + shared[6 + k]
    w = dist.wind
    wind_at(w.series, w.dt_s, t, w.stream[i], wind_out)
    for a in range(3):
        wind_out[a] += shared[12 + a]
    quadratic_drag(xi[VEL : VEL + 3], wind_out, w.drag_per_m, out)


@jit_inline
def gusts_active(dist, t_step):
    """Whether the eq 62 gusts act over the step starting at ``t_step`` [s]."""
    return dist.gusts.on_s <= t_step < dist.gusts.off_s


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
