"""Evaluation of a sampled acceleration signal after ISO 2631-1, 2002/44/EC and ISO 10326-1.

Definitions (aw is the frequency-weighted acceleration, T the duration):

* weighted r.m.s. ``aw = sqrt(1/T ∫ aw(t)² dt)`` (ISO 2631-1 eq. 1);
* running r.m.s. with integration time τ = 1 s, linear
  ``aw(t0) = sqrt(1/τ ∫_{t0-τ}^{t0} aw(t)² dt)`` (eq. 2, evaluated only where
  the window is full) or exponential
  ``aw(t0) = sqrt(1/τ ∫_{-∞}^{t0} aw(t)² exp((t - t0)/τ) dt)`` (ISO 8041);
  the MTVV is the largest value of the linear running r.m.s.;
* vibration dose value ``VDV = (∫ aw(t)⁴ dt)^¼`` in m/s^1.75 (eq. 5);
* crest factor ``max|aw(t)| / aw``;
* ISO 2631-1 6.3.3: the additional methods are needed when
  ``MTVV/aw > 1.5`` or ``VDV/(aw T^¼) > 1.75``.  A crest factor above 9
  (ISO 2631-1 6.2.1) is flagged separately.  For a sine the ratio
  ``VDV/(aw T^¼)`` is ``1.5^¼``, for Gaussian noise ``3^¼``.
* health multiplying factors kx = ky = 1.4, kz = 1 (ISO 2631-1 7.2.3) and the
  vector sum ``av = sqrt((kx awx)² + (ky awy)² + (kz awz)²)``.
* daily exposure ``A(8) = k aw sqrt(T_exp / 8 h)`` and
  ``VDV_exp = k VDV (T_exp / T_meas)^¼`` against the action and limit values
  of Directive 2002/44/EC: 0.5 and 1.15 m/s², 9.1 and 21 m/s^1.75.
* SEAT (ISO 10326-1): ``aw,seat / aw,floor`` and ``VDV_seat / VDV_floor``,
  as a ratio and a percentage.

Comfort categories
------------------
ISO 2631-1 Annex C gives overlapping ranges (m/s²): < 0.315 not uncomfortable;
0.315–0.63 a little uncomfortable; 0.5–1 fairly uncomfortable; 0.8–1.6
uncomfortable; 1.25–2.5 very uncomfortable; > 2 extremely uncomfortable.
:func:`comfort_labels` returns every range that contains the value.
:func:`comfort_category` returns one label by splitting each overlap at its
geometric mean, so the boundaries are 0.315, 0.561, 0.894, 1.414 and
2.236 m/s² (the same boundaries follow from "nearest range centre on a log
scale").  Values on a boundary go to the higher category.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np
from scipy.signal import lfilter

from workbench.errors import InputError
from workbench.validation import positive_number
from workbench.iso.weighting import apply_weighting, get_weighting

__all__ = [
    "MTVV_RATIO_THRESHOLD",
    "VDV_RATIO_THRESHOLD",
    "CREST_FACTOR_THRESHOLD",
    "HEALTH_FACTORS",
    "EXPOSURE_ACTION_A8_MPS2",
    "EXPOSURE_LIMIT_A8_MPS2",
    "EXPOSURE_ACTION_VDV_MPS175",
    "EXPOSURE_LIMIT_VDV_MPS175",
    "RUNNING_RMS_WINDOW_S",
    "COMFORT_RANGES_MPS2",
    "VibrationEvaluation",
    "SeatTransmissibility",
    "rms",
    "running_rms",
    "mtvv",
    "vibration_dose_value",
    "crest_factor",
    "health_factor",
    "vector_sum",
    "comfort_labels",
    "comfort_category",
    "daily_exposure_a8",
    "daily_exposure_vdv",
    "exposure_status",
    "evaluate_acceleration",
    "evaluate_weighted",
    "seat_effective_amplitude_transmissibility",
]

MTVV_RATIO_THRESHOLD = 1.5
"""ISO 2631-1 6.3.3: MTVV/aw above this needs the additional methods."""
VDV_RATIO_THRESHOLD = 1.75
"""ISO 2631-1 6.3.3: VDV/(aw T^¼) above this needs the additional methods."""
CREST_FACTOR_THRESHOLD = 9.0
"""ISO 2631-1 6.2.1: the basic method is normally sufficient up to this crest factor."""
HEALTH_FACTORS = {"x": 1.4, "y": 1.4, "z": 1.0}
"""ISO 2631-1 7.2.3 multiplying factors for health, seated, seat surface."""
EXPOSURE_ACTION_A8_MPS2 = 0.5
"""Directive 2002/44/EC daily exposure action value, A(8)."""
EXPOSURE_LIMIT_A8_MPS2 = 1.15
"""Directive 2002/44/EC daily exposure limit value, A(8)."""
EXPOSURE_ACTION_VDV_MPS175 = 9.1
"""Directive 2002/44/EC action value as a vibration dose value."""
EXPOSURE_LIMIT_VDV_MPS175 = 21.0
"""Directive 2002/44/EC limit value as a vibration dose value."""
REFERENCE_DURATION_S = 8.0 * 3600.0
"""A(8) reference duration, 8 h."""
RUNNING_RMS_WINDOW_S = 1.0
"""ISO 2631-1 6.3.3: the running r.m.s.'s integration time for the MTVV, s (``tau``; a record must hold it)."""

COMFORT_RANGES_MPS2: tuple[tuple[str, float, float], ...] = (
    ("not uncomfortable", 0.0, 0.315),
    ("a little uncomfortable", 0.315, 0.63),
    ("fairly uncomfortable", 0.5, 1.0),
    ("uncomfortable", 0.8, 1.6),
    ("very uncomfortable", 1.25, 2.5),
    ("extremely uncomfortable", 2.0, math.inf),
)
"""ISO 2631-1 Annex C reaction ranges (label, low, high), overlapping."""


@dataclass(frozen=True)
class VibrationEvaluation:
    """Result of :func:`evaluate_acceleration` for one signal."""

    weighting: str
    """Frequency weighting applied (``"Wk"``, ``"Wd"``, ...)."""
    axis: str
    """Axis ``"x"``, ``"y"`` or ``"z"`` (selects the health factor)."""
    fs_hz: float
    """Sample rate."""
    duration_s: float
    """Measurement duration T = n/fs."""
    aw_mps2: float
    """Frequency-weighted r.m.s. acceleration."""
    vdv_mps175: float
    """Vibration dose value (m/s^1.75)."""
    mtvv_mps2: float
    """Maximum transient vibration value: max of the linear 1 s running r.m.s."""
    mtvv_exponential_mps2: float
    """Max of the exponential (τ = 1 s) running r.m.s."""
    peak_mps2: float
    """Largest absolute weighted acceleration."""
    crest_factor: float
    """peak / aw."""
    mtvv_ratio: float
    """MTVV / aw (threshold 1.5)."""
    vdv_ratio: float
    """VDV / (aw T^¼) (threshold 1.75)."""
    additional_methods_needed: bool
    """True when either ratio exceeds its ISO 2631-1 threshold."""
    crest_factor_above_9: bool
    """True when the crest factor exceeds 9 (ISO 2631-1 6.2.1)."""
    health_factor: float
    """Multiplying factor k for the axis (1.4 for x, y; 1 for z)."""
    health_aw_mps2: float
    """k · aw."""
    comfort: str
    """Single comfort label (overlaps split at their geometric mean)."""
    comfort_labels: tuple[str, ...]
    """Every ISO 2631-1 comfort range containing aw."""
    exposure_duration_s: float
    """Daily exposure duration used for A(8) and the daily VDV."""
    a8_mps2: float
    """Daily exposure A(8) = k aw sqrt(T_exp / 8 h)."""
    a8_status: str
    """``"below action value"``, ``"above action value"`` or ``"above limit value"``."""
    vdv_exposure_mps175: float
    """Daily VDV = k VDV (T_exp / T)^¼."""
    vdv_status: str
    """As ``a8_status``, against 9.1 and 21 m/s^1.75."""

    def to_dict(self) -> dict:
        """Plain dict (JSON-ready)."""
        d = asdict(self)
        d["comfort_labels"] = list(self.comfort_labels)
        return d


@dataclass(frozen=True)
class SeatTransmissibility:
    """SEAT value after ISO 10326-1 (seat-pan over floor, both weighted)."""

    weighting: str
    """Weighting applied to both signals."""
    seat_rms: float
    """aw,seat / aw,floor."""
    seat_vdv: float
    """VDV_seat / VDV_floor."""
    seat_rms_percent: float
    """100 · seat_rms."""
    seat_vdv_percent: float
    """100 · seat_vdv."""
    seat: VibrationEvaluation = field(repr=False)
    """Full evaluation of the seat signal."""
    floor: VibrationEvaluation = field(repr=False)
    """Full evaluation of the floor signal."""


# ---------------------------------------------------------------------------
# Metrics on weighted signals (time along the last axis, vectorised)
# ---------------------------------------------------------------------------

def _as_signal(x, what: str = "signal") -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.ndim == 0 or a.shape[-1] == 0:
        raise InputError(f"{what}: empty")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{what}: contains NaN or infinite values")
    return a


def _check_rate(fs_hz) -> float:
    return positive_number("sample rate", "fs_hz", fs_hz, "Hz")


def rms(weighted_mps2) -> np.ndarray | float:
    """r.m.s. along the last axis.

    Parameters
    ----------
    weighted_mps2 : array_like
        Weighted acceleration, time along the last axis.

    Returns
    -------
    float or ndarray
    """
    out = _rms(_as_signal(weighted_mps2))
    return float(out) if out.ndim == 0 else out


# The cores below take validated arrays; the public helpers validate and call
# them, and so does evaluate_weighted (once for all metrics), so the tested
# helpers and the evaluation run the same code.
def _rms(a: np.ndarray) -> np.ndarray:
    return np.sqrt(np.mean(a * a, axis=-1))


def _vdv(a: np.ndarray, fs: float) -> np.ndarray:
    sq = a * a
    return (np.sum(sq * sq, axis=-1) / fs) ** 0.25


def _crest(a: np.ndarray, r: np.ndarray) -> np.ndarray:
    peak = np.max(np.abs(a), axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(r > 0, peak / np.where(r > 0, r, 1.0), np.nan)


def running_rms(weighted_mps2, fs_hz: float, tau_s: float = RUNNING_RMS_WINDOW_S, method: str = "linear") -> np.ndarray:
    """Running r.m.s. of a weighted signal (ISO 2631-1 eq. 2 / ISO 8041).

    Parameters
    ----------
    weighted_mps2 : array_like
        Weighted acceleration, time along the last axis.
    fs_hz : float
        Sample rate.
    tau_s : float
        Integration time (1 s in ISO 2631-1).
    method : {"linear", "exponential"}
        ``"linear"``: rectangular window of ``round(tau·fs)`` samples, only full
        windows (output length ``n - m + 1``), via cumulative sums.
        ``"exponential"``: ``y[n] = β y[n-1] + (1 - β) a²[n]``, β = exp(-1/(τ fs)),
        started from zero (output length ``n``), via ``scipy.signal.lfilter``.

    Returns
    -------
    ndarray

    Raises
    ------
    InputError
        If the signal is shorter than the window (linear), or bad arguments.
    """
    a = _as_signal(weighted_mps2)
    fs = _check_rate(fs_hz)
    if not (tau_s > 0):
        raise InputError(f"running r.m.s.: tau {tau_s!r} s must be positive")
    return _running_rms(a, fs, tau_s, method)


def _running_rms(a: np.ndarray, fs: float, tau_s: float, method: str) -> np.ndarray:
    sq = a * a
    if method == "linear":
        m = int(round(tau_s * fs))
        n = a.shape[-1]
        if m < 1 or n < m:
            raise InputError(
                f"signal: {n} samples ({n / fs:g} s) is shorter than the {tau_s:g} s running r.m.s. window")
        # Cumulative sum (float64) with a leading zero; window sums are differences.  The
        # rounding error is ~1e-16 of the total, far below any window of a real record.
        c = np.cumsum(sq, axis=-1)
        c = np.concatenate([np.zeros(c.shape[:-1] + (1,)), c], axis=-1)
        window = c[..., m:] - c[..., :-m]
        return np.sqrt(np.maximum(window, 0.0) / m)
    if method == "exponential":
        beta = math.exp(-1.0 / (tau_s * fs))
        y = lfilter([1.0 - beta], [1.0, -beta], sq, axis=-1)
        return np.sqrt(np.maximum(y, 0.0))
    raise InputError(f"running r.m.s.: unknown method {method!r} (valid: linear, exponential)")


def mtvv(weighted_mps2, fs_hz: float, tau_s: float = RUNNING_RMS_WINDOW_S, method: str = "linear"):
    """Maximum transient vibration value: max of the running r.m.s.

    Parameters
    ----------
    weighted_mps2 : array_like
    fs_hz : float
    tau_s : float
    method : {"linear", "exponential"}

    Returns
    -------
    float or ndarray
        In m/s².
    """
    out = np.max(running_rms(weighted_mps2, fs_hz, tau_s, method), axis=-1)
    return float(out) if np.ndim(out) == 0 else out


def vibration_dose_value(weighted_mps2, fs_hz: float):
    """VDV = (∫ aw⁴ dt)^¼ (rectangle rule), m/s^1.75.

    Parameters
    ----------
    weighted_mps2 : array_like
        Weighted acceleration, time along the last axis.
    fs_hz : float

    Returns
    -------
    float or ndarray
    """
    out = _vdv(_as_signal(weighted_mps2), _check_rate(fs_hz))
    return float(out) if np.ndim(out) == 0 else out


def crest_factor(weighted_mps2):
    """Crest factor max|aw(t)| / aw along the last axis.

    Parameters
    ----------
    weighted_mps2 : array_like

    Returns
    -------
    float or ndarray
        ``nan`` where the r.m.s. is zero.
    """
    a = _as_signal(weighted_mps2)
    out = _crest(a, _rms(a))
    return float(out) if np.ndim(out) == 0 else out


# ---------------------------------------------------------------------------
# Health, comfort, exposure
# ---------------------------------------------------------------------------

def health_factor(axis: str) -> float:
    """ISO 2631-1 health multiplying factor for an axis (x, y: 1.4; z: 1).

    Parameters
    ----------
    axis : {"x", "y", "z"}

    Returns
    -------
    float
    """
    key = str(axis).strip().lower()
    if key not in HEALTH_FACTORS:
        raise InputError(f"axis: unknown axis {axis!r} (valid: x, y, z)")
    return HEALTH_FACTORS[key]


def vector_sum(awx_mps2, awy_mps2, awz_mps2, factors: tuple[float, float, float] = (1.4, 1.4, 1.0)):
    """Vibration total value ``av = sqrt(Σ (k_i aw_i)²)`` (ISO 2631-1 eq. 10).

    Parameters
    ----------
    awx_mps2, awy_mps2, awz_mps2 : float or array_like
        Weighted r.m.s. per axis.
    factors : tuple of 3 floats
        Multiplying factors (health by default: 1.4, 1.4, 1).

    Returns
    -------
    float or ndarray
    """
    kx, ky, kz = factors
    out = np.sqrt((kx * np.asarray(awx_mps2)) ** 2 + (ky * np.asarray(awy_mps2)) ** 2
                  + (kz * np.asarray(awz_mps2)) ** 2)
    return float(out) if np.ndim(out) == 0 else out


def comfort_labels(aw_mps2: float) -> tuple[str, ...]:
    """Every ISO 2631-1 comfort range containing ``aw_mps2`` (ranges overlap).

    Parameters
    ----------
    aw_mps2 : float

    Returns
    -------
    tuple of str
        Lower bound inclusive, upper bound exclusive ("< 0.315" is not uncomfortable).
    """
    a = float(aw_mps2)
    return tuple(label for label, lo, hi in COMFORT_RANGES_MPS2 if lo <= a < hi)


# Overlaps split at their geometric means; the first boundary is 0.315 (no overlap).
_COMFORT_BOUNDARIES = (0.315, math.sqrt(0.5 * 0.63), math.sqrt(0.8 * 1.0),
                       math.sqrt(1.25 * 1.6), math.sqrt(2.0 * 2.5))


def comfort_category(aw_mps2: float) -> str:
    """One comfort label: the overlapping ranges split at the geometric mean of each overlap.

    Parameters
    ----------
    aw_mps2 : float

    Returns
    -------
    str
        Boundaries 0.315, 0.561, 0.894, 1.414, 2.236 m/s²; a value on a
        boundary goes to the higher category.
    """
    a = float(aw_mps2)
    index = int(np.searchsorted(_COMFORT_BOUNDARIES, a, side="right"))
    return COMFORT_RANGES_MPS2[index][0]


def daily_exposure_a8(aw_mps2, exposure_duration_s: float, k: float = 1.0):
    """A(8) = k aw sqrt(T_exp / 8 h).

    Parameters
    ----------
    aw_mps2 : float or array_like
    exposure_duration_s : float
        Daily exposure duration.
    k : float
        Multiplying factor (1.4 for x, y).

    Returns
    -------
    float or ndarray
    """
    out = k * np.asarray(aw_mps2) * np.sqrt(exposure_duration_s / REFERENCE_DURATION_S)
    return float(out) if np.ndim(out) == 0 else out


def daily_exposure_vdv(vdv_mps175, measurement_duration_s: float, exposure_duration_s: float,
                       k: float = 1.0):
    """Daily VDV = k VDV (T_exp / T_meas)^¼ (2002/44/EC, ISO 2631-1 6.3.2).

    Parameters
    ----------
    vdv_mps175 : float or array_like
    measurement_duration_s, exposure_duration_s : float
    k : float

    Returns
    -------
    float or ndarray
    """
    out = k * np.asarray(vdv_mps175) * (exposure_duration_s / measurement_duration_s) ** 0.25
    return float(out) if np.ndim(out) == 0 else out


def exposure_status(value: float, action: float, limit: float) -> str:
    """Compare with an action and a limit value.

    Returns
    -------
    str
        ``"below action value"``, ``"above action value"`` (> action) or
        ``"above limit value"`` (> limit).
    """
    if value > limit:
        return "above limit value"
    if value > action:
        return "above action value"
    return "below action value"


# ---------------------------------------------------------------------------
# Top level
# ---------------------------------------------------------------------------

def evaluate_weighted(weighted_mps2, fs_hz: float, weighting: str = "Wk", axis: str = "z",
                      exposure_duration_s: float | None = None, tau_s: float = RUNNING_RMS_WINDOW_S):
    """Evaluate an already frequency-weighted signal (see :func:`evaluate_acceleration`)."""
    aw_sig = _as_signal(weighted_mps2)
    fs = _check_rate(fs_hz)
    k = health_factor(axis)
    n = aw_sig.shape[-1]
    duration = n / fs
    if n < int(round(tau_s * fs)):
        raise InputError(
            f"signal: {n} samples ({duration:g} s) is shorter than the {tau_s:g} s running r.m.s. window")
    t_exp = duration if exposure_duration_s is None else float(exposure_duration_s)
    if not (math.isfinite(t_exp) and t_exp > 0):
        raise InputError(f"exposure duration: {exposure_duration_s!r} s must be positive")

    # The cores of the tested helpers (rms, vibration_dose_value, mtvv, crest_factor),
    # on the signal validated once above.
    aw = _rms(aw_sig)
    vdv = _vdv(aw_sig, fs)
    peak = np.max(np.abs(aw_sig), axis=-1)
    mt = np.max(_running_rms(aw_sig, fs, tau_s, "linear"), axis=-1)
    mt_exp = np.max(_running_rms(aw_sig, fs, tau_s, "exponential"), axis=-1)
    cf = _crest(aw_sig, aw)
    with np.errstate(invalid="ignore", divide="ignore"):
        safe = np.where(aw > 0, aw, np.nan)
        mratio = mt / safe
        vratio = vdv / (safe * duration ** 0.25)
    a8 = np.asarray(daily_exposure_a8(aw, t_exp, k))
    vdv_exp = np.asarray(daily_exposure_vdv(vdv, duration, t_exp, k))
    name = get_weighting(weighting).name

    def one(i) -> VibrationEvaluation:
        g = (lambda v: float(v[i])) if aw.ndim else (lambda v: float(v))
        awi = g(aw)
        return VibrationEvaluation(
            weighting=name, axis=str(axis).lower(), fs_hz=fs, duration_s=duration,
            aw_mps2=awi, vdv_mps175=g(vdv), mtvv_mps2=g(mt), mtvv_exponential_mps2=g(mt_exp),
            peak_mps2=g(peak), crest_factor=g(cf), mtvv_ratio=g(mratio), vdv_ratio=g(vratio),
            additional_methods_needed=bool(g(mratio) > MTVV_RATIO_THRESHOLD
                                           or g(vratio) > VDV_RATIO_THRESHOLD),
            crest_factor_above_9=bool(g(cf) > CREST_FACTOR_THRESHOLD),
            health_factor=k, health_aw_mps2=k * awi,
            comfort=comfort_category(awi), comfort_labels=comfort_labels(awi),
            exposure_duration_s=t_exp, a8_mps2=g(a8),
            a8_status=exposure_status(g(a8), EXPOSURE_ACTION_A8_MPS2, EXPOSURE_LIMIT_A8_MPS2),
            vdv_exposure_mps175=g(vdv_exp),
            vdv_status=exposure_status(g(vdv_exp), EXPOSURE_ACTION_VDV_MPS175,
                                       EXPOSURE_LIMIT_VDV_MPS175),
        )

    if aw.ndim == 0:
        return one(0)
    flat_shape = aw.shape
    return [one(np.unravel_index(i, flat_shape)) for i in range(aw.size)]


def evaluate_acceleration(signal_mps2, fs_hz: float, weighting: str = "Wk", axis: str = "z",
                          exposure_duration_s: float | None = None, tau_s: float = RUNNING_RMS_WINDOW_S,
                          method: str = "fft"):
    """Weight and evaluate a sampled acceleration signal after ISO 2631-1.

    Parameters
    ----------
    signal_mps2 : array_like
        Unweighted acceleration in m/s².  1-D, or 2-D (n_signals × n_samples)
        for a batch: filtering and metrics are vectorised along the sample axis.
    fs_hz : float
        Sample rate in Hz.
    weighting : str
        ``"Wk"`` (default), ``"Wd"``, ``"Wf"``, ``"Wc"``, ``"We"``, ``"Wj"``,
        ``"Wb"``, ``"Wm"``.
    axis : {"x", "y", "z"}
        Selects the health multiplying factor (1.4, 1.4, 1).
    exposure_duration_s : float, optional
        Daily exposure duration for A(8) and the daily VDV; default: the
        measurement duration.
    tau_s : float
        Running r.m.s. integration time (1 s).
    method : {"fft", "iir"}
        Digital weighting method (see :mod:`workbench.iso.weighting`).

    Returns
    -------
    VibrationEvaluation or list of VibrationEvaluation
        One per row for a 2-D input.

    Raises
    ------
    InputError
        Unknown weighting or axis, sample rate too low, signal shorter than
        the running r.m.s. window, NaN/inf samples.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(20000) / 1000.0
    >>> ev = evaluate_acceleration(np.sin(2 * np.pi * 5 * t), 1000.0)
    >>> round(ev.aw_mps2, 3)   # |Wk(5 Hz)|/sqrt(2) = 0.7345, less the start-up transient
    0.734
    """
    x = _as_signal(signal_mps2)
    fs = _check_rate(fs_hz)
    health_factor(axis)  # validate before the expensive part
    n = x.shape[-1]
    if n < int(round(tau_s * fs)):
        raise InputError(
            f"signal: {n} samples ({n / fs:g} s) is shorter than the {tau_s:g} s running r.m.s. window")
    weighted = apply_weighting(x, fs, weighting, method=method)
    return evaluate_weighted(weighted, fs, weighting, axis, exposure_duration_s, tau_s)


def seat_effective_amplitude_transmissibility(seat_mps2, floor_mps2, fs_hz: float,
                                              weighting: str = "Wk", axis: str = "z",
                                              tau_s: float = RUNNING_RMS_WINDOW_S,
                                              method: str = "fft") -> SeatTransmissibility:
    """SEAT after ISO 10326-1: weighted seat-pan over weighted floor vibration.

    Parameters
    ----------
    seat_mps2, floor_mps2 : array_like
        Seat-pan and floor acceleration (m/s²), same length and sample rate.
    fs_hz : float
    weighting : str
        Weighting for both (Wk for vertical, Wd for horizontal).
    axis : str
    tau_s : float
    method : {"fft", "iir"}

    Returns
    -------
    SeatTransmissibility

    Raises
    ------
    InputError
        Different lengths, zero floor vibration, or any error of
        :func:`evaluate_acceleration`.
    """
    seat = _as_signal(seat_mps2, "seat signal")
    floor = _as_signal(floor_mps2, "floor signal")
    if seat.shape != floor.shape or seat.ndim != 1:
        raise InputError(f"SEAT: seat and floor signals must be 1-D of equal length "
                         f"(got {seat.shape} and {floor.shape})")
    ev_seat = evaluate_acceleration(seat, fs_hz, weighting, axis, tau_s=tau_s, method=method)
    ev_floor = evaluate_acceleration(floor, fs_hz, weighting, axis, tau_s=tau_s, method=method)
    if not ev_floor.aw_mps2 > 0:
        raise InputError("SEAT: floor signal has zero weighted vibration")
    ratio_rms = ev_seat.aw_mps2 / ev_floor.aw_mps2
    ratio_vdv = ev_seat.vdv_mps175 / ev_floor.vdv_mps175
    return SeatTransmissibility(weighting=ev_seat.weighting, seat_rms=ratio_rms, seat_vdv=ratio_vdv,
                                seat_rms_percent=100.0 * ratio_rms,
                                seat_vdv_percent=100.0 * ratio_vdv,
                                seat=ev_seat, floor=ev_floor)
