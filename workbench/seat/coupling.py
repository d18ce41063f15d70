"""Coupled seat-human plants: seat, actuator and human joined with ``control.interconnect``.

The three parts are separate named-signal systems (:mod:`workbench.seat.suspension`,
:mod:`workbench.seat.actuator`, :mod:`workbench.human.vertical` /
:mod:`workbench.human.fore_aft`) connected by signal name::

    force --> [actuator] --actuator_force--> [seat] --seat_disp, seat_vel--> [human]
                                               ^                                |
                                               +-------- body_force -----------+
    floor_acc --> seat and human (each mass's inertial load in floor coordinates)

Signals of the coupled plant (the simulation engine and the controllers rely on
these names):

Inputs
    ``floor_acc`` (m/s^2) and ``force`` (N, the actuator command, positive
    pushing the frame up / forward).  The displacement variant
    (``input="displacement"``) has ``floor_disp`` (m), ``floor_vel`` (m/s) and
    ``force``; see below.
Outputs
    ``head_acc`` (absolute, m/s^2), ``seat_acc`` (frame, absolute, m/s^2),
    vertical only ``pan_acc`` (seat surface, absolute; equals ``seat_acc`` without
    a cushion), ``stroke`` (frame minus floor, m), ``stroke_vel`` (m/s),
    ``body_force`` (N, the force the seat applies to the body), and the human's
    coordinates relative to the floor: ``z1..z5`` (m, vertical) or ``x1`` (m) and
    ``theta`` (rad, fore-and-aft).  ``actuator_force`` is internal (actuator to
    seat) and not an output: :mod:`workbench.simulation.simulator` reserves that name for
    its own channel.

Acceleration variant (default): every coordinate is measured from the floor, so
the stroke is a state and the plant has no floor double integrator; the passive
plant is asymptotically stable.

Displacement variant: the seat and the human are written in absolute
coordinates.  It needs the floor velocity as well as the displacement: the
suspension damper's force ``cs (floor_vel - frame_vel)`` makes the map from floor
displacement to the frame's acceleration improper, so no state space driven by
``floor_disp`` alone can output ``seat_acc``.  For a floor motion of complex
amplitude X the two variants agree: ``H_disp(jw) + jw H_vel(jw) = -w^2 H_acc(jw)``
for every output.  The rigid-seat displacement plant lacks ``seat_acc`` and
``pan_acc`` (they would be the floor acceleration itself).

State labels are python-control's ``<system>_<state>``: ``seat_frame_disp``,
``seat_frame_vel`` (the stroke and its rate in the acceleration variant),
``seat_pan_disp``/``seat_pan_vel`` with a cushion, ``human_z1`` ...
``human_z5_vel`` (or ``human_x1``, ``human_theta``, ...), ``actuator_act_x0`` ...
"""

from __future__ import annotations

import os

import control
import numpy as np

from workbench.seat.actuator import Actuator, IdealActuator
from workbench.errors import InputError
from workbench.human.fore_aft import fore_aft_state_space, neck_stiffness
from workbench.human.vertical import vertical_state_space
from workbench.human.parameter_files import resolve_parameter_file
from workbench.human.parameters import ForeAftParameters, VerticalParameters
from workbench.seat.suspension import RIGID, CushionParameters, fore_aft_seat_system, rigid_seat_system, vertical_seat_system

__all__ = [
    "INPUT_FORMS",
    "VERTICAL_OUTPUTS",
    "FORE_AFT_OUTPUTS",
    "resolve_human",
    "coupled_vertical_plant",
    "coupled_fore_aft_plant",
    "rigid_vertical_plant",
    "rigid_fore_aft_plant",
]

#: Accepted values of the ``input`` argument.
INPUT_FORMS: tuple[str, ...] = ("acceleration", "displacement")

#: Outputs of the vertical plant, in order.
VERTICAL_OUTPUTS: tuple[str, ...] = ("head_acc", "seat_acc", "pan_acc", "stroke", "stroke_vel", "body_force",
                                     "z1", "z2", "z3", "z4", "z5")
#: Outputs of the fore-and-aft plant, in order.
FORE_AFT_OUTPUTS: tuple[str, ...] = ("head_acc", "seat_acc", "stroke", "stroke_vel", "body_force",
                                     "x1", "theta")


def resolve_human(human, axis: str):
    """The human parameter set for ``axis`` from an object, a parameter-file spec or ``None``.

    Parameters
    ----------
    human : VerticalParameters, ForeAftParameters, str, path or None
        ``None`` means ``"default"``, the project's fitted set
        (``data/workbench_fitted.toml``); ``"paper"`` is Table 3; any other string
        or path is a parameter file.
    axis : {'vertical', 'fore_aft'}

    Returns
    -------
    VerticalParameters or ForeAftParameters

    Raises
    ------
    InputError
        Wrong type, or the file cannot be read or lacks the section.
    """
    cls = VerticalParameters if axis == "vertical" else ForeAftParameters
    if human is None:
        human = "default"
    if isinstance(human, cls):
        return human
    if isinstance(human, (str, os.PathLike)):
        return resolve_parameter_file(human).require(axis)
    raise InputError(f"{axis} human: expected {cls.__name__}, a parameter-file name or path, "
                     f"got {type(human).__name__}")


def _check_input(input: str) -> str:
    if input not in INPUT_FORMS:
        raise InputError(f"coupled plant: input must be one of {', '.join(INPUT_FORMS)}, got {input!r}")
    return input


def _actuator_system(actuator, pade: bool) -> control.StateSpace:
    actuator = IdealActuator() if actuator is None else actuator
    if not isinstance(actuator, Actuator):
        raise InputError(f"coupled plant: actuator must be an Actuator (IdealActuator, FirstOrderActuator, "
                         f"DelayedActuator), got {type(actuator).__name__}")
    return actuator.system(pade=pade, name="actuator")


def _to_floor_block(names: list[str]) -> control.StateSpace:
    """Static block: absolute displacements ``<n>_abs`` minus ``floor_disp`` -> ``<n>``."""
    k = len(names)
    D = np.hstack([np.eye(k), -np.ones((k, 1))])
    return control.ss(np.zeros((0, 0)), np.zeros((0, k + 1)), np.zeros((k, 0)), D,
                      inputs=[f"{n}_abs" for n in names] + ["floor_disp"], outputs=names, name="to_floor")


def _couple(seat_sys, human_sys, actuator_sys, input: str, translation_names: list[str],
            outputs: tuple[str, ...], name: str) -> control.LinearICSystem:
    systems = [actuator_sys, seat_sys, human_sys]
    if input == "acceleration":
        inputs = ["floor_acc", "force"]
    else:
        inputs = ["floor_disp", "floor_vel", "force"]
        # The human's absolute translations are re-expressed from the floor, so both
        # variants output the same quantities.
        human_sys = human_sys.copy()
        human_sys.update_names(outputs=[f"{o}_abs" if o in translation_names else o
                                        for o in human_sys.output_labels], name="human")
        systems = [actuator_sys, seat_sys, human_sys, _to_floor_block(translation_names)]
        available = set(seat_sys.output_labels) | set(human_sys.output_labels) | set(translation_names)
        outputs = tuple(o for o in outputs if o in available)
    return control.interconnect(systems, inputs=inputs, outputs=list(outputs), name=name)


def coupled_vertical_plant(human=None, seat=None, actuator=None, input: str = "acceleration", *,
                           cushion: CushionParameters | None = None, pade: bool = True,
                           name: str = "vertical_plant") -> control.LinearICSystem:
    """The vertical seat, actuator and 5-DOF human, interconnected.

    Parameters
    ----------
    human : VerticalParameters, str, path or None
        The human model; ``None`` is the project's fitted set (see :func:`resolve_human`).
    seat : VerticalSeatParameters, ``"rigid"`` or None
        ``None`` is ``VerticalSeatParameters()``; ``"rigid"`` fixes the frame to the
        floor (the actuator then has no effect).
    actuator : Actuator, optional
        Defaults to :class:`~workbench.seat.actuator.IdealActuator`.
    input : {'acceleration', 'displacement'}
        Floor input: ``floor_acc``, or ``floor_disp`` with ``floor_vel`` (module docstring).
    cushion : CushionParameters, optional
        Cushion and pan between frame and body (suspended seat only).
    pade : bool
        Include the actuator delay's Padé approximant (``False`` for a simulator
        that applies the exact delay itself).
    name : str

    Returns
    -------
    control.LinearICSystem
        Inputs ``floor_acc, force`` (or ``floor_disp, floor_vel, force``);
        outputs :data:`VERTICAL_OUTPUTS`.
    """
    input = _check_input(input)
    params = resolve_human(human, "vertical")
    form = "relative" if input == "acceleration" else "absolute"
    if isinstance(seat, str) and seat == RIGID:
        if cushion is not None:
            raise InputError("coupled vertical plant: a cushion needs a suspended seat, not seat='rigid'")
        seat_sys = rigid_seat_system(form=form, name="seat")
    else:
        seat_sys = vertical_seat_system(seat, cushion, form=form, name="seat")
    human_sys = vertical_state_space(params, input_form="relative" if form == "relative" else "motion",
                                     name="human")
    return _couple(seat_sys, human_sys, _actuator_system(actuator, pade), input,
                   [f"z{i}" for i in range(1, 6)], VERTICAL_OUTPUTS, name)


def coupled_fore_aft_plant(human=None, seat=None, actuator=None, input: str = "acceleration", *,
                           gravity: str = "inverted", pade: bool = True,
                           name: str = "fore_aft_plant") -> control.LinearICSystem:
    """The fore-and-aft isolator (or rigid frame), actuator and 2-DOF human, interconnected.

    Parameters
    ----------
    human : ForeAftParameters, str, path or None
        ``None`` is the project's fitted set.
    seat : ForeAftSeatParameters, ``"rigid"`` or None
        ``None`` is ``ForeAftSeatParameters()`` (an isolator); ``"rigid"``: no
        isolator, the frame and backrest move with the floor.
    actuator : Actuator, optional
    input : {'acceleration', 'displacement'}
    gravity : {'inverted', 'as_printed_eq6', 'none'}
        Head gravity term (see :mod:`workbench.human.fore_aft`).
    pade : bool
    name : str

    Returns
    -------
    control.LinearICSystem
        Outputs :data:`FORE_AFT_OUTPUTS`; ``body_force`` is the backrest force on the body.

    Raises
    ------
    InputError
        If the neck's effective stiffness ``kt -/+ m5 g ln`` is not positive
        (the head would fall over: the model is unstable).
    """
    input = _check_input(input)
    params = resolve_human(human, "fore_aft")
    neck_stiffness(params, gravity=gravity)  # the head must stand
    form = "relative" if input == "acceleration" else "absolute"
    if isinstance(seat, str) and seat == RIGID:
        seat_sys = rigid_seat_system(form=form, axis="fore_aft", name="seat")
    else:
        seat_sys = fore_aft_seat_system(seat, form=form, name="seat")
    human_sys = fore_aft_state_space(params, input_form="relative" if form == "relative" else "motion",
                                     gravity=gravity, name="human")
    return _couple(seat_sys, human_sys, _actuator_system(actuator, pade), input, ["x1"],
                   FORE_AFT_OUTPUTS, name)


def rigid_vertical_plant(human=None, input: str = "acceleration", **kwargs) -> control.LinearICSystem:
    """Reference case: the vertical human on a rigid seat (frame fixed to the floor).

    Same signals as :func:`coupled_vertical_plant`; ``force`` has no effect and
    ``stroke`` is zero.  Keyword arguments go to :func:`coupled_vertical_plant`.
    """
    return coupled_vertical_plant(human, RIGID, None, input, name=kwargs.pop("name", "rigid_vertical_plant"),
                                  **kwargs)


def rigid_fore_aft_plant(human=None, input: str = "acceleration", **kwargs) -> control.LinearICSystem:
    """Reference case: the fore-and-aft human against a rigid backrest (no isolator)."""
    return coupled_fore_aft_plant(human, RIGID, None, input, name=kwargs.pop("name", "rigid_fore_aft_plant"),
                                  **kwargs)
