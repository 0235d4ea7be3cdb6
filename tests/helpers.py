"""Small scenario builders shared by the tests."""

import re
from pathlib import Path

from quadswarm.config import Scenario

CALM = {"uncertainty": {}, "disturbances": {},
        "vehicle": {"drag": False, "gyroscopic": False, "friction": False}}


def open_loop(duration_s, dt_s, inputs=(0.0, 0.0, 0.0, 0.0), hover_trim=False, z0=10.0,
              record_period_s=None, **vehicle):
    """One agent under constant inputs, far from the leader's influence."""
    return Scenario.model_validate({
        "name": "open-loop-test", "duration_s": duration_s, "dt_s": dt_s,
        "record_period_s": record_period_s or dt_s, "controller": "open-loop",
        "controller_options": {"open-loop": {"inputs": list(inputs), "hover_trim": hover_trim}},
        "formation": {"shape": "custom", "offsets_m": [[0, 0, 0]], "graph": "chain"},
        "initial": {"positions_m": [[0.0, 0.0, z0]]},
        "leader": {"type": "hover", "position_m": [0, 0, z0]},
        "vehicle": {"drag": False, "gyroscopic": False, "friction": False, **vehicle},
    })


PROBE = str(Path(__file__).resolve().parent / "probe_controller.py") + ":PROBE"
"""The probe controller of the tests (hover trim, records what each agent saw)."""


def drifting(duration_s, dt_s=0.001, controller=PROBE, n=3, **extra):
    """n followers (the paper triangle's chain for 3, else a complete graph on a polygon)
    hovering at constant, different horizontal velocities (no drag, nominal = true mass):
    a position tells the time it was measured."""
    formation = ({"shape": "paper-triangle"} if n == 3 else
                 {"shape": "polygon", "n_agents": n, "radius_m": 3.0, "graph": "complete"})
    offsets = [[3.0 * k, 0.0, 3.0] for k in range(n)]
    d = {"name": "drift-test", "duration_s": duration_s, "dt_s": dt_s, "record_period_s": dt_s,
         "controller": controller, "formation": formation,
         "initial": {"positions_m": offsets,
                     "velocities_mps": [[0.5 + 0.25 * k, -0.1 * k, 0.0] for k in range(n)]},
         "leader": {"type": "hover", "position_m": [0, 0, 3]},
         "controller_options": {"open-loop": {"hover_trim": True}},
         "vehicle": {"drag": False, "gyroscopic": False, "friction": False},
         "safety": {"flyaway_m": 1e4}}
    d.update(extra)
    return Scenario.model_validate(d)


LIBM_NAMES = frozenset({"sin", "cos", "sincos", "tan", "exp", "log", "pow", "atan", "atan2",
                        "asin", "acos"})


def libm_calls(asm: str) -> set[str]:
    """The libm functions a compiled function's machine code calls. numba's JIT code loads a
    callee's address into a register (``movabsq $sin, %rbx``) and calls through it, so the
    names are in the loads, not in the ``call`` lines."""
    return {name for name in re.findall(r"\$(\w+)", asm) if name in LIBM_NAMES}
