"""Sliding-mode building blocks shared by every controller (scalar, compiled).

ABRINFTSMC, the PCFSMC and DRFC reconstructions and any new sliding-mode controller are built
from these few functions, so that a choice such as the form of ``sig`` is made once.
"""

from __future__ import annotations

import math

from . import elementary
from ._jit import jit_inline

__all__ = ["adaptive_gain_rates", "adaptive_gain_rates_of", "power_rate", "power_rate_of",
           "reaching_law", "reaching_law_of", "saturation", "sig", "sig_batch"]


@jit_inline
def sig(x: float, lam: float, eps: float) -> float:
    """Power function sig^λ(x) = |x|^λ sign(x) (eqs 26, 29, 32, 36-39).

    ``eps = 0`` is the literal form. ``eps > 0`` is the smooth form
    x (x² + ε²)^((λ−1)/2): identical far from zero, finite slope ε^(λ−1) at zero (the literal
    form has infinite gain there and chatters in a sampled loop, paper-notes §10).
    """
    if eps > 0.0:
        return x * (x * x + eps * eps) ** (0.5 * (lam - 1.0))
    if x == 0.0:
        return 0.0
    return math.copysign(abs(x) ** lam, x)


@jit_inline
def sig_batch(values, lams, epss, out):
    """``out[j] = sig^λ_j(values[j])`` with ε_j (1-D arrays of one length): the sig terms of
    one agent gathered into one loop. The loop calls :func:`quadswarm.elementary.sig`, which
    LLVM vectorizes (four or eight terms per instruction), where :func:`sig` calls libm one
    term at a time; the two agree within a few units in the last place (a power with
    exponent λ + 1 is ``sig(|x|, λ + 1, 0)``)."""
    for j in range(values.shape[0]):
        out[j] = elementary.sig(values[j], lams[j], epss[j])


@jit_inline
def power_rate_of(x: float, sig_x: float, alpha: float, beta: float) -> float:
    """α x + β sig^λ(x) with sig^λ(x) given (eqs 26, 38)."""
    return alpha * x + beta * sig_x


@jit_inline
def power_rate(x: float, alpha: float, beta: float, lam: float, eps: float) -> float:
    """α x + β sig^λ(x): the integrand of the recursive surfaces (eqs 26, 38)."""
    return power_rate_of(x, sig(x, lam, eps), alpha, beta)


@jit_inline
def reaching_law_of(s: float, sig_s: float, k1: float, k2: float) -> float:
    """−k1 s − k2 sig^λ(s) with sig^λ(s) given (eqs 29, 36, 39)."""
    return -(k1 * s + k2 * sig_s)


@jit_inline
def reaching_law(s: float, k1: float, k2: float, lam: float, eps: float) -> float:
    """Power-rate reaching term −k1 s − k2 sig^λ(s) (eqs 29, 36, 39)."""
    return reaching_law_of(s, sig(s, lam, eps), k1, k2)


@jit_inline
def adaptive_gain_rates_of(s: float, s_pow: float, gamma1: float, gamma2: float, leak: float,
                           k1: float, k2: float, k1_ref: float, k2_ref: float):
    """:func:`adaptive_gain_rates` with |s|^(λ+1) given as ``s_pow`` (eq 40)."""
    a = abs(s)
    dk1 = gamma1 * a * a - leak * (k1 - k1_ref)
    dk2 = gamma2 * s_pow - leak * (k2 - k2_ref)
    return dk1, dk2


@jit_inline
def adaptive_gain_rates(s: float, gamma1: float, gamma2: float, lam: float, leak: float,
                        k1: float, k2: float, k1_ref: float, k2_ref: float):
    """Adaptive laws of eq 40: dk̂1/dt = γ1 |s|², dk̂2/dt = γ2 |s|^(λ+1).

    ``leak > 0`` adds an optional σ-modification −leak (k̂ − k̂_ref) (not in the paper: with
    law 40 alone the gains only grow).
    """
    return adaptive_gain_rates_of(s, abs(s) ** (lam + 1.0), gamma1, gamma2, leak, k1, k2,
                                  k1_ref, k2_ref)


@jit_inline
def saturation(x: float, width: float) -> float:
    """Boundary-layer switching sat(x / width) ∈ [−1, 1] (sign(x) when ``width`` is 0)."""
    if width <= 0.0:
        return 0.0 if x == 0.0 else math.copysign(1.0, x)
    y = x / width
    return max(-1.0, min(1.0, y))
