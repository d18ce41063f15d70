"""The end-stop guard's arithmetic, written once (the law is stated in :mod:`controllers.endstop`).

Two functions, plain arithmetic over NumPy ufuncs like :mod:`workbench.physics.laws`, so one source
evaluates on floats in Python, on NumPy arrays and, compiled by ``numba.njit``, inside the truth
stepper (:mod:`workbench.physics.stepper`):

* :func:`stroke_velocity_mps`: one step of the guard's stroke-velocity filter;
* :func:`faded_force_n`: the law's force scaled down while the floor's acceleration is a shock's;
* :func:`guarded_force_n`: the guarded force from the law's force, the stroke and that velocity;
* :func:`engaged_force_n`: that force reached gradually while the guard engages far from the stop
  (its one state, the last correction);
* :func:`stroke_mean_square_m2` and :func:`stiffened_force_n`: the law's stiffening force
  (a stiffer design's force minus the law's, :mod:`controllers.stiffening`) added by a weight on the
  stroke's mean-square envelope;
* :func:`friction_compensation_n`: the force that cancels the frame's friction on a shock's return, and
  :func:`friction_compensated_force_n` that force added and clipped again;
* :func:`guard_step`: one sample of the guard, in the order velocity filter, stiffening, fade, brake, engagement,
  friction compensation.

:class:`controllers.endstop.EndstopGuard`, the truth stepper and the MPC kernel call :func:`guard_step`
(compiled, :mod:`workbench.physics.stepper`), so the controller stepped from Python and the compiled loops
run the same law.  The guard's parameters travel as one float sequence in the order of
:data:`GUARD_ARGUMENTS` (:meth:`controllers.endstop.GuardParameters.arguments` builds it): a change
to the law is a change to this file (and, for a new parameter, to that tuple and the dataclass).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "D_MIN_M",
    "FLOOR_SPEEDS_MPS",
    "GUARD_ARGUMENTS",
    "distance_floor_m",
    "engaged_force_n",
    "faded_force_n",
    "friction_compensated_force_n",
    "friction_compensation_n",
    "guard_step",
    "guarded_force_n",
    "smoothstep",
    "stiffened_force_n",
    "stop_distance_m",
    "stroke_mean_square_m2",
    "stroke_velocity_mps",
]

#: The smallest distance to the stop used in a_req and the brake at speed, m, and the default of the parameter
#: ``min_distance_m`` (the floor at low speed; beyond it a_req stays finite; the force is clipped).
D_MIN_M = 1e-3
#: The stroke speeds between which the floor falls from ``min_distance_m`` to :data:`D_MIN_M`, m/s
#: (:func:`distance_floor_m`).
FLOOR_SPEEDS_MPS = (0.15, 0.3)
#: The guard's parameters in the order :func:`guarded_force_n` reads them
#: (the fields of :class:`controllers.endstop.GuardParameters` of the same names).
GUARD_ARGUMENTS = ("travel_m", "margin_m", "zone_m", "mass_kg", "onset_mps2", "full_mps2", "friction_n",
                   "friction_velocity_mps", "stiffness_n_per_m", "damping_n_s_per_m", "force_limit_n",
                   "floor_credit", "engage_fraction", "fade_depth", "fade_onset_mps2", "fade_full_mps2",
                   "stiffen_from_m", "stiffen_to_m", "stiffen_time_s", "stiffen_attack_s", "stiffen_velocity_mps",
                   "min_distance_m", "friction_lead_s", "friction_onset_mps2", "friction_full_mps2",
                   "friction_return_m", "friction_fade_mps")
(_TRAVEL, _MARGIN, _ZONE, _MASS, _ONSET, _FULL, _FRICTION, _FRICTION_V, _KS, _CS,
 _LIMIT, _FLOOR, _ENGAGE, _FADE, _FADE_ON, _FADE_FULL, _STIFF_FROM, _STIFF_TO, _STIFF_TIME, _STIFF_ATTACK,
 _STIFF_V, _DMIN, _FRICTION_LEAD, _FRICTION_ON, _FRICTION_FULL, _FRICTION_RETURN,
 _FRICTION_FADE) = range(len(GUARD_ARGUMENTS))


def smoothstep(x, lo, hi):
    """``S(x; lo, hi)``: 0 below ``lo``, 1 above ``hi``, ``t^2 (3 - 2 t)`` between (``t`` the position).

    Parameters
    ----------
    x : float or ndarray
    lo, hi : float
        ``lo < hi``.

    Returns
    -------
    float or ndarray
    """
    t = np.minimum(np.maximum((x - lo) / (hi - lo), 0.0), 1.0)
    return t * t * (3.0 - 2.0 * t)


def distance_floor_m(velocity_mps, par):
    """The floor on the distance to the stop in ``a_req`` and the brake: ``min_distance_m`` at low stroke speed,
    :data:`D_MIN_M` above 0.3 m/s (a smoothstep between :data:`FLOOR_SPEEDS_MPS`), m.

    Why: the brake's velocity gain is ``m_eff |v| / d``; close to the margin it grows without bound, and with an
    actuator's lag (the realistic truth's) the brake's last millimetres chattered at about 20 Hz (the seat
    swinging 0-6 m/s^2 on the shipped realistic pulse, its peak and Dz above passive's).  A floor of 2 mm bounds
    that gain where the seat is nearly stopped, where the energy left is small (``m v^2 / 2`` below 1 J at
    0.15 m/s); at speed the brake keeps the 1 mm floor, the authority that keeps a fast approach off the stop
    (docs/controllers.md, "Shocks", fifteenth pass).

    Parameters
    ----------
    velocity_mps : float or ndarray
        The filtered stroke velocity, m/s.
    par : sequence of float
        The guard's parameters (:data:`GUARD_ARGUMENTS`).

    Returns
    -------
    float or ndarray
    """
    low = par[_DMIN]
    return low - (low - D_MIN_M) * smoothstep(np.abs(velocity_mps), FLOOR_SPEEDS_MPS[0], FLOOR_SPEEDS_MPS[1])


def stop_distance_m(stroke_m, velocity_mps, par):
    """The distance to the stop the seat moves toward, short of the margin and floored by
    :func:`distance_floor_m`: ``max(travel - margin - sign(v) s, d_floor(v))``, m (scalar or array).

    The one distance :func:`guarded_force_n`'s ``a_req`` and brake and :func:`engaged_force_n`'s time to the
    stop use (the C computes it once per step, ``d``).

    Parameters
    ----------
    stroke_m, velocity_mps : float or ndarray
        The measured stroke (m) and the filtered stroke velocity (m/s).
    par : sequence of float
        The guard's parameters (:data:`GUARD_ARGUMENTS`).

    Returns
    -------
    float or ndarray
    """
    return np.maximum(par[_TRAVEL] - par[_MARGIN] - np.sign(velocity_mps) * stroke_m,
                      distance_floor_m(velocity_mps, par))


def stroke_velocity_mps(velocity_mps, stroke_m, previous_stroke_m, alpha, sample_time_s):
    """One step of the filtered stroke difference: ``alpha v + (1 - alpha) (s - s_prev) / T``, m/s.

    Parameters
    ----------
    velocity_mps : float
        The estimate at the previous sample, m/s.
    stroke_m, previous_stroke_m : float
        The measured stroke now and at the previous sample, m.
    alpha : float
        The filter's pole ``exp(-2 pi f_v T)``.
    sample_time_s : float
        ``T``, s.

    Returns
    -------
    float
    """
    return alpha * velocity_mps + (1.0 - alpha) * (stroke_m - previous_stroke_m) / sample_time_s


def stroke_mean_square_m2(mean_square_m2, stroke_m, par, sample_time_s):
    """One step of the stroke's mean-square envelope: ``b E2 + (1 - b) s^2``, m^2.

    ``b = exp(-T / tau_a)`` while the stroke's square is above the envelope (``s^2 > E2``: it rises with the
    attack time ``stiffen_attack_s``) and ``b = exp(-T / tau)`` otherwise (it falls with ``stiffen_time_s``).
    The envelope ``E = sqrt(E2)`` follows how far the seat has been riding from centre: over the last few
    seconds as it falls (a road's slow swell, a seat that sits off centre), within a fraction of a second
    as it rises, so a shock's excursion stiffens the law while it is still under way (docs/controllers.md,
    "Shocks", sixteenth pass).  With ``tau_a = tau`` it is the first-order mean square over ``tau``.

    Parameters
    ----------
    mean_square_m2 : float
        ``E2`` at the previous sample, m^2 (0 at the start).
    stroke_m : float
        The measured stroke now, m.
    par : sequence of float
        The guard's parameters (:data:`GUARD_ARGUMENTS`).
    sample_time_s : float
        ``T``, s.

    Returns
    -------
    float
    """
    square = stroke_m * stroke_m
    tau = par[_STIFF_ATTACK] if square > mean_square_m2 else par[_STIFF_TIME]
    b = np.exp(-sample_time_s / tau)
    return b * mean_square_m2 + (1.0 - b) * square


def stiffened_force_n(force_n, stiffening_n, mean_square_m2, par, velocity_mps):
    """The law's force with its stiffening force added by the stroke's mean-square envelope and, one-sided,
    by the stroke velocity: ``F + S(sqrt(E2); e1, e2) S(-sign(dF) v; -v0, v0) dF``, N.

    ``dF`` is what a design that holds the stroke near centre more firmly would add to the law's force
    (:mod:`controllers.stiffening`; 0: no stiffening); ``e1``, ``e2`` are ``stiffen_from_m``,
    ``stiffen_to_m``; ``v0`` is ``stiffen_velocity_mps`` (0: no velocity factor, the two-sided blend).
    Why: a law designed on a stationary seat-class spectrum isolates down to a fraction of a hertz, so on a
    road that moves the floor by centimetres below 1 Hz the seat rides for seconds near a stop, and a shock
    then finds no travel (docs/controllers.md, "Shocks", fourteenth pass).  Below ``e1`` the force is the
    law's exactly.  The velocity factor is 1 where ``dF`` opposes the stroke's motion (it slows an excursion)
    and falls to 0 where ``dF`` pushes along it (it would pull the seat back toward centre): a mild velocity
    step of the floor (a 3 m/s^2, 80 ms pulse), which the law isolates and which so drifts the stroke to
    40 mm, had the stiff design pull the seat back at 1.4 m/s^2 once the envelope reached the band (1.27 x
    passive's VDV); the law's own centring brings it back slowly (seventeenth pass).

    Parameters
    ----------
    force_n, stiffening_n : float
        The law's force and its stiffening force, N.
    mean_square_m2 : float
        :func:`stroke_mean_square_m2`, m^2.
    par : sequence of float
        The guard's parameters (:data:`GUARD_ARGUMENTS`).
    velocity_mps : float
        The guard's filtered stroke velocity, m/s.

    Returns
    -------
    float
    """
    if stiffening_n == 0.0:
        return force_n
    w = smoothstep(np.sqrt(mean_square_m2), par[_STIFF_FROM], par[_STIFF_TO])
    v0 = par[_STIFF_V]
    if v0 > 0.0:
        toward = velocity_mps if stiffening_n > 0.0 else -velocity_mps  # > 0: dF pushes along the motion
        w = w * smoothstep(-toward, -v0, v0)
    return force_n + w * stiffening_n


def faded_force_n(force_n, floor_acc_mps2, par):
    """The law's force faded while the floor's acceleration is a shock's: ``F (1 - D S(|a_floor|; a1, a2))``, N.

    ``D`` (``fade_depth``, in [0, 1]; 0: the law as it is) is how much of the law's force goes at and above
    ``a2`` (``fade_full_mps2``), from nothing at ``a1`` (``fade_onset_mps2``).  Why: a law that isolates
    the seat from a floor that pushes hard holds the seat still while the stroke takes the floor's whole
    velocity change; on a pulse (a velocity step) the guard must then brake all of it in what travel is
    left.  With part of the law's force gone the seat rides a little with the floor during the push, as the
    passive seat does, and less is left to brake (docs/controllers.md, "Shocks", twelfth pass).

    Parameters
    ----------
    force_n, floor_acc_mps2 : float or ndarray
        The law's force (N) and the measured floor acceleration (m/s^2).
    par : sequence of float
        The guard's parameters (:data:`GUARD_ARGUMENTS`).

    Returns
    -------
    float or ndarray
    """
    if par[_FADE] <= 0.0:
        return force_n
    return force_n * (1.0 - par[_FADE] * smoothstep(np.abs(floor_acc_mps2), par[_FADE_ON], par[_FADE_FULL]))


def guarded_force_n(force_n, stroke_m, velocity_mps, par, floor_acc_mps2=0.0):
    """The guarded force ``F`` of :mod:`controllers.endstop` (scalar or array), N.

    Parameters
    ----------
    force_n, stroke_m, velocity_mps : float or ndarray
        The law's force (N), the measured stroke (m) and the filtered stroke velocity (m/s).
    par : sequence of float
        The guard's parameters in the order of :data:`GUARD_ARGUMENTS`.
    floor_acc_mps2 : float or ndarray, optional
        The measured floor acceleration, m/s^2 (0 for a controller that does not measure it; it only
        counts with a ``floor_credit`` above 0).

    Returns
    -------
    float or ndarray
    """
    travel, margin, zone, mass = par[_TRAVEL], par[_MARGIN], par[_ZONE], par[_MASS]
    ks, cs = par[_KS], par[_CS]
    f = force_n
    s, v = stroke_m, velocity_mps
    sv = np.sign(v)
    d = stop_distance_m(s, v, par)
    a_req = v * v / (2.0 * d)
    passive = ks * s + cs * v  # what the spring and damper take off the frame
    # deceleration of the relative motion the law and the suspension give (>= 0 counted), plus the floor's
    # own where it slows the relative motion (a bump's crest: stroke = seat - floor, so a floor
    # decelerating with the stroke's sign takes the relative velocity back by itself), and the gap
    a_law = np.maximum(-sv * (f - passive) / mass, 0.0) + par[_FLOOR] * np.maximum(sv * floor_acc_mps2, 0.0)
    w_gap = smoothstep(a_req - a_law, par[_ONSET], par[_FULL])
    # inside the last zone before the margin the guard takes over, whichever way the seat moves
    start = travel - margin - zone
    w_pos = smoothstep(np.abs(s), start, travel - margin)
    w = np.maximum(w_gap, w_pos)
    # the brake, and a return spring ks beyond the zone's start (so the seat leaves the zone)
    brake = passive - mass * v * np.abs(v) / (2.0 * d) - np.sign(s) * ks * np.maximum(np.abs(s) - start, 0.0)
    return np.minimum(np.maximum(f + w * (brake - f), -par[_LIMIT]), par[_LIMIT])


def friction_compensation_n(stroke_m, velocity_mps, floor_acc_mps2, par):
    """The friction compensation: the force that cancels the frame's friction on a shock's return, N.

    ::

        v_p = v - tau a_floor
        F_fc = F_c sign(v_p) S(|v_p|; v_s, 2 v_s) (1 - S(|v_p|; v_f, 2 v_f)) S(|a_floor|; a_f1, a_f2)
               S(-sign(v_p) s; 0, s_r)

    ``F_c`` is ``friction_n`` (0: none), ``tau`` ``friction_lead_s``, ``v_s`` ``friction_velocity_mps``,
    ``v_f`` ``friction_fade_mps``, ``a_f1``, ``a_f2`` ``friction_onset_mps2``, ``friction_full_mps2`` and
    ``s_r`` ``friction_return_m``.

    Why each factor (docs/controllers.md, "Shocks", twenty-sixth pass).  Coulomb friction on the seat frame
    (the realistic truth's 40 N) flips by ``2 F_c`` where the stroke reverses.  On a pothole or a bump that
    reversal comes while the floor still accelerates hard, and the step in the frame's force is what the
    spine's response (ISO 2631-5) sees most: without friction the LQG's realistic pothole Dz is 0.41 x
    passive's, with it 0.88 x.  The compensation must flip with the friction, not after it:

    * ``v_p`` predicts the stroke velocity ``tau`` ahead, as far as the velocity filter and the actuator lag
      behind (a 20 Hz filter about 8 ms, an actuator of 20 Hz and 5 ms about 13 ms).  The relative
      acceleration is the seat's minus the floor's, and while the seat is isolated from a floor that
      accelerates hard it is about ``-a_floor``;
    * that prediction holds only while the floor accelerates hard, so the compensation is gated by
      ``|a_floor|``; on a road's swell and on random vibration the reversals are slow, the prediction poor,
      and a compensation there raised the road rides' VDV;
    * it acts only while the stroke returns toward centre (``-sign(v_p) s > 0``).  Where the stroke moves
      toward a stop the friction brakes it, and cancelling that ran the seat past the travel on the pulses
      (the ideal truth's 15 m/s^2 pulse 35 samples past it).  It grows over the first ``s_r`` (10 mm) out
      from centre, so it ends gently where a fast return crosses centre (with 2 mm that end was a 40 N step
      in 7 ms, and one EM6 ride's peak went above passive's);
    * it fades out above ``v_f``: the friction's step is at the reversal, where the stroke is slow, and on a
      fast return the friction damps the swing (one EM1 ride's recovery swung the stroke from +45 to -47 mm
      in 0.25 s, and cancelling the friction there raised that ride's VDV by 8 %);
    * below ``v_s`` it is 0: the stroke sensor's noise (0.1 mm at 500 Hz) leaves the filtered velocity about
      0.025 m/s of noise, and a compensation that followed it chattered by +-F_c at rest (a limit cycle on a
      truth without friction).

    Parameters
    ----------
    stroke_m, velocity_mps, floor_acc_mps2 : float or ndarray
        The measured stroke (m), the filtered stroke velocity (m/s) and the measured floor acceleration
        (m/s^2; 0 when not measured).
    par : sequence of float
        The guard's parameters (:data:`GUARD_ARGUMENTS`).

    Returns
    -------
    float or ndarray
        ``F_fc``, N (0 with ``friction_n = 0``).
    """
    fc = par[_FRICTION]
    vp = velocity_mps - par[_FRICTION_LEAD] * floor_acc_mps2
    sv = np.sign(vp)
    vs = par[_FRICTION_V]
    speed, fade = np.abs(vp), par[_FRICTION_FADE]
    return (fc * sv * smoothstep(speed, vs, 2.0 * vs) * (1.0 - smoothstep(speed, fade, 2.0 * fade))
            * smoothstep(np.abs(floor_acc_mps2), par[_FRICTION_ON], par[_FRICTION_FULL])
            * smoothstep(-sv * stroke_m, 0.0, par[_FRICTION_RETURN]))


def friction_compensated_force_n(force_n, stroke_m, velocity_mps, floor_acc_mps2, par):
    """``clip(F + F_fc)``: the guard's force with :func:`friction_compensation_n` added and clipped again to the
    force limit, N (``force_n`` as it is with ``friction_n = 0``; scalar or array).

    Parameters
    ----------
    force_n, stroke_m, velocity_mps, floor_acc_mps2 : float or ndarray
        The guard's force so far (N), the measured stroke (m), the filtered stroke velocity (m/s) and the
        measured floor acceleration (m/s^2).
    par : sequence of float
        The guard's parameters (:data:`GUARD_ARGUMENTS`).

    Returns
    -------
    float or ndarray
    """
    if par[_FRICTION] <= 0.0:
        return force_n
    out = force_n + friction_compensation_n(stroke_m, velocity_mps, floor_acc_mps2, par)
    return np.minimum(np.maximum(out, -par[_LIMIT]), par[_LIMIT])


def engaged_force_n(force_n, guarded_n, previous_correction_n, stroke_m, velocity_mps, par, sample_time_s):
    """The guard's correction ``c = F - F_law`` moved toward its target gradually while it engages, N.

    Outside the zone, while the target correction ``c* = guarded_n - force_n`` grows in size or changes
    sign, ``c`` moves toward it by the fraction ``min(1, T / (k t_hit))`` of the step per sample, with
    ``t_hit = d / |v|`` the time to the stop at the present velocity and ``k`` the parameter
    ``engage_fraction``: a brake needed soon comes at once, one needed in 100 ms ramps over about
    ``k x 100`` ms, so the force on the seat frame does not step.  A correction that shrinks (the guard
    letting go), one inside the zone and ``k = 0`` are taken as they are.

    Parameters
    ----------
    force_n, guarded_n : float
        The law's force and :func:`guarded_force_n` of it, N.
    previous_correction_n : float
        ``c`` of the previous sample, N (0 at the start).
    stroke_m, velocity_mps : float
        The stroke (m) and the filtered stroke velocity (m/s).
    par : sequence of float
        The guard's parameters (:data:`GUARD_ARGUMENTS`).
    sample_time_s : float
        ``T``, s.

    Returns
    -------
    force_n : float
        ``clip(force_n + c)``, N.
    correction_n : float
        ``c``, N (the next sample's ``previous_correction_n``).
    """
    target = guarded_n - force_n
    c = target
    kappa = par[_ENGAGE]
    start = par[_TRAVEL] - par[_MARGIN] - par[_ZONE]
    grows = abs(target) > abs(previous_correction_n) or target * previous_correction_n < 0.0
    if kappa > 0.0 and abs(stroke_m) < start and grows:
        d = stop_distance_m(stroke_m, velocity_mps, par)
        frac = min(1.0, sample_time_s * max(abs(velocity_mps), 1e-6) / (kappa * d))
        c = previous_correction_n + frac * (target - previous_correction_n)
    out = min(max(force_n + c, -par[_LIMIT]), par[_LIMIT])
    return out, c


def guard_step(force_n, stiffening_n, stroke_m, floor_acc_mps2, velocity_mps, previous_stroke_m, seen,
               correction_n, mean_square_m2, par, alpha, sample_time_s):
    """One sample of the guard: its velocity filter, :func:`stroke_mean_square_m2`, :func:`stiffened_force_n`,
    :func:`faded_force_n`, :func:`guarded_force_n`, :func:`engaged_force_n` and
    :func:`friction_compensated_force_n`.

    Parameters
    ----------
    force_n : float
        The law's force, N.
    stiffening_n : float
        The law's stiffening force, N (0: none).
    stroke_m, floor_acc_mps2 : float
        The measured stroke (m) and floor acceleration (m/s^2; 0 when not measured).
    velocity_mps, previous_stroke_m : float
        The velocity estimate (m/s) and the stroke (m) of the previous sample.
    seen : bool
        A previous stroke exists (false on the guard's first sample: the estimate stays as it is).
    correction_n : float
        The previous sample's correction, N.
    mean_square_m2 : float
        The previous sample's mean-square envelope of the stroke, m^2 (0 at the start).
    par : sequence of float
        The guard's parameters (:data:`GUARD_ARGUMENTS`).
    alpha, sample_time_s : float
        The velocity filter's pole and ``T``, s.

    Returns
    -------
    force_n, velocity_mps, correction_n, mean_square_m2 : float
        The guarded force (N), the new velocity estimate (m/s), correction (N) and mean square (m^2).
    """
    if seen:
        velocity_mps = stroke_velocity_mps(velocity_mps, stroke_m, previous_stroke_m, alpha, sample_time_s)
    mean_square_m2 = stroke_mean_square_m2(mean_square_m2, stroke_m, par, sample_time_s)
    force_n = stiffened_force_n(force_n, stiffening_n, mean_square_m2, par, velocity_mps)
    force_n = faded_force_n(force_n, floor_acc_mps2, par)
    guarded = guarded_force_n(force_n, stroke_m, velocity_mps, par, floor_acc_mps2)
    out, correction = engaged_force_n(force_n, guarded, correction_n, stroke_m, velocity_mps, par, sample_time_s)
    # after the engagement, whose ramp is slowest where the stroke reverses (its fraction is ~ |v|)
    out = friction_compensated_force_n(out, stroke_m, velocity_mps, floor_acc_mps2, par)
    return out, velocity_mps, correction, mean_square_m2
