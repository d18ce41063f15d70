"""Seat suspensions, actuators and their coupling to the human model into one plant,
its frequency responses and the passive seat design.  Builds on
:mod:`workbench.human` and :mod:`workbench.iso`.
"""
from workbench.seat.suspension import SEAT_UNITS
from workbench.seat.suspension import OCCUPANT_MASS_KG
from workbench.seat.suspension import VerticalSeatParameters
from workbench.seat.suspension import CushionParameters
from workbench.seat.suspension import ForeAftSeatParameters
from workbench.seat.suspension import RIGID
from workbench.seat.suspension import SEAT_OUTPUTS
from workbench.seat.suspension import vertical_seat_system
from workbench.seat.suspension import fore_aft_seat_system
from workbench.seat.suspension import rigid_seat_system
from workbench.seat.suspension import seat_matrices
from workbench.seat.actuator import Actuator
from workbench.seat.actuator import IdealActuator
from workbench.seat.actuator import FirstOrderActuator
from workbench.seat.actuator import DelayedActuator
from workbench.seat.actuator import MAX_PADE_ORDER
from workbench.seat.coupling import INPUT_FORMS
from workbench.seat.coupling import VERTICAL_OUTPUTS
from workbench.seat.coupling import FORE_AFT_OUTPUTS
from workbench.seat.coupling import resolve_human
from workbench.seat.coupling import coupled_vertical_plant
from workbench.seat.coupling import coupled_fore_aft_plant
from workbench.seat.coupling import rigid_vertical_plant
from workbench.seat.coupling import rigid_fore_aft_plant
from workbench.seat.response import TRANSFER_FUNCTIONS
from workbench.seat.response import UNITS
from workbench.seat.response import SeatFrequencyResponse
from workbench.seat.response import seat_frequency_response
from workbench.seat.response import reference_responses
from workbench.seat.response import plot_bode
from workbench.seat.design_context import DesignContext
from workbench.seat.semi_active import SemiActiveDamper
from workbench.seat.passive_design import DEFAULT_FREQUENCY_HZ
from workbench.seat.passive_design import PassiveDesignResult
from workbench.seat.passive_design import em_floor_psd
from workbench.seat.passive_design import load_apparent_mass
from workbench.seat.passive_design import passive_transmissibility
from workbench.seat.passive_design import passive_metrics
from workbench.seat.passive_design import design_passive_seat
from workbench.seat.passive_design import design_passive_seat_for_class

__all__ = [
    "DesignContext",
    "SemiActiveDamper",
    "SEAT_UNITS",
    "OCCUPANT_MASS_KG",
    "VerticalSeatParameters",
    "CushionParameters",
    "ForeAftSeatParameters",
    "RIGID",
    "SEAT_OUTPUTS",
    "vertical_seat_system",
    "fore_aft_seat_system",
    "rigid_seat_system",
    "seat_matrices",
    "Actuator",
    "IdealActuator",
    "FirstOrderActuator",
    "DelayedActuator",
    "MAX_PADE_ORDER",
    "INPUT_FORMS",
    "VERTICAL_OUTPUTS",
    "FORE_AFT_OUTPUTS",
    "resolve_human",
    "coupled_vertical_plant",
    "coupled_fore_aft_plant",
    "rigid_vertical_plant",
    "rigid_fore_aft_plant",
    "TRANSFER_FUNCTIONS",
    "UNITS",
    "SeatFrequencyResponse",
    "seat_frequency_response",
    "reference_responses",
    "plot_bode",
    "DEFAULT_FREQUENCY_HZ",
    "PassiveDesignResult",
    "em_floor_psd",
    "load_apparent_mass",
    "passive_transmissibility",
    "passive_metrics",
    "design_passive_seat",
    "design_passive_seat_for_class",
]
