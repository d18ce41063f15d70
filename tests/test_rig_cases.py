"""Small virtual cases shared by the rig and diagnosis tests (short runs keep the suite fast); no tests of its own."""

from __future__ import annotations

import math

import numpy as np

from controllers import LinearController
from workbench.rig.description import build_rig
from workbench.rig.virtual import RunSpec, VirtualRigConfig, as_run_logs, simulate_case


def skyhook_like(rate_hz: float = 1000.0, c_sky_ns_per_m: float = 900.0) -> LinearController:
    """``u = -c_sky v_seat`` with the seat's absolute velocity from a leaky integral (0.2 Hz) of seat_acc."""
    T = 1.0 / rate_hz
    a = math.exp(-2 * math.pi * 0.2 * T)
    return LinearController([[a]], [[T]], [[-c_sky_ns_per_m]], [[0.0]], ("seat_acc",), T, name="skyhook-like")


def nominal_rig():
    """The example seat with an ideal actuator and the project's fitted occupant."""
    return build_rig(name="test-rig", axis="vertical", human="default", human_source="default",
                     seat_values={"ms": 20.0, "ks": 6662.0, "cs": 424.1, "stroke_limit_m": 0.05},
                     cushion_values=None, actuator_model="ideal", actuator_values={},
                     controller_rate_hz=1000.0, source="<test>", where="<test>")


def case(effects=(), duration_s: float = 12.0, seed: int = 3):
    """Four runs: three passive EM1 levels and two skyhook-like active runs."""
    runs = (RunSpec("p03", "EM1", 0.3, None, seed=1), RunSpec("p06", "EM1", 0.6, None, seed=2),
            RunSpec("p10", "EM1", 1.0, None, seed=3),
            RunSpec("a05", "EM1", 0.5, skyhook_like(), "skyhook-like", seed=4),
            RunSpec("a08", "EM1", 0.8, skyhook_like(), "skyhook-like", seed=5))
    config = VirtualRigConfig(rig=nominal_rig(), effects=tuple(effects), runs=runs, duration_s=duration_s, seed=seed)
    records = simulate_case(config)
    return config, records, as_run_logs(config, records)


__all__ = ["skyhook_like", "nominal_rig", "case", "np"]
