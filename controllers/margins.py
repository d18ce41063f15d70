"""Stability margins of a linear law on the sampled plant, the loop broken at the force command.

The loop gain is ``L(z) = -K(z) P(z)``: ``P`` the plant sampled with a
zero-order hold from the force command to the measurements as the controller
reads them (just before the force update, so a sensor with force feedthrough
sees ``D u[k-1]``: ``P = C (zI - Ad)^-1 Bd + D z^-1``), ``K`` the controller's
law (measurements to command).  ``-`` because python-control's margins assume
negative feedback.  The delay margin is the phase margin over its crossover
frequency: the extra pure delay at the actuator the loop tolerates.
"""

from __future__ import annotations

import math

import control
import numpy as np

from workbench.errors import InputError

__all__ = [
    "loop_gain",
    "loop_margins",
    "margin_summary",
]


def loop_gain(plant, law, measurement_names, rate_hz: float) -> control.StateSpace:
    """Discrete loop gain ``-K(z) P(z)`` of a linear law on a continuous plant.

    Parameters
    ----------
    plant : control.StateSpace
        Continuous plant with inputs ``floor_acc`` and ``force``.
    law : workbench.simulation.interface.LinearLaw
    measurement_names : sequence of str
        What the law reads; ``floor_acc`` does not depend on the force (a zero row).
    rate_hz : float

    Returns
    -------
    control.StateSpace
        SISO, discrete (dt = 1 / rate_hz).
    """
    dt = 1.0 / float(rate_hz)
    a, b, c, d = (np.asarray(getattr(plant, k), float) for k in "ABCD")
    iu = list(plant.input_labels).index("force")
    outs = list(plant.output_labels)
    rows, feed = [], []
    for name in measurement_names:
        if name == "floor_acc":
            rows.append(np.zeros(a.shape[0]))
            feed.append(0.0)
        elif name in outs:
            rows.append(c[outs.index(name)])
            feed.append(d[outs.index(name), iu])
        else:
            raise InputError(f"loop gain: measurement '{name}' is not a plant output")
    pc = control.ss(a, b[:, [iu]], np.vstack(rows), np.zeros((len(rows), 1)))
    pd = control.c2d(pc, dt, method="zoh")
    if np.any(feed):
        # Feedthrough read one period late: D z^-1 as a one-state delay.
        delay = control.ss(np.zeros((1, 1)), np.ones((1, 1)), np.array(feed)[:, None], np.zeros((len(feed), 1)), dt)
        pd = control.parallel(pd, delay)
    k = control.ss(law.a, law.b, law.c, law.d, dt) if law.n_states else control.ss([], [], [], law.d, dt)
    return -control.series(pd, k)


def loop_margins(plant, law, measurement_names, rate_hz: float, n_points: int = 5000) -> dict:
    """Gain, phase and delay margins of :func:`loop_gain` (the closed loop nominally stable).

    The frequency response is taken on a log grid up to the Nyquist
    frequency (python-control); every gain crossover ``|L| = 1`` is located by
    interpolation.  A pure delay ``tau`` turns the phase at ``w`` by
    ``-w tau``, so the delay margin is the smallest, over the crossovers, of
    the phase still to turn before -180 deg (taken in [0, 360)) over ``w``.

    Returns
    -------
    dict
        ``delay_margin_s``, ``phase_margin_deg`` and ``crossover_hz`` of the
        crossover that sets it, ``gain_margins`` (``1/|L|`` at each phase
        crossover -180 deg: a gain below 1 there means the loop is only
        conditionally stable, a saturating actuator's drop in gain can
        destabilise it), ``crossovers_hz`` (all of them), ``stable`` (the
        closed loop's spectral radius < 1).
    """
    lg = loop_gain(plant, law, measurement_names, rate_hz)
    w = _grid(rate_hz, n_points)
    return _margins_of(lg, w, _response(lg, w))


def _grid(rate_hz: float, n_points: int) -> np.ndarray:
    """The margins' log frequency grid up to the Nyquist frequency, rad/s."""
    return np.geomspace(1e-3 * 2 * math.pi, math.pi * float(rate_hz) * (1 - 1e-6), int(n_points))


#: Largest a-priori error, relative to the peak, for which :func:`_response` keeps the partial-fraction
#: sum: ``eps cond(V) max_z sum_i |r_i| / |z - lam_i|`` over ``max |G|``.  Above it (a nearly defective
#: loop matrix), a dense solve at every point.  The report's loops estimate at most 8e-12.
EIG_ERROR_MAX = 1e-10


def _response(lg, w) -> np.ndarray:
    """``lg`` at ``z = exp(j w dt)``: ``C (z I - A)^-1 B + D`` at every point of ``w``.

    ``A`` balanced (:func:`scipy.linalg.matrix_balance`, a diagonal similarity by powers of 2:
    exact) and diagonalised once, ``A = V diag(lam) V^-1``; the response is then the partial-fraction
    sum ``sum_i r_i / (z - lam_i) + D``, ``r = (C V) * (V^-1 B)``, one matrix product over all points
    (O(n) per point instead of a dense O(n^3) solve).  When that sum's rounding could exceed
    :data:`EIG_ERROR_MAX` of the peak (``V`` ill-conditioned: a nearly defective ``A``) it falls back to
    python-control's per-point solve ``solve(z I - A, B)``, batched in blocks of points.  Either agrees
    with the per-point solve to 1e-9 of the peak (``tests/test_margins_response.py``, the per-point loop
    kept there as the reference).
    """
    from scipy.linalg import matrix_balance

    a, b, c, d = (np.asarray(m, dtype=float) for m in (lg.A, lg.B, lg.C, lg.D))
    if a.shape[0] < 2 or b.shape[1] != 1 or c.shape[0] != 1:
        return np.squeeze(control.frequency_response(lg, w).complex)
    z = np.exp(1j * np.asarray(w, dtype=float) * float(lg.dt))
    ab, (scale, _) = matrix_balance(a, permute=False, separate=True)
    lam, v = np.linalg.eig(ab)
    if np.all(np.isfinite(v)):
        cond = np.linalg.cond(v)
        if np.isfinite(cond):
            residue = ((c[0] * scale) @ v) * np.linalg.solve(v, b[:, 0] / scale)
            pole = 1.0 / (z[None, :] - lam[:, None])
            out = residue @ pole + d[0, 0]
            bound = np.finfo(float).eps * cond * np.max(np.abs(residue) @ np.abs(pole))
            if np.all(np.isfinite(out)) and bound <= EIG_ERROR_MAX * np.max(np.abs(out)):
                return out
    return _response_dense(a, b, c, d, z)


def _response_dense(a, b, c, d, z) -> np.ndarray:
    """``C (z I - A)^-1 B + D`` by a dense solve at each point of ``z``, in blocks of points."""
    eye = np.eye(a.shape[0])
    out = np.empty(z.size, dtype=complex)
    for lo in range(0, z.size, 250):
        zz = z[lo:lo + 250]
        x = np.linalg.solve(zz[:, None, None] * eye - a, np.broadcast_to(b, (zz.size,) + b.shape))
        out[lo:lo + 250] = (c @ x)[:, 0, 0] + d[0, 0]
    return out


def _margins_of(lg, w, resp) -> dict:
    """:func:`loop_margins` from the loop gain and its response on the grid ``w``."""
    closed = control.feedback(lg, 1)
    rho = float(np.max(np.abs(np.linalg.eigvals(np.asarray(closed.A))))) if closed.nstates else 0.0
    mag, ph = np.abs(resp), np.angle(resp)
    out = {"stable": rho < 1.0, "spectral_radius": rho}
    cross = np.nonzero(np.diff(np.sign(mag - 1.0)) != 0)[0]
    best = (math.inf, math.nan, math.nan)
    wc_all = []
    for i in cross:
        # Linear interpolation in log |L| between the two grid points.
        t = -math.log(mag[i]) / (math.log(mag[i + 1]) - math.log(mag[i]))
        wc = w[i] + t * (w[i + 1] - w[i])
        z = resp[i] + t * (resp[i + 1] - resp[i])
        margin = float(np.mod(np.angle(z) + math.pi, 2 * math.pi))
        wc_all.append(wc / (2 * math.pi))
        if margin / wc < best[0]:
            best = (margin / wc, math.degrees(margin), wc / (2 * math.pi))
    pcross = np.nonzero((np.abs(np.diff(np.unwrap(ph))) < math.pi) & (np.diff(np.sign(np.sin(ph))) != 0)
                        & (np.cos(ph[:-1]) < 0))[0]
    out.update(delay_margin_s=best[0], phase_margin_deg=best[1], crossover_hz=best[2],
               crossovers_hz=wc_all, gain_margins=[float(1.0 / mag[i]) for i in pcross])
    return out


def margin_summary(plant, law, measurement_names, rate_hz: float, n_points: int = 3000) -> dict:
    """The report's margins of a linear law at the actuator input: gain, phase, delay margin and |S| peak.

    Registered as the ``margins`` analysis (entry point group
    ``seat_workbench.analyses``), so the study report reaches it without
    importing the controllers.

    Parameters
    ----------
    plant : control.StateSpace
        Continuous plant with inputs ``floor_acc`` and ``force``.
    law : workbench.simulation.interface.LinearLaw
    measurement_names : sequence of str
    rate_hz : float
        The law's own rate.
    n_points : int
        Frequency points up to the Nyquist frequency.

    Returns
    -------
    dict
        ``gain_margin_db``: 20 log10 of the smallest factor > 1 by which the
        loop gain may grow before the loop is unstable (the smallest
        ``gain_margins`` above 1), ``None`` when the phase never crosses
        -180 deg above gain 1; ``phase_margin_deg``, ``delay_margin_s`` and
        ``crossover_hz`` (:func:`loop_margins`; ``None`` without a gain
        crossover); ``sensitivity_peak``: ``max |1 / (1 + L)|`` over the grid
        (the loop broken at the force command, L as :func:`loop_gain`);
        ``stable`` and ``spectral_radius`` of the closed loop.  On an
        unstable loop the margins are ``None`` (not defined).
    """
    lg = loop_gain(plant, law, measurement_names, rate_hz)
    w = _grid(rate_hz, n_points)
    resp = _response(lg, w)  # once, for the margins and the sensitivity peak
    m = _margins_of(lg, w, resp)
    s_peak = float(np.max(np.abs(1.0 / (1.0 + resp))))
    above = [g for g in m["gain_margins"] if g > 1.0]

    def finite(v):
        return float(v) if v is not None and math.isfinite(v) else None

    out = {"stable": bool(m["stable"]), "spectral_radius": float(m["spectral_radius"]),
           "gain_margin_db": 20.0 * math.log10(min(above)) if above else None,
           "phase_margin_deg": finite(m["phase_margin_deg"]), "delay_margin_s": finite(m["delay_margin_s"]),
           "crossover_hz": finite(m["crossover_hz"]), "sensitivity_peak": s_peak}
    if not out["stable"]:
        out.update(gain_margin_db=None, phase_margin_deg=None, delay_margin_s=None)
    return out
