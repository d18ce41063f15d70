"""Unmodelled effects of a real rig, as the virtual rig generates them.

Each effect has a name (issue 11), parameters with defaults, and a ``law``
that picks the form it is generated with.  The first law of each is the form
the diagnosis fits (:mod:`workbench.rig.candidates`); the others are how a
real rig may differ from that form, so the diagnosis is checked on laws it
does not assume:

``actuator-lag``  delivered force lags the command: an extra first-order lag
    (``bandwidth_hz``) and pure delay (``delay_s``); law ``lag`` or
    ``delay-only`` (no lag).
``suspension-friction``  Coulomb friction ``force_n`` on the frame, smoothed
    over ``smoothing_mps``: law ``tanh``, ``arctan`` (2/pi arctan) or ``sat``
    (linear up to the smoothing velocity, then constant).
``end-stop``  bump stops beyond ``travel_m``: ``F = -k p (p / 5 mm)^(e-1)``
    with penetration ``p``, stiffness ``stiffness_n_per_m`` (at 5 mm
    penetration) and ``exponent`` e (1 is the fitted law).
``occupant-softening``  every occupant stiffness and damping scaled by
    ``s(a)`` with ``a`` the run's floor r.m.s. (m/s^2), ``s(1 m/s^2) = 1``:
    law ``power`` ``s = a^-exponent``, ``log`` ``s = 1 - exponent ln a``, or
    ``linear`` ``s = 1 - exponent (a - 1)``.  An exponent of 0.2 moves the
    apparent-mass resonance by about 20 % between 0.3 and 3 m/s^2, as
    reported for seated subjects (about 5 Hz towards 4 Hz).
``occupant-mass``  every occupant mass times ``factor``.
``cushion-hardening``  the seat-buttock interface ``k1`` stiffens with
    compression ``d``: extra force ``k1 ratio (|d| / 1 mm)^(e-1) d`` (the
    secant stiffness rises by ``ratio k1`` at 1 mm); law ``symmetric`` or
    ``compression`` (only for ``d > 0``), ``exponent`` e (3 is the fitted law).
``backrest-contact``  a spring ``stiffness_n_per_m`` and damper
    ``damping_ns_per_m`` between the upper torso (z4) and the seat frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from workbench.errors import InputError
from workbench.physics import laws
from workbench.physics.laws import CUSHION_REFERENCE_M, REFERENCE_DEFLECTION_M
from workbench.validation import Table

__all__ = [
    "EFFECTS",
    "REFERENCE_DEFLECTION_M",
    "CUSHION_REFERENCE_M",
    "Effect",
    "parse_effect",
    "softening_scale",
]


#: Effect name -> (default parameters, laws; the first law is the fitted one).
EFFECTS: dict[str, tuple[dict[str, float], tuple[str, ...]]] = {
    "actuator-lag": ({"bandwidth_hz": 5.0, "delay_s": 0.01}, ("lag", "delay-only")),
    "suspension-friction": ({"force_n": 40.0, "smoothing_mps": 0.005}, laws.FRICTION_LAWS),
    "end-stop": ({"travel_m": 0.02, "stiffness_n_per_m": 50000.0, "exponent": 1.0}, ("linear",)),
    "occupant-softening": ({"exponent": 0.2}, ("power", "log", "linear")),
    "occupant-mass": ({"factor": 1.2}, ("scale",)),
    "cushion-hardening": ({"ratio": 1.0, "exponent": 3.0}, laws.CUSHION_LAWS),
    "backrest-contact": ({"stiffness_n_per_m": 5000.0, "damping_ns_per_m": 300.0}, ("linear",)),
}
_ALLOW_ZERO = {"delay_s"}
_MAY_BE_NEGATIVE = {("occupant-softening", "exponent")}


@dataclass(frozen=True)
class Effect:
    """One unmodelled effect with its parameters."""

    name: str
    """One of :data:`EFFECTS`."""
    parameters: dict = field(default_factory=dict)
    """Parameter values (defaults filled in)."""
    law: str = ""
    """Form of the law; the effect's first law when empty."""

    def __post_init__(self):
        if self.name not in EFFECTS:
            raise InputError(f"effect: unknown effect '{self.name}' (expected: {', '.join(EFFECTS)})")
        defaults, laws = EFFECTS[self.name]
        law = self.law or laws[0]
        if law not in laws:
            raise InputError(f"effect '{self.name}': law must be one of {', '.join(laws)}, got {law!r}")
        object.__setattr__(self, "law", law)
        given = Table(self.parameters, f"effect '{self.name}'", keys=defaults)
        values = dict(defaults)
        for key in given.raw:
            values[key] = given.pop_number(key, positive=(self.name, key) not in _MAY_BE_NEGATIVE,
                                           allow_zero=key in _ALLOW_ZERO)
        object.__setattr__(self, "parameters", values)

    # ---- the laws the virtual rig applies (written once, in workbench.physics.laws)
    def frame_force_n(self, stroke_m, stroke_vel_mps, ops=laws):
        """Force on the seat frame (friction, end-stop), N; 0 for other effects.

        Parameters
        ----------
        stroke_m, stroke_vel_mps : float, ndarray or casadi expression
            Stroke (m) and stroke velocity (m/s).
        ops : module or namespace
            Where the laws are taken from: :mod:`workbench.physics.laws` (NumPy, the default),
            :data:`~workbench.physics.laws.SCALAR` (Python floats) or
            :func:`~workbench.physics.laws.symbolic` (CasADi).

        Returns
        -------
        float, ndarray or casadi expression
            :func:`~workbench.physics.laws.friction_force_n` or
            :func:`~workbench.physics.laws.end_stop_force_n` with this effect's parameters.
        """
        p = self.parameters
        if self.name == "suspension-friction":
            return ops.friction_force_n(stroke_vel_mps, p["force_n"], p["smoothing_mps"],
                                        laws.FRICTION_LAWS.index(self.law))
        if self.name == "end-stop":
            return ops.end_stop_force_n(stroke_m, p["travel_m"], p["stiffness_n_per_m"], p["exponent"])
        return 0.0 * stroke_m

    def cushion_force_n(self, compression_m, k1: float, ops=laws):
        """Extra seat-buttock force (up on the lower torso, down on the frame), N.

        :func:`~workbench.physics.laws.cushion_force_n` with this effect's parameters (from ``ops``, as
        for :meth:`frame_force_n`); 0 for other effects.
        """
        if self.name != "cushion-hardening":
            return 0.0 * compression_m
        p = self.parameters
        return ops.cushion_force_n(compression_m, k1, p["ratio"], p["exponent"], laws.CUSHION_LAWS.index(self.law))

    @property
    def is_nonlinear(self) -> bool:
        """True for effects that need the per-sample virtual rig."""
        return self.name in ("suspension-friction", "end-stop", "cushion-hardening")


def softening_scale(law: str, exponent: float, level_mps2) -> np.ndarray:
    """Occupant stiffness/damping scale ``s(a)`` of the softening laws (``s(1) = 1``), clipped to [0.2, 5]."""
    a = np.asarray(level_mps2, dtype=float)
    if law == "power":
        s = a ** (-exponent)
    elif law == "log":
        s = 1.0 - exponent * np.log(a)
    elif law == "linear":
        s = 1.0 - exponent * (a - 1.0)
    else:
        raise InputError(f"occupant-softening: law must be power, log or linear, got {law!r}")
    return np.clip(s, 0.2, 5.0)


def parse_effect(text: str) -> Effect:
    """An effect from ``NAME`` or ``NAME:param=value,param=value`` (``law=...`` picks the law).

    Raises
    ------
    InputError
        An unknown effect, parameter or law, or a value that is not a number.
    """
    name, _, rest = text.partition(":")
    params: dict[str, float] = {}
    law = ""
    for item in filter(None, (s.strip() for s in rest.replace(";", ",").split(","))):
        key, eq, value = item.partition("=")
        if not eq:
            raise InputError(f"--effect {text}: expected param=value, got '{item}'")
        key = key.strip()
        if key == "law":
            law = value.strip()
            continue
        try:
            params[key] = float(value)
        except ValueError:
            raise InputError(f"--effect {text}: '{key}' must be a number, got '{value}'") from None
    return Effect(name.strip(), params, law)
