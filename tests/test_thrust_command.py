"""Eq 33 (controllers.common): the thrust and the desired attitude from the commanded
acceleration, for every agent at once (the angles in one vectorized loop) as agent by agent,
against the equation written out with libm."""

from __future__ import annotations

import math
import re

import numba
import numpy as np
import pytest

from quadswarm import _jit
from quadswarm.controllers import REGISTRY, Command
from quadswarm.controllers.base import nominal_records
from quadswarm.controllers.common import attitude_angles, thrust_command, thrust_commands

from .helpers import libm_calls

N = 19  # not a multiple of a vector's width: the loop's remainder is exercised too
PACKED = re.compile(r"\bv(?:mul|add|sub|fmadd\w*|div|blendv|cmp\w*)pd\s+.*%[yz]mm")


@numba.njit(error_model="numpy")
def _all(nominal, params, use_atan2, cs, work, cmd):
    thrust_commands(nominal, params[0], use_atan2, cs, work, cmd)


@numba.njit(error_model="numpy")
def _each(nominal, params, use_atan2, cs, work, cmd):
    for i in range(cmd.att.shape[0]):
        work[i].limited = 1.0 if thrust_command(i, nominal, params[0], use_atan2, cs,
                                                cmd) else 0.0


def _case(rng, **options):
    """ABRINFTSMC's params with ``options``, N agents' commanded accelerations f (some with
    f_z + g < 0), and empty outputs."""
    spec = REGISTRY["abrinftsmc"]
    o = spec.validated_options({"yaw_reference_rad": 0.3, **options})
    x0 = np.zeros((N, 12))
    params, cs = spec.instantiate(o, x0, 1e-3)
    cs["f"] = rng.normal(size=(N, 3)) * [4.0, 4.0, 6.0]
    cs["f"][:3, 2] = -12.0  # pointing down
    nominal = nominal_records(1.6, (0.02, 0.02, 0.04), 9.81, N)
    return nominal, params.reshape(1), cs, np.zeros(N, spec.work_dtype)


def _command():
    return Command(np.zeros((N, 4)), np.zeros((N, 3)), np.zeros((N, 3)), np.zeros((N, 3, 3)),
                   np.zeros(N))


def _run(fn, nominal, params, use_atan2, cs, work):
    cs, work, cmd = cs.copy(), work.copy(), _command()
    fn(nominal, params, use_atan2, cs, work, cmd)
    return cs, work, cmd


@pytest.mark.parametrize("use_atan2", [True, False])
@pytest.mark.parametrize("guards", [{}, {"vertical_accel_floor_mps2": None}, {
    "vertical_accel_floor_mps2": None, "tilt_max_deg": 30.0, "thrust_max_N": 25.0}])
def test_all_agents_at_once_equal_agent_by_agent(use_atan2, guards):
    case = _case(np.random.default_rng(3), **guards)
    a, b = _run(_all, *case[:2], use_atan2, *case[2:]), _run(_each, *case[:2], use_atan2,
                                                               *case[2:])
    np.testing.assert_array_equal(a[0]["f"], b[0]["f"])
    np.testing.assert_array_equal(a[1]["limited"], b[1]["limited"])
    for x, y in zip(a[2], b[2], strict=True):
        np.testing.assert_array_equal(x, y)
    if guards.get("tilt_max_deg"):
        assert 0 < a[1]["limited"].sum() < N  # the guards act on some agents, not all


@pytest.mark.parametrize("use_atan2", [True, False])
def test_eq_33_against_libm(use_atan2):
    nominal, params, cs, work = _case(np.random.default_rng(4), vertical_accel_floor_mps2=None)
    _, _, cmd = _run(_all, nominal, params, use_atan2, cs, work)
    psi, m, g = 0.3, 1.6, 9.81
    for i in range(N):
        fx, fy, fz = cs["f"][i]
        fzg = fz + g
        uz = m * math.sqrt(fx * fx + fy * fy + fzg * fzg)
        phi = math.asin(m * (fx * math.sin(psi) - fy * math.cos(psi)) / uz)
        y = fx * math.cos(psi) + fy * math.sin(psi)
        theta = math.atan2(y, fzg) if use_atan2 else math.atan(y / fzg)
        assert cmd.u[i, 0] == pytest.approx(uz, rel=1e-15)
        np.testing.assert_allclose(cmd.att[i], [phi, theta, psi], rtol=0, atol=2e-15)
    down = cmd.att[:3, 1]  # f_z + g < 0: atan2 tips over, the literal atan flips its branch
    assert np.all(np.abs(down) > math.pi / 2) if use_atan2 else np.all(np.abs(down) < math.pi / 2)


@pytest.mark.skipif(_jit.LIBM, reason="QUADSWARM_LIBM=1: asin and atan2 are libm's")
def test_the_angles_of_all_agents_are_one_vectorized_loop():
    import llvmlite.binding as llvm

    fresh = numba.njit(error_model="numpy")(attitude_angles.py_func)  # cached: no IR
    att = np.random.default_rng(5).uniform(-0.5, 0.5, (N, 3)) + [0.0, 0.0, 9.0]
    expect = [[math.asin(a), math.atan2(b, c), 0.3] for a, b, c in att]
    fresh(att, 0.3)
    np.testing.assert_allclose(att, expect, rtol=0, atol=2e-15)
    if llvm.get_host_cpu_features().get("avx2", False):
        asm = fresh.inspect_asm(fresh.signatures[0])
        assert sum(bool(PACKED.search(line)) for line in asm.splitlines()) >= 20
        assert not libm_calls(asm), "libm in the loop"
