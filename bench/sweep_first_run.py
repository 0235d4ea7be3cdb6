"""A small sweep in a fresh environment (empty compile cache), this tree against a baseline
revision in turn: what the compile costs a first sweep on a LocalCluster.

Usage::

    python bench/sweep_first_run.py --baseline 03bcd52     # about four minutes

The sweep: paper-s2 for 1 s, ABRINFTSMC and DRFC, 8 runs each in chunks of 4, on 2 Dask
workers. Each tree runs it once with its own empty cache; the wall time is from the start of
the process to the table. Prints one Markdown table.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml
from revision import (  # bench/ is on sys.path when run as a script
    ROOT,
    describe,
    extract,
    print_table,
    tree_env,
)

SPEC = {"name": "first-sweep", "base": "paper-s2",
        "changes": {"duration_s": 1.0, "record_period_s": 0.1, "metrics.transient_s": 0.5},
        "controllers": ["abrinftsmc", "drfc"], "runs": 8, "seed": 5, "chunk_size": 4}
SCRIPT = """
import sys
import quadswarm as qs
table = qs.sweep(sys.argv[1], sys.argv[2], workers=2)
assert len(table) == 16 and set(table.status) == {"ok"}, table.status.value_counts()
"""


def measure(src: Path, work: Path, spec: Path) -> float:
    env = tree_env(src, work / "cache")
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", SCRIPT, str(spec), str(work / "out")], env=env,
                   check=True, cwd=work)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", required=True, help="git revision to compare with")
    a = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        spec = tmp / "spec.yaml"
        spec.write_text(yaml.safe_dump(SPEC))
        trees = [(f"baseline {a.baseline}", extract(a.baseline, tmp / "baseline")),
                 (f"this tree ({describe()})", ROOT / "src")]
        for k, (label, src) in enumerate(trees):
            (tmp / str(k)).mkdir()
            rows.append(f"| {label} | {measure(src, tmp / str(k), spec):.1f} |")
    print_table(f"python bench/sweep_first_run.py --baseline {a.baseline}",
                ("tree", "first sweep, fresh cache [s]"), rows)


if __name__ == "__main__":
    main()
