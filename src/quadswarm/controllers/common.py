"""Pieces shared by the formation controllers: the options they all have, the information
model (what an agent's law is computed from: :func:`formation_pass`, the distributed leader
estimate, consensus errors, neighbour accelerations), thrust/attitude extraction (eq 33) with its
guards and caps, the attitude command filter, the nominal coupling, and the record fields they
rely on.

Information model. Agent i's command is computed from its own measured state (``sensed[i]``),
the packets it received over its incoming edges (``network.rx[k]``, :data:`~..graph.PACKET`),
the leader's state only if it is pinned (b_i > 0), its own nominal model and its own
controller state; nothing else (``tests/test_information.py`` checks it by poisoning all the
rest with NaN). The one exception is the idealized ``neighbour_acceleration: solve``, which
reads every agent's commanded f (a graph-wide linear solve no network can compute).

Every controller has the same compiled step signature (:data:`~.base.STEP_PARAMETERS`). The
nominal model a controller sees per agent is a :data:`~.base.NOMINAL` record: the controller
never sees the plant's true (uncertain) values.

Shared record fields: a formation controller's ``params`` start with :data:`COMMON_PARAMS`,
its ``state`` with :data:`COMMON_STATE` and its ``work`` with :data:`COMMON_WORK`; the
compiled helpers below read them by name (``p.tilt_max``, ``cs[i].f``, ``work[i].e1``), so a
controller that uses a helper and lacks its field fails to compile, naming the field.
"""

from __future__ import annotations

import hashlib
import math
import warnings
from collections.abc import Callable
from typing import Annotated, Literal, NamedTuple

import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg
from pydantic import Field

from .._jit import jit_borrowing, jit_inline
from ..elementary import asin, atan2
from ..errors import ScenarioWarning
from ..vehicle import ATT, POS, RATE, VEL
from .base import ControllerOptions

ACCEL_SOLVE, ACCEL_DELAYED, ACCEL_ZERO = 0, 1, 2
ACCEL_SOURCES = {"solve": ACCEL_SOLVE, "delayed": ACCEL_DELAYED, "zero": ACCEL_ZERO}
REFERENCE_ESTIMATE, REFERENCE_CONSENSUS = 0, 1
REFERENCES = {"leader-estimate": REFERENCE_ESTIMATE, "consensus": REFERENCE_CONSENSUS}

# --- option types and the options every formation controller has -----------------------------

NeighbourAcceleration = Literal["solve", "delayed", "zero"]
FormationReference = Literal["leader-estimate", "consensus"]
NonNeg = Annotated[float, Field(ge=0)]
Pos = Annotated[float, Field(gt=0)]
NonNegGain3 = NonNeg | tuple[NonNeg, NonNeg, NonNeg]
"""A gain ≥ 0, one value for all three axes (or angles) or one per axis."""
PosGain3 = Pos | tuple[Pos, Pos, Pos]
"""A gain > 0, one value for all three axes (or angles) or one per axis."""
TiltDeg = Annotated[float, Field(gt=0, lt=90)]
"""A tilt limit in degrees, 0 < θ < 90."""


class CommonOptions(ControllerOptions):
    """Options every formation controller has: the information model (formation reference,
    leader-estimate gain, source of the neighbours' accelerations and the Gauss-Seidel solve
    of the idealized ``solve``), the η_d command filter, the guards and caps of eq 33, the
    torque cap and ψ_d. A controller's options model inherits them and overrides only the
    defaults that differ (e.g. the baselines' thrust and tilt caps)."""

    formation_reference: FormationReference = Field(
        "leader-estimate", description="what the law tracks: the agent's own distributed "
        "estimate of the leader's state plus its offset (every agent as if pinned; holds on "
        "any graph with a spanning tree), or the consensus error of eq 18 over the "
        "neighbours' broadcast positions (the paper; fails on ill-conditioned graphs, "
        "docs/graphs.md)")
    leader_estimate_gain: float = Field(
        0.5, gt=0, le=1, description="g of the leader estimate: fraction of the way from the "
        "agent's own prediction to its neighbours' weighted mean estimate per control period")
    attitude_filter_omega_rad_s: float = Field(
        100.0, gt=0, description="natural frequency of the η_d command filter [rad/s]")
    attitude_filter_zeta: float = Field(1.0, gt=0, description="damping of the η_d filter")
    neighbour_acceleration: NeighbourAcceleration = Field(
        "delayed", description="with formation_reference consensus, the source of ν̇_j in eq "
        "32: the f_j the neighbours broadcast at the previous control instant, zero, or the "
        "idealized centralized solve of the same instant's f_j")
    vertical_accel_floor_mps2: float | None = Field(
        1.0, description="floor on f_z + g in eq 33 [m/s²]; null = no guard")
    tilt_max_deg: TiltDeg | None = Field(None, description="tilt limit of the thrust "
                                         "direction [deg]; null = none (the paper)")
    thrust_max_N: Pos | None = Field(
        None, description="thrust cap [N], thrust direction kept; null = none")
    torque_max_Nm: PosGain3 | None = Field(
        None, description="torque cap [N m], one value or per angle φ, θ, ψ; null = none")
    yaw_reference_rad: float = Field(0.0, description="ψ_d (the paper: 0)")
    solve_max_sweeps: int = Field(
        1000, ge=1, description="most Gauss-Seidel sweeps for ν̇_j per control step; a graph "
        "that needs more from a cold start is refused when the scenario is built")
    solve_tolerance: float = Field(1e-12, gt=0, description="relative tolerance of that solve")


# --- record fields ------------------------------------------------------------------------------

COMMON_PARAMS = (
    ("filter", (2, 3)), ("omega_n", float), ("zeta", float), ("accel_mode", int),
    ("vfloor", float), ("tilt_guard", bool), ("tilt_max", float), ("tan_tilt_max", float),
    ("thrust_max", float), ("torque_max", 3), ("psi_d", float), ("sin_psi_d", float),
    ("cos_psi_d", float), ("sweeps", int), ("tol", float), ("reference", int),
    ("estimate_gain", float),
)
"""First params fields of every formation controller (values from :func:`common_values`):
command filter [Φ | Γ], ω_n [rad/s], ζ, ν̇_j source, eq 33 floor on f_z + g [m/s²] (−inf:
none), tilt guard, its limit [rad] and the limit's tangent, thrust cap [N] and torque caps
[N m] (+inf: none), ψ_d [rad] with its sine and cosine (constants of a run, taken once when it
is built, not at every control instant), Gauss-Seidel sweeps and tolerance, formation
reference and leader-estimate gain."""
COMMON_STATE = (("filter_pos", 3), ("filter_vel", 3), ("f", 3), ("leader_est", (3, 3)),
                ("leader_est_valid", float))
"""First state fields: the η_d command filter (position, rate), the last commanded f, and the
agent's leader estimate predicted to the next control instant (rows ξ̂_0, ν̂_0, ν̇̂_0; valid
1.0 once it has one)."""
COMMON_WORK = (("own", 3), ("deg", float), ("e1", 3), ("de1", 3), ("nu_ref", 3),
               ("lead_acc", 3), ("leader_ref", (3, 3)), ("limited", float))
"""First work fields: the agent's own part of f, and what :func:`formation_pass` fills: d_i,
e1, ė1, the velocity reference Σ_j a_ij ν_j + b_i ν_0, the leader-acceleration term b_i ν̇_0
of eq 32 (both with the estimate in place of the leader and d_i = 1 under
``leader-estimate``), the leader state the agent uses at this instant, and whether
:func:`thrust_commands` limited its eq 33 command (1.0) or not (0.0)."""

XYZ, ANGLES = ("x", "y", "z"), ("phi", "theta", "psi")
"""Suffixes of per-axis and per-angle entries."""


def record_entries(*fields: tuple[str, str, tuple[str, ...]]) -> list[tuple[str, str, int]]:
    """``(f"{label}_{suffix}", field, k)`` for every entry of the ``(field, label, suffixes)``
    given: a controller's ``recorded`` list."""
    return [(f"{label}_{s}", name, k) for name, label, suffixes in fields
            for k, s in enumerate(suffixes)]


COMMON_RECORDED = record_entries(("leader_est", "leader_est", XYZ))
"""Recorded state entries every formation controller adds to its own: the position row of its
leader estimate ξ̂_0 as predicted for the recorded instant (zero under ``consensus``)."""


def common_values(options: CommonOptions, period_s: float) -> dict[str, object]:
    """The values of :data:`COMMON_PARAMS` from a controller's options."""
    o = options
    tilt = 0.0 if o.tilt_max_deg is None else math.radians(o.tilt_max_deg)
    return dict(
        filter=command_filter_matrices(o.attitude_filter_omega_rad_s, o.attitude_filter_zeta,
                                       period_s),
        omega_n=o.attitude_filter_omega_rad_s, zeta=o.attitude_filter_zeta,
        # tracking the leader estimate involves no neighbour terms: nothing to add to f
        accel_mode=ACCEL_SOURCES[o.neighbour_acceleration] if uses_consensus(o) else ACCEL_ZERO,
        vfloor=-math.inf if o.vertical_accel_floor_mps2 is None else o.vertical_accel_floor_mps2,
        tilt_guard=o.tilt_max_deg is not None, tilt_max=tilt,
        tan_tilt_max=math.tan(tilt),
        thrust_max=math.inf if o.thrust_max_N is None else o.thrust_max_N,
        torque_max=math.inf if o.torque_max_Nm is None else o.torque_max_Nm,
        psi_d=o.yaw_reference_rad, sin_psi_d=math.sin(o.yaw_reference_rad),
        cos_psi_d=math.cos(o.yaw_reference_rad), sweeps=o.solve_max_sweeps,
        tol=o.solve_tolerance,
        reference=REFERENCES[o.formation_reference], estimate_gain=o.leader_estimate_gain,
    )


def filter_at(x0: np.ndarray) -> dict[str, np.ndarray]:
    """Initial state values that start the η_d command filter at the measured attitude and
    rates of ``x0`` (N, 12)."""
    return {"filter_pos": x0[:, ATT : ATT + 3], "filter_vel": x0[:, RATE : RATE + 3]}


# --- outer loop: what the law is computed from (the information model) -------------------------


def uses_consensus(options: CommonOptions) -> bool:
    """Whether the options compute the law from the consensus error of eq 18 (and so need the
    neighbours' accelerations) rather than from the agent's leader estimate."""
    return options.formation_reference == "consensus"


def distributed(options: CommonOptions) -> bool:
    """Whether these options keep every agent to what crosses the graph's edges (the
    controllers' ``distributed``): all but the idealized ``neighbour_acceleration: solve`` of
    the consensus law, a graph-wide system with one stopping test over all agents."""
    return not (uses_consensus(options) and options.neighbour_acceleration == "solve")


@jit_inline
def formation_errors(i, x, leader, network, e1, de1, nu_ref):
    """Consensus formation error of eq 18 for agent ``i`` and the neighbour velocity sum.

    Fills ``e1`` = Σ_j a_ij (ξ_i − ξ_j − δ_ij) + b_i (ξ_i − ξ_0 − δ_i0), ``de1`` its time
    derivative, and ``nu_ref`` = Σ_j a_ij ν_j + b_i ν_0 (eq 22), the neighbours' ξ_j, ν_j as
    received over the edges (``network.rx``), δ_ij = δ_i0 − δ_j0 (eq 61). Only relative
    quantities enter the neighbour terms, and the leader's state (``leader`` rows ξ_0, ν_0,
    ν̇_0) is read only by a pinned agent (b_i > 0). Returns d_i = Σ_j a_ij + b_i.
    """
    offsets, rx = network.offsets_m, network.rx
    b = network.pinning[i]
    d = b
    for a in range(3):
        e1[a] = 0.0
        de1[a] = 0.0
        nu_ref[a] = 0.0
    if b > 0.0:
        for a in range(3):
            e1[a] = b * (x[i, POS + a] - leader[0, a] - offsets[i, a])
            de1[a] = b * (x[i, VEL + a] - leader[1, a])
            nu_ref[a] = b * leader[1, a]
    for k in range(network.ptr[i], network.ptr[i + 1]):
        j, aij = network.idx[k], network.weight[k]
        d += aij
        for a in range(3):
            e1[a] += aij * ((x[i, POS + a] - rx[k].pos[a]) - (offsets[i, a] - offsets[j, a]))
            de1[a] += aij * (x[i, VEL + a] - rx[k].vel[a])
            nu_ref[a] += aij * rx[k].vel[a]
    return d


@jit_borrowing
def consensus_pass(x, leader, network, work):
    """:func:`formation_errors` for all agents into their ``work`` records (``e1``, ``de1``,
    ``nu_ref`` and d_i in ``deg``), and the leader term b_i ν̇_0 of eq 32 into ``lead_acc``
    (zero for an unpinned agent, which never reads the leader)."""
    for i in range(x.shape[0]):
        wi = work[i]
        wi.deg = formation_errors(i, x, leader, network, wi.e1, wi.de1, wi.nu_ref)
        b = network.pinning[i]
        for a in range(3):
            wi.lead_acc[a] = b * leader[2, a] if b > 0.0 else 0.0


@jit_inline
def predict_leader(z, tau, out):
    """Leader state rows (ξ, ν, ν̇) ``z`` advanced by ``tau`` [s] at constant acceleration, into
    ``out`` (may be ``z`` itself)."""
    for a in range(3):
        out[0, a] = z[0, a] + tau * z[1, a] + 0.5 * tau * tau * z[2, a]
        out[1, a] = z[1, a] + tau * z[2, a]
        out[2, a] = z[2, a]


@jit_inline
def leader_estimate_pass(period, x, leader, network, gain, cs, work, cmd):
    """:func:`leader_estimates` with the arrays of ``network`` and ``cmd`` it reads (inlined:
    a call passes only those, 91 machine arguments where the bundles made 125)."""
    leader_estimates(period, x, leader, network.ptr, network.rx, network.weight,
                     network.pinning, network.offsets_m, gain, cs, work, cmd.leader_estimate,
                     cmd.leader_estimate_valid)


@jit_borrowing
def leader_estimates(period, x, leader, ptr, rx, weight, pinning, offsets_m, gain, cs, work,
                     estimate, estimate_valid):
    """Every agent's estimate of the leader's state at this instant into ``work[i].leader_ref``,
    and its prediction for the next instant into ``cs[i].leader_est`` and the broadcast
    ``cmd.leader_estimate[i]`` (a discrete-time distributed observer of the leader).

    A pinned agent (b_i > 0) measures the leader: its estimate is the leader's state. Any
    other agent i forms the weighted mean m_i = Σ_k a_ik ẑ_k / Σ_k a_ik of the estimates its
    neighbours broadcast (only valid ones; each advanced by its packet's age at constant
    acceleration, :func:`predict_leader`) and moves its own prediction ẑ_i⁻ towards it,
    ẑ_i = (1 − g) ẑ_i⁻ + g m_i, g = ``gain`` (its first estimate is m_i). With no valid
    neighbour estimate it keeps predicting its own; with none ever received it has none, and
    holds its position (``leader_ref`` = its own ξ − δ_i0 at rest, not broadcast as valid).

    The error e = ẑ − z_0 of the unpinned agents obeys e⁺ = Φ [(1 − g) I + g D⁻¹ A] e + (the
    leader's change of acceleration over a period), D the in-degree matrix restricted to the
    unpinned agents, Φ the constant-acceleration prediction: for a graph in which every agent
    is reachable from a pinned one, D⁻¹A restricted to the unpinned agents has spectral radius
    ρ < 1, so the estimate converges, at the rate 1 − g (1 − ρ) per period in its slowest mode
    (the observers of Hong, Hu & Gao, Automatica 42, 2006, and Su & Huang, IEEE TAC 57, 2012,
    with the coupling normalized by the in-degree: a convex combination, stable for every
    0 < g ≤ 1; g < 1 keeps the bipartite modes of two-way chains from oscillating).
    """
    for i in range(x.shape[0]):
        c, ref = cs[i], work[i].leader_ref
        valid = True
        if pinning[i] > 0.0:
            for r in range(3):
                for a in range(3):
                    ref[r, a] = leader[r, a]
        else:
            total = 0.0
            for r in range(3):
                for a in range(3):
                    ref[r, a] = 0.0
            for k in range(ptr[i], ptr[i + 1]):
                if rx[k].leader_valid:
                    w, tau, z = weight[k], rx[k].age * period, rx[k].leader
                    total += w
                    for a in range(3):
                        ref[0, a] += w * (z[0, a] + tau * z[1, a] + 0.5 * tau * tau * z[2, a])
                        ref[1, a] += w * (z[1, a] + tau * z[2, a])
                        ref[2, a] += w * z[2, a]
            own = c.leader_est_valid > 0.5
            if total > 0.0:
                g = gain if own else 1.0
                for r in range(3):
                    for a in range(3):
                        ref[r, a] = (1.0 - g) * c.leader_est[r, a] + g * ref[r, a] / total
            elif own:  # nothing new received: its own prediction
                for r in range(3):
                    for a in range(3):
                        ref[r, a] = c.leader_est[r, a]
            else:  # no estimate yet: hold the position, at rest
                valid = False
                for a in range(3):
                    ref[0, a] = x[i, POS + a] - offsets_m[i, a]
        predict_leader(ref, period, c.leader_est)
        c.leader_est_valid = 1.0 if valid else 0.0
        estimate_valid[i] = c.leader_est_valid
        for r in range(3):
            for a in range(3):
                estimate[i, r, a] = c.leader_est[r, a]


@jit_inline
def tracking_pass(x, network, work):
    """The errors of every agent against its own leader estimate ``work[i].leader_ref``, as if
    it were pinned to it alone (d_i = 1): e1 = ξ_i − ξ̂_0 − δ_i0, ė1 = ν_i − ν̂_0,
    ``nu_ref`` = ν̂_0, ``lead_acc`` = ν̇̂_0 (inlined: :func:`tracking_errors`, given only the
    offsets, takes 27 machine arguments where the network's bundle made 62)."""
    tracking_errors(x, network.offsets_m, work)


@jit_borrowing
def tracking_errors(x, offsets_m, work):
    """:func:`tracking_pass` with the offsets δ_i0 ``offsets_m`` (N, 3) [m]."""
    for i in range(x.shape[0]):
        wi = work[i]
        ref = wi.leader_ref
        wi.deg = 1.0
        for a in range(3):
            wi.e1[a] = x[i, POS + a] - ref[0, a] - offsets_m[i, a]
            wi.de1[a] = x[i, VEL + a] - ref[1, a]
            wi.nu_ref[a] = ref[1, a]
            wi.lead_acc[a] = ref[2, a]


@jit_inline
def formation_pass(period, x, leader, network, p, cs, work, cmd):
    """The first pass of every built-in formation controller's step: what its law acts on,
    into ``work`` (``e1``, ``de1``, ``nu_ref``, ``lead_acc``, ``deg``), by the information model
    ``p.reference``. Inlined: a choice between calls, which as a call of its own passed its
    126 machine arguments on once more.

    ``leader-estimate``: the distributed leader estimate (:func:`leader_estimate_pass`, which
    also fills the broadcast ``cmd.leader_estimate``) and the errors against it
    (:func:`tracking_pass`). ``consensus``: the consensus error of eq 18
    (:func:`consensus_pass`); no estimate is broadcast.
    """
    if p.reference == REFERENCE_CONSENSUS:
        consensus_pass(x, leader, network, work)
        for i in range(x.shape[0]):
            cmd.leader_estimate_valid[i] = 0.0
    else:
        leader_estimate_pass(period, x, leader, network, p.estimate_gain, cs, work, cmd)
        tracking_pass(x, network, work)


class GraphNumbers(NamedTuple):
    """How hard a graph (A, B) is for the consensus law (:func:`graph_conditioning`)."""

    lambda_min: float
    """Smallest real part of the eigenvalues of L + B (> 0 when every agent is reachable
    from the leader)."""
    condition: float
    """2-norm condition number of L + B."""
    hops: np.ndarray
    """(N,) hops from the leader: 1 for a pinned agent, 1 + the fewest hops of an in-neighbour
    otherwise."""
    jacobi_radius: float
    """Spectral radius of (D + B)⁻¹ A: the per-period contraction of the ``delayed``
    neighbour-acceleration iteration (0 on a one-way chain in agent order)."""
    mu_min: float
    """Smallest real part of the eigenvalues of (D + B)⁻¹ (L + B) = I − (D + B)⁻¹ A: the
    smallest input gain a mode of the consensus law sees without exact neighbour
    accelerations (docs/graphs.md)."""


def graph_conditioning(adjacency: np.ndarray, pinning: np.ndarray) -> GraphNumbers:
    """The :class:`GraphNumbers` of a formation graph (dense: for N up to a few hundred)."""
    a = np.asarray(adjacency, dtype=float)
    b = np.asarray(pinning, dtype=float)
    d = a.sum(axis=1) + b
    h = np.diag(d) - a
    hops = np.where(b > 0, 1, 0)
    frontier = list(np.flatnonzero(b > 0))
    while frontier:  # breadth first from the pinned agents along j -> i (i listens to j)
        nxt = []
        for j in frontier:
            for i in np.flatnonzero((a[:, j] > 0) & (hops == 0)):
                hops[i] = hops[j] + 1
                nxt.append(i)
        frontier = nxt
    jacobi = np.linalg.eigvals(a / d[:, None])
    return GraphNumbers(float(np.linalg.eigvals(h).real.min()), float(np.linalg.cond(h)),
                        hops, float(np.abs(jacobi).max()), float(1.0 - jacobi.real.max()))


def gauss_seidel_radius(adjacency: np.ndarray, pinning: np.ndarray) -> float:
    """Spectral radius ρ of the Gauss-Seidel iteration for (L + B) f = r in agent order.

    (L + B) = M − U with M = diag(d) − (strictly lower part of A), U = strictly upper part;
    each sweep multiplies the error by G = M⁻¹ U. ρ < 1 whenever every follower is reachable
    from the leader (L + B is then a nonsingular M-matrix).
    """
    a = scipy.sparse.csr_matrix(adjacency)
    m = (scipy.sparse.diags(a.sum(axis=1).A1 + pinning) - scipy.sparse.tril(a, -1)).tocsr()
    u = scipy.sparse.triu(a, 1).tocsr()
    if u.nnz == 0:
        return 0.0  # lower-triangular system (e.g. a chain in agent order): exact in one sweep
    n = a.shape[0]
    if n <= 400:
        g = scipy.linalg.solve_triangular(m.toarray(), u.toarray(), lower=True)
        return float(np.max(np.abs(np.linalg.eigvals(g))))
    op = scipy.sparse.linalg.LinearOperator(
        (n, n), matvec=lambda v: scipy.sparse.linalg.spsolve_triangular(m, u @ v, lower=True))
    return float(np.abs(scipy.sparse.linalg.eigs(op, k=1, return_eigenvectors=False)[0]))


def check_solve_converges(adjacency: np.ndarray, pinning: np.ndarray, options) -> None:
    """Refuse ``neighbour_acceleration: solve`` where the sweeps cannot reach the tolerance.

    From a cold start the error after k sweeps is about ρ^k; the stopping test looks at the
    change of one sweep, which underestimates the error by 1/(1 − ρ). The solve is accepted
    when ρ^k ≤ tol (1 − ρ) for k = ``solve_max_sweeps``; otherwise a clear error says how many
    sweeps it would need.
    """
    if getattr(options, "neighbour_acceleration", None) != "solve" or not uses_consensus(options):
        return
    rho = gauss_seidel_radius(adjacency, pinning)
    if rho == 0.0:
        return
    need = math.log(options.solve_tolerance * (1.0 - rho)) / math.log(rho)
    if need > options.solve_max_sweeps:
        raise ValueError(
            f"neighbour_acceleration 'solve' does not converge on this graph within "
            f"solve_max_sweeps = {options.solve_max_sweeps}: Gauss-Seidel reduces the error by "
            f"rho = {rho:.6f} per sweep and needs about {math.ceil(need)} sweeps; pin more "
            "followers, raise solve_max_sweeps, or use neighbour_acceleration 'delayed'")


CONSENSUS_MU_LIMIT = 0.037
"""Smallest μ_min of :class:`GraphNumbers` at which the consensus law with ``delayed`` or
``zero`` neighbour accelerations holds: below it a mode of ABRINFTSMC's outer loop with the
paper's gains, linearized, grows (``tools/consensus_modes.py``: real modes grow for
λ((D + B)⁻¹ A) ≥ 0.963); in the graph study every graph with μ_min ≤ 0.021 diverged
(docs/graphs.md)."""
ESTIMATE_TAU_LIMIT_S = 1.0
"""Largest time constant [s] of the leader estimate (:func:`leader_estimate_time_constant`) at
which the formation held in the graph study (paper-s2 figure eight, worst RMSE after 6 s of
0.19 m at 1.0 s, 1.39 m at 3.9 s; docs/graphs.md)."""


def _extreme_eigenvalue(m: scipy.sparse.spmatrix, which: str) -> complex:
    """The eigenvalue of ``m`` with the largest real part (``which`` "LR") or modulus ("LM"):
    dense up to 400 rows, ARPACK above."""
    if m.shape[0] <= 400:
        lam = np.linalg.eigvals(m.toarray())
        return complex(lam[np.argmax(lam.real if which == "LR" else np.abs(lam))])
    return complex(scipy.sparse.linalg.eigs(m, k=1, which=which, return_eigenvectors=False)[0])


_GRAPH_NUMBERS: dict[tuple, float] = {}
"""What :func:`graph_number` computed, by graph (a digest of its arrays) and parameters."""


def graph_number(what: str, adjacency: np.ndarray, pinning: np.ndarray,
                 compute: Callable[[], float], *parameters: float) -> float:
    """``compute()``, a number of the graph (A, B) and ``parameters`` named ``what``, kept
    for the process: the runs of a batch (and every build of a scenario) share their graph,
    and its eigenvalues were among the largest items of a batch's work outside its loop. The
    key holds a digest of the arrays, not the arrays; at most 64 numbers are kept."""
    a, b = np.asarray(adjacency, dtype=float), np.asarray(pinning, dtype=float)
    digest = hashlib.blake2b(a.tobytes(), digest_size=16)
    digest.update(b.tobytes())
    key = (what, a.shape, b.shape, digest.hexdigest(), *parameters)
    if key not in _GRAPH_NUMBERS:
        if len(_GRAPH_NUMBERS) >= 64:
            _GRAPH_NUMBERS.clear()
        _GRAPH_NUMBERS[key] = compute()
    return _GRAPH_NUMBERS[key]


def leader_estimate_time_constant(adjacency: np.ndarray, pinning: np.ndarray,
                                  period_s: float, gain: float) -> float:
    """Time constant [s] of the slowest mode of the leader-estimate error
    (:func:`leader_estimate_pass`): the unpinned agents' error contracts per period by
    c = max |1 − g + g λ| over the eigenvalues λ of D⁻¹ A restricted to them (D their
    in-degrees), so τ = −T / ln c; 0 when every agent is pinned."""
    def compute() -> float:
        a = scipy.sparse.csr_matrix(adjacency, dtype=float)
        free = np.flatnonzero(np.asarray(pinning, dtype=float) <= 0.0)
        if free.size == 0:
            return 0.0
        m = scipy.sparse.diags(1.0 / a[free].sum(axis=1).A1) @ a[free][:, free]
        c = abs(_extreme_eigenvalue((1.0 - gain) * scipy.sparse.eye(free.size) + gain * m,
                                    "LM"))
        return math.inf if c >= 1.0 else (-period_s / math.log(c) if c > 0.0 else 0.0)

    return graph_number("estimate-tau", adjacency, pinning, compute, float(period_s),
                        float(gain))


def check_graph_supported(adjacency: np.ndarray, pinning: np.ndarray, options,
                          period_s: float) -> None:
    """Warn (:class:`ScenarioWarning`, one line with the measured limit) where the graph is
    beyond what the options' information model was measured to hold (docs/graphs.md):
    ``leader-estimate`` slower than :data:`ESTIMATE_TAU_LIMIT_S`, ``consensus`` with ``delayed``
    or ``zero`` neighbour accelerations below :data:`CONSENSUS_MU_LIMIT`. (``solve`` is refused
    where it cannot converge, :func:`check_solve_converges`.)"""
    reference = getattr(options, "formation_reference", None)
    if reference == "leader-estimate":
        tau = leader_estimate_time_constant(adjacency, pinning, period_s,
                                            options.leader_estimate_gain)
        if tau > ESTIMATE_TAU_LIMIT_S:
            warnings.warn(ScenarioWarning(
                f"graph: the leader estimate converges with a time constant of {tau:.3g} s, "
                f"above the {ESTIMATE_TAU_LIMIT_S:g} s up to which the formation held in the "
                "graph study (docs/graphs.md); expect large formation errors: pin more "
                "followers or raise leader_estimate_gain"), stacklevel=3)
    elif reference == "consensus" and options.neighbour_acceleration != "solve":
        def compute() -> float:
            a = scipy.sparse.csr_matrix(adjacency, dtype=float)
            d = a.sum(axis=1).A1 + np.asarray(pinning, dtype=float)
            return 1.0 - _extreme_eigenvalue(scipy.sparse.diags(1.0 / d) @ a, "LR").real

        mu = graph_number("mu-min", adjacency, pinning, compute)
        if mu < CONSENSUS_MU_LIMIT:
            warnings.warn(ScenarioWarning(
                f"graph: mu_min = {mu:.3g} < {CONSENSUS_MU_LIMIT:g}, below which the consensus "
                f"law with neighbour_acceleration '{options.neighbour_acceleration}' is unstable "
                "(docs/graphs.md): use formation_reference 'leader-estimate' or pin more "
                "followers"), stacklevel=3)


@jit_inline
def neighbour_accelerations(network, p, cs, work):
    """:func:`neighbour_sums` with the arrays of ``network`` it reads (inlined: the call passes
    four of its six arrays, 46 machine arguments where the bundle made 61)."""
    return neighbour_sums(network.ptr, network.idx, network.weight, network.rx, p, cs, work)


@jit_borrowing
def neighbour_sums(ptr, idx, w, rx, p, cs, work):
    """Accelerations f_i = own_i + (Σ_j a_ij f_j) / d_i of all agents, into ``cs[i].f``.

    The eq 32 equivalent control needs the neighbours' accelerations ν̇_j. With
    ``p.accel_mode`` solve they are the neighbours' own commanded f_j of the same step: the
    linear system (L + B) f = (D + B) own, solved per axis by Gauss-Seidel sweeps over the
    sparse neighbour lists (it converges because every follower is reachable from the leader,
    so L + B is a nonsingular M-matrix), warm-started from the previous ``f``. This is an
    idealized, centralized source: every agent uses the solution of a graph-wide system.
    ``delayed`` uses the f_j the neighbours broadcast at the previous control instant (as
    received, ``network.rx[k].accel``), accumulated into ``work.own``; ``zero`` ignores them.
    Returns the number of passes made. ``own`` and ``deg`` come from ``work``.
    """
    n = cs.shape[0]
    mode = p.accel_mode
    if mode == ACCEL_ZERO:
        for i in range(n):
            for a in range(3):
                cs[i].f[a] = work[i].own[a]
        return 0
    if mode == ACCEL_DELAYED:  # one pass over what was received
        for i in range(n):
            for a in range(3):
                acc = 0.0
                for k in range(ptr[i], ptr[i + 1]):
                    acc += w[k] * rx[k].accel[a]
                work[i].own[a] = work[i].own[a] + acc / work[i].deg
        for i in range(n):
            for a in range(3):
                cs[i].f[a] = work[i].own[a]
        return 1
    for sweep in range(p.sweeps):
        change = 0.0
        scale = 1.0
        for i in range(n):
            for a in range(3):
                acc = 0.0
                for k in range(ptr[i], ptr[i + 1]):
                    acc += w[k] * cs[idx[k]].f[a]
                new = work[i].own[a] + acc / work[i].deg
                change = max(change, abs(new - cs[i].f[a]))
                scale = max(scale, abs(new))
                cs[i].f[a] = new
        if change <= p.tol * scale:
            return sweep + 1
    return p.sweeps


# --- thrust and attitude (eq 33), caps ---------------------------------------------------------


TILT_GUARD_MIN_VERTICAL = 0.1
"""Smallest f_z + g [m/s²] under a tilt guard (the thrust must point up for a tilt bound)."""


@jit_inline
def thrust_and_attitude_arguments(f, m, g, use_atan2, vertical_floor, tilt_guard, tan_tilt_max,
                                  sin_psi_d, cos_psi_d, att_out):
    """Eq 33 up to its inverse trigonometric functions: the total thrust, and the arguments of
    the desired roll and pitch.

    u_z = m √(f_x² + f_y² + (f_z + g)²), φ_d = asin[m (f_x sψ_d − f_y cψ_d) / u_z],
    θ_d = atan[(f_x cψ_d + f_y sψ_d) / (f_z + g)]; ``att_out`` gets (the argument of asin,
    clamped to [−1, 1]; y and x of θ_d = atan2(y, x)), which :func:`attitude_angles_at` turns
    into (φ_d, θ_d, ψ_d). ``sin_psi_d``, ``cos_psi_d``: sin ψ_d and cos ψ_d (``math.sin``,
    ``math.cos``, taken once per run).

    Guards (paper-notes §3): ``vertical_floor`` is a lower bound on f_z + g [m/s²] (−inf:
    none); with ``tilt_guard`` the horizontal part of f is scaled down so that the thrust
    direction stays within the tilt limit whose tangent is ``tan_tilt_max`` (f_z + g is then
    kept ≥ ``TILT_GUARD_MIN_VERTICAL`` even without a floor). ``use_atan2`` replaces the
    literal ``atan`` (whose branch flips when f_z + g < 0) by ``atan2``: the literal form
    gives y = (f_x cψ_d + f_y sψ_d) / (f_z + g), x = 1. Returns (u_z [N], limited):
    ``limited`` is true when a guard changed f, and then ``f`` (in place) holds the guarded
    command.
    """
    fx, fy, fzg = f[0], f[1], f[2] + g
    limited = False
    if fzg < vertical_floor:
        fzg = vertical_floor
        limited = True
    if tilt_guard:
        if fzg < TILT_GUARD_MIN_VERTICAL:  # a tilt bound needs the thrust pointing up
            fzg = TILT_GUARD_MIN_VERTICAL
            limited = True
        h = math.sqrt(fx * fx + fy * fy)
        hmax = fzg * tan_tilt_max
        if h > hmax:
            fx *= hmax / h
            fy *= hmax / h
            limited = True
    if limited:  # f holds what is commanded: the value neighbours read as ν̇_j
        f[0], f[1], f[2] = fx, fy, fzg - g
    uz = m * math.sqrt(fx * fx + fy * fy + fzg * fzg)
    sp, cp = sin_psi_d, cos_psi_d
    arg = m * (fx * sp - fy * cp) / uz if uz > 0.0 else 0.0
    att_out[0] = max(-1.0, min(1.0, arg))
    y = fx * cp + fy * sp
    att_out[1] = y if use_atan2 else y / fzg
    att_out[2] = fzg if use_atan2 else 1.0
    return uz, limited


@jit_inline
def attitude_angles_at(att, k, psi_d):
    """The eq 33 angles from the arguments of :func:`thrust_and_attitude_arguments` in
    ``att[k : k + 3]``, in place: φ_d = asin, θ_d = atan2 (the literal atan as atan2(·, 1)),
    ψ_d [rad] (:mod:`quadswarm.elementary`, vectorizable)."""
    phi = asin(att[k])
    theta = atan2(att[k + 1], att[k + 2])
    att[k], att[k + 1], att[k + 2] = phi, theta, psi_d


@jit_borrowing
def attitude_angles(att, psi_d):
    """:func:`attitude_angles_at` for every agent's row of ``att`` (N, 3), in one loop over
    the agents that LLVM vectorizes (a call, so that the elementary functions are compiled
    once)."""
    flat = att.reshape(att.size)
    for i in range(att.shape[0]):
        attitude_angles_at(flat, 3 * i, psi_d)


@jit_borrowing
def cap_thrust(uz, f, g, thrust_max, m):
    """Thrust cap u_z ≤ T_max (+inf: none) keeping the thrust direction.

    Scales f + g e_z, so that ``f`` (in place) holds the capped acceleration command (the
    value neighbours read as ν̇_j). Returns (u_z, capped?).
    """
    if not uz > thrust_max:
        return uz, False
    r = thrust_max / uz
    f[0] *= r
    f[1] *= r
    f[2] = (f[2] + g) * r - g
    return thrust_max, True


@jit_inline
def thrust_command_arguments(i, nominal, p, use_atan2, cs, cmd):
    """Eq 33 for agent ``i`` up to its inverse trigonometric functions, from its commanded
    acceleration ``cs[i].f`` with the guards and thrust cap of ``p``: ``cmd.u[i, 0]`` = u_z,
    ``cmd.att[i]`` the angles' arguments (:func:`thrust_and_attitude_arguments`), ``cs[i].f``
    limited in place and broadcast as ``cmd.accel[i]``. Returns whether the command was
    limited (vertical floor, tilt guard or thrust cap active)."""
    f = cs[i].f
    m, g = nominal[i].mass_kg, nominal[i].gravity_mps2
    uz, limited = thrust_and_attitude_arguments(f, m, g, use_atan2, p.vfloor, p.tilt_guard,
                                                p.tan_tilt_max, p.sin_psi_d, p.cos_psi_d,
                                                cmd.att[i])
    cmd.u[i, 0], capped = cap_thrust(uz, f, g, p.thrust_max, m)
    for a in range(3):
        cmd.accel[i, a] = f[a]
    return limited or capped


@jit_inline
def thrust_command(i, nominal, p, use_atan2, cs, cmd):
    """Eq 33 for agent ``i`` alone: :func:`thrust_command_arguments`, then its angles
    ``cmd.att[i]`` = η_d. Returns whether the command was limited."""
    limited = thrust_command_arguments(i, nominal, p, use_atan2, cs, cmd)
    attitude_angles_at(cmd.att[i], 0, p.psi_d)
    return limited


@jit_inline
def thrust_commands(nominal, p, use_atan2, cs, work, cmd):
    """:func:`thrust_command` for every agent, the angles of all of them in one vectorized
    loop (:func:`attitude_angles`); ``work[i].limited`` = 1.0 where agent i's command was
    limited, else 0.0 (the same values, bit for bit, as agent by agent)."""
    for i in range(cmd.att.shape[0]):
        work[i].limited = 1.0 if thrust_command_arguments(i, nominal, p, use_atan2, cs,
                                                          cmd) else 0.0
    attitude_angles(cmd.att, p.psi_d)


@jit_borrowing
def clip(x, limit):
    """x clipped to [−limit, limit] (+inf: unchanged)."""
    if x > limit:
        return limit
    if x < -limit:
        return -limit
    return x


@jit_inline
def torque_command(i, a, ctrl, nominal, p, cmd):
    """cmd.u[i, 1 + a] = J_a ctrl (nominal inertia) clipped to the torque cap of that angle.
    Returns whether it was clipped."""
    raw = nominal[i].inertia_kgm2[a] * ctrl
    cmd.u[i, 1 + a] = clip(raw, p.torque_max[a])
    return cmd.u[i, 1 + a] != raw


# --- inner loop: attitude reference and coupling -----------------------------------------------


def command_filter_matrices(omega_n: float, zeta: float, period_s: float) -> np.ndarray:
    """Exact zero-order-hold discretization of the 2nd-order command filter.

    ẍ_f = ω_n² (r − x_f) − 2 ζ ω_n ẋ_f. Returns a (2, 3) array [Φ | Γ] with
    (x_f, ẋ_f)_{k+1} = Φ (x_f, ẋ_f)_k + Γ r_k over one sample period.
    """
    a = np.array([[0.0, 1.0, 0.0], [-(omega_n**2), -2 * zeta * omega_n, omega_n**2], [0, 0, 0]])
    e = scipy.linalg.expm(a * period_s)
    return e[:2, :]


@jit_inline
def command_filter_step(phi_gamma, pos, vel, ref):
    """Advance one filter channel by one period; returns the new (x_f, ẋ_f)."""
    p = phi_gamma[0, 0] * pos + phi_gamma[0, 1] * vel + phi_gamma[0, 2] * ref
    v = phi_gamma[1, 0] * pos + phi_gamma[1, 1] * vel + phi_gamma[1, 2] * ref
    return p, v


@jit_borrowing
def filtered_reference(wn, zeta, pos, vel, target):
    """(η_d, η̇_d, η̈_d) from the command-filter state (pos, vel) driven towards ``target``."""
    return pos, vel, wn * wn * (target - pos) - 2.0 * zeta * wn * vel


@jit_inline
def attitude_reference(i, a, p, cs, att):
    """(η_d, η̇_d, η̈_d) of agent ``i``, angle ``a``, from its command filter driven by the
    eq 33 attitude ``att[i, a]``."""
    return filtered_reference(p.omega_n, p.zeta, cs[i].filter_pos[a], cs[i].filter_vel[a],
                              att[i, a])


@jit_inline
def advance_filter(i, a, p, cs, att):
    """Advance the command filter of agent ``i``, angle ``a`` over one control period."""
    c = cs[i]
    c.filter_pos[a], c.filter_vel[a] = command_filter_step(p.filter, c.filter_pos[a],
                                                           c.filter_vel[a], att[i, a])


@jit_borrowing
def nominal_coupling(x, jx, jy, jz, axis):
    """Nominal gyroscopic coupling f_η of eq 16 on ``axis`` (0 φ, 1 θ, 2 ψ) [rad/s²]."""
    dphi, dth, dpsi = x[RATE], x[RATE + 1], x[RATE + 2]
    if axis == 0:
        return (jy - jz) * dth * dpsi / jx
    if axis == 1:
        return (jz - jx) * dphi * dpsi / jy
    return (jx - jy) * dphi * dth / jz


@jit_inline
def agent_coupling(i, a, x, nominal):
    """:func:`nominal_coupling` of agent ``i`` on angle ``a`` with its nominal inertia."""
    j = nominal[i].inertia_kgm2
    return nominal_coupling(x[i], j[0], j[1], j[2], a)
