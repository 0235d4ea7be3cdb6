"""PID baseline: classical cascaded PID formation control (PX4-style multicopter cascade).

Not a method of the paper: the reference design most users know, added beside the two
reconstructed baselines. Cascade, per agent i and axis (position → velocity/acceleration →
attitude → rate), on the same distributed information as the other controllers (the
consensus error of eq 18 and the neighbours' velocities and accelerations):

- position P: velocity set-point ν_sp = (Σ_j a_ij ν_j + b_i ν_0 − K_p,ξ e1) / d_i
  (for a single pinned agent: ν_0 − K_p,ξ (ξ_i − ξ_0 − δ_i0));
- velocity PID: e_v = ν_sp − ν_i,
  f_i = [b_i ν̇_0 + Σ_j a_ij ν̇_j] / d_i + K_p,v e_v + K_i,v ∫ e_v + K_d,v ė_v,
  ė_v by a filtered difference; the integral is frozen while thrust or tilt saturate
  (conditional-integration anti-windup, as PX4) and clamped;
- thrust and desired attitude from f by eq 33 with the tilt guard and a thrust cap
  (:func:`~quadswarm.controllers.pcfsmc.cap_thrust`), nominal mass, no model inversion beyond
  hover (u_z = m_nom |f + g e_z|);
- attitude P: η̇_sp = K_att (η_d − η) + η̇_d (η_d through the shared command filter);
- rate PID: u_η = J_nom [K_p,r (η̇_sp − η̇) + K_i,r ∫(η̇_sp − η̇) − K_d,r η̈_filt]
  (derivative on the measurement), no cancellation of the coupling terms.

The velocity integrator is what removes the steady altitude error of a heavier vehicle.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from .._jit import jit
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
    cap_thrust,
    clip,
    filtered_reference,
    optional,
)


class PIDOptions(BaseModel):
    """Gains of the cascaded PID (defaults: ``tools/tune_baselines.py``)."""

    model_config = ConfigDict(extra="forbid")

    kp_pos: NonNegGain3 = Field((1.425, 1.425, 1.5), description="position P gain [1/s], per axis")
    kp_vel: NonNegGain3 = Field((5.4, 5.4, 12.0), description="velocity P gain [1/s]")
    ki_vel: NonNegGain3 = Field((0.6, 0.6, 3.0), description="velocity I gain [1/s²]")
    kd_vel: NonNegGain3 = Field((0.6, 0.6, 0.0), description="velocity D gain [–]")
    integral_limit_mps2: NonNegGain3 = Field(5.0, description="|K_i,v ∫e_v| limit [m/s²]")
    kp_att: NonNegGain3 = Field((8.0, 8.0, 3.0), description="attitude P gain [1/s]")
    kp_rate: NonNegGain3 = Field((30.0, 30.0, 10.0), description="rate P gain [1/s]")
    ki_rate: NonNegGain3 = Field((10.0, 10.0, 2.0), description="rate I gain [1/s²]")
    kd_rate: NonNegGain3 = Field((0.02, 0.02, 0.0), description="rate D gain [–]")
    rate_integral_limit: NonNegGain3 = Field(20.0, description="|K_i,r ∫e_r| limit [rad/s²]")
    derivative_filter_s: float = Field(0.02, ge=0, description="time constant of the D-term "
                                       "low-pass filters [s]")
    rate_feedforward: bool = Field(True, description="add η̇_d to the rate set-point")
    thrust_max_N: float | None = Field(36.0, gt=0, description="thrust cap [N]; null = none")
    tilt_max_deg: float | None = Field(45.0, gt=0, lt=90, description="tilt limit [deg]")
    torque_max_Nm: float | None = Field(None, gt=0, description="torque cap [N m]")
    vertical_accel_floor_mps2: float | None = Field(1.0, description="floor on f_z + g [m/s²]")
    attitude_filter_omega_rad_s: float = Field(100.0, gt=0)
    attitude_filter_zeta: float = Field(1.0, gt=0)
    neighbour_acceleration: NeighbourAcceleration = Field(
        "solve", description="ν̇_j: neighbours' commanded f (solved, as ABRINFTSMC), "
        "previous step's (capped) f_j, or zero")
    yaw_reference_rad: float = 0.0
    solve_max_sweeps: int = Field(200, ge=1)
    solve_tolerance: float = Field(1e-12, gt=0)


PARAMS = Layout(
    ("kp_pos", 3), ("kp_vel", 3), ("ki_vel", 3), ("kd_vel", 3), ("ilim", 3), ("kp_att", 3),
    ("kp_rate", 3), ("ki_rate", 3), ("kd_rate", 3), ("ilim_rate", 3), ("dfilt", 1),
    ("ff", 1), ("filter", 6), ("omega_n", 1), ("zeta", 1), ("accel_mode", 1), ("vfloor", 1),
    ("tilt_max", 1), ("thrust_max", 1), ("torque_max", 1), ("psi_d", 1), ("sweeps", 1),
    ("tol", 1),
)
STATE = Layout(
    ("i_vel", 3), ("ev_prev", 3), ("dev", 3),  # velocity loop: integral, D-term filter
    ("i_rate", 3), ("rate_prev", 3), ("drate", 3),  # rate loop: integral, D-term filter
    ("filter_pos", 3), ("filter_vel", 3), ("f", 3), ("started", 1),
)
RECORDED = [(f"i_vel_{a}", STATE.offset["i_vel"] + k) for k, a in enumerate("xyz")] + [
    (f"i_rate_{a}", STATE.offset["i_rate"] + k) for k, a in enumerate(("phi", "theta", "psi"))]
"""Recorded controller states: the velocity and rate integrators ∫e_v [m], ∫e_r [rad]."""
WORK = Layout(("own", 3), ("deg", 1), ("e1", 3), ("de1", 3), ("nu_ref", 3), ("ev", 3))

_p, _s, _w = PARAMS.offset, STATE.offset, WORK.offset
KPP, KPV, KIV, KDV, ILIM, KPA, KPR, KIR, KDR, ILIMR, DFILT, FF = (
    _p[k] for k in ("kp_pos", "kp_vel", "ki_vel", "kd_vel", "ilim", "kp_att", "kp_rate",
                    "ki_rate", "kd_rate", "ilim_rate", "dfilt", "ff"))
FILT, WN, ZETA, ACCEL, VFLOOR, TILT, TMAX, QMAX, PSI_D, SWEEPS, TOL = (
    _p[k] for k in ("filter", "omega_n", "zeta", "accel_mode", "vfloor", "tilt_max",
                    "thrust_max", "torque_max", "psi_d", "sweeps", "tol"))
S_IV, S_EVP, S_DEV, S_IR, S_RP, S_DR, S_FP, S_FV, S_F, S_ON = (
    _s[k] for k in ("i_vel", "ev_prev", "dev", "i_rate", "rate_prev", "drate", "filter_pos",
                    "filter_vel", "f", "started"))
W_OWN, W_DEG, W_E1, W_DE1, W_NU, W_EV = (_w[k] for k in ("own", "deg", "e1", "de1", "nu_ref",
                                                          "ev"))


def build(options: PIDOptions, x0: np.ndarray, period_s: float):
    """Packed parameter vector and initial controller state (N, STATE.size) for a run."""
    o = options
    values = o.model_dump()
    values.update(
        ilim=o.integral_limit_mps2, ilim_rate=o.rate_integral_limit,
        dfilt=o.derivative_filter_s, ff=1.0 if o.rate_feedforward else 0.0,
        filter=command_filter_matrices(o.attitude_filter_omega_rad_s, o.attitude_filter_zeta,
                                       period_s).ravel(),
        omega_n=o.attitude_filter_omega_rad_s, zeta=o.attitude_filter_zeta,
        accel_mode=ACCEL_SOURCES[o.neighbour_acceleration],
        vfloor=optional(o.vertical_accel_floor_mps2),
        tilt_max=optional(o.tilt_max_deg, math.pi / 180.0), thrust_max=optional(o.thrust_max_N),
        torque_max=optional(o.torque_max_Nm), psi_d=o.yaw_reference_rad,
        sweeps=o.solve_max_sweeps, tol=o.solve_tolerance,
    )
    params = PARAMS.pack(values)
    state = np.zeros((x0.shape[0], STATE.size))
    state[:, S_FP : S_FP + 3] = x0[:, 6:9]
    state[:, S_FV : S_FV + 3] = x0[:, 9:12]
    return params, state


@jit
def integrate_clamped(value, rate, period, gain, limit):
    """value + period·rate, with |gain·value| ≤ limit (gain 0: the integral is held at 0)."""
    if gain <= 0.0:
        return 0.0
    bound = limit / gain
    return max(-bound, min(bound, value + period * rate))


@jit
def step(t, x, leader, ptr, idx, w, pin, offsets, nominal, p, cs, period, u_out, att_out, work):
    """One control instant for all agents: fills ``u_out`` (N, 4), ``att_out`` (N, 3) (the
    eq 33 η_d) and advances the controller state ``cs`` by ``period`` seconds."""
    n = x.shape[0]
    own = work[:, W_OWN : W_OWN + 3]
    deg = work[:, W_DEG]
    lp = period / (p[DFILT] + period)  # D-term low-pass factor
    for i in range(n):
        e1, de1, nu_ref = (work[i, W_E1 : W_E1 + 3], work[i, W_DE1 : W_DE1 + 3],
                           work[i, W_NU : W_NU + 3])
        d = formation_errors(i, x, leader, ptr, idx, w, pin, offsets, e1, de1, nu_ref)
        deg[i] = d
        started = cs[i, S_ON] > 0.5
        for a in range(3):
            ev = (nu_ref[a] - p[KPP + a] * e1[a]) / d - x[i, 3 + a]
            work[i, W_EV + a] = ev
            if started:
                cs[i, S_DEV + a] += lp * ((ev - cs[i, S_EVP + a]) / period - cs[i, S_DEV + a])
            cs[i, S_EVP + a] = ev
            own[i, a] = (pin[i] * leader[2, a] / d + p[KPV + a] * ev
                         + p[KIV + a] * cs[i, S_IV + a] + p[KDV + a] * cs[i, S_DEV + a])
    f = cs[:, S_F : S_F + 3]
    neighbour_accelerations(own, ptr, idx, w, deg, int(p[ACCEL]), f, int(p[SWEEPS]), p[TOL])
    filt = p[FILT : FILT + 6].reshape((2, 3))
    for i in range(n):
        m, g = nominal[i, NOM_MASS], nominal[i, NOM_G]
        jx, jy, jz = nominal[i, NOM_JX], nominal[i, NOM_JY], nominal[i, NOM_JZ]
        fzg = f[i, 2] + g
        tilted = (not math.isnan(p[TILT])
                  and math.hypot(f[i, 0], f[i, 1]) > abs(fzg) * math.tan(p[TILT]))
        floored = not math.isnan(p[VFLOOR]) and fzg < p[VFLOOR]
        uz = thrust_and_attitude(f[i], m, g, p[PSI_D], True, p[VFLOOR], p[TILT], att_out[i])
        u_out[i, 0], capped = cap_thrust(uz, f[i], g, p[TMAX], m)
        if not (tilted or floored or capped):  # conditional integration (anti-windup)
            for a in range(3):
                cs[i, S_IV + a] = integrate_clamped(cs[i, S_IV + a], work[i, W_EV + a], period,
                                                    p[KIV + a], p[ILIM + a])
        started = cs[i, S_ON] > 0.5
        for a in range(3):
            ref, dref, _ = filtered_reference(p[WN], p[ZETA], cs[i, S_FP + a], cs[i, S_FV + a],
                                              att_out[i, a])
            rate = x[i, 9 + a]
            if started:
                cs[i, S_DR + a] += lp * ((rate - cs[i, S_RP + a]) / period - cs[i, S_DR + a])
            cs[i, S_RP + a] = rate
            er = p[KPA + a] * (ref - x[i, 6 + a]) + p[FF] * dref - rate
            inertia = jx if a == 0 else (jy if a == 1 else jz)
            raw = inertia * (p[KPR + a] * er + p[KIR + a] * cs[i, S_IR + a]
                             - p[KDR + a] * cs[i, S_DR + a])
            u_out[i, 1 + a] = clip(raw, p[QMAX])
            if u_out[i, 1 + a] == raw:
                cs[i, S_IR + a] = integrate_clamped(cs[i, S_IR + a], er, period, p[KIR + a],
                                                    p[ILIMR + a])
            fp, fv = command_filter_step(filt, cs[i, S_FP + a], cs[i, S_FV + a], att_out[i, a])
            cs[i, S_FP + a], cs[i, S_FV + a] = fp, fv
        cs[i, S_ON] = 1.0
