"""The tables of docs/robustness.md, from the output directories of the two shipped studies.

Usage::

    quadswarm sweep paper-s2-robustness --out sweeps/paper-s2-robustness
    quadswarm sweep wind-mass-map --out sweeps/wind-mass-map
    python tools/robustness_numbers.py sweeps/paper-s2-robustness sweeps/wind-mass-map

Prints Markdown: per controller the divergence rate (Wilson 95 % interval), settled fraction
and RMSE / peak statistics; the random study binned by W20 and by the largest per-agent mass
factor; the grid study as W20 × mass-factor matrices of success rate and median RMSE.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd

from quadswarm.sweep.stats import quantile, wilson_interval

W20 = "disturbances.wind.dryden.w20_mps"


def read(out: Path) -> tuple[pd.DataFrame, dict]:
    manifest = json.loads((out / "manifest.json").read_text())
    return pd.read_parquet(out / "runs").sort_values("run"), manifest


def rate(k: int, n: int) -> str:
    lo, hi = wilson_interval(k, n)
    return f"{100 * k / n:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}]" if n else "–"


def mm(v: float) -> str:
    return "–" if np.isnan(v) else ("∞" if np.isinf(v) else f"{1000 * v:.1f}")


def overall(table: pd.DataFrame) -> str:
    lines = ["| controller | runs | diverged [95 % CI] | settled | RMSE after transient "
             "median / p95 / worst [mm] | peak thrust p95 [N] | peak tilt p95 [deg] |",
             "|---|---|---|---|---|---|---|"]
    for c, g in table.groupby("controller", sort=False):
        ok = g[g["status"] == "ok"]
        r = ok["rmse_after_transient_m"].to_numpy()
        settled = np.isfinite(ok["settling_time_s"]).sum()
        lines.append(
            f"| {c} | {len(g)} | {rate(int((g['status'] == 'diverged').sum()), len(g))} | "
            f"{settled}/{len(ok)} | {mm(quantile(r, 0.5))} / {mm(quantile(r, 0.95))} / "
            f"{mm(np.max(r) if r.size else np.nan)} | "
            f"{quantile(ok['peak.thrust_N'].to_numpy(), 0.95):.1f} | "
            f"{quantile(ok['peak.tilt_deg'].to_numpy(), 0.95):.1f} |")
    return "\n".join(lines)


def binned(table: pd.DataFrame, column: pd.Series, edges: list[float], label: str) -> str:
    controllers = list(table["controller"].unique())
    head = [label, *[f"{c}: diverged / median RMSE [mm]" for c in controllers]]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for k, (lo, hi) in enumerate(zip(edges[:-1], edges[1:], strict=True)):
        inside = (column >= lo if k == 0 else column > lo) & (column <= hi)
        cells = [f"{lo:g}–{hi:g}"]
        for c in controllers:
            g = table[inside & (table["controller"] == c)]
            ok = g.loc[g["status"] == "ok", "rmse_after_transient_m"].to_numpy()
            cells.append(f"{int((g['status'] == 'diverged').sum())}/{len(g)} / "
                         f"{mm(quantile(ok, 0.5))}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def grid(table: pd.DataFrame, kind: str) -> str:
    out = []
    mass = "uncertainty.mass"
    for c, g in table.groupby("controller", sort=False):
        winds = sorted(g[W20].unique())
        lines = [f"{c}: " + ("success rate" if kind == "success" else
                             "median RMSE after the transient [mm]") + " (rows: mass factor)",
                 "", "| mass factor | " + " | ".join(f"W20 {w:g}" for w in winds) + " |",
                 "|" + "---|" * (len(winds) + 1)]
        for m in sorted(g[mass].unique()):
            cells = []
            for w in winds:
                cell = g[(g[W20] == w) & (g[mass] == m)]
                if kind == "success":
                    cells.append(f"{100 * (cell['status'] == 'ok').mean():.0f} %")
                else:
                    ok = cell.loc[cell["status"] == "ok", "rmse_after_transient_m"].to_numpy()
                    cells.append(mm(quantile(ok, 0.5)))
            lines.append(f"| {1 + m:.1f} | " + " | ".join(cells) + " |")
        out.append("\n".join(lines))
    return "\n\n".join(out)


def wall(manifest: dict) -> str:
    s = manifest["sessions"]
    return (f"{sum(x['wall_s'] for x in s):.0f} s of sweeping in {len(s)} session(s) "
            f"({', '.join(str(x.get('workers')) + ' workers' for x in s)})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("robustness", type=Path, help="output of paper-s2-robustness")
    ap.add_argument("grid", type=Path, help="output of wind-mass-map")
    args = ap.parse_args()

    table, manifest = read(args.robustness)
    print(f"## paper-s2-robustness ({len(table)} runs; {wall(manifest)})\n")
    print(overall(table) + "\n")
    print(binned(table, table[W20], [0, 4, 8, 12, 16], "W20 [m/s]") + "\n")
    heaviest = 1 + table[[c for c in table if c.startswith("uncertainty.per_agent_mass[")]].max(
        axis=1)
    print(binned(table, heaviest, [0.7, 1.0, 1.1, 1.2, 1.3], "largest mass factor") + "\n")
    diverged = table[table["status"] == "diverged"]
    if len(diverged):
        print("diverged runs: " + "; ".join(
            f"{c}: {len(g)} (W20 {g[W20].min():.1f}–{g[W20].max():.1f} m/s, at t = "
            f"{g['diverged_at_s'].min():.1f}–{g['diverged_at_s'].max():.1f} s)"
            for c, g in diverged.groupby("controller", sort=False)) + "\n")

    for c, g in table[table["status"] == "ok"].groupby("controller", sort=False):
        settled = g[np.isfinite(g["settling_time_s"])]
        late = settled[settled["settling_time_s"] > settled["settling_time_s"].median() + 0.5]
        if len(late):
            print(f"{c}: {len(settled) - len(late)} of {len(g)} settle by "
                  f"{settled['settling_time_s'].median():.1f} s; {len(late)} later (W20 "
                  f"{late[W20].min():.1f}–{late[W20].max():.1f} m/s, up to "
                  f"{late['settling_time_s'].max():.1f} s, RMSE after the transient at most "
                  f"{mm(late['rmse_after_transient_m'].max())} mm)\n")

    table, manifest = read(args.grid)
    print(f"## wind-mass-map ({len(table)} runs; {wall(manifest)})\n")
    print(overall(table) + "\n")
    print(grid(table, "success") + "\n")
    print(grid(table, "rmse"))


if __name__ == "__main__":
    main()
