"""MPC solved directly with OSQP: matrices set up once, vectors per step, warm start.

The problem is :mod:`controllers.mpc`'s condensed QP ``min 0.5 z'Hz + q'z``,
``l <= A z <= u`` with ``z = [U (kN), e']``.  Per step:

1. **The unconstrained optimum first.**  ``U* = -Huu^-1 q_U`` with ``e' = 0``
   is the exact solution whenever it satisfies every row (the only active row
   is then ``e' >= 0``, whose multiplier is the slack's positive price): a KKT
   point of a convex QP.  Every row's distance to its bounds at that point is
   affine in the state, so the check is one matrix-vector product.  These
   steps are exact (first move = the LQR's to round-off); OSQP is not called.
2. **Then reduced KKT solves on a guessed active set.**  The guess is the
   last step's active set shifted by one step (the constraints move one step
   earlier each sample), then (and after a free step, only) ``e' >= 0`` with
   the row the free plan violates most.  With the rows ``W`` at their bounds
   the minimiser is ``z = z* - H^-1 A_W' y_W``, ``(A H^-1 A')_WW y_W = A_W z*
   - b_W`` (the Gram matrix ``A H^-1 A'`` is built once; ``W`` has a few
   rows, solved by LAPACK's Cholesky).  When every row is met (1e-9) and the
   multipliers have the right signs (1e-9), it is the QP's solution to
   round-off.  Otherwise the guess is repaired, the row with the most
   wrong-signed multiplier leaving or else the most violated row entering, at
   most ``_REPAIRS`` = 6 times from each start.  On the closed loop the stroke
   limit binds on one or two stages that slide one step earlier per sample
   (sometimes two), which the shifted guess or a repair or two finds.
   Measured on 12 s closed-loop runs (seed 7, 100 Hz, N = 25): at 2x EM1 all
   321 constrained steps, at 3x EM1 all 629, at 3x EM1 with a 20 kN/s slew
   limit 622 of 630 were answered here (OSQP was left 0, 0 and 8 steps; with
   the slew rows the guesses are more often linearly dependent).  With 0 / 1
   / 2 / 6 repairs OSQP was left 45 / 6 / 0 / 0 of the 321 at 2x EM1, and
   205 / 63 / 25 / 8 of the 630 with the slew limit.
3. **Otherwise OSQP, on a unit Hessian.**  With ``H = L L'`` (Cholesky, once)
   OSQP solves in ``w = L' z``: ``0.5 w'w + (L^-1 q)'w``, rows ``A L^-T``
   (cond(H) ~ 1e4 in kN becomes 1, which makes the polishing step's reduced
   KKT systems well conditioned: polishing succeeded on 95 % of the
   constrained steps at 2x EM1, against 91 % in ``z``).  The warm start is the
   previous plan and duals shifted by one step.  ADMM runs to ``eps`` = 1e-3,
   then polishes.
4. **Checked.**  The polished point's KKT conditions (stationarity 1e-6
   relative, feasibility 1e-5, dual signs) are checked; polishing now and
   then lands on a wrong active set and still reports success.  On failure
   the active set OSQP's multipliers point at goes through step 2's solve and
   repairs; if that does not verify either, the ADMM continues from its
   iterate to ``eps_refine`` = 1e-5 without polishing (~0.4 N of DAQP's
   answer).  If that ADMM stops short of "solved" (its iteration cap: one state
   of the 100 Hz EM1 x4 test run with the still-floor forecast needs ~3500
   iterations), its last multipliers' active set goes through step 2's solve
   and repairs once more before the step is given up.

Measured with ``benchmarks/bench_mpc.py --skip-peers`` (1200 steps at 2x EM1,
100 Hz, N = 25) on the shared 2-core machine at load average 5-7, thread CPU
per step, against the OSQP-only version (every constrained step through
OSQP) in the same minute: median 0.06-0.07 -> 0.008-0.016 ms, p99 1.9 ->
0.14-0.22 ms (wall p99 2.1-6.1 -> 0.13-0.29 ms); at 3x EM1 median 0.33 ->
0.055 ms, p99 1.8 -> 0.23 ms; at 500 Hz (N = 125) p99 83 -> 0.25 ms.  A step
on which neither OSQP nor that last active set answers falls back
(:mod:`controllers.mpc`).
"""

from __future__ import annotations

import numpy as np
import osqp
import scipy.linalg as sla
import scipy.sparse as sp

from workbench.validation import number_in_interval

from .base import OptionSpec, declare_options
from .mpc import DEFAULT_RATE_HZ, MPC_OPTION_NAMES, MPC_OPTION_SPECS, attach_guards, mpc_design
from .mpc_active_set import ActiveSetMpc

__all__ = [
    "OsqpMpc",
    "design_mpc_osqp",
]



class OsqpMpc(ActiveSetMpc):
    """:class:`~controllers.mpc.MpcController` on OSQP.

    Parameters
    ----------
    design, qp, options
        From :func:`controllers.mpc.mpc_design`.
    eps : float
        OSQP absolute and relative tolerance before polishing (unit-Hessian problem).
    eps_refine : float
        Tolerance of the continuation run when the polished point fails the KKT check.
    unit_hessian : bool
        Solve in ``w = L' z`` (default).  ``False`` solves in ``z``: a sparser
        KKT matrix, so ~15 % less median time, but polishing fails more often
        (64 against 41 continuations on 650 constrained steps at 2x EM1) and
        first moves land up to 2.2 N off DAQP's (0.38 N in ``w``).
    active_set_guess : bool
        Try reduced KKT solves on a guessed active set before OSQP, and on
        OSQP's active set when its polished point fails the check (default).
        ``False``: OSQP on every constrained step (the unconstrained shortcut
        stays), for comparing the OSQP variants.
    name : str

    Attributes
    ----------
    osqp_count : int
        Steps since :meth:`reset` that needed OSQP (no guessed active set verified).
    active_set_count : int
        Constrained steps answered by a reduced KKT solve on a guessed active set, without OSQP.
    refine_count : int
        Of the OSQP steps, those whose polished point failed the KKT check and whose
        active set did not verify either (continued to ``eps_refine``).
    """

    def __init__(self, design, qp, options, *, eps: float = 1e-3, eps_refine: float = 1e-5,
                 unit_hessian: bool = True, active_set_guess: bool = True, name: str = "mpc-osqp"):
        nz = qp.h.shape[0]
        self._active_set_init(qp, active_set_guess)
        if unit_hessian:
            chol = np.linalg.cholesky(qp.h)                   # H = L L'
            self._ltinv = sla.solve_triangular(chol, np.eye(nz), lower=True).T   # z = L^-T w
            self._chol_t = chol.T                             # w = L' z
            self._pw = np.eye(nz)
        else:
            self._ltinv = self._chol_t = np.eye(nz)
            self._pw = qp.h
        self._aw = self._a @ self._ltinv
        self._qw_x = self._ltinv.T @ qp.fx                    # T' q = (T' Fx) X0 + T' g0
        self._qw_0 = self._ltinv.T @ qp.g0
        self._eps = eps
        self._eps_refine = eps_refine
        super().__init__(design, qp, options, name)

    def _bounds(self, x0: np.ndarray, u_prev_kn: float):
        """OSQP's l and u at this step."""
        qp = self.qp
        N = qp.h.shape[0] - 1
        gx0 = qp.gx @ x0
        lo, hi = self._lo0.copy(), self._hi0.copy()
        hi[N + 1:2 * N + 1] -= gx0
        hi[2 * N + 1:3 * N + 1] += gx0
        if qp.slew_max is not None:
            lo[3 * N + 1] += u_prev_kn
            hi[3 * N + 1] += u_prev_kn
        return lo, hi

    def reset(self) -> None:
        """As :meth:`MpcController.reset`; also zero the counters."""
        self.osqp_count = 0
        self.refine_count = 0
        super().reset()

    def _reset_solver(self) -> None:
        qp = self.qp
        l, u = self._bounds(np.zeros(qp.fx.shape[1]), 0.0)
        self._solver = osqp.OSQP()
        self._solver.setup(sp.triu(sp.csc_matrix(self._pw), format="csc"), self._qw_0.copy(), sp.csc_matrix(self._aw), l, u,
                           verbose=False, warm_starting=True, polishing=True, eps_abs=self._eps, eps_rel=self._eps,
                           max_iter=4000, delta=1e-8, polish_refine_iter=10, check_termination=10)

    def _warm_start(self, x0) -> None:
        """Previous plan and duals shifted by one step, or this step's unconstrained plan after a free step."""
        if self._last is None:
            z = np.append(self._k_free @ x0, 0.0)
            self._solver.warm_start(x=self._chol_t @ z, y=np.zeros(self._a.shape[0]))
            return
        zp, yp = self._last
        N = self.qp.h.shape[0] - 1
        zs = np.concatenate([zp[1:N], zp[N - 1:N], zp[N:]])
        self._solver.warm_start(x=self._chol_t @ zs, y=yp[self._shift])

    def _solve(self, x0, u_prev_kn):
        # 1., 2. The shortcut and the guessed active sets (controllers.mpc_active_set).
        plan, v_unc = self._guessed(x0, u_prev_kn)
        if plan is not None:
            return True, plan
        # 3. OSQP.
        l, u = self._bounds(x0, u_prev_kn)
        self.osqp_count += 1
        qw = self._qw_x @ x0 + self._qw_0
        self._solver.update(q=qw, l=l, u=u)
        self._warm_start(x0)
        res = self._solver.solve(raise_error=False)
        solved = res.info.status_val == osqp.SolverStatus.OSQP_SOLVED and res.x is not None
        if solved and not (res.info.status_polish == 1 and self._kkt_ok(res.x, res.y, qw, l, u)):
            # The active set OSQP's multipliers point at, solved exactly.
            hit = None if not self._active_set_guess else self._active_set_search(
                self._active_idx(np.asarray(res.y, dtype=float)), v_unc)
            if hit is not None:
                return True, self._accept(x0, *hit)
            self.refine_count += 1
            # Continue from the iterate: first polish again at 10x the tolerance (cheap,
            # usually enough), then ADMM alone to eps_refine.
            for tol, polish in ((0.1 * self._eps, True), (self._eps_refine, False)):
                self._solver.update_settings(eps_abs=tol, eps_rel=tol, polishing=polish)
                res = self._solver.solve(raise_error=False)
                solved = res.info.status_val == osqp.SolverStatus.OSQP_SOLVED and res.x is not None
                if not polish or (solved and res.info.status_polish == 1 and self._kkt_ok(res.x, res.y, qw, l, u)):
                    break
            self._solver.update_settings(eps_abs=self._eps, eps_rel=self._eps, polishing=True)
        if not solved:
            # OSQP stopped short (max_iter: 'solved inaccurate' on a QP that needs ~3500 ADMM
            # iterations at eps_refine; measured on test_controllers_mpc's 100 Hz EM1 x4 run with
            # the still-floor forecast): its multipliers still name the active set, which the
            # reduced KKT solve then verifies exactly, as after a failed polish above.
            y = None if res.y is None else np.asarray(res.y, dtype=float)
            hit = None if (not self._active_set_guess or y is None or not np.all(np.isfinite(y))) else \
                self._active_set_search(self._active_idx(y), v_unc)
            if hit is not None:
                return True, self._accept(x0, *hit)
            self._last = self._mask = None
            return False, np.full(self.qp.h.shape[0] - 1, np.nan)
        zz = np.asarray(self._ltinv @ res.x, dtype=float)
        self._remember(zz, np.asarray(res.y, dtype=float))
        return True, zz[:-1]

    def _kkt_ok(self, w, y, qw, l, u, tol: float = 1e-6, feas_tol: float = 1e-5) -> bool:
        """Stationarity, feasibility and dual signs of a polished point (``w`` space)."""
        if y is None or not (np.all(np.isfinite(w)) and np.all(np.isfinite(y))):
            return False
        scale = 1.0 + np.abs(qw).max()
        if np.abs(self._pw @ w + qw + y @ self._aw).max() > tol * scale:
            return False
        az = self._aw @ w
        if np.any(az > u + feas_tol) or np.any(az < l - feas_tol):
            return False
        ytol = tol * scale
        return bool(np.all((y <= ytol) | (np.abs(az - u) <= feas_tol))
                    and np.all((y >= -ytol) | (np.abs(az - l) <= feas_tol)))


@declare_options("mpc-osqp", MPC_OPTION_NAMES + ("eps", "eps_refine"), default_rate_hz=DEFAULT_RATE_HZ,
                 specs={**MPC_OPTION_SPECS, "eps": OptionSpec("float", 1e-8, 1e-1, "log"),
                        "eps_refine": OptionSpec("float", 1e-10, 1e-2, "log")}, falls_back=True)
def design_mpc_osqp(context, **options) -> OsqpMpc:
    """Factory of the ``mpc-osqp`` entry point.

    Parameters
    ----------
    context : workbench.seat.design_context.DesignContext
    **options
        The MPC options (``stroke_weight``, ``force_weight``,
        ``stroke_rms_target_m``, ``horizon``, ``slew_limit_n_per_s``,
        ``stroke_penalty``, ``stroke_margin``, sensor noise levels), ``eps``
        (OSQP tolerance before polishing, default 1e-3) and ``eps_refine``
        (tolerance of the continuation after a failed KKT check, default 1e-5).

    Returns
    -------
    OsqpMpc
    """
    design, qp, mo, rest = mpc_design(context, options, "mpc-osqp", extra=("eps", "eps_refine"))
    eps, eps_refine = (number_in_interval("controller 'mpc-osqp'", name, rest.get(name, default), 0.0, 1.0,
                                          closed_high=False, kind="option")
                       for name, default in (("eps", 1e-3), ("eps_refine", 1e-5)))
    return attach_guards(OsqpMpc(design, qp, mo, eps=eps, eps_refine=eps_refine), options, "mpc-osqp", context)
