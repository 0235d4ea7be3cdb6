"""What a finished sweep writes beside its table: ``summary.csv``/``summary.md``, the kept runs'
``kept/run-NNNNNN/timeseries.nc``, ``figures/*.png`` and a self-contained ``sweep.html``.

Kept runs and the worst run of each controller are computed again in this process from
(study, run index) alone, which gives the very same run (the table row is compared with the
recomputed one, and a mismatch is reported); so a sweep stores no time series while it runs.
"""

from __future__ import annotations

import html
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import yaml

from ..results import write_netcdf, write_text
from ..study.report import PAGE_CSS, figure_html
from .figures import worst_runs, write_figures
from .runs import compute_runs
from .spec import Study
from .stats import display_rows, summarize, to_markdown
from .store import Store

__all__ = ["kept_runs", "write_outputs"]


def kept_runs(study: Study, table: pd.DataFrame) -> list[int]:
    """Run indices selected by the spec's ``keep`` rules (``worst``/``best``: among the runs
    that completed; ``status: diverged``: every diverged run; ``runs``: those indices)."""
    chosen: set[int] = set()
    for rule in study.spec.keep:
        groups = ([table[table["controller"] == c] for c in study.controllers]
                  if rule.per_controller else [table])
        for g in groups:
            if rule.status is not None:
                chosen |= set(g.loc[g["status"] == rule.status, "run"])
            elif rule.runs is not None:
                chosen |= set(g.loc[g["run"].isin(rule.runs), "run"])
            else:
                ok = g[g["status"] == "ok"]
                ok = ok.assign(_key=ok[rule.by].fillna(np.inf))
                order = ok.sort_values(["_key", "run"], ascending=[rule.best is not None, True])
                chosen |= set(order["run"].head(rule.worst or rule.best))
    return sorted(int(r) for r in chosen)


def _same(a: Any, b: Any) -> bool:
    """Equal table values; two missing values (NaN, None, NA) are equal."""
    if pd.isna(a) or pd.isna(b):
        return bool(pd.isna(a) and pd.isna(b))
    return bool(a == b)


def write_outputs(study: Study, store: Store, table: pd.DataFrame,
                  sessions: list[dict[str, Any]]) -> dict[str, Any]:
    """Write summary, kept runs, figures and ``sweep.html`` for a complete table."""
    out = store.out
    summary = summarize(study, table)
    axes = [p for p, _ in study.axes]
    write_text(summary.to_csv(index=False), out / "summary.csv")
    about = study.spec.description.strip()
    header = (f"# Sweep {study.spec.name}\n\n" + (f"{about}\n\n" if about else "")
              + f"{len(table)} runs; divergence rate with its Wilson 95 % interval; metric "
              "statistics over the runs that did not diverge.\n\n")
    write_text(header + to_markdown(summary, axes), out / "summary.md")

    keep = [r for r in kept_runs(study, table)
            if table.loc[table["run"] == r, "status"].iloc[0] != "invalid"]
    worst = worst_runs(study, table)
    need = sorted(set(keep) | set(worst.values()))
    rows, datasets, _ = compute_runs(study, need, keep_datasets=True)
    by_run = table.set_index("run")
    mismatched = [row["run"] for row in rows
                  if not all(_same(v, by_run.at[row["run"], k]) for k, v in row.items()
                             if k in by_run.columns)]
    kept_files = []
    for r in keep:
        target = out / "kept" / f"run-{r:06d}" / "timeseries.nc"
        target.parent.mkdir(parents=True, exist_ok=True)
        kept_files.append(write_netcdf(datasets[r], target))
    for stale in sorted((out / "kept").glob("run-*")):  # kept by an earlier session's rules
        if stale / "timeseries.nc" not in kept_files and stale.is_dir():
            shutil.rmtree(stale)
    figures = write_figures(study, table, out / "figures",
                            {c: (r, datasets[r]) for c, r in worst.items() if r in datasets})
    page = render_html(study, summary, figures, kept_files, sessions, store, mismatched)
    write_text(page, out / "sweep.html")
    return {"summary": summary, "kept": kept_files, "figures": figures,
            "mismatched": mismatched}


# --- the page -------------------------------------------------------------------------------

_CSS = PAGE_CSS + ".warn{color:#8a1c1c;font-weight:600}\n"


def _e(text: Any) -> str:
    return html.escape(str(text))


def _table(head: list[str] | None, rows: list[list[str]]) -> str:
    th = "<tr>" + "".join(f"<th>{_e(h)}</th>" for h in head) + "</tr>" if head else ""
    body = "".join("<tr>" + "".join(f"<td>{_e(c)}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table>{th}{body}</table>"


def render_html(study: Study, summary: pd.DataFrame, figures: dict[str, Path],
                kept: list[Path], sessions: list[dict[str, Any]], store: Store,
                mismatched: list[int]) -> str:
    """The self-contained page (figures embedded as data URIs)."""
    spec = study.spec
    manifest = store.manifest()
    facts = [
        ["spec", study.source], ["spec hash", manifest["spec_hash"]],
        ["base scenario", spec.base], ["controllers", ", ".join(study.controllers)],
        ["runs", f"{study.n_runs} = {len(study.controllers)} controllers × {study.n_cells} "
                 f"cells × {spec.runs}"],
        ["master seed", f"{spec.seed} ({'paired' if spec.paired else 'unpaired'} draws)"],
        ["grid", "; ".join(f"{p}: {list(v)}" for p, v in study.axes) or "none"],
        ["varied", "; ".join(spec.vary) or "none"],
        ["quadswarm", manifest["quadswarm_version"]],
    ]
    facts += [[f"session {i + 1}", f"{s.get('chunks', 0)} chunks on {s.get('scheduler')} "
               f"({s.get('workers', '?')} workers) in {s.get('wall_s', 0):.1f} s, finished "
               f"{s.get('finished_utc', '')}" + (f" ({s['ended']})" if "ended" in s else "")]
              for i, s in enumerate(sessions)]
    head, rows = display_rows(summary, [p for p, _ in study.axes])
    parts = [
        f"<!doctype html><html><head><meta charset='utf-8'><title>{_e(spec.name)}</title>"
        f"<style>{_CSS}</style></head><body><h1>Sweep {_e(spec.name)}</h1>",
        f"<p>{_e(spec.description.strip())}</p>" if spec.description.strip() else "",
        "<h2>Study</h2>", _table(None, facts),
        "<h2>Summary</h2><p>Divergence rate with its Wilson 95 % confidence interval; median, "
        "95th percentile and worst over the runs that did not diverge (a settling time that "
        "never came counts as not settled). All columns: <code>summary.csv</code>; every run: "
        "<code>runs/</code> (Parquet).</p>",
        _table(head, rows),
    ]
    if mismatched:
        parts.append(f"<p class='warn'>Recomputed runs {mismatched} differ from their table "
                     "rows: the study is not reproducible on this machine.</p>")
    parts.append("<h2>Figures</h2>" + "".join(figure_html(p, c) for c, p in figures.items()))
    if kept:
        items = "".join(f"<li><code>{_e(p.relative_to(store.out))}</code></li>" for p in kept)
        parts.append(f"<h2>Kept runs</h2><ul>{items}</ul>")
    spec_yaml = yaml.safe_dump(spec.model_dump(mode="json", exclude_defaults=True),
                               sort_keys=False)
    parts.append(f"<h2>Spec</h2><pre>{_e(spec_yaml)}</pre></body></html>\n")
    return "".join(parts)
