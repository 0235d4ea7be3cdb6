"""What the batch driver's chunks cost on two threads: the loop's calls as `_drive` makes them
against calls without a barrier between chunks.

Usage::

    python bench/chunk_barrier.py [--runs 256] [--seconds 10] [--rounds 6]

``simulator._drive`` advances a batch chunk by chunk (about ``chunk_s`` = 0.1 s of wall time
each, so that an interrupt is seen and progress reported), each chunk split into a few slices
of packs per thread, and waits for every slice before the next chunk: a barrier, at which a
thread that finished early idles. This flies the same packed paper-s2 batch (±30 % mass and
inertia, 10 Hz record) in turn, round after round:

* with the driver itself, chunks of 0.1 s (its default);
* the same with chunks of 1.0 s;
* the compiled loop with no barrier at all: each of two threads flies its half of the packs
  in one call;
* and, for the cost of one core alone, one thread flying half of the packs in one call.

Prints the median and every round's wall time [s]. A measurement, not used by the package.
"""

from __future__ import annotations

import argparse
import statistics
import time
from concurrent.futures import ThreadPoolExecutor

from revision import machine  # bench/ is on sys.path when run as a script


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=256)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--rounds", type=int, default=6)
    a = ap.parse_args()

    import quadswarm as qs
    from quadswarm import packing
    from quadswarm import simulator as sim
    from quadswarm.config import build_setup

    sc = qs.load_scenario("paper-s2").with_changes(
        duration_s=a.seconds, record_period_s=0.1,
        uncertainty={"random_mass": [-0.3, 0.3], "random_inertia": [-0.3, 0.3]})
    setups = [build_setup(sc.with_changes(seed=s)) for s in range(a.runs)]
    m = packing.runs_per_pack(setups, 2, None)
    spec, total = setups[0].controller, setups[0].steps()[0] + 1
    compiled = sim._compiled(spec, sim._packed_args(setups[:m], m))
    packs = -(-a.runs // m)

    def driven(chunk_s: float) -> float:  # the driver itself: its loop's wall time
        args = sim._packed_args(setups, m)
        return sim._drive(args, spec, args[1], total, 2, chunk_s, None)[0]

    def halves(threads: int) -> float:
        args, h = sim._packed_args(setups, m), packs // 2
        parts = [(0, h), (h, packs)][:threads]
        with ThreadPoolExecutor(threads) as pool:
            t0 = time.perf_counter()
            for future in [pool.submit(compiled, spec.tag, *args, x, y, total)
                           for x, y in parts]:
                future.result()
            return time.perf_counter() - t0

    ways = {"as the driver: 4 slices a thread, chunks of 0.1 s": lambda: driven(0.1),
            "the driver with chunks of 1.0 s": lambda: driven(1.0),
            "no barrier: each thread its half in one call": lambda: halves(2),
            "one thread alone, half of the packs in one call": lambda: halves(1)}
    got: dict[str, list[float]] = {k: [] for k in ways}
    for _ in range(a.rounds):
        for name, way in ways.items():
            got[name].append(way())
    print(f"`python bench/chunk_barrier.py --runs {a.runs} --seconds {a.seconds:g} --rounds "
          f"{a.rounds}`, {packs} packs of {m} runs, {machine()} at the end\n")
    print("| how (two threads unless said) | median [s] | against the driver | rounds [s] |")
    print("|---|---|---|---|")
    ref = statistics.median(next(iter(got.values())))
    for name, values in got.items():
        med = statistics.median(values)
        print(f"| {name} | {med:.3f} | {med / ref:.2f} | "
              f"{' '.join(f'{v:.3f}' for v in values)} |")


if __name__ == "__main__":
    main()
