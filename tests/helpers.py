"""Small scenario builders shared by the tests."""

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
