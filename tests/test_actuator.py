"""Actuator models (workbench.seat.actuator)."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from workbench.seat.actuator import MAX_PADE_ORDER, DelayedActuator, FirstOrderActuator, IdealActuator
from workbench.errors import InputError

F_HZ = np.geomspace(0.01, 200.0, 200)
W = 2 * np.pi * F_HZ


def _ss_frf(sys):
    return np.asarray(control.frequency_response(sys, W).complex)


def test_signals_and_ideal():
    sys = IdealActuator().system()
    assert sys.input_labels == ["force"] and sys.output_labels == ["actuator_force"]
    assert sys.nstates == 0 and IdealActuator().delay_s == 0.0
    np.testing.assert_array_equal(_ss_frf(sys), 1.0)


def test_first_order_response():
    act = FirstOrderActuator(bandwidth_hz=12.0)
    wb = 2 * math.pi * 12.0
    ref = wb / (1j * W + wb)
    # One-state system: float64 rounding only.
    np.testing.assert_allclose(_ss_frf(act.system()), ref, rtol=1e-12)
    # -3 dB at the bandwidth by definition.
    assert abs(act.frequency_response([12.0])[0]) == pytest.approx(1 / math.sqrt(2), rel=1e-12)


@pytest.mark.parametrize("order", [1, 3, 6, MAX_PADE_ORDER])
def test_pade_realisation_matches_pade_polynomials(order):
    act = DelayedActuator(bandwidth_hz=30.0, delay_s=0.004, pade_order=order)
    assert act.delay_s == 0.004
    num, den = control.pade(act.delay_s, order)
    s = 1j * W
    wb = 2 * math.pi * 30.0
    ref = wb / (s + wb) * np.polyval(num, s) / np.polyval(den, s)
    # Time-scaled realisation vs the polynomial ratio; both are float64, the
    # order-10 polynomials lose a few digits at 200 Hz (coefficients span 1e30).
    np.testing.assert_allclose(_ss_frf(act.system()), ref, rtol=1e-7)
    # Padé is all-pass: |P| = 1, so the magnitude equals the lag's.
    np.testing.assert_allclose(np.abs(act.frequency_response(F_HZ, delay="pade")),
                               np.abs(act.frequency_response(F_HZ, delay="none")), rtol=1e-9)


def test_pade_phase_close_to_exact_delay_at_low_frequency():
    act = DelayedActuator(bandwidth_hz=20.0, delay_s=0.005, pade_order=3)
    f = np.linspace(0.5, 80.0, 100)  # w T up to 2.5 rad
    err = np.angle(act.frequency_response(f, delay="pade") / act.frequency_response(f, delay="exact"))
    # Documented in the pade_order docstring: below 1 degree up to w T = 2.5 rad.
    assert np.max(np.abs(np.degrees(err))) < 1.0


def test_exact_delay_is_left_to_the_simulator():
    act = DelayedActuator(bandwidth_hz=20.0, delay_s=0.01, pade_order=4)
    assert act.system(pade=False).nstates == 1
    assert act.system().nstates == 5
    zero = DelayedActuator(bandwidth_hz=20.0, delay_s=0.0)
    assert zero.system().nstates == 1


@pytest.mark.parametrize("kwargs,match", [
    ({"bandwidth_hz": 0.0}, "'bandwidth_hz' must be positive"),
    ({"bandwidth_hz": -3.0}, "'bandwidth_hz' must be positive"),
    ({"bandwidth_hz": math.inf}, "'bandwidth_hz' must be finite"),
    ({"delay_s": -0.001}, "'delay_s' must be non-negative"),
    ({"pade_order": 0}, "'pade_order' must be between 1 and 10"),
    ({"pade_order": 11}, "'pade_order' must be between 1 and 10"),
    ({"pade_order": 2.0}, "'pade_order' must be an integer"),
])
def test_bad_settings(kwargs, match):
    with pytest.raises(InputError, match=match):
        DelayedActuator(**kwargs)


def test_bad_delay_mode():
    with pytest.raises(InputError, match="delay must be"):
        FirstOrderActuator().frequency_response([1.0], delay="approx")
