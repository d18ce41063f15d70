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
"""

from __future__ import annotations

import re
import tempfile
from importlib import resources
from pathlib import Path

import casadi as ca
import numpy as np

from workbench.errors import InputError

from controllers.base import guard_of
from controllers.mpc import MpcController
from controllers.mpc_casadi import CasadiNlpMpc, CasadiQpMpc
from controllers.mpc_osqp import OsqpMpc

from .c_common import GUARD_OPS, GUARD_OPS_PER_MEASUREMENT, HEADER_NAME, SOURCE_NAME, CompiledController, endstop_ops, \
    api_definitions, c_array, c_defines, c_number, c_type, check_precision, compile_shared, guard_c, header_text, \
    mpc_endstop_hooks
from .seat_json import check_seat_measurements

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


def _c_static(name: str, values, precision: str, ctype: str = "seat_real") -> str:
    """``static const seat_real NAME[size] = {...};``: an array stored flat (a matrix row-major), six per line."""
    arr = np.asarray(values, dtype=float).ravel()
    return f"static const {ctype} {name}[{arr.size}] = {c_array(arr, precision, per_line=6)};\n"


#: What the MPC's header declares beyond the API.
_FALLBACK_DECLARATION = (
    "/* Steps since seat_ctrl_reset on which the QP solve failed and the shifted previous plan was applied. */",
    "int seat_ctrl_fallback_count(void);",
    "/* Constrained steps since seat_ctrl_reset answered by the guessed active set (no DAQP call). */",
    "int seat_ctrl_guess_count(void);",
    "/* Steps since seat_ctrl_reset on which the QP solver ran (no guessed active set verified). */",
    "int seat_ctrl_qp_count(void);",
)


#: QP solvers the export can write: CasADi conic plugins whose code generation it has been checked with.
C_SOLVERS = ("daqp", "qrqp")


def _qp_function(controller, solver: str):
    """The CasADi function x0, u_prev -> [z, lam_a, lam_x, g, lba, uba] of the controller's QP."""
    ref = CasadiQpMpc(controller.design, controller.qp, controller.options, solver=solver)
    x0 = ca.MX.sym("x0", controller.qp.fx.shape[1])
    up = ca.MX.sym("u_prev", 1)
    return ca.Function(_QP_NAME, [x0, up], [ref._function(x0, up)]), ref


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
    out["seat_arena.h"] = _ARENA_H
    out["seat_arena.c"] = _ARENA_C.replace("@BYTES@", str(int(arena_bytes)))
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


_ARENA_H = """/* seat_arena.h: DAQP's malloc/free on a static buffer (no heap at run time).
 * The generated QP sets DAQP's workspace up and frees it on every call, last in first out,
 * so a bump allocator that rewinds when every block is freed is enough. */
#ifndef SEAT_ARENA_H
#define SEAT_ARENA_H
#include <stddef.h>
void *seat_arena_malloc(size_t bytes);
void seat_arena_free(void *block);
#define malloc(bytes) seat_arena_malloc(bytes)
#define free(block) seat_arena_free(block)
#endif
"""

_ARENA_C = """/* seat_arena.c: the static buffer behind DAQP's workspace (see seat_arena.h). */
#include <stddef.h>
#include <stdint.h>
#include "seat_arena.h"
#undef malloc
#undef free

#define SEAT_ARENA_BYTES @BYTES@
#define SEAT_ARENA_ALIGN 16
static union { double d; long long l; void *p; unsigned char b[SEAT_ARENA_BYTES]; } seat_arena;
static size_t seat_arena_used = 0;
static int seat_arena_live = 0;

void *seat_arena_malloc(size_t bytes) {
    size_t need = (bytes + SEAT_ARENA_ALIGN - 1) / SEAT_ARENA_ALIGN * SEAT_ARENA_ALIGN;
    void *block;
    if (bytes == 0 || need > SEAT_ARENA_BYTES - seat_arena_used) return NULL;
    block = seat_arena.b + seat_arena_used;
    seat_arena_used += need;
    seat_arena_live++;
    return block;
}

void seat_arena_free(void *block) {
    if (block == NULL) return;
    if (--seat_arena_live <= 0) {
        seat_arena_live = 0;
        seat_arena_used = 0;
    }
}
"""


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
    function, ref = _qp_function(controller, solver)
    qp = controller.qp
    nz = qp.h.shape[0]
    N = nz - 1
    n = qp.fx.shape[1]
    ny = len(controller.measurement_names)
    na = ref._amat.shape[0]
    what = f"{controller.name}: an MPC, {n} states, horizon N = {N}, {solver} QP, {precision} precision"
    files = {HEADER_NAME: header_text(controller.measurement_names, controller.sample_time_s, what=what,
                                      declarations=_FALLBACK_DECLARATION)}
    files[SOURCE_NAME] = _controller_c(controller, ref, function, precision, solver)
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


def _c_int_static(name: str, values) -> str:
    """``static const int NAME[size] = {...};``, twenty per line."""
    arr = [int(v) for v in np.asarray(values).ravel()]
    lines = [", ".join(str(v) for v in arr[i:i + 20]) for i in range(0, len(arr), 20)]
    return f"static const int {name}[{len(arr)}] = {{\n    " + ",\n    ".join(lines) + "\n};\n"


def _guess_tables(controller, precision: str) -> tuple[str, dict]:
    """The constant tables of the guessed-active-set solve, from :class:`~controllers.mpc_osqp.OsqpMpc`'s.

    ``mpc-osqp`` builds the reduced KKT solve's matrices once
    (:meth:`~controllers.mpc_osqp.OsqpMpc._reduced_kkt_setup`); the C takes
    them from an ``OsqpMpc`` of the same design rather than building them a
    second time.  Its rows are ``A z`` with ``A = [I 0; e_N'; G -c; -G -c;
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
    ref = OsqpMpc(controller.design, controller.qp, controller.options)
    qp = controller.qp
    N = qp.h.shape[0] - 1
    m = ref._a.shape[0]
    # The C's unconstrained plan is KUNC x0: z*'s U part has no constant term (H is block diagonal in U, e').
    assert np.abs(ref._z_0[:N]).max() == 0.0 and np.abs(qp.h[:N, N]).max() == 0.0
    sides = np.flatnonzero(ref._finite2)                   # mpc_osqp's v indices with a finite bound
    where = np.full(2 * m, -1)
    where[sides] = np.arange(sides.size)
    shift = where[ref._shift2[sides]]
    assert np.all(shift >= 0)  # a finite side shifts to a finite side of the same block
    slew = (-1, -1) if ref._v_slew is None else tuple(int(where[i]) for i in ref._v_slew)
    text = "".join([
        _c_int_static("SROW", sides % m), _c_int_static("SSHIFT", shift),
        _c_int_static("SIDE_UP", where[:m]), _c_int_static("SIDE_LO", where[m:]),
        _c_static("SSGN", ref._sign2[sides], precision),
        _c_static("VX", ref._v_x[sides], precision), _c_static("V0", ref._v_0[sides], precision),
        _c_static("GRAM", ref._gram, precision), _c_static("HAT", ref._hinv_at[:N], precision),
    ])
    return text, dict(ns=int(sides.size), m=int(m), slack=int(where[ref._slack2]), slew=slew)


_GUESS_C = """/* The guessed active set (as mpc-osqp's, before its OSQP call): the equality-constrained minimiser
 * with the sides W at their bounds is z = z* - H^-1 A_W' y, where (S G S)_WW yb = -v*_W, G = A H^-1 A'
 * (GRAM), S the sides' signs and yb = S y >= 0 for the right multiplier signs; every side then moves
 * to v = v* + S G S yb.  When every side is met (FEAS_UNC), the active ones at their bound and every
 * yb >= -DUAL_TOL, z is a KKT point of the convex QP: its solution to round-off, not an approximation.
 * Otherwise the guess is repaired (the most wrong-signed multiplier leaves, or else the most violated
 * side enters) up to GUESS_REPAIRS times.  Starts: last step's active set shifted by one step (the
 * constraints move one step earlier each sample), then e' >= 0 and the side the free plan violates most. */
static seat_real v_unc[NS];
static seat_real v_try[NS];
static unsigned char active[NS];
static int have_active;

/* yb of (S G S)_WW yb = -v*_W by a dense Cholesky; 0 when the rows are (numerically) dependent. */
static int guess_solve(const int *w, int nw, seat_real *yb) {
    seat_real l[GUESS_MAX * GUESS_MAX], s, d;
    int a, b, k;
    for (a = 0; a < nw; ++a) {
        for (b = 0; b <= a; ++b) {
            s = SSGN[w[a]] * SSGN[w[b]] * GRAM[SROW[w[a]] * NM + SROW[w[b]]];
            d = s;
            for (k = 0; k < b; ++k) s -= l[a * GUESS_MAX + k] * l[b * GUESS_MAX + k];
            if (a == b) {
                /* a pivot that round-off alone leaves (or NaN): dependent rows */
                if (!(s > PIVOT_TOL * d)) return 0;
                l[a * GUESS_MAX + a] = (seat_real)sqrt((double)s);
            } else {
                l[a * GUESS_MAX + b] = s / l[b * GUESS_MAX + b];
            }
        }
    }
    for (a = 0; a < nw; ++a) {
        s = -v_unc[w[a]];
        for (k = 0; k < a; ++k) s -= l[a * GUESS_MAX + k] * yb[k];
        yb[a] = s / l[a * GUESS_MAX + a];
    }
    for (a = nw - 1; a >= 0; --a) {
        s = yb[a];
        for (k = a + 1; k < nw; ++k) s -= l[k * GUESS_MAX + a] * yb[k];
        yb[a] = s / l[a * GUESS_MAX + a];
    }
    return 1;
}

/* Solve, verify and repair from the guess w[0..nw); the verified guess's size (w, yb hold it) or 0. */
static int guess_search(int *w, int nw, seat_real *yb) {
    seat_real sy[GUESS_MAX], acc;
    const seat_real *g;
    int it, a, k, j, p;
    for (it = 0; it <= GUESS_REPAIRS; ++it) {
        if (nw == 0 || !guess_solve(w, nw, yb)) return 0;
        k = 0;
        for (a = 1; a < nw; ++a) if (yb[a] < yb[k]) k = a;
        if (yb[k] < -DUAL_TOL) {  /* one side at a time: dropping all of them cycles more often */
            for (a = k; a + 1 < nw; ++a) w[a] = w[a + 1];
            --nw;
            continue;
        }
        for (a = 0; a < nw; ++a) sy[a] = SSGN[w[a]] * yb[a];
        j = 0;
        for (p = 0; p < NS; ++p) {
            g = GRAM + SROW[p] * NM;
            acc = 0;
            for (a = 0; a < nw; ++a) acc += g[SROW[w[a]]] * sy[a];
            v_try[p] = v_unc[p] + SSGN[p] * acc;
            if (v_try[p] < v_try[j]) j = p;
        }
        if (v_try[j] >= -FEAS_UNC) {
            for (a = 0; a < nw; ++a) if (fabs((double)v_try[w[a]]) > FEAS_UNC) return 0;  /* near-singular */
            return nw;
        }
        for (a = 0; a < nw; ++a) if (w[a] == j) return 0;  /* an active side off its bound */
        if (nw == GUESS_MAX) return 0;
        w[nw++] = j;
    }
    return 0;
}

/* The QP's plan from a guessed active set, into plan[]; 1 if one verified, 0 to call DAQP. */
static int guess_plan(const seat_real *x0, seat_real u_prev_kn, const seat_real *u_unc) {
    int w[GUESS_MAX], nw, start, p, j, a, i;
    seat_real yb[GUESS_MAX], acc, pivot, vf, best = 0;
    for (p = 0; p < NS; ++p) {
        acc = V0[p];
        for (j = 0; j < NX; ++j) acc += VX[p * NX + j] * x0[j];
        v_unc[p] = acc;
    }
    if (SLEW_UP >= 0) {  /* u_-1 bounds the first slew row */
        v_unc[SLEW_UP] += u_prev_kn;
        v_unc[SLEW_LO] -= u_prev_kn;
    }
    for (start = have_active ? 0 : 1; start < 2; ++start) {
        nw = 0;
        if (start == 0) {
            for (p = 0; p < NS && nw <= GUESS_MAX; ++p) if (active[SSHIFT[p]]) {
                if (nw < GUESS_MAX) w[nw] = p;
                nw++;
            }
            if (nw > GUESS_MAX) continue;
        } else {
            /* the free plan (e' >= 0 the only active side, one pivot on GRAM's slack column) */
            pivot = v_unc[SLACK_SIDE] / GRAM[NH * NM + NH];
            j = -1;
            for (p = 0; p < NS; ++p) {
                if (p == SLACK_SIDE) continue;
                vf = v_unc[p] + SSGN[p] * GRAM[SROW[p] * NM + NH] * pivot;
                if (j < 0 || vf < best) {
                    best = vf;
                    j = p;
                }
            }
            w[nw++] = SLACK_SIDE;
            w[nw++] = j;
        }
        nw = guess_search(w, nw, yb);
        if (nw > 0) {
            for (i = 0; i < NH; ++i) {
                acc = u_unc[i];
                for (a = 0; a < nw; ++a) acc -= HAT[i * NM + SROW[w[a]]] * SSGN[w[a]] * yb[a];
                plan[i] = acc;
            }
            memset(active, 0, sizeof active);
            for (a = 0; a < nw; ++a) active[w[a]] = 1;
            have_active = 1;
            return 1;
        }
    }
    return 0;
}

/* The next step's guess from DAQP's multipliers (CasADi's sign: > 0 upper bound, < 0 lower).
 * lam_x[i] belongs to row i (force bounds, then e'), lam_a[k] to row NZ + k (stroke, slew). */
static void active_from_qp(const casadi_real *out) {
    const casadi_real *lam_a = out + NZ, *lam_x = out + NZ + NA;
    seat_real lam;
    int i, p;
    memset(active, 0, sizeof active);
    for (i = 0; i < NM; ++i) {
        lam = (seat_real)(i < NZ ? lam_x[i] : lam_a[i - NZ]);
        p = lam > ACTIVE_LAM ? SIDE_UP[i] : lam < -ACTIVE_LAM ? SIDE_LO[i] : -1;
        if (p >= 0) active[p] = 1;
    }
    have_active = 1;
}
"""


def _controller_c(controller, ref, function: ca.Function, precision: str, solver: str) -> str:
    qp = controller.qp
    nz = qp.h.shape[0]
    N = nz - 1
    n = qp.fx.shape[1]
    na = ref._amat.shape[0]
    tol = _TOL[precision]
    real = c_type(precision)
    k_unc = -np.linalg.solve(qp.h[:N, :N], qp.fx[:N])  # U* = K_unc x0 (e' = 0), as mpc_osqp
    slew = qp.slew_max
    nout = function.size1_out(0)
    num = lambda v: c_number(v, precision)  # noqa: E731
    guess_tables, gs = _guess_tables(controller, precision)
    assert gs["m"] == nz + na  # the guess's rows are DAQP's variable bounds, then its rows
    arrays = "".join([
        _c_static("AD", controller._ad, precision), _c_static("BD", controller._bd, precision),
        _c_static("LK", controller._l, precision), _c_static("CM", controller._cm, precision),
        _c_static("DM", controller._dm, precision), _c_static("KUNC", k_unc, precision),
        _c_static("GU", qp.g, precision), _c_static("GX", qp.gx, precision),
        _c_static("HQ", qp.h, precision), _c_static("AQ", ref._amat, precision),
        _c_static("LBX", ref._lbx[:N], precision),  # the slack's bounds (0, inf) are written out in the check
        _c_static("UBX", ref._ubx[:N], precision),
    ]) + guess_tables
    endstop_defs, endstop_reset, endstop_call = mpc_endstop_hooks(guard_of(controller))
    return f"""/* seat_controller.c: {controller.name} exported by the seat workbench ({precision} precision).
 * Kalman measurement update, the unconstrained optimum or the condensed QP (seat_mpc_qp.c, CasADi's
 * C of the {solver} solve), the shifted previous plan on failure, slew and force clipping, time update.
 * Decision variables z = [U (kN), e'] (e': the scaled stroke slack); states: {n}; horizon N = {N}. */
#ifdef SEAT_CTRL_TIMING
/* A timing build (benchmarks/bench_mpc.py): cc -DSEAT_CTRL_TIMING -D_POSIX_C_SOURCE=199309L; POSIX clocks,
 * so it is not part of the C99 build. */
#include <time.h>
#endif
#include <math.h>
#include <string.h>
#include "seat_controller.h"
#include "seat_mpc_qp.h"

typedef {real} seat_real;
#define NX {n}
#define NH {N}
#define NZ {nz}
#define NA {na}
#define NOUT {nout}
#define KN ((seat_real)1000.0)
#define NM {gs["m"]}
#define NS {gs["ns"]}
#define SLACK_SIDE {gs["slack"]}
#define SLEW_UP {gs["slew"][0]}
#define SLEW_LO {gs["slew"][1]}
#define GUESS_MAX {_GUESS_MAX_ROWS}
#define GUESS_REPAIRS {_GUESS_REPAIRS}
#ifndef SEAT_CTRL_GUESS
#define SEAT_CTRL_GUESS 1  /* -DSEAT_CTRL_GUESS=0: DAQP on every constrained step (for comparison) */
#endif

{api_definitions(controller.measurement_names, controller.sample_time_s)}
{guard_c(controller.sample_time_s)}
{arrays}
static const seat_real U_MAX_KN = {num(qp.u_max)};
static const seat_real U_MAX_N = {num(controller._u_max_n)};
static const int HAS_SLEW = {0 if slew is None else 1};
static const seat_real SLEW_KN = {num(0.0 if slew is None else slew)};
static const seat_real SLEW_N = {num(0.0 if slew is None else controller._slew_n)};
static const seat_real FEAS_UNC = {num(tol["feas_unc"])};
static const seat_real KKT_TOL = {num(tol["kkt"])};
static const seat_real FEAS_TOL = {num(tol["feas"])};
static const seat_real DUAL_TOL = {num(tol["dual"])};
static const seat_real ACTIVE_LAM = {num(_ACTIVE_LAM)};
/* 64 epsilon of the arithmetic: a Cholesky pivot below this fraction of its diagonal is round-off */
static const seat_real PIVOT_TOL = {num(64 * np.finfo(np.float64 if precision == "double" else np.float32).eps)};

static seat_real x_pred[NX];
static seat_real u_prev;
static seat_real plan[NH];
static int fallbacks;
static int guesses;
static int qp_runs;

/* CasADi's work vectors, sized by the generated code's seat_mpc_qp_work (no allocation). */
static const casadi_real *qp_arg[{max(2, function.sz_arg())}];
static casadi_real *qp_res[{max(1, function.sz_res())}];
static casadi_int qp_iw[{max(1, function.sz_iw())}];
static casadi_real qp_w[{max(1, function.sz_w())}];
static casadi_real qp_out[NOUT];

{endstop_defs}
{_GUESS_C}
void seat_ctrl_reset(void) {{
    memset(x_pred, 0, sizeof x_pred);
    memset(plan, 0, sizeof plan);
    u_prev = 0;
    fallbacks = 0;
    guesses = 0;
    qp_runs = 0;
    memset(active, 0, sizeof active);
    have_active = 0;
    seat_guard_reset();  /* the offsets stay */
{endstop_reset}
}}

int seat_ctrl_fallback_count(void) {{
    return fallbacks;
}}

int seat_ctrl_guess_count(void) {{
    return guesses;
}}

int seat_ctrl_qp_count(void) {{
    return qp_runs;
}}

#ifdef SEAT_CTRL_TIMING
/* Wall (CLOCK_MONOTONIC) and thread-CPU time of the last seat_ctrl_step, ns, and how it was answered:
 * 0 the unconstrained optimum, 1 a guessed active set, 2 DAQP. */
static long long timing_ns[3];
const long long *seat_ctrl_last_step_ns(void) {{
    return timing_ns;
}}
static long long clock_ns(clockid_t clock) {{
    struct timespec t;
    clock_gettime(clock, &t);
    return (long long)t.tv_sec * 1000000000LL + t.tv_nsec;
}}
static double step_body(const double y[SEAT_CTRL_NY]);
double seat_ctrl_step(const double y[SEAT_CTRL_NY]) {{
    long long w0 = clock_ns(CLOCK_MONOTONIC), c0 = clock_ns(CLOCK_THREAD_CPUTIME_ID);
    double u = step_body(y);
    timing_ns[1] = clock_ns(CLOCK_THREAD_CPUTIME_ID) - c0;
    timing_ns[0] = clock_ns(CLOCK_MONOTONIC) - w0;
    return u;
}}
#define SEAT_STEP static double step_body
#define SEAT_STEP_KIND(kind) (timing_ns[2] = (kind))
#else
#define SEAT_STEP double seat_ctrl_step
#define SEAT_STEP_KIND(kind) ((void)0)
#endif

static int finite(seat_real v) {{
    return v == v && v - v == 0;  /* not NaN, not infinite (C99 isfinite without the macro's type rules) */
}}

/* The unconstrained optimum meets every row: force and slew bounds, both stroke rows. */
static int unconstrained_ok(const seat_real *u, const seat_real *gx0, seat_real u_prev_kn) {{
    int k, j;
    for (k = 0; k < NH; ++k) {{
        seat_real s = gx0[k];
        if (u[k] > U_MAX_KN + FEAS_UNC || u[k] < -U_MAX_KN - FEAS_UNC) return 0;
        if (HAS_SLEW) {{
            seat_real du = u[k] - (k == 0 ? u_prev_kn : u[k - 1]);
            if (du > SLEW_KN + FEAS_UNC || du < -SLEW_KN - FEAS_UNC) return 0;
        }}
        for (j = 0; j < NH; ++j) s += GU[k * NH + j] * u[j];
        /* rows: G U + Gx x0 <= 1 and -(G U + Gx x0) <= 1 (with e' = 0) */
        if (s > 1 + FEAS_UNC || -s > 1 + FEAS_UNC) return 0;
    }}
    return 1;
}}

/* The KKT check of the Python mpc-casadi: stationarity (relative) and primal feasibility. */
static int kkt_ok(const casadi_real *out) {{
    const casadi_real *z = out, *lam_a = out + NZ, *lam_x = out + NZ + NA, *g = out + 2 * NZ + NA;
    const casadi_real *lba = out + 3 * NZ + NA, *uba = out + 3 * NZ + 2 * NA;
    seat_real scale = 1, r, az;
    int i, j;
    for (i = 0; i < 2 * NZ + NA; ++i) if (!finite((seat_real)out[i])) return 0;  /* z, lam_a, lam_x */
    for (i = 0; i < NZ; ++i) if (fabs((double)g[i]) + 1 > scale) scale = (seat_real)fabs((double)g[i]) + 1;
    for (i = 0; i < NZ; ++i) {{
        r = g[i] + lam_x[i];
        for (j = 0; j < NZ; ++j) r += HQ[i * NZ + j] * z[j];
        for (j = 0; j < NA; ++j) r += AQ[j * NZ + i] * lam_a[j];
        if (fabs((double)r) > KKT_TOL * scale) return 0;
    }}
    for (j = 0; j < NA; ++j) {{
        az = 0;
        for (i = 0; i < NZ; ++i) az += AQ[j * NZ + i] * z[i];
        if (az > uba[j] + FEAS_TOL || az < lba[j] - FEAS_TOL) return 0;
    }}
    for (i = 0; i < NH; ++i) if (z[i] > UBX[i] + FEAS_TOL || z[i] < LBX[i] - FEAS_TOL) return 0;
    return z[NH] >= -FEAS_TOL;
}}

SEAT_STEP(const double y[SEAT_CTRL_NY]) {{
    seat_real x0[NX], innov[SEAT_CTRL_NY], gx0[NH], u_unc[NH], u_prev_kn = u_prev / KN, u, acc;
    casadi_real qp_x0[NX], qp_up;
    double yc[SEAT_CTRL_NY];
    int i, j, ok, faulted;
    /* y - offsets, a non-finite channel replaced by its last finite value (the NaN guard) */
    faulted = seat_guard_input(y, yc);
    /* Kalman measurement update: x0 = x_pred + L (y - Cm x_pred - Dm u_prev). */
    for (i = 0; i < SEAT_CTRL_NY; ++i) {{
        innov[i] = (seat_real)yc[i] - DM[i] * u_prev;
        for (j = 0; j < NX; ++j) innov[i] -= CM[i * NX + j] * x_pred[j];
    }}
    for (i = 0; i < NX; ++i) {{
        x0[i] = x_pred[i];
        /* a faulted step keeps the observer's prediction: no measurement reaches the state */
        for (j = 0; !faulted && j < SEAT_CTRL_NY; ++j) x0[i] += LK[i * SEAT_CTRL_NY + j] * innov[j];
    }}
    /* The unconstrained optimum, exact whenever it meets every row. */
    for (i = 0; i < NH; ++i) {{
        u_unc[i] = 0;
        gx0[i] = 0;
        for (j = 0; j < NX; ++j) {{
            u_unc[i] += KUNC[i * NX + j] * x0[j];
            gx0[i] += GX[i * NX + j] * x0[j];
        }}
    }}
    ok = unconstrained_ok(u_unc, gx0, u_prev_kn);
    if (ok) {{
        SEAT_STEP_KIND(0);
        for (i = 0; i < NH; ++i) plan[i] = u_unc[i];
        have_active = 0;
    }} else if (SEAT_CTRL_GUESS && guess_plan(x0, u_prev_kn, u_unc)) {{
        SEAT_STEP_KIND(1);
        guesses++;
    }} else {{
        SEAT_STEP_KIND(2);
        qp_runs++;
        for (i = 0; i < NX; ++i) qp_x0[i] = x0[i];
        qp_up = u_prev_kn;
        qp_arg[0] = qp_x0;
        qp_arg[1] = &qp_up;
        qp_res[0] = qp_out;
        ok = {_QP_NAME}(qp_arg, qp_res, qp_iw, qp_w, 0) == 0 && kkt_ok(qp_out);
        for (i = 0; ok && i < NH; ++i) ok = finite((seat_real)qp_out[i]);
        if (ok) {{
            for (i = 0; i < NH; ++i) plan[i] = (seat_real)qp_out[i];
            active_from_qp(qp_out);
        }} else {{
            /* the previous plan shifted by one step, its last move repeated */
            for (i = 0; i + 1 < NH; ++i) plan[i] = plan[i + 1];
            fallbacks++;
            have_active = 0;
        }}
    }}
    u = plan[0] * KN;
    if (HAS_SLEW) {{
        if (u < u_prev - SLEW_N) u = u_prev - SLEW_N;
        if (u > u_prev + SLEW_N) u = u_prev + SLEW_N;
    }}
    if (u < -U_MAX_N) u = -U_MAX_N;
    if (u > U_MAX_N) u = U_MAX_N;
{endstop_call}
    /* on a faulted step the last sound command, held then decaying (within the slew limit) */
    if (faulted) {{
        u = (seat_real)seat_guard_output(faulted, (double)u);
        if (HAS_SLEW) {{
            if (u < u_prev - SLEW_N) u = u_prev - SLEW_N;
            if (u > u_prev + SLEW_N) u = u_prev + SLEW_N;
        }}
    }} else {{
        (void)seat_guard_output(faulted, (double)u);
    }}
    /* time update from the filtered state and the applied force */
    for (i = 0; i < NX; ++i) {{
        acc = BD[i] * u;
        for (j = 0; j < NX; ++j) acc += AD[i * NX + j] * x0[j];
        x_pred[i] = acc;  /* x0 is a separate array, so x_pred can be overwritten in place */
    }}
    u_prev = u;
    return (double)u;
}}
"""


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
