"""The linearised 2-DOF fore-and-aft seated-human model of Gan, Hillis & Darling.

Coordinates: x1, the fore-and-aft displacement of the main body (whole-body
mass M = m1 + ... + m5 carried with it), and theta, the rotation of the head and
neck (m5, centre of gravity ``ln`` above the shoulder).  The seat and backrest
move with x0 and push the main body through ``kb, cb``.  Linearised about
theta = 0 (paper Eqs. 5-6)::

    M x1'' + m5 ln theta'' + kb (x1 - x0) + cb (x1' - x0') = 0
    m5 ln^2 theta'' + m5 ln x1'' + (kt - m5 g ln) theta + ct theta' = 0

Gravity sign.  Eq. 3 has ``- m5 ln g sin(theta)``: the head sits above the
pivot, an inverted pendulum, so gravity lowers the neck's effective stiffness
to ``kt - m5 g ln``.  The printed Eq. 6 has ``+ m5 ln g theta``, which
contradicts Eq. 3; we follow Eq. 3 (``gravity='inverted'``, the default) and
keep the printed sign as ``gravity='as_printed_eq6'``.  With Table 3 values the
difference is 10.4 N*m/rad against kt = 772.4 N*m/rad (see the README for the
GOFs of both).

Force sign.  Eq. 11 prints ``(kb + jw cb)(X1 - X0)`` inside absolute-value
bars; the force the backrest applies to the body is ``(kb + jw cb)(X0 - X1)``,
whose phase starts near +90 degrees like Table 2's DPMI.  That is the one used.

STHT (Eq. 10) is the head's translation ``x1 + ln theta`` over ``x0``.
"""

from __future__ import annotations

import control
import numpy as np

from workbench.human.biodynamics import BiodynamicResponse
from workbench.errors import InputError
from workbench.human.mechanical import base_driven_state_space
from workbench.human.parameters import MASS_SYMBOLS, P_F, ForeAftParameters
from workbench.validation import check_frequency_vector

__all__ = [
    "GRAVITY_MPS2",
    "fore_aft_matrices",
    "neck_stiffness",
    "fore_aft_response",
    "fore_aft_state_space",
]

#: Standard gravity, m/s^2.
GRAVITY_MPS2 = 9.80665

_ORDER = P_F + MASS_SYMBOLS
_INDEX = {s: i for i, s in enumerate(_ORDER)}
_GRAVITY_SIGNS = {"inverted": -1.0, "as_printed_eq6": 1.0, "none": 0.0}


def as_parameter_array(params) -> np.ndarray:
    """Parameters as an array in :attr:`ForeAftParameters.ORDER` (see :meth:`ForeAftParameters.batch_array`)."""
    return ForeAftParameters.batch_array(params)


def _gravity_sign(gravity: str) -> float:
    try:
        return _GRAVITY_SIGNS[gravity]
    except KeyError:
        raise InputError(f"gravity must be one of {', '.join(_GRAVITY_SIGNS)}, got {gravity!r}") from None


def neck_stiffness(params: ForeAftParameters, *, gravity: str = "inverted") -> float:
    """The neck's effective rotational stiffness ``kt -/+ m5 g ln``, N*m/rad, checked positive.

    Raises
    ------
    InputError
        If it is not positive: the head would fall over and the model is unstable.
    """
    gravity_term = params.m5 * GRAVITY_MPS2 * params.ln
    kt_eff = params.kt + _gravity_sign(gravity) * gravity_term
    if kt_eff <= 0.0:
        raise InputError(f"ForeAftParameters: 'kt' = {params.kt:g} N*m/rad must exceed m5*g*ln = "
                         f"{gravity_term:g} N*m/rad (the head is an inverted pendulum)")
    return kt_eff


def _unpack(p: np.ndarray):
    g = {s: p[..., i] for s, i in _INDEX.items()}
    total = g["m1"] + g["m2"] + g["m3"] + g["m4"] + g["m5"]
    return g, total


def fore_aft_matrices(params: ForeAftParameters, *, gravity: str = "inverted"):
    """M, C, K of the linearised model in coordinates (x1, theta).

    Returns
    -------
    M, C, K : ndarray, shape (2, 2)
        K includes the backrest spring and the gravity term on theta.
    """
    g, total = _unpack(as_parameter_array(params))
    m5, ln = g["m5"], g["ln"]
    M = np.array([[total, m5 * ln], [m5 * ln, m5 * ln**2]])
    C = np.array([[g["cb"], 0.0], [0.0, g["ct"]]])
    K = np.array([[g["kb"], 0.0], [0.0, g["kt"] + _gravity_sign(gravity) * m5 * GRAVITY_MPS2 * ln]])
    return M, C, K


def fore_aft_response(params, frequency_hz, *, gravity: str = "inverted") -> BiodynamicResponse:
    """STHT, DPMI and APM of the fore-and-aft model (Eqs. 10-12), complex.

    Parameters
    ----------
    params : ForeAftParameters, sequence of them, or array (..., 10)
        A batch of any shape is evaluated at once.
    frequency_hz : (n,) array_like
        Positive frequencies, Hz.
    gravity : {'inverted', 'as_printed_eq6', 'none'}
        Sign of the head's gravity term; see the module docstring.

    Returns
    -------
    BiodynamicResponse
    """
    g, total = _unpack(as_parameter_array(params))
    f = check_frequency_vector(frequency_hz, "fore-and-aft model")
    w = 2.0 * np.pi * f
    w2 = w**2
    x = {k: v[..., None] for k, v in g.items()}
    total = total[..., None]
    m5l = x["m5"] * x["ln"]
    sb = x["kb"] + 1j * w * x["cb"]
    st = x["kt"] + _gravity_sign(gravity) * m5l * GRAVITY_MPS2 + 1j * w * x["ct"]
    # Relative to the seat, y1 = x1 - x0: (K + jwC - w^2 M) [y1, theta] = w^2 M [1, 0].
    a11 = sb - w2 * total
    a12 = -w2 * m5l
    a22 = st - w2 * m5l * x["ln"]
    b1, b2 = w2 * total, w2 * m5l
    det = a11 * a22 - a12 * a12
    y1 = (b1 * a22 - b2 * a12) / det  # per unit X0
    theta = (a11 * b2 - a12 * b1) / det
    # STHT in absolute coordinates (right-hand side sb e1): no cancellation at high frequency.
    stht = sb * (a22 - x["ln"] * a12) / det
    # Momentum balance: the backrest force accelerates the body and the head.
    apm = total * (1.0 + y1) + m5l * theta
    return BiodynamicResponse(f, stht, 1j * w * apm, apm)


def fore_aft_state_space(params: ForeAftParameters, *, input_form: str = "motion",
                         gravity: str = "inverted", name: str = "human_fore_aft") -> control.StateSpace:
    """The fore-and-aft model as a python-control ``StateSpace`` with named signals.

    Parameters
    ----------
    params : ForeAftParameters
    input_form : {'motion', 'relative', 'acceleration'}
        ``'motion'``: inputs ``seat_disp`` (x0, m) and ``seat_vel`` (m/s), the
        backrest motion; ``'acceleration'``: input ``seat_acc`` (m/s^2).
    gravity : {'inverted', 'as_printed_eq6', 'none'}
    name : str

    Returns
    -------
    control.StateSpace
        Outputs ``head_acc`` (head translation, m/s^2), ``body_force`` (N, backrest
        on body), ``x1`` (m) and ``theta`` (rad).
    """
    M, C, K = fore_aft_matrices(params, gravity=gravity)
    return base_driven_state_space(
        M, C, K, [params.kb, 0.0], [params.cb, 0.0], [1.0, params.ln],
        dof_names=["x1", "theta"], input_form=input_form,
        translation=[1.0, 0.0], name=name,
    )
