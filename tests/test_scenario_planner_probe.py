"""benchmarks/scenario_planner_probe.py: the plan over the floor's futures (a probe, docs/controllers.md, twentieth pass).

Checks:
- on a still floor every kind of future gives no force (the cost's minimum is at rest);
- the half-sine forecast: nothing below ``a_on``, a run's forecast lobes weighted to one and the fitted
  half-sine ahead of a half-sine run, a still floor once the run is over;
- bad input is refused with one line and exit status 2.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from workbench.study.cases import Design
from workbench.study.occupants import resolve_occupants
from workbench.study.runner import design_controller
from workbench.study.schema import ControllerSpec, load_study
from workbench.study.setup import study_setup

from repo_scripts import ROOT, script_module


def _probe():
    return script_module("benchmarks/scenario_planner_probe.py", register=True)  # its dataclass needs sys.modules


@pytest.fixture(scope="module")
def made():
    probe = _probe()
    spec = load_study(ROOT / "studies" / "shocks.toml")
    spec = dataclasses.replace(spec, duration_s=2.0, front_points=0, truths=spec.truths[:1])
    setup = study_setup(spec)
    occ = next(o for o in resolve_occupants(spec.occupants, spec.axis, spec.folder, spec.path) if o.nominal)
    inp = spec.inputs[1]
    cs = ControllerSpec(name="plan", family="mpc-osqp", options={"floor_lead_s": 0.0})  # as the probe designs it
    base, _ = design_controller(setup, Design((cs.name, occ.name, inp.name), cs, occ, inp))
    weighting, _ = setup.weighting()

    def planner(futures, records=(), law=None, **kw):
        settings = probe.PlannerSettings(horizon_s=0.1, futures=futures, **kw)
        return probe.ScenarioPlanner(base, settings, setup.controller_rate_hz, weighting,
                                     float(setup.stroke_limit_m), float(setup.force_limit_n), records=records,
                                     passive_vdv4=[1.0] * len(records), law=law)

    def lqg(**options):
        ls = ControllerSpec(name="lqg", family="lqg", options={"floor_lead_s": 0.0, **options})
        return design_controller(setup, Design((ls.name, occ.name, inp.name), ls, occ, inp))[0]
    planner.lqg = lqg
    return probe, planner, base


@pytest.mark.parametrize("futures", ["still", "half-sines", "oracle", "own", "mirror"])
def test_a_still_floor_gets_no_force(made, futures):
    probe, planner, base = made
    still = np.zeros(400)
    p = planner(futures, records=[still, still] if futures in ("oracle", "own") else ())
    meas = np.zeros(len(base.measurement_names))
    forces = [p.step(meas) for _ in range(20)]
    assert np.max(np.abs(forces)) < 1e-6      # N: the cost's minimum is the seat at rest


def test_the_half_sine_forecast_follows_the_run(made):
    probe, planner, base = made
    p = planner("half-sines", a_on_mps2=0.1)
    assert not p._half_sines(0.05)[0][0].any()   # below a_on: a still floor
    fs, amp = 500.0, 5.0
    tau = (np.arange(20) + 0.5) / fs
    length = tau[-1] + 0.05          # one of the forecast lengths: the run so far + 50 ms
    for a in amp * np.sin(np.pi * tau / length):
        futures, weights, shared, scale = p._half_sines(float(a))
    assert shared == 1 and abs(sum(weights) - 1.0) < 1e-12 and len(futures) == len(weights)
    # that half-sine fits exactly: one forecast goes on with it (next sample, and zero once it has ended)
    ahead = tau[-1] + np.arange(1, futures[0].size + 1) / fs
    exact = np.where(ahead < length, amp * np.sin(np.pi * ahead / length), 0.0)
    assert min(np.max(np.abs(f - exact)) for f in futures) < 1e-9
    for a in (amp * 0.5, 0.02):          # the run falls below a_on: the lobe is over
        futures, weights, shared, _ = p._half_sines(a)
    assert len(futures) == 1 and not futures[0].any()


@pytest.mark.parametrize("argv, match", [(["--truth", "rig"], "no truth 'rig'"),
                                          (["--input", "nowhere"], "the study has no input 'nowhere'"),
                                          (["--horizon", "0"], "--horizon, --dv0, --a-on and --margin must be positive"),
                                          (["--a2", "-1"], "--a2, --hold, --lqr and --dv-growth not negative"),
                                          (["--hybrid"], "--hybrid needs --futures half-sines"),
                                          (["--around-lqg", "1", "--lqr", "1"], "--around-lqg takes a price"),
                                          (["--normalise"], "--normalise needs --futures half-sines or mirror"),
                                          (["--guarded"], "--guarded and --stiff need --around-lqg"),
                                          (["--around-lqg", "1", "--stiff-blend"], "--stiff-blend needs --guarded"),
                                          (["--study", "/nonexistent/study.toml"], "study.toml")])
def test_bad_input_is_refused_with_one_line(argv, match, capsys):
    assert _probe().main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and match in err and "\n" not in err


def test_the_mirror_forecast_reflects_the_run_about_its_peak(made):
    # The nineteenth pass's forecast: a run of 3, 4, 5, 4 m/s^2 (peak at its third sample) still has one
    # sample to come, 3; the bump's scenario then gives the whole lobe 3, 4, 5, 4, 3 back.
    probe, planner, base = made
    p = planner("mirror")
    for a in (3.0, 4.0, 5.0, 4.0):
        (pulse, bump), weights, shared, _ = p._mirror(a)
    assert pulse[0] == 3.0 and not pulse[1:].any() and weights == [0.5, 0.5] and shared == 1
    np.testing.assert_array_equal(bump[:6], [3.0, -3.0, -4.0, -5.0, -4.0, -3.0])
    assert not bump[6:].any()
    assert len(p._mirror(1.0)[0]) == 1           # below 2 m/s^2: a still floor


def _dense_cost(p, x0, futures, weights, shared, z):
    """The probe's cost written out scenario by scenario on the stacked unknowns ``[z0 (shared), Z_1, ..., Z_S]``,
    independently of the planner's arrow-structured Newton (its matrices only)."""
    nb, S = p.nb, len(futures)
    k = nb if S == 1 else shared
    cfg, T = p.cfg, p.sample_time_s
    f = 0.5 * 1e-7 * z @ z
    for s in range(S):
        y = np.concatenate([z[:k], z[k + s * (nb - k):k + (s + 1) * (nb - k)]])
        a = p.ow @ p.xw + p.sx_a @ x0 + p.sw_a @ futures[s] + p.su_a @ y
        f += weights[s] * T * np.sum(a ** 4)
        st = p.sx_s @ x0 + p.sw_s @ futures[s] + p.su_s @ y
        over = np.maximum(np.abs(st) - cfg.margin_m, 0.0)
        f += weights[s] * cfg.stroke_price / p.L ** 2 * over @ over
        v = p.vx @ x0 + p.vw @ futures[s] + p.vu @ y
        f += weights[s] * cfg.velocity_price * v * v
        beyond = np.maximum(np.abs(y) - p.F, 0.0)
        f += 1e-2 * beyond @ beyond
    return f


def test_the_plan_is_the_costs_minimum(made):
    # Three futures sharing two blocks: the arrow-structured Newton's plan against an independent solve (scipy's
    # BFGS on the cost written out), on a push that takes the stroke past the margin in one scenario.
    from scipy.optimize import minimize
    probe, planner, base = made
    p = planner("still")
    rng = np.random.default_rng(3)
    n = p.sx_a.shape[1]
    x0 = np.zeros(n)
    t = np.arange(p.N) / 500.0
    futures = [8.0 * np.sin(np.pi * t / 0.08) * (t < 0.08), 4.0 * np.sin(np.pi * t / 0.2) * (t < 0.2),
               rng.normal(0.0, 1.0, p.N)]
    weights, shared = [0.5, 0.3, 0.2], 2
    first = p._plan(x0, futures, weights, shared, [1.0, 1.0, 1.0])
    z0, Z = p.z
    z = np.concatenate([z0, Z.ravel()])
    f_plan = _dense_cost(p, x0, futures, weights, shared, z)
    ref = minimize(lambda q: _dense_cost(p, x0, futures, weights, shared, q), np.zeros(z.size), method="BFGS",
                   options={"gtol": 1e-12, "maxiter": 20000})
    assert f_plan <= ref.fun * (1 + 1e-6)                  # no worse than the independent optimum
    assert abs(first - ref.x[0]) < 1e-3 * max(1.0, np.max(np.abs(ref.x)))   # N: the same first move
    assert abs(first) > 1.0                                 # a real push: the plan acts


def test_the_passive_normalisation_scales_with_the_fourth_power(made):
    probe, planner, base = made
    p = planner("half-sines", normalise=True)
    futures = [np.sin(np.arange(p.N) / 20.0), np.zeros(p.N)]
    p.run = [1.0, 2.0, 3.0]
    s1 = p._scales(futures)
    p.run = [2.0, 4.0, 6.0]
    s2 = p._scales([2 * f for f in futures])
    assert abs(s2[0] / s1[0] - 16.0) < 1e-9 and abs(s2[1] / s1[1] - 16.0) < 1e-9   # a linear seat, a 4th power
    assert planner("half-sines")._scales(futures) == [1.0, 1.0]                    # off: every divisor 1
    # unweighted, the passive seat ends up moving with the floor: a floor velocity step of T m/s (a unit
    # acceleration impulse) gives the seat T m/s, so the impulse response sums to 1 (1.5 s, the seat settled)
    q = planner("half-sines", normalise=True, weighted=False)
    assert abs(np.sum(q.passive_impulse) - 1.0) < 0.02


def test_around_the_lqg_with_a_dear_deviation_is_the_lqgs_own_law(made):
    # The plan around the LQG steps the LQG's compensator itself (its matrices, the force applied told through
    # its anti-windup gain); with a deviation priced out of reach it is the LQG without its guard, which the
    # library steps independently (endstop_guard = false), to 1e-6 N on random measurements.
    probe, planner, base = made
    law, bare = planner.lqg(), planner.lqg(endstop_guard=False)
    p = planner("still", law=law, deviation_price=1e9, terminal_mps2=1.0)
    bare.reset()
    rng = np.random.default_rng(7)
    names = list(base.measurement_names)
    scale = {"floor_acc": 1.0, "seat_acc": 0.5, "stroke": 0.005}
    forces = []
    for _ in range(60):
        meas = np.array([rng.normal(0.0, scale.get(n, 0.1)) for n in names])
        u = p.step(meas)
        ref = bare.step(meas[[names.index(n) for n in bare.measurement_names]])
        assert abs(u - ref) < 1e-6 * max(1.0, abs(ref))
        forces.append(ref)
    assert np.max(np.abs(forces)) > 10.0      # N: the law acts on these measurements, so the match means something


def test_around_the_guarded_lqg_is_the_lqg_itself(made):
    # --guarded: the LQG's own guard and stiffening act on the planned force; with the deviation priced out of
    # reach that is the default LQG as the library steps it (its guard, its stiffening), to 1e-6 N.
    probe, planner, base = made
    law, ref_law = planner.lqg(), planner.lqg()
    p = planner("still", law=law, deviation_price=1e9, terminal_mps2=1.0, guarded=True)
    ref_law.reset()
    rng = np.random.default_rng(11)
    names = list(base.measurement_names)
    scale = {"floor_acc": 1.0, "seat_acc": 0.5, "stroke": 0.02}
    gaps, forces = [], []
    for k in range(80):
        meas = np.array([rng.normal(0.0, scale.get(n, 0.1)) for n in names])
        meas[names.index("stroke")] = 0.047 * np.sin(k / 6.0)      # near the stops: the guard acts
        u = p.step(meas)
        ref = ref_law.step(meas[[names.index(n) for n in ref_law.measurement_names]])
        gaps.append(abs(u - ref))
        forces.append(ref)
    assert max(gaps) < 1e-6 * max(1.0, max(abs(f) for f in forces))
    assert ref_law.guard.active_steps > 0          # the guard changed the force on some samples
