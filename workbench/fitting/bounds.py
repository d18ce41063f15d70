"""Physiological bounds for the fitted parameters, with their reasoning.

Masses.  The paper takes the seat-supported mass as 73.6 % of a 75 kg body,
55.2 kg (section 4); the fit holds the five masses to that total exactly and
bounds each one from segment mass fractions.  De Leva (1996, J. Biomech. 29,
1223-1230, adjusting Zatsiorsky-Seluyanov's data; male values) gives head and
neck 6.94 %, trunk 43.46 %, one upper arm 2.71 %, forearm 1.62 %, hand 0.61 %
of body mass; Dempster (1955) gives head and neck 8.1 %.  For 75 kg:

- m5, head and neck: 5.2 kg (de Leva) to 6.1 kg (Dempster); bounds 4.0-7.0 kg.
- m3, arms: both arms 9.9 % = 7.4 kg, but resting hands and forearms are partly
  carried by the thighs or a steering wheel; bounds 4.0-10.0 kg.
- m4, upper torso (thorax and shoulder girdle, upper half of the trunk's
  32.6 kg with the spine's share): bounds 12.0-26.0 kg.
- m2, viscera (abdominal contents, the part of the trunk free to move against
  it): bounds 4.0-14.0 kg.
- m1, lower torso (pelvis, buttocks and the thigh mass supported by the seat):
  whatever the total leaves; bounds 6.0-20.0 kg.

Springs and dampers.  Lumped seated-human models reviewed by Liang & Chiang
(2006, Int. J. Ind. Ergon. 36, 869-890) use stiffnesses from about 1e3 to
3e5 N/m and dampings from about 1e1 to 5e3 N*s/m; the paper's Table 3 lies in
that range (k5 = 2.9e5 N/m, c41 = 4.0e3 N*s/m).  The bounds below are that
range widened by a factor of about 2 at each end, so they rule out only the
unphysical (a spine stiffer than bone, a negative or vanishing element):
stiffness 5e2-6e5 N/m, damping 5-1e4 N*s/m.

Two springs carry body weight, and their static deflection bounds them from
below (the fit is otherwise free to route the load elsewhere: without these
bounds it found an equally good fit with a spine of 580 N/m):

- k1, buttock tissue under the whole seated mass: seated buttock tissue
  compresses by a few centimetres; at most 4 cm under 55.2 kg * g gives
  k1 >= 55.2 * 9.81 / 0.04 = 1.35e4 N/m.
- k41, the spine under the upper body (arms, upper torso, head: about 30 kg):
  at most 1.5 cm of sag gives k41 >= 30 * 9.81 / 0.015 = 2e4 N/m (lumbar
  motion segments are far stiffer, ~1e6 N/m each; the lumped spine also
  stands for the soft tissue around it).  Its damper gets a floor of
  100 N*s/m: a damping ratio of 0.05 of 30 kg on 2e4 N/m is 77 N*s/m.

Fore-and-aft.  ``ln``, shoulder (C7/T1) to the head's centre of gravity, is
about 0.15-0.25 m for adults (the paper uses 0.19 m); bounds 0.10-0.30 m.  The
neck's rotational stiffness must exceed the gravity term m5 g ln for the head
to stand: that is 10.4 N*m/rad for Table 3 and at most 20.6 N*m/rad inside the
mass and length bounds, so the lower bound 25 N*m/rad keeps every set inside
the bounds stable; upper bound 5000 N*m/rad; rotational damping
0.5-300 N*m*s/rad.  The backrest and seat-pan contact springs and dampers use the
translational ranges above.
"""

from __future__ import annotations

__all__ = [
    "TOTAL_MASS_KG",
    "MASS_BOUNDS_KG",
    "STIFFNESS_BOUNDS_N_PER_M",
    "DAMPING_BOUNDS_NS_PER_M",
    "BOUNDS",
    "parameters_on_bounds",
]

#: Seat-supported body mass: 73.6 % of 75 kg (paper, section 4).
TOTAL_MASS_KG = 0.736 * 75.0

MASS_BOUNDS_KG = {
    "m1": (6.0, 20.0),
    "m2": (4.0, 14.0),
    "m3": (4.0, 10.0),
    "m4": (12.0, 26.0),
    "m5": (4.0, 7.0),
}
STIFFNESS_BOUNDS_N_PER_M = (5.0e2, 6.0e5)
DAMPING_BOUNDS_NS_PER_M = (5.0, 1.0e4)

#: Symbol -> (lower, upper), SI units.
BOUNDS: dict[str, tuple[float, float]] = {
    **MASS_BOUNDS_KG,
    **{c: DAMPING_BOUNDS_NS_PER_M for c in ("c1", "c2", "c3", "c4", "c5", "cb", "cp", "cu")},
    **{k: STIFFNESS_BOUNDS_N_PER_M for k in ("k2", "k3", "k4", "k5", "kb", "kp", "ku")},
    # Load-bearing elements (see the module docstring).
    "k1": (1.35e4, STIFFNESS_BOUNDS_N_PER_M[1]),
    "k41": (2.0e4, STIFFNESS_BOUNDS_N_PER_M[1]),
    "c41": (100.0, DAMPING_BOUNDS_NS_PER_M[1]),
    "ct": (0.5, 300.0),
    "kt": (25.0, 5000.0),
    "ln": (0.10, 0.30),
}


def parameters_on_bounds(params, tolerance: float = 0.005) -> tuple[str, ...]:
    """Symbols of ``params`` within ``tolerance`` (relative) of, or outside, a bound.

    Symbols without a bound (none at present) are skipped.
    """
    near = []
    for name, value in params.as_dict().items():
        if name not in BOUNDS:
            continue
        lo, hi = BOUNDS[name]
        if value <= lo * (1.0 + tolerance) or value >= hi / (1.0 + tolerance):
            near.append(name)
    return tuple(near)
