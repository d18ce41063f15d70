"""Probe: a receding-horizon plan over the floor's possible futures, on a bump and the pulse its first lobe could be.

Usage::

    python3 benchmarks/scenario_planner_probe.py [--study studies/shocks.toml] [--input bigbump]
        [--futures oracle | own | mirror | half-sines | still] [--horizon 0.5] [--block 5] [--dv0 0.3]
        [--duration 3] [--records both | bump | pulse] [--p-bump 0.5] [--a2 0] [--unweighted] [--truth ideal]
        [--lqr 0] [--dv-growth 0] [--hybrid] [--a-on 0.5] [--hold 0.3] [--normalise] [--terminal 0]
        [--terminal-price 100] [--fit-tolerance 0.05] [--min-run 1] [--stroke-price 1e4] [--margin 0.046]
        [--around-lqg KAPPA [--guarded [--stiff-blend]] [--stiff]]

Not a controller of the workbench: a Python probe of what the shared-prefix bound's optimum needs
(``benchmarks/shared_prefix_bound.py``, docs/controllers.md "Shocks", twentieth pass).  At every sample
of the controller grid it plans the force over ``--horizon`` seconds, held over blocks of ``--block``
samples, on the design model of the default OSQP MPC (its Kalman estimate; the floor's shaping-filter
states replaced by a floor forecast), and applies the first move.  It minimises, over scenarios ``s`` of
the floor's future with weights ``p_s``,

    sum_s p_s [ T sum_j (aw_sj^4 + a2^2 aw_sj^2) / P_s + mu_s sum_j max(|z_sj| - margin, 0)^2 + k_v v_sN^2 ] + force beyond the limit

with ``aw`` the causal IIR Wk-weighted seat acceleration, ``z`` the stroke, ``v`` the stroke velocity at the
horizon's end and ``P_s`` passive's VDV^4 on the scenario's record (``oracle``, ``own``; 1 otherwise; with
``--unweighted`` the seat acceleration itself in place of ``aw``), by Newton's
method (the cost is convex in the forces).  The forces of blocks that start before the scenarios differ
are shared.  The futures:

- ``oracle``: the information of the shared-prefix bound.  Until a floor moves, a still floor; then both
  records' own futures (the bump's and its pulse's), the same up to the sample where they differ; from that
  sample the measured floor says which record it is and only its future is planned on.
- ``own``: the record's own future alone, from its first moving sample (the from-onset bound's information).
- ``mirror``: the nineteenth pass's forecast.  The present run of floor acceleration above 2 m/s^2 mirrored
  about its peak (a pulse, weight ``1 - --p-bump``), and the same with the whole lobe negated after it (a
  bump's, weight ``--p-bump``), sharing the blocks until the mirrored lobe ends.
- ``half-sines``: a causal forecast from the present run of floor acceleration (from ``--a-on``): half-sines
  fitted to it for durations of the run's length plus ``--extras`` seconds, each weighted by its fit and by a
  prior ``exp(-(dv / dv0)^2 / 2)`` on its velocity change ``dv = 2 A T / pi``, each as a pulse (then a still
  floor) and with probability ``--p-bump`` as a bump's lobe (then the lobe negated: the floor gives its
  velocity back).  Only the first block is shared.
- ``still``: a still floor ahead (no forecast).

With ``--around-lqg KAPPA`` the plan's unknowns are a deviation from the default LQG's own force (its
compensator without the guard, predicted in closed loop on the forecast floor), priced ``KAPPA delta^2``;
``--guarded`` puts the LQG's own guard and stiffening after the planned force, ``--stiff-blend`` the guard's
stiffening (at its present weight) into the prediction, ``--stiff`` makes the stiffened design the law.
``--terminal A`` replaces the velocity price by a price on a horizon's end from which the seat cannot stop at
``A`` m/s^2 before the margin; ``--normalise`` divides each scenario's fourth power by passive's on it.  Any
input of the study runs (a random one, EM1 say, as one record, with its SEAT printed too).

It prints passive's seat VDV (the study's FFT Wk, as the report), the default LQG's and the planner's ratio to
it, and the planner's largest stroke, on the ideal truth by default.  On a ``shock`` input the two records are
the same (the pulse is its own first lobe).  A 3 s shock record takes 1-5 s (Newton in NumPy on up to 12
scenarios, the arrow-structured Hessian solved by its Schur complement), 10 s of EM1 25-110 s.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from controllers.mpc import floor_state_mask, stacked_cost, stacked_prediction
from workbench.errors import InputError, exit_status
from workbench.iso.evaluation import evaluate_acceleration
from workbench.iso.weighting import weighting_ss
from workbench.physics.guard import smoothstep
from workbench.rig.causal_bound import divergence_sample, first_lobe_end
from workbench.rig.truth import run_truth
from workbench.simulation.settings import controller_grid
from workbench.study.cases import Design
from workbench.study.inputs import study_records
from workbench.study.occupants import resolve_occupants
from workbench.study.runner import design_controller
from workbench.study.schema import ControllerSpec, load_study
from workbench.study.setup import study_setup
from workbench.study.truths import SUBSTEPS, truth_parts

FUTURES = ("oracle", "own", "mirror", "half-sines", "still")
#: ``mirror``: a run of floor acceleration starts at this size, m/s^2 (the nineteenth pass's probe).
MIRROR_PUSH_MPS2 = 2.0
#: ``hybrid``: floor samples kept to find where a run began (1 s at 500 Hz).
HISTORY_SAMPLES = 500


@dataclass(frozen=True)
class PlannerSettings:
    """The probe's plan."""

    horizon_s: float = 0.5
    """How far the plan looks ahead, s."""
    block: int = 5
    """Samples a planned force is held over."""
    margin_m: float = 0.046
    """Stroke beyond which the plan pays ``mu_s`` per m^2, m."""
    stroke_price: float = 1e4
    """``mu_s L^2``: the price of the stroke beyond the margin, in units of the stroke limit ``L``."""
    velocity_price: float = 1e3
    """``k_v``: the price of the stroke velocity at the horizon's end, per (m/s)^2 (not with ``terminal_mps2``)."""
    terminal_mps2: float = 0.0
    """``a_t``: in place of the velocity price, the horizon's end pays ``k_t max(v^2 / (2 d) - a_t, 0)^2``, ``d``
    the distance from the stroke to the margin it moves toward: only a state the seat cannot stop from at
    ``a_t`` before the margin is priced, so a small push's stroke velocity is left to the plan (0: the velocity
    price)."""
    terminal_price: float = 100.0
    """``k_t``: the terminal price's weight, per (m/s^2)^2."""
    square_weight_mps2: float = 0.0
    """``a_2``: a quadratic ``a_2^2 aw^2`` beside ``aw^4`` (0: none), so small accelerations still count, m/s^2."""
    futures: str = "oracle"
    """One of :data:`FUTURES`."""
    a_on_mps2: float = 0.5
    """``half-sines``: a run of floor acceleration starts at this size, m/s^2."""
    dv0_mps: float = 0.3
    """``half-sines``: the prior's scale on a push's velocity change, m/s."""
    dv_growth: float = 0.0
    """``half-sines``: the prior's scale grows to this times the velocity the run has given so far, where that is
    more than ``dv0`` (0: a fixed prior)."""
    a_max_mps2: float = 30.0
    """``half-sines``: no forecast half-sine is larger, m/s^2."""
    p_bump: float = 0.5
    """``half-sines``: the probability of each forecast lobe being a bump's."""
    min_run: int = 1
    """``half-sines``: a run is forecast from this many samples on (a still floor before: a few samples' fits
    range over every duration and size)."""
    fit_tolerance: float = 0.05
    """``half-sines``: a fit's misfit counts against it only beyond this share of the run's largest
    acceleration (r.m.s.), or beyond the best fit's own misfit where that is larger."""
    extras_s: tuple = (0.0, 0.01, 0.025, 0.05, 0.1, 0.2)
    """``half-sines``: the forecast lobes last the run so far plus these, s."""
    lqr_weight: float = 0.0
    """``kappa``: the LQG's own sampled cost (its stage cost and DARE terminal cost, on the plan's states)
    times this beside the fourth power (0: none), so the plan keeps the law's isolation of small motion."""
    weighted: bool = True
    """The cost's seat acceleration is Wk-weighted (the causal IIR filter); False: unweighted."""
    hybrid: bool = False
    """The default MPC (the LQG's law and guard) drives the seat, and the plan takes over from a run's start
    until ``hold_s`` after its end (``half-sines`` only)."""
    hold_s: float = 0.3
    """``hybrid``: the plan keeps the seat this long after a run of floor acceleration ends, s."""
    deviation_price: float = 0.0
    """``kappa_d``: with a law given (``--around-lqg``), the plan is a deviation ``delta`` from the LQG's own force
    (predicted in closed loop with the LQG's compensator reading the forecast floor), priced
    ``kappa_d delta^2`` per N^2 per block: where the fourth power and the stroke do not ask for more, the
    seat gets the LQG's force (0: the open-loop plan of the forces themselves)."""
    stiff: bool = False
    """With a law (``--around-lqg``): the law is its stiffened design throughout (the LQG's force plus its whole
    stiffening force, :mod:`controllers.stiffening`), in the prediction and on the seat, so a velocity step's
    stroke drift is the stiff law's, not the isolating law's."""
    stiff_blend: bool = False
    """With the law's guard (``guarded``): the closed-loop prediction has the guard's stiffening in, at the weight
    its stroke envelope gives it now (the nearest of 0, 0.25, ..., 1), so the plan does not read the isolating
    law's drift as a stroke the guard would let it run."""
    guarded: bool = False
    """With a law (``--around-lqg``): the law's own end-stop guard and stiffening act on the planned force, as
    they do on the law's."""
    normalise: bool = False
    """``half-sines``, ``mirror``: each scenario's fourth power is divided by passive's on the scenario's record
    (the run so far and the forecast, on the design model with no force), as the oracle's is: the plan then
    weighs each future by the issue's measure, the ratio to passive, not by its absolute VDV."""


class ScenarioPlanner:
    """The plan of the module docstring, stepped by :func:`workbench.rig.truth.run_truth` as a controller."""

    def __init__(self, base, settings: PlannerSettings, fs: float, weighting: str, stroke_limit_m: float,
                 force_limit_n: float, records=(), passive_vdv4=(), own: int = 0, law=None):
        self.base, self.cfg, self.fs, self.law = base, settings, fs, law
        rows = law.guard.stiffening_rows if (law is not None and law.guard is not None) else None
        nc_law = 0 if law is None else law.a.shape[0]
        self.stiff_rows = (np.zeros(nc_law) if rows is None else np.asarray(rows[0], float).reshape(-1),
                           np.zeros(0 if law is None else law.d.shape[1]) if rows is None
                           else np.asarray(rows[1], float).reshape(-1))
        full = 1.0 if settings.stiff else 0.0     # --stiff: the law is its stiffened design throughout
        self.stiff_c, self.stiff_d = full * self.stiff_rows[0], full * self.stiff_rows[1]
        self.L, self.F = stroke_limit_m, force_limit_n
        self.records, self.passive_vdv4, self.own = [np.asarray(r, float) for r in records], list(passive_vdv4), own
        self.measurement_names = base.measurement_names
        # where the law's measurements sit in the planner's
        self.law_index = [] if law is None else [list(self.measurement_names).index(name)
                                                 for name in law.measurement_names]
        self.sample_time_s = T = base.sample_time_s
        d = base.design
        m = d.model
        A = np.asarray(m.a)
        n = A.shape[0]
        self.mask = floor_state_mask(m)
        fl, rest = np.flatnonzero(self.mask == 0.0), np.flatnonzero(self.mask == 1.0)
        crow, _ = m.row("floor_acc")
        bw = np.zeros(n)   # the floor acceleration as an input: the column the shaping filter fed
        bw[rest] = A[np.ix_(rest, fl)] @ np.linalg.pinv(crow[fl][None, :])[:, 0]
        aug = np.zeros((n + 1, n + 1))
        aug[:n, :n], aug[:n, n] = A * T, bw * T
        bwd = scipy.linalg.expm(aug)[:n, n]
        ad, bd = d.sampled.ad, d.sampled.bd[:, 0]
        B = settings.block
        nb = int(round(settings.horizon_s * fs)) // B
        N = nb * B
        self.N, self.nb = N, nb
        arow, adu = m.row("seat_acc")
        srow, _ = m.row("stroke")
        vrow, _ = m.row("stroke_vel")
        plant_arow, plant_adu = arow, float(adu)
        # the prediction model: the plant (design model, the floor an input) alone, or in closed loop with the
        # LQG's compensator (state [x, x_c, u_prev]), with the plan's move a deviation from the LQG's force
        blocks = np.kron(np.eye(nb), np.ones((B, 1)))
        wss = weighting_ss(weighting, fs)
        self.aw_a, self.aw_b, cw, dw = (np.asarray(v, float) for v in (wss.A, wss.B, wss.C, wss.D))
        nw = self.aw_a.shape[0]
        h, xi = np.zeros(N), self.aw_b[:, 0].copy()
        h[0] = dw[0, 0]
        for j in range(1, N):
            h[j], xi = (cw @ xi)[0], self.aw_a @ xi
        toeplitz = np.array([np.concatenate([h[j::-1], np.zeros(N - j - 1)]) for j in range(N)])
        self.ow = np.zeros((N, nw))
        x2 = np.eye(nw)
        for j in range(N):
            self.ow[j], x2 = (cw @ x2)[0], self.aw_a @ x2
        if not settings.weighted:
            toeplitz, self.ow = np.eye(N), np.zeros((N, nw))

        def prediction(model):
            """The stacked rows of the seat's weighted acceleration, the stroke and the final stroke velocity."""
            Ap, Bp, Bwp, row_a, da_u, da_w, row_s, row_v = model
            nx = Ap.shape[0]
            # the stacked states x_0..x_N from x_0, the forces and the floor, and the outputs on them
            Sx, Su = stacked_prediction(Ap, Bp, N)
            _, Sw = stacked_prediction(Ap, Bwp, N)

            def rows(row, stacked, steps):    # row @ x_j for the samples j in steps
                return np.einsum("i,...ik->...k", row, stacked.reshape(N + 1, nx, -1)[steps])
            now, ahead = slice(0, N), slice(1, N + 1)
            out = {"sx_a": toeplitz @ rows(row_a, Sx, now),
                   "su_a": toeplitz @ (rows(row_a, Su, now) + da_u * np.eye(N)) @ blocks,
                   "sw_a": toeplitz @ (rows(row_a, Sw, now) + da_w * np.eye(N)),
                   "sx_s": rows(row_s, Sx, ahead), "su_s": rows(row_s, Su, ahead) @ blocks,
                   "sw_s": rows(row_s, Sw, ahead)}
            out["vx"], out["vu"], out["vw"] = (rows(row_v, S, N) for S in (Sx, Su @ blocks, Sw))
            return out, Sx, Su, Sw

        # the prediction model: the plant (design model, the floor an input) alone, or in closed loop with the
        # LQG's compensator (state [x, x_c, u_prev]), with the plan's move a deviation from the LQG's force
        if law is None:
            model = (ad, bd, bwd, arow, float(adu), 0.0, srow, vrow)
        else:
            model = self._closed_loop(law, m, ad, bd, bwd)
        pred, Sx, Su, Sw = prediction(model)
        self.__dict__.update(pred)
        # --stiff-blend: the closed loop with the guard's stiffening at each weight of a grid
        self.blend_weights = np.linspace(0.0, 1.0, 5) if settings.stiff_blend else np.zeros(0)
        self.blend = [prediction(self._closed_loop(law, m, ad, bd, bwd, weight=wgt))[0]
                      for wgt in self.blend_weights]
        self.arow, self.adu = plant_arow, plant_adu
        if settings.lqr_weight > 0:
            # the LQG's cost on the stacked states (the MPC's condensed cost, per N and on blocks)
            qbar, nbar, rbar = stacked_cost(d, N)
            sub = Su @ blocks
            kap = settings.lqr_weight
            self.lqr_h = kap * 2.0 * (sub.T @ qbar @ sub + sub.T @ nbar @ blocks + blocks.T @ nbar.T @ sub
                                      + blocks.T @ rbar @ blocks)
            self.lqr_fx = kap * 2.0 * (sub.T @ qbar @ Sx + blocks.T @ nbar.T @ Sx)
            self.lqr_fw = kap * 2.0 * (sub.T @ qbar @ Sw + blocks.T @ nbar.T @ Sw)
        # passive's (Wk-weighted) seat acceleration per unit floor-acceleration impulse (the design model with no
        # force), over 1.5 s: what ``normalise`` convolves each scenario's record with
        steps = int(round(1.5 * fs))
        x, xw, self.passive_impulse = bwd.copy(), np.zeros(nw), np.zeros(steps)
        for j in range(1, steps):
            a = float(plant_arow @ x)
            self.passive_impulse[j] = float((cw @ xw)[0]) + float(dw[0, 0]) * a if settings.weighted else a
            xw = self.aw_a @ xw + self.aw_b[:, 0] * a
            x = ad @ x
        self.fi = list(self.measurement_names).index("floor_acc")
        moving = np.flatnonzero(np.any([np.abs(r) > 0 for r in self.records], axis=0)) if self.records else []
        self.first = int(moving[0]) if len(moving) else (self.records[0].size if self.records else 0)
        self.div = divergence_sample(self.records) if self.records else 0
        self.reset()

    def _closed_loop(self, law, m, ad, bd, bwd, weight=None):
        """The plant in closed loop with the law's compensator, state ``X = [x, x_c, u_prev]``.

        The law reads its measurements as the truth gives them at a sample: the floor's acceleration (here the
        forecast), the seat's (its rows on ``x`` and the previous force's feedthrough) and the stroke; its force
        is ``u = c x_c + d y`` plus the plan's deviation ``delta``, and its state is told the force applied
        through its anti-windup gain.  Returns the prediction model (``A``, the deviation's and the floor's
        columns) and the rows of the seat acceleration (on ``X``, its feedthrough of ``delta`` and of the
        floor), the stroke and the stroke velocity.
        """
        names, n = list(law.measurement_names), ad.shape[0]
        cy, dp, ey = np.zeros((len(names), n)), np.zeros(len(names)), np.zeros(len(names))
        for i, name in enumerate(names):
            if name == "floor_acc":
                ey[i] = 1.0
            else:
                row, du = m.row(name)
                cy[i], dp[i] = np.asarray(row, float) * self.mask, float(du)
        a, b, c, d, e = law.a, law.b, law.c[0], law.d[0], law.antiwindup
        if weight is None:
            c, d = c + self.stiff_c, d + self.stiff_d
        else:                                   # the stiffening blended in at this weight (--stiff-blend)
            c, d = c + weight * self.stiff_rows[0], d + weight * self.stiff_rows[1]
        nc = a.shape[0]
        ku = np.concatenate([d @ cy, c, [d @ dp]])
        kw = float(d @ ey)
        nx = n + nc + 1
        A = np.zeros((nx, nx))
        A[:n, :n] = ad
        A[:n] += np.outer(bd, ku)
        A[n:n + nc, :n], A[n:n + nc, n:n + nc], A[n:n + nc, -1] = b @ cy, a, b @ dp
        A[-1] = ku
        b_delta = np.concatenate([bd, e, [1.0]])
        b_floor = np.concatenate([bd * kw + bwd, b @ ey, [kw]])
        arow, adu = m.row("seat_acc")
        pad = np.zeros(nc + 1)
        row_a = np.concatenate([np.asarray(arow, float), pad]) + float(adu) * ku
        row_s = np.concatenate([np.asarray(m.row("stroke")[0], float), pad])
        row_v = np.concatenate([np.asarray(m.row("stroke_vel")[0], float), pad])
        return A, b_delta, b_floor, row_a, float(adu), float(adu) * kw, row_s, row_v

    def reset(self):
        if self.law is not None:
            self.law_x, self.u_prev = self.law.initial_state.copy(), 0.0
            if self.law.guard is not None:
                self.law.guard.reset()
        self.base.reset()
        self.k, self.z, self.which, self.run, self.sign = 0, None, None, [], 1.0
        self.history, self.since_run = deque(maxlen=HISTORY_SAMPLES), np.inf
        self.xw = np.zeros(self.aw_a.shape[0])

    # -- futures --------------------------------------------------------------------------------------
    def _still(self):
        return [np.zeros(self.N)], [1.0], 0, [1.0]

    def _oracle(self, k, floor):
        if k < self.first:
            return self._still()

        def ahead(w):
            seg = w[k:k + self.N]
            return np.concatenate([seg, np.zeros(self.N - seg.size)])
        if k < self.div:
            return ([ahead(w) for w in self.records], [1.0 / len(self.records)] * len(self.records),
                    int(math.ceil((self.div - k) / self.cfg.block)), self.passive_vdv4)
        if self.which is None:
            self.which = int(np.argmin([abs(w[k] - floor) for w in self.records]))
        return [ahead(self.records[self.which])], [1.0], 0, [self.passive_vdv4[self.which]]

    def _own(self, k):
        if k < self.first:
            return self._still()
        seg = self.records[self.own][k:k + self.N]
        return [np.concatenate([seg, np.zeros(self.N - seg.size)])], [1.0], 0, [self.passive_vdv4[self.own]]

    def _mirror(self, a):
        N, run = self.N, self.run
        if abs(a) < MIRROR_PUSH_MPS2 or (run and a * run[0] < 0):
            self.run = run = []
            if abs(a) < MIRROR_PUSH_MPS2:
                return self._still()
        run.append(a)
        peak, now = int(np.argmax(np.abs(run))), len(run) - 1
        left = max(0, min(N, 2 * peak - now))        # samples until the mirrored lobe ends
        pulse = np.zeros(N)
        pulse[:left] = [run[2 * peak - now - j] for j in range(1, left + 1)]
        bump = pulse.copy()
        lobe = run[:peak + 1] + run[:peak][::-1]
        tail = lobe[:max(0, N - left)]
        bump[left:left + len(tail)] -= tail
        return ([pulse, bump], [1.0 - self.cfg.p_bump, self.cfg.p_bump],
                int(math.ceil(max(left, 1) / self.cfg.block)), self._scales([pulse, bump]))

    def _half_sines(self, a):
        cfg, N = self.cfg, self.N
        self.history.append(a)
        if not self.run:
            if abs(a) < cfg.a_on_mps2:
                return self._still()
            self.sign = math.copysign(1.0, a)
            back = []          # hybrid: the run's samples before it reached a_on, back to the last change of sign
            for x in (list(self.history)[-2::-1] if cfg.hybrid else ()):
                if x * self.sign <= 0.0:
                    break
                back.append(x)
            self.run = back[::-1]
        elif a * self.sign < 0.0:
            self.run = []
            self.history.clear()
            self.history.append(a)
            return self._half_sines(a)
        self.run.append(a)
        r = np.abs(np.array(self.run))
        m = r.size
        tau = (np.arange(m) + 0.5) / self.fs
        if m > 3 and r.max() > 1.5 * cfg.a_on_mps2 and r[-1] < cfg.a_on_mps2:   # the lobe is over
            return self._still()
        if m < cfg.min_run:
            return self._still()
        fits = []
        for extra in cfg.extras_s:
            length = tau[-1] + extra
            shape = np.sin(np.pi * tau / length)
            amp = float(r @ shape / (shape @ shape))
            fits.append((float(np.sum((r - amp * shape) ** 2)) / m, amp, length))
        best = min(f[0] for f in fits)
        dv_scale = max(cfg.dv0_mps, cfg.dv_growth * float(np.sum(r)) / self.fs)
        spread = max(best, (cfg.fit_tolerance * r.max()) ** 2)
        t_ahead = tau[-1] + np.arange(1, N + 1) / self.fs
        scen, weights = [], []
        for res, amp, length in fits:
            dv = 2.0 * amp * length / np.pi
            w = math.exp(-0.5 * (res - best) / spread) * math.exp(-0.5 * (dv / dv_scale) ** 2)
            if amp > cfg.a_max_mps2 or w < 1e-3:
                continue
            lobe_ahead = np.where(t_ahead < length, amp * np.sin(np.pi * t_ahead / length), 0.0)
            scen.append(self.sign * lobe_ahead)
            weights.append(w * (1.0 - cfg.p_bump))
            if cfg.p_bump > 0:
                n_lobe = int(round(length * self.fs))
                back = np.zeros(N)
                start = max(n_lobe - m, 0)
                whole = amp * np.sin(np.pi * (np.arange(n_lobe) + 0.5) / self.fs / length)[:max(0, N - start)]
                back[start:start + whole.size] = -whole
                scen.append(self.sign * (lobe_ahead + back))
                weights.append(w * cfg.p_bump)
        if not weights:
            return self._still()
        total = sum(weights)
        return scen, [w / total for w in weights], 1, self._scales(scen)

    def _scales(self, futures):
        """Each scenario's divisor: passive's ``T sum aw^4`` on the run so far and the scenario (``normalise``),
        or 1."""
        if not self.cfg.normalise:
            return [1.0] * len(futures)
        past = np.asarray(self.run, dtype=float)
        out = []
        for w in futures:
            record = np.concatenate([past, w])
            aw = np.convolve(record, self.passive_impulse)[:record.size]
            out.append(max(float(self.sample_time_s * np.sum(aw ** 4)), 1e-12))
        return out

    # -- the plan -------------------------------------------------------------------------------------
    def _plan(self, x0, futures, weights, shared, scale):
        """The plan's first force, N: Newton on the cost of the module docstring.

        The unknowns are the ``k`` shared blocks ``z0`` and each scenario's own ``Z_s``; scenario ``s`` sees
        ``y_s = [z0, Z_s]``.  Its Hessian is an arrow (``z0`` couples to every ``Z_s``, the ``Z_s`` not to each
        other), so each Newton step is the Schur complement on ``z0``: a batch of small solves, not one dense
        solve over every scenario's blocks.
        """
        nb, S, cfg = self.nb, len(futures), self.cfg
        k = nb if S == 1 else max(1, min(shared, nb))
        nf = nb - k
        W = np.asarray(weights, dtype=float)
        C = W * self.sample_time_s / np.asarray(scale, dtype=float)
        F = np.asarray(futures, dtype=float)
        A0 = self.ow @ self.xw + self.sx_a @ x0 + F @ self.sw_a.T          # (S, N)
        S0 = self.sx_s @ x0 + F @ self.sw_s.T
        V0 = float(self.vx @ x0) + F @ self.vw
        mu_s, mu_f, q2 = cfg.stroke_price / self.L ** 2, 1e-2, cfg.square_weight_mps2 ** 2
        ridge = max(1e-7, cfg.deviation_price) if self.law is not None else 1e-7
        sua, sus, vu = self.su_a, self.su_s, self.vu
        kv = 0.0 if cfg.terminal_mps2 > 0 else cfg.velocity_price
        lqr = cfg.lqr_weight > 0
        if lqr:
            LF = (self.lqr_fx @ x0)[None, :] + F @ self.lqr_fw.T             # (S, nb)

        def cost(z0, Z, hessian=True):
            Y = np.concatenate([np.broadcast_to(z0, (S, k)), Z], axis=1)    # (S, nb)
            a = A0 + Y @ sua.T
            st = S0 + Y @ sus.T
            over = np.sign(st) * np.maximum(np.abs(st) - cfg.margin_m, 0.0)
            v = V0 + Y @ vu
            beyond = np.sign(Y) * np.maximum(np.abs(Y) - self.F, 0.0)
            f = (0.5 * ridge * (z0 @ z0 + np.sum(Z * Z)) + C @ np.sum(a ** 4 + q2 * a * a, axis=1)
                 + mu_s * W @ np.sum(over * over, axis=1) + kv * W @ (v * v)
                 + mu_f * np.sum(beyond * beyond))
            G = ((C[:, None] * (4 * a ** 3 + 2 * q2 * a)) @ sua + (2 * mu_s * W[:, None] * over) @ sus
                 + (2 * kv * W * v)[:, None] * vu[None, :] + 2 * mu_f * beyond)
            if cfg.terminal_mps2 > 0:   # the stoppability price on (s_N, v_N), both linear in y
                sig = np.where(v >= 0, 1.0, -1.0)
                raw = cfg.margin_m - sig * st[:, -1]
                free = raw > 1e-3
                d = np.where(free, raw, 1e-3)
                e = np.maximum(v * v / (2 * d) - cfg.terminal_mps2, 0.0)
                r_s = np.where(free, sig * v * v / (2 * d * d), 0.0)
                r_v = v / d
                kt = cfg.terminal_price * W
                f += kt @ (e * e)
                G = G + (2 * kt * e)[:, None] * (r_s[:, None] * sus[-1][None, :] + r_v[:, None] * vu[None, :])
            if lqr:
                f += W @ (0.5 * np.einsum("si,ij,sj->s", Y, self.lqr_h, Y) + np.sum(LF * Y, axis=1))
                G = G + W[:, None] * (Y @ self.lqr_h.T + LF)
            if not hessian:
                return f, None, None
            H = ((sua.T[None] * (C[:, None] * (12 * a * a + 2 * q2))[:, None, :]) @ sua
                 + (sus.T[None] * (2 * mu_s * W[:, None] * (over != 0))[:, None, :]) @ sus
                 + (2 * kv * W)[:, None, None] * np.outer(vu, vu)[None])
            H[:, np.arange(nb), np.arange(nb)] += 2 * mu_f * (beyond != 0)
            if cfg.terminal_mps2 > 0:
                J = np.stack([sus[-1], vu])                                  # (2, nb): (s_N, v_N) per y
                g2 = np.stack([r_s, r_v], axis=1)                            # (S, 2)
                hr = np.zeros((S, 2, 2))
                hr[:, 0, 0] = np.where(free, v * v / d ** 3, 0.0)
                hr[:, 0, 1] = hr[:, 1, 0] = np.where(free, sig * v / d ** 2, 0.0)
                hr[:, 1, 1] = 1.0 / d
                M = (2 * kt * (e > 0))[:, None, None] * (g2[:, :, None] * g2[:, None, :] + e[:, None, None] * hr)
                H = H + J.T[None] @ M @ J[None]
            if lqr:
                H = H + W[:, None, None] * self.lqr_h[None]
            return f, G, H

        def newton_step(G, H):
            g0 = G[:, :k].sum(axis=0) + ridge * z0
            h00 = H[:, :k, :k].sum(axis=0) + ridge * np.eye(k)
            if nf == 0:
                d0 = -np.linalg.solve(h00, g0)
                return d0, np.zeros((S, 0)), g0 @ d0
            gz = G[:, k:] + ridge * Z
            B = H[:, :k, k:]                                                 # (S, k, nf)
            D = H[:, k:, k:] + ridge * np.eye(nf)[None]
            rhs = np.concatenate([np.transpose(B, (0, 2, 1)), gz[:, :, None]], axis=2)
            sol = np.linalg.solve(D, rhs)                                    # D^-1 [B', g_z]
            schur = h00 - np.sum(B @ sol[:, :, :k], axis=0)
            d0 = -np.linalg.solve(schur, g0 - np.sum(B @ sol[:, :, k:], axis=0)[:, 0])
            dZ = -(sol[:, :, k] + sol[:, :, :k] @ d0)
            return d0, dZ, g0 @ d0 + np.sum(gz * dZ)

        warm = self.z if self.z is not None and self.z[0].size == k and self.z[1].shape == (S, nf) else None
        z0, Z = (warm[0].copy(), warm[1].copy()) if warm else (np.zeros(k), np.zeros((S, nf)))
        f, G, H = cost(z0, Z)
        for _ in range(30):   # Newton with backtracking: the cost is convex and twice differentiable a.e.
            d0, dZ, slope = newton_step(G, H)
            t = 1.0
            while t > 1e-6:
                f1, _, _ = cost(z0 + t * d0, Z + t * dZ, hessian=False)
                if f1 <= f + 1e-4 * t * slope:
                    break
                t *= 0.5
            z0, Z = z0 + t * d0, Z + t * dZ
            f, G, H = cost(z0, Z)
            if abs(slope) < 1e-10 * max(1.0, abs(f)):
                break
        self.z = (z0, Z)
        return float(z0[0])

    def step(self, meas):
        meas = np.asarray(meas, dtype=float)
        b = self.base
        x0 = b.estimate(meas) * self.mask
        floor = float(meas[self.fi])
        if self.cfg.futures == "oracle":
            futures = self._oracle(self.k, floor)
        elif self.cfg.futures == "own":
            futures = self._own(self.k)
        elif self.cfg.futures == "mirror":
            futures = self._mirror(floor)
        elif self.cfg.futures == "half-sines":
            futures = self._half_sines(floor)
        else:
            futures = self._still()
        if self.cfg.hybrid:
            u_law = b.step(meas)          # the MPC's own step: its filter and guard stay in step with the seat
            self.since_run = 0.0 if self.run else self.since_run + self.sample_time_s
            if self.since_run > self.cfg.hold_s:
                self.z = None
                self.xw = self.aw_a @ self.xw + self.aw_b[:, 0] * (float(self.arow @ x0) + self.adu * u_law)
                self.k += 1
                return u_law
        if self.law is not None:   # the LQG's force now, and the plan's deviation from it
            law = self.law
            y = meas[self.law_index]
            u_law = float((law.c[0] + self.stiff_c) @ self.law_x + (law.d[0] + self.stiff_d) @ y)
            X0 = np.concatenate([x0, self.law_x, [self.u_prev]])
            if self.cfg.stiff_blend:   # the prediction with the stiffening at the guard's present weight
                par = law.guard.params
                wgt = float(smoothstep(math.sqrt(law.guard._e2), par.stiffen_from_m, par.stiffen_to_m))
                self.__dict__.update(self.blend[int(np.argmin(np.abs(self.blend_weights - wgt)))])
            u = min(max(u_law + self._plan(X0, *futures), -self.F), self.F)
            if self.cfg.guarded and law.guard is not None:   # the LQG's own guard and stiffening after the plan
                rows = None if self.cfg.stiff else law.guard.stiffening_rows   # --stiff: already in the law
                stiff = 0.0 if rows is None else float(rows[0] @ self.law_x + rows[1] @ y)
                u = law.guard.apply(u, y, stiff)
            self.law_x = law.a @ self.law_x + law.b @ y + law.antiwindup * (u - u_law)
            self.u_prev = u
        else:
            u = min(max(self._plan(x0, *futures), -self.F), self.F)
        self.xw = self.aw_a @ self.xw + self.aw_b[:, 0] * (float(self.arow @ x0) + self.adu * u)
        b._x_pred = b._ad @ x0 + b._bd * u     # the estimator's prediction with the force applied
        b._u_prev = u
        self.k += 1
        return u


def main(argv=None) -> int:
    return exit_status(_main, argv)


def _main(argv) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--study", default="studies/shocks.toml")
    ap.add_argument("--input", default="bigbump")
    ap.add_argument("--truth", default="ideal")
    ap.add_argument("--duration", type=float, default=3.0)
    ap.add_argument("--futures", default="oracle", choices=FUTURES)
    ap.add_argument("--records", default="both", choices=("both", "bump", "pulse"))
    ap.add_argument("--horizon", type=float, default=0.5)
    ap.add_argument("--block", type=int, default=5)
    ap.add_argument("--dv0", type=float, default=0.3)
    ap.add_argument("--p-bump", type=float, default=0.5)
    ap.add_argument("--a2", type=float, default=0.0, help="a quadratic beside the fourth power, m/s^2 (0: none)")
    ap.add_argument("--unweighted", action="store_true", help="the seat acceleration unweighted in the cost")
    ap.add_argument("--hybrid", action="store_true", help="the default MPC, the plan only during a push")
    ap.add_argument("--lqr", type=float, default=0.0, help="the LQG's own cost times this beside the fourth power")
    ap.add_argument("--dv-growth", type=float, default=0.0,
                    help="half-sines: the prior's scale grows to this times the run's velocity so far (0: fixed)")
    ap.add_argument("--a-on", type=float, default=0.5, help="half-sines: a run starts at this |floor acc|, m/s^2")
    ap.add_argument("--hold", type=float, default=0.3, help="hybrid: the plan's hold after a run, s")
    ap.add_argument("--terminal", type=float, default=0.0,
                    help="the horizon's end pays for v^2/(2d) above this, m/s^2, in place of the velocity price")
    ap.add_argument("--terminal-price", type=float, default=100.0)
    ap.add_argument("--stroke-price", type=float, default=1e4,
                    help="the price of the stroke beyond the margin, in units of the stroke limit squared")
    ap.add_argument("--margin", type=float, default=0.046, help="the stroke the price starts at, m")
    ap.add_argument("--min-run", type=int, default=1, help="half-sines: samples of a run before it is forecast")
    ap.add_argument("--fit-tolerance", type=float, default=0.05,
                    help="half-sines: the misfit that counts, as a share of the run's peak")
    ap.add_argument("--around-lqg", type=float, default=None, metavar="KAPPA",
                    help="the plan is a deviation from the default LQG's own force (no guard), priced KAPPA per N^2")
    ap.add_argument("--stiff", action="store_true",
                    help="--around-lqg: the LQG's stiffened design throughout, in the prediction and on the seat")
    ap.add_argument("--stiff-blend", action="store_true",
                    help="--guarded: the prediction has the guard's stiffening at its present weight")
    ap.add_argument("--guarded", action="store_true",
                    help="--around-lqg: the LQG's own end-stop guard and stiffening after the planned force")
    ap.add_argument("--normalise", action="store_true",
                    help="half-sines, mirror: each scenario's cost over passive's on the scenario's record")
    args = ap.parse_args(argv)
    if args.normalise and args.futures not in ("half-sines", "mirror"):
        raise InputError(f"{args.study}: --normalise needs --futures half-sines or mirror")
    if args.around_lqg is not None and (args.around_lqg < 0 or args.lqr or args.hybrid):
        raise InputError(f"{args.study}: --around-lqg takes a price not below 0 and neither --lqr nor --hybrid")
    if (args.guarded or args.stiff) and args.around_lqg is None:
        raise InputError(f"{args.study}: --guarded and --stiff need --around-lqg")
    if args.stiff_blend and (not args.guarded or args.stiff):
        raise InputError(f"{args.study}: --stiff-blend needs --guarded and not --stiff")
    if args.hybrid and args.futures != "half-sines":
        raise InputError(f"{args.study}: --hybrid needs --futures half-sines")
    if (args.horizon <= 0 or args.block < 1 or args.dv0 <= 0 or not 0 <= args.p_bump < 1 or args.a2 < 0
            or args.a_on <= 0 or args.hold < 0 or args.lqr < 0 or args.dv_growth < 0 or args.margin <= 0):
        raise InputError(f"{args.study}: --horizon, --dv0, --a-on and --margin must be positive, --block at least 1, "
                         f"--p-bump in [0, 1), --a2, --hold, --lqr and --dv-growth not negative")
    spec = load_study(args.study)
    truths = [t for t in spec.truths if t.name == args.truth]
    if not truths:
        raise InputError(f"{args.study}: the study has no truth '{args.truth}'")
    inp = next((i for i in spec.inputs if i.name == args.input), None)
    if inp is None:
        raise InputError(f"{args.study}: the study has no input '{args.input}'")
    paired = inp.kind in ("bump", "pothole")    # a bump's record and the pulse its first lobe could be
    spec = dataclasses.replace(spec, duration_s=args.duration, front_points=0, truths=tuple(truths))
    setup = study_setup(spec)
    occ = next(o for o in resolve_occupants(spec.occupants, spec.axis, spec.folder, spec.path) if o.nominal)
    rec = study_records(spec)[inp.name]
    fs = setup.controller_rate_hz
    k_on = int(np.searchsorted(rec.time_s, float(inp.values.get("start_s", 1.0)) - 1e-12))
    push = np.array(rec.acc_mps2, dtype=float)
    if paired:
        push[first_lobe_end(push, k_on):] = 0.0
    grids = [controller_grid(rec.time_s, a, fs)[1] for a in (np.asarray(rec.acc_mps2, float), push)]
    weighting, axis = setup.weighting()
    settings = PlannerSettings(horizon_s=args.horizon, block=args.block, futures=args.futures, dv0_mps=args.dv0,
                               p_bump=args.p_bump, square_weight_mps2=args.a2, hybrid=args.hybrid,
                               a_on_mps2=args.a_on, hold_s=args.hold, lqr_weight=args.lqr,
                               dv_growth=args.dv_growth, weighted=not args.unweighted, normalise=args.normalise,
                               terminal_mps2=args.terminal, terminal_price=args.terminal_price,
                               fit_tolerance=args.fit_tolerance, min_run=args.min_run,
                               stroke_price=args.stroke_price, margin_m=args.margin,
                               deviation_price=args.around_lqg or 0.0, guarded=args.guarded,
                               stiff=args.stiff, stiff_blend=args.stiff_blend)
    # Without the floor path's lead (floor_lead_s, the default since issue 23's twenty-third pass): the plan puts a
    # forecast in place of the shaping filter's output, which the floor accelerometer's lag state would sit
    # behind; the probe's figures were measured without it.
    lqg_spec = ControllerSpec(name="lqg", family="lqg", options={"floor_lead_s": 0.0})
    base_spec = ControllerSpec(name="plan", family="mpc-osqp", options={"floor_lead_s": 0.0})
    design = lambda s: design_controller(setup, Design((s.name, occ.name, inp.name), s, occ, inp))[0]  # noqa: E731
    lqg, base = design(lqg_spec), design(base_spec)

    def vdv(ctrl, w, seat=False):
        rig, model, nonlinear = truth_parts(setup, occ, truths[0], w)
        r = run_truth(model, rig, nonlinear, ctrl, w, fs, SUBSTEPS, force_limit_n=setup.force_limit_n)
        ev = evaluate_acceleration(r.seat_acc, fs, weighting, axis)
        if seat:   # SEAT (ISO 10326-1): the weighted seat r.m.s. over the floor's
            return ev.aw_mps2 / evaluate_acceleration(np.asarray(w, float), fs, weighting, axis).aw_mps2
        return ev.vdv_mps175, float(np.max(np.abs(r.stroke)))
    passive = [vdv(None, w)[0] for w in grids]
    print(f"{args.study} {inp.name}, {truths[0].name} truth, {args.duration:g} s; futures {args.futures}, horizon "
          f"{args.horizon:g} s, blocks of {args.block}" + (f", dv0 {args.dv0:g} m/s" if args.futures == "half-sines"
                                                            else "") + (f", a2 {args.a2:g} m/s^2" if args.a2 else "")
          + (f", hybrid (a_on {args.a_on:g} m/s^2, hold {args.hold:g} s)" if args.hybrid else "")
          + (f", LQG cost x {args.lqr:g}" if args.lqr else "")
          + (f", prior grows x {args.dv_growth:g}" if args.dv_growth else "")
          + (", unweighted" if args.unweighted else "") + (", normalised by passive" if args.normalise else "")
          + (f", terminal a_t {args.terminal:g} m/s^2 x {args.terminal_price:g}" if args.terminal else "")
          + (f", fit tolerance {args.fit_tolerance:g}" if args.fit_tolerance != 0.05 else "")
          + (f", forecast from {args.min_run} samples" if args.min_run > 1 else "")
          + (f", stroke price {args.stroke_price:g}" if args.stroke_price != 1e4 else "")
          + (f", margin {1e3 * args.margin:g} mm" if args.margin != 0.046 else "")
          + (f", around the LQG (deviation price {args.around_lqg:g} per N^2)" if args.around_lqg is not None else "")
          + (", its guard after the plan" if args.guarded else "") + (", the stiffened LQG" if args.stiff else "")
          + (", the guard's stiffening in the prediction" if args.stiff_blend else ""))
    for i, label in enumerate(("bump", "pulse")):
        if args.records not in ("both", label) or (i == 1 and not paired):
            continue
        t0 = time.perf_counter()
        planner = ScenarioPlanner(base, settings, fs, weighting, float(setup.stroke_limit_m), float(setup.force_limit_n),
                                  records=grids, passive_vdv4=[p ** 4 for p in passive], own=i,
                                  law=lqg if args.around_lqg is not None else None)
        v, stroke = vdv(planner, grids[i])
        name = label if paired else ("pulse" if inp.kind == "shock" else "record")
        seat = "" if inp.kind in ("bump", "pothole", "shock") else (
            f"; SEAT lqg {vdv(lqg, grids[i], seat=True):.3f}, planner {vdv(planner, grids[i], seat=True):.3f}")
        print(f"  {name}: passive {passive[i]:.3f} m/s^1.75; ratio lqg "
              f"{vdv(lqg, grids[i])[0] / passive[i]:.3f}, planner {v / passive[i]:.3f} (stroke {1e3 * stroke:.1f} mm, "
              f"{time.perf_counter() - t0:.0f} s){seat}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
