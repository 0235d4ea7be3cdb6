"""Open-loop controller: constant commanded inputs (hover trim, free fall, integrator tests).

Not a formation controller: it ignores the graph and the leader. With ``hover_trim`` each
agent commands u_z = m g with its nominal mass and zero torques.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from .._jit import jit_borrowing
from .base import Controller, ControllerOptions


class OpenLoopOptions(ControllerOptions):
    """Constant inputs ``[u_z (N), u_φ, u_θ, u_ψ (N m)]``, or the hover trim."""

    inputs: tuple[float, float, float, float] = Field((0.0, 0.0, 0.0, 0.0))
    hover_trim: bool = Field(False, description="u_z = m g (nominal) instead of inputs[0]")


def build(options: OpenLoopOptions, x0: np.ndarray, period_s: float):
    """Params ``inputs`` and ``hover_trim``; no state."""
    return {"inputs": options.inputs, "hover_trim": options.hover_trim}, {}


@jit_borrowing
def step(t, period, sensed, leader, network, nominal, p, cs, work, cmd):
    """Constant inputs for every agent."""
    for i in range(sensed.shape[0]):
        for c in range(4):
            cmd.u[i, c] = p.inputs[c]
        if p.hover_trim:
            cmd.u[i, 0] = nominal[i].mass_kg * nominal[i].gravity_mps2
        for a in range(3):
            cmd.att[i, a] = 0.0
            cmd.accel[i, a] = 0.0


CONTROLLER = Controller(
    name="open-loop",
    summary="constant inputs or hover trim, no feedback (tests and trim checks)",
    options=OpenLoopOptions, params=(("inputs", 4), ("hover_trim", bool)), state=(), work=(),
    build=build, step=step, distributed=True,
)
