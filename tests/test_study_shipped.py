"""The shipped studies run, shortened, with whatever controller families are installed.

Each study runs only when every family it names is installed (the real
controllers come from the controllers package); otherwise it is skipped with
the missing names.  Records are cut to 2 s and populations to 3 occupants:
this checks the wiring (designs, plants, report), not the numbers, which
docs/studies.md reports from full runs.
"""

from __future__ import annotations

import dataclasses
from importlib import metadata

import pytest

from workbench import plugins
from workbench.report import report_metrics
from workbench.study import load_study, run_study, shipped_studies


@pytest.mark.parametrize("name", sorted(shipped_studies()))
def test_shipped_study_runs_shortened(name):
    spec = load_study(shipped_studies()[name])
    missing = sorted({c.family for c in spec.controllers} - set(plugins.controller_names()))
    if missing:
        pytest.skip(f"controller families not installed: {', '.join(missing)}")
    inputs = tuple(dataclasses.replace(i, duration_s=None) for i in spec.inputs)
    mc = spec.monte_carlo and dataclasses.replace(spec.monte_carlo, count=3)
    spec = dataclasses.replace(spec, duration_s=2.0, inputs=inputs, monte_carlo=mc, front_points=3)
    metrics = report_metrics(run_study(spec, progress=False))
    assert metrics["cases"]
    for case in metrics["cases"]:
        if case["family"] == "passive":
            assert "error" not in case, case.get("error")
        else:  # an active design may fail on an occupant it was not designed on: with its reason
            assert ("error" in case) != ("seat_value" in case)
    if "front" in {ep.name for ep in metadata.entry_points(group=plugins.ANALYSES_GROUP)}:
        for points in metrics["fronts"].values():
            strokes = [p["stroke_rms_m"] for p in points]
            assert strokes == sorted(strokes) and len(points) == 3
