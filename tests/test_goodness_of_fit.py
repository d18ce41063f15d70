"""Eq. 13 and its phase convention, checked against the paper's reported figures."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from workbench.fitting.limits import phase_consistency
from workbench.fitting.goodness_of_fit import CURVES, gof, goodness_of_fit
from workbench.human.biodynamics import BiodynamicResponse
from workbench.human.vertical import vertical_response
from workbench.fitting.identification import PAPER_REPORTED_GOF, evaluate
from workbench.fitting.targets import BiodynamicTargets, paper_targets

G_MPS2 = 9.80665


def _eq13(ym, yc):
    """Eq. 13 written out, with the mean of |ym| as the scale (the module's phase convention)."""
    ym, yc = np.asarray(ym, float), np.asarray(yc, float)
    return 1.0 - np.sqrt(np.sum((ym - yc) ** 2) / (ym.size - 2)) / (np.sum(np.abs(ym)) / ym.size)


def _direct_fore_aft(p, f):
    """STHT, DPMI and APM from a direct solve of Eqs. 5-6 at each frequency.

    Absolute coordinates [X1, theta] per unit X0, Eq. 6 with Eq. 3's gravity
    sign (``- m5 ln g theta``); the backrest's force on the body is
    ``(kb + jw cb)(X0 - X1)``.  Independent of the closed form in
    ``workbench.human.fore_aft`` (which works relative to the seat).
    """
    M = p.m1 + p.m2 + p.m3 + p.m4 + p.m5
    stht, dpmi, apm = [], [], []
    for w in 2 * np.pi * np.asarray(f):
        sb, st = p.kb + 1j * w * p.cb, p.kt + 1j * w * p.ct
        A = np.array([[-w**2 * M + sb, -w**2 * p.m5 * p.ln],
                      [-w**2 * p.m5 * p.ln, -w**2 * p.m5 * p.ln**2 - p.m5 * p.ln * G_MPS2 + st]])
        x1, theta = np.linalg.solve(A, np.array([sb, 0.0]))
        force = sb * (1.0 - x1)
        stht.append(x1 + p.ln * theta)
        dpmi.append(force / (1j * w))
        apm.append(force / (-w**2))
    return {"stht": np.array(stht), "dpmi": np.array(dpmi), "apm": np.array(apm)}


def _phase_on_branch(h, reference_deg):
    """Unwrapped phase, degrees, moved by whole turns to start nearest ``reference_deg``."""
    ph = np.degrees(np.unwrap(np.angle(h)))
    return ph + 360.0 * np.round((reference_deg - ph[0]) / 360.0)


def test_table3_reproduces_the_reported_vertical_gofs(paper_file):
    """The issue's bar: within 1.5 points of each figure of section 6."""
    got = evaluate("vertical", paper_file.vertical).as_dict()
    for curve, reported in PAPER_REPORTED_GOF["vertical"].items():
        assert abs(got[curve] - reported) <= 0.015, curve


def test_table3_fore_aft_gofs_as_computed(paper_file):
    """What Table 3 gives on Table 2 (README): it does not reproduce the paper's APM claim.

    The paper claims APM 91.99 / 81.33; Table 3 gives 83.22 / 75.08.  The
    figures come from an independent computation (a direct solve of the printed
    Eqs. 5-6 at Table 2's frequencies and Eq. 13 written out), and the
    project's code must agree with it to 1e-9.
    """
    targets = paper_targets("fore-aft")
    direct = _direct_fore_aft(paper_file.fore_aft, targets.frequency_hz)
    independent = {}
    for fn, h in direct.items():
        independent[f"{fn}_mag"] = _eq13(targets.magnitude[fn], np.abs(h))
        independent[f"{fn}_phase"] = _eq13(targets.phase_deg[fn], _phase_on_branch(h, targets.phase_deg[fn][0]))
    expected = {"stht_mag": 0.4305, "stht_phase": 0.3870, "dpmi_mag": 0.7662,
                "dpmi_phase": 0.5648, "apm_mag": 0.8322, "apm_phase": 0.7508}
    got = evaluate("fore-aft", paper_file.fore_aft).as_dict()
    for curve, value in expected.items():
        assert independent[curve] == pytest.approx(value, abs=1e-4), curve
        assert got[curve] == pytest.approx(independent[curve], abs=1e-9), curve
    assert got["apm_mag"] < PAPER_REPORTED_GOF["fore-aft"]["apm_mag"] - 0.08


def test_default_fore_aft_gofs_match_the_direct_solve(default_file):
    """The committed fore-and-aft set, scored independently, gives what the project reports."""
    targets = paper_targets("fore-aft")
    direct = _direct_fore_aft(default_file.fore_aft, targets.frequency_hz)
    got = evaluate("fore-aft", default_file.fore_aft).as_dict()
    for fn, h in direct.items():
        assert got[f"{fn}_mag"] == pytest.approx(_eq13(targets.magnitude[fn], np.abs(h)), abs=1e-9)
        phase = _phase_on_branch(h, targets.phase_deg[fn][0])
        assert got[f"{fn}_phase"] == pytest.approx(_eq13(targets.phase_deg[fn], phase), abs=1e-9)


def test_perfect_fit_and_constant_offset():
    y = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    assert gof(y, y) == 1.0
    # rmse with N - 2 of a constant offset 0.3: 0.3 sqrt(6/4); mean 3.5.
    assert gof(y, y + 0.3) == pytest.approx(1 - 0.3 * np.sqrt(6 / 4) / 3.5, rel=1e-12)


@given(st.floats(-180, 180))
def test_phase_gof_uses_mean_of_absolute_values(offset_deg):
    """A lagging curve scores like its mirror image, and never above 1."""
    ph = paper_targets("vertical").phase_deg["apm"]
    assert gof(ph, ph + offset_deg) == pytest.approx(gof(-ph, -ph - offset_deg), abs=1e-12)
    assert gof(ph, ph + offset_deg) <= 1.0


def _targets_with_stht_phase(phase_deg):
    """Table 2 with its STHT phase replaced (same grid and other curves)."""
    t = paper_targets("fore-aft")
    return BiodynamicTargets(t.frequency_hz, dict(t.magnitude), {**t.phase_deg, "stht": np.asarray(phase_deg)})


@given(st.floats(-700.0, -200.0), st.floats(-170.0, 170.0), st.integers(-2, 2), st.floats(-60.0, 60.0))
def test_phase_is_compared_unwrapped_and_on_the_targets_branch(total_lag_deg, start_deg, turns, error_deg):
    """A phase that runs past -180 degrees (wrapping in ``angle``) on any whole-turn branch.

    The target lags from ``start + 360 turns`` by ``total_lag`` (over 21 points,
    at most 35 degrees a step, so unwrapping is unambiguous); the model is the
    same curve off by a constant ``error``, given only as complex numbers, so its
    raw angle wraps across +-180 degrees.  The GOF must be Eq. 13's for a
    constant error, ``1 - |error| sqrt(N / (N - 2)) / mean |target|``: without
    the unwrapping, or without the shift to the target's branch, it is far lower.
    """
    f = paper_targets("fore-aft").frequency_hz
    n = f.size
    target = start_deg + 360.0 * turns + np.linspace(0.0, total_lag_deg, n)
    model = np.exp(1j * np.radians(target + error_deg))
    assert np.ptp(np.angle(model)) > np.pi  # the raw angle does wrap
    targets = _targets_with_stht_phase(target)
    ones = np.ones(n, dtype=complex)
    got = goodness_of_fit(BiodynamicResponse(f, model, ones, ones), targets).stht_phase
    expected = 1.0 - abs(error_deg) * np.sqrt(n / (n - 2)) / np.mean(np.abs(target))
    assert got == pytest.approx(expected, abs=1e-9)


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
