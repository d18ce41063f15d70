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

__all__ = [
    "check_frequency_vector",
    "positive_number",
]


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


def check_frequency_vector(frequency_hz, owner: str) -> np.ndarray:
    """``frequency_hz`` as a 1-D float array of finite, positive frequencies.

    Parameters
    ----------
    frequency_hz : array_like
        Frequencies, Hz.
    owner : str
        Who asks, for the error message.

    Returns
    -------
    ndarray

    Raises
    ------
    InputError
        If the array is not 1-D and non-empty, or a value is not finite and
        positive.
    """
    f = np.asarray(frequency_hz, dtype=float)
    if f.ndim != 1 or f.size == 0 or not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise InputError(f"{owner}: frequency_hz must be a 1-D array of finite positive frequencies")
    return f
