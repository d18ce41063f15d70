"""Goodness of fit (paper Eq. 13) of a model's STHT, DPMI and APM against targets.

    GOF = 1 - sqrt( sum (ym - yc)^2 / (N - 2) ) / ( sum |ym| / N )

Phase convention.  As printed, Eq. 13 divides by the mean of the target, which
is negative for a phase curve that lags, so a worse fit would score above 1.
We divide by the mean of the target's absolute values: for every curve whose
sign does not change (all six vertical curves, and the fore-and-aft STHT and
APM phases, which are the ones the paper reports figures for) this is the
absolute value of the printed mean, and it reproduces the paper's reported
vertical GOFs from its Table 3 within 1.4 points (README).  Dividing by N - 2
rather than N is what reproduces them (with N, the STHT phase and DPMI
magnitude move 2 points away).  For a curve that changes sign (Table 2's DPMI
phase runs from +83 to -30 degrees) the mean of absolute values stays a fair
scale where the mean itself would nearly vanish.  Phases are compared in
degrees on the target's branch: the model's phase is unwrapped along frequency
and shifted by whole turns to start nearest the target's first value.  GOF is a
ratio, so degrees or radians give the same number.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.human.biodynamics import FUNCTIONS, BiodynamicResponse, phase_deg
from workbench.fitting.targets import BiodynamicTargets

__all__ = [
    "CURVES",
    "GoodnessOfFit",
    "gof",
    "goodness_of_fit",
    "model_curves",
    "target_curves",
]

#: The six fitted curves, in report order.
CURVES: tuple[str, ...] = tuple(f"{fn}_{part}" for fn in FUNCTIONS for part in ("mag", "phase"))


def gof(measured, computed, axis: int = -1) -> np.ndarray:
    """Eq. 13 for one curve (or a batch of curves along ``axis``).

    Parameters
    ----------
    measured : array_like
        Target values ``ym`` (N points along ``axis``).
    computed : array_like
        Model values ``yc``, broadcastable against ``measured``.

    Returns
    -------
    ndarray
        GOF as a fraction (1 is a perfect fit).
    """
    ym = np.asarray(measured, dtype=float)
    yc = np.asarray(computed, dtype=float)
    n = ym.shape[axis]
    rmse = np.sqrt(np.sum((ym - yc) ** 2, axis=axis) / (n - 2))
    return 1.0 - rmse / np.mean(np.abs(ym), axis=axis)


@dataclass(frozen=True)
class GoodnessOfFit:
    """GOF of the six curves, fractions; arrays when a batch was evaluated."""

    stht_mag: np.ndarray
    """STHT magnitude."""
    stht_phase: np.ndarray
    """STHT phase."""
    dpmi_mag: np.ndarray
    """DPMI magnitude."""
    dpmi_phase: np.ndarray
    """DPMI phase."""
    apm_mag: np.ndarray
    """APM magnitude."""
    apm_phase: np.ndarray
    """APM phase."""

    def as_dict(self) -> dict[str, float]:
        """Curve name -> GOF (float) for a single parameter set."""
        return {c: float(getattr(self, c)) for c in CURVES}

    def as_array(self) -> np.ndarray:
        """GOFs stacked on the last axis in ``CURVES`` order."""
        return np.stack([np.asarray(getattr(self, c)) for c in CURVES], axis=-1)

    @property
    def mean(self) -> np.ndarray:
        """Mean of the six GOFs."""
        return self.as_array().mean(axis=-1)

    @property
    def worst(self) -> np.ndarray:
        """The lowest of the six GOFs."""
        return self.as_array().min(axis=-1)


def target_curves(targets: BiodynamicTargets) -> np.ndarray:
    """The six target curves stacked in ``CURVES`` order, shape (6, N)."""
    return np.stack([targets.curve(fn, part) for fn in FUNCTIONS for part in ("mag", "phase")])


def model_curves(response: BiodynamicResponse, targets: BiodynamicTargets) -> np.ndarray:
    """A response's six curves in ``CURVES`` order, shape ``batch + (6, N)``.

    Magnitudes, and phases in degrees on the targets' branch (unwrapped, and
    shifted by whole turns to start nearest the target's first value).
    """
    curves = []
    for fn in FUNCTIONS:
        h = response.function(fn)
        curves.append(np.abs(h))
        curves.append(phase_deg(h, targets.phase_deg[fn][0]))
    return np.stack(curves, axis=-2)


def goodness_of_fit(response: BiodynamicResponse, targets: BiodynamicTargets) -> GoodnessOfFit:
    """GOF of each magnitude and phase curve of ``response`` against ``targets``.

    The response must be evaluated at the targets' frequencies; batches are fine.
    """
    if response.frequency_hz.shape != targets.frequency_hz.shape or not np.allclose(
            response.frequency_hz, targets.frequency_hz):
        raise ValueError("response and targets must share one frequency grid")
    values = gof(target_curves(targets), model_curves(response, targets))  # (..., 6)
    return GoodnessOfFit(**{c: values[..., i] for i, c in enumerate(CURVES)})
