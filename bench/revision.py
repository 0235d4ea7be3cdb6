"""The source tree of another git revision, for benchmarks that compare against it."""

from __future__ import annotations

import os
import subprocess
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


def print_table(command: str, header: Sequence[str], rows: Sequence[str]) -> None:
    """The command that measured (with the CPU count), then a Markdown table: ``header``, and
    ``rows`` already formatted as table lines."""
    print(f"`{command}`, {os.cpu_count()} CPUs\n")
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    print("\n".join(rows))
