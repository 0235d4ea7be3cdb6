"""Every bad input and fault of ``docs/errors.md``, run as a user would: one line on stderr, the
stated exit status, no traceback, nothing half-written or mixed left behind.

``docs/errors.md`` is generated from :data:`CASES` and the messages the command line gives:
the last test compares it with the file (``QUADSWARM_UPDATE_DOCS=1`` rewrites it). The cases
run in-process through :func:`quadswarm.cli.main`; the read-only and full-disk cases run the
command in a user and mount namespace with a small tmpfs (``unshare -rm``) and are skipped
where that is not allowed.
"""

from __future__ import annotations

import errno
import os
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from quadswarm import cli

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "errors.md"

BOMB = "\n".join(
    [f"a0: &a0 [{', '.join(['1'] * 10)}]"]
    + [f"a{k}: &a{k} [{', '.join([f'*a{k - 1}'] * 10)}]" for k in range(1, 7)]) + "\n"
DEEP = "x: " + "[" * 40 + "]" * 40 + "\n"
CUSTOM3 = "formation: {shape: custom, offsets_m: [[0, 2, 0], [2, 0, 0], [0, -2, 0]], "


@dataclass(frozen=True)
class Case:
    """One row: a command in a folder holding ``files``, its exit status; ``shown`` describes
    the input in the table (default: the files' text)."""

    key: str
    what: str
    argv: tuple[str, ...]
    status: int
    files: dict[str, str | bytes] = field(default_factory=dict)
    shown: str | None = None
    fault: str | None = None  # "readonly", "full" (tmpfs "disk/"), "permission"
    cwd: str = "."
    output: str | None = None  # a folder the command rightly writes (valid input)
    links: dict[str, str] = field(default_factory=dict)  # symbolic link → its destination


def run(*args: str) -> tuple[str, ...]:
    return ("run", *args)


def yaml_case(key: str, what: str, text: str | bytes, *extra: str, shown: str | None = None,
              status: int = 2) -> Case:
    return Case(key, what, run("bad.yaml", "--out", "out", *extra), status, {"bad.yaml": text},
                shown)


SWEEP = "base: paper-s2\nchanges: {duration_s: 1}\nruns: 2\n"


def sweep_case(key: str, what: str, text: str) -> Case:
    return Case(key, what, ("sweep", "spec.yaml", "--out", "out"), 2,
                {"spec.yaml": SWEEP + text})


CASES = [
    # --- scenario files ---
    Case("unknown-scenario", "a preset that does not exist and no such file",
         run("paper-s3"), 2),
    Case("directory", "a folder given as the scenario", run("folder"), 2,
         {"folder/keep.txt": ""}, shown="`folder/` is a folder"),
    yaml_case("not-text", "a binary file", b"\xff\xfe\x00\x01", shown="4 bytes, not UTF-8"),
    yaml_case("malformed", "malformed YAML", "leader: {type: circle\n"),
    yaml_case("not-mapping", "a list instead of a mapping", "- 1\n- 2\n"),
    yaml_case("duplicate-key", "a key given twice", "dt_s: 0.001\nseed: 1\ndt_s: 0.002\n"),
    yaml_case("deep", "YAML nested 40 levels deep", DEEP, shown="`x: [[[...]]]`, 40 levels"),
    yaml_case("alias-bomb", "a 7-line alias bomb", BOMB,
              shown="7 lines of anchors, each alias list 10 of the previous: 10^7 values"),
    yaml_case("unknown-field", "a misspelt field", "durationn_s: 3\n"),
    yaml_case("bool-number", "`true` where a number is expected", "duration_s: true\n"),
    yaml_case("quoted-number", "a quoted number", "dt_s: '0.001'\n"),
    yaml_case("several", "several errors at once", "dt_s: 0\nseed: -1\nleader: {radius_m: x}\n"),
    yaml_case("nan-gain", "a NaN gain",
              "controller_options: {abrinftsmc: {k_xi: .nan}}\n"),
    yaml_case("inf-state", "an infinite initial position",
              "initial: {positions_m: [[0, 0, .inf], [1, 1, 0], [2, 2, 0]]}\n"),
    yaml_case("nan-radius", "a NaN leader radius", "leader: {radius_m: .nan}\n"),
    yaml_case("negative-drag", "a negative wind drag coefficient",
              "disturbances: {wind: {drag_per_m: -0.1}}\n"),
    yaml_case("zero-dt", "a zero time step", "dt_s: 0\n"),
    yaml_case("negative-period", "a negative wind sample period",
              "disturbances: {wind: {sample_period_s: -0.01}}\n"),
    yaml_case("name-escapes", "a scenario name that leaves the output folder", "name: ../../x\n"),
    yaml_case("name-absolute", "an absolute path as the name", "name: /tmp/x\n"),
    yaml_case("option-typo", "a misspelt controller option",
              "controller_options: {abrinftsmc: {k_xii: 1}}\n"),
    yaml_case("option-bool", "`true` as a controller gain",
              "controller_options: {pid: {kp_pos: true}}\n"),
    yaml_case("negative-gain", "a negative gain",
              "controller_options: {abrinftsmc: {k_xi: -1.5}}\n"),
    yaml_case("gain-length", "a gain triple with two values",
              "controller_options: {abrinftsmc: {k_eta: [60, 60]}}\n"),
    yaml_case("unknown-option-controller", "options for a controller that does not exist",
              "controller_options: {abrinftsmc2: {k_xi: 1}}\n"),
    yaml_case("ragged-adjacency", "a ragged adjacency matrix",
              CUSTOM3 + "graph: custom, adjacency: [[0, 0, 0], [1, 0], [0, 1, 0]]}\n"),
    yaml_case("adjacency-size", "a 2 x 2 adjacency for 3 followers",
              CUSTOM3 + "graph: custom, adjacency: [[0, 0], [1, 0]]}\n"),
    yaml_case("pinning-size", "two pinning weights for three followers",
              "formation: {pinning: [1, 0]}\n"),
    yaml_case("pinning-twice", "both pinning and pinned_agents",
              "formation: {pinning: [1, 0, 0], pinned_agents: [1]}\n"),
    yaml_case("pinned-range", "a pinned follower that does not exist",
              "formation: {pinned_agents: [4]}\n"),
    yaml_case("unreachable", "a follower no information reaches",
              CUSTOM3 + "graph: custom, adjacency: [[0, 0, 0], [1, 0, 0], [0, 0, 0]]}\n"),
    yaml_case("random-range", "an empty random-mass interval",
              "uncertainty: {random_mass: [0.3, 0.1]}\n"),
    yaml_case("negative-mass", "uncertainties that make a mass negative",
              "uncertainty: {mass: -0.5, per_agent_mass: [0, 0, -0.6]}\n"),
    yaml_case("vehicle-unknown", "an unknown vehicle parameter",
              "vehicle: {overrides: {masss_kg: 1.5}}\n"),
    yaml_case("vehicle-negative", "a negative vehicle inertia",
              "vehicle: {overrides: {inertia_kgm2: [0.02, -0.02, 0.03]}}\n"),
    yaml_case("sinusoids-altitude", "a sinusoids leader without its altitude axis",
              "leader: {type: sinusoids, axes: {x: {offset: 1}}}\n"),
    yaml_case("not-multiple", "a record period that is not a multiple of the step",
              "duration_s: 1\nrecord_period_s: 0.0015\n"),
    yaml_case("record-below-step", "a record period of 1 ns, far below the step (refused for "
              "the grid, not for the memory it would take)",
              "duration_s: 1\nrecord_period_s: 1.0e-9\n"),
    yaml_case("solve-diverges", "a graph on which the neighbour solve cannot converge",
              "formation: {shape: polygon, n_agents: 100, radius_m: 20, graph: ring}\n"
              "controller_options: {abrinftsmc: {formation_reference: consensus, "
              "neighbour_acceleration: solve}}\n"),
    yaml_case("burst-too-short", "a Gilbert-Elliott loss rate its bursts cannot give",
              "network: {loss: {model: gilbert-elliott, rate: 0.9, mean_burst_length: 2}}\n"),
    yaml_case("schedule-cut", "a scheduled graph that cuts a follower off",
              "network: {schedule: [{from_s: 5, adjacency: [[0, 0, 0], [1, 0, 0], [0, 0, 0]]}]}\n"),
    yaml_case("loss-relay-drop", "losing a relay whose receivers then hear nobody",
              "faults: {agents_lost: [{agent: 2, at_s: 10, neighbours: drop}]}\n"),
    yaml_case("land-no-ground", "a lost follower that lands with no ground",
              "faults: {agents_lost: [{agent: 3, at_s: 10, fate: land}]}\n"),
    yaml_case("rotor-twice", "two faults on one rotor",
              "faults: {rotors: [{agent: 1, rotor: 2, from_s: 1}, {agent: 1, rotor: 2, from_s: 5}]}"
              "\n"),
    yaml_case("below-ground", "a follower that starts below the ground",
              "ground: {height_m: 0.5}\n"),
    # --- resources ---
    yaml_case("huge-duration", "a duration of 10^9 s", "duration_s: 1.0e+9\n"),
    yaml_case("tiny-dt", "a step of 0.1 µs, recorded every step",
              "duration_s: 100\ndt_s: 1.0e-7\nrecord_period_s: 1.0e-7\n"),
    yaml_case("wind-rate", "a wind sample period of 1 ns",
              "disturbances: {wind: {sample_period_s: 1.0e-9}}\n"),
    yaml_case("wind-rate-absurd", "a wind sample period of 10^-300 s (the sizes in powers of "
              "ten)", "disturbances: {wind: {sample_period_s: 1.0e-300}}\n"),
    yaml_case("many-agents", "a million followers",
              "formation: {shape: grid, n_agents: 1000000, graph: grid, spacing_m: 3}\n"),
    yaml_case("too-many-steps", "more steps than a run can count",
              "duration_s: 1.0e+20\nrecord_period_s: 1.0e+19\n"),
    # --- command line ---
    Case("empty-controller", "an empty controller name",
         run("paper-s1", "--controller", "", "--out", "out"), 2, shown="`--controller ''`"),
    Case("unknown-controller", "an unknown controller", run("paper-s1", "--controller", "nope"), 2),
    Case("negative-duration", "a negative duration", run("paper-s1", "--duration", "-3"), 2),
    Case("inf-duration", "an infinite duration", run("paper-s1", "--duration", "inf"), 2),
    Case("huge-seed", "a seed of 2^64", run("paper-s1", "--seed", str(2**64)), 2),
    Case("negative-seed", "a negative seed", run("paper-s1", "--seed", "-1"), 2),
    Case("bad-number", "a word where a number is expected",
         run("paper-s1", "--duration", "ten"), 2),
    Case("unknown-option", "an option that does not exist", run("paper-s1", "--durration", "1"), 2),
    Case("missing-argument", "no scenario", run(), 2),
    Case("unknown-command", "a command that does not exist", ("fly", "paper-s1"), 2),
    Case("compare-unknown", "compare with an unknown controller",
         ("compare", "paper-s1", "--controllers", "abrinftsmc,nope", "--out", "out"), 2),
    Case("compare-none", "compare with an empty controller list",
         ("compare", "paper-s1", "--controllers", ",", "--out", "out"), 2),
    # --- output directories ---
    Case("out-occupied", "an existing, non-empty --out without --force",
         run("paper-s1", "--out", "taken", "--duration", "1"), 2, {"taken/keep.txt": "precious"},
         shown="`taken/keep.txt` exists"),
    Case("out-file", "--out names a file", run("paper-s1", "--out", "notes.txt"), 2,
         {"notes.txt": "notes"}, shown="`notes.txt` is a file"),
    Case("out-cwd", "--force on the folder the command runs in",
         run("paper-s1", "--out", ".", "--force", "--duration", "1"), 2,
         {"work/keep.txt": "precious"}, shown="run inside `work/`", cwd="work"),
    Case("out-foreign", "--force on a folder that quadswarm did not write",
         run("paper-s1", "--out", "project", "--force", "--duration", "1"), 2,
         {"project/notes.txt": "precious"}, shown="`project/notes.txt` exists"),
    Case("out-dangling", "--out is a symbolic link to nothing",
         run("paper-s1", "--out", "latest", "--duration", "1"), 2, links={"latest": "gone"},
         shown="`latest` → `gone`, which does not exist"),
    # --- file system ---
    Case("parent-file", "a folder on the --out path is a file",
         run("paper-s1", "--out", "notes.txt/run"), 74, {"notes.txt": "notes"},
         shown="`notes.txt` is a file"),
    Case("permission", "no permission to write beside --out",
         run("paper-s1", "--out", "locked/run"), 74, {"locked/.keep": ""}, fault="permission",
         shown="`locked/` is mode 555 (simulated when the tests run as root)"),
    Case("read-only", "a read-only file system",
         run("paper-s1", "--out", "disk/run", "--duration", "1"), 74, fault="readonly",
         shown="`disk/` is a read-only tmpfs"),
    Case("disk-full", "a full disk (while writing the results)",
         run("paper-s1", "--out", "disk/run", "--duration", "20", "--no-plots"), 74,
         fault="full", shown="`disk/` is a 512 KiB tmpfs"),
    # --- runs that go wrong, valid input ---
    Case("diverged", "a run that diverges (results written)",
         run("paper-s1", "--controller", "abrinftsmc-literal", "--duration", "3", "--no-plots",
             "--out", "lit"), 1, output="lit"),
    yaml_case("collision", "two followers with the same offset (a warning; the run goes on)",
              CUSTOM3.replace("[2, 0, 0]", "[0, 2, 0]") + "graph: chain}\n",
              "--duration", "1", "--no-plots", status=0),
    # --- sweeps (all refused before any run starts) ---
    Case("sweep-unknown", "a sweep that is neither a shipped study nor a file",
         ("sweep", "paper-s3-robustness"), 2),
    sweep_case("sweep-unknown-path", "a misspelt path to vary",
               "vary: {vehicle.mass_factr: {uniform: [0.7, 1.3]}}\n"),
    sweep_case("sweep-negative-width", "a uniform distribution with a negative width",
               "vary: {disturbances.wind.dryden.w20_mps: {uniform: [10, 2]}}\n"),
    sweep_case("sweep-empty-grid", "an empty grid axis",
               "grid: {disturbances.wind.dryden.w20_mps: []}\n"),
    sweep_case("sweep-cannot-vary", "a field that cannot vary (the seed)",
               "vary: {seed: {choice: [1, 2]}}\n"),
    sweep_case("sweep-refused-value", "a grid value the scenario refuses",
               "grid: {disturbances.wind.dryden.w20_mps: [5, -1]}\n"),
    sweep_case("sweep-quoted-number", "a quoted master seed", "seed: '5'\n"),
    Case("sweep-out-occupied", "a sweep into a folder that holds something else",
         ("sweep", "spec.yaml", "--out", "taken"), 2,
         {"spec.yaml": SWEEP, "taken/keep.txt": "precious"}, shown="`taken/keep.txt` exists"),
    Case("sweep-read-only", "a sweep onto a read-only file system",
         ("sweep", "spec.yaml", "--out", "disk/sweep"), 74, {"spec.yaml": SWEEP},
         fault="readonly", shown="`disk/` is a read-only tmpfs"),
    Case("sweep-workers-scheduler", "--workers with --scheduler",
         ("sweep", "spec.yaml", "--workers", "2", "--scheduler", "tcp://127.0.0.1:8786"), 2,
         {"spec.yaml": SWEEP}),
]


# --- running a case ---------------------------------------------------------------------------

def _unshare_ok() -> bool:
    if shutil.which("unshare") is None or sys.platform != "linux":
        return False
    with tempfile.TemporaryDirectory() as d:
        r = subprocess.run(["unshare", "-rm", "sh", "-c", f"mount -t tmpfs none {d}"],
                           capture_output=True)
    return r.returncode == 0


UNSHARE = _unshare_ok()


def _files(base: Path, files: dict[str, str | bytes]) -> None:
    for name, text in files.items():
        path = base / name
        path.parent.mkdir(parents=True, exist_ok=True)
        (path.write_bytes if isinstance(text, bytes) else path.write_text)(text)


def _tree(base: Path) -> dict[str, bytes | None]:
    return {str(p.relative_to(base)): (p.read_bytes() if p.is_file() else None)
            for p in sorted(base.rglob("*"))}


def _in_process(case: Case, cwd: Path, capsys, monkeypatch) -> tuple[int, str, str]:
    if case.fault == "permission":
        os.chmod(cwd / "locked", 0o555)
        if os.geteuid() == 0:  # root writes anyway: give what a user gets
            def refuse(*_args, dir=None, **_kwargs):
                raise PermissionError(errno.EACCES, "Permission denied", dir)
            monkeypatch.setattr(tempfile, "mkdtemp", refuse)
    monkeypatch.chdir(cwd)
    handlers = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    capsys.readouterr()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("default")
            status = cli.main(list(case.argv))
    finally:
        for s, h in handlers.items():
            signal.signal(s, h)
        os.chmod(cwd / "locked", 0o755) if case.fault == "permission" else None
    out, err = capsys.readouterr()
    return status, out, err


def _in_tmpfs(case: Case, cwd: Path) -> tuple[int, str, str]:
    if not UNSHARE:
        pytest.skip("needs unshare -rm and a tmpfs mount (Linux user namespaces)")
    (cwd / "disk").mkdir()
    options = "ro" if case.fault == "readonly" else "size=512k"
    command = (f"mount -t tmpfs -o {options} tmpfs disk && exec {shlex.quote(sys.executable)} "
               f"-m quadswarm {shlex.join(case.argv)}")
    env = {**os.environ, "MPLBACKEND": "Agg", "QUADSWARM_MEMORY_LIMIT": "8G"}
    r = subprocess.run(["unshare", "-rm", "sh", "-c", command], cwd=cwd, env=env,
                       capture_output=True, text=True, timeout=600)
    return r.returncode, r.stdout, r.stderr


MESSAGES: dict[str, str] = {}


@pytest.mark.parametrize("case", CASES, ids=[c.key for c in CASES])
def test_case_gives_one_line(case: Case, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("QUADSWARM_MEMORY_LIMIT", "8G")  # the same message on every machine
    monkeypatch.setenv("MPLBACKEND", "Agg")
    _files(tmp_path, case.files)
    for name, destination in case.links.items():
        (tmp_path / name).symlink_to(destination)
    before = _tree(tmp_path)
    cwd = tmp_path / case.cwd
    if case.fault in ("readonly", "full"):
        status, out, err = _in_tmpfs(case, cwd)
    else:
        status, out, err = _in_process(case, cwd, capsys, monkeypatch)
    # a notice that the loop is compiled once (a fresh cache) is not part of the message
    lines = [x for x in err.strip().splitlines() if not x.startswith("quadswarm: compiling")]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    assert status == case.status, err
    kind = {0: "warning", 1: "run diverged"}.get(case.status, "error")
    assert lines[0].startswith(f"quadswarm: {kind}: "), lines[0]
    after = _tree(tmp_path)
    if case.status in (0, 1):  # valid input: the run is written, whole
        out_dir = tmp_path / (case.output or "out")
        assert (out_dir / "metrics.json").is_file() and (out_dir / "timeseries.nc").is_file()
        assert "results in" in out
        after = {k: v for k, v in after.items() if not k.startswith(out_dir.name)}
    else:
        after = {k: v for k, v in after.items() if k != "disk"}
    assert after == before, "files were added, changed or removed"
    MESSAGES[case.key] = lines[0]


API_CASES = [c for c in CASES if c.argv == run("bad.yaml", "--out", "out") and c.status == 2]


@pytest.mark.parametrize("case", API_CASES, ids=[c.key for c in API_CASES])
def test_the_api_raises_the_same_message(case: Case, tmp_path, monkeypatch):
    import quadswarm
    from quadswarm.errors import InputError

    monkeypatch.setenv("QUADSWARM_MEMORY_LIMIT", "8G")
    monkeypatch.chdir(tmp_path)
    _files(tmp_path, case.files)
    with pytest.raises(InputError) as info:
        quadswarm.run("bad.yaml")
    assert isinstance(info.value, ValueError)
    if case.key in MESSAGES:
        assert MESSAGES[case.key] == f"quadswarm: error: {info.value}"


# --- the page ---------------------------------------------------------------------------------

HEAD = """\
# Errors: every bad input and fault, its message and exit status

Anything a user can get wrong, or the machine can refuse, ends in **one line on stderr** and a
documented **exit status**; the Python API raises the same message as an exception of
`quadswarm.errors` (`InputError` is a `ValueError`, `StorageError` an `OSError`, `Interrupted`
a `KeyboardInterrupt`). Nothing is left half written: a result directory is filled as a
hidden temporary sibling and moved into place at the end, so a failed command leaves `--out`
as it was. A figure that cannot be drawn is a warning (`figure not drawn: NAME (the error)`):
the data and the other figures are written.

| exit status | meaning | exception |
|---|---|---|
| 0 | done (a warning, if any, is one line on stderr) | – |
| 1 | the run diverged: its results are written; the line says when, which agent | – |
| 2 | bad input, or a run too large for the memory | `InputError`, `ResourceError` |
| 74 | the file system refuses: read-only, full, a file on the path, permission | `StorageError` |
| 130, 143 | interrupted by Ctrl-C (SIGINT), by SIGTERM | `Interrupted` |
| 141 | the reader of standard output has gone (piped into `head`): nothing said | – |
| 70 | an internal error (a bug); `QUADSWARM_DEBUG=1` shows the traceback | – |

Scenario errors are `ScenarioError`s, an `InputError`.

The memory a run needs is estimated before anything large is allocated
(`quadswarm.resources`); the limit is `$QUADSWARM_MEMORY_LIMIT` (`8G`, `512M`, bytes) or 80 %
of the available memory. The table below was made with `QUADSWARM_MEMORY_LIMIT=8G`.

## The cases

Generated by `tests/test_errors.py`, which runs every row as written (in a folder holding the
files shown) and checks the line, the exit status, and that no file was added, changed or
left behind; `QUADSWARM_UPDATE_DOCS=1 python -m pytest tests/test_errors.py` rewrites it. The
read-only and full-disk rows run in a user and mount namespace with a small tmpfs.

| # | case | input | command | exit | stderr |
|---|---|---|---|---|---|
"""

TAIL = """
## Interrupts

Ctrl-C (SIGINT) and SIGTERM stop a command: the simulation returns what it computed with status
`interrupted` and the command exits with 130 (SIGINT) or 143 (SIGTERM) after one line,

```text
quadswarm: interrupted: paper-s1 / abrinftsmc: <the run's message>; what was computed is in
runs/x (marked incomplete)
```

(one line; wrapped here).

The output directory then holds what was computed (`timeseries.nc`, `metrics.json` with status
`interrupted`, `scenario.yaml`, no figures) and an `INCOMPLETE` file saying why. An interrupt
before anything was computed leaves `--out` as it was
(`quadswarm: interrupted: interrupted (Ctrl-C); runs/x: left as it was`). Temporary files and
folders are removed on the way out, SIGTERM included. `tests/test_interrupts.py` checks this.
A signal that comes while Python runs a garbage-collection callback or a finalizer (where
Python drops the exception a handler raises, as it happened under Dask) is delivered again
50 ms later instead of being lost (`tests/test_result_dirs.py`). While the command starts (it
imports its libraries for a few seconds) a signal ends it with `quadswarm: interrupted: SIGINT
while starting` (or `SIGTERM`), and once the command is done (its last line printed) a signal
no longer changes its exit status. The worker processes of `compare`, `reproduce` and the loop
compilation ignore Ctrl-C and SIGTERM (the terminal's Ctrl-C reaches them too); the command
ends them.

`quadswarm sweep` writes its `--out` chunk by chunk instead, each file atomically, so that an
interrupted sweep can be resumed: it exits with 130 or 143 after one line such as
`quadswarm: interrupted: 3 of 10 chunks are saved in sweeps/mine; rerun with --resume to
compute the rest`, and with 1 when some chunks failed (the others are saved;
`tests/test_sweep_cluster.py` checks SIGTERM and SIGKILL, [sweeps.md](sweeps.md)).
"""


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def _shown(case: Case) -> str:
    if case.shown is not None:
        return case.shown
    parts = []
    for name, text in case.files.items():
        body = text if isinstance(text, str) else repr(text)
        parts.append(f"`{name}`: `{' ⏎ '.join(body.strip().splitlines())}`")
    return "; ".join(parts) or "–"


def render(messages: dict[str, str]) -> str:
    rows = []
    for k, case in enumerate(CASES, start=1):
        argv = " ".join(shlex.quote(a) for a in case.argv)
        message = messages.get(case.key, "(not run)")
        rows.append(f"| {k} | {_cell(case.what)} | {_cell(_shown(case))} | "
                    f"`quadswarm {_cell(argv)}` | {case.status} | `{_cell(message)}` |")
    return HEAD + "\n".join(rows) + "\n" + TAIL


def _documented() -> dict[str, str]:
    """The messages the page states now, by case key (for rows that could not run here)."""
    out = {}
    text = DOC.read_text(encoding="utf-8") if DOC.exists() else ""
    table = text.partition("## The cases")[2].partition("## Interrupts")[0]
    for line in table.splitlines():
        number = line.split("|")[1].strip() if line.startswith("| ") else ""
        if number.isdigit() and 1 <= int(number) <= len(CASES) and line.endswith("` |"):
            out[CASES[int(number) - 1].key] = line.rsplit("`", 2)[-2].replace("\\|", "|")
    return out


def test_page_is_current():
    """docs/errors.md equals the rendering of the messages observed above (rows that could
    not run here keep the page's text)."""
    assert len({c.key for c in CASES}) == len(CASES) >= 40
    messages = {**_documented(), **MESSAGES}
    text = render(messages)
    if os.environ.get("QUADSWARM_UPDATE_DOCS"):
        DOC.write_text(text, encoding="utf-8")
    assert DOC.read_text(encoding="utf-8") == text, (
        "docs/errors.md is stale: QUADSWARM_UPDATE_DOCS=1 python -m pytest tests/test_errors.py")
