"""The truth simulator's per-sample loop, compiled (Numba): one stepper, one integration scheme.

:func:`workbench.rig.truth.run_truth` runs a controller that is a
:class:`~workbench.simulation.interface.LinearLaw` (the LQG, skyhook, a static
gain), the same law held over several samples (a slower controller), or none
(passive) entirely here: the controller's discrete state update with its force
limit and anti-windup, the sensors' errors, the actuator's saturation and
delay, and the plant's sub-steps.  Nothing here knows the rig: the caller
passes matrices, index positions and coded effects.

The scheme (docs/simulation.md, "One stepper"): each of the ``M`` sub-steps of
a sample is one step of fourth-order Lawson (integrating-factor) Runge-Kutta,
``x' = A x + B_w w(t) + B_u u + B_g g(x, t)``: the linear part, the floor's
triangle hold and the held command are the exact flow (``expm``), and only the
nonlinear forces ``g`` (frame friction and end-stops, the cushion's hardening,
a semi-active damper's force beyond its ``c_min`` part,
:mod:`workbench.physics.laws` compiled from the same source) are sampled, at
the classical RK4 stages ``t, t + h/2, t + h``.  Without a nonlinear force the
step is the exact sub-step map alone (the linear fast path, unchanged).  A
semi-active damper's delivered coefficient follows its command with the exact
first-order lag, evaluated at each stage's time.

:func:`simulator_loop` is the same for the simulator on the design model
(:meth:`workbench.simulation.simulator.Simulator.run`'s per-sample path): its
held-force recurrence with the law and the guard, through the same law step
(:func:`_law_step`) as :func:`truth_loop`.

A controller that is not linear (an MPC, a replay, a semi-active law) is
stepped from Python: :func:`driven_start` gives the first measurement, and each
:func:`driven_step` (:func:`driven_damper_step` for a damper's coefficient)
runs the rest of a sample from the controller's command and returns the next
measurement, through the same compiled parts (:func:`_measure`,
:func:`_advance`) as :func:`truth_loop`.

Compiled with ``cache=True``: the first process compiles (about 6 s of CPU,
measured in docs/simulation.md) and writes the machine code to ``__pycache__``
beside this file, or, where that is not writable (a read-only install), to
Numba's per-user cache (``NUMBA_CACHE_DIR``, else ``~/.cache/numba``); later
processes load it in about 0.3 s.  Where neither is writable, the functions are
compiled in every process (with a warning).

Numba keys each cached function on its own source file only, so the compiled loop,
which inlines the laws of ``laws.py`` and ``guard.py``, would keep an edited law's old
machine code.  :func:`_drop_stale_cache` keeps the SHA-256 of every module of this
package beside the cache and removes the package's cached machine code when it changes
(an install writes every file anew, so a per-user cache is refreshed by the stamps
Numba checks itself).
"""

from __future__ import annotations

import hashlib
import math
import types
import warnings
from pathlib import Path

import numba
import numpy as np

from workbench.physics import guard, laws

__all__ = [
    "FRAME_END_STOP",
    "FRAME_FRICTION",
    "STATUS_DIVERGED",
    "STATUS_NONFINITE",
    "STATUS_OK",
    "FRAME_DAMPER",
    "cushion_force_sum",
    "driven_damper_step",
    "driven_start",
    "driven_step",
    "frame_force_sum",
    "guard_arguments",
    "guard_step",
    "jit",
    "law_arguments",
    "lawson_columns",
    "refresh_cache",
    "replay_block",
    "simulator_loop",
    "truth_loop",
]

#: Frame-effect codes in :func:`truth_loop`'s ``frame_kind``: friction, end-stop, a semi-active damper
#: (its row of ``frame_par``: ``(c_min, c_max, yield_force_n, substep_s / time_constant_s)``).
FRAME_FRICTION, FRAME_END_STOP, FRAME_DAMPER = 0, 1, 2
#: Columns of the Lawson-RK4 block that follows the sub-step map in ``step_map`` (beyond its ``nx + 5``):
#: the half sub-step map over ``[x, floor_now, floor_next, command]`` (``nx + 3``), then, each as
#: (frame, cushion) columns of the force inputs ``B_g``, ``h/2 expm(A h/2) B_g``, ``h/2 B_g``,
#: ``h/6 expm(A h) B_g``, ``h/6 B_g`` (8).  ``step_map`` has ``nx + 5 + lawson_columns(nx)`` columns
#: where a nonlinear force acts, ``nx + 5`` (the exact map alone) where none does.
def lawson_columns(nx):
    """Columns of the Lawson block for ``nx`` states: ``nx + 3 + 8``."""
    return nx + 11
#: :func:`truth_loop` return codes: ran to the end, the controller returned a non-finite
#: command, a true value crossed a divergence bound.
STATUS_OK, STATUS_NONFINITE, STATUS_DIVERGED = 0, 1, 2


def refresh_cache(cache: Path, stamp_name: str, sources, machine_code=("*.nbi", "*.nbc")) -> None:
    """Remove cached machine code in ``cache`` when any of ``sources`` changed since it was written.

    The stamp ``cache/stamp_name`` holds the SHA-256 of the ``sources`` files' bytes; on a mismatch every
    file matching a glob of ``machine_code`` there goes and the new stamp is written.  Nothing is
    raised: where the folder is not writable Numba uses the per-user cache, which an install refreshes.

    Parameters
    ----------
    cache : Path
        The ``__pycache__`` folder Numba writes to.
    stamp_name : str
        The stamp's file name there.
    sources : sequence of Path
        The files whose edit makes the machine code stale, in a fixed order.
    machine_code : sequence of str
        Globs of the cached machine code to drop.
    """
    stamp = cache / stamp_name
    try:
        digest = hashlib.sha256(b"".join(Path(f).read_bytes() for f in sources)).hexdigest()
        if stamp.is_file() and stamp.read_text().strip() == digest:
            return
        for pattern in machine_code:
            for f in cache.glob(pattern):
                f.unlink(missing_ok=True)
        cache.mkdir(exist_ok=True)
        stamp.write_text(digest + "\n")
    except OSError:
        pass


def _drop_stale_cache() -> None:
    """Remove this package's cached machine code when any of its modules changed (:func:`refresh_cache`,
    stamp ``__pycache__/physics-sources.sha256`` over the package's ``*.py`` files)."""
    here = Path(__file__).resolve().parent
    refresh_cache(here / "__pycache__", "physics-sources.sha256", sorted(here.glob("*.py")))


_drop_stale_cache()


def jit(fn):
    """``numba.njit(cache=True)``, or without the cache where Numba finds nowhere to write it.

    Parameters
    ----------
    fn : callable

    Returns
    -------
    numba dispatcher
    """
    try:
        return numba.njit(cache=True)(fn)
    except RuntimeError as exc:  # "cannot cache function ...: no locator available"
        warnings.warn(f"numba cannot cache {fn.__name__} ({exc}); compiling it in every process",
                      RuntimeWarning, stacklevel=2)
        return numba.njit(fn)



#: LLVM may reorder (and fuse) the additions of a dot product, so it vectorises them: a row of the law's
#: 48-state update is then a few SIMD instructions instead of 48 dependent additions.  Only the order of
#: the rounding changes (about 1e-16 of each sum); no NaN or infinity assumption is made, so the loops'
#: finiteness checks keep their meaning.
_REORDER = {"reassoc", "contract", "nsz"}


def _row_dot(m, r, x, n):
    """``sum(m[r, i] * x[i] for i < n)``, its additions reordered (:data:`_REORDER`)."""
    acc = 0.0
    for i in range(n):
        acc += m[r, i] * x[i]
    return acc


def _dot(a, x, n):
    """``sum(a[i] * x[i] for i < n)``, its additions reordered (:data:`_REORDER`)."""
    acc = 0.0
    for i in range(n):
        acc += a[i] * x[i]
    return acc


def _jit_reordered(fn):
    """:func:`jit` with :data:`_REORDER`."""
    try:
        return numba.njit(cache=True, fastmath=_REORDER)(fn)
    except RuntimeError:  # no cache locator (as jit)
        return numba.njit(fastmath=_REORDER)(fn)


_row_dot = _jit_reordered(_row_dot)
_dot = _jit_reordered(_dot)


_friction = jit(laws.friction_force_n)
_end_stop = jit(laws.end_stop_force_n)
_cushion = jit(laws.cushion_force_n)
_saturate = jit(laws.saturate)
_damper_force = jit(laws.damper_force_n)
_lag_toward = jit(laws.lag_toward)


def _jit_calling(fn, **compiled):
    """:func:`jit` of ``fn`` with the named module globals it calls bound to their compiled versions."""
    clone = types.FunctionType(fn.__code__, {**fn.__globals__, **compiled}, fn.__name__, fn.__defaults__,
                               fn.__closure__)
    clone.__module__, clone.__qualname__, clone.__doc__ = fn.__module__, fn.__qualname__, fn.__doc__
    return jit(clone)


_smoothstep = jit(guard.smoothstep)
_distance_floor = _jit_calling(guard.distance_floor_m, smoothstep=_smoothstep)
_stop_distance = _jit_calling(guard.stop_distance_m, distance_floor_m=_distance_floor)
_guarded_force = _jit_calling(guard.guarded_force_n, smoothstep=_smoothstep, stop_distance_m=_stop_distance)
_stroke_velocity = jit(guard.stroke_velocity_mps)
_faded_force = _jit_calling(guard.faded_force_n, smoothstep=_smoothstep)
_engaged_force = _jit_calling(guard.engaged_force_n, stop_distance_m=_stop_distance)
_stroke_mean_square = jit(guard.stroke_mean_square_m2)
_stiffened_force = _jit_calling(guard.stiffened_force_n, smoothstep=_smoothstep)
_friction_compensation = _jit_calling(guard.friction_compensation_n, smoothstep=_smoothstep)
_friction_compensated = _jit_calling(guard.friction_compensated_force_n, friction_compensation_n=_friction_compensation)
#: :func:`workbench.physics.guard.guard_step` compiled: one sample of the guard, as the truth loops, the MPC kernel
#: and :meth:`controllers.endstop.EndstopGuard.apply` run it.
guard_step = _jit_calling(guard.guard_step, stroke_velocity_mps=_stroke_velocity, faded_force_n=_faded_force,
                          guarded_force_n=_guarded_force, engaged_force_n=_engaged_force,
                          stroke_mean_square_m2=_stroke_mean_square, stiffened_force_n=_stiffened_force,
                          friction_compensated_force_n=_friction_compensated)


@jit
def frame_force_sum(frame_kind, frame_law, frame_par, stroke_m, stroke_vel_mps):
    """Sum of the coded frame forces (friction, end-stop) at one stroke and velocity, N.

    Parameters
    ----------
    frame_kind : ndarray of int64, shape (n,)
        :data:`FRAME_FRICTION` or :data:`FRAME_END_STOP` per effect.
    frame_law : ndarray of int64, shape (n,)
        The friction law's code (:data:`workbench.physics.laws.FRICTION_LAWS`); unused for a stop.
    frame_par : ndarray, shape (n, 3) or (n, 4)
        ``(force_n, smoothing_mps, 0)`` or ``(travel_m, stiffness_n_per_m, exponent)``; a
        :data:`FRAME_DAMPER` row is skipped here (its force needs the coefficient: :func:`_state_forces`).
    stroke_m, stroke_vel_mps : float

    Returns
    -------
    float
    """
    total = 0.0
    for i in range(frame_kind.size):
        if frame_kind[i] == 0:
            total += _friction(stroke_vel_mps, frame_par[i, 0], frame_par[i, 1], frame_law[i])
        elif frame_kind[i] == 1:
            total += _end_stop(stroke_m, frame_par[i, 0], frame_par[i, 1], frame_par[i, 2])
    return total


@jit
def cushion_force_sum(cush_law, cush_par, compression_m, k1):
    """Sum of the coded cushion-hardening forces at one compression, N.

    Parameters
    ----------
    cush_law : ndarray of int64, shape (n,)
        Codes of :data:`workbench.physics.laws.CUSHION_LAWS`.
    cush_par : ndarray, shape (n, 2)
        ``(ratio, exponent)`` of each.
    compression_m : float
    k1 : float
        The nominal interface stiffness, N/m.

    Returns
    -------
    float
    """
    total = 0.0
    for i in range(cush_law.size):
        total += _cushion(compression_m, k1, cush_par[i, 0], cush_par[i, 1], cush_law[i])
    return total


@jit
def _output_forces(s, v, dc, frame_kind, frame_law, frame_par, cush_law, cush_par, k1, coefficient):
    """(frame force, cushion force) at the stroke ``s``, stroke velocity ``v`` and cushion compression ``dc``.

    A :data:`FRAME_DAMPER` effect adds the damper's force beyond its ``c_min`` part
    (:meth:`workbench.seat.semi_active.SemiActiveDamper.extra_force_n`) at the delivered ``coefficient``.
    """
    f_frame = frame_force_sum(frame_kind, frame_law, frame_par, s, v)
    for i in range(frame_kind.size):
        if frame_kind[i] == 2:
            f_frame += _damper_force(coefficient, v, frame_par[i, 0], frame_par[i, 1], frame_par[i, 2]) \
                + frame_par[i, 0] * v
    return f_frame, cushion_force_sum(cush_law, cush_par, dc, k1)


@jit
def _state_forces(c_nl, x, frame_kind, frame_law, frame_par, cush_law, cush_par, k1, coefficient=0.0):
    """(frame force, cushion force) at the state ``x``: stroke, velocity and compression are ``c_nl[:, :nx] @ x``
    (:func:`_output_forces`)."""
    s, v, dc = 0.0, 0.0, 0.0
    for i in range(x.size):
        s += c_nl[0, i] * x[i]
        v += c_nl[1, i] * x[i]
        dc += c_nl[2, i] * x[i]
    return _output_forces(s, v, dc, frame_kind, frame_law, frame_par, cush_law, cush_par, k1, coefficient)


@jit
def _damper_row(frame_kind):
    """The row of the semi-active damper in the coded frame effects, or -1."""
    for i in range(frame_kind.size):
        if frame_kind[i] == 2:
            return i
    return -1


@jit
def _coefficient_at(frame_kind, frame_par, f0, elapsed_substeps):
    """The damper's delivered coefficient ``elapsed_substeps`` sub-steps into the sample (0 without one).

    ``f0[2]`` is the coefficient at the sample's start, ``f0[3]`` the (clipped) command it lags toward.
    """
    i = _damper_row(frame_kind)
    if i < 0:
        return 0.0
    return _lag_toward(f0[3], f0[2], math.exp(-elapsed_substeps * frame_par[i, 3]))


@jit
def _lawson_substep(step_map, c_nl, x, xn, w_now, w_next, u, g1f, g1c, elapsed, effects, k1, f0, stage):
    """One Lawson-RK4 sub-step of the state ``x`` into ``xn``, from the forces ``(g1f, g1c)`` at ``x``.

    ``step_map`` carries the exact map (first ``nx + 5`` columns) and the Lawson block
    (:func:`lawson_columns`: its last six columns, ``h/2 H B_g``, ``h/6 E B_g``, ``h/6 B_g``, are read
    here).  The stages need only the forces' inputs, so ``c_nl`` carries, after its ``nx`` columns, their
    projections: ``c_nl`` times the half sub-step map (``nx + 3``), times ``h/2 H B_g`` and ``h/2 B_g``
    (2 each).  ``stage`` is scratch of shape ``(3, nx)``.  ``elapsed``: sub-steps since the sample's
    start; the damper's coefficient is taken at each stage's time from ``f0[2:4]`` (:func:`_coefficient_at`).
    """
    frame_kind, frame_law, frame_par, cush_law, cush_par = effects
    nx = x.size
    L1 = nx + 5 + nx + 3   # h/2 H B_g (2), h/2 B_g (2), h/6 E B_g (2), h/6 B_g (2) in step_map
    P0 = nx                # c_nl @ the half sub-step map
    P1 = nx + nx + 3       # c_nl @ h/2 H B_g (2), c_nl @ h/2 B_g (2)
    ez, ph, yo = stage[0], stage[1], stage[2]
    for r in range(nx):  # E z: the exact flow over the sub-step
        ez[r] = _row_dot(step_map, r, x, nx) + (step_map[r, nx] * w_now + step_map[r, nx + 1] * w_next
                                                 + step_map[r, nx + 2] * u)
    for k in range(3):  # C H z: the forces' inputs after the exact flow over half the sub-step
        b = c_nl[k, P0 + nx] * w_now + c_nl[k, P0 + nx + 1] * w_next + c_nl[k, P0 + nx + 2] * u
        for i in range(nx):
            b += c_nl[k, P0 + i] * x[i]
        ph[k] = b
    # Stage 2: C (H z + h/2 H b g1), at t + h/2.
    for k in range(3):
        yo[k] = ph[k] + c_nl[k, P1] * g1f + c_nl[k, P1 + 1] * g1c
    c_half = _coefficient_at(frame_kind, frame_par, f0, elapsed + 0.5)
    g2f, g2c = _output_forces(yo[0], yo[1], yo[2], frame_kind, frame_law, frame_par, cush_law, cush_par, k1, c_half)
    # Stage 3: C (H z + h/2 b g2), at t + h/2.
    for k in range(3):
        yo[k] = ph[k] + c_nl[k, P1 + 2] * g2f + c_nl[k, P1 + 3] * g2c
    g3f, g3c = _output_forces(yo[0], yo[1], yo[2], frame_kind, frame_law, frame_par, cush_law, cush_par, k1, c_half)
    # Stage 4: C (E z + h H b g3), at t + h.
    for k in range(3):
        acc = 2.0 * (c_nl[k, P1] * g3f + c_nl[k, P1 + 1] * g3c)
        for i in range(nx):
            acc += c_nl[k, i] * ez[i]
        yo[k] = acc
    c_end = _coefficient_at(frame_kind, frame_par, f0, elapsed + 1.0)
    g4f, g4c = _output_forces(yo[0], yo[1], yo[2], frame_kind, frame_law, frame_par, cush_law, cush_par, k1, c_end)
    # x+ = E z + h/6 (E b g1 + 2 H b (g2 + g3) + b g4).
    for r in range(nx):
        xn[r] = ez[r] + step_map[r, L1 + 4] * g1f + step_map[r, L1 + 5] * g1c \
            + (2.0 / 3.0) * (step_map[r, L1] * (g2f + g3f) + step_map[r, L1 + 1] * (g2c + g3c)) \
            + step_map[r, L1 + 6] * g4f + step_map[r, L1 + 7] * g4c


@jit
def truth_loop(step_map, out_map, d_force, c_nl, wj, substeps, delay_sub, off_meas, pick,
               law_a, law_b, law_c, law_d, law_x0, law_limit_n, law_antiwindup, guard_stroke, guard_par,
               guard_filter, every, force_limit_n, frame_kind, frame_law, frame_par, cush_law, cush_par, k1,
               stroke_bound_m, force_bound_n, index):
    """Run the truth loop of :func:`workbench.rig.truth.run_truth` for a linear controller.

    Parameters
    ----------
    step_map : ndarray, shape (nx, nx + 5)
        One sub-step ``x <- step_map @ [x, floor_now, floor_next, command, frame_force, cushion_force]``.
    out_map : ndarray, shape (nrec, nx + nin)
        Recorded rows over ``[x, the model's inputs]``.
    d_force : ndarray, shape (nread,)
        How the acting force enters each readable row.
    c_nl : ndarray, shape (3, nx)
        Stroke, stroke velocity and cushion compression from the state.
    wj : ndarray, shape (K * substeps + 1,)
        The floor at every sub-step boundary.
    substeps, delay_sub : int
        Sub-steps per sample; the actuator's delay in sub-steps.
    off_meas : ndarray, shape (K, 1 + nread)
        Sensor offsets of every measurable signal.
    pick : ndarray of int64, shape (nm,)
        The controller's measurement ``i`` is measurable column ``pick[i]``.
    law_a, law_b, law_c, law_d, law_x0, law_limit_n, law_antiwindup :
        The controller's :class:`~workbench.simulation.interface.LinearLaw` (``law_c``,
        ``law_d`` as rows; ``law_antiwindup`` zeros for none).
    guard_stroke : int
        The end-stop guard after the law (:mod:`workbench.physics.guard`) reads the controller's
        measurement ``guard_stroke`` as the stroke; -1: no guard.
    guard_par : ndarray
        The guard's parameters (:data:`workbench.physics.guard.GUARD_ARGUMENTS`).
    guard_filter : ndarray, shape (3,)
        ``(alpha, sample_time_s)`` of its stroke-velocity filter, and the index of the floor acceleration
        in the measurement (-1: not measured) for its floor credit.
    every : int
        The law steps on every ``every``-th sample and its command is held in between.
    force_limit_n : float
        The actuator delivers the command clipped to this, N.
    frame_kind, frame_law, frame_par : :func:`frame_force_sum`'s coded frame effects.
    cush_law : ndarray of int64, shape (nc,)
    cush_par : ndarray, shape (nc, 2)
        ``(ratio, exponent)`` of each cushion effect.
    k1 : float
        The rig's nominal interface stiffness, N/m.
    stroke_bound_m, force_bound_n : float
        Divergence bounds.
    index : ndarray of int64
        Positions: ``o_floor, o_force, o_frame, o_cush`` in ``out_map``'s inputs (after ``nx``),
        ``r_stroke, r_force`` in the recorded rows.

    Returns
    -------
    y : ndarray, shape (K, nrec)
    seen : ndarray, shape (K, 1 + nread)
        True measurable values at the measurement instant.
    u : ndarray, shape (K,)
        Commands.
    samples : int
        Samples run (K, or the sample where the run stopped).
    status : int
        :data:`STATUS_OK`, :data:`STATUS_NONFINITE` (``u[samples]`` is the command) or
        :data:`STATUS_DIVERGED` (row ``samples`` of ``y`` and ``u`` hold the values that crossed).
    guard_active : int
        Controller steps on which the guard changed the law's force.
    """
    K = off_meas.shape[0]
    nm = pick.size
    nc = law_x0.size
    plant = (step_map, out_map, d_force, c_nl, wj, index)
    effects = (frame_kind, frame_law, frame_par, cush_law, cush_par)
    y, seen, u, state = _allocate(K, substeps, delay_sub, step_map, out_map, d_force)
    law = (law_a, law_b, law_c, law_d, law_limit_n, law_antiwindup, guard_stroke, guard_par, guard_filter)
    meas = np.zeros(nm)
    xc, xcn, guard_state = law_x0.copy(), np.zeros(nc), np.zeros(5)
    held = 0.0
    for k in range(K):
        _measure(k, substeps, plant, effects, k1, state, seen)
        # The controller: its law on its own samples, the command held in between.
        if k % every == 0:
            for i in range(nm):
                meas[i] = seen[k, pick[i]] + off_meas[k, pick[i]]
            held = _law_step(law, meas, xc, xcn, guard_state, k == 0)
        uk = held
        if not math.isfinite(uk):
            u[k] = uk
            return y, seen, u, k, 1, int(guard_state[2])
        if _advance(k, uk, substeps, delay_sub, force_limit_n, stroke_bound_m, force_bound_n, plant, effects, k1,
                    state, y, u) != 0:
            return y, seen, u, k, 2, int(guard_state[2])
    return y, seen, u, K, 0, int(guard_state[2])


@jit
def _law_step(law, meas, xc, xcn, guard_state, first):
    """One step of a controller's :class:`~workbench.simulation.interface.LinearLaw` and the end-stop guard after
    it, as :meth:`controllers.linear.LinearController.step` and :meth:`controllers.endstop.EndstopGuard.apply` run
    them: the command (N); ``xc`` advanced (``xcn`` is scratch).

    ``law`` is ``(a, b, c, d, force_limit_n, antiwindup, guard_stroke, guard_par, guard_filter)`` (the
    :func:`truth_loop` arguments of those names); ``guard_state`` is ``[previous stroke, velocity estimate,
    steps on which the guard changed the force, the guard's last correction, the stroke's mean-square envelope]``; ``first``: the guard's first step
    (no previous stroke).
    """
    law_a, law_b, law_c, law_d, law_limit_n, law_antiwindup, guard_stroke, guard_par, guard_filter = law
    nm, nc = meas.size, xc.size
    uu = _dot(law_c, xc, nc)
    for i in range(nm):
        uu += law_d[i] * meas[i]
    cmd = _saturate(uu, law_limit_n)
    if guard_stroke >= 0:  # the end-stop guard after the law (controllers.endstop.EndstopGuard.apply)
        s_now = meas[guard_stroke]
        floor = meas[int(guard_filter[2])] if guard_filter[2] >= 0.0 else 0.0
        stiff = 0.0  # the law's stiffening force, c_s x + d_s m (guard_arguments)
        if guard_filter.size > 3:
            for r in range(nc):
                stiff += guard_filter[3 + r] * xc[r]
            for i in range(nm):
                stiff += guard_filter[3 + nc + i] * meas[i]
        guarded, guard_state[1], guard_state[3], guard_state[4] = guard_step(
            cmd, stiff, s_now, floor, guard_state[1], guard_state[0], not first, guard_state[3], guard_state[4],
            guard_par, guard_filter[0], guard_filter[1])
        guard_state[0] = s_now
        if guarded != cmd:
            guard_state[2] += 1.0
        cmd = guarded
    if nc > 0:
        for r in range(nc):
            acc = _row_dot(law_a, r, xc, nc)
            for i in range(nm):
                acc += law_b[r, i] * meas[i]
            xcn[r] = acc + law_antiwindup[r] * (cmd - uu)
        for r in range(nc):
            xc[r] = xcn[r]
    return cmd


@jit
def _allocate(K, substeps, delay_sub, step_map, out_map, d_force):
    """The records (y, seen, u) and the loop's state (x, x next, zo, yk, delivered command per sub-step, f0).

    ``f0``: the frame and cushion forces at the sample's start, then a semi-active damper's delivered
    coefficient there and the (clipped) coefficient it was commanded.
    """
    nx, nrec = step_map.shape[0], out_map.shape[0]
    state = (np.zeros(nx), np.zeros(nx), np.zeros(out_map.shape[1]), np.zeros(nrec),
             np.zeros(K * substeps + delay_sub + 1), np.zeros(4))
    return np.zeros((K, nrec)), np.zeros((K, 1 + d_force.size)), np.zeros(K), state


@jit
def _outputs(out_map, zo, yk):
    for r in range(out_map.shape[0]):
        yk[r] = _row_dot(out_map, r, zo, out_map.shape[1])


@jit
def _measure(k, M, plant, effects, k1, state, seen):
    """Sample ``k`` up to the controller: the forces at the state, the outputs, what the sensors see."""
    step_map, out_map, d_force, c_nl, wj, index = plant
    frame_kind, frame_law, frame_par, cush_law, cush_par = effects
    x, xn, zo, yk, ucmd_sub, f0 = state
    nx = x.size
    j0 = k * M
    f0[0], f0[1] = 0.0, 0.0
    if frame_kind.size + cush_law.size > 0:
        f0[0], f0[1] = _state_forces(c_nl, x, frame_kind, frame_law, frame_par, cush_law, cush_par, k1, f0[2])
    acting_before = ucmd_sub[j0 - 1] if j0 >= 1 else 0.0
    for i in range(nx):
        zo[i] = x[i]
    zo[nx + index[0]] = wj[j0]
    zo[nx + index[1]] = ucmd_sub[j0]
    zo[nx + index[2]] = f0[0]
    zo[nx + index[3]] = f0[1]
    _outputs(out_map, zo, yk)
    seen[k, 0] = wj[j0]
    for r in range(d_force.size):
        seen[k, 1 + r] = yk[r] + d_force[r] * (acting_before - zo[nx + index[1]])


@jit
def _advance(k, uk, M, delay_sub, force_limit_n, stroke_bound_m, force_bound_n, plant, effects, k1, state, y, u):
    """Sample ``k`` from the command ``uk`` on: record, check the bounds, step the sub-steps; 0, or 2 past a bound."""
    step_map, out_map, d_force, c_nl, wj, index = plant
    frame_kind, frame_law, frame_par, cush_law, cush_par = effects
    x, xn, zo, yk, ucmd_sub, f0 = state
    nx = x.size
    j0 = k * M
    u[k] = uk
    delivered = _saturate(uk, force_limit_n)
    for j in range(j0 + delay_sub, j0 + delay_sub + M):
        ucmd_sub[j] = delivered
    if delay_sub == 0:
        zo[nx + index[1]] = ucmd_sub[j0]
        _outputs(out_map, zo, yk)
    for r in range(yk.size):
        y[k, r] = yk[r]
    if not (abs(yk[index[4]]) <= stroke_bound_m and abs(uk) <= force_bound_n
            and abs(yk[index[5]]) <= force_bound_n):
        return 2
    if frame_kind.size + cush_law.size == 0:  # linear: the exact sub-step map alone
        for j in range(j0, j0 + M):
            for r in range(nx):
                xn[r] = _row_dot(step_map, r, x, nx) + (step_map[r, nx] * wj[j] + step_map[r, nx + 1] * wj[j + 1]
                                                        + step_map[r, nx + 2] * ucmd_sub[j])
            for r in range(nx):
                x[r] = xn[r]
        return 0
    stage = np.empty((3, nx))
    g1f, g1c = f0[0], f0[1]
    for j in range(j0, j0 + M):
        if j > j0:
            g1f, g1c = _state_forces(c_nl, x, frame_kind, frame_law, frame_par, cush_law, cush_par, k1,
                                     _coefficient_at(frame_kind, frame_par, f0, j - j0))
        _lawson_substep(step_map, c_nl, x, xn, wj[j], wj[j + 1], ucmd_sub[j], g1f, g1c, j - j0, effects, k1, f0,
                        stage)
        for r in range(nx):
            x[r] = xn[r]
    i = _damper_row(frame_kind)
    if i >= 0:  # the exact first-order response over the sample (a convex combination: stays in range)
        f0[2] = _lag_toward(f0[3], f0[2], math.exp(-M * frame_par[i, 3]))
    return 0


@jit
def driven_start(K, substeps, delay_sub, plant, effects, k1, off_meas, pick, coefficient=0.0):
    """A loop driven from Python (a controller stepped there): the records, the state, sample 0's measurement.

    ``coefficient``: a semi-active damper's delivered coefficient at rest (its ``c_min``; unused without one).

    Returns
    -------
    y, seen, u, state, meas
        As :func:`truth_loop`'s; ``meas`` is what the controller reads at sample 0.
    """
    step_map, out_map, d_force = plant[0], plant[1], plant[2]
    y, seen, u, state = _allocate(K, substeps, delay_sub, step_map, out_map, d_force)
    state[5][2] = coefficient
    state[5][3] = coefficient
    _measure(0, substeps, plant, effects, k1, state, seen)
    meas = np.zeros(pick.size)
    for i in range(pick.size):
        meas[i] = seen[0, pick[i]] + off_meas[0, pick[i]]
    return y, seen, u, state, meas


@jit
def driven_step(k, uk, substeps, delay_sub, force_limit_n, stroke_bound_m, force_bound_n, plant, effects, k1, state,
                y, seen, u, off_meas, pick, meas):
    """Sample ``k`` from the controller's command ``uk`` on, then sample ``k + 1``'s measurement into ``meas``.

    Returns
    -------
    int
        :data:`STATUS_OK` or :data:`STATUS_DIVERGED` (row ``k`` holds the values that crossed).
    """
    if _advance(k, uk, substeps, delay_sub, force_limit_n, stroke_bound_m, force_bound_n, plant, effects, k1,
                state, y, u) != 0:
        return 2
    if k + 1 < off_meas.shape[0]:
        _measure(k + 1, substeps, plant, effects, k1, state, seen)
        for i in range(pick.size):
            meas[i] = seen[k + 1, pick[i]] + off_meas[k + 1, pick[i]]
    return 0


@jit
def replay_block(k0, every, commands, substeps, delay_sub, force_limit_n, stroke_bound_m, force_bound_n, plant, effects,
                 k1, state, y, seen, u, off_meas, pick, meas):
    """Samples ``k0, k0 + 1, ...`` of the driven loop with a recorded command sequence as the controller.

    The command at sample ``k`` is ``commands[min(k // every, n - 1)]``: the replay steps once per
    controller instant (``every`` samples, :class:`workbench.simulation.multirate.HeldController`'s rule)
    and holds its last command past the end, as :class:`workbench.rig.replay.Replay` does stepped from
    Python.  The arguments from ``substeps`` to ``meas`` are :func:`driven_step`'s.

    Returns
    -------
    k : int
        The sample the loop stopped at: the end of the run, a non-finite command (left to the caller,
        which reports it), or the sample that crossed a divergence bound.
    status : int
        :data:`STATUS_OK` or :data:`STATUS_DIVERGED`.
    """
    K = off_meas.shape[0]
    last = commands.size - 1
    for k in range(k0, K):
        uk = commands[min(k // every, last)]
        if not (uk - uk == 0.0):
            return k, 0
        if driven_step(k, uk, substeps, delay_sub, force_limit_n, stroke_bound_m, force_bound_n, plant, effects, k1,
                       state, y, seen, u, off_meas, pick, meas) != 0:
            return k, 2
    return K, 0


@jit
def driven_damper_step(k, coefficient_cmd, substeps, delay_sub, stroke_bound_m, force_bound_n, plant, effects, k1,
                       state, y, seen, u, off_meas, pick, meas):
    """:func:`driven_step` for a semi-active damper: the controller commanded a coefficient, not a force.

    ``coefficient_cmd`` is the command clipped to the damper's range; the delivered coefficient lags toward
    it over the sample (exactly, at every stage of every sub-step) and the actuator's command is 0.

    Returns
    -------
    int
        :data:`STATUS_OK` or :data:`STATUS_DIVERGED`.
    """
    state[5][3] = coefficient_cmd
    return driven_step(k, 0.0, substeps, delay_sub, math.inf, stroke_bound_m, force_bound_n, plant, effects, k1,
                       state, y, seen, u, off_meas, pick, meas)


@jit
def simulator_loop(phi, floor_now, floor_next, force_late, force_early, delay_periods, has_early, meas_c, meas_dw,
                   meas_du, is_state, w, x0, law_a, law_b, law_c, law_d, law_x0, law_limit_n, law_antiwindup,
                   guard_stroke, guard_par, guard_filter, every, state_bound, watch_block):
    """The per-sample loop of :meth:`workbench.simulation.simulator.Simulator.run` for a linear law, compiled.

    The held-force recurrence of the simulator's Python loop (``Simulator._run_per_sample``, the reference)
    with the controller's law and the end-stop guard after it (:func:`_law_step`) in place of
    ``controller.step``: per sample ``k`` the measurement ``cm x + dw w[k] (+ du u[k-n-1])``, the law's
    command (stepped every ``every`` samples and held in between), then
    ``x <- phi x + floor_now w[k] + floor_next w[k+1] + force_late u[k-n] (+ force_early u[k-n-1])``.

    Parameters
    ----------
    phi, floor_now, floor_next, force_late, force_early : ndarray
        The plant's one-period map (:class:`workbench.simulation.discretisation.HeldPlant`).
    delay_periods : int
        Whole periods ``n`` of actuator delay.
    has_early : bool
        A fractional period of delay (``force_early`` acts).
    meas_c : ndarray, shape (nm, nx)
    meas_dw, meas_du : ndarray, shape (nm,)
        Measurement ``meas_c x + meas_dw w + meas_du u`` (``meas_du`` zeros: no force term).
    is_state : bool
        The measurement is the state itself.
    w : ndarray, shape (K + 1,)
        The floor on the controller grid, m/s^2.
    x0 : ndarray, shape (nx,)
        The plant's initial state.
    law_a, law_b, law_c, law_d, law_x0, law_limit_n, law_antiwindup, guard_stroke, guard_par, guard_filter, every :
        The law and its guard, as for :func:`truth_loop`.
    state_bound : float
        The state backstop (``DIVERGENCE_STATE``).
    watch_block : int
        The backstop looks at the states once per this many samples, as the Python loop does.

    Returns
    -------
    xs : ndarray, shape (K + 1, nx)
        The plant state at every sample (rows from ``samples`` on are undefined when the run stopped).
    upad : ndarray, shape (K + n + 2,)
        The commands with ``n + 1`` leading zeros (``u[k]`` at ``upad[k + n + 1]``).
    meas : ndarray, shape (nm,)
        The last measurement (that of sample ``samples`` when the command there was not finite).
    samples : int
        ``K + 1`` when the run ended; the non-finite command's sample; or the samples run before the backstop.
    status : int
        :data:`STATUS_OK`, :data:`STATUS_NONFINITE` or :data:`STATUS_DIVERGED` (the state backstop).
    guard_active : int
        Controller steps on which the guard changed the law's force.
    """
    K = w.size - 1
    nx, nm, nc = x0.size, meas_dw.size, law_x0.size
    n = delay_periods
    law = (law_a, law_b, law_c, law_d, law_limit_n, law_antiwindup, guard_stroke, guard_par, guard_filter)
    use_du = False
    for i in range(nm):
        if meas_du[i] != 0.0:
            use_du = True
    xs = np.empty((K + 1, nx))
    upad = np.zeros(K + n + 2)
    x, xn = x0.copy(), np.zeros(nx)
    meas = np.zeros(nm)
    xc, xcn, guard_state = law_x0.copy(), np.zeros(nc), np.zeros(5)
    held = 0.0
    beyond = False
    for k in range(K + 1):
        if k % every == 0:
            if is_state:
                for i in range(nx):
                    meas[i] = x[i]
            else:
                for r in range(nm):
                    acc = 0.0
                    for i in range(nx):
                        acc += meas_c[r, i] * x[i]
                    acc = acc + w[k] * meas_dw[r]
                    if use_du:
                        acc = acc + meas_du[r] * upad[k]
                    meas[r] = acc
            held = _law_step(law, meas, xc, xcn, guard_state, k == 0)
        if not math.isfinite(held):
            upad[k + n + 1] = held
            return xs, upad, meas, k, 1, int(guard_state[2])
        upad[k + n + 1] = held
        for i in range(nx):
            xs[k, i] = x[i]
            if not abs(x[i]) <= state_bound:  # nan too
                beyond = True
        if k % watch_block == watch_block - 1:
            if beyond:
                return xs, upad, meas, k + 1, 2, int(guard_state[2])
            beyond = False
        if k < K:
            for r in range(nx):
                acc = _row_dot(phi, r, x, nx)
                acc = acc + (w[k] * floor_now[r] + w[k + 1] * floor_next[r])
                acc = acc + force_late[r] * upad[k + 1]
                if has_early:
                    acc = acc + force_early[r] * upad[k]
                xn[r] = acc
            for r in range(nx):
                x[r] = xn[r]
    return xs, upad, meas, K + 1, 0, int(guard_state[2])


def law_arguments(law, n_measurements: int) -> tuple:
    """A :class:`~workbench.simulation.interface.LinearLaw` as the compiled loops' ``law_*`` arguments.

    Parameters
    ----------
    law : LinearLaw or None
        ``None``: a passive run (no state, no measurement, command 0).
    n_measurements : int
        Its measurement vector's length.

    Returns
    -------
    tuple
        ``(law_a, law_b, law_c, law_d, law_x0, law_limit_n, law_antiwindup)`` of :func:`truth_loop`.
    """
    if law is None:
        return (np.zeros((0, 0)), np.zeros((0, 0)), np.zeros(0), np.zeros(0), np.zeros(0), math.inf, np.zeros(0))
    nc = law.n_states
    e = np.zeros(nc) if law.antiwindup is None else np.asarray(law.antiwindup, dtype=float).reshape(nc)
    return (np.ascontiguousarray(law.a, dtype=float).reshape(nc, nc),
            np.ascontiguousarray(law.b, dtype=float).reshape(nc, n_measurements),
            np.ascontiguousarray(law.c, dtype=float).reshape(nc),
            np.ascontiguousarray(law.d, dtype=float).reshape(n_measurements),
            np.asarray(law.initial_state, dtype=float).reshape(nc).copy(),
            float(law.force_limit_n), np.ascontiguousarray(e))


def guard_arguments(guard) -> tuple:
    """An end-stop guard (:class:`controllers.endstop.EndstopGuard`, or None) as the compiled loops'
    ``(guard_stroke, guard_par, guard_filter)`` arguments.

    ``guard_filter`` is ``[alpha, T, floor index]``, followed, for a law with stiffening rows
    (:attr:`controllers.endstop.EndstopGuard.stiffening_rows`), by ``c_s`` (one per law state) and ``d_s`` (one
    per measurement)."""
    if guard is None:
        return -1, np.zeros(0), np.array([0.0, 0.0, -1.0])
    head = [guard.params.alpha, guard.params.sample_time_s, float(guard.floor_index)]
    rows = getattr(guard, "stiffening_rows", None)  # the law's stiffening rows c_s, d_s after the three
    tail = [] if rows is None else [np.asarray(rows[0], dtype=float).ravel(), np.asarray(rows[1], dtype=float).ravel()]
    return (int(guard.stroke_index), np.array(guard.params.arguments(), dtype=float),
            np.concatenate([np.array(head, dtype=float), *tail]))
