"""Open-loop controller: constant commanded inputs (hover trim, free fall, integrator tests).

Not a formation controller: it ignores the graph and the leader. With ``hover_trim`` each
agent commands u_z = m g with its nominal mass and zero torques.
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from .._jit import jit
from .common import NOM_G, NOM_MASS


class OpenLoopOptions(BaseModel):
    """Constant inputs ``[u_z (N), u_φ, u_θ, u_ψ (N m)]``, or the hover trim."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    inputs: tuple[float, float, float, float] = Field((0.0, 0.0, 0.0, 0.0))
    hover_trim: bool = Field(False, description="u_z = m g (nominal) instead of inputs[0]")


def build(options: OpenLoopOptions, x0: np.ndarray, period_s: float):
    """Parameters ``[u_z, u_φ, u_θ, u_ψ, hover_trim]``; no state."""
    params = np.array([*options.inputs, 1.0 if options.hover_trim else 0.0])
    return params, np.zeros((x0.shape[0], 0))


@jit
def step(t, x, leader, ptr, idx, w, pin, offsets, nominal, p, cs, period, u_out, att_out, work):
    """Constant inputs for every agent."""
    for i in range(x.shape[0]):
        for c in range(4):
            u_out[i, c] = p[c]
        if p[4] > 0.5:
            u_out[i, 0] = nominal[i, NOM_MASS] * nominal[i, NOM_G]
        for a in range(3):
            att_out[i, a] = 0.0
