"""What the most literal reading of ABRINFTSMC does on paper-s1, and which choice fixes it.

Usage: ``python tools/literal_ablation.py [--duration S]``. Prints a Markdown table (used in
docs/abrinftsmc.md): each row starts from the literal options and changes one of them.
"""

from __future__ import annotations

import argparse

import numpy as np

import quadswarm as qs
from quadswarm.controllers.abrinftsmc import LITERAL_OPTIONS

ROWS = [
    ("literal reading (`abrinftsmc-literal`)", {}),
    ("literal + `pitch_form: atan2`", {"pitch_form": "atan2"}),
    ("literal + `vertical_accel_floor_mps2: 1.0`", {"vertical_accel_floor_mps2": 1.0}),
    ("literal + `attitude_filter_omega_rad_s: 100`", {"attitude_filter_omega_rad_s": 100.0}),
    ("literal + `sig_form: smooth`", {"sig_form": "smooth"}),
    ("defaults (`abrinftsmc`)", None),
]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=30.0)
    args = ap.parse_args()
    print("| options | status | max \\|e\\| after 20 s [mm] | torque variation after 20 s "
          "[N m/s] | peak torque after 1 s [N m] |")
    print("|---|---|---|---|---|")
    for label, change in ROWS:
        options = {} if change is None else {**LITERAL_OPTIONS, **change}
        r = qs.run("paper-s1", duration_s=args.duration,
                   controller_options={"abrinftsmc": options})
        ds = r.dataset
        late = ds.sel(time=slice(20.0, None))
        if r.ok and late.sizes["time"]:
            err = f"{float(np.abs(late.formation_error).max()) * 1e3:.1f}"
            tau = late.torque.sel(angle=["phi", "theta"]).values
            span = float(late.time[-1] - late.time[0])
            tilt_rms = f"{np.abs(np.diff(tau, axis=0)).sum(axis=0).max() / span:.3g}"
        else:
            err = tilt_rms = "–"
        torque = ds.torque.sel(time=slice(1.0, None))
        peak = f"{float(np.abs(torque).max()):.2f}" if torque.sizes["time"] else "–"
        status = r.status if r.ok else r.message.split(";")[0]
        print(f"| {label} | {status} | {err} | {tilt_rms} | {peak} |")


if __name__ == "__main__":
    main()
