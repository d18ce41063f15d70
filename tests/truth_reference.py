"""The truth's reference for the compiled stepper's tests: run_truth's NumPy loop, the same scheme stepped in Python.

:func:`python_run_truth` hands :func:`workbench.rig.truth.run_truth` the nonlinear effects wrapped as
duck-typed effects (objects with their own ``frame_force_n`` / ``cushion_force_n``, which the compiled
stepper cannot code), so it takes its NumPy loop: the one scheme (Lawson-RK4 sub-steps on the exact linear
part) written with NumPy products, the laws evaluated by :data:`workbench.physics.laws.SCALAR`, the
controller stepped in Python.  Without a nonlinear effect the truth is linear, unchanged by the one stepper,
and the reference is still the pre-stepper loop (``benchmarks/reference_truth_loop.py``).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

from workbench.physics import laws
from workbench.rig.description import build_rig
from workbench.rig.truth import run_truth

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from reference_truth_loop import reference_run_truth  # noqa: E402


#: The realistic truth's nonlinear and lagging effects as the truth tests write them (the preset's friction,
#: actuator and stops).
REALISTIC = ("suspension-friction:force_n=40", "actuator-lag:bandwidth_hz=20,delay_s=0.005", "end-stop:travel_m=0.05")
#: The TruthRun channels the truth tests compare.
CHANNELS = ("seat_acc", "head_acc", "stroke", "stroke_vel", "force", "force_cmd")


class DuckEffect:
    """An :class:`~workbench.rig.effects.Effect` hidden behind its two force methods (floats in, float out)."""

    is_nonlinear = True

    def __init__(self, effect):
        self.effect, self.name = effect, effect.name

    def frame_force_n(self, stroke_m, stroke_vel_mps):
        return float(self.effect.frame_force_n(stroke_m, stroke_vel_mps, ops=laws.SCALAR))

    def cushion_force_n(self, compression_m, k1):
        return float(self.effect.cushion_force_n(compression_m, k1, ops=laws.SCALAR))


def python_run_truth(model, rig, nonlinear, controller, w, fs, substeps=4, offsets=None, force_limit_n=math.inf,
                     semi_active=None):
    """:func:`run_truth` through its NumPy loop (see the module's docstring); the same arguments."""
    if not nonlinear and semi_active is None:
        return reference_run_truth(model, rig, nonlinear, controller, w, fs, substeps, offsets, force_limit_n)
    return run_truth(model, rig, [DuckEffect(e) for e in nonlinear], controller, w, fs, substeps, offsets,
                     force_limit_n, semi_active)


def default_rig(rate_hz: float):
    """The default seat as a rig (20 kg frame, ks 6662 N/m, cs 424.1 N*s/m, +-50 mm; ideal actuator) at ``rate_hz``."""
    return build_rig(name="t", axis="vertical", human="default", human_source="default",
                     seat_values={"ms": 20.0, "ks": 6662.0, "cs": 424.1, "stroke_limit_m": 0.05},
                     cushion_values=None, actuator_model="ideal", actuator_values={},
                     controller_rate_hz=rate_hz, source="test", where="test")


def stepped_in_python(controller):
    """The same controller with its linear and guarded laws hidden: run_truth then steps it from Python."""

    class Hidden:
        measurement_names = controller.measurement_names
        sample_time_s = controller.sample_time_s
        name = "hidden"

        def reset(self):
            controller.reset()

        def step(self, m):
            return controller.step(m)

    return Hidden()
