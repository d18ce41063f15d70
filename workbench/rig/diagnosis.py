"""Diagnose the sim-to-real gap of a case: where it lies, which effect explains it, how far it shrinks.

1. **Where.**  Every run's nominal model (its sidecar) is driven with the
   run's recorded floor acceleration and force command; the gap per channel,
   one-third-octave band and run is the residual's coherent power against
   the noise floor estimated from the data's coherence (:mod:`workbench.rig.gap`).
   The case's gap, as a multiple of its noise floor, is the largest over the
   channels of the mean of ``C / N`` over runs and bands (each cell against
   its own noise floor, so a gap in a clean band is not drowned by noisy
   ones); below
   :attr:`DiagnosisSettings.none_ratio` the verdict is ``none``.
2. **Which.**  Every candidate (:mod:`workbench.rig.candidates`) is fitted
   leaving one run out and scored on the run it was not fitted to; the
   held-out gap is the excess ``sum((C - N) / N)`` over the cells (run,
   channel, band) where the nominal gap is significant (``C > 2 N``), each
   run scored by the model fitted without it.  ``shrink = 1 - after / before``.
   Candidates are ranked by shrink minus :attr:`DiagnosisSettings.penalty`
   per parameter beyond the first; below :attr:`DiagnosisSettings.min_shrink`
   the verdict is ``unexplained`` and ``where`` says where the best
   candidate leaves the gap.
3. **How far.**  The verdict's gap before and after, overall and per band, on
   the held-out runs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from workbench.errors import InputError
from workbench.rig.candidates import CANDIDATES, RunData, prepare_run
from workbench.rig.gap import CHANNELS, band_edges_hz
from workbench.rig.log import RunLog

__all__ = [
    "DiagnosisSettings",
    "CandidateResult",
    "Diagnosis",
    "diagnose",
]


@dataclass(frozen=True)
class DiagnosisSettings:
    """Thresholds of the verdict."""

    none_ratio: float = 1.0
    """Case gap / noise floor below which the verdict is ``none``: the gap is at
    the noise floor.  A right model gives 0.55-0.75 (nine null cases of
    benchmarks/bench_diagnosis.py; the estimate of the floor is conservative,
    the mean over cells of C / N sits below 1)."""
    min_shrink: float = 0.5
    """Held-out shrink a candidate needs to be the verdict."""
    penalty: float = 0.03
    """Shrink deducted per fitted parameter beyond the first."""
    candidates: tuple[str, ...] = tuple(CANDIDATES)
    """Candidate effects to try."""
    segment_s: float = 4.0
    """Length of the averaged spectral segments, s."""


@dataclass
class CandidateResult:
    """One candidate's held-out score."""

    name: str
    """Effect name."""
    parameters: dict
    """Parameters fitted on all runs."""
    gap_heldout_before: float
    """Nominal excess gap summed over held-out runs."""
    gap_heldout_after: float
    """The same with the effect fitted on the other runs."""
    shrink: float
    """Fraction of the held-out gap removed."""
    score: float
    """Shrink minus the parameter penalty (the ranking)."""
    band_before: np.ndarray = field(repr=False, default=None)
    """Held-out excess per run, channel and band before, (R, 3, B)."""
    band_after: np.ndarray = field(repr=False, default=None)
    """The same after."""

    def to_dict(self) -> dict:
        """The JSON entry."""
        return {"name": self.name, "parameters": self.parameters,
                "gap_heldout_before": self.gap_heldout_before, "gap_heldout_after": self.gap_heldout_after,
                "shrink": self.shrink}


@dataclass
class Diagnosis:
    """The outcome of :func:`diagnose`."""

    verdict: str
    """An effect name, ``"none"`` or ``"unexplained"``."""
    where: dict
    """``{"channel", "band_hz": [lo, hi], "runs": [...]}``."""
    effects: list[CandidateResult]
    """Candidates, best first."""
    runs_used: int
    """Runs the diagnosis used."""
    run_names: list[str]
    """Their names."""
    skipped: list[str]
    """Runs reported and skipped (one line each)."""
    gap_ratio: float
    """Case gap as a multiple of its noise floor."""
    nominal_gap: np.ndarray = field(repr=False, default=None)
    """Normalised coherent gap C / Y per run, channel, band, (R, 3, B)."""
    noise_floor: np.ndarray = field(repr=False, default=None)
    """Normalised noise floor N / Y, (R, 3, B)."""
    heldout: bool = True
    """False when a single run made held-out scoring impossible (scored in-sample)."""

    def to_json(self) -> dict:
        """The JSON of issue 11 (plus ``gap_ratio``, ``skipped`` and per-run names)."""
        return {"verdict": self.verdict, "where": self.where, "effects": [e.to_dict() for e in self.effects],
                "runs_used": self.runs_used, "runs": self.run_names, "skipped": self.skipped,
                "gap_ratio": self.gap_ratio, "heldout": self.heldout}


def _public(params: dict | None) -> dict:
    if params is None:
        return {}
    return {k: float(v) for k, v in params.items() if isinstance(v, float)}


def _where(excess: np.ndarray, names: list[str]) -> dict:
    """Channel and band where the summed excess (in noise-floor units) is largest, and the runs where it
    is significant there (more than twice the noise floor, i.e. excess > 1)."""
    total = excess.sum(axis=0)
    c, b = np.unravel_index(int(np.argmax(total)), total.shape)
    lo, hi = band_edges_hz()[b]
    cell = excess[:, c, b]
    order = np.argsort(-cell)
    runs = [names[i] for i in order if cell[i] > 1.0]
    return {"channel": CHANNELS[c], "band_hz": [round(float(lo), 3), round(float(hi), 3)], "runs": runs}


def _score(cand, data: list[RunData], excess0: np.ndarray) -> tuple[np.ndarray, bool]:
    """Held-out excess (R, 3, B) with the candidate fitted leaving each run out."""
    R = len(data)
    out = np.empty_like(excess0)
    heldout = R > 1
    for i, run in enumerate(data):
        others = [d for j, d in enumerate(data) if j != i] if heldout else data
        params = cand.fit(others)
        if params is None:
            out[i] = excess0[i]
            continue
        y_hat = cand.predict(run, params)
        out[i] = run.spectra.excess(run.y - y_hat)
    return out, heldout


def diagnose(runs: list[RunLog], skipped: list[str] | None = None,
             settings: DiagnosisSettings = DiagnosisSettings()) -> Diagnosis:
    """Diagnose a case (see the module docstring).

    Parameters
    ----------
    runs : list of RunLog
        The case's readable runs (:func:`workbench.rig.log.read_case`).
    skipped : list of str
        Runs reported and skipped by the reader (kept in the result).
    settings : DiagnosisSettings

    Returns
    -------
    Diagnosis
    """
    if not runs:
        raise InputError("diagnose: no runs to diagnose")
    unknown = [c for c in settings.candidates if c not in CANDIDATES]
    if unknown:
        raise InputError(f"diagnose: unknown candidate '{unknown[0]}' (expected: {', '.join(CANDIDATES)})")
    data = [prepare_run(r, settings.segment_s) for r in runs]
    names = [r.name for r in runs]
    coh0 = np.stack([d.spectra.coherent_from_cross(d.s_r0u) / d.spectra.power_band for d in data])
    noise = np.stack([d.spectra.floor_band / d.spectra.power_band for d in data])
    excess0 = np.stack([d.spectra.excess(d.y - d.y0) for d in data])
    ratio = float(np.max(np.mean(coh0 / np.maximum(noise, 1e-300), axis=(0, 2))))
    where = _where(excess0, names)
    if ratio < settings.none_ratio:
        return Diagnosis("none", where, [], len(runs), names, list(skipped or []), ratio, coh0, noise)
    # The held-out gap is counted where the nominal gap is significant (more than
    # twice the noise floor): elsewhere a cell holds noise only, whose sum over
    # hundreds of cells would swamp a subtle effect.  The cells are chosen from
    # the nominal model, the same for every candidate.
    mask = excess0 > 1.0
    if not mask.any():
        mask = np.ones_like(excess0, dtype=bool)
    results = []
    heldout = True
    for name in settings.candidates:
        cand = CANDIDATES[name]
        after, heldout = _score(cand, data, excess0)
        before_total = float(excess0[mask].sum())
        after_total = float(after[mask].sum())
        shrink = 1.0 - after_total / before_total if before_total > 0 else 0.0
        shrink = float(min(shrink, 1.0))
        results.append(CandidateResult(name=name, parameters=_public(cand.fit(data)),
                                       gap_heldout_before=before_total, gap_heldout_after=after_total,
                                       shrink=shrink, score=shrink - settings.penalty * (cand.n_params - 1),
                                       band_before=excess0, band_after=after))
    results.sort(key=lambda r: -r.score)
    best = results[0]
    if best.shrink >= settings.min_shrink and math.isfinite(best.shrink):
        verdict = best.name
    else:
        verdict = "unexplained"
        where = _where(np.where(mask, best.band_after, 0.0), names)
    return Diagnosis(verdict, where, results, len(runs), names, list(skipped or []), ratio, coh0, noise, heldout)
