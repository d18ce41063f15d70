"""The guard's friction compensation on a shock's return (workbench.physics.guard.friction_compensation_n,
docs/controllers.md "Shocks", twenty-sixth pass), on the study's own pipeline: the realistic truth's 40 N
friction flips by 80 N where a pothole's stroke reverses, and that step is what set the LQG's Dz there."""

from __future__ import annotations

import pytest

import study_fakes
from workbench.report import report_metrics
from workbench.study import load_study, run_study

#: The shipped shocks study's pothole, seat and truths, 3 s; the LQG with and without its compensation.
EXTRA = """
[seat]
force_limit_n = 1000.0
stroke_limit_m = 0.05

[[truths]]
name = "realistic"
preset = "realistic"

[[truths]]
name = "ideal"

[[controllers]]
name = "lqg-no-comp"
family = "lqg"
options = { friction_compensation_n = 0.0 }
"""
POTHOLE = 'name = "pothole"\nkind = "pothole"\ndepth_m = 0.05\nlength_m = 0.5\nspeed_mps = 8.0\nstart_s = 1.0'


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """(truth, controller) -> (seat VDV, Dz) of passive and of the LQG with and without its compensation."""
    path = tmp_path_factory.mktemp("friction") / "pothole.toml"
    study_fakes.write_study(path, extra=EXTRA, controllers=("passive", "lqg"), inputs=[POTHOLE], duration_s=3.0,
                            name="pothole-friction", front_points=0)
    cases = report_metrics(run_study(load_study(path), progress=False))["cases"]
    return {(c["truth"], c["controller"]): (c["seat"]["vdv_mps175"], c["seat"]["dz_mps2"]) for c in cases}


def test_realistic_pothole_meets_the_issue_targets_with_the_compensation(runs):
    """Realistic truth, 3 s (measured): the LQG's Dz 0.881 x passive's without the compensation (the 60 s
    shocks study: 0.882), 0.769 x with it (0.760); its VDV 0.662 -> 0.605 x (0.662 -> 0.600).  The issue's
    0.70 x VDV and 0.80 x Dz, held to 0.65 and 0.78 (the 3 s record is within 0.01 of the study's 60 s)."""
    (pv, pd), (v, d), (v0, d0) = (runs["realistic", k] for k in ("passive", "lqg", "lqg-no-comp"))
    assert d0 / pd > 0.85  # the miss it was
    assert d / pd <= 0.78 and v / pv <= 0.65
    assert d <= 0.9 * d0


def test_ideal_pothole_unharmed(runs):
    """The ideal truth has no friction, so the compensation cancels what is not there: the LQG stays far below
    passive (3 s, measured: VDV 0.275 -> 0.288 x, Dz 0.179 -> 0.218 x)."""
    (pv, pd), (v, d), (v0, d0) = (runs["ideal", k] for k in ("passive", "lqg", "lqg-no-comp"))
    assert v / pv <= 0.35 and d / pd <= 0.35
    assert v <= 1.15 * v0
