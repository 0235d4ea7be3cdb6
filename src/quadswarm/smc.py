"""Sliding-mode building blocks shared by every controller (scalar, compiled).

ABRINFTSMC, the PCFSMC and DRFC reconstructions and any new sliding-mode controller are built
from these few functions, so that a choice such as the form of ``sig`` is made once.
"""

from __future__ import annotations

import math

from ._jit import jit_inline

__all__ = ["adaptive_gain_rates", "power_rate", "reaching_law", "saturation", "sig"]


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
def power_rate(x: float, alpha: float, beta: float, lam: float, eps: float) -> float:
    """α x + β sig^λ(x): the integrand of the recursive surfaces (eqs 26, 38)."""
    return alpha * x + beta * sig(x, lam, eps)


@jit_inline
def reaching_law(s: float, k1: float, k2: float, lam: float, eps: float) -> float:
    """Power-rate reaching term −k1 s − k2 sig^λ(s) (eqs 29, 36, 39)."""
    return -(k1 * s + k2 * sig(s, lam, eps))


@jit_inline
def adaptive_gain_rates(s: float, gamma1: float, gamma2: float, lam: float, leak: float,
                        k1: float, k2: float, k1_ref: float, k2_ref: float):
    """Adaptive laws of eq 40: dk̂1/dt = γ1 |s|², dk̂2/dt = γ2 |s|^(λ+1).

    ``leak > 0`` adds an optional σ-modification −leak (k̂ − k̂_ref) (not in the paper: with
    law 40 alone the gains only grow).
    """
    a = abs(s)
    dk1 = gamma1 * a * a - leak * (k1 - k1_ref)
    dk2 = gamma2 * a ** (lam + 1.0) - leak * (k2 - k2_ref)
    return dk1, dk2


@jit_inline
def saturation(x: float, width: float) -> float:
    """Boundary-layer switching sat(x / width) ∈ [−1, 1] (sign(x) when ``width`` is 0)."""
    if width <= 0.0:
        return 0.0 if x == 0.0 else math.copysign(1.0, x)
    y = x / width
    return max(-1.0, min(1.0, y))
