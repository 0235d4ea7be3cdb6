"""A ground plane with contact (``docs/faults.md``): no penetration, rest, friction, impacts.

The ground is the horizontal plane z = h. Contact is a constraint applied after every RK4 step
(an impulse, as in rigid-body engines): the step integrates the free dynamics (eq 11); an agent
that ends it at or below the plane while moving down is in contact:

- **no penetration**: z = h, ż = 0; the normal impulse per unit mass is j = −ż (the vertical
  speed the ground takes away);
- **impact**: the first step of a contact is a touchdown at speed j; above ``crash_speed_mps`` it
  is a crash (the run ends, status ``diverged``, unless the agent is lost already);
- **friction** (Coulomb, coefficient μ): the horizontal velocity loses at most μ j; if that
  stops it, the agent sticks (its horizontal position stays where the step began, no creep);
- **resting**: the landing gear keeps the vehicle level while it is pressed on the ground:
  roll, pitch and their rates are zero, the yaw angle stays and its rate is zero.

A vehicle at rest therefore stays exactly at rest while its thrust is below its weight (each
step takes back the (g − T/m) dt it would have fallen), and leaves the ground in the first step
in which its thrust exceeds its weight (the free step ends above the plane).
"""

from __future__ import annotations

import math
from typing import NamedTuple

from ._jit import jit_borrowing
from .vehicle import ATT, POS, RATE, VEL

__all__ = ["Ground", "crashed", "ground_contact", "no_ground"]


class Ground(NamedTuple):
    """The ground of one run; ``on`` False: none (only ``safety.ground_z_m`` ends a run)."""

    on: bool
    height_m: float
    """Height h of the plane [m]."""
    friction: float
    """Coulomb friction coefficient μ."""
    crash_speed_mps: float
    """Touchdown speed above which an impact is a crash [m/s]."""


def no_ground() -> Ground:
    """No ground plane."""
    return Ground(False, 0.0, 0.0, math.inf)


@jit_borrowing
def ground_contact(x, before, ground, contact, impact, lost):
    """Apply the ground to the states ``x`` (N, 12) at the end of a step; ``before`` (N, 3)
    holds x, y, ψ at the start of the step. Updates ``contact`` (N,) (1: on the ground) and
    ``impact`` (N,) (largest touchdown speed [m/s]). Returns the first agent (not lost) whose
    touchdown is a crash, or −1. Agents of a run that has ended in a pack (a negative ``lost``
    flag, :data:`quadswarm.graph.RETIRED`) are left alone, so that their run's ``impact``
    stays what it was at its end."""
    crash = -1
    h = ground.height_m
    for i in range(x.shape[0]):
        if lost[i] < 0:
            continue
        z, vz = x[i, POS + 2], x[i, VEL + 2]
        if z > h or (z == h and vz > 0.0):
            contact[i] = 0
            continue
        x[i, POS + 2] = h
        if vz > 0.0:  # below the plane but moving up (a start below it): lifted onto it
            contact[i] = 0
            continue
        j = -vz
        if contact[i] == 0:
            impact[i] = max(impact[i], j)
            if j > ground.crash_speed_mps and lost[i] == 0 and crash < 0:
                crash = i
        x[i, VEL + 2] = 0.0
        vx, vy = x[i, VEL], x[i, VEL + 1]
        speed = math.sqrt(vx * vx + vy * vy)
        cap = ground.friction * j
        if speed <= cap:
            x[i, VEL], x[i, VEL + 1] = 0.0, 0.0
            x[i, POS], x[i, POS + 1] = before[i, 0], before[i, 1]
        else:
            x[i, VEL] = vx * (1.0 - cap / speed)
            x[i, VEL + 1] = vy * (1.0 - cap / speed)
        x[i, ATT], x[i, ATT + 1], x[i, ATT + 2] = 0.0, 0.0, before[i, 2]
        for a in range(3):
            x[i, RATE + a] = 0.0
        contact[i] = 1
    return crash


@jit_borrowing
def crashed(ground, impact, lost):
    """The first agent (not lost) whose largest touchdown speed ``impact`` (N,) is a crash, or
    −1: after :func:`ground_contact`, an agent of a run still flying can have crashed only in
    that step (a crash ends its run), so in a pack of runs (:mod:`quadswarm.packing`) this
    finds the other runs' crashes of the step once the first one's run has left."""
    for i in range(impact.shape[0]):
        if lost[i] == 0 and impact[i] > ground.crash_speed_mps:
            return i
    return -1
