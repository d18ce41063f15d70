"""Standard floor (cab-floor / seat-base) excitations for seat-suspension studies.

Every generator returns an :class:`Excitation`: a time series ``acc_mps2`` at
``fs_hz`` and, for random excitations, its target one-sided PSD
(``frequency_hz``, ``psd_m2ps4_per_hz``).  Random series are seeded and
exact-PSD-shaped: each FFT bin gets the amplitude ``sqrt(G(f) N fs / 2)`` and a
uniformly random phase, so the periodogram of the whole record equals the
target at every bin and the r.m.s. equals ``sqrt(∫G df)``; the record is
periodic with period equal to its duration.  :func:`psd_check` measures the
agreement with an independent Welch estimate.

ISO 7096 input spectral classes EM1–EM9
---------------------------------------
``PSD(f) = C |HP_n(f)|² |LP_m(f)|²`` with Butterworth magnitudes
``|HP_n|² = (f/fh)^2n / (1 + (f/fh)^2n)`` and ``|LP_m|² = 1/(1 + (f/fl)^2m)``.
Source of the table: HVLab Human Response to Vibration Toolbox (ISVR,
University of Southampton), ``hvtestspectrum.m`` issue 1.1 (C. Lewis, 2009),
which cites EN ISO 7096:2000.  Verified: the filter orders and corners agree
with the same toolbox's signal generator ``hvtestsignal.m`` issue 2.1; the
r.m.s. values implied by C (band 0.89–11.22 Hz or 0.89–17.78 Hz, as there)
agree with the r.m.s. values that generator scales to within 1.2 % for
EM1–EM6, EM8, EM9; for EM7 the PSD gives 2.26 m/s² against 2.36 m/s² (4.4 %
lower).  The standard itself was not available to check.

ISO 8608 roads through a quarter-car
------------------------------------
Road classes A–H: displacement PSD ``Gd(n) = Gd(n0) (n/n0)^-2``, n0 = 0.1
cycle/m, with ``Gd(n0)`` the geometric mean of the class range
(16·4^k × 10⁻⁶ m³, k = 0 for A … 7 for H), over 0.011 ≤ n ≤ 2.83 cycle/m.
At speed v the temporal PSD is ``G(f) = Gd(f/v)/v``.  The cab-floor vertical
acceleration is the sprung-mass acceleration of a linear quarter-car with
point tyre contact (:class:`QuarterCarParameters`; defaults are typical
passenger-car values: body mode 1.3 Hz, wheel hop 11 Hz, body damping ratio
0.25 — not a measured vehicle).  Transfer function road displacement →
sprung acceleration:
``s² kt (cs s + ks) / [(ms s² + cs s + ks)(mu s² + cs s + ks + kt) − (cs s + ks)²]``.
Point contact neglects tyre enveloping, so short-wavelength input is
overestimated.

Deterministic excitations
-------------------------
Sines, swept sines (linear or logarithmic, constant acceleration amplitude,
with the stationary-phase PSD ``A²/(2(f1−f0))`` or ``A²/(2 f ln(f1/f0))`` as
target), an acceleration half-sine shock, and a bump and a pothole
(raised-cosine road profiles) driven through the quarter-car.

Shock rides
-----------
:func:`shock_ride_excitation`: a background (an ISO 7096 class, an ISO 8608
road through the quarter-car, or none) plus shocks arriving at random.  Each
shock is a half-sine of acceleration, peak ``A``, length ``T`` (``pulse_s``),
followed by a recovery of length ``Tr = RECOVERY_PULSES * T`` that brings the
floor back to rest where it started, as a cab floor returns after a slam:

``a(τ) = −b A sin(πτ/Tr) + c A sin(2πτ/Tr)``, ``0 ≤ τ ≤ Tr`` (τ from the
pulse's end).

For the continuous shape, ``b = 1/r`` and ``c = −2 (1 + r)/r²`` with
``r = Tr/T`` (10: ``b = 0.1``, ``c = −0.22``): the half-sine term takes back
the pulse's velocity change ``2AT/π``, the full-sine term its displacement.
The record's coefficients are solved on the *sampled* shape, so that the
record's piecewise-linear interpolation (how the simulator reads the floor
between samples) ends each shock with exactly zero velocity and zero
displacement (to round-off).  During a shock the floor's velocity rises to
``2AT/π``, swings back to ``−0.42 AT`` and returns to 0; its excursion peaks
at ``1.58 A T²`` (a 12 m/s², 60 ms shock: 68 mm) and returns to 0, so a ride
of shocks all upward never drifts.  The recovery's acceleration peaks at
about ``−0.29 A``.

Arrivals: the gaps between one shock's end (its recovery included) and the
next shock's start are exponential with mean ``60/rate − T − Tr``, so the
shocks never overlap and the mean rate is the asked one (a renewal process:
Poisson arrivals in the time between shocks; its count varies a little less
than a Poisson count of the same mean).  Starts are snapped to the sample
grid; a shock that would not end inside the record is dropped.  Peaks are
log-normal, median ``peak_mps2``, ``σ = peak_spread`` of ``ln A``; polarity
``"up"`` (positive floor acceleration first), ``"down"`` or ``"both"`` (each
sign with probability 1/2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.signal as sg
from scipy.integrate import trapezoid

from workbench.errors import InputError
from workbench.validation import positive_number

__all__ = [
    "Excitation",
    "Iso7096Class",
    "ISO7096_CLASSES",
    "ISO8608_CLASSES_M3",
    "QuarterCarParameters",
    "PsdCheck",
    "iso7096_psd",
    "iso7096_excitation",
    "iso8608_displacement_psd",
    "quarter_car_acceleration_response",
    "iso8608_acceleration_psd",
    "iso8608_excitation",
    "random_excitation_from_psd",
    "sine_excitation",
    "swept_sine_excitation",
    "half_sine_shock",
    "bump_excitation",
    "pothole_excitation",
    "MIN_PULSE_SAMPLES",
    "RECOVERY_PULSES",
    "SHOCK_POLARITIES",
    "ShockEvent",
    "shock_ride_excitation",
    "shock_template",
    "psd_check",
]


@dataclass(frozen=True)
class ShockEvent:
    """One shock of a floor record."""

    time_s: float
    """Onset of the shock (its pulse's start, or the tyre reaching a bump), s."""
    peak_mps2: float
    """Signed peak floor acceleration of the shock, m/s²."""


@dataclass(frozen=True)
class Excitation:
    """A generated floor acceleration time series."""

    name: str
    """Short identifier, e.g. ``"EM6"`` or ``"ISO8608-C@20mps"``."""
    time_s: np.ndarray = field(repr=False)
    """Sample times, starting at 0."""
    acc_mps2: np.ndarray = field(repr=False)
    """Vertical floor acceleration."""
    fs_hz: float
    """Sample rate."""
    frequency_hz: np.ndarray | None = field(default=None, repr=False)
    """Frequencies of the target PSD (the rFFT bins), or ``None`` if not applicable."""
    psd_m2ps4_per_hz: np.ndarray | None = field(default=None, repr=False)
    """Target one-sided acceleration PSD ((m/s²)²/Hz) at ``frequency_hz``."""
    description: str = ""
    """What was generated, with its parameters."""
    road_m: np.ndarray | None = field(default=None, repr=False)
    """Road displacement under the tyre for road-based excitations, else ``None``."""
    shocks: tuple[ShockEvent, ...] = field(default=(), repr=False)
    """The shocks of a shock ride (:func:`shock_ride_excitation`), else empty."""
    background_acc_mps2: np.ndarray | None = field(default=None, repr=False)
    """A shock ride's background alone (``acc_mps2`` less the shocks), else ``None``."""

    @property
    def duration_s(self) -> float:
        """Record length n/fs."""
        return len(self.acc_mps2) / self.fs_hz

    @property
    def target_rms_mps2(self) -> float | None:
        """r.m.s. implied by the target PSD (``None`` without one)."""
        if self.psd_m2ps4_per_hz is None:
            return None
        return float(np.sqrt(trapezoid(self.psd_m2ps4_per_hz, self.frequency_hz)))


@dataclass(frozen=True)
class Iso7096Class:
    """One ISO 7096 input spectral class: PSD = C |HP|² |LP|² (Butterworth)."""

    name: str
    """``"EM1"`` … ``"EM9"``."""
    highpass_hz: float
    """High-pass corner."""
    highpass_order: int
    """High-pass Butterworth order."""
    lowpass_hz: float
    """Low-pass corner."""
    lowpass_order: int
    """Low-pass Butterworth order."""
    c_m2ps4_per_hz: float
    """Scale C of the PSD, (m/s²)²/Hz."""
    reference_rms_mps2: float
    """r.m.s. the HVLab generator scales the test signal to (cross-check only)."""
    reference_band_hz: tuple[float, float]
    """Band of that r.m.s. (8-pole Butterworth band-pass in the toolbox)."""


ISO7096_CLASSES: dict[str, Iso7096Class] = {
    c.name: c
    for c in (
        Iso7096Class("EM1", 1.5, 4, 2.5, 4, 2.82, 1.71, (0.89, 11.22)),
        Iso7096Class("EM2", 1.5, 4, 3.0, 4, 2.72, 2.05, (0.89, 11.22)),
        Iso7096Class("EM3", 1.5, 4, 3.0, 4, 1.93, 1.73, (0.89, 11.22)),
        Iso7096Class("EM4", 1.5, 4, 3.0, 4, 0.60, 0.96, (0.89, 11.22)),
        Iso7096Class("EM5", 1.5, 4, 3.5, 1, 1.11, 1.94, (0.89, 17.78)),
        Iso7096Class("EM6", 6.5, 2, 9.0, 2, 0.79, 1.65, (0.89, 17.78)),
        Iso7096Class("EM7", 3.0, 8, 3.5, 8, 9.25, 2.36, (0.89, 11.22)),
        Iso7096Class("EM8", 3.0, 4, 3.0, 2, 1.45, 1.05, (0.89, 17.78)),
        Iso7096Class("EM9", 3.5, 4, 4.0, 2, 2.10, 1.63, (0.89, 17.78)),
    )
}
"""ISO 7096 classes as transcribed by the HVLab toolbox (see module docstring)."""

ISO8608_CLASSES_M3: dict[str, float] = {c: 16e-6 * 4.0 ** k for k, c in enumerate("ABCDEFGH")}
"""ISO 8608 Gd(n0) at n0 = 0.1 cycle/m, geometric mean of each class range (m³)."""
ISO8608_N0_CYCLES_PER_M = 0.1
ISO8608_WAVINESS = 2.0
ISO8608_BAND_CYCLES_PER_M = (0.011, 2.83)


@dataclass(frozen=True)
class QuarterCarParameters:
    """Linear quarter-car (one corner) with point tyre contact.

    Defaults are typical passenger-car values (body mode ≈ 1.3 Hz, wheel hop
    ≈ 11 Hz, body damping ratio ≈ 0.25), not a measured vehicle.
    """

    sprung_mass_kg: float = 250.0
    """Body mass carried by the corner."""
    unsprung_mass_kg: float = 35.0
    """Wheel, tyre, brake and part of the suspension."""
    suspension_stiffness_npm: float = 16_000.0
    """Suspension spring rate at the wheel."""
    suspension_damping_nspm: float = 1_000.0
    """Suspension damper rate at the wheel."""
    tyre_stiffness_npm: float = 160_000.0
    """Tyre radial stiffness."""

    def denominator(self) -> np.ndarray:
        """Characteristic polynomial (descending powers of s)."""
        ms, mu = self.sprung_mass_kg, self.unsprung_mass_kg
        ks, cs, kt = self.suspension_stiffness_npm, self.suspension_damping_nspm, self.tyre_stiffness_npm
        return np.polysub(np.polymul([ms, cs, ks], [mu, cs, ks + kt]), np.polymul([cs, ks], [cs, ks]))

    def acceleration_tf(self) -> tuple[np.ndarray, np.ndarray]:
        """(num, den) of road displacement (m) → sprung acceleration (m/s²)."""
        kt, ks, cs = self.tyre_stiffness_npm, self.suspension_stiffness_npm, self.suspension_damping_nspm
        return np.array([kt * cs, kt * ks, 0.0, 0.0]), self.denominator()

    def state_space(self):
        """scipy ``StateSpace``: input road displacement, outputs [sprung acc, zs, zu].

        States ``[zs, zs', zu, zu']``.
        """
        ms, mu = self.sprung_mass_kg, self.unsprung_mass_kg
        ks, cs, kt = self.suspension_stiffness_npm, self.suspension_damping_nspm, self.tyre_stiffness_npm
        a = np.array([[0, 1, 0, 0],
                      [-ks / ms, -cs / ms, ks / ms, cs / ms],
                      [0, 0, 0, 1],
                      [ks / mu, cs / mu, -(ks + kt) / mu, -cs / mu]], dtype=float)
        b = np.array([[0.0], [0.0], [0.0], [kt / mu]])
        c = np.vstack([a[1], [1, 0, 0, 0], [0, 0, 1, 0]]).astype(float)
        d = np.zeros((3, 1))
        return sg.StateSpace(a, b, c, d)


@dataclass(frozen=True)
class PsdCheck:
    """Agreement of a Welch PSD estimate with the target PSD (:func:`psd_check`)."""

    band_hz: tuple[float, float]
    """Band holding the requested fraction of the target power."""
    max_relative_deviation: float
    """max |P_welch/G − 1| over the band."""
    max_deviation_of_peak: float
    """max |P_welch − G| / max G over the band (ISO 7096-style tolerance)."""
    rms_ratio: float
    """r.m.s. of the series / r.m.s. implied by the target."""
    segment_s: float
    """Welch segment length (Hann window, 75 % overlap)."""
    n_segments: int
    """Number of Welch segments averaged."""


# ---------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------

def _positive(value, what: str) -> float:
    return positive_number("excitation", what, value)


def _n_samples(duration_s, fs_hz) -> tuple[int, float]:
    d = _positive(duration_s, "duration_s")
    fs = _positive(fs_hz, "fs_hz")
    n = int(round(d * fs))
    if n < 4:
        raise InputError(f"duration_s: {d:g} s at {fs:g} Hz gives fewer than 4 samples")
    return n, fs


def _random_phase_series(amplitude_psd: np.ndarray, n: int, fs: float, rng: np.random.Generator
                         ) -> np.ndarray:
    """Complex rFFT spectrum with |X_k| = sqrt(G_k n fs / 2) and uniform random phases."""
    spectrum = np.sqrt(np.maximum(amplitude_psd, 0.0) * n * fs / 2.0) \
        * np.exp(2j * np.pi * rng.random(amplitude_psd.shape))
    spectrum[0] = 0.0                      # no DC
    if n % 2 == 0:
        spectrum[-1] = 0.0                 # Nyquist bin would need a real value; leave it empty
    return spectrum


def random_excitation_from_psd(psd_function, duration_s: float, fs_hz: float,
                               seed: int | np.random.Generator | None = 0,
                               name: str = "random", description: str = "") -> Excitation:
    """Seeded random series whose periodogram equals a target PSD at every bin.

    Parameters
    ----------
    psd_function : callable
        ``psd_function(frequency_hz) -> psd`` in (m/s²)²/Hz, vectorised.
    duration_s, fs_hz : float
    seed : int, numpy Generator or None
        Passed to :func:`numpy.random.default_rng`.
    name, description : str

    Returns
    -------
    Excitation
    """
    n, fs = _n_samples(duration_s, fs_hz)
    rng = np.random.default_rng(seed)
    f = np.fft.rfftfreq(n, 1.0 / fs)
    g = np.asarray(psd_function(f), dtype=float)
    g = np.where(np.isfinite(g), g, 0.0)
    g[0] = 0.0
    if n % 2 == 0:
        g[-1] = 0.0
    x = np.fft.irfft(_random_phase_series(g, n, fs, rng), n=n)
    return Excitation(name, np.arange(n) / fs, x, fs, f, g, description)


# ---------------------------------------------------------------------------
# ISO 7096
# ---------------------------------------------------------------------------

def _em_class(em_class) -> Iso7096Class:
    if isinstance(em_class, Iso7096Class):
        return em_class
    key = str(em_class).strip().upper()
    if key not in ISO7096_CLASSES:
        raise InputError(f"ISO 7096 class: unknown class {em_class!r} (valid: {', '.join(ISO7096_CLASSES)})")
    return ISO7096_CLASSES[key]


def iso7096_psd(em_class: str, frequency_hz) -> np.ndarray:
    """Target acceleration PSD of an ISO 7096 input spectral class.

    Parameters
    ----------
    em_class : str
        ``"EM1"`` … ``"EM9"``.
    frequency_hz : array_like

    Returns
    -------
    ndarray
        PSD in (m/s²)²/Hz.
    """
    c = _em_class(em_class)
    f = np.abs(np.asarray(frequency_hz, dtype=float))
    rh = (f / c.highpass_hz) ** (2 * c.highpass_order)
    rl = (f / c.lowpass_hz) ** (2 * c.lowpass_order)
    return c.c_m2ps4_per_hz * rh / (1.0 + rh) / (1.0 + rl)


def iso7096_excitation(em_class: str, duration_s: float = 600.0, fs_hz: float = 200.0,
                       seed: int | np.random.Generator | None = 0) -> Excitation:
    """Seeded random floor acceleration with an ISO 7096 input spectrum.

    Parameters
    ----------
    em_class : str
        ``"EM1"`` … ``"EM9"``.
    duration_s : float
    fs_hz : float
    seed : int, numpy Generator or None

    Returns
    -------
    Excitation
    """
    c = _em_class(em_class)
    desc = (f"ISO 7096 {c.name}: C={c.c_m2ps4_per_hz} (m/s2)2/Hz, HP {c.highpass_hz} Hz order "
            f"{c.highpass_order}, LP {c.lowpass_hz} Hz order {c.lowpass_order}")
    return random_excitation_from_psd(lambda f: iso7096_psd(c, f), duration_s, fs_hz, seed,
                                      name=c.name, description=desc)


# ---------------------------------------------------------------------------
# ISO 8608 + quarter-car
# ---------------------------------------------------------------------------

def _road_class(road_class) -> str:
    key = str(road_class).strip().upper()
    if key not in ISO8608_CLASSES_M3:
        raise InputError(f"ISO 8608 class: unknown road class {road_class!r} (valid: A-H)")
    return key


def iso8608_displacement_psd(road_class: str, frequency_hz, speed_mps: float) -> np.ndarray:
    """Temporal road-displacement PSD at a speed, zero outside 0.011–2.83 cycle/m.

    Parameters
    ----------
    road_class : str
        ``"A"`` … ``"H"``.
    frequency_hz : array_like
    speed_mps : float

    Returns
    -------
    ndarray
        m²/Hz.
    """
    gd0 = ISO8608_CLASSES_M3[_road_class(road_class)]
    v = _positive(speed_mps, "speed_mps")
    f = np.abs(np.asarray(frequency_hz, dtype=float))
    n = f / v
    lo, hi = ISO8608_BAND_CYCLES_PER_M
    with np.errstate(divide="ignore"):
        gd = gd0 * (n / ISO8608_N0_CYCLES_PER_M) ** (-ISO8608_WAVINESS)
    return np.where((n >= lo) & (n <= hi), gd / v, 0.0)


def quarter_car_acceleration_response(frequency_hz, vehicle: QuarterCarParameters | None = None
                                      ) -> np.ndarray:
    """Complex response road displacement (m) → sprung acceleration (m/s²).

    Parameters
    ----------
    frequency_hz : array_like
    vehicle : QuarterCarParameters, optional

    Returns
    -------
    ndarray of complex
    """
    num, den = (vehicle or QuarterCarParameters()).acceleration_tf()
    s = 2j * np.pi * np.asarray(frequency_hz, dtype=float)
    return np.polyval(num, s) / np.polyval(den, s)


def iso8608_acceleration_psd(road_class: str, frequency_hz, speed_mps: float,
                             vehicle: QuarterCarParameters | None = None) -> np.ndarray:
    """Cab-floor acceleration PSD: |H_acc|² × temporal road PSD, (m/s²)²/Hz."""
    h = quarter_car_acceleration_response(frequency_hz, vehicle)
    return np.abs(h) ** 2 * iso8608_displacement_psd(road_class, frequency_hz, speed_mps)


def iso8608_excitation(road_class: str, speed_mps: float, duration_s: float = 600.0,
                       fs_hz: float = 200.0, seed: int | np.random.Generator | None = 0,
                       vehicle: QuarterCarParameters | None = None) -> Excitation:
    """Seeded cab-floor vertical acceleration on an ISO 8608 road at constant speed.

    The road displacement is generated with random phases and exact ISO 8608
    amplitude per bin; the floor acceleration is that spectrum times the
    quarter-car response (so the pair is consistent sample by sample).

    Parameters
    ----------
    road_class : str
        ``"A"`` … ``"H"``.
    speed_mps : float
        Vehicle speed in m/s.
    duration_s, fs_hz : float
    seed : int, numpy Generator or None
    vehicle : QuarterCarParameters, optional

    Returns
    -------
    Excitation
        With ``road_m`` set to the road profile under the tyre.
    """
    key = _road_class(road_class)
    v = _positive(speed_mps, "speed_mps")
    veh = vehicle or QuarterCarParameters()
    n, fs = _n_samples(duration_s, fs_hz)
    rng = np.random.default_rng(seed)
    f = np.fft.rfftfreq(n, 1.0 / fs)
    g_road = iso8608_displacement_psd(key, f, v)
    if n % 2 == 0:
        g_road[-1] = 0.0
    road_spectrum = _random_phase_series(g_road, n, fs, rng)
    h = quarter_car_acceleration_response(f, veh)
    acc = np.fft.irfft(road_spectrum * h, n=n)
    road = np.fft.irfft(road_spectrum, n=n)
    desc = (f"ISO 8608 class {key} (Gd(n0)={ISO8608_CLASSES_M3[key]:.3g} m3) at {v:g} m/s "
            f"through quarter-car {veh}")
    return Excitation(f"ISO8608-{key}@{v:g}mps", np.arange(n) / fs, acc, fs, f,
                      np.abs(h) ** 2 * g_road, desc, road)


# ---------------------------------------------------------------------------
# deterministic excitations
# ---------------------------------------------------------------------------

def sine_excitation(frequency_hz: float, amplitude_mps2: float, duration_s: float, fs_hz: float,
                    phase_rad: float = 0.0) -> Excitation:
    """Sinusoidal floor acceleration ``A sin(2π f t + φ)``.

    Parameters
    ----------
    frequency_hz, amplitude_mps2, duration_s, fs_hz : float
    phase_rad : float

    Returns
    -------
    Excitation
        No target PSD (a line spectrum).
    """
    f0 = _positive(frequency_hz, "frequency_hz")
    n, fs = _n_samples(duration_s, fs_hz)
    if f0 >= fs / 2:
        raise InputError(f"frequency_hz: {f0:g} Hz is not below Nyquist ({fs / 2:g} Hz)")
    t = np.arange(n) / fs
    return Excitation(f"sine-{f0:g}Hz", t, float(amplitude_mps2) * np.sin(2 * np.pi * f0 * t + phase_rad),
                      fs, description=f"sine {f0:g} Hz, amplitude {amplitude_mps2:g} m/s2")


def swept_sine_excitation(f_start_hz: float, f_end_hz: float, duration_s: float, fs_hz: float,
                          amplitude_mps2: float = 1.0, method: str = "logarithmic") -> Excitation:
    """Constant-amplitude swept sine (chirp) of floor acceleration.

    Parameters
    ----------
    f_start_hz, f_end_hz : float
        Start and end frequencies (``f_start < f_end < fs/2``).
    duration_s, fs_hz : float
    amplitude_mps2 : float
    method : {"logarithmic", "linear"}

    Returns
    -------
    Excitation
        Target PSD from the stationary-phase approximation:
        ``A²/(2(f1−f0))`` (linear) or ``A²/(2 f ln(f1/f0))`` (logarithmic)
        between f0 and f1, zero outside.
    """
    f0 = _positive(f_start_hz, "f_start_hz")
    f1 = _positive(f_end_hz, "f_end_hz")
    n, fs = _n_samples(duration_s, fs_hz)
    if not f0 < f1 < fs / 2:
        raise InputError(f"swept sine: need f_start < f_end < fs/2 (got {f0:g}, {f1:g}, {fs / 2:g})")
    if method not in ("logarithmic", "linear"):
        raise InputError(f"swept sine: unknown method {method!r} (valid: logarithmic, linear)")
    t = np.arange(n) / fs
    a = float(amplitude_mps2)
    # phi=-90 turns scipy's cosine chirp into a sine starting at zero.
    x = a * sg.chirp(t, f0, t[-1], f1, method=method, phi=-90.0)
    f = np.fft.rfftfreq(n, 1.0 / fs)
    inside = (f >= f0) & (f <= f1)
    if method == "linear":
        g = np.where(inside, a * a / (2.0 * (f1 - f0)), 0.0)
    else:
        with np.errstate(divide="ignore"):
            g = np.where(inside, a * a / (2.0 * f * math.log(f1 / f0)), 0.0)
    return Excitation(f"sweep-{f0:g}-{f1:g}Hz", t, x, fs, f, g,
                      f"{method} sweep {f0:g}-{f1:g} Hz in {n / fs:g} s, amplitude {a:g} m/s2")


def half_sine_shock(peak_mps2: float, pulse_s: float, duration_s: float, fs_hz: float,
                    start_s: float = 1.0) -> Excitation:
    """An isolated half-sine acceleration pulse (classic shock), zero elsewhere.

    Parameters
    ----------
    peak_mps2 : float
        Peak acceleration (negative for a downward shock).
    pulse_s : float
        Pulse length.
    duration_s, fs_hz : float
    start_s : float
        Pulse start time.

    Returns
    -------
    Excitation
    """
    width = _positive(pulse_s, "pulse_s")
    n, fs = _n_samples(duration_s, fs_hz)
    t = np.arange(n) / fs
    if start_s < 0 or start_s + width > t[-1] + 1.0 / fs:
        raise InputError(f"half-sine shock: pulse [{start_s:g}, {start_s + width:g}] s is outside the record")
    tau = t - start_s
    inside = (tau >= 0) & (tau <= width)
    x = np.where(inside, float(peak_mps2) * np.sin(np.pi * np.clip(tau, 0, width) / width), 0.0)
    return Excitation(f"half-sine-{peak_mps2:g}mps2-{width:g}s", t, x, fs,
                      description=f"half-sine shock {peak_mps2:g} m/s2, {width:g} s at {start_s:g} s")


def _road_event(height_m: float, length_m: float, speed_mps: float, duration_s: float, fs_hz: float,
                start_s: float, vehicle: QuarterCarParameters | None, name: str) -> Excitation:
    length = _positive(length_m, "length_m")
    v = _positive(speed_mps, "speed_mps")
    n, fs = _n_samples(duration_s, fs_hz)
    veh = vehicle or QuarterCarParameters()
    t = np.arange(n) / fs
    end_s = start_s + length / v
    if start_s < 0 or end_s > t[-1] + 1.0 / fs:  # as half_sine_shock's pulse: the event whole, or refused
        raise InputError(f"{name}: the road event [{start_s:g}, {end_s:g}] s (length_m / speed_mps from start_s) "
                         f"is outside the record")
    x = v * (t - start_s)                        # distance past the start of the event
    inside = (x >= 0) & (x <= length)
    road = np.where(inside, 0.5 * height_m * (1.0 - np.cos(2 * np.pi * np.clip(x, 0, length) / length)), 0.0)
    # lsim interpolates the input linearly between samples and integrates exactly.
    _, y, _ = sg.lsim(veh.state_space(), road, t)
    return Excitation(name, t, y[:, 0], fs, road_m=road,
                      description=(f"{name}: raised-cosine {height_m:+g} m over {length:g} m at {v:g} m/s "
                                   f"through quarter-car {veh}"))


def bump_excitation(height_m: float = 0.05, length_m: float = 0.5, speed_mps: float = 5.0,
                    duration_s: float = 5.0, fs_hz: float = 200.0, start_s: float = 1.0,
                    vehicle: QuarterCarParameters | None = None) -> Excitation:
    """Cab-floor acceleration crossing a raised-cosine bump.

    Road ``z(x) = h/2 (1 − cos(2π x/L))`` for ``0 ≤ x ≤ L``, driven at constant
    speed through the quarter-car (:class:`QuarterCarParameters`).

    Parameters
    ----------
    height_m : float
        Bump height (> 0).
    length_m : float
        Bump length along the road.
    speed_mps, duration_s, fs_hz : float
    start_s : float
        Time at which the tyre reaches the bump.
    vehicle : QuarterCarParameters, optional

    Returns
    -------
    Excitation
        ``road_m`` holds the profile; no target PSD.
    """
    h = _positive(height_m, "height_m")
    return _road_event(h, length_m, speed_mps, duration_s, fs_hz, start_s, vehicle, "bump")


def pothole_excitation(depth_m: float = 0.05, length_m: float = 0.5, speed_mps: float = 5.0,
                       duration_s: float = 5.0, fs_hz: float = 200.0, start_s: float = 1.0,
                       vehicle: QuarterCarParameters | None = None) -> Excitation:
    """Cab-floor acceleration crossing a raised-cosine pothole (a dip of ``depth_m``).

    Parameters
    ----------
    depth_m : float
        Pothole depth (> 0; the road goes down).
    length_m, speed_mps, duration_s, fs_hz, start_s : float
    vehicle : QuarterCarParameters, optional

    Returns
    -------
    Excitation
    """
    d = _positive(depth_m, "depth_m")
    return _road_event(-d, length_m, speed_mps, duration_s, fs_hz, start_s, vehicle, "pothole")


# ---------------------------------------------------------------------------
# shock rides
# ---------------------------------------------------------------------------

RECOVERY_PULSES = 10.0
"""A shock's recovery lasts this many pulse lengths."""

SHOCK_POLARITIES = ("up", "down", "both")
"""Polarities of a shock ride's shocks."""

MIN_PULSE_SAMPLES = 4
"""A shock ride's pulse spans at least this many samples (a shorter one would not be resolved)."""


def _piecewise_linear_end(a: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Velocity and displacement at the last sample of piecewise-linear accelerations from rest.

    ``a`` has samples along its last axis; the integrals of the linear
    interpolation are exact: ``v`` by the trapezoid rule, ``x`` by
    ``x_{k+1} = x_k + v_k dt + dt² (2 a_k + a_{k+1}) / 6``.
    """
    a0, a1 = a[..., :-1], a[..., 1:]
    dv = 0.5 * dt * (a0 + a1)
    v = np.concatenate([np.zeros(a.shape[:-1] + (1,)), np.cumsum(dv, axis=-1)], axis=-1)
    x = np.sum(v[..., :-1] * dt + dt * dt * (2.0 * a0 + a1) / 6.0, axis=-1)
    return v[..., -1], x


def shock_template(pulse_s: float, fs_hz: float) -> np.ndarray:
    """One unit-peak shock with its recovery, sampled from its start (see the module docstring).

    Parameters
    ----------
    pulse_s : float
        Half-sine length ``T``, s.
    fs_hz : float
        Sample rate, Hz.

    Returns
    -------
    ndarray
        ``a(k/fs)`` for ``k = 0 … ceil((T + Tr) fs)``, peak 1 (the half-sine's
        continuous peak), last sample 0; its piecewise-linear interpolation ends
        with zero velocity and displacement.
    """
    width = _positive(pulse_s, "pulse_s")
    fs = _positive(fs_hz, "fs_hz")
    if width * fs < MIN_PULSE_SAMPLES:
        raise InputError(f"pulse_s: a {width:g} s pulse is shorter than {MIN_PULSE_SAMPLES} samples at {fs:g} Hz")
    recovery = RECOVERY_PULSES * width
    n = int(math.ceil((width + recovery) * fs - 1e-9)) + 1
    t = np.arange(n) / fs
    pulse = np.where(t <= width, np.sin(np.pi * np.clip(t, 0.0, width) / width), 0.0)
    tau = t - width
    inside = (tau > 0) & (tau < recovery)
    inside[-1] = False  # the last sample is the recovery's end, to within the 1e-9 of n (rounding put it inside)
    arg = np.pi * np.clip(tau, 0.0, recovery) / recovery
    basis = np.where(inside, np.vstack([-np.sin(arg), np.sin(2.0 * arg)]), 0.0)
    v_p, x_p = _piecewise_linear_end(pulse, 1.0 / fs)
    v_b, x_b = _piecewise_linear_end(basis, 1.0 / fs)
    b, c = np.linalg.solve(np.array([v_b, x_b]), -np.array([v_p, x_p]))
    return pulse + b * basis[0] + c * basis[1]


def shock_ride_excitation(rate_per_min: float, peak_mps2: float, peak_spread: float, pulse_s: float,
                          duration_s: float, fs_hz: float, *, polarity: str = "both", background: str = "none",
                          speed_mps: float | None = None, seed: int | np.random.Generator | None = 0
                          ) -> Excitation:
    """A ride of random shocks, each with its recovery, over a background (module docstring).

    Parameters
    ----------
    rate_per_min : float
        Mean rate of shocks, per minute.
    peak_mps2 : float
        Median peak floor acceleration of a shock (> 0), m/s².
    peak_spread : float
        Standard deviation of ``ln`` peak (> 0).
    pulse_s : float
        Half-sine length, s.
    duration_s, fs_hz : float
    polarity : {"up", "down", "both"}
    background : str
        An ISO 7096 class (``"EM1"`` …), an ISO 8608 road class (``"A"`` …
        ``"H"``, with ``speed_mps``) or ``"none"``.
    speed_mps : float, optional
        Speed on an ISO 8608 road background, m/s.
    seed : int or None
        The background takes this seed as :func:`iso7096_excitation` or
        :func:`iso8608_excitation` would (so its record is theirs); the shocks
        take ``default_rng([seed, 1])``.

    Returns
    -------
    Excitation
        With ``shocks`` (onsets and signed peaks) and ``background_acc_mps2``.

    Raises
    ------
    InputError
        A parameter that is not positive, an unknown background or polarity,
        a pulse shorter than :data:`MIN_PULSE_SAMPLES` samples, or a rate whose
        mean gap is not longer than one shock with its recovery.
    """
    rate = _positive(rate_per_min, "rate_per_min")
    peak = _positive(peak_mps2, "peak_mps2")
    spread = _positive(peak_spread, "peak_spread")
    width = _positive(pulse_s, "pulse_s")
    n, fs = _n_samples(duration_s, fs_hz)
    if polarity not in SHOCK_POLARITIES:
        raise InputError(f"shock ride: unknown polarity {polarity!r} (valid: {', '.join(SHOCK_POLARITIES)})")
    span = width * (1.0 + RECOVERY_PULSES)
    mean_gap = 60.0 / rate - span
    if mean_gap <= 0:
        raise InputError(f"shock ride: rate_per_min {rate:g} leaves no time between shocks of "
                         f"{span:g} s (pulse with its recovery)")
    bg = str(background).strip()
    if bg.lower() == "none":
        base, bg_desc = np.zeros(n), "no background"
    elif bg.upper() in ISO7096_CLASSES:
        ex = iso7096_excitation(bg, n / fs, fs, seed=seed)
        base, bg_desc = np.asarray(ex.acc_mps2), ex.description
    elif bg.upper() in ISO8608_CLASSES_M3:
        if speed_mps is None:
            raise InputError(f"shock ride: an ISO 8608 road background ({bg}) needs speed_mps")
        ex = iso8608_excitation(bg, speed_mps, n / fs, fs, seed=seed)
        base, bg_desc = np.asarray(ex.acc_mps2), ex.description
    else:
        raise InputError(f"shock ride: unknown background {background!r} (an ISO 7096 class EM1-EM9, "
                         f"an ISO 8608 road class A-H with speed_mps, or none)")
    rng = np.random.default_rng(seed if isinstance(seed, np.random.Generator) else [0 if seed is None else seed, 1])
    most = int(math.ceil(n / fs / span)) + 1      # every shock with its gap is longer than span
    gaps = rng.exponential(mean_gap, most)
    z = rng.standard_normal(most)
    u = rng.random(most)
    starts = np.cumsum(gaps) + span * np.arange(most)
    template = shock_template(width, fs)
    first = np.round(starts * fs).astype(int)
    keep = first + len(template) <= n
    first, z, u = first[keep], z[keep], u[keep]
    sign = {"up": np.ones_like(u), "down": -np.ones_like(u), "both": np.where(u < 0.5, 1.0, -1.0)}[polarity]
    peaks = sign * peak * np.exp(spread * z)
    acc = base.copy()
    np.add.at(acc, first[:, None] + np.arange(len(template))[None, :], peaks[:, None] * template[None, :])
    shocks = tuple(ShockEvent(float(i / fs), float(p)) for i, p in zip(first, peaks))
    desc = (f"shock ride: {len(shocks)} half-sine shocks of {width:g} s with a {RECOVERY_PULSES * width:g} s "
            f"recovery, rate {rate:g}/min, median peak {peak:g} m/s2, ln-spread {spread:g}, polarity {polarity}; "
            f"over {bg_desc}")
    return Excitation(f"shocks-{rate:g}per-min", np.arange(n) / fs, acc, fs, description=desc,
                      shocks=shocks, background_acc_mps2=base)


# ---------------------------------------------------------------------------
# PSD check
# ---------------------------------------------------------------------------

def psd_check(excitation: Excitation, segment_s: float = 20.0, energy_fraction: float = 0.95,
              band_hz: tuple[float, float] | None = None) -> PsdCheck:
    """Compare a Welch PSD estimate of the series with its target.

    Parameters
    ----------
    excitation : Excitation
        Must carry a target PSD.
    segment_s : float
        Welch segment length (Hann window, 75 % overlap); its inverse is the
        frequency resolution.
    energy_fraction : float
        The band checked holds this fraction of the target power, centred
        (2.5 %–97.5 % cumulative power for 0.95).
    band_hz : (float, float), optional
        Explicit band instead.

    Returns
    -------
    PsdCheck

    Raises
    ------
    InputError
        No target PSD, or a record shorter than one segment.
    """
    if excitation.psd_m2ps4_per_hz is None:
        raise InputError(f"{excitation.name}: no target PSD to check against")
    fs = excitation.fs_hz
    nper = int(round(segment_s * fs))
    if nper > len(excitation.acc_mps2):
        raise InputError(f"{excitation.name}: record shorter than one {segment_s:g} s Welch segment")
    # 75 % overlap: the squared Hann windows then add up to a constant, so a swept sine
    # (non-stationary) is weighted evenly in time; for random series it only adds averages.
    step = nper // 4
    f, p = sg.welch(excitation.acc_mps2, fs=fs, window="hann", nperseg=nper, noverlap=nper - step)
    g = np.interp(f, excitation.frequency_hz, excitation.psd_m2ps4_per_hz)
    if band_hz is None:
        ft, gt = excitation.frequency_hz, excitation.psd_m2ps4_per_hz
        cum = np.concatenate([[0.0], np.cumsum(0.5 * (gt[1:] + gt[:-1]) * np.diff(ft))])
        cum /= cum[-1]
        tail = 0.5 * (1.0 - energy_fraction)
        band_hz = (float(np.interp(tail, cum, ft)), float(np.interp(1.0 - tail, cum, ft)))
    sel = (f >= band_hz[0]) & (f <= band_hz[1]) & (g > 0)
    if not np.any(sel):
        raise InputError(f"{excitation.name}: no Welch frequency inside {band_hz}")
    target_rms = excitation.target_rms_mps2
    return PsdCheck(
        band_hz=band_hz,
        max_relative_deviation=float(np.max(np.abs(p[sel] / g[sel] - 1.0))),
        max_deviation_of_peak=float(np.max(np.abs(p[sel] - g[sel])) / np.max(g)),
        rms_ratio=float(np.std(excitation.acc_mps2) / target_rms) if target_rms else float("nan"),
        segment_s=nper / fs,
        n_segments=int((len(excitation.acc_mps2) - nper) // step + 1),
    )
