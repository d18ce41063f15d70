"""benchmarks/scenario_planner_probe.py: the plan over the floor's futures (a probe, docs/controllers.md, twentieth pass).

Checks:
- on a still floor every kind of future gives no force (the cost's minimum is at rest);
- the half-sine forecast: nothing below ``a_on``, a run's forecast lobes weighted to one and the fitted
  half-sine ahead of a half-sine run, a still floor once the run is over;
- bad input is refused with one line and exit status 2.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from workbench.study.cases import Design
from workbench.study.occupants import resolve_occupants
from workbench.study.runner import design_controller
from workbench.study.schema import ControllerSpec, load_study
from workbench.study.setup import study_setup

ROOT = Path(__file__).resolve().parents[1]


def _probe():
    spec = importlib.util.spec_from_file_location("scenario_planner_probe", ROOT / "benchmarks" /
                                                  "scenario_planner_probe.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module      # its dataclass looks its module up there
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def made():
    probe = _probe()
    spec = load_study(ROOT / "studies" / "shocks.toml")
    spec = dataclasses.replace(spec, duration_s=2.0, front_points=0, truths=spec.truths[:1])
    setup = study_setup(spec)
    occ = next(o for o in resolve_occupants(spec.occupants, spec.axis, spec.folder, spec.path) if o.nominal)
    inp = spec.inputs[1]
    cs = ControllerSpec(name="plan", family="mpc-osqp", options={})
    base, _ = design_controller(setup, Design((cs.name, occ.name, inp.name), cs, occ, inp))
    weighting, _ = setup.weighting()

    def planner(futures, records=(), **kw):
        settings = probe.PlannerSettings(horizon_s=0.1, futures=futures, **kw)
        return probe.ScenarioPlanner(base, settings, setup.controller_rate_hz, weighting,
                                     float(setup.stroke_limit_m), float(setup.force_limit_n), records=records,
                                     passive_vdv4=[1.0] * len(records))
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
                                          (["--input", "shock-ride"], "no bump, pothole or shock input"),
                                          (["--horizon", "0"], "--horizon, --dv0 and --a-on must be positive"),
                                          (["--a2", "-1"], "--a2, --hold, --lqr and --dv-growth not negative"),
                                          (["--hybrid"], "--hybrid needs --futures half-sines"),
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
