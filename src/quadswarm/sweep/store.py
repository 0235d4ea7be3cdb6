"""A sweep's output directory: ``manifest.json`` and the Parquet dataset ``runs/``, one file per
finished chunk (``runs/chunk-000042.parquet``), each written atomically.

A chunk file is there completely or not at all, so an interrupted sweep (Ctrl-C, SIGTERM,
SIGKILL, a lost worker) loses no finished chunk and leaves no half-written one; resuming
recomputes exactly the chunks that are missing (or unreadable) and refuses a spec whose hash
differs from the manifest's.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import re
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from ..results import atomic_path, package_version, write_json
from ..tidy import SUMMARY_METRICS
from .spec import Study, SweepError

__all__ = ["MANIFEST", "Store", "read_table"]

MANIFEST = "manifest.json"
FORMAT = "quadswarm-sweep/1"
_CHUNK = re.compile(r"chunk-(\d{6})\.parquet")
_LEADING = ["run", "sample", "seed", "controller", "cell"]
_STATUS = ["status", "message", "diverged_at_s", "diverged_agent"]
_MANIFEST_FIELDS = {"spec_hash": str, "spec": dict, "n_runs": int, "chunk_size": int,
                    "n_chunks": int, "quadswarm_version": str, "sessions": list}


class Store:
    """The files of one sweep in ``out``."""

    def __init__(self, out: str | Path) -> None:
        self.out = Path(out)
        self.runs_dir = self.out / "runs"

    @property
    def manifest_path(self) -> Path:
        """``out/manifest.json``."""
        return self.out / MANIFEST

    def open(self, study: Study, resume: bool) -> tuple[Study, set[int]]:
        """Start a new sweep in an empty (or absent) ``out``, or with ``resume`` continue the one
        there (refused where there is none); returns the study (with the chunk size of the
        manifest when resuming) and the chunks already done."""
        if self.manifest_path.is_file():
            if not resume:
                raise SweepError(f"{self.out} holds a sweep already: --resume continues it, or "
                                 "choose another --out")
            manifest = self.manifest()
            if manifest["spec_hash"] != study.spec_hash() or manifest["n_runs"] != study.n_runs:
                raise SweepError(
                    f"{self.out}: the spec changed since this sweep was started (hash "
                    f"{manifest['spec_hash'][:12]} in the manifest, "
                    f"{study.spec_hash()[:12]} now); --resume refuses: choose another --out")
            if manifest["quadswarm_version"] != package_version():
                raise SweepError(
                    f"{self.out}: this sweep was started with quadswarm "
                    f"{manifest['quadswarm_version']}, this is {package_version()}: --resume "
                    "refuses to mix their results; choose another --out")
            spec = study.spec.model_copy(update={"chunk_size": manifest["chunk_size"]})
            study = dataclasses.replace(study, spec=spec)
        elif resume:  # a mistyped --out would start hours of work in the wrong place
            raise SweepError(f"{self.out}: nothing to resume (no {MANIFEST}); run without "
                             "--resume to start the sweep there")
        elif self.out.exists() and (not self.out.is_dir() or any(self.out.iterdir())):
            raise SweepError(f"output {self.out} exists and is not an empty directory or a "
                             f"sweep (no {MANIFEST})")
        else:
            self.runs_dir.mkdir(parents=True, exist_ok=True)
            write_json(self._new_manifest(study), self.manifest_path)
        self.runs_dir.mkdir(parents=True, exist_ok=True)
        for stale in self.runs_dir.glob(".chunk-*.tmp"):  # left by a killed writer
            stale.unlink(missing_ok=True)
        return study, self.done()

    def _new_manifest(self, study: Study) -> dict[str, Any]:
        return {
            "format": FORMAT, "name": study.spec.name, "source": study.source,
            "spec_hash": study.spec_hash(), "spec": study.spec.model_dump(mode="json"),
            "base_scenario_yaml": study.base.to_yaml(), "controllers": list(study.controllers),
            "n_runs": study.n_runs, "chunk_size": study.spec.chunk_size,
            "n_chunks": study.n_chunks, "quadswarm_version": package_version(),
            "created_utc": _now(), "sessions": [],
        }

    def manifest(self) -> dict[str, Any]:
        """The manifest; :class:`SweepError` when it cannot be read."""
        try:
            data = json.loads(self.manifest_path.read_text())
        except (OSError, ValueError) as exc:
            raise SweepError(f"{self.manifest_path}: cannot read the manifest ({exc})") from None
        if not isinstance(data, dict) or data.get("format") != FORMAT:
            raise SweepError(f"{self.manifest_path}: not a {FORMAT} manifest")
        wrong = [k for k, kind in _MANIFEST_FIELDS.items() if not isinstance(data.get(k), kind)
                 or (kind is int and (isinstance(data[k], bool) or data[k] < 1))]
        if wrong:
            raise SweepError(f"{self.manifest_path}: a damaged manifest ({', '.join(wrong)} "
                             "missing or of the wrong type); choose another --out")
        return data

    def discard(self) -> None:
        """Remove the manifest and the empty ``runs/`` of a sweep that computed nothing (and
        ``out`` itself when that leaves it empty)."""
        if self.done():
            return
        self.manifest_path.unlink(missing_ok=True)
        for folder in (self.runs_dir, self.out):
            with contextlib.suppress(OSError):
                folder.rmdir()  # only if empty

    def add_session(self, session: dict[str, Any]) -> None:
        """Append one session's record (computed chunks, wall time, cluster) to the manifest."""
        manifest = self.manifest()
        manifest["sessions"].append({**session, "finished_utc": _now()})
        write_json(manifest, self.manifest_path)

    def chunk_path(self, k: int) -> Path:
        """The file of chunk ``k``."""
        return self.runs_dir / f"chunk-{k:06d}.parquet"

    def done(self) -> set[int]:
        """Chunks whose file is there, readable and complete (in the manifest's chunking)."""
        manifest = self.manifest()
        size, n_runs = manifest["chunk_size"], manifest["n_runs"]
        out = set()
        for path in self.runs_dir.glob("chunk-*.parquet"):
            m = _CHUNK.fullmatch(path.name)
            k = int(m.group(1)) if m else -1
            if not 0 <= k * size < n_runs:
                continue
            try:  # read in full: a damaged page is found here (checksums), not when needed
                runs = _read_chunk(path).column("run").to_pylist()
                complete = runs == list(range(k * size, min(n_runs, (k + 1) * size)))
            except (OSError, KeyError, pa.ArrowException):
                complete = False
            if complete:
                out.add(k)
        return out

    def write_chunk(self, k: int, rows: list[dict[str, Any]], info: dict[str, Any]) -> Path:
        """Write chunk ``k`` atomically; ``info`` (wall time, worker) goes into the file's
        metadata, not into the table (the table holds only what the runs define)."""
        size, n_runs = self.manifest()["chunk_size"], self.manifest()["n_runs"]
        if [r["run"] for r in rows] != list(range(k * size, min(n_runs, (k + 1) * size))):
            raise SweepError(f"chunk {k} came back with the rows of other runs (another sweep of "
                             "this spec on the scheduler?); it was not saved")
        frame = pd.DataFrame(rows)
        frame["diverged_agent"] = frame["diverged_agent"].astype("Int64")
        table = pa.Table.from_pandas(frame, preserve_index=False)
        meta = {**(table.schema.metadata or {}), b"quadswarm": json.dumps(info).encode()}
        target = self.chunk_path(k)
        with atomic_path(target) as tmp:
            pq.write_table(table.replace_schema_metadata(meta), tmp, write_page_checksum=True)
        return target

    def chunk_info(self, k: int) -> dict[str, Any]:
        """The metadata written with chunk ``k``."""
        meta = pq.read_schema(self.chunk_path(k)).metadata or {}
        return json.loads(meta.get(b"quadswarm", b"{}"))

    def read(self) -> pd.DataFrame:
        """The table of every finished chunk, one row per run, sorted by run index (columns
        of different chunks are united: a column one chunk lacks is missing there)."""
        frames = [_read_chunk(self.chunk_path(k)).to_pandas() for k in sorted(self.done())]
        if not frames:
            return pd.DataFrame(columns=_LEADING + _STATUS)
        table = pd.concat(frames, ignore_index=True).sort_values("run", ignore_index=True)
        spec = self.manifest()["spec"]
        paths = [*spec["grid"], *spec["vary"]]
        varied = [c for p in paths for c in sorted(table.columns, key=_natural)
                  if c == p or c.startswith(p + "[")]
        first = [*_LEADING, *varied, *_STATUS]
        summaries = [c for c in SUMMARY_METRICS if c in table.columns]
        rest = sorted((c for c in table.columns if c not in first and c not in summaries),
                      key=_natural)
        return table[first + summaries + rest]


def _read_chunk(path: Path) -> pa.Table:
    """A chunk file, its pages checked against their CRC-32 checksums (written with each)."""
    return pq.read_table(path, page_checksum_verification=True)


def read_table(out: str | Path) -> pd.DataFrame:
    """The table of the sweep in ``out`` (finished chunks only), one row per run."""
    return Store(out).read()


def _natural(name: str) -> list[Any]:
    """Sort key that orders ``x[2]`` before ``x[10]`` and agent ``2`` before ``10``."""
    return [(int(t), "") if t.isdigit() else (-1, t) for t in re.split(r"(\d+)", name)]


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")
