"""ABRINFTSMC (Ccari et al. 2024): RFDCFCP outer loop, RFASC inner loop, adaptive gains.

Outer loop, RFDCFCP (eqs 18-33), per axis and agent i with d_i = Σ_j a_ij + b_i:

- e1 = Σ_j a_ij (ξ_i − ξ_j − δ_ij) + b_i (ξ_i − ξ_0 − δ_i0)                       (eq 18)
- ϒ = (Σ_j a_ij ν_j + b_i ν_0 − k_ξ e1) / d_i,  e2 = ν_i − ϒ                     (eqs 22-23)
- σ = e2 + ∫ [α1 e2 + β1 sig^λ(e2)],  s = σ + ∫ [α2 σ + β2 sig^λ(σ)]            (eq 26)
- f = u_eq + u_r,  u_eq = (Σ_j a_ij ν̇_j + b_i ν̇_0 − k_ξ ė1)/d_i − α1 e2 − β1 sig^λ(e2)
  − α2 σ − β2 sig^λ(σ),  u_r = −k̂1 s − k̂2 sig^λ(s)                      (eqs 28, 32, 39)
- thrust and desired attitude from f                                             (eq 33)

Inner loop, RFASC (eqs 34-38): e1η = η − η_d, e2η = ė1η + k_η e1η (implied by eq 37),
σ_η, s_η as in eq 38, u_η = J [η̈_d − k_η ė1η − α1 e2η − β1 sig(e2η) − α2 σ_η − β2 sig(σ_η)
− f_η − k̂1 s_η − k̂2 sig(s_η)] (eqs 35-37, 39), f_η the nominal coupling of eq 16.

Adaptive gains (eq 40): dk̂1/dt = γ1 |s|², dk̂2/dt = γ2 |s|^(λ+1).

The controller is sampled and held: at each control instant it evaluates the laws with the
current state, then advances its integrals, adaptive gains and attitude command filter over
the control period (forward Euler for the integrals and gains, exact for the linear filter).

Open points of the paper (paper-notes §3-4) are the named options of
:class:`ABRINFTSMCOptions`; the defaults are those under which the loop is clean
(paper-notes §10). :data:`LITERAL_OPTIONS` is the most literal reading.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from .._jit import jit
from ..smc import adaptive_gain_rates, power_rate, reaching_law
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

Gain3 = float | tuple[float, float, float]


class ABRINFTSMCOptions(BaseModel):
    """Gains (paper section VI by default) and the choices the paper leaves open."""

    model_config = ConfigDict(extra="forbid")

    # RFDCFCP, equivalent control (section VI)
    k_xi: Gain3 = Field(1.5, description="k_ξ of eqs 22-23, per axis x, y, z [1/s]")
    alpha1: Gain3 = Field(0.0025, description="α1^ξ of eq 26")
    beta1: Gain3 = Field(0.0013, description="β1^ξ of eq 26")
    alpha2: Gain3 = Field(1.2, description="α2^ξ of eq 26")
    beta2: Gain3 = Field(4.0, description="β2^ξ of eq 26")
    lam: float = Field(0.2, gt=0, lt=1, description="λ_ξ exponent, 0 < λ < 1")
    k1: Gain3 = Field(2.0, description="initial reach gain k̂1^ξ(0) (eq 29/39)")
    k2: Gain3 = Field(1.67, description="initial reach gain k̂2^ξ(0) (eq 29/39)")
    # RFASC, equivalent control (section VI)
    k_eta: Gain3 = Field((60.0, 60.0, 5.0), description="k_η of eq 37, per angle φ, θ, ψ")
    alpha1_eta: Gain3 = 0.176
    beta1_eta: Gain3 = 0.001
    alpha2_eta: Gain3 = 4.4
    beta2_eta: Gain3 = 2.0
    lam_eta: float = Field(0.2, gt=0, lt=1)
    k1_eta: Gain3 = 2.0
    k2_eta: Gain3 = 1.67
    # adaptive laws (eq 40): the paper gives no rates
    gamma1: Gain3 = Field(0.05, ge=0, description="adaptation rate of k̂1^ξ (eq 40)")
    gamma2: Gain3 = Field(0.05, ge=0, description="adaptation rate of k̂2^ξ (eq 40)")
    gamma1_eta: Gain3 = Field(0.05, ge=0, description="adaptation rate of k̂1^η (eq 40)")
    gamma2_eta: Gain3 = Field(0.05, ge=0, description="adaptation rate of k̂2^η (eq 40)")
    leakage: float = Field(0.0, ge=0, description="σ-modification rate [1/s]; 0 = eq 40 as is")
    # open choices (paper-notes §3-4, §10)
    sig_form: Literal["smooth", "sign"] = Field(
        "smooth", description="sig^λ: smooth x(x²+ε²)^((λ-1)/2) or literal |x|^λ sign(x)")
    sig_epsilon_position: float = Field(0.1, gt=0, description="ε of the smooth sig, outer loop")
    sig_epsilon_attitude: float = Field(0.1, gt=0, description="ε of the smooth sig, inner loop")
    attitude_filter_omega_rad_s: float = Field(
        100.0, gt=0, description="natural frequency of the η_d command filter [rad/s]")
    attitude_filter_zeta: float = Field(1.0, gt=0, description="damping of the η_d filter")
    attitude_filter_init: Literal["measured", "zero"] = Field(
        "measured", description="initial η_d filter state: the measured attitude, or zero")
    attitude_reference_derivatives: Literal["filter", "zero"] = Field(
        "filter", description="η̇_d, η̈_d from the command filter, or zero (unfiltered η_d)")
    neighbour_acceleration: Literal["solve", "delayed", "zero"] = Field(
        "solve", description="source of ν̇_j in eq 32: neighbours' commanded f (solved), "
        "previous step's f_j, or zero")
    pitch_form: Literal["atan2", "atan"] = Field("atan2", description="θ_d of eq 33")
    vertical_accel_floor_mps2: float | None = Field(
        1.0, description="floor on f_z + g in eq 33 [m/s²]; null = no guard")
    tilt_max_deg: float | None = Field(None, gt=0, lt=90, description="tilt limit of the "
                                       "thrust direction [deg]; null = none (the paper)")
    yaw_reference_rad: float = Field(0.0, description="ψ_d (the paper: 0)")
    solve_max_sweeps: int = Field(200, ge=1, description="Gauss-Seidel sweeps for ν̇_j")
    solve_tolerance: float = Field(1e-12, gt=0, description="relative tolerance of that solve")

    @model_validator(mode="after")
    def _gains_positive(self) -> ABRINFTSMCOptions:
        for name, info in type(self).model_fields.items():
            if info.annotation is Gain3:
                values = np.atleast_1d(np.asarray(getattr(self, name), dtype=float))
                strict = name in ("k_xi", "k_eta")
                if np.any(values <= 0) if strict else np.any(values < 0):
                    sign = "> 0" if strict else ">= 0"
                    raise ValueError(f"{name} must be {sign}, got {getattr(self, name)}")
        floor = self.vertical_accel_floor_mps2
        if floor is not None and floor <= 0:
            raise ValueError("vertical_accel_floor_mps2 must be > 0 (or null for no guard)")
        return self


LITERAL_OPTIONS = {
    "sig_form": "sign",
    "pitch_form": "atan",
    "vertical_accel_floor_mps2": None,
    "attitude_filter_omega_rad_s": 40.0,
    "attitude_filter_init": "zero",
}
"""The most literal reading of the paper: sign-based sig, ``atan`` in eq 33, no guard, a
40 rad/s command filter started at zero. paper-notes §10 saw it diverge at about 1.2 s; here
on paper-s1 it diverges at 1.6 s (docs/abrinftsmc.md)."""

PARAMS = Layout(
    ("k_xi", 3), ("alpha1", 3), ("beta1", 3), ("alpha2", 3), ("beta2", 3), ("lam", 1),
    ("k1", 3), ("k2", 3), ("gamma1", 3), ("gamma2", 3), ("eps", 1),
    ("k_eta", 3), ("alpha1_eta", 3), ("beta1_eta", 3), ("alpha2_eta", 3), ("beta2_eta", 3),
    ("lam_eta", 1), ("k1_eta", 3), ("k2_eta", 3), ("gamma1_eta", 3), ("gamma2_eta", 3),
    ("eps_eta", 1), ("leak", 1), ("filter", 6), ("omega_n", 1), ("zeta", 1),
    ("filtered", 1), ("accel_mode", 1), ("atan2", 1), ("vfloor", 1), ("tilt_max", 1),
    ("psi_d", 1), ("sweeps", 1), ("tol", 1),
)
STATE = Layout(
    ("i1", 3), ("i2", 3), ("k1", 3), ("k2", 3),  # outer integrals and adaptive gains
    ("j1", 3), ("j2", 3), ("q1", 3), ("q2", 3),  # inner integrals and adaptive gains
    ("filter_pos", 3), ("filter_vel", 3), ("f", 3),  # η_d filter; last commanded f
)
RECORDED = [
    (f"{g}_{a}", STATE.offset[field] + k)
    for field, g, axes in (("k1", "k1", "xyz"), ("k2", "k2", "xyz"),
                           ("q1", "k1", ("phi", "theta", "psi")),
                           ("q2", "k2", ("phi", "theta", "psi")))
    for k, a in enumerate(axes)
]
"""Recorded controller states: the adaptive gains k̂1, k̂2 of both loops (eq 40)."""

(K_XI, A1, B1, A2, B2, LAM, K1_0, K2_0, G1, G2, EPS, K_ETA, A1E, B1E, A2E, B2E, LAM_E, K1E_0,
 K2E_0, G1E, G2E, EPS_E, LEAK, FILT, WN, ZETA, FILTERED, ACCEL, ATAN2, VFLOOR, TILT, PSI_D,
 SWEEPS, TOL) = PARAMS.offset.values()
S_I1, S_I2, S_K1, S_K2, S_J1, S_J2, S_Q1, S_Q2, S_FP, S_FV, S_F = STATE.offset.values()
WORK = Layout(("rate1", 3), ("rate2", 3), ("s", 3), ("deg", 1), ("own", 3), ("e1", 3),
              ("de1", 3), ("nu_ref", 3))
"""Per-agent scratch of one control step (no allocation inside the loop): the two surface
integrands α e + β sig(e) (eq 26), s, d_i, the agent's own part of f, e1, ė1, Σ a_ij ν_j."""
W_OWN, W_DEG, W_E1, W_DE1, W_NU = (WORK.offset[k] for k in ("own", "deg", "e1", "de1", "nu_ref"))


def build(options: ABRINFTSMCOptions, x0: np.ndarray, period_s: float):
    """Packed parameter vector and initial controller state (N, STATE.size) for a run."""
    o = options
    smooth = o.sig_form == "smooth"
    values = o.model_dump()
    values.update(
        lam=o.lam, eps=o.sig_epsilon_position if smooth else 0.0,
        eps_eta=o.sig_epsilon_attitude if smooth else 0.0, leak=o.leakage,
        filter=command_filter_matrices(o.attitude_filter_omega_rad_s, o.attitude_filter_zeta,
                                       period_s).ravel(),
        omega_n=o.attitude_filter_omega_rad_s, zeta=o.attitude_filter_zeta,
        filtered=1.0 if o.attitude_reference_derivatives == "filter" else 0.0,
        accel_mode=ACCEL_SOURCES[o.neighbour_acceleration],
        atan2=1.0 if o.pitch_form == "atan2" else 0.0,
        vfloor=math.nan if o.vertical_accel_floor_mps2 is None else o.vertical_accel_floor_mps2,
        tilt_max=math.nan if o.tilt_max_deg is None else math.radians(o.tilt_max_deg),
        psi_d=o.yaw_reference_rad, sweeps=o.solve_max_sweeps, tol=o.solve_tolerance,
    )
    params = PARAMS.pack(values)
    n = x0.shape[0]
    state = np.zeros((n, STATE.size))
    state[:, S_K1 : S_K1 + 3] = params[K1_0 : K1_0 + 3]
    state[:, S_K2 : S_K2 + 3] = params[K2_0 : K2_0 + 3]
    state[:, S_Q1 : S_Q1 + 3] = params[K1E_0 : K1E_0 + 3]
    state[:, S_Q2 : S_Q2 + 3] = params[K2E_0 : K2E_0 + 3]
    if o.attitude_filter_init == "measured":
        state[:, S_FP : S_FP + 3] = x0[:, 6:9]
        state[:, S_FV : S_FV + 3] = x0[:, 9:12]
    return params, state


@jit
def step(t, x, leader, ptr, idx, w, pin, offsets, nominal, p, cs, period, u_out, att_out, work):
    """One control instant for all agents: fills ``u_out`` (N, 4), ``att_out`` (N, 3) (the
    eq 33 η_d) and advances the controller state ``cs`` by ``period`` seconds."""
    n = x.shape[0]
    lam, eps, lam_e, eps_e = p[LAM], p[EPS], p[LAM_E], p[EPS_E]
    own = work[:, W_OWN : W_OWN + 3]
    deg = work[:, W_DEG]
    # outer loop, part 1: surfaces and the agent's own part of f (eqs 18-32)
    for i in range(n):
        e1, de1 = work[i, W_E1 : W_E1 + 3], work[i, W_DE1 : W_DE1 + 3]
        nu_ref = work[i, W_NU : W_NU + 3]
        d = formation_errors(i, x, leader, ptr, idx, w, pin, offsets, e1, de1, nu_ref)
        deg[i] = d
        for a in range(3):
            kxi = p[K_XI + a]
            e2 = x[i, 3 + a] - (nu_ref[a] - kxi * e1[a]) / d
            sg = e2 + cs[i, S_I1 + a]
            s = sg + cs[i, S_I2 + a]
            r1 = power_rate(e2, p[A1 + a], p[B1 + a], lam, eps)
            r2 = power_rate(sg, p[A2 + a], p[B2 + a], lam, eps)
            work[i, a], work[i, 3 + a], work[i, 6 + a] = r1, r2, s
            own[i, a] = ((pin[i] * leader[2, a] - kxi * de1[a]) / d - r1 - r2
                         + reaching_law(s, cs[i, S_K1 + a], cs[i, S_K2 + a], lam, eps))
    f = cs[:, S_F : S_F + 3]
    neighbour_accelerations(own, ptr, idx, w, deg, int(p[ACCEL]), f, int(p[SWEEPS]), p[TOL])
    filt = p[FILT : FILT + 6].reshape((2, 3))
    wn, zeta = p[WN], p[ZETA]
    for i in range(n):
        m, g = nominal[i, NOM_MASS], nominal[i, NOM_G]
        jx, jy, jz = nominal[i, NOM_JX], nominal[i, NOM_JY], nominal[i, NOM_JZ]
        u_out[i, 0] = thrust_and_attitude(f[i], m, g, p[PSI_D], p[ATAN2] > 0.5, p[VFLOOR],
                                          p[TILT], att_out[i])
        # inner loop (eqs 34-38) with the nominal coupling f_η of eq 16
        dphi, dth, dpsi = x[i, 9], x[i, 10], x[i, 11]
        f_eta0 = (jy - jz) * dth * dpsi / jx
        f_eta1 = (jz - jx) * dphi * dpsi / jy
        f_eta2 = (jx - jy) * dphi * dth / jz
        for a in range(3):
            if p[FILTERED] > 0.5:
                ref, dref = cs[i, S_FP + a], cs[i, S_FV + a]
                ddref = wn * wn * (att_out[i, a] - ref) - 2.0 * zeta * wn * dref
            else:
                ref, dref, ddref = att_out[i, a], 0.0, 0.0
            keta = p[K_ETA + a]
            e1e = x[i, 6 + a] - ref
            de1e = x[i, 9 + a] - dref
            e2e = de1e + keta * e1e
            sge = e2e + cs[i, S_J1 + a]
            se = sge + cs[i, S_J2 + a]
            coupling = f_eta0 if a == 0 else (f_eta1 if a == 1 else f_eta2)
            r1 = power_rate(e2e, p[A1E + a], p[B1E + a], lam_e, eps_e)
            r2 = power_rate(sge, p[A2E + a], p[B2E + a], lam_e, eps_e)
            ctrl = (ddref - keta * de1e - r1 - r2 - coupling
                    + reaching_law(se, cs[i, S_Q1 + a], cs[i, S_Q2 + a], lam_e, eps_e))
            inertia = jx if a == 0 else (jy if a == 1 else jz)
            u_out[i, 1 + a] = inertia * ctrl
            # advance the inner-loop states over the control period
            cs[i, S_J1 + a] += period * r1
            cs[i, S_J2 + a] += period * r2
            dq1, dq2 = adaptive_gain_rates(se, p[G1E + a], p[G2E + a], lam_e, p[LEAK],
                                           cs[i, S_Q1 + a], cs[i, S_Q2 + a],
                                           p[K1E_0 + a], p[K2E_0 + a])
            cs[i, S_Q1 + a] += period * dq1
            cs[i, S_Q2 + a] += period * dq2
            fp, fv = command_filter_step(filt, cs[i, S_FP + a], cs[i, S_FV + a], att_out[i, a])
            cs[i, S_FP + a], cs[i, S_FV + a] = fp, fv
        # advance the outer-loop states
        for a in range(3):
            r1, r2, s = work[i, a], work[i, 3 + a], work[i, 6 + a]
            cs[i, S_I1 + a] += period * r1
            cs[i, S_I2 + a] += period * r2
            dk1, dk2 = adaptive_gain_rates(s, p[G1 + a], p[G2 + a], lam, p[LEAK],
                                           cs[i, S_K1 + a], cs[i, S_K2 + a],
                                           p[K1_0 + a], p[K2_0 + a])
            cs[i, S_K1 + a] += period * dk1
            cs[i, S_K2 + a] += period * dk2
