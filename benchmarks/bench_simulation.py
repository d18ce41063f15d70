"""Benchmark of the simulation engine: 60 s of floor input at 1 kHz.

Prints, for each engine path, the wall time, the multiple of real time, and
the ratio against peers run in the same process on the same closed loop:

* fast path (``StateFeedback``) vs ``control.forced_response`` on the exact
  discrete closed loop, ``scipy.signal.dlsim`` on it, and a naive numpy loop;
* per-sample path with a plain Python controller object vs the naive loop;
* per-sample path with an end-stop element (10 s; figures only, no target).

The plant is the project's coupled seat-human plant (fitted human, default
seat, ideal actuator) under a python-control LQR gain.

Small matrix products use the BLAS thread pool; on a loaded machine set
``OPENBLAS_NUM_THREADS=1`` for steadier figures.

Targets from the issue: fast path >= 1000x real time, per-sample path >= 50x.
Run: ``python3 benchmarks/bench_simulation.py`` (no assertions; figures only).
"""

from __future__ import annotations

import time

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


if __name__ == "__main__":
    main()
