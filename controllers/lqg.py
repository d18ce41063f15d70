"""LQG: the discrete LQR on a Kalman filter that reads what a real seat can measure.

Sensors (entry point ``lqg``): the floor (seat-base) accelerometer
``floor_acc``, the seat-frame accelerometer ``seat_acc`` and the stroke sensor
``stroke``; never the head.  Default noise levels (standard deviations at the
controller rate): 0.02 m/s^2 for the floor accelerometer (a MEMS accelerometer
band-limited to 50 Hz), 0.1 mm for the stroke (a 12-bit encoder over 100 mm
gives 0.024 mm quantisation; 0.1 mm leaves room for mounting play), and
0.1 m/s^2 for the seat-frame accelerometer: its sensor noise is 0.02 m/s^2 too,
the rest is a margin for model error.  Above ~50 Hz the seat frame's response
to the force depends on how much of the pelvis moves with it (``c1 ~ 1e4 N s/m``
against ``m1``), which the occupant's mass changes; a filter that trusts
``seat_acc`` to 0.02 m/s^2 puts loop gain there once the rate allows it, and
the nominal design at 250 Hz went unstable at 60-90 Hz on every occupant above
~66 kg (111 of the 200 of ``studies/occupant_variation.toml``; at 100 Hz all
were stable).  With 0.1 m/s^2 all 200 are stable at 100, 250 and 500 Hz, and
the nominal SEAT moves by 0.001.  The
disturbance (shaping-filter) and weighting-filter states are estimated with the
rest.  The law is linear below the force limit: ``linear_law()`` gives it to
the simulator's fast path and to the closed-loop frequency response.  At the
limit the command is clipped and the filter predicts with the clipped force
(anti-windup, :func:`controllers.observer.observer_law`): ``u = C x + D y;
cmd = clip(u); x <- A x + B y + E (cmd - u)``.  The default options are the
realism ones (:mod:`controllers.options`; docs/controllers.md, "Realism").
"""

from __future__ import annotations

from .base import declare_options
from .endstop import GUARD_OPTION_NAMES, GUARD_OPTION_SPECS, attach_guard, split_guard_options
from .linear import LinearController
from .observer import DEFAULT_SENSORS, build_observer_controller
from .stiffening import STIFFENING_OPTION_NAMES, STIFFENING_OPTION_SPECS, attach_stiffening, pop_stiffening_options
from .options import (ACTIVE_DEFAULTS, COMMON_OPTION_NAMES, COMMON_OPTION_SPECS, NOISE_OPTION_NAMES, NOISE_OPTION_SPECS,
                      pop_common_options, pop_noise_options)

__all__ = [
    "design_lqg",
]


@declare_options("lqg", COMMON_OPTION_NAMES + NOISE_OPTION_NAMES + GUARD_OPTION_NAMES + STIFFENING_OPTION_NAMES,
                 specs={**COMMON_OPTION_SPECS, **NOISE_OPTION_SPECS, **GUARD_OPTION_SPECS, **STIFFENING_OPTION_SPECS})
def design_lqg(context, **options) -> LinearController:
    """Factory of the ``lqg`` entry point.

    Parameters
    ----------
    context : workbench.seat.design_context.DesignContext
    **options
        ``stroke_weight``, ``force_weight``, ``stroke_rms_target_m``,
        ``emphasis_weight``, ``broadband_psd_m2ps4_per_hz`` (see
        :class:`controllers.options.CommonOptions`; the defaults are
        :data:`controllers.options.ACTIVE_DEFAULTS`: seat weight 100), and ``floor_noise_mps2``, ``seat_noise_mps2``,
        ``stroke_noise_m`` (sensor noise levels, defaults :data:`controllers.options.DEFAULT_NOISE`), and the
        end-stop guard's (:mod:`controllers.endstop`; on by default, ``endstop_guard = false`` turns it off), and
        the stroke stiffening's (:mod:`controllers.stiffening`; on with the guard, ``stiffening_stroke_lf_weight = 0``
        turns it off).

    Returns
    -------
    LinearController
        Measures ``("floor_acc", "seat_acc", "stroke")``; with the guard (the default) it has no
        ``linear_law()`` but keeps the law as ``small_signal_law()``.

    Raises
    ------
    InputError
        For an unknown or invalid option, or a plant the design rejects.
    """
    opts, guard = split_guard_options(options)
    stiffening = pop_stiffening_options(opts, "lqg")
    common = pop_common_options(opts, "lqg", ACTIVE_DEFAULTS)
    noise = pop_noise_options(opts, "lqg", context)
    model = common.model(context)
    controller = build_observer_controller(model, DEFAULT_SENSORS, noise, common, name="lqg")
    return attach_stiffening(attach_guard(controller, guard, "lqg", context), stiffening, "lqg")
