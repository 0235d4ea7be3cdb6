"""The closed-loop simulation: fixed-step RK4 plant, sampled-and-held controller, exit status.

The whole time loop is compiled into one function (:func:`run_range`, without reference
counting: ``_jit.jit_borrowing``; its scratch is made in Python, :func:`loop_work`): plant
(eq 11), mixer (eq 10), disturbances
(:mod:`quadswarm.disturbances`), the network, the controller and the records, with the state
stacked over agents. Its inputs are a few named, immutable bundles
(:class:`Inputs`) built once from a scenario (:mod:`quadswarm.config`); every bundle holds
arrays with a leading *run* axis, so one loop serves a single run (one run) and a batch (B
runs of one structure, :func:`simulate_batch`, slices of runs on threads of all cores: the
compiled loop releases the GIL). :func:`simulate` prepares the
bundles of a :class:`SimulationSetup`, drives the loop, and assembles the dataset of
``docs/timeseries.md``.

Timing: the plant advances with classical RK4 at ``dt_s``; the controller is evaluated every
``control_period_s`` (a multiple of ``dt_s``) and its output held in between (zero-order
hold); the record is taken every ``record_period_s`` (a multiple of ``dt_s``).

The loop returns to Python every ``chunk_s`` (about 0.1 s of wall time): an interrupt
(Ctrl-C, or SIGTERM turned into one) stops the run there, and the history computed so far is
kept as an ``interrupted`` result. The results do not depend on where the chunks end.

Imperfections (``docs/faults.md``), each off unless the scenario asks for it: the controller
sees a noisy, biased measurement of its agent's state (:mod:`quadswarm.sensors`; the plant
integrates the truth); packets cross the edges through a delivery model (loss, delay,
switching graphs, drop-outs, lost agents: :mod:`quadswarm.graph`); rotors lose effectiveness
or stick (:mod:`quadswarm.faults`, applied after the mixer); lost agents stop being controlled;
a ground plane takes the agents that reach it (:mod:`quadswarm.ground`, after every RK4 step).
Everything they carry between steps is in :class:`LiveState`, so that chunks do not matter.

Exit status: the run stops at the first step after which some agent (not lost) has a
non-finite state (``nan``) or command (``command``: its controller's thrust or a torque), a
tilt beyond ``tilt_limit`` (``tilt``), an altitude below ``ground_z_m`` (``crash``), a
touchdown on the ground plane faster than its crash speed (``impact``) or a distance from the
leader beyond ``flyaway_m`` (``flyaway``); the history up to that instant is kept and the
message says when and which agent. A packed run
(:mod:`quadswarm.packing`) holds several runs side by side: one that diverges leaves the
pack there (its exit is in :attr:`LiveState.exits`, its agents are no longer checked) and the
others fly on; the pack stops when none is left.
"""

from __future__ import annotations

import logging
import math
import operator
import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ThreadPoolExecutor, wait
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numba
import numpy as np
import xarray as xr
from numba.core import types
from numba.extending import lower_builtin, overload, type_callable
from pydantic import BaseModel

from . import _jit, packing
from ._jit import jit_borrowing, jit_inline
from .controllers import (
    Command,
    Controller,
    ControllerError,
    Network,
    controller_step,
)
from .disturbances import (
    BLOCK_STEPS,
    Disturbances,
    SharedBlock,
    agent_disturbance,
    agent_wind,
    gusts_active,
    shared_block,
    shared_disturbances,
)
from .errors import whole_number
from .faults import (
    AgentLosses,
    RotorFaults,
    apply_rotor_faults,
    command_lost,
    effectiveness,
    mark_lost,
)
from .graph import RETIRED, RETIRED_LOST, Delivery, Formation, Links, broadcast, links_state
from .ground import Ground, crashed, ground_contact
from .lanes import (
    Lanes,
    LaneWork,
    Rows,
    RowTrig,
    attitude_trig,
    from_lanes,
    inputs_to_lanes,
    lane_work,
    row_trig,
    swarm_derivative_lanes,
    to_lanes,
)
from .results import build_dataset, package_version
from .sensors import Sensors, measure
from .trajectory import SumOfSines, sum_of_sines, sum_of_sines_work
from .vehicle import ATT, POS, VEL, apply_mixer, plant_derivative_trig

__all__ = [
    "STATUS_NAMES",
    "ControllerData",
    "Inputs",
    "Leader",
    "LiveState",
    "Plant",
    "Records",
    "Safety",
    "SimulationResult",
    "SimulationSetup",
    "Timing",
    "compile_loop",
    "loop_is_cached",
    "loop_signature",
    "simulate",
    "simulate_batch",
]

log = logging.getLogger("quadswarm")

(OK, DIVERGED_NAN, DIVERGED_TILT, DIVERGED_CRASH, DIVERGED_FLYAWAY, DIVERGED_IMPACT,
 DIVERGED_COMMAND) = range(7)
STATUS_NAMES = {
    OK: "ok",
    DIVERGED_NAN: "non-finite state (NaN/Inf)",
    DIVERGED_TILT: "tilt beyond the limit",
    DIVERGED_CRASH: "crash below the ground",
    DIVERGED_FLYAWAY: "fly-away from the leader",
    DIVERGED_IMPACT: "crash: ground impact faster than the crash speed",
    DIVERGED_COMMAND: "non-finite command (NaN/Inf) from the controller",
}
STEP, WRITTEN, STATUS, AGENT = 0, 1, 2, 3
"""Entries of :attr:`LiveState.progress`: next step, records written, exit status, agent."""
SET_ASIDE = -1
"""Status of a pack stopped between chunks because most of its runs diverged early: its runs
still flying are flown again, side by side with others (:func:`_simulate_packed`)."""


# --- the bundles (per run; stacked along a leading run axis for the loop) ----------------------


class Timing(NamedTuple):
    """Time grid, the same for every run of a batch."""

    dt_s: float
    """Plant (RK4) step [s]."""
    n_steps: int
    """Plant steps of the run."""
    control_every: int
    """Plant steps per control period."""
    record_every: int
    """Plant steps per record."""

    @classmethod
    def of(cls, duration_s: float, dt_s: float, control_period_s: float,
           record_period_s: float) -> Timing:
        """The grid of a run; each period must be a whole multiple of ``dt_s``."""
        n = _ratio(duration_s, dt_s, "duration_s", "dt_s")
        c = _ratio(control_period_s, dt_s, "control_period_s", "dt_s")
        r = _ratio(record_period_s, dt_s, "record_period_s", "dt_s")
        return cls(float(dt_s), n, c, r)


class Plant(NamedTuple):
    """The vehicles as they really are (true, uncertain parameters) and their rotors."""

    params: np.ndarray
    """(N,) :data:`~quadswarm.vehicle.PLANT` records."""
    mixer: np.ndarray
    """(4, 4) rotor mixer M of eq 10 (u = M Ω²)."""
    mixer_inv: np.ndarray
    """(4, 4) its inverse."""
    rotor_speed_max_radps: float
    """Ω_max [rad/s], applied when ``limited``."""
    limited: int
    """Rotor-speed limits and their allocation (``apply_mixer``: ``vehicle.IDEAL``,
    ``TORQUE_PRIORITY`` or ``THRUST_PRIORITY``)."""
    rotor_faults: RotorFaults
    """Loss of effectiveness and stuck rotors (:mod:`quadswarm.faults`)."""
    ground: Ground
    """The ground plane and its contact (:mod:`quadswarm.ground`)."""
    layout: Rows | Lanes
    """The state layout the RK4 step integrates in (:mod:`quadswarm.lanes`); a type the loop
    is specialized for when it compiles."""


class ControllerData(NamedTuple):
    """The controller's parameters, state and scratch for one run."""

    params: np.ndarray
    """(1,) params record of the controller (``Controller.params`` fields)."""
    state: np.ndarray
    """(N,) state records, advanced by the step."""
    work: np.ndarray
    """(N,) scratch records."""
    nominal: np.ndarray
    """(N,) :data:`~quadswarm.controllers.base.NOMINAL` records: the model it designs with."""


class Leader(NamedTuple):
    """The virtual leader's path, a :class:`~quadswarm.trajectory.SumOfSines` over x, y, z."""

    base: np.ndarray
    terms: np.ndarray


class Safety(NamedTuple):
    """When a run counts as diverged (see the module docstring)."""

    cos_tilt_limit: float
    ground_z_m: float
    flyaway_m: float


class Inputs(NamedTuple):
    """Everything the loop reads, built once from a scenario."""

    timing: Timing
    plant: Plant
    controller: ControllerData
    network: Network
    leader: Leader
    disturbances: Disturbances
    safety: Safety
    delivery: Delivery
    """How packets cross the edges (:mod:`quadswarm.graph`)."""
    sensors: Sensors
    """What the controller measures (:mod:`quadswarm.sensors`)."""
    losses: AgentLosses
    """Agents lost during the run (:mod:`quadswarm.faults`)."""


class LiveState(NamedTuple):
    """What the loop carries from one step (and one chunk) to the next."""

    x: np.ndarray
    """(N, 12) plant states."""
    u: np.ndarray
    """(N, 4) applied inputs (held)."""
    u_cmd: np.ndarray
    """(N, 4) commanded inputs."""
    att: np.ndarray
    """(N, 3) desired attitude η_d (held)."""
    accel: np.ndarray
    """(N, 3) commanded accelerations the agents broadcast."""
    leader_estimate: np.ndarray
    """(N, 3, 3) leader estimates the agents broadcast."""
    leader_estimate_valid: np.ndarray
    """(N,) whether they hold one (1.0) or not (0.0)."""
    omega: np.ndarray
    """(N, 4) rotor speeds [rad/s] (held)."""
    omega_r: np.ndarray
    """(N,) residual rotor speed of the gyroscopic term [rad/s]."""
    progress: np.ndarray
    """(4,) int: :data:`STEP`, :data:`WRITTEN`, :data:`STATUS`, :data:`AGENT`."""
    exits: np.ndarray
    """(m, 4) int: the progress at which each of the m runs side by side in this one
    (:mod:`quadswarm.packing`; m = 1 alone) diverged, the agent counted within that run;
    status :data:`OK` while it flies."""
    sensed: np.ndarray
    """(N, 12) the measurements of the last control instant (the controller's ``sensed``)."""
    lost: np.ndarray
    """(N,) int: 0, or the flag of a lost agent (:data:`quadswarm.graph.LOST_DROP`, ``REPIN``)."""
    frozen: np.ndarray
    """(N, bytes) a lost agent's controller state as it was when it was lost."""
    contact: np.ndarray
    """(N,) int: 1 while on the ground."""
    impact: np.ndarray
    """(N,) largest touchdown speed on the ground [m/s]."""
    links: Links
    """What the network carries between control instants (:class:`quadswarm.graph.Links`)."""


class LoopWork(NamedTuple):
    """Scratch of one run's (or pack's) loop: made in Python once per batch
    (:func:`loop_work`), stacked with the run axis like the other bundles, and handed to
    every call of the loop. Every array of it is written before it is read within a call
    (the loop tabulates a block of signals at its first step), so what a call leaves there
    does not matter to the next; ``layout``'s body constants, the one part that is not
    scratch, are the run's plant records' (:func:`~quadswarm.lanes.lane_work`)."""

    xt: np.ndarray
    """(N, 12) RK4 stage state."""
    k: np.ndarray
    """(4, N, 12) RK4 stage derivatives."""
    leader: np.ndarray
    """(3, 3) the leader's position, velocity and acceleration at the step."""
    scratch: np.ndarray
    """(3, 6) the plant derivative's scratch."""
    shared: SharedBlock
    """The time-only disturbances of a block of steps (:func:`tabulate`)."""
    path: PathBlock
    """The leader's path over that block (:func:`tabulate`)."""
    before: np.ndarray
    """(N, 3) x, y, ψ at the start of a step (the ground's friction)."""
    tilt: RowTrig
    """The divergence check's sines and cosines (:func:`check_state`)."""
    lanes: np.ndarray
    """The controller's lane scratch for this run's (or pack's) N agents
    (:meth:`~quadswarm.controllers.base.Controller.lane_scratch`; (0, 0) if it declares
    none)."""
    layout: LaneWork | RowTrig
    """The state layout's scratch: a :class:`~quadswarm.lanes.LaneWork` in lanes (with the
    agents' body constants), a :class:`~quadswarm.lanes.RowTrig` in rows."""


class PathBlock(NamedTuple):
    """The leader's path at the starts of a block of plant steps (:func:`tabulate`)."""

    times: np.ndarray
    """(B + 1,) t_k of the block's steps and of the step after it [s]."""
    work: np.ndarray
    """Scratch of :func:`~quadswarm.trajectory.sum_of_sines`."""
    values: np.ndarray
    """(3, 3, B + 1) position, velocity, acceleration (rows) per axis at those times."""


def path_block(path: Leader) -> PathBlock:
    """A :class:`PathBlock` for the leader's path ``path`` (:class:`Leader`)."""
    n = BLOCK_STEPS + 1
    return PathBlock(np.zeros(n), sum_of_sines_work(path.terms, n),
                     np.zeros((3, path.base.shape[0], n)))


@jit_inline
def leader_at(block, j, leader):
    """``leader`` (3, 3) = the leader's state at step j of the block (:class:`PathBlock`)."""
    for r in range(3):
        for a in range(3):
            leader[r, a] = block.values[r, a, j]


class Records(NamedTuple):
    """Preallocated records (n_rec, ...), filled in place every ``record_every`` steps; the
    records of an imperfection that is off have no rows."""

    state: np.ndarray
    control: np.ndarray
    desired_attitude: np.ndarray
    rotor_speed: np.ndarray
    wind: np.ndarray
    leader: np.ndarray
    controller: np.ndarray
    controller_offsets: np.ndarray
    """(K,) flat float offsets of the recorded entries in one agent's state record."""
    sensed: np.ndarray
    """(n_rec, N, 12) measurements (sensors on)."""
    packet_age: np.ndarray
    """(n_rec, E) int: age of the packet held on each edge [control periods] (network on)."""
    edge_weight: np.ndarray
    """(n_rec, E) a_ij in effect (network on)."""
    pinning: np.ndarray
    """(n_rec, N) b_i in effect (network on)."""
    active: np.ndarray
    """(n_rec, N) int: 1 controlled, 0 lost (agent losses on)."""
    effectiveness: np.ndarray
    """(n_rec, N, 4) rotor effectiveness η (rotor faults on)."""
    contact: np.ndarray
    """(n_rec, N) int: 1 on the ground (ground on)."""


def select(bundle, b):
    """Run ``b`` of a stacked bundle (every array field indexed by ``b``, recursively)."""
    return type(bundle)(*(select(v, b) if isinstance(v, tuple) else v[b] for v in bundle))


@type_callable(select)
def _select_typer(context):
    def typer(bundle, b):
        if isinstance(bundle, types.BaseNamedTuple) and isinstance(b, types.Integer):
            return _selected_type(context, bundle, b)
        return None

    return typer


def _selected_type(context, bundle, b):
    """numba's type of run ``b`` of a stacked bundle of type ``bundle``."""
    parts = [_selected_type(context, ty, b) if isinstance(ty, types.BaseNamedTuple)
             else context.resolve_function_type(operator.getitem, (ty, b), {}).return_type
             for ty in bundle.types]
    return types.BaseTuple.from_types(parts, bundle.instance_class)


@lower_builtin(select, types.BaseNamedTuple, types.Integer)
def _select_lowered(context, builder, sig, args):
    """:func:`select` in compiled code, lowered in place: each field indexed as ``v[b]`` is
    (with numba's own ``getitem``) and the results put together into the bundle's class.
    Lowered rather than an ``@overload``, whose implementation would be a function compiled
    on its own for every bundle type (23 of them in a loop, about 3 s of every first compile,
    ``docs/performance.md``)."""
    return _selected(context, builder, sig.args[0], args[0], sig.args[1], args[1],
                     sig.return_type)


def _selected(context, builder, bundle_ty, bundle, b_ty, b, out_ty):
    values = []
    for k, (ty, out) in enumerate(zip(bundle_ty.types, out_ty.types, strict=True)):
        value = builder.extract_value(bundle, k)
        if isinstance(ty, types.BaseNamedTuple):
            values.append(_selected(context, builder, ty, value, b_ty, b, out))
            continue
        getitem = context.typing_context.resolve_function_type(operator.getitem, (ty, b_ty), {})
        index = context.cast(builder, b, b_ty, getitem.args[1])
        values.append(context.get_function(operator.getitem, getitem)(builder, (value, index)))
    return context.make_tuple(builder, out_ty, values)


def stack(runs: Sequence[Any], path: str = "") -> Any:
    """One bundle of B runs: every array gets a leading run axis (the inverse of
    :func:`select`). The ``timing`` of every run must be the same."""
    first = runs[0]
    parts = []
    for name, value in zip(first._fields, first, strict=True):
        where = f"{path}{name}"
        values = [getattr(r, name) for r in runs]
        if name == "timing" and any(v != value for v in values):
            b = next(b for b, v in enumerate(values) if v != value)
            raise ValueError(f"batch run {b} differs from run 0 in {where}: a batch needs one "
                             "scenario structure (formation, controller, timing)")
        if isinstance(value, tuple):
            for b, v in enumerate(values):
                if type(v) is not type(value):
                    raise ValueError(
                        f"batch run {b} differs from run 0 in {where} ({type(v).__name__} vs "
                        f"{type(value).__name__}): a batch needs one scenario structure "
                        "(formation, controller, timing, state layout)")
            parts.append(stack(values, f"{where}."))
        else:
            arrays = [np.asarray(v) for v in values]
            for b, a in enumerate(arrays):
                if a.shape != arrays[0].shape or a.dtype != arrays[0].dtype:
                    raise ValueError(
                        f"batch run {b} differs from run 0 in {where} ({a.shape} {a.dtype} vs "
                        f"{arrays[0].shape} {arrays[0].dtype}): a batch needs one scenario "
                        "structure (formation, controller, timing)")
            parts.append(_attribute_access(np.stack(arrays)))
    return type(first)(*parts)


def _attribute_access(array: np.ndarray) -> np.ndarray:
    """Record arrays as recarrays on the pure-Python path (``NUMBA_DISABLE_JIT=1``), so that
    the compiled functions' ``rec.field`` reads work there too: :class:`~._pyrecords.FieldRows`,
    whose rows read their fields through views made once (a ``numpy.record`` builds a view per
    read, which made that path several times slower)."""
    if array.dtype.names and numba.config.DISABLE_JIT:
        from ._pyrecords import FieldRows  # the pure-Python path only

        return array.view(FieldRows)
    return array


# --- the compiled loop --------------------------------------------------------------------------


@jit_inline
def swarm_derivative(t, x, u, omega_r, params, dist, shared, scratch, trig, dx):
    """d/dt of the stacked state x (N, 12) at time t with held inputs (eq 11 per agent, the
    plant records ``params`` (N,)) and the disturbances of :mod:`quadswarm.disturbances`
    (``shared``: their time-only part); ``trig`` is the row layout's scratch
    (:class:`~quadswarm.lanes.RowTrig`)."""
    accel = scratch[1, :6]
    attitude_trig(x, trig)
    sin, cos = trig.sin, trig.cos
    for i in range(x.shape[0]):
        agent_disturbance(t, i, x[i], dist, shared, accel)
        j = 3 * i
        plant_derivative_trig((sin[j], cos[j], sin[j + 1], cos[j + 1], sin[j + 2], cos[j + 2]),
                              x[i], u[i], omega_r[i], accel, params[i], dx[i])


@jit_inline
def stage_time(step, dt, row):
    """RK4 stage times of step k for ``row`` 0, 1, 2: t_k = k dt, t_k + dt/2, t_k+1 = (k + 1) dt
    (each a function of the step index alone, so that results do not depend on where the loop
    returns to Python)."""
    if row == 0:
        return step * dt
    if row == 1:
        return step * dt + 0.5 * dt
    return (step + 1) * dt


@jit_borrowing
def tabulate(step, count, dt, path, dist, block, lead):
    """The time-only signals of plant steps ``step`` … ``step + count − 1``, tabulated ahead:
    the disturbances into ``block`` (:class:`~quadswarm.disturbances.SharedBlock`: their
    stage times (:func:`stage_time`; a step's t_k+1 is the next step's t_k, the same double),
    whether the gusts act over each, then
    :func:`~quadswarm.disturbances.shared_disturbances`) and the leader's path ``path`` at
    each step's t_k and the next one's into ``lead`` (:class:`PathBlock`). Each value is a
    function of its step index alone, wherever the block starts."""
    for j in range(count):
        block.times[2 * j] = stage_time(step + j, dt, 0)
        block.times[2 * j + 1] = stage_time(step + j, dt, 1)
        block.active[j] = gusts_active(dist, block.times[2 * j])
    block.times[2 * count] = stage_time(step + count - 1, dt, 2)
    shared_disturbances(count, dist.gusts, dist.discrete, dist.wind, block)
    for j in range(count + 1):
        lead.times[j] = block.times[2 * j]
    sum_of_sines(path.base, path.terms, lead.times[:count + 1], True, lead.work, lead.values)


@jit_inline
def rk4_stage_state(x, c, k, out):
    """out = x + c k: the state at which the next RK4 stage is evaluated (any layout)."""
    for i in range(x.shape[0]):
        for j in range(x.shape[1]):
            out[i, j] = x[i, j] + c * k[i, j]


@jit_inline
def rk4_update(x, h, k):
    """x += h (k1 + 2 k2 + 2 k3 + k4): the classical RK4 step from its four stages."""
    for i in range(x.shape[0]):
        for j in range(x.shape[1]):
            x[i, j] += h * (k[0, i, j] + 2.0 * k[1, i, j] + 2.0 * k[2, i, j] + k[3, i, j])


@jit_borrowing
def rk4_step(layout, step, dt, x, u, omega_r, params, dist, shared, k, xt, scratch,
             layout_scratch):
    """Advance the stacked state ``x`` over plant step ``step`` (from t_k to t_k+1) by classical
    RK4 with the inputs ``u`` (N, 4) and ``omega_r`` (N,) held, for agents with the plant
    records ``params`` (N,); ``shared`` (3, width) holds the time-only disturbances at
    the stage times; ``k`` (4, N, 12) and ``xt`` are scratch, and ``layout_scratch`` the
    layout's (:attr:`LoopWork.layout`: here a :class:`~quadswarm.lanes.RowTrig`). ``layout`` is not
    used: the signature is the one :func:`rk4_advance` gives both layouts. It takes the arrays
    it reads, not their bundles: numba passes every array of a bundle as 7 to 11 machine
    arguments, and the loop's state and plant bundles were 300 of the 425 this call took."""
    for stage in range(4):
        row = (stage + 1) // 2  # stage times t, t + dt/2, t + dt/2, t + dt
        ts = stage_time(step, dt, row)
        src = x if stage == 0 else xt
        swarm_derivative(ts, src, u, omega_r, params, dist, shared[row], scratch,
                         layout_scratch, k[stage])
        if stage < 3:
            rk4_stage_state(x, dt if stage == 2 else 0.5 * dt, k[stage], xt)
    rk4_update(x, dt / 6.0, k)


@jit_borrowing
def rk4_step_lanes(layout, step, dt, x, u, omega_r, params, dist, shared, k, xt, scratch,
                   layout_scratch):
    """:func:`rk4_step` in the lane layout of :mod:`quadswarm.lanes` (``layout_scratch``: a
    :class:`~quadswarm.lanes.LaneWork`, which holds the plant's constants in lanes, so that
    ``params``, ``k``, ``xt`` and ``scratch`` are not used): the same stages and sums on the
    transposed state, the plant's derivative vectorized over agents."""
    w = layout_scratch
    to_lanes(x, w.x)
    inputs_to_lanes(u, omega_r, w.inputs)
    for stage in range(4):
        row = (stage + 1) // 2
        ts = stage_time(step, dt, row)
        src = w.x if stage == 0 else w.xt
        swarm_derivative_lanes(ts, src, dist, shared[row], w, w.k[stage])
        if stage < 3:
            rk4_stage_state(w.x, dt if stage == 2 else 0.5 * dt, w.k[stage], w.xt)
    rk4_update(w.x, dt / 6.0, w.k)
    from_lanes(w.x, x)


def rk4_advance(layout, step, dt, x, u, omega_r, params, dist, shared, k, xt, scratch,
                layout_scratch):
    """:func:`rk4_step` or :func:`rk4_step_lanes`, as ``layout`` says (one signature;
    ``layout_scratch``: :attr:`LoopWork.layout`).

    In compiled code the step is chosen when the loop compiles, by the layout's type: the
    overload's implementation *is* that step's function, so a loop in rows holds no lane code
    and the call costs what a direct call costs. Measured alternatives, each worse: an
    implementation that calls the step (one more call per plant step: the whole run about 8 %
    slower); the step handed to the loop as a first-class function (the first compile about
    10 % slower); and an overload inlined into the loop (``inline="always"``), which
    made the compiled loop compute wrong states from the first step (``docs/performance.md``,
    "Lanes")."""
    (rk4_step_lanes if isinstance(layout, Lanes) else rk4_step)(
        layout, step, dt, x, u, omega_r, params, dist, shared, k, xt, scratch, layout_scratch)


@overload(rk4_advance)
def _rk4_advance_compiled(layout, step, dt, x, u, omega_r, params, dist, shared, k, xt, scratch,
                          layout_scratch):
    return (rk4_step_lanes if layout.instance_class is Lanes else rk4_step).py_func


@jit_borrowing
def check_state(x, leader_pos, safety, lost, trig):
    """Exit status of the stacked state: (status code, agent index); lost agents are not
    checked. ``trig`` (:class:`~quadswarm.lanes.RowTrig`) is scratch: the tilt test takes the
    cosines of all agents' angles first, in one vectorized loop (:func:`~.lanes.attitude_trig`;
    a call, so that no elementary function is inlined into the loop's own body)."""
    attitude_trig(x, trig)
    for i in range(x.shape[0]):
        if lost[i] != 0:
            continue
        for k in range(12):
            if not math.isfinite(x[i, k]):
                return DIVERGED_NAN, i
        if trig.cos[3 * i] * trig.cos[3 * i + 1] < safety.cos_tilt_limit:  # cos φ cos θ
            return DIVERGED_TILT, i
        if x[i, POS + 2] < safety.ground_z_m:
            return DIVERGED_CRASH, i
        dx = x[i, POS] - leader_pos[0]
        dy = x[i, POS + 1] - leader_pos[1]
        dz = x[i, POS + 2] - leader_pos[2]
        if dx * dx + dy * dy + dz * dz > safety.flyaway_m * safety.flyaway_m:
            return DIVERGED_FLYAWAY, i
    return OK, -1


@jit_borrowing
def record(rec, k, s, leader, dist, t, shared):
    """Write record ``k``: states, inputs, η_d, rotor speeds, leader, the wind at each agent
    (controller states are written before the control update, see :func:`advance`)."""
    for i in range(s.x.shape[0]):
        copy_into(rec.state[k, i], s.x[i])
        copy_into(rec.control[k, i], s.u[i])
        copy_into(rec.desired_attitude[k, i], s.att[i])
        copy_into(rec.rotor_speed[k, i], s.omega[i])
        agent_wind(t, i, dist.wind, shared, rec.wind[k, i])
    for a in range(3):
        rec.leader[k, a] = leader[0, a]
        rec.leader[k, 3 + a] = leader[1, a]


@jit_borrowing
def record_imperfections(rec, k, s, network, faults, t_control):
    """Write record ``k`` of the imperfections that are on (their records have rows)."""
    n = s.x.shape[0]
    if k < rec.sensed.shape[0]:
        for i in range(n):
            copy_into(rec.sensed[k, i], s.sensed[i])
    if k < rec.packet_age.shape[0]:
        for e in range(network.rx.shape[0]):
            rec.packet_age[k, e] = network.rx[e].age
            rec.edge_weight[k, e] = network.weight[e]
        copy_into(rec.pinning[k], network.pinning)
    if k < rec.active.shape[0]:
        for i in range(n):
            rec.active[k, i] = 1 if s.lost[i] == 0 else 0
    if k < rec.effectiveness.shape[0]:
        for i in range(n):
            for r in range(4):
                rec.effectiveness[k, i, r] = effectiveness(faults, i, r, t_control)
    if k < rec.contact.shape[0]:
        for i in range(n):
            rec.contact[k, i] = s.contact[i]


@jit_inline
def copy_into(out, values):
    """out[:] = values for 1-D arrays (a plain loop: nothing to compile for shape errors)."""
    for j in range(values.shape[0]):
        out[j] = values[j]


@jit_borrowing
def record_controller(rec, k, state):
    """The recorded entries of every agent's controller state into record ``k``."""
    flat = state.view(np.float64)
    width = flat.shape[0] // state.shape[0]
    for i in range(state.shape[0]):
        for c in range(rec.controller_offsets.shape[0]):
            rec.controller[k, i, c] = flat[i * width + rec.controller_offsets[c]]


@jit_inline
def run_loop(tag, inputs, live, records, work, b, stop):
    """Advance run ``b`` of the stacked bundles up to (not including) step ``stop``: select
    its bundles and scratch (``work``, :func:`loop_work`) and run :func:`advance` on them."""
    s = select(live, b)
    if s.progress[STATUS] != OK:
        return
    advance(tag, select(inputs.timing, b), select(inputs.plant, b),
            select(inputs.controller, b), select(inputs.network, b), select(inputs.leader, b),
            select(inputs.disturbances, b), select(inputs.safety, b), select(inputs.delivery, b),
            select(inputs.sensors, b), select(inputs.losses, b), s, select(records, b),
            select(work, b), stop)


@jit_inline
def exit_status(crash, x, leader_pos, safety, lost, trig):
    """(status, agent) after a step: a crash on the ground (``crash`` ≥ 0, the agent) first,
    else :func:`check_state`."""
    if crash >= 0:
        return DIVERGED_IMPACT, crash
    return check_state(x, leader_pos, safety, lost, trig)


@jit_borrowing
def retire(prog, exits, lost, step, status, agent):
    """Agent ``agent`` ended its run at ``step`` with ``status``: the run's exit into
    ``exits`` (:attr:`LiveState.exits`), and True when no run of the pack flies on (then the
    loop's own progress ``prog`` says so, as a run alone's would); otherwise its agents are
    marked :data:`~quadswarm.graph.RETIRED` (:data:`~quadswarm.graph.RETIRED_LOST` those
    lost before, :mod:`quadswarm.faults`) and the others fly on. A run that has already ended
    is left as it is (False). A call, not inlined: the loop's hot path stays as it was."""
    width = lost.shape[0] // exits.shape[0]
    j = agent // width
    if exits[j, STATUS] != OK:
        return False
    exits[j, STEP], exits[j, WRITTEN] = step, prog[WRITTEN]
    exits[j, STATUS], exits[j, AGENT] = status, agent - j * width
    flying = 0
    for r in range(exits.shape[0]):
        if exits[r, STATUS] == OK:
            flying += 1
    if flying == 0:
        prog[STEP], prog[STATUS], prog[AGENT] = step, status, agent
        return True
    for i in range(j * width, (j + 1) * width):
        lost[i] = RETIRED if lost[i] == 0 else RETIRED_LOST
    return False


@jit_inline
def advance(tag, tm, plant, ctrl, network, path, dist, safety, delivery, sensors, losses, s,
            rec, work, stop):
    """The loop on one run's bundles and its scratch ``work`` (:class:`LoopWork`).

    Step k records (every ``record_every`` steps), evaluates the controller (every
    ``control_every`` steps; its output is held), and integrates from t_k to t_k+1 with RK4.
    The run resumes from ``s.progress`` and leaves its progress and exit status there.
    ``tag`` (a literal string) selects the controller compiled into this loop.
    """
    prog = s.progress
    x, dt = s.x, tm.dt_s
    n = x.shape[0]
    xt, k, leader, scratch, block, lead, before, tilt, lanes, lw = work
    cmd = Command(s.u_cmd, s.att, s.accel, s.leader_estimate, s.leader_estimate_valid)
    p = ctrl.params[0]
    period = tm.control_every * dt
    step = prog[STEP]
    first, filled = step, 0  # the steps whose time-only signals block and lead hold
    while step < stop:
        t = step * dt
        if step - first >= filled:
            first, filled = step, min(BLOCK_STEPS, stop - step)
            tabulate(step, filled, dt, path, dist, block, lead)
            leader_at(lead, 0, leader)
        shared = block.table[step - first]
        r = prog[WRITTEN]
        due = step % tm.record_every == 0 and r < rec.state.shape[0]
        if due:  # controller states as they are at t, before this instant's update
            record_controller(rec, r, ctrl.state)
        if step % tm.control_every == 0 and step < tm.n_steps:
            c = step // tm.control_every
            sensed = x
            if sensors.on:
                measure(sensors, c, x, s.sensed)
                sensed = s.sensed
            if losses.on:
                mark_lost(losses, c, ctrl.state, s.lost, s.frozen)
            broadcast(network, delivery, s.links, s.lost, sensed, cmd, c)
            controller_step(tag, t, period, sensed, leader, network, ctrl.nominal, p,
                            ctrl.state, ctrl.work, cmd, lanes)
            if losses.on:
                command_lost(losses, sensed, ctrl.nominal, ctrl.state, s.lost, s.frozen,
                             s.contact, cmd)
            for i in range(n):
                s.omega_r[i] = apply_mixer(s.u_cmd[i], plant.mixer, plant.mixer_inv,
                                           plant.rotor_speed_max_radps, plant.limited, s.u[i],
                                           s.omega[i])
                if plant.rotor_faults.on:
                    w = apply_rotor_faults(i, t, plant.rotor_faults, plant.mixer,
                                           plant.mixer_inv, plant.limited, s.u_cmd[i], s.u[i],
                                           s.omega[i])
                    if not math.isnan(w):
                        s.omega_r[i] = w
        if due:
            record(rec, r, s, leader, dist, t, shared[0])
            record_imperfections(rec, r, s, network, plant.rotor_faults,
                                 (step - step % tm.control_every) * dt)
            prog[WRITTEN] = r + 1
        if step == tm.n_steps:
            prog[STEP] = step + 1
            return
        for i in range(n):
            if s.lost[i] < 0:  # of a run that has ended (graph.RETIRED)
                continue
            for c in range(4):
                if not math.isfinite(s.u[i, c]):
                    if retire(prog, s.exits, s.lost, step, DIVERGED_COMMAND, i):
                        return
                    break
        # classical RK4 with the inputs held over the step (the time-only disturbances at its
        # stage times tabulated ahead, for all agents)
        if plant.ground.on:
            for i in range(n):
                before[i, 0], before[i, 1], before[i, 2] = x[i, POS], x[i, POS + 1], x[i, ATT + 2]
        rk4_advance(plant.layout, step, dt, x, s.u, s.omega_r, plant.params, dist, shared, k, xt,
                    scratch, lw)
        crash = -1
        if plant.ground.on:
            crash = ground_contact(x, before, plant.ground, s.contact, s.impact, s.lost)
        step += 1
        leader_at(lead, step - first, leader)
        status, agent = exit_status(crash, x, leader[0], safety, s.lost, tilt)
        runs = s.exits.shape[0]  # each turn ends a run: at most that many turns
        while status != OK and runs > 0:  # in a pack, the others are checked again
            runs -= 1
            if retire(prog, s.exits, s.lost, step, status, agent):
                return
            crash = crashed(plant.ground, s.impact, s.lost) if plant.ground.on else -1
            status, agent = exit_status(crash, x, leader[0], safety, s.lost, tilt)
    prog[STEP] = step


@jit_borrowing
def run_range(tag, inputs, live, records, work, first, last, stop):
    """:func:`run_loop` for runs ``first`` … ``last − 1`` of the stacked bundles and their
    scratch ``work`` (:func:`loop_work`), one after the other, up to step ``stop`` (releases
    the GIL: threads run slices side by side).

    One compiled function: :func:`run_loop` and :func:`advance` are inlined into it by numba,
    and it runs without reference counting (every array is borrowed from the caller in
    Python; ``_jit.jit_borrowing``), which is why its scratch is made in Python. Each
    function numba compiles on its own links in the machine code of everything it calls and
    optimizes the whole again, so every compiled level above the loop's code cost a part of
    the first compile (``docs/performance.md``, "One compiled level").
    """
    numba.literally(tag)
    for b in range(first, last):
        run_loop(tag, inputs, live, records, work, b, stop)


def loop_work(spec: Controller, inputs: Inputs) -> LoopWork:
    """The :class:`LoopWork` of one run (or pack) with the (unstacked) bundles ``inputs``,
    for controller ``spec``."""
    plant = inputs.plant
    n = plant.params.shape[0]
    layout = lane_work(plant.params) if isinstance(plant.layout, Lanes) else row_trig(n)
    return LoopWork(np.zeros((n, 12)), np.zeros((4, n, 12)), np.zeros((3, 3)),
                    np.zeros((3, 6)), shared_block(inputs.disturbances),
                    path_block(inputs.leader), np.zeros((n, 3)), row_trig(n),
                    spec.lane_scratch(n), layout)


# --- driving the loop from Python ---------------------------------------------------------------


@dataclass
class SimulationSetup:
    """Everything one run needs, built from a scenario by :func:`quadswarm.config.build_setup`.

    ``inputs`` are the loop's bundles for this one run (no run axis); ``x0`` (N, 12) the
    initial states; ``leader`` the leader path for evaluation in Python.
    """

    name: str
    controller: Controller
    controller_options: BaseModel
    formation: Formation
    inputs: Inputs
    x0: np.ndarray
    leader: SumOfSines
    seed: int = 0
    attrs: dict[str, Any] = field(default_factory=dict)

    @property
    def duration_s(self) -> float:
        """Simulated time [s]."""
        return self.inputs.timing.n_steps * self.dt_s

    @property
    def dt_s(self) -> float:
        """Plant step [s]."""
        return self.inputs.timing.dt_s

    @property
    def control_period_s(self) -> float:
        """Control period [s]."""
        return self.inputs.timing.control_every * self.dt_s

    def steps(self) -> tuple[int, int, int]:
        """(plant steps, steps per control period, steps per record)."""
        t = self.inputs.timing
        return t.n_steps, t.control_every, t.record_every

    @property
    def n_records(self) -> int:
        """Records the run can write."""
        t = self.inputs.timing
        return t.n_steps // t.record_every + 1


def _ratio(a: float, b: float, na: str, nb: str) -> int:
    k = round(a / b)
    if k < 1 or abs(k * b - a) > 1e-9 * max(a, 1.0):
        raise ValueError(f"{na} = {a} must be a positive whole multiple of {nb} = {b}")
    return int(k)


@dataclass
class SimulationResult:
    """Outcome of :func:`simulate`: ``status`` is ``ok``, ``diverged`` or ``interrupted``."""

    dataset: xr.Dataset
    status: str
    message: str
    wall_time_s: float
    steps: int

    @property
    def ok(self) -> bool:
        """True when the run reached its end."""
        return self.status == "ok"


def _live_state(setup: SimulationSetup) -> LiveState:
    x0, inputs = setup.x0, setup.inputs
    n = x0.shape[0]
    ground = inputs.plant.ground
    # at rest on the plane; one that starts on it moving down touches down in its first step
    contact = (ground.on & (x0[:, POS + 2] <= ground.height_m)
               & (x0[:, VEL + 2] >= 0.0)).astype(np.int64)
    return LiveState(
        x=np.array(x0, dtype=float), u=np.zeros((n, 4)), u_cmd=np.zeros((n, 4)),
        att=np.zeros((n, 3)), accel=np.zeros((n, 3)), leader_estimate=np.zeros((n, 3, 3)),
        leader_estimate_valid=np.zeros(n), omega=np.zeros((n, 4)), omega_r=np.zeros(n),
        progress=np.zeros(4, dtype=np.int64), exits=np.zeros((1, 4), dtype=np.int64),
        sensed=np.array(x0, dtype=float),
        lost=np.zeros(n, np.int64),
        frozen=np.zeros((n, inputs.controller.state.dtype.itemsize), np.uint8),
        contact=contact, impact=np.zeros(n),
        links=links_state(inputs.delivery, inputs.network.idx.size))


def _records(spec: Controller, inputs: Inputs, n_rec: int, batch: int) -> Records:
    """Records of ``batch`` runs with the (unstacked) bundles ``inputs``, ``n_rec`` rows."""
    n, e = inputs.plant.params.shape[0], inputs.network.idx.size
    shapes = {"state": (n, 12), "control": (n, 4), "desired_attitude": (n, 3),
              "rotor_speed": (n, 4), "wind": (n, 3), "leader": (6,),
              "controller": (n, len(spec.recorded))}
    arrays = {k: np.zeros((batch, n_rec, *shape)) for k, shape in shapes.items()}
    offsets = np.tile(spec.recorded_offsets(), (batch, 1))
    on = {"sensed": inputs.sensors.on, "network": inputs.delivery.on,
          "active": inputs.losses.on, "effectiveness": inputs.plant.rotor_faults.on,
          "contact": inputs.plant.ground.on}

    def rows(what: str, *shape: int, dtype: type = float) -> np.ndarray:
        return np.zeros((batch, n_rec if on[what] else 0, *shape), dtype)

    return Records(**arrays, controller_offsets=offsets, sensed=rows("sensed", n, 12),
                   packet_age=rows("network", e, dtype=np.int64), edge_weight=rows("network", e),
                   pinning=rows("network", n), active=rows("active", n, dtype=np.int64),
                   effectiveness=rows("effectiveness", n, 4),
                   contact=rows("contact", n, dtype=np.int64))


def _loop_args(setups: Sequence[SimulationSetup]) -> tuple[Inputs, LiveState, Records,
                                                           LoopWork]:
    """The loop's stacked bundles (inputs, live state, records, scratch) of B setups of one
    structure."""
    spec = setups[0].controller
    return (stack([s.inputs for s in setups]), stack([_live_state(s) for s in setups]),
            _records(spec, setups[0].inputs, setups[0].n_records, len(setups)),
            stack([loop_work(spec, s.inputs) for s in setups]))


def _step_error(spec: Controller, exc: Exception) -> ControllerError:
    """The one-line error for an exception raised in the loop of a controller from a file:
    an index out of bounds (where QUADSWARM_BOUNDSCHECK=1 checks them), or what its step
    raised."""
    if isinstance(exc, IndexError):
        return ControllerError(
            f"{spec.source}: an index out of bounds in the compiled loop, most likely in this "
            "controller's step (QUADSWARM_BOUNDSCHECK=1 checks them): look at the indices it "
            "reads and writes (agents 0 to N - 1, edges ptr[i] to ptr[i + 1] - 1)")
    return ControllerError(f"{spec.source}: its step raised {type(exc).__name__}: {exc}")


def _naming_the_step(compiled: Callable[..., Any], spec: Controller) -> Callable[..., Any]:
    """``compiled``, raising what it raises as the one line of :func:`_step_error`."""
    def call(*args: Any) -> Any:
        try:
            return compiled(*args)
        except Exception as exc:  # noqa: BLE001 - whatever the step raised, in one line
            raise _step_error(spec, exc) from None

    return call


def _compiled(spec: Controller, args: tuple, notice: bool = True) -> Callable[..., Any]:
    """The loop (:func:`run_range`) for controller ``spec`` and the stacked bundles ``args``,
    compiled or loaded from the cache (with ``notice``, a one-line notice when it compiles),
    to call with (tag, *args, first, last, stop)."""
    def describe(types_: tuple) -> str | None:
        return f"the simulation loop for controller {spec.name!r}" if _jit.literal_tag(
            types_) else None

    with _jit.compile_notices({run_range: describe} if notice else {}):
        try:
            return _jit.call_compiled(
                lambda: _jit.specialization(run_range, spec.tag, *args, 0, 1, 0))
        except Exception as exc:  # noqa: BLE001 - numba raises many kinds for code it cannot type
            if not spec.source or isinstance(exc, OSError):  # not the user's step
                raise
            raise ControllerError(f"{spec.source}: its step does not compile: "
                                  f"{_compile_reason(exc)}") from None


def compile_loop(setup: SimulationSetup, *, notice: bool = True) -> None:
    """Compile the simulation loop for this setup's controller and shapes, or load it from the
    compile cache, and simulate nothing (:mod:`quadswarm.warmup` fills the cache with it);
    ``notice``: the one-line notice when it compiles."""
    _compiled(setup.controller, _loop_args([setup]), notice)


def loop_signature(setup: SimulationSetup) -> tuple | None:
    """The numba argument types of the loop (:func:`run_range`) for this setup: its
    controller's tag, as a literal, and the types of its bundles; setups with equal
    signatures share one compiled loop. None without compilation (``NUMBA_DISABLE_JIT=1``)."""
    if numba.config.DISABLE_JIT:
        return None
    return _jit.literal_signature(run_range, setup.controller.tag, *_loop_args([setup]), 0, 1, 0)


def loop_is_cached(setup: SimulationSetup) -> bool:
    """Whether this process has, or the compile cache holds, the simulation loop for this
    setup's controller and shapes; nothing is compiled or loaded.

    A look at the index of the loop's cache (numba's own file, read as numba reads it): an
    entry found there that turns out damaged is compiled again when it is loaded. True where
    nothing compiles (``NUMBA_DISABLE_JIT=1``) and where the index cannot be read this way
    (then the loop compiles when it is first called, as it would anyway).
    """
    if numba.config.DISABLE_JIT:
        return True
    sig = loop_signature(setup)
    if sig in run_range.overloads:
        return True
    try:
        cache = run_range._cache
        key = cache._index_key(sig, run_range.targetctx.codegen())
        return key in cache._cache_file._load_index()
    except Exception:  # noqa: BLE001 - numba's internals moved: assume cached, compile on call
        return True


def _drive(args: tuple, spec: Controller, live: LiveState, total: int, threads: int,
           chunk_s: float, progress: Callable[[float], None] | None,
           after_chunk: Callable[[int], None] | None = None) -> tuple[float, bool]:
    """Advance every run of the stacked bundles ``args`` = (inputs, live, records, work) chunk
    by chunk until each has ended (``total`` steps, the last one only recording), on ``threads``
    threads; ``after_chunk(step)`` after each chunk. Returns (wall time of the loop [s],
    interrupted?).

    The loop is compiled, or loaded from the cache, first (:func:`_compiled`).
    """
    n_runs = live.x.shape[0]
    compiled = _compiled(spec, args)
    if spec.source:  # what the loop raises comes from the step of a file (a bug if built in)
        compiled = _naming_the_step(compiled, spec)
    threads = max(1, min(threads, n_runs))
    size = max(1, -(-n_runs // (4 * threads)))  # a few slices per thread balance the load
    slices = [(a, min(a + size, n_runs)) for a in range(0, n_runs, size)]
    pool = ThreadPoolExecutor(threads, thread_name_prefix="quadswarm") if threads > 1 else None
    wall, start, chunk = 0.0, 0, 64
    pending: list[Future] = []
    try:
        while start < total and np.any(live.progress[:, STATUS] == OK):
            stop = min(total, start + chunk)
            t0 = time.perf_counter()
            if pool is None:
                compiled(spec.tag, *args, 0, n_runs, stop)
            else:
                pending = [pool.submit(compiled, spec.tag, *args, a, b, stop) for a, b in slices]
                for future in pending:
                    future.result()
            elapsed = time.perf_counter() - t0
            wall += elapsed
            start = stop
            chunk = max(16, min(4 * chunk, int(chunk * chunk_s / max(elapsed, 1e-6))))
            if after_chunk is not None:
                after_chunk(stop)
            if progress is not None:
                progress(start / total)
    except KeyboardInterrupt:
        for future in pending:  # the slices running now end within one chunk
            future.cancel()
        wait(pending)
        return wall, True
    finally:
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
    return wall, False


def _compile_reason(exc: Exception) -> str:
    """The line of a numba compile error that says what is wrong, shortened."""
    if isinstance(exc, KeyError):  # numba's typing of an undeclared record field
        return f"it reads a record field {exc.args[0]!r} that is not declared"
    for line in str(exc).splitlines():
        line = line.strip()
        if line and not line.startswith(("Failed in", "During:", "File ", "^", "Pseudo")):
            return line if len(line) <= 200 else line[:197] + "..."
    return type(exc).__name__


def simulate(setup: SimulationSetup, *, chunk_s: float = 0.1,
             progress: Callable[[float], None] | None = None) -> SimulationResult:
    """Run one simulation; never raises for a diverging or interrupted run (see the module
    docstring). ``progress`` is called with the fraction done after every chunk."""
    return simulate_batch([setup], chunk_s=chunk_s, progress=progress, threads=1)[0]


def simulate_batch(setups: Sequence[SimulationSetup], *, chunk_s: float = 0.1,
                   progress: Callable[[float], None] | None = None,
                   threads: int | None = None, pack: int | None = None,
                   ) -> list[SimulationResult]:
    """Run B setups of one structure together, on ``threads`` threads (default: the cores
    this process may use).

    The runs may differ in any value (seed, parametric uncertainty, initial state, wind,
    gusts, graph weights, controller gains); they must share the shapes (number of agents and
    edges, record and wind lengths), the controller implementation and the timing. Where
    :mod:`quadswarm.packing` allows, ``pack`` runs at a time are flown side by side as one run
    of all their agents (default: :func:`~quadswarm.packing.runs_per_pack`; 1: one by one).
    Run for run, the results equal those of :func:`simulate`, bit for bit, whatever the
    threads and the packing. ``wall_time_s`` of each result is the batch's loop wall time
    divided by B. ``chunk_s`` is about how often [s of wall time] the loop returns to Python
    (to see an interrupt, and to call ``progress``).
    """
    if not setups:
        return []
    spec = setups[0].controller
    if any(s.controller.tag != spec.tag for s in setups):
        raise ValueError("batch runs use different controller implementations: a batch needs "
                         "one scenario structure (formation, controller, timing)")
    threads = available_cores() if threads is None else whole_number(threads, "threads")
    m = packing.runs_per_pack(setups, threads, pack)
    if m > 1:
        try:
            args = _packed_args(setups, m)
        except packing.Unpackable as exc:
            log.debug("batch flown run by run: %s", exc)
        else:
            return _simulate_packed(setups, m, args, chunk_s, progress, threads)
    args = _loop_args(setups)
    inputs, live, records, _ = args
    total = setups[0].steps()[0] + 1
    wall, interrupted = _drive(args, spec, live, total, threads, chunk_s, progress)
    return [_result(s, select(records, b), select(live, b), wall / len(setups), interrupted)
            for b, s in enumerate(setups)]


def _packed_args(setups: Sequence[SimulationSetup], m: int) -> tuple[Inputs, LiveState,
                                                                      Records, LoopWork]:
    """The loop's stacked bundles of the setups flown ``m`` at a time side by side (the last
    pack filled up with copies of its last run); raises ``packing.Unpackable``."""
    groups = [list(setups[a : a + m]) for a in range(0, len(setups), m)]
    groups[-1] += [groups[-1][-1]] * (m - len(groups[-1]))
    inputs = [packing.pack_inputs([s.inputs for s in g]) for g in groups]
    lives = [packing.pack_live([_live_state(s) for s in g]) for g in groups]
    first = setups[0]
    return (stack(inputs), stack(lives),
            _records(first.controller, inputs[0], first.n_records, len(groups)),
            stack([loop_work(first.controller, i) for i in inputs]))


def _simulate_packed(setups: Sequence[SimulationSetup], m: int, args: tuple, chunk_s: float,
                     progress: Callable[[float], None] | None,
                     threads: int) -> list[SimulationResult]:
    """:func:`simulate_batch` of setups flown ``m`` at a time side by side (``args``:
    :func:`_packed_args`). A run that diverges leaves its pack at that step, with its own
    exact result (:attr:`LiveState.exits`); the others fly on, unless at most half of the
    pack's runs are left in its first half (:func:`_set_aside`): those are flown again, side
    by side with the others set aside (unless interrupted: then they are reported
    interrupted where they were set aside)."""
    spec, b = setups[0].controller, len(setups)
    total = setups[0].steps()[0] + 1
    live = args[1]
    report = _Progress(progress)

    def first_flight(done: float) -> None:  # its share: the runs not set aside (so far)
        report(done * (b - len(_flown_again(live, m, b))) / b)

    wall, interrupted = _drive(args, spec, live, total, threads, chunk_s,
                               first_flight if progress is not None else None,
                               lambda step: _set_aside(live, m, b, step, total))
    again = _flown_again(live, m, b)
    results = []
    for i, setup in enumerate(setups):
        g, j = divmod(i, m)
        run = packing.unpack(select(live, g), m, j, packing.LIVE_AXES)
        own, aside = run.exits[0], False
        if own[STATUS] != OK:  # it diverged: its progress then, not the pack's
            run = run._replace(progress=own.copy())
        elif run.progress[STATUS] == SET_ASIDE:  # interrupted there, unless flown again
            run = run._replace(progress=run.progress.copy())
            run.progress[STATUS], aside = OK, True  # one of `again`
        rec = packing.unpack(select(args[2], g), m, j, packing.RECORD_AXES)
        results.append(_result(setup, rec, run, 0.0, interrupted or aside))
    if again and not interrupted:
        start = report.last

        def second_flight(done: float) -> None:  # the rest of the way
            report(start + (1 - start) * done)

        try:
            rerun = simulate_batch([setups[i] for i in again], chunk_s=chunk_s,
                                   progress=second_flight if progress is not None else None,
                                   threads=threads, pack=m)
        except KeyboardInterrupt:  # before or after its loop: they stay where they were set aside
            rerun = []
        wall += sum(r.wall_time_s for r in rerun)
        for i, r in zip(again, rerun, strict=False):
            results[i] = r
    for r in results:  # the batch's loop wall time, the second flights' included, over B
        r.wall_time_s = wall / b  # type: ignore[union-attr]
    return results  # type: ignore[return-value]


def _flown_again(live: LiveState, m: int, b: int) -> list[int]:
    """The runs (of B flown ``m`` at a time) still flying in a pack that was set aside
    (:func:`_set_aside`): those to fly again."""
    flying = (live.progress[:, STATUS, None] == SET_ASIDE) & (live.exits[:, :, STATUS] == OK)
    return [int(i) for i in np.flatnonzero(flying.ravel()[:b])]  # not the last pack's copies


class _Progress:
    """A batch's ``progress`` callback (or None) told only fractions above the last one, so
    that what it shows never goes back (a set-aside pack's runs count as not done)."""

    def __init__(self, progress: Callable[[float], None] | None) -> None:
        self.progress, self.last = progress, 0.0

    def __call__(self, done: float) -> None:
        if done > self.last:
            self.last = done
            if self.progress is not None:
                self.progress(done)


def _set_aside(live: LiveState, m: int, b: int, step: int, total: int) -> None:
    """Stop (:data:`SET_ASIDE`) every pack of ``live`` (B runs flown ``m`` at a time, the last
    pack filled up) in which runs diverged and at most half of its runs fly on, while ``step``
    is in the first half of the ``total`` steps (or none of its own runs flies on): flying
    them again, side by side with others, then costs less than flying on beside the dead."""
    for g in range(live.progress.shape[0]):
        if live.progress[g, STATUS] != OK:
            continue
        own = min(m, b - g * m)  # the pack's runs, not the copies filling it up
        flying = int(np.count_nonzero(live.exits[g, :own, STATUS] == OK))
        if flying < own and 2 * flying <= m and (flying == 0 or 2 * step <= total):
            live.progress[g, STATUS] = SET_ASIDE


def available_cores() -> int:
    """Cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _result(setup: SimulationSetup, rec: Records, live: LiveState, wall: float,
            interrupted: bool) -> SimulationResult:
    """The result of one run from its records and live state."""
    _, _, rec_every = setup.steps()
    step, written, status, agent = (int(v) for v in live.progress)
    kept = (written - 1) * rec_every * setup.dt_s
    inputs = setup.inputs
    if status != OK:
        label = "diverged"
        what = STATUS_NAMES[status]
        if status == DIVERGED_IMPACT:
            what += (f" ({live.impact[agent]:.3g} m/s, more than "
                     f"{inputs.plant.ground.crash_speed_mps:g} m/s)")
        message = (f"diverged at t = {step * setup.dt_s:.4f} s: agent {agent + 1}: {what}; "
                   f"history kept up to t = {kept:.4f} s")
    elif interrupted and step <= setup.steps()[0]:
        label = "interrupted"
        message = (f"interrupted at t = {step * setup.dt_s:.4f} s of {setup.duration_s:g} s; "
                   f"history kept up to t = {kept:.4f} s")
    else:
        label, message = "ok", f"completed {setup.duration_s:g} s"
    k = slice(0, written)
    spec = setup.controller
    attrs = {
        "quadswarm_version": package_version(), "scenario": setup.name,
        "controller": spec.name, "seed": int(setup.seed), "dt_s": float(setup.dt_s),
        "control_period_s": float(setup.control_period_s), "status": label,
        "message": message, **setup.attrs,
    }
    ds = build_dataset(
        time_s=np.arange(written) * rec_every * setup.dt_s, state=rec.state[k],
        control=rec.control[k], desired_attitude=rec.desired_attitude[k],
        rotor_speed=rec.rotor_speed[k], wind_mps=rec.wind[k],
        leader_position_m=rec.leader[k, 0:3], leader_velocity_mps=rec.leader[k, 3:6],
        controller_state=rec.controller[k], controller_var_names=spec.recorded_names,
        formation=setup.formation, attrs=attrs, **_imperfection_records(setup, rec, live, k),
    )
    return SimulationResult(ds, label, message, wall, step)


def _imperfection_records(setup: SimulationSetup, rec: Records, live: LiveState,
                          k: slice) -> dict[str, Any]:
    """The optional ``build_dataset`` arrays of the imperfections that are on."""
    inputs, out = setup.inputs, {}
    if inputs.sensors.on:
        out["measured_state"] = rec.sensed[k]
    if inputs.delivery.on:
        net = inputs.network
        receivers = np.repeat(np.arange(net.ptr.size - 1), np.diff(net.ptr))
        out.update(edges=(receivers, net.idx, inputs.delivery.phase_weight[0]),
                   packet_age=rec.packet_age[k], edge_weight_active=rec.edge_weight[k],
                   pinning_active=rec.pinning[k])
    if inputs.losses.on:
        lost_at = inputs.losses.lost_from * setup.control_period_s
        out.update(agent_active=rec.active[k],
                   loss_time_s=np.where((live.lost > 0) | (live.lost == RETIRED_LOST),
                                        lost_at, np.nan))
    if inputs.plant.rotor_faults.on:
        out["rotor_effectiveness"] = rec.effectiveness[k]
    if inputs.plant.ground.on:
        out.update(ground_contact=rec.contact[k], ground_impact_speed_mps=live.impact.copy())
    return out
