"""The end-stop guard: stroke-dependent authority shared by skyhook, lqg and the force MPCs.

A linear law (or an MPC planning on a stationary floor model) does not know how
much stroke is left when a shock arrives.  The guard sits after the law and
reads the stroke sensor.  Per controller sample ``k`` (period ``T``):

1. stroke velocity, the filtered difference of the stroke sensor (first order, corner ``f_v``)::

       v[k] = alpha v[k-1] + (1 - alpha) (s[k] - s[k-1]) / T,   alpha = exp(-2 pi f_v T),  v[0] = 0

2. distance to the stop the seat moves toward, short of a margin, and the deceleration that stops
   the relative motion there::

       d = max(travel - margin - sign(v) s, d_min),   a_req = v^2 / (2 d)

   (``d_min``, option ``endstop_min_distance_m``: 2 mm for the LQG and the MPCs, 1 mm for the skyhook; it caps the
   brake's velocity gain ``m_eff |v| / d`` near the margin, where with an actuator's lag the brake chattered,
   docs/controllers.md "Shocks", fifteenth pass)

   (``sign(v) s``: the stop ahead is the one the seat moves toward, so ``a_req`` is continuous
   in ``s`` and, being ``v^2``-proportional, in ``v`` too: 0 at ``v = 0``);
3. the deceleration of the relative motion the law and the suspension already give, and two smooth
   weights (smoothstep ``S(x; lo, hi)``: 0 below ``lo``, 1 above ``hi``, continuous with a continuous
   slope, so the force never switches): one on the gap between the two decelerations, one on the
   stroke's position in the last ``zone`` before the margin::

       P = ks s + cs v                                    (what the spring and damper take off the frame)
       a_law = max(-sign(v) (F_law' - P) / m_eff, 0) + k_fl max(sign(v) a_floor, 0)
       w = max(S(a_req - a_law; a_on, a_full), S(|s|; travel - margin - zone, travel - margin))

   The second term of ``a_law`` is the floor's own share (``k_fl``, option ``endstop_floor_credit``;
   ``a_floor`` the measured floor acceleration): the stroke is the seat's motion over the floor's, so a
   floor decelerating with the sign of ``v`` takes the relative velocity back by itself, as at a bump's
   crest or a pothole's bottom, and the guard need not brake for it.  A floor that pushes the stroke
   toward the stop counts nothing (the brake's ``a_req`` already rises with ``v``).

4. the force: the law's force (for the LQG and the force MPCs with their stroke stiffening added first,
   ``F_law + S(E; e1, e2) dF``, :mod:`controllers.stiffening`), faded while the floor's acceleration is a shock's (``D``, option ``shock_fade``;
   ``a1``, ``a2`` options ``shock_fade_onset_mps2``, ``shock_fade_full_mps2``;
   :func:`workbench.physics.guard.faded_force_n`), blended toward the force
   that makes the suspension's net force ``m_eff a_req`` against the motion (with a return spring
   ``ks`` beyond the zone's start, so the seat leaves the zone), then clipped to the force limit::

       F_law' = F_law (1 - D S(|a_floor|; a1, a2))
       F_brake = P - m_eff v |v| / (2 d) - sign(s) ks max(|s| - (travel - margin - zone), 0)
       F = clip(F_law' + w (F_brake - F_law'), -F_max, F_max)

   With ``w = 1`` on a stroke approaching a stop, ``F_brake`` stops the mass ``m_eff`` (the seat
   frame and the occupant it carries) at the margin.  Once the motion slows or the law brakes
   enough (``a_req - a_law < a_on``) and the stroke is out of the zone, the law has the seat back.

5. outside the zone, a correction ``c = F - F_law`` that grows (or changes sign) reaches its target gradually,
   by ``min(1, T |v| / (k_e d))`` of the step per sample (``k_e``, option ``endstop_engage_fraction``; 0: at
   once): a brake needed within ``t_hit = d / |v|`` ramps over about ``k_e t_hit``, so the guard does not step
   the force on the seat frame when a bump's rise first asks for it; a shrinking correction, one inside
   the zone, is taken at once (:func:`workbench.physics.guard.engaged_force_n`, the guard's one state besides
   the velocity filter).

6. the friction compensation (``F_c``, option ``friction_compensation_n``; 0: none), added last and clipped
   again: the force that cancels the frame's Coulomb friction while the stroke returns from a shock, flipped
   with the friction at the predicted reversal (:func:`workbench.physics.guard.friction_compensation_n`)::

       v_p = v - tau a_floor
       F_fc = F_c sign(v_p) S(|v_p|; v_s, 2 v_s) (1 - S(|v_p|; v_f, 2 v_f)) S(|a_floor|; a_f1, a_f2)
              S(-sign(v_p) s; 0, s_r)

   (``tau``, ``v_s``, ``v_f``, ``a_f1``, ``a_f2``, ``s_r``: options ``friction_lead_s``,
   ``friction_velocity_mps``, ``friction_fade_mps``, ``friction_onset_mps2``, ``friction_full_mps2``,
   ``friction_return_m``).  The LQG's and the MPCs' default is ``F_c`` = 40 N, the realistic truth's friction;
   the skyhook's is 0.

``travel`` is the design context's ``stroke_limit_m`` (the study's end-stops sit there).  While the
seat is far from the stops (``a_req - a_law <= a_on`` and outside the zone) and the floor's acceleration is
below the fade's and the friction compensation's onsets the force is the law's exactly.  A
controller with the guard has no ``linear_law()`` (it is not linear), but its
``small_signal_law()`` is the law's: near the operating point the guard is inactive.  A linear law
with the guard offers ``guarded_law()`` (:meth:`controllers.linear.LinearController.guarded_law`), so
the truth simulator runs both compiled.  The arithmetic is written once, in
:mod:`workbench.physics.guard` (``guarded_force_n``, ``engaged_force_n`` and ``guard_step``, one sample of
both after the velocity filter); :func:`guard_force` and :meth:`EndstopGuard.apply` call it, with the parameters of :meth:`GuardParameters.arguments`.  The C export
runs the same arithmetic after the law (:func:`controllers.export.c_common.endstop_c`); the
version-1 JSON cannot carry it and is refused (turn the guard off with ``endstop_guard = false``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from workbench.errors import InputError
from workbench.physics.guard import (D_MIN_M, GUARD_ARGUMENTS, faded_force_n, friction_compensated_force_n,
                                     guarded_force_n, smoothstep)
from workbench.validation import positive_number

from .base import OptionSpec

__all__ = [
    "GUARD_DEFAULTS",
    "SKYHOOK_GUARD_DEFAULTS",
    "FLOOR_READING_OPTIONS",
    "GUARD_OPTION_NAMES",
    "GUARD_OPTION_SPECS",
    "EndstopGuard",
    "GuardParameters",
    "blend_weight",
    "guard_force",
    "pop_guard",
]

#: Defaults of the guard's options (docs/controllers.md, "Shocks", for the measurements behind them).  The margin
#: was 5 mm: 2 mm lets the brake use 3 mm more of the travel, which on the 60 s shock ride (studies/shocks.toml)
#: took the LQG's seat VDV from 4.387 to 3.852 (ideal truth, passive 4.195) and 4.343 to 3.455 (realistic,
#: passive 5.189), peaks 9.54 -> 8.39 and 9.57 -> 7.58, with no stop contact (stroke max 49.1 / 47.0 mm).
#: The gradual engagement (``endstop_engage_fraction`` 0.05, was 0: at once) removes the force step with which the
#: guard met a bump's rise: benchmarks/shock_variety.toml LQG peaks above passive 16 -> 8 of 24 cases (15 cm bump
#: ideal 0.790 / 1.200 -> 0.582 / 0.960 x passive's VDV / peak), skyhook VDV above passive 2 -> 0, for 5-10 % on
#: the pulses (studies/shocks.toml realistic pulse LQG 0.858 -> 0.916 x, median of seeds 1-6); the MPCs too since
#: their horizon is 0.05 s again (controllers.mpc.ACTIVE_HORIZON_S; at 0.084 s their stroke rows, not the guard,
#: made their bumps' excess).
#: The floor credit (1: the measured floor deceleration counts whole) and onset / full 0.7 / 3 m/s^2 (were 0 and
#: 1 / 4): on studies/shocks.toml and benchmarks/shock_variety.toml (docs/controllers.md, "Shocks", ninth pass) the
#: guard no longer brakes a bump's crest or a pothole's bottom that the floor reverses by itself (LQG 15 cm bump
#: VDV 1.23 -> 0.79 x passive, 10 cm pothole 1.26 -> 0.95 x, ideal truth), which let it brake a pulse earlier
#: (realistic 15 m/s^2 pulse 1.005 -> 0.839 x, seeds 1-3); ideal EM1 SEAT 0.063 -> 0.052.
#: The shock fade (``shock_fade`` 0.7 of the law's force gone at and above 8 m/s^2 of floor acceleration, from
#: 4; 0 before): the LQG and the MPCs isolate the seat from a floor that pushes, and on a long pulse (a velocity
#: step) the guard then had all of the floor's velocity to brake in what travel was left (benchmarks/
#: shock_variety.toml's 10 m/s^2, 80 ms pulse: LQG 1.18 x passive's VDV).  On both shock benchmarks (shipped
#: study seeds 1-3, variety seeds 1-2, 48 cases) the LQG's cases above passive's VDV or peak went 12 -> 7 and its
#: realistic pothole 0.737 -> 0.692 x passive; EM1 SEAT 0.0514 / 0.2145 -> 0.054 / 0.2136 (docs/controllers.md,
#: "Shocks", twelfth pass).
#: Onset / full 0.3 / 1.5 m/s^2 (from 0.7 / 3; the skyhook keeps its own): on half-sine pulses longer than the
#: shipped 50 and 80 ms (benchmarks/shock_pulse_map.toml, 50-300 ms at 5 and 10 m/s^2) the guard met the stroke
#: velocity a push leaves only once a_req had outgrown 0.7 m/s^2, half-engaged while the law still isolated, and
#: braked late (LQG 100 ms, 5 m/s^2 pulse 1.43 x passive's VDV, realistic, with passive at 22 mm).  Earlier,
#: gentler braking: no LQG or MPC case above passive's VDV on the shipped study (seeds 1-6), the variety
#: benchmark and the road rides (2 + 1 -> 0), the realistic 15 m/s^2 pulse 0.83 -> 0.70 x passive; EM1 SEAT
#: 0.127 / 0.231 -> 0.142 / 0.247 (docs/controllers.md, "Shocks", seventeenth pass).
GUARD_DEFAULTS = {"endstop_guard": True, "endstop_margin_m": 0.002, "endstop_onset_mps2": 0.3,
                  "endstop_full_mps2": 1.5, "endstop_velocity_hz": 20.0,
                  "friction_compensation_n": 40.0, "friction_velocity_mps": 0.03, "friction_lead_s": 0.021,
                  "friction_onset_mps2": 3.0, "friction_full_mps2": 6.0, "friction_return_m": 0.01,
                  "friction_fade_mps": 0.15,
                  "endstop_floor_credit": 1.0,
                  "endstop_engage_fraction": 0.05, "shock_fade": 0.7, "shock_fade_onset_mps2": 4.0,
                  "shock_fade_full_mps2": 8.0, "endstop_min_distance_m": 0.002}
#: The skyhook's own onset and full-authority decelerations: measured on the probe (docs/controllers.md,
#: "Shocks"), 0.7 / 3.5 m/s^2 took its 15 m/s^2 pulse from VDV 1.134 (peak 2.95) to 1.011 (2.49) on the ideal
#: truth, below passive's 1.120 (2.73), and kept its bumps and EM1; the LQG's pulse went above passive's
#: with later braking and its bumps worse with earlier braking, so lqg and the MPCs keep 1 / 4.
#: Its stroke-velocity filter is 40 Hz (20 for the others): the skyhook's pulse and shock ride gain from the
#: earlier detection (60 s ride, VDV 3.290 -> 2.738 ideal, 3.663 -> 2.888 realistic, with the 2 mm margin),
#: where the LQG's realistic pulse went above passive's with it (1.463 at 40 Hz against 1.123 at 20 Hz).
#: Its floor credit is 1 as for the others: with it the skyhook reads the floor acceleration (for the guard only);
#: benchmarks/shock_variety.toml's 15 cm bump 1.33 -> 0.87 x passive's VDV, 10 cm pothole (realistic) 1.02 -> 0.76 x.
#: It has no shock fade: its law already lets the seat ride with a pushing floor (skyhook damping on the seat's
#: absolute velocity), and the fade took its realistic 15 m/s^2 pulse from 0.73-0.78 to 0.82 x passive (0.5 of
#: the force at 4 / 8 m/s^2, twelfth pass).
SKYHOOK_GUARD_DEFAULTS = {"endstop_onset_mps2": 0.7, "endstop_full_mps2": 3.5, "endstop_velocity_hz": 40.0,
                          "endstop_floor_credit": 1.0, "shock_fade": 0.0, "endstop_min_distance_m": D_MIN_M,
                          "friction_compensation_n": 0.0}
#: The guard's options that read the floor acceleration when above 0 (the controller must measure ``floor_acc``).
FLOOR_READING_OPTIONS = ("shock_fade", "endstop_floor_credit", "friction_compensation_n")
#: Every option the guard takes (``endstop_mass_kg`` defaults to the frame and occupant mass).
GUARD_OPTION_NAMES = (*GUARD_DEFAULTS, "endstop_mass_kg")
#: Type and search range of the guard's options (the decelerations > 0 and full above onset, checked by
#: :func:`pop_guard`; a tuner's trial that breaks that is a failed design, so an infeasible trial).
GUARD_OPTION_SPECS = {"endstop_guard": OptionSpec("bool"), "endstop_margin_m": OptionSpec("float", 1e-4, 0.05),
                      "endstop_onset_mps2": OptionSpec("float", 0.05, 50.0, "log"),
                      "endstop_full_mps2": OptionSpec("float", 0.1, 100.0, "log"),
                      "endstop_velocity_hz": OptionSpec("float", 0.1, 250.0, "log"),
                      "friction_compensation_n": OptionSpec("float", 0.0, 500.0),
                      "friction_velocity_mps": OptionSpec("float", 1e-3, 0.5, "log"),
                      "friction_lead_s": OptionSpec("float", 0.0, 0.1),
                      "friction_onset_mps2": OptionSpec("float", 0.1, 50.0, "log"),
                      "friction_full_mps2": OptionSpec("float", 0.2, 100.0, "log"),
                      "friction_return_m": OptionSpec("float", 1e-4, 0.04, "log"),
                      "friction_fade_mps": OptionSpec("float", 0.01, 2.0, "log"),
                      "endstop_floor_credit": OptionSpec("float", 0.0, 3.0),
                      "endstop_engage_fraction": OptionSpec("float", 0.0, 1.0),
                      "shock_fade": OptionSpec("float", 0.0, 1.0),
                      "shock_fade_onset_mps2": OptionSpec("float", 0.5, 50.0, "log"),
                      "shock_fade_full_mps2": OptionSpec("float", 1.0, 100.0, "log"),
                      "endstop_min_distance_m": OptionSpec("float", 1.0e-4, 0.02, "log"),
                      "endstop_mass_kg": OptionSpec("float", 1.0, 500.0)}


@dataclass(frozen=True)
class GuardParameters:
    """What the guard computes with (see the module docstring for the law)."""

    travel_m: float
    """Stroke to each stop, m (the context's ``stroke_limit_m``)."""
    margin_m: float
    """The guard plans to stop this far short of the stop, m."""
    mass_kg: float
    """m_eff: the mass the braking force decelerates, kg."""
    onset_mps2: float
    """a_on: below this a_req the law acts alone, m/s^2."""
    full_mps2: float
    """a_full: above this the force is the braking force, m/s^2."""
    velocity_hz: float
    """f_v: corner of the stroke-velocity filter, Hz."""
    friction_n: float
    """F_c of the friction compensation, N (0: none; :func:`workbench.physics.guard.friction_compensation_n`)."""
    friction_velocity_mps: float
    """v_s: the friction compensation is 0 below this predicted stroke speed and whole at twice it, m/s."""
    force_limit_n: float
    """The force is clipped to +-this, N."""
    sample_time_s: float
    """Controller period T, s."""
    stiffness_n_per_m: float = 0.0
    """ks of the suspension (the design context's seat), N/m."""
    damping_n_s_per_m: float = 0.0
    """cs of the suspension, N s/m."""
    zone_m: float = 0.005
    """Width of the zone before the margin in which the guard takes over from the law, m."""
    floor_credit: float = 0.0
    """k_fl: how much of the measured floor deceleration of the relative motion counts in a_law (0: none)."""
    engage_fraction: float = 0.0
    """k_e: outside the zone a growing correction reaches its target over about k_e x the time to the stop
    (:func:`workbench.physics.guard.engaged_force_n`; 0: at once)."""
    fade_depth: float = 0.0
    """D: the share of the law's force that goes while the floor's acceleration is a shock's
    (:func:`workbench.physics.guard.faded_force_n`; 0: none)."""
    fade_onset_mps2: float = 4.0
    """a1: the fade starts at this |floor acceleration|, m/s^2."""
    fade_full_mps2: float = 8.0
    """a2: the fade is D at and above this |floor acceleration|, m/s^2."""
    stiffen_from_m: float = 0.015
    """e1: the law's stiffening force (:mod:`controllers.stiffening`) starts to count at this stroke
    envelope, m (:func:`workbench.physics.guard.stiffened_force_n`; it counts only for a law that has one)."""
    stiffen_to_m: float = 0.025
    """e2: the stiffening force counts whole at and above this stroke envelope, m."""
    stiffen_time_s: float = 2.0
    """tau: the time constant of the stroke's mean-square envelope while it falls, s."""
    stiffen_attack_s: float = 0.5
    """tau_a: the time constant of the stroke's mean-square envelope while it rises, s
    (:func:`workbench.physics.guard.stroke_mean_square_m2`)."""
    stiffen_velocity_mps: float = 0.1
    """v0: the stiffening counts where it slows the stroke's motion and fades, over +-v0 of stroke velocity,
    where it pushes along it, m/s (:func:`workbench.physics.guard.stiffened_force_n`; 0: both ways)."""
    min_distance_m: float = D_MIN_M
    """d_min: the smallest distance to the stop a_req and the brake use, m."""
    friction_lead_s: float = 0.0
    """tau: the friction compensation predicts the stroke velocity this far ahead, ``v - tau a_floor``, s."""
    friction_onset_mps2: float = 3.0
    """a_f1: the friction compensation starts at this |floor acceleration|, m/s^2."""
    friction_full_mps2: float = 6.0
    """a_f2: the friction compensation is whole at and above this |floor acceleration|, m/s^2."""
    friction_return_m: float = 0.01
    """s_r: the friction compensation is whole once the stroke returning toward centre is this far out, m."""
    friction_fade_mps: float = 0.15
    """v_f: the friction compensation fades out between this predicted stroke speed and twice it, m/s."""

    def arguments(self) -> tuple:
        """The parameters :func:`workbench.physics.guard.guarded_force_n` reads, in the order of
        :data:`~workbench.physics.guard.GUARD_ARGUMENTS`."""
        return tuple(float(getattr(self, name)) for name in GUARD_ARGUMENTS)

    @property
    def alpha(self) -> float:
        """Pole of the velocity filter, ``exp(-2 pi f_v T)``."""
        return math.exp(-2.0 * math.pi * self.velocity_hz * self.sample_time_s)


def blend_weight(a_req, onset_mps2: float, full_mps2: float):
    """The smoothstep weight w(a_req) of the module docstring (scalar or array)."""
    return smoothstep(np.asarray(a_req, dtype=float), onset_mps2, full_mps2)


def guard_force(force_n, stroke_m, velocity_mps, p: GuardParameters, floor_acc_mps2=0.0):
    """The guarded force from the law's force, the stroke and the estimated stroke velocity (vectorised).

    The arithmetic is :func:`workbench.physics.guard.faded_force_n`, then
    :func:`workbench.physics.guard.guarded_force_n` and :func:`workbench.physics.guard.friction_compensated_force_n`,
    the ones the compiled truth stepper runs, without the engagement's ramp (its state).

    Parameters
    ----------
    force_n, stroke_m, velocity_mps : float or ndarray
        The law's force (N), the measured stroke (m) and the filtered stroke velocity (m/s).
    p : GuardParameters
    floor_acc_mps2 : float or ndarray, optional
        The measured floor acceleration, m/s^2 (counts with ``p.floor_credit`` > 0).

    Returns
    -------
    float or ndarray
        F of the module docstring, N.
    """
    par, floor = p.arguments(), np.asarray(floor_acc_mps2, dtype=float)
    s, v = np.asarray(stroke_m, dtype=float), np.asarray(velocity_mps, dtype=float)
    law = faded_force_n(np.asarray(force_n, dtype=float), floor, par)
    out = friction_compensated_force_n(guarded_force_n(law, s, v, par, floor), s, v, floor, par)
    return float(out) if out.ndim == 0 else out


_COMPILED = []


def _compiled_guard():
    """:func:`workbench.physics.guard.guard_step` compiled (the truth stepper's), imported on first use."""
    if not _COMPILED:
        from workbench.physics.stepper import guard_step

        _COMPILED.append(guard_step)
    return _COMPILED[0]


class EndstopGuard:
    """The guard's state (the velocity filter) and its per-sample step.

    Parameters
    ----------
    params : GuardParameters
    stroke_index : int
        Where the stroke sits in the controller's measurement vector.
    floor_index : int, optional
        Where the floor acceleration sits in it (-1, the default: not measured, read as 0).
    """

    def __init__(self, params: GuardParameters, stroke_index: int, floor_index: int = -1):
        self.params = params
        self.stroke_index = int(stroke_index)
        self.floor_index = int(floor_index)
        self._alpha = params.alpha
        self._arguments = np.array(params.arguments(), dtype=float)
        #: A linear law's stiffening rows ``(c_s, d_s)`` on its state and measurement (its stiffening force is
        #: ``c_s x + d_s m``, :mod:`controllers.stiffening`), which the compiled stepper reads; None: none.
        self.stiffening_rows = None
        self.reset()

    def set_parameters(self, params: GuardParameters) -> None:
        """Replace the parameters (factories only, before a run)."""
        self.params = params
        self._alpha = params.alpha
        self._arguments = np.array(params.arguments(), dtype=float)

    def reset(self) -> None:
        """Forget the last stroke, the velocity estimate (``v[0] = 0``), the last correction and the stroke's
        mean-square envelope."""
        self._s_prev = None
        self._v = 0.0
        self._c = 0.0
        self._e2 = 0.0
        self.active_steps = 0

    def apply(self, force_n: float, measurement, stiffening_n: float = 0.0) -> float:
        """Update the velocity estimate from this sample's stroke and return the guarded force, N.

        Parameters
        ----------
        force_n : float
            The law's force, N.
        measurement : ndarray
            The controller's measurement vector.
        stiffening_n : float, optional
            The law's stiffening force, N (0: none; :mod:`controllers.stiffening`).
        """
        s = float(measurement[self.stroke_index])
        floor = float(measurement[self.floor_index]) if self.floor_index >= 0 else 0.0
        seen = self._s_prev is not None
        out, self._v, self._c, self._e2 = _compiled_guard()(
            float(force_n), float(stiffening_n), s, floor, self._v, self._s_prev if seen else 0.0, seen, self._c,
            self._e2, self._arguments, self._alpha, self.params.sample_time_s)
        self._s_prev = s
        out = float(out)
        if out != force_n:
            self.active_steps += 1
        return out

    @property
    def velocity_mps(self) -> float:
        """The current stroke-velocity estimate, m/s."""
        return self._v


def _occupant_mass_kg(context) -> float:
    human = getattr(context, "human", None)
    total = getattr(human, "total_mass_kg", None)
    if callable(total):
        total = total()
    if total is None:
        params = getattr(human, "parameters", None)
        total = getattr(params, "total_mass_kg", 0.0)
    return float(total or 0.0)


def pop_guard(opts: dict, owner: str, context, measurement_names, force_limit_n: float | None = None,
              defaults: dict | None = None):
    """Take the guard's options out of ``opts`` and build the guard (or ``None`` when it is off).

    Parameters
    ----------
    opts : dict
        The factory's options; the guard's are removed.
    owner : str
        The family, for messages.
    context : DesignContext
        Gives the travel (``stroke_limit_m``), the rate, the force limit and the masses.
    measurement_names : sequence of str
        The controller's measurements; must contain ``"stroke"``.
    force_limit_n : float, optional
        The clip (default the context's).
    defaults : dict, optional
        A family's own defaults over :data:`GUARD_DEFAULTS` (the skyhook's :data:`SKYHOOK_GUARD_DEFAULTS`).

    Returns
    -------
    EndstopGuard or None

    Raises
    ------
    InputError
        For a non-boolean ``endstop_guard``, a non-positive number, ``endstop_full_mps2 <=
        endstop_onset_mps2``, a margin not below the travel, a ``shock_fade`` above 1 or (with a fade)
        ``shock_fade_full_mps2 <= shock_fade_onset_mps2``, or a floor credit or fade without the floor_acc
        measurement.
    """
    who = f"controller '{owner}'"
    values = {name: opts.pop(name, default) for name, default in {**GUARD_DEFAULTS, **(defaults or {})}.items()}
    mass = opts.pop("endstop_mass_kg", None)
    on = values.pop("endstop_guard")
    if not isinstance(on, bool):
        raise InputError(f"{who}: option endstop_guard must be true or false, got {on!r}")
    for name, v in values.items():
        values[name] = positive_number(who, name, v, allow_zero=name in ("friction_compensation_n",
                                                                         "friction_lead_s",
                                                                         "endstop_floor_credit",
                                                                         "endstop_engage_fraction", "shock_fade"),
                                       kind="option")
    if values["shock_fade"] > 1.0:
        raise InputError(f"{who}: option shock_fade must be in [0, 1] (the share of the law's force that goes), "
                         f"got {values['shock_fade']:g}")
    if not on:
        return None
    travel = float(context.stroke_limit_m)
    if values["endstop_margin_m"] >= travel:
        raise InputError(f"{who}: option endstop_margin_m = {values['endstop_margin_m']:g} m is not below the "
                         f"stroke limit {travel:g} m")
    if values["endstop_full_mps2"] <= values["endstop_onset_mps2"]:
        raise InputError(f"{who}: option endstop_full_mps2 must be above endstop_onset_mps2 "
                         f"({values['endstop_onset_mps2']:g} m/s^2)")
    if mass is None:
        mass = float(getattr(context.seat, "ms", 0.0)) + _occupant_mass_kg(context)
    mass = positive_number(who, "endstop_mass_kg", mass, "kg", kind="option")
    names = tuple(measurement_names)
    if "stroke" not in names:
        raise InputError(f"{who}: the end-stop guard needs the stroke measurement")
    if values["friction_compensation_n"] > 0 and values["friction_full_mps2"] <= values["friction_onset_mps2"]:
        raise InputError(f"{who}: option friction_full_mps2 must be above friction_onset_mps2 "
                         f"({values['friction_onset_mps2']:g} m/s^2)")
    if values["friction_compensation_n"] > 0 and values["friction_fade_mps"] < 2.0 * values["friction_velocity_mps"]:
        raise InputError(f"{who}: option friction_fade_mps = {values['friction_fade_mps']:g} m/s must be at least "
                         f"twice friction_velocity_mps ({values['friction_velocity_mps']:g} m/s), where the "
                         f"compensation is whole")
    if values["shock_fade"] > 0 and values["shock_fade_full_mps2"] <= values["shock_fade_onset_mps2"]:
        raise InputError(f"{who}: option shock_fade_full_mps2 must be above shock_fade_onset_mps2 "
                         f"({values['shock_fade_onset_mps2']:g} m/s^2)")
    for name in FLOOR_READING_OPTIONS:
        if values[name] > 0 and "floor_acc" not in names:
            raise InputError(f"{who}: option {name} = {values[name]:g} needs the floor_acc measurement, which this "
                             f"controller does not read (set it to 0)")
    rate = float(context.controller_rate_hz)
    if values["endstop_velocity_hz"] >= rate / 2:
        raise InputError(f"{who}: option endstop_velocity_hz = {values['endstop_velocity_hz']:g} Hz is not below "
                         f"half the controller rate")
    limit = float(context.force_limit_n if force_limit_n is None else force_limit_n)
    params = GuardParameters(travel, values["endstop_margin_m"], mass, values["endstop_onset_mps2"],
                             values["endstop_full_mps2"], values["endstop_velocity_hz"],
                             values["friction_compensation_n"], values["friction_velocity_mps"], limit, 1.0 / rate,
                             float(getattr(context.seat, "ks", 0.0)), float(getattr(context.seat, "cs", 0.0)),
                             floor_credit=values["endstop_floor_credit"],
                             engage_fraction=values["endstop_engage_fraction"], fade_depth=values["shock_fade"],
                             fade_onset_mps2=values["shock_fade_onset_mps2"],
                             fade_full_mps2=values["shock_fade_full_mps2"],
                             min_distance_m=values["endstop_min_distance_m"],
                             friction_lead_s=values["friction_lead_s"],
                             friction_onset_mps2=values["friction_onset_mps2"],
                             friction_full_mps2=values["friction_full_mps2"],
                             friction_return_m=values["friction_return_m"],
                             friction_fade_mps=values["friction_fade_mps"])
    floor_index = names.index("floor_acc") if "floor_acc" in names else -1
    return EndstopGuard(params, names.index("stroke"), floor_index)


def split_guard_options(options: dict) -> tuple[dict, dict]:
    """``(the options without the guard's, the guard's options)``."""
    rest = dict(options)
    return rest, {k: rest.pop(k) for k in GUARD_OPTION_NAMES if k in rest}


def attach_guard(controller, guard_options: dict, owner: str, context, force_limit_n: float | None = None,
                 defaults: dict | None = None):
    """Build the guard from its options (:func:`pop_guard`) and put it after the controller's law.

    Returns
    -------
    object
        ``controller``, with ``controller.guard`` set (``None`` when ``endstop_guard = false``).
    """
    opts = dict(guard_options)
    guard = pop_guard(opts, owner, context, controller.measurement_names, force_limit_n, defaults)
    if guard is not None:
        controller.set_guard(guard)
    return controller
