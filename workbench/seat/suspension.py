"""Seat plants: the suspension between the vehicle floor and the seated human.

Vertical (z)::

    floor --[ks, cs, actuator F]-- seat frame ms --[optional cushion kc, cc]-- seat pan mp
                                                                       \\-- human (k1, c1 on the lower torso)

The actuator force ``F`` acts in parallel with the spring and damper, positive
pushing the frame up (its reaction goes into the floor, whose motion is
prescribed).  Without a cushion the human's ``k1, c1`` sit directly on the
frame, whose displacement is the paper's z0; with a cushion they sit on the pan.

Fore-and-aft (x)::

    floor --[optional isolator ks, cs, actuator F]-- seat frame with backrest ms -- human (kb, cb)

Without the isolator the frame is rigid on the floor.

Each seat here is a python-control ``StateSpace`` with named signals, coupled to
the human and the actuator in :mod:`workbench.seat.coupling`.  Two coordinate forms:

``'relative'`` (the floor-acceleration plant)
    States are displacements and velocities *relative to the floor*, the stroke
    (frame minus floor) is a state; inputs ``floor_acc`` (m/s^2),
    ``actuator_force`` (N) and ``body_force`` (N, the force the seat applies to the
    body; its reaction acts on the seat).  Every mass carries its inertial load
    ``-m floor_acc``.  No floor double integrator, so the passive plant is
    asymptotically stable.
``'absolute'`` (the floor-displacement plant)
    States are absolute; inputs ``floor_disp`` (m), ``floor_vel`` (m/s),
    ``actuator_force`` and ``body_force``.  The floor velocity is an input
    because the damper force ``cs (floor_vel - frame_vel)`` needs it: the map
    from floor displacement alone to the frame's acceleration is improper
    (it grows like ``cs s / ms``), so no state space with only ``floor_disp``
    as input can output ``seat_acc``.

Outputs, both forms: ``seat_disp``, ``seat_vel`` (the surface the body sits on,
frame or pan; relative to the floor in the relative form, absolute in the other;
these drive the human model), ``seat_acc`` (frame, absolute, m/s^2),
``pan_acc`` (the seat surface, absolute, m/s^2; equals ``seat_acc`` without a
cushion), ``stroke`` (frame minus floor, m) and ``stroke_vel`` (m/s).

Default parameters describe a commercial-vehicle suspension seat; each field's
docstring gives its source or reasoning (see also ``docs/seat.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Mapping

import control
import numpy as np

from workbench.errors import InputError
from workbench.validation import ValidatedParameters, positive_number

__all__ = [
    "SEAT_UNITS",
    "OCCUPANT_MASS_KG",
    "VerticalSeatParameters",
    "CushionParameters",
    "ForeAftSeatParameters",
    "RIGID",
    "SEAT_OUTPUTS",
    "vertical_seat_system",
    "fore_aft_seat_system",
    "rigid_seat_system",
    "seat_matrices",
]

#: Occupant mass carried by the seat pan used to derive the default spring rates, kg.
#: The paper's Table 3 segment masses sum to 53.1 kg; section 4 quotes 55.2 kg
#: (73.6 % of a 75 kg subject, the rest being carried by the feet).  55 kg is used.
OCCUPANT_MASS_KG = 55.0

#: Marker for "no suspension": the frame is rigid on the floor.
RIGID = "rigid"

#: Output names of every seat system, in order.
SEAT_OUTPUTS: tuple[str, ...] = ("seat_disp", "seat_vel", "seat_acc", "pan_acc", "stroke", "stroke_vel")

#: SI unit of every seat, cushion and stroke field.
SEAT_UNITS = {"ms": "kg", "mp": "kg", "ks": "N/m", "kc": "N/m", "cs": "N*s/m", "cc": "N*s/m",
              "stroke_limit_m": "m"}


def _check_positive(owner: str, name: str, value) -> float:
    return positive_number(owner, name, value, SEAT_UNITS.get(name, ""))


class _Validated(ValidatedParameters):
    """The seat parameter dataclasses: the shared validated base with the seat units."""

    UNITS: ClassVar[Mapping[str, str]] = SEAT_UNITS


def _spring_for(total_mass_kg: float, natural_frequency_hz: float) -> float:
    return total_mass_kg * (2.0 * math.pi * natural_frequency_hz) ** 2


def _damper_for(total_mass_kg: float, stiffness: float, damping_ratio: float) -> float:
    return 2.0 * damping_ratio * math.sqrt(stiffness * total_mass_kg)


# Default derivation, vertical: frame 20 kg + occupant 55 kg = 75 kg suspended,
# natural frequency 1.5 Hz, damping ratio 0.3.
_V_MS = 20.0
_V_KS = round(_spring_for(_V_MS + OCCUPANT_MASS_KG, 1.5), 1)          # 6662.0 N/m
_V_CS = round(_damper_for(_V_MS + OCCUPANT_MASS_KG, _V_KS, 0.3), 1)   # 424.1 N*s/m
# Cushion: pan 2 kg, 4 Hz with occupant and pan, damping ratio 0.2.
_C_MP = 2.0
_C_KC = round(_spring_for(OCCUPANT_MASS_KG + _C_MP, 4.0), 1)
_C_CC = round(_damper_for(OCCUPANT_MASS_KG + _C_MP, _C_KC, 0.2), 1)


@dataclass(frozen=True)
class VerticalSeatParameters(_Validated):
    """Vertical seat suspension: frame mass, spring, damper and stroke limit (SI).

    The defaults describe a typical commercial-vehicle (truck, earth-moving
    machine) suspension seat.  Use :meth:`from_natural_frequency` to build a
    seat from a natural frequency and damping ratio instead.
    """

    ms: float = _V_MS
    """Seat frame (suspended) mass, kg.  Default 20 kg: the issue's range for the
    moving part of a mechanical suspension seat (top frame, cushion and backrest,
    upper scissor arms) is 15-25 kg; the middle is taken."""
    ks: float = _V_KS
    """Suspension stiffness, N/m.  Default 6662.0 N/m: chosen so that the natural
    frequency with the occupant, sqrt(ks / (ms + 55 kg)) / 2 pi, is 1.5 Hz, the
    middle of the issue's 1.2-2 Hz range.  Reasoning: a suspension seat is tuned
    well below the ~4 Hz resonance of cushion-only seats and the 4-6 Hz
    whole-body resonance so that it isolates from about sqrt(2) * 1.5 = 2.1 Hz
    up.  Sources consulted: Qiu (2017), "Dynamic characteristics of a suspension
    seat determined in laboratory study", J. Ergonomics 7(6) (ISO 7096 tests of
    a grader seat; the suspension's response depends on excitation magnitude);
    a 2024 J. Low Freq. Noise Vib. Active Control paper
    (doi:10.1177/14613484241279542) states that typical passive off-road seats
    do not attenuate below about 1.13 Hz, i.e. a natural frequency near 0.8 Hz
    for its seat, softer than this default; the value is a design choice within
    the issue's range, not a measured seat."""
    cs: float = _V_CS
    """Suspension damping, N*s/m.  Default 424.1 N*s/m: damping ratio 0.3 on the
    suspended mass ms + 55 kg (reasoning: a 1-DOF isolator with zeta = 0.3 has a
    resonance transmissibility of 1.99, at the limit of 2 usually quoted
    for the ISO 7096 damping test; not checked against the standard's text)."""
    stroke_limit_m: float = 0.05
    """Half the usable suspension travel (frame to floor, from mid-ride to either
    end stop), m.  Default 0.05 m (+/-50 mm): mechanical suspension seats have
    about 100 mm total travel; an active seat-suspension prototype for cars was
    specified with +/-40 mm (Machines 14(3):288, 2026, "Design and experimental
    identification of an active seat suspension mechatronic system"); the issue's
    range is +/-40 to +/-75 mm."""

    def natural_frequency_hz(self, occupant_mass_kg: float = OCCUPANT_MASS_KG) -> float:
        """Undamped natural frequency of frame plus a rigid occupant, Hz."""
        return math.sqrt(self.ks / (self.ms + occupant_mass_kg)) / (2.0 * math.pi)

    def damping_ratio(self, occupant_mass_kg: float = OCCUPANT_MASS_KG) -> float:
        """Damping ratio of frame plus a rigid occupant."""
        return self.cs / (2.0 * math.sqrt(self.ks * (self.ms + occupant_mass_kg)))

    @classmethod
    def from_natural_frequency(cls, natural_frequency_hz: float, damping_ratio: float, *,
                               ms: float = _V_MS, occupant_mass_kg: float = OCCUPANT_MASS_KG,
                               stroke_limit_m: float = 0.05) -> "VerticalSeatParameters":
        """A seat tuned to a natural frequency and damping ratio with a rigid occupant.

        Parameters
        ----------
        natural_frequency_hz : float
            sqrt(ks / (ms + occupant_mass_kg)) / 2 pi, Hz.
        damping_ratio : float
            cs / (2 sqrt(ks (ms + occupant_mass_kg))).
        ms, occupant_mass_kg, stroke_limit_m : float
            Frame mass (kg), occupant mass on the seat (kg), stroke limit (m).

        Returns
        -------
        VerticalSeatParameters
        """
        owner = cls.__name__
        f = _check_positive(owner, "natural_frequency_hz", natural_frequency_hz)
        z = _check_positive(owner, "damping_ratio", damping_ratio)
        m = _check_positive(owner, "ms", ms) + _check_positive(owner, "occupant_mass_kg", occupant_mass_kg)
        ks = _spring_for(m, f)
        return cls(ms=ms, ks=ks, cs=_damper_for(m, ks, z), stroke_limit_m=stroke_limit_m)


@dataclass(frozen=True)
class CushionParameters(_Validated):
    """Optional cushion between the seat frame and the seat pan (vertical).

    The human's ``k1, c1`` already model the buttocks-seat contact on a rigid
    pan (the paper's rig), so a cushion adds a foam layer and the moving pan
    mass in series.  Defaults: a cushion that alone would resonate with the
    occupant at about 4 Hz, like cushion-only seats.
    """

    mp: float = _C_MP
    """Seat pan and moving cushion mass, kg.  Default 2 kg (pan plate plus foam);
    an assumption, of minor effect next to the 55 kg occupant."""
    kc: float = _C_KC
    """Cushion stiffness, N/m.  Default 36004.3 N/m: 4 Hz with the occupant and
    pan (57 kg), the resonance typical of cushion-only seats."""
    cc: float = _C_CC
    """Cushion damping, N*s/m.  Default 573.0 N*s/m: damping ratio 0.2 on the
    occupant and pan, a lightly damped polyurethane foam (an assumption)."""


# Fore-and-aft isolator defaults: frame with backrest 25 kg, whole body 53 kg moving
# with it at low frequency, natural frequency 1.5 Hz, damping ratio 0.5.
_X_MS = 25.0
_X_KS = round(_spring_for(_X_MS + OCCUPANT_MASS_KG, 1.5), 1)
_X_CS = round(_damper_for(_X_MS + OCCUPANT_MASS_KG, _X_KS, 0.5), 1)


@dataclass(frozen=True)
class ForeAftSeatParameters(_Validated):
    """Fore-and-aft isolator: the frame with its backrest on a horizontal suspension.

    Without an isolator (``seat="rigid"`` in :mod:`workbench.seat.coupling`) the frame
    is rigid on the floor.  Fore-and-aft isolators are built into some truck and
    tractor seats; Stein et al. (2008, Int. J. Ind. Ergonomics 38:396-409,
    "Modelling and simulation of a fore-and-aft driver's seat suspension system
    with road excitation") model one as a spring, a damper and friction and
    find that heavy (supercritical) damping gives the best attenuation, hence
    the high default damping ratio.
    """

    ms: float = _X_MS
    """Moving mass of frame, seat and backrest on the isolator, kg.  Default 25 kg:
    in x the whole seat top including the vertical suspension moves (assumption)."""
    ks: float = _X_KS
    """Isolator stiffness, N/m.  Default 7106.1 N/m: 1.5 Hz with the frame and the
    55 kg occupant (at low frequency the body moves with the backrest)."""
    cs: float = _X_CS
    """Isolator damping, N*s/m.  Default 754.0 N*s/m: damping ratio 0.5 (heavy
    damping, following Stein et al. 2008)."""
    stroke_limit_m: float = 0.025
    """Half the isolator travel, m.  Default 0.025 m (+/-25 mm), an assumption:
    fore-and-aft isolators have a much shorter travel than vertical suspensions."""

    def natural_frequency_hz(self, occupant_mass_kg: float = OCCUPANT_MASS_KG) -> float:
        """Undamped natural frequency of frame plus a rigid occupant, Hz."""
        return math.sqrt(self.ks / (self.ms + occupant_mass_kg)) / (2.0 * math.pi)


def seat_matrices(seat, cushion: CushionParameters | None = None):
    """Mass, damping and stiffness of the seat's own coordinates, and their floor coupling.

    Parameters
    ----------
    seat : VerticalSeatParameters or ForeAftSeatParameters
    cushion : CushionParameters, optional

    Returns
    -------
    M, C, K : ndarray (n, n)
        Coordinates ``[frame]`` or ``[frame, pan]``.
    k_floor, c_floor : ndarray (n,)
        Coupling of the floor motion (the suspension spring and damper act on the frame).
    """
    if cushion is None:
        M = np.array([[seat.ms]])
        C = np.array([[seat.cs]])
        K = np.array([[seat.ks]])
        return M, C, K, np.array([seat.ks]), np.array([seat.cs])
    M = np.diag([seat.ms, cushion.mp])
    C = np.array([[seat.cs + cushion.cc, -cushion.cc], [-cushion.cc, cushion.cc]])
    K = np.array([[seat.ks + cushion.kc, -cushion.kc], [-cushion.kc, cushion.kc]])
    return M, C, K, np.array([seat.ks, 0.0]), np.array([seat.cs, 0.0])


def _suspension_system(M, C, K, k_floor, c_floor, form: str, name: str,
                       with_pan_acc: bool = True) -> control.StateSpace:
    """Generic seat state space; last coordinate is the surface the body sits on."""
    n = M.shape[0]
    Minv = np.linalg.inv(M)
    e_frame = np.eye(n)[0]
    e_surface = np.eye(n)[-1]
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    # Input columns: actuator on the frame, body-force reaction on the surface.
    b_act = Minv @ e_frame
    b_body = -Minv @ e_surface
    if form == "relative":
        # q measured from the floor: q'' = Minv(...) - 1 * floor_acc.
        b_ext = [-np.ones(n)]
        inputs = ["floor_acc", "actuator_force", "body_force"]
    elif form == "absolute":
        b_ext = [Minv @ k_floor, Minv @ c_floor]
        inputs = ["floor_disp", "floor_vel", "actuator_force", "body_force"]
    else:
        raise ValueError(f"form must be 'relative' or 'absolute', got {form!r}")
    Bq = np.column_stack([*b_ext, b_act, b_body])
    B = np.vstack([np.zeros((n, Bq.shape[1])), Bq])
    n_in = B.shape[1]
    acc_rows = A[n:, :], B[n:, :]
    # Absolute accelerations: add floor_acc back in the relative form.
    acc_abs_D = acc_rows[1].copy()
    if form == "relative":
        acc_abs_D[:, 0] += 1.0
    zero_d = np.zeros(n_in)
    pos = lambda i: np.eye(2 * n)[i]  # noqa: E731 - row selecting a state
    stroke_c, stroke_d = pos(0), zero_d.copy()
    stroke_vel_c, stroke_vel_d = pos(n), zero_d.copy()
    if form == "absolute":
        stroke_d[0] = -1.0   # frame minus floor
        stroke_vel_d[1] = -1.0
    Cy = np.vstack([pos(n - 1), pos(2 * n - 1), acc_rows[0][0], acc_rows[0][n - 1], stroke_c, stroke_vel_c])
    Dy = np.vstack([zero_d, zero_d, acc_abs_D[0], acc_abs_D[n - 1], stroke_d, stroke_vel_d])
    coords = ["frame", "pan"][:n]
    states = [*(f"{c}_disp" for c in coords), *(f"{c}_vel" for c in coords)]
    outputs = list(SEAT_OUTPUTS)
    if not with_pan_acc:
        keep = [i for i, o in enumerate(outputs) if o != "pan_acc"]
        Cy, Dy, outputs = Cy[keep], Dy[keep], [outputs[i] for i in keep]
    return control.ss(A, B, Cy, Dy, inputs=inputs, outputs=outputs, states=states, name=name)


def vertical_seat_system(seat: VerticalSeatParameters | None = None, cushion: CushionParameters | None = None,
                         *, form: str = "relative", name: str = "seat") -> control.StateSpace:
    """The vertical seat (frame and optional cushion) as a named-signal state space.

    Parameters
    ----------
    seat : VerticalSeatParameters, optional
        Defaults to ``VerticalSeatParameters()``.
    cushion : CushionParameters, optional
        Adds the pan mass and the cushion between frame and pan.
    form : {'relative', 'absolute'}
        Coordinates and inputs, see the module docstring.
    name : str
        System name.

    Returns
    -------
    control.StateSpace
        Inputs ``floor_acc`` (relative form) or ``floor_disp, floor_vel``
        (absolute form), then ``actuator_force`` and ``body_force``; outputs
        :data:`SEAT_OUTPUTS`; states ``frame_disp, [pan_disp,] frame_vel, [pan_vel]``.
    """
    seat = VerticalSeatParameters() if seat is None else seat
    if not isinstance(seat, VerticalSeatParameters):
        raise InputError(f"vertical seat: expected VerticalSeatParameters, got {type(seat).__name__}")
    if cushion is not None and not isinstance(cushion, CushionParameters):
        raise InputError(f"vertical seat: cushion must be CushionParameters or None, got {type(cushion).__name__}")
    return _suspension_system(*seat_matrices(seat, cushion), form, name)


def fore_aft_seat_system(seat: ForeAftSeatParameters | None = None, *, form: str = "relative",
                         name: str = "seat") -> control.StateSpace:
    """The fore-and-aft isolator with the frame and backrest as a named-signal state space.

    Parameters
    ----------
    seat : ForeAftSeatParameters, optional
        Defaults to ``ForeAftSeatParameters()``.  For no isolator use
        :func:`rigid_seat_system`.
    form : {'relative', 'absolute'}
    name : str

    Returns
    -------
    control.StateSpace
        As :func:`vertical_seat_system` without ``pan_acc`` (``seat_disp`` is the
        backrest motion).
    """
    seat = ForeAftSeatParameters() if seat is None else seat
    if not isinstance(seat, ForeAftSeatParameters):
        raise InputError(f"fore-and-aft seat: expected ForeAftSeatParameters, got {type(seat).__name__}")
    return _suspension_system(*seat_matrices(seat), form, name, with_pan_acc=False)


def rigid_seat_system(*, form: str = "relative", axis: str = "vertical", name: str = "seat") -> control.StateSpace:
    """A seat frame rigidly fixed to the floor (no suspension), with the seat interface.

    The frame moves with the floor; ``actuator_force`` and ``body_force`` are
    accepted and have no effect (they act on the floor, whose motion is
    prescribed), so a rigid plant has the same signals as a suspended one.

    Parameters
    ----------
    form : {'relative', 'absolute'}
        In the absolute form the inputs are ``floor_disp, floor_vel`` and the
        outputs lack ``seat_acc`` and ``pan_acc``: the frame's acceleration is
        then the floor acceleration, which is not a function of those inputs.
    axis : {'vertical', 'fore_aft'}
        ``'fore_aft'`` leaves out ``pan_acc``, like :func:`fore_aft_seat_system`.
    name : str

    Returns
    -------
    control.StateSpace
        No states; a static map.
    """
    if form == "relative":
        inputs = ["floor_acc", "actuator_force", "body_force"]
        outputs = list(SEAT_OUTPUTS)
        D = np.zeros((6, 3))
        D[2, 0] = D[3, 0] = 1.0  # seat_acc = pan_acc = floor_acc; all relative motions are zero
    elif form == "absolute":
        inputs = ["floor_disp", "floor_vel", "actuator_force", "body_force"]
        outputs = ["seat_disp", "seat_vel", "stroke", "stroke_vel"]
        D = np.zeros((4, 4))
        D[0, 0] = D[1, 1] = 1.0
    else:
        raise ValueError(f"form must be 'relative' or 'absolute', got {form!r}")
    if axis == "fore_aft" and "pan_acc" in outputs:
        keep = [i for i, o in enumerate(outputs) if o != "pan_acc"]
        D, outputs = D[keep], [outputs[i] for i in keep]
    elif axis not in ("vertical", "fore_aft"):
        raise ValueError(f"axis must be 'vertical' or 'fore_aft', got {axis!r}")
    return control.ss(np.zeros((0, 0)), np.zeros((0, len(inputs))), np.zeros((len(outputs), 0)), D,
                      inputs=inputs, outputs=outputs, name=name)
