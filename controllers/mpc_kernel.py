"""The force MPCs' unconstrained step, compiled (Numba): one call per sample, or a block of samples on a truth.

On random vibration an MPC's constraints are rarely active: step 1 of
:mod:`controllers.mpc_active_set` (the unconstrained optimum meets every row) answers nearly every
sample, and that step is a few small matrix-vector products.  Written with NumPy from Python it cost
about 45 us per sample at 500 Hz (47 filter states, N = 25), almost all of it call overhead: the Kalman
update, the affine distance-to-bounds vector and its minimum, the plan, the clips, the end-stop guard
and the prediction are a dozen NumPy and Python calls on arrays of 3 to 152 entries.
:func:`shortcut_step` does the same arithmetic in one compiled call, in the same order:

1. ``x0 = x_pred + L (y - Cm x_pred - Dm u_-1)`` (:meth:`controllers.mpc.MpcController.estimate`);
2. ``v = Vf_x x0 + Vf_0`` (``u_-1`` added to and taken from the first slew row's two entries);
   when any entry is below ``-1e-9`` (or not a number) nothing is written and 0 is returned: the
   Python step runs (the guessed active set, then the solver, then the fallback), from the same state;
3. the plan ``U = K_free x0``; not finite: 0 is returned, as in 2;
4. ``u = U_0`` in N, clipped to the slew and force limits, through the end-stop guard
   (:func:`workbench.physics.guard.guard_step`, compiled from its one source; with the stiffening force
   ``dK x0`` of :mod:`controllers.stiffening` when the MPC has one), and ``x_pred = Ad x0 + Bd u``.

The dot products run in another order than BLAS's, so a step agrees with the Python one to rounding
(the closed loops of ``tests/test_mpc_fast_path.py`` agree to 1e-13 of each channel's peak); a
shortcut row within rounding of its bound could in principle be decided the other way, which the
1e-9 tolerance makes a measure-zero event.

:func:`truth_block` runs the truth's samples (:func:`workbench.physics.stepper.driven_step`) with
:func:`shortcut_step` in one compiled loop until a step needs Python: the truth's driven loop
(:func:`workbench.rig.truth.run_truth`) then steps the controller from Python for that sample (where
the solver is called) and resumes the block.

The controller packs its fixed matrices (transposed: column by column, so that a product's inner loop
runs over independent rows and vectorises) into one float vector and its sizes and offsets into one
integer vector (:meth:`controllers.mpc_active_set.ActiveSetMpc._kernel_tables`): a compiled call
unboxes each argument, and a few arrays cost a fraction of twenty.

Compiled with ``cache=True``.  Numba keys the cached machine code on this file only, and the block
loop inlines the truth stepper and the guard (``workbench/physics``): :func:`_drop_stale_cache` keeps
the SHA-256 of this file and of ``workbench/physics/*.py`` beside the cache and removes this
module's cached machine code when one of them changes.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

import workbench.physics as _physics
from workbench.physics.stepper import driven_step, guard_step, jit, refresh_cache

__all__ = [
    "FEAS_TOL",
    "LAYOUT",
    "STATE",
    "shortcut_step",
    "truth_block",
]

#: The shortcut's feasibility tolerance (:data:`controllers.mpc_active_set._FEAS_TOL`, the same number).
FEAS_TOL = 1e-9
#: Names of the integer layout vector's entries, in order: sizes, the slew entries of ``v`` (-1: none),
#: the guard's stroke measurement (-1: no guard), then the offsets of the blocks in the float table (the last,
#: the stiffening gain's, -1 when the MPC has none).
LAYOUT = ("n", "ny", "horizon", "nv", "slew_up", "slew_down", "guard_stroke",
          "cm", "dm", "filter_gain", "vf_x", "vf_0", "k_free", "ad", "bd", "scalars", "guard_par", "stiffening")
#: Names of the controller's float state vector (:func:`truth_block`): the last force, N, and the guard's
#: velocity filter (velocity, last stroke, 1 once a stroke was seen), its count of active steps, its last
#: correction and the stroke's mean-square envelope.
STATE = ("u_prev_n", "guard_velocity_mps", "guard_stroke_m", "guard_seen", "guard_active_steps", "guard_correction_n",
         "guard_stroke_ms_m2")
_KN = 1000.0


def _drop_stale_cache() -> None:
    """Remove this module's cached machine code when it or a module of ``workbench.physics`` changed."""
    here = Path(__file__).resolve()
    physics = Path(_physics.__file__).resolve().parent
    refresh_cache(here.parent / "__pycache__", "mpc-kernel-sources.sha256", [here, *sorted(physics.glob("*.py"))],
                  (f"{here.stem}.*.nbi", f"{here.stem}.*.nbc"))


_drop_stale_cache()
_compiled = jit  # numba.njit(cache=True), as the stepper compiles



@_compiled
def _product(table, offset, rows, x, out):
    """``out = A x`` for the matrix ``A`` (``rows`` rows) stored transposed (column by column) at ``offset``.

    Each row's sum runs over the columns in order, as a row-by-row dot product would; the inner
    loop runs over the rows, independent lanes, so it vectorises without reordering a sum."""
    m = table[offset:offset + rows * x.size]
    o = out[:rows]
    o[:] = 0.0
    for j in range(x.size):  # on views of the column and the output: about 4x faster than indexing table
        xj = x[j]
        col = m[j * rows:(j + 1) * rows]
        for r in range(rows):
            o[r] += col[r] * xj


@_compiled
def shortcut_step(meas, x_pred, plan, scratch, table, layout, u_prev_n, guard_v, guard_s, guard_seen, guard_c,
                  guard_e2):
    """One MPC step when the unconstrained optimum meets every row (steps 1-4 of the module docstring).

    Parameters
    ----------
    meas : ndarray, shape (ny,)
        The measurement.
    x_pred : ndarray, shape (n,)
        The filter's prediction; replaced by the next one when the step is answered.
    plan : ndarray, shape (N,)
        Receives the plan U, kN, when the step is answered.
    scratch : ndarray, shape (n + ny + N + nv,)
        Work space.
    table, layout : ndarray
        The controller's packed matrices and their layout (:data:`LAYOUT`).
    u_prev_n : float
        The last force, N.
    guard_v, guard_s : float
        The guard's velocity estimate (m/s) and last stroke (m).
    guard_seen : float
        1 once the guard saw a stroke, else 0.
    guard_c : float
        The guard's last correction, N (:func:`workbench.physics.guard.engaged_force_n`).
    guard_e2 : float
        The stroke's mean-square envelope, m^2 (:func:`workbench.physics.guard.stroke_mean_square_m2`).

    Returns
    -------
    answered : int
        1: the step was answered here; 0: nothing was written (the Python step must run).
    u_n : float
        The force, N.
    guard_v : float
        The guard's new velocity estimate (its old one without a guard).
    guard_changed : int
        1 when the guard changed the force.
    guard_c : float
        The guard's new correction (its old one without a guard or when the step is not answered).
    guard_e2 : float
        The guard's new mean square (likewise).
    """
    n, ny, N, nv = layout[0], layout[1], layout[2], layout[3]
    slew_up, slew_down, gi = layout[4], layout[5], layout[6]
    o_cm, o_dm, o_l, o_vfx, o_vf0, o_kf, o_ad, o_bd, o_sc, o_gp = (layout[7], layout[8], layout[9], layout[10],
                                                                   layout[11], layout[12], layout[13], layout[14],
                                                                   layout[15], layout[16])
    u_max_n, slew_n, alpha, period_s = table[o_sc], table[o_sc + 1], table[o_sc + 2], table[o_sc + 3]
    u_prev_kn = u_prev_n / _KN
    x0 = scratch[:n]
    innov = scratch[n:n + ny]
    tmp = scratch[n + ny:n + ny + N]
    v = scratch[n + ny + N:n + ny + N + nv]
    # 1. The Kalman measurement update.
    _product(table, o_cm, ny, x_pred, innov)
    for i in range(ny):
        innov[i] = meas[i] - innov[i] - table[o_dm + i] * u_prev_n
    _product(table, o_l, n, innov, x0)
    for r in range(n):
        x0[r] = x_pred[r] + x0[r]
    # 2. Every row's distance to its bounds at the unconstrained optimum.
    _product(table, o_vfx, nv, x0, v)
    for r in range(nv):
        vr = v[r] + table[o_vf0 + r]
        if r == slew_up:
            vr += u_prev_kn
        elif r == slew_down:
            vr -= u_prev_kn
        if not vr >= -FEAS_TOL:
            return 0, u_prev_n, guard_v, 0, guard_c, guard_e2
    # 3. The plan (kept for the fallback's shifted plan).
    _product(table, o_kf, N, x0, tmp)
    for k in range(N):
        if not math.isfinite(tmp[k]):
            return 0, u_prev_n, guard_v, 0, guard_c, guard_e2
    for k in range(N):
        plan[k] = tmp[k]
    # 4. The clips, the guard, the prediction.
    u = tmp[0] * _KN
    if math.isfinite(slew_n):
        u = min(max(u, u_prev_n - slew_n), u_prev_n + slew_n)
    u = min(max(u, -u_max_n), u_max_n)
    changed = 0
    if gi >= 0:
        fi = table[o_sc + 4]  # the floor acceleration's measurement index, -1: not measured
        o_st = layout[17]
        stiff = 0.0  # the stiffening force dK x0, N (controllers.stiffening)
        if o_st >= 0:
            for r in range(n):
                stiff += table[o_st + r] * x0[r]
        out, guard_v, guard_c, guard_e2 = guard_step(u, stiff, meas[gi], meas[int(fi)] if fi >= 0.0 else 0.0, guard_v,
                                                     guard_s, guard_seen > 0.0, guard_c, guard_e2, table[o_gp:],
                                                     alpha, period_s)
        if out != u:
            changed = 1
        u = out
    _product(table, o_ad, n, x0, x_pred)
    for r in range(n):
        x_pred[r] = x_pred[r] + table[o_bd + r] * u
    return 1, u, guard_v, changed, guard_c, guard_e2


@_compiled
def truth_block(k0, every, substeps, delay_sub, force_limit_n, stroke_bound_m, force_bound_n, plant, effects, k1, state, y,
                seen, u, off_meas, pick, meas, x_pred, plan, scratch, table, layout, ctl):
    """Samples ``k0, k0 + 1, ...`` of the truth's driven loop with :func:`shortcut_step` as the controller.

    The controller steps on the samples ``k`` with ``k % every == 0`` and its force is held in between
    (:class:`workbench.simulation.multirate.HeldController`'s rule, ``every`` = 1: every sample).
    The arguments from ``substeps`` to ``meas`` are :func:`workbench.physics.stepper.driven_step`'s;
    ``x_pred`` to ``layout`` are :func:`shortcut_step`'s; ``ctl`` is the controller's float state
    (:data:`STATE`), read and updated.

    Returns
    -------
    k : int
        The sample the loop stopped at: the end of the run, the first sample the controller must be
        stepped from Python for (one of its instants; ``meas`` is its measurement), or the one that
        crossed a divergence bound.
    status : int
        0: ran to the end or stopped for the Python step; 2: ``k`` crossed a divergence bound
        (:data:`workbench.physics.stepper.STATUS_DIVERGED`).
    """
    K = off_meas.shape[0]
    gi = layout[6]
    for k in range(k0, K):
        if k % every == 0:  # the controller's instants; its force held in between (HeldController)
            answered, uk, gv, changed, gc, ge2 = shortcut_step(meas, x_pred, plan, scratch, table, layout, ctl[0],
                                                               ctl[1], ctl[2], ctl[3], ctl[5], ctl[6])
            if answered == 0:
                return k, 0
            ctl[0] = uk
            if gi >= 0:
                ctl[1] = gv
                ctl[2] = meas[gi]
                ctl[3] = 1.0
                ctl[4] += changed
                ctl[5] = gc
                ctl[6] = ge2
        uk = ctl[0]
        if driven_step(k, uk, substeps, delay_sub, force_limit_n, stroke_bound_m, force_bound_n, plant, effects, k1,
                       state, y, seen, u, off_meas, pick, meas) != 0:
            return k, 2
    return K, 0
