"""The active-seat bounds (workbench.rig.clairvoyant_active) against the truth simulator they mirror.

Checks: the CasADi recurrence reproduces ``run_truth`` sample by sample under an active force (ideal
truth and the realistic effects: actuator lag and a delay of a non-whole number of samples, friction,
end-stops struck); its cost is the 4th power of the causally Wk-weighted seat acceleration; its
reverse-mode gradient agrees with central differences; the optima keep the force and the stroke
limits replayed through ``run_truth``; the from-onset bound, with fewer freedoms, is no lower than the
clairvoyant one and holds the force at zero before the onset; zero force is the passive seat.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from workbench.errors import InputError
from workbench.iso.evaluation import evaluate_acceleration
from workbench.iso.excitation import half_sine_shock, iso7096_excitation
from workbench.iso.weighting import design_weighting_filter
from workbench.rig.clairvoyant_active import ReplayForce, active_bound, active_sweep, free_periods
from workbench.rig.description import build_rig
from workbench.rig.effects import parse_effect
from workbench.rig.truth import run_truth, truth_model

from truth_reference import REALISTIC

FS = 500.0
RATE = 125.0
SUBSTEPS = 4
LIMIT_N = 1000.0


def _setup(effects=REALISTIC):
    rig = build_rig(name="t", axis="vertical", human="default", human_source="default",
                    seat_values={"ms": 20.0, "ks": 4275.0, "cs": 432.2, "stroke_limit_m": 0.05},
                    cushion_values=None, actuator_model="ideal", actuator_values={},
                    controller_rate_hz=FS, source="test", where="test")
    eff = [parse_effect(t) for t in effects]
    return rig, truth_model(rig, eff, 1.0), [e for e in eff if e.is_nonlinear]


def _pulse(seconds, onset_s=0.3, peak_mps2=15.0):
    return np.asarray(half_sine_shock(peak_mps2, 0.05, seconds, FS, start_s=onset_s).acc_mps2)


def _replay(rig, model, nonlinear, force_n, w):
    return run_truth(model, rig, nonlinear, ReplayForce(force_n, 1.0 / RATE), w, FS, SUBSTEPS, force_limit_n=LIMIT_N)


@pytest.mark.parametrize("effects", [(), REALISTIC, ("actuator-lag:law=delay-only,delay_s=0.003",
                                                      "end-stop:travel_m=0.01,exponent=2")])
def test_the_recurrence_is_the_truth_simulator(effects):
    # Random forces in the box on 1 s of EM1 scaled by 3 (the 10 mm stops of the third case are
    # struck): seat acceleration and stroke of the CasADi sweep and of run_truth, the same arithmetic
    # in another order, agree to 1e-9 of their peaks; the cost is the mean 4th power of run_truth's seat
    # acceleration through the causal Wk filter (sosfilt from rest) to rounding.
    rig, model, nonlinear = _setup(effects)
    w = 3.0 * np.asarray(iso7096_excitation("EM1", duration_s=1.0, fs_hz=FS, seed=4).acc_mps2)
    sweep = active_sweep(model, nonlinear, w, FS, RATE, LIMIT_N, SUBSTEPS)
    z = np.random.default_rng(5).uniform(-1.0, 1.0, sweep.size1_in(0))
    cost, seat, stroke = (np.asarray(v).ravel() for v in sweep(z))
    run = _replay(rig, model, nonlinear, LIMIT_N * z, w)
    if "end-stop:travel_m=0.01,exponent=2" in effects:
        assert np.max(np.abs(run.stroke)) > 0.01
    assert np.max(np.abs(seat - run.seat_acc)) <= 1e-9 * np.max(np.abs(run.seat_acc))
    assert np.max(np.abs(stroke - run.stroke)) <= 1e-9 * np.max(np.abs(run.stroke))
    weighted = design_weighting_filter("Wk", FS).apply(run.seat_acc)
    assert float(cost[0]) == pytest.approx(np.mean(weighted ** 4), rel=1e-9)


@settings(max_examples=4, deadline=None)
@given(seed=st.integers(0, 2 ** 31 - 1))
def test_the_gradient_is_the_central_difference(seed):
    # d cost / d z_i by one reverse sweep against (cost(z + h e_i) - cost(z - h e_i)) / 2h, h = 1e-6:
    # the truncation error is O(h^2) of the smooth (tanh friction, stops not struck) cost, far under 1e-5.
    rig, model, nonlinear = _setup(REALISTIC)
    w = _pulse(0.5, 0.05)
    sweep = active_sweep(model, nonlinear, w, FS, RATE, LIMIT_N, SUBSTEPS)
    zs = ca.MX.sym("z", sweep.size1_in(0))
    cost = sweep(zs)[0]
    fg = ca.Function("fg", [zs], [cost, ca.gradient(cost, zs)])
    rng = np.random.default_rng(seed)
    z = rng.uniform(-0.5, 0.5, sweep.size1_in(0))
    grad = np.asarray(fg(z)[1]).ravel()
    for i in rng.choice(z.size, 3, replace=False):
        e = np.zeros(z.size)
        e[i] = 1e-6
        fd = (float(fg(z + e)[0]) - float(fg(z - e)[0])) / 2e-6
        assert fd == pytest.approx(grad[i], rel=1e-5, abs=1e-7 * np.max(np.abs(grad)))


@pytest.fixture(scope="module")
def bounds():
    # The realistic truth on 1 s with a 15 m/s^2, 50 ms pulse at 0.3 s and a 30 mm stroke limit,
    # which the passive seat (33 mm) exceeds: the stroke constraint is active in both bounds.
    # (Few iterations: the checks hold at any point the optimiser returns.)
    rig, model, nonlinear = _setup(REALISTIC)
    w = _pulse(1.0)
    kw = dict(substeps=SUBSTEPS, max_iter=40, rounds=4)
    b = active_bound(model, nonlinear, w, FS, RATE, LIMIT_N, 0.03, onsets_s=[0.3], **kw)
    a = active_bound(model, nonlinear, w, FS, RATE, LIMIT_N, 0.03, starts=[np.zeros(b.force_n.size), b.force_n],
                     **kw)
    return rig, model, nonlinear, w, a, b


def test_the_optima_keep_the_force_and_stroke_limits_on_the_truth_simulator(bounds):
    rig, model, nonlinear, w, a, b = bounds
    passive = run_truth(model, rig, nonlinear, None, w, FS, SUBSTEPS)
    assert np.max(np.abs(passive.stroke)) > 0.03          # the limit binds
    for found in (a, b):
        assert np.all(np.abs(found.force_n) <= LIMIT_N)
        run = _replay(rig, model, nonlinear, found.force_n, w)
        assert np.max(np.abs(run.force_cmd)) <= LIMIT_N and np.max(np.abs(run.force)) <= LIMIT_N * (1 + 1e-12)
        assert np.max(np.abs(run.stroke)) <= 0.03
        assert np.max(np.abs(run.stroke)) == pytest.approx(found.stroke_max_m, rel=1e-9)
        # The optimiser's VDV is workbench.iso's VDV of the replay with the same causal (IIR) weighting.
        iir = evaluate_acceleration(run.seat_acc, FS, "Wk", method="iir").vdv_mps175
        assert iir == pytest.approx(found.vdv_iir_mps175, rel=1e-9)
        # and the study's FFT-weighted VDV is below passive's (which runs through the 30 mm limit).
        assert evaluate_acceleration(run.seat_acc, FS).vdv_mps175 < evaluate_acceleration(passive.seat_acc,
                                                                                           FS).vdv_mps175


def test_the_from_onset_bound_is_no_lower_than_the_clairvoyant_one(bounds):
    *_, a, b = bounds
    assert b.vdv_iir_mps175 >= a.vdv_iir_mps175
    # (b) holds the force at zero before the onset (0.3 s: the periods starting before it).
    held = np.arange(b.force_n.size) / RATE < 0.3 - 1e-12
    assert np.all(b.force_n[held] == 0.0) and not np.any(b.free[held]) and np.all(b.free[~held])
    assert np.all(a.free)


@pytest.mark.parametrize("effects", [(), REALISTIC])
def test_zero_force_is_the_passive_seat(effects):
    rig, model, nonlinear = _setup(effects)
    w = _pulse(2.0)
    sweep = active_sweep(model, nonlinear, w, FS, RATE, LIMIT_N, SUBSTEPS)
    cost, seat, _ = sweep(np.zeros(sweep.size1_in(0)))
    passive = run_truth(model, rig, nonlinear, None, w, FS, SUBSTEPS)
    assert np.max(np.abs(np.asarray(seat).ravel() - passive.seat_acc)) <= 1e-9 * np.max(np.abs(passive.seat_acc))
    vdv_passive = evaluate_acceleration(passive.seat_acc, FS, "Wk", method="iir").vdv_mps175
    assert (float(cost) * w.size / FS) ** 0.25 == pytest.approx(vdv_passive, rel=1e-6)


def test_free_periods_and_refusals():
    assert free_periods(1000, FS, RATE).all()
    free = free_periods(1000, FS, RATE, [0.5, 1.2])     # free from the first onset on
    assert free.size == 250 and free.sum() == 250 - 63 and not free[62] and free[63]   # 0.5 s = period 62.5
    _, model, _ = _setup(())
    w = _pulse(0.5)
    with pytest.raises(InputError, match="effect 'cushion-hardening' is not modelled"):
        active_sweep(model, [parse_effect("cushion-hardening")], w, FS, RATE, LIMIT_N)
    with pytest.raises(InputError, match="force rate 300 Hz does not divide the sample rate 500 Hz"):
        active_sweep(model, [], w, FS, 300.0, LIMIT_N)
    with pytest.raises(InputError, match="force limit must be positive"):
        active_sweep(model, [], w, FS, RATE, float("inf"))
    with pytest.raises(InputError, match="shock onsets must be a non-empty list"):
        free_periods(100, FS, RATE, [])
    with pytest.raises(InputError, match="stroke limit must be positive"):
        active_bound(model, [], w, FS, RATE, LIMIT_N, 0.0)


@pytest.fixture(scope="module")
def certified():
    # The ideal truth (linear: the problem is convex), the 15 m/s^2, 50 ms pulse at 0.3 s, a 30 mm limit
    # passive runs through: the from-onset bound and its certificate.
    rig, model, nonlinear = _setup(())
    w = _pulse(1.0)
    b = active_bound(model, nonlinear, w, FS, RATE, LIMIT_N, 0.03, onsets_s=[0.3], max_iter=300, rounds=8)
    return rig, model, nonlinear, w, b


def test_the_certificate_is_below_the_optimum_and_near_it(certified):
    # Weak duality: the certificate is at most the least cost over the box with the stroke within 30 mm, and
    # the optimiser's point (kept within 0.999 x 30 mm) is one such sequence, so cert <= its VDV exactly
    # (rounding aside).  At 300 iterations x 8 rounds the gap measured 2.2 % (0.897 against 0.917 m/s^1.75;
    # 0.4-1.4 % at a 50 mm limit): 5 % is the convergence the bound's settings reach here.
    *_, b = certified
    assert b.certified_vdv_iir_mps175 is not None
    assert b.certified_vdv_iir_mps175 <= b.vdv_iir_mps175 * (1 + 1e-9)
    assert b.certified_vdv_iir_mps175 >= 0.95 * b.vdv_iir_mps175


@settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 2 ** 31 - 1), size=st.floats(0.01, 0.3))
def test_no_force_within_the_limits_is_below_the_certificate(certified, seed, size):
    # Any force sequence held at zero before the onset, within the force limit, whose stroke stays within
    # 30 mm on run_truth has a seat VDV (workbench.iso, causal Wk) at or above the certificate: the optimum
    # perturbed at random (shrunk toward passive until its stroke is within the limit) is one.
    rig, model, nonlinear, w, b = certified
    rng = np.random.default_rng(seed)
    force = np.clip(b.force_n + size * LIMIT_N * rng.standard_normal(b.force_n.size), -LIMIT_N, LIMIT_N) * b.free
    for _ in range(40):
        run = _replay(rig, model, nonlinear, force, w)
        if np.max(np.abs(run.stroke)) <= 0.03:
            break
        force = 0.5 * (force + b.force_n)    # toward the optimum, which is within the limit
    else:
        pytest.skip("no perturbation within the stroke limit")
    vdv = evaluate_acceleration(run.seat_acc, FS, "Wk", method="iir").vdv_mps175
    assert vdv >= b.certified_vdv_iir_mps175 * (1 - 1e-9)


def test_no_certificate_on_a_nonlinear_truth(bounds):
    # Friction makes the problem nonconvex: a tangent plane is no lower bound there.
    *_, a, b = bounds
    assert a.certified_vdv_iir_mps175 is None and b.certified_vdv_iir_mps175 is None
