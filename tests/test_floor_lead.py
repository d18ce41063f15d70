"""The lead on the law's floor path (``floor_lead_s``, issue 23's twenty-third pass), and the same pass's price on the
high-passed force (``force_hf_weight = 5``).

The design model's floor accelerometer reads the floor through a first-order lag ``1 / (1 + tau s)``; a filter
designed on it inverts the lag, so the law acts on a floor ``tau`` ahead of the reading.  The floor is exogenous
(no force of the seat moves it), so the loop broken at the force is what it was.  Checked against closed forms:
the reading's transfer is exactly the lag; at low frequency, where the filter trusts the reading, the law's floor
response is the old one times ``1 + j w tau``; the loop's delay margin does not move.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from controllers.design_model import design_model
from controllers.lqg import design_lqg
from controllers.margins import loop_margins
from controllers.mpc_osqp import design_mpc_osqp
from controllers.options import ACTIVE_DEFAULTS, pop_common_options
from workbench.errors import InputError
from workbench.seat.actuator import DelayedActuator
from workbench.seat.design_context import DesignContext

RATE_HZ = 500.0
CTX = DesignContext(controller_rate_hz=RATE_HZ)


def _reading_response(model, f_hz):
    """The floor accelerometer row's response to the floor's first white-noise input at ``f_hz``."""
    c, d = model.row("floor_acc")
    s = 2j * math.pi * f_hz
    return complex(c @ np.linalg.solve(s * np.eye(model.n_states) - model.a, model.b_noise[:, 0]))


@pytest.mark.parametrize("tau", [0.002, 0.005, 0.02])
def test_the_models_reading_is_the_floor_through_the_lag(tau):
    """Reading with the lag over reading without it = ``1 / (1 + j w tau)`` to 1e-9 (the same shaping filter
    drives both), from 0.5 to 100 Hz; the lag's state enters no other row."""
    plain, lagged = design_model(CTX), design_model(CTX, floor_lead_s=tau)
    assert lagged.n_states == plain.n_states + 1 and "floor_sensor" in lagged.blocks
    for f in (0.5, 2.0, 10.0, 40.0, 100.0):
        ratio = _reading_response(lagged, f) / _reading_response(plain, f)
        assert ratio == pytest.approx(1.0 / (1.0 + 2j * math.pi * f * tau), rel=1e-9)
    lag = lagged.blocks["floor_sensor"]
    for name, (c, _) in lagged.rows.items():
        if name != "floor_acc":
            assert np.all(c[lag] == 0.0), name


def _floor_response(ctl, f_hz):
    """The linear law's force per unit floor acceleration at ``f_hz`` (its sampled transfer)."""
    j = list(ctl.measurement_names).index("floor_acc")
    z = np.exp(2j * math.pi * f_hz / RATE_HZ)
    a, b, c, d = ctl.a, ctl.b, ctl.c, ctl.d
    return complex((c @ np.linalg.solve(z * np.eye(a.shape[0]) - a, b[:, j]) + d[:, j])[0])


def _delay_margins(first, second):
    """(first's, second's) delay margin at the force, s, on the nominal plant and with an unmodelled 20 Hz + 5 ms or
    8 Hz + 30 ms actuator on the 55 and 100 kg occupants; both loops stable on each."""
    from workbench.study.occupants import _scaled

    plants = [CTX.plant()]
    for act in (DelayedActuator(bandwidth_hz=20.0, delay_s=0.005), DelayedActuator(bandwidth_hz=8.0, delay_s=0.03)):
        for mass in (55.2, 100.0):
            plants.append(dataclasses.replace(CTX, human=_scaled(CTX.human, mass / CTX.human.total_mass_kg, None),
                                              actuator=act).plant())
    out = []
    for plant in plants:
        a, b = (loop_margins(plant, c.linear_law(), c.measurement_names, RATE_HZ, n_points=1500)
                for c in (first, second))
        assert a["stable"] and b["stable"]
        out.append((a["delay_margin_s"], b["delay_margin_s"]))
    return out


@pytest.mark.parametrize("tau", [0.005, 0.01])
def test_the_law_leads_the_floor_by_tau_where_the_filter_trusts_the_reading(tau):
    """From 0.5 to 5 Hz the LQG's floor-to-force response with the lead is the one without it times
    ``1 + j w tau``: phase within 8 % of ``atan(w tau)`` and gain within 4 % of 1 (measured: 0.85 against
    0.90 degrees at 0.5 Hz and 5 ms, 5.5 % the worst; 17.95 against 17.44 at 5 Hz and 10 ms; gain 1.004-1.034).  Above, where the reading's
    noise takes over, the filter rolls the lead off (at 50 Hz and 10 ms: 42 degrees, not 72)."""
    plain = design_lqg(CTX, endstop_guard=False, floor_lead_s=0.0)
    lead = design_lqg(CTX, endstop_guard=False, floor_lead_s=tau)
    for f in (0.5, 1.0, 2.0, 5.0):
        ratio = _floor_response(lead, f) / _floor_response(plain, f)
        want = math.atan(2.0 * math.pi * f * tau)
        assert abs(np.angle(ratio) - want) <= 0.08 * want
        assert abs(abs(ratio) - 1.0) <= 0.04
    high = _floor_response(lead, 50.0) / _floor_response(plain, 50.0)
    assert np.angle(high) < 0.75 * math.atan(2.0 * math.pi * 50.0 * tau)


def test_the_loop_at_the_force_keeps_its_margins():
    """The floor does not depend on the force, so the lead changes the law's floor path, not the loop: the
    delay margin on the nominal plant and with an unmodelled 20 Hz + 5 ms or 8 Hz + 30 ms actuator, on the
    55 kg and 100 kg occupants, within 0.3 ms of the law without it (measured 13.5, 15.3-15.4, 76.6-76.7,
    12.1, 53.3-53.4 ms both ways)."""
    plain = design_lqg(CTX, endstop_guard=False, floor_lead_s=0.0)
    lead = design_lqg(CTX, endstop_guard=False)  # the default 3 ms
    assert lead.design.model.n_states == plain.design.model.n_states + 1
    for a, b in _delay_margins(plain, lead):
        assert b == pytest.approx(a, abs=3e-4)


@settings(max_examples=6, deadline=None)
@given(tau=st.just(0.0) | st.floats(min_value=1e-3, max_value=0.03))
def test_any_lead_keeps_the_nominal_loop_stable(tau):
    """Stability for no lead and every lead from 1 to 30 ms: the nominal closed loop's spectral radius below 1."""
    from workbench.simulation import SimulationSettings, Simulator

    ctl = design_lqg(CTX, endstop_guard=False, floor_lead_s=tau)
    lam = np.linalg.eigvals(Simulator(CTX.plant(pade=False), ctl, SimulationSettings(controller_rate_hz=RATE_HZ))
                            .closed_loop()[0])
    assert float(np.max(np.abs(lam))) < 1.0


def test_the_active_families_default_to_3_ms_and_a_design_on_a_lag_takes_none():
    """lqg and the MPCs default to 3 ms; where the design models the actuator's lag (``design_on`` a lagging
    truth, ``design_lag_hz``) the lead it stands in for is not added."""
    assert ACTIVE_DEFAULTS["floor_lead_s"] == 0.003
    assert "floor_sensor" in design_lqg(CTX, endstop_guard=False).design.model.blocks
    assert "floor_sensor" in design_mpc_osqp(CTX, endstop_guard=False).design.model.blocks
    lagging = dataclasses.replace(CTX, actuator=DelayedActuator(bandwidth_hz=20.0, delay_s=0.005))
    assert "floor_sensor" not in design_lqg(lagging, endstop_guard=False).design.model.blocks
    assert "floor_sensor" not in design_lqg(CTX, endstop_guard=False, design_lag_hz=25.0).design.model.blocks
    common = pop_common_options({}, "lqg", ACTIVE_DEFAULTS)
    assert common.floor_lead_for(CTX) == 0.003 and common.floor_lead_for(lagging) == 0.0


def test_a_negative_lead_is_one_line_naming_the_option():
    with pytest.raises(InputError) as err:
        design_lqg(CTX, floor_lead_s=-0.001)
    text = str(err.value)
    assert "floor_lead_s" in text and "\n" not in text


def test_the_price_on_the_high_passed_force_keeps_or_adds_margin():
    """``force_hf_weight = 5`` (the LQG's and the MPCs' default since the same pass) prices the force above 10 Hz:
    the delay margin at the force is at least the unpriced law's on the nominal plant and with an unmodelled
    20 Hz + 5 ms or 8 Hz + 30 ms actuator, 55 and 100 kg (measured 13.5 / 15.5 / 77.2 / 12.4 / 53.9 ms against
    13.5 / 15.4 / 76.6 / 12.1 / 53.3)."""
    assert ACTIVE_DEFAULTS["force_hf_weight"] == 5.0
    plain = design_lqg(CTX, endstop_guard=False, force_hf_weight=0.0)
    priced = design_lqg(CTX, endstop_guard=False)
    assert "force_lowpass" in priced.design.model.blocks and "force_lowpass" not in plain.design.model.blocks
    for a, b in _delay_margins(plain, priced):
        assert b >= a - 5e-5
