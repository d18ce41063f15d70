"""Parameter files: TOML with one section per model, values with their units.

Format (the shipped ``data/gan2013_table3.toml`` is an example)::

    [meta]
    name = "paper"
    description = "..."

    [vertical]
    m1 = { value = 10.0, unit = "kg" }
    k1 = { value = 120123.3, unit = "N/m" }
    ...

    [fore_aft]
    cb = { value = 621.9, unit = "N*s/m" }
    ...

A bare number (``m1 = 10.0``) is read in the symbol's SI unit; a table must
state exactly that unit.  The ``fore_aft`` section may list the masses
``m1..m5`` it uses; where it does not, they come from the ``vertical`` section,
as in the paper, which shares the masses between the axes.

Studies name a parameter set by file path, or by ``paper`` (Table 3) or
``default`` (the project's own fitted set, the default everywhere downstream).
"""

from __future__ import annotations

import os
import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Mapping

from workbench.errors import InputError
from workbench.fileio import OutputSet, read_text
from workbench.validation import Table, positive_number
from workbench.human.fore_aft_extended import ExtendedForeAftParameters
from workbench.human.wan_schimmels import WanSchimmelsParameters
from workbench.human.parameters import MASS_SYMBOLS, UNITS, ForeAftParameters, VerticalParameters
from workbench.data_files import DATA_DIR

__all__ = [
    "ParameterFile",
    "PAPER_PARAMETER_FILE",
    "DEFAULT_PARAMETER_FILE",
    "WAN_SCHIMMELS_PARAMETER_FILE",
    "SECTIONS",
    "load_parameter_file",
    "resolve_parameter_file",
    "format_parameter_file",
    "write_parameter_file",
    "read_quantity",
]

#: Table 3 of the paper.
PAPER_PARAMETER_FILE = DATA_DIR / "gan2013_table3.toml"
#: The project's own fitted set (written by ``workbench fit``; see README).
DEFAULT_PARAMETER_FILE = DATA_DIR / "workbench_fitted.toml"
#: The comparison model of Wan & Schimmels (1995).
WAN_SCHIMMELS_PARAMETER_FILE = DATA_DIR / "wan_schimmels_1995.toml"

#: Section name -> parameter class.  Extended models register here.
SECTIONS: dict[str, type] = {
    "vertical": VerticalParameters,
    "fore_aft": ForeAftParameters,
    "fore_aft_extended": ExtendedForeAftParameters,
    "wan_schimmels": WanSchimmelsParameters,
}

#: Sections whose masses m1..m5 may be shared from the vertical section.
_SHARES_MASSES = ("fore_aft", "fore_aft_extended")


@dataclass(frozen=True)
class ParameterFile:
    """The parameter sets read from one file."""

    path: str
    """Where the sets came from."""
    meta: dict[str, Any] = field(default_factory=dict)
    """The ``[meta]`` table: name, description, provenance."""
    sets: dict[str, Any] = field(default_factory=dict)
    """Section name -> validated parameter object."""

    @property
    def vertical(self) -> VerticalParameters | None:
        """The vertical set, if the file has one."""
        return self.sets.get("vertical")

    @property
    def fore_aft(self) -> ForeAftParameters | None:
        """The fore-and-aft set, if the file has one."""
        return self.sets.get("fore_aft")

    def require(self, section: str):
        """The set of ``section``, or an InputError naming the file."""
        if section not in self.sets:
            raise InputError(f"{self.path}: no [{section}] section")
        return self.sets[section]


def _unit_for(cls: type, key: str) -> str | None:
    units = getattr(cls, "UNITS", UNITS)
    return units.get(key)


def read_quantity(path: Path, section: str, key: str, raw: Any, unit: str | None,
                  *, allow_zero: bool = False) -> float:
    """One value of a parameter-like file: a number, or ``{ value = ..., unit = "..." }``.

    The unit, when given, must be ``unit``; the value must be finite and positive
    (or zero, with ``allow_zero``).  Errors name the file, the section and the key.
    """
    where = f"{path}: [{section}] {key}"
    if isinstance(raw, dict):
        Table(raw, where, keys=("value", "unit"))
        if "value" not in raw:
            raise InputError(f"{where}: missing 'value'")
        if "unit" in raw and unit is not None and raw["unit"] != unit:
            raise InputError(f"{where}: unit must be '{unit}', got '{raw['unit']}'")
        raw = raw["value"]
    return positive_number(f"{path}: [{section}]", key, raw, unit or "", allow_zero=allow_zero)


def load_parameter_file(path: str | os.PathLike) -> ParameterFile:
    """Read and validate a parameter file.

    Raises
    ------
    InputError
        Unreadable file or bad TOML; an unknown section or key; a missing key; a
        value that is not a finite positive number or has the wrong unit.  The
        message names the file, the section and the key.
    """
    path = Path(path)
    try:
        doc = tomllib.loads(read_text(path))
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not valid TOML ({exc})") from None

    Table(doc, path, "top level", keys=("meta",) + tuple(SECTIONS))
    values: dict[str, dict[str, float]] = {}
    for section, cls in SECTIONS.items():
        table = doc.get(section)
        if table is None:
            continue
        if not isinstance(table, dict):
            raise InputError(f"{path}: '{section}' must be a table")
        values[section] = {k: read_quantity(path, section, k, v, _unit_for(cls, k)) for k, v in table.items()}
    # Masses not listed with the fore-and-aft set are shared from the vertical set.
    for section in _SHARES_MASSES:
        cls = SECTIONS[section]
        if section not in values:
            continue
        needs = [f.name for f in fields(cls) if f.name in MASS_SYMBOLS and f.name not in values[section]]
        if needs:
            if "vertical" not in values:
                raise InputError(f"{path}: [{section}] missing key '{needs[0]}' "
                                 f"(and no [vertical] section to share the masses from)")
            values[section].update({m: values["vertical"][m] for m in needs if m in values["vertical"]})
    sets = {s: SECTIONS[s].from_mapping(v, source=f"{path}: [{s}]") for s, v in values.items()}
    meta = doc.get("meta", {})
    if not isinstance(meta, dict):
        raise InputError(f"{path}: 'meta' must be a table")
    return ParameterFile(path=str(path), meta=dict(meta), sets=sets)


def resolve_parameter_file(spec: str | os.PathLike) -> ParameterFile:
    """``'paper'`` (Table 3), ``'default'`` (the project's fit) or a file path."""
    if str(spec) == "paper":
        return load_parameter_file(PAPER_PARAMETER_FILE)
    if str(spec) == "default":
        return load_parameter_file(DEFAULT_PARAMETER_FILE)
    return load_parameter_file(spec)


def _toml_string(text: str) -> str:
    return '"' + str(text).replace("\\", "\\\\").replace('"', '\\"').replace("\n", " ") + '"'


def format_parameter_file(sets: Mapping[str, Any], meta: Mapping[str, Any] | None = None,
                          comments: list[str] | None = None) -> str:
    """TOML text for ``sets`` (section -> parameter object), in the shipped format."""
    lines = [f"# {c}" for c in (comments or [])]
    if meta:
        lines += ["", "[meta]"]
        for k, v in meta.items():
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                lines.append(f"{k} = {v!r}")
            else:
                lines.append(f"{k} = {_toml_string(v)}")
    for section, params in sets.items():
        cls = SECTIONS[section]
        lines += ["", f"[{section}]"]
        for k, v in params.as_dict().items():
            lines.append(f'{k} = {{ value = {float(v)!r}, unit = "{_unit_for(cls, k)}" }}')
    return "\n".join(lines).lstrip("\n") + "\n"


def write_parameter_file(path: str | os.PathLike, sets: Mapping[str, Any],
                         meta: Mapping[str, Any] | None = None, comments: list[str] | None = None) -> Path:
    """Write a parameter file atomically (staged beside ``path``, then moved into place).

    Raises
    ------
    InputError
        If ``path`` cannot be written (naming it and the reason); nothing is left behind.
    """
    text = format_parameter_file(sets, meta, comments)
    with OutputSet() as out:
        out.write_text(path, text)
    return Path(path)
