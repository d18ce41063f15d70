"""The gap the coherence cannot see: residual power against a noise-only expectation.

A strongly nonlinear element (a cushion that stiffens several-fold with
compression, a bump stop) turns much of the model error into power that is
not coherent with the floor: the coherent gap of :mod:`workbench.rig.gap`
stays small and the coherence-based noise floor rises with it.  What is left
is the residual's total power.  For a right model it is the sensor noise of
the output plus the floor sensor's noise carried through the model (the model
is driven by the measured floor), both estimated from the data:

* the sensors' noise is white over the bands the dynamics do not reach; its
  level per channel is the measured power above :data:`NOISE_BAND_LO_HZ`,
  where the excitation classes and the suspension have no energy;
* the floor sensor's noise, measured the same way on the floor channel, passes
  through the nominal model's floor response ``|H(f)|^2``.

``ratio = P_residual / P_noise`` per run, channel and one-third-octave band is
1 on average for a right model (measured on the benchmark's null cases:
0.97-1.00 over cells) and tens to thousands for the nonlinear cases the
coherent gap calls ``none``.

The nonlinear candidates are then scored on this power with a real nonlinear
simulation (:class:`SimulatedCushion`): the virtual rig's engine replays the
run's recorded floor and command through the nominal model plus the
candidate's force law, and the stiffening ratio is a bounded scalar search.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.optimize

from workbench.rig.candidates import RunData, _frf
from workbench.rig.effects import Effect
from workbench.rig.gap import _segments
from workbench.rig.replay import Replay

__all__ = [
    "NOISE_BAND_LO_HZ",
    "noise_expectation",
    "residual_power",
    "power_excess",
    "SimulatedCushion",
]

#: Lower edge of the band where the measured power is taken as sensor noise, Hz (up to 0.45 fs).
NOISE_BAND_LO_HZ = 300.0


def _power_bins(x: np.ndarray, nperseg: int) -> np.ndarray:
    return np.mean(np.abs(_segments(x, nperseg)) ** 2, axis=0)


def noise_expectation(run: RunData) -> np.ndarray:
    """Residual power per channel and band (3, B) a right model would leave: sensor noise only."""
    if "noise_expectation" not in run.cache:
        sp = run.spectra
        fs = run.log.sample_rate_hz
        f = np.fft.rfftfreq(sp.nperseg, 1.0 / fs)
        hi = (f >= min(NOISE_BAND_LO_HZ, 0.3 * fs)) & (f <= 0.45 * fs)
        p_out = _power_bins(run.y, sp.nperseg)[hi].mean(axis=0)                     # (3,)
        p_floor = _power_bins(run.log.floor_acc_mps2[:, None], sp.nperseg)[hi].mean()
        h = _frf(run.model, sp.frequency_hz, fs)[:, :, 0]                            # floor -> outputs
        per_bin = p_out[None, :] + np.abs(h) ** 2 * p_floor
        run.cache["noise_expectation"] = np.maximum(sp._band_sum(per_bin), 1e-300)
    return run.cache["noise_expectation"]


def residual_power(run: RunData, residual: np.ndarray) -> np.ndarray:
    """Residual power per channel and band (3, B), on the scale of :func:`noise_expectation`."""
    sp = run.spectra
    seg = _segments(residual, sp.nperseg)[:, sp.mask]
    return sp._band_sum(np.mean(np.abs(seg) ** 2, axis=0))


def power_excess(run: RunData, y_hat: np.ndarray) -> np.ndarray:
    """``P / N - 1`` per channel and band (3, B) of the residual ``y - y_hat``: 0 on average for a right model."""
    return residual_power(run, run.y - y_hat) / noise_expectation(run) - 1.0


class SimulatedCushion:
    """``cushion-hardening`` fitted with the nonlinear simulation: the ratio searched, the law picked.

    Two parameters: the stiffening ratio at 1 mm (a bounded scalar search in log) and the
    law's symmetry (``symmetric``, or ``compression``: stiffening only in compression, as a
    cushion that can lift off would), the one with the lower residual power."""

    name = "cushion-hardening"
    n_params = 2
    #: Laws tried (exponent 3, the candidate's law).
    laws = ("symmetric", "compression")
    #: Sub-steps per sample of the replay (the truth engine's default is 4; 1 is within 0.5 % r.m.s.).
    substeps = 1
    #: Bounds of log10(ratio).
    bounds = (-1.0, 2.0)

    def simulate(self, run: RunData, ratio: float, law: str = "symmetric") -> np.ndarray:
        """Outputs (N, 3) of the nominal model with the cushion law, replaying the run's floor and command."""
        key = ("sim-cushion", law, round(ratio, 6))
        if key not in run.cache:
            from workbench.rig.truth import run_truth

            fs = run.log.sample_rate_hz
            eff = Effect("cushion-hardening", {"ratio": float(ratio)}, law)
            with np.errstate(all="ignore"):
                rep = run_truth(run.model, run.log.rig, [eff], Replay(run.log.force_cmd_n, 1.0 / fs),
                                run.log.floor_acc_mps2, fs, self.substeps)
            y = np.column_stack([rep.seat_acc, rep.head_acc, rep.stroke])
            if rep.divergence is not None or not np.all(np.isfinite(y)):  # a replay that runs away: worst cost
                y = np.full((run.log.floor_acc_mps2.size, 3), 1e6)
            run.cache[key] = y
        return run.cache[key]

    def _cost(self, runs, log_ratio, law):
        return float(sum(np.sum(power_excess(r, self.simulate(r, 10 ** log_ratio, law))) for r in runs))

    def fit_with_cost(self, runs: list[RunData]) -> tuple[dict, float]:
        """(parameters, residual-power cost) of the best law over ``runs``."""
        best = None
        for law in self.laws:
            res = scipy.optimize.minimize_scalar(lambda t: self._cost(runs, t, law), bounds=self.bounds,
                                                 method="bounded", options={"xatol": 0.02})
            if best is None or res.fun < best[1]:
                best = ({"ratio": float(10 ** res.x), "law": law}, float(res.fun))
        return best

    def fit(self, runs: list[RunData]) -> dict:
        """The ratio and law minimising the residual power over ``runs``."""
        return self.fit_with_cost(runs)[0]

    def predict(self, run: RunData, params: dict | None) -> np.ndarray:
        """Outputs (N, 3) with the fitted law (the nominal prediction without parameters)."""
        if params is None or not math.isfinite(params.get("ratio", math.nan)):
            return run.y0
        return self.simulate(run, params["ratio"], params.get("law", "symmetric"))
