"""Communication graph and formation geometry (paper section II-A, eqs 18-19, 60-61).

A formation is N ≥ 1 followers and one virtual leader (index 0 in the paper). The graph is a
weighted directed adjacency matrix ``A`` (``a_ij > 0``: follower i receives the state of follower
j), leader pinning weights ``b`` (``b_i > 0``: follower i receives the leader's state), and
formation offsets ``δ_i0`` from the leader in metres. ``δ_ij = δ_i0 − δ_j0`` (eq 61).

For the compiled simulation loop the graph is also stored as compressed sparse rows
(``neighbour_ptr``, ``neighbour_idx``, ``neighbour_weight``), so that the cost of a control step
is linear in the number of edges, and handed to the controllers as a :class:`Network` with what
crossed each edge (:data:`PACKET`, :func:`broadcast`).

How packets cross the edges is the :class:`Delivery` model (``docs/faults.md``): a perfect
network by default, or per directed edge Bernoulli or Gilbert-Elliott packet loss, a fixed and
jittered delay in control periods with in-order delivery, a schedule of graphs, random edge
drop-outs and lost agents. What it carries from one control instant to the next (the packet a
receiver holds, the packets in flight, the channel and link states) is a :class:`Links` value of
the loop's live state.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from . import rng
from ._jit import jit_borrowing, jit_inline
from .vehicle import POS, VEL

__all__ = [
    "LOST_DROP",
    "LOST_REPIN",
    "PACKET",
    "Delivery",
    "Formation",
    "GraphError",
    "Links",
    "Network",
    "broadcast",
    "compose_packet",
    "delivery_model",
    "links_state",
    "adjacent_pairs",
    "chain_graph",
    "grid_graph",
    "grid_offsets",
    "line_offsets",
    "paper_triangle",
    "polygon_offsets",
    "ring_graph",
]


PACKET = np.dtype([("pos", "f8", (3,)), ("vel", "f8", (3,)), ("accel", "f8", (3,)),
                   ("leader", "f8", (3, 3)), ("leader_valid", "?"), ("age", "i8")], align=True)
"""What an agent broadcasts every control period and a neighbour receives: its position ξ [m],
velocity ν [m/s], last commanded acceleration f [m/s²], its estimate of the leader's state
for this instant (rows ξ̂_0 [m], ν̂_0 [m/s], ν̇̂_0 [m/s²]; ``leader_valid`` false when it has
none); ``age`` is how many control periods ago the packet was sent (0: this instant)."""

class Network(NamedTuple):
    """The communication graph as one agent sees it, and what crossed its edges.

    Edges are stored by receiver: the in-neighbours of agent i are ``idx[ptr[i]:ptr[i + 1]]``
    with weights ``weight[...]`` (a_ij); ``pinning[i]`` is b_i; ``offsets_m[i]`` is δ_i0 [m].
    ``rx[k]`` is the last :data:`PACKET` agent i received over edge k (from ``idx[k]``).
    """

    ptr: np.ndarray
    idx: np.ndarray
    weight: np.ndarray
    pinning: np.ndarray
    offsets_m: np.ndarray
    rx: np.ndarray


@jit_inline
def compose_packet(packet, j, sensed, cmd):
    """What agent ``j`` sends at a control instant, into ``packet`` (a :data:`PACKET`): its
    position and velocity as it measures them (``sensed`` (N, 12)), the acceleration it
    commanded last (``cmd.accel``) and the leader estimate it predicted for this instant
    (``cmd.leader_estimate``, ``cmd.leader_estimate_valid``), age 0."""
    for a in range(3):
        packet.pos[a] = sensed[j, POS + a]
        packet.vel[a] = sensed[j, VEL + a]
        packet.accel[a] = cmd.accel[j, a]
        for r in range(3):
            packet.leader[r, a] = cmd.leader_estimate[j, r, a]
    packet.leader_valid = cmd.leader_estimate_valid[j] > 0.5
    packet.age = 0


LOSS_NONE, LOSS_BERNOULLI, LOSS_GILBERT = 0, 1, 2
"""Packet-loss models of :attr:`Delivery.loss`."""
LOST_DROP, LOST_REPIN = 1, 2
"""Values of a lost agent's flag (0: not lost): its receivers drop its edges, or drop them and
listen to the leader instead (b_i += a_ij)."""
RETIRED, RETIRED_LOST = -1, -2
"""Flags of the agents of a run that has ended in a pack whose other runs fly on
(:mod:`quadswarm.packing`): not lost before its end, or lost before it. Every negative flag
is such an agent: no longer checked, nor put on the ground (what it computes no longer
matters, and reaches no other run)."""
NEVER = 2**62
"""A control instant that never comes."""


class Delivery(NamedTuple):
    """How packets cross the edges in one run (``docs/faults.md``); ``on`` False: the perfect
    network (every edge delivers what its sender sends, at every control instant).

    Control instants are counted c = 0, 1, 2, … (t = c × control period); probabilities are
    per control instant and directed edge, drawn from the counter-based generator
    (:mod:`quadswarm.rng`) with the run's key and the edge's index in the run, which every
    edge carries (so that a run flown side by side with others, :mod:`quadswarm.packing`,
    draws what it draws alone).
    """

    on: bool
    """Any imperfection (loss, delay, schedule, drop-outs, lost agents) is modelled."""
    key: np.ndarray
    """(E,) uint64: each edge's run's key of the counter-based generator (one value in a run)."""
    edge: np.ndarray
    """(E,) int: each edge's index in its run (0 … E − 1 in a run alone)."""
    loss: int
    """:data:`LOSS_NONE`, :data:`LOSS_BERNOULLI` or :data:`LOSS_GILBERT`."""
    loss_p: float
    """Bernoulli: probability that a packet is lost; Gilbert-Elliott: P(good → bad)."""
    recover_p: float
    """Gilbert-Elliott: P(bad → good) = 1 / mean burst length."""
    stationary_bad: float
    """Gilbert-Elliott: P(bad) of the stationary chain, the state drawn at c = 0."""
    delay: int
    """Fixed delay D [control periods]."""
    jitter: int
    """Jitter J [control periods]: each packet takes D + U{0, …, J}, delivered in order."""
    topology: bool
    """The edge weights and pinning change in time (schedule, drop-outs, lost agents)."""
    phase_start: np.ndarray
    """(P,) control instant (within a cycle) from which each graph applies; phase 0 (the
    formation's graph) from 0."""
    cycle: int
    """Control instants of one schedule cycle (0: the schedule does not repeat)."""
    phase_weight: np.ndarray
    """(P, E) a_ij of every edge of the union of the graphs in each phase (0: absent)."""
    phase_pinning: np.ndarray
    """(P, N) b_i in each phase."""
    drop_p: float
    """Edge drop-outs: P(up → down) per control instant (0: none)."""
    restore_p: float
    """Edge drop-outs: P(down → up) per control instant."""


class Links(NamedTuple):
    """What the network carries from one control instant to the next (the loop's live state),
    per directed edge k; the packets in flight are a ring of ``Q`` slots per edge, slot s of
    edge k at ``k * Q + s`` (``Q`` = D + J + 1 with a delay, else 0)."""

    held: np.ndarray
    """(E,) :data:`PACKET`: the last packet the receiver got."""
    held_sent: np.ndarray
    """(E,) int: the control instant it was sent."""
    queue: np.ndarray
    """(E Q,) :data:`PACKET` in flight."""
    queue_sent: np.ndarray
    """(E Q,) int: their send instants."""
    queue_arrival: np.ndarray
    """(E Q,) int: their arrival instants (non-decreasing along a ring: in-order delivery)."""
    queue_head: np.ndarray
    """(E,) int: first slot in flight."""
    queue_size: np.ndarray
    """(E,) int: packets in flight."""
    last_arrival: np.ndarray
    """(E,) int: arrival instant of the last packet sent (in-order delivery)."""
    bad: np.ndarray
    """(E,) int: Gilbert-Elliott channel state (1: bad, every packet lost)."""
    up: np.ndarray
    """(E,) int: edge state of the drop-outs (1: up)."""


def perfect_delivery(weights: np.ndarray, pinning: np.ndarray) -> Delivery:
    """The perfect network (``on`` False) of a graph with edge weights ``weights`` (E,)."""
    e = len(weights)
    return Delivery(False, np.zeros(e, np.uint64), np.arange(e, dtype=np.int64), LOSS_NONE, 0.0,
                    0.0, 0.0, 0, 0, False, np.zeros(1, np.int64), 0,
                    np.asarray(weights, float)[None].copy(),
                    np.asarray(pinning, float)[None].copy(), 0.0, 0.0)


def links_state(delivery: Delivery, n_edges: int) -> Links:
    """The initial :class:`Links` of a run (nothing received yet, every link up, queues empty)."""
    q = delivery.delay + delivery.jitter + 1 if delivery.delay + delivery.jitter > 0 else 0
    e = n_edges
    return Links(np.zeros(e, PACKET), np.zeros(e, np.int64), np.zeros(e * q, PACKET),
                 np.zeros(e * q, np.int64), np.zeros(e * q, np.int64), np.zeros(e, np.int64),
                 np.zeros(e, np.int64), np.zeros(e, np.int64), np.zeros(e, np.int64),
                 np.ones(e, np.int64))


@jit_inline
def broadcast(network, delivery, links, lost, sensed, cmd, c):
    """Deliver this control instant's packets (instant ``c``) into ``network.rx``: over the
    perfect network (:func:`deliver_perfect`), or with :class:`Delivery` on
    (:func:`deliver`). Two calls, so that the perfect network's carries only the arrays it
    reads (numba passes every array of a bundle as 7 to 11 machine arguments)."""
    if delivery.on:
        deliver(network, delivery, links, lost, sensed, cmd, c)
    else:
        deliver_perfect(network, sensed, cmd)


@jit_borrowing
def deliver_perfect(network, sensed, cmd):
    """The perfect network: every edge delivers what its sender sends now
    (:func:`compose_packet`, age 0)."""
    ptr, idx = network.ptr, network.idx
    for i in range(ptr.shape[0] - 1):
        for k in range(ptr[i], ptr[i + 1]):
            compose_packet(network.rx[k], idx[k], sensed, cmd)


@jit_borrowing
def deliver(network, delivery, links, lost, sensed, cmd, c):
    """:func:`broadcast` with :class:`Delivery` on: the edge weights and pinning of this
    instant are set (:func:`active_graph`); every sender that is not lost (``lost[j]`` = 0)
    sends over every edge that is up; a packet is lost by the loss model or travels D + jitter
    control periods (in order); the receiver keeps the last packet that arrived, and ``rx[k]``
    is that packet with ``age`` = c − its send instant. At c = 0 every receiver starts with the
    senders' packets of that instant (the agents know each other's start).
    """
    idx = network.idx
    n_edges = idx.shape[0]
    if c == 0:
        for k in range(n_edges):
            compose_packet(links.held[k], idx[k], sensed, cmd)
            links.held_sent[k] = 0
    if delivery.drop_p > 0.0:
        edge_dropouts(delivery, links, c)
    if delivery.topology:
        active_graph(network, delivery, links, lost, c)
    q = delivery.delay + delivery.jitter + 1 if delivery.delay + delivery.jitter > 0 else 0
    for k in range(n_edges):
        j = idx[k]
        gone = packet_lost(delivery, links, c, k)  # the channel evolves whether or not j sends
        if lost[j] == 0 and links.up[k] == 1 and not gone:
            if q == 0:
                compose_packet(links.held[k], j, sensed, cmd)
                links.held_sent[k] = c
            else:
                send(delivery, links, sensed, cmd, c, k, j, q)
        if q > 0:
            receive(links, c, k, q)
        copy_record(network.rx, k, links.held, k)
        network.rx[k].age = c - links.held_sent[k]


@jit_inline
def packet_lost(delivery, links, c, k):
    """Whether the packet sent over edge ``k`` at instant ``c`` is lost (Bernoulli: with
    probability p; Gilbert-Elliott: when the channel, advanced one instant, is bad)."""
    if delivery.loss == LOSS_BERNOULLI:
        return rng.uniform(delivery.key[k], c, rng.LOSS, delivery.edge[k]) < delivery.loss_p
    if delivery.loss == LOSS_GILBERT:
        u = rng.uniform(delivery.key[k], c, rng.GILBERT, delivery.edge[k])
        if c == 0:
            links.bad[k] = 1 if u < delivery.stationary_bad else 0
        elif links.bad[k] == 1:
            if u < delivery.recover_p:
                links.bad[k] = 0
        elif u < delivery.loss_p:
            links.bad[k] = 1
        return links.bad[k] == 1
    return False


@jit_inline
def send(delivery, links, sensed, cmd, c, k, j, q):
    """Put agent ``j``'s packet of instant ``c`` in flight over edge ``k``: it arrives after
    D + U{0, …, J} control periods, but never before the packet sent ahead of it."""
    d = delivery.delay
    if delivery.jitter > 0:
        u = rng.uniform(delivery.key[k], c, rng.DELAY, delivery.edge[k])
        d += int(u * (delivery.jitter + 1))
    arrival = max(c + d, links.last_arrival[k])
    links.last_arrival[k] = arrival
    slot = k * q + (links.queue_head[k] + links.queue_size[k]) % q
    compose_packet(links.queue[slot], j, sensed, cmd)
    links.queue_sent[slot] = c
    links.queue_arrival[slot] = arrival
    links.queue_size[k] += 1


@jit_inline
def receive(links, c, k, q):
    """Deliver the packets of edge ``k`` that have arrived by instant ``c``: the receiver keeps
    the newest (they arrive in order)."""
    while links.queue_size[k] > 0:
        slot = k * q + links.queue_head[k]
        if links.queue_arrival[slot] > c:
            return
        copy_record(links.held, k, links.queue, slot)
        links.held_sent[k] = links.queue_sent[slot]
        links.queue_head[k] = (links.queue_head[k] + 1) % q
        links.queue_size[k] -= 1


@jit_inline
def edge_dropouts(delivery, links, c):
    """Advance every edge's up/down state by one control instant (all up at c = 0)."""
    for k in range(links.up.shape[0]):
        if c == 0:
            links.up[k] = 1
            continue
        u = rng.uniform(delivery.key[k], c, rng.DROPOUT, delivery.edge[k])
        if links.up[k] == 1:
            if u < delivery.drop_p:
                links.up[k] = 0
        elif u < delivery.restore_p:
            links.up[k] = 1


@jit_inline
def current_phase(delivery, c):
    """The schedule's graph at control instant ``c``."""
    cc = c % delivery.cycle if delivery.cycle > 0 else c
    phase = 0
    for p in range(1, delivery.phase_start.shape[0]):
        if cc >= delivery.phase_start[p]:
            phase = p
    return phase


@jit_borrowing
def active_graph(network, delivery, links, lost, c):
    """The weights and pinning in effect at instant ``c``, into ``network.weight`` and
    ``network.pinning``: the schedule's graph, without the edges that are down and those of
    lost senders (whose receivers listen to the leader instead when the flag says
    :data:`LOST_REPIN`). A receiver left with no edge and no pinning keeps the edges of the
    graph in effect (with the last packets it got: their age says how old)."""
    phase = current_phase(delivery, c)
    ptr, idx = network.ptr, network.idx
    for i in range(ptr.shape[0] - 1):
        pin = delivery.phase_pinning[phase, i]
        total = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            w = delivery.phase_weight[phase, k]
            j = idx[k]
            if lost[j] == LOST_REPIN:
                pin += w
            if lost[j] != 0 or links.up[k] == 0:
                w = 0.0
            network.weight[k] = w
            total += w
        network.pinning[i] = pin
        if total == 0.0 and pin == 0.0:
            for k in range(ptr[i], ptr[i + 1]):
                network.weight[k] = delivery.phase_weight[phase, k]


@jit_inline
def copy_record(dst, i, src, j):
    """``dst[i] = src[j]`` for 1-D arrays of one record type, byte by byte (whatever fields
    the record has)."""
    width = dst.itemsize
    d, s = dst.view(np.uint8), src.view(np.uint8)
    for b in range(width):
        d[i * width + b] = s[j * width + b]


def delivery_model(formation: Formation, *, key: int = 0, loss: str | None = None,
                   loss_rate: float = 0.0, mean_burst_length: float = 1.0, delay: int = 0,
                   jitter: int = 0, phases: Sequence[tuple[np.ndarray, np.ndarray]] = (),
                   phase_start: Sequence[int] = (), cycle: int = 0, drop_p: float = 0.0,
                   restore_p: float = 1.0, agents_lost: bool = False,
                   on: bool = False) -> tuple[Network, Delivery]:
    """The :class:`Network` and :class:`Delivery` of a run.

    Parameters
    ----------
    formation : Formation
        The formation's graph (phase 0, from t = 0).
    key : int
        The run's key of the counter-based generator (:mod:`quadswarm.rng`).
    loss : {None, "bernoulli", "gilbert-elliott"}
        Packet-loss model; ``loss_rate`` is the long-run fraction of packets lost per edge and
        ``mean_burst_length`` (Gilbert-Elliott) the mean number of consecutive lost packets:
        P(good → bad) = r / ((1 − r) L), P(bad → good) = 1 / L.
    delay, jitter : int
        Fixed delay D and jitter J [control periods].
    phases, phase_start : sequences
        The scheduled graphs ((adjacency, pinning) pairs) and the control instants from which
        each applies (within a cycle of ``cycle`` instants; 0: no repetition).
    drop_p, restore_p : float
        Edge drop-outs: P(up → down) and P(down → up) per control instant.
    agents_lost : bool
        Some agent is lost during the run (its edges change).
    on : bool
        Model the network even if nothing above is imperfect (a network section was given).
    """
    network, weights, pinning = union_network(formation, phases)
    if not (on or loss or delay or jitter or len(phases) or drop_p > 0 or agents_lost):
        return network, perfect_delivery(network.weight, network.pinning)
    model, p, recover, stationary = LOSS_NONE, 0.0, 0.0, 0.0
    if loss == "bernoulli":
        model, p = LOSS_BERNOULLI, float(loss_rate)
    elif loss == "gilbert-elliott":
        model, recover = LOSS_GILBERT, 1.0 / mean_burst_length
        p = loss_rate / ((1.0 - loss_rate) * mean_burst_length)
        stationary = float(loss_rate)
    starts = np.array([0, *phase_start], dtype=np.int64)
    topology = bool(len(phases) or drop_p > 0 or agents_lost)
    e = network.idx.size
    return network, Delivery(True, np.full(e, key, np.uint64), np.arange(e, dtype=np.int64),
                             model, p, recover, stationary, int(delay), int(jitter), topology,
                             starts, int(cycle), weights, pinning, float(drop_p),
                             float(restore_p))


def union_network(formation: Formation, phases: Sequence[tuple[np.ndarray, np.ndarray]]
                  ) -> tuple[Network, np.ndarray, np.ndarray]:
    """The network over the union of the edges of the formation's graph and of ``phases``
    ((adjacency, pinning) pairs), and the (P, E) weights and (P, N) pinning of each phase
    (phase 0: the formation's own graph). Without phases it is the formation's network."""
    graphs = [(formation.adjacency, formation.pinning), *phases]
    pattern = np.zeros_like(formation.adjacency, dtype=bool)
    for a, _ in graphs:
        pattern |= np.asarray(a) > 0
    rows, cols = np.nonzero(pattern)
    ptr = np.zeros(pattern.shape[0] + 1, dtype=np.int64)
    np.add.at(ptr, rows + 1, 1)
    weights = np.array([np.asarray(a, float)[rows, cols] for a, _ in graphs])
    pinning = np.array([np.asarray(b, float) for _, b in graphs])
    network = Network(np.cumsum(ptr), cols.astype(np.int64), weights[0].copy(),
                      pinning[0].copy(), np.array(formation.offsets_m),
                      np.zeros(cols.size, PACKET))
    return network, weights, pinning


class GraphError(ValueError):
    """A graph or formation that cannot be simulated (wrong sizes, negative weights, ...)."""


@dataclass(frozen=True)
class Formation:
    """Leader-follower formation: graph ``(A, b)`` and offsets ``δ_i0``.

    Parameters
    ----------
    adjacency : (N, N) array
        ``a_ij ≥ 0``, weight with which follower i listens to follower j; zero diagonal.
    pinning : (N,) array
        ``b_i ≥ 0``, weight with which follower i listens to the leader (matrix B = diag(b)).
    offsets_m : (N, 3) array
        Desired position of follower i relative to the leader, ``δ_i0`` [m].
    """

    adjacency: np.ndarray
    pinning: np.ndarray
    offsets_m: np.ndarray
    neighbour_ptr: np.ndarray = field(init=False, repr=False)
    neighbour_idx: np.ndarray = field(init=False, repr=False)
    neighbour_weight: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        a = np.array(self.adjacency, dtype=float, ndmin=2)
        b = np.array(self.pinning, dtype=float, ndmin=1)
        d = np.array(self.offsets_m, dtype=float, ndmin=2)
        _validate(a, b, d)
        for name, value in (("adjacency", a), ("pinning", b), ("offsets_m", d)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        rows, cols = np.nonzero(a)
        ptr = np.zeros(a.shape[0] + 1, dtype=np.int64)
        np.add.at(ptr, rows + 1, 1)
        object.__setattr__(self, "neighbour_ptr", np.cumsum(ptr))
        object.__setattr__(self, "neighbour_idx", cols.astype(np.int64))
        object.__setattr__(self, "neighbour_weight", a[rows, cols].copy())

    def network(self) -> Network:
        """The graph as the compiled loop hands it to the controllers (empty packets)."""
        return Network(self.neighbour_ptr, self.neighbour_idx, self.neighbour_weight,
                       np.array(self.pinning), np.array(self.offsets_m),
                       np.zeros(self.n_edges, PACKET))

    @property
    def n_agents(self) -> int:
        """Number of followers N."""
        return self.adjacency.shape[0]

    @property
    def n_edges(self) -> int:
        """Number of follower-to-follower edges (non-zero ``a_ij``)."""
        return int(self.neighbour_idx.size)

    @property
    def degree(self) -> np.ndarray:
        """In-degree matrix D = diag(Σ_j a_ij) (section II-A)."""
        return np.diag(self.adjacency.sum(axis=1))

    @property
    def laplacian(self) -> np.ndarray:
        """Laplacian L = D − A (section II-A, eq 60)."""
        return self.degree - self.adjacency

    @property
    def leader_matrix(self) -> np.ndarray:
        """Leader access matrix B = diag(b_1, …, b_N) (section II-A)."""
        return np.diag(self.pinning)

    @property
    def relative_offsets_m(self) -> np.ndarray:
        """``δ_ij = δ_i0 − δ_j0`` as an (N, N, 3) array [m] (eq 61)."""
        return self.offsets_m[:, None, :] - self.offsets_m[None, :, :]


WEIGHT_SUM_MAX = 1e100
"""Bound on a follower's sum of weights Σ_j a_ij + b_i (and on its inverse): far beyond any
graph in use, and far from where the neighbour sums or 1/d_i would overflow."""


def _validate(a: np.ndarray, b: np.ndarray, d: np.ndarray) -> None:
    n = a.shape[0]
    if n < 1:
        raise GraphError("a formation needs at least one follower")
    if a.shape != (n, n):
        raise GraphError(f"adjacency must be square (N x N), got shape {a.shape}")
    if b.shape != (n,):
        raise GraphError(f"pinning must have one weight per follower ({n}), got shape {b.shape}")
    if d.shape != (n, 3):
        raise GraphError(f"offsets must be one (x, y, z) per follower ({n}x3), got {d.shape}")
    for name, value in (("adjacency", a), ("pinning", b), ("offsets", d)):
        if not np.all(np.isfinite(value)):
            raise GraphError(f"{name} contains a non-finite value")
    if np.any(a < 0) or np.any(b < 0):
        raise GraphError("graph weights must be non-negative")
    if np.any(np.diag(a) != 0):
        raise GraphError("adjacency must have a zero diagonal (no self-loops)")
    with np.errstate(over="ignore"):
        degree = a.sum(axis=1) + b  # d_i + b_i: the consensus laws divide by it
    bad = np.flatnonzero((degree > WEIGHT_SUM_MAX) | ((degree > 0) & (degree < 1 / WEIGHT_SUM_MAX)))
    if bad.size:
        i = int(bad[0])
        raise GraphError(f"the weights into follower {i + 1} sum to {degree[i]:.3g} (Σ_j a_ij + "
                         f"b_i): keep every such sum within [{1 / WEIGHT_SUM_MAX:g}, "
                         f"{WEIGHT_SUM_MAX:g}], so that the consensus sums and their inverse stay "
                         "finite")
    unreachable = _unreachable_from_leader(a, b)
    if unreachable:
        names = ", ".join(str(i + 1) for i in unreachable)
        raise GraphError(
            f"follower(s) {names} have no directed path from the leader: "
            "they cannot track it (give them a pinning weight or a neighbour that has one)"
        )


def _unreachable_from_leader(a: np.ndarray, b: np.ndarray) -> list[int]:
    """Followers with no directed information path from the leader (breadth-first search)."""
    reached = b > 0
    frontier = list(np.flatnonzero(reached))
    listeners = [np.flatnonzero(a[:, j] > 0) for j in range(a.shape[0])]
    while frontier:
        j = frontier.pop()
        for i in listeners[j]:
            if not reached[i]:
                reached[i] = True
                frontier.append(i)
    return [int(i) for i in np.flatnonzero(~reached)]


def adjacent_pairs(offsets_m: np.ndarray, rtol: float = 1e-6) -> list[tuple[int, int]]:
    """Follower pairs adjacent in the formation shape (nearest-neighbour spacing).

    A pair (i, j), i < j, is adjacent when its target distance ``|δ_i0 − δ_j0|`` equals the
    smallest non-zero target distance of the formation (within ``rtol``). For the paper's
    triangle these are the three sides (3 m); for a polygon the sides; for a grid the
    lattice neighbours.

    Parameters
    ----------
    offsets_m : (N, 3) array
        Formation offsets δ_i0 [m].
    rtol : float
        Relative tolerance on the spacing.

    Returns
    -------
    list of (int, int)
        Zero-based index pairs; empty for a single follower.
    """
    d = np.asarray(offsets_m, dtype=float)
    n = d.shape[0]
    if n < 2:
        return []
    iu, ju = np.triu_indices(n, k=1)
    dist = np.linalg.norm(d[iu] - d[ju], axis=1)
    positive = dist[dist > 0]
    if positive.size == 0:
        return []
    spacing = positive.min()
    keep = np.abs(dist - spacing) <= rtol * spacing
    return [(int(i), int(j)) for i, j in zip(iu[keep], ju[keep], strict=True)]


# --- common shapes and graphs -------------------------------------------------------------


def paper_triangle() -> Formation:
    """The paper's formation: chain leader → 1 → 2 → 3, equilateral triangle of side 3 m.

    Adjacency of eq 60; offsets of eq 61. B is not printed in the paper: agent 1 has no
    follower neighbour, so b_1 > 0 is required; the default B = diag(1, 0, 0) (paper-notes §2).
    """
    r = np.sqrt(3.0)
    offsets = np.array(
        [
            [0.0, r, 0.0],
            [r * np.cos(5 * np.pi / 6), r * np.sin(-np.pi / 6), 0.0],
            [r * np.cos(-np.pi / 6), r * np.sin(-np.pi / 6), 0.0],
        ]
    )
    return Formation(chain_graph(3), np.array([1.0, 0.0, 0.0]), offsets)


def chain_graph(n: int) -> np.ndarray:
    """Adjacency of a directed chain: follower i listens to follower i − 1."""
    return np.eye(n, k=-1)


def ring_graph(n: int, bidirectional: bool = True) -> np.ndarray:
    """Adjacency of a ring: each follower listens to its successor (and predecessor)."""
    a = np.roll(np.eye(n), 1, axis=1)
    if bidirectional:
        a = a + a.T
    np.fill_diagonal(a, 0.0)
    return np.minimum(a, 1.0) if n > 1 else np.zeros((1, 1))


def polygon_offsets(n: int, radius_m: float, phase_rad: float = np.pi / 2) -> np.ndarray:
    """Regular n-gon of circumradius ``radius_m`` around the leader, in the horizontal plane."""
    ang = phase_rad + 2 * np.pi * np.arange(n) / n
    return np.column_stack([radius_m * np.cos(ang), radius_m * np.sin(ang), np.zeros(n)])


def line_offsets(n: int, spacing_m: float, heading_rad: float = np.pi / 2) -> np.ndarray:
    """n followers on a horizontal line through the leader, centred on it."""
    s = (np.arange(n) - (n - 1) / 2) * spacing_m
    return np.column_stack([s * np.cos(heading_rad), s * np.sin(heading_rad), np.zeros(n)])


def grid_offsets(n: int, spacing_m: float, columns: int | None = None) -> np.ndarray:
    """n followers on a horizontal square grid centred on the leader, row by row."""
    cols = columns or int(np.ceil(np.sqrt(n)))
    rows = int(np.ceil(n / cols))
    k = np.arange(n)
    x = (k % cols - (cols - 1) / 2) * spacing_m
    y = (k // cols - (rows - 1) / 2) * spacing_m
    return np.column_stack([x, y, np.zeros(n)])


def grid_graph(n: int, columns: int | None = None) -> np.ndarray:
    """Bidirectional 4-neighbour lattice adjacency matching :func:`grid_offsets`."""
    cols = columns or int(np.ceil(np.sqrt(n)))
    a = np.zeros((n, n))
    for k in range(n):
        if k % cols + 1 < cols and k + 1 < n:
            a[k, k + 1] = a[k + 1, k] = 1.0
        if k + cols < n:
            a[k, k + cols] = a[k + cols, k] = 1.0
    return a
