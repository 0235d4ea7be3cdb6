"""Mean wind plus MIL-F-8785C Dryden turbulence, as an exogenous wind time series.

Scenario 2 of the paper (Ccari et al. 2024) flies the formation through Dryden turbulence on top of
a mean wind; the wind ``W`` acts on each quadcopter through quadratic drag elsewhere. This module
only produces wind *velocity* time series, in SI units (m, m/s, s) in the world frame (x, y, z;
z up).

Model (MIL-F-8785C, Dryden form, low-altitude model; paper-notes §8)
--------------------------------------------------------------------
With ``h`` the altitude in feet, clamped into the validity range 10 ft ≤ h ≤ 1000 ft, and ``W20``
the wind speed at 20 ft (6 m):

* scale lengths ``L_w = h``, ``L_u = L_v = h / (0.177 + 0.000823 h)^1.2`` (ft, converted to m);
* intensities ``σ_w = 0.1 W20``, ``σ_u = σ_v = σ_w / (0.177 + 0.000823 h)^0.4``;
* forming filters, ``V`` the airspeed, driven by white noise of intensity π::

      H_u(s) = σ_u sqrt(2 L_u / (π V)) / (1 + (L_u/V) s)
      H_v(s) = σ_v sqrt(L_v / (π V)) (1 + sqrt(3) (L_v/V) s) / (1 + (L_v/V) s)^2
      H_w(s) = σ_w sqrt(L_w / (π V)) (1 + sqrt(3) (L_w/V) s) / (1 + (L_w/V) s)^2

  i.e. one-sided spectra ``Φ(ω) = |H(jω)|²`` in (m/s)²/(rad/s), ``∫_0^∞ Φ dω = σ²``.

The filters are realised here with *unit*-intensity noise and gains multiplied by ``sqrt(π)``
(driving the MIL gains with unit noise would give ``σ/sqrt(π) ≈ 0.56 σ``), and discretised exactly
at the sample period: ``u`` is an Ornstein-Uhlenbeck process, ``v`` and ``w`` a two-state
state-space model (transition ``expm(A T)``, noise covariance by Van Loan's method). Every filter
starts in its stationary distribution, so the series has no start-up transient.

Frame: Dryden ``u`` is along the horizontal mean-wind direction, ``v`` horizontal and 90° to the
left of it (z up), ``w`` vertical (z up). With no horizontal mean wind, ``u`` is along world x.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.linalg import expm, solve_continuous_lyapunov
from scipy.signal import lfilter

from .errors import whole_number

__all__ = [
    "DrydenTurbulence",
    "dryden_psd",
    "dryden_scales",
    "wind_series",
]

FT_TO_M = 0.3048
"""Metres per international foot."""

LOW_ALTITUDE_MAX_FT = 1000.0
"""Upper end of the MIL-F-8785C low-altitude model, ft."""

LOW_ALTITUDE_MIN_FT = 10.0
"""Lower end of the MIL-F-8785C low-altitude model (default clamp), ft."""

HORIZONTAL_WIND_EPS_MPS = 1e-9
"""Horizontal mean wind below this speed [m/s] has no direction: Dryden ``u`` is along world x."""

_SQRT3 = math.sqrt(3.0)


def _finite(name: str, value: float) -> float:
    """Return ``value`` as float, or raise ValueError naming it when it is not a finite number."""
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a real number (got {value!r})") from exc
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite (got {v!r})")
    return v


def _check_altitude(altitude_m: float, min_altitude_m: float) -> tuple[float, float]:
    h = _finite("altitude_m", altitude_m)
    if h <= 0.0:
        raise ValueError(
            f"altitude_m must be > 0 m (got {h!r}): the Dryden low-altitude scale lengths "
            "L_w = h and L_u = L_v = h/(0.177 + 0.000823 h)^1.2 vanish or are undefined for h <= 0"
        )
    h_min = _finite("min_altitude_m", min_altitude_m)
    h_max = LOW_ALTITUDE_MAX_FT * FT_TO_M
    if not 0.0 < h_min <= h_max:
        raise ValueError(
            f"min_altitude_m must be in (0, {h_max:g}] m (got {h_min!r}): it is the lower clamp of "
            "the MIL-F-8785C low-altitude model, valid up to 1000 ft"
        )
    return h, h_min


def _check_w20(w20_mps: float) -> float:
    w20 = _finite("w20_mps", w20_mps)
    if w20 < 0.0:
        raise ValueError(
            f"w20_mps must be >= 0 m/s (got {w20!r}): it is a wind *speed* at 20 ft (6 m), "
            "and sigma_w = 0.1 * W20 is a standard deviation"
        )
    return w20


def _check_airspeed(name: str, airspeed_mps: float) -> float:
    v = _finite(name, airspeed_mps)
    if v <= 0.0:
        raise ValueError(
            f"{name} must be > 0 m/s (got {v!r}): the Dryden filters scale time by L/V and "
            "their gains by sqrt(L/V), which are undefined for V <= 0"
        )
    return v


@dataclass(frozen=True)
class DrydenTurbulence:
    """Parameters of MIL-F-8785C Dryden turbulence (low-altitude model; paper-notes §8).

    Parameters
    ----------
    w20_mps : float
        Wind speed at 20 ft (6 m) above ground, ``W20`` [m/s], ``>= 0``. Sets the intensities
        ``σ_w = 0.1 W20`` and ``σ_u = σ_v = σ_w / (0.177 + 0.000823 h)^0.4`` (h in ft).
    altitude_m : float
        Altitude used for the scale lengths and intensities [m], ``> 0``. It is clamped into
        ``[min_altitude_m, 1000 ft = 304.8 m]``, the validity range of the low-altitude formulas.
    airspeed_mps : float or None, optional
        Airspeed ``V`` [m/s] of the vehicles relative to the air mass, ``> 0``, used as given.
        ``None`` (default): ``max(|mean wind|, airspeed_floor_mps)`` where ``|mean wind|`` is the
        Euclidean norm of the mean wind passed to :func:`wind_series` (a hovering vehicle's
        airspeed is the mean wind speed).
    airspeed_floor_mps : float, optional
        Floor on the default airspeed [m/s], ``> 0``, default 1.0, so that ``V -> 0`` at hover in
        calm air does not blow up ``sqrt(L/V)`` or the correlation time ``L/V``. Not applied to an
        explicit ``airspeed_mps``.
    min_altitude_m : float, optional
        Lower clamp of the altitude [m], default 3.048 m = 10 ft (the lower validity limit of the
        MIL-F-8785C low-altitude model); must be in ``(0, 304.8]`` m.

    Raises
    ------
    ValueError
        If ``altitude_m <= 0``, ``w20_mps < 0``, ``airspeed_mps <= 0``,
        ``airspeed_floor_mps <= 0``, ``min_altitude_m`` outside ``(0, 304.8]`` m, or any value is
        not finite.
    """

    w20_mps: float
    altitude_m: float
    airspeed_mps: float | None = None
    airspeed_floor_mps: float = 1.0
    min_altitude_m: float = 3.048

    def __post_init__(self) -> None:
        _check_w20(self.w20_mps)
        _check_altitude(self.altitude_m, self.min_altitude_m)
        if self.airspeed_mps is not None:
            _check_airspeed("airspeed_mps", self.airspeed_mps)
        _check_airspeed("airspeed_floor_mps", self.airspeed_floor_mps)

    def scales(self) -> tuple[np.ndarray, np.ndarray]:
        """Scale lengths and intensities, see :func:`dryden_scales`.

        Returns
        -------
        length_m : (3,) ndarray
            ``(L_u, L_v, L_w)`` [m].
        sigma_mps : (3,) ndarray
            ``(σ_u, σ_v, σ_w)`` [m/s].
        """
        return dryden_scales(self.altitude_m, self.w20_mps, self.min_altitude_m)

    def resolved_airspeed(
        self, mean_wind_mps: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0)
    ) -> float:
        """Airspeed ``V`` [m/s] used by the forming filters.

        Parameters
        ----------
        mean_wind_mps : (3,) array_like, optional
            Mean wind in the world frame [m/s].

        Returns
        -------
        float
            ``airspeed_mps`` if given, else ``max(|mean_wind_mps|, airspeed_floor_mps)``.
        """
        if self.airspeed_mps is not None:
            return float(self.airspeed_mps)
        speed = float(np.linalg.norm(_check_mean_wind(mean_wind_mps)))
        return max(speed, float(self.airspeed_floor_mps))


def dryden_scales(
    altitude_m: float, w20_mps: float, min_altitude_m: float = 3.048
) -> tuple[np.ndarray, np.ndarray]:
    """Dryden scale lengths and intensities at low altitude (MIL-F-8785C; paper-notes §8).

    With ``h`` the altitude in feet, clamped into ``[min_altitude_m, 1000 ft]`` (the low-altitude
    formulas are valid for 10 ft ≤ h ≤ 1000 ft; above 1000 ft this returns the 1000 ft values)::

        L_w = h,  L_u = L_v = h / (0.177 + 0.000823 h)^1.2          [ft]
        σ_w = 0.1 W20,  σ_u = σ_v = σ_w / (0.177 + 0.000823 h)^0.4

    Parameters
    ----------
    altitude_m : float
        Altitude above ground [m], ``> 0``.
    w20_mps : float
        Wind speed at 20 ft (6 m) [m/s], ``>= 0``.
    min_altitude_m : float, optional
        Lower clamp of the altitude [m], default 3.048 m = 10 ft; must be in ``(0, 304.8]`` m.

    Returns
    -------
    length_m : (3,) ndarray
        Scale lengths ``(L_u, L_v, L_w)`` [m].
    sigma_mps : (3,) ndarray
        Turbulence intensities (standard deviations) ``(σ_u, σ_v, σ_w)`` [m/s].

    Raises
    ------
    ValueError
        If ``altitude_m <= 0``, ``w20_mps < 0``, ``min_altitude_m`` is outside ``(0, 304.8]`` m,
        or a value is not finite.
    """
    h_m, h_min_m = _check_altitude(altitude_m, min_altitude_m)
    w20 = _check_w20(w20_mps)
    h_ft = min(max(h_m / FT_TO_M, h_min_m / FT_TO_M), LOW_ALTITUDE_MAX_FT)
    denom = 0.177 + 0.000823 * h_ft
    l_uv_m = h_ft / denom**1.2 * FT_TO_M
    l_w_m = h_ft * FT_TO_M
    sigma_w = 0.1 * w20
    sigma_uv = sigma_w / denom**0.4
    return (np.array([l_uv_m, l_uv_m, l_w_m]), np.array([sigma_uv, sigma_uv, sigma_w]))


def _check_component(component: str) -> str:
    if component not in ("u", "v", "w"):
        raise ValueError(f"component must be 'u', 'v' or 'w' (got {component!r})")
    return component


def dryden_psd(
    omega_rad_s: np.ndarray, sigma_mps: float, length_m: float, airspeed_mps: float, component: str
) -> np.ndarray:
    """One-sided Dryden power spectral density (MIL-F-8785C; paper-notes §8).

    ``Φ(ω) = |H(jω)|²`` of the forming filter (gains for noise of intensity π), normalised so
    that ``∫_0^∞ Φ(ω) dω = σ²``::

        Φ_u(ω) = σ² (2L/(πV)) / (1 + (Lω/V)²)                        (component 'u')
        Φ_v(ω) = σ² (L/(πV)) (1 + 3 (Lω/V)²) / (1 + (Lω/V)²)²        (components 'v', 'w')

    Parameters
    ----------
    omega_rad_s : array_like
        Angular frequencies ω [rad/s] (the spectrum is one-sided: meaningful for ω ≥ 0; the
        formulas are even in ω).
    sigma_mps : float
        Intensity σ [m/s], ``>= 0``.
    length_m : float
        Scale length L [m], ``> 0``.
    airspeed_mps : float
        Airspeed V [m/s], ``> 0``.
    component : {'u', 'v', 'w'}
        ``'u'``: first-order (longitudinal) form; ``'v'``, ``'w'``: second-order form.

    Returns
    -------
    ndarray
        Φ(ω) [(m/s)²/(rad/s)], same shape as ``omega_rad_s``.

    Raises
    ------
    ValueError
        For an unknown component, ``sigma_mps < 0``, ``length_m <= 0`` or ``airspeed_mps <= 0``.
    """
    _check_component(component)
    sigma = _finite("sigma_mps", sigma_mps)
    if sigma < 0.0:
        raise ValueError(f"sigma_mps must be >= 0 m/s (got {sigma!r}): it is a standard deviation")
    length = _finite("length_m", length_m)
    if length <= 0.0:
        raise ValueError(f"length_m must be > 0 m (got {length!r}): it is a scale length")
    v = _check_airspeed("airspeed_mps", airspeed_mps)
    tau = length / v
    x2 = (tau * np.asarray(omega_rad_s, dtype=float)) ** 2
    if component == "u":
        return sigma**2 * (2.0 * tau / np.pi) / (1.0 + x2)
    return sigma**2 * (tau / np.pi) * (1.0 + 3.0 * x2) / (1.0 + x2) ** 2


def _state_space(
    component: str, sigma_mps: float, length_m: float, airspeed_mps: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Continuous state-space realisation ``(A, B, C)`` of a Dryden forming filter.

    The realisation is driven by *unit*-intensity white noise (``E η(t)η(s) = δ(t - s)``), so its
    transfer function is ``sqrt(π) H(s)`` with ``H`` the MIL-F-8785C filter (paper-notes §8) and
    its stationary output variance is σ². With ``τ = L/V``:

    * ``'u'``: ``A = -1/τ``, ``B = σ sqrt(2/τ)``, ``C = 1`` (Ornstein-Uhlenbeck),
      ``C (s - A)^-1 B = σ sqrt(2τ) / (1 + τ s)``;
    * ``'v'``, ``'w'``: two cascaded first-order lags with unit-variance states,
      ``A = (1/τ) [[-1, 1], [0, -1]]``, ``B = [0, sqrt(2/τ)]ᵀ``,
      ``C = (σ/sqrt(2)) [1 - sqrt(3), sqrt(3)]``, giving
      ``C (sI - A)^-1 B = σ sqrt(τ) (1 + sqrt(3) τ s) / (1 + τ s)²``.
    """
    _check_component(component)
    tau = length_m / airspeed_mps
    if component == "u":
        return (
            np.array([[-1.0 / tau]]),
            np.array([[sigma_mps * math.sqrt(2.0 / tau)]]),
            np.array([[1.0]]),
        )
    a = np.array([[-1.0, 1.0], [0.0, -1.0]]) / tau
    b = np.array([[0.0], [math.sqrt(2.0 / tau)]])
    c = (sigma_mps / math.sqrt(2.0)) * np.array([[1.0 - _SQRT3, _SQRT3]])
    return a, b, c


def _van_loan(a: np.ndarray, bbt: np.ndarray, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretisation of ``dx = A x dt + B dη`` over ``T = dt_s``.

    Returns ``Φ = expm(A T)`` and ``Q_d = ∫_0^T expm(A s) B Bᵀ expm(Aᵀ s) ds``, computed by Van
    Loan's method (C. F. Van Loan, "Computing integrals involving the matrix exponential",
    IEEE Trans. Autom. Control 23(3), 1978) from the exponential of ``[[-A, BBᵀ], [0, Aᵀ]] h``.

    That block exponential contains ``expm(-A h)``, which overflows or loses all precision when
    ``‖A‖ h`` is large (sample period much longer than the correlation time), so the method is
    applied on a sub-step ``h = T / 2^m`` with ``‖A‖₁ h ≤ 1`` and the result doubled ``m`` times
    with ``Φ(2h) = Φ(h)²``, ``Q_d(2h) = Φ(h) Q_d(h) Φ(h)ᵀ + Q_d(h)`` (exact identities).
    """
    n = a.shape[0]
    scale = float(np.linalg.norm(a, 1)) * dt_s
    n_doublings = max(0, math.ceil(math.log2(scale))) if scale > 1.0 else 0
    h = dt_s / 2.0**n_doublings
    m = np.zeros((2 * n, 2 * n))
    m[:n, :n] = -a
    m[:n, n:] = bbt
    m[n:, n:] = a.T
    f = expm(m * h)
    phi = f[n:, n:].T
    qd = phi @ f[:n, n:]
    qd = 0.5 * (qd + qd.T)
    for _ in range(n_doublings):
        qd = phi @ qd @ phi.T + qd
        qd = 0.5 * (qd + qd.T)
        phi = phi @ phi
    return phi, qd


def _psd_cholesky(q: np.ndarray) -> np.ndarray:
    """Lower-triangular ``L`` with ``L Lᵀ = Q`` for a symmetric positive semi-definite ``Q``.

    Round-off (e.g. in Van Loan's ``Q_d`` for ``T << τ``) can leave tiny negative eigenvalues;
    they are clipped to zero before factorising. The factor is obtained from a QR decomposition of
    ``(U sqrt(Λ))ᵀ`` so that it exists even when ``Q`` is singular.
    """
    q = 0.5 * (q + q.T)
    try:
        return np.linalg.cholesky(q)
    except np.linalg.LinAlgError:
        pass
    lam, u = np.linalg.eigh(q)
    scale = max(float(np.max(np.abs(lam))), np.finfo(float).tiny)
    if float(np.min(lam)) < -1e-8 * scale:
        raise ValueError(f"covariance matrix is not positive semi-definite (eigenvalues {lam})")
    root = u * np.sqrt(np.clip(lam, 0.0, None))
    r = np.linalg.qr(root.T, mode="r")
    low = r.T
    return low * np.where(np.diag(low) < 0.0, -1.0, 1.0)  # positive diagonal, like Cholesky


def _ou_series(
    n_samples: int, n_streams: int, dt_s: float, sigma: float, tau: float, rng: np.random.Generator
) -> np.ndarray:
    """Stationary Ornstein-Uhlenbeck process, exact discretisation, shape (n_streams, n_samples).

    ``x_0 ~ N(0, σ²)``, ``x_k = e^(-T/τ) x_(k-1) + σ sqrt(1 - e^(-2T/τ)) n_k``, ``n_k ~ N(0, 1)``.
    """
    phi = math.exp(-dt_s / tau)
    drive = rng.standard_normal((n_streams, n_samples))
    drive[:, 0] *= sigma  # stationary initial state
    drive[:, 1:] *= sigma * math.sqrt(-math.expm1(-2.0 * dt_s / tau))
    return lfilter([1.0], [1.0, -phi], drive, axis=-1)


@lru_cache(maxsize=64)
def _second_order_discretization(
    sigma: float, length_m: float, airspeed_mps: float, dt_s: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(Φ, L_d, L_p, C)`` of :func:`_second_order_series`: the transition matrix over
    ``dt_s``, the factors of the discrete drive's and of the stationary covariance, and the
    output matrix. Kept for the process (read-only arrays): the runs of a Monte Carlo batch
    share their turbulence parameters, and these matrix exponentials and factorizations were
    among the largest items of a batch's work outside its loop."""
    a, b, c = _state_space("v", sigma, length_m, airspeed_mps)
    phi, qd = _van_loan(a, b @ b.T, dt_s)
    if abs(phi[1, 0]) > 1e-12 * float(np.max(np.abs(phi))):  # pragma: no cover - invariant
        raise RuntimeError("internal error: expected an upper-triangular transition matrix")
    l_d = _psd_cholesky(qd)
    l_p = _psd_cholesky(solve_continuous_lyapunov(a, -(b @ b.T)))
    for m in (phi, l_d, l_p, c):
        m.flags.writeable = False
    return phi, l_d, l_p, c


def _second_order_series(
    n_samples: int,
    n_streams: int,
    dt_s: float,
    sigma: float,
    length_m: float,
    airspeed_mps: float,
    rng: np.random.Generator,
) -> np.ndarray:
    """Stationary Dryden v/w process, exact discretisation, shape (n_streams, n_samples).

    State recursion ``x_k = Φ x_(k-1) + L_d n_k`` (``Φ = expm(A T)``, ``L_d L_dᵀ = Q_d`` from Van
    Loan), ``x_0 ~ N(0, P)`` with ``A P + P Aᵀ + B Bᵀ = 0``, output ``y = C x``. ``A`` of
    :func:`_state_space` is upper triangular, so ``Φ`` is too and the recursion is two cascaded
    first-order filters, each run with :func:`scipy.signal.lfilter`.
    """
    phi, l_d, l_p, c = _second_order_discretization(sigma, length_m, airspeed_mps, dt_s)
    n0 = rng.standard_normal((2, n_streams))
    x0 = l_p @ n0  # (2, n_streams) stationary initial state
    # Innovations n_k ~ N(0, I_2) for k >= 1 (column 0 is overwritten by the initial state).
    d1 = rng.standard_normal((n_streams, n_samples))
    d2 = rng.standard_normal((n_streams, n_samples))
    d2 *= l_d[1, 1]
    d2 += l_d[1, 0] * d1  # second row of L_d n_k
    d1 *= l_d[0, 0]  # first row of L_d n_k (L_d is lower triangular)

    # x2_k = Φ22 x2_(k-1) + (L_d n_k)_2
    d2[:, 0] = x0[1]
    x2 = lfilter([1.0], [1.0, -phi[1, 1]], d2, axis=-1)
    del d2
    # x1_k = Φ11 x1_(k-1) + Φ12 x2_(k-1) + (L_d n_k)_1   (Φ21 = 0)
    d1[:, 0] = x0[0]
    d1[:, 1:] += phi[0, 1] * x2[:, :-1]
    x1 = lfilter([1.0], [1.0, -phi[0, 0]], d1, axis=-1)
    del d1
    x1 *= c[0, 0]
    x1 += c[0, 1] * x2
    return x1


def _check_mean_wind(mean_wind_mps: Sequence[float] | np.ndarray) -> np.ndarray:
    mean = np.asarray(mean_wind_mps, dtype=float)
    if mean.shape != (3,):
        raise ValueError(
            f"mean_wind_mps must have shape (3,) (world x, y, z in m/s), got shape {mean.shape}"
        )
    if not np.all(np.isfinite(mean)):
        raise ValueError(f"mean_wind_mps must be finite (got {mean})")
    return mean


def _turbulence_frame(mean_wind_mps: np.ndarray) -> np.ndarray:
    """Rotation from the Dryden (u, v, w) axes to the world frame; columns are ``e_u, e_v, e_w``.

    ``e_u`` is the horizontal mean-wind direction (world x if the horizontal mean wind is below
    :data:`HORIZONTAL_WIND_EPS_MPS`), ``e_v = e_z × e_u`` (horizontal, 90° to the left) and
    ``e_w = e_z``.
    """
    horizontal = math.hypot(float(mean_wind_mps[0]), float(mean_wind_mps[1]))
    if horizontal > HORIZONTAL_WIND_EPS_MPS:
        cu, su = float(mean_wind_mps[0]) / horizontal, float(mean_wind_mps[1]) / horizontal
    else:
        cu, su = 1.0, 0.0
    return np.array([[cu, -su, 0.0], [su, cu, 0.0], [0.0, 0.0, 1.0]])


def wind_series(
    n_samples: int,
    dt_s: float,
    rng: np.random.Generator,
    mean_wind_mps: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
    turbulence: DrydenTurbulence | None = None,
    n_streams: int = 1,
) -> np.ndarray:
    """Total wind (mean + Dryden turbulence) in the world frame (MIL-F-8785C; paper-notes §8).

    Samples are at the instants ``t_k = k dt_s``, ``k = 0 .. n_samples - 1``. Each Dryden
    component is its forming filter discretised exactly at ``dt_s`` (no approximation in ``dt_s``)
    and started in its stationary distribution. The components are mutually independent; ``u``
    lies along the horizontal mean wind, ``v`` horizontal 90° to its left and ``w`` along world z
    (z up); with zero horizontal mean wind ``u`` is along world x.

    Parameters
    ----------
    n_samples : int
        Number of samples, ``>= 1``.
    dt_s : float
        Sample period T [s], ``> 0``.
    rng : numpy.random.Generator
        Source of all randomness (no global random state is used). For the same generator state
        and arguments the series is identical. Draw order: u, then v, then w.
    mean_wind_mps : (3,) array_like, optional
        Mean wind in the world frame [m/s], default zero.
    turbulence : DrydenTurbulence or None, optional
        Turbulence parameters; ``None`` (default) returns the mean wind only and draws nothing.
    n_streams : int, optional
        Number of independent turbulence realisations (e.g. one per agent), ``>= 1``. With
        ``n_streams = 1`` one realisation is shared by all agents.

    Returns
    -------
    ndarray, shape (n_samples, n_streams, 3)
        Wind velocity [m/s], world axes x, y, z.

    Raises
    ------
    ValueError
        For ``n_samples < 1``, ``n_streams < 1``, ``dt_s <= 0``, a mean wind that is not three
        finite numbers, or an invalid resolved airspeed.
    TypeError
        If ``rng`` is not a :class:`numpy.random.Generator`.

    Notes
    -----
    Speed: the time recursions are :func:`scipy.signal.lfilter` calls vectorised over streams
    (the v/w state model is a cascade of two first-order filters), so the cost is dominated by
    drawing five normal numbers per sample and stream.
    """
    n_samples = whole_number(n_samples, "n_samples")
    n_streams = whole_number(n_streams, "n_streams")
    dt = _finite("dt_s", dt_s)
    if dt <= 0.0:
        raise ValueError(f"dt_s must be > 0 s (got {dt!r}): it is the sample period")
    if not isinstance(rng, np.random.Generator):
        raise TypeError(
            f"rng must be a numpy.random.Generator (got {type(rng).__name__}); "
            "use numpy.random.default_rng(seed)"
        )
    mean = _check_mean_wind(mean_wind_mps)
    n_samples, n_streams = int(n_samples), int(n_streams)

    out = np.empty((n_samples, n_streams, 3))
    out[...] = mean
    if turbulence is None:
        return out

    airspeed = _check_airspeed("airspeed (resolved)", turbulence.resolved_airspeed(mean))
    length, sigma = turbulence.scales()
    frame = _turbulence_frame(mean)

    u = _ou_series(n_samples, n_streams, dt, float(sigma[0]), float(length[0]) / airspeed, rng)
    out[:, :, 0] += frame[0, 0] * u.T
    out[:, :, 1] += frame[1, 0] * u.T
    del u
    v = _second_order_series(
        n_samples, n_streams, dt, float(sigma[1]), float(length[1]), airspeed, rng
    )
    out[:, :, 0] += frame[0, 1] * v.T
    out[:, :, 1] += frame[1, 1] * v.T
    del v
    w = _second_order_series(
        n_samples, n_streams, dt, float(sigma[2]), float(length[2]), airspeed, rng
    )
    out[:, :, 2] += w.T
    return out
