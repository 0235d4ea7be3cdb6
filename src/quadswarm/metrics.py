"""Performance metrics of a run (paper Tables 2-5, paper-notes §7).

:func:`compute_metrics` turns a run dataset (layout of ``docs/timeseries.md``) into a plain,
JSON-serializable dict with a fixed schema: settling time and RMSE of the formation error per
agent and axis, adjacent and leader distances, peak inputs and tilt, and a chattering index.

Settling time (the paper says "within a range of 2.5 % concerning the origin", reference unstated)
is defined here as the time from the first sample to the first recorded instant after the last
sample with ``|e| > band``, where ``band = max(band_fraction * |e_ref|, abs_floor)`` and ``e_ref``
is ``e(0)`` (``reference="initial"``) or ``max |e|`` (``reference="peak"``). The band is closed
(``|e| == band`` is inside). No interpolation between samples: the result lies on the time grid.
It is ``None`` when the signal never settles: outside the band at the last sample, or inside it
only at the last sample (a single sample cannot show that it *stays* in the band).

Lost agents (``docs/faults.md``): the followers lost during the run (the dataset's
``loss_time``) are left out of every metric; ``agents`` names the followers the metrics cover
and ``agents_lost`` the others with their loss times.

All reductions are vectorized over agents and axes and done in blocks of samples, so that large
runs (10^3 agents x 10^4 samples) need no temporaries of the size of the whole run.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from typing import Any, Literal

import numpy as np
import xarray as xr
from pydantic import BaseModel, ConfigDict, Field

from .graph import adjacent_pairs
from .results import ANGLES, AXES, CONTROLS

__all__ = [
    "METRICS_SCHEMA_VERSION",
    "Metrics",
    "compute_metrics",
    "metrics_json_schema",
    "rmse",
    "settling_time",
    "total_variation_rate",
]

METRICS_SCHEMA_VERSION = "1.1"
"""Version of the ``metrics.json`` schema (:class:`Metrics`); a change of a key's meaning or a
removed key raises the major number, an added key the minor number."""

Reference = Literal["initial", "peak"]
_REFERENCES = ("initial", "peak")
_BLOCK_ELEMENTS = 1 << 22  # elements per block temporary (32 MiB of float64)
_TARGET_RTOL = 1e-9  # leader-distance targets closer than this are "the same target"

CHATTERING_DEFINITION = (
    "total variation of each input over the run divided by its duration, "
    "sum(|u[k+1] - u[k]|) / (t[-1] - t[0]) [N/s or N m/s]"
)


# --- elementary metrics ---------------------------------------------------------------------


def settling_time(
    time_s: np.ndarray,
    error: np.ndarray,
    band_fraction: float = 0.025,
    abs_floor: float = 0.01,
    reference: Reference = "initial",
) -> float | None:
    """Settling time of a 1-D error signal into a band around zero.

    Parameters
    ----------
    time_s : (T,) array
        Strictly increasing sample instants [s].
    error : (T,) array
        Error signal (any unit; ``abs_floor`` is in the same unit). NaN counts as outside.
    band_fraction : float
        Band half-width as a fraction of ``|e_ref|`` (paper: 2.5 %).
    abs_floor : float
        Smallest band half-width, for signals whose reference is ~0 [unit of ``error``].
    reference : {"initial", "peak"}
        ``e_ref = e(0)`` or ``e_ref = max |e|``.

    Returns
    -------
    float or None
        Time [s] from ``time_s[0]`` to the first sample after the last one with
        ``|e| > max(band_fraction * |e_ref|, abs_floor)``; ``0.0`` when inside from the start;
        ``None`` when outside at the last sample or inside only at the last sample.
    """
    e = np.asarray(error, dtype=float)
    if e.ndim != 1:
        raise ValueError(f"error must be 1-D, got shape {e.shape}")
    t = _check_time(time_s, e.shape[0])
    value = _settling_times(t, e[:, None], band_fraction, abs_floor, reference)[0]
    return _num(value)


def rmse(error: np.ndarray, axis: int | None = 0) -> float | np.ndarray:
    """Root mean square ``sqrt(mean(e**2))`` along ``axis``.

    Parameters
    ----------
    error : array
        Error samples (any unit).
    axis : int or None
        Axis of the samples (``None``: all elements).

    Returns
    -------
    float or ndarray
        RMSE in the unit of ``error``; an array over the remaining axes.
    """
    e = np.asarray(error, dtype=float)
    if e.size == 0 or (axis is not None and e.shape[axis] == 0):
        raise ValueError("rmse of an empty sample")
    out = np.sqrt(np.mean(np.square(e), axis=axis))
    return float(out) if np.ndim(out) == 0 else out


def total_variation_rate(time_s: np.ndarray, u: np.ndarray) -> float | np.ndarray:
    """Chattering index: total variation of ``u`` per unit time.

    Parameters
    ----------
    time_s : (T,) array
        Strictly increasing sample instants [s], T ≥ 2.
    u : (T, ...) array
        Signal samples along axis 0 (e.g. thrust [N] or a torque [N m]).

    Returns
    -------
    float or ndarray
        ``sum_k |u[k+1] - u[k]| / (t[-1] - t[0])`` [unit of ``u`` per second], an array over
        the trailing axes of ``u``.
    """
    x = np.asarray(u, dtype=float)
    if x.ndim == 0:
        raise ValueError("u must have a time axis")
    t = _check_time(time_s, x.shape[0])
    if t.size < 2:
        raise ValueError("total variation rate needs at least two samples")
    out = _total_variation(x) / (t[-1] - t[0])
    return float(out) if np.ndim(out) == 0 else out


# --- run metrics ----------------------------------------------------------------------------


@np.errstate(over="ignore")  # a square that overflows is the infinite error of a diverged run
def compute_metrics(
    ds: xr.Dataset,
    *,
    transient_s: float = 20.0,
    wall_time_s: float = float("nan"),
    band_fraction: float = 0.025,
    abs_floor_m: float = 0.01,
    reference: Reference = "initial",
) -> dict[str, Any]:
    """Metrics of one run, as a JSON-serializable dict with a fixed schema.

    Parameters
    ----------
    ds : xarray.Dataset
        Run dataset (``docs/timeseries.md``); a diverged run's truncated history is fine.
    transient_s : float
        Start of the post-transient window [s]: samples with ``t ≥ transient_s``.
    wall_time_s : float
        Wall-clock time of the run [s], copied into the result (NaN: unknown → ``None``).
    band_fraction, abs_floor_m, reference
        Settling band (see :func:`settling_time`); ``abs_floor_m`` in metres.

    Returns
    -------
    dict
        Keys ``schema_version, scenario, controller, status, message, duration_s, dt_s, seed,
        wall_time_s, agents, agents_lost, settling_time_s, settling_definition, rmse_m,
        rmse_after_transient_m, transient_s, adjacent_distance_m, leader_distance_m, peak,
        chattering``. Per-agent entries are keyed
        by the ``agent`` coordinate as a string (``"1"``, ``"2"``, …) and then by axis or input.
        Values are Python floats, ints, strings, lists, dicts or ``None`` (never NaN). The
        schema is :class:`Metrics` (JSON Schema: ``docs/metrics.schema.json``).
    """
    time = _check_time(ds["time"].values, ds.sizes["time"])  # raises on an empty run
    lost = _lost_agents(ds, time[-1])
    if lost and len(lost) < ds.sizes["agent"]:  # the metrics cover the followers that remain
        ds = ds.sel(agent=[a for a in ds["agent"].values if str(a) not in lost])
    agents = [str(a) for a in ds["agent"].values]
    err = _array(ds["formation_error"], ("time", "agent", "axis"), "axis", AXES)
    pos = _array(ds["position"], ("time", "agent", "axis"), "axis", AXES)
    leader = _array(ds["leader_position"], ("time", "axis"), "axis", AXES)
    offsets = _array(ds["formation_offset"], ("agent", "axis"), "axis", AXES)
    control = _controls(ds)
    attitude = _array(ds["attitude"], ("time", "agent", "angle"), "angle", ANGLES)
    n_time, n_agents = err.shape[:2]
    k0 = int(np.searchsorted(time, transient_s, side="left"))  # first sample with t ≥ transient

    settling = _settling_times(time, err, band_fraction, abs_floor_m, reference)
    rms_all = np.sqrt(_sum_squares(err, 0) / n_time)
    if k0 < n_time:
        rms_after = np.sqrt(_sum_squares(err, k0) / (n_time - k0))
    else:  # no sample after the transient
        rms_after = np.full((n_agents, 3), np.nan)
    ref_text = "|e(0)|" if reference == "initial" else "max_t |e(t)|"
    settling_definition = (
        f"time to the first recorded instant after the last sample with |e| > "
        f"max({band_fraction:g} * {ref_text}, {abs_floor_m:g} m), per agent and axis of the "
        f"formation error; null: outside the band at the last sample or inside only at it"
    )

    attrs = ds.attrs
    return {
        "schema_version": METRICS_SCHEMA_VERSION,
        "scenario": str(attrs.get("scenario", "")),
        "controller": str(attrs.get("controller", "")),
        "status": str(attrs.get("status", "")),
        "message": str(attrs.get("message", "")),
        "duration_s": float(time[-1]),
        "dt_s": _num(attrs.get("dt_s")),
        "seed": None if attrs.get("seed") is None else int(attrs["seed"]),
        "wall_time_s": _num(wall_time_s),
        "agents": agents,
        "agents_lost": lost,
        "settling_time_s": _per_agent(settling.reshape(n_agents, 3), agents, AXES),
        "settling_definition": settling_definition,
        "rmse_m": _per_agent(rms_all, agents, AXES),
        "rmse_after_transient_m": _per_agent(rms_after, agents, AXES),
        "transient_s": float(transient_s),
        "adjacent_distance_m": _adjacent_distances(pos, offsets, agents, k0),
        "leader_distance_m": _leader_distances(pos, leader, offsets, k0),
        "peak": _peaks(control, attitude),
        "chattering": _chattering(time, control, agents),
    }


# --- pieces of compute_metrics --------------------------------------------------------------


def _lost_agents(ds: xr.Dataset, end_s: float) -> dict[str, float]:
    """Agent label → loss time [s] of the followers lost by ``end_s`` (``loss_time``)."""
    if "loss_time" not in ds:
        return {}
    times = np.asarray(ds["loss_time"].values, dtype=float)
    return {str(a): float(t) for a, t in zip(ds["agent"].values, times, strict=True)
            if math.isfinite(t) and t <= end_s}


def _adjacent_distances(
    pos: np.ndarray, offsets: np.ndarray, agents: Sequence[str], k0: int
) -> dict[str, Any]:
    pairs = adjacent_pairs(offsets)
    if not pairs:
        return {"target": None, "final": [], "max_abs_error_after_transient": None, "pairs": []}
    i, j = np.array(pairs).T
    targets = np.linalg.norm(offsets[i] - offsets[j], axis=1)
    final = np.linalg.norm(pos[-1, i] - pos[-1, j], axis=1)
    worst = None
    if k0 < pos.shape[0]:
        worst = -np.inf
        for sl in _blocks(k0, pos.shape[0], 3 * len(pairs)):
            d = np.linalg.norm(pos[sl, i] - pos[sl, j], axis=2)
            worst = np.maximum(worst, np.max(np.abs(d - targets)))  # NaN propagates
    return {
        "target": _num(targets.mean()),
        "final": [_num(v) for v in final],
        "max_abs_error_after_transient": _num(worst),
        "pairs": [[agents[a], agents[b]] for a, b in pairs],
    }


def _leader_distances(
    pos: np.ndarray, leader: np.ndarray, offsets: np.ndarray, k0: int
) -> dict[str, Any]:
    targets = np.linalg.norm(offsets, axis=1)
    final = np.linalg.norm(pos[-1] - leader[-1], axis=1)
    worst = None
    if k0 < pos.shape[0]:
        worst = -np.inf
        for sl in _blocks(k0, pos.shape[0], pos.shape[1] * 3):
            d = np.linalg.norm(pos[sl] - leader[sl, None, :], axis=2)
            worst = np.maximum(worst, np.max(np.abs(d - targets)))  # NaN propagates
    out: dict[str, Any] = {
        "target": _num(targets.mean()),
        "final": [_num(v) for v in final],
        "max_abs_error_after_transient": _num(worst),
    }
    if np.ptp(targets) > _TARGET_RTOL * max(1.0, float(targets.max())):
        out["targets"] = [_num(v) for v in targets]
    return out


def _peaks(control: np.ndarray, attitude: np.ndarray) -> dict[str, float | None]:
    torque = control[:, :, 1:4]
    min_cos = np.inf
    for sl in _blocks(0, attitude.shape[0], attitude.shape[1]):
        c = np.cos(attitude[sl, :, 0]) * np.cos(attitude[sl, :, 1])
        min_cos = float(np.minimum(min_cos, np.min(c)))  # NaN propagates
    tilt = math.degrees(math.acos(min(1.0, max(-1.0, min_cos)))) if math.isfinite(min_cos) else None
    return {
        "thrust_N": _num(np.max(control[:, :, 0])),
        "torque_Nm": _num(max(np.max(torque), -np.min(torque))),
        "tilt_deg": tilt,
    }


def _chattering(time: np.ndarray, control: np.ndarray, agents: Sequence[str]) -> dict[str, Any]:
    out: dict[str, Any] = {"definition": CHATTERING_DEFINITION}
    if time.size < 2:
        rate = np.full(control.shape[1:], np.nan)
    else:
        rate = _total_variation(control) / (time[-1] - time[0])
    out.update(_per_agent(rate, agents, CONTROLS))
    return out


# --- helpers --------------------------------------------------------------------------------


def _settling_times(
    time: np.ndarray,
    error: np.ndarray,
    band_fraction: float,
    abs_floor: float,
    reference: str,
) -> np.ndarray:
    """Settling times [s] of every column of ``error`` (T, ...) flattened; NaN: never settles."""
    if reference not in _REFERENCES:
        raise ValueError(f"reference must be one of {_REFERENCES}, got {reference!r}")
    if not (band_fraction >= 0 and abs_floor >= 0):
        raise ValueError("band_fraction and abs_floor must be non-negative")
    n = error.shape[0]
    e = error.reshape(n, -1)
    width = e.shape[1]
    if reference == "initial":
        ref = np.abs(e[0])
    else:
        ref = np.full(width, np.nan)
        for sl in _blocks(0, n, width):
            ref = np.fmax(ref, np.fmax.reduce(np.abs(e[sl]), axis=0))
    band = np.fmax(band_fraction * ref, abs_floor)  # a NaN reference falls back to the floor
    last_out = np.full(width, -1, dtype=np.int64)
    for sl in _blocks(0, n, width):
        outside = ~(np.abs(e[sl]) <= band)
        hit = outside.any(axis=0)
        last = sl.stop - 1 - np.argmax(outside[::-1], axis=0)
        last_out[hit] = last[hit]
    first_in = last_out + 1
    result = time[np.minimum(first_in, n - 1)] - time[0]
    # Settled only if inside for at least two trailing samples (index ≤ n - 2).
    return np.where(first_in <= n - 2, result, np.nan)


def _sum_squares(x: np.ndarray, start: int) -> np.ndarray:
    """Σ_t x[t]**2 over samples ``start:`` of a (T, ...) array, in blocks."""
    total = np.zeros(x.shape[1:])
    per_sample = int(np.prod(x.shape[1:]))
    for sl in _blocks(start, x.shape[0], per_sample):
        total += np.einsum("t...,t...->...", x[sl], x[sl])
    return total


def _total_variation(x: np.ndarray) -> np.ndarray:
    """Σ_k |x[k+1] − x[k]| along axis 0 of a (T, ...) array, in blocks."""
    total = np.zeros(x.shape[1:])
    per_sample = int(np.prod(x.shape[1:]))
    for sl in _blocks(0, x.shape[0] - 1, per_sample):
        total += np.abs(np.diff(x[sl.start : sl.stop + 1], axis=0)).sum(axis=0)
    return total


def _blocks(start: int, stop: int, per_sample: int) -> Iterator[slice]:
    """Consecutive sample slices covering ``start:stop`` with bounded temporaries."""
    step = max(1, _BLOCK_ELEMENTS // max(1, per_sample))
    for a in range(start, stop, step):
        yield slice(a, min(a + step, stop))


def _check_time(time_s: np.ndarray, n: int) -> np.ndarray:
    t = np.asarray(time_s, dtype=float)
    if t.ndim != 1 or t.shape[0] != n:
        raise ValueError(f"time must be 1-D with {n} samples, got shape {t.shape}")
    if n == 0:
        raise ValueError("no samples")
    if not np.all(np.diff(t) > 0):
        raise ValueError("time must be strictly increasing")
    return t


def _array(da: xr.DataArray, dims: tuple[str, ...], label_dim: str, labels: Sequence[str]):
    """Values of ``da`` in dimension order ``dims`` with ``label_dim`` ordered as ``labels``."""
    if [str(v) for v in da[label_dim].values] != list(labels):
        da = da.sel({label_dim: list(labels)})
    return np.asarray(da.transpose(*dims).values, dtype=float)


def _controls(ds: xr.Dataset) -> np.ndarray:
    """(T, N, 4) inputs ``[u_z, u_φ, u_θ, u_ψ]`` [N, N m] from ``thrust`` and ``torque``."""
    thrust = np.asarray(ds["thrust"].transpose("time", "agent").values, dtype=float)
    torque = _array(ds["torque"], ("time", "agent", "angle"), "angle", ANGLES)
    return np.concatenate([thrust[:, :, None], torque], axis=2)


def _num(x: Any) -> float | None:
    """A plain float, or ``None`` for a missing or non-finite value."""
    if x is None:
        return None
    v = float(x)
    return v if math.isfinite(v) else None


def _per_agent(
    values: np.ndarray, agents: Sequence[str], labels: Sequence[str]
) -> dict[str, dict[str, float | None]]:
    rows = np.asarray(values, dtype=float).tolist()
    return {
        a: {k: (v if math.isfinite(v) else None) for k, v in zip(labels, row, strict=True)}
        for a, row in zip(agents, rows, strict=True)
    }


# --- the metrics.json schema ----------------------------------------------------------------

PerAxis = dict[str, float | None]
"""Axis (``x``, ``y``, ``z``) or input name → value; ``None``: missing or not finite."""
PerAgent = dict[str, PerAxis]
"""Agent label (``"1"``, ``"2"``, …) → :data:`PerAxis`."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class AdjacentDistances(_Strict):
    """Distances between adjacent followers (pairs of :func:`quadswarm.graph.adjacent_pairs`)."""

    target: float | None = Field(description="mean target distance |δ_i0 − δ_j0| [m]")
    final: list[float | None] = Field(description="distance of each pair at the last sample [m]")
    max_abs_error_after_transient: float | None = Field(
        description="largest |d − d*| over the pairs and the samples with t ≥ transient_s [m]")
    pairs: list[list[str]] = Field(description="the adjacent pairs, as agent labels")


class LeaderDistances(_Strict):
    """Distances of the followers to the leader."""

    target: float | None = Field(description="mean target distance |δ_i0| [m]")
    final: list[float | None] = Field(description="distance of each follower at the last "
                                                  "sample [m]")
    max_abs_error_after_transient: float | None = Field(
        description="largest |d − d*| over the followers and the samples with t ≥ transient_s "
                    "[m]")
    targets: list[float | None] | None = Field(
        None, description="per-follower target distances [m], only when they differ")


class Peaks(_Strict):
    """Largest inputs and tilt over the run."""

    thrust_N: float | None = Field(description="largest thrust u_z [N]")
    torque_Nm: float | None = Field(description="largest |torque| of any channel [N m]")
    tilt_deg: float | None = Field(description="largest tilt acos(cos φ cos θ) [deg]")


class Metrics(_Strict):
    """The ``metrics.json`` of a run (:func:`compute_metrics`, plus ``quadswarm_version``)."""

    schema_version: str = Field(description="version of this schema (METRICS_SCHEMA_VERSION)")
    scenario: str = Field(description="scenario name")
    controller: str = Field(description="controller name")
    status: str = Field(description="'ok' or 'diverged'")
    message: str = Field(description="how the run ended")
    duration_s: float = Field(description="time of the last recorded sample [s]")
    dt_s: float | None = Field(description="integration step [s]")
    seed: int | None = Field(description="random seed of the run")
    wall_time_s: float | None = Field(description="wall-clock time of the simulation [s]")
    agents: list[str] = Field(description="the followers the metrics cover (all but the lost "
                                          "ones, unless every follower is lost)")
    agents_lost: dict[str, float] = Field(
        description="followers lost during the run → the time they were lost [s]; they are "
                    "left out of every metric")
    settling_time_s: PerAgent = Field(description="settling time per agent and axis of the "
                                                  "formation error [s]; null: did not settle")
    settling_definition: str = Field(description="the settling rule, in words")
    rmse_m: PerAgent = Field(description="RMSE of the formation error over the run [m]")
    rmse_after_transient_m: PerAgent = Field(
        description="RMSE of the formation error over t ≥ transient_s [m]; null: no sample")
    transient_s: float = Field(description="start of the post-transient window [s]")
    adjacent_distance_m: AdjacentDistances
    leader_distance_m: LeaderDistances
    peak: Peaks
    chattering: dict[str, str | PerAxis] = Field(
        description="'definition' → the rule in words; agent label → input → total variation "
                    "rate [N/s or N m/s]")
    quadswarm_version: str | None = Field(None, description="version of quadswarm that ran it")


def metrics_json_schema() -> dict[str, Any]:
    """The JSON Schema of ``metrics.json`` (shipped as ``docs/metrics.schema.json``)."""
    schema = Metrics.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["$id"] = f"quadswarm-metrics-{METRICS_SCHEMA_VERSION}"
    return schema
