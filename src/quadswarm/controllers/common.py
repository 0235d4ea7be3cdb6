"""Pieces shared by the formation controllers: the options they all have, consensus errors,
neighbour accelerations, thrust/attitude extraction (eq 33) with its guards and caps, the
attitude command filter, the nominal coupling, packed-vector layouts.

Every controller has the same compiled step signature (see :mod:`quadswarm.controllers`).
The nominal-parameter vector a controller sees per agent is ``[m, J_x, J_y, J_z, g]``: the
controller never sees the plant's true (uncertain) values.

Shared blocks of the packed vectors: every controller's ``PARAMS`` layout starts with
:data:`COMMON_PARAMS`, its ``STATE`` with :data:`COMMON_STATE` and its ``WORK`` with
:data:`COMMON_WORK`, so the compiled helpers below read them at fixed offsets (``P_*``,
``S_*``, ``W_*``).
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg
from pydantic import BaseModel, ConfigDict, Field

from .._jit import jit, jit_inline

NOM_MASS, NOM_JX, NOM_JY, NOM_JZ, NOM_G = 0, 1, 2, 3, 4

ACCEL_SOLVE, ACCEL_DELAYED, ACCEL_ZERO = 0, 1, 2
ACCEL_SOURCES = {"solve": ACCEL_SOLVE, "delayed": ACCEL_DELAYED, "zero": ACCEL_ZERO}

# --- option types and the options every formation controller has -----------------------------

NeighbourAcceleration = Literal["solve", "delayed", "zero"]
NonNeg = Annotated[float, Field(ge=0)]
Pos = Annotated[float, Field(gt=0)]
NonNegGain3 = NonNeg | tuple[NonNeg, NonNeg, NonNeg]
"""A gain ≥ 0, one value for all three axes (or angles) or one per axis."""
PosGain3 = Pos | tuple[Pos, Pos, Pos]
"""A gain > 0, one value for all three axes (or angles) or one per axis."""
TiltDeg = Annotated[float, Field(gt=0, lt=90)]
"""A tilt limit in degrees, 0 < θ < 90."""


class CommonOptions(BaseModel):
    """Options every formation controller has: the η_d command filter, the source of the
    neighbours' accelerations, the guards and caps of eq 33, the torque cap, ψ_d and the
    Gauss-Seidel solve. A controller's options model inherits them and overrides only the
    defaults that differ (e.g. the baselines' thrust and tilt caps)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    attitude_filter_omega_rad_s: float = Field(
        100.0, gt=0, description="natural frequency of the η_d command filter [rad/s]")
    attitude_filter_zeta: float = Field(1.0, gt=0, description="damping of the η_d filter")
    neighbour_acceleration: NeighbourAcceleration = Field(
        "solve", description="source of ν̇_j in eq 32: neighbours' commanded f (solved), "
        "previous step's (capped) f_j, or zero")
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


# --- packed vectors ----------------------------------------------------------------------------


class Layout:
    """Named slices of a packed float vector: ``Layout(("k", 3), ("lam", 1))``."""

    def __init__(self, *fields: tuple[str, int]) -> None:
        self.offset: dict[str, int] = {}
        self.width: dict[str, int] = {}
        n = 0
        for name, width in fields:
            self.offset[name], self.width[name] = n, width
            n += width
        self.size = n

    def pack(self, values: dict[str, object]) -> np.ndarray:
        """Vector with every field filled from ``values`` (scalars broadcast to the width)."""
        missing = set(self.offset) - set(values)
        if missing:
            raise KeyError(f"missing packed fields: {sorted(missing)}")
        out = np.zeros(self.size)
        for name, off in self.offset.items():
            out[off : off + self.width[name]] = values[name]
        return out


    def recorded(self, *fields: tuple[str, str, tuple[str, ...]]) -> list[tuple[str, int]]:
        """(``label_suffix``, offset) of every entry of the fields ``(name, label, suffixes)``:
        a controller's list of recorded states."""
        return [(f"{label}_{s}", self.offset[name] + k)
                for name, label, suffixes in fields for k, s in enumerate(suffixes)]


XYZ, ANGLES = ("x", "y", "z"), ("phi", "theta", "psi")
"""Suffixes of per-axis and per-angle entries."""


COMMON_PARAMS = (
    ("filter", 6), ("omega_n", 1), ("zeta", 1), ("accel_mode", 1), ("vfloor", 1),
    ("tilt_max", 1), ("thrust_max", 1), ("torque_max", 3), ("psi_d", 1), ("sweeps", 1),
    ("tol", 1),
)
"""First fields of every controller's packed parameters (filled by :func:`common_values`)."""
COMMON_STATE = (("filter_pos", 3), ("filter_vel", 3), ("f", 3))
"""First fields of every controller's state: the η_d command filter and the last commanded f."""
COMMON_WORK = (("own", 3), ("deg", 1), ("e1", 3), ("de1", 3), ("nu_ref", 3))
"""First fields of every controller's per-agent scratch: the agent's own part of f, d_i, and
e1, ė1, Σ_j a_ij ν_j + b_i ν_0 of :func:`consensus_pass`."""

_p, _s, _w = (Layout(*c).offset for c in (COMMON_PARAMS, COMMON_STATE, COMMON_WORK))
(P_FILT, P_WN, P_ZETA, P_ACCEL, P_VFLOOR, P_TILT, P_TMAX, P_QMAX, P_PSI_D, P_SWEEPS,
 P_TOL) = _p.values()
S_FP, S_FV, S_F = _s.values()
W_OWN, W_DEG, W_E1, W_DE1, W_NU = _w.values()


def optional(value: float | None, scale: float = 1.0) -> float:
    """A packed optional limit: NaN for ``None`` (the compiled guards read NaN as off)."""
    return math.nan if value is None else value * scale


def common_values(options: CommonOptions, period_s: float) -> dict[str, object]:
    """The packed values of :data:`COMMON_PARAMS` from a controller's options."""
    o = options
    return dict(
        filter=command_filter_matrices(o.attitude_filter_omega_rad_s, o.attitude_filter_zeta,
                                       period_s).ravel(),
        omega_n=o.attitude_filter_omega_rad_s, zeta=o.attitude_filter_zeta,
        accel_mode=ACCEL_SOURCES[o.neighbour_acceleration],
        vfloor=optional(o.vertical_accel_floor_mps2),
        tilt_max=optional(o.tilt_max_deg, math.pi / 180.0), thrust_max=optional(o.thrust_max_N),
        torque_max=math.nan if o.torque_max_Nm is None else o.torque_max_Nm,
        psi_d=o.yaw_reference_rad, sweeps=o.solve_max_sweeps, tol=o.solve_tolerance,
    )


def init_filter_state(state: np.ndarray, x0: np.ndarray) -> None:
    """Start the η_d command filter at the measured attitude and rates of ``x0`` (in place)."""
    state[:, S_FP : S_FP + 3] = x0[:, 6:9]
    state[:, S_FV : S_FV + 3] = x0[:, 9:12]


def pack_run(params: Layout, state: Layout, values: dict[str, object], x0: np.ndarray,
             filter_at_x0: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """The packed parameter vector and the initial state (N, state.size) of a run: zeros, the
    η_d filter at the measured attitude (:func:`init_filter_state`) unless ``filter_at_x0`` is
    false."""
    packed = params.pack(values)
    state0 = np.zeros((x0.shape[0], state.size))
    if filter_at_x0:
        init_filter_state(state0, x0)
    return packed, state0


def nominal_vector(mass_kg: float, inertia_kgm2, gravity_mps2: float) -> np.ndarray:
    """Per-agent nominal parameters ``[m, J_x, J_y, J_z, g]`` the controller designs with."""
    return np.array([mass_kg, *inertia_kgm2, gravity_mps2], dtype=float)


# --- outer loop: consensus errors and neighbour accelerations ----------------------------------


@jit_inline
def formation_errors(i, x, leader, ptr, idx, w, pin, offsets, e1, de1, nu_ref):
    """Consensus formation error of eq 18 for agent ``i`` and the neighbour velocity sum.

    Fills ``e1`` = Σ_j a_ij (ξ_i − ξ_j − δ_ij) + b_i (ξ_i − ξ_0 − δ_i0), ``de1`` its time
    derivative, and ``nu_ref`` = Σ_j a_ij ν_j + b_i ν_0 (eq 22). Returns d_i = Σ_j a_ij + b_i.
    ``leader`` rows are ξ_0, ν_0, ν̇_0.
    """
    b = pin[i]
    d = b
    for a in range(3):
        ei = x[i, a] - leader[0, a] - offsets[i, a]
        e1[a] = b * ei
        de1[a] = b * (x[i, 3 + a] - leader[1, a])
        nu_ref[a] = b * leader[1, a]
    for k in range(ptr[i], ptr[i + 1]):
        j, aij = idx[k], w[k]
        d += aij
        for a in range(3):
            ei = x[i, a] - leader[0, a] - offsets[i, a]
            ej = x[j, a] - leader[0, a] - offsets[j, a]
            e1[a] += aij * (ei - ej)
            de1[a] += aij * (x[i, 3 + a] - x[j, 3 + a])
            nu_ref[a] += aij * x[j, 3 + a]
    return d


@jit
def consensus_pass(x, leader, ptr, idx, w, pin, offsets, work):
    """:func:`formation_errors` for all agents into their ``work`` rows (``W_E1``, ``W_DE1``,
    ``W_NU``, and d_i at ``W_DEG``): the first pass of every controller's step."""
    for i in range(x.shape[0]):
        work[i, W_DEG] = formation_errors(i, x, leader, ptr, idx, w, pin, offsets,
                                          work[i, W_E1 : W_E1 + 3], work[i, W_DE1 : W_DE1 + 3],
                                          work[i, W_NU : W_NU + 3])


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
    if getattr(options, "neighbour_acceleration", None) != "solve":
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


@jit
def neighbour_accelerations(own, ptr, idx, w, deg, mode, f, max_sweeps, tol):
    """Accelerations f_i = own_i + (Σ_j a_ij f_j) / d_i for all agents, in place in ``f``.

    The eq 32 equivalent control needs the neighbours' accelerations ν̇_j. With ``mode`` solve
    they are the neighbours' own commanded f_j of the same step: the linear system
    (L + B) f = (D + B) own, solved per axis by Gauss-Seidel sweeps over the sparse neighbour
    lists (it converges because every follower is reachable from the leader, so L + B is a
    nonsingular M-matrix), warm-started from the previous ``f``. ``delayed`` uses the previous
    step's f_j (one explicit pass, using ``own`` as scratch); ``zero`` ignores them.
    """
    n = own.shape[0]
    if mode == ACCEL_ZERO:
        for i in range(n):
            for a in range(3):
                f[i, a] = own[i, a]
        return 0
    if mode == ACCEL_DELAYED:  # one pass over the previous f, accumulated into own (scratch)
        for i in range(n):
            for a in range(3):
                acc = 0.0
                for k in range(ptr[i], ptr[i + 1]):
                    acc += w[k] * f[idx[k], a]
                own[i, a] = own[i, a] + acc / deg[i]
        for i in range(n):
            for a in range(3):
                f[i, a] = own[i, a]
        return 1
    for sweep in range(max_sweeps):
        change = 0.0
        scale = 1.0
        for i in range(n):
            for a in range(3):
                acc = 0.0
                for k in range(ptr[i], ptr[i + 1]):
                    acc += w[k] * f[idx[k], a]
                new = own[i, a] + acc / deg[i]
                change = max(change, abs(new - f[i, a]))
                scale = max(scale, abs(new))
                f[i, a] = new
        if change <= tol * scale:
            return sweep + 1
    return max_sweeps


@jit
def solve_pass(ptr, idx, w, p, cs, work):
    """The commanded accelerations f of all agents from their own parts (``work`` ``W_OWN``)
    and the neighbours' (:func:`neighbour_accelerations` with the packed choice): fills and
    returns the view ``cs[:, S_F : S_F + 3]``."""
    f = cs[:, S_F : S_F + 3]
    neighbour_accelerations(work[:, W_OWN : W_OWN + 3], ptr, idx, w, work[:, W_DEG],
                            int(p[P_ACCEL]), f, int(p[P_SWEEPS]), p[P_TOL])
    return f


# --- thrust and attitude (eq 33), caps ---------------------------------------------------------


TILT_GUARD_MIN_VERTICAL = 0.1
"""Smallest f_z + g [m/s²] under a tilt guard (the thrust must point up for a tilt bound)."""


@jit_inline
def thrust_and_attitude(f, m, g, psi_d, use_atan2, vertical_floor, tilt_max, att_out):
    """Total thrust and desired roll/pitch from the commanded acceleration f (eq 33).

    u_z = m √(f_x² + f_y² + (f_z + g)²), φ_d = asin[m (f_x sψ_d − f_y cψ_d) / u_z],
    θ_d = atan[(f_x cψ_d + f_y sψ_d) / (f_z + g)].

    Guards (paper-notes §3, NaN switches a guard off): ``vertical_floor`` is a lower bound on
    f_z + g [m/s²]; ``tilt_max`` [rad] scales the horizontal part of f down so that the thrust
    direction stays within that tilt (with a tilt guard, f_z + g is kept ≥
    ``TILT_GUARD_MIN_VERTICAL`` even without a floor). ``use_atan2`` replaces the literal
    ``atan`` (whose branch flips when f_z + g < 0) by ``atan2``. Returns (u_z [N], limited):
    ``limited`` is true when a guard changed f, and then ``f`` (in place) holds the guarded
    command; ``att_out`` gets (φ_d, θ_d, ψ_d).
    """
    fx, fy, fzg = f[0], f[1], f[2] + g
    limited = False
    if not math.isnan(vertical_floor) and fzg < vertical_floor:
        fzg = vertical_floor
        limited = True
    if not math.isnan(tilt_max):
        if fzg < TILT_GUARD_MIN_VERTICAL:  # a tilt bound needs the thrust pointing up
            fzg = TILT_GUARD_MIN_VERTICAL
            limited = True
        h = math.sqrt(fx * fx + fy * fy)
        hmax = fzg * math.tan(tilt_max)
        if h > hmax:
            fx *= hmax / h
            fy *= hmax / h
            limited = True
    if limited:  # f holds what is commanded: the value neighbours read as ν̇_j
        f[0], f[1], f[2] = fx, fy, fzg - g
    uz = m * math.sqrt(fx * fx + fy * fy + fzg * fzg)
    sp, cp = math.sin(psi_d), math.cos(psi_d)
    arg = m * (fx * sp - fy * cp) / uz if uz > 0.0 else 0.0
    att_out[0] = math.asin(max(-1.0, min(1.0, arg)))
    if use_atan2:
        att_out[1] = math.atan2(fx * cp + fy * sp, fzg)
    else:
        att_out[1] = math.atan((fx * cp + fy * sp) / fzg)
    att_out[2] = psi_d
    return uz, limited


@jit
def cap_thrust(uz, f, g, thrust_max, m):
    """Thrust cap u_z ≤ T_max (NaN: none) keeping the thrust direction.

    Scales f + g e_z, so that ``f`` (in place) holds the capped acceleration command (the
    value neighbours read as ν̇_j). Returns (u_z, capped?).
    """
    if math.isnan(thrust_max) or uz <= thrust_max:
        return uz, False
    r = thrust_max / uz
    f[0] *= r
    f[1] *= r
    f[2] = (f[2] + g) * r - g
    return thrust_max, True


@jit_inline
def thrust_command(i, f, nominal, p, use_atan2, u_out, att_out):
    """Eq 33 for agent ``i`` with the packed guards and thrust cap: ``u_out[i, 0]`` = u_z,
    ``att_out[i]`` = η_d, ``f[i]`` capped in place. Returns whether the command was limited
    (vertical floor, tilt guard or thrust cap active)."""
    m, g = nominal[i, NOM_MASS], nominal[i, NOM_G]
    uz, limited = thrust_and_attitude(f[i], m, g, p[P_PSI_D], use_atan2, p[P_VFLOOR], p[P_TILT],
                                      att_out[i])
    u_out[i, 0], capped = cap_thrust(uz, f[i], g, p[P_TMAX], m)
    return limited or capped


@jit
def clip(x, limit):
    """x clipped to [−limit, limit]; NaN limit: unchanged."""
    if math.isnan(limit):
        return x
    return max(-limit, min(limit, x))


@jit_inline
def torque_command(i, a, ctrl, nominal, p, u_out):
    """u_out[i, 1 + a] = J_a ctrl (nominal inertia) clipped to the packed torque cap of that
    angle. Returns whether it was clipped."""
    raw = nominal[i, NOM_JX + a] * ctrl
    u_out[i, 1 + a] = clip(raw, p[P_QMAX + a])
    return u_out[i, 1 + a] != raw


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


@jit
def filtered_reference(wn, zeta, pos, vel, target):
    """(η_d, η̇_d, η̈_d) from the command-filter state (pos, vel) driven towards ``target``."""
    return pos, vel, wn * wn * (target - pos) - 2.0 * zeta * wn * vel


@jit_inline
def attitude_reference(i, a, p, cs, att_out):
    """(η_d, η̇_d, η̈_d) of agent ``i``, angle ``a``, from its command filter driven by the
    eq 33 attitude ``att_out[i, a]``."""
    return filtered_reference(p[P_WN], p[P_ZETA], cs[i, S_FP + a], cs[i, S_FV + a],
                              att_out[i, a])


@jit_inline
def advance_filter(i, a, p, cs, att_out):
    """Advance the command filter of agent ``i``, angle ``a`` over one control period."""
    filt = p[P_FILT : P_FILT + 6].reshape((2, 3))
    fp, fv = command_filter_step(filt, cs[i, S_FP + a], cs[i, S_FV + a], att_out[i, a])
    cs[i, S_FP + a], cs[i, S_FV + a] = fp, fv


@jit
def nominal_coupling(x, jx, jy, jz, axis):
    """Nominal gyroscopic coupling f_η of eq 16 on ``axis`` (0 φ, 1 θ, 2 ψ) [rad/s²]."""
    dphi, dth, dpsi = x[9], x[10], x[11]
    if axis == 0:
        return (jy - jz) * dth * dpsi / jx
    if axis == 1:
        return (jz - jx) * dphi * dpsi / jy
    return (jx - jy) * dphi * dth / jz


@jit_inline
def agent_coupling(i, a, x, nominal):
    """:func:`nominal_coupling` of agent ``i`` on angle ``a`` with its nominal inertia."""
    return nominal_coupling(x[i], nominal[i, NOM_JX], nominal[i, NOM_JY], nominal[i, NOM_JZ], a)
