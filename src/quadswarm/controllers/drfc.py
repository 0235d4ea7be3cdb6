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
from pydantic import BaseModel, ConfigDict, Field

from .._jit import jit
from ..smc import saturation
from .common import (
    ACCEL_SOURCES,
    NOM_G,
    NOM_JX,
    NOM_JY,
    NOM_JZ,
    NOM_MASS,
    Layout,
    command_filter_matrices,
    command_filter_step,
    formation_errors,
    neighbour_accelerations,
    thrust_and_attitude,
)
from .pcfsmc import (
    NeighbourAcceleration,
    NonNegGain3,
    PosGain3,
    cap_thrust,
    clip,
    filtered_reference,
    nominal_coupling,
    optional,
)


class DRFCOptions(BaseModel):
    """Gains and choices of the DRFC reconstruction (defaults: ``tools/tune_baselines.py``)."""

    model_config = ConfigDict(extra="forbid")

    c: PosGain3 = Field(2.0, description="surface slope c [1/s], per axis")
    k: NonNegGain3 = Field(0.5, description="proportional reaching gain k [1/s]")
    switching_gain: NonNegGain3 = Field(4.0, description="switching gain K [m/s²]")
    boundary_layer: NonNegGain3 = Field(1.0, description="boundary layer Φ [m/s]; 0 = sign")
    c_eta: PosGain3 = Field((20.0, 20.0, 5.0), description="attitude surface slope [1/s]")
    k_eta: NonNegGain3 = Field((20.0, 20.0, 5.0), description="attitude proportional gain")
    switching_gain_eta: NonNegGain3 = Field((5.0, 5.0, 1.0), description="[rad/s²]")
    boundary_layer_eta: NonNegGain3 = Field((0.5, 0.5, 0.5), description="[rad/s]")
    tilt_max_deg: float | None = Field(None, gt=0, lt=90, description="tilt guard [deg]; "
                                       "null = none (as the paper's own controller)")
    thrust_max_N: float | None = Field(None, gt=0, description="thrust cap [N]; null = none")
    torque_max_Nm: float | None = Field(None, gt=0, description="torque cap [N m]")
    vertical_accel_floor_mps2: float | None = Field(1.0, description="floor on f_z + g [m/s²]")
    attitude_filter_omega_rad_s: float = Field(100.0, gt=0)
    attitude_filter_zeta: float = Field(1.0, gt=0)
    neighbour_acceleration: NeighbourAcceleration = Field(
        "solve", description="ν̇_j: neighbours' commanded f (solved), previous step's, or zero")
    yaw_reference_rad: float = 0.0
    solve_max_sweeps: int = Field(200, ge=1)
    solve_tolerance: float = Field(1e-12, gt=0)


PARAMS = Layout(
    ("c", 3), ("k", 3), ("K", 3), ("phi", 3), ("c_eta", 3), ("k_eta", 3), ("K_eta", 3),
    ("phi_eta", 3), ("filter", 6), ("omega_n", 1), ("zeta", 1), ("accel_mode", 1),
    ("vfloor", 1), ("tilt_max", 1), ("thrust_max", 1), ("torque_max", 1), ("psi_d", 1),
    ("sweeps", 1), ("tol", 1),
)
STATE = Layout(("filter_pos", 3), ("filter_vel", 3), ("f", 3), ("s", 3), ("s_eta", 3))
RECORDED = [(f"s_{a}", STATE.offset["s"] + k) for k, a in enumerate("xyz")] + [
    (f"s_{a}", STATE.offset["s_eta"] + k) for k, a in enumerate(("phi", "theta", "psi"))]
"""Recorded controller states: the outer and inner sliding variables s (no integrators)."""
WORK = Layout(("own", 3), ("deg", 1), ("e1", 3), ("de1", 3), ("nu_ref", 3))

_p, _s, _w = PARAMS.offset, STATE.offset, WORK.offset
C, K, KS, PHI, CE, KE, KSE, PHIE = (_p[k] for k in ("c", "k", "K", "phi", "c_eta", "k_eta",
                                                      "K_eta", "phi_eta"))
FILT, WN, ZETA, ACCEL, VFLOOR, TILT, TMAX, QMAX, PSI_D, SWEEPS, TOL = (
    _p[k] for k in ("filter", "omega_n", "zeta", "accel_mode", "vfloor", "tilt_max",
                    "thrust_max", "torque_max", "psi_d", "sweeps", "tol"))
S_FP, S_FV, S_F, S_S, S_SE = (_s[k] for k in ("filter_pos", "filter_vel", "f", "s", "s_eta"))
W_OWN, W_DEG, W_E1, W_DE1, W_NU = (_w[k] for k in ("own", "deg", "e1", "de1", "nu_ref"))


def build(options: DRFCOptions, x0: np.ndarray, period_s: float):
    """Packed parameter vector and initial controller state (N, STATE.size) for a run."""
    o = options
    values = dict(
        c=o.c, k=o.k, K=o.switching_gain, phi=o.boundary_layer, c_eta=o.c_eta, k_eta=o.k_eta,
        K_eta=o.switching_gain_eta, phi_eta=o.boundary_layer_eta,
        filter=command_filter_matrices(o.attitude_filter_omega_rad_s, o.attitude_filter_zeta,
                                       period_s).ravel(),
        omega_n=o.attitude_filter_omega_rad_s, zeta=o.attitude_filter_zeta,
        accel_mode=ACCEL_SOURCES[o.neighbour_acceleration],
        vfloor=optional(o.vertical_accel_floor_mps2),
        tilt_max=optional(o.tilt_max_deg, np.pi / 180.0), thrust_max=optional(o.thrust_max_N),
        torque_max=optional(o.torque_max_Nm), psi_d=o.yaw_reference_rad,
        sweeps=o.solve_max_sweeps, tol=o.solve_tolerance,
    )
    params = PARAMS.pack(values)
    state = np.zeros((x0.shape[0], STATE.size))
    state[:, S_FP : S_FP + 3] = x0[:, 6:9]
    state[:, S_FV : S_FV + 3] = x0[:, 9:12]
    return params, state


@jit
def step(t, x, leader, ptr, idx, w, pin, offsets, nominal, p, cs, period, u_out, att_out, work):
    """One control instant for all agents: fills ``u_out`` (N, 4), ``att_out`` (N, 3) (the
    eq 33 η_d) and advances the controller state ``cs`` by ``period`` seconds."""
    n = x.shape[0]
    own = work[:, W_OWN : W_OWN + 3]
    deg = work[:, W_DEG]
    for i in range(n):
        e1, de1, nu_ref = (work[i, W_E1 : W_E1 + 3], work[i, W_DE1 : W_DE1 + 3],
                           work[i, W_NU : W_NU + 3])
        d = formation_errors(i, x, leader, ptr, idx, w, pin, offsets, e1, de1, nu_ref)
        deg[i] = d
        for a in range(3):
            c = p[C + a]
            s = de1[a] + c * e1[a]
            cs[i, S_S + a] = s
            own[i, a] = (pin[i] * leader[2, a] - c * de1[a] - p[K + a] * s
                         - p[KS + a] * saturation(s, p[PHI + a])) / d
    f = cs[:, S_F : S_F + 3]
    neighbour_accelerations(own, ptr, idx, w, deg, int(p[ACCEL]), f, int(p[SWEEPS]), p[TOL])
    filt = p[FILT : FILT + 6].reshape((2, 3))
    for i in range(n):
        m, g = nominal[i, NOM_MASS], nominal[i, NOM_G]
        jx, jy, jz = nominal[i, NOM_JX], nominal[i, NOM_JY], nominal[i, NOM_JZ]
        uz = thrust_and_attitude(f[i], m, g, p[PSI_D], True, p[VFLOOR], p[TILT], att_out[i])
        u_out[i, 0], _ = cap_thrust(uz, f[i], g, p[TMAX], m)
        for a in range(3):
            ref, dref, ddref = filtered_reference(p[WN], p[ZETA], cs[i, S_FP + a],
                                                  cs[i, S_FV + a], att_out[i, a])
            e1e, e2e = x[i, 6 + a] - ref, x[i, 9 + a] - dref
            ce = p[CE + a]
            s = e2e + ce * e1e
            cs[i, S_SE + a] = s
            inertia = jx if a == 0 else (jy if a == 1 else jz)
            ctrl = (ddref - nominal_coupling(x[i], jx, jy, jz, a) - ce * e2e - p[KE + a] * s
                    - p[KSE + a] * saturation(s, p[PHIE + a]))
            u_out[i, 1 + a] = clip(inertia * ctrl, p[QMAX])
            fp, fv = command_filter_step(filt, cs[i, S_FP + a], cs[i, S_FV + a], att_out[i, a])
            cs[i, S_FP + a], cs[i, S_FV + a] = fp, fv
