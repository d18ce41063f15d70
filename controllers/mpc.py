"""What every MPC family shares: the condensed QP, the Kalman state, the fallback.

The problem at each step, from the filtered state ``X0`` (the LQG's Kalman
filter on floor_acc, seat_acc and stroke) and the force applied last ``u_-1``::

    min   sum_{k<N} X_k'Q X_k + 2 X_k'N u_k + u_k'R u_k  +  X_N' P X_N  +  rho e
    s.t.  X_{k+1} = Ad X_k + Bd u_k                           (prediction)
          |u_k| <= F_max                                     (simple bounds)
          |u_k - u_{k-1}| <= slew T                          (optional)
          |stroke_k| <= m s_max (1 + e),  k = 1..N,  e >= 0  (softened; margin m = 1 behind the
                                                              end-stop guard, 0.95 without it)

``Q, N, R`` are the LQR's sampled cost and ``P`` its DARE solution, so with no
constraint active the first move equals the LQR's (the tests check 1e-6).
The force is a decision variable in kN (``R`` in N would be ~1e-8 against
``Q`` ~ 1, cond(H) ~1e12; in kN cond(H) ~ 1e4), the cost is divided by its
largest Hessian entry, and the stroke rows by ``s_max``.  One slack ``e`` for
the worst stroke violation keeps the QP at ``N + 1`` variables and never
infeasible; its linear price ``rho`` (default 100 on a Hessian of unit scale)
is an exact penalty: any constraint multiplier below it is met exactly.
The slack enters as ``e' = kappa e`` with ``kappa = 10`` (price ``rho/kappa``,
quadratic ``0.5 e'^2``, coefficient ``1/kappa`` in the stroke rows): the same
exact penalty, scaled so that OSQP's ADMM converges.  Measured on 1000 closed-loop
states at 3x EM1: ``kappa = 1`` (``e`` itself, price 100) needs thousands of
iterations, ``kappa = 1000`` fails on 13 % of the states, ``kappa = 10`` on
none, with a median of 50 iterations.

The condensed matrices: ``X = Sx X0 + Su U``; ``0.5 z'Hz + (Fx X0)' z`` with
``z = [U, e']``; stroke rows ``G U + Gx X0``.

Fallback: when the solver reports failure, or returns a non-finite plan, the
previous plan shifted by one step (its last move repeated) is applied and
``fallback_count`` is incremented.  The force is always finite and clipped to
``|u| <= F_max`` (and the slew limit).
"""

from __future__ import annotations

import abc
import math
import time
from dataclasses import dataclass

import numpy as np

from workbench.defaults import CONTROLLER_RATE_HZ
from workbench.errors import InputError
from workbench.simulation.interface import LinearLaw
from workbench.validation import integer, number_in_interval, positive_number

from .base import Controller, OptionSpec
from .endstop import GUARD_OPTION_NAMES, GUARD_OPTION_SPECS, attach_guard, split_guard_options
from .stiffening import STIFFENING_OPTION_NAMES, STIFFENING_OPTION_SPECS, attach_stiffening, pop_stiffening_options
from .observer import DEFAULT_SENSORS, ObserverDesign, observer_law, tuned_design
from .options import (ACTIVE_DEFAULTS, COMMON_OPTION_NAMES, COMMON_OPTION_SPECS, NOISE_OPTION_NAMES, NOISE_OPTION_SPECS,
                      CommonOptions, pop_common_options, pop_noise_options)

__all__ = [
    "CONIC_SOLVERS",
    "DEFAULT_RATE_HZ",
    "ACTIVE_HORIZON_S",
    "MIN_HORIZON_S",
    "MPC_OPTION_NAMES",
    "MPC_OPTION_SPECS",
    "MpcOptions",
    "STROKE_FORECASTS",
    "DEFAULT_STROKE_FORECAST",
    "FLOOR_BLOCKS",
    "floor_state_mask",
    "stroke_forecast_terms",
    "CondensedQp",
    "condense",
    "stacked_cost",
    "stacked_prediction",
    "DAQP_PRIMAL_TOL",
    "conic_options",
    "MpcController",
    "MpcExportData",
    "ConicQp",
    "ActiveSetTables",
    "pop_horizon",
    "pop_mpc_options",
    "default_stroke_margin",
    "GUARDED_STROKE_MARGIN",
    "UNGUARDED_STROKE_MARGIN",
    "mpc_design",
]

#: The prediction horizon must see at least this much time (the seat's
#: 1.5 Hz mode has a 0.1 s quarter period; the occupant's 4-6 Hz modes are
#: settled by then).
MIN_HORIZON_S = 0.25
#: The force MPCs' (mpc-osqp, mpc-casadi, mpc-casadi-nlp) default constraint horizon, s: 25 steps at
#: 500 Hz, 13 at 250 Hz.  With the DARE solution as terminal cost an MPC of N steps is "N constrained
#: moves, then the unconstrained LQR".  On the model's forecast a long horizon let the stationary floor
#: model drive the first move (0.05 s before issue 23's sixth pass, which left the stops to the end-stop
#: guard, :mod:`controllers.endstop`); with the default :data:`DEFAULT_STROKE_FORECAST` the rows see a
#: still floor, keep the LQG's law on the bumps and brake the pulse and the ride's shocks themselves
#: (docs/controllers.md, "Shocks", sixth pass).  semi-mpc keeps MIN_HORIZON_S.
#: Since issue 23's tenth shock pass 0.05 s again (25 steps at 500 Hz, 13 at 250 Hz), with the guard's floor credit
#: and gradual engagement: at 0.084 s the still-floor rows bound on a 15 cm bump and a 10 cm pothole
#: (benchmarks/shock_variety.toml, MPC 1.17 x passive's VDV and 1.38 x the LQG's on the realistic 15 cm bump),
#: at 0.05 s they leave the bumps to the LQG's law and the guard (0.844 x, the LQG's), for a longer brake on the
#: ride's shocks (studies/shocks.toml realistic ride 0.517 -> 0.611 x passive, seed 1).
ACTIVE_HORIZON_S = 0.05
#: The rate the MPC families run at unless told otherwise, Hz, and the shipped studies run them at
#: (studies/passive_vs_active.toml, shocks.toml): the LQG's rate, so that the MPC's unconstrained law,
#: its Kalman filter and its end-stop guard are the LQG's exactly (with no row active the first move is
#: the LQR's).  At 250 Hz the same law is worse on shocks, the MPC's constraints having no part in it
#: (issue 23; 10 s probe, docs/controllers.md "Shocks"): the 250 Hz LQG and the 250 Hz MPC gave the same
#: figures to the digit (10 cm bump 0.670 ideal, 1.401 realistic; realistic 5 cm bump 0.837, pothole
#: 0.892), the 500 Hz LQG and the 500 Hz MPC 0.522, 1.217, 0.690, 0.736.  ACTIVE_HORIZON_S was 25 steps
#: at 500 Hz then; `benchmarks/bench_mpc.py --rate 500 --skip-peers` timed `mpc-osqp` at 0.008 ms median,
#: 0.29 ms p99 per step (the period is 2 ms) and its C export at 0.005 / 0.014 ms.  Earlier (0.25 s
#: horizon, before the guard): SEAT 0.398 at 100 Hz (N = 25), 0.329 at 250 Hz, 0.299 at 500 Hz on the
#: realistic truth (EM1, 20 s, `benchmarks/export_acceptance.py`).
DEFAULT_RATE_HZ = CONTROLLER_RATE_HZ
_KN = 1000.0
#: The slack variable is e' = kappa e (e: worst stroke violation as a fraction of the limit).
_SLACK_SCALE = 10.0


#: The stroke rows' predictions (:attr:`MpcOptions.stroke_forecast`).
STROKE_FORECASTS = ("model", "floor-stops", "floor-stops-plan")
#: The force MPCs' default stroke forecast (issue 23, sixth pass: made the default at :data:`ACTIVE_HORIZON_S`).
DEFAULT_STROKE_FORECAST = "floor-stops-plan"
#: The design model's blocks that are the floor's disturbance (:mod:`controllers.design_model`): the
#: shaping filter of the floor class and the slow floor drift.  Neither has an input but white noise, so
#: set to zero they stay zero over the whole prediction.
FLOOR_BLOCKS = ("filter", "drift")


def floor_state_mask(model) -> np.ndarray:
    """1 on the design model's states that are not the floor's disturbance, 0 on those that are.

    Parameters
    ----------
    model : controllers.design_model.DesignModel

    Returns
    -------
    ndarray, shape (n,)
        ``mask * X`` is the state with the floor's shaping-filter and drift states (:data:`FLOOR_BLOCKS`) zeroed.
    """
    mask = np.ones(model.n_states)
    for name in FLOOR_BLOCKS:
        if name in model.blocks:
            mask[model.blocks[name]] = 0.0
    return mask


def stroke_forecast_terms(model, stroke_forecast: str, h_uu: np.ndarray, f_ux: np.ndarray):
    """What a stroke forecast changes in the stroke rows' prediction: ``(mask, K_unc)``.

    Parameters
    ----------
    model : controllers.design_model.DesignModel
    stroke_forecast : str
        One of :data:`STROKE_FORECASTS`.
    h_uu, f_ux : ndarray
        The condensed cost's force Hessian and state-force term (any common scale): the unconstrained
        plan is ``U* = K_unc X0`` with ``K_unc = -h_uu^-1 f_ux``.

    Returns
    -------
    mask : ndarray or None
        :func:`floor_state_mask` (``None`` for ``"model"``: the whole state).
    K_unc : ndarray or None
        The unconstrained plan's gain, for ``"floor-stops-plan"`` (whose rows take its answer to the
        floor's states, ``K_unc diag(1 - mask)``, out of the force); else ``None``.

    Raises
    ------
    InputError
        An unknown forecast.
    """
    if stroke_forecast == "model":
        return None, None
    if stroke_forecast not in STROKE_FORECASTS:
        raise InputError(f"MPC: stroke_forecast {stroke_forecast!r} is not one of {', '.join(STROKE_FORECASTS)}")
    k_unc = -np.linalg.solve(h_uu, f_ux) if stroke_forecast == "floor-stops-plan" else None
    return floor_state_mask(model), k_unc


#: CasADi ``conic`` plugins the MPCs may be built on.
CONIC_SOLVERS = ("daqp", "qpoases", "osqp", "qrqp", "hpipm", "proxqp", "highs")


#: DAQP's primal tolerance here (its default, 1e-6, is on its normalised rows).  With the default, on the
#: test's 2.5x EM1 run of a design with a price on the high-passed force, DAQP's answer stood 2.2e-7 outside a
#: stroke row (in fractions of the stroke limit: 10 nm) that the exact solution holds, so its first move was
#: 0.85 mN from the KKT point the guessed active set verifies, and the closed loops drifted 2.0e-3 N apart;
#: at 1e-9 the Python and C builds, with and without the guess, agree to 1.6e-9 N on three such runs, with no
#: fallback.  The single-precision C keeps DAQP's default (:mod:`controllers.export.c_mpc`).
DAQP_PRIMAL_TOL = 1e-9


def conic_options(solver: str) -> dict:
    """Options of a CasADi ``conic`` solver for a real-time MPC: quiet, and no exception on failure.

    A failed solve returns its iterate (the caller checks the solver's flag and falls back); OSQP
    is asked for tight tolerances and polishing, hpipm for no warm start, and DAQP for a primal
    tolerance of :data:`DAQP_PRIMAL_TOL` (its default 1e-6 acts on its internally normalised rows
    and lets its answer stand just outside a row the exact solution holds: docs/export.md).

    Parameters
    ----------
    solver : str
        One of :data:`CONIC_SOLVERS`.

    Returns
    -------
    dict
    """
    opts = {"error_on_fail": False}
    if solver == "qpoases":
        opts.update(printLevel="none", sparse=False)
    elif solver == "osqp":
        opts["osqp"] = {"verbose": False, "eps_abs": 1e-9, "eps_rel": 1e-9, "polishing": True}
    elif solver == "daqp":
        opts["daqp"] = {"primal_tol": DAQP_PRIMAL_TOL}
    elif solver == "qrqp":
        opts.update(print_iter=False, print_header=False)
    elif solver == "hpipm":
        opts["hpipm"] = {"warm_start": False}
    return opts


@dataclass(frozen=True)
class MpcOptions:
    """Options of the MPC families beyond :class:`~controllers.options.CommonOptions`."""

    horizon: int
    """Prediction horizon N, steps (the families' default: ceil(:data:`ACTIVE_HORIZON_S` x rate), 25 at 500 Hz)."""
    slew_limit_n_per_s: float | None = None
    """|du/dt| <= this, N/s; ``None``: no slew limit."""
    stroke_penalty: float = 100.0
    """Exact-penalty price rho of the stroke slack (on the normalised cost)."""
    stroke_margin: float = 0.95
    """The QP keeps |stroke| <= stroke_margin * s_max: room for what the prediction cannot see
    (the filter's estimate error, an unmodelled bump, the motion between samples).  The families'
    default is :func:`default_stroke_margin`: 1 with the end-stop guard (which plans its stop 2 mm
    short, so the rows are the fallback behind it), 0.95 without."""
    stroke_forecast: str = DEFAULT_STROKE_FORECAST
    """What the stroke rows predict from (default ``"floor-stops-plan"``, :data:`DEFAULT_STROKE_FORECAST`;
    ``"model"`` before issue 23's sixth pass): ``"model"`` the design model's whole state (the floor's
    shaping-filter and drift states forecast the floor's stationary motion), ``"floor-stops"`` the
    same state with the floor's disturbance states set to zero (the stroke if the floor stopped
    accelerating at this sample: what a causal controller can plan against), ``"floor-stops-plan"`` that
    state with the unconstrained plan's answer to the floor's forecast also taken out of the force (the
    rows see the plan's correction on a still floor).  The cost keeps the whole model either way, so with
    no row active the first move is the LQR's (:data:`STROKE_FORECASTS`; docs/controllers.md, "Shocks",
    sixth pass)."""


@dataclass(frozen=True)
class CondensedQp:
    """Condensed QP matrices (see the module docstring)."""

    h: np.ndarray
    """Hessian of 0.5 z'Hz, z = [U (kN), e'], shape (N+1, N+1)."""
    fx: np.ndarray
    """Linear term g = fx @ X0 + g0, shape (N+1, n)."""
    g0: np.ndarray
    """Constant linear term (the slack price)."""
    g: np.ndarray
    """Stroke rows on U (divided by s_max), shape (N, N)."""
    gx: np.ndarray
    """Stroke rows on X0 (divided by s_max), shape (N, n)."""
    sx: np.ndarray
    """State prediction from X0, shape ((N+1) n, n)."""
    su: np.ndarray
    """State prediction from U (kN), shape ((N+1) n, N)."""
    u_max: float
    """Force bound, kN."""
    slew_max: float | None
    """Bound on |u_k - u_{k-1}|, kN per step, or None."""
    cost_scale: float
    """The cost was divided by this."""
    slack_coef: float
    """Coefficient 1/kappa of the scaled slack in the stroke rows: ``|G U + Gx X0| <= 1 + slack_coef e'``."""


def stacked_prediction(ad: np.ndarray, b: np.ndarray, horizon: int) -> tuple[np.ndarray, np.ndarray]:
    """The stacked states ``x_0..x_N = Sx x_0 + Su u`` of ``x_{k+1} = ad x_k + b u_k`` over ``horizon`` steps.

    Parameters
    ----------
    ad : ndarray, shape (n, n)
    b : ndarray, shape (n,)
        The input's column (the force's, or another input held over each sample).
    horizon : int
        N.

    Returns
    -------
    sx : ndarray, shape ((N+1) n, n)
    su : ndarray, shape ((N+1) n, N)
    """
    n, N = ad.shape[0], int(horizon)
    sx = np.zeros(((N + 1) * n, n))
    su = np.zeros(((N + 1) * n, N))
    sx[:n] = np.eye(n)
    for k in range(1, N + 1):
        sx[k * n:(k + 1) * n] = ad @ sx[(k - 1) * n:k * n]
        su[k * n:(k + 1) * n] = ad @ su[(k - 1) * n:k * n]
        su[k * n:(k + 1) * n, k - 1] = b
    return sx, su


def stacked_cost(design: ObserverDesign, horizon: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The design's sampled cost over ``horizon`` steps on the stacked states and forces (N):
    ``J = X' Qbar X + 2 X' Nbar U + U' Rbar U``, with the DARE solution as the terminal cost.

    Parameters
    ----------
    design : ObserverDesign
    horizon : int
        N.

    Returns
    -------
    qbar : ndarray, shape ((N+1) n, (N+1) n)
    nbar : ndarray, shape ((N+1) n, N)
    rbar : ndarray, shape (N, N)
    """
    d = design.sampled
    n, N = d.ad.shape[0], int(horizon)
    qbar = np.zeros(((N + 1) * n, (N + 1) * n))
    nbar = np.zeros(((N + 1) * n, N))
    for k in range(N):
        qbar[k * n:(k + 1) * n, k * n:(k + 1) * n] = d.cost_q
        nbar[k * n:(k + 1) * n, k] = d.cost_n[:, 0]
    qbar[N * n:, N * n:] = design.riccati
    return qbar, nbar, np.kron(np.eye(N), d.cost_r)


def condense(design: ObserverDesign, horizon: int, force_limit_n: float, stroke_limit_m: float,
             slew_limit_n_per_s: float | None, stroke_penalty: float, stroke_margin: float = 1.0,
             stroke_forecast: str = "model") -> CondensedQp:
    """Build the condensed QP of the sampled design model.

    ``stroke_forecast = "floor-stops"`` builds the stroke rows' state part ``Gx`` on the state with the
    floor's disturbance states zeroed (:func:`floor_state_mask`): ``Gx = Cs Sx diag(mask)``, the stroke the
    model predicts if the floor stops accelerating at this sample; ``"floor-stops-plan"`` also subtracts
    the unconstrained plan's answer to the floor's states, ``Gx = Cs Sx diag(mask) - G K_unc diag(1 - mask)``
    (``U* = K_unc X0``); ``"model"`` (this function's default; the MPC families' is
    :data:`DEFAULT_STROKE_FORECAST`) on the whole state.  The cost, ``G``, ``Sx`` and ``Su`` are the
    same either way, and so is the QP's shape (the C export reads the same arrays).

    Returns
    -------
    CondensedQp
    """
    d = design.sampled
    n, N = d.ad.shape[0], int(horizon)
    sx, su = stacked_prediction(d.ad, d.bd[:, 0] * _KN, N)
    qbar, nbar, rbar = stacked_cost(design, N)
    nbar, rbar = nbar * _KN, rbar * _KN * _KN   # per kN
    huu = su.T @ qbar @ su + su.T @ nbar + nbar.T @ su + rbar
    huu = huu + huu.T  # 2 x symmetric part: the Hessian of the quadratic form
    fux = 2.0 * (su.T @ qbar @ sx + nbar.T @ sx)
    scale = float(np.abs(huu).max())
    h = np.zeros((N + 1, N + 1))
    h[:N, :N] = huu / scale
    h[N, N] = 1.0  # keeps H positive definite (dense active-set solvers need it)
    fx = np.zeros((N + 1, n))
    fx[:N] = fux / scale
    g0 = np.zeros(N + 1)
    g0[N] = float(stroke_penalty) / _SLACK_SCALE
    crow, _ = design.model.row("stroke")
    cs = np.kron(np.eye(N + 1), crow[None, :])[1:]  # stroke at k = 1..N
    g = cs @ su / (stroke_margin * stroke_limit_m)
    gx = cs @ sx / (stroke_margin * stroke_limit_m)
    mask, k_unc = stroke_forecast_terms(design.model, stroke_forecast, huu, fux)
    if mask is not None:
        gx = gx * mask[None, :]
        if k_unc is not None:
            # The unconstrained plan's answer to the floor's forecast, K_unc (1 - mask) X0, is taken out of U
            # too: the rows see the stroke of the plan's correction on a still floor.
            gx = gx - (g @ k_unc) * (1.0 - mask)[None, :]
    slew = None if slew_limit_n_per_s is None else slew_limit_n_per_s * d.period_s / _KN
    return CondensedQp(h, fx, g0, g, gx, sx, su, force_limit_n / _KN, slew, scale, 1.0 / _SLACK_SCALE)


#: Options of every MPC family (the common ones, the MPC's own, the sensor noise).
MPC_OPTION_NAMES = COMMON_OPTION_NAMES + ("horizon", "slew_limit_n_per_s", "stroke_penalty", "stroke_margin",
                                          "stroke_forecast") \
    + NOISE_OPTION_NAMES + GUARD_OPTION_NAMES + STIFFENING_OPTION_NAMES
#: Type and search range of the MPC options: ``horizon`` an integer number of steps (at most 500,
#: :func:`pop_horizon`), the slew limit and stroke penalty over their decades, the margin a fraction.
MPC_OPTION_SPECS = {**COMMON_OPTION_SPECS, **NOISE_OPTION_SPECS, **GUARD_OPTION_SPECS, **STIFFENING_OPTION_SPECS,
                    "horizon": OptionSpec("int", 1, 500), "slew_limit_n_per_s": OptionSpec("float", 10.0, 1.0e7, "log"),
                    "stroke_penalty": OptionSpec("float", 1e-2, 1.0e6, "log"),
                    "stroke_margin": OptionSpec("float", 0.05, 1.0),
                    "stroke_forecast": OptionSpec("str")}


def pop_horizon(opts: dict, owner: str, rate_hz: float, horizon_s: float = MIN_HORIZON_S,
                min_steps: int = 25, min_horizon_s: float | None = MIN_HORIZON_S) -> int:
    """Take ``horizon`` (steps) out of ``opts``: by default the fewest steps that cover
    ``horizon_s``, and at least ``min_steps``.

    ``horizon_s`` and ``min_horizon_s`` are :data:`MIN_HORIZON_S` for semi-mpc; the force MPCs pass
    :data:`ACTIVE_HORIZON_S`, 1 and ``None`` (any horizon: the DARE terminal cost makes every
    horizon the LQR's beyond it).

    Raises
    ------
    InputError
        A horizon that is not a positive integer, shorter than ``min_horizon_s`` or longer than 500 steps.
    """
    default_h = max(int(min_steps), int(math.ceil(horizon_s * rate_hz - 1e-9)))
    h = integer(f"controller '{owner}'", "horizon", opts.pop("horizon", default_h), minimum=1, kind="option")
    if min_horizon_s is not None and h / rate_hz < min_horizon_s - 1e-12:
        raise InputError(f"controller '{owner}': horizon {h} steps at {rate_hz:g} Hz sees {h / rate_hz:g} s; "
                         f"it must cover at least {MIN_HORIZON_S} s ({int(math.ceil(MIN_HORIZON_S * rate_hz))} steps)")
    if h > 500:
        raise InputError(f"controller '{owner}': horizon {h} steps is more than 500: the condensed QP would be "
                         f"too large to solve in real time")
    return h


#: The QP's stroke margin with the end-stop guard on and off (:func:`default_stroke_margin`).
GUARDED_STROKE_MARGIN, UNGUARDED_STROKE_MARGIN = 1.0, 0.95


def default_stroke_margin(guard_options: dict) -> float:
    """The default ``stroke_margin``: 1 when the end-stop guard is on (the default), 0.95 when it is off.

    Why: the guard brakes to stop ``endstop_margin_m`` (2 mm) short of the stop, so rows at 0.95 x the
    travel (47.5 mm of 50) bound inside the guard's own plan and braked the seat where the guard would
    not: on benchmarks/shock_seeds.py's shock rides (studies/shocks.toml, seeds 1-6, realistic truth) the
    MPC's seat VDV was up to 1.051 x the LQG's, and 1.000 x at 1 (docs/controllers.md, "Shocks", eleventh
    pass).  Without the guard the rows are the only brake and keep their room.

    Parameters
    ----------
    guard_options : dict
        The guard's options as given (:func:`controllers.endstop.split_guard_options`).

    Returns
    -------
    float
    """
    return GUARDED_STROKE_MARGIN if guard_options.get("endstop_guard", True) is not False else UNGUARDED_STROKE_MARGIN


def pop_mpc_options(opts: dict, owner: str, rate_hz: float, stroke_margin: float = UNGUARDED_STROKE_MARGIN) -> MpcOptions:
    """Take ``horizon``, ``slew_limit_n_per_s``, ``stroke_penalty``, ``stroke_margin`` and
    ``stroke_forecast`` out of ``opts``.

    Defaults: ``horizon`` ceil(:data:`ACTIVE_HORIZON_S` x rate) (25 steps at 500 Hz, 13 at 250 Hz),
    ``stroke_forecast`` :data:`DEFAULT_STROKE_FORECAST` (``"floor-stops-plan"``), the penalty 100, the
    margin ``stroke_margin`` (the families pass :func:`default_stroke_margin`).

    Raises
    ------
    InputError
        A horizon that is not a positive integer or longer than 500 steps; a non-positive slew limit or
        penalty; a margin outside (0, 1]; an unknown stroke forecast.
    """
    who = f"controller '{owner}'"
    h = pop_horizon(opts, owner, rate_hz, ACTIVE_HORIZON_S, 1, None)
    slew = opts.pop("slew_limit_n_per_s", None)
    if slew is not None:  # None: no slew limit
        slew = positive_number(who, "slew_limit_n_per_s", slew, "N/s", kind="option")
    rho = positive_number(who, "stroke_penalty", opts.pop("stroke_penalty", 100.0), kind="option")
    margin = number_in_interval(who, "stroke_margin", opts.pop("stroke_margin", stroke_margin), 0.0, 1.0,
                                kind="option")
    forecast = opts.pop("stroke_forecast", DEFAULT_STROKE_FORECAST)
    if forecast not in STROKE_FORECASTS:
        raise InputError(f"{who}: option 'stroke_forecast' is {forecast!r}; it must be one of "
                         f"{', '.join(repr(f) for f in STROKE_FORECASTS)}")
    return MpcOptions(h, slew, rho, margin, forecast)


def mpc_design(context, options: dict, owner: str, extra: tuple[str, ...] = ()):
    """Validate the options and build the LQG design and condensed QP an MPC needs.

    Parameters
    ----------
    context : DesignContext
    options : dict
        All factory options; unknown ones raise.
    owner : str
    extra : tuple of str
        Option names the family handles itself (left in the returned dict).

    Returns
    -------
    design : ObserverDesign
    qp : CondensedQp
    mpc_options : MpcOptions
    rest : dict
        The family's own options.
    """
    opts, guard = split_guard_options(options)  # the factory attaches the guard and the stiffening (attach_guards)
    pop_stiffening_options(opts, owner)  # checked here, before the design
    common: CommonOptions = pop_common_options(opts, owner, ACTIVE_DEFAULTS)
    rate = float(context.controller_rate_hz)
    mo = pop_mpc_options(opts, owner, rate, default_stroke_margin(guard))
    noise = pop_noise_options(opts, owner, context)
    rest = {k: opts.pop(k) for k in extra if k in opts}
    if opts:  # a factory that did not declare every option it takes
        raise InputError(f"controller '{owner}': unknown option(s) {', '.join(sorted(opts))}")
    model = common.model(context)
    design = tuned_design(model, DEFAULT_SENSORS, noise, common, rate, owner)
    qp = condense(design, mo.horizon, context.force_limit_n, context.stroke_limit_m, mo.slew_limit_n_per_s,
                  mo.stroke_penalty, mo.stroke_margin, mo.stroke_forecast)
    return design, qp, mo, rest


def attach_guards(controller, options: dict, owner: str, context):
    """Put the end-stop guard and the stroke stiffening (:mod:`controllers.endstop`, :mod:`controllers.stiffening`)
    of the factory's ``options`` on an MPC, as the LQG has them.

    Returns
    -------
    MpcController
        ``controller``.
    """
    _, guard = split_guard_options(options)
    stiffening = pop_stiffening_options({k: options[k] for k in STIFFENING_OPTION_NAMES if k in options}, owner)
    return attach_stiffening(attach_guard(controller, guard, owner, context), stiffening, owner)


@dataclass(frozen=True)
class ConicQp:
    """The condensed QP in CasADi's ``conic`` form, as ``mpc-casadi`` builds it
    (:meth:`controllers.mpc_casadi.CasadiQpMpc.conic_form`): ``min 0.5 z'Hz + g'z``, ``lba <= A z <= uba``,
    ``lbx <= z <= ubx``, ``z = [U (kN), e']``."""

    solver: str
    """The CasADi conic plugin of :attr:`function` (``"daqp"``, ``"qrqp"``, ...)."""
    rows: np.ndarray
    """``A``, (na, N + 1): the stroke rows' upper sides ``G U - e'/kappa`` (N), their lower sides
    ``-G U - e'/kappa`` (N), then the slew rows ``u_k - u_{k-1}`` (N, with a slew limit); no unit
    (stroke in fractions of the limit, slew in kN per step)."""
    lbx: np.ndarray
    """Lower bounds of z, (N + 1,): ``-u_max`` (kN) on U, 0 on e'."""
    ubx: np.ndarray
    """Upper bounds of z, (N + 1,): ``u_max`` (kN) on U, ``inf`` on e'."""
    function: object
    """``casadi.Function`` x0, u_prev (kN) -> ``[z, lam_a, lam_x, g, lba, uba]`` (one column): the
    solve with H, A and the state-to-vector matrices as constants (what the C code is generated from)."""


@dataclass(frozen=True)
class ActiveSetTables:
    """The reduced KKT solve on a guessed active set, as ``mpc-osqp`` sets it up once
    (:meth:`controllers.mpc_osqp.OsqpMpc.active_set_tables`, its step 2).

    Its rows are ``A z`` with ``A = [I 0; e_N'; G -c; -G -c; slew]`` (m rows); the distance of every
    row to its bounds is ``v = [u - A z; A z - l]`` (2 m entries, >= 0 when met), entry ``i`` the
    upper side of row ``i`` and entry ``m + i`` its lower side.
    """

    rows: np.ndarray
    """``A``, (m, N + 1): the force bounds (N), ``e' >= 0``, the stroke rows' upper and lower sides
    (N each), the slew rows (N, with a slew limit)."""
    z_free_0: np.ndarray
    """(N + 1,): the constant part of the unconstrained minimiser ``z* = -H^-1 q`` (zero on U)."""
    bounded: np.ndarray
    """(2 m,) bool: the entries of ``v`` whose bound is finite."""
    shift: np.ndarray
    """(2 m,) int: the entry of ``v`` each entry becomes one sample later (the active set's warm start)."""
    sign: np.ndarray
    """(2 m,): +1 on the upper sides, -1 on the lower sides."""
    v_x: np.ndarray
    """(2 m, n): ``v`` at ``z*`` is ``v_x X0 + v_0`` (plus ``u_-1`` on :attr:`slew_entries`)."""
    v_0: np.ndarray
    """(2 m,): see :attr:`v_x`."""
    gram: np.ndarray
    """(m, m): ``A H^-1 A'``."""
    hinv_at: np.ndarray
    """(N + 1, m): ``H^-1 A'``."""
    slew_entries: tuple | None
    """The two entries of ``v`` the last force ``u_-1`` (kN) moves (+ and -: the first slew row's
    sides), or ``None`` without a slew limit."""
    slack_entry: int
    """The entry of ``v`` of ``e' >= 0``."""


@dataclass(frozen=True)
class MpcExportData:
    """What an MPC's C export reads of the controller (:meth:`MpcController.export_data`); the pc export
    adds :meth:`controllers.mpc_casadi.CasadiQpMpc.conic_form` and
    :meth:`controllers.mpc_osqp.OsqpMpc.active_set_tables` of the same design.  Forces in N where a name
    says ``_n``; the QP's variables in kN and its stroke rows in fractions of the stroke limit."""

    name: str
    """The controller's name (for the files' comments)."""
    measurement_names: tuple
    """What ``y`` holds, in order (SI: m/s^2, m)."""
    sample_time_s: float
    """The controller's period, s."""
    ad: np.ndarray
    """(n, n): the sampled design model, ``x_{k+1} = Ad x_k + Bd u_k``."""
    bd: np.ndarray
    """(n,): its force input, per N."""
    filter_gain: np.ndarray
    """(n, ny): the Kalman gain ``L`` of ``x0 = x_pred + L (y - Cm x_pred - Dm u_-1)``."""
    cm: np.ndarray
    """(ny, n): the measurements' state rows."""
    dm: np.ndarray
    """(ny,): the measurements' force column, per N."""
    qp: CondensedQp
    """The condensed QP (:func:`controllers.mpc.condense`): H, the linear term, the stroke rows, the
    predictions, the force bound and slew bound in kN, the slack."""
    force_limit_n: float
    """The command is clipped to +- this, N (``qp.u_max`` in N)."""
    slew_limit_n_per_step: float | None
    """``|u_k - u_{k-1}|`` is clipped to this, N per sample (``qp.slew_max`` in N), or ``None``."""
    guard: object
    """The end-stop guard after the first move (:class:`controllers.endstop.EndstopGuard`), or ``None``."""
    stiffening_gain: object = None
    """The stiffening gain on the filtered state (:attr:`MpcController.stiffening_gain`), or ``None``."""

    @property
    def horizon(self) -> int:
        """N, steps."""
        return self.qp.h.shape[0] - 1

    @property
    def n_states(self) -> int:
        """n, the design model's states."""
        return self.ad.shape[0]


class MpcController(Controller):
    """Kalman filter + receding-horizon QP; subclasses provide :meth:`_solve`.

    Parameters
    ----------
    design : ObserverDesign
        The LQG design the MPC runs on (its filter, sampled model and cost,
        DARE solution); kept as :attr:`~controllers.base.Controller.design`,
        whose ``predicted`` figures (the unconstrained loop's) are
        :attr:`~controllers.base.Controller.predicted`.
    qp : CondensedQp
        The condensed QP (:func:`condense`), kept as ``qp``.
    options : MpcOptions
        Kept as ``options``.
    name : str
        For results and error messages.

    Attributes
    ----------
    fallback_count : int
        Steps since :meth:`reset` on which the solver failed and the shifted
        previous plan was applied.
    solve_times_s : list of float
        Wall time of each :meth:`_solve` call since :meth:`reset` (for the
        benchmark; never asserted in tests).
    solve_cpu_times_s : list of float
        The same calls' CPU time of this thread (tells solver time from time
        the thread spent preempted on a loaded machine).
    """

    def __init__(self, design: ObserverDesign, qp: CondensedQp, options: MpcOptions, name: str):
        self.design = design
        self.qp = qp
        self.options = options
        self._name = name
        self.measurement_names = tuple(design.measurements)
        self.sample_time_s = design.sampled.period_s
        d = design.sampled
        self._ad, self._bd = d.ad, d.bd[:, 0]
        self._l, self._cm, self._dm = design.filter_gain, design.cm, design.dm[:, 0]
        self._u_max_n = qp.u_max * _KN
        self._slew_n = None if qp.slew_max is None else qp.slew_max * _KN
        #: The end-stop guard after the first move (:mod:`controllers.endstop`), or None.
        self.guard = None
        #: The stiffening gain ``dK`` on the filtered state (the stiffening force is ``dK x0``, N;
        #: :mod:`controllers.stiffening`), or None.
        self.stiffening_gain = None
        self.reset()

    def set_guard(self, guard) -> None:
        """Put an end-stop guard after the first move (factories only); the filter predicts with the
        guarded force."""
        self.guard = guard
        guard.reset()

    @property
    def name(self) -> str:
        """Name for results and error messages."""
        return self._name

    @property
    def horizon(self) -> int:
        """Prediction horizon N, steps."""
        return self.options.horizon

    def reset(self) -> None:
        """Zero the filter state, the last force and the plan; zero the counters."""
        n = self._ad.shape[0]
        self._x_pred = np.zeros(n)
        self._u_prev = 0.0
        self._plan = np.zeros(self.qp.h.shape[0] - 1)
        self.fallback_count = 0
        self.solve_times_s = []
        self.solve_cpu_times_s = []
        if getattr(self, "guard", None) is not None:
            self.guard.reset()
        self._reset_solver()

    def _reset_solver(self) -> None:
        """Forget warm-start information (override when the solver keeps some)."""

    @abc.abstractmethod
    def _solve(self, x0: np.ndarray, u_prev_kn: float) -> tuple[bool, np.ndarray]:
        """Solve the QP from state ``x0``; return (success, plan U in kN)."""

    def estimate(self, measurement: np.ndarray) -> np.ndarray:
        """Filtered state from the measurement (measurement update only)."""
        innov = measurement - self._cm @ self._x_pred - self._dm * self._u_prev
        return self._x_pred + self._l @ innov

    def first_move(self, x0: np.ndarray, u_prev_n: float = 0.0) -> float:
        """First force (N) of the plan from a given filtered state (no filter update, no fallback)."""
        ok, plan = self._solve(np.asarray(x0, dtype=float), u_prev_n / _KN)
        if not ok:
            raise InputError(f"{self.name}: the solver failed on this state")
        return float(plan[0] * _KN)

    def step(self, measurement: np.ndarray) -> float:
        """Filter, solve, apply the first move (or the shifted plan on failure)."""
        x0 = self.estimate(np.asarray(measurement, dtype=float))
        c0, t0 = time.thread_time(), time.perf_counter()
        ok, plan = self._solve(x0, self._u_prev / _KN)
        self.solve_times_s.append(time.perf_counter() - t0)
        self.solve_cpu_times_s.append(time.thread_time() - c0)
        if not ok or not np.all(np.isfinite(plan)):
            plan = np.concatenate([self._plan[1:], self._plan[-1:]])
            self.fallback_count += 1
        self._plan = plan
        u = float(plan[0]) * _KN
        if self._slew_n is not None:
            u = min(max(u, self._u_prev - self._slew_n), self._u_prev + self._slew_n)
        u = min(max(u, -self._u_max_n), self._u_max_n)
        if self.guard is not None:
            stiff = 0.0 if self.stiffening_gain is None else float(self.stiffening_gain @ x0)
            u = self.guard.apply(u, measurement, stiff)
        self._x_pred = self._ad @ x0 + self._bd * u
        self._u_prev = u
        return u

    def export_data(self) -> MpcExportData:
        """What a C export needs of this MPC, as public data: its filter, condensed QP, limits and guard.

        Returns
        -------
        MpcExportData
        """
        d = self.design
        return MpcExportData(
            name=self.name, measurement_names=tuple(self.measurement_names), sample_time_s=float(self.sample_time_s),
            ad=d.sampled.ad, bd=d.sampled.bd[:, 0], filter_gain=d.filter_gain, cm=d.cm, dm=d.dm[:, 0], qp=self.qp,
            force_limit_n=self._u_max_n, slew_limit_n_per_step=self._slew_n, guard=self.guard,
            stiffening_gain=self.stiffening_gain)

    def small_signal_law(self) -> LinearLaw:
        """The unconstrained law: the LQR on the same Kalman filter (equal to the LQG).

        Returns
        -------
        LinearLaw
            For :class:`workbench.simulation.frequency.SmallSignal`.
        """
        d = self.design
        return observer_law(d.sampled.ad, d.sampled.bd, d.gain, d.filter_gain, d.cm, d.dm)
