"""The controller contract: what a controller provides and what its compiled step receives.

``docs/extending.md`` walks through it with a complete example. In short, a controller is a
:class:`Controller` value with

- ``options``: a pydantic model (subclass of :class:`ControllerOptions`) of its gains and
  choices, validated from the scenario's ``controller_options``;
- ``params``, ``state``, ``work``: the named fields of its packed parameters (one record per
  run), of its per-agent state (advanced by the step, recorded on request) and of its
  per-agent scratch, each a sequence of ``(name, kind)`` with kind ``float``, ``bool``,
  ``int``, a width ``k`` (k floats) or a shape tuple; state and work hold floats only;
- ``build(options, x0, period_s) -> (param_values, state_values)``: two dicts by field name
  (a missing or unknown name fails here, at build time, with the field named); state values
  broadcast to (N, width), unnamed state fields start at zero;
- ``step``: a compiled function (``quadswarm.controllers.jit``) with the signature of
  :data:`STEP_PARAMETERS`, called at every control instant for all agents at once; a step
  that declares ``lanes`` takes one parameter more (:data:`LANE_STEP_PARAMETERS`), the run's
  lane scratch;
- ``recorded``: ``(label, field, index)`` of the state entries stored in the results.

The compiled step reads everything by name: ``p.k_xi[a]`` (params record), ``cs[i].f[a]``
(state of agent i), ``work[i].e1[a]``, ``nominal[i].mass_kg``, ``network.rx[k].vel[a]``;
the lane scratch by index, ``lanes[r, i * C + c]``.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numba.extending import register_jitable
from pydantic import BaseModel, ConfigDict, ValidationError

from .._jit import python
from ..graph import PACKET, Network

__all__ = [
    "Command",
    "Controller",
    "ControllerError",
    "ControllerOptions",
    "LANE_ALIGN",
    "LANE_STEP_PARAMETERS",
    "Network",
    "NOMINAL",
    "PACKET",
    "STEP_PARAMETERS",
    "nominal_records",
    "pack_record",
    "lane_width",
    "record_dtype",
]

STEP_PARAMETERS = ("t", "period", "sensed", "leader", "network", "nominal", "p", "cs", "work",
                   "cmd")
"""The parameters of every compiled step, in order:

- ``t`` [s] the control instant, ``period`` [s] the control period (the step advances its
  state over it);
- ``sensed`` (N, 12) each agent's own measured state ``[ξ, ν, η, η̇]`` (m, m/s, rad, rad/s;
  slices ``POS, VEL, ATT, RATE`` of :mod:`quadswarm.vehicle`);
- ``leader`` (3, 3) rows ξ_0 [m], ν_0 [m/s], ν̇_0 [m/s²] of the virtual leader, meant for the
  pinned agents (b_i > 0);
- ``network`` a :class:`Network`: the graph and what crossed its edges;
- ``nominal`` (N,) records :data:`NOMINAL`: the model the controller designs with (never the
  plant's true, uncertain values);
- ``p`` the params record, ``cs`` (N,) state records, ``work`` (N,) scratch records;
- ``cmd`` a :class:`Command` to fill for every agent.
"""
LANE_STEP_PARAMETERS = (*STEP_PARAMETERS, "lanes")
"""The parameters of a step whose controller declares :attr:`Controller.lanes` (rows R,
columns C per agent): those of :data:`STEP_PARAMETERS`, then ``lanes``, the run's float
scratch (R, W) in which agent i owns the columns i C … (i + 1) C − 1; W is C N rounded up to
a multiple of :data:`LANE_ALIGN` (:func:`lane_width`), the columns after C N are padding. A
loop over a row's W columns runs over every agent of the run at once, contiguously, in whole
vectors, and LLVM vectorizes it, where a loop over one agent's few columns of ``work[i]``
leaves most of a vector empty and a loop over C N columns leaves a remainder to scalar code.
Of runs flown side by side (:mod:`quadswarm.packing`) it holds the columns of all their
agents, run after run. Scratch, like ``work``: a step writes a column before it reads it."""
LANE_ALIGN = 8
"""The lane scratch's width is a multiple of this many columns: one AVX-512 vector of
doubles, two of AVX2."""


@register_jitable
def lane_width(columns: int, n: int) -> int:
    """Columns of the lane scratch of ``n`` agents of ``columns`` each: columns · n rounded up
    to a multiple of :data:`LANE_ALIGN` (plain Python, and callable from compiled code)."""
    return -(-columns * n // LANE_ALIGN) * LANE_ALIGN


class ControllerError(ValueError):
    """A controller that cannot be loaded, built or compiled; the message is one line."""


class ControllerOptions(BaseModel):
    """Base of every controller's options model: unknown keys are refused, and so are NaN
    and infinite numbers; the defaults are validated too (a default outside its own
    bounds fails when the options are validated, not in flight)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, validate_default=True)


class Command(NamedTuple):
    """What a step writes for every agent i."""

    u: np.ndarray
    """(N, 4) commanded thrust [N] and torques [N m] (u_z, u_φ, u_θ, u_ψ)."""
    att: np.ndarray
    """(N, 3) desired attitude η_d [rad] (recorded; zero if the law has none)."""
    accel: np.ndarray
    """(N, 3) commanded acceleration f_i [m/s²] the agent broadcasts to its neighbours
    (eq 32's ν̇_j as they receive it; zero if the law has none)."""
    leader_estimate: np.ndarray
    """(N, 3, 3) the agent's estimate of the leader's state at the next control instant, rows
    ξ̂_0 [m], ν̂_0 [m/s], ν̇̂_0 [m/s²], which it broadcasts (zeros if the law keeps none)."""
    leader_estimate_valid: np.ndarray
    """(N,) 1.0 where ``leader_estimate`` holds an estimate, 0.0 where the agent has none (its
    neighbours then ignore it); zero if the law keeps none."""


NOMINAL = np.dtype([("mass_kg", "f8"), ("inertia_kgm2", "f8", (3,)), ("gravity_mps2", "f8")],
                   align=True)
"""Per-agent nominal model a controller designs with: m [kg], (J_x, J_y, J_z) [kg m²], g."""


def nominal_records(mass_kg: float, inertia_kgm2: Sequence[float], gravity_mps2: float,
                    n: int) -> np.ndarray:
    """(n,) :data:`NOMINAL` records, all agents alike."""
    out = np.zeros(n, NOMINAL)
    out["mass_kg"], out["inertia_kgm2"], out["gravity_mps2"] = mass_kg, inertia_kgm2, gravity_mps2
    return out


FieldKind = type | int | tuple[int, ...]
Fields = Sequence[tuple[str, FieldKind]]


def _field_format(name: str, kind: FieldKind, what: str, floats_only: bool) -> tuple:
    if kind is float:
        return (name, "f8")
    if kind in (bool, int) and not floats_only:
        return (name, "?" if kind is bool else "i8")
    if isinstance(kind, int) and not isinstance(kind, bool) and kind >= 1:
        return (name, "f8", (kind,))
    if isinstance(kind, tuple) and kind and all(isinstance(k, int) and k >= 1 for k in kind):
        return (name, "f8", kind)
    allowed = "float, a width k >= 1 or a shape tuple" + ("" if floats_only else ", bool, int")
    raise ControllerError(f"{what} field {name!r}: kind {kind!r} is not one of {allowed}")


def _field_pairs(fields: Any, what: str) -> list[tuple[str, FieldKind]]:
    """``fields`` as a list of ``(name, kind)`` pairs, each name an identifier.

    Raises :class:`ControllerError` for anything else (a mapping, one bare pair, a number).
    """
    if fields is None:
        return []
    if isinstance(fields, (str, bytes, Mapping)) or not isinstance(fields, Sequence):
        raise ControllerError(f"{what}: fields must be a sequence of (name, kind) pairs, got "
                              f"{type(fields).__name__} {fields!r}")
    for pair in fields:
        if not (isinstance(pair, (tuple, list)) and len(pair) == 2 and isinstance(pair[0], str)
                and pair[0].isidentifier()):
            raise ControllerError(f"{what}: {pair!r} is not a (name, kind) pair with an "
                                  "identifier for its name")
    return [tuple(pair) for pair in fields]


def record_dtype(fields: Fields, what: str, floats_only: bool = False) -> np.dtype:
    """A structured dtype from ``(name, kind)`` pairs; duplicate names are refused. No fields
    give one unused float ``_empty`` (the compiled loop needs a record of non-zero size)."""
    fields = _field_pairs(fields, what)
    if not fields:
        return np.dtype([("_empty", "f8")], align=True)
    names = [name for name, _ in fields]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise ControllerError(f"{what}: fields declared twice: {', '.join(dupes)}")
    return np.dtype([_field_format(n, k, what, floats_only) for n, k in fields], align=True)


def pack_record(dtype: np.dtype, values: Mapping[str, Any], what: str,
                shape: tuple[int, ...] = (), defaults_zero: bool = False) -> np.ndarray:
    """An array of ``shape`` records of ``dtype`` filled from ``values`` by field name.

    Every field must be given (unless ``defaults_zero``), no unknown name is accepted, and a
    value must broadcast to the field's shape: each mistake fails here with the field named.
    """
    if not isinstance(values, Mapping):
        raise ControllerError(f"{what}: build must return a dict by field name, got "
                              f"{type(values).__name__}")
    names = set(dtype.names or ())
    unknown = sorted(set(values) - names)
    if unknown:
        raise ControllerError(f"{what}: unknown field(s) {', '.join(unknown)} "
                              f"(declared: {', '.join(dtype.names or ()) or 'none'})")
    missing = sorted(n for n in names - set(values) if not n.startswith("_"))
    if missing and not defaults_zero:
        raise ControllerError(f"{what}: no value for field(s) {', '.join(missing)}")
    out = np.zeros(shape, dtype)
    for name, value in values.items():
        try:
            out[name] = value
        except (ValueError, TypeError) as exc:
            want = dtype.fields[name][0]
            raise ControllerError(f"{what}: field {name!r} ({want.shape or 'scalar'} "
                                  f"{want.base}) cannot take {value!r}: {exc}") from None
        _check_packed(out[name], value, f"{what}: field {name!r}")
    return out


def _check_packed(packed: np.ndarray, value: Any, what: str) -> None:
    """Refuse what packing would change silently: NaN in a float field, a fraction in an int
    field (1.7 would become 1), anything but 0 or 1 in a bool field (0.5 would become True)."""
    if packed.dtype.kind == "f":
        if np.isnan(packed).any():
            raise ControllerError(f"{what} is NaN")
        return
    if np.any(np.asarray(value, dtype=float) != packed):
        want = "0 or 1 (bool)" if packed.dtype.kind == "b" else "a whole number (int)"
        raise ControllerError(f"{what} must be {want}, got {value!r}")


@dataclass(frozen=True)
class Controller:
    """A formation controller: its options, record layouts, build and compiled step.

    ``tag`` is assigned by the registry (:mod:`quadswarm.controllers`): the key under which
    its step is compiled into the simulation loop. Variants of one implementation (the same
    ``step``) share a tag and differ only in ``option_defaults``.
    """

    name: str
    summary: str
    options: type[BaseModel]
    params: Fields
    state: Fields
    work: Fields
    build: Callable[..., tuple[Mapping[str, Any], Mapping[str, Any]]]
    step: Any
    recorded: Sequence[tuple[str, str, int]] = ()
    option_defaults: Mapping[str, Any] = field(default_factory=dict)
    lanes: tuple[int, int] = (0, 0)
    """(rows R, columns C per agent) of the run's lane scratch, an (R, :func:`lane_width`)
    float array that the step receives as its last parameter (:data:`LANE_STEP_PARAMETERS`);
    (0, 0): none, and the step takes :data:`STEP_PARAMETERS`."""
    tag: str = ""
    source: str = ""
    distributed: bool | Callable[[BaseModel], bool] = False
    """Whether, with the given options, the step reads of the other agents only what reaches
    an agent over the graph's edges (``network.rx``, through ``network.ptr``/``idx``), keeps
    no quantity over all agents (a sum, maximum or stopping test over ``range(N)``), treats
    no agent index specially (``i == 0``) and sizes no params field by N: then the runs of a
    batch may be flown side by side as one run of all their agents (:mod:`quadswarm.packing`),
    with the same results. A bool, or a function of the validated options; False (never side
    by side) unless declared. Nothing checks the declaration: a wrong one gives wrong results
    in batches."""

    @property
    def options_model(self) -> type[BaseModel]:
        """The pydantic model of the options (alias of ``options``)."""
        return self.options

    def is_distributed(self, options: BaseModel) -> bool:
        """:attr:`distributed` for these validated options; a function of yours that raises
        gets one line naming your file (:class:`ControllerError`)."""
        d = self.distributed
        if not callable(d):
            return bool(d)
        try:
            return bool(d(options))
        except Exception as exc:
            if not self.source:  # the package's own: a bug
                raise
            raise ControllerError(f"controller {self.name!r} ({self.source}): distributed "
                                  f"failed: {type(exc).__name__}: {exc}") from None

    def validated_options(self, values: Mapping[str, Any] | None = None) -> BaseModel:
        """Validated options: the variant's defaults overridden by ``values``.

        Raises pydantic's ``ValidationError``; for a controller from a file (whose defaults
        may be wrong too), :class:`ControllerError`: one line, each field and what is wrong.
        """
        try:
            return self.options(**{**self.option_defaults, **(values or {})})
        except ValidationError as exc:
            if not self.source:
                raise
            problems = "; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}"
                                 for e in exc.errors())
            raise ControllerError(f"controller {self.name!r} ({self.source}) options: "
                                  f"{problems}") from None

    @property
    def params_dtype(self) -> np.dtype:
        """Record type of the parameters."""
        return record_dtype(self.params, f"controller {self.name!r} params")

    @property
    def state_dtype(self) -> np.dtype:
        """Record type of one agent's state (floats only)."""
        return record_dtype(self.state, f"controller {self.name!r} state", floats_only=True)

    @property
    def work_dtype(self) -> np.dtype:
        """Record type of one agent's scratch (floats only)."""
        return record_dtype(self.work, f"controller {self.name!r} work", floats_only=True)

    @property
    def takes_lanes(self) -> bool:
        """Whether the step takes the lane scratch (:attr:`lanes` declared)."""
        return self.lanes != (0, 0)

    def lane_scratch(self, n: int) -> np.ndarray:
        """A zeroed lane scratch for ``n`` agents: (R, :func:`lane_width`) floats
        (:attr:`lanes`), as the loop makes it for every run (and pack of runs)."""
        rows, columns = self.lanes
        return np.zeros((rows, lane_width(columns, n)))

    @property
    def recorded_names(self) -> list[str]:
        """Labels of the recorded state entries, in order."""
        return [label for label, _, _ in self.recorded]

    def recorded_offsets(self) -> np.ndarray:
        """Flat float offsets of the recorded entries within one agent's state record."""
        dt = self.state_dtype
        return np.array([dt.fields[f][1] // 8 + k for _, f, k in self.recorded], dtype=np.int64)

    def instantiate(self, options: BaseModel, x0: np.ndarray,
                    period_s: float) -> tuple[np.ndarray, np.ndarray]:
        """The params record and the (N,) initial state records of one run."""
        what = f"controller {self.name!r}" + (f" ({self.source})" if self.source else "")
        caught = Exception if self.source else (TypeError, ValueError)  # a bug if built in
        try:
            param_values, state_values = self.build(options, x0, period_s)
        except caught as exc:
            if isinstance(exc, ControllerError):
                raise
            because = f"{type(exc).__name__}: {exc}" if self.source else f"{exc}"
            raise ControllerError(f"{what}: build failed: {because}") from None
        params = pack_record(self.params_dtype, param_values, f"{what} params")
        state = pack_record(self.state_dtype, state_values, f"{what} state",
                            shape=(x0.shape[0],), defaults_zero=True)
        return params, state

    def check(self) -> None:
        """The declaration itself: layouts, recorded entries, options model, step signature.

        Raises :class:`ControllerError` naming what is wrong.
        """
        if not (isinstance(self.name, str) and self.name.strip() and ":" not in self.name
                and not self.name.endswith(".py")):
            raise ControllerError(f"controller name {self.name!r}: a name is a non-empty "
                                  "string, without ':' and not ending in .py")
        what = f"controller {self.name!r}"
        if not callable(self.build):
            raise ControllerError(f"{what}: build is not a function")
        if not (isinstance(self.options, type) and issubclass(self.options, BaseModel)):
            raise ControllerError(f"{what}: options must be a pydantic model class")
        if self.options.model_config.get("extra") != "forbid":
            raise ControllerError(f"{what}: the options model must refuse unknown keys "
                                  "(derive it from ControllerOptions)")
        state = self.state_dtype
        self.params_dtype, self.work_dtype  # noqa: B018 - builds (and checks) the layouts
        lanes = self.lanes
        if not (isinstance(lanes, tuple) and len(lanes) == 2
                and all(isinstance(k, int) and not isinstance(k, bool) for k in lanes)
                and (lanes == (0, 0) or min(lanes) >= 1)):
            raise ControllerError(f"{what}: lanes must be (rows, columns per agent), both "
                                  f">= 1, or (0, 0) for none; got {lanes!r}")
        self._check_recorded_entries(what)
        for label, name, k in self.recorded:
            if name not in (state.names or ()):
                raise ControllerError(f"{what}: recorded {label!r} names no state field "
                                      f"{name!r}")
            if not 0 <= k < max(1, int(np.prod(state.fields[name][0].shape))):
                raise ControllerError(f"{what}: recorded {label!r}: index {k} outside "
                                      f"field {name!r}")
        labels = self.recorded_names
        if len(set(labels)) != len(labels):
            raise ControllerError(f"{what}: recorded labels repeat")
        fn = python(self.step)
        if not callable(fn):
            raise ControllerError(f"{what}: step is not a function")
        params = tuple(inspect.signature(fn).parameters)
        want = LANE_STEP_PARAMETERS if self.takes_lanes else STEP_PARAMETERS
        if len(params) != len(want):
            because = (f"it declares lanes {lanes}" if self.takes_lanes
                       else "it declares no lanes")
            raise ControllerError(
                f"{what}: step takes {len(params)} parameters ({', '.join(params)}); "
                f"{because}, so the contract is {len(want)}: ({', '.join(want)})")

    def _check_recorded_entries(self, what: str) -> None:
        """Each :attr:`recorded` entry is a ``(label, field, index)`` triple of its types."""
        if isinstance(self.recorded, (str, bytes, Mapping)) or not isinstance(self.recorded,
                                                                             Sequence):
            raise ControllerError(f"{what}: recorded must be a sequence of (label, state "
                                  f"field, index) triples, got {self.recorded!r}")
        for entry in self.recorded:
            if not (isinstance(entry, (tuple, list)) and len(entry) == 3
                    and isinstance(entry[0], str) and isinstance(entry[1], str)
                    and isinstance(entry[2], int) and not isinstance(entry[2], bool)):
                raise ControllerError(f"{what}: recorded entry {entry!r} is not a (label, "
                                      "state field, index) triple")
