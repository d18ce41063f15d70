"""Eq. 13 and its phase convention, checked against the paper's reported figures."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from workbench.fitting.limits import phase_consistency
from workbench.fitting.goodness_of_fit import CURVES, gof, goodness_of_fit
from workbench.human.vertical import vertical_response
from workbench.fitting.identification import PAPER_REPORTED_GOF, evaluate
from workbench.fitting.targets import paper_targets


def test_table3_reproduces_the_reported_vertical_gofs(paper_file):
    """The issue's bar: within 1.5 points of each figure of section 6."""
    got = evaluate("vertical", paper_file.vertical).as_dict()
    for curve, reported in PAPER_REPORTED_GOF["vertical"].items():
        assert abs(got[curve] - reported) <= 0.015, curve


def test_table3_fore_aft_gofs_as_computed(paper_file):
    """What Table 3 gives on Table 2 (README): it does not reproduce the paper's APM claim.

    The paper claims APM 91.99 / 81.33; Table 3 gives 83.22 / 75.08.  Pinned to
    0.01 points so a change to the model or the convention shows up here.
    """
    got = evaluate("fore-aft", paper_file.fore_aft).as_dict()
    expected = {"stht_mag": 0.4305, "stht_phase": 0.3870, "dpmi_mag": 0.7662,
                "dpmi_phase": 0.5648, "apm_mag": 0.8322, "apm_phase": 0.7508}
    for curve, value in expected.items():
        assert got[curve] == pytest.approx(value, abs=1e-4), curve
    assert got["apm_mag"] < PAPER_REPORTED_GOF["fore-aft"]["apm_mag"] - 0.08


def test_perfect_fit_and_constant_offset():
    y = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    assert gof(y, y) == 1.0
    # rmse with N - 2 of a constant offset 0.3: 0.3 sqrt(6/4); mean 3.5.
    assert gof(y, y + 0.3) == pytest.approx(1 - 0.3 * np.sqrt(6 / 4) / 3.5, rel=1e-12)


@given(st.floats(-180, 180), st.integers(-3, 3))
def test_phase_gof_uses_mean_of_absolute_values_and_ignores_whole_turns(offset_deg, turns):
    """A lagging curve scores like its mirror image, and 360-degree shifts do not matter."""
    targets = paper_targets("vertical")
    r = vertical_response(np.ones(17) * 1.0 + np.arange(17), targets.frequency_hz)  # any stable response
    base = goodness_of_fit(r, targets)
    shifted = type(r)(r.frequency_hz, r.stht * np.exp(1j * np.radians(360.0 * turns)), r.dpmi, r.apm)
    assert goodness_of_fit(shifted, targets).stht_phase == pytest.approx(base.stht_phase, abs=1e-12)
    ph = targets.phase_deg["apm"]
    assert gof(ph, ph + offset_deg) == pytest.approx(gof(-ph, -ph - offset_deg), abs=1e-12)
    assert gof(ph, ph + offset_deg) <= 1.0


def test_n_minus_2_is_the_convention_that_reproduces_the_paper(paper_file):
    """With N instead of N - 2 the DPMI magnitude moves 2 points from the paper's 81.33."""
    targets = paper_targets("vertical")
    r = vertical_response(paper_file.vertical, targets.frequency_hz)
    ym, yc = targets.magnitude["dpmi"], np.abs(r.dpmi)
    with_n = 1 - np.sqrt(np.mean((ym - yc) ** 2)) / np.mean(np.abs(ym))
    assert abs(with_n - 0.8133) > 0.015
    assert abs(gof(ym, yc) - 0.8133) < 0.015


def test_dpmi_apm_phase_limit_holds_for_any_model(paper_file, default_file):
    """The triangle-inequality bound: no model has negative slack on Table 1."""
    targets = paper_targets("vertical")
    limit = phase_consistency(targets)
    for params in (paper_file.vertical, default_file.vertical):
        g = evaluate("vertical", params)
        assert limit.slack(g.apm_phase, g.dpmi_phase) >= 0.0
    rng = np.random.default_rng(0)
    batch = paper_file.vertical.as_vector() * np.exp(rng.normal(0, 0.7, (2000, 17)))
    g = goodness_of_fit(vertical_response(batch, targets.frequency_hz), targets)
    assert np.min(limit.slack(g.apm_phase, g.dpmi_phase)) >= -1e-9


def test_three_points_on_both_phases_is_at_the_limit():
    """Paper + 3 points on both DPMI and APM phase leaves a common margin of 0.02 points at most."""
    limit = phase_consistency(paper_targets("vertical"))
    reported = PAPER_REPORTED_GOF["vertical"]
    margin = limit.best_equal_margin(reported["apm_phase"] + 0.03, reported["dpmi_phase"] + 0.03)
    assert 0.0 < margin < 0.0003


def test_curves_order():
    assert CURVES == ("stht_mag", "stht_phase", "dpmi_mag", "dpmi_phase", "apm_mag", "apm_phase")


def test_fore_aft_phase_pair_ceiling(default_file):
    """Table 2's DPMI and APM phases cap their sum at 1.571 for any model; the extended fit is below it."""
    limit = phase_consistency(paper_targets("fore-aft"))
    assert limit.best_phase_sum() == pytest.approx(1.5711, abs=1e-4)
    g = evaluate("fore-aft-extended", default_file.sets["fore_aft_extended"])
    assert g.apm_phase + g.dpmi_phase <= limit.best_phase_sum()
    assert limit.slack(g.apm_phase, g.dpmi_phase) >= 0.0
