"""Elementary functions that a compiled loop can vectorize: power, sig^λ, exp, log, sin, cos,
atan2, asin.

Each is written in numba from floating-point arithmetic, bit operations and selects only (no
libm call), so that after inlining (:func:`quadswarm._jit.jit_inline`) LLVM can turn a loop
over lanes that calls them into packed AVX2/AVX-512 code; a libm call in a loop body blocks
that. ``math.sqrt`` and ``abs`` are LLVM intrinsics already and vectorize as they are. With
``NUMBA_DISABLE_JIT=1`` the same functions run as Python (bit access through ``struct``)
and give the bits of the compiled code without fused multiply-adds (``QUADSWARM_FMA=0``); the
compiled default fuses them and differs from those by at most 2 units in the last place
(:mod:`quadswarm._jit`; both tested).

Method (the classical table-free ones; coefficients by ``tools/elementary_coefficients.py``,
a Remez fit of each kernel's series remainder for minimal relative error, see there;
polynomials evaluated by second-order Horner):

* exp: x = n ln2 + r, |r| ≤ ln2/2, with ln2 split in two (Cody-Waite), so n ln2_hi is
  exact; e^r = 1 + r + r² P(r); the result is scaled by 2^n in two exact halves (so gradual
  underflow rounds once).
* log: x = 2^k m, m in [√½, √2) by integer operations on the bits; f = m − 1,
  s = f/(2+f), log(1+f) = f − (f²/2 − s (f²/2 + s² P(s²))); log x = k ln2_hi + (k ln2_lo +
  log(1+f)).
* power x^y, x ≥ 0: 2^(y log2 x) with y log2 x = y_hi k + (y_lo k + y log2 m), y_hi the top
  26 bits of y, so that y_hi k is exact and the integer part of the exponent is split off
  without rounding: the error does not grow with |log x|.
* sin, cos: x = k π/2 + r, |r| ≤ π/4, π/2 in three parts of 33, 33 and 53 bits (exact
  products for |k| < 2^20); r + r³ P(r²) and 1 − r²/2 + r⁴ Q(r²) (with the rounding error
  of 1 − r²/2 recovered), quadrant by selects.
* atan2: u = min/max of |x|, |y|, or (min − max)/(min + max) above tan(π/8) (both halved,
  exactly, where max > 2^1022 and min + max could overflow), so |u| ≤ tan(π/8);
  atan u = u + u³ P(u²); octant by exact subtractions from π/4, π/2, π.
  asin x = atan2(x, √((1−x)(1+x))).

Accuracy: relative error against glibc's ``math`` on millions of random and edge points
(``tests/test_elementary.py`` asserts 1e-15, the contract being 1e-12; u = 2^-53 ≈ 1.1e-16)

=============  ===================================================  ========
function       range of the bound                                   measured
=============  ===================================================  ========
power(x, y)    x in [1e-300, 1e300] (subnormal x too), y in [-1, 2]  2.9 u
sig(x, λ, ε)   the same bases and exponents, both forms              3.7 u
exp(x)         [-708, 709.7]; subnormal results are rounded once     2.0 u
log(x)         all x > 0, subnormal x included                       2.0 u
sin, cos(x)    |x| ≤ 2^20 π/2 ≈ 1.6e6 rad, also next to their zeros  2.1 u
atan2(y, x)    all pairs                                             2.6 u
asin(x)        [-1, 1]                                               4.0 u
=============  ===================================================  ========

Outside: power's error grows with the exponent, about 0.7 |y| u (36 u for |y| ≤ 50); exp
and power give 0 and inf where the result underflows or overflows; sin and cos see below.
(measured = largest relative difference from glibc, whose own error is up to ~1 u.)

Exact values: power(1, y) = 1, power(0, y > 0) = 0, power(x, 0) = 1, power(x, 1) = x,
sig(±1, λ, 0) = ±1, sig(0) = 0, exp(0) = 1, log(1) = 0, sin(0) = 0, cos(0) = 1,
atan2(0, 1) = 0, atan2(±1, 0) = ±π/2 (as doubles), asin(0) = 0, asin(±1) = ±π/2, and the
signs of zeros as in C99.

sin and cos beyond 2^20 π/2 (1.6e6 rad) are backward stable rather than accurate to 1e-12:
the result is the sine of an argument within about one unit in the last place of x (the
size of the rounding that produced x), and for |x| ≥ 2^50 rad, where neighbouring doubles
are 0.25 rad apart, NaN. NaN in any argument gives NaN, also where C99 defines a number
(pow(1, NaN) = pow(NaN, 0) = 1 in C99; NaN here). Infinite inputs: exp(inf) = inf,
exp(−inf) = 0, log(inf) = inf, power(inf, y) = inf, 1, 0 for y > 0, = 0, < 0; sin/cos(±inf)
= NaN; atan2 as C99 (atan2(±inf, ±inf) = ±π/4, ±3π/4, ...). Out of domain: log(x < 0),
power(x < 0, y), asin(|x| > 1) and an infinite exponent y give NaN.

Falling back to libm
    ``QUADSWARM_LIBM=1`` in the environment when the package is imported makes every
    function here call ``math.*`` instead (sig: ``abs(x) ** λ``), e.g. to check whether a
    result depends on the approximations. The switch is read once by :mod:`quadswarm._jit`
    and is part of the compile-cache key (``_jit.configured_cache_dir``), so the two
    variants never share cached machine code.
"""

from __future__ import annotations

import math
import struct

from llvmlite import ir
from numba import types
from numba.extending import intrinsic, overload

from quadswarm._jit import LIBM, jit_inline

__all__ = ["LIBM", "asin", "atan2", "cos", "exp", "log", "power", "sig", "sin", "sincos"]

# --- constants and kernel coefficients: output of tools/elementary_coefficients.py ---------
_LN2_HI = 0.6931471805598903
_LN2_LO = 5.497923018708371e-14
_LN2 = 0.6931471805599453
_INV_LN2 = 1.4426950408889634
_PIO2_1 = 1.5707963267341256
_PIO2_2 = 6.077100506303966e-11
_PIO2_3 = 2.0222662487959506e-21
_TWO_OVER_PI = 0.6366197723675814
_TAN_PI8 = 0.41421356237309503
_PIO4_HI = 0.7853981633974483
_PIO4_LO = 3.061616997868383e-17
_PIO2_HI = 1.5707963267948966
_PIO2_LO = 6.123233995736766e-17
_PI_HI = 3.141592653589793
_PI_LO = 1.2246467991473532e-16
# (e^r - 1 - r)/r^2 on [-0.346574, 0.346574]: degree 10, relative error 6.1e-18
_EXP = (
    0.5,
    0.1666666666666667,
    0.041666666666666616,
    0.008333333333326167,
    0.001388888888891798,
    0.0001984126987472095,
    2.480158724569234e-05,
    2.755725551391295e-06,
    2.7557349663434843e-07,
    2.5105173782971886e-08,
    2.0889360311625493e-09,
)
# (2 atanh(s) - 2s)/(s z) on [0, 0.0294373]: degree 7, relative error 5.6e-17
_LOG = (
    0.6666666666666666,
    0.4000000000000088,
    0.2857142857080194,
    0.2222222239205526,
    0.18181795606946416,
    0.15386241358799324,
    0.13268732170246758,
    0.1308702426881822,
)
# (sin r - r)/r^3 on [0, 0.61685]: degree 6, relative error 5.7e-17
_SIN = (
    -0.16666666666666666,
    0.008333333333333331,
    -0.00019841269841265027,
    2.7557319219313383e-06,
    -2.505210622439415e-08,
    1.605853045941119e-10,
    -7.586634498131224e-13,
)
# (cos r - 1 + r^2/2)/r^4 on [0, 0.61685]: degree 5, relative error 5.6e-17
_COS = (
    0.041666666666666664,
    -0.0013888888888887387,
    2.4801587298753207e-05,
    -2.7557317266069834e-07,
    2.0876145220454736e-09,
    -1.1382564507057482e-11,
)
# (atan u - u)/u^3 on [0, 0.171573]: degree 11, relative error 6.6e-17
_ATAN = (
    -0.3333333333333333,
    0.1999999999999981,
    -0.14285714285660767,
    0.11111111105240325,
    -0.09090908757439138,
    0.07692296481694899,
    -0.06666426687527081,
    0.05878948551879634,
    -0.05230590635537008,
    0.045521838771267364,
    -0.034585023186879116,
    0.016301049150073726,
)
# --- end of generated block -----------------------------------------------------------------

_INF = math.inf
_HALF_MAX = 2.0**1022  # atan2: above it, lo + hi may overflow (doubles end below 2^1024)
_NAN = math.nan
_SHIFT = 6755399441055744.0  # 1.5·2^52: x + _SHIFT rounds x to an integer held in the low bits
_SHIFT_BITS = 0x4338000000000000  # its bits
_SQRT_HALF_BITS = 0x3FE6A09E667F3BCD  # bits of √½ (the lower end of the log mantissa)
_MANTISSA = (1 << 52) - 1
_Y_HI = -(1 << 27)  # keeps sign, exponent and the top 25 stored bits of y
_MIN_NORMAL_BITS = 0x0010000000000000
_TWO54 = 18014398509481984.0
_LARGE_ANGLE = 2.0**50


# --- bits of a double -----------------------------------------------------------------------

_DOUBLE, _INT64, _UINT64 = struct.Struct("<d"), struct.Struct("<q"), struct.Struct("<Q")


def _bits(x: float) -> int:
    """The IEEE 754 bits of the double x as a signed 64-bit integer."""
    return _INT64.unpack(_DOUBLE.pack(x))[0]


def _from_bits(i: int) -> float:
    """The double whose bits are the low 64 bits of i (integers wrap as in compiled code)."""
    return _DOUBLE.unpack(_UINT64.pack(i & 0xFFFF_FFFF_FFFF_FFFF))[0]


@intrinsic
def _bitcast_to_int(typingctx, x):
    if not isinstance(x, types.Float):
        return None

    def codegen(context, builder, signature, args):
        value = context.cast(builder, args[0], x, types.float64)
        return builder.bitcast(value, ir.IntType(64))
    return types.int64(x), codegen


@intrinsic
def _bitcast_to_float(typingctx, i):
    if not isinstance(i, types.Integer):
        return None

    def codegen(context, builder, signature, args):
        return builder.bitcast(context.cast(builder, args[0], i, types.int64), ir.DoubleType())
    return types.float64(i), codegen


@overload(_bits, inline="always")
def _bits_compiled(x):
    return lambda x: _bitcast_to_int(x)


@overload(_from_bits, inline="always")
def _from_bits_compiled(i):
    return lambda i: _bitcast_to_float(i)


# --- shared pieces ----------------------------------------------------------------------------

@jit_inline
def _horner(z, c):
    acc = c[len(c) - 1]
    for i in range(len(c) - 2, -1, -1):
        acc = acc * z + c[i]
    return acc


@jit_inline
def _poly(z, c):
    """c[0] + c[1] z + ... (c a tuple, unrolled by the compiler) by second-order Horner:
    even and odd coefficients as two independent chains in z², half the latency of one."""
    z2 = z * z
    return _horner(z2, c[0::2]) + z * _horner(z2, c[1::2])


@jit_inline
def _select(condition, a, b):
    """a if condition else b, both evaluated (a select instruction, no branch)."""
    return a if condition else b


@jit_inline
def _round(x):
    """x rounded to the nearest integer, as a double and as an int64 (|x| < 2^51)."""
    k = x + _SHIFT
    return k - _SHIFT, _bits(k) - _SHIFT_BITS


@jit_inline
def _exp_reduced(r):
    """e^r for |r| ≤ ln2/2 (a little more is fine)."""
    return 1.0 + (r + r * r * _poly(r, _EXP))


@jit_inline
def _scale(v, n):
    """v·2^n for an integer |n| ≤ 1100 and v near 1, in two exact halves (one rounding)."""
    h = n >> 1
    return v * _from_bits((h + 1023) << 52) * _from_bits((n - h + 1023) << 52)


@jit_inline
def _log_reduce(x):
    """x = 2^k (1 + f) with 1 + f in [√½, √2): k as a double, f exact (x > 0; any x gives
    an f in range)."""
    sub = x < 2.2250738585072014e-308  # subnormal (or not positive): scale up first
    b = _bits(x * _TWO54 if sub else x)
    t = b - _SQRT_HALF_BITS
    k = (t >> 52) - (54 if sub else 0)
    m = _from_bits(_SQRT_HALF_BITS + (t & _MANTISSA))
    return _from_bits(_SHIFT_BITS + k) - _SHIFT, m - 1.0


@jit_inline
def _log1p_reduced(f):
    """log(1 + f) for 1 + f in [√½, √2)."""
    s = f / (2.0 + f)
    z = s * s
    hfsq = 0.5 * f * f
    return f - (hfsq - s * (hfsq + z * _poly(z, _LOG)))


# --- the functions ----------------------------------------------------------------------------

@jit_inline
def exp(x: float) -> float:
    """e^x."""
    if LIBM:
        return math.exp(x)
    xc = 760.0 if x > 760.0 else x  # beyond ±760 the result is inf or 0 anyway
    xc = -760.0 if xc < -760.0 else xc
    kd, n = _round(xc * _INV_LN2)
    r = (xc - kd * _LN2_HI) - kd * _LN2_LO
    return _scale(_exp_reduced(r), n)


@jit_inline
def log(x: float) -> float:
    """Natural logarithm; log(0) = −inf, log(x < 0) = NaN."""
    if LIBM:
        return math.log(x) if x > 0.0 else (-_INF if x == 0.0 else _NAN)
    kd, f = _log_reduce(x)
    r = kd * _LN2_HI + (kd * _LN2_LO + _log1p_reduced(f))
    r = -_INF if x == 0.0 else r
    r = _NAN if x < 0.0 else r
    return r if x < _INF else x


@jit_inline
def power(x: float, y: float) -> float:
    """x^y for x ≥ 0 (x < 0 gives NaN)."""
    if LIBM:
        return math.pow(x, y) if x >= 0.0 else _NAN
    kd, f = _log_reduce(x)
    l2 = _log1p_reduced(f) * _INV_LN2  # log2 of the mantissa, |l2| ≤ 1/2
    yh = _from_bits(_bits(y) & _Y_HI)
    a = yh * kd  # exact: 26 × 11 bits
    b = (y - yh) * kd + y * l2
    t = a + b  # y log2 x
    tc = 1100.0 if t > 1100.0 else t  # beyond ±1100 the result is inf or 0 anyway
    tc = -1100.0 if tc < -1100.0 else tc
    nd, n = _round(tc)
    r = ((a - nd) + b) * _LN2
    r = r if abs(t) < 1100.0 else 0.0
    p = _scale(_exp_reduced(r), n)
    tiny = 0.0 if y > 0.0 else _INF  # 0^y and, for y > 0, inf^y = 1/0^y
    huge = _INF if y > 0.0 else 0.0
    p = tiny if x == 0.0 else p
    p = huge if x == _INF else p
    p = 1.0 if y == 0.0 else p
    p = x if y == 1.0 else p
    p = _NAN if x < 0.0 else p
    return p if (x == x) & (y == y) & (abs(y) < _INF) else _NAN


@jit_inline
def sig(x: float, lam: float, eps: float) -> float:
    """sig^λ(x) as :func:`quadswarm.smc.sig` (eqs 26, 29, 32, 36-39): |x|^λ sign(x) for
    ``eps = 0``, the smooth x (x² + ε²)^((λ−1)/2) for ``eps > 0``; one power either way."""
    smooth = eps > 0.0
    soft = x * x + eps * eps
    soft_exponent = 0.5 * (lam - 1.0)
    base = soft if smooth else abs(x)
    exponent = soft_exponent if smooth else lam
    p = base**exponent if LIBM else power(base, exponent)
    r = _select(smooth, x * p, math.copysign(p, x))
    return 0.0 if x == 0.0 else r


@jit_inline
def _sincos_reduced(x):
    """sin r, cos r and the quadrant q (0..3) of x = q π/2 + r (mod 2π), |r| ≤ π/4."""
    k = x * _TWO_OVER_PI + _SHIFT
    q = _bits(k) & 3
    kd = k - _SHIFT
    r = ((x - kd * _PIO2_1) - kd * _PIO2_2) - kd * _PIO2_3
    z = r * r
    s = _select(z != 0.0, r + r * z * _poly(z, _SIN), r)  # keeps the sign of a zero r
    hz = 0.5 * z
    w = 1.0 - hz
    c = w + (((1.0 - w) - hz) + z * z * _poly(z, _COS))
    return s, c, q


@jit_inline
def sincos(x: float) -> tuple[float, float]:
    """(sin x, cos x) with one argument reduction, x in rad."""
    if LIBM:
        return math.sin(x), math.cos(x)
    s, c, q = _sincos_reduced(x)
    sv = c if q & 1 else s
    cv = s if q & 1 else c
    sv = -sv if q & 2 else sv
    cv = -cv if (q + 1) & 2 else cv
    ok = abs(x) < _LARGE_ANGLE
    return (sv if ok else _NAN), (cv if ok else _NAN)


@jit_inline
def sin(x: float) -> float:
    """sin x, x in rad."""
    return sincos(x)[0]


@jit_inline
def cos(x: float) -> float:
    """cos x, x in rad."""
    return sincos(x)[1]


@jit_inline
def atan2(y: float, x: float) -> float:
    """The angle of the point (x, y) in (−π, π] rad, as C99 atan2 (signed zeros included)."""
    if LIBM:
        return math.atan2(y, x)
    ax, ay = abs(x), abs(y)
    swap = ay > ax
    hi = ay if swap else ax
    lo = ax if swap else ay
    both_inf = (hi == _INF) & (lo == _INF)
    hi = 1.0 if both_inf | (hi == 0.0) else hi  # (0, 0) → angle 0, (inf, inf) → π/4
    lo = 1.0 if both_inf else lo
    big = lo > _TAN_PI8 * hi
    # (lo − hi) / (lo + hi) halved above and below where lo + hi would overflow (exact: both
    # are then far from the subnormals; a factor 1 leaves every other point's bits as they are)
    half = 0.5 if hi > _HALF_MAX else 1.0
    diff, total = (lo - hi) * half, lo * half + hi * half
    u = (diff if big else lo) / (total if big else hi)
    z = u * u
    a = u + u * z * _poly(z, _ATAN)
    a = _select(big, (_PIO4_HI + a) + _PIO4_LO, a)
    a = _select(swap, (_PIO2_HI - a) + _PIO2_LO, a)
    a = _select(_bits(x) < 0, (_PI_HI - a) + _PI_LO, a)
    a = math.copysign(a, y)
    return a if (x == x) & (y == y) else _NAN


@jit_inline
def asin(x: float) -> float:
    """arcsin x in [−π/2, π/2] rad for x in [−1, 1] (NaN outside)."""
    if LIBM:
        return math.asin(x) if abs(x) <= 1.0 else _NAN
    w = (1.0 - x) * (1.0 + x)
    a = atan2(x, math.sqrt(w if w > 0.0 else 0.0))
    return a if abs(x) <= 1.0 else _NAN
