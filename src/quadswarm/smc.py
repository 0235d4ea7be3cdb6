"""Sliding-mode building blocks shared by every controller (scalar, compiled).

ABRINFTSMC, the PCFSMC and DRFC reconstructions and any new sliding-mode controller are built
from these few functions, so that a choice such as the form of ``sig`` is made once.
"""

from __future__ import annotations

import math

from . import elementary
from ._jit import jit_borrowing, jit_inline

__all__ = ["adaptive_gain_rates", "adaptive_gain_rates_from", "agent_columns", "evaluate_lanes",
           "evaluate_terms", "power_rate", "power_rate_from", "power_term", "reaching_law",
           "reaching_law_from", "saturation", "sig", "sig_parts", "sig_term"]


@jit_inline
def sig(x: float, lam: float, eps: float) -> float:
    """Power function sig^λ(x) = |x|^λ sign(x) (eqs 26, 29, 32, 36-39).

    ``eps = 0`` is the literal form. ``eps > 0`` is the smooth form
    x (x² + ε²)^((λ−1)/2): identical far from zero, finite slope ε^(λ−1) at zero (the literal
    form has infinite gain there and chatters in a sampled loop, paper-notes §10).
    """
    factor, base, exponent = sig_parts(x, lam, eps)
    return factor * base**exponent


@jit_inline
def sig_parts(x: float, lam: float, eps: float):
    """sig^λ(x) of :func:`sig` as (factor, base, exponent), sig = factor · base^exponent (λ > 0):
    (x, x² + ε², (λ−1)/2) in the smooth form, (sign(x), |x|, λ) in the literal one (sign 0 at
    x = 0). The one place where the two forms are written."""
    if eps > 0.0:
        return x, x * x + eps * eps, 0.5 * (lam - 1.0)
    return (0.0 if x == 0.0 else math.copysign(1.0, x)), abs(x), lam


@jit_inline
def power_rate(x: float, alpha: float, beta: float, lam: float, eps: float) -> float:
    """α x + β sig^λ(x): the integrand of the recursive surfaces (eqs 26, 38)."""
    return power_rate_from(x, alpha, beta, sig(x, lam, eps))


@jit_inline
def power_rate_from(x: float, alpha: float, beta: float, sig_x: float) -> float:
    """:func:`power_rate` with sig^λ(x) given (``sig_x``, e.g. from :func:`evaluate_terms`)."""
    return alpha * x + beta * sig_x


@jit_inline
def reaching_law(s: float, k1: float, k2: float, lam: float, eps: float) -> float:
    """Power-rate reaching term −k1 s − k2 sig^λ(s) (eqs 29, 36, 39)."""
    return reaching_law_from(s, k1, k2, sig(s, lam, eps))


@jit_inline
def reaching_law_from(s: float, k1: float, k2: float, sig_s: float) -> float:
    """:func:`reaching_law` with sig^λ(s) given (``sig_s``)."""
    return -(k1 * s + k2 * sig_s)


@jit_inline
def adaptive_gain_rates(s: float, gamma1: float, gamma2: float, lam: float, leak: float,
                        k1: float, k2: float, k1_ref: float, k2_ref: float):
    """Adaptive laws of eq 40: dk̂1/dt = γ1 |s|², dk̂2/dt = γ2 |s|^(λ+1).

    ``leak > 0`` adds an optional σ-modification −leak (k̂ − k̂_ref) (not in the paper: with
    law 40 alone the gains only grow).
    """
    return adaptive_gain_rates_from(s, abs(s) ** (lam + 1.0), gamma1, gamma2, leak, k1, k2,
                                    k1_ref, k2_ref)


@jit_inline
def adaptive_gain_rates_from(s: float, power_s: float, gamma1: float, gamma2: float,
                             leak: float, k1: float, k2: float, k1_ref: float, k2_ref: float):
    """:func:`adaptive_gain_rates` (eq 40) with |s|^(λ+1) given (``power_s``)."""
    a = abs(s)
    dk1 = gamma1 * a * a - leak * (k1 - k1_ref)
    dk2 = gamma2 * power_s - leak * (k2 - k2_ref)
    return dk1, dk2


# --- powers in lanes: gather the terms of many surfaces, evaluate them in one loop -------------
#
# A controller with many fractional powers per step (ABRINFTSMC: 24 per agent) stores each as a
# column (factor, base, exponent) of its lane scratch (controllers.base.LANE_STEP_PARAMETERS:
# agent i's columns in agent_columns), then evaluates every agent's columns in one loop that
# LLVM vectorizes (evaluate_lanes; elementary.power has no libm call); one power at a time,
# libm is faster (docs/performance.md, "Lanes"). With QUADSWARM_LIBM=1 the results are those
# of sig and adaptive_gain_rates above bit for bit: the same pow of the same base, times x or
# ±1.


@jit_inline
def sig_term(x: float, lam: float, eps: float, terms, k: int) -> None:
    """Store sig^λ(x) of :func:`sig` (both forms, :func:`sig_parts`) as column ``k`` of
    ``terms`` (rows factor, base, exponent)."""
    terms[0, k], terms[1, k], terms[2, k] = sig_parts(x, lam, eps)


@jit_inline
def power_term(base: float, exponent: float, terms, k: int) -> None:
    """Store base^exponent (base ≥ 0) as column ``k`` of ``terms``, e.g. the |s|^(λ+1) of
    eq 40."""
    terms[0, k] = 1.0
    terms[1, k] = base
    terms[2, k] = exponent


@jit_inline
def evaluate_terms(terms) -> None:
    """Replace row 0 of ``terms`` (3, K) by factor · base^exponent, column by column, in one
    loop over the columns (vectorized when compiled)."""
    for k in range(terms.shape[1]):
        terms[0, k] = terms[0, k] * elementary.power(terms[1, k], terms[2, k])


@jit_inline
def agent_columns(lanes, i: int, columns: int):
    """Agent i's ``columns`` columns of a run's lane scratch ``lanes`` (R, W), W = columns · N
    padded (:func:`~quadswarm.controllers.base.lane_width`): the view (R, columns) in which a
    step stores that agent's terms."""
    return lanes[:, i * columns:(i + 1) * columns]


@jit_borrowing
def evaluate_lanes(terms) -> None:
    """:func:`evaluate_terms` of a whole lane scratch (3, W), W = K N padded to a multiple of
    8: every agent's K terms in one loop over contiguous columns, whose vectors are all full
    (the padding evaluates 0 · 0⁰ = 0); a call, not inlined, so that one compiled copy of the
    power serves every loop of a step and the compile stays short."""
    evaluate_terms(terms)


@jit_inline
def saturation(x: float, width: float) -> float:
    """Boundary-layer switching sat(x / width) ∈ [−1, 1] (sign(x) when ``width`` is 0)."""
    if width <= 0.0:
        return 0.0 if x == 0.0 else math.copysign(1.0, x)
    y = x / width
    return max(-1.0, min(1.0, y))
