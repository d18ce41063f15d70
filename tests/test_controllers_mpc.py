"""MPC (CasADi QP, CasADi NLP, OSQP): agreement with the LQR, with each other, limits, fallback."""

from __future__ import annotations

import numpy as np
import pytest

from controllers.lqg import design_lqg
from controllers.options import IDEAL_MODEL_OPTIONS
from controllers.mpc_casadi import design_mpc_casadi, design_mpc_casadi_nlp
from controllers.mpc_osqp import design_mpc_osqp
from workbench.errors import InputError
from workbench.iso.excitation import iso7096_excitation
from workbench.plugins import controller_factory, controller_names
from workbench.seat.design_context import DesignContext
from workbench.simulation import SimulationSettings, simulate
from workbench.simulation.interface import linear_law_of, small_signal_law_of

from random_states import normal_state

# horizon = 25 steps (0.25 s at 100 Hz), the default before issue 23 (now ACTIVE_HORIZON_S = 0.05 s, 5 steps):
# this file checks the constrained QP, which needs a horizon long enough for the constraints to bind in it.
OPTS = dict(stroke_weight=0.3, horizon=25)


@pytest.fixture(scope="module")
def ctx():
    return DesignContext()


@pytest.fixture(scope="module")
def mpcs(ctx):
    return design_mpc_casadi(ctx, endstop_guard=False, **OPTS), design_mpc_osqp(ctx, endstop_guard=False, **OPTS)


def _daqp_only(ctx):
    """mpc-casadi with DAQP on every constrained step (no guessed active set; the unconstrained shortcut
    stays): the reference the active-set answers are checked against."""
    from controllers.mpc_casadi import CasadiQpMpc
    m = design_mpc_casadi(ctx, endstop_guard=False, **OPTS)
    return CasadiQpMpc(m.design, m.qp, m.options, active_set_guess=False)


def _states(ctl, force_rms_n, count, seed):
    """Random filter states scaled so the LQR force is about ``force_rms_n``.

    The realism states (force disturbance, accelerometer biases, low-passed stroke, low-passed force) and the
    seat-weight cost filter (monitor) are
    left at zero: the LQR barely weighs some of them, so a random draw there scaled to 100 N of first move
    is a state no run reaches (seed 3: a plan beyond the force bound at step 2)."""
    rng = np.random.default_rng(seed)
    k = ctl.design.gain[0]
    blocks = ctl.design.model.blocks
    keep = np.ones(k.size, dtype=bool)
    for name in ("force_disturbance", "sensor_bias", "stroke_lowpass", "force_lowpass", "monitor"):
        if name in blocks:
            keep[blocks[name]] = False
    out = []
    for _ in range(count):
        # the blocks the defaults gained in issue 23's twenty-third pass take no draw (random_states)
        x = normal_state(rng, ctl.design.model) * keep
        out.append(x * force_rms_n / abs(k @ x))
    return out


def _record_first_moves(ctl):
    """Wrap ``ctl._solve`` so each call's (state, last force in kN, first move in kN) is kept; return the list."""
    seen = []
    solve = ctl._solve

    def recording(x0, up):
        ok, plan = solve(x0, up)
        seen.append((x0.copy(), up, plan[0]))
        return ok, plan

    ctl._solve = recording
    return seen


def test_entry_points(ctx):
    assert {"mpc-casadi", "mpc-casadi-nlp", "mpc-osqp"} <= set(controller_names())
    assert controller_factory("mpc-osqp") is design_mpc_osqp


def test_unconstrained_first_move_equals_lqr(mpcs):
    """No constraint active: the condensed QP's first move is the LQR's (terminal cost = DARE), 1e-6 relative.

    10 N of first move: with the seat weight, seed 1's random states scaled to 100 N have unconstrained
    plans reaching 1.4 kN and 3.5 x the stroke limit a few steps on, so the state is checked to leave
    every row inactive first."""
    for m in mpcs:
        qp = m.qp
        n_u = qp.h.shape[0] - 1
        k_free = -np.linalg.solve(qp.h[:n_u, :n_u], qp.fx[:n_u])
        for x0 in _states(m, 10.0, 5, 1):
            plan = k_free @ x0
            assert np.abs(plan).max() < qp.u_max and np.abs(qp.g @ plan + qp.gx @ x0).max() < 1.0
            u_lqr = float(-(m.design.gain[0] @ x0))
            assert m.first_move(x0) == pytest.approx(u_lqr, rel=1e-6), m.name


def test_osqp_unconstrained_steps_skip_the_solver(ctx):
    """OSQP MPC: a state whose unconstrained optimum meets every row is answered without OSQP, and
    exactly (first move = LQR to 1e-10 relative: round-off of a solve with cond ~1e4; the issue asks
    1e-6); a far larger state is not."""
    m = design_mpc_osqp(ctx, endstop_guard=False, **OPTS)
    for x0 in _states(m, 100.0, 5, 3):
        assert m.first_move(x0) == pytest.approx(float(-(m.design.gain[0] @ x0)), rel=1e-10)
    assert m.osqp_count == 0
    m.first_move(_states(m, 3000.0, 1, 2)[0])
    assert m.osqp_count == 1


def test_osqp_variables_agree(ctx, mpcs):
    """OSQP in z and in the unit-Hessian w = L'z: the same constrained first moves to 3 N (z: up to 2.2 N off
    DAQP measured, w: 0.4 N)."""
    from controllers.mpc_osqp import OsqpMpc
    w = mpcs[1]
    w = OsqpMpc(w.design, w.qp, w.options, active_set_guess=False)
    z = OsqpMpc(w.design, w.qp, w.options, unit_hessian=False, active_set_guess=False)
    for x0 in _states(w, 3000.0, 4, 5):
        assert z.first_move(x0) == pytest.approx(w.first_move(x0), abs=3.0)
    assert z.osqp_count == 4 and w.osqp_count == 4


def test_constrained_solutions_agree(ctx, mpcs):
    """Force bound and stroke slack active: DAQP (through CasADi) and OSQP agree to their tolerance (1e-5 kN).

    The DAQP side is now ``active_set_guess=False``: mpc-casadi's default tries the guessed active set
    first (as mpc-osqp does), which would compare the active-set solve with itself."""
    a, b = _daqp_only(ctx), mpcs[1]
    n_saturated = 0
    for x0 in _states(a, 3000.0, 6, 2):
        ua, ub = a.first_move(x0), b.first_move(x0)
        assert abs(ua) <= 1000.0 + 1e-6 and abs(ub) <= 1000.0 + 1e-6
        assert ua == pytest.approx(ub, abs=1e-2)
        n_saturated += abs(ua) > 999.999
    assert n_saturated >= 1  # the check did exercise an active force bound


def test_small_signal_law_is_the_lqg(ctx, mpcs):
    lqg = design_lqg(ctx, endstop_guard=False, stroke_weight=0.3).linear_law()
    law = mpcs[0].small_signal_law()
    for name in ("a", "b", "c", "d"):
        assert np.allclose(getattr(law, name), getattr(lqg, name), rtol=1e-12, atol=1e-12 * np.abs(getattr(lqg, name)).max())
    # The simulator's protocol reads the same law (not duck-typed in the runner).
    np.testing.assert_array_equal(small_signal_law_of(mpcs[0]).a, law.a)
    assert linear_law_of(mpcs[0]) is None


def test_design_and_predictions_are_declared_not_attached(ctx, mpcs):
    """lqg and the MPCs are built with their design; ``predicted`` is the design's, read through the class."""
    lqg = design_lqg(ctx, endstop_guard=False, stroke_weight=0.3)
    for ctl in (lqg, *mpcs):
        assert "predicted" not in vars(ctl)
        assert ctl.predicted is ctl.design.predicted
        assert ctl.predicted["stable"] and ctl.predicted["stroke"] > 0
    # An MPC's unconstrained loop is the LQG's: the same predicted stroke r.m.s., to round-off.
    assert mpcs[0].predicted["stroke"] == pytest.approx(lqg.predicted["stroke"], rel=1e-12)


def test_closed_loop_runs_match_and_respect_limits(ctx):
    """3 s of EM1 x4 with a 20 kN/s slew limit (x3 until the seat weight, whose design pushes less): limits hold, no fallback, and on every state of the
    CasADi run OSQP's first move agrees with DAQP's to 1 N (OSQP polished and KKT-checked, continued to
    1e-5 when the check fails: measured 0.41 N here, 0.31 N on 1200 states at 2x EM1; with the still-floor
    forecast 0.075 N, and one state whose ADMM stops at OSQP's iteration cap is answered by the active set its
    multipliers name: before that rescue it failed with 'the solver failed on this state')."""
    ex = iso7096_excitation("EM1", duration_s=3.0, fs_hz=100.0, seed=4)
    qp_mpc = design_mpc_casadi(ctx, endstop_guard=False, slew_limit_n_per_s=2e4, **OPTS)
    osqp_mpc = design_mpc_osqp(ctx, endstop_guard=False, slew_limit_n_per_s=2e4, **OPTS)
    seen = _record_first_moves(qp_mpc)
    r = simulate(ctx.plant(), qp_mpc, ex.time_s, 4.0 * ex.acc_mps2, SimulationSettings(controller_rate_hz=100.0))
    f = r.channel("force")
    assert np.all(np.isfinite(f)) and np.abs(f).max() <= 1000.0 + 1e-9
    assert np.abs(np.diff(f)).max() <= 2e4 * 0.01 + 1e-6
    assert qp_mpc.fallback_count == 0
    assert np.abs(f).max() > 300.0  # the run did push
    dev = [abs(osqp_mpc.first_move(x0, 1000.0 * up) - 1000.0 * u0) for x0, up, u0 in seen]
    assert max(dev) < 1.0
    n_active = sum(abs(u0) > 0.99 for _, _, u0 in seen) + sum(
        abs(u0 - up) > 0.199 for _, up, u0 in seen)
    assert n_active > 0  # constraints were active on some of the compared states


def test_fallback_applies_the_shifted_plan(ctx):
    m = design_mpc_osqp(ctx, endstop_guard=False, **OPTS)
    m.reset()
    y = np.array([0.5, 0.3, 0.002])
    u0 = m.step(y)
    plan = m._plan.copy()
    m._solve = lambda x0, up: (False, np.full(plan.size, np.nan))
    u1 = m.step(y)
    assert np.isfinite(u1) and u1 == pytest.approx(plan[1] * 1000.0, rel=1e-12)
    assert m.fallback_count == 1 and np.isfinite(u0)
    m.step(y)
    assert m.fallback_count == 2
    m.reset()
    assert m.fallback_count == 0


def test_nlp_variant_matches_qp_away_from_the_stops(ctx, mpcs):
    """Off the stops the NLP's prediction is the QP's: first moves agree to IPOPT's tolerance (1e-4)."""
    nlp = design_mpc_casadi_nlp(ctx, endstop_guard=False, **OPTS)
    for x0 in _states(nlp, 100.0, 2, 3):
        assert nlp.first_move(x0) == pytest.approx(mpcs[0].first_move(x0), rel=1e-4)


def test_nlp_variant_stays_nearer_the_stops_where_they_bind(ctx):
    """Where the end-stops bind, the NLP's prediction knows them and the QP's does not.

    EM1 x3 (seed 5; the record starts at full level), 0.7 s at 100 Hz, end-stops in the simulator
    (2e5 N/m, 2000 N s/m at the 50 mm limit, the law the NLP predicts with): the QP MPC, with the
    force at its 1 kN bound, goes 4.1 mm into the stop; the NLP 1.3 mm (measured).  Asserted: the
    stops did bind (the QP > 2 mm in), and the NLP goes at most half as deep, within the same force
    bound and without a fallback."""
    from workbench.simulation.elements import EndStop

    ex = iso7096_excitation("EM1", duration_s=3.0, fs_hz=100.0, seed=5)
    # The first 0.7 s (71 samples): over the first 101 the stroke is past the limit only at samples 63-69
    # (QP, deepest at 66) and 63-66 (NLP, deepest at 64), and both forces peak before 60 (measured), so the
    # depths and peak forces asserted are the very numbers of the 1 s run; the NLP's IPOPT solve is 0.07 s
    # a step.  The last sample is back inside the stops (asserted), so no contact is cut short.
    t, w = ex.time_s[:71], 3.0 * ex.acc_mps2[:71]
    lim = ctx.stroke_limit_m
    stops = (EndStop(stroke_limit_m=lim, stiffness_n_per_m=2e5, damping_n_s_per_m=2000.0),)
    depth, force = {}, {}
    # The ideal-model design (the realism defaults keep this run 2.5 mm inside the stops: nothing binds), on the
    # model's stroke forecast (the default before issue 23's sixth pass: with floor-stops-plan the QP stops 1.9 mm in,
    # the NLP 2.0 mm, measured; the rows see less of EM1's forecast and bind less, so this is not that test's case).
    fc = dict(endstop_guard=False, horizon=25, stroke_forecast="model", **IDEAL_MODEL_OPTIONS)
    nlp = design_mpc_casadi_nlp(ctx, **fc)
    for name, ctl in (("qp", design_mpc_casadi(ctx, **fc)), ("nlp", nlp)):
        r = simulate(ctx.plant(), ctl, t, w, SimulationSettings(controller_rate_hz=100.0), elements=stops)
        depth[name] = float(np.abs(r.channel("stroke")).max()) - lim
        force[name] = float(np.abs(r.channel("force")).max())
        assert abs(r.channel("stroke")[-1]) < lim, name
    assert depth["qp"] > 2e-3, depth
    assert depth["nlp"] < 0.5 * depth["qp"], depth
    assert force["nlp"] <= 1000.0 + 1e-9 and nlp.fallback_count == 0


@pytest.mark.parametrize("options, pattern", [
    # (horizon=10 at 100 Hz was refused as shorter than 0.25 s: since issue 23 the force MPCs take any horizon,
    # the DARE terminal cost making them the LQR beyond it; semi-mpc keeps the 0.25 s minimum)
    (dict(horizon=0), "positive integer"),
    (dict(horizon=2.5), "positive integer"),
    (dict(horizon=1000), "more than 500"),
    (dict(slew_limit_n_per_s=-1.0), "slew_limit_n_per_s"),
    (dict(stroke_penalty=0.0), "stroke_penalty"),
    (dict(stroke_weight=-0.1), "positive semidefinite"),
    (dict(warm=True), "unknown option"),
])
def test_bad_mpc_options(ctx, options, pattern):
    with pytest.raises(InputError, match=pattern):
        design_mpc_osqp(ctx, endstop_guard=False, **options)


def test_bad_solver_and_rate(ctx):
    with pytest.raises(InputError, match="not available"):
        design_mpc_casadi(ctx, endstop_guard=False, solver="nosuch")
    with pytest.raises(InputError, match="controller_rate_hz"):
        DesignContext(controller_rate_hz=-5.0)


@pytest.mark.parametrize("forecast, tol_n", [("model", 1e-6), ("floor-stops-plan", 1e-2)])
def test_osqp_active_set_answers_are_daqps(ctx, forecast, tol_n):
    """The reduced KKT solves on a guessed active set (the last step's, shifted, repaired) answer the
    constrained steps of a closed loop without OSQP, and exactly: on 4 s of EM1 x3 (seed 4, 100 Hz, no slew
    limit) the first moves equal DAQP's to 1e-6 N on the model's stroke forecast (measured 1.3e-11 N, no OSQP
    step; both solvers are exact on the active set, so only round-off at cond(H) ~ 1e4 in kN separates them).
    On floor-stops-plan (the default since issue 23's sixth pass) 7 of 185 constrained steps go to OSQP, whose
    answer is exact to its tolerance (``eps_refine`` 1e-5 on kN: 0.01 N; measured 3.9e-4 N, one step at the
    force bound with the slack active)."""
    ex = iso7096_excitation("EM1", duration_s=4.0, fs_hz=100.0, seed=4)
    opts = {**OPTS, "stroke_forecast": forecast}
    from controllers.mpc_casadi import CasadiQpMpc
    ref = design_mpc_casadi(ctx, endstop_guard=False, **opts)
    qp_mpc = CasadiQpMpc(ref.design, ref.qp, ref.options, active_set_guess=False)  # DAQP itself (as _daqp_only)
    seen = _record_first_moves(qp_mpc)
    simulate(ctx.plant(), qp_mpc, ex.time_s, 3.0 * ex.acc_mps2, SimulationSettings(controller_rate_hz=100.0))
    m = design_mpc_osqp(ctx, endstop_guard=False, **opts)
    dev = np.array([abs(m.first_move(x0, 1000.0 * up) - 1000.0 * u0) for x0, up, u0 in seen])
    assert m.active_set_count >= 20  # the run was constrained
    assert m.osqp_count <= 0.1 * m.active_set_count
    assert dev.max() < tol_n


def test_osqp_wrong_active_set_guesses_are_rejected_or_repaired(ctx):
    """Whatever the guess, an answer the active-set search accepts is the QP's solution: from random
    guesses (1-4 random rows at random bounds) on 8 constrained states, every accepted plan's first move
    equals DAQP's to 1e-6 N (7 of 40 guesses accepted after repairs, 4.5e-13 N off; the rest rejected),
    and a reset controller's own first move (free start, repairs, OSQP if they fail) to 1e-2 N, the
    tolerance of the OSQP path (measured 1.1e-11 N: the repairs found all 8)."""
    qp_mpc = _daqp_only(ctx)  # DAQP itself, not mpc-casadi's own guessed active set
    m = design_mpc_osqp(ctx, endstop_guard=False, **OPTS)
    rng = np.random.default_rng(8)
    rows = m._a.shape[0]
    accepted = rejected = 0
    for x0 in _states(m, 1500.0, 8, 6):
        v_unc = m._v(m._v_x, m._v_0, x0, 0.0)
        ref = qp_mpc.first_move(x0)
        for _ in range(5):
            idx = rng.choice(2 * rows, size=int(rng.integers(1, 5)), replace=False)
            idx = idx[m._finite2[idx]]
            hit = m._active_set_search(idx, v_unc)
            if hit is None:
                rejected += 1
                continue
            accepted += 1
            assert 1000.0 * m._accept(x0, *hit)[0] == pytest.approx(ref, abs=1e-6)
        m.reset()
        assert m.first_move(x0) == pytest.approx(ref, abs=1e-2)
    assert accepted > 0 and rejected > 0  # both branches were exercised


def test_casadi_guessed_active_set_is_daqps_closed_loop(ctx):
    """mpc-casadi's default step (the shortcut, then the guessed active set, then DAQP) gives DAQP's forces:
    4 s of EM1 x3 (seed 4, 100 Hz, N = 25, no guard), the same closed loop run with DAQP on every constrained
    step, forces equal to 1e-6 N (measured 8e-11 N: both are the QP's solution, exact on its active set; only
    round-off at cond(H) ~ 1e4 in kN separates them), and the guess answered most of the constrained steps
    (measured all 229: DAQP ran on none) so that DAQP ran on at most a tenth as many."""
    ex = iso7096_excitation("EM1", duration_s=4.0, fs_hz=100.0, seed=4)
    st = SimulationSettings(controller_rate_hz=100.0)
    guess = design_mpc_casadi(ctx, endstop_guard=False, **OPTS)
    ref = _daqp_only(ctx)
    fg = np.asarray(simulate(ctx.plant(), guess, ex.time_s, 3.0 * ex.acc_mps2, st).channels["force"])
    fr = np.asarray(simulate(ctx.plant(), ref, ex.time_s, 3.0 * ex.acc_mps2, st).channels["force"])
    assert ref.qp_count >= 20 and ref.active_set_count == 0  # the run was constrained
    assert guess.active_set_count >= 0.9 * ref.qp_count and guess.qp_count <= 0.1 * ref.qp_count
    assert guess.fallback_count == ref.fallback_count == 0
    assert np.abs(fg - fr).max() < 1e-6
