"""The end-stop guard (controllers/endstop.py): inactive far from the stops, the documented braking force
near them, continuous, exported to C to 1e-9, refused by the version-1 JSON."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controllers.endstop import D_MIN_M, GuardParameters, guard_force
from controllers.export import c_sources, to_seat_json
from controllers.export.c_common import CompiledController, compile_shared, find_compiler
from controllers.export.seat_json import DesignInfo
from controllers.lqg import design_lqg
from controllers.skyhook import design_skyhook
from workbench.errors import InputError
from workbench.seat.design_context import DesignContext

RATE_HZ = 500.0


@pytest.fixture(scope="module")
def context():
    return DesignContext(controller_rate_hz=RATE_HZ)


@pytest.fixture(scope="module")
def lqg(context):
    return design_lqg(context)


@pytest.fixture(scope="module")
def params(lqg):
    return lqg.guard.params


@pytest.fixture(scope="module")
def credit_params(params):
    """The LQG's guard without its shock fade and friction compensation: the floor credit's tests read the floor
    acceleration for the credit alone (the fade and the compensation, which also read it, have their own tests
    below)."""
    return dataclasses.replace(params, fade_depth=0.0, friction_n=0.0)


def test_defaults_come_from_the_context(context, params):
    """Travel = the context's stroke limit; m_eff = frame + occupant; ks, cs the seat's; the context's force limit."""
    assert params.travel_m == context.stroke_limit_m
    assert params.mass_kg == pytest.approx(context.seat.ms + context.human.total_mass_kg, rel=1e-12)
    assert (params.stiffness_n_per_m, params.damping_n_s_per_m) == (context.seat.ks, context.seat.cs)
    assert params.force_limit_n == context.force_limit_n
    assert params.sample_time_s == 1.0 / RATE_HZ


@settings(max_examples=300, deadline=None)
@given(st.floats(-900.0, 900.0), st.floats(-0.02, 0.02), st.floats(-0.1, 0.1))
def test_inactive_far_from_the_stops(params, force_n, stroke_m, velocity_mps):
    """Stroke within 20 mm and 0.1 m/s: a_req <= 0.01 / (2 * 0.025) = 0.2 m/s^2 < a_on = 0.7 and outside the
    zone (|s| < 43 mm with the 2 mm margin): the force is the law's, exactly."""
    assert guard_force(force_n, stroke_m, velocity_mps, params) == force_n


def test_brakes_at_the_documented_deceleration(params):
    """A constructed approach to the lower stop, outside the zone, with the law pushing toward the stop:
    s = -20 mm, v = -0.6 m/s, d = 50 - 2 - 20 = 28 mm (the default margin moved from 5 to 2 mm: the brake
    uses 3 mm more travel, docs/controllers.md "Shocks"; it was 25 mm and 7.2 m/s^2),
    a_req = 0.36 / 0.056 = 6.43 m/s^2 > a_full, so w = 1 and
    the suspension's net force on the frame (F - ks s - cs v) is m_eff a_req away from the stop (closed form)."""
    s, v, f = -0.02, -0.6, -500.0
    d = params.travel_m - params.margin_m - abs(s)
    a_req = v * v / (2 * d)
    assert params.margin_m == 0.002
    assert a_req == pytest.approx(0.36 / 0.056, rel=1e-12)
    out = guard_force(f, s, v, params)
    net = out - params.stiffness_n_per_m * s - params.damping_n_s_per_m * v
    assert net == pytest.approx(params.mass_kg * a_req, rel=1e-12)
    # the mirror image at the upper stop
    assert guard_force(-f, -s, -v, params) == pytest.approx(-out, rel=1e-12)


def test_law_that_brakes_enough_is_left_alone(params):
    """Same approach, but the law already decelerates the relative motion by more than a_req + a_on:
    the gap is negative and the force is the law's."""
    s, v = -0.02, -0.6
    passive = params.stiffness_n_per_m * s + params.damping_n_s_per_m * v
    f = passive + params.mass_kg * (0.36 / 0.056 + 1.5)  # net deceleration a_req + 1.5 m/s^2
    assert guard_force(f, s, v, params) == f


def test_force_is_continuous(params):
    """No switching: the largest step of the force between neighbouring grid points shrinks tenfold when the
    grid is refined tenfold (a jump would not shrink), over the whole stroke (zone, margin, d = D_MIN_M) and
    the velocity range, and across v = 0, where sign(v) flips, the force does not jump."""
    f = 300.0

    def max_step(n, s_of, v_of):
        x = np.linspace(0.0, 1.0, n)
        return float(np.max(np.abs(np.diff(guard_force(np.full_like(x, f), s_of(x), v_of(x), params)))))

    for v0 in (-0.8, -0.2, -1e-3, 1e-3, 0.2, 0.8):
        coarse, fine = (max_step(n, lambda x: -0.06 + 0.12 * x, lambda x: np.full_like(x, v0)) for n in (20001, 200001))
        assert fine <= 0.2 * coarse + 1e-9
    for s0 in (-0.047, -0.03, 0.0, 0.03, 0.047):
        coarse, fine = (max_step(n, lambda x: np.full_like(x, s0), lambda x: -1.0 + 2.0 * x) for n in (20001, 200001))
        assert fine <= 0.2 * coarse + 1e-9
        eps = 1e-9
        assert abs(guard_force(f, s0, eps, params) - guard_force(f, s0, -eps, params)) <= 1e-3
    assert D_MIN_M == 1e-3 and params.min_distance_m == 2e-3  # the LQG's d_min (the skyhook's is D_MIN_M)


def test_min_distance_caps_the_brakes_velocity_gain(params, context):
    """Within d_min of the margin the brake uses d_min (closed form: the brake's net force m_eff v^2 / (2 d_min)):
    2 mm at stroke speeds up to 0.15 m/s, falling by a smoothstep to 1 mm (D_MIN_M) at 0.3 m/s and above; the
    skyhook keeps 1 mm at every speed."""
    from workbench.physics.guard import FLOOR_SPEEDS_MPS, distance_floor_m

    assert FLOOR_SPEEDS_MPS == (0.15, 0.3)
    s = -0.0482  # past the 48 mm margin: the zone weight is 1, and d is the floor
    start = params.travel_m - params.margin_m - params.zone_m
    for v, floor in ((-0.1, 0.002), (-0.2, 0.002 - 0.001 * (1 / 3) ** 2 * (3 - 2 / 3)), (-0.4, 0.001)):
        assert distance_floor_m(v, params.arguments()) == pytest.approx(floor, rel=1e-12)
        out = guard_force(-300.0, s, v, params)
        net = (out - params.stiffness_n_per_m * s - params.damping_n_s_per_m * v
               - params.stiffness_n_per_m * (abs(s) - start))  # the zone's return spring, beyond its start
        expected = params.mass_kg * v * v / (2 * floor)
        if expected < params.force_limit_n - 400.0:  # else the brake is clipped at the force limit
            assert net == pytest.approx(expected, rel=1e-9)
    sky = design_skyhook(context).guard.params
    assert sky.min_distance_m == D_MIN_M and distance_floor_m(-0.1, sky.arguments()) == D_MIN_M
    with pytest.raises(InputError, match="option 'endstop_min_distance_m' must be a positive number, got 0"):
        design_lqg(context, endstop_min_distance_m=0.0)


def test_guard_off_is_the_linear_law(context, lqg):
    """endstop_guard = false: the LQG of before, with its linear_law (fast path); with the guard the law is its
    small-signal law."""
    plain = design_lqg(context, endstop_guard=False)
    assert plain.guard is None and plain.linear_law() is not None
    assert lqg.linear_law() is None
    law, ref = lqg.small_signal_law(), plain.linear_law()
    for a, b in ((law.a, ref.a), (law.b, ref.b), (law.c, ref.c), (law.d, ref.d)):
        np.testing.assert_array_equal(a, b)


def test_bad_guard_options(context):
    with pytest.raises(InputError, match="endstop_guard must be true or false"):
        design_lqg(context, endstop_guard="yes")
    with pytest.raises(InputError, match="endstop_full_mps2 must be above"):
        design_lqg(context, endstop_onset_mps2=3.0, endstop_full_mps2=2.0)
    with pytest.raises(InputError, match="endstop_margin_m"):
        design_skyhook(context, endstop_margin_m=0.06)


def test_json_refused_with_the_guard(lqg, context):
    """The version-1 JSON cannot carry the nonlinear guard: one line saying so and how to turn it off."""
    with pytest.raises(InputError, match="endstop_guard = false") as err:
        to_seat_json(lqg, DesignInfo("lqg", "vertical", 1000.0))
    assert "\n" not in str(err.value)
    doc = to_seat_json(design_lqg(context, endstop_guard=False), DesignInfo("lqg", "vertical", 1000.0))
    assert doc["law"] if "law" in doc else doc


def _approach(n: int, ny: int, stroke_col: int, seed: int = 3) -> np.ndarray:
    """Measurements of a seat driven into the lower stop and back: the stroke runs down at 0.5 m/s to
    -48 mm, dwells, returns; accelerations random (sigma 3 m/s^2: about a fifth of the samples above the shock
    fade's 4 m/s^2 onset, so the fade acts too)."""
    t = np.arange(n) / RATE_HZ
    stroke = np.clip(-0.5 * (t - 0.05), -0.048, 0.0)
    stroke = np.where(t > 0.4, stroke * np.exp(-(t - 0.4) / 0.1), stroke)
    y = np.random.default_rng(seed).normal(0.0, 3.0, (n, ny))
    y[:, stroke_col] = stroke
    return y


@pytest.mark.parametrize("family", ["skyhook", "skyhook-friction", "lqg", "skyhook-300n", "lqg-300n"])
def test_c_export_of_the_guard_equals_python(tmp_path, context, family):
    """The compiled law + guard through ctypes against the Python controller on a constructed approach to the
    stop (the guard active on most samples, the LQG's friction compensation on the return): within 1e-9 of
    the force scale, in double precision.  Also with a 300 N force limit, where the skyhook's own force passes
    the limit: its C clipped that force before the guard, where the Python guard blends it unclipped, and the
    two differed by up to 57 N on a pulse (the C now leaves a guarded law with no limit of its own unclipped:
    the guard's output is clipped)."""
    from workbench.physics.guard import friction_compensation_n

    if find_compiler() is None:
        pytest.skip("no C compiler")
    if family.endswith("-300n"):
        context = DesignContext(controller_rate_hz=RATE_HZ, force_limit_n=300.0)
    ctrl = {"skyhook": lambda: design_skyhook(context),
            "skyhook-friction": lambda: design_skyhook(context, friction_compensation_n=40.0),
            "lqg": lambda: design_lqg(context),
            "skyhook-300n": lambda: design_skyhook(context),
            "lqg-300n": lambda: design_lqg(context)}[family]()
    c_ctrl = CompiledController(compile_shared(c_sources(ctrl, "double", force_limit_n=context.force_limit_n),
                                               tmp_path))
    assert c_ctrl.measurement_names == ctrl.measurement_names
    y = _approach(400, len(ctrl.measurement_names), ctrl.guard.stroke_index)
    if family.endswith("-300n"):  # the seat pushed hard while the stroke runs to the stop: the law's force > 300 N
        t = np.arange(len(y)) / RATE_HZ
        y[:, ctrl.measurement_names.index("seat_acc")] += np.where((t > 0.02) & (t < 0.2), -12.0, 0.0)
    ctrl.reset()
    c_ctrl.reset()
    ref, comp = [], []
    for row in y:
        ref.append(ctrl.step(row.copy()))
        comp.append(friction_compensation_n(row[ctrl.guard.stroke_index], ctrl.guard.velocity_mps,
                                            row[ctrl.guard.floor_index], ctrl.guard.params.arguments()))
    ref = np.array(ref)
    got = np.array([c_ctrl.step(list(row)) for row in y])
    assert ctrl.guard.active_steps >= 50
    if ctrl.guard.params.friction_n > 0:  # the compensation acts on the return
        assert np.sum(np.abs(comp) > 1.0) >= 20
    if ctrl.guard.params.fade_depth > 0:  # the LQG: its shock fade acts on a fifth of the samples
        assert np.sum(np.abs(y[:, ctrl.guard.floor_index]) > ctrl.guard.params.fade_onset_mps2) >= 50
    scale = max(1.0, float(np.max(np.abs(ref))))
    assert np.max(np.abs(got - ref)) <= 1e-9 * scale
    if family.endswith("-300n"):
        assert np.max(np.abs(ref)) <= 300.0 + 1e-9 and np.sum(np.abs(ref) >= 300.0 - 1e-9) >= 5  # at the limit


def test_friction_compensation_term(params):
    """Far from the stops: on a shock's return, fast, the whole F_c with the sign of the predicted velocity; 0
    while the stroke moves outward, below v_s, or where the floor is calm; the lead moves the reversal."""
    p = dataclasses.replace(params, friction_n=40.0, friction_velocity_mps=0.03, friction_lead_s=0.02,
                            friction_onset_mps2=3.0, friction_full_mps2=6.0, friction_return_m=0.002,
                            friction_fade_mps=1.0,  # no fade-out below 1 m/s (checked last)
                            fade_depth=0.0)  # the law's force as it is (the shock fade reads the same floor)
    # returning from +10 mm at 0.1 m/s (v_p = -0.1 - 0.02 * 8 = -0.26), the floor at 8 m/s^2: -F_c
    assert guard_force(100.0, 0.01, -0.1, p, 8.0) == pytest.approx(60.0, rel=1e-12)
    assert guard_force(100.0, -0.01, 0.1, p, -8.0) == pytest.approx(140.0, rel=1e-12)
    assert guard_force(100.0, -0.01, 0.18, p, 8.0) == 100.0  # v_p = 0.02, below v_s: 0
    assert guard_force(100.0, 0.01, 0.1, p, -8.0) == 100.0  # moving outward (v_p = 0.26, s > 0): 0
    assert guard_force(100.0, 0.01, -0.1, p, 1.0) == 100.0  # a calm floor: 0
    assert guard_force(100.0, 0.01, -0.01, p, 0.0) == 100.0  # below v_s: 0
    # the lead: at v = +0.01 (still moving out) a floor at +8 m/s^2 predicts the return (v_p = -0.15)
    assert guard_force(100.0, 0.01, 0.01, p, 8.0) == pytest.approx(60.0, rel=1e-12)
    # half-way up its three smoothsteps: v_p = -1.5 v_s, |a_floor| = 4.5, -sign(v_p) s = s_r / 2
    half = guard_force(0.0, 0.001, -0.045 - 0.02 * 4.5, p, -4.5)
    assert half == pytest.approx(-40.0 * 0.5 ** 3, rel=1e-12)
    # the fade-out: half at 1.5 v_f, none from 2 v_f (v_p = -0.225 and -0.3 with v_f = 0.15)
    faded = dataclasses.replace(p, friction_fade_mps=0.15)
    assert guard_force(0.0, 0.01, -0.065, faded, 8.0) == pytest.approx(-20.0, rel=1e-12)
    assert guard_force(0.0, 0.01, -0.14, faded, 8.0) == 0.0


@settings(max_examples=300, deadline=None)
@given(st.floats(-0.03, 0.03), st.floats(-1.0, 1.0), st.floats(-30.0, 30.0), st.floats(1.0, 200.0))
def test_friction_compensation_bounds(params, stroke_m, velocity_mps, floor_acc_mps2, friction_n):
    """|F_fc| <= F_c; it pushes along the predicted motion (cancelling a friction that opposes it) and only
    toward centre; odd in (s, v, a_floor)."""
    from workbench.physics.guard import friction_compensation_n

    p = dataclasses.replace(params, friction_n=friction_n, friction_lead_s=0.021, friction_fade_mps=0.15)
    par = p.arguments()
    f = friction_compensation_n(stroke_m, velocity_mps, floor_acc_mps2, par)
    vp = velocity_mps - 0.021 * floor_acc_mps2
    assert abs(f) <= friction_n * (1 + 1e-12)
    assert f * vp >= 0.0 and f * stroke_m <= 0.0
    assert friction_compensation_n(-stroke_m, -velocity_mps, -floor_acc_mps2, par) == pytest.approx(-f, abs=1e-12)


def test_skyhook_guard_brakes_earlier(context):
    """The skyhook's own thresholds (SKYHOOK_GUARD_DEFAULTS, measured: docs/controllers.md "Shocks"), and it
    reads the stroke for the guard only (zero gain in the law)."""
    sky = design_skyhook(context)
    assert (sky.guard.params.onset_mps2, sky.guard.params.full_mps2) == (0.7, 3.5)
    assert sky.measurement_names == ("seat_acc", "stroke", "floor_acc")
    assert not sky.small_signal_law().d[0, 1:].any() and not sky.small_signal_law().b[0, 1:].any()
    assert design_skyhook(context, endstop_floor_credit=0.0).measurement_names == ("seat_acc", "stroke")
    # a shock fade reads the floor acceleration too (it was refused with the credit at 0)
    faded = design_skyhook(context, endstop_floor_credit=0.0, shock_fade=0.5)
    assert faded.measurement_names == ("seat_acc", "stroke", "floor_acc") and faded.guard.params.fade_depth == 0.5
    assert design_skyhook(context, endstop_guard=False).measurement_names == ("seat_acc",)


def test_mpc_c_export_of_the_guard_equals_python(tmp_path):
    """mpc-osqp at 100 Hz (its default 5 steps, ceil(0.05 s x 100 Hz), floor-stops-plan; 9 steps, 0.084 s, from
    issue 23's sixth pass to its tenth) with the guard: the compiled MPC + guard equals the Python MPC on the
    constructed approach to the stop to 1e-6 N (the MPC export's own tolerance, tests/test_export_mpc.py),
    the guard active on most samples, and the filter told the guarded force in both."""
    if find_compiler() is None:
        pytest.skip("no C compiler")
    from controllers.export.c_mpc import CompiledMpc, compile_mpc, mpc_c_sources
    from controllers.mpc_osqp import design_mpc_osqp

    ctx = DesignContext(controller_rate_hz=100.0)
    mpc = design_mpc_osqp(ctx)
    assert mpc.horizon == 5 and mpc.options.stroke_forecast == "floor-stops-plan" and mpc.guard is not None
    c_mpc = CompiledMpc(compile_mpc(mpc_c_sources(mpc), tmp_path), mpc.measurement_names, mpc.sample_time_s,
                        "mpc-c")
    t = np.arange(100) / 100.0
    y = np.random.default_rng(4).normal(0.0, 2.0, (t.size, 3))
    y[:, mpc.guard.stroke_index] = np.clip(-0.5 * (t - 0.02), -0.048, 0.0)
    mpc.reset()
    c_mpc.reset()
    ref = np.array([mpc.step(row.copy()) for row in y])
    got = np.array([c_mpc.step(list(row)) for row in y])
    assert mpc.guard.active_steps >= 20
    assert np.max(np.abs(got - ref)) <= 1e-6


def test_floor_credit_defaults_and_measurement(context, lqg):
    """The LQG (and the MPCs) read the floor acceleration and credit it whole, at onset / full 0.3 / 1.5 m/s^2
    (issue 23's ninth shock pass); so does the skyhook, which reads it for the guard alone."""
    p = lqg.guard.params
    assert (p.onset_mps2, p.full_mps2, p.floor_credit) == (0.3, 1.5, 1.0)
    assert lqg.guard.floor_index == lqg.measurement_names.index("floor_acc")
    sky = design_skyhook(context)
    assert sky.guard.params.floor_credit == 1.0 and sky.guard.floor_index == 2
    assert design_skyhook(context, endstop_floor_credit=0.0).guard.floor_index == -1


def test_floor_credit_leaves_a_crest_to_the_floor(credit_params):
    """The approach of test_brakes_at_the_documented_deceleration (s = -20 mm, v = -0.6 m/s, a_req = 6.43
    m/s^2, w = 1 without the floor): a floor decelerating the relative motion by a_req + 1 m/s^2 (the floor
    rising ever slower, a_floor = -(a_req + 1) with stroke = seat - floor) leaves a gap of -1 m/s^2 < a_on,
    so the force is the law's; the same floor acceleration pushing toward the stop (the opposite sign)
    counts nothing, and a zero credit ignores the floor."""
    params = credit_params
    s, v, f = -0.02, -0.6, -500.0
    a_req = v * v / (2 * (params.travel_m - params.margin_m - abs(s)))
    braked = guard_force(f, s, v, params)
    assert braked != f
    assert guard_force(f, s, v, params, -(a_req + 1.0)) == f
    assert guard_force(f, s, v, params, +(a_req + 1.0)) == braked
    assert guard_force(f, s, v, dataclasses.replace(params, floor_credit=0.0), -(a_req + 1.0)) == braked
    # the mirror image at the upper stop
    assert guard_force(-f, -s, -v, params, +(a_req + 1.0)) == -f


@settings(max_examples=300, deadline=None)
@given(st.floats(-900.0, 900.0), st.floats(-0.049, 0.049), st.floats(-1.5, 1.5), st.floats(0.0, 40.0),
       st.floats(0.0, 40.0))
def test_more_floor_help_never_moves_the_force_further_from_the_law(credit_params, force_n, stroke_m, velocity_mps,
                                                                    help_a, help_b):
    """The guard's departure from the law's force |F - F_law| does not grow with the floor's deceleration of the
    relative motion (``sign(v) a_floor``): the weight is a smoothstep of a gap that the credit lowers, and the
    clip of a force inside the limit toward the limit shortens the departure."""
    params = credit_params
    lo, hi = sorted((help_a, help_b))
    sv = 1.0 if velocity_mps > 0 else -1.0
    less = guard_force(force_n, stroke_m, velocity_mps, params, sv * lo)
    more = guard_force(force_n, stroke_m, velocity_mps, params, sv * hi)
    assert abs(more - force_n) <= abs(less - force_n) + 1e-9


def test_shock_fade_closed_form(params, context):
    """workbench.physics.guard.faded_force_n through guard_force, far from the stops (s = 0, v = 0, so the
    guard's weights are 0): F = F_law (1 - D S(|a_floor|; a1, a2)) with the LQG's D = 0.7, a1 = 4, a2 = 8 m/s^2:
    the law's force up to 4 m/s^2, 1 - 0.7 x 0.5 of it at 6 (the smoothstep's midpoint), 0.3 of it from 8 on,
    either sign of the floor; the skyhook has none (D = 0)."""
    assert (params.fade_depth, params.fade_onset_mps2, params.fade_full_mps2) == (0.7, 4.0, 8.0)
    f = 300.0
    for a, share in ((0.0, 1.0), (3.99, 1.0), (6.0, 1.0 - 0.35), (-6.0, 1.0 - 0.35), (8.0, 0.3), (-25.0, 0.3)):
        assert guard_force(f, 0.0, 0.0, params, a) == pytest.approx(f * share, rel=1e-12)
    t = 0.25  # a = 5 m/s^2
    assert guard_force(f, 0.0, 0.0, params, 5.0) == pytest.approx(f * (1 - 0.7 * t * t * (3 - 2 * t)), rel=1e-12)
    sky = design_skyhook(context).guard.params
    assert sky.fade_depth == 0.0
    assert guard_force(f, 0.0, 0.0, sky, 20.0) == f


@settings(max_examples=300, deadline=None)
@given(st.floats(-900.0, 900.0), st.floats(0.0, 40.0), st.floats(0.0, 40.0), st.floats(0.0, 1.0))
def test_the_shock_fade_only_shrinks_the_law_and_more_with_a_harder_floor(params, force_n, acc_a, acc_b, depth):
    """Far from the stops the faded force keeps the law's sign, is no larger than it, and does not grow with
    |a_floor|; at most D of it goes."""
    p = dataclasses.replace(params, fade_depth=depth)
    lo, hi = sorted((acc_a, acc_b))
    soft, hard = guard_force(force_n, 0.0, 0.0, p, lo), guard_force(force_n, 0.0, 0.0, p, -hi)
    for out in (soft, hard):
        assert out * force_n >= 0.0 and abs(out) <= abs(force_n) + 1e-12
        assert abs(out) >= (1.0 - depth) * abs(force_n) - 1e-9
    assert abs(hard) <= abs(soft) + 1e-9


def test_shock_fade_option_errors(context):
    from controllers.endstop import pop_guard

    with pytest.raises(InputError, match=r"controller 'lqg': option shock_fade must be in \[0, 1\]"):
        design_lqg(context, shock_fade=1.5)
    with pytest.raises(InputError, match="option shock_fade_full_mps2 must be above shock_fade_onset_mps2"):
        design_lqg(context, shock_fade_onset_mps2=8.0, shock_fade_full_mps2=8.0)
    with pytest.raises(InputError, match="option 'shock_fade_onset_mps2' must be a positive number, got 0"):
        design_lqg(context, shock_fade_onset_mps2=0.0)
    with pytest.raises(InputError, match="shock_fade = 0.7 needs the floor_acc measurement"):
        pop_guard({"endstop_floor_credit": 0.0, "friction_compensation_n": 0.0}, "mine", context,
                  ("seat_acc", "stroke"))
    guard = pop_guard({"endstop_floor_credit": 0.0, "shock_fade": 0.0, "friction_compensation_n": 0.0}, "mine",
                      context, ("seat_acc", "stroke"))
    assert guard.floor_index == -1 and guard.params.fade_depth == 0.0


def test_floor_credit_needs_the_floor_measurement(context):
    from controllers.endstop import pop_guard

    with pytest.raises(InputError, match="endstop_floor_credit = 1 needs the floor_acc measurement"):
        pop_guard({"endstop_floor_credit": 1.0, "shock_fade": 0.0, "friction_compensation_n": 0.0}, "mine", context,
                  ("seat_acc", "stroke"))
    with pytest.raises(InputError, match="friction_compensation_n = 40 needs the floor_acc measurement"):
        pop_guard({"endstop_floor_credit": 0.0, "shock_fade": 0.0}, "mine", context, ("seat_acc", "stroke"))
    assert pop_guard({"endstop_floor_credit": 0.0, "shock_fade": 0.0, "friction_compensation_n": 0.0}, "mine",
                     context, ("seat_acc", "stroke")).floor_index == -1
    with pytest.raises(InputError, match="endstop_floor_credit"):
        design_lqg(context, endstop_floor_credit=-0.5)


def test_friction_option_errors(context):
    """The friction compensation's window and gate must be ordered; its defaults (40 N on the LQG, 0 on the
    skyhook) and a skyhook with it reads the floor."""
    with pytest.raises(InputError, match="option friction_full_mps2 must be above friction_onset_mps2"):
        design_lqg(context, friction_onset_mps2=6.0, friction_full_mps2=5.0)
    with pytest.raises(InputError, match="friction_fade_mps = 0.05 m/s must be at least twice friction_velocity_mps"):
        design_lqg(context, friction_fade_mps=0.05)
    with pytest.raises(InputError, match="option 'friction_compensation_n' must be a non-negative number, got -1"):
        design_lqg(context, friction_compensation_n=-1.0)
    assert design_lqg(context).guard.params.friction_n == 40.0
    assert design_skyhook(context).guard.params.friction_n == 0.0
    sky = design_skyhook(context, endstop_floor_credit=0.0, friction_compensation_n=40.0)
    assert sky.measurement_names == ("seat_acc", "stroke", "floor_acc") and sky.guard.params.friction_n == 40.0


def test_engagement_closed_form(params):
    """workbench.physics.guard.engaged_force_n: outside the zone a growing correction moves by
    T |v| / (k d) of the step (s = -20 mm, v = -0.3 m/s: d = 28 mm, k = 0.05, T = 2 ms: 0.4286); inside the
    zone, on a release, and with k = 0 it is the target at once."""
    from workbench.physics.guard import engaged_force_n

    p = dataclasses.replace(params, engage_fraction=0.05)
    par = p.arguments()
    T = p.sample_time_s
    frac = T * 0.3 / (0.05 * 0.028)
    assert frac == pytest.approx(0.428571428571, rel=1e-9)
    out, c = engaged_force_n(-100.0, 200.0, 0.0, -0.02, -0.3, par, T)
    assert c == pytest.approx(frac * 300.0, rel=1e-12) and out == pytest.approx(-100.0 + c, rel=1e-12)
    # released: the smaller correction at once
    out, c = engaged_force_n(-100.0, 0.0, 250.0, -0.02, -0.3, par, T)
    assert (out, c) == (0.0, 100.0)
    # inside the zone (|s| > 43 mm): at once
    out, c = engaged_force_n(-100.0, 200.0, 0.0, -0.045, -0.3, par, T)
    assert (out, c) == (200.0, 300.0)
    # k = 0: at once
    out, c = engaged_force_n(-100.0, 200.0, 0.0, -0.02, -0.3, dataclasses.replace(params, engage_fraction=0.0).arguments(),
                             T)
    assert (out, c) == (200.0, 300.0)
    # every family's guard engages so (the MPCs' too since their horizon is 0.05 s, issue 23's tenth pass)
    assert params.engage_fraction == 0.05
    from controllers.mpc_osqp import design_mpc_osqp

    assert design_mpc_osqp(DesignContext(controller_rate_hz=100.0)).guard.params.engage_fraction == 0.05


@settings(max_examples=300, deadline=None)
@given(st.floats(-900.0, 900.0), st.floats(-900.0, 900.0), st.floats(-900.0, 900.0), st.floats(-0.049, 0.049),
       st.floats(-1.5, 1.5))
def test_engaged_correction_lies_between_the_last_and_the_target(params, force_n, guarded_n, previous_n,
                                                                 stroke_m, velocity_mps):
    """The correction is a convex step from the last one toward the target (never past it), and the force is
    the law's plus it, within the limit."""
    from workbench.physics.guard import engaged_force_n

    out, c = engaged_force_n(force_n, guarded_n, previous_n, stroke_m, velocity_mps, params.arguments(),
                             params.sample_time_s)
    target = guarded_n - force_n
    assert min(previous_n, target) - 1e-9 <= c <= max(previous_n, target) + 1e-9
    assert abs(out) <= params.force_limit_n
    assert out == pytest.approx(min(max(force_n + c, -params.force_limit_n), params.force_limit_n), abs=1e-9)
