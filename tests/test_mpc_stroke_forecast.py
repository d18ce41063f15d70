"""The MPC's ``stroke_forecast`` option: the stroke rows against a direct simulation of the design model.

``"model"`` predicts the stroke from the whole state; ``"floor-stops"`` from the state with the
floor's shaping-filter and drift states zeroed (the floor stops accelerating at this sample);
``"floor-stops-plan"`` (the force MPCs' default since issue 23's sixth pass) also takes the unconstrained plan's
answer to the floor's forecast out of the force.
Each is checked against the sampled design model stepped sample by sample (``x_{k+1} = Ad x_k + Bd u_k``),
the stroke read with the model's own output row: an independent computation of what ``condense`` builds with
its stacked prediction matrices.  The cost must not move (the unconstrained law stays the LQR's).
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from controllers.export.c_common import find_compiler
from controllers.export.c_mpc import CompiledMpc, compile_mpc, mpc_c_sources
from controllers.mpc import FLOOR_BLOCKS, STROKE_FORECASTS, floor_state_mask
from controllers.mpc_casadi import design_mpc_casadi, design_mpc_casadi_nlp
from controllers.mpc_osqp import design_mpc_osqp
from workbench.errors import InputError
from workbench.iso.excitation import iso7096_excitation
from workbench.seat.design_context import DesignContext
from workbench.simulation import SimulationSettings, simulate

from random_states import normal_state

HORIZON = 40
RATE_HZ = 500.0


@pytest.fixture(scope="module")
def ctx():
    return DesignContext(controller_rate_hz=RATE_HZ)


@pytest.fixture(scope="module")
def mpcs(ctx):
    return {f: design_mpc_osqp(ctx, horizon=HORIZON, stroke_forecast=f, endstop_guard=False)
            for f in STROKE_FORECASTS}


def _state(ctl, seed):
    """A random state with every block excited (floor, plant, filters, disturbances), scaled to 200 N of LQR force."""
    x = np.random.default_rng(seed).normal(size=ctl.design.model.n_states)
    return x * 200.0 / abs(ctl.design.gain[0] @ x)


def _strokes(ctl, x0, u_n):
    """Stroke at steps 1..N of the sampled design model from ``x0`` under forces ``u_n`` (N), one step at a time."""
    d = ctl.design.sampled
    crow, dfeed = ctl.design.model.row("stroke")
    assert dfeed == 0.0
    x, out = np.array(x0, dtype=float), []
    for u in u_n:
        x = d.ad @ x + d.bd[:, 0] * u
        out.append(crow @ x)
    return np.array(out)


def _lqr_plan(ctl, x0):
    """Forces (N) of the LQR closed loop on the design model from ``x0`` over the horizon: ``u_k = -K x_k``."""
    d, k = ctl.design.sampled, ctl.design.gain[0]
    x, out = np.array(x0, dtype=float), []
    for _ in range(HORIZON):
        u = -float(k @ x)
        out.append(u)
        x = d.ad @ x + d.bd[:, 0] * u
    return np.array(out)


def _rows(ctl, x0, u_n):
    """The QP's stroke rows ``G U + Gx X0`` in metres (the rows are divided by margin x limit; U in kN)."""
    qp, ctx_limit = ctl.qp, ctl.design.model.stroke_limit_m
    return (qp.g @ (u_n / 1000.0) + qp.gx @ x0) * ctl.options.stroke_margin * ctx_limit


def test_mask_zeroes_the_floor_blocks_only(mpcs):
    """The mask is 0 on the shaping filter and the drift (the blocks with only white noise in), 1 elsewhere;
    those blocks are closed under ``Ad`` (zero stays zero over the horizon)."""
    model = mpcs["model"].design.model
    mask = floor_state_mask(model)
    floor = np.zeros(model.n_states, dtype=bool)
    for name in FLOOR_BLOCKS:
        floor[model.blocks[name]] = True
    assert floor[model.blocks["filter"]].all() and floor.sum() == int((mask == 0).sum())
    assert np.array_equal(mask, (~floor).astype(float))
    ad, bd = mpcs["model"].design.sampled.ad, mpcs["model"].design.sampled.bd[:, 0]
    assert np.abs(ad[np.ix_(floor, ~floor)]).max() == 0.0 and np.abs(bd[floor]).max() == 0.0


@pytest.mark.parametrize("seed", [1, 2])
def test_rows_equal_a_direct_simulation(mpcs, seed):
    """Each forecast's rows equal the stepped design model's stroke to 1e-9 of the limit (round-off of 40
    products of a 47-state model), for a random state and a random plan."""
    rng = np.random.default_rng(100 + seed)
    u_n = rng.normal(scale=300.0, size=HORIZON)
    tol = 1e-9 * mpcs["model"].design.model.stroke_limit_m
    m = mpcs["model"]
    x0 = _state(m, seed)
    mask = floor_state_mask(m.design.model)
    assert _rows(m, x0, u_n) == pytest.approx(_strokes(m, x0, u_n), abs=tol)
    assert _rows(mpcs["floor-stops"], x0, u_n) == pytest.approx(_strokes(m, mask * x0, u_n), abs=tol)
    # floor-stops-plan: a still floor, and the plan less the LQR's answer to the floor's states.
    answer = _lqr_plan(m, (1.0 - mask) * x0)
    assert np.abs(answer).max() > 1.0  # the floor states do drive the plan: the subtraction is tested
    assert _rows(mpcs["floor-stops-plan"], x0, u_n) == pytest.approx(_strokes(m, mask * x0, u_n - answer), abs=tol)


def test_floor_stops_differs_from_the_model_forecast(mpcs):
    """A state with only the floor's filter excited: the model forecasts a stroke, floor-stops none."""
    m = mpcs["model"]
    x0 = np.zeros(m.design.model.n_states)
    x0[m.design.model.blocks["filter"]] = _state(m, 5)[m.design.model.blocks["filter"]]
    zero_u = np.zeros(HORIZON)
    assert np.abs(_rows(m, x0, zero_u)).max() > 1e-6
    assert np.abs(_rows(mpcs["floor-stops"], x0, zero_u)).max() == 0.0


def test_cost_and_unconstrained_law_unchanged(mpcs):
    """The Hessian and linear term are the model's whatever the forecast; far from every row the first move is
    the LQR's (1e-6 relative, as tests/test_controllers_mpc.py)."""
    ref = mpcs["model"].qp
    for f, m in mpcs.items():
        assert np.array_equal(m.qp.h, ref.h) and np.array_equal(m.qp.fx, ref.fx) and np.array_equal(m.qp.g, ref.g), f
    for f, m in mpcs.items():
        n_u = m.qp.h.shape[0] - 1
        k_free = -np.linalg.solve(m.qp.h[:n_u, :n_u], m.qp.fx[:n_u])
        x0 = _state(m, 7) * 0.05  # 10 N of LQR force
        plan = k_free @ x0
        assert np.abs(plan).max() < m.qp.u_max and np.abs(m.qp.g @ plan + m.qp.gx @ x0).max() < 1.0, f
        assert m.first_move(x0) == pytest.approx(-float(m.design.gain[0] @ x0), rel=1e-6), f


def test_defaults_are_floor_stops_plan_at_005_s():
    """The force MPCs' defaults: floor-stops-plan over ceil(0.05 s x rate) steps (25 at 500 Hz, 13 at 250 Hz;
    0.084 s from issue 23's sixth pass to its tenth); the default's rows are those of the option spelt out (the
    same QP to the bit)."""
    for rate_hz, steps in ((500.0, 25), (250.0, 13)):
        c = DesignContext(controller_rate_hz=rate_hz)
        for design in (design_mpc_osqp, design_mpc_casadi, design_mpc_casadi_nlp):
            m = design(c, endstop_guard=False)
            assert (m.options.horizon, m.options.stroke_forecast) == (steps, "floor-stops-plan"), design
        default = design_mpc_osqp(c, endstop_guard=False)
        spelt = design_mpc_osqp(c, horizon=steps, stroke_forecast="floor-stops-plan", endstop_guard=False)
        assert np.array_equal(default.qp.gx, spelt.qp.gx) and np.array_equal(default.qp.h, spelt.qp.h)


def test_unknown_forecast_is_refused(ctx):
    with pytest.raises(InputError, match="stroke_forecast.*'model', 'floor-stops'"):
        design_mpc_osqp(ctx, stroke_forecast="floor-stopped")


@pytest.mark.skipif(find_compiler() is None and not os.environ.get("CI"),
                    reason="no C compiler (CI installs one, so there it fails instead)")
def test_c_export_equals_python_with_floor_stops(tmp_path):
    """The option changes only the rows' state matrix Gx, which the C export writes as it is: the compiled MPC
    (double, guessed active sets then DAQP) equals the Python DAQP MPC to 1e-6 N on a 2.5x EM1 closed loop in
    which the floor-stops rows bind (as tests/test_export_mpc.py for the default forecast; 100 Hz, N = 25)."""
    if find_compiler() is None:
        pytest.fail("CI is set but no C compiler was found")
    ctx = DesignContext(controller_rate_hz=100.0)
    ex = iso7096_excitation("EM1", duration_s=5.0, fs_hz=100.0, seed=1)
    settings = SimulationSettings(controller_rate_hz=100.0)
    ref = design_mpc_casadi(ctx, horizon=25, stroke_forecast="floor-stops-plan", endstop_guard=False)
    r_py = simulate(ctx.plant(), ref, ex.time_s, 2.5 * ex.acc_mps2, settings)
    lib = compile_mpc(mpc_c_sources(ref, "double"), tmp_path, guess=True)
    ctl = CompiledMpc(lib, ref.measurement_names, ref.sample_time_s, "mpc-c-floor-stops")
    r_c = simulate(ctx.plant(), ctl, ex.time_s, 2.5 * ex.acc_mps2, settings)
    assert ctl.guess_count + ctl.qp_count >= 25  # the rows bind on >= 5 % of the 500 steps
    assert np.abs(r_c.channel("force") - r_py.channel("force")).max() <= 1e-6
    assert ctl.fallback_count == 0 and ref.fallback_count == 0


@pytest.mark.parametrize("forecast", ["floor-stops", "floor-stops-plan"])
def test_nlp_predicts_strokes_on_the_same_still_floor(forecast):
    """mpc-casadi-nlp builds its own stroke path: with floor-stops it starts from the masked state (-plan: with
    the plan's answer to the floor's states taken out of the path's force), so where the rows bind inside the
    travel (its end-stop law idle) its first move is the QP's (measured within 0.01 N; 0.05 N allowed for
    IPOPT's 1e-8 tolerance), and not the LQR's."""
    ctx = DesignContext(controller_rate_hz=100.0)
    qp = design_mpc_casadi(ctx, horizon=15, stroke_forecast=forecast, endstop_guard=False)
    nlp = design_mpc_casadi_nlp(ctx, horizon=15, stroke_forecast=forecast, endstop_guard=False)
    q, model = qp.qp, qp.design.model
    n_u = q.h.shape[0] - 1
    k_free = -np.linalg.solve(q.h[:n_u, :n_u], q.fx[:n_u])
    rng, checked = np.random.default_rng(4), 0
    for _ in range(8):
        # The floor accelerometer's lag state (floor_lead_s) is a reading's and the low-passed force
        # (force_hf_weight) the cost's: 0, and not drawn, so the draws are the states they were before them (a
        # draw of its own moved one point to 0.36 N).
        x = normal_state(rng, model)
        for name in ("force_disturbance", "sensor_bias", "stroke_lowpass", "monitor"):
            if name in model.blocks:
                x[model.blocks[name]] = 0.0
        x *= 1.3 / np.abs(q.g @ (k_free @ x) + q.gx @ x).max()  # the free plan 30 % past the rows' bound
        u_qp = qp.first_move(x)
        if abs(u_qp) > 0.99 * ctx.force_limit_n:
            continue  # the force bound decides: not this test's case
        assert abs(u_qp + float(qp.design.gain[0] @ x)) > 10.0
        assert nlp.first_move(x) == pytest.approx(u_qp, abs=0.05)
        checked += 1
    assert checked >= 2


@pytest.mark.parametrize("factory", [design_mpc_osqp, design_mpc_casadi])
def test_the_stroke_margin_is_one_behind_the_guard_and_095_without(ctx, factory):
    """The force MPCs' default ``stroke_margin`` is 1 with the end-stop guard (which stops 2 mm short itself)
    and 0.95 without; an explicit margin wins either way.  The rows are the stroke over ``margin x s_max``, so
    the guarded default's rows are 0.95 x those of an explicit 0.95 to rounding (same design otherwise)."""
    guarded = factory(ctx, horizon=HORIZON)
    bare = factory(ctx, horizon=HORIZON, endstop_guard=False)
    pinned = factory(ctx, horizon=HORIZON, stroke_margin=0.95)
    assert guarded.options.stroke_margin == 1.0
    assert bare.options.stroke_margin == 0.95
    assert pinned.options.stroke_margin == 0.95
    assert factory(ctx, horizon=HORIZON, endstop_guard=False, stroke_margin=0.8).options.stroke_margin == 0.8
    np.testing.assert_allclose(guarded.qp.g, 0.95 * pinned.qp.g, rtol=1e-12, atol=1e-15 * np.abs(pinned.qp.g).max())
    np.testing.assert_allclose(guarded.qp.gx, 0.95 * pinned.qp.gx, rtol=1e-12, atol=1e-15 * np.abs(pinned.qp.gx).max())
