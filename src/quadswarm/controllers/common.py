"""Pieces shared by the formation controllers: consensus errors, neighbour accelerations,
thrust/attitude extraction (eq 33), the attitude command filter, packed-vector layouts.

Every controller has the same compiled step signature (see :mod:`quadswarm.controllers`).
The nominal-parameter vector a controller sees per agent is ``[m, J_x, J_y, J_z, g]``: the
controller never sees the plant's true (uncertain) values.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from .._jit import jit, jit_inline

N_NOMINAL = 5
NOM_MASS, NOM_JX, NOM_JY, NOM_JZ, NOM_G = 0, 1, 2, 3, 4

ACCEL_SOLVE, ACCEL_DELAYED, ACCEL_ZERO = 0, 1, 2
ACCEL_SOURCES = {"solve": ACCEL_SOLVE, "delayed": ACCEL_DELAYED, "zero": ACCEL_ZERO}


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

    def names(self, name: str, suffixes: tuple[str, ...]) -> list[str]:
        """Labels ``name_suffix`` for the entries of one field."""
        return [f"{name}_{s}" for s in suffixes[: self.width[name]]]


def nominal_vector(mass_kg: float, inertia_kgm2, gravity_mps2: float) -> np.ndarray:
    """Per-agent nominal parameters ``[m, J_x, J_y, J_z, g]`` the controller designs with."""
    return np.array([mass_kg, *inertia_kgm2, gravity_mps2], dtype=float)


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
def neighbour_accelerations(own, ptr, idx, w, deg, mode, f, max_sweeps, tol):
    """Accelerations f_i = own_i + (Σ_j a_ij f_j) / d_i for all agents, in place in ``f``.

    The eq 32 equivalent control needs the neighbours' accelerations ν̇_j. With ``mode`` solve
    they are the neighbours' own commanded f_j of the same step: the linear system
    (L + B) f = (D + B) own, solved per axis by Gauss-Seidel sweeps over the sparse neighbour
    lists (it converges because every follower is reachable from the leader, so L + B is a
    nonsingular M-matrix), warm-started from the previous ``f``. ``delayed`` uses the previous
    step's f_j (one explicit pass); ``zero`` ignores them.
    """
    n = own.shape[0]
    if mode == ACCEL_ZERO:
        for i in range(n):
            for a in range(3):
                f[i, a] = own[i, a]
        return 0
    if mode == ACCEL_DELAYED:
        prev = f.copy()
        for i in range(n):
            for a in range(3):
                acc = 0.0
                for k in range(ptr[i], ptr[i + 1]):
                    acc += w[k] * prev[idx[k], a]
                f[i, a] = own[i, a] + acc / deg[i]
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


@jit_inline
def thrust_and_attitude(f, m, g, psi_d, use_atan2, vertical_floor, tilt_max, att_out):
    """Total thrust and desired roll/pitch from the commanded acceleration f (eq 33).

    u_z = m √(f_x² + f_y² + (f_z + g)²), φ_d = asin[m (f_x sψ_d − f_y cψ_d) / u_z],
    θ_d = atan[(f_x cψ_d + f_y sψ_d) / (f_z + g)].

    Guards (paper-notes §3, NaN switches a guard off): ``vertical_floor`` is a lower bound on
    f_z + g [m/s²]; ``tilt_max`` [rad] scales the horizontal part of f down so that the thrust
    direction stays within that tilt. ``use_atan2`` replaces the literal ``atan`` (whose
    branch flips when f_z + g < 0) by ``atan2``. Returns u_z [N]; ``att_out`` gets (φ_d, θ_d, ψ_d).
    """
    fx, fy, fzg = f[0], f[1], f[2] + g
    if not math.isnan(vertical_floor) and fzg < vertical_floor:
        fzg = vertical_floor
    if not math.isnan(tilt_max):
        h = math.sqrt(fx * fx + fy * fy)
        hmax = abs(fzg) * math.tan(tilt_max)
        if h > hmax:
            fx *= hmax / h
            fy *= hmax / h
    uz = m * math.sqrt(fx * fx + fy * fy + fzg * fzg)
    sp, cp = math.sin(psi_d), math.cos(psi_d)
    arg = m * (fx * sp - fy * cp) / uz if uz > 0.0 else 0.0
    att_out[0] = math.asin(max(-1.0, min(1.0, arg)))
    if use_atan2:
        att_out[1] = math.atan2(fx * cp + fy * sp, fzg)
    else:
        att_out[1] = math.atan((fx * cp + fy * sp) / fzg)
    att_out[2] = psi_d
    return uz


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
