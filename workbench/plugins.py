"""Entry points through which packages built on the workbench plug into it.

The controllers build on the workbench, never the reverse, yet the CLI offers
``workbench control ...`` and the studies design controllers by name.  Both
reach the controllers through entry points declared in ``pyproject.toml``, so
no module under ``workbench/`` imports them:

* ``seat_workbench.commands``: each entry is a module with
  ``add_parser(subparsers)`` (which sets ``run`` as the parser default), like
  the modules of :mod:`workbench.cli`;
* ``seat_workbench.controllers``: each entry is a controller family's factory,
  looked up by the name a study file uses.  A factory is called as
  ``factory(context, **options)`` with a
  :class:`~workbench.seat.design_context.DesignContext` and the design
  options a study file gives (unknown options raise ``InputError``), and
  returns an object the simulator accepts (``reset``, ``step``,
  ``measurement_names``, ``sample_time_s``; optionally ``linear_law()``).
  A factory declares the options it takes as ``factory.option_names`` (a
  tuple of names; ``controllers.base.declare_options`` sets it), so a study's
  options are checked when the file is loaded, before any case runs; a
  factory without it is checked only when it designs;
* ``seat_workbench.analyses``: named analyses of a design context that the
  controllers provide, e.g. ``front``: ``front(context, n_points=...)`` returns
  the full-information LQR front as a list of points
  ``{"stroke_rms_m", "head_aw_mps2", "seat_value", "force_rms_n"}`` in order of
  growing stroke; ``margins``: ``margins(plant, law, measurement_names,
  rate_hz)`` returns a linear law's gain, phase and delay margins and
  sensitivity peak at the actuator input (the study report's ``margins``).
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from importlib import metadata

from workbench.errors import InputError

__all__ = [
    "ANALYSES_GROUP",
    "COMMANDS_GROUP",
    "CONTROLLERS_GROUP",
    "analysis",
    "command_module",
    "command_modules",
    "command_names",
    "check_controller_options",
    "controller_factory",
    "controller_names",
]

COMMANDS_GROUP = "seat_workbench.commands"
CONTROLLERS_GROUP = "seat_workbench.controllers"
ANALYSES_GROUP = "seat_workbench.analyses"


def _entries(group: str) -> dict[str, metadata.EntryPoint]:
    return dict(_entry_points(group))


@functools.lru_cache(maxsize=None)
def _entry_points(group: str) -> tuple[tuple[str, metadata.EntryPoint], ...]:
    # Read once per process: metadata.entry_points scans every installed distribution (about 24 ms
    # a call on the 2-core machine, and a study asks once per design), and what is installed does
    # not change while the process runs.
    return tuple((ep.name, ep) for ep in metadata.entry_points(group=group))


def command_names() -> dict[str, str]:
    """The packages' CLI subcommands without importing them: entry-point name -> its module, in name order.

    An entry point's name is the subcommand it registers (``control = "controllers.cli"``), so the
    CLI can list it in ``workbench --help`` and import it only when it runs.

    Returns
    -------
    dict of str to str
    """
    return {name: ep.value for name, ep in sorted(_entries(COMMANDS_GROUP).items())}


def command_module(name: str):
    """The module behind one CLI subcommand of a package (:func:`command_names`), imported now.

    Returns
    -------
    module
        It has ``add_parser(subparsers)``.
    """
    return _entries(COMMANDS_GROUP)[name].load()


def command_modules() -> list:
    """Modules that add CLI subcommands, in name order.

    Returns
    -------
    list of module
        Each has ``add_parser(subparsers)``.
    """
    return [ep.load() for _, ep in sorted(_entries(COMMANDS_GROUP).items())]


def controller_names() -> list[str]:
    """Names of the installed controller families, sorted.

    Returns
    -------
    list of str
    """
    return sorted(_entries(CONTROLLERS_GROUP))


def controller_factory(name: str):
    """The factory registered under ``name``.

    Parameters
    ----------
    name : str
        A controller family's name, as a study file spells it.

    Returns
    -------
    callable
        What the entry point names.

    Raises
    ------
    InputError
        If no installed package registers that name.
    """
    entries = _entries(CONTROLLERS_GROUP)
    if name not in entries:
        known = ", ".join(sorted(entries)) or "none installed"
        raise InputError(f"unknown controller '{name}' (known: {known})")
    return entries[name].load()


def check_controller_options(family: str, options, owner: str) -> None:
    """Refuse options that the family's factory does not declare.

    Parameters
    ----------
    family : str
        A controller family's name.
    options : mapping or iterable of str
        The options given (a mapping: their values' types are checked against the family's declared
        ``option_specs`` too), or their names.
    owner : str
        Prefix of the message (e.g. ``"study.toml: controller 'lqg-a'"``).

    Raises
    ------
    InputError
        For an unknown family, an option outside the factory's
        ``option_names`` (the message lists the known ones), or a value of
        the wrong type for its declared option.  A factory that
        declares no ``option_names`` is not checked here.
    """
    try:
        factory = controller_factory(family)
    except InputError as exc:
        raise InputError(f"{owner}: {exc}") from None
    known = getattr(factory, "option_names", None)
    if known is None:
        return
    unknown = sorted(set(options) - set(known))
    if unknown:
        raise InputError(f"{owner} ({family}): unknown option{'s' if len(unknown) > 1 else ''} "
                         f"{', '.join(repr(u) for u in unknown)} (known: {', '.join(known) or 'none'})")
    if not isinstance(options, Mapping):
        return  # names only: no values to check
    specs = getattr(factory, "option_specs", None) or {}
    for key, value in options.items():
        # the declared type only: a value of the wrong type failed at design time, its cases "failed"; a declared
        # range is the tuner's, and a value's own validity its factory's to judge
        spec = specs.get(key)
        check = _OPTION_TYPE_CHECKS.get(getattr(spec, "type", None))
        if check is not None and not check(value):
            raise InputError(f"{owner} ({family}): option {key!r} must be a {spec.type}, got {value!r}")


#: What a declared option's type takes (``controllers.base.OptionSpec.type``); a bool is no number.
_OPTION_TYPE_CHECKS = {"float": lambda v: isinstance(v, (int, float)) and not isinstance(v, bool),
                       "int": lambda v: isinstance(v, int) and not isinstance(v, bool),
                       "bool": lambda v: isinstance(v, bool), "str": lambda v: isinstance(v, str)}


def analysis(name: str):
    """The analysis registered under ``name`` (e.g. ``"front"``).

    Parameters
    ----------
    name : str

    Returns
    -------
    callable

    Raises
    ------
    InputError
        If no installed package registers it.
    """
    entries = _entries(ANALYSES_GROUP)
    if name not in entries:
        raise InputError(f"no installed package provides the '{name}' analysis "
                         f"(is the controllers package installed? pip install -e .)")
    return entries[name].load()
