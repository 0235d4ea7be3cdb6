"""Scenario files: validated YAML (pydantic) and their translation into a simulation setup.

Every field is documented in ``docs/scenarios.md``. A scenario is named by a preset name
(``quadswarm scenarios`` lists them; they live in ``quadswarm/presets``) or a file path.

Randomness: one ``numpy.random.Generator`` per run, ``default_rng(seed)``, drawn in this order:
per-agent parametric uncertainty, initial-position spread, wind turbulence.

Strict reading: numbers must be finite numbers (no NaN/inf, no ``true`` for a number, no quoted
numbers), a key given twice, YAML nested deeper than :data:`MAX_YAML_DEPTH` levels or aliases
that expand the document by more than :data:`MAX_ALIAS_EXPANSION` values are refused, every
error of a file is reported on one line (``docs/errors.md``).
"""

from __future__ import annotations

import json
import math
import re
import warnings
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator
from scipy.spatial import cKDTree

from . import graph as graph_mod
from . import trajectory
from .controllers import Controller, get_controller, is_file_reference
from .controllers.base import nominal_records
from .controllers.common import check_graph_supported, check_solve_converges
from .disturbances import (
    DiscreteGusts,
    Disturbances,
    Gusts,
    Wind,
    no_discrete_gusts,
    no_gusts,
    paper_gusts,
)
from .dotted import apply_changes
from .errors import InputError, ScenarioWarning
from .faults import AgentLosses, RotorFaults, no_agent_losses, no_rotor_faults
from .ground import Ground, no_ground
from .lanes import LAYOUTS
from .resources import check_resources
from .sensors import Sensors, noisy_sensors, perfect_sensors
from .simulator import ControllerData, Inputs, Leader, Plant, Safety, SimulationSetup, Timing
from .vehicle import IDEAL, THRUST_PRIORITY, TORQUE_PRIORITY, QuadParams, mixer_matrix
from .wind import DrydenTurbulence, wind_series

__all__ = ["MAX_ALIAS_EXPANSION", "MAX_SEED", "MAX_YAML_DEPTH", "Scenario", "ScenarioError",
           "build_setup", "describe_errors", "list_presets", "load_scenario", "parse_yaml",
           "yaml_descriptions"]

Vec3 = tuple[float, float, float]
Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]

MAX_YAML_DEPTH = 32
"""Deepest nesting of mappings and lists a scenario file may have."""
MAX_ALIAS_EXPANSION = 100_000
"""Most values YAML aliases may add to a document when expanded (refuses alias bombs)."""
MAX_SEED = 2**63 - 1
"""Largest seed: it is stored as a signed 64-bit NetCDF attribute."""
MAX_COLLISION_CHECK = 10**5
"""Most followers whose offsets are checked for collisions when a scenario is loaded."""
YAML_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
"""PyYAML's safe dumper with libyaml's emitter where PyYAML was built with it, about 7× faster
than ``yaml.safe_dump`` (a batch writes one scenario YAML per run): the same document, the
same text for the presets; a long string may be folded at other places."""


class ScenarioError(InputError):
    """A scenario that cannot be loaded or built; the message is one readable line (exit
    status 2; a ``ValueError``)."""


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


def _offsets(fc: FormationConfig) -> np.ndarray:
    if fc.shape == "custom":
        if fc.offsets_m is None:
            raise ValueError("formation.shape 'custom' needs formation.offsets_m")
        return np.array(fc.offsets_m, dtype=float)
    if fc.shape == "paper-triangle":
        return graph_mod.paper_triangle().offsets_m
    if fc.n_agents is None:
        raise ValueError(f"formation.shape {fc.shape!r} needs formation.n_agents")
    if fc.shape == "polygon":
        return graph_mod.polygon_offsets(fc.n_agents, fc.radius_m)
    if fc.shape == "line":
        return graph_mod.line_offsets(fc.n_agents, fc.spacing_m)
    return graph_mod.grid_offsets(fc.n_agents, fc.spacing_m)


class VehicleConfig(_Model):
    preset: Literal["dji_f450"] = "dji_f450"
    overrides: dict[str, float | list[float]] = Field(default_factory=dict)
    drag: bool = True
    gyroscopic: bool = True
    friction: bool = True
    friction_form: Literal["literal", "odd"] = "literal"
    actuator_limits: bool = False
    allocation: Literal["torque-priority", "thrust-priority"] = "torque-priority"


class UncertaintyConfig(_Model):
    mass: float = Field(0.0, gt=-1)
    inertia: float = Field(0.0, gt=-1)
    per_agent_mass: list[float] | None = None
    per_agent_inertia: list[float] | None = None
    random_mass: tuple[float, float] | None = None
    random_inertia: tuple[float, float] | None = None

    @field_validator("random_mass", "random_inertia")
    @classmethod
    def _ordered(cls, v: tuple[float, float] | None) -> tuple[float, float] | None:
        if v is not None and not (-1 < v[0] <= v[1]):
            raise ValueError("must be [low, high] with -1 < low <= high")
        return v


class FormationConfig(_Model):
    shape: Literal["paper-triangle", "polygon", "line", "grid", "custom"] = "paper-triangle"
    n_agents: int | None = Field(None, ge=1)
    radius_m: Positive = 1.7320508075688772
    spacing_m: Positive = 3.0
    offsets_m: list[Vec3] | None = None
    graph: Literal["paper-chain", "chain", "ring", "ring-directed", "complete", "grid",
                   "custom"] = "paper-chain"
    adjacency: list[list[float]] | None = None
    pinning: list[float] | None = None
    pinned_agents: list[int] | Literal["all"] | None = None
    min_separation_m: NonNegative = 0.45

    @property
    def n_followers(self) -> int | None:
        """Number of followers the configuration fixes (``None``: not determined)."""
        if self.shape == "paper-triangle":
            return 3
        if self.shape == "custom":
            return None if self.offsets_m is None else len(self.offsets_m)
        return self.n_agents

    @model_validator(mode="after")
    def _one_pinning(self) -> FormationConfig:
        if self.pinning is not None and self.pinned_agents is not None:
            raise ValueError("give either pinning (weights) or pinned_agents (indices), not both")
        return self

    @model_validator(mode="after")
    def _sizes(self) -> FormationConfig:
        n, a = self.n_followers, self.adjacency
        if self.graph == "custom" and a is not None:
            for i, row in enumerate(a):
                if len(row) != len(a):
                    raise ValueError(f"adjacency must be square: row {i + 1} has {len(row)} "
                                     f"entries but there are {len(a)} rows")
            if n is not None and len(a) != n:
                raise ValueError(f"adjacency is {len(a)} x {len(a)} but the formation has {n} "
                                 f"followers ({self._size_source()})")
        if self.pinning is not None and n is not None and len(self.pinning) != n:
            raise ValueError(f"pinning has {len(self.pinning)} weights but the formation has {n} "
                             f"followers ({self._size_source()})")
        return self

    def _size_source(self) -> str:
        return {"paper-triangle": "the paper triangle", "custom": "offsets_m"}.get(
            self.shape, "n_agents")

    @model_validator(mode="after")
    def _warn_collisions(self) -> FormationConfig:
        n = self.n_followers
        if n is None or not 2 <= n <= MAX_COLLISION_CHECK:  # larger: refused when built
            return self
        try:
            offsets = _offsets(self)
        except ValueError:  # reported when the scenario is built
            return self
        dist, nearest = cKDTree(offsets).query(offsets, k=2)  # itself and its nearest other
        other = np.where(nearest[:, 0] == np.arange(len(offsets)), nearest[:, 1], nearest[:, 0])
        close = sorted({(min(i, j), max(i, j)) for i, j in enumerate(other.tolist())
                        if dist[i, 1] <= self.min_separation_m})
        if close:
            shown = ", ".join(f"{i + 1} and {j + 1} ({np.linalg.norm(offsets[i] - offsets[j]):.3g}"
                              " m)" for i, j in close[:5])
            more = f" and {len(close) - 5} more pairs" if len(close) > 5 else ""
            warnings.warn(ScenarioWarning(
                f"formation: the offsets of followers {shown}{more} are at most "
                f"min_separation_m = {self.min_separation_m:g} m apart: they would collide"),
                stacklevel=2)
        return self


class InitialConfig(_Model):
    positions_m: list[Vec3] | None = None
    velocities_mps: list[Vec3] | None = None
    altitude_m: float = 0.01
    random_spread_m: float = Field(0.0, ge=0)


class SineTerm(_Model):
    amplitude: float
    omega_rad_s: float
    phase_rad: float = 0.0


class AxisSignal(_Model):
    offset: float = 0.0
    rate: float = 0.0
    terms: list[SineTerm] = Field(default_factory=list)


class LeaderConfig(_Model):
    type: Literal["circle", "figure-eight", "hover", "sinusoids"] = "circle"
    radius_m: float = 2.5
    omega_rad_s: float = 0.2
    altitude_m: float = 3.0
    center_m: tuple[float, float] = (0.0, 0.0)
    position_m: Vec3 = (0.0, 0.0, 3.0)
    axes: dict[Literal["x", "y", "z"], AxisSignal] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _sinusoids_have_altitude(self) -> LeaderConfig:
        if self.type == "sinusoids" and "z" not in self.axes:
            raise ValueError("a 'sinusoids' leader needs its z axis (at least an offset: the "
                             "altitude); a missing axis would be 0, on the ground")
        return self


class GustConfig(_Model):
    model: Literal["paper-eq62", "sinusoids"] = "paper-eq62"
    on_s: float = Field(15.0, ge=0)
    off_s: float | None = None
    units: Literal["acceleration", "force"] = "acceleration"
    axes: dict[Literal["x", "y", "z", "phi", "theta", "psi"], AxisSignal] = Field(
        default_factory=dict)

    @model_validator(mode="after")
    def _off_after_on(self) -> GustConfig:
        if self.off_s is not None and not self.off_s > self.on_s:
            raise ValueError(f"off_s = {self.off_s} must be later than on_s = {self.on_s}")
        return self


class DiscreteGustConfig(_Model):
    on_s: float = Field(ge=0)
    length_s: Positive
    wind_mps: Vec3 = (0.0, 0.0, 0.0)
    accel_mps2: Vec3 = (0.0, 0.0, 0.0)


AIRSPEED_MIN_MPS = 1e-3
"""Smallest Dryden airspeed: below it the forming filters' time constants L/V run beyond 10⁶ s
and the discretized covariance loses its definiteness in rounding (1e-300 m/s failed so)."""


class DrydenConfig(_Model):
    w20_mps: float = Field(ge=0)
    altitude_m: Positive = 3.0
    airspeed_mps: float | None = Field(None, ge=AIRSPEED_MIN_MPS)
    airspeed_floor_mps: float = Field(1.0, ge=AIRSPEED_MIN_MPS)


class WindConfig(_Model):
    mean_mps: Vec3 = (0.0, 0.0, 0.0)
    dryden: DrydenConfig | None = None
    drag_per_m: NonNegative | tuple[NonNegative, NonNegative, NonNegative] = 0.04
    shared: bool = True
    sample_period_s: Positive = 0.01


class DisturbanceConfig(_Model):
    gusts: GustConfig | None = None
    discrete_gusts: list[DiscreteGustConfig] = Field(default_factory=list)
    wind: WindConfig | None = None


GraphName = Literal["chain", "ring", "ring-directed", "complete", "grid", "custom"]


class LossConfig(_Model):
    model: Literal["bernoulli", "gilbert-elliott"] = "bernoulli"
    rate: float = Field(0.0, ge=0, lt=1)
    mean_burst_length: float = Field(1.0, ge=1)

    @model_validator(mode="after")
    def _feasible(self) -> LossConfig:
        if self.model == "gilbert-elliott" and self.rate > 0:
            p = self.rate / ((1 - self.rate) * self.mean_burst_length)
            if p > 1:
                raise ValueError(
                    f"a loss rate of {self.rate:g} needs a mean burst length of at least "
                    f"{self.rate / (1 - self.rate):.4g} packets (P(good -> bad) would be "
                    f"{p:.4g} > 1)")
        return self


class DelayConfig(_Model):
    periods: int = Field(0, ge=0, le=100_000)
    jitter_periods: int = Field(0, ge=0, le=100_000)


class GraphPhaseConfig(_Model):
    from_s: float = Field(ge=0)
    graph: GraphName = "custom"
    adjacency: list[list[float]] | None = None
    pinning: list[float] | None = None
    pinned_agents: list[int] | Literal["all"] | None = None

    @model_validator(mode="after")
    def _one_pinning(self) -> GraphPhaseConfig:
        if self.pinning is not None and self.pinned_agents is not None:
            raise ValueError("give either pinning (weights) or pinned_agents (indices), not both")
        if self.graph == "custom" and self.adjacency is None:
            raise ValueError("graph 'custom' needs adjacency")
        return self


class DropoutConfig(_Model):
    rate_per_s: NonNegative = 0.0
    mean_outage_s: Positive = 1.0


class NetworkConfig(_Model):
    loss: LossConfig | None = None
    delay: DelayConfig | None = None
    schedule: list[GraphPhaseConfig] = Field(default_factory=list)
    cycle_s: Positive | None = None
    dropouts: DropoutConfig | None = None

    @model_validator(mode="after")
    def _ordered(self) -> NetworkConfig:
        times = [p.from_s for p in self.schedule]
        if any(b <= a for a, b in zip(times, times[1:], strict=False)):
            raise ValueError(f"schedule: from_s must increase from graph to graph, got {times}")
        if self.cycle_s is not None and times and times[-1] >= self.cycle_s:
            raise ValueError(f"schedule: every from_s must be shorter than cycle_s = "
                             f"{self.cycle_s:g}, got {times[-1]:g}")
        return self

    @property
    def imperfect(self) -> bool:
        """Something other than the perfect network is asked for."""
        return bool(self.loss or self.delay or self.schedule or self.dropouts)


NonNegative3 = NonNegative | tuple[NonNegative, NonNegative, NonNegative]


class SensorChannelConfig(_Model):
    sigma: NonNegative3 = 0.0
    bias: float | Vec3 = 0.0


class SensorsConfig(_Model):
    position: SensorChannelConfig = SensorChannelConfig()
    velocity: SensorChannelConfig = SensorChannelConfig()
    attitude: SensorChannelConfig = SensorChannelConfig()
    rate: SensorChannelConfig = SensorChannelConfig()


class RotorFaultConfig(_Model):
    agent: int = Field(ge=1)
    rotor: int = Field(ge=1, le=4)
    from_s: float = Field(ge=0)
    kind: Literal["effectiveness", "stuck"] = "effectiveness"
    effectiveness: float = Field(1.0, ge=0, le=1)
    ramp_s: NonNegative = 0.0
    stuck_speed_radps: NonNegative = 0.0


class AgentLossConfig(_Model):
    agent: int = Field(ge=1)
    at_s: float = Field(ge=0)
    fate: Literal["fall", "land"] = "fall"
    neighbours: Literal["repin", "drop"] = "repin"
    land_speed_mps: Positive = 0.5


class FaultsConfig(_Model):
    rotors: list[RotorFaultConfig] = Field(default_factory=list)
    agents_lost: list[AgentLossConfig] = Field(default_factory=list)

    @model_validator(mode="after")
    def _once(self) -> FaultsConfig:
        rotors = [(f.agent, f.rotor) for f in self.rotors]
        twice = sorted({r for r in rotors if rotors.count(r) > 1})
        if twice:
            raise ValueError("rotors: one fault per rotor; given twice: " + ", ".join(
                f"agent {a} rotor {r}" for a, r in twice))
        agents = [a.agent for a in self.agents_lost]
        twice = sorted({a for a in agents if agents.count(a) > 1})
        if twice:
            raise ValueError(f"agents_lost: agent(s) {', '.join(map(str, twice))} lost twice")
        return self


class GroundConfig(_Model):
    height_m: float = 0.0
    friction: NonNegative = 0.6
    crash_speed_mps: Positive = 3.0


class SafetyConfig(_Model):
    tilt_limit_deg: float = Field(90.0, gt=0, le=180)
    ground_z_m: float = -0.05
    flyaway_m: Positive = 100.0


class MetricsConfig(_Model):
    transient_s: float = Field(20.0, ge=0)
    settling_band: float = Field(0.025, gt=0, lt=1)
    settling_floor_m: float = Field(0.01, ge=0)
    settling_reference: Literal["initial", "peak"] = "initial"


class Scenario(_Model):
    """A complete, validated scenario (see ``docs/scenarios.md``)."""

    name: str = "custom"
    description: str = ""
    duration_s: Positive = 100.0
    dt_s: Positive = 0.001
    control_period_s: Positive | None = None
    record_period_s: Positive = 0.01
    state_layout: Literal["rows", "lanes"] = "rows"
    seed: int = Field(0, ge=0, le=MAX_SEED)
    vehicle: VehicleConfig = VehicleConfig()
    uncertainty: UncertaintyConfig = UncertaintyConfig()
    formation: FormationConfig = FormationConfig()
    initial: InitialConfig = InitialConfig()
    leader: LeaderConfig = LeaderConfig()
    disturbances: DisturbanceConfig = DisturbanceConfig()
    controller: str = "abrinftsmc"
    controller_options: dict[str, dict[str, Any]] = Field(default_factory=dict)
    safety: SafetyConfig = SafetyConfig()
    metrics: MetricsConfig = MetricsConfig()
    network: NetworkConfig = NetworkConfig()
    sensors: SensorsConfig | None = None
    faults: FaultsConfig = FaultsConfig()
    ground: GroundConfig | None = None

    @field_validator("name")
    @classmethod
    def _one_path_component(cls, v: str) -> str:
        if v in ("", ".", "..") or re.search(r"[/\\\x00-\x1f]", v) or len(v) > 128:
            raise ValueError(f"{v!r} cannot name a folder: use at most 128 characters without "
                             "'/', '\\' or control characters, not '.' or '..'")
        return v

    @model_validator(mode="after")
    def _records_after_the_start(self) -> Scenario:
        if self.record_period_s > self.duration_s:
            warnings.warn(ScenarioWarning(
                f"record_period_s = {self.record_period_s:g} s is longer than duration_s = "
                f"{self.duration_s:g} s: only t = 0 is recorded, and the metrics see that one "
                "sample"), stacklevel=2)
        return self

    @model_validator(mode="after")
    def _check_controllers(self) -> Scenario:
        problems = []
        names = [("controller", self.controller)]
        names += [(f"controller_options.{k}", k) for k in self.controller_options]
        for where, name in names:
            try:
                spec = get_controller(name)
            except ValueError as exc:
                problems.append(f"{where}: {exc}")
                continue
            values = {**spec.option_defaults, **(self.options_for(spec, name) or {})}
            try:
                spec.options_model.model_validate_json(_json(values), strict=True)
            except ValidationError as exc:
                problems.append(describe_errors(exc, f"controller_options.{name}"))
            except TypeError as exc:
                problems.append(f"controller_options.{name}: {exc}")
        if problems:
            raise ValueError("; ".join(dict.fromkeys(problems)))
        return self

    def options_for(self, spec: Controller, name: str) -> dict[str, Any] | None:
        """The ``controller_options`` given for a controller, under the name it was chosen by
        (a file reference) or its own name."""
        given = self.controller_options
        return given.get(name, given.get(spec.name))

    def with_changes(self, changes: dict[str, Any] | None = None, /, **fields: Any) -> Scenario:
        """Validated copy with fields replaced, named by top-level name (``seed=3``) or dotted
        path (``{"disturbances.wind.dryden.w20_mps": 12.0}``, see :mod:`quadswarm.dotted`)."""
        try:
            twice = sorted(set(changes or {}) & set(fields)) if isinstance(changes, dict) else []
            if twice:
                raise ValueError(f"{', '.join(twice)}: given twice (in the mapping and as a "
                                 "keyword)")
            data = apply_changes(self.model_dump(), {**(changes or {}), **fields}
                                 if isinstance(changes, dict) or changes is None else changes)
        except ValueError as exc:
            raise ScenarioError(f"{self.name}: {exc}") from None
        return _validate(data, self.name)

    def to_yaml(self) -> str:
        """The fully resolved scenario as YAML (stored with every result)."""
        return yaml.dump(self.model_dump(mode="json"), Dumper=YAML_DUMPER, sort_keys=False)


# --- loading ---------------------------------------------------------------------------------


def list_presets() -> dict[str, str]:
    """Preset name → one-line description."""
    return yaml_descriptions(resources.files("quadswarm.presets"))


def yaml_descriptions(folder: Traversable) -> dict[str, str]:
    """Name → first line of the ``description`` of every ``NAME.yaml`` in a package folder."""
    out = {}
    for entry in sorted(folder.iterdir(), key=lambda p: p.name):
        if entry.name.endswith(".yaml"):
            data = yaml.safe_load(entry.read_text()) or {}
            lines = str(data.get("description", "")).strip().splitlines()
            out[entry.name.removesuffix(".yaml")] = lines[0] if lines else ""
    return out


def parse_yaml(text: str, source: str, what: str = "a scenario") -> dict[str, Any]:
    """The mapping of a YAML document, read strictly (no key twice, bounded nesting and alias
    expansion); :class:`ScenarioError` naming ``source`` when it is malformed or no mapping."""
    try:
        data = yaml.load(text, Loader=_StrictLoader)  # a SafeLoader, stricter
    except _Refused as exc:
        raise ScenarioError(f"{source}: {exc}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None)
        raise ScenarioError(f"{source}: malformed YAML{where}"
                            + (f": {problem}" if problem else "")) from None
    if not isinstance(data, dict):
        raise ScenarioError(f"{source}: {what} must be a YAML mapping of fields")
    return data


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a preset by name or a YAML file by path; :class:`ScenarioError` on bad input."""
    text, source = _read_source(str(name_or_path))
    data = parse_yaml(text, source)
    data.setdefault("name", Path(source).stem)
    controller = data.get("controller")
    if isinstance(controller, str) and is_file_reference(controller) and Path(source).is_file():
        ref = Path(controller.split(".py")[0] + ".py").expanduser()
        if not ref.is_absolute():  # relative to the scenario file
            data["controller"] = str(Path(source).resolve().parent / controller)
    return _validate(data, source)


def _read_source(name: str) -> tuple[str, str]:
    presets = resources.files("quadswarm.presets")
    preset = presets / f"{name}.yaml"
    if preset.is_file():
        return preset.read_text(), name
    path = Path(name)
    if path.is_dir():
        raise ScenarioError(f"{path}: is a directory, not a scenario file")
    if path.is_file():
        try:
            return path.read_text(encoding="utf-8"), str(path)
        except UnicodeDecodeError:
            raise ScenarioError(f"{path}: not a text (UTF-8) file") from None
        except OSError as exc:
            raise ScenarioError(f"{path}: cannot read the file ({exc.strerror})") from None
    known = ", ".join(list_presets())
    raise ScenarioError(f"unknown scenario {name!r}: neither a preset ({known}) nor a file")


def _validate(data: dict[str, Any], source: str) -> Scenario:
    """Strict validation: through JSON, so that no boolean or string passes for a number."""
    try:
        return Scenario.model_validate_json(_json(data), strict=True)
    except ValidationError as exc:
        raise ScenarioError(f"{source}: {describe_errors(exc)}") from None
    except TypeError as exc:
        raise ScenarioError(f"{source}: {exc}") from None


def _json(data: Any) -> str:
    try:
        return json.dumps(data, default=_json_default)
    except (TypeError, ValueError) as exc:  # a non-scalar mapping key, a recursive structure
        raise TypeError(f"not a scenario: {exc}") from None


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray | np.generic):
        return obj.tolist()
    if isinstance(obj, set | frozenset):
        return sorted(obj, key=repr)
    return str(obj)  # dates, bytes, ...: refused as "not a number" where a number is expected


_UNION_TAG = re.compile(r"[a-z-]+\[.*\]|float|int|str|bool|none|constrained-\w+|function-\w+")


def describe_errors(exc: ValidationError, prefix: str = "") -> str:
    """Every error of ``exc`` on one line: ``where: what; where: what``.

    Of the alternatives of a union (``1.5`` or ``[1, 2, 3]``) the one that got furthest is
    reported; a missing tuple entry reads "expected 3 values".
    """
    chosen: dict[tuple, tuple[tuple, dict]] = {}
    for err in exc.errors():
        loc = tuple(err["loc"])
        tag = next((k for k, p in enumerate(loc)
                    if isinstance(p, str) and _UNION_TAG.fullmatch(p)), None)
        key = loc[:tag] if tag is not None else loc + (len(chosen),)
        if key not in chosen or len(loc) > len(chosen[key][0]):
            chosen[key] = (loc, err)
    parts = []
    for loc, err in chosen.values():
        msg = err["msg"].removeprefix("Value error, ")
        tuple_tag = next((p for p in loc if isinstance(p, str) and p.startswith("tuple[")), None)
        if err["type"] == "missing" and tuple_tag and isinstance(loc[-1], int):
            loc, msg = loc[:-1], f"expected {tuple_tag.count(',') + 1} values"
        elif err["type"].endswith("_type") and isinstance(err.get("input"), bool | str | int):
            msg += f", got {json.dumps(err['input'])}"
        where = prefix
        for p in loc:
            if isinstance(p, int):
                where += f"[{p}]"
            elif not _UNION_TAG.fullmatch(str(p)):
                where += f".{p}" if where else str(p)
        parts.append(f"{where}: {msg}" if where else msg)
    return "; ".join(dict.fromkeys(parts))


class _Refused(yaml.YAMLError):
    """A YAML document refused by :class:`_StrictLoader` (the message is the whole line)."""


class _StrictLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that refuses keys given twice, nesting deeper than
    :data:`MAX_YAML_DEPTH` and alias bombs, and reads ``1e3`` as a number (YAML 1.2)."""

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent: Any, index: Any) -> Any:
        self._depth += 1
        try:
            if self._depth > MAX_YAML_DEPTH:
                line = self.peek_event().start_mark.line + 1
                raise _Refused(f"line {line}: YAML nested deeper than {MAX_YAML_DEPTH} levels")
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def get_single_data(self) -> Any:
        node = self.get_single_node()
        if node is None:
            return None
        sizes: dict[int, int] = {}
        added = _expanded_size(node, sizes, set()) - len(sizes)
        if added > MAX_ALIAS_EXPANSION:
            raise _Refused(f"YAML aliases expand the document by {added:,} values, more than "
                           f"{MAX_ALIAS_EXPANSION:,}")
        return self.construct_document(node)

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        first: dict[Any, int] = {}
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue
            key = self.construct_object(key_node, deep=True)
            line = key_node.start_mark.line + 1
            try:
                if key in first:
                    raise _Refused(f"line {line}: key {key!r} given twice (first on line "
                                   f"{first[key]})")
            except TypeError:  # unhashable key: SafeLoader says so
                break
            first[key] = line
        return super().construct_mapping(node, deep)


_StrictLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"), list("-+0123456789"))


def _expanded_size(node: yaml.Node, sizes: dict[int, int], open_: set[int]) -> int:
    """Number of values of ``node`` with every alias expanded (``sizes``: memo by node)."""
    key = id(node)
    if key in sizes:
        return sizes[key]
    if key in open_:
        raise _Refused(f"line {node.start_mark.line + 1}: a YAML alias refers to itself")
    open_.add(key)
    size = 1
    if isinstance(node, yaml.SequenceNode):
        size += sum(_expanded_size(v, sizes, open_) for v in node.value)
    elif isinstance(node, yaml.MappingNode):
        size += sum(_expanded_size(k, sizes, open_) + _expanded_size(v, sizes, open_)
                    for k, v in node.value)
    open_.discard(key)
    sizes[key] = size
    return size


# --- building a setup --------------------------------------------------------------------------


def build_setup(scenario: Scenario, controller: str | None = None) -> SimulationSetup:
    """Translate a scenario into the arrays of a :class:`SimulationSetup`.

    ``controller`` overrides the scenario's controller name (its options, if the scenario gives
    any under ``controller_options``, still apply).
    """
    check_resources(scenario, controller or scenario.controller)
    try:
        return _build(scenario, controller or scenario.controller)
    except (ValueError, KeyError) as exc:  # graph, vehicle, timing or option errors
        raise ScenarioError(f"{scenario.name}: {exc}") from None


def _build(sc: Scenario, controller: str) -> SimulationSetup:
    rng = np.random.default_rng(sc.seed)
    formation = build_formation(sc.formation)
    n = formation.n_agents
    nominal_params = QuadParams.dji_f450().with_overrides(**sc.vehicle.overrides)
    true_params = _true_params(sc.uncertainty, nominal_params, n, rng)
    v = sc.vehicle
    mixer = mixer_matrix(nominal_params)
    plant = Plant(
        np.stack([p.plant_record(v.drag, v.gyroscopic, v.friction, v.friction_form == "odd")
                  for p in true_params]),
        mixer, np.linalg.inv(mixer), float(nominal_params.rotor_speed_max_radps),
        _allocation(v), no_rotor_faults(n), no_ground(),
        LAYOUTS[sc.state_layout]())
    leader = build_leader(sc.leader)
    x0 = _initial_state(sc.initial, formation, leader, rng)
    gusts = _gusts(sc.disturbances.gusts, true_params)
    wind = _wind(sc.disturbances.wind, sc.duration_s, n, rng)
    key = int(rng.integers(0, 2**64, dtype=np.uint64))  # last: changes none of the draws above
    spec = get_controller(controller)
    options = spec.validated_options(sc.options_for(spec, controller))
    check_solve_converges(formation.adjacency, formation.pinning, options)
    period = sc.control_period_s or sc.dt_s
    check_graph_supported(formation.adjacency, formation.pinning, options, period)
    timing = Timing.of(sc.duration_s, sc.dt_s, period, sc.record_period_s)
    phases = _schedule(sc.network, formation)
    for k, (a, b) in enumerate(phases):
        try:
            check_solve_converges(a, b, options)
        except ValueError as exc:
            raise ValueError(f"network.schedule[{k}]: {exc}") from None
    _check_losses(sc, formation, phases)
    network, delivery = _delivery(sc, formation, phases, period, key)
    plant = plant._replace(rotor_faults=_rotor_faults(sc.faults, n, plant),
                           ground=_ground(sc, x0))
    params, state = spec.instantiate(options, x0, period)
    nominal = nominal_records(nominal_params.mass_kg, nominal_params.inertia_kgm2,
                              nominal_params.gravity_mps2, n)
    ctrl = ControllerData(params.reshape(1), state, np.zeros(n, spec.work_dtype), nominal)
    s = sc.safety
    safety = Safety(math.cos(math.radians(s.tilt_limit_deg)), float(s.ground_z_m),
                    float(s.flyaway_m))
    disturbances = Disturbances(gusts, _discrete_gusts(sc.disturbances.discrete_gusts), wind)
    inputs = Inputs(timing, plant, ctrl, network, Leader(leader.base, leader.terms),
                    disturbances, safety, delivery, _sensors(sc.sensors, key, n),
                    _agent_losses(sc.faults, n, period))
    return SimulationSetup(
        name=sc.name, controller=spec, controller_options=options, formation=formation,
        inputs=inputs, x0=x0, leader=leader, seed=sc.seed,
        attrs=_provenance(sc, spec, controller),
    )


def _provenance(sc: Scenario, spec: Controller, chosen: str) -> dict[str, str]:
    """The dataset attributes of what was flown: the resolved scenario with the controller
    ``chosen`` (a file's as an absolute ``path.py:NAME``, its options under that key, so that
    the saved scenario flies again from any folder) and, for a file, its path and the digest
    of its source."""
    recorded = spec.source or spec.name
    options = {recorded if k == chosen else k: v for k, v in sc.controller_options.items()}
    attrs = {"scenario_yaml": sc.model_copy(
        update={"controller": recorded, "controller_options": options}).to_yaml()}
    if spec.source:
        attrs.update(controller_source=spec.source,
                     controller_source_sha256=spec.tag.rsplit(":", 1)[-1])
    return attrs


def build_formation(fc: FormationConfig) -> graph_mod.Formation:
    """Formation (graph + offsets) from its configuration."""
    if fc.shape == "paper-triangle" and fc.n_agents not in (None, 3):
        raise ValueError(f"formation.n_agents is {fc.n_agents} but the paper-triangle "
                         "formation has 3 followers")
    if fc.shape == "paper-triangle" and fc.graph == "paper-chain":
        base = graph_mod.paper_triangle()
        return graph_mod.Formation(base.adjacency, _pinning(fc, 3), base.offsets_m)
    offsets = _offsets(fc)
    n = offsets.shape[0]
    if n == 0:
        raise ValueError("a formation needs at least one follower")
    if fc.n_agents is not None and fc.n_agents != n:
        raise ValueError(f"formation.n_agents is {fc.n_agents} but the {fc.shape} formation "
                         f"has {n} followers")
    if fc.graph == "custom":
        if fc.adjacency is None:
            raise ValueError("formation.graph 'custom' needs formation.adjacency")
        adjacency = np.array(fc.adjacency, dtype=float)
    else:
        adjacency = _named_graph(fc.graph, n)
    return graph_mod.Formation(adjacency, _pinning(fc, n), offsets)


def _named_graph(name: str, n: int) -> np.ndarray:
    """The adjacency of a named graph of n followers."""
    return {
        "paper-chain": graph_mod.chain_graph, "chain": graph_mod.chain_graph,
        "ring": graph_mod.ring_graph,
        "ring-directed": lambda k: graph_mod.ring_graph(k, bidirectional=False),
        "complete": lambda k: np.ones((k, k)) - np.eye(k),
        "grid": graph_mod.grid_graph,
    }[name](n)


def _pinning(fc: FormationConfig | GraphPhaseConfig, n: int,
             where: str = "formation") -> np.ndarray:
    """Leader weights b_i: given, from 1-based ``pinned_agents`` (weight 1), or b = e_1."""
    if fc.pinning is not None:
        return np.array(fc.pinning, dtype=float)
    if fc.pinned_agents == "all":
        return np.ones(n)
    b = np.zeros(n)
    for k in [1] if fc.pinned_agents is None else fc.pinned_agents:  # [] pins none
        if not 1 <= k <= n:
            raise ValueError(f"{where}.pinned_agents: {k} is not a follower (1..{n})")
        b[k - 1] = 1.0
    return b


def build_leader(lc: LeaderConfig) -> trajectory.SumOfSines:
    """Leader trajectory from its configuration (eqs 63, 65, hover, or sinusoids)."""
    if lc.type == "circle":
        return trajectory.circle(lc.radius_m, lc.omega_rad_s, lc.altitude_m, lc.center_m)
    if lc.type == "figure-eight":
        return trajectory.figure_eight(lc.radius_m, lc.omega_rad_s, lc.altitude_m, lc.center_m)
    if lc.type == "hover":
        return trajectory.hover(lc.position_m)
    return _sum_of_sines(lc.axes, ("x", "y", "z"))


def _sum_of_sines(axes: dict[str, AxisSignal], names: tuple[str, ...]) -> trajectory.SumOfSines:
    spec = []
    for name in names:
        a = axes.get(name, AxisSignal())
        spec.append({"offset": a.offset, "rate": a.rate,
                     "terms": [(t.amplitude, t.omega_rad_s, t.phase_rad) for t in a.terms]})
    return trajectory.SumOfSines.from_axes(spec)


def _true_params(uc: UncertaintyConfig, nominal: QuadParams, n: int,
                 rng: np.random.Generator) -> list[QuadParams]:
    """Per-agent plant parameters: nominal × (1 + common + per-agent + random factor)."""
    mass = np.full(n, uc.mass)
    inertia = np.full(n, uc.inertia)
    for name, arr, per_agent in (("per_agent_mass", mass, uc.per_agent_mass),
                                 ("per_agent_inertia", inertia, uc.per_agent_inertia)):
        if per_agent is not None:
            if len(per_agent) != n:
                raise ValueError(f"uncertainty.{name} needs {n} values, got {len(per_agent)}")
            arr += np.asarray(per_agent)
    if uc.random_mass is not None:
        mass += rng.uniform(*uc.random_mass, size=n)
    if uc.random_inertia is not None:
        inertia += rng.uniform(*uc.random_inertia, size=n)
    return [nominal.scaled(m, j) for m, j in zip(mass, inertia, strict=True)]


def _initial_state(ic: InitialConfig, formation: graph_mod.Formation,
                   leader: trajectory.SumOfSines, rng: np.random.Generator) -> np.ndarray:
    n = formation.n_agents
    x0 = np.zeros((n, 12))
    if ic.positions_m is not None:
        if len(ic.positions_m) != n:
            raise ValueError(f"initial.positions_m needs {n} positions, got {len(ic.positions_m)}")
        x0[:, 0:3] = ic.positions_m
    else:  # on the ground below their formation slots
        x0[:, 0:3] = leader.evaluate(0.0)[0] + formation.offsets_m
        x0[:, 2] = ic.altitude_m
    if ic.velocities_mps is not None:
        if len(ic.velocities_mps) != n:
            raise ValueError(f"initial.velocities_mps needs {n} vectors")
        x0[:, 3:6] = ic.velocities_mps
    if ic.random_spread_m > 0:
        x0[:, 0:2] += rng.uniform(-ic.random_spread_m, ic.random_spread_m, size=(n, 2))
    return x0


def _gusts(gc: GustConfig | None, params: list[QuadParams]) -> Gusts:
    n = len(params)
    if gc is None:
        g = no_gusts()
        return Gusts(g.base, g.terms, 0.0, math.inf, np.zeros((n, 6)))
    gusts = paper_gusts() if gc.model == "paper-eq62" else _sum_of_sines(
        gc.axes, ("x", "y", "z", "phi", "theta", "psi"))
    if gc.units == "acceleration":
        gain = np.ones((n, 6))
    else:  # eq 11 reading: forces [N] and torques [N m] inside the 1/m, 1/J brackets
        gain = np.array([[1 / p.mass_kg] * 3 + [1 / j for j in p.inertia_kgm2] for p in params])
    off = math.inf if gc.off_s is None else float(gc.off_s)
    return Gusts(gusts.base, gusts.terms, float(gc.on_s), off, gain)


def _discrete_gusts(configs: list[DiscreteGustConfig]) -> DiscreteGusts:
    if not configs:
        return no_discrete_gusts()
    accel = np.zeros((len(configs), 6))
    accel[:, 0:3] = [c.accel_mps2 for c in configs]
    return DiscreteGusts(np.array([c.on_s for c in configs], dtype=float),
                         np.array([c.length_s for c in configs], dtype=float),
                         np.array([c.wind_mps for c in configs], dtype=float), accel)


def _wind(wc: WindConfig | None, duration_s: float, n: int, rng: np.random.Generator) -> Wind:
    if wc is None:
        return Wind(np.zeros((1, 1, 3)), 1.0, np.zeros(n, dtype=np.int64), np.zeros(3))
    samples = int(math.ceil(duration_s / wc.sample_period_s)) + 2
    streams = 1 if wc.shared else n
    turbulence = None
    if wc.dryden is not None:
        d = wc.dryden
        turbulence = DrydenTurbulence(w20_mps=d.w20_mps, altitude_m=d.altitude_m,
                                      airspeed_mps=d.airspeed_mps,
                                      airspeed_floor_mps=d.airspeed_floor_mps)
    series = wind_series(samples, wc.sample_period_s, rng, wc.mean_mps, turbulence, streams)
    stream = np.zeros(n, dtype=np.int64) if wc.shared else np.arange(n, dtype=np.int64)
    kd = np.broadcast_to(np.asarray(wc.drag_per_m, dtype=float), (3,)).copy()
    return Wind(np.ascontiguousarray(series), float(wc.sample_period_s), stream, kd)


# --- imperfections (docs/faults.md) --------------------------------------------------------------


def _control_instant(t_s: float, period_s: float) -> int:
    """The first control instant at or after ``t_s``."""
    return max(0, math.ceil(t_s / period_s - 1e-9))


def _schedule(nc: NetworkConfig, formation: graph_mod.Formation
              ) -> list[tuple[np.ndarray, np.ndarray]]:
    """(adjacency, pinning) of every graph of the schedule, each checked like the formation's
    (every follower reachable from the leader)."""
    n = formation.n_agents
    out = []
    for k, phase in enumerate(nc.schedule):
        where = f"network.schedule[{k}]"
        if phase.graph == "custom":
            a = np.array(phase.adjacency, dtype=float)
            if a.shape != (n, n):
                raise ValueError(f"{where}.adjacency must be {n} x {n} (the formation's "
                                 f"followers), got {len(phase.adjacency)} rows")
        else:
            a = _named_graph(phase.graph, n)
        if phase.pinning is None and phase.pinned_agents is None:
            b = np.array(formation.pinning)
        else:
            if phase.pinning is not None and len(phase.pinning) != n:
                raise ValueError(f"{where}.pinning has {len(phase.pinning)} weights but the "
                                 f"formation has {n} followers")
            b = _pinning(phase, n, where)
        try:
            graph_mod.Formation(a, b, formation.offsets_m)
        except graph_mod.GraphError as exc:
            raise ValueError(f"{where}: {exc}") from None
        out.append((a, b))
    return out


def _check_losses(sc: Scenario, formation: graph_mod.Formation,
                  phases: list[tuple[np.ndarray, np.ndarray]]) -> None:
    """Lost agents name followers; a landing needs the ground; with ``neighbours: drop`` the
    followers that remain must stay reachable from the leader in every graph."""
    n = formation.n_agents
    for where, items in (("faults.rotors", sc.faults.rotors),
                         ("faults.agents_lost", sc.faults.agents_lost)):
        for k, item in enumerate(items):
            if item.agent > n:
                raise ValueError(f"{where}[{k}].agent: {item.agent} is not a follower (1..{n})")
    lost = [a for a in sc.faults.agents_lost if a.at_s <= sc.duration_s]
    if any(a.fate == "land" for a in lost) and sc.ground is None:
        raise ValueError("faults.agents_lost: fate 'land' needs a ground (the ground section)")
    gone = [a.agent - 1 for a in lost]
    for k, (a, b) in enumerate([(formation.adjacency, formation.pinning), *phases]):
        a, b = np.array(a), np.array(b)
        for loss in lost:
            j = loss.agent - 1
            if loss.neighbours == "repin":
                b += a[:, j]
            a[:, j] = 0.0
        stay = [i for i in range(n) if i not in gone]
        cut = [stay[i] + 1 for i in graph_mod._unreachable_from_leader(
            a[np.ix_(stay, stay)], b[stay])]
        if cut:
            graph = "the formation's graph" if k == 0 else f"network.schedule[{k - 1}]"
            raise ValueError(
                f"faults.agents_lost: with neighbours 'drop', follower(s) "
                f"{', '.join(map(str, cut))} lose every path from the leader in {graph} once "
                f"follower(s) {', '.join(str(g + 1) for g in gone)} are lost (use 'repin')")


def _delivery(sc: Scenario, formation: graph_mod.Formation,
              phases: list[tuple[np.ndarray, np.ndarray]], period: float,
              key: int) -> tuple[graph_mod.Network, graph_mod.Delivery]:
    nc = sc.network
    loss, delay, drop = nc.loss, nc.delay or DelayConfig(), nc.dropouts
    drop_p = restore_p = 0.0
    if drop is not None and drop.rate_per_s > 0:
        drop_p = -math.expm1(-drop.rate_per_s * period)
        restore_p = -math.expm1(-period / drop.mean_outage_s)
    return graph_mod.delivery_model(
        formation, key=key, loss=None if loss is None else loss.model,
        loss_rate=0.0 if loss is None else loss.rate,
        mean_burst_length=1.0 if loss is None else loss.mean_burst_length,
        delay=delay.periods, jitter=delay.jitter_periods, phases=phases,
        **_schedule_instants(nc, period),
        drop_p=drop_p, restore_p=restore_p, agents_lost=bool(sc.faults.agents_lost),
        on=nc.imperfect)


def _schedule_instants(nc: NetworkConfig, period: float) -> dict[str, Any]:
    """The schedule's start of each graph and its cycle in control instants: ``from_s`` rounded
    up to one, ``cycle_s`` a whole number of control periods; every graph of a cycle gets at
    least one instant (rounding made two graphs start together, or stretched the cycle)."""
    starts = [_control_instant(p.from_s, period) for p in nc.schedule]
    for k in range(1, len(starts)):
        if starts[k] == starts[k - 1]:
            raise ValueError(
                f"network.schedule[{k - 1}] and [{k}] start at the same control instant "
                f"(from_s {nc.schedule[k - 1].from_s:g} and {nc.schedule[k].from_s:g} s, "
                f"control period {period:g} s): graph {k - 1} would never be in effect")
    if nc.cycle_s is None:
        return {"phase_start": starts, "cycle": 0}
    cycle = round(nc.cycle_s / period)
    if cycle < 1 or abs(cycle * period - nc.cycle_s) > 1e-9 * max(nc.cycle_s, period):
        raise ValueError(f"network.cycle_s = {nc.cycle_s:g} s must be a whole multiple of the "
                         f"control period {period:g} s")
    if starts and starts[-1] >= cycle:
        raise ValueError(f"network.schedule[{len(starts) - 1}] starts at the control instant "
                         f"{starts[-1]}, not before the end of the cycle ({cycle} instants): it "
                         "would never be in effect")
    return {"phase_start": starts, "cycle": cycle}


def _sensors(sc: SensorsConfig | None, key: int, n: int) -> Sensors:
    if sc is None:
        return perfect_sensors(n)
    sigma, bias = np.zeros(12), np.zeros(12)
    for k, channel in enumerate((sc.position, sc.velocity, sc.attitude, sc.rate)):
        sigma[3 * k : 3 * k + 3] = channel.sigma
        bias[3 * k : 3 * k + 3] = channel.bias
    return noisy_sensors(True, key, sigma, bias, n)


def _allocation(v: VehicleConfig) -> int:
    """``Plant.limited``: ideal actuators, or the limits with the allocation chosen."""
    if not v.actuator_limits:
        return IDEAL
    return TORQUE_PRIORITY if v.allocation == "torque-priority" else THRUST_PRIORITY


STUCK_SPEED_MAX_RADPS = 1e100
"""Bound on a stuck rotor's speed with ideal actuators (its thrust κ Ω² stays finite)."""


def _rotor_faults(fc: FaultsConfig, n: int, plant: Plant) -> RotorFaults:
    """The rotor faults; a stuck rotor turns at most Ω_max with the actuator limits on."""
    faults = no_rotor_faults(n)
    if not fc.rotors:
        return faults
    top = plant.rotor_speed_max_radps if plant.limited else STUCK_SPEED_MAX_RADPS
    for k, f in enumerate(fc.rotors):
        i, r = f.agent - 1, f.rotor - 1
        faults.start_s[i, r] = f.from_s
        if f.kind == "stuck" and f.stuck_speed_radps > top:
            bound = ("the rotors' maximum speed (vehicle.rotor_speed_max_radps) with "
                     "actuator_limits on" if plant.limited else "the bound for ideal actuators")
            raise ValueError(f"faults.rotors[{k}].stuck_speed_radps = {f.stuck_speed_radps:g} "
                             f"rad/s is above {top:g} rad/s, {bound}")
        if f.kind == "stuck":
            faults.stuck_radps[i, r] = f.stuck_speed_radps
        else:
            faults.factor[i, r], faults.ramp_s[i, r] = f.effectiveness, f.ramp_s
    return faults._replace(on=True)


def _agent_losses(fc: FaultsConfig, n: int, period: float) -> AgentLosses:
    losses = no_agent_losses(n)
    if not fc.agents_lost:
        return losses
    for a in fc.agents_lost:
        i = a.agent - 1
        losses.lost_from[i] = _control_instant(a.at_s, period)
        losses.neighbours[i] = graph_mod.LOST_REPIN if a.neighbours == "repin" else \
            graph_mod.LOST_DROP
        losses.land[i], losses.land_speed_mps[i] = a.fate == "land", a.land_speed_mps
    return losses._replace(on=True)


def _ground(sc: Scenario, x0: np.ndarray) -> Ground:
    gc = sc.ground
    if gc is None:
        return no_ground()
    if sc.safety.ground_z_m >= gc.height_m:
        raise ValueError(f"safety.ground_z_m = {sc.safety.ground_z_m:g} m must be below "
                         f"ground.height_m = {gc.height_m:g} m (the ground holds the agents "
                         "above it)")
    below = np.flatnonzero(x0[:, 2] < gc.height_m - 1e-9)
    if below.size:
        raise ValueError(f"initial: follower(s) {', '.join(str(i + 1) for i in below)} start "
                         f"below the ground (ground.height_m = {gc.height_m:g} m)")
    return Ground(True, float(gc.height_m), float(gc.friction), float(gc.crash_speed_mps))
