"""The one interface every controller implements.

A controller is sampled: at each controller instant ``t_k`` the simulator hands
it the measurement vector and holds the force it returns until ``t_{k+1}``
(zero-order hold).  Anything with ``reset()``, ``step(measurement) -> float``,
``measurement_names`` and ``sample_time_s`` can be simulated; subclassing
:class:`Controller` is the documented way to get there.
"""

from __future__ import annotations

import abc
from typing import Sequence

import numpy as np

from workbench.errors import InputError
from workbench.simulation.interface import STATE

__all__ = [
    "STATE",
    "Controller",
    "validate_measurement_names",
]



def validate_measurement_names(names: Sequence[str], owner: str) -> tuple[str, ...]:
    """Check a list of measurement names and return it as a tuple.

    Parameters
    ----------
    names : sequence of str
        Plant output labels, or :data:`STATE` for the full plant state.
    owner : str
        Who the names belong to, for the error message.

    Returns
    -------
    tuple of str
        The names, unchanged, as a tuple.

    Raises
    ------
    InputError
        If ``names`` is a bare string, contains a non-string or an empty
        string, or repeats a name.
    """
    if isinstance(names, str):
        # A bare string would silently become one measurement per character.
        raise InputError(f"{owner}: measurement_names must be a sequence of names, not the string '{names}'")
    out = tuple(names)
    for name in out:
        if not isinstance(name, str) or not name:
            raise InputError(f"{owner}: measurement name {name!r} is not a non-empty string")
    seen = set()
    for name in out:
        if name in seen:
            raise InputError(f"{owner}: measurement name '{name}' is repeated")
        seen.add(name)
    return out


class Controller(abc.ABC):
    """Abstract sampled controller: measurement vector in, actuator force out.

    Subclasses set :attr:`measurement_names` and :attr:`sample_time_s` (in
    ``__init__``) and implement :meth:`reset` and :meth:`step`.

    Attributes
    ----------
    measurement_names : tuple of str
        What the controller reads, in the order of the measurement vector:
        plant output labels (e.g. ``"stroke"``, ``"seat_acc"``) or
        :data:`STATE`, which expands to the full plant state vector.
    sample_time_s : float or None
        The controller period the controller was designed for, in seconds.
        ``None`` means "any": the simulator's controller rate is used.  When
        set, the simulator refuses to run it at a different rate.
    """

    measurement_names: tuple[str, ...] = ()
    sample_time_s: float | None = None

    @property
    def name(self) -> str:
        """Name used in results and error messages (the class name by default)."""
        return type(self).__name__

    @abc.abstractmethod
    def reset(self) -> None:
        """Return to the initial internal state; called before every simulation."""

    @abc.abstractmethod
    def step(self, measurement: np.ndarray) -> float:
        """Advance one controller period.

        Parameters
        ----------
        measurement : ndarray, shape (n,)
            The measurements named by :attr:`measurement_names`, sampled at the
            current controller instant (just before the force update).  The
            array is the controller's to keep; the simulator does not reuse it.

        Returns
        -------
        float
            Actuator force command in N (positive pushes the seat frame up),
            held until the next instant.  Must be a finite real scalar.
        """
