"""The paper's claims (Ccari et al. 2024, section VI) checked against a comparison's numbers.

Everything specific to the paper lives here: the proposed method and its baselines, the paper's
scenarios and zoom windows, its figure and table numbers, and the verdict of each stated claim
(:func:`claims`). The core of quadswarm knows nothing of it.
"""

from __future__ import annotations

import html
from collections.abc import Mapping, Sequence
from typing import Any

from .tables import (
    NOT_AVAILABLE,
    Table,
    format_value,
    lost_column_text,
    status_text,
    wins,
)

__all__ = [
    "BASELINES_PAPER",
    "CLAIM_DISTANCE_TOL_M",
    "DEFAULT_SCENARIOS",
    "PAPER_FIGURES",
    "PAPER_TABLES",
    "PROPOSED",
    "STUDY_CONTROLLERS",
    "claims",
]

PROPOSED = "abrinftsmc"
"""The paper's method: the reference of the claims and of "where a baseline wins"."""

BASELINES_PAPER = ("pcfsmc", "drfc")
"""The paper's baselines (PCFSMC [35], DRFC [34]), reconstructed."""

STUDY_CONTROLLERS = ("abrinftsmc", "pcfsmc", "drfc", "pid")
"""The controllers of the study, in table order; those not registered are skipped."""

DEFAULT_SCENARIOS = ("paper-s1", "paper-s1-limited", "paper-s2")
"""Paper scenario 1, the same with realistic F450 actuator limits, paper scenario 2."""

CLAIM_DISTANCE_TOL_M = 0.05
"""A distance "holds" its target when it stays within this many metres after the transient."""

PAPER_FIGURES: dict[str, dict[str, Any]] = {
    "paper-s1": {
        "history": {"positions": 3, "velocities": 4, "attitudes": 5, "controls": 6},
        "formation": {"abrinftsmc": 7, "pcfsmc": 8, "drfc": 9},
        "errors": {"abrinftsmc": 10, "pcfsmc": 11, "drfc": 12},
    },
    "paper-s2": {
        "history": {"wind": 13, "positions": 14, "velocities": 15, "attitudes": 16,
                    "controls": 17},
        "formation": {"abrinftsmc": 18, "pcfsmc": 19, "drfc": 20},
        "errors": {"abrinftsmc": 21, "pcfsmc": 22, "drfc": 23},
    },
}
"""Paper figure numbers per scenario: figure kind -> run figure or controller -> number."""

PAPER_TABLES = {"paper-s1": {"settling_time": 2, "rmse": 3},
                "paper-s2": {"settling_time": 4, "rmse": 5}}
"""Paper table numbers per scenario."""


def _e(text: Any) -> str:
    return html.escape(str(text))


def _verdict(kind: str, text: str) -> str:
    return f'<span class="verdict-{kind}">{_e(text)}</span>'


def _mean(values: Sequence[float | None]) -> float | None:
    vals = [v for v in values if v is not None]
    return sum(vals) / len(vals) if vals else None


def _others_text(runs, exclude: str) -> str:
    return ", ".join(f"{n} {status_text(r.metrics)}" for n, r in runs.items() if n != exclude)


def _restricted(table: Table, keep: Sequence[str]) -> Table:
    """``table`` with only the rows of ``keep``."""
    from dataclasses import replace

    return replace(table, rows=tuple(r for r in table.rows if r.controller in keep))


def claims(c) -> list[tuple[str, str, str, str]]:
    """(claim, the paper says, our numbers (HTML), verdict (HTML)) for one comparison.

    Verdicts are against the paper's baselines (PCFSMC, DRFC) where they are in the
    comparison, else against every other controller; the numbers list every controller, so
    that a column won by any other controller (PID included) is named.
    """
    runs = c.runs
    name = c.scenario.name
    in_paper = name in PAPER_TABLES
    suffix = "" if in_paper else " (no counterpart in the paper)"
    others = [b for b in runs if b != PROPOSED]
    rivals = [b for b in others if b in BASELINES_PAPER] or others
    rivals_text = ", ".join(rivals)
    if PROPOSED not in runs:
        return [("all claims" + suffix, "ABRINFTSMC outperforms PCFSMC and DRFC",
                 "abrinftsmc is not part of this comparison",
                 _verdict("untestable", "not testable"))]
    prop = runs[PROPOSED]
    if not prop.ok:
        more = _others_text(runs, PROPOSED)
        return [("all claims" + suffix, "ABRINFTSMC reaches and keeps the formation, "
                 "more accurately than the baselines",
                 f"abrinftsmc {_e(status_text(prop.metrics))}: {_e(prop.message)}"
                 + (f"; the others: {_e(more)}" if more else ""),
                 _verdict("no", "does not hold here (abrinftsmc diverged)"))]
    rows: list[tuple[str, str, str, str]] = []
    if not others:
        rows.append(("comparison", "ABRINFTSMC beats the baselines",
                     "no other controller in this comparison",
                     _verdict("untestable", "not testable")))

    tables: Mapping[str, Table] = c.tables
    tab = PAPER_TABLES.get(name, {})
    st_ref = f" (Table {tab['settling_time']})" if tab else ""
    rm_ref = f" (Table {tab['rmse']}; window unstated)" if tab else ""
    claim_text = {
        "settling_time": ("faster convergence", "“lower convergence times for all errors "
                          f"than the PCFSMC and DRFC controllers”{st_ref}"),
        "rmse": ("lower RMSE", "“lower RMSE values compared to the PCFSMC and DRFC "
                 f"controllers”{rm_ref}"),
        "rmse_after_transient": ("lower RMSE after the transient",
                                 "(the same claim, over the window after the transient)"),
    }
    if others:
        for key, (claim, says) in claim_text.items():
            t = tables[key]
            verdict_ws = wins(_restricted(t, [PROPOSED, *rivals]), PROPOSED)
            v_lost = [w for w in verdict_ws if not w.reference_wins]
            ws = wins(t, PROPOSED)
            lost = [w for w in ws if not w.reference_wins]
            won = len(verdict_ws) - len(v_lost)
            detail = f"abrinftsmc best against {rivals_text} in {won} of {len(t.columns)} columns"
            if len(verdict_ws) < len(t.columns):
                detail += (f" ({len(t.columns) - len(verdict_ws)} columns without a comparable "
                           "value)")
            if lost:
                detail += ("; another controller wins in "
                           + "; ".join(lost_column_text(w, t) for w in lost))
            elif ws:
                detail += f"; best of all {len(runs)} controllers in every compared column"
            if not verdict_ws:
                verdict = _verdict("untestable", "not testable (no comparable values)")
            elif not v_lost:
                verdict = _verdict("holds", "holds")
            elif won:
                verdict = _verdict("partly", "holds partly")
            else:
                verdict = _verdict("no", "does not hold")
            rows.append((claim + suffix, says, _e(detail), verdict))

    # the baselines' altitude error never returns to zero (scenario 1), ABRINFTSMC's does
    ra, st = tables["rmse_after_transient"], tables["settling_time"]
    z_cols = [k for k, (_, ax) in enumerate(ra.agents_axes) if ax == "z"]
    if others and z_cols:
        parts: list[str] = []
        stats: dict[str, tuple[float | None, int]] = {}
        for r_ra, r_st in zip(ra.rows, st.rows, strict=True):
            if not r_ra.ok:
                status = status_text({"status": r_ra.status, "message": r_ra.message})
                parts.append(f"{r_ra.controller}: {status}")
                continue
            mean_z = _mean([r_ra.values[k] for k in z_cols])
            unsettled = sum(r_st.values[k] is None for k in z_cols)
            stats[r_ra.controller] = (mean_z, unsettled)
            parts.append(f"{r_ra.controller}: mean RMSE of e_z after the transient "
                         f"{format_value(mean_z) if mean_z is not None else NOT_AVAILABLE} m, "
                         f"e_z did not settle for {unsettled} of {len(z_cols)} agents")
        prop_z, prop_unsettled = stats.get(PROPOSED, (None, 0))
        rival_stats = [stats[b] for b in rivals if b in stats]
        rivals_stay = bool(rival_stats) and all(u > 0 for _, u in rival_stats)
        prop_lower = prop_z is not None and all(z is not None and z > prop_z
                                                for z, _ in rival_stats)
        if prop_z is None or not rival_stats:
            verdict = _verdict("untestable", "not testable (no comparable values after the "
                                             "transient)")
        elif rivals_stay and prop_unsettled == 0 and prop_lower:
            verdict = _verdict("holds", "holds")
        elif prop_unsettled == 0 and prop_lower:
            verdict = _verdict("partly", f"holds partly (some of {rivals_text} settle in z)")
        else:
            verdict = _verdict("no", "does not hold")
        rows.append(("altitude error" + suffix,
                     "“the altitude formation errors of the PCFSMC and DRFC control methods "
                     "never reach zero”; ABRINFTSMC “maintains these errors at the zero origin”",
                     _e("; ".join(parts)), verdict))

    # distances converge to 3 m and 1.73 m and stay there
    m = prop.metrics
    adj, lead = m.get("adjacent_distance_m") or {}, m.get("leader_distance_m") or {}
    parts = []
    for ctrl, r in runs.items():
        if not r.ok:
            parts.append(f"{ctrl}: {status_text(r.metrics)}")
            continue
        a = (r.metrics.get("adjacent_distance_m") or {}).get("max_abs_error_after_transient")
        b = (r.metrics.get("leader_distance_m") or {}).get("max_abs_error_after_transient")
        parts.append(f"{ctrl}: max |d − d*| after the transient "
                     f"{format_value(a) if a is not None else NOT_AVAILABLE} m (adjacent), "
                     f"{format_value(b) if b is not None else NOT_AVAILABLE} m (leader)")
    worst = [v for v in (adj.get("max_abs_error_after_transient"),
                         lead.get("max_abs_error_after_transient")) if v is not None]
    if len(worst) < 2:
        verdict = _verdict("untestable", "not testable (no samples after the transient)")
    elif max(worst) <= CLAIM_DISTANCE_TOL_M:
        verdict = _verdict("holds", f"holds for abrinftsmc (within {CLAIM_DISTANCE_TOL_M:g} m)")
    else:
        verdict = _verdict("no", f"does not hold (beyond {CLAIM_DISTANCE_TOL_M:g} m)")
    target_adj, target_lead = adj.get("target"), lead.get("target")
    targets = (f"{target_adj:.3g} m and {target_lead:.3g} m"
               if target_adj is not None and target_lead is not None else "their targets")
    rows.append(("formation kept" + suffix, "adjacent and leader distances “converge rapidly "
                 "to their desired values of 3 meters and 1.73 meters … and remain constant” "
                 f"(here {targets})", _e("; ".join(parts)), verdict))
    return rows


