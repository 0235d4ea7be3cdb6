"""Formation controllers, chosen by name.

Every controller provides, in its own module:

- an options model (pydantic) with its gains and open choices;
- ``build(options, x0, period_s) -> (params, state0)``: packed parameters and per-agent state;
- a compiled ``step(t, x, leader, ptr, idx, w, pin, offsets, nominal, params, state, period,
  u_out, att_out, work)`` that fills the commanded inputs ``u_out`` (N, 4) and desired attitude
  ``att_out`` (N, 3) for all agents and advances ``state`` over one control period;
- the width of its per-agent scratch ``work`` and the names of the states it records.

:func:`controller_step` dispatches on an integer id inside compiled code (numba cannot cache
a loop that takes functions as arguments); adding a controller means adding its module, a
:data:`REGISTRY` entry and one branch there.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from pydantic import BaseModel

from .._jit import jit
from . import abrinftsmc, drfc, openloop, pcfsmc, pid

__all__ = ["REGISTRY", "ControllerSpec", "controller_step", "get_controller"]


@dataclass(frozen=True)
class ControllerSpec:
    """A registered controller."""

    name: str
    id: int
    summary: str
    options_model: type[BaseModel]
    build: Callable[..., Any]
    n_work: int
    recorded: list[tuple[str, int]]
    option_defaults: dict[str, Any] = field(default_factory=dict)

    def options(self, values: dict[str, Any] | None = None) -> BaseModel:
        """Validated options: the variant's defaults overridden by ``values``."""
        return self.options_model(**{**self.option_defaults, **(values or {})})


REGISTRY: dict[str, ControllerSpec] = {
    "abrinftsmc": ControllerSpec(
        "abrinftsmc", 0,
        "the paper's ABRINFTSMC (RFDCFCP + RFASC + adaptive gains), clean defaults",
        abrinftsmc.ABRINFTSMCOptions, abrinftsmc.build, abrinftsmc.WORK.size,
        abrinftsmc.RECORDED,
    ),
    "abrinftsmc-literal": ControllerSpec(
        "abrinftsmc-literal", 0,
        "ABRINFTSMC read literally (sign-based sig, atan, no guard, slow filter): diverges",
        abrinftsmc.ABRINFTSMCOptions, abrinftsmc.build, abrinftsmc.WORK.size,
        abrinftsmc.RECORDED, dict(abrinftsmc.LITERAL_OPTIONS),
    ),
    "open-loop": ControllerSpec(
        "open-loop", 1, "constant inputs or hover trim, no feedback (tests and trim checks)",
        openloop.OpenLoopOptions, openloop.build, 0, [],
    ),
    "pcfsmc": ControllerSpec(
        "pcfsmc", 2, "baseline [35], reconstructed: predictor-based constrained fixed-time SMC",
        pcfsmc.PCFSMCOptions, pcfsmc.build, pcfsmc.WORK.size, pcfsmc.RECORDED,
    ),
    "drfc": ControllerSpec(
        "drfc", 3, "baseline [34], reconstructed: distributed first-order SMC, boundary layer",
        drfc.DRFCOptions, drfc.build, drfc.WORK.size, drfc.RECORDED,
    ),
    "pid": ControllerSpec(
        "pid", 4, "classical cascaded PID (PX4-style), on the consensus error",
        pid.PIDOptions, pid.build, pid.WORK.size, pid.RECORDED,
    ),
}


def get_controller(name: str) -> ControllerSpec:
    """The registered controller ``name``; a clear error listing the known names otherwise."""
    try:
        return REGISTRY[name]
    except KeyError:
        known = ", ".join(sorted(REGISTRY))
        raise ValueError(f"unknown controller {name!r} (known: {known})") from None


@jit
def controller_step(cid, t, x, leader, ptr, idx, w, pin, offsets, nominal, params, state,
                    period, u_out, att_out, work):
    """Compiled dispatch to the step function of controller ``cid``."""
    if cid == 0:
        abrinftsmc.step(t, x, leader, ptr, idx, w, pin, offsets, nominal, params, state,
                        period, u_out, att_out, work)
    elif cid == 1:
        openloop.step(t, x, leader, ptr, idx, w, pin, offsets, nominal, params, state,
                      period, u_out, att_out, work)
    elif cid == 2:
        pcfsmc.step(t, x, leader, ptr, idx, w, pin, offsets, nominal, params, state,
                    period, u_out, att_out, work)
    elif cid == 3:
        drfc.step(t, x, leader, ptr, idx, w, pin, offsets, nominal, params, state,
                  period, u_out, att_out, work)
    elif cid == 4:
        pid.step(t, x, leader, ptr, idx, w, pin, offsets, nominal, params, state,
                 period, u_out, att_out, work)
