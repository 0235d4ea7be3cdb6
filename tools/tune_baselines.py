"""Gain selection for the baseline controllers (pcfsmc, drfc, pid) and the paper comparison.

The protocol is written out in ``docs/baselines.md``; in short:

1. Tuning case: paper-s1 shortened to ``--duration`` seconds (20 s), nominal and
   disturbance-free (no parametric uncertainty, no gusts, no drag/gyroscopic/friction terms),
   the same initial positions, leader, graph, 1 ms RK4 and 1 ms sampled controller for all,
   every controller under the paper's information model (``TUNING_MODEL``).
2. Reference: ABRINFTSMC with its defaults (and ``TUNING_MODEL``) on that case gives its
   settling-time profile T_ref,ij (per agent i and axis j) and P_ref (its peak thrust).
3. For every grid point of a baseline: admissible if the run is ok, every agent/axis settles,
   and the peak thrust is ≤ P_ref (no more actuator authority than the reference).
4. Choice: the admissible point whose settling profile is closest to the reference's,
   D = mean_ij |T_ij − T_ref,ij|; points within 0.1 s of the best D (practically the same
   speed) are ranked by peak thrust (0.1 N steps), then by the torque chattering index
   (0.1 N m/s steps), then by grid order.

The chosen gains are the defaults of the options models; ``--check`` verifies that they are.
``--compare`` then runs the full paper-s1 and paper-s2 scenarios (as shipped, 100 s) with every
controller's defaults and prints the comparison table of ``docs/baselines.md``.

Usage::

    python tools/tune_baselines.py              # grid search, prints the choice
    python tools/tune_baselines.py --check      # ... and fail if the defaults differ
    python tools/tune_baselines.py --compare    # full paper-s1 / paper-s2 comparison only
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
import time
from typing import Any

from quadswarm.config import Scenario, build_setup, load_scenario
from quadswarm.controllers import get_controller
from quadswarm.metrics import compute_metrics
from quadswarm.simulator import simulate

TIE_S = 0.1  # profile distances this close to the best count as practically equal [s]
TUNING_MODEL = {"formation_reference": "consensus", "neighbour_acceleration": "solve"}
"""The information model of the tuning case, for the reference and every grid point: the
paper's (its consensus law with the idealized exact neighbour accelerations), so the gains are
chosen for the laws as the papers state them, independently of the default information model
(docs/baselines.md)."""


def tuning_case(duration_s: float) -> Scenario:
    """Nominal, disturbance-free paper-s1, shortened."""
    return load_scenario("paper-s1").with_changes(
        duration_s=duration_s, uncertainty={}, disturbances={},
        vehicle={"drag": False, "gyroscopic": False, "friction": False})


def mass_case(duration_s: float) -> Scenario:
    """The tuning case with the paper-s1 parametric error (+20 % mass and inertia) only."""
    return tuning_case(duration_s).with_changes(uncertainty={"mass": 0.2, "inertia": 0.2})


def _values(table: dict[str, dict[str, float | None]]) -> list[float | None]:
    return [v for row in table.values() for v in row.values()]


def _max_or_none(values: list[float | None]) -> float | None:
    return None if None in values or not values else max(values)


def summary(scenario: Scenario, controller: str, options: dict[str, Any] | None = None,
            transient_s: float | None = None) -> dict[str, Any]:
    """Run one case and reduce its metrics to the numbers the protocol uses."""
    sc = scenario
    if options:
        sc = sc.with_changes(controller_options={controller: options})
    r = simulate(build_setup(sc, controller=controller))
    m = compute_metrics(r.dataset, transient_s=sc.metrics.transient_s
                        if transient_s is None else transient_s)
    settle = _values(m["settling_time_s"])
    rmse = _values(m["rmse_after_transient_m"])
    chatter = [v for a, row in m["chattering"].items() if a != "definition"
               for k, v in row.items() if k != "thrust"]
    ez = r.dataset["formation_error"].sel(axis="z")
    t_end = float(r.dataset["time"][-1])
    return {
        "status": r.status,
        "settling_max_s": None if None in settle else max(settle),
        "settling_all_s": settle,
        "settled": f"{sum(v is not None for v in settle)}/{len(settle)}",
        "rmse_max_m": None if None in rmse else max(rmse),
        "rmse_xy_max_m": _max_or_none([v for row in m["rmse_after_transient_m"].values()
                                       for k, v in row.items() if k != "z"]),
        "adjacent_max_m": m["adjacent_distance_m"]["max_abs_error_after_transient"],
        "leader_max_m": m["leader_distance_m"]["max_abs_error_after_transient"],
        "thrust_peak_N": m["peak"]["thrust_N"],
        "tilt_peak_deg": m["peak"]["tilt_deg"],
        "torque_peak_Nm": m["peak"]["torque_Nm"],
        "chatter_torque": max(chatter) if chatter else None,
        "z_error_end_m": float(ez.sel(time=slice(t_end - 5.0, None)).mean()),
    }


# --- the grids: a few scale factors per baseline ------------------------------------------------


def pcfsmc_grid():
    for alpha, k, h in itertools.product((0.5, 1.0, 1.5, 2.0, 3.0, 4.0),
                                         (0.5, 1.0, 2.0, 4.0, 8.0),
                                         (0.02, 0.05, 0.1, 0.2, 0.4)):
        o = {"alpha1": alpha, "alpha2": alpha, "k1": k, "k2": k, "horizon_s": h}
        if fixed_time_active(o):
            yield o


def fixed_time_active(values: dict[str, Any]) -> bool:
    """True when the PCFSMC fixed-time reaching law acts for some s.

    The horizon bound replaces the law by ṡ = −s/h wherever h (k1 |s|^(a−1) + k2 |s|^(b−1))
    > 1; if that holds for every s the design is a linear reaching law, not fixed-time, and is
    not admitted. The minimum over |s| is at |s|* = [k1 (1 − a) / (k2 (b − 1))]^(1/(b − a)).
    """
    o = get_controller("pcfsmc").validated_options(values)
    k1, k2 = (float(v if isinstance(v, float | int) else min(v)) for v in (o.k1, o.k2))
    star = (k1 * (1 - o.a) / (k2 * (o.b - 1))) ** (1 / (o.b - o.a))
    return o.horizon_s * (k1 * star ** (o.a - 1) + k2 * star ** (o.b - 1)) < 1.0


def drfc_grid():
    for c, k, ks, phi in itertools.product((1.0, 1.5, 2.0, 2.5, 3.0),
                                           (0.25, 0.5, 1.0, 2.0, 4.0), (1.0, 2.0, 4.0, 8.0),
                                           (0.2, 0.5, 1.0)):
        yield {"c": c, "k": k, "switching_gain": ks, "boundary_layer": phi}


PID_BASE = {"kp_pos": (0.95, 0.95, 1.0), "kp_vel": (1.8, 1.8, 4.0), "ki_vel": (0.4, 0.4, 2.0),
            "kd_vel": (0.2, 0.2, 0.0)}
"""PX4-like ratios of the position and velocity gains, scaled by the grid."""


def pid_grid():
    for sp, sv, si in itertools.product((1.0, 1.5, 2.0, 2.5, 3.0), (1.0, 1.5, 2.0, 3.0, 4.0),
                                        (0.5, 1.0)):
        yield {
            "kp_pos": _scaled(PID_BASE["kp_pos"], sp),
            "kp_vel": _scaled(PID_BASE["kp_vel"], sv),
            "ki_vel": _scaled(PID_BASE["ki_vel"], sv * si),
            "kd_vel": _scaled(PID_BASE["kd_vel"], sv),
        }


def _scaled(v: tuple[float, ...], s: float) -> tuple[float, ...]:
    return tuple(round(x * s, 6) for x in v)


GRIDS = {"pcfsmc": pcfsmc_grid, "drfc": drfc_grid, "pid": pid_grid}
SENSITIVITY = {"pcfsmc": ("k1", "k2"), "drfc": ("switching_gain", "boundary_layer"),
               "pid": ("ki_vel",)}
"""Gains the nominal case hardly sees but a model error does (reported, not used to choose)."""


def profile_distance(s: dict, ref: dict) -> float:
    """Mean over agents and axes of |T_ij − T_ref,ij| [s] (settling-time profile distance)."""
    pairs = list(zip(s["settling_all_s"], ref["settling_all_s"], strict=True))
    return sum(abs(a - b) for a, b in pairs) / len(pairs)


def choose(rows: list[tuple[dict, dict]], ref: dict):
    """The protocol's choice among (options, summary) rows.

    Returns (chosen row or None, admissible rows, tied rows).
    """
    ok = [(o, s) for o, s in rows if s["status"] == "ok" and s["settling_max_s"] is not None
          and s["thrust_peak_N"] is not None and s["thrust_peak_N"] <= ref["thrust_peak_N"]]
    if not ok:
        return None, [], []
    best = min(profile_distance(s, ref) for _, s in ok)
    ties = [(o, s) for o, s in ok if profile_distance(s, ref) <= best + TIE_S]
    ties.sort(key=lambda r: (round(r[1]["thrust_peak_N"], 1),  # stable: then grid order
                             round(r[1]["chatter_torque"] or 0.0, 1)))
    return ties[0], ok, ties


def _fmt(v: Any) -> str:
    if v is None:
        return "—"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def tune(duration_s: float, names: list[str], check: bool) -> bool:
    case = tuning_case(duration_s)
    transient = duration_s / 2
    ref = summary(case, "abrinftsmc", TUNING_MODEL, transient_s=transient)
    t_ref, p_ref = ref["settling_max_s"], ref["thrust_peak_N"]
    print(f"tuning case: paper-s1, {duration_s:g} s, nominal, disturbance-free; "
          f"RMSE window t >= {transient:g} s")
    print(f"reference abrinftsmc: T_ref = {t_ref:.3f} s (max), P_ref = {p_ref:.2f} N, "
          f"tilt {ref['tilt_peak_deg']:.1f} deg, RMSE {ref['rmse_max_m']:.2e} m")
    print("  settling profile [s]: " + " ".join(f"{v:.2f}" for v in ref["settling_all_s"]))
    all_match = True
    for name in names:
        t0 = time.perf_counter()
        rows = [(o, summary(case, name, {**TUNING_MODEL, **o}, transient))
                for o in GRIDS[name]()]
        chosen, ok, ties = choose(rows, ref)
        print(f"\n{name}: {len(rows)} grid points, {len(ok)} admissible "
              f"({time.perf_counter() - t0:.0f} s)")
        ranked = sorted(ok, key=lambda r: profile_distance(r[1], ref))[:5]
        for o, s in ranked:
            print(f"  D={profile_distance(s, ref):.3f} s  T={s['settling_max_s']:.2f} s  "
                  f"P={s['thrust_peak_N']:.1f} N  "
                  f"tilt={s['tilt_peak_deg']:.1f}  chatter={_fmt(s['chatter_torque'])}  {o}")
        if chosen is None:
            print("  no admissible grid point")
            all_match = False
            continue
        o, s = chosen
        print(f"  chosen: {o}")
        print("  " + "  ".join(f"{k}={_fmt(v)}" for k, v in s.items()
                               if k not in ("settling_all_s", "settled")))
        # transparency only, not used for the choice: how the equally good nominal candidates
        # differ under the +20 % mass error of paper-s1
        spread = [summary(mass_case(duration_s), name, {**TUNING_MODEL, **t[0]},
                          transient)["z_error_end_m"] for t in ties]
        print(f"  {len(ties)} tied candidates; mean z error over the last 5 s with +20 % mass: "
              f"chosen {spread[0]:.4f} m, range [{min(spread):.4f}, {max(spread):.4f}] m")
        keys = SENSITIVITY[name]
        near = [(oo, ss) for oo, ss in ok
                if all(_same(oo[k], o[k]) for k in o if k not in keys)
                and profile_distance(ss, ref) <= profile_distance(s, ref) + 0.5]
        print(f"  sensitivity to {', '.join(keys)} (other gains as chosen, D within 0.5 s of the "
              "choice; not used to choose):")
        for oo, ss in near:
            z = summary(mass_case(duration_s), name, {**TUNING_MODEL, **oo},
                        transient)["z_error_end_m"]
            print(f"    {dict((k, oo[k]) for k in keys)}: D={profile_distance(ss, ref):.3f} s  "
                  f"T={ss['settling_max_s']:.2f} s  z error with +20 % mass {z:.4f} m")
        defaults = get_controller(name).validated_options().model_dump()
        diff = {k: (defaults[k], v) for k, v in o.items()
                if not _same(defaults[k], v)}
        print("  defaults match the choice" if not diff else f"  defaults differ: {diff}")
        all_match &= not diff
    return all_match or not check


def _same(a: Any, b: Any) -> bool:
    aa = a if isinstance(a, tuple | list) else (a,) * 3
    bb = b if isinstance(b, tuple | list) else (b,) * 3
    return all(math.isclose(x, y, rel_tol=1e-9) for x, y in zip(aa, bb, strict=True))


def compare(names: list[str]) -> None:
    """Full paper scenarios, every controller with its defaults."""
    cols = ("status", "settling_max_s", "settled", "rmse_max_m", "rmse_xy_max_m",
            "adjacent_max_m", "leader_max_m", "z_error_end_m", "thrust_peak_N", "tilt_peak_deg")
    for preset in ("paper-s1", "paper-s2"):
        sc = load_scenario(preset)
        print(f"\n{preset} ({sc.duration_s:g} s, transient {sc.metrics.transient_s:g} s)")
        print("| controller | " + " | ".join(cols) + " |")
        print("|---" * (len(cols) + 1) + "|")
        for name in ["abrinftsmc", *names]:
            s = summary(sc, name)
            print(f"| {name} | " + " | ".join(_fmt(s[c]) for c in cols) + " |")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0, help="tuning run length [s]")
    ap.add_argument("--only", choices=sorted(GRIDS), action="append", help="one baseline")
    ap.add_argument("--check", action="store_true", help="exit 1 if defaults != choice")
    ap.add_argument("--compare", action="store_true", help="only the full paper comparison")
    args = ap.parse_args(argv)
    names = args.only or list(GRIDS)
    if args.compare:
        compare(names)
        return 0
    return 0 if tune(args.duration, names, args.check) else 1


if __name__ == "__main__":
    sys.exit(main())
