"""Powers in lanes (quadswarm.smc.sig_term, power_term, evaluate_terms, evaluate_lanes)
against the scalar building blocks they stand for (smc.sig, smc.adaptive_gain_rates)."""

from __future__ import annotations

import re

import numba
import numpy as np
import pytest

from quadswarm import _jit, smc
from quadswarm.controllers import abrinftsmc, pcfsmc
from quadswarm.controllers.base import LANE_ALIGN

from .helpers import libm_calls
from .test_elementary import PACKED, _host_has_avx2


@numba.njit(error_model="numpy", fastmath=_jit.FASTMATH)
def _gathered_sig(x, lam, eps):
    terms = np.empty((3, x.size))
    for k in range(x.size):
        smc.sig_term(x[k], lam, eps, terms, k)
    smc.evaluate_terms(terms)
    return terms[0].copy()


@numba.njit(error_model="numpy", fastmath=_jit.FASTMATH)
def _scalar_sig(x, lam, eps):
    out = np.empty(x.size)
    for k in range(x.size):
        out[k] = smc.sig(x[k], lam, eps)
    return out


@numba.njit(error_model="numpy", fastmath=_jit.FASTMATH)
def _gathered_power(s, lam):
    terms = np.empty((3, s.size))
    for k in range(s.size):
        smc.power_term(abs(s[k]), lam + 1.0, terms, k)
    smc.evaluate_terms(terms)
    return terms[0].copy()


def _arguments():
    rng = np.random.default_rng(3)
    x = np.concatenate([rng.normal(0.0, 1.0, 500), rng.normal(0.0, 1e-6, 100),
                        10.0 ** rng.uniform(-300, 300, 100) * rng.choice([-1, 1], 100),
                        [0.0, 1.0, -1.0, 1e-310, -2.5e3]])
    return x


@pytest.mark.parametrize("eps", [0.0, 0.1, 1e-3])
@pytest.mark.parametrize("lam", [0.2, 0.5, 0.9])
def test_a_gathered_sig_is_the_scalar_sig(lam, eps):
    x = _arguments()
    got, want = _gathered_sig(x, lam, eps), _scalar_sig(x, lam, eps)
    if _jit.LIBM:  # the same pow of the same base: the same bits
        np.testing.assert_array_equal(got, want)
    else:  # elementary.power: within a few units in the last place of libm's pow
        np.testing.assert_allclose(got, want, rtol=1e-15, atol=0.0)
    assert got[x == 0.0].tolist() == [0.0]
    moderate = np.abs(x) < 1e150  # beyond, x² overflows and the smooth form gives x · 0 = 0
    assert np.all(np.sign(got[moderate]) == np.sign(x[moderate]))
    if eps == 0.0:  # the literal form is exact at ±1
        assert got[x == 1.0].tolist() == [1.0] and got[x == -1.0].tolist() == [-1.0]


def test_a_gathered_power_is_the_adaptive_law_power():
    s = _arguments()
    got = _gathered_power(s, 0.2)
    for sk, pk in zip(s[::7], got[::7], strict=True):
        _, dk2 = smc.adaptive_gain_rates(sk, 0.0, 1.0, 0.2, 0.0, 0.0, 0.0, 0.0, 0.0)
        _, from_power = smc.adaptive_gain_rates_from(sk, pk, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        assert from_power == pytest.approx(dk2, rel=1e-15, abs=0.0)
    assert got[s == 0.0].tolist() == [0.0] and got[s == 1.0].tolist() == [1.0]


@pytest.mark.skipif(not _host_has_avx2(), reason="the CPU has no AVX2: nothing to vectorize to")
@pytest.mark.skipif(_jit.LIBM, reason="QUADSWARM_LIBM=1: the powers are libm's")
@pytest.mark.parametrize("controller", [abrinftsmc, pcfsmc], ids=["abrinftsmc", "pcfsmc"])
def test_the_powers_of_a_lane_scratch_are_evaluated_in_packed_avx(controller):
    # as the controllers' steps do (smc.evaluate_lanes): the lane scratch (3, W), W = TERMS N
    # padded to a multiple of LANE_ALIGN, agent i's columns at i TERMS ... (smc.agent_columns)
    TERMS = controller.TERMS
    assert controller.CONTROLLER.lanes == (3, TERMS)
    lanes = controller.CONTROLLER.lane_scratch(5)
    for i in range(5):
        mine = smc.agent_columns(lanes, i, TERMS)
        mine[0] = np.linspace(-1.0, 1.0, TERMS) * (i + 1)
        mine[1] = np.linspace(0.1, 3.0, TERMS) + i
        mine[2] = -0.4
    assert lanes[1, TERMS] == 1.1  # a view: agent 1's first column
    used = 5 * TERMS
    assert lanes.shape[1] % 8 == 0 and lanes.shape[1] - 8 < used <= lanes.shape[1]
    want = lanes[0, :used] * lanes[1, :used] ** -0.4

    # smc.evaluate_lanes's own body, compiled afresh (its cached machine code has no listing)
    evaluate = numba.njit(error_model="numpy", fastmath=_jit.FASTMATH)(
        smc.evaluate_lanes.py_func)
    evaluate(lanes)
    np.testing.assert_allclose(lanes[0, :used], want, rtol=1e-15)
    assert not lanes[0, used:].any()  # the padding: 0 · 0^0
    asm = evaluate.inspect_asm(evaluate.signatures[0])
    assert sum(bool(PACKED.search(line)) for line in asm.splitlines()) >= 20
    assert not libm_calls(asm), "libm in the loop"
    # the vector body takes a divisor of LANE_ALIGN columns at a time (8 with AVX-512, 4 with
    # AVX2): a scratch padded to a multiple of LANE_ALIGN never reaches the scalar remainder
    bodies = re.findall(r"%min\.iters\.check = icmp ult i64 %[\w.]+, (\d+)",
                        evaluate.inspect_llvm(evaluate.signatures[0]))
    assert bodies and all(LANE_ALIGN % int(k) == 0 for k in bodies), bodies
