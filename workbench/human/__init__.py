"""Seated-human biodynamic models: the paper's 5-DOF vertical and 2-DOF fore-and-aft
models, our 3-DOF fore-and-aft extension and the Wan & Schimmels comparison model,
with their validated parameter sets and files.  Builds on the shared modules only.
"""
from workbench.human.parameters import P_V
from workbench.human.parameters import P_F
from workbench.human.parameters import MASS_SYMBOLS
from workbench.human.parameters import UNITS
from workbench.human.parameters import VerticalParameters
from workbench.human.parameters import SharedMassParameters
from workbench.human.parameters import ForeAftParameters
from workbench.human.biodynamics import BiodynamicResponse
from workbench.human.biodynamics import FUNCTIONS
from workbench.human.biodynamics import phase_deg
from workbench.human.mechanical import base_driven_state_space
from workbench.human.vertical import vertical_matrices
from workbench.human.vertical import vertical_response
from workbench.human.vertical import vertical_state_space
from workbench.human.vertical import solve_matrix_form
from workbench.human.fore_aft import GRAVITY_MPS2
from workbench.human.fore_aft import fore_aft_matrices
from workbench.human.fore_aft import neck_stiffness
from workbench.human.fore_aft import fore_aft_response
from workbench.human.fore_aft import fore_aft_state_space
from workbench.human.fore_aft_extended import P_FX
from workbench.human.fore_aft_extended import ExtendedForeAftParameters
from workbench.human.fore_aft_extended import extended_matrices
from workbench.human.fore_aft_extended import extended_response
from workbench.human.fore_aft_extended import extended_state_space
from workbench.human.wan_schimmels import WanSchimmelsParameters
from workbench.human.wan_schimmels import wan_schimmels_matrices
from workbench.human.wan_schimmels import wan_schimmels_response
from workbench.human.parameter_files import ParameterFile
from workbench.human.parameter_files import PAPER_PARAMETER_FILE
from workbench.human.parameter_files import DEFAULT_PARAMETER_FILE
from workbench.human.parameter_files import WAN_SCHIMMELS_PARAMETER_FILE
from workbench.human.parameter_files import SECTIONS
from workbench.human.parameter_files import load_parameter_file
from workbench.human.parameter_files import resolve_parameter_file
from workbench.human.parameter_files import format_parameter_file
from workbench.human.parameter_files import write_parameter_file
from workbench.human.parameter_files import read_quantity

__all__ = [
    "P_V",
    "P_F",
    "MASS_SYMBOLS",
    "UNITS",
    "VerticalParameters",
    "SharedMassParameters",
    "ForeAftParameters",
    "BiodynamicResponse",
    "FUNCTIONS",
    "phase_deg",
    "base_driven_state_space",
    "vertical_matrices",
    "vertical_response",
    "vertical_state_space",
    "solve_matrix_form",
    "GRAVITY_MPS2",
    "fore_aft_matrices",
    "neck_stiffness",
    "fore_aft_response",
    "fore_aft_state_space",
    "P_FX",
    "ExtendedForeAftParameters",
    "extended_matrices",
    "extended_response",
    "extended_state_space",
    "WanSchimmelsParameters",
    "wan_schimmels_matrices",
    "wan_schimmels_response",
    "ParameterFile",
    "PAPER_PARAMETER_FILE",
    "DEFAULT_PARAMETER_FILE",
    "WAN_SCHIMMELS_PARAMETER_FILE",
    "SECTIONS",
    "load_parameter_file",
    "resolve_parameter_file",
    "format_parameter_file",
    "write_parameter_file",
    "read_quantity",
]
