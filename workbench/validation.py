"""One validator for the numbers users give: parameters, rates, durations.

Every physical quantity the workbench accepts from a user (a mass, a
stiffness, a sample rate, a duration) goes through :func:`positive_number`,
so all of them fail the same way: an :class:`~workbench.errors.InputError`
whose one line names the owner, the field, what is wrong and the value.
"""

from __future__ import annotations

import math

import numpy as np

from workbench.errors import InputError

__all__ = ["positive_number"]


def positive_number(owner: str, name: str, value, unit: str = "", *, allow_zero: bool = False) -> float:
    """``value`` as a float if it is a finite positive (or, optionally, zero) real number.

    Parameters
    ----------
    owner : str
        What the value belongs to (a class, a file and section, a function).
    name : str
        The field's name.
    value : object
        The value to check; ``bool`` and strings are refused, numpy scalars accepted.
    unit : str
        Unit shown in the message.
    allow_zero : bool
        Accept 0 (for quantities such as a delay or a damping that may vanish).

    Returns
    -------
    float

    Raises
    ------
    InputError
        ``"<owner>: '<name>' must be a number | finite | positive | non-negative, got <value> <unit>"``.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise InputError(f"{owner}: '{name}' must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise InputError(f"{owner}: '{name}' must be finite, got {value}")
    if value < 0.0 or (value == 0.0 and not allow_zero):
        word = "non-negative" if allow_zero else "positive"
        raise InputError(f"{owner}: '{name}' must be {word}, got {value:g} {unit}".rstrip())
    return value
