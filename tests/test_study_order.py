"""The order a study's cases run in (longest first), the report's per-case work done while they run, and the
study pool of ``workbench study run`` change no result: every case's metrics and time series are equal, bit
for bit, whatever the order and wherever they run."""

from __future__ import annotations

import math

import os
import types

import numpy as np
import pytest

import study_fakes
from workbench import timing
from workbench.report import report_metrics
from workbench.report.document import ReportPrep, report_margins
from workbench.study import load_study, run_study
from workbench.study import runner

MC = """
[monte_carlo]
base = "fitted"
count = 2
scatter = 0.1
seed = 5
"""
#: Two records of different lengths and two truths: cases of four estimated costs.
INPUTS = ['name = "EM1"\nkind = "iso7096"\nclass = "EM1"',
          'name = "bump"\nkind = "bump"\nheight_m = 0.05\nlength_m = 0.5\nspeed_mps = 5.0\nstart_s = 0.2\n'
          'duration_s = 1.5\ndesign_class = "EM1"']
TRUTHS = """
[[truths]]
name = "ideal"

[[truths]]
name = "realistic"
preset = "realistic"
"""

REAL = """
[study]
name = "order"
duration_s = 2.0
seed = 3
controller_rate_hz = 500.0
floor_rate_hz = 250.0
front_points = 0

[[occupants]]
name = "fitted"
parameters = "default"

[seat]
force_limit_n = 1000.0
stroke_limit_m = 0.05

[[inputs]]
name = "EM1"
kind = "iso7096"
class = "EM1"

[[truths]]
name = "ideal"

[[truths]]
name = "realistic"
preset = "realistic"

[[controllers]]
name = "passive"

[[controllers]]
name = "lqg"
"""


@pytest.fixture
def study(tmp_path, monkeypatch):
    study_fakes.install(monkeypatch)
    study_fakes.write_study(tmp_path / "s.toml", extra=MC + TRUTHS, inputs=INPUTS, duration_s=3.0)
    return load_study(tmp_path / "s.toml")


def _series(run) -> dict:
    return {c.case.case_id: {k: np.asarray(v) for k, v in c.result.channels.items()} for c in run.cases}


def _same_series(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(a[k].keys() == b[k].keys() and all(np.array_equal(a[k][c], b[k][c])
                                                                           for c in a[k]) for k in a)


def _recording(monkeypatch) -> list:
    """Record the order the cases run in (inline: the order they are submitted)."""
    order, real = [], runner._run_case

    def run_case(setup, case, *args, **kwargs):
        order.append(case.case_id)
        return real(setup, case, *args, **kwargs)

    monkeypatch.setattr(runner, "_run_case", run_case)
    return order


def test_reversed_order_gives_the_same_cases(study, monkeypatch):
    real_run_case = runner._run_case
    order = _recording(monkeypatch)
    first = run_study(study, progress=False)
    longest_first = list(order)
    real_cost = runner.case_cost_estimate
    # The opposite order: the shortest first (the cost's sign flipped), with ties broken the same way.
    monkeypatch.setattr(runner, "case_cost_estimate", lambda c, r: -real_cost(c, r))
    order.clear()
    second = run_study(study, progress=False)
    assert order != longest_first and sorted(order) == sorted(longest_first)
    assert [c.case.case_id for c in second.cases] == [c.case.case_id for c in first.cases]  # case order kept
    assert report_metrics(second)["cases"] == report_metrics(first)["cases"]
    assert _same_series(_series(second), _series(first))
    # ... and on two processes in that order too (fork: the fakes reach the workers; the recorder stays here)
    monkeypatch.setattr(runner, "_run_case", real_run_case)
    pooled = run_study(study, workers=2, progress=False, start_method="fork")
    assert report_metrics(pooled)["cases"] == report_metrics(first)["cases"]
    assert _same_series(_series(pooled), _series(first))


def test_longest_first_within_a_design(study, monkeypatch):
    """Inline, each design's cases run in falling estimated cost (the realistic truth's first), and the designs
    in falling total: the 3 s record's before the 1 s bump's."""
    order = _recording(monkeypatch)
    run = run_study(study, progress=False)
    records = run.records
    by_id = {c.case.case_id: c.case for c in run.cases}
    for key in {c.case.design_key for c in run.cases}:
        costs = [runner.case_cost_estimate(by_id[i], records[by_id[i].input.name]) for i in order
                 if by_id[i].design_key == key]
        assert costs == sorted(costs, reverse=True) and costs[0] > costs[-1]
    inputs = [by_id[i].input.name for i in order]
    assert inputs == sorted(inputs, key=lambda name: name != "EM1")


def test_case_cost_estimate_closed_form():
    """duration x 4 on a non-ideal truth x 10 for an MPC family (``case_cost_estimate``'s definition)."""
    record = types.SimpleNamespace(time_s=np.arange(0.0, 60.0 + 1e-9, 0.004))
    truth = {name: types.SimpleNamespace(is_ideal=name == "ideal") for name in ("ideal", "realistic")}

    def case(family, t):
        return types.SimpleNamespace(controller=types.SimpleNamespace(family=family),
                                     truth=None if t is None else truth[t])

    assert runner.case_cost_estimate(case("passive", None), record) == pytest.approx(60.0, rel=1e-12)
    assert runner.case_cost_estimate(case("lqg", "ideal"), record) == pytest.approx(60.0, rel=1e-12)
    assert runner.case_cost_estimate(case("lqg", "realistic"), record) == pytest.approx(240.0, rel=1e-12)
    assert runner.case_cost_estimate(case("mpc-osqp", "realistic"), record) == pytest.approx(2400.0, rel=1e-12)
    assert runner.case_cost_estimate(case("mpc-casadi", "ideal"), record) == pytest.approx(600.0, rel=1e-12)


@pytest.fixture(scope="module")
def real_run(tmp_path_factory):
    path = tmp_path_factory.mktemp("order") / "real.toml"
    path.write_text(REAL)
    spec = load_study(path)
    prep = ReportPrep()
    return spec, run_study(spec, progress=False, on_case=prep), prep


def test_report_prep_is_the_report(real_run):
    """The metrics and margins made as each case arrives are the ones the report makes afterwards."""
    _, run, prep = real_run
    assert set(prep.metrics) == set(prep.margins) == {c.case.case_id for c in run.cases}
    assert report_metrics(run, prep)["cases"] == report_metrics(run)["cases"]
    assert report_margins(run, prep) == report_margins(run)
    lqg = [m for cid, m in prep.margins.items() if "lqg" in cid]
    assert len(lqg) == 2 and all(m is not None and m["stable"] and m["phase_margin_deg"] > 0 for m in lqg)
    assert all(m is None for cid, m in prep.margins.items() if "passive" in cid)


def test_study_pool_equals_inline(real_run):
    """``workbench study run``'s pool (workers forked from a warmed fork server) computes the same cases."""
    from workbench.pool import study_pool

    spec, inline, _ = real_run
    pool, close = study_pool(2)
    try:
        pooled = run_study(spec, workers=2, progress=False, pool=pool)
    finally:
        close()
    # The pool's workers run one BLAS thread (workbench.pool.SINGLE_THREAD_ENV); this process may run more
    # (CI does not set OMP_NUM_THREADS), and a threaded matrix product sums in another order: 1e-11 measured.
    # Bit-equal where this process has one thread too (the reversed-order tests above are bit-equal).
    assert _close(report_metrics(pooled)["cases"], report_metrics(inline)["cases"])
    a, b = _series(pooled), _series(inline)
    assert a.keys() == b.keys() and all(a[k].keys() == b[k].keys() for k in a)
    for k in a:
        for c in a[k]:
            scale = float(np.max(np.abs(b[k][c]), initial=0.0))
            assert np.allclose(a[k][c], b[k][c], rtol=1e-9, atol=1e-9 * scale), (k, c)


def _close(a, b, rel=1e-9) -> bool:
    """Equal structure and strings; floats within ``rel`` of each other."""
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_close(a[k], b[k], rel) for k in a)
    if isinstance(a, (list, tuple)):
        return isinstance(b, (list, tuple)) and len(a) == len(b) and all(_close(x, y, rel) for x, y in zip(a, b))
    if isinstance(a, float) and isinstance(b, float):
        return a == b or math.isclose(a, b, rel_tol=rel, abs_tol=1e-300)
    return a == b


def test_study_pool_workers_import_this_workbench(tmp_path, monkeypatch):
    """The fork server starts in a folder with another ``workbench`` in it: its workers still import this one."""
    from multiprocessing import forkserver

    import workbench
    from workbench.pool import study_pool

    (tmp_path / "workbench").mkdir()
    (tmp_path / "workbench" / "__init__.py").write_text("OTHER = True  # not the workbench under test\n")
    forkserver._forkserver._stop()  # a fork server started here, in that folder
    monkeypatch.chdir(tmp_path)
    pool, close = study_pool(1)
    try:
        where = pool.submit(eval, "__import__('workbench').__file__").result()
    finally:
        close()
        forkserver._forkserver._stop()
    assert where == workbench.__file__


def test_timed_call_returns_the_value_and_where_it_ran():
    timing.enable()
    try:
        timing.reset()
        assert timing.unwrap(timing.timed_call("sum", sum, [1.5, 2.5])) == 4.0
        (t,) = timing.task_times()
        assert t.name == "sum" and t.pid == os.getpid() and t.end_s >= t.start_s and t.cpu_s >= 0.0
        assert timing.unwrap(7) == 7  # not a timed call: as it is
    finally:
        timing.enable(False)
        timing.reset()
    timing.mark("off")
    assert timing.marks() == []
