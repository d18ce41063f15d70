"""The 4-DOF vertical seated-human model of Wan & Schimmels (1995), for comparison.

Y. Wan, J.M. Schimmels, "A simple model that captures the essential dynamics of
a seated human exposed to whole body vibration", Advances in Bioengineering,
ASME BED 31, 333-334, 1995; the comparison model of Gan, Hillis & Darling
(their ref. [13]), chosen there because Liang & Chiang's review (2006) found it
had the highest average GOF of the models it compared.

Structure: the pelvis and thighs (m1) sit on the seat through ``k1, c1``;
the viscera (m2) hang on m1 through ``k2, c2``; the upper torso (m3) on m2 through
``k3, c3`` and, by the spine, on m1 through ``k5, c5``; the head (m4) on the
upper torso through ``k4, c4``.  The parameter values in
``data/wan_schimmels_1995.toml`` are as tabulated in Liang & Chiang (2006).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from workbench.human.biodynamics import BiodynamicResponse
from workbench.human.parameters import _ParameterSet

__all__ = ["WanSchimmelsParameters", "wan_schimmels_matrices", "wan_schimmels_response"]


@dataclass(frozen=True)
class WanSchimmelsParameters(_ParameterSet):
    """Masses (kg), springs (N/m) and dampers (N*s/m) of the 4-DOF model."""

    m1: float
    """Pelvis and thighs, kg."""
    m2: float
    """Viscera, kg."""
    m3: float
    """Upper torso, kg."""
    m4: float
    """Head, kg."""
    k1: float
    """Seat to pelvis stiffness, N/m."""
    k2: float
    """Pelvis to viscera stiffness, N/m."""
    k3: float
    """Viscera to upper torso stiffness, N/m."""
    k4: float
    """Upper torso to head stiffness, N/m."""
    k5: float
    """Pelvis to upper torso (spine) stiffness, N/m."""
    c1: float
    """Seat to pelvis damping, N*s/m."""
    c2: float
    """Pelvis to viscera damping, N*s/m."""
    c3: float
    """Viscera to upper torso damping, N*s/m."""
    c4: float
    """Upper torso to head damping, N*s/m."""
    c5: float
    """Pelvis to upper torso (spine) damping, N*s/m."""

    ORDER: ClassVar[tuple[str, ...]] = ("m1", "m2", "m3", "m4", "k1", "k2", "k3", "k4", "k5",
                                        "c1", "c2", "c3", "c4", "c5")
    UNITS: ClassVar[dict[str, str]] = {
        **{m: "kg" for m in ("m1", "m2", "m3", "m4")},
        **{k: "N/m" for k in ("k1", "k2", "k3", "k4", "k5")},
        **{c: "N*s/m" for c in ("c1", "c2", "c3", "c4", "c5")},
    }

    @property
    def total_mass_kg(self) -> float:
        """Sum of the four masses, kg."""
        return self.m1 + self.m2 + self.m3 + self.m4


# (from, to, index) of each spring-damper; from = -1 is the seat.
_LINKS = ((-1, 0, "1"), (0, 1, "2"), (1, 2, "3"), (2, 3, "4"), (0, 2, "5"))


def wan_schimmels_matrices(params: WanSchimmelsParameters):
    """M, C, K (4x4) of the free body; the seat enters through ``k1, c1`` on m1."""
    M = np.diag([params.m1, params.m2, params.m3, params.m4])
    K = np.zeros((4, 4))
    C = np.zeros((4, 4))
    for i, j, n in _LINKS:
        for X, value in ((K, getattr(params, f"k{n}")), (C, getattr(params, f"c{n}"))):
            X[j, j] += value
            if i >= 0:
                X[i, i] += value
                X[i, j] -= value
                X[j, i] -= value
    return M, C, K


def wan_schimmels_response(params: WanSchimmelsParameters, frequency_hz) -> BiodynamicResponse:
    """STHT (head), DPMI and APM of the model, vectorised over frequency."""
    f = np.asarray(frequency_hz, dtype=float)
    w = 2.0 * np.pi * f
    M, C, K = wan_schimmels_matrices(params)
    A = K[None] + 1j * w[:, None, None] * C[None] - (w**2)[:, None, None] * M[None]
    s1 = params.k1 + 1j * w * params.c1
    rhs = np.zeros((f.size, 4, 1), dtype=complex)
    rhs[:, 0, 0] = s1
    Z = np.linalg.solve(A, rhs)[..., 0]
    force = s1 * (1.0 - Z[:, 0])
    return BiodynamicResponse(f, Z[:, 3], force / (1j * w), force / (-(w**2)))
