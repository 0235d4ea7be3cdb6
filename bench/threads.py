"""Both cores in one process against two processes: a batch's cost per agent-step and core.

Usage::

    python bench/threads.py [--runs 64] [--seconds 10] [--layout lanes] [--rounds 5]

Takes turns, ``--rounds`` times, between three ways to fly paper-s2 runs (±30 % mass and
inertia draws, packed as by default) and prints the loop's wall time per agent-step and core
of each, every round and the median:

* **one thread**: half of the ``--runs`` runs on one thread;
* **two threads**: all of them in one batch on two threads (``threads=2``);
* **two processes**: two child processes at once, each flying its half on one thread.

If the cores were independent, all three would cost about the same; the figure of two
threads above that of two processes is what flying in one process costs. Last, whether the
loop holds the GIL while it flies: a Python loop's speed on the main thread alone, and while
a batch flies on another thread (about the same if the GIL is released, near zero if not).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys

from revision import machine  # bench/ is on sys.path when run as a script

CHILD = r"""
import json, sys
import quadswarm as qs
from quadswarm.config import build_setup
from quadswarm.simulator import simulate_batch
first, count, seconds, layout, threads = (int(sys.argv[1]), int(sys.argv[2]),
                                          float(sys.argv[3]), sys.argv[4], int(sys.argv[5]))
sc = qs.load_scenario("paper-s2").with_changes(
    duration_s=seconds, record_period_s=0.1, state_layout=layout,
    uncertainty={"random_mass": [-0.3, 0.3], "random_inertia": [-0.3, 0.3]})
setups = [build_setup(sc.with_changes(seed=s)) for s in range(first, first + count)]
simulate_batch(setups[:2], threads=1)  # compile or load the loop
sys.stdout.write("ready\n"); sys.stdout.flush()
sys.stdin.readline()  # start together
res = simulate_batch(setups, threads=threads)
print(json.dumps({"loop": res[0].wall_time_s * count}))
"""


GIL = r"""
import json, sys, threading, time
import quadswarm as qs
from quadswarm.config import build_setup
from quadswarm.simulator import simulate_batch
sc = qs.load_scenario("paper-s2").with_changes(duration_s=50.0, record_period_s=0.1)
setups = [build_setup(sc.with_changes(seed=s)) for s in range(48)]  # about 2 s of flight
simulate_batch(setups[:2], threads=1)
def spin(seconds):
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        n += 1
    return n
alone = spin(1.0)
flight = threading.Thread(target=simulate_batch, args=(setups,), kwargs={"threads": 1})
flight.start()
beside = spin(1.0)
alive = flight.is_alive()
flight.join()
print(json.dumps({"ratio": beside / alone, "flying": alive}))
"""


def start(first: int, count: int, a: argparse.Namespace, threads: int) -> subprocess.Popen:
    p = subprocess.Popen([sys.executable, "-c", CHILD, str(first), str(count), str(a.seconds),
                          a.layout, str(threads)], stdin=subprocess.PIPE,
                         stdout=subprocess.PIPE, text=True)
    assert p.stdout is not None and p.stdout.readline().strip() == "ready"
    return p


def finish(procs: list[subprocess.Popen]) -> list[float]:
    for p in procs:
        assert p.stdin is not None
        p.stdin.write("go\n")
        p.stdin.flush()
    loops = []
    for p in procs:
        out, _ = p.communicate()
        if p.returncode:
            sys.exit("a child failed")
        loops.append(json.loads(out.strip().splitlines()[-1])["loop"])
    return loops


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=64)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--layout", choices=("rows", "lanes"), default="lanes")
    ap.add_argument("--rounds", type=int, default=5)
    a = ap.parse_args()
    half = a.runs // 2
    steps = round(a.seconds / 0.001)

    def per_core(loop: float, runs: int, cores: int) -> float:
        return loop * cores * 1e9 / (runs * 3 * steps)

    got: dict[str, list[float]] = {"one thread": [], "two threads": [], "two processes": []}
    for _ in range(a.rounds):
        got["one thread"].append(per_core(finish([start(0, half, a, 1)])[0], half, 1))
        got["two threads"].append(per_core(finish([start(0, 2 * half, a, 2)])[0], 2 * half, 2))
        loops = finish([start(0, half, a, 1), start(half, half, a, 1)])
        got["two processes"].append(per_core(max(loops), half, 1))
    print(f"`python bench/threads.py --runs {a.runs} --seconds {a.seconds:g} --layout "
          f"{a.layout} --rounds {a.rounds}`, {machine()} at the end\n")
    print("| how | ns per agent-step and core, each round | median |\n|---|---|---|")
    for how, values in got.items():
        rounds = ", ".join(f"{v:.0f}" for v in values)
        print(f"| {how} | {rounds} | {statistics.median(values):.0f} |")
    out = subprocess.run([sys.executable, "-c", GIL], capture_output=True, text=True, check=True)
    gil = json.loads(out.stdout.strip().splitlines()[-1])
    print(f"\nA Python loop on the main thread while a batch flies on another: "
          f"{gil['ratio']:.2f} of its speed alone (the batch still flying at the end: "
          f"{gil['flying']})")


if __name__ == "__main__":
    main()
