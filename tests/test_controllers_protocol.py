"""The controller contract (controllers.base.Controller and the capability Protocols): every shipped family's
design satisfies the Protocols it claims, and each capability does what its Protocol says."""

from __future__ import annotations

import numpy as np
import pytest

from controllers.base import Controller, Guarded, guard_of
from workbench.errors import InputError
from workbench.plugins import controller_factory, controller_names
from workbench.seat.design_context import DesignContext
from workbench.seat.semi_active import SemiActiveDamper
from workbench.simulation.interface import (COMMAND_DAMPER, STATE, CommandDeclarer, FallbackCounter, LinearLaw,
                                            LinearLawProvider, Named, SampledController, SmallSignalProvider,
                                            command_of, controller_name, fallback_count_of, linear_law_of,
                                            small_signal_law_of)

ACTIVE = DesignContext(controller_rate_hz=100.0)
SEMI = DesignContext(semi_active=SemiActiveDamper(), controller_rate_hz=100.0)

# What each shipped family claims beyond Controller (every one is a Controller, hence SmallSignalProvider
# and Named): the optional Protocols its class implements, and whether its design has a linear law, a
# small-signal law and an end-stop guard at the default options.
CLAIMS = {
    "passive": ({LinearLawProvider, Guarded}, True, True, False),
    "skyhook": ({LinearLawProvider, Guarded}, False, True, True),
    "lqr": ({LinearLawProvider, Guarded}, True, True, False),
    "lqg": ({LinearLawProvider, Guarded}, False, True, True),
    "mpc-casadi": ({FallbackCounter, Guarded}, False, True, True),
    "mpc-casadi-nlp": ({FallbackCounter, Guarded}, False, True, True),
    "mpc-osqp": ({FallbackCounter, Guarded}, False, True, True),
    "semi-skyhook": ({CommandDeclarer}, False, False, False),
    "semi-add": ({CommandDeclarer}, False, False, False),
    "semi-clipped-lqg": ({CommandDeclarer}, False, False, False),
    "semi-mpc": ({FallbackCounter, CommandDeclarer}, False, False, False),
}
OPTIONAL = (LinearLawProvider, FallbackCounter, CommandDeclarer, Guarded)


@pytest.fixture(scope="module")
def designed():
    out = {}
    for name in controller_names():
        factory = controller_factory(name)
        out[name] = factory(SEMI if factory.command == COMMAND_DAMPER else ACTIVE)
    return out


def test_every_installed_family_is_listed():
    assert set(controller_names()) == set(CLAIMS)


@pytest.mark.parametrize("family", sorted(CLAIMS))
def test_each_family_satisfies_the_protocols_it_claims(family, designed):
    ctrl = designed[family]
    claims, linear, small_signal, guarded = CLAIMS[family]
    for protocol in (Controller, SampledController, SmallSignalProvider, Named):
        assert isinstance(ctrl, protocol), (family, protocol.__name__)
    assert {p for p in OPTIONAL if isinstance(ctrl, p)} == claims
    assert command_of(ctrl) == controller_factory(family).command
    assert isinstance(ctrl.name, str) and ctrl.name and controller_name(ctrl) == ctrl.name
    assert ctrl.sample_time_s == pytest.approx(1.0 / 100.0, rel=1e-12)
    assert (linear_law_of(ctrl) is not None) == linear
    law = small_signal_law_of(ctrl)
    assert (law is not None) == small_signal
    if law is not None:
        assert isinstance(law, LinearLaw)
        if STATE not in ctrl.measurement_names:  # the plant state expands to its length
            assert law.n_measurements == len(ctrl.measurement_names)
    assert (guard_of(ctrl) is not None) == guarded
    ctrl.reset()
    if FallbackCounter in claims:
        assert fallback_count_of(ctrl) == 0
    else:
        assert fallback_count_of(ctrl) is None


@pytest.mark.parametrize("family", [f for f, c in CLAIMS.items() if c[1]])
def test_a_linear_law_is_what_step_does(family, designed):
    """LinearLawProvider's promise: step() is the law's recursion (hand iteration, same floats to 1e-12)."""
    ctrl = designed[family]
    law = linear_law_of(ctrl)
    rng = np.random.default_rng(3)
    ms = rng.standard_normal((20, law.n_measurements)) * 0.01
    ctrl.reset()
    x = np.array(law.initial_state, float)
    for m in ms:
        u = float((law.c @ x + law.d @ m)[0])
        assert ctrl.step(m.copy()) == pytest.approx(np.clip(u, -law.force_limit_n, law.force_limit_n),
                                                    rel=1e-12, abs=1e-12)
        x = law.a @ x + law.b @ m


def test_duck_typed_controllers_satisfy_the_engine_protocol_only():
    class Duck:
        measurement_names = ("stroke",)
        sample_time_s = None

        def reset(self):
            pass

        def step(self, measurement):
            return 0.0

    duck = Duck()
    assert isinstance(duck, SampledController) and not isinstance(duck, Controller)
    assert not isinstance(duck, (LinearLawProvider, SmallSignalProvider, FallbackCounter, CommandDeclarer, Named))
    assert controller_name(duck) == "Duck" and controller_name(duck, default="") == ""
    assert linear_law_of(duck) is None and small_signal_law_of(duck) is None
    assert fallback_count_of(duck) is None and command_of(duck) == "force" and guard_of(duck) is None


def test_a_capability_that_breaks_its_protocol_is_refused_by_name():
    class Bad:
        name = "bad"
        measurement_names = ()
        sample_time_s = None
        fallback_count = -1
        command = "torque"

        def small_signal_law(self):
            return "not a law"

    with pytest.raises(InputError, match="controller 'bad': fallback_count must be a non-negative integer"):
        fallback_count_of(Bad())
    with pytest.raises(InputError, match="controller 'bad': command must be one of"):
        command_of(Bad())
    with pytest.raises(InputError, match=r"controller 'bad': small_signal_law\(\) must return a LinearLaw"):
        small_signal_law_of(Bad())


@pytest.mark.parametrize("missing, message", [("step", r"controller 'Partial' has no step\(\) method"),
                                              ("measurement_names", "measurement_names must be a sequence"),
                                              ("sample_time_s", r"has no sample_time_s \(None: any rate\)")])
def test_the_simulator_names_what_a_controller_lacks(missing, message):
    from workbench.simulation.simulator import Simulator

    members = {"measurement_names": ("stroke",), "sample_time_s": None, "reset": lambda self: None,
               "step": lambda self, m: 0.0}
    del members[missing]
    partial = type("Partial", (), members)()
    assert not isinstance(partial, SampledController)
    with pytest.raises(InputError, match=message):
        Simulator(ACTIVE.plant(pade=False), partial)
