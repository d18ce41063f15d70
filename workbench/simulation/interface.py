"""What the simulator asks of a controller, stated where both sides can read it.

A controller is anything with ``reset()``, ``step(measurement) -> float``,
``measurement_names`` and ``sample_time_s``.  A controller whose law is linear
and time-invariant may also offer ``linear_law()``, returning a
:class:`LinearLaw`; the simulator then folds it into the discretised plant and
runs the closed loop without a Python loop per sample (the fast path).  The
engine recognises that protocol, not a class, so it never imports the
controllers package.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "STATE",
    "LinearLaw",
    "linear_law_of",
]

#: Special measurement name: the full plant state vector, in the plant's
#: ``state_labels`` order.
STATE = "state"


@dataclass(frozen=True)
class LinearLaw:
    """A discrete linear controller ``xc[k+1] = a xc[k] + b m[k]``, ``u[k] = c xc[k] + d m[k]``.

    Attributes
    ----------
    a : ndarray, shape (nc, nc)
        Controller state matrix.
    b : ndarray, shape (nc, nm)
        Measurement to controller state.
    c : ndarray, shape (1, nc)
        Controller state to force command (N).
    d : ndarray, shape (1, nm)
        Measurement feedthrough to force command (N).
    initial_state : ndarray, shape (nc,)
        Controller state after ``reset()``.
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray
    initial_state: np.ndarray

    @property
    def n_states(self) -> int:
        """Number of controller states ``nc``."""
        return self.a.shape[0]

    @property
    def n_measurements(self) -> int:
        """Length ``nm`` of the measurement vector."""
        return self.d.shape[1]


def linear_law_of(controller) -> LinearLaw | None:
    """The controller's exact linear law, or ``None`` if it has none.

    Parameters
    ----------
    controller : object
        Anything the simulator accepts.

    Returns
    -------
    LinearLaw or None
        What ``controller.linear_law()`` returns when the method exists;
        ``None`` means "run me sample by sample".
    """
    method = getattr(controller, "linear_law", None)
    return method() if callable(method) else None
