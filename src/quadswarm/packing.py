"""Runs side by side: several runs of one structure flown as one run of all their agents.

A batch of B runs of N agents (:func:`quadswarm.simulator.simulate_batch`) is flown as
⌈B/m⌉ *packed* runs of m·N agents: run j of a pack holds agents j·N … (j+1)·N − 1, its edges
are the block j·E … (j+1)·E − 1 of the packed graph (block-diagonal, so that no agent hears
another run's), its wind series streams follow those of the runs before it. Every part of
the loop that goes agent by agent computes what it computes in the run alone, and the parts
written as loops over lanes (the gathered powers, the sines and cosines, the plant in
``state_layout: lanes``) fill their vectors with the agents of m runs where three agents leave
them mostly empty; what the loop does once per step (the time-only signals, the leader, the
calls) is done once for m runs. The results are those of the runs flown one by one, bit for
bit (``tests/test_packing.py``).

Only what may be packed is: runs whose controller is :attr:`distributed
<quadswarm.controllers.base.Controller.distributed>` with its options (no quantity over all
agents), with any imperfection (sensor noise, the network's delivery, rotor faults, agent
losses, the ground), and equal, bit for bit, in everything that is not per agent, per edge or
per wind stream (the timing, the controller's params, the leader, the gusts, the safety
limits, …). Where one condition fails the batch flies its runs one by one, as before.

A run that diverges leaves its pack at that step: its exit is kept (the pack's
``LiveState.exits``), its agents are no longer checked, and the other runs fly on; each
result is exact (everything up to its end is its own trajectory). What the diverged agents
compute after that (NaN, say) reaches no other run: no edge joins two runs, and a distributed
controller keeps no quantity over all agents.

The table of what is per agent (:data:`INPUT_AXES`, :data:`LIVE_AXES`, :data:`RECORD_AXES`)
names fields by their dotted path in the loop's bundles; a field not named must be equal
across the runs of a pack. A new per-agent field of a bundle must be named here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from .errors import whole_number
from .lanes import Lanes

__all__ = [
    "PACKED_AGENTS",
    "PACKED_LANES",
    "Unpackable",
    "pack_inputs",
    "pack_live",
    "runs_per_pack",
    "unpack",
]

PACKED_AGENTS = 24
"""Agents a pack aims at in the row layout: m = PACKED_AGENTS // N runs side by side (8 runs
of the paper's three agents). Measured in ``docs/performance.md``: packing 2 to 16 runs of
paper-s2 took 0.72-0.8 of the time per agent-step of a run alone; packs of 32 runs were no
faster in rows ("The powers of all agents in one loop, and packs for the lane layout")."""
PACKED_LANES = 96
"""Agents a pack aims at in the lane layout (``state_layout: lanes``; 32 runs of three
agents): LLVM runs the plant's loop over lanes in vector bodies of 32 lanes and leaves fewer
to scalar code, so a pack of 24 agents never reaches its vectors."""

AGENTS, EDGES, RUNS = "agents", "edges", "runs"
"""What a field's axis runs over: the agents of the run, the edges of its graph, or the runs
side by side (one entry a run)."""

INPUT_AXES: dict[str, tuple[str, int]] = {
    "plant.params": (AGENTS, 0),
    "plant.rotor_faults": (AGENTS, 0),
    "controller.state": (AGENTS, 0),
    "controller.work": (AGENTS, 0),
    "controller.nominal": (AGENTS, 0),
    "network.pinning": (AGENTS, 0),
    "network.offsets_m": (AGENTS, 0),
    "network.weight": (EDGES, 0),
    "network.rx": (EDGES, 0),
    "disturbances.gusts.gain": (AGENTS, 0),
    "delivery.phase_weight": (EDGES, 1),
    "delivery.phase_pinning": (AGENTS, 1),
    "losses": (AGENTS, 0),
    "sensors.key": (AGENTS, 0),
    "sensors.agent": (AGENTS, 0),
    "delivery.key": (EDGES, 0),
    "delivery.edge": (EDGES, 0),
}
"""The per-agent and per-edge fields of :class:`~quadswarm.simulator.Inputs` (a path names
every array below it); ``network.ptr``, ``network.idx`` and ``disturbances.wind`` are packed
by :func:`_network` and :func:`_wind`."""
LIVE_AXES: dict[str, tuple[str, int]] = {"links": (EDGES, 0), "progress": ("", 0),
                                         "exits": (RUNS, 0), "": (AGENTS, 0)}
""":class:`~quadswarm.simulator.LiveState`: all per agent but the links (per edge),
``progress`` (the pack's: equal at the start) and ``exits`` (per run)."""
RECORD_AXES: dict[str, tuple[str, int]] = {
    "packet_age": (EDGES, 1), "edge_weight": (EDGES, 1), "leader": ("", 0),
    "controller_offsets": ("", 0), "": (AGENTS, 1)}
""":class:`~quadswarm.simulator.Records`: (n_rec, N, …) per agent, but the edges' records,
the leader's and the recorded offsets (the same for every run of a pack)."""


class Unpackable(ValueError):
    """These runs cannot be flown side by side (the message says why)."""


def runs_per_pack(setups: Sequence[Any], threads: int, pack: int | None = None) -> int:
    """How many runs to fly side by side: at most ``pack`` if given (1: none), else as many as
    make about :data:`PACKED_AGENTS` agents (:data:`PACKED_LANES` in the lane layout), no more
    than keep every thread busy, and spread
    evenly over the packs that takes (9 runs in packs of at most 8: two packs of 5, one filled
    up with a copy); 1 where the runs' controller is not distributed with its options."""
    if pack is not None:
        pack = whole_number(pack, "pack")
    b = len(setups)
    if pack is None:
        n = max(1, setups[0].x0.shape[0])
        aim = PACKED_LANES if isinstance(setups[0].inputs.plant.layout, Lanes) else PACKED_AGENTS
        pack = min(aim // n, math.ceil(b / max(1, threads)))
    if pack < 2 or b < 2:
        return 1
    for s in setups:
        if not s.controller.is_distributed(s.controller_options):
            return 1
    return math.ceil(b / math.ceil(b / pack))  # as many packs, as few copies filling up


def pack_inputs(runs: Sequence[Any]) -> Any:
    """One :class:`~quadswarm.simulator.Inputs` (no run axis) of m runs side by side; raises
    :class:`Unpackable` naming the first field that differs where it must be equal."""
    first = runs[0]
    parts = {}
    for name, value in zip(first._fields, first, strict=True):
        values = [getattr(r, name) for r in runs]
        if name == "network":
            parts[name] = _network(values)
        elif name == "disturbances":
            parts[name] = value._replace(**{
                k: _pack([getattr(v, k) for v in values], f"disturbances.{k}", INPUT_AXES)
                for k in ("gusts", "discrete")}, wind=_wind([v.wind for v in values]))
        else:
            parts[name] = _pack(values, name, INPUT_AXES)
    return type(first)(**parts)


def pack_live(runs: Sequence[Any]) -> Any:
    """One :class:`~quadswarm.simulator.LiveState` of m runs side by side (their progress is
    the pack's, the same for all at the start)."""
    return _pack(list(runs), "", LIVE_AXES)


def unpack(bundle: Any, m: int, j: int, axes: dict[str, tuple[str, int]]) -> Any:
    """Run j of m of a packed bundle (:class:`~quadswarm.simulator.LiveState` with
    :data:`LIVE_AXES`, :class:`~quadswarm.simulator.Records` with :data:`RECORD_AXES`): every
    per-agent and per-edge array cut to its j-th part (views), the rest as it is."""
    return _unpack(bundle, m, j, axes, "")


def _unpack(value: Any, m: int, j: int, axes: dict, path: str) -> Any:
    if isinstance(value, tuple):
        return type(value)(*(_unpack(v, m, j, axes, f"{path}{k}.")
                             for k, v in zip(value._fields, value, strict=True)))
    kind, axis = _axis(path[:-1], axes)
    if not kind or not isinstance(value, np.ndarray) or value.ndim == 0:
        return value
    size = value.shape[axis] // m
    cut = [slice(None)] * value.ndim
    cut[axis] = slice(j * size, (j + 1) * size)
    return value[tuple(cut)]


def _axis(path: str, axes: dict[str, tuple[str, int]]) -> tuple[str, int]:
    """The rule of the longest path in ``axes`` that ``path`` is or lies below."""
    best, rule = -1, ("", 0)
    for key, r in axes.items():
        if (path == key or path.startswith(f"{key}.") or key == "") and len(key) > best:
            best, rule = len(key), r
    return rule


def _pack(values: list, path: str, axes: dict) -> Any:
    first = values[0]
    if isinstance(first, tuple):
        return type(first)(*(
            _pack([getattr(v, k) for v in values], f"{path}.{k}" if path else k, axes)
            for k in first._fields))
    kind, axis = _axis(path, axes)
    arrays = [np.asarray(v) for v in values]
    if not kind or arrays[0].ndim == 0:
        return _equal(values, path)
    for a in arrays[1:]:
        if a.shape != arrays[0].shape or a.dtype != arrays[0].dtype:
            raise Unpackable(f"{path}: shapes differ")
    return np.concatenate(arrays, axis=axis)


def _equal(values: list, path: str) -> Any:
    """The one value of ``values``, which must be equal bit for bit."""
    first = np.asarray(values[0])
    for v in values[1:]:
        a = np.asarray(v)
        if a.shape != first.shape or a.dtype != first.dtype or a.tobytes() != first.tobytes():
            raise Unpackable(f"{path} differs between the runs")
    return values[0]


def _network(nets: list) -> Any:
    """The block-diagonal graph of the runs' graphs (edges by receiver, as each run's)."""
    first = nets[0]
    n, e = first.pinning.shape[0], first.idx.shape[0]
    for net in nets[1:]:
        if net.pinning.shape[0] != n or net.idx.shape[0] != e:
            raise Unpackable("network: sizes differ")
    ptr = np.concatenate([nets[0].ptr[:1]] + [net.ptr[1:] + r * e for r, net in enumerate(nets)])
    idx = np.concatenate([net.idx + r * n for r, net in enumerate(nets)])
    rest = {k: _pack([getattr(net, k) for net in nets], f"network.{k}", INPUT_AXES)
            for k in first._fields if k not in ("ptr", "idx")}
    return first._replace(ptr=ptr.astype(first.ptr.dtype), idx=idx.astype(first.idx.dtype),
                          **rest)


def _wind(winds: list) -> Any:
    """The runs' wind series as the streams of one, run r's streams after those of the runs
    before it (the same number of streams in every pack, whatever the winds)."""
    first = winds[0]
    drag = _equal([w.drag_per_m for w in winds], "disturbances.wind.drag_per_m")
    dt = _equal([w.dt_s for w in winds], "disturbances.wind.dt_s")
    for w in winds[1:]:
        if w.series.shape != first.series.shape or w.stream.shape != first.stream.shape:
            raise Unpackable("disturbances.wind: shapes differ")
    width = first.series.shape[1]
    stream = np.concatenate([np.asarray(w.stream) + r * width for r, w in enumerate(winds)])
    return first._replace(series=np.concatenate([w.series for w in winds], axis=1),
                          stream=stream.astype(first.stream.dtype), drag_per_m=drag, dt_s=dt)
