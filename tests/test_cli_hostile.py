"""The command line against a hostile user: the current directory as --out, a reader of
standard output that has gone, QUADSWARM_DEBUG=0."""

import os
import subprocess
import sys

import pytest


def cli(*args, cwd=None, stdout=subprocess.PIPE, env=None):
    full = {k: v for k, v in os.environ.items() if k != "QUADSWARM_DEBUG"}
    full |= {"MPLBACKEND": "Agg", **(env or {})}
    return subprocess.run([sys.executable, "-m", "quadswarm", *args], stdout=stdout,
                          stderr=subprocess.PIPE, text=True, cwd=cwd, env=full, timeout=600)


@pytest.mark.parametrize("out", ["", ".", "ABSOLUTE"])
def test_out_the_empty_current_directory_is_refused_before_the_run(tmp_path, out):
    """Replaced, the folder the shell is in would vanish under it (its listing empty, the
    results elsewhere); "." failed only after the whole run, with "PosixPath('.') has an
    empty name", and threw the results away."""
    work = tmp_path / "work"
    work.mkdir()
    out = str(work) if out == "ABSOLUTE" else out
    r = cli("run", "paper-s1", "--duration", "0.05", "--no-plots", "--out", out, cwd=work)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "holds the current directory" in lines[0], r.stderr
    assert "compiling" not in r.stderr and "Traceback" not in r.stderr
    assert list(work.iterdir()) == [] and sorted(p.name for p in tmp_path.iterdir()) == ["work"]


@pytest.mark.parametrize("args", [("scenarios",), ("controllers",), ("run", "-h"),
                                  ("--version",)])
def test_a_reader_that_has_gone_ends_quietly_with_141(args):
    """``quadswarm scenarios | head -0``: no "cannot write ?: Broken pipe" (status 74, as if
    the disk refused) and no exit status 1 (a diverged run): the shell's 141, nothing said."""
    read, write = os.pipe()
    os.close(read)
    try:
        r = cli(*args, stdout=write)
    finally:
        os.close(write)
    assert (r.returncode, r.stderr) == (141, "")


def test_a_broken_pipe_after_a_run_keeps_its_results(tmp_path):
    out = tmp_path / "piped"
    read, write = os.pipe()
    os.close(read)
    try:
        r = cli("run", "paper-s1", "--duration", "0.05", "--no-plots", "--out", str(out),
                stdout=write)
    finally:
        os.close(write)
    assert r.returncode == 141 and "Broken pipe" not in r.stderr, r.stderr
    assert (out / "metrics.json").is_file()


@pytest.mark.parametrize("value", ["0", ""])
def test_quadswarm_debug_0_is_off(value):
    """``QUADSWARM_DEBUG=0`` meant "on" (any non-empty value did): a traceback instead of the
    one line; the other QUADSWARM_ switches read 0 as off."""
    r = cli("run", "no-such-scenario", env={"QUADSWARM_DEBUG": value})
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr


@pytest.mark.parametrize("command", ["run", "compare"])
def test_an_empty_scenario_is_named_as_such(command, tmp_path):
    """``quadswarm run ""`` said ".: is a directory, not a scenario file" (Path("") is ".")."""
    r = cli(command, "", cwd=tmp_path)
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert "SCENARIO is empty" in r.stderr and "directory" not in r.stderr


def test_a_usage_error_without_context_points_to_its_command_help():
    """``--force=1`` is refused by the parser before the command's context exists: the line
    pointed to ``quadswarm -h``, whose help does not list --force."""
    r = cli("run", "paper-s1", "--force=1")
    assert r.returncode == 2 and r.stderr.strip().endswith("(see: quadswarm run -h)"), r.stderr


def test_reproduce_without_plots_does_not_announce_figures(tmp_path):
    """``reproduce --no-plots`` said "runs, tables and figures in ..." of folders without one
    figure."""
    out = tmp_path / "repro"
    r = cli("reproduce", "--scenarios", "paper-s1", "--no-plots", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert f"paper-s1: runs, tables in {out / 'paper-s1'}" in r.stdout
    assert "figures" not in r.stdout and not list(out.rglob("*.png"))


def test_a_reader_of_stderr_that_has_gone_does_not_lose_a_compare(tmp_path):
    """``compare ... 2>&1 >/dev/null | head -0``: rich's console ended the process with status
    1 when its progress bar met the broken pipe, and the staged comparison was removed."""
    out = tmp_path / "cmp"
    read, write = os.pipe()
    os.close(read)
    try:
        r = subprocess.run([sys.executable, "-m", "quadswarm", "compare", "paper-s1",
                            "--controllers", "pid", "--duration", "0.05", "--no-plots",
                            "--out", str(out)], stdout=subprocess.DEVNULL, stderr=write,
                           env={**os.environ, "MPLBACKEND": "Agg"}, timeout=600)
    finally:
        os.close(write)
    assert (out / "comparison.json").is_file(), r.returncode
