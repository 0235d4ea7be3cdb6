"""Tests of quadswarm.wind: MIL-F-8785C Dryden turbulence plus mean wind (paper-notes §8)."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from scipy import integrate, signal
from scipy.linalg import solve_continuous_lyapunov

from quadswarm.wind import (
    DrydenTurbulence,
    _psd_cholesky,
    _state_space,
    _turbulence_frame,
    _van_loan,
    dryden_psd,
    dryden_scales,
    wind_series,
)

FT = 0.3048
# 10 ft altitude, W20 = 8 m/s, mean wind 8 m/s: L_u = L_v = 23.05 m, L_w = 3.048 m,
# sigma_u = sigma_v = 1.570 m/s, sigma_w = 0.8 m/s, correlation times 2.88 s and 0.381 s.
TURB = DrydenTurbulence(w20_mps=8.0, altitude_m=10 * FT)
MEAN_X = (8.0, 0.0, 0.0)
V = 8.0


def _lag_autocorr(x: np.ndarray, lag: int) -> float:
    """Autocorrelation at ``lag`` samples of a (n_samples, n_streams) array, pooled over streams."""
    x = x - x.mean(axis=0)
    num = np.mean(x[lag:] * x[:-lag])
    return float(num / np.mean(x * x))


# --------------------------------------------------------------------------- scales


def test_dryden_scales_hand_computed_100ft():
    # h = 100 ft: 0.177 + 0.000823*100 = 0.2593; L_u = 100/0.2593^1.2 = 505.1693 ft = 153.9756 m;
    # L_w = 100 ft = 30.48 m; sigma_w = 0.1*10 = 1 m/s; sigma_u = 1/0.2593^0.4 = 1.715849 m/s.
    length, sigma = dryden_scales(100 * FT, 10.0)
    np.testing.assert_allclose(length, [153.9756, 153.9756, 30.48], rtol=1e-6)
    np.testing.assert_allclose(sigma, [1.715849, 1.715849, 1.0], rtol=1e-6)


def test_dryden_scales_clamped_below_10ft():
    # h = 5 ft is clamped to 10 ft: 0.177 + 0.00823 = 0.18523; L_u = 10/0.18523^1.2 = 75.63911 ft
    # = 23.05480 m; L_w = 10 ft = 3.048 m; sigma_u = 0.1*W20/0.18523^0.4 = 0.8*1.962978.
    length, sigma = dryden_scales(5 * FT, 8.0)
    np.testing.assert_allclose(length, [23.05480, 23.05480, 3.048], rtol=1e-6)
    np.testing.assert_allclose(sigma, [0.8 * 1.962978, 0.8 * 1.962978, 0.8], rtol=1e-6)
    # identical to the 10 ft values, and the DrydenTurbulence method agrees
    for a, b in zip(dryden_scales(10 * FT, 8.0), TURB.scales(), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-12)
    np.testing.assert_allclose(dryden_scales(5 * FT, 8.0)[0], TURB.scales()[0], rtol=1e-12)


def test_dryden_scales_custom_min_altitude_and_upper_clamp():
    # a lower clamp of 20 ft makes 5 ft behave as 20 ft
    np.testing.assert_allclose(
        dryden_scales(5 * FT, 8.0, min_altitude_m=20 * FT)[0], dryden_scales(20 * FT, 8.0)[0]
    )
    # above 1000 ft the 1000 ft values are used: 0.177 + 0.823 = 1 so L = h = 1000 ft, sigma equal
    length, sigma = dryden_scales(2000.0, 10.0)
    np.testing.assert_allclose(length, [304.8, 304.8, 304.8], rtol=1e-12)
    np.testing.assert_allclose(sigma, [1.0, 1.0, 1.0], rtol=1e-12)


# --------------------------------------------------------------------------- analytic spectra


@pytest.mark.parametrize("component", ["u", "v", "w"])
@pytest.mark.parametrize(("sigma", "length", "airspeed"), [(1.0, 23.0, 8.0), (0.7, 3.0, 1.0)])
def test_psd_integrates_to_variance(component, sigma, length, airspeed):
    val, err = integrate.quad(
        lambda w: dryden_psd(np.array(w), sigma, length, airspeed, component),
        0.0,
        np.inf,
        epsabs=0.0,
        epsrel=1e-10,
        limit=200,
    )
    assert val == pytest.approx(sigma**2, rel=1e-6)


def test_psd_forms():
    w = np.array([0.0, 0.5, 2.0])
    tau = 10.0 / 5.0
    np.testing.assert_allclose(
        dryden_psd(w, 2.0, 10.0, 5.0, "u"), 4.0 * 2 * tau / np.pi / (1 + (tau * w) ** 2)
    )
    np.testing.assert_allclose(
        dryden_psd(w, 2.0, 10.0, 5.0, "v"),
        4.0 * tau / np.pi * (1 + 3 * (tau * w) ** 2) / (1 + (tau * w) ** 2) ** 2,
    )
    np.testing.assert_array_equal(
        dryden_psd(w, 2.0, 10.0, 5.0, "v"), dryden_psd(w, 2.0, 10.0, 5.0, "w")
    )


@pytest.mark.parametrize("component", ["u", "v"])
def test_realisation_matches_mil_filter(component):
    """The unit-noise state-space model is sqrt(pi) H(s): |C(jw - A)^-1 B|^2 / pi = PSD, and its
    stationary output variance is sigma^2."""
    sigma, length, airspeed = 1.3, 20.0, 6.0
    a, b, c = _state_space(component, sigma, length, airspeed)
    omega = np.logspace(-3, 2, 50)
    n = a.shape[0]
    resp = np.array([(c @ np.linalg.solve(1j * w * np.eye(n) - a, b))[0, 0] for w in omega])
    np.testing.assert_allclose(
        np.abs(resp) ** 2 / np.pi, dryden_psd(omega, sigma, length, airspeed, component), rtol=1e-10
    )
    p = solve_continuous_lyapunov(a, -(b @ b.T))
    assert (c @ p @ c.T)[0, 0] == pytest.approx(sigma**2, rel=1e-12)


# --------------------------------------------------------------------------- discretisation


@pytest.mark.parametrize("r", [1e-6, 1e-3, 0.1, 1.0, 7.0, 60.0, 1e4])
def test_van_loan_exact_against_closed_form(r):
    """A = [[-1, 1], [0, -1]] (tau = 1), B B^T = diag(0, 2): closed-form Phi and Q_d over a range
    of T/tau, including T >> tau where a plain Van Loan exponential overflows."""
    a, b, _ = _state_space("v", 1.0, 1.0, 1.0)
    phi, qd = _van_loan(a, b @ b.T, r)
    np.testing.assert_allclose(
        phi, math.exp(-r) * np.array([[1.0, r], [0.0, 1.0]]), rtol=1e-9, atol=1e-300
    )
    e = math.exp(-2 * r)
    i0 = -math.expm1(-2 * r) / 2
    # series for small r avoids cancellation in the closed forms of ∫u e^-2u and ∫u^2 e^-2u
    i1 = (1 - e * (1 + 2 * r)) / 4 if r > 1e-2 else r**2 / 2 - 2 * r**3 / 3 + r**4 / 2
    i2 = (1 - e * (1 + 2 * r + 2 * r**2)) / 4 if r > 1e-2 else r**3 / 3 - r**4 / 2 + 2 * r**5 / 5
    expected = 2 * np.array([[i2, i1], [i1, i0]])
    np.testing.assert_allclose(qd, expected, rtol=1e-7, atol=1e-15)
    # consistency with stationarity: P = Phi P Phi^T + Q_d
    p = solve_continuous_lyapunov(a, -(b @ b.T))
    np.testing.assert_allclose(phi @ p @ phi.T + qd, p, atol=1e-13)


def test_psd_cholesky_guards_tiny_negative_eigenvalue():
    q = np.array([[1.0, 1.0], [1.0, 1.0 - 1e-15]])  # eigenvalue ≈ -5e-16 by round-off
    assert np.linalg.eigvalsh(q).min() < 0
    low = _psd_cholesky(q)
    assert low[0, 1] == 0.0
    assert np.all(np.diag(low) >= 0)
    np.testing.assert_allclose(low @ low.T, q, atol=1e-12)
    with pytest.raises(ValueError, match="not positive semi-definite"):
        _psd_cholesky(np.array([[1.0, 0.0], [0.0, -0.5]]))


# --------------------------------------------------------------------------- statistics


@pytest.fixture(scope="module")
def long_series():
    """20 streams x 50 000 samples at 0.1 s: about 35 000 correlation times of u per component."""
    rng = np.random.default_rng(20240601)
    x = wind_series(50_000, 0.1, rng, MEAN_X, TURB, n_streams=20)
    return x - np.asarray(MEAN_X)


@pytest.mark.parametrize(("axis", "name"), [(0, "u"), (1, "v"), (2, "w")])
def test_long_run_std_within_5_percent(long_series, axis, name):
    _, sigma = TURB.scales()
    std = long_series[:, :, axis].std()
    assert std == pytest.approx(sigma[axis], rel=0.05), name


def test_no_one_over_sqrt_pi_bug(long_series):
    """Regression: driving the MIL-F-8785C gains (white noise of intensity pi) with unit noise gives
    sigma / sqrt(pi) ≈ 0.56 sigma."""
    _, sigma = TURB.scales()
    ratio = long_series.reshape(-1, 3).std(axis=0) / sigma
    assert np.all(ratio > 0.9), ratio
    assert np.all(np.abs(ratio - 1 / math.sqrt(math.pi)) > 0.3), ratio


def test_mean_of_turbulence_is_zero(long_series):
    _, sigma = TURB.scales()
    assert np.all(np.abs(long_series.reshape(-1, 3).mean(axis=0)) < 0.05 * sigma)


@pytest.mark.parametrize(("axis", "component"), [(0, "u"), (1, "v"), (2, "w")])
def test_psd_matches_analytic(axis, component):
    dt = 0.02
    rng = np.random.default_rng(7 + axis)
    x = wind_series(200_000, dt, rng, MEAN_X, TURB, n_streams=8)[:, :, axis]
    f, s = signal.welch(x, fs=1 / dt, nperseg=8192, axis=0)
    s = s.mean(axis=1)
    est = s / (2 * np.pi)  # one-sided per Hz -> one-sided per rad/s
    length, sigma = TURB.scales()
    omega = 2 * np.pi * f
    ana = dryden_psd(omega, sigma[axis], length[axis], V, component)
    band = (f >= 8 * f[1]) & (f <= 0.1 * (0.5 / dt))
    assert band.sum() > 100
    log_ratio = np.log(est[band] / ana[band])
    assert abs(np.median(log_ratio)) < math.log(1.10)
    # averaged over 8 logarithmic bands: each within 12 %
    edges = np.geomspace(f[band][0], f[band][-1] * (1 + 1e-9), 9)
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        sel = (f >= lo) & (f < hi)
        assert sel.sum() >= 3
        ratio = est[sel].mean() / ana[sel].mean()
        assert ratio == pytest.approx(1.0, rel=0.12), (component, lo, hi, ratio)


def test_second_order_form_distinguishable_from_first_order(long_series):
    """Lag-tau autocorrelation: exp(-1) for the first-order u form, exp(-1)/2 for the v/w form."""
    length, _ = TURB.scales()
    lag = round(length[0] / V / 0.1)
    tau_lag = lag * 0.1 * V / length[0]
    rho_u = _lag_autocorr(long_series[:, :, 0], lag)
    rho_v = _lag_autocorr(long_series[:, :, 1], lag)
    assert rho_u == pytest.approx(math.exp(-tau_lag), abs=0.03)
    assert rho_v == pytest.approx(math.exp(-tau_lag) * (1 - tau_lag / 2), abs=0.03)


def test_stationary_from_first_sample():
    """Many streams: the ensemble std is sigma already at k = 0 (no start-up transient)."""
    rng = np.random.default_rng(3)
    _, sigma = TURB.scales()
    x = wind_series(3, 0.05, rng, MEAN_X, TURB, n_streams=20_000) - np.asarray(MEAN_X)
    for k in range(3):
        np.testing.assert_allclose(x[k].std(axis=0), sigma, rtol=0.05)


# --------------------------------------------------------------------------- frame and API


def test_mean_wind_only_without_turbulence():
    rng = np.random.default_rng(0)
    state = rng.bit_generator.state
    x = wind_series(5, 0.1, rng, (1.0, -2.0, 0.5), None, n_streams=3)
    assert x.shape == (5, 3, 3)
    np.testing.assert_array_equal(x, np.broadcast_to([1.0, -2.0, 0.5], (5, 3, 3)))
    assert rng.bit_generator.state == state  # nothing drawn
    np.testing.assert_array_equal(wind_series(4, 0.1, rng), np.zeros((4, 1, 3)))


def test_zero_w20_gives_mean_wind():
    rng = np.random.default_rng(0)
    x = wind_series(100, 0.1, rng, (3.0, 0.0, 0.0), DrydenTurbulence(0.0, 5.0))
    np.testing.assert_array_equal(x, np.broadcast_to([3.0, 0.0, 0.0], (100, 1, 3)))


def test_frame_directions():
    r = _turbulence_frame(np.array([8.0, 0.0, 0.0]))
    np.testing.assert_allclose(r, np.eye(3))
    r = _turbulence_frame(np.array([0.0, 8.0, 1.0]))  # u along +y, v 90° left = -x
    np.testing.assert_allclose(r[:, 0], [0, 1, 0], atol=1e-15)
    np.testing.assert_allclose(r[:, 1], [-1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(r[:, 2], [0, 0, 1])
    np.testing.assert_allclose(_turbulence_frame(np.array([0.0, 0.0, 2.0])), np.eye(3))
    r = _turbulence_frame(np.array([3.0, 4.0, 0.0]))
    np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-15)
    np.testing.assert_allclose(np.cross(r[:, 0], r[:, 1]), r[:, 2], atol=1e-15)


def _check_u_along(
    x: np.ndarray, e_u: np.ndarray, e_v: np.ndarray, dt: float, airspeed: float
) -> None:
    length, sigma = TURB.scales()
    lag = round(length[0] / airspeed / dt)
    tau_lag = lag * dt * airspeed / length[0]
    pu, pv = x @ e_u, x @ e_v
    assert pu.std() == pytest.approx(sigma[0], rel=0.05)
    assert pv.std() == pytest.approx(sigma[1], rel=0.05)
    assert _lag_autocorr(pu, lag) == pytest.approx(math.exp(-tau_lag), abs=0.03)
    assert _lag_autocorr(pv, lag) == pytest.approx(math.exp(-tau_lag) * (1 - tau_lag / 2), abs=0.03)
    assert abs(np.mean(pu * pv)) < 0.03 * sigma[0] * sigma[1]


def test_rotation_mean_wind_along_y():
    """u (first-order form) must follow the mean wind: along y, var(y) = σu², var(x) = σv² and the
    lag autocorrelations identify which is which (σu = σv at low altitude)."""
    rng = np.random.default_rng(11)
    mean = np.array([0.0, 8.0, 0.0])
    x = wind_series(40_000, 0.36, rng, mean, TURB, n_streams=20) - mean
    _check_u_along(x[:, :, :2], np.array([0.0, 1.0]), np.array([-1.0, 0.0]), 0.36, V)
    _, sigma = TURB.scales()
    assert x[:, :, 2].std() == pytest.approx(sigma[2], rel=0.05)


def test_rotation_diagonal_and_zero_horizontal_wind():
    rng = np.random.default_rng(12)
    mean = np.array([-4.8, 6.4, 0.0])  # |mean| = 8
    x = wind_series(40_000, 0.36, rng, mean, TURB, n_streams=20) - mean
    e_u = np.array([-0.6, 0.8])
    _check_u_along(x[:, :, :2], e_u, np.array([-0.8, -0.6]), 0.36, V)
    # no horizontal mean wind: u along world x (airspeed given explicitly)
    turb = DrydenTurbulence(8.0, 10 * FT, airspeed_mps=V)
    mean = np.array([0.0, 0.0, 1.5])
    x = wind_series(40_000, 0.36, rng, mean, turb, n_streams=20) - mean
    _check_u_along(x[:, :, :2], np.array([1.0, 0.0]), np.array([0.0, 1.0]), 0.36, V)


def test_default_and_explicit_airspeed():
    assert TURB.resolved_airspeed() == 1.0
    assert TURB.resolved_airspeed((3.0, 0.0, 4.0)) == 5.0
    assert TURB.resolved_airspeed((0.3, 0.2, 0.0)) == 1.0
    assert DrydenTurbulence(8.0, 3.0, airspeed_floor_mps=2.0).resolved_airspeed() == 2.0
    assert DrydenTurbulence(8.0, 3.0, airspeed_mps=0.5).resolved_airspeed((9.0, 0, 0)) == 0.5


def test_hover_floor_gives_finite_series():
    rng = np.random.default_rng(1)
    x = wind_series(1000, 0.01, rng, (0.0, 0.0, 0.0), TURB)
    assert np.all(np.isfinite(x))
    assert x.std() > 0


def test_same_seed_identical_and_different_seed_differs():
    a = wind_series(500, 0.05, np.random.default_rng(42), MEAN_X, TURB, n_streams=3)
    b = wind_series(500, 0.05, np.random.default_rng(42), MEAN_X, TURB, n_streams=3)
    c = wind_series(500, 0.05, np.random.default_rng(43), MEAN_X, TURB, n_streams=3)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


def test_filter_discretization_kept_for_the_process_and_read_only():
    """The Dryden filter's discretization is computed once per parameter set: a series made
    from the kept matrices is the series made from freshly computed ones, bit for bit, and
    the kept matrices cannot be changed by whoever holds them."""
    from quadswarm.wind import _second_order_discretization

    def series():
        return wind_series(400, 0.05, np.random.default_rng(7), MEAN_X, TURB, n_streams=2)

    _second_order_discretization.cache_clear()
    fresh = series()
    hits = _second_order_discretization.cache_info().hits
    kept = series()
    assert _second_order_discretization.cache_info().hits == hits + 2  # the v and w filters
    np.testing.assert_array_equal(kept, fresh)
    phi = _second_order_discretization(1.0, 20.0, 8.0, 0.05)[0]
    with pytest.raises(ValueError, match="read-only"):
        phi[0, 0] = 0.0


def test_streams_and_components_uncorrelated():
    rng = np.random.default_rng(5)
    x = wind_series(100_000, 1.0, rng, MEAN_X, TURB, n_streams=3)
    for axis in range(3):
        c = np.corrcoef(x[:, :, axis].T)
        off = c[~np.eye(3, dtype=bool)]
        assert np.all(np.abs(off) < 0.03), (axis, off)
        assert np.all(x[:, :, axis].std(axis=0) > 0)  # streams are not degenerate
    for s in range(3):
        c = np.corrcoef(x[:, s, :].T)
        assert np.all(np.abs(c[~np.eye(3, dtype=bool)]) < 0.03)


def test_shapes_and_single_sample():
    rng = np.random.default_rng(0)
    assert wind_series(7, 0.1, rng, MEAN_X, TURB).shape == (7, 1, 3)
    assert wind_series(1, 0.1, rng, MEAN_X, TURB, n_streams=4).shape == (1, 4, 3)
    x = wind_series(10, 100.0, rng, MEAN_X, TURB, n_streams=2)  # dt >> L/V is fine
    assert np.all(np.isfinite(x))


def test_fast_enough():
    rng = np.random.default_rng(0)
    wind_series(10, 0.01, rng, MEAN_X, TURB)  # warm-up
    t0 = time.perf_counter()
    x = wind_series(100_000, 0.01, rng, MEAN_X, TURB)
    elapsed = time.perf_counter() - t0
    assert x.shape == (100_000, 1, 3)
    assert elapsed < 1.0


# --------------------------------------------------------------------------- bad inputs


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"w20_mps": 8.0, "altitude_m": 0.0}, "altitude_m must be > 0"),
        ({"w20_mps": 8.0, "altitude_m": -3.0}, "altitude_m must be > 0"),
        ({"w20_mps": -1.0, "altitude_m": 5.0}, "w20_mps must be >= 0"),
        ({"w20_mps": 8.0, "altitude_m": 5.0, "airspeed_mps": 0.0}, "airspeed_mps must be > 0"),
        ({"w20_mps": 8.0, "altitude_m": 5.0, "airspeed_mps": -2.0}, "airspeed_mps must be > 0"),
        (
            {"w20_mps": 8.0, "altitude_m": 5.0, "airspeed_floor_mps": 0.0},
            "airspeed_floor_mps must be > 0",
        ),
        ({"w20_mps": 8.0, "altitude_m": 5.0, "min_altitude_m": 0.0}, "min_altitude_m"),
        ({"w20_mps": 8.0, "altitude_m": 5.0, "min_altitude_m": 400.0}, "min_altitude_m"),
        ({"w20_mps": float("nan"), "altitude_m": 5.0}, "w20_mps must be finite"),
        ({"w20_mps": 8.0, "altitude_m": float("inf")}, "altitude_m must be finite"),
    ],
)
def test_bad_turbulence_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        DrydenTurbulence(**kwargs)


def test_bad_function_arguments():
    with pytest.raises(ValueError, match="altitude_m must be > 0"):
        dryden_scales(0.0, 5.0)
    with pytest.raises(ValueError, match="w20_mps must be >= 0"):
        dryden_scales(5.0, -0.1)
    with pytest.raises(ValueError, match="component"):
        dryden_psd(np.ones(3), 1.0, 10.0, 5.0, "x")
    with pytest.raises(ValueError, match="airspeed_mps must be > 0"):
        dryden_psd(np.ones(3), 1.0, 10.0, 0.0, "u")
    with pytest.raises(ValueError, match="length_m must be > 0"):
        dryden_psd(np.ones(3), 1.0, -1.0, 5.0, "u")
    with pytest.raises(ValueError, match="sigma_mps must be >= 0"):
        dryden_psd(np.ones(3), -1.0, 1.0, 5.0, "v")
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="n_samples must be a whole number >= 1"):
        wind_series(0, 0.1, rng)
    with pytest.raises(ValueError, match="n_samples must be a whole number"):
        wind_series(10.5, 0.1, rng)
    with pytest.raises(ValueError, match="dt_s must be > 0"):
        wind_series(10, 0.0, rng)
    with pytest.raises(ValueError, match="n_streams must be a whole number >= 1"):
        wind_series(10, 0.1, rng, n_streams=0)
    with pytest.raises(ValueError, match=r"mean_wind_mps must have shape \(3,\)"):
        wind_series(10, 0.1, rng, mean_wind_mps=(1.0, 2.0))
    with pytest.raises(ValueError, match="mean_wind_mps must be finite"):
        wind_series(10, 0.1, rng, mean_wind_mps=(1.0, np.nan, 0.0))
    with pytest.raises(TypeError, match="numpy.random.Generator"):
        wind_series(10, 0.1, np.random.RandomState(0), turbulence=TURB)
