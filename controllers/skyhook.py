"""Skyhook damping, the classic baseline: ``F = -c_sky v_frame``.

The absolute vertical velocity of the seat frame is not measured by anything
on a seat; it is estimated from the seat-frame accelerometer (``seat_acc``)
with a leaky integrator ``1/(s + 2 pi f_c)``, discretised exactly for a held
acceleration: ``v[k] = alpha v[k-1] + beta a[k]``, ``alpha = exp(-w_c T)``,
``beta = (1 - alpha)/w_c``.  The leak removes the accelerometer's offset
(a pure integrator would drift without bound).  The default corner is
:data:`CUTOFF_HZ` = 1 Hz (0.15 Hz until issue 23's third shock pass): at the
seat's 1.5 Hz it costs about 34 degrees of phase (0.15 Hz: 6), which the ideal
EM1 pays (SEAT 0.265 -> 0.302), but after a floor velocity step the estimate
forgets the step in 0.16 s in place of 1.1 s, so the law stops pushing the seat
against the floor's new velocity and the end-stop guard needs less braking
(docs/controllers.md, "Shocks", third pass).  The law is linear, so the
simulator's fast path and the frequency response apply.
"""

from __future__ import annotations

import math

from workbench.errors import InputError
from workbench.validation import positive_number

from .base import OptionSpec, declare_options
from .endstop import (FLOOR_READING_OPTIONS, GUARD_DEFAULTS, GUARD_OPTION_NAMES, GUARD_OPTION_SPECS,
                      SKYHOOK_GUARD_DEFAULTS, attach_guard, split_guard_options)
from .linear import LinearController
from .stiffening import (DAMPING_STIFFENING_DEFAULTS, DAMPING_STIFFENING_OPTION_SPECS, attach_damping_stiffening,
                         pop_damping_stiffening_options)

__all__ = [
    "CUTOFF_HZ",
    "STROKE_RATE_HZ",
    "Skyhook",
    "design_skyhook",
]


#: Default leak corner of the velocity estimate, Hz.  Measured on the 60 s shocks study's inputs (studies/shocks.toml,
#: passive and skyhook only, --workers 1; docs/controllers.md "Shocks", third pass), 0.15 -> 1.0 Hz: realistic pulse
#: VDV 0.903 -> 0.845 (passive 1.138), Dz 4.43 -> 3.58 (passive 4.15); realistic 10 cm bump peak 4.15 -> 3.94 and
#: pothole peak 2.67 -> 2.55 (passive 4.00, 2.62: both were above); realistic shock ride 2.888 -> 2.853; the
#: ideal shock ride 2.738 -> 3.210 (peak 5.70 -> 6.31, passive 4.19 / 4.79) and the default study's EM1 SEAT
#: 0.265 -> 0.302 ideal, 0.426 -> 0.435 realistic are the price.
CUTOFF_HZ = 1.0
#: Corner of the stroke-rate estimate the skyhook's stiffening damper reads (:func:`controllers.stiffening.
#: attach_damping_stiffening`), Hz: the LQG's guard's stroke-velocity filter (20 Hz).
STROKE_RATE_HZ = GUARD_DEFAULTS["endstop_velocity_hz"]


class Skyhook(LinearController):
    """``F[k] = -c_sky v[k]`` with ``v`` the leaky integral of the seat-frame acceleration.

    Parameters
    ----------
    damping_n_s_per_m : float
        Skyhook damping c_sky, N s/m (> 0).
    cutoff_hz : float
        Leak corner f_c of the integrator, Hz (> 0, below half the rate).
    sample_time_s : float
        Controller period T, s.
    read_stroke : bool
        Also read ``stroke`` (with a zero gain): what the end-stop guard needs.
    read_floor : bool
        With ``read_stroke``, also read ``floor_acc`` (with a zero gain, after the stroke): what the guard's
        floor credit needs.
    stroke_rate_hz : float, optional
        With ``read_stroke``, a second state: the stroke low-passed at this corner, ``x_r[k+1] = x_r[k] + g (s[k] -
        x_r[k])``, ``g = 1 - exp(-w_r T)``, with a zero gain on the force, so that ``w_r (s - x_r)`` is the
        stroke's rate below ``w_r`` (what the stiffening damper reads, :func:`controllers.stiffening.
        attach_damping_stiffening`).  ``stroke_rate_state`` is its index and ``stroke_rate_per_s`` is ``w_r``
        (both None without it).
    """

    def __init__(self, damping_n_s_per_m: float, cutoff_hz: float, sample_time_s: float, *,
                 read_stroke: bool = False, read_floor: bool = False, stroke_rate_hz: float | None = None):
        damping_n_s_per_m, cutoff_hz, sample_time_s = (
            positive_number("controller 'skyhook'", name, v, unit, kind="parameter")
            for name, v, unit in (("damping_n_s_per_m", damping_n_s_per_m, "N s/m"), ("cutoff_hz", cutoff_hz, "Hz"),
                                  ("sample_time_s", sample_time_s, "s")))
        if cutoff_hz * sample_time_s >= 0.5:
            raise InputError(f"controller 'skyhook': cutoff_hz = {cutoff_hz:g} Hz is not below half the "
                             f"controller rate")
        wc = 2.0 * math.pi * cutoff_hz
        alpha = math.exp(-wc * sample_time_s)
        beta = (1.0 - alpha) / wc
        c = float(damping_n_s_per_m)
        # state xc = v[k-1]; v[k] = alpha xc + beta a[k]; u = -c v[k]; xc+ = v[k]; the guard's reads at zero gain
        guard_reads = ("stroke", "floor_acc") if read_stroke and read_floor else ("stroke",) if read_stroke else ()
        names, zeros = ("seat_acc", *guard_reads), [0.0] * len(guard_reads)
        a, b, c_row, d_row = [[alpha]], [[beta, *zeros]], [[-c * alpha]], [[-c * beta, *zeros]]
        self.stroke_rate_state = self.stroke_rate_per_s = None
        if stroke_rate_hz is not None:
            stroke_rate_hz = positive_number("controller 'skyhook'", "stroke_rate_hz", stroke_rate_hz, "Hz",
                                             kind="parameter")
            if not read_stroke:
                raise InputError("controller 'skyhook': a stroke-rate state needs the stroke measurement")
            wr = 2.0 * math.pi * stroke_rate_hz
            g = 1.0 - math.exp(-wr * sample_time_s)
            # x_r+ = (1 - g) x_r + g s: the stroke, second in the measurement vector
            a = [[alpha, 0.0], [0.0, 1.0 - g]]
            b = [b[0], [0.0, g, *zeros[1:]]]
            c_row = [[-c * alpha, 0.0]]
            self.stroke_rate_state, self.stroke_rate_per_s = 1, wr
        super().__init__(a, b, c_row, d_row, names, sample_time_s, name="skyhook")
        self.damping_n_s_per_m = c
        self.cutoff_hz = float(cutoff_hz)


@declare_options("skyhook", ("damping_n_s_per_m", "cutoff_hz") + GUARD_OPTION_NAMES + tuple(DAMPING_STIFFENING_DEFAULTS),
                 specs={"damping_n_s_per_m": OptionSpec("float", 10.0, 2.0e4, "log"),
                        "cutoff_hz": OptionSpec("float", 0.01, 10.0, "log"), **GUARD_OPTION_SPECS,
                        **DAMPING_STIFFENING_OPTION_SPECS})
def design_skyhook(context, **options) -> Skyhook:
    """Factory of the ``skyhook`` entry point.

    Parameters
    ----------
    context : workbench.seat.design_context.DesignContext
        Gives the controller rate.
    **options
        ``damping_n_s_per_m`` (default 1500 N s/m), ``cutoff_hz`` (default :data:`CUTOFF_HZ`, 1 Hz), and the end-stop
        guard's (:mod:`controllers.endstop`; on by default, onset 0.7 and full authority 3.5 m/s^2, a 40 Hz stroke-velocity filter
        (:data:`~controllers.endstop.SKYHOOK_GUARD_DEFAULTS`), clipped to the context's force limit;
        ``endstop_guard = false`` turns it off), and the stiffening's
        (:data:`~controllers.stiffening.DAMPING_STIFFENING_DEFAULTS`: a 1000 N s/m damper on the stroke's rate
        below :data:`STROKE_RATE_HZ`, blended in from a 15 to a 25 mm stroke envelope where it slows the stroke;
        ``stiffening_damping_n_s_per_m = 0`` turns it off; it needs the guard).

    Returns
    -------
    Skyhook
        Reads ``("seat_acc", "stroke", "floor_acc")`` with the guard (the stroke and the floor acceleration
        only through it; ``("seat_acc", "stroke")`` with ``endstop_floor_credit = 0`` and ``shock_fade = 0``, its
        default), ``("seat_acc",)`` without.

    Raises
    ------
    InputError
        For an unknown or non-positive option.
    """
    opts, guard = split_guard_options(options)
    stiffening = pop_damping_stiffening_options(opts, "skyhook")
    c = opts.pop("damping_n_s_per_m", 1500.0)
    fc = opts.pop("cutoff_hz", CUTOFF_HZ)
    on = guard.get("endstop_guard", True)
    defaults = {**GUARD_DEFAULTS, **SKYHOOK_GUARD_DEFAULTS}

    def _positive(name):  # a guard option that reads the floor acceleration, above 0 (bad values: pop_guard's)
        v = guard.get(name, defaults[name])
        return isinstance(v, (int, float)) and not isinstance(v, bool) and v > 0

    read_floor = on is True and any(_positive(name) for name in FLOOR_READING_OPTIONS)
    rate = STROKE_RATE_HZ if on is True and stiffening.damping_n_s_per_m > 0 else None
    controller = attach_guard(Skyhook(c, fc, 1.0 / context.controller_rate_hz, read_stroke=on is True,
                                      read_floor=read_floor, stroke_rate_hz=rate),
                              guard, "skyhook", context, defaults=SKYHOOK_GUARD_DEFAULTS)
    return attach_damping_stiffening(controller, stiffening, "skyhook")
