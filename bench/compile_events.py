"""Where a first compile goes: numba's compile events, per compiled function, in a fresh cache.

Usage::

    python bench/compile_events.py [--scenario paper-s1] [--top 14]

Flies the scenario for 10 ms in a child process with an empty compile cache of its own and
prints the seconds numba spent compiling each function (numba's ``numba:compile`` events).
A function's time includes the functions it compiles on the way (``run_range`` holds nearly
all of it), so read the rows as nested, not as parts that add up. Then the time of numba's
compiler passes (``numba:run_pass`` events), each less the passes nested in it, by pass and by
pass and function: ``native_lowering`` of a function holds LLVM's optimization of its module,
the machine code of everything it calls linked in; and that lowering by the compiled function
it belongs to, with how many times each was compiled (an ``@overload``'s implementation once
per signature). One process, one machine
state: compare two trees in turn, several times.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile

from revision import machine  # bench/ is on sys.path when run as a script

CHILD = r"""
import sys, time
from numba.core import event
import quadswarm as qs

recorder, passes = event.RecordingListener(), event.RecordingListener()
event.register("numba:compile", recorder)
event.register("numba:run_pass", passes)
t0 = time.perf_counter()
qs.run(sys.argv[1], duration_s=0.01)
total = time.perf_counter() - t0
open_at, spent = {}, []
for ts, ev in recorder.buffer:
    fn = ev.data["dispatcher"].py_func
    key = (fn, id(ev.data.get("args")))
    if ev.is_start:
        open_at[key] = ts
    else:
        spent.append((ts - open_at.pop(key, ts), f"{fn.__module__}.{fn.__qualname__}"))
print(f"first run of {sys.argv[1]} (compile included): {total:.1f} s")
for seconds, name in sorted(spent, reverse=True)[: int(sys.argv[2])]:
    print(f"{seconds:8.2f} s  {name}")
# the compiler's passes, each less the passes nested in it (a callee compiled on the way)
stack, own = [], {}
for ts, ev in passes.buffer:
    if ev.is_start:
        stack.append([ev.data["name"], ts, 0.0])
        continue
    name, began, nested = stack.pop()
    own[name] = own.get(name, 0.0) + (ts - began) - nested
    if stack:
        stack[-1][2] += ts - began
kinds = {}
for name, seconds in own.items():
    kind = name.split(" [")[0]
    kinds[kind] = kinds.get(kind, 0.0) + seconds
print(f"\nnumba's passes, own time (less nested passes), {sum(own.values()):.1f} s in all:")
for name, seconds in sorted(kinds.items(), key=lambda kv: -kv[1])[:5]:
    print(f"{seconds:8.2f} s  {name}")
print("the largest, pass [function]:")
for name, seconds in sorted(own.items(), key=lambda kv: -kv[1])[: int(sys.argv[2])]:
    print(f"{seconds:8.2f} s  {name}")
# LLVM's lowering (own time) by the compiled function it belongs to: the two kinds of events
# in time order, the function being compiled at each moment (overload implementations by their
# qualified names, however many there are of each)
merged = sorted([(ts, 0, ev) for ts, ev in recorder.buffer]
                + [(ts, 1, ev) for ts, ev in passes.buffer], key=lambda item: item[:2])
compiling, lowering, by_function = [], [], {}
for ts, kind, ev in merged:
    if kind == 0:
        fn = ev.data["dispatcher"].py_func
        if ev.is_start:
            compiling.append(f"{fn.__module__}.{fn.__qualname__}")
        else:
            compiling.pop()
    elif ev.data["name"].startswith("native_lowering"):
        if ev.is_start:
            lowering.append([ts, 0.0])
            continue
        began, nested = lowering.pop()
        if lowering:
            lowering[-1][1] += ts - began
        seconds, count = by_function.get(compiling[-1] if compiling else "?", (0.0, 0))
        by_function[compiling[-1] if compiling else "?"] = (seconds + ts - began - nested,
                                                            count + 1)
print("LLVM's lowering by compiled function (own time, times compiled):")
for name, (seconds, count) in sorted(by_function.items(), key=lambda kv: -kv[1][0])[
        : int(sys.argv[2])]:
    print(f"{seconds:8.2f} s {count:3d}  {name}")
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="paper-s1")
    ap.add_argument("--top", type=int, default=14)
    a = ap.parse_args()
    print(f"`python bench/compile_events.py --scenario {a.scenario} --top {a.top}`, {machine()}")
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "QUADSWARM_CACHE_DIR": cache}
        subprocess.run([sys.executable, "-c", CHILD, a.scenario, str(a.top)], env=env,
                       check=True)


if __name__ == "__main__":
    main()
