"""Entry point of the ``workbench`` console script.

Each subcommand lives in its own module with two functions: ``add_parser(subparsers)``
registers its arguments and ``run(args) -> int`` does the work by calling library
functions.  Bad input raises :class:`workbench.errors.InputError`, which becomes
a one-line ``error:`` message and exit status 2; so does any file-system error
(``OSError``) that escapes a command.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from workbench.errors import InputError
from workbench.plugins import command_module, command_names

__all__ = ["main", "build_parser"]

#: Subcommand modules under workbench.cli, in help order, with the one-line help each registers: kept
#: here so that ``workbench --help`` lists them without importing any (a subcommand's module, and the
#: fitting, python-control, CasADi ... it needs, is imported only when that subcommand runs).
SUBCOMMANDS = {
    "fit": "fit the seated-human model to the paper's tables, or evaluate a parameter set",
    "iso": "ISO 2631-1 evaluation of acceleration signals",
    "seat": "passive-seat baseline and reference Bode plots",
    "study": "controller design studies and their reports",
    "rig": "the virtual rig: record rig logs with unmodelled effects",
    "diagnose": "diagnose the sim-to-real gap of a case of rig logs",
}


class _Parser(argparse.ArgumentParser):
    """argparse exits with status 2 on usage errors already; keep it one line, starting ``error:`` as every other
    bad input's line does (the command it is about after it)."""

    def error(self, message: str):  # noqa: D401 - argparse API
        self.exit(2, f"error: {self.prog}: {message}\n")


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """Build the top-level parser.

    Parameters
    ----------
    only : str, optional
        ``None`` (default): every subcommand in full.  A subcommand's name: that one in full and the
        others by name and help only, without importing them.  ``""``: every subcommand by name and
        help only (``workbench --help``).

    Returns
    -------
    argparse.ArgumentParser
    """
    parser = _Parser(prog="workbench", description="Active seat-suspension control design workbench: "
                     "seated-human models, ISO 2631-1 evaluation, seat design and simulation.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name, help_text in SUBCOMMANDS.items():
        if only is not None and name != only:
            sub.add_parser(name, help=help_text)
            continue
        try:
            module = importlib.import_module(f"{__package__}.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"{__package__}.{name}":
                continue  # subcommand not built yet
            raise
        module.add_parser(sub)
    for name, where in command_names().items():  # subcommands of packages built on the workbench
        if only is not None and name != only:
            sub.add_parser(name, help=f"(from {where})")
        else:
            command_module(name).add_parser(sub)
    return parser


def _command_of(argv: list[str]) -> str:
    """The subcommand ``argv`` names (its first word that is not an option), or ``""``."""
    return next((a for a in argv if not a.startswith("-")), "")


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit status (0 ok, 2 bad input)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(only=_command_of(argv))
    args = parser.parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into e.g. `head`: not an error of ours
        sys.stderr.close()
        return 0
    except OSError as exc:
        # A write or read the file layer did not turn into an InputError: still one line, no traceback.
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"error: {where}{exc.strerror or exc.__class__.__name__}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
