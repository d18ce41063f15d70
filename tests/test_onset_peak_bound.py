"""The from-onset peak bound (workbench.rig.onset_peak_bound) against the truth simulator and its own certificate.

Checks: the optimum's forces replayed through ``run_truth`` give the program's seat acceleration (1e-9 of its
peak) and its FFT-weighted peak (the seat block's), with the stroke within the limit; the weak-duality
certificate is at most the optimum and within 1e-6 of it; no force sequence within the limits that keeps the
stroke (random perturbations of the optimum, replayed) has a lower peak than the certificate; the force is
zero before the onset; a tiny force limit leaves passive's peak; fewer rows (a window) only lower the bound;
nonlinear truths and bad numbers are refused with one line.
"""

from __future__ import annotations

import numpy as np
import pytest

from workbench.errors import InputError, exit_status
from workbench.iso.excitation import half_sine_shock
from workbench.rig.clairvoyant_active import ReplayForce
from workbench.rig.effects import parse_effect
from workbench.rig.onset_peak_bound import onset_peak_bound, weighted_peak_mps2
from workbench.rig.truth import run_truth, truth_model

from repo_scripts import ROOT, script_module
from truth_reference import REALISTIC, default_rig

FS = 500.0
LIMIT_N = 1000.0
STROKE_M = 0.02     # a 20 mm travel, so a 0.48 m/s pulse must be followed within it (the stroke rows bind)
ONSET_S = 0.1


def _setup(effects=()):
    rig = default_rig(FS)
    eff = [parse_effect(t) for t in effects]
    return rig, truth_model(rig, eff, 1.0), [e for e in eff if e.is_nonlinear]


def _pulse(seconds=0.8):
    return np.asarray(half_sine_shock(15.0, 0.05, seconds, FS, start_s=ONSET_S).acc_mps2)


def _replay(rig, model, force_n, w, rate=FS):
    return run_truth(model, rig, [], ReplayForce(force_n, 1.0 / rate), w, FS, 1, force_limit_n=LIMIT_N)


@pytest.fixture(scope="module")
def bound():
    rig, model, _ = _setup()
    w = _pulse()
    return rig, model, w, onset_peak_bound(model, [], w, FS, FS, LIMIT_N, STROKE_M, onsets_s=[ONSET_S])


def test_the_optimum_replays_on_the_truth_simulator(bound):
    rig, model, w, b = bound
    r = _replay(rig, model, b.force_n, w)
    scale = np.abs(r.seat_acc).max()
    assert np.abs(r.seat_acc - b.acc_mps2).max() <= 1e-9 * scale
    assert np.abs(r.stroke - b.stroke_m).max() <= 1e-12
    assert np.abs(r.stroke).max() <= STROKE_M * (1 + 1e-9)
    assert weighted_peak_mps2(r.seat_acc, FS) == pytest.approx(b.peak_mps2, rel=1e-9)
    assert b.weighted_fft_peak_mps2 == pytest.approx(b.peak_mps2, rel=1e-9)
    assert np.abs(b.force_n).max() <= LIMIT_N * (1 + 1e-12)
    # the stroke rows bind: the bound is not simply the isolated seat
    assert np.abs(r.stroke).max() >= 0.999 * STROKE_M


def test_the_certificate_is_below_the_optimum_and_near_it(bound):
    *_, b = bound
    assert b.certified_peak_mps2 <= b.peak_mps2 * (1 + 1e-9)
    assert b.certified_peak_mps2 >= b.peak_mps2 * (1 - 1e-6)


@pytest.fixture(scope="module")
def tighter(bound):
    """The optimum for a travel 10 % shorter: a force sequence inside the original travel, not at its edge."""
    rig, model, w, _ = bound
    return onset_peak_bound(model, [], w, FS, FS, LIMIT_N, 0.9 * STROKE_M, onsets_s=[ONSET_S])


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_no_force_within_the_limits_is_below_the_certificate(bound, tighter, seed):
    # Force sequences within the limits that keep the stroke: mixtures of the optimum and the shorter travel's
    # optimum (the stroke is affine in the force, so each keeps the travel), perturbed at random and kept where
    # the replayed stroke is still within the limit.  Every one's weighted peak is at or above the certificate.
    rig, model, w, b = bound
    rng = np.random.default_rng(seed)
    free = b.force_n != 0.0
    kept = 0
    for alpha in (0.2, 0.5, 0.8):
        for size in (0.5, 2.0, 10.0):
            f = alpha * b.force_n + (1 - alpha) * tighter.force_n
            f = np.clip(f + size * rng.standard_normal(f.size) * free, -LIMIT_N, LIMIT_N)
            r = _replay(rig, model, f, w)
            if np.abs(r.stroke).max() <= STROKE_M:
                kept += 1
                assert weighted_peak_mps2(r.seat_acc, FS) >= b.certified_peak_mps2 * (1 - 1e-9)
    assert kept >= 6   # most mixtures keep the travel: the check is not empty
    # the shorter travel costs peak: its optimum is above the original's bound
    assert tighter.certified_peak_mps2 > b.peak_mps2


def test_zero_force_before_the_onset_and_a_tiny_force_limit_is_passive():
    rig, model, _ = _setup()
    w = _pulse()
    b = onset_peak_bound(model, [], w, FS, FS, LIMIT_N, STROKE_M, onsets_s=[ONSET_S])
    assert np.all(b.force_n[:int(round(ONSET_S * FS))] == 0.0)
    passive = _replay(rig, model, np.zeros(1), w)
    tiny = onset_peak_bound(model, [], w, FS, FS, 1e-3, 1.0, onsets_s=[ONSET_S])
    assert tiny.certified_peak_mps2 == pytest.approx(weighted_peak_mps2(passive.seat_acc, FS), rel=1e-4)


def test_a_window_only_lowers_the_bound_and_a_slower_force_only_raises_it(bound):
    rig, model, w, b = bound
    short = onset_peak_bound(model, [], w, FS, FS, LIMIT_N, STROKE_M, onsets_s=[ONSET_S], window_s=0.2)
    assert short.certified_peak_mps2 <= b.peak_mps2 * (1 + 1e-9)
    slow = onset_peak_bound(model, [], w, FS, FS / 4, LIMIT_N, STROKE_M, onsets_s=[ONSET_S])
    assert slow.certified_peak_mps2 >= b.certified_peak_mps2 * (1 - 1e-9)
    r = _replay(rig, model, slow.force_n, w, FS / 4)
    assert weighted_peak_mps2(r.seat_acc, FS) == pytest.approx(slow.peak_mps2, rel=1e-9)


def test_refusals():
    rig, model, nonlinear = _setup(REALISTIC)
    w = _pulse()
    with pytest.raises(InputError, match="nonlinear effects"):
        onset_peak_bound(model, nonlinear, w, FS, FS, LIMIT_N, STROKE_M, onsets_s=[ONSET_S])
    _, ideal, _ = _setup()
    for kwargs, text in ((dict(stroke_limit_m=0.0), "stroke limit"), (dict(window_s=-1.0), "window"),
                         (dict(onsets_s=[10.0]), "no force period")):
        args = dict(stroke_limit_m=STROKE_M, onsets_s=[ONSET_S]) | kwargs
        with pytest.raises(InputError, match=text):
            onset_peak_bound(ideal, [], w, FS, FS, LIMIT_N, **args)
    with pytest.raises(InputError, match="more than"):
        onset_peak_bound(ideal, [], np.zeros(7000), FS, FS, LIMIT_N, STROKE_M, onsets_s=[ONSET_S])


@pytest.mark.parametrize("argv, text", [
    (["--study", "no-such-study.toml"], "no-such-study.toml"),
    (["--study", "studies/shocks.toml", "--inputs", "shock-ride"], "no shock input 'shock-ride'"),
    (["--study", "benchmarks/shock_variety.toml", "--inputs", "pulse10", "--window", "0"], "--window"),
    (["--study", "benchmarks/shock_variety.toml", "--inputs", "pulse10", "--json", "no/such/folder/b.json"],
     "no such folder"),
])
def test_the_benchmark_refuses_bad_input_before_solving(argv, text, capsys, monkeypatch):
    # benchmarks/onset_peak_bound.py: one line naming what is wrong, exit 2, before any program is solved
    monkeypatch.chdir(ROOT)
    script = script_module("benchmarks/onset_peak_bound.py")
    monkeypatch.setattr(script, "bound_row", lambda *a: pytest.fail("solved despite bad input"))
    assert exit_status(script.main, argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and text in err and "\n" not in err
