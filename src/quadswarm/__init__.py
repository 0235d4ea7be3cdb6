"""quadswarm: simulation and robust formation control of quadcopter swarms.

Python API::

    import quadswarm as qs
    result = qs.run("paper-s1", controller="abrinftsmc")
    result.metrics, result.dataset
"""

from .api import RunResult, run, run_batch, write_run
from .config import Scenario, ScenarioError, build_setup, list_presets, load_scenario
from .metrics import compute_metrics
from .simulator import SimulationSetup, simulate, simulate_batch

__version__ = "0.1.0"

__all__ = [
    "RunResult",
    "Scenario",
    "ScenarioError",
    "SimulationSetup",
    "build_setup",
    "compute_metrics",
    "list_presets",
    "load_scenario",
    "run",
    "run_batch",
    "simulate",
    "simulate_batch",
    "write_run",
]
