"""A probe for the tests: hover trim, and a record of what each agent saw.

Each agent commands its nominal hover thrust (no torques) and copies into its state what its
first two incoming edges delivered (position, velocity, age) and its own measured position;
the state is recorded, so a test reads what the controller saw at every control instant (the
record of instant c is the state before the update of instant c + 1).
"""

from quadswarm.controllers import Controller, ControllerOptions, jit


class ProbeOptions(ControllerOptions):
    """No options."""


STATE = (("rx_pos", (2, 3)), ("rx_vel", (2, 3)), ("rx_age", 2), ("sensed_pos", 3),
         ("weight", 2), ("pinning", float))


def build(options, x0, period_s):
    """No parameters, the state starts at zero."""
    return {}, {}


@jit
def step(t, period, sensed, leader, network, nominal, p, cs, work, cmd):
    """Hover trim; copy what arrived over the first two edges of every agent."""
    for i in range(sensed.shape[0]):
        cmd.u[i, 0] = nominal[i].mass_kg * nominal[i].gravity_mps2
        for c in range(1, 4):
            cmd.u[i, c] = 0.0
        for a in range(3):
            cmd.att[i, a] = 0.0
            cmd.accel[i, a] = 0.0
            cs[i].sensed_pos[a] = sensed[i, a]
        cs[i].pinning = network.pinning[i]
        for slot in range(2):
            k = network.ptr[i] + slot
            if k < network.ptr[i + 1]:
                for a in range(3):
                    cs[i].rx_pos[slot, a] = network.rx[k].pos[a]
                    cs[i].rx_vel[slot, a] = network.rx[k].vel[a]
                cs[i].rx_age[slot] = network.rx[k].age
                cs[i].weight[slot] = network.weight[k]


RECORDED = ([(f"rx_pos_{s}_{a}", "rx_pos", 3 * s + a) for s in range(2) for a in range(3)]
            + [(f"rx_vel_{s}_{a}", "rx_vel", 3 * s + a) for s in range(2) for a in range(3)]
            + [(f"rx_age_{s}", "rx_age", s) for s in range(2)]
            + [(f"sensed_pos_{a}", "sensed_pos", a) for a in range(3)]
            + [(f"weight_{s}", "weight", s) for s in range(2)] + [("pinning", "pinning", 0)])

PROBE = Controller(
    name="probe", summary="hover trim, records what each agent received (tests)",
    options=ProbeOptions, params=(), state=STATE, work=(), build=build, step=step,
    recorded=RECORDED,
)
