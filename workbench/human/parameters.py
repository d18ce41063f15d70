"""Parameter sets of the seated-human models, named with the paper's symbols.

All values are SI.  A parameter set validates itself on construction: every
value must be a finite positive number.  The vector orders ``P_V`` and ``P_F``
are the paper's p_v and p_f (section 4); batched model functions take arrays
whose last axis follows these orders, so a sweep of many parameter sets is one
array operation.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Mapping

import numpy as np

from workbench.validation import ValidatedParameters

__all__ = [
    "P_V",
    "P_F",
    "MASS_SYMBOLS",
    "UNITS",
    "VerticalParameters",
    "SharedMassParameters",
    "ForeAftParameters",
]

#: The paper's vertical parameter vector p_v (section 4), in its order.
P_V: tuple[str, ...] = (
    "c1", "c2", "c3", "c4", "c41", "c5",
    "k1", "k2", "k3", "k4", "k41", "k5",
    "m1", "m2", "m3", "m4", "m5",
)

#: The paper's fore-and-aft parameter vector p_f (section 4), in its order.
P_F: tuple[str, ...] = ("cb", "ct", "kb", "kt", "ln")

#: Segment masses shared by both axes: lower torso, viscera, arms, upper torso, head and neck.
MASS_SYMBOLS: tuple[str, ...] = ("m1", "m2", "m3", "m4", "m5")

#: SI unit of every symbol, as written in parameter files.
UNITS: dict[str, str] = {
    **{m: "kg" for m in MASS_SYMBOLS},
    **{c: "N*s/m" for c in ("c1", "c2", "c3", "c4", "c41", "c5", "cb")},
    **{k: "N/m" for k in ("k1", "k2", "k3", "k4", "k41", "k5", "kb")},
    "ct": "N*m*s/rad",
    "kt": "N*m/rad",
    "ln": "m",
}


class _ParameterSet(ValidatedParameters):
    """Shared behaviour of the human parameter sets: the validated base plus the paper's vector order."""

    ORDER: ClassVar[tuple[str, ...]]
    UNITS: ClassVar[Mapping[str, str]] = UNITS

    def as_vector(self) -> np.ndarray:
        """Values in the paper's vector order (``ORDER``)."""
        return np.array([getattr(self, s) for s in self.ORDER], dtype=float)

    @classmethod
    def batch_array(cls, params) -> np.ndarray:
        """Parameters as an array whose last axis follows ``ORDER``.

        Accepts one parameter set of this class, a list or tuple of them, or an
        array of shape ``(..., len(ORDER))`` already in that order, so the
        batched model functions take any of the three.
        """
        if isinstance(params, cls):
            return params.as_vector()
        if isinstance(params, (list, tuple)) and params and isinstance(params[0], cls):
            return np.stack([p.as_vector() for p in params])
        arr = np.asarray(params, dtype=float)
        if arr.shape[-1:] != (len(cls.ORDER),):
            raise ValueError(f"{cls.__name__} array must end in {len(cls.ORDER)} ({', '.join(cls.ORDER)}), "
                             f"got shape {arr.shape}")
        return arr


@dataclass(frozen=True)
class VerticalParameters(_ParameterSet):
    """The 5-DOF vertical model (paper Eq. 1): masses, dampers and springs.

    Segments: 1 lower torso, 2 viscera, 3 arms, 4 upper torso, 5 head and neck.
    ``k1, c1`` join the lower torso to the seat (z0); ``k41, c41`` the spine
    (lower to upper torso); ``k2, c2`` lower torso to viscera; ``k4, c4`` viscera
    to upper torso; ``k3, c3`` arms to upper torso; ``k5, c5`` upper torso to head.
    """

    m1: float
    """Lower torso mass, kg."""
    m2: float
    """Viscera mass, kg."""
    m3: float
    """Arms mass, kg."""
    m4: float
    """Upper torso mass, kg."""
    m5: float
    """Head and neck mass, kg."""
    c1: float
    """Seat to lower torso damping, N*s/m."""
    c2: float
    """Lower torso to viscera damping, N*s/m."""
    c3: float
    """Arms to upper torso damping, N*s/m."""
    c4: float
    """Viscera to upper torso damping, N*s/m."""
    c41: float
    """Spine (lower to upper torso) damping, N*s/m."""
    c5: float
    """Upper torso to head damping, N*s/m."""
    k1: float
    """Seat to lower torso stiffness, N/m."""
    k2: float
    """Lower torso to viscera stiffness, N/m."""
    k3: float
    """Arms to upper torso stiffness, N/m."""
    k4: float
    """Viscera to upper torso stiffness, N/m."""
    k41: float
    """Spine (lower to upper torso) stiffness, N/m."""
    k5: float
    """Upper torso to head stiffness, N/m."""

    ORDER: ClassVar[tuple[str, ...]] = P_V

    @property
    def total_mass_kg(self) -> float:
        """Sum of the five segment masses, kg (the apparent mass as f -> 0)."""
        return self.m1 + self.m2 + self.m3 + self.m4 + self.m5

    @classmethod
    def from_vector(cls, p_v) -> "VerticalParameters":
        """Build from a vector in the paper's p_v order."""
        p_v = np.asarray(p_v, dtype=float)
        return cls(**dict(zip(P_V, p_v.tolist())))


@dataclass(frozen=True)
class SharedMassParameters(_ParameterSet):
    """Base of the fore-and-aft models: the vertical model's five masses, shared.

    Subclasses add their own elements and name them, in vector order, in ``OWN``.
    """

    m1: float
    """Lower torso mass, kg (shared with the vertical model)."""
    m2: float
    """Viscera mass, kg (shared)."""
    m3: float
    """Arms mass, kg (shared)."""
    m4: float
    """Upper torso mass, kg (shared)."""
    m5: float
    """Head and neck mass, kg (shared)."""

    OWN: ClassVar[tuple[str, ...]] = ()

    @property
    def total_mass_kg(self) -> float:
        """Whole-body mass M = m1 + ... + m5, kg."""
        return self.m1 + self.m2 + self.m3 + self.m4 + self.m5

    @classmethod
    def from_vector(cls, own, masses_kg):
        """Build from the model's own parameters (``OWN`` order) and the masses ``m1..m5``."""
        values = dict(zip(cls.OWN, np.asarray(own, dtype=float).tolist()))
        values.update(zip(MASS_SYMBOLS, np.asarray(masses_kg, dtype=float).tolist()))
        return cls(**values)


@dataclass(frozen=True)
class ForeAftParameters(SharedMassParameters):
    """The linearised 2-DOF fore-and-aft model (paper Eqs. 5-6).

    The main body (m1 + m2 + m3 + m4) translates (x1) against the backrest through
    ``kb, cb``; the head and neck (m5) rotates (theta) about the shoulder on the neck's
    rotational spring ``kt`` and damper ``ct``, its centre of gravity ``ln`` above it.
    """

    cb: float
    """Main body to backrest damping, N*s/m."""
    ct: float
    """Neck rotational damping, N*m*s/rad."""
    kb: float
    """Main body to backrest stiffness, N/m."""
    kt: float
    """Neck rotational stiffness, N*m/rad."""
    ln: float
    """Distance from the shoulder to the head's centre of gravity, m."""

    OWN: ClassVar[tuple[str, ...]] = P_F
    ORDER: ClassVar[tuple[str, ...]] = P_F + MASS_SYMBOLS
