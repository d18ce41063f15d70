"""An extended fore-and-aft model: a pelvis degree of freedom under the paper's 2-DOF model.

The paper's fore-and-aft model moves the whole body as one mass against the
backrest.  In the seat, the pelvis and thighs are held by the seat pan's
friction and the buttock tissue's shear, while the upper body leans on the
backrest and bends at the lumbar spine.  This model splits the main body:

- pelvis (lower torso and viscera, ``mp = m1 + m2``), coordinate ``xp``, joined
  to the seat pan by the buttock-tissue shear spring ``kp`` and damper ``cp``;
- upper body (arms and upper torso, ``mu = m3 + m4``), coordinate ``xu``, joined
  to the pelvis by the lumbar spine's equivalent shear spring ``ku`` and damper
  ``cu`` and to the backrest by ``kb, cb`` (as in the paper);
- head and neck (``m5``), rotation ``theta`` about the shoulder with ``kt, ct``
  and its centre of gravity ``ln`` above it, as in the paper.

The seat pan and backrest move together with the seat (x0).  Linearised about
theta = 0, with the gravity term of the inverted head (paper Eq. 3)::

    mp xp'' + cp (xp' - x0') + kp (xp - x0) + cu (xp' - xu') + ku (xp - xu) = 0
    (mu + m5) xu'' + m5 ln theta'' + cu (xu' - xp') + ku (xu - xp)
                                    + cb (xu' - x0') + kb (xu - x0) = 0
    m5 ln^2 theta'' + m5 ln xu'' + (kt - m5 g ln) theta + ct theta' = 0

Head translation is ``xu + ln theta`` (STHT); the driving-point force is the sum
of the seat-pan and backrest forces on the body (DPMI, APM).  With
``kp, cp -> 0`` (no pan contact) and ``ku -> inf`` (a rigid lumbar spine) it is
the paper's 2-DOF model; a test checks that limit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import control
import numpy as np

from workbench.human.biodynamics import BiodynamicResponse
from workbench.human.fore_aft import GRAVITY_MPS2
from workbench.human.mechanical import base_driven_state_space
from workbench.human.parameters import MASS_SYMBOLS, UNITS, SharedMassParameters
from workbench.validation import check_frequency_vector

__all__ = [
    "P_FX",
    "ExtendedForeAftParameters",
    "extended_matrices",
    "extended_response",
    "extended_state_space",
]

#: Fitted parameters of the extended model, in vector order.
P_FX: tuple[str, ...] = ("cp", "kp", "cu", "ku", "cb", "kb", "ct", "kt", "ln")


@dataclass(frozen=True)
class ExtendedForeAftParameters(SharedMassParameters):
    """Parameters of the 3-DOF extended fore-and-aft model (SI)."""

    cp: float
    """Seat pan to pelvis (buttock shear) damping, N*s/m."""
    kp: float
    """Seat pan to pelvis (buttock shear) stiffness, N/m."""
    cu: float
    """Pelvis to upper body (lumbar) damping, N*s/m."""
    ku: float
    """Pelvis to upper body (lumbar) stiffness, N/m."""
    cb: float
    """Backrest to upper body damping, N*s/m."""
    kb: float
    """Backrest to upper body stiffness, N/m."""
    ct: float
    """Neck rotational damping, N*m*s/rad."""
    kt: float
    """Neck rotational stiffness, N*m/rad."""
    ln: float
    """Shoulder to head centre of gravity, m."""

    OWN: ClassVar[tuple[str, ...]] = P_FX
    ORDER: ClassVar[tuple[str, ...]] = P_FX + MASS_SYMBOLS
    UNITS: ClassVar[dict[str, str]] = {**UNITS, "cp": "N*s/m", "cu": "N*s/m", "kp": "N/m", "ku": "N/m"}


def _matrices(p: np.ndarray):
    """Batched M, C, K (..., 3, 3) and base coupling vectors (..., 3)."""
    g = {s: p[..., i] for i, s in enumerate(ExtendedForeAftParameters.ORDER)}
    batch = p.shape[:-1]
    mp, mu, m5, ln = g["m1"] + g["m2"], g["m3"] + g["m4"], g["m5"], g["ln"]
    M = np.zeros(batch + (3, 3))
    M[..., 0, 0] = mp
    M[..., 1, 1] = mu + m5
    M[..., 1, 2] = M[..., 2, 1] = m5 * ln
    M[..., 2, 2] = m5 * ln**2

    def network(pan, lumbar, back, neck):
        X = np.zeros(batch + (3, 3))
        X[..., 0, 0] = pan + lumbar
        X[..., 0, 1] = X[..., 1, 0] = -lumbar
        X[..., 1, 1] = lumbar + back
        X[..., 2, 2] = neck
        return X

    K = network(g["kp"], g["ku"], g["kb"], g["kt"] - m5 * GRAVITY_MPS2 * ln)
    C = network(g["cp"], g["cu"], g["cb"], g["ct"])
    zero = np.zeros(batch)
    kb_vec = np.stack([g["kp"], g["kb"], zero], axis=-1)
    cb_vec = np.stack([g["cp"], g["cb"], zero], axis=-1)
    return M, C, K, kb_vec, cb_vec, ln


def extended_matrices(params: ExtendedForeAftParameters):
    """M, C, K in coordinates (xp, xu, theta) and the base coupling vectors."""
    M, C, K, kb_vec, cb_vec, _ = _matrices(ExtendedForeAftParameters.batch_array(params))
    return M, C, K, kb_vec, cb_vec


def extended_response(params, frequency_hz) -> BiodynamicResponse:
    """STHT, DPMI and APM of the extended model, batched over parameter sets.

    Parameters
    ----------
    params : ExtendedForeAftParameters or array (..., 14) in ``ORDER``
    frequency_hz : (n,) array_like

    Returns
    -------
    BiodynamicResponse
    """
    p = ExtendedForeAftParameters.batch_array(params)
    f = check_frequency_vector(frequency_hz, "extended fore-and-aft model")
    w = 2.0 * np.pi * f
    M, C, K, kb_vec, cb_vec, ln = _matrices(p)
    A = K[..., None, :, :] + 1j * w[:, None, None] * C[..., None, :, :] - (w**2)[:, None, None] * M[..., None, :, :]
    # Two right-hand sides of one matrix: relative to the seat, A y = w^2 M t with
    # t = (1, 1, 0) the rigid translation (for APM, precise as f -> 0); absolute,
    # A x = kb + jw cb (for STHT, precise at high frequency).
    t = np.array([1.0, 1.0, 0.0])
    Mt = M @ t  # (..., 3)
    rel = (w**2)[:, None] * Mt[..., None, :]
    absolute = kb_vec[..., None, :] + 1j * w[:, None] * cb_vec[..., None, :]
    both = np.linalg.solve(A, np.stack([rel, absolute], axis=-1))
    Y, X = both[..., 0], both[..., 1]
    stht = X[..., 1] + ln[..., None] * X[..., 2]
    apm = (Mt @ t)[..., None] + np.einsum("...i,...fi->...f", Mt, Y)  # momentum balance
    return BiodynamicResponse(f, stht, 1j * w * apm, apm)


def extended_state_space(params: ExtendedForeAftParameters, *, input_form: str = "motion",
                         name: str = "human_fore_aft_extended") -> control.StateSpace:
    """The extended model as a named-signal ``StateSpace`` (outputs as the 2-DOF model's)."""
    M, C, K, kb_vec, cb_vec = extended_matrices(params)
    return base_driven_state_space(
        M, C, K, kb_vec, cb_vec, [0.0, 1.0, params.ln], dof_names=["xp", "xu", "theta"],
        input_form=input_form, translation=[1.0, 1.0, 0.0], name=name,
    )
