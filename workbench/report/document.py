"""A study run as a report: metrics.json, figures, time-series CSVs and index.html.

:func:`report_metrics` turns a :class:`~workbench.study.runner.StudyRun` into
the metrics.json document (schema in ``docs/studies.md``);
:func:`report_figures` draws its figures; :func:`write_report` writes
everything through one :class:`~workbench.fileio.OutputSet`, all or none.  A
report folder belongs to one study: a folder holding another study's report
(or files that are no report) is refused unless ``force``, and the files of an
earlier report that the new one does not rewrite are removed after it is in
place, so two reports are never mixed.
"""

from __future__ import annotations

import dataclasses
import gzip
import json
import math
from pathlib import Path

import numpy as np

from workbench import plugins, timing
from workbench.errors import InputError
from workbench.fileio import OutputSet, read_text
from workbench.naming import literal_text, unique_slugs
from workbench.provenance import provenance
from workbench.report.figures import (bode_figure, controller_styles, distribution_figure, front_figure,
                                      psd_figure, robustness_figure, style_of, time_history_figure,
                                      usage_figure, waterfall_figure)
from workbench.report.html import render_html
from workbench.report.metrics import assess_cases, case_metrics, has_metrics
from workbench.report.render import png_bytes, render_pngs, warm_up
from workbench.report.shock_figures import shock_bounds_figure, shock_figure, worst_event

__all__ = [
    "CSV_DIGITS",
    "MARGIN_KEYS",
    "case_entries",
    "check_output_folder",
    "report_figures",
    "report_margins",
    "ReportPrep",
    "report_metrics",
    "timeseries_path",
    "write_report",
]

#: Significant digits of the report's time-series CSVs: a metric recomputed from them agrees with
#: metrics.json to about 1e-8 (the report prints 4 digits); 17, exact float64, made the default
#: study's report 230 MB.
CSV_DIGITS = 9
#: Keys of a case's ``margins`` in metrics.json.
MARGIN_KEYS = ("gain_margin_db", "phase_margin_deg", "delay_margin_s", "crossover_hz", "sensitivity_peak")


def _main_case(case) -> bool:
    """A case of the study proper: not one of the ablation's and not a Monte Carlo occupant's."""
    return case.occupant.nominal and (case.truth is None or case.truth.ablation_of is None)


def timeseries_path(spec, case_run) -> str | None:
    """The report-relative path of a case's time-series CSV, or ``None`` when the report writes none.

    ``[report] timeseries`` (``spec.report_timeseries``): ``"all"`` every case
    that ran, ``"main"`` (the default) every such case except the ablation's
    and a Monte Carlo population's, ``"none"`` none.  The CSV is
    gzip-compressed, ``timeseries/<case_id>.csv.gz``.
    """
    if case_run.result is None:
        return None
    choice = getattr(spec, "report_timeseries", "main")
    if choice == "none" or (choice == "main" and not _main_case(case_run.case)):
        return None
    return f"timeseries/{case_run.case.case_id}.csv.gz"


#: gzip level of the time-series CSVs: 1 compresses the default study's 39.5 MB of CSV text to 17.0 MB in
#: 0.56 s, 6 to 15.6 MB in 2.8 s (9: 15.6 MB, 5.4 s).
CSV_GZIP_LEVEL = 1


def _case_csv_gz(case_run) -> bytes:
    """:func:`_csv_gz` of a case's result (a :class:`CaseRun` pickles to a worker; its result alone does not)."""
    return _csv_gz(case_run.result)


def _csv_gz(result) -> bytes:
    """A result's CSV text at :data:`CSV_DIGITS` digits, gzip-compressed (reproducible: no time stamp)."""
    return gzip.compress(result.to_csv_text(digits=CSV_DIGITS).encode("utf-8"), compresslevel=CSV_GZIP_LEVEL,
                         mtime=0)


def _jsonable(value):
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def _setup_record(setup) -> dict:
    actuator = {"model": type(setup.actuator).__name__,
                **{f.name: getattr(setup.actuator, f.name) for f in dataclasses.fields(setup.actuator)}}
    return {"axis": setup.axis, "seat": setup.seat.as_dict(), "actuator": actuator,
            "force_limit_n": setup.force_limit_n, "stroke_limit_m": setup.stroke_limit_m,
            "controller_rate_hz": setup.controller_rate_hz, "rig": setup.rig}


def report_metrics(run, prep=None) -> dict:
    """The metrics.json document of a study run.

    Parameters
    ----------
    run : workbench.study.runner.StudyRun
    prep : ReportPrep, optional
        The cases' metrics made while the study ran (the same numbers).

    Returns
    -------
    dict
        ``{"study", "cases", "truths", "redesigns", "fronts", "inputs", "provenance", "warnings"}``,
        and ``"shock_bounds"`` with ``[report] shock_bounds`` (:func:`_shock_bounds_block`)
        (``docs/studies.md``); ``warnings`` is the study's (``StudySpec.warnings``), one line each.
    """
    spec = run.spec
    cases = case_entries(run, prep=prep)
    prov = dict(provenance())
    prov.update({
        "seed": spec.seed,
        "study_file": {"path": spec.path, "sha256": spec.sha256, "text": spec.text},
        "parameter_sets": [{"occupant": o.name, "model": o.model, "source": o.source, "sha256": o.sha256,
                            "design_on": o.design_on, "values": o.parameters.as_dict()} for o in run.occupants],
        "setup": _setup_record(run.setup),
        "inputs": {name: r.description for name, r in run.records.items()},
        "duration_s": spec.duration_s,
        "floor_rate_hz": spec.floor_rate_hz,
        "daily_exposure_h": spec.daily_exposure_h,
        "shock_exposure": spec.shock_exposure.to_dict(),
        "front_note": run.front_note,
        "executor": run.executor,
    })
    study = {"name": spec.name, "title": spec.title, "description": spec.description, "file": spec.path,
             "sha256": spec.sha256}
    truths = {}
    for c in run.cases:
        t = c.case.truth
        if t is not None and t.name not in truths:
            truths[t.name] = t.to_json(run.setup.actuator)  # resolved: the seat's actuator included
    bounds, bound_warnings = _shock_bounds_block(run, cases)
    if bounds is not None:
        prov["shock_bounds_file"] = str(spec.shock_bounds_path)
    doc = {"study": study, "cases": cases, "truths": truths, "redesigns": _redesigns(spec, cases),
           "fronts": run.fronts, "inputs": _inputs_block(run), "provenance": prov,
           "warnings": list(spec.warnings) + bound_warnings}
    if bounds is not None:
        doc["shock_bounds"] = bounds
    return _jsonable(doc)


#: Keys of a bounds entry (:func:`workbench.study.bounds.shock_bounds`) copied into metrics.json.
BOUND_KEYS = ("onsets_s", "window_end_s", "from_onset_vdv_mps175", "clairvoyant_vdv_mps175",
              "from_onset_stroke_max_m", "clairvoyant_stroke_max_m", "from_onset_force_max_n",
              "clairvoyant_force_max_n", "from_onset_within_stroke_limit", "clairvoyant_within_stroke_limit",
              "from_onset_certified_iir_vdv_mps175", "clairvoyant_certified_iir_vdv_mps175", "passive_iir_vdv_mps175")


def _shock_bounds_block(run, cases: list) -> tuple[dict | None, list]:
    """metrics.json ``shock_bounds`` from the study's ``[report] shock_bounds`` file, and its warnings.

    ``{INPUT: {TRUTH: {bound keys..., "passive_vdv_mps175", "passive_controller", "controllers": {LABEL: {"vdv_mps175",
    "to_passive", "to_from_onset_bound"}}}}}`` over the nominal occupant's cases; an entry whose
    fingerprint is not this study's (another seat, record, truth, ...) is left out with a warning.
    """
    spec = run.spec
    if getattr(spec, "report_shock_bounds", None) is None:
        return None, []
    from workbench.study.bounds import bound_entries, load_shock_bounds, shock_bounds_warnings

    where = f"{spec.path}: [report] shock_bounds"
    stored = load_shock_bounds(spec.shock_bounds_path, where)
    nominal = next(o for o in run.occupants if o.nominal)
    # the same warnings as the study's own (StudySpec.warnings, from load time), for a spec built in code
    warnings = [w for w in shock_bounds_warnings(spec, stored, run.setup, nominal) if w not in spec.warnings]
    out = {}
    for name, tname, entry, status in bound_entries(stored, spec, run.setup, nominal):
        if status != "ok":
            continue
        row = {k: entry[k] for k in BOUND_KEYS if k in entry}
        # the bound's own occupant (its fingerprint's), and the passive seat by what it is, not by its label: two
        # nominal occupants mixed before, and a label "passive" on a skyhook was taken for the reference
        mine = [m for m in cases if m["input"] == name and m["truth"] == tname and m["occupant"] == nominal.name
                and m.get("status") in ("ok", "unstable") and m.get("seat", {}).get("vdv_mps175") is not None]
        reference = next((m for m in mine if m["family"] == "passive" and m["seat_kind"] == "passive"), None)
        passive = reference["seat"]["vdv_mps175"] if reference is not None else None
        row["passive_vdv_mps175"] = passive
        row["passive_controller"] = reference["controller"] if reference is not None else None
        b = entry["from_onset_vdv_mps175"]
        row["controllers"] = {
            m["controller"]: {"vdv_mps175": m["seat"]["vdv_mps175"],
                              "to_passive": (m["seat"]["vdv_mps175"] / passive) if passive else None,
                              "to_from_onset_bound": (m["seat"]["vdv_mps175"] / b) if b > 0 else None}
            for m in mine}
        out.setdefault(name, {})[tname] = row
    return out, warnings


def case_entries(run, timeseries: bool = True, prep=None) -> list:
    """metrics.json's ``cases`` of a study run (without their ``margins``), in case order.

    Each case's :func:`~workbench.report.metrics.case_metrics`, then the cross-case steps
    (:func:`~workbench.report.metrics.assess_cases`: the record tests against the passive seat and
    ``worse_than_passive``).  ``timeseries=False``: no CSV paths (a tune's trials write none).
    ``prep``: a :class:`ReportPrep` that made some cases' metrics while the study ran (with CSV paths).
    """
    spec = run.spec
    made = prep.metrics if prep is not None and timeseries else {}
    cases = [made[c.case.case_id] if c.case.case_id in made else
             case_metrics(c, run.setup, run.frequency_hz, spec.daily_exposure_h,
                          timeseries_path(spec, c) if timeseries else None, spec.shock_exposure) for c in run.cases]
    from workbench.study.inputs import shock_spans_s

    spans = {inp.name: shock_spans_s(inp, run.records[inp.name]) for inp in spec.inputs if inp.name in run.records}
    return assess_cases(run.cases, cases, run.setup, fade_in_s=spec.fade_in_s, shock_spans_s=spans)


#: Input kinds whose metrics.json entry lists shocks (workbench.study.inputs: what each lists).
SHOCK_KINDS = ("shocks", "shock", "bump", "pothole")


def _inputs_block(run) -> dict:
    """``{NAME: {"kind", "shocks": [{"time_s", "peak_mps2"}, ...]}}``, the shocks only for :data:`SHOCK_KINDS`."""
    out = {}
    for inp in run.spec.inputs:
        entry = {"kind": inp.kind}
        if inp.kind in SHOCK_KINDS:
            entry["shocks"] = [{"time_s": e.time_s, "peak_mps2": e.peak_mps2} for e in run.records[inp.name].shocks]
        out[inp.name] = entry
    return out


def _redesigns(spec, cases: list) -> list:
    """Each controller designed on a truth against the nominal design of its family and options, there.

    ``recovered`` is the share of the nominal design's degradation (its SEAT on
    the truth less its SEAT on the ideal truth) that the redesign wins back;
    ``None`` when a case is not ``ok`` or there is no degradation.
    """
    ideal = next((t.name for t in spec.truths if t.is_ideal), None)
    by = {(c["controller"], c["input"], c["occupant"], c["truth"]): c for c in cases}
    out = []
    for re in spec.controllers:
        if re.design_on is None:
            continue
        nominal = next((c for c in spec.controllers if c.design_on is None and c.family == re.family
                        and c.options == re.options), None)
        if nominal is None:
            continue
        for (ctrl, inp, occ, truth), case in by.items():
            if ctrl != re.name or truth != re.design_on:
                continue
            nom_t, nom_i = by.get((nominal.name, inp, occ, truth)), by.get((nominal.name, inp, occ, ideal))
            seat = {k: (e["seat_value"] if e is not None and e["status"] == "ok" else None)
                    for k, e in (("nominal_ideal", nom_i), ("nominal_truth", nom_t), ("redesign_truth", case))}
            entry = {"controller": re.name, "nominal": nominal.name, "truth": truth, "input": inp, "occupant": occ,
                     "status_nominal_truth": nom_t["status"] if nom_t else None, "status_redesign_truth": case["status"],
                     **{f"seat_{k}": v for k, v in seat.items()}, "recovered": None}
            if seat["redesign_truth"] is not None and seat["nominal_ideal"] is not None:
                if nom_t is not None and nom_t["status"] == "unstable":
                    entry["recovered"] = 1.0 if case["status"] == "ok" else None  # unstable -> stable
                elif seat["nominal_truth"] is not None and seat["nominal_truth"] > seat["nominal_ideal"]:
                    entry["recovered"] = ((seat["nominal_truth"] - seat["redesign_truth"])
                                          / (seat["nominal_truth"] - seat["nominal_ideal"]))
            out.append(entry)
    return out


def report_margins(run, prep=None) -> dict:
    """Margins of every active case's law at the actuator input, by case id (``metrics.json`` ``margins``).

    Each active case (the force-commanding families other than ``passive``,
    nominal occupants) gets :data:`MARGIN_KEYS` and ``stable``: its
    controller's linear law (an MPC's small-signal law, the unconstrained
    linearisation) on the linear part of the case's own plant: its occupant
    and, on a truth, the truth's occupant effects and actuator lag and delay
    (the delay as a Padé approximant), the loop broken at the force command
    at the controller's own rate.  The law is the design's, designed again here
    exactly as the run designed it (:func:`workbench.study.runner.design_controller`).
    The numbers come from the ``margins`` analysis the controllers register
    (``controllers.margins.margin_summary``), reached through
    :func:`workbench.plugins.analysis`.  A passive or semi-active case, or
    one without a linear law, gets ``None``; a margin that is not defined (no
    crossover, an unstable loop) is ``None``.

    Parameters
    ----------
    run : workbench.study.runner.StudyRun
    prep : ReportPrep, optional
        The margins of the cases it made while the study ran.

    Returns
    -------
    dict
        ``case_id -> dict or None``; without the ``margins`` analysis also
        ``"__note__"``: why (``provenance.margins_note`` in metrics.json).
    """
    from workbench.study.cases import expand_cases

    out = {c.case.case_id: None for c in run.cases}
    try:
        margins = plugins.analysis("margins")
    except InputError as exc:
        # No package registers it (or an install older than the entry point: pip install -e .):
        # every case's margins are null, and metrics.json's provenance says why.
        out["__note__"] = str(exc)
        return out
    made = prep.margins if prep is not None else {}
    designs, _ = expand_cases(run.spec, run.occupants)
    by_key = {d.key: d for d in designs}
    laws: dict = {}
    for cr in run.cases:
        cid = cr.case.case_id
        out[cid] = made[cid] if cid in made else _case_margins(run, cr, by_key, laws, margins)
    return out


def _case_margins(run, cr, by_key: dict, laws: dict, margins):
    """:func:`report_margins` of one case (``None`` where it has none); ``laws`` caches each design's law."""
    from workbench.simulation.interface import COMMAND_FORCE, small_signal_law_of
    from workbench.study.runner import design_controller, record_level_rms
    from workbench.study.schema import controller_command
    from workbench.study.truths import design_actuator, design_occupant

    case = cr.case
    if (cr.result is None or case.controller.family == "passive" or not case.occupant.nominal
            or controller_command(case.controller.family) != COMMAND_FORCE):
        return None
    design = by_key.get(case.design_key)
    if design is None:
        return None
    if design.key not in laws:
        try:
            level = record_level_rms(run.records[design.input.name])
            ctrl, ctx = design_controller(run.setup, design, level)
            law = small_signal_law_of(ctrl)
            laws[design.key] = None if law is None else (law, tuple(ctrl.measurement_names),
                                                         float(ctx.controller_rate_hz))
        except Exception:  # a design that fails here failed in the run too: its case says why
            laws[design.key] = None
    if laws[design.key] is None:
        return None
    law, names, rate_hz = laws[design.key]
    truth = case.truth
    occupant, actuator = case.occupant, None
    if truth is not None and not truth.is_ideal:  # the truth's linear part (a Gan, Hillis & Darling occupant's:
        # the truth simulator takes no other, so another's case failed and has no result, above)
        occupant = design_occupant(run.setup, occupant, truth, record_level_rms(run.records[case.input.name]))
        actuator = design_actuator(run.setup, truth)
    # the plant the case runs on (StudySetup.plant: either occupant model), with the delay's Pade for the margins
    plant = run.setup.plant(occupant, case.input, pade=True, actuator=actuator)
    try:
        m = margins(plant, law, names, rate_hz)
    except Exception:
        return None
    return {k: (float(m[k]) if m.get(k) is not None and math.isfinite(m[k]) else None)
            for k in MARGIN_KEYS} | {"stable": bool(m.get("stable"))}


class ReportPrep:
    """What :func:`write_report` needs of each case, made in this process as each case arrives.

    Passed as ``run_study(spec, on_case=prep)`` and then ``write_report(run, out, prep=prep)``: while the
    pool runs the other cases, this process (otherwise waiting) makes each finished case's metrics
    (:func:`~workbench.report.metrics.case_metrics`) and margins (:func:`report_margins`), with the same
    functions and arguments :func:`write_report` would call them with afterwards, so the report is the
    same.  A case whose step raises is left to :func:`write_report`.
    """

    def __init__(self):
        self.metrics: dict = {}
        """Case id -> its :func:`~workbench.report.metrics.case_metrics` (with its CSV path)."""
        self.margins: dict = {}
        """Case id -> its margins (:func:`report_margins`' value)."""
        self._laws: dict = {}
        self._by_key = None
        self._margins = None

    def __call__(self, case_run, run) -> None:
        """Make ``case_run``'s metrics and margins (``run``: the :class:`StudyRun` being made)."""
        spec, cid = run.spec, case_run.case.case_id
        try:
            self.metrics[cid] = case_metrics(case_run, run.setup, run.frequency_hz, spec.daily_exposure_h,
                                             timeseries_path(spec, case_run), spec.shock_exposure)
        except Exception:
            pass
        try:
            if self._by_key is None:
                from workbench.study.cases import expand_cases

                self._margins = plugins.analysis("margins")
                self._by_key = {d.key: d for d in expand_cases(spec, run.occupants)[0]}
            self.margins[cid] = _case_margins(run, case_run, self._by_key, self._laws, self._margins)
        except Exception:
            pass


def _label(case_run, truth: bool = True) -> str:
    """A case's figure label: its controller, the occupant it was designed on, its truth (``truth``)."""
    c = case_run.case
    extra = f" (designed on {c.occupant.design_on})" if c.occupant.design_on != c.occupant.name else ""
    if truth and c.truth is not None and c.truth.name != "ideal":
        extra += f" [{c.truth.name}]"
    return c.controller.name + extra


@literal_text()
def report_figures(run, metrics: dict, sink=None) -> dict:
    """Figures of the report, by file stem.

    Every figure draws a controller in one colour and line style, from one
    mapping (:func:`~workbench.report.figures.controller_styles` of the
    study's controller names).  Per input: the Bode plots of every case with
    a response (one figure per nominal occupant and study truth), the time
    histories (one per study truth) and the seat-acceleration PSD (one panel
    per study truth), and for an ISO 7096 input the front.

    Parameters
    ----------
    run : workbench.study.runner.StudyRun
    metrics : dict
        From :func:`report_metrics`.
    sink : callable, optional
        ``sink(stem, figure)``, called as each figure is built (the shock figures, the slowest to draw,
        first), e.g. to start drawing it on a pool while the others are built.

    Returns
    -------
    dict of str to (Figure, str)
        ``stem -> (figure, caption)``, in the report's order (whatever order ``sink`` saw).
    """
    figs = _Sinking(sink) if sink is not None else {}
    styles = controller_styles(c.name for c in run.spec.controllers)
    ok = {m["case_id"]: m for m in metrics["cases"] if has_metrics(m)}
    nominal = [o for o in run.occupants if o.nominal]
    front_occupant = run.occupants[0].design_on
    # Figure files are named after input and occupant labels; two labels with one slug
    # ('road 1', 'road-1') would otherwise overwrite each other's figure.
    inp_slug = unique_slugs(i.name for i in run.spec.inputs)
    occ_slug = unique_slugs(o.name for o in nominal)
    study_truths = [t for t in run.spec.truths if t.ablation_of is None]
    truth_slug = unique_slugs(t.name for t in study_truths)
    first_truth = study_truths[0].name if study_truths else "ideal"
    # The shock figures first (the slowest to draw: a sink starts them first), placed last as always.
    shock = _shock_figures(run, metrics, ok, inp_slug, styles)
    if sink is not None:
        for stem, (fig, _) in shock.items():
            figs.given(stem, fig)

    def truth_of(c) -> str:
        return c.case.truth.name if c.case.truth is not None else "ideal"

    def suffix(truth: str) -> str:  # the first truth keeps the stem a study without truths has
        return "" if truth == first_truth else f"_{truth_slug[truth]}"

    def on(c, inp, truth) -> bool:
        return c.case.input.name == inp.name and truth_of(c) == truth

    for inp in run.spec.inputs:
        for t in study_truths:
            where = "" if len(study_truths) == 1 else f", truth {t.name}"
            for occ in nominal:
                runs = [c for c in run.cases if on(c, inp, t.name) and c.case.occupant.name == occ.name
                        and c.response is not None]
                if runs:
                    stem = f"bode_{inp_slug[inp.name]}_{occ_slug[occ.name]}{suffix(t.name)}"
                    figs[stem] = (bode_figure(run.frequency_hz, {_label(c, False): c.response for c in runs},
                                              f"{inp.name}, occupant {occ.name}{where}: sampled closed loop",
                                              styles, {_label(c, False): c.response_source for c in runs}),
                                  f"Bode plots, input {inp.name}, occupant {occ.name}{where} (4–6 Hz band shaded)")
            first = [c for c in run.cases if on(c, inp, t.name) and c.case.occupant.name == nominal[0].name
                     and c.result is not None]
            if first:
                stem = f"time_{inp_slug[inp.name]}{suffix(t.name)}"
                figs[stem] = (time_history_figure({_label(c, False): c.result for c in first},
                                                  run.setup.stroke_limit_m, run.setup.force_limit_n,
                                                  f"{inp.name}, occupant {nominal[0].name}{where}", styles=styles),
                              f"Time histories, input {inp.name}, occupant {nominal[0].name}{where}, around the "
                              f"largest seat acceleration (dashed: stroke and force limits)")
        panels = {}
        for t in study_truths:
            res = {_label(c, False): c.result for c in run.cases if on(c, inp, t.name)
                   and c.case.occupant.name == nominal[0].name and c.result is not None}
            if res:
                panels[f"truth {t.name}" if len(study_truths) > 1 else inp.name] = res
        if panels:
            figs[f"psd_{inp_slug[inp.name]}"] = (
                psd_figure(panels, f"{inp.name}, occupant {nominal[0].name}: seat acceleration PSD (Welch)", styles),
                f"Seat-acceleration power spectral density, input {inp.name}, occupant {nominal[0].name}, every "
                f"controller (Welch, Hann, 8 s segments; 4–6 Hz band shaded)")
        if inp.kind == "iso7096" and run.spec.front_points > 0:
            chosen = [c for c in run.cases if c.case.input.name == inp.name and c.case.case_id in ok
                      and c.case.occupant.name == front_occupant]
            points = {_label(c): (ok[c.case.case_id]["stroke_rms_m"], ok[c.case.case_id]["head"]["aw_mps2"])
                      for c in chosen}
            truths = {_label(c): (truth_of(c), c.case.truth is not None and c.case.truth.ablation_of is not None)
                      for c in chosen}
            stem = f"front_{inp_slug[inp.name]}"
            figs[stem] = (front_figure(run.fronts.get(inp.name), points, f"{inp.name}, occupant {front_occupant}",
                                       run.front_note or "not computed", styles, truths),
                          f"Limit-of-linear-control front, input {inp.name}, with each case's point (colour: "
                          f"controller, marker: truth)")
    good = [m for m in metrics["cases"] if has_metrics(m)]
    study_truth_names = [t.name for t in run.spec.truths]
    nominal_cases = [m for m in good if m["nominal_occupant"] and m["truth"] in study_truth_names]
    if nominal_cases:
        figs["usage"] = (usage_figure(nominal_cases, "stroke and force against their limits", styles),
                         "Stroke and force use against their limits, with end-stop contacts (nominal occupants, "
                         "every truth of the study)")
    figs.update(_truth_figures(run, metrics, styles))
    drawn = [m for m in good if not m["nominal_occupant"]]
    if drawn:
        figs["distribution"] = (distribution_figure(drawn, f"{len(drawn)} drawn occupants"),
                                "Distributions over the occupant population (box: quartiles, triangle: mean)")
    figs.update(shock)
    return dict(figs)


class _Sinking(dict):
    """:func:`report_figures`' figures, each given to ``sink`` as it is stored (once: :meth:`given`)."""

    def __init__(self, sink):
        super().__init__()
        self._sink, self._given = sink, set()

    def given(self, stem, fig) -> None:
        """Give ``fig`` to the sink now, once."""
        if id(fig) not in self._given:
            self._given.add(id(fig))
            self._sink(stem, fig)

    def __setitem__(self, stem, value):
        super().__setitem__(stem, value)
        self.given(stem, value[0])

    def update(self, other=(), **kwargs):
        for stem, value in dict(other, **kwargs).items():
            self[stem] = value


@literal_text()
def _shock_figures(run, metrics: dict, ok: dict, inp_slug: dict, styles: dict | None = None) -> dict:
    """One shock figure per input with shocks (:data:`SHOCK_KINDS`): its worst event, a column per truth."""
    figs = {}
    occupant = next(o.name for o in run.occupants if o.nominal)
    truths = [t.name for t in run.spec.truths]
    for inp in run.spec.inputs:
        event = worst_event(metrics["inputs"].get(inp.name, {}).get("shocks"))
        if event is None:
            continue
        columns = {}
        for c in run.cases:
            truth = c.case.truth.name if c.case.truth is not None else "ideal"
            if (c.case.input.name == inp.name and c.case.occupant.name == occupant and truth in truths
                    and c.result is not None and c.case.case_id in ok):
                columns.setdefault(truth, {})[c.case.controller.name] = (c.result, ok[c.case.case_id])
        if columns:
            from workbench.study.truths import endstop_travel_m

            # each truth's stops where its end-stop effect puts them (the contact count's travel), not the seat's
            # stroke limit for every column
            by_truth = {t.name: t for t in run.spec.truths}
            stops = {name: endstop_travel_m(by_truth[name], run.setup.stroke_limit_m) if name in by_truth
                     else run.setup.stroke_limit_m for name in columns}
            figs[f"shock_{inp_slug[inp.name]}"] = (
                shock_figure(columns, event, stops, f"{inp.name}, occupant {occupant}: worst event", styles,
                             axis=run.setup.axis),
                f"Shock input {inp.name}: its largest shock ({event['peak_mps2']:.3g} m/s² at {event['time_s']:g} s), "
                f"seat acceleration, ISO 2631-5 spinal response and stroke against the stops per controller; "
                f"Dz and injury probability per controller (each truth a column)")
    if metrics.get("shock_bounds"):
        figs["shock_bounds"] = (
            shock_bounds_figure(metrics["shock_bounds"], styles),
            "Seat VDV per controller on each shock input and truth (nominal occupant) against the active bounds "
            "(workbench study bounds): (b) from onset, what a causal law without preview cannot beat; (a) "
            "clairvoyant, knowing the whole record; and 0.70 x passive's VDV (issue 23's target)")
    return figs


@literal_text()  # titles, legends and ticks carry user labels, which may hold '$'
def _truth_figures(run, metrics: dict, styles: dict | None = None) -> dict:
    """The waterfall per controller and input (``ablation``), and the robustness map (six truths or more)."""
    figs = {}
    entries = {(m["controller"], m["input"], m["occupant"], m["truth"]): m for m in metrics["cases"]}
    nominal = [o.name for o in run.occupants if o.nominal]
    truths = list(run.spec.truths)
    if run.spec.ablation:
        parts = {}  # truth -> the names of its parts alone, in case order
        for name, t in metrics["truths"].items():
            if t.get("ablation_of") not in (None, "(waterfall start)"):
                parts.setdefault(t["ablation_of"], []).append(name)
        ideal = next((t.name for t in truths if t.is_ideal), "ideal")
        ctrl_slug = unique_slugs(c.name for c in run.spec.controllers)
        inp_slug = unique_slugs(i.name for i in run.spec.inputs)
        truth_slug = unique_slugs(t.name for t in truths)
        for t in truths:
            if t.name not in parts:
                continue
            for ctrl in run.spec.controllers:
                for inp in run.spec.inputs:
                    occ = nominal[0]
                    names = [ideal] + parts[t.name] + [t.name]
                    steps = [(n.replace(f"{t.name}: ", ""), entries[(ctrl.name, inp.name, occ, n)]) for n in names
                             if (ctrl.name, inp.name, occ, n) in entries]
                    stem = f"waterfall_{ctrl_slug[ctrl.name]}_{inp_slug[inp.name]}_{truth_slug[t.name]}"
                    figs[stem] = (waterfall_figure(steps, f"{ctrl.name} on {inp.name}: ideal -> {t.name}",
                                                   style_of(ctrl.name, styles).get("color")),
                                  f"Where the promise goes: {ctrl.name} on {inp.name}, SEAT on the ideal truth, "
                                  f"with each part of '{t.name}' alone, then all of it")
    if len(truths) >= 6:
        rows = [t.name for t in truths]
        cols = [f"{c.name} / {i.name}" + (f" / {o}" if len(nominal) > 1 else "") for c in run.spec.controllers
                for i in run.spec.inputs for o in nominal]
        cells = {}
        for (c, i, o, t), m in entries.items():
            if o in nominal and t in rows:
                cells[(t, f"{c} / {i}" + (f" / {o}" if len(nominal) > 1 else ""))] = m
        figs["robustness_map"] = (robustness_figure(cells, rows, cols, "stable / stop contacts / SEAT per truth"),
                                  "Robustness map: each truth (row) for each controller and input (column); green "
                                  "stable without stop contact, orange with stop contacts, red unstable or failed")
    return figs


def _figure_pool(workers: int, n_figures: int):
    """(pool or None, close): local processes to draw the figures on, when more than one is asked for."""
    n = min(int(workers), n_figures)
    if n <= 1:
        return None, lambda: None
    from workbench.pool import process_pool

    try:
        return process_pool(n, "spawn")
    except (OSError, ValueError):  # no processes to be had: draw here
        return None, lambda: None


def _made(future, make, arg) -> bytes:
    """``make(arg)`` from its worker's ``future``, or made here (no pool, or the trip failed: e.g. a figure that
    does not pickle)."""
    if future is not None:
        try:
            return timing.unwrap(future.result())
        except Exception:
            timing.mark(f"made here: {getattr(make, '__name__', make)}")
    return make(arg)


def check_output_folder(out_dir, study_name: str, force: bool = False) -> list[str]:
    """Refuse a folder that holds another study's report (or other files), unless ``force``.

    Parameters
    ----------
    out_dir : path-like
    study_name : str
    force : bool

    Returns
    -------
    list of str
        The files of the report already there (relative paths), to be replaced.

    Raises
    ------
    InputError
        The folder is a file, holds another study's report, or holds files
        that are no report, and ``force`` is not set.
    """
    out = Path(out_dir)
    if not out.exists():
        return []
    if not out.is_dir():
        raise InputError(f"{out}: is not a folder")
    metrics = out / "metrics.json"
    if metrics.is_file():
        try:
            old = json.loads(read_text(metrics))
            old_name = old["study"]["name"]
            files = list(old["provenance"].get("report_files", []))
        except (ValueError, KeyError, TypeError):
            if not force:
                raise InputError(f"{out}: holds a metrics.json that is no study report; "
                                 f"use --force to replace it") from None
            return []
        if old_name != study_name and not force:
            raise InputError(f"{out}: holds the report of study '{old_name}', not '{study_name}'; "
                             f"choose another --out or use --force to replace it")
        return [f for f in files if isinstance(f, str) and ".." not in Path(f).parts and not Path(f).is_absolute()]
    if any(out.iterdir()) and not force:
        raise InputError(f"{out}: is not empty and holds no study report; choose another --out or use --force")
    return []


def write_report(run, out_dir, *, force: bool = False, workers: int = 1, pool=None,
                 prep: ReportPrep | None = None) -> tuple[dict, list[Path]]:
    """Write the report of a study run into ``out_dir``, all or none.

    Parameters
    ----------
    run : workbench.study.runner.StudyRun
    out_dir : path-like
    force : bool
        Replace another study's report.
    workers : int
        Local processes to draw the figures on (:func:`workbench.report.render.render_pngs`) while
        this process computes the margins and compresses the time series; 1: all in this process.
        The files are the same either way.
    pool : concurrent.futures.Executor, optional
        Draw on this pool (the study's: :func:`workbench.pool.process_pool`), which the caller closes,
        instead of starting ``workers`` processes.
    prep : ReportPrep, optional
        The cases' metrics and margins made while the study ran (``run_study(on_case=prep)``).

    Returns
    -------
    metrics : dict
        The metrics.json document (:func:`report_metrics`, each case with its
        ``margins`` from :func:`report_margins`).
    paths : list of Path
        Every file written.

    Raises
    ------
    InputError
        As :func:`check_output_folder`, or a write failure (nothing is left).
    """
    import matplotlib.pyplot as plt  # noqa: F401 - figures are Figure objects; pyplot only for backends

    timing.mark("write_report")
    out = Path(out_dir)
    old_files = check_output_folder(out, run.spec.name, force)
    if pool is not None:
        close = lambda: None  # noqa: E731 - the caller's pool
    else:
        pool, close = _figure_pool(workers, len(run.cases))
        if pool is not None:  # the workers start and import matplotlib while the figures are built here
            for _ in range(int(workers)):
                pool.submit(warm_up)
    timing.mark("report pool made")
    try:
        # The time series' text and compression go to the pool first, while this process makes the metrics
        # and builds the figures (the workers would wait for them otherwise); without a pool they are made
        # here when asked for.
        csv_jobs = {path: (pool.submit(timing.timed_call, f"csv {path}", _case_csv_gz, c) if pool is not None
                           else None, c.result)
                    for c in run.cases if (path := timeseries_path(run.spec, c)) is not None}
        metrics = report_metrics(run, prep)
        timing.mark("report metrics")
        # The figures behind them, each drawn on the pool as soon as it is built (from the cases' metrics; the
        # margins are not drawn), while this process builds the next and then computes the margins (those
        # ReportPrep did not make).
        drawing = {}
        figs = report_figures(run, metrics, sink=None if pool is None else
                              lambda stem, fig: drawing.update(render_pngs({stem: fig}, pool)))
        timing.mark("report figures built")
        if pool is None:
            drawing = render_pngs({stem: fig for stem, (fig, _) in figs.items()}, None)
        margins = report_margins(run, prep)
        timing.mark("report margins")
        for entry in metrics["cases"]:
            entry["margins"] = _jsonable(margins.get(entry["case_id"]))
        if "__note__" in margins:
            metrics["provenance"]["margins_note"] = margins["__note__"]
        csvs = {path: _made(job, _csv_gz, result) for path, (job, result) in csv_jobs.items()}
        timing.mark("report csvs")
        pngs = {stem: (_made(drawing[stem], png_bytes, fig), caption) for stem, (fig, caption) in figs.items()}
        timing.mark("report pngs")
    finally:
        close()
    timing.mark("report pool closed")
    files = ["index.html", "metrics.json"] + [f"figures/{s}.png" for s in pngs] + list(csvs)
    metrics["provenance"]["report_files"] = files
    html = render_html(metrics, pngs)
    with OutputSet() as outputs:
        for stem, (data, _) in pngs.items():
            outputs.write_bytes(out / "figures" / f"{stem}.png", data)
        for path, data in csvs.items():
            outputs.write_bytes(out / path, data)
        outputs.write_text(out / "index.html", html)
        outputs.write_text(out / "metrics.json", json.dumps(metrics, indent=1, allow_nan=False) + "\n")
        written = list(outputs.paths)
    for stale in sorted(set(old_files) - set(files)):
        (out / stale).unlink(missing_ok=True)
    for sub in ("figures", "timeseries"):
        folder = out / sub
        if folder.is_dir() and not any(folder.iterdir()):
            folder.rmdir()
    timing.mark("report written")
    return metrics, written
