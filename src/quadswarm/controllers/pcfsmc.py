"""PCFSMC baseline: predictor-based constrained fixed-time sliding-mode formation control.

**Reconstructed from the paper's description; the original text was not available.** The
paper compares against ref [35] (Khodaverdian et al., Aerospace Science and Technology 148,
2024, 109113) and says only that it is a fixed/finite-time sliding-mode strategy that predicts
the sliding surface by a Taylor series and derives an optimal formation law (paper-notes §9).
Every equation below is our reconstruction; ``docs/baselines.md`` gives the reasoning.

Outer loop, per agent i and axis, on the consensus error of eq 18 (e1 = e^ξ_i,1, e2 = ė1,
d_i = Σ_j a_ij + b_i, ë1 = d_i f_i − Σ_j a_ij ν̇_j − b_i ν̇_0):

- fixed-time non-singular surface s = e2 + α1 φ_p(e1) + α2 sig^q(e1), 0.5 < p < 1 < q, where
  φ_p = sig^p for |e1| ≥ ε and the C¹ patch l1 e1 + l2 sig²(e1) below it
  (l1 = (2 − p) ε^(p−1), l2 = (p − 1) ε^(p−2)), so ∂s/∂e1 stays bounded;
- first-order Taylor prediction ŝ(t + h) = s + h ṡ(f), ṡ(f) = d_i f − Σ_j a_ij ν̇_j − b_i ν̇_0
  + (∂s/∂e1) e2;
- reference: the fixed-time reaching law ṡ = −k1 sig^a(s) − k2 sig^b(s) (a < 1 < b) advanced
  over h, stopped at the manifold as its exact solution is (s*(t + h) never crosses zero);
- control: the closed-form minimiser of (ŝ(t + h) − s*(t + h))², i.e. ṡ(f) = (s* − s)/h:
  f_i = [b_i ν̇_0 + Σ_j a_ij ν̇_j − (∂s/∂e1) e2 + (s* − s)/h] / d_i;
- constraints: thrust and desired attitude from f by eq 33 with the tilt guard of
  :func:`~quadswarm.controllers.common.thrust_and_attitude`, then the thrust cap
  u_z ≤ T_max, which keeps the direction of f + g e_z and so is the exact minimiser of the
  (isotropic) prediction error over the thrust ball.

Inner loop: the same construction on η − η_d (η_d from eq 33 through the shared command
filter), with the nominal coupling f_η of eq 16 cancelled and an optional torque cap.
No integral and no adaptive term: a constant model error (mass, drag, wind) is balanced by a
non-zero surface value, hence a steady formation error.

The helpers :func:`fixed_time_surface`, :func:`predicted_reaching_rate`,
:func:`filtered_reference`, :func:`nominal_coupling` and :func:`cap_thrust` are shared with the
DRFC and PID baselines.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from .._jit import jit
from ..smc import sig
from .common import (
    ACCEL_SOURCES,
    NOM_G,
    NOM_JX,
    NOM_JY,
    NOM_JZ,
    NOM_MASS,
    Layout,
    command_filter_matrices,
    command_filter_step,
    formation_errors,
    neighbour_accelerations,
    thrust_and_attitude,
)

NeighbourAcceleration = Literal["solve", "delayed", "zero"]
NonNeg = Annotated[float, Field(ge=0)]
Pos = Annotated[float, Field(gt=0)]
NonNegGain3 = NonNeg | tuple[NonNeg, NonNeg, NonNeg]
"""A gain ≥ 0, one value for all three axes (or angles) or one per axis."""
PosGain3 = Pos | tuple[Pos, Pos, Pos]
"""A gain > 0, one value for all three axes (or angles) or one per axis."""


class PCFSMCOptions(BaseModel):
    """Gains and limits of the PCFSMC reconstruction (defaults: ``tools/tune_baselines.py``)."""

    model_config = ConfigDict(extra="forbid")

    # outer (position) loop
    alpha1: NonNegGain3 = Field(1.0, description="α1 of the surface, sig^p term, per axis")
    alpha2: NonNegGain3 = Field(1.0, description="α2 of the surface, sig^q term, per axis")
    p: float = Field(0.7, gt=0.5, lt=1, description="surface exponent p, 0.5 < p < 1")
    q: float = Field(1.3, gt=1, description="surface exponent q > 1")
    patch_m: float = Field(0.05, gt=0, description="ε of the non-singular patch [m]")
    k1: NonNegGain3 = Field(1.0, description="k1 of the reaching law, sig^a term")
    k2: NonNegGain3 = Field(1.0, description="k2 of the reaching law, sig^b term")
    a: float = Field(0.7, gt=0, lt=1, description="reaching exponent a < 1")
    b: float = Field(1.3, gt=1, description="reaching exponent b > 1")
    horizon_s: float = Field(0.02, gt=0, description="prediction horizon h of the outer loop [s]")
    # inner (attitude) loop
    alpha1_eta: NonNegGain3 = Field((8.0, 8.0, 3.0), description="α1 of the attitude surfaces")
    alpha2_eta: NonNegGain3 = Field((4.0, 4.0, 1.0), description="α2 of the attitude surfaces")
    p_eta: float = Field(0.7, gt=0.5, lt=1)
    q_eta: float = Field(1.3, gt=1)
    patch_eta_rad: float = Field(0.02, gt=0, description="ε of the attitude patch [rad]")
    k1_eta: NonNegGain3 = Field((40.0, 40.0, 10.0))
    k2_eta: NonNegGain3 = Field((10.0, 10.0, 2.0))
    a_eta: float = Field(0.7, gt=0, lt=1)
    b_eta: float = Field(1.3, gt=1)
    horizon_eta_s: float = Field(0.02, gt=0, description="prediction horizon of the inner loop")
    # constraints ("constrained" in the method's name)
    thrust_max_N: float | None = Field(
        36.0, gt=0, description="thrust cap [N] (dji_f450 preset: 4 κ_t Ω_max² = 36 N); "
        "null = none")
    tilt_max_deg: float | None = Field(45.0, gt=0, lt=90, description="tilt limit of the "
                                       "thrust direction [deg]; null = none")
    torque_max_Nm: float | None = Field(None, gt=0, description="torque cap [N m]; null = none")
    vertical_accel_floor_mps2: float | None = Field(1.0, description="floor on f_z + g [m/s²]")
    # shared plumbing (same meaning as in ABRINFTSMC)
    attitude_filter_omega_rad_s: float = Field(100.0, gt=0)
    attitude_filter_zeta: float = Field(1.0, gt=0)
    neighbour_acceleration: NeighbourAcceleration = Field(
        "solve", description="ν̇_j: neighbours' commanded f (solved, as ABRINFTSMC), "
        "previous step's (capped) f_j, or zero")
    yaw_reference_rad: float = 0.0
    solve_max_sweeps: int = Field(200, ge=1)
    solve_tolerance: float = Field(1e-12, gt=0)


PARAMS = Layout(
    ("alpha1", 3), ("alpha2", 3), ("p", 1), ("q", 1), ("patch", 1), ("k1", 3), ("k2", 3),
    ("a", 1), ("b", 1), ("h", 1),
    ("alpha1_eta", 3), ("alpha2_eta", 3), ("p_eta", 1), ("q_eta", 1), ("patch_eta", 1),
    ("k1_eta", 3), ("k2_eta", 3), ("a_eta", 1), ("b_eta", 1), ("h_eta", 1),
    ("filter", 6), ("omega_n", 1), ("zeta", 1), ("accel_mode", 1), ("vfloor", 1),
    ("tilt_max", 1), ("thrust_max", 1), ("torque_max", 1), ("psi_d", 1), ("sweeps", 1),
    ("tol", 1),
)
STATE = Layout(("filter_pos", 3), ("filter_vel", 3), ("f", 3), ("s", 3), ("s_eta", 3))
RECORDED = [(f"s_{a}", STATE.offset["s"] + k) for k, a in enumerate("xyz")] + [
    (f"s_{a}", STATE.offset["s_eta"] + k) for k, a in enumerate(("phi", "theta", "psi"))]
"""Recorded controller states: the outer and inner sliding variables s (no integrators)."""
WORK = Layout(("own", 3), ("deg", 1), ("e1", 3), ("de1", 3), ("nu_ref", 3))

_p, _s, _w = PARAMS.offset, STATE.offset, WORK.offset
A1, A2, PP, QQ, PATCH, K1, K2, AA, BB, HH = (
    _p[k] for k in ("alpha1", "alpha2", "p", "q", "patch", "k1", "k2", "a", "b", "h"))
A1E, A2E, PE, QE, PATCHE, K1E, K2E, AE, BE, HE = (
    _p[k] for k in ("alpha1_eta", "alpha2_eta", "p_eta", "q_eta", "patch_eta", "k1_eta",
                    "k2_eta", "a_eta", "b_eta", "h_eta"))
FILT, WN, ZETA, ACCEL, VFLOOR, TILT, TMAX, QMAX, PSI_D, SWEEPS, TOL = (
    _p[k] for k in ("filter", "omega_n", "zeta", "accel_mode", "vfloor", "tilt_max",
                    "thrust_max", "torque_max", "psi_d", "sweeps", "tol"))
S_FP, S_FV, S_F, S_S, S_SE = (_s[k] for k in ("filter_pos", "filter_vel", "f", "s", "s_eta"))
W_OWN, W_DEG, W_E1, W_DE1, W_NU = (_w[k] for k in ("own", "deg", "e1", "de1", "nu_ref"))


def optional(value: float | None, scale: float = 1.0) -> float:
    """A packed optional limit: NaN for ``None`` (the compiled guards read NaN as off)."""
    return math.nan if value is None else value * scale


def build(options: PCFSMCOptions, x0: np.ndarray, period_s: float):
    """Packed parameter vector and initial controller state (N, STATE.size) for a run."""
    o = options
    values = o.model_dump()
    values.update(
        patch=o.patch_m, h=o.horizon_s, patch_eta=o.patch_eta_rad, h_eta=o.horizon_eta_s,
        filter=command_filter_matrices(o.attitude_filter_omega_rad_s, o.attitude_filter_zeta,
                                       period_s).ravel(),
        omega_n=o.attitude_filter_omega_rad_s, zeta=o.attitude_filter_zeta,
        accel_mode=ACCEL_SOURCES[o.neighbour_acceleration],
        vfloor=optional(o.vertical_accel_floor_mps2),
        tilt_max=optional(o.tilt_max_deg, math.pi / 180.0), thrust_max=optional(o.thrust_max_N),
        torque_max=optional(o.torque_max_Nm), psi_d=o.yaw_reference_rad,
        sweeps=o.solve_max_sweeps, tol=o.solve_tolerance,
    )
    params = PARAMS.pack(values)
    state = np.zeros((x0.shape[0], STATE.size))
    state[:, S_FP : S_FP + 3] = x0[:, 6:9]  # η_d filter starts at the measured attitude
    state[:, S_FV : S_FV + 3] = x0[:, 9:12]
    return params, state


# --- pieces shared by the baselines ----------------------------------------------------------


@jit
def fixed_time_surface(e1, e2, alpha1, alpha2, p, q, eps):
    """Non-singular fixed-time surface s = e2 + α1 φ_p(e1) + α2 sig^q(e1) and ∂s/∂e1.

    φ_p = sig^p(e1) for |e1| ≥ ε; below ε the C¹ patch l1 e1 + l2 sig²(e1) with
    l1 = (2 − p) ε^(p−1), l2 = (p − 1) ε^(p−2) (same value and slope at |e1| = ε), so that
    ∂s/∂e1 ≤ α1 p ε^(p−1) + α2 q |e1|^(q−1) stays bounded at e1 = 0. Returns (s, ∂s/∂e1).
    """
    ae = abs(e1)
    if ae >= eps:
        phi = sig(e1, p, 0.0)
        dphi = p * ae ** (p - 1.0)
    else:
        l1 = (2.0 - p) * eps ** (p - 1.0)
        l2 = (p - 1.0) * eps ** (p - 2.0)
        phi = l1 * e1 + l2 * sig(e1, 2.0, 0.0)
        dphi = l1 + 2.0 * l2 * ae
    s = e2 + alpha1 * phi + alpha2 * sig(e1, q, 0.0)
    return s, alpha1 * dphi + alpha2 * q * ae ** (q - 1.0)


@jit
def predicted_reaching_rate(s, k1, k2, a, b, h):
    """ṡ that makes the Taylor prediction s + h ṡ equal the reaching-law reference s*(t + h).

    s*(t + h) is the fixed-time law ṡ = −k1 sig^a(s) − k2 sig^b(s) advanced over h and stopped
    at s = 0 (the exact solution reaches the manifold and stays): the rate is bounded by
    |s| / h, which keeps the sampled loop free of the infinite gain of sig^a at 0.
    """
    rate = -(k1 * sig(s, a, 0.0) + k2 * sig(s, b, 0.0))
    if h * abs(rate) > abs(s):
        return -s / h
    return rate


@jit
def filtered_reference(wn, zeta, pos, vel, target):
    """(η_d, η̇_d, η̈_d) from the command-filter state (pos, vel) driven towards ``target``."""
    return pos, vel, wn * wn * (target - pos) - 2.0 * zeta * wn * vel


@jit
def nominal_coupling(x, jx, jy, jz, axis):
    """Nominal gyroscopic coupling f_η of eq 16 on ``axis`` (0 φ, 1 θ, 2 ψ) [rad/s²]."""
    dphi, dth, dpsi = x[9], x[10], x[11]
    if axis == 0:
        return (jy - jz) * dth * dpsi / jx
    if axis == 1:
        return (jz - jx) * dphi * dpsi / jy
    return (jx - jy) * dphi * dth / jz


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


@jit
def clip(x, limit):
    """x clipped to [−limit, limit]; NaN limit: unchanged."""
    if math.isnan(limit):
        return x
    return max(-limit, min(limit, x))


# --- the controller ---------------------------------------------------------------------------


@jit
def step(t, x, leader, ptr, idx, w, pin, offsets, nominal, p, cs, period, u_out, att_out, work):
    """One control instant for all agents: fills ``u_out`` (N, 4), ``att_out`` (N, 3) (the
    eq 33 η_d) and advances the controller state ``cs`` by ``period`` seconds."""
    n = x.shape[0]
    own = work[:, W_OWN : W_OWN + 3]
    deg = work[:, W_DEG]
    for i in range(n):
        e1, de1, nu_ref = (work[i, W_E1 : W_E1 + 3], work[i, W_DE1 : W_DE1 + 3],
                           work[i, W_NU : W_NU + 3])
        d = formation_errors(i, x, leader, ptr, idx, w, pin, offsets, e1, de1, nu_ref)
        deg[i] = d
        for a in range(3):
            s, ds = fixed_time_surface(e1[a], de1[a], p[A1 + a], p[A2 + a], p[PP], p[QQ],
                                       p[PATCH])
            rate = predicted_reaching_rate(s, p[K1 + a], p[K2 + a], p[AA], p[BB], p[HH])
            cs[i, S_S + a] = s
            own[i, a] = (pin[i] * leader[2, a] - ds * de1[a] + rate) / d
    f = cs[:, S_F : S_F + 3]
    neighbour_accelerations(own, ptr, idx, w, deg, int(p[ACCEL]), f, int(p[SWEEPS]), p[TOL])
    filt = p[FILT : FILT + 6].reshape((2, 3))
    for i in range(n):
        m, g = nominal[i, NOM_MASS], nominal[i, NOM_G]
        jx, jy, jz = nominal[i, NOM_JX], nominal[i, NOM_JY], nominal[i, NOM_JZ]
        uz = thrust_and_attitude(f[i], m, g, p[PSI_D], True, p[VFLOOR], p[TILT], att_out[i])
        u_out[i, 0], _ = cap_thrust(uz, f[i], g, p[TMAX], m)
        for a in range(3):
            ref, dref, ddref = filtered_reference(p[WN], p[ZETA], cs[i, S_FP + a],
                                                  cs[i, S_FV + a], att_out[i, a])
            s, ds = fixed_time_surface(x[i, 6 + a] - ref, x[i, 9 + a] - dref, p[A1E + a],
                                       p[A2E + a], p[PE], p[QE], p[PATCHE])
            rate = predicted_reaching_rate(s, p[K1E + a], p[K2E + a], p[AE], p[BE], p[HE])
            cs[i, S_SE + a] = s
            inertia = jx if a == 0 else (jy if a == 1 else jz)
            ctrl = ddref - nominal_coupling(x[i], jx, jy, jz, a) - ds * (x[i, 9 + a] - dref) + rate
            u_out[i, 1 + a] = clip(inertia * ctrl, p[QMAX])
            fp, fv = command_filter_step(filt, cs[i, S_FP + a], cs[i, S_FV + a], att_out[i, a])
            cs[i, S_FP + a], cs[i, S_FV + a] = fp, fv
