"""Tests of the ISO 2631-1 evaluation: closed-form results and invariants."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from workbench.errors import InputError
from workbench.iso.evaluation import (
    COMFORT_RANGES_MPS2,
    comfort_category,
    comfort_labels,
    crest_factor,
    daily_exposure_a8,
    daily_exposure_vdv,
    evaluate_acceleration,
    evaluate_weighted,
    exposure_status,
    health_factor,
    mtvv,
    rms,
    running_rms,
    seat_effective_amplitude_transmissibility,
    vector_sum,
    vibration_dose_value,
)
from workbench.iso.weighting import apply_weighting, weighting_magnitude

FS = 1000.0
# The slowest pole of Wk decays at 1.78 1/s: after 12 s the start-up transient is
# below e^-21 ~ 1e-9 of the input, so the rest of the record is steady state.
SETTLE_S = 12.0


def _sine(f_hz, seconds, fs=FS, amplitude=1.0):
    t = np.arange(int(round(seconds * fs))) / fs
    return amplitude * np.sin(2 * np.pi * f_hz * t)


def _steady_weighted(x, fs=FS, name="Wk"):
    return apply_weighting(x, fs, name)[int(SETTLE_S * fs):]


def test_sine_aw_crest_and_vdv_ratio_closed_form():
    # Unit sine at 5 Hz: aw = |Wk(5)|/sqrt2, crest sqrt2, VDV/(aw T^1/4) = 1.5^1/4.
    # Steady part is 40 s = 200 whole periods, so the discrete sums are exact to
    # rounding; 1e-6 covers the 1e-9 transient residue and the filter's 1e-7 error.
    w = _steady_weighted(_sine(5.0, SETTLE_S + 40.0))
    ev = evaluate_weighted(w, FS, "Wk")
    assert ev.aw_mps2 == pytest.approx(float(weighting_magnitude("Wk", 5.0)) / math.sqrt(2), rel=1e-6)
    # Peak of a sampled sine: 5 Hz at 1 kHz hits within cos(pi*5/1000) of the crest.
    assert ev.crest_factor == pytest.approx(math.sqrt(2), rel=2e-4)
    assert ev.vdv_ratio == pytest.approx(1.5 ** 0.25, rel=1e-6)
    # MTVV of a steady sine equals aw (every 1 s window holds 5 whole periods).
    assert ev.mtvv_ratio == pytest.approx(1.0, rel=1e-6)
    assert not ev.additional_methods_needed


def test_sine_through_top_level_with_transient():
    # The same sine switched on at t = 0: the start-up transient of the 0.4 Hz
    # high-pass (decay 1.78 1/s, energy ~0.5 s of signal) changes aw by < 0.1 % on 60 s.
    ev = evaluate_acceleration(_sine(5.0, 60.0), FS, "Wk")
    assert ev.aw_mps2 == pytest.approx(float(weighting_magnitude("Wk", 5.0)) / math.sqrt(2), rel=1e-3)
    assert ev.duration_s == 60.0


def test_gaussian_noise_vdv_ratio():
    # Gaussian: E[a^4] = 3 sigma^4, so VDV/(aw T^1/4) -> 3^1/4.  Kurtosis of 600 s of
    # Wk-weighted noise (~2*B*T ~ 2e4 independent samples) has a relative standard error
    # of ~1 %, i.e. 0.25 % on the fourth root; 1.5 % is 6 sigma.
    rng = np.random.default_rng(12345)
    x = rng.standard_normal(int(600 * FS))
    ev = evaluate_acceleration(x, FS, "Wk")
    assert ev.vdv_ratio == pytest.approx(3 ** 0.25, rel=0.015)
    assert ev.vdv_ratio < 1.75 and ev.mtvv_ratio < 1.5
    assert not ev.additional_methods_needed


def test_shock_needs_additional_methods():
    # A 0.5 s burst of 5 Hz in 60 s of silence: MTVV/aw ~ sqrt(60/1)*..., far above 1.5.
    x = np.zeros(int(60 * FS))
    x[30000:30500] = _sine(5.0, 0.5, amplitude=5.0)
    ev = evaluate_acceleration(x, FS)
    assert ev.mtvv_ratio > 1.5 and ev.vdv_ratio > 1.75
    assert ev.additional_methods_needed
    assert ev.crest_factor > 9 and ev.crest_factor_above_9


@settings(max_examples=15, deadline=None)
@given(scale=st.floats(min_value=1e-3, max_value=1e3), sign=st.sampled_from([-1.0, 1.0]))
def test_aw_vdv_mtvv_scale_linearly(scale, sign):
    rng = np.random.default_rng(7)
    x = rng.standard_normal(int(5 * 250))
    a = evaluate_acceleration(x, 250.0)
    b = evaluate_acceleration(sign * scale * x, 250.0)
    for field in ("aw_mps2", "vdv_mps175", "mtvv_mps2", "peak_mps2"):
        assert getattr(b, field) == pytest.approx(scale * getattr(a, field), rel=1e-9)
    for field in ("crest_factor", "mtvv_ratio", "vdv_ratio"):
        assert getattr(b, field) == pytest.approx(getattr(a, field), rel=1e-9)


@settings(max_examples=20, deadline=None)
@given(tones=st.lists(st.tuples(st.integers(min_value=1, max_value=80),   # frequency, 0.5 Hz steps
                                st.floats(min_value=0.0, max_value=3.0)),  # amplitude
                      min_size=1, max_size=5, unique_by=lambda t: t[0]))
def test_parseval_time_vs_frequency_domain(tones):
    # Multi-tone with whole periods in the 20 s steady part: time-domain aw^2 must equal
    # sum A_i^2 |W(f_i)|^2 / 2 (Parseval).  1e-6 relative as in the sine test.
    fs = 400.0
    t = np.arange(int((SETTLE_S + 20.0) * fs)) / fs
    x = np.zeros_like(t)
    expected = 0.0
    for k, amp in tones:
        f = 0.5 * k
        x += amp * np.cos(2 * np.pi * f * t + 0.3 * k)
        expected += 0.5 * amp**2 * float(weighting_magnitude("Wk", f)) ** 2
    w = _steady_weighted(x, fs)
    if expected == 0.0:
        assert rms(w) < 1e-9
    else:
        assert rms(w) ** 2 == pytest.approx(expected, rel=1e-6)


def test_running_rms_linear_matches_naive_loop():
    rng = np.random.default_rng(3)
    x = rng.standard_normal(3000)
    got = running_rms(x, 1000.0, 1.0, "linear")
    naive = np.array([math.sqrt(np.mean(x[i:i + 1000] ** 2)) for i in range(len(x) - 999)])
    np.testing.assert_allclose(got, naive, rtol=1e-10)


def test_mtvv_of_one_second_burst():
    # A burst of exactly 1 s (10 whole periods) of amplitude A in silence: the window that
    # holds it gives A/sqrt2 exactly (rounding only).
    x = np.zeros(5000)
    x[2000:3000] = 3.0 * np.sin(2 * np.pi * 10 * np.arange(1000) / 1000.0)
    assert mtvv(x, 1000.0) == pytest.approx(3.0 / math.sqrt(2), rel=1e-12)


def test_exponential_running_rms_step_response():
    # Constant a^2 = 1 from 0: y[n] = 1 - beta^(n+1), beta = exp(-1/(tau fs)).
    fs = 100.0
    y = running_rms(np.ones(500), fs, 1.0, "exponential")
    n = np.arange(500)
    np.testing.assert_allclose(y**2, 1 - np.exp(-(n + 1) / fs), rtol=1e-12)
    # After 1 s: 1 - 1/e of the mean square (continuous-time definition, step dt/tau).
    assert y[99] ** 2 == pytest.approx(1 - math.exp(-1), rel=1e-12)


def test_vdv_of_sine_closed_form():
    # VDV^4 = 3/8 A^4 T for whole periods.
    x = _sine(2.0, 10.0, amplitude=2.0)
    assert vibration_dose_value(x, FS) == pytest.approx((3 / 8 * 16 * 10.0) ** 0.25, rel=1e-9)


def test_crest_factor_and_rms_helpers():
    x = _sine(5.0, 1.0)  # peak sampled exactly at t = 0.05 s (sample 50)
    assert crest_factor(x) == pytest.approx(math.sqrt(2), rel=1e-9)
    assert rms(x) == pytest.approx(1 / math.sqrt(2), rel=1e-9)
    assert math.isnan(crest_factor(np.zeros(10)))


def test_batch_evaluation_matches_rows():
    rng = np.random.default_rng(5)
    x = rng.standard_normal((3, 3000))
    batch = evaluate_acceleration(x, 500.0, "Wd", axis="x")
    assert len(batch) == 3
    for row, ev in zip(x, batch):
        single = evaluate_acceleration(row, 500.0, "Wd", axis="x")
        assert ev.aw_mps2 == pytest.approx(single.aw_mps2, rel=1e-10)
        assert ev.vdv_mps175 == pytest.approx(single.vdv_mps175, rel=1e-10)
        assert ev.mtvv_mps2 == pytest.approx(single.mtvv_mps2, rel=1e-10)
        assert ev.health_factor == 1.4


def test_health_factors_and_vector_sum():
    assert health_factor("x") == 1.4 and health_factor("Y") == 1.4 and health_factor("z") == 1.0
    assert vector_sum(0.3, 0.4, 0.5) == pytest.approx(math.sqrt(0.42**2 + 0.56**2 + 0.25))
    with pytest.raises(InputError, match="unknown axis"):
        health_factor("w")


@pytest.mark.parametrize("aw, label", [
    (0.1, "not uncomfortable"), (0.315, "a little uncomfortable"), (0.55, "a little uncomfortable"),
    (0.57, "fairly uncomfortable"), (0.9, "uncomfortable"), (1.5, "very uncomfortable"),
    (2.3, "extremely uncomfortable"), (10.0, "extremely uncomfortable")])
def test_comfort_single_label(aw, label):
    assert comfort_category(aw) == label


def test_comfort_labels_overlap():
    assert comfort_labels(0.55) == ("a little uncomfortable", "fairly uncomfortable")
    assert comfort_labels(0.2) == ("not uncomfortable",)
    assert comfort_labels(2.2) == ("very uncomfortable", "extremely uncomfortable")
    # The single label is always among the applicable ones.
    for a in np.geomspace(0.01, 10, 300):
        assert comfort_category(a) in comfort_labels(a)
    assert len(COMFORT_RANGES_MPS2) == 6


def test_daily_exposure_and_directive_values():
    # 1 m/s^2 for 2 h on z: A(8) = 1 * sqrt(2/8) = 0.5 (exactly the action value: not above).
    assert daily_exposure_a8(1.0, 2 * 3600.0) == pytest.approx(0.5)
    assert exposure_status(0.5, 0.5, 1.15) == "below action value"
    assert exposure_status(0.6, 0.5, 1.15) == "above action value"
    assert exposure_status(1.2, 0.5, 1.15) == "above limit value"
    # x axis: factor 1.4
    assert daily_exposure_a8(1.0, 8 * 3600.0, k=1.4) == pytest.approx(1.4)
    # VDV scales with the fourth root of time: 16x longer doubles it.
    assert daily_exposure_vdv(5.0, 600.0, 16 * 600.0) == pytest.approx(10.0)


def test_evaluation_exposure_fields():
    x = _sine(5.0, 20.0, amplitude=2.0)
    ev = evaluate_acceleration(x, FS, exposure_duration_s=8 * 3600.0)
    assert ev.a8_mps2 == pytest.approx(ev.aw_mps2)
    assert ev.a8_status == "above limit value"  # ~1.47 m/s^2 > 1.15
    assert ev.vdv_exposure_mps175 == pytest.approx(ev.vdv_mps175 * (8 * 3600 / 20.0) ** 0.25)
    assert ev.vdv_status == "above limit value"
    d = ev.to_dict()
    assert d["comfort"] == ev.comfort and isinstance(d["comfort_labels"], list)


def test_seat_of_scaled_signal_is_the_scale():
    rng = np.random.default_rng(9)
    floor = rng.standard_normal(int(30 * 500))
    res = seat_effective_amplitude_transmissibility(0.6 * floor, floor, 500.0, "Wk")
    # Linearity: exact to rounding.
    assert res.seat_rms == pytest.approx(0.6, rel=1e-12)
    assert res.seat_vdv == pytest.approx(0.6, rel=1e-12)
    assert res.seat_rms_percent == pytest.approx(60.0, rel=1e-12)


def test_seat_of_sine_through_transmissibility():
    # Seat = floor sine at 2 Hz amplified by 1.8 (a suspension near resonance):
    # both signals carry the same weighting factor, so SEAT = 1.8.
    floor = _sine(2.0, 30.0)
    res = seat_effective_amplitude_transmissibility(1.8 * floor, floor, FS, "Wk")
    assert res.seat_rms == pytest.approx(1.8, rel=1e-12)
    assert res.seat.aw_mps2 == pytest.approx(1.8 * res.floor.aw_mps2, rel=1e-12)


def test_seat_bad_inputs():
    with pytest.raises(InputError, match="equal length"):
        seat_effective_amplitude_transmissibility(np.ones(3000), np.ones(2000), 1000.0)
    with pytest.raises(InputError, match="zero weighted vibration"):
        seat_effective_amplitude_transmissibility(np.ones(3000), np.zeros(3000), 1000.0)


def test_bad_inputs():
    with pytest.raises(InputError, match="shorter than the 1 s running r.m.s. window"):
        evaluate_acceleration(np.ones(500), 1000.0)
    with pytest.raises(InputError, match="shorter"):
        running_rms(np.ones(10), 100.0)
    with pytest.raises(InputError, match="NaN"):
        evaluate_acceleration(np.array([1.0, np.nan] * 1000), 1000.0)
    with pytest.raises(InputError, match="unknown weighting"):
        evaluate_acceleration(np.ones(2000), 1000.0, "Wq")
    with pytest.raises(InputError, match="too low"):
        evaluate_acceleration(np.ones(2000), 150.0, "Wk")
    with pytest.raises(InputError, match="unknown method"):
        running_rms(np.ones(2000), 1000.0, method="box")


def test_evaluate_weighted_reports_exactly_what_the_helpers_compute():
    """The evaluation runs the tested helpers' code: every metric equals the helper's, bit for bit."""
    rng = np.random.default_rng(3)
    fs = 500.0
    w = rng.standard_normal((2, 5000)) * np.array([[0.4], [1.3]])
    w[1, 2000:2100] += 6.0  # a shock in the second row: MTVV and VDV ratios differ from the first
    evs = evaluate_weighted(w, fs, "Wk", "x", exposure_duration_s=4 * 3600.0)
    for i, ev in enumerate(evs):
        assert ev.aw_mps2 == rms(w[i])
        assert ev.vdv_mps175 == vibration_dose_value(w[i], fs)
        assert ev.mtvv_mps2 == mtvv(w[i], fs)
        assert ev.mtvv_exponential_mps2 == mtvv(w[i], fs, method="exponential")
        assert ev.crest_factor == crest_factor(w[i])
        assert ev.a8_mps2 == pytest.approx(daily_exposure_a8(rms(w[i]), 4 * 3600.0, 1.4), rel=1e-15)
        assert ev.vdv_exposure_mps175 == pytest.approx(
            daily_exposure_vdv(vibration_dose_value(w[i], fs), 10.0, 4 * 3600.0, 1.4), rel=1e-15)
    assert evs[1].mtvv_ratio > evs[0].mtvv_ratio + 0.5
