"""A bound on what one causal law can do on several floor records that begin alike.

The from-onset bound (:mod:`workbench.rig.clairvoyant_active`, (b)) is free from a shock's onset and
sees the rest of its record: it bounds a causal law on that record alone.  A law meets every record
of a family with one rule, and where two records are the same up to some time it must apply the same
force to both up to then (its force at ``t`` is a function of what it measured up to ``t``).  A bump's
first lobe and a pulse of the same shape are one such pair: the bump's floor then reverses, the
pulse's keeps its velocity, and the law cannot tell which it is riding until the floor does.

:func:`shared_prefix_bound` optimises one force sequence per record, held at zero before the onset
(as (b), and up to the first sample at which a floor moves) and **the same on records that are alike up to
the start of each period** (:func:`sharing_index`: for two records, every period that starts before they
first differ, :func:`divergence_sample`), free afterwards, with the stroke within its limit on every
record.  A family may branch more than once: pushes of several lengths that rise alike share the rise, and
the longer ones share their hold up to where the shorter end.  It minimises ``sum_i w_i r_i^4``, with ``r_i`` record ``i``'s seat VDV over passive's (the
causal IIR Wk, both on the truth's own recurrence) and weights ``w`` on the simplex.

Why its value bounds the **worst ratio** any causal law (exact sensors, zero force on a still floor,
as for (b)) reaches on the records.  Such a law's forces are one of the sequences searched, so for
every ``w``::

    sum_i w_i r_i(law)^4  >=  min over sequences of sum_i w_i r_i^4  =  m(w),
    max_i r_i(law)        >=  m(w)^(1/4)             (a weighted mean is at most the largest term).

Each ``w`` gives a valid bound ``m(w)^(1/4)`` on ``max_i r_i``; :func:`minimax_shared_prefix_bound`
moves ``w`` toward the records whose ratio is largest to raise it.  On the ideal truth the problem is
convex (acceleration and stroke linear in the force, the cost a sum of 4th powers, the stroke a slab),
so ``max_w m(w)^(1/4)`` *is* the least worst ratio (the minimax theorem), and the optimum's own
``max_i r_i`` is a sequence that reaches it.  The optimiser is L-BFGS-B under an augmented Lagrangian
(the from-onset bound's, :func:`workbench.rig.clairvoyant_active.minimise_within_stroke`): an unconverged inner
problem leaves ``m(w)`` above the true minimum, so the rounds and a rerun with more iterations are
reported.  On a truth with friction the problem is not convex and the value is a local optimum.
"""

from __future__ import annotations

import math
import tempfile
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from workbench.errors import InputError
from workbench.rig.clairvoyant import command_period
from workbench.rig.clairvoyant_active import (active_sweep, free_periods, jit_function, minimise_within_stroke,
                                              stroke_limit_certificate)

__all__ = ["SharedPrefixBound", "divergence_sample", "first_lobe_end", "minimax_shared_prefix_bound", "shared_prefix_bound",
           "sharing_index"]

_WHO = "shared-prefix bound"


@dataclass(frozen=True)
class SharedPrefixBound:
    """What :func:`shared_prefix_bound` found."""

    force_n: tuple
    """The best force commands per record, one per period, N (equal on the shared periods)."""
    rate_hz: float
    """Their rate, Hz."""
    weights: np.ndarray
    """The weights ``w`` on the records (summing to 1)."""
    shared_periods: int
    """How many periods (from the record's start) are the same on every record."""
    divergence_s: float
    """When the records first differ (any two of them), s from the first sample."""
    vdv_iir_mps175: np.ndarray
    """Per record, the recurrence's VDV of the IIR-Wk-weighted seat acceleration at the best forces, m/s^1.75."""
    passive_vdv_iir_mps175: np.ndarray
    """Per record, the same at zero force (the passive seat), m/s^1.75."""
    stroke_max_m: np.ndarray
    """Per record, the largest |stroke| at the best forces, m."""
    weighted_ratio4: float
    """``m(w) = sum_i w_i r_i^4`` at the best forces (the objective)."""
    rounds: tuple
    """Per augmented-Lagrangian round: ``(rho, objective, largest stroke excess m, iterations, message)``."""
    seconds: float
    """Wall time, s."""
    certified_ratio4: float | None = None
    """A certified lower bound on ``m(w)`` over every force sequence with the shared prefix, zero before the
    floor moves and the stroke within the limit itself
    (:func:`workbench.rig.clairvoyant_active.stroke_limit_certificate`); None on a truth with nonlinear effects,
    where the problem is not convex."""

    @property
    def worst_ratio_certified(self) -> float | None:
        """``certified_ratio4^(1/4)``: no causal law's largest ratio is below it, whether or not the optimiser
        converged (None on a nonlinear truth)."""
        return None if self.certified_ratio4 is None else max(float(self.certified_ratio4), 0.0) ** 0.25

    @property
    def ratio(self) -> np.ndarray:
        """Per record, the seat VDV over passive's at the best forces."""
        return self.vdv_iir_mps175 / self.passive_vdv_iir_mps175

    @property
    def worst_ratio_lower(self) -> float:
        """``m(w)^(1/4)``: no causal law's largest ratio over the records is below it."""
        return float(self.weighted_ratio4) ** 0.25

    @property
    def worst_ratio_reached(self) -> float:
        """The best forces' own largest ratio: a point (non-causal in general) reaching at most this."""
        return float(np.max(self.ratio))


def first_lobe_end(acc_mps2, start: int = 0, fraction: float = 0.1) -> int:
    """The end of a record's first lobe of floor acceleration: where a bump's companion pulse stops.

    The lobe starts at the first sample from ``start`` whose |acceleration| is at least ``fraction`` of the
    largest from there; it ends at the first later sample of the other sign (or zero).  A bump and the
    record equal to it up to that sample, then a still floor (a velocity step, what the ``shock`` kind is),
    are the pair :func:`shared_prefix_bound` is for.

    Parameters
    ----------
    acc_mps2 : array_like
        Floor acceleration at the samples, m/s^2.
    start : int, optional
        The first sample looked at (a shock's onset).
    fraction : float, optional
        The share of the largest |acceleration| that starts the lobe.

    Returns
    -------
    int
        That sample's index; the record's length if the sign never changes or the record is still.
    """
    a = np.asarray(acc_mps2, dtype=float)
    peak = float(np.max(np.abs(a[start:]), initial=0.0))
    if peak == 0.0:
        return a.size
    k0 = start + int(np.flatnonzero(np.abs(a[start:]) >= fraction * peak)[0])
    sign = np.sign(a[k0])
    flips = np.flatnonzero(np.sign(a[k0:]) != sign)
    return a.size if flips.size == 0 else k0 + int(flips[0])


def divergence_sample(floors) -> int:
    """The first sample at which the records differ (their length when they never do).

    Parameters
    ----------
    floors : sequence of array_like
        Floor accelerations at the samples, m/s^2, all of one length.

    Returns
    -------
    int
    """
    rows = _records(floors)
    same = np.all(rows == rows[0], axis=0)
    where = np.flatnonzero(~same)
    return int(where[0]) if where.size else int(rows.shape[1])


def sharing_index(floors, every: int, periods: int) -> np.ndarray:
    """Which force each record applies on each period: equal entries where records are alike up to then.

    Period ``p`` starts at sample ``p * every``; a causal law's force there is a function of the floor up to
    that sample, so records equal on samples ``0 .. p * every`` get the same force on period ``p``.  Being
    equal up to a sample is an equivalence, so each period splits the records into classes; a family may
    branch more than once (pushes of several lengths that begin alike: all share the rise, the longer ones
    share more).

    Parameters
    ----------
    floors : sequence of array_like
        The records, all of one length.
    every : int
        Samples per period.
    periods : int
        Periods per record.

    Returns
    -------
    ndarray of int, shape (records, periods)
        ``index[i, p]``: the decision variable of record ``i``'s force on period ``p``; variables are numbered
        0, 1, ... by period, then by the class's first record.
    """
    rows = _records(floors)
    R, K = rows.shape
    first = np.full((R, R), K)
    for i in range(R):
        for j in range(i + 1, R):
            first[i, j] = first[j, i] = divergence_sample([rows[i], rows[j]])
    starts = np.arange(periods) * int(every)
    # class of record i on period p: the first record alike with it on samples 0..start
    owner = np.array([[int(np.flatnonzero(first[i] > k)[0]) for k in starts] for i in range(R)])
    index = np.empty((R, periods), dtype=int)
    n = 0
    for p in range(periods):
        numbers = {}
        for c in sorted(set(owner[:, p].tolist())):
            numbers[c] = n
            n += 1
        index[:, p] = [numbers[c] for c in owner[:, p]]
    return index


def _records(floors) -> np.ndarray:
    rows = [np.asarray(f, dtype=float).ravel() for f in floors]
    if len(rows) < 1 or any(r.size != rows[0].size for r in rows):
        raise InputError(f"{_WHO}: the floor records must be one or more of one length, got lengths "
                         f"{[r.size for r in rows]}")
    if rows[0].size < 2 or not all(np.all(np.isfinite(r)) for r in rows):
        raise InputError(f"{_WHO}: the floor records need at least two finite samples each")
    return np.vstack(rows)


def shared_prefix_bound(model, nonlinear, floors, fs: float, rate_hz: float, force_limit_n: float,
                        stroke_limit_m: float, onset_s: float, weights=None, substeps: int = 4,
                        max_iter: int = 300, rounds: int = 8, weighting: str = "Wk", margin: float = 1e-3,
                        starts=None, jit: bool = True) -> SharedPrefixBound:
    """The forces, one sequence per record, of least ``sum_i w_i r_i^4`` with the shared prefixes enforced.

    Records alike up to a period's start apply one force on it (:func:`sharing_index`).

    Parameters
    ----------
    model, nonlinear, fs, rate_hz, force_limit_n, substeps, weighting
        As for :func:`workbench.rig.clairvoyant_active.active_sweep`.
    floors : sequence of array_like
        The records (floor acceleration per sample, m/s^2), all of one length and still before ``onset_s``.
    stroke_limit_m : float
        ``|stroke| <= stroke_limit_m`` at every sample of every record, m.
    onset_s : float
        Every record is still (zero floor acceleration) before it, s.  The force is zero on the periods
        starting before the first sample at which some record's floor is not zero (the from-onset bound's
        premise, one sample tighter: a half-sine is still zero at its onset).
    weights : array_like, optional
        ``w``, one non-negative value per record, not all zero (normalised to sum 1; default equal).
    max_iter, rounds, margin, jit
        As for :func:`workbench.rig.clairvoyant_active.active_bound`.
    starts : sequence of sequence of array_like, optional
        Starting points, each one force sequence per record (N per period); zero force when omitted.

    Returns
    -------
    SharedPrefixBound

    Raises
    ------
    InputError
        Records of different lengths or not finite, a record that moves before the onset, weights of
        the wrong size or negative or all zero, limits that are not positive and finite.
    """
    rows = _records(floors)
    R, K = rows.shape
    if not (math.isfinite(stroke_limit_m) and stroke_limit_m > 0):
        raise InputError(f"{_WHO}: the stroke limit must be positive and finite, got {stroke_limit_m!r} m")
    if not (math.isfinite(onset_s) and onset_s >= 0):
        raise InputError(f"{_WHO}: the onset must be a finite time >= 0 s, got {onset_s!r}")
    before = np.arange(K) / fs < onset_s - 1e-9 / fs
    if np.any(rows[:, before] != 0.0):
        raise InputError(f"{_WHO}: every record must be still (zero floor acceleration) before the onset "
                         f"{onset_s:g} s: zero force there is then what a law at rest applies")
    w = np.full(R, 1.0 / R) if weights is None else np.asarray(weights, dtype=float).ravel()
    if w.size != R or np.any(~np.isfinite(w)) or np.any(w < 0) or not np.sum(w) > 0:
        raise InputError(f"{_WHO}: the weights must be {R} non-negative numbers, not all zero, got {weights!r}")
    w = w / np.sum(w)
    every = command_period(fs, rate_hz, _WHO, "force")
    k_div = divergence_sample(rows)
    sweeps = [active_sweep(model, nonlinear, r, fs, rate_hz, force_limit_n, substeps, weighting) for r in rows]
    periods = sweeps[0].size1_in(0)
    # Free from the first sample at which some record's floor is not still: a law at rest that reads zero
    # there applies zero (the onset itself, where a half-sine starts at zero, is still).
    moving = np.flatnonzero(np.any(rows != 0.0, axis=0))
    first_s = (moving[0] if moving.size else K) / fs
    free = free_periods(K, fs, rate_hz, [max(onset_s, first_s)])
    passive = np.array([float(s(np.zeros(periods))[0]) for s in sweeps])
    if np.any(passive <= 0):
        raise InputError(f"{_WHO}: a record leaves the passive seat still (zero VDV): no ratio to passive")
    # A period's force may use the floor up to the sample it starts at: records alike up to then share it.
    index = sharing_index(rows, every, periods)
    n_shared = int(np.sum(np.all(index == index[0], axis=0)))   # the periods every record shares
    n_var = int(index.max()) + 1
    var_period = np.empty(n_var, dtype=int)
    var_period[index] = np.arange(periods)[None, :]

    def record_shares(zz, i):
        """Record ``i``'s force shares from the decision vector (one entry per period and class of records
        alike up to that period's start; symbolic or numeric)."""
        return zz[index[i].tolist()] if isinstance(zz, ca.MX) else np.asarray(zz)[index[i]]

    z = ca.MX.sym("z", n_var)
    lam, rho, scale = ca.MX.sym("lam", R * K), ca.MX.sym("rho"), ca.MX.sym("scale")
    costs, strokes = [], []
    for i, sweep in enumerate(sweeps):
        c_i, _, s_i = sweep(record_shares(z, i))
        costs.append(c_i)
        strokes.append(s_i)
    cost = sum(w[i] * costs[i] / passive[i] for i in range(R))
    stroke = ca.vertcat(*strokes)
    L = (1.0 - margin) * stroke_limit_m
    g = (stroke / L) ** 2 - 1.0
    al = cost / scale + ca.sumsqr(ca.fmax(0, lam + rho * g)) / (2 * rho) - ca.sumsqr(lam) / (2 * rho)
    bounds = [(-1.0, 1.0) if free[p] else (0.0, 0.0) for p in var_period]

    def pack(seqs):
        seqs = [np.clip(np.asarray(s, dtype=float).ravel()[:periods] / force_limit_n, -1, 1) * free for s in seqs]
        if len(seqs) != R or any(s.size != periods for s in seqs):
            raise InputError(f"{_WHO}: a start needs {R} force sequences of {periods} values")
        # a shared entry starts at the mean of its records' values
        total, count = np.zeros(n_var), np.zeros(n_var)
        for i, seq in enumerate(seqs):
            np.add.at(total, index[i], seq)
            np.add.at(count, index[i], 1.0)
        return total / count

    zs = [np.zeros(z.size1())] if not starts else [pack(s) for s in starts]
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="workbench-jit-") as folder:
        fg = jit_function("al_prefix", [z, lam, rho, scale], [al, ca.gradient(al, z)], folder if jit else None)
        cs = jit_function("cost_stroke_prefix", [z], [cost, stroke], folder if jit else None)
        best = minimise_within_stroke(fg, cs, zs, bounds, R * K, L, stroke_limit_m, max_iter, rounds)
        certified = None
        if not nonlinear:   # convex: the multipliers certify m(w) on the stroke limit itself
            certified = stroke_limit_certificate(cost, stroke, z, stroke_limit_m, best, bounds, folder if jit else None)
        del fg, cs
    _, zb, objective, _, log, _ = best
    # Each record's cost and stroke at the optimum, from the same graph the optimiser ran.
    each_cost, each_stroke = ca.Function("each", [z], [ca.vertcat(*costs), stroke])(zb)
    record_cost = np.asarray(each_cost).ravel()
    smax = np.max(np.abs(np.asarray(each_stroke).reshape(R, K)), axis=1)
    forces = tuple(force_limit_n * record_shares(np.asarray(zb, dtype=float).ravel(), i) for i in range(R))
    return SharedPrefixBound(force_n=forces, rate_hz=float(rate_hz), weights=w, shared_periods=int(n_shared),
                             divergence_s=k_div / fs, vdv_iir_mps175=(record_cost * K / fs) ** 0.25,
                             passive_vdv_iir_mps175=(passive * K / fs) ** 0.25, stroke_max_m=smax,
                             weighted_ratio4=float(objective), rounds=tuple(log),
                             seconds=time.perf_counter() - t0, certified_ratio4=certified)


def minimax_shared_prefix_bound(model, nonlinear, floors, fs: float, rate_hz: float, force_limit_n: float,
                                stroke_limit_m: float, onset_s: float, iterations: int = 6, step: float = 1.0,
                                log=None, **kw):
    """:func:`shared_prefix_bound` over weights moved toward the records of largest ratio, keeping the best bound.

    Each iteration solves at ``w`` (warm-started from the last optimum), then sets
    ``w_i <- w_i (r_i^4 / m(w))^step`` (normalised): a record whose ratio is above the weighted mean
    gains weight.  Every iterate's ``m(w)^(1/4)`` is a bound on the worst ratio (the module's docstring);
    the largest is returned with the smallest ``worst_ratio_reached`` seen.

    Parameters
    ----------
    model, nonlinear, floors, fs, rate_hz, force_limit_n, stroke_limit_m, onset_s, **kw
        As for :func:`shared_prefix_bound`.
    iterations : int
        Weight updates (solves) at most.
    step : float
        The update's exponent.
    log : callable, optional
        Called with one line per solve.

    Returns
    -------
    best : SharedPrefixBound
        The iterate of the largest ``worst_ratio_lower``.
    reached : float
        The smallest ``worst_ratio_reached`` over the iterates.
    history : list of SharedPrefixBound
        Every iterate.
    """
    R = _records(floors).shape[0]
    w = np.full(R, 1.0 / R)
    history, start = [], None
    for _ in range(max(1, int(iterations))):
        found = shared_prefix_bound(model, nonlinear, floors, fs, rate_hz, force_limit_n, stroke_limit_m, onset_s,
                                    weights=w, starts=None if start is None else [start, [np.zeros(f.size) for f in start]],
                                    **kw)
        history.append(found)
        if log is not None:
            log(f"w = {np.array2string(found.weights, precision=3)}: ratios "
                f"{np.array2string(found.ratio, precision=3)}, bound m(w)^(1/4) {found.worst_ratio_lower:.4f}"
                + ("" if found.certified_ratio4 is None else f" (certified {found.worst_ratio_certified:.4f})")
                + f" ({found.seconds:.0f} s)")
        start = list(found.force_n)
        r4 = found.ratio ** 4
        m = float(np.dot(found.weights, r4))
        if not m > 0:
            break
        w = found.weights * (r4 / m) ** step
        w = w / np.sum(w)
    best = max(history, key=lambda h: h.worst_ratio_lower)
    return best, min(h.worst_ratio_reached for h in history), history
