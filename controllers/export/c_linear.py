"""Self-contained C99 of a linear law: the seat format's recursion with the matrices as constants.

The generated ``seat_controller.c`` runs, from ``x = 0``, the same recursion
as the JSON format (:mod:`controllers.export.seat_json`)::

    u = C x + D y;  cmd = clip(u, -L, L);  x <- A x + B y + E (cmd - u)

on ``y`` minus the offsets (``seat_ctrl_set_offsets``, ``seat_ctrl_calibrate``),
behind the NaN guard of :func:`~controllers.export.c_common.guard_c` (a non-finite
channel replaced by its last finite value, the command held then decaying, the state
told the command delivered), with the matrices as ``static const`` arrays, the state as a static array (no
dynamic allocation, no library call at all) and loops a compiler unrolls.  In
single precision every constant and every operation is ``float``; the API still
takes and returns ``double`` (converted at the boundary).  A static law
(``nx = 0``) has no state array: C99 has no zero-length arrays.  For the same
reason a law that reads nothing (the passive seat) is written reading one
measurement, ``stroke``, with a zero gain, so ``SEAT_CTRL_NY`` is 1.  The text is
``templates/linear.c.in`` (:mod:`controllers.export.templates`), its ``@IF STATE@``,
``@IF LIMIT@`` and ``@IF ENDSTOP@`` blocks for a law with states, a force limit and the
end-stop guard.
"""

from __future__ import annotations

import math

import numpy as np

from workbench.errors import InputError
from workbench.simulation.interface import controller_name

from controllers.base import guard_of

from .c_common import GUARD_OPS, GUARD_OPS_PER_MEASUREMENT, HEADER_NAME, SOURCE_NAME, api_definitions, c_array, \
    c_defines, c_number, c_type, endstop_ops, endstop_values, guard_c, header_text
from .seat_json import export_limit_n, exportable_law, law_arrays
from .templates import render

__all__ = [
    "PAD_MEASUREMENT",
    "linear_c_sources",
    "linear_ops_per_step",
]

#: What a law that reads nothing is written as reading (with a zero gain), for a non-empty ``y``.
PAD_MEASUREMENT = "stroke"


def _source(what: str, measurements, sample_time_s: float, m: dict, limit_n: float | None, precision: str,
            guard=None) -> str:
    """``seat_controller.c`` of the law: ``templates/linear.c.in`` filled with its matrices (and the guard's
    stiffening rows, :attr:`controllers.endstop.EndstopGuard.stiffening_rows`)."""
    nx = m["A"].shape[0]
    arrays = {} if not nx else {"A": c_array(m["A"], precision), "B": c_array(m["B"], precision),
                                "C": c_array(m["C"][0], precision), "E": c_array(m["E"][:, 0], precision)}
    rows = None if guard is None or not nx else guard.stiffening_rows
    if rows is not None:
        arrays.update(CS=c_array(rows[0], precision), DS=c_array(rows[1], precision))
    terms = 0 if rows is None else nx + len(measurements)
    return render("linear.c.in", WHAT=what, REAL=c_type(precision), PRECISION=precision,
                  API=api_definitions(measurements, sample_time_s), GUARD=guard_c(sample_time_s),
                  **endstop_values(guard, terms), STATE=nx > 0, NX=nx, **arrays, D=c_array(m["D"][0], precision),
                  LIMIT=limit_n is not None, FORCE_LIMIT_N="" if limit_n is None else c_number(limit_n, precision))


def linear_c_sources(controller, precision: str = "double", *, force_limit_n: float | None = None,
                     what: str = "") -> dict[str, str]:
    """``seat_controller.h`` and ``seat_controller.c`` of a linear controller.

    Parameters
    ----------
    controller : object
        A controller :func:`~controllers.export.seat_json.exportable_law` accepts.
    precision : {"double", "single"}
        Arithmetic of the generated code.
    force_limit_n : float, optional
        The limit to write when the law has none (the design context's), N;
        a law with no limit of its own and none given is written unclipped.
    what : str, optional
        One line for the files' comments (family, design).

    Returns
    -------
    dict of str to str
        File name -> text.

    Raises
    ------
    InputError
        What :func:`exportable_law` refuses (a measurement outside
        :data:`~workbench.rig.truth.SEAT_MEASUREMENTS` among them); a
        non-positive force limit; no sample time.
    """
    law = exportable_law(controller, allow_guard=True)
    guard = guard_of(controller)
    name = controller_name(controller)
    ts = controller.sample_time_s
    if ts is None:
        raise InputError(f"controller '{name}' has no sample time; the C export needs one")
    # The law's limit, else the context's; a law with neither is written unclipped.  A guarded law with no limit
    # of its own (the skyhook) is not clipped before its guard either, as in Python: the guard blends the law's
    # force as it is and clips its own output to the limit (clipping first made a 300 N seat's C differ from
    # its Python by up to 57 N on a pulse).
    limit = None if not math.isfinite(law.force_limit_n) and (force_limit_n is None or guard is not None) else \
        export_limit_n(law, force_limit_n, name)
    m = law_arrays(law)
    names = tuple(controller.measurement_names)
    if not names:
        names, m = (PAD_MEASUREMENT,), dict(m, B=np.zeros((m["A"].shape[0], 1)), D=np.zeros((1, 1)))
    what = what or f"controller '{name}', {m['A'].shape[0]} states, {precision} precision"
    return {HEADER_NAME: header_text(names, ts, what=what),
            SOURCE_NAME: _source(what, names, float(ts), m, limit, precision, guard)}


def linear_ops_per_step(sources: dict[str, str]) -> int:
    """Worst-case floating-point operations of one ``seat_ctrl_step`` of a linear export, by counting.

    Every step takes the same path (no branch but the clip and the guard's), so the count is
    exact for the written code: with ``nx`` states and ``ny`` measurements (``NX`` and
    ``SEAT_CTRL_NY`` of the sources), the guard ``4 ny + 2``, ``u = C x + D y`` ``2 (nx + ny)``,
    the clip 2, ``w = cmd - u`` 1 and the state update ``nx (2 nx + 2 ny + 2)`` (``E w`` and its
    addition included), and the end-stop guard's :data:`~controllers.export.c_common.ENDSTOP_OPS` when it
    is on.  Adds, subtractions, multiplications, divisions and comparisons count 1 each.

    Parameters
    ----------
    sources : dict of str to str
        :func:`linear_c_sources`.

    Returns
    -------
    int
    """
    d = c_defines(sources)
    nx, ny = d.get("NX", 0), d["SEAT_CTRL_NY"]
    state = 1 + nx * (2 * nx + 2 * ny + 2) if nx else 0
    return GUARD_OPS_PER_MEASUREMENT * ny + GUARD_OPS + 2 * (nx + ny) + 2 + state + endstop_ops(sources)
