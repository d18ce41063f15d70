"""The distortion route: residual power against its noise-only expectation, the cushion fitted by simulation."""

import numpy as np
import pytest

from test_rig_cases import case
from workbench.rig.candidates import prepare_run
from workbench.rig.diagnosis import DiagnosisSettings, diagnose
from workbench.rig.distortion import noise_expectation, power_excess
from workbench.rig.effects import Effect
from workbench.rig.report import gap_figures


@pytest.fixture(scope="module")
def null_logs():
    return case(duration_s=12.0)[2]


def test_noise_expectation_matches_a_right_models_residual(null_logs):
    # For the model that generated the data, residual power / expectation averages 1 over
    # the 3 x 14 cells of a run; over five runs of 12 s (5 segments each) the mean of the
    # ratio has a spread of a few per cent, 0.15 is several of them.
    ratios = np.stack([power_excess(d, d.y0) + 1.0 for d in (prepare_run(r) for r in null_logs)])
    assert abs(float(ratios.mean()) - 1.0) < 0.15


def test_noise_expectation_carries_the_floor_noise_through_the_model(null_logs):
    # Stroke at 1 Hz: the floor sensor's noise through the model (|H| ~ 1/w^2) dominates the
    # stroke sensor's own, so the expectation there is far above the white level of the stroke.
    d = prepare_run(null_logs[0])
    n = noise_expectation(d)
    assert n[2, 0] / n[2, -1] > 10.0


def test_cushion_hardening_compression_law_is_named_with_its_ratio():
    logs = case((Effect("cushion-hardening", {"ratio": 8.0}, "compression"),), duration_s=12.0)[2]
    # Three candidates keep the test short: the right one, another nonlinear one, a linear one.
    result = diagnose(logs, settings=DiagnosisSettings(candidates=("cushion-hardening", "end-stop", "occupant-mass")))
    assert result.verdict == "cushion-hardening"
    assert result.route == "distortion"
    p = result.effects[0].parameters
    assert p["law"] == "compression"
    # 25 %: the benchmark's median on correct cases is within its 20 % target; on 12 s runs
    # with two folds of two or three runs the fitted ratio scatters more.
    assert p["ratio"] == pytest.approx(8.0, rel=0.25)
    assert result.effects[0].shrink > 0.7
    # The report's spectra are on the scale the candidates were scored on.
    fig = gap_figures(result)[0]
    assert fig.axes[0].get_ylabel() == "residual power / noise"
