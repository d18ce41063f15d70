"""One evaluation of a tune: the study's whole case set for the tuned controller with a trial's options.

:func:`trial_study` makes the study a trial runs: the tuned ``[[controllers]]``
label alone with the trial's options (a passive label: the seat's ``ks``,
``cs`` replaced), plus the passive seat when a constraint or the objective
needs it (``worse_than_passive``), with no front and no ablation.
:func:`evaluate` runs it with the study runner
(:func:`workbench.study.runner.run_study`, in this process) and the report's
own metrics (:func:`workbench.report.document.case_entries`), then
aggregates the objective over the tuned label's cases (``worst``: the
largest; ``mean``) and evaluates every constraint on every case.  A trial is
feasible when every case is ``ok`` (no failed design or simulation, no
unstable loop or record) and every constraint holds on every case.
"""

from __future__ import annotations

import dataclasses
import math
import time

from workbench.study.schema import ControllerSpec
from workbench.study.tune_spec import metric_value

__all__ = ["FAILED_OBJECTIVE", "PENALTY", "evaluate", "penalised", "trial_study"]

#: The objective of a trial none of whose cases gave the objective's metric (all failed or diverged).
FAILED_OBJECTIVE = 1.0e6
#: CMA-ES and differential evolution have no constraints: an infeasible trial's value is its objective plus
#: ``PENALTY * (1 + sum of its violations + its failed or unstable cases)``: above any feasible trial's for an
#: objective below 1e3, and smaller the less a trial breaks its constraints.
PENALTY = 1.0e3


def trial_study(spec, params: dict):
    """The study one trial runs (see the module docstring).

    Parameters
    ----------
    spec : StudySpec
        A study with ``[tune]``.
    params : dict
        Parameter name -> value (an ``int`` parameter as an int).

    Returns
    -------
    StudySpec
    """
    tune = spec.tune
    by_name = {c.name: c for c in spec.controllers}
    tuned = by_name[tune.controller]
    seat = spec.seat
    if tune.family == "passive":
        seat = dataclasses.replace(seat, seat={**seat.seat, **{k: float(v) for k, v in params.items()}})
        controllers = (tuned,)
    else:
        controllers = (dataclasses.replace(tuned, options={**tuned.options, **params}),)
        if tune.needs_passive:
            passive = next((c for c in spec.controllers if c.family == "passive"), None)
            controllers += (passive or ControllerSpec("passive", "passive"),)
    return dataclasses.replace(spec, seat=seat, controllers=controllers, front_points=0, ablation=False)


def _case_summary(entry: dict, tune) -> dict:
    """What tune.json keeps of one case: its labels, status, objective, constraints and stroke r.m.s."""
    out = {k: entry.get(k) for k in ("case_id", "input", "occupant", "truth", "status")}
    out["objective"] = metric_value(entry, tune.objective)
    out["stroke_rms_m"] = entry.get("stroke_rms_m")
    out["constraints"] = {c.text: {"value": metric_value(entry, c.metric), "holds": c.violation(entry) == 0.0}
                          for c in tune.constraints}
    if entry.get("status") == "failed":
        out["error"] = entry.get("error")
    elif entry.get("status") == "unstable":
        out["error"] = entry.get("unstable", {}).get("reason")
    return out


def evaluate(spec, params: dict) -> dict:
    """Run one trial: every case of the study for the tuned label with ``params``.

    Parameters
    ----------
    spec : StudySpec
        A study with ``[tune]``.
    params : dict
        Parameter name -> value.

    Returns
    -------
    dict
        ``objective`` (the aggregate, :data:`FAILED_OBJECTIVE` when no case gave one),
        ``feasible``, ``violations`` (per constraint, the largest over the cases; 0: holds),
        ``bad_cases`` (failed or unstable), ``cases`` (one summary each) and ``duration_s``.
    """
    from workbench.report.document import case_entries
    from workbench.study.runner import run_study

    t0 = time.perf_counter()
    tune = spec.tune
    run = run_study(trial_study(spec, params), workers=1, progress=False)
    entries = [e for e in case_entries(run, timeseries=False) if e["controller"] == tune.controller]
    values = [metric_value(e, tune.objective) for e in entries if tune.objective_applies(e)]
    finite = [float(v) for v in values if isinstance(v, (int, float)) and not isinstance(v, bool)
              and math.isfinite(v)]
    if finite:
        objective = max(finite) if tune.aggregate == "worst" else sum(finite) / len(finite)
    else:
        objective = FAILED_OBJECTIVE
    violations = [max((c.violation(e) for e in entries), default=0.0) for c in tune.constraints]
    bad = sum(1 for e in entries if e["status"] != "ok")
    feasible = bad == 0 and len(finite) == len(values) and not any(violations)
    return {"objective": objective, "feasible": bool(feasible), "violations": violations, "bad_cases": bad,
            "cases": [_case_summary(e, tune) for e in entries], "duration_s": time.perf_counter() - t0}


def penalised(result: dict) -> float:
    """A trial's value for a sampler without constraints (CMA-ES, DE): see :data:`PENALTY`."""
    if result["feasible"]:
        return result["objective"]
    return result["objective"] + PENALTY * (1.0 + sum(result["violations"]) + result["bad_cases"])
