"""The project's fits: what they reach, inside which bounds, and that they reproduce."""

from __future__ import annotations

import contextlib
import hashlib
import io
import os
import subprocess
import sys
import time
from dataclasses import replace

import numpy as np
import pytest

from workbench.errors import InputError
from workbench.fitting.bounds import BOUNDS, TOTAL_MASS_KG
from workbench.fitting.fit import FitSettings, fit, fore_aft_problem
from workbench.fitting.goodness_of_fit import CURVES
from workbench.fitting.identification import (
    FORE_AFT_FLOOR_GAIN,
    PAPER_REPORTED_GOF,
    SECTION_OF_AXIS,
    default_settings,
    evaluate,
    identify,
    shared_masses,
)
from workbench.fitting.targets import paper_targets
from workbench.human.parameter_files import DEFAULT_PARAMETER_FILE, load_parameter_file
from workbench.human.parameters import MASS_SYMBOLS

from repo_scripts import ROOT, script_module

# The two phase curves cannot both gain 3 points (test_goodness_of_fit's limit);
# the fit reaches at least this much above the paper on each.
PHASE_PAIR = ("dpmi_phase", "apm_phase")


def _within_bounds(params):
    for name, value in params.as_dict().items():
        lo, hi = BOUNDS[name]
        assert lo * (1 - 1e-9) <= value <= hi * (1 + 1e-9), name


def test_default_vertical_beats_the_paper(default_file):
    p = default_file.vertical
    g = evaluate("vertical", p).as_dict()
    for curve, reported in PAPER_REPORTED_GOF["vertical"].items():
        floor = reported + (0.02 if curve in PHASE_PAIR else 0.03)
        assert g[curve] >= floor, (curve, g[curve], reported)
    assert abs(p.total_mass_kg - TOTAL_MASS_KG) <= 0.5
    _within_bounds(p)


def test_default_fore_aft_at_least_table3(default_file, paper_file):
    """Issue 7's bar: mean >= 0.78, every curve >= Table 3's, worst >= the old default's 0.5814."""
    g = evaluate("fore-aft", default_file.fore_aft)
    mine = g.as_dict()
    table3 = evaluate("fore-aft", paper_file.fore_aft).as_dict()
    for curve in CURVES:
        assert mine[curve] >= table3[curve], curve
    assert g.mean >= 0.78
    assert g.worst >= 0.5814
    _within_bounds(default_file.fore_aft)
    # The fore-and-aft sets share the vertical masses.
    assert [getattr(default_file.fore_aft, m) for m in MASS_SYMBOLS] == \
        [getattr(default_file.vertical, m) for m in MASS_SYMBOLS]


def test_measuring_against_table3_sacrifices_the_stht(default_file, paper_file, fore_aft_fit):
    """Why the previous default stopped short: each curve's error measured against Table 3's (p = 8).

    That objective maximises the smallest improvement over Table 3, whose STHT
    is poor (43 %), so it gave the STHT magnitude away (65.6 %); the default
    objective (the mean, with Table 3's GOFs as floors) keeps it above 90 % and
    gains over 3 points of mean.
    """
    problem = fore_aft_problem(paper_targets("fore-aft"), shared_masses(default_file))
    table3 = evaluate("fore-aft", paper_file.fore_aft).as_dict()
    old = fit(problem, FitSettings(norm_order=8.0, reference_gof=table3, progress=False)).gof
    # The default objective's fit of this problem is ``fore_aft_fit``: identify("fore-aft") fits Table 2
    # with these masses (its default, shared_masses(), reads the same file) at the default settings.
    assert shared_masses(default_file) == shared_masses()
    assert fore_aft_fit.settings == replace(default_settings("fore-aft"), progress=False)
    new = fore_aft_fit.gof
    assert old.stht_mag < 0.70 and new.stht_mag > 0.90
    assert new.mean > old.mean + 0.03


def test_default_extended_mean_at_least_085(default_file):
    g = evaluate("fore-aft-extended", default_file.sets["fore_aft_extended"])
    assert g.mean >= 0.85
    _within_bounds(default_file.sets["fore_aft_extended"])


def test_vertical_fit_reproduces_the_committed_set(default_file, study_run):
    """Rerunning the default fit (seeded) lands on the committed GOFs.

    The fit is the study's own ``identify("vertical")`` call (``study_run``: the same call with the
    same default settings, run once for this module), timed around the call.
    """
    result, elapsed = study_run["vertical"]
    committed = evaluate("vertical", default_file.vertical).as_array()
    assert np.allclose(result.gof.as_array(), committed, atol=2e-3)
    assert abs(result.parameters.total_mass_kg - TOTAL_MASS_KG) < 1e-6
    # The reported time is the fit's own, in seconds: inside the call's wall
    # time and most of it (the rest is loading the targets).
    assert 0.5 * elapsed <= result.seconds <= elapsed


@pytest.fixture(scope="module")
def fore_aft_fit():
    """``identify("fore-aft")`` at its defaults, run once for the tests that read it."""
    return identify("fore-aft", progress=False)


def test_fore_aft_fit_is_seeded_and_reproducible(default_file, fore_aft_fit):
    a = fore_aft_fit
    b = identify("fore-aft", progress=False)
    assert a.parameters == b.parameters
    committed = evaluate("fore-aft", default_file.fore_aft).as_array()
    assert np.allclose(a.gof.as_array(), committed, atol=2e-3)
    # A different seed starts elsewhere and still finds the same optimum.
    c = identify("fore-aft", settings=replace(default_settings("fore-aft"), seed=7), progress=False)
    assert np.allclose(c.gof.as_array(), committed, atol=2e-3)


def test_shared_masses_are_the_vertical_sets(paper_file, fore_aft_fit):
    """From Table 3 they are its printed masses; by default the ones the fore-and-aft fit uses."""
    assert shared_masses(paper_file) == [10.0, 9.2, 8.0, 20.3, 5.6]  # m1..m5, paper's Table 3
    default = shared_masses()
    assert sum(default) == pytest.approx(TOTAL_MASS_KG, abs=1e-9)
    fitted = fore_aft_fit.parameters
    assert [getattr(fitted, m) for m in MASS_SYMBOLS] == default


#: The small fore-and-aft screen of the floor and norm-order tests: 1500 candidates, 8 starts, 3 refined.
_SMALL_SCREEN = FitSettings(progress=False, n_candidates=1500, n_starts=8, n_refine=3)


@pytest.fixture(scope="module")
def small_p2_fit():
    """(problem, settings, gof) of the plain sum of squares (p = 2) on Table 2 at the shared masses with
    ``_SMALL_SCREEN``: the unfloored fit of test_floors_hold_a_curve_up and the p = 2 fit of
    test_high_norm_order_lifts_the_worst_curve, the same call, run once."""
    problem = fore_aft_problem(paper_targets("fore-aft"), shared_masses())
    base = replace(_SMALL_SCREEN, norm_order=2.0)
    return problem, base, fit(problem, base).gof


def test_floors_hold_a_curve_up(small_p2_fit):
    """The plain sum of squares leaves the APM magnitude at 81 %; a floor of 84 % lifts it there."""
    problem, base, free = small_p2_fit
    held = fit(problem, replace(base, floor_gof={"apm_mag": 0.84})).gof
    assert free.apm_mag < 0.82
    assert held.apm_mag >= 0.84 - 2e-4  # the quadratic penalty meets a floor to ~1e-4
    # The floor costs the objective (the sum of squared errors) on the other curves.
    assert np.sum((1 - held.as_array()) ** 2) > np.sum((1 - free.as_array()) ** 2)


def test_fore_aft_floors_come_from_table3_on_the_fitted_targets(paper_file, fore_aft_fit):
    """Each floor is Table 3's GOF on the targets being fitted, 5 % of its error above it.

    Checked on Table 2 and on a copy with a 10 % heavier APM (custom targets):
    the floors follow the data rather than staying Table 2's numbers.
    """
    table2 = paper_targets("fore-aft")
    heavier = replace(table2, magnitude={**table2.magnitude, "apm": 1.1 * table2.magnitude["apm"]})
    problem = fore_aft_problem(table2, shared_masses())
    settings = default_settings("fore-aft")
    assert settings.floor_gain == FORE_AFT_FLOOR_GAIN == 0.05
    for targets in (table2, heavier):
        table3 = evaluate("fore-aft", paper_file.fore_aft, targets).as_array()
        floors = settings.floor_vector(replace(problem, targets=targets))
        assert np.allclose(floors, table3 + 0.05 * (1 - table3), atol=1e-12)
    assert settings.floor_vector(replace(problem, targets=heavier))[4] != pytest.approx(
        settings.floor_vector(problem)[4], abs=1e-3)  # the APM magnitude's floor moved
    # The committed fit holds every floor (to the penalty's 1e-4).
    result = fore_aft_fit
    assert list(result.floors) == list(CURVES)
    assert all(result.gof.as_dict()[c] >= f - 2e-4 for c, f in result.floors.items())


def test_high_norm_order_lifts_the_worst_curve(default_file, small_p2_fit):
    """p = 8 raises the lowest GOF compared with the plain sum of squares (p = 2)."""
    problem, base, p2 = small_p2_fit
    assert shared_masses(default_file) == shared_masses()  # the fixture's problem is this one
    worst_p2 = p2.worst
    worst_p8 = fit(problem, replace(base, norm_order=8.0)).gof.worst
    assert worst_p8 > worst_p2 + 0.01


@pytest.mark.parametrize("options, message", [
    ({"weights": {"stht": 1.0}}, "unknown curve weight 'stht'"),
    ({"weights": {c: 0.0 for c in CURVES}}, "not all zero"),
    ({"weights": {"stht_mag": float("nan")}}, "finite, non-negative"),
    ({"weights": {"stht_mag": "heavy"}}, "'weights' values must be numbers"),
    ({"reference_gof": {"stht_mag": 1.0}}, "'reference_gof' values .* below 1"),
    ({"reference_gof": {"stht": 0.5}}, "unknown reference curve 'stht'"),
    ({"floor_gof": {"apm_mag": 1.2}}, "'floor_gof' values .* below 1"),
    ({"floor_gof": {"apm": 0.5}}, "unknown floor curve 'apm'"),
    ({"floor_penalty": 0.0}, "'floor_penalty' must be finite and positive"),
    ({"norm_order": 0.5}, "'norm_order' must be a finite number >= 1"),
    ({"n_starts": 0}, "'n_starts' must be a positive integer"),
    ({"max_nfev": 2.5}, "'max_nfev' must be a positive integer"),
    ({"n_candidates": 10, "n_starts": 20}, "n_refine <= n_starts <= n_candidates"),
])
def test_settings_are_validated_with_input_errors(options, message):
    """Bad settings are InputErrors (one line, naming FitSettings and the field), raised on construction."""
    with pytest.raises(InputError, match=message) as info:
        FitSettings(**options)
    assert str(info.value).startswith("FitSettings: ") and "\n" not in str(info.value)


def test_default_settings_reference_the_paper():
    s = default_settings("vertical")
    assert s.reference_gof["stht_mag"] == pytest.approx(0.9384)
    assert default_settings("fore-aft-extended").norm_order == 2.0


STUDY = ROOT / "studies" / "fit_default_parameters.py"


def _load_study():
    return script_module("studies/fit_default_parameters.py")


@pytest.fixture(scope="module")
def study_run(tmp_path_factory):
    """``studies/fit_default_parameters.py --out`` run once (its ``main``, in this process), with each
    ``identify`` call it makes recorded as (result, wall seconds around the call), keyed by axis; and
    its exit status, stdout, the --out path and the committed file's hash before and after."""
    study = _load_study()
    calls = {}

    def timed(axis, **kw):
        t0 = time.perf_counter()
        result = identify(axis, **kw)
        calls[axis] = (result, time.perf_counter() - t0)
        return result

    out = tmp_path_factory.mktemp("fit_study") / "fitted.toml"
    before = hashlib.sha256(DEFAULT_PARAMETER_FILE.read_bytes()).hexdigest()
    study.identify = timed
    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer), contextlib.redirect_stderr(io.StringIO()):
        status = study.main(["--out", str(out)])
    after = hashlib.sha256(DEFAULT_PARAMETER_FILE.read_bytes()).hexdigest()
    return {**calls, "status": status, "stdout": buffer.getvalue(), "out": out, "hashes": (before, after)}


def test_study_writes_the_default_sets_to_out(default_file, study_run):
    """``studies/fit_default_parameters.py --out`` reproduces the committed sets and leaves data/ alone."""
    out = study_run["out"]
    assert study_run["status"] == 0
    before, after = study_run["hashes"]
    assert after == before
    assert f"wrote {out}" in study_run["stdout"]
    written = load_parameter_file(out)
    for axis, section in SECTION_OF_AXIS.items():
        mine = evaluate(axis, written.sets[section]).as_array()
        committed = evaluate(axis, default_file.sets[section]).as_array()
        assert np.allclose(mine, committed, atol=2e-3), axis
    assert written.meta["name"] == "default" and written.meta["version_scipy"]


def test_study_script_runs_as_a_command():
    """The script's own entry (``python3 studies/fit_default_parameters.py``) imports, parses its
    arguments and exits: ``--help`` exits 0 naming --out (``study_run`` runs its ``main`` in-process)."""
    ok = subprocess.run([sys.executable, str(STUDY), "--help"], capture_output=True, text=True,
                        timeout=120, env={**os.environ, "MPLBACKEND": "Agg"})
    assert ok.returncode == 0 and "--out" in ok.stdout and "fit_default_parameters.py" in ok.stdout


def test_study_write_failure_is_one_line_and_leaves_nothing(tmp_path, monkeypatch, capsys):
    """An --out that cannot be written: exit 2, one ``error:`` line naming the path, no file.

    The fits run with a tiny screen here (the same code, a few evaluations) so the
    test checks the write path without paying for the full fit.
    """
    study = _load_study()
    tiny = FitSettings(n_candidates=4, n_starts=1, n_refine=1, max_nfev=2, progress=False)
    monkeypatch.setattr(study, "identify", lambda axis, **kw: identify(axis, settings=tiny, **kw))
    blocker = tmp_path / "file"
    blocker.write_text("")
    out = blocker / "fitted.toml"  # a folder that is a file
    before = sorted(p.name for p in tmp_path.iterdir())
    assert study.main(["--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and str(out) in err and "\n" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == before
