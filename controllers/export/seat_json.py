"""The seat-controller JSON format (version 1): a linear law a rig runs without the project.

::

    {"format": "seat-controller", "version": 1, "family": "lqg", "axis": "vertical",
     "sample_time_s": 0.002, "measurements": ["floor_acc", "seat_acc", "stroke"],
     "force_limit_n": 1000.0, "measurement_offsets": [0.0, 0.0, 0.0],
     "A": [[...]], "B": [[...]], "C": [[...]], "D": [[...]], "E": [[...]],
     "design": {"occupant": ..., "seat": ..., "input": "EM1", "options": {...}, "provenance": {...}}}

From ``x = 0``, every ``sample_time_s``, on ``y`` minus ``measurement_offsets``: ``u = C x + D y``; the command is
``clip(u, -force_limit_n, force_limit_n)``; then ``x <- A x + B y + E (command - u)``.
Shapes, with ``nx`` controller states and ``ny`` measurements: ``A`` is
``nx`` rows of ``nx``, ``B`` ``nx`` rows of ``ny``, ``C`` one row of ``nx``,
``D`` one row of ``ny``, ``E`` ``nx`` rows of one.  A static law (``nx = 0``:
the passive seat, a static gain) is written with no rows where a matrix has
``nx`` rows: ``"A": [], "B": [], "E": []``, and ``"C": [[]]``; nothing else
changes, and a reader that reshapes to ``(nx, nx)``, ``(nx, ny)``, ``(1, nx)``,
``(1, ny)``, ``(nx, 1)`` with ``nx`` the length of ``C``'s row handles it.  The
passive seat reads nothing: ``"measurements": [], "D": [[]]``.  Full text:
``docs/export.md``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

import numpy as np

from workbench.errors import InputError
from workbench.simulation.interface import COMMAND_DAMPER, LinearLaw, command_of, controller_name, linear_law_of
from workbench.rig.truth import SEAT_MEASUREMENTS, unmeasured_reading

from controllers.base import guard_of

__all__ = [
    "FORMAT",
    "VERSION",
    "DesignInfo",
    "export_limit_n",
    "dumps_seat_json",
    "exportable_law",
    "check_seat_measurements",
    "law_arrays",
    "to_seat_json",
]

#: The ``format`` and ``version`` a seat-controller file carries.
FORMAT = "seat-controller"
VERSION = 1


@dataclass(frozen=True)
class DesignInfo:
    """What the export records beside the law: how the controller was designed."""

    family: str
    """The controller family's entry-point name (``"lqg"``)."""
    axis: str
    """``"vertical"`` or ``"fore-aft"``."""
    force_limit_n: float
    """The design context's force limit, N: written when the law itself has none."""
    design: dict = field(default_factory=dict)
    """The ``design`` block: ``occupant``, ``seat``, ``input``, ``options``, ``provenance``."""


def _name(controller) -> str:
    return controller_name(controller)


def check_seat_measurements(controller) -> tuple[str, ...]:
    """The controller's ``measurement_names``, if a seat measures every one (:data:`SEAT_MEASUREMENTS`).

    Parameters
    ----------
    controller : object
        Anything with ``measurement_names`` (a linear law or an MPC).

    Returns
    -------
    tuple of str
        The names, in the controller's order.

    Raises
    ------
    InputError
        For the first name outside :data:`SEAT_MEASUREMENTS` (the
        full-information LQR's plant ``state``, the occupant's ``head_acc``),
        saying why and listing what a seat measures.
    """
    names = tuple(controller.measurement_names)
    what = unmeasured_reading(names)
    if what is not None:
        raise InputError(f"controller '{_name(controller)}' cannot be exported to a seat: it reads {what} "
                         f"(a seat measures {', '.join(SEAT_MEASUREMENTS)})")
    return names


def exportable_law(controller, allow_guard: bool = False) -> LinearLaw:
    """The controller's linear law, if a seat can run it.

    Parameters
    ----------
    controller : object
        A simulator-compatible controller.
    allow_guard : bool
        Accept a controller with an end-stop guard (:mod:`controllers.endstop`) and return its law
        without the guard (the C export writes the guard after it); the JSON refuses it.

    Returns
    -------
    LinearLaw

    Raises
    ------
    InputError
        If it reads something a seat cannot measure (anything outside
        :data:`SEAT_MEASUREMENTS`, e.g. the full-information LQR's plant
        ``state``; :func:`check_seat_measurements`), has no linear law (an
        MPC), or does not start from a zero state (the format's law starts
        from ``x = 0``).
    """
    name = _name(controller)
    if command_of(controller) == COMMAND_DAMPER:  # said as what it is, not as a JSON-or-MPC matter
        raise InputError(f"controller '{name}' commands a damper coefficient (a semi-active family): the export "
                         f"writes force laws only, as JSON or C (docs/export.md)")
    names = check_seat_measurements(controller)
    if guard_of(controller) is not None:
        if not allow_guard:
            raise InputError(f"controller '{name}' has the end-stop guard, a nonlinear law the version-1 JSON cannot "
                             f"carry: use --format c, or set the option endstop_guard = false")
        law = controller.small_signal_law()
    else:
        law = linear_law_of(controller)
    if law is None:
        if allow_guard:  # the C export's call: an MPC does not come here
            raise InputError(f"controller '{name}' has no linear law and is not an MPC: the C export writes "
                             f"linear laws (with their end-stop guard) and MPCs")
        raise InputError(f"controller '{name}' has no linear law to export as JSON (an MPC solves a QP "
                         f"every step: use --format c)")
    if law.n_measurements != len(names):
        raise InputError(f"controller '{name}': its law reads {law.n_measurements} measurements, "
                         f"it names {len(names)}")
    if np.any(law.initial_state != 0.0):
        raise InputError(f"controller '{name}' starts from a non-zero state; the seat format starts from x = 0")
    return law


def export_limit_n(law: LinearLaw, fallback_n: float | None, name: str) -> float:
    """The force limit an export writes: the law's own, else ``fallback_n`` (the design context's), N.

    Raises
    ------
    InputError
        If neither is a finite positive number.
    """
    limit = float(law.force_limit_n) if math.isfinite(law.force_limit_n) else \
        float("nan" if fallback_n is None else fallback_n)
    if not (math.isfinite(limit) and limit > 0):
        raise InputError(f"controller '{name}': the export needs a finite positive force limit, got {limit!r}")
    return limit


def law_arrays(law: LinearLaw) -> dict[str, np.ndarray]:
    """``A``, ``B``, ``C``, ``D``, ``E`` of a law in the format's shapes (``E`` zeros without anti-windup)."""
    nx, ny = law.n_states, law.n_measurements
    e = np.zeros(nx) if law.antiwindup is None else np.asarray(law.antiwindup, dtype=float)
    return {"A": np.asarray(law.a, float).reshape(nx, nx), "B": np.asarray(law.b, float).reshape(nx, ny),
            "C": np.asarray(law.c, float).reshape(1, nx), "D": np.asarray(law.d, float).reshape(1, ny),
            "E": e.reshape(nx, 1)}


def _rows(matrix: np.ndarray) -> list:
    # float() of each entry: json writes repr(float), the shortest text that reads back exactly.
    return [[float(v) for v in row] for row in matrix]


def to_seat_json(controller, design_info: DesignInfo, measurement_offsets=None) -> dict:
    """The seat-controller document (format version 1) of a linear controller.

    Parameters
    ----------
    controller : object
        A controller :func:`exportable_law` accepts.
    design_info : DesignInfo
        Family, axis, the context's force limit and the ``design`` block.
    measurement_offsets : sequence of float, optional
        One value per measurement, SI, subtracted from ``y`` before every step (what
        ``seat_ctrl_calibrate`` estimates on a board: 1 g and bias on the accelerometers,
        the stroke zero); zeros by default.

    Returns
    -------
    dict
        Keys in the order of the format; ``json.dumps`` of it is the file.

    Raises
    ------
    InputError
        What :func:`exportable_law` refuses; a missing sample time.
    """
    law = exportable_law(controller)
    name = _name(controller)
    ts = controller.sample_time_s
    if ts is None or not (math.isfinite(float(ts)) and float(ts) > 0):
        raise InputError(f"controller '{name}' has no sample time; the seat format needs one")
    m = law_arrays(law)
    names = list(controller.measurement_names)
    offsets = np.zeros(len(names)) if measurement_offsets is None else \
        np.asarray(measurement_offsets, dtype=float).ravel()
    if offsets.size != len(names) or not np.all(np.isfinite(offsets)):
        raise InputError(f"controller '{name}': measurement_offsets must be {len(names)} finite numbers "
                         f"(one per measurement), got {np.asarray(measurement_offsets).tolist()!r}")
    return {
        "format": FORMAT,
        "version": VERSION,
        "family": design_info.family,
        "axis": design_info.axis,
        "sample_time_s": float(ts),
        "measurements": names,
        "force_limit_n": export_limit_n(law, design_info.force_limit_n, name),
        "measurement_offsets": [float(v) for v in offsets],
        "A": _rows(m["A"]),
        "B": _rows(m["B"]),
        "C": _rows(m["C"]),
        "D": _rows(m["D"]),
        "E": _rows(m["E"]),
        "design": dict(design_info.design),
    }


def dumps_seat_json(doc: dict) -> str:
    """The file's text: one key per line, one matrix row per line (``json.loads`` reads it back to ``doc``).

    Numbers are written by :mod:`json`, i.e. ``repr(float)``: the shortest
    decimal that reads back as the same double, so a reader gets the law
    exactly.
    """
    parts = []
    for key, value in doc.items():
        if key in ("A", "B", "C", "D", "E") and value:
            text = "[\n" + ",\n".join("  " + json.dumps(row) for row in value) + "\n ]"
        elif key == "measurement_offsets":
            text = json.dumps(value)
        else:
            text = json.dumps(value, indent=1, default=str).replace("\n", "\n ")
        parts.append(f" {json.dumps(key)}: {text}")
    return "{\n" + ",\n".join(parts) + "\n}\n"
