"""A linear law followed by the end-stop guard runs in the compiled truth loop (workbench.physics.stepper).

The reference is the same controller stepped from Python (its ``guarded_law()`` hidden, so run_truth takes
its driven loop, which steps ``LinearController.step`` and ``EndstopGuard.apply`` per sample) and run_truth's
NumPy loop of the same scheme (``tests/truth_reference.py``; on the ideal truth the pre-stepper loop).  Both do the guard's arithmetic through
``workbench.physics.guard``; the compiled loop does the controller's dot products in another order, so the
channels agree to rounding: 1e-9 of each channel's peak (the runs show ~1e-13).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

import workbench.physics.stepper as stepper
from workbench.iso.excitation import half_sine_shock, iso7096_excitation
from workbench.rig.effects import parse_effect
from workbench.rig.truth import Sensors, run_truth, truth_model
from workbench.seat.design_context import DesignContext
from workbench.simulation.multirate import HeldController

from controllers.lqg import design_lqg
from controllers.skyhook import design_skyhook

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from truth_reference import CHANNELS, REALISTIC  # noqa: E402
from truth_reference import default_rig, stepped_in_python  # noqa: E402
from truth_reference import python_run_truth as reference_run_truth  # noqa: E402

RATE_HZ = 500.0
FORCE_LIMIT_N = 1000.0
SUBSTEPS = 4
RTOL = 1e-9


@pytest.fixture(scope="module")
def rig():
    return default_rig(RATE_HZ)


def _controller(family):
    context = DesignContext(controller_rate_hz=250.0 if family == "lqg-250" else RATE_HZ,
                            force_limit_n=FORCE_LIMIT_N)
    ctrl = design_skyhook(context) if family == "skyhook" else design_lqg(context)
    assert ctrl.guard is not None and ctrl.linear_law() is None and ctrl.guarded_law() is not None
    return HeldController(ctrl, 2, 1.0 / RATE_HZ) if family == "lqg-250" else ctrl


def _guard_of(ctrl):
    return (ctrl.inner if isinstance(ctrl, HeldController) else ctrl).guard


def _assert_same(new, ref):
    assert new.samples == ref.samples
    assert (new.divergence is None) == (ref.divergence is None)
    pairs = [(name, getattr(new, name), getattr(ref, name)) for name in CHANNELS]
    pairs += [(f"measured {m}", new.measured[m], ref.measured[m]) for m in ref.measured]
    for name, a, b in pairs:
        scale = max(float(np.max(np.abs(b))), 1e-300)
        assert np.max(np.abs(a - b)) <= RTOL * scale, name


def _runs(rig, effect_texts, ctrl, w, offsets, force_limit_n=FORCE_LIMIT_N):
    """(compiled, stepped from Python, the NumPy loop) and the guard's active steps of each."""
    effs = [parse_effect(e) for e in effect_texts]
    model = truth_model(rig, effs, float(np.sqrt(np.mean(w ** 2))))
    nl = [e for e in effs if e.is_nonlinear]
    guard = _guard_of(ctrl)
    with pytest.MonkeyPatch.context() as mp:  # the guarded law must not take the driven loop
        mp.setattr(stepper, "driven_start", _not_called)
        out = [(run_truth(model, rig, nl, ctrl, w, RATE_HZ, SUBSTEPS, offsets, force_limit_n), guard.active_steps)]
    for c, run in ((stepped_in_python(ctrl), run_truth), (ctrl, reference_run_truth)):
        out.append((run(model, rig, nl, c, w, RATE_HZ, SUBSTEPS, offsets, force_limit_n), guard.active_steps))
    return out


def _not_called(*args):
    raise AssertionError("run_truth stepped the guarded law from Python")


@pytest.mark.parametrize("family", ["skyhook", "lqg", "lqg-250"])
@pytest.mark.parametrize("truth", ["ideal", "realistic"])
def test_guarded_law_on_a_pulse_equals_the_python_step(rig, family, truth):
    """A 15 m/s^2, 0.1 s half-sine pulse (2 s) takes the seat toward its stop: the guard acts on tens of
    samples, and every channel, and the guard's count, equal the per-sample path's."""
    ctrl = _controller(family)
    w = half_sine_shock(15.0, 0.1, 2.0, RATE_HZ, start_s=0.5).acc_mps2
    if truth == "ideal":
        runs = _runs(rig, (), ctrl, w, None, math.inf)
    else:
        off = Sensors(acc_noise_mps2=0.02, acc_bias_mps2=0.02, stroke_noise_m=1e-4,
                      stroke_bias_m=2e-4).offsets(w.size, np.random.default_rng(3))
        runs = _runs(rig, REALISTIC, ctrl, w, off)
    (compiled, n_compiled), (stepped, n_stepped), (ref, n_ref) = runs
    assert n_compiled == n_stepped == n_ref >= 10
    _assert_same(compiled, stepped)
    _assert_same(compiled, ref)


@pytest.mark.parametrize("family", ["skyhook", "lqg"])
def test_guarded_law_on_em1_equals_the_python_step(rig, family):
    """3 s of EM1 on the realistic truth, sensors biased and noisy: the guard rarely acts, the law rules."""
    ctrl = _controller(family)
    w = iso7096_excitation("EM1", 3.0, RATE_HZ, seed=1).acc_mps2
    off = Sensors(acc_noise_mps2=0.02, acc_bias_mps2=0.02, stroke_noise_m=1e-4,
                  stroke_bias_m=2e-4).offsets(w.size, np.random.default_rng(1))
    (compiled, n_compiled), (stepped, n_stepped), (ref, n_ref) = _runs(rig, REALISTIC, ctrl, w, off)
    assert n_compiled == n_stepped == n_ref
    _assert_same(compiled, stepped)
    _assert_same(compiled, ref)
    assert np.max(np.abs(compiled.force_cmd)) > 10.0
