"""What every semi-active family shares: the damper it commands, what it reads, the lag it predicts.

A semi-active controller sets the coefficient of a controllable damper
(:class:`~workbench.seat.semi_active.SemiActiveDamper`): its ``command`` is
:data:`~workbench.simulation.interface.COMMAND_DAMPER` and its ``step``
returns the commanded coefficient, N*s/m, always finite and inside
``[c_min, c_max]``.  It reads only what a seat measures: the floor and
seat-frame accelerometers, the stroke and the stroke velocity
(:data:`SEAT_MEASUREMENTS`; a seat has no head sensor).

The families that predict (the clipped LQG's filter, the MPC) need the force
the damper delivered over the period they just commanded.  The coefficient
follows the clipped command with a first-order lag of time constant ``tau``;
held over a period ``T`` from ``c0`` its mean is exactly

    c_mean = c_cmd + (c0 - c_cmd) (tau / T) (1 - exp(-T / tau)),

and it ends at ``c_cmd + (c0 - c_cmd) exp(-T / tau)``
(:meth:`~workbench.seat.semi_active.SemiActiveDamper.delivered`).  Both laws
are affine in the coefficient at a given velocity, so the period's mean force
at a velocity ``v`` is the force of ``c_mean``.  :class:`CoefficientTracker`
runs that recursion on the controller's own commands.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from workbench.errors import InputError
from workbench.physics.laws import SCALAR
from workbench.seat.semi_active import SemiActiveDamper
from workbench.rig.truth import SEAT_MEASUREMENTS
from workbench.simulation.interface import COMMAND_DAMPER
from workbench.validation import positive_number

from .base import Controller, validate_measurement_names
from .observer import DEFAULT_SENSORS, build_observer_controller
from .options import pop_common_options, pop_noise_options

__all__ = [
    "CoefficientTracker",
    "SemiActiveController",
    "require_damper",
    "semi_observer_controller",
]



def require_damper(context, family: str) -> SemiActiveDamper:
    """The context's controllable damper, or the refusal a semi-active family gives without one.

    Parameters
    ----------
    context : workbench.seat.design_context.DesignContext
    family : str
        Entry-point name, for the message.

    Returns
    -------
    SemiActiveDamper

    Raises
    ------
    InputError
        When ``context.semi_active`` is ``None``.
    """
    damper = getattr(context, "semi_active", None)
    if damper is None:
        raise InputError(f"controller '{family}': the seat has no [seat] semi_active; a semi-active controller "
                         f"needs a controllable damper")
    return damper


class CoefficientTracker:
    """The delivered coefficient as the controller predicts it from its own commands.

    Parameters
    ----------
    damper : SemiActiveDamper
    period_s : float
        Controller period T, s.
    """

    def __init__(self, damper: SemiActiveDamper, period_s: float):
        self.damper = damper
        ratio = period_s / damper.time_constant_s
        #: Weight of the start coefficient in the period's end value, exp(-T/tau).
        self.end_weight = SCALAR.lag_decay(period_s, damper.time_constant_s)
        #: Weight of the start coefficient in the period's mean, (tau/T)(1 - exp(-T/tau)).
        self.mean_weight = -math.expm1(-ratio) / ratio
        self.reset()

    def reset(self) -> None:
        """The damper starts at ``c_min`` (no field: the fail-safe passive seat)."""
        self.coefficient_ns_per_m = self.damper.c_min_ns_per_m

    def mean(self, command_ns_per_m: float) -> float:
        """Mean delivered coefficient over the coming period under this (clipped) command, N*s/m."""
        cmd = float(self.damper.clip(command_ns_per_m))
        return SCALAR.lag_toward(cmd, self.coefficient_ns_per_m, self.mean_weight)

    def advance(self, command_ns_per_m: float) -> float:
        """Hold the command for one period; return that period's mean coefficient (the state moves on)."""
        cmd = float(self.damper.clip(command_ns_per_m))
        mean = SCALAR.lag_toward(cmd, self.coefficient_ns_per_m, self.mean_weight)
        self.coefficient_ns_per_m = SCALAR.lag_toward(cmd, self.coefficient_ns_per_m, self.end_weight)
        return mean


class SemiActiveController(Controller):
    """Base of the semi-active families: measurement vector in, damper coefficient out.

    Subclasses implement :meth:`reset` and :meth:`step`; ``step`` should end
    with :meth:`command_coefficient`, which clips to ``[c_min, c_max]`` and
    refuses a non-finite value.

    Parameters
    ----------
    damper : SemiActiveDamper
        The damper commanded.
    measurement_names : sequence of str
        A subset of :data:`SEAT_MEASUREMENTS`, in measurement-vector order.
    sample_time_s : float
        Controller period, s.
    name : str
        Entry-point name, for results and messages.

    Raises
    ------
    InputError
        For a measurement a seat does not have, or a period that is not positive.
    """

    command = COMMAND_DAMPER

    def __init__(self, damper: SemiActiveDamper, measurement_names: Sequence[str], sample_time_s: float,
                 name: str):
        if not isinstance(damper, SemiActiveDamper):
            raise InputError(f"controller '{name}': damper must be a SemiActiveDamper, got {damper!r}")
        names = validate_measurement_names(measurement_names, f"controller '{name}'")
        bad = [m for m in names if m not in SEAT_MEASUREMENTS]
        if bad:
            raise InputError(f"controller '{name}': measurement '{bad[0]}' is not on a seat "
                             f"(a seat measures {', '.join(SEAT_MEASUREMENTS)})")
        self.damper = damper
        self.measurement_names = names
        self.sample_time_s = positive_number(f"controller '{name}'", "sample_time_s", sample_time_s, "s")
        self._name = name
        self._index = {m: i for i, m in enumerate(names)}

    @property
    def name(self) -> str:
        """Entry-point name."""
        return self._name

    @property
    def predicted(self) -> None:
        """``None``: the clipped, lagging damper follows no linear law whose covariance could predict it
        (a family's inner LQG design predicts an actuator's force, not what the damper can deliver)."""
        return None

    def command_coefficient(self, coefficient_ns_per_m: float) -> float:
        """The command as returned: clipped to ``[c_min, c_max]``, a finite float.

        Raises
        ------
        InputError
            For a non-finite coefficient (a law fed a non-finite measurement).
        """
        c = float(coefficient_ns_per_m)
        if not math.isfinite(c):
            raise InputError(f"controller '{self.name}': the law gave a non-finite coefficient {c!r}")
        return float(self.damper.clip(c))

    def reading(self, measurement: np.ndarray, name: str) -> float:
        """One named entry of the measurement vector."""
        return float(measurement[self._index[name]])


def semi_observer_controller(context, options: dict, family: str, defaults: dict | None = None,
                             noise_defaults: dict | None = None):
    """The LQG of the semi-active seat's linear part: options taken out of ``options`` (validated).

    Parameters
    ----------
    context : DesignContext
        With ``semi_active`` (its :meth:`plant` is then the linear seat at ``c_min``).
    options : dict
        Modified in place: the common and noise options are popped.
    family : str
    defaults : dict, optional
        The family's own defaults of common options (:func:`controllers.options.pop_common_options`).
    noise_defaults : dict, optional
        Its own default sensor noise levels (:func:`controllers.options.pop_noise_options`).

    Returns
    -------
    LinearController
        The LQG (its ``design`` attached), reading :data:`~controllers.observer.DEFAULT_SENSORS`.
    """
    common = pop_common_options(options, family, defaults)
    noise = pop_noise_options(options, family, context, noise_defaults)
    return build_observer_controller(common.model(context), DEFAULT_SENSORS, noise, common, name=family)
