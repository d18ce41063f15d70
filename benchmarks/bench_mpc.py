"""Real-time benchmark of the MPC controllers: solve time per closed-loop step.

Usage::

    python3 benchmarks/bench_mpc.py [--json PATH] [--steps 1200] [--peer-steps 40] [--optimal-steps 5]
        [--rate 100] [--horizon 25] [--skip-peers] [--truth [--truth-duration 60]]

The design model: the default context (fitted occupant, default seat, +-1 kN,
the realism design model: 39 states), 100 Hz, N = 25 (0.25 s; ``--horizon``, passed to every MPC:
the families' own default is 0.05 s since issue 23, 5 steps at 100 Hz, 25 at their 500 Hz).
Each of ``casadi-qp`` (the unconstrained shortcut and the guessed active set of
:mod:`controllers.mpc_active_set`, then DAQP through CasADi ``conic``), ``osqp`` (the same, then OSQP) and
``casadi-nlp`` (IPOPT with the end-stop prediction) runs ``--steps``
closed-loop steps of the simulator on EM1 at twice its level, and the wall
time of each solve is recorded (``solve_times_s``).  ``casadi-qp`` and ``osqp-python-step`` take the Python
step on every sample (``fast_path = False``); ``casadi-qp-compiled`` and ``osqp`` the compiled one
(:mod:`controllers.mpc_kernel`), where an unconstrained sample's time is the whole compiled call (filter,
shortcut, clips, guard, prediction) and a constrained one's the Python solve as before.  ``--truth`` adds
run_truth's CPU time per sample with ``mpc-osqp`` at its defaults on the realistic truth (:func:`bench_truth`).
``semi-mpc`` runs the same number of steps on the seat
with the default controllable damper (:func:`bench_semi_mpc`).  The same problem (same
prediction model, cost with cross term and DARE terminal cost, force bounds,
softened stroke limit) is then posed to python-control's ``control.optimal``
and to do-mpc and solved from states the CasADi QP met in its run, spread
over the run (do-mpc: ``--peer-steps``, ~150 ms each; control.optimal, whose
SLSQP shooting takes ~5 s per solve here: ``--optimal-steps``; 1000 steps of
them would take hours on a shared 2-core machine).  Their first moves are
compared with the QP's.  control.optimal has no soft constraints, so its
stroke limit is hard; do-mpc softens each stage with its own linear-price
slack (same price) where the QP has one slack for the worst stage.

``lqg-c`` is the default LQG at the same rate, exported to C
(:func:`controllers.export.c_sources`, double precision), compiled with the
system compiler and run on the same closed loop: ``lqg-c-ctypes`` is each
step's wall time called from the simulator through ``ctypes`` (Python's call
overhead included), ``lqg-c`` the C step alone, timed inside C
(``clock_gettime`` around each ``seat_ctrl_step`` call, replaying the
measurements of the ctypes run from a reset, so the same states): the figure
for the issue's 0.002 ms target, since the ctypes call costs more than the step.

``casadi-qp-c`` is the default ``mpc-casadi`` exported to C
(:func:`controllers.export.c_mpc.mpc_c_sources`, double precision: the
unconstrained shortcut, then reduced KKT solves on a guessed active set, then
CasADi's generated C of the DAQP solve),
compiled with the system compiler in a timing build and driven through
``ctypes`` on the same closed loop.  ``casadi-qp-c`` is each whole
``seat_ctrl_step`` (filter, shortcut or QP, update) timed inside C
(``clock_gettime`` around the step, wall and thread CPU), because a ctypes
call from the simulator costs more than the step; ``casadi-qp-c-ctypes`` is
the same steps' wall time seen from Python, ctypes included.
``--c-daqp-only`` adds ``casadi-qp-c-daqp-only``: the same export built with
``-DSEAT_CTRL_GUESS=0`` (DAQP on every constrained step), timed in the same
minute, for a before/after comparison of the guess on a loaded machine.

Prints the figures and the ratios against do-mpc, and writes
``{"horizon", "states", "steps", "solvers": [{"name", "median_ms", "p99_ms", "steps"}]}``.
Timings depend on the machine's load; the run records ``os.getloadavg()``
and, beside the wall times, each solve's thread CPU time (``cpu_*_ms``): a
wall-time tail far above the CPU-time tail is time spent preempted.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import warnings

import numpy as np


def _percentiles(times_s):
    t = np.asarray(times_s) * 1e3
    return float(np.median(t)), float(np.percentile(t, 99))


def _record_states(controller):
    """Wrap ``_solve`` so the states it sees are kept (for the peers)."""
    seen = []
    solve = controller._solve

    def recording(x0, up):
        seen.append((np.array(x0), float(up)))
        return solve(x0, up)

    controller._solve = recording
    return seen


def _peer_problem(design, qp, margin):
    """Cost matrices of the QP in the units the QP uses (force in kN, cost / cost_scale).

    ``margin`` is the MPC's stroke margin: the peers get the same bound."""
    d = design.sampled
    s = qp.cost_scale
    return dict(ad=d.ad, bd=d.bd * 1000.0, q=d.cost_q / s, n=d.cost_n * 1000.0 / s,
                r=d.cost_r * 1e6 / s, p=design.riccati / s, crow=design.model.row("stroke")[0],
                s_max=margin * design.model.stroke_limit_m, u_max=qp.u_max)


def bench_control_optimal(prob, states, horizon):
    """python-control's optimal-control problem on the same discrete model; returns (times, first moves)."""
    import control
    import control.optimal as opt
    from scipy.optimize import LinearConstraint

    n = prob["ad"].shape[0]
    sys = control.ss(prob["ad"], prob["bd"], np.eye(n), np.zeros((n, 1)), 0.01)
    q, nn, r, p = prob["q"], prob["n"][:, 0], float(prob["r"][0, 0]), prob["p"]

    def cost(x, u):
        return float(x @ q @ x + 2.0 * (x @ nn) * u[0] + r * u[0] * u[0])

    def terminal(x, u):
        return float(x @ p @ x)

    c = prob["crow"][None, :]
    cons = [opt.input_range_constraint(sys, [-prob["u_max"]], [prob["u_max"]]),
            (LinearConstraint, np.hstack([c, np.zeros((1, 1))]), -prob["s_max"], prob["s_max"])]
    timepts = np.arange(horizon + 1) * 0.01
    ocp = opt.OptimalControlProblem(sys, timepts, cost, cons, terminal_cost=terminal)
    times, moves = [], []
    for x0, _ in states:
        t0 = time.perf_counter()
        res = ocp.compute_trajectory(x0, print_summary=False)
        times.append(time.perf_counter() - t0)
        moves.append(float(res.inputs[0, 0]) * 1000.0 if res.success else np.nan)
    return times, moves


def bench_do_mpc(prob, states, horizon, stroke_penalty):
    """do-mpc (discrete model, IPOPT) on the same problem; returns (times, first moves)."""
    import casadi as ca
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import do_mpc

    n = prob["ad"].shape[0]
    model = do_mpc.model.Model("discrete", "SX")
    x = model.set_variable("_x", "x", shape=(n, 1))
    u = model.set_variable("_u", "u", shape=(1, 1))
    model.set_rhs("x", ca.mtimes(ca.DM(prob["ad"]), x) + ca.DM(prob["bd"]) * u)
    model.setup()
    mpc = do_mpc.controller.MPC(model)
    mpc.settings.n_horizon = horizon
    mpc.settings.t_step = 0.01
    mpc.settings.store_full_solution = False
    mpc.settings.nlpsol_opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"}
    q, nn, r, p = ca.DM(prob["q"]), ca.DM(prob["n"]), float(prob["r"][0, 0]), ca.DM(prob["p"])
    lterm = ca.mtimes([x.T, q, x]) + 2.0 * ca.mtimes([x.T, nn]) * u + r * u * u
    mterm = ca.mtimes([x.T, p, x])
    mpc.set_objective(mterm=mterm, lterm=lterm)
    mpc.set_rterm(u=0.0)
    mpc.bounds["lower", "_u", "u"] = -prob["u_max"]
    mpc.bounds["upper", "_u", "u"] = prob["u_max"]
    stroke = ca.mtimes(ca.DM(prob["crow"][None, :]), x) / prob["s_max"]
    mpc.set_nl_cons("stroke_hi", stroke, ub=1.0, soft_constraint=True, penalty_term_cons=stroke_penalty)
    mpc.set_nl_cons("stroke_lo", -stroke, ub=1.0, soft_constraint=True, penalty_term_cons=stroke_penalty)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        mpc.setup()
    times, moves = [], []
    for i, (x0, _) in enumerate(states):
        mpc.x0 = x0.reshape(-1, 1)
        if i == 0:
            mpc.set_initial_guess()
        t0 = time.perf_counter()
        u0 = mpc.make_step(x0.reshape(-1, 1))
        times.append(time.perf_counter() - t0)
        moves.append(float(np.asarray(u0).ravel()[0]) * 1000.0)
    return times, moves


#: Times each seat_ctrl_step call inside C (compiled beside the export; POSIX clock_gettime).
_TIMING_C = """#define _POSIX_C_SOURCE 199309L
#include <time.h>
#include "seat_controller.h"

/* Reset, then call seat_ctrl_step on the n measurement vectors ys (n x SEAT_CTRL_NY, row-major);
   out_s[k] is the wall time of call k, s; returns the sum of the commands (so nothing is optimised away). */
double seat_ctrl_time_steps(const double *ys, int n, double *out_s)
{
    struct timespec t0, t1;
    double sum = 0.0;
    int k;
    seat_ctrl_reset();
    for (k = 0; k < n; ++k) {
        clock_gettime(CLOCK_MONOTONIC, &t0);
        sum += seat_ctrl_step(ys + (long)k * SEAT_CTRL_NY);
        clock_gettime(CLOCK_MONOTONIC, &t1);
        out_s[k] = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
    }
    return sum;
}
"""


def bench_lqg_c(ctx, plant, time_s, w, settings) -> list[dict]:
    """The exported LQG through ctypes in the closed loop, and its C step timed inside C; two result rows."""
    import ctypes
    import tempfile

    from workbench.simulation import simulate
    from controllers.export import c_sources
    from workbench import plugins
    from controllers.export.c_common import CompiledController, compile_shared, find_compiler

    if find_compiler() is None:
        print("lqg-c            skipped: no C compiler on this machine", flush=True)
        return []
    lqg = plugins.controller_factory("lqg")(ctx)
    sources = dict(c_sources(lqg, "double"), **{"seat_ctrl_timing.c": _TIMING_C})
    with tempfile.TemporaryDirectory(prefix="bench-lqg-c-") as folder:
        compiled = CompiledController(compile_shared(sources, folder), "lqg-c")
        seen, times = [], []
        step = compiled.step

        def timed(y):
            t0 = time.perf_counter()
            u = step(y)
            times.append(time.perf_counter() - t0)
            seen.append(np.array(y, dtype=float))
            return u

        compiled.step = timed
        res = simulate(plant, compiled, time_s, w, settings)
        ref = simulate(plant, lqg, time_s, w, settings)
        force_diff = float(np.max(np.abs(res.channels["force"] - ref.channels["force"])))
        ys = np.ascontiguousarray(np.array(seen))
        inside = np.zeros(len(ys))
        fn = compiled._lib.seat_ctrl_time_steps
        fn.restype = ctypes.c_double
        fn.argtypes = [ctypes.POINTER(ctypes.c_double), ctypes.c_int, ctypes.POINTER(ctypes.c_double)]
        fn(ys.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), len(ys),
           inside.ctypes.data_as(ctypes.POINTER(ctypes.c_double)))
    states = lqg.n_states
    rows = []
    for name, t, how in (("lqg-c-ctypes", times, "wall time of each step called from Python through ctypes"),
                         ("lqg-c", inside, "each seat_ctrl_step timed inside C (clock_gettime around the call)")):
        med, p99 = _percentiles(t)
        rows.append({"name": name, "median_ms": med, "p99_ms": p99, "steps": len(t), "controller_states": states,
                     "timing": how, "max_force_difference_n": force_diff})
        print(f"{name:16s} median {med:8.4f} ms   p99 {p99:8.4f} ms   ({len(t)} steps, {states} states; {how}; "
              f"force differs from the Python LQG's by {force_diff:.2g} N at most)", flush=True)
    return rows



def bench_casadi_qp_c(ctl, plant, time_s, w, settings, solver: str = "daqp", guess: bool = True) -> list[dict]:
    """The exported MPC (``ctl``'s design, ``solver`` in C) in the closed loop; two rows (inside C, via ctypes).

    ``guess=False`` builds it without the guessed active set (``-DSEAT_CTRL_GUESS=0``)."""
    import tempfile

    from workbench.simulation import simulate
    from controllers.export.c_common import find_compiler
    from controllers.export.c_mpc import CompiledMpc, compile_mpc, mpc_c_sources

    if find_compiler() is None:
        print("casadi-qp-c      skipped: no C compiler on this machine", flush=True)
        return []
    with tempfile.TemporaryDirectory(prefix="bench-mpc-c-") as folder:
        lib = compile_mpc(mpc_c_sources(ctl, "double", solver=solver), folder, timing=True, guess=guess)
        compiled = CompiledMpc(lib, ctl.measurement_names, ctl.sample_time_s, "casadi-qp-c")
        times = []
        step = compiled.step

        def timed(y):
            t0 = time.perf_counter()
            u = step(y)
            times.append(time.perf_counter() - t0)
            return u

        compiled.step = timed
        simulate(plant, compiled, time_s, w, settings)
        ns = np.array(compiled.step_ns, dtype=float)
        fallbacks = compiled.fallback_count
    qp_steps = ns[:, 2] > 0          # constrained: answered by a guessed active set (1) or by the QP solver (2)
    solver_steps = ns[:, 2] == 2
    rows = []
    tag = ("" if solver == "daqp" else f"-{solver}") + ("" if guess else "-daqp-only")
    for name, wall, cpu, how in (
            (f"casadi-qp-c{tag}", ns[:, 0] * 1e-9, ns[:, 1] * 1e-9, "each seat_ctrl_step timed inside C (clock_gettime)"),
            (f"casadi-qp-c{tag}-ctypes", np.array(times), None, "wall time of each step called from Python via ctypes")):
        med, p99 = _percentiles(wall)
        row = {"name": name, "median_ms": med, "p99_ms": p99, "steps": len(wall), "fallbacks": fallbacks,
               "timing": how, "qp_steps": int(qp_steps.sum()), "solver_steps": int(solver_steps.sum()),
               "qp_solver": solver}
        text = f"{name:16s} median {med:8.4f} ms   p99 {p99:8.4f} ms   ({len(wall)} steps, {fallbacks} fallbacks"
        if cpu is not None:
            cmed, cp99 = _percentiles(cpu)
            qmed, qp99 = _percentiles(wall[qp_steps])
            row.update(cpu_median_ms=cmed, cpu_p99_ms=cp99, qp_step_median_ms=qmed, qp_step_p99_ms=qp99)
            text += (f"; thread CPU {cmed:.4f} / {cp99:.4f} ms; {int(qp_steps.sum())} constrained steps, "
                     f"{qmed:.4f} / {qp99:.4f} ms there, {solver} ran on {int(solver_steps.sum())}")
        rows.append(row)
        print(text + f"; {how})", flush=True)
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", metavar="PATH", help="write the figures as JSON")
    parser.add_argument("--steps", type=int, default=1200, help="closed-loop steps per MPC (>= 1000)")
    parser.add_argument("--peer-steps", type=int, default=40, help="states solved by do-mpc")
    parser.add_argument("--optimal-steps", type=int, default=5,
                        help="states solved by control.optimal (about 5 s each on this machine)")
    parser.add_argument("--level", type=float, default=2.0, help="EM1 level of the closed-loop runs")
    parser.add_argument("--rate", type=float, default=100.0, help="controller rate, Hz")
    parser.add_argument("--horizon", type=int, default=25,
                        help="horizon N of the active MPCs, steps (0: each family's default, 0.084 s x rate)")
    parser.add_argument("--skip-peers", action="store_true", help="time the workbench's MPCs only")
    parser.add_argument("--c-solvers", default="daqp",
                        help="QP solvers of the exported MPC, comma-separated (daqp, qrqp); the first is casadi-qp-c")
    parser.add_argument("--c-daqp-only", action="store_true",
                        help="also time the exported MPC without its guessed active set (casadi-qp-c-daqp-only)")
    parser.add_argument("--truth", action="store_true",
                        help="also time run_truth per sample on the realistic truth with mpc-osqp at its defaults")
    parser.add_argument("--truth-duration", type=float, default=60.0, help="seconds of EM1 of the --truth case")
    args = parser.parse_args(argv)

    from workbench.iso.excitation import iso7096_excitation
    from workbench.provenance import provenance
    from workbench.seat.design_context import DesignContext
    from workbench.simulation import SimulationSettings, simulate
    from controllers.mpc_casadi import design_mpc_casadi, design_mpc_casadi_nlp
    from controllers.mpc_osqp import design_mpc_osqp

    ctx = DesignContext(controller_rate_hz=args.rate)
    rate = ctx.controller_rate_hz
    duration = args.steps / rate
    ex = iso7096_excitation("EM1", duration_s=duration, fs_hz=rate, seed=7)
    w = args.level * ex.acc_mps2
    plant = ctx.plant()
    settings = SimulationSettings(controller_rate_hz=rate)

    results = []
    seen = None
    qp_ref = None
    horizon = {} if args.horizon == 0 else {"horizon": args.horizon}
    # The Python step (fast_path = False: every sample through MpcController.step, the solve timed) and the
    # compiled one (controllers.mpc_kernel: the unconstrained steps timed as the whole compiled call) of each
    # QP family; casadi-qp records the states it solves (for the peers), which keeps it on the Python step.
    for name, factory, fast in (("casadi-qp", design_mpc_casadi, False), ("casadi-qp-compiled", design_mpc_casadi, True),
                                ("osqp", design_mpc_osqp, True), ("osqp-python-step", design_mpc_osqp, False),
                                ("casadi-nlp", design_mpc_casadi_nlp, None)):
        ctl = factory(ctx, **horizon)
        if fast is not None:
            ctl.fast_path = fast
        if name == "casadi-qp":
            seen = _record_states(ctl)
            qp_ref = ctl
        simulate(plant, ctl, ex.time_s, w, settings)
        med, p99 = _percentiles(ctl.solve_times_s)
        cmed, cp99 = _percentiles(ctl.solve_cpu_times_s)
        results.append({"name": name, "median_ms": med, "p99_ms": p99, "steps": len(ctl.solve_times_s),
                        "fallbacks": ctl.fallback_count, "cpu_median_ms": cmed, "cpu_p99_ms": cp99})
        solver_steps = getattr(ctl, "qp_count", getattr(ctl, "osqp_count", None))
        split = "" if solver_steps is None else \
            f"; {ctl.active_set_count} answered by the guessed active set, {solver_steps} by the solver"
        results[-1].update({} if solver_steps is None else
                           {"active_set_steps": ctl.active_set_count, "solver_steps": solver_steps})
        print(f"{name:16s} median {med:8.3f} ms   p99 {p99:8.3f} ms   (thread CPU: {cmed:.3f} / {cp99:.3f} ms; "
              f"{len(ctl.solve_times_s)} steps, {ctl.fallback_count} fallbacks{split})", flush=True)

    if args.truth:
        results += bench_truth(args.truth_duration)
    results += bench_lqg_c(ctx, plant, ex.time_s, w, settings)
    for solver in args.c_solvers.split(","):
        results += bench_casadi_qp_c(design_mpc_casadi(ctx, **horizon), plant, ex.time_s, w, settings, solver.strip())
    if args.c_daqp_only:
        results += bench_casadi_qp_c(design_mpc_casadi(ctx, **horizon), plant, ex.time_s, w, settings, "daqp",
                                     guess=False)
    results.append(bench_semi_mpc(rate, args.steps, args.level))
    if not args.skip_peers:
        _bench_peers(args, qp_ref, seen, results)
    doc = {"horizon": qp_ref.horizon, "states": int(qp_ref.design.sampled.ad.shape[0]), "steps": args.steps,
           "rate_hz": rate, "solvers": results, "level": args.level, "load_average": list(os.getloadavg()),
           "provenance": provenance()}
    if args.json:
        from workbench.fileio import OutputSet
        with OutputSet() as out:
            out.write_text(args.json, json.dumps(doc, indent=2) + "\n")
    return 0


def bench_truth(duration_s: float = 60.0, repeats: int = 3) -> list[dict]:
    """run_truth's CPU time per sample with ``mpc-osqp`` at its defaults (500 Hz, N = 25, the guard) on the
    realistic truth of ``benchmarks/bench_simulation.py`` (EM1, seed 1, noisy sensors), in this process:
    the compiled blocks (:meth:`controllers.mpc_active_set.ActiveSetMpc.truth_block`), the compiled step
    called per sample from the driven loop (``truth_block`` hidden), and the Python step
    (``fast_path = False``).  Best of ``repeats`` CPU times; the largest force difference to the Python
    step.  Returns the rows of the ``solvers`` list."""
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from bench_simulation import TRUTH_FORCE_LIMIT_N, TRUTH_RATE_HZ, TRUTH_REALISTIC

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
    ctl = controller_factory("mpc-osqp")(DesignContext(human="default", input_name="EM1",
                                                       force_limit_n=TRUTH_FORCE_LIMIT_N, controller_rate_hz=fs))
    w = iso7096_excitation("EM1", duration_s, fs, seed=1).acc_mps2
    offsets = Sensors(acc_noise_mps2=0.02, acc_bias_mps2=0.02, stroke_noise_m=1e-4).offsets(
        w.size, np.random.default_rng([1, 2631]))
    effs = [parse_effect(e) for e in TRUTH_REALISTIC]
    model = truth_model(rig, effs, float(np.sqrt(np.mean(w ** 2))))
    nl = [e for e in effs if e.is_nonlinear]

    def run():
        return run_truth(model, rig, nl, ctl, w, fs, 4, offsets, TRUTH_FORCE_LIMIT_N)

    run()  # compile (or load) the loops
    rows, forces = [], {}
    for label in ("truth-mpc-osqp-blocks", "truth-mpc-osqp-compiled-step", "truth-mpc-osqp-python-step"):
        ctl.fast_path = label != "truth-mpc-osqp-python-step"
        if label == "truth-mpc-osqp-compiled-step":
            ctl.truth_block = None  # run_truth then steps it per sample
        best = np.inf
        for _ in range(repeats):
            c0 = time.process_time()
            forces[label] = run().force
            best = min(best, time.process_time() - c0)
        vars(ctl).pop("truth_block", None)
        per = best / w.size * 1e6
        rows.append({"name": label, "cpu_per_sample_us": per, "real_time_ratio": duration_s / best,
                     "samples": int(w.size), "active_set_steps": ctl.active_set_count, "solver_steps": ctl.osqp_count})
    ref = forces["truth-mpc-osqp-python-step"]
    for row in rows:
        row["max_force_difference_n"] = float(np.max(np.abs(forces[row["name"]] - ref)))
        print(f"{row['name']:30s} {row['cpu_per_sample_us']:7.2f} us CPU per sample ({row['real_time_ratio']:5.0f}x "
              f"real time; {w.size} samples, {row['active_set_steps']} guessed active sets, {row['solver_steps']} "
              f"OSQP; force differs from the Python step's by {row['max_force_difference_n']:.2g} N at most)",
              flush=True)
    return rows


def bench_semi_mpc(rate_hz: float, steps: int, level: float) -> dict:
    """``semi-mpc`` on the default seat with the default controllable damper: wall time of each step's QPs.

    The simulator's semi-active element runs the damper (its lag and force); the floor is the same EM1
    record at ``level`` as the active MPCs'.  Returns the row of the ``solvers`` list."""
    from workbench.iso.excitation import iso7096_excitation
    from workbench.seat.design_context import DesignContext
    from workbench.seat.semi_active import SemiActiveDamper
    from workbench.simulation import SimulationSettings, simulate
    from controllers.semi_mpc import design_semi_mpc

    damper = SemiActiveDamper()
    ctx = DesignContext(controller_rate_hz=rate_hz, semi_active=damper)
    ex = iso7096_excitation("EM1", duration_s=steps / rate_hz, fs_hz=rate_hz, seed=7)
    ctl = design_semi_mpc(ctx)
    simulate(ctx.plant(), ctl, ex.time_s, level * ex.acc_mps2, SimulationSettings(controller_rate_hz=rate_hz),
             semi_active=damper)
    med, p99 = _percentiles(ctl.solve_times_s)
    cmed, cp99 = _percentiles(ctl.solve_cpu_times_s)
    print(f"{'semi-mpc':16s} median {med:8.3f} ms   p99 {p99:8.3f} ms   (thread CPU: {cmed:.3f} / {cp99:.3f} ms; "
          f"{len(ctl.solve_times_s)} steps, {ctl.fallback_count} fallbacks; N = {ctl.horizon}, "
          f"{ctl.iterations} QPs per step)", flush=True)
    return {"name": "semi-mpc", "median_ms": med, "p99_ms": p99, "steps": len(ctl.solve_times_s),
            "fallbacks": ctl.fallback_count, "cpu_median_ms": cmed, "cpu_p99_ms": cp99}


def _bench_peers(args, qp_ref, seen, results) -> None:
    """control.optimal and do-mpc on states the CasADi QP met; their rows appended to ``results``."""
    prob = _peer_problem(qp_ref.design, qp_ref.qp, qp_ref.options.stroke_margin)
    peer_states = seen[:: max(1, len(seen) // args.peer_steps)][: args.peer_steps]
    ref_moves = np.array([qp_ref.first_move(x0, 1000.0 * up) for x0, up in peer_states])
    for name, count, run in (
            ("control.optimal", args.optimal_steps,
             lambda st: bench_control_optimal(prob, st, qp_ref.horizon)),
            ("do-mpc", args.peer_steps,
             lambda st: bench_do_mpc(prob, st, qp_ref.horizon, qp_ref.options.stroke_penalty))):
        times, moves = run(peer_states[:count])
        ref = ref_moves[:count]
        med, p99 = _percentiles(times)
        diff = np.abs(np.array(moves) - ref)
        dev, dev_med = float(np.nanmax(diff)), float(np.nanmedian(diff))
        results.append({"name": name, "median_ms": med, "p99_ms": p99, "steps": len(times),
                        "max_first_move_difference_n": dev, "median_first_move_difference_n": dev_med})
        print(f"{name:16s} median {med:8.3f} ms   p99 {p99:8.3f} ms   ({len(times)} states; first move "
              f"differs from the CasADi QP's by {dev_med:.3g} N median, {dev:.3g} N max: their stroke "
              f"limits are per stage (do-mpc, slack per stage; control.optimal, hard) where the QP has one "
              f"slack over k = 1..N)", flush=True)

    by = {r["name"]: r for r in results}
    print("ratios (median time of do-mpc / solver):")
    for name in ("casadi-qp", "osqp", "casadi-nlp", "control.optimal"):
        print(f"  do-mpc / {name:16s} {by['do-mpc']['median_ms'] / by[name]['median_ms']:10.1f}x")
    print(f"  control.optimal / casadi-qp {by['control.optimal']['median_ms'] / by['casadi-qp']['median_ms']:10.1f}x")


if __name__ == "__main__":
    sys.exit(main())
