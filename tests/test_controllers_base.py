"""Tests of the controller interface and the linear controllers."""

from __future__ import annotations

import control
import numpy as np
import pytest

import controllers
from controllers import STATE, Controller, LinearController, StateFeedback, ZeroForce
from controllers.base import validate_measurement_names
from workbench.errors import InputError


def test_public_names():
    """The package exports its public API only: the contract, the controller classes, the factories, what a
    design is built from; every factory an entry point names is among them, and no internal is."""
    assert set(controllers.__all__) == {
        "STATE", "LinearLaw", "Controller", "SampledController", "LinearLawProvider", "SmallSignalProvider",
        "FallbackCounter", "CommandDeclarer", "Named", "Guarded", "declare_options",
        "LinearController", "StateFeedback", "ZeroForce", "Skyhook", "MpcController", "CasadiQpMpc",
        "CasadiNlpMpc", "OsqpMpc", "SemiActiveController",
        "design_passive", "design_skyhook", "design_lqr", "design_lqg", "design_mpc_casadi",
        "design_mpc_casadi_nlp", "design_mpc_osqp", "design_semi_skyhook", "design_semi_add",
        "design_semi_clipped_lqg", "design_semi_mpc",
        "DesignContext", "DesignModel", "CostWeights", "design_model", "fit_shaping_filter",
        "iso7096_shaping_filter", "shaping_filter_from_record", "front"}
    for name in controllers.__all__:
        assert hasattr(controllers, name), name
    assert STATE == "state"
    from importlib.metadata import entry_points
    for ep in entry_points(group="seat_workbench.controllers"):
        if ep.value.startswith("controllers."):
            assert ep.value.split(":")[1] in controllers.__all__, ep.value
            assert getattr(controllers, ep.value.split(":")[1]) is ep.load()
    # internals live in their modules, not in the package namespace
    for module, name in (("observer", "kalman_gain"), ("riccati", "lqr_gain"), ("mpc", "condense"),
                         ("filters", "weighting_filter"), ("observer", "ObserverDesign")):
        assert not hasattr(controllers, name), name
        assert hasattr(getattr(controllers, module), name)


def test_controller_is_abstract():
    with pytest.raises(TypeError):
        Controller()

    class Minimal(Controller):
        measurement_names = ("stroke",)

        def reset(self):
            pass

        def step(self, measurement):
            return 0.0

    c = Minimal()
    assert c.name == "Minimal" and c.sample_time_s is None


def test_linear_controller_runs_its_law():
    """step() is x+ = a x + b m, u = c x + d m; checked against hand iteration (exact)."""
    a = np.array([[0.5, 0.1], [0.0, 0.8]])
    b = np.array([[1.0, 0.0], [0.5, 2.0]])
    c = np.array([[1.0, -1.0]])
    d = np.array([[0.2, 0.0]])
    ctrl = LinearController(a, b, c, d, ("stroke", "stroke_vel"), 1e-3, initial_state=[1.0, 2.0])
    ms = np.random.default_rng(0).normal(size=(10, 2))
    x = np.array([1.0, 2.0])
    got = []
    ctrl.reset()
    for m in ms:
        got.append(ctrl.step(m))
    expect = []
    for m in ms:
        expect.append(float(c[0] @ x + d[0] @ m))
        x = a @ x + b @ m
    assert np.allclose(got, expect, rtol=1e-14, atol=0)
    ctrl.reset()
    assert ctrl.step(ms[0]) == got[0]
    assert ctrl.n_states == 2 and ctrl.n_measurements == 2


def test_from_statespace_uses_dt_and_input_names():
    sys = control.ss([[0.9]], [[1.0, 0.0]], [[2.0]], [[0.0, -3.0]], 0.002, inputs=["stroke", "stroke_vel"])
    ctrl = LinearController.from_statespace(sys)
    assert ctrl.measurement_names == ("stroke", "stroke_vel") and ctrl.sample_time_s == 0.002
    with pytest.raises(InputError, match="discrete-time"):
        LinearController.from_statespace(control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]]))


def test_state_feedback_and_zero_force():
    k = np.array([1.0, 2.0, 3.0])
    sf = StateFeedback(k)
    assert sf.measurement_names == (STATE,)
    assert sf.step(np.array([1.0, 1.0, 1.0])) == -6.0
    assert np.array_equal(sf.gain, k) and np.array_equal(sf.d, -k[None, :])
    z = ZeroForce()
    z.reset()
    assert z.step(np.zeros(0)) == 0.0 and z.measurement_names == ()


def test_step_is_linear_law_flag():
    """Overriding step() in a subclass turns the fast-path flag off unless re-declared."""
    assert LinearController.step_is_linear_law and StateFeedback.step_is_linear_law and ZeroForce.step_is_linear_law

    class Clipped(StateFeedback):
        def step(self, m):
            return max(-1.0, super().step(m))

    class Declared(StateFeedback):
        step_is_linear_law = True

        def step(self, m):
            return super().step(m)

    class Plain(StateFeedback):
        pass

    assert not Clipped.step_is_linear_law
    assert Declared.step_is_linear_law and Plain.step_is_linear_law


@pytest.mark.parametrize("kwargs, pattern", [
    (dict(a=[[1.0, 0.0]], b=[[1.0]], c=[[1.0]], d=[[1.0]]), "matrix a has shape"),
    (dict(a=[[1.0]], b=[[1.0, 2.0]], c=[[1.0]], d=[[1.0]]), "matrix b has shape"),
    (dict(a=[[np.nan]], b=[[1.0]], c=[[1.0]], d=[[1.0]]), "matrix a has a non-finite entry"),
    (dict(a=[[1.0]], b=[[1.0]], c=[[1.0]], d=[[1.0]], sample_time_s=0.0), "sample_time_s must be positive"),
    (dict(a=[[1.0]], b=[[1.0]], c=[[1.0]], d=[[1.0]], initial_state=[1.0, 2.0]), "initial_state"),
])
def test_linear_controller_validation(kwargs, pattern):
    with pytest.raises(InputError, match=pattern):
        LinearController(measurement_names=("stroke",), **kwargs)


def test_measurement_name_validation():
    with pytest.raises(InputError, match="not the string 'stroke'"):
        validate_measurement_names("stroke", "c")
    with pytest.raises(InputError, match="'stroke' is repeated"):
        validate_measurement_names(("stroke", "stroke"), "c")
    with pytest.raises(InputError, match="is not a non-empty string"):
        validate_measurement_names(("",), "c")
    with pytest.raises(InputError, match="StateFeedback: measurement name 3"):
        StateFeedback([1.0], (3,))
