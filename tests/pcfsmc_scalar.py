"""The PCFSMC step written the scalar way, one power at a time (`**`), as it was before its
powers were gathered into lanes: the reference of
``tests/test_baselines.py::test_the_gathered_step_flies_as_the_scalar_step``.

Its surface and reaching law are written out here from the equations of
``docs/baselines.md``, independently of ``quadswarm.controllers.pcfsmc``; the controller's
options, records and build are PCFSMC's own.
"""

import dataclasses
import math

from quadswarm.controllers import jit
from quadswarm.controllers.common import (
    advance_filter,
    agent_coupling,
    attitude_reference,
    formation_pass,
    neighbour_accelerations,
    thrust_command,
    torque_command,
)
from quadswarm.controllers.pcfsmc import CONTROLLER
from quadswarm.vehicle import ATT, RATE


@jit
def surface(e1, e2, alpha1, alpha2, p, q, eps):
    """s = e2 + α1 φ_p(e1) + α2 sig^q(e1) and ∂s/∂e1, the C¹ patch below ε."""
    ae = abs(e1)
    sign = 0.0 if e1 == 0.0 else math.copysign(1.0, e1)
    if ae >= eps:
        phi, dphi = sign * ae**p, p * ae ** (p - 1.0)
    else:
        l1, l2 = (2.0 - p) * eps ** (p - 1.0), (p - 1.0) * eps ** (p - 2.0)
        phi, dphi = l1 * e1 + l2 * sign * ae**2.0, l1 + 2.0 * l2 * ae
    return (e2 + alpha1 * phi + alpha2 * sign * ae**q,
            alpha1 * dphi + alpha2 * q * ae ** (q - 1.0))


@jit
def reaching(s, k1, k2, a, b, h):
    """The fixed-time law −k1 sig^a(s) − k2 sig^b(s), at most |s| / h."""
    sign = 0.0 if s == 0.0 else math.copysign(1.0, s)
    rate = -(k1 * sign * abs(s) ** a + k2 * sign * abs(s) ** b)
    return -s / h if h * abs(rate) > abs(s) else rate


@jit
def step(t, period, sensed, leader, network, nominal, p, cs, work, cmd):
    """PCFSMC agent by agent, axis by axis."""
    x = sensed
    formation_pass(period, x, leader, network, p, cs, work, cmd)
    for i in range(x.shape[0]):
        wi = work[i]
        for a in range(3):
            e1, de1 = wi.e1[a], wi.de1[a]
            s, ds = surface(e1, de1, p.alpha1[a], p.alpha2[a], p.p, p.q, p.patch)
            cs[i].s[a] = s
            wi.own[a] = (wi.lead_acc[a] - ds * de1
                         + reaching(s, p.k1[a], p.k2[a], p.a, p.b, p.h)) / wi.deg
    neighbour_accelerations(network, p, cs, work)
    for i in range(x.shape[0]):
        thrust_command(i, nominal, p, True, cs, cmd)
        for a in range(3):
            ref, dref, ddref = attitude_reference(i, a, p, cs, cmd.att)
            de1 = x[i, RATE + a] - dref
            s, ds = surface(x[i, ATT + a] - ref, de1, p.alpha1_eta[a], p.alpha2_eta[a],
                            p.p_eta, p.q_eta, p.patch_eta)
            cs[i].s_eta[a] = s
            rate = reaching(s, p.k1_eta[a], p.k2_eta[a], p.a_eta, p.b_eta, p.h_eta)
            torque_command(i, a, ddref - agent_coupling(i, a, x, nominal) - ds * de1 + rate,
                           nominal, p, cmd)
            advance_filter(i, a, p, cs, cmd.att)


SCALAR = dataclasses.replace(CONTROLLER, name="pcfsmc-scalar", step=step, lanes=(0, 0),
                             summary="PCFSMC, one power at a time (tests)")
