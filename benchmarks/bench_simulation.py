"""Benchmark of the simulation engine: 60 s of floor input at 1 kHz.

Prints, for each engine path, the wall time, the multiple of real time, and
the ratio against peers run in the same process on the same closed loop:

* fast path (``StateFeedback``) vs ``control.forced_response`` on the exact
  discrete closed loop, ``scipy.signal.dlsim`` on it, and a naive numpy loop;
* per-sample path with a plain Python controller object vs the naive loop;
* per-sample path with an end-stop element (10 s; figures only, no target);
* the truth simulator (``workbench.rig.truth.run_truth``) on the ideal and the
  realistic truth, and the virtual rig (``workbench.rig.virtual.simulate_run``),
  with the default LQG on EM1, 60 s at 500 Hz (and the OSQP MPC at 250 Hz on
  the realistic truth, stepped from Python: the driven loop): the compiled stepper
  (``workbench.physics.stepper``) against today's Python loop
  (``benchmarks/reference_truth_loop.py``) in the same process, wall and CPU
  time, and the first call's cost (Numba's cache load, or its compile);
* the simulator with nonlinear elements or a semi-active damper (``ElementIntegrator``: stops,
  friction, the damper's lag), 20 s of EM1 at 500 Hz: the compiled element stepper
  (``workbench.physics.element_stepper``; the whole loop for the guarded LQG, a Python controller driven
  per period) against its Python reference (``path="per_sample_python"``) in the same process;
* the simulator's per-sample path on the design model (``Simulator.run``, what a study's ideal
  truth runs) with the guarded default LQG and skyhook and a clipping linear law, 60 s of EM1 at
  500 Hz: compiled (``workbench.physics.stepper.simulator_loop``) against the Python loop
  (``path="per_sample_python"``) in the same process (``--ideal`` prints these alone).

The plant is the project's coupled seat-human plant (fitted human, default
seat, ideal actuator) under a python-control LQR gain.

Small matrix products gain nothing from a BLAS thread pool: with OpenBLAS's default threads the
realistic truth case took 111 ms wall and 215 ms CPU (the second thread spinning), with one 111 ms of
both.  So the benchmark runs with one BLAS thread (the issue's "on one core") unless
``OMP_NUM_THREADS`` / ``OPENBLAS_NUM_THREADS`` is set in the environment.

Targets from the issues: fast path >= 1000x real time, per-sample path >= 50x;
the realistic LQG truth case >= 500x real time on one core (<= 0.12 s for 60 s).
Run: ``python3 benchmarks/bench_simulation.py`` (no assertions; figures only);
``--truth`` prints the truth paths alone, ``--ideal`` the design model's per-sample paths alone,
``--elements`` the element paths alone (any of them together prints those).
"""

from __future__ import annotations

import dataclasses
import os
import sys
import time
from pathlib import Path

from workbench.pool import SINGLE_THREAD_ENV  # the standard library only, no NumPy

for _name, _value in SINGLE_THREAD_ENV.items():
    os.environ.setdefault(_name, _value)  # before NumPy is imported (see the docstring)

import control
import numpy as np
import scipy.signal

from controllers import Controller, StateFeedback
from workbench.seat.coupling import coupled_vertical_plant
from workbench.simulation.elements import EndStop
from workbench.simulation.simulator import SimulationSettings, Simulator

DURATION_S = 60.0
RATE_HZ = 1000.0
REPEATS = 10


class PythonStateFeedback(Controller):
    """u = -K x written as an ordinary Python controller object."""

    measurement_names = ("state",)
    sample_time_s = None

    def __init__(self, gain):
        self.gain = np.asarray(gain, dtype=float)

    def reset(self):
        pass

    def step(self, measurement):
        return float(-(self.gain @ measurement))


def best_of(fn, repeats=REPEATS):
    """Best wall time of ``repeats`` calls (s) and the last return value.

    The best, not the mean: other work on a shared machine only ever adds time.
    """
    best, out = np.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def lqr_gain(plant) -> np.ndarray:
    """A state-feedback gain for the benchmark: python-control's LQR on head acceleration and stroke.

    Weights: 1 (m/s^2)^-2 on head_acc, (1/0.02 m)^2 on stroke, (1/1000 N)^2 on force.
    """
    outs = plant.output_labels
    iu = plant.input_labels.index("force")
    ch, cs = plant.C[outs.index("head_acc")], plant.C[outs.index("stroke")]
    q = np.outer(ch, ch) + np.outer(cs, cs) / 0.02**2
    gain, _, _ = control.lqr(plant.A, plant.B[:, [iu]], q, np.array([[1e-6]]))
    return np.asarray(gain)[0]


def main() -> None:
    plant = coupled_vertical_plant()  # the project's fitted human on the default seat
    gain = lqr_gain(plant)
    t = np.arange(int(DURATION_S * RATE_HZ) + 1) / RATE_HZ
    rng = np.random.default_rng(1)
    floor = scipy.signal.lfilter(*scipy.signal.butter(2, 20.0, fs=RATE_HZ), rng.normal(size=t.size))

    fast = Simulator(plant, StateFeedback(gain))
    slow = Simulator(plant, PythonStateFeedback(gain), SimulationSettings(path="per_sample"))
    t_fast, r_fast = best_of(lambda: fast.run(t, floor))
    t_fast_setup, _ = best_of(lambda: Simulator(plant, StateFeedback(gain)).run(t, floor))
    t_slow, r_slow = best_of(lambda: slow.run(t, floor), repeats=2)

    # Peers on the same exact discrete closed loop.
    m, e, c_out, d_out, _ = fast.closed_loop()
    v = np.column_stack([floor[:-1], floor[1:]])
    v = np.vstack([v, v[-1]])
    dsys = control.ss(m, e, c_out, d_out, 1.0 / RATE_HZ)
    t_ctrl, r_ctrl = best_of(lambda: control.forced_response(dsys, T=t, U=v.T), repeats=2)
    t_dlsim, r_dlsim = best_of(lambda: scipy.signal.dlsim((m, e, c_out, d_out, 1.0 / RATE_HZ), v, t=t), repeats=2)

    def naive():
        z = np.zeros(m.shape[0])
        out = np.empty((t.size, m.shape[0]))
        for k in range(t.size):
            out[k] = z
            z = m @ z + e @ v[k]
        return out

    t_naive, _ = best_of(naive, repeats=2)

    head_fast = r_fast.channel("head_acc")
    dev_ctrl = np.max(np.abs(np.asarray(r_ctrl.outputs)[plant.output_labels.index("head_acc")] - head_fast))
    dev_slow = np.max(np.abs(r_slow.channel("head_acc") - head_fast))
    scale = np.max(np.abs(head_fast))

    print(f"{DURATION_S:g} s of simulated time at {RATE_HZ:g} Hz ({t.size} samples), "
          f"{fast.closed_loop()[0].shape[0]}-state closed loop")
    print(f"fast path (StateFeedback)            : {t_fast * 1e3:8.1f} ms  {DURATION_S / t_fast:9.0f}x real time"
          f"  (target >= 1000x)")
    print(f"  incl. discretisation/set-up          : {t_fast_setup * 1e3:8.1f} ms  "
          f"{DURATION_S / t_fast_setup:9.0f}x real time")
    print(f"per-sample path (Python controller)  : {t_slow * 1e3:8.1f} ms  {DURATION_S / t_slow:9.0f}x real time"
          f"  (target >= 50x)")
    print(f"peer control.forced_response (discrete closed loop): {t_ctrl * 1e3:8.1f} ms -> fast path "
          f"{t_ctrl / t_fast:6.1f}x faster")
    print(f"peer scipy.signal.dlsim (same)                      : {t_dlsim * 1e3:8.1f} ms -> fast path "
          f"{t_dlsim / t_fast:6.1f}x faster")
    print(f"peer naive numpy loop (same)                        : {t_naive * 1e3:8.1f} ms -> fast path "
          f"{t_naive / t_fast:6.1f}x faster, per-sample path {t_naive / t_slow:5.2f}x")
    print(f"agreement: |fast - forced_response| / max = {dev_ctrl / scale:.1e}, "
          f"|fast - per-sample| / max = {dev_slow / scale:.1e} (head_acc)")

    # Per-sample path with a nonlinear element (Lawson RK4, default sub-steps), 10 s.
    n10 = int(10 * RATE_HZ) + 1
    stop = Simulator(plant, StateFeedback(gain), elements=[EndStop(0.02, 2e5)])
    t_stop, r_stop = best_of(lambda: stop.run(t[:n10], 20.0 * floor[:n10]), repeats=1)
    contact = np.mean(r_stop.channel("element_force") != 0.0)
    print(f"per-sample path with EndStop (10 s, in contact {100 * contact:.0f} % of samples): "
          f"{t_stop * 1e3:.0f} ms ({10.0 / t_stop:.0f}x real time)")


TRUTH_RATE_HZ = 500.0
TRUTH_FORCE_LIMIT_N = 1000.0
TRUTH_REALISTIC = ("suspension-friction:force_n=40", "actuator-lag:bandwidth_hz=20,delay_s=0.005",
                   "end-stop:travel_m=0.05")


def _timed(fn, repeats):
    """(best wall s, best CPU s of this process, last return value) of ``repeats`` calls."""
    wall, cpu, out = np.inf, np.inf, None
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        wall, cpu = min(wall, time.perf_counter() - w0), min(cpu, time.process_time() - c0)
    return wall, cpu, out


def _max_rel(a, b) -> float:
    """Largest |a - b| over the channels, relative to each channel's peak."""
    worst = 0.0
    for name in ("seat_acc", "head_acc", "stroke", "stroke_vel", "force", "force_cmd"):
        x, y = getattr(a, name), getattr(b, name)
        worst = max(worst, float(np.max(np.abs(x - y)) / max(np.max(np.abs(y)), 1e-300)))
    return worst


def truth_paths() -> None:
    """The truth simulator and the virtual rig: compiled stepper vs today's loop, in this process.

    Today's loop holds the nonlinear forces over each sub-step; the stepper integrates them by Lawson-RK4
    (docs/simulation.md, "One stepper"), so on the realistic truth "max rel. diff" is that scheme's change
    (about 1e-2 of a channel's peak: the held scheme's error), on the ideal truth rounding.
    """
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from reference_truth_loop import reference_run_truth

    c0, w0 = time.process_time(), time.perf_counter()
    import workbench.physics.stepper as stepper  # numba, and the cached machine code on first call
    import_cpu, import_wall = time.process_time() - c0, time.perf_counter() - w0

    import workbench.rig.virtual as virtual
    from workbench.iso.excitation import iso7096_excitation
    from workbench.plugins import controller_factory
    from workbench.rig.description import build_rig
    from workbench.rig.effects import parse_effect
    from workbench.rig.truth import Sensors, run_truth, truth_model
    from workbench.seat.design_context import DesignContext

    fs = TRUTH_RATE_HZ
    rig = build_rig(name="bench", axis="vertical", human="default", human_source="default",
                    seat_values={"ms": 20.0, "ks": 6662.0, "cs": 424.1, "stroke_limit_m": 0.05},
                    cushion_values=None, actuator_model="ideal", actuator_values={}, controller_rate_hz=fs,
                    source="bench", where="bench")
    ctx = DesignContext(human="default", input_name="EM1", force_limit_n=TRUTH_FORCE_LIMIT_N, controller_rate_hz=fs)
    lqg = controller_factory("lqg")(ctx)
    w = iso7096_excitation("EM1", DURATION_S, fs, seed=1).acc_mps2
    level = float(np.sqrt(np.mean(w ** 2)))
    sensors = Sensors(acc_noise_mps2=0.02, acc_bias_mps2=0.02, stroke_noise_m=1e-4).offsets(
        w.size, np.random.default_rng([1, 2631]))
    cases = {}
    for label, texts, offsets in (("ideal truth", (), None), ("realistic truth", TRUTH_REALISTIC, sensors)):
        effs = [parse_effect(e) for e in texts]
        model = truth_model(rig, effs, level)
        nl = [e for e in effs if e.is_nonlinear]
        cases[label] = (model, nl, offsets)

    print(f"\ntruth paths: default LQG on EM1, {DURATION_S:g} s at {fs:g} Hz ({w.size} samples), "
          f"4 sub-steps with nonlinear effects")
    model, nl, offsets = cases["realistic truth"]
    first_wall, first_cpu, _ = _timed(lambda: run_truth(model, rig, nl, lqg, w, fs, 4, offsets,
                                                        TRUTH_FORCE_LIMIT_N), 1)
    stats = stepper.truth_loop.stats
    print(f"import numba + stepper: {import_cpu:.2f} s CPU ({import_wall:.2f} s wall); first call: "
          f"{first_cpu:.2f} s CPU ({first_wall:.2f} s wall), machine code "
          f"{'loaded from the cache' if stats.cache_hits else 'compiled (no cache yet)'}")
    plain = controller_factory("lqg")(ctx, endstop_guard=False)
    for label, (model, nl, offsets) in cases.items():
        # The default LQG carries the end-stop guard (compiled with the law); the unguarded law for comparison.
        for tag, ctrl in (("", lqg), (", no guard", plain)):
            t_new, c_new, new = _timed(lambda: run_truth(model, rig, nl, ctrl, w, fs, 4, offsets,
                                                         TRUTH_FORCE_LIMIT_N), REPEATS)
            t_ref, c_ref, ref = _timed(lambda: reference_run_truth(model, rig, nl, ctrl, w, fs, 4, offsets,
                                                                   TRUTH_FORCE_LIMIT_N), 1)
            print(f"{label + tag:16s} compiled: {t_new * 1e3:7.1f} ms wall {DURATION_S / t_new:6.0f}x, "
                  f"{c_new * 1e3:7.1f} ms CPU {DURATION_S / c_new:6.0f}x real time | today's loop: {t_ref * 1e3:7.0f} "
                  f"ms wall, {c_ref * 1e3:7.0f} ms CPU ({DURATION_S / c_ref:4.0f}x) | ratio {c_ref / c_new:5.0f}x CPU | "
                  f"max rel. diff {_max_rel(new, ref):.1e}"
                  + ("  (target >= 500x)" if label == "realistic truth" and not tag else ""))
    # The guarded LQG stepped from Python (its guarded_law() hidden): the driven loop it took before.
    model, nl, offsets = cases["realistic truth"]

    class Hidden:
        measurement_names, sample_time_s, name = lqg.measurement_names, lqg.sample_time_s, "hidden"
        reset, step = lqg.reset, lqg.step

    t_new, c_new, new = _timed(lambda: run_truth(model, rig, nl, Hidden(), w, fs, 4, offsets, TRUTH_FORCE_LIMIT_N), 2)
    t_ref, c_ref, ref = _timed(lambda: run_truth(model, rig, nl, lqg, w, fs, 4, offsets, TRUTH_FORCE_LIMIT_N), 2)
    print(f"{'realistic, LQG':16s} driven:   {t_new * 1e3:7.1f} ms wall {DURATION_S / t_new:6.0f}x, {c_new * 1e3:7.1f} ms "
          f"CPU {DURATION_S / c_new:6.0f}x real time (the guarded LQG stepped from Python) | compiled / driven "
          f"{c_new / c_ref:4.0f}x CPU | max rel. diff {_max_rel(ref, new):.1e}")

    # A QP controller, stepped from Python (the driven loop): the OSQP MPC at 250 Hz, its force held 2 samples.
    mpc = controller_factory("mpc-osqp")(dataclasses.replace(ctx, controller_rate_hz=fs / 2))
    model, nl, offsets = cases["realistic truth"]
    run_truth(model, rig, nl, mpc, w[:10], fs, 4, None, TRUTH_FORCE_LIMIT_N)  # compile (or load) the driven loop
    t_new, c_new, new = _timed(lambda: run_truth(model, rig, nl, mpc, w, fs, 4, offsets, TRUTH_FORCE_LIMIT_N), 2)
    t_ref, c_ref, ref = _timed(lambda: reference_run_truth(model, rig, nl, mpc, w, fs, 4, offsets,
                                                           TRUTH_FORCE_LIMIT_N), 1)
    print(f"{'realistic, MPC':16s} driven:   {t_new * 1e3:7.1f} ms wall {DURATION_S / t_new:6.0f}x, {c_new * 1e3:7.1f} ms CPU "
          f"{DURATION_S / c_new:6.0f}x real time | today's loop: {t_ref * 1e3:7.0f} ms wall, {c_ref * 1e3:7.0f} ms "
          f"CPU ({DURATION_S / c_ref:4.0f}x) | ratio {c_ref / c_new:5.0f}x CPU | max rel. diff {_max_rel(new, ref):.1e}")

    spec = virtual.RunSpec("lqg", "EM1", 1.0, lqg, "lqg")
    effs = tuple(parse_effect(e) for e in TRUTH_REALISTIC)

    def rig_run():
        return virtual.simulate_run(rig, effs, spec, DURATION_S, seed=1)

    t_new, c_new, rec_new = _timed(rig_run, REPEATS)
    today = virtual.run_truth
    virtual.run_truth = reference_run_truth
    try:
        t_ref, c_ref, rec_ref = _timed(rig_run, 1)
    finally:
        virtual.run_truth = today
    diff = max(float(np.max(np.abs(rec_new[k] - rec_ref[k])) / max(np.max(np.abs(rec_ref[k])), 1e-300))
               for k in ("seat_acc_mps2", "head_acc_mps2", "stroke_m", "force_n"))
    print(f"{'virtual rig':16s} compiled: {t_new * 1e3:7.1f} ms wall {DURATION_S / t_new:6.0f}x, {c_new * 1e3:7.1f} ms CPU "
          f"{DURATION_S / c_new:6.0f}x real time | today's loop: {t_ref * 1e3:7.0f} ms wall, {c_ref * 1e3:7.0f} ms "
          f"CPU ({DURATION_S / c_ref:4.0f}x) | ratio {c_ref / c_new:5.0f}x CPU | max rel. diff {diff:.1e}")


def ideal_paths() -> None:
    """The design model's per-sample path (a study's ideal truth): compiled vs the Python loop, in this process."""
    from controllers import LinearController
    from controllers.lqg import design_lqg
    from controllers.skyhook import design_skyhook
    from workbench.iso.excitation import iso7096_excitation
    from workbench.seat.design_context import DesignContext

    fs = TRUTH_RATE_HZ
    plant = coupled_vertical_plant()
    ctx = DesignContext(input_name="EM1", force_limit_n=TRUTH_FORCE_LIMIT_N, controller_rate_hz=fs)
    w = iso7096_excitation("EM1", DURATION_S, fs, seed=1).acc_mps2
    t = np.arange(w.size) / fs
    clipping = LinearController([[0.99]], [[1e-3]], [[-2e4]], [[-1500.0]], ("stroke_vel",), 1.0 / fs,
                                force_limit_n=40.0, antiwindup=[1e-4], name="clipping")
    cases = (("guarded LQG", design_lqg(ctx), w), ("guarded skyhook", design_skyhook(ctx), w),
             ("clipping law (saturated)", clipping, 4.0 * w))
    print(f"\ndesign model, per-sample path: {DURATION_S:g} s of EM1 at {fs:g} Hz ({w.size} samples)")
    c0, w0 = time.process_time(), time.perf_counter()
    Simulator(plant, cases[0][1], SimulationSettings(controller_rate_hz=fs)).run(t[:10], w[:10])
    print(f"first call (Numba's cache load or compile, with the import): {time.process_time() - c0:.2f} s CPU "
          f"({time.perf_counter() - w0:.2f} s wall)")
    for label, ctrl, floor in cases:
        for delay_s in (0.0, 0.005):
            st = dict(controller_rate_hz=fs, actuator_delay_s=delay_s)
            new_sim = Simulator(plant, ctrl, SimulationSettings(**st))
            ref_sim = Simulator(plant, ctrl, SimulationSettings(path="per_sample_python", **st))
            t_new, c_new, new = _timed(lambda: new_sim.run(t, floor), REPEATS)
            t_ref, c_ref, ref = _timed(lambda: ref_sim.run(t, floor), 2)
            diff = max(float(np.max(np.abs(new.channels[k] - ref.channels[k])) / max(np.max(np.abs(ref.channels[k])),
                                                                                      1e-300)) for k in ref.channels)
            print(f"{label + (f', delay {delay_s * 1e3:g} ms' if delay_s else ''):36s} compiled: {t_new * 1e3:6.1f} ms "
                  f"wall, {c_new * 1e3:6.1f} ms CPU ({DURATION_S / c_new:5.0f}x real time) | Python loop: "
                  f"{t_ref * 1e3:6.0f} ms wall, {c_ref * 1e3:6.0f} ms CPU ({DURATION_S / c_ref:4.0f}x) | ratio "
                  f"{c_ref / c_new:4.0f}x CPU | path {new.path} | max rel. diff {diff:.1e}")


def element_paths() -> None:
    """The simulator with nonlinear elements or a semi-active damper (``ElementIntegrator``): the compiled
    element stepper (``workbench.physics.element_stepper``) against its Python reference
    (``path="per_sample_python"``) in the same process, 20 s of EM1 at 500 Hz."""
    from controllers.lqg import design_lqg
    from workbench.iso.excitation import iso7096_excitation
    from workbench.plugins import controller_factory
    from workbench.seat.design_context import DesignContext
    from workbench.seat.semi_active import SemiActiveDamper
    from workbench.simulation.elements import CoulombFriction

    fs, duration_s = TRUTH_RATE_HZ, 20.0
    ctx = DesignContext(input_name="EM1", force_limit_n=TRUTH_FORCE_LIMIT_N, controller_rate_hz=fs)
    plant = ctx.plant()
    w = iso7096_excitation("EM1", duration_s, fs, seed=1).acc_mps2
    t = np.arange(w.size) / fs
    lqg = design_lqg(ctx)

    class Hidden:  # the guarded LQG stepped from Python (its guarded_law() hidden): the driven engine
        measurement_names, sample_time_s, name = lqg.measurement_names, lqg.sample_time_s, "hidden"
        reset, step = lqg.reset, lqg.step

    damper = SemiActiveDamper(150.0, 3000.0, 0.015)
    semi_ctx = dataclasses.replace(ctx, semi_active=damper)
    skyhook = controller_factory("semi-skyhook")(semi_ctx)
    stops = [EndStop(0.01, 2e5, damping_n_s_per_m=500.0), CoulombFriction(40.0)]
    cases = (("guarded LQG, stop + friction", plant, lqg, stops, None, 0.0),
             ("guarded LQG, stop + friction, delay 5 ms", plant, lqg, stops, None, 0.005),
             ("LQG from Python, stop + friction", plant, Hidden(), stops, None, 0.0),
             ("semi-skyhook, damper", semi_ctx.plant(pade=False), skyhook, [], damper, 0.0),
             ("semi-skyhook, damper + stop", semi_ctx.plant(pade=False), skyhook, stops[:1], damper, 0.0))
    print(f"\nelements (ElementIntegrator): {duration_s:g} s of EM1 at {fs:g} Hz ({w.size} samples), "
          f"4 Lawson-RK4 sub-steps")
    c0, w0 = time.process_time(), time.perf_counter()
    Simulator(plant, lqg, SimulationSettings(controller_rate_hz=fs), elements=stops).run(t[:10], w[:10])
    print(f"first call (Numba's cache load or compile, with the import): {time.process_time() - c0:.2f} s CPU "
          f"({time.perf_counter() - w0:.2f} s wall)")
    for label, pl, ctrl, els, semi, delay_s in cases:
        st = dict(controller_rate_hz=fs, actuator_delay_s=delay_s)
        new_sim = Simulator(pl, ctrl, SimulationSettings(**st), elements=els, semi_active=semi)
        ref_sim = Simulator(pl, ctrl, SimulationSettings(path="per_sample_python", **st), elements=els,
                            semi_active=semi)
        floor = 3.0 * w if els else w
        new_sim.run(t[:10], floor[:10])  # each engine's first call (its specialisation) outside the timing
        t_new, c_new, new = _timed(lambda: new_sim.run(t, floor), 3)
        t_ref, c_ref, ref = _timed(lambda: ref_sim.run(t, floor), 1)
        diff = max(float(np.max(np.abs(new.channels[k] - ref.channels[k])) / max(np.max(np.abs(ref.channels[k])),
                                                                                  1e-300)) for k in ref.channels)
        contact = (f", in stop contact {100 * np.mean(np.abs(ref.channels['stroke']) > els[0].stroke_limit_m):.1f} "
                   f"% of samples" if els else "")
        print(f"{label:42s} {new_sim.per_sample_engine:8s}: {t_new * 1e3:6.1f} ms wall, {c_new * 1e3:6.1f} ms CPU "
              f"({duration_s / c_new:5.0f}x real time) | Python: {t_ref * 1e3:6.0f} ms wall, {c_ref * 1e3:6.0f} ms CPU "
              f"({duration_s / c_ref:4.0f}x) | ratio {c_ref / c_new:4.0f}x CPU | max rel. diff {diff:.1e}{contact}")


if __name__ == "__main__":
    args = sys.argv[1:]
    picked = {a for a in args if a in ("--truth", "--ideal", "--elements")}
    if not picked:
        main()
    if not picked or "--truth" in picked:
        truth_paths()
    if not picked or "--ideal" in picked:
        ideal_paths()
    if not picked or "--elements" in picked:
        element_paths()
