"""Controllers: one module per controller family behind one interface."""

from .base import STATE
from .base import Controller
from .design_model import CostWeights
from .design_model import DesignModel
from .design_model import design_model
from .front import front
from .linear import LinearController
from .linear import StateFeedback
from .lqg import design_lqg
from .lqr import design_lqr
from .passive import ZeroForce
from .passive import design_passive
from .skyhook import Skyhook
from .skyhook import design_skyhook

__all__ = [
    "STATE",
    "Controller",
    "CostWeights",
    "DesignModel",
    "design_model",
    "front",
    "LinearController",
    "StateFeedback",
    "design_lqg",
    "design_lqr",
    "ZeroForce",
    "design_passive",
    "Skyhook",
    "design_skyhook",
]
