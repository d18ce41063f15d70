"""From a study's seat section to design contexts and plants.

The seat, actuator and limits come from the study's ``[seat]`` table or from a
rig description (:func:`workbench.rig.description.load_rig`), whose seat,
actuator and controller rate then win.  A :class:`StudySetup` builds the
:class:`~workbench.seat.design_context.DesignContext` a controller is designed
on and the plant a case runs on (the design context's plant for a Gan, Hillis
& Darling occupant, :mod:`workbench.study.wan_schimmels_plant` for a Wan &
Schimmels one), both without the actuator's Padé approximant: the simulator
applies the actuator's delay exactly.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from workbench.errors import InputError
from workbench.rig.description import load_rig
from workbench.seat.actuator import Actuator, DelayedActuator, FirstOrderActuator, IdealActuator
from workbench.seat.design_context import DesignContext
from workbench.seat.semi_active import SemiActiveDamper
from workbench.seat.suspension import RIGID, ForeAftSeatParameters, VerticalSeatParameters
from workbench.simulation.settings import SimulationSettings
from workbench.study.wan_schimmels_plant import wan_schimmels_vertical_plant

__all__ = [
    "StudySetup",
    "study_setup",
]

_ACTUATORS = {"ideal": IdealActuator, "first_order": FirstOrderActuator, "delayed": DelayedActuator}


@dataclass(frozen=True)
class StudySetup:
    """Seat, actuator, limits and rate shared by every case of a study."""

    axis: str
    """``"vertical"`` or ``"fore-aft"``."""
    seat: object
    """``VerticalSeatParameters`` or ``ForeAftSeatParameters``."""
    actuator: Actuator
    """The actuator model."""
    force_limit_n: float
    """Actuator force limit, N."""
    stroke_limit_m: float
    """Stroke limit, m."""
    controller_rate_hz: float
    """Controller and simulation rate, Hz."""
    rig: str | None = None
    """The rig description used, if any."""
    seed: int = 1
    """The study's seed (the truths' sensor errors are drawn from it and the case)."""
    semi_active: SemiActiveDamper | None = None
    """The seat's controllable damper, or None: semi-active families run on it (the seat's
    spring and frame with the damper in place of ``cs``, no actuator)."""

    def context(self, occupant, input_spec, *, semi: bool = False, actuator: Actuator | None = None) -> DesignContext:
        """The design context of a Gan, Hillis & Darling occupant on one input.

        Parameters
        ----------
        occupant : Occupant
        input_spec : InputSpec
        semi : bool
            The semi-active seat (the context carries :attr:`semi_active`), else
            the seat with its fixed damper and the actuator.
        actuator : Actuator, optional
            In place of the study's (a truth's linear part: :func:`workbench.study.truths.design_actuator`).

        Returns
        -------
        DesignContext
        """
        actuator = self.actuator if actuator is None else actuator
        return DesignContext(axis=self.axis, human=occupant.parameters, seat=self.seat, actuator=actuator,
                             input_name=input_spec.design_class, input_level=input_spec.level,
                             force_limit_n=self.force_limit_n, stroke_limit_m=self.stroke_limit_m,
                             controller_rate_hz=self.controller_rate_hz,
                             semi_active=self._damper(semi))

    def _damper(self, semi: bool) -> SemiActiveDamper | None:
        if semi and self.semi_active is None:
            raise InputError("study: a semi-active case needs [seat] semi_active")
        return self.semi_active if semi else None

    def plant(self, occupant, input_spec, *, semi: bool = False, pade: bool = False,
              actuator: Actuator | None = None):
        """The plant a case runs on, for a Gan, Hillis & Darling occupant or a Wan & Schimmels one.

        With ``semi`` the semi-active seat's linear part (its damper at ``c_min``).  ``pade``: the
        actuator delay's Padé approximant (off by default: the simulator applies the delay; on for a
        loop's margins).  ``actuator`` in place of the study's, as in :meth:`context`.
        """
        if occupant.model == "wan_schimmels":
            if semi:
                raise InputError(f"occupant '{occupant.name}': a semi-active seat needs a Gan, Hillis & Darling "
                                 f"occupant (the semi-active design context)")
            return wan_schimmels_vertical_plant(occupant.parameters, self.seat,
                                                self.actuator if actuator is None else actuator, pade=pade)
        return self.context(occupant, input_spec, semi=semi, actuator=actuator).plant(pade=pade)

    def settings(self, *, semi: bool = False) -> SimulationSettings:
        """Simulator settings: the controller rate and the actuator's exact delay (none for the damper)."""
        delay = 0.0 if semi else float(getattr(self.actuator, "delay_s", 0.0))
        return SimulationSettings(controller_rate_hz=self.controller_rate_hz, actuator_delay_s=delay)

    def weighting(self) -> tuple[str, str]:
        """ISO 2631-1 weighting and axis letter: ``("Wk", "z")`` or ``("Wd", "x")``."""
        return axis_weighting(self.axis)


def axis_weighting(axis: str) -> tuple[str, str]:
    """A study axis's ISO 2631-1 weighting and axis letter: ``("Wk", "z")`` (vertical) or ``("Wd", "x")``.

    Parameters
    ----------
    axis : str
        ``"vertical"`` or ``"fore-aft"``.

    Returns
    -------
    tuple of str
    """
    return ("Wk", "z") if axis == "vertical" else ("Wd", "x")


def _build(where: str, cls, values: dict):
    try:
        return cls(**values)
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None
    except TypeError as exc:  # an unexpected keyword
        raise InputError(f"{where}: {exc}") from None


def study_setup(spec) -> StudySetup:
    """The seat, actuator, limits and rate of a study.

    Parameters
    ----------
    spec : StudySpec

    Returns
    -------
    StudySetup

    Raises
    ------
    InputError
        A missing or bad rig description, a rig on the other axis or with a
        cushion, bad seat or actuator values.
    """
    s = spec.seat
    where = f"{spec.path}: [seat]"
    if s.rig is not None:
        rig_path = Path(s.rig)
        rig_path = rig_path if rig_path.is_absolute() else spec.folder / rig_path
        if not rig_path.is_file():
            raise InputError(f"{where} rig description {rig_path} not found")
        rig = load_rig(rig_path)
        if rig.axis != spec.axis:
            raise InputError(f"{where} rig {rig_path} is a {rig.axis} rig, the study is {spec.axis}")
        if rig.cushion is not None:
            raise InputError(f"{where} rig {rig_path} has a cushion; studies model the seat frame only")
        if isinstance(rig.seat, str) and rig.seat == RIGID:
            raise InputError(f"{where} rig {rig_path} has no suspension ([seat] table); a study needs one")
        seat, actuator, rate = rig.seat, rig.actuator, rig.controller_rate_hz
        semi_active = s.semi_active or rig.semi_active  # the study's own damper wins
        if s.stroke_limit_m is not None:
            seat = seat.replace(stroke_limit_m=s.stroke_limit_m)
    else:
        cls = VerticalSeatParameters if spec.axis == "vertical" else ForeAftSeatParameters
        seat = _build(where, cls, s.seat)
        act = dict(s.actuator)
        model = act.pop("model", "ideal")
        actuator = _build(f"{spec.path}: [seat.actuator]", _ACTUATORS[model], act)
        rate = spec.controller_rate_hz
        semi_active = s.semi_active
    return StudySetup(axis=spec.axis, seat=seat, actuator=actuator, force_limit_n=s.force_limit_n,
                      stroke_limit_m=float(seat.stroke_limit_m), controller_rate_hz=float(rate),
                      rig=None if s.rig is None else str(s.rig), seed=int(spec.seed), semi_active=semi_active)
