"""The study wing: controller comparisons, the paper's reproduction, tables, report, animation.

Built on the core (:mod:`quadswarm.api`, :mod:`quadswarm.plotting`, …), which never imports it.

- :mod:`~quadswarm.study.compare`: :func:`compare` flies several controllers on one scenario.
- :mod:`~quadswarm.study.reproduce`: :func:`reproduce` the paper's section VI and its report.
- :mod:`~quadswarm.study.figures`: comparison figures.
- :mod:`~quadswarm.study.tables`: settling-time and RMSE tables (paper Tables 2-5).
- :mod:`~quadswarm.study.report`: the self-contained ``report.html``.
- :mod:`~quadswarm.study.animation`: the formation-flight animation.
- :mod:`~quadswarm.study.claims`: the paper's claims and everything else specific to the paper.
"""

from .claims import DEFAULT_SCENARIOS, PROPOSED, STUDY_CONTROLLERS
from .compare import ComparisonResult, compare, default_controllers, resolve_controllers
from .figures import (
    fig_compare_distances,
    fig_compare_errors,
    fig_compare_formation,
    fig_compare_overlay,
)
from .reproduce import reproduce

__all__ = [
    "DEFAULT_SCENARIOS",
    "PROPOSED",
    "STUDY_CONTROLLERS",
    "ComparisonResult",
    "compare",
    "default_controllers",
    "fig_compare_distances",
    "fig_compare_errors",
    "fig_compare_formation",
    "fig_compare_overlay",
    "reproduce",
    "resolve_controllers",
]
