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
from workbench.plugins import command_modules

__all__ = ["main", "build_parser"]

# Subcommand modules under workbench.cli, in help order.
SUBCOMMANDS = (
    "fit",
    "iso",
    "seat",
    "study",
    "rig",
    "diagnose",
)


class _Parser(argparse.ArgumentParser):
    """argparse exits with status 2 on usage errors already; keep it one line."""

    def error(self, message: str):  # noqa: D401 - argparse API
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """Build the top-level parser with every available subcommand."""
    parser = _Parser(prog="workbench", description="Active seat-suspension control design workbench: "
                     "seated-human models, ISO 2631-1 evaluation, seat design and simulation.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in SUBCOMMANDS:
        try:
            module = importlib.import_module(f"{__package__}.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"{__package__}.{name}":
                continue  # subcommand not built yet
            raise
        module.add_parser(sub)
    for module in command_modules():  # subcommands of packages built on the workbench
        module.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit status (0 ok, 2 bad input)."""
    parser = build_parser()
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
