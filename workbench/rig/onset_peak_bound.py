"""The least weighted peak from a shock's onset, on the truth's own recurrence: a certified lower bound.

Issue 23's first number asks that no active seat's seat VDV **or peak** be above the passive seat's on a
shock.  The from-onset bound of :mod:`workbench.rig.clairvoyant_active` rules VDV targets out; this module
does the same for the peak, the seat block's ``seat.peak_mps2`` (the largest absolute Wk-weighted seat-frame
acceleration, the study's FFT weighting).  The premises are the from-onset bound's:

* the truth simulator's own recurrence (:func:`workbench.rig.clairvoyant_active.active_sweep`: its sub-steps,
  the floor's triangle hold, the actuator's lag and delay), the force command held over each period of
  ``rate_hz`` and boxed in ``[-force_limit_n, force_limit_n]``;
* ``|stroke| <= stroke_limit_m`` at every sample of the record;
* zero force on every period that starts before the first shock's onset (so it bounds every causal law that
  applies no force to a still floor, on exact sensors: the module docstring of
  :mod:`workbench.rig.clairvoyant_active` says why), or every period free (``onsets_s=None``, clairvoyant).

On a linear truth (the ideal one) the seat acceleration and the stroke are affine in the force shares ``z``,
and so is their FFT weighting (a linear map of the whole record), so the least peak is a linear program::

    minimise t  over z in [-1, 1]^P (free periods) and t in [0, t_hi]
    subject to  -t <= p_k + (W H z)_k <= t       at every sample k (W: the weighting's dense matrix)
                -L <= s_k + (G z)_k <= L          (L = stroke_limit_m)

``p`` and ``s`` are the passive response (``p`` weighted), ``H`` and ``G`` the responses to each period's unit
share: the truth's linear part is time-invariant, so they are one sweep's response to the first free period's
share shifted by whole periods (lower-triangular Toeplitz).  The weighting is applied to the whole record, as
the seat block applies it, so the optimum bounds ``seat.peak_mps2`` itself (a bound through the causal IIR
cascade would not: the program exploits any gap between two weightings, docs of
:mod:`workbench.rig.peak_bound`).  HiGHS solves it (``scipy.optimize.linprog``).  The certificate is weak
duality at HiGHS's multipliers: for any ``y >= 0`` on the rows ``A x <= b`` and the box ``lo <= x <= hi``,
``min t >= sum_i min(r_i lo_i, r_i hi_i) - y . b`` with ``r = c + A' y``.  It needs no trust in the solver;
``t_hi`` (ten times passive's weighted peak plus 1 m/s^2) is far above any optimum, so its end of the box
does not weaken it.

A truth with nonlinear effects (friction, end-stops: the realistic one) is refused with one line: the program
is not linear there.
"""

from __future__ import annotations

import math
import time

import numpy as np
import scipy.optimize
import scipy.sparse

from workbench.errors import InputError

from .clairvoyant_active import active_sweep, free_periods
from .peak_bound import MAX_WEIGHTED_SAMPLES, PeakBound, weighted_peak_mps2, weighting_matrix

__all__ = ["onset_peak_bound", "weighted_peak_mps2"]   # the latter re-exported from .peak_bound

_WHO = "from-onset peak bound"


def _shifted(column: np.ndarray, cols: int, every: int) -> np.ndarray:
    """Columns ``j = 0 .. cols - 1``: ``column`` delayed by ``j * every`` samples (lower-triangular Toeplitz)."""
    out = np.zeros((column.size, cols))
    for j in range(cols):
        out[j * every:, j] = column[:column.size - j * every]
    return out


def onset_peak_bound(model, nonlinear, floor_acc_mps2, fs: float, rate_hz: float, force_limit_n: float,
                     stroke_limit_m: float, onsets_s=None, substeps: int = 4, weighting: str = "Wk",
                     window_s: float | None = None) -> PeakBound:
    """The force sequence of least weighted seat-acceleration peak, from the onset, within the limits.

    Parameters
    ----------
    model : workbench.rig.model.RunModel
        The truth's linear part (:func:`workbench.rig.truth.truth_model`).
    nonlinear : sequence of Effect
        The truth's nonlinear effects: must be empty.
    floor_acc_mps2 : ndarray, shape (K,)
        Floor acceleration at the samples, m/s^2: the whole record the peak is taken over (at most
        :data:`~workbench.rig.peak_bound.MAX_WEIGHTED_SAMPLES` samples: the weighting is a dense matrix).
    fs, rate_hz : float
        Sample rate and force rate, Hz (``fs`` a whole multiple of the rate).
    force_limit_n, stroke_limit_m : float
        ``|F| <= force_limit_n`` at every period, ``|stroke| <= stroke_limit_m`` at every sample.
    onsets_s : sequence of float, optional
        The shock onsets, s: zero force on the periods that start before the first one.  None: every period
        free (the clairvoyant version).
    substeps : int
        As for :func:`~workbench.rig.clairvoyant_active.active_sweep` (one on a linear truth).
    weighting : str
        The frequency weighting, through the study's FFT weighting over the record.
    window_s : float, optional
        Hold the peak and the stroke rows on the samples from the first free period to this long after it
        only (None: every sample).  Fewer rows relax the program, so its optimum is still a lower bound on the
        record's peak (a weaker one); every force period stays free, the weighting is still the record's.

    Returns
    -------
    PeakBound
        ``peak_mps2`` the program's optimum, ``certified_peak_mps2`` its weak-duality bound, ``force_n`` one
        force per period, ``acc_mps2`` and ``stroke_m`` the seat acceleration and stroke at the optimum (from the
        program's own responses), ``weighted_fft_peak_mps2`` that acceleration's weighted peak.

    Raises
    ------
    InputError
        A truth with nonlinear effects; a limit that is not positive and finite; a record too long for the
        dense weighting; bad onsets or rate (as the VDV bound); no free period in the record; a stroke past the
        limit before the first free period, or a record on which no force keeps it (an infeasible program).
    """
    if nonlinear:
        names = ", ".join(sorted({str(getattr(e, "name", e)) for e in nonlinear}))
        raise InputError(f"{_WHO}: the least peak is a linear program only on a linear truth; this one has "
                         f"nonlinear effects ({names}): bound the ideal truth")
    if not (math.isfinite(stroke_limit_m) and stroke_limit_m > 0):
        raise InputError(f"{_WHO}: the stroke limit must be positive and finite, got {stroke_limit_m!r} m")
    w = np.asarray(floor_acc_mps2, dtype=float).ravel()
    K = w.size
    if K > MAX_WEIGHTED_SAMPLES:
        raise InputError(f"{_WHO}: the record has {K} samples, more than the {MAX_WEIGHTED_SAMPLES} a dense "
                         f"weighting takes: bound a shorter record")
    t0 = time.perf_counter()
    sweep = active_sweep(model, (), w, fs, rate_hz, force_limit_n, substeps, weighting)
    periods = sweep.size1_in(0)
    every = int(round(fs / rate_hz))
    free = free_periods(K, fs, rate_hz, onsets_s)
    if not free.any():
        raise InputError(f"{_WHO}: no force period starts within the record (onsets {list(onsets_s)} s)")
    first = int(np.argmax(free))
    start, cols = first * every, periods - first
    _, seat0, stroke0 = (np.asarray(v, dtype=float).ravel() for v in sweep(np.zeros(periods)))
    unit = np.zeros(periods)
    unit[first] = 1.0
    _, seat1, stroke1 = (np.asarray(v, dtype=float).ravel() for v in sweep(unit))
    pre_stroke = float(np.max(np.abs(stroke0[:start]))) if start else 0.0
    if pre_stroke > stroke_limit_m:
        raise InputError(f"{_WHO}: the stroke is {1e3 * pre_stroke:.1f} mm before the first free period, past the "
                         f"{1e3 * stroke_limit_m:g} mm limit: no force from the onset keeps it")
    # Responses to each free period's share, over the whole record (zero before the period starts).
    G_seat = np.zeros((K, cols))
    G_stroke = np.zeros((K, cols))
    G_seat[start:] = _shifted((seat1 - seat0)[start:], cols, every)
    G_stroke[start:] = _shifted((stroke1 - stroke0)[start:], cols, every)
    Wm = weighting_matrix(weighting, fs, K)         # the FFT weighting of the record, as a matrix
    stop = K
    if window_s is not None:
        if not (math.isfinite(window_s) and window_s > 0):
            raise InputError(f"{_WHO}: the window must be positive and finite, got {window_s!r} s")
        stop = min(K, start + int(math.ceil(window_s * fs)))
    # Peak rows on every sample up to `stop`: the FFT weighting is not causal, so the free forces move the
    # weighted samples before `start` too.  Stroke rows from `start` (before it the stroke is passive's, checked).
    H = Wm[:stop] @ G_seat
    p_all = Wm @ seat0
    p = p_all[:stop]
    rows = slice(start, stop)
    one, zero = np.ones((stop, 1)), np.zeros((stop - start, 1))
    A = np.block([[H, -one], [-H, -one], [G_stroke[rows], zero], [-G_stroke[rows], zero]])
    b = np.concatenate([-p, p, stroke_limit_m - stroke0[rows], stroke_limit_m + stroke0[rows]])
    c = np.zeros(cols + 1)
    c[-1] = 1.0
    t_hi = 10.0 * float(np.max(np.abs(p_all))) + 1.0
    lo = np.concatenate([-np.ones(cols), [0.0]])
    hi = np.concatenate([np.ones(cols), [t_hi]])
    res = scipy.optimize.linprog(c, A_ub=scipy.sparse.csr_matrix(A), b_ub=b, bounds=np.column_stack([lo, hi]),
                                 method="highs-ipm")
    if res.status == 2:
        raise InputError(f"{_WHO}: no force within {force_limit_n:g} N keeps the stroke within "
                         f"{1e3 * stroke_limit_m:g} mm on this record (the linear program is infeasible)")
    if res.status != 0 or res.x is None:
        raise RuntimeError(f"{_WHO}: HiGHS did not solve the linear program: {res.message}")
    z = res.x[:cols]
    y = np.maximum(-np.asarray(res.ineqlin.marginals, dtype=float), 0.0)
    r = c + A.T @ y
    # a peak is never negative, so 0 is a bound too (the dual's value can round to -1e-12 where the seat
    # can be held still)
    certified = max(float(np.sum(np.minimum(r * lo, r * hi)) - y @ b), 0.0)
    force = np.zeros(periods)
    force[first:] = force_limit_n * z
    acc = seat0 + G_seat @ z
    stroke = stroke0 + G_stroke @ z
    return PeakBound(peak_mps2=float(np.max(np.abs(p + H @ z))), acc_mps2=acc, stroke_m=stroke, force_n=force,
                     weighting=weighting, weighted_fft_peak_mps2=weighted_peak_mps2(acc, fs, weighting), start=0,
                     stop=stop, variables=cols + 1, seconds=time.perf_counter() - t0, certified_peak_mps2=certified)
