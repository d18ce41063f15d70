"""Semi-active MPC on CasADi: a QP on the damper command along the predicted stroke velocities.

The plant is the design model of the semi-active seat's linear part (the LQG's:
:func:`controllers.semi_base.semi_observer_controller`), whose force
input carries the damper force beyond ``c_min``.  The damper can deliver at
period ``k`` only ``u_k = -dbar_k g(v_k)``: ``dbar_k`` in ``[0, 1]`` is the
period's mean coefficient as a share of ``c_max - c_min`` and ``g(v) =
-F_extra(c_max, v)`` the extra force at full command (``(c_max - c_min) v``
for the viscous law, plus the yield force for the Bingham one).  The force is
bilinear in the command and the stroke velocity, which itself depends on the
forces: the exact problem is a nonconvex NLP.

Formulation (why): with the velocities fixed at a guess ``vbar`` the force is
linear in the command, and the coefficient's first-order lag is linear too
(the exact mean over a held period, :mod:`controllers.semi_base`): ``dbar =
M z + m s0`` with ``z`` the commands and ``s0`` the delivered coefficient now,
``M`` lower triangular.  So ``U = B(vbar) z + b0(vbar)`` and the LQR's
condensed cost (:func:`controllers.mpc.condense`: sampled ``Q, N, R`` and the
DARE terminal cost) becomes a box-constrained QP in ``z``::

    min 0.5 z'(B'HB + eps I) z + (B'(H b0 + F X0))' z    s.t. 0 <= z <= 1.

From the QP's plan the velocities are predicted again (``vbar = Gx X0 + Gv
U``, linear in ``U``) and, with ``iterations`` > 1, the QP is solved once
more: sequential QPs, a fixed-point iteration on the velocities that is
what a sequential-convex-programming solver of the bilinear problem does,
with a bounded cost per step.  The default is one QP per step: on EM1 (60 s,
the default seat and damper, 100 Hz, N = 25, the simulator's damper element)
a second iteration changed the head aw by 0.001 m/s^2 (0.794 against 0.793)
and doubled the step's time (median 1.4 ms against 0.77 ms of thread CPU on
the loaded 2-core machine): the shifted plan's velocities are already close,
and the next step re-linearises anyway.  The first guess is the previous plan's forces
shifted by one period, predicted from the current state (a warm start: in
steady operation the plan moves little between steps), and the first
period's velocity is the measured stroke velocity.  The QP has ``N``
variables and only bounds: a dense active-set solver (DAQP through CasADi's
``conic``) solves it in a few hundred microseconds; one QP per step keeps it
inside the real-time budget (median <= 1 ms, p99 <= 5 ms; benchmarks/bench_mpc.py).

The floor forecast is bounded (option ``forecast_sigma``, :func:`bounded_forecast`).  The
prediction carries the design class's stationary shaping filter (EM1 unless the input says
otherwise): its estimated state forecasts the floor over the horizon.  On random vibration that
forecast is what the MPC lives on (without it, 20 s of EM1 on the realistic truth went from SEAT
0.635 to 0.903), but after a shock the filter's state lies far outside the stationary process's
distribution (Mahalanobis radius of the filter block, under its stationary covariance: 7-35 on a
10 cm bump, a pothole or a 15 m/s^2 pulse against at most 3.6 on 10 s of EM1) and its forecast is a
large, phantom 1.5-2.5 Hz floor oscillation: the plan stiffens the damper against strokes that never
come and transmits the shock (10 cm bump at 8 m/s, 10 s, seat VDV 1.792 against passive's 1.370).
The filter block's part of the state the QP starts from is scaled back onto the radius
``forecast_sigma`` (default 2.5) when it lies outside: the filter itself and the plant's state are
untouched.  Measured in docs/semi-active.md ("Shocks").

No stroke constraint: a damper can only slow the stroke, and the LQR's cost
already prices it (``stroke_weight``); the end-stops are left to the cost as
in the clipped LQG.  ``eps`` (1e-8 on a Hessian scaled to a largest entry
of 1) keeps the QP strictly convex where ``g(vbar_k) = 0`` (a command whose
force is zero at the predicted velocity).

The state is the LQG's Kalman filter (floor_acc, seat_acc, stroke); it
predicts with the force the damper delivered (the mean coefficient of the
period under the lag, at the measured stroke velocity).  On a solver failure
or a non-finite plan the previous plan shifted by one is applied and
``fallback_count`` incremented; the command is always in ``[c_min, c_max]``.
"""

from __future__ import annotations

import math
import time

import casadi as ca
import numpy as np
import scipy.linalg

from workbench.errors import InputError

from .base import OptionSpec, declare_options
from .design_model import NOISE_INTENSITY
from .mpc import condense, conic_options, pop_horizon
from .options import COMMON_OPTION_NAMES, COMMON_OPTION_SPECS, NOISE_OPTION_NAMES, NOISE_OPTION_SPECS
from .semi_base import CoefficientTracker, SemiActiveController, require_damper, semi_observer_controller

__all__ = [
    "DEFAULT_FORECAST_SIGMA",
    "SEMI_MPC_DEFAULTS",
    "SEMI_MPC_NOISE_DEFAULTS",
    "SEMI_MPC_OPTION_NAMES",
    "SemiMpc",
    "bounded_forecast",
    "design_semi_mpc",
    "stationary_filter_covariance",
]

#: Options of ``semi-mpc``: the LQG's, and the horizon, the sequential iterations and the QP solver.
SEMI_MPC_OPTION_NAMES = COMMON_OPTION_NAMES + NOISE_OPTION_NAMES + ("horizon", "blocks", "iterations", "solver",
                                                                   "forecast_sigma")
#: Mahalanobis radius the floor forecast is bounded to (:func:`bounded_forecast`).  Measured on
#: studies/shocks.toml cut to 10 s (semi-mpc, both truths) and passive_semi_active.toml cut to 20 s:
#: 2.5 is the largest radius tried that keeps every bump, pothole and pulse below passive's seat VDV
#: and peak (3: the ideal pothole's peak 1.78 against passive's 1.67; 4: its VDV 0.710 against 0.685);
#: its price on EM1 (realistic, 20 s) is SEAT 0.635 -> 0.644 (docs/semi-active.md, "Shocks").
DEFAULT_FORECAST_SIGMA = 2.5
#: The cost semi-mpc designs with, over the LQG's (:data:`controllers.options.DEFAULTS`): what SEAT
#: measures.  The LQG's cost prices head aw only, with a 4-6 Hz head emphasis of 100 and the force at
#: 10 (an actuator's force costs power; a damper's does not).  Measured with
#: ``benchmarks/semi_active_acceptance.py`` on the shipped study (EM1, realistic truth, 20 s, 100 Hz):
#: the LQG's defaults give SEAT 0.713 (head aw 0.742, stroke 13.6 mm; passive 0.751 / 0.822 / 12.7);
#: force_weight 1: 0.706; + seat_weight 3: 0.692; + emphasis 10: 0.663; seat_weight 10: 0.651; 30:
#: 0.646 (head aw 0.707, stroke 12.3 mm), where it levels off (emphasis 0: 0.646, head 0.713; a 0.4 s
#: horizon, lower stroke weights or a smaller broadband floor change it by < 0.003).
#: The filter's force disturbance is made faster than the LQG's 3 s (0.3 s: the realistic seat's friction
#: flips with each half-cycle of the 1.5-2.5 Hz stroke, and the filter has no friction state), and the seat
#: accelerometer is trusted at the realistic sensors' 0.02 m/s^2 (docs/studies.md: a MEMS part's noise over
#: 250 Hz) instead of the LQG's 0.1 with its model-error margin.  Measured on the same record (EM1,
#: realistic, 20 s, 100 Hz): SEAT 0.646 -> 0.638 (disturbance 0.3 s), 0.639 (noise 0.02), 0.639 together
#: (head aw 0.707 -> 0.697); at 125 Hz together 0.635 / 0.694.  A 40 N Coulomb friction in the filter and
#: the QP's force prediction (the truth's own) did not pay: 0.646 alone, 0.638 with the 0.3 s disturbance.
SEMI_MPC_DEFAULTS = {"force_weight": 1.0, "emphasis_weight": 10.0, "seat_weight": 30.0,
                     "force_disturbance_time_s": 0.3}
#: Sensor noise semi-mpc's filter designs with, over :data:`controllers.options.DEFAULT_NOISE` (see above).
SEMI_MPC_NOISE_DEFAULTS = {"seat_acc": 0.02}
_KN = 1000.0
#: Regularisation of the QP's Hessian (scaled to a largest entry of 1).
_EPS = 1e-8
_SOLVERS = ("daqp", "qpoases", "osqp", "qrqp", "hpipm")


def stationary_filter_covariance(model) -> np.ndarray:
    """Stationary covariance of the design model's floor shaping filter (block ``"filter"``).

    The filter block is driven by its white noises only (it is upstream of every other block), so
    its stationary covariance solves ``A_f P + P A_f' + q B_f B_f' = 0`` with ``q`` the noises'
    intensity (:data:`controllers.design_model.NOISE_INTENSITY`).

    Parameters
    ----------
    model : DesignModel

    Returns
    -------
    ndarray, shape (n_f, n_f)
        On the model's (scaled) filter states.
    """
    f = model.blocks["filter"]
    af, bf = model.a[f, f], model.b_noise[f, :]
    p = scipy.linalg.solve_continuous_lyapunov(af, -NOISE_INTENSITY * (bf @ bf.T))
    return 0.5 * (p + p.T)


def bounded_forecast(x0: np.ndarray, filter_slice: slice, precision: np.ndarray, sigma: float) -> np.ndarray:
    """The state with its floor-filter part scaled back onto the Mahalanobis radius ``sigma``.

    ``r = sqrt(x_f' P^-1 x_f)`` of the filter block ``x_f`` under its stationary covariance ``P``;
    where ``r > sigma`` the block is multiplied by ``sigma / r`` (same direction, radius ``sigma``),
    else the state is returned unchanged.  The other states are never changed.

    Parameters
    ----------
    x0 : ndarray, shape (n,)
    filter_slice : slice
        The filter block in ``x0``.
    precision : ndarray
        ``P^-1``.
    sigma : float
        Radius; ``inf`` leaves every state unchanged.

    Returns
    -------
    ndarray, shape (n,)
    """
    xf = x0[filter_slice]
    r = math.sqrt(max(float(xf @ precision @ xf), 0.0))
    if not r > sigma:
        return x0
    out = np.array(x0, dtype=float)
    out[filter_slice] = xf * (sigma / r)
    return out


def blocking_matrix(horizon: int, blocks: int) -> np.ndarray:
    """Move-blocking matrix ``T`` (``horizon x blocks``, 0/1): ``z = T w`` holds each move over a block.

    The first block is one period (the command applied now stays free); the other ``horizon - 1``
    periods are split into ``blocks - 1`` blocks as equal as possible.  Each row has one 1, so the
    box ``0 <= w <= 1`` is exactly ``0 <= z <= 1``.

    Parameters
    ----------
    horizon : int
        N, periods.
    blocks : int
        Number of moves, 1..N (N: no blocking, ``T = I``).

    Returns
    -------
    ndarray, shape (horizon, blocks)
    """
    if blocks >= horizon:
        return np.eye(horizon)
    if blocks == 1:
        return np.ones((horizon, 1))
    rest = np.array_split(np.arange(1, horizon), blocks - 1)
    index = np.concatenate([[0], np.concatenate([np.full(len(r), i + 1) for i, r in enumerate(rest)])])
    return (index[:, None] == np.arange(blocks)[None, :]).astype(float)


class SemiMpc(SemiActiveController):
    """Kalman filter + sequential QPs on the damper command (see the module docstring).

    Parameters
    ----------
    damper : SemiActiveDamper
    lqg : LinearController
        The LQG of the semi-active seat's linear part (its ``design`` gives the
        model, the filter and the cost).
    horizon : int
        N, periods.
    iterations : int
        Sequential QPs per step (>= 1).
    solver : str
        CasADi conic plugin.
    blocks : int, optional
        Move blocking (:func:`blocking_matrix`); ``None``: one move per period.
    forecast_sigma : float
        Mahalanobis radius the floor filter's state is bounded to in the plan
        (:func:`bounded_forecast`); ``math.inf`` keeps the whole forecast.

    Attributes
    ----------
    fallback_count : int
    solve_times_s, solve_cpu_times_s : list of float
        Wall and thread CPU time of each step's QPs (the benchmark's figures; never asserted in tests).
    """

    def __init__(self, damper, lqg, horizon: int, iterations: int, solver: str = "daqp", blocks: int | None = None,
                 forecast_sigma: float = DEFAULT_FORECAST_SIGMA):
        design = lqg.design
        super().__init__(damper, (*design.measurements, "stroke_vel"), lqg.sample_time_s, "semi-mpc")
        if solver not in _SOLVERS or not ca.has_conic(solver):
            raise InputError(f"controller 'semi-mpc': QP solver {solver!r} is not available "
                             f"(choose one of {', '.join(s for s in _SOLVERS if ca.has_conic(s))})")
        self.design = design
        self.horizon, self.iterations, self.solver = int(horizon), int(iterations), solver
        N = self.horizon
        self.blocking = blocking_matrix(N, N if blocks is None else int(blocks))
        self.n_moves = self.blocking.shape[1]
        qp = condense(design, N, 1.0, 1.0, None, 1.0)   # the cost only; limits unused
        self._huu, self._fxu = qp.h[:N, :N], qp.fx[:N]
        cv, dv = design.model.row("stroke_vel")
        if dv != 0.0:
            raise InputError("controller 'semi-mpc': the stroke velocity has a force feedthrough in the design model")
        n = design.sampled.ad.shape[0]
        rows = np.kron(np.eye(N + 1), cv[None, :])[:N]     # stroke velocity at k = 0..N-1
        self._gx, self._gv = rows @ qp.sx, rows @ qp.su     # vbar = Gx X0 + Gv U (U in kN)
        tracker = CoefficientTracker(damper, self.sample_time_s)
        a, beta = tracker.end_weight, tracker.mean_weight
        k = np.arange(N)
        lag = np.where(k[:, None] > k[None, :], beta * (1 - a) * a ** np.maximum(k[:, None] - k[None, :] - 1, 0), 0.0)
        # dbar = M z + m s0, and z = T w with the blocked moves w (T = I without blocking)
        self._m_cmd = (lag + np.diag(np.full(N, 1.0 - beta))) @ self.blocking
        self._m_start = beta * a ** k
        self._tracker = tracker
        self._span = damper.c_max_ns_per_m - damper.c_min_ns_per_m
        d = design.sampled
        self._ad, self._bd = d.ad, d.bd[:, 0]
        self._l, self._cm, self._dm = design.filter_gain, design.cm, design.dm[:, 0]
        nm = self.n_moves
        hs = ca.DM(np.ones((nm, nm))).sparsity()
        self._conic = ca.conic("semi_mpc_qp", solver, {"h": hs, "a": ca.Sparsity(0, nm)}, conic_options(solver))
        self._lb, self._ub = np.zeros(nm), np.ones(nm)
        self._n = n
        self.forecast_sigma = float(forecast_sigma)
        self._filter = design.model.blocks["filter"]
        self._filter_precision = np.linalg.inv(stationary_filter_covariance(design.model))
        self.reset()

    def reset(self) -> None:
        """Zero the filter, the damper at ``c_min``, an empty plan, zero counters."""
        N = self.horizon
        self._x_pred = np.zeros(self._n)
        self._u_prev_n = 0.0
        self._plan_z = np.zeros(N)
        self._plan_w = np.zeros(self.n_moves)
        self._plan_u = np.zeros(N)
        self._tracker.reset()
        self.fallback_count = 0
        self.solve_times_s = []
        self.solve_cpu_times_s = []

    def full_force_kn(self, stroke_vel_mps) -> np.ndarray:
        """``g(v)``: the extra force's magnitude per unit command share at full command, kN (vectorised)."""
        d = self.damper
        return -np.asarray(d.extra_force_n(d.c_max_ns_per_m, np.asarray(stroke_vel_mps, dtype=float))) / _KN

    def qp_matrices(self, x0: np.ndarray, vbar: np.ndarray, start_share: float):
        """The QP at fixed velocities: ``(H, g, B, b0)`` with ``U = B w + b0`` (kN).

        ``w`` are the blocked moves (``z = T w``, :attr:`blocking`; ``w = z`` without blocking).

        Parameters
        ----------
        x0 : ndarray
            Filtered state.
        vbar : ndarray, shape (N,)
            Stroke velocities the forces are taken at, m/s.
        start_share : float
            Delivered coefficient now, as a share of ``c_max - c_min``.
        """
        gk = self.full_force_kn(vbar)
        b = -gk[:, None] * self._m_cmd
        b0 = -gk * (self._m_start * start_share)
        h = b.T @ self._huu @ b
        h = 0.5 * (h + h.T) + _EPS * np.eye(self.n_moves)
        g = b.T @ (self._huu @ b0 + self._fxu @ x0)
        return h, g, b, b0

    def plan(self, x0: np.ndarray, stroke_vel_mps: float, start_share: float, u_guess_kn: np.ndarray):
        """Sequential QPs from a state; returns (success, moves w, commands z, forces U in kN).

        Parameters
        ----------
        x0 : ndarray
            Filtered state.
        stroke_vel_mps : float
            Measured stroke velocity (the first period's).
        start_share : float
            Delivered coefficient now, as a share of the range.
        u_guess_kn : ndarray, shape (N,)
            Forces of the first velocity prediction.
        """
        x0 = bounded_forecast(x0, self._filter, self._filter_precision, self.forecast_sigma)
        vbar = self._gx @ x0 + self._gv @ u_guess_kn
        w, u = self._plan_w, u_guess_kn
        for _ in range(self.iterations):
            vbar[0] = stroke_vel_mps
            h, g, b, b0 = self.qp_matrices(x0, vbar, start_share)
            sol = self._conic(h=h, g=g, lbx=self._lb, ubx=self._ub, x0=w)
            if not self._conic.stats().get("success", False):
                return False, w, self.blocking @ w, u
            w = np.clip(np.asarray(sol["x"]).ravel(), 0.0, 1.0)
            u = b @ w + b0
            vbar = self._gx @ x0 + self._gv @ u
        return bool(np.all(np.isfinite(w))), w, self.blocking @ w, u

    def estimate(self, measurement: np.ndarray) -> np.ndarray:
        """Filtered state (measurement update of the LQG's filter)."""
        innov = measurement - self._cm @ self._x_pred - self._dm * self._u_prev_n
        return self._x_pred + self._l @ innov

    def step(self, measurement: np.ndarray) -> float:
        """Filter, plan, command the first coefficient; the filter predicts with the force delivered."""
        meas = np.asarray(measurement, dtype=float)
        y, v = meas[:-1], float(meas[-1])
        x0 = self.estimate(y)
        share = (self._tracker.coefficient_ns_per_m - self.damper.c_min_ns_per_m) / self._span if self._span > 0 \
            else 0.0
        guess = np.concatenate([self._plan_u[1:], self._plan_u[-1:]])
        c0, t0 = time.thread_time(), time.perf_counter()
        ok, w, z, u = self.plan(x0, v, share, guess)
        self.solve_times_s.append(time.perf_counter() - t0)
        self.solve_cpu_times_s.append(time.thread_time() - c0)
        if not ok or not np.all(np.isfinite(u)):
            z, u = np.concatenate([self._plan_z[1:], self._plan_z[-1:]]), guess
            w = self._plan_w
            self.fallback_count += 1
        self._plan_z, self._plan_w, self._plan_u = z, w, u
        c_cmd = self.command_coefficient(self.damper.c_min_ns_per_m + self._span * float(z[0]))
        delivered = float(self.damper.extra_force_n(self._tracker.advance(c_cmd), v))
        self._x_pred = self._ad @ x0 + self._bd * delivered
        self._u_prev_n = delivered
        return c_cmd


@declare_options("semi-mpc", SEMI_MPC_OPTION_NAMES, command="damper_coefficient",
                 specs={**COMMON_OPTION_SPECS, **NOISE_OPTION_SPECS, "horizon": OptionSpec("int", 1, 500),
                        "blocks": OptionSpec("int", 1, 500), "iterations": OptionSpec("int", 1, 5),
                        "solver": OptionSpec("str"), "forecast_sigma": OptionSpec("float", 0.5, 1.0e3, "log")},
                 falls_back=True)
def design_semi_mpc(context, **options) -> SemiMpc:
    """Factory of the ``semi-mpc`` entry point.

    Parameters
    ----------
    context : workbench.seat.design_context.DesignContext
        Must carry ``semi_active``.
    **options
        The LQG's options (cost weights, sensor noise; the cost's defaults are
        :data:`SEMI_MPC_DEFAULTS`, which price the seat's weighted acceleration and speed up the
        filter's force disturbance; the seat accelerometer's noise defaults to
        :data:`SEMI_MPC_NOISE_DEFAULTS`, raised to a ``design_on`` truth's when that is noisier), ``horizon`` (periods,
        default ``max(25, 0.25 s x rate)``; at least 0.25 s), ``blocks`` (move blocking: the
        number of held moves over the horizon, 1..horizon, :func:`blocking_matrix`; default none: one
        move per period; measured on issue 17's realistic truth it did not pay, docs/semi-active.md), ``iterations``
        (sequential QPs per step, default 1, 1..5), ``solver`` (CasADi conic
        plugin, default ``"daqp"``), ``forecast_sigma`` (the Mahalanobis radius the floor forecast is
        bounded to, :func:`bounded_forecast`; default :data:`DEFAULT_FORECAST_SIGMA`, > 0; a large
        value keeps the whole stationary forecast, the behaviour before issue 23).

    Returns
    -------
    SemiMpc
        Measures ``("floor_acc", "seat_acc", "stroke", "stroke_vel")``.

    Raises
    ------
    InputError
        Without a controllable damper; for an invalid option.
    """
    damper = require_damper(context, "semi-mpc")
    opts = dict(options)
    rate = float(context.controller_rate_hz)
    horizon = pop_horizon(opts, "semi-mpc", rate)
    iterations = opts.pop("iterations", 1)
    if isinstance(iterations, bool) or not isinstance(iterations, (int, np.integer)) or not 1 <= iterations <= 5:
        raise InputError(f"controller 'semi-mpc': option iterations must be an integer in 1..5, got {iterations!r}")
    blocks = opts.pop("blocks", None)
    if blocks is not None and (isinstance(blocks, bool) or not isinstance(blocks, (int, np.integer))
                               or not 1 <= blocks <= horizon):
        raise InputError(f"controller 'semi-mpc': option blocks must be an integer in 1..horizon ({horizon}), "
                         f"got {blocks!r}")
    solver = opts.pop("solver", "daqp")
    sigma = opts.pop("forecast_sigma", DEFAULT_FORECAST_SIGMA)
    if isinstance(sigma, bool) or not isinstance(sigma, (int, float, np.integer, np.floating)) or not sigma > 0:
        raise InputError(f"controller 'semi-mpc': option forecast_sigma must be a positive number, got {sigma!r}")
    # A design_on truth's noisier sensor raises these defaults (pop_noise_options).
    lqg = semi_observer_controller(context, opts, "semi-mpc", SEMI_MPC_DEFAULTS, SEMI_MPC_NOISE_DEFAULTS)
    return SemiMpc(damper, lqg, int(horizon), int(iterations), solver, blocks, float(sigma))
