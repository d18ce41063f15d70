"""Fitting the human models to measured STHT, DPMI and APM: target tables, the
paper's goodness of fit, bounds, the multi-start fit and what limits it.
Builds on :mod:`workbench.human`.
"""
from workbench.fitting.targets import TARGET_COLUMNS
from workbench.fitting.targets import BiodynamicTargets
from workbench.fitting.targets import load_targets
from workbench.fitting.targets import paper_targets
from workbench.fitting.goodness_of_fit import CURVES
from workbench.fitting.goodness_of_fit import GoodnessOfFit
from workbench.fitting.goodness_of_fit import gof
from workbench.fitting.goodness_of_fit import goodness_of_fit
from workbench.fitting.goodness_of_fit import model_curves
from workbench.fitting.goodness_of_fit import target_curves
from workbench.fitting.bounds import TOTAL_MASS_KG
from workbench.fitting.bounds import MASS_BOUNDS_KG
from workbench.fitting.bounds import STIFFNESS_BOUNDS_N_PER_M
from workbench.fitting.bounds import DAMPING_BOUNDS_NS_PER_M
from workbench.fitting.bounds import BOUNDS
from workbench.fitting.bounds import parameters_on_bounds
from workbench.fitting.limits import PhaseConsistency
from workbench.fitting.limits import phase_consistency
from workbench.fitting.fit import FitSettings
from workbench.fitting.fit import FitProblem
from workbench.fitting.fit import FitResult
from workbench.fitting.fit import fit
from workbench.fitting.fit import vertical_problem
from workbench.fitting.fit import fore_aft_problem
from workbench.fitting.fit import fore_aft_extended_problem
from workbench.fitting.identification import AXES
from workbench.fitting.identification import SECTION_OF_AXIS
from workbench.fitting.identification import PAPER_REPORTED_GOF
from workbench.fitting.identification import FORE_AFT_FLOOR_GAIN
from workbench.fitting.identification import default_settings
from workbench.fitting.identification import model_response
from workbench.fitting.identification import evaluate
from workbench.fitting.identification import identify
from workbench.fitting.identification import shared_masses
from workbench.fitting.identification import comparison_rows
from workbench.fitting.report import format_gof_table
from workbench.fitting.report import plot_fit

__all__ = [
    "TARGET_COLUMNS",
    "BiodynamicTargets",
    "load_targets",
    "paper_targets",
    "CURVES",
    "GoodnessOfFit",
    "gof",
    "goodness_of_fit",
    "model_curves",
    "target_curves",
    "TOTAL_MASS_KG",
    "MASS_BOUNDS_KG",
    "STIFFNESS_BOUNDS_N_PER_M",
    "DAMPING_BOUNDS_NS_PER_M",
    "BOUNDS",
    "parameters_on_bounds",
    "PhaseConsistency",
    "phase_consistency",
    "FitSettings",
    "FitProblem",
    "FitResult",
    "fit",
    "vertical_problem",
    "fore_aft_problem",
    "fore_aft_extended_problem",
    "AXES",
    "SECTION_OF_AXIS",
    "PAPER_REPORTED_GOF",
    "FORE_AFT_FLOOR_GAIN",
    "default_settings",
    "model_response",
    "evaluate",
    "identify",
    "shared_masses",
    "comparison_rows",
    "format_gof_table",
    "plot_fit",
]
