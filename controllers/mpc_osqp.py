"""MPC solved directly with OSQP: matrices set up once, vectors per step, warm start.

The problem is :mod:`controllers.mpc`'s condensed QP.  OSQP takes every
constraint as a row of ``l <= A z <= u``: the force bounds and the slack's
sign as identity rows (fixed), the two stroke rows per step and the slew rows;
only ``q = Fx X0 + g0`` and the stroke/slew bounds change per step, so
``update(q, l, u)`` is all a step costs.  Polishing is on: with the default
tolerances it makes the active-set solution exact (the unconstrained first
move equals the LQR's to ~1e-12) at a small extra cost per step.  The
tolerance is OSQP's default 1e-3 because polishing then finishes the job:
tighter tolerances only add ADMM iterations (1e-5: twice the median time and
50 of 1000 states at 3x EM1 hitting the iteration limit).  When polishing fails
(24 % of those states, where it returns the 1e-3 ADMM point, up to 50 N off
DAQP's exact answer) a second pass continues from the same iterate at 1e-6
and polishes again (first at 1e-4, then at ``eps_refine`` if the KKT check
still fails).  That pass is what the p99 solve time pays for: on 1000
closed-loop states at 2x EM1 (thread CPU time) 9 % of the steps need it; the
p99 is ~3 ms with the 1e-4 then 1e-6 passes (first moves within 0.06 N of
DAQP), ~6 ms going straight to 1e-6, 0.9 ms stopping at 1e-4 without the
check (but 18 states more than 2 N off, up to 42 N).  Correct first.  A step on which
OSQP does not report "solved" falls back (:mod:`controllers.mpc`).
"""

from __future__ import annotations

import numpy as np
import osqp
import scipy.sparse as sp

from workbench.errors import InputError

from .mpc import MpcController, mpc_design

__all__ = [
    "OsqpMpc",
    "design_mpc_osqp",
]

_INF = 1e30


class OsqpMpc(MpcController):
    """:class:`~controllers.mpc.MpcController` on OSQP.

    Parameters
    ----------
    design, qp, options
        From :func:`controllers.mpc.mpc_design`.
    eps : float
        OSQP absolute and relative tolerance.
    eps_refine : float
        Tolerance of the second ADMM pass run when polishing fails.
    polish : bool
        OSQP solution polishing.

    Attributes
    ----------
    refine_count : int
        Solves that needed the second pass (since construction).
    """

    def __init__(self, design, qp, options, *, eps: float = 1e-3, eps_refine: float = 1e-6, polish: bool = True,
                 name: str = "mpc-osqp"):
        nz = qp.h.shape[0]
        N = nz - 1
        rows = [sp.hstack([sp.eye(N), sp.csc_matrix((N, 1))]),          # force bounds
                sp.csc_matrix(([1.0], ([0], [N])), shape=(1, nz)),     # e >= 0
                sp.hstack([sp.csc_matrix(qp.g), -qp.slack_coef * np.ones((N, 1))]),   # G U - e'/kappa <= 1 - Gx X0
                sp.hstack([sp.csc_matrix(-qp.g), -qp.slack_coef * np.ones((N, 1))])]  # -G U - e'/kappa <= 1 + Gx X0
        if qp.slew_max is not None:
            dmat = sp.eye(N) - sp.eye(N, k=-1)
            rows.append(sp.hstack([dmat, sp.csc_matrix((N, 1))]))
        self._a = sp.vstack(rows, format="csc")
        self._a_dense = self._a.toarray()  # dense products are 10x faster than scipy.sparse's at this size
        self._n_fixed = N + 1
        self._eps = eps
        self._eps_refine = eps_refine
        self._refine_steps = tuple(t for t in (1e-4,) if eps_refine < t < eps) + (eps_refine,)
        self.refine_count = 0
        self._polish = polish
        self._p = sp.triu(sp.csc_matrix(qp.h), format="csc")
        self._p_full = qp.h
        super().__init__(design, qp, options, name)

    def _bounds(self, x0: np.ndarray, u_prev_kn: float):
        qp = self.qp
        N = qp.h.shape[0] - 1
        if not hasattr(self, "_lo0"):
            # the fixed parts of l and u, built once
            lo = [-qp.u_max * np.ones(N), [0.0], -_INF * np.ones(2 * N)]
            hi = [qp.u_max * np.ones(N), [_INF], np.ones(N), np.ones(N)]
            if qp.slew_max is not None:
                lo.append(-np.full(N, qp.slew_max))
                hi.append(np.full(N, qp.slew_max))
            self._lo0, self._hi0 = np.concatenate(lo), np.concatenate(hi)
        gx0 = qp.gx @ x0
        lo, hi = self._lo0.copy(), self._hi0.copy()
        hi[N + 1:2 * N + 1] -= gx0
        hi[2 * N + 1:3 * N + 1] += gx0
        if qp.slew_max is not None:
            lo[3 * N + 1] += u_prev_kn
            hi[3 * N + 1] += u_prev_kn
        return lo, hi

    def _reset_solver(self) -> None:
        qp = self.qp
        l, u = self._bounds(np.zeros(qp.fx.shape[1]), 0.0)
        self._solver = osqp.OSQP()
        self._solver.setup(self._p, qp.g0.copy(), self._a, l, u, verbose=False, warm_starting=True,
                           polishing=self._polish, eps_abs=self._eps, eps_rel=self._eps, max_iter=4000)

    def _solve(self, x0, u_prev_kn):
        q = self.qp.fx @ x0 + self.qp.g0
        l, u = self._bounds(x0, u_prev_kn)
        self._solver.update(q=q, l=l, u=u)
        res = self._solver.solve(raise_error=False)
        if res.info.status_val == osqp.SolverStatus.OSQP_SOLVED and (
                res.info.status_polish != 1 or not self._kkt_ok(res.x, res.y, q, l, u)):
            # Polishing failed (the answer is only ADMM-accurate, tens of N off) or
            # settled on a wrong active set: continue from the same iterate at a tighter
            # tolerance and polish again, first at 1e-4 (cheap, usually enough), then
            # at eps_refine if the KKT check still fails.
            self.refine_count += 1
            for tol in self._refine_steps:
                self._solver.update_settings(eps_abs=tol, eps_rel=tol)
                res = self._solver.solve(raise_error=False)
                if (res.info.status_val == osqp.SolverStatus.OSQP_SOLVED and res.info.status_polish == 1
                        and self._kkt_ok(res.x, res.y, q, l, u)):
                    break
            self._solver.update_settings(eps_abs=self._eps, eps_rel=self._eps)
        ok = res.info.status_val == osqp.SolverStatus.OSQP_SOLVED
        x = res.x
        if not ok or x is None:
            return False, np.full(self.qp.h.shape[0] - 1, np.nan)
        return True, np.asarray(x[:-1], dtype=float)


    def _kkt_ok(self, z, y, q, l, u, tol: float = 1e-6) -> bool:
        """Stationarity, feasibility and dual signs of a polished point.

        Warm-started from a different problem, polishing now and then (7 of
        4000 hard-case states) settles on a wrong active set and still reports
        success: stationary for that set, but with a multiplier of the wrong
        sign on an inactive row."""
        if z is None or y is None or not (np.all(np.isfinite(z)) and np.all(np.isfinite(y))):
            return False
        scale = 1.0 + np.abs(q).max()
        az = self._a_dense @ z
        if np.abs(self._p_full @ z + q + y @ self._a_dense).max() > tol * scale:
            return False
        if np.any(az > u + 1e-5) or np.any(az < l - 1e-5):
            return False
        ytol = tol * scale
        upper_ok = np.all((y <= ytol) | (np.abs(az - u) <= 1e-5))
        lower_ok = np.all((y >= -ytol) | (np.abs(az - l) <= 1e-5))
        return bool(upper_ok and lower_ok)


def design_mpc_osqp(context, **options) -> OsqpMpc:
    """Factory of the ``mpc-osqp`` entry point.

    Parameters
    ----------
    context : workbench.seat.design_context.DesignContext
    **options
        The MPC options (``stroke_weight``, ``force_weight``,
        ``stroke_rms_target_m``, ``horizon``, ``slew_limit_n_per_s``,
        ``stroke_penalty``, ``stroke_margin``, sensor noise levels), ``eps``
        (OSQP tolerance, default 1e-3) and ``eps_refine`` (tolerance of the
        second pass, default 1e-6).

    Returns
    -------
    OsqpMpc
    """
    design, qp, mo, rest = mpc_design(context, options, "mpc-osqp", extra=("eps", "eps_refine"))
    eps = rest.get("eps", 1e-3)
    eps_refine = rest.get("eps_refine", 1e-6)
    for name, v in (("eps", eps), ("eps_refine", eps_refine)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (0 < v < 1):
            raise InputError(f"controller 'mpc-osqp': option {name} must be in (0, 1), got {v!r}")
    return OsqpMpc(design, qp, mo, eps=float(eps), eps_refine=float(eps_refine))
