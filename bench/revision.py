"""The source tree of another git revision, for benchmarks that compare against it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def extract(revision: str, dest: Path) -> Path:
    """Write the files of ``revision`` of this repository into ``dest``; returns its ``src``."""
    dest.mkdir(parents=True, exist_ok=True)
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", revision],
                             capture_output=True, check=True).stdout
    subprocess.run(["tar", "-x", "-C", str(dest)], input=archive, check=True)
    return dest / "src"


def describe() -> str:
    """This checkout's revision (``git describe --always --dirty``)."""
    return subprocess.run(["git", "-C", str(ROOT), "describe", "--always", "--dirty"],
                          capture_output=True, text=True).stdout.strip()


def machine() -> str:
    """The machine a figure was measured on, as LLVM compiles for it: the host CPU's name
    (``znver3``, ``znver4``, ...), its widest vectors of doubles (AVX-512: 8, AVX2: 4), the
    CPU count and the load average, e.g. ``znver3, AVX2 (4 doubles a vector), 2 CPUs, load
    0.4``. The host can change from one session to the next (the same VM image has run on
    Zen 3 without AVX-512 and on Zen 4 with it), and with it what a vectorized loop gains."""
    import llvmlite.binding as llvm

    features = llvm.get_host_cpu_features()
    simd = ("AVX-512 (8 doubles a vector)" if features.get("avx512f")
            else "AVX2 (4 doubles a vector)" if features.get("avx2") else "no AVX2")
    return (f"{llvm.get_host_cpu_name()}, {simd}, {os.cpu_count()} CPUs, "
            f"load {os.getloadavg()[0]:.1f}")


def print_table(command: str, header: Sequence[str], rows: Sequence[str]) -> None:
    """The command that measured (with the machine, :func:`machine`), then a Markdown table:
    ``header``, and ``rows`` already formatted as table lines."""
    print(f"`{command}`, {machine()}\n")
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    print("\n".join(rows))


def tree_env(src: Path, cache: Path) -> dict[str, str]:
    """The environment of a child process that imports the package in ``src`` and compiles
    into its own cache ``cache``."""
    return {**os.environ, "PYTHONPATH": str(src), "QUADSWARM_CACHE_DIR": str(cache)}


def run_child(src: Path, cache: Path, script: str, *args: str, cwd: Path) -> dict:
    """Run ``script`` (``python -c``, with ``args``) against the tree ``src`` and the cache
    ``cache``; the JSON of its last line of output. Exits with its error output if it fails."""
    done = subprocess.run([sys.executable, "-c", script, *args], env=tree_env(src, cache),
                          cwd=cwd, capture_output=True, text=True)
    if done.returncode:
        sys.exit(f"child failed:\n{done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])
