"""Nonlinear plant elements: extra forces on the seat frame.

An element is a memoryless force law ``F(outputs)`` acting on the seat frame in
parallel with the actuator (it is added at the plant's ``force`` input, so the
sign convention is the same: positive pushes the frame up).  It reads plant
outputs by name, e.g. ``stroke`` (frame minus floor, m) and ``stroke_vel`` (m/s).
Every law accepts floats or numpy arrays, so it can be evaluated on a whole
record afterwards.

The simulator integrates plants with elements with fourth-order Lawson
(integrating-factor) Runge-Kutta sub-steps inside each controller period: the
linear plant, the triangle-held floor and the held force are integrated
exactly; only the element force is approximated.  Where a law has a kink or a
jump, :meth:`NonlinearElement.switching_values` tells the integrator, which
then splits the sub-step at the located crossing; this restores full order
at kinks (end-stop contact).  Laws should be continuous: at a jump the
located split still leaves a first-order error in the sub-step that ends on
it.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from workbench.errors import InputError
from workbench.physics import laws
from workbench.validation import positive_number

__all__ = [
    "NonlinearElement",
    "CoulombFriction",
    "EndStop",
    "CubicStiffness",
]


class NonlinearElement(abc.ABC):
    """Base class: a force on the seat frame as a function of plant outputs.

    Subclasses define :attr:`output_names` and :meth:`force_n`.  The outputs
    read must not depend directly on the force input (no feedthrough, as
    ``stroke`` and ``stroke_vel``), otherwise the force would be defined
    implicitly; the simulator checks this.
    """

    @property
    def name(self) -> str:
        """Name for error messages (the class name)."""
        return type(self).__name__

    @property
    @abc.abstractmethod
    def output_names(self) -> tuple[str, ...]:
        """Plant output labels that :meth:`force_n` reads."""

    @abc.abstractmethod
    def force_n(self, outputs: Mapping[str, float | np.ndarray]) -> float | np.ndarray:
        """Force on the seat frame, N (positive up).

        Parameters
        ----------
        outputs : mapping of str to float or ndarray
            At least the outputs named by :attr:`output_names`.

        Returns
        -------
        float or ndarray
            Same shape as the outputs.
        """

    def switching_values(self, outputs: Mapping[str, float]) -> tuple[float, ...]:
        """Values whose sign changes where :meth:`force_n` has a kink or a jump.

        The integrator locates every sign change inside a sub-step and splits
        the sub-step there, so non-smooth laws (end-stops) keep the accuracy of
        smooth ones.  Smooth laws return ``()`` (the default).

        Parameters
        ----------
        outputs : mapping of str to float
            As for :meth:`force_n`.

        Returns
        -------
        tuple of float
        """
        return ()


@dataclass(frozen=True)
class CoulombFriction(NonlinearElement):
    """Smoothed Coulomb friction in the suspension guides: :func:`workbench.physics.laws.friction_force_n`.

    ``F = -F_c tanh(v / v_s)`` with ``v`` the stroke velocity (the default
    ``law``; ``"arctan"`` and ``"sat"`` are the rig's other friction laws).  The
    smoothing velocity ``v_s`` replaces the sign function by a steep but smooth
    slope, so the force is continuous and the sub-step integrator stays accurate:
    the tanh force reaches 76 % of ``F_c`` at ``v = v_s`` and 99.9 % at ``4 v_s``.
    Pick ``v_s`` well below the stroke velocities of interest (the default
    1 mm/s is < 1 % of the stroke velocity of a 1 m/s^2 floor input at 2 Hz).
    """

    friction_force_n: float
    """Coulomb friction level F_c, N (> 0)."""
    smoothing_velocity_mps: float = 1e-3
    """Smoothing velocity v_s of the law, m/s (> 0)."""
    velocity_output: str = "stroke_vel"
    """Plant output with the relative (stroke) velocity, m/s."""
    law: str = "tanh"
    """The smoothing shape: one of :data:`workbench.physics.laws.FRICTION_LAWS`."""

    def __post_init__(self):
        positive_number(self.name, "friction_force_n", self.friction_force_n)
        positive_number(self.name, "smoothing_velocity_mps", self.smoothing_velocity_mps)
        if self.law not in laws.FRICTION_LAWS:
            raise InputError(f"{self.name}: 'law' must be one of {', '.join(laws.FRICTION_LAWS)}, got {self.law!r}")

    @property
    def output_names(self) -> tuple[str, ...]:
        """``(velocity_output,)``."""
        return (self.velocity_output,)

    def force_n(self, outputs):
        """Return ``-F_c shape(v / v_s)``, N."""
        v = outputs[self.velocity_output]
        ops = laws.SCALAR if type(v) is float else laws  # scalar fast path for the integrator's inner loop
        return ops.friction_force_n(v, self.friction_force_n, self.smoothing_velocity_mps,
                                    laws.FRICTION_LAWS.index(self.law))


@dataclass(frozen=True)
class EndStop(NonlinearElement):
    """Stiff, optionally damped bump stops at plus and minus the stroke limit.

    The one end-stop law, :func:`workbench.physics.laws.end_stop_force_n`
    (the rig's ``end-stop`` effect is the same law): with the penetration
    ``p = s - L`` beyond the upper stop (``s + L`` beyond the lower one, 0 in
    between), the force is

        F = -k p (|p| / 5 mm)^(e-1) - c v min(|p| / delta, 1),

    ``-k p`` for the default linear stop (``e = 1``).  The damping builds up
    linearly over the first ``delta`` of penetration, so the force is
    continuous at contact: a Kelvin-Voigt buffer (full ``c`` at first touch)
    would make the force jump by ``c v`` and pull the frame back when it leaves
    the stop.  Contact and the end of the ramp are kinks, which
    :meth:`switching_values` reports so the integrator steps exactly onto them.
    """

    stroke_limit_m: float
    """Free stroke L either side of the mid position, m (> 0)."""
    stiffness_n_per_m: float
    """Stop stiffness k (at 5 mm penetration; at any depth for a linear stop), N/m (> 0)."""
    damping_n_s_per_m: float = 0.0
    """Stop damping c once the penetration exceeds ``damping_depth_m``, N s/m (>= 0)."""
    damping_depth_m: float = 1e-3
    """Penetration delta over which the damping ramps up from 0 to c, m (> 0)."""
    stroke_output: str = "stroke"
    """Plant output with the stroke (frame minus floor), m."""
    velocity_output: str = "stroke_vel"
    """Plant output with the stroke velocity, m/s (read only when damped)."""
    exponent: float = 1.0
    """Exponent e of the stiffness law (1: a linear stop), > 0."""

    def __post_init__(self):
        positive_number(self.name, "stroke_limit_m", self.stroke_limit_m)
        positive_number(self.name, "stiffness_n_per_m", self.stiffness_n_per_m)
        positive_number(self.name, "damping_n_s_per_m", self.damping_n_s_per_m, allow_zero=True)
        positive_number(self.name, "damping_depth_m", self.damping_depth_m)
        positive_number(self.name, "exponent", self.exponent)

    @property
    def output_names(self) -> tuple[str, ...]:
        """Stroke output, and the velocity output when damped."""
        if self.damping_n_s_per_m > 0:
            return (self.stroke_output, self.velocity_output)
        return (self.stroke_output,)

    def force_n(self, outputs):
        """Return the stop force, N (0 inside the free stroke)."""
        s = outputs[self.stroke_output]
        v = outputs[self.velocity_output] if self.damping_n_s_per_m > 0 else 0.0
        if type(s) is float:  # scalar fast path for the integrator's inner loop
            return laws.SCALAR.end_stop_force_n(s, self.stroke_limit_m, self.stiffness_n_per_m, self.exponent, v,
                                                self.damping_n_s_per_m, self.damping_depth_m)
        force = laws.end_stop_force_n(s, self.stroke_limit_m, self.stiffness_n_per_m, self.exponent, v,
                                      self.damping_n_s_per_m, self.damping_depth_m)
        return force if np.ndim(force) else float(force)

    def switching_values(self, outputs):
        """Zero at contact with either stop and, when damped, at the end of the damping ramps."""
        s = outputs[self.stroke_output]
        lim = self.stroke_limit_m
        if self.damping_n_s_per_m > 0:
            deep = lim + self.damping_depth_m
            return (s - lim, s + lim, s - deep, s + deep)
        return (s - lim, s + lim)


@dataclass(frozen=True)
class CubicStiffness(NonlinearElement):
    """Amplitude-dependent (cubic, hardening) suspension stiffness.

    ``F = -k3 s^3``, added to the linear suspension spring already in the
    plant.  For a stroke amplitude ``A`` the equivalent linear stiffness rises
    by ``3/4 k3 A^2`` (first harmonic balance), which is how a measured
    stiffness-versus-amplitude curve maps onto ``k3``.
    """

    cubic_stiffness_n_per_m3: float
    """Cubic coefficient k3, N/m^3 (> 0: hardening)."""
    stroke_output: str = "stroke"
    """Plant output with the stroke, m."""

    def __post_init__(self):
        positive_number(self.name, "cubic_stiffness_n_per_m3", self.cubic_stiffness_n_per_m3)

    @property
    def output_names(self) -> tuple[str, ...]:
        """``(stroke_output,)``."""
        return (self.stroke_output,)

    def force_n(self, outputs):
        """Return ``-k3 s^3``, N (:func:`workbench.physics.laws.cubic_stiffness_force_n`)."""
        return laws.cubic_stiffness_force_n(outputs[self.stroke_output], self.cubic_stiffness_n_per_m3)
