"""A rig's own description, and the nominal model it rebuilds.

The sim-to-real work compares a rig's measurements with the model of that rig.
A rig description is a small TOML file that names everything the nominal
plant is built from, so the same file rebuilds the same plant anywhere::

    [rig]
    name = "shaker-1"
    axis = "vertical"            # or "fore-aft"
    human = "default"            # "paper", "default", or a parameter file (relative to this file)
    controller_rate_hz = 1000

    [seat]                       # omit the table for a rigid frame on the floor
    ms = { value = 20.0, unit = "kg" }
    ks = { value = 6662.0, unit = "N/m" }
    cs = { value = 424.1, unit = "N*s/m" }
    stroke_limit_m = { value = 0.05, unit = "m" }
    # optional, vertical only: a controllable damper in place of cs (docs/semi-active.md)
    semi_active = { c_min_ns_per_m = 150.0, c_max_ns_per_m = 3000.0, time_constant_s = 0.015 }

    [cushion]                    # optional, vertical only
    mp = { value = 2.0, unit = "kg" }
    kc = { value = 36004.3, unit = "N/m" }
    cc = { value = 573.0, unit = "N*s/m" }

    [actuator]
    model = "delayed"            # "ideal", "first_order" or "delayed"
    bandwidth_hz = { value = 20.0, unit = "Hz" }
    delay_s = { value = 0.005, unit = "s" }
    pade_order = 3

Seat fields left out take the defaults of :mod:`workbench.seat.suspension`.  The plant is
:func:`workbench.seat.coupling.coupled_vertical_plant` (or the fore-and-aft one);
:meth:`RigDescription.simulation_settings` gives the simulator the rig's
controller rate and, for a plant built without the Padé approximant, the exact
actuator delay.
"""

from __future__ import annotations

import os
import tomllib
from dataclasses import dataclass, fields
from pathlib import Path

import control

from workbench.seat.actuator import Actuator, DelayedActuator, FirstOrderActuator, IdealActuator
from workbench.seat.coupling import coupled_fore_aft_plant, coupled_vertical_plant
from workbench.seat.semi_active import SemiActiveDamper
from workbench.defaults import AXES
from workbench.errors import InputError
from workbench.fileio import read_text
from workbench.naming import system_name
from workbench.human.parameter_files import read_quantity, resolve_parameter_file
from workbench.validation import Table, positive_number
from workbench.seat.suspension import RIGID, SEAT_UNITS, CushionParameters, ForeAftSeatParameters, VerticalSeatParameters

__all__ = [
    "RigDescription",
    "build_rig",
    "description_from_document",
    "load_rig",
]

_ACTUATORS = {"ideal": IdealActuator, "first_order": FirstOrderActuator, "delayed": DelayedActuator}
_ACTUATOR_UNITS = {"bandwidth_hz": "Hz", "delay_s": "s"}
_RIG_KEYS = {"name", "axis", "human", "controller_rate_hz"}


@dataclass(frozen=True)
class RigDescription:
    """Everything the nominal plant of a rig is built from."""

    name: str
    """The rig's name."""
    axis: str
    """``'vertical'`` or ``'fore-aft'``."""
    human: object
    """The human parameter set (VerticalParameters or ForeAftParameters)."""
    human_source: str
    """Where the human set came from (``paper``, ``default`` or a file path)."""
    seat: object
    """Seat parameters, or ``"rigid"``."""
    cushion: CushionParameters | None
    """Optional cushion (vertical only)."""
    actuator: Actuator
    """The actuator model."""
    controller_rate_hz: float
    """Rate the rig's controller runs at, Hz."""
    source: str
    """The description file."""
    semi_active: SemiActiveDamper | None = None
    """The seat's controllable damper (``[seat] semi_active``), or None.  With it the seat's
    fixed damper ``cs`` is the passive runs' and the truth's linear part has ``c_min``
    (:meth:`workbench.rig.model.RunModel.from_rig`)."""

    def nominal_plant(self, *, pade: bool = True, input: str = "acceleration") -> control.LinearICSystem:
        """The coupled seat-actuator-human plant this rig's description defines.

        Parameters
        ----------
        pade : bool
            Approximate the actuator delay by its Padé form (for frequency
            responses and controller design); ``False`` leaves the delay to the
            simulator (see :meth:`simulation_settings`).
        input : {'acceleration', 'displacement'}
            Floor input form.
        """
        # The rig name is a label (dots, spaces, accents); python-control gets a valid name for it.
        name = system_name(self.name, "nominal")
        if self.axis == "vertical":
            return coupled_vertical_plant(self.human, self.seat, self.actuator, input,
                                          cushion=self.cushion, pade=pade, name=name)
        return coupled_fore_aft_plant(self.human, self.seat, self.actuator, input, pade=pade, name=name)

    def simulation_settings(self, *, exact_delay: bool = True):
        """Simulator settings: the rig's controller rate and, if asked, the exact actuator delay.

        Use ``exact_delay=True`` with ``nominal_plant(pade=False)``.
        """
        from workbench.simulation.simulator import SimulationSettings

        delay = getattr(self.actuator, "delay_s", 0.0) if exact_delay else 0.0
        return SimulationSettings(controller_rate_hz=self.controller_rate_hz, actuator_delay_s=delay,
                                  plant_description=f"{self.name} ({self.source})")


def _table(doc: dict, path: Path, name: str) -> dict | None:
    table = doc.get(name)
    if table is not None and not isinstance(table, dict):
        raise InputError(f"{path}: '{name}' must be a table")
    return table


def _values(path: Path, section: str, table: dict, cls, units: dict[str, str]) -> dict:
    Table(table, path, section, keys=[f.name for f in fields(cls)])
    return {k: read_quantity(path, section, k, v, units.get(k)) for k, v in table.items()}


def _build(path: Path, section: str, cls, values: dict):
    """``cls(**values)`` with its validation errors prefixed by the file and section."""
    try:
        return cls(**values)
    except InputError as exc:
        raise InputError(f"{path}: [{section}] {exc}") from None


def build_rig(*, name: str, axis: str, human, human_source: str, seat_values: dict | None,
              cushion_values: dict | None, actuator_model: str, actuator_values: dict,
              controller_rate_hz: float, source: str, where: str,
              semi_active: SemiActiveDamper | None = None) -> RigDescription:
    """The one code path from validated numbers to a :class:`RigDescription`.

    Both the TOML rig description (:func:`load_rig`) and a rig log's JSON
    sidecar (:mod:`workbench.rig.log`) call this, so the same numbers always
    build the same nominal plant.

    Parameters
    ----------
    name, axis : str
        Rig name; ``'vertical'`` or ``'fore-aft'``.
    human : VerticalParameters, ForeAftParameters or str
        A parameter set, or a spec for :func:`resolve_parameter_file`.
    human_source : str
        Where the set came from (for reports).
    seat_values : dict or None
        Seat fields (``ms, ks, cs, stroke_limit_m``) in SI; ``None`` is a rigid frame.
    cushion_values : dict or None
        Cushion fields (vertical only).
    actuator_model : {'ideal', 'first_order', 'delayed'}
    actuator_values : dict
        The actuator's fields in SI (``bandwidth_hz``, ``delay_s``, ``pade_order``).
    controller_rate_hz : float
    source : str
        The file the description came from.
    where : str
        Prefix of error messages (the file).
    semi_active : SemiActiveDamper, optional
        The seat's controllable damper (vertical suspended seats only).

    Raises
    ------
    InputError
        An unknown axis, actuator model or field, a bad value, a cushion on a
        fore-and-aft rig.
    """
    path = where
    if axis not in AXES:
        raise InputError(f"{path}: axis must be one of {', '.join(AXES)}, got {axis!r}")
    section = "vertical" if axis == "vertical" else "fore_aft"
    if isinstance(human, (str, os.PathLike)):
        human = resolve_parameter_file(human).require(section)
    seat_cls = VerticalSeatParameters if axis == "vertical" else ForeAftSeatParameters
    seat = RIGID if seat_values is None else _build(path, "seat", seat_cls, seat_values)
    cushion = None
    if cushion_values is not None:
        if axis != "vertical":
            raise InputError(f"{path}: [cushion] applies to a vertical rig only")
        cushion = _build(path, "cushion", CushionParameters, cushion_values)
    if actuator_model not in _ACTUATORS:
        raise InputError(f"{path}: [actuator] model must be one of {', '.join(_ACTUATORS)}, got {actuator_model!r}")
    cls = _ACTUATORS[actuator_model]
    Table(actuator_values, path, "actuator", keys=["model"] + [f.name for f in fields(cls)])
    actuator = _build(path, "actuator", cls, dict(actuator_values))
    rate = positive_number(f"{path}: [rig]", "controller_rate_hz", controller_rate_hz, "Hz")
    if semi_active is not None and (axis != "vertical" or seat == RIGID):
        raise InputError(f"{path}: [seat] semi_active needs a vertical suspended seat")
    return RigDescription(name=str(name), axis=axis, human=human, human_source=str(human_source),
                          seat=seat, cushion=cushion, actuator=actuator, controller_rate_hz=rate,
                          source=str(source), semi_active=semi_active)


def description_from_document(doc: dict, path: Path, *, extra_sections: tuple[str, ...] = ()) -> RigDescription:
    """A rig description from a parsed TOML document (the sections of the module docstring).

    Parameters
    ----------
    doc : dict
        The parsed TOML.
    path : Path
        The file (for messages and relative human paths).
    extra_sections : tuple of str
        Further top-level sections the caller reads itself (e.g. ``virtual``).
    """
    Table(doc, path, "top level", keys=("rig", "seat", "cushion", "actuator") + tuple(extra_sections))
    rig = _table(doc, path, "rig")
    if rig is None:
        raise InputError(f"{path}: missing section [rig]")
    Table(rig, path, "rig", keys=sorted(_RIG_KEYS))
    axis = rig.get("axis", "vertical")
    if axis not in AXES:
        raise InputError(f"{path}: [rig] axis must be one of {', '.join(AXES)}, got {axis!r}")
    human_spec = str(rig.get("human", "default"))
    if human_spec not in ("paper", "default") and not Path(human_spec).is_absolute():
        human_spec = str(path.parent / human_spec)
    rate = read_quantity(path, "rig", "controller_rate_hz", rig.get("controller_rate_hz", 1000.0), "Hz")

    seat_cls = VerticalSeatParameters if axis == "vertical" else ForeAftSeatParameters
    seat_table = _table(doc, path, "seat")
    semi_active = None
    if seat_table is not None and "semi_active" in seat_table:
        seat_table = dict(seat_table)
        semi_active = SemiActiveDamper.from_table(seat_table.pop("semi_active"), f"{path}: [seat] semi_active")
    seat_values = None if seat_table is None else _values(path, "seat", seat_table, seat_cls, SEAT_UNITS)
    cushion_table = _table(doc, path, "cushion")
    cushion_values = None
    if cushion_table is not None:
        if axis != "vertical":
            raise InputError(f"{path}: [cushion] applies to a vertical rig only")
        cushion_values = _values(path, "cushion", cushion_table, CushionParameters, SEAT_UNITS)

    act_table = dict(_table(doc, path, "actuator") or {"model": "ideal"})
    model = act_table.pop("model", "ideal")
    values = {}
    for k, v in act_table.items():
        if k == "pade_order":
            values[k] = v  # validated (integer 1..10) by DelayedActuator
        elif k in _ACTUATOR_UNITS:
            values[k] = read_quantity(path, "actuator", k, v, _ACTUATOR_UNITS.get(k), allow_zero=k == "delay_s")
        else:
            values[k] = v  # build_rig names the unknown key
    return build_rig(name=str(rig.get("name", path.stem)), axis=axis, human=human_spec, human_source=human_spec,
                     seat_values=seat_values, cushion_values=cushion_values, actuator_model=model,
                     actuator_values=values, controller_rate_hz=rate, source=str(path), where=str(path),
                     semi_active=semi_active)


def load_rig(path: str | os.PathLike) -> RigDescription:
    """Read and validate a rig description (format in the module docstring).

    Raises
    ------
    InputError
        Bad TOML, an unknown section, key, axis or actuator model, a value that is
        not a finite positive number or has the wrong unit, a cushion on a
        fore-and-aft rig, or a human parameter file that cannot be read.
    """
    path = Path(path)
    try:
        doc = tomllib.loads(read_text(path))
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not valid TOML ({exc})") from None
    return description_from_document(doc, path)
