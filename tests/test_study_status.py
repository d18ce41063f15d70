"""Honest status (issue 22 item 1): spectral radius on every truth, the record tests, worse_than_passive, --fail-on."""

from __future__ import annotations

import dataclasses
import json
import math
from types import SimpleNamespace

import control
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from workbench.cli.main import main
from workbench.report.metrics import (GROWTH_FROM_QUARTERS, GROWTH_RATIO, OSCILLATION_BAND_HZ, SATURATION_SHARE,
                                      _quarter_ratio, record_instability, worse_than_passive)
from workbench.simulation.frequency import SmallSignal, closed_loop_frequency_response
from workbench.simulation.interface import LinearLaw
from workbench.simulation.multirate import (HeldController, held_closed_loop, held_frequency_response,
                                            held_spectral_radius)
from workbench.simulation.settings import controller_grid
from workbench.simulation.simulator import Simulator
from workbench.study.cases import expand_cases
from workbench.study.inputs import floor_record
from workbench.study.occupants import resolve_occupants
from workbench.study.runner import _design, _run_case, frequency_grid_hz, truth_linear_plant
from workbench.study.schema import load_study
from workbench.study.setup import study_setup

# The slow-truth study of /work/shared/notes/shocks-probe.md ("The limit cycle in the trust
# issue"), shortened from 20 s to 8 s, with the actuator's delay 50 ms instead of the notes' 30 ms:
# the default LQG now prices the seat's acceleration (seat_weight = 100) and is stable on the notes'
# 8 Hz + 30 ms truth (SEAT 0.157 against passive's 0.986, 20 s), so the issue's "show a truth on which
# it does [oscillate], and that it is flagged": at 8 Hz + 50 ms its loop on the truth's linear part is
# unstable (radius 1.00273; 1.00257 with issue 23's twenty-third pass's price on the high-passed force), its
# record a limit cycle at 6.5 Hz at the force limit (SEAT 7.63, 20 s).
SLOW = """\
[study]
name = "slowprobe"
axis = "vertical"
duration_s = {duration}
seed = 5
controller_rate_hz = 500.0
floor_rate_hz = 250.0
daily_exposure_h = 8.0
front_points = 0
[[occupants]]
name = "fitted"
parameters = "default"
[seat]
force_limit_n = 1000.0
stroke_limit_m = 0.05
[[inputs]]
name = "EM1"
kind = "iso7096"
class = "EM1"
[[truths]]
name = "slow"
effects = ["actuator-lag:bandwidth_hz=8,delay_s=0.05", "end-stop:travel_m=0.05"]
{controllers}
"""
CONTROLLERS = '[[controllers]]\nname = "passive"\n[[controllers]]\nname = "skyhook"\n[[controllers]]\nname = "lqg"\n'


def _study(tmp_path, duration=8.0, controllers=CONTROLLERS, name="slow.toml"):
    path = tmp_path / name
    path.write_text(SLOW.format(duration=duration, controllers=controllers))
    return path


def _cli(capsys, *argv):
    status = main(["study", "run", *map(str, argv), "--workers", "1", "--no-progress"])
    out, err = capsys.readouterr()
    return status, out, err


def test_slow_truth_lqg_is_unstable_and_fail_on_gates_it(tmp_path, capsys, monkeypatch):
    path = _study(tmp_path)
    status, out, err = _cli(capsys, path, "--out", tmp_path / "a")
    assert status == 0, err
    metrics = json.loads((tmp_path / "a" / "metrics.json").read_text())
    by = {c["controller"]: c for c in metrics["cases"]}
    assert by["passive"]["status"] == by["skyhook"]["status"] == "ok"
    assert by["lqg"]["status"] == "unstable"
    # Every case on the truth has its radius: the LQG's loop on the truth's linear part is unstable.
    assert by["lqg"]["closed_loop_spectral_radius"] == pytest.approx(1.00257, abs=5e-5)
    assert by["passive"]["closed_loop_spectral_radius"] < 1.0 and by["skyhook"]["closed_loop_spectral_radius"] < 1.0
    # Its record keeps its numbers (a saturated limit cycle), far worse than passive.
    assert by["lqg"]["seat_value"] > 3.0 * by["passive"]["seat_value"]
    assert by["lqg"]["worse_than_passive"] is True
    assert by["passive"]["worse_than_passive"] is False and by["skyhook"]["worse_than_passive"] is False
    assert "UNSTABLE" in out and "3 cases (1 unstable, 1 worse than passive, 0 failed)" in out
    page = (tmp_path / "a" / "index.html").read_text()
    assert "3 cases, 1 unstable, 1 worse than passive, 0 failed" in page and "unstable: closed loop unstable" in page
    # The same study gated on the design (2 s: the radius does not depend on the record): the report
    # is written, then exit 1, one line on stderr.  Its figures are built but not drawn: the gate is the
    # subject here, and the same figures (of this study at 8 s) were drawn above.
    import study_fakes

    study_fakes.skip_drawing(monkeypatch)
    path = _study(tmp_path, duration=2.0, name="short.toml")
    status, out, err = _cli(capsys, path, "--out", tmp_path / "b", "--fail-on", "unstable")
    assert status == 1
    assert err.strip().splitlines()[-1] == "error: 1 unstable of 3 cases (--fail-on; see the report)"
    assert (tmp_path / "b" / "metrics.json").is_file()
    status, _, err = _cli(capsys, path, "--out", tmp_path / "c", "--fail-on", "unstable",
                          "--fail-on", "worse-than-passive")
    assert status == 1 and "1 unstable and 1 worse than passive of 3 cases" in err


def test_slow_truth_lqg_record_shows_the_limit_cycle(tmp_path):
    """The record tests alone (no radius) flag the LQG's record and not skyhook's, against the passive seat."""
    spec = load_study(_study(tmp_path))
    setup = study_setup(spec)
    occupants = resolve_occupants(spec.occupants, spec.axis, spec.folder, spec.path)
    designs, cases = expand_cases(spec, occupants)
    record = floor_record(spec.inputs[0], 0, duration_s=spec.duration_s, fs_hz=spec.floor_rate_hz, seed=spec.seed,
                          folder=spec.folder, fade_in_s=spec.fade_in_s)
    runs = {}
    for d, c in zip(designs, cases):
        ctrl, error, _ = _design(setup, d)
        assert error is None
        runs[c.controller.name] = _run_case(setup, c, record, ctrl, frequency_grid_hz(500.0))
    passive = runs["passive"].result
    # The whole 8 s: the limit cycle is there within the first seconds, so the oscillation test fires
    # (measured 6.5 Hz, 94 % of the force's power within 0.5 Hz, 16 % of the samples at 1000 N).
    lqg = record_instability(runs["lqg"].result, passive, 1000.0)
    assert lqg is not None and lqg["test"] == "oscillation" and abs(lqg["frequency_hz"] - 6.5) <= OSCILLATION_BAND_HZ
    # Its last 4 s: the same limit cycle, the command at its 1000 N limit more often (measured 29.5 %).
    late = _window(runs["lqg"].result, 4.0), _window(passive, 4.0)
    osc = record_instability(late[0], late[1], 1000.0)
    assert osc is not None and osc["test"] == "oscillation"
    assert abs(osc["frequency_hz"] - 6.5) <= OSCILLATION_BAND_HZ and osc["saturated_share"] >= SATURATION_SHARE
    for ref in (passive, None):
        assert record_instability(runs["skyhook"].result, ref, 1000.0) is None
    assert record_instability(_window(runs["skyhook"].result, 4.0), late[1], 1000.0) is None


def _window(result, last_s: float):
    """The last ``last_s`` of a record, as the record tests read it."""
    n = int(round(last_s / result.sample_time_s))
    return SimpleNamespace(sample_time_s=result.sample_time_s,
                           channels={k: np.asarray(v)[-n:] for k, v in result.channels.items()})


def _lqg_on_slow_truth(tmp_path):
    # The LQG's linear law (the end-stop guard off): the radius and responses below are the law's.
    spec = load_study(_study(tmp_path, duration=2.0,
                             controllers='[[controllers]]\nname = "lqg"\noptions = { endstop_guard = false }\n'))
    setup = study_setup(spec)
    occupants = resolve_occupants(spec.occupants, spec.axis, spec.folder, spec.path)
    designs, cases = expand_cases(spec, occupants)
    ctrl, error, _ = _design(setup, designs[0])
    assert error is None
    record = floor_record(spec.inputs[0], 0, duration_s=spec.duration_s, fs_hz=spec.floor_rate_hz, seed=spec.seed,
                          folder=spec.folder, fade_in_s=spec.fade_in_s)
    return spec, setup, cases[0], ctrl, record


def test_radius_on_a_truth_equals_python_control_loop(tmp_path):
    """The study's radius on the slow truth against the loop built in python-control from the design plant.

    Independently: the design plant's force path, the truth's 8 Hz first-order lag in series
    (``control.series``), zero-order-hold discretisation (``control.c2d``), the 50 ms delay as 25
    sample delays, and the LQG's law closed around it with positive feedback (``control.feedback``).
    """
    spec, setup, case, ctrl, record = _lqg_on_slow_truth(tmp_path)
    run = _run_case(setup, case, record, ctrl, frequency_grid_hz(500.0))
    T = 1.0 / setup.controller_rate_hz
    plant = setup.plant(case.occupant, case.input)
    names = list(ctrl.measurement_names)
    outs = list(plant.output_labels)
    iu = list(plant.input_labels).index("force")
    c_meas = np.vstack([np.zeros(plant.A.shape[0]) if n == "floor_acc" else np.asarray(plant.C)[outs.index(n)]
                        for n in names])
    d_meas = np.array([[0.0 if n == "floor_acc" else float(np.asarray(plant.D)[outs.index(n), iu])] for n in names])
    force_path = control.ss(plant.A, np.asarray(plant.B)[:, [iu]], c_meas, d_meas)
    wb = 2 * math.pi * 8.0
    lag = control.ss([[-wb]], [[wb]], [[1.0]], [[0.0]])
    discrete = control.c2d(control.series(lag, force_path), T, method="zoh")
    n = int(round(0.05 / T))
    shift = np.eye(n, k=-1)
    b = np.zeros((n, 1))
    b[0, 0] = 1.0
    c = np.zeros((1, n))
    c[0, -1] = 1.0
    delay = control.ss(shift, b, c, [[0.0]], T)
    loop = control.series(delay, discrete)
    law = ctrl.linear_law()
    k = control.ss(law.a, law.b, law.c, law.d, T)
    closed = control.feedback(loop, k, sign=+1)
    radius = float(np.max(np.abs(np.linalg.eigvals(np.asarray(closed.A)))))
    assert run.spectral_radius == pytest.approx(radius, abs=1e-9)
    assert run.response_source == "linear law" and set(run.response) == {"head_acc", "seat_acc", "stroke", "force"}


def test_truth_linear_plant_of_an_effect_free_truth_is_the_design_plant(tmp_path):
    """A truth with only nonlinear effects: its linear part's loop is the design model's, to 1e-9."""
    spec, setup, case, ctrl, record = _lqg_on_slow_truth(tmp_path)
    truth = dataclasses.replace(case.truth, effects=tuple(e for e in case.truth.effects if e.is_nonlinear))
    _, w, _ = controller_grid(record.time_s, record.acc_mps2, setup.controller_rate_hz)
    plant, settings = truth_linear_plant(setup, case.occupant, truth, w)
    design = setup.plant(case.occupant, case.input)
    f = frequency_grid_hz(500.0)
    on_truth = closed_loop_frequency_response(plant, ctrl, f, settings)
    on_design = closed_loop_frequency_response(design, ctrl, f, setup.settings())
    for ch in ("head_acc", "seat_acc", "stroke", "force"):
        np.testing.assert_allclose(on_truth[ch], on_design[ch], rtol=1e-9, atol=1e-12)
    r = [float(np.max(np.abs(np.linalg.eigvals(Simulator(p, ctrl, s).closed_loop()[0]))))
         for p, s in ((plant, settings), (design, setup.settings()))]
    assert r[0] == pytest.approx(r[1], abs=1e-9)


def _stand_in_law():
    """A small stable dynamic law on the stroke velocity and seat acceleration."""
    return LinearLaw(np.array([[0.6]]), np.array([[1.0, 0.05]]), np.array([[-200.0]]),
                     np.array([[-400.0, -10.0]]), np.zeros(1))


class _Inner:
    measurement_names = ("stroke_vel", "seat_acc")
    name = "stand-in"

    def __init__(self, sample_time_s):
        self.sample_time_s = sample_time_s

    def small_signal_law(self):
        return _stand_in_law()

    def reset(self):
        pass

    def step(self, m):
        return 0.0


@pytest.mark.parametrize("every", [2, 5])
def test_held_law_radius_is_the_slow_loops(tmp_path, every):
    """The held loop's radius per fast sample, to the power ``every``, is the slow loop's (its monodromy)."""
    spec, setup, case, _, _ = _lqg_on_slow_truth(tmp_path)
    plant = setup.plant(case.occupant, case.input)
    T = 1.0 / setup.controller_rate_hz
    held = HeldController(_Inner(every * T), every, T)
    loops = held_closed_loop(plant, held, setup.settings())
    slow = SmallSignal.of(held.inner)
    slow_settings = dataclasses.replace(setup.settings(), controller_rate_hz=setup.controller_rate_hz / every)
    m = Simulator(plant, slow, slow_settings).closed_loop()[0]
    assert held_spectral_radius(loops) ** every == pytest.approx(float(np.max(np.abs(np.linalg.eigvals(m)))),
                                                                 abs=1e-12)


def test_held_law_of_every_one_is_the_time_invariant_loop(tmp_path):
    spec, setup, case, _, _ = _lqg_on_slow_truth(tmp_path)
    plant = setup.plant(case.occupant, case.input)
    T = 1.0 / setup.controller_rate_hz
    held = HeldController(_Inner(T), 1, T)
    f = frequency_grid_hz(500.0)
    loops = held_closed_loop(plant, held, setup.settings())
    labels = list(plant.output_labels) + ["force", "actuator_force"]
    got = held_frequency_response(loops, f, T, labels)
    want = closed_loop_frequency_response(plant, SmallSignal.of(held.inner), f, setup.settings())
    for ch in ("head_acc", "seat_acc", "stroke", "force"):
        np.testing.assert_allclose(got[ch], want[ch], rtol=1e-9)


def test_held_law_response_matches_a_simulated_sine(tmp_path):
    """The held loop's response at f is the f component of the held controller's simulated steady state."""
    spec, setup, case, _, _ = _lqg_on_slow_truth(tmp_path)
    plant = setup.plant(case.occupant, case.input)
    fs = setup.controller_rate_hz
    every = 5
    held = HeldController(_LawInner(1.0 * every / fs), every, 1.0 / fs)
    f0 = 4.0                                    # 4 Hz: a whole number of periods in 1 s
    loops = held_closed_loop(plant, held, setup.settings())
    labels = list(plant.output_labels) + ["force", "actuator_force"]
    h = held_frequency_response(loops, [f0], 1.0 / fs, labels)["head_acc"][0]
    assert held_spectral_radius(loops) < 1.0
    t = np.arange(int(24 * fs)) / fs
    res = Simulator(plant, held, setup.settings()).run(t, np.sin(2 * np.pi * f0 * t))
    tail = slice(int(20 * fs), int(24 * fs))    # 4 s of steady state: 16 periods, and whole periods of the images
    y = np.asarray(res.channels["head_acc"])[tail]
    # y = Im(H e^{jwt}) = (H e^{jwt} - conj(H) e^{-jwt}) / 2j (plus the hold's images at f0 + m 100 Hz,
    # orthogonal over the window): its mean against e^{-jwt} is H / 2j.
    estimate = 2j * np.mean(y * np.exp(-2j * np.pi * f0 * t[tail]))
    assert abs(estimate - h) <= 1e-6 * abs(h)


class _LawInner:
    """A controller whose step is exactly the stand-in law (to simulate the held law)."""

    measurement_names = ("stroke_vel", "seat_acc")
    name = "stand-in"

    def __init__(self, sample_time_s):
        self.sample_time_s = sample_time_s
        self._law = _stand_in_law()
        self.reset()

    def small_signal_law(self):
        return self._law

    def reset(self):
        self._x = np.zeros(1)

    def step(self, m):
        m = np.asarray(m, dtype=float)
        u = float((self._law.c @ self._x + self._law.d @ m)[0])
        self._x = self._law.a @ self._x + self._law.b @ m
        return u


def _record(seat, force=None, force_cmd=None, fs=500.0):
    seat = np.asarray(seat, dtype=float)
    zero = np.zeros_like(seat)
    return SimpleNamespace(sample_time_s=1.0 / fs, channels={
        "seat_acc": seat, "floor_acc": zero + 0.0, "force": zero if force is None else force,
        "force_cmd": (zero if force is None else force) if force_cmd is None else force_cmd})


def test_record_tests_on_constructed_records():
    fs = 500.0
    t = np.arange(int(10 * fs)) / fs
    rng = np.random.default_rng(1)
    passive = _record(0.5 * rng.standard_normal(t.size))
    # a 9.75 Hz command clipped at 1000 N, the seat following it: an oscillation
    cmd = np.clip(1500.0 * np.sin(2 * np.pi * 9.75 * t), -1000.0, 1000.0)
    osc = _record(0.01 * cmd + 0.1 * rng.standard_normal(t.size), cmd)
    found = record_instability(osc, passive, 1000.0)
    assert found["test"] == "oscillation" and abs(found["frequency_hz"] - 9.75) <= 0.25
    # the same oscillation below the limit is no saturation: not flagged
    small = 0.5 * cmd
    assert record_instability(_record(0.01 * small + 0.1 * rng.standard_normal(t.size), small), passive,
                              1000.0) is None
    # growth: the seat's r.m.s. rising 10x across the record where the passive seat's does not
    grow = _record(np.exp(np.log(10.0) * t / t[-1]) * rng.standard_normal(t.size))
    found = record_instability(grow, passive, 1000.0)
    assert found["test"] == "growth" and found["growth_ratio"] > GROWTH_RATIO
    # ... unless the passive seat rises as much (the input did)
    assert record_instability(grow, _record(np.exp(np.log(10.0) * t / t[-1]) * rng.standard_normal(t.size)),
                              1000.0) is None
    # a stable seat that isolates its background (0.05 m/s^2) and takes three shocks in the last quarter (20 m/s^2
    # decaying over 0.1 s): the quarter's r.m.s. rises about 8x, its median 1 s r.m.s. not at all (a shock ride
    # whose shocks all came late had the LQG "unstable", studies/shocks.toml seed 4): not flagged
    # (60 s: each quarter 15 windows of 1 s)
    t60 = np.arange(int(60 * fs)) / fs
    quiet = 0.05 * rng.standard_normal(t60.size)
    for at in (46.0, 48.9, 55.5):
        quiet += 20.0 * np.exp(-np.clip(t60 - at, 0.0, None) / 0.1) * (t60 >= at) * np.sin(2 * np.pi * 5.0 * (t60 - at))
    q = t60.size // 4
    assert np.sqrt(np.mean(quiet[-q:] ** 2)) / np.sqrt(np.mean(quiet[:q] ** 2)) > 3 * GROWTH_RATIO
    assert record_instability(_record(quiet), _record(0.5 * rng.standard_normal(t60.size)), 1000.0) is None
    # while a 60 s record that grows 10x is still flagged
    grow60 = _record(np.exp(np.log(10.0) * t60 / t60[-1]) * rng.standard_normal(t60.size))
    assert record_instability(grow60, _record(0.5 * rng.standard_normal(t60.size)), 1000.0)["test"] == "growth"


def test_the_growth_test_reads_the_last_quarters_quietest_windows():
    """An 8 s record (each quarter four 0.5 s windows): a stable seat at 0.1 m/s^2 whose last second runs at
    0.6 m/s^2 (a rough stretch of road that lifts its stroke into the stiffening) has two of the last quarter's
    four windows raised, so their median is 3.5x the first quarter's, but not its lower quartile (1.0x); not
    flagged.  A seat that grows 20x over the record raises every window (its last quarter's lower quartile about
    9x the first quarter's median) and is flagged."""
    fs = 500.0
    t = np.arange(int(8 * fs)) / fs
    rng = np.random.default_rng(7)
    reference = _record(rng.standard_normal(t.size))
    level = np.where(t >= 7.0, 0.6, 0.1)
    rough = rng.standard_normal(t.size) * level
    q, w = t.size // 4, t.size // 16
    windows = np.sqrt(np.mean(rough.reshape(16, w) ** 2, axis=1))
    assert np.median(windows[-4:]) / np.median(windows[:4]) > GROWTH_RATIO  # the median alone would flag it
    assert record_instability(_record(rough), reference, 1000.0) is None
    grow = _record(np.exp(np.log(20.0) * t / t[-1]) * rng.standard_normal(t.size))
    found = record_instability(grow, reference, 1000.0)
    # the lower quartile of four windows centred at 6.25-7.75 s sits near 6.625 s, the median of the first four
    # near 1 s: 20^(5.625 / 8) = 8.2 (each window's r.m.s. of 250 samples is within about 10 %)
    assert q == 4 * w
    assert found["test"] == "growth" and found["growth_ratio"] == pytest.approx(20.0 ** (5.625 / 8.0), rel=0.15)


def test_the_growth_test_leaves_the_fade_in_out():
    """A 2 s record faded in over 1 s (a tune's tiny study): a seat whose transmission grows with the level
    (|a| a, as a law that stiffens with the stroke) rises from the fade's quiet start far faster than its
    reference; flagged when the fade counts, not once it is left out.  A seat that grows 10x after the fade
    is still flagged."""
    fs = 500.0
    t = np.arange(int(2 * fs)) / fs
    rng = np.random.default_rng(4)
    ramp = np.where(t < 1.0, 0.5 * (1.0 - np.cos(np.pi * t)), 1.0)  # workbench.study.inputs.fade_in's shape
    floor = ramp * rng.standard_normal(t.size)
    reference = _record(floor)
    stiff = _record(np.abs(floor) * floor)
    # with the fade counted, its first quarter (the fade's quiet start) to its last is over GROWTH_RATIO and
    # over GROWTH_RATIO x the reference's, which alone flagged it; but its second quarter is already near the
    # full level (the fade is over by the half), so the growth from the second quarter clears it; leaving the
    # fade out clears it as well
    seat, ref = stiff.channels["seat_acc"], reference.channels["seat_acc"]
    g, g_ref = _quarter_ratio(seat, fs), _quarter_ratio(ref, fs)
    assert g >= GROWTH_RATIO and g >= GROWTH_RATIO * g_ref
    assert _quarter_ratio(seat, fs, 1) < GROWTH_FROM_QUARTERS[1]
    assert record_instability(stiff, reference, 1000.0) is None
    assert record_instability(stiff, reference, 1000.0, fade_in_s=1.0) is None
    grow = _record(ramp * np.exp(np.log(10.0) * np.clip(t - 1.0, 0.0, None)) * rng.standard_normal(t.size))
    assert record_instability(grow, reference, 1000.0, fade_in_s=1.0)["test"] == "growth"


def test_a_level_that_steps_up_once_is_not_growth():
    """An 8 s record (each quarter four 0.5 s windows) of a stable seat whose transmission steps up once and
    stays (0.05 m/s^2 before 2.3 s, 0.4 after: an active seat isolating EM1 until a shock brings the stroke
    stiffening in) rises 8x from the first quarter to the last against a flat reference, but not from the
    second: not flagged.  Before GROWTH_FROM_QUARTERS it was (the LQG on an 8 s shock ride over EM1,
    "unstable", 6.4x against passive's 2x).  A record that grows exponentially by the same first-to-last
    ratio is flagged."""
    fs = 500.0
    t = np.arange(int(8 * fs)) / fs
    rng = np.random.default_rng(11)
    reference = _record(rng.standard_normal(t.size))
    step = _record(np.where(t >= 2.3, 0.4, 0.05) * rng.standard_normal(t.size))
    seat = step.channels["seat_acc"]
    assert _quarter_ratio(seat, fs) == pytest.approx(8.0, rel=0.15)  # alone over GROWTH_RATIO (and x reference)
    assert _quarter_ratio(seat, fs, 1) == pytest.approx(1.0, rel=0.15)
    assert record_instability(step, reference, 1000.0) is None
    # the lower quartile of the last quarter sits near 6.625 s and the first quarter's median near 1 s: a
    # rate r per second with r^5.625 = 8 (each 0.5 s window's r.m.s. is within about 10 %)
    rate = np.log(8.0) / 5.625
    grow = _record(0.05 * np.exp(rate * t) * rng.standard_normal(t.size))
    found = record_instability(grow, reference, 1000.0)
    assert found["test"] == "growth" and found["growth_ratio"] == pytest.approx(8.0, rel=0.15)


def test_the_growth_test_leaves_the_records_shocks_out():
    """A 12 s record of a stable seat that isolates its background (0.05 m/s^2) and takes one shock at 10.3 s,
    its response at 1.2 m/s^2 decaying over 0.7 s (the LQG on a 12 s shock ride over EM1, ideal truth: 8.1x
    from the first quarter to the last against passive's 1.8x, "unstable"): flagged by the quarters alone, not
    once the shock's span and SHOCK_SETTLE_S after it are left out.  A seat that grows 20x over the record is
    still flagged with the same span left out."""
    fs = 500.0
    t = np.arange(int(12 * fs)) / fs
    rng = np.random.default_rng(3)
    reference = _record(rng.standard_normal(t.size))
    late = 0.05 + 1.2 * np.exp(-np.clip(t - 10.3, 0.0, None) / 0.7) * (t >= 10.3)
    shocked = _record(late * rng.standard_normal(t.size))
    spans = ((10.3, 10.96),)  # a 60 ms pulse with its recovery
    assert record_instability(shocked, reference, 1000.0)["test"] == "growth"
    assert record_instability(shocked, reference, 1000.0, shock_spans_s=spans) is None
    grow = _record(np.exp(np.log(20.0) * t / t[-1]) * rng.standard_normal(t.size))
    assert record_instability(grow, reference, 1000.0, shock_spans_s=spans)["test"] == "growth"
    # a quarter left with no whole window outside the spans has no level: no verdict from it (not flagged)
    assert record_instability(grow, reference, 1000.0, shock_spans_s=((8.9, 12.0),)) is None


def test_shock_spans_are_each_events_floor_motion(tmp_path):
    """A shocks ride's shock spans its pulse and recovery (11 pulse lengths); a bump's runs from its start to the
    last sample where the floor moves by more than 1 % of its peak (the quarter-car's ringing); an EM1 record has
    none."""
    import study_fakes
    from workbench.iso.excitation import RECOVERY_PULSES
    from workbench.study.inputs import shock_spans_s, study_records

    ride = ('name = "ride"\nkind = "shocks"\nbackground = "EM1"\nrate_per_min = 12.0\npeak_mps2 = 10.0\n'
            'pulse_s = 0.05')
    bump = 'name = "bump"\nkind = "bump"\nheight_m = 0.1\nlength_m = 0.5\nspeed_mps = 5.0\nstart_s = 1.0'
    study_fakes.write_study(tmp_path / "s.toml", controllers=("passive",), duration_s=20.0, front_points=0,
                            inputs=[ride, bump, 'name = "EM1"\nkind = "iso7096"\nclass = "EM1"'])
    spec = load_study(tmp_path / "s.toml")
    records = study_records(spec)
    spans = {i.name: shock_spans_s(i, records[i.name]) for i in spec.inputs}
    assert len(spans["ride"]) == len(records["ride"].shocks) >= 1
    for (a, b), e in zip(spans["ride"], records["ride"].shocks):
        assert a == e.time_s and b - a == pytest.approx(0.05 * (1.0 + RECOVERY_PULSES))
    ((a, b),) = spans["bump"]
    acc, tb = np.abs(records["bump"].acc_mps2), records["bump"].time_s
    assert a == 1.0 and b > 1.0 + 0.5 / 5.0  # the road event (0.1 s) and its ringing after
    assert np.all(acc[tb > b] <= 0.01 * acc.max()) and acc[tb == b] > 0.01 * acc.max()
    assert spans["EM1"] == ()


@settings(max_examples=25, deadline=None)
@given(st.floats(0.5, 3.9), st.floats(3.5, 30.0), st.integers(0, 2**32 - 1))
def test_growth_flags_exponential_growth_and_not_a_single_step(step_s, factor, seed):
    """Property: over an 8 s record against a flat reference, a level growing exponentially by ``factor``
    over the record is flagged as growth once its first-to-last quarter ratio (about ``factor^(5.625/8)``)
    clears GROWTH_RATIO by the windows' scatter (30 %), and a level that steps up once by ``factor`` anywhere
    in the record's first half never is (a step in the last half is not told from growth by quarters)."""
    fs = 500.0
    t = np.arange(int(8 * fs)) / fs
    rng = np.random.default_rng(seed)
    reference = _record(rng.standard_normal(t.size))
    step = _record(np.where(t >= step_s, factor, 1.0) * 0.05 * rng.standard_normal(t.size))
    assert record_instability(step, reference, 1000.0) is None
    grow = _record(0.05 * np.exp(np.log(factor) * t / t[-1]) * rng.standard_normal(t.size))
    if factor ** (5.625 / 8.0) >= 1.3 * GROWTH_RATIO:
        assert record_instability(grow, reference, 1000.0)["test"] == "growth"


def _entry(status="ok", vdv=1.0, seat=0.5):
    return {"status": status, "seat_value": seat, "seat": {"vdv_mps175": vdv}}


def test_worse_than_passive_on_constructed_cases():
    passive = _entry(vdv=1.0, seat=0.5)
    assert worse_than_passive(_entry(vdv=0.9, seat=0.4), passive) is False
    assert worse_than_passive(_entry(vdv=1.1, seat=0.4), passive) is True      # the VDV alone
    assert worse_than_passive(_entry(vdv=0.9, seat=0.6), passive) is True      # the SEAT alone
    assert worse_than_passive({"status": "unstable"}, passive) is True          # no numbers, unstable
    assert worse_than_passive(_entry("unstable", vdv=0.1, seat=0.1), passive) is True
    assert worse_than_passive({"status": "failed"}, passive) is None
    assert worse_than_passive(_entry(), None) is None                            # no passive case
    assert worse_than_passive(passive, passive) is False


def test_bad_fail_on_value_is_one_line_and_writes_nothing(tmp_path, capsys):
    path = _study(tmp_path, duration=1.5)
    with pytest.raises(SystemExit) as exit_:
        _cli(capsys, path, "--out", tmp_path / "out", "--fail-on", "worse")
    out, err = capsys.readouterr()
    assert exit_.value.code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "--fail-on" in lines[0] and "unstable, worse-than-passive" in lines[0]
    assert not (tmp_path / "out").exists()


def test_semi_active_case_has_its_describing_function(tmp_path, monkeypatch):
    """A constant-coefficient semi-active law: the seat with its damper at the record's mean coefficient.

    Checked against python-control's continuous floor-to-head response of the seat with that damper
    (the sampled loop's triangle hold at 500 Hz is within 1e-3 of it below 5 Hz).
    """
    import study_fakes
    from semi_active_controllers import ConstantCoefficient

    from workbench.study.runner import run_study

    def design_semi_const(context, **options):
        return ConstantCoefficient(1200.0, 1.0 / context.controller_rate_hz)

    design_semi_const.command = "damper_coefficient"
    design_semi_const.option_names = ()
    study_fakes.install(monkeypatch)
    monkeypatch.setitem(study_fakes.FACTORIES, "semi-const", design_semi_const)
    path = tmp_path / "semi.toml"
    study_fakes.write_study(path, controllers=("passive", "semi-const"), duration_s=3.0, extra=(
        "\n[seat]\nsemi_active = { c_min_ns_per_m = 150.0, c_max_ns_per_m = 3000.0, time_constant_s = 0.015 }\n"))
    spec = dataclasses.replace(load_study(path), front_points=0)
    run = run_study(spec, workers=1, progress=False)
    semi = next(c for c in run.cases if c.case.controller.name == "semi-const")
    c_eq = float(np.mean(semi.result.channels["damper_coefficient"]))
    assert 1150.0 < c_eq < 1200.0                      # the lag from c_min at rest, then 1200
    assert semi.response_source == f"describing function (mean damper coefficient {c_eq:.6g} N*s/m)"
    assert semi.spectral_radius < 1.0
    plant = dataclasses.replace(run.setup, seat=run.setup.seat.replace(cs=c_eq)).plant(semi.case.occupant,
                                                                                      semi.case.input)
    f = run.frequency_hz
    low = f <= 5.0
    outs, ins = list(plant.output_labels), list(plant.input_labels)
    head = control.ss(plant.A, np.asarray(plant.B)[:, [ins.index("floor_acc")]],
                      np.asarray(plant.C)[[outs.index("head_acc")]],
                      np.asarray(plant.D)[[outs.index("head_acc")], [ins.index("floor_acc")]].reshape(1, 1))
    want = np.asarray(head(2j * np.pi * f[low])).reshape(-1)
    np.testing.assert_allclose(semi.response["head_acc"][low], want, rtol=1e-3)
    # the metrics say where it came from, and it is compared with the passive seat
    from workbench.report.document import report_metrics

    entries = {e["controller"]: e for e in report_metrics(run)["cases"]}
    entry, passive = entries["semi-const"], entries["passive"]
    assert entry["head_transmissibility_source"].startswith("describing function")
    assert entry["worse_than_passive"] is (entry["seat"]["vdv_mps175"] > passive["seat"]["vdv_mps175"]
                                           or entry["seat_value"] > passive["seat_value"])


@given(every=st.integers(1, 6), pole=st.floats(-0.9, 0.9), gain_v=st.floats(-800.0, 800.0),
       gain_a=st.floats(-20.0, 20.0))
@settings(max_examples=20, deadline=None)
def test_held_radius_is_the_slow_loops_for_any_law(tmp_path_factory, every, pole, gain_v, gain_a):
    """Property: for any inner law and hold, radius(held loop)^every = radius(the inner law's own loop)."""
    setup, case = _design_setup(tmp_path_factory.mktemp("h"))
    plant = setup.plant(case.occupant, case.input)
    T = 1.0 / setup.controller_rate_hz
    law = LinearLaw(np.array([[pole]]), np.array([[1.0, 0.05]]), np.array([[-200.0]]),
                    np.array([[gain_v, gain_a]]), np.zeros(1))
    inner = _Inner(every * T)
    inner.small_signal_law = lambda: law
    held = HeldController(inner, every, T)
    loops = held_closed_loop(plant, held, setup.settings())
    slow_settings = dataclasses.replace(setup.settings(), controller_rate_hz=setup.controller_rate_hz / every)
    m = Simulator(plant, SmallSignal.of(inner), slow_settings).closed_loop()[0]
    slow = float(np.max(np.abs(np.linalg.eigvals(m))))
    assert held_spectral_radius(loops) ** every == pytest.approx(slow, rel=1e-9)


_SETUP_CACHE = {}


def _design_setup(folder):
    if "s" not in _SETUP_CACHE:
        spec = load_study(_study(folder, duration=2.0, controllers='[[controllers]]\nname = "passive"\n'))
        occupants = resolve_occupants(spec.occupants, spec.axis, spec.folder, spec.path)
        _SETUP_CACHE["s"] = study_setup(spec), expand_cases(spec, occupants)[1][0]
    return _SETUP_CACHE["s"]
