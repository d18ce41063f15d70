"""Stroke stiffening (controllers/stiffening.py): the blend is the stiff design's law exactly, absent below its
band, stable for every blend, the same in the Python step, the compiled truth stepper, the MPC kernel and the C."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.signal import lfilter

from controllers.endstop import GuardParameters
from controllers.export import c_sources
from controllers.export.c_common import CompiledController, compile_shared, find_compiler
from controllers.lqg import design_lqg
from controllers.mpc_osqp import design_mpc_osqp
from controllers.stiffening import BAND_FRACTIONS, STIFFENING_DEFAULTS, pop_stiffening_options, stiffening_gain
from workbench.errors import InputError
from workbench.iso.excitation import iso7096_excitation
from workbench.physics.guard import GUARD_ARGUMENTS, stiffened_force_n, stroke_mean_square_m2
from workbench.rig.effects import parse_effect
from workbench.rig.truth import Sensors, run_truth, truth_model
from workbench.seat.design_context import DesignContext
from truth_reference import REALISTIC, default_rig  # noqa: E402

RATE_HZ = 500.0


@pytest.fixture(scope="module")
def context():
    return DesignContext(controller_rate_hz=RATE_HZ, force_limit_n=1000.0)


@pytest.fixture(scope="module")
def lqg(context):
    return design_lqg(context)


def _par(**kw):
    p = GuardParameters(0.05, 0.002, 100.0, 1.0, 4.0, 20.0, 0.0, 0.01, 1000.0, 1.0 / RATE_HZ, **kw)
    return np.array(p.arguments())


def test_defaults_and_the_guard_carries_the_band(lqg):
    """The documented defaults reach the LQG's guard; its rows are set, the law itself is the default's."""
    assert STIFFENING_DEFAULTS == {"stiffening_stroke_lf_weight": 300.0, "stiffening_from_m": None,
                                   "stiffening_to_m": None, "stiffening_time_s": 2.0, "stiffening_attack_s": 0.5,
                                   "stiffening_velocity_mps": 0.1}
    assert BAND_FRACTIONS == (0.3, 0.5)
    p = lqg.guard.params
    assert (p.stiffen_from_m, p.stiffen_to_m, p.stiffen_time_s, p.stiffen_attack_s,
            p.stiffen_velocity_mps) == pytest.approx((0.015, 0.025, 2.0, 0.5, 0.1), rel=1e-12)
    c_s, d_s = lqg.guard.stiffening_rows
    assert c_s.shape == (lqg.n_states,) and d_s.shape == (lqg.n_measurements,)
    first = GUARD_ARGUMENTS.index("stiffen_from_m")
    assert GUARD_ARGUMENTS[first:first + 5] == ("stiffen_from_m", "stiffen_to_m", "stiffen_time_s",
                                                "stiffen_attack_s", "stiffen_velocity_mps")


def test_the_band_scales_with_the_travel():
    """0.3 and 0.5 x the stroke limit by default (an 80 mm seat: 24 and 40 mm); an edge given in metres wins."""
    ctx = DesignContext(controller_rate_hz=RATE_HZ, force_limit_n=1000.0, stroke_limit_m=0.08)
    p = design_lqg(ctx).guard.params
    assert (p.stiffen_from_m, p.stiffen_to_m) == pytest.approx((0.024, 0.040), rel=1e-12)
    p = design_lqg(ctx, stiffening_from_m=0.01).guard.params
    assert (p.stiffen_from_m, p.stiffen_to_m) == pytest.approx((0.010, 0.040), rel=1e-12)


def test_mean_square_and_blend_closed_form():
    """A constant stroke s from E2 = 0: E2[k] = s^2 (1 - b^k), b = exp(-T / tau); the force F + S(E; e1, e2) dF."""
    par = _par(stiffen_from_m=0.015, stiffen_to_m=0.025, stiffen_time_s=2.0, stiffen_attack_s=2.0)
    b = math.exp(-(1.0 / RATE_HZ) / 2.0)
    e2 = 0.0
    for _ in range(700):
        e2 = stroke_mean_square_m2(e2, 0.03, par, 1.0 / RATE_HZ)
    assert e2 == pytest.approx(0.03 ** 2 * (1.0 - b ** 700), rel=1e-12)
    e = math.sqrt(e2)
    t = (e - 0.015) / 0.010
    assert 0.0 < t < 1.0
    # dF = -50 N against a stroke moving out at 0.2 m/s (>= v0 = 0.1): the velocity factor is 1
    assert stiffened_force_n(100.0, -50.0, e2, par, 0.2) == pytest.approx(100.0 - 50.0 * t * t * (3 - 2 * t),
                                                                          rel=1e-12)
    assert stiffened_force_n(100.0, -50.0, 0.03 ** 2, par, 0.2) == pytest.approx(50.0, rel=1e-12)  # whole above e2


def test_envelope_rises_with_the_attack_time_and_falls_with_the_release():
    """E2 rises toward a larger stroke square with tau_a and falls toward a smaller one with tau (closed forms:
    s^2 (1 - b_a^k) from 0, E0^2 b^k toward 0); with tau_a = tau it is the first-order filter (scipy's lfilter)."""
    T = 1.0 / RATE_HZ
    par = _par(stiffen_from_m=0.015, stiffen_to_m=0.025, stiffen_time_s=2.0, stiffen_attack_s=0.5)
    e2 = 0.0
    for _ in range(300):
        e2 = stroke_mean_square_m2(e2, 0.03, par, T)
    assert e2 == pytest.approx(0.03 ** 2 * (1.0 - math.exp(-T / 0.5) ** 300), rel=1e-12)
    top = e2
    for _ in range(400):
        e2 = stroke_mean_square_m2(e2, 0.0, par, T)
    assert e2 == pytest.approx(top * math.exp(-T / 2.0) ** 400, rel=1e-12)
    # a stroke that crosses the envelope both ways: the same as a first-order filter when the times are equal
    rng = np.random.default_rng(3)
    s = 0.02 * rng.standard_normal(2000)
    same = _par(stiffen_time_s=1.5, stiffen_attack_s=1.5)
    b = math.exp(-T / 1.5)
    e2, out = 0.0, []
    for x in s:
        e2 = stroke_mean_square_m2(e2, x, same, T)
        out.append(e2)
    np.testing.assert_allclose(out, lfilter([1.0 - b], [1.0, -b], s ** 2), rtol=1e-9, atol=0)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.floats(-0.06, 0.06), min_size=1, max_size=200), st.floats(0.05, 5.0), st.floats(0.05, 5.0))
def test_a_faster_attack_never_lowers_the_envelope(strokes, attack_s, extra_s):
    """For any stroke record, an envelope with attack tau_a lies at or above one with the slower attack
    tau_a + extra (the same release): the faster attack only ever stiffens sooner, and both stay within
    [0, max s^2]."""
    T = 1.0 / RATE_HZ
    fast = _par(stiffen_time_s=2.0, stiffen_attack_s=attack_s)
    slow = _par(stiffen_time_s=2.0, stiffen_attack_s=attack_s + extra_s)
    ef = es = 0.0
    top = max(x * x for x in strokes)
    for x in strokes:
        ef, es = stroke_mean_square_m2(ef, x, fast, T), stroke_mean_square_m2(es, x, slow, T)
        assert ef >= es * (1 - 1e-12) - 1e-18
        assert 0.0 <= es and ef <= top * (1 + 1e-12)


@settings(max_examples=200, deadline=None)
@given(st.floats(-1000.0, 1000.0), st.floats(-1000.0, 1000.0), st.floats(0.0, 0.0149))
def test_below_the_band_the_force_is_the_law_exactly(force_n, stiff_n, rms_m):
    """Below e1 = 15 mm (a slow stroke r.m.s. a single bump hardly reaches) the force is the law's, bit for bit."""
    par = _par(stiffen_from_m=0.015, stiffen_to_m=0.025, stiffen_time_s=2.0)
    assert stiffened_force_n(force_n, stiff_n, rms_m ** 2, par, 0.3) == force_n


@settings(max_examples=100, deadline=None)
@given(st.floats(0.0, 0.08), st.floats(0.0, 0.08))
def test_the_weight_grows_with_the_stroke_rms(e_a, e_b):
    """S(E) is in [0, 1] and does not fall as E grows: the further from centre, the stiffer."""
    par = _par(stiffen_from_m=0.015, stiffen_to_m=0.025, stiffen_time_s=2.0)
    lo, hi = sorted((e_a, e_b))
    w_lo = stiffened_force_n(0.0, 1.0, lo ** 2, par, -0.2)
    w_hi = stiffened_force_n(0.0, 1.0, hi ** 2, par, -0.2)
    assert 0.0 <= w_lo <= w_hi <= 1.0


def test_the_velocity_factor_closed_form():
    """Above the band (weight 1): the stiffening force counts whole where it opposes the stroke velocity by v0 or
    more, not at all where it pushes along it by v0 or more, half at v = 0, the smoothstep between; v0 = 0 is the
    two-sided blend whatever the velocity."""
    par = _par(stiffen_from_m=0.015, stiffen_to_m=0.025, stiffen_velocity_mps=0.1)
    e2 = 0.03 ** 2
    for d_f in (40.0, -40.0):
        against = -0.15 if d_f > 0 else 0.15  # dF > 0 pushes the seat up: it slows a stroke that falls
        assert stiffened_force_n(10.0, d_f, e2, par, against) == 10.0 + d_f
        assert stiffened_force_n(10.0, d_f, e2, par, -against) == 10.0
        assert stiffened_force_n(10.0, d_f, e2, par, 0.0) == pytest.approx(10.0 + 0.5 * d_f, rel=1e-12)
        x = 0.5 * (0.05 / 0.1) + 0.5  # 0.05 m/s against: t = (0.05 + 0.1) / 0.2
        assert stiffened_force_n(10.0, d_f, e2, par, 0.05 * against / 0.15) == pytest.approx(
            10.0 + d_f * x * x * (3 - 2 * x), rel=1e-12)
    both = _par(stiffen_from_m=0.015, stiffen_to_m=0.025, stiffen_velocity_mps=0.0)
    for v in (-0.5, 0.0, 0.5):
        assert stiffened_force_n(10.0, 40.0, e2, both, v) == 50.0


@settings(max_examples=200, deadline=None)
@given(st.floats(-500.0, 500.0), st.floats(0.0, 0.08), st.floats(-1.0, 1.0), st.floats(1e-3, 0.5))
def test_the_one_sided_stiffening_never_adds_more_than_the_two_sided(stiff_n, e_m, v_mps, v0):
    """The velocity factor is in [0, 1]: the one-sided force lies between the law's and the two-sided blend's,
    and where the stiffening slows the motion by v0 or more it is the two-sided blend exactly."""
    one = _par(stiffen_from_m=0.015, stiffen_to_m=0.025, stiffen_velocity_mps=v0)
    two = _par(stiffen_from_m=0.015, stiffen_to_m=0.025, stiffen_velocity_mps=0.0)
    f1 = stiffened_force_n(0.0, stiff_n, e_m ** 2, one, v_mps)
    f2 = stiffened_force_n(0.0, stiff_n, e_m ** 2, two, v_mps)
    assert min(0.0, f2) - 1e-9 <= f1 <= max(0.0, f2) + 1e-9
    if stiff_n * v_mps <= -v0 * abs(stiff_n):
        assert f1 == pytest.approx(f2, rel=1e-12, abs=1e-12)


def test_a_bad_velocity_option_is_one_line():
    with pytest.raises(InputError, match=r"^controller 'lqg': option 'stiffening_velocity_mps' must be a "
                                         r"non-negative number, got -0.1 m/s$"):
        pop_stiffening_options({"stiffening_velocity_mps": -0.1}, "lqg")


def test_the_stiffened_law_is_the_stiff_design(context, lqg):
    """u_law + dF on any controller state and measurement equals the law of the design with the stiff weight
    (stroke_lf_weight = 300), which shares the filter: two independent computations, to 1e-9."""
    stiff = design_lqg(context, stroke_lf_weight=300.0, endstop_guard=False)
    assert stiff.n_states == lqg.n_states
    np.testing.assert_allclose(stiff.a - np.outer(stiff.antiwindup, stiff.c), lqg.a - np.outer(lqg.antiwindup, lqg.c),
                               rtol=0, atol=1e-9 * np.abs(lqg.a).max())  # the one filter
    rng = np.random.default_rng(7)
    c_s, d_s = lqg.guard.stiffening_rows
    for _ in range(5):
        x, m = rng.normal(0, 1e-3, lqg.n_states), rng.normal(0, 1.0, lqg.n_measurements)
        u_law = float(lqg.c[0] @ x + lqg.d[0] @ m)
        u_stiff = float(stiff.c[0] @ x + stiff.d[0] @ m)
        assert u_law + float(c_s @ x + d_s @ m) == pytest.approx(u_stiff, rel=1e-9, abs=1e-9 * abs(u_stiff))


@settings(max_examples=8, deadline=None)
@given(st.floats(10.0, 1000.0), st.floats(0.0, 1.0))
def test_every_blend_is_stable(context, weight, blend):
    """The sampled design model closed by (1 - w) K + w K_s is stable for stiff weights over two decades and
    any w in [0, 1] (the design checks 11 blends; the separation principle gives the loop with the filter)."""
    ctl = design_lqg(context, stiffening_stroke_lf_weight=weight)
    d = ctl.design
    c_s, _ = ctl.guard.stiffening_rows
    assert c_s.any()
    dk = stiffening_gain(d, pop_stiffening_options({"stiffening_stroke_lf_weight": weight}, "t"), "t")
    k_w = d.gain[0] - blend * dk  # (1 - w) K + w K_s = K - w dK
    rho = np.max(np.abs(np.linalg.eigvals(d.sampled.ad - d.sampled.bd @ k_w[None, :])))
    assert rho < 1.0


def test_option_errors(context):
    with pytest.raises(InputError, match=r"controller 'lqg': option stiffening_to_m must be above stiffening_from_m"):
        design_lqg(context, stiffening_from_m=0.02, stiffening_to_m=0.02)
    with pytest.raises(InputError, match=r"option stiffening_to_m must be above stiffening_from_m \(0.03 m; the "
                                         r"defaults are 0.3 and 0.5 x the stroke limit 0.05 m\)"):
        design_lqg(context, stiffening_from_m=0.03)  # beyond the default upper edge, 25 mm
    with pytest.raises(InputError, match="option 'stiffening_stroke_lf_weight' must be a non-negative number"):
        design_lqg(context, stiffening_stroke_lf_weight=-1.0)
    with pytest.raises(InputError, match="option 'stiffening_time_s' must be a positive number, got 0"):
        design_lqg(context, stiffening_time_s=0.0)
    with pytest.raises(InputError, match="option 'stiffening_attack_s' must be a positive number, got -0.5"):
        design_lqg(context, stiffening_attack_s=-0.5)
    with pytest.raises(InputError, match="option stiffening_stroke_lf_weight needs the end-stop guard"):
        design_lqg(context, endstop_guard=False, stiffening_stroke_lf_weight=50.0)
    with pytest.raises(InputError, match="option stiffening_from_m needs the low-passed stroke"):
        design_lqg(context, stroke_lf_weight=0.0, stiffening_from_m=0.01)
    # with the default options it is simply off where it cannot run
    assert design_lqg(context, endstop_guard=False).guard is None
    assert design_lqg(context, stroke_lf_weight=0.0).guard.stiffening_rows is None
    assert design_lqg(context, stiffening_stroke_lf_weight=0.0).guard.stiffening_rows is None
    assert design_mpc_osqp(context, stiffening_stroke_lf_weight=0.0).stiffening_gain is None


def _swell_w(seconds: float = 8.0) -> np.ndarray:
    """EM1 plus a floor swell of 30 mm at 0.5 Hz (a road's slow content): the designs isolate it, so the
    stroke's slow r.m.s. passes the 25 mm band edge."""
    t = np.arange(int(seconds * RATE_HZ)) / RATE_HZ
    return (iso7096_excitation("EM1", seconds, RATE_HZ, seed=2).acc_mps2
            - (2 * np.pi * 0.5) ** 2 * 0.03 * np.sin(2 * np.pi * 0.5 * t))


def _stroke_envelope(stroke, attack_s=0.5, release_s=2.0):
    """The envelope E written out here (the defaults' attack and release), an independent check that w acted."""
    b_a, b_r = math.exp(-1.0 / RATE_HZ / attack_s), math.exp(-1.0 / RATE_HZ / release_s)
    e2, out = 0.0, np.empty(stroke.size)
    for k, x in enumerate(stroke ** 2):
        b = b_a if x > e2 else b_r
        e2 = b * e2 + (1.0 - b) * x
        out[k] = e2
    return np.sqrt(out)


def _truth(ctl, w):
    rig = default_rig(RATE_HZ)
    off = Sensors(acc_noise_mps2=0.02, acc_bias_mps2=0.02, stroke_noise_m=1e-4).offsets(
        w.size, np.random.default_rng([3, 2631]))
    effs = [parse_effect(e) for e in REALISTIC]
    model = truth_model(rig, effs, float(np.sqrt(np.mean(w ** 2))))
    return run_truth(model, rig, [e for e in effs if e.is_nonlinear], ctl, w, RATE_HZ, 4, off, 1000.0)


def test_compiled_truth_equals_the_python_step_with_the_stiffening_on(lqg):
    """The LQG on the realistic truth through the compiled stepper (guarded_law) and stepped from Python
    (guarded_law hidden): the same channels to 1e-9 of their peaks, with the stiffening above 0.8 of whole."""

    class Hidden:  # the guarded LQG stepped from Python
        measurement_names, sample_time_s, name = lqg.measurement_names, lqg.sample_time_s, "hidden"
        reset, step = lqg.reset, lqg.step

    w = _swell_w()
    fast, ref = _truth(lqg, w), _truth(Hidden(), w)
    assert _stroke_envelope(ref.measured["stroke"]).max() > 0.022  # w = S(E) above 0.8
    for name in ("force", "stroke", "seat_acc"):
        a, b = getattr(fast, name), getattr(ref, name)
        assert np.max(np.abs(a - b)) <= 1e-9 * np.max(np.abs(b))


def test_mpc_kernel_equals_the_python_step_with_the_stiffening_on(context):
    """mpc-osqp (defaults) with the compiled shortcut and with the Python step on the same run: equal to 1e-9,
    and equal to the LQG's force where no QP row is active (the MPC adds the same stiffening)."""
    fast, slow = design_mpc_osqp(context), design_mpc_osqp(context)
    assert fast.stiffening_gain is not None
    slow.fast_path = False
    w = _swell_w(6.0)
    a, b = _truth(fast, w), _truth(slow, w)
    assert _stroke_envelope(b.measured["stroke"]).max() > 0.022
    for name in ("force", "stroke", "seat_acc"):
        x, y = getattr(a, name), getattr(b, name)
        assert np.max(np.abs(x - y)) <= 1e-9 * np.max(np.abs(y))


def _measurements(ctrl, n, seed):
    """A stroke that swings +-40 mm at 0.5 Hz (the slow r.m.s. passes 25 mm within the run), random accelerations."""
    t = np.arange(n) / RATE_HZ
    y = np.random.default_rng(seed).normal(0.0, 1.0, (n, len(ctrl.measurement_names)))
    y[:, ctrl.guard.stroke_index] = 0.04 * np.sin(2 * np.pi * 0.5 * t)
    return y


def test_c_export_equals_python_with_the_stiffening_on(tmp_path, lqg, context):
    """The LQG's C (double) against the Python step on 6 s in which the stiffening reaches whole: to 1e-9 of
    the force scale; the MPC's C to 1e-6 N (its export's own tolerance) at 100 Hz."""
    if find_compiler() is None:
        pytest.skip("no C compiler")
    src = c_sources(lqg, "double", force_limit_n=context.force_limit_n)
    assert "EG_ST_B" in src["seat_controller.c"]
    c_ctrl = CompiledController(compile_shared(src, tmp_path / "lqg"))
    y = _measurements(lqg, 3000, 5)
    assert _stroke_envelope(y[:, lqg.guard.stroke_index]).max() > 0.025
    lqg.reset()
    c_ctrl.reset()
    ref = np.array([lqg.step(row.copy()) for row in y])
    got = np.array([c_ctrl.step(list(row)) for row in y])
    assert np.max(np.abs(got - ref)) <= 1e-9 * max(1.0, float(np.max(np.abs(ref))))

    from controllers.export.c_mpc import CompiledMpc, compile_mpc, mpc_c_sources

    mpc = design_mpc_osqp(DesignContext(controller_rate_hz=100.0, force_limit_n=1000.0))
    c_mpc = CompiledMpc(compile_mpc(mpc_c_sources(mpc), tmp_path / "mpc"), mpc.measurement_names,
                        mpc.sample_time_s, "mpc-c")
    t = np.arange(600) / 100.0
    ym = np.random.default_rng(6).normal(0.0, 1.0, (t.size, 3))
    ym[:, mpc.guard.stroke_index] = 0.04 * np.sin(2 * np.pi * 0.5 * t)
    mpc.reset()
    c_mpc.reset()
    ref = np.array([mpc.step(row.copy()) for row in ym])
    got = np.array([c_mpc.step(list(row)) for row in ym])
    assert np.max(np.abs(got - ref)) <= 1e-6


# --- the skyhook's stiffening: a damper on the stroke's rate (controllers.stiffening.attach_damping_stiffening) ---


def test_the_skyhooks_stiffening_is_a_damper_on_the_stroke_rate(context):
    """The default skyhook carries the stiffening rows -c_st w_r (s - x_r), x_r its stroke low-passed at
    STROKE_RATE_HZ; on a stroke ramp v t the lag's steady offset is s - x_r = v T / g (x_r steps by g (s - x_r)
    = v T a sample), so the rate w_r (s - x_r) settles to v w_r T / g: v within the sampled lag's 13 % at 20 Hz
    and 500 Hz (w_r T / g = 1.131)."""
    from controllers.skyhook import STROKE_RATE_HZ, design_skyhook
    from controllers.stiffening import DAMPING_STIFFENING_DEFAULTS

    sky = design_skyhook(context)
    c_st = DAMPING_STIFFENING_DEFAULTS["stiffening_damping_n_s_per_m"]
    wr, T = 2 * math.pi * STROKE_RATE_HZ, 1.0 / RATE_HZ
    g = 1 - math.exp(-wr * T)
    c_s, d_s = sky.guard.stiffening_rows
    assert sky.stroke_rate_state == 1 and sky.stroke_rate_per_s == pytest.approx(wr, rel=1e-12)
    assert c_s.tolist() == pytest.approx([0.0, c_st * wr], rel=1e-12)
    assert d_s.tolist() == pytest.approx([0.0, -c_st * wr, 0.0], rel=1e-12)
    assert (sky.guard.params.stiffen_from_m, sky.guard.params.stiffen_to_m) == (0.015, 0.025)
    # the rate state on a ramp, through the controller's own state update (its a and b rows)
    v, x = 0.2, np.zeros(2)
    for k in range(400):
        y = np.array([0.0, v * k * T, 0.0])
        rate = wr * (y[1] - x[1])
        x = sky.a @ x + sky.b @ y
    assert rate == pytest.approx(v * wr * T / g, rel=1e-9)
    assert rate == pytest.approx(v, rel=0.14)
    force = float(c_s @ x + d_s @ np.array([0.0, v * 400 * T, 0.0]))
    assert force == pytest.approx(-c_st * wr * (v * 400 * T - x[1]), rel=1e-12)


def test_the_skyhooks_law_is_unchanged_by_its_stiffening_state(context):
    """The stroke-rate state has no gain on the law's force: with the guard off (no stiffening) and on, the
    skyhook's force is -c_sky v_est on the same seat accelerations, and without the damper it has one state."""
    from controllers.skyhook import design_skyhook

    plain = design_skyhook(context, stiffening_damping_n_s_per_m=0.0)
    assert plain.a.shape == (1, 1) and plain.guard.stiffening_rows is None
    sky = design_skyhook(context)
    assert sky.a.shape == (2, 2) and sky.c[0, 1] == 0.0 and sky.a[0, 0] == plain.a[0, 0]
    assert np.array_equal(sky.b[0], plain.b[0]) and np.array_equal(sky.d, plain.d)


def test_the_skyhooks_stiffening_options_are_refused_with_one_line(context):
    from controllers.skyhook import design_skyhook

    for options, message in ((dict(endstop_guard=False, stiffening_damping_n_s_per_m=500.0), "needs the end-stop guard"),
                             (dict(stiffening_damping_n_s_per_m=-1.0), "stiffening_damping_n_s_per_m"),
                             (dict(stiffening_from_m=0.03, stiffening_to_m=0.02), "must be above"),
                             (dict(stiffening_stroke_lf_weight=30.0), "unknown option")):
        with pytest.raises(InputError, match=message) as err:
            design_skyhook(context, **options)
        assert "\n" not in str(err.value)
    # the guard off and the damper at its default: no stiffening, no error
    assert design_skyhook(context, endstop_guard=False).guard is None


def test_the_skyhooks_c_export_equals_python_with_its_stiffening_on(tmp_path, context):
    """The default skyhook's C (double) against its Python step on 6 s in which the envelope passes the band."""
    if find_compiler() is None:
        pytest.skip("no C compiler")
    from controllers.skyhook import design_skyhook

    sky = design_skyhook(context)
    src = c_sources(sky, "double", force_limit_n=context.force_limit_n)
    assert "EG_ST_B" in src["seat_controller.c"]
    c_ctrl = CompiledController(compile_shared(src, tmp_path / "sky"))
    y = _measurements(sky, 3000, 7)
    sky.reset()
    c_ctrl.reset()
    ref = np.array([sky.step(row.copy()) for row in y])
    got = np.array([c_ctrl.step(list(row)) for row in y])
    assert np.max(np.abs(got - ref)) <= 1e-9 * max(1.0, float(np.max(np.abs(ref))))
