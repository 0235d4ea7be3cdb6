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
  (:func:`~quadswarm.controllers.common.thrust_command`), nominal mass, no model inversion beyond
  hover (u_z = m_nom |f + g e_z|);
- attitude P: η̇_sp = K_att (η_d − η) + η̇_d (η_d through the shared command filter);
- rate PID: u_η = J_nom [K_p,r (η̇_sp − η̇) + K_i,r ∫(η̇_sp − η̇) − K_d,r η̈_filt]
  (derivative on the measurement), no cancellation of the coupling terms.

The velocity integrator is what removes the steady altitude error of a heavier vehicle.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from .._jit import jit_borrowing
from ..vehicle import ATT, RATE, VEL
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
    Pos,
    TiltDeg,
    advance_filter,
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


class PIDOptions(CommonOptions):
    """Gains of the cascaded PID (defaults: ``tools/tune_baselines.py``)."""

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
    thrust_max_N: Pos | None = Field(36.0, description="thrust cap [N]; null = none")
    tilt_max_deg: TiltDeg | None = Field(45.0, description="tilt limit [deg]")


PARAMS = (
    *COMMON_PARAMS,
    ("kp_pos", 3), ("kp_vel", 3), ("ki_vel", 3), ("kd_vel", 3), ("ilim", 3), ("kp_att", 3),
    ("kp_rate", 3), ("ki_rate", 3), ("kd_rate", 3), ("ilim_rate", 3), ("dfilt", float),
    ("ff", bool),
)
STATE = (
    *COMMON_STATE,
    ("i_vel", 3), ("ev_prev", 3), ("dev", 3),  # velocity loop: integral, D-term filter
    ("i_rate", 3), ("rate_prev", 3), ("drate", 3),  # rate loop: integral, D-term filter
    ("started", float),  # 1 after the first control instant (the D terms need a previous value)
)
RECORDED = record_entries(("i_vel", "i_vel", XYZ), ("i_rate", "i_rate", ANGLES)) + COMMON_RECORDED
"""Recorded controller states: the velocity and rate integrators ∫e_v [m], ∫e_r [rad]."""
WORK = (*COMMON_WORK, ("ev", 3))


def build(options: PIDOptions, x0: np.ndarray, period_s: float):
    """Params values and initial state values of a run (η_d filter at the measured attitude)."""
    o = options
    fields = {name for name, _ in PARAMS}
    params = {k: v for k, v in o.model_dump().items() if k in fields}
    params.update(common_values(o, period_s), ilim=o.integral_limit_mps2,
                  ilim_rate=o.rate_integral_limit, dfilt=o.derivative_filter_s,
                  ff=o.rate_feedforward)
    return params, filter_at(x0)


@jit_borrowing
def integrate_clamped(value, rate, period, gain, limit):
    """value + period·rate, with |gain·value| ≤ limit (gain 0: the integral is held at 0)."""
    if gain <= 0.0:
        return 0.0
    bound = limit / gain
    return max(-bound, min(bound, value + period * rate))


@jit_borrowing
def step(t, period, sensed, leader, network, nominal, p, cs, work, cmd):
    """One control instant for all agents: fills ``cmd`` (u, the eq 33 η_d, the broadcast f)
    and advances the controller state ``cs`` by ``period`` seconds."""
    x = sensed
    lp = period / (p.dfilt + period)  # D-term low-pass factor
    formation_pass(period, x, leader, network, p, cs, work, cmd)
    for i in range(x.shape[0]):
        c, wi = cs[i], work[i]
        d = wi.deg
        started = c.started > 0.5
        for a in range(3):
            ev = (wi.nu_ref[a] - p.kp_pos[a] * wi.e1[a]) / d - x[i, VEL + a]
            wi.ev[a] = ev
            if started:
                c.dev[a] += lp * ((ev - c.ev_prev[a]) / period - c.dev[a])
            c.ev_prev[a] = ev
            wi.own[a] = (wi.lead_acc[a] / d + p.kp_vel[a] * ev
                         + p.ki_vel[a] * c.i_vel[a] + p.kd_vel[a] * c.dev[a])
    neighbour_accelerations(network, p, cs, work)
    thrust_commands(nominal, p, True, cs, work, cmd)
    for i in range(x.shape[0]):
        c, wi = cs[i], work[i]
        if wi.limited == 0.0:
            for a in range(3):  # conditional integration (anti-windup)
                c.i_vel[a] = integrate_clamped(c.i_vel[a], wi.ev[a], period, p.ki_vel[a],
                                               p.ilim[a])
        started = c.started > 0.5
        for a in range(3):
            ref, dref, _ = attitude_reference(i, a, p, cs, cmd.att)
            rate = x[i, RATE + a]
            if started:
                c.drate[a] += lp * ((rate - c.rate_prev[a]) / period - c.drate[a])
            c.rate_prev[a] = rate
            er = p.kp_att[a] * (ref - x[i, ATT + a]) + p.ff * dref - rate
            ctrl = p.kp_rate[a] * er + p.ki_rate[a] * c.i_rate[a] - p.kd_rate[a] * c.drate[a]
            if not torque_command(i, a, ctrl, nominal, p, cmd):
                c.i_rate[a] = integrate_clamped(c.i_rate[a], er, period, p.ki_rate[a],
                                                p.ilim_rate[a])
            advance_filter(i, a, p, cs, cmd.att)
        c.started = 1.0


CONTROLLER = Controller(
    name="pid",
    summary="classical cascaded PID (PX4-style), on the consensus error",
    options=PIDOptions, params=PARAMS, state=STATE, work=WORK, build=build, step=step,
    recorded=RECORDED, distributed=distributed,
)
