"""The lane layout: the plant of many agents stored field by lane (structure of arrays).

In the row layout of the loop (``x`` (N, 12), one agent's state a row) the plant's arithmetic
for one agent is a short, scalar chain; only the sines and cosines of all agents' angles are
one vectorized loop per RK4 stage (:func:`attitude_trig`). In the lane layout (``xs``
(12, L), one state component a row, one lane an agent) the same arithmetic,
:func:`quadswarm.vehicle.rigid_body_accelerations`, is a loop over lanes with contiguous loads
and stores and no call in its body: with the vectorizable :func:`quadswarm.elementary.sincos`
LLVM turns it into packed AVX2/AVX-512 code, four or eight agents per instruction.

What is in lanes and what is not (yet): the plant's derivative (eq 11), the external
disturbances (:func:`disturbance_lanes`: the wind at every agent gathered by its stream first,
then the gusts scaled per agent and the drag of eq 64 in one vectorized loop) and RK4's stage
sums are lane loops; the mixer, the controllers and the network are agent by agent, in the
row layout. Lanes span the agents of one run, or of a pack of runs flown side by side
(:mod:`quadswarm.packing`). The option ``state_layout: lanes`` of a scenario selects it
(:mod:`quadswarm.config`); ``rows``, the default, is the reference it is measured and tested
against (``bench/lanes.py``, ``bench/lane_remainder.py``, ``tests/test_lanes.py``).

Results: the same equations in the same order of operations, with the same sin and cos
(:mod:`quadswarm.elementary`, within 2 units in the last place of libm's): the two layouts
flew paper-s1 and paper-s2 alike, bit for bit over their 100 s; with fused multiply-adds
(:mod:`quadswarm._jit`, which LLVM finds in one layout's code and not always in the other's)
their positions differ by at most 8.9e-16 m over those runs (tested within 1e-9 m). Against
libm's sin and cos (the row layout before :func:`attitude_trig`, or ``QUADSWARM_LIBM=1``)
positions move by at most 4.4e-16 m over those runs.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ._jit import jit_borrowing, jit_inline, python
from .disturbances import (
    agent_accelerations,
    sampled_wind,
    tabulated_streams,
    tabulated_wind,
    wind_interval,
)
from .elementary import sincos
from .vehicle import ATT, BODY_FIELDS, POS, RATE, VEL, body_constants, rigid_body_accelerations

__all__ = ["LaneWork", "Lanes", "RowTrig", "Rows", "attitude_trig", "disturbance_lanes",
           "from_lanes", "inputs_to_lanes", "kinematics", "lane_derivative", "lane_work",
           "plant_lanes", "row_trig", "swarm_derivative_lanes", "to_lanes", "wind_lanes_at"]


class Rows(NamedTuple):
    """The row layout: one agent's state a row of ``x`` (N, 12); the reference."""


class Lanes(NamedTuple):
    """The lane layout of this module: one state component a row, one agent a lane."""


LAYOUTS = {"rows": Rows, "lanes": Lanes}
"""The layout types by their name in a scenario (``state_layout``)."""


class LaneWork(NamedTuple):
    """Scratch of the lane kernel for one run of N agents (made once per run)."""

    x: np.ndarray
    """(12, N) the state in lanes."""
    xt: np.ndarray
    """(12, N) an RK4 stage's state."""
    k: np.ndarray
    """(4, 12, N) the stage derivatives."""
    inputs: np.ndarray
    """(5, N) the held inputs (:func:`inputs_to_lanes`)."""
    accel: np.ndarray
    """(6, N) external accelerations of each agent at the stage time."""
    body: np.ndarray
    """(BODY_FIELDS, N) :func:`quadswarm.vehicle.body_constants` of each agent, in lanes."""
    wind: np.ndarray
    """(3, N) the total wind [m/s] at each agent at the stage time."""


class RowTrig(NamedTuple):
    """The row layout's scratch (:func:`row_trig`): the agents' angles and their sines and
    cosines, (3 N,) each, agent by agent (φ, θ, ψ)."""

    angle: np.ndarray
    sin: np.ndarray
    cos: np.ndarray


def row_trig(n: int) -> RowTrig:
    """A :class:`RowTrig` for ``n`` agents (made in Python and passed in)."""
    return RowTrig(np.zeros(3 * n), np.zeros(3 * n), np.zeros(3 * n))


@jit_inline
def attitude_trig(x, trig):
    """sin and cos of the three angles of every agent of the row state ``x`` (N, 12) into
    ``trig`` (:class:`RowTrig`): the angles copied into one array, then one loop over them
    that LLVM vectorizes (:func:`quadswarm.elementary.sincos`)."""
    angle, sin, cos = trig
    n = x.shape[0]
    for i in range(n):
        for a in range(3):
            angle[3 * i + a] = x[i, ATT + a]
    for j in range(3 * n):
        sin[j], cos[j] = sincos(angle[j])


def lane_work(params: np.ndarray) -> LaneWork:
    """The :class:`LaneWork` of a run whose agents have the :data:`~quadswarm.vehicle.PLANT`
    records ``params`` (N,) (made in Python and passed in)."""
    n = params.shape[0]
    records = np.asarray(params).view(np.recarray)  # each a numpy.record, fields by name
    body = np.empty((BODY_FIELDS, n))
    for i in range(n):
        c = python(body_constants)(records[i])
        for f in range(BODY_FIELDS):
            body[f, i] = c[f]
    return LaneWork(np.empty((12, n)), np.empty((12, n)), np.empty((4, 12, n)),
                    np.empty((5, n)), np.empty((6, n)), body, np.empty((3, n)))


@jit_inline
def to_lanes(x, xs):
    """xs (12, N) = x (N, 12) transposed."""
    for j in range(x.shape[1]):
        for i in range(x.shape[0]):
            xs[j, i] = x[i, j]


@jit_inline
def from_lanes(xs, x):
    """x (N, 12) = xs (12, N) transposed."""
    for i in range(x.shape[0]):
        for j in range(x.shape[1]):
            x[i, j] = xs[j, i]


@jit_borrowing
def plant_lanes(xs, inputs, accel, body, out):
    """Eq 11 for every lane: ``out`` (12, N) = d/dt of ``xs`` (12, N) with the held
    ``inputs`` (5, N) (thrust [N], three torques [N m], residual rotor speed [rad/s]), the
    external accelerations ``accel`` (6, N) and ``body`` (BODY_FIELDS, N)
    (:func:`lane_derivative` in one loop that LLVM vectorizes, then :func:`kinematics`)."""
    for i in range(xs.shape[1]):
        lane_derivative(i, xs, inputs, body, (accel[0, i], accel[1, i], accel[2, i],
                                               accel[3, i], accel[4, i], accel[5, i]), out)
    kinematics(xs, out)


@jit_inline
def lane_derivative(i, xs, inputs, body, d, out):
    """The accelerations of eq 11 of lane ``i``
    (:func:`quadswarm.vehicle.rigid_body_accelerations`, with the vectorizable
    :func:`quadswarm.elementary.sincos`) into its rows ``VEL`` and ``RATE`` of ``out``; ``d``
    the external accelerations (6 floats)."""
    sf, cf = sincos(xs[ATT, i])
    st, ct = sincos(xs[ATT + 1, i])
    sp, cp = sincos(xs[ATT + 2, i])
    a = rigid_body_accelerations(
        (sf, cf, st, ct, sp, cp), (xs[VEL, i], xs[VEL + 1, i], xs[VEL + 2, i]),
        (xs[RATE, i], xs[RATE + 1, i], xs[RATE + 2, i]),
        (inputs[0, i], inputs[1, i], inputs[2, i], inputs[3, i]), inputs[4, i],
        (body[0, i], body[1, i], body[2, i], body[3, i], body[4, i], body[5, i], body[6, i],
         body[7, i], body[8, i], body[9, i], body[10, i], body[11, i], body[12, i]), d)
    out[VEL, i], out[VEL + 1, i], out[VEL + 2, i] = a[0], a[1], a[2]
    out[RATE, i], out[RATE + 1, i], out[RATE + 2, i] = a[3], a[4], a[5]


@jit_inline
def kinematics(xs, out):
    """The kinematic rows of eq 11, ξ̇ = ν and d/dt η = η̇, of every lane into ``out``: a loop
    of their own (in the loop of the accelerations they double the stores that LLVM checks
    for overlap, and it stops vectorizing)."""
    for j in range(3):
        for i in range(xs.shape[1]):
            out[POS + j, i] = xs[VEL + j, i]
            out[ATT + j, i] = xs[RATE + j, i]


@jit_inline
def inputs_to_lanes(u, omega_r, out):
    """The held inputs in lanes: ``out`` (5, N) = thrust and torques of ``u`` (N, 4), then the
    residual rotor speeds ``omega_r`` (N,)."""
    for i in range(u.shape[0]):
        for c in range(4):
            out[c, i] = u[i, c]
        out[4, i] = omega_r[i]


@jit_inline
def wind_lanes_at(t, wind, shared, out):
    """The total wind [m/s] at every agent at time ``t`` into ``out`` (3, N)
    (:func:`quadswarm.disturbances.agent_wind_at`). Its own loop: its loads are indexed by
    each agent's stream, which LLVM cannot bound against the stores of a loop that it would
    vectorize. Which wind (tabulated or sampled per agent,
    :func:`~quadswarm.disturbances.tabulated_streams`) and where ``t`` falls in the series
    depend on ``t`` alone, so they are chosen once."""
    if tabulated_streams(wind) > 0:
        for i in range(out.shape[1]):
            out[0, i], out[1, i], out[2, i] = tabulated_wind(i, wind, shared)
    else:
        sample = wind_interval(wind.series.shape[0], wind.dt_s, t)
        for i in range(out.shape[1]):
            out[0, i], out[1, i], out[2, i] = sampled_wind(sample, i, wind, shared)


@jit_inline
def disturbance_lanes(t, xs, dist, shared, wind_lanes, accel):
    """The external accelerations of every lane into ``accel`` (6, N):
    :func:`quadswarm.disturbances.agent_accelerations` of each agent, with its velocity from
    the lane state ``xs`` (12, N) and its wind (:func:`wind_lanes_at`, into ``wind_lanes``
    (3, N)), in a loop that LLVM vectorizes. Written into the loop of :func:`plant_lanes`,
    that loop was no longer vectorized (LLVM's remark gives no reason), and the RK4 step
    took twice as long."""
    wind_lanes_at(t, dist.wind, shared, wind_lanes)
    for i in range(xs.shape[1]):
        a = agent_accelerations(i, (xs[VEL, i], xs[VEL + 1, i], xs[VEL + 2, i]),
                                (wind_lanes[0, i], wind_lanes[1, i], wind_lanes[2, i]), dist,
                                shared)
        accel[0, i], accel[1, i], accel[2, i] = a[0], a[1], a[2]
        accel[3, i], accel[4, i], accel[5, i] = a[3], a[4], a[5]


@jit_inline
def swarm_derivative_lanes(t, xs, dist, shared, w, dx):
    """:func:`quadswarm.simulator.swarm_derivative` in lanes: d/dt of ``xs`` (12, N) into
    ``dx`` (12, N) at time ``t`` with the inputs ``w.inputs``: the disturbances
    (:func:`disturbance_lanes`), then the plant (:func:`plant_lanes`), each a loop over
    lanes."""
    disturbance_lanes(t, xs, dist, shared, w.wind, w.accel)
    plant_lanes(xs, w.inputs, w.accel, w.body, dx)
