"""Lower bounds on a seat's peak acceleration: the least peak any seat reaches with its stroke in the limit.

A seat's stroke is its frame's displacement relative to the floor, ``s = z_s - z_f``.  Keeping
``|s| <= L`` on a record forces the seat to follow the floor's large motions, and following them
takes acceleration.  How much at least?  Two linear programmes answer it, both *clairvoyant* (they
know the whole record), so each is a lower bound for every controller, causal or not:

(a) **kinematic** (:func:`kinematic_peak_bound`): no plant, no force limit.  The seat's trajectory
    is free: its acceleration ``a_k`` at the samples, joined by the same triangle hold the study
    puts on the floor (piecewise-linear acceleration between samples), integrated exactly::

        v[k+1] = v[k] + T (a[k] + a[k+1]) / 2
        z[k+1] = z[k] + T v[k] + T^2 (2 a[k] + a[k+1]) / 6

    from rest (``z[0] = v[0] = 0``, like every run), the floor's ``z_f`` by the same recurrence
    (:func:`floor_motion`).  Minimise ``max_k |y_k|`` subject to ``|z_k - z_f,k| <= L``, with
    ``y = a`` (the unweighted peak) or ``y`` the ISO-weighted ``a`` (the study's ``seat.peak_mps2``
    is the Wk-weighted peak: a linear map, here the study's own FFT weighting,
    :func:`workbench.iso.weighting.apply_weighting`, as a dense ``n x n`` matrix on the
    acceleration, so records of at most :data:`MAX_WEIGHTED_SAMPLES`).  It holds on any truth: it
    asks nothing of the seat but that its stroke stays within ``L``.  In the continuum limit
    (``T -> 0``) a velocity step ``dv`` at ``t = 0`` needs ``dv^2 / (2 L)`` and a late one, with a
    run-up, ``dv^2 / (16 L)`` (tests/test_peak_bound.py).

(b) **plant** (:func:`plant_peak_bound`): the ideal truth's seat is a linear plant, sampled by the
    study's simulator with its exact held discretisation (:func:`workbench.simulation.discretisation.
    discretise_held`: the floor's triangle hold, the force held over each period), its outputs
    read just after the force update.  The decision is the force sequence ``|F_k| <= F_max``; the
    seat-frame acceleration and the stroke at the samples are exact linear functions of it, so the
    LP's value is the least peak the study's sampled seat acceleration can have on that truth,
    with the stroke in the limit at every sample.  It has what (a) leaves out (the seat carries the
    occupant, the force is limited), but it constrains the samples only, where (a) also fixes the
    motion between them, so it is not always above (a) (on 1.5 s of the shocks study's ride, 0.141
    against 0.248 m/s^2).  On a window ``[start, stop)`` of the record the plant's
    state at ``start`` is left free (the stroke there within the limit): that contains every
    state a controller can bring the seat to, so the window's value is still a lower bound on the
    peak over the window, hence over the record.  :func:`kinematic_peak_bound` takes a window the
    same way.  A window bounds the unweighted peak only: with the weighting filter's state free at
    ``start`` the LP cancels the weighted output altogether (an acceleration linear in time, which
    the band-limiting high-pass's double zero at ``s = 0`` removes, from a matching state: measured,
    a bound of 0 on 3 s of the shocks study's ride), a valid but empty bound, so it is refused.

Formulation.  Both are the epigraph LP ``min t`` s.t. ``-t <= y_k <= t``, solved by HiGHS
(``scipy.optimize.linprog``).  (a) keeps the states of every sample as variables and the recurrence as
sparse equality rows (``scipy.sparse``; interior point): the 60 s ride at 500 Hz, 90 000 variables,
took 318 s unweighted on the loaded 2-core machine, about 2 s for 1 500 samples; weighted, the dense
block makes it slow (213 s for 1 000 samples, 3 s for 300).  (b) is condensed: the force
sequence (and the free start state) are the only variables, the outputs dense Toeplitz rows of the
plant's impulse response (:func:`workbench.simulation.discretisation.propagate`), interior point.  The
sparse form of (b) did not solve (the 12-state occupant's stiff modes: HiGHS's interior point stopped
on a solve error, its simplex took 88 s for 750 samples); condensed, it is meant for windows of a few
seconds (``n^2`` dense entries).

What the bound is, exactly.  (a) bounds the peak over trajectories whose acceleration is
piecewise linear between the samples; a real trajectory's samples are joined otherwise, so (a) is
the continuum bound up to ``O(T)`` (on a velocity step the discrete optimum is
``dv^2 / (2 (L + dv T))``, 4 % below the continuum at 500 Hz for 1 m/s within 50 mm).  (b) is
exact for the sampled output of the ideal truth.  Weighted values use the study's FFT weighting
exactly, not the causal IIR cascade (:func:`workbench.iso.weighting.weighting_ss`): the LP
exploits any gap between two weightings (measured: the Wk-IIR optimum on a 15 m/s^2 pulse, IIR
peak 0.208 m/s^2, has an FFT-weighted peak of 0.347), so a bound through the IIR form is no bound
on the study's ``seat.peak_mps2``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.optimize
import scipy.sparse as sp

from workbench.errors import InputError

__all__ = ["MAX_WEIGHTED_SAMPLES", "PeakBound", "floor_motion", "kinematic_peak_bound", "plant_peak_bound",
           "replay_force", "weighted_peak_mps2", "weighting_matrix"]

_WHO = "peak bound"


@dataclass(frozen=True)
class PeakBound:
    """What a peak bound found (see the module docstring)."""

    peak_mps2: float
    """The LP's optimum: no seat keeping its stroke within the limit has a lower peak, m/s^2."""
    acc_mps2: np.ndarray
    """The optimal seat-frame acceleration (unweighted) at the samples of the window, m/s^2."""
    stroke_m: np.ndarray
    """Its stroke at the samples, m."""
    force_n: np.ndarray | None
    """The optimal force per sample, N (:func:`plant_peak_bound`; None for the kinematic bound)."""
    weighting: str | None
    """The weighting the peak is of (None: unweighted)."""
    weighted_fft_peak_mps2: float | None
    """The FFT-weighted (the study's ``seat.peak_mps2``) peak of ``acc_mps2``, m/s^2 (None unweighted, and on
    a window that does not start at sample 0, where the filter's state at its start is the LP's own)."""
    start: int
    """First sample of the window."""
    stop: int
    """One past its last sample."""
    variables: int
    """Size of the LP."""
    seconds: float
    """Wall time of the solve, s."""
    certified_peak_mps2: float | None = None
    """A lower bound on the peak from the LP's multipliers by weak duality, m/s^2: it holds whether or not the
    solver converged (:func:`workbench.rig.onset_peak_bound.onset_peak_bound`; None where not computed)."""


def floor_motion(floor_acc_mps2, fs_hz: float, velocity0_mps: float = 0.0, displacement0_m: float = 0.0):
    """Floor velocity and displacement under the study's triangle hold, exactly, from rest.

    Parameters
    ----------
    floor_acc_mps2 : array_like, shape (K,)
        Floor acceleration at the samples (on the controller grid), m/s^2.
    fs_hz : float
        Sample rate, Hz.
    velocity0_mps, displacement0_m : float
        Velocity and displacement at the first sample.

    Returns
    -------
    velocity_mps, displacement_m : ndarray, shape (K,)
        ``v[k+1] = v[k] + T (a[k] + a[k+1]) / 2``, ``z[k+1] = z[k] + T v[k] + T^2 (2 a[k] + a[k+1]) / 6``.
    """
    a = np.asarray(floor_acc_mps2, dtype=float)
    T = 1.0 / float(fs_hz)
    dv = 0.5 * T * (a[:-1] + a[1:])
    v = velocity0_mps + np.concatenate([[0.0], np.cumsum(dv)])
    dz = T * v[:-1] + T * T * (2.0 * a[:-1] + a[1:]) / 6.0
    z = displacement0_m + np.concatenate([[0.0], np.cumsum(dz)])
    return v, z


def _check(fs_hz, stroke_limit_m, n: int):
    if not (math.isfinite(fs_hz) and fs_hz > 0):
        raise InputError(f"{_WHO}: the sample rate must be positive and finite, got {fs_hz!r} Hz")
    if not (math.isfinite(stroke_limit_m) and stroke_limit_m > 0):
        raise InputError(f"{_WHO}: the stroke limit must be positive and finite, got {stroke_limit_m!r} m")
    if n < 3:
        raise InputError(f"{_WHO}: the record needs at least three samples, got {n}")


def _window(n: int, window) -> tuple[int, int]:
    if window is None:
        return 0, n
    start, stop = (int(v) for v in window)
    if not 0 <= start < stop <= n or stop - start < 3:
        raise InputError(f"{_WHO}: window {tuple(window)!r} is not within the record's {n} samples "
                         f"(at least three samples)")
    return start, stop


def _unweighted_window(weighting, start: int, window) -> None:
    if weighting is not None and start > 0:
        raise InputError(f"{_WHO}: a weighted peak is bounded on a record from its start only (on a window the "
                         f"filter's free state cancels the weighted output); got window {tuple(window)!r}")


#: Largest record a weighted bound takes: its weighting is a dense ``n x n`` matrix.
MAX_WEIGHTED_SAMPLES = 6000


def _weight(weighting: str, fs_hz: float, columns: np.ndarray) -> np.ndarray:
    """The study's FFT weighting (:func:`workbench.iso.weighting.apply_weighting`) of each column of ``columns``.

    The FFT weighting is linear, so ``W x`` for a matrix ``x`` of signals (time down the rows) is
    the weighting of each column: with ``columns = I`` it is the weighting's exact ``n x n`` matrix.
    """
    from workbench.iso.weighting import apply_weighting

    n = columns.shape[0]
    if n > MAX_WEIGHTED_SAMPLES:
        raise InputError(f"{_WHO}: a weighted bound takes at most {MAX_WEIGHTED_SAMPLES} samples (its weighting "
                         f"is a dense matrix), got {n}: bound the unweighted peak, or a shorter record")
    return apply_weighting(np.ascontiguousarray(columns.T), fs_hz, weighting, method="fft").T


def weighting_matrix(weighting: str, fs_hz: float, samples: int) -> np.ndarray:
    """The study's FFT weighting of a record of ``samples`` samples as a dense matrix ``W`` (``W a`` weights ``a``).

    Parameters
    ----------
    weighting : str
        The weighting (``"Wk"``).
    fs_hz : float
        Sample rate, Hz.
    samples : int
        Record length, at most :data:`MAX_WEIGHTED_SAMPLES`.

    Returns
    -------
    ndarray, shape (samples, samples)

    Raises
    ------
    InputError
        A record longer than :data:`MAX_WEIGHTED_SAMPLES`.
    """
    return _weight(weighting, fs_hz, np.eye(int(samples)))


def _solve_epigraph(n, phi, b0, b1, c_known, C, D, e_known, peak_row, stroke_row, L, x0, u_bounds, peak_u=None):
    """``min t`` over the states ``X_k`` and inputs ``U_k`` of a linear recurrence, by HiGHS.

    ``X[k+1] = phi X[k] + b0 U[k] + b1 U[k+1] + c_known[k]`` (``k < n - 1``), outputs
    ``Y[k] = C X[k] + D U[k] + e_known[k]``; ``|Y[k, peak_row]| <= t`` and ``|Y[k, stroke_row]| <= L``;
    ``X[0] = x0`` (None: free).  ``peak_u`` (dense, ``n x n``, one input): the peak is ``peak_u U``
    in place of that row.  Returns ``(t, X, U, Y, seconds, variables)``.
    """
    nx, nu = b0.shape
    ny = C.shape[0]
    nX, nU = n * nx, n * nu
    nvar = nX + nU + 1
    # Equality rows: X[k+1] - phi X[k] - b0 U[k] - b1 U[k+1] = c_known[k].
    shift = sp.eye(n - 1, n, k=1, format="csr")
    here = sp.eye(n - 1, n, format="csr")
    a_x = sp.kron(shift, sp.eye(nx)) - sp.kron(here, sp.csr_matrix(phi))
    a_u = -sp.kron(here, sp.csr_matrix(b0))
    if np.any(b1):
        a_u = a_u - sp.kron(shift, sp.csr_matrix(b1))
    a_eq = sp.hstack([a_x, a_u, sp.csr_matrix(((n - 1) * nx, 1))], format="csr")
    b_eq = np.asarray(c_known, dtype=float)[: n - 1].reshape(-1)
    # Output rows of the peak and the stroke at every sample.
    rows = []
    for r in (peak_row, stroke_row):
        cr = sp.kron(sp.eye(n), sp.csr_matrix(C[r:r + 1]))
        dr = sp.kron(sp.eye(n), sp.csr_matrix(D[r:r + 1]))
        rows.append(sp.hstack([cr, dr], format="csr"))
    y_peak, y_stroke = rows
    if peak_u is not None:
        y_peak = sp.hstack([sp.csr_matrix((n, nX)), sp.csr_matrix(peak_u)], format="csr")
    col_t = sp.csr_matrix(np.ones((n, 1)))
    zero_t = sp.csr_matrix((n, 1))
    a_ub = sp.vstack([sp.hstack([y_peak, -col_t]), sp.hstack([-y_peak, -col_t]),
                      sp.hstack([y_stroke, zero_t]), sp.hstack([-y_stroke, zero_t])], format="csr")
    ep, es = e_known[:, peak_row], e_known[:, stroke_row]
    b_ub = np.concatenate([-ep, ep, L - es, L + es])
    bounds = np.full((nvar, 2), np.nan)
    bounds[:, 0], bounds[:, 1] = -np.inf, np.inf
    if x0 is not None:
        bounds[:nx, 0] = bounds[:nx, 1] = x0
    bounds[nX:nX + nU, 0], bounds[nX:nX + nU, 1] = u_bounds
    bounds[-1] = (0.0, np.inf)
    cost = np.zeros(nvar)
    cost[-1] = 1.0
    t0 = time.perf_counter()
    res = scipy.optimize.linprog(cost, A_ub=a_ub, b_ub=b_ub, A_eq=a_eq, b_eq=b_eq, bounds=bounds, method="highs-ipm")
    seconds = time.perf_counter() - t0
    if res.status != 0:
        raise InputError(f"{_WHO}: the linear programme did not solve ({res.message})")
    X = res.x[:nX].reshape(n, nx)
    U = res.x[nX:nX + nU].reshape(n, nu)
    Y = X @ C.T + U @ D.T + e_known
    return float(res.x[-1]), X, U, Y, seconds, nvar


def weighted_peak_mps2(seat_acc_mps2, fs_hz: float, weighting: str = "Wk") -> float:
    """The seat block's peak: the largest |FFT-weighted seat acceleration| of a record, m/s^2.

    Parameters
    ----------
    seat_acc_mps2 : array_like
        Seat-frame acceleration at the samples, m/s^2.
    fs_hz : float
        Sample rate, Hz.
    weighting : str
        The weighting (default Wk).

    Returns
    -------
    float
    """
    from workbench.iso.weighting import apply_weighting

    return float(np.max(np.abs(apply_weighting(np.asarray(seat_acc_mps2, dtype=float), fs_hz, weighting,
                                               method="fft"))))


def _fft_peak(acc, fs, weighting):
    return None if weighting is None else weighted_peak_mps2(acc, fs, weighting)


def kinematic_peak_bound(floor_acc_mps2, fs_hz: float, stroke_limit_m: float, *,
                         weighting: str | None = None, window=None) -> PeakBound:
    """The least peak seat acceleration of any trajectory keeping ``|z_s - z_f| <= L`` (bound (a)).

    Parameters
    ----------
    floor_acc_mps2 : array_like, shape (K,)
        Floor acceleration at the samples (the controller grid, as the study builds it), m/s^2.
    fs_hz : float
        Sample rate, Hz.
    stroke_limit_m : float
        ``L``, m.
    weighting : str, optional
        Bound the peak of the ISO-weighted acceleration (``"Wk"``: the study's ``seat.peak_mps2``
        on the vertical axis) through the study's FFT weighting; None: the unweighted peak.
    window : (int, int), optional
        Samples ``[start, stop)``; with ``start > 0`` the seat's position (its stroke within the
        limit) and velocity at ``start`` are free (module docstring); unweighted only.

    Returns
    -------
    PeakBound
        ``force_n`` is None.

    Raises
    ------
    InputError
        A rate or limit that is not positive and finite, fewer than three samples, an LP that fails.
    """
    w = np.asarray(floor_acc_mps2, dtype=float).ravel()
    fs, L = float(fs_hz), float(stroke_limit_m)
    _check(fs, L, w.size)
    start, stop = _window(w.size, window)
    _unweighted_window(weighting, start, window)
    T = 1.0 / fs
    _, zf = floor_motion(w, fs)
    zf = zf[start:stop]
    n = zf.size
    # States [v, z], input a: the triangle hold's exact double integration.
    phi = np.array([[1.0, 0.0], [T, 1.0]])
    b0 = np.array([[T / 2], [T * T / 3]])
    b1 = np.array([[T / 2], [T * T / 6]])
    C = np.array([[0.0, 0.0], [0.0, 1.0]])          # rows: peak = a, stroke = z - zf
    D = np.array([[1.0], [0.0]])
    weights = None if weighting is None else _weight(weighting, fs, np.eye(n))
    e = np.zeros((n, 2))
    e[:, 1] = -zf
    t, X, U, Y, secs, nvar = _solve_epigraph(n, phi, b0, b1, np.zeros((n - 1, 2)), C, D, e, 0, 1, L,
                                             np.zeros(2) if start == 0 else None, (-np.inf, np.inf), weights)
    acc = U[:, 0]
    return PeakBound(peak_mps2=t, acc_mps2=acc, stroke_m=Y[:, 1], force_n=None, weighting=weighting,
                     weighted_fft_peak_mps2=None if start else _fft_peak(acc, fs, weighting), start=start, stop=stop,
                     variables=nvar, seconds=secs)


def _plant_of(plant, fs_hz: float):
    """The simulator's own view of a plant: ``(read plant, held discretisation)``."""
    from workbench.simulation.discretisation import discretise_held
    from workbench.simulation.plant import read_plant

    p = read_plant(plant)
    return p, discretise_held(p.a, p.b_floor, p.b_force, 1.0 / fs_hz, 0.0)


def _responses(phi, b0, known, C, D, e):
    """Of ``x[k+1] = phi x[k] + b0 u[k] + known[k]``, ``y = C x + D u + e`` over ``n`` samples:
    ``(h, O, f)``: the input's impulse response ``h (n, ny)``, the free response ``O (n, ny, nx)`` of
    ``x[0]`` and the forced response ``f (n, ny)`` of ``known`` and ``e`` from ``x[0] = 0``."""
    from workbench.simulation.discretisation import propagate

    n, nx = known.shape[0] + 1, phi.shape[0]
    impulse = np.zeros((n - 1, 1))
    impulse[0] = 1.0
    h = propagate(phi, b0[:, None] if b0.ndim == 1 else b0, impulse, np.zeros(nx), c=C)
    h[0] += D[:, 0]
    free = np.stack([propagate(phi, np.zeros((nx, 1)), np.zeros((n - 1, 1)), np.eye(nx)[i], c=C)
                     for i in range(nx)], axis=-1)
    forced = propagate(phi, np.eye(nx), known, np.zeros(nx), c=C) + e
    return h, free, forced


def _solve_condensed(n, phi, b0, known, C, D, e, L, free_start, weight=None):
    """``min t`` over the inputs ``u in [-1, 1]^n`` (and ``x[0]`` when ``free_start``), condensed.

    Rows 0 and 1 of ``y`` are the seat acceleration and the stroke: ``|W y0| <= t`` (``W = weight``,
    a linear map of signals down the rows; identity when None), ``|y1| <= L``.  Returns
    ``(t, (u, y, x0), seconds, variables)``.
    """
    h, free, forced = _responses(phi, b0, known, C, D, e)
    nx = phi.shape[0]
    ga, gs = (scipy.linalg.toeplitz(h[:, r], np.zeros(n)) for r in (0, 1))
    oa, os_ = free[:, 0, :], free[:, 1, :]
    fa = forced[:, 0]
    if weight is None:
        gp, op, fp = ga, oa, fa
    else:
        gp, op, fp = (m[:, 0] if m.ndim == 2 and m.shape[1] == 1 else m
                      for m in (weight(ga), weight(oa), weight(fa[:, None])))
    if not free_start:
        op, os_ = op[:, :0], os_[:, :0]
    nz = op.shape[1]
    one, zero = np.ones((n, 1)), np.zeros((n, 1))
    a_ub = np.block([[gp, op, -one], [-gp, -op, -one], [gs, os_, zero], [-gs, -os_, zero]])
    b_ub = np.concatenate([-fp, fp, L - forced[:, 1], L + forced[:, 1]])
    bounds = [(-1.0, 1.0)] * n + [(None, None)] * nz + [(0.0, None)]
    cost = np.zeros(n + nz + 1)
    cost[-1] = 1.0
    t0 = time.perf_counter()
    res = scipy.optimize.linprog(cost, A_ub=sp.csr_matrix(a_ub), b_ub=b_ub, bounds=bounds, method="highs-ipm")
    seconds = time.perf_counter() - t0
    if res.status != 0:
        raise InputError(f"{_WHO}: the linear programme did not solve ({res.message})")
    u, x0 = res.x[:n], np.zeros(nx)
    x0[:nz] = res.x[n:n + nz]
    y = forced + free @ x0
    y[:, 0] += ga @ u
    y[:, 1] += gs @ u
    return float(res.x[-1]), (u, y, x0), seconds, n + nz + 1


def plant_peak_bound(plant, floor_acc_mps2, fs_hz: float, stroke_limit_m: float, force_limit_n: float, *,
                     weighting: str | None = None, window=None) -> PeakBound:
    """The least peak seat-frame acceleration a force ``|F| <= F_max`` reaches on a linear plant (bound (b)).

    Parameters
    ----------
    plant : control.StateSpace
        The ideal truth's plant, as the study's simulator takes it (inputs ``floor_acc``, ``force``;
        outputs with ``seat_acc`` and ``stroke``): :meth:`workbench.study.setup.StudySetup.plant`.
        It must have no actuator delay (the ideal actuator).
    floor_acc_mps2 : array_like, shape (K,)
        Floor acceleration on the controller grid, m/s^2.
    fs_hz : float
        The controller rate, Hz (the force is held over ``1 / fs_hz``).
    stroke_limit_m, force_limit_n : float
        ``|stroke_k| <= stroke_limit_m`` at every sample, ``|F_k| <= force_limit_n``.
    weighting : str, optional
        As for :func:`kinematic_peak_bound`.
    window : (int, int), optional
        Samples ``[start, stop)``; the plant's state at ``start`` is free (at rest at sample 0
        when ``start == 0``), its stroke within the limit; unweighted only when ``start > 0``.

    Returns
    -------
    PeakBound

    Raises
    ------
    InputError
        A plant without ``seat_acc`` or ``stroke``, a weighting on a window after sample 0, bad
        numbers, an LP that fails.
    """
    w = np.asarray(floor_acc_mps2, dtype=float).ravel()
    fs, L, fmax = float(fs_hz), float(stroke_limit_m), float(force_limit_n)
    _check(fs, L, w.size)
    if not (math.isfinite(fmax) and fmax > 0):
        raise InputError(f"{_WHO}: the force limit must be positive and finite, got {force_limit_n!r} N")
    start, stop = _window(w.size, window)
    _unweighted_window(weighting, start, window)
    p, held = _plant_of(plant, fs)
    labels = list(p.output_labels)
    for name in ("seat_acc", "stroke"):
        if name not in labels:
            raise InputError(f"{_WHO}: the plant has no output '{name}' (outputs: {', '.join(labels)})")
    rs, rst = labels.index("seat_acc"), labels.index("stroke")
    c = np.asarray(p.c, dtype=float)
    dfl, dfo = np.asarray(p.d_floor, dtype=float), np.asarray(p.d_force, dtype=float)
    ws = w[start:stop]
    n = ws.size
    scale = fmax                                   # the LP's input is F / F_max, in [-1, 1]
    phi = held.phi
    b0 = (held.force_late * scale)[:, None]
    known = held.floor_now[None, :] * ws[:-1, None] + held.floor_next[None, :] * ws[1:, None]
    C = c[[rs, rst]]
    D = (dfo[[rs, rst]] * scale)[:, None]
    e = dfl[[rs, rst]][None, :] * ws[:, None]
    t, (u, y, x0), secs, nvar = _solve_condensed(n, phi, b0, known, C, D, e, L, start > 0,
                                                  None if weighting is None else (lambda m: _weight(weighting, fs, m)))
    acc = y[:, 0]
    return PeakBound(peak_mps2=t, acc_mps2=acc, stroke_m=y[:, 1], force_n=u * scale, weighting=weighting,
                     weighted_fft_peak_mps2=None if start else _fft_peak(acc, fs, weighting), start=start,
                     stop=stop, variables=nvar, seconds=secs)


def replay_force(plant, floor_acc_mps2, fs_hz: float, force_n):
    """Run a force sequence through the study's simulator (:class:`workbench.simulation.simulator.Simulator`).

    The independent check of :func:`plant_peak_bound`: the simulator's own recurrence and output map.

    Parameters
    ----------
    plant : control.StateSpace
    floor_acc_mps2 : array_like, shape (K,)
        On the controller grid, m/s^2.
    fs_hz : float
    force_n : array_like, shape (K,)
        One command per sample, N.

    Returns
    -------
    SimulationResult
    """
    from workbench.rig.clairvoyant_active import ReplayForce
    from workbench.simulation.settings import SimulationSettings
    from workbench.simulation.simulator import Simulator

    w = np.asarray(floor_acc_mps2, dtype=float).ravel()
    t = np.arange(w.size) / float(fs_hz)
    sim = Simulator(plant, ReplayForce(force_n, 1.0 / fs_hz),
                    SimulationSettings(controller_rate_hz=float(fs_hz), path="per_sample"))
    return sim.run(t, w)
