"""quadswarm: simulation and robust formation control of quadcopter swarms.

Python API::

    import quadswarm as qs
    result = qs.run("paper-s1", controller="abrinftsmc")
    result.metrics, result.dataset
"""

from .api import BatchResult, RunResult, run, run_batch, write_run
from .config import Scenario, ScenarioError, build_setup, list_presets, load_scenario
from .metrics import compute_metrics
from .simulator import SimulationSetup, simulate, simulate_batch
from .sweep import sweep  # binds the function over the subpackage name: qs.sweep(...)

__version__ = "0.1.0"

__all__ = [
    "BatchResult",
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
    "sweep",
    "write_run",
]
