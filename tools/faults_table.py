"""The tables of docs/faults.md: every controller on every fault preset, and how far ABRINFTSMC
holds each imperfection.

Usage: ``python tools/faults_table.py`` (about 5 minutes on 2 cores once the loops are
compiled). Runs every preset of :data:`PRESETS` (paper-s2 first, as the reference) with every
controller of :data:`CONTROLLERS`, then ABRINFTSMC on the stronger cases of :data:`LIMITS`;
prints the Markdown tables and rewrites the parts of ``docs/faults.md`` between the
``faults-table`` and ``faults-limits`` markers with them (atomically). ``--print`` only prints.

Columns: status; RMSE after the transient (the largest over the followers of the RMS of the
3-D formation error |e_i| over t ≥ ``metrics.transient_s``); the worst |e_i| after the
transient; the peak tilt over the run; effort: the mean thrust per follower after the
transient and its variation rate (the chattering index of ``metrics.json``, mean over the
followers). Lost followers are left out, as in ``metrics.json``.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

import quadswarm as qs
from quadswarm.results import atomic_path

PRESETS = ("paper-s2", "paper-s2-rotor-fault", "paper-s2-packet-loss", "paper-s2-delay",
           "paper-s2-noise", "paper-s2-switching", "paper-s2-agent-loss", "takeoff-6")
IDEAL = {"formation_reference": "consensus", "neighbour_acceleration": "solve"}
"""The paper's consensus law with the idealized, centralized solve for ν̇_j (docs/graphs.md)."""
CONTROLLERS: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("abrinftsmc", "abrinftsmc", {}),
    ("abrinftsmc, consensus + solve", "abrinftsmc", IDEAL),
    ("abrinftsmc-literal", "abrinftsmc-literal", {}),
    ("pcfsmc", "pcfsmc", {}),
    ("drfc", "drfc", {}),
    ("pid", "pid", {}),
)
"""(row label, controller, options): the registered formation controllers with their defaults
(the distributed leader estimate), and ABRINFTSMC under the paper's consensus law with the
idealized solve as the comparison."""

NOISE = {"position": 0.02, "velocity": 0.05, "attitude": 0.008726646259971648,
         "rate": 0.017453292519943295}


def _loss(rate: float) -> dict:
    return {"network": {"loss": {"model": "gilbert-elliott", "rate": rate,
                                 "mean_burst_length": 20.0}}}


def _delay(ms: int) -> dict:
    return {"network": {"delay": {"periods": ms, "jitter_periods": 0}}}


def _rotor(eta: float) -> dict:
    return {"faults": {"rotors": [{"agent": 1, "rotor": 1, "from_s": 40.0,
                                   "effectiveness": eta}]}}


def _switching(period: float) -> dict:
    schedule = qs.load_scenario("paper-s2-switching").network.schedule
    return {"network": {"schedule": [p.model_dump() | {"from_s": (k + 1) * period}
                                     for k, p in enumerate(schedule)], "cycle_s": 3 * period}}


def _lost(agent: int) -> dict:
    return {"faults": {"agents_lost": [{"agent": agent, "at_s": 50.0, "fate": "fall",
                                        "neighbours": "repin"}]}}


LIMITED = {"vehicle": {"actuator_limits": True},
           "controller_options": {"abrinftsmc": qs.load_scenario(
               "paper-s1-limited").controller_options["abrinftsmc"]}}
"""paper-s1-limited's rotor-speed limits and ABRINFTSMC options (caps, tilt guard,
anti-windup)."""


def _noise(k: float) -> dict:
    return {"sensors": {c: {"sigma": k * s} for c, s in NOISE.items()}}


LIMITS: tuple[tuple[str, str, str, dict], ...] = (
    *(("rotor fault", f"η = {e:g}", "paper-s2-rotor-fault", _rotor(e)) for e in (0.5, 0.3, 0.2)),
    *(("packet loss", f"{r:.0%}, bursts of 20", "paper-s2-packet-loss", _loss(r))
      for r in (0.6, 0.9, 0.95)),
    *(("delay", f"{d} ms", "paper-s2-delay", _delay(d)) for d in (100, 150, 200)),
    *(("delay, consensus + solve", f"{d} ms", "paper-s2-delay",
       _delay(d) | {"controller_options": {"abrinftsmc": IDEAL}}) for d in (100, 200)),
    *(("noise", f"{k:g} × the preset's σ", "paper-s2-noise", _noise(k)) for k in (2, 4, 8)),
    *(("switching", f"every {p:g} s", "paper-s2-switching", _switching(p)) for p in (1.0, 0.1)),
    *(("rotor fault, rotor-speed limits", f"η = {e:g}", "paper-s2-rotor-fault",
       _rotor(e) | LIMITED) for e in (1.0, 0.7, 0.5)),
    ("edge drop-outs", "1 per s and edge, 0.5 s each", "paper-s2",
     {"network": {"dropouts": {"rate_per_s": 1.0, "mean_outage_s": 0.5}}}),
    *(("agent loss", f"follower {k} at 50 s, re-pinned", "paper-s2-agent-loss", _lost(k))
      for k in (2, 1)),
)
"""(imperfection, case, preset, changes): stronger cases than the presets', for ABRINFTSMC (its
defaults unless the changes say otherwise)."""

DOC = Path(__file__).resolve().parents[1] / "docs" / "faults.md"
HEADER = ("| {first} | status | RMSE after transient [m] | worst \\|e\\| after transient [m] "
          "| peak tilt [deg] | mean thrust [N] | thrust variation [N/s] |\n"
          "|---|---|---|---|---|---|---|")
KEYS = ("status", "rmse", "worst", "tilt", "thrust", "variation")


def row(result: qs.RunResult) -> dict[str, Any]:
    """The numbers of one run (NaN where the run has no sample after the transient)."""
    m, sc = result.metrics, result.scenario
    ds = result.dataset.sel(agent=[int(a) for a in m["agents"]])
    after = ds.sel(time=slice(sc.metrics.transient_s, None))
    norm = np.sqrt((after.formation_error**2).sum("axis"))
    ok = after.sizes["time"] > 0
    chatter = [m["chattering"][a]["thrust"] for a in m["agents"]]
    return {
        "status": "ok" if result.ok else result.message.split(";")[0],
        "rmse": float(np.sqrt((norm**2).mean("time")).max()) if ok else math.nan,
        "worst": float(norm.max()) if ok else math.nan,
        "tilt": m["peak"]["tilt_deg"],
        "thrust": float(after.thrust.mean()) if ok else math.nan,
        "variation": float(np.mean([c for c in chatter if c is not None] or [math.nan])),
    }


def fmt(v: Any) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "—"
    if isinstance(v, float):
        return f"{v:.3g}" if abs(v) < 1000 else f"{v:,.0f}"
    return str(v)


def _line(label: str, r: dict[str, Any]) -> str:
    return f"| {label} | " + " | ".join(fmt(r[k]) for k in KEYS) + " |"


def _run(preset: str, controller: str, options: dict, changes: dict | None = None) -> dict:
    sc = qs.load_scenario(preset)
    if changes:
        sc = sc.with_changes(**changes)
    if options:
        sc = sc.with_changes(controller_options={controller: options})
    r = row(qs.run(sc, controller=controller))
    print(f"{preset} / {controller} {options or ''} {changes or ''}: {r}", file=sys.stderr,
          flush=True)
    return r


def preset_table(preset: str) -> str:
    """Every controller on one preset."""
    lines = [f"### `{preset}`", "", qs.load_scenario(preset).description, "",
             HEADER.format(first="controller")]
    lines += [_line(label, _run(preset, c, o)) for label, c, o in CONTROLLERS]
    return "\n".join(lines)


def limits_table() -> str:
    """ABRINFTSMC on the stronger cases."""
    lines = [HEADER.replace("| {first} |", "| imperfection | case |").replace(
        "|---|", "|---|---|", 1)]
    lines += [_line(f"{what} | {case}", _run(preset, "abrinftsmc", {}, changes))
              for what, case, preset, changes in LIMITS]
    return "\n".join(lines)


def _replace(doc: str, name: str, text: str) -> str:
    begin, end = f"<!-- {name}:begin -->", f"<!-- {name}:end -->"
    head, rest = doc.split(begin, 1)
    _, tail = rest.split(end, 1)
    return f"{head}{begin}\n\n{text}\n\n{end}{tail}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--print", action="store_true", help="print only, leave docs/faults.md")
    args = ap.parse_args()
    tables = "\n\n".join(preset_table(p) for p in PRESETS)
    limits = limits_table()
    print(tables + "\n\n" + limits)
    if args.print:
        return
    doc = DOC.read_text(encoding="utf-8")
    doc = _replace(_replace(doc, "faults-table", tables), "faults-limits", limits)
    with atomic_path(DOC) as tmp:
        tmp.write_text(doc, encoding="utf-8")
    print(f"wrote {DOC}", file=sys.stderr)


if __name__ == "__main__":
    main()
