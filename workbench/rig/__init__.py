"""Sim-to-real: a rig's description, its logs, the virtual rig and the diagnosis of the gap.

Builds on :mod:`workbench.seat`, :mod:`workbench.simulation` and :mod:`workbench.iso`.
"""
from workbench.rig.description import RigDescription
from workbench.rig.description import build_rig
from workbench.rig.description import load_rig
from workbench.rig.log import RunLog
from workbench.rig.log import read_run
from workbench.rig.log import read_case
from workbench.rig.log import write_run
from workbench.rig.log import sidecar
from workbench.rig.model import RunModel
from workbench.rig.effects import EFFECTS
from workbench.rig.effects import Effect
from workbench.rig.effects import parse_effect
from workbench.rig.virtual import Noise
from workbench.rig.virtual import RunSpec
from workbench.rig.virtual import VirtualRigConfig
from workbench.rig.virtual import load_virtual_rig
from workbench.rig.virtual import simulate_case
from workbench.rig.virtual import write_case
from workbench.rig.gap import RunSpectra
from workbench.rig.diagnosis import Diagnosis
from workbench.rig.diagnosis import DiagnosisSettings
from workbench.rig.diagnosis import diagnose
from workbench.rig.clairvoyant import ClairvoyantResult
from workbench.rig.clairvoyant import clairvoyant_commands

__all__ = [
    "RigDescription",
    "build_rig",
    "load_rig",
    "RunLog",
    "read_run",
    "read_case",
    "write_run",
    "sidecar",
    "RunModel",
    "EFFECTS",
    "Effect",
    "parse_effect",
    "Noise",
    "RunSpec",
    "VirtualRigConfig",
    "load_virtual_rig",
    "simulate_case",
    "write_case",
    "RunSpectra",
    "Diagnosis",
    "DiagnosisSettings",
    "diagnose",
    "ClairvoyantResult",
    "clairvoyant_commands",
]
