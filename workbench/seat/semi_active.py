"""A controllable damper that can only dissipate: the semi-active seat's one actuator.

A semi-active seat replaces the fixed suspension damper by a damper whose
coefficient the controller sets (a magnetorheological damper, or a damper with
a proportional valve).  The controller commands a coefficient ``c_cmd``; the
damper delivers ``c``, which follows the (clipped) command with a first-order
lag::

    c_cmd <- clip(c_cmd, c_min, c_max)
    dc/dt = (c_cmd - c) / time_constant_s

Held over a period ``T`` the lag is exact: ``c(t) = c_cmd + (c0 - c_cmd)
exp(-t / tau)``, a convex combination of two values in ``[c_min, c_max]``, so
the delivered coefficient never leaves that interval.

The damper force on the seat frame (positive up, the actuator's convention)
for stroke velocity ``v`` (frame minus floor):

* ``model = "viscous"``: ``F = -c v``;
* ``model = "bingham"``: ``F = -(c v + F_y(c) tanh(v / v_y))`` with the yield
  force rising with the command like the field of an MR damper,
  ``F_y(c) = yield_force_n (c - c_min) / (c_max - c_min)``, and the sign
  function smoothed over ``v_y`` = :data:`YIELD_SMOOTHING_MPS` (a continuous
  law for the integrator; ``tanh(v) v >= 0`` keeps it dissipative).

Either way ``F v <= 0``: the damper can only take energy out.  Both laws are
affine in ``c`` at a given velocity, which is what
:meth:`SemiActiveDamper.coefficient_for_force` uses to find the coefficient
whose force is nearest to a desired one.

The seat's linear part keeps a damper of ``c_min`` (the fail-safe passive
seat: :meth:`SemiActiveDamper.linear_seat`); the controllable part,
:meth:`SemiActiveDamper.extra_force_n`, acts at the plant's ``force`` input.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from workbench.errors import InputError
from workbench.physics import laws
from workbench.physics.laws import YIELD_SMOOTHING_MPS
from workbench.validation import Table, positive_number

__all__ = [
    "DAMPER_MODELS",
    "YIELD_SMOOTHING_MPS",
    "SemiActiveDamper",
]

#: Damper force laws.
DAMPER_MODELS = ("viscous", "bingham")
_KEYS = ("c_min_ns_per_m", "c_max_ns_per_m", "time_constant_s", "model", "yield_force_n")


@dataclass(frozen=True)
class SemiActiveDamper:
    """A controllable damper: coefficient range, response time and force law.

    Raises
    ------
    InputError
        On construction, for a negative coefficient, ``c_min > c_max``, a time
        constant that is not positive, an unknown model, or a yield force that
        is negative or given to the viscous model.
    """

    c_min_ns_per_m: float = 150.0
    """Smallest coefficient (no field / valve open), N*s/m."""
    c_max_ns_per_m: float = 3000.0
    """Largest coefficient (full field / valve closed), N*s/m."""
    time_constant_s: float = 0.015
    """First-order time constant of the delivered coefficient, s."""
    model: str = "viscous"
    """``"viscous"`` or ``"bingham"`` (see the module docstring)."""
    yield_force_n: float = 0.0
    """Bingham model: yield force at ``c_max``, N (0 for the viscous model)."""
    owner: str = "semi_active"
    """Where the values came from, for error messages (a file and key)."""

    def __post_init__(self):
        o = self.owner
        c_min = positive_number(o, "c_min_ns_per_m", self.c_min_ns_per_m, "N*s/m", allow_zero=True)
        c_max = positive_number(o, "c_max_ns_per_m", self.c_max_ns_per_m, "N*s/m")
        if c_min > c_max:
            raise InputError(f"{o}: 'c_min_ns_per_m' ({c_min:g}) must not exceed 'c_max_ns_per_m' ({c_max:g})")
        tau = positive_number(o, "time_constant_s", self.time_constant_s, "s")
        if self.model not in DAMPER_MODELS:
            raise InputError(f"{o}: 'model' must be one of {', '.join(DAMPER_MODELS)}, got {self.model!r}")
        fy = positive_number(o, "yield_force_n", self.yield_force_n, "N", allow_zero=True)
        if self.model == "viscous" and fy != 0.0:
            raise InputError(f"{o}: 'yield_force_n' is for model = \"bingham\"; the viscous model has none")
        for name, value in (("c_min_ns_per_m", c_min), ("c_max_ns_per_m", c_max), ("time_constant_s", tau),
                            ("yield_force_n", fy)):
            object.__setattr__(self, name, value)

    @classmethod
    def from_table(cls, table: Mapping, where: str) -> "SemiActiveDamper":
        """Build from a TOML table such as ``[seat] semi_active = {...}``.

        Parameters
        ----------
        table : mapping
            Keys ``c_min_ns_per_m``, ``c_max_ns_per_m``, ``time_constant_s``,
            ``model`` and (Bingham) ``yield_force_n``; missing ones take the
            defaults.
        where : str
            The file and key, e.g. ``"study.toml: [seat] semi_active"``, put in
            front of every message.

        Returns
        -------
        SemiActiveDamper
        """
        return cls(**Table(table, where, keys=_KEYS).raw, owner=where)

    def as_dict(self) -> dict:
        """The values as a TOML/JSON-ready mapping (the keys of :meth:`from_table`)."""
        out = {k: getattr(self, k) for k in _KEYS}
        if self.model == "viscous":
            del out["yield_force_n"]
        return out

    def clip(self, coefficient_ns_per_m):
        """The command as the damper takes it: clipped to ``[c_min, c_max]`` (:func:`workbench.physics.laws.clip`)."""
        ops = laws.SCALAR if type(coefficient_ns_per_m) is float else laws
        return ops.clip(coefficient_ns_per_m, self.c_min_ns_per_m, self.c_max_ns_per_m)

    @property
    def law_yield_force_n(self) -> float:
        """The yield force the force law uses: ``yield_force_n`` for the Bingham model, 0 for the viscous."""
        return self.yield_force_n if self.model == "bingham" else 0.0

    def delivered(self, coefficient_ns_per_m, command_ns_per_m, elapsed_s):
        """Delivered coefficient ``elapsed_s`` after the (clipped) command was applied from ``coefficient_ns_per_m``.

        :func:`workbench.physics.laws.lag_toward` the clipped command by
        :func:`~workbench.physics.laws.lag_decay` of ``elapsed_s``.

        Parameters
        ----------
        coefficient_ns_per_m : float or ndarray
            Delivered coefficient when the command was applied, N*s/m.
        command_ns_per_m : float or ndarray
            Commanded coefficient (clipped here), N*s/m.
        elapsed_s : float or ndarray
            Time since, s (>= 0).

        Returns
        -------
        float or ndarray
            The exact first-order response, in ``[c_min, c_max]``.
        """
        target = laws.clip(command_ns_per_m, self.c_min_ns_per_m, self.c_max_ns_per_m)
        return laws.lag_toward(target, coefficient_ns_per_m,
                               laws.lag_decay(np.asarray(elapsed_s), self.time_constant_s))

    def force_n(self, coefficient_ns_per_m, stroke_vel_mps):
        """Damper force on the seat frame, N (positive up): always opposes the stroke velocity.

        :func:`workbench.physics.laws.damper_force_n` with this damper's range and yield force.

        Parameters
        ----------
        coefficient_ns_per_m : float or ndarray
            Delivered coefficient, N*s/m (taken as it is: pass a delivered one).
        stroke_vel_mps : float or ndarray
            Stroke velocity, frame minus floor, m/s.
        """
        if type(coefficient_ns_per_m) is float and type(stroke_vel_mps) is float:
            # Scalar fast path: the simulator's Runge-Kutta stages call this with Python floats.
            return laws.SCALAR.damper_force_n(coefficient_ns_per_m, stroke_vel_mps, self.c_min_ns_per_m,
                                              self.c_max_ns_per_m, self.law_yield_force_n)
        force = laws.damper_force_n(np.asarray(coefficient_ns_per_m, dtype=float),
                                    np.asarray(stroke_vel_mps, dtype=float), self.c_min_ns_per_m,
                                    self.c_max_ns_per_m, self.law_yield_force_n)
        return force if force.ndim else float(force)

    def extra_force_n(self, coefficient_ns_per_m, stroke_vel_mps):
        """The force beyond the linear seat's ``c_min`` damper, N: what acts at the plant's force input."""
        if type(stroke_vel_mps) is float:
            return self.force_n(coefficient_ns_per_m, stroke_vel_mps) + self.c_min_ns_per_m * stroke_vel_mps
        return self.force_n(coefficient_ns_per_m, stroke_vel_mps) + self.c_min_ns_per_m * np.asarray(stroke_vel_mps)

    def coefficient_for_force(self, desired_force_n, stroke_vel_mps):
        """The coefficient in ``[c_min, c_max]`` whose damper force is nearest to a desired force.

        The force is affine in the coefficient at a given velocity, so the
        nearest reachable force is the desired one projected on the segment
        ``[F(c_min), F(c_max)]``.  At zero velocity every coefficient gives the
        same force and ``c_min`` is returned.

        Parameters
        ----------
        desired_force_n : float or ndarray
            Force on the seat frame, N (positive up).
        stroke_vel_mps : float or ndarray
            Stroke velocity, m/s.

        Returns
        -------
        float or ndarray
            Coefficient, N*s/m.
        """
        f_lo = np.asarray(self.force_n(self.c_min_ns_per_m, stroke_vel_mps), dtype=float)
        f_hi = np.asarray(self.force_n(self.c_max_ns_per_m, stroke_vel_mps), dtype=float)
        slope = f_hi - f_lo
        span = self.c_max_ns_per_m - self.c_min_ns_per_m
        safe = np.where(np.abs(slope) > 1e-12, slope, 1.0)
        share = np.where(np.abs(slope) > 1e-12, (np.asarray(desired_force_n, dtype=float) - f_lo) / safe, 0.0)
        c = self.c_min_ns_per_m + np.clip(share, 0.0, 1.0) * span
        return c if c.ndim else float(c)

    def linear_seat(self, seat):
        """The seat's linear part: its parameters with the fixed damper replaced by ``c_min``.

        A ``c_min`` of 0 is kept as a tiny positive damping (the seat
        parameters must be positive); the difference is far below any other
        effect.
        """
        return seat.replace(cs=max(self.c_min_ns_per_m, 1e-9))

