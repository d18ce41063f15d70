"""``workbench study tune`` resumes: after kill -9 no finished trial is lost or run twice, and TPE and DE
end with the same trials as an uninterrupted run with the same seed."""

from __future__ import annotations

import json
import multiprocessing
import os
import signal
import sqlite3
import time

import pytest

from test_tune import tune, write_study
from workbench.cli.main import main
from workbench.study.schema import load_study


def _complete(db) -> list[tuple[int, dict]]:
    """(number, params) of every COMPLETE trial in a tune database, by number, read with sqlite3 alone."""
    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        rows = con.execute("SELECT trial_id, number FROM trials WHERE state = 'COMPLETE' ORDER BY number").fetchall()
        out = []
        for tid, number in rows:
            params = dict(con.execute("SELECT param_name, param_value FROM trial_params WHERE trial_id = ?",
                                      (tid,)).fetchall())
            out.append((number, params))
        return out
    finally:
        con.close()


def _states(db) -> dict:
    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        return dict(con.execute("SELECT state, count(*) FROM trials GROUP BY state").fetchall())
    finally:
        con.close()


def _params_sequence(out_dir) -> list[dict]:
    return [t["params"] for t in json.loads((out_dir / "tune.json").read_text())["trials"]]


def _uninterrupted(path, out_dir) -> dict:
    """The tune.json document of an uninterrupted tune of the study at ``path`` in ``out_dir``.

    The reference each resumed tune is compared with: the same run_tune and tune_document as ``workbench study
    tune`` (whose outputs the resumed runs and test_tune.py check), without drawing tune.html's four figures,
    which no comparison here reads.
    """
    import workbench.tune.tuner as tuner
    from workbench.tune.outputs import tune_document

    spec = load_study(path)
    return tune_document(spec, tuner.run_tune(spec, out_dir, progress=False))


def _tune_in_this_process(path, out) -> None:
    """The child of a fork: ``workbench study tune`` as the console script runs it, then exit with its status."""
    os._exit(main(["study", "tune", str(path), "--out", str(out), "--no-progress"]))


def test_kill_9_mid_run_then_resume_loses_no_trial_and_runs_none_twice(tmp_path, capsys):
    budget = 12  # TPE's 10 random start-up trials, then 2 of its own
    path = write_study(tmp_path / "s.toml", budget=budget)
    # The uninterrupted run first: it is the reference below, and it loads in this process all that the killed
    # tune needs, so the forked child below starts its trials at once instead of importing the workbench anew.
    whole = _uninterrupted(path, tmp_path / "whole")
    out = tmp_path / "killed"
    # A forked child, killed with SIGKILL as kill -9 does: it dies mid-run with no handler, finally or atexit.
    proc = multiprocessing.get_context("fork").Process(target=_tune_in_this_process, args=(path, out))
    proc.start()
    db = out / "tune.db"
    deadline = time.monotonic() + 300
    try:
        while time.monotonic() < deadline and proc.is_alive():
            try:
                if len(_complete(db)) >= 3:
                    break
            except sqlite3.Error:
                pass  # not created yet
            time.sleep(0.05)
        assert proc.is_alive(), "the tune finished before it could be killed"
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.join()
    assert proc.exitcode == -signal.SIGKILL
    committed = _complete(db)
    assert 3 <= len(committed) < budget
    status, _, err = tune(capsys, path, "--out", out)
    assert status == 0, err
    after = _complete(db)
    assert len(after) == budget
    assert after[: len(committed)] == committed  # nothing committed is lost or changed
    numbers = [n for n, _ in after]
    assert len(set(numbers)) == budget
    assert len({tuple(sorted(p.items())) for _, p in after}) == budget  # no trial ran twice
    states = _states(db)
    assert states.get("COMPLETE") == budget and set(states) <= {"COMPLETE", "FAIL"}
    assert states.get("FAIL", 0) <= 1  # at most the one running at the kill
    doc = json.loads((out / "tune.json").read_text())
    assert doc["finished_trials"] == budget and [t["number"] for t in doc["trials"]] == numbers
    # The same as an uninterrupted run with the same seed (TPE re-seeded from the finished-trial count).
    assert [t["params"] for t in whole["trials"]] == _params_sequence(out)
    assert whole["best"]["params"] == doc["best"]["params"]


def test_a_trial_left_running_is_marked_failed_and_not_counted(tmp_path, capsys):
    from workbench.tune.tuner import _distributions, _open_study

    path = write_study(tmp_path / "s.toml", budget=3)
    spec = load_study(path)
    out = tmp_path / "out"
    out.mkdir()
    study = _open_study(spec, out)
    study.ask(_distributions(spec.tune))  # as if a process died while it ran
    del study
    status, _, err = tune(capsys, path, "--out", out)
    assert status == 0, err
    assert _states(out / "tune.db") == {"COMPLETE": 3, "FAIL": 1}
    doc = json.loads((out / "tune.json").read_text())
    assert [t["number"] for t in doc["trials"]] == [1, 2, 3]
    assert [t["params"] for t in _uninterrupted(path, tmp_path / "whole")["trials"]] == _params_sequence(out)


def test_differential_evolution_resumes_from_its_stored_points(tmp_path, capsys, monkeypatch):
    import workbench.tune.tuner as tuner

    budget = 10
    path = write_study(tmp_path / "s.toml", method="de", budget=budget)
    spec = load_study(path)
    real = tuner.evaluate
    calls = []

    def dies_after_four(spec_, params):
        if len(calls) == 4:
            raise KeyboardInterrupt  # a process stopped mid-run
        calls.append(params)
        return real(spec_, params)

    monkeypatch.setattr(tuner, "evaluate", dies_after_four)
    with pytest.raises(KeyboardInterrupt):
        tuner.run_tune(spec, tmp_path / "out", progress=False)
    assert len(_complete(tmp_path / "out" / "tune.db")) == 4
    calls.clear()
    monkeypatch.setattr(tuner, "evaluate", lambda s, p: calls.append(p) or real(s, p))
    result = tuner.run_tune(spec, tmp_path / "out", progress=False)
    assert len(calls) == budget - 4 + 1  # the points not stored, and the study's own design once
    assert len(result["trials"]) == budget
    whole = tuner.run_tune(spec, tmp_path / "whole", progress=False)
    assert [t["params"] for t in whole["trials"]] == [t["params"] for t in result["trials"]]
    assert [t["value"] for t in whole["trials"]] == [t["value"] for t in result["trials"]]



def test_cmaes_continued_after_a_clean_stop_equals_the_uninterrupted_tune(tmp_path, capsys):
    """CMA-ES keeps its search state in the database (Optuna's CmaEsSampler), and the sampler is re-created
    from the finished trials before each ask: a tune stopped between trials (its budget spent, then raised)
    asks the same trials as one run through.  After a kill mid-trial it does not (docs/tuning.md): the trial
    running at the kill keeps its number, and CmaEsSampler seeds each ask with the trial's number."""
    import dataclasses

    import workbench.tune.tuner as tuner

    spec = load_study(write_study(tmp_path / "s.toml", method="cmaes", budget=8))
    first = dataclasses.replace(spec, tune=dataclasses.replace(spec.tune, budget=5))
    assert len(tuner.run_tune(first, tmp_path / "out", progress=False)["trials"]) == 5
    resumed = tuner.run_tune(spec, tmp_path / "out", progress=False)
    whole = tuner.run_tune(spec, tmp_path / "whole", progress=False)
    assert len(resumed["trials"]) == 8 == len(whole["trials"])
    assert [t["params"] for t in resumed["trials"]] == [t["params"] for t in whole["trials"]]
    assert [t["value"] for t in resumed["trials"]] == [t["value"] for t in whole["trials"]]
