"""Candidate effects the diagnosis fits, each with a low-order parametrisation.

Every candidate adds one effect to the nominal model and has a ``fit`` on
some runs and a ``predict`` on any run.  The fits are cheap by construction:

* linear candidates (``actuator-lag``, ``occupant-mass``,
  ``occupant-softening``, ``backrest-contact``) change the model's frequency
  response ``H``; the objective is the coherent gap of :mod:`workbench.rig.gap`
  written with ``H`` (``s_ru = s_r0u - (H - H_0) S_xu``), so an evaluation is
  one batched complex solve, no time simulation; ``scipy.optimize`` does the
  search (bounded scalar search, Nelder-Mead over two parameters);
* nonlinear candidates (``suspension-friction``, ``end-stop``,
  ``cushion-hardening``) are an extra force ``theta phi(t)`` whose shape
  ``phi`` is computed from the run's measured stroke (friction, end-stop) or
  the model's interface compression (cushion), so the prediction is linear in
  the amplitude ``theta``: a closed-form least squares per shape value on a
  short grid of the shape parameter (smoothing velocity, travel).

The laws fitted are the first laws of :mod:`workbench.rig.effects` (tanh
friction, linear bump stops, cubic cushion, power-law softening, lag plus
delay).

Known limit: the cushion's regressor uses the model's compression refined
once; when the stiffening is strong enough to change the compression much
(ratio of several at 1 mm) the first-order regressor correlates poorly with
the true extra force and the fit falls short (see docs/rig.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.optimize
import scipy.signal

from workbench.human.parameters import VerticalParameters
from workbench.physics import laws
from workbench.rig.gap import RunSpectra
from workbench.rig.log import RunLog
from workbench.rig.model import OUTPUTS, RunModel

__all__ = [
    "RunData",
    "Candidate",
    "CANDIDATES",
    "prepare_run",
    "LEVEL_INDEPENDENT",
    "STIFFENING_SIGN",
    "HARDENING",
    "SOFTENING",
    "AmplitudeTest",
    "amplitude_consistency",
]


@dataclass
class RunData:
    """A run with what every candidate needs, computed once."""

    log: RunLog
    """The run."""
    y: np.ndarray
    """Measured outputs (N, 3)."""
    spectra: RunSpectra
    """Model-independent spectra."""
    model: RunModel
    """Nominal model."""
    y0: np.ndarray
    """Nominal prediction (N, 3)."""
    s_r0u: np.ndarray
    """Nominal residual-input cross spectra (F, 3, n_u)."""
    level_mps2: float
    """Floor r.m.s., m/s^2."""
    stroke_vel_mps: np.ndarray
    """Stroke velocity from the measured stroke (low-passed, differentiated), m/s."""
    compression_m: np.ndarray
    """Nominal model's seat-buttock compression, m."""
    cache: dict = field(default_factory=dict)
    """Per-candidate precomputations."""

    @property
    def active(self) -> bool:
        """True for a run with a force command."""
        return not self.log.passive


def prepare_run(log: RunLog, segment_s: float = 4.0) -> RunData:
    """The nominal prediction and spectra of a run."""
    fs = log.sample_rate_hz
    w, u = log.floor_acc_mps2, log.force_cmd_n
    y = log.outputs()
    spectra = RunSpectra.of(w[:, None], y, fs, segment_s, model_inputs=np.column_stack([w, u]))
    model = RunModel.from_rig(log.rig)
    signals = OUTPUTS + ("cushion_compression",)
    sig = model.simulate(w, u, fs, signals=signals)
    y0 = sig[:, :len(OUTPUTS)]  # the nominal prediction of log.outputs(), the first signals asked for
    # Stroke velocity: zero-phase low-pass at 40 Hz (above the dynamics, below the noise) then a derivative.
    sos = scipy.signal.butter(4, min(40.0, 0.4 * fs), fs=fs, output="sos")
    vel = np.gradient(scipy.signal.sosfiltfilt(sos, log.stroke_m), 1.0 / fs)
    return RunData(log=log, y=y, spectra=spectra, model=model, y0=y0,
                   s_r0u=spectra.residual_cross(y - y0), level_mps2=float(np.sqrt(np.mean(w ** 2))),
                   stroke_vel_mps=vel, compression_m=sig[:, signals.index("cushion_compression")])


def _objective(run: RunData, s_ru: np.ndarray) -> float:
    return float(np.sum(run.spectra.coherent_from_cross(s_ru) / run.spectra.floor_band))


def _frf(model: RunModel, f_hz: np.ndarray, sample_rate_hz: float) -> np.ndarray:
    """Outputs' response to [floor, command] (F, 3, 2), the command delayed (and by half a sample: the hold)."""
    s = 2j * np.pi * f_hz
    n = model.a.shape[0]
    x = np.linalg.solve(s[:, None, None] * np.eye(n) - model.a, np.broadcast_to(model.b[:, :2], (s.size, n, 2)))
    h = model.c[:3] @ x + model.d[:3, :2]
    h[:, :, 1] *= np.exp(-s * (model.delay_s + 0.5 / sample_rate_hz))[:, None]
    return h


class Candidate:
    """Base class: one effect with a fit and a prediction."""

    name: str = ""
    #: Number of fitted parameters (the ranking's penalty counts them).
    n_params: int = 1

    def fit(self, runs: list[RunData]) -> dict | None:
        """Parameters fitted on ``runs`` (``None``: the runs say nothing about this effect)."""
        raise NotImplementedError

    def predict(self, run: RunData, params: dict | None) -> np.ndarray:
        """Outputs (N, 3) of the nominal model with the effect."""
        raise NotImplementedError

    def informative_run(self, run: RunData) -> bool:
        """True when the run can show this effect (a passive run cannot show the actuator)."""
        return True


class _LinearCandidate(Candidate):
    """A candidate that changes the linear model; fitted on frequency responses."""

    def model(self, run: RunData, theta) -> RunModel:
        raise NotImplementedError

    def params(self, theta) -> dict:
        raise NotImplementedError

    def informative(self, run: RunData) -> bool:
        return True

    def _h0(self, run: RunData) -> np.ndarray:
        if "h0" not in run.cache:
            run.cache["h0"] = _frf(run.model, run.spectra.frequency_hz, run.log.sample_rate_hz)
        return run.cache["h0"]

    def residuals(self, run: RunData, theta) -> tuple[np.ndarray, np.ndarray]:
        """The run's cost as residuals: ``(e, v)``, each (F, 3), with ``cost = sum |e|^2``.

        ``e = s_ru / sqrt(S_uu N_b)`` per bin (one input, the floor), ``v`` the variance of its
        noise part (``E|e|^2`` for a right model: the bin's noise floor over its band's).
        """
        sp = run.spectra
        dh = _frf(self.model(run, theta), sp.frequency_hz, run.log.sample_rate_hz) - self._h0(run)
        s_ru = run.s_r0u - np.einsum("fcj,fji->fci", dh, sp.s_xu)
        band_floor = sp.floor_band.T[sp.band_of_bin]                     # (F, 3)
        e = s_ru[:, :, 0] * np.sqrt(sp.s_uu_inv[:, 0, 0].real)[:, None] / np.sqrt(band_floor)
        return e, sp.noise_bin / band_floor

    def cost(self, runs: list[RunData], theta) -> float:
        total = 0.0
        for run in runs:
            dh = _frf(self.model(run, theta), run.spectra.frequency_hz, run.log.sample_rate_hz) - self._h0(run)
            # The model's response to the recorded inputs, seen through the floor: sum_j dH_j S_{x_j u}.
            s_ru = run.s_r0u - np.einsum("fcj,fji->fci", dh, run.spectra.s_xu)
            total += _objective(run, s_ru)
        return total

    def predict(self, run, params):
        if params is None:
            return run.y0
        m = self.model(run, self.theta_of(params))
        return m.simulate(run.log.floor_acc_mps2, run.log.force_cmd_n, run.log.sample_rate_hz)


class ActuatorLag(_LinearCandidate):
    """Extra first-order lag and delay in series with the nominal actuator."""

    name = "actuator-lag"
    n_params = 2

    def informative_run(self, run):
        return run.active

    def model(self, run, theta):
        return RunModel.from_rig(run.log.rig, extra_lag_hz=10 ** theta[0], extra_delay_s=max(theta[1], 0.0) / 100)

    def params(self, theta):
        return {"bandwidth_hz": float(10 ** theta[0]), "delay_s": float(max(theta[1], 0.0) / 100)}

    def theta_of(self, p):
        return (math.log10(p["bandwidth_hz"]), 100 * p["delay_s"])

    def fit(self, runs):
        runs = [r for r in runs if r.active]
        if not runs:
            return None
        grid = [(b, d) for b in (0.5, 1.0, 1.5, 2.5) for d in (0.0, 0.5, 1.5)]
        start = min(grid, key=lambda t: self.cost(runs, t))
        res = scipy.optimize.minimize(lambda t: self.cost(runs, (min(max(t[0], -0.3), 3.0), t[1])), start,
                                      method="Nelder-Mead", options={"xatol": 1e-3, "fatol": 1e-6, "maxiter": 120})
        t = (min(max(res.x[0], -0.3), 3.0), res.x[1])
        return self.params(t)


class _ScalarCandidate(_LinearCandidate):
    """A linear candidate of one parameter ``theta``, reported as ``{parameter: theta}`` and fitted by a
    bounded scalar search over :attr:`bounds`."""

    parameter: str = ""
    bounds: tuple[float, float] = (0.0, 1.0)

    def params(self, theta):
        return {self.parameter: float(theta)}

    def theta_of(self, p):
        return p[self.parameter]

    def fit(self, runs):
        res = scipy.optimize.minimize_scalar(lambda t: self.cost(runs, t), bounds=self.bounds, method="bounded",
                                             options={"xatol": 1e-4})
        return self.params(res.x)


class OccupantMass(_ScalarCandidate):
    """Every occupant mass scaled by one factor."""

    name = "occupant-mass"
    parameter = "factor"
    bounds = (0.5, 2.0)

    def model(self, run, theta):
        h = run.log.rig.human.as_dict()
        for k in ("m1", "m2", "m3", "m4", "m5"):
            h[k] *= theta
        return RunModel.from_rig(run.log.rig, human=VerticalParameters(**h))


class OccupantSoftening(_ScalarCandidate):
    """Occupant stiffness and damping times ``a^-exponent`` (``a`` the run's floor r.m.s.)."""

    name = "occupant-softening"
    parameter = "exponent"
    bounds = (-0.6, 1.0)

    def model(self, run, theta):
        s = run.level_mps2 ** (-theta)
        h = {k: (v * s if k[0] in "kc" else v) for k, v in run.log.rig.human.as_dict().items()}
        return RunModel.from_rig(run.log.rig, human=VerticalParameters(**h))

    def fit(self, runs):
        levels = [r.level_mps2 for r in runs]
        if max(levels) / min(levels) < 1.2:
            return None  # one magnitude cannot show a dependence on magnitude
        return super().fit(runs)


class BackrestContact(_LinearCandidate):
    """A spring and damper between the upper torso and the frame."""

    name = "backrest-contact"
    n_params = 2

    def model(self, run, theta):
        return RunModel.from_rig(run.log.rig, backrest=(1e4 * abs(theta[0]), 1e3 * abs(theta[1])))

    def params(self, theta):
        return {"stiffness_n_per_m": float(1e4 * abs(theta[0])), "damping_ns_per_m": float(1e3 * abs(theta[1]))}

    def theta_of(self, p):
        return (p["stiffness_n_per_m"] / 1e4, p["damping_ns_per_m"] / 1e3)

    def fit(self, runs):
        grid = [(k, c) for k in (0.0, 0.3, 1.0, 3.0) for c in (0.0, 0.3, 1.0)]
        start = min(grid, key=lambda t: self.cost(runs, t))
        res = scipy.optimize.minimize(lambda t: self.cost(runs, t), start, method="Nelder-Mead",
                                      options={"xatol": 1e-3, "fatol": 1e-6, "maxiter": 120})
        return self.params(res.x)


class _ForceCandidate(Candidate):
    """An extra force ``theta * phi_shape(t)``; linear in ``theta``, a grid over the shape."""

    extra = "frame_force"
    shape_key = ""
    amp_key = ""

    def shapes(self, runs: list[RunData]) -> list[float]:
        raise NotImplementedError

    def regressor(self, run: RunData, shape: float) -> np.ndarray:
        raise NotImplementedError

    def _terms(self, run: RunData, shape: float):
        """Response g (N, 3) to the unit-amplitude force and the quadratic coefficients (a, b, c)."""
        key = (self.name, shape)
        if key not in run.cache:
            phi = self.regressor(run, shape)
            log = run.log
            g = run.model.simulate(np.zeros_like(phi), np.zeros_like(phi), log.sample_rate_hz,
                                   extras={self.extra: phi})
            s_gu = run.spectra.residual_cross(g)
            sp = run.spectra
            w = 1.0 / sp.floor_band
            a = float(np.sum(sp.coherent_from_cross(s_gu) * w))
            cross = np.einsum("fci,fij,fcj->fc", s_gu.conj(), sp.s_uu_inv, run.s_r0u).real
            b = float(np.sum(sp._band_sum(cross) * w))
            c = float(np.sum(sp.coherent_from_cross(run.s_r0u) * w))
            run.cache[key] = (g, a, b, c)
        return run.cache[key]

    def fit(self, runs):
        best = None
        for shape in self.shapes(runs):
            terms = [self._terms(r, shape) for r in runs]
            a = sum(t[1] for t in terms)
            b = sum(t[2] for t in terms)
            c = sum(t[3] for t in terms)
            theta = max(b / a, 0.0) if a > 0 else 0.0
            cost = c - 2 * theta * b + theta ** 2 * a
            if best is None or cost < best[0]:
                best = (cost, shape, theta)
        _, shape, theta = best
        return {self.amp_key: float(theta), self.shape_key: float(shape)}

    def predict(self, run, params):
        if params is None:
            return run.y0
        g = self._terms(run, params[self.shape_key])[0]
        return run.y0 + params[self.amp_key] * g


class SuspensionFriction(_ForceCandidate):
    """``-F_c tanh(v / v_s)`` on the frame, ``v`` from the measured stroke."""

    name = "suspension-friction"
    n_params = 2
    shape_key, amp_key = "smoothing_mps", "force_n"

    def shapes(self, runs):
        return [0.001, 0.002, 0.004, 0.008, 0.016, 0.032]

    def regressor(self, run, shape):
        # The effect's own (fitted, tanh) law at unit force: the amplitude is the fitted force_n.
        return laws.friction_force_n(run.stroke_vel_mps, 1.0, shape, laws.FRICTION_LAWS.index("tanh"))


class EndStop(_ForceCandidate):
    """Linear bump stops beyond a travel, penetration from the measured stroke.

    The one end-stop law, :func:`workbench.physics.laws.end_stop_force_n`, at exponent 1 and no
    damping (the ``end-stop`` effect's fitted law), so the prediction is linear in the stiffness.
    """

    name = "end-stop"
    n_params = 2
    shape_key, amp_key = "travel_m", "stiffness_n_per_m"

    def shapes(self, runs):
        peak = max(float(np.max(np.abs(r.log.stroke_m))) for r in runs)
        return list(np.round(peak * np.linspace(0.3, 0.98, 18), 6))

    def regressor(self, run, shape):
        # The effect's own (fitted, linear) law at unit stiffness: the amplitude is the stiffness.
        return laws.end_stop_force_n(run.log.stroke_m, travel_m=shape, stiffness_n_per_m=1.0, exponent=1.0)


class CushionHardening(_ForceCandidate):
    """Cubic stiffening of the seat-buttock interface: ``k1 ratio (d / 1 mm)^2 d``."""

    name = "cushion-hardening"
    extra = "cushion_force"
    shape_key, amp_key = "iteration", "ratio"

    def shapes(self, runs):
        return [0.0]

    def regressor(self, run, shape):
        d = run.cache.get(("cushion-compression", shape), run.compression_m)
        # The effect's own (fitted, symmetric cubic) law at unit ratio: the amplitude is the ratio.
        return laws.cushion_force_n(d, run.log.rig.human.k1, 1.0, 3.0, laws.CUSHION_LAWS.index("symmetric"))

    def fit(self, runs):
        first = super().fit(runs)
        # One refinement: the compression of the model with the fitted stiffening
        # (the stiffer interface deflects less than the nominal one).
        ratio = first["ratio"]
        key = ("refined", round(ratio, 6))
        for r in runs:
            self._refine(r, key)
        terms = [self._terms(r, key) for r in runs]
        a = sum(t[1] for t in terms)
        b = sum(t[2] for t in terms)
        theta = max(b / a, 0.0) if a > 0 else 0.0
        return {"ratio": float(theta), "iteration": key}

    def _refine(self, run: RunData, key) -> None:
        """Cache the compression of the model with the first-pass stiffening ``key[1]``."""
        if ("cushion-compression", key) not in run.cache:
            phi = self.regressor(run, 0.0) * key[1]
            dc = run.model.simulate(np.zeros_like(phi), np.zeros_like(phi), run.log.sample_rate_hz,
                                    extras={"cushion_force": phi}, signals=("cushion_compression",))[:, 0]
            run.cache[("cushion-compression", key)] = run.compression_m + dc

    def predict(self, run, params):
        if params is None:
            return run.y0
        key = params["iteration"]
        self._refine(run, key)
        g = self._terms(run, key)[0]
        return run.y0 + params["ratio"] * g


#: The candidates, by effect name.
CANDIDATES = {c.name: c for c in (ActuatorLag(), SuspensionFriction(), EndStop(), OccupantSoftening(),
                                  OccupantMass(), CushionHardening(), BackrestContact())}


#: Candidates whose effect does not depend on the excitation level: one parameter set must explain
#: every level (the amplitude-consistency test of :func:`amplitude_consistency` applies to them).
LEVEL_INDEPENDENT = ("actuator-lag", "occupant-mass", "backrest-contact")
#: How a level-independent candidate's first search coordinate moves when the plant stiffens with
#: amplitude: +1 the backrest stiffness rises, -1 the mass factor falls (a stiffer occupant looks
#: lighter at the resonance); the actuator lag says nothing about the occupant (0).
STIFFENING_SIGN = {"actuator-lag": 0, "occupant-mass": -1, "backrest-contact": +1}
#: Amplitude-dependent candidates by the direction they move the equivalent linear stiffness with
#: level: a cushion and a bump stop stiffen; a softening occupant and friction (stuck at small
#: amplitude) soften.
HARDENING = ("cushion-hardening", "end-stop")
SOFTENING = ("occupant-softening", "suspension-friction")


@dataclass
class AmplitudeTest:
    """Per-level fits of a linear candidate and whether they agree within their uncertainty."""

    candidate: str
    """The candidate fitted per run."""
    levels_mps2: list
    """Floor r.m.s. of each run fitted, m/s^2."""
    parameters: list
    """Parameters fitted on each run alone."""
    theta: np.ndarray
    """The same in the candidate's search coordinates, (R, p)."""
    sigma: np.ndarray
    """Their standard errors from the curvature of each run's cost, (R, p)."""
    statistic: float
    """``chi2 / dof`` of the per-run parameters about their weighted mean (at most about 1 when they agree)."""
    dof: int
    """``(R - 1) p``."""
    trend: float
    """Weighted slope of the first search coordinate over ln(level), in standard errors (sign: direction)."""

    @property
    def direction(self) -> str:
        """``"hardening"``, ``"softening"`` or ``""`` (no direction), from the trend's sign."""
        sign = STIFFENING_SIGN.get(self.candidate, 0) * np.sign(self.trend)
        return "hardening" if sign > 0 else "softening" if sign < 0 else ""

    def to_dict(self, threshold: float) -> dict:
        """The JSON entry."""
        return {"direction": self.direction, "candidate": self.candidate, "levels_mps2": [round(float(a), 4) for a in self.levels_mps2],
                "per_level_parameters": self.parameters,
                "standard_errors": [[float(s) for s in row] for row in self.sigma],
                "statistic": float(self.statistic), "dof": int(self.dof), "threshold": float(threshold),
                "trend_sigma": float(self.trend), "consistent": bool(self.statistic <= threshold)}


def _sandwich(cand, run: RunData, theta: np.ndarray, step: float = 0.01) -> np.ndarray:
    """Covariance of the parameters fitted on one run: ``A^-1 G^T V G A^-1``, ``A = G^T G``.

    ``G`` is the Jacobian of the run's residuals (:meth:`_LinearCandidate.residuals`, real and
    imaginary parts stacked) by central differences, ``V`` their noise variance.
    """
    arg = (lambda t: t) if theta.size > 1 else (lambda t: float(t[0]))
    _, v = cand.residuals(run, arg(theta))
    cols = []
    for i in range(theta.size):
        d = np.zeros(theta.size)
        d[i] = step
        ep, _ = cand.residuals(run, arg(theta + d))
        em, _ = cand.residuals(run, arg(theta - d))
        g = ((ep - em) / (2 * step)).ravel()
        cols.append(np.concatenate([g.real, g.imag]))
    G = np.column_stack(cols)
    var = np.concatenate([v.ravel(), v.ravel()]) / 2.0
    try:
        a_inv = np.linalg.inv(G.T @ G)
    except np.linalg.LinAlgError:
        return np.full((theta.size, theta.size), np.nan)
    return a_inv @ (G.T * var) @ G @ a_inv


def amplitude_consistency(name: str, runs: list[RunData]) -> AmplitudeTest | None:
    """Fit the linear candidate ``name`` on each run alone and test whether the fits agree.

    The candidate's cost over a run, ``J = sum over bands of C_b / N_b`` (coherent gap over its
    noise floor), is a weighted sum of squared complex residuals in noise units, each bin of band
    ``b`` weighted ``w = 1 / n_b`` (``n_b`` bins in the band): the sandwich covariance of the
    fitted parameters is ``(1/2) H^-1 (sum w^2 |g|^2) H^-1`` with ``H = 2 sum w |g|^2`` the cost's
    curvature, at most ``H^-1`` (equal for one-bin bands).  ``H^-1`` is used: a conservative
    standard error (it ignores that the noise floor is itself estimated).  The statistic is
    ``chi2 / dof`` of the per-run parameters about their inverse-covariance weighted mean,
    ``dof = (R - 1) p``.  A level-independent effect gives at most about 1; an amplitude-dependent
    one (a cushion stiffening with compression, an occupant softening with level) moves the
    per-run parameters with the level by many standard errors.

    Returns ``None`` when fewer than two runs at different levels inform the candidate.
    """
    cand = CANDIDATES[name]
    used = [r for r in runs if cand.informative_run(r)]
    if len(used) < 2 or max(r.level_mps2 for r in used) / min(r.level_mps2 for r in used) < 1.2:
        return None
    thetas, sigmas, params = [], [], []
    for run in used:
        p = cand.fit([run])
        if p is None:
            return None
        th = np.atleast_1d(np.asarray(cand.theta_of(p), dtype=float))
        cov = _sandwich(cand, run, th)
        var = np.diag(cov)
        if not np.all(np.isfinite(var)) or np.any(var <= 0):
            # A flat cost (the fit at a bound): this run does not pin the parameter.
            cov = np.diag(np.full(th.size, 1e6))
        thetas.append(th)
        sigmas.append(cov)
        params.append({k: float(v) for k, v in p.items()})
    th = np.stack(thetas)
    W = np.stack([np.linalg.inv(c) for c in sigmas])
    mean = np.linalg.solve(W.sum(axis=0), np.einsum("rij,rj->i", W, th))
    dev = th - mean
    chi2 = float(np.einsum("ri,rij,rj->", dev, W, dev))
    dof = (len(used) - 1) * th.shape[1]
    # Trend of the first coordinate over ln(level): weighted least squares, slope / its standard error.
    x = np.log([r.level_mps2 for r in used])
    s = np.sqrt(np.array([c[0, 0] for c in sigmas]))
    wts = 1.0 / s ** 2
    xm = np.sum(wts * x) / np.sum(wts)
    sxx = np.sum(wts * (x - xm) ** 2)
    slope = np.sum(wts * (x - xm) * th[:, 0]) / sxx if sxx > 0 else 0.0
    trend = float(slope * math.sqrt(sxx)) if sxx > 0 else 0.0
    return AmplitudeTest(candidate=name, levels_mps2=[r.level_mps2 for r in used], parameters=params, theta=th,
                         sigma=np.sqrt(np.stack([np.diag(c) for c in sigmas])), statistic=chi2 / dof, dof=dof,
                         trend=trend)
