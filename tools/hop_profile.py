"""The two chain presets under each information model: the numbers of docs/graphs.md.

Usage: ``python tools/hop_profile.py``. Flies

- ``chain-12-two-way`` (100 s) with ABRINFTSMC under every information model (status, worst
  RMSE after the transient, peak thrust and tilt), and
- ``chain-12-one-way-wind`` (100 s) with every formation controller under every model,
  printing per follower (= hops from the leader) the RMSE of the formation error after the
  transient (3-D, mm) and, under ``leader-estimate``, the RMSE of its leader estimate
  |ξ̂_0 − ξ_0| (mm).
"""

from __future__ import annotations

import numpy as np

import quadswarm as qs

MODELS = {
    "leader-estimate": {"formation_reference": "leader-estimate"},
    "consensus-delayed": {"formation_reference": "consensus", "neighbour_acceleration": "delayed"},
    "consensus-zero": {"formation_reference": "consensus", "neighbour_acceleration": "zero"},
    "consensus-solve": {"formation_reference": "consensus", "neighbour_acceleration": "solve",
                        "solve_max_sweeps": 5000},
}
CONTROLLERS = ("abrinftsmc", "pcfsmc", "drfc", "pid")


def _worst_rmse(result) -> float:
    values = [v for ax in result.metrics["rmse_after_transient_m"].values() for v in ax.values()]
    return max(values)


def two_way() -> None:
    print("| information model | status | worst RMSE after 20 s [mm] | peak thrust [N] | "
          "peak tilt [deg] |")
    print("|---|---|---|---|---|")
    for model, options in MODELS.items():
        r = qs.run("chain-12-two-way", controller_options={"abrinftsmc": options})
        rmse = f"{_worst_rmse(r) * 1e3:.2f}" if r.ok else "–"
        status = r.status if r.ok else r.message.split(";")[0]
        peak = r.metrics["peak"]
        print(f"| {model} | {status} | {rmse} | {peak['thrust_N']:.0f} | "
              f"{peak['tilt_deg']:.0f} |")


def one_way() -> None:
    sc = qs.load_scenario("chain-12-one-way-wind")
    t0 = sc.metrics.transient_s
    n = sc.formation.n_agents
    print("| controller | information model | status | "
          + " | ".join(f"{i}" for i in range(1, n + 1)) + " |")
    print("|---|---|---|" + "---|" * n)
    for controller in CONTROLLERS:
        for model, options in MODELS.items():
            r = qs.run(sc, controller=controller, controller_options={controller: options})
            status = r.status if r.ok else r.message.split(";")[0]
            if not r.ok:
                print(f"| `{controller}` | {model} | {status} |" + " – |" * n)
                continue
            late = r.dataset.sel(time=slice(t0, None))
            e = late.formation_error.values  # (time, agent, axis)
            rmse = np.sqrt((e**2).sum(axis=2).mean(axis=0)) * 1e3
            print(f"| `{controller}` | {model} | ok | "
                  + " | ".join(f"{v:.1f}" for v in rmse) + " |")
            if model == "leader-estimate" and controller == "abrinftsmc":
                cs = late.controller_state
                est = np.stack([cs.sel(controller_var=f"leader_est_{a}").values
                                for a in "xyz"], axis=-1)
                lead = late.leader_position.values[:, None, :]
                err = np.sqrt(((est - lead) ** 2).sum(axis=2).mean(axis=0)) * 1e3
                print(f"| `{controller}` | leader estimate error | – | "
                      + " | ".join(f"{v:.2g}" for v in err) + " |")


def main() -> None:
    two_way()
    print()
    one_way()


if __name__ == "__main__":
    main()
