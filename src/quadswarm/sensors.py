"""Imperfect sensing: what each agent measures of its own state (``docs/faults.md``).

At every control instant c the controller (and what the agent broadcasts,
:func:`quadswarm.graph.compose_packet`) sees the measurement

    x̃_i,k = x_i,k + b_k + σ_k n_i,k(c),   n ~ N(0, 1) independent per agent, component, instant

of the true state x_i (the plant integrates the truth): a constant bias b and discrete white
noise of standard deviation σ per sample, per component of ``[ξ, ν, η, η̇]`` (m, m/s, rad,
rad/s). The noise is drawn from the counter-based generator (:mod:`quadswarm.rng`, channel
``NOISE``, the run's key, index 12 i + k with i the agent's index in its run), so it is
reproducible bit for bit, and the same when the run is flown side by side with others
(:mod:`quadswarm.packing`: each agent carries its run's key and its own index). Both the truth
and the measurement are recorded.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from . import rng
from ._jit import jit_borrowing

__all__ = ["Sensors", "measure", "noisy_sensors", "perfect_sensors"]


class Sensors(NamedTuple):
    """The sensing model of one run; ``on`` False: the controller sees the true state."""

    on: bool
    key: np.ndarray
    """(N,) uint64: each agent's run's key of the counter-based generator (one value in a
    run)."""
    agent: np.ndarray
    """(N,) int: each agent's index in its run (0 … N − 1 in a run alone)."""
    sigma: np.ndarray
    """(12,) noise standard deviation per state component [m, m/s, rad, rad/s]."""
    bias: np.ndarray
    """(12,) constant bias per state component [m, m/s, rad, rad/s]."""


def perfect_sensors(n: int) -> Sensors:
    """Perfect sensing of ``n`` agents (the controller sees the true state)."""
    return noisy_sensors(False, 0, np.zeros(12), np.zeros(12), n)


def noisy_sensors(on: bool, key: int, sigma: np.ndarray, bias: np.ndarray, n: int) -> Sensors:
    """The sensing model of a run of ``n`` agents: its generator ``key``, the noise standard
    deviations ``sigma`` (12,) and biases ``bias`` (12,) per state component."""
    return Sensors(on=bool(on), key=np.full(n, key, np.uint64),
                   agent=np.arange(n, dtype=np.int64), sigma=np.asarray(sigma, float),
                   bias=np.asarray(bias, float))


@jit_borrowing
def measure(sensors, c, x, out):
    """The measurements of control instant ``c`` of the true states ``x`` (N, 12) into ``out``
    (a zero bias or σ adds nothing: with both zero ``out`` equals ``x`` bit for bit)."""
    for i in range(x.shape[0]):
        for k in range(12):
            v = x[i, k]
            if sensors.bias[k] != 0.0:
                v += sensors.bias[k]
            if sensors.sigma[k] != 0.0:
                v += sensors.sigma[k] * rng.normal(sensors.key[i], c, rng.NOISE,
                                                   12 * sensors.agent[i] + k)
            out[i, k] = v
