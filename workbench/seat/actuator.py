"""Actuator models: the commanded force in, the force on the seat frame out.

Each actuator is a small frozen dataclass whose :meth:`Actuator.system` returns a
python-control ``StateSpace`` with input ``force`` (the controller's command, N)
and output ``actuator_force`` (the force acting on the seat frame, N, positive
pushing the frame up or forward):

* :class:`IdealActuator`: ``actuator_force = force``;
* :class:`FirstOrderActuator`: ``wb / (s + wb)`` with ``wb = 2 pi bandwidth_hz``
  (the -3 dB frequency);
* :class:`DelayedActuator`: the first-order lag followed by a pure delay
  ``exp(-s delay_s)``, rational via a Padé approximant of selectable order.

Every actuator exposes ``delay_s``.  A time-domain simulator should build the
plant with ``system(pade=False)`` and delay the command by exactly ``delay_s``
itself; the Padé form is for frequency-domain and state-space (LQR) work.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from workbench.errors import InputError
from workbench.physics.laws import lag_rate_per_s
from workbench.validation import positive_number

__all__ = [
    "Actuator",
    "IdealActuator",
    "FirstOrderActuator",
    "DelayedActuator",
    "MAX_PADE_ORDER",
]

#: Highest Padé order accepted: above ~10 the coefficients span too many decades
#: for a well-conditioned realisation, and no seat study needs it.
MAX_PADE_ORDER = 10


def _named(sys: control.StateSpace, name: str) -> control.StateSpace:
    A, B, C, D = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (sys.A, sys.B, sys.C, sys.D))
    n = A.shape[0] if A.size else 0
    A = A.reshape(n, n)
    B = B.reshape(n, 1)
    C = C.reshape(1, n)
    return control.ss(A, B, C, D.reshape(1, 1), inputs=["force"], outputs=["actuator_force"],
                      states=[f"act_x{i}" for i in range(n)], name=name)


class Actuator:
    """Base class: a linear SISO map from command ``force`` to ``actuator_force``."""

    #: Pure transport delay, s (0 unless the model has one).
    delay_s: float = 0.0
    #: Padé order used by ``system()`` when there is a delay.
    pade_order: int = 0

    def _rational_ss(self) -> control.StateSpace:
        """The delay-free part as a state space (unnamed)."""
        raise NotImplementedError

    def system(self, *, pade: bool = True, name: str = "actuator") -> control.StateSpace:
        """The actuator as a named-signal state space.

        Parameters
        ----------
        pade : bool
            Include the Padé approximant of the delay (default).  ``False`` gives
            the delay-free part, for a simulator that applies ``delay_s`` exactly.
        name : str
            System name.

        Returns
        -------
        control.StateSpace
            Input ``force`` (N), output ``actuator_force`` (N), states ``act_x0...``.
        """
        sys = self._rational_ss()
        if pade and self.delay_s > 0.0:
            sys = control.series(sys, _pade_ss(self.delay_s, self.pade_order))
        return _named(sys, name)

    def frequency_response(self, frequency_hz, *, delay: str = "exact") -> np.ndarray:
        """Complex response ``actuator_force / force`` at the given frequencies.

        Parameters
        ----------
        frequency_hz : array_like
            Frequencies, Hz.
        delay : {'exact', 'pade', 'none'}
            How the delay enters: ``exp(-jw T)``, the Padé approximant, or not at all.

        Returns
        -------
        ndarray of complex
        """
        f = np.asarray(frequency_hz, dtype=float)
        s = 2j * np.pi * f
        sys = self._rational_ss()
        if delay == "pade" and self.delay_s > 0.0:
            sys = control.series(sys, _pade_ss(self.delay_s, self.pade_order))
        h = _ss_eval(sys, s)
        if delay == "exact":
            h = h * np.exp(-s * self.delay_s)
        elif delay not in ("pade", "none"):
            raise InputError(f"actuator frequency response: delay must be 'exact', 'pade' or 'none', got {delay!r}")
        return h


def _ss_eval(sys: control.StateSpace, s: np.ndarray) -> np.ndarray:
    """SISO state-space evaluation at complex points, batched (no Python loop)."""
    A = np.asarray(sys.A, dtype=float)
    D = float(np.asarray(sys.D).reshape(-1)[0])
    flat = s.reshape(-1)
    if A.size == 0:
        return np.full(s.shape, D, dtype=complex)
    n = A.shape[0]
    B = np.asarray(sys.B, dtype=float).reshape(n, 1)
    C = np.asarray(sys.C, dtype=float).reshape(1, n)
    lhs = flat[:, None, None] * np.eye(n) - A
    x = np.linalg.solve(lhs, np.broadcast_to(B, (flat.size, n, 1)).astype(complex))
    return ((C @ x)[:, 0, 0] + D).reshape(s.shape)


def _pade_ss(delay_s: float, order: int) -> control.StateSpace:
    """Padé approximant of exp(-s T), realised for a unit delay and time-scaled.

    The unit-delay coefficients are moderate numbers; scaling s -> s T afterwards
    (A/T, B/T) avoids the 1e8-range coefficients of ``control.pade(T, n)`` for
    millisecond delays.
    """
    num, den = control.pade(1.0, order)
    unit = control.ss(control.tf(num, den))
    return control.ss(np.asarray(unit.A) / delay_s, np.asarray(unit.B) / delay_s, unit.C, unit.D)


@dataclass(frozen=True)
class IdealActuator(Actuator):
    """Ideal force source: ``actuator_force = force`` at every frequency."""

    def _rational_ss(self) -> control.StateSpace:
        return control.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[1.0]])


@dataclass(frozen=True)
class FirstOrderActuator(Actuator):
    """First-order force lag ``wb / (s + wb)``, unit static gain."""

    bandwidth_hz: float = 20.0
    """-3 dB bandwidth, Hz.  Default 20 Hz: well above the 0.5-20 Hz band of
    ISO 7096 seat testing is the usual aim for a seat actuator (an electric
    linear motor or a geared rotary motor); an assumption to be replaced by
    identified values."""

    def __post_init__(self):
        object.__setattr__(self, "bandwidth_hz",
                           positive_number(type(self).__name__, "bandwidth_hz", self.bandwidth_hz, "Hz"))

    def _rational_ss(self) -> control.StateSpace:
        wb = lag_rate_per_s(self.bandwidth_hz)
        return control.ss([[-wb]], [[wb]], [[1.0]], [[0.0]])


@dataclass(frozen=True)
class DelayedActuator(FirstOrderActuator):
    """First-order lag and a pure delay; the delay is a Padé approximant in ``system()``."""

    bandwidth_hz: float = 20.0
    """-3 dB bandwidth of the lag, Hz."""
    delay_s: float = 0.005
    """Pure delay, s.  Default 5 ms: one or two sample periods of a 200-1000 Hz
    controller plus the drive's current loop (an assumption).  Zero is allowed."""
    pade_order: int = 3
    """Order of the Padé approximant (1..10).  Default 3: its phase error is below
    1 degree up to ``w T`` of about 2.5 rad, i.e. 80 Hz for 5 ms."""

    def __post_init__(self):
        owner = type(self).__name__
        super().__post_init__()
        object.__setattr__(self, "delay_s", positive_number(owner, "delay_s", self.delay_s, "s", allow_zero=True))
        order = self.pade_order
        if isinstance(order, bool) or not isinstance(order, (int, np.integer)):
            raise InputError(f"{owner}: 'pade_order' must be an integer, got {order!r}")
        if not 1 <= int(order) <= MAX_PADE_ORDER:
            raise InputError(f"{owner}: 'pade_order' must be between 1 and {MAX_PADE_ORDER}, got {order}")
        object.__setattr__(self, "pade_order", int(order))
