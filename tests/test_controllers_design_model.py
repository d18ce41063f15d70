"""Design model: exact shaping and weighting filters, covariances against frequency integrals."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import trapezoid

from controllers.design_model import NOISE_INTENSITY, VAN_LOAN_DIRECT_LIMIT, CostWeights, _held_integral, design_model
from controllers.filters import (butterworth_sections, cascade_sections, fit_shaping_filter, iso7096_shaping_filter,
                                 weighting_filter)
from workbench.errors import InputError
from workbench.iso.excitation import ISO7096_CLASSES, iso7096_psd
from workbench.iso.weighting import weighting_response
from workbench.seat.design_context import DesignContext

F = np.geomspace(0.02, 400.0, 40000)


@pytest.fixture(scope="module")
def ctx():
    return DesignContext()


@pytest.fixture(scope="module")
def model(ctx):
    return design_model(ctx, monitor=("seat_acc",))


@pytest.mark.parametrize("name", sorted(ISO7096_CLASSES))
def test_shaping_filter_is_exact(name):
    """|H(j2pi f)|^2 equals the class PSD (Butterworth magnitudes), to 1e-9 of the peak.

    (Far below the high-pass corner the PSD is ~1e-18 of its peak and the
    resolvent evaluation of H loses its relative digits; 1e-9 of the peak is
    still 1e-7 of the smallest value that matters for any r.m.s.)"""
    f = F[::50]
    want = 1.3 ** 2 * iso7096_psd(name, f)
    h = iso7096_shaping_filter(name, 1.3)(2j * np.pi * f)
    assert np.allclose(np.abs(h) ** 2, want, rtol=1e-9, atol=1e-9 * want.max())


@pytest.mark.parametrize("name", ["Wk", "Wd"])
def test_weighting_filter_matches_definition(name):
    f = F[::50]
    got = weighting_filter(name)(2j * np.pi * f)
    assert np.allclose(got, weighting_response(name, f), rtol=1e-9, atol=1e-12)


def test_sections_are_well_scaled():
    """No entry of a filter realisation grows like w^n (companion forms reach ~1e9 here)."""
    sys = cascade_sections(butterworth_sections(2.5, 8, "low"))
    w = 2 * np.pi * 2.5
    assert np.abs(np.asarray(sys.A)).max() < 3 * w
    # Butterworth magnitude at the corner: -3 dB exactly
    assert abs(abs(sys(2j * np.pi * 2.5)) ** 2 - 0.5) < 1e-12


def test_fit_shaping_filter_recovers_a_butterworth_psd():
    f = np.geomspace(0.3, 30, 200)
    g = iso7096_psd("EM8", f)   # HP 4 @ 3 Hz, LP 2 @ 3 Hz, C = 1.45
    sys = fit_shaping_filter(f, g, highpass_order=4, lowpass_order=2)
    c, fh, fl = sys.fit_params
    assert c == pytest.approx(1.45, rel=1e-6) and fh == pytest.approx(3.0, rel=1e-6) and fl == pytest.approx(3.0, rel=1e-6)
    with pytest.raises(InputError, match="positive"):
        fit_shaping_filter(f, -g)


def test_shaping_filter_from_a_record():
    """A 600 s EM8 record (HP 4 @ 3 Hz, LP 2 @ 3 Hz): the fitted filter's r.m.s. within 3 % of the class's."""
    from workbench.iso.excitation import iso7096_excitation
    from controllers.filters import shaping_filter_from_record
    ex = iso7096_excitation("EM8", duration_s=600.0, fs_hz=100.0, seed=5)
    sys = shaping_filter_from_record(ex.acc_mps2, 100.0, highpass_order=4, lowpass_order=2)
    c, fh, fl = sys.fit_params
    assert fh == pytest.approx(3.0, rel=0.05) and fl == pytest.approx(3.0, rel=0.05)
    f = np.geomspace(0.1, 40, 4000)
    rms_fit = np.sqrt(trapezoid(np.abs(sys(2j * np.pi * f)) ** 2, f))
    assert rms_fit == pytest.approx(np.sqrt(trapezoid(iso7096_psd("EM8", f), f)), rel=0.03)
    with pytest.raises(InputError, match="too short"):
        shaping_filter_from_record(ex.acc_mps2[:300], 100.0)


def _freq_rms(resp, psd, f=F):
    return float(np.sqrt(trapezoid(np.abs(resp) ** 2 * psd, f)))


def test_passive_covariance_equals_frequency_integral(ctx, model):
    """Head aw, seat aw and stroke of the passive seat: Lyapunov vs the integral of |W H|^2 G (0.2 %)."""
    g = model.b_noise
    p = sla.solve_continuous_lyapunov(model.a, -NOISE_INTENSITY * g @ g.T)
    plant = ctx.plant()
    h = plant(2j * np.pi * F)
    outs = list(plant.output_labels)
    psd = ctx.input_psd(F)
    wk = weighting_response("Wk", F)
    ref = {"head_aw": _freq_rms(wk * h[outs.index("head_acc"), 0], psd),
           "seat_aw": _freq_rms(wk * h[outs.index("seat_acc"), 0], psd),
           "stroke": _freq_rms(h[outs.index("stroke"), 0], psd)}
    for name, value in ref.items():
        c, _ = model.row(name)
        assert np.sqrt(c @ p @ c) == pytest.approx(value, rel=2e-3), name
    # the independent reference figures for the passive seat on EM1
    assert ref["stroke"] == pytest.approx(0.0186, rel=0.01)
    assert ref["head_aw"] == pytest.approx(1.07, rel=0.01)


def test_closed_loop_covariance_equals_frequency_integral(model):
    """Same check with an LQR closing the loop: covariance vs |C (sI - A + BK)^-1 B|^2 integral."""
    from controllers.riccati import lqr_gain
    q, n, r = model.continuous_cost(CostWeights(0.5, 0.01))
    k, _ = lqr_gain(model.a, model.b_force, q, n, r, discrete=False)
    acl = model.a - model.b_force @ k
    g = model.b_noise
    p = sla.solve_continuous_lyapunov(acl, -NOISE_INTENSITY * g @ g.T)
    f = np.geomspace(0.05, 300, 6000)
    s = 2j * np.pi * f
    x = np.linalg.solve(s[:, None, None] * np.eye(acl.shape[0]) - acl[None], np.broadcast_to(g, (f.size,) + g.shape))
    for name in ("head_aw", "stroke"):
        c, d = model.row(name)
        row = c - d * k[0]
        hz = (x[:, :, 0] @ row)
        assert np.sqrt(row @ p @ row) == pytest.approx(_freq_rms(hz, 1.0, f), rel=3e-3), name


def test_discretised_model_and_cost():
    """Sampled model: ZOH matrices and, as T -> 0, the sampled cost is T times the continuous one."""
    ctx = DesignContext()
    m = design_model(ctx)
    w = CostWeights(1.0, 0.01)
    d = m.discretise(100.0, w)
    assert np.allclose(d.ad, sla.expm(m.a * 0.01), rtol=1e-10, atol=1e-12)
    q, n, r = m.continuous_cost(w)
    fine = m.discretise(1e4, w)
    assert np.allclose(fine.cost_r / 1e-4, r, rtol=1e-3)
    assert np.allclose(fine.cost_q / 1e-4, q, rtol=2e-2, atol=2e-2 * np.abs(q).max())
    assert np.abs(d.cost_n).max() > 0  # the held force couples with the state over a period
    with pytest.raises(InputError, match="rate"):
        m.discretise(0.0, w)
    with pytest.raises(InputError, match="nonsense"):
        m.discretise(1e7, w)


def _closed_form_integral(rates, v, q, t):
    """The integral of e^(F' s) q e^(F s) over [0, t] for F = V diag(-rates) V^-1, in closed form:
    with p = V' q V, element (i, j) of the inner integral is p_ij (1 - e^(-(r_i + r_j) t)) / (r_i + r_j)."""
    p = v.T @ q @ v
    s = rates[:, None] + rates[None, :]
    inner = p * (-np.expm1(-s * t)) / s
    vi = np.linalg.inv(v)
    return vi.T @ inner @ vi


@settings(max_examples=40, deadline=None)
@given(log_rates=st.lists(st.floats(0.0, 6.5), min_size=2, max_size=5),
       mix=st.floats(0.0, 0.3), seed=st.integers(0, 2 ** 16))
def test_held_integral_matches_the_closed_form_for_modes_over_six_decades(log_rates, mix, seed):
    """Van Loan's integral (the design model's sampled cost and process noise) against its closed form, for
    stable modes from 1 to 3e6 rad/s at a 2 ms period (|lambda| T up to 6000: a delay-only truth's actuator
    lag at 50 x 500 Hz is 314, where the direct exponential overflowed and every LQG design on it failed).
    Tolerance 1e-8 of the integral's largest element: the doubling's rounding, far above eps x 2^k."""
    rng = np.random.default_rng(seed)
    n = len(log_rates)
    rates = 10.0 ** np.asarray(log_rates)
    v = np.eye(n) + mix * rng.standard_normal((n, n))
    f = v @ np.diag(-rates) @ np.linalg.inv(v)
    g = rng.standard_normal((n, n))
    q = g @ g.T
    t = 0.002
    want = _closed_form_integral(rates, v, q, t)
    got = _held_integral(f, q, t)
    assert np.all(np.isfinite(got))
    assert np.abs(got - want).max() <= 1e-8 * np.abs(want).max()


def test_held_integral_below_the_limit_is_van_loans_direct_exponential():
    """Below VAN_LOAN_DIRECT_LIMIT the integral is the single exponential's, bit for bit (every design
    before the doubling keeps its gains to the last digit)."""
    rng = np.random.default_rng(4)
    f = rng.standard_normal((6, 6)) * 50.0
    t = 0.002
    assert np.max(np.abs(np.linalg.eigvals(f))) * t < VAN_LOAN_DIRECT_LIMIT
    q = np.eye(6)
    vc = np.zeros((12, 12))
    vc[:6, :6], vc[:6, 6:], vc[6:, 6:] = -f.T, q, f
    ec = sla.expm(vc * t)
    w = ec[6:, 6:].T @ ec[:6, 6:]
    assert np.array_equal(_held_integral(f, q, t), 0.5 * (w + w.T))


@pytest.mark.parametrize("kwargs, pattern", [
    (dict(stroke_weight=-1.0), "not be positive semidefinite"),
    (dict(force_weight=0.0), "positive definite"),
    (dict(stroke_weight=float("nan")), "finite"),
])
def test_weights_must_be_psd(kwargs, pattern):
    with pytest.raises(InputError, match=pattern):
        CostWeights(**kwargs)


def test_limits_must_be_positive():
    with pytest.raises(InputError, match="force_limit_n"):
        DesignContext(force_limit_n=0.0)
    with pytest.raises(InputError, match="stroke_limit_m"):
        DesignContext(stroke_limit_m=-0.01)
