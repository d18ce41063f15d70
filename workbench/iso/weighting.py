"""ISO 2631-1 frequency weightings (as defined in ISO 8041): Wk, Wd, Wf, Wc, We, Wj, Wb, Wm.

Each weighting is the product of four analog sections and a gain,
``H = Hh·Hl·Ht·Hs·K`` with ``s = j2πf`` and ``ωi = 2πfi``:

* band-limiting high-pass ``Hh = s²/(s² + √2 ω1 s + ω1²)``
* band-limiting low-pass ``Hl = ω2²/(s² + √2 ω2 s + ω2²)``
* acceleration–velocity transition ``Ht = (1 + s/ω3)/(1 + s/(Q4 ω4) + s²/ω4²)``
* upward step ``Hs = (ω5/ω6)²·(1 + s/(Q5 ω5) + s²/ω5²)/(1 + s/(Q6 ω6) + s²/ω6²)``

A parameter of ``inf`` removes its term.  The analog definition is the
reference: the tables of weighting factors printed in ISO 2631-1 are rounded
to three figures and published transcriptions contain misprints.

Digital filtering of sampled signals
------------------------------------
:func:`apply_weighting` offers two methods.

``method="fft"`` (default)
    Frequency-domain filtering: the zero-padded signal's real FFT is multiplied
    by the analog response ``H(j2πf)`` at every bin and transformed back.  The
    padding (``ln(1e9)/σmin`` seconds, ``σmin`` the slowest pole decay rate of
    the analog filter, at least 1 s) lets the impulse response die out, so the
    result is the linear (causal) convolution of the signal with the analog
    filter's response up to the bandwidth ``fs/2``.  Measured steady-state gain
    error for sines at every one-third-octave frequency from 0.5 Hz to fs/5,
    every weighting, fs = 200, 400, 1000 and 2000 Hz: at most 0.005 % (Wj at
    200 Hz; typically 1e-5 %), reproduced by
    ``python3 -m workbench.iso.weighting``.  The cost is two FFTs of the
    padded length; the whole record must be in memory.

``method="iir"``
    A causal cascade of second-order sections (:class:`WeightingFilter`) for
    streaming use and for the discrete state-space form
    (:func:`weighting_ss`).  The band-limiting high-pass is transformed
    bilinearly with prewarping at f1 (its corner is far below Nyquist, so
    warping is negligible).  Every other section keeps its analog poles mapped
    exactly (``z = exp(sT)``) and gets the second-order numerator whose
    magnitude best fits the analog magnitude in a relative least-squares sense
    on a logarithmic grid from f1/2 to fs/4 (a "magnitude-matched" design;
    the plain bilinear transform of Wk is off by 14.5 % at fs/5 for fs = 200 Hz
    and 35 % for 2 kHz, because the a-v transition and the 100 Hz low-pass
    are frequency-warped).  The upward step, flat above its poles, is bilinear too when
    its poles are below fs/40.  Measured magnitude error at one-third-octave
    frequencies from 0.5 Hz to fs/5 for fs = 200, 400, 1000, 2000 Hz: at most
    0.17 % for every weighting.  Its phase is minimum-phase for the digital
    band only, not the analog phase: near fs/5 it differs by up to 60° at
    fs = 200 Hz (16° at 1 kHz), where the weighting is already small; this
    changes peak values and VDV of broadband signals slightly, so the
    evaluation uses ``"fft"``.

The lowest sample rate accepted is twice the band-limiting low-pass corner
``f2`` (200 Hz for all weightings but Wf, 1.26 Hz for Wf); below it the
weighting's own band is not represented.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import control
import numpy as np
import scipy.fft as sfft
import scipy.signal as sg

from workbench.errors import InputError
from workbench.validation import positive_number

__all__ = [
    "WeightingParameters",
    "WEIGHTINGS",
    "WEIGHTING_NAMES",
    "get_weighting",
    "minimum_sample_rate_hz",
    "weighting_sections",
    "weighting_tf",
    "weighting_ss",
    "weighting_response",
    "weighting_magnitude",
    "WeightingFilter",
    "design_weighting_filter",
    "apply_weighting",
    "one_third_octave_frequencies_hz",
    "digital_weighting_error",
]

INF = math.inf


@dataclass(frozen=True)
class WeightingParameters:
    """Parameters of one ISO 8041 frequency weighting (frequencies in Hz)."""

    name: str
    """Weighting name, e.g. ``"Wk"``."""
    f1_hz: float
    """Corner of the band-limiting high-pass (Q = 1/√2)."""
    f2_hz: float
    """Corner of the band-limiting low-pass (Q = 1/√2)."""
    f3_hz: float
    """Zero of the acceleration–velocity transition; ``inf`` removes it."""
    f4_hz: float
    """Pole pair of the acceleration–velocity transition; ``inf`` removes it."""
    q4: float
    """Quality factor of the f4 pole pair."""
    f5_hz: float
    """Zero pair of the upward step; ``inf`` removes it."""
    q5: float
    """Quality factor of the f5 zero pair."""
    f6_hz: float
    """Pole pair of the upward step; ``inf`` removes it."""
    q6: float
    """Quality factor of the f6 pole pair."""
    k: float
    """Overall gain K."""
    use: str = field(default="", compare=False)
    """What ISO 2631-1 uses the weighting for."""


# ISO 8041 / ISO 2631-1 parameters (the table; cross-checked against the
# ISO 8041 table reproduced in the Larson Davis HVM200 reference manual, Table 3.1).
# Wm: f1 = 10**-0.1 Hz and f3 = f4 = 1/(0.028·2π) Hz exactly, as in ISO 8041.
WEIGHTINGS: dict[str, WeightingParameters] = {
    p.name: p
    for p in (
        WeightingParameters("Wk", 0.4, 100.0, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91, 1.0,
                            "z-axis seat surface, health/comfort/perception"),
        WeightingParameters("Wd", 0.4, 100.0, 2.0, 2.0, 0.63, INF, 1.0, INF, 1.0, 1.0,
                            "x- and y-axis seat surface, health/comfort/perception"),
        WeightingParameters("Wc", 0.4, 100.0, 8.0, 8.0, 0.63, INF, 1.0, INF, 1.0, 1.0,
                            "x-axis seat-back"),
        WeightingParameters("We", 0.4, 100.0, 1.0, 1.0, 0.63, INF, 1.0, INF, 1.0, 1.0,
                            "rotational vibration, seat surface"),
        WeightingParameters("Wj", 0.4, 100.0, INF, INF, 1.0, 3.75, 0.91, 5.32, 0.91, 1.0,
                            "vertical recumbent, under the head"),
        WeightingParameters("Wf", 0.08, 0.63, INF, 0.25, 0.86, 0.0625, 0.80, 0.10, 0.80, 1.0,
                            "motion sickness, z-axis"),
        WeightingParameters("Wb", 0.4, 100.0, 16.0, 16.0, 0.55, 2.5, 0.9, 4.0, 0.95, 1.024,
                            "z-axis, rail vehicles (ISO 2631-4)"),
        WeightingParameters("Wm", 10.0 ** -0.1, 100.0, 1.0 / (0.028 * 2.0 * math.pi),
                            1.0 / (0.028 * 2.0 * math.pi), 0.5, INF, 1.0, INF, 1.0, 1.0,
                            "building vibration, all axes (ISO 2631-2)"),
    )
}

WEIGHTING_NAMES: tuple[str, ...] = tuple(WEIGHTINGS)


def get_weighting(name: str | WeightingParameters) -> WeightingParameters:
    """Look up a weighting by name (case-sensitive first, then case-insensitive).

    Parameters
    ----------
    name : str or WeightingParameters
        ``"Wk"``, ``"Wd"``, ... or a parameter set (returned as is).

    Returns
    -------
    WeightingParameters

    Raises
    ------
    InputError
        If the name is not one of :data:`WEIGHTING_NAMES`.
    """
    if isinstance(name, WeightingParameters):
        return name
    if isinstance(name, str):
        if name in WEIGHTINGS:
            return WEIGHTINGS[name]
        for key, value in WEIGHTINGS.items():
            if key.lower() == name.strip().lower():
                return value
    raise InputError(f"weighting: unknown weighting {name!r} (valid: {', '.join(WEIGHTING_NAMES)})")


def minimum_sample_rate_hz(name: str | WeightingParameters) -> float:
    """Lowest sample rate accepted for a weighting: twice its low-pass corner f2.

    Parameters
    ----------
    name : str or WeightingParameters

    Returns
    -------
    float
        ``2·f2`` in Hz (200 Hz for all but Wf, 1.26 Hz for Wf).
    """
    return 2.0 * get_weighting(name).f2_hz


def _check_fs(p: WeightingParameters, fs_hz: float) -> float:
    fs = positive_number("sample rate", "fs_hz", fs_hz, "Hz")
    need = 2.0 * p.f2_hz
    if fs < need * (1 - 1e-9):
        raise InputError(
            f"sample rate: {fs:g} Hz is too low for {p.name}: need at least {need:g} Hz "
            f"(twice its {p.f2_hz:g} Hz band limit)")
    return fs


# ---------------------------------------------------------------------------
# Analog definition
# ---------------------------------------------------------------------------

def weighting_sections(name: str | WeightingParameters) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """The analog sections of a weighting as polynomials in ``s`` (descending powers).

    Parameters
    ----------
    name : str or WeightingParameters

    Returns
    -------
    list of (label, num, den)
        ``label`` is one of ``"highpass"``, ``"lowpass"``, ``"transition"``,
        ``"step"``; terms removed by an infinite parameter are left out, so a
        section whose numerator and denominator are both 1 is omitted.  The
        gain K is folded into the first section.
    """
    p = get_weighting(name)
    w = lambda f: 2.0 * math.pi * f  # noqa: E731 - tiny local helper
    sections: list[tuple[str, np.ndarray, np.ndarray]] = []
    w1, w2 = w(p.f1_hz), w(p.f2_hz)
    sections.append(("highpass", np.array([1.0, 0.0, 0.0]),
                     np.array([1.0, math.sqrt(2.0) * w1, w1 * w1])))
    sections.append(("lowpass", np.array([w2 * w2]),
                     np.array([1.0, math.sqrt(2.0) * w2, w2 * w2])))
    # a-v transition: (1 + s/w3) / (1 + s/(Q4 w4) + s²/w4²)
    num_t = np.array([1.0]) if math.isinf(p.f3_hz) else np.array([1.0 / w(p.f3_hz), 1.0])
    if math.isinf(p.f4_hz):
        den_t = np.array([1.0])
    else:
        w4 = w(p.f4_hz)
        den_t = np.array([1.0 / (w4 * w4), 1.0 / (p.q4 * w4), 1.0])
    if len(num_t) > 1 or len(den_t) > 1:
        sections.append(("transition", num_t, den_t))
    # upward step: (w5/w6)² (1 + s/(Q5 w5) + s²/w5²) / (1 + s/(Q6 w6) + s²/w6²)
    if not (math.isinf(p.f5_hz) and math.isinf(p.f6_hz)):
        if math.isinf(p.f5_hz) or math.isinf(p.f6_hz):
            raise InputError(f"weighting {p.name}: f5 and f6 must both be finite or both infinite")
        w5, w6 = w(p.f5_hz), w(p.f6_hz)
        num_s = np.array([1.0 / (w5 * w5), 1.0 / (p.q5 * w5), 1.0]) * (w5 / w6) ** 2
        den_s = np.array([1.0 / (w6 * w6), 1.0 / (p.q6 * w6), 1.0])
        sections.append(("step", num_s, den_s))
    label, num0, den0 = sections[0]
    sections[0] = (label, num0 * p.k, den0)
    return sections


def weighting_response(name: str | WeightingParameters, frequency_hz) -> np.ndarray:
    """Complex analog response ``H(j2πf)`` from the defining formula.

    Parameters
    ----------
    name : str or WeightingParameters
    frequency_hz : array_like
        Frequencies in Hz (any shape, >= 0).

    Returns
    -------
    ndarray of complex
        Same shape as ``frequency_hz``.
    """
    p = get_weighting(name)
    f = np.asarray(frequency_hz, dtype=float)
    s = 2j * np.pi * f
    w = lambda x: 2.0 * np.pi * x  # noqa: E731
    w1, w2 = w(p.f1_hz), w(p.f2_hz)
    h = s * s / (s * s + np.sqrt(2.0) * w1 * s + w1 * w1)
    h = h * (w2 * w2 / (s * s + np.sqrt(2.0) * w2 * s + w2 * w2))
    num = 1.0 if math.isinf(p.f3_hz) else 1.0 + s / w(p.f3_hz)
    den = 1.0 if math.isinf(p.f4_hz) else 1.0 + s / (p.q4 * w(p.f4_hz)) + s * s / w(p.f4_hz) ** 2
    h = h * num / den
    if not math.isinf(p.f5_hz):
        w5, w6 = w(p.f5_hz), w(p.f6_hz)
        h = h * (w5 / w6) ** 2 * (1.0 + s / (p.q5 * w5) + s * s / (w5 * w5)) \
            / (1.0 + s / (p.q6 * w6) + s * s / (w6 * w6))
    return h * p.k


def weighting_magnitude(name: str | WeightingParameters, frequency_hz) -> np.ndarray:
    """Magnitude ``|H(j2πf)|`` of a weighting (vectorised).

    Parameters
    ----------
    name : str or WeightingParameters
    frequency_hz : array_like
        Frequencies in Hz.

    Returns
    -------
    ndarray
        Weighting factor (dimensionless), same shape as ``frequency_hz``.

    Examples
    --------
    >>> round(float(weighting_magnitude("Wk", 5.0)), 4)
    1.0388
    """
    return np.abs(weighting_response(name, frequency_hz))


def weighting_tf(name: str | WeightingParameters) -> control.TransferFunction:
    """The weighting as a continuous-time python-control transfer function.

    Parameters
    ----------
    name : str or WeightingParameters

    Returns
    -------
    control.TransferFunction
        SISO, acceleration in, weighted acceleration out (same units).  Its
        frequency response equals :func:`weighting_response`.  For a state
        space use ``control.ss(weighting_tf(name))`` or :func:`weighting_ss`.
    """
    num, den = np.array([1.0]), np.array([1.0])
    for _, b, a in weighting_sections(name):
        num, den = np.polymul(num, b), np.polymul(den, a)
    # Normalise to a monic denominator for a well-scaled realisation.
    return control.tf(num / den[0], den / den[0])


def weighting_ss(name: str | WeightingParameters, fs_hz: float | None = None) -> control.StateSpace:
    """The weighting as a python-control state-space system.

    Parameters
    ----------
    name : str or WeightingParameters
    fs_hz : float, optional
        ``None`` gives the continuous-time system (a series connection of the
        analog sections, better conditioned than one high-order polynomial).
        A sample rate gives the discrete-time IIR filter of
        :func:`design_weighting_filter` with ``dt = 1/fs_hz``.

    Returns
    -------
    control.StateSpace
    """
    if fs_hz is None:
        sys = None
        for _, b, a in weighting_sections(name):
            part = control.ss(control.tf(b / a[0], a / a[0]))
            sys = part if sys is None else control.series(sys, part)
        return sys
    filt = design_weighting_filter(name, fs_hz)
    sys = None
    for row in filt.sos:
        part = control.ss(control.tf(row[:3], row[3:], 1.0 / filt.fs_hz))
        sys = part if sys is None else control.series(sys, part)
    return sys


# ---------------------------------------------------------------------------
# Causal IIR design
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class WeightingFilter:
    """A causal digital weighting filter (cascade of second-order sections)."""

    name: str
    """Weighting name."""
    fs_hz: float
    """Sample rate the filter was designed for."""
    sos: np.ndarray
    """Second-order sections, shape (n, 6), scipy ``sosfilt`` layout."""

    def apply(self, signal, axis: int = -1) -> np.ndarray:
        """Filter ``signal`` along ``axis`` (zero initial state)."""
        return sg.sosfilt(self.sos, np.asarray(signal, dtype=float), axis=axis)

    def magnitude(self, frequency_hz) -> np.ndarray:
        """Magnitude of the digital filter at ``frequency_hz``."""
        f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
        _, h = sg.sosfreqz(self.sos, worN=f, fs=self.fs_hz)
        return np.abs(h).reshape(np.shape(frequency_hz))


def _poly_on_circle(coeffs: np.ndarray, wd: np.ndarray) -> np.ndarray:
    """Evaluate sum_k c_k e^{-j k w} (coefficients in powers of z^-1)."""
    return np.exp(-1j * np.outer(wd, np.arange(len(coeffs)))) @ coeffs


def _matched_section(num: np.ndarray, den: np.ndarray, fs: float, fmin: float, fmax: float):
    """Poles mapped by z = exp(sT); 2nd-order numerator fitted to |H| (relative LS)."""
    poles = np.roots(den)
    ad = np.real(np.poly(np.exp(poles / fs)))
    ad = np.concatenate([ad, np.zeros(3 - len(ad))])
    fg = np.geomspace(fmin, fmax, 600)
    wd = 2.0 * np.pi * fg / fs
    target = np.abs(np.polyval(num, 2j * np.pi * fg) / np.polyval(den, 2j * np.pi * fg)) ** 2
    t = target * np.abs(_poly_on_circle(ad, wd)) ** 2          # = |B(e^jw)|² wanted
    # |B|² = c0 + 2 c1 cos w + 2 c2 cos 2w: linear in c.  Relative error weighting
    # (divide rows by t) because the 1 % criterion is relative.
    phi = np.stack([np.ones_like(wd), 2.0 * np.cos(wd), 2.0 * np.cos(2.0 * wd)], axis=1)
    c, *_ = np.linalg.lstsq(phi / t[:, None], np.ones_like(wd), rcond=None)
    # Spectral factorisation: roots of z²·B(z)B(1/z) come in pairs (r, 1/r); keep |r| <= 1
    # (minimum phase, like every analog section here).
    roots = np.roots([c[2], c[1], c[0], c[1], c[2]])
    roots = roots[np.argsort(np.abs(roots))][:2]
    bd = np.real(np.poly(roots))
    gain = math.sqrt(float(np.median(t / np.abs(_poly_on_circle(bd, wd)) ** 2)))
    return np.concatenate([gain * bd, ad])


@lru_cache(maxsize=128)
def _design_sos(name: str, fs: float) -> np.ndarray:
    p = WEIGHTINGS[name]
    rows = []
    for label, b, a in weighting_sections(p):
        f_pole = float(np.max(np.abs(np.roots(a)))) / (2.0 * math.pi) if len(a) > 1 else 0.0
        if label == "highpass" or (label == "step" and f_pole < fs / 40.0):
            # Bilinear with prewarping at the section's pole frequency, for sections that
            # are flat above their pole frequency (the band-limiting high-pass, with its
            # exact double zero at DC, and the upward step when far below Nyquist): there
            # frequency warping changes nothing.  Sections that roll off (low-pass, a-v
            # transition) are warped by ~15 % at fs/5 whatever fs, so they are matched.
            wp = 2.0 * math.pi * f_pole
            c = wp / math.tan(wp / (2.0 * fs))   # s = c (z - 1)/(z + 1)
            bd, ad = sg.bilinear(b, a, fs=c / 2.0)
            bd = np.concatenate([np.zeros(3 - len(bd)), bd]) if len(bd) < 3 else bd
            ad = np.concatenate([np.zeros(3 - len(ad)), ad]) if len(ad) < 3 else ad
            rows.append(np.concatenate([bd, ad]) / ad[0])
        else:
            row = _matched_section(b, a, fs, 0.5 * p.f1_hz, 0.25 * fs)
            rows.append(row / row[3])
    return np.array(rows)


def design_weighting_filter(name: str | WeightingParameters, fs_hz: float) -> WeightingFilter:
    """Design the causal IIR weighting filter for a sample rate.

    Parameters
    ----------
    name : str
        Weighting name.
    fs_hz : float
        Sample rate in Hz, at least :func:`minimum_sample_rate_hz`.

    Returns
    -------
    WeightingFilter

    Raises
    ------
    InputError
        Unknown weighting or sample rate too low.
    """
    p = get_weighting(name)
    fs = _check_fs(p, fs_hz)
    if p is not WEIGHTINGS.get(p.name):
        raise InputError(f"weighting {p.name}: IIR design needs one of {', '.join(WEIGHTING_NAMES)}")
    return WeightingFilter(p.name, fs, _design_sos(p.name, fs).copy())


# ---------------------------------------------------------------------------
# Frequency-domain filter
# ---------------------------------------------------------------------------

def _padding_samples(p: WeightingParameters, fs: float) -> int:
    # Slowest decay rate among the analog poles: the impulse response has decayed
    # by 1e-9 after ln(1e9)/sigma_min seconds.
    sigma = min(float(np.min(-np.real(np.roots(a)))) for _, _, a in weighting_sections(p) if len(a) > 1)
    return int(math.ceil(max(1.0, math.log(1e9) / sigma) * fs))


def _apply_fft(x: np.ndarray, p: WeightingParameters, fs: float) -> np.ndarray:
    n = x.shape[-1]
    nfft = sfft.next_fast_len(n + _padding_samples(p, fs), real=True)
    spectrum = sfft.rfft(x, n=nfft, axis=-1)
    h = weighting_response(p, sfft.rfftfreq(nfft, d=1.0 / fs))
    spectrum *= h
    return sfft.irfft(spectrum, n=nfft, axis=-1)[..., :n]


def apply_weighting(signal_mps2, fs_hz: float, name: str | WeightingParameters = "Wk",
                    method: str = "fft") -> np.ndarray:
    """Frequency-weight a sampled acceleration signal.

    Parameters
    ----------
    signal_mps2 : array_like
        Acceleration samples in m/s² (or rad/s² for We); 1-D, or N-D with time
        along the last axis (each row filtered independently).
    fs_hz : float
        Sample rate in Hz.
    name : str
        Weighting name (default ``"Wk"``).
    method : {"fft", "iir"}
        ``"fft"``: frequency-domain, exact analog response at every FFT bin
        (default).  ``"iir"``: causal SOS cascade from
        :func:`design_weighting_filter`.  See the module docstring for the
        measured errors.

    Returns
    -------
    ndarray
        Weighted signal, same shape as the input, zero initial conditions.

    Raises
    ------
    InputError
        Unknown weighting or method, sample rate too low, empty or non-finite signal.
    """
    p = get_weighting(name)
    fs = _check_fs(p, fs_hz)
    x = np.asarray(signal_mps2, dtype=float)
    if x.ndim == 0 or x.shape[-1] == 0:
        raise InputError("signal: empty")
    if not np.all(np.isfinite(x)):
        raise InputError("signal: contains NaN or infinite values")
    if method == "fft":
        return _apply_fft(x, p, fs)
    if method == "iir":
        return design_weighting_filter(p, fs).apply(x)
    raise InputError(f"weighting method: unknown method {method!r} (valid: fft, iir)")


# ---------------------------------------------------------------------------
# Accuracy measurement
# ---------------------------------------------------------------------------

def one_third_octave_frequencies_hz(f_low_hz: float, f_high_hz: float) -> np.ndarray:
    """Exact one-third-octave centre frequencies ``10**(n/10)`` Hz in ``[f_low, f_high]``."""
    n_lo = math.ceil(10.0 * math.log10(f_low_hz) - 1e-9)
    n_hi = math.floor(10.0 * math.log10(f_high_hz) + 1e-9)
    return 10.0 ** (np.arange(n_lo, n_hi + 1) / 10.0)


def digital_weighting_error(name: str, fs_hz: float, method: str = "fft",
                            f_low_hz: float = 0.5, f_high_hz: float | None = None,
                            duration_s: float = 40.0) -> float:
    """Largest relative magnitude error of the digital filter against the analog definition.

    The frequencies are the one-third-octave centres from ``f_low_hz`` to
    ``f_high_hz`` (default fs/5).  For ``"fft"`` the gain is measured on steady
    sines: each sine is filtered and its amplitude is fitted by least squares
    over the second half of the record, after the start-up transient.  For
    ``"iir"`` the exact frequency response of the sections is used.

    Parameters
    ----------
    name : str
    fs_hz : float
    method : {"fft", "iir"}
    f_low_hz, f_high_hz : float
    duration_s : float
        Length of the test sines (fft method).

    Returns
    -------
    float
        ``max |G_digital/|H| - 1|`` (a fraction, not percent).
    """
    f_high_hz = fs_hz / 5.0 if f_high_hz is None else f_high_hz
    freqs = one_third_octave_frequencies_hz(f_low_hz, f_high_hz)
    exact = weighting_magnitude(name, freqs)
    if method == "iir":
        got = design_weighting_filter(name, fs_hz).magnitude(freqs)
    else:
        n = int(round(duration_s * fs_hz))
        t = np.arange(n) / fs_hz
        phase = 2.0 * np.pi * freqs[:, None] * t[None, :]
        y = apply_weighting(np.sin(phase), fs_hz, name, method=method)
        half = slice(n // 2, n)
        # Fit y ≈ a sin + b cos on the steady part (both regressors per row).
        s, c = np.sin(phase[:, half]), np.cos(phase[:, half])
        yy = y[:, half]
        ss, cc, sc = (s * s).sum(1), (c * c).sum(1), (s * c).sum(1)
        ys, yc = (yy * s).sum(1), (yy * c).sum(1)
        det = ss * cc - sc * sc
        a = (ys * cc - yc * sc) / det
        b = (yc * ss - ys * sc) / det
        got = np.hypot(a, b)
    return float(np.max(np.abs(got / exact - 1.0)))


def _report() -> None:  # pragma: no cover - measurement script
    print("max relative magnitude error, one-third octaves 0.5 Hz .. fs/5")
    print(f"{'weighting':>9} {'fs_hz':>7} {'fft_%':>10} {'iir_%':>8}")
    worst = {"fft": 0.0, "iir": 0.0}
    for name in WEIGHTING_NAMES:
        for fs in (200.0, 400.0, 1000.0, 2000.0):
            if name == "Wf":
                lo = 0.5 if fs / 5 > 0.5 else 0.05
            else:
                lo = 0.5
            e_fft = digital_weighting_error(name, fs, "fft", f_low_hz=lo, duration_s=200.0 if name == "Wf" else 40.0)
            e_iir = digital_weighting_error(name, fs, "iir", f_low_hz=lo)
            worst["fft"] = max(worst["fft"], e_fft)
            worst["iir"] = max(worst["iir"], e_iir)
            print(f"{name:>9} {fs:7.0f} {100 * e_fft:10.2e} {100 * e_iir:8.3f}")
    print(f"worst: fft {100 * worst['fft']:.2e} %, iir {100 * worst['iir']:.3f} %")


if __name__ == "__main__":  # pragma: no cover
    _report()
