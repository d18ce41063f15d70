"""The 5-DOF vertical seated-human model of Gan, Hillis & Darling (Eq. 1).

Segments: 1 lower torso, 2 viscera, 3 arms, 4 upper torso, 5 head and neck; the
seat (displacement z0) drives the lower torso through ``k1, c1``.  The frequency
responses (Eqs. 4, 7-9) are computed here in closed form, vectorised over
frequencies and over any batch of parameter sets: in coordinates relative to
the seat, the arms (3) and head (5) hang only on the upper torso (4), so they
condense onto it exactly, leaving a 3x3 symmetric system solved by Cramer's
rule, elementwise.  ``solve_matrix_form``
solves Eq. 4 as printed with ``numpy.linalg.solve``; the tests use it, and the
python-control state space, as two independent checks.
"""

from __future__ import annotations

import control
import numpy as np

from workbench.human.biodynamics import BiodynamicResponse
from workbench.human.mechanical import base_driven_state_space
from workbench.human.parameters import P_V, VerticalParameters
from workbench.validation import check_frequency_vector

__all__ = [
    "vertical_matrices",
    "vertical_response",
    "vertical_state_space",
    "solve_matrix_form",
]

_INDEX = {s: i for i, s in enumerate(P_V)}


def as_parameter_array(params) -> np.ndarray:
    """Parameters as an array in :attr:`VerticalParameters.ORDER` (see :meth:`VerticalParameters.batch_array`)."""
    return VerticalParameters.batch_array(params)


def _get(p: np.ndarray, name: str) -> np.ndarray:
    return p[..., _INDEX[name]]


def vertical_matrices(params) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mass, damping and stiffness matrices of Eq. 1, as printed.

    Parameters
    ----------
    params : VerticalParameters or array (..., 17)
        One or many parameter sets.

    Returns
    -------
    M, C, K : ndarray, shape (..., 5, 5)
    """
    p = as_parameter_array(params)
    batch = p.shape[:-1]
    M = np.zeros(batch + (5, 5))
    for i, m in enumerate(("m1", "m2", "m3", "m4", "m5")):
        M[..., i, i] = _get(p, m)

    def network(prefix: str) -> np.ndarray:
        x1, x2, x3, x4, x41, x5 = (_get(p, f"{prefix}{j}") for j in ("1", "2", "3", "4", "41", "5"))
        X = np.zeros(batch + (5, 5))
        X[..., 0, 0] = x1 + x2 + x41
        X[..., 0, 1] = X[..., 1, 0] = -x2
        X[..., 0, 3] = X[..., 3, 0] = -x41
        X[..., 1, 1] = x2 + x4
        X[..., 1, 3] = X[..., 3, 1] = -x4
        X[..., 2, 2] = x3
        X[..., 2, 3] = X[..., 3, 2] = -x3
        X[..., 3, 3] = x3 + x4 + x41 + x5
        X[..., 3, 4] = X[..., 4, 3] = -x5
        X[..., 4, 4] = x5
        return X

    return M, network("c"), network("k")


def _omega(frequency_hz) -> np.ndarray:
    return 2.0 * np.pi * check_frequency_vector(frequency_hz, "vertical model")


def _response_from_z1(p, w, z1, z5) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """STHT, DPMI, APM from absolute Z1/Z0 and Z5/Z0 (Eqs. 7-9, as printed)."""
    s1 = _get(p, "k1")[..., None] + 1j * w * _get(p, "c1")[..., None]
    force = s1 * (1.0 - z1)  # force into the body per unit seat displacement
    return z5, force / (1j * w), force / (-(w**2))


def vertical_response(params, frequency_hz) -> BiodynamicResponse:
    """STHT, DPMI and APM of the vertical model (Eqs. 7-9), complex.

    Solved in coordinates relative to the seat, y = z - z0, where Eq. 4 reads
    ``(K + jwC - w^2 M) Y = w^2 M 1 Z0``.  Then STHT = 1 + Y5 and the apparent
    mass is the momentum balance ``APM = sum(m) + sum(m_i Y_i)``; unlike the
    printed form ``(k1 + jw c1)(Z0 - Z1)``, this has no cancellation as
    f -> 0, where Y -> 0 and APM -> the total mass to full precision.

    Parameters
    ----------
    params : VerticalParameters, sequence of them, or array (..., 17) in p_v order
        A batch of any shape is evaluated at once (no Python loop).
    frequency_hz : (n,) array_like
        Positive frequencies, Hz.

    Returns
    -------
    BiodynamicResponse
        Arrays of shape ``batch + (n,)``.
    """
    p = as_parameter_array(params)
    w = _omega(frequency_hz)
    g = {s: _get(p, s)[..., None] for s in P_V}
    jw, w2 = 1j * w, w**2
    s = {j: g[f"k{j}"] + jw * g[f"c{j}"] for j in ("1", "2", "3", "4", "41", "5")}
    # Leaves 3 and 5 hang on node 4: Yj = Tj Y4 + w^2 mj / (sj - w^2 mj).
    den3 = s["3"] - w2 * g["m3"]
    den5 = s["5"] - w2 * g["m5"]
    t3, t5 = s["3"] / den3, s["5"] / den5
    a11 = -w2 * g["m1"] + s["1"] + s["2"] + s["41"]
    a12 = -s["2"]
    a14 = -s["41"]
    a22 = -w2 * g["m2"] + s["2"] + s["4"]
    a24 = -s["4"]
    a44 = -w2 * (g["m4"] + g["m3"] * t3 + g["m5"] * t5) + s["41"] + s["4"]
    b1, b2, b4 = w2 * g["m1"], w2 * g["m2"], w2 * (g["m4"] + g["m3"] * t3 + g["m5"] * t5)
    # Cramer's rule on the symmetric 3x3 system for (Y1, Y2, Y4).
    c11 = a22 * a44 - a24 * a24
    c12 = a14 * a24 - a12 * a44
    c14 = a12 * a24 - a14 * a22
    c22 = a11 * a44 - a14 * a14
    c24 = a12 * a14 - a11 * a24
    c44 = a11 * a22 - a12 * a12
    det = a11 * c11 + a12 * c12 + a14 * c14
    y1 = (b1 * c11 + b2 * c12 + b4 * c14) / det
    y2 = (b1 * c12 + b2 * c22 + b4 * c24) / det
    y4 = (b1 * c14 + b2 * c24 + b4 * c44) / det
    y3 = t3 * y4 + w2 * g["m3"] / den3
    y5 = t5 * y4 + w2 * g["m5"] / den5
    total = g["m1"] + g["m2"] + g["m3"] + g["m4"] + g["m5"]
    apm = total + g["m1"] * y1 + g["m2"] * y2 + g["m3"] * y3 + g["m4"] * y4 + g["m5"] * y5
    # STHT from the absolute coordinates (same matrix, right-hand side s1 e1):
    # 1 + Y5 would cancel at high frequency, where the head barely moves.
    stht = t5 * s["1"] * c14 / det
    return BiodynamicResponse(np.asarray(frequency_hz, dtype=float), stht, jw * apm, apm)


def solve_matrix_form(params, frequency_hz) -> BiodynamicResponse:
    """Eq. 4 as printed: ``Z = (K + jwC - w^2 M)^-1 F`` with ``numpy.linalg.solve``.

    Slower than :func:`vertical_response`; kept as an independent reference.
    """
    p = as_parameter_array(params)
    w = _omega(frequency_hz)
    M, C, K = vertical_matrices(p)
    A = K[..., None, :, :] + 1j * w[:, None, None] * C[..., None, :, :] - (w**2)[:, None, None] * M[..., None, :, :]
    s1 = _get(p, "k1")[..., None] + 1j * w * _get(p, "c1")[..., None]
    rhs = np.zeros(A.shape[:-1] + (1,), dtype=complex)
    rhs[..., 0, 0] = s1
    Z = np.linalg.solve(A, rhs)[..., 0]
    stht, dpmi, apm = _response_from_z1(p, w, Z[..., 0], Z[..., 4])
    return BiodynamicResponse(np.asarray(frequency_hz, dtype=float), stht, dpmi, apm)


def vertical_state_space(params: VerticalParameters, *, input_form: str = "motion",
                         name: str = "human_vertical") -> control.StateSpace:
    """The vertical model as a python-control ``StateSpace`` with named signals.

    Parameters
    ----------
    params : VerticalParameters
    input_form : {'motion', 'relative', 'acceleration'}
        ``'motion'``: inputs ``seat_disp`` (z0, m) and ``seat_vel`` (m/s), for
        coupling to a seat frame.  ``'acceleration'``: input ``seat_acc`` (m/s^2);
        then ``head_acc/seat_acc`` is STHT and ``body_force/seat_acc`` is APM.
    name : str
        System name.

    Returns
    -------
    control.StateSpace
        Outputs ``head_acc`` (m/s^2), ``body_force`` (N, seat on lower torso) and the
        segment displacements ``z1..z5`` (m); states ``z1..z5`` and ``z1_vel..z5_vel``.
    """
    M, C, K = vertical_matrices(params)
    e1 = np.eye(5)[0]
    return base_driven_state_space(
        M, C, K, params.k1 * e1, params.c1 * e1, np.eye(5)[4],
        dof_names=[f"z{i}" for i in range(1, 6)], input_form=input_form,
        translation=np.ones(5), name=name,
    )
