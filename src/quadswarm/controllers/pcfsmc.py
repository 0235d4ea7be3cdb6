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
  :func:`~quadswarm.controllers.common.thrust_commands`, then the thrust cap
  u_z ≤ T_max, which keeps the direction of f + g e_z and so is the exact minimiser of the
  (isotropic) prediction error over the thrust ball.

Inner loop: the same construction on η − η_d (η_d from eq 33 through the shared command
filter), with the nominal coupling f_η of eq 16 cancelled and an optional torque cap.
No integral and no adaptive term: a constant model error (mass, drag, wind) is balanced by a
non-zero surface value, hence a steady formation error.

The options, packing, consensus pass, thrust/torque caps, command filter and coupling are the
shared blocks of :mod:`quadswarm.controllers.common`; :func:`fixed_time_surface` and
:func:`predicted_reaching_rate` are this controller's own. The step gathers each loop's
powers over all agents and evaluates them in one vectorized loop (:mod:`quadswarm.smc`),
in two rounds: the surfaces' |e1|^p and |e1|^q, then the reaching law's sig^a(s), sig^b(s).
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field

from .._jit import jit_borrowing, jit_inline, python
from ..smc import agent_columns, evaluate_lanes, power_term, sig, sig_term
from ..vehicle import ATT, RATE
from .base import Controller
from .common import (
    ANGLES,
    COMMON_PARAMS,
    COMMON_RECORDED,
    COMMON_STATE,
    COMMON_WORK,
    XYZ,
    CommonOptions,
    NonNegGain3,
    Pos,
    TiltDeg,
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


class PCFSMCOptions(CommonOptions):
    """Gains and limits of the PCFSMC reconstruction (defaults: ``tools/tune_baselines.py``)."""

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
    # constraints ("constrained" in the method's name); the rest as in CommonOptions
    thrust_max_N: Pos | None = Field(
        36.0, description="thrust cap [N] (dji_f450 preset: 4 κ_t Ω_max² = 36 N); null = none")
    tilt_max_deg: TiltDeg | None = Field(45.0, description="tilt limit of the thrust "
                                         "direction [deg]; null = none")


PARAMS = (
    *COMMON_PARAMS,
    ("alpha1", 3), ("alpha2", 3), ("p", float), ("q", float), ("patch", float), ("l1", float),
    ("l2", float), ("k1", 3), ("k2", 3), ("a", float), ("b", float), ("h", float),
    ("alpha1_eta", 3), ("alpha2_eta", 3), ("p_eta", float), ("q_eta", float),
    ("patch_eta", float), ("l1_eta", float), ("l2_eta", float), ("k1_eta", 3), ("k2_eta", 3),
    ("a_eta", float), ("b_eta", float), ("h_eta", float),
)
"""Params record: the common fields and both loops' gains, exponents, patch width ε, the
patch coefficients l1, l2 (:func:`patch_coefficients`) and horizon h."""
STATE = (*COMMON_STATE, ("s", 3), ("s_eta", 3))
RECORDED = record_entries(("s", "s", XYZ), ("s_eta", "s", ANGLES)) + COMMON_RECORDED
"""Recorded controller states: the outer and inner sliding variables s (no integrators)."""
TERMS = 6
"""Powers per agent and round of a loop: |e1|^p and |e1|^q per axis (columns 0-2, 3-5), then
sig^a(s) and sig^b(s) (the same columns)."""
WORK = (*COMMON_WORK, ("slope", 3), ("inner", (3, 3)))
"""Per-agent scratch of one control step: the shared block, ∂s/∂e1 per axis of the loop being
computed and the inner loop's η̈_d, e1η, ė1η (rows)."""
LANES = (3, TERMS)
"""The lane scratch: the gathered powers of one round, :data:`TERMS` columns per agent, all
agents' evaluated in one loop (:func:`~quadswarm.smc.evaluate_lanes`)."""


def build(options: PCFSMCOptions, x0: np.ndarray, period_s: float):
    """Params values and initial state values of a run (η_d filter at the measured attitude)."""
    o = options
    fields = {name for name, _ in PARAMS}
    params = {k: v for k, v in o.model_dump().items() if k in fields}
    l1, l2 = _patch(o.p, o.patch_m, "patch_m")
    l1_eta, l2_eta = _patch(o.p_eta, o.patch_eta_rad, "patch_eta_rad")
    params.update(common_values(o, period_s), patch=o.patch_m, h=o.horizon_s,
                  patch_eta=o.patch_eta_rad, h_eta=o.horizon_eta_s, l1=l1, l2=l2,
                  l1_eta=l1_eta, l2_eta=l2_eta)
    return params, filter_at(x0)


def _patch(p: float, eps: float, name: str) -> tuple[float, float]:
    """:func:`patch_coefficients` in Python (no compile on the build path; numpy's pow is libm's,
    as the compiled code's); a ``ValueError`` (a scenario error) where ε is so small that they
    overflow."""
    with np.errstate(over="ignore"):
        l1, l2 = python(patch_coefficients)(np.float64(p), np.float64(eps))
    if not (math.isfinite(l1) and math.isfinite(l2)):
        raise ValueError(f"pcfsmc: {name} = {eps:g} is too small: the patch coefficient "
                         "(p - 1) ε^(p-2) overflows")
    return float(l1), float(l2)


# --- this controller's pieces ------------------------------------------------------------------


@jit_inline
def patch_coefficients(p, eps):
    """(l1, l2) = ((2 − p) ε^(p−1), (p − 1) ε^(p−2)) of the C¹ patch l1 e1 + l2 sig²(e1) that
    replaces sig^p(e1) below |e1| = ε (same value and slope at ε)."""
    return (2.0 - p) * eps ** (p - 1.0), (p - 1.0) * eps ** (p - 2.0)


@jit_borrowing
def fixed_time_surface(e1, e2, alpha1, alpha2, p, q, eps):
    """Non-singular fixed-time surface s = e2 + α1 φ_p(e1) + α2 sig^q(e1) and ∂s/∂e1.

    φ_p = sig^p(e1) for |e1| ≥ ε; below ε the C¹ patch l1 e1 + l2 sig²(e1) with
    l1 = (2 − p) ε^(p−1), l2 = (p − 1) ε^(p−2) (same value and slope at |e1| = ε), so that
    ∂s/∂e1 ≤ α1 p ε^(p−1) + α2 q |e1|^(q−1) stays bounded at e1 = 0. Returns (s, ∂s/∂e1).
    """
    l1, l2 = patch_coefficients(p, eps)
    ae = abs(e1)
    return fixed_time_surface_from(e1, e2, alpha1, alpha2, p, q, eps, l1, l2, ae**p, ae**q)


@jit_inline
def fixed_time_surface_from(e1, e2, alpha1, alpha2, p, q, eps, l1, l2, power_p, power_q):
    """:func:`fixed_time_surface` with the patch coefficients and |e1|^p, |e1|^q given (e.g.
    gathered by :func:`fixed_time_terms`). The powers' derivatives are taken from them:
    p |e1|^(p−1) = p |e1|^p / |e1| (|e1| ≥ ε > 0), q |e1|^(q−1) = q |e1|^q / |e1| (0 at
    e1 = 0, q > 1)."""
    ae = abs(e1)
    sign = 0.0 if e1 == 0.0 else math.copysign(1.0, e1)
    if ae >= eps:
        phi, dphi = sign * power_p, p * power_p / ae
    else:
        phi, dphi = l1 * e1 + l2 * e1 * ae, l1 + 2.0 * l2 * ae
    dq = q * power_q / ae if ae > 0.0 else 0.0
    return e2 + alpha1 * phi + alpha2 * sign * power_q, alpha1 * dphi + alpha2 * dq


@jit_inline
def fixed_time_terms(a, e1, p, q, terms):
    """|e1|^p and |e1|^q of axis ``a`` as columns ``a`` and 3 + ``a`` of ``terms``
    (:data:`TERMS`), for :func:`fixed_time_surface_from`."""
    ae = abs(e1)
    power_term(ae, p, terms, a)
    power_term(ae, q, terms, 3 + a)


@jit_borrowing
def predicted_reaching_rate(s, k1, k2, a, b, h):
    """ṡ that makes the Taylor prediction s + h ṡ equal the reaching-law reference s*(t + h).

    s*(t + h) is the fixed-time law ṡ = −k1 sig^a(s) − k2 sig^b(s) advanced over h and stopped
    at s = 0 (the exact solution reaches the manifold and stays): the rate is bounded by
    |s| / h, which keeps the sampled loop free of the infinite gain of sig^a at 0.
    """
    return predicted_reaching_rate_from(s, k1, k2, h, sig(s, a, 0.0), sig(s, b, 0.0))


@jit_inline
def predicted_reaching_rate_from(s, k1, k2, h, sig_a, sig_b):
    """:func:`predicted_reaching_rate` with sig^a(s) and sig^b(s) given (e.g. gathered by
    :func:`reaching_terms`)."""
    rate = -(k1 * sig_a + k2 * sig_b)
    if h * abs(rate) > abs(s):
        return -s / h
    return rate


@jit_inline
def reaching_terms(a, s, exp_a, exp_b, terms):
    """sig^a(s) and sig^b(s) of axis ``a`` as columns ``a`` and 3 + ``a`` of ``terms``."""
    sig_term(s, exp_a, 0.0, terms, a)
    sig_term(s, exp_b, 0.0, terms, 3 + a)


@jit_inline
def surfaces_round(e1, e2, alpha1, alpha2, p, q, eps, l1, l2, exp_a, exp_b, s, wi, terms):
    """One loop's surfaces of an agent from its evaluated |e1|^p, |e1|^q (its columns
    ``terms`` of the lane scratch): s per axis into ``s`` (the agent's state field), ∂s/∂e1
    into ``wi.slope``, and sig^a(s), sig^b(s) as the next round's terms. ``e1``, ``e2``, the
    gains: per axis."""
    for a in range(3):
        sa, ds = fixed_time_surface_from(e1[a], e2[a], alpha1[a], alpha2[a], p, q, eps, l1, l2,
                                         terms[0, a], terms[0, 3 + a])
        s[a], wi.slope[a] = sa, ds
        reaching_terms(a, sa, exp_a, exp_b, terms)


# --- the controller ---------------------------------------------------------------------------


@jit_borrowing
def step(t, period, sensed, leader, network, nominal, p, cs, work, cmd, lanes):
    """One control instant for all agents: fills ``cmd`` (u, the eq 33 η_d, the broadcast f)
    and advances the controller state ``cs`` by ``period`` seconds.

    Each loop's powers are gathered over all agents into the lane scratch ``lanes``
    (:data:`LANES`) and evaluated together in two rounds (|e1|^p, |e1|^q of the surfaces,
    then sig^a, sig^b of the reaching law; :func:`~quadswarm.smc.evaluate_lanes`); the order
    of every agent's own operations is that of the equations."""
    x = sensed
    n = x.shape[0]
    # outer loop: every agent's surface powers, its surfaces, their reaching powers, its f
    formation_pass(period, x, leader, network, p, cs, work, cmd)
    for i in range(n):
        for a in range(3):
            fixed_time_terms(a, work[i].e1[a], p.p, p.q, agent_columns(lanes, i, TERMS))
    evaluate_lanes(lanes)
    for i in range(n):
        wi = work[i]
        surfaces_round(wi.e1, wi.de1, p.alpha1, p.alpha2, p.p, p.q, p.patch, p.l1, p.l2, p.a,
                       p.b, cs[i].s, wi, agent_columns(lanes, i, TERMS))
    evaluate_lanes(lanes)
    for i in range(n):
        wi, terms = work[i], agent_columns(lanes, i, TERMS)
        for a in range(3):
            rate = predicted_reaching_rate_from(cs[i].s[a], p.k1[a], p.k2[a], p.h,
                                                terms[0, a], terms[0, 3 + a])
            wi.own[a] = (wi.lead_acc[a] - wi.slope[a] * wi.de1[a] + rate) / wi.deg
    neighbour_accelerations(network, p, cs, work)
    # inner loop: every agent's eq 33 command and attitude errors, then as the outer loop
    thrust_commands(nominal, p, True, cs, work, cmd)
    for i in range(n):
        wi = work[i]
        for a in range(3):
            ref, dref, ddref = attitude_reference(i, a, p, cs, cmd.att)
            e1e = x[i, ATT + a] - ref
            wi.inner[0, a], wi.inner[1, a], wi.inner[2, a] = ddref, e1e, x[i, RATE + a] - dref
            fixed_time_terms(a, e1e, p.p_eta, p.q_eta, agent_columns(lanes, i, TERMS))
            advance_filter(i, a, p, cs, cmd.att)
    evaluate_lanes(lanes)
    for i in range(n):
        wi = work[i]
        surfaces_round(wi.inner[1], wi.inner[2], p.alpha1_eta, p.alpha2_eta, p.p_eta, p.q_eta,
                       p.patch_eta, p.l1_eta, p.l2_eta, p.a_eta, p.b_eta, cs[i].s_eta, wi,
                       agent_columns(lanes, i, TERMS))
    evaluate_lanes(lanes)
    for i in range(n):
        wi, terms = work[i], agent_columns(lanes, i, TERMS)
        for a in range(3):
            rate = predicted_reaching_rate_from(cs[i].s_eta[a], p.k1_eta[a], p.k2_eta[a],
                                                p.h_eta, terms[0, a], terms[0, 3 + a])
            ctrl = (wi.inner[0, a] - agent_coupling(i, a, x, nominal)
                    - wi.slope[a] * wi.inner[2, a] + rate)
            torque_command(i, a, ctrl, nominal, p, cmd)


CONTROLLER = Controller(
    name="pcfsmc",
    summary="baseline [35], reconstructed: predictor-based constrained fixed-time SMC",
    options=PCFSMCOptions, params=PARAMS, state=STATE, work=WORK, build=build, step=step,
    recorded=RECORDED, distributed=distributed, lanes=LANES,
)
