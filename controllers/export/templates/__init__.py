"""The C text of every export, as template files of this folder, filled by :func:`render` (issue 24).

A template is a file of this folder (package data: it ships in the wheel).  Its syntax, all of it:

``@NAME@``
    A field (``NAME``: an upper-case letter, then upper-case letters, digits and ``_``), replaced by
    ``str(values["NAME"])``.  A field's value must not be a ``bool``.
``@IF NAME@`` ... ``@END NAME@``
    A block, kept when ``values["NAME"]`` is ``True`` and dropped when it is ``False`` (a condition's
    value must be a ``bool``).  ``@IFNOT NAME@`` ... ``@END NAME@`` is the reverse.  A tag that is
    alone on its line, from its first column, is removed with that line's newline, so a block of whole
    lines leaves no blank line behind; a tag inside a line (``@IF X@    call();@END X@``) removes only
    itself, so a dropped one-line block leaves its empty line.  Blocks of different names nest; a block
    does not nest inside one of its own name.

:func:`render` refuses, with :class:`TemplateError` naming the template and the names, a field left
without a value, a condition without a value, a value that names no field or condition of the template,
a condition that is not a ``bool`` (or a field that is) and an unbalanced tag: a template and the code
that fills it cannot drift apart silently.  A field inside a dropped block needs no value (and may be
given one).  Nothing else is special: C's own text (``#``, ``{}``, ``%``, ``$``) passes unchanged.
"""

from __future__ import annotations

import re
from importlib import resources

__all__ = ["TemplateError", "conditions", "fields", "render", "render_text"]

_NAME = r"[A-Z][A-Z0-9_]*"
_FIELD = re.compile(rf"@({_NAME})@")
_TAG = re.compile(rf"@(IF|IFNOT|END) ({_NAME})@")
#: A tag alone on its line: its newline goes with it.
_LINE_TAG = re.compile(rf"^(@(?:IF|IFNOT|END) {_NAME}@)\n", re.M)
_BLOCK = re.compile(rf"@(IF|IFNOT) ({_NAME})@(.*?)@END \2@", re.S)


class TemplateError(KeyError):
    """A template and its values do not match (a programming error, not bad input)."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


def _text(name: str) -> str:
    return (resources.files("controllers.export.templates") / name).read_text(encoding="utf-8")


def fields(name: str) -> set[str]:
    """The field names (``@NAME@``) template ``name`` holds, inside blocks or not.

    Parameters
    ----------
    name : str
        A file of ``controllers/export/templates``.

    Returns
    -------
    set of str
    """
    return set(_FIELD.findall(_text(name)))


def conditions(name: str) -> set[str]:
    """The condition names (``@IF NAME@``, ``@IFNOT NAME@``) template ``name`` holds, as :func:`fields`."""
    return {n for kind, n in _TAG.findall(_text(name)) if kind != "END"}


def render(name: str, **values) -> str:
    """Template ``name`` (a file of ``controllers/export/templates``) filled: :func:`render_text` of its text.

    ``values``: one ``bool`` per condition and one value per field of the template (a field inside a
    dropped block may be left out), and nothing else; :class:`TemplateError` otherwise.
    """
    return render_text(_text(name), name, values)


def render_text(text: str, source: str, values: dict) -> str:
    """A template's text with its blocks resolved and every remaining ``@FIELD@`` replaced by its value.

    Parameters
    ----------
    text : str
        The template.
    source : str
        Its name, for the messages.
    values : dict
        One ``bool`` per condition and one value per field of the template (a field inside a dropped
        block may be left out), and nothing else.

    Returns
    -------
    str

    Raises
    ------
    TemplateError
        A field or condition without a value, a value for no field or condition, a condition that is
        not a ``bool`` or a field that is, an unbalanced tag or a block inside one of its own name.
    """
    name = source
    all_fields = set(_FIELD.findall(text))
    conds = {n for kind, n in _TAG.findall(text) if kind != "END"}
    extra, missing_conds = set(values) - all_fields - conds, conds - set(values)
    if extra or missing_conds:
        raise TemplateError(f"template {name}: fields without a value {sorted((all_fields | conds) - set(values))}, "
                            f"values for no field {sorted(extra)}")
    not_bool = sorted(n for n in conds if not isinstance(values[n], bool))
    if not_bool:
        raise TemplateError(f"template {name}: conditions {not_bool} take True or False")
    open_blocks: list[str] = []
    for tag in _TAG.finditer(text):
        kind, cond = tag.groups()
        if kind != "END" and cond in open_blocks:
            raise TemplateError(f"template {name}: {tag.group(0)} inside a block of its own name")
        if kind != "END":
            open_blocks.append(cond)
        elif not open_blocks or open_blocks.pop() != cond:
            raise TemplateError(f"template {name}: unbalanced tag {tag.group(0)}")
    if open_blocks:
        raise TemplateError(f"template {name}: unbalanced tag @IF {open_blocks[-1]}@ (no @END {open_blocks[-1]}@)")
    text = _LINE_TAG.sub(r"\1", text)
    while True:
        text, count = _BLOCK.subn(lambda m: m.group(3) if values[m.group(2)] == (m.group(1) == "IF") else "", text)
        if not count:
            break
    wanted = set(_FIELD.findall(text))
    missing = wanted - set(values)
    if missing:
        raise TemplateError(f"template {name}: fields without a value {sorted(missing)}, values for no field []")
    bools = sorted(n for n in wanted if isinstance(values[n], bool))
    if bools:
        raise TemplateError(f"template {name}: fields {bools} are given a bool (a condition's value)")
    return _FIELD.sub(lambda m: str(values[m.group(1)]), text)
