"""The clairvoyant semi-active seat (workbench.rig.clairvoyant) against the truth simulator it mirrors.

Three independent checks: the CasADi recurrence reproduces ``run_truth`` sample by sample; its
reverse-mode gradient agrees with central differences of the same cost; and the optimum it returns
is in the damper's range and no worse, replayed through ``run_truth``, than the starts it was given.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from workbench.errors import InputError
from workbench.iso.evaluation import evaluate_acceleration
from workbench.iso.excitation import iso7096_excitation
from workbench.iso.weighting import design_weighting_filter
from workbench.rig.clairvoyant import ReplayDamper, clairvoyant_commands, truth_sweep
from workbench.rig.description import build_rig
from workbench.rig.effects import parse_effect
from workbench.rig.truth import run_truth, truth_model
from workbench.seat.semi_active import SemiActiveDamper

FS = 500.0
RATE = 125.0
SUBSTEPS = 4


def _setup(model="viscous", yield_force_n=0.0, effects=("suspension-friction:force_n=40", "end-stop:travel_m=0.01")):
    damper = SemiActiveDamper(150.0, 3000.0, 0.015, model, yield_force_n)
    rig = build_rig(name="t", axis="vertical", human="default", human_source="default",
                    seat_values={"ms": 20.0, "ks": 4275.0, "cs": 432.2, "stroke_limit_m": 0.05},
                    cushion_values=None, actuator_model="ideal", actuator_values={},
                    controller_rate_hz=FS, source="test", where="test", semi_active=damper)
    eff = [parse_effect(t) for t in effects]
    return damper, rig, truth_model(rig, eff, 1.0), [e for e in eff if e.is_nonlinear]


def _floor(seconds, scale=1.0, seed=3):
    return scale * np.asarray(iso7096_excitation("EM1", duration_s=seconds, fs_hz=FS, seed=seed).acc_mps2)


# The recurrence writes each effect's and the damper's law again in CasADi (numpy ufuncs on CasADi
# symbols are deprecated by CasADi): every law it writes is checked against run_truth here.
@pytest.mark.parametrize("law, effects", [
    (("viscous", 0.0), ("suspension-friction:force_n=40", "end-stop:travel_m=0.01")),
    (("bingham", 60.0), ("suspension-friction:force_n=40", "end-stop:travel_m=0.01")),
    (("viscous", 0.0), ("suspension-friction:law=arctan,force_n=40", "end-stop:travel_m=0.01,exponent=2")),
    (("viscous", 0.0), ("suspension-friction:law=sat,force_n=40", "end-stop:travel_m=0.01,exponent=1.5")),
])
def test_the_recurrence_is_the_truth_simulator(law, effects):
    # Random commands over 1 s of EM1 scaled so the 10 mm stops are struck: the head acceleration
    # of the CasADi sweep and of run_truth, the same arithmetic in another order, agree to 1e-9.
    damper, rig, model, nonlinear = _setup(*law, effects=effects)
    w = _floor(1.0, 3.0)
    rng = np.random.default_rng(7)
    periods = -(-w.size // int(FS / RATE))
    z = rng.uniform(0.0, 1.0, periods)
    sweep = truth_sweep(model, nonlinear, damper, w, FS, RATE, SUBSTEPS)
    _, head = sweep(z)
    run = run_truth(model, rig, nonlinear, ReplayDamper(150.0 + 2850.0 * z, 1.0 / RATE), w, FS, SUBSTEPS,
                    semi_active=damper)
    assert np.max(np.abs(run.stroke)) > 0.01       # the stops were struck
    head = np.asarray(head).ravel()
    assert np.max(np.abs(head - run.head_acc)) <= 1e-9 * np.max(np.abs(run.head_acc))


@settings(max_examples=5, deadline=None)
@given(seed=st.integers(0, 2 ** 31 - 1))
def test_the_gradient_is_the_central_difference(seed):
    # d cost / d z_i from one reverse sweep against (cost(z + h e_i) - cost(z - h e_i)) / 2h, h = 1e-6:
    # the difference's truncation error is O(h^2) of a smooth (tanh) cost, well under 1e-4 relative.
    damper, _, model, nonlinear = _setup(effects=("suspension-friction:force_n=40",))
    w = _floor(0.4, 1.0, seed % 1000)
    sweep = truth_sweep(model, nonlinear, damper, w, FS, RATE, SUBSTEPS)
    zs = ca.MX.sym("z", sweep.size1_in(0))
    cost = sweep(zs)[0]
    fg = ca.Function("fg", [zs], [cost, ca.gradient(cost, zs)])
    rng = np.random.default_rng(seed)
    z = rng.uniform(0.1, 0.9, sweep.size1_in(0))
    grad = np.asarray(fg(z)[1]).ravel()
    for i in rng.choice(z.size, 3, replace=False):
        e = np.zeros(z.size)
        e[i] = 1e-6
        fd = (float(fg(z + e)[0]) - float(fg(z - e)[0])) / 2e-6
        assert fd == pytest.approx(grad[i], rel=1e-4, abs=1e-9 * np.max(np.abs(grad)))


def test_the_optimum_is_in_range_and_better_than_its_starts_on_the_truth_simulator():
    damper, rig, model, nonlinear = _setup(effects=("suspension-friction:force_n=40",))
    # 1 s of EM1 (the shortest record the study's evaluation takes): the optimiser's cost and its replay agree
    # to 1.6e-13 and the optimum's aw is 0.677 against the passive coefficient's 0.796 (measured; on 2 s records
    # 1.4e-13, 0.665 against 0.814), at half the optimiser's cost.
    w = _floor(1.0)
    starts = [("passive", [432.2]), ("soft", [150.0])]
    found = clairvoyant_commands(model, nonlinear, damper, w, FS, RATE, starts, SUBSTEPS, max_iter=40)
    c = found.commands_ns_per_m
    assert c.size == -(-w.size // 4) and np.all((c >= 150.0) & (c <= 3000.0))
    assert all(end <= start for _, start, end, _, _ in found.starts)      # L-BFGS-B never ends uphill
    assert found.weighted_head_rms_mps2 == min(end for _, _, end, _, _ in found.starts)

    def replay(commands):
        return run_truth(model, rig, nonlinear, ReplayDamper(commands, 1.0 / RATE), w, FS, SUBSTEPS,
                         semi_active=damper).head_acc
    head = replay(c)
    # The optimiser's cost is the truth simulator's head through the causal Wk filter (sosfilt,
    # zero initial state): the same number to rounding.
    weighted = design_weighting_filter("Wk", FS).apply(head)
    assert np.sqrt(np.mean(weighted ** 2)) == pytest.approx(found.weighted_head_rms_mps2, rel=1e-9)
    # and the study's own head aw (FFT weighting) is lower than at the passive seat's coefficient.
    aw = evaluate_acceleration(head, FS, "Wk").aw_mps2
    assert aw < evaluate_acceleration(replay(np.full(c.size, 432.2)), FS, "Wk").aw_mps2


def test_what_it_does_not_model_is_refused():
    damper, _, model, _ = _setup()
    w = _floor(0.2)
    with pytest.raises(InputError, match="effect 'cushion-hardening' is not modelled"):
        truth_sweep(model, [parse_effect("cushion-hardening")], damper, w, FS, RATE)
    with pytest.raises(InputError, match="command rate 300 Hz does not divide the sample rate 500 Hz"):
        truth_sweep(model, [], damper, w, FS, 300.0)
    with pytest.raises(InputError, match="no start given"):
        clairvoyant_commands(model, [], damper, w, FS, RATE, [])
