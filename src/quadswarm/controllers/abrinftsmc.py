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

from .._jit import jit_borrowing, jit_inline
from ..smc import (
    adaptive_gain_rates_from,
    agent_columns,
    evaluate_lanes,
    power_rate_from,
    power_term,
    reaching_law_from,
    sig_term,
)
from ..vehicle import ATT, RATE, VEL
from .base import Controller
from .common import (
    ANGLES,
    COMMON_PARAMS,
    COMMON_RECORDED,
    COMMON_STATE,
    COMMON_WORK,
    XYZ,
    CommonOptions,
    advance_filter,
    agent_coupling,
    attitude_reference,
    common_values,
    distributed,
    filter_at,
    formation_pass,
    neighbour_accelerations,
    record_entries,
    thrust_commands,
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
    "formation_reference": "consensus",
    "sig_form": "sign",
    "pitch_form": "atan",
    "vertical_accel_floor_mps2": None,
    "attitude_filter_omega_rad_s": 40.0,
    "attitude_filter_init": "zero",
}
"""The most literal reading of the paper: the consensus error of eq 18, sign-based sig,
``atan`` in eq 33, no guard, a 40 rad/s command filter started at zero (ν̇_j: the default
``delayed`` source; the paper does not say how an agent learns it). paper-notes §10 saw it
diverge at about 1.2 s; here on paper-s1 it diverges at 1.4 s (docs/abrinftsmc.md)."""

PARAMS = (
    *COMMON_PARAMS,
    ("k_xi", 3), ("alpha1", 3), ("beta1", 3), ("alpha2", 3), ("beta2", 3), ("lam", float),
    ("k1", 3), ("k2", 3), ("gamma1", 3), ("gamma2", 3), ("eps", float),
    ("k_eta", 3), ("alpha1_eta", 3), ("beta1_eta", 3), ("alpha2_eta", 3), ("beta2_eta", 3),
    ("lam_eta", float), ("k1_eta", 3), ("k2_eta", 3), ("gamma1_eta", 3), ("gamma2_eta", 3),
    ("eps_eta", float), ("leak", float), ("filtered", bool), ("atan2", bool),
    ("anti_windup", bool),
)
"""Params record: the common fields, the gains of both loops (per axis/angle), λ, the ε of the
smooth sig (0: literal), the leakage and the open choices as booleans."""
STATE = (
    *COMMON_STATE,  # η_d filter; last commanded f
    ("i1", 3), ("i2", 3), ("k1", 3), ("k2", 3),  # outer integrals and adaptive gains
    ("j1", 3), ("j2", 3), ("q1", 3), ("q2", 3),  # inner integrals and adaptive gains
)
RECORDED = record_entries(("k1", "k1", XYZ), ("k2", "k2", XYZ), ("q1", "k1", ANGLES),
                          ("q2", "k2", ANGLES)) + COMMON_RECORDED
"""Recorded controller states: the adaptive gains k̂1, k̂2 of both loops (eq 40)."""
TERMS = 12
"""Powers per agent and loop: sig^λ of e2, σ, s per axis (columns 0-2, 3-5, 6-8) and
|s|^(λ+1) (9-11)."""
WORK = (*COMMON_WORK, ("rate1", 3), ("rate2", 3), ("s", 3), ("e2", 3), ("sigma", 3),
        ("outer_power", 3), ("inner", (5, 3)))
"""Per-agent scratch of one control step (no allocation inside the loop): the shared block,
then the two outer surface integrands α e + β sig(e) (eq 26), s, e2, σ and |s|^(λ+1) of the
outer loop, the inner loop's η̈_d, ė1η, e2η, σ_η and s_η (rows)."""
LANES = (3, TERMS)
"""The lane scratch: the gathered powers of one loop, :data:`TERMS` columns (factor, base,
exponent) per agent (:func:`~quadswarm.smc.sig_term`), all agents' evaluated in one loop
(:func:`~quadswarm.smc.evaluate_lanes`)."""


def build(options: ABRINFTSMCOptions, x0: np.ndarray, period_s: float):
    """Params values and initial state values of a run (k̂(0) = the reach gains)."""
    o = options
    smooth = o.sig_form == "smooth"
    fields = {name for name, _ in PARAMS}
    params = {k: v for k, v in o.model_dump().items() if k in fields}
    params.update(
        common_values(o, period_s),
        eps=o.sig_epsilon_position if smooth else 0.0,
        eps_eta=o.sig_epsilon_attitude if smooth else 0.0, leak=o.leakage,
        filtered=o.attitude_reference_derivatives == "filter", atan2=o.pitch_form == "atan2",
    )
    state = filter_at(x0) if o.attitude_filter_init == "measured" else {}
    state.update(k1=o.k1, k2=o.k2, q1=o.k1_eta, q2=o.k2_eta)
    return params, state


@jit_inline
def advance_surface(a, int1, int2, k1, k2, r1, r2, s, s_power, gamma1, gamma2, leak, k1_ref,
                    k2_ref, period):
    """Advance the two surface integrals (eq 26/38) and the adaptive gains (eq 40) of one axis
    ``a`` over one period (forward Euler); ``int1``, ``int2``, ``k1``, ``k2`` are the agent's
    state fields (per axis), ``s_power`` = |s|^(λ+1)."""
    int1[a] += period * r1
    int2[a] += period * r2
    dk1, dk2 = adaptive_gain_rates_from(s, s_power, gamma1, gamma2, leak, k1[a], k2[a], k1_ref,
                                        k2_ref)
    k1[a] += period * dk1
    k2[a] += period * dk2


@jit_inline
def surface_terms(a, e2, sg, s, lam, eps, terms):
    """The four powers of axis ``a`` as columns of ``terms`` (:data:`TERMS`): sig^λ of e2, σ
    and s (eqs 26, 29 / 36-38) and |s|^(λ+1) (eq 40)."""
    sig_term(e2, lam, eps, terms, a)
    sig_term(sg, lam, eps, terms, 3 + a)
    sig_term(s, lam, eps, terms, 6 + a)
    power_term(abs(s), lam + 1.0, terms, 9 + a)


@jit_borrowing
def step(t, period, sensed, leader, network, nominal, p, cs, work, cmd, lanes):
    """One control instant for all agents: fills ``cmd`` (u, the eq 33 η_d, the broadcast f)
    and advances the controller state ``cs`` by ``period`` seconds.

    Each loop's 12 powers per agent are gathered into the lane scratch ``lanes`` (:data:`LANES`)
    first and evaluated together, all agents' in one loop
    (:func:`~quadswarm.smc.evaluate_lanes`); the order of every agent's own operations is that
    of the equations."""
    x = sensed
    n = x.shape[0]
    lam, eps, lam_e, eps_e = p.lam, p.eps, p.lam_eta, p.eps_eta
    # outer loop, part 1: surfaces and the agent's own part of f (eqs 18-32)
    formation_pass(period, x, leader, network, p, cs, work, cmd)
    for i in range(n):
        c, wi, terms = cs[i], work[i], agent_columns(lanes, i, TERMS)
        d = wi.deg
        for a in range(3):
            e2 = x[i, VEL + a] - (wi.nu_ref[a] - p.k_xi[a] * wi.e1[a]) / d
            sg = e2 + c.i1[a]
            s = sg + c.i2[a]
            wi.e2[a], wi.sigma[a], wi.s[a] = e2, sg, s
            surface_terms(a, e2, sg, s, lam, eps, terms)
    evaluate_lanes(lanes)
    for i in range(n):
        c, wi = cs[i], work[i]
        d, sig = wi.deg, agent_columns(lanes, i, TERMS)[0]
        for a in range(3):
            kxi = p.k_xi[a]
            r1 = power_rate_from(wi.e2[a], p.alpha1[a], p.beta1[a], sig[a])
            r2 = power_rate_from(wi.sigma[a], p.alpha2[a], p.beta2[a], sig[3 + a])
            wi.rate1[a], wi.rate2[a], wi.outer_power[a] = r1, r2, sig[9 + a]
            wi.own[a] = ((wi.lead_acc[a] - kxi * wi.de1[a]) / d
                         - r1 - r2 + reaching_law_from(wi.s[a], c.k1[a], c.k2[a], sig[6 + a]))
    neighbour_accelerations(network, p, cs, work)
    # inner loop (eqs 34-38): every agent's eq 33 command, its attitude errors, their powers
    thrust_commands(nominal, p, p.atan2, cs, work, cmd)
    for i in range(n):
        c, wi, terms = cs[i], work[i], agent_columns(lanes, i, TERMS)
        for a in range(3):
            if p.filtered:
                ref, dref, ddref = attitude_reference(i, a, p, cs, cmd.att)
            else:
                ref, dref, ddref = cmd.att[i, a], 0.0, 0.0
            de1e = x[i, RATE + a] - dref
            e2e = de1e + p.k_eta[a] * (x[i, ATT + a] - ref)
            sge = e2e + c.j1[a]
            se = sge + c.j2[a]
            wi.inner[0, a], wi.inner[1, a], wi.inner[2, a] = ddref, de1e, e2e
            wi.inner[3, a], wi.inner[4, a] = sge, se
            surface_terms(a, e2e, sge, se, lam_e, eps_e, terms)
            advance_filter(i, a, p, cs, cmd.att)
    evaluate_lanes(lanes)
    for i in range(n):
        c, wi = cs[i], work[i]
        sig = agent_columns(lanes, i, TERMS)[0]
        # the torques with the nominal coupling f_η of eq 16
        for a in range(3):
            ddref, de1e, e2e, sge, se = (wi.inner[0, a], wi.inner[1, a], wi.inner[2, a],
                                         wi.inner[3, a], wi.inner[4, a])
            r1 = power_rate_from(e2e, p.alpha1_eta[a], p.beta1_eta[a], sig[a])
            r2 = power_rate_from(sge, p.alpha2_eta[a], p.beta2_eta[a], sig[3 + a])
            ctrl = (ddref - p.k_eta[a] * de1e - r1 - r2 - agent_coupling(i, a, x, nominal)
                    + reaching_law_from(se, c.q1[a], c.q2[a], sig[6 + a]))
            clipped = torque_command(i, a, ctrl, nominal, p, cmd)
            # advance the inner-loop states over the control period
            if not (p.anti_windup and clipped):
                advance_surface(a, c.j1, c.j2, c.q1, c.q2, r1, r2, se, sig[9 + a],
                                p.gamma1_eta[a], p.gamma2_eta[a], p.leak, p.k1_eta[a],
                                p.k2_eta[a], period)
        # advance the outer-loop states
        if not (p.anti_windup and wi.limited != 0.0):
            for a in range(3):
                advance_surface(a, c.i1, c.i2, c.k1, c.k2, wi.rate1[a], wi.rate2[a], wi.s[a],
                                wi.outer_power[a], p.gamma1[a], p.gamma2[a], p.leak, p.k1[a],
                                p.k2[a], period)


CONTROLLER = Controller(
    name="abrinftsmc",
    summary="the paper's ABRINFTSMC (RFDCFCP + RFASC + adaptive gains), clean defaults",
    options=ABRINFTSMCOptions, params=PARAMS, state=STATE, work=WORK, build=build, step=step,
    recorded=RECORDED, distributed=distributed, lanes=LANES,
)
LITERAL = Controller(
    name="abrinftsmc-literal",
    summary="ABRINFTSMC read literally (sign-based sig, atan, no guard, slow filter): diverges",
    options=ABRINFTSMCOptions, params=PARAMS, state=STATE, work=WORK, build=build, step=step,
    recorded=RECORDED, option_defaults=LITERAL_OPTIONS, distributed=distributed, lanes=LANES,
)
