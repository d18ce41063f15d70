"""The full-information LQR (entry point ``lqr``): the bound the realisable designs are measured against.

:func:`design_lqr` is the full-information controller on a real simulator: it
reads the plant state and the floor accelerometer; the disturbance-filter and
weighting-filter states, which no sensor sees, are estimated from those by a
Kalman filter with very small measurement noise (:mod:`controllers.observer`).
The Riccati solves and their checks are in :mod:`controllers.riccati`.
"""

from __future__ import annotations

from workbench.validation import positive_number

from .base import declare_options
from .observer import build_observer_controller
from .options import COMMON_OPTION_NAMES, COMMON_OPTION_SPECS, IDEAL_MODEL_OPTIONS, NOISE_OPTION_SPECS, pop_common_options

__all__ = [
    "design_lqr",
]


@declare_options("lqr", COMMON_OPTION_NAMES + ("floor_noise_mps2",),
                 specs={**COMMON_OPTION_SPECS, "floor_noise_mps2": NOISE_OPTION_SPECS["floor_noise_mps2"]})
def design_lqr(context, **options):
    """Factory of the ``lqr`` entry point: the full-information LQR at the controller rate.

    Parameters
    ----------
    context : workbench.seat.design_context.DesignContext
    **options
        The common options with the ideal-model defaults
        (:data:`controllers.options.IDEAL_MODEL_OPTIONS`): ``stroke_weight`` (default 0.3),
        ``force_weight`` (default 0.01),
        ``stroke_rms_target_m`` (tune ``stroke_weight`` so the predicted
        stroke r.m.s. equals this), ``emphasis_weight`` (default 1000),
        ``broadband_psd_m2ps4_per_hz`` (default 0.01), ``floor_noise_mps2`` (default 1e-3:
        the floor accelerometer's noise, small: "full information").

    Returns
    -------
    controllers.linear.LinearController
        Measures ``("state", "floor_acc")``; has ``linear_law()``, and
        ``predicted`` (the closed-loop covariance figures).
    """
    opts = dict(options)
    # The full-information bound keeps the ideal-model weights: it reads the plant state (no rig
    # can), so it is the reference the realisable designs are measured against, not one to run on a rig.
    common = pop_common_options(opts, "lqr", IDEAL_MODEL_OPTIONS)
    floor_noise = positive_number("controller 'lqr'", "floor_noise_mps2", opts.pop("floor_noise_mps2", 1e-3),
                                  "m/s^2", kind="option")
    model = common.model(context)
    # The plant state is measured exactly in simulation; a tiny noise keeps the
    # filter's Riccati equation regular.
    noise = {"state": 1e-6, "floor_acc": floor_noise}
    return build_observer_controller(model, ("state", "floor_acc"), noise, common, name="lqr")

