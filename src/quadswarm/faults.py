"""Vehicle faults and lost agents (``docs/faults.md``).

Rotor faults act where the mixer turns the commanded inputs into rotor speeds (eq 10), at every
control instant: the flight controller does not know about them and allocates its command with
the healthy mixer M.

- **Loss of effectiveness** of rotor r from t_0 on: the rotor gives η(t) times the thrust and
  reaction torque of its speed, κ Ω² → η κ Ω², with η(t) = 1 − (1 − η_f) min(1, (t − t_0)/T_r)
  (a ramp over T_r; T_r = 0 is a step to η_f).
- **Stuck rotor** from t_0 on: the rotor turns at a fixed speed Ω_s whatever is commanded.

The applied inputs are u = u_M + M (η ∘ Ω'² − Ω²), with Ω² the squared speeds the mixer asked for
(with the rotor-speed limits when they are on, else M⁻¹ u_cmd: the ideal actuator) and Ω'² the
same with a stuck rotor's Ω_s²; without a fault the correction is exactly zero.

A **lost agent** (from the first control instant at or after its loss time) is no longer
controlled: its controller's state is frozen as it was (the controller still runs for it, its
output is discarded) and its inputs are zero (it falls) or those of a failsafe landing law
(:func:`landing_command`: level attitude, horizontal velocity to zero, descent at a set speed,
rotors off once it touches the ground). It stops broadcasting; what its receivers do is the
network's (:func:`quadswarm.graph.active_graph`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ._jit import jit_borrowing, jit_inline
from .vehicle import ATT, RATE, VEL

__all__ = [
    "AgentLosses",
    "RotorFaults",
    "apply_rotor_faults",
    "command_lost",
    "effectiveness",
    "landing_command",
    "mark_lost",
    "no_agent_losses",
    "no_rotor_faults",
]

LAND_VELOCITY_GAIN = 4.0
"""Failsafe landing: velocity gain [1/s] of the commanded acceleration."""
LAND_ATTITUDE_GAINS = (40.0, 12.0)
"""Failsafe landing: attitude PD gains [1/s², 1/s] (torque = J (k_p (η_d − η) − k_d η̇))."""
LAND_TILT_MAX = math.radians(20.0)
"""Failsafe landing: largest commanded tilt [rad]."""


class RotorFaults(NamedTuple):
    """Rotor faults of one run, per agent i and rotor r (1 front-right … 4 rear-right)."""

    on: bool
    start_s: np.ndarray
    """(N, 4) fault time t_0 [s] (+inf: healthy)."""
    ramp_s: np.ndarray
    """(N, 4) ramp time T_r [s] of a loss of effectiveness (0: a step)."""
    factor: np.ndarray
    """(N, 4) effectiveness η_f after the ramp (1: none)."""
    stuck_radps: np.ndarray
    """(N, 4) speed Ω_s of a stuck rotor [rad/s] (−1: not stuck)."""


class AgentLosses(NamedTuple):
    """Agents lost during the run."""

    on: bool
    lost_from: np.ndarray
    """(N,) int: control instant from which agent i is lost (:data:`quadswarm.graph.NEVER`)."""
    neighbours: np.ndarray
    """(N,) int: flag its receivers see (:data:`~quadswarm.graph.LOST_DROP` or
    :data:`~quadswarm.graph.LOST_REPIN`)."""
    land: np.ndarray
    """(N,) bool: it lands (else it falls)."""
    land_speed_mps: np.ndarray
    """(N,) descent speed of the failsafe landing [m/s]."""


def no_rotor_faults(n: int) -> RotorFaults:
    """Healthy rotors."""
    return RotorFaults(False, np.full((n, 4), np.inf), np.zeros((n, 4)), np.ones((n, 4)),
                       np.full((n, 4), -1.0))


def no_agent_losses(n: int) -> AgentLosses:
    """No agent is lost."""
    from .graph import LOST_DROP, NEVER

    return AgentLosses(False, np.full(n, NEVER, np.int64), np.full(n, LOST_DROP, np.int64),
                       np.zeros(n, bool), np.ones(n))


@jit_inline
def effectiveness(faults, i, r, t):
    """η of rotor ``r`` of agent ``i`` at time ``t`` [s] (1 before a fault and for a stuck
    rotor)."""
    t0 = faults.start_s[i, r]
    if not t >= t0 or faults.stuck_radps[i, r] >= 0.0:
        return 1.0
    ramp = faults.ramp_s[i, r]
    s = 1.0 if ramp <= 0.0 else min(1.0, (t - t0) / ramp)
    return 1.0 - (1.0 - faults.factor[i, r]) * s


@jit_borrowing
def apply_rotor_faults(i, t, faults, mixer, mixer_inv, limited, u_cmd, u_out, omega_out):
    """Agent ``i``'s applied inputs ``u_out`` and rotor speeds ``omega_out`` (from
    :func:`quadswarm.vehicle.apply_mixer`) with its rotor faults at time ``t``; returns the
    residual speed ω_r = Ω1 − Ω2 + Ω3 − Ω4, or NaN when no fault acts (nothing changed)."""
    acting = False
    for r in range(4):
        if t >= faults.start_s[i, r]:
            acting = True
    if not acting:
        return math.nan
    du0 = du1 = du2 = du3 = 0.0  # M (change of Ω²), summed over the rotors in order
    for r in range(4):
        if limited:
            w2 = omega_out[r] * omega_out[r]
        else:  # the ideal actuator: the squared speeds of the command itself
            w2 = 0.0
            for c in range(4):
                w2 += mixer_inv[r, c] * u_cmd[c]
        w2_new = w2
        if t >= faults.start_s[i, r] and faults.stuck_radps[i, r] >= 0.0:
            w2_new = faults.stuck_radps[i, r] * faults.stuck_radps[i, r]
            omega_out[r] = faults.stuck_radps[i, r]
        change = effectiveness(faults, i, r, t) * w2_new - w2
        du0 += mixer[0, r] * change
        du1 += mixer[1, r] * change
        du2 += mixer[2, r] * change
        du3 += mixer[3, r] * change
    u_out[0] += du0
    u_out[1] += du1
    u_out[2] += du2
    u_out[3] += du3
    return omega_out[0] - omega_out[1] + omega_out[2] - omega_out[3]


@jit_borrowing
def landing_command(i, sensed, nominal, speed, on_ground, u, att):
    """The failsafe landing of a lost agent ``i`` from its own measurement: commanded
    acceleration f = −k_v (ν − (0, 0, −speed)), tilt ≤ 20°, thrust m (f + g e_z) and η_d
    (ψ_d = ψ), attitude PD torques with the nominal model; zero once ``on_ground``. Writes
    ``u`` (4,) and ``att`` (3,)."""
    if on_ground:
        for c in range(4):
            u[c] = 0.0
        for a in range(3):
            att[a] = sensed[i, ATT + a] if a == 2 else 0.0
        return
    m, g = nominal[i].mass_kg, nominal[i].gravity_mps2
    k = LAND_VELOCITY_GAIN
    fx, fy = -k * sensed[i, VEL], -k * sensed[i, VEL + 1]
    vertical = max(g - k * (sensed[i, VEL + 2] + speed), 0.1 * g)
    h = math.sqrt(fx * fx + fy * fy)
    hmax = vertical * math.tan(LAND_TILT_MAX)
    if h > hmax:
        fx *= hmax / h
        fy *= hmax / h
    psi = sensed[i, ATT + 2]
    u[0] = m * math.sqrt(fx * fx + fy * fy + vertical * vertical)
    sp, cp = math.sin(psi), math.cos(psi)
    att[0] = math.asin(max(-1.0, min(1.0, m * (fx * sp - fy * cp) / u[0])))
    att[1] = math.atan2(fx * cp + fy * sp, vertical)
    att[2] = psi
    kp, kd = LAND_ATTITUDE_GAINS
    for a in range(3):
        u[1 + a] = nominal[i].inertia_kgm2[a] * (kp * (att[a] - sensed[i, ATT + a])
                                                 - kd * sensed[i, RATE + a])


@jit_borrowing
def mark_lost(losses, c, state, lost, frozen):
    """Flag the agents lost at control instant ``c`` (``lost[i]`` = the flag their receivers
    see) and keep their controller state records as they are (``frozen`` (N, bytes))."""
    flat = state.view(np.uint8)
    width = frozen.shape[1]
    for i in range(lost.shape[0]):
        if lost[i] == 0 and c >= losses.lost_from[i]:
            lost[i] = losses.neighbours[i]
            for b in range(width):
                frozen[i, b] = flat[i * width + b]


@jit_borrowing
def command_lost(losses, sensed, nominal, state, lost, frozen, contact, cmd):
    """After the controller's step: lost agents get their frozen controller state back and
    the inputs of their fate (zero: they fall; or :func:`landing_command`); they broadcast no
    acceleration."""
    flat = state.view(np.uint8)
    width = frozen.shape[1]
    for i in range(lost.shape[0]):
        if lost[i] == 0:
            continue
        for b in range(width):
            flat[i * width + b] = frozen[i, b]
        if losses.land[i]:
            landing_command(i, sensed, nominal, losses.land_speed_mps[i], contact[i] == 1,
                            cmd.u[i], cmd.att[i])
        else:
            for c in range(4):
                cmd.u[i, c] = 0.0
            for a in range(3):
                cmd.att[i, a] = 0.0
        for a in range(3):
            cmd.accel[i, a] = 0.0
