"""The MCU-fit MPC export (``--target mcu``, controllers.export.c_mpc_mcu): its QP, its C, its size, its CLI.

The problem is the default design's (250 Hz, N = 63) pre-stabilised and move-blocked QP.  The states
come from a 6 s closed loop of its Python twin (:class:`McuMpc`) at 2.5x EM1 on the design model, where
the stroke rows bind on about a third of the steps.
"""

from __future__ import annotations

import ctypes
import json
import os
import subprocess
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from controllers.export import c_sources
from controllers.export.c_common import compile_shared, find_compiler
from controllers.export.c_mpc import CompiledMpc, compile_mpc
from controllers.export.c_mpc_mcu import McuMpc, blocks_for, mcu_c_sources, mcu_qp, object_sizes, stroke_steps_for
from controllers.export.templates import fields, render
from controllers.mpc_osqp import design_mpc_osqp
from workbench.cli.main import main
from workbench.iso.excitation import iso7096_excitation
from workbench.seat.design_context import DesignContext
from workbench.simulation import SimulationSettings, simulate

CC = find_compiler()
needs_cc = pytest.mark.skipif(CC is None and not os.environ.get("CI"),
                              reason="no C compiler (CI installs one, so there it fails instead)")
RATE_HZ = 250.0
LEVEL = 2.5


def _cc():
    if CC is None:
        pytest.fail("CI is set but no C compiler was found")


@pytest.fixture(scope="module")
def ctx():
    return DesignContext(controller_rate_hz=RATE_HZ)


@pytest.fixture(scope="module")
def mpc(ctx):
    # The MPC as it was before issue 23 (0.25 s horizon, 63 steps at 250 Hz, the model's stroke forecast, the
    # default until issue 23's sixth pass; no end-stop guard, which the mcu target does not carry yet): the
    # blocking, the sizes and the binding counts below are this design's.
    # No lead on the floor's path either (floor_lead_s, the MPCs' default since issue 23's twenty-third pass): with
    # the default 3 ms the model's floor runs ahead of the plant's and this run's stroke reached 47.96 mm (48.33 mm
    # with 5 ms; 47.51 without), past the QP's 47.5 mm margin, which holds where the model's floor is the plant's.
    return design_mpc_osqp(ctx, horizon=63, stroke_forecast="model", endstop_guard=False, floor_lead_s=0.0)


@pytest.fixture(scope="module")
def qp(mpc):
    return mcu_qp(mpc)


@pytest.fixture(scope="module")
def loop(ctx):
    ex = iso7096_excitation("EM1", duration_s=6.0, fs_hz=RATE_HZ, seed=1)
    sim = SimulationSettings(controller_rate_hz=RATE_HZ)
    return lambda ctl, level=LEVEL: simulate(ctx.plant(), ctl, ex.time_s, level * ex.acc_mps2, sim)


@pytest.fixture(scope="module")
def twin_run(mpc, loop):
    """The Python twin in the 2.5x loop, with the filtered state and last force of every step."""
    twin = McuMpc(mpc)
    states = []
    solve = twin._solve

    def recording(x0, u_prev_kn):
        states.append((np.array(x0), float(u_prev_kn)))
        return solve(x0, u_prev_kn)

    twin._solve = recording
    result = loop(twin)
    return twin, result, states


@pytest.fixture(scope="module")
def constrained_states(qp, twin_run):
    """(x0, u_prev kN) of the loop's steps whose QP has a row active besides e' >= 0, every 12th."""
    out = []
    for x0, up in twin_run[2]:
        ok, _, active = qp.solve(x0, up)
        if ok and active.size > 1:
            out.append((x0, up))
    return out[::12]


def _reference(qp, x0, up):
    """The same QP solved by qpOASES (CasADi), an independent active-set solver: z, first move in N."""
    solver = ca.conic("ref", "qpoases", {"h": ca.Sparsity.dense(qp.nz, qp.nz), "a": ca.Sparsity.dense(qp.m, qp.nz)},
                      {"printLevel": "none", "error_on_fail": True})
    sol = solver(h=qp.h, g=qp.qx @ x0 + qp.q0, a=qp.a, lba=-np.inf, uba=qp.b0 + qp.bx @ x0 + qp.bu * up)
    z = np.array(sol["x"]).ravel()
    return z, 1e3 * float(qp.kx[0] @ x0 + z[0])


def _first_move_library(mpc, precision, folder):
    lib = ctypes.CDLL(str(compile_shared(mcu_c_sources(mpc, precision), folder, name="mcu_test",
                                         flags=("-DSEAT_CTRL_TEST",))))
    f = lib.seat_ctrl_first_move
    f.restype = ctypes.c_int
    f.argtypes = [ctypes.POINTER(ctypes.c_double), ctypes.c_double, ctypes.POINTER(ctypes.c_double)]

    def first_move(x0, up_kn):
        out = ctypes.c_double()
        kind = f((ctypes.c_double * len(x0))(*x0), 1e3 * up_kn, ctypes.byref(out))
        return kind, out.value
    return first_move


@pytest.fixture(scope="module")
def first_moves(mpc, tmp_path_factory):
    _cc()
    return {p: _first_move_library(mpc, p, tmp_path_factory.mktemp(f"fm-{p}")) for p in ("double", "single")}


def test_prestabilised_law_is_the_lqr(mpc, qp):
    """u = -K x + c with K the design's LQR gain: the closed-loop plan Kx equals the condensed QP's own
    unconstrained plan -Huu^-1 Fx (dynamic programming, P the DARE solution), so the linear term on
    the correction vanishes (C = 0 is the unconstrained optimum)."""
    N = qp.n_steps
    plan = -np.linalg.solve(mpc.qp.h[:N, :N], mpc.qp.fx[:N])
    assert np.abs(qp.kx - plan).max() <= 1e-8 * np.abs(plan).max()
    assert np.abs(1e3 * qp.kx[0] + np.ravel(mpc.design.gain)).max() <= 1e-9 * np.abs(mpc.design.gain).max()
    assert np.abs(qp.qx).max() <= 1e-9 * np.abs(qp.h).max() * np.abs(plan).max()
    assert qp.blocks == blocks_for(N) == (1, 1, 2, 4, 8, 16, 31) and sum(qp.blocks) == N == 63
    assert np.linalg.cond(qp.h) < 1e3  # measured 31: the correction is well scaled
    ss = stroke_steps_for(N)
    assert ss[0] == 1 and ss[-1] == N and np.all(np.diff(ss) >= 1) and np.all(np.diff(ss) <= 4)


def test_twin_equals_independent_qp(qp, constrained_states):
    """The numpy active-set solve (the C's algorithm) = qpOASES on the same QP, on constrained states."""
    assert len(constrained_states) >= 10
    for x0, up in constrained_states:
        ok, z, active = qp.solve(x0, up)
        z_ref, u_ref = _reference(qp, x0, up)
        assert ok
        assert np.abs(z - z_ref).max() <= 1e-7
        assert abs(1e3 * float(qp.kx[0] @ x0 + z[0]) - u_ref) <= 1e-4


@settings(max_examples=25, deadline=None)
@given(pick=st.floats(0.0, 1.0), scale=st.floats(0.3, 2.0))
def test_twin_is_a_kkt_point(qp, twin_run, pick, scale):
    """Property: on any recorded state, scaled (a larger or smaller excitation), the solve returns a point
    that meets every row and is the independent solver's (the QP is strictly convex: one solution)."""
    states = twin_run[2]
    x0, up = states[min(int(pick * len(states)), len(states) - 1)]
    x0 = scale * x0
    ok, z, active = qp.solve(x0, up)
    assert ok
    slack = qp.b0 + qp.bx @ x0 + qp.bu * up - qp.a @ z
    assert slack.min() >= -1e-8
    z_ref, _ = _reference(qp, x0, up)
    assert np.abs(z - z_ref).max() <= 1e-7


@needs_cc
def test_c_first_move_equals_python_qp(qp, constrained_states, first_moves):
    """The compiled first move from a given state = the Python QP solution: double to 1e-6 N (measured
    5e-11 N); single within 0.1 N, 1e-4 of the 1 kN limit (float's 6e-8 times the working sets'
    condition number, up to 3e5 here, times ~1 kN: measured 0.018 N at most over 169 states)."""
    for x0, up in constrained_states:
        ok, z, _ = qp.solve(x0, up)
        u_py = 1e3 * float(qp.kx[0] @ x0 + z[0])
        kind_d, u_d = first_moves["double"](x0, up)
        kind_s, u_s = first_moves["single"](x0, up)
        assert kind_d == 1 and kind_s == 1
        assert abs(u_d - u_py) <= 1e-6
        assert abs(u_s - u_py) <= 0.1


@needs_cc
def test_c_unconstrained_first_move_is_the_lqr(mpc, qp, twin_run, first_moves):
    """With no row active the first move is the LQR's, -K x0: double to 1e-9 of the force limit,
    single to 1e-5 of it (float rounding of K x0, |K||x0| up to a few kN)."""
    gain = np.ravel(mpc.design.gain)
    n_free = 0
    for x0, up in twin_run[2][::25]:
        ok, _, active = qp.solve(x0, up)
        if active.size != 1:
            continue
        n_free += 1
        lqr = -float(gain @ x0)
        kind_d, u_d = first_moves["double"](x0, up)
        kind_s, u_s = first_moves["single"](x0, up)
        assert kind_d == 0 and kind_s == 0
        assert abs(u_d - lqr) <= 1e-9 * 1e3
        assert abs(u_s - lqr) <= 1e-5 * 1e3
    assert n_free >= 20


@needs_cc
def test_c_closed_loops(mpc, twin_run, loop, tmp_path_factory):
    """The compiled export in the closed loop: double = the Python twin to 1e-6 N (measured 2e-10 N) with
    the stroke rows binding; single within 1 % of the force r.m.s.; at 0.5x EM1 (no row active) the double
    C is the full MPC, i.e. the LQR on the Kalman filter, to 1e-6 N (at 1x EM1 the seat-weighted design's
    stroke rows bind on 10 steps: issue 23's seat_weight = 100)."""
    _cc()
    twin, r_twin, _ = twin_run
    f_twin = r_twin.channel("force")
    runs = {}
    for precision in ("double", "single"):
        lib = compile_mpc(mcu_c_sources(mpc, precision), tmp_path_factory.mktemp(f"loop-{precision}"))
        ctl = CompiledMpc(lib, mpc.measurement_names, mpc.sample_time_s, f"mcu-{precision}")
        runs[precision] = (ctl, loop(ctl))
    ctl_d, r_d = runs["double"]
    ctl_s, r_s = runs["single"]
    assert np.abs(r_d.channel("force") - f_twin).max() <= 1e-6
    assert ctl_d.fallback_count == 0 and twin.fallback_count == 0 and ctl_s.fallback_count == 0
    assert ctl_d.qp_count >= 300 and ctl_d.qp_count == twin.constrained_count
    rms = np.sqrt(np.mean(f_twin ** 2))
    assert np.sqrt(np.mean((r_s.channel("force") - f_twin) ** 2)) <= 0.01 * rms
    assert np.abs(r_d.channel("stroke")).max() <= 0.95 * 0.05 + 1e-4  # the QP's margin holds
    r_full = loop(mpc, 0.5)
    r_one = loop(ctl_d, 0.5)
    assert ctl_d.qp_count == 0
    assert np.abs(r_one.channel("force") - r_full.channel("force")).max() <= 1e-6


@needs_cc
def test_nan_guard_and_offsets(mpc, tmp_path):
    """The board-safety layer (c_common.guard_c) wraps the MCU step: a NaN sample gives a finite
    command and counts; offsets are subtracted before the filter."""
    _cc()
    ctl = CompiledMpc(compile_mpc(mcu_c_sources(mpc, "single"), tmp_path), name="mcu")
    ctl.reset()
    y = np.array([0.3, 0.2, 0.004])[:len(ctl.measurement_names)]
    for _ in range(20):
        ctl.step(y)
    u = ctl.step(np.full(len(y), np.nan))
    assert np.isfinite(u) and ctl.fault_count == 1
    assert np.isfinite(ctl.step(y)) and ctl.fault_count == 1
    ctl.reset()
    ctl.set_offsets(y)
    assert abs(ctl.step(y)) <= 1e-9  # y - offsets = 0 from rest: no force


@needs_cc
def test_size_fits_the_board(tmp_path, capsys):
    """What the CLI writes for --target mcu (single precision), compiled with cc -std=c99 -Os: code <= 512 KB,
    static data <= 128 KB (measured 47 332 B and 592 B; --target pc: 520 955 B and 249 124 B in single,
    916 294 B and 488 436 B in double); no allocation; no warnings with -Wall -Wextra -pedantic."""
    _cc()
    out = tmp_path / "mcu"
    figures = tmp_path / "figures.json"
    assert main(["control", "export", "mpc-osqp", "--option", "horizon=63", "--option", "endstop_guard=false",
                 "--format", "c", "--precision", "single", "--target", "mcu",
                 "--out", str(out), "--json", str(figures)]) == 0
    sources = {p.name: p.read_text(encoding="utf-8") for p in out.iterdir()}
    doc = json.loads(figures.read_text(encoding="utf-8"))
    # the CLI's own figures (cexport's export_figures, with the MCU's operation count)
    assert doc["target"] == "mcu" and doc["measured"] and doc["code_bytes"] <= 512_000 and doc["ram_bytes"] <= 128_000
    assert doc["ops"]["unconstrained"] < doc["ops_per_step"] == doc["ops"]["unconstrained"] + 60 * doc["ops"]["per_iteration"]
    assert set(sources) == {"seat_controller.h", "seat_controller.c"}
    sizes = object_sizes(sources)
    assert sizes["text"] <= 512_000 and sizes["ram"] <= 128_000
    run = subprocess.run([CC, "-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic", "-c", str(out / "seat_controller.c"),
                          "-o", str(tmp_path / "w.o")], capture_output=True, text=True)
    assert run.returncode == 0 and run.stderr == "", run.stderr
    undefined = subprocess.run(["nm", "-u", str(tmp_path / "w.o")], capture_output=True, text=True).stdout.split()
    assert not {"malloc", "calloc", "realloc", "free"} & set(undefined)


def _tree(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


@pytest.mark.parametrize("argv, fragment", [
    (["mpc-osqp", "--format", "c", "--target", "avr"], "--target must be one of pc, mcu, got 'avr'"),
    (["lqg", "--format", "json", "--target", "mcu"], "--target applies to --format c only"),
])
def test_cli_refuses_bad_target(tmp_path, capsys, argv, fragment):
    before = _tree(tmp_path)
    rc = main(["control", "export", *argv, "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and err.startswith("error: ") and fragment in err, err
    assert _tree(tmp_path) == before


def test_mcu_target_of_a_linear_law_is_the_same_c():
    """--target mcu for a linear law is a no-op: its C (15 KB, 344 B) fits a board already."""
    from controllers.lqg import design_lqg

    lqg = design_lqg(DesignContext(), endstop_guard=False)
    assert c_sources(lqg, "single", target="mcu") == c_sources(lqg, "single", target="pc")


def test_render_checks_its_fields():
    names = fields("mpc_mcu.c.in")
    assert {"NX", "AB", "ARRAYS", "GUARD"} & names == {"NX", "ARRAYS", "GUARD"}
    with pytest.raises(KeyError, match="fields without a value"):
        render("mpc_mcu.c.in", **{n: "" for n in names - {"NX"}})
    with pytest.raises(KeyError, match="values for no field"):
        render("mpc_mcu.c.in", EXTRA="", **{n: "" for n in names})


@needs_cc
def test_slew_rows(ctx, loop, tmp_path):
    """With a slew limit (20 kN/s: 80 N per step at 250 Hz) the QP gains the slew rows (u_-1 in their
    bounds): the double C equals the Python twin to 1e-6 N in the 2.5x loop (measured 4e-10 N) and
    never moves the force by more than the limit per step."""
    _cc()
    slewed = design_mpc_osqp(ctx, slew_limit_n_per_s=20000.0, horizon=63, endstop_guard=False)
    twin = McuMpc(slewed)
    assert twin.mcu.m == 2 * 63 + 1 + 2 * 22 + 2 * 63
    r_twin = loop(twin)
    ctl = CompiledMpc(compile_mpc(mcu_c_sources(slewed, "double"), tmp_path), name="mcu-slew")
    r_c = loop(ctl)
    f = r_c.channel("force")
    assert np.abs(f - r_twin.channel("force")).max() <= 1e-6
    assert ctl.fallback_count == 0 and ctl.qp_count >= 300
    assert np.abs(np.diff(f)).max() <= 20000.0 / RATE_HZ * (1 + 1e-9)


@needs_cc
def test_default_mcu_export_carries_the_end_stop_guard(tmp_path):
    """The default mpc-osqp (250 Hz, 21 steps over 0.084 s on the floor-stops-plan forecast since issue 23's sixth
    pass, 13 over 0.05 s on the model's before; the end-stop guard on) exported for the mcu target: the C's
    guard (controllers.export.c_common.endstop_c, as in the pc export) after the blocked law equals the
    Python twin (McuMpc, the same law in double) with a copy of the same guard to 1e-6 N on a constructed
    approach to the stop, with the guard active on most samples, and it still fits the board."""
    import copy

    _cc()
    mpc = design_mpc_osqp(DesignContext(controller_rate_hz=250.0))
    assert mpc.horizon == 13 and mpc.options.stroke_forecast == "floor-stops-plan" and mpc.guard is not None
    sources = mcu_c_sources(mpc, "double")
    assert "seat_endstop(" in sources["seat_controller.c"]
    c_mcu = CompiledMpc(compile_mpc(sources, tmp_path), mpc.measurement_names, mpc.sample_time_s, "mcu-guard")
    twin = McuMpc(mpc, blocks_for(mpc.horizon))
    twin.set_guard(copy.deepcopy(mpc.guard))
    t = np.arange(250) / 250.0
    y = np.random.default_rng(4).normal(0.0, 2.0, (t.size, 3))
    y[:, mpc.guard.stroke_index] = np.clip(-0.5 * (t - 0.02), -0.048, 0.0)
    twin.reset()
    c_mcu.reset()
    ref = np.array([twin.step(row.copy()) for row in y])
    got = np.array([c_mcu.step(list(row)) for row in y])
    assert twin.guard.active_steps >= 20
    assert np.max(np.abs(got - ref)) <= 1e-6
    sizes = object_sizes(mcu_c_sources(mpc, "single"))
    assert sizes["text"] <= 512 * 1024 and sizes["ram"] <= 128 * 1024
