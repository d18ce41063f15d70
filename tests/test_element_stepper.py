"""The nonlinear simulator's compiled stepper (workbench.physics.element_stepper) against its Python reference.

``Simulator.run`` with nonlinear elements or a semi-active damper integrates through
:class:`workbench.simulation.nonlinear.ElementIntegrator`: compiled (the whole loop for a linear or guarded
law, engine "compiled"; a Python controller stepped per period, "driven") or, with
``path="per_sample_python"``, the Python reference (engine "python"), the same scheme in NumPy.  Both do
the same arithmetic in another order (and the located switch's sub-steps of a fraction of a sub-step through
:func:`workbench.physics.element_stepper.expm` instead of scipy's), so every channel agrees to rounding:
1e-9 of its peak is the bound the brief set; the runs show 1e-13 to 1e-12.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from hypothesis import HealthCheck, given, settings, strategies as st

from controllers import LinearController
from controllers.lqg import design_lqg
from workbench.physics import element_stepper
from workbench.seat.coupling import coupled_vertical_plant
from workbench.seat.design_context import DesignContext
from workbench.seat.semi_active import SemiActiveDamper
from workbench.simulation.elements import CoulombFriction, CubicStiffness, EndStop, NonlinearElement
from workbench.simulation.interface import LinearLaw
from workbench.simulation.simulator import SimulationSettings, Simulator

RATE_HZ = 500.0
PERIOD_S = 1.0 / RATE_HZ
RTOL = 1e-9
DAMPER = SemiActiveDamper(c_min_ns_per_m=150.0, c_max_ns_per_m=3000.0, time_constant_s=0.015)


@pytest.fixture(scope="module")
def plant():
    return coupled_vertical_plant()


@pytest.fixture(scope="module")
def semi_plant():
    return DesignContext(input_name="EM1", semi_active=DAMPER).plant(pade=False)


class Damping:
    """A Python force controller (stepped from Python: the driven engine): ``-gain * stroke_vel``."""

    measurement_names, sample_time_s, name = ("stroke_vel",), PERIOD_S, "damping"

    def __init__(self, gain):
        self.gain = gain

    def reset(self):
        pass

    def step(self, m):
        return float(-self.gain * m[0])


class SemiOnOff:
    """A Python semi-active controller: ``c_max`` while the stroke velocity is above ``v0``, else ``c_min``."""

    command, measurement_names, sample_time_s, name = "damper_coefficient", ("stroke_vel",), PERIOD_S, "on-off"

    def __init__(self, v0):
        self.v0 = v0

    def reset(self):
        pass

    def step(self, m):
        return 3000.0 if m[0] > self.v0 else 150.0


class SemiLinear(SemiOnOff):
    """A semi-active controller whose step is a linear law (the compiled engine): ``c0 + gain * stroke_vel``."""

    def __init__(self, c0, gain):
        self.c0, self.gain = c0, gain

    def linear_law(self):
        # The state holds c0 (a = 1, b = 0); the command is c0 + gain * stroke_vel.
        return LinearLaw(np.ones((1, 1)), np.zeros((1, 1)), np.array([[1.0]]), np.array([[self.gain]]),
                         np.array([self.c0]))

    def step(self, m):
        return float(self.c0 + self.gain * m[0])


def _floor(amplitude, frequency_hz, duration_s=0.6):
    t = np.arange(0.0, duration_s, PERIOD_S)
    ramp = 1.0 - np.exp(-(t / 0.1) ** 2)
    return t, amplitude * ramp * (np.sin(2 * np.pi * frequency_hz * t) + 0.3 * np.sin(2 * np.pi * 3.1 * frequency_hz * t))


def _pair(plant, controller, t, w, elements=(), semi_active=None, **settings_kw):
    """(compiled result, engine, Python result) of one run."""
    out = []
    for path in ("per_sample", "per_sample_python"):
        sim = Simulator(plant, controller, SimulationSettings(controller_rate_hz=RATE_HZ, path=path, **settings_kw),
                        elements=elements, semi_active=semi_active)
        out.append((sim.run(t, w), sim.per_sample_engine))
    assert out[1][1] == "python"
    return out[0][0], out[0][1], out[1][0]


def _assert_same(new, ref, rtol=RTOL):
    assert list(new.channels) == list(ref.channels) and len(new) == len(ref)
    assert (new.divergence is None) == (ref.divergence is None)
    for name, r in ref.channels.items():
        scale = max(float(np.max(np.abs(r))), 1e-12)
        err = float(np.max(np.abs(new.channels[name] - r)))
        assert err <= rtol * scale, (name, err / scale)


# ------------------------------------------------------------------ expm
def test_expm_matches_scipy_on_the_sub_step_matrices(plant):
    """The compiled expm on A_aug * theta * h (what a located switch needs) and on random matrices vs scipy.

    Measured: at most 2e-15 of the largest entry on the plant's sub-step matrices (1-norm of A_aug h: 43),
    3e-15 at theta = 4; 3e-15 on random 15 x 15
    matrices of 1-norm up to 20 (Pade 13 after scaling); the brief asks 1e-13.
    """
    sim = Simulator(plant, Damping(0.0), SimulationSettings(controller_rate_hz=RATE_HZ), elements=[EndStop(0.01, 2e5)])
    a_aug = sim._nonlinear._a_aug
    h = PERIOD_S / 4
    worst = 0.0
    for theta in (1e-9, 1e-4, 0.01, 0.3, 0.5, 0.77, 1.0, 4.0):
        m = a_aug * theta * h
        ref = scipy.linalg.expm(m)
        worst = max(worst, float(np.max(np.abs(element_stepper.expm(m) - ref)) / np.max(np.abs(ref))))
    rng = np.random.default_rng(7)
    for norm in (1e-3, 0.1, 1.0, 2.5, 20.0):
        m = rng.normal(size=(15, 15))
        m *= norm / np.max(np.sum(np.abs(m), axis=0))
        ref = scipy.linalg.expm(m)
        worst = max(worst, float(np.max(np.abs(element_stepper.expm(m) - ref)) / np.max(np.abs(ref))))
    assert worst < 1e-13, worst


def test_substep_matrices_match_the_python_integrators(plant):
    """The compiled sub-step matrices of length h equal ElementIntegrator's (scipy) to 1e-13 of each's norm."""
    sim = Simulator(plant, Damping(0.0), SimulationSettings(controller_rate_hz=RATE_HZ),
                    elements=[EndStop(0.01, 2e5, damping_n_s_per_m=300.0)])
    integ = sim._nonlinear
    for h in (PERIOD_S / 4, 0.37 * PERIOD_S / 4):
        ref = integ._substep_matrices(h)
        stack, vec, cev = element_stepper.substep_matrices(integ._a_aug, integ._b_hat, np.ascontiguousarray(integ._ce), h)
        for got, want in ((stack, ref["stack"]), (vec, np.vstack([ref["eb"], ref["hb"], ref["b"]])),
                          (cev, np.vstack([ref["ce_hb"], ref["ce_b"]]))):
            assert np.max(np.abs(got - want)) <= 1e-13 * np.max(np.abs(want))


# ------------------------------------------------------------------ compiled vs Python
_KINDS = ("friction", "stop", "damped_stop", "cubic", "all")


def _elements(kind, p):
    """The elements of ``kind`` from the drawn parameters ``p`` (``limit_m`` in m)."""
    friction = CoulombFriction(p["friction_n"], p["smoothing_mps"], law=p["friction_law"])
    stop = EndStop(p["limit_m"], p["stiffness"], exponent=p["exponent"])
    damped = EndStop(p["limit_m"], p["stiffness"], damping_n_s_per_m=p["stop_damping"],
                     damping_depth_m=p["depth_m"], exponent=p["exponent"])
    cubic = CubicStiffness(p["k3"])
    return {"friction": [friction], "stop": [stop], "damped_stop": [damped], "cubic": [cubic],
            "all": [cubic, damped, friction]}[kind]


_params = st.fixed_dictionaries({
    "friction_n": st.floats(5.0, 80.0), "smoothing_mps": st.floats(1e-3, 2e-2),
    "friction_law": st.sampled_from(("tanh", "arctan", "sat")),
    "limit_m": st.floats(0.3, 0.8), "stiffness": st.floats(2e4, 3e5), "exponent": st.floats(1.0, 2.5),
    "stop_damping": st.floats(50.0, 1500.0), "depth_m": st.floats(2e-4, 3e-3),
    "k3": st.floats(1e6, 1e8),
})


@settings(max_examples=16, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(kind=st.sampled_from(_KINDS), p=_params, amplitude=st.floats(2.0, 6.0), frequency_hz=st.floats(1.5, 4.0),
       delay=st.one_of(st.just(0.0), st.floats(0.05, 2.7)), driven=st.booleans(), gain=st.floats(0.0, 800.0))
def test_random_elements_compiled_equal_the_python_reference(plant, kind, p, amplitude, frequency_hz, delay, driven,
                                                             gain):
    """Friction (every law), stops (damped, power-law) in contact, cubic stiffness, all three together; with
    and without an actuator delay of a fraction of a period; a linear law (the whole loop compiled) or a
    Python controller (driven): the compiled path equals the Python reference to 1e-9 of each channel's peak."""
    t, w = _floor(amplitude, frequency_hz)
    ctrl = Damping(gain) if driven else LinearController([[0.98]], [[1e-3]], [[5.0]], [[-gain]], ("stroke_vel",),
                                                          PERIOD_S, force_limit_n=400.0, antiwindup=[1e-4])
    free = Simulator(plant, ctrl, SimulationSettings(controller_rate_hz=RATE_HZ)).run(t, w)
    # The stops at a fraction of the free run's peak stroke: the run is in contact.
    p = {**p, "limit_m": p["limit_m"] * float(np.max(np.abs(free.channels["stroke"])))}
    els = _elements(kind, p)
    new, engine, ref = _pair(plant, ctrl, t, w, els, actuator_delay_s=delay * PERIOD_S)
    assert engine == ("driven" if driven else "compiled")
    _assert_same(new, ref)
    if kind in ("stop", "damped_stop"):  # the stops were hit: the located switch ran
        assert np.any(ref.channels["element_force"] != 0.0)


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(with_elements=st.booleans(), p=_params, amplitude=st.floats(1.0, 4.0), frequency_hz=st.floats(1.5, 4.0),
       v0=st.floats(-0.02, 0.02), linear=st.booleans(), gain=st.floats(-2e4, 2e4))
def test_random_semi_active_runs_compiled_equal_the_python_reference(semi_plant, with_elements, p, amplitude,
                                                                     frequency_hz, v0, linear, gain):
    """A semi-active damper (its lag at every stage), alone or beside a damped stop and friction, under a Python
    on-off law (driven) or a linear coefficient law (compiled): equal to the Python reference to 1e-9."""
    t, w = _floor(amplitude, frequency_hz)
    els = _elements("all", {**p, "limit_m": 0.01 * p["limit_m"]})[1:] if with_elements else []
    ctrl = SemiLinear(1500.0, gain) if linear else SemiOnOff(v0)
    new, engine, ref = _pair(semi_plant, ctrl, t, w, els, semi_active=DAMPER)
    assert engine == ("compiled" if linear else "driven")
    _assert_same(new, ref)
    assert np.ptp(ref.channels["damper_coefficient"]) > 100.0  # the coefficient moved: the lag acted


def test_guarded_lqg_with_a_stop_and_a_delay(plant):
    """The default LQG with its end-stop guard (compiled with the law), a stop and a fractional delay: the
    same channels and the same count of guarded steps as the Python reference."""
    t, w = _floor(5.0, 2.0, duration_s=1.0)
    ctrl = design_lqg(DesignContext(controller_rate_hz=RATE_HZ, force_limit_n=1000.0))
    els = [EndStop(0.01, 1e5, damping_n_s_per_m=400.0), CoulombFriction(30.0)]
    counts, out, engines = [], [], []
    for path in ("per_sample", "per_sample_python"):
        sim = Simulator(plant, ctrl, SimulationSettings(controller_rate_hz=RATE_HZ, path=path,
                                                        actuator_delay_s=0.4 * PERIOD_S), elements=els)
        out.append(sim.run(t, w))
        counts.append(ctrl.guard.active_steps)
        engines.append(sim.per_sample_engine)
    assert engines == ["compiled", "python"]
    _assert_same(out[0], out[1])
    assert counts[0] == counts[1] > 0


@pytest.mark.parametrize("bounds", [{}, {"divergence_stroke_m": 1e300, "divergence_force_n": 1e300}])
def test_divergence_stops_both_paths_at_the_same_sample(plant, bounds):
    """An unstable law (negative damping) with friction and a stop: the force bound (default bounds) or, with
    the channel bounds out of reach, the state backstop (1e6, looked at every 64 instants) stops the compiled
    loop and the Python reference at the same sample, with the same channels up to there."""
    t, w = _floor(3.0, 2.0, duration_s=3.0)
    ctrl = LinearController([[0.0]], [[0.0]], [[0.0]], [[3000.0]], ("stroke_vel",), PERIOD_S)
    new, engine, ref = _pair(plant, ctrl, t, w, [CoulombFriction(30.0), EndStop(0.02, 1e5)], **bounds)
    assert engine == "compiled" and ref.divergence is not None and len(ref) < t.size
    assert (new.divergence.sample, new.divergence.quantity) == (ref.divergence.sample, ref.divergence.quantity)
    _assert_same(new, ref)


def test_user_defined_element_keeps_the_python_path(plant):
    """A NonlinearElement subclass that is not one of the three runs the Python path (the fallback), and an
    element that only reuses a built-in law through another class is integrated the same as the built-in."""

    class Hardening(NonlinearElement):
        output_names = ("stroke",)

        def force_n(self, outputs):
            s = outputs["stroke"]
            return -2e7 * s * s * s

    t, w = _floor(4.0, 2.5)
    sim = Simulator(plant, Damping(200.0), SimulationSettings(controller_rate_hz=RATE_HZ), elements=[Hardening()])
    assert sim.per_sample_engine == "python" and not sim._nonlinear.compiled
    res = sim.run(t, w)
    built_in = Simulator(plant, Damping(200.0), SimulationSettings(controller_rate_hz=RATE_HZ),
                         elements=[CubicStiffness(2e7)])
    assert built_in.per_sample_engine == "driven"
    _assert_same(built_in.run(t, w), res, rtol=1e-12)
    assert np.max(np.abs(res.channels["element_force"])) > 1.0
