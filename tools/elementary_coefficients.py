"""Minimax polynomial coefficients of the kernels of :mod:`quadswarm.elementary`.

Usage::

    python tools/elementary_coefficients.py      # prints the block to paste into elementary.py

Each kernel is the remainder of a Taylor series after its exact leading terms, a smooth
function bounded away from zero on a small reduced interval (the reductions are described
in ``quadswarm.elementary``). It is defined here by its series, summed in 50-digit
arithmetic (mpmath), and fitted by a polynomial of the stated degree with the Remez
exchange algorithm, minimizing the maximum *relative* error. The coefficients are then
rounded to double precision and the relative error of the rounded polynomial is measured
again on a dense grid; that is the figure printed beside each kernel. The degree is the
smallest for which that error is below 2^-53 (so each kernel contributes well under one
unit in the last place to its function: the kernels are small corrections, see the factors
in ``KERNELS``). ``tests/test_elementary.py`` checks that the module holds these numbers.
"""

from __future__ import annotations

import mpmath as mp

mp.mp.dps = 50
TARGET = mp.mpf(2) ** -53
GRID = 800


def _limit(f, at_zero):
    """f with its limit value at 0 (the closed forms below are 0/0 there)."""
    return lambda x: mp.mpf(at_zero) if x == 0 else f(x)


# name: (kernel as a function of its variable, interval, what it approximates)
KERNELS = {
    # e^r = 1 + r + r² EXP(r),  |r| ≤ ln2/2 (Cody-Waite reduction by n ln2)
    "EXP": (_limit(lambda r: (mp.exp(r) - 1 - r) / r**2, mp.mpf(1) / 2),
            (-mp.log(2) / 2, mp.log(2) / 2), "(e^r - 1 - r)/r^2"),
    # log(1+f) = 2s + s z LOG(z), s = f/(2+f), z = s² ≤ ((√2-1)/(√2+1))² (m in [√½, √2))
    "LOG": (_limit(lambda z: (2 * mp.atanh(mp.sqrt(z)) - 2 * mp.sqrt(z)) / (mp.sqrt(z) * z),
                   mp.mpf(2) / 3),
            (0, ((mp.sqrt(2) - 1) / (mp.sqrt(2) + 1)) ** 2), "(2 atanh(s) - 2s)/(s z)"),
    # sin r = r + r z SIN(z), z = r² ≤ (π/4)²
    "SIN": (_limit(lambda z: (mp.sin(mp.sqrt(z)) - mp.sqrt(z)) / (mp.sqrt(z) * z),
                   -mp.mpf(1) / 6),
            (0, (mp.pi / 4) ** 2), "(sin r - r)/r^3"),
    # cos r = 1 - z/2 + z² COS(z), z = r² ≤ (π/4)²
    "COS": (_limit(lambda z: (mp.cos(mp.sqrt(z)) - 1 + z / 2) / z**2, mp.mpf(1) / 24),
            (0, (mp.pi / 4) ** 2), "(cos r - 1 + r^2/2)/r^4"),
    # atan u = u + u z ATAN(z), z = u² ≤ tan²(π/8)
    "ATAN": (_limit(lambda z: (mp.atan(mp.sqrt(z)) - mp.sqrt(z)) / (mp.sqrt(z) * z),
                    -mp.mpf(1) / 3),
             (0, mp.tan(mp.pi / 8) ** 2), "(atan u - u)/u^3"),
}


def _horner(c, x):
    acc = mp.mpf(0)
    for cj in reversed(c):
        acc = acc * x + cj
    return acc


def _chebyshev_grid(a, b, n: int) -> list:
    return [(a + b) / 2 - (b - a) / 2 * mp.cos(mp.pi * i / (n - 1)) for i in range(n)]


def remez(grid: list, gv: list, degree: int, iterations: int = 30) -> tuple[list, float]:
    """Minimax-relative polynomial of ``degree`` through the values ``gv`` on ``grid`` (Remez
    exchange on the grid); returns the coefficients (lowest first) and the levelled error."""
    ref = [round(i * (len(grid) - 1) / (degree + 1)) for i in range(degree + 2)]
    for _ in range(iterations):
        m = mp.matrix(degree + 2, degree + 2)
        rhs = mp.matrix(degree + 2, 1)
        for row, i in enumerate(ref):
            for j in range(degree + 1):
                m[row, j] = grid[i] ** j
            m[row, degree + 1] = (-1) ** row * abs(gv[i])
            rhs[row] = gv[i]
        sol = mp.lu_solve(m, rhs)
        coeffs = [sol[j] for j in range(degree + 1)]
        err = [(_horner(coeffs, x) - v) / v for x, v in zip(grid, gv, strict=True)]
        new = _alternating_extrema(err, degree + 2)
        if new == ref:
            break
        ref = new
    return coeffs, float(max(abs(e) for e in err))


def _alternating_extrema(err: list, count: int) -> list:
    """Indices of the largest |err| in each run of one sign, trimmed to ``count`` runs."""
    runs: list[int] = []
    for i, e in enumerate(err):
        if runs and mp.sign(err[runs[-1]]) == mp.sign(e):
            if abs(e) > abs(err[runs[-1]]):
                runs[-1] = i
        else:
            runs.append(i)
    while len(runs) > count:  # drop the smaller end
        runs.pop(0 if abs(err[runs[0]]) < abs(err[runs[-1]]) else -1)
    return runs


def _max_relative_error(coeffs: list[float], xs: list, gv: list) -> float:
    c = [mp.mpf(x) for x in coeffs]
    return float(max(abs((_horner(c, x) - v) / v) for x, v in zip(xs, gv, strict=True)))


def fit(name: str) -> tuple[list[float], int, float]:
    """Double coefficients (lowest first), degree and measured relative error of a kernel
    (the error of the double coefficients on a uniform grid of 4 GRID points)."""
    g, (a, b), _ = KERNELS[name]
    a, b = mp.mpf(a), mp.mpf(b)
    grid = _chebyshev_grid(a, b, GRID)
    gv = [g(x) for x in grid]
    check = [a + (b - a) * i / (4 * GRID - 1) for i in range(4 * GRID)]
    check_v = [g(x) for x in check]
    for degree in range(2, 20):
        coeffs, levelled = remez(grid, gv, degree)
        if levelled > TARGET / 2:
            continue
        doubles = [float(c) for c in coeffs]
        error = _max_relative_error(doubles, check, check_v)
        if error < TARGET:
            return doubles, degree, error
    raise RuntimeError(f"no degree below 20 reaches 2^-53 for {name}")


def _split(x, bits: int) -> tuple:
    """x = hi + rest, hi rounded to ``bits`` significant bits (so k·hi is exact for small k)."""
    scale = mp.mpf(2) ** (bits - 1 - mp.floor(mp.log(abs(x), 2)))
    hi = mp.nint(x * scale) / scale
    return hi, x - hi


def constants() -> dict[str, float]:
    """Cody-Waite splits and correctly rounded constants (value, then the part it misses)."""
    ln2, pi = mp.log(2), mp.pi
    ln2_hi, ln2_lo = _split(ln2, 42)  # k ln2_hi exact for |k| < 2^11 (exponents of doubles)
    pio2_1, rest = _split(pi / 2, 33)  # k pio2_1, k pio2_2 exact for |k| < 2^20
    pio2_2, pio2_3 = _split(rest, 33)
    out = {"LN2_HI": ln2_hi, "LN2_LO": ln2_lo, "LN2": ln2, "INV_LN2": 1 / ln2,
           "PIO2_1": pio2_1, "PIO2_2": pio2_2, "PIO2_3": pio2_3, "TWO_OVER_PI": 2 / pi,
           "TAN_PI8": mp.tan(pi / 8)}
    for name, value in (("PIO4", pi / 4), ("PIO2", pi / 2), ("PI", pi)):
        out[name + "_HI"] = value
        out[name + "_LO"] = value - mp.mpf(float(value))
    return {k: float(v) for k, v in out.items()}


def block() -> str:
    """The coefficient block of quadswarm/elementary.py."""
    lines = [f"_{name} = {value!r}" for name, value in constants().items()]
    for name, (_, (a, b), what) in KERNELS.items():
        coeffs, degree, error = fit(name)
        lines.append(f"# {what} on [{float(a):.6g}, {float(b):.6g}]: degree {degree}, "
                     f"relative error {error:.1e}")
        lines.append(f"_{name} = (")
        lines.extend(f"    {c!r}," for c in coeffs)
        lines.append(")")
    return "\n".join(lines)


if __name__ == "__main__":
    print(block())
