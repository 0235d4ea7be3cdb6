"""External disturbances acting in the simulation loop: the one compiled seam.

Every external force and torque on an agent, as accelerations [m/s², rad/s²] (the units in
which the paper prints them), is evaluated in one place per RK4 stage:

1. :func:`shared_disturbances`, the same for all agents and tabulated ahead for a block of
   plant steps at their distinct stage times: the parts that depend on time only — the
   sum-of-sines gusts of eq 62 (between their switch-on and switch-off times, decided once per
   step so that the four RK4 stages agree) and the 1-cosine discrete gusts (MIL-F-8785C), as
   accelerations and as a wind velocity, and the wind of the series' streams where several
   agents share each (:func:`tabulated_streams`);
2. :func:`agent_accelerations`, per agent and stage: the eq 62 gusts scaled by the agent's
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

from ._jit import jit_borrowing, jit_inline, python
from .trajectory import SumOfSines, sum_of_sines, sum_of_sines_work
from .vehicle import VEL

__all__ = [
    "BLOCK_STEPS",
    "SHARED_WIDTH",
    "TIME_ONLY_WIDTH",
    "DiscreteGusts",
    "Disturbances",
    "Gusts",
    "SharedBlock",
    "Wind",
    "agent_accelerations",
    "agent_disturbance",
    "agent_wind",
    "agent_wind_at",
    "discrete_gusts_at",
    "drag",
    "interpolated",
    "no_gusts",
    "one_minus_cosine",
    "paper_gusts",
    "sampled_wind",
    "shared_block",
    "shared_disturbances",
    "tabulated_streams",
    "tabulated_wind",
    "wind_at",
    "wind_interval",
    "wind_sample",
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


TIME_ONLY_WIDTH = 15
"""Width of the time-only part of a row of the shared table: eq 62 gusts (6), direct
accelerations (6), the discrete gusts' wind (3). The winds of the tabulated streams follow
(:func:`tabulated_streams`), stream s at ``[15 + 3 s : 18 + 3 s]``."""
SHARED_WIDTH = TIME_ONLY_WIDTH + 3
"""Width of a row with one wind stream tabulated (all agents in one stream)."""


@jit_inline
def tabulated_streams(wind):
    """How many streams of the wind series ``wind`` are tabulated with the time-only part
    (:func:`shared_disturbances`, read by :func:`tabulated_wind`): all where several agents share
    each stream on average (one stream for all, or the runs of a pack, :mod:`quadswarm.packing`:
    at most half as many streams as agents), none where each agent flies its own."""
    s = wind.series.shape[1]
    return s if s == 1 or 2 * s <= wind.stream.shape[0] else 0


BLOCK_STEPS = 64
"""Plant steps whose time-only disturbances the loop tabulates at once
(:func:`shared_disturbances`, :class:`SharedBlock`)."""


class SharedBlock(NamedTuple):
    """The time-only disturbances of up to :data:`BLOCK_STEPS` plant steps and their scratch
    (:func:`shared_block`; filled by :func:`shared_disturbances`)."""

    times: np.ndarray
    """(2 B + 1,) the distinct stage times [s]: step j's t_j, t_j + dt/2, t_j+1 are
    ``times[2 j]``, ``times[2 j + 1]``, ``times[2 j + 2]`` (t_j+1 is the next step's t)."""
    active: np.ndarray
    """(B,) whether the eq 62 gusts act over step j (:func:`gusts_active` at t_j)."""
    values: np.ndarray
    """(1, n_axes, 2 B + 1) scratch: the gust accelerations at every time."""
    work: np.ndarray
    """Scratch of :func:`~quadswarm.trajectory.sum_of_sines` for the gusts at every time."""
    table: np.ndarray
    """(B, 3, 15 + 3 S) step j's time-only disturbances and the wind of the S tabulated
    streams at its three stage times."""


def shared_block(dist: Disturbances) -> SharedBlock:
    """A :class:`SharedBlock` for the :class:`Disturbances` ``dist`` of a run (made in Python,
    once per run of a batch: ``simulator.loop_work``)."""
    terms = dist.gusts.terms
    n_times = 2 * BLOCK_STEPS + 1
    width = TIME_ONLY_WIDTH + 3 * python(tabulated_streams)(dist.wind)
    return SharedBlock(np.zeros(n_times), np.zeros(BLOCK_STEPS, np.bool_),
                       np.zeros((1, terms.shape[0], n_times)), sum_of_sines_work(terms, n_times),
                       np.zeros((BLOCK_STEPS, 3, width)))


@jit_inline
def discrete_gusts_at(t, discrete, out):
    """Add the 1-cosine discrete gusts at ``t`` to ``out`` (a row of the table): their
    accelerations to ``[6:12]``, their wind [m/s] to ``[12:15]``."""
    d = discrete
    for j in range(d.on_s.shape[0]):
        f = one_minus_cosine(t, d.on_s[j], d.length_s[j])
        if f != 0.0:
            for k in range(6):
                out[6 + k] += f * d.accel[j, k]
            for a in range(3):
                out[12 + a] += f * d.wind_mps[j, a]


@jit_borrowing
def shared_disturbances(count, gusts, discrete, wind, block):
    """The time-only disturbances of ``count`` plant steps, the same for every agent, into
    ``block.table[:count]`` (:class:`SharedBlock`, its ``times`` and ``active`` given): for
    step j and stage time r (t_j, t_j + dt/2, t_j+1), ``table[j, r, 0:6]`` the gust
    accelerations of eq 62 (``gusts``, where ``active[j]``, decided once per step so that the
    four RK4 stages agree; scaled per agent by the gust gain), ``[6:12]`` the discrete gusts'
    accelerations, ``[12:15]`` the discrete gusts' wind [m/s] (``discrete``), then the wind
    [m/s] of each tabulated stream s of the series at ``[15 + 3 s : 18 + 3 s]`` (``wind``,
    :func:`tabulated_streams`; with a stream per agent each agent interpolates its own,
    :func:`sampled_wind`). Tabulated ahead for a
    block of steps, so that the gusts' sines of all its stage times are one vectorized loop
    (the value of the sum of sines, :func:`~quadswarm.trajectory.sum_of_sines`). It takes the
    bundles it reads, not the run's :class:`Disturbances` (numba passes each array as 7 to 11
    machine arguments)."""
    n_times = 2 * count + 1
    table, values = block.table, block.values
    streams = tabulated_streams(wind)
    any_active = False
    for j in range(count):
        any_active = any_active or block.active[j]
    if any_active:
        sum_of_sines(gusts.base, gusts.terms, block.times[:n_times], False, block.work, values)
    for j in range(count):
        for r in range(3):
            row = table[j, r]
            for k in range(TIME_ONLY_WIDTH):
                row[k] = 0.0
            if block.active[j]:
                for a in range(6):
                    row[a] = values[0, a, 2 * j + r]
            discrete_gusts_at(block.times[2 * j + r], discrete, row)
            for w in range(streams):
                at = TIME_ONLY_WIDTH + 3 * w
                wind_at(wind.series, wind.dt_s, block.times[2 * j + r], w, row[at : at + 3])


@jit_inline
def agent_accelerations(i, v, w, dist, shared):
    """External accelerations on agent ``i`` flying at the world velocity ``v`` in the total
    wind ``w`` at it (3 floats each, m/s; :func:`agent_wind_at`), as a tuple (ẍ, ÿ, z̈
    [m/s²], φ̈, θ̈, ψ̈ [rad/s²]): the eq 62 gusts scaled by the agent's gust gain, the direct
    accelerations, and the wind drag of eq 64; ``shared`` is the time-only part
    (:func:`shared_disturbances`).

    It writes nothing, so that a loop over lanes of agents that calls it vectorizes
    (:func:`quadswarm.lanes.disturbance_lanes`); :func:`agent_disturbance` is the same for
    one agent of the row layout."""
    g, kd = dist.gusts.gain, dist.wind.drag_per_m
    return (drag(shared[0] * g[i, 0] + shared[6], v[0] - w[0], kd[0]),
            drag(shared[1] * g[i, 1] + shared[7], v[1] - w[1], kd[1]),
            drag(shared[2] * g[i, 2] + shared[8], v[2] - w[2], kd[2]),
            shared[3] * g[i, 3] + shared[9], shared[4] * g[i, 4] + shared[10],
            shared[5] * g[i, 5] + shared[11])


@jit_inline
def agent_disturbance(t, i, xi, dist, shared, out):
    """:func:`agent_accelerations` of agent ``i`` with state ``xi`` (12,) at time ``t`` into
    ``out`` (6,)."""
    w = agent_wind_at(t, i, dist.wind, shared)
    a = agent_accelerations(i, (xi[VEL], xi[VEL + 1], xi[VEL + 2]), w, dist, shared)
    out[0], out[1], out[2], out[3], out[4], out[5] = a


@jit_inline
def tabulated_wind(i, wind, shared):
    """The total wind [m/s] at agent ``i`` where the streams are tabulated
    (:func:`tabulated_streams`): its stream's wind in the shared row ``shared`` plus the
    discrete gusts' wind, a tuple of 3."""
    at = TIME_ONLY_WIDTH + 3 * wind.stream[i]
    return shared[at] + shared[12], shared[at + 1] + shared[13], shared[at + 2] + shared[14]


@jit_inline
def sampled_wind(sample, i, wind, shared):
    """The total wind [m/s] at agent ``i`` where each agent interpolates its own stream: the
    series between the samples of ``sample`` (:func:`wind_interval`) plus the discrete gusts'
    wind, a tuple of 3."""
    w = interpolated(wind.series, sample, wind.stream[i])
    return w[0] + shared[12], w[1] + shared[13], w[2] + shared[14]


@jit_inline
def agent_wind_at(t, i, wind, shared):
    """The total wind [m/s] at agent ``i`` at time ``t``, a tuple of 3
    (:func:`tabulated_wind` or :func:`sampled_wind`)."""
    if tabulated_streams(wind) > 0:
        return tabulated_wind(i, wind, shared)
    return sampled_wind(wind_interval(wind.series.shape[0], wind.dt_s, t), i, wind, shared)


@jit_inline
def agent_wind(t, i, wind, shared, out):
    """:func:`agent_wind_at` into ``out`` (3,)."""
    out[0], out[1], out[2] = agent_wind_at(t, i, wind, shared)


@jit_inline
def gusts_active(dist, t_step):
    """Whether the eq 62 gusts act over the step starting at ``t_step`` [s]."""
    return dist.gusts.on_s <= t_step < dist.gusts.off_s


@jit_inline
def wind_interval(n, wind_dt, t):
    """Where time ``t`` [s] falls in a wind series of ``n`` samples every ``wind_dt`` seconds:
    (k0, k1, w), the series at ``t`` being (1 − w) · sample k0 + w · sample k1 (linear
    interpolation; held after the end, where k0 = k1 = n − 1 and w = 0, which is the last
    sample exactly where it is finite; an infinite one gives NaN, 0 · inf, and the run
    diverges all the same)."""
    pos = t / wind_dt
    k = int(math.floor(pos))
    if k >= n - 1:
        return n - 1, n - 1, 0.0
    k = max(k, 0)
    return k, k + 1, pos - k


@jit_inline
def interpolated(series, sample, stream):
    """The wind [m/s] of ``stream`` of ``series`` (n_samples, n_streams, 3) at the point
    ``sample`` of :func:`wind_interval`, a tuple of 3."""
    k0, k1, w = sample
    return ((1.0 - w) * series[k0, stream, 0] + w * series[k1, stream, 0],
            (1.0 - w) * series[k0, stream, 1] + w * series[k1, stream, 1],
            (1.0 - w) * series[k0, stream, 2] + w * series[k1, stream, 2])


@jit_inline
def wind_sample(series, wind_dt, t, stream):
    """Total wind [m/s] of ``stream`` at time ``t``, a tuple of 3: linear interpolation of the
    series ``series`` (n_samples, n_streams, 3) sampled every ``wind_dt`` seconds; held after
    its end (:func:`wind_interval`)."""
    return interpolated(series, wind_interval(series.shape[0], wind_dt, t), stream)


@jit_inline
def wind_at(wind, wind_dt, t, stream, out):
    """:func:`wind_sample` into ``out`` (3,)."""
    out[0], out[1], out[2] = wind_sample(wind, wind_dt, t, stream)


@jit_inline
def drag(accel, rel, kd):
    """``accel`` plus the wind drag of eq 64 on one axis, −K_d r|r| [m/s²], for the velocity
    relative to the air ``rel`` = ξ̇ − W [m/s] and K_d ``kd`` [1/m]."""
    return accel - kd * rel * abs(rel)
