"""Fitting the human models to measured STHT, DPMI and APM: target tables, the
paper's goodness of fit, bounds, the multi-start fit and what limits it.
Builds on :mod:`workbench.human`.
"""
# Each whole module's names are the package's: its own __all__ lists them, once.
# (the modules first: a star import below rebinds a name such as ``fit`` to the function)
from workbench.fitting import (
    targets as _targets,
    goodness_of_fit as _goodness_of_fit,
    bounds as _bounds,
    limits as _limits,
    fit as _fit,
    identification as _identification,
    report as _report,
)
from workbench.fitting.targets import *  # noqa: F401,F403
from workbench.fitting.goodness_of_fit import *  # noqa: F401,F403
from workbench.fitting.bounds import *  # noqa: F401,F403
from workbench.fitting.limits import *  # noqa: F401,F403
from workbench.fitting.fit import *  # noqa: F401,F403
from workbench.fitting.identification import *  # noqa: F401,F403
from workbench.fitting.report import *  # noqa: F401,F403

__all__ = [
    *_targets.__all__,
    *_goodness_of_fit.__all__,
    *_bounds.__all__,
    *_limits.__all__,
    *_fit.__all__,
    *_identification.__all__,
    *_report.__all__,
]
