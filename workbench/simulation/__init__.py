"""Time-domain simulation of a seat plant under a sampled controller: exact
discretisation, the fast and per-sample engines, nonlinear elements and results.
Builds on the plants of :mod:`workbench.seat` and states what it asks of a
controller in :mod:`workbench.simulation.interface`.
"""
from workbench.simulation.interface import STATE
from workbench.simulation.interface import LinearLaw
from workbench.simulation.interface import linear_law_of
from workbench.simulation.interface import small_signal_law_of
from workbench.simulation.discretisation import HeldPlant
from workbench.simulation.discretisation import discretise_held
from workbench.simulation.discretisation import split_delay
from workbench.simulation.discretisation import hold_integral
from workbench.simulation.discretisation import propagate
from workbench.simulation.discretisation import default_block_length
from workbench.simulation.discretisation import MAX_BLOCK_LENGTH
from workbench.simulation.elements import NonlinearElement
from workbench.simulation.elements import CoulombFriction
from workbench.simulation.elements import EndStop
from workbench.simulation.elements import CubicStiffness
from workbench.simulation.result import UNIT_SUFFIXES
from workbench.simulation.result import NonFiniteChannelError
from workbench.simulation.result import SimulationResult
from workbench.simulation.result import csv_column_name
from workbench.simulation.result import split_csv_column_name
from workbench.simulation.settings import PATHS
from workbench.simulation.settings import SimulationSettings
from workbench.simulation.settings import controller_grid
from workbench.simulation.settings import output_unit
from workbench.simulation.plant import PlantMatrices
from workbench.simulation.plant import read_plant
from workbench.simulation.plant import measurement_map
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
    "HeldPlant",
    "discretise_held",
    "split_delay",
    "hold_integral",
    "propagate",
    "default_block_length",
    "MAX_BLOCK_LENGTH",
    "NonlinearElement",
    "CoulombFriction",
    "EndStop",
    "CubicStiffness",
    "UNIT_SUFFIXES",
    "NonFiniteChannelError",
    "SimulationResult",
    "csv_column_name",
    "split_csv_column_name",
    "PATHS",
    "SimulationSettings",
    "controller_grid",
    "output_unit",
    "PlantMatrices",
    "read_plant",
    "measurement_map",
    "ElementIntegrator",
    "element_outputs",
    "ControllerOutputError",
    "Simulator",
    "simulate",
]
