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

from .._jit import jit_borrowing
from ..smc import saturation
from ..vehicle import ATT, RATE
from .base import Controller
from .common import (
    ANGLES,
    COMMON_PARAMS,
    COMMON_RECORDED,
    COMMON_STATE,
    COMMON_WORK,
    XYZ,
    CommonOptions,
    NonNegGain3,
    PosGain3,
    advance_filter,
    agent_coupling,
    attitude_reference,
    common_values,
    distributed,
    filter_at,
    formation_pass,
    neighbour_accelerations,
    record_entries,
    thrust_commands,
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


PARAMS = (
    *COMMON_PARAMS,
    ("c", 3), ("k", 3), ("K", 3), ("phi", 3), ("c_eta", 3), ("k_eta", 3), ("K_eta", 3),
    ("phi_eta", 3),
)
STATE = (*COMMON_STATE, ("s", 3), ("s_eta", 3))
RECORDED = record_entries(("s", "s", XYZ), ("s_eta", "s", ANGLES)) + COMMON_RECORDED
"""Recorded controller states: the outer and inner sliding variables s (no integrators)."""
WORK = COMMON_WORK


def build(options: DRFCOptions, x0: np.ndarray, period_s: float):
    """Params values and initial state values of a run (η_d filter at the measured attitude)."""
    o = options
    params = dict(
        c=o.c, k=o.k, K=o.switching_gain, phi=o.boundary_layer, c_eta=o.c_eta, k_eta=o.k_eta,
        K_eta=o.switching_gain_eta, phi_eta=o.boundary_layer_eta, **common_values(o, period_s),
    )
    return params, filter_at(x0)


@jit_borrowing
def step(t, period, sensed, leader, network, nominal, p, cs, work, cmd):
    """One control instant for all agents: fills ``cmd`` (u, the eq 33 η_d, the broadcast f)
    and advances the controller state ``cs`` by ``period`` seconds."""
    x = sensed
    formation_pass(period, x, leader, network, p, cs, work, cmd)
    for i in range(x.shape[0]):
        wi = work[i]
        d = wi.deg
        for a in range(3):
            c, de1 = p.c[a], wi.de1[a]
            s = de1 + c * wi.e1[a]
            cs[i].s[a] = s
            wi.own[a] = (wi.lead_acc[a] - c * de1 - p.k[a] * s
                         - p.K[a] * saturation(s, p.phi[a])) / d
    neighbour_accelerations(network, p, cs, work)
    thrust_commands(nominal, p, True, cs, work, cmd)
    for i in range(x.shape[0]):
        for a in range(3):
            ref, dref, ddref = attitude_reference(i, a, p, cs, cmd.att)
            e1e, e2e = x[i, ATT + a] - ref, x[i, RATE + a] - dref
            ce = p.c_eta[a]
            s = e2e + ce * e1e
            cs[i].s_eta[a] = s
            ctrl = (ddref - agent_coupling(i, a, x, nominal) - ce * e2e - p.k_eta[a] * s
                    - p.K_eta[a] * saturation(s, p.phi_eta[a]))
            torque_command(i, a, ctrl, nominal, p, cmd)
            advance_filter(i, a, p, cs, cmd.att)


CONTROLLER = Controller(
    name="drfc",
    summary="baseline [34], reconstructed: distributed first-order SMC, boundary layer",
    options=DRFCOptions, params=PARAMS, state=STATE, work=WORK, build=build, step=step,
    recorded=RECORDED, distributed=distributed,
)
