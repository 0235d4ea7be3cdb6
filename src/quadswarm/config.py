"""Scenario files: validated YAML (pydantic) and their translation into a simulation setup.

Every field is documented in ``docs/scenarios.md``. A scenario is named by a preset name
(``quadswarm scenarios`` lists them; they live in ``quadswarm/presets``) or a file path.

Randomness: one ``numpy.random.Generator`` per run, ``default_rng(seed)``, drawn in this order:
per-agent parametric uncertainty, initial-position spread, wind turbulence.
"""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from . import graph as graph_mod
from . import trajectory
from .controllers import get_controller
from .controllers.common import check_solve_converges, nominal_vector
from .disturbances import no_gusts, paper_gusts
from .dotted import apply_changes
from .simulator import SimulationSetup
from .vehicle import QuadParams, mixer_matrix
from .wind import DrydenTurbulence, wind_series

__all__ = ["Scenario", "ScenarioError", "build_setup", "list_presets", "load_scenario"]

Vec3 = tuple[float, float, float]
Positive = Annotated[float, Field(gt=0)]


class ScenarioError(ValueError):
    """A scenario that cannot be loaded or built; the message is one readable line."""


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class VehicleConfig(_Model):
    preset: Literal["dji_f450"] = "dji_f450"
    overrides: dict[str, float | list[float]] = Field(default_factory=dict)
    drag: bool = True
    gyroscopic: bool = True
    friction: bool = True
    friction_form: Literal["literal", "odd"] = "literal"
    actuator_limits: bool = False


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

    @model_validator(mode="after")
    def _one_pinning(self) -> FormationConfig:
        if self.pinning is not None and self.pinned_agents is not None:
            raise ValueError("give either pinning (weights) or pinned_agents (indices), not both")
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
    units: Literal["acceleration", "force"] = "acceleration"
    axes: dict[Literal["x", "y", "z", "phi", "theta", "psi"], AxisSignal] = Field(
        default_factory=dict)


class DrydenConfig(_Model):
    w20_mps: float = Field(ge=0)
    altitude_m: Positive = 3.0
    airspeed_mps: Positive | None = None
    airspeed_floor_mps: Positive = 1.0


class WindConfig(_Model):
    mean_mps: Vec3 = (0.0, 0.0, 0.0)
    dryden: DrydenConfig | None = None
    drag_per_m: float | Vec3 = 0.04
    shared: bool = True
    sample_period_s: Positive = 0.01


class DisturbanceConfig(_Model):
    gusts: GustConfig | None = None
    wind: WindConfig | None = None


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
    seed: int = Field(0, ge=0)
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

    @model_validator(mode="after")
    def _check_controllers(self) -> Scenario:
        for name in {self.controller, *self.controller_options}:
            spec = get_controller(name)
            spec.options(self.controller_options.get(name))
        return self

    def with_changes(self, changes: dict[str, Any] | None = None, /, **fields: Any) -> Scenario:
        """Validated copy with fields replaced, named by top-level name (``seed=3``) or dotted
        path (``{"disturbances.wind.dryden.w20_mps": 12.0}``, see :mod:`quadswarm.dotted`)."""
        try:
            data = apply_changes(self.model_dump(), {**(changes or {}), **fields})
        except ValueError as exc:
            raise ScenarioError(f"{self.name}: {exc}") from None
        return _validate(data, self.name)

    def to_yaml(self) -> str:
        """The fully resolved scenario as YAML (stored with every result)."""
        return yaml.safe_dump(self.model_dump(mode="json"), sort_keys=False)


# --- loading ---------------------------------------------------------------------------------


def list_presets() -> dict[str, str]:
    """Preset name → one-line description."""
    out = {}
    for entry in sorted(resources.files("quadswarm.presets").iterdir(), key=lambda p: p.name):
        if entry.name.endswith(".yaml"):
            data = yaml.safe_load(entry.read_text()) or {}
            lines = str(data.get("description", "")).strip().splitlines()
            out[entry.name.removesuffix(".yaml")] = lines[0] if lines else ""
    return out


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a preset by name or a YAML file by path; :class:`ScenarioError` on bad input."""
    text, source = _read_source(str(name_or_path))
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise ScenarioError(f"{source}: malformed YAML{where}") from None
    if not isinstance(data, dict):
        raise ScenarioError(f"{source}: a scenario must be a YAML mapping of fields")
    data.setdefault("name", Path(source).stem)
    return _validate(data, source)


def _read_source(name: str) -> tuple[str, str]:
    presets = resources.files("quadswarm.presets")
    preset = presets / f"{name}.yaml"
    if preset.is_file():
        return preset.read_text(), name
    path = Path(name)
    if path.is_file():
        try:
            return path.read_text(), str(path)
        except (OSError, UnicodeDecodeError) as exc:
            raise ScenarioError(f"{path}: cannot read the file ({exc})") from None
    known = ", ".join(list_presets())
    raise ScenarioError(f"unknown scenario {name!r}: neither a preset ({known}) nor a file")


def _validate(data: dict[str, Any], source: str) -> Scenario:
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(p) for p in err["loc"]) or "(top level)"
        msg = err["msg"].removeprefix("Value error, ")
        more = f" (and {exc.error_count() - 1} more)" if exc.error_count() > 1 else ""
        raise ScenarioError(f"{source}: {where}: {msg}{more}") from None


# --- building a setup --------------------------------------------------------------------------


def build_setup(scenario: Scenario, controller: str | None = None) -> SimulationSetup:
    """Translate a scenario into the arrays of a :class:`SimulationSetup`.

    ``controller`` overrides the scenario's controller name (its options, if the scenario gives
    any under ``controller_options``, still apply).
    """
    try:
        setup = _build(scenario, controller or scenario.controller)
        setup.steps()  # timing multiples
        return setup
    except (ValueError, KeyError) as exc:  # graph, vehicle, timing or option errors
        raise ScenarioError(f"{scenario.name}: {exc}") from None


def _build(sc: Scenario, controller: str) -> SimulationSetup:
    rng = np.random.default_rng(sc.seed)
    formation = build_formation(sc.formation)
    n = formation.n_agents
    nominal_params = QuadParams.dji_f450().with_overrides(**sc.vehicle.overrides)
    true_params = _true_params(sc.uncertainty, nominal_params, n, rng)
    v = sc.vehicle
    plant = np.array([
        p.plant_vector(v.drag, v.gyroscopic, v.friction, v.friction_form == "odd")
        for p in true_params
    ])
    nominal = np.tile(nominal_vector(nominal_params.mass_kg, nominal_params.inertia_kgm2,
                                     nominal_params.gravity_mps2), (n, 1))
    leader = build_leader(sc.leader)
    x0 = _initial_state(sc.initial, formation, leader, rng)
    gusts, gust_on, gust_gain = _gusts(sc.disturbances.gusts, true_params)
    wind, wind_dt, stream, kd = _wind(sc.disturbances.wind, sc.duration_s, n, rng)
    spec = get_controller(controller)
    options = spec.options(sc.controller_options.get(controller))
    check_solve_converges(formation.adjacency, formation.pinning, options)
    period = sc.control_period_s or sc.dt_s
    return SimulationSetup(
        name=sc.name, controller=spec, controller_options=options,
        formation=formation, plant=plant, nominal=nominal,
        mixer=mixer_matrix(nominal_params),
        rotor_speed_max_radps=nominal_params.rotor_speed_max_radps,
        actuator_limits=v.actuator_limits, x0=x0, leader=leader, gusts=gusts,
        gust_on_s=gust_on, gust_gain=gust_gain, wind=wind, wind_dt_s=wind_dt,
        wind_stream=stream, wind_drag_per_m=kd, duration_s=sc.duration_s, dt_s=sc.dt_s,
        control_period_s=period, record_period_s=sc.record_period_s,
        tilt_limit_rad=math.radians(sc.safety.tilt_limit_deg), ground_z_m=sc.safety.ground_z_m,
        flyaway_m=sc.safety.flyaway_m, seed=sc.seed,
        attrs={"scenario_yaml": sc.model_copy(update={"controller": controller}).to_yaml()},
    )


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
    if fc.n_agents is not None and fc.n_agents != n:
        raise ValueError(f"formation.n_agents is {fc.n_agents} but the {fc.shape} formation "
                         f"has {n} followers")
    if fc.graph == "custom":
        if fc.adjacency is None:
            raise ValueError("formation.graph 'custom' needs formation.adjacency")
        adjacency = np.array(fc.adjacency, dtype=float)
    else:
        adjacency = {
            "paper-chain": graph_mod.chain_graph, "chain": graph_mod.chain_graph,
            "ring": graph_mod.ring_graph,
            "ring-directed": lambda k: graph_mod.ring_graph(k, bidirectional=False),
            "complete": lambda k: np.ones((k, k)) - np.eye(k),
            "grid": graph_mod.grid_graph,
        }[fc.graph](n)
    return graph_mod.Formation(adjacency, _pinning(fc, n), offsets)


def _pinning(fc: FormationConfig, n: int) -> np.ndarray:
    """Leader weights b_i: given, from 1-based ``pinned_agents`` (weight 1), or b = e_1."""
    if fc.pinning is not None:
        return np.array(fc.pinning, dtype=float)
    if fc.pinned_agents == "all":
        return np.ones(n)
    b = np.zeros(n)
    for k in fc.pinned_agents or [1]:
        if not 1 <= k <= n:
            raise ValueError(f"formation.pinned_agents: {k} is not a follower (1..{n})")
        b[k - 1] = 1.0
    return b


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


def _gusts(gc: GustConfig | None, params: list[QuadParams]):
    n = len(params)
    if gc is None:
        return no_gusts(), 0.0, np.zeros((n, 6))
    gusts = paper_gusts() if gc.model == "paper-eq62" else _sum_of_sines(
        gc.axes, ("x", "y", "z", "phi", "theta", "psi"))
    if gc.units == "acceleration":
        gain = np.ones((n, 6))
    else:  # eq 11 reading: forces [N] and torques [N m] inside the 1/m, 1/J brackets
        gain = np.array([[1 / p.mass_kg] * 3 + [1 / j for j in p.inertia_kgm2] for p in params])
    return gusts, gc.on_s, gain


def _wind(wc: WindConfig | None, duration_s: float, n: int, rng: np.random.Generator):
    if wc is None:
        return np.zeros((1, 1, 3)), 1.0, np.zeros(n, dtype=np.int64), np.zeros(3)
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
    return np.ascontiguousarray(series), wc.sample_period_s, stream, kd

