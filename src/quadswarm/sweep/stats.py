"""Statistics of a sweep table: per controller and grid cell, the divergence rate with its
Wilson 95 % confidence interval, and the median, 95th percentile and worst of every per-run
summary metric (:data:`quadswarm.tidy.SUMMARY_METRICS`).

Conventions: ``invalid`` runs (a drawn value the scenario refused) count in ``runs`` but in no
rate. Metric statistics are over the runs that did not diverge; a settling time that never
came is ``inf`` and takes part in the order (a p95 of ``inf`` means more than 5 % did not
settle). Quantiles are observed values (inverted-CDF definition), never interpolated.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

from ..tidy import SUMMARY_METRICS
from .spec import Study

__all__ = ["STATS", "display_rows", "quantile", "summarize", "to_markdown", "wilson_interval"]

Z95 = 1.959963984540054  # standard normal quantile at 0.975
STATS = ("median", "p95", "worst")


def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion ``k / n`` (95 % for the default ``z``).

    Returns (low, high) in [0, 1]; (NaN, NaN) for ``n = 0``.
    """
    if n <= 0:
        return math.nan, math.nan
    if not 0 <= k <= n:
        raise ValueError(f"need 0 <= k <= n, got k={k}, n={n}")
    p = k / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    low = 0.0 if k == 0 else max(0.0, centre - half)
    high = 1.0 if k == n else min(1.0, centre + half)
    return low, high


def quantile(values: np.ndarray, q: float) -> float:
    """The observed value at quantile ``q`` (inverted CDF, so ``inf`` entries are safe);
    NaN entries are ignored, NaN for none."""
    v = np.asarray(values, dtype=float)
    v = v[~np.isnan(v)]
    return float(np.quantile(v, q, method="inverted_cdf")) if v.size else math.nan


def _group_stats(rows: pd.DataFrame) -> dict[str, Any]:
    n = len(rows)
    invalid = int((rows["status"] == "invalid").sum())
    diverged = int((rows["status"] == "diverged").sum())
    valid = n - invalid
    low, high = wilson_interval(diverged, valid)
    out: dict[str, Any] = {
        "runs": n, "invalid": invalid, "diverged": diverged,
        "divergence_rate": diverged / valid if valid else math.nan,
        "divergence_ci95_low": low, "divergence_ci95_high": high,
    }
    ok = rows[rows["status"] == "ok"]
    for metric in SUMMARY_METRICS:
        v = ok[metric].to_numpy(dtype=float) if metric in ok else np.array([])
        out[f"{metric}.median"] = quantile(v, 0.5)
        out[f"{metric}.p95"] = quantile(v, 0.95)
        out[f"{metric}.worst"] = float(np.nanmax(v)) if np.any(~np.isnan(v)) else math.nan
    return out


def summarize(study: Study, table: pd.DataFrame) -> pd.DataFrame:
    """One row per controller and grid cell (grid values as columns), and with a grid also one
    pooled row per controller (``cell`` = ``"all"``)."""
    rows = []
    axes = [path for path, _ in study.axes]
    for controller in study.controllers:
        mine = table[table["controller"] == controller]
        if axes:
            rows.append({"controller": controller, "cell": "all", **dict.fromkeys(axes, "all"),
                         **_group_stats(mine)})
        for cell, values in enumerate(study.cells):
            part = mine[mine["cell"] == cell]
            if len(part):
                rows.append({"controller": controller, "cell": cell,
                             **{p: _label(v) for p, v in values.items()}, **_group_stats(part)})
    return pd.DataFrame(rows)


def _label(value: Any) -> Any:
    return value if isinstance(value, int | float | str) else str(value)


MD_COLUMNS = ("settling_time_s", "rmse_after_transient_m", "peak.tilt_deg")


def display_rows(summary: pd.DataFrame, axes: Sequence[str]) -> tuple[list[str], list[list[str]]]:
    """(header, rows) of text for people: runs, divergence rate with its 95 % CI, and median /
    p95 / worst of settling time, RMSE after the transient and peak tilt."""
    head = ["controller", *axes, "runs", "diverged", "rate [95 % CI]"]
    head += [f"{metric} median / p95 / worst" for metric in MD_COLUMNS]
    rows = []
    for _, r in summary.iterrows():
        cells = [str(r["controller"]), *(_fmt(r[a]) for a in axes), str(r["runs"]),
                 str(r["diverged"]), _rate(r)]
        cells += [" / ".join(_fmt(r[f"{m}.{s}"]) for s in STATS) for m in MD_COLUMNS]
        rows.append(cells)
    return head, rows


def to_markdown(summary: pd.DataFrame, axes: Sequence[str]) -> str:
    """The summary as a Markdown table (the columns of :func:`display_rows`)."""
    head, rows = display_rows(summary, axes)
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(cells) + " |" for cells in rows]
    return "\n".join(lines) + "\n"


def _rate(r: pd.Series) -> str:
    if math.isnan(r["divergence_rate"]):
        return "–"
    return (f"{100 * r['divergence_rate']:.1f} % [{100 * r['divergence_ci95_low']:.1f}, "
            f"{100 * r['divergence_ci95_high']:.1f}]")


def _fmt(v: Any) -> str:
    if isinstance(v, str):
        return v
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "–"
    if isinstance(v, float) and math.isinf(v):
        return "not settled" if v > 0 else "-inf"
    return f"{v:.3g}" if isinstance(v, float) else str(v)
