"""The plant side of the simulator's contract: reading a plant, mapping measurements.

The simulator accepts a continuous-time python-control ``StateSpace`` with
exactly the inputs ``floor_acc`` and ``force``.  :func:`read_plant` checks that
contract once and splits the matrices by input (:class:`PlantMatrices`), so
the engines never index inputs by name; :func:`measurement_map` turns a
controller's ``measurement_names`` into rows on the plant state, the floor and
the force.  The simulator itself is :class:`workbench.simulation.simulator.Simulator`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.errors import InputError
from workbench.simulation.interface import STATE

__all__ = [
    "PlantMatrices",
    "read_plant",
    "measurement_map",
]

# Channels the engine adds; a plant output may not use these names.
_ENGINE_CHANNELS = ("floor_acc", "force", "actuator_force", "element_force")


@dataclass(frozen=True)
class PlantMatrices:
    """Plant matrices split by input, with labels."""

    a: np.ndarray
    b_floor: np.ndarray
    b_force: np.ndarray
    c: np.ndarray
    d_floor: np.ndarray
    d_force: np.ndarray
    output_labels: tuple[str, ...]
    state_labels: tuple[str, ...]
    description: str


def read_plant(plant) -> PlantMatrices:
    """Validate the plant contract and split its matrices."""
    label = getattr(plant, "name", "plant")
    for attr in ("A", "B", "C", "D", "input_labels", "output_labels"):
        if not hasattr(plant, attr):
            raise InputError(f"plant {label}: not a python-control StateSpace (no attribute {attr})")
    if hasattr(plant, "isdtime") and plant.isdtime(strict=True):
        raise InputError(f"plant {label}: must be continuous-time, got dt = {plant.dt}")
    inputs = list(plant.input_labels)
    for needed in ("floor_acc", "force"):
        if needed not in inputs:
            raise InputError(f"plant {label}: no input named '{needed}' (inputs are: {', '.join(inputs)})")
    extra = [i for i in inputs if i not in ("floor_acc", "force")]
    if extra:
        raise InputError(f"plant {label}: input '{extra[0]}' is not driven by the simulator "
                         f"(only floor_acc and force are)")
    mats = {k: np.asarray(getattr(plant, k), dtype=float) for k in "ABCD"}
    for k, m in mats.items():
        if not np.all(np.isfinite(m)):
            raise InputError(f"plant {label}: matrix {k} has a non-finite entry")
    outputs = tuple(plant.output_labels)
    for name in outputs:
        if name in _ENGINE_CHANNELS:
            raise InputError(f"plant {label}: output name '{name}' is reserved for a simulator channel")
    nx = mats["A"].shape[0]
    states = tuple(getattr(plant, "state_labels", [f"x[{i}]" for i in range(nx)]))
    iw, iu = inputs.index("floor_acc"), inputs.index("force")
    desc = f"{label}: {nx} states; outputs {', '.join(outputs)}"
    return PlantMatrices(
        a=mats["A"],
        b_floor=mats["B"][:, iw].copy(),
        b_force=mats["B"][:, iu].copy(),
        c=mats["C"],
        d_floor=mats["D"][:, iw].copy(),
        d_force=mats["D"][:, iu].copy(),
        output_labels=outputs,
        state_labels=states,
        description=desc,
    )


def measurement_map(plant: PlantMatrices, names: tuple[str, ...], controller_name: str):
    """Rows (C, D_floor, D_force) giving the measurement vector from x, w, force.

    Parameters
    ----------
    plant : PlantMatrices
    names : tuple of str
        The controller's ``measurement_names``: plant outputs, state labels,
        ``"floor_acc"`` (the floor input, as a seat-base accelerometer reads
        it) or ``"state"`` (the whole state vector).
    controller_name : str
        For the error message.

    Returns
    -------
    c, d_floor, d_force : ndarray
        ``measurement = c x + d_floor w + d_force force``.
    is_state : bool
        True when the measurement is exactly the state vector (``("state",)``).

    Raises
    ------
    InputError
        If a name is neither a plant output, a state label nor ``"state"``.
    """
    p = plant
    nx = p.a.shape[0]
    rows_c, rows_dw, rows_du = [], [], []
    for name in names:
        if name == STATE:
            rows_c.append(np.eye(nx))
            rows_dw.append(np.zeros(nx))
            rows_du.append(np.zeros(nx))
        elif name in p.output_labels:
            i = p.output_labels.index(name)
            rows_c.append(p.c[i:i + 1])
            rows_dw.append(p.d_floor[i:i + 1])
            rows_du.append(p.d_force[i:i + 1])
        elif name == "floor_acc":
            # The floor (seat-base) accelerometer: the plant's input, measured.
            rows_c.append(np.zeros((1, nx)))
            rows_dw.append(np.ones(1))
            rows_du.append(np.zeros(1))
        elif name in p.state_labels:
            i = p.state_labels.index(name)
            rows_c.append(np.eye(nx)[i:i + 1])
            rows_dw.append(np.zeros(1))
            rows_du.append(np.zeros(1))
        else:
            raise InputError(f"controller '{controller_name}' measures '{name}', which is not a plant output "
                             f"(outputs: {', '.join(p.output_labels)}), a state label nor '{STATE}'")
    if rows_c:
        c, dw, du = np.vstack(rows_c), np.concatenate(rows_dw), np.concatenate(rows_du)
    else:
        c, dw, du = np.zeros((0, nx)), np.zeros(0), np.zeros(0)
    is_state = names == (STATE,)
    return c, dw, du, is_state
