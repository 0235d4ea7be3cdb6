"""A PD formation controller from your own file: the worked example of docs/extending.md.

Run it with ``quadswarm run paper-s1 --controller examples/controllers/pd_position.py:PD``.

Per agent i, on the consensus error e1 = Σ_j a_ij (ξ_i − ξ_j − δ_ij) + b_i (ξ_i − ξ_0 − δ_i0)
of eq 18 and its rate ė1 (both from what crossed the graph's edges):

- commanded acceleration f_i = [b_i ν̇_0 + Σ_j a_ij f_j − k_p e1 − k_d ė1] / d_i, with f_j the
  accelerations the neighbours broadcast at the previous instant, plus an integral of the
  altitude error (a heavier vehicle than the nominal one sags without it), the horizontal part
  limited to a tilt;
- thrust and attitude from f as in eq 33 (ψ_d = 0), nominal mass;
- torques by a PD on the attitude error, nominal inertia.
"""

import math

from pydantic import Field

from quadswarm.controllers import Controller, ControllerOptions, jit
from quadswarm.controllers.common import COMMON_WORK, consensus_pass
from quadswarm.vehicle import ATT, RATE


class PDOptions(ControllerOptions):
    """Gains of the PD controller (the scenario's ``controller_options.pd-position``)."""

    kp: float = Field(1.0, gt=0, description="position gain [1/s²]")
    kd: float = Field(1.8, gt=0, description="velocity gain [1/s]")
    ki_z: float = Field(0.5, ge=0, description="altitude integral gain [1/s³]")
    kp_att: float = Field(40.0, gt=0, description="attitude gain [1/s²]")
    kd_att: float = Field(12.0, gt=0, description="attitude rate gain [1/s]")
    tilt_max_deg: float = Field(30.0, gt=0, lt=90, description="tilt limit [deg]")


PARAMS = (("kp", float), ("kd", float), ("ki_z", float), ("kp_att", float), ("kd_att", float),
          ("tan_tilt", float))
STATE = (("z_integral", float),)  # ∫ e1_z dt [m s]
WORK = COMMON_WORK  # consensus_pass fills e1, de1, nu_ref, deg, lead_acc (the rest: unused)


def build(options, x0, period_s):
    """The params values and the initial state values of a run (the integral starts at 0)."""
    o = options
    params = {"kp": o.kp, "kd": o.kd, "ki_z": o.ki_z, "kp_att": o.kp_att, "kd_att": o.kd_att,
              "tan_tilt": math.tan(math.radians(o.tilt_max_deg))}
    return params, {}


@jit
def step(t, period, sensed, leader, network, nominal, p, cs, work, cmd):
    """One control instant for all agents."""
    consensus_pass(sensed, leader, network, work)  # e1, ė1 (eq 18), d_i, b_i ν̇_0 into work[i]
    for i in range(sensed.shape[0]):
        w = work[i]
        f = cmd.accel[i]  # written below: what this agent broadcasts
        for a in range(3):
            neighbours = 0.0
            for k in range(network.ptr[i], network.ptr[i + 1]):
                neighbours += network.weight[k] * network.rx[k].accel[a]
            f[a] = (w.lead_acc[a] + neighbours - p.kp * w.e1[a] - p.kd * w.de1[a]) / w.deg
        f[2] -= p.ki_z * cs[i].z_integral
        cs[i].z_integral += period * w.e1[2]
        m, g = nominal[i].mass_kg, nominal[i].gravity_mps2
        vertical = max(f[2] + g, 0.1 * g)
        horizontal = math.sqrt(f[0] * f[0] + f[1] * f[1])
        if horizontal > vertical * p.tan_tilt:  # keep the thrust within the tilt limit
            f[0] *= vertical * p.tan_tilt / horizontal
            f[1] *= vertical * p.tan_tilt / horizontal
        f[2] = vertical - g
        thrust = m * math.sqrt(f[0] * f[0] + f[1] * f[1] + vertical * vertical)
        cmd.u[i, 0] = thrust
        cmd.att[i, 0] = math.asin(max(-1.0, min(1.0, -m * f[1] / thrust)))  # eq 33, ψ_d = 0
        cmd.att[i, 1] = math.atan2(f[0], vertical)
        cmd.att[i, 2] = 0.0
        for a in range(3):
            error = cmd.att[i, a] - sensed[i, ATT + a]
            cmd.u[i, 1 + a] = nominal[i].inertia_kgm2[a] * (
                p.kp_att * error - p.kd_att * sensed[i, RATE + a])


PD = Controller(
    name="pd-position",
    summary="PD on the consensus error with an altitude integral (example, your own file)",
    options=PDOptions, params=PARAMS, state=STATE, work=WORK, build=build, step=step,
    recorded=[("z_integral", "z_integral", 0)], distributed=True,
)
