"""Nanoseconds per element of each function of quadswarm.elementary against libm, in one run.

Usage::

    python bench/elementary.py            # about a minute (compiling included)
    python bench/elementary.py --n 10000 --repeats 3    # a smoke run

Each function is called in a numba loop over an array (the loop the lane kernel will run),
once through ``math.*`` (libm, what the compiled core calls today; for sig the present
``quadswarm.smc.sig``) and once through ``quadswarm.elementary``, both compiled the same way
(``error_model="numpy"``, as ``quadswarm._jit.jit``). Arguments are drawn from the ranges the
loop sees, 100 000 of each (0.8 MB an array: in cache, as a lane kernel's arrays are). The time
is the best of ``--repeats`` passes over the array, libm and ours timed in turn. Prints a Markdown
table (paste it into docs/performance.md).
"""

from __future__ import annotations

import argparse
import math
import platform
import time

import numba
import numpy as np
from revision import machine  # bench/ is on sys.path when run as a script

from quadswarm import elementary as el
from quadswarm import smc


def _loop(f, arity: int):
    if arity == 1:
        def body(a, b, c, out):
            for i in range(a.size):
                out[i] = f(a[i])
    elif arity == 2:
        def body(a, b, c, out):
            for i in range(a.size):
                out[i] = f(a[i], b[i])
    else:
        def body(a, b, c, out):
            for i in range(a.size):
                out[i] = f(a[i], b[i], c[i])
    return numba.njit(error_model="numpy")(body)


def _both(f):
    """sin and cos of one argument, summed (libm: two calls)."""
    def g(x):
        s, c = f(x)
        return s + c
    return numba.njit(inline="always")(g)


@numba.njit(inline="always")
def _libm_sincos(x):
    return math.sin(x), math.cos(x)


def cases(n: int, rng: np.random.Generator) -> list[tuple]:
    """(name, libm function, ours, arity, arguments) in the ranges of the loop."""
    errors = 10.0 ** rng.uniform(-6, 1, n) * rng.choice([-1.0, 1.0], n)  # sliding variables
    lam = rng.uniform(0.5, 0.9, n)
    angles = rng.uniform(-5000.0, 5000.0, n)  # trajectory and gust phases, w t + phase
    zeros = np.zeros(n)
    return [
        ("power x^y", math.pow, el.power, 2, (np.abs(errors), lam + 0.8, zeros)),
        ("sig, literal (eps = 0)", smc.sig, el.sig, 3, (errors, lam, zeros)),
        ("sig, smooth (eps = 0.01)", smc.sig, el.sig, 3, (errors, lam, zeros + 0.01)),
        ("exp", math.exp, el.exp, 1, (rng.uniform(-20.0, 20.0, n), zeros, zeros)),
        ("log", math.log, el.log, 1, (10.0 ** rng.uniform(-6, 6, n), zeros, zeros)),
        ("sin", math.sin, el.sin, 1, (angles, zeros, zeros)),
        ("cos", math.cos, el.cos, 1, (angles, zeros, zeros)),
        ("sin + cos of one angle (sincos)", _both(_libm_sincos), _both(el.sincos), 1,
         (angles, zeros, zeros)),
        ("atan2", math.atan2, el.atan2, 2, (rng.normal(size=n), rng.normal(size=n), zeros)),
        ("asin", math.asin, el.asin, 1, (rng.uniform(-1.0, 1.0, n), zeros, zeros)),
        ("sqrt (native, for scale)", math.sqrt, math.sqrt, 1,
         (rng.uniform(0.0, 100.0, n), zeros, zeros)),
    ]


def ns_per_element(loops: list, args, repeats: int) -> list[float]:
    """Best time per element of each loop, the loops timed in turn within every repeat (so
    that a change of the machine's load affects them alike)."""
    out = np.empty_like(args[0])
    for compiled in loops:
        compiled(*args, out)  # compile outside the timing
    best = [math.inf] * len(loops)
    for _ in range(repeats):
        for j, compiled in enumerate(loops):
            t0 = time.perf_counter()
            compiled(*args, out)
            best[j] = min(best[j], time.perf_counter() - t0)
    return [b / args[0].size * 1e9 for b in best]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100_000, help="elements per array")
    ap.add_argument("--repeats", type=int, default=25, help="passes; the best is kept")
    args = ap.parse_args()
    if el.LIBM:
        raise SystemExit("QUADSWARM_LIBM=1 is set: both columns would be libm")
    print(f"numba {numba.__version__}, {platform.machine()} {machine()}, {args.n} elements, "
          f"best of {args.repeats}\n")
    print("| function | libm [ns/element] | quadswarm.elementary [ns/element] | speed-up |")
    print("|---|---|---|---|")
    rng = np.random.default_rng(1)
    for name, libm, ours, arity, data in cases(args.n, rng):
        t_libm, t_ours = ns_per_element([_loop(libm, arity), _loop(ours, arity)], data,
                                        args.repeats)
        print(f"| {name} | {t_libm:.2f} | {t_ours:.2f} | {t_libm / t_ours:.1f}x |", flush=True)


if __name__ == "__main__":
    main()
