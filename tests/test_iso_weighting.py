"""Tests of the ISO 2631-1 / ISO 8041 frequency weightings.

References used (none written here):
* the analog definition of ISO 8041 (module docstring) - the reference;
* ISO 2631-1:1997 Table 3 weighting factors (x1000) for Wk, Wd and Wf at the
  nominal one-third-octave frequencies, printed to three significant figures;
* ISO 8041 values at the reference frequency 100 rad/s (15.915 Hz), as listed
  by a commercial implementation (ZETLAB "frequency weighting functions").
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from workbench.errors import InputError
from workbench.iso.weighting import (
    WEIGHTING_NAMES,
    WEIGHTINGS,
    apply_weighting,
    design_weighting_filter,
    digital_weighting_error,
    get_weighting,
    minimum_sample_rate_hz,
    one_third_octave_frequencies_hz,
    weighting_magnitude,
    weighting_response,
    weighting_ss,
    weighting_tf,
)

NOMINAL_HZ = [0.1, 0.125, 0.16, 0.2, 0.25, 0.315, 0.4, 0.5, 0.63, 0.8, 1, 1.25, 1.6, 2, 2.5,
              3.15, 4, 5, 6.3, 8, 10, 12.5, 16, 20, 25, 31.5, 40, 50, 63, 80, 100, 125, 160,
              200, 250, 315, 400]
# ISO 2631-1:1997 Table 3, factor x 1000.
TABLE_WK = [31.2, 48.6, 79.0, 121, 182, 263, 352, 418, 459, 477, 482, 484, 494, 531, 631, 804,
            967, 1039, 1054, 1036, 988, 902, 768, 636, 513, 405, 314, 246, 186, 132, 88.7, 54.0,
            28.5, 15.2, 7.9, 3.98, 1.95]
TABLE_WD = [62.4, 97.3, 158, 243, 365, 530, 713, 853, 944, 992, 1011, 1008, 968, 890, 776, 642,
            512, 409, 323, 253, 212, 161, 125, 100, 80.0, 63.2, 49.4, 38.8, 29.5, 21.1, 14.1,
            8.63, 4.55, 2.43, 1.26, 0.64, 0.31]
# Wd at 10 Hz is printed 212; the definition gives 201.7 (neighbours 253 and 161 fall
# smoothly through ~202).  A misprint; the analog definition is the reference.
TABLE_MISPRINTS = {("Wd", 10)}
NOMINAL_WF_HZ = [0.02, 0.025, 0.0315, 0.04, 0.05, 0.063, 0.08, 0.1, 0.125, 0.16, 0.2, 0.25,
                 0.315, 0.4, 0.5, 0.63, 0.8, 1, 1.25, 1.6, 2, 2.5, 3.15, 4]
TABLE_WF = [24.2, 37.7, 59.7, 97.1, 157, 267, 461, 695, 895, 1006, 992, 854, 619, 384, 224, 116,
            53.0, 23.5, 9.98, 3.77, 1.55, 0.64, 0.25, 0.097]


def _rounding_tolerance(value: float) -> float:
    """Half a unit in the last printed digit, relative (``str(value)`` is the printed form)."""
    text = str(value)
    decimals = len(text.split(".")[1]) if "." in text else 0
    return 0.5 * 10.0 ** (-decimals) / value


@pytest.mark.parametrize("name, freqs, table", [
    ("Wk", NOMINAL_HZ, TABLE_WK), ("Wd", NOMINAL_HZ, TABLE_WD), ("Wf", NOMINAL_WF_HZ, TABLE_WF)])
def test_magnitude_matches_iso_2631_table(name, freqs, table):
    got = weighting_magnitude(name, freqs) * 1000.0
    for f, t, g in zip(freqs, table, got):
        if (name, f) in TABLE_MISPRINTS:
            assert abs(g / t - 1) > 0.03  # still documented as a misprint: definition differs
            continue
        # Table rounded to its printed digits (2-4 figures); 0.3 % extra because the
        # table's own calculation rounded the parameters.
        tol = _rounding_tolerance(t) + 0.003
        assert abs(g / t - 1) <= tol, (name, f, t, g)


@pytest.mark.parametrize("name, value", [
    ("Wb", 0.8126), ("Wc", 0.5145), ("Wd", 0.1261), ("We", 0.06287), ("Wj", 1.019)])
def test_iso_8041_reference_frequency_values(name, value):
    # Printed to 4 significant figures: half a unit in the 4th figure is <= 8e-4 relative
    # (0.06287), so 1e-3 relative.
    got = float(weighting_magnitude(name, 100.0 / (2 * math.pi)))
    assert got == pytest.approx(value, rel=1e-3)


def test_wk_peak_and_unity_points():
    # Wk peaks ~1.05 between 5 and 8 Hz (ISO 2631-1 Table 3: 1.054 at 6.3 Hz).
    f = np.linspace(4, 10, 601)
    m = weighting_magnitude("Wk", f)
    assert 6.0 < f[np.argmax(m)] < 7.0
    assert m.max() == pytest.approx(1.0544, abs=1e-3)


def test_wb_and_wm_gains():
    p_b, p_m = WEIGHTINGS["Wb"], WEIGHTINGS["Wm"]
    assert p_b.k == 1.024 and p_m.k == 1.0
    assert p_m.f1_hz == pytest.approx(0.7943, abs=1e-4)
    assert p_m.f3_hz == pytest.approx(5.684, abs=1e-3)


@settings(max_examples=60, deadline=None)
@given(name=st.sampled_from(WEIGHTING_NAMES),
       f=st.floats(min_value=0.01, max_value=1000.0, allow_nan=False))
def test_transfer_function_equals_formula(name, f):
    # Invariant: python-control TF (and its series state space) reproduce the direct
    # formula to rounding (1e-9 relative covers polynomial evaluation at 1 kHz).
    expected = complex(weighting_response(name, f))
    tf_val = complex(np.squeeze(weighting_tf(name)(2j * np.pi * f)))
    ss_val = complex(np.squeeze(weighting_ss(name)(2j * np.pi * f)))
    assert abs(tf_val / expected - 1) < 1e-9
    assert abs(ss_val / expected - 1) < 1e-9


def test_tf_is_python_control():
    tf = weighting_tf("Wk")
    assert isinstance(tf, control.TransferFunction)
    assert tf.isctime()
    # order: 2 (hp) + 2 (lp) + 2 (a-v) + 2 (step) = 8 poles
    assert len(tf.poles()) == 8
    assert np.all(tf.poles().real < 0)


@pytest.mark.parametrize("fs", [200.0, 400.0, 1000.0, 2000.0])
@pytest.mark.parametrize("name", ["Wk", "Wd", "Wj", "Wb", "Wm"])
def test_fft_filter_within_claimed_error(name, fs):
    # Requirement <= 1 % at every third-octave 0.5 Hz .. fs/5; docs/iso.md claims 0.005 %.
    # Measured worst on the default 40 s sines: 4.6e-5 (Wj at 200 Hz), others <= 2.3e-5.
    # The FFT weighting is deterministic to ~1e-15, so the bound sits just above the worst.
    err = digital_weighting_error(name, fs, "fft")
    assert err < 5e-5


@pytest.mark.parametrize("fs", [200.0, 400.0, 1000.0, 2000.0])
@pytest.mark.parametrize("name", WEIGHTING_NAMES)
def test_iir_filter_within_claimed_error(name, fs):
    # Exact frequency response of the sections; requirement 1 %, claimed 0.17 % (docs/iso.md);
    # measured worst 0.1679 % (We at 2 kHz).
    assert digital_weighting_error(name, fs, "iir") < 0.0017


def test_wf_fft_accuracy_low_band():
    # Wf lives below 1 Hz: check 0.05 Hz .. 2 Hz at a low sample rate.
    err = digital_weighting_error("Wf", 20.0, "fft", f_low_hz=0.05, f_high_hz=2.0,
                                  duration_s=400.0)
    assert err < 1e-7  # measured 2.3e-8


def test_discrete_state_space_matches_sos():
    fs = 500.0
    sys = weighting_ss("Wk", fs)
    assert sys.dt == pytest.approx(1 / fs)
    f = np.array([1.0, 5.0, 20.0, 80.0])
    z = np.exp(2j * np.pi * f / fs)
    got = np.abs(np.squeeze(sys(z)))
    np.testing.assert_allclose(got, design_weighting_filter("Wk", fs).magnitude(f), rtol=1e-9)


def test_iir_and_fft_agree_on_rms_of_noise():
    # Same magnitude to < 0.2 % => same r.m.s. of a long noise record to well under 1 %
    # (phase differs; r.m.s. does not depend on phase).
    rng = np.random.default_rng(1)
    fs = 400.0
    x = rng.standard_normal(int(200 * fs))
    a = apply_weighting(x, fs, "Wk", method="fft")[int(20 * fs):]
    b = apply_weighting(x, fs, "Wk", method="iir")[int(20 * fs):]
    assert np.sqrt(np.mean(b**2)) == pytest.approx(np.sqrt(np.mean(a**2)), rel=5e-3)


def test_batch_rows_filtered_independently():
    rng = np.random.default_rng(2)
    x = rng.standard_normal((3, 4000))
    y = apply_weighting(x, 1000.0, "Wd")
    for i in range(3):
        np.testing.assert_allclose(y[i], apply_weighting(x[i], 1000.0, "Wd"), atol=1e-12)


@settings(max_examples=20, deadline=None)
@given(scale=st.floats(min_value=-1e3, max_value=1e3, allow_nan=False).filter(lambda v: abs(v) > 1e-3))
def test_weighting_is_linear(scale):
    rng = np.random.default_rng(3)
    x = rng.standard_normal(2000)
    y1 = apply_weighting(scale * x, 250.0, "Wk")
    y2 = scale * apply_weighting(x, 250.0, "Wk")
    np.testing.assert_allclose(y1, y2, rtol=1e-9, atol=1e-12 * abs(scale))


def test_unknown_weighting_lists_valid_names():
    with pytest.raises(InputError, match="unknown weighting 'Wz'.*Wk, Wd"):
        get_weighting("Wz")
    with pytest.raises(InputError):
        apply_weighting(np.zeros(10), 1000.0, "nope")


def test_case_insensitive_lookup():
    assert get_weighting("wk") is WEIGHTINGS["Wk"]


def test_sample_rate_too_low():
    assert minimum_sample_rate_hz("Wk") == 200.0
    assert minimum_sample_rate_hz("Wf") == pytest.approx(1.26)
    with pytest.raises(InputError, match="too low for Wk: need at least 200 Hz"):
        apply_weighting(np.zeros(100), 100.0, "Wk")
    with pytest.raises(InputError, match="too low"):
        design_weighting_filter("Wd", 150.0)
    # Wf is fine at 10 Hz
    apply_weighting(np.zeros(100), 10.0, "Wf")


def test_bad_signal_and_method():
    with pytest.raises(InputError, match="NaN"):
        apply_weighting(np.array([0.0, np.nan]), 1000.0)
    with pytest.raises(InputError, match="unknown method"):
        apply_weighting(np.zeros(10), 1000.0, method="magic")
    with pytest.raises(InputError, match="empty"):
        apply_weighting(np.zeros(0), 1000.0)


def test_third_octave_frequencies():
    f = one_third_octave_frequencies_hz(0.5, 40.0)
    assert f[0] == pytest.approx(10 ** -0.3)
    assert f[-1] == pytest.approx(10 ** 1.6)
    assert len(f) == 20
