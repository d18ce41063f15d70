"""Biodynamic response functions: STHT, DPMI and APM as complex frequency responses.

Definitions (paper section 1, Eqs. 7-12), for a seat (driving-point) motion of
complex displacement amplitude Z0 at angular frequency w:

- STHT, seat-to-head transmissibility: head motion / seat motion (dimensionless);
- DPMI, driving-point mechanical impedance: force into the body / seat velocity, N*s/m;
- APM, apparent mass: force into the body / seat acceleration, kg.

So DPMI = jw * APM exactly.  The paper prints Eqs. 8-9 and 11-12 inside
absolute-value bars; the complex ratios are kept here because the paper fits and
reports their phases too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["BiodynamicResponse", "FUNCTIONS", "phase_deg"]

#: The three biodynamic functions, in the paper's order.
FUNCTIONS: tuple[str, ...] = ("stht", "dpmi", "apm")


@dataclass(frozen=True)
class BiodynamicResponse:
    """Complex STHT, DPMI and APM on a frequency grid.

    Arrays have shape ``batch_shape + (n_frequencies,)``; a single parameter set
    has an empty batch shape.
    """

    frequency_hz: np.ndarray
    """Frequencies, Hz, shape (n_frequencies,)."""
    stht: np.ndarray
    """Seat-to-head transmissibility, dimensionless, complex."""
    dpmi: np.ndarray
    """Driving-point mechanical impedance, N*s/m, complex."""
    apm: np.ndarray
    """Apparent mass, kg, complex."""

    def function(self, name: str) -> np.ndarray:
        """The complex response named ``stht``, ``dpmi`` or ``apm``."""
        if name not in FUNCTIONS:
            raise KeyError(f"unknown biodynamic function '{name}' (expected one of {FUNCTIONS})")
        return getattr(self, name)

    def magnitude(self, name: str) -> np.ndarray:
        """Magnitude of one function (its unit: 1, N*s/m or kg)."""
        return np.abs(self.function(name))

    def phase_deg(self, name: str, reference_deg: float | np.ndarray | None = None) -> np.ndarray:
        """Unwrapped phase of one function in degrees; see :func:`phase_deg`."""
        return phase_deg(self.function(name), reference_deg)


def phase_deg(response: np.ndarray, reference_deg=None) -> np.ndarray:
    """Phase in degrees, unwrapped along frequency (last axis).

    Parameters
    ----------
    response : complex ndarray
        Frequency response, frequency on the last axis.
    reference_deg : float or ndarray, optional
        Phase(s) to stay near at the first frequency: the unwrapped curve is
        shifted by the multiple of 360 degrees that brings its first value
        closest to this.  Measured phases such as Table 2's fore-and-aft STHT
        run past -180 degrees, and a comparison must be made on the same branch.
        Without a reference, the first value lies in (-180, 180].

    Returns
    -------
    ndarray
        Phase, degrees, same shape as ``response``.
    """
    phase = np.degrees(np.unwrap(np.angle(response), axis=-1))
    if reference_deg is not None:
        shift = np.round((np.asarray(reference_deg) - phase[..., :1]) / 360.0) * 360.0
        phase = phase + shift
    return phase
