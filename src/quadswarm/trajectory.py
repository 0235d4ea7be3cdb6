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

from . import elementary
from ._jit import jit_inline

__all__ = ["SumOfSines", "circle", "figure_eight", "hover", "sum_of_sines", "sum_of_sines_work"]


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
        out = np.zeros((3, self.base.shape[0], 1))
        sum_of_sines(self.base, self.terms, np.array([float(t_s)]), True,
                     sum_of_sines_work(self.terms, 1), out)
        return out[:, :, 0]


@jit_inline
def sum_of_sines(base, terms, times, derivatives, work, out):
    """Value, and with ``derivatives`` the first and second time derivative, of a
    :class:`SumOfSines` at each of ``times`` (T,) [s] into ``out`` (3, n_axes, T): rows value,
    d/dt, d²/dt² (row 0 only without ``derivatives``).

    The sines and cosines of the nonzero terms at all times are taken first, in one loop over
    a contiguous array (:func:`quadswarm.elementary.sincos`, vectorized when compiled;
    ``work``: scratch of at least 2 n_axes K T floats), then the sums, each a loop over the
    times, per axis in the order of the terms.
    """
    n = times.shape[0]
    m = 0
    for a in range(terms.shape[0]):
        for k in range(terms.shape[1]):
            if terms[a, k, 0] != 0.0:  # zero padding has no sine
                w, phase = terms[a, k, 1], terms[a, k, 2]
                for j in range(n):
                    work[m * n + j] = w * times[j] + phase
                m += 1
    cosines = m * n  # where the cosines start in work
    for q in range(m * n):  # one loop for both forms (two compiled about 1.5 s longer)
        work[q], work[cosines + q] = elementary.sincos(work[q])
    q = 0
    for a in range(terms.shape[0]):
        offset, rate = base[a, 0], base[a, 1]
        for j in range(n):
            out[0, a, j] = offset + rate * times[j]
        if derivatives:
            for j in range(n):
                out[1, a, j] = rate
                out[2, a, j] = 0.0
        for k in range(terms.shape[1]):
            amp, w = terms[a, k, 0], terms[a, k, 1]
            if amp == 0.0:
                continue
            sines = work[q * n : (q + 1) * n]
            for j in range(n):
                out[0, a, j] += amp * sines[j]
            if derivatives:
                cos = work[cosines + q * n : cosines + (q + 1) * n]
                for j in range(n):
                    out[1, a, j] += amp * w * cos[j]
                    out[2, a, j] -= amp * w * w * sines[j]
            q += 1


def sum_of_sines_work(terms: np.ndarray, n_times: int) -> np.ndarray:
    """Scratch for :func:`sum_of_sines` of ``terms`` (n_axes, K, 3) at ``n_times`` times
    (made in Python and passed in)."""
    return np.zeros(2 * terms.shape[0] * terms.shape[1] * n_times)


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
