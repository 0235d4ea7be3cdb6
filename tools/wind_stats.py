"""The Dryden figures of paper-s2 quoted in docs/scenarios.md.

Usage: ``python tools/wind_stats.py``. Prints the MIL-F-8785C scales and intensities of the
preset, the peak total wind speed of seeds 0-4 (seed 2 is the preset's), and the eq 64 drag
acceleration of the paper-s2 run after its 20 s transient.
"""

from __future__ import annotations

import numpy as np

import quadswarm as qs
from quadswarm.config import build_setup
from quadswarm.wind import DrydenTurbulence, dryden_scales


def main() -> None:
    sc = qs.load_scenario("paper-s2")
    wc = sc.disturbances.wind
    lengths, sigmas = dryden_scales(wc.dryden.altitude_m, wc.dryden.w20_mps)
    airspeed = DrydenTurbulence(wc.dryden.w20_mps, wc.dryden.altitude_m).resolved_airspeed(
        wc.mean_mps)
    print(f"sigma (u, v, w) = {np.round(sigmas, 2)} m/s, L (u, v, w) = {np.round(lengths, 2)} m, "
          f"V = {airspeed:.2f} m/s, u correlation time {lengths[0] / airspeed:.1f} s")
    for seed in range(5):
        wind = build_setup(sc.with_changes(seed=seed)).wind[:, 0, :]
        print(f"seed {seed}: peak total wind speed {np.linalg.norm(wind, axis=1).max():.2f} m/s")
    ds = qs.run(sc).dataset.sel(time=slice(sc.metrics.transient_s, None))
    rel = ds.velocity - ds.wind
    drag = np.sqrt(((wc.drag_per_m * rel * np.abs(rel)) ** 2).sum("axis"))  # |d| per agent
    print(f"eq 64 drag magnitude after the transient: mean {float(drag.mean()):.2f} m/s^2, "
          f"peak {float(drag.max()):.2f} m/s^2")


if __name__ == "__main__":
    main()
