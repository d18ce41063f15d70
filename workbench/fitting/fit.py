"""Identify model parameters from STHT, DPMI and APM targets (paper section 4).

Method.  Each of the six curves (magnitude and phase of the three functions)
contributes residuals scaled so that their norm is exactly ``1 - GOF`` of Eq. 13
(see :mod:`workbench.fitting.goodness_of_fit`).  The objective is a weighted p-norm over
the curves, ``sum_i w_i (1 - GOF_i)^p``: ``p = 1`` is the (weighted) sum of the
errors, so it maximises the mean GOF; ``p = 2`` is the plain sum of squares; a
high ``p`` approaches the minimax objective, so the fit lifts the worst curve
instead of trading it for the others.  The p-norm is cast as least squares by
scaling curve i's residuals with ``(1 - GOF_i)^((p - 2) / 2)``.

Floors.  ``FitSettings.floor_gof`` holds chosen curves at or above a GOF, and
``floor_reference`` each curve above a reference parameter set's GOF on the
targets being fitted (moved ``floor_gain`` of the way to a perfect fit): a
curve below its floor adds the residual ``sqrt(floor_penalty) * (floor - GOF)``,
a quadratic penalty, so the floors act as constraints (met to about
``1 / floor_penalty``; give a floor that must hold exactly a small margin).

Search.  Parameters are fitted in log space (positive, scale-free) inside the
physiological bounds of :mod:`workbench.fitting.bounds`.  A seeded random screen of
many candidates is evaluated in one batched call; the best few start bounded
trust-region least squares (``scipy.optimize.least_squares``, method 'trf')
with a p = 2 objective (and a softer floor penalty), whose best results are
then refined with the p-norm and the full penalty.
Jacobians are central differences evaluated as one batch.

The vertical masses are held to the paper's 55.2 kg total exactly: m2..m5 are
free and m1 is what the total leaves, kept inside its bounds by a penalty.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Mapping

import numpy as np
from scipy.optimize import least_squares
from tqdm.auto import tqdm

from workbench.errors import InputError
from workbench.human.biodynamics import BiodynamicResponse
from workbench.fitting.bounds import BOUNDS, MASS_BOUNDS_KG, TOTAL_MASS_KG, parameters_on_bounds
from workbench.fitting.goodness_of_fit import CURVES, GoodnessOfFit, goodness_of_fit, model_curves, target_curves
from workbench.human.fore_aft import fore_aft_response
from workbench.human.vertical import vertical_response
from workbench.human.parameters import MASS_SYMBOLS, P_F, P_V, ForeAftParameters, VerticalParameters
from workbench.fitting.targets import BiodynamicTargets

__all__ = [
    "FitSettings",
    "FitProblem",
    "FitResult",
    "fit",
    "vertical_problem",
    "fore_aft_problem",
    "fore_aft_extended_problem",
]


@dataclass(frozen=True)
class FitSettings:
    """Settings of the multi-start fit, validated on construction (InputError)."""

    n_candidates: int = 4000
    """Random parameter sets screened in one batched evaluation."""
    n_starts: int = 16
    """Best screened candidates that start a local least-squares run."""
    n_refine: int = 4
    """Best local results refined with the p-norm objective."""
    norm_order: float = 8.0
    """p >= 1 of the objective sum_i w_i (1 - GOF_i)^p: 1 maximises the mean GOF,
    2 is the plain sum of squares, a high p lifts the worst curve."""
    weights: Mapping[str, float] = field(default_factory=lambda: {c: 1.0 for c in CURVES})
    """Weight of each curve (keys as in ``CURVES``); missing curves weigh 1."""
    reference_gof: Mapping[str, float] | None = None
    """Optional GOF per curve to measure progress against: each curve's error
    ``1 - GOF`` is divided by ``1 - reference``, so the p-norm lifts the curve
    that is furthest behind its reference (e.g. a published model's figures)."""
    floor_gof: Mapping[str, float] | None = None
    """Optional GOF per curve that the fit holds the curve at or above (keys as
    in ``CURVES``; a missing curve has no floor); see the module docstring."""
    floor_reference: object | None = None
    """Optional parameter set of the fitted model (one the problem's response
    accepts, e.g. the paper's Table 3): each curve is held at or above this
    set's GOF on the targets being fitted, raised by ``floor_gain``."""
    floor_gain: float = 0.0
    """Fraction of the reference's error ``1 - GOF`` the fit must remove on every
    curve: the reference floor is ``GOF_ref + floor_gain (1 - GOF_ref)``."""
    floor_penalty: float = 1.0e4
    """Weight of the floors' quadratic penalty: a floor is met to about its inverse."""
    seed: int = 2013
    """Seed of the random screen: the same seed gives the same fit."""
    max_nfev: int = 300
    """Iteration limit of each local least-squares run."""
    progress: bool = True
    """Show a progress bar over the local runs (on stderr, only on a terminal)."""

    def __post_init__(self):
        for name in ("n_candidates", "n_starts", "n_refine", "max_nfev"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise InputError(f"FitSettings: '{name}' must be a positive integer, got {value!r}")
        if self.n_starts > self.n_candidates or self.n_refine > self.n_starts:
            raise InputError(f"FitSettings: need n_refine <= n_starts <= n_candidates, got {self.n_refine}, "
                             f"{self.n_starts}, {self.n_candidates}")
        if not _number_at_least(self.norm_order, 1.0):
            raise InputError(f"FitSettings: 'norm_order' must be a finite number >= 1, got {self.norm_order!r}")
        if not _number_at_least(self.floor_gain, 0.0) or self.floor_gain >= 1.0:
            raise InputError(f"FitSettings: 'floor_gain' must be in [0, 1), got {self.floor_gain!r}")
        if not _number_at_least(self.floor_penalty, 0.0) or self.floor_penalty == 0.0:
            raise InputError(f"FitSettings: 'floor_penalty' must be finite and positive, got {self.floor_penalty!r}")
        w = _per_curve(self.weights, "weights", 1.0)
        if np.any(~np.isfinite(w)) or np.any(w < 0) or not np.any(w > 0):
            raise InputError("FitSettings: curve weights must be finite, non-negative and not all zero")
        for name in ("reference_gof", "floor_gof"):
            values = _per_curve(getattr(self, name), name, 0.0)
            if np.any(~np.isfinite(values)) or np.any(values >= 1.0):
                raise InputError(f"FitSettings: '{name}' values (GOFs) must be finite and below 1")

    def weight_vector(self) -> np.ndarray:
        """Weights in ``CURVES`` order (missing curves weigh 1)."""
        return _per_curve(self.weights, "weights", 1.0)

    def error_scale(self) -> np.ndarray:
        """``1 - reference_gof`` per curve (ones without a reference)."""
        return 1.0 - _per_curve(self.reference_gof, "reference_gof", 0.0)

    def floor_vector(self, problem: "FitProblem | None" = None) -> np.ndarray:
        """Each curve's floor in ``CURVES`` order; ``-inf`` where a curve has none.

        Parameters
        ----------
        problem : FitProblem, optional
            Needed for the floors of ``floor_reference``, which are its GOFs on
            the problem's targets; without it only ``floor_gof`` counts.
        """
        floor = _per_curve(self.floor_gof, "floor_gof", -np.inf)
        if self.floor_reference is not None and problem is not None:
            ref = goodness_of_fit(problem.response(self.floor_reference), problem.targets).as_array()
            floor = np.maximum(floor, ref + self.floor_gain * (1.0 - ref))
        return floor


def _number_at_least(value, lowest: float) -> bool:
    return (isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)
            and bool(np.isfinite(value)) and value >= lowest)


def _per_curve(values: Mapping[str, float] | None, name: str, missing: float) -> np.ndarray:
    """A per-curve mapping as an array in ``CURVES`` order, unknown keys refused."""
    values = values or {}
    unknown = set(values) - set(CURVES)
    if unknown:
        what = {"weights": "curve weight", "reference_gof": "reference curve", "floor_gof": "floor curve"}[name]
        raise InputError(f"FitSettings: unknown {what} '{sorted(unknown)[0]}' (curves: {', '.join(CURVES)})")
    try:
        return np.array([float(values.get(c, missing)) for c in CURVES])
    except (TypeError, ValueError):
        raise InputError(f"FitSettings: '{name}' values must be numbers") from None


@dataclass(frozen=True)
class FitProblem:
    """What to fit: free parameters, their bounds, and the batched model."""

    axis: str
    """Name of the model (``vertical``, ``fore-aft``, ...)."""
    free: tuple[str, ...]
    """Names of the fitted parameters."""
    lower: np.ndarray
    """Lower bounds of the free parameters, SI."""
    upper: np.ndarray
    """Upper bounds of the free parameters, SI."""
    expand: Callable[[np.ndarray], np.ndarray]
    """Free values (..., n_free) -> the model's full parameter array."""
    response: Callable[[np.ndarray], BiodynamicResponse]
    """Full parameter array (..., n_full) at the targets' frequencies -> response."""
    penalty: Callable[[np.ndarray], np.ndarray]
    """Free values (..., n_free) -> penalty residuals (..., k); zero when feasible."""
    build: Callable[[np.ndarray], object]
    """Free values (n_free,) -> the validated parameter object."""
    targets: BiodynamicTargets
    """The data fitted to."""


@dataclass(frozen=True)
class FitResult:
    """Outcome of :func:`fit`."""

    axis: str
    """Model fitted."""
    parameters: object
    """Fitted parameter object (SI)."""
    gof: GoodnessOfFit
    """GOF of the six curves."""
    objective: float
    """Final p-norm objective."""
    on_bounds: tuple[str, ...]
    """Parameters within 0.5 % of a bound (m1 included, though it is derived)."""
    floors: dict[str, float]
    """The GOF floors the fit held (curve -> floor; curves without one left out)."""
    seconds: float
    """Wall time of the whole fit, s."""
    settings: FitSettings
    """Settings used."""


def _curve_data(targets: BiodynamicTargets):
    ym = target_curves(targets)
    scale = np.mean(np.abs(ym), axis=1) * np.sqrt(ym.shape[1] - 2)
    return ym, scale


class _Objective:
    """Batched residuals of a problem in log space."""

    def __init__(self, problem: FitProblem, weights: np.ndarray, error_scale: np.ndarray,
                 floor: np.ndarray | None = None, floor_penalty: float = 1.0e4):
        self.problem = problem
        self.ym, self.scale = _curve_data(problem.targets)
        self.sqrt_w = np.sqrt(weights)
        self.error_scale = error_scale
        # Largest error 1 - GOF each curve may have (inf: no floor).
        self.max_error = None if floor is None or not np.any(np.isfinite(floor)) else 1.0 - floor
        self.sqrt_penalty = np.sqrt(floor_penalty)

    def curve_errors(self, log_x: np.ndarray):
        """Scaled residuals (..., 6, N) and 1 - GOF per curve (..., 6)."""
        values = np.exp(log_x)
        full = self.problem.expand(values)
        with np.errstate(all="ignore"):
            yc = model_curves(self.problem.response(full), self.problem.targets)
        r = (self.ym - yc) / self.scale[:, None]
        r = np.where(np.isfinite(r), r, 1e3)
        return r, np.sqrt(np.sum(r**2, axis=-1))

    def residuals(self, log_x: np.ndarray, p: float) -> np.ndarray:
        r, e = self.curve_errors(log_x)
        parts = [self.problem.penalty(np.exp(log_x))]
        if self.max_error is not None:
            parts.append(self.sqrt_penalty * np.maximum(e - self.max_error, 0.0))
        r = r / self.error_scale[:, None]
        e = e / self.error_scale
        # p < 2 divides by a power of e: keep it away from an exact zero.
        factor = self.sqrt_w * np.maximum(e, 1e-12) ** ((p - 2.0) / 2.0)
        res = (r * factor[..., None]).reshape(r.shape[:-2] + (-1,))
        return np.concatenate([res, *parts], axis=-1)

    def cost(self, log_x: np.ndarray, p: float) -> np.ndarray:
        return np.sum(self.residuals(log_x, p) ** 2, axis=-1)

    def jacobian(self, log_x: np.ndarray, p: float, step: float = 1e-6) -> np.ndarray:
        n = log_x.size
        pert = step * np.eye(n)
        both = np.concatenate([log_x + pert, log_x - pert])
        r = self.residuals(both, p)
        return ((r[:n] - r[n:]) / (2 * step)).T


#: Share of ``floor_penalty`` used while the p = 2 runs look for basins: a stiff
#: penalty there only slows them (its kink makes trust-region steps zigzag; runs
#: hit ``max_nfev``), and the refinement applies the full one.
_BASIN_PENALTY_SHARE = 1.0e-2


def _objective(problem: FitProblem, settings: FitSettings, penalty_share: float = 1.0) -> _Objective:
    return _Objective(problem, settings.weight_vector(), settings.error_scale(), settings.floor_vector(problem),
                      penalty_share * settings.floor_penalty)


def _local(obj: _Objective, x0, lo, hi, p, max_nfev):
    sol = least_squares(
        lambda x: obj.residuals(x, p), x0, jac=lambda x: obj.jacobian(x, p),
        bounds=(lo, hi), method="trf", x_scale=1.0, max_nfev=max_nfev, xtol=1e-10, ftol=1e-10, gtol=1e-10,
    )
    return sol.x, float(obj.cost(sol.x, p))


def fit(problem: FitProblem, settings: FitSettings = FitSettings()) -> FitResult:
    """Multi-start bounded least-squares fit of ``problem``; see the module docstring.

    Parameters
    ----------
    problem : FitProblem
        From :func:`vertical_problem`, :func:`fore_aft_problem` or an extended model.
    settings : FitSettings

    Returns
    -------
    FitResult
    """
    t0 = time.perf_counter()
    obj = _objective(problem, settings)
    basin = _objective(problem, settings, _BASIN_PENALTY_SHARE)
    lo, hi = np.log(problem.lower), np.log(problem.upper)
    rng = np.random.default_rng(settings.seed)
    candidates = lo + (hi - lo) * rng.random((settings.n_candidates, lo.size))
    screen = basin.cost(candidates, 2.0)
    starts = candidates[np.argsort(screen)[: settings.n_starts]]
    local = []
    for x0 in tqdm(starts, desc=f"fit {problem.axis}", unit="start", disable=None if settings.progress else True,
                   leave=False):
        local.append(_local(basin, x0, lo, hi, 2.0, settings.max_nfev))
    local.sort(key=lambda item: item[1])
    p = float(settings.norm_order)
    refined = [_local(obj, x, lo, hi, p, settings.max_nfev) for x, _ in local[: settings.n_refine]]
    best_x, best_cost = min(refined, key=lambda item: item[1])
    values = np.exp(best_x)
    _, errors = obj.curve_errors(best_x)
    gof = GoodnessOfFit(**{c: float(1.0 - errors[i]) for i, c in enumerate(CURVES)})
    parameters = problem.build(values)
    return FitResult(
        axis=problem.axis,
        parameters=parameters,
        gof=gof,
        objective=best_cost,
        on_bounds=parameters_on_bounds(parameters),
        floors={c: float(v) for c, v in zip(CURVES, settings.floor_vector(problem)) if np.isfinite(v)},
        seconds=time.perf_counter() - t0,
        settings=settings,
    )


def _bounds(names) -> tuple[np.ndarray, np.ndarray]:
    return np.array([BOUNDS[n][0] for n in names]), np.array([BOUNDS[n][1] for n in names])


def vertical_problem(targets: BiodynamicTargets, total_mass_kg: float = TOTAL_MASS_KG) -> FitProblem:
    """The vertical p_v fit with the masses summing to ``total_mass_kg`` exactly."""
    free = tuple(s for s in P_V if s != "m1")
    lower, upper = _bounds(free)
    i_m1 = P_V.index("m1")
    others = [free.index(m) for m in MASS_SYMBOLS if m != "m1"]
    m1_lo, m1_hi = MASS_BOUNDS_KG["m1"]

    def m1_of(values):
        return total_mass_kg - values[..., others].sum(axis=-1)

    def expand(values):
        m1 = np.maximum(m1_of(values), 0.5 * m1_lo)  # evaluated inside, penalised outside
        return np.insert(values, i_m1, m1, axis=-1)

    def penalty(values):
        m1 = m1_of(values)
        return (10.0 * (np.maximum(m1_lo - m1, 0.0) + np.maximum(m1 - m1_hi, 0.0)) / m1_lo)[..., None]

    def build(values):
        return VerticalParameters.from_vector(expand(values))

    f = targets.frequency_hz
    return FitProblem("vertical", free, lower, upper, expand, lambda full: vertical_response(full, f),
                      penalty, build, targets)


def fore_aft_problem(targets: BiodynamicTargets, masses_kg, *, gravity: str = "inverted") -> FitProblem:
    """The fore-and-aft p_f fit with the masses ``m1..m5`` held at ``masses_kg``."""
    masses = np.asarray(masses_kg, dtype=float)
    lower, upper = _bounds(P_F)

    def expand(values):
        return np.concatenate([values, np.broadcast_to(masses, values.shape[:-1] + (5,))], axis=-1)

    def build(values):
        return ForeAftParameters.from_vector(values, masses)

    f = targets.frequency_hz
    return FitProblem("fore-aft", P_F, lower, upper, expand,
                      lambda full: fore_aft_response(full, f, gravity=gravity),
                      lambda values: np.zeros(values.shape[:-1] + (0,)), build, targets)


def fore_aft_extended_problem(targets: BiodynamicTargets, masses_kg) -> FitProblem:
    """The extended fore-and-aft model's fit with the masses held at ``masses_kg``."""
    from workbench.human.fore_aft_extended import P_FX, ExtendedForeAftParameters, extended_response

    masses = np.asarray(masses_kg, dtype=float)
    lower, upper = _bounds(P_FX)

    def expand(values):
        return np.concatenate([values, np.broadcast_to(masses, values.shape[:-1] + (5,))], axis=-1)

    f = targets.frequency_hz
    return FitProblem("fore-aft-extended", P_FX, lower, upper, expand, lambda full: extended_response(full, f),
                      lambda values: np.zeros(values.shape[:-1] + (0,)),
                      lambda values: ExtendedForeAftParameters.from_vector(values, masses), targets)
