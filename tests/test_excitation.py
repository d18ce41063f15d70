"""Tests of the standard floor excitations (ISO 7096, ISO 8608, sines, sweeps, shocks)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal as sg
from scipy.integrate import trapezoid

from workbench.errors import InputError
from workbench.iso.excitation import (
    ISO7096_CLASSES,
    ISO8608_CLASSES_M3,
    QuarterCarParameters,
    bump_excitation,
    half_sine_shock,
    iso7096_excitation,
    iso7096_psd,
    iso8608_acceleration_psd,
    iso8608_displacement_psd,
    iso8608_excitation,
    pothole_excitation,
    psd_check,
    quarter_car_acceleration_response,
    random_excitation_from_psd,
    sine_excitation,
    swept_sine_excitation,
)


def _butter_band_power(psd_fn, band_hz, f_max=200.0):
    """Power of a PSD through an 8-pole Butterworth band-pass (as the HVLab toolbox does)."""
    f = np.linspace(1e-4, f_max, 200_001)
    b, a = sg.butter(4, 2 * np.pi * band_hz[0], "high", analog=True)
    _, hh = sg.freqs(b, a, worN=2 * np.pi * f)
    b, a = sg.butter(4, 2 * np.pi * band_hz[1], "low", analog=True)
    _, hl = sg.freqs(b, a, worN=2 * np.pi * f)
    return trapezoid(psd_fn(f) * np.abs(hh * hl) ** 2, f)


@pytest.mark.parametrize("name", list(ISO7096_CLASSES))
def test_iso7096_generated_psd_within_10_percent(name):
    # The check: Welch (20 s Hann segments, 0.05 Hz resolution; 1 h record gives
    # ~700 segments) within +-10 % of the target over the band holding 95 % of the power.
    # Measured <= 1.8 % (seed 11); 10 % is the requirement (and ISO 7096's tolerance scale).
    ex = iso7096_excitation(name, duration_s=3600.0, fs_hz=100.0, seed=11)
    check = psd_check(ex, segment_s=20.0)
    assert check.max_relative_deviation < 0.10
    assert check.max_deviation_of_peak < 0.10
    # r.m.s. equals sqrt(integral of target) by construction (exact amplitudes per bin).
    assert check.rms_ratio == pytest.approx(1.0, rel=1e-9)


@pytest.mark.parametrize("name", list(ISO7096_CLASSES))
def test_iso7096_table_consistent_with_hvlab_rms(name):
    # Independent cross-check of the transcribed C values: the HVLab signal generator
    # scales each class to an r.m.s. in a band; the PSD must imply the same within 1.5 %
    # (printed to 3 figures), except EM7, whose PSD gives 4.4 % less (documented).
    c = ISO7096_CLASSES[name]
    rms = math.sqrt(_butter_band_power(lambda f: iso7096_psd(name, f), c.reference_band_hz))
    tol = 0.05 if name == "EM7" else 0.015
    assert rms == pytest.approx(c.reference_rms_mps2, rel=tol)


def test_iso7096_psd_shape():
    # Butterworth magnitudes: at the corners the HP (order n) and LP factors are 1/2 each.
    c = ISO7096_CLASSES["EM6"]   # 6.5 Hz HP, 9 Hz LP, both 2nd order
    rh = 1 / 2
    rl = 1 / (1 + (c.highpass_hz / c.lowpass_hz) ** 4)
    assert iso7096_psd("EM6", c.highpass_hz) == pytest.approx(c.c_m2ps4_per_hz * rh * rl, rel=1e-12)
    assert iso7096_psd("em6", 0.0) == 0.0


def test_seeding():
    a = iso7096_excitation("EM3", 60.0, 100.0, seed=5)
    b = iso7096_excitation("EM3", 60.0, 100.0, seed=5)
    c = iso7096_excitation("EM3", 60.0, 100.0, seed=6)
    d = iso7096_excitation("EM3", 60.0, 100.0, seed=np.random.default_rng(5))
    np.testing.assert_array_equal(a.acc_mps2, b.acc_mps2)
    np.testing.assert_array_equal(a.acc_mps2, d.acc_mps2)
    assert not np.allclose(a.acc_mps2, c.acc_mps2)
    assert a.time_s[1] == pytest.approx(0.01) and len(a.time_s) == 6000


def test_iso8608_displacement_psd_values():
    # Class C at n = n0 = 0.1 cycle/m: Gd = 256e-6 m^3; at 20 m/s, f = 2 Hz -> G = Gd/v.
    assert iso8608_displacement_psd("C", 2.0, 20.0) == pytest.approx(256e-6 / 20.0, rel=1e-12)
    # waviness 2: four times the spatial frequency -> 1/16
    assert iso8608_displacement_psd("C", 8.0, 20.0) == pytest.approx(256e-6 / 20.0 / 16, rel=1e-12)
    # outside 0.011..2.83 cycle/m
    assert iso8608_displacement_psd("C", 0.1, 20.0) == 0.0
    assert iso8608_displacement_psd("C", 60.0, 20.0) == 0.0
    assert ISO8608_CLASSES_M3["A"] == pytest.approx(16e-6)
    assert ISO8608_CLASSES_M3["H"] == pytest.approx(262144e-6)
    # geometric mean of class B's range (32..128)e-6
    assert ISO8608_CLASSES_M3["B"] == pytest.approx(math.sqrt(32e-6 * 128e-6))


def test_quarter_car_response_limits():
    veh = QuarterCarParameters()
    # Far below the body mode the body follows the road: acc = -w^2 z (ratio -> 1;
    # deviation ~ (f/f_body)^2 = 6e-5 at 0.01 Hz).
    f = 0.01
    h = quarter_car_acceleration_response(f, veh)
    assert abs(h) / (2 * np.pi * f) ** 2 == pytest.approx(1.0, rel=1e-3)
    # Same response from the state-space model (output 0 = sprung acceleration):
    # C (sI - A)^-1 B + D evaluated directly.
    ss = veh.state_space()
    freqs = np.array([0.5, 1.3, 5.0, 11.0, 30.0])
    resp = [(ss.C[0] @ np.linalg.solve(2j * np.pi * fi * np.eye(4) - ss.A, ss.B[:, 0])) + ss.D[0, 0]
            for fi in freqs]
    np.testing.assert_allclose(resp, quarter_car_acceleration_response(freqs, veh), rtol=1e-9)
    # body mode near sqrt(ks/ms)/(2 pi) ~ 1.27 Hz: transmissibility |zs/zr| peaks there
    fg = np.linspace(0.5, 4, 3501)
    t = np.abs(quarter_car_acceleration_response(fg, veh)) / (2 * np.pi * fg) ** 2
    assert 1.1 < fg[np.argmax(t)] < 1.45


def test_iso8608_generated_psd_and_class_scaling():
    ex = iso8608_excitation("C", 20.0, duration_s=3600.0, fs_hz=200.0, seed=3)
    check = psd_check(ex, segment_s=20.0)
    assert check.max_relative_deviation < 0.10   # the issue's +-10 %
    np.testing.assert_allclose(ex.psd_m2ps4_per_hz,
                               iso8608_acceleration_psd("C", ex.frequency_hz, 20.0), rtol=1e-12)
    # Adjacent classes differ by 4x in PSD -> 2x in amplitude, sample by sample (same seed).
    d = iso8608_excitation("D", 20.0, duration_s=3600.0, fs_hz=200.0, seed=3)
    np.testing.assert_allclose(d.acc_mps2, 2.0 * ex.acc_mps2, rtol=1e-12, atol=1e-15)
    assert d.road_m is not None and len(d.road_m) == len(d.acc_mps2)


def test_iso8608_acceleration_consistent_with_time_simulation():
    # The frequency-domain floor acceleration must equal a time simulation (lsim) of the
    # quarter-car driven by the generated road, once the start-up transient (body decay
    # rate ~2 1/s) has gone.  lsim interpolates the input linearly between samples; at
    # 5 m/s the road content stops at 14 Hz, 1/14 of fs, so the interpolation error on
    # the r.m.s. is below 1 %; 2 % is the bound.
    ex = iso8608_excitation("B", 5.0, duration_s=60.0, fs_hz=200.0, seed=4)
    _, y, _ = sg.lsim(QuarterCarParameters().state_space(), ex.road_m, ex.time_s)
    steady = slice(int(20 * 200), None)
    err = np.sqrt(np.mean((y[steady, 0] - ex.acc_mps2[steady]) ** 2))
    assert err < 0.02 * np.sqrt(np.mean(ex.acc_mps2[steady] ** 2))


def test_random_from_custom_psd_rms():
    # Flat 0.01 (m/s^2)^2/Hz from 1 to 10 Hz: r.m.s. = sqrt(0.09) exactly (bin sum).
    ex = random_excitation_from_psd(lambda f: np.where((f >= 1) & (f <= 10), 0.01, 0.0),
                                    100.0, 100.0, seed=1)
    df = ex.frequency_hz[1]
    assert np.sqrt(np.mean(ex.acc_mps2 ** 2)) == pytest.approx(np.sqrt(np.sum(ex.psd_m2ps4_per_hz) * df), rel=1e-9)
    assert np.sqrt(np.mean(ex.acc_mps2 ** 2)) == pytest.approx(0.3, rel=0.01)  # bin edges


def test_sine():
    ex = sine_excitation(2.5, 1.5, 10.0, 100.0)   # crest sampled at t = 0.1 s, 25 whole periods
    assert np.max(ex.acc_mps2) == pytest.approx(1.5, rel=1e-12)
    assert np.sqrt(np.mean(ex.acc_mps2 ** 2)) == pytest.approx(1.5 / math.sqrt(2), rel=1e-12)
    assert ex.psd_m2ps4_per_hz is None
    with pytest.raises(InputError, match="Nyquist"):
        sine_excitation(60.0, 1.0, 1.0, 100.0)


@pytest.mark.parametrize("method", ["linear", "logarithmic"])
def test_swept_sine_psd(method):
    # Stationary-phase PSD of a constant-amplitude sweep, checked away from the ends
    # (Fresnel ripple) within the issue's +-10 %.  Measured ~4 %.
    ex = swept_sine_excitation(0.5, 20.0, 600.0, 200.0, 1.0, method)
    check = psd_check(ex, segment_s=20.0, band_hz=(1.0, 16.0))
    assert check.max_relative_deviation < 0.10
    # Constant amplitude: r.m.s. 1/sqrt2 (to the partial period at the end, < 1e-3).
    assert np.sqrt(np.mean(ex.acc_mps2 ** 2)) == pytest.approx(1 / math.sqrt(2), rel=1e-3)
    assert ex.acc_mps2[0] == pytest.approx(0.0, abs=1e-12)


def test_half_sine_shock():
    ex = half_sine_shock(10.0, 0.02, 2.0, 10_000.0, start_s=0.5)
    assert np.max(ex.acc_mps2) == pytest.approx(10.0, rel=1e-6)
    # Velocity change of a half-sine: 2 A T / pi (trapezoid on 200 samples/pulse: 1e-4).
    dv = trapezoid(ex.acc_mps2, ex.time_s)
    assert dv == pytest.approx(2 * 10.0 * 0.02 / math.pi, rel=1e-4)
    with pytest.raises(InputError, match="outside the record"):
        half_sine_shock(1.0, 0.5, 1.0, 100.0, start_s=0.8)


def test_bump_and_pothole():
    bump = bump_excitation(0.05, 0.5, 5.0, 5.0, 500.0)
    hole = pothole_excitation(0.05, 0.5, 5.0, 5.0, 500.0)
    assert np.max(bump.road_m) == pytest.approx(0.05, rel=1e-3)
    assert np.min(hole.road_m) == pytest.approx(-0.05, rel=1e-3)
    # Linear model: the pothole response is the bump response mirrored (exact).
    np.testing.assert_allclose(hole.acc_mps2, -bump.acc_mps2, rtol=1e-12, atol=1e-12)
    # At rest before the event, decayed well after it (body decay ~2 1/s, 3.9 s later).
    assert np.all(bump.acc_mps2[bump.time_s < 1.0] == 0.0)
    assert np.max(np.abs(bump.acc_mps2[bump.time_s > 4.5])) < 1e-2 * np.max(np.abs(bump.acc_mps2))
    # Twice the height, twice the acceleration.
    big = bump_excitation(0.10, 0.5, 5.0, 5.0, 500.0)
    np.testing.assert_allclose(big.acc_mps2, 2 * bump.acc_mps2, rtol=1e-9, atol=1e-12)


def test_bad_arguments():
    with pytest.raises(InputError, match="unknown class 'EM10'"):
        iso7096_excitation("EM10")
    with pytest.raises(InputError, match="unknown road class"):
        iso8608_excitation("Z", 10.0)
    with pytest.raises(InputError, match="speed_mps"):
        iso8608_excitation("A", -1.0)
    with pytest.raises(InputError, match="fewer than 4 samples"):
        iso7096_excitation("EM1", 0.01, 100.0)
    with pytest.raises(InputError, match="f_start < f_end"):
        swept_sine_excitation(5.0, 1.0, 10.0, 100.0)
    with pytest.raises(InputError, match="no target PSD"):
        psd_check(sine_excitation(1.0, 1.0, 10.0, 100.0))
