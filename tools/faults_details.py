"""The figures in the prose of docs/faults.md that the tables of ``tools/faults_table.py`` do
not show: where the error of each imperfection sits.

Usage: ``python tools/faults_details.py`` (about a minute on 2 cores once the loops are
compiled). Flies ABRINFTSMC (its defaults, and the paper's consensus law with the idealized
solve, :data:`faults_table.IDEAL`) and prints

- under the 50 ms delay of ``paper-s2-delay``: the RMSE after the transient of each follower
  (3-D, as in the tables) and the leader's RMS speed there;
- under packet loss (``paper-s2-packet-loss`` and 95 % in bursts of 20) and edge drop-outs: the
  mean and largest age of the packets the receivers hold, and the RMSE of each follower;
- with a rotor at η = 0.5 under the rotor-speed limits: the share of the time from the fault on
  that the faulty rotor runs at its speed limit, the follower's altitude at the fault, and how
  long after the fault the run ends.
"""

from __future__ import annotations

import numpy as np
from faults_table import IDEAL, LIMITED, _loss, _rotor

import quadswarm as qs
from quadswarm.vehicle import QuadParams

MODELS = {"default": {}, "consensus + solve": IDEAL}
DROPOUTS = {"network": {"dropouts": {"rate_per_s": 1.0, "mean_outage_s": 0.5}}}


def _fly(preset: str, options: dict, changes: dict | None = None) -> qs.RunResult:
    sc = qs.load_scenario(preset)
    if changes:
        sc = sc.with_changes(**changes)
    if options:
        sc = sc.with_changes(controller_options={"abrinftsmc": options})
    return qs.run(sc, controller="abrinftsmc")


def _after(r: qs.RunResult):
    return r.dataset.sel(time=slice(r.scenario.metrics.transient_s, None))


def _per_follower(r: qs.RunResult) -> str:
    after = _after(r)
    norm = np.sqrt((after.formation_error**2).sum("axis"))
    rms = np.sqrt((norm**2).mean("time"))
    return ", ".join(f"{int(a)}: {float(rms.sel(agent=a)) * 1e3:.1f} mm" for a in rms.agent)


def _ages(r: qs.RunResult) -> str:
    sc = r.scenario
    age = r.dataset.packet_age * (sc.control_period_s or sc.dt_s) * 1e3
    return f"packet age mean {float(age.mean()):.1f} ms, largest {float(age.max()):.0f} ms"


def delay() -> None:
    for model, options in MODELS.items():
        r = _fly("paper-s2-delay", options)
        print(f"delay 50 ms, {model}: {r.status}; per follower RMSE {_per_follower(r)}")
    lead = _after(r).leader_velocity
    print(f"leader RMS speed after the transient: "
          f"{float(np.sqrt((lead**2).sum('axis').mean())):.3f} m/s")


def loss() -> None:
    cases = {"paper-s2-packet-loss (30 %)": None, "95 %, bursts of 20": _loss(0.95)}
    for case, changes in cases.items():
        for model, options in MODELS.items():
            r = _fly("paper-s2-packet-loss", options, changes)
            print(f"loss {case}, {model}: {r.status}; {_ages(r)}; RMSE {_per_follower(r)}")
    for model, options in MODELS.items():
        r = _fly("paper-s2", options, DROPOUTS)
        print(f"drop-outs 1/s, 0.5 s, {model}: {r.status}; {_ages(r)}; "
              f"RMSE {_per_follower(r)}")


def rotor() -> None:
    r = _fly("paper-s2-rotor-fault", {}, _rotor(0.5) | LIMITED)
    fault = r.scenario.faults.rotors[0]
    limit = QuadParams.dji_f450().rotor_speed_max_radps
    ds = r.dataset.sel(agent=fault.agent)
    after = ds.sel(time=slice(fault.from_s, None))
    at_limit = float((after.rotor_speed.sel(rotor=fault.rotor) >= 0.999 * limit).mean())
    z0 = float(ds.position.sel(axis="z").interp(time=fault.from_s))
    end = float(r.dataset.time[-1]) - fault.from_s
    print(f"rotor η = 0.5 with limits: {r.status} ({r.message.split(';')[0]}); faulty rotor "
          f"at its limit {at_limit:.0%} of the time from the fault; altitude at the fault "
          f"{z0:.2f} m; run ends {end:.2f} s after the fault")


if __name__ == "__main__":
    delay()
    loss()
    rotor()
