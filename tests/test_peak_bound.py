"""The peak bounds (workbench.rig.peak_bound) against closed forms and the study's simulator.

Checks: the floor's triangle-hold integration is exact on polynomials it holds exactly; the kinematic
LP on a velocity step reaches the closed forms of the continuum (``dv^2 / (2 L)`` at the record's start,
``dv^2 / (16 L)`` with a run-up) within the discretisation's own shift; the weighted LP's optimum,
filtered by the independent SOS cascade, has the LP's peak; the plant LP's force replayed through the
study's Simulator gives the LP's seat acceleration and stroke (the stroke within the limit) and a peak
no higher than the passive seat's, which keeps its stroke within the limit on that pulse; bad input.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from workbench.errors import InputError
from workbench.iso.excitation import half_sine_shock
from workbench.iso.evaluation import evaluate_acceleration
from workbench.rig.peak_bound import floor_motion, kinematic_peak_bound, plant_peak_bound, replay_force

STUDY = Path(__file__).resolve().parents[1] / "studies" / "shocks.toml"


def _step(fs, seconds, at_s, dv_mps=1.0):
    """A velocity step ``dv`` at ``at_s``: one sample of ``dv fs``, which the triangle hold spreads over 2 T."""
    w = np.zeros(int(round(seconds * fs)))
    w[int(round(at_s * fs))] = dv_mps * fs
    return w


def test_floor_motion_is_exact_on_a_linear_acceleration():
    # The triangle hold is exact on an acceleration linear in time: a = a0 + j t gives
    # v = a0 t + j t^2 / 2 and z = a0 t^2 / 2 + j t^3 / 6 to rounding.
    fs, a0, j = 200.0, 0.7, -1.3
    t = np.arange(400) / fs
    v, z = floor_motion(a0 + j * t, fs)
    assert np.allclose(v, a0 * t + j * t ** 2 / 2, rtol=0, atol=1e-12)
    assert np.allclose(z, a0 * t ** 2 / 2 + j * t ** 3 / 6, rtol=0, atol=1e-12)


@pytest.mark.parametrize("fs", [500.0, 1000.0])
def test_velocity_step_at_the_start(fs):
    # From rest, a floor velocity step dv at t = 0 must be absorbed within L: the least peak is
    # dv^2 / (2 L) in the continuum.  Sampled, the step is spread over 2 T, in which the floor moves
    # dv T more: the discrete optimum is dv^2 / (2 (L + dv T)) (the seat brakes at a constant rate
    # over L + dv T); the LP reaches it to 1e-4, and the continuum value within dv T / L (4 % at 500 Hz).
    dv, L = 1.0, 0.05
    b = kinematic_peak_bound(_step(fs, 1.5, 1.0 / fs, dv), fs, L)
    T = 1.0 / fs
    assert b.peak_mps2 == pytest.approx(dv ** 2 / (2 * (L + dv * T)), rel=1e-4)
    assert b.peak_mps2 == pytest.approx(dv ** 2 / (2 * L), rel=1.05 * dv * T / L)
    assert np.max(np.abs(b.stroke_m)) <= L * (1 + 1e-7)


def test_velocity_step_after_a_run_up():
    # A clairvoyant seat sees the step coming at t0 = 1.5 s: it moves to -L, accelerates at A over 2 L
    # to meet the step at +L with velocity 2 sqrt(A L), and after the step brakes the remaining
    # dv - 2 sqrt(A L) over 2 L: dv = 4 sqrt(A L), A = dv^2 / (16 L), 8 times less than at the start.
    # (A lower bound too: v^2 <= 2 A (s + L) before and after the step.)  Run-up 0.8 s, so t0 leaves room.
    fs, dv, L = 500.0, 1.0, 0.05
    b = kinematic_peak_bound(_step(fs, 2.5, 1.5, dv), fs, L)
    assert b.peak_mps2 == pytest.approx(dv ** 2 / (16 * L), rel=0.01)
    # the optimum uses the whole travel both ways
    assert np.max(b.stroke_m) == pytest.approx(L, rel=1e-6) and np.min(b.stroke_m) == pytest.approx(-L, rel=1e-6)
    # a window with the seat's state free at its start is a relaxation: no higher (here the free
    # start at 1.2 s lets it skip the run-up's cost, so it is no tighter either)
    window = kinematic_peak_bound(_step(fs, 2.5, 1.5, dv), fs, L, window=(600, 1250))
    assert window.peak_mps2 <= b.peak_mps2 * (1 + 1e-6)


def test_weighted_optimum_evaluated_as_the_study_does():
    # The Wk-weighted kinematic bound on a half-sine pulse (1.2 s at 250 Hz, 20 mm): the LP's acceleration,
    # evaluated by the study's own ISO 2631-1 evaluation (evaluate_acceleration: the FFT weighting of
    # the signal, not the LP's matrix of it), peaks at the LP's value to 1e-6, the stroke within the
    # limit, with the floor's and the seat's motion re-integrated independently (floor_motion twice).
    fs, L = 250.0, 0.02
    w = np.asarray(half_sine_shock(15.0, 0.05, 1.2, fs, start_s=0.3).acc_mps2)
    b = kinematic_peak_bound(w, fs, L, weighting="Wk")
    assert evaluate_acceleration(b.acc_mps2, fs, "Wk").peak_mps2 == pytest.approx(b.peak_mps2, rel=1e-6)
    assert b.weighted_fft_peak_mps2 == pytest.approx(b.peak_mps2, rel=1e-6)
    stroke = floor_motion(b.acc_mps2, fs)[1] - floor_motion(w, fs)[1]
    assert np.max(np.abs(stroke - b.stroke_m)) <= 1e-7
    assert np.max(np.abs(stroke)) <= L * (1 + 1e-6)
    # the weighting only lowers what the stroke limit forces: below the unweighted bound, above 0
    assert 0 < b.peak_mps2 < kinematic_peak_bound(w, fs, L).peak_mps2


@pytest.fixture(scope="module")
def study_plant():
    from workbench.study.occupants import resolve_occupants
    from workbench.study.schema import load_study
    from workbench.study.setup import study_setup

    spec = load_study(STUDY)
    setup = study_setup(spec)
    occupant = next(o for o in resolve_occupants(spec.occupants, spec.axis, spec.folder, spec.path) if o.nominal)
    return setup.plant(occupant, spec.inputs[0]), setup


def test_plant_bound_replayed_through_the_simulator(study_plant):
    # The shocks study's seat and occupant on its 15 m/s^2, 50 ms pulse (1 s at its 500 Hz), stroke
    # limit 35 mm: the LP's force through the study's Simulator gives the LP's seat
    # acceleration to 1e-6 of its peak and its stroke to 1e-8 m, within the limit; the Wk peak of the
    # replay (the study's evaluation) is the LP's value.  Zero force (the passive seat) keeps this pulse within
    # the limit too, so it is a point of the LP: the bound is at most its peak.
    plant, setup = study_plant
    fs, L, fmax = setup.controller_rate_hz, 0.035, setup.force_limit_n
    w = np.asarray(half_sine_shock(15.0, 0.05, 1.0, fs, start_s=0.2).acc_mps2)
    b = plant_peak_bound(plant, w, fs, L, fmax, weighting="Wk")
    r = replay_force(plant, w, fs, b.force_n)
    seat, stroke = r.channels["seat_acc"], r.channels["stroke"]
    assert np.max(np.abs(seat - b.acc_mps2)) <= 1e-6 * np.max(np.abs(seat))
    assert np.max(np.abs(stroke - b.stroke_m)) <= 1e-8
    assert np.max(np.abs(stroke)) <= L * (1 + 1e-6)
    assert np.max(np.abs(b.force_n)) <= fmax * (1 + 1e-9)
    assert evaluate_acceleration(seat, fs, "Wk").peak_mps2 == pytest.approx(b.peak_mps2, rel=1e-5)
    passive = replay_force(plant, w, fs, np.zeros(w.size))
    assert np.max(np.abs(passive.channels["stroke"])) <= L
    assert b.peak_mps2 <= evaluate_acceleration(passive.channels["seat_acc"], fs, "Wk").peak_mps2


def test_bad_input(study_plant):
    plant, _ = study_plant
    w = np.zeros(100)
    with pytest.raises(InputError, match="stroke limit must be positive"):
        kinematic_peak_bound(w, 500.0, -0.05)
    with pytest.raises(InputError, match="force limit must be positive"):
        plant_peak_bound(plant, w, 500.0, 0.05, 0.0)
    with pytest.raises(InputError, match="weighted peak is bounded on a record from its start only"):
        kinematic_peak_bound(w, 500.0, 0.05, weighting="Wk", window=(10, 100))
    with pytest.raises(InputError, match="window"):
        plant_peak_bound(plant, w, 500.0, 0.05, 1000.0, window=(90, 200))
