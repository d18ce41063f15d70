"""``workbench study tune --scheduler``: a tiny tune end to end on a Dask LocalCluster equals the in-process one.

TPE's sampler is re-seeded from the finished trials before each ask (docs/tuning.md), and a trial's cases
are the same computations wherever they run, so with one trial at a time the cluster's tune asks the same
trials and measures them to the bit.
"""

from __future__ import annotations

import json

import pytest

from test_tune import tune, write_study
from workbench.study.schema import load_study
from workbench.tune.outputs import tune_document
from workbench.tune.tuner import run_tune


def _trials(doc):
    return doc, [(t["number"], t["params"], t["objective"], t["feasible"], t["violations"]) for t in doc["trials"]]


def test_a_tiny_tune_on_a_dask_local_cluster_equals_the_inline_one(tmp_path, capsys):
    distributed = pytest.importorskip("distributed")
    path = write_study(tmp_path / "s.toml", budget=3)
    # The in-process reference: the tune.json document `study tune --workers 1` writes, without drawing
    # tune.html's figures (no comparison reads them; test_tune.py checks them).
    spec = load_study(path)
    inline, inline_trials = _trials(tune_document(spec, run_tune(spec, tmp_path / "inline", workers=1,
                                                                 progress=False)))
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        status, _, err = tune(capsys, path, "--out", tmp_path / "dask", "--scheduler", cluster.scheduler_address)
    assert status == 0, err
    on_dask, dask_trials = _trials(json.loads((tmp_path / "dask" / "tune.json").read_text()))
    assert on_dask["executor"].startswith("dask scheduler")
    assert len(dask_trials) == 3 == on_dask["finished_trials"]
    assert dask_trials == inline_trials
    assert on_dask["best"]["params"] == inline["best"]["params"]
