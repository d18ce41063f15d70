"""Clipped-optimal semi-active control: the LQG's force, realised as closely as the damper allows.

The LQG (:mod:`controllers.lqg`: LQR on a Kalman filter reading
``floor_acc``, ``seat_acc`` and ``stroke``) is designed on
:meth:`DesignContext.plant() <workbench.seat.design_context.DesignContext.plant>`
of the semi-active seat: the seat's linear part with its damper at ``c_min``,
whose ``force`` input carries the damper force beyond ``c_min``.  At every
step the law's force ``u`` is that extra force; the total damper force it
asks for is ``u + F(c_min, v)``, and the command is the coefficient whose
force at the measured stroke velocity ``v`` is nearest to it
(:meth:`~workbench.seat.semi_active.SemiActiveDamper.coefficient_for_force`):
the clipped-optimal law of Tseng and Hedrick (1994) and of most semi-active
studies since.

The filter is told what was delivered, as the active LQG's anti-windup tells
it the clipped force: the mean extra force of the coming period, from the
coefficient the damper is predicted to reach under the command (its
first-order lag, :class:`~controllers.semi_base.CoefficientTracker`) at the
measured velocity.  Where the damper can deliver ``u`` and keeps up, that is
``u`` and the filter is the LQG's.
"""

from __future__ import annotations

import numpy as np

from workbench.errors import InputError

from .base import declare_options
from .options import COMMON_OPTION_NAMES, COMMON_OPTION_SPECS, NOISE_OPTION_NAMES, NOISE_OPTION_SPECS
from .semi_base import CoefficientTracker, SemiActiveController, require_damper, semi_observer_controller

__all__ = [
    "ClippedLqg",
    "design_semi_clipped_lqg",
]


class ClippedLqg(SemiActiveController):
    """The LQG's extra force, realised by the damper at the measured stroke velocity.

    Parameters
    ----------
    damper : SemiActiveDamper
    lqg : LinearController
        The LQG designed on the semi-active seat's linear part (with an anti-windup gain).
    """

    def __init__(self, damper, lqg):
        if lqg.antiwindup is None:
            raise InputError("controller 'semi-clipped-lqg': the LQG has no anti-windup gain to tell its filter "
                             "the delivered force")
        super().__init__(damper, (*lqg.measurement_names, "stroke_vel"), lqg.sample_time_s, "semi-clipped-lqg")
        self.lqg = lqg
        self.design = lqg.design
        self._a, self._b, self._c, self._d = lqg.a, lqg.b, lqg.c[0], lqg.d[0]
        self._e = lqg.antiwindup
        self._tracker = CoefficientTracker(damper, lqg.sample_time_s)
        self.reset()

    def reset(self) -> None:
        """The LQG's initial state, the damper at ``c_min``."""
        self._x = self.lqg.initial_state.copy()
        self._tracker.reset()

    def desired_force_n(self, measurement: np.ndarray) -> float:
        """The LQG's extra force for this measurement from the current state, N (no update)."""
        m = measurement[:-1]
        return float(self._c @ self._x + self._d @ m)

    def step(self, measurement: np.ndarray) -> float:
        """LQG force -> nearest reachable coefficient; the filter predicts with the force delivered."""
        meas = np.asarray(measurement, dtype=float)
        m, v = meas[:-1], float(meas[-1])
        d = self.damper
        u = float(self._c @ self._x + self._d @ m)
        c_cmd = self.command_coefficient(d.coefficient_for_force(u + d.force_n(d.c_min_ns_per_m, v), v))
        delivered = float(d.extra_force_n(self._tracker.advance(c_cmd), v))
        self._x = self._a @ self._x + self._b @ m + self._e * (delivered - u)
        return c_cmd


@declare_options("semi-clipped-lqg", COMMON_OPTION_NAMES + NOISE_OPTION_NAMES, command="damper_coefficient",
                 specs={**COMMON_OPTION_SPECS, **NOISE_OPTION_SPECS})
def design_semi_clipped_lqg(context, **options) -> ClippedLqg:
    """Factory of the ``semi-clipped-lqg`` entry point.

    Parameters
    ----------
    context : workbench.seat.design_context.DesignContext
        Must carry ``semi_active``.
    **options
        The LQG's options (:func:`controllers.lqg.design_lqg`): the cost
        weights and the sensor-noise levels.

    Returns
    -------
    ClippedLqg
        Measures ``("floor_acc", "seat_acc", "stroke", "stroke_vel")``.

    Raises
    ------
    InputError
        Without a controllable damper; for an invalid option or a design the LQG rejects.
    """
    damper = require_damper(context, "semi-clipped-lqg")
    lqg = semi_observer_controller(context, dict(options), "semi-clipped-lqg")
    return ClippedLqg(damper, lqg)
