"""Stroke stiffening: a stiffer stroke regulation, blended in by how far the seat has been riding from centre.

The LQG and the force MPCs are designed on a stationary seat-class spectrum (EM1 by default), whose
low-frequency floor motion is small: they isolate the seat down to a fraction of a hertz.  A road
background (ISO 8608, a class B road at 20 m/s) moves the floor by centimetres below 1 Hz, so the
stroke sits at +30-40 mm for seconds, and a shock then finds a few millimetres of travel: the guard's
brake clips at the force limit and the seat takes a spike (the LQG 2.46 x passive's VDV on
``benchmarks/shock_road.toml``, road B, seed 1).  Stiffening adds the force a second design on the same
model, with the low-passed stroke priced ``stiffening_stroke_lf_weight`` (300) instead of ``stroke_lf_weight`` (3),
would add to the law's::

    dF = -(K_s - K) X^+,     F = F_law + S(E; e1, e2) dF,     E^2[k] = b E^2[k-1] + (1 - b) s[k]^2

with ``X^+`` the Kalman filter's estimate, ``E`` the stroke's mean-square envelope (``b = exp(-T / tau_a)``
while ``s^2`` is above ``E^2``, ``tau_a = stiffening_attack_s``, 0.5 s; ``b = exp(-T / tau)`` otherwise,
``tau = stiffening_time_s``, 2 s) and ``S`` the smoothstep from ``e1 = stiffening_from_m`` to ``e2 =
stiffening_to_m`` (by default 0.3 and 0.5 x the stroke limit: 15 and 25 mm on the default seat).  The fast
attack lets a shock's excursion (a ride shock's recovery swings the floor by more than the travel) stiffen the
law while it is under way; the slow release keeps the blend from swinging with a road's swell.  Both designs share the model and the filter (the filter does not depend on the
cost), so the blend is the LQG with the gain ``(1 - w) K + w K_s`` on the one estimate, exactly; the
MPCs add ``w dF`` to their first move.  Below ``e1`` the force is the law's exactly.  The blend is one-sided in
the stroke velocity ``v`` (the guard's estimate): ``w`` is multiplied by ``S(-sign(dF) v; -v0, v0)``, ``v0 =
stiffening_velocity_mps`` (0.1 m/s; 0: both ways), so the stiff design slows an excursion but does not pull the
seat back toward centre, which on a mild floor velocity step (a 3 m/s^2, 80 ms pulse the law isolates, its stroke
drifting to 40 mm) returned the seat at 1.4 m/s^2, 1.27 x passive's VDV (seventeenth pass; the product stays in [0, 1], the
range of frozen blends checked stable below; a blend that varies in time is not covered by that check, and the
studies' record tests watch for it).  EM1 itself reaches into
the band (the default study: the LQG's stroke r.m.s. 14.6 mm on the ideal truth, 12.8 mm on the realistic one,
and the envelope sits near 1.3 x the r.m.s.), so it costs some of the ride: SEAT 0.054 -> 0.127 ideal and
0.2136 -> 0.2313 realistic (0.066 and 0.2137 with a 2 s attack); a band from 20 to 30 mm spares EM1 but gives
back road D (docs/controllers.md, "Shocks", fourteenth and sixteenth passes).  The guard still acts after the blend.  The arithmetic
runs in the guard's step (:func:`workbench.physics.guard.stiffened_force_n`, compiled once for the
Python guard, the truth stepper and the MPC kernel; the C export's ``seat_endstop``).

Every blend ``w`` in [0, 1] is checked stable at design time (``A - B ((1 - w) K + w K_s)``, the
separation principle with the shared filter).  Stiffening needs the end-stop guard (it runs in the
guard's step) and the low-passed stroke state (``stroke_lf_weight > 0`` and ``stroke_lowpass_hz > 0``):
with the default options it is simply off where either is missing; asked for explicitly, it is an
error.  docs/controllers.md, "Shocks", fourteenth pass, has the measurements behind the defaults.

The skyhook has no design model to stiffen toward, so its stiffening force is a damper on the stroke's rate,
``dF = -c_st w_r (s - x_r)`` (:func:`attach_damping_stiffening`, ``stiffening_damping_n_s_per_m``, 1000 N s/m;
``x_r`` the stroke low-passed at :data:`controllers.skyhook.STROKE_RATE_HZ`, a skyhook state), blended in by
the same band, envelope and velocity factor (eighteenth pass).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from workbench.errors import InputError
from workbench.validation import positive_number

from .base import OptionSpec
from .observer import observer_law
from .riccati import discrete_lqr

__all__ = [
    "BAND_FRACTIONS",
    "DAMPING_STIFFENING_DEFAULTS",
    "DAMPING_STIFFENING_OPTION_SPECS",
    "STIFFENING_DEFAULTS",
    "STIFFENING_OPTION_NAMES",
    "STIFFENING_OPTION_SPECS",
    "StiffeningOptions",
    "attach_damping_stiffening",
    "attach_stiffening",
    "pop_damping_stiffening_options",
    "pop_stiffening_options",
    "stiffening_gain",
]

#: Defaults: the stiff design prices the low-passed stroke 300 (the law's 3), blended in from a 15 mm to a 25 mm
#: stroke envelope (rising over 0.5 s, falling over 2 s: the sixteenth pass; 72 shock cases above passive's VDV /
#: peak 3 / 10 -> 2 / 7, the realistic ride's VDV 0.825 -> 0.600 x passive at worst).  On benchmarks/shock_road.toml seeds 1-2 (docs/controllers.md, "Shocks", fourteenth pass)
#: the LQG's cases above passive's VDV went 7 -> 5 of 12 with 100 and -> 2 with 300 (1000: 2, but road D seed 2
#: 1.62 x); road B seed 1 2.46 / 2.31 -> 0.75 / 0.76 x passive's VDV (ideal / realistic truth); the shipped and
#: variety shock benchmarks (72 cases) no worse on any count, and their bumps, potholes and pulses within 0.002.
#: ``stiffening_from_m`` and ``stiffening_to_m`` default to :data:`BAND_FRACTIONS` of the stroke limit (None here):
#: 15 and 25 mm on the default 50 mm seat; a seat with more travel keeps its ride longer before stiffening.
STIFFENING_DEFAULTS = {"stiffening_stroke_lf_weight": 300.0, "stiffening_from_m": None, "stiffening_to_m": None,
                       "stiffening_time_s": 2.0, "stiffening_attack_s": 0.5, "stiffening_velocity_mps": 0.1}
#: (``stiffening_velocity_mps``, the seventeenth pass: benchmarks/shock_pulse_map.toml's LQG cases above passive's
#: VDV 34 -> 28 of 48, the 72 shock cases' above its peak 10 -> 9, EM1 SEAT 0.142 / 0.247 -> 0.130 / 0.243.)
#: The band's default edges as fractions of the stroke limit (the guard's travel).
BAND_FRACTIONS = (0.3, 0.5)
#: The options' names.
STIFFENING_OPTION_NAMES = tuple(STIFFENING_DEFAULTS)
#: Their types and search ranges (a tuner's trial with ``to <= from`` is a failed design).
STIFFENING_OPTION_SPECS = {"stiffening_stroke_lf_weight": OptionSpec("float", 0.0, 1.0e4),
                           "stiffening_from_m": OptionSpec("float", 1.0e-3, 0.05, "log"),
                           "stiffening_to_m": OptionSpec("float", 2.0e-3, 0.08, "log"),
                           "stiffening_time_s": OptionSpec("float", 0.1, 30.0, "log"),
                           "stiffening_attack_s": OptionSpec("float", 0.05, 30.0, "log"),
                           "stiffening_velocity_mps": OptionSpec("float", 0.0, 1.0)}
#: The skyhook's stiffening (:func:`attach_damping_stiffening`): a relative damper on the stroke's rate in place of
#: a stiffer design (the skyhook has no design model to stiffen), with the LQG's band, envelope and one-sided
#: velocity factor.  1000 N s/m (the suspension's own cs is 1500) measured on benchmarks/shock_scoreboard.py
#: (docs/controllers.md, "Shocks", eighteenth pass): the skyhook's cases above passive's seat VDV 1 -> 0 of the 72
#: and 4 -> 0 of the road rides' 12, its end-stop contact 6 -> 0 cases; its EM1 SEAT 0.302 / 0.431 -> 0.358 /
#: 0.460 (ideal / realistic) is the price.
DAMPING_STIFFENING_DEFAULTS = {"stiffening_damping_n_s_per_m": 1000.0,
                               **{k: v for k, v in STIFFENING_DEFAULTS.items() if k != "stiffening_stroke_lf_weight"}}
#: Their types and search ranges.
DAMPING_STIFFENING_OPTION_SPECS = {"stiffening_damping_n_s_per_m": OptionSpec("float", 0.0, 2.0e4),
                                   **{k: v for k, v in STIFFENING_OPTION_SPECS.items()
                                      if k != "stiffening_stroke_lf_weight"}}
#: Blends checked stable at design time.
_CHECKED_BLENDS = np.linspace(0.0, 1.0, 11)


@dataclass(frozen=True)
class StiffeningOptions:
    """The stiffening's options (:data:`STIFFENING_DEFAULTS`)."""

    stroke_lf_weight: float
    """The stiff design's price of the low-passed stroke (0: no stiffening)."""
    from_m: float | None
    """e1: the stroke envelope at which the stiffening starts, m (None: 0.3 x the stroke limit)."""
    to_m: float | None
    """e2: the stroke envelope at and above which it is whole, m (None: 0.5 x the stroke limit)."""
    time_s: float
    """tau: the time constant of the stroke's mean-square envelope while it falls, s."""
    attack_s: float
    """tau_a: its time constant while it rises, s."""
    velocity_mps: float
    """v0: the stiffening slows the stroke's motion, and fades over +-v0 of stroke velocity where it would push
    along it, m/s (0: both ways)."""
    explicit: tuple = ()
    """The options given (a missing guard or low-passed stroke is an error for these, else stiffening is off)."""
    damping_n_s_per_m: float = 0.0
    """c_st: the skyhook's stiffening damper on the stroke's rate, N s/m (0: none; the LQG's is its design)."""


def pop_stiffening_options(opts: dict, owner: str) -> StiffeningOptions:
    """Take the stiffening options out of ``opts`` (validated).

    Raises
    ------
    InputError
        A negative weight, a non-positive band edge or time, or ``stiffening_to_m <= stiffening_from_m``.
    """
    weight, band, given = _pop_options(opts, owner, STIFFENING_DEFAULTS, "stiffening_stroke_lf_weight", "")
    return StiffeningOptions(weight, *band, given)


def _pop_options(opts: dict, owner: str, defaults: dict, strength: str, unit: str) -> tuple:
    """``(strength, (e1, e2, tau, tau_a, v0), the names given)``: a stiffening's options popped from ``opts`` over
    ``defaults`` and validated; ``strength`` names its non-negative size (the stiff weight, the damping)."""
    who = f"controller '{owner}'"
    given = tuple(k for k in defaults if k in opts)
    v = {k: opts.pop(k, d) for k, d in defaults.items()}
    size = positive_number(who, strength, v[strength], unit, allow_zero=True, kind="option")
    return size, _band_options(v, who), given


def _band_options(v: dict, who: str) -> tuple:
    """``(e1, e2, tau, tau_a, v0)`` from the option values ``v`` (validated), the part every stiffening shares."""
    lo, hi = (None if v[name] is None else positive_number(who, name, v[name], "m", kind="option")
              for name in ("stiffening_from_m", "stiffening_to_m"))
    tau = positive_number(who, "stiffening_time_s", v["stiffening_time_s"], "s", kind="option")
    attack = positive_number(who, "stiffening_attack_s", v["stiffening_attack_s"], "s", kind="option")
    velocity = positive_number(who, "stiffening_velocity_mps", v["stiffening_velocity_mps"], "m/s", allow_zero=True,
                               kind="option")
    if lo is not None and hi is not None and hi <= lo:
        raise InputError(f"{who}: option stiffening_to_m must be above stiffening_from_m ({lo:g} m)")
    return lo, hi, tau, attack, velocity


def pop_damping_stiffening_options(opts: dict, owner: str) -> StiffeningOptions:
    """Take the skyhook's stiffening options (:data:`DAMPING_STIFFENING_DEFAULTS`) out of ``opts`` (validated).

    Raises
    ------
    InputError
        A negative damping, a non-positive band edge or time, or ``stiffening_to_m <= stiffening_from_m``.
    """
    damping, band, given = _pop_options(opts, owner, DAMPING_STIFFENING_DEFAULTS, "stiffening_damping_n_s_per_m",
                                        "N s/m")
    return StiffeningOptions(0.0, *band, given, damping)


def band_m(options: StiffeningOptions, travel_m: float, owner: str) -> tuple[float, float]:
    """The band ``(e1, e2)``, m: the options' edges, or :data:`BAND_FRACTIONS` of the travel where not given.

    Raises
    ------
    InputError
        ``e2 <= e1`` once the defaults are filled in (one edge given beyond the other's default).
    """
    lo = BAND_FRACTIONS[0] * travel_m if options.from_m is None else options.from_m
    hi = BAND_FRACTIONS[1] * travel_m if options.to_m is None else options.to_m
    if hi <= lo:
        raise InputError(f"controller '{owner}': option stiffening_to_m must be above stiffening_from_m ({lo:g} m; "
                         f"the defaults are {BAND_FRACTIONS[0]:g} and {BAND_FRACTIONS[1]:g} x the stroke limit "
                         f"{travel_m:g} m)")
    return lo, hi


def stiffening_gain(design, options: StiffeningOptions, owner: str) -> np.ndarray | None:
    """``dK = -(K_s - K)``: the stiffening force is ``dK X^+`` (N) on the filter's estimate.

    Parameters
    ----------
    design : controllers.observer.ObserverDesign
        The law's design.
    options : StiffeningOptions
    owner : str

    Returns
    -------
    ndarray, shape (n,), or None
        None when there is nothing to stiffen (weight 0, or the stiff weight equal to the law's) or, with the
        default options, when the model has no low-passed stroke.

    Raises
    ------
    InputError
        The stiffening asked for explicitly on a design without the low-passed stroke, or a blend that is not
        stable.
    """
    who = f"controller '{owner}'"
    if options.stroke_lf_weight == 0.0 or options.stroke_lf_weight == design.weights.stroke_lf_weight:
        return None
    if "stroke_lf" not in design.model.rows:
        if options.explicit:
            raise InputError(f"{who}: option {options.explicit[0]} needs the low-passed stroke in the design "
                             f"(stroke_lf_weight > 0 and stroke_lowpass_hz > 0); set "
                             f"stiffening_stroke_lf_weight = 0")
        return None
    sampled = design.model.discretise(1.0 / design.sampled.period_s,
                                      dataclasses.replace(design.weights, stroke_lf_weight=options.stroke_lf_weight))
    k_stiff, _ = discrete_lqr(sampled, owner)
    gain = -(k_stiff - design.gain).reshape(-1)
    ad, bd = design.sampled.ad, design.sampled.bd
    for w in _CHECKED_BLENDS:
        rho = float(np.max(np.abs(np.linalg.eigvals(ad - bd @ ((1.0 - w) * design.gain + w * k_stiff)))))
        if rho >= 1.0:
            raise InputError(f"{who}: the stiffened law at blend {w:.1f} is unstable (spectral radius {rho:.6f}); "
                             f"lower stiffening_stroke_lf_weight")
    return gain


def _law_rows(design, gain: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The stiffening force ``dK X^+`` as rows ``(c_s, d_s)`` on the observer law's state and measurement.

    :func:`controllers.observer.observer_law` writes the force as ``c x + d m``, linear in ``-K``; the law of
    ``-dK`` in place of ``K`` gives the rows of ``dK X^+``."""
    d = design
    law = observer_law(d.sampled.ad, d.sampled.bd, -gain.reshape(1, -1), d.filter_gain, d.cm, d.dm)
    return np.asarray(law.c, dtype=float).reshape(-1), np.asarray(law.d, dtype=float).reshape(-1)


def attach_stiffening(controller, options: StiffeningOptions, owner: str):
    """Give a guarded LQG (:class:`controllers.linear.LinearController`) or force MPC its stiffening.

    Sets the guard's band and time (:class:`controllers.endstop.GuardParameters`) and either the guard's
    ``stiffening_rows`` (a linear law) or the MPC's ``stiffening_gain``.

    Returns
    -------
    object
        ``controller``.

    Raises
    ------
    InputError
        Stiffening asked for explicitly with the guard off, or what :func:`stiffening_gain` raises.
    """
    guard = getattr(controller, "guard", None)
    if guard is None:
        if options.explicit and options.stroke_lf_weight > 0:
            raise _needs_the_guard(owner, options, "stiffening_stroke_lf_weight")
        return controller
    gain = stiffening_gain(controller.design, options, owner)
    if gain is None:
        return controller
    _set_band(guard, options, owner)
    if hasattr(controller, "stiffening_gain"):  # an MPC: dK on its filtered state
        controller.stiffening_gain = gain
    else:
        guard.stiffening_rows = _law_rows(controller.design, gain)
    return controller


def _needs_the_guard(owner: str, options: StiffeningOptions, strength: str) -> InputError:
    """The one line for a stiffening option given to a controller without the end-stop guard."""
    return InputError(f"controller '{owner}': option {options.explicit[0]} needs the end-stop guard (it runs in the "
                      f"guard's step); set endstop_guard = true or {strength} = 0")


def _set_band(guard, options: StiffeningOptions, owner: str) -> None:
    """The guard's stiffening band, envelope times and velocity factor from ``options``."""
    lo, hi = band_m(options, guard.params.travel_m, owner)
    guard.set_parameters(dataclasses.replace(guard.params, stiffen_from_m=lo, stiffen_to_m=hi,
                                             stiffen_time_s=options.time_s, stiffen_attack_s=options.attack_s,
                                             stiffen_velocity_mps=options.velocity_mps))


def attach_damping_stiffening(controller, options: StiffeningOptions, owner: str):
    """Give a guarded skyhook its stiffening: a damper on the stroke's rate, ``dF = -c_st r``, blended in by the
    guard exactly as the LQG's stiffer design (:func:`workbench.physics.guard.stiffened_force_n`).

    ``r = w_r (s - x_r)`` is the rate of the stroke ``s`` below ``w_r``, ``x_r`` the stroke low-passed at ``w_r``
    (the controller's state ``controller.stroke_rate_state``, :class:`controllers.skyhook.Skyhook`), so the force is
    the guard's stiffening rows ``c_s x + d_s m`` with ``c_s[x_r] = c_st w_r`` and ``d_s[stroke] = -c_st w_r``.
    Why: the skyhook holds the seat still in space whatever the stroke does; on a road's swell or after a shock
    the stroke then rides near a stop and the next shock finds no travel.  While the stroke's envelope says the
    travel is in use, the damper slows the stroke's motion (one-sided: it fades where it would push along it).

    Returns
    -------
    object
        ``controller``.

    Raises
    ------
    InputError
        The stiffening asked for explicitly with the guard off.
    """
    guard = getattr(controller, "guard", None)
    if options.damping_n_s_per_m == 0.0:
        return controller
    if guard is None or getattr(controller, "stroke_rate_state", None) is None:
        if options.explicit:
            raise _needs_the_guard(owner, options, "stiffening_damping_n_s_per_m")
        return controller
    _set_band(guard, options, owner)
    k = options.damping_n_s_per_m * controller.stroke_rate_per_s
    c_s = np.zeros(np.asarray(controller.a).shape[0])
    c_s[controller.stroke_rate_state] = k
    d_s = np.zeros(len(controller.measurement_names))
    d_s[controller.measurement_names.index("stroke")] = -k
    guard.stiffening_rows = (c_s, d_s)
    return controller
