"""The MPC exported to C (controllers.export.c_mpc) against the Python MPCs in a 10 s EM1 closed loop."""

from __future__ import annotations

import os
import re
import shutil
import subprocess

import numpy as np
import pytest

from controllers.export.c_common import find_compiler
from controllers.export.c_mpc import CompiledMpc, compile_mpc, mpc_c_sources
from controllers.mpc import DAQP_PRIMAL_TOL
from controllers.mpc_casadi import design_mpc_casadi, design_mpc_casadi_nlp
from controllers.mpc_osqp import design_mpc_osqp
from workbench.errors import InputError
from workbench.iso.excitation import iso7096_excitation
from workbench.seat.design_context import DesignContext
from workbench.simulation import SimulationSettings, simulate

CC = find_compiler()
needs_cc = pytest.mark.skipif(CC is None and not os.environ.get("CI"),
                              reason="no C compiler (CI installs one, so there it fails instead)")
RATE_HZ = 100.0
#: 2.5x EM1: the stroke rows bind (|stroke| reaches the QP's 0.95 x 50 mm) on about a quarter of the steps.
LEVEL = 2.5


@pytest.fixture(scope="module")
def ctx():
    return DesignContext(controller_rate_hz=RATE_HZ)


@pytest.fixture(scope="module")
def loop(ctx):
    ex = iso7096_excitation("EM1", duration_s=10.0, fs_hz=RATE_HZ, seed=1)
    settings = SimulationSettings(controller_rate_hz=RATE_HZ)
    return lambda ctl: simulate(ctx.plant(), ctl, ex.time_s, LEVEL * ex.acc_mps2, settings)


@pytest.fixture(scope="module")
def python_runs(ctx, loop):
    # 25-step horizon and no guard, the design before issue 23: this file checks the constrained QP's C (the
    # guard's C: tests/test_controllers_endstop.py); at ACTIVE_HORIZON_S (5 steps at 100 Hz) fewer guesses bind.
    # With today's price on the high-passed force (force_hf_weight = 5): at DAQP's default primal tolerance its
    # answer stood 2.2e-7 outside a stroke row the exact solution holds, 2.0e-3 N from the guessed active sets
    # over the run; at controllers.mpc.DAQP_PRIMAL_TOL every double build agrees to 1e-9 N (docs/export.md).
    old = dict(horizon=25, endstop_guard=False)
    qp, osqp = design_mpc_casadi(ctx, **old), design_mpc_osqp(ctx, **old)
    return {"qp": (qp, loop(qp)), "osqp": (osqp, loop(osqp))}


@pytest.fixture(scope="module")
def compiled_runs(python_runs, loop, tmp_path_factory):
    if CC is None:
        pytest.fail("CI is set but no C compiler was found")
    ref = python_runs["qp"][0]
    out = {}
    for precision, guess in (("double", True), ("single", True), ("double", False)):
        key = precision if guess else "double-daqp-only"
        lib = compile_mpc(mpc_c_sources(ref, precision), tmp_path_factory.mktemp(f"mpc-{key}"), guess=guess)
        ctl = CompiledMpc(lib, ref.measurement_names, ref.sample_time_s, f"mpc-c-{key}")
        out[key] = (ctl, loop(ctl))
    return out


@needs_cc
def test_double_equals_python_mpcs(python_runs, compiled_runs, ctx):
    """Double precision: the C (guessed active sets, DAQP when none verifies) = DAQP in Python to 1e-6 N
    (both exact KKT points of the same QP; measured 8.0e-10 N); OSQP's
    continuation tolerance 1e-5 puts mpc-osqp within 1 N (measured 1.1e-9 N: its guessed active sets answer).  No fallbacks, constraints active."""
    qp, r_qp = python_runs["qp"]
    osqp, r_osqp = python_runs["osqp"]
    ctl, r_c = compiled_runs["double"]
    f = r_c.channel("force")
    assert np.abs(f - r_qp.channel("force")).max() <= 1e-6
    assert np.abs(f - r_osqp.channel("force")).max() <= 1.0
    assert ctl.fallback_count == 0 and qp.fallback_count == 0 and osqp.fallback_count == 0
    # the stroke constraint binds on part of the run: >= 10 % of the 1000 steps were constrained
    # (answered by mpc-osqp's active-set solves or by OSQP), and the stroke came within 10 % of the
    # QP's bound (0.95 x the limit)
    assert osqp.active_set_count + osqp.osqp_count >= 100
    assert np.abs(r_c.channel("stroke")).max() >= 0.9 * 0.95 * ctx.stroke_limit_m
    assert np.abs(f).max() <= ctx.force_limit_n


@needs_cc
def test_guessed_active_set_is_exercised_and_exact(compiled_runs):
    """The guess answers the constrained steps (measured: 398 of the 414, DAQP the other 16) and agrees with
    the DAQP-only build of the same sources (-DSEAT_CTRL_GUESS=0) to 1e-9 N (measured 8e-10 N: both are the
    QP's KKT point, DAQP's to its primal tolerance DAQP_PRIMAL_TOL; at DAQP's default 1e-6 it was 2.0e-3 N)."""
    ctl, r_c = compiled_runs["double"]
    only, r_only = compiled_runs["double-daqp-only"]
    constrained = only.qp_count
    assert only.guess_count == 0 and constrained >= 100  # the stroke rows bind on >= 10 % of the 1000 steps
    assert ctl.guess_count + ctl.qp_count == constrained
    assert ctl.guess_count >= 0.95 * constrained
    assert np.abs(r_c.channel("force") - r_only.channel("force")).max() <= 1e-9
    assert ctl.fallback_count == 0 and only.fallback_count == 0


@needs_cc
def test_single_within_one_percent(compiled_runs):
    """float arithmetic: force r.m.s. within 1 % of double's (measured 3.8e-5), first moves within 1 N (0.14 N)."""
    ctl_s, r_s = compiled_runs["single"]
    _, r_d = compiled_runs["double"]
    fs, fd = r_s.channel("force"), r_d.channel("force")
    rms_s, rms_d = np.sqrt(np.mean(fs ** 2)), np.sqrt(np.mean(fd ** 2))
    assert abs(rms_s - rms_d) <= 0.01 * rms_d
    assert np.abs(fs - fd).max() <= 1.0
    assert ctl_s.fallback_count == 0


def test_daqp_primal_tolerance_in_the_generated_qp(python_runs):
    """The double C's DAQP runs at the Python conic's primal tolerance (DAQP_PRIMAL_TOL, so its DAQP-only build
    lands on the guessed KKT point, test above); the single C keeps DAQP's own default (no settings line)."""
    line = re.compile(r"p\.settings\.primal_tol = ([^;]+);")
    double = line.findall(mpc_c_sources(python_runs["qp"][0], "double")["seat_mpc_qp.c"])
    assert len(double) == 1 and float(double[0]) == pytest.approx(DAQP_PRIMAL_TOL, rel=1e-12)
    assert not line.search(mpc_c_sources(python_runs["qp"][0], "single")["seat_mpc_qp.c"])


@needs_cc
@pytest.mark.parametrize("precision", ["double", "single"])
def test_compiles_as_c99_without_allocation(python_runs, tmp_path, precision):
    """`cc -std=c99 -O2 -Wall -c *.c` compiles with no error; no object asks for malloc/calloc/realloc/free."""
    files = mpc_c_sources(python_runs["qp"][0], precision)
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    run = subprocess.run([CC, "-std=c99", "-O2", "-Wall", "-c", *sorted(f for f in files if f.endswith(".c"))],
                         cwd=tmp_path, capture_output=True, text=True)
    assert run.returncode == 0 and "error" not in run.stderr, run.stderr[:2000]
    nm = shutil.which("nm")
    if nm:
        undefined = subprocess.run([nm, "-u", *sorted(str(p) for p in tmp_path.glob("*.o"))],
                                   capture_output=True, text=True).stdout
        assert not re.search(r"\b(malloc|calloc|realloc|free)\b", undefined), undefined


def test_header_is_the_issue_api(python_runs):
    header = mpc_c_sources(python_runs["qp"][0])["seat_controller.h"]
    for line in ("#define SEAT_CTRL_NY 3",
                 "extern const char *const seat_ctrl_measurements[SEAT_CTRL_NY];",
                 "extern const double seat_ctrl_sample_time_s;",
                 "void seat_ctrl_reset(void);",
                 "double seat_ctrl_step(const double y[SEAT_CTRL_NY]);",
                 "int seat_ctrl_fallback_count(void);",
                 "int seat_ctrl_guess_count(void);",
                 "int seat_ctrl_qp_count(void);"):
        assert line in header


def test_osqp_and_casadi_designs_export_the_same_law(python_runs):
    """The C solves the condensed QP whatever the Python solver: same design, same C but for its name."""
    a = mpc_c_sources(python_runs["qp"][0])["seat_controller.c"].split("\n", 1)[1]
    b = mpc_c_sources(python_runs["osqp"][0])["seat_controller.c"].split("\n", 1)[1]
    assert a == b


def test_nlp_and_bad_input_refused(ctx, python_runs):
    with pytest.raises(InputError, match=r"IPOPT.*export mpc-casadi or mpc-osqp") as err:
        mpc_c_sources(design_mpc_casadi_nlp(ctx))
    assert "\n" not in str(err.value)
    with pytest.raises(InputError, match="--precision must be double or single"):
        mpc_c_sources(python_runs["qp"][0], "half")
    with pytest.raises(InputError, match="is not an MPC"):
        mpc_c_sources(object())


def test_head_accelerometer_refused(ctx):
    """An MPC whose filter read the head accelerometer (a truth has one, a seat does not) is not written."""
    mpc = design_mpc_osqp(ctx, horizon=25, endstop_guard=False)
    mpc.measurement_names = ("floor_acc", "head_acc", "stroke")  # as if designed on a rig's head sensor
    with pytest.raises(InputError, match="'head_acc'.*no head accelerometer.*floor_acc, seat_acc, stroke, "
                                         "stroke_vel"):
        mpc_c_sources(mpc)
