"""controllers.margins evaluates the loop gain's frequency response as a partial-fraction sum on the balanced
loop matrix's eigenbasis (a dense solve per block of points when that basis is ill-conditioned); both agree
with the per-point solve python-control's frequency_response does (without slycot), kept here as the reference."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controllers.lqg import design_lqg
import controllers.margins as margins_module
from controllers.margins import _grid, _response, loop_gain, loop_margins, margin_summary
from workbench.seat.coupling import coupled_vertical_plant
from workbench.seat.design_context import DesignContext

RATE_HZ = 500.0


def test_batched_response_is_python_controls():
    """The default LQG's loop (61 states) on the margins' 3000-point grid: python-control's response to 1e-10 of
    the peak (the partial-fraction sum's rounding, about eps times the eigenbasis' condition number, 9e3;
    its a-priori estimate, 8e-12)."""
    lqg = design_lqg(DesignContext(controller_rate_hz=RATE_HZ))
    lg = loop_gain(coupled_vertical_plant(), lqg.small_signal_law(), lqg.measurement_names, RATE_HZ)
    w = _grid(RATE_HZ, 3000)
    want = np.squeeze(control.frequency_response(lg, w).complex)
    got = _response(lg, w)
    assert np.max(np.abs(got - want)) <= 1e-10 * np.max(np.abs(want))
    summary = margin_summary(coupled_vertical_plant(), lqg.small_signal_law(), lqg.measurement_names, RATE_HZ)
    margins = loop_margins(coupled_vertical_plant(), lqg.small_signal_law(), lqg.measurement_names, RATE_HZ,
                           n_points=3000)
    assert summary["phase_margin_deg"] == margins["phase_margin_deg"]  # one response, one computation
    peak = float(np.max(np.abs(1.0 / (1.0 + want))))
    assert abs(summary["sensitivity_peak"] - peak) <= 1e-10 * peak


def _per_point(lg, w):
    """The reference: ``C (z I - A)^-1 B + D`` by one dense solve per frequency point, a Python loop."""
    a, b, c, d = (np.asarray(m, dtype=float) for m in (lg.A, lg.B, lg.C, lg.D))
    eye = np.eye(a.shape[0])
    return np.array([(c @ np.linalg.solve(z * eye - a, b))[0, 0] + d[0, 0]
                     for z in np.exp(1j * np.asarray(w) * float(lg.dt))])


def _default_loop():
    lqg = design_lqg(DesignContext(controller_rate_hz=RATE_HZ))
    return lqg, loop_gain(coupled_vertical_plant(), lqg.small_signal_law(), lqg.measurement_names, RATE_HZ)


@pytest.mark.parametrize("error_max", [margins_module.EIG_ERROR_MAX, -1.0])  # partial fractions; dense fallback
def test_response_equals_the_per_point_loop(monkeypatch, error_max):
    """Every point of the default LQG's loop (61 states, 3000 points) within 1e-10 of the loop's own value."""
    monkeypatch.setattr(margins_module, "EIG_ERROR_MAX", error_max)
    _, lg = _default_loop()
    w = _grid(RATE_HZ, 3000)
    want = _per_point(lg, w)
    got = _response(lg, w)
    assert np.max(np.abs(got - want) / np.abs(want)) <= 1e-10


def test_margin_summary_equals_the_per_point_loop(monkeypatch):
    """The report's margins of the default LQG: each number within 1e-9 relative of the per-point loop's."""
    lqg, _ = _default_loop()
    args = (coupled_vertical_plant(), lqg.small_signal_law(), lqg.measurement_names, RATE_HZ)
    got = margin_summary(*args)
    monkeypatch.setattr(margins_module, "_response", _per_point)
    want = margin_summary(*args)
    assert got["stable"] == want["stable"] and got["stable"]
    for key in ("spectral_radius", "phase_margin_deg", "delay_margin_s", "crossover_hz", "sensitivity_peak",
                "gain_margin_db"):
        if want[key] is None:
            assert got[key] is None, key
        else:
            assert math.isclose(got[key], want[key], rel_tol=1e-9), (key, got[key], want[key])


@settings(max_examples=40, deadline=None)
@given(n=st.integers(2, 10), seed=st.integers(0, 2**31 - 1), coupling=st.floats(0.0, 1.0),
       scale_exp=st.integers(0, 6), gap_exp=st.floats(-10.0, -1.0))
def test_response_random_loops(n, seed, coupling, scale_exp, gap_exp):
    """Random stable discrete loops, states on scales 1 to 1e6 apart, some nearly defective (two poles 1e-10 to
    0.1 apart, coupled): within 1e-9 of the per-point loop's peak, by whichever path _response takes."""
    rng = np.random.default_rng(seed)
    poles = rng.uniform(-0.95, 0.98, n)
    poles[1] = poles[0] + 10.0 ** gap_exp  # two close poles ...
    a = np.diag(poles) + np.triu(rng.normal(size=(n, n)), 1) * coupling  # ... coupled: nearly defective
    q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    s = np.diag(10.0 ** rng.uniform(0, scale_exp, n))
    a = s @ q @ a @ q.T @ np.linalg.inv(s)
    lg = control.ss(a, rng.normal(size=(n, 1)), rng.normal(size=(1, n)), rng.normal(size=(1, 1)), 1.0 / RATE_HZ)
    w = _grid(RATE_HZ, 400)
    want = _per_point(lg, w)
    assert np.max(np.abs(_response(lg, w) - want)) <= 1e-9 * np.max(np.abs(want))
