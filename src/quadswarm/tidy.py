"""One tidy table row per run: the scalar metrics of :func:`quadswarm.metrics.compute_metrics`
flattened into columns, plus the run's exit status, where it diverged, and per-run summaries.

Column names are the metric keys joined by dots (``settling_time_s.2.x``,
``rmse_after_transient_m.1.z``, ``peak.tilt_deg``, ``chattering.3.thrust``); list entries get
``[i]`` (``leader_distance_m.final[0]``). Missing or non-finite values are NaN. Strings,
definitions and the wall-clock time (a measurement, not a property of the run) are left out.

Per-run summaries (``SUMMARY_METRICS``), one number per run for statistics:

- ``settling_time_s``: the largest settling time over agents and axes; ``inf`` when some
  agent-axis never settles.
- ``rmse_m`` / ``rmse_after_transient_m``: the largest over agents of the 3-D RMSE
  ``sqrt(rmse_x² + rmse_y² + rmse_z²)`` of the formation error [m].
- ``chattering.thrust``: the largest thrust chattering index over agents [N/s] (the effort
  measure of ``compute_metrics``).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["SUMMARY_METRICS", "divergence", "flatten_metrics", "run_row"]

SUMMARY_METRICS = (
    "settling_time_s",
    "rmse_after_transient_m",
    "rmse_m",
    "leader_distance_m.max_abs_error_after_transient",
    "adjacent_distance_m.max_abs_error_after_transient",
    "peak.thrust_N",
    "peak.torque_Nm",
    "peak.tilt_deg",
    "chattering.thrust",
)
"""Per-run scalar metrics that sweep statistics and ``keep`` rules use (all: lower is better)."""

_SKIPPED = {"scenario", "controller", "status", "message", "seed", "wall_time_s",
            "quadswarm_version"}
_DIVERGED = re.compile(r"diverged at t = ([-+0-9.eE]+) s(?:: agent (\d+))?")


def flatten_metrics(metrics: Mapping[str, Any], prefix: str = "") -> dict[str, float]:
    """Numeric leaves of a metrics dict as ``{dotted.key: float}`` (None → NaN)."""
    out: dict[str, float] = {}
    for key, value in metrics.items():
        name = f"{prefix}{key}"
        if not prefix and key in _SKIPPED:
            continue
        if isinstance(value, Mapping):
            out |= flatten_metrics(value, name + ".")
        elif isinstance(value, list | tuple):
            for i, v in enumerate(value):
                if v is None or isinstance(v, int | float) and not isinstance(v, bool):
                    out[f"{name}[{i}]"] = _float(v)
        elif value is None or isinstance(value, int | float) and not isinstance(value, bool):
            out[name] = _float(value)
    return out


def divergence(message: str) -> tuple[float, int | None]:
    """(time [s], 1-based agent) of a divergence from the simulator's message (``diverged at
    t = 1.5980 s: agent 2: ...``); NaN for a time and None for an agent it does not give."""
    m = _DIVERGED.search(message or "")
    if m is None:
        return math.nan, None
    try:
        at = float(m.group(1))
    except ValueError:
        at = math.nan
    return at, int(m.group(2)) if m.group(2) else None


def run_row(metrics: Mapping[str, Any] | None, status: str, message: str) -> dict[str, Any]:
    """The table row of one run: status, message, divergence time and agent, the per-run
    summaries and every flattened metric; ``metrics=None`` (none could be computed) gives
    the status columns only."""
    at, agent = divergence(message)
    row: dict[str, Any] = {"status": status, "message": message, "diverged_at_s": at,
                           "diverged_agent": agent}
    if metrics is None:
        return row
    flat = flatten_metrics(metrics)
    row |= _summaries(metrics, flat)
    return row | flat


def _summaries(metrics: Mapping[str, Any], flat: dict[str, float]) -> dict[str, float]:
    settling = _values(metrics.get("settling_time_s"))
    out = {"settling_time_s": math.inf if np.isnan(settling).any() else _max(settling)}
    for key in ("rmse_after_transient_m", "rmse_m"):
        per_agent = metrics.get(key) or {}
        norms = [math.sqrt(sum(_float(v) ** 2 for v in axes.values()))
                 for axes in per_agent.values()]
        out[key] = _max(np.array(norms))
    chatter = metrics.get("chattering") or {}
    out["chattering.thrust"] = _max(np.array(
        [_float(v.get("thrust")) for v in chatter.values() if isinstance(v, Mapping)]))
    for key in SUMMARY_METRICS:
        out.setdefault(key, flat.get(key, math.nan))
    return out


def _values(per_agent: Mapping[str, Mapping[str, Any]] | None) -> np.ndarray:
    return np.array([_float(v) for axes in (per_agent or {}).values() for v in axes.values()])


def _max(values: np.ndarray) -> float:
    """Largest value; NaN when empty or when any entry is NaN (unknown is not small)."""
    return float(np.max(values)) if values.size else math.nan


def _float(v: Any) -> float:
    return math.nan if v is None else float(v)
