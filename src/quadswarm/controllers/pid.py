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

from .._jit import jit
from .common import (
    ANGLES,
    COMMON_PARAMS,
    COMMON_STATE,
    COMMON_WORK,
    W_DEG,
    W_E1,
    W_NU,
    W_OWN,
    XYZ,
    CommonOptions,
    Layout,
    NonNegGain3,
    Pos,
    TiltDeg,
    advance_filter,
    attitude_reference,
    common_values,
    consensus_pass,
    pack_run,
    solve_pass,
    thrust_command,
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


PARAMS = Layout(
    *COMMON_PARAMS,
    ("kp_pos", 3), ("kp_vel", 3), ("ki_vel", 3), ("kd_vel", 3), ("ilim", 3), ("kp_att", 3),
    ("kp_rate", 3), ("ki_rate", 3), ("kd_rate", 3), ("ilim_rate", 3), ("dfilt", 1),
    ("ff", 1),
)
STATE = Layout(
    *COMMON_STATE,
    ("i_vel", 3), ("ev_prev", 3), ("dev", 3),  # velocity loop: integral, D-term filter
    ("i_rate", 3), ("rate_prev", 3), ("drate", 3),  # rate loop: integral, D-term filter
    ("started", 1),
)
RECORDED = STATE.recorded(("i_vel", "i_vel", XYZ), ("i_rate", "i_rate", ANGLES))
"""Recorded controller states: the velocity and rate integrators ∫e_v [m], ∫e_r [rad]."""
WORK = Layout(*COMMON_WORK, ("ev", 3))

_p, _s = PARAMS.offset, STATE.offset
KPP, KPV, KIV, KDV, ILIM, KPA, KPR, KIR, KDR, ILIMR, DFILT, FF = (
    _p[k] for k in ("kp_pos", "kp_vel", "ki_vel", "kd_vel", "ilim", "kp_att", "kp_rate",
                    "ki_rate", "kd_rate", "ilim_rate", "dfilt", "ff"))
S_IV, S_EVP, S_DEV, S_IR, S_RP, S_DR, S_ON = (
    _s[k] for k in ("i_vel", "ev_prev", "dev", "i_rate", "rate_prev", "drate", "started"))
W_EV = WORK.offset["ev"]


def build(options: PIDOptions, x0: np.ndarray, period_s: float):
    """Packed parameter vector and initial controller state (N, STATE.size) for a run."""
    o = options
    values = o.model_dump()
    values.update(common_values(o, period_s), ilim=o.integral_limit_mps2,
                  ilim_rate=o.rate_integral_limit, dfilt=o.derivative_filter_s,
                  ff=1.0 if o.rate_feedforward else 0.0)
    return pack_run(PARAMS, STATE, values, x0)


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
    lp = period / (p[DFILT] + period)  # D-term low-pass factor
    consensus_pass(x, leader, ptr, idx, w, pin, offsets, work)
    for i in range(n):
        d = work[i, W_DEG]
        started = cs[i, S_ON] > 0.5
        for a in range(3):
            ev = (work[i, W_NU + a] - p[KPP + a] * work[i, W_E1 + a]) / d - x[i, 3 + a]
            work[i, W_EV + a] = ev
            if started:
                cs[i, S_DEV + a] += lp * ((ev - cs[i, S_EVP + a]) / period - cs[i, S_DEV + a])
            cs[i, S_EVP + a] = ev
            work[i, W_OWN + a] = (pin[i] * leader[2, a] / d + p[KPV + a] * ev
                                  + p[KIV + a] * cs[i, S_IV + a] + p[KDV + a] * cs[i, S_DEV + a])
    f = solve_pass(ptr, idx, w, p, cs, work)
    for i in range(n):
        if not thrust_command(i, f, nominal, p, True, u_out, att_out):
            for a in range(3):  # conditional integration (anti-windup)
                cs[i, S_IV + a] = integrate_clamped(cs[i, S_IV + a], work[i, W_EV + a], period,
                                                    p[KIV + a], p[ILIM + a])
        started = cs[i, S_ON] > 0.5
        for a in range(3):
            ref, dref, _ = attitude_reference(i, a, p, cs, att_out)
            rate = x[i, 9 + a]
            if started:
                cs[i, S_DR + a] += lp * ((rate - cs[i, S_RP + a]) / period - cs[i, S_DR + a])
            cs[i, S_RP + a] = rate
            er = p[KPA + a] * (ref - x[i, 6 + a]) + p[FF] * dref - rate
            ctrl = (p[KPR + a] * er + p[KIR + a] * cs[i, S_IR + a]
                    - p[KDR + a] * cs[i, S_DR + a])
            if not torque_command(i, a, ctrl, nominal, p, u_out):
                cs[i, S_IR + a] = integrate_clamped(cs[i, S_IR + a], er, period, p[KIR + a],
                                                    p[ILIMR + a])
            advance_filter(i, a, p, cs, att_out)
        cs[i, S_ON] = 1.0
