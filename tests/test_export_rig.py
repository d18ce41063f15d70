"""The exported controllers on the realistic rig (issue 16): stable, no stop contact, SEAT <= 0.35 on EM1.

``benchmarks/export_acceptance.py`` on a shorter record: EM1 for 20 s (the
study's record: seed 1, 250 Hz, 1 s fade-in) on the ``realistic`` truth (40 N
friction, 20 Hz / 5 ms actuator, end-stops at +-50 mm, the preset's sensor
noise and bias, +-1 kN saturation), run as a study runs a truth case at 500 Hz.
The LQG is exported as JSON by ``workbench control export`` and run by the
docs' reader; the OSQP MPC as C at its default 500 Hz (250 Hz before issue 23), compiled and run
through ctypes.  Each exported force is compared with the Python controller
it was written from, run on the same truth with the same sensor errors: the
JSON law to 1e-9 of the force r.m.s. (the reader does the same products, so
it is measured equal to the bit), the compiled MPC within 1 N (DAQP in C
against OSQP in Python, the tolerance tests/test_export_mpc.py states; here
measured 1.3e-11 N: the unconstrained optimum meets every row on this record
so both take the same closed form).

The default MPC misses SEAT 0.35 on this truth (measured 0.398 over these
20 s; 0.387 in the README's 60 s study): that assertion is an expected
failure, kept strict so it reports when a retuned default meets the bound.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

import export_acceptance as acc  # noqa: E402

from controllers.export.c_common import find_compiler  # noqa: E402

DURATION_S = 20.0


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    if find_compiler() is None:
        if os.environ.get("CI"):
            pytest.fail("no C compiler on a CI machine (.ci/run installs one)")
        pytest.skip("no C compiler on this machine (CI is not set)")
    spec = acc.rig_study(DURATION_S, ("realistic",))
    truth = spec.truths[0]
    loaded = acc.exported_controllers(tmp_path_factory.mktemp("export"), labels=("lqg-json", "mpc-osqp-c"))
    out = {}
    for label, (exported, _family, python) in loaded.items():
        out[label] = (exported, acc.run_on_truth(spec, truth, exported), acc.run_on_truth(spec, truth, python))
    return out


def test_rig_is_the_realistic_truth_at_the_study_rate():
    spec = acc.rig_study(DURATION_S, ("realistic",))
    truth = spec.truths[0]
    assert spec.controller_rate_hz == 500.0 and truth.force_limit_n == 1000.0
    assert truth.effect_texts == ("suspension-friction:force_n=40", "actuator-lag:bandwidth_hz=20,delay_s=0.005",
                                  "end-stop:travel_m=0.05")
    assert (truth.sensors.acc_noise_mps2, truth.sensors.acc_bias_mps2, truth.sensors.stroke_noise_m) == \
        (0.02, 0.02, 1e-4)


def test_exported_lqg_json_on_the_realistic_rig(runs):
    """The docs' reader on the exported LQG: stable, no stop contact, SEAT <= 0.35 (measured 0.300), and its
    force is the Python LQG's to 1e-9 of the r.m.s. (measured 0)."""
    reader, row, ref = runs["lqg-json"]
    assert reader.sample_time_s == 0.002 and reader.measurement_names == ("floor_acc", "seat_acc", "stroke")
    assert row["status"] == "ok" and row["samples"] == ref["samples"] >= DURATION_S * 500.0 - 1  # whole record
    assert row["stop_contact_samples"] == 0
    assert row["seat"] <= acc.SEAT_BOUND
    assert acc.agreement(row, ref)["force_diff_rel"] <= 1e-9


def test_exported_mpc_c_on_the_realistic_rig(runs):
    """The compiled MPC (500 Hz since issue 23, the study's rate; 250 Hz, held over two samples, before): stable,
    no stop contact, no fallback, and within 1 N of the Python mpc-osqp on the same truth."""
    compiled, row, ref = runs["mpc-osqp-c"]
    assert compiled.sample_time_s == 0.002
    assert row["status"] == "ok" and row["samples"] == ref["samples"] >= DURATION_S * 500.0 - 1  # whole record
    assert row["stop_contact_samples"] == 0 and row["fallbacks"] == 0
    assert np.isfinite(row["seat"])
    assert acc.agreement(row, ref)["force_diff_max_n"] <= 1.0


def test_exported_mpc_meets_the_seat_bound(runs):
    """At its default rate the exported MPC meets SEAT <= 0.35 (500 Hz, N = 42 on the still-floor stroke forecast
    since issue 23's sixth pass: measured 0.233 on this 20 s record, no stop contact, 2.8e-10 N from the Python MPC;
    N = 25 on the model's forecast 0.253; at 250 Hz, N = 63 it was 0.329 here and
    0.322 over 60 s with benchmarks/export_acceptance.py; at 100 Hz 0.398 / 0.387)."""
    _, row, _ = runs["mpc-osqp-c"]
    assert row["seat"] <= acc.SEAT_BOUND
