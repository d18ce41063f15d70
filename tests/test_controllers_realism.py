"""The model-based controllers on a realistic seat: force disturbance, sensor bias, saturation, lag.

Designed on the nominal model (default seat, fitted occupant, 500 Hz, the
default options) and run on the virtual rig's engine
(:func:`workbench.rig.truth.run_truth`), which clips the delivered force.  The
ideal-model options (:data:`controllers.options.IDEAL_MODEL_OPTIONS`, the
defaults before the realism issue) are run too, so each test can fail.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from workbench.rig.truth import run_truth, truth_model
from workbench.seat.actuator import DelayedActuator
from workbench.seat.design_context import DesignContext
from workbench.simulation.interface import LinearLaw, law_saturates
from workbench.study.occupants import _scaled

from controllers.lqg import design_lqg
from controllers.margins import loop_margins
from controllers.options import IDEAL_MODEL_OPTIONS
from truth_reference import default_rig

RATE_HZ = 500.0


@pytest.fixture(scope="module")
def ctx():
    return DesignContext(controller_rate_hz=RATE_HZ)


@pytest.fixture(scope="module")
def lqg(ctx):
    return design_lqg(ctx, endstop_guard=False)


@pytest.fixture(scope="module")
def lqg_ideal_model(ctx):
    return design_lqg(ctx, endstop_guard=False, **IDEAL_MODEL_OPTIONS)


@pytest.fixture(scope="module")
def rig():
    return default_rig(RATE_HZ)


class _ConstantFrameForce:
    """A constant 40 N upward force on the seat frame (duck-types a nonlinear rig effect)."""

    name = "constant-force"
    is_nonlinear = True

    def frame_force_n(self, stroke_m, stroke_vel_mps):
        return 40.0


def _run(rig, controller, n, effects=(), sensor=None):
    model = truth_model(rig, [], 1.0)
    run = run_truth(model, rig, list(effects), controller, np.zeros(n), RATE_HZ, 1, sensor, 1000.0)
    assert run.divergence is None
    return run.stroke, run.force_cmd


def test_constant_force_disturbance_is_rejected(rig, lqg, lqg_ideal_model):
    """40 N on the frame, no floor motion, 10 s: the default LQG's stroke settles at 1.7 mm (the passive
    seat: 40 N / 6662 N/m = 6.0 mm) with a 2.7 mm peak; the ideal-model LQG, which cancels the spring and
    has no disturbance state, first runs to 174 mm before the stops would."""
    stroke, _ = _run(rig, lqg, 5000, [_ConstantFrameForce()])
    assert abs(stroke[-500:].mean()) <= 3e-3
    assert np.abs(stroke).max() <= 5e-3
    stroke_old, _ = _run(rig, lqg_ideal_model, 5000, [_ConstantFrameForce()])
    assert np.abs(stroke_old).max() >= 0.05


def test_accelerometer_bias_keeps_stroke_centred(rig, lqg, lqg_ideal_model):
    """+0.02 m/s^2 on floor_acc, -0.02 on seat_acc (opposite signs: the worst case for a law that integrates
    their difference), no floor motion, 30 s: the default LQG's stroke stays within 0.94 mm (bound 2 mm);
    without bias states the ideal-model LQG moves the seat by 11.6 mm (bound >= 5 mm)."""
    n = 15000
    sensor = {"floor_acc": np.full(n, 0.02), "seat_acc": np.full(n, -0.02), "stroke": np.zeros(n)}
    stroke, _ = _run(rig, lqg, n, sensor=sensor)
    assert np.abs(stroke).max() <= 2e-3
    stroke_old, _ = _run(rig, lqg_ideal_model, n, sensor=sensor)
    assert np.abs(stroke_old).max() >= 5e-3


def test_antiwindup_law_equals_numpy_reference(lqg):
    """The exported law ``u = C x + D y; cmd = clip(u); x <- A x + B y + E (cmd - u)`` and ``step()`` equal
    the Kalman filter + LQR written out with the clipped force fed back, on measurements large enough that
    a fifth of the commands saturate (measured 20 %) (to 1e-9 of the 1000 N limit)."""
    d = lqg.design
    ad, bd, k, l, cm, dm = d.sampled.ad, d.sampled.bd[:, 0], d.gain[0], d.filter_gain, d.cm, d.dm[:, 0]
    rng = np.random.default_rng(3)
    n = 600
    ys = np.column_stack([3.0 * rng.standard_normal(n), 3.0 * rng.standard_normal(n),
                          np.cumsum(2e-3 * rng.standard_normal(n))])
    x_pred, u_prev, ref = np.zeros(ad.shape[0]), 0.0, np.zeros(n)
    for i, y in enumerate(ys):
        x = x_pred + l @ (y - cm @ x_pred - dm * u_prev)
        cmd = float(np.clip(-k @ x, -1000.0, 1000.0))
        x_pred, u_prev, ref[i] = ad @ x + bd * cmd, cmd, cmd
    law = lqg.linear_law()
    assert law.force_limit_n == 1000.0
    xc, exported = law.initial_state.copy(), np.zeros(n)
    for i, y in enumerate(ys):
        u = float(law.c[0] @ xc + law.d[0] @ y)
        exported[i] = np.clip(u, -law.force_limit_n, law.force_limit_n)
        xc = law.a @ xc + law.b @ y + law.antiwindup * (exported[i] - u)
    lqg.reset()
    stepped = np.array([lqg.step(y) for y in ys])
    assert np.mean(np.abs(ref) >= 1000.0) > 0.15
    assert np.max(np.abs(exported - ref)) <= 1e-6
    assert np.max(np.abs(stepped - ref)) <= 1e-6


def test_law_saturates_flags_commands_beyond_the_limit():
    law = LinearLaw(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.ones((1, 1)), np.zeros(0), 1000.0)
    assert not law_saturates(law, [0.0, -1000.0, 999.9])
    assert law_saturates(law, [0.0, 1000.1])
    unlimited = dataclasses.replace(law, force_limit_n=np.inf)
    assert not law_saturates(unlimited, [1e9])


def test_delay_margin_and_unmodelled_actuators(ctx, lqg, lqg_ideal_model):
    """Loop broken at the force command, 500 Hz: the default LQG's delay margin is 5.8 ms (PM 83 deg at the
    40 Hz crossover; bound 5 ms) with no phase crossover below |L| = 1 (never conditionally stable, so a
    saturating actuator's drop in gain cannot destabilise it).  With an actuator it was not told about --
    20 Hz + 5 ms or 10 Hz + 10 ms (3rd-order Pade), on the 55, 75 and 100 kg occupants -- the loop is stable
    with at least 3.3 ms of delay margin left (bound 2 ms).  The ideal-model LQG is conditionally stable:
    a gain margin of 0.947 (< 1) at a phase crossover near 1 Hz."""
    m = loop_margins(ctx.plant(), lqg.linear_law(), lqg.measurement_names, RATE_HZ)
    assert m["stable"] and m["delay_margin_s"] >= 5e-3
    assert all(g > 1.0 for g in m["gain_margins"])
    for act in (DelayedActuator(bandwidth_hz=20.0, delay_s=0.005), DelayedActuator(bandwidth_hz=10.0, delay_s=0.01)):
        for mass in (55.2, 75.0, 100.0):
            plant = dataclasses.replace(ctx, human=_scaled(ctx.human, mass / ctx.human.total_mass_kg, None),
                                        actuator=act).plant()
            r = loop_margins(plant, lqg.linear_law(), lqg.measurement_names, RATE_HZ, n_points=1500)
            assert r["stable"] and r["delay_margin_s"] >= 2e-3, (act, mass, r)
    old = loop_margins(ctx.plant(), lqg_ideal_model.linear_law(), lqg_ideal_model.measurement_names, RATE_HZ)
    assert min(old["gain_margins"]) < 1.0


def test_design_on_a_lagging_actuator_with_its_sensor_noise(ctx):
    """``design_on``: a context whose actuator is the truth's linear part (20 Hz + 5 ms) and the truth's
    sensor noise designs a stable loop on that plant, whose controller reads the same sensors, with a
    delay margin left of at least 2 ms beyond the 5 ms it models (measured 2.4 ms with the default
    ``seat_weight = 100``; 4.7 ms with the head-only cost, 5.3 ms at ``seat_weight = 30``: the seat weight
    buys its shock and EM1 figures with this design's margin, while the default design on the nominal
    model gains margin, 5.8 -> 13.5 ms, docs/controllers.md "Shocks")."""
    truth = dataclasses.replace(ctx, actuator=DelayedActuator(bandwidth_hz=20.0, delay_s=0.005))
    ctl = design_lqg(truth, endstop_guard=False, seat_noise_mps2=0.05, floor_noise_mps2=0.02, stroke_noise_m=1e-4)
    assert ctl.predicted["stable"]
    assert ctl.design.model.context.actuator == truth.actuator
    r = loop_margins(truth.plant(), ctl.linear_law(), ctl.measurement_names, RATE_HZ)
    assert r["stable"] and r["delay_margin_s"] >= 2e-3


def test_design_model_realism_states(ctx):
    """The force disturbance acts on the plant exactly as the force does; the accelerometer biases enter
    their two measurement rows only (no plant, cost or other output row sees them)."""
    from controllers.design_model import design_model

    m = design_model(ctx, force_disturbance_n=20.0, sensor_bias_mps2=0.05, stroke_lowpass_hz=0.3,
                     force_highpass_hz=10.0)
    sp, i_d = m.blocks["plant"], m.blocks["force_disturbance"].start
    # Same column up to the balancing scale of the disturbance state.
    col, bf = m.a[sp, i_d], m.b_force[sp, 0]
    scale = (col @ bf) / (bf @ bf)
    assert scale > 0
    np.testing.assert_allclose(col, scale * bf, rtol=0, atol=1e-12 * np.abs(col).max())
    bias = m.blocks["sensor_bias"]
    assert not np.any(m.a[:bias.start, bias]) and not np.any(m.a[bias.stop:, bias])
    for name, (c, _) in m.rows.items():
        seen = np.flatnonzero(c[bias])
        expected = {"floor_acc": [0], "floor_acc_bias": [0], "seat_acc": [1], "seat_acc_bias": [1]}.get(name, [])
        assert list(seen) == expected, name
    c_hf, d_hf = m.row("force_hf")
    assert d_hf == 1.0 and c_hf[m.blocks["force_lowpass"]].item() < 0
