"""Self-contained C99 of the MPCs: the Kalman filter, the condensed QP in CasADi-generated C, the fallback.

:func:`mpc_c_sources` writes what :meth:`controllers.mpc.MpcController.step`
does, in C, for a board:

0. the offsets and the NaN guard of :func:`~controllers.export.c_common.guard_c`
   (on a step whose ``y`` holds a non-finite value the measurement update is
   skipped, the observer's prediction kept, and the command held then decaying);
1. the Kalman measurement update (``estimate``);
2. the unconstrained optimum ``U* = K_unc x0`` (as ``mpc-osqp`` does): when it
   meets every row (force and slew bounds, both stroke rows, to ``1e-9`` in
   double and ``1e-5`` in single precision) it is the QP's exact solution
   and no solver runs;
3. otherwise reduced KKT solves on a guessed active set, as ``mpc-osqp`` does
   before OSQP (:mod:`controllers.mpc_osqp`, step 2; its matrices, built once
   there, are written as constants here): last step's active set shifted by
   one step, then ``e' >= 0`` with the row the free plan violates most; a
   dense Cholesky of the active rows' Gram matrix ``(A H^-1 A')_WW`` (at most
   16 rows, static arrays); accepted only when every row holds (``1e-9``;
   ``1e-5`` in single precision), the active ones at their bound, and every
   multiplier has the right sign (same tolerances): a KKT point of the convex
   QP, so its exact solution.  Otherwise repaired (the most wrong-signed
   multiplier leaves, or else the most violated row enters) up to 6 times
   from each start (``seat_ctrl_guess_count()`` counts the steps answered);
4. when no guess verifies, the condensed QP of :mod:`controllers.mpc`, solved by DAQP in C
   written by CasADi's code generator (``Function.generate`` of the same
   ``conic`` function :class:`~controllers.mpc_casadi.CasadiQpMpc` builds:
   H, A and the state-to-vector matrices are constants in the generated code,
   only ``x0`` and the last force cross the call), then the same KKT check
   as the Python controller (stationarity and feasibility); its multipliers
   are the next step's guess (``seat_ctrl_qp_count()`` counts these steps);
5. on a solver failure, a failed check or a non-finite plan, the previous
   plan shifted by one step (``seat_ctrl_fallback_count()`` counts them);
6. the slew and force clipping and the time update.

The solver, measured on the 1200 closed-loop steps of ``benchmarks/bench_mpc.py``
(2x EM1, 39 states, N = 25; see docs/export.md, "The MPC in C"): CasADi's self-contained
``qrqp`` takes 1.4 ms median per QP (a dense QR of the 76-row KKT system per
iteration), DAQP 0.04 ms, so DAQP's C sources (MIT, vendored from daqp 0.5.1,
the version whose headers CasADi 3.8 ships) are written beside the code.
DAQP sets its workspace up with ``malloc``; the export redirects it to a
static arena (``seat_arena.c``) sized for this QP, so the C allocates nothing
at run time.  CasADi's DAQP interface sets up and frees the workspace on every
call and takes no warm start, as the Python ``mpc-casadi`` solve does (cold,
one call per step); the unconstrained shortcut is what makes the median small,
and the guessed active set what makes the tail small: on the benchmark's run
every one of the 321 constrained steps is answered by it (DAQP never runs),
0.014 ms median there against DAQP's 0.07 ms, and the step's p99 falls from
0.10 to 0.02-0.03 ms thread CPU (docs/export.md, "Timing").  Compiling with
``-DSEAT_CTRL_GUESS=0`` leaves the guess out (DAQP on every constrained step),
for comparison (:func:`compile_mpc` ``guess=False``).

``mpc-casadi-nlp`` (IPOPT on the end-stop prediction) is refused: IPOPT is
neither self-contained nor allocation-free.

The C is ``templates/mpc.c.in`` (and ``seat_arena.c.in``/``.h.in``, ``mpc_counters.h.in``), filled by
:func:`controllers.export.templates.render` with what the controller's
:meth:`~controllers.mpc.MpcController.export_data` (:class:`controllers.mpc.MpcExportData`) holds, the QP's
conic form (:meth:`controllers.mpc_casadi.CasadiQpMpc.conic_form`) and ``mpc-osqp``'s guessed-active-set
tables (:meth:`controllers.mpc_osqp.OsqpMpc.active_set_tables`) of the same design.
"""

from __future__ import annotations

import re
import tempfile
from importlib import resources
from pathlib import Path

import casadi as ca
import numpy as np

from workbench.errors import InputError

from controllers.mpc import MpcController
from controllers.mpc_casadi import CasadiNlpMpc, CasadiQpMpc
from controllers.mpc_osqp import OsqpMpc

from .c_common import GUARD_OPS, GUARD_OPS_PER_MEASUREMENT, HEADER_NAME, SOURCE_NAME, CompiledController, endstop_ops, \
    api_definitions, c_defines, c_number, c_static_array, c_static_int_array, c_type, check_precision, \
    compile_shared, guard_c, header_text, mpc_endstop_values
from .seat_json import check_seat_measurements
from .templates import render

__all__ = [
    "C_SOLVERS",
    "SOLVER_FILES",
    "TIMING_FLAGS",
    "CompiledMpc",
    "compile_mpc",
    "mpc_c_sources",
    "mpc_ops_per_step",
]

#: DAQP's sources as shipped in ``controllers/export/solvers/daqp`` -> the flat name they are written as.
SOLVER_FILES = {name: (name if name.startswith("daqp") else "daqp_" + name) for name in (
    "api.c", "api.h", "auxiliary.c", "auxiliary.h", "bnb.c", "bnb.h", "constants.h", "daqp.c", "daqp.h",
    "daqp_prox.c", "daqp_prox.h", "factorization.c", "factorization.h", "types.h", "utils.c", "utils.h")}

#: CasADi's generated QP: its files and function (templates/mpc.c.in includes seat_mpc_qp.h and calls it).
_QP_NAME = "seat_mpc_qp"
_INCLUDE = re.compile(r'#include\s+"(\w+\.h)"')
#: Tolerances per precision: the unconstrained shortcut's row feasibility, and the KKT check's
#: stationarity (relative) and feasibility (rows in kN and in fractions of the stroke limit).
#: Single precision: float's 6e-8 epsilon times cond(H) ~ 1e4 leaves ~1e-4 of the stationarity.
#: The guessed active set's checks reuse ``feas_unc`` for its rows and ``dual`` for its multipliers'
#: signs (normalised cost, where the slack's price is 10), as mpc_osqp does in double precision.
_TOL = {"double": dict(feas_unc=1e-9, dual=1e-9, kkt=1e-6, feas=1e-5),
        "single": dict(feas_unc=1e-5, dual=1e-5, kkt=1e-3, feas=1e-4)}
#: Repairs of a guessed active set before DAQP runs (as mpc_osqp's ``_REPAIRS``), and the most
#: rows a guess may hold (its Cholesky's static size; more independent rows than this are not met).
_GUESS_REPAIRS = 6
_GUESS_MAX_ROWS = 16
#: A DAQP multiplier beyond this marks its row active for the next step's guess.
_ACTIVE_LAM = 1e-9


#: QP solvers the export can write: CasADi conic plugins whose code generation it has been checked with.
C_SOLVERS = ("daqp", "qrqp")


def _qp_function(data, conic) -> ca.Function:
    """The CasADi function x0, u_prev -> [z, lam_a, lam_x, g, lba, uba] of the MPC's QP (``conic.function``)."""
    x0 = ca.MX.sym("x0", data.qp.fx.shape[1])
    up = ca.MX.sym("u_prev", 1)
    return ca.Function(_QP_NAME, [x0, up], [conic.function(x0, up)])


def _generated_qp(function: ca.Function, precision: str, solver: str) -> dict[str, str]:
    """CasADi's C of ``function`` (``seat_mpc_qp.c`` and ``.h``), pointed at the flat DAQP sources."""
    real = c_type(precision)
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"{_QP_NAME}.c", {"with_header": True, "casadi_real": real})
        cg.add(function)
        cg.generate(tmp + "/")
        c_text = Path(tmp, f"{_QP_NAME}.c").read_text()
        h_text = Path(tmp, f"{_QP_NAME}.h").read_text()
    if solver == "qrqp":  # CasADi's own active-set solver: nothing to include
        return {f"{_QP_NAME}.c": c_text, f"{_QP_NAME}.h": h_text}
    if "<daqp/api.h>" not in c_text:
        raise RuntimeError("CasADi's DAQP code no longer includes <daqp/api.h>: check the export against it")
    c_text = c_text.replace("#include <daqp/api.h>", '#include "daqp_api.h"')
    if precision == "single":
        # The Python conic's primal tolerance (controllers.mpc.DAQP_PRIMAL_TOL, 1e-9) is below float's
        # resolution of a row; in float DAQP keeps its own default, 1e-6.
        c_text, count = re.subn(r"\n\s*p\.settings\.primal_tol = [^;]+;", "", c_text)
        if count != 1:
            raise RuntimeError("CasADi's DAQP code no longer sets primal_tol once: check the export against it")
    # CasADi writes its DAQP glue with `double` whatever casadi_real is; DAQP's c_float is casadi_real here.
    c_text = re.sub(r"\bconst double\*\* arg, double\*\* res, casadi_int\* iw, double\* w\)",
                    "const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w)", c_text)
    return {f"{_QP_NAME}.c": c_text, f"{_QP_NAME}.h": h_text}


def _solver_sources(precision: str, arena_bytes: int) -> dict[str, str]:
    """DAQP's sources, flattened (``daqp_*.c/h``), with ``malloc``/``free`` sent to the static arena."""
    folder = resources.files("controllers.export") / "solvers" / "daqp"
    out = {}
    for name, flat in SOLVER_FILES.items():
        text = (folder / name).read_text(encoding="utf-8")
        text = _INCLUDE.sub(lambda m: f'#include "{SOLVER_FILES.get(m.group(1), m.group(1))}"', text)
        if name == "types.h" and precision == "single":
            text = text.replace("#ifdef DAQP_SINGLE_PRECISION", "#define DAQP_SINGLE_PRECISION\n#ifdef DAQP_SINGLE_PRECISION", 1)
        if name == "api.c":
            # api.c is DAQP's only file that allocates (the workspace set-up); the arena replaces the heap.
            text = text.replace('#include <stdlib.h>', '#include <stdlib.h>\n#include "seat_arena.h"', 1)
        out[flat] = text
    out["DAQP_LICENSE"] = (folder / "LICENSE").read_text(encoding="utf-8")
    out["seat_arena.h"] = render("seat_arena.h.in")
    out["seat_arena.c"] = render("seat_arena.c.in", BYTES=int(arena_bytes))
    return out


def _arena_bytes(nz: int, na: int, precision: str) -> int:
    """An upper bound of what DAQP's set-up allocates for n = nz variables and m = nz + na rows.

    From daqp 0.5.1's ``api.c``: scaling, dupper, dlower (m each), M (n (m - ms)), sense (m ints),
    Rinv (n (n+1)/2), v (n), RinvD (n), the settings, and the working-set arrays (lam, lam_star,
    WS, D, xldl, zldl: n + 1 each; L: (n + 1)(n + 2)/2; u, xold: n).  Twice that, plus 64 bytes
    of alignment per block, leaves room for a DAQP whose layout changes a little."""
    size = 8 if precision == "double" else 4
    n, m = nz, nz + na
    reals = 3 * m + n * na + n * (n + 1) // 2 + 2 * n + 6 * (n + 1) + (n + 1) * (n + 2) // 2 + 2 * n
    return 2 * (reals * size + m * 4 + (n + 1) * 4 + 512) + 64 * 64


def mpc_c_sources(controller, precision: str = "double", *, solver: str = "daqp") -> dict[str, str]:
    """Self-contained C99 of an MPC: file name -> text.

    Parameters
    ----------
    controller : controllers.MpcController
        ``mpc-casadi`` or ``mpc-osqp`` (the C solves the same condensed QP
        with DAQP whatever the Python solver was).
    precision : {"double", "single"}
        ``float`` arithmetic (filter, shortcut, QP) for a single-precision
        FPU; the API takes and returns ``double`` either way.
    solver : {"daqp", "qrqp"}
        The QP solver CasADi generates code for: DAQP (default, the fastest;
        its sources are written beside) or qrqp (CasADi's own, one file, ~40x
        slower per QP here: for comparison).

    Returns
    -------
    dict of str to str
        ``seat_controller.h`` (the issue's API plus
        ``int seat_ctrl_fallback_count(void)``), ``seat_controller.c``,
        ``seat_mpc_qp.c/.h`` (CasADi's generated QP), DAQP's sources
        (``daqp*.c/.h``, ``DAQP_LICENSE``) and the static arena
        (``seat_arena.c/.h``).  ``cc -std=c99 -O2 -c *.c`` compiles them.

    Raises
    ------
    InputError
        A precision other than double or single; the IPOPT MPC
        (``mpc-casadi-nlp``); a controller that is not an MPC; one that reads
        what a seat does not measure (:data:`~workbench.rig.truth.SEAT_MEASUREMENTS`).
    """
    check_precision(precision)
    if solver not in C_SOLVERS:
        raise InputError(f"C export: QP solver {solver!r} cannot be exported (choose one of {', '.join(C_SOLVERS)})")
    if isinstance(controller, CasadiNlpMpc):
        raise InputError("C export: mpc-casadi-nlp solves an NLP with IPOPT, which is neither self-contained "
                         "nor allocation-free C; export mpc-casadi or mpc-osqp (the same QP MPC without the "
                         "end-stop prediction) instead")
    if not isinstance(controller, MpcController):
        raise InputError(f"C export: {type(controller).__name__} is not an MPC (mpc_c_sources exports "
                         f"mpc-casadi and mpc-osqp)")
    check_seat_measurements(controller)
    data = controller.export_data()
    # The same QP as mpc-casadi hands it to CasADi (the C is generated from it), and mpc-osqp's tables.
    conic = CasadiQpMpc(controller.design, controller.qp, controller.options, solver=solver).conic_form()
    tables = OsqpMpc(controller.design, controller.qp, controller.options).active_set_tables()
    function = _qp_function(data, conic)
    qp = data.qp
    nz = qp.h.shape[0]
    N = nz - 1
    n = qp.fx.shape[1]
    ny = len(data.measurement_names)
    na = conic.rows.shape[0]
    what = f"{data.name}: an MPC, {n} states, horizon N = {N}, {solver} QP, {precision} precision"
    files = {HEADER_NAME: header_text(data.measurement_names, data.sample_time_s, what=what,
                                      declarations=render("mpc_counters.h.in").splitlines())}
    files[SOURCE_NAME] = _controller_c(data, conic, tables, function, precision, solver)
    files.update(_generated_qp(function, precision, solver))
    if solver == "daqp":
        files.update(_solver_sources(precision, _arena_bytes(nz, na, precision)))
    assert all(k.endswith((".c", ".h")) or k == "DAQP_LICENSE" for k in files) and ny >= 1 and n >= 1 and N >= 1
    return files


#: DAQP 0.5.1's iteration limit (``DEFAULT_ITER_LIMIT``, which CasADi's interface keeps).
DAQP_ITER_LIMIT = 1000


def mpc_ops_per_step(sources: dict[str, str]) -> dict:
    """Worst-case floating-point operations of one ``seat_ctrl_step`` of an MPC export, by counting.

    The sizes are the written ``#define`` lines (states ``NX``, horizon ``NH``, ``NZ = NH + 1``
    variables, ``NA`` rows, ``NS`` sides, ``GUESS_MAX``, ``GUESS_REPAIRS``).  Adds,
    subtractions, multiplications, divisions, comparisons and square roots count 1 each:

    * always: the guard, the Kalman update ``ny (2 nx + 2) + 2 nx ny``, ``U*`` and ``Gx x0``
      ``4 NH nx``, the unconstrained check ``NH (2 NH + 7)``, clipping 4, the time update
      ``nx (2 nx + 2)``;
    * a constrained step whose guesses all fail: the sides at ``U*`` ``2 NS nx``, then two starts
      of ``1 + GUESS_REPAIRS`` tries, each a Cholesky and two solves of at most ``W = GUESS_MAX``
      rows ``(W^3 + 6 W^2) / 3 + 2 W^2``, the sides' check ``2 NS W`` and the plan ``3 NH W``;
    * then DAQP at its iteration limit (:data:`DAQP_ITER_LIMIT`): its set-up, the Cholesky of H
      ``NZ^3 / 3`` and ``M = A R^-1`` ``NA NZ^2``, and per iteration ``2 NZ (NZ + NA) + 2 NZ^2``
      (the rows' slacks and the factor's update), then the KKT check ``NZ (2 NZ + 2 NA) + 2 NA NZ``.

    DAQP's bound dominates and no run has come near it (it takes a few tens of iterations where
    it runs, and the guessed active set answers every constrained step of the benchmarks):
    ``typical_constrained`` is the count without DAQP.

    Parameters
    ----------
    sources : dict of str to str
        :func:`mpc_c_sources`.

    Returns
    -------
    dict
        ``ops_per_step`` (the worst case), ``unconstrained`` (a step the shortcut answers),
        ``typical_constrained`` (answered by a guess, after every try: no DAQP), ``daqp_bound``.
    """
    d = c_defines(sources)
    nx, nh, nz, na, ns, ny = d["NX"], d["NH"], d["NZ"], d["NA"], d["NS"], d["SEAT_CTRL_NY"]
    w, repairs = d["GUESS_MAX"], d["GUESS_REPAIRS"]
    always = (endstop_ops(sources) + GUARD_OPS_PER_MEASUREMENT * ny + GUARD_OPS + ny * (2 * nx + 2) + 2 * nx * ny + 4 * nh * nx
              + nh * (2 * nh + 7) + 4 + nx * (2 * nx + 2))
    guess = 2 * ns * nx + 2 * (1 + repairs) * ((w ** 3 + 6 * w ** 2) // 3 + 2 * w ** 2 + 2 * ns * w + 3 * nh * w)
    daqp = (nz ** 3 // 3 + na * nz ** 2 + DAQP_ITER_LIMIT * (2 * nz * (nz + na) + 2 * nz ** 2)
            + nz * (2 * nz + 2 * na) + 2 * na * nz)
    return {"ops_per_step": always + guess + daqp, "unconstrained": always,
            "typical_constrained": always + guess, "daqp_bound": daqp}


def _guess_tables(data, t, precision: str) -> tuple[str, dict]:
    """The constant tables of the guessed-active-set solve, from :class:`~controllers.mpc_osqp.OsqpMpc`'s
    (``t``: :meth:`~controllers.mpc_osqp.OsqpMpc.active_set_tables`, :class:`~controllers.mpc.ActiveSetTables`).

    ``mpc-osqp`` builds the reduced KKT solve's matrices once; the C takes
    them from an ``OsqpMpc`` of the same design rather than building them a second time.  Its rows are ``A z`` with ``A = [I 0; e_N'; G -c; -G -c;
    slew]`` (force bounds, ``e' >= 0``, both stroke rows, the slew rows);
    each finite bound of a row is a *side* ``p`` (row ``r_p``, sign ``s_p``:
    +1 upper, -1 lower), in mpc_osqp's order (upper sides, then lower), and
    ``v_p = s_p (b_p - A_p z)`` >= 0 when it is met.  The C keeps, per side,
    ``v_p`` at the unconstrained optimum (affine in x0: ``VX``, ``V0``; u_-1
    on the first slew row's sides), the Gram matrix ``A H^-1 A'`` (``GRAM``,
    rows x rows), ``H^-1 A'``'s first N rows (``HAT``) and the index map that
    shifts an active set by one step (``SSHIFT``).

    Returns
    -------
    (str, dict)
        The C definitions and the sizes (``ns`` sides, ``m`` rows, the slack's
        side, the slew sides or -1).
    """
    qp = data.qp
    N = qp.h.shape[0] - 1
    m = t.rows.shape[0]
    # The C's unconstrained plan is KUNC x0: z*'s U part has no constant term (H is block diagonal in U, e').
    assert np.abs(t.z_free_0[:N]).max() == 0.0 and np.abs(qp.h[:N, N]).max() == 0.0
    sides = np.flatnonzero(t.bounded)                      # mpc_osqp's v indices with a finite bound
    where = np.full(2 * m, -1)
    where[sides] = np.arange(sides.size)
    shift = where[t.shift[sides]]
    assert np.all(shift >= 0)  # a finite side shifts to a finite side of the same block
    slew = (-1, -1) if t.slew_entries is None else tuple(int(where[i]) for i in t.slew_entries)
    text = "".join([
        c_static_int_array("SROW", sides % m), c_static_int_array("SSHIFT", shift),
        c_static_int_array("SIDE_UP", where[:m]), c_static_int_array("SIDE_LO", where[m:]),
        c_static_array("SSGN", t.sign[sides], precision),
        c_static_array("VX", t.v_x[sides], precision), c_static_array("V0", t.v_0[sides], precision),
        c_static_array("GRAM", t.gram, precision), c_static_array("HAT", t.hinv_at[:N], precision),
    ])
    return text, dict(ns=int(sides.size), m=int(m), slack=int(where[t.slack_entry]), slew=slew)


def _controller_c(data, conic, tables, function: ca.Function, precision: str, solver: str) -> str:
    """``seat_controller.c`` of the MPC: ``templates/mpc.c.in`` filled with its sizes, tables and tolerances."""
    qp = data.qp
    nz = qp.h.shape[0]
    N = nz - 1
    n = qp.fx.shape[1]
    na = conic.rows.shape[0]
    tol = _TOL[precision]
    k_unc = -np.linalg.solve(qp.h[:N, :N], qp.fx[:N])  # U* = K_unc x0 (e' = 0), as mpc_osqp
    slew = qp.slew_max
    num = lambda v: c_number(v, precision)  # noqa: E731
    guess_tables, gs = _guess_tables(data, tables, precision)
    stiffening, endstop = mpc_endstop_values(data, precision)
    assert gs["m"] == nz + na  # the guess's rows are DAQP's variable bounds, then its rows
    arrays = "".join([
        c_static_array("AD", data.ad, precision), c_static_array("BD", data.bd, precision),
        c_static_array("LK", data.filter_gain, precision), c_static_array("CM", data.cm, precision),
        c_static_array("DM", data.dm, precision), c_static_array("KUNC", k_unc, precision),
        c_static_array("GU", qp.g, precision), c_static_array("GX", qp.gx, precision),
        c_static_array("HQ", qp.h, precision), c_static_array("AQ", conic.rows, precision),
        c_static_array("LBX", conic.lbx[:N], precision),  # the slack's bounds (0, inf) are written out in the check
        c_static_array("UBX", conic.ubx[:N], precision),
        stiffening,
    ]) + guess_tables
    return render(
        "mpc.c.in", NAME=data.name, PRECISION=precision, SOLVER=solver, REAL=c_type(precision), NX=n, NH=N, NZ=nz,
        NA=na, NOUT=function.size1_out(0), NM=gs["m"], NS=gs["ns"], SLACK_SIDE=gs["slack"], SLEW_UP=gs["slew"][0],
        SLEW_LO=gs["slew"][1], GUESS_MAX=_GUESS_MAX_ROWS, GUESS_REPAIRS=_GUESS_REPAIRS,
        API=api_definitions(data.measurement_names, data.sample_time_s), GUARD=guard_c(data.sample_time_s),
        ARRAYS=arrays, U_MAX_KN=num(qp.u_max), U_MAX_N=num(data.force_limit_n), HAS_SLEW=0 if slew is None else 1,
        SLEW_KN=num(0.0 if slew is None else slew),
        SLEW_N=num(0.0 if slew is None else data.slew_limit_n_per_step), FEAS_UNC=num(tol["feas_unc"]),
        KKT_TOL=num(tol["kkt"]), FEAS_TOL=num(tol["feas"]), DUAL_TOL=num(tol["dual"]), ACTIVE_LAM=num(_ACTIVE_LAM),
        # 64 epsilon of the arithmetic: a Cholesky pivot below this fraction of its diagonal is round-off
        PIVOT_TOL=num(64 * np.finfo(np.float64 if precision == "double" else np.float32).eps),
        SZ_ARG=max(2, function.sz_arg()), SZ_RES=max(1, function.sz_res()), SZ_IW=max(1, function.sz_iw()),
        SZ_W=max(1, function.sz_w()), **endstop)


#: Extra defines of the timing build (``SEAT_CTRL_TIMING`` needs POSIX clocks, outside C99).
TIMING_FLAGS = ("-DSEAT_CTRL_TIMING", "-D_POSIX_C_SOURCE=199309L")


def compile_mpc(sources: dict[str, str], folder, *, timing: bool = False, guess: bool = True) -> Path:
    """:func:`~controllers.export.c_common.compile_shared` of an MPC export (``libseat_mpc.so``), optionally timed.

    Parameters
    ----------
    sources : dict of str to str
        :func:`mpc_c_sources`.
    folder : path-like
        An empty folder of its own (a library loaded once is not reloaded from the same path).
    timing : bool
        Build with :data:`TIMING_FLAGS` (each step timed inside C with POSIX clocks).
    guess : bool
        ``False`` builds with ``-DSEAT_CTRL_GUESS=0``: no guessed active set, DAQP on every
        constrained step (the export as it was before the guess, for comparison).

    Returns
    -------
    pathlib.Path

    Raises
    ------
    InputError
        No compiler, or the compiler failed (its first lines).
    """
    flags = (TIMING_FLAGS if timing else ()) + (() if guess else ("-DSEAT_CTRL_GUESS=0",))
    return compile_shared(sources, folder, name="seat_mpc", flags=flags)


class CompiledMpc(CompiledController):
    """A compiled MPC export through ctypes: the API of :class:`CompiledController`, its fallbacks and timing.

    Parameters
    ----------
    library : path-like
        From :func:`compile_mpc`.
    measurement_names : sequence of str, optional
        What the caller expects the library to read; checked against the
        library's own ``seat_ctrl_measurements`` (which is what is used).
    sample_time_s : float, optional
        Likewise, checked against ``seat_ctrl_sample_time_s``.
    name : str

    Attributes
    ----------
    step_ns : list of tuple
        With a timing build: (wall ns, thread-CPU ns, how it was answered: 0 the unconstrained
        optimum, 1 a guessed active set, 2 DAQP) of each step since :meth:`reset`.

    Raises
    ------
    InputError
        An expected measurement list or sample time the library does not have.
    """

    def __init__(self, library, measurement_names=None, sample_time_s: float | None = None, name: str = "mpc-c"):
        import ctypes
        super().__init__(library, name)
        if measurement_names is not None and tuple(measurement_names) != self.measurement_names:
            raise InputError(f"{library}: reads {', '.join(self.measurement_names)}, expected "
                             f"{', '.join(measurement_names)}")
        if sample_time_s is not None and float(sample_time_s) != self.sample_time_s:
            raise InputError(f"{library}: sample time {self.sample_time_s!r} s, expected {float(sample_time_s)!r} s")
        for counter in ("fallback", "guess", "qp"):
            getattr(self._lib, f"seat_ctrl_{counter}_count").restype = ctypes.c_int
        self._timing = None
        if hasattr(self._lib, "seat_ctrl_last_step_ns"):
            self._lib.seat_ctrl_last_step_ns.restype = ctypes.POINTER(ctypes.c_longlong)
            self._timing = self._lib.seat_ctrl_last_step_ns()
        self.step_ns = []

    @property
    def fallback_count(self) -> int:
        """``seat_ctrl_fallback_count()``."""
        return int(self._lib.seat_ctrl_fallback_count())

    @property
    def guess_count(self) -> int:
        """``seat_ctrl_guess_count()``: constrained steps answered by a guessed active set."""
        return int(self._lib.seat_ctrl_guess_count())

    @property
    def qp_count(self) -> int:
        """``seat_ctrl_qp_count()``: steps on which the QP solver (DAQP or qrqp) ran."""
        return int(self._lib.seat_ctrl_qp_count())

    def reset(self) -> None:
        """``seat_ctrl_reset()``."""
        super().reset()
        self.step_ns = []

    def step(self, measurement) -> float:
        """``seat_ctrl_step(y)``: the force command, N (with a timing build, its time appended to ``step_ns``)."""
        u = super().step(measurement)
        if self._timing is not None:
            self.step_ns.append((self._timing[0], self._timing[1], self._timing[2]))
        return u
