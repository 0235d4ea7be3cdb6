"""Why ABRINFTSMC's consensus law fails on ill-conditioned graphs: its outer loop, linearized
and split into the graph's modes (docs/graphs.md).

Usage: ``python tools/consensus_modes.py``. Prints, for the three sources of the neighbours'
accelerations ν̇_j (``solve``, ``delayed``, ``zero``), the growth rate of the slowest-decaying
mode against the eigenvalue λ of J = (D + B)⁻¹ A, and the predicted verdict for a few graphs.

The model: per axis, every agent a double integrator driven by its commanded acceleration
through the attitude loop (a second-order lag at the command filter's 100 rad/s, ζ = 1), the
ABRINFTSMC outer loop of eqs 18-32 with the paper's gains (section VI), the smooth sig^λ
linearized at 0 (slope ε^(λ−1)) and the adaptive gains at their initial values, sampled at the
1 ms control period. With e1 = (L + B) x (x the agents' formation errors), every matrix of the
closed loop is a polynomial in J, so it splits into one 7-state system per eigenvalue λ of J
(μ = 1 − λ is the matching eigenvalue of (D + B)⁻¹ (L + B)):

- ``solve``: f = (L + B)⁻¹ (D + B) f_own, so the loop of every mode is the single-agent design
  (μ cancels): stable on every graph, but the commands are f_own amplified by
  ‖(L + B)⁻¹ (D + B)‖ (144 on the 12-agent two-way chain), which no vehicle delivers;
- ``delayed``: f_k = f_own,k + J f_(k−1), a first-order recursion per mode with pole λ;
- ``zero``: f = f_own, so a mode's input gain is μ instead of 1.
"""

from __future__ import annotations

import numpy as np

from quadswarm.controllers.abrinftsmc import ABRINFTSMCOptions
from quadswarm.controllers.common import graph_conditioning

PERIOD_S = 1e-3
LAG_OMEGA = 100.0


def gains(o: ABRINFTSMCOptions) -> tuple[float, float, float, float]:
    """(k_ξ, c1, c2, c3): the linear gains of α1 e2 + β1 sig(e2), α2 σ + β2 sig(σ) and
    k̂1 s + k̂2 sig(s) at 0 (x-axis values)."""
    slope = o.sig_epsilon_position ** (o.lam - 1.0)
    first = lambda g: float(np.atleast_1d(g)[0])  # noqa: E731
    return (first(o.k_xi), first(o.alpha1) + first(o.beta1) * slope,
            first(o.alpha2) + first(o.beta2) * slope, first(o.k1) + first(o.k2) * slope)


def mode_map(lam: complex, source: str, o: ABRINFTSMCOptions) -> np.ndarray:
    """One control period of mode λ: state (x, v, ∫r1, ∫r2, f_prev, a, ȧ)."""
    k, c1, c2, c3 = gains(o)
    mu = 1.0 - lam
    n = 7
    eye = np.eye(n, dtype=complex)
    e2 = mu * (k * eye[0] + eye[1])
    sigma = e2 + eye[2]
    s = sigma + eye[3]
    own = -k * mu * eye[1] - c1 * e2 - c2 * sigma - c3 * s
    f = {"solve": own / mu, "delayed": own + lam * eye[4], "zero": own}[source]
    t, w = PERIOD_S, LAG_OMEGA
    m = np.zeros((n, n), dtype=complex)
    m[0] = eye[0] + t * eye[1] + 0.5 * t * t * eye[5]
    m[1] = eye[1] + t * eye[5]
    m[2] = eye[2] + t * c1 * e2
    m[3] = eye[3] + t * c2 * sigma
    m[4] = f
    m[5] = eye[5] + t * eye[6]
    m[6] = eye[6] + t * (w * w * (f - eye[5]) - 2.0 * w * eye[6])
    return m


def growth_rate(lam: complex, source: str, o: ABRINFTSMCOptions) -> float:
    """(|largest eigenvalue| − 1) / period [1/s]: > 0 means the mode grows."""
    return float((np.abs(np.linalg.eigvals(mode_map(lam, source, o))).max() - 1.0) / PERIOD_S)


def two_way_chain(n: int) -> np.ndarray:
    a = np.eye(n, k=-1)
    return a + a.T


def main() -> None:
    o = ABRINFTSMCOptions()
    sources = ("solve", "delayed", "zero")
    print("| λ of (D + B)⁻¹ A | μ | " + " | ".join(f"`{s}` [1/s]" for s in sources) + " |")
    print("|---|---|" + "---|" * len(sources))
    for lam in (-0.99, -0.95, -0.5, 0.0, 0.5, 0.9, 0.94, 0.95, 0.96, 0.97, 0.98, 0.99):
        rates = " | ".join(f"{growth_rate(lam, s, o):+.3f}" for s in sources)
        print(f"| {lam:+.2f} | {1 - lam:.2f} | {rates} |")
    for s in ("delayed", "zero"):
        grid = np.linspace(0.0, 0.999, 2000)
        unstable = grid[[growth_rate(v, s, o) > 0 for v in grid]]
        print(f"`{s}`: real modes grow for λ ≥ {unstable.min():.3f}" if unstable.size
              else f"`{s}`: no real mode in [0, 1) grows")
    print()
    print("| graph | λ_min(L + B) | ρ((D + B)⁻¹ A) | ‖(L + B)⁻¹(D + B)‖∞ | "
          + " | ".join(f"`{s}` worst mode [1/s]" for s in sources) + " |")
    print("|---|---|---|---|" + "---|" * len(sources))
    for n in (3, 6, 12):
        a = two_way_chain(n)
        b = np.zeros(n)
        b[0] = 1.0
        g = graph_conditioning(a, b)
        d = a.sum(axis=1) + b
        lams = np.linalg.eigvals(a / d[:, None])
        amp = np.abs(np.linalg.solve(np.diag(d) - a, np.diag(d))).sum(axis=1).max()
        worst = " | ".join(f"{max(growth_rate(v, s, o) for v in lams):+.3f}" for s in sources)
        print(f"| two-way chain, N = {n}, agent 1 pinned | {g.lambda_min:.4f} | "
              f"{g.jacobi_radius:.4f} | {amp:.0f} | {worst} |")


if __name__ == "__main__":
    main()
