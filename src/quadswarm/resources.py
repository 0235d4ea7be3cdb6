"""Memory estimate of a run, checked before anything large is allocated.

A scenario's sizes (agents N, ``duration_s``, ``dt_s``, ``record_period_s``, the wind's
``sample_period_s``) fix the arrays a run needs. :func:`check_resources` estimates them and
refuses a run that would not fit with a :class:`~quadswarm.errors.ResourceError` naming the
estimate, the limit and the option that lowers the largest part, instead of a ``MemoryError``
(or an abort) minutes later. The estimate, all in float64 (8 bytes):

- **records**: T = ``duration_s / record_period_s + 1`` records of N (26 + K) + 6 values (state,
  inputs, desired attitude, rotor speeds and wind per agent, K recorded controller states,
  the leader), counted twice: the dataset derives formation and consensus errors from them and
  the metrics and the NetCDF writer make copies;
- **wind series**: S = ``duration_s / sample_period_s + 2`` samples of 3 components for one
  stream (``shared``) or N, counted four times (the Dryden filters' noise and states);
- **graph matrices**: the dense N × N adjacency, Laplacian and leader matrices (5 N² values);
- **work arrays**: the integrator's and the controller's per-agent arrays;
- **imperfections** (``docs/faults.md``), when on: per record 12 N measured states, 2 E packet
  ages and weights, 8 N flags, pinning and rotor effectiveness, counted twice like the records;
  with a delay, E (D + J + 1) packets in flight (E: the edges of the graph, N (N − 1) for a
  custom one, at most that).

The limit is ``$QUADSWARM_MEMORY_LIMIT`` (bytes, or with a suffix ``K``, ``M``, ``G``, ``T``:
``8G``), otherwise 80 % of the memory available when the check runs (``MemAvailable``). A run
of more than 2^53 steps (``duration_s / dt_s``) is refused too: the loop counts steps exactly
only up to there.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass

from .errors import ResourceError

__all__ = ["MAX_STEPS", "Estimate", "check_resources", "estimate", "memory_limit"]

MAX_STEPS = 2**53
"""Most plant steps of one run."""

_FLOAT = 8
_UNITS = {"": 1, "K": 2**10, "M": 2**20, "G": 2**30, "T": 2**40}


@dataclass(frozen=True)
class Estimate:
    """Bytes per part of one run and, per part, what it is and the option that lowers it."""

    parts: dict[str, int]
    detail: dict[str, str]

    @property
    def total(self) -> int:
        """All parts together [bytes]."""
        return sum(self.parts.values())

    @property
    def largest(self) -> str:
        """Name of the largest part."""
        return max(self.parts, key=self.parts.__getitem__)


def estimate(scenario, controller: str | None = None) -> Estimate:
    """Memory one run of ``scenario`` (a :class:`quadswarm.config.Scenario`) needs.

    ``controller`` (default the scenario's) fixes the number of recorded controller states.
    Sizes the scenario does not determine yet (a custom formation without offsets) count as
    one agent: the scenario is refused for that reason when it is built.
    """
    from .controllers import get_controller
    from .controllers.base import lane_width

    spec = get_controller(controller if controller is not None else scenario.controller)
    n = scenario.formation.n_followers or 1
    k = len(spec.recorded)
    records = math.floor(scenario.duration_s / scenario.record_period_s + 1e-9) + 1
    parts = {
        "records": 2 * records * (n * (26 + k) + 6) * _FLOAT,
        "graph matrices": 5 * n * n * _FLOAT,
        "work arrays": (n * ((12 * 12 + 4 * 8) * _FLOAT + spec.work_dtype.itemsize
                             + spec.state_dtype.itemsize)
                        + spec.lanes[0] * lane_width(spec.lanes[1], n) * _FLOAT),
    }
    detail = {
        "records": f"{_count(records)} records of {n:,} agents: raise record_period_s (now "
                   f"{scenario.record_period_s:g} s) or shorten duration_s (now "
                   f"{scenario.duration_s:g} s)",
        "graph matrices": f"dense {n:,} x {n:,} graph matrices: fewer agents "
                          "(formation.n_agents)",
        "work arrays": f"work arrays of {n:,} agents: fewer agents (formation.n_agents)",
    }
    extra = _imperfection_values(scenario, n)
    if extra:
        per_record, fixed = extra
        parts["imperfections"] = (2 * records * per_record + fixed) * _FLOAT
        detail["imperfections"] = (
            f"records of the imperfections of {_count(records)} records: raise record_period_s "
            f"(now {scenario.record_period_s:g} s) or shorten the network delay")
    wind = scenario.disturbances.wind
    if wind is not None:
        samples = math.ceil(scenario.duration_s / wind.sample_period_s) + 2
        streams = 1 if wind.shared else n
        parts["wind series"] = 4 * samples * streams * 3 * _FLOAT
        detail["wind series"] = (
            f"{_count(samples)} wind samples x {streams:,} stream{'s' if streams > 1 else ''}: "
            f"raise disturbances.wind.sample_period_s (now {wind.sample_period_s:g} s)"
            + ("" if wind.shared else " or set disturbances.wind.shared: true"))
    return Estimate(parts, detail)


def _imperfection_values(scenario, n: int) -> tuple[int, int] | None:
    """(values per record, values in flight) of the imperfections, or None when all are off."""
    fc, net = scenario.formation, scenario.network
    network_on = net.imperfect or bool(scenario.faults.agents_lost)
    if not (network_on or scenario.sensors or scenario.faults.rotors or scenario.ground):
        return None
    edges = {"chain": n - 1, "paper-chain": n - 1, "ring": 2 * n, "ring-directed": n,
             "grid": 4 * n}.get(fc.graph, n * (n - 1))
    if net.schedule:
        edges = n * (n - 1)
    per_record = 12 * n + 8 * n + (2 * edges if network_on else 0)
    delay = net.delay
    flight = 0 if delay is None else edges * (delay.periods + delay.jitter_periods + 1) * 12
    return per_record, flight


def memory_limit() -> tuple[int, str]:
    """(limit [bytes], where it comes from): ``$QUADSWARM_MEMORY_LIMIT`` or 80 % of the
    available memory."""
    text = os.environ.get("QUADSWARM_MEMORY_LIMIT", "").strip()
    if text:
        m = re.fullmatch(r"(\d+(?:\.\d+)?)\s*([KMGT]?)i?B?", text, flags=re.IGNORECASE)
        if m is None:
            raise ResourceError(f"QUADSWARM_MEMORY_LIMIT={text!r} is not a size (e.g. 8G, "
                                "512M or a number of bytes)")
        return int(float(m.group(1)) * _UNITS[m.group(2).upper()]), "QUADSWARM_MEMORY_LIMIT"
    return int(0.8 * _available_bytes()), "80 % of the available memory; QUADSWARM_MEMORY_LIMIT"


def _available_bytes() -> int:
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):  # no way to tell: do not refuse
        return 2**62


def check_resources(scenario, controller: str | None = None, runs: int = 1,
                    runs_option: str = "chunk_size") -> Estimate:
    """Refuse a run (or ``runs`` runs held in memory at once) that would not fit.

    Raises
    ------
    ResourceError
        With the estimate, the limit and the option that lowers the largest part (and, for
        ``runs > 1``, ``runs_option``).
    """
    steps = scenario.duration_s / scenario.dt_s
    if steps > MAX_STEPS:
        raise ResourceError(
            f"{scenario.name}: duration_s / dt_s = {steps:.3g} steps, more than the 2^53 a run "
            "can count: shorten duration_s or raise dt_s")
    _check_time_grid(scenario)
    est = estimate(scenario, controller)
    limit, source = memory_limit()
    need = est.total * runs
    if need > limit:
        what = f"{runs:,} runs at once need" if runs > 1 else "the run needs"
        fewer = f"; or fewer runs at once ({runs_option})" if runs > 1 else ""
        raise ResourceError(
            f"{scenario.name}: {what} about {_size(need)} of memory, more than the "
            f"{_size(limit)} allowed ({source}); most of it is {est.detail[est.largest]}"
            f"{fewer}")
    return est


def _check_time_grid(scenario) -> None:
    """Refuse periods off the plant's time grid before estimating: records counted at a
    ``record_period_s`` the run would refuse (1e-9 s at dt_s = 1 ms) give an estimate, and an
    advice, that mean nothing."""
    from .config import ScenarioError  # (lazy: config imports this module)
    from .simulator import Timing

    sc = scenario
    try:
        Timing.of(sc.duration_s, sc.dt_s, sc.control_period_s or sc.dt_s, sc.record_period_s)
    except ValueError as exc:
        raise ScenarioError(f"{sc.name}: {exc}") from None


def _size(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            if unit == "B":
                return f"{n:.0f} {unit}"
            return f"{n:.1f} {unit}" if n < 1e6 else f"{n:.3g} {unit}"
        n /= 1024
    raise AssertionError  # pragma: no cover


def _count(n: int) -> str:
    """A count as people read it: 10,000,001, or 1e+18 where the digits stop meaning much."""
    return f"{n:,}" if n < 10**12 else f"{n:.3g}"
