"""Leader reference trajectories with analytic position, velocity and acceleration.

Every trajectory is a per-axis *sum of sinusoids plus a linear term*::

    p_a(t) = c_a + v_a t + Σ_k A_ak sin(ω_ak t + φ_ak)

packed as ``base`` (n_axes, 2) = (c, v) and ``terms`` (n_axes, K, 3) = (A, ω, φ), zero-padded.
The paper's circle (eq 63) and figure-eight (eq 65) and a hover are special cases. The same
form and evaluator serve the scenario-1 gusts (eq 62) in :mod:`quadswarm.disturbances`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._jit import jit_inline

__all__ = ["SumOfSines", "circle", "figure_eight", "hover", "sum_of_sines"]


@dataclass(frozen=True)
class SumOfSines:
    """Per-axis sum of sinusoids plus offset and constant rate.

    Attributes
    ----------
    base : (n_axes, 2) array
        Offset c_a and rate v_a of each axis (units of the signal, and per second).
    terms : (n_axes, K, 3) array
        Amplitude A, angular frequency ω [rad/s] and phase φ [rad] of each sine term.
    """

    base: np.ndarray
    terms: np.ndarray

    def __post_init__(self) -> None:
        base = np.array(self.base, dtype=float, ndmin=2)
        terms = np.array(self.terms, dtype=float)
        if terms.ndim != 3 or terms.shape[2] != 3 or terms.shape[0] != base.shape[0]:
            raise ValueError("terms must have shape (n_axes, K, 3) matching base (n_axes, 2)")
        if base.shape[1] != 2 or not (np.all(np.isfinite(base)) and np.all(np.isfinite(terms))):
            raise ValueError("base must be finite with shape (n_axes, 2)")
        object.__setattr__(self, "base", base)
        object.__setattr__(self, "terms", terms)

    @classmethod
    def from_axes(cls, axes: list[dict]) -> SumOfSines:
        """Build from one dict per axis: ``{"offset", "rate", "terms": [(A, ω, φ), ...]}``."""
        k = max([len(a.get("terms", ())) for a in axes] + [1])
        terms = np.zeros((len(axes), k, 3))
        for i, a in enumerate(axes):
            for j, term in enumerate(a.get("terms", ())):
                terms[i, j] = term
        base = [[a.get("offset", 0.0), a.get("rate", 0.0)] for a in axes]
        return cls(np.array(base, dtype=float), terms)

    def evaluate(self, t_s: float) -> np.ndarray:
        """(3, n_axes) array of value, first and second time derivative at ``t_s``."""
        out = np.zeros((3, self.base.shape[0]))
        sum_of_sines(self.base, self.terms, t_s, out)
        return out


@jit_inline
def sum_of_sines(base, terms, t, out):
    """Value, derivative and second derivative of a :class:`SumOfSines` at time ``t``.

    ``out`` has shape (3, n_axes): rows value, d/dt, d²/dt².
    """
    for a in range(base.shape[0]):
        p = base[a, 0] + base[a, 1] * t
        v = base[a, 1]
        acc = 0.0
        for k in range(terms.shape[1]):
            amp, w, ph = terms[a, k, 0], terms[a, k, 1], terms[a, k, 2]
            if amp == 0.0:  # zero padding
                continue
            arg = w * t + ph
            s, c = math.sin(arg), math.cos(arg)
            p += amp * s
            v += amp * w * c
            acc -= amp * w * w * s
        out[0, a] = p
        out[1, a] = v
        out[2, a] = acc


def circle(radius_m: float = 2.5, omega_rad_s: float = 0.2, altitude_m: float = 3.0,
           center_m: tuple[float, float] = (0.0, 0.0)) -> SumOfSines:
    """Horizontal circle, eq 63: ξ0 = (r cos ωt, r sin ωt, h) (paper: r 2.5 m, ω 0.2 rad/s)."""
    return SumOfSines.from_axes([
        {"offset": center_m[0], "terms": [(radius_m, omega_rad_s, math.pi / 2)]},
        {"offset": center_m[1], "terms": [(radius_m, omega_rad_s, 0.0)]},
        {"offset": altitude_m},
    ])


def figure_eight(radius_m: float = 2.5, omega_rad_s: float = 0.2, altitude_m: float = 3.0,
                 center_m: tuple[float, float] = (0.0, 0.0)) -> SumOfSines:
    """Figure-eight (Lissajous 1:2), eq 65: ξ0 = (r cos ωt, r sin 2ωt, h)."""
    return SumOfSines.from_axes([
        {"offset": center_m[0], "terms": [(radius_m, omega_rad_s, math.pi / 2)]},
        {"offset": center_m[1], "terms": [(radius_m, 2 * omega_rad_s, 0.0)]},
        {"offset": altitude_m},
    ])


def hover(position_m: tuple[float, float, float] = (0.0, 0.0, 3.0)) -> SumOfSines:
    """A leader at rest at ``position_m``."""
    return SumOfSines.from_axes([{"offset": p} for p in position_m])
