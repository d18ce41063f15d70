"""Design studies: the study file, occupants and inputs, case expansion and the runner.

Builds on :mod:`workbench.seat` (design contexts, plants), :mod:`workbench.simulation`
and :mod:`workbench.iso` (inputs); reaches the controllers through :mod:`workbench.plugins`.
"""
from workbench.study.schema import INPUT_KINDS
from workbench.study.schema import ControllerSpec
from workbench.study.schema import InputSpec
from workbench.study.schema import MonteCarloSpec
from workbench.study.schema import OccupantSpec
from workbench.study.schema import SeatSpec
from workbench.study.schema import StudySpec
from workbench.study.schema import load_study
from workbench.study.schema import parse_study
from workbench.study.occupants import Occupant
from workbench.study.occupants import draw_population
from workbench.study.occupants import resolve_occupants
from workbench.study.inputs import FloorRecord
from workbench.study.inputs import floor_record
from workbench.study.setup import StudySetup
from workbench.study.setup import study_setup
from workbench.study.cases import Case
from workbench.study.cases import Design
from workbench.study.cases import expand_cases
from workbench.study.runner import CaseRun
from workbench.study.runner import StudyRun
from workbench.study.runner import run_study
from workbench.study.shipped import SHIPPED_STUDIES_DIR
from workbench.study.shipped import shipped_studies
from workbench.study.shipped import resolve_study_path
from workbench.study.wan_schimmels_plant import wan_schimmels_vertical_plant

__all__ = [
    "INPUT_KINDS",
    "ControllerSpec",
    "InputSpec",
    "MonteCarloSpec",
    "OccupantSpec",
    "SeatSpec",
    "StudySpec",
    "load_study",
    "parse_study",
    "Occupant",
    "draw_population",
    "resolve_occupants",
    "FloorRecord",
    "floor_record",
    "StudySetup",
    "study_setup",
    "Case",
    "Design",
    "expand_cases",
    "CaseRun",
    "StudyRun",
    "run_study",
    "SHIPPED_STUDIES_DIR",
    "shipped_studies",
    "resolve_study_path",
    "wan_schimmels_vertical_plant",
]
