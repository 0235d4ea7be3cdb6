"""Trajectories (eqs 63, 65), gusts (eq 62), wind drag (eq 64), sliding-mode blocks."""

import math

import numpy as np
import pytest

from quadswarm.disturbances import gust_at, paper_gusts, quadratic_drag, wind_at
from quadswarm.smc import adaptive_gain_rates, reaching_law, saturation, sig
from quadswarm.trajectory import SumOfSines, circle, figure_eight


@pytest.mark.parametrize("traj", [circle(), figure_eight(),
                                  SumOfSines.from_axes([{"offset": 1, "rate": 0.3,
                                                         "terms": [(1, 2, 0.1), (0.5, 3, 1)]},
                                                        {}, {"terms": [(2, 0.5, 0)]}])])
def test_analytic_derivatives_match_finite_differences(traj):
    h = 1e-5
    for t in (0.0, 1.3, 17.0):
        p_m, p_0, p_p = (traj.evaluate(t + k * h) for k in (-1, 0, 1))
        np.testing.assert_allclose(p_0[1], (p_p[0] - p_m[0]) / (2 * h), atol=1e-6)
        np.testing.assert_allclose(p_0[2], (p_p[1] - p_m[1]) / (2 * h), atol=1e-6)


def test_paper_trajectories():
    for t in np.linspace(0, 30, 7):
        p = circle().evaluate(t)[0]
        assert p == pytest.approx([2.5 * math.cos(0.2 * t), 2.5 * math.sin(0.2 * t), 3.0])
        q = figure_eight().evaluate(t)[0]
        assert q == pytest.approx([2.5 * math.cos(0.2 * t), 2.5 * math.sin(0.4 * t), 3.0])


def test_gusts_eq62_switch_on():
    g = paper_gusts()
    out, scratch = np.zeros(6), np.zeros((3, 6))
    gust_at(g.base, g.terms, False, 14.999, scratch, out)
    assert np.all(out == 0)
    t = 20.0
    gust_at(g.base, g.terms, True, t, scratch, out)
    expected = [
        -1.6 * math.sin(0.1 * t) + 0.8 * math.sin(0.44 * t) + 0.16 * math.sin(1.75 * t)
        + 0.112 * math.sin(0.28 * t),
        math.sin(0.4 * t) + math.cos(0.7 * t), 0.8 * math.cos(0.7 * t),
        *[0.02 * math.cos(0.7 * t)] * 3,
    ]
    np.testing.assert_allclose(out, expected, atol=1e-12)


def test_quadratic_drag_eq64():
    out = np.zeros(6)
    quadratic_drag(np.array([1.0, -2.0, 0.0]), np.array([3.0, 0.0, 0.0]),
                   np.array([0.04, 0.04, 0.04]), out)
    np.testing.assert_allclose(out[:3], [0.04 * 4, 0.04 * 4, 0.0])  # pushed along the wind


def test_wind_interpolation_and_hold():
    series = np.zeros((3, 2, 3))
    series[1, 1] = (2.0, 4.0, 6.0)
    out = np.zeros(3)
    wind_at(series, 0.5, 0.25, 1, out)
    np.testing.assert_allclose(out, (1.0, 2.0, 3.0))
    wind_at(series, 0.5, 99.0, 1, out)
    np.testing.assert_allclose(out, 0.0)


def test_sig_forms():
    assert sig(-8.0, 1 / 3, 0.0) == pytest.approx(-2.0)
    assert sig(0.0, 0.2, 0.0) == 0.0
    assert sig(5.0, 0.2, 0.1) == pytest.approx(5.0**0.2, rel=1e-3)  # far from zero: same
    slope = sig(1e-8, 0.2, 0.1) / 1e-8
    assert slope == pytest.approx(0.1 ** (0.2 - 1))  # finite gain at zero
    assert sig(-0.3, 0.2, 0.1) == -sig(0.3, 0.2, 0.1)  # odd


def test_reaching_adaptive_saturation():
    assert reaching_law(0.5, 2.0, 1.0, 0.5, 0.0) == pytest.approx(-(1.0 + 0.5**0.5))
    dk1, dk2 = adaptive_gain_rates(-0.5, 0.1, 0.2, 0.2, 0.0, 2, 1.67, 2, 1.67)
    assert dk1 == pytest.approx(0.1 * 0.25) and dk2 == pytest.approx(0.2 * 0.5**1.2)
    dk1, _ = adaptive_gain_rates(0.0, 0.1, 0.2, 0.2, 1.0, 3.0, 1.67, 2.0, 1.67)
    assert dk1 == pytest.approx(-1.0)  # leakage pulls back to the reference
    assert saturation(0.05, 0.1) == 0.5 and saturation(-3, 0.1) == -1 and saturation(2, 0) == 1
