"""The active bounds on a study's shock inputs, and the document the report reads them from.

How low can an active seat's VDV go on a shock?  :func:`shock_bounds` answers it for each shock
input and truth of a study, with :func:`workbench.rig.clairvoyant_active.active_bound` (docs/
controllers.md, "Bounds on shocks"): the least seat VDV of a force within the seat's
``force_limit_n``, the stroke within its ``stroke_limit_m``, (a) knowing the whole record
(clairvoyant) and (b) zero force before the shock's onset and free from it (from onset: what a
causal law without preview cannot beat).  The record, the nominal occupant, the seat and the truth
are the study's own, built as :func:`workbench.study.runner.run_study` builds them.

The optimisation takes minutes per input and truth (a few thousand force values under an
augmented Lagrangian), far more than the study's cases, so it is not part of ``study run``:
``workbench study bounds FILE --out BOUNDS.json`` writes the document once, and a study's
``[report] shock_bounds = "BOUNDS.json"`` shows each controller's seat VDV against it.  Each
entry carries a fingerprint of what its bound depends on (the input and its place in the study,
the truth, the seat, the limits, the rates, the nominal occupant, the seed, the duration); the
report shows an entry only where the fingerprint equals its own study's, and warns otherwise.

The optimisation runs on the record's first ``last onset + window_s`` seconds: any controller's
seat VDV over the whole record is at least its VDV over that window, which is at least the
window's optimum, so the optimum is still a lower bound on the whole record's seat VDV (a looser
one).  Its forces are replayed through :func:`workbench.rig.truth.run_truth`, and each bound is
the study's own ``seat.vdv_mps175`` (the ISO weighting on the seat-frame acceleration) of the
replay over the window (``..._window_iir_vdv_mps175``: the optimiser's own causal IIR value, which
agrees with it to the weighting's edge effects).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from pathlib import Path

import numpy as np

from workbench.errors import InputError

__all__ = ["BOUNDS_FORMAT", "SINGLE_EVENT_KINDS", "bound_entries", "bound_fingerprint", "load_shock_bounds", "onsets_s",
           "shock_bounds", "shock_bounds_warnings"]

#: The ``format`` of a bounds document.
BOUNDS_FORMAT = "seat-workbench-shock-bounds"
#: Input kinds whose onset the bound knows: a single event at ``start_s`` (default 1 s).
SINGLE_EVENT_KINDS = ("shock", "bump", "pothole")


def onsets_s(spec_input, record) -> list[float] | None:
    """The shock onsets of an input, s, or None for an input the from-onset bound does not apply to.

    Parameters
    ----------
    spec_input : workbench.study.schema.InputSpec
    record : workbench.study.inputs.FloorRecord

    Returns
    -------
    list of float or None
        ``shock``, ``bump``, ``pothole``: ``[start_s]`` (default 1 s).  ``shocks`` (a ride of
        shocks) without a background (``background = "none"``): the record's shock times.  None
        for a ride over a background (its floor is never still before a shock, so zero force
        before the onset is not what a causal law does there) and for every other kind.
    """
    if spec_input.kind in SINGLE_EVENT_KINDS:
        return [float(spec_input.values.get("start_s", 1.0))]
    shocks = getattr(record, "shocks", ()) or ()
    background = str(spec_input.values.get("background", "none")).lower()
    if spec_input.kind == "shocks" and shocks and background == "none":
        return [float(e["time_s"] if isinstance(e, dict) else e.time_s) for e in shocks]
    return None


def _jsonable(value):
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (bool, int, str)) or value is None:
        return value
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    return repr(value)


def bound_fingerprint(spec, setup, occupant, input_index: int, truth) -> str:
    """SHA-256 of everything a bound on one input and truth depends on.

    Parameters
    ----------
    spec : workbench.study.schema.StudySpec
    setup : workbench.study.setup.StudySetup
    occupant : workbench.study.occupants.Occupant
        The nominal occupant.
    input_index : int
        The input's place in the study (its record's seed depends on it).
    truth : workbench.study.truths.TruthSpec

    Returns
    -------
    str
        Hex digest: equal for two studies whose bound on this input and truth is the same problem.
    """
    inp = spec.inputs[input_index]
    what = {
        "input": {"index": input_index, "kind": inp.kind, "values": inp.values},
        "truth": truth.to_json(setup.actuator),
        "seat": setup.seat.as_dict(), "actuator": setup.actuator, "rig": setup.rig,
        "force_limit_n": setup.force_limit_n, "stroke_limit_m": setup.stroke_limit_m,
        "controller_rate_hz": setup.controller_rate_hz, "axis": setup.axis,
        "occupant": {"model": occupant.model, "values": occupant.parameters.as_dict()},
        "seed": spec.seed, "duration_s": spec.duration_s, "floor_rate_hz": spec.floor_rate_hz,
        "fade_in_s": spec.fade_in_s,
    }
    return hashlib.sha256(json.dumps(_jsonable(what), sort_keys=True).encode()).hexdigest()


def bound_entries(stored: dict, spec, setup, occupant) -> list:
    """A bounds document's entries, in its order, each with whether it is this study's.

    Parameters
    ----------
    stored : dict
        :func:`load_shock_bounds`'s ``{INPUT: {TRUTH: entry}}``.
    spec, setup, occupant
        The study, its setup and its nominal occupant (:func:`bound_fingerprint`'s).

    Returns
    -------
    list of (str, str, dict, str)
        ``(input, truth, entry, status)``: ``"ok"`` where the entry's fingerprint is this study's, ``"unknown"``
        where it names no input and truth of the study, ``"stale"`` where it was computed for another record,
        seat, truth or occupant.
    """
    index = {inp.name: i for i, inp in enumerate(spec.inputs)}
    truths = {t.name: t for t in spec.truths}
    out = []
    for name, per_truth in stored.items():
        for tname, entry in per_truth.items():
            if name not in index or tname not in truths:
                status = "unknown"
            elif entry["fingerprint"] != bound_fingerprint(spec, setup, occupant, index[name], truths[tname]):
                status = "stale"
            else:
                status = "ok"
            out.append((name, tname, entry, status))
    return out


def shock_bounds_warnings(spec, stored: dict | None = None, setup=None, occupant=None) -> list:
    """The warnings of a study's ``[report] shock_bounds`` file: entries the report leaves out, and bounds that
    bound nothing, one line each naming the file and the entry.

    Known from the study and the file alone, so they are :attr:`StudySpec.warnings` from load time on (printed
    before the cases run, and errors with ``--strict``), as the other warnings are.

    Parameters
    ----------
    spec : workbench.study.schema.StudySpec
    stored : dict, optional
        :func:`load_shock_bounds`'s document (default: read from ``spec.shock_bounds_path``).
    setup, occupant : optional
        The study's setup and nominal occupant (default: built from ``spec``).

    Returns
    -------
    list of str
        Empty without ``[report] shock_bounds``.
    """
    if getattr(spec, "report_shock_bounds", None) is None:
        return []
    where = f"{spec.path}: [report] shock_bounds"
    if stored is None:
        stored = load_shock_bounds(spec.shock_bounds_path, where)
    if setup is None:
        from workbench.study.setup import study_setup
        setup = study_setup(spec)
    if occupant is None:
        from workbench.study.occupants import resolve_occupants
        occupant = next(o for o in resolve_occupants(spec.occupants, spec.axis, spec.folder, spec.path)
                        if o.nominal)
    warnings = []
    for name, tname, entry, status in bound_entries(stored, spec, setup, occupant):
        if status == "unknown":
            warnings.append(f"{where}: the bounds of input '{name}' on truth '{tname}' name no input and "
                            f"truth of this study; not shown")
        elif status == "stale":
            warnings.append(f"{where}: the bounds of input '{name}' on truth '{tname}' were computed for another "
                            f"record, seat, truth or occupant; not shown (rerun 'workbench study bounds')")
        else:
            for key in ("from_onset", "clairvoyant"):
                if entry.get(f"{key}_within_stroke_limit") is False:
                    warnings.append(f"{where}: the {key.replace('_', '-')} bound of input '{name}' on truth "
                                    f"'{tname}' runs past the stroke limit (not converged: more --rounds): it bounds "
                                    f"nothing")
    return warnings


def shock_bounds(spec, *, inputs=None, truths=None, rate_hz: float | None = None, window_s: float = 4.0,
                 max_iter: int = 300, rounds: int = 8, log=None) -> dict:
    """Bounds (a) and (b) on each shock input and truth of a study, as a JSON-ready document.

    Parameters
    ----------
    spec : workbench.study.schema.StudySpec
    inputs, truths : sequence of str, optional
        The inputs and truths to bound (default: every input of a kind the from-onset bound
        applies to, :func:`onsets_s`; every truth).
    rate_hz : float, optional
        The bound's force rate (default the study's controller rate: a bound for every
        controller at that rate or slower).
    window_s : float
        Optimise over the record up to the last onset + this, s (``inf``: the whole record).
    max_iter, rounds : int
        L-BFGS-B iterations per round and augmented-Lagrangian rounds at most
        (:func:`workbench.rig.clairvoyant_active.active_bound`).
    log : callable, optional
        Called with one line per finished input and truth.

    Returns
    -------
    dict
        ``{"format", "version", "study", "settings", "bounds": {INPUT: {TRUTH: entry}}}``, each
        entry ``{"fingerprint", "onsets_s", "passive_vdv_mps175", "from_onset_vdv_mps175",
        "clairvoyant_vdv_mps175", "from_onset_window_iir_vdv_mps175", "clairvoyant_window_iir_vdv_mps175",
        "from_onset_stroke_max_m", "clairvoyant_stroke_max_m",
        "from_onset_force_max_n", "clairvoyant_force_max_n", "from_onset_within_stroke_limit",
        "clairvoyant_within_stroke_limit", "from_onset_seconds", "clairvoyant_seconds"}``.

    Raises
    ------
    InputError
        An input or truth the study does not have, an input the bound does not apply to, or a
        window or rate that is not positive.
    """
    from workbench.iso.evaluation import vibration_dose_value
    from workbench.iso.weighting import apply_weighting
    from workbench.rig.clairvoyant_active import ReplayForce, active_bound
    from workbench.rig.truth import run_truth
    from workbench.simulation.settings import controller_grid
    from workbench.study.inputs import study_records
    from workbench.study.occupants import resolve_occupants
    from workbench.study.setup import study_setup
    from workbench.study.truths import SUBSTEPS, truth_parts

    if not (window_s > 0):
        raise InputError(f"{spec.path}: the bound's window must be positive, got {window_s!r} s")
    setup = study_setup(spec)
    occupant = next(o for o in resolve_occupants(spec.occupants, spec.axis, spec.folder, spec.path) if o.nominal)
    index = {inp.name: i for i, inp in enumerate(spec.inputs)}
    records = study_records(spec)
    if inputs is None:
        inputs = [i.name for i in spec.inputs if onsets_s(i, records[i.name]) is not None]
    by_truth = {t.name: t for t in spec.truths}
    truths = list(by_truth) if truths is None else list(truths)
    for name in inputs:
        if name not in index:
            raise InputError(f"{spec.path}: the study has no input '{name}' (inputs: {', '.join(index)})")
        if onsets_s(spec.inputs[index[name]], records[name]) is None:
            raise InputError(f"{spec.path}: input '{name}' (kind '{spec.inputs[index[name]].kind}') has no still "
                             f"floor before its shocks: the from-onset bound does not apply")
    for name in truths:
        if name not in by_truth:
            raise InputError(f"{spec.path}: the study has no truth '{name}' (truths: {', '.join(by_truth)})")
    weighting, _ = setup.weighting()
    fs = setup.controller_rate_hz
    rate = fs if rate_hz is None else float(rate_hz)
    if not (math.isfinite(rate) and rate > 0):
        raise InputError(f"{spec.path}: the bound's force rate must be positive, got {rate_hz!r} Hz")
    from workbench.study.schema import whole_multiple

    every = max(1, int(round(fs / rate)))
    if not whole_multiple(fs, rate):
        raise InputError(f"{spec.path}: the bound's force rate (--rate) {rate:g} Hz must be the study's "
                         f"controller_rate_hz = {fs:g} Hz divided by a whole number (the force is held over whole "
                         f"simulation steps)")
    limit_n, stroke_m = float(setup.force_limit_n), float(setup.stroke_limit_m)
    out: dict = {}
    for name in inputs:
        record = records[name]
        onsets = onsets_s(spec.inputs[index[name]], record)
        _, w, _ = controller_grid(record.time_s, record.acc_mps2, fs)
        n_win = w.size
        if math.isfinite(window_s):
            n_win = min(w.size, -(-int(math.ceil((max(onsets) + window_s) * fs)) // every) * every)
        for tname in truths:
            truth = by_truth[tname]
            rig, model, nonlinear = truth_parts(setup, occupant, truth, w)

            def replay(force_n, samples=w.size):
                full = np.zeros(-(-w.size // every))
                full[:force_n.size] = force_n
                r = run_truth(model, rig, nonlinear, ReplayForce(full, 1.0 / rate), w, fs, SUBSTEPS,
                              force_limit_n=limit_n)
                # seat.vdv_mps175's own computation (FFT weighting), on any length of record
                return r, float(vibration_dose_value(apply_weighting(r.seat_acc[:samples], fs, weighting, method="fft"), fs))

            passive_run, passive = replay(np.zeros(1))
            # passive's seat VDV through the causal IIR weighting the bounds' certificates are on, whole record
            passive_iir = float(vibration_dose_value(apply_weighting(passive_run.seat_acc, fs, weighting,
                                                                     method="iir"), fs))
            kw = dict(substeps=SUBSTEPS, max_iter=max_iter, rounds=rounds, weighting=weighting)
            b = active_bound(model, nonlinear, w[:n_win], fs, rate, limit_n, stroke_m, onsets_s=onsets, **kw)
            a = active_bound(model, nonlinear, w[:n_win], fs, rate, limit_n, stroke_m,
                             starts=[np.zeros(b.force_n.size), b.force_n], **kw)
            entry = {"fingerprint": bound_fingerprint(spec, setup, occupant, index[name], truth),
                     "onsets_s": onsets, "window_end_s": n_win / fs, "passive_vdv_mps175": passive,
                     "passive_iir_vdv_mps175": passive_iir}
            for key, found in (("from_onset", b), ("clairvoyant", a)):
                # The bound is the optimum over the window: the replay's seat VDV up to its end (the
                # replay is causal, so the forces' zero after the window does not reach back).  Past it
                # the optimum's forces stop and the seat is released: not part of the bound.
                r, vdv = replay(found.force_n, n_win)
                entry[f"{key}_vdv_mps175"] = vdv
                entry[f"{key}_window_iir_vdv_mps175"] = float(found.vdv_iir_mps175)
                # No force sequence within the limits (stroke within the limit itself) has a lower IIR VDV over
                # the window, so none a lower one over the record: a certificate (None: a nonlinear truth)
                entry[f"{key}_certified_iir_vdv_mps175"] = found.certified_vdv_iir_mps175
                entry[f"{key}_stroke_max_m"] = float(np.max(np.abs(r.stroke[:n_win])))
                entry[f"{key}_force_max_n"] = float(np.max(np.abs(r.force[:n_win])))
                # The optimiser keeps its best point within the limit when it found one; a point past it
                # (too few rounds) is no bound: said here, and by the report.
                entry[f"{key}_within_stroke_limit"] = entry[f"{key}_stroke_max_m"] <= stroke_m * (1 + 1e-9)
                entry[f"{key}_seconds"] = float(found.seconds)
            out.setdefault(name, {})[tname] = entry
            if log is not None:
                log(f"{name} / {tname}: passive {passive:.4g}, bound (b) from onset {entry['from_onset_vdv_mps175']:.4g}, "
                    f"(a) clairvoyant {entry['clairvoyant_vdv_mps175']:.4g} m/s^1.75 "
                    f"({entry['from_onset_seconds'] + entry['clairvoyant_seconds']:.0f} s)")
    return {"format": BOUNDS_FORMAT, "version": 1, "study": spec.name,
            "settings": {"rate_hz": rate, "window_s": window_s if math.isfinite(window_s) else None,
                         "max_iter": max_iter, "rounds": rounds, "force_limit_n": limit_n, "stroke_limit_m": stroke_m},
            "bounds": out}


def load_shock_bounds(path, where: str) -> dict:
    """Read a bounds document written by :func:`shock_bounds` (``workbench study bounds``).

    Parameters
    ----------
    path : path-like
        The JSON file.
    where : str
        Who names it, for the error (e.g. ``"study.toml: [report] shock_bounds"``).

    Returns
    -------
    dict
        ``{INPUT: {TRUTH: entry}}``.

    Raises
    ------
    InputError
        A file that does not exist, is not JSON, or is not a bounds document.
    """
    path = Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError(f"{where}: cannot read '{path}': {exc.strerror or exc}") from None
    except ValueError as exc:
        raise InputError(f"{where}: '{path}' is not JSON ({exc})") from None
    if not isinstance(doc, dict) or doc.get("format") != BOUNDS_FORMAT or doc.get("version") != 1:
        raise InputError(f"{where}: '{path}' is not a shock-bounds document (format '{BOUNDS_FORMAT}', version 1: "
                         f"written by 'workbench study bounds')")
    bounds = doc.get("bounds")
    ok = isinstance(bounds, dict) and all(
        isinstance(t, dict) and all(isinstance(e, dict) and isinstance(e.get("fingerprint"), str)
                                    and isinstance(e.get("from_onset_vdv_mps175"), (int, float))
                                    and isinstance(e.get("clairvoyant_vdv_mps175"), (int, float))
                                    for e in t.values())
        for t in bounds.values())
    if not ok:
        raise InputError(f"{where}: '{path}': 'bounds' must map input -> truth -> an entry with fingerprint, "
                         f"from_onset_vdv_mps175 and clairvoyant_vdv_mps175")
    for name, truths in bounds.items():  # a VDV is finite and not negative (Python's json reads NaN and Infinity)
        for truth, e in truths.items():
            for key in ("from_onset_vdv_mps175", "clairvoyant_vdv_mps175"):
                value = e[key]
                if isinstance(value, bool) or not (math.isfinite(value) and value >= 0.0):
                    raise InputError(f"{where}: '{path}': bounds.{name}.{truth}.{key} must be a finite VDV >= 0, "
                                     f"got {value!r}")
    return bounds
