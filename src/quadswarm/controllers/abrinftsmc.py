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

Actuator limits (not in the paper, default off): ``thrust_max_N`` caps u_z keeping the thrust
direction and ``torque_max_Nm`` clips the torques, as the baselines do. With ``anti_windup``
the integrals and adaptive gains are integrated conditionally: an agent's outer integrals and
gains k̂^ξ are held over a period in which its eq 33 command was limited (vertical floor,
tilt guard or thrust cap), and an angle's inner integrals and gains k̂^η over a period in
which its torque was clipped.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from .._jit import jit, jit_inline
from ..smc import adaptive_gain_rates, power_rate, reaching_law
from .common import (
    ANGLES,
    COMMON_PARAMS,
    COMMON_STATE,
    COMMON_WORK,
    W_DE1,
    W_DEG,
    W_E1,
    W_NU,
    W_OWN,
    XYZ,
    CommonOptions,
    Layout,
    advance_filter,
    agent_coupling,
    attitude_reference,
    common_values,
    consensus_pass,
    pack_run,
    solve_pass,
    thrust_command,
    torque_command,
)

Gain3 = float | tuple[float, float, float]


class ABRINFTSMCOptions(CommonOptions):
    """Gains (paper section VI by default) and the choices the paper leaves open; the command
    filter, ν̇_j source, eq 33 guards, caps, ψ_d and solve as in CommonOptions."""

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
    attitude_filter_init: Literal["measured", "zero"] = Field(
        "measured", description="initial η_d filter state: the measured attitude, or zero")
    attitude_reference_derivatives: Literal["filter", "zero"] = Field(
        "filter", description="η̇_d, η̈_d from the command filter, or zero (unfiltered η_d)")
    pitch_form: Literal["atan2", "atan"] = Field("atan2", description="θ_d of eq 33")
    # actuator limits (not in the paper): thrust_max_N, torque_max_Nm of CommonOptions and
    anti_windup: bool = Field(False, description="conditional integration: hold the outer "
                              "integrals and k̂^ξ while the eq 33 command is limited, an "
                              "angle's inner ones while its torque is clipped")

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
on paper-s1 it diverges at 1.4 s (docs/abrinftsmc.md)."""

PARAMS = Layout(
    *COMMON_PARAMS,
    ("k_xi", 3), ("alpha1", 3), ("beta1", 3), ("alpha2", 3), ("beta2", 3), ("lam", 1),
    ("k1", 3), ("k2", 3), ("gamma1", 3), ("gamma2", 3), ("eps", 1),
    ("k_eta", 3), ("alpha1_eta", 3), ("beta1_eta", 3), ("alpha2_eta", 3), ("beta2_eta", 3),
    ("lam_eta", 1), ("k1_eta", 3), ("k2_eta", 3), ("gamma1_eta", 3), ("gamma2_eta", 3),
    ("eps_eta", 1), ("leak", 1), ("filtered", 1), ("atan2", 1), ("anti_windup", 1),
)
STATE = Layout(
    *COMMON_STATE,  # η_d filter; last commanded f
    ("i1", 3), ("i2", 3), ("k1", 3), ("k2", 3),  # outer integrals and adaptive gains
    ("j1", 3), ("j2", 3), ("q1", 3), ("q2", 3),  # inner integrals and adaptive gains
)
RECORDED = STATE.recorded(("k1", "k1", XYZ), ("k2", "k2", XYZ), ("q1", "k1", ANGLES),
                          ("q2", "k2", ANGLES))
"""Recorded controller states: the adaptive gains k̂1, k̂2 of both loops (eq 40)."""

_p, _s = PARAMS.offset, STATE.offset
(K_XI, A1, B1, A2, B2, LAM, K1_0, K2_0, G1, G2, EPS, K_ETA, A1E, B1E, A2E, B2E, LAM_E, K1E_0,
 K2E_0, G1E, G2E, EPS_E, LEAK, FILTERED, ATAN2, AWU) = (
    _p[k] for k in ("k_xi", "alpha1", "beta1", "alpha2", "beta2", "lam", "k1", "k2", "gamma1",
                    "gamma2", "eps", "k_eta", "alpha1_eta", "beta1_eta", "alpha2_eta",
                    "beta2_eta", "lam_eta", "k1_eta", "k2_eta", "gamma1_eta", "gamma2_eta",
                    "eps_eta", "leak", "filtered", "atan2", "anti_windup"))
S_I1, S_I2, S_K1, S_K2, S_J1, S_J2, S_Q1, S_Q2 = (
    _s[k] for k in ("i1", "i2", "k1", "k2", "j1", "j2", "q1", "q2"))
WORK = Layout(*COMMON_WORK, ("rate1", 3), ("rate2", 3), ("s", 3))
"""Per-agent scratch of one control step (no allocation inside the loop): the shared block,
then the two outer surface integrands α e + β sig(e) (eq 26) and s."""
W_R1, W_R2, W_S = (WORK.offset[k] for k in ("rate1", "rate2", "s"))


def build(options: ABRINFTSMCOptions, x0: np.ndarray, period_s: float):
    """Packed parameter vector and initial controller state (N, STATE.size) for a run."""
    o = options
    smooth = o.sig_form == "smooth"
    values = o.model_dump()
    values.update(
        common_values(o, period_s),
        lam=o.lam, eps=o.sig_epsilon_position if smooth else 0.0,
        eps_eta=o.sig_epsilon_attitude if smooth else 0.0, leak=o.leakage,
        filtered=1.0 if o.attitude_reference_derivatives == "filter" else 0.0,
        atan2=1.0 if o.pitch_form == "atan2" else 0.0,
        anti_windup=1.0 if o.anti_windup else 0.0,
    )
    params, state = pack_run(PARAMS, STATE, values, x0,
                             filter_at_x0=o.attitude_filter_init == "measured")
    for s_gain, p_gain in ((S_K1, K1_0), (S_K2, K2_0), (S_Q1, K1E_0), (S_Q2, K2E_0)):
        state[:, s_gain : s_gain + 3] = params[p_gain : p_gain + 3]  # k̂(0)
    return params, state


@jit_inline
def advance_surface(cs, i, a, s_int1, s_int2, s_k1, s_k2, r1, r2, s, gamma1, gamma2, lam, leak,
                    k1_ref, k2_ref, period):
    """Advance the two surface integrals (eq 26/38) and the adaptive gains (eq 40) of agent
    ``i``, axis ``a`` over one period (forward Euler); ``s_*`` are their state offsets."""
    cs[i, s_int1 + a] += period * r1
    cs[i, s_int2 + a] += period * r2
    dk1, dk2 = adaptive_gain_rates(s, gamma1, gamma2, lam, leak, cs[i, s_k1 + a],
                                   cs[i, s_k2 + a], k1_ref, k2_ref)
    cs[i, s_k1 + a] += period * dk1
    cs[i, s_k2 + a] += period * dk2


@jit
def step(t, x, leader, ptr, idx, w, pin, offsets, nominal, p, cs, period, u_out, att_out, work):
    """One control instant for all agents: fills ``u_out`` (N, 4), ``att_out`` (N, 3) (the
    eq 33 η_d) and advances the controller state ``cs`` by ``period`` seconds."""
    n = x.shape[0]
    lam, eps, lam_e, eps_e = p[LAM], p[EPS], p[LAM_E], p[EPS_E]
    anti_windup = p[AWU] > 0.5
    # outer loop, part 1: surfaces and the agent's own part of f (eqs 18-32)
    consensus_pass(x, leader, ptr, idx, w, pin, offsets, work)
    for i in range(n):
        d = work[i, W_DEG]
        for a in range(3):
            kxi = p[K_XI + a]
            e2 = x[i, 3 + a] - (work[i, W_NU + a] - kxi * work[i, W_E1 + a]) / d
            sg = e2 + cs[i, S_I1 + a]
            s = sg + cs[i, S_I2 + a]
            r1 = power_rate(e2, p[A1 + a], p[B1 + a], lam, eps)
            r2 = power_rate(sg, p[A2 + a], p[B2 + a], lam, eps)
            work[i, W_R1 + a], work[i, W_R2 + a], work[i, W_S + a] = r1, r2, s
            work[i, W_OWN + a] = ((pin[i] * leader[2, a] - kxi * work[i, W_DE1 + a]) / d
                                  - r1 - r2
                                  + reaching_law(s, cs[i, S_K1 + a], cs[i, S_K2 + a], lam, eps))
    f = solve_pass(ptr, idx, w, p, cs, work)
    for i in range(n):
        limited = thrust_command(i, f, nominal, p, p[ATAN2] > 0.5, u_out, att_out)
        # inner loop (eqs 34-38) with the nominal coupling f_η of eq 16
        for a in range(3):
            if p[FILTERED] > 0.5:
                ref, dref, ddref = attitude_reference(i, a, p, cs, att_out)
            else:
                ref, dref, ddref = att_out[i, a], 0.0, 0.0
            keta = p[K_ETA + a]
            e1e = x[i, 6 + a] - ref
            de1e = x[i, 9 + a] - dref
            e2e = de1e + keta * e1e
            sge = e2e + cs[i, S_J1 + a]
            se = sge + cs[i, S_J2 + a]
            r1 = power_rate(e2e, p[A1E + a], p[B1E + a], lam_e, eps_e)
            r2 = power_rate(sge, p[A2E + a], p[B2E + a], lam_e, eps_e)
            ctrl = (ddref - keta * de1e - r1 - r2 - agent_coupling(i, a, x, nominal)
                    + reaching_law(se, cs[i, S_Q1 + a], cs[i, S_Q2 + a], lam_e, eps_e))
            clipped = torque_command(i, a, ctrl, nominal, p, u_out)
            # advance the inner-loop states over the control period
            if not (anti_windup and clipped):
                advance_surface(cs, i, a, S_J1, S_J2, S_Q1, S_Q2, r1, r2, se, p[G1E + a],
                                p[G2E + a], lam_e, p[LEAK], p[K1E_0 + a], p[K2E_0 + a], period)
            advance_filter(i, a, p, cs, att_out)
        # advance the outer-loop states
        if not (anti_windup and limited):
            for a in range(3):
                advance_surface(cs, i, a, S_I1, S_I2, S_K1, S_K2, work[i, W_R1 + a],
                                work[i, W_R2 + a], work[i, W_S + a], p[G1 + a], p[G2 + a], lam,
                                p[LEAK], p[K1_0 + a], p[K2_0 + a], period)
