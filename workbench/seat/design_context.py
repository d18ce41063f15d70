"""What a controller is designed for: one seat, occupant, actuator, input and limits.

A :class:`DesignContext` is the hand-over between the workbench and the
controller families (``controllers/``, reached through
:mod:`workbench.plugins`): the workbench knows the seat, the occupant, the
input class and the limits; a family's factory turns them into a controller.
It holds parameters, not a plant, so a family can rebuild the plant in the form
it needs (with or without the actuator's Padé delay, a perturbed occupant).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import control
import numpy as np

from workbench.defaults import AXES
from workbench.errors import InputError
from workbench.iso.excitation import iso7096_psd
from workbench.seat.actuator import Actuator, IdealActuator
from workbench.seat.coupling import coupled_fore_aft_plant, coupled_vertical_plant, resolve_human
from workbench.seat.semi_active import SemiActiveDamper
from workbench.seat.suspension import ForeAftSeatParameters, VerticalSeatParameters
from workbench.validation import positive_number

__all__ = [
    "AXES",
    "DesignContext",
]


@dataclass(frozen=True)
class DesignContext:
    """Everything a controller family needs to design one controller.

    Parameters are validated on construction; a bad value raises
    :class:`~workbench.errors.InputError` naming the field.
    """

    axis: str = "vertical"
    """``"vertical"`` (Wk on head acceleration) or ``"fore-aft"`` (Wd)."""
    human: object = None
    """Occupant parameters (``VerticalParameters`` / ``ForeAftParameters``), a preset
    name (``"paper"``, ``"default"``), a parameter file, or ``None`` for the
    project's fitted set."""
    seat: object = None
    """``VerticalSeatParameters`` / ``ForeAftSeatParameters``; ``None`` for the defaults."""
    actuator: Actuator = field(default_factory=IdealActuator)
    """The actuator model between force command and delivered force."""
    input_name: str = "EM1"
    """The ISO 7096 input class the disturbance model is built for (``"EM1"`` ... ``"EM9"``)."""
    input_level: float = 1.0
    """Scale on the class's acceleration (1.0 = the class as tabulated)."""
    force_limit_n: float = 1000.0
    """Actuator force limit |F| <= force_limit_n, N."""
    stroke_limit_m: float | None = None
    """Stroke limit |stroke| <= stroke_limit_m, m; ``None`` takes the seat's own."""
    controller_rate_hz: float = 100.0
    """Rate the controller is designed to run at, Hz."""
    sensor_noise: tuple[tuple[str, float], ...] = ()
    """Noise of what the controller reads on the seat it is designed for, as ``(measurement, std)``
    pairs in SI (``floor_acc``, ``seat_acc`` m/s^2, ``stroke`` m); empty: the family's own
    assumptions.  A family that models sensor noise takes these where they exceed its defaults
    (its defaults carry margins for model error)."""
    semi_active: SemiActiveDamper | None = None
    """The seat's controllable damper (vertical axis only), or ``None``.  Semi-active families
    need it and active families refuse it; with it, :meth:`plant` is the seat's linear part
    (its damper at ``c_min``, an ideal actuator) and the ``force`` input carries the
    controllable part of the damper force (:meth:`SemiActiveDamper.extra_force_n`)."""

    def __post_init__(self):
        if self.axis not in AXES:
            raise InputError(f"design context: axis must be one of {', '.join(AXES)}, got {self.axis!r}")
        seat_cls = VerticalSeatParameters if self.axis == "vertical" else ForeAftSeatParameters
        if self.seat is None:
            object.__setattr__(self, "seat", seat_cls())
        elif not isinstance(self.seat, seat_cls):
            raise InputError(f"design context: seat must be {seat_cls.__name__} for axis {self.axis}")
        object.__setattr__(self, "human", resolve_human(self.human, "vertical" if self.axis == "vertical" else "fore_aft"))
        if not isinstance(self.actuator, Actuator):
            raise InputError("design context: actuator must be an Actuator (workbench.seat.actuator)")
        object.__setattr__(self, "input_level", positive_number("design context", "input_level", self.input_level))
        object.__setattr__(self, "force_limit_n", positive_number("design context", "force_limit_n", self.force_limit_n))
        object.__setattr__(self, "controller_rate_hz", positive_number("design context", "controller_rate_hz", self.controller_rate_hz))
        if self.stroke_limit_m is None:
            object.__setattr__(self, "stroke_limit_m", float(self.seat.stroke_limit_m))
        object.__setattr__(self, "stroke_limit_m", positive_number("design context", "stroke_limit_m", self.stroke_limit_m))
        iso7096_psd(self.input_name, np.array([1.0]))  # names the class if it is unknown
        if self.semi_active is not None:
            if not isinstance(self.semi_active, SemiActiveDamper):
                raise InputError("design context: semi_active must be a SemiActiveDamper (workbench.seat.semi_active)")
            if self.axis != "vertical":
                raise InputError(f"design context: a semi-active damper is modelled on the vertical axis only, "
                                 f"got axis {self.axis!r}")

    def plant(self, *, pade: bool = True) -> control.StateSpace:
        """The coupled seat-occupant-actuator plant (inputs ``floor_acc``, ``force``).

        Parameters
        ----------
        pade : bool
            Include the actuator delay's Padé approximant (``False`` when the
            simulator applies the exact delay).

        Returns
        -------
        control.LinearICSystem
        """
        build = coupled_vertical_plant if self.axis == "vertical" else coupled_fore_aft_plant
        if self.semi_active is not None:
            # The damper is the actuator: no lag or delay of a force actuator in front of it.
            return build(self.human, self.semi_active.linear_seat(self.seat), IdealActuator(), pade=pade)
        return build(self.human, self.seat, self.actuator, pade=pade)

    def input_psd(self, frequency_hz) -> np.ndarray:
        """One-sided floor-acceleration PSD of the input, (m/s²)²/Hz.

        Parameters
        ----------
        frequency_hz : array_like

        Returns
        -------
        ndarray
        """
        return self.input_level ** 2 * iso7096_psd(self.input_name, frequency_hz)
