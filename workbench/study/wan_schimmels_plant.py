"""The vertical seat, actuator and the 4-DOF Wan & Schimmels occupant, interconnected.

:mod:`workbench.seat.coupling` couples the seat to the Gan, Hillis & Darling
models only; the fit-to-control study also runs controllers on the Wan &
Schimmels (1995) model (:mod:`workbench.human.wan_schimmels`), so its coupled
plant is built here in the same style: the human is a named-signal system in
floor-relative coordinates (inputs ``seat_disp``, ``seat_vel``, ``floor_acc``;
outputs ``head_acc`` absolute, ``body_force`` the seat's force on the pelvis,
and ``z1..z4``), joined to :func:`workbench.seat.suspension.vertical_seat_system`
and the actuator by signal name with ``control.interconnect``.

The plant has the inputs and the outputs the controllers read (``head_acc``,
``seat_acc``, ``pan_acc``, ``stroke``, ``stroke_vel``, ``body_force``) but
fewer states than the 5-DOF plant, so a controller that reads the full plant
state cannot run on it (the simulator says so).
"""

from __future__ import annotations

import control
import numpy as np

from workbench.human.wan_schimmels import WanSchimmelsParameters, wan_schimmels_matrices
from workbench.seat.actuator import Actuator, IdealActuator
from workbench.seat.suspension import RIGID, rigid_seat_system, vertical_seat_system

__all__ = [
    "WAN_SCHIMMELS_OUTPUTS",
    "wan_schimmels_human_system",
    "wan_schimmels_vertical_plant",
]

#: Outputs of the coupled plant, in order.
WAN_SCHIMMELS_OUTPUTS: tuple[str, ...] = ("head_acc", "seat_acc", "pan_acc", "stroke", "stroke_vel",
                                          "body_force", "z1", "z2", "z3", "z4")


def wan_schimmels_human_system(params: WanSchimmelsParameters, name: str = "human") -> control.StateSpace:
    """The 4-DOF occupant driven by the seat's motion relative to the floor.

    With ``q`` the masses' displacements from the floor and ``s`` the seat's:
    ``M q'' + C q' + K q = e1 (k1 s + c1 s') - M 1 a_floor``; the head's
    absolute acceleration is ``q4'' + a_floor`` and the seat's force on the
    pelvis is ``k1 (s - q1) + c1 (s' - q1')``.

    Parameters
    ----------
    params : WanSchimmelsParameters
    name : str

    Returns
    -------
    control.StateSpace
        Inputs ``seat_disp, seat_vel, floor_acc``; outputs ``head_acc,
        body_force, z1..z4``; states ``z1..z4, z1_vel..z4_vel``.
    """
    M, C, K = wan_schimmels_matrices(params)
    n = 4
    Minv = np.linalg.inv(M)
    e1 = np.eye(n)[0]
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    B = np.zeros((2 * n, 3))
    B[n:, 0] = Minv @ (params.k1 * e1)
    B[n:, 1] = Minv @ (params.c1 * e1)
    B[n:, 2] = -1.0
    head_c = A[n + 3]
    head_d = B[n + 3].copy()
    head_d[2] += 1.0  # absolute = relative + floor
    force_c = np.zeros(2 * n)
    force_c[0], force_c[n] = -params.k1, -params.c1
    force_d = np.array([params.k1, params.c1, 0.0])
    Cy = np.vstack([head_c, force_c, np.eye(2 * n)[:n]])
    Dy = np.vstack([head_d, force_d, np.zeros((n, 3))])
    return control.ss(A, B, Cy, Dy, inputs=["seat_disp", "seat_vel", "floor_acc"],
                      outputs=["head_acc", "body_force", "z1", "z2", "z3", "z4"],
                      states=[f"z{i}" for i in range(1, 5)] + [f"z{i}_vel" for i in range(1, 5)], name=name)


def wan_schimmels_vertical_plant(params: WanSchimmelsParameters, seat=None, actuator: Actuator | None = None, *,
                                 pade: bool = True, name: str = "wan_schimmels_plant") -> control.LinearICSystem:
    """The vertical seat (or a rigid frame), actuator and Wan & Schimmels occupant.

    Parameters
    ----------
    params : WanSchimmelsParameters
    seat : VerticalSeatParameters, ``"rigid"`` or None
        ``None`` is ``VerticalSeatParameters()``.
    actuator : Actuator, optional
        Defaults to the ideal actuator.
    pade : bool
        Include the actuator delay's Padé approximant.
    name : str

    Returns
    -------
    control.LinearICSystem
        Inputs ``floor_acc, force``; outputs :data:`WAN_SCHIMMELS_OUTPUTS`.
    """
    if isinstance(seat, str) and seat == RIGID:
        seat_sys = rigid_seat_system(form="relative", name="seat")
    else:
        seat_sys = vertical_seat_system(seat, form="relative", name="seat")
    act = (actuator or IdealActuator()).system(pade=pade, name="actuator")
    human = wan_schimmels_human_system(params)
    return control.interconnect([act, seat_sys, human], inputs=["floor_acc", "force"],
                                outputs=list(WAN_SCHIMMELS_OUTPUTS), name=name)
