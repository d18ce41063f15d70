"""Exact discretisation of the held plant and the loop-free linear recursion.

Over one controller period ``T`` the plant ``x' = A x + B_w w + B_u u`` sees

* the floor acceleration ``w`` as a *first-order (triangle) hold*: linear from
  ``w[k]`` to ``w[k+1]``.  A zero-order hold on the floor would delay it by
  ``T/2`` (1.8 deg at 10 Hz and 1 kHz); the triangle hold has no phase error and
  an amplitude error of about ``(omega T)^2 / 12`` for a sampled sine;
* the actuator force ``u`` as a *zero-order hold*, optionally delayed by
  ``d = (n + phi) T`` (``0 <= phi < 1``): the force acting in the period is the
  command ``u[k-n-1]`` for the first ``phi T`` and ``u[k-n]`` for the rest
  (modified z-transform).

Both are integrated exactly with one matrix exponential of an augmented block
matrix, so

    x[k+1] = Phi x[k] + G0 w[k] + G1 w[k+1] + Ge u[k-n-1] + Gl u[k-n].

:func:`propagate` runs any recursion ``z[k+1] = M z[k] + E v[k]`` without a
Python loop per sample: samples are processed in blocks of ``L`` with
precomputed matrix powers (one matrix product per block for the forced part),
so the Python loop is per block.  Unlike a modal (eigenvector) decomposition it
needs no diagonalisable matrix, which matters because delay buffers are shift
registers (nilpotent Jordan blocks).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from workbench.errors import InputError

__all__ = [
    "HeldPlant",
    "discretise_held",
    "split_delay",
    "hold_integral",
    "propagate",
    "default_block_length",
    "MAX_BLOCK_LENGTH",
]

# A delay within this fraction of a period of a whole number of periods is
# treated as that whole number: float noise (e.g. 0.003 / 0.001 = 2.9999999999999996)
# must not create a sliver of a sub-period.
_DELAY_SNAP = 1e-9

#: Largest block length :func:`propagate` uses (its Toeplitz matrix has
#: ``L^2 ny nv`` entries).
MAX_BLOCK_LENGTH = 1024


def split_delay(delay_s: float, period_s: float) -> tuple[int, float]:
    """Write a delay as ``(n + phi) * period`` with integer ``n`` and ``0 <= phi < 1``.

    Parameters
    ----------
    delay_s : float
        Actuator delay, s (``>= 0``).
    period_s : float
        Controller period, s.

    Returns
    -------
    n : int
        Whole periods.
    phi : float
        Fraction of a period, snapped to 0 when within 1e-9 of a whole number.

    Raises
    ------
    InputError
        If the delay is negative or not finite.
    """
    if not (math.isfinite(delay_s) and delay_s >= 0):
        raise InputError(f"actuator delay must be finite and >= 0 s, got {delay_s}")
    ratio = delay_s / period_s
    nearest = round(ratio)
    if abs(ratio - nearest) <= _DELAY_SNAP * max(1.0, ratio):
        return int(nearest), 0.0
    n = int(math.floor(ratio))
    return n, ratio - n


def hold_integral(a: np.ndarray, b: np.ndarray, tau_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Return ``expm(A tau)`` and ``int_0^tau expm(A s) ds B`` (ZOH over ``tau``).

    Parameters
    ----------
    a : ndarray, shape (n, n)
    b : ndarray, shape (n, m)
    tau_s : float
        Hold length, s (``>= 0``).

    Returns
    -------
    phi : ndarray, shape (n, n)
    gamma : ndarray, shape (n, m)
    """
    n, m = b.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n] = a * tau_s
    block[:n, n:] = b * tau_s
    ex = scipy.linalg.expm(block)
    return ex[:n, :n], ex[:n, n:]


@dataclass(frozen=True)
class HeldPlant:
    """Exact one-period map of the plant with triangle-hold floor and held force.

    ``x[k+1] = phi x[k] + floor_now w[k] + floor_next w[k+1]
    + force_early u[k-n-1] + force_late u[k-n]`` with ``n = delay_periods``.
    """

    phi: np.ndarray
    """State transition over one period, shape (nx, nx)."""
    floor_now: np.ndarray
    """Coefficient of the floor sample at the start of the period, shape (nx,)."""
    floor_next: np.ndarray
    """Coefficient of the floor sample at the end of the period, shape (nx,)."""
    force_early: np.ndarray
    """Coefficient of the force acting for the first ``phi T`` (``u[k-n-1]``), shape (nx,); zero when phi = 0."""
    force_late: np.ndarray
    """Coefficient of the force acting for the rest of the period (``u[k-n]``), shape (nx,)."""
    period_s: float
    """Controller period T, s."""
    delay_periods: int
    """Whole periods ``n`` of actuator delay."""
    delay_fraction: float
    """Fractional period ``phi`` of actuator delay, in [0, 1)."""


def discretise_held(
    a: np.ndarray,
    b_floor: np.ndarray,
    b_force: np.ndarray,
    period_s: float,
    delay_s: float = 0.0,
) -> HeldPlant:
    """Discretise exactly: triangle hold on the floor, delayed ZOH on the force.

    Parameters
    ----------
    a : ndarray, shape (nx, nx)
        Continuous state matrix.
    b_floor, b_force : ndarray, shape (nx,)
        Input columns of the floor acceleration and the actuator force.
    period_s : float
        Controller period T, s.
    delay_s : float
        Exact actuator delay, s.

    Returns
    -------
    HeldPlant
    """
    a = np.asarray(a, dtype=float)
    nx = a.shape[0]
    bw = np.asarray(b_floor, dtype=float).reshape(nx)
    bu = np.asarray(b_force, dtype=float).reshape(nx)
    T = float(period_s)
    # States [x, w, w_slope_scaled, u]: w' = dw / T with dw = w[k+1] - w[k]
    # constant, u' = 0.  expm of the block matrix times T gives in its first
    # rows [Phi, Gamma0_w, Gamma1_w, Gamma0_u]:
    #   x(T) = Phi x + Gamma0_w w[k] + Gamma1_w (w[k+1] - w[k]) + Gamma0_u u.
    block = np.zeros((nx + 3, nx + 3))
    block[:nx, :nx] = a
    block[:nx, nx] = bw
    block[nx, nx + 1] = 1.0 / T
    block[:nx, nx + 2] = bu
    ex = scipy.linalg.expm(block * T)
    phi = ex[:nx, :nx]
    g0w, g1w, g0u = ex[:nx, nx], ex[:nx, nx + 1], ex[:nx, nx + 2]
    n, frac = split_delay(float(delay_s), T)
    if frac == 0.0:
        early = np.zeros(nx)
        late = g0u
    else:
        # Force u[k-n-1] for [0, frac T), u[k-n] for [frac T, T).
        _, g_early = hold_integral(a, bu[:, None], frac * T)
        phi_late, g_late = hold_integral(a, bu[:, None], (1.0 - frac) * T)
        early = phi_late @ g_early[:, 0]
        late = g_late[:, 0]
    return HeldPlant(
        phi=phi,
        floor_now=g0w - g1w,
        floor_next=g1w,
        force_early=early,
        force_late=late,
        period_s=T,
        delay_periods=n,
        delay_fraction=frac,
    )


def default_block_length(n_steps: int, n_states: int) -> int:
    """Block length for :func:`propagate`.

    The forced part costs about ``n_steps * L * n_inputs * n_outputs`` flops
    and the Python loop ``n_steps / L`` iterations; ``L = 32`` was fastest for
    4- to 80-state closed loops at 60 000 samples (``benchmarks/``).

    Parameters
    ----------
    n_steps : int
    n_states : int

    Returns
    -------
    int
    """
    return max(1, min(32, n_steps))


def propagate(
    m: np.ndarray,
    e: np.ndarray,
    v: np.ndarray,
    z0: np.ndarray,
    block_length: int | None = None,
    c: np.ndarray | None = None,
) -> np.ndarray:
    """Run ``z[k+1] = m z[k] + e v[k]`` for all ``k`` with a loop per block.

    Parameters
    ----------
    m : ndarray, shape (nz, nz)
        Transition matrix.
    e : ndarray, shape (nz, nv)
        Input matrix.
    v : ndarray, shape (K, nv)
        Input sequence ``v[0] .. v[K-1]``.
    z0 : ndarray, shape (nz,)
        Initial state.
    block_length : int, optional
        Samples per block; :func:`default_block_length` when omitted.
    c : ndarray, shape (ny, nz), optional
        Return ``c z[k]`` instead of ``z[k]`` (cheaper when ``ny < nz``).

    Returns
    -------
    ndarray, shape (K + 1, nz) or (K + 1, ny)
        ``z[0] = z0`` through ``z[K]`` (or ``c`` times them).

    Notes
    -----
    Within a block starting at ``z[bL]``,
    ``z[bL+j] = m^j z[bL] + sum_{i<j} m^(j-1-i) e v[bL+i]``.  The sum, for all
    blocks at once, is one product of the ``(n_blocks, L nv)`` input matrix
    with a block-Toeplitz matrix of (output) impulse responses, and the free
    part one product with the stacked ``c m^j``; only the block start states
    ``z[(b+1)L]`` are chained in Python.  Exact up to rounding, and unlike a
    modal decomposition it needs no diagonalisable ``m`` (delay buffers are
    nilpotent shift registers).
    """
    m = np.asarray(m, dtype=float)
    e = np.asarray(e, dtype=float)
    v = np.asarray(v, dtype=float)
    z0 = np.asarray(z0, dtype=float)
    nz = m.shape[0]
    K, nv = v.shape
    c = np.eye(nz) if c is None else np.asarray(c, dtype=float)
    ny = c.shape[0]
    n_out = K + 1
    L = block_length or default_block_length(n_out, nz)
    # The Toeplitz matrix grows as L^2: cap it (see MAX_BLOCK_LENGTH).
    L = max(1, min(int(L), n_out, MAX_BLOCK_LENGTH))
    nb = -(-n_out // L)
    # v[K] and beyond only feed states past the end: pad with zeros.
    vb = np.zeros((nb * L, nv))
    vb[:K] = v
    vb = vb.reshape(nb, L * nv)

    powers = np.empty((L + 1, nz, nz))
    powers[0] = np.eye(nz)
    for j in range(1, L + 1):
        powers[j] = m @ powers[j - 1]
    impulse = powers[:L] @ e                     # (L, nz, nv): m^j e
    out_impulse = c @ impulse                    # (L, ny, nv): c m^j e
    # Output Toeplitz: toe[j, :, i, :] = c m^(j-1-i) e for i < j, else 0.
    lag = np.arange(L)[:, None] - np.arange(L)[None, :] - 1
    padded = np.concatenate([out_impulse, np.zeros((1, ny, nv))])
    toe = padded[np.where(lag >= 0, lag, L)]     # (L, L, ny, nv)
    toe = toe.transpose(0, 2, 1, 3).reshape(L * ny, L * nv)
    forced = (vb @ toe.T).reshape(nb, L, ny)
    # End-of-block forced state: sum_i m^(L-1-i) e v[bL+i].
    tail = impulse[::-1].transpose(0, 2, 1).reshape(L * nv, nz)
    ends = vb @ tail                             # (nb, nz)

    starts = np.empty((nb, nz))
    z = z0
    m_l = powers[L]
    for b in range(nb):
        starts[b] = z
        z = m_l @ z + ends[b]
    free_map = (c @ powers[:L]).reshape(L * ny, nz)
    free = (free_map @ starts.T).reshape(L, ny, nb).transpose(2, 0, 1)
    return (free + forced).reshape(nb * L, ny)[:n_out]
