"""The guard's friction compensation on a shock's return (workbench.physics.guard.friction_compensation_n,
docs/controllers.md "Shocks", twenty-sixth pass), on the study's own pipeline: the realistic truth's 40 N
friction flips by 80 N where a pothole's stroke reverses, and that step is what set the LQG's Dz there."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.iso.evaluation import evaluate_acceleration
from workbench.iso.spine import acceleration_dose, positive_peaks, spinal_response
from workbench.study.cases import Design
from workbench.study.inputs import study_records
from workbench.study.occupants import resolve_occupants
from workbench.study.runner import design_controller
from workbench.study.schema import ControllerSpec, load_study
from workbench.study.setup import study_setup
from workbench.study.truths import simulate_on_truth

STUDY = """
[study]
name = "pothole-friction"
axis = "vertical"
duration_s = 3.0
seed = 1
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
name = "pothole"
kind = "pothole"
depth_m = 0.05
length_m = 0.5
speed_mps = 8.0
start_s = 1.0

[[truths]]
name = "realistic"
preset = "realistic"

[[truths]]
name = "ideal"

[[controllers]]
name = "passive"
"""


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Seat VDV and Dz of passive and of the LQG with and without its friction compensation, per truth."""
    path = tmp_path_factory.mktemp("friction") / "pothole.toml"
    path.write_text(STUDY)
    spec = load_study(path)
    setup = study_setup(spec)
    occupant = next(o for o in resolve_occupants(spec.occupants, spec.axis, spec.folder, spec.path) if o.nominal)
    record = study_records(spec)["pothole"]
    inp = spec.inputs[0]
    weighting, axis = setup.weighting()
    out = {}
    for truth in spec.truths:
        for name, options in (("passive", None), ("lqg", {}), ("lqg-no-comp", {"friction_compensation_n": 0.0})):
            ctrl = None
            if options is not None:
                cs = ControllerSpec(name=name, family="lqg", options=options)
                ctrl = design_controller(setup, Design((name, occupant.name, inp.name), cs, occupant, inp))[0]
            res = simulate_on_truth(setup, occupant, ctrl, record.time_s, record.acc_mps2, truth, 1)
            a = res.channels["seat_acc"]
            fs = 1.0 / res.sample_time_s
            vdv = evaluate_acceleration(a, fs, weighting, axis).vdv_mps175
            az = spinal_response(a - np.mean(a), fs)
            az = az[0] if isinstance(az, tuple) else az
            out[truth.name, name] = (vdv, acceleration_dose(positive_peaks(np.asarray(az))))
    return out


def test_realistic_pothole_meets_the_issue_targets_with_the_compensation(runs):
    """Realistic truth, 3 s (measured): the LQG's Dz 0.879 x passive's without the compensation (the 60 s
    shocks study: 0.882), 0.768 x with it (0.760); its VDV 0.660 -> 0.604 x (0.662 -> 0.600).  The issue's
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
