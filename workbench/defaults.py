"""Names and default values the command line's help states, in a module that imports nothing.

``workbench control --help`` and the other parsers read them here so that building a parser imports
no numerical package (issue 24: a subcommand's dependencies are imported only when it runs); the
modules that use them (:mod:`workbench.seat.design_context`, :mod:`workbench.rig.description`,
:mod:`workbench.study.schema`, :mod:`controllers.mpc`) take them from here, so each is written once.
"""

from __future__ import annotations

__all__ = ["AXES", "CONTROLLER_RATE_HZ"]

#: Axes a design context, a rig and a study can describe.
AXES = ("vertical", "fore-aft")

#: A study's default controller and simulation rate (``StudySpec.controller_rate_hz``), Hz; also the MPC
#: families' declared rate (:data:`controllers.mpc.DEFAULT_RATE_HZ`), so that the MPC's unconstrained law,
#: Kalman filter and end-stop guard are the LQG's exactly.
CONTROLLER_RATE_HZ = 500.0
