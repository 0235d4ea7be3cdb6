"""Batched runs equal single runs; the compiled and pure-Python paths agree; the cache works."""

import json
import os
import re
import subprocess
import sys

import numpy as np
import pytest

import quadswarm as qs
from quadswarm import _jit
from quadswarm.config import load_scenario

VARIED = {"uncertainty": {"random_mass": [-0.3, 0.3], "random_inertia": [-0.3, 0.3]},
          "initial": {"random_spread_m": 0.5, "positions_m": None}}


def test_batch_equals_single_runs_run_for_run():
    sc = load_scenario("paper-s2").with_changes(duration_s=4.0, **VARIED)
    seeds = [3, 4, 5]
    batch = qs.run_batch(sc, seeds, chunk_size=2)
    ds = batch.dataset
    assert list(ds["run"].values) == [0, 1, 2] and list(ds["seed"].values) == seeds
    for k, seed in enumerate(seeds):
        single = qs.run(sc, seed=seed)
        assert batch.metrics.loc[k, "status"] == single.status
        assert batch.metrics.loc[k, "seed"] == seed
        for var in ("position", "attitude", "thrust", "torque", "wind",
                    "controller_state"):
            np.testing.assert_array_equal(ds[var].sel(run=k).values, single.dataset[var].values)
        assert batch.metrics.loc[k, "rmse_m.2.y"] == single.metrics["rmse_m"]["2"]["y"]
    # the draws really differ between seeds
    assert not np.array_equal(ds.position.sel(run=0).values, ds.position.sel(run=1).values)


def test_batch_reports_a_diverged_run_with_its_time_and_agent():
    sc = load_scenario("paper-s1").with_changes(duration_s=2.0)
    # a tilt limit of 1 degree stops the climbing formation early; 90 degrees does not
    strict = qs.run_batch(sc.with_changes({"safety.tilt_limit_deg": 1.0}), [0])
    loose = qs.run_batch(sc, [0])
    assert strict.metrics.loc[0, "status"] == "diverged" and loose.ok.all()
    stopped_at = strict.metrics.loc[0, "diverged_at_s"]
    assert 0 < stopped_at < 2.0 and strict.metrics.loc[0, "diverged_agent"] in (1, 2, 3)
    assert strict.dataset.time.values[-1] <= stopped_at


def test_batch_rejects_mixed_structures():
    a = qs.build_setup(load_scenario("paper-s1").with_changes(duration_s=1.0))
    b = qs.build_setup(load_scenario("hexagon-6").with_changes(duration_s=1.0))
    with pytest.raises(ValueError, match="one scenario structure"):
        qs.simulate_batch([a, b])


@pytest.mark.parametrize(("seeds", "options", "message"), [
    ([1.5], {}, "each seed must be a whole number >= 0, got 1.5"),  # not truncated to 1
    ([True], {}, "each seed must be a whole number"),
    (5, {}, "seeds must be an iterable of whole numbers, got 5"),
    ("12", {}, "seeds must be an iterable"),  # not the seeds 1 and 2
    ([1], {"chunk_size": -1}, "chunk_size must be a whole number >= 1, got -1"),  # not 0 runs
    ([1], {"chunk_size": 0}, "chunk_size must be"),
    ([1], {"threads": 0}, "threads must be a whole number >= 1, got 0"),
    ([1], {"threads": 1.5}, "threads must be"),
    ([], {}, "seeds is empty: give at least one seed"),  # a table without its columns
])
def test_a_batch_refuses_counts_and_seeds_that_are_not_whole_numbers(seeds, options, message):
    with pytest.raises(qs.errors.InputError, match=re.escape(message)):
        qs.run_batch("paper-s1", seeds, duration_s=0.01, keep_datasets=False, **options)
    setup = qs.build_setup(load_scenario("paper-s1").with_changes(duration_s=0.01))
    with pytest.raises(qs.errors.InputError, match="threads must be"):
        qs.simulate_batch([setup], threads=2.5)


def test_a_batch_takes_only_a_boolean_for_keep_datasets():
    with pytest.raises(qs.errors.InputError, match="keep_datasets must be True or False, got 'no'"):
        qs.run_batch("paper-s1", [1], duration_s=0.01, keep_datasets="no")


def test_a_batch_takes_numpy_integers_and_ranges_as_seeds():
    out = qs.run_batch("paper-s1", np.array([3, 4], np.uint64), duration_s=0.01,
                       keep_datasets=False)
    assert list(out.metrics["seed"]) == [3, 4]
    assert list(qs.run_batch("paper-s1", range(2), duration_s=0.01,
                             keep_datasets=False).metrics["seed"]) == [0, 1]


def test_an_interrupt_ends_the_batch(monkeypatch):
    from quadswarm import api, simulator

    def interrupt(_fraction):  # Ctrl-C while the first chunk's loop runs
        raise KeyboardInterrupt

    monkeypatch.setattr(api, "simulate_batch", lambda setups, threads=None: (
        simulator.simulate_batch(setups, threads=threads, progress=interrupt)))
    out = qs.run_batch("paper-s1", [1, 2, 3, 4], duration_s=2.0, chunk_size=2)
    assert list(out.metrics["status"]) == ["interrupted", "interrupted"]
    assert list(out.metrics["seed"]) == [1, 2] and 0 < out.dataset.time.values[-1] < 2.0


def test_metrics_only_batch_keeps_no_dataset():
    out = qs.run_batch("paper-s1", [1, 2], duration_s=2.0, keep_datasets=False)
    assert out.dataset is None and out.ok.all() and len(out.metrics) == 2
    assert np.isfinite(out.metrics["rmse_m"]).all()


SCRIPT = """
import json, sys, numpy as np, quadswarm as qs
from numba.core import types
scenario = qs.load_scenario(sys.argv[1]).with_changes(state_layout=sys.argv[3])
r = qs.run(scenario, duration_s=float(sys.argv[2]))
from quadswarm.simulator import run_range
stats = run_range.stats if hasattr(run_range, "stats") else None

def count(table):  # the loop's compilations for a literal tag (the others are typing passes)
    return sum(n for sig, n in table.items() if isinstance(sig[0], types.StringLiteral))

print(json.dumps({"x": r.dataset.position.values.tolist(),
                  "att": r.dataset.attitude.values.tolist(),
                  "misses": count(stats.cache_misses) if stats else -1,
                  "hits": count(stats.cache_hits) if stats else -1}))
"""


def _subprocess_run(preset, duration, disable_jit, layout="rows"):
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1" if disable_jit else "0"}
    out = subprocess.run([sys.executable, "-c", SCRIPT, preset, str(duration), layout], env=env,
                         capture_output=True, text=True, check=True, timeout=900)
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("preset,duration,layout", [
    ("paper-s1", 16.0, "rows"), ("paper-s2", 3.0, "rows"), ("paper-s2", 3.0, "lanes")])
def test_compiled_and_pure_python_paths_agree(preset, duration, layout):
    # paper-s1 past the gust switch-on at 15 s; paper-s2 through the transient in wind; the
    # lane layout too (a miscompiled inlined function differs from its Python at once)
    compiled = _subprocess_run(preset, duration, disable_jit=False, layout=layout)
    python = _subprocess_run(preset, duration, disable_jit=True, layout=layout)
    np.testing.assert_allclose(compiled["x"], python["x"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(compiled["att"], python["att"], rtol=0, atol=1e-9)


def test_second_process_loads_the_cache_instead_of_compiling():
    _subprocess_run("paper-s1", 0.01, disable_jit=False)  # make sure the cache is filled
    again = _subprocess_run("paper-s1", 0.01, disable_jit=False)
    assert again["misses"] == 0 and again["hits"] >= 1


REFERENCES = """
import json, re, sys
from numba.core.runtime import rtsys
import quadswarm as qs
from quadswarm.simulator import run_range
qs.run("paper-s2", duration_s=0.01)  # compile (the cache is private and empty)
qs.run("paper-s2", controller="pcfsmc", duration_s=0.01)  # its step's powers: in lanes too
before = rtsys.get_allocation_stats()
qs.run("paper-s2", duration_s=1.0)
qs.run_batch("paper-s2", [1, 2, 3], duration_s=1.0, keep_datasets=False)
qs.run("paper-s2", controller="pcfsmc", duration_s=1.0)
after = rtsys.get_allocation_stats()
ir = chr(10).join(run_range.inspect_llvm(sig) for sig in run_range.signatures)
counted, libm, fused = {}, {}, {}
LIBM = r"call [^\\n]*?@(?:llvm\\.)?(pow|sincos|sin|cos|atan2|asin)(?:\\.f64)?\\("
for match in re.finditer(r"^define [^\\n]*?@(\\S+?)\\((.*?)^}", ir, re.S | re.M):
    name, body = match.groups()
    counted[name] = body.count("@NRT_incref") + body.count("@NRT_decref")
    libm[name] = sorted(set(re.findall(LIBM, body)))
    fused[name] = len(re.findall(r"= f(?:mul|add|sub) contract ", body))
print(json.dumps({"mi_alloc": after.mi_alloc - before.mi_alloc,
                  "mi_free": after.mi_free - before.mi_free, "counted": counted,
                  "libm": libm, "fused": fused}))
"""


def test_the_loop_counts_no_references_and_leaves_none_behind(tmp_path):
    # _jit.jit_borrowing: the loop (simulator.run_range, with simulator.advance inlined, and
    # what it calls) is compiled without reference counting, its scratch made in Python; a
    # function there that returned an array would leave a count behind (or free an array its
    # caller still holds): every reference the runs took is given back
    env = {**os.environ, "NUMBA_DISABLE_JIT": "0", "NUMBA_NRT_STATS": "1",
           "QUADSWARM_CACHE_DIR": str(tmp_path)}
    out = subprocess.run([sys.executable, "-c", REFERENCES], env=env, capture_output=True,
                         text=True, check=True, timeout=900)
    got = json.loads(out.stdout.strip().splitlines()[-1])
    # the runs allocate nothing through numba's runtime: the loop's scratch is made in Python
    # (simulator.loop_work), so no count can be left behind either
    assert got["mi_alloc"] == got["mi_free"] == 0, got
    counted = got["counted"]
    loop = [name for name in counted if "9simulator9run_range" in name]
    # (the perfect network's delivery, graph.deliver_perfect, is inlined by LLVM into the
    # loop and checked with it; kept apart, it falls under `extra` below)
    hot = [name for name in counted
           if re.search(r"(abrinftsmc4step|shared_disturbances|8rk4_step)", name)]
    assert loop and hot, sorted(counted)[:20]
    assert all(counted[name] == 0 for name in loop + hot), {n: counted[n] for n in loop + hot}
    # and nothing else counts (numba's wrappers to and from Python and its runtime aside)
    allowed = r"(^cpython\.|^cfunc\.|NRT_)"
    extra = {n: c for n, c in counted.items() if c and not re.search(allowed, n)}
    assert not extra, extra
    # the powers of ABRINFTSMC and the PCFSMC, eq 33's asin and atan2, the gusts' sines, the
    # leader's path and the check's cosines are elementary functions, not libm calls (the
    # loop keeps libm's cos for the Box-Muller draws of sensor noise, quadswarm.rng); the
    # regex does find libm calls (that cos)
    libm = got["libm"]
    assert any("cos" in names for names in libm.values()), libm
    if not _jit.LIBM:
        for pattern, banned in ((r"abrinftsmc4step|14evaluate_lanes", {"pow", "asin", "atan2"}),
                                (r"15attitude_angles", {"asin", "atan2", "atan"}),
                                (r"6pcfsmc", {"pow"}),  # its step and its helpers
                                (r"9simulator9run_range", {"sin", "sincos"}),  # (cos: noise)
                                (r"shared_disturbances", {"sin", "sincos"}),
                                (r"11check_state", {"cos", "sincos"})):
            names = [n for n in libm if re.search(pattern, n)]
            assert names, pattern
            assert not any(banned & set(libm[n]) for n in names), {n: libm[n] for n in names}
    # the plant's and the controller's arithmetic may fuse multiply-adds (QUADSWARM_FMA)
    fused = {name: got["fused"][name] for name in hot}
    assert all(n > 0 for n in fused.values()) if _jit.FMA else not any(fused.values()), fused


def test_pure_python_records_read_and_write_like_numpy_records():
    # the pure-Python path's record arrays (simulator._attribute_access): the same values and
    # types as numpy's recarray, written into the array's own memory
    from quadswarm._pyrecords import FieldRows

    dtype = np.dtype([("deg", float), ("on", bool), ("i1", float, 3), ("m", float, (2, 2))])
    data = np.zeros(3, dtype)
    data["deg"], data["on"][1] = [1.0, 2.0, 3.0], True
    data["i1"] = np.arange(9.0).reshape(3, 3)
    fast, plain = data.view(FieldRows), data.copy().view(np.recarray)
    for i in range(3):
        for name in dtype.names:
            a, b = getattr(fast[i], name), getattr(plain[i], name)
            assert type(a) is type(b) and np.array_equal(a, b), (i, name)
            assert np.array_equal(fast[i][name], plain[i][name])
    row = fast[1]
    row.deg = 5.0
    row.i1[2] = -1.0
    row.m = np.ones((2, 2))
    assert fast[1] is row and data["deg"][1] == 5.0 and data["i1"][1, 2] == -1.0
    assert (data["m"][1] == 1.0).all() and (data["m"][0] == 0.0).all()
    assert fast[-1].deg == 3.0 and np.array_equal(fast.deg, data["deg"])
    assert np.array_equal(fast[1:].deg, [5.0, 3.0])
    assert fast[True].shape == plain[True].shape == (1, 3)  # a mask, not element 1
    floats = np.arange(6.0).view([("a", float), ("b", float, 2)]).view(FieldRows)
    assert floats.view(np.float64)[3] == 3.0  # a view as plain floats indexes as floats
    with pytest.raises(AttributeError):
        row.no_such_field = 1.0
