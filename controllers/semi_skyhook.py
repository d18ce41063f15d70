"""Semi-active skyhook: the damper set to follow a damper to the sky, as far as a damper can.

The ideal skyhook force is ``F = -c_sky v_seat`` with ``v_seat`` the seat
frame's absolute velocity.  A damper delivers ``F = -c v_rel`` (``v_rel`` the
stroke velocity, ``c`` in ``[c_min, c_max]``), so it can produce the skyhook
force only when ``v_seat v_rel > 0``.  Two laws (option ``mode``):

* ``"on-off"`` (Karnopp et al. 1974): ``c = c_max`` when ``v_seat v_rel > 0``,
  else ``c_min``;
* ``"continuous"``: the coefficient whose damper force is nearest to
  ``-c_sky v_seat`` (:meth:`~workbench.seat.semi_active.SemiActiveDamper.coefficient_for_force`):
  ``c = clip(c_sky v_seat / v_rel, c_min, c_max)`` where it can be reached.

The absolute velocity: nothing on a seat measures it.  Integrating
``seat_acc`` alone (the active ``skyhook``'s leaky integrator) puts the
leak's phase error on the whole signal, the seat's own 1.5 Hz resonance
included, and maps the accelerometer's bias to a velocity offset
``b / w_c`` that moves the switching instants of the on-off law.  Here the
seat velocity is the measured stroke velocity plus the floor's velocity,
``v_seat = v_rel + v_floor``, and only ``v_floor`` is estimated, from
``floor_acc`` through ``s / (s + w_c)^2``: a leaky integrator with a
high-pass, which is ``1/s`` well above ``w_c`` and has zero gain at DC, so a
constant bias ``b`` gives only a transient (peak ``b / (e w_c)``: 12 mm/s for
the realistic truth's 0.02 m/s^2 at 0.1 Hz, gone after ~10 s) and no
offset.  The corner ``cutoff_hz`` (default 0.1 Hz): the ISO 7096 classes
have their floor content above their 1.5 Hz high-pass (EM1: 1.5-2.5 Hz), and
at 1 Hz the filter's phase error is ``2 atan(f_c / f) = 11`` degrees and its gain
error 1 %; a lower corner makes the bias transient last longer
(``1/w_c``) and lets the low-frequency part of the noise through.  The filter is
discretised exactly for a held acceleration (ZOH).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.signal

from workbench.errors import InputError
from workbench.validation import positive_number

from .base import OptionSpec, declare_options
from .semi_base import SemiActiveController, require_damper

__all__ = [
    "SKYHOOK_MODES",
    "FloorVelocityFilter",
    "SemiSkyhook",
    "design_semi_skyhook",
]

#: The laws of option ``mode``.
SKYHOOK_MODES = ("on-off", "continuous")
#: Sky damping of the continuous law, N*s/m.  Measured with benchmarks/semi_active_acceptance.py on the
#: shipped study (EM1, realistic truth, 20 s; passive SEAT 0.751, stroke 12.7 mm): c_sky 3000 gives SEAT
#: 0.804 (stroke 8.9 mm: the seat is held too stiffly to the sky in the 1.5-2.5 Hz band above its 1.2 Hz
#: resonance), 2000: 0.775, 1500: 0.752, 1000: 0.718, 750: 0.698 (11.8 mm), 500: 0.721 (13.4 mm).
DEFAULT_SKY_DAMPING_NS_PER_M = 750.0


class FloorVelocityFilter:
    """Floor velocity from the floor accelerometer: ``s / (s + w_c)^2``, ZOH-discretised.

    Parameters
    ----------
    cutoff_hz : float
        Corner f_c, Hz.
    sample_time_s : float
        Period, s.
    """

    def __init__(self, cutoff_hz: float, sample_time_s: float):
        wc = 2.0 * math.pi * cutoff_hz
        ad, bd, cd, dd, _ = scipy.signal.cont2discrete(
            (np.array([[-wc, 0.0], [1.0, -wc]]), np.array([[1.0], [0.0]]), np.array([[1.0, -wc]]),
             np.zeros((1, 1))), sample_time_s, method="zoh")
        # s/(s+wc)^2 = C (sI - A)^-1 B with x1 = a/(s+wc), x2 = x1/(s+wc): y = x1 - wc x2.
        self.a, self.b, self.c, self.d = ad, bd[:, 0], cd[0], float(dd[0, 0])
        self.reset()

    def reset(self) -> None:
        """Zero state (the floor at rest)."""
        self.x = np.zeros(2)

    def step(self, floor_acc_mps2: float) -> float:
        """Velocity at this instant, m/s, then advance one period with the acceleration held."""
        v = float(self.c @ self.x) + self.d * floor_acc_mps2
        self.x = self.a @ self.x + self.b * floor_acc_mps2
        return v


class SemiSkyhook(SemiActiveController):
    """On-off or continuous skyhook on a controllable damper.

    Parameters
    ----------
    damper : SemiActiveDamper
    mode : str
        ``"on-off"`` or ``"continuous"``.
    damping_ns_per_m : float
        Sky damping c_sky of the continuous law, N*s/m.
    cutoff_hz : float
        Corner of the floor-velocity filter, Hz.
    sample_time_s : float
    """

    def __init__(self, damper, mode: str, damping_ns_per_m: float, cutoff_hz: float, sample_time_s: float):
        super().__init__(damper, ("floor_acc", "stroke_vel"), sample_time_s, "semi-skyhook")
        self.mode = mode
        self.damping_ns_per_m = float(damping_ns_per_m)
        self.cutoff_hz = float(cutoff_hz)
        self._floor = FloorVelocityFilter(cutoff_hz, sample_time_s)

    def reset(self) -> None:
        """Floor at rest."""
        self._floor.reset()

    def law(self, seat_velocity_mps: float, stroke_vel_mps: float) -> float:
        """The coefficient for an absolute seat velocity and a stroke velocity, N*s/m."""
        d = self.damper
        if self.mode == "on-off":
            return d.c_max_ns_per_m if seat_velocity_mps * stroke_vel_mps > 0.0 else d.c_min_ns_per_m
        return d.coefficient_for_force(-self.damping_ns_per_m * seat_velocity_mps, stroke_vel_mps)

    def step(self, measurement: np.ndarray) -> float:
        """Estimate the seat's absolute velocity, apply the law."""
        v_rel = float(measurement[1])
        v_seat = v_rel + self._floor.step(float(measurement[0]))
        return self.command_coefficient(self.law(v_seat, v_rel))


@declare_options("semi-skyhook", ("mode", "damping_ns_per_m", "cutoff_hz"), command="damper_coefficient",
                 specs={"mode": OptionSpec("str"), "damping_ns_per_m": OptionSpec("float", 10.0, 2.0e4, "log"),
                        "cutoff_hz": OptionSpec("float", 0.01, 10.0, "log")})
def design_semi_skyhook(context, **options) -> SemiSkyhook:
    """Factory of the ``semi-skyhook`` entry point.

    Parameters
    ----------
    context : workbench.seat.design_context.DesignContext
        Must carry ``semi_active``; gives the controller rate.
    **options
        ``mode`` (``"on-off"``, default, or ``"continuous"``),
        ``damping_ns_per_m`` (sky damping of the continuous law, default
        750 N*s/m), ``cutoff_hz`` (floor-velocity filter corner, default 0.1 Hz).

    Returns
    -------
    SemiSkyhook

    Raises
    ------
    InputError
        Without a controllable damper; for an unknown mode or a non-positive
        number; for a corner not below a tenth of the controller rate.
    """
    damper = require_damper(context, "semi-skyhook")
    opts = dict(options)
    mode = opts.pop("mode", "on-off")
    if mode not in SKYHOOK_MODES:
        raise InputError(f"controller 'semi-skyhook': option mode must be one of {', '.join(SKYHOOK_MODES)}, "
                         f"got {mode!r}")
    c_sky = positive_number("controller 'semi-skyhook'", "damping_ns_per_m",
                            opts.pop("damping_ns_per_m", DEFAULT_SKY_DAMPING_NS_PER_M), kind="option")
    fc = positive_number("controller 'semi-skyhook'", "cutoff_hz", opts.pop("cutoff_hz", 0.1), kind="option")
    rate = float(context.controller_rate_hz)
    if fc >= 0.1 * rate:
        raise InputError(f"controller 'semi-skyhook': option cutoff_hz = {fc:g} Hz must be below a tenth of the "
                         f"controller rate ({rate:g} Hz)")
    return SemiSkyhook(damper, mode, c_sky, fc, 1.0 / rate)
