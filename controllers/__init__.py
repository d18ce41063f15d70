"""Controllers: one module per controller family behind one interface.

The layers, each importing only those below it (tests/test_controllers_imports.py):
``riccati`` (Riccati solves and their checks) and ``filters`` (shaping and
weighting filters) at the bottom; ``design_model``, ``options``, ``base``,
``linear``; ``observer`` (Kalman filter, compensator, ``ObserverDesign``);
the families ``passive``, ``skyhook``, ``lqr``, ``lqg``, ``mpc`` (with
``mpc_casadi``, ``mpc_osqp``) and the semi-active ``semi_*`` on top.

The package exports its public API only (``__all__``, docs/controllers.md
"Modules"): the controller contract (:class:`Controller` and its capability
Protocols), the controller classes a user builds or checks for, the family
factories ``design_*`` (the ``seat_workbench.controllers`` entry points), the
design context, model and cost weights, the shaping filters a user passes to
:func:`design_model`, and the front.  Everything else (Riccati solves, the
Kalman filter, the condensed QP, filter synthesis) is imported from its
module, e.g. ``from controllers.observer import kalman_gain``.

The names are imported on first use (PEP 562), not with the package: ``controllers.cli`` is the
``workbench control`` subcommand, and building its parser for ``--help`` must not import python-control,
CasADi, OSQP and Numba (issue 24).  ``from controllers import design_lqg`` works as before.
"""

from __future__ import annotations

import importlib
import sys
import types

#: Each public name and where it is defined (a module of this package, or of the workbench below it);
#: ``__all__`` is its keys.
_SOURCES = {
    # the contract
    "STATE": ".base",
    "LinearLaw": "workbench.simulation.interface",
    "Controller": ".base",
    "SampledController": ".base",
    "LinearLawProvider": ".base",
    "SmallSignalProvider": ".base",
    "FallbackCounter": ".base",
    "CommandDeclarer": ".base",
    "Named": ".base",
    "Guarded": ".base",
    "declare_options": ".base",
    # controller classes
    "LinearController": ".linear",
    "StateFeedback": ".linear",
    "ZeroForce": ".passive",
    "Skyhook": ".skyhook",
    "MpcController": ".mpc",
    "CasadiQpMpc": ".mpc_casadi",
    "CasadiNlpMpc": ".mpc_casadi",
    "OsqpMpc": ".mpc_osqp",
    "SemiActiveController": ".semi_base",
    # the families' factories (the seat_workbench.controllers entry points)
    "design_passive": ".passive",
    "design_skyhook": ".skyhook",
    "design_lqr": ".lqr",
    "design_lqg": ".lqg",
    "design_mpc_casadi": ".mpc_casadi",
    "design_mpc_casadi_nlp": ".mpc_casadi",
    "design_mpc_osqp": ".mpc_osqp",
    "design_semi_skyhook": ".semi_skyhook",
    "design_semi_add": ".semi_add",
    "design_semi_clipped_lqg": ".semi_clipped_lqg",
    "design_semi_mpc": ".semi_mpc",
    # what a design is built from
    "DesignContext": "workbench.seat.design_context",
    "DesignModel": ".design_model",
    "CostWeights": ".design_model",
    "design_model": ".design_model",
    "fit_shaping_filter": ".filters",
    "iso7096_shaping_filter": ".filters",
    "shaping_filter_from_record": ".filters",
    "front": ".front",
}

__all__ = list(_SOURCES)


def __getattr__(name: str):
    """Import a public name from its module on first use, and keep it."""
    source = _SOURCES.get(name)
    if source is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(source, __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))


class _Package(types.ModuleType):
    """The package module, which keeps its exported ``front`` function when the submodule
    ``controllers.front`` is imported (the import system would bind the package's ``front`` to the
    submodule, as the eager imports this package used to make rebound it to the function)."""

    def __setattr__(self, name: str, value) -> None:
        if (name in _SOURCES and isinstance(value, types.ModuleType)
                and value.__name__ == f"{__name__}.{name}"):
            return  # the submodule stays reachable as sys.modules[f"controllers.{name}"]
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package
