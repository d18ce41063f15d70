"""The nonlinear simulator's per-sample stepper, compiled: the design model with nonlinear elements.

:class:`workbench.simulation.nonlinear.ElementIntegrator` (the simulator on the design model with
:class:`~workbench.simulation.elements.NonlinearElement` forces and a semi-active damper) runs its
integration here.  The scheme is the one of :mod:`workbench.physics.stepper` (docs/simulation.md, "One
stepper"): each controller period is split into the fractional-delay segments, each segment into
sub-steps of fourth-order Lawson (integrating-factor) Runge-Kutta on the augmented state
``z = [x, w, w_slope, u_act]``, the linear plant, the floor's triangle hold and the held force being the
exact flow ``expm(A_aug h)``, the nonlinear force sampled at the classical stages ``t, t + h/2, t + h``.
A sub-step across a kink of a force law (an end-stop's contact or the end of its damping ramp) is split at
the crossing, located by the Illinois method to 1e-10 of the sub-step, and continued from the bracket's far
end.  The sub-step matrices of a fraction ``theta`` of a sub-step, ``expm(A_aug theta h)``, are computed
here (:func:`expm`, Pade scaling and squaring; matches :func:`scipy.linalg.expm` to about 1e-15 of its
norm, measured in ``tests/test_element_stepper.py``).

The element forces are the laws of :mod:`workbench.physics.laws` compiled from their one source
(:func:`element_force_sum`, coded as :func:`workbench.physics.stepper.frame_force_sum` codes the truth's
effects): :data:`ELEMENT_FRICTION` (:class:`~workbench.simulation.elements.CoulombFriction`),
:data:`ELEMENT_END_STOP` (:class:`~workbench.simulation.elements.EndStop`) and :data:`ELEMENT_CUBIC`
(:class:`~workbench.simulation.elements.CubicStiffness`); a semi-active damper's force beyond its
``c_min`` part adds at each stage's time, its delivered coefficient following the command with the exact
first-order lag.

Two ways in, as for the truth:

* :func:`driven_start` and :func:`driven_sample`: the controller is stepped from Python (any controller);
  each call records its command, advances one period and returns the next measurement;
* :func:`element_loop`: the whole loop compiled, for a controller whose step is a
  :class:`~workbench.simulation.interface.LinearLaw`, a guarded one or one held over samples (the
  law step :func:`workbench.physics.stepper._law_step` of :func:`~workbench.physics.stepper.truth_loop`).

The truth's sub-step (:func:`workbench.physics.stepper._lawson_substep`) is the same arithmetic on another
layout: a fixed sub-step, its force inputs three rows of the state alone and two force channels (frame and
cushion); this one needs a sub-step of any length (the located switch) and reads any plant outputs, with
their floor feedthrough, through one force channel.  A user-defined element (a subclass of
``NonlinearElement`` that is not one of the three) is not coded here: the integrator keeps its Python
path for it (:mod:`workbench.simulation.nonlinear`).
"""

from __future__ import annotations

import math

import numpy as np

from workbench.physics import laws
from workbench.physics.stepper import (_damper_force, _end_stop, _friction, _lag_toward, _law_step, _row_dot,
                                       jit)

__all__ = [
    "ELEMENT_CUBIC",
    "ELEMENT_END_STOP",
    "ELEMENT_FRICTION",
    "driven_sample",
    "driven_start",
    "element_force_sum",
    "element_loop",
    "expm",
    "illinois_point",
    "illinois_update",
    "substep_matrices",
]

#: Element codes of ``el_kind``: friction (``el_par`` row ``(force_n, smoothing_mps)``, reads ``el_rows[i, 1]``),
#: end-stop (``(travel_m, stiffness, exponent, damping, damping_depth_m)``, reads ``el_rows[i, 0]`` and, damped,
#: ``el_rows[i, 1]``), cubic stiffness (``(k3,)``, reads ``el_rows[i, 0]``).
ELEMENT_FRICTION, ELEMENT_END_STOP, ELEMENT_CUBIC = 0, 1, 2

_cubic = jit(laws.cubic_stiffness_force_n)
_lag_decay = jit(laws.lag_decay)
_clip = jit(laws.clip)

# Higham (2005), "The scaling and squaring method for the matrix exponential revisited": the largest
# 1-norms for Pade degrees 3, 5, 7, 9 and 13, and the coefficients of each.
_THETA = np.array([1.495585217958292e-2, 2.539398330063230e-1, 9.504178996162932e-1, 2.097847961257068e0,
                   5.371920351148152e0])
_PADE = np.zeros((5, 14))
_PADE[0, :4] = (120.0, 60.0, 12.0, 1.0)
_PADE[1, :6] = (30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0)
_PADE[2, :8] = (17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0, 56.0, 1.0)
_PADE[3, :10] = (17643225600.0, 8821612800.0, 2075673600.0, 302702400.0, 30270240.0, 2162160.0, 110880.0,
                 3960.0, 90.0, 1.0)
_PADE[4] = (64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
            129060195264000.0, 10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0, 40840800.0,
            960960.0, 16380.0, 182.0, 1.0)


@jit
def _matmul(a, b):
    """``a @ b`` in plain loops (Numba compiles them in a fraction of the time of its BLAS-backed ``@``)."""
    n, m, p = a.shape[0], a.shape[1], b.shape[1]
    out = np.zeros((n, p))
    for i in range(n):
        for k in range(m):
            aik = a[i, k]
            for j in range(p):
                out[i, j] += aik * b[k, j]
    return out


@jit
def _add_scaled(out, weight, x):
    """``out += weight * x`` over square matrices."""
    n = out.shape[0]
    for r in range(n):
        for c in range(n):
            out[r, c] += weight * x[r, c]


@jit
def _scaled_identity(n, weight):
    out = np.zeros((n, n))
    for r in range(n):
        out[r, r] = weight
    return out


@jit
def _solve(a, b):
    """``a^-1 b`` by Gaussian elimination with partial pivoting (LAPACK's ``gesv`` algorithm), plain loops."""
    n, m = a.shape[0], b.shape[1]
    lu, x = a.copy(), b.copy()
    for c in range(n):
        p, big = c, abs(lu[c, c])
        for r in range(c + 1, n):
            if abs(lu[r, c]) > big:
                p, big = r, abs(lu[r, c])
        if p != c:
            for j in range(n):
                lu[c, j], lu[p, j] = lu[p, j], lu[c, j]
            for j in range(m):
                x[c, j], x[p, j] = x[p, j], x[c, j]
        for r in range(c + 1, n):
            f = lu[r, c] / lu[c, c]
            for j in range(c + 1, n):
                lu[r, j] -= f * lu[c, j]
            for j in range(m):
                x[r, j] -= f * x[c, j]
    for c in range(n - 1, -1, -1):
        for j in range(m):
            acc = x[c, j]
            for k in range(c + 1, n):
                acc -= lu[c, k] * x[k, j]
            x[c, j] = acc / lu[c, c]
    return x


@jit
def _pade13_part(a2, a4, a6, c6h, c4h, c2h, c6, c4, c2, c0):
    """``a6 (c6h a6 + c4h a4 + c2h a2) + c6 a6 + c4 a4 + c2 a2 + c0 I``: half of the degree-13 Pade approximant."""
    high = np.zeros(a2.shape)
    _add_scaled(high, c6h, a6)
    _add_scaled(high, c4h, a4)
    _add_scaled(high, c2h, a2)
    out = _matmul(a6, high)
    _add_scaled(out, c6, a6)
    _add_scaled(out, c4, a4)
    _add_scaled(out, c2, a2)
    _add_scaled(out, c0, _scaled_identity(a2.shape[0], 1.0))
    return out


@jit
def expm(a):
    """The matrix exponential ``expm(a)``: Pade approximant with scaling and squaring (Higham 2005).

    The degree is the lowest of 3, 5, 7, 9 whose bound the 1-norm meets, else 13 after scaling ``a`` by
    ``2^-s`` to that bound and squaring ``s`` times.

    Parameters
    ----------
    a : ndarray, shape (n, n)

    Returns
    -------
    ndarray, shape (n, n)
    """
    n = a.shape[0]
    norm = 0.0
    for j in range(n):
        col = 0.0
        for i in range(n):
            col += abs(a[i, j])
        norm = max(norm, col)
    squarings = 0
    if norm <= _THETA[3]:
        m = 0
        while norm > _THETA[m]:
            m += 1
        b = _PADE[m]  # degree 2 m + 3: b_0 .. b_(2 m + 3)
        s = a
        a2 = _matmul(a, a)
        u_inner, v = _scaled_identity(n, b[1]), _scaled_identity(n, b[0])
        power = a2
        for j in range(m + 1):
            if j > 0:
                power = _matmul(power, a2)
            _add_scaled(u_inner, b[2 * j + 3], power)
            _add_scaled(v, b[2 * j + 2], power)
    else:
        if norm > _THETA[4]:
            squarings = int(math.ceil(math.log2(norm / _THETA[4])))
        s = a * (1.0 / 2.0 ** squarings)
        b = _PADE[4]
        a2 = _matmul(s, s)
        a4 = _matmul(a2, a2)
        a6 = _matmul(a2, a4)
        # Higham's U = s (a6 (b13 a6 + b11 a4 + b9 a2) + b7 a6 + b5 a4 + b3 a2 + b1 I), V likewise on the even b.
        u_inner = _pade13_part(a2, a4, a6, b[13], b[11], b[9], b[7], b[5], b[3], b[1])
        v = _pade13_part(a2, a4, a6, b[12], b[10], b[8], b[6], b[4], b[2], b[0])
    u = _matmul(s, u_inner)
    r = _solve(v - u, v + u)
    for _ in range(squarings):
        r = _matmul(r, r)
    return r


@jit
def substep_matrices(a_aug, b_hat, ce, h):
    """The matrices of one Lawson-RK4 sub-step of length ``h`` (those of ``ElementIntegrator._substep_matrices``).

    Returns
    -------
    stack : ndarray, shape (nz + 3 ne, nz)
        ``[E; Ce; Ce H; Ce E]``, ``E = expm(A_aug h)``, ``H = expm(A_aug h / 2)``.
    vec : ndarray, shape (3, nz)
        ``E b, H b, b``.
    cev : ndarray, shape (2, ne)
        ``Ce H b, Ce b``.
    """
    nz, ne = a_aug.shape[0], ce.shape[0]
    e_half = expm(a_aug * (h / 2.0))
    e_full = _matmul(e_half, e_half)  # the half step squared: one exponential, not two
    ce_half, ce_full = _matmul(ce, e_half), _matmul(ce, e_full)
    stack = np.empty((nz + 3 * ne, nz))
    for c in range(nz):
        for r in range(nz):
            stack[r, c] = e_full[r, c]
        for r in range(ne):
            stack[nz + r, c] = ce[r, c]
            stack[nz + ne + r, c] = ce_half[r, c]
            stack[nz + 2 * ne + r, c] = ce_full[r, c]
    vec = np.empty((3, nz))
    for r in range(nz):
        vec[0, r] = _row_dot(e_full, r, b_hat, nz)
        vec[1, r] = _row_dot(e_half, r, b_hat, nz)
        vec[2, r] = b_hat[r]
    cev = np.empty((2, ne))
    for r in range(ne):
        acc_h, acc_b = 0.0, 0.0
        for c in range(nz):
            acc_h += ce[r, c] * vec[1, c]
            acc_b += ce[r, c] * b_hat[c]
        cev[0, r], cev[1, r] = acc_h, acc_b
    return stack, vec, cev


@jit
def element_force_sum(el_kind, el_law, el_rows, el_par, y):
    """Sum of the coded elements' forces at the element outputs ``y``, N (in the elements' order).

    Parameters
    ----------
    el_kind, el_law : ndarray of int64, shape (n,)
        :data:`ELEMENT_FRICTION`, :data:`ELEMENT_END_STOP` or :data:`ELEMENT_CUBIC`; a friction's law code
        (:data:`workbench.physics.laws.FRICTION_LAWS`).
    el_rows : ndarray of int64, shape (n, 2)
        The rows of ``y`` each reads (stroke, velocity).
    el_par : ndarray, shape (n, 5)
        The parameters (:data:`ELEMENT_FRICTION`).
    y : ndarray, shape (ne,)

    Returns
    -------
    float
    """
    total = 0.0
    for i in range(el_kind.size):
        kind = el_kind[i]
        if kind == 0:
            total += _friction(y[el_rows[i, 1]], el_par[i, 0], el_par[i, 1], el_law[i])
        elif kind == 1:
            v = y[el_rows[i, 1]] if el_par[i, 3] > 0.0 else 0.0
            total += _end_stop(y[el_rows[i, 0]], el_par[i, 0], el_par[i, 1], el_par[i, 2], v, el_par[i, 3],
                               el_par[i, 4])
        else:
            total += _cubic(y[el_rows[i, 0]], el_par[i, 0])
    return total


@jit
def _force(model, y, tau, dstate, with_damper):
    """The elements' force at the outputs ``y`` and the damper's extra force ``tau`` into the period, N.

    ``dstate`` is ``[c_k, c0, cmd]``: the delivered coefficient at the sample, and over the period the
    coefficient it started from and the clipped command it lags toward.
    """
    el_kind, el_law, el_rows, el_par, dpar, iv = model[8], model[9], model[10], model[11], model[12], model[13]
    total = element_force_sum(el_kind, el_law, el_rows, el_par, y)
    if with_damper and iv >= 0:
        c = _lag_toward(dstate[2], dstate[1], _lag_decay(tau, dpar[3]))
        v = y[iv]
        total += _damper_force(c, v, dpar[0], dpar[1], dpar[2]) + dpar[0] * v
    return total


@jit
def _substep(model, z, zn, stack, vec, cev, h, tau, dstate):
    """One Lawson-RK4 sub-step of ``z`` into ``zn`` (``ElementIntegrator._lawson_step``'s stage arithmetic)."""
    nz = z.size
    ne = cev.shape[1]
    half = 0.5 * h
    s = np.empty(nz + 3 * ne)
    for r in range(nz + 3 * ne):
        s[r] = _row_dot(stack, r, z, nz)
    y = np.empty(ne)
    for i in range(ne):
        y[i] = s[nz + i]
    g1 = _force(model, y, tau, dstate, True)
    for i in range(ne):
        y[i] = s[nz + ne + i] + half * g1 * cev[0, i]
    g2 = _force(model, y, tau + half, dstate, True)
    for i in range(ne):
        y[i] = s[nz + ne + i] + half * g2 * cev[1, i]
    g3 = _force(model, y, tau + half, dstate, True)
    for i in range(ne):
        y[i] = s[nz + 2 * ne + i] + h * g3 * cev[0, i]
    g4 = _force(model, y, tau + h, dstate, True)
    for r in range(nz):
        zn[r] = s[r] + (h / 6.0) * (g1 * vec[0, r] + 2.0 * (g2 + g3) * vec[1, r] + g4 * vec[2, r])


@jit
def _switch_values(model, z, out):
    """The switching values of the coded elements at ``z`` into ``out`` (``EndStop.switching_values``)."""
    ce, el_kind, el_rows, el_par = model[0], model[8], model[10], model[11]
    j = 0
    for i in range(el_kind.size):
        if el_kind[i] == 1:
            s = _row_dot(ce, el_rows[i, 0], z, z.size)
            lim = el_par[i, 0]
            out[j] = s - lim
            out[j + 1] = s + lim
            j += 2
            if el_par[i, 3] > 0.0:
                deep = lim + el_par[i, 4]
                out[j] = s - deep
                out[j + 1] = s + deep
                j += 2


def illinois_point(lo, f_lo, hi, f_hi):
    """The next point of the Illinois (modified regula falsi) iteration in the bracket ``[lo, hi]``.

    The secant's zero of ``(lo, f_lo), (hi, f_hi)``, or the midpoint where that is not inside the bracket.
    Plain Python on floats: the Python path of :class:`~workbench.simulation.nonlinear.ElementIntegrator`
    calls it as it is, this module compiled.

    Parameters
    ----------
    lo, f_lo, hi, f_hi : float
        The bracket's ends (fractions of the sub-step) and the switching value there.

    Returns
    -------
    float
    """
    theta = (lo * f_hi - hi * f_lo) / (f_hi - f_lo)
    if not lo < theta < hi:
        theta = 0.5 * (lo + hi)
    return theta


def illinois_update(lo, f_lo, hi, f_hi, side, theta, f):
    """The bracket after the switching value ``f`` at ``theta``: the end on ``f``'s side moves there.

    Illinois: when the same end moves twice in a row, the stale end's value is halved, which keeps the
    convergence superlinear.

    Parameters
    ----------
    lo, f_lo, hi, f_hi : float
        The bracket (:func:`illinois_point`).
    side : int
        The end that moved last: -1 (``lo``), 1 (``hi``), 0 (none yet).
    theta, f : float
        The point and its switching value.

    Returns
    -------
    lo, f_lo, hi, f_hi : float
    side : int
    moved_hi : bool
        ``hi`` moved to ``theta`` (the point is on the far side of the crossing).
    """
    if f * f_lo > 0:
        if side == -1:
            f_hi *= 0.5
        return theta, f, hi, f_hi, -1, False
    if side == 1:
        f_lo *= 0.5
    return lo, f_lo, theta, f, 1, True


_illinois_point = jit(illinois_point)
_illinois_update = jit(illinois_update)


@jit
def _split_at_switch(model, z0, s0, s1, seg, h, tau, dstate, zn):
    """Redo a sub-step that crosses a kink: ``ElementIntegrator._split_at_switch``, the same Illinois iteration."""
    ce, seg_stack, seg_vec, seg_cev, a_aug, b_hat = model[0], model[1], model[2], model[3], model[6], model[7]
    nz = z0.size
    i = 0
    best = math.inf
    for j in range(s0.size):  # the earliest crossing by linear estimate (the first of equals)
        if s0[j] * s1[j] < 0:
            est = s0[j] / (s0[j] - s1[j])
            if est < best:
                best, i = est, j
    lo, f_lo, hi, f_hi = 0.0, s0[i], 1.0, s1[i]
    z_theta = np.empty(nz)
    z_hi = np.empty(nz)
    have_hi = False
    side = 0
    vals = np.empty(s0.size)
    for _ in range(100):
        if hi - lo <= 1e-10:
            break
        theta = _illinois_point(lo, f_lo, hi, f_hi)
        stack, vec, cev = substep_matrices(a_aug, b_hat, ce, theta * h)
        _substep(model, z0, z_theta, stack, vec, cev, theta * h, tau, dstate)
        _switch_values(model, z_theta, vals)
        lo, f_lo, hi, f_hi, side, moved_hi = _illinois_update(lo, f_lo, hi, f_hi, side, theta, vals[i])
        if moved_hi:
            for r in range(nz):
                z_hi[r] = z_theta[r]
            have_hi = True
    if not have_hi:
        _substep(model, z0, zn, seg_stack[seg], seg_vec[seg], seg_cev[seg], h, tau, dstate)
        return
    stack, vec, cev = substep_matrices(a_aug, b_hat, ce, (1.0 - hi) * h)
    _substep(model, z_hi, zn, stack, vec, cev, (1.0 - hi) * h, tau + hi * h, dstate)


@jit
def _sample(k, model, meas_map, w, z, rec, dstate, meas):
    """Instant ``k``: record the state, the elements' force and the damper, and the controller's measurement."""
    ce, dpar, iv = model[0], model[12], model[13]
    cm, dmw, dmu, is_state, use_dmu = meas_map
    xs, gs, upad, d_cmd, d_coef, d_extra = rec
    nx = xs.shape[1]
    ne = ce.shape[0]
    y = np.empty(ne)
    for i in range(ne):
        y[i] = _row_dot(ce, i, z, nx) + ce[i, nx] * w[k]
    for i in range(nx):
        xs[k, i] = z[i]
    extra = 0.0
    if iv >= 0:
        c_k = dstate[0]
        v = y[iv]
        extra = _damper_force(c_k, v, dpar[0], dpar[1], dpar[2]) + dpar[0] * v
        d_coef[k], d_extra[k] = c_k, extra
    g_k = element_force_sum(model[8], model[9], model[10], model[11], y)  # 0 without elements
    gs[k] = g_k
    if is_state:
        for i in range(nx):
            meas[i] = z[i]
    else:
        for r in range(meas.size):
            acc = _row_dot(cm, r, z, nx) + w[k] * dmw[r]
            if use_dmu:
                acc = acc + dmu[r] * (upad[k] + g_k + extra)
            meas[r] = acc


@jit
def _command(k, u, model, rec, dstate, n_delay):
    """Record instant ``k``'s command: the actuator force, or a damper's coefficient (clipped, lagged toward)."""
    dpar, iv = model[12], model[13]
    xs, gs, upad, d_cmd, d_coef, d_extra = rec
    if iv >= 0:
        d_cmd[k] = u
        dstate[1] = dstate[0]
        dstate[2] = _clip(u, dpar[0], dpar[1])
    else:
        upad[k + n_delay + 1] = u


@jit
def _period(k, model, w, z, rec, dstate, n_delay, has_early, period_s, n_switch):
    """Advance ``z`` from instant ``k`` to ``k + 1`` (``ElementIntegrator.run``'s inner loops: the segments,
    their sub-steps, the located switches) and the damper's delivered coefficient with it."""
    seg_stack, seg_vec, seg_cev, seg_h, seg_count = model[1], model[2], model[3], model[4], model[5]
    dpar, iv = model[12], model[13]
    upad = rec[2]
    nx = rec[0].shape[1]
    nz = z.size
    forces = np.empty(2)  # the actuator force of each segment: old, new with a fractional delay
    if has_early:
        forces[0], forces[1] = upad[k], upad[k + 1]
    else:
        forces[0] = upad[k + 1]
    z[nx] = w[k]
    z[nx + 1] = (w[k + 1] - w[k]) / period_s
    zn = np.empty(nz)
    sw = np.empty(n_switch)
    sw_new = np.empty(n_switch)
    if n_switch > 0:
        _switch_values(model, z, sw)
    tau = 0.0
    for seg in range(seg_h.size):
        z[nx + 2] = forces[seg]
        h = seg_h[seg]
        for _ in range(seg_count[seg]):
            _substep(model, z, zn, seg_stack[seg], seg_vec[seg], seg_cev[seg], h, tau, dstate)
            if n_switch > 0:
                _switch_values(model, zn, sw_new)
                crossed = False
                for j in range(n_switch):
                    if sw[j] * sw_new[j] < 0:
                        crossed = True
                if crossed:
                    _split_at_switch(model, z, sw, sw_new, seg, h, tau, dstate, zn)
                    _switch_values(model, zn, sw_new)
                for j in range(n_switch):
                    sw[j] = sw_new[j]
            for r in range(nz):
                z[r] = zn[r]
            tau += h
    if iv >= 0:  # the exact first-order response over the period (a convex combination: stays in range)
        dstate[0] = _lag_toward(dstate[2], dstate[0], _lag_decay(period_s, dpar[3]))


@jit
def _records(K, nx, n_delay):
    return (np.empty((K + 1, nx)), np.empty(K + 1), np.zeros(K + n_delay + 2), np.empty(K + 1), np.empty(K + 1),
            np.empty(K + 1))


@jit
def driven_start(model, meas_map, w, x0, n_delay, coefficient, n_meas):
    """A run driven from Python: the records, the state and instant 0's measurement.

    Parameters
    ----------
    model : tuple
        ``(ce, seg_stack, seg_vec, seg_cev, seg_h, seg_count, a_aug, b_hat, el_kind, el_law, el_rows, el_par,
        dpar, iv)`` (``ElementIntegrator``'s coded model; ``dpar = (c_min, c_max, yield_force_n,
        time_constant_s)``, ``iv`` the damper's velocity row, -1 without a damper).
    meas_map : tuple
        ``(c, d_floor, d_force, is_state, use_d_force)`` of the controller's measurement.
    w : ndarray, shape (K + 1,)
        The floor on the controller grid.
    x0 : ndarray, shape (nx,)
    n_delay : int
        Whole periods of actuator delay.
    coefficient : float
        The damper's delivered coefficient at rest (its ``c_min``; unused without one).
    n_meas : int
        The measurement's length.

    Returns
    -------
    rec : tuple
        ``(xs, gs, upad, d_cmd, d_coef, d_extra)`` (``ElementIntegrator.run``'s records).
    z, dstate, meas : ndarray
        The augmented state, ``[c_k, c0, cmd]`` and the measurement at instant 0.
    """
    K = w.size - 1
    nx = x0.size
    nz = model[6].shape[0]
    rec = _records(K, nx, n_delay)
    z = np.zeros(nz)
    for i in range(nx):
        z[i] = x0[i]
    dstate = np.array([coefficient, coefficient, coefficient])
    meas = np.zeros(n_meas)
    _sample(0, model, meas_map, w, z, rec, dstate, meas)
    return rec, z, dstate, meas


@jit
def driven_sample(k, u, model, meas_map, w, z, rec, dstate, meas, n_delay, has_early, period_s, n_switch):
    """Instant ``k`` from the controller's command ``u`` on: record it, advance the period, measure ``k + 1``.

    At the last instant only the command is recorded.  The rows ``k + 1`` written here are beyond what a
    run stopped at ``k`` keeps.
    """
    _command(k, u, model, rec, dstate, n_delay)
    if k + 1 < w.size:
        _period(k, model, w, z, rec, dstate, n_delay, has_early, period_s, n_switch)
        _sample(k + 1, model, meas_map, w, z, rec, dstate, meas)


@jit
def element_loop(model, meas_map, w, x0, n_delay, has_early, period_s, n_switch, coefficient,
                 law_a, law_b, law_c, law_d, law_x0, law_limit_n, law_antiwindup, guard_stroke, guard_par,
                 guard_filter, every, state_bound, watch_block):
    """The whole loop of ``ElementIntegrator.run`` for a (guarded, held) linear law, compiled.

    The law and its guard step as in :func:`workbench.physics.stepper.simulator_loop` (every ``every``
    instants, the command held in between); with a damper the law's output is the commanded coefficient.
    The state backstop looks at the states once per ``watch_block`` instants, as the Python loop does.

    Returns
    -------
    rec : tuple
        As :func:`driven_start`'s.
    meas : ndarray
        The last measurement.
    samples : int
        ``K + 1`` at the end; the instant of a non-finite command; or the instants run before the backstop.
    status : int
        0, 1 (a non-finite command: ``upad`` or ``d_cmd`` holds it at ``samples``) or 2 (the backstop).
    guard_active : int
        Controller steps on which the guard changed the law's force.
    """
    nm = meas_map[1].size
    rec, z, dstate, meas = driven_start(model, meas_map, w, x0, n_delay, coefficient, nm)
    xs = rec[0]
    K = w.size - 1
    nx = x0.size
    law = (law_a, law_b, law_c, law_d, law_limit_n, law_antiwindup, guard_stroke, guard_par, guard_filter)
    xc, xcn, guard_state = law_x0.copy(), np.zeros(law_x0.size), np.zeros(5)
    held = 0.0
    beyond = False
    for k in range(K + 1):
        if k % every == 0:
            held = _law_step(law, meas, xc, xcn, guard_state, k == 0)
        _command(k, held, model, rec, dstate, n_delay)
        if not math.isfinite(held):
            return rec, meas, k, 1, int(guard_state[2])
        for i in range(nx):
            if not abs(xs[k, i]) <= state_bound:  # nan too
                beyond = True
        if k % watch_block == watch_block - 1:
            if beyond:
                return rec, meas, k + 1, 2, int(guard_state[2])
            beyond = False
        if k < K:
            _period(k, model, w, z, rec, dstate, n_delay, has_early, period_s, n_switch)
            _sample(k + 1, model, meas_map, w, z, rec, dstate, meas)
    return rec, meas, K + 1, 0, int(guard_state[2])
