"""The compiled truth stepper (workbench.physics.stepper) against the same scheme in NumPy, and the laws it runs.

The reference is ``tests/truth_reference.py``: ``run_truth``'s NumPy loop (the effects duck-typed, the
controller stepped in Python), the one scheme (Lawson-RK4 sub-steps on the exact linear part) written with
NumPy products; a linear truth's reference is still the pre-stepper loop ``benchmarks/reference_truth_loop.py``
(the linear part did not change).  A linear controller (or none) runs in the compiled loop, so every channel
of a run there must equal the reference's.  The two do the same arithmetic in another order (a
hand-written dot product against BLAS), so they agree to rounding: the tolerance, 1e-9 of each channel's
peak, is some thousand times the ~1e-12 the runs below show, and far below any figure a study prints.
How close the scheme is to an independent solve is ``test_the_scheme_is_fourth_order_against_the_independent_rig``.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from workbench.errors import InputError
from workbench.iso.excitation import iso7096_excitation
from workbench.physics import laws
from workbench.physics.stepper import cushion_force_sum, frame_force_sum
from workbench.rig.description import build_rig
from workbench.rig.effects import Effect, parse_effect
from workbench.rig.truth import Sensors, run_truth, truth_model
from workbench.seat.design_context import DesignContext
from workbench.simulation.multirate import HeldController

from controllers.linear import LinearController
from controllers.lqg import design_lqg
from controllers.skyhook import Skyhook

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from reference_truth_loop import _cushion_force_today, _frame_force_today  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from truth_reference import CHANNELS, REALISTIC  # noqa: E402
from truth_reference import default_rig, stepped_in_python  # noqa: E402
from truth_reference import python_run_truth as reference_run_truth  # noqa: E402

RATE_HZ = 500.0
FORCE_LIMIT_N = 1000.0
SUBSTEPS = 4
RTOL = 1e-9
ERR_4_BOUND = 6e-5  # twice the 3.1e-5 measured on the 1 s run (test_the_scheme_is_fourth_order...)


@pytest.fixture(scope="module")
def rig():
    return default_rig(RATE_HZ)


@pytest.fixture(scope="module")
def floor():
    return iso7096_excitation("EM1", 3.0, RATE_HZ, seed=1).acc_mps2


@pytest.fixture(scope="module")
def lqg():
    return design_lqg(DesignContext(controller_rate_hz=RATE_HZ, force_limit_n=FORCE_LIMIT_N))


@pytest.fixture(scope="module")
def lqg_250():
    """The LQG designed for 250 Hz: on a 500 Hz truth it is stepped every other sample, its force held."""
    return design_lqg(DesignContext(controller_rate_hz=250.0, force_limit_n=FORCE_LIMIT_N))


def _sensors(n, seed=1):
    return Sensors(acc_noise_mps2=0.02, acc_bias_mps2=0.02, stroke_noise_m=1e-4,
                   stroke_bias_m=2e-4).offsets(n, np.random.default_rng(seed))


def _both(rig, effect_texts, controller, w, offsets=None, force_limit_n=FORCE_LIMIT_N, substeps=SUBSTEPS):
    effs = [parse_effect(e) for e in effect_texts]
    model = truth_model(rig, effs, float(np.sqrt(np.mean(w ** 2))))
    nl = [e for e in effs if e.is_nonlinear]
    new = run_truth(model, rig, nl, controller, w, RATE_HZ, substeps, offsets, force_limit_n)
    ref = reference_run_truth(model, rig, nl, controller, w, RATE_HZ, substeps, offsets, force_limit_n)
    return new, ref


def _assert_same(new, ref):
    assert new.samples == ref.samples
    assert (new.divergence is None) == (ref.divergence is None)
    if ref.divergence is not None:
        assert new.divergence.sample == ref.divergence.sample
        assert new.divergence.quantity == ref.divergence.quantity
    pairs = [(name, getattr(new, name), getattr(ref, name)) for name in CHANNELS]
    pairs += [(f"measured {m}", new.measured[m], ref.measured[m]) for m in ref.measured]
    for name, a, b in pairs:
        scale = max(float(np.max(np.abs(b))) if b.size else 0.0, 1e-300)
        assert np.max(np.abs(a - b), initial=0.0) <= RTOL * scale, name


@pytest.mark.parametrize("family", ["passive", "skyhook", "lqg", "lqg-250"])
def test_realistic_truth_equals_reference(rig, floor, lqg, lqg_250, family):
    """The realistic truth (friction, 20 Hz lag + 5 ms delay, stops, biased noisy sensors), 3 s of EM1."""
    ctrl = {"passive": None, "skyhook": Skyhook(2500.0, 1.0, 1.0 / RATE_HZ), "lqg": lqg, "lqg-250": lqg_250}[family]
    new, ref = _both(rig, REALISTIC, ctrl, floor, _sensors(floor.size))
    _assert_same(new, ref)
    assert ref.divergence is None and np.max(np.abs(ref.force_cmd)) > (0.0 if ctrl is None else 10.0) - 1e-12


def test_held_lqg_is_the_runner_hold(rig, floor, lqg_250):
    """A HeldController the runner built runs compiled too, and holds every other command."""
    held = HeldController(lqg_250, 2, 1.0 / RATE_HZ)
    new, ref = _both(rig, REALISTIC, held, floor, _sensors(floor.size))
    _assert_same(new, ref)
    np.testing.assert_array_equal(new.force_cmd[1::2], new.force_cmd[0::2][:new.force_cmd[1::2].size])


def test_ideal_truth_equals_reference(rig, floor, lqg):
    """No effects, exact sensors, no force limit: one sub-step, as the loop did."""
    new, ref = _both(rig, (), lqg, floor, None, math.inf)
    _assert_same(new, ref)


@pytest.mark.parametrize("effects", [
    ("suspension-friction:force_n=60,law=tanh",),
    ("suspension-friction:force_n=60,smoothing_mps=0.01,law=arctan",),
    ("suspension-friction:force_n=60,smoothing_mps=0.002,law=sat",),
    ("end-stop:travel_m=0.004,exponent=1",),
    ("end-stop:travel_m=0.004,exponent=0.5",),
    ("end-stop:travel_m=0.004,stiffness_n_per_m=20000,exponent=3",),
    ("actuator-lag:bandwidth_hz=8,delay_s=0.0", "end-stop:travel_m=0.004"),
    ("actuator-lag:bandwidth_hz=8,delay_s=0.03", "suspension-friction"),
    ("actuator-lag:law=delay-only,delay_s=0.01", "suspension-friction:law=sat"),
    ("cushion-hardening", "end-stop:travel_m=0.004"),
    ("cushion-hardening:law=compression,exponent=2", "suspension-friction:law=arctan"),
    ("occupant-mass", "occupant-softening", "backrest-contact", "end-stop:travel_m=0.004"),
])
def test_each_law_equals_reference(rig, floor, lqg, effects):
    """Every friction law, end-stop exponents below, at and above 1, with and without delay, the cushion
    laws and the linear effects; the stops at 4 mm so the stroke is in them (checked)."""
    new, ref = _both(rig, effects, lqg, floor, _sensors(floor.size, 2))
    _assert_same(new, ref)
    if any(e.startswith("end-stop") for e in effects):
        assert np.sum(np.abs(ref.stroke) > 0.004) > 10


def test_random_gains_and_saturation_equal_reference(rig, floor):
    """A static law with random gains on every measurable signal, driven to the force limit by a floor
    five times EM1: its commands (random, often clipped at 300 N) and the truth both match."""
    rng = np.random.default_rng(7)
    names = ("floor_acc", "seat_acc", "head_acc", "stroke", "stroke_vel")
    gain = rng.normal(size=(1, 5)) * np.array([20.0, 20.0, 20.0, 5e3, 300.0])
    ctrl = LinearController(np.zeros((0, 0)), np.zeros((0, 5)), np.zeros((1, 0)), gain, names, 1.0 / RATE_HZ)
    w = 5.0 * floor
    new, ref = _both(rig, REALISTIC, ctrl, w, _sensors(w.size, 3), force_limit_n=300.0)
    _assert_same(new, ref)
    assert np.mean(np.abs(ref.force_cmd) > 300.0) > 0.01  # the actuator saturates


def test_compiled_truth_equals_replay_of_its_commands(rig, floor, lqg):
    """The plant side alone: the Python loop replaying the compiled run's commands gives its outputs."""
    effs = [parse_effect(e) for e in REALISTIC]
    model = truth_model(rig, effs, float(np.sqrt(np.mean(floor ** 2))))
    nl = [e for e in effs if e.is_nonlinear]
    new = run_truth(model, rig, nl, lqg, floor, RATE_HZ, SUBSTEPS, _sensors(floor.size), FORCE_LIMIT_N)

    class Replay:
        measurement_names = ()
        sample_time_s = 1.0 / RATE_HZ

        def reset(self):
            self.k = 0

        def step(self, m):
            self.k += 1
            return float(new.force_cmd[self.k - 1])

    rep = run_truth(model, rig, nl, Replay(), floor, RATE_HZ, SUBSTEPS, None, FORCE_LIMIT_N)
    for name in ("seat_acc", "head_acc", "stroke", "force"):
        a, b = getattr(new, name), getattr(rep, name)
        assert np.max(np.abs(a - b)) <= RTOL * np.max(np.abs(b)), name


def test_divergence_stops_at_the_same_sample(rig, floor):
    """Positive stroke feedback runs away: both loops stop at the same sample on the same quantity."""
    ctrl = LinearController(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[4e5]], ("stroke",),
                            1.0 / RATE_HZ)
    new, ref = _both(rig, REALISTIC, ctrl, floor, None, math.inf)
    assert ref.divergence is not None and 0 < ref.samples < floor.size
    _assert_same(new, ref)
    assert new.divergence.value == pytest.approx(ref.divergence.value, rel=RTOL)
    driven, _ = _both(rig, REALISTIC, stepped_in_python(ctrl), floor, None, math.inf)  # stepped from Python
    _assert_same(driven, ref)


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
def test_non_finite_command_is_refused_as_before(rig, floor):
    """A law whose state overflows commands inf at sample 1: the same error as the Python loop's."""
    ctrl = LinearController([[1e200]], [[0.0]], [[1e-300]], [[0.0]], ("stroke",), 1.0 / RATE_HZ,
                            initial_state=[1e200])
    with pytest.raises(InputError, match=r"truth simulator: controller returned inf at sample 1$"):
        _both(rig, (), ctrl, floor, None, math.inf)
    effs = []
    model = truth_model(rig, effs, 1.0)
    with pytest.raises(InputError, match=r"truth simulator: controller returned inf at sample 1$"):
        run_truth(model, rig, effs, stepped_in_python(ctrl), floor, RATE_HZ, 1)


def test_python_driven_loop_for_a_non_linear_controller(rig, floor, lqg, lqg_250):
    """A controller without linear_law() (here the LQG with its law hidden, and held at 250 Hz) is stepped
    from Python, the rest of each sample compiled: it equals the reference and the compiled run of the law."""
    effs = [parse_effect(e) for e in REALISTIC]
    model = truth_model(rig, effs, float(np.sqrt(np.mean(floor ** 2))))
    nl = [e for e in effs if e.is_nonlinear]
    off = _sensors(floor.size)
    hidden = run_truth(model, rig, nl, stepped_in_python(lqg), floor, RATE_HZ, SUBSTEPS, off, FORCE_LIMIT_N)
    ref = reference_run_truth(model, rig, nl, lqg, floor, RATE_HZ, SUBSTEPS, off, FORCE_LIMIT_N)
    compiled = run_truth(model, rig, nl, lqg, floor, RATE_HZ, SUBSTEPS, off, FORCE_LIMIT_N)
    _assert_same(hidden, ref)
    _assert_same(compiled, ref)
    held = HeldController(stepped_in_python(lqg_250), 2, 1.0 / RATE_HZ)
    _assert_same(run_truth(model, rig, nl, held, floor, RATE_HZ, SUBSTEPS, off, FORCE_LIMIT_N),
                 reference_run_truth(model, rig, nl, HeldController(lqg_250, 2, 1.0 / RATE_HZ), floor, RATE_HZ,
                                     SUBSTEPS, off, FORCE_LIMIT_N))


@settings(max_examples=12)
@given(friction_n=st.floats(0.0, 150.0), smoothing_factor=st.floats(1.0, 50.0),
       friction_law=st.sampled_from(laws.FRICTION_LAWS),
       travel=st.floats(0.001, 0.03), stiffness=st.floats(1e3, 2e5), exponent=st.floats(0.3, 4.0),
       delay_s=st.sampled_from([0.0, 0.002, 0.011]), bandwidth=st.floats(3.0, 60.0),
       cushion=st.sampled_from(["", "symmetric", "compression"]))
def test_any_effect_parameters_equal_reference(rig, floor, lqg, friction_n, smoothing_factor, friction_law, travel,
                                               stiffness, exponent, delay_s, bandwidth, cushion):
    """Property: for any friction, stop, lag and cushion parameters, compiled = reference (1 s of EM1).

    The friction's slope ``F / v_s`` is kept below 40 kN s/m (``F / v_s * h / m_s <= 1`` with h = 0.5 ms
    and the 20 kg frame), well inside explicit RK4's stability interval (2.78); steeper, the explicit
    stages amplify any rounding difference between two correct orderings of the same sums.
    """
    smoothing = smoothing_factor * max(friction_n, 1.0) / 4e4
    effects = [f"actuator-lag:bandwidth_hz={bandwidth!r},delay_s={delay_s!r}",
               f"end-stop:travel_m={travel!r},stiffness_n_per_m={stiffness!r},exponent={exponent!r}"]
    if friction_n > 0:
        effects.append(f"suspension-friction:force_n={friction_n!r},smoothing_mps={smoothing!r},law={friction_law}")
    if cushion:
        effects.append(f"cushion-hardening:law={cushion}")
    w = floor[:500]
    new, ref = _both(rig, effects, lqg, w, _sensors(w.size, 4))
    _assert_same(new, ref)


# ---- the laws themselves: closed forms, and one source on arrays, compiled floats and today's formulas

def test_laws_closed_forms():
    """At the reference points the laws are their definitions, whatever the exponent."""
    for e in (0.5, 1.0, 3.0):
        # 5 mm past the travel: -k * 5 mm for every exponent (k is the stiffness at 5 mm).
        assert laws.end_stop_force_n(0.025, 0.02, 5e4, e) == pytest.approx(-250.0, rel=1e-14)
        assert laws.end_stop_force_n(-0.025, 0.02, 5e4, e) == pytest.approx(250.0, rel=1e-14)
        assert laws.end_stop_force_n(0.0199, 0.02, 5e4, e) == 0.0  # inside the travel; no 0 * inf for e < 1
        # 1 mm of compression: k1 ratio * 1 mm.
        assert laws.cushion_force_n(0.001, 1e5, 0.5, e, 0) == pytest.approx(50.0, rel=1e-14)
        assert laws.cushion_force_n(-0.001, 1e5, 0.5, e, 1) == 0.0
        assert laws.cushion_force_n(0.0, 1e5, 0.5, e, 0) == 0.0
    assert laws.friction_force_n(0.005, 40.0, 0.005, 0) == pytest.approx(-40.0 * math.tanh(1.0), rel=1e-15)
    assert laws.friction_force_n(-0.005, 40.0, 0.005, 1) == pytest.approx(20.0, rel=1e-15)  # 2/pi atan(-1) = -1/2
    assert laws.friction_force_n(0.0025, 40.0, 0.005, 2) == pytest.approx(-20.0, rel=1e-15)
    assert laws.friction_force_n(0.1, 40.0, 0.005, 2) == -40.0
    assert laws.saturate(1500.0, 1000.0) == 1000.0 and laws.saturate(-1500.0, 1000.0) == -1000.0
    assert math.isnan(laws.saturate(math.nan, 1000.0))
    assert laws.lag_toward(1.0, 0.0, math.exp(-1.0)) == pytest.approx(1.0 - math.exp(-1.0), rel=1e-15)


@given(s=st.floats(-0.1, 0.1), v=st.floats(-1.0, 1.0), friction_law=st.sampled_from(laws.FRICTION_LAWS),
       force_n=st.floats(0.0, 200.0), smoothing=st.floats(1e-4, 0.05), travel=st.floats(1e-3, 0.05),
       stiffness=st.floats(1e3, 1e6), exponent=st.floats(0.2, 5.0), cushion_law=st.sampled_from(laws.CUSHION_LAWS),
       ratio=st.floats(0.0, 5.0))
def test_one_source_three_evaluations(s, v, friction_law, force_n, smoothing, travel, stiffness, exponent,
                                      cushion_law, ratio):
    """Property: the Effect on an array, the compiled sum on a float and the pre-stepper formula agree."""
    fr = Effect("suspension-friction", {"force_n": force_n, "smoothing_mps": smoothing}, friction_law) \
        if force_n > 0 else None
    stop = Effect("end-stop", {"travel_m": travel, "stiffness_n_per_m": stiffness, "exponent": exponent})
    frame = [e for e in (fr, stop) if e is not None]
    today = sum(_frame_force_today(e, s, v) for e in frame)
    arrays = sum(float(e.frame_force_n(np.array([s]), np.array([v]))[0]) for e in frame)
    kind = np.array([0] * (fr is not None) + [1], dtype=np.int64)
    law = np.array([laws.FRICTION_LAWS.index(friction_law)] * (fr is not None) + [0], dtype=np.int64)
    par = np.array([(force_n, smoothing, 0.0)] * (fr is not None) + [(travel, stiffness, exponent)])
    compiled = frame_force_sum(kind, law, par, s, v)
    scale = max(abs(today), 1e-300)
    assert abs(arrays - today) <= 1e-12 * scale and abs(compiled - today) <= 1e-12 * scale
    d = s / 20.0
    cush = Effect("cushion-hardening", {"ratio": max(ratio, 1e-9), "exponent": exponent}, cushion_law)
    with np.errstate(invalid="ignore", divide="ignore"):  # the old form's 0 * inf, below
        today_c = float(_cushion_force_today(cush, d, 9e4))
    arrays_c = float(cush.cushion_force_n(np.array([d]), 9e4)[0])
    compiled_c = cushion_force_sum(np.array([laws.CUSHION_LAWS.index(cushion_law)], dtype=np.int64),
                                   np.array([[max(ratio, 1e-9), exponent]]), d, 9e4)
    if math.isnan(today_c):  # the old form's 0 * inf at d = 0 for an exponent below 1: the law gives 0
        assert d == 0.0 and exponent < 1.0 and arrays_c == 0.0 and compiled_c == 0.0
        return
    scale_c = max(abs(today_c), 1e-300)
    assert abs(arrays_c - today_c) <= 1e-12 * scale_c and abs(compiled_c - today_c) <= 1e-12 * scale_c


# ---- the scheme against an independent solve

def test_the_scheme_is_fourth_order_against_the_independent_rig(rig, lqg):
    """The realistic truth under the LQG, 1 s of EM1, exact sensors, against benchmarks/independent_rig.py
    (explicit M, C, K model, classical RK4 with its own laws) at 16 sub-steps (h = 125 us).  Measured (benchmarks/one_stepper_scheme.py,
    3 s): the stroke's error is 9.3e-5 of its peak at 4 sub-steps and 5.9e-6 at 8 (16x: fourth order),
    where the pre-stepper scheme, the forces held over each sub-step, was 3.0e-3 and 1.5e-3 (first order).
    On this 1 s run: 3.1e-5 at 4 sub-steps, 2.0e-6 at 8 (ratio 15.8).  Bounds: twice the error at 4
    sub-steps; the 4 -> 8 ratio at least 10 (a first-order scheme gives 2).  The reference at 16 sub-steps
    rather than 32 (measured on this run): its stroke is within 9e-9 of its peak of the 32-sub-step one, 0.5 % of
    the error at 8 sub-steps it resolves; the errors are 3.089e-5 and 1.963e-6 (ratio 15.7) against it, 3.088e-5
    and 1.954e-6 (15.8) against 32 sub-steps."""
    import independent_rig as ir

    w = iso7096_excitation("EM1", 1.0, RATE_HZ, seed=1).acc_mps2
    effs = [parse_effect(e) for e in REALISTIC]
    model = truth_model(rig, effs, float(np.sqrt(np.mean(w ** 2))))
    nl = [e for e in effs if e.is_nonlinear]
    ind = (ir.IndependentEffect("suspension-friction", "tanh", {"force_n": 40.0, "smoothing_mps": 0.005}),
           ir.IndependentEffect("actuator-lag", "lag", {"bandwidth_hz": 20.0, "delay_s": 0.005}),
           ir.IndependentEffect("end-stop", "linear", {"travel_m": 0.05, "stiffness_n_per_m": 5e4}))
    ref = ir.simulate_runs(rig, ind, [ir.Run("r", "EM1", 1.0, lqg, "lqg", seed=1)], 1.0,
                           noise=ir.Noise(0.0, 0.0, 0.0), substeps=16)[0]["stroke_m"]
    peak = np.max(np.abs(ref))
    err = {m: np.max(np.abs(run_truth(model, rig, nl, lqg, w, RATE_HZ, m, None, FORCE_LIMIT_N).stroke - ref)) / peak
           for m in (4, 8)}
    assert err[4] <= ERR_4_BOUND and err[4] / err[8] >= 10.0


@pytest.mark.parametrize("damper_law", [("viscous", 0.0), ("bingham", 60.0)])
def test_semi_active_damper_runs_compiled_and_equals_the_numpy_loop(damper_law):
    """A semi-active damper on the realistic truth, its coefficient replayed at 125 Hz from random commands
    (some beyond the range, clipped): the compiled driven loop (driven_damper_step) equals run_truth's NumPy
    loop of the same scheme (the effects duck-typed) on every channel and the damper's records."""
    from workbench.rig.clairvoyant import ReplayDamper
    from workbench.seat.semi_active import SemiActiveDamper

    damper = SemiActiveDamper(150.0, 3000.0, 0.015, *damper_law)
    rig = build_rig(name="t", axis="vertical", human="default", human_source="default",
                    seat_values={"ms": 20.0, "ks": 4275.0, "cs": 432.2, "stroke_limit_m": 0.05},
                    cushion_values=None, actuator_model="ideal", actuator_values={},
                    controller_rate_hz=RATE_HZ, source="test", where="test", semi_active=damper)
    effs = [parse_effect(e) for e in ("suspension-friction:force_n=40", "end-stop:travel_m=0.01")]
    w = 3.0 * iso7096_excitation("EM1", 1.0, RATE_HZ, seed=3).acc_mps2
    model = truth_model(rig, effs, float(np.sqrt(np.mean(w ** 2))))
    nl = [e for e in effs if e.is_nonlinear]
    cmd = np.random.default_rng(5).uniform(0.0, 3500.0, w.size // 4 + 1)
    new = run_truth(model, rig, nl, ReplayDamper(cmd, 1.0 / 125.0), w, RATE_HZ, SUBSTEPS, semi_active=damper)
    ref = reference_run_truth(model, rig, nl, ReplayDamper(cmd, 1.0 / 125.0), w, RATE_HZ, SUBSTEPS,
                              semi_active=damper)
    assert np.max(np.abs(ref.stroke)) > 0.01  # the stops were struck
    _assert_same(new, ref)
    for name in ("damper_coefficient", "damper_force", "damper_command"):
        a, b = getattr(new, name), getattr(ref, name)
        assert np.max(np.abs(a - b)) <= RTOL * np.max(np.abs(b)), name
    assert np.min(new.damper_coefficient) >= 150.0 and np.max(new.damper_coefficient) <= 3000.0


@settings(max_examples=60, deadline=None)
@given(n=st.integers(0, 64), seed=st.integers(0, 2 ** 32 - 1), scale=st.floats(1e-6, 1e6))
def test_reordered_dot_products_are_dot_products(n, seed, scale):
    """The stepper's vectorised dot products (additions reordered, products possibly fused): within the
    summation error bound of any order, (n + 1) eps sum|m_i x_i|, of the exactly rounded sum (math.fsum of
    the products); and a NaN or an infinity in the data still reaches the result (no fast-math assumption
    on them), so the loops' finiteness checks keep their meaning."""
    from workbench.physics import stepper

    rng = np.random.default_rng(seed)
    m, x = rng.normal(size=(3, n)) * scale, rng.normal(size=n)
    eps = np.finfo(float).eps
    for r in range(3):
        exact = math.fsum((m[r] * x).tolist())
        bound = (n + 1) * eps * float(np.sum(np.abs(m[r] * x))) + 1e-300
        assert abs(stepper._row_dot(m, r, x, n) - exact) <= bound
        assert abs(stepper._dot(m[r].copy(), x, n) - exact) <= bound
    if n:
        x[n // 2] = math.nan
        assert math.isnan(stepper._row_dot(m, 0, x, n)) and math.isnan(stepper._dot(m[0].copy(), x, n))
        x[n // 2] = math.inf
        assert not math.isfinite(stepper._row_dot(m, 1, x, n))
