"""What a tune writes into its folder: ``tune.json``, ``tuned.toml`` and ``tune.html``, all or none.

- ``tune.json``: ``study`` (name, file, sha256), ``tune`` (the validated ``[tune]``), ``best`` (the
  trial number, options, objective, and the objective and each constraint of every case of the best
  feasible trial; ``null`` when no trial is feasible), ``default`` (the study's own design evaluated
  the same way), ``trials`` (every finished trial: number, params, objective, feasible, violations,
  bad_cases, duration_s, value, cases), ``executor``.
- ``tuned.toml``: the ``[[controllers]]`` entry (a passive label: the ``[seat]`` ``ks`` and ``cs``) to
  paste into a study.
- ``tune.html``: the best design, its cases beside the default's, and four figures (PNG, embedded):
  convergence, a slice plot of each parameter, objective against the largest stroke r.m.s., and the
  tuned design against the default on every case.

Written through :class:`workbench.fileio.OutputSet` (temporary files renamed into place together).
"""

from __future__ import annotations

import base64
import html
import io
import json
import math
from pathlib import Path

from workbench.fileio import OutputSet

__all__ = ["OUTPUT_FILES", "best_trial", "tune_document", "tuned_toml", "write_tune"]

#: The files :func:`write_tune` writes.
OUTPUT_FILES = ("tune.json", "tuned.toml", "tune.html")


def best_trial(trials: list[dict]) -> dict | None:
    """The feasible trial with the smallest objective (the earliest on a tie), or ``None``."""
    feasible = [t for t in trials if t["feasible"]]
    return min(feasible, key=lambda t: (t["objective"], t["number"])) if feasible else None


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"no TOML for {v!r}")


def tuned_toml(spec, best: dict | None) -> str:
    """The ``[[controllers]]`` entry, or the ``[seat]`` values, of the best trial, as TOML text."""
    tune = spec.tune
    head = f"# workbench study tune {spec.path}: "
    if best is None:
        return head + "no feasible trial: nothing to paste\n"
    head += (f"trial #{best['number']}, {tune.aggregate} {tune.objective} = {best['objective']:.6g} over "
             f"the study's cases\n")
    if tune.family == "passive":
        seat = dict(spec.seat.seat)
        seat.update(best["params"])
        return head + "[seat]\n" + "".join(f"{k} = {_toml_value(v)}\n" for k, v in seat.items())
    c = {x.name: x for x in spec.controllers}[tune.controller]
    lines = ["[[controllers]]", f"name = {_toml_value(c.name)}", f"family = {_toml_value(c.family)}"]
    if c.design_on is not None:
        lines.append(f"design_on = {_toml_value(c.design_on)}")
    if c.controller_rate_hz is not None:
        lines.append(f"controller_rate_hz = {_toml_value(c.controller_rate_hz)}")
    lines.append(f"options = {_toml_value({**c.options, **best['params']})}")
    return head + "\n".join(lines) + "\n"


def tune_document(spec, result: dict) -> dict:
    """The tune.json document of a :func:`workbench.tune.tuner.run_tune` result."""
    trials = result["trials"]
    best = best_trial(trials)
    tune = spec.tune
    if best is not None:
        c = {x.name: x for x in spec.controllers}[tune.controller]
        options = dict(best["params"]) if tune.family == "passive" else {**c.options, **best["params"]}
        best_doc = {"number": best["number"], "params": best["params"], "options": options,
                    "objective": best["objective"], "cases": best["cases"]}
    else:
        best_doc = None
    return {"study": {"name": spec.name, "file": spec.path, "sha256": spec.sha256}, "tune": tune.to_dict(),
            "best": best_doc, "default": result["default"], "executor": result["executor"],
            "finished_trials": len(trials), "feasible_trials": sum(1 for t in trials if t["feasible"]),
            "trials": [{k: v for k, v in t.items() if k != "cases"} | {"stroke_rms_max_m": _stroke_max(t)}
                       for t in trials]}


def _stroke_max(trial: dict) -> float | None:
    values = [c.get("stroke_rms_m") for c in trial.get("cases") or []]
    values = [v for v in values if isinstance(v, (int, float)) and math.isfinite(v)]
    return max(values) if values else None


def _figures(spec, result: dict, best: dict | None) -> dict:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    tune = spec.tune
    trials = result["trials"]
    number = [t["number"] for t in trials]
    feas = [t["feasible"] for t in trials]
    obj = [t["objective"] for t in trials]
    figs = {}
    # 1. convergence
    fig = Figure(figsize=(7, 3.6))
    ax = fig.add_subplot()
    ax.scatter([n for n, f in zip(number, feas) if f], [o for o, f in zip(obj, feas) if f], s=12, c="tab:blue",
               label="feasible trial")
    bad = [(n, o) for n, f, o in zip(number, feas, obj) if not f and o < 1e5]  # FAILED_OBJECTIVE left out
    if bad:
        ax.scatter(*zip(*bad), s=12, c="tab:red", marker="x", label="infeasible trial")
    run_best, xs, ys = math.inf, [], []
    for n, f, o in zip(number, feas, obj):
        if f and o < run_best:
            run_best = o
        if math.isfinite(run_best):
            xs.append(n)
            ys.append(run_best)
    ax.step(xs, ys, where="post", c="k", label="best feasible so far")
    ax.set(xlabel="trial", ylabel=f"{tune.aggregate} {tune.objective}", title="Convergence")
    ax.legend(fontsize=8)
    figs["convergence"] = (fig, "Best feasible objective against trials (every trial's objective as a point).")
    # 2. slice plot
    params = tune.parameters
    fig = Figure(figsize=(3.2 * len(params), 3.2))
    for i, p in enumerate(params):
        ax = fig.add_subplot(1, len(params), i + 1)
        xv = [t["params"].get(p.name) for t in trials]
        ax.scatter([x for x, f in zip(xv, feas) if f], [o for o, f in zip(obj, feas) if f], s=10, c="tab:blue")
        ax.scatter([x for x, f, o in zip(xv, feas, obj) if not f and o < 1e5],
                   [o for f, o in zip(feas, obj) if not f and o < 1e5], s=10, c="tab:red", marker="x")
        if best is not None:
            ax.axvline(best["params"][p.name], c="k", lw=0.8)
        ax.set(xlabel=p.name, xscale="log" if p.scale == "log" else "linear")
        if i == 0:
            ax.set_ylabel(tune.objective)
    fig.suptitle("Slice plot (blue feasible, red infeasible; line: best)", fontsize=9)
    fig.tight_layout()
    figs["slice"] = (fig, "Objective against each tuned parameter.")
    # 3. objective vs stroke r.m.s.
    fig = Figure(figsize=(6, 3.6))
    ax = fig.add_subplot()
    st = [_stroke_max(t) for t in trials]
    ax.scatter([1e3 * s for s, f in zip(st, feas) if f and s is not None],
               [o for s, f, o in zip(st, feas, obj) if f and s is not None], s=12, c="tab:blue", label="feasible")
    ax.scatter([1e3 * s for s, f, o in zip(st, feas, obj) if not f and s is not None and o < 1e5],
               [o for s, f, o in zip(st, feas, obj) if not f and s is not None and o < 1e5], s=12, c="tab:red",
               marker="x", label="infeasible")
    ax.set(xlabel="largest stroke r.m.s. over the cases, mm", ylabel=tune.objective,
           title="Trade-off: objective against stroke")
    ax.legend(fontsize=8)
    figs["tradeoff"] = (fig, "Each trial's objective against its largest stroke r.m.s.")
    # 4. tuned vs default on every case
    fig = Figure(figsize=(max(6, 0.8 * len(result["default"]["cases"])), 3.8))
    ax = fig.add_subplot()
    labels = [f"{c['input']}\n{c['occupant']}\n{c['truth']}" for c in result["default"]["cases"]]
    dv = [c["objective"] if c["objective"] is not None else float("nan") for c in result["default"]["cases"]]
    idx = range(len(labels))
    ax.bar([i - 0.2 for i in idx], dv, 0.4, label="default", color="0.6")
    if best is not None:
        bv = [c["objective"] if c["objective"] is not None else float("nan") for c in best["cases"]]
        ax.bar([i + 0.2 for i in idx], bv, 0.4, label=f"tuned (trial #{best['number']})", color="tab:blue")
    ax.set_xticks(list(idx), labels, fontsize=7)
    ax.set(ylabel=tune.objective, title="Tuned against the study's design, every case")
    ax.legend(fontsize=8)
    fig.tight_layout()
    figs["cases"] = (fig, "The objective on every case: the study's design and the tuned one.")
    return figs


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    return buf.getvalue()


def _case_table(tune, cases: list, default: list) -> str:
    heads = ["input", "occupant", "truth", "status", f"{tune.objective} (default)", tune.objective] + \
        [c.text for c in tune.constraints]
    rows = []
    for c, d in zip(cases, default):
        cells = [c["input"], c["occupant"], c["truth"], c["status"], _fmt(d["objective"]), _fmt(c["objective"])]
        cells += [f"{_fmt(v['value'])} {'ok' if v['holds'] else 'BROKEN'}" for v in c["constraints"].values()]
        rows.append(cells)
    th = "".join(f"<th>{html.escape(h)}</th>" for h in heads)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(x))}</td>" for x in r) + "</tr>" for r in rows)
    return f"<table><tr>{th}</tr>{body}</table>"


def _fmt(v) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def _html(spec, doc: dict, pngs: dict) -> str:
    tune = spec.tune
    best = doc["best"]
    parts = [f"<h1>Tune of {html.escape(spec.name)}</h1>",
             f"<p>{html.escape(spec.title)}</p>",
             f"<p>{doc['finished_trials']} trials ({doc['feasible_trials']} feasible), method {tune.method}, "
             f"seed {tune.seed}, objective {tune.aggregate} {html.escape(tune.objective)} over the study's cases; "
             f"constraints: {html.escape('; '.join(c.text for c in tune.constraints) or 'none')}.</p>"]
    if best is None:
        parts.append("<p><b>No feasible trial.</b></p>")
    else:
        opts = ", ".join(f"{k} = {_fmt(v)}" for k, v in best["params"].items())
        parts.append(f"<h2>Best: trial #{best['number']}, objective {best['objective']:.4g} "
                     f"(default {doc['default']['objective']:.4g})</h2><p>{html.escape(opts)}</p>")
        parts.append(_case_table(tune, best["cases"], doc["default"]["cases"]))
    for stem, (data, caption) in pngs.items():
        parts.append(f'<figure><img alt="{html.escape(caption)}" src="data:image/png;base64,'
                     f'{base64.b64encode(data).decode()}"><figcaption>{html.escape(caption)}</figcaption></figure>')
    style = ("body{font-family:sans-serif;max-width:1100px;margin:auto}table{border-collapse:collapse;"
             "font-size:12px}td,th{border:1px solid #ccc;padding:2px 6px}img{max-width:100%}")
    return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>Tune of {html.escape(spec.name)}</title>"
            f"<style>{style}</style></head><body>{''.join(parts)}</body></html>\n")


def write_tune(spec, result: dict, out_dir) -> tuple[dict, list[Path]]:
    """Write ``tune.json``, ``tuned.toml`` and ``tune.html`` into ``out_dir``, all or none.

    Returns
    -------
    doc : dict
        The tune.json document.
    paths : list of Path
        The files written.
    """
    out = Path(out_dir)
    doc = tune_document(spec, result)
    best = best_trial(result["trials"])
    full_best = None if best is None else {**best, "cases": best["cases"]}
    pngs = {stem: (_png(fig), caption) for stem, (fig, caption) in _figures(spec, result, full_best).items()}
    with OutputSet() as outputs:
        outputs.write_text(out / "tune.json", json.dumps(doc, indent=1, allow_nan=False) + "\n")
        outputs.write_text(out / "tuned.toml", tuned_toml(spec, best))
        outputs.write_text(out / "tune.html", _html(spec, doc, pngs))
        written = list(outputs.paths)
    return doc, written
