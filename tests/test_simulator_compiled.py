"""The simulator's per-sample path runs a (guarded, held, saturating) linear law compiled, with the same numbers.

``Simulator.run`` on the design model steps a controller whose step is a linear law followed by the
end-stop guard (the default LQG and skyhook: ``guarded_law()``), a linear law that clips its command
(``linear_law()``, "per_sample (saturated)") or such a law held over samples (``HeldController``) in
:func:`workbench.physics.stepper.simulator_loop`.  The reference is the same simulator with
``path="per_sample_python"``: the Python loop calling ``controller.step`` (``LinearController.step``,
``EndstopGuard.apply``) per sample.  Both run the same arithmetic; the compiled loop does the dot
products in another order, so the channels agree to rounding: 1e-10 of each channel's peak (the runs
show about 1e-12).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from controllers import LinearController, StateFeedback
from controllers.lqg import design_lqg
from controllers.skyhook import design_skyhook
from workbench.iso.excitation import bump_excitation, iso7096_excitation
from workbench.seat.coupling import coupled_vertical_plant
from workbench.seat.design_context import DesignContext
from workbench.simulation.multirate import HeldController
from workbench.simulation.result import NonFiniteChannelError
from workbench.simulation.simulator import ControllerOutputError, SimulationSettings, Simulator

RATE_HZ = 500.0
FORCE_LIMIT_N = 1000.0
RTOL = 1e-10
PERIOD_S = 1.0 / RATE_HZ


@pytest.fixture(scope="module")
def plant():
    return coupled_vertical_plant()


def _controller(family: str):
    context = DesignContext(controller_rate_hz=250.0 if family == "lqg-250" else RATE_HZ,
                            force_limit_n=FORCE_LIMIT_N)
    # the skyhook without its floor credit: with it, its stroke on the bump stays short of the guard's zone
    # (42.1-42.8 mm), which the test means to cross; the LQG keeps its credit
    ctrl = design_skyhook(context, endstop_floor_credit=0.0) if family == "skyhook" else design_lqg(context)
    assert ctrl.guard is not None and ctrl.linear_law() is None and ctrl.guarded_law() is not None
    return HeldController(ctrl, 2, PERIOD_S) if family == "lqg-250" else ctrl


def _guard_of(ctrl):
    return (ctrl.inner if isinstance(ctrl, HeldController) else ctrl).guard


def _floor(kind: str):
    if kind == "EM1":
        w = iso7096_excitation("EM1", 6.0, RATE_HZ, seed=1).acc_mps2
    else:  # a 15 cm bump at 5 m/s: the stroke runs into the guard's zone
        w = bump_excitation(0.15, 0.5, 5.0, duration_s=3.0, fs_hz=RATE_HZ, start_s=0.5).acc_mps2
    return np.arange(w.size) / RATE_HZ, w


def _both(plant, ctrl, t, w, **settings):
    """(compiled result, its guard count, Python result, its guard count) of a guarded controller."""
    guard = _guard_of(ctrl)
    sim = Simulator(plant, ctrl, SimulationSettings(controller_rate_hz=RATE_HZ, **settings))
    assert sim.per_sample_engine == "compiled"
    new = sim.run(t, w)
    n_new = guard.active_steps
    ref_settings = {**settings, "path": "per_sample_python"}
    ref_sim = Simulator(plant, ctrl, SimulationSettings(controller_rate_hz=RATE_HZ, **ref_settings))
    assert ref_sim.per_sample_engine == "python"
    ref = ref_sim.run(t, w)
    n_ref = guard.active_steps
    return new, n_new, ref, n_ref


def _assert_same(new, ref):
    assert list(new.channels) == list(ref.channels)
    assert len(new) == len(ref)
    assert (new.divergence is None) == (ref.divergence is None)
    if ref.divergence is not None:
        assert (new.divergence.sample, new.divergence.quantity) == (ref.divergence.sample, ref.divergence.quantity)
    for name, b in ref.channels.items():
        a = new.channels[name]
        scale = max(float(np.max(np.abs(b))), 1e-300)
        assert np.max(np.abs(a - b)) <= RTOL * scale, name


@pytest.mark.parametrize("delay_s", [0.0, 2 * PERIOD_S, 2.5 * PERIOD_S], ids=["no-delay", "2-periods", "2.5-periods"])
@pytest.mark.parametrize("kind", ["EM1", "bump"])
@pytest.mark.parametrize("family", ["lqg", "skyhook"])
def test_guarded_law_compiled_equals_the_python_loop(plant, family, kind, delay_s):
    """The default LQG and skyhook (guard on) on EM1 and a bump, with whole and fractional delays: every
    channel and the guard's count equal the Python loop's; on the bump the guard acts on tens of samples."""
    ctrl = _controller(family)
    t, w = _floor(kind)
    new, n_new, ref, n_ref = _both(plant, ctrl, t, w, actuator_delay_s=delay_s)
    assert new.path == ref.path == "per_sample" and new.divergence is None
    _assert_same(new, ref)
    assert n_new == n_ref
    if kind == "bump":
        assert n_ref >= 20
        # The stroke reaches the guard's zone (travel 50 mm - margin 2 mm - zone 5 mm = 43 mm).
        assert np.max(np.abs(ref.channels["stroke"])) > 0.043
    if delay_s:
        assert "actuator_force" in new.channels


def test_held_guarded_law_compiled_equals_the_python_loop(plant):
    """The LQG designed at 250 Hz, stepped every 2nd sample of 500 Hz, its force held: the same."""
    ctrl = _controller("lqg-250")
    t, w = _floor("bump")
    new, n_new, ref, n_ref = _both(plant, ctrl, t, w, actuator_delay_s=1.5 * PERIOD_S)
    _assert_same(new, ref)
    assert n_new == n_ref >= 10
    cmd = new.channels["force"]
    assert np.all(cmd[1::2] == cmd[0::2][: cmd[1::2].size])  # held over each pair


def _clipping_law(limit_n=40.0):
    """A leaky integral of the stroke velocity plus a damper, clipped at ``limit_n`` with anti-windup."""
    return LinearController([[0.99]], [[1e-3]], [[-2e4]], [[-1500.0]], ("stroke_vel",), PERIOD_S,
                            force_limit_n=limit_n, antiwindup=[1e-4], name="clipping")


@pytest.mark.parametrize("delay_s", [0.0, 1.5 * PERIOD_S])
def test_a_saturating_law_runs_compiled_and_equals_the_python_loop(plant, delay_s):
    """A linear law that clips leaves the fast path ("per_sample (saturated)"): compiled, as the law steps."""
    t, w = _floor("EM1")
    ctrl = _clipping_law()
    sim = Simulator(plant, ctrl, SimulationSettings(controller_rate_hz=RATE_HZ, actuator_delay_s=delay_s))
    new = sim.run(t, 4 * w)
    ref = Simulator(plant, ctrl, SimulationSettings(controller_rate_hz=RATE_HZ, actuator_delay_s=delay_s,
                                                    path="per_sample_python")).run(t, 4 * w)
    assert sim.path == "fast" and sim.per_sample_engine == "compiled"
    assert new.path == "per_sample (saturated)" and ref.path == "per_sample"
    assert np.max(np.abs(new.channels["force"])) == 40.0
    assert np.mean(np.abs(new.channels["force"]) == 40.0) > 0.05  # it clips on many samples
    _assert_same(new, ref)


def test_an_unstable_loop_stops_at_the_same_sample(plant):
    """Negative damping: both loops stop on the state backstop at the same 64-sample block and report the
    same divergence (the force bound, crossed first, at sample 101)."""
    t = np.arange(0.0, 4.0, PERIOD_S)
    w = 0.5 * np.sin(2 * np.pi * 2.0 * t)
    pusher = StateFeedback([-3000.0], ("stroke_vel",), PERIOD_S, name="pusher")
    new = Simulator(plant, pusher, SimulationSettings(controller_rate_hz=RATE_HZ, path="per_sample")).run(t, w)
    ref = Simulator(plant, pusher, SimulationSettings(controller_rate_hz=RATE_HZ,
                                                      path="per_sample_python")).run(t, w)
    assert new.unstable and ref.unstable
    a, b = new.divergence, ref.divergence
    assert (a.sample, a.time_s, a.quantity, a.bound) == (b.sample, b.time_s, b.quantity, b.bound) == \
        (101, pytest.approx(0.202), "force", 1e5)
    assert a.value == pytest.approx(b.value, rel=RTOL)
    assert len(new) == a.sample
    # Both loops stopped on the state backstop, at the end of the same 64-sample block.
    stops = []
    for path in ("per_sample", "per_sample_python"):
        sim = Simulator(plant, pusher, SimulationSettings(controller_rate_hz=RATE_HZ, path=path))
        t_grid = np.arange(t.size) * PERIOD_S
        _, xs = sim._run_per_sample(t_grid, w, np.zeros(sim.plant.a.shape[0]))
        stops.append(xs.shape[0])
    assert stops[0] == stops[1] < t.size and stops[0] % 64 == 0
    _assert_same(new, ref)


def test_a_non_finite_command_raises_the_python_loops_error_naming_the_sample(plant):
    """A law whose state overflows (a = 1e150) to inf, then inf - inf through the anti-windup: its command
    is nan; the compiled loop raises the Python loop's ControllerOutputError, same message and sample."""
    t = np.arange(0.0, 1.0, PERIOD_S)
    w = 0.5 * np.sin(2 * np.pi * 2.0 * t)
    law = LinearController([[1e150]], [[1.0]], [[1.0]], [[0.0]], ("stroke",), PERIOD_S, force_limit_n=100.0,
                           antiwindup=[1.0], name="overflow")
    messages = []
    for path in ("per_sample", "per_sample_python"):
        with pytest.raises(ControllerOutputError, match=r"controller 'overflow' returned nan at step \d+") as err:
            Simulator(plant, law, SimulationSettings(controller_rate_hz=RATE_HZ, path=path)).run(t, w)
        messages.append(str(err.value))
    assert messages[0] == messages[1]


def test_an_infinite_measurement_is_named_as_the_python_loop_names_it(plant):
    """A static gain of 1e200 on the stroke: the state overflows within a block, the measurement is inf
    and the command not finite: both loops raise NonFiniteChannelError (or the controller's error) alike."""
    t = np.arange(0.0, 1.0, PERIOD_S)
    w = 0.5 * np.sin(2 * np.pi * 2.0 * t)
    huge = StateFeedback([1e200], ("stroke",), PERIOD_S, name="huge")
    messages = []
    for path in ("per_sample", "per_sample_python"):
        with pytest.raises((ControllerOutputError, NonFiniteChannelError)) as err:
            Simulator(plant, huge, SimulationSettings(controller_rate_hz=RATE_HZ, path=path)).run(t, w)
        messages.append((type(err.value), str(err.value)))
    assert messages[0] == messages[1]
    assert "at step" in messages[0][1]


def test_the_controller_is_left_reset_and_a_second_run_repeats_the_first(plant):
    """The compiled run resets the controller (as run_truth does): its state is the initial one after it,
    and running again gives the same numbers."""
    ctrl = _controller("lqg")
    t, w = _floor("bump")
    sim = Simulator(plant, ctrl, SimulationSettings(controller_rate_hz=RATE_HZ))
    first = sim.run(t, w)
    np.testing.assert_array_equal(ctrl._x, ctrl.initial_state)
    assert ctrl.guard.velocity_mps == 0.0
    second = sim.run(t, w)
    for name in first.channels:
        np.testing.assert_array_equal(first.channels[name], second.channels[name])


def test_elements_and_python_controllers_keep_the_python_loop(plant):
    """A controller without a law, or path='per_sample_python': the Python loop.  With nonlinear elements
    the loop is the element stepper's (workbench.physics.element_stepper; tests/test_element_stepper.py):
    compiled for a guarded law, its Python reference under path='per_sample_python'."""
    from workbench.simulation.elements import CoulombFriction

    class Plain:
        measurement_names, sample_time_s = ("stroke_vel",), PERIOD_S

        def reset(self):
            pass

        def step(self, m):
            return float(-400.0 * m[0])

    s = SimulationSettings(controller_rate_hz=RATE_HZ)
    assert Simulator(plant, Plain(), s).per_sample_engine == "python"
    assert Simulator(plant, _controller("lqg"), s, elements=[CoulombFriction(20.0)]).per_sample_engine == "compiled"
    assert Simulator(plant, _controller("lqg"), SimulationSettings(controller_rate_hz=RATE_HZ, path="per_sample_python"),
                     elements=[CoulombFriction(20.0)]).per_sample_engine == "python"
    assert Simulator(plant, _controller("lqg"), SimulationSettings(controller_rate_hz=RATE_HZ,
                                                                   path="per_sample_python")).path == "per_sample"


@settings(max_examples=12, deadline=None)
@given(gain=st.floats(50.0, 3000.0), limit_n=st.floats(5.0, 500.0), delay_periods=st.floats(0.0, 3.0),
       integral=st.floats(-3e4, 3e4))
def test_random_clipped_laws_compiled_equal_the_python_loop(plant, gain, limit_n, delay_periods, integral):
    """Any damping gain, integral gain, force limit and delay: compiled and Python loops agree to 1e-10."""
    t = np.arange(0.0, 1.0, PERIOD_S)
    w = 3.0 * np.sin(2 * np.pi * 3.0 * t) + np.sin(2 * np.pi * 11.0 * t)
    law = LinearController([[0.98]], [[1e-3]], [[integral]], [[-gain]], ("stroke_vel",), PERIOD_S,
                           force_limit_n=limit_n, antiwindup=[1e-4])
    st_ = dict(controller_rate_hz=RATE_HZ, actuator_delay_s=delay_periods * PERIOD_S)
    new = Simulator(plant, law, SimulationSettings(path="per_sample", **st_)).run(t, w)
    ref = Simulator(plant, law, SimulationSettings(path="per_sample_python", **st_)).run(t, w)
    _assert_same(new, ref)
