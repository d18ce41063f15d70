"""Choosing the one stepper's scheme: the truth's error against the independent rig, and its cost per sample.

The truth (:func:`workbench.rig.truth.run_truth`, 500 Hz, ideal actuator seat of tests/test_truth_stepper.py)
and :mod:`benchmarks.independent_rig` (an explicit M, C, K model, classical RK4, its own force laws) run the
same floor (3 s of EM1), the same effects and the same controller (passive, the default LQG) with exact
sensors.  The reference is the independent rig at 64 sub-steps (h = 31 us, converged: its 32-sub-step
run differs from it by less than 1e-6 of the peak); every error is the largest difference over the record
divided by the reference's peak, for the stroke and the seat acceleration, and the relative difference of
the seat acceleration's r.m.s. (what a study's SEAT value is made of).

Rows: ``held`` is the truth's scheme before the one stepper (the nonlinear forces held over each
sub-step, ``benchmarks/reference_truth_loop.py``, in Python); ``lawson-rk4`` is ``run_truth`` as it is now
(with ``--substeps``); ``independent`` is the independent rig at the same sub-steps (RK4 on everything).
The last column is run_truth's CPU per sample (median of 5; 1 s warm-up run first).

Run: ``python benchmarks/one_stepper_scheme.py`` (about a minute of CPU); under another checkout with
``PYTHONPATH=CHECKOUT`` to time its run_truth.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import independent_rig as ir  # noqa: E402
from reference_truth_loop import reference_run_truth  # noqa: E402

from controllers.lqg import design_lqg  # noqa: E402
from workbench.iso.excitation import iso7096_excitation  # noqa: E402
from workbench.rig.description import build_rig  # noqa: E402
from workbench.rig.effects import parse_effect  # noqa: E402
from workbench.rig.truth import run_truth, truth_model  # noqa: E402
from workbench.seat.design_context import DesignContext  # noqa: E402

RATE_HZ = 500.0
DURATION_S = 3.0
FORCE_LIMIT_N = 1000.0
#: (label, workbench effects, the independent rig's effects under the same laws)
CASES = (
    ("realistic (friction 40 N, lag 20 Hz + 5 ms, stops at 50 mm)",
     ("suspension-friction:force_n=40", "actuator-lag:bandwidth_hz=20,delay_s=0.005", "end-stop:travel_m=0.05"),
     (ir.IndependentEffect("suspension-friction", "tanh", {"force_n": 40.0, "smoothing_mps": 0.005}),
      ir.IndependentEffect("actuator-lag", "lag", {"bandwidth_hz": 20.0, "delay_s": 0.005}),
      ir.IndependentEffect("end-stop", "linear", {"travel_m": 0.05, "stiffness_n_per_m": 5e4}))),
    ("stops at 4 mm (5e4 N/m), friction 40 N",
     ("end-stop:travel_m=0.004", "suspension-friction:force_n=40"),
     (ir.IndependentEffect("end-stop", "linear", {"travel_m": 0.004, "stiffness_n_per_m": 5e4}),
      ir.IndependentEffect("suspension-friction", "tanh", {"force_n": 40.0, "smoothing_mps": 0.005}))),
    ("stiff stops at 4 mm (2e5 N/m)",
     ("end-stop:travel_m=0.004,stiffness_n_per_m=200000",),
     (ir.IndependentEffect("end-stop", "linear", {"travel_m": 0.004, "stiffness_n_per_m": 2e5}),)),
    ("cushion hardening (cubic, ratio 1), friction 40 N",
     ("cushion-hardening", "suspension-friction:force_n=40"),
     (ir.IndependentEffect("cushion-hardening", "cubic", {"ratio": 1.0}),
      ir.IndependentEffect("suspension-friction", "tanh", {"force_n": 40.0, "smoothing_mps": 0.005}))),
)


def _rig():
    return build_rig(name="t", axis="vertical", human="default", human_source="default",
                     seat_values={"ms": 20.0, "ks": 6662.0, "cs": 424.1, "stroke_limit_m": 0.05},
                     cushion_values=None, actuator_model="ideal", actuator_values={},
                     controller_rate_hz=RATE_HZ, source="bench", where="bench")


def _errors(stroke, seat, ref):
    s_ref, a_ref = ref["stroke_m"], ref["seat_acc_mps2"]
    n = min(stroke.size, s_ref.size)
    rms = np.sqrt(np.mean(seat[:n] ** 2))
    rms_ref = np.sqrt(np.mean(a_ref[:n] ** 2))
    return (np.max(np.abs(stroke[:n] - s_ref[:n])) / np.max(np.abs(s_ref)),
            np.max(np.abs(seat[:n] - a_ref[:n])) / np.max(np.abs(a_ref)), abs(rms - rms_ref) / rms_ref)


def _cpu_per_sample(fn, n):
    times = []
    for _ in range(5):
        t0 = time.process_time()
        fn()
        times.append(time.process_time() - t0)
    return float(np.median(times)) / n


def main(substeps=(4, 8)):
    rig = _rig()
    lqg = design_lqg(DesignContext(controller_rate_hz=RATE_HZ, force_limit_n=FORCE_LIMIT_N))
    n = int(round(DURATION_S * RATE_HZ))
    w = iso7096_excitation("EM1", DURATION_S, RATE_HZ, seed=1).acc_mps2[:n]
    for label, texts, ind_effects in CASES:
        effs = [parse_effect(t) for t in texts]
        model = truth_model(rig, effs, float(np.sqrt(np.mean(w ** 2))))
        nl = [e for e in effs if e.is_nonlinear]
        print(label)
        for name, ctrl in (("passive", None), ("lqg", lqg)):
            run = ir.Run("r", "EM1", 1.0, ctrl, name, seed=1)
            ref = ir.simulate_runs(rig, ind_effects, [run], DURATION_S, noise=ir.Noise(0.0, 0.0, 0.0),
                                   substeps=64)[0]
            for m in substeps:
                held = reference_run_truth(model, rig, nl, ctrl, w, RATE_HZ, m, None, FORCE_LIMIT_N)
                new = run_truth(model, rig, nl, ctrl, w, RATE_HZ, m, None, FORCE_LIMIT_N)
                ind = ir.simulate_runs(rig, ind_effects, [run], DURATION_S, noise=ir.Noise(0.0, 0.0, 0.0),
                                       substeps=m)[0]
                cpu = _cpu_per_sample(lambda: run_truth(model, rig, nl, ctrl, w, RATE_HZ, m, None,  # noqa: B023
                                                        FORCE_LIMIT_N), n)
                for row, (s, a) in (("held", (held.stroke, held.seat_acc)),
                                    ("lawson-rk4", (new.stroke, new.seat_acc)),
                                    ("independent", (ind["stroke_m"], ind["seat_acc_mps2"]))):
                    e = _errors(np.asarray(s), np.asarray(a), ref)
                    extra = f"   run_truth {cpu * 1e6:6.2f} us/sample" if row == "lawson-rk4" else ""
                    print(f"  {name:7s} M={m:2d} {row:11s} stroke {e[0]:.2e}  seat_acc {e[1]:.2e}  "
                          f"seat r.m.s. {e[2]:.2e}{extra}")


if __name__ == "__main__":
    main()
