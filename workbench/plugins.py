"""Entry points through which packages built on the workbench plug into it.

The controllers build on the workbench, never the reverse, yet the CLI offers
``workbench control ...`` and the studies design controllers by name.  Both
reach the controllers through entry points declared in ``pyproject.toml``, so
no module under ``workbench/`` imports them:

* ``seat_workbench.commands``: each entry is a module with
  ``add_parser(subparsers)`` (which sets ``run`` as the parser default), like
  the modules of :mod:`workbench.cli`;
* ``seat_workbench.controllers``: each entry is a controller family's factory,
  looked up by the name a study file uses.
"""

from __future__ import annotations

from importlib import metadata

from workbench.errors import InputError

__all__ = [
    "COMMANDS_GROUP",
    "CONTROLLERS_GROUP",
    "command_modules",
    "controller_factory",
    "controller_names",
]

COMMANDS_GROUP = "seat_workbench.commands"
CONTROLLERS_GROUP = "seat_workbench.controllers"


def _entries(group: str) -> dict[str, metadata.EntryPoint]:
    return {ep.name: ep for ep in metadata.entry_points(group=group)}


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
