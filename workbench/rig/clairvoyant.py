"""The clairvoyant semi-active seat: the damper commands that knew the whole floor record in advance.

How low can a semi-active seat's head aw go on a truth?  No causal controller
can beat one that knows the floor's future, so the best open-loop command
sequence for one record is the yardstick a semi-active controller is measured
against (what is left between a controller and it is prediction and
estimation; what is left between it and an active seat is the damper's
passivity and the truth's friction).

Formulation.  Single shooting on the truth simulator's own recurrence
(:func:`workbench.rig.truth.run_truth`): its sub-steps, the floor's triangle
hold, the friction, end-stop and damper forces integrated by the stepper's
Lawson-RK4 (:func:`lawson_substep`, the scheme of :mod:`workbench.physics.stepper`),
the damper's coefficient following the command with the exact first-order lag
at every stage's time.  The commands are held over a controller period and boxed
in ``[c_min, c_max]``.  The cost is the mean square of the head acceleration
through the causal IIR frequency weighting (:func:`workbench.iso.weighting.weighting_ss`),
the study's head aw squared up to the FFT-against-IIR weighting difference.  The
recurrence is written in CasADi, so the cost's gradient with respect to every
command is one reverse sweep; L-BFGS-B (scipy) minimises it on the box.  The
problem is nonconvex (the force is bilinear in the coefficient and the
velocity, the friction is a tanh): the answer is a local optimum, from each of
the given starts; when they all end at the same cost it is likely the global
one, and it is always a point a clairvoyant controller reaches.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.optimize

from workbench.errors import InputError
from workbench.iso.weighting import weighting_ss
from workbench.physics import laws
from workbench.rig.model import SIGNAL_ROW
from workbench.rig.replay import Replay
from workbench.rig.truth import lawson_block, substep_map
from workbench.simulation.interface import COMMAND_DAMPER

__all__ = ["ClairvoyantResult", "ReplayDamper", "clairvoyant_commands", "truth_sweep"]

#: Nonlinear effects the recurrence models (the frame forces of :meth:`workbench.rig.effects.Effect.frame_force_n`).
MODELLED_EFFECTS = ("suspension-friction", "end-stop")


@dataclass(frozen=True)
class ClairvoyantResult:
    """What :func:`clairvoyant_commands` found."""

    commands_ns_per_m: np.ndarray
    """The best commands, one per controller period, N*s/m."""
    rate_hz: float
    """Their rate, Hz."""
    weighted_head_rms_mps2: float
    """The recurrence's r.m.s. of the IIR-weighted head acceleration at the best commands, m/s^2."""
    starts: tuple
    """Per start: ``(label, r.m.s. at the start, r.m.s. at its optimum, iterations, L-BFGS-B's message)``."""
    seconds: float
    """Wall time of the optimisations, s."""


class ReplayDamper(Replay):
    """A semi-active 'controller' that plays a fixed list of coefficient commands (one per period).

    :class:`~workbench.rig.replay.Replay` commanding the damper.

    Parameters
    ----------
    commands_ns_per_m : array_like
        The commands; the last one is held past the end.
    sample_time_s : float
        The period they are held over, s.
    """

    command = COMMAND_DAMPER
    name = "clairvoyant"

    def __init__(self, commands_ns_per_m, sample_time_s: float):
        super().__init__(commands_ns_per_m, sample_time_s)


def effect_frame_force(effects, s, v):
    """Friction and end-stop force on the frame (CasADi expressions of stroke and velocity).

    :meth:`workbench.rig.effects.Effect.frame_force_n` on CasADi symbols (the laws of
    :mod:`workbench.physics.laws` through :func:`~workbench.physics.laws.symbolic`), for the
    effects of :data:`MODELLED_EFFECTS` (the caller refuses the others); shared by the semi-active
    and the active bounds (:mod:`workbench.rig.clairvoyant_active`).
    """
    f = 0.0
    for e in effects:
        f = f + e.frame_force_n(s, v, ops=laws.symbolic())
    return f


def lawson_parts(model, fs: float, substeps: int) -> dict:
    """The truth stepper's Lawson-RK4 sub-step matrices for the frame force (:func:`workbench.rig.truth.lawson_block`).

    Returns
    -------
    dict
        ``full``, ``half``: ``(phi, floor_now, floor_next, command)`` of the exact map over a sub-step
        and over its first half; ``hb_half``, ``b_half``, ``eb_sixth``, ``b_sixth``: the frame-force columns
        ``h/2 expm(A h/2) b``, ``h/2 b``, ``h/6 expm(A h) b``, ``h/6 b``.
    """
    M = max(1, int(substeps))
    phi, g_in, g1 = substep_map(model, fs, M)
    lw = lawson_block(model, fs, M, phi)
    nx = phi.shape[0]
    return {"full": (phi, g_in["floor_acc"] - g1, g1, g_in["force_cmd"]),
            "half": (lw[:, :nx], lw[:, nx], lw[:, nx + 1], lw[:, nx + 2]),
            "hb_half": lw[:, nx + 3], "b_half": lw[:, nx + 5], "eb_sixth": lw[:, nx + 7], "b_sixth": lw[:, nx + 9]}


def lawson_substep(parts: dict, x, w_now, w_next, u, g1, force):
    """One sub-step of the truth stepper's Lawson-RK4 on CasADi expressions (the frame force only).

    Parameters
    ----------
    parts : dict
        :func:`lawson_parts`.
    x : casadi expression
        The state at the sub-step's start.
    w_now, w_next, u : casadi expressions or floats
        The floor at the sub-step's ends (triangle hold) and the command acting over it.
    g1 : casadi expression
        The frame force at ``x``.
    force : callable
        ``force(x_stage, theta)``: the frame force at a stage's state, ``theta`` (0.5 or 1) of the sub-step in.

    Returns
    -------
    casadi expression
        The state at the sub-step's end (:func:`workbench.physics.stepper._lawson_substep`'s arithmetic).
    """
    phi, a0, a1, au = parts["full"]
    hphi, h0, h1, hu = parts["half"]
    hb, b_half, eb6, b6 = parts["hb_half"], parts["b_half"], parts["eb_sixth"], parts["b_sixth"]
    ez = ca.mtimes(phi, x) + a0 * w_now + a1 * w_next + au * u
    hz = ca.mtimes(hphi, x) + h0 * w_now + h1 * w_next + hu * u
    g2 = force(hz + hb * g1, 0.5)
    g3 = force(hz + b_half * g2, 0.5)
    g4 = force(ez + 2.0 * (hb * g3), 1.0)
    return ez + eb6 * g1 + (2.0 / 3.0) * (hb * (g2 + g3)) + b6 * g4


def refuse_unmodelled(nonlinear, who: str = "clairvoyant seat") -> None:
    """Raise InputError naming the first effect the recurrences do not model."""
    bad = [e.name for e in nonlinear if e.name not in MODELLED_EFFECTS]
    if bad:
        raise InputError(f"{who}: effect '{bad[0]}' is not modelled (only {', '.join(MODELLED_EFFECTS)})")


def _frame_force(effects, damper, s, v, c):
    """Friction, end-stop and the damper's force beyond ``c_min`` (CasADi expressions of stroke, velocity, coefficient)."""
    sym = laws.symbolic()
    f = sym.damper_force_n(c, v, damper.c_min_ns_per_m, damper.c_max_ns_per_m, damper.law_yield_force_n) \
        + damper.c_min_ns_per_m * v
    return f + effect_frame_force(effects, s, v)


def command_period(fs: float, rate_hz: float, who: str, what: str = "command") -> int:
    """Samples per command period, ``fs / rate_hz``, when it is a whole number of at least one.

    ``who`` and ``what`` name the bound and its command in the :class:`~workbench.errors.InputError`
    raised otherwise: ``"<who>: the <what> rate R Hz does not divide the sample rate F Hz"``
    (``fs`` and ``rate_hz`` in Hz).
    """
    every = fs / rate_hz
    if abs(every - round(every)) > 1e-9 * every or round(every) < 1:
        raise InputError(f"{who}: the {what} rate {rate_hz:g} Hz does not divide the sample rate {fs:g} Hz")
    return int(round(every))


def truth_sweep(model, nonlinear, damper, floor_acc_mps2, fs: float, rate_hz: float, substeps: int = 4,
                weighting: str = "Wk") -> ca.Function:
    """The truth's record as a CasADi function of the command shares.

    Parameters
    ----------
    model : workbench.rig.model.RunModel
        The truth's linear part with the damper at ``c_min`` (:func:`workbench.rig.truth.truth_model`
        of a rig with ``semi_active``).
    nonlinear : sequence of Effect
        The truth's nonlinear effects (suspension friction and end-stops only).
    damper : SemiActiveDamper
    floor_acc_mps2 : ndarray, shape (K,)
        Floor acceleration at the samples, m/s^2.
    fs : float
        Sample rate, Hz.
    rate_hz : float
        Command rate, Hz (``fs`` a whole multiple of it).
    substeps : int
        Sub-steps per sample (the truth simulator's).
    weighting : str
        Frequency weighting of the head acceleration.

    Returns
    -------
    casadi.Function
        ``z`` (one share in [0, 1] of ``c_max - c_min`` per period) ->
        ``(mean square of the weighted head acceleration, head acceleration per sample)``.

    Raises
    ------
    InputError
        An effect the recurrence does not model, a rate that does not divide ``fs``, a record
        shorter than two samples.
    """
    refuse_unmodelled(nonlinear)
    every = command_period(fs, rate_hz, "clairvoyant seat")
    w = np.asarray(floor_acc_mps2, dtype=float)
    K = w.size
    if K < 2:
        raise InputError("clairvoyant seat: the floor record needs at least two samples")
    if np.any(model.d[SIGNAL_ROW["head_acc"]] != 0.0):
        raise InputError("clairvoyant seat: the head acceleration has a feedthrough in the truth model")
    M = max(1, int(substeps))
    parts = lawson_parts(model, fs, M)
    nx = parts["full"][0].shape[0]
    c_head, c_s, c_v = (model.c[SIGNAL_ROW[n]] for n in ("head_acc", "stroke", "stroke_vel"))
    wf = weighting_ss(weighting, fs_hz=fs)
    aw, bw, cw, dw = (np.asarray(m, dtype=float) for m in (wf.A, wf.B, wf.C, wf.D))
    nq = aw.shape[0]
    h = 1.0 / (fs * M)
    decay = laws.lag_decay(np.arange(M + 1) * h, damper.time_constant_s)
    c_lo, c_hi = damper.c_min_ns_per_m, damper.c_max_ns_per_m
    # One sample: [state, weighting filter, delivered coefficient] -> the same after it, its cost and head.
    x, q, c, cmd = ca.SX.sym("x", nx), ca.SX.sym("q", nq), ca.SX.sym("c"), ca.SX.sym("cmd")
    wj = ca.SX.sym("w", M + 1)
    head = ca.dot(c_head, x)
    y = ca.mtimes(cw, q) + dw[0, 0] * head

    def force_at(xx, elapsed_substeps):
        """Frame force at a state, ``elapsed_substeps`` into the sample (the damper's coefficient lags)."""
        ci = laws.lag_toward(cmd, c, math.exp(-elapsed_substeps * (h / damper.time_constant_s)))
        return _frame_force(nonlinear, damper, ca.dot(c_s, xx), ca.dot(c_v, xx), ci)

    xs = x
    for i in range(M):
        xs = lawson_substep(parts, xs, wj[i], wj[i + 1], 0.0, force_at(xs, i),
                            lambda xx, theta, i=i: force_at(xx, i + theta))
    sample = ca.Function("sample", [ca.vertcat(x, q, c), ca.vertcat(cmd, wj)],
                         [ca.vertcat(xs, ca.mtimes(aw, q) + bw[:, 0] * head, laws.lag_toward(cmd, c, decay[M])),
                          ca.vertcat(ca.sumsqr(y), head)])
    wsub = np.interp(np.arange(K * M + 1) / M, np.arange(K), w)
    wcols = wsub[np.arange(M + 1)[:, None] + M * np.arange(K)[None, :]]    # (M + 1) x K: each sample's floor
    periods = -(-K // every)
    z = ca.MX.sym("z", periods)
    held = ca.reshape(ca.repmat(ca.transpose(c_lo + (c_hi - c_lo) * z), every, 1), 1, every * periods)[:, :K]
    start = np.concatenate([np.zeros(nx + nq), [c_lo]])   # at rest, the damper at its fail-safe c_min
    _, out = sample.mapaccum("sweep", K, [0], [0])(start, ca.vertcat(held, ca.DM(wcols)))
    return ca.Function("truth_sweep", [z], [ca.sum2(out[0, :]) / K, ca.transpose(out[1, :])])


def clairvoyant_commands(model, nonlinear, damper, floor_acc_mps2, fs: float, rate_hz: float, starts,
                         substeps: int = 4, max_iter: int = 500, weighting: str = "Wk") -> ClairvoyantResult:
    """The damper commands that minimise the weighted head acceleration over a known record.

    Parameters
    ----------
    model, nonlinear, damper, floor_acc_mps2, fs, rate_hz, substeps, weighting
        As for :func:`truth_sweep`.
    starts : sequence of (str, array_like)
        Where L-BFGS-B starts: a label and commands per period in N*s/m (a shorter list is
        continued with its last value, so ``[cs]`` is a constant coefficient).
    max_iter : int
        L-BFGS-B iterations per start.

    Returns
    -------
    ClairvoyantResult
        The best start's commands.
    """
    if not starts:
        raise InputError("clairvoyant seat: no start given")
    sweep = truth_sweep(model, nonlinear, damper, floor_acc_mps2, fs, rate_hz, substeps, weighting)
    periods = sweep.size1_in(0)
    z = ca.MX.sym("z", periods)
    cost = sweep(z)[0]
    fg = ca.Function("cost_and_gradient", [z], [cost, ca.gradient(cost, z)])
    c_lo, c_hi = damper.c_min_ns_per_m, damper.c_max_ns_per_m
    span = c_hi - c_lo if c_hi > c_lo else 1.0

    def fun(zv):
        f, g = fg(zv)
        return float(f), np.asarray(g).ravel()

    best, log = None, []
    t0 = time.perf_counter()
    for label, commands in starts:
        cmd = np.asarray(commands, dtype=float).ravel()
        if cmd.size == 0 or not np.all(np.isfinite(cmd)):
            raise InputError(f"clairvoyant seat: start '{label}' has no finite commands")
        cmd = np.concatenate([cmd, np.full(max(periods - cmd.size, 0), cmd[-1])])[:periods]
        z0 = np.clip((cmd - c_lo) / span, 0.0, 1.0)
        f0 = fun(z0)[0]
        res = scipy.optimize.minimize(fun, z0, jac=True, method="L-BFGS-B", bounds=[(0.0, 1.0)] * periods,
                                      options={"maxiter": int(max_iter), "maxcor": 30})
        log.append((label, math.sqrt(f0), math.sqrt(res.fun), int(res.nit), str(res.message)))
        if best is None or res.fun < best.fun:
            best = res
    return ClairvoyantResult(commands_ns_per_m=c_lo + (c_hi - c_lo) * np.clip(best.x, 0.0, 1.0), rate_hz=float(rate_hz),
                             weighted_head_rms_mps2=math.sqrt(best.fun), starts=tuple(log),
                             seconds=time.perf_counter() - t0)
