"""Time-domain simulation of a seat plant under a sampled controller: exact
discretisation, the fast and per-sample engines, nonlinear elements and results.
Builds on the plants of :mod:`workbench.seat` and states what it asks of a
controller in :mod:`workbench.simulation.interface`.
"""
# Each whole module's names are the package's: its own __all__ lists them, once.
# (the modules first: a star import below rebinds a name such as ``fit`` to the function)
from workbench.simulation import (
    discretisation as _discretisation,
    elements as _elements,
    plant as _plant,
)
from workbench.simulation.interface import STATE
from workbench.simulation.interface import LinearLaw
from workbench.simulation.interface import linear_law_of
from workbench.simulation.interface import small_signal_law_of
from workbench.simulation.discretisation import *  # noqa: F401,F403
from workbench.simulation.elements import *  # noqa: F401,F403
from workbench.simulation.result import UNIT_SUFFIXES
from workbench.simulation.result import NonFiniteChannelError
from workbench.simulation.result import SimulationResult
from workbench.simulation.result import csv_column_name
from workbench.simulation.result import split_csv_column_name
from workbench.simulation.settings import PATHS
from workbench.simulation.settings import SimulationSettings
from workbench.simulation.settings import controller_grid
from workbench.simulation.settings import output_unit
from workbench.simulation.plant import *  # noqa: F401,F403
from workbench.simulation.nonlinear import ElementIntegrator
from workbench.simulation.nonlinear import element_outputs
from workbench.simulation.simulator import ControllerOutputError
from workbench.simulation.simulator import Simulator
from workbench.simulation.simulator import simulate

__all__ = [
    "STATE",
    "LinearLaw",
    "linear_law_of",
    "small_signal_law_of",
    *_discretisation.__all__,
    *_elements.__all__,
    "UNIT_SUFFIXES",
    "NonFiniteChannelError",
    "SimulationResult",
    "csv_column_name",
    "split_csv_column_name",
    "PATHS",
    "SimulationSettings",
    "controller_grid",
    "output_unit",
    *_plant.__all__,
    "ElementIntegrator",
    "element_outputs",
    "ControllerOutputError",
    "Simulator",
    "simulate",
]
