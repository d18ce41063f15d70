"""A 4-state stand-in seat plant with the coupled plant's signal contract.

A seat frame (mass ``m_s``) on a suspension spring and damper to the floor and
an occupant lumped into one mass ``m_h`` on the cushion, in coordinates
relative to the floor (the floor acceleration enters as an inertial force).
Small enough for closed-form checks of the simulation engine; the project's
real plant is :func:`workbench.seat.coupling.coupled_vertical_plant`.
"""

from __future__ import annotations

import control
import numpy as np

SEAT_PARAMS = dict(
    m_s=20.0,      # seat frame, kg
    m_h=80.0,      # lumped occupant, kg
    k_s=8.9e3,     # suspension spring, N/m (~1.5 Hz with 100 kg)
    c_s=380.0,     # suspension damper, N s/m (~20 % damping)
    k_c=7.9e4,     # cushion stiffness, N/m (~5 Hz occupant on cushion)
    c_c=1.5e3,     # cushion damping, N s/m
)


def seat_plant(**overrides) -> control.StateSpace:
    """Return the 4-state stand-in plant.

    States ``q_s, v_s, q_h, v_h`` (frame and occupant relative to the floor);
    inputs ``floor_acc`` (m/s^2) and ``force`` (N, up on the frame); outputs
    ``head_acc``, ``seat_acc`` (absolute, m/s^2), ``stroke`` (m),
    ``stroke_vel`` (m/s), ``body_force`` (N, cushion on occupant) and
    ``stroke_acc`` (relative, m/s^2; it has a floor feedthrough, which the
    contract outputs happen not to have).
    """
    p = {**SEAT_PARAMS, **overrides}
    ms, mh, ks, cs, kc, cc = (p[k] for k in ("m_s", "m_h", "k_s", "c_s", "k_c", "c_c"))
    # Relative accelerations: q_s'' = (-ks qs - cs vs + kc (qh - qs) + cc (vh - vs) + F) / ms - a0
    a = np.array([
        [0, 1, 0, 0],
        [(-ks - kc) / ms, (-cs - cc) / ms, kc / ms, cc / ms],
        [0, 0, 0, 1],
        [kc / mh, cc / mh, -kc / mh, -cc / mh],
    ])
    b = np.array([[0, 0], [-1, 1 / ms], [0, 0], [-1, 0]])
    # Absolute accelerations = relative + a0: the -1 floor column cancels.
    seat_acc_c, head_acc_c = a[1], a[3]
    body_force_c = mh * a[3]
    c = np.vstack([
        head_acc_c,
        seat_acc_c,
        [1, 0, 0, 0],
        [0, 1, 0, 0],
        body_force_c,
        a[1],
    ])
    d = np.array([
        [0, 0],
        [0, 1 / ms],
        [0, 0],
        [0, 0],
        [0, 0],
        [-1, 1 / ms],
    ])
    return control.ss(a, b, c, d, inputs=["floor_acc", "force"],
                      outputs=["head_acc", "seat_acc", "stroke", "stroke_vel", "body_force", "stroke_acc"],
                      states=["q_s", "v_s", "q_h", "v_h"], name="standin_seat")
