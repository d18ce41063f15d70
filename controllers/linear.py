"""Linear time-invariant discrete controllers with fixed gains.

:class:`LinearController` is a discrete state-space law

    xc[k+1] = a xc[k] + b m[k],    u[k] = c xc[k] + d m[k]

on the measurement vector ``m``.  Because it is linear, the simulator can fold
it into the discretised plant and run the closed loop without a Python loop per
sample (the fast path); its :meth:`LinearController.step` runs the same law one
sample at a time, so it also works on the per-sample path (used as the
reference in the tests).

With a force limit the command is clipped and an anti-windup gain ``E`` tells
the state what was delivered: ``u = c x + d m; cmd = clip(u); x <- a x + b m +
E (cmd - u)``.  Below the limit that is the linear law, so the fast path stays
exact there (:func:`workbench.simulation.interface.law_saturates`).
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from workbench.errors import InputError
from workbench.validation import positive_number

from workbench.simulation.interface import STATE, LinearLaw

from .base import Controller, validate_measurement_names

__all__ = [
    "LinearController",
    "StateFeedback",
]


def _as_matrix(value, rows: int | None, cols: int | None, what: str, owner: str) -> np.ndarray:
    """Convert to a finite 2-D float array with the expected shape."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 1 and rows == 1:
        arr = arr.reshape(1, -1)
    if arr.ndim == 0 and rows == 1 and cols == 1:
        arr = arr.reshape(1, 1)
    if arr.ndim != 2:
        raise InputError(f"{owner}: matrix {what} must be 2-D, got shape {arr.shape}")
    if (rows is not None and arr.shape[0] != rows) or (cols is not None and arr.shape[1] != cols):
        want = f"({'any' if rows is None else rows}, {'any' if cols is None else cols})"
        raise InputError(f"{owner}: matrix {what} has shape {arr.shape}, expected {want}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{owner}: matrix {what} has a non-finite entry")
    return arr


class LinearController(Controller):
    """Discrete state-space controller with fixed gains.

    Parameters
    ----------
    a, b, c, d : array_like
        Controller matrices, shapes ``(nc, nc)``, ``(nc, nm)``, ``(1, nc)`` and
        ``(1, nm)``, where ``nm`` is the length of the measurement vector and
        ``nc`` the number of controller states (``nc = 0`` for a static gain:
        pass ``np.zeros((0, 0))``, ``np.zeros((0, nm))``, ``np.zeros((1, 0))``).
        The output is the force command in N, with no implied minus sign.
    measurement_names : sequence of str
        Plant output labels and/or ``"state"`` (the whole plant state vector),
        in measurement-vector order.
    sample_time_s : float or None
        Controller period the gains were designed for, s; ``None`` lets the
        simulator choose (only sensible for a static gain).
    initial_state : array_like, optional
        Controller state after :meth:`reset`; zeros by default.
    name : str, optional
        Name for results and error messages; the class name by default.
    force_limit_n : float, optional
        The command is clipped to +-this, N (``None``: never).
    antiwindup : array_like, shape (nc,), optional
        Anti-windup gain ``E``: the state update is
        ``x <- a x + b m + E (cmd - u)`` with ``u = c x + d m`` and
        ``cmd = clip(u)`` (zeros by default).  For an observer-based law this
        feeds the filter the force that was delivered.
    design : controllers.observer.ObserverDesign, optional
        The design the law comes from (:attr:`Controller.design`; its
        ``predicted`` figures become :attr:`Controller.predicted`).

    Raises
    ------
    InputError
        If a matrix has the wrong shape or a non-finite entry, or the sample
        time is not positive and finite.
    """

    #: True when :meth:`step` computes exactly the ``(a, b, c, d)`` law, so the
    #: simulator may replace the per-sample loop by the exact closed-loop
    #: recursion.  A subclass that overrides ``step`` gets ``False`` unless it
    #: sets this attribute itself (see ``__init_subclass__``): overriding the
    #: law with, say, a saturation must never be silently ignored.
    step_is_linear_law: bool = True

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if "step" in cls.__dict__ and "step_is_linear_law" not in cls.__dict__:
            cls.step_is_linear_law = False

    def __init__(
        self,
        a,
        b,
        c,
        d,
        measurement_names: Sequence[str],
        sample_time_s: float | None = None,
        *,
        initial_state=None,
        name: str | None = None,
        force_limit_n: float | None = None,
        antiwindup=None,
        design=None,
    ):
        owner = name or type(self).__name__
        self.design = design
        self.measurement_names = validate_measurement_names(measurement_names, owner)
        a = np.asarray(a, dtype=float)
        nc = a.shape[0] if a.ndim == 2 else -1
        if nc < 0:
            raise InputError(f"{owner}: matrix a must be 2-D, got shape {a.shape}")
        self.a = _as_matrix(a, nc, nc, "a", owner)
        self.d = _as_matrix(d, 1, None, "d", owner)
        nm = self.d.shape[1]
        self.b = _as_matrix(np.asarray(b, dtype=float).reshape(nc, nm) if nc == 0 else b, nc, nm, "b", owner)
        self.c = _as_matrix(np.asarray(c, dtype=float).reshape(1, 0) if nc == 0 else c, 1, nc, "c", owner)
        if sample_time_s is not None:
            sample_time_s = float(sample_time_s)
            if not (math.isfinite(sample_time_s) and sample_time_s > 0):
                raise InputError(f"{owner}: sample_time_s must be positive and finite, got {sample_time_s}")
        self.sample_time_s = sample_time_s
        x0 = np.zeros(nc) if initial_state is None else np.asarray(initial_state, dtype=float).reshape(-1)
        if x0.shape != (nc,) or not np.all(np.isfinite(x0)):
            raise InputError(f"{owner}: initial_state must be {nc} finite numbers")
        self.initial_state = x0
        # None and inf both mean "never clipped".
        self.force_limit_n = math.inf if force_limit_n is None else positive_number(
            owner, "force_limit_n", force_limit_n, "N", allow_inf=True)
        e = np.zeros(nc) if antiwindup is None else np.asarray(antiwindup, dtype=float).reshape(-1)
        if e.shape != (nc,) or not np.all(np.isfinite(e)):
            raise InputError(f"{owner}: antiwindup must be {nc} finite numbers")
        self.antiwindup = e
        self._name = name
        self._x = x0.copy()
        # Flattened rows for the per-sample step (one dot product each).
        self._c_row = self.c[0]
        self._d_row = self.d[0]
        #: The end-stop guard after the law (:mod:`controllers.endstop`), or None.
        self.guard = None

    def set_guard(self, guard) -> None:
        """Put an end-stop guard (:class:`controllers.endstop.EndstopGuard`) after the law (factories only).

        The controller then has no :meth:`linear_law` (it is not linear); :meth:`small_signal_law`
        stays the law's, and the state is told the guarded force through the anti-windup gain.
        """
        self.guard = guard

    @classmethod
    def from_statespace(cls, sys, measurement_names: Sequence[str] | None = None, **kwargs) -> "LinearController":
        """Build from a discrete-time python-control ``StateSpace``.

        Parameters
        ----------
        sys : control.StateSpace
            Discrete-time (``sys.dt > 0``), one output (the force command, N).
        measurement_names : sequence of str, optional
            Defaults to ``sys.input_labels``, so name the inputs after the
            plant outputs they read.
        **kwargs
            Passed on to :class:`LinearController` (``initial_state``, ``name``).

        Returns
        -------
        LinearController
        """
        dt = getattr(sys, "dt", None)
        if dt is None or dt is True or not (float(dt) > 0):
            raise InputError(f"{getattr(sys, 'name', 'controller')}: need a discrete-time system with dt > 0, got dt={dt}")
        if sys.noutputs != 1:
            raise InputError(f"{sys.name}: a controller has one output (force), got {sys.noutputs}")
        names = list(sys.input_labels) if measurement_names is None else measurement_names
        return cls(sys.A, sys.B, sys.C, sys.D, names, float(dt), **kwargs)

    @property
    def name(self) -> str:  # noqa: D401 - property
        """Name used in results and error messages."""
        return self._name or type(self).__name__

    @property
    def n_states(self) -> int:
        """Number of controller states ``nc``."""
        return self.a.shape[0]

    @property
    def n_measurements(self) -> int:
        """Length ``nm`` of the measurement vector the controller expects."""
        return self.d.shape[1]

    def linear_law(self) -> LinearLaw | None:
        """The exact law for the simulator's fast path.

        Returns
        -------
        LinearLaw or None
            The ``(a, b, c, d)`` matrices and initial state, or ``None`` when a
            subclass overrides :meth:`step` with something else (for example a
            saturation) without declaring ``step_is_linear_law``.
        """
        if not self.step_is_linear_law or self.guard is not None:
            return None
        return self._law()

    def guarded_law(self):
        """``(the law, the end-stop guard after it)`` when :meth:`step` is the linear law followed by
        the guard (the truth simulator then runs both compiled), else None.

        Returns
        -------
        tuple of (LinearLaw, controllers.endstop.EndstopGuard) or None
        """
        if not self.step_is_linear_law or self.guard is None:
            return None
        return self._law(), self.guard

    def _law(self) -> LinearLaw:
        return LinearLaw(self.a, self.b, self.c, self.d, self.initial_state, self.force_limit_n,
                         self.antiwindup if np.any(self.antiwindup) else None)

    def small_signal_law(self) -> LinearLaw | None:
        """The linear law itself (:meth:`linear_law`): linear below the force limit (and, with an
        end-stop guard, away from the stops)."""
        if not self.step_is_linear_law:
            return None
        return self._law()

    def reset(self) -> None:
        """Set the controller state back to :attr:`initial_state`."""
        self._x = self.initial_state.copy()
        if self.guard is not None:
            self.guard.reset()

    def step(self, measurement: np.ndarray) -> float:
        """Apply the law for one sample and advance the controller state.

        Parameters
        ----------
        measurement : ndarray, shape (nm,)
            Measurement vector.

        Returns
        -------
        float
            Force command, N: ``clip(u, -force_limit_n, force_limit_n)``; the
            state takes ``antiwindup (cmd - u)`` besides the linear update.
        """
        x = self._x
        u = float(self._c_row @ x + self._d_row @ measurement) if x.size else float(self._d_row @ measurement)
        cmd = min(max(u, -self.force_limit_n), self.force_limit_n)
        if self.guard is not None:
            rows = self.guard.stiffening_rows  # the law's stiffening force (controllers.stiffening)
            stiff = 0.0 if rows is None else float(rows[0] @ x + rows[1] @ measurement)
            cmd = self.guard.apply(cmd, measurement, stiff)
        if x.size:
            self._x = self.a @ x + self.b @ measurement + self.antiwindup * (cmd - u)
        return cmd


class StateFeedback(LinearController):
    """Static feedback ``u = -K m`` (no controller states).

    Parameters
    ----------
    gain : array_like, shape (nm,) or (1, nm)
        Feedback gain ``K``; the force is ``-K @ m`` in N.
    measurement_names : sequence of str
        What ``m`` is; by default ``("state",)``, the full plant state, which
        makes this classical full-state feedback.
    sample_time_s : float or None
        Controller period, s; ``None`` (default) runs at the simulator rate.
    name : str, optional
        Name for results and error messages.
    """

    def __init__(
        self,
        gain,
        measurement_names: Sequence[str] = (STATE,),
        sample_time_s: float | None = None,
        *,
        name: str | None = None,
    ):
        k = np.asarray(gain, dtype=float).reshape(1, -1)
        super().__init__(
            np.zeros((0, 0)),
            np.zeros((0, k.shape[1])),
            np.zeros((1, 0)),
            -k,
            measurement_names,
            sample_time_s,
            name=name,
        )
        self.gain = k[0].copy()

    # step() below is the same law, written without the empty state product.
    step_is_linear_law = True

    def step(self, measurement: np.ndarray) -> float:
        """Return ``-K @ measurement`` (N)."""
        return float(self._d_row @ measurement)
