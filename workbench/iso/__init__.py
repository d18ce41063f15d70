"""ISO 2631-1 evaluation beside the pipeline: frequency weightings, aw, VDV, MTVV,
SEAT, comfort and exposure, the floor excitations (ISO 7096, ISO 8608, sines,
shocks) and ISO 2631-5:2018 (spinal dose, R, injury probability).  Standalone: builds on the shared modules only.
"""
# Each whole module's names are the package's: its own __all__ lists them, once.
# (the modules first: a star import below rebinds a name such as ``fit`` to the function)
from workbench.iso import (
    weighting as _weighting,
    evaluation as _evaluation,
    excitation as _excitation,
    spine as _spine,
)
from workbench.iso.weighting import *  # noqa: F401,F403
from workbench.iso.evaluation import *  # noqa: F401,F403
from workbench.iso.excitation import *  # noqa: F401,F403
from workbench.iso.spine import *  # noqa: F401,F403

__all__ = [
    *_weighting.__all__,
    *_evaluation.__all__,
    *_excitation.__all__,
    *_spine.__all__,
]
