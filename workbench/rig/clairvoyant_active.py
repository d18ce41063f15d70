"""Bounds on an active seat's VDV: the force sequences that knew the floor's future.

How low can an active seat's VDV go on a shock?  Two yardsticks, both open-loop force
sequences optimised on the truth simulator's own recurrence:

(a) **clairvoyant**: the force may be anything within ``|F| <= force_limit_n`` at every
    period of the record, knowing the whole floor record in advance.  On a pulse it can
    pre-position the seat before the shock arrives, so it says little about what a
    causal law can reach;
(b) **from onset**: the force is the passive seat's (zero active force) before the
    first shock's onset and anything within the limit from it on (still knowing the
    future from there).

Why (b) bounds a causal controller without preview.  Such a controller's force at
``t`` is a function of the floor up to ``t``.  Before the onset the floor is still
(a bump's, a pothole's and a half-sine pulse's floor acceleration is exactly zero
before ``start_s``), so a controller at rest that applies no force to a still floor
(every linear law from a zero state, skyhook, LQG, an MPC at its zero reference)
applies zero force until the onset: its force sequence is one of the sequences (b)
searches.  From the onset (b) may choose any force, including the one that controller
applies, so (b) is at most that controller's VDV.  It is optimistic: it sees the whole
future after the onset, which no causal law does, so a causal law may stay well above
it; what it rules out is a target below it.  On a truth with sensor errors a controller applies a
small force before the onset (to the noise and biases it reads): strictly, (b) bounds the same law
on exact sensors.  A law that holds a force on a still floor
(pre-loading the seat in wait for shocks) is outside its premise.  With several onsets
(a ``shocks`` ride) (b) is free from the first one on and so also sees the later shocks
coming: still a lower bound, looser than one per shock.

Formulation.  Single shooting on :func:`workbench.rig.truth.run_truth`'s recurrence
(its sub-steps, the floor's triangle hold, the actuator's lag as states of the truth's
linear part, its delay as a shift by whole sub-steps, friction and end-stop forces
integrated by the truth stepper's Lawson-RK4 (:func:`workbench.rig.clairvoyant.lawson_substep`) through
:func:`workbench.rig.clairvoyant.effect_frame_force`, the laws the semi-active bound shares).  The force command is held over a period and
boxed in ``[-force_limit_n, force_limit_n]``, so the truth's saturation never acts.
The cost is the mean of the fourth power of the seat-frame acceleration (the study's
``seat.vdv_mps175`` signal) through the causal IIR Wk weighting
(:func:`workbench.iso.weighting.weighting_ss`), i.e. ``VDV**4 * fs / K``.  The stroke
limit ``|stroke_k| <= stroke_limit_m`` at every sample is kept by an augmented
Lagrangian (per-sample multipliers, the Powell-Hestenes-Rockafellar form for
inequalities), each inner problem solved by L-BFGS-B on the force box with the gradient
from one CasADi reverse sweep.  Why this and not CasADi+IPOPT: the box is exact in
L-BFGS-B, the stroke constraint is active on few samples so the multipliers settle in
a few outer rounds, and single shooting keeps ``periods`` variables (2500 for 10 s at
250 Hz) where a multiple-shooting NLP for IPOPT would carry every state at every
sub-step (~10^5 variables and equality constraints).  On the ideal truth the problem is
convex (the seat's acceleration and stroke are linear in the force, the cost a
4th power, the constraint a slab), so its answer is the global optimum; on the
realistic truth the friction's tanh makes it nonconvex (the end-stops at the stroke
limit exert no force inside it) and the answer is a local optimum, which is always a
point the clairvoyant (or from-onset) controller reaches.
"""

from __future__ import annotations

import math
import tempfile
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.optimize

from workbench.errors import InputError
from workbench.iso.weighting import weighting_ss
from workbench.physics.laws import delay_substeps
from workbench.rig.clairvoyant import (command_period, effect_frame_force, lawson_parts, lawson_substep,
                                       refuse_unmodelled)
from workbench.rig.model import INPUT_COLUMN, SIGNAL_ROW
from workbench.rig.replay import Replay
from workbench.rig.truth import substep_map

__all__ = ["ActiveBound", "ReplayForce", "active_bound", "active_sweep", "free_periods", "jit_function",
           "lagrangian_lower_bound", "minimise_within_stroke", "stroke_limit_certificate"]

_WHO = "active bound"


@dataclass(frozen=True)
class ActiveBound:
    """What :func:`active_bound` found."""

    force_n: np.ndarray
    """The best force commands, one per period, N."""
    rate_hz: float
    """Their rate, Hz."""
    vdv_iir_mps175: float
    """The recurrence's VDV of the IIR-Wk-weighted seat acceleration at the best forces, m/s^1.75."""
    stroke_max_m: float
    """The recurrence's largest |stroke| at the best forces, m."""
    free: np.ndarray
    """Per period: True where the force was free, False where it was held at zero."""
    rounds: tuple
    """Per augmented-Lagrangian round: ``(penalty rho, VDV, largest stroke excess m, L-BFGS-B iterations, message)``."""
    seconds: float
    """Wall time of the optimisation, s."""
    certified_vdv_iir_mps175: float | None = None
    """A certified lower bound on the IIR VDV of every force sequence within the force limit (held at zero where
    :attr:`free` is False) whose stroke stays within the stroke limit itself, m/s^1.75
    (:func:`lagrangian_lower_bound`); None on a truth with nonlinear effects, where the problem is not convex."""


class ReplayForce(Replay):
    """An active 'controller' that plays a fixed list of force commands (one per period).

    :class:`~workbench.rig.replay.Replay` commanding the actuator force.

    Parameters
    ----------
    force_n : array_like
        The commands, N; the last one is held past the end.
    sample_time_s : float
        The period they are held over, s.
    """

    name = "active-bound"

    def __init__(self, force_n, sample_time_s: float):
        super().__init__(force_n, sample_time_s)

    @property
    def force_n(self) -> np.ndarray:
        """The commands, N."""
        return self.commands


def jit_function(name, ins, outs, folder: str | None) -> ca.Function:
    """A CasADi function, compiled to C in ``folder`` when one is given and a compiler works, else interpreted.

    Parameters
    ----------
    name : str
        The function's name (and its C file's).
    ins, outs : list of casadi.MX
        Its inputs and outputs.
    folder : str or None
        Where the JIT writes its C and library (a private temporary folder); None: interpreted.

    Returns
    -------
    casadi.Function
    """
    if folder is not None:
        try:
            return ca.Function(name, ins, outs, {"jit": True, "compiler": "shell", "jit_name": name,
                                                 "jit_temp_suffix": True, "jit_cleanup": True,
                                                 "jit_options": {"flags": ["-O1"], "verbose": False,
                                                                 "directory": folder}})
        except RuntimeError:
            pass
    return ca.Function(name, ins, outs)


def free_periods(samples: int, fs: float, rate_hz: float, onsets_s=None) -> np.ndarray:
    """Which force periods are free: all (``onsets_s`` None), else those starting at or after the first onset.

    Parameters
    ----------
    samples : int
        Samples of the record.
    fs, rate_hz : float
        Sample rate and force rate, Hz.
    onsets_s : sequence of float, optional
        Shock onsets, s from the record's first sample.

    Returns
    -------
    ndarray of bool, shape (periods,)
    """
    every = command_period(fs, rate_hz, _WHO, "force")
    periods = -(-int(samples) // every)
    if onsets_s is None:
        return np.ones(periods, dtype=bool)
    onsets = np.asarray(list(onsets_s), dtype=float).ravel()
    if onsets.size == 0 or not np.all(np.isfinite(onsets)) or np.any(onsets < 0):
        raise InputError(f"{_WHO}: the shock onsets must be a non-empty list of finite times >= 0 s, got "
                         f"{list(onsets_s)!r}")
    start_s = np.arange(periods) * every / fs
    return start_s >= onsets.min() - 1e-9 / fs


def active_sweep(model, nonlinear, floor_acc_mps2, fs: float, rate_hz: float, force_limit_n: float,
                 substeps: int = 4, weighting: str = "Wk") -> ca.Function:
    """The truth's record under an active force, as a CasADi function of the force shares.

    Parameters
    ----------
    model : workbench.rig.model.RunModel
        The truth's linear part (:func:`workbench.rig.truth.truth_model`; its actuator lag included).
    nonlinear : sequence of Effect
        The truth's nonlinear effects (suspension friction and end-stops only).
    floor_acc_mps2 : ndarray, shape (K,)
        Floor acceleration at the samples, m/s^2.
    fs : float
        Sample rate, Hz.
    rate_hz : float
        Force rate, Hz (``fs`` a whole multiple of it).
    force_limit_n : float
        The force at share 1, N.
    substeps : int
        Sub-steps per sample (the truth simulator's; 1 is used without nonlinear effects, as it does).
    weighting : str
        Frequency weighting of the seat acceleration.

    Returns
    -------
    casadi.Function
        ``z`` (one share in [-1, 1] of ``force_limit_n`` per period) ->
        ``(mean of the weighted seat acceleration**4, seat acceleration per sample, stroke per sample)``.

    Raises
    ------
    InputError
        An effect the recurrence does not model, a rate that does not divide ``fs``, a record
        shorter than two samples, a force limit that is not positive and finite.
    """
    refuse_unmodelled(nonlinear, _WHO)
    every = command_period(fs, rate_hz, _WHO, "force")
    w = np.asarray(floor_acc_mps2, dtype=float)
    K = w.size
    if K < 2:
        raise InputError(f"{_WHO}: the floor record needs at least two samples")
    if not (math.isfinite(force_limit_n) and force_limit_n > 0):
        raise InputError(f"{_WHO}: the force limit must be positive and finite, got {force_limit_n!r} N")
    M = max(1, int(substeps)) if nonlinear else 1      # run_truth's rule
    phi, g_in, g1 = substep_map(model, fs, M)
    g0, gu = g_in["floor_acc"] - g1, g_in["force_cmd"]
    nx = phi.shape[0]
    delay_sub = delay_substeps(model.delay_s, 1.0 / (fs * M))   # run_truth's delay
    c_s, c_v = (model.c[SIGNAL_ROW[n]] for n in ("stroke", "stroke_vel"))
    cols = [INPUT_COLUMN[n] for n in ("floor_acc", "force_cmd", "frame_force")]
    rows = [SIGNAL_ROW[n] for n in ("seat_acc", "stroke")]
    out_c, out_d = model.c[rows], model.d[np.ix_(rows, cols)]
    wf = weighting_ss(weighting, fs_hz=fs)
    aw, bw, cw, dw = (np.asarray(m, dtype=float) for m in (wf.A, wf.B, wf.C, wf.D))
    nq = aw.shape[0]
    # One sample: [state, weighting filter] -> the same after it, and (weighted^4, seat acc, stroke).
    x, q = ca.SX.sym("x", nx), ca.SX.sym("q", nq)
    wj, uj = ca.SX.sym("w", M + 1), ca.SX.sym("u", M)
    f0 = effect_frame_force(nonlinear, ca.dot(c_s, x), ca.dot(c_v, x))
    # Recorded just after the force update: the floor now, the command acting in the first
    # sub-step, the frame force at the sample's start (run_truth's out_map).
    y = ca.mtimes(out_c, x) + ca.mtimes(out_d, ca.vertcat(wj[0], uj[0], f0))
    seat, stroke = y[0], y[1]
    yw = ca.mtimes(cw, q) + dw[0, 0] * seat
    xs = x
    if nonlinear:  # the truth stepper's Lawson-RK4 sub-steps
        parts = lawson_parts(model, fs, M)

        def force(xx, theta):
            return effect_frame_force(nonlinear, ca.dot(c_s, xx), ca.dot(c_v, xx))

        for i in range(M):
            fi = f0 if i == 0 else effect_frame_force(nonlinear, ca.dot(c_s, xs), ca.dot(c_v, xs))
            xs = lawson_substep(parts, xs, wj[i], wj[i + 1], uj[i], fi, force)
    else:  # a linear truth: the exact sub-step map
        for i in range(M):
            xs = ca.mtimes(phi, xs) + g0 * wj[i] + g1 * wj[i + 1] + gu * uj[i]
    sample = ca.Function("sample", [ca.vertcat(x, q), ca.vertcat(wj, uj)],
                         [ca.vertcat(xs, ca.mtimes(aw, q) + bw[:, 0] * seat),
                          ca.vertcat((yw ** 2) ** 2, seat, stroke)])
    wsub = np.interp(np.arange(K * M + 1) / M, np.arange(K), w)
    wcols = wsub[np.arange(M + 1)[:, None] + M * np.arange(K)[None, :]]    # (M + 1) x K: each sample's floor
    periods = -(-K // every)
    z = ca.MX.sym("z", periods)
    u = force_limit_n * ca.reshape(ca.repmat(ca.transpose(z), every, 1), 1, every * periods)[:, :K]
    # The command of sample k acts in sub-steps k M + delay .. k M + delay + M - 1 (run_truth's ucmd_sub).
    usub = ca.reshape(ca.repmat(u, M, 1), 1, M * K)
    if delay_sub:
        usub = ca.horzcat(ca.DM.zeros(1, delay_sub), usub)
    ucols = ca.reshape(usub[:, :K * M], M, K)
    start = np.zeros(nx + nq)   # at rest
    _, out = sample.mapaccum("sweep", K, [0], [0])(start, ca.vertcat(ca.DM(wcols), ucols))
    return ca.Function("active_sweep", [z], [ca.sum2(out[0, :]) / K, ca.transpose(out[1, :]),
                                             ca.transpose(out[2, :])])


def minimise_within_stroke(fg, cs, zs, bounds, K: int, L: float, stroke_limit_m: float, max_iter: int, rounds: int):
    """The augmented-Lagrangian rounds from each start; the best end (feasible first, then the lower cost).

    Parameters
    ----------
    fg : casadi.Function
        ``(z, lam, rho, scale) -> (augmented Lagrangian, its gradient)``.
    cs : casadi.Function
        ``z -> (cost, stroke per sample)``.
    zs : list of ndarray
        Starting points.
    bounds : list of (float, float)
        L-BFGS-B's box on each entry of ``z``.
    K : int
        How many stroke samples (one multiplier each).
    L : float
        The stroke the constraint keeps to, m (the limit less its margin).
    stroke_limit_m : float
        The limit itself, m (an end past it is infeasible).
    max_iter, rounds : int
        L-BFGS-B iterations per round; rounds at most.

    Returns
    -------
    tuple
        ``(key, z, cost, largest |stroke|, per round (rho, cost, excess, iterations, message), multipliers)``:
        the multipliers of ``(stroke / L)^2 - 1 <= 0`` for the unscaled cost after the last round (the
        round's ``lam`` times its cost scale), what :func:`lagrangian_lower_bound` takes.
    """
    best = None
    for z0 in zs:
        lam_v, rho_v, zk, log = np.zeros(K), 10.0, z0.copy(), []
        excess_prev, c_prev = math.inf, math.inf
        for _ in range(max(1, int(rounds))):
            # Each round's cost is scaled by its value at the round's start, so L-BFGS-B's relative
            # tolerances act on the cost as it is then (a VDV 50 times below passive's is a 4th power
            # 6e6 times smaller: unscaled, the default tolerances would stop it there at once).
            c_start = float(cs(zk)[0])
            sc = c_start if c_start > 0 else 1.0
            res = scipy.optimize.minimize(lambda v: tuple(np.asarray(a, dtype=float).ravel() if i else float(a)
                                                          for i, a in enumerate(fg(v, lam_v, rho_v, sc))),
                                          zk, jac=True, method="L-BFGS-B", bounds=bounds,
                                          options={"maxiter": int(max_iter), "maxcor": 30, "ftol": 1e-12,
                                                   "gtol": 1e-10})
            zk = np.clip(res.x, [b[0] for b in bounds], [b[1] for b in bounds])
            c, s = cs(zk)
            s = np.asarray(s).ravel()
            gv = (s / L) ** 2 - 1.0
            excess = float(np.max(np.abs(s)) - L)
            log.append((rho_v, float(c), max(excess, 0.0), int(res.nit), str(res.message)))
            new_lam = np.maximum(0.0, lam_v + rho_v * gv)
            settled = np.max(np.abs(new_lam - lam_v)) <= 1e-3 * max(1.0, np.max(new_lam))
            lam_v = new_lam
            if excess <= 0 and settled and abs(c_prev - float(c)) <= 1e-4 * float(c):
                break
            c_prev = float(c)
            if excess > 0.25 * excess_prev:
                rho_v *= 10.0
            excess_prev = max(excess, 0.0)
        c, s = cs(zk)
        smax = float(np.max(np.abs(np.asarray(s))))
        key = (smax > stroke_limit_m, float(c))   # feasible first, then the lower cost
        if best is None or key < best[0]:
            best = (key, zk, float(c), smax, tuple(log), sc * lam_v)
    return best


def lagrangian_lower_bound(lagrangian, z, multipliers, bounds) -> float:
    """A lower bound on ``min cost(z)`` over the box with ``g(z) <= 0``, from any point and multipliers (convex case).

    For multipliers ``mu >= 0``, ``min over the box and g <= 0 of cost >= min over the box of
    l(z) = cost(z) + mu . g(z)`` (weak duality: ``mu . g <= 0`` where ``g <= 0``).  When ``cost`` and every
    ``g`` are convex, ``l`` lies above its tangent at any point ``z0``, so ``min over the box of l >= l(z0) +
    sum_i min(dl_i (lo_i - z0_i), dl_i (hi_i - z0_i))`` (the Frank-Wolfe gap of a box).  At the optimiser's
    point and its last multipliers both inequalities are nearly tight; at any other point the bound is only
    looser, never wrong: a certificate that needs no trust in the optimiser's convergence.

    Parameters
    ----------
    lagrangian : casadi.Function
        ``(z, mu) -> (l(z), its gradient)``.
    z : ndarray
        A point in the box.
    multipliers : ndarray
        ``mu``, one per constraint; negative entries are taken as zero.
    bounds : list of (float, float)
        The box on each entry of ``z``.

    Returns
    -------
    float
        The lower bound on the cost (it may be negative, a bound that says nothing).
    """
    mu = np.maximum(np.asarray(multipliers, dtype=float).ravel(), 0.0)
    z = np.asarray(z, dtype=float).ravel()
    value, grad = lagrangian(z, mu)
    grad = np.asarray(grad, dtype=float).ravel()
    lo, hi = (np.array([b[i] for b in bounds], dtype=float) for i in (0, 1))
    return float(value) + float(np.sum(np.minimum(grad * (lo - z), grad * (hi - z))))


def stroke_limit_certificate(cost, stroke, z, stroke_limit_m: float, best, bounds, folder: str | None) -> float:
    """:func:`lagrangian_lower_bound` of ``cost`` under ``|stroke| <= stroke_limit_m`` at the optimiser's end.

    The constraint is the stroke limit itself (not the optimiser's margin), ``(stroke / limit)^2 - 1 <= 0``, and
    the point and multipliers are :func:`minimise_within_stroke`'s ``best``.  A bound only where ``cost`` and the
    stroke are convex and affine in ``z`` (a linear truth).

    Parameters
    ----------
    cost, stroke : casadi.MX
        The cost and the stroke at every constrained sample, as expressions of ``z``.
    z : casadi.MX
        The decision vector.
    stroke_limit_m : float
        The limit, m.
    best : tuple
        :func:`minimise_within_stroke`'s return.
    bounds : list of (float, float)
        The box on ``z``.
    folder : str or None
        :func:`jit_function`'s.

    Returns
    -------
    float
        The lower bound on the cost.
    """
    mu = ca.MX.sym("mu", stroke.size1())
    ell = cost + ca.dot(mu, (stroke / stroke_limit_m) ** 2 - 1.0)
    lg = jit_function("lagrangian", [z, mu], [ell, ca.gradient(ell, z)], folder)
    return lagrangian_lower_bound(lg, best[1], best[5], bounds)


def active_bound(model, nonlinear, floor_acc_mps2, fs: float, rate_hz: float, force_limit_n: float,
                 stroke_limit_m: float, onsets_s=None, starts=None, substeps: int = 4, max_iter: int = 300,
                 rounds: int = 8, weighting: str = "Wk", margin: float = 1e-3, jit: bool = True) -> ActiveBound:
    """The force sequence of least seat VDV within the force and stroke limits over a known record.

    Parameters
    ----------
    model, nonlinear, floor_acc_mps2, fs, rate_hz, force_limit_n, substeps, weighting
        As for :func:`active_sweep`.
    stroke_limit_m : float
        ``|stroke| <= stroke_limit_m`` at every sample, m.
    onsets_s : sequence of float, optional
        None: the clairvoyant bound (a), every period free.  Else the shock onsets, s: the
        from-onset bound (b), the force held at zero before the first one (:func:`free_periods`).
    starts : sequence of array_like, optional
        Force sequences (N per period) L-BFGS-B starts from (the best end is kept); zero force
        (the passive seat) when omitted.  Periods held at zero are zeroed, values clipped to the limit.
    max_iter : int
        L-BFGS-B iterations per round.
    rounds : int
        Augmented-Lagrangian rounds at most (it stops once the stroke is within the limit, the
        multipliers have settled and the cost moved by less than 1e-4 of itself over a round).
    margin : float
        The constraint is kept at ``(1 - margin) stroke_limit_m``, so the rounding left by the
        multipliers does not cross the limit itself.
    jit : bool
        Compile the cost and its gradient to C (CasADi's JIT with the system's C compiler: the
        same arithmetic about ten times faster); without a compiler CasADi's virtual machine runs them.

    Returns
    -------
    ActiveBound
    """
    if not (math.isfinite(stroke_limit_m) and stroke_limit_m > 0):
        raise InputError(f"{_WHO}: the stroke limit must be positive and finite, got {stroke_limit_m!r} m")
    sweep = active_sweep(model, nonlinear, floor_acc_mps2, fs, rate_hz, force_limit_n, substeps, weighting)
    K = int(np.asarray(floor_acc_mps2).size)
    periods = sweep.size1_in(0)
    free = free_periods(K, fs, rate_hz, onsets_s)
    bounds = [(-1.0, 1.0) if f else (0.0, 0.0) for f in free]
    z = ca.MX.sym("z", periods)
    lam, rho, scale = ca.MX.sym("lam", K), ca.MX.sym("rho"), ca.MX.sym("scale")
    cost, _, stroke = sweep(z)
    L = (1.0 - margin) * stroke_limit_m
    g = (stroke / L) ** 2 - 1.0                                      # <= 0 at every sample
    al = cost / scale + ca.sumsqr(ca.fmax(0, lam + rho * g)) / (2 * rho) - ca.sumsqr(lam) / (2 * rho)
    zs = [np.zeros(periods)] if not starts else [np.clip(np.asarray(s, dtype=float).ravel()[:periods]
                                                         / force_limit_n, -1, 1) * free for s in starts]
    if any(s.size != periods for s in zs):
        raise InputError(f"{_WHO}: a start needs {periods} force values (one per period)")
    t0 = time.perf_counter()
    # The JIT's C files and libraries go to a private temporary folder (never the working directory),
    # removed with the compiled functions.
    with tempfile.TemporaryDirectory(prefix="workbench-jit-") as folder:
        fg = jit_function("al", [z, lam, rho, scale], [al, ca.gradient(al, z)], folder if jit else None)
        cs = jit_function("cost_stroke", [z], [cost, stroke], folder if jit else None)
        best = minimise_within_stroke(fg, cs, zs, bounds, K, L, stroke_limit_m, max_iter, rounds)
        del fg, cs
        certified = None
        if not nonlinear:
            # A linear truth: the seat acceleration and the stroke are affine in z, so the cost (a 4th power)
            # and (stroke / limit)^2 - 1 are convex, and the multipliers certify a bound on every force
            # sequence that keeps the stroke within the limit itself (not the optimiser's margin).
            low = stroke_limit_certificate(cost, stroke, z, stroke_limit_m, best, bounds, folder if jit else None)
            certified = (max(low, 0.0) * K / fs) ** 0.25
    vdv = (best[2] * K / fs) ** 0.25
    _, zb, _, smax, log, _ = best
    log = tuple((r, (c * K / fs) ** 0.25, e, n, m) for r, c, e, n, m in log)
    return ActiveBound(force_n=force_limit_n * zb, rate_hz=float(rate_hz), vdv_iir_mps175=vdv,
                       stroke_max_m=smax, free=free, rounds=log, seconds=time.perf_counter() - t0,
                       certified_vdv_iir_mps175=certified)
