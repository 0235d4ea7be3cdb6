"""Communication graph and formation geometry (paper section II-A, eqs 18-19, 60-61).

A formation is N ≥ 1 followers and one virtual leader (index 0 in the paper). The graph is a
weighted directed adjacency matrix ``A`` (``a_ij > 0``: follower i receives the state of follower
j), leader pinning weights ``b`` (``b_i > 0``: follower i receives the leader's state), and
formation offsets ``δ_i0`` from the leader in metres. ``δ_ij = δ_i0 − δ_j0`` (eq 61).

For the compiled simulation loop the graph is also stored as compressed sparse rows
(``neighbour_ptr``, ``neighbour_idx``, ``neighbour_weight``), so that the cost of a control step
is linear in the number of edges, and handed to the controllers as a :class:`Network` with what
crossed each edge (:data:`PACKET`, :func:`broadcast`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from ._jit import jit, jit_inline
from .vehicle import POS, VEL

__all__ = [
    "PACKET",
    "Formation",
    "GraphError",
    "Network",
    "broadcast",
    "compose_packet",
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


@jit
def broadcast(network, sensed, cmd):
    """A perfect network: at this control instant every edge delivers what its sender sends
    (:func:`compose_packet`)."""
    for i in range(network.ptr.shape[0] - 1):
        for k in range(network.ptr[i], network.ptr[i + 1]):
            compose_packet(network.rx[k], network.idx[k], sensed, cmd)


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
