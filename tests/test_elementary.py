"""quadswarm.elementary: error bounds against libm (math, glibc), exact and special values,
properties, the libm switch, the generated coefficients, and that loops calling the
functions are vectorized."""

from __future__ import annotations

import functools
import importlib.util
import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numba
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from quadswarm import _jit, smc
from quadswarm import elementary as el

from .helpers import libm_calls

if el.LIBM:
    pytest.skip("QUADSWARM_LIBM=1: the functions are libm's", allow_module_level=True)

BOUND = 1e-12
"""The contract: relative error over the documented ranges."""
REACHED = 1e-15
"""What the functions reach against glibc (a few units in the last place; the docstring of
quadswarm.elementary says so): a regression to a worse kernel fails here first."""
TINY = 2.2250738585072014e-308
N = 1_000_000
ROOT = Path(__file__).resolve().parents[1]

UNARY = ("exp", "log", "sin", "cos", "asin")
BINARY = ("power", "atan2")


def loop(name: str, fused: bool = _jit.FMA):
    """A compiled loop over arrays calling ``elementary.<name>`` elementwise, as the lane
    kernel does (error_model="numpy" and, by default, the fused multiply-adds of
    quadswarm._jit.jit)."""
    return _loop(name, fused)


@functools.cache
def _loop(name: str, fused: bool):
    f = getattr(el, name)
    if name == "sig":
        def body(x, lam, eps, out):
            for i in range(x.size):
                out[i] = f(x[i], lam[i], eps[i])
    elif name in BINARY:
        def body(a, b, out):
            for i in range(a.size):
                out[i] = f(a[i], b[i])
    elif name == "sincos":
        def body(x, out):
            for i in range(x.size):
                s, c = f(x[i])
                out[i] = s * c
    else:
        def body(x, out):
            for i in range(x.size):
                out[i] = f(x[i])
    return numba.njit(error_model="numpy", fastmath={"contract"} if fused else False)(body)


def _host_has(feature: str) -> bool:
    """Whether this CPU has ``feature`` (an LLVM feature name: "avx2", "fma")."""
    import llvmlite.binding as llvm
    return bool(llvm.get_host_cpu_features().get(feature, False))


def ours(name, *args, fused=_jit.FMA):
    args = [np.ascontiguousarray(a, dtype=float) for a in np.broadcast_arrays(*args)]
    out = np.empty_like(args[0])
    loop(name, fused)(*args, out)
    return out


def libm(fn, *args):
    """fn (a math function) elementwise, with inf for its OverflowError."""
    def c99(*a):
        try:
            return fn(*a)
        except OverflowError:
            return math.inf
    with np.errstate(over="ignore"):
        return np.frompyfunc(c99, len(args), 1)(*args).astype(float)


def relative_error(got, want):
    """Largest relative error where the reference is a normal number; elsewhere (zeros,
    subnormals) the values must agree within one unit of the smallest subnormal."""
    normal = np.isfinite(want) & (np.abs(want) >= TINY)
    small = ~normal & np.isfinite(want)
    assert np.all(np.abs(got[small] - want[small]) <= 5e-324), "subnormal/zero results differ"
    assert np.array_equal(np.isinf(got), np.isinf(want)), "overflow differs"
    return float(np.max(np.abs(got[normal] - want[normal]) / np.abs(want[normal]), initial=0))


def check(name, fn, *args):
    err = relative_error(ours(name, *args), libm(fn, *args))
    assert err <= BOUND
    assert err <= REACHED, f"{name}: relative error {err:.2e}"
    return err


rng = np.random.default_rng(20261213)


def log_uniform(lo, hi, n=N):
    return 10.0 ** rng.uniform(math.log10(lo), math.log10(hi), n)


def signed(x):
    return x * rng.choice([-1.0, 1.0], x.size)


# --- error bounds on the documented ranges --------------------------------------------------

def test_power_on_the_loop_range():
    x = np.concatenate([log_uniform(1e-300, 1e300), rng.uniform(0, 10, N),
                        log_uniform(5e-324, 1e-300, 1000)])
    y = rng.uniform(-1, 2, x.size)
    check("power", math.pow, x, y)


@pytest.mark.parametrize("y", [0.5, 0.6, 0.75, 1.5, 1.6, 2.0, -0.5, -0.25, -1.0, 1.0, 0.0])
def test_power_for_the_exponents_the_controllers_use(y):
    check("power", math.pow, log_uniform(1e-300, 1e300, 100_000), y)


def test_power_error_grows_with_the_exponent_only_slowly():
    x = log_uniform(1e-3, 1e3, 200_000)
    y = rng.uniform(-50, 50, x.size)
    err = relative_error(ours("power", x, y), libm(math.pow, x, y))
    assert err <= 50 * 2e-16


def test_sig_equals_smc_sig():
    x = np.concatenate([signed(log_uniform(1e-200, 1e100, N // 5)), [0.0, -0.0, 1.0, -1.0]])
    lam = rng.uniform(0.1, 2.0, x.size)
    for eps in (0.0, 1e-3, 0.1):
        e = np.full(x.size, eps)
        assert relative_error(ours("sig", x, lam, e), libm(smc.sig.py_func, x, lam, e)) <= REACHED


def test_exp():
    x = np.concatenate([rng.uniform(-708, 709.7, N), rng.uniform(-1, 1, N),
                        signed(log_uniform(1e-300, 1e-3, N // 10)),
                        rng.uniform(-745, -708, 10_000)])  # subnormal results
    check("exp", math.exp, x)


def test_log():
    x = np.concatenate([log_uniform(1e-307, 1e308), rng.uniform(0.5, 2, N),
                        1 + signed(log_uniform(1e-16, 1e-3, N // 10)),
                        log_uniform(5e-324, 2e-308, 10_000)])  # subnormal arguments
    check("log", math.log, x)


@pytest.mark.parametrize("name", ["sin", "cos"])
def test_sin_cos(name):
    fn = getattr(math, name)
    x = np.concatenate([rng.uniform(-5000, 5000, N), rng.uniform(-4, 4, N),
                        signed(log_uniform(1e-300, 1e-2, N // 10)),
                        rng.uniform(-1.6e6, 1.6e6, N // 10)])
    check(name, fn, x)


@pytest.mark.parametrize("name", ["sin", "cos"])
def test_sin_cos_near_their_zeros(name):
    """The doubles nearest to multiples of π/2 up to 1e5 rad: the result is the small
    difference, so the argument reduction must be accurate far beyond one ulp of x."""
    k = np.arange(1, 70_000, dtype=float)
    x = np.concatenate([k * (math.pi / 2), np.nextafter(k * math.pi / 2, 0),
                        np.nextafter(k * math.pi / 2, np.inf)])
    check(name, getattr(math, name), x)


def test_atan2():
    y = signed(log_uniform(1e-10, 1e10)) * rng.uniform(0.5, 1, N)
    x = signed(log_uniform(1e-10, 1e10)) * rng.uniform(0.5, 1, N)
    check("atan2", math.atan2, y, x)
    check("atan2", math.atan2, signed(log_uniform(1e-300, 1e300, N)),
          signed(log_uniform(1e-300, 1e300, N)))
    t = rng.uniform(0, 2 * math.pi, N)  # unit circle, all octants and their borders
    check("atan2", math.atan2, np.sin(t), np.cos(t))
    ones = np.ones(8)
    check("atan2", math.atan2, np.array([0, 1, 1, 1, -1, -1, 0, 0]) * ones,
          np.array([1, 0, 1, -1, 1, -1, -1, 2]) * ones)


def test_asin():
    x = np.concatenate([rng.uniform(-1, 1, N), signed(1 - log_uniform(1e-16, 1e-1, N // 10)),
                        signed(log_uniform(1e-300, 1e-3, N // 10))])
    check("asin", math.asin, x)


# --- exact and special values ------------------------------------------------------------------

INF, NAN = math.inf, math.nan
EXACT = [
    (el.power, (1.0, 0.37), 1.0), (el.power, (0.0, 0.7), 0.0), (el.power, (3.3, 0.0), 1.0),
    (el.power, (0.0, 0.0), 1.0), (el.power, (0.0, -0.5), INF), (el.power, (2.7, 1.0), 2.7),
    (el.power, (1e-310, 1.0), 1e-310), (el.power, (4.0, 0.5), 2.0),
    (el.power, (INF, 0.5), INF), (el.power, (INF, -0.5), 0.0), (el.power, (INF, 0.0), 1.0),
    (el.power, (1e300, 2.0), INF), (el.power, (1e-300, 2.0), 0.0),
    (el.sig, (1.0, 0.6, 0.0), 1.0), (el.sig, (-1.0, 0.6, 0.0), -1.0),
    (el.sig, (0.0, 0.6, 0.0), 0.0), (el.sig, (0.0, 0.6, 0.01), 0.0),
    (el.sig, (0.0, -0.5, 0.0), 0.0), (el.sig, (-2.5, 1.0, 0.0), -2.5),
    (el.exp, (0.0,), 1.0), (el.exp, (-0.0,), 1.0), (el.exp, (INF,), INF),
    (el.exp, (-INF,), 0.0), (el.exp, (710.0,), INF), (el.exp, (-746.0,), 0.0),
    (el.log, (1.0,), 0.0), (el.log, (0.0,), -INF), (el.log, (-0.0,), -INF),
    (el.log, (INF,), INF), (el.log, (2.0,), math.log(2.0)),
    (el.sin, (0.0,), 0.0), (el.cos, (0.0,), 1.0), (el.sin, (5e-324,), 5e-324),
    (el.atan2, (0.0, 1.0), 0.0), (el.atan2, (1.0, 0.0), math.pi / 2),
    (el.atan2, (-1.0, 0.0), -math.pi / 2), (el.atan2, (0.0, -1.0), math.pi),
    (el.atan2, (1.0, 1.0), math.pi / 4), (el.atan2, (0.0, 0.0), 0.0),
    (el.atan2, (0.0, -0.0), math.pi), (el.atan2, (INF, INF), math.pi / 4),
    (el.atan2, (INF, -INF), 3 * math.pi / 4), (el.atan2, (-INF, 1.0), -math.pi / 2),
    (el.atan2, (1.0, -INF), math.pi), (el.atan2, (1.0, INF), 0.0),
    (el.asin, (0.0,), 0.0), (el.asin, (1.0,), math.pi / 2), (el.asin, (-1.0,), -math.pi / 2),
    (el.asin, (0.5,), math.asin(0.5)),
]


@pytest.mark.parametrize(("fn", "args", "want"), EXACT,
                         ids=[f"{f.__name__}{a}" for f, a, _ in EXACT])
def test_exact_values(fn, args, want):
    got = fn(*args)
    assert got == want and math.copysign(1, got) == math.copysign(1, want)


SIGNED_ZEROS = [(el.sin, (-0.0,)), (el.asin, (-0.0,)), (el.atan2, (-0.0, 1.0)),
                (el.atan2, (-0.0, 0.0)), (el.sig, (-0.0, 0.5, 0.0))]


@pytest.mark.parametrize(("fn", "args"), SIGNED_ZEROS)
def test_signed_zeros_as_c99(fn, args):
    got = fn(*args)
    want = -0.0 if fn is not el.sig else 0.0  # sig(-0) = 0, as smc.sig
    assert got == 0.0 and math.copysign(1, got) == math.copysign(1, want)
    if fn is el.atan2:
        assert el.atan2(-0.0, -0.0) == -math.pi


NAN_CASES = [(el.power, (NAN, 0.5)), (el.power, (2.0, NAN)), (el.power, (1.0, NAN)),
             (el.power, (NAN, 0.0)), (el.power, (NAN, 1.0)), (el.power, (-2.0, 0.5)),
             (el.power, (-2.0, 2.0)), (el.power, (2.0, INF)), (el.sig, (NAN, 0.5, 0.0)),
             (el.sig, (NAN, 0.5, 0.1)), (el.exp, (NAN,)), (el.log, (NAN,)), (el.log, (-1.0,)),
             (el.log, (-INF,)), (el.sin, (NAN,)), (el.sin, (INF,)), (el.cos, (-INF,)),
             (el.sin, (2.0**50,)), (el.cos, (-1e300,)), (el.atan2, (NAN, 1.0)),
             (el.atan2, (1.0, NAN)), (el.atan2, (NAN, INF)), (el.asin, (NAN,)),
             (el.asin, (1.0000000000000002,)), (el.asin, (-INF,))]


@pytest.mark.parametrize(("fn", "args"), NAN_CASES,
                         ids=[f"{f.__name__}{a}" for f, a in NAN_CASES])
def test_nan_and_out_of_domain_give_nan(fn, args):
    assert math.isnan(fn(*args))


def test_sin_cos_beyond_the_exact_range_are_backward_stable():
    """Up to 2^50 rad the result is the sine of an argument within a few ulp of x."""
    x = signed(log_uniform(2e6, 1e15, 100_000))
    for name in ("sin", "cos"):
        got, want = ours(name, x), libm(getattr(math, name), x)
        assert np.all(np.abs(got - want) <= 4 * np.abs(np.spacing(x)) + 1e-15)


# --- properties -------------------------------------------------------------------------------

finite = st.floats(allow_nan=False, allow_infinity=False)
angles = st.floats(-1.6e6, 1.6e6, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(st.floats(1e-300, 1e300), st.floats(-1.0, 2.0))
def test_power_property(x, y):
    want = libm(math.pow, np.array([x]), np.array([y]))[0]
    got = el.power(x, y)
    assert got == want if not TINY <= want < math.inf else abs(got - want) <= REACHED * want


@settings(max_examples=300, deadline=None)
@given(angles)
def test_sin_odd_cos_even_and_pythagoras(x):
    s, c = el.sincos(x)
    assert el.sin(-x) == -s and el.cos(-x) == c
    assert (s, c) == (el.sin(x), el.cos(x))
    assert abs(s * s + c * c - 1.0) <= 4e-16


@pytest.mark.parametrize("y, x", [(6.065134212337068e307, 1.191179713628609e308),
                                  (1e308, 1.7976931348623157e308), (-1.7e308, -1e308),
                                  (1.7976931348623157e308, 1.7976931348623157e308)])
def test_atan2_near_the_largest_doubles(y, x):
    # lo + hi of the octant reduction overflowed there once (every such point came out π/4)
    assert abs(el.atan2(y, x) - math.atan2(y, x)) <= REACHED * abs(math.atan2(y, x))


@settings(max_examples=300, deadline=None)
@given(finite, finite)
def test_atan2_symmetries(y, x):
    a = el.atan2(y, x)
    assert el.atan2(-y, x) == -a
    assert -math.pi <= a <= math.pi
    assert abs(a - math.atan2(y, x)) <= REACHED * abs(math.atan2(y, x))


@settings(max_examples=300, deadline=None)
@given(st.floats(-700, 700))
def test_exp_log_inverse(x):
    assert abs(el.log(el.exp(x)) - x) <= 4e-16 * max(1.0, abs(x))
    assert el.exp(x) > 0.0


@settings(max_examples=300, deadline=None)
@given(st.floats(-1e6, 1e6), st.floats(0.05, 2.0), st.sampled_from([0.0, 1e-3, 0.05]))
def test_sig_is_odd_and_monotone(x, lam, eps):
    v = el.sig(x, lam, eps)
    assert el.sig(-x, lam, eps) == -v
    assert el.sig(x + 0.5 * abs(x) + 1e-3, lam, eps) >= v


# --- one implementation: the pure-Python path gives the same bits -------------------------------

PURE = """
import json, sys, numpy as np
from quadswarm import elementary as el
x = np.array(json.loads(sys.argv[1]))
out = {n: [float(getattr(el, n)(v)) for v in x] for n in ("exp", "log", "sin", "cos", "asin")}
out["power"] = [el.power(abs(v), 0.73) for v in x]
out["atan2"] = [el.atan2(v, 0.5 - v) for v in x]
out["sig"] = [el.sig(v, 0.6, 0.0) for v in x]
print(json.dumps({k: [float(v).hex() for v in vals] for k, vals in out.items()}))
"""


def test_pure_python_path_gives_the_same_bits_as_code_compiled_without_fma():
    # Python rounds every product and sum; compiled without fused multiply-adds
    # (QUADSWARM_FMA=0) the same operations give the same bits; with them (the default), the
    # error bounds above are tested on the fused code
    x = np.concatenate([signed(log_uniform(1e-300, 1e3, 400)), rng.uniform(-1, 1, 400),
                        [0.0, -0.0, 1.0, -1.0, 1e-310]])
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    out = subprocess.run([sys.executable, "-c", PURE, json.dumps(x.tolist())], env=env,
                         capture_output=True, text=True, check=True, timeout=600)
    python = json.loads(out.stdout.strip().splitlines()[-1])
    compiled = {n: ours(n, x, fused=False) for n in UNARY}
    compiled["power"] = ours("power", np.abs(x), 0.73, fused=False)
    compiled["atan2"] = ours("atan2", x, 0.5 - x, fused=False)
    compiled["sig"] = ours("sig", x, 0.6, 0.0, fused=False)
    for name, values in compiled.items():
        assert [float(v).hex() for v in values] == python[name], name


@pytest.mark.skipif(not _jit.FMA, reason="QUADSWARM_FMA=0")
@pytest.mark.skipif(not _host_has("fma"), reason="the CPU has no FMA instruction: nothing fuses")
def test_fused_code_differs_from_unfused_only_in_the_last_bits():
    # the fusion is real (some results change) and harmless (within 2 units in the last place
    # of the unfused result, whose own bounds are tested above)
    x = np.concatenate([signed(log_uniform(1e-300, 1e3, 20_000)), rng.uniform(-3, 3, 20_000)])
    changed = 0
    for name, args in (*((n, (x,)) for n in UNARY), ("power", (np.abs(x), 0.73)),
                       ("atan2", (x, 0.5 - x)), ("sig", (x, 0.6, 0.0))):
        fused, plain = ours(name, *args), ours(name, *args, fused=False)
        assert np.array_equal(np.isnan(fused), np.isnan(plain)), name
        differ = (fused != plain) & ~np.isnan(plain)
        assert np.all(np.isfinite(plain[differ])), name  # overflow and 0 alike
        gap = np.abs(fused[differ] - plain[differ]) / np.spacing(np.abs(plain[differ]))
        assert np.all(gap <= 2), (name, gap.max())
        changed += int(np.sum(differ))
    assert changed > 0


# --- the libm switch ---------------------------------------------------------------------------

SWITCH = """
import json, math, sys
import numba, numpy as np
from quadswarm import _jit, elementary as el

@numba.njit(error_model="numpy")
def table(xs):
    out = np.empty((8, xs.size))
    for i in range(xs.size):
        x = xs[i]
        out[0, i], out[1, i] = el.sin(x), el.cos(x)
        out[2, i], out[3, i], out[4, i] = el.exp(x), el.log(x), el.asin(x / 50)
        out[5, i], out[6, i] = el.power(x, 0.61), el.atan2(x, -1.3)
        out[7, i] = el.sig(-x, 0.61, 0.0)
    return out

xs = np.random.default_rng(5).uniform(0.01, 50, 1000)
got = table(xs) if sys.argv[1] == "compute" else np.zeros((8, 0))
want = [[f(x) for x in xs] for f in (math.sin, math.cos, math.exp, math.log,
        lambda x: math.asin(x / 50), lambda x: x ** 0.61, lambda x: math.atan2(x, -1.3),
        lambda x: -(x ** 0.61))]
print(json.dumps({"libm": el.LIBM, "cache": _jit.cache_dir().name,
                  "same": [bool(np.array_equal(g, w)) for g, w in zip(got, want)]}))
"""


def _switched(value: str | None, cache: Path, what: str = "compute") -> tuple[dict, str]:
    env = {**os.environ, "QUADSWARM_CACHE_DIR": str(cache)}
    env.pop("QUADSWARM_LIBM", None)
    if value is not None:
        env["QUADSWARM_LIBM"] = value
    out = subprocess.run([sys.executable, "-c", SWITCH, what], env=env, capture_output=True,
                         text=True, check=True, timeout=600)
    return json.loads(out.stdout.strip().splitlines()[-1]), out.stderr


def test_libm_switch_calls_libm_and_has_its_own_cache(tmp_path):
    on, _ = _switched("1", tmp_path)
    assert on["libm"] and len(on["same"]) == 8 and all(on["same"])
    off, _ = _switched("0", tmp_path, "import")
    assert not off["libm"] and on["cache"] != off["cache"]
    xs = np.random.default_rng(5).uniform(0.01, 50, 1000)  # ours differ from glibc somewhere
    assert not np.array_equal(ours("sin", xs), libm(math.sin, xs))
    assert not np.array_equal(ours("power", xs, 0.61), xs**0.61)


def test_libm_switch_with_a_bad_value_says_so_in_one_line(tmp_path):
    result, stderr = _switched("yes please", tmp_path, "import")
    assert not result["libm"]
    lines = [line for line in stderr.splitlines() if "QUADSWARM_LIBM" in line]
    assert len(lines) == 1 and "Traceback" not in stderr


FMA_SWITCH = """
import json
from quadswarm import _jit
print(json.dumps({"fma": _jit.FMA, "fastmath": sorted(_jit.FASTMATH or []),
                  "cache": _jit.cache_dir().name}))
"""


def _fma_switched(value: str | None, cache: Path) -> tuple[dict, str]:
    env = {**os.environ, "QUADSWARM_CACHE_DIR": str(cache)}
    env.pop("QUADSWARM_FMA", None)
    if value is not None:
        env["QUADSWARM_FMA"] = value
    out = subprocess.run([sys.executable, "-c", FMA_SWITCH], env=env, capture_output=True,
                         text=True, check=True, timeout=600)
    return json.loads(out.stdout.strip().splitlines()[-1]), out.stderr


def test_fma_switch_turns_fusion_off_with_a_cache_of_its_own(tmp_path):
    default, _ = _fma_switched(None, tmp_path)
    off, _ = _fma_switched("0", tmp_path)
    bad, stderr = _fma_switched("maybe", tmp_path)
    assert default["fma"] and default["fastmath"] == ["contract"]
    assert not off["fma"] and off["fastmath"] == [] and off["cache"] != default["cache"]
    assert bad == default
    lines = [line for line in stderr.splitlines() if "QUADSWARM_FMA" in line]
    assert len(lines) == 1 and "Traceback" not in stderr


# --- the coefficients are those the tool generates ---------------------------------------------

def test_coefficients_are_the_generated_ones():
    spec = importlib.util.spec_from_file_location(
        "elementary_coefficients", ROOT / "tools" / "elementary_coefficients.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    source = Path(el.__file__).read_text()
    start = source.index("# --- constants and kernel coefficients")
    stop = source.index("# --- end of generated block")
    shipped = source[start:stop].split("\n", 1)[1].strip()
    assert shipped == tool.block(), "run python tools/elementary_coefficients.py"


# --- vectorization ---------------------------------------------------------------------------

def _host_has_avx2() -> bool:
    return _host_has("avx2")


PACKED = re.compile(r"\bv(?:mul|add|sub|fmadd\w*|div|blendv|cmp\w*)pd\s+.*%[yz]mm")


@pytest.mark.skipif(not _host_has_avx2(), reason="the CPU has no AVX2: nothing to vectorize to")
@pytest.mark.parametrize("name", [*UNARY, *BINARY, "sig", "sincos"])
def test_a_loop_calling_it_is_vectorized(name):
    args = {"sig": 3, **dict.fromkeys(BINARY, 2)}.get(name, 1)
    ours(name, *([np.linspace(0.1, 0.9, 64)] * args))
    compiled = loop(name)
    signature = compiled.signatures[0]
    ir = compiled.inspect_llvm(signature)
    assert re.search(r"<(4|8) x double>", ir), "no vector of doubles in the LLVM IR"
    asm = compiled.inspect_asm(signature)
    packed = [line for line in asm.splitlines() if PACKED.search(line)]
    assert len(packed) >= 10, "no packed AVX arithmetic in the machine code"
    assert not libm_calls(asm)
