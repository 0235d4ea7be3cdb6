"""The numbers of docs/reproduction.md, from a `quadswarm reproduce` output directory.

Usage::

    quadswarm reproduce --out reproduction
    python tools/reproduction_numbers.py reproduction

Prints one Markdown table per scenario (worst agent/axis of each metric), then runs the
variant of paper-s2 with an independent wind realization per agent (``wind.shared: false``)
for every study controller, for claim (e), and paper-s1 and paper-s2 for every study controller
under the paper's information model (``PAPER_MODEL``: the consensus law with the idealized,
centralized neighbour-acceleration solve, the default before issue 10), for the comparison of
what moved with the default information model.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import xarray as xr

import quadswarm as qs
from quadswarm.study import default_controllers

PAPER_MODEL = {"formation_reference": "consensus", "neighbour_acceleration": "solve"}


def worst(metrics: dict, key: str) -> float | None:
    values = [v for axes in metrics[key].values() for v in axes.values()]
    return None if any(v is None for v in values) else max(values)


def row(name: str, metrics: dict, ds: xr.Dataset) -> str:
    settle = metrics["settling_time_s"]
    n_settled = sum(v is not None for axes in settle.values() for v in axes.values())
    n_total = sum(len(axes) for axes in settle.values())
    s_max = worst(metrics, "settling_time_s")
    late = ds.sel(time=slice(float(ds.time[-1]) - 20.0, None))
    alt = float(late.formation_error.sel(axis="z").mean())
    peak = metrics["peak"]
    return (f"| {name} | {metrics['status']} | "
            f"{'–' if s_max is None else f'{s_max:.2f}'} ({n_settled}/{n_total}) | "
            f"{worst(metrics, 'rmse_after_transient_m') * 1e3:.2f} | "
            f"{metrics['adjacent_distance_m']['max_abs_error_after_transient'] * 1e3:.2f} | "
            f"{metrics['leader_distance_m']['max_abs_error_after_transient'] * 1e3:.1f} | "
            f"{alt * 1e3:+.1f} | {peak['thrust_N']:.1f} | {peak['tilt_deg']:.1f} |")


HEADER = ("| controller | status | max settling [s] (settled) | max RMSE after transient [mm] "
          "| max adjacent error [mm] | max leader-distance error [mm] "
          "| mean e_z, last 20 s [mm] | peak thrust [N] | peak tilt [deg] |\n"
          "|---|---|---|---|---|---|---|---|---|")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("reproduction", type=Path, help="output directory of quadswarm reproduce")
    args = ap.parse_args()
    for scenario_dir in sorted(p for p in args.reproduction.iterdir() if p.is_dir()):
        print(f"\n### {scenario_dir.name}\n\n{HEADER}")
        for ctrl_dir in sorted(p for p in scenario_dir.iterdir() if (p / "metrics.json").exists()):
            metrics = json.loads((ctrl_dir / "metrics.json").read_text())
            with xr.open_dataset(ctrl_dir / "timeseries.nc") as ds:
                print(row(ctrl_dir.name, metrics, ds.load()))
    print("\n### paper-s2 with an independent wind realization per agent (wind.shared: false)"
          f"\n\n{HEADER}")
    sc = qs.load_scenario("paper-s2")
    wind = sc.disturbances.wind.model_dump() | {"shared": False}
    sc = sc.with_changes(disturbances={"wind": wind})
    for name in default_controllers():
        r = qs.run(sc, controller=name)
        print(row(name, r.metrics, r.dataset))
    for scenario in ("paper-s1", "paper-s2"):
        print(f"\n### {scenario} under the paper's information model (consensus, solve)"
              f"\n\n{HEADER}")
        for name in default_controllers():
            r = qs.run(scenario, controller=name, controller_options={name: PAPER_MODEL})
            print(row(name, r.metrics, r.dataset))


if __name__ == "__main__":
    main()
