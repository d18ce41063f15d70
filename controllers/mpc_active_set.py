"""The QP steps every force MPC takes before its solver: the unconstrained shortcut and a guessed active set.

:class:`ActiveSetMpc` holds the condensed QP (:mod:`controllers.mpc`) as ``l <= A z <= u`` with
``A = [I 0; e_N'; G -c; -G -c; slew]`` (force bounds, ``e' >= 0``, both stroke rows, the slew rows) and
answers a step without a solver where it can (:meth:`ActiveSetMpc._guessed`):

1. **The unconstrained optimum.**  ``U* = -Huu^-1 q_U`` with ``e' = 0`` is the exact solution whenever it
   meets every row (the only active row is then ``e' >= 0``, whose multiplier is the slack's positive
   price): a KKT point of a convex QP.  Every row's distance to its bounds there is affine in the state:
   one matrix-vector product checks it, and the first move is the LQR's to round-off.
2. **Reduced KKT solves on a guessed active set**: the last step's active set shifted by one step, then
   ``e' >= 0`` with the row the free plan violates most; with the rows ``W`` at their bounds the minimiser
   is ``z = z* - H^-1 A_W' y_W``, ``(A H^-1 A')_WW y_W = A_W z* - b_W`` (the Gram matrix built once, ``W``
   a few rows, LAPACK's Cholesky).  When every row is met (1e-9) and the multipliers have the right signs
   (1e-9), it is the QP's solution to round-off; otherwise the guess is repaired at most ``_REPAIRS``
   times.

Step 1 with the Kalman update, the clips, the guard and the prediction runs compiled
(:mod:`controllers.mpc_kernel`, :attr:`ActiveSetMpc.fast_path`): one call per sample, and on a truth
whole blocks of samples (:meth:`ActiveSetMpc.truth_block`); a sample it does not answer takes the Python
step, from the same state.

Only then does the family's own solver run: OSQP (:class:`controllers.mpc_osqp.OsqpMpc`, whose docstring
has the measurements) or a CasADi ``conic`` solver (:class:`controllers.mpc_casadi.CasadiQpMpc`); the
solver's multipliers, in this row order, give the next step's guess (:meth:`ActiveSetMpc._remember`).
The PC C export (:mod:`controllers.export.c_mpc`) runs the same two steps before its DAQP call, from the
tables built here.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.linalg.lapack import dposv as _posv

from . import mpc_kernel
from .mpc import ActiveSetTables, MpcController

__all__ = [
    "ActiveSetMpc",
]

_INF = 1e30
#: Feasibility tolerance of the shortcut and of the active-set solves, on rows in kN and in
#: fractions of the stroke limit.
_FEAS_TOL = 1e-9
#: Sign tolerance of a guessed active set's multipliers (normalised cost; the slack's price is 10).
_DUAL_TOL = 1e-9
#: An OSQP multiplier beyond this marks its row active for the next step's guess.
_ACTIVE_Y = 1e-6
#: Repairs of a guessed active set before OSQP is called (measured in the module docstring).
_REPAIRS = 6


class ActiveSetMpc(MpcController):
    """:class:`~controllers.mpc.MpcController` that tries the shortcut and a guessed active set first.

    Subclasses call :meth:`_active_set_init` before :class:`~controllers.mpc.MpcController`'s
    ``__init__`` and :meth:`_guessed` at the start of their ``_solve``.

    Attributes
    ----------
    active_set_count : int
        Constrained steps since :meth:`reset` answered by a reduced KKT solve on a guessed active set.
    fast_path : bool
        Step 1 (the unconstrained optimum), the clips, the guard and the filter in one compiled call
        (:mod:`controllers.mpc_kernel`), and on a truth whole blocks of such samples
        (:meth:`truth_block`); the Python step (:meth:`controllers.mpc.MpcController.step`) runs
        where it does not answer.  ``False``: the Python step on every sample (the reference the tests
        compare the compiled one with).  An instance whose ``_solve`` was replaced (the tests' recording
        and failing solvers) always takes the Python step.  On the compiled step ``solve_times_s`` holds
        the compiled call's time; :meth:`truth_block`'s samples are not timed.
    """

    fast_path = True

    def _active_set_init(self, qp, active_set_guess: bool = True) -> None:
        """Build ``A`` and the reduced KKT solve's matrices of ``qp`` (once)."""
        nz = qp.h.shape[0]
        N = nz - 1
        rows = [np.hstack([np.eye(N), np.zeros((N, 1))]),                    # force bounds
                np.eye(1, nz, N),                                            # e' >= 0
                np.hstack([qp.g, -qp.slack_coef * np.ones((N, 1))]),        # G U - e'/kappa <= 1 - Gx X0
                np.hstack([-qp.g, -qp.slack_coef * np.ones((N, 1))])]       # -G U - e'/kappa <= 1 + Gx X0
        if qp.slew_max is not None:
            rows.append(np.hstack([np.eye(N) - np.eye(N, k=-1), np.zeros((N, 1))]))
        self._a = np.vstack(rows)
        self._active_set_guess = bool(active_set_guess)
        self._blocks = [0, N + 1, 2 * N + 1] + ([3 * N + 1] if qp.slew_max is not None else [])
        self._reduced_kkt_setup(qp)
        # The unconstrained optimum of U (e' = 0 there): U* = -Huu^-1 Fx_U X0.
        self._k_free = self._z_x[:N]

    def reset(self) -> None:
        """As :meth:`MpcController.reset`; also forget the active set and zero ``active_set_count``."""
        self.active_set_count = 0
        self._last = None
        self._mask = None
        super().reset()

    def set_guard(self, guard) -> None:
        """As :meth:`MpcController.set_guard`; the compiled step's tables are rebuilt with the guard."""
        super().set_guard(guard)
        self._kernel = None

    def _kernel_tables(self):
        """``(table, layout, plan, scratch)`` of :mod:`controllers.mpc_kernel`: the fixed matrices packed once
        (for the guard attached now), the plan buffer and the work space."""
        qp = self.qp
        n, ny, N = self._ad.shape[0], self._cm.shape[0], qp.h.shape[0] - 1
        g = self.guard
        scalars = [self._u_max_n, np.inf if self._slew_n is None else self._slew_n,
                   0.0 if g is None else g._alpha, 0.0 if g is None else g.params.sample_time_s,
                   -1.0 if g is None else float(g.floor_index)]
        stiff = None if g is None else self.stiffening_gain
        blocks = [self._cm.T, self._dm, self._l.T, self._vf_x.T, self._vf_0, self._k_free.T, self._ad.T, self._bd,
                  np.array(scalars), np.zeros(0) if g is None else g._arguments,
                  np.zeros(0) if stiff is None else stiff]  # matrices column by column
        offsets = np.cumsum([0] + [b.size for b in blocks])[:-1]
        if stiff is None:
            offsets[-1] = -1
        slew = (-1, -1) if self._v_slew is None else self._v_slew
        layout = np.array([n, ny, N, self._vf_x.shape[0], *slew, -1 if g is None else g.stroke_index, *offsets],
                          dtype=np.int64)
        assert layout.size == len(mpc_kernel.LAYOUT)
        table = np.ascontiguousarray(np.concatenate([np.asarray(b, dtype=float).ravel() for b in blocks]))
        self._kernel = (table, layout, np.zeros(N), np.zeros(n + ny + N + self._vf_x.shape[0]))
        self._kernel_guard = g
        return self._kernel

    def _compiled(self):
        """The compiled step's data, or ``None`` where the Python step must run (see :attr:`fast_path`)."""
        if not self.fast_path or "_solve" in self.__dict__:
            return None
        kern = getattr(self, "_kernel", None)
        if kern is None or self._kernel_guard is not self.guard:  # built for another guard (or none)
            kern = self._kernel_tables()
        return kern

    def step(self, measurement) -> float:
        """:meth:`controllers.mpc.MpcController.step`, through the compiled shortcut where it answers."""
        kern = self._compiled()
        if kern is None:
            return super().step(measurement)
        table, layout, plan, scratch = kern
        g = self.guard
        meas = np.asarray(measurement, dtype=float)
        c0, t0 = time.thread_time(), time.perf_counter()
        if g is None:
            answered, u, gv, changed, gc, ge2 = mpc_kernel.shortcut_step(meas, self._x_pred, plan, scratch, table,
                                                                         layout, self._u_prev, 0.0, 0.0, 0.0, 0.0, 0.0)
        else:  # the guard's velocity filter in and out (controllers.endstop.EndstopGuard.apply's state)
            s_prev = g._s_prev
            answered, u, gv, changed, gc, ge2 = mpc_kernel.shortcut_step(
                meas, self._x_pred, plan, scratch, table, layout, self._u_prev, g._v,
                0.0 if s_prev is None else s_prev, 0.0 if s_prev is None else 1.0, g._c, g._e2)
        if not answered:
            return super().step(measurement)
        self.solve_times_s.append(time.perf_counter() - t0)
        self.solve_cpu_times_s.append(time.thread_time() - c0)
        if g is not None:
            g._v, g._s_prev, g._c, g._e2 = gv, float(meas[g.stroke_index]), gc, ge2
            g.active_steps += changed
        self._plan = plan
        self._last = self._mask = None
        self._u_prev = u
        return u

    def truth_block(self, k0, every, *driven):
        """Samples from ``k0`` of a truth's driven loop in compiled code (:func:`controllers.mpc_kernel.truth_block`).

        Parameters
        ----------
        k0 : int
            The first sample; ``driven`` are :func:`workbench.physics.stepper.driven_step`'s arguments
            after ``uk`` (``meas`` holds sample ``k0``'s measurement).
        every : int
            This controller steps on the samples ``k % every == 0``, its force held in between (a
            controller at a whole fraction of the truth's rate); 1: every sample.

        Returns
        -------
        k : int
            The sample the block stopped at (the run's end, or one of this controller's instants it must
            be stepped from Python for: ``k0`` itself when :attr:`fast_path` is off).
        status : int
            0, or 2 when sample ``k`` crossed a divergence bound.
        """
        kern = self._compiled()
        if kern is None:
            return k0, 0
        table, layout, plan, scratch = kern
        g = self.guard
        seen_stroke = g is not None and g._s_prev is not None
        ctl = np.array([self._u_prev, 0.0 if g is None else g._v, g._s_prev if seen_stroke else 0.0,
                        1.0 if seen_stroke else 0.0, 0.0, 0.0 if g is None else g._c, 0.0 if g is None else g._e2])
        k, status = mpc_kernel.truth_block(k0, int(every), *driven, self._x_pred, plan, scratch, table, layout, ctl)
        if k > k0 or status != 0:  # at least one sample answered (the diverged one included)
            self._u_prev = float(ctl[0])
            self._plan = plan
            self._last = self._mask = None
            if g is not None:
                g._v = float(ctl[1])
                g._s_prev = float(ctl[2]) if ctl[3] > 0.0 else None
                g.active_steps += int(ctl[4])
                g._c = float(ctl[5])
                g._e2 = float(ctl[6])
        return k, status

    def _reduced_kkt_setup(self, qp) -> None:
        """Matrices of the reduced KKT solves, built once.

        On an active set W (rows at one of their bounds b_W) the minimiser is
        ``z = z* - H^-1 A_W' y_W`` with ``(A H^-1 A')_WW y_W = A_W z* - b_W``
        and ``z* = -H^-1 q`` the unconstrained one.  Every row's distance to
        its bounds, ``v = [u - A z; A z - l]`` (>= 0 when feasible), is affine
        in X0 and u_-1 at ``z*`` and moves by ``[G; -G] y_W`` from there
        (``G = A H^-1 A'``): one matrix-vector product per step checks a guess.
        """
        a = self._a
        m, nz = a.shape
        N = nz - 1
        hinv = np.linalg.inv(qp.h)
        hinv = 0.5 * (hinv + hinv.T)
        self._z_x, self._z_0 = -hinv @ qp.fx, -hinv @ qp.g0
        self._hinv_at = hinv @ a.T
        self._gram = a @ self._hinv_at
        self._gram2 = np.vstack([self._gram, -self._gram])
        self._lo0, self._hi0 = lo0, hi0 = self._fixed_bounds(qp)
        lo_x = np.zeros((m, qp.fx.shape[1]))            # only the stroke rows' upper bounds move with X0
        hi_x = np.zeros_like(lo_x)
        hi_x[N + 1:2 * N + 1] = -qp.gx
        hi_x[2 * N + 1:3 * N + 1] = qp.gx
        az_x, az_0 = a @ self._z_x, a @ self._z_0
        self._v_x = np.vstack([hi_x - az_x, az_x - lo_x])
        self._v_0 = np.concatenate([hi0 - az_0, az_0 - lo0])
        # v's rows that u_-1 moves (the first slew row's two bounds), and v's bounded rows.
        self._v_slew = (3 * N + 1, m + 3 * N + 1) if qp.slew_max is not None else None
        self._finite2 = np.abs(np.concatenate([hi0, lo0])) < 0.5 * _INF
        self._sign2 = np.concatenate([np.ones(m), -np.ones(m)])
        # Rows indexed by step k move one step earlier at the next sample (the last one repeated):
        # the index map that shifts a plan's duals, and (on both halves of v) an active set.
        shift = np.arange(m)
        for k0 in self._blocks:
            shift[k0:k0 + N - 1] += 1
        self._shift = shift
        self._shift2 = np.concatenate([shift, shift + m])
        # The free step: e' >= 0 (v's row m + N) the only active row.  Its solve is one
        # pivot, v_free = v + G2[:, N] v[m + N] / G[N, N], folded into the affine map
        # (u_-1 enters v only on the slew rows, which the pivot leaves alone).
        pivot = np.eye(2 * m)
        pivot[:, m + N] += self._gram2[:, N] / self._gram[N, N]
        self._vf_x, self._vf_0 = pivot @ self._v_x, pivot @ self._v_0
        self._slack2 = m + N

    def active_set_tables(self) -> ActiveSetTables:
        """The guessed-active-set solve's matrices (:meth:`_reduced_kkt_setup`), for the C export.

        Returns
        -------
        controllers.mpc.ActiveSetTables
        """
        return ActiveSetTables(self._a, self._z_0, self._finite2, self._shift2, self._sign2, self._v_x, self._v_0,
                               self._gram, self._hinv_at, self._v_slew, int(self._slack2))

    def _fixed_bounds(self, qp):
        """The parts of l and u that do not depend on the state."""
        N = qp.h.shape[0] - 1
        lo = [-qp.u_max * np.ones(N), [0.0], -_INF * np.ones(2 * N)]
        hi = [qp.u_max * np.ones(N), [_INF], np.ones(N), np.ones(N)]
        if qp.slew_max is not None:
            lo.append(-np.full(N, qp.slew_max))
            hi.append(np.full(N, qp.slew_max))
        return np.concatenate(lo), np.concatenate(hi)

    def _active_set_search(self, idx, v_unc):
        """The QP's solution by reduced KKT solves from a guessed active set, or ``None``.

        ``idx`` indexes ``v = [u - A z; A z - l]``: row i at its upper bound is
        ``i``, at its lower bound ``m + i``.  The equality-constrained
        minimiser with those rows at their bound is the QP's solution (to
        round-off) when it meets every row (``_FEAS_TOL``) and its multipliers
        have the right signs (``_DUAL_TOL``).  When it does not, the guess is
        repaired (the row whose multiplier has the most wrong sign leaves; with
        none, the most violated row enters) and solved again, at most
        ``_REPAIRS`` times.
        Returns ``(idx, y_W, rows)``; ``None`` when no repaired guess verifies
        or the active rows are linearly dependent.
        """
        m = self._a.shape[0]
        for _ in range(_REPAIRS + 1):
            if idx.size == 0:
                return None
            rows = idx % m
            sgn = self._sign2[idx]
            # LAPACK's Cholesky solve directly: a fifth of np.linalg.solve's call overhead on
            # these 2x2 - 8x8 systems, and it tells linearly dependent rows (not positive definite).
            _, y, info = _posv(self._gram[rows][:, rows], -sgn * v_unc[idx])
            if info != 0:
                return None
            sy = sgn * y
            k = int(sy.argmin())
            if sy[k] < -_DUAL_TOL:  # one row at a time: dropping all of them cycles more often
                idx = np.delete(idx, k)
                continue
            v = v_unc + self._gram2[:, rows] @ y
            j = int(v.argmin())
            if v[j] >= -_FEAS_TOL:
                return (idx, y, rows) if np.abs(v[idx]).max() <= _FEAS_TOL else None
            if j in idx:  # an active row off its bound: a near-singular solve
                return None
            idx = np.append(idx, j)
        return None

    def _accept(self, x0, idx, y, rows):
        """Keep a reduced-KKT answer (plan, duals, active set) for the next step; return the plan U."""
        m = self._a.shape[0]
        z = self._z_x @ x0 + self._z_0 - self._hinv_at[:, rows] @ y
        y_full = np.zeros(m)
        y_full[rows] = y
        self._last = (z, y_full)
        mask = np.zeros(2 * m, dtype=bool)
        mask[idx] = True
        self._mask = mask
        return z[:-1]

    def _v(self, v_x, v_0, x0, u_prev_kn):
        """A distance-to-bounds vector affine in X0, with u_-1 on the first slew row."""
        v = v_x @ x0 + v_0
        if self._v_slew is not None:
            v[self._v_slew[0]] += u_prev_kn
            v[self._v_slew[1]] -= u_prev_kn
        return v

    def _guessed(self, x0, u_prev_kn):
        """Steps 1 and 2 of the module docstring: ``(plan U or None, v at the unconstrained optimum)``.

        ``None`` when neither the shortcut nor a guessed active set verifies (then the solver runs);
        ``v`` is then the distance-to-bounds vector a solver's active set is checked against."""
        # 1. Nothing active but e' >= 0: U = U*, e' = 0.  That row's multiplier is minus the
        #    slack's price, -rho/kappa, whatever the state: always the right sign for a lower bound.
        v_free = self._v(self._vf_x, self._vf_0, x0, u_prev_kn)
        j = int(v_free.argmin())
        if v_free[j] >= -_FEAS_TOL:
            self._last = self._mask = None
            return self._k_free @ x0, None
        v_unc = self._v(self._v_x, self._v_0, x0, u_prev_kn)
        # 2. Reduced KKT solves from the last step's active set shifted by one step, then
        #    (or after a free step) from e' >= 0 and the row the free plan violates most.
        if self._active_set_guess:
            starts = [np.array([self._slack2, j])]
            if self._mask is not None:
                starts.insert(0, np.flatnonzero(self._mask[self._shift2]))
            for idx in starts:
                hit = self._active_set_search(idx, v_unc)
                if hit is not None:
                    self.active_set_count += 1
                    return self._accept(x0, *hit), v_unc
        return None, v_unc

    def _remember(self, z, y) -> None:
        """Keep a solver's answer (plan ``z``, multipliers ``y`` of ``A``'s rows) for the next step's guess."""
        self._last = (z, y)
        mask = np.zeros(2 * y.size, dtype=bool)
        mask[self._active_idx(y)] = True
        self._mask = mask

    def _active_idx(self, y):
        """Rows of ``v`` an OSQP answer's multipliers mark active (beyond ``_ACTIVE_Y``, finite bounds only)."""
        idx = np.concatenate([np.flatnonzero(y > _ACTIVE_Y), y.size + np.flatnonzero(y < -_ACTIVE_Y)])
        return idx[self._finite2[idx]]
