"""The one output tail of the CLIs: ``--json PATH|-`` and the table.

Every subcommand that takes ``--json PATH|-`` ends the same way: the JSON and
any other outputs are staged and moved into place together (all or none,
:class:`~workbench.fileio.OutputSet`), then ``--json -`` writes the JSON to
stdout (the table, if any, to stderr) and otherwise the table goes to stdout.
"""

from __future__ import annotations

import json
import sys
from typing import Callable

from workbench.fileio import OutputSet

__all__ = ["emit", "json_text"]


def json_text(doc: dict, indent: int = 2) -> str:
    """``doc`` as the CLIs write it: ``json.dumps`` with ``indent``, and a final newline."""
    return json.dumps(doc, indent=indent) + "\n"


def emit(doc: dict, table: str | None, json_dest: str | None, *, indent: int = 2,
         stage: Callable[[OutputSet], None] | None = None, table_to_stderr: bool = True,
         table_with_json_file: bool = True) -> None:
    """Write a subcommand's result: its files and ``--json``, then the JSON or the table.

    Parameters
    ----------
    doc : dict
        The result, as JSON.
    table : str or None
        The human-readable result (``None``: none), printed with a final newline.
    json_dest : str or None
        ``--json``: a path (written atomically, with the other outputs), ``"-"``
        (stdout) or ``None``/``""`` (no JSON).
    indent : int
        JSON indentation.
    stage : callable, optional
        ``stage(out)`` stages the subcommand's other outputs in the same
        :class:`~workbench.fileio.OutputSet` as the JSON file, so that all of
        them are written or none.
    table_to_stderr : bool
        With ``--json -``, print the table to stderr (``False``: not at all).
    table_with_json_file : bool
        With ``--json PATH``, still print the table to stdout.

    Raises
    ------
    InputError
        From :class:`~workbench.fileio.OutputSet` (a path that cannot be
        written); nothing is written then.
    """
    text = json_text(doc, indent)
    to_file = bool(json_dest) and json_dest != "-"
    if stage is not None or to_file:
        with OutputSet() as out:
            if stage is not None:
                stage(out)
            if to_file:
                out.write_text(json_dest, text)
    if json_dest == "-":
        sys.stdout.write(text)
        if table is not None and table_to_stderr:
            print(table, file=sys.stderr)
    elif table is not None and (table_with_json_file or not to_file):
        print(table)
