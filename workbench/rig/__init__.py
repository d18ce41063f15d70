"""Sim-to-real: a rig's description rebuilds its nominal plant and simulator
settings.  Builds on :mod:`workbench.seat` and :mod:`workbench.simulation`.
"""
from workbench.rig.description import RigDescription
from workbench.rig.description import load_rig

__all__ = [
    "RigDescription",
    "load_rig",
]
