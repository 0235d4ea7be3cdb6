"""Robustness sweeps: many runs over varied scenario fields, on Dask, resumable, with statistics.

A sweep spec (YAML, ``docs/sweeps.md``) names a base scenario, the controllers, grid axes and
random variations of any scenario field by its dotted path. :func:`sweep` runs it (a
LocalCluster by default, or an existing Dask cluster) and returns one table row per run::

    import quadswarm as qs
    table = qs.sweep("paper-s2-robustness", out="sweeps/s2", runs=50)

Modules: :mod:`.spec` (spec model, validation), :mod:`.runs` (each run from (study, run
index); batched computation), :mod:`.runner` (Dask), :mod:`.store` (manifest and Parquet
chunks), :mod:`.progress` (the bar), :mod:`.stats`, :mod:`.figures`, :mod:`.outputs` (summary,
kept runs, ``sweep.html``).
"""

from .api import sweep
from .runs import compute_runs, plan_run
from .spec import Study, SweepError, SweepSpec, list_studies, load_spec
from .store import read_table

__all__ = ["Study", "SweepError", "SweepSpec", "compute_runs", "list_studies", "load_spec",
           "plan_run", "read_table", "sweep"]
