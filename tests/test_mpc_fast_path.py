"""The force MPCs' compiled step (controllers/mpc_kernel.py) computes what the Python step computes.

The reference is the same controller with ``fast_path = False`` (every sample through
:meth:`controllers.mpc.MpcController.step`), and numbers recorded from the Python step (first recorded
before the compiled one existed, commit eee2a24e957189bbd9258e8e28a0435a65fa7e87, main; re-recorded on the
one stepper's Lawson-RK4 truth, whose friction and end-stop moved them by up to 2.8 %).  The compiled dot
products sum in another order than BLAS's, so channels agree to rounding: 1e-9 of each channel's peak
(the runs show ~3e-14); the counters (guessed active sets, solver calls, fallbacks, guard steps) agree
exactly.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controllers import mpc_kernel
from controllers.mpc_casadi import design_mpc_casadi
from controllers.mpc_osqp import design_mpc_osqp
from workbench.iso.excitation import bump_excitation, iso7096_excitation
from workbench.rig.effects import parse_effect
from workbench.rig.truth import Sensors, run_truth, truth_model
from workbench.seat.design_context import DesignContext
from workbench.simulation import SimulationSettings, simulate
from truth_reference import CHANNELS, REALISTIC  # noqa: E402
from truth_reference import default_rig

RATE_HZ = 500.0
RTOL = 1e-9
#: The guard the numbers below were recorded with: before issue 23's ninth pass (onset / full 1 / 4 m/s^2, no
#: floor credit, engaged at once, no shock fade), with no stroke stiffening (controllers.stiffening) and the brake's
#: 1 mm distance floor (2 mm since issue 23's fifteenth shock pass), and no lead on the floor's path nor price on the
#: high-passed force (the MPCs' 3 ms ``floor_lead_s`` and ``force_hf_weight = 5`` since the twenty-third), and no
#: friction compensation (40 N since the twenty-sixth).
_RECORDED_GUARD = {"endstop_onset_mps2": 1.0, "endstop_full_mps2": 4.0, "endstop_floor_credit": 0.0,
                   "endstop_engage_fraction": 0.0, "shock_fade": 0.0, "stiffening_stroke_lf_weight": 0.0,
                   "endstop_min_distance_m": 0.001, "floor_lead_s": 0.0, "force_hf_weight": 0.0,
                   "friction_compensation_n": 0.0}
#: The MPC the numbers below were recorded with: the defaults before issue 23's sixth pass (25 steps at 500 Hz,
#: the model's stroke forecast) and that guard; "osqp-default" is today's default (42 steps, floor-stops-plan,
#: the guard's floor credit), held to the Python step.  Their QP's stroke margin is 0.95, the default before
#: the eleventh pass (1 behind the guard since: controllers.mpc.default_stroke_margin).
_RECORDED_DESIGN = {"horizon": 25, "stroke_forecast": "model", "stroke_margin": 0.95, **_RECORDED_GUARD}
#: (factory, options, controller rate): at 250 Hz the truth (500 Hz) holds the force over two samples.
CASES = {"osqp": (design_mpc_osqp, _RECORDED_DESIGN, RATE_HZ),
         "osqp-n40-slew": (design_mpc_osqp, {"horizon": 40, "slew_limit_n_per_s": 1e5, "stroke_forecast": "model",
                                             "stroke_margin": 0.95, **_RECORDED_GUARD}, RATE_HZ),
         "casadi": (design_mpc_casadi, _RECORDED_DESIGN, RATE_HZ),
         "osqp-250hz-held": (design_mpc_osqp, _RECORDED_DESIGN, 250.0),
         "osqp-default": (design_mpc_osqp, {}, RATE_HZ),
         # the guard's gradual engagement (off for the MPCs by default, on for the LQG) in the kernel too
         "osqp-engaged": (design_mpc_osqp, {"endstop_engage_fraction": 0.05}, RATE_HZ)}
#: From the Python step (``fast_path = False``) on the one stepper's Lawson-RK4 scheme (merge of main into
#: one-stepper; at eee2a24 the truth held friction and the end-stop over each sub-step, and these numbers were
#: up to 2.8 % of the force different, e.g. osqp force at sample 1000: 15.0897 -> 14.6732 N; the scheme's
#: move, shown closer to benchmarks/independent_rig.py in docs/simulation.md "One stepper"): force (N) and
#: stroke (m) at samples
#: 0, 1000, 2000, 2100, 2200, 2500, 3000, 4999 of the 10 s EM1 + 10 cm bump run of :func:`_truth_run`,
#: then sum(force), sum(stroke), max|force|, max|stroke|; and (active-set steps, solver steps, guard steps).
RECORDED = {
    "osqp": ([0.0, 14.673217934780622, 35.74889405964915, -61.38556212016077, 127.40838762848924,
              -34.82667666791754, 55.3501323709105, -185.86906915047118],
             [0.0, -0.017958088102347395, -0.0011813431753943562, -0.012620801449816752, 0.00615573643354934,
              0.004319374707288283, -0.015673191172392593, -0.015057173066900204],
             [-47742.14714456925, -6.905449317200919, 347.40667925008387, 0.04724572051745351], (41, 0, 355)),
    "osqp-n40-slew": ([0.0, 13.973463162862126, 35.73028462093324, 64.58281606671518, 232.29709357377874,
                       -41.88699434302242, 65.34349919132194, -185.85811737198105],
                      [0.0, -0.01809221106051264, -0.0011846517789869653, 0.0007617905049170993,
                       0.02729005785869219, 0.0035533233451666164, -0.013613848137652795, -0.015055555914057106],
                      [-17113.791673363925, -1.9194201894815492, 376.0276506155112, 0.04710053146130421],
                      (127, 2, 319)),
    "osqp-250hz-held": ([0.0, 3.1789657096765804, 26.61865333918604, -65.18053416322589, 126.14253050364566,
                         -38.93728118420059, 42.28846979817072, -182.73873987865707],
                        [0.0, -0.017957084740635683, -0.002080750997269379, -0.0027315948283307082,
                         0.005212297652904111, 0.003461582998894776, -0.015503270503712767, -0.014468004848720885],
                        [-48233.96068690026, -7.5770324039662595, 512.6958300190288, 0.04721986598227895],
                        (48, 0, 141)),
}
SAMPLES = [0, 1000, 2000, 2100, 2200, 2500, 3000, 4999]


@pytest.fixture(scope="module")
def rig():
    return default_rig(RATE_HZ)


_BUILT = {}


def _controller(case, fast, copy=0):
    """The case's controller (built once per ``copy``: run_truth resets it), with ``fast_path = fast``."""
    if (case, copy) not in _BUILT:
        factory, opts, rate = CASES[case]
        _BUILT[case, copy] = factory(DesignContext(controller_rate_hz=rate, force_limit_n=1000.0), **opts)
    ctl = _BUILT[case, copy]
    ctl.fast_path = fast
    return ctl


def _solver_steps(ctl):
    return getattr(ctl, "osqp_count", getattr(ctl, "qp_count", None))


def _truth_run(rig, ctl):
    """10 s of EM1 with a 10 cm bump at 4 s on the realistic truth, noisy and biased sensors."""
    w = (iso7096_excitation("EM1", 10.0, RATE_HZ, seed=1).acc_mps2
         + bump_excitation(0.10, duration_s=10.0, fs_hz=RATE_HZ, start_s=4.0).acc_mps2)
    off = Sensors(acc_noise_mps2=0.02, acc_bias_mps2=0.02, stroke_noise_m=1e-4).offsets(
        w.size, np.random.default_rng([1, 2631]))
    effs = [parse_effect(e) for e in REALISTIC]
    model = truth_model(rig, effs, float(np.sqrt(np.mean(w ** 2))))
    return run_truth(model, rig, [e for e in effs if e.is_nonlinear], ctl, w, RATE_HZ, 4, off, 1000.0)


def _assert_close(a, b):
    scale = max(float(np.max(np.abs(b))), 1e-300)
    assert np.max(np.abs(a - b)) <= RTOL * scale


@pytest.mark.parametrize("case", list(CASES))
def test_truth_run_equals_the_python_step(rig, case):
    """EM1 + bump on the realistic truth (the constraints active on tens of samples around the bump, the
    solver on two with N = 40 and a 100 kN/s slew limit; at 250 Hz the force held over two truth samples):
    the compiled blocks and the Python step give the same channels to 1e-9 of their peaks and the same counts."""
    fast, slow = _controller(case, True), _controller(case, False, copy=1)
    new, ref = _truth_run(rig, fast), _truth_run(rig, slow)
    assert new.samples == ref.samples == 5000 and new.divergence is None and ref.divergence is None
    for name in CHANNELS:
        _assert_close(getattr(new, name), getattr(ref, name))
    for m in ref.measured:
        _assert_close(new.measured[m], ref.measured[m])
    assert fast.active_set_count == slow.active_set_count > 0
    assert _solver_steps(fast) == _solver_steps(slow)
    assert fast.fallback_count == slow.fallback_count == 0
    assert fast.guard.active_steps == slow.guard.active_steps > 0
    # the fast controller's state after the run is the Python step's
    np.testing.assert_allclose(fast._x_pred, slow._x_pred, rtol=0, atol=RTOL * np.abs(slow._x_pred).max())
    assert fast._u_prev == pytest.approx(slow._u_prev, rel=RTOL)
    assert fast.guard.velocity_mps == pytest.approx(slow.guard.velocity_mps, rel=RTOL, abs=1e-15)


@pytest.mark.parametrize("case", list(RECORDED))
@pytest.mark.parametrize("fast", [True, False])
def test_truth_run_equals_the_recorded_python_step(rig, case, fast):
    """Both paths against the Python step's recorded numbers (:data:`RECORDED`): 1e-9 of the peak."""
    force, stroke, sums, counts = RECORDED[case]
    ctl = _controller(case, fast)
    r = _truth_run(rig, ctl)
    f_peak, s_peak = sums[2], sums[3]
    np.testing.assert_allclose(r.force[SAMPLES], force, rtol=0, atol=RTOL * f_peak)
    np.testing.assert_allclose(r.stroke[SAMPLES], stroke, rtol=0, atol=RTOL * s_peak)
    assert float(np.max(np.abs(r.force))) == pytest.approx(f_peak, rel=RTOL)
    assert float(np.max(np.abs(r.stroke))) == pytest.approx(s_peak, rel=RTOL)
    # sums of 5000 samples: rounding of each sample adds up, 1e-9 of the peak per sample
    assert float(np.sum(r.force)) == pytest.approx(sums[0], abs=RTOL * f_peak * r.force.size)
    assert float(np.sum(r.stroke)) == pytest.approx(sums[1], abs=RTOL * s_peak * r.stroke.size)
    assert (ctl.active_set_count, _solver_steps(ctl), ctl.guard.active_steps) == counts


def test_simulator_per_step_equals_the_python_step():
    """The ideal plant's per-sample simulator steps the controller one call at a time: 3 s of EM1 x4 at
    100 Hz, N = 25 and a 20 kN/s slew limit (constraints active, OSQP on some steps): the same force to
    1e-9 of its peak, the same counts.  On the model's stroke forecast (the default before issue 23's sixth
    pass): with floor-stops-plan this run sends 70 of its ~200 constrained steps to OSQP (0 here), whose answers
    are exact only to its tolerance, and the two paths part by 0.15 N from the step where one path's guess
    is accepted and the other's goes to OSQP (measured); that is OSQP's tolerance, not the compiled step."""
    ctx = DesignContext(controller_rate_hz=100.0)
    ex = iso7096_excitation("EM1", duration_s=3.0, fs_hz=100.0, seed=4)
    runs, ctls = [], []
    for fast in (True, False):
        ctl = design_mpc_osqp(ctx, endstop_guard=False, stroke_weight=0.3, horizon=25, slew_limit_n_per_s=2e4,
                              stroke_forecast="model")
        ctl.fast_path = fast
        runs.append(simulate(ctx.plant(), ctl, ex.time_s, 4.0 * ex.acc_mps2, SimulationSettings(controller_rate_hz=100.0)))
        ctls.append(ctl)
    _assert_close(runs[0].channel("force"), runs[1].channel("force"))
    _assert_close(runs[0].channel("stroke"), runs[1].channel("stroke"))
    fast, slow = ctls
    assert fast.active_set_count == slow.active_set_count > 0
    assert fast.osqp_count == slow.osqp_count and fast.fallback_count == slow.fallback_count
    # every step was timed once, compiled or not
    assert len(fast.solve_times_s) == len(slow.solve_times_s) == ex.time_s.size


_PAIR = []


def _module_pair():
    if not _PAIR:
        ctx = DesignContext(controller_rate_hz=RATE_HZ, force_limit_n=1000.0)
        for fast in (True, False):
            ctl = design_mpc_osqp(ctx, slew_limit_n_per_s=2e5)
            ctl.fast_path = fast
            _PAIR.append(ctl)
    return _PAIR


@pytest.fixture(scope="module")
def pair():
    return _module_pair()


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2 ** 31 - 1), scale=st.floats(1e-3, 3.0), u_prev=st.floats(-1000.0, 1000.0),
       guard_seen=st.booleans())
def test_one_step_from_any_state_equals_the_python_step(seed, scale, u_prev, guard_seen):
    """From a random filter state, last force and guard state (a few strokes inside the travel, velocities
    to 1 m/s), one compiled step and one Python step give the same force, plan, prediction and guard state
    to 1e-12 relative (rounding of ~50-term sums), whether the shortcut answered or the Python step ran."""
    fast, slow = _module_pair()
    rng = np.random.default_rng(seed)
    n = fast._ad.shape[0]
    x = rng.normal(size=n) * scale * 1e-2
    meas = np.array([rng.normal() * scale, rng.normal() * scale, rng.uniform(-0.045, 0.045)])
    v, s_prev = rng.uniform(-1.0, 1.0), rng.uniform(-0.045, 0.045)
    for ctl in (fast, slow):
        ctl.reset()
        ctl._x_pred = x.copy()
        ctl._u_prev = u_prev
        if guard_seen:
            ctl.guard._v, ctl.guard._s_prev = v, s_prev
    counts = [(c.active_set_count, c.osqp_count, c.fallback_count) for c in (fast, slow)]
    u_fast, u_slow = fast.step(meas), slow.step(meas)
    assert u_fast == pytest.approx(u_slow, rel=1e-12, abs=1e-9)
    np.testing.assert_allclose(fast._x_pred, slow._x_pred, rtol=1e-12, atol=1e-12 * np.abs(slow._x_pred).max())
    np.testing.assert_allclose(fast._plan, slow._plan, rtol=1e-12, atol=1e-12 * np.abs(slow._plan).max())
    assert fast.guard.velocity_mps == pytest.approx(slow.guard.velocity_mps, rel=1e-12, abs=1e-15)
    assert fast.guard._s_prev == slow.guard._s_prev == meas[2]
    assert fast.guard.active_steps == slow.guard.active_steps
    after = [(c.active_set_count, c.osqp_count, c.fallback_count) for c in (fast, slow)]
    assert after[0] == after[1] and counts[0] == counts[1]


def test_a_step_the_shortcut_cannot_answer_writes_nothing(pair):
    """A state whose unconstrained plan leaves the force bound: shortcut_step returns 0 and leaves the
    prediction and the plan as they were (the Python step then runs from the same state)."""
    fast, _ = pair
    fast.reset()
    table, layout, plan, scratch = fast._compiled()
    k = fast.design.gain[0]
    x = k / (k @ k) * -3000.0           # an LQR first move of 3 kN, three times the force bound
    x_pred, plan[:] = x.copy(), 7.0
    answered, u, gv, changed, gc, ge2 = mpc_kernel.shortcut_step(np.zeros(3), x_pred, plan, scratch, table, layout,
                                                                 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert answered == 0 and changed == 0 and gc == 0.0 and ge2 == 0.0
    np.testing.assert_array_equal(x_pred, x)
    np.testing.assert_array_equal(plan, 7.0)
    # a small state is answered, with the LQR's first move to rounding (the slew and force clips inactive)
    fast.reset()
    x_small = x * 1e-3
    x_pred = x_small.copy()
    answered, u, _, _, _, _ = mpc_kernel.shortcut_step(np.zeros(3), x_pred, plan, scratch, table, layout, 0.0, 0.0,
                                                       0.0, 0.0, 0.0, 0.0)
    x0 = x_small - fast._l @ (fast._cm @ x_small)        # the measurement update from y = 0, u_-1 = 0
    assert answered == 1 and u == pytest.approx(float(-(k @ x0)), rel=1e-9)


def test_fast_path_off_or_a_replaced_solver_take_the_python_step(pair):
    """``fast_path = False``, or an instance ``_solve`` (the tests' recording and failing solvers), leave the
    compiled step out: truth_block runs no sample and step() goes through ``_solve``."""
    fast, slow = pair
    assert slow.truth_block(3, 1, *([None] * 15)) == (3, 0)
    calls = []
    solve = fast._solve
    fast._solve = lambda x0, up: calls.append(1) or solve(x0, up)
    try:
        fast.reset()
        fast.step(np.zeros(3))
        assert calls == [1] and fast.truth_block(0, 1, *([None] * 15)) == (0, 0)
    finally:
        del fast._solve
