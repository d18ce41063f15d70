"""The project's fits: what they reach, inside which bounds, and that they reproduce."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from workbench.fitting.bounds import BOUNDS, TOTAL_MASS_KG
from workbench.fitting.fit import FitSettings, fit, fore_aft_problem
from workbench.fitting.goodness_of_fit import CURVES
from workbench.fitting.identification import PAPER_REPORTED_GOF, default_settings, evaluate, identify, shared_masses
from workbench.fitting.targets import paper_targets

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
    mine = evaluate("fore-aft", default_file.fore_aft).as_dict()
    table3 = evaluate("fore-aft", paper_file.fore_aft).as_dict()
    for curve in CURVES:
        assert mine[curve] >= table3[curve], curve
    _within_bounds(default_file.fore_aft)
    # The fore-and-aft sets share the vertical masses.
    assert default_file.fore_aft.m4 == default_file.vertical.m4


def test_default_extended_mean_at_least_085(default_file):
    g = evaluate("fore-aft-extended", default_file.sets["fore_aft_extended"])
    assert g.mean >= 0.85
    _within_bounds(default_file.sets["fore_aft_extended"])


def test_vertical_fit_reproduces_the_committed_set(default_file):
    """Rerunning the default fit (seeded) lands on the committed GOFs."""
    result = identify("vertical", progress=False)
    committed = evaluate("vertical", default_file.vertical).as_array()
    assert np.allclose(result.gof.as_array(), committed, atol=2e-3)
    assert abs(result.parameters.total_mass_kg - TOTAL_MASS_KG) < 1e-6
    assert result.seconds > 0


def test_fore_aft_fit_is_seeded_and_reproducible(default_file):
    a = identify("fore-aft", progress=False)
    b = identify("fore-aft", progress=False)
    assert a.parameters == b.parameters
    committed = evaluate("fore-aft", default_file.fore_aft).as_array()
    assert np.allclose(a.gof.as_array(), committed, atol=2e-3)
    assert shared_masses(default_file) == [default_file.vertical.m1, default_file.vertical.m2,
                                           default_file.vertical.m3, default_file.vertical.m4,
                                           default_file.vertical.m5]


def test_high_norm_order_lifts_the_worst_curve(default_file):
    """p = 8 raises the lowest GOF compared with the plain sum of squares (p = 2)."""
    problem = fore_aft_problem(paper_targets("fore-aft"), shared_masses(default_file))
    base = FitSettings(progress=False, n_candidates=1500, n_starts=8, n_refine=3)
    worst_p2 = fit(problem, replace(base, norm_order=2.0)).gof.worst
    worst_p8 = fit(problem, replace(base, norm_order=8.0)).gof.worst
    assert worst_p8 > worst_p2 + 0.01


def test_weights_are_validated():
    with pytest.raises(ValueError, match="unknown curve weight"):
        FitSettings(weights={"stht": 1.0}).weight_vector()
    with pytest.raises(ValueError, match="not all zero"):
        FitSettings(weights={c: 0.0 for c in CURVES}).weight_vector()
    with pytest.raises(ValueError, match="below 1"):
        FitSettings(reference_gof={"stht_mag": 1.0}).error_scale()


def test_default_settings_reference_the_paper():
    s = default_settings("vertical")
    assert s.reference_gof["stht_mag"] == pytest.approx(0.9384)
    assert default_settings("fore-aft-extended").norm_order == 2.0
