"""Acceleration-driven damper (ADD, Savaresi et al. 2005): the two-state law on the seat's acceleration.

Savaresi, Silani and Bittanti, "Acceleration-Driven-Damper (ADD): an optimal
control algorithm for comfort-oriented semiactive suspensions", J. Dyn. Sys.,
Meas., Control 127 (2005) 218-229: among the laws that switch the damper
between its two extremes, the one minimising the sprung mass's acceleration
(for a quarter car without a tyre model) is

    c = c_max   when  seat_acc * stroke_vel > 0,
    c = c_min   otherwise,

with ``seat_acc`` the sprung (here the seat frame's) absolute acceleration
and ``stroke_vel`` the suspension's relative velocity.  It needs no
integration, so no estimator and no corner frequency: the two signals are
measured directly.  Where they change sign together (at the stroke's turning
points) the law chatters; the damper's own lag (``time_constant_s``) filters
that, as in Savaresi's paper, and a deadband would only delay the switch.

``mode = "continuous"`` is the smooth variant of the same paper's idea: the
damper's force nearest to ``-m_add seat_acc`` (an inertance to the sky,
``coefficient_for_force``), with ``m_add`` the option ``inertance_kg``.
"""

from __future__ import annotations

import numpy as np

from workbench.errors import InputError
from workbench.validation import positive_number

from .base import OptionSpec, declare_options
from .semi_base import SemiActiveController, require_damper

__all__ = [
    "ADD_MODES",
    "SemiAdd",
    "design_semi_add",
]

#: The laws of option ``mode``.
ADD_MODES = ("on-off", "continuous")


class SemiAdd(SemiActiveController):
    """The acceleration-driven damper.

    Parameters
    ----------
    damper : SemiActiveDamper
    mode : str
        ``"on-off"`` (Savaresi's two-state law) or ``"continuous"``.
    inertance_kg : float
        ``m_add`` of the continuous law, kg.
    sample_time_s : float
    """

    def __init__(self, damper, mode: str, inertance_kg: float, sample_time_s: float):
        super().__init__(damper, ("seat_acc", "stroke_vel"), sample_time_s, "semi-add")
        self.mode = mode
        self.inertance_kg = float(inertance_kg)

    def reset(self) -> None:
        """The law has no state."""

    def law(self, seat_acc_mps2, stroke_vel_mps):
        """The coefficient for a seat acceleration and a stroke velocity, N*s/m (vectorised)."""
        d = self.damper
        if self.mode == "on-off":
            return np.where(np.asarray(seat_acc_mps2) * np.asarray(stroke_vel_mps) > 0.0,
                            d.c_max_ns_per_m, d.c_min_ns_per_m)
        return d.coefficient_for_force(-self.inertance_kg * np.asarray(seat_acc_mps2), stroke_vel_mps)

    def step(self, measurement: np.ndarray) -> float:
        """Apply the law to this instant's measurements."""
        return self.command_coefficient(self.law(float(measurement[0]), float(measurement[1])))


@declare_options("semi-add", ("mode", "inertance_kg"), command="damper_coefficient",
                 specs={"mode": OptionSpec("str"), "inertance_kg": OptionSpec("float", 1.0, 1.0e3, "log")})
def design_semi_add(context, **options) -> SemiAdd:
    """Factory of the ``semi-add`` entry point.

    Parameters
    ----------
    context : workbench.seat.design_context.DesignContext
        Must carry ``semi_active``; gives the controller rate.
    **options
        ``mode`` (``"on-off"``, default, or ``"continuous"``), ``inertance_kg``
        (the continuous law's ``m_add``, default 100 kg).

    Returns
    -------
    SemiAdd

    Raises
    ------
    InputError
        Without a controllable damper; for an unknown mode or a non-positive inertance.
    """
    damper = require_damper(context, "semi-add")
    opts = dict(options)
    mode = opts.pop("mode", "on-off")
    if mode not in ADD_MODES:
        raise InputError(f"controller 'semi-add': option mode must be one of {', '.join(ADD_MODES)}, got {mode!r}")
    m_add = positive_number("controller 'semi-add'", "inertance_kg", opts.pop("inertance_kg", 100.0), kind="option")
    return SemiAdd(damper, mode, m_add, 1.0 / float(context.controller_rate_hz))
