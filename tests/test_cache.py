"""The compile cache can be trusted: never a stale or damaged entry, never a silent fallback.

Each case runs fresh processes (a free fall under the open-loop controller, the cheapest loop
to compile) against a cache directory of its own.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import quadswarm

PACKAGE = Path(quadswarm.__file__).resolve().parent

PROBE = """
import json, quadswarm as qs
sc = qs.Scenario.model_validate({
    "name": "probe", "duration_s": 0.2, "dt_s": 0.001, "record_period_s": 0.1,
    "controller": "open-loop", "formation": {"shape": "custom", "offsets_m": [[0, 0, 0]],
    "graph": "chain"}, "initial": {"positions_m": [[0.0, 0.0, 10.0]]},
    "leader": {"type": "hover", "position_m": [0, 0, 10]},
    "vehicle": {"drag": False, "gyroscopic": False, "friction": False}})
r = qs.run(sc)
print(json.dumps({"z": float(r.dataset.position.values[-1, 0, 2]), "status": r.status}))
"""


def _probe(cache: Path, pythonpath: Path | None = None) -> tuple[dict, str]:
    env = {**os.environ, "QUADSWARM_CACHE_DIR": str(cache), "NUMBA_DISABLE_JIT": "0"}
    if pythonpath is not None:
        env["PYTHONPATH"] = str(pythonpath)
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True,
                         text=True, timeout=900)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1]), out.stderr


def _free_fall_z(g: float) -> float:
    return 10.0 - 0.5 * g * 0.2**2


def test_unusable_cache_says_so_and_never_serves_stale_code(tmp_path):
    """With the cache directory a file, each process compiles into a private cache: an edit
    of a compiled module (gravity doubled in the vehicle preset) shows in the next run, and no
    cache appears beside the sources."""
    blocked = tmp_path / "not-a-dir"
    blocked.write_text("a file where the cache should be")
    first, err = _probe(blocked)
    assert "cannot be used" in err and "private temporary cache" in err
    assert first["z"] == pytest.approx(_free_fall_z(9.81), abs=1e-9)
    edited = tmp_path / "src"
    shutil.copytree(PACKAGE, edited / "quadswarm",
                    ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    vehicle = edited / "quadswarm" / "vehicle.py"
    text = vehicle.read_text()
    assert "gravity_mps2: float = 9.81" in text
    vehicle.write_text(text.replace("gravity_mps2: float = 9.81", "gravity_mps2: float = 19.62"))
    second, _ = _probe(blocked, pythonpath=edited)
    assert second["z"] == pytest.approx(_free_fall_z(19.62), abs=1e-9)
    assert not list(edited.rglob("*.nbi")), "numba wrote a cache beside the sources"


@pytest.mark.parametrize("damage", ["truncated entry", "overwritten entry", "garbled index"])
def test_damaged_cache_files_are_discarded_and_rebuilt(tmp_path, damage):
    cache = tmp_path / "cache"
    good, err = _probe(cache)
    assert "compiling the simulation loop" not in err  # the API logs; nothing on stderr
    # the files of the entry point the next process loads (it holds the loop's code)
    if damage == "garbled index":
        target = next(cache.rglob("simulator.run_range-*.nbi"))
        target.write_bytes(b"not a pickle")
    else:
        target = next(cache.rglob("simulator.run_range-*.nbc"))
        data = target.read_bytes()
        target.write_bytes(data[: len(data) // 2] if damage == "truncated entry"
                           else data[:100] + bytes(200) + data[300:])
    again, err = _probe(cache)
    what = "index" if damage == "garbled index" else "entry"
    assert f"discarded a damaged compile-cache {what} ({target.name})" in err, err
    assert again == good
    clean, err = _probe(cache)  # rebuilt: nothing to discard any more
    assert "discarded" not in err and clean == good


def test_a_cache_that_cannot_be_written_keeps_code_in_memory(tmp_path):
    """A full disk under the cache: one notice, and the run completes."""
    mount = tmp_path / "full"
    mount.mkdir()
    made = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mount)],
                          capture_output=True)
    if made.returncode != 0:
        pytest.skip("cannot mount a small tmpfs here (needs root)")
    try:
        result, err = _probe(mount / "cache")
        assert result["status"] == "ok"
        assert result["z"] == pytest.approx(_free_fall_z(9.81), abs=1e-9)
        assert "cannot write the compile cache" in err
    finally:
        subprocess.run(["umount", str(mount)], check=False)


def test_two_processes_adding_entries_at_once_never_swap_their_code(tmp_path):
    """Process 1 writes the index, process 2 (which read it before) writes the index and its
    data, then process 1 its data: each key must load its own data or nothing, never the other's
    (numba numbers data files in order, so both would pick the same file)."""
    from numba.core import caching

    import quadswarm._jit  # noqa: F401  (installs the cache patches)

    stamp = (1.0, 1)
    first = caching.IndexDataCacheFile(str(tmp_path), "fn-1", stamp)
    second = caching.IndexDataCacheFile(str(tmp_path), "fn-1", stamp)
    deferred = []
    first._save_data = lambda name, data: deferred.append((name, data))
    first.save("key-a", "code of a")     # index {a}; its data write is held back
    second._load_index = lambda: {}      # read before process 1 wrote it
    second.save("key-b", "code of b")    # index {b}, data of b
    del first._save_data
    first._save_data(*deferred[0])       # process 1's data lands last
    fresh = caching.IndexDataCacheFile(str(tmp_path), "fn-1", stamp)
    assert fresh.load("key-b") == "code of b"
    assert fresh.load("key-a") in (None, "code of a")
