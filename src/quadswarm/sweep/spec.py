"""Sweep specs: validated YAML (pydantic) naming a base scenario, the controllers, grid axes and
random variations of any scenario field by its dotted path (every field: ``docs/sweeps.md``).

:func:`load_spec` turns a spec into a :class:`Study`: the base scenario resolved, the grid
expanded, and every path checked against the scenario's fields, with one-line errors
(:class:`SweepError`) before any run starts. A study's runs are numbered; run ``r`` is
controller ``c``, grid cell ``g`` and sample ``s`` with ``r = (c * n_cells + g) * runs + s``.
"""

from __future__ import annotations

import functools
import hashlib
import itertools
import json
import math
import numbers
import types
import typing
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from ..config import (
    Scenario,
    ScenarioError,
    describe_errors,
    load_scenario,
    parse_yaml,
    yaml_descriptions,
)
from ..controllers import get_controller
from ..dotted import split_path
from ..tidy import SUMMARY_METRICS

__all__ = ["Distribution", "GridRange", "KeepRule", "Study", "SweepError", "SweepSpec",
           "list_studies", "load_spec"]

FIXED_FIELDS = {
    "name": "it is a label",
    "description": "it is a label",
    "seed": "the sweep derives every run's seed from its master seed (the spec's 'seed')",
    "controller": "list the controllers under 'controllers'",
}
"""Scenario fields a sweep cannot vary, and why."""


class SweepError(ScenarioError):
    """A sweep spec or output directory that cannot be used; the message is one line."""


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class Distribution(_Model):
    """A random variation: exactly one of ``uniform``, ``normal``, ``log_uniform``, ``choice``."""

    uniform: tuple[Any, Any] | None = None
    normal: tuple[Any, Any] | None = None
    log_uniform: tuple[Any, Any] | None = None
    choice: Annotated[list[Any], Field(min_length=1)] | None = None
    per_agent: bool = False
    apply: Literal["set", "add", "scale", "rotate_z_deg"] = "set"

    @model_validator(mode="after")
    def _one_kind(self) -> Distribution:
        kinds = [k for k in ("uniform", "normal", "log_uniform", "choice")
                 if getattr(self, k) is not None]
        if len(kinds) != 1:
            raise ValueError("give exactly one of uniform, normal, log_uniform, choice"
                             + (f" (got {', '.join(kinds)})" if kinds else ""))
        if self.choice is None:
            a, b = self._parameters()
            if self.apply == "rotate_z_deg" and a.ndim:
                raise ValueError("apply rotate_z_deg draws one angle [deg]: give scalars")
            if self.uniform is not None and np.any(b < a):
                raise ValueError(f"uniform {list(self.uniform)}: high < low (negative width)")
            with np.errstate(over="ignore"):
                if self.uniform is not None and not np.all(np.isfinite(b - a)):
                    raise ValueError(f"uniform {list(self.uniform)}: the width high - low "
                                     "overflows a double")
            if self.normal is not None and np.any(b < 0):
                raise ValueError(f"normal {list(self.normal)}: std < 0 (negative width)")
            if self.log_uniform is not None and not (np.all(a > 0) and np.all(b >= a)):
                raise ValueError(f"log_uniform {list(self.log_uniform)}: needs "
                                 "0 < low <= high")
        elif self.apply not in ("set",):
            raise ValueError("a choice is set as drawn (apply: set)")
        return self

    @property
    def kind(self) -> str:
        """The distribution's name."""
        return next(k for k in ("uniform", "normal", "log_uniform", "choice")
                    if getattr(self, k) is not None)

    def _parameters(self) -> tuple[np.ndarray, np.ndarray]:
        pair = getattr(self, self.kind)
        try:
            if not all(map(_numbers, pair)):  # "5" or true would convert to a float
                raise TypeError
            a, b = np.broadcast_arrays(np.asarray(pair[0], float), np.asarray(pair[1], float))
        except (TypeError, ValueError):
            raise ValueError(f"{self.kind}: the two parameters must be numbers or lists of "
                             "numbers of one shape") from None
        if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
            raise ValueError(f"{self.kind}: parameters must be finite")
        return a, b

    def draw(self, rng: np.random.Generator, n_agents: int) -> Any:
        """One draw (a list of ``n_agents`` draws with ``per_agent``), as plain Python values."""
        lead = (n_agents,) if self.per_agent else ()
        if self.choice is not None:
            k = rng.integers(len(self.choice), size=lead or None)
            return [self.choice[i] for i in k] if self.per_agent else self.choice[int(k)]
        a, b = self._parameters()
        size = lead + a.shape
        if self.uniform is not None:
            x = rng.uniform(a, b, size)
        elif self.normal is not None:
            x = rng.normal(a, b, size)
        else:
            x = np.exp(rng.uniform(np.log(a), np.log(b), size))
        return np.asarray(x).tolist()


def _numbers(value: Any) -> bool:
    """Whether ``value`` is a number or a (nested) list of numbers, booleans excluded."""
    if isinstance(value, list | tuple):
        return all(map(_numbers, value))
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


MAX_AXIS_VALUES = 10_000
"""Values on one grid axis, at most."""
MAX_CELLS = 100_000
"""Grid cells of a study, at most (each is checked before any run)."""
MAX_RUNS = 10_000_000
"""Runs of a study, at most (months of computing on a cluster of a hundred cores)."""


class GridRange(_Model):
    """Evenly spaced grid values from ``start`` to ``stop`` (both included): ``num`` values or
    a ``step``."""

    start: float
    stop: float
    num: int | None = Field(None, ge=1)
    step: float | None = Field(None, gt=0)

    @model_validator(mode="after")
    def _one_spacing(self) -> GridRange:
        if (self.num is None) == (self.step is None):
            raise ValueError("give exactly one of num and step")
        if self.stop < self.start:
            raise ValueError(f"stop {self.stop} < start {self.start} (an empty grid axis)")
        count = self.num or (self.stop - self.start) / self.step + 1
        if count > MAX_AXIS_VALUES:
            raise ValueError(f"{count:.3g} values on one grid axis: at most {MAX_AXIS_VALUES:,}")
        return self

    def values(self) -> list[float]:
        """The grid values."""
        if self.num is not None:
            return np.linspace(self.start, self.stop, self.num).tolist()
        n = math.floor((self.stop - self.start) / self.step * (1 + 1e-12)) + 1
        return (self.start + self.step * np.arange(n)).tolist()


class KeepRule(_Model):
    """Which runs keep their ``timeseries.nc``: exactly one of ``worst``, ``best``, ``status``,
    ``runs``."""

    worst: int | None = Field(None, ge=1)
    best: int | None = Field(None, ge=1)
    by: str = "rmse_after_transient_m"
    status: Literal["diverged"] | None = None
    runs: list[Annotated[int, Field(ge=0)]] | None = None
    per_controller: bool = True

    @model_validator(mode="after")
    def _one_rule(self) -> KeepRule:
        given = [k for k in ("worst", "best", "status", "runs") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError("give exactly one of worst, best, status, runs")
        _check_metric(self.by)
        return self


class SweepSpec(_Model):
    """A sweep spec (every field: ``docs/sweeps.md``)."""

    name: str = "sweep"
    description: str = ""
    base: str
    changes: dict[str, Any] = Field(default_factory=dict)
    controllers: Annotated[list[str], Field(min_length=1)] | None = None
    runs: int = Field(1, ge=1)
    seed: int = Field(0, ge=0, lt=2**63)
    paired: bool = True
    grid: dict[str, list[Any] | GridRange] = Field(default_factory=dict)
    vary: dict[str, Distribution] = Field(default_factory=dict)
    chunk_size: int = Field(25, ge=1)
    keep: list[KeepRule] = Field(default_factory=list)
    worst_by: str = "rmse_after_transient_m"
    heatmap: tuple[str, str] | None = None

    @field_validator("grid", mode="before")
    @classmethod
    def _axes(cls, grid: Any) -> Any:
        if not isinstance(grid, dict):
            return grid
        out = {}
        for path, axis in grid.items():
            if isinstance(axis, list) and not axis:
                raise ValueError(f"grid axis {path}: an empty list of values")
            if isinstance(axis, dict):
                try:
                    axis = GridRange.model_validate(axis, strict=True)
                except ValidationError as exc:
                    raise ValueError(f"grid axis {path}: {describe_errors(exc)}") from None
            elif not isinstance(axis, list | GridRange):
                raise ValueError(f"grid axis {path}: give a list of values or a range "
                                 "(start, stop and num or step)")
            out[path] = axis
        return out

    @field_validator("controllers")
    @classmethod
    def _registered(cls, names: list[str] | None) -> list[str] | None:
        for name in names or []:
            get_controller(name)
        if names is not None and len(set(names)) != len(names):
            raise ValueError("a controller is listed twice")
        return names

    @field_validator("worst_by")
    @classmethod
    def _metric(cls, name: str) -> str:
        return _check_metric(name)

    @model_validator(mode="after")
    def _paths(self) -> SweepSpec:
        for section in ("changes", "grid", "vary"):
            for path in getattr(self, section):
                try:
                    check_path(path)
                except ValueError as exc:
                    raise ValueError(f"{section}.{exc}") from None  # exc starts with the path
        twice = (set(self.grid) & set(self.vary)) | (set(self.changes) & (
            set(self.grid) | set(self.vary)))
        if twice:
            raise ValueError(f"{sorted(twice)[0]} is given in more than one of changes, grid, "
                             "vary")
        if self.heatmap is not None and not set(self.heatmap) <= set(self.grid):
            raise ValueError(f"heatmap {list(self.heatmap)}: both must be grid axes")
        return self

    def identity(self) -> dict[str, Any]:
        """What defines the runs (the manifest's hash covers it): not the name, the chunking,
        the kept runs or the figures."""
        return self.model_dump(mode="json", include={"base", "changes", "controllers", "runs",
                                                     "seed", "paired", "grid", "vary"})


def _check_metric(name: str) -> str:
    if name not in SUMMARY_METRICS:
        raise ValueError(f"unknown metric {name!r} (known: {', '.join(SUMMARY_METRICS)})")
    return name


# --- paths against the scenario's fields ------------------------------------------------------


def check_path(path: str) -> None:
    """Raise ``ValueError`` unless ``path`` names a field of :class:`Scenario` that can vary."""
    keys = split_path(path)
    if keys[0] in FIXED_FIELDS:
        raise ValueError(f"{path}: this field cannot vary: {FIXED_FIELDS[keys[0]]}")
    annotation: Any = Scenario
    for depth, key in enumerate(keys):
        where = ".".join(map(str, keys[:depth])) or "the scenario"
        model, container = _unwrap(annotation)
        if model is not None and isinstance(key, str) and key in model.model_fields:
            annotation = model.model_fields[key].annotation
        elif model is not None:
            known = ", ".join(model.model_fields)
            raise ValueError(f"{path}: unknown field {key!r} in {where} (fields: {known})")
        elif container is not None:
            annotation = _item(container, key, path, where)
        else:
            raise ValueError(f"{path}: {where} is a value, not a section")


def _unwrap(annotation: Any) -> tuple[type[BaseModel] | None, Any]:
    """(model, container annotation) inside Optional/Annotated/Union wrappers."""
    todo, model, container = [annotation], None, None
    while todo:
        a = todo.pop()
        origin = typing.get_origin(a)
        if isinstance(a, type) and issubclass(a, BaseModel):
            model = a
        elif origin in (list, tuple, dict):
            container = a
        elif origin in (typing.Union, types.UnionType, typing.Annotated):
            todo.extend(typing.get_args(a)[:1] if origin is typing.Annotated
                        else typing.get_args(a))
    return model, container


def _item(container: Any, key: str | int, path: str, where: str) -> Any:
    origin, args = typing.get_origin(container), typing.get_args(container)
    if origin is dict:
        return args[1] if args else Any
    if not isinstance(key, int):
        raise ValueError(f"{path}: {where} is a list; index it with a number")
    if origin is tuple and args and args[-1] is not Ellipsis:
        if key >= len(args):
            raise ValueError(f"{path}: {where} has {len(args)} components")
        return args[key]
    return args[0] if args else Any


# --- studies ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Study:
    """A validated spec with its base scenario and expanded grid (picklable: it is what every
    Dask task receives).

    Attributes
    ----------
    spec : SweepSpec
        The spec (``runs`` possibly overridden).
    base : Scenario
        The base scenario with ``changes`` applied.
    controllers : tuple of str
        The controllers, in order.
    axes : tuple of (path, values)
        The grid axes, in spec order.
    source : str
        Where the spec came from (for messages).
    """

    spec: SweepSpec
    base: Scenario
    controllers: tuple[str, ...]
    axes: tuple[tuple[str, tuple[Any, ...]], ...]
    source: str

    @functools.cached_property
    def cells(self) -> list[dict[str, Any]]:
        """Grid cells (path → value), first axis slowest; one empty cell without a grid."""
        return [dict(zip([p for p, _ in self.axes], combo, strict=True))
                for combo in itertools.product(*(v for _, v in self.axes))]

    @property
    def n_cells(self) -> int:
        """Number of grid cells."""
        return math.prod(len(v) for _, v in self.axes)

    @property
    def n_runs(self) -> int:
        """Runs in the study: controllers × cells × runs per cell."""
        return len(self.controllers) * self.n_cells * self.spec.runs

    @property
    def n_chunks(self) -> int:
        """Chunks of ``chunk_size`` consecutive runs."""
        return -(-self.n_runs // self.spec.chunk_size)

    def chunk(self, k: int) -> range:
        """Run indices of chunk ``k``."""
        size = self.spec.chunk_size
        return range(k * size, min((k + 1) * size, self.n_runs))

    def locate(self, run: int) -> tuple[str, int, int]:
        """(controller, cell index, sample index) of run ``run``."""
        if not 0 <= run < self.n_runs:
            raise IndexError(f"run {run} is not in this study (0..{self.n_runs - 1})")
        group, sample = divmod(run, self.spec.runs)
        c, cell = divmod(group, self.n_cells)
        return self.controllers[c], cell, sample

    def spec_hash(self) -> str:
        """SHA-256 of what defines the runs: the spec's identity and the resolved base."""
        order = {"grid": list(self.spec.grid), "vary": list(self.spec.vary)}  # run r's cell
        text = json.dumps({"spec": self.spec.identity(), "order": order,  # and draws follow it
                           "base": self.base.model_dump(mode="json")}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()


def list_studies() -> dict[str, str]:
    """Shipped study name → one-line description."""
    return yaml_descriptions(_studies())


def load_spec(name_or_path: str | Path, runs: int | None = None,
              chunk_size: int | None = None) -> Study:
    """Load a shipped study by name or a spec file by path, resolve its base scenario (a preset
    name, or a path relative to the spec file) and check everything that can be checked
    without running; :class:`SweepError` (one line) on bad input.

    ``runs`` and ``chunk_size`` override the spec's (``--runs``, ``--chunk-size``).
    """
    text, source, folder = _read(str(name_or_path))
    try:
        data = parse_yaml(text, source, "a sweep spec")
    except ScenarioError as exc:
        raise SweepError(str(exc)) from None
    data.setdefault("name", Path(source).stem)
    data |= {k: v for k, v in (("runs", runs), ("chunk_size", chunk_size)) if v is not None}
    try:  # strict, through JSON: no string or boolean passes for a number
        spec = SweepSpec.model_validate_json(json.dumps(data, default=str), strict=True)
    except ValidationError as exc:
        raise SweepError(f"{source}: {describe_errors(exc)}") from None
    base_ref = spec.base
    if folder is not None and (folder / base_ref).is_file():
        base_ref = str(folder / base_ref)
    try:
        base = load_scenario(base_ref).with_changes(spec.changes)
    except ScenarioError as exc:
        raise SweepError(f"{source}: base: {exc}") from None
    axes = tuple((path, tuple(axis.values() if isinstance(axis, GridRange) else axis))
                 for path, axis in spec.grid.items())
    controllers = tuple(spec.controllers or [base.controller])
    study = Study(spec, base, controllers, axes, source)
    beyond = sorted({r for rule in spec.keep for r in rule.runs or () if r >= study.n_runs})
    if beyond:
        raise SweepError(f"{source}: keep: run {beyond[0]} is not in this study (runs 0.."
                         f"{study.n_runs - 1})")
    if study.n_cells > MAX_CELLS or study.n_runs > MAX_RUNS:
        raise SweepError(f"{source}: {study.n_cells:,} grid cells and {study.n_runs:,} runs "
                         f"(controllers × cells × runs): at most {MAX_CELLS:,} cells and "
                         f"{MAX_RUNS:,} runs in one sweep; split it into several")
    return study


def _studies():
    return resources.files("quadswarm.sweep") / "studies"


def _read(name: str) -> tuple[str, str, Path | None]:
    shipped = _studies() / f"{name}.yaml"
    if shipped.is_file():
        return shipped.read_text(), name, None
    path = Path(name)
    if path.is_file():
        try:
            return path.read_text(), str(path), path.parent
        except (OSError, UnicodeDecodeError) as exc:
            raise SweepError(f"{path}: cannot read the file ({exc})") from None
    known = ", ".join(list_studies())
    raise SweepError(f"unknown sweep {name!r}: neither a shipped study ({known}) nor a file")
