"""The report's index.html: one self-contained page, figures embedded as base64 PNG.

Every number in the tables is rendered from the metrics.json document itself
and carries its source in ``data-key`` / ``data-value`` attributes (the exact
value; the text is that value times ``data-scale`` to 4 significant digits), so
a test can check that the page and metrics.json agree.  The page loads nothing
from outside (no scripts, fonts or style sheets), so it opens offline.
"""

from __future__ import annotations

import base64
import html
import json
import math

__all__ = [
    "format_number",
    "render_html",
]

_CSS = """
body{font-family:sans-serif;margin:2em;max-width:1200px;color:#222}
table{border-collapse:collapse;margin:1em 0;font-size:0.85em}
th,td{border:1px solid #bbb;padding:3px 6px}
th{background:#eee}
td.num{text-align:right;font-variant-numeric:tabular-nums}
td.error{color:#a00}
td.worse{color:#a50;font-weight:bold}
tr.bad td{background:#fee}
img{max-width:100%;border:1px solid #ddd}
figure{margin:1.5em 0}
pre{background:#f6f6f6;padding:1em;overflow:auto;font-size:0.8em}
"""

# (header, key path, scale) of the summary and ISO tables
_SUMMARY = (("SEAT (aw)", "seat_value", 1.0), ("SEAT (VDV)", "seat_value_vdv", 1.0),
            ("head aw m/s²", "head.aw_mps2", 1.0), ("|H head| max 4–6 Hz", "head_transmissibility_4_6hz_max", 1.0),
            ("stroke r.m.s. mm", "stroke_rms_m", 1e3), ("stroke max mm", "stroke_max_m", 1e3),
            ("force r.m.s. N", "force_rms_n", 1.0), ("force max N", "force_max_n", 1.0),
            ("samples over stroke limit", "limit_violations.stroke_samples", 1.0),
            ("samples over force limit", "limit_violations.force_samples", 1.0),
            ("end-stop contact samples", "endstop_contact_samples", 1.0))
_ISO = (("aw m/s²", "aw_mps2", 1.0), ("VDV m/s^1.75", "vdv_mps175", 1.0), ("MTVV m/s²", "mtvv_mps2", 1.0),
        ("crest factor", "crest_factor", 1.0), ("A(8) m/s²", "a8_mps2", 1.0))
#: ISO 2631-5:2018 columns of the ISO table (the seat rows carry them).
_SPINE = (("Dz m/s²", "dz_mps2", 1.0), ("Sd MPa", "sd_mpa", 1.0), ("R", "r_factor", 1.0),
          ("injury probability %", "injury_probability", 100.0))


def format_number(value, scale: float = 1.0) -> str:
    """The table text of a number: ``value * scale`` to 4 significant digits ("–" for none)."""
    if value is None:
        return "–"
    if isinstance(value, int) and scale == 1.0:
        return str(value)
    return f"{value * scale:.4g}"


def _get(entry: dict, path: str):
    value = entry
    for part in path.split("."):
        value = value[part]
    return value


def _num(entry: dict, path: str, scale: float) -> str:
    value = _get(entry, path)
    attrs = (f'data-case="{html.escape(entry["case_id"])}" data-key="{path}" '
             f'data-value="{html.escape(json.dumps(value))}" data-scale="{scale!r}"')
    return f'<td class="num" {attrs}>{format_number(value, scale)}</td>'


def _esc(text) -> str:
    return html.escape(str(text))


def _case_head(entry: dict) -> str:
    return "".join(f"<td>{_esc(entry[k])}</td>" for k in ("controller", "input", "occupant", "truth"))


def _status_cell(e: dict) -> str:
    """The summary's last column: unstable (why), worse than passive, or ok."""
    worse = e.get("worse_than_passive")
    if e["status"] == "unstable":
        text = f"unstable: {e['unstable']['reason']}"
    elif worse:
        text = "worse than passive"
    else:
        text = "ok" if worse is False else "ok (no passive case to compare with)"
    cls = "error" if e["status"] == "unstable" else ("worse" if worse else "status")
    return f'<td class="{cls}" data-status="{html.escape(e["status"])}" ' \
           f'data-worse="{html.escape(json.dumps(worse))}">{_esc(text)}</td>'


def _summary_table(cases: list) -> str:
    head = "".join(f"<th>{_esc(h)}</th>" for h in ("controller", "input", "occupant", "truth",
                                                   *(c[0] for c in _SUMMARY), "status"))
    rows = []
    for e in cases:
        if e["status"] != "ok" and "seat_value" not in e:
            why = e["error"] if e["status"] == "failed" else e["unstable"]["reason"]
            rows.append(f'<tr class="bad">{_case_head(e)}<td class="error" colspan="{len(_SUMMARY) + 1}">'
                        f'{_esc(e["status"])}: {_esc(why)}</td></tr>')
            continue
        # ok, or unstable with the numbers of its (finite) record
        over = e["limit_violations"]["stroke_samples"] + e["limit_violations"]["force_samples"]
        cells = "".join(_num(e, key, scale) for _, key, scale in _SUMMARY)
        bad = over or e["status"] != "ok" or e.get("worse_than_passive")
        rows.append(f'<tr{" class=bad" if bad else ""}>{_case_head(e)}{cells}{_status_cell(e)}</tr>')
    return f"<table><tr>{head}</tr>{''.join(rows)}</table>"


def _iso_table(cases: list) -> str:
    head = "<th>controller</th><th>input</th><th>occupant</th><th>truth</th><th>where</th>" + \
           "".join(f"<th>{_esc(h)}</th>" for h, _, _ in _ISO) + "<th>comfort (ISO 2631-1 C)</th><th>A(8) status</th>" + \
           "".join(f"<th>{_esc(h)} (ISO 2631-5)</th>" for h, _, _ in _SPINE)
    rows = []
    for e in cases:
        if e["status"] != "ok":
            continue
        for where in ("seat", "head", "floor"):
            cells = "".join(_num(e, f"{where}.{key}", scale) for _, key, scale in _ISO)
            spine = "".join(_num(e, f"{where}.{key}", scale) if key in e[where] else "<td></td>"
                            for _, key, scale in _SPINE)
            rows.append(f"<tr>{_case_head(e)}<td>{where}</td>{cells}<td>{_esc(e[where]['comfort'])}</td>"
                        f"<td>{_esc(e[where]['a8_status'])}</td>{spine}</tr>")
    return f"<table><tr>{head}</tr>{''.join(rows)}</table>"


def _truths_table(metrics: dict) -> str:
    """Each controller and input with the study's truths side by side: SEAT, stroke, stop contacts, status."""
    truths = [n for n, t in metrics.get("truths", {}).items() if t.get("ablation_of") is None]
    if len(truths) < 2:
        return ""
    rows, order = {}, []
    for e in metrics["cases"]:
        if not e["nominal_occupant"] or e["truth"] not in truths:
            continue
        key = (e["controller"], e["input"], e["occupant"])
        if key not in rows:
            rows[key], _ = {}, order.append(key)
        rows[key][e["truth"]] = e
    head = "<th>controller</th><th>input</th><th>occupant</th>" + "".join(
        f"<th>{_esc(t)}: SEAT</th><th>{_esc(t)}: stroke r.m.s. mm</th><th>{_esc(t)}: stop contacts</th>"
        for t in truths)
    body = []
    for key in order:
        cells = "".join(f"<td>{_esc(k)}</td>" for k in key)
        for t in truths:
            e = rows[key].get(t)
            if e is None:
                cells += "<td></td><td></td><td></td>"
            elif e["status"] != "ok":
                cells += f'<td class="error" colspan="3">{_esc(e["status"])}</td>'
            else:
                cells += (_num(e, "seat_value", 1.0) + _num(e, "stroke_rms_m", 1e3)
                          + _num(e, "endstop_contact_samples", 1.0))
        body.append(f"<tr>{cells}</tr>")
    return (f"<h2>Truths side by side</h2><table><tr>{head}</tr>{''.join(body)}</table>"
            + _truth_parts_list(metrics, truths))


def _truth_parts_list(metrics: dict, truths: list) -> str:
    """What each truth runs: its resolved effects (the seat's actuator where it has no actuator-lag)."""
    items = []
    for name in truths:
        t = metrics["truths"][name]
        parts = list(t.get("effects", []))
        if t.get("actuator") == "seat":
            parts[-1] += " (the seat's actuator)"
        elif t.get("actuator") == "truth":
            parts = [p + (" (in place of the seat's actuator)" if p.startswith("actuator-lag") else "") for p in parts]
        if any(t.get("sensors", {}).values()):
            parts.append("sensors " + ", ".join(f"{k} {v:g}" for k, v in t["sensors"].items() if v))
        if t.get("force_limit_n") is not None:
            parts.append(f"force limit {t['force_limit_n']:g} N")
        items.append(f"<li><b>{_esc(name)}</b>: {_esc('; '.join(parts) or 'the design model')}</li>")
    return f"<p>What each truth runs (resolved effects):</p><ul>{''.join(items)}</ul>"


_KIND_ORDER = {"passive": 0, "semi-active": 1, "active": 2}


def _seat_kinds_table(cases: list) -> str:
    """Passive, semi-active and active seats on every truth: SEAT, head aw, stroke and power (nominal occupants).

    Shown when the study has a semi-active case; the best SEAT of each kind on
    each truth and input is in bold.
    """
    rows = [e for e in cases if e.get("nominal_occupant") and e.get("seat_kind") in _KIND_ORDER]
    if not any(e["seat_kind"] == "semi-active" for e in rows):
        return ""
    truths = list(dict.fromkeys(e["truth"] for e in rows))
    rows.sort(key=lambda e: (truths.index(e["truth"]), e["input"], e["occupant"], _KIND_ORDER[e["seat_kind"]]))
    best = {}
    for e in rows:
        if e["status"] == "ok":
            key = (e["truth"], e["input"], e["occupant"], e["seat_kind"])
            best[key] = min(best.get(key, math.inf), e["seat_value"])
    head = "".join(f"<th>{h}</th>" for h in ("truth", "input", "occupant", "seat", "controller", "SEAT",
                                              "head aw m/s²", "stroke r.m.s. mm", "power mean W", "power peak W"))
    body = []
    for e in rows:
        cells = "".join(f"<td>{_esc(e[k])}</td>" for k in ("truth", "input", "occupant", "seat_kind", "controller"))
        if e["status"] != "ok":
            cells += f'<td class="error" colspan="5">{_esc(e["status"])}</td>'
        else:
            seat = _num(e, "seat_value", 1.0)
            if e["seat_value"] == best[(e["truth"], e["input"], e["occupant"], e["seat_kind"])]:
                seat = seat.replace(">", "><b>", 1).replace("</td>", "</b></td>", 1)
            cells += (seat + _num(e, "head.aw_mps2", 1.0) + _num(e, "stroke_rms_m", 1e3)
                      + _num(e, "power_mean_w", 1.0) + _num(e, "power_peak_w", 1.0))
        body.append(f"<tr>{cells}</tr>")
    return ("<h2>Passive, semi-active and active seats</h2><p>The same seat frame, spring and occupant on "
            "every truth: the passive and active seats with the fixed damper (and the actuator), the "
            "semi-active seat with the controllable damper in its place.  Power: the actuator's mechanical "
            "power, the positive part of force × stroke velocity (0 for passive and semi-active seats); "
            f"bold: the best SEAT of each kind.</p><table><tr>{head}</tr>{''.join(body)}</table>")


def _redesign_table(metrics: dict) -> str:
    """The nominal design against the redesign on the truth it was redesigned for."""
    rows = metrics.get("redesigns") or []
    if not rows:
        return ""
    head = "".join(f"<th>{_esc(h)}</th>" for h in (
        "redesign", "nominal", "truth", "input", "nominal on ideal: SEAT", "nominal on truth: SEAT",
        "redesign on truth: SEAT", "degradation recovered"))

    def cell(v, scale=1.0):
        return f'<td class="num">{format_number(v, scale)}</td>'

    body = "".join(
        f"<tr><td>{_esc(r['controller'])}</td><td>{_esc(r['nominal'])}</td><td>{_esc(r['truth'])}</td>"
        f"<td>{_esc(r['input'])}</td>{cell(r['seat_nominal_ideal'])}"
        + (cell(r['seat_nominal_truth']) if r['status_nominal_truth'] == 'ok'
           else f'<td class="error">{_esc(r["status_nominal_truth"])}</td>')
        + (cell(r['seat_redesign_truth']) if r['status_redesign_truth'] == 'ok'
           else f'<td class="error">{_esc(r["status_redesign_truth"])}</td>')
        + f"{cell(r['recovered'], 100.0)}</tr>" for r in rows)
    return (f"<h2>Redesign on the truth</h2><p>Degradation recovered: (nominal on truth - redesign on truth) / "
            f"(nominal on truth - nominal on ideal), in percent.</p><table><tr>{head}</tr>{body}</table>")


_MARGINS = (("gain margin dB", "margins.gain_margin_db", 1.0), ("phase margin deg", "margins.phase_margin_deg", 1.0),
            ("delay margin ms", "margins.delay_margin_s", 1e3), ("crossover Hz", "margins.crossover_hz", 1.0),
            ("|S| peak", "margins.sensitivity_peak", 1.0))


def _margins_table(metrics: dict) -> str:
    """Gain, phase and delay margins at the actuator input and the |S| peak of every active case that has them.

    The ablation's cases are left out (each part of a truth alone: metrics.json has their margins too).
    """
    parts = {n for n, t in metrics.get("truths", {}).items() if t.get("ablation_of") is not None}
    rows = [e for e in metrics["cases"] if e.get("margins") and e["truth"] not in parts]
    if not rows:
        return ""
    head = "".join(f"<th>{_esc(h)}</th>" for h in ("controller", "input", "occupant", "truth", "loop",
                                                   *(m[0] for m in _MARGINS)))
    body = "".join(f"<tr>{_case_head(e)}<td>{'stable' if e['margins']['stable'] else 'unstable'}</td>"
                   + "".join(_num(e, key, scale) for _, key, scale in _MARGINS) + "</tr>" for e in rows)
    return ("<h2>Stability margins at the actuator input</h2><p>Each active controller's linear law (an MPC's "
            "unconstrained small-signal law) on the linear part of its case's plant (the truth's occupant, actuator "
            "lag and delay), the loop broken at the force command: gain margin (the smallest gain increase that "
            "destabilises it), phase margin and delay margin (the extra actuator delay it tolerates) at the gain "
            "crossover, and the peak of the sensitivity |S| = |1 / (1 + L)|; – where not defined.</p>"
            f"<table><tr>{head}</tr>{body}</table>")


def _wrap(html_text: str, n_rows: int, what: str) -> str:
    if n_rows <= 40:
        return html_text
    return f"<details><summary>{_esc(what)} ({n_rows} rows)</summary>{html_text}</details>"


def _figure(stem: str, data: bytes, caption: str) -> str:
    return (f'<figure id="fig-{_esc(stem)}"><img alt="{_esc(caption)}" '
            f'src="data:image/png;base64,{base64.b64encode(data).decode()}"><figcaption>{_esc(caption)}'
            f"</figcaption></figure>")


def _certified_over_passive(row: dict) -> str:
    """The from-onset certificate over passive's VDV in the same (IIR) weighting, or a dash without one."""
    cert, passive = row.get("from_onset_certified_iir_vdv_mps175"), row.get("passive_iir_vdv_mps175")
    return format_number(cert / passive) if cert is not None and passive else "–"


def _bounds_table(bounds: dict | None) -> str:
    """metrics.json ``shock_bounds`` as a table: passive, the best active controller, the bounds."""
    if not bounds:
        return ""
    rows = []
    for name, per_truth in bounds.items():
        for truth, row in per_truth.items():
            active = {k: v for k, v in row["controllers"].items() if k != row.get("passive_controller")}
            best = min(active, key=lambda k: active[k]["vdv_mps175"]) if active else None
            b = row["from_onset_vdv_mps175"]
            cells = [name, truth, format_number(row.get("passive_vdv_mps175")),
                     _esc(best or "–"), format_number(active[best]["vdv_mps175"]) if best else "–",
                     format_number(active[best]["to_passive"]) if best else "–",
                     format_number(b), format_number(row["clairvoyant_vdv_mps175"]),
                     format_number(b / row["passive_vdv_mps175"]) if row.get("passive_vdv_mps175") else "–",
                     _certified_over_passive(row)]
            rows.append("<tr>" + "".join(f"<td>{_esc(c)}</td>" if i < 2 else f"<td class='num'>{c}</td>"
                                         for i, c in enumerate(cells)) + "</tr>")
    return ("<p>The active bounds (<code>workbench study bounds</code>, docs/controllers.md \"Bounds on shocks\"): "
            "(b) from onset is the least seat VDV a force within the limit can reach with the stroke within its "
            "limit acting only from the shock's onset, which no causal controller without preview beats; (a) knows "
            "the whole record.  On a linear truth (b) carries a certificate, a VDV no force within the limits can go "
            "below whether or not the optimiser converged (causal Wk weighting, over passive's in the same "
            "weighting): at or above 1, no force within the limits that keeps the travel is at or below passive.  "
            "Every controller's figure is in metrics.json <code>shock_bounds</code>.</p>"
            "<table><tr><th>input</th><th>truth</th><th>passive VDV</th><th>best active</th><th>its VDV</th>"
            "<th>/ passive</th><th>bound (b) from onset</th><th>bound (a) clairvoyant</th><th>(b) / passive</th>"
            "<th>certified (b) / passive</th></tr>"
            + "".join(rows) + "</table>")


def _shocks_section(metrics: dict, pngs: dict) -> str:
    """The inputs with shocks (metrics.json ``inputs``): how many, the largest, and their shock figures."""
    rows = [(name, e) for name, e in metrics.get("inputs", {}).items() if e.get("shocks")]
    if not rows:
        return ""
    body = "".join(
        f"<tr><td>{_esc(name)}</td><td>{_esc(e['kind'])}</td><td class='num'>{len(e['shocks'])}</td>"
        f"<td class='num'>{format_number(max((s['peak_mps2'] for s in e['shocks']), key=abs))}</td></tr>"
        for name, e in rows)
    figs = "".join(_figure(stem, data, caption) for stem, (data, caption) in pngs.items() if stem.startswith("shock_"))
    return ("<h2>Shocks</h2>" + _bounds_table(metrics.get("shock_bounds")) + "<p>Each input's shocks are listed in metrics.json <code>inputs</code> (onset "
            "<code>time_s</code>, signed floor <code>peak_mps2</code>); the figures show each input's largest.</p>"
            "<table><tr><th>input</th><th>kind</th><th>shocks</th><th>largest floor peak m/s²</th></tr>"
            f"{body}</table>{figs}")


def render_html(metrics: dict, pngs: dict) -> str:
    """The index.html text.

    Parameters
    ----------
    metrics : dict
        The metrics.json document.
    pngs : dict
        ``stem -> (png bytes, caption)``.

    Returns
    -------
    str
    """
    study, prov, cases = metrics["study"], metrics["provenance"], metrics["cases"]
    hours = prov["daily_exposure_h"]
    failed = [c for c in cases if c["status"] == "failed"]
    unstable = [c for c in cases if c["status"] == "unstable"]
    worse = [c for c in cases if c.get("worse_than_passive")]
    figures = "".join(_figure(stem, data, caption) for stem, (data, caption) in pngs.items()
                      if not stem.startswith("shock_"))
    front = ("<p>The front: " + _esc(prov["front_note"]) + "</p>") if prov.get("front_note") else ""
    sets = "".join(
        f"<tr><td>{_esc(p['occupant'])}</td><td>{_esc(p['model'])}</td><td>{_esc(p['source'])}</td>"
        f"<td><code>{_esc(p['sha256'] or '(drawn)')}</code></td><td><code>"
        f"{_esc(', '.join(f'{k}={v:.6g}' for k, v in p['values'].items()))}</code></td></tr>"
        for p in prov["parameter_sets"][:60])
    more = len(prov["parameter_sets"]) - 60
    versions = "".join(f"<tr><td>{_esc(k)}</td><td>{_esc(v)}</td></tr>" for k, v in prov.items()
                       if k.startswith("version_") or k in ("python", "git_commit", "seed", "executor"))
    inputs = "".join(f"<tr><td>{_esc(k)}</td><td>{_esc(v)}</td></tr>" for k, v in prov["inputs"].items())
    parts = [
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
        f"<title>{_esc(study['name'])}: seat study report</title><style>{_CSS}</style></head><body>",
        f"<h1>{_esc(study['title'] or study['name'])}</h1>",
        f"<p>{_esc(study['description'])}</p>" if study["description"] else "",
        f"<p>Study <code>{_esc(study['name'])}</code> from <code>{_esc(study['file'])}</code>; "
        f"{len(cases)} cases, {len(unstable)} unstable, {len(worse)} worse than passive, {len(failed)} failed. "
        f"Weighting {_esc(cases[0].get('weighting', ''))} "
        f"(ISO 2631-1); daily exposure {hours:g} h for A(8), against the EU action value 0.5 m/s² and "
        f"limit value 1.15 m/s² (Directive 2002/44/EC).</p>",
        "<h2>Summary</h2>", _wrap(_summary_table(cases), len(cases), "summary table"),
        _truths_table(metrics),
        _shocks_section(metrics, pngs),
        _seat_kinds_table(cases),
        _redesign_table(metrics),
        _margins_table(metrics),
        "<h2>ISO 2631-1 evaluation</h2>",
        f"<p>A(8) = k aw sqrt(T / 8 h) with T = {hours:g} h.</p>",
        _wrap(_iso_table(cases), 3 * (len(cases) - len(failed) - len(unstable)), "ISO 2631-1 and 2631-5 table"),
        "<h2>Figures</h2>", front, figures,
        "<h2>What was run</h2><h3>Inputs</h3><table><tr><th>input</th><th>record</th></tr>", inputs, "</table>",
        "<h3>Parameter sets</h3><table><tr><th>occupant</th><th>model</th><th>source</th><th>file SHA-256</th>"
        "<th>values (SI)</th></tr>", sets, "</table>",
        f"<p>... and {more} more parameter sets in metrics.json.</p>" if more > 0 else "",
        "<h3>Seat, actuator and limits</h3><pre>", _esc(json.dumps(prov["setup"], indent=1)), "</pre>",
        "<h3>Versions</h3><table>", versions, "</table>",
        f"<h3>Study file</h3><p>SHA-256 <code>{_esc(study['sha256'])}</code></p><pre>",
        _esc(prov["study_file"]["text"]), "</pre>",
        "</body></html>\n",
    ]
    return "".join(parts)
