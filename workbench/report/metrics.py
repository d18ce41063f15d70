"""The numbers of a study report, one dict per case, from the ISO 2631-1 module.

Every number here is computed from the case's time series (the channels its
CSV holds) with :mod:`workbench.iso`, except the head transmissibility, which
comes from the sampled closed loop's frequency response (or, for a controller
with no linear model, an H1 estimate from the record):

* ``seat``, ``head``, ``floor``: :func:`workbench.iso.evaluate_acceleration`
  of ``seat_acc``, ``head_acc`` and ``floor_acc`` with Wk (vertical, z) or Wd
  (fore-and-aft, x), A(8) and the daily VDV for the study's daily exposure
  against the action and limit values of Directive 2002/44/EC;
* the ``seat`` object also carries ISO 2631-5:2018 of the same seat record
  (:func:`workbench.iso.spine.evaluate_spine`): ``dz_mps2``, ``dzd_mps2`` (td
  the study's daily exposure, tm the record's duration), ``sd_mpa``,
  ``r_factor`` over the study's ``shock_exposure`` and ``injury_probability``,
  for the occupant's sex (``"male"`` unless the occupant has a ``sex``); null
  on the fore-and-aft axis (the 2018 edition is vertical only);
* ``seat_value = aw_seat / aw_floor``, ``seat_value_vdv = VDV_seat / VDV_floor``
  (ISO 10326-1 SEAT);
* stroke and force: r.m.s. and largest magnitude of ``stroke`` and of the
  commanded ``force``; ``limit_violations`` counts the samples beyond the
  stroke and force limits;
* ``fallback_count``: the steps on which the controller fell back (an MPC
  whose solver failed), from the simulation result; ``None`` (null) for a
  controller that keeps no count (linear laws, passive).

Two cross-case steps follow (:func:`assess_cases`, called where metrics.json's
case list is assembled): the record tests of a sustained oscillation or growth
the passive seat on the same input, occupant and truth does not show
(:func:`record_instability`, thresholds :data:`OSCILLATION_BAND_HZ` ...
:data:`GROWTH_RATIO`), ``worse_than_passive`` (:func:`worse_than_passive`) and
``head_transmissibility_4_6hz_db_below_passive`` (:func:`db_below_passive`),
``seat_vdv_ratio_to_passive``, ``seat_dz_ratio_to_passive`` and ``seat_peak_ratio_to_passive``
(:func:`ratio_to_passive`).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import signal as sg

from workbench.errors import InputError
from workbench.iso.evaluation import (EXPOSURE_ACTION_A8_MPS2, EXPOSURE_LIMIT_A8_MPS2, evaluate_acceleration)
from workbench.iso.spine import DEFAULT_SHOCK_EXPOSURE, evaluate_spine
from workbench.study.truths import endstop_travel_m

__all__ = [
    "BAND_HZ",
    "EVALUATION_KEYS",
    "GROWTH_FROM_QUARTERS",
    "GROWTH_RATIO",
    "SHOCK_SETTLE_S",
    "OSCILLATION_BAND_HZ",
    "OSCILLATION_OVER_REFERENCE",
    "OSCILLATION_SHARE",
    "SATURATION_SHARE",
    "SPINE_KEYS",
    "assess_cases",
    "case_metrics",
    "db_below_passive",
    "ratio_to_passive",
    "has_metrics",
    "head_transmissibility_max",
    "record_instability",
    "worse_than_passive",
]

#: The band of the seated body's principal resonance, Hz (marked on the Bode plots).
BAND_HZ = (4.0, 6.0)

#: Keys of each ``seat``/``head``/``floor`` object in metrics.json.
EVALUATION_KEYS = ("aw_mps2", "vdv_mps175", "mtvv_mps2", "crest_factor", "peak_mps2", "comfort",
                   "a8_mps2", "a8_status", "vdv_exposure_mps175", "vdv_status")

#: ISO 2631-5 keys the ``seat`` object adds (:func:`workbench.iso.spine.evaluate_spine`).
SPINE_KEYS = ("dz_mps2", "dzd_mps2", "sd_mpa", "r_factor", "injury_probability")


def _evaluation(x, fs, weighting, axis, exposure_s, spine: tuple | None = None) -> dict:
    """ISO 2631-1 of ``x``; with ``spine = (sex, ShockExposure)`` also ISO 2631-5 of the same ``x``."""
    ev = evaluate_acceleration(x, fs, weighting, axis, exposure_duration_s=exposure_s).to_dict()
    out = {k: ev[k] for k in EVALUATION_KEYS}
    if spine is not None:
        if axis == "z":
            sex, exposure = spine
            sp = evaluate_spine(x, fs, exposure_duration_s=exposure_s, sex=sex, exposure=exposure).to_dict()
            out.update({k: sp[k] for k in SPINE_KEYS})
        else:  # ISO 2631-5:2018 is vertical only
            out.update(dict.fromkeys(SPINE_KEYS))
    return out


def head_transmissibility_max(frequency_hz, response, band_hz=BAND_HZ) -> float:
    """Largest ``|H(f)|`` of a floor-to-head response within ``band_hz``.

    Parameters
    ----------
    frequency_hz : ndarray
    response : ndarray of complex
    band_hz : (float, float)

    Returns
    -------
    float
    """
    f = np.asarray(frequency_hz)
    inside = (f >= band_hz[0]) & (f <= band_hz[1])
    return float(np.max(np.abs(np.asarray(response)[inside])))


def _h1_head(result, band_hz=BAND_HZ) -> float:
    """H1 estimate ``|P_fh / P_ff|`` from the record, largest in the band (4 s Welch segments)."""
    fs = 1.0 / result.sample_time_s
    x, y = result.channels["floor_acc"], result.channels["head_acc"]
    nper = min(len(x), int(4 * fs))
    f, pxy = sg.csd(x, y, fs=fs, nperseg=nper)
    _, pxx = sg.welch(x, fs=fs, nperseg=nper)
    inside = (f >= band_hz[0]) & (f <= band_hz[1]) & (pxx > 0)
    if not inside.any():
        return float("nan")
    return float(np.max(np.abs(pxy[inside] / pxx[inside])))


def case_metrics(run, setup, frequency_hz, daily_exposure_h: float, timeseries: str,
                 shock_exposure=DEFAULT_SHOCK_EXPOSURE) -> dict:
    """The metrics.json entry of one case.

    Parameters
    ----------
    run : workbench.study.runner.CaseRun
    setup : workbench.study.setup.StudySetup
        Weighting, limits.
    frequency_hz : ndarray
        Frequencies of ``run.response``.
    daily_exposure_h : float
        Daily exposure for A(8), h.
    timeseries : str
        The CSV's path relative to the report.
    shock_exposure : workbench.iso.spine.ShockExposure
        The study's exposure history for ISO 2631-5's R.

    Returns
    -------
    dict
        The keys of ``docs/studies.md``.  ``status`` is ``"ok"`` (with the
        metrics), ``"unstable"`` or ``"failed"`` (``error`` says why).  An
        unstable case's ``unstable`` says why: the run diverged (where, and
        there are no metrics), a metric is not finite (no metrics), or the
        sampled loop's spectral radius is >= 1 (the metrics of the record are
        kept).  The record tests (:func:`record_instability`) need the passive
        case and come later (:func:`assess_cases`).
    """
    c = run.case
    entry = {
        "case_id": c.case_id,
        "controller": c.controller.name,
        "family": c.controller.family,
        "options": dict(c.controller.options),
        "input": c.input.name,
        "axis": setup.axis,
        "occupant": c.occupant.name,
        "design_occupant": c.occupant.design_on,
        "occupant_mass_kg": c.occupant.total_mass_kg,
        "body_mass_kg": c.occupant.body_mass_kg,
        "nominal_occupant": c.occupant.nominal,
        "truth": c.truth.name if c.truth is not None else "ideal",
        "seat_kind": seat_kind(run),
    }
    if run.error is not None or run.result is None:
        entry["status"] = "failed"
        entry["error"] = run.error or "no result"
        return entry
    entry["closed_loop_spectral_radius"] = run.spectral_radius
    # Samples the true stroke spends beyond the stops: the truth's end-stop
    # travel, else the seat's stroke limit (where a real seat's stops are).
    travel = setup.stroke_limit_m if c.truth is None else endstop_travel_m(c.truth, setup.stroke_limit_m)
    entry["endstop_contact_samples"] = int(np.count_nonzero(np.abs(run.result.channels["stroke"]) > travel))
    div = run.result.divergence
    if div is not None and entry["seat_kind"] != "active":
        # A passive or semi-active seat only dissipates: its loop cannot grow, so a run stopped at the bound was
        # driven there by its floor (a 100 m/s^2, 300 ms pulse ran a passive seat past 1 m of stroke on a truth
        # without end stops), and calling it unstable, and worse than passive, was not the truth.
        entry["status"] = "failed"
        entry["error"] = (f"the floor drove the seat past the simulator's bound ({div.describe()}): a "
                          f"{entry['seat_kind']} seat cannot go unstable, the input is beyond what the "
                          f"simulation takes on this truth")
        entry["divergence"] = div.to_dict()
        entry["timeseries"] = timeseries
        return entry
    if div is not None:
        # Stopped at the bound: the record up to there is kept (its CSV), no metric is computed.
        return _unstable(entry, div.describe(), timeseries, div.to_dict())
    loop_unstable = run.spectral_radius is not None and run.spectral_radius >= 1.0
    try:
        with np.errstate(over="ignore", invalid="ignore"):
            values = _values(run, setup, frequency_hz, daily_exposure_h, shock_exposure)
        bad = _first_non_finite(values)
    except InputError as exc:
        bad = f"a metric ({exc})"
    if bad is not None:
        peak = float(np.max(np.abs(run.result.channels["stroke"])))
        return _unstable(entry, f"simulation diverged: {bad} is not finite (|stroke| reaches {peak:.3g} m in "
                                f"the record)", timeseries)
    entry["status"] = "ok"
    entry.update(values)
    entry["timeseries"] = timeseries
    if loop_unstable:
        # The record is finite (a saturated limit cycle, or growth not yet past the bounds): its numbers stay.
        where = "the truth's linear part" if c.truth is not None and not c.truth.is_ideal else "the design model"
        entry["status"] = "unstable"
        entry["unstable"] = {"reason": f"closed loop unstable: the sampled loop's spectral radius on {where} is "
                                       f"{run.spectral_radius:.6f} ({run.response_source}; controller designed on "
                                       f"'{c.occupant.design_on}', run on '{c.occupant.name}')"}
    if entry["head_transmissibility_4_6hz_max"] is not None and \
            not math.isfinite(entry["head_transmissibility_4_6hz_max"]):
        entry["head_transmissibility_4_6hz_max"] = None  # no band in a short record's H1 estimate
    return entry


#: What a case's seat is, in the report's comparison: ``metrics.json`` ``seat_kind``.
SEAT_KINDS = ("passive", "semi-active", "active")


def seat_kind(run) -> str:
    """``"semi-active"`` (the controller commands the damper), ``"passive"`` (the passive family) or ``"active"``."""
    if getattr(run, "command", "force") == "damper_coefficient":
        return "semi-active"
    return "passive" if run.case.controller.family == "passive" else "active"


def actuator_power_w(force_n, stroke_vel_mps) -> tuple[float, float]:
    """Mean and peak of the actuator's mechanical power, the positive part of force x stroke velocity, W.

    The actuator pushes the frame up with ``force_n`` while the stroke grows at
    ``stroke_vel_mps``: ``F v > 0`` is power it delivers, ``F v < 0`` power it
    would have to absorb, which is counted as zero (no regeneration assumed).
    Passive and semi-active seats have no actuator force and report 0.
    """
    p = np.maximum(np.asarray(force_n, dtype=float) * np.asarray(stroke_vel_mps, dtype=float), 0.0)
    return (float(np.mean(p)), float(np.max(p))) if p.size else (0.0, 0.0)


def _unstable(entry: dict, reason: str, timeseries: str, divergence: dict | None = None) -> dict:
    """A case that diverged: status, reason and where it crossed the bound, no metric."""
    entry["status"] = "unstable"
    entry["unstable"] = {"reason": reason, **(divergence or {})}
    entry["timeseries"] = timeseries
    return entry


def has_metrics(entry: dict) -> bool:
    """True for a case entry of metrics.json that ran and is ``ok`` (the figures' cases).

    An ``unstable`` case may keep its numbers too (``"seat_value" in entry``),
    but is left out of the figures that compare designs.
    """
    return entry.get("status") == "ok"


#: Half-width of the band around a spectrum's highest peak, Hz (the record tests).
OSCILLATION_BAND_HZ = 0.5
#: Share of a channel's power inside that band above which the channel is narrow-band.
OSCILLATION_SHARE = 0.5
#: The case's seat-acceleration PSD at the force's peak over the reference's (passive seat, else floor) there.
OSCILLATION_OVER_REFERENCE = 10.0
#: Share of samples at the force limit (|force| >= 0.999 x limit, commanded or delivered) that is saturation.
SATURATION_SHARE = 0.01
#: Growth: seat r.m.s. of the record's last quarter over its first, at least this and this times the reference's.
GROWTH_RATIO = 3.0
#: Growth: what the last quarter's level must be over the first, second and third quarter's (each also times the
#: reference's).  Why three: a stable seat whose transmission steps up once and stays was flagged by the first
#: ratio alone (the LQG on an 8 s shock ride over EM1, ideal truth: 0.5 s levels of 0.02-0.09 m/s^2 before the
#: shock, 0.2-0.8 after with its stroke larger and the stroke stiffening in; 6.4x from the first quarter to the last against
#: passive's 2x, but 1.3x from the second).  A level growing exponentially by GROWTH_RATIO from the first
#: quarter's median to the last quarter's lower quartile (5.6 of 8 quarter-eighths apart) grows by about its
#: 0.64 power from the second (3.6 apart: 2.0x) and its 0.29 power from the third (1.6 apart: 1.37x); a single
#: step in the first two quarters or early in the third leaves one of the later ratios near 1.  Asked: its
#: square root and sixth root (1.73x and 1.20x), below those with a margin for the windows' scatter.
GROWTH_FROM_QUARTERS = (GROWTH_RATIO, GROWTH_RATIO ** 0.5, GROWTH_RATIO ** (1.0 / 6.0))
#: Growth: how long after each shock's floor event the seat's response is left out of the test, s.  Why 2 s: the
#: stroke stiffening's envelope falls over 2 s (controllers.stiffening, ``stiffening_time_s``), the slowest way a
#: shock's aftermath lingers in a stable seat's level.
SHOCK_SETTLE_S = 2.0


def _welch(x, fs):
    x = np.asarray(x, dtype=float)
    nper = min(x.size, int(round(4.0 * fs)))
    return sg.welch(x, fs=fs, nperseg=nper)


def _quarter_level(x: np.ndarray, window: int, percentile: float = 50.0, quiet=None) -> float:
    """A percentile (the median by default) of the r.m.s. values over consecutive windows of ``window`` samples;
    with ``quiet`` (a mask of ``x``'s samples), of the windows all of whose samples are quiet only (NaN: none)."""
    n = x.size // window
    levels = np.sqrt(np.mean(x[:n * window].reshape(n, window) ** 2, axis=1))
    if quiet is not None:
        levels = levels[np.all(np.asarray(quiet)[:n * window].reshape(n, window), axis=1)]
    return float(np.percentile(levels, percentile)) if levels.size else float("nan")


#: The percentile of the last quarter's window levels the growth test reads (the first quarter's: the median).
GROWTH_LAST_PERCENTILE = 25.0


def _quarter_ratio(x, fs: float, first: int = 0, quiet=None) -> float:
    """The seat's level over the record's last quarter over its first (``first = 1``: over its second): the
    lower quartile of the last quarter's 1 s r.m.s. values over the median of the first's (windows of a
    quarter of the quarter in a record shorter than 16 s).

    Window levels, not the quarter's r.m.s.: a growing response raises every window of the last quarter, where a
    few shocks (a shock ride's: studies/shocks.toml on seed 4 has all four in its second half) raise only their
    own windows.  With the quarter's r.m.s., an active seat that isolates the background well (so its shocks
    dominate) was flagged growing on a stable loop: the LQG and the MPC on that ride, 4.3x against passive's
    1.34x, spectral radius 0.99998.  The last quarter's lower quartile, not its median: in a short record a
    quarter holds four windows, and a shock or a rough stretch of road in two of them moved the median; an
    8 s shock ride over an ISO 8608 class-C road had the LQG "growing" 3.44x (passive 0.886x, its spectral
    radius below 1) because its stroke, and with it the stiffening (controllers.stiffening), rose in the last
    second.  A growing response raises the quietest windows of the last quarter as well."""
    x = np.asarray(x, dtype=float)
    q = x.size // 4
    if q < 1:
        return float("nan")
    window = max(1, min(int(round(fs)), q // 4))
    lo, hi = first * q, (first + 1) * q
    quiet = None if quiet is None else np.asarray(quiet)
    start = _quarter_level(x[lo:hi], window, quiet=None if quiet is None else quiet[lo:hi])
    last = _quarter_level(x[-q:], window, GROWTH_LAST_PERCENTILE, quiet=None if quiet is None else quiet[-q:])
    if not (math.isfinite(start) and math.isfinite(last)):
        return float("nan")  # a quarter all within shocks' spans: no level to compare
    return float(last / start) if start > 0 else (float("inf") if last > 0 else 1.0)


def record_instability(result, reference, force_limit_n: float, fade_in_s: float = 0.0,
                       shock_spans_s=()) -> dict | None:
    """The record tests of a sustained oscillation or growth that the reference does not show.

    Parameters
    ----------
    result : SimulationResult
        The case's record (``seat_acc``, ``floor_acc``, ``force`` and ``force_cmd`` channels).
    reference : SimulationResult or None
        The passive seat on the same input, occupant and truth; ``None``: the
        case's own floor acceleration stands in for it.
    force_limit_n : float
        The force limit the command saturates at, N (the smaller of the
        study's and the truth's).
    fade_in_s : float, optional
        The record's fade-in, s (the study's ``fade_in_s``): the growth test
        compares the quarters of the record after it.  Why: on a short record
        the fade is a large share of it, and a seat whose transmission grows
        with the stroke (the stroke stiffening) rises from the fade's quiet
        start faster than the floor does: a 2 s EM1 record faded in over 1 s
        had the LQG "growing" 409x against the floor's 89.5x, a stable loop.
    shock_spans_s : sequence of (float, float), optional
        The record's shocks, ``(start, end)`` s of each floor event
        (:func:`workbench.study.inputs.shock_spans_s`): the growth test
        leaves each out with the :data:`SHOCK_SETTLE_S` after it.  Why: a
        seat that isolates its background and takes a shock late in a short
        record (a 12 s shock ride over EM1, its one shock at 10.3 s) rises
        from the first quarter to the last as growth would (8.1x against
        passive's 1.8x); the shock is the input's, not the loop's.

    Returns
    -------
    dict or None
        ``None`` when neither test fires; else ``{"reason", "test", ...}``:

        * **growth**: the seat acceleration's level over the record's last
          quarter (of the record after ``fade_in_s``; the lower quartile of its 1 s r.m.s. values) is at
          least :data:`GROWTH_RATIO` times that over its first quarter (their median, :func:`_quarter_ratio`),
          and that ratio is at least :data:`GROWTH_RATIO` times the
          reference's (the input's own changes cancel), and the level still grows from the second and the
          third quarter to the last (:data:`GROWTH_FROM_QUARTERS`, each also times the reference's);
        * **oscillation**: the commanded force is narrow-band (the
          +-:data:`OSCILLATION_BAND_HZ` band around its Welch spectrum's highest
          peak, 4 s Hann segments, holds at least :data:`OSCILLATION_SHARE` of
          its power), it saturates (at least :data:`SATURATION_SHARE` of the
          samples at 0.999 x the limit or beyond, commanded or delivered), and
          the seat acceleration's PSD at that peak is at least
          :data:`OSCILLATION_OVER_REFERENCE` times the reference's there.
    """
    fs = 1.0 / result.sample_time_s
    ch = result.channels
    seat = np.asarray(ch["seat_acc"], dtype=float)
    if reference is not None and np.asarray(reference.channels["seat_acc"]).shape != seat.shape:
        reference = None  # a record of another length (it stopped early): compare with the floor
    ref_seat = np.asarray(reference.channels["seat_acc"] if reference is not None else ch["floor_acc"], dtype=float)
    ref_name = "the passive seat" if reference is not None else "the floor"
    found = _oscillation(ch, seat, ref_seat, ref_name, fs, force_limit_n)
    if found is not None:
        return found
    skip = min(max(int(round(fade_in_s * fs)), 0), seat.size)
    t = np.arange(seat.size) / fs  # the record's first sample is at 0
    quiet = np.ones(seat.size, dtype=bool)
    for start, end in shock_spans_s:
        quiet &= ~((t >= start) & (t < end + SHOCK_SETTLE_S))
    quiet = None if quiet.all() else quiet[skip:]
    # from each of the first three quarters to the last (GROWTH_FROM_QUARTERS: a response that grows keeps
    # growing; a stable seat whose transmission steps up once, as the stroke stiffening after a shock, does not)
    ratios = [(_quarter_ratio(seat[skip:], fs, k, quiet), _quarter_ratio(ref_seat[skip:], fs, k, quiet), need)
              for k, need in enumerate(GROWTH_FROM_QUARTERS)]
    (g, g_ref, _) = ratios[0]
    if math.isfinite(g) and all(r >= need and r >= need * r_ref for r, r_ref, need in ratios):
        return {"reason": f"growth: the seat acceleration's level (1 s r.m.s.) rises {g:.3g}x from the record's first quarter "
                          f"to its last ({ref_name}: {g_ref:.3g}x)", "test": "growth",
                "growth_ratio": g, "reference_growth_ratio": g_ref}
    return None


def _oscillation(ch, seat, ref_seat, ref_name: str, fs: float, force_limit_n: float) -> dict | None:
    """The oscillation test of :func:`record_instability`."""
    force = np.asarray(ch.get("force_cmd", ch["force"]), dtype=float)
    if not np.any(force) or not math.isfinite(force_limit_n) or seat.size < 8:
        return None
    f, p = _welch(force, fs)
    if not p[1:].sum() > 0:
        return None
    i = int(np.argmax(p[1:])) + 1
    fp = float(f[i])
    share = float(p[np.abs(f - fp) <= OSCILLATION_BAND_HZ].sum() / p.sum())
    at_limit = np.maximum(np.abs(force), np.abs(np.asarray(ch["force"], dtype=float))) >= 0.999 * force_limit_n
    saturated = float(np.mean(at_limit))
    _, ps = _welch(seat, fs)
    _, pr = _welch(ref_seat, fs)
    over = float(ps[i] / pr[i]) if pr[i] > 0 else float("inf")
    if share >= OSCILLATION_SHARE and saturated >= SATURATION_SHARE and over >= OSCILLATION_OVER_REFERENCE:
        return {"reason": f"sustained oscillation at {fp:.3g} Hz with the force at its {force_limit_n:g} N limit on "
                          f"{100 * saturated:.3g} % of the samples ({100 * share:.3g} % of the force's power within "
                          f"{OSCILLATION_BAND_HZ:g} Hz of the peak; seat PSD there {over:.3g}x {ref_name}'s)",
                "test": "oscillation", "frequency_hz": fp, "band_share": share, "saturated_share": saturated,
                "over_reference": over}
    return None


def worse_than_passive(entry: dict, passive: dict | None) -> bool | None:
    """Whether a case is worse than the passive seat on the same input, occupant and truth.

    Worse when its seat VDV or its SEAT (``seat_value``, aw ratio) is larger
    than the passive seat's (either one is enough), and always when it is
    ``unstable``.  ``None`` when it failed or there is no passive case with
    numbers to compare with.  The passive case itself is not worse.
    """
    if entry.get("status") == "failed":
        return None
    if passive is not None and entry is passive:
        return False
    if entry.get("status") == "unstable":
        return True
    if passive is None or "seat_value" not in passive or "seat_value" not in entry:
        return None
    return bool(entry["seat"]["vdv_mps175"] > passive["seat"]["vdv_mps175"]
                or entry["seat_value"] > passive["seat_value"])


def _finite_number(value) -> bool:
    """A finite int or float of a metrics.json entry (a bool, ``None`` or NaN is none)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def db_below_passive(entry: dict, passive: dict | None) -> float | None:
    """How far a case's 4-6 Hz head transmissibility is below the passive seat's on the same case, dB.

    ``20 log10(T_passive / T_case)`` of ``head_transmissibility_4_6hz_max``
    (positive: below passive); 0 for the passive case itself (when it has the value).  ``None`` when
    either value is missing, not finite or not positive, or there is no
    passive case.
    """
    key = "head_transmissibility_4_6hz_max"
    if passive is None:
        return None
    t, tp = entry.get(key), passive.get(key)
    if entry is passive:
        return 0.0 if _finite_number(t) else None
    if not all(_finite_number(v) and v > 0 for v in (t, tp)):
        return None
    return float(20.0 * math.log10(tp / t))


def ratio_to_passive(entry: dict, passive: dict | None, key: str) -> float | None:
    """A case's ``seat`` metric over the passive seat's on the same case (input, occupant, truth).

    Parameters
    ----------
    entry, passive : dict
        metrics.json case entries (``passive`` None when the study has no passive case there).
    key : str
        A key of the ``seat`` block: ``"vdv_mps175"`` (``seat_vdv_ratio_to_passive``), ``"dz_mps2"``
        (``seat_dz_ratio_to_passive``) or ``"peak_mps2"`` (``seat_peak_ratio_to_passive``).

    Returns
    -------
    float or None
        ``entry["seat"][key] / passive["seat"][key]`` (below 1: better than passive; 1 for the passive case
        itself, when it has the value); ``None`` when either value is missing or not finite, the passive one
        is not positive, or there is no passive case.
    """
    if passive is None:
        return None
    x, xp = (e.get("seat", {}).get(key) if isinstance(e.get("seat"), dict) else None for e in (entry, passive))
    if entry is passive:  # 1 for the passive case itself, if it has the number (a failed one has none)
        return 1.0 if _finite_number(x) else None
    if not all(_finite_number(v) for v in (x, xp)) or xp <= 0:
        return None
    return float(x / xp)


def assess_cases(case_runs, entries: list, setup, fade_in_s: float = 0.0, shock_spans_s=None) -> list:
    """The cross-case steps on metrics.json's cases: the record tests, then ``worse_than_passive``.

    Parameters
    ----------
    case_runs : list of CaseRun
        The runs, in the order of ``entries``.
    entries : list of dict
        Their :func:`case_metrics` entries, changed in place.
    setup : StudySetup
    fade_in_s : float, optional
        The study's fade-in, s: the growth test leaves it out (:func:`record_instability`).
    shock_spans_s : dict, optional
        ``input name -> ((start, end), ...)``, its record's shocks (:func:`workbench.study.inputs.shock_spans_s`):
        the growth test leaves them out as well.

    Returns
    -------
    list of dict
        ``entries``.  A case with numbers whose record fails a test of
        :func:`record_instability` against the passive case on the same input,
        occupant and truth (its floor when there is none) becomes ``unstable``
        and keeps its numbers; its ``unstable`` holds the test's reason and
        values.  Passive and semi-active seats are not tested for oscillation
        at a force limit (they command no force); every case gets
        ``worse_than_passive``, ``head_transmissibility_4_6hz_db_below_passive``
        (:func:`db_below_passive`), ``seat_vdv_ratio_to_passive``, ``seat_dz_ratio_to_passive`` and
        ``seat_peak_ratio_to_passive`` (:func:`ratio_to_passive`).
    """
    key = lambda e: (e["input"], e["occupant"], e["truth"])  # noqa: E731
    passive_runs, passive_entries = {}, {}
    for run, e in zip(case_runs, entries):
        if e["family"] == "passive" and e["seat_kind"] == "passive" and key(e) not in passive_entries:
            passive_entries[key(e)] = e
            if run.result is not None and "seat_value" in e:
                passive_runs[key(e)] = run.result
    for run, e in zip(case_runs, entries):
        if e["status"] == "ok" and e["seat_kind"] == "active" and run.result is not None:
            truth = run.case.truth
            limit = min(setup.force_limit_n, math.inf if truth is None or truth.force_limit_n is None
                        else truth.force_limit_n)
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                found = record_instability(run.result, passive_runs.get(key(e)), limit, fade_in_s,
                                           (shock_spans_s or {}).get(e["input"], ()))
            if found is not None:
                e["status"] = "unstable"
                e["unstable"] = found
    for e in entries:
        p = passive_entries.get(key(e))
        e["worse_than_passive"] = worse_than_passive(e, p if p is not None and "seat_value" in p else None)
        e["head_transmissibility_4_6hz_db_below_passive"] = db_below_passive(e, p)
        e["seat_vdv_ratio_to_passive"] = ratio_to_passive(e, p, "vdv_mps175")
        e["seat_dz_ratio_to_passive"] = ratio_to_passive(e, p, "dz_mps2")
        e["seat_peak_ratio_to_passive"] = ratio_to_passive(e, p, "peak_mps2")
    return entries


def _first_non_finite(values: dict, prefix: str = "") -> str | None:
    for key, value in values.items():
        if key == "head_transmissibility_4_6hz_max":
            continue
        if isinstance(value, dict):
            inner = _first_non_finite(value, f"{prefix}{key}.")
            if inner:
                return inner
        elif isinstance(value, float) and not math.isfinite(value):
            return prefix + key
    return None


def _values(run, setup, frequency_hz, daily_exposure_h: float, shock_exposure=DEFAULT_SHOCK_EXPOSURE) -> dict:
    """The numbers of a case that ran (see :func:`case_metrics`)."""
    res = run.result
    fs = 1.0 / res.sample_time_s
    weighting, axis = setup.weighting()
    exposure_s = daily_exposure_h * 3600.0
    ch = res.channels
    spine = (getattr(run.case.occupant, "sex", "male"), shock_exposure)
    seat = _evaluation(ch["seat_acc"], fs, weighting, axis, exposure_s, spine)
    head = _evaluation(ch["head_acc"], fs, weighting, axis, exposure_s)
    floor = _evaluation(ch["floor_acc"], fs, weighting, axis, exposure_s)
    stroke, force = np.asarray(ch["stroke"]), np.asarray(ch["force"])
    command = np.asarray(ch.get("force_cmd", force))
    if "stroke_vel" in ch:
        power_mean, power_peak = actuator_power_w(force, ch["stroke_vel"])
    else:  # a plant without stroke velocity (fore-and-aft seats have none): no power figure
        power_mean = power_peak = None
    if run.response is not None:
        ht, source = head_transmissibility_max(frequency_hz, run.response["head_acc"]), run.response_source
    else:
        ht, source = _h1_head(res), "H1 estimate from the record"
    return {
        "weighting": weighting,
        "seat_value": seat["aw_mps2"] / floor["aw_mps2"],
        "seat_value_vdv": seat["vdv_mps175"] / floor["vdv_mps175"],
        "stroke_rms_m": float(np.sqrt(np.mean(stroke ** 2))),
        "stroke_max_m": float(np.max(np.abs(stroke))),
        "force_rms_n": float(np.sqrt(np.mean(force ** 2))),
        "force_max_n": float(np.max(np.abs(force))),
        "stroke_limit_m": setup.stroke_limit_m,
        "force_limit_n": setup.force_limit_n,
        "force_cmd_rms_n": float(np.sqrt(np.mean(command ** 2))),
        "power_mean_w": power_mean,
        "power_peak_w": power_peak,
        "limit_violations": {
            "stroke_samples": int(np.count_nonzero(np.abs(stroke) > setup.stroke_limit_m)),
            "force_samples": int(np.count_nonzero(np.abs(command) > setup.force_limit_n)),
            "samples": int(stroke.size),
        },

        "head_transmissibility_4_6hz_max": ht,
        "head_transmissibility_source": source,
        "fallback_count": res.fallback_count,
        "daily_exposure_h": daily_exposure_h,
        "exposure_action_a8_mps2": EXPOSURE_ACTION_A8_MPS2,
        "exposure_limit_a8_mps2": EXPOSURE_LIMIT_A8_MPS2,
        "seat": seat,
        "head": head,
        "floor": floor,
    }
