"""Controllers: one module per controller family behind one interface."""

from .base import STATE
from .base import Controller
from .linear import LinearController
from .linear import StateFeedback
from .passive import ZeroForce
from .passive import design_passive

__all__ = [
    "STATE",
    "Controller",
    "LinearController",
    "StateFeedback",
    "ZeroForce",
    "design_passive",
]
