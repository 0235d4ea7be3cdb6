"""DRFC baseline: distributed robust formation control with a first-order sliding surface.

**Reconstructed from the paper's description; the original text was not available.** The
paper compares against ref [34], "a distributed robust formation control strategy based on
sliding mode control theory ... for a group of heterogeneous quadcopters characterized by
different physical parameters"; [34] could not be identified (paper-notes §9). The law below
is the textbook distributed sliding-mode design that description fits; ``docs/baselines.md``
gives the reasoning.

Outer loop, per agent i and axis, on the consensus error of eq 18 (e1, e2 = ė1,
d_i = Σ_j a_ij + b_i):

- first-order surface s = e2 + c e1;
- control f_i = [b_i ν̇_0 + Σ_j a_ij ν̇_j − c e2 − k s − K sat(s / Φ)] / d_i (equivalent
  control plus a proportional and a boundary-layer switching term,
  :func:`~quadswarm.smc.saturation`);
- thrust and desired attitude from f by eq 33, each agent with its own nominal mass
  (heterogeneous agents: the ``nominal`` row of agent i).

Inner loop, per angle: s_η = ė1η + c_η e1η, e1η = η − η_d (η_d through the shared command
filter),
u_η = J [η̈_d − f_η − c_η ė1η − k_η s_η − K_η sat(s_η / Φ_η)] with the agent's nominal J and
coupling f_η (eq 16).

No integral and no adaptation: inside the boundary layer the loop is linear with gain
k + K/Φ, so a constant model error (e.g. a heavier vehicle) leaves s ≠ 0, hence a steady error.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from .._jit import jit
from ..smc import saturation
from .common import (
    ANGLES,
    COMMON_PARAMS,
    COMMON_STATE,
    COMMON_WORK,
    W_DE1,
    W_DEG,
    W_E1,
    W_OWN,
    XYZ,
    CommonOptions,
    Layout,
    NonNegGain3,
    PosGain3,
    advance_filter,
    agent_coupling,
    attitude_reference,
    common_values,
    consensus_pass,
    pack_run,
    solve_pass,
    thrust_command,
    torque_command,
)


class DRFCOptions(CommonOptions):
    """Gains and choices of the DRFC reconstruction (defaults: ``tools/tune_baselines.py``);
    the limits (no tilt guard, thrust or torque cap by default) as in CommonOptions."""

    c: PosGain3 = Field(2.0, description="surface slope c [1/s], per axis")
    k: NonNegGain3 = Field(0.5, description="proportional reaching gain k [1/s]")
    switching_gain: NonNegGain3 = Field(4.0, description="switching gain K [m/s²]")
    boundary_layer: NonNegGain3 = Field(1.0, description="boundary layer Φ [m/s]; 0 = sign")
    c_eta: PosGain3 = Field((20.0, 20.0, 5.0), description="attitude surface slope [1/s]")
    k_eta: NonNegGain3 = Field((20.0, 20.0, 5.0), description="attitude proportional gain")
    switching_gain_eta: NonNegGain3 = Field((5.0, 5.0, 1.0), description="[rad/s²]")
    boundary_layer_eta: NonNegGain3 = Field((0.5, 0.5, 0.5), description="[rad/s]")


PARAMS = Layout(
    *COMMON_PARAMS,
    ("c", 3), ("k", 3), ("K", 3), ("phi", 3), ("c_eta", 3), ("k_eta", 3), ("K_eta", 3),
    ("phi_eta", 3),
)
STATE = Layout(*COMMON_STATE, ("s", 3), ("s_eta", 3))
RECORDED = STATE.recorded(("s", "s", XYZ), ("s_eta", "s", ANGLES))
"""Recorded controller states: the outer and inner sliding variables s (no integrators)."""
WORK = Layout(*COMMON_WORK)

_p, _s = PARAMS.offset, STATE.offset
C, K, KS, PHI, CE, KE, KSE, PHIE = (_p[k] for k in ("c", "k", "K", "phi", "c_eta", "k_eta",
                                                      "K_eta", "phi_eta"))
S_S, S_SE = _s["s"], _s["s_eta"]


def build(options: DRFCOptions, x0: np.ndarray, period_s: float):
    """Packed parameter vector and initial controller state (N, STATE.size) for a run."""
    o = options
    values = dict(
        c=o.c, k=o.k, K=o.switching_gain, phi=o.boundary_layer, c_eta=o.c_eta, k_eta=o.k_eta,
        K_eta=o.switching_gain_eta, phi_eta=o.boundary_layer_eta, **common_values(o, period_s),
    )
    return pack_run(PARAMS, STATE, values, x0)


@jit
def step(t, x, leader, ptr, idx, w, pin, offsets, nominal, p, cs, period, u_out, att_out, work):
    """One control instant for all agents: fills ``u_out`` (N, 4), ``att_out`` (N, 3) (the
    eq 33 η_d) and advances the controller state ``cs`` by ``period`` seconds."""
    n = x.shape[0]
    consensus_pass(x, leader, ptr, idx, w, pin, offsets, work)
    for i in range(n):
        d = work[i, W_DEG]
        for a in range(3):
            c, de1 = p[C + a], work[i, W_DE1 + a]
            s = de1 + c * work[i, W_E1 + a]
            cs[i, S_S + a] = s
            work[i, W_OWN + a] = (pin[i] * leader[2, a] - c * de1 - p[K + a] * s
                                  - p[KS + a] * saturation(s, p[PHI + a])) / d
    f = solve_pass(ptr, idx, w, p, cs, work)
    for i in range(n):
        thrust_command(i, f, nominal, p, True, u_out, att_out)
        for a in range(3):
            ref, dref, ddref = attitude_reference(i, a, p, cs, att_out)
            e1e, e2e = x[i, 6 + a] - ref, x[i, 9 + a] - dref
            ce = p[CE + a]
            s = e2e + ce * e1e
            cs[i, S_SE + a] = s
            ctrl = (ddref - agent_coupling(i, a, x, nominal) - ce * e2e - p[KE + a] * s
                    - p[KSE + a] * saturation(s, p[PHIE + a]))
            torque_command(i, a, ctrl, nominal, p, u_out)
            advance_filter(i, a, p, cs, att_out)
