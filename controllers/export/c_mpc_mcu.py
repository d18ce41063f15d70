"""An MPC that fits a seat's microcontroller (``--target mcu``): pre-stabilised, move-blocked, its own QP solver.

``workbench control export mpc-osqp --format c --precision single --target mcu`` writes this instead of
:mod:`controllers.export.c_mpc` (916 KB of code and 488 KB of static data with ``cc -Os``, most of it the
guessed-active-set tables (the 190 x 190 Gram matrix alone is 289 KB), CasADi's generated QP with its
matrices as constants (242 KB) and its work vector (253 KB), DAQP's static heap (223 KB); DAQP's code is
15 KB: docs/export.md, "The MPC on a microcontroller").  This one is 47 KB of code and 592 B of static
data in single precision.

The problem (all of it built here, once, from the controller's own condensed QP
:class:`controllers.mpc.CondensedQp`, so its cost, limits, slack and margin are the ones designed):

* **Pre-stabilised.**  The force is ``u_k = -K x_k + c_k`` with ``K`` the design's LQR gain (the first row
  of the condensed unconstrained plan ``Kx = -Huu^-1 Fx``): ``U = Kx X0 + Kc C`` with ``Kc = (I + Kbar Su)^-1``.
  The unconstrained optimum is ``C = 0``, i.e. exactly the LQR on the Kalman filter (the unconstrained
  law the full MPC has), whatever the blocking.
* **Blocked.**  ``C = T V``: ``c`` is held constant over blocks of steps (:data:`DEFAULT_BLOCKS`, 1, 1, 2,
  4, 8, ... steps), so the QP has ``nb + 1`` variables ``z = [V (kN), e']`` instead of ``N + 1``; the force
  rows of every step, the stroke rows of the steps :func:`stroke_steps_for` picks (every step up to 8,
  then every 4th: adjacent stroke rows inside a long block are nearly parallel, which single precision
  does not resolve) and ``e' >= 0``: one-sided rows ``A z <= b0 + Bx X0 + bu u_-1`` (171 at N = 63), plus
  ``2 N`` slew rows with a slew limit.
* **Solved** by a primal active-set method on the bound-constrained dual ``min 0.5 y'My + d'y, y >= 0``
  (``M = A H^-1 A' = Ab Ab'``, ``Ab = A L^-T``, ``H = L L'``): the step to the working set's minimiser,
  cut where a multiplier would turn negative (that row leaves), else the most violated row enters; a row
  linearly dependent on the working set enters by the dual partial step (the first row whose
  multiplier reaches zero leaves).  A KKT point of the convex QP is its exact solution.  Its start is
  the free point (only ``e' >= 0`` active) with last step's active rows shifted by one step
  (:attr:`McuQp.shift`); an infeasible working set, :data:`MAX_ITER` iterations or a non-finite plan
  falls back to the previous ``c`` plan shifted by one step (``u = -K x0 + c``: the LQR with the old
  correction).

:func:`mcu_qp` builds the problem (:class:`McuQp`, whose :meth:`McuQp.solve` is the same algorithm in numpy
double precision), :func:`mcu_c_sources` writes the C from ``templates/mpc_mcu.c.in``
(:func:`controllers.export.templates.render`), :func:`object_sizes` measures ``size`` of the objects.
"""

from __future__ import annotations

import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from workbench.errors import InputError
from workbench.simulation.interface import controller_name

from controllers.mpc import MpcController

from .c_common import GUARD_OPS, GUARD_OPS_PER_MEASUREMENT, HEADER_NAME, SOURCE_NAME, api_definitions, c_defines, \
    c_number, c_static_array, c_static_int_array, c_type, check_precision, endstop_ops, find_compiler, \
    guard_c, header_text, mpc_endstop_values
from .seat_json import check_seat_measurements
from .templates import render

__all__ = [
    "DEFAULT_BLOCKS",
    "MCU_MARK",
    "TARGETS",
    "McuMpc",
    "McuQp",
    "blocks_for",
    "check_target",
    "mcu_c_sources",
    "mcu_ops_per_step",
    "mcu_qp",
    "mcu_tables",
    "object_sizes",
    "stroke_steps_for",
]

#: The line of ``seat_controller.c`` that marks an MCU MPC export.
MCU_MARK = "#define SEAT_CTRL_MCU 1"
#: What ``--target`` takes: ``pc`` (the default: :mod:`controllers.export.c_mpc`) or ``mcu`` (this module).
TARGETS = ("pc", "mcu")
#: Block lengths of the correction ``c`` (steps) before the last block, which takes the rest of the horizon.
DEFAULT_BLOCKS = (1, 1, 2, 4, 8, 16)
#: Stroke rows on every step up to this one, then every STROKE_EVERY steps (:func:`stroke_steps_for`).
STROKE_DENSE = 8
STROKE_EVERY = 4
#: Iterations of the active-set solver before the step falls back.
MAX_ITER = 60
#: Tolerances per precision: row feasibility (rows in kN and in fractions of the stroke limit) and the
#: Cholesky pivot below which the working set is taken as linearly dependent (relative to its diagonal).
_TOL = {"double": dict(feas=1e-9, pivot=1e-12), "single": dict(feas=2e-5, pivot=1e-6)}


def check_target(target: str) -> str:
    """Return ``target`` if it is one of :data:`TARGETS`.

    Raises
    ------
    InputError
        One line naming ``--target`` and the choices.
    """
    if target not in TARGETS:
        raise InputError(f"--target must be one of {', '.join(TARGETS)}, got {target!r}")
    return target


def blocks_for(horizon: int, blocks=DEFAULT_BLOCKS) -> tuple[int, ...]:
    """Block lengths covering ``horizon`` steps: ``blocks`` while they fit, the rest as one last block.

    Parameters
    ----------
    horizon : int
        N, steps.
    blocks : sequence of int
        Leading block lengths (positive).

    Returns
    -------
    tuple of int
        Positive lengths summing to ``horizon``.
    """
    out, used = [], 0
    for b in blocks:
        b = int(b)
        if b < 1:
            raise InputError(f"MCU export: block length {b} is not a positive number of steps")
        if used + b >= horizon:
            break
        out.append(b)
        used += b
    out.append(horizon - used)
    return tuple(out)


@dataclass(frozen=True)
class McuQp:
    """The pre-stabilised, blocked QP: ``min 0.5 z'Hz + (qx X0 + q0)'z`` s.t. ``A z <= b0 + bx X0 + bu u_-1``."""

    blocks: tuple
    """Block lengths of ``c``, steps (sum N)."""
    h: np.ndarray
    """Hessian, (nz, nz), z = [V (kN), e']."""
    qx: np.ndarray
    """Linear term's state part, (nz, n) (zero to round-off: the LQR plan is the unconstrained optimum)."""
    q0: np.ndarray
    """Constant linear term (the slack's price)."""
    a: np.ndarray
    """One-sided rows, (m, nz)."""
    b0: np.ndarray
    bx: np.ndarray
    """(m, n)."""
    bu: np.ndarray
    """(m,): the last force's part (first slew rows only)."""
    kx: np.ndarray
    """U = kx X0 + ku V, kN: (N, n)."""
    ku: np.ndarray
    """(N, nb)."""
    slack_row: int
    """Index of ``-e' <= 0``."""
    n_steps: int
    """N.  Rows: force upper ``k`` and lower ``N + k`` (k = 0..N-1), ``e' >= 0`` at ``2N``, the stroke rows'
    upper then lower sides at the steps :attr:`stroke_steps`, then the slew rows' (if any)."""
    stroke_steps: np.ndarray
    """The steps (1..N) whose stroke is constrained (:func:`stroke_steps_for`)."""
    shift: np.ndarray
    """(m,): the row each row becomes one sample later, -1 when it leaves (the warm start)."""

    @property
    def nz(self) -> int:
        return self.h.shape[0]

    @property
    def m(self) -> int:
        return self.a.shape[0]

    def solve(self, x0, u_prev_kn: float = 0.0, tol: float = 1e-9, warm=(), tol_pivot: float = 1e-12):
        """The QP's solution by the C's active-set method, in numpy double precision.

        Returns
        -------
        ok : bool
        z : ndarray
            [V (kN), e'].
        active : ndarray of int
            The rows at their bound (positive multiplier).
        """
        x0 = np.asarray(x0, dtype=float)
        chol = np.linalg.cholesky(self.h)
        ab = np.linalg.solve(chol, self.a.T).T          # A L^-T
        zstar = -np.linalg.solve(self.h, self.qx @ x0 + self.q0)
        v = self.b0 + self.bx @ x0 + self.bu * u_prev_kn - self.a @ zstar
        y = np.zeros(self.m)
        work = ([self.slack_row] + [int(w) for w in warm if w != self.slack_row])[:self.nz]
        y_s = -v[self.slack_row] / (ab[self.slack_row] @ ab[self.slack_row])
        y[self.slack_row] = y_s
        v = v + ab @ (ab[self.slack_row] * y_s)
        for _ in range(MAX_ITER):
            f = np.array(work)
            mff = ab[f] @ ab[f].T
            chol_w, bad = _cholesky(mff, tol_pivot)
            if bad >= 0:
                # Row f[bad] depends on the rows before it: Ab_bad = Ab_<bad' c.  Along [-c, 1] the dual
                # objective moves by v_bad - c'v_<bad and v, z do not move: the partial step of a dual
                # active-set method (the row enters, the first row whose multiplier reaches 0 leaves).
                if y[f[bad]] != 0.0:
                    return False, zstar, f
                c = np.linalg.solve(chol_w[:bad, :bad].T, np.linalg.solve(chol_w[:bad, :bad], mff[:bad, bad]))
                g = v[f[bad]] - c @ v[f[:bad]]
                pos = np.flatnonzero(c > 0)
                if g >= 0 or pos.size == 0:
                    if g < 0:          # a violated row no multiplier can make room for: infeasible
                        return False, zstar, f
                    work.pop(bad)
                    continue
                ratios = y[f[pos]] / c[pos]
                k = int(np.argmin(ratios))
                step = ratios[k]
                y[f[:bad]] -= step * c
                y[f[bad]] = step
                y[f[pos[k]]] = 0.0
                work.pop(int(pos[k]))
                continue
            p = -np.linalg.solve(chol_w.T, np.linalg.solve(chol_w, v[f]))
            alpha, block = 1.0, -1
            for i in range(f.size):
                if p[i] < 0 and -y[f[i]] / p[i] < alpha:
                    alpha, block = -y[f[i]] / p[i], i
            y[f] += alpha * p
            v = v + alpha * (ab @ (ab[f].T @ p))
            if block >= 0:
                y[f[block]] = 0.0
                work.pop(block)
                continue
            free = np.ones(self.m, dtype=bool)
            free[f] = False
            j = int(np.argmin(np.where(free, v, np.inf)))
            if v[j] >= -tol:
                z = zstar - np.linalg.solve(chol.T, ab[f].T @ y[f])
                return True, z, f[y[f] > 0]
            if len(work) == self.nz + 1:
                return False, zstar, f
            work.append(j)
        return False, zstar, np.array(work)


def _cholesky(mat, tol_pivot):
    """Lower Cholesky factor of ``mat`` and the first row whose pivot is below ``tol_pivot`` times its
    diagonal (-1: none), as the C computes it."""
    n = mat.shape[0]
    chol = np.zeros_like(mat)
    for a in range(n):
        for b in range(a + 1):
            acc = mat[a, b] - chol[a, :b] @ chol[b, :b]
            if a == b:
                if not acc > tol_pivot * mat[a, a]:
                    return chol, a
                chol[a, a] = np.sqrt(acc)
            else:
                chol[a, b] = acc / chol[b, b]
    return chol, -1


def stroke_steps_for(horizon: int, every: int | None = None, dense: int | None = None) -> np.ndarray:
    """The steps whose stroke the MCU QP constrains: 1..``dense``, then every ``every``-th step, and N.

    Adjacent stroke rows inside one long block of the correction are nearly parallel (the Gram
    matrix of two of them reached a condition number of 6e4 at 2.5x EM1), which in single precision
    moved the first move by up to 1.5 N; a coarser grid in the tail keeps the rows apart.

    Parameters
    ----------
    horizon : int
        N, steps.
    every : int, optional
        Default :data:`STROKE_EVERY`; 1 constrains every step.
    dense : int, optional
        Default :data:`STROKE_DENSE`.

    Returns
    -------
    ndarray of int
    """
    every = STROKE_EVERY if every is None else int(every)
    dense = STROKE_DENSE if dense is None else int(dense)
    if every < 1:
        raise InputError(f"MCU export: stroke_every {every} is not a positive number of steps")
    steps = set(range(1, min(dense, horizon) + 1)) | set(range(dense, horizon + 1, every)) | {horizon}
    return np.array(sorted(steps), dtype=int)


def mcu_qp(controller: MpcController, blocks=DEFAULT_BLOCKS, stroke_every: int | None = None) -> McuQp:
    """The pre-stabilised, blocked QP of an MPC's condensed problem (module docstring).

    Parameters
    ----------
    controller : MpcController
        ``mpc-osqp`` or ``mpc-casadi``: its ``qp`` (cost, force bound, stroke rows, slack, slew).
    blocks : sequence of int
        Leading block lengths (:func:`blocks_for`).
    stroke_every : int, optional
        Stroke rows on every step up to :data:`STROKE_DENSE` steps, then on every this many
        (:func:`stroke_steps_for`; default :data:`STROKE_EVERY`).

    Returns
    -------
    McuQp
    """
    qp = controller.qp
    nz_full = qp.h.shape[0]
    N = nz_full - 1
    n = qp.fx.shape[1]
    huu, fx = qp.h[:N, :N], qp.fx[:N]
    lens = blocks_for(N, blocks)
    nb = len(lens)
    t = np.zeros((N, nb))
    t[np.arange(N), np.repeat(np.arange(nb), lens)] = 1.0
    # u_k = kfb x_k + c_k with kfb the LQR gain (the condensed plan's first row): U = Kx X0 + Kc C.
    kfb = -np.linalg.solve(huu, fx)[0]
    kbar = np.kron(np.eye(N), kfb[None, :])             # (N, N n) on X_0..X_{N-1}
    sx, su = qp.sx[:N * n], qp.su[:N * n]
    kc = np.linalg.inv(np.eye(N) - kbar @ su)
    kx = kc @ kbar @ sx
    ku = kc @ t
    nzm = nb + 1
    h = np.zeros((nzm, nzm))
    h[:nb, :nb] = ku.T @ huu @ ku
    h[:nb, :nb] = 0.5 * (h[:nb, :nb] + h[:nb, :nb].T)
    h[nb, nb] = qp.h[N, N]
    qx = np.zeros((nzm, n))
    qx[:nb] = ku.T @ (huu @ kx + fx)
    q0 = np.zeros(nzm)
    q0[nb] = qp.g0[N]
    z1 = np.zeros((N, 1))
    ss = stroke_steps_for(N, stroke_every)
    gk, gkx = (qp.g @ ku)[ss - 1], (qp.g @ kx + qp.gx)[ss - 1]    # stroke rows (steps ss) on V and X0
    ns = ss.size
    sc = qp.slack_coef * np.ones((ns, 1))
    rows = [np.hstack([ku, z1]), np.hstack([-ku, z1]), -np.eye(1, nzm, nb),
            np.hstack([gk, -sc]), np.hstack([-gk, -sc])]
    b0 = [np.full(N, qp.u_max), np.full(N, qp.u_max), [0.0], np.ones(ns), np.ones(ns)]
    bx = [-kx, kx, np.zeros((1, n)), -gkx, gkx]
    bu = [np.zeros(N), np.zeros(N), [0.0], np.zeros(ns), np.zeros(ns)]
    # The row a row becomes one sample later (its step k -> k - 1; a stroke row to the grid's step at
    # or before k - 1), -1 when it leaves (step 0, or no stroke row before it).
    steps_u = np.arange(N)
    shift = [np.where(steps_u > 0, steps_u - 1, -1), np.where(steps_u > 0, N + steps_u - 1, -1), [-1]]
    before = np.searchsorted(ss, ss - 1, side="right") - 1          # grid index of the last step <= k - 1
    for first in (2 * N + 1, 2 * N + 1 + ns):
        shift.append(np.where(before >= 0, first + before, -1))
    if qp.slew_max is not None:
        dif = np.eye(N) - np.eye(N, k=-1)
        e0 = np.eye(N, 1)[:, 0]
        rows += [np.hstack([dif @ ku, z1]), np.hstack([-dif @ ku, z1])]
        b0 += [np.full(N, qp.slew_max), np.full(N, qp.slew_max)]
        bx += [-dif @ kx, dif @ kx]
        bu += [e0, -e0]
        first = 2 * N + 1 + 2 * ns
        shift += [np.where(steps_u > 0, first + steps_u - 1, -1), np.where(steps_u > 0, first + N + steps_u - 1, -1)]
    return McuQp(lens, h, qx, q0, np.vstack(rows), np.concatenate(b0), np.vstack(bx), np.concatenate(bu),
                 kx, ku, 2 * N, N, ss, np.concatenate(shift).astype(int))


class McuMpc(MpcController):
    """The MCU export's law in Python (double precision): the controller's filter on :class:`McuQp`.

    Parameters
    ----------
    controller : MpcController
        Whose design, condensed QP and options it takes.
    blocks : sequence of int
        Leading block lengths (:func:`blocks_for`).
    stroke_every : int, optional
        The stroke rows' grid in the tail (:func:`stroke_steps_for`).

    Attributes
    ----------
    mcu : McuQp
    constrained_count : int
        Steps since :meth:`reset` on which the active-set solver ran.
    """

    def __init__(self, controller: MpcController, blocks=DEFAULT_BLOCKS, stroke_every: int | None = None):
        self.mcu = mcu_qp(controller, blocks, stroke_every)
        super().__init__(controller.design, controller.qp, controller.options, controller.name + "-mcu")

    def _reset_solver(self) -> None:
        self.constrained_count = 0
        self._active = np.zeros(0, dtype=int)

    def _solve(self, x0, u_prev_kn):
        q = self.mcu
        ok, z, active = q.solve(x0, u_prev_kn, warm=_shift_rows(self._active, q))
        if active.size > 1 or active[:1].tolist() != [q.slack_row]:
            self.constrained_count += 1
        self._active = active if ok else np.zeros(0, dtype=int)
        return ok, q.kx @ x0 + q.ku @ z[:-1]


def _shift_rows(active, q: McuQp):
    """Last step's active rows one sample later (:attr:`McuQp.shift`), the slack's row left out."""
    out = [int(q.shift[r]) for r in np.asarray(active, dtype=int) if r != q.slack_row and q.shift[r] >= 0]
    return np.array(list(dict.fromkeys(out)), dtype=int)


def mcu_tables(q: McuQp) -> dict[str, np.ndarray]:
    """The constants the C runs on, from :class:`McuQp` (double precision).

    ``AB = A L^-T`` (``H = L L'``), ``LTINV = L^-T``; the free point (only ``e' >= 0`` active, its
    multiplier ``y_s = YS_X x0 + YS_0``): ``z = ZF_X x0 + ZF_0`` and every row's distance to its bound
    ``v = VF_X x0 + VF_0 + VF_U u_-1`` (>= 0 when met).

    Returns
    -------
    dict of str to ndarray
    """
    chol = np.linalg.cholesky(q.h)
    ltinv = np.linalg.inv(chol).T
    ab = q.a @ ltinv
    zx, z0 = -np.linalg.solve(q.h, q.qx), -np.linalg.solve(q.h, q.q0)
    vx, v0, vu = q.bx - q.a @ zx, q.b0 - q.a @ z0, q.bu.astype(float)
    s = q.slack_row
    ms = ab @ ab[s]
    ys_x, ys_0 = -vx[s] / ms[s], -v0[s] / ms[s]
    hs = ltinv @ ab[s]
    return dict(AB=ab, LTINV=ltinv, ZF_X=zx - np.outer(hs, ys_x), ZF_0=z0 - hs * ys_0,
                VF_X=vx + np.outer(ms, ys_x), VF_0=v0 + ms * ys_0, VF_U=vu - ms * vu[s] / ms[s],
                YS_X=ys_x, YS_0=np.array(ys_0), KFB=q.kx[0])


def mcu_c_sources(controller, precision: str = "single", *, blocks=DEFAULT_BLOCKS,
                  stroke_every: int | None = None) -> dict[str, str]:
    """Self-contained C99 of an MPC for a microcontroller: ``seat_controller.h`` and ``seat_controller.c``.

    Parameters
    ----------
    controller : controllers.MpcController
        ``mpc-osqp`` or ``mpc-casadi``.
    precision : {"single", "double"}
        ``float`` arithmetic (the target's; the API takes and returns ``double`` either way).
    blocks : sequence of int
        Leading block lengths of the correction (:func:`blocks_for`).
    stroke_every : int, optional
        The stroke rows' grid in the tail (:func:`stroke_steps_for`).

    Returns
    -------
    dict of str to str

    Raises
    ------
    InputError
        Not an MPC, a bad precision, a measurement a seat does not have.
    """
    check_precision(precision)
    if not isinstance(controller, MpcController) or type(controller).__name__ == "CasadiNlpMpc":
        raise InputError(f"--target mcu: {controller_name(controller)!r} is not an mpc-osqp or "
                         f"mpc-casadi controller")
    check_seat_measurements(controller)
    data = controller.export_data()
    q = mcu_qp(controller, blocks, stroke_every)
    tab = mcu_tables(q)
    n = q.kx.shape[1]
    N = q.n_steps
    num = lambda v: c_number(v, precision)  # noqa: E731
    stiffening, endstop = mpc_endstop_values(data, precision)
    arrays = "".join([
        *(c_static_array(name, values, precision) for name, values in (
            ("AD", data.ad), ("BD", data.bd), ("LK", data.filter_gain), ("CM", data.cm), ("DM", data.dm),
            *((key, tab[key]) for key in ("KFB", "ZF_X", "ZF_0", "YS_X", "VF_X", "VF_0", "VF_U", "AB", "LTINV")))),
        c_static_int_array("BLOCK_OF", np.repeat(np.arange(len(q.blocks)), q.blocks)),
        c_static_int_array("SHIFT", q.shift),
        stiffening,
    ])
    slew = data.qp.slew_max
    tol = _TOL[precision]
    what = (f"{data.name}: an MPC for a microcontroller, {n} states, N = {N}, blocks "
            f"{'+'.join(map(str, q.blocks))}, {precision} precision")
    source = render(
        "mpc_mcu.c.in", WHAT=data.name, PRECISION=precision, BLOCKS="+".join(map(str, q.blocks)),
        NH=N, NZ=q.nz, NB=len(q.blocks), M=q.m, NX=n, REAL=c_type(precision), SLACK_ROW=q.slack_row,
        MAX_ITER=MAX_ITER, API=api_definitions(data.measurement_names, data.sample_time_s),
        GUARD=guard_c(data.sample_time_s), ARRAYS=arrays, **endstop, YS_0=num(tab["YS_0"]),
        U_MAX_N=num(data.force_limit_n), HAS_SLEW=0 if slew is None else 1,
        SLEW_N=num(0.0 if slew is None else data.slew_limit_n_per_step), FEAS_TOL=num(tol["feas"]),
        PIVOT_TOL=num(tol["pivot"]), SQRT="sqrtf" if precision == "single" else "sqrt")
    return {HEADER_NAME: header_text(data.measurement_names, data.sample_time_s, what=what,
                                     declarations=render("mpc_mcu_counters.h.in").splitlines()),
            SOURCE_NAME: source}


def object_sizes(sources: dict[str, str], flags=("-std=c99", "-Os")) -> dict[str, int]:
    """``size`` of an export's objects compiled with the machine's ``cc``: code and static data, bytes.

    Parameters
    ----------
    sources : dict of str to str
        File name -> text (``.c`` files are compiled, the rest written beside them).
    flags : sequence of str
        Compiler flags (the issue's ``-std=c99 -Os``).

    Returns
    -------
    dict
        ``text`` (code and read-only data: what goes to flash), ``data`` and ``bss`` (static RAM),
        ``ram`` = data + bss, summed over the objects.

    Raises
    ------
    InputError
        No compiler, or it failed.
    """
    cc = find_compiler()
    if cc is None:
        raise InputError("no C compiler found (set CC, or install cc/gcc/clang)")
    with tempfile.TemporaryDirectory() as tmp:
        objs = []
        for name, text in sources.items():
            Path(tmp, name).write_text(text, encoding="utf-8")
        for name in sorted(sources):
            if name.endswith(".c"):
                obj = str(Path(tmp, name[:-2] + ".o"))
                run = subprocess.run([cc, *flags, "-c", str(Path(tmp, name)), "-o", obj],
                                     capture_output=True, text=True)
                if run.returncode != 0:
                    raise InputError(f"C export: {cc} {' '.join(flags)} -c {name} failed: "
                                     f"{' | '.join(run.stderr.strip().splitlines()[:3])}")
                objs.append(obj)
        run = subprocess.run(["size", *objs], capture_output=True, text=True, check=True)
    total = dict(text=0, data=0, bss=0)
    for line in run.stdout.strip().splitlines()[1:]:
        text, data, bss = (int(v) for v in line.split()[:3])
        total["text"] += text
        total["data"] += data
        total["bss"] += bss
    total["ram"] = total["data"] + total["bss"]
    return total


def mcu_ops_per_step(sources: dict[str, str]) -> dict:
    """Worst-case floating-point operations of one ``seat_ctrl_step`` of the MCU MPC export, by counting.

    From the written ``#define`` lines (``NX`` states, ``SEAT_CTRL_NY`` measurements, ``NZ`` variables,
    ``M`` rows, ``MAX_ITER``); adds, subtractions, multiplications, divisions, comparisons and square
    roots count 1 each:

    * always: the end-stop guard (:func:`controllers.export.c_common.endstop_ops`), the NaN guard
      ``4 ny + 2``, the Kalman update ``ny (2 nx + 2) + 2 nx ny``, the free point
      ``2 NZ nx`` and every row's distance ``M (2 nx + 3)``, the first move ``2 nx + 2``, the finite
      checks ``NZ + 1``, the clipping 8 and the time update ``nx (2 nx + 2)``;
    * per solver iteration, with ``W = NZ + 1`` rows (the most the working set holds): the Gram
      entries and their Cholesky ``W (W + 1) (NZ + 1) + 2 W NZ + W (W^2 - 1) / 3``, two triangular
      solves ``2 W (W + 1)``, the ratio test ``3 W``, ``w = Ab_W' p`` ``NZ (2 W + 1)``, the
      multipliers ``2 W``, every row's distance ``2 M NZ``, ``z`` ``NZ (NZ + 1)`` and the most violated
      row ``M`` (a dependent row's partial step costs less);
    * the worst case: :data:`MAX_ITER` iterations (none of the measured runs came near it).

    Parameters
    ----------
    sources : dict of str to str
        :func:`mcu_c_sources`.

    Returns
    -------
    dict
        ``ops_per_step`` (the worst case), ``unconstrained`` (no row active), ``per_iteration``.
    """
    d = c_defines(sources)
    nx, ny, nz, m, iters = d["NX"], d["SEAT_CTRL_NY"], d["NZ"], d["M"], d["MAX_ITER"]
    w = nz + 1
    always = (endstop_ops(sources) + GUARD_OPS_PER_MEASUREMENT * ny + GUARD_OPS + ny * (2 * nx + 2) + 2 * nx * ny + 2 * nz * nx
              + m * (2 * nx + 3) + 2 * nx + 2 + nz + 1 + 8 + nx * (2 * nx + 2))
    per_iteration = (w * (w + 1) * (nz + 1) + 2 * w * nz + w * (w * w - 1) // 3 + 2 * w * (w + 1) + 3 * w
                     + nz * (2 * w + 1) + 2 * w + 2 * m * nz + nz * (nz + 1) + m)
    return {"ops_per_step": always + iters * per_iteration, "unconstrained": always,
            "per_iteration": per_iteration}
