"""Passive-seat design: the spring and damper that minimise the weighted seat vibration.

Problem (the passive baseline every active controller is compared with)::

    minimise   aw(ks, cs)          = sqrt( ∫ |W(f) H_seat(f)|² G(f) df )
    subject to stroke_rms(ks, cs)  = sqrt( ∫ |H_stroke(f)|² G(f) df ) <= budget
               ks, cs within bounds

``G`` is the floor acceleration PSD ((m/s²)²/Hz, one-sided), ``W`` the ISO
2631-1 weighting (Wk for the vertical seat surface), ``H_seat`` the floor ->
seat-acceleration transmissibility and ``H_stroke`` the floor acceleration ->
stroke response of the coupled plant, and ``budget`` defaults to one third of
the stroke limit (a Gaussian stroke then stays within the end stops 99.7 % of
the time).  The seat frame mass stays fixed.

Exact and fast: the human enters the frame's equation only through its
driving-point apparent mass APM(f) (closed form, :func:`workbench.human.vertical.vertical_response`),
so the coupled transmissibility is, exactly,
``T = (ks + jw cs) / (ks + jw cs - w² (ms + M_load(w)))`` with
``M_load = APM`` (or, with a cushion, the cushion-pan-human apparent mass).
That is a few complex operations per frequency and design point, evaluated for
the whole (ks, cs) grid at once; the integrals are trapezoidal sums on the
given frequency grid.  The grid's best feasible point is refined with
``scipy.optimize.minimize`` (SLSQP, bounded, with the stroke constraint).
The tests check the optimum against an independent full-matrix solve and
python-control.

Run ``python3 -m workbench.seat.passive_design --em EM6 --human paper`` for a report.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize

from workbench.seat.coupling import resolve_human
from workbench.errors import InputError
from workbench.iso.excitation import iso7096_psd
from workbench.human.vertical import vertical_response
from workbench.iso.weighting import weighting_magnitude
from workbench.seat.suspension import CushionParameters, VerticalSeatParameters
from workbench.validation import check_frequency_vector

__all__ = [
    "DEFAULT_FREQUENCY_HZ",
    "PassiveDesignResult",
    "em_floor_psd",
    "load_apparent_mass",
    "passive_transmissibility",
    "passive_metrics",
    "design_passive_seat",
    "design_passive_seat_for_class",
]

#: Default integration grid for the ISO 7096 convenience: 0.1-100 Hz, 4000 log-spaced
#: points (the trapezoidal sum then agrees with a 4x finer grid to ~1e-6).
DEFAULT_FREQUENCY_HZ = np.geomspace(0.1, 100.0, 4000)

#: Default design box as natural frequency (Hz) with the occupant and damping ratio.
#: The lower end is the softest commercial-vehicle suspension seat of the issue's
#: 1.2-2 Hz range: a linear seat is always better softer (the stroke budget is met
#: with damping), so without this technology limit (static deflection g/w^2 = 0.17 m
#: at 1.2 Hz, end-stop impacts the linear model does not represent) the optimum
#: would run off to zero stiffness.  Expect the optimum on ``ks_min``.
DEFAULT_NATURAL_FREQUENCY_BOUNDS_HZ = (1.2, 4.0)
DEFAULT_DAMPING_RATIO_BOUNDS = (0.05, 1.5)


@dataclass(frozen=True)
class PassiveDesignResult:
    """The optimal passive seat and its performance on the design input."""

    ks: float
    """Optimal suspension stiffness, N/m."""
    cs: float
    """Optimal suspension damping, N*s/m."""
    aw_mps2: float
    """Frequency-weighted r.m.s. seat acceleration at the optimum, m/s²."""
    stroke_rms_m: float
    """r.m.s. stroke at the optimum, m."""
    stroke_budget_m: float
    """The r.m.s. stroke allowed, m."""
    aw_floor_mps2: float
    """Frequency-weighted r.m.s. floor acceleration, m/s²."""
    seat_ratio: float
    """SEAT-like ratio aw_seat / aw_floor (ISO 10326-1 SEAT, from PSDs)."""
    constraint_active: bool
    """Whether the stroke constraint binds (stroke_rms within 1e-4 of the budget)."""
    natural_frequency_hz: float
    """sqrt(ks / (ms + occupant mass)) / 2 pi at the optimum, Hz."""
    damping_ratio: float
    """cs / (2 sqrt(ks (ms + occupant mass))) at the optimum."""
    at_bounds: tuple[str, ...]
    """Bounds the optimum lies on: ``"ks_min"``, ``"ks_max"`` and ``"zeta_min"``,
    ``"zeta_max"`` (box in damping ratio, the default) or ``"cs_min"``, ``"cs_max"``
    (box in cs, when ``cs_bounds`` was given)."""
    ks_bounds: tuple[float, float]
    """Search range of ks, N/m."""
    cs_bounds: tuple[float, float]
    """Smallest and largest cs in the search box, N*s/m (with a damping-ratio box
    the cs range depends on ks, so not every pair in this range was searched)."""
    weighting: str
    """Frequency weighting used (``"Wk"``)."""
    output: str
    """Acceleration minimised: ``"seat_acc"`` (frame) or ``"pan_acc"``."""
    seat: VerticalSeatParameters
    """The designed seat (the base seat with the optimal ks, cs)."""
    grid_best: tuple[float, float, float]
    """(ks, cs, aw) of the best feasible grid point before refinement."""
    optimizer_message: str = ""
    """What scipy.optimize reported."""
    damping_ratio_bounds: tuple[float, float] | None = None
    """Search range of the damping ratio with the occupant; ``None`` when the box was given in cs."""
    grid: dict = field(default_factory=dict, repr=False)
    """The grid evaluation: ``ks`` (1-D); ``cs``, ``damping_ratio``, ``aw``, ``stroke_rms``
    (2-D, one row per ks, one column per point of the second coordinate)."""


def em_floor_psd(em_class: str, frequency_hz) -> np.ndarray:
    """Floor acceleration PSD of an ISO 7096 input spectral class, (m/s²)²/Hz.

    A thin alias of :func:`workbench.iso.excitation.iso7096_psd`, which holds the
    sourced class table.

    Parameters
    ----------
    em_class : str
        ``"EM1"`` ... ``"EM9"``.
    frequency_hz : array_like

    Returns
    -------
    ndarray
    """
    return np.asarray(iso7096_psd(em_class, frequency_hz), dtype=float)


def _check_grid(frequency_hz, psd) -> tuple[np.ndarray, np.ndarray]:
    f = check_frequency_vector(frequency_hz, "passive design")
    g = np.asarray(psd, dtype=float)
    if f.size < 2 or np.any(np.diff(f) <= 0):  # an integration grid, beyond the shared check
        raise InputError("passive design: frequency_hz must be an increasing grid of at least 2 frequencies")
    if g.shape != f.shape:
        raise InputError(f"psd_m2ps4_per_hz: shape {g.shape} does not match frequency_hz {f.shape}")
    if np.any(~np.isfinite(g)) or np.any(g < 0):
        raise InputError("psd_m2ps4_per_hz: must be finite and non-negative")
    if not np.any(g > 0):
        raise InputError("psd_m2ps4_per_hz: is zero everywhere")
    return f, g


def _trapezoid_weights(f: np.ndarray) -> np.ndarray:
    """q with sum(q * g) = trapezoid(g, f)."""
    d = np.diff(f)
    q = np.zeros_like(f)
    q[:-1] += d / 2
    q[1:] += d / 2
    return q


def load_apparent_mass(human, frequency_hz, cushion: CushionParameters | None = None):
    """What the seat frame carries: the load's apparent mass and the pan-to-frame motion ratio.

    Parameters
    ----------
    human : VerticalParameters, spec or None
    frequency_hz : (n,) array_like
    cushion : CushionParameters, optional

    Returns
    -------
    m_load : ndarray complex (n,)
        Force on the frame / frame acceleration, kg (the human's APM without a cushion).
    pan_ratio : ndarray complex (n,)
        Pan motion / frame motion (ones without a cushion).
    """
    params = resolve_human(human, "vertical")
    f = np.asarray(frequency_hz, dtype=float)
    apm = vertical_response(params, f).apm
    if cushion is None:
        return apm, np.ones_like(apm)
    w2 = (2.0 * np.pi * f) ** 2
    sc = cushion.kc + 2j * np.pi * f * cushion.cc
    tp = sc / (sc - w2 * (cushion.mp + apm))
    return sc * (1.0 - tp) / (-w2), tp


def passive_transmissibility(ks, cs, frequency_hz, *, ms: float, m_load) -> np.ndarray:
    """Floor -> frame acceleration transmissibility, batched over design points.

    Parameters
    ----------
    ks, cs : array_like
        Broadcastable stiffness (N/m) and damping (N*s/m) arrays.
    frequency_hz : (n,) array_like
    ms : float
        Frame mass, kg.
    m_load : (n,) complex array
        From :func:`load_apparent_mass`.

    Returns
    -------
    ndarray complex, shape ``broadcast(ks, cs).shape + (n,)``
    """
    w = 2.0 * np.pi * np.asarray(frequency_hz, dtype=float)
    ks, cs = np.broadcast_arrays(np.asarray(ks, dtype=float), np.asarray(cs, dtype=float))
    sf = ks[..., None] + 1j * w * cs[..., None]
    return sf / (sf - w**2 * (ms + m_load))


def passive_metrics(ks, cs, frequency_hz, psd_m2ps4_per_hz, *, human=None, seat=None, cushion=None,
                    weighting: str = "Wk", output: str = "seat_acc", _cache=None):
    """Weighted r.m.s. seat acceleration and r.m.s. stroke of passive seats on a floor PSD.

    Parameters
    ----------
    ks, cs : array_like
        Broadcastable design points, N/m and N*s/m.
    frequency_hz, psd_m2ps4_per_hz : (n,) array_like
        Floor acceleration PSD (one-sided), (m/s²)²/Hz, on an increasing grid.
    human : VerticalParameters, spec or None
        ``None`` is the project's fitted set.
    seat : VerticalSeatParameters, optional
        Supplies the frame mass ``ms``.
    cushion : CushionParameters, optional
    weighting : str
        ISO 2631-1 weighting name (:mod:`workbench.iso.weighting`).
    output : {'seat_acc', 'pan_acc'}
        Frame or seat-surface acceleration.

    Returns
    -------
    aw_mps2, stroke_rms_m : ndarray
        Shape ``broadcast(ks, cs).shape``.
    """
    f, g = _check_grid(frequency_hz, psd_m2ps4_per_hz)
    seat = VerticalSeatParameters() if seat is None else seat
    if output not in ("seat_acc", "pan_acc"):
        raise InputError(f"passive design: output must be 'seat_acc' or 'pan_acc', got {output!r}")
    if _cache is None:
        m_load, pan = load_apparent_mass(human, f, cushion)
        q = _trapezoid_weights(f) * g
        _cache = (m_load, pan, q * weighting_magnitude(weighting, f) ** 2, q / (2 * np.pi * f) ** 4)
    m_load, pan, q_acc, q_stroke = _cache
    ks, cs = np.broadcast_arrays(np.asarray(ks, dtype=float), np.asarray(cs, dtype=float))
    shape = ks.shape
    ks, cs = ks.reshape(-1), cs.reshape(-1)
    aw2 = np.empty(ks.size)
    st2 = np.empty(ks.size)
    # Chunks of ~2e6 complex values keep memory bounded for large grids.
    step = max(1, int(2e6 // f.size))
    for i in range(0, ks.size, step):
        t = passive_transmissibility(ks[i:i + step], cs[i:i + step], f, ms=seat.ms, m_load=m_load)
        a = t * pan if output == "pan_acc" else t
        aw2[i:i + step] = (a.real**2 + a.imag**2) @ q_acc
        d = t - 1.0  # stroke = (T - 1) X_floor and X_floor = -A_floor / w^2
        st2[i:i + step] = (d.real**2 + d.imag**2) @ q_stroke
    return np.sqrt(aw2).reshape(shape), np.sqrt(st2).reshape(shape)


def design_passive_seat(frequency_hz, psd_m2ps4_per_hz, *, human=None, seat=None, cushion=None,
                        stroke_budget_m: float | None = None, weighting: str = "Wk", output: str = "seat_acc",
                        ks_bounds: tuple[float, float] | None = None, cs_bounds: tuple[float, float] | None = None,
                        damping_ratio_bounds: tuple[float, float] | None = None,
                        grid_shape: tuple[int, int] = (41, 41)) -> PassiveDesignResult:
    """Choose ks, cs minimising the weighted seat acceleration under an r.m.s. stroke budget.

    Parameters
    ----------
    frequency_hz, psd_m2ps4_per_hz : (n,) array_like
        Floor acceleration PSD, (m/s²)²/Hz, on an increasing grid (the integration grid).
    human : VerticalParameters, spec or None
        ``None`` is the project's fitted set.
    seat : VerticalSeatParameters, optional
        Base seat: frame mass and stroke limit (its ks, cs are replaced).
    cushion : CushionParameters, optional
    stroke_budget_m : float, optional
        r.m.s. stroke allowed; default ``seat.stroke_limit_m / 3``.
    weighting : str
        Default ``"Wk"``.
    output : {'seat_acc', 'pan_acc'}
    ks_bounds : (float, float), optional
        Stiffness range, N/m.  Default: natural frequency 1.2-4 Hz with the
        occupant (:data:`DEFAULT_NATURAL_FREQUENCY_BOUNDS_HZ`).
    cs_bounds : (float, float), optional
        Damping range, N*s/m: a rectangular box in (ks, cs).  Exclusive with
        ``damping_ratio_bounds``.
    damping_ratio_bounds : (float, float), optional
        Damping-ratio range with the occupant, cs = 2 zeta sqrt(ks m), the
        search box being rectangular in (ks, zeta).  Default (when neither is
        given): :data:`DEFAULT_DAMPING_RATIO_BOUNDS`, 0.05-1.5.
    grid_shape : (int, int)
        Log-spaced grid in (ks, cs) evaluated before refinement.

    Returns
    -------
    PassiveDesignResult

    Raises
    ------
    InputError
        Bad PSD or bounds, or no grid point meets the stroke budget.
    """
    f, g = _check_grid(frequency_hz, psd_m2ps4_per_hz)
    params = resolve_human(human, "vertical")
    seat = VerticalSeatParameters() if seat is None else seat
    budget = seat.stroke_limit_m / 3.0 if stroke_budget_m is None else float(stroke_budget_m)
    if not math.isfinite(budget) or budget <= 0:
        raise InputError(f"passive design: stroke_budget_m must be positive, got {stroke_budget_m!r}")
    mass = seat.ms + params.total_mass_kg + (cushion.mp if cushion is not None else 0.0)
    if ks_bounds is None:
        lo, hi = DEFAULT_NATURAL_FREQUENCY_BOUNDS_HZ
        ks_bounds = (mass * (2 * math.pi * lo) ** 2, mass * (2 * math.pi * hi) ** 2)
    if cs_bounds is not None and damping_ratio_bounds is not None:
        raise InputError("passive design: give cs_bounds or damping_ratio_bounds, not both")
    # The second search coordinate: the damping ratio (default; a box in cs built from
    # the ks extremes would admit zeta = 0.05 sqrt(1.2/4) .. 1.5 sqrt(4/1.2), i.e.
    # 0.015-5 instead of 0.05-1.5), or cs itself when the caller gives cs bounds.
    by_ratio = cs_bounds is None
    y_bounds = (DEFAULT_DAMPING_RATIO_BOUNDS if damping_ratio_bounds is None else damping_ratio_bounds) \
        if by_ratio else cs_bounds
    y_label = "damping_ratio_bounds" if by_ratio else "cs_bounds"
    for label, (a, b) in (("ks_bounds", ks_bounds), (y_label, y_bounds)):
        if not (math.isfinite(a) and math.isfinite(b) and 0 < a < b):
            raise InputError(f"passive design: {label} must be 0 < low < high, got ({a!r}, {b!r})")

    def damping(k, y):
        return 2.0 * y * np.sqrt(k * mass) if by_ratio else y + 0.0 * k
    nk, nc = grid_shape
    m_load, pan = load_apparent_mass(params, f, cushion)
    q = _trapezoid_weights(f) * g
    cache = (m_load, pan, q * weighting_magnitude(weighting, f) ** 2, q / (2 * np.pi * f) ** 4)
    aw_floor = math.sqrt(float(np.sum(cache[2])))

    def metrics(k, c):
        return passive_metrics(k, c, f, g, seat=seat, output=output, _cache=cache)

    ks_grid = np.geomspace(*ks_bounds, nk)
    y_grid = np.geomspace(*y_bounds, nc)
    cs_grid = damping(ks_grid[:, None], y_grid[None, :])
    aw, st = metrics(ks_grid[:, None], cs_grid)
    feasible = st <= budget
    if not feasible.any():
        raise InputError(f"passive design: no seat in the search box meets the stroke budget {budget:g} m "
                         f"(smallest r.m.s. stroke {st.min():g} m); raise the budget or the bounds")
    i, j = np.unravel_index(np.argmin(np.where(feasible, aw, np.inf)), aw.shape)
    best = (float(ks_grid[i]), float(cs_grid[i, j]), float(aw[i, j]))

    # Refine in normalised log coordinates u in [0, 1]^2 (well scaled for SLSQP).
    lk = np.log(ks_bounds)
    ly = np.log(y_bounds)

    def point(u):
        k = math.exp(lk[0] + u[0] * (lk[1] - lk[0]))
        return k, float(damping(k, math.exp(ly[0] + u[1] * (ly[1] - ly[0]))))

    def objective(u):
        return float(metrics(*point(u))[0]) / aw_floor

    def constraint(u):
        return 1.0 - float(metrics(*point(u))[1]) / budget

    u0 = np.array([i / (nk - 1), j / (nc - 1)])
    res = minimize(objective, u0, method="SLSQP", bounds=[(0.0, 1.0), (0.0, 1.0)],
                   constraints=[{"type": "ineq", "fun": constraint}],
                   options={"ftol": 1e-14, "maxiter": 300, "eps": 1e-7})
    k_opt, c_opt = point(np.clip(res.x, 0.0, 1.0))
    aw_opt, st_opt = (float(v) for v in metrics(k_opt, c_opt))
    # Keep the refinement only if it is feasible (to 1e-9) and no worse than the grid.
    if not (st_opt <= budget * (1 + 1e-9) and aw_opt <= best[2]):
        k_opt, c_opt = best[0], best[1]
        aw_opt, st_opt = (float(v) for v in metrics(k_opt, c_opt))
    y_opt = c_opt / (2 * math.sqrt(k_opt * mass)) if by_ratio else c_opt
    y_name = "zeta" if by_ratio else "cs"
    at_bounds = tuple(name for name, hit in (
        ("ks_min", k_opt <= ks_bounds[0] * (1 + 1e-6)), ("ks_max", k_opt >= ks_bounds[1] * (1 - 1e-6)),
        (f"{y_name}_min", y_opt <= y_bounds[0] * (1 + 1e-6)),
        (f"{y_name}_max", y_opt >= y_bounds[1] * (1 - 1e-6))) if hit)
    return PassiveDesignResult(
        ks=k_opt, cs=c_opt, aw_mps2=aw_opt, stroke_rms_m=st_opt, stroke_budget_m=budget,
        aw_floor_mps2=aw_floor, seat_ratio=aw_opt / aw_floor,
        constraint_active=bool(st_opt >= budget * (1 - 1e-4)),
        natural_frequency_hz=math.sqrt(k_opt / mass) / (2 * math.pi),
        damping_ratio=c_opt / (2 * math.sqrt(k_opt * mass)), at_bounds=at_bounds,
        ks_bounds=(float(ks_bounds[0]), float(ks_bounds[1])),
        cs_bounds=(float(cs_grid.min()), float(cs_grid.max())),
        damping_ratio_bounds=(float(y_bounds[0]), float(y_bounds[1])) if by_ratio else None,
        weighting=weighting, output=output, seat=seat.replace(ks=k_opt, cs=c_opt), grid_best=best,
        optimizer_message=str(res.message),
        grid={"ks": ks_grid, "cs": cs_grid, "damping_ratio": cs_grid / (2 * np.sqrt(ks_grid[:, None] * mass)),
              "aw": aw, "stroke_rms": st})


def design_passive_seat_for_class(em_class: str = "EM6", *, frequency_hz=None, **kwargs) -> PassiveDesignResult:
    """:func:`design_passive_seat` on an ISO 7096 input spectral class.

    Parameters
    ----------
    em_class : str
        ``"EM1"`` ... ``"EM9"``.
    frequency_hz : array_like, optional
        Integration grid; default :data:`DEFAULT_FREQUENCY_HZ`.
    **kwargs
        Passed to :func:`design_passive_seat`.
    """
    f = DEFAULT_FREQUENCY_HZ if frequency_hz is None else np.asarray(frequency_hz, dtype=float)
    return design_passive_seat(f, em_floor_psd(em_class, f), **kwargs)
