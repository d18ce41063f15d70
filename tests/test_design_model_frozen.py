"""design_model() built by named interconnection builds today's matrices: every design model the shipped families
build (ideal and realistic contexts, with and without actuator lag and delay, fore-aft, semi-active, each family's
options: broadband, emphasis, drift, disturbance, bias, low-/high-pass and monitor states) and a few more, against
the frozen copy of the index-arithmetic function (tests/legacy_design_model.py), to 1e-12."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest

import controllers.options
from controllers.design_model import design_model
from controllers.filters import fit_shaping_filter
from legacy_design_model import legacy_design_model
from workbench.iso.excitation import iso7096_psd
from workbench.plugins import controller_factory, controller_names
from workbench.seat.actuator import DelayedActuator, FirstOrderActuator
from workbench.seat.design_context import DesignContext
from workbench.seat.semi_active import SemiActiveDamper
from workbench.simulation.interface import COMMAND_DAMPER

RTOL = 1e-12

ACTIVE_CONTEXTS = {
    "ideal": DesignContext(),
    "realistic": DesignContext(actuator=DelayedActuator(bandwidth_hz=20.0, delay_s=0.005), input_name="EM3"),
    "lag": DesignContext(actuator=FirstOrderActuator(bandwidth_hz=15.0), controller_rate_hz=200.0),
    "fore-aft": DesignContext(axis="fore-aft", actuator=DelayedActuator(), input_name="EM6"),
}
SEMI_CONTEXT = DesignContext(semi_active=SemiActiveDamper())
# A family's own options beyond its defaults that change the model: the nominal lagging actuator, every
# optional state on.
EXTRA_OPTIONS = {"lqg": [{"design_lag_hz": 25.0, "design_delay_s": 0.004},
                         {"force_hf_weight": 0.5, "emphasis_weight": 0.0, "seat_weight": 0.0}],
                 "lqr": [{"force_disturbance_n": 10.0, "sensor_bias_mps2": 0.02}]}


def _invocations():
    """(label, family, context, options) of every factory call the tests make: cheap, at collection."""
    out = []
    for family in controller_names():
        factory = controller_factory(family)
        contexts = {"semi": SEMI_CONTEXT} if factory.command == COMMAND_DAMPER else ACTIVE_CONTEXTS
        for label, context in contexts.items():
            for options in [{}] + EXTRA_OPTIONS.get(family, []):
                if family == "lqr" and context.axis != "vertical":
                    continue
                out.append((f"{family}/{label}/{options}", family, context, options))
    return out


#: The factory calls, collected without designing anything: the designs run in the tests (once each, cached
#: per worker), not at import, so collection on every xdist worker stays cheap.
INVOCATIONS = _invocations()


@functools.cache
def _recorded(label: str) -> tuple:
    """(context, kwargs) of every design_model call the factory call ``label`` of INVOCATIONS makes."""
    _, family, context, options = next(i for i in INVOCATIONS if i[0] == label)
    calls = []

    def record(context, **kwargs):
        calls.append((context, kwargs))
        return design_model(context, **kwargs)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(controllers.options, "design_model", record)
        controller_factory(family)(context, **options)
    return tuple(calls)


@functools.cache
def _extra_calls():
    f = np.geomspace(0.3, 30, 200)
    fitted = fit_shaping_filter(f, iso7096_psd("EM8", f), highpass_order=4, lowpass_order=2)
    ideal = ACTIVE_CONTEXTS["ideal"]
    everything = dict(broadband_psd_m2ps4_per_hz=0.02, emphasis=True, floor_drift_mps2=0.05, floor_drift_time_s=7.0,
                      force_disturbance_n=15.0, force_disturbance_time_s=2.0, sensor_bias_mps2=0.03,
                      sensor_bias_time_s=500.0, stroke_lowpass_hz=0.4, force_highpass_hz=8.0,
                      monitor=("seat_acc",))
    return {"bare": (ideal, {}), "front": (ideal, {"monitor": ("seat_acc",)}),
            "everything": (ACTIVE_CONTEXTS["realistic"], everything),
            "everything/fore-aft": (ACTIVE_CONTEXTS["fore-aft"], everything),
            "everything/semi": (SEMI_CONTEXT, everything),
            "fitted shaping": (ideal, {"shaping": fitted, "floor_drift_mps2": 0.01}),
            "two monitors": (ideal, {"monitor": ("seat_acc", "pan_acc"), "emphasis": True}),
            "human": (ideal, {"human": dataclasses.replace(ideal.human, m1=ideal.human.m1 * 1.2),
                              "emphasis": True, "sensor_bias_mps2": 0.05})}


#: The shipped families whose factories design without a design model (they record no call).
MODEL_FREE = {"passive", "skyhook", "semi-add", "semi-skyhook"}

EXTRA_LABELS = ["bare", "front", "everything", "everything/fore-aft", "everything/semi", "fitted shaping",
                "two monitors", "human"]


def _calls(label: str) -> tuple:
    """(context, kwargs) of the design_model calls behind one test id: a factory call's, or one extra call."""
    if label in EXTRA_LABELS:
        return (_extra_calls()[label],)
    return _recorded(label)


def _close(got, want):
    want = np.asarray(want, float)
    scale = max(float(np.abs(want).max()), 1e-300)
    assert got.shape == want.shape
    np.testing.assert_allclose(got, want, rtol=RTOL, atol=RTOL * scale)


def test_the_families_build_many_distinct_models():
    calls = [call for label in [i[0] for i in INVOCATIONS] + EXTRA_LABELS for call in _calls(label)]
    assert len(calls) >= 40
    sizes = {design_model(c, **k).n_states for c, k in calls}
    assert len(sizes) >= 6  # the option sets really differ in the states they add


@pytest.mark.parametrize("label", [i[0] for i in INVOCATIONS] + EXTRA_LABELS)
def test_named_interconnection_builds_todays_matrices(label):
    """Every design_model call of one factory call (or one extra call) against the frozen function."""
    calls = _calls(label)
    # A model-based family's factory builds at least one design model; the model-free ones build none.
    assert bool(calls) != (label.split("/")[0] in MODEL_FREE), label
    for context, kwargs in calls:
        _check_against_legacy(context, kwargs)


def _check_against_legacy(context, kwargs):
    # The floor accelerometer's lag (floor_lead_s) came after the frozen function: the rest of the model is
    # checked against it without the lag, the lag in tests/test_floor_lead.py.
    kwargs = {**kwargs, "floor_lead_s": 0.0}
    new = design_model(context, **kwargs)
    kwargs.pop("floor_lead_s")
    old = legacy_design_model(context, **kwargs)
    _close(new.a, old["a"])
    _close(new.b_force, old["b_force"])
    _close(new.b_noise, old["b_noise"])
    _close(new.plant_state_rows, old["plant_state_rows"])
    assert new.weighting == old["weighting"]
    assert list(new.rows) == list(old["rows"])  # the same names in the same order
    for name, (c, d) in old["rows"].items():
        _close(new.rows[name][0], c)
        assert new.rows[name][1] == pytest.approx(d, rel=RTOL, abs=RTOL * max(abs(d), 1.0))
    assert {k: (s.start, s.stop) for k, s in new.blocks.items()} == {k: (s.start, s.stop)
                                                                   for k, s in old["blocks"].items()}


def test_the_design_model_is_a_named_python_control_system():
    """DesignModel is control.StateSpace with named signals: its force -> stroke response is the rows' own
    c (sI - A)^-1 b + d (computed here with a linear solve), and it survives a pickle (designs cross to workers)."""
    import pickle

    import control

    model = design_model(ACTIVE_CONTEXTS["realistic"], emphasis=True, sensor_bias_mps2=0.05, force_highpass_hz=8.0,
                         monitor=("seat_acc",))
    sys = model.system
    assert isinstance(sys, control.StateSpace)
    assert sys.input_labels[-1] == "force" and list(sys.output_labels) == list(model.rows)
    assert [label.split("_x[")[0] for label in sys.state_labels[model.blocks["plant"]]][:1] == ["plant"]
    s = 2j * np.pi * 4.0
    c, d = model.row("stroke")
    want = c @ np.linalg.solve(s * np.eye(model.n_states) - model.a, model.b_force[:, 0]) + d
    got = sys[sys.output_labels.index("stroke"), sys.input_labels.index("force")](s)
    assert complex(np.squeeze(got)) == pytest.approx(want, rel=1e-9)
    again = pickle.loads(pickle.dumps(model))
    for name in ("a", "b_force", "b_noise", "plant_state_rows"):
        np.testing.assert_array_equal(getattr(again, name), getattr(model, name))
    assert list(again.rows) == list(model.rows) and again.blocks == model.blocks
